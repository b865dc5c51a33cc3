"""One settings grammar: every key reaches FitSettings the same way through all four entry points.

The entry points are the CLI flags, ``rebound fit --config FILE``, a batch sample's ``fit.toml`` and the
library's keywords (``reboundfit.fit(..., **options)``).  The fit itself is replaced by a stub that
records the settings it was given, so the walk costs no fitting.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

import reboundfit
from reboundfit.diagnostics import InputError
from reboundfit.run import batch
from reboundfit.settings import KEYS, PARAMETERS, FitSettings, SettingsError, read_settings

SAMPLE = sorted(
    str(p) for p in (Path(__file__).resolve().parents[1] / "sample_data/synthetic_paper_campaign").glob("*.csv")
)

#: key -> (TOML text, CLI arguments, library keyword value, expected SI value)
CASES = {
    "young_modulus": ("young_modulus = 1.2e6", ["--young-modulus", "1.2e6"], 1.2e6, 1.2e6),
    "poisson": ("poisson = 0.45", ["--poisson", "0.45"], 0.45, 0.45),
    "k": ("k = 1000.0", ["--k", "1000"], 1000.0, 1000.0),
    "procedure_n": ('procedure_n = "auto"', ["--procedure-n", "auto"], "auto", "auto"),
    "bootstrap": ("bootstrap = 7", ["--bootstrap", "7"], 7, 7),
    "seed": ("seed = 11", ["--seed", "11"], 11, 11),
    "error_model": ('error_model = "fixed"', ["--error-model", "fixed"], "fixed", "fixed"),
    "bulk_loss": ('bulk_loss = "viscoelastic"', ["--bulk-loss", "viscoelastic"], "viscoelastic", "viscoelastic"),
    "model": ('model = "dynamics"', ["--model", "dynamics"], "dynamics", "dynamics"),
    "alpha0_model": ('alpha0_model = "power"', ["--alpha0", "power"], "power", "power"),
    "likelihood": ('likelihood = "student_t"', ["--likelihood", "student-t"], "student_t", "student_t"),
    "nu": ("nu = 6.0", ["--nu", "6"], 6.0, 6.0),
    "screen_outliers": ("screen_outliers = false", ["--no-outlier-screen"], False, False),
    "adhesion_level": ("adhesion_level = 0.05", ["--adhesion-level", "0.05"], 0.05, 0.05),
    "ball_density": ("ball_density = 1100.0", ["--ball-density", "1100"], 1100.0, 1100.0),
    "timing_error": ("timing_error = 0.002", ["--timing-error-s", "0.002"], 0.002, 0.002),
    "air_drag": ("air_drag = 0.5", ["--air-drag", "0.5"], 0.5, 0.5),
    "air_density": ("air_density = 1.1", ["--air-density", "1.1"], 1.1, 1.1),
    "wlf_c1": ("wlf_c1 = 8.86", ["--wlf-c1", "8.86"], 8.86, 8.86),
    "wlf_c2": ("wlf_c2 = 101.6", ["--wlf-c2", "101.6"], 101.6, 101.6),
    "wlf_tg_c": ("wlf_tg_c = -68.0", ["--wlf-tg-c", "-68"], -68.0, -68.0),
    "t_ref_c": ("t_ref_c = 25.0", ["--t-ref-c", "25"], 25.0, 25.0),
}
#: parameter tables: TOML, CLI, library (fix, bounds), expected (fix, bounds) in SI
PARAMETER_CASE = (
    "[parameters.n]\nvalue = 0.5\nvary = false\n[parameters.alpha0]\nmin = 0.4\nmax = 0.8\n"
    "[parameters.sigma_abs_mm]\nvalue = 2.0\nvary = false\n[parameters.sigma_rel]\nmax = 0.1\n"
    "[parameters.kw]\nmin = 20.0\n",
    [
        "--fix",
        "n=0.5",
        "--bound",
        "alpha0=0.4:0.8",
        "--sigma-abs-mm",
        "2",
        "--bound",
        "sigma_rel=:0.1",
        "--bound",
        "kw=20:",
    ],
    {
        "fix": {"n": 0.5, "sigma_abs": 2e-3},
        "bounds": {"alpha0": (0.4, 0.8), "sigma_rel": (None, 0.1), "kw": (20.0, None)},
    },
    ({"n": 0.5, "sigma_abs": 2e-3}, {"alpha0": (0.4, 0.8), "sigma_rel": (None, 0.1), "kw": (20.0, None)}),
)


class _Stop(InputError):
    """Raised by the stub fit once it has seen the settings."""


@pytest.fixture
def seen(monkeypatch):
    """Replace the fit by a stub that records its settings; returns the list they go into."""
    got: list[FitSettings] = []

    def stub(paths, out=None, *, settings=None, **_):
        got.append(settings)
        raise _Stop("stub fit")

    import reboundfit.api
    import reboundfit.run.fit

    monkeypatch.setattr(reboundfit.run.fit, "run_fit", stub)
    monkeypatch.setattr(reboundfit.api, "run_fit", stub)
    return got


def _through_all_four(tmp_path, seen, toml, cli, keywords):
    """The settings each entry point hands the fit: [config file, fit.toml, CLI flags, keywords]."""
    from reboundfit.cli.app import app, register_commands

    register_commands(["fit"])
    out: list[FitSettings] = []
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(toml + "\n", encoding="utf-8")
    out.append(FitSettings.read(cfg))
    sample = tmp_path / "A"
    sample.mkdir(exist_ok=True)
    (sample / "fit.toml").write_text(toml + "\n", encoding="utf-8")
    out.append(batch.sample_settings(batch.find_samples([sample])[0], FitSettings()))
    r = CliRunner().invoke(app, ["fit", *SAMPLE, "--json", "--no-plots", *cli])
    assert r.exit_code == 2 and "stub fit" in r.output, r.output
    out.append(seen.pop())
    with pytest.raises(_Stop):
        reboundfit.fit(SAMPLE[1], SAMPLE[0], **keywords)
    out.append(seen.pop())
    return out


@pytest.mark.parametrize("key", list(KEYS))
def test_every_key_means_the_same_through_every_entry_point(tmp_path, seen, key):
    toml, cli, value, expected = CASES[key]
    for s in _through_all_four(tmp_path, seen, toml, cli, {key: value}):
        assert getattr(s, key) == expected
        others = {k for k in KEYS if k != key}
        assert all(getattr(s, k) == getattr(FitSettings(), k) for k in others)


def test_the_case_table_covers_every_key_and_parameter():
    assert set(CASES) == set(KEYS)
    fix, bounds = PARAMETER_CASE[3]
    assert set(fix) | set(bounds) == set(PARAMETERS)


def test_held_and_bounded_parameters_through_every_entry_point(tmp_path, seen):
    toml, cli, keywords, (fix, bounds) = PARAMETER_CASE
    for s in _through_all_four(tmp_path, seen, toml, cli, keywords):
        assert dict(s.fix) == pytest.approx(fix) and dict(s.bounds) == bounds


@pytest.mark.parametrize(
    ("toml", "cli", "keywords", "words"),
    [
        ("seed = -1", ["--seed", "-1"], {"seed": -1}, "seed: must be a whole number"),
        ("seed = 4294967296", ["--seed", "4294967296"], {"seed": 2**32}, "seed: must be a whole number"),
        ("bootstrap = 100001", ["--bootstrap", "100001"], {"bootstrap": 100_001}, "at most 100,000"),
        ("poisson = 0.7", ["--poisson", "0.7"], {"poisson": 0.7}, "poisson: must be a Poisson's ratio"),
        ('procedure_n = "x"', ["--procedure-n", "x"], {"procedure_n": "x"}, "procedure_n: must be a number"),
        (
            "[parameters.alpha0]\nvalue = 0.6\nvary = false\nmin = 0.7\nmax = 0.8",
            ["--fix", "alpha0=0.6", "--bound", "alpha0=0.7:0.8"],
            {"fix": {"alpha0": 0.6}, "bounds": {"alpha0": (0.7, 0.8)}},
            "held at 0.6, outside its bounds",
        ),
    ],
)
def test_a_bad_value_is_refused_the_same_way_everywhere(tmp_path, seen, toml, cli, keywords, words):
    from reboundfit.cli.app import app, register_commands

    register_commands(["fit"])
    cfg = tmp_path / "fit.toml"
    cfg.write_text(toml + "\n", encoding="utf-8")
    with pytest.raises(SettingsError, match=words):
        FitSettings.read(cfg)
    r = CliRunner().invoke(app, ["fit", *SAMPLE, "--json", "--no-plots", *cli])
    flag_words = re.sub(r"^(\w+):", lambda m: "--" + m.group(1).replace("_", "-") + ":", words)  # names the flag
    assert r.exit_code == 2 and flag_words in r.output and "Traceback" not in r.output, r.output
    with pytest.raises(SettingsError, match=words):
        reboundfit.fit(SAMPLE[1], SAMPLE[0], **keywords)
    assert not seen  # refused before any fit


def test_library_types_numpy_scalars_and_no_booleans():
    import numpy as np

    s = FitSettings().replace(seed=np.int64(5), bootstrap=np.uint8(3), young_modulus=np.float32(1e6))
    assert (s.seed, s.bootstrap, s.young_modulus) == (5, 3, 1e6)
    for bad in ({"seed": True}, {"seed": 1.5}, {"young_modulus": "1e6"}, {"fix": [("n", 0.5)]}):
        with pytest.raises(SettingsError):
            FitSettings().replace(**bad)
    with pytest.raises(SettingsError, match="SI inside"):
        FitSettings().replace(fix={"sigma_abs_mm": 1.0})
    with pytest.raises(SettingsError, match="must be a finite number"):
        FitSettings().replace(bounds={"n": (math.nan, 1.0)})


def test_the_report_config_written_back_reproduces_the_settings(tmp_path):
    s = FitSettings().replace(procedure_n="auto", bootstrap=3, fix={"sigma_abs": 1.5e-3}, bounds={"n": (0.3, None)})
    path = tmp_path / "again.toml"
    path.write_text(s.to_toml(), encoding="utf-8")
    assert FitSettings.read(path) == s
    assert read_settings(path)["fix"] == {"sigma_abs": pytest.approx(1.5e-3)}


#: the test conditions: TOML, CLI, library keyword, expected
CONDITION_CASE = (
    '[conditions]\ntemperature_c = 23\nhumidity_percent = 45.5\nthickness_mm = 12.5\noperator = "A B"\nlot = 17',
    [
        "--condition",
        "temperature_c=23",
        "--condition",
        "humidity_percent=45.5",
        "--condition",
        "thickness_mm=12.5",
        "--condition",
        "operator=A B",
        "--condition",
        "lot=17",
    ],
    {"conditions": {"temperature_c": 23, "humidity_percent": 45.5, "thickness_mm": 12.5, "operator": "A B", "lot": 17}},
    {"temperature_c": 23.0, "humidity_percent": 45.5, "thickness_mm": 12.5, "operator": "A B"},
)


def test_conditions_through_every_entry_point(tmp_path, seen):
    toml, cli, keywords, expected = CONDITION_CASE
    for i, s in enumerate(_through_all_four(tmp_path, seen, toml, cli, keywords)):
        assert {k: v for k, v in s.conditions.items() if k != "lot"} == expected
        assert isinstance(s.conditions["temperature_c"], float)
        assert s.conditions["lot"] == ("17" if i == 2 else 17)  # the command line gives text for other keys
        assert s.fix == {} and all(getattr(s, k) == getattr(FitSettings(), k) for k in KEYS)


@pytest.mark.parametrize(
    ("toml", "cli", "words"),
    [
        ("[conditions]\ntemperature_c = -300", ["--condition", "temperature_c=-300"], "temperature_c: must be a temp"),
        ("[conditions]\nhumidity_percent = 101", ["--condition", "humidity_percent=101"], "in \\[0, 100\\]"),
        ("[conditions]\nthickness_mm = 0", ["--condition", "thickness_mm=0"], "thickness_mm: must be a thickness"),
        ('[conditions]\ntemperature_c = "warm"', ["--condition", "temperature_c=warm"], "temperature_c"),
        ("[conditions]\nx = [1, 2]", ["--condition", "x"], "x"),
        ('[conditions]\n"bad key" = 1', ["--condition", "bad key=1"], "letters, digits and _"),
    ],
)
def test_a_bad_condition_is_refused_everywhere(tmp_path, seen, toml, cli, words):
    from reboundfit.cli.app import app, register_commands

    register_commands(["fit"])
    cfg = tmp_path / "fit.toml"
    cfg.write_text(toml + "\n", encoding="utf-8")
    with pytest.raises(SettingsError, match=words):
        FitSettings.read(cfg)
    r = CliRunner().invoke(app, ["fit", *SAMPLE, "--json", "--no-plots", *cli])
    assert r.exit_code == 2 and "Traceback" not in r.output and "--condition" in r.output, r.output
    assert not seen


def test_conditions_layer_key_by_key_and_write_back(tmp_path):
    a = FitSettings().replace(conditions={"temperature_c": 20.0, "operator": "AB"})
    b = FitSettings.layered(a.as_layer(), {"conditions": {"temperature_c": 25.0}})
    assert b.conditions == {"temperature_c": 25.0, "operator": "AB"}
    path = tmp_path / "again.toml"
    path.write_text(b.to_toml(), encoding="utf-8")
    assert FitSettings.read(path) == b
