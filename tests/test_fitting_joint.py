"""The joint fit (analysis B): its dict, round trips from known parameters, intervals, the free-h_c variant."""

import json
import math

import numpy as np
import pytest

from reboundfit.campaign.data import Campaign, CriticalHeights, Drops
from reboundfit.diagnostics import ReboundError
from reboundfit.equations.model import indenter_critical_height
from reboundfit.fitting.intervals import CHI2_95, profile_interval
from reboundfit.fitting.joint import ErrorModel, fit_joint
from reboundfit.fitting.likelihood import build_problem
from reboundfit.fitting.solver import solve
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import sample_like_campaign, synthetic_campaign
from reboundfit.units import PARAMETERS

MATERIAL = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson, "k": PAPER.k}
TRUTH = {"alpha0": PAPER.alpha0, "n": PAPER.n, "kw": PAPER.kw}


@pytest.fixture(scope="module")
def sample():
    return sample_like_campaign(seed=7)


@pytest.fixture(scope="module")
def profile_fit(sample):
    return fit_joint(sample, **MATERIAL)


def merge(*campaigns):
    """One campaign from several (drops and critical heights concatenated)."""
    d = [c.drops for c in campaigns]
    cr = [c.critical for c in campaigns]
    drops = Drops(
        *(
            np.concatenate([getattr(x, a) for x in d])
            for a in ("indenter", "surface", "drop_height", "rebound_height", "row", "source")
        )
    )
    crit = CriticalHeights(
        *(np.concatenate([getattr(x, a) for x in cr]) for a in ("indenter", "critical_height", "row", "source"))
    )
    ind = {}
    for c in campaigns:
        ind.update(c.indenters)
    return Campaign(drops, crit, ind)


def test_dict_has_the_documented_shape_and_no_nan(profile_fit):
    d = profile_fit.to_dict()
    text = json.dumps(d, allow_nan=False)  # raises on NaN or inf
    assert json.loads(text) == d
    for key in (
        "success",
        "message",
        "fitted",
        "parameters",
        "interval_method",
        "confidence_level",
        "correlation",
        "chi2",
        "chi2_red",
        "ndata",
        "nvarys",
        "aic",
        "bic",
        "indenters",
        "residuals",
        "free_hc",
        "warnings",
    ):
        assert key in d, key
    assert d["success"] is True and d["fitted"] == ["alpha0", "n", "kw"]
    assert d["interval_method"] == "profile" and d["confidence_level"] == 0.95
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):
        p = d["parameters"][name]
        assert set(p) == {"value", "stderr", "ci_low", "ci_high", "unit", "reason", "conditional_on"}
        assert p["reason"] is None and p["conditional_on"] == []
        assert p["unit"] == PARAMETERS[name].unit
        assert p["ci_low"] < p["value"] < p["ci_high"] and p["stderr"] > 0
    assert d["correlation"]["names"] == ["alpha0", "n", "kw"]
    corr = np.array(d["correlation"]["matrix"])
    np.testing.assert_allclose(np.diag(corr), 1.0)
    np.testing.assert_allclose(corr, corr.T)
    assert d["nvarys"] == 3 and d["ndata"] == len(sample_like_campaign(seed=7).drops) + 10
    assert d["aic"] == pytest.approx(d["chi2"] + 6)
    assert d["bic"] == pytest.approx(d["chi2"] + 3 * math.log(d["ndata"]))
    row = d["indenters"][0]
    for key in (
        "indenter",
        "critical_height_fitted_m",
        "critical_height_fitted_stderr_m",
        "n_clean",
        "n_stuck",
        "n_talc",
        "residual_rms",
    ):
        assert key in row
    assert {r["block"] for r in d["residuals"]} == {"talc", "clean", "stuck", "critical"}
    free = d["free_hc"]
    for key in ("success", "aic", "bic", "chi2_red", "delta_aic", "delta_bic", "critical_heights", "verdict"):
        assert key in free
    assert free["delta_aic"] == pytest.approx(free["aic"] - d["aic"])


def test_derived_parameters_follow_from_the_fitted_ones(profile_fit):
    p = profile_fit.to_dict()["parameters"]
    assert p["w"]["value"] == pytest.approx(p["kw"]["value"] / PAPER.k)
    assert p["w"]["ci_high"] == pytest.approx(p["kw"]["ci_high"] / PAPER.k)
    assert p["beta"]["value"] == pytest.approx((4 + 3 * p["n"]["value"]) / 10)
    assert p["beta"]["stderr"] == pytest.approx(0.3 * p["n"]["stderr"])
    assert p["psi"]["value"] == pytest.approx(-10 / (6 - 3 * p["n"]["value"]))
    # ψ decreases with n, so its interval ends come from the opposite ends of n's.
    assert p["psi"]["ci_low"] == pytest.approx(-10 / (6 - 3 * p["n"]["ci_high"]))


def test_sample_like_campaign_recovers_the_paper_parameters(profile_fit):
    for name, true in TRUTH.items():
        value, se = profile_fit.value(name), profile_fit.stderr(name)
        assert abs(value - true) < 3 * se, (name, value, se)
    # and the data pin them down: a few per cent at most
    assert profile_fit.stderr("alpha0") < 0.01 and profile_fit.stderr("n") < 0.03
    assert profile_fit.stderr("kw") / profile_fit.value("kw") < 0.03
    d = profile_fit.to_dict()
    assert 0.6 < d["chi2_red"] < 1.5  # the error model is the one the data were drawn with


def test_per_indenter_critical_heights_are_eq17_at_the_fitted_parameters(profile_fit, sample):
    ps = profile_fit.parameter_set()
    for row in profile_fit.to_dict()["indenters"]:
        hc = indenter_critical_height(sample.indenters[row["indenter"]], ps)
        assert row["critical_height_fitted_m"] == pytest.approx(hc, rel=1e-10)
        assert 0 < row["critical_height_fitted_stderr_m"] < 0.1 * hc
        true = indenter_critical_height(sample.indenters[row["indenter"]], PAPER)
        assert abs(hc - true) < 4 * row["critical_height_fitted_stderr_m"]


def test_residuals_reproduce_chi2(profile_fit, sample):
    d = profile_fit.to_dict()
    res = d["residuals"]
    n_bounce = int(np.sum(sample.drops.rebound_height > 0))
    assert len(res) == n_bounce + int(np.sum(sample.drops.rebound_height == 0)) + len(sample.critical)
    gauss = sum(r["normalized"] ** 2 for r in res if r["block"] in ("talc", "clean", "critical"))
    assert gauss == pytest.approx(d["chi2_gaussian"], rel=1e-9)
    assert d["chi2"] == pytest.approx(sum(d["chi2_blocks"].values()), rel=1e-12)
    # value_m is in metres: talc/clean rebound residuals are millimetres here
    talc = [abs(r["value_m"]) for r in res if r["block"] == "talc"]
    assert 1e-5 < float(np.median(talc)) < 1e-2


def test_profile_and_covariance_intervals_agree_for_a_well_determined_fit(sample, profile_fit):
    cov = fit_joint(sample, intervals="covariance", compare_free_hc=False, **MATERIAL)
    assert cov.interval_method == "covariance"
    for name in ("alpha0", "n", "kw"):
        a, b = cov.parameters[name], profile_fit.parameters[name]
        width = a.ci_high - a.ci_low
        assert a.ci_low == pytest.approx(b.ci_low, abs=0.1 * width)
        assert a.ci_high == pytest.approx(b.ci_high, abs=0.1 * width)
        assert a.value == pytest.approx(a.ci_low + width / 2, rel=0.02) or name == "kw"


def test_bootstrap_is_seeded_counts_progress_and_agrees_with_covariance(sample, profile_fit):
    calls = []
    b1 = fit_joint(
        sample, intervals="bootstrap", bootstrap=300, seed=5, progress=calls.append, compare_free_hc=False, **MATERIAL
    )
    assert calls == [1] * 300
    b2 = fit_joint(sample, intervals="bootstrap", bootstrap=300, seed=5, compare_free_hc=False, **MATERIAL)
    b3 = fit_joint(sample, intervals="bootstrap", bootstrap=300, seed=6, compare_free_hc=False, **MATERIAL)
    d1 = b1.to_dict()
    assert d1["interval_method"] == "bootstrap" and d1["bootstrap"]["resamples"] == 300
    assert d1["bootstrap"]["converged"] >= 290
    for name in ("alpha0", "n", "kw"):
        assert b1.parameters[name].ci_low == b2.parameters[name].ci_low
        assert b1.parameters[name].ci_low != b3.parameters[name].ci_low
        wb = b1.parameters[name].ci_high - b1.parameters[name].ci_low
        wp = profile_fit.parameters[name].ci_high - profile_fit.parameters[name].ci_low
        assert 0.6 < wb / wp < 1.6, name


def test_bootstrap_1000_gives_intervals_about_the_estimate(sample):
    # Its cost is a benchmark (benchmarks/bootstrap_memory.py), not a timed test.
    fit = fit_joint(sample, intervals="bootstrap", bootstrap=1000, **MATERIAL)
    for name in ("alpha0", "n", "kw"):
        p = fit.parameters[name]
        assert p.ci_low is not None and p.ci_high is not None
        assert p.ci_low < p.value < p.ci_high, name


def test_free_hc_says_yes_when_one_kw_describes_every_indenter(profile_fit):
    free = profile_fit.free_hc
    assert free.success
    assert free.delta_aic > 0 and free.delta_bic > 0
    assert free.verdict.startswith("Yes")
    assert set(free.critical_heights) == set(sample_like_campaign(seed=7).indenters)
    for nm, implied in free.kw_implied.items():
        assert implied == pytest.approx(PAPER.kw, rel=0.15), nm


def test_free_hc_says_no_when_one_indenter_has_another_kw():
    base = synthetic_campaign(PAPER, ("ball2", "ball3", "ball4", "ball5"), seed=21)
    odd = synthetic_campaign(PAPER.with_(kw=2.0 * PAPER.kw), ("ball6",), talc_indenters=(), seed=22)
    fit = fit_joint(merge(base, odd), intervals="covariance", **MATERIAL)
    free = fit.free_hc
    assert free.delta_aic < -10 and free.lr_pvalue < 1e-3
    assert free.verdict.startswith("No") and "ball6" in free.verdict
    assert free.kw_implied["ball6"] == pytest.approx(2 * PAPER.kw, rel=0.2)


def test_error_model_is_configurable_and_reported(sample):
    loose = fit_joint(
        sample,
        intervals="covariance",
        errors=ErrorModel(rebound_abs=3e-3, rebound_rel=0.09, critical_rel=0.09),
        **MATERIAL,
    )
    tight = fit_joint(sample, intervals="covariance", **MATERIAL)
    em = loose.to_dict()["error_model"]
    assert em["kind"] == "fixed" and em["sigma_rel"] == {"value": 0.09, "stderr": None, "fitted": False}
    assert tight.to_dict()["error_model"]["kind"] == "estimated"
    for name in ("alpha0", "n", "kw"):
        assert loose.stderr(name) > 2 * tight.stderr(name)
    assert loose.to_dict()["chi2_red"] < 0.3 * tight.to_dict()["chi2_red"]


def test_options_are_checked():
    c = sample_like_campaign(seed=1)
    with pytest.raises(ReboundError):
        fit_joint(c, intervals="jackknife", **MATERIAL)
    with pytest.raises(ReboundError):
        fit_joint(c, young_modulus=-1.0, poisson=0.5, k=1440.0)
    d = fit_joint(c, intervals="profile", bootstrap=50, compare_free_hc=False, **MATERIAL).to_dict()
    assert any("bootstrap=50 ignored" in w["message"] for w in d["warnings"]) and d["free_hc"] is None


def test_the_exact_hertz_constant_moves_kw_not_n():
    from reboundfit.units import HERTZ_CONSTANT_EXACT

    c = sample_like_campaign(seed=3)
    a = fit_joint(c, intervals="covariance", compare_free_hc=False, **MATERIAL)
    b = fit_joint(c, intervals="covariance", compare_free_hc=False, hertz_constant=HERTZ_CONSTANT_EXACT, **MATERIAL)
    # h_c ∝ (A/B)^(10/(6-3n)) with A ∝ (1/c)^n: the same h_c needs kw larger by (c_paper/c_exact)^(-n)...
    expected = (3.29 / HERTZ_CONSTANT_EXACT) ** (-a.value("n"))
    assert b.value("kw") / a.value("kw") == pytest.approx(expected, rel=1e-3)
    assert b.value("n") == pytest.approx(a.value("n"), abs=1e-6)
    assert b.value("alpha0") == pytest.approx(a.value("alpha0"), abs=1e-9)


def test_profile_interval_ends_lie_on_the_95_percent_level():
    # The Newton search stops where the profile rises by chi2_1(0.95) = 3.84, to well below a printed digit.

    c = synthetic_campaign(PAPER, ("ball2", "ball5", "projectile3"), seed=3)
    prob = build_problem(c, PAPER.elastic_constant, ErrorModel())
    lo, hi = np.array([1e-3, 0.02, -18.0]), np.array([1.0, 1.9, 23.0])
    vary = np.ones(3, dtype=bool)
    fit = solve(prob, np.array([[0.6, 0.5, 3.5]]), vary, lo, hi)
    theta, s_min = fit.theta[0], float(fit.objective[0])
    for j, step in enumerate((0.003, 0.01, 0.01)):
        low, high, s_best = profile_interval(prob, theta, s_min, j, vary, lo, hi, step)
        assert s_best >= s_min - 1e-6
        for end in (low, high):
            inner = vary.copy()
            inner[j] = False
            th = theta.copy()
            th[j] = end.value
            prof = solve(prob, th[None, :], inner, lo, hi)
            assert float(prof.objective[0]) - s_min == pytest.approx(CHI2_95, abs=1e-4)
        assert low.value < theta[j] < high.value
