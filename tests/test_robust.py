"""Robust errors (Student-t likelihood, outlier screen) and the power-law α0(v) of the joint fit (issue 18)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from real_like import PAPER_RUBBER, _steel_campaign, alpha0_rising, paper_rubber_control, school_pingpong_bad_group

from reboundfit.campaign.read import as_sources, read_campaign
from reboundfit.catalog import Indenter
from reboundfit.diagnostics import InputError, ReboundError
from reboundfit.equations.contact import elastic_constant
from reboundfit.fitting.joint import (
    LOWER,
    UPPER,
    fit_joint,
    fit_student_t,
    gaussian_scale_ratio,
    t_scale_efficiency,
)
from reboundfit.fitting.likelihood import ErrorModel, build_problem
from reboundfit.fitting.prediction import predict

RUBBER = {"young_modulus": PAPER_RUBBER["young_modulus"], "poisson": PAPER_RUBBER["poisson"]}


def campaign(drops, critical=None):
    src = as_sources([drops], "drops") + (as_sources([critical], "critical") if critical is not None else [])
    return read_campaign(src, warnings=[])


def contaminated(drops, share=0.03, seed=0):
    """``drops`` with ``share`` of the rebound readings ×1.35 or ×0.65 (gross), and those rows (1-based)."""
    rng = np.random.default_rng([seed, 18])
    d = drops.copy()
    reb = np.flatnonzero(d["rebound_height_mm"].to_numpy() > 0)
    rows = np.sort(rng.choice(reb, size=max(1, round(share * reb.size)), replace=False))
    factor = np.where(rng.random(rows.size) < 0.5, 1.35, 0.65)
    new = d["rebound_height_mm"].to_numpy()[rows] * factor
    d.loc[rows, "rebound_height_mm"] = np.round(np.minimum(new, 0.98 * d["drop_height_mm"].to_numpy()[rows]), 1)
    return d, sorted((rows + 1).tolist())


def power_law(seed=0, m=0.114, noise=True):
    """Case 4's layout with an exact α0(h) = 0.54 (h/200 mm)^(m/2), i.e. α0 ∝ v^m (noise-free on request)."""
    sa, sr, res, cr = (0.3, 0.015, 0.1, 0.03) if noise else (1e-4, 1e-5, 0.0, 1e-5)
    drops, critical, _ = _steel_campaign(
        np.random.default_rng([seed, 4]),
        rubber=dict(PAPER_RUBBER),
        alpha0_of_h=lambda h: 0.54 * (np.asarray(h, dtype=float) / 200.0) ** (m / 2.0),
        clean_balls=("ball2", "ball3", "ball4", "ball6"),
        talc_balls=("ball3", "ball6"),
        talc_heights_mm=(20, 50, 100, 200, 350, 500, 750, 1000),
        clean_factors=(0.6, 0.9, 1.2, 1.6, 2.5, 4.0, 6.0, 9.0, 12.0),
        replicates=2,
        sigma_abs_mm=sa,
        sigma_rel=sr,
        resolution_mm=res,
        critical_repeats=2,
        critical_rel=cr,
        censor_rel=cr,
    )
    return campaign(drops, critical)


@pytest.fixture(scope="module")
def control():
    rl = paper_rubber_control(seed=0)
    return rl, campaign(rl.drops, rl.critical)


@pytest.fixture(scope="module")
def clean_fit(control):
    return fit_joint(control[1], intervals="covariance", compare_free_hc=False, **RUBBER)


# ------------------------------------------------------------------------------------------- Student t


def test_gaussian_scale_ratio_is_the_t_scale_of_normal_data():
    z = np.random.default_rng(0).standard_normal(400_000)
    s2 = 1.0
    for _ in range(200):  # the EM fixed point of the t(4) scale on a large normal sample
        s2 = float(np.mean(5.0 * z * z / (4.0 + z * z / s2)))
    assert gaussian_scale_ratio(4.0) == pytest.approx(math.sqrt(s2), abs=3e-3)
    assert gaussian_scale_ratio(1e7) == pytest.approx(1.0, abs=1e-5)


def test_student_t_fit_is_a_stationary_point_of_the_t_likelihood(control):
    c = control[1]
    k = float(elastic_constant(RUBBER["young_modulus"], RUBBER["poisson"]))
    prob = build_problem(c, k, ErrorModel(rebound_abs=3e-4, rebound_rel=0.015))
    vary = np.ones(3, dtype=bool)
    st = fit_student_t(prob, np.array([0.6, 0.5, math.log(30.0)]), vary, LOWER, UPPER, ErrorModel(), (True, True), 4.0)
    assert st.converged

    def t_objective(th):
        plain = prob.reweighted(th, st.errors)
        r = plain.evaluate(th[None, :], jacobian=False)[0][0]
        nr = len(plain.talc_h) + len(plain.bounce_h)
        return 5.0 * np.sum(np.log1p(r[:nr] ** 2 / 4.0)) + np.sum(r[nr:] ** 2)

    # σ held at the fitted values (σ(h') at the model's h' moves with θ: the fit freezes it per round)
    frozen = st.plain

    def t_frozen(th):
        r = frozen.evaluate(th[None, :], jacobian=False)[0][0]
        nr = len(frozen.talc_h) + len(frozen.bounce_h)
        return 5.0 * np.sum(np.log1p(r[:nr] ** 2 / 4.0)) + np.sum(r[nr:] ** 2)

    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-6 * max(1.0, abs(st.theta[j]))
        slope = (t_frozen(st.theta + e) - t_frozen(st.theta - e)) / (2 * e[j])
        assert abs(slope) < 1e-3, (j, slope)
    assert np.isfinite(t_objective(st.theta))


def test_three_percent_gross_outliers_leave_the_student_t_fit_within_one_stderr(control, clean_fit):
    rl, _ = control
    dirty, bad = contaminated(rl.drops)
    c = campaign(dirty, rl.critical)
    robust = fit_joint(c, intervals="covariance", compare_free_hc=False, likelihood="student_t", **RUBBER)
    gauss = fit_joint(c, intervals="covariance", compare_free_hc=False, screen_outliers=False, **RUBBER)
    off_t = [abs(robust.value(nm) - clean_fit.value(nm)) / clean_fit.stderr(nm) for nm in ("alpha0", "n", "kw")]
    off_g = [abs(gauss.value(nm) - clean_fit.value(nm)) / clean_fit.stderr(nm) for nm in ("alpha0", "n", "kw")]
    assert max(off_t) < 1.0, off_t
    assert max(off_g) > 1.0, off_g  # the Gaussian fit is bent by them: the test can tell
    assert robust.likelihood == {"kind": "student_t", "nu": 4.0}
    # Every flagged row is a corrupted one; a corrupted low rebound (×0.65 of a few mm) may stay within the scatter.
    flagged = sorted(r["row"] for r in robust.without_outliers["rows"])
    assert set(flagged) <= set(bad) and len(flagged) >= 2, (flagged, bad)
    msgs = [w.message for w in robust.warnings if w.code == "outlier"]
    assert len(msgs) == 1 and all(f":{row} " in msgs[0] for row in flagged)


def test_outlier_screen_names_the_bad_group_and_refits_without_it():
    rl = school_pingpong_bad_group(seed=0)
    fit = fit_joint(campaign(rl.drops))
    w = fit.without_outliers
    assert sorted(r["row"] for r in w["rows"]) == rl.truth["bad_rows"]
    assert w["parameters"]["alpha0"]["value"] == pytest.approx(rl.truth["alpha0"], abs=0.01)
    assert fit.to_dict()["without_outliers"] == w
    out = [d for d in fit.warnings if d.code == "outlier"]
    assert len(out) == 1 and "without them" in out[0].message


def test_t_scale_efficiency_is_the_dof_of_the_t_scale_of_normal_data():
    # Monte Carlo: the t(2) ML scale of N(0, 1) samples of 300; var(ln s²) = 2/(k N)
    rng = np.random.default_rng(7)
    z2 = rng.standard_normal((2000, 300)) ** 2
    s2 = np.ones((2000, 1))
    for _ in range(40):  # the fixed point moves by < 1e-10 at round 40 (checked)
        s2 = np.mean(3.0 * z2 / (2.0 + z2 / s2), axis=1, keepdims=True)
    k_mc = 2.0 / (300 * np.var(np.log(s2)))
    assert t_scale_efficiency(2.0) == pytest.approx(k_mc, rel=0.06)
    assert t_scale_efficiency(2.0) == pytest.approx(0.7036, abs=1e-3)
    assert t_scale_efficiency(1e7) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("seed", [136, 173])
def test_no_outlier_flag_where_a_threshold_of_n_minus_p_dof_gave_one(seed):
    # Both controls were flagged (r = -4.2 and -4.4 at 4.05) when every row got Student's t with N - p dof.
    rl = paper_rubber_control(seed=seed)
    fit = fit_joint(campaign(rl.drops, rl.critical), intervals="covariance", compare_free_hc=False, **RUBBER)
    assert fit.without_outliers is None
    assert "outlier" not in [w.code for w in fit.warnings]


def test_no_outlier_flag_on_the_correct_model_control(control, clean_fit):
    assert clean_fit.without_outliers is None
    assert "outlier" not in [w.code for w in clean_fit.warnings]


def test_likelihood_is_checked(control):
    with pytest.raises(ReboundError, match="likelihood"):
        fit_joint(control[1], likelihood="cauchy", **RUBBER)
    with pytest.raises(ReboundError, match="alpha0_model"):
        fit_joint(control[1], alpha0_model="linear", **RUBBER)


# ------------------------------------------------------------------------------------------ power law


def test_power_model_jacobian_matches_finite_differences(control):
    c = control[1]
    k = float(elastic_constant(RUBBER["young_modulus"], RUBBER["poisson"]))
    prob = replace(build_problem(c, k, ErrorModel()), power=True, speed_offset=0.5 * math.log(2 * 9.80665) - 0.7)
    th = np.array([[0.55, 0.6, math.log(30.0), 0.15], [0.5, 0.4, math.log(40.0), -0.1]])
    r, cj = prob.evaluate_compact(th)
    jac = cj.dense()
    num = np.empty_like(jac)
    for p in range(4):
        d = np.zeros(4)
        d[p] = 1e-6
        num[:, :, p] = (prob.evaluate(th + d, jacobian=False)[0] - prob.evaluate(th - d, jacobian=False)[0]) / 2e-6
    assert np.max(np.abs(jac - num)) < 1e-6 * np.max(np.abs(num))
    g, h = cj.normal_equations(r)
    assert np.allclose(g, np.einsum("bnp,bn->bp", jac, r), rtol=1e-10, atol=1e-8)
    assert np.allclose(h, np.einsum("bnp,bnq->bpq", jac, jac), rtol=1e-10, atol=1e-6)
    th0 = th.copy()
    th0[:, 3] = 0.0  # m = 0 is the constant-α0 model, bit for bit
    const = replace(prob, power=False).evaluate(th0[:, :3], jacobian=False)[0]
    assert np.array_equal(prob.evaluate(th0, jacobian=False)[0], const)


def test_power_model_is_exact_on_noise_free_power_law_data():
    fit = fit_joint(power_law(noise=False), alpha0_model="power", compare_free_hc=False, **RUBBER)
    assert fit.value("m") == pytest.approx(0.114, abs=1e-4)
    assert fit.value("n") == pytest.approx(0.55, abs=1e-3)
    assert fit.value("kw") == pytest.approx(35.15, rel=1e-3)
    v_ref = fit.value("v_ref")
    assert fit.value("alpha0") == pytest.approx(0.54 * (v_ref**2 / (2 * 9.80665) / 0.2) ** 0.057, rel=1e-4)


def test_power_model_recovers_m_and_covers_n_where_the_constant_model_does_not():
    c = power_law(seed=1)
    power = fit_joint(c, alpha0_model="power", compare_free_hc=False, **RUBBER)
    const = fit_joint(c, compare_free_hc=False, **RUBBER)
    m = power.parameters["m"]
    assert abs(m.value - 0.114) < 3 * m.stderr
    # One seed: n within 3 stderr (the 95 % coverage over seeds is measured in benchmarks/robust.py).
    n = power.parameters["n"]
    assert abs(n.value - 0.55) < 3 * n.stderr
    nc = const.parameters["n"]
    assert abs(nc.value - 0.55) > 5 * nc.stderr and not nc.ci_low <= 0.55 <= nc.ci_high
    assert power.to_dict()["parameters"]["m"]["value"] == m.value


def test_m_is_consistent_with_zero_on_constant_alpha0_data():
    rl = alpha0_rising(seed=0, alpha0_span=(0.54, 0.54))
    fit = fit_joint(campaign(rl.drops, rl.critical), alpha0_model="power", compare_free_hc=False, **rl.fit_options)
    m = fit.parameters["m"]
    assert m.ci_low < 0.0 < m.ci_high
    assert fit.parameters["n"].ci_low <= 0.55 <= fit.parameters["n"].ci_high


def test_predict_carries_m_into_eq17_and_eq22():
    ball = Indenter("ball3", 2e-3, 0.262e-3)
    from reboundfit.params import PAPER

    const = predict(ball, PAPER, [0.2, 0.5])
    same = predict(ball, PAPER, [0.2, 0.5], alpha0_rate=(0.0, 2.0))
    assert same.critical_height == pytest.approx(const.critical_height, rel=1e-12)
    assert np.allclose(same.rebound_heights, const.rebound_heights, rtol=1e-12)
    rate = predict(ball, PAPER, [0.2, 0.5], alpha0_rate=(0.1, 2.0))
    # h_c solves Eq 17 at alpha0(v_c): a fixed point
    from reboundfit.equations.model import indenter_critical_height

    a_c = PAPER.alpha0 * (math.sqrt(2 * 9.80665 * rate.critical_height) / 2.0) ** 0.1
    assert indenter_critical_height(ball, replace(PAPER, alpha0=a_c)) == pytest.approx(rate.critical_height, rel=1e-9)
    a_h = PAPER.alpha0 * (np.sqrt(2 * 9.80665 * np.array([0.2, 0.5])) / 2.0) ** 0.1
    beta = (4 + 3 * PAPER.n) / 10
    expect = a_h * np.array([0.2, 0.5]) * (1 - (rate.critical_height / np.array([0.2, 0.5])) ** (1 - beta))
    assert np.allclose(rate.rebound_heights, expect, rtol=1e-12)
    assert rate.to_dict()["alpha0_rate"]["m"] == 0.1
    with pytest.raises(InputError):
        from reboundfit.fitting.prediction import ParameterCovariance

        cov = ParameterCovariance(("alpha0",), np.eye(1) * 1e-6)
        predict(ball, PAPER, [0.2], covariance=cov, alpha0_rate=(0.1, 2.0))


def test_student_t_profile_intervals_are_not_collapsed():
    # The sigma-profiled inner fit is Gaussian: with Student-t rebounds its minimum did not match the fit's,
    # and every profile interval came out 1e-9 wide (coverage 0 % in benchmarks/coverage.py 3x5-t4-student).
    from reboundfit.params import PAPER
    from reboundfit.simulation.closed_form import synthetic_campaign

    c = synthetic_campaign(
        PAPER,
        ("ball2", "ball4", "ball6"),
        talc_indenters=("ball3",),
        talc_heights=(0.05, 0.1, 0.25, 0.5, 1.0),
        clean_factors=(0.8, 1.5, 3.0, 6.0, 12.0),
        measured_critical=False,
        seed=0,
    )
    mat = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson, "k": PAPER.k}
    fit = fit_joint(c, intervals="profile", compare_free_hc=False, likelihood="student_t", **mat)
    for name in ("alpha0", "n", "kw"):
        p = fit.parameters[name]
        assert p.ci_low < p.value < p.ci_high, name
        assert p.ci_high - p.ci_low > 2.0 * p.stderr, (name, p)
