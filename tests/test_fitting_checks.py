"""The adequacy tests of reboundfit.fitting.checks: each fires on a case built for it, stays quiet on the
correct model, and holds its nominal false-alarm rate on simulated correct-model campaigns (seeded).

The simulated campaigns follow the paper's model with the sample's four balls: talc h' = α0·h, clean
h' = α0·h − α0·h_c^(1−β)·h^β (β = (4 + 3n)/10, drops at h ≥ 2 h_c so every drop bounces), two drops
per height, Gaussian errors σ = sqrt(σ_abs² + (σ_rel·h')²).  With β held the model is linear in
(α0, α0·h_c^(1−β) per ball), so each campaign is fitted by weighted least squares in microseconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reboundfit.diagnostics import CODES, DomainError
from reboundfit.fitting import checks as ad

HC = {"ball1": 0.42, "ball2": 0.161, "ball3": 0.0863, "ball4": 0.0336}
HEIGHTS = np.array([5, 7, 10, 15, 20, 30, 40, 50, 70, 100, 150, 200, 300, 400, 500, 700, 1000, 1500, 2000]) * 1e-3
ALPHA0, N_EXP = 0.625, 0.55
BETA = (4 + 3 * N_EXP) / 10
SA, SR = 1e-3, 0.03
G = 9.80665
CAMPAIGNS = 200
#: A rate measured on 200 campaigns at nominal 5 % lies in [2 %, 9 %] but for a 0.3 % chance.
RATE_LOW, RATE_HIGH = 0.02, 0.09


def campaign(rng, reps=2, beta=BETA, talc_m=0.0, alpha_off=None, sa=SA, sr=SR):
    ind, surf, h = [], [], []
    for nm, hc in HC.items():
        for x in HEIGHTS[HEIGHTS >= 2 * hc]:
            ind += [nm] * reps
            surf += ["clean"] * reps
            h += [x] * reps
        for x in HEIGHTS[(HEIGHTS >= 0.02) & (HEIGHTS <= 0.5)][::2]:
            ind += [nm] * reps
            surf += ["talc"] * reps
            h += [x] * reps
    ind, surf, h = np.array(ind, dtype=object), np.array(surf, dtype=object), np.array(h)
    hc = np.array([HC[i] for i in ind])
    a0 = ALPHA0 + np.array([(alpha_off or {}).get(i, 0.0) for i in ind])
    v = np.sqrt(2 * G * h)
    mu = np.where(surf == "talc", a0 * (v / 2.0) ** talc_m * h, a0 * h - a0 * hc ** (1 - beta) * h**beta)
    y = mu + rng.standard_normal(h.size) * np.sqrt(sa**2 + (sr * mu) ** 2)
    return ind, surf, h, y, mu


def fit(ind, surf, h, y, beta=BETA):
    """Weighted LS of (α0, c_k) with σ at the fitted model (three IRLS passes): model, σ, parameters."""
    names = sorted(set(ind))
    x = np.zeros((h.size, 1 + len(names)))
    x[:, 0] = h
    for k, nm in enumerate(names):
        sel = (ind == nm) & (surf == "clean")
        x[sel, 1 + k] = -(h[sel] ** beta)
    sig = np.sqrt(SA**2 + (SR * y) ** 2)
    for _ in range(3):
        coef, *_ = np.linalg.lstsq(x / sig[:, None], y / sig, rcond=None)
        model = x @ coef
        sig = np.sqrt(SA**2 + (SR * model) ** 2)
    return model, sig, x.shape[1]


# ------------------------------------------------------------------------------------ the module


def test_the_new_codes_are_in_the_table():
    for code in ("no_adhesion", "outlier", "alpha0_rate_dependent", "alpha0_inconsistent", "stuck_and_bounced"):
        assert code in CODES
    assert "model_inadequate" in CODES


# ----------------------------------------------------------------------------- replicate groups


def test_replicate_groups_within_the_resolution():
    h = [0.1, 0.1004, 0.1006, 1.0, 1.004, 1.006, 0.3, 0.3]
    ind = ["a"] * 6 + ["a", "b"]
    g = ad.replicate_groups(ind, ["clean"] * 8, h)
    # 0.5 mm at 0.1 m: 0.1004 joins 0.1, 0.1006 does not; 0.5 % at 1 m: 1.004 joins, 1.006 does not
    assert g[0] == g[1] >= 0 and g[2] == -1
    assert g[3] == g[4] >= 0 and g[5] == -1
    assert g[6] == g[7] == -1  # two indenters
    assert sorted(set(g[g >= 0].tolist())) == [0, 1]


def test_replicate_groups_are_anchored_not_chained():
    # 0.4 mm steps: the chain spans 1.2 mm, more than one resolution, so it is cut
    g = ad.replicate_groups(["a"] * 4, ["talc"] * 4, [0.1, 0.1004, 0.1008, 0.1012])
    assert g.tolist() == [0, 0, 1, 1]


def test_replicate_groups_separate_surfaces_and_leave_stuck_drops_out():
    g = ad.replicate_groups(["a"] * 4, ["talc", "clean", "clean", "clean"], [0.2] * 4)
    assert g[0] == -1 and g[1] == g[2] == g[3] >= 0
    g = ad.replicate_groups(["a"] * 3, ["clean"] * 3, [0.2] * 3, rebound=[0.0, 0.1, 0.11])
    assert g[0] == -1 and g[1] == g[2] >= 0


def test_replicate_groups_without_replicates_and_bad_inputs():
    assert (ad.replicate_groups(["a", "a"], ["clean", "clean"], [0.1, 0.2]) == -1).all()
    with pytest.raises(DomainError, match="surface"):
        ad.replicate_groups(["a", "a"], ["clean"], [0.1, 0.2])
    with pytest.raises(DomainError, match="drop_height"):
        ad.replicate_groups(["a"], ["clean"], [-0.1])
    with pytest.raises(DomainError, match="resolution"):
        ad.replicate_groups(["a"], ["clean"], [0.1], resolution=(-0.1, 0.0))


# ---------------------------------------------------------------------------------- pure error


def test_pure_error_recovers_sigma_abs_and_sigma_rel_within_their_stderr():
    rng = np.random.default_rng(11)
    za, zr = [], []
    for _ in range(CAMPAIGNS):
        ind, surf, h, y, _ = campaign(rng)
        r = ad.pure_error(ad.replicate_groups(ind, surf, h), y)
        assert r.determinable == "both" and r.dof == r.n_groups == y.size // 2
        if not any(r.at_bound):
            za.append((r.sigma_abs - SA) / r.sigma_abs_stderr)
            zr.append((r.sigma_rel - SR) / r.sigma_rel_stderr)
    za, zr = np.array(za), np.array(zr)
    assert za.size > 0.95 * CAMPAIGNS
    for z in (za, zr):
        # the stderr describe the scatter: ~68 % within 1 stderr, ~95 % within 2, the z's sd near 1
        assert 0.58 < np.mean(np.abs(z) < 1) < 0.78 and np.mean(np.abs(z) < 2) > 0.9
        assert 0.85 < z.std() < 1.2 and abs(z.mean()) < 0.35
    # five drops per height: one campaign within 2 stderr
    ind, surf, h, y, _ = campaign(np.random.default_rng(3), reps=5)
    r = ad.pure_error(ad.replicate_groups(ind, surf, h), y)
    assert abs(r.sigma_abs - SA) < 2 * r.sigma_abs_stderr and abs(r.sigma_rel - SR) < 2 * r.sigma_rel_stderr


def test_pure_error_of_a_constant_sigma_is_the_pooled_variance():
    # REML: a σ that does not vary with h' comes out as sqrt(ΣSS/Σ(n − 1)), and σ_rel at its bound
    dev = np.array([-1.0, 0.0, 1.0])
    scale = np.linspace(2e-3, 1.5e-3, 8)  # the scatter shrinks a little as h' grows
    y = (np.linspace(0.05, 0.6, 8)[:, None] + scale[:, None] * dev).ravel()
    r = ad.pure_error(np.repeat(np.arange(8), 3), y)
    assert r.at_bound == (False, True) and r.sigma_rel == 0.0 and r.sigma_rel_stderr is None
    assert r.upper95[1] is not None and r.upper95[1] > 0 and r.upper95[0] is None
    assert r.sigma_abs == pytest.approx(math.sqrt(np.sum(2 * scale**2) / 16), rel=1e-9)


def test_pure_error_reports_a_combined_sigma_when_every_group_sits_at_one_height():
    rng = np.random.default_rng(5)
    y = 0.2 + rng.standard_normal((20, 3)) * 0.0065
    r = ad.pure_error(np.repeat(np.arange(20), 3), y.ravel())
    assert r.determinable == "combined" and abs(r.correlation) > ad.SEPARABLE_CORRELATION
    assert r.sigma_abs is None and r.sigma_rel is None and r.at_bound == (False, False)
    assert r.reference_rebound == pytest.approx(0.2, rel=0.01)
    assert abs(r.sigma_combined - 0.0065) < 2.5 * r.sigma_combined_stderr


def test_pure_error_without_replicates_and_with_a_stuck_drop():
    assert not ad.pure_error([-1, -1], [0.1, 0.2])
    assert "no replicate" in ad.pure_error([-1, -1], [0.1, 0.2]).reason
    assert not ad.pure_error([0, 0], [0.1, 0.1])  # no scatter
    with pytest.raises(DomainError, match="rebound"):
        ad.pure_error([0, 0], [0.0, 0.1])
    with pytest.raises(DomainError, match="groups"):
        ad.pure_error([0.0, 0.0], [0.1, 0.1])


# --------------------------------------------------------------------------------- lack of fit


def lof_p(rng, **kw):
    ind, surf, h, y, _ = campaign(rng, **kw)
    model, sig, p = fit(ind, surf, h, y)
    return ad.lack_of_fit(y, model, sig, ad.replicate_groups(ind, surf, h), p)


def test_lack_of_fit_false_alarm_rate_is_near_its_nominal_5_percent():
    rng = np.random.default_rng(21)
    p = np.array([lof_p(rng).p for _ in range(CAMPAIGNS)])
    assert RATE_LOW <= np.mean(p < 0.05) <= RATE_HIGH, np.mean(p < 0.05)
    assert np.mean(p < ad.ALARM_P) <= 0.01


def test_lack_of_fit_fires_on_the_wrong_shape():
    # the data follow n = 1.0 (β = 0.7), the fit holds n = 0.55
    r = lof_p(np.random.default_rng(22), beta=0.7)
    assert r.p < 1e-6 and r.f > 3
    d = r.diagnostic()
    assert d is not None and d.code == "model_inadequate" and "lack-of-fit F test" in d.message
    assert lof_p(np.random.default_rng(23)).diagnostic() is None


def test_lack_of_fit_splits_the_weighted_sum_of_squares_exactly():
    ind, surf, h, y, _ = campaign(np.random.default_rng(24))
    model, sig, p = fit(ind, surf, h, y)
    g = ad.replicate_groups(ind, surf, h)
    g[:3] = -1  # a few unreplicated rows are their own levels
    r = ad.lack_of_fit(y, model, sig, g, p)
    assert r.ss_lof + r.ss_pe == pytest.approx(np.sum(((y - model) / sig) ** 2), rel=1e-12)
    c = np.unique(g[g >= 0]).size + int((g < 0).sum())
    assert (r.dof_pe, r.dof_lof) == (y.size - c, c - p)
    # F does not depend on the scale of σ
    assert ad.lack_of_fit(y, model, 3 * sig, g, p).f == pytest.approx(r.f, rel=1e-12)


def test_lack_of_fit_declines_without_replicates_or_dof():
    y = np.array([0.1, 0.2, 0.3])
    r = ad.lack_of_fit(y, y, [0.01] * 3, [-1, -1, -1], 1)
    assert not r and "no replicate" in r.reason
    r = ad.lack_of_fit([0.1, 0.11, 0.2, 0.21], [0.1] * 2 + [0.2] * 2, [0.01] * 4, [0, 0, 1, 1], 2)
    assert not r and "no degrees of freedom" in r.reason
    with pytest.raises(DomainError, match="sigma"):
        ad.lack_of_fit(y, y, [0.01, 0.0, 0.01], [0, 0, -1], 1)


# ---------------------------------------------------------------------------------- rate trend


def trend(rng, **kw):
    ind, surf, h, y, _ = campaign(rng, **kw)
    _, sig, _ = fit(ind, surf, h, y)
    t = surf == "talc"
    return ad.rate_trend(h[t], y[t], sig[t], ind[t])


def test_rate_trend_false_alarm_rate_is_near_its_nominal_5_percent():
    rng = np.random.default_rng(31)
    p = np.array([trend(rng).p for _ in range(CAMPAIGNS)])
    assert RATE_LOW <= np.mean(p < 0.05) <= RATE_HIGH, np.mean(p < 0.05)


def test_rate_trend_fires_on_a_rate_dependent_alpha0():
    r = trend(np.random.default_rng(32), talc_m=-0.08)
    assert r.p < ad.ALARM_P and r.slope < 0 and r.dof == r.n_rows - 4 - 1
    d = r.diagnostic()
    assert d is not None and d.code == "alpha0_rate_dependent" and "v^m" in d.message
    assert trend(np.random.default_rng(33)).diagnostic() is None


def test_rate_trend_recovers_the_exponent_of_noiseless_data():
    h = np.repeat([0.02, 0.05, 0.1, 0.2, 0.5], 2)
    ind = np.tile(["a", "b"], 5)
    a0 = np.where(ind == "a", 0.6, 0.7)
    y = a0 * h * np.sqrt(2 * G * h) ** -0.05
    r = ad.rate_trend(h, y, 0.03 * y, ind)  # σ ∝ h': the bias correction is a constant
    assert r.slope == pytest.approx(-0.05, abs=1e-12) and r.n_indenters == 2
    assert r.speed_range == pytest.approx((math.sqrt(2 * G * 0.02), math.sqrt(2 * G * 0.5)))


def test_rate_trend_scales_by_chi2_red_only_when_sigma_is_estimated():
    rng = np.random.default_rng(34)
    h = np.repeat([0.02, 0.05, 0.1, 0.2, 0.5], 4)
    y = 0.6 * h * (1 + 0.06 * rng.standard_normal(h.size))  # twice the scatter σ says
    est = ad.rate_trend(h, y, 0.03 * y)
    known = ad.rate_trend(h, y, 0.03 * y, sigma_estimated=False)
    assert est.scaled and not known.scaled and est.chi2_red > 1
    assert est.stderr == pytest.approx(known.stderr * math.sqrt(est.chi2_red))


def test_rate_trend_needs_two_heights():
    r = ad.rate_trend([0.1, 0.1, 0.1004], [0.06, 0.061, 0.062], [0.002] * 3)
    assert not r and "one height" in r.reason
    with pytest.raises(DomainError, match="rebound"):
        ad.rate_trend([0.1, 0.2], [0.0, 0.1], [0.002] * 2)


# ---------------------------------------------------------------------------- talc consistency


def consistency(rng, **kw):
    ind, surf, h, y, _ = campaign(rng, **kw)
    _, sig, _ = fit(ind, surf, h, y)
    t = surf == "talc"
    return ad.talc_consistency(ind[t], h[t], y[t], sig[t])


def test_talc_consistency_false_alarm_rate_is_at_most_its_nominal_5_percent():
    # scaling by χ²_red only when > 1 makes the test conservative (3.9 % measured on 10000 campaigns)
    rng = np.random.default_rng(41)
    p = np.array([consistency(rng).p for _ in range(CAMPAIGNS)])
    assert 0.005 <= np.mean(p < 0.05) <= RATE_HIGH, np.mean(p < 0.05)


def test_talc_consistency_fires_on_an_indenter_with_another_alpha0():
    r = consistency(np.random.default_rng(42), alpha_off={"ball2": 0.06})
    assert r.p < ad.ALARM_P and r.worst == "ball2" and r.dof == 3
    d = r.diagnostic()
    assert d is not None and d.code == "alpha0_inconsistent" and "ball2" in d.message
    assert consistency(np.random.default_rng(43)).diagnostic() is None


def test_talc_consistency_weighted_means_and_the_f_test_of_overdispersed_data():
    rng = np.random.default_rng(44)
    h = np.tile([0.05, 0.1, 0.2, 0.4], 6)
    ind = np.repeat(["a", "b", "c"], 8)
    y = 0.62 * h * (1 + 0.06 * rng.standard_normal(h.size))
    sig = 0.03 * 0.62 * h  # half the real scatter
    r = ad.talc_consistency(ind, h, y, sig)
    assert r.kind == "F" and r.scale > 1.5 and r.dof_within == 21
    w = (h / sig) ** 2
    for a in r.per_indenter:
        s = ind == a.indenter
        assert a.alpha0 == pytest.approx(np.sum(w[s] * y[s] / h[s]) / np.sum(w[s]))
        assert a.stderr == pytest.approx(math.sqrt(r.scale / np.sum(w[s])))
    assert not ad.talc_consistency(["a", "a"], [0.1, 0.2], [0.06, 0.12], [0.002] * 2)


# --------------------------------------------------------------------------- stuck and bounced


def test_stuck_and_bounced_names_the_file_and_rows():
    ind = ["ball2"] * 5 + ["ball3"]
    surf = ["clean"] * 4 + ["talc", "clean"]
    h = [0.15, 0.15, 0.1502, 0.3, 0.15, 0.15]
    y = [0.0, 0.004, 0.0, 0.09, 0.09, 0.0]
    out = ad.stuck_and_bounced(ind, surf, h, y, [12, 13, 14, 15, 16, 17], ["drops.csv"] * 6)
    assert len(out) == 1
    (s,) = out
    assert s.indenter == "ball2" and s.stuck == (("drops.csv", 12), ("drops.csv", 14))
    assert s.bounced == (("drops.csv", 13),) and s.drop_height == pytest.approx(0.15007, rel=1e-4)
    d = s.diagnostic()
    assert d.code == "stuck_and_bounced" and "drops.csv rows 12, 14" in d.message and "row 13" in d.message


def test_stuck_and_bounced_is_quiet_when_sticking_follows_the_height():
    ind = ["ball2"] * 6
    h = [0.1, 0.1, 0.15, 0.2, 0.3, 0.3]
    y = [0.0, 0.0, 0.0, 0.01, 0.05, 0.05]
    assert ad.stuck_and_bounced(ind, ["clean"] * 6, h, y, range(1, 7), ["x.csv"] * 6) == ()


# ------------------------------------------------------------------------------- boundary LR


def test_chibar_pvalues_match_a_monte_carlo_of_h_c_at_its_boundary():
    # no adhesion in the truth (h' = α0·h); the alternative adds −c·h^β (c = α0·h_c^(1−β) ≥ 0, n held)
    rng = np.random.default_rng(51)
    _, surf, h, _, _ = campaign(rng)
    mu = ALPHA0 * h
    sig = np.sqrt(SA**2 + (SR * mu) ** 2)
    x = np.c_[h, -np.where(surf == "clean", h**BETA, 0.0)] / sig[:, None]
    y = (mu + rng.standard_normal((2000, h.size)) * sig) / sig
    coef, *_ = np.linalg.lstsq(x, y.T, rcond=None)
    c0 = (x[:, :1].T @ y.T) / float(x[:, 0] @ x[:, 0])
    chi_null = np.sum((y.T - x[:, :1] @ c0) ** 2, axis=0)
    chi_alt = np.where(coef[1] >= 0, np.sum((y.T - x @ coef) ** 2, axis=0), chi_null)
    lr = chi_null - chi_alt
    assert 0.45 < np.mean(lr <= 1e-9) < 0.55  # half the campaigns sit at the boundary
    for q in (0.5, 1.0, 2.706, 3.841):
        assert np.mean(lr >= q) == pytest.approx(ad.chibar_pvalue(q, 1), abs=0.02)
    assert np.mean(ad.chibar_pvalue(lr, 1) < 0.05) == pytest.approx(0.05, abs=0.015)


def test_chibar_pvalues_of_two_parameters_one_on_the_boundary():
    rng = np.random.default_rng(52)
    z = rng.standard_normal((20000, 2))
    lr = z[:, 0] ** 2 + np.maximum(z[:, 1], 0.0) ** 2
    for q in (1.0, 3.0, 5.138):
        assert np.mean(lr >= q) == pytest.approx(ad.chibar_pvalue(q, 2), abs=0.01)
    assert ad.chibar_pvalue(5.138, 2) == pytest.approx(0.05, abs=5e-4)


def test_chibar_edge_values_and_errors():
    assert ad.chibar_pvalue(0.0, 1) == 1.0 and ad.chibar_pvalue(-1e-9, 1) == 1.0
    assert ad.chibar_pvalue(3.841458820694124, 1) == pytest.approx(0.025)
    with pytest.raises(DomainError, match="lr"):
        ad.chibar_pvalue(-0.5, 1)
    for bad in (0, 1.5, "two"):
        with pytest.raises(DomainError, match="df"):
            ad.chibar_pvalue(1.0, bad)


# ---------------------------------------------------------------------------------- Student t


def test_student_t_weights_down_weight_a_bad_group():
    # talc α0 by IRLS: one height's three drops misread 3 cm high (≈ 10σ)
    rng = np.random.default_rng(61)
    h = np.repeat([0.05, 0.1, 0.15, 0.2, 0.3, 0.4], 3)
    sig = np.sqrt(SA**2 + (SR * ALPHA0 * h) ** 2)
    y = ALPHA0 * h + rng.standard_normal(h.size) * sig
    bad = h == 0.15
    y[bad] += 0.03
    w_gauss = h**2 / sig**2
    a_gauss = np.sum(w_gauss * y / h) / np.sum(w_gauss)
    a = a_gauss
    for _ in range(30):
        wt = ad.student_t_weights((y - a * h) / sig)
        a = np.sum(wt * h * y / sig**2) / np.sum(wt * h * h / sig**2)
    wt = ad.student_t_weights((y - a * h) / sig)
    assert wt[bad].max() < 0.1 and wt[~bad].min() > 0.5
    assert abs(a - ALPHA0) < 0.3 * abs(a_gauss - ALPHA0)
    assert ad.student_t_weights(0.0, nu=4) == pytest.approx(1.25)
    with pytest.raises(DomainError, match="nu"):
        ad.student_t_weights([0.0], nu=0)


def test_student_t_nu_is_recovered_and_gaussian_data_go_to_the_upper_bound():
    rng = np.random.default_rng(62)
    r = ad.student_t_nu(2.0 * rng.standard_t(3.0, 3000))
    assert 2.3 < r.nu < 4.0 and r.scale == pytest.approx(2.0, rel=0.1) and r.at_bound is None
    g = ad.student_t_nu(rng.standard_normal(3000))
    assert g.nu > 20 and g.scale == pytest.approx(1.0, rel=0.1)
    with pytest.raises(DomainError, match="normalized_residuals"):
        ad.student_t_nu([0.1, 0.2])


def test_outlier_false_flags_stay_at_1_percent_per_campaign():
    rng = np.random.default_rng(63)
    flagged = [ad.outliers(rng.standard_normal(252)).flags.any() for _ in range(600)]
    assert np.sum(flagged) <= 12  # 6 expected; 12 or more has a 1.6 % chance
    o = ad.outliers(np.zeros(252))
    assert o.threshold == pytest.approx(4.108, abs=0.01)
    assert o.row_level == pytest.approx(0.0147, abs=0.0005)  # the t(4) level of that threshold


def test_outliers_flag_a_misread_rebound_and_name_it():
    ind, surf, h, y, _ = campaign(np.random.default_rng(64))
    y[10] += 0.03  # a 3 cm misreading
    model, sig, _ = fit(ind, surf, h, y)
    r = (y - model) / sig
    o = ad.outliers(r)
    assert o.rows.tolist() == [10]
    d = o.diagnostic(row=np.arange(2, y.size + 2), source=["drops.csv"] * y.size)
    assert d.code == "outlier" and "drops.csv row 12" in d.message
    ind, surf, h, y, _ = campaign(np.random.default_rng(65))
    model, sig, _ = fit(ind, surf, h, y)
    assert ad.outliers((y - model) / sig).diagnostic() is None


# ---------------------------------------------------------------------------------- invariants


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.01, 1.0), min_size=6, max_size=30),
    st.integers(0, 2**31 - 1),
    st.integers(0, 3),
)
def test_lack_of_fit_p_in_unit_interval_and_f_non_negative(heights, seed, n_params):
    rng = np.random.default_rng(seed)
    h = np.repeat(np.array(heights), 2)
    y = np.abs(0.6 * h + rng.standard_normal(h.size) * 0.01) + 1e-3
    g = ad.replicate_groups(["a"] * h.size, ["talc"] * h.size, h)
    r = ad.lack_of_fit(y, 0.6 * h, np.full(h.size, 0.01), g, n_params)
    if r:
        assert r.f >= 0 and 0.0 <= r.p <= 1.0 and r.dof_lof > 0 and r.dof_pe > 0
    else:
        assert r.reason
    pe = ad.pure_error(g, y)
    if pe:
        assert pe.sigma_combined > 0 and pe.dof > 0


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 200.0), st.floats(0.0, 50.0), st.integers(1, 5))
def test_chibar_p_is_a_decreasing_probability(lr, extra, df):
    p1, p2 = ad.chibar_pvalue(lr, df), ad.chibar_pvalue(lr + extra, df)
    assert 0.0 <= p2 <= p1 <= 1.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=50), st.floats(0.1, 100.0))
def test_student_t_weights_are_bounded_and_fall_with_the_residual(r, nu):
    r = np.array(r)
    w = ad.student_t_weights(r, nu)
    assert np.all(w > 0) and np.all(w <= (nu + 1) / nu * (1 + 1e-12))
    order = np.argsort(np.abs(r))
    assert np.all(np.diff(w[order]) <= 1e-12)


def test_replicate_group_ids_follow_the_joined_labels_and_match_a_per_row_clustering():
    """Ids in the order of indenter + surface as text (b10clean < b1talc), clusters anchored at their lowest h."""
    import numpy as np

    from reboundfit.fitting.checks import replicate_groups

    ind = np.array(["b1", "b10", "b1", "b10", "b1", "b1", "b1"], dtype=object)
    surf = np.array(["talc", "clean", "talc", "clean", "clean", "clean", "talc"])
    h = np.array([0.100, 0.300, 0.1004, 0.3001, 0.2, 0.2009, 0.1009])
    # b10/clean (0.3, 0.3001) first, then b1/clean (0.2, 0.2009), then b1/talc (0.1, 0.1004); 0.1009 is past
    # 0.5 mm of the cluster's lowest (0.1) though within it of 0.1004: a row of its own.
    assert replicate_groups(ind, surf, h).tolist() == [2, 0, 2, 0, 1, 1, -1]
