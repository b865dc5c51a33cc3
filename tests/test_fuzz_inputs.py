"""Every input ends cleanly: mutated CSVs, scenes and parameter files, and each case of issue 7 by name.

The contract: exit 0 (or 1, "nothing fitted"), or exit 2 with exactly one ``error:`` line; never a
traceback, never a hang, and nothing left behind beside the inputs (no temporary folder, no output
on failure).  The mutations are hypothesis-driven but derandomized and few, to keep the suite quick.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reboundfit.campaign.read import read_campaign
from reboundfit.diagnostics import InputError
from reboundfit.params import load_parameters
from reboundfit.simulation.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "sample_data" / "scenes"
DROPS = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\n"
GOOD = DROPS + "ball3,,,talc,100,62\nball3,,,clean,200,70\nball3,,,clean,100,40\nball6,,,clean,300,80\n"
CRIT = "indenter,diameter_mm,mass_g,critical_height_mm\nball3,,,84\n"
PARAMS = json.dumps({"young_modulus": 0.89e6, "poisson": 0.5, "alpha0": 0.6, "n": 0.55, "k": 1440, "kw": 35.15})
FUZZ = settings(
    max_examples=40, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
FEW = settings(max_examples=8, derandomize=True, deadline=None, suppress_health_check=list(HealthCheck))

#: Characters that have broken readers before: delimiters, quotes, comment marks, line breaks,
#: separators, non-ASCII digits, signs, exponents, NUL, BOM, TeX.
TRICKY = [*',;"#\r\n\t \x00_.e-+$\\{}[]=', "\u2028", "\u0085", "\ufeff", "٣", "1e999", "nan", "α", "'"]


def assert_clean_end(code: int, err: str, allowed=(0, 1, 2)) -> None:
    assert code in allowed, err
    assert "Traceback" not in err
    if code != 0:
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning: ")]
        assert len(lines) == 1 and lines[0].startswith("error: "), err


def leftovers(folder: Path, expected: set[str]) -> set[str]:
    return {p.name for p in folder.iterdir()} - expected


@st.composite
def mutated(draw, text: str) -> str:
    """``text`` with a few characters replaced, inserted or deleted, and maybe whole lines dropped or doubled."""
    s = list(text)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["replace", "insert", "delete", "line"]))
        i = draw(st.integers(0, max(len(s) - 1, 0)))
        piece = draw(st.sampled_from(TRICKY) | st.characters(max_codepoint=0x3000))
        if op == "replace" and s:
            s[i] = piece
        elif op == "insert":
            s.insert(i, piece)
        elif op == "delete" and s:
            del s[i]
        else:
            lines = "".join(s).split("\n")
            j = draw(st.integers(0, len(lines) - 1))
            lines.insert(j, lines[j]) if draw(st.booleans()) else lines.pop(j)
            s = list("\n".join(lines))
    return "".join(s)


# --- mutations ------------------------------------------------------------------------------------


@FUZZ
@given(mutated(GOOD + "cap,5,0.4,clean,100,10\n"))
def test_mutated_csv_reads_or_raises_input_error(text):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "d.csv"
        p.write_text(text, encoding="utf-8", newline="")
        try:
            camp = read_campaign(p, warnings=[])
        except InputError as exc:
            assert "\n" not in str(exc).strip() and str(p) in str(exc)
        else:
            assert len(camp.drops) >= 1


@FEW
@given(mutated(GOOD))
def test_mutated_csv_through_fit_ends_cleanly_and_leaves_nothing(run_rebound, capsys, monkeypatch, text):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "d.csv"
        p.write_text(text, encoding="utf-8", newline="")
        code, _, err = run_rebound(["fit", p, "--out", Path(d) / "out", "--no-plots"])
        assert_clean_end(code, err)
        assert leftovers(Path(d), {"d.csv", "out"} if code == 0 else {"d.csv"}) == set()


@FUZZ
@given(mutated((SCENES / "paper_campaign.toml").read_text()))
def test_mutated_scene_loads_or_raises_input_error(text):
    # Loading only: running a mutated sweep is the simulation's own (count-checked) business.
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.toml"
        p.write_text(text, encoding="utf-8", newline="")
        try:
            load_scene(p)
        except InputError as exc:
            assert str(p) in str(exc)


@FUZZ
@given(mutated(PARAMS))
def test_mutated_params_file_through_predict_ends_cleanly(run_rebound, capsys, monkeypatch, text):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "p.json"
        p.write_text(text, encoding="utf-8", newline="")
        code, out, err = run_rebound(["predict", "--ball", "3", "--params", p, "--json"])
        assert_clean_end(code, err, allowed=(0, 2))
        if code == 0:
            assert json.loads(out)["critical_height_m"] > 0


# --- the cases, by name -------------------------------------------------------------------


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_csv_field_longer_than_131072_characters(run_rebound, tmp_path, capsys, monkeypatch):
    p = write(tmp_path, "d.csv", DROPS + "x" * 200_000 + ",4,0.3,clean,100,10\n" + GOOD[len(DROPS) :])
    code, _, err = run_rebound(["fit", p, "--out", tmp_path / "o", "--no-plots"])
    assert_clean_end(code, err)
    rep = json.loads((tmp_path / "o" / "report.json").read_text())
    assert code == 0 and any(row["indenter"] == "x" * 200_000 for row in rep["indenters"])


@pytest.mark.parametrize("command", [["predict", "--ball", "3"], ["bench", "--quick"]])
@pytest.mark.parametrize("plot", ["p.xyz", "p", "p."])
def test_plot_with_unsupported_or_missing_extension(run_rebound, tmp_path, capsys, monkeypatch, command, plot):
    code, _, err = run_rebound([*command, "--plot", tmp_path / plot])
    assert_clean_end(code, err, allowed=(2,))
    assert "figure format" in err and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('{"w": 0}', "column 'w'"),
        ('{"kw": 35.15, "w": 0}', "column 'w'"),
        ('{"kw": 1' + "0" * 400 + "}", "401 digits"),
        ("[" * 100_000 + "]" * 100_000, "nested deeper"),
        ('{"a":' * 100_000 + "1" + "}" * 100_000, "nested deeper"),
        ('{"kw": 1e999}', "column 'kw'"),
        ('{"name": {"x": 1}}', "column 'name'"),
    ],
)
def test_params_json_w_zero_huge_integer_deep_nesting(run_rebound, tmp_path, capsys, monkeypatch, text, words):
    p = write(tmp_path, "p.json", text)
    code, _, err = run_rebound(["predict", "--ball", "3", "--params", p])
    assert_clean_end(code, err, allowed=(2,))
    assert words in err and str(p) in err


@pytest.mark.parametrize("seed", ["-1", str(2**32), "99999999999999999999999"])
def test_seed_out_of_range(run_rebound, tmp_path, capsys, monkeypatch, seed):
    p = write(tmp_path, "d.csv", GOOD)
    code, _, err = run_rebound(["fit", p, "--bootstrap", "5", "--seed", seed, "--out", tmp_path / "o"])
    assert_clean_end(code, err, allowed=(2,))
    assert "--seed" in err and leftovers(tmp_path, {"d.csv"}) == set()


@pytest.mark.parametrize("command", ["fit", "simulate", "predict"])
@pytest.mark.parametrize("kind", ["symlink loop", "fifo", "/dev/zero", "folder"])
def test_special_files_as_inputs_end_at_once(run_rebound, tmp_path, capsys, monkeypatch, command, kind):
    if kind == "symlink loop":
        p = tmp_path / "loop1"
        p.symlink_to(tmp_path / "loop2")
        (tmp_path / "loop2").symlink_to(p)
    elif kind == "fifo":
        p = tmp_path / "pipe"
        os.mkfifo(p)
    elif kind == "folder":
        p = tmp_path / "dir.csv"
        p.mkdir()
    else:
        p = Path("/dev/zero")
    args = {"fit": ["fit", p, "--out", tmp_path / "o"], "simulate": ["simulate", p], "predict": ["predict"]}[command]
    if command == "predict":
        args += ["--ball", "3", "--params", p]
    code, _, err = run_rebound(args)
    assert_clean_end(code, err, allowed=(2,))
    assert str(p) in err and not (tmp_path / "o").exists()


def test_input_over_the_size_limit(run_rebound, tmp_path, capsys, monkeypatch):
    from reboundfit import inputs

    monkeypatch.setattr(inputs, "CSV_LIMIT", 100)
    p = write(tmp_path, "d.csv", GOOD * 3)
    from reboundfit.campaign import read

    monkeypatch.setattr(read, "CSV_LIMIT", 100)
    code, _, err = run_rebound(["fit", p, "--out", tmp_path / "o"])
    assert_clean_end(code, err, allowed=(2,))
    assert "limit" in err and str(p) in err


@pytest.mark.parametrize("encoding", ["cp1252", "ascii", "latin-1"])
def test_a_terminal_that_cannot_encode_greek_letters(encoding):
    env = {**os.environ, "PYTHONIOENCODING": encoding}
    r = subprocess.run(
        [sys.executable, "-m", "reboundfit", "predict", "--ball", "3"], capture_output=True, env=env, timeout=60
    )
    assert r.returncode == 0, r.stderr
    assert b"Traceback" not in r.stderr
    if encoding == "ascii":
        return  # click takes a pure-ASCII stream for a misconfigured locale and writes UTF-8 itself
    out = r.stdout.decode(encoding)
    assert "alpha0 = 0.625" in out and "<k" in out and "k = 1440" in out


def test_sharp_names_round_trip_from_simulate_to_fit(run_rebound, tmp_path, capsys, monkeypatch):
    scene = write(
        tmp_path,
        "s.toml",
        "[rubber]\nyoung_modulus = 0.89e6\npoisson = 0.5\nalpha0 = 0.625\n[adhesion]\nkw = 35.15\nk = 1440\nn = 0.55\n"
        '[simulation]\nfidelity = "energy-balance"\n'
        'effects = ["bulk_loss", "adhesion"]\n'
        '[[indenter]]\nname = "#2 steel"\ndiameter_mm = 4\nmass_g = 0.262\nsurface = "clean"\n'
        "drop_heights_mm = [100, 200, 400]\n"
        '[[indenter]]\nname = "#3 α-ball"\ndiameter_mm = 6\nmass_g = 0.876\nsurface = "talc"\n'
        "drop_heights_mm = [100, 200]\n",
    )
    code, _, err = run_rebound(["simulate", scene, "--out", tmp_path / "sim", "--no-progress"])
    assert code == 0, err
    camp = read_campaign(tmp_path / "sim" / "drops.csv")
    assert sorted(set(camp.drops.indenter)) == sorted({"#2 steel", "#3 α-ball"}) and len(camp.drops) == 5


# --- unit slips and strict numbers ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("csv", "words"),
    [
        (DROPS + "ball3,,,clean,0.1,0.02\nball3,,,clean,0.2,0.05\n", ["drop_height_mm", "under 5 mm", "in m?"]),
        (
            "indenter,diameter_mm,mass_kg,surface,drop_height_mm,rebound_height_mm\n"
            "cap,4,0.262,clean,100,20\ncap,4,0.262,clean,200,50\n",
            ["mass_kg", "in g?", "steel sphere"],
        ),
        (
            "indenter,surface,drop_height_cm,rebound_height_cm\nball3,clean,1000,200\nball3,clean,2500,500\n",
            ["drop_height_cm", "in mm?"],
        ),
    ],
)
def test_unit_slips_warn_on_stderr_and_in_report_json(run_rebound, tmp_path, capsys, monkeypatch, csv, words):
    p = write(tmp_path, "d.csv", csv)
    code, _, err = run_rebound(["fit", p, "--out", tmp_path / "o", "--no-plots"])
    assert code in (0, 1), err
    warned = [ln for ln in err.splitlines() if ln.startswith("warning: ")]
    assert len(warned) == 1 and all(w in warned[0] for w in words), err
    if code == 0:
        rep = json.loads((tmp_path / "o" / "report.json").read_text())
        unit = [w for w in rep["warnings"] if isinstance(w, dict) and w["code"] == "unit_suspect"]
        assert len(unit) == 1 and all(w in unit[0]["message"] for w in words)


def test_young_modulus_flag_in_mpa_warns(run_rebound, tmp_path, capsys, monkeypatch):
    p = write(tmp_path, "d.csv", GOOD)
    code, _, err = run_rebound(["fit", p, "--out", tmp_path / "o", "--no-plots", "--young-modulus", "0.89"])
    assert code == 0, err
    assert "warning: --young-modulus 0.89 Pa is below 10 kPa" in err and "MPa" in err
    rep = json.loads((tmp_path / "o" / "report.json").read_text())
    unit = [w for w in rep["warnings"] if isinstance(w, dict) and w["code"] == "unit_suspect"]
    assert len(unit) == 1 and unit[0]["message"].startswith("--young-modulus 0.89 Pa")
    code, _, err = run_rebound(["predict", "--ball", "3", "--young-modulus", "2e11"])
    assert code == 0 and "warning: --young-modulus 2e+11 Pa is above 10 GPa" in err


def test_plausible_campaign_gives_no_unit_warning(tmp_path):
    sample = ROOT / "sample_data" / "synthetic_paper_campaign"
    read_campaign([sample / "drops.csv", sample / "critical_heights.csv"], warnings=(w := []))
    assert [d.code for d in w if d.code == "unit_suspect"] == []


@pytest.mark.parametrize(
    ("row", "words"),
    [
        ("ball3,,,clean,2_00,12", "no '_'"),
        ("ball3,,,clean,١٠٠,12", "ASCII digits"),
        ("ball3,,,clean,inf,12", "finite"),
        ("ball3,,,clean,0x10,12", "not a number"),
        ("ball3,,,clean,1e5e5,12", "not a number"),
    ],
)
def test_numbers_are_read_strictly(tmp_path, row, words):
    p = write(tmp_path, "d.csv", DROPS + row + "\n")
    with pytest.raises(InputError, match=words) as info:
        read_campaign(p)
    assert info.value.row == 1 and info.value.column == "drop_height_mm"


def test_thousands_separator_in_a_semicolon_file_is_ambiguous(tmp_path):
    head = DROPS.replace(",", ";")
    p = write(tmp_path, "eu.csv", head + "ball3;;;clean;1.000;120,5\n")
    with pytest.raises(InputError, match="ambiguous") as info:
        read_campaign(p)
    assert (info.value.row, info.value.column) == (1, "drop_height_mm")
    ok = write(tmp_path, "ok.csv", head + "ball3;;;clean;1000;120,5\nball3;;;clean;100.5;12\n")
    assert read_campaign(ok).drops.drop_height.tolist() == pytest.approx([0.1005, 1.0])


def test_hash_is_a_comment_only_at_the_start_of_a_line(tmp_path):
    p = write(tmp_path, "d.csv", "# header comment\n" + DROPS + '"#2 steel",4,0.262,clean,100,20\n#ball3,,,clean,1,1\n')
    camp = read_campaign(p)
    assert list(camp.drops.indenter) == ["#2 steel"]


def test_params_loader_refuses_a_fifo_without_blocking(tmp_path):
    p = tmp_path / "p.json"
    os.mkfifo(p)
    with pytest.raises(InputError, match="FIFO"):
        load_parameters(p)


def test_quotes_spreadsheets_write_are_read_and_an_open_quote_is_refused(tmp_path):
    p = write(tmp_path, "d.csv", DROPS + '"ball3" ,,,"clean",100,12\n')
    assert list(read_campaign(p).drops.indenter) == ["ball3"]
    p = write(tmp_path, "e.csv", DROPS + '"ball3,,,clean,100,12\nball3,,,clean,100,12"\n')
    with pytest.raises(InputError, match="quote is left open") as info:
        read_campaign(p)
    assert info.value.row == 1
