"""Batch over samples: ``rebound fit A/ B/ C/ --out cmp`` (reboundfit.run.batch) and fit.toml."""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

from reboundfit.campaign.write import write_critical_csv, write_drops_csv
from reboundfit.diagnostics import InputError
from reboundfit.outputs import MANIFEST_NAME, read_manifest
from reboundfit.params import PAPER
from reboundfit.report.batch_summary import SUMMARY_COLUMNS
from reboundfit.report.format import md_text
from reboundfit.run.batch import run_batch
from reboundfit.settings import read_settings
from reboundfit.simulation.closed_form import synthetic_campaign

ROOT = Path(__file__).resolve().parents[1]
FIT_PAGE = (ROOT / "docs" / "fit.md").read_text(encoding="utf-8")
INDENTERS = ("ball2", "ball3", "ball4", "ball6")


def write_sample(folder: Path, kw: float, seed: int, young_modulus: float = PAPER.young_modulus) -> Path:
    """A small closed-form campaign (four balls, talc, measured h_c) as the two CSVs of a sample folder."""
    params = replace(PAPER, kw=kw, young_modulus=young_modulus)
    c = synthetic_campaign(params, INDENTERS, clean_factors=(0.7, 1.5, 3.0, 6.0, 12.0), seed=seed)
    folder.mkdir(parents=True)
    d = c.drops
    inds = [c.indenters[n] for n in d.indenter]
    write_drops_csv(
        folder / "drops.csv",
        SimpleNamespace(
            indenter=list(d.indenter),
            surface=list(d.surface),
            diameter=[i.diameter for i in inds],
            mass=[i.mass for i in inds],
            measured_drop_height=list(d.drop_height),
            measured_rebound_height=list(d.rebound_height),
        ),
    )
    cr = c.critical
    write_critical_csv(
        folder / "critical_heights.csv",
        SimpleNamespace(
            indenter=list(cr.indenter),
            diameter=[c.indenters[n].diameter for n in cr.indenter],
            mass=[c.indenters[n].mass for n in cr.indenter],
            measured=list(cr.critical_height),
        ),
    )
    return folder


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> Path:
    """Three sample folders: A and B fit, 'broken $x$' has a drops file with a bad row."""
    base = tmp_path_factory.mktemp("batch")
    write_sample(base / "A", kw=35.0, seed=1)
    write_sample(base / "B", kw=50.0, seed=2, young_modulus=1.5e6)
    (base / "B" / "fit.toml").write_text("young_modulus = 1.5e6\n")
    bad = base / "broken $x$"
    bad.mkdir()
    (bad / "drops.csv").write_text(
        "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\nball3,,,clean,1oo,12\n"
    )
    return base


@pytest.fixture(scope="module")
def batch(samples):
    seen = []
    res = run_batch(
        [samples / "A", samples / "B", samples / "broken $x$"],
        samples / "cmp",
        progress=lambda done, total, r: seen.append((done, total, r.sample.name, r.ok)),
        formats=("png",),
    )
    return res, seen


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def test_two_reports_summary_rows_and_the_failure(batch, samples):
    res, seen = batch
    out = samples / "cmp"
    assert [(s.sample.name, s.ok) for s in res.samples] == [("A", True), ("B", True), ("broken $x$", False)]
    assert seen == [(1, 3, "A", True), (2, 3, "B", True), (3, 3, "broken $x$", False)]
    for name in ("A", "B"):
        assert (out / name / "report.json").is_file() and (out / name / "parameters.csv").is_file()
        assert read_manifest(out / name) is not None  # each sample folder is a normal report folder
    assert not (out / "broken $x$").exists()
    err = res.failed[0].error
    assert "row 1" in err and "drop_height_mm" in err
    cols, rows = read_rows(out / "summary.csv")
    assert tuple(cols) == SUMMARY_COLUMNS
    assert [r["sample"] for r in rows] == ["A", "B", "broken $x$"]
    assert rows[2]["error"] == err and rows[2]["alpha0"] == "" and rows[0]["error"] == ""
    # the numbers are each sample's joint fit, to the 15 significant digits the CSVs are written with
    for row, s in zip(rows[:2], res.samples[:2], strict=True):
        p = s.result.parameters
        for name in ("alpha0", "n", "kw", "w"):
            assert float(row[name]) == float(f"{p.loc[name, 'value']:.15g}")
            assert float(row[f"{name}_stderr"]) == float(f"{p.loc[name, 'stderr']:.15g}")
        for name in ("beta", "psi"):
            assert float(row[name]) == float(f"{p.loc[name, 'value']:.15g}")
        assert int(row["warnings"]) == len(json.loads((out / row["sample"] / "report.json").read_text())["warnings"])
    # B's fit.toml set E, and ⟨k·w⟩ recovers each sample's truth within 4 stderr
    assert res.samples[1].result.young_modulus == 1.5e6 and res.samples[0].result.young_modulus == PAPER.young_modulus
    for row, truth in zip(rows[:2], (35.0, 50.0), strict=True):
        assert abs(float(row["kw"]) - truth) < 4 * float(row["kw_stderr"])
    md = (out / "summary.md").read_text()
    assert md_text("broken $x$") in md and md_text(err) in md and "![comparison](comparison.png)" in md
    manifest = read_manifest(out)
    assert manifest["command"] == "fit"
    assert {"summary.csv", "summary.md", "comparison.png", "A/report.md", f"B/{MANIFEST_NAME}"} <= set(
        manifest["files"]
    )
    page = (out / "summary.html").read_text(encoding="utf-8")  # the table and the comparison figure, inlined
    assert "summary.html" in manifest["files"] and "A/report.html" in manifest["files"]
    assert page.count('<img src="data:image/png;base64,') == 1 and "broken $x$" in page and ' src="http' not in page
    assert sorted(p.name for p in samples.iterdir()) == ["A", "B", "broken $x$", "cmp"]  # no temp folder left


def test_comparison_figure_labels_are_mathtext_and_names_literal(batch):
    from reboundfit.report.batch_summary import comparison_figure

    res, _ = batch
    fig = comparison_figure(res.summary)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[0] == r"$\alpha_0$" and labels[1] == "$n$" and labels[2].startswith(r"$\langle k\,w\rangle$")
    ticks = [t.get_text() for t in fig.axes[-1].get_xticklabels()]
    assert ticks == ["A", "B", r"broken \$x\$"]  # $ escaped: mathtext does not parse a user's name


def test_fit_toml_keys_checked(tmp_path):
    f = tmp_path / "fit.toml"
    f.write_text("young_modulus = 2e6\npoisson = 0.49\nk = 1000\nprocedure_n = 0.6\nbootstrap = 10\nseed = 3\n")
    assert read_settings(f) == {
        "young_modulus": 2e6,
        "poisson": 0.49,
        "k": 1000.0,
        "procedure_n": 0.6,
        "bootstrap": 10,
        "seed": 3,
        "fix": {},
        "bounds": {},
    }
    for text, words in (
        ("young_modulos = 2e6\n", "young_modulos: unknown setting"),
        ("poisson = 0.7\n", "poisson: must be a Poisson's ratio"),
        ("bootstrap = -1\n", "bootstrap: must be a whole number with 0 <= value"),
        ("k = true\n", "k: must be a number"),
        ("young_modulus = \n", "not a valid TOML"),
    ):
        f.write_text(text)
        with pytest.raises(InputError, match=re.escape(words)):
            read_settings(f)


def test_bad_fit_toml_fails_that_sample_only(tmp_path):
    write_sample(tmp_path / "ok", kw=35.0, seed=4)
    write_sample(tmp_path / "bad", kw=35.0, seed=5)
    (tmp_path / "bad" / "fit.toml").write_text("poisson = 2\n")
    res = run_batch([tmp_path / "ok", tmp_path / "bad"], tmp_path / "cmp", plots=False)
    assert [s.ok for s in res.samples] == [True, False]
    assert "fit.toml: poisson:" in res.failed[0].error
    assert not (tmp_path / "cmp" / "comparison.png").exists()


def test_refusals_write_nothing(tmp_path, samples):
    with pytest.raises(InputError, match="not a folder"):
        run_batch([samples / "A", samples / "A" / "drops.csv"], tmp_path / "o")
    (tmp_path / "x" / "A").mkdir(parents=True)
    with pytest.raises(InputError, match="two samples named 'A'"):
        run_batch([samples / "A", tmp_path / "x" / "A"], tmp_path / "o")
    assert not (tmp_path / "o").exists()


def rebound(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_mixing_folders_and_files_is_refused(samples, tmp_path):
    r = rebound("fit", str(samples / "A"), str(samples / "B" / "drops.csv"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith("error: give either sample folders or CSV files, not both")
    assert not (tmp_path / "o").exists()


def test_documented_batch_example(tmp_path):
    """The batch example of docs/fit.md, verbatim in bash, next to the repository's sample_data: its printed output."""
    m = re.search(r"<!-- batch-example -->\n```bash\n(.+?)\n```\n\n.*?\n\n```console\n(.+?)```", FIT_PAGE, re.S)
    assert m, "docs/fit.md has no batch example"
    script, shown = m.group(1), m.group(2)
    (tmp_path / "sample_data").symlink_to(ROOT / "sample_data")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    r = subprocess.run(["bash", "-e", "-c", script], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 2, r.stderr  # one sample (empty) failed
    assert r.stdout + r.stderr == shown
    out = tmp_path / "cmp"
    assert (out / "soft" / "parameters.csv").is_file() and (out / "comparison.png").is_file()
    assert [row["sample"] for row in read_rows(out / "summary.csv")[1]] == ["empty", "soft", "stiff"]
    # the summary holds the sample report's numbers, to the 15 significant digits the CSVs are written with
    baseline = json.loads((out / "soft" / "report.json").read_text())["kw"]["value"]
    assert float(read_rows(out / "summary.csv")[1][1]["kw"]) == float(f"{baseline:.15g}")


def test_when_every_sample_fails_nothing_is_written(tmp_path):
    (tmp_path / "e1").mkdir()
    (tmp_path / "e2").mkdir()
    with pytest.raises(InputError, match=r"no sample could be fitted: e1: .*no CSV files.*; e2: "):
        run_batch([tmp_path / "e1", tmp_path / "e2"], tmp_path / "cmp")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e1", "e2"]
