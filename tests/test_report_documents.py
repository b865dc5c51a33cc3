"""report.json / report.md / figures of ``rebound fit``, run in-process (orchestration in core/fit.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from reboundfit.campaign.data import Campaign
from reboundfit.catalog import CATALOG
from reboundfit.equations.model import indenter_critical_height
from reboundfit.params import PAPER, load_parameters
from reboundfit.report.format import format_pm
from reboundfit.report.json_report import JOINT_NAMES
from reboundfit.run.fit import NothingFitted, run_fit
from reboundfit.simulation.closed_form import synthetic_campaign
from reboundfit.units import PARAMETERS

SAMPLE = sorted((Path(__file__).resolve().parents[1] / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))
FIGURES = (
    "fig4_rebound",
    "fig5_critical_height",
    "fig6_constant_curvature",
    "fig7_constant_mass",
    "fig8_master_curve",
    "residuals",
)


def write_csv(c: Campaign, folder: Path) -> list[Path]:
    """The campaign as the two CSV files ``rebound fit`` reads (mm, g)."""
    folder.mkdir(parents=True, exist_ok=True)
    d = c.drops
    lines = ["indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"]
    for name, s, h, hp in zip(d.indenter, d.surface, d.drop_height, d.rebound_height, strict=True):
        i = c.indenters[name]
        lines.append(
            f"{name},{float(i.diameter * 1e3)!r},{float(i.mass * 1e3)!r},{s},{float(h * 1e3)!r},{float(hp * 1e3)!r}"
        )
    files = [folder / "drops.csv"]
    files[0].write_text("\n".join(lines) + "\n")
    if len(c.critical):
        lines = ["indenter,diameter_mm,mass_g,critical_height_mm"]
        for name, hc in zip(c.critical.indenter, c.critical.critical_height, strict=True):
            lines.append(f"{name},,,{float(hc * 1e3)!r}")
        files.append(folder / "critical.csv")
        files[1].write_text("\n".join(lines) + "\n")
    return files


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample") / "rep"
    result = run_fit(SAMPLE, out, plots=False)
    return result, out, json.loads((out / "report.json").read_text())


def no_nan(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in report.json")

    return json.loads(text, parse_constant=refuse)


def test_report_json_has_every_field_in_si(sample):
    result, out, rep = sample
    no_nan((out / "report.json").read_text())
    for name in (*JOINT_NAMES, "n_from_psi", "n_from_beta"):
        assert {"value", "stderr"} <= set(rep[name]), name
        assert math.isfinite(rep[name]["value"]) and rep[name]["stderr"] > 0, name
    for name in JOINT_NAMES:
        assert rep[name]["unit"] == PARAMETERS[name].unit
        assert rep[name]["value"] == pytest.approx(result.joint.value(name), rel=1e-12)
        assert rep[name]["ci_low"] < rep[name]["value"] < rep[name]["ci_high"]
    assert rep["w"]["value"] == pytest.approx(rep["kw"]["value"] / 1440.0, rel=1e-12)
    assert rep["beta"]["value"] == pytest.approx((4 + 3 * rep["n"]["value"]) / 10, rel=1e-12)
    assert rep["psi"]["value"] == pytest.approx(-10 / (6 - 3 * rep["n"]["value"]), rel=1e-12)
    assert rep["n_from_psi"]["value"] == pytest.approx(result.procedure.n_from_psi.value)
    assert rep["n_from_beta"]["value"] == pytest.approx(result.procedure.n_from_beta.value)
    assert (rep["young_modulus"]["value"], rep["poisson"]["value"], rep["k"]["value"]) == (0.89e6, 0.5, 1440.0)


def test_indenters_list_measured_and_fitted_critical_heights(sample):
    _result, out, rep = sample
    rows = {r["indenter"]: r for r in rep["indenters"]}
    assert set(rows) == set(CATALOG)
    params = load_parameters(out / "report.json")
    for name, r in rows.items():
        assert r["diameter_m"] == pytest.approx(CATALOG[name].diameter)
        assert r["mass_kg"] == pytest.approx(CATALOG[name].mass)
        hc = r["critical_height_m"]
        assert 0.005 < hc["measured"] < 0.6
        assert hc["fitted"] == pytest.approx(indenter_critical_height(CATALOG[name], params), rel=1e-6)
        assert abs(math.log(hc["measured"] / hc["fitted"])) < 0.15  # 3 % noise on the measured h_c
    assert rows["ball3"]["critical_height_m"]["measured"] == pytest.approx(0.0863)  # sample_data value


def test_report_json_is_a_parameter_set_for_predict(sample):
    _result, out, rep = sample
    p = load_parameters(out / "report.json")
    assert (p.alpha0, p.n, p.kw) == (rep["alpha0"]["value"], rep["n"]["value"], rep["kw"]["value"])
    assert (p.young_modulus, p.poisson, p.k) == (0.89e6, 0.5, 1440.0)
    assert p.w == pytest.approx(rep["w"]["value"], rel=1e-12)


def test_sample_campaign_recovers_the_papers_parameters(sample):
    """The sample data are drawn from the paper's parameters: both analyses must find them again."""
    _result, _out, rep = sample
    for name, truth in (("alpha0", 0.625), ("n", 0.55), ("kw", 35.15)):
        assert abs(rep[name]["value"] - truth) < 3 * rep[name]["stderr"], name
    assert rep["n_from_beta"]["value"] == pytest.approx(0.55, abs=3 * rep["n_from_beta"]["stderr"])
    assert rep["n_from_psi"]["value"] == pytest.approx(0.55, abs=3 * rep["n_from_psi"]["stderr"])
    assert rep["procedure"]["kw"]["value"] == pytest.approx(35.15, rel=0.03)


def test_report_md_puts_both_analyses_side_by_side(sample):
    _result, out, rep = sample
    md = (out / "report.md").read_text()
    for heading in (
        "## Data",
        "## Results: the two analyses side by side",
        "## Critical heights per indenter",
        "## Warnings and notes",
    ):
        assert heading in md
    assert "| quantity | unit | A: paper's procedure | B: joint fit ± stderr | B: interval |" in md
    alpha_row = next(line for line in md.splitlines() if line.startswith("| α0 |"))
    assert format_pm(rep["alpha0"]["value"], rep["alpha0"]["stderr"]) in alpha_row
    assert format_pm(rep["procedure"]["alpha0"]["value"], rep["procedure"]["alpha0"]["stderr"]) in alpha_row
    for name in CATALOG:
        assert sum(line.startswith(f"| {name} |") for line in md.splitlines()) == 2  # data + h_c tables
    assert "projectile1, projectile2, projectile3, projectile4" in md  # left out of ψ, and said so
    assert "## Figures" not in md  # plots=False


@pytest.mark.parametrize(
    ("value", "stderr", "text"),
    [
        (0.62512, 0.00198, "0.6251 ± 0.0020"),
        (35.2869, 0.1523, "35.29 ± 0.15"),
        (-2.28974, 0.0069, "-2.2897 ± 0.0069"),
        (0.55, None, "0.55"),
        (None, 0.1, "—"),
        (408.31, 1.63, "408.3 ± 1.6"),
        (1.5e-18, 0.0, "1.5e-18"),
        (float("nan"), None, "—"),
    ],
)
def test_format_pm_rounds_to_the_stderr(value, stderr, text):
    assert format_pm(value, stderr) == text


def test_only_talc_fits_alpha0_and_warns_that_predict_falls_back(tmp_path):
    files = write_csv(synthetic_campaign(indenters=(), measured_critical=False, seed=3), tmp_path / "in")
    r = run_fit(files, tmp_path / "out", plots=False)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["alpha0"]["value"] == pytest.approx(0.625, abs=0.02) and rep["alpha0"]["fitted"]
    assert rep["kw"] is None and rep["n"] is None and rep["n_from_beta"]["value"] is None
    assert any("refuses it" in w["message"] and "kw" in w["message"] for w in rep["warnings"])
    p = load_parameters(tmp_path / "out" / "report.json")
    assert p.alpha0 == rep["alpha0"]["value"] and p.kw == PAPER.kw
    assert r.procedure.alpha0.value == pytest.approx(0.625, abs=0.02)


def test_single_indenter_reports_psi_undefined_and_skips_figures_it_cannot_draw(tmp_path):
    c = synthetic_campaign(indenters=("ball3",), talc_indenters=("ball3",), seed=5)
    files = write_csv(c, tmp_path / "in")
    r = run_fit(files, tmp_path / "out", plots=True)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["procedure"]["psi"]["value"] is None
    assert any("ψ undefined" in w["message"] for w in rep["warnings"])
    assert {
        "code": "figure_note",
        "message": "figures: fig6_constant_curvature not drawn: no two indenters with clean drops share a diameter",
    } in rep["warnings"]
    assert "fig6_constant_curvature" not in r.figure_files and "fig4_rebound" in r.figure_files
    assert (tmp_path / "out" / "figures" / "fig4_rebound.png").exists()


def test_nothing_fitted_raises_and_writes_nothing(tmp_path):
    f = tmp_path / "stuck.csv"
    f.write_text("indenter,surface,drop_height_mm,rebound_height_mm\nball3,clean,50,0\nball3,clean,60,0\n")
    with pytest.raises(NothingFitted, match="nothing could be fitted"):
        run_fit([f], tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_custom_k_young_modulus_and_poisson_reach_the_report(tmp_path):
    files = write_csv(synthetic_campaign(indenters=("ball2", "ball5"), seed=2), tmp_path / "in")
    run_fit(files, tmp_path / "out", plots=False, k=1000.0, young_modulus=1.2e6, poisson=0.45)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["w"]["value"] == pytest.approx(rep["kw"]["value"] / 1000.0, rel=1e-12)
    p = load_parameters(tmp_path / "out" / "report.json")
    assert (p.k, p.young_modulus, p.poisson) == (1000.0, 1.2e6, 0.45)


def small_campaign_files(tmp_path) -> list[Path]:
    c = synthetic_campaign(
        indenters=("ball3", "ball6", "projectile1", "projectile3", "projectile4"),
        clean_factors=(0.6, 1.5, 3.0, 8.0),
        talc_heights=(0.05, 0.2, 0.6),
        seed=11,
    )
    return write_csv(c, tmp_path / "in")


def check_figures(folder: Path, names=FIGURES) -> None:
    for name in names:
        png = (folder / f"{name}.png").read_bytes()
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 20_000, name
        svg = (folder / f"{name}.svg").read_text()
        assert svg.lstrip().startswith("<?xml") and "<dc:date>" not in svg, name


def test_figures_are_the_same_files_run_after_run(tmp_path):
    files = small_campaign_files(tmp_path)
    a = run_fit(files, tmp_path / "seq", formats=("png", "svg"))
    b = run_fit(files, tmp_path / "par", formats="png,svg")
    assert list(a.figure_files) == list(b.figure_files) == list(FIGURES)
    check_figures(tmp_path / "seq" / "figures")
    check_figures(tmp_path / "par" / "figures")
    # The same figure from either path is the same SVG (deterministic, no dates).
    for name in FIGURES:
        assert (tmp_path / "seq/figures" / f"{name}.svg").read_bytes() == (
            tmp_path / "par/figures" / f"{name}.svg"
        ).read_bytes(), name
    md = (tmp_path / "par" / "report.md").read_text()
    for name in FIGURES:
        assert f"![{name}](figures/{name}.png)" in md and f"(figures/{name}.svg)" in md


def test_heights_spanning_four_decades(tmp_path):
    heights = tuple(np.geomspace(1e-3, 10.0, 13))  # 1 mm to 10 m
    c = synthetic_campaign(
        indenters=("ball1", "ball6", "projectile4"),
        clean_heights=heights,
        max_height=10.0,
        talc_heights=(1e-3, 0.1, 10.0),
        seed=7,
    )
    r = run_fit(write_csv(c, tmp_path / "in"), tmp_path / "out", formats=("png", "svg"))
    assert r.joint.success
    assert r.procedure.beta.value == pytest.approx(0.565, abs=0.05)
    assert set(r.figure_files) >= {"fig4_rebound", "fig5_critical_height", "fig8_master_curve", "residuals"}
    check_figures(tmp_path / "out" / "figures", list(r.figure_files))


def test_a_joint_fit_that_did_not_converge_is_reported_not_crashed(sample, tmp_path):
    """Every stderr, interval and correlation of the joint fit may be None (lmfit guards): the report says so."""
    import copy
    from dataclasses import replace

    from reboundfit.report.json_report import report_dict
    from reboundfit.report.markdown import render_markdown
    from reboundfit.report.terminal import format_summary

    result, _out, _rep = sample
    failed = copy.copy(result)
    j = result.joint
    failed.joint = replace(
        j,
        success=False,
        message="maximum number of function evaluations exceeded",
        correlation=None,
        free_hc=None,
        chi2_red=None,
        parameters={k: replace(p, stderr=None, ci_low=None, ci_high=None) for k, p in j.parameters.items()},
        indenters=[replace(i, critical_height_fitted_stderr_m=None) for i in j.indenters],
    )
    rep = report_dict(failed)
    json.dumps(rep, allow_nan=False)
    assert rep["alpha0"]["stderr"] is None and rep["alpha0"]["value"] is not None
    assert {
        "code": "fit_failed",
        "message": "joint fit did not succeed: maximum number of function evaluations exceeded",
    } in rep["warnings"]
    assert "NOT converged" in format_summary(failed)
    assert "success: False" in render_markdown(failed, rep)
