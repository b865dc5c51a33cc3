"""``rebound fit … --notebook``: report.ipynb, executed headless (nbclient), rebuilds report.json's numbers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from reboundfit.report.format import format_pm
from reboundfit.report.json_report import JOINT_NAMES
from reboundfit.run.fit import run_fit

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = sorted((ROOT / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))
KEYS = ("value", "stderr", "ci_low", "ci_high")


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """The sample's report with its notebook (figures off: the notebook draws its own), run in its folder."""
    import nbclient
    import nbformat

    out = tmp_path_factory.mktemp("nb") / "rep"
    result = run_fit(SAMPLE, None, procedure_n=0.56)  # a setting off its default: the notebook must carry it
    result.write(out, plots=False, notebook=True)
    nb = nbformat.read(out / "report.ipynb", as_version=4)
    mp = pytest.MonkeyPatch()
    mp.setenv("JUPYTER_PLATFORM_DIRS", "1")  # jupyter_core's path migration warning
    try:
        nbclient.NotebookClient(
            nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(out)}}
        ).execute()
    finally:
        mp.undo()
    return result, out, nb, json.loads((out / "report.json").read_text(encoding="utf-8"))


def outputs(nb, kind: str) -> list:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if kind in (o.get("data") or {})]


def streams(nb) -> str:
    return "".join(o.text for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "stream")


def test_notebook_numbers_equal_report_json(executed):
    _result, _out, nb, rep = executed
    assert not [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    (numbers,) = [o.data["application/json"] for o in outputs(nb, "application/json")]
    for name in (*JOINT_NAMES, "n_from_psi", "n_from_beta"):  # exactly: the same inputs, settings and code
        assert numbers[name] == {k: rep[name].get(k) for k in KEYS}, name
    assert numbers["critical_height_m"] == {r["indenter"]: r["critical_height_m"] for r in rep["indenters"]}
    for key in ("chi2", "aic", "bic", "ndata"):
        assert numbers[key] == rep["joint_fit"][key]
    assert rep["config"]["procedure_n"] == 0.56
    assert numbers["procedure"] == rep["procedure"]  # the paper's procedure with the run's n = 0.56


def test_notebook_shows_every_number_figure_and_the_versions(executed):
    result, out, nb, rep = executed
    text = streams(nb)
    for name in JOINT_NAMES:  # to the digits report.md prints
        assert format_pm(rep[name]["value"], rep[name]["stderr"]) in text, name
    assert "every parameter equals report.json's" in text
    assert "procedure_n = 0.56" in text  # the run's settings, read back from fit.toml
    assert (out / "fit.toml").read_text(encoding="utf-8") == result.settings.to_toml()
    for w in rep["warnings"]:
        assert f"[{w['code']}]" in text
    for pkg, v in rep["provenance"]["versions"].items():
        if v:
            assert pkg in text and v in text
    assert "(the file the report read)" in text and "CHANGED" not in text
    assert len(outputs(nb, "image/png")) == 6  # every figure
    html = "".join(o.data["text/html"] for o in outputs(nb, "text/html"))
    assert "ball3" in html and "alpha0" in html  # the parameter and indenter tables
    assert "+/-" in text  # the correlated uvars


def rebound(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("-", "--notebook", "-o", "x"), "standard input"),
        (("--notebook", "--json"), "--out"),
        (("DIR", "--notebook"), "sample folders"),
    ],
)
def test_notebook_refuses_what_it_cannot_rebuild(tmp_path, args, words):
    args = tuple(str(tmp_path) if a == "DIR" else a for a in args)
    if "-" not in args and "DIR" not in args and str(tmp_path) not in args:
        args = (*map(str, SAMPLE), *args)
    r = rebound("fit", *args, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0], r.stderr
    assert not (tmp_path / "x").exists()


def test_the_library_refuses_a_notebook_of_a_dataframe(executed, tmp_path):
    from dataclasses import replace

    from reboundfit.diagnostics import InputError

    result = executed[0]
    with pytest.raises(InputError, match="drops DataFrame is not one"):
        replace(result, files=["drops DataFrame"]).write(tmp_path / "x", plots=False, notebook=True)
    assert not (tmp_path / "x").exists()


def test_cli_notebook_writes_the_notebook_and_its_settings(tmp_path):
    import nbformat

    r = rebound(
        "fit", *map(str, SAMPLE), "-o", "rep", "--notebook", "--no-plots", "--procedure-n", "0.56", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    assert "report.ipynb, fit.toml" in r.stdout
    out = tmp_path / "rep"
    nbformat.validate(nbformat.read(out / "report.ipynb", as_version=4))
    assert "procedure_n = 0.56" in (out / "fit.toml").read_text(encoding="utf-8")
    assert {"report.html", "parameters.tex", "report.ipynb", "fit.toml"} <= {p.name for p in out.iterdir()}
    again = rebound("fit", *map(str, SAMPLE), "-o", "rep", "--notebook", cwd=tmp_path)  # refused before the fit
    assert again.returncode == 2 and "--force" in again.stderr and "Traceback" not in again.stderr
    forced = rebound("fit", *map(str, SAMPLE), "-o", "rep", "--notebook", "--no-plots", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr  # report.ipynb and parameters.tex are rebound's own files
