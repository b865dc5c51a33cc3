"""Scenes: the shipped examples load, and every kind of bad scene is a one-line exit 2."""

import subprocess
import sys
from pathlib import Path

import pytest

from reboundfit.diagnostics import InputError
from reboundfit.simulation.effects import EFFECT_NAMES
from reboundfit.simulation.scene import load_scene

SCENES = Path(__file__).resolve().parents[1] / "sample_data" / "scenes"

GOOD = """
[rubber]
young_modulus = 0.89e6
poisson = 0.5
alpha0 = 0.625
[adhesion]
w = 0.02441
k = 1440
n = 0.55
[[indenter]]
name = "ball3"
surface = "clean"
drop_heights_mm = [20, 50, 100, 200]
[simulation]
fidelity = "dynamics"
effects = ["bulk_loss", "adhesion"]
rtol = 1e-9
"""


def write(tmp_path, text, name="scene.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_scene_loads(path):
    scene = load_scene(path)
    assert scene.runs


def test_issue_example_scene_is_read_in_si(tmp_path):
    s = load_scene(write(tmp_path, GOOD))
    assert s.fidelity == "dynamics" and s.effects == {"bulk_loss", "adhesion"}
    (run,) = s.runs
    assert run.indenter.name == "ball3" and run.surface == "clean" and run.adhesive
    assert run.heights.values == pytest.approx((0.02, 0.05, 0.1, 0.2))
    assert s.adhesion.kw == pytest.approx(0.02441 * 1440)
    assert s.rubber.elastic_constant == pytest.approx(4 / 3 * 0.89e6 / 0.75)


def test_paper_campaign_scene_is_paper_like():
    s = load_scene(SCENES / "paper_campaign.toml")
    assert s.fidelity == "energy-balance"
    clean = {r.indenter.name for r in s.runs if r.surface == "clean"}
    talc = {r.indenter.name for r in s.runs if r.surface == "talc"}
    assert len(clean) == 10 and talc == {"ball3", "ball6"}
    assert all(not r.adhesive for r in s.runs if r.surface == "talc")  # scene-level adhesion: clean runs only
    assert s.critical is not None and len(s.critical.indenters) == 10
    assert s.noise.rebound_abs > 0 and s.noise.rebound_rel > 0 and s.noise.seed == 19950201


def edit(text, old, new):
    assert old in text
    return text.replace(old, new)


BAD = {
    "unknown_effect": (
        edit(GOOD, '"bulk_loss", "adhesion"]', '"bulk_loss", "adhesoin"]'),
        ["unknown effect 'adhesoin'", *EFFECT_NAMES],
    ),
    "missing_alpha0": (edit(GOOD, "alpha0 = 0.625\n", ""), ["alpha0", "bulk_loss"]),
    "missing_n": (edit(GOOD, "n = 0.55\n", ""), ["[adhesion] n", "adhesion"]),
    "missing_w": (edit(GOOD, "w = 0.02441\n", ""), ["[adhesion] w"]),
    "missing_adhesion_table": (
        GOOD.split("[adhesion]")[0] + "[[indenter]]" + GOOD.split("[[indenter]]")[1],
        ["[adhesion]", "missing"],
    ),
    "missing_air_drag": (edit(GOOD, '"adhesion"]', '"adhesion", "air_drag"]'), ["[air_drag]", "missing"]),
    "adhesion_on_talc": (
        edit(GOOD, 'surface = "clean"', 'surface = "talc"\neffects = ["adhesion"]'),
        ["contradicts", "talc"],
    ),
    "clean_without_adhesion": (edit(GOOD, '"bulk_loss", "adhesion"]', '"bulk_loss"]'), ["clean", "adhesion"]),
    "gravity_energy_balance": (
        edit(edit(GOOD, '"dynamics"', '"energy-balance"'), '"adhesion"]', '"adhesion", "gravity_in_contact"]'),
        ["gravity_in_contact", "contradicts"],
    ),
    "n_too_large": (edit(GOOD, "n = 0.55", "n = 2.5"), ["[adhesion] n", "0 < n < 2"]),
    "poisson_too_large": (edit(GOOD, "poisson = 0.5", "poisson = 0.7"), ["poisson"]),
    "alpha0_zero": (edit(GOOD, "alpha0 = 0.625", "alpha0 = 0"), ["alpha0"]),
    "negative_modulus": (edit(GOOD, "young_modulus = 0.89e6", "young_modulus = -1"), ["young_modulus", "> 0"]),
    "negative_height": (edit(GOOD, "[20, 50, 100, 200]", "[20, -50]"), ["drop_heights_mm", "> 0"]),
    "negative_w": (edit(GOOD, "w = 0.02441", "w = -0.02"), ["[adhesion] w"]),
    "rtol_too_small": (edit(GOOD, "rtol = 1e-9", "rtol = 1e-20"), ["rtol"]),
    "string_number": (edit(GOOD, "k = 1440", 'k = "1440"'), ["[adhesion] k", "number"]),
    "unknown_key": (edit(GOOD, "k = 1440", "k = 1440\nkk = 3"), ["unknown key 'kk'"]),
    "unknown_indenter": (edit(GOOD, '"ball3"', '"ball9"'), ["ball9", "Table I"]),
    "unknown_fidelity": (edit(GOOD, '"dynamics"', '"exact"'), ["fidelity"]),
    "malformed_toml": (edit(GOOD, "k = 1440", "k = = 1440"), ["malformed TOML", "line 8"]),
    "no_indenter": (GOOD.split("[[indenter]]")[0] + '[simulation]\nfidelity = "dynamics"\n', ["[[indenter]]"]),
    "hc_heights_on_talc": (
        edit(edit(GOOD, 'surface = "clean"', 'surface = "talc"'), "drop_heights_mm =", "drop_heights_hc ="),
        ["drop_heights_hc", "critical height"],
    ),
    "custom_missing_mass": (edit(GOOD, 'name = "ball3"', "diameter_mm = 4"), ["mass_g"]),
    "threshold_dynamics": (GOOD + "[noise]\nthreshold_rel = 0.03\n", ["threshold_rel"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scene_is_refused_naming_the_cause(tmp_path, case):
    text, needles = BAD[case]
    with pytest.raises(InputError) as exc:
        load_scene(write(tmp_path, text))
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(tmp_path / "scene.toml"))
    for needle in needles:
        assert needle in msg


@pytest.mark.parametrize("case", ["unknown_effect", "missing_n", "adhesion_on_talc", "n_too_large", "malformed_toml"])
def test_bad_scene_cli_one_line_exit_2(run_rebound, tmp_path, monkeypatch, capsys, case):
    code, out, err = run_rebound(["simulate", write(tmp_path, BAD[case][0])])
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")


def test_missing_and_binary_scene_files(run_rebound, tmp_path, monkeypatch, capsys):
    code, _, err = run_rebound(["simulate", tmp_path / "nope.toml"])
    assert code == 2 and "no such file" in err
    p = tmp_path / "garbage.toml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    code, _, err = run_rebound(["simulate", p])
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_bad_scene_real_process_has_no_traceback(tmp_path):
    p = write(tmp_path, BAD["unknown_effect"][0])
    r = subprocess.run([sys.executable, "-m", "reboundfit", "simulate", str(p)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "valid effects: bulk_loss, adhesion, gravity_in_contact, air_drag" in r.stderr


# --- the drop count is checked before allocation; names are one plain line --------------------


def _huge(tmp_path, indenter, bounces=1):
    body = f"""
[rubber]
young_modulus = 0.89e6
poisson = 0.5
alpha0 = 0.625
[simulation]
effects = ["bulk_loss"]
bounces = {bounces}
[[indenter]]
surface = "talc"
{indenter}
"""
    return write(tmp_path, body)


@pytest.mark.parametrize(
    ("indenter", "bounces", "fields"),
    [
        ('name = "ball3"\nsweep = { from_mm = 10, to_mm = 100, num = 10000000 }\nrepeats = 100000', 1, "sweep num"),
        ('name = ["ball1", "ball2", "ball3"]\nsweep = { from_mm = 10, to_mm = 100, num = 5000000 }', 1, "indenters"),
        ('name = "ball3"\ndrop_heights_mm = [10, 20]\nrepeats = 100000', 100, "bounces"),
    ],
)
def test_a_scene_asking_for_too_many_drops_is_refused_before_allocation(
    run_rebound, tmp_path, monkeypatch, capsys, indenter, bounces, fields
):
    import numpy as np

    def no_grid(*a, **k):
        raise AssertionError("heights were allocated before the drop count was checked")

    monkeypatch.setattr(np, "geomspace", no_grid)
    monkeypatch.setattr(np, "linspace", no_grid)
    code, _, err = run_rebound(["simulate", _huge(tmp_path, indenter, bounces)])
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "more than the limit of 1,000,000" in err and fields in err and "repeats" in err


def test_a_scene_at_a_large_but_allowed_count_loads(tmp_path):
    s = load_scene(_huge(tmp_path, 'name = "ball3"\nsweep = { from_mm = 10, to_mm = 100, num = 1000 }\nrepeats = 100'))
    assert len(s.runs[0].heights.values) == 1000 and s.runs[0].repeats == 100


@pytest.mark.parametrize("bad", ["a\rb", "a\nb", "a\u2028b", "a\u2029b", "a\u0085b", "a\x00b", "a\tb", "a\u202eb"])
def test_simulate_refuses_names_with_control_characters_or_line_separators(
    run_rebound, tmp_path, monkeypatch, capsys, bad
):
    import json

    toml_name = json.dumps(bad)  # a TOML basic string with escapes
    text = GOOD.replace('name = "ball3"', f"name = {toml_name}\ndiameter_mm = 4\nmass_g = 0.3")
    code, _, err = run_rebound(["simulate", write(tmp_path, text)])
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert repr(bad) in err and f"U+{ord(bad[1]):04X}" in err


def test_a_catalog_name_list_with_a_line_separator_is_refused(tmp_path):
    text = GOOD.replace('name = "ball3"', 'name = ["ball3", "ball4\\u2028"]')
    with pytest.raises(InputError, match="U\\+2028"):
        load_scene(write(tmp_path, text))
