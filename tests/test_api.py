"""The notebook API (reboundfit.fit / predict / simulate): the documented example (docs/notebook.md),
DataFrames through the reader's checks, typed results, and figures that leave matplotlib's global state alone."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import reboundfit
from reboundfit.diagnostics import InputError
from reboundfit.run.fit import run_fit

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"
LIBRARY_PAGE = (ROOT / "docs" / "notebook.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def frames():
    return pd.read_csv(SAMPLE / "drops.csv"), pd.read_csv(SAMPLE / "critical_heights.csv")


@pytest.fixture(scope="module")
def result(frames):
    return reboundfit.fit(*frames)


def test_the_documented_library_example_runs(tmp_path, monkeypatch):
    code = re.search(r"<!-- library-example -->\n```python\n(.+?)```", LIBRARY_PAGE, re.S).group(1)
    (tmp_path / "sample_data").symlink_to(ROOT / "sample_data")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "docs/notebook.md", "exec"), ns)
    r = ns["result"]
    assert f"{r.parameters.loc['n', 'value']:.4f} ± {r.parameters.loc['n', 'stderr']:.4f}" == "0.5515 ± 0.0044"
    assert round(r.parameters.loc["n_from_psi", "value"], 3) == 0.552
    assert round(ns["pred"].critical_height, 4) == 0.0839
    assert (tmp_path / "my-report" / "report.json").exists() and (tmp_path / "my-report" / "figures").is_dir()
    assert len(ns["sim"].drops) > 100


def test_a_dataframe_gives_the_same_fit_as_the_files(result):
    files = run_fit(sorted(SAMPLE.glob("*.csv")), None)
    p = result.parameters
    assert list(p.index) == [
        *("alpha0", "n", "kw", "w", "beta", "psi", "resilience_percent", "restitution", "n_from_psi", "n_from_beta")
    ]
    assert list(p.columns) == ["value", "stderr", "ci_low", "ci_high", "unit", "fitted", "reason"]
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):
        assert p.loc[name, "value"] == files.joint.value(name)
        assert p.loc[name, "stderr"] == files.joint.stderr(name)
    assert p.loc["n_from_beta", "value"] == files.procedure.n_from_beta.value
    assert p.loc["kw", "unit"] == "J m^-(2+n) s^n" and bool(p.loc["kw", "fitted"]) and not p.loc["w", "fitted"]
    ind = result.indenters
    assert len(ind) == 10 and ind.loc["ball3", "hc_measured_m"] == pytest.approx(0.0863)
    assert result.to_dict()["alpha0"]["value"] == files.to_dict()["alpha0"]["value"]
    assert "<table" in result._repr_html_()


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [
        ("drop_height_mm", -3.0, "drop height must be > 0"),
        ("surface", "sand", "surface"),
        ("rebound_height_mm", "high", "rebound_height_mm"),
    ],
)
def test_a_bad_dataframe_cell_is_located_by_row_and_column(frames, column, value, message):
    bad = frames[0].copy()
    bad[column] = bad[column].astype(object)
    bad.loc[5, column] = value
    with pytest.raises(InputError) as err:
        reboundfit.fit(bad, frames[1])
    text = str(err.value)
    assert "drops DataFrame" in text and "row 6" in text and message in text, text


def test_a_nan_rebound_is_a_drop_not_measured_not_an_error(frames):
    bad = frames[0].copy()
    bad["rebound_height_mm"] = bad["rebound_height_mm"].astype(object)
    bad.loc[5, "rebound_height_mm"] = float("nan")  # an empty cell: not measured (0 would be stuck)
    rep = reboundfit.fit(bad, frames[1]).to_dict()
    notes = [w["message"] for w in rep["warnings"] if w["code"] == "input_note"]
    assert any("drops DataFrame row 6: not measured" in m for m in notes), notes


def test_a_missing_column_and_a_wrong_type_are_refused(frames):
    with pytest.raises(InputError, match="missing required column"):
        reboundfit.fit(frames[0].drop(columns=["drop_height_mm"]))
    with pytest.raises(InputError, match="expected a path or a pandas DataFrame"):
        reboundfit.fit(42)
    with pytest.raises(InputError, match="bootstrapp: unknown setting"):
        reboundfit.fit(frames[0], bootstrapp=10)


def test_each_warning_once_with_a_code(tmp_path, result):
    rep = result.to_dict()
    assert all(set(w) == {"code", "message"} for w in rep["warnings"])
    assert sum("duplicate" in w["message"] for w in rep["warnings"]) == 1
    assert {
        "code": "duplicate_rows",
        "message": "1 duplicate drop row(s) kept as repeated measurements: drops DataFrame row 194 = row 193",
    } in rep["warnings"]
    assert len({(w["code"], w["message"]) for w in rep["warnings"]}) == len(rep["warnings"])
    result.write(tmp_path / "out", plots=False)
    md = (tmp_path / "out" / "report.md").read_text()
    assert "- **duplicate_rows**: 1 duplicate drop row(s)" in md


def test_figures_leave_matplotlib_global_state_alone(result, tmp_path):
    import matplotlib
    from matplotlib.figure import Figure

    before = dict(matplotlib.rcParams)
    backend = matplotlib.rcParams._get_backend_or_none()
    with matplotlib.rc_context({"font.size": 17.0, "axes.grid": False}):
        inside = dict(matplotlib.rcParams)
        figs = result.figures()
        result.write(tmp_path / "out")
        assert dict(matplotlib.rcParams) == inside
    assert dict(matplotlib.rcParams) == before
    assert matplotlib.rcParams._get_backend_or_none() == backend
    assert set(figs) == set(result.figure_files) and all(isinstance(f, Figure) for f in figs.values())
    # the user's font size of 17, not the CLI's house style, is in the library's figures
    assert figs["fig5_critical_height"].axes[0].xaxis.label.get_fontsize() == 17.0


def test_import_reboundfit_loads_no_heavy_library():
    heavy = "('numpy', 'pandas', 'matplotlib', 'lmfit', 'scipy')"
    code = f"import sys, reboundfit; print(sorted(m for m in {heavy} if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"
    # The API names resolve on first use.
    code = "import reboundfit; print(reboundfit.fit.__module__, reboundfit.FitResult.__name__)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.split() == ["reboundfit.api", "FitResult"]


HOSTILE = ("a|b", "<script>alert(1)</script>", "[x](javascript:alert(1))", "tick`code`", r"a$\frac{$b")


def test_hostile_indenter_names_are_shown_literally(tmp_path):
    rows = ["indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"]
    rng = np.random.default_rng(1)
    for i, name in enumerate(HOSTILE):
        d, m = 4.0 + i, 0.26 * (1 + i) ** 3
        for h in (20, 60, 150, 400):
            rows.append(f'"{name}",{d},{m},talc,{h},{0.625 * h * (1 + 0.01 * rng.standard_normal()):.3f}')
        for h in (80, 160, 320, 640, 1280):
            rows.append(f'"{name}",{d},{m},clean,{h},{max(0.0, 0.6 * h - 25 * (1 + i)):.3f}')
    f = tmp_path / "drops.csv"
    f.write_text("\n".join(rows) + "\n")
    r = reboundfit.fit(pd.read_csv(f))
    r.write(tmp_path / "out", formats=("png", "svg"))  # every name drawn, "$" included, without a TeX error
    md = (tmp_path / "out" / "report.md").read_text()
    assert "<script>" not in md and "&lt;script&gt;" in md
    assert re.search(r"(?<!\\)\]\(javascript:", md) is None and r"\[x\](javascript:alert(1))" in md
    assert "a\\|b" in md and "tick\\`code\\`" in md
    for line in md.splitlines():
        if line.startswith("| a"):
            assert line.count(" | ") == line.replace("\\|", "").count(" | ")  # no extra cell
    svg = (tmp_path / "out" / "figures" / "fig4_rebound.svg").read_text()
    assert "a$\\frac{$b" in svg  # drawn literally (svg.fonttype none keeps the text)


def test_predict_takes_a_report_json_or_the_papers_parameters(tmp_path, result):
    result.write(tmp_path / "rep", plots=False)
    a = reboundfit.predict(ball=3, params=tmp_path / "rep" / "report.json")
    b = reboundfit.predict(ball=3, params=result)
    assert a.critical_height == pytest.approx(b.critical_height, rel=1e-12)
    paper = reboundfit.predict(diameter_mm=4, mass_g=0.262)
    assert paper.critical_height == pytest.approx(reboundfit.predict(ball=3).critical_height, rel=1e-3)
    assert list(paper.table.columns) == ["drop_height_m", "rebound_height_m", "ratio", "stuck"]
    with pytest.raises(reboundfit.ReboundError, match="exactly one"):
        reboundfit.predict(ball=3, projectile=2)


def test_simulate_takes_a_path_toml_text_or_a_dict():
    path = ROOT / "sample_data" / "scenes" / "hertz_elastic.toml"
    text = path.read_text()
    runs = [reboundfit.simulate(path), reboundfit.simulate(str(path)), reboundfit.simulate(text)]
    runs.append(reboundfit.simulate(tomllib.loads(text)))
    for run in runs:
        assert list(run.drops["drop_height_m"]) == pytest.approx([0.01, 0.1, 1.0])
        assert run.drops["rebound_height_m"].to_numpy() == pytest.approx(run.drops["drop_height_m"].to_numpy())
        json.dumps(run.to_dict())
    with pytest.raises(InputError, match="malformed TOML"):
        reboundfit.simulate("[rubber]\nyoung_modulus = = 3\n")


# --- the API keeps its promises (issue: the house, second pass) -------------------------------------


def test_fit_of_a_simulation_fits_the_measured_heights():
    run = reboundfit.simulate(ROOT / "sample_data" / "scenes" / "paper_campaign.toml")
    drops = run.drops
    assert {"drop_height_m", "rebound_height_m", "true_drop_height_m", "true_rebound_height_m"} <= set(drops)
    assert not np.array_equal(drops["rebound_height_m"], drops["true_rebound_height_m"])  # the noise is in
    r = reboundfit.fit(drops, run.critical)
    # The noise-free heights gave alpha0 = 0.625 ± 6e-6 and chi2_red = 1e-9: the measured ones scatter.
    assert r.joint.chi2_red > 0.3 and r.joint.parameters["alpha0"].stderr > 1e-4


def test_short_repr_and_lmfit_style_html(result):
    text = repr(result)
    assert len(text) <= 2000 and text.startswith("<FitResult: rebound fit of")
    for words in ("method: joint maximum likelihood", "χ²", "AIC", "correlations:", "warnings (", "α0"):
        assert words in text, words
    page = result._repr_html_()
    for words in ("method:", "fit statistics", "AIC", "correlations", "<code>duplicate_rows</code>"):
        assert words in page, words
    p = reboundfit.predict(ball=3)
    s = reboundfit.simulate(ROOT / "sample_data" / "scenes" / "paper_campaign.toml")
    for obj in (p, s):
        assert len(repr(obj)) <= 2000 and obj._repr_html_().startswith("<pre>")
    assert "h_c = 84.13 mm" in repr(p)


def test_dir_lists_the_lazy_names():
    assert {"fit", "predict", "simulate", "FitResult", "__version__"} <= set(dir(reboundfit))


def test_report_files_have_a_schema_version_short_floats_and_plain_quotes(tmp_path, frames):
    drops = frames[0].copy()
    drops.loc[drops.index[:4], "indenter"] = "Bob's ball"
    r = reboundfit.fit(drops, frames[1])
    r.write(tmp_path / "rep", plots=False)
    rep = json.loads((tmp_path / "rep" / "report.json").read_text(encoding="utf-8"))
    assert rep["schema_version"] == "1.0"
    for name in ("indenters.csv", "parameters.csv", "residuals.csv"):
        text = (tmp_path / "rep" / name).read_text(encoding="utf-8")
        assert not re.search(r"\d\.\d*0000000\d", text) and not re.search(r"\d\.\d*9999999\d", text), name
    md = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    assert "Bob's ball" in md and "&#x27;" not in md
