"""Issue 8: the estimated error model, warnings with codes, fix/bound/config, provenance, propagation.

Every warning code has a campaign made to trigger it; the bundled sample triggers none of the alarming ones.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from reboundfit.equations.model import indenter_critical_height
from reboundfit.fitting.joint import fit_joint
from reboundfit.params import PAPER
from reboundfit.run.fit import run_fit
from reboundfit.simulation.closed_form import synthetic_campaign

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = sorted(str(p) for p in (ROOT / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))
ALARMING = ("procedure_n_mismatch", "alpha0_conflict", "model_inadequate", "underdetermined", "at_bound")
TRUTH = {"alpha0": 0.625, "n": 0.55, "kw": 35.15}


def codes(result) -> list[str]:
    return [w["code"] for w in result.to_dict()["warnings"]]


def fit(campaign, **kw):
    return run_fit(campaign, None, plots=False, files=["synthetic"], **kw)


@pytest.fixture(scope="module")
def sample():
    return run_fit(SAMPLE, None, plots=False)


def test_the_sample_triggers_no_alarm_and_recovers_the_truth(sample):
    assert not set(codes(sample)) & set(ALARMING), codes(sample)
    rep = sample.to_dict()
    for name, true in TRUTH.items():
        p = rep[name]
        assert p["ci_low"] <= true <= p["ci_high"], (name, p)
        assert abs(p["value"] - true) <= 3 * p["stderr"], (name, p)


def test_the_error_model_is_estimated_and_reported(sample):
    em = sample.to_dict()["error_model"]
    assert em["kind"] == "estimated"
    # the sample was drawn with 1 mm + 3 %: both are recovered within their stated uncertainty
    assert abs(em["sigma_abs_m"]["value"] - 1e-3) < 3 * em["sigma_abs_m"]["stderr"]
    assert abs(em["sigma_rel"]["value"] - 0.03) < 3 * em["sigma_rel"]["stderr"]
    assert em["critical_rel"] == {"value": 0.03, "from_repeats": False, "dof": 0}
    md = __import__("reboundfit.report.markdown", fromlist=["render_markdown"]).render_markdown(sample).split("\n")
    assert any(line.startswith("**Error model** (estimated from the data") for line in md)


def test_sigma_can_be_held_and_fixed():
    c = synthetic_campaign(PAPER, ("ball2", "ball4", "ball6"), seed=11)
    held = fit_joint(c, sigma_abs=2e-3, compare_free_hc=False).to_dict()["error_model"]
    assert held["kind"] == "estimated" and held["sigma_abs_m"] == {"value": 2e-3, "stderr": None, "fitted": False}
    assert held["sigma_rel"]["fitted"] and held["sigma_rel"]["stderr"] > 0
    fixed = fit_joint(c, error_model="fixed", compare_free_hc=False).to_dict()["error_model"]
    assert fixed["kind"] == "fixed" and fixed["sigma_rel"]["value"] == 0.03


def test_the_estimated_sigma_follows_the_noise():
    from reboundfit.fitting.likelihood import ErrorModel

    noisy = ErrorModel(rebound_abs=0.5e-3, rebound_rel=0.08)
    c = synthetic_campaign(PAPER, ("ball2", "ball4", "ball6"), repeats=2, errors=noisy, seed=12)
    em = fit_joint(c, compare_free_hc=False).to_dict()["error_model"]
    assert abs(em["sigma_rel"]["value"] - 0.08) < 3 * em["sigma_rel"]["stderr"]


def test_critical_sigma_from_repeats():
    from reboundfit.fitting.likelihood import critical_rel_from_repeats

    rel, dof = critical_rel_from_repeats(["a", "a", "b", "b", "c"], [1.0, math.e**0.1, 2.0, 2.0 * math.e**0.1, 5.0])
    assert dof == 2 and rel == pytest.approx(math.sqrt(2 * 0.005 / 2))


def test_procedure_n_mismatch_and_auto():
    soft = replace(PAPER, n=0.3, alpha0=0.7, kw=20.0)
    c = synthetic_campaign(soft, seed=3)
    r = fit(c)
    assert "procedure_n_mismatch" in codes(r)
    auto = fit(c, procedure_n="auto")
    assert "procedure_n_mismatch" not in codes(auto)
    assert auto.procedure.n_assumed == pytest.approx(r.procedure.n_from_psi.value)
    # with n from ψ the procedure's ⟨k·w⟩ is no longer biased low
    assert abs(auto.procedure.kw.value - 20.0) < abs(r.procedure.kw.value - 20.0)


def test_alpha0_conflict_joint_against_talc():
    c = synthetic_campaign(PAPER, seed=4)
    d = c.drops
    y = np.where(d.surface == "talc", d.rebound_height * 1.08, d.rebound_height)
    r = fit(replace(c, drops=replace(d, rebound_height=y)))
    msgs = [w["message"] for w in r.to_dict()["warnings"] if w["code"] == "alpha0_conflict"]
    assert any(m.startswith("the joint fit's alpha0") for m in msgs), msgs


def test_model_inadequate_names_the_trend_test():
    c = synthetic_campaign(PAPER, seed=4)
    d = c.drops
    hc = np.array([indenter_critical_height(c.indenters[nm], PAPER) for nm in d.indenter])
    y = np.where(d.surface == "clean", d.rebound_height * (d.drop_height / hc) ** 0.08, d.rebound_height)
    r = fit(replace(c, drops=replace(d, rebound_height=np.minimum(y, 0.99 * d.drop_height))))
    msgs = [w["message"] for w in r.to_dict()["warnings"] if w["code"] == "model_inadequate"]
    assert any("residual-trend test" in m for m in msgs), msgs


def test_unidentifiable_values_are_null():
    c = synthetic_campaign(
        PAPER, ("ball3",), clean_heights=[0.3], repeats=6, talc_indenters=(), measured_critical=False, seed=5
    )
    r = fit(c)
    rep = r.to_dict()
    assert rep["alpha0"] is None and rep["kw"] is None
    msgs = [w["message"] for w in rep["warnings"] if w["code"] == "underdetermined"]
    assert any("alpha0 cannot be identified" in m for m in msgs)
    assert any("error model could not be estimated" in m for m in msgs)
    assert rep["error_model"]["kind"] == "fixed"


def test_fix_and_bound_report_held_and_at_bound():
    r = run_fit(SAMPLE, None, plots=False, fix={"n": 0.55, "sigma_rel": 0.03}, bounds={"alpha0": (0.5, 0.62)})
    rep = r.to_dict()
    assert rep["n"]["value"] == 0.55 and rep["n"]["fitted"] is False and rep["n"]["stderr"] is None
    assert rep["error_model"]["sigma_rel"] == {"value": 0.03, "stderr": None, "fitted": False}
    # alpha0 at the user's bound 0.62: a number at a bound is reported null, with the reason (issue 18)
    assert rep["alpha0"] is None and rep["null_reasons"]["alpha0"].startswith("at_bound")
    assert "0.62" in rep["null_reasons"]["alpha0"]
    assert any(w["code"] == "at_bound" and w["message"].startswith("joint fit: alpha0") for w in rep["warnings"])
    assert rep["config"]["parameters"] == {
        "alpha0": {"min": 0.5, "max": 0.62},
        "n": {"value": 0.55, "vary": False},
        "sigma_rel": {"value": 0.03, "vary": False},
    }


def test_config_round_trip_through_toml(tmp_path):
    from reboundfit.settings import read_settings, to_toml

    first = run_fit(
        SAMPLE,
        None,
        plots=False,
        young_modulus=1.0e6,
        procedure_n="auto",
        fix={"kw": 35.0},
        bounds={"n": (0.3, 0.8), "sigma_abs": (0.5e-3, None)},
    ).to_dict()
    path = tmp_path / "fit.toml"
    path.write_text(to_toml(first["config"]), encoding="utf-8")
    assert read_settings(path)["fix"] == {"kw": 35.0}
    again = run_fit(SAMPLE, None, plots=False, config=path).to_dict()
    assert again["config"] == first["config"]
    for key in ("alpha0", "n", "kw", "error_model", "young_modulus"):
        assert again[key] == first[key], key
    assert again["procedure"]["n_assumed"] == first["procedure"]["n_assumed"] != 0.55
    # an argument other than its default overrides the file
    over = run_fit(SAMPLE, None, plots=False, config=path, young_modulus=0.9e6).to_dict()
    assert over["config"]["young_modulus"] == 0.9e6


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ('young_modulus = "a"\n', "young_modulus"),
        ("colour = 1\n", "colour: unknown setting"),
        ("[parameters.q]\nvalue = 1\n", "parameters.q"),
        ("[parameters.n]\nvary = false\n", "parameters.n: vary = false needs a value"),
        ("[parameters.n]\nmin = 'x'\n", "parameters.n.min"),
        ("bootstrap = [\n", "not a valid TOML"),
    ],
)
def test_config_errors_name_file_and_key(tmp_path, text, where):
    from reboundfit.diagnostics import InputError
    from reboundfit.settings import read_settings

    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.toml") as exc:
        read_settings(path)
    assert where in str(exc.value)


def test_cli_fix_bound_and_config(tmp_path):
    import json

    from typer.testing import CliRunner

    from reboundfit.cli.app import register_commands

    app = register_commands()

    runner = CliRunner()
    out = tmp_path / "o"
    r = runner.invoke(app, ["fit", *SAMPLE, "--out", str(out), "--no-plots", "--fix", "n=0.55", "--bound", "kw=30:"])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert rep["config"]["parameters"] == {"n": {"value": 0.55, "vary": False}, "kw": {"min": 30.0}}
    bad = runner.invoke(app, ["fit", *SAMPLE, "--out", str(tmp_path / "p"), "--fix", "zz=1"])
    assert bad.exit_code == 2 and "--fix zz" in bad.output


def test_the_procedure_from_one_file_brackets_every_h_c():
    r = run_fit(SAMPLE[1:], None, plots=False)  # drops.csv alone
    assert r.campaign.critical.critical_height.size == 0
    p = r.procedure
    rows = {row["indenter"]: row["critical_height_m"] for row in r.to_dict()["indenters"]}
    for name, (lo, hi) in p.brackets.items():
        assert rows[name]["bracket"] == [lo, hi] and lo <= hi
        # the true h_c (the joint fit of the full sample, to 1 %) lies in or near the bracket
        assert lo * 0.9 <= rows[name]["fitted"] <= hi * 1.1
    assert len(p.brackets) == 10
    for est, true in ((p.kw, 35.15), (p.n_from_psi, 0.55), (p.n_from_beta, 0.55)):
        assert est.value is not None and abs(est.value - true) < 3 * est.stderr, (est, true)


def test_provenance_hashes_rows_and_versions(sample):
    import hashlib
    import sys

    prov = sample.to_dict()["provenance"]
    assert prov["created_utc"].endswith("Z") and prov["command"] == list(sys.argv)
    assert set(prov["versions"]) == {"python", "reboundfit", "numpy", "scipy", "lmfit", "matplotlib", "pandas", "typer"}
    by_path = {Path(i["path"]).name: i for i in prov["inputs"]}
    assert by_path["drops.csv"]["rows"] == 252 and by_path["critical_heights.csv"]["rows"] == 10
    for path in SAMPLE:
        assert by_path[Path(path).name]["sha256"] == hashlib.sha256(Path(path).read_bytes()).hexdigest()
    from reboundfit.report.markdown import render_markdown

    md = render_markdown(sample)
    assert "## Provenance" in md and by_path["drops.csv"]["sha256"] in md


def test_predict_params_propagates_the_covariance(sample, tmp_path):
    import json

    from typer.testing import CliRunner

    from reboundfit.cli.app import register_commands

    app = register_commands()

    rep = sample.to_dict()
    cov = rep["covariance"]
    assert cov["names"] == ["alpha0", "n", "kw"] and np.allclose(cov["matrix"], np.transpose(cov["matrix"]))
    path = tmp_path / "report.json"
    path.write_text(json.dumps(rep), encoding="utf-8")
    r = CliRunner().invoke(app, ["predict", "--params", str(path), "--ball", "3", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    lo, hi = out["critical_height_interval_m"]
    row = next(x for x in rep["indenters"] if x["indenter"] == "ball3")["critical_height_m"]
    hc, se = row["fitted"], row["fitted_stderr"]
    assert out["critical_height_m"] == pytest.approx(hc, rel=1e-9)
    assert lo < hc < hi
    # the interval is the fit's own h_c uncertainty (its analytic gradient), carried with the correlations
    assert math.log(hi / lo) / (2 * 1.959964) == pytest.approx(se / hc, rel=0.02)
    text = CliRunner().invoke(app, ["predict", "--params", str(path), "--ball", "3"]).stdout
    assert f"h_c = {hc * 1e3:.4g} ± {se * 1e3:.2g} mm" in text
    # without the correlations the interval would be another one: they matter
    m = np.array(cov["matrix"])
    assert abs(m[0, 2]) > 0.1 * math.sqrt(m[0, 0] * m[2, 2])
    # a parameter file without a covariance predicts without an interval
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps({k: rep[k] for k in ("young_modulus", "poisson", "k", "alpha0", "n", "kw")}))
    r = CliRunner().invoke(app, ["predict", "--params", str(plain), "--ball", "3", "--json"])
    assert json.loads(r.stdout)["critical_height_interval_m"] is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_procedure_n_mismatch_is_quiet_on_bracketed_three_ball_campaigns(seed):
    # benchmarks/coverage.py "crowded": balls 2, 3, 4 at 0.9-2 h_c twice, no measured h_c, n assumed = the
    # truth.  The former 3σ rule fired on 164 of 200 (ψ from 3 bracketed h_c: 1 dof, brackets left out of
    # its stderr); the t test with the brackets' σ on 0 of 200 (docs/coverage.md).
    from reboundfit.fitting.procedure import N_MISMATCH, paper_procedure

    c = synthetic_campaign(
        PAPER,
        ("ball2", "ball3", "ball4"),
        talc_indenters=("ball3",),
        talc_heights=(0.05, 0.1, 0.25, 0.5, 1.0),
        clean_factors=(0.9, 1.05, 1.1, 1.2, 1.35, 1.5, 2.0),
        repeats=2,
        measured_critical=False,
        seed=seed,
    )
    r = paper_procedure(c, n_assumed=PAPER.n)
    assert r.n_from_psi.stderr is not None and r.n_from_psi.dof is not None
    assert not [n for n in r.notes if n.startswith(N_MISMATCH)], r.notes
    # and a grossly wrong assumed n is still caught by β (many bounces, many dof)
    wrong = paper_procedure(c, n_assumed=1.2)
    assert any(n.startswith(N_MISMATCH) for n in wrong.notes), (wrong.n_from_beta, wrong.n_from_psi)
