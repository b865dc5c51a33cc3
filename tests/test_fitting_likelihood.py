"""The joint fit's likelihood (reboundfit.fitting.likelihood): Eq 17 coefficients, residuals, Jacobians, the solver."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from reboundfit.campaign.data import Campaign, CriticalHeights, Drops
from reboundfit.catalog import CATALOG
from reboundfit.diagnostics import DomainError
from reboundfit.equations.heights import log_critical_height, rebound_height
from reboundfit.fitting.likelihood import ErrorModel, build_problem, indenter_coefficients
from reboundfit.fitting.solver import covariance, solve
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import synthetic_campaign

K = PAPER.elastic_constant
THETA = np.array([PAPER.alpha0, PAPER.n, math.log(PAPER.kw)])


def campaign(rows, critical=()):
    """rows: (indenter, surface, h [m], h' [m]); critical: (indenter, h_c [m])."""
    names = {r[0] for r in rows} | {c[0] for c in critical}
    d = Drops(
        np.array([r[0] for r in rows], dtype=object),
        np.array([r[1] for r in rows], dtype=object),
        np.array([r[2] for r in rows], dtype=float),
        np.array([r[3] for r in rows], dtype=float),
    )
    c = CriticalHeights(np.array([x[0] for x in critical], dtype=object), np.array([x[1] for x in critical], float))
    return Campaign(d, c, {n: CATALOG[n] for n in names})


@settings(max_examples=60, deadline=None)
@given(
    d=st.floats(1e-3, 2e-2),
    m=st.floats(1e-5, 1e-2),
    a0=st.floats(0.05, 1.0),
    n=st.floats(0.05, 1.8),
    kw=st.floats(1e-2, 1e4),
)
def test_coefficients_reproduce_eq17(d, m, a0, n, kw):
    p, q = indenter_coefficients(d / 2, m, K)
    mine = 10.0 / (6.0 - 3.0 * n) * (p + q * n + math.log(kw) - (8.0 - n) / 10.0 * math.log(a0))
    assert mine == pytest.approx(
        log_critical_height(mass=m, radius=d / 2, elastic_constant=K, alpha0=a0, n=n, kw=kw), rel=1e-12, abs=1e-10
    )


def test_shared_problem_reproduces_eq17_and_eq22():
    c = synthetic_campaign(PAPER, ("ball2", "ball5", "projectile3"), seed=3)
    prob = build_problem(c, K, ErrorModel())
    lhc, _ = prob.log_critical_heights(THETA[None, :])
    for i, name in enumerate(prob.names):
        ind = c.indenters[name]
        assert lhc[0, i] == pytest.approx(
            log_critical_height(
                mass=ind.mass, radius=ind.radius, elastic_constant=K, alpha0=THETA[0], n=THETA[1], kw=PAPER.kw
            ),
            rel=1e-12,
        )
    _, clean = prob.model_rebounds(THETA)
    hc = np.exp(lhc[0, prob.bounce_ind])
    np.testing.assert_allclose(clean, rebound_height(prob.bounce_h, hc, PAPER.alpha0, PAPER.n), rtol=1e-12)


def mixed_problem(kind="shared"):
    rows = [
        ("ball3", "talc", 0.1, 0.062),
        ("ball3", "talc", 0.5, 0.31),
        ("ball3", "clean", 0.2, 0.04),
        ("ball3", "clean", 0.09, 0.004),  # just above h_c = 84 mm
        ("ball3", "clean", 0.05, 0.002),  # a bounce the model says should stick
        ("ball3", "clean", 5e-5, 0.001),  # far below h_c: the linear continuation
        ("ball3", "clean", 0.06, 0.0),
        ("ball6", "clean", 0.5, 0.25),
        ("ball6", "clean", 0.005, 0.0),
        ("ball6", "clean", 0.02, 0.0),  # stuck above h_c = 10 mm: on the wrong side
    ]
    c = campaign(rows, critical=[("ball3", 0.08), ("ball6", 0.011)])
    return build_problem(c, K, ErrorModel(), kind)


@pytest.mark.parametrize("kind", ["shared", "free"])
def test_analytic_jacobian_matches_finite_differences(kind):
    prob = mixed_problem(kind)
    if kind == "shared":
        thetas = [THETA, THETA + np.array([0.05, 0.3, -0.5]), THETA + np.array([-0.1, -0.2, 1.0])]
    else:
        thetas = [
            np.array([0.62, 0.5, math.log(0.084), math.log(0.01)]),
            np.array([0.7, 0.9, math.log(0.03), math.log(0.05)]),
        ]
    for th in thetas:
        _, jac = prob.evaluate(th[None, :])
        num = np.empty_like(jac[0])
        for j in range(len(th)):
            h = 1e-6 * max(1.0, abs(th[j]))
            up, dn = th.copy(), th.copy()
            up[j] += h
            dn[j] -= h
            num[:, j] = (prob.evaluate(up[None, :], False)[0][0] - prob.evaluate(dn[None, :], False)[0][0]) / (2 * h)
        np.testing.assert_allclose(jac[0], num, rtol=2e-5, atol=1e-6)


def test_censoring_residual_is_minus_two_log_phi():
    prob = mixed_problem()
    r, _ = prob.evaluate(THETA[None, :], False)
    blocks = prob.residual_blocks()
    lhc, _ = prob.log_critical_heights(THETA[None, :])
    s = prob.censor_scale
    z_stuck = (lhc[0, prob.stuck_ind] - np.log(prob.stuck_h)) / s
    np.testing.assert_allclose(r[0, blocks == "stuck"] ** 2, -2 * norm.logcdf(z_stuck), rtol=1e-10, atol=1.6e-23)
    z_b = (np.log(prob.bounce_h) - lhc[0, prob.bounce_ind]) / s
    np.testing.assert_allclose(r[0, blocks == "bounce"] ** 2, -2 * norm.logcdf(z_b), rtol=1e-10, atol=1.6e-23)
    # The stuck drop above h_c is penalised like a Gaussian residual of about z standard deviations.
    wrong = int(np.flatnonzero(prob.stuck_h == 0.02)[0])  # ball6, h_c = 10 mm
    assert r[0, blocks == "stuck"][wrong] > 10


def test_bounce_below_model_threshold_is_penalised_smoothly():
    # One bounce at 50 mm; sweep ln kw so that h_c crosses 50 mm: finite, continuous, rising.
    c = campaign([("ball3", "clean", 0.05, 0.003)])
    prob = build_problem(c, K, ErrorModel())
    lkw = np.linspace(math.log(5.0), math.log(400.0), 400)
    th = np.column_stack([np.full_like(lkw, 0.625), np.full_like(lkw, 0.55), lkw])
    s = prob.objective(th)
    assert np.all(np.isfinite(s))
    assert np.max(np.abs(np.diff(s))) < 0.2 * (s.max() - s.min())  # no jump
    hc = np.exp(prob.log_critical_heights(th)[0][:, 0])
    beyond = hc > 0.06
    assert np.all(np.diff(s[beyond]) > 0)  # the further h_c is above the bounce, the worse


def test_batched_solver_converges_from_scattered_starts():
    c = synthetic_campaign(PAPER, ("ball2", "ball4", "projectile1"), talc_indenters=("ball3",), seed=11)
    prob = build_problem(c, K, ErrorModel())
    lower = np.array([1e-3, 0.02, math.log(1e-8)])
    upper = np.array([1.0, 1.9, math.log(1e10)])
    starts = np.array([[0.6, 0.3, 3.0], [0.65, 0.55, 3.6], [0.5, 0.9, 4.5], [0.7, 1.3, 6.0]])
    res = solve(prob, starts, np.ones(3, bool), lower, upper)
    assert res.converged.all()
    np.testing.assert_allclose(res.theta, np.repeat(res.theta[:1], 4, axis=0), rtol=1e-6, atol=1e-7)
    assert abs(res.theta[0, 1] - PAPER.n) < 0.1


def test_covariance_guard_reports_instead_of_failing():
    # Talc only, but asking for n and kw as well: their Jacobian columns are zero.
    c = campaign([("ball3", "talc", 0.1, 0.062), ("ball3", "talc", 0.3, 0.19)])
    prob = build_problem(c, K, ErrorModel(), names=[])
    cov, note = covariance(prob, THETA, np.ones(3, bool))
    assert cov is None and "constrain" in note
    cov, note = covariance(prob, THETA, np.array([True, False, False]))
    assert note is None and cov.shape == (1, 1) and cov[0, 0] > 0


def test_error_model_defaults_and_validation():
    e = ErrorModel()
    assert e.rebound_sigma(0.1) == pytest.approx(math.hypot(1e-3, 3e-3))
    assert e.censor_scale == e.critical_rel == 0.03
    assert e.talc_sigma_abs == 1e-3 and e.talc_sigma_rel == 0.03
    assert ErrorModel(talc_rel=0.01).rebound_sigma(0.1, talc=True) == pytest.approx(math.hypot(1e-3, 1e-3))
    with pytest.raises(DomainError):
        ErrorModel(rebound_abs=0, rebound_rel=0)
    with pytest.raises(DomainError):
        ErrorModel(critical_rel=0)
    with pytest.raises(DomainError):
        ErrorModel(sigma_from="guess")


@pytest.mark.parametrize("grouped", [True, False])
@pytest.mark.parametrize("kind", ["shared", "free"])
def test_compact_normal_equations_equal_the_dense_ones(kind, grouped):
    # solve() never forms the (B, N, P) Jacobian: its Jᵀ W r and Jᵀ W J must be the dense ones, whether
    # each indenter's rows are consecutive (sums over slices, as build_problem arranges) or not (bincount).
    prob = mixed_problem(kind)
    assert prob._bounce_segments is not None and prob._stuck_segments is not None
    if not grouped:
        o, q = np.array([0, 4, 1, 2, 3]), np.array([1, 0, 2])  # an indenter's rows in two runs
        prob = prob.subset(np.arange(len(prob.talc_h)), o, q)
        assert prob._bounce_segments is None and prob._stuck_segments is None
    rng = np.random.default_rng(2)
    th = np.array([prob_theta(prob, rng) for _ in range(3)])
    r, cj = prob.evaluate_compact(th)
    jac = cj.dense()
    for w in (None, rng.uniform(0.0, 3.0, r.shape)):
        g, hess = cj.normal_equations(r, w)
        ww = np.ones_like(r) if w is None else w
        np.testing.assert_allclose(g, np.einsum("bn,bnp->bp", ww * r, jac), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(hess, np.einsum("bn,bnp,bnq->bpq", ww, jac, jac), rtol=1e-10, atol=1e-12)


def prob_theta(prob, rng):
    if prob.kind == "shared":
        return THETA + rng.normal(0, [0.05, 0.1, 0.3])
    return np.array([0.62, 0.55, *np.log(rng.uniform(0.01, 0.1, len(prob.names)))])


def test_hard_case_censoring_far_from_threshold_is_zero_and_nan_still_rejects():
    # log_ndtr is skipped beyond z = 10, where the residual is below 4e-12 (its square 1.6e-23): 0 there.
    prob = mixed_problem()
    z = np.array([[-3.0, 0.0, 5.0, 9.99, 10.0, 60.0, np.inf, np.nan]])
    r, e = prob.censoring(z * prob.censor_scale, 1.0, True)
    assert np.all(r[0, 4:7] == 0.0) and np.all(e[0, 4:7] == 0.0)
    np.testing.assert_allclose(r[0, :4] ** 2, -2 * norm.logcdf(z[0, :4]), rtol=1e-10)
    # What is dropped: at z = 10 the residual and its derivative d r/d z are below the documented bounds.
    r10 = math.sqrt(-2 * norm.logcdf(10.0))
    assert 0 < r[0, 3] and r10 < 4e-12 and norm.pdf(10.0) / (norm.cdf(10.0) * r10) < 2e-11
    assert np.isnan(r[0, 7])  # a NaN residual is what rejects a trial step
    bad = THETA.copy()
    bad[0] = np.nan
    assert np.isnan(prob.evaluate(bad[None, :], False)[0]).any()


def test_thinned_problem_keeps_every_indenter_and_every_measured_hc():
    c = synthetic_campaign(PAPER, ("ball2", "ball5", "projectile3"), repeats=5, seed=3)
    prob = build_problem(c, K, ErrorModel())
    thin = prob.thinned(4)
    for ind_all, ind_thin in ((prob.bounce_ind, thin.bounce_ind), (prob.stuck_ind, thin.stuck_ind)):
        for i in np.unique(ind_all):
            assert np.sum(ind_thin == i) == -(-np.sum(ind_all == i) // 4)
    assert len(thin.crit_lnhc) == len(prob.crit_lnhc)
    assert thin.n_obs < prob.n_obs / 2


def test_critical_rel_from_repeats_does_not_depend_on_the_hash_seed():
    """Summed over a set of names, the pooled σ changed in its last digits with PYTHONHASHSEED."""
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np; from reboundfit.fitting.likelihood import critical_rel_from_repeats as f; "
        "rng = np.random.default_rng(3); names = [f'ball{i}' for i in range(12) for _ in range(3)]; "
        "print(repr(f(names, np.exp(rng.normal(-3.0, 0.03, len(names))))))"
    )
    outs = {
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "PYTHONHASHSEED": str(s)},
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for s in range(1, 7)
    }
    assert len(outs) == 1, outs
