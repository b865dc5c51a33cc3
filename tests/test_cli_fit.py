"""``rebound fit`` end to end, in subprocesses: bad input, output folders, the round trip to ``predict``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = sorted(str(p) for p in (ROOT / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))
DROPS = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\n"
GOOD = DROPS + "ball3,,,talc,100,62\nball3,,,clean,200,70\n"


def rebound(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True, cwd=cwd)


def one_line_error(r: subprocess.CompletedProcess[str], code: int = 2) -> str:
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    return lines[0]


BAD = [
    # (case, file content, words that must be in the message: row and column where they exist)
    ("missing file", None, ["no such file"]),
    ("empty file", "", ["empty"]),
    ("header only", DROPS, ["no data rows"]),
    ("missing column", "indenter,surface,drop_height_mm\nball3,clean,100\n", ["column 'rebound_height_mm'"]),
    ("non-numeric", DROPS + "ball3,,,clean,1oo,12\n", ["row 1", "column 'drop_height_mm'", "not a number"]),
    ("negative height", DROPS + "ball3,,,clean,-100,12\n", ["row 1", "column 'drop_height_mm'"]),
    ("zero size", DROPS + "cap,0,0.3,clean,100,12\n", ["row 1", "column 'diameter_mm'"]),
    ("zero mass", DROPS + "cap,4,0,clean,100,12\n", ["row 1", "column 'mass_g'"]),
    ("rebound above drop", GOOD + "ball3,,,clean,100,120\n", ["row 3", "column 'rebound_height_mm'", "higher"]),
    ("unknown surface", GOOD + "ball3,,,oily,100,12\n", ["row 3", "column 'surface'", "oily"]),
    ("unknown indenter", GOOD + "marble,,,clean,100,12\n", ["row 3", "column 'diameter_mm'", "marble"]),
    ("conflicting size", DROPS + "cap,5,0.4,clean,100,12\ncap,6,0.4,clean,100,12\n", ["row 2", "column 'diameter_mm'"]),
    ("binary garbage", b"\x00\x01\x02\xff" * 300, ["binary"]),
    ("not UTF-8", b"indenter,surface\n\xff\xfe\xfd\n", ["UTF-8"]),
]


@pytest.mark.parametrize(("case", "content", "words"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_exit_2_one_line_and_nothing_in_out(tmp_path, case, content, words):
    f = tmp_path / "campaign.csv"
    if isinstance(content, bytes):
        f.write_bytes(content)
    elif content is not None:
        f.write_text(content)
    out = tmp_path / "report"
    line = one_line_error(rebound("fit", str(f), "--out", str(out)))
    assert str(f) in line
    for w in words:
        assert w in line, line
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == (["campaign.csv"] if content is not None else [])


def test_semicolon_decimal_comma_export_is_read(tmp_path):
    f = tmp_path / "eu.csv"
    f.write_text("indenter;surface;drop_height_mm;rebound_height_mm\nball3;talc;100;62,4\nball3;talc;200;124,8\n")
    r = rebound("fit", str(f), "--out", str(tmp_path / "out"), "--json", "--no-plots")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["procedure"]["alpha0"]["value"] == pytest.approx(0.624)


@pytest.mark.parametrize(
    "args",
    [["--poisson", "0.7"], ["--young-modulus", "-1"], ["--k", "0"], ["--bootstrap", "-1"], ["--procedure-n", "2.5"]],
)
def test_bad_options_exit_2_one_line(tmp_path, args):
    f = tmp_path / "c.csv"
    f.write_text(GOOD)
    one_line_error(rebound("fit", str(f), "--out", str(tmp_path / "out"), *args))
    assert not (tmp_path / "out").exists()


def test_no_files_is_a_usage_error():
    one_line_error(rebound("fit"))


def test_nothing_fitted_exits_1_and_writes_nothing(tmp_path):
    f = tmp_path / "stuck.csv"
    f.write_text(DROPS + "ball3,,,clean,50,0\nball3,,,clean,60,0\n")
    line = one_line_error(rebound("fit", str(f), "--out", str(tmp_path / "out")), code=1)
    assert "nothing could be fitted" in line
    assert not (tmp_path / "out").exists()


def test_existing_folder_is_refused_without_force_and_replaced_with_it(tmp_path):
    f = tmp_path / "c.csv"
    f.write_text(GOOD)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    # A folder rebound did not write is refused, --force or not.
    for extra in ((), ("--force",)):
        line = one_line_error(rebound("fit", str(f), "--out", str(out), "--no-plots", *extra))
        assert "did not write" in line and (out / "keep.txt").read_text() == "precious"
    mine = tmp_path / "mine"
    assert rebound("fit", str(f), "--out", str(mine), "--no-plots").returncode == 0
    line = one_line_error(rebound("fit", str(f), "--out", str(mine), "--no-plots"))
    assert "--force" in line
    r = rebound("fit", str(f), "--out", str(mine), "--no-plots", "--force")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in mine.iterdir()) == [
        ".rebound-manifest.json",
        "heights.csv",
        "indenters.csv",
        "parameters.csv",
        "parameters.tex",
        "report.html",
        "report.json",
        "report.md",
        "residuals.csv",
    ]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith((".out", ".mine"))]


@pytest.fixture(scope="module")
def sample_run(tmp_path_factory):
    """The Quick-start command, run in a fresh folder: ``rebound fit sample_data/*.csv``."""
    cwd = tmp_path_factory.mktemp("quickstart")
    r = rebound("fit", *SAMPLE, cwd=cwd)
    return r, cwd / "rebound-report"


def test_quickstart_run_writes_report_figures_and_prints_a_summary(sample_run):
    r, out = sample_run
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "A: paper procedure" in r.stdout and "B: joint fit" in r.stdout
    assert all(name in r.stdout for name in ("ball1", "projectile4", "α0", "⟨k·w⟩", "n from β"))
    assert "report written to rebound-report/" in r.stdout
    assert (out / "report.md").exists() and (out / "report.json").exists()
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert len(figs) == 6 and all(f.endswith(".png") for f in figs)  # PNG only by default
    assert (out / "residuals.csv").exists()


def test_figures_option_selects_formats_and_refuses_unknown_ones_before_any_work(tmp_path):
    r = rebound("fit", *SAMPLE, "--out", str(tmp_path / "o"), "--figures", "svg,PDF", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    figs = sorted(p.name for p in (tmp_path / "o" / "figures").iterdir())
    assert len(figs) == 12 and {f.rsplit(".", 1)[1] for f in figs} == {"svg", "pdf"}
    bad = rebound("fit", *SAMPLE, "--out", str(tmp_path / "b"), "--figures", "png,bmpx", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("error: --figures: 'bmpx' is not a figure format")
    assert "Traceback" not in bad.stderr and not (tmp_path / "b").exists()


def test_round_trip_fit_then_predict_with_report_json(sample_run):
    _r, out = sample_run
    rep = json.loads((out / "report.json").read_text())
    p = rebound("predict", "--params", str(out / "report.json"), "--ball", "3", "--json")
    assert p.returncode == 0, p.stderr
    pred = json.loads(p.stdout)
    ball3 = next(i for i in rep["indenters"] if i["indenter"] == "ball3")
    assert pred["critical_height_m"] == pytest.approx(ball3["critical_height_m"]["fitted"], rel=1e-9)
    for name in ("alpha0", "n", "kw"):
        assert pred["parameters"][name]["value"] == pytest.approx(rep[name]["value"], rel=1e-12)


def test_json_bootstrap_no_plots(tmp_path):
    r = rebound(
        "fit", *SAMPLE, "--out", str(tmp_path / "out"), "--json", "--no-plots", "--bootstrap", "30", "--seed", "4"
    )
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert obj["joint_fit"]["interval_method"] == "bootstrap"
    assert obj["bootstrap"] == 30 and obj["seed"] == 4
    assert {"alpha0", "kw", "w", "n", "beta", "psi", "n_from_psi", "n_from_beta", "indenters"} <= set(obj)
    assert not (tmp_path / "out" / "figures").exists()
    assert json.loads((tmp_path / "out" / "report.json").read_text())["alpha0"] == obj["alpha0"]


def test_sample_data_are_what_the_documented_simulate_command_writes(tmp_path):
    """sample_data/README.md: `rebound simulate sample_data/scenes/paper_campaign.toml --out ...` makes them."""
    out = tmp_path / "campaign"
    r = rebound("simulate", "sample_data/scenes/paper_campaign.toml", "--out", str(out), "--no-progress", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    for name in ("drops.csv", "critical_heights.csv"):
        assert (out / name).read_bytes() == (ROOT / "sample_data" / "synthetic_paper_campaign" / name).read_bytes()
