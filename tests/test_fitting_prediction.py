"""Thornton & Ning beside the paper's h_c: predict (library, text, --json) and the fit report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reboundfit import catalog
from reboundfit.cli.app import register_commands
from reboundfit.equations import peers
from reboundfit.fitting.prediction import predict, thornton_ning
from reboundfit.params import PAPER

app = register_commands()


def _equation_values(ind, params):
    es = peers.reduced_modulus(params.young_modulus, params.poisson)
    vs = peers.thornton_ning_sticking_velocity(params.kw / params.k, ind.radius, ind.mass, es)
    return float(vs), float(peers.thornton_ning_critical_height(params.kw / params.k, ind.radius, ind.mass, es))


@pytest.mark.parametrize("name", list(catalog.CATALOG))
def test_prediction_carries_the_equation_modules_threshold(name):
    ind = catalog.CATALOG[name]
    pred = predict(ind, PAPER)
    vs, htn = _equation_values(ind, PAPER)
    tn = pred.thornton_ning
    assert tn.sticking_velocity == pytest.approx(vs, rel=1e-12)
    assert tn.critical_height == pytest.approx(htn, rel=1e-12)
    assert tn.critical_height == pytest.approx(tn.sticking_velocity**2 / (2 * 9.80665), rel=1e-12)
    # the paper's h_c is 10^5-10^6 times higher for every Table I indenter (README, models side by side)
    assert 3e5 < pred.critical_height / tn.critical_height < 1.2e6


def test_ball3_hand_values():
    # v_s = 1.84 (w^5 / (rho^3 E*^2 R^5))^(1/6) by hand for ball 3 on the paper's rubber
    ind = catalog.ball(3)
    w, es = 35.15 / 1440, 0.89e6 / (1 - 0.25)
    rho = ind.mass / (4 / 3 * math.pi * ind.radius**3)
    vs = 1.84 * (w**5 / (rho**3 * es**2 * ind.radius**5)) ** (1 / 6)
    tn = thornton_ning(ind, young_modulus=0.89e6, poisson=0.5, w=w)
    assert tn.sticking_velocity == pytest.approx(vs, rel=1e-12)
    assert tn.sticking_velocity == pytest.approx(1.581e-3, rel=1e-3)
    assert tn.restitution([tn.critical_height * 4])[0] == pytest.approx(math.sqrt(1 - 1 / 4), rel=1e-12)
    assert tn.restitution([tn.critical_height * 0.5])[0] == 0.0


def test_predict_json_shape_and_unchanged_critical_height():
    res = CliRunner().invoke(app, ["predict", "--ball", "3", "--json", "--height", "100", "--height", "200"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    ind = catalog.ball(3)
    vs, htn = _equation_values(ind, PAPER)
    from reboundfit.equations.model import indenter_critical_height

    assert d["critical_height_m"] == pytest.approx(indenter_critical_height(ind, PAPER), rel=1e-12)
    tn = d["peers"]["thornton_ning"]
    assert {"sticking_velocity_m_s", "critical_height_m"} <= set(tn)
    assert tn["sticking_velocity_m_s"] == pytest.approx(vs, rel=1e-12)
    assert tn["critical_height_m"] == pytest.approx(htn, rel=1e-12)
    assert [p["drop_height_m"] for p in tn["restitution"]] == pytest.approx([0.1, 0.2])
    for p in tn["restitution"]:
        assert p["e"] == pytest.approx(math.sqrt(1 - htn / p["drop_height_m"]), rel=1e-12)


def test_predict_text_shows_the_threshold(tmp_path):
    plot = tmp_path / "p.png"
    res = CliRunner().invoke(app, ["predict", "--ball", "3", "--plot", str(plot)])
    assert res.exit_code == 0, res.output
    _, htn = _equation_values(catalog.ball(3), PAPER)
    assert "Thornton & Ning" in res.output
    assert f"h_TN = v_s²/(2g) = {htn * 1e6:.4g} µm" in res.output
    assert "e_TN(v)" in res.output
    assert plot.stat().st_size > 0


def test_fit_report_per_indenter_table_has_the_threshold():
    from reboundfit.run.fit import run_fit
    from reboundfit.simulation.closed_form import sample_like_campaign

    result = run_fit(sample_like_campaign(), out=None, plots=False)
    rep = result.to_dict()
    pset = result.joint_parameter_set()
    for row in rep["indenters"]:
        tn = row["peers"]["thornton_ning"]
        ind = result.campaign.indenters[row["indenter"]]
        vs, htn = _equation_values(ind, pset)
        assert tn["sticking_velocity_m_s"] == pytest.approx(vs, rel=1e-12)
        assert tn["critical_height_m"] == pytest.approx(htn, rel=1e-12)
        assert tn["w_source"] == "joint fit"
    frame = result.indenters
    assert "hc_thornton_ning_m" in frame.columns
    from reboundfit.report.markdown import render_markdown

    md = render_markdown(result)
    assert "Thornton–Ning v_s [mm/s]" in md and "h_TN [µm]" in md


def test_predict_params_of_a_power_fit_uses_its_alpha0_v(tmp_path, run_rebound):
    """A report fitted with --alpha0 power is predicted with its α0(v), never silently with a constant α0."""
    import json

    from reboundfit.params import rate_of_report

    sample = Path(__file__).resolve().parents[1] / "sample_data" / "synthetic_paper_campaign"
    out = tmp_path / "power"
    code, _, err = run_rebound(
        ["fit", sample / "drops.csv", sample / "critical_heights.csv", "--alpha0", "power", "--no-plots", "-o", out]
    )
    assert code == 0, err
    m, v_ref = rate_of_report(out / "report.json")
    code, text, err = run_rebound(["predict", "--ball", "3", "--params", out / "report.json", "--json"])
    assert code == 0, err
    rate = json.loads(text)["alpha0_rate"]
    assert rate["m"] == m and rate["v_ref_m_s"] == v_ref
    assert "no interval" in err  # its covariance has no row for m, and it says so
