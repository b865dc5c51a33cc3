"""Analysis B of ``rebound fit``: one joint maximum-likelihood fit of a whole campaign.

The shared parameters are α0, n and ⟨k·w⟩ (fitted as ln⟨k·w⟩: the exponent
10/(6−3n) of Eq 17 is large, so h_c is linear in ln⟨k·w⟩ but not in ⟨k·w⟩);
E, ν and k are fixed by the caller, and w = ⟨k·w⟩/k.  Every indenter's h_c
follows from Eq 17, and every observation of the campaign enters the
likelihood of :mod:`reboundfit.analysis.likelihood` (talc rebounds, clean rebounds
through Eq 22, stuck drops and bounces as censored observations of h_c, and
measured critical heights), each with the measurement-error model of
:class:`~reboundfit.analysis.likelihood.ErrorModel`.

The fit itself is lmfit's ``least_squares`` (trust-region reflective, analytic
Jacobian, no χ² rescaling of the covariance since the residuals are already
normalised by their σ), started from the best of a few batched
Levenberg-Marquardt runs over a grid of n (the exponent makes the problem
multi-modal far from the optimum).  Uncertainties: Gauss-Newton covariance,
profile likelihood (default) or a stratified bootstrap
(:mod:`reboundfit.analysis.uncertainty`).  A variant with one free h_c per indenter
(α0 and n still shared) is compared by AIC/BIC and a likelihood-ratio test.

What is fitted depends on what the data can determine:

* α0 whenever there is a talc rebound or a clean bounce; otherwise it is
  held at the paper's 0.625 (⟨k·w⟩ then scales as α0^((8−n)/10)).
* ⟨k·w⟩ whenever some indenter's h_c is located by the data (a clean bounce
  or a measured h_c).  With talc drops only, α0 alone is fitted and the
  message says what else is needed.
* n when the data carry its information: h_c located for two indenters of
  different geometry, or one indenter's bounces at ≥ 2 distinct heights
  (≥ 3 without talc).  Otherwise it is held at the paper's 0.55.

The stages: :mod:`~reboundfit.analysis.jointfit_setup` (inventory, plan, starts),
:mod:`~reboundfit.analysis.jointfit_solve` (minimum, covariance, intervals),
:mod:`~reboundfit.analysis.jointfit_results` (reported numbers), :mod:`~reboundfit.analysis.free_hc`;
anything that cannot be estimated is reported as ``None`` with a warning,
never as NaN, and nothing raises except a campaign with nothing to fit.

Statistics reported
-------------------
* ``chi2`` = Σ r² over every residual (talc, clean, bounce and stuck censoring,
  critical) = −2 ln L + const: the quantity minimised.
* ``chi2_red`` = χ² of the Gaussian blocks only (talc, clean rebounds, measured
  h_c) / (their number − nvarys): the goodness-of-fit check of the error model
  (≈ 1 when it is right).  The censoring terms are ~0 for drops far from h_c and
  are not counted as degrees of freedom.
* ``ndata`` = observations (each drop once, each measured h_c once); ``aic`` =
  χ² + 2k and ``bic`` = χ² + k ln(ndata), with k the number of fitted
  parameters (the σ are known, so these are the exact −2 ln L forms, not lmfit's
  N ln(χ²/N) ones).
* stderr from the Gauss-Newton covariance (JᵀJ)⁻¹, not rescaled by χ²_red;
  ⟨k·w⟩'s stderr is ⟨k·w⟩·σ(ln⟨k·w⟩), w's is that over k, β's and ψ's follow from n's.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from reboundfit import validate as v
from reboundfit.analysis.error_estimate import ErrorEstimate, n_rebounds
from reboundfit.analysis.error_model import (
    SIGMA_ABS_BOUNDS,
    SIGMA_REL_BOUNDS,
    ErrorModel,
    ErrorSettings,
    critical_rel_from_repeats,
)
from reboundfit.analysis.free_hc import SharedFit
from reboundfit.analysis.free_hc import compare_free_hc as _compare_free_hc
from reboundfit.analysis.joint_result import THETA_NAMES, JointFit
from reboundfit.analysis.jointfit_results import Statistics, correlation, parameters, per_indenter, statistics
from reboundfit.analysis.jointfit_setup import (
    LOWER,
    UPPER,
    ModelSetup,
    data_warnings,
    inventory,
    plan,
    shared_problem,
    starts,
)
from reboundfit.analysis.jointfit_solve import IntervalOptions, minimise, uncertainty
from reboundfit.campaign.data import Campaign
from reboundfit.constants import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY
from reboundfit.diagnostics import DiagnosticLog
from reboundfit.equations.contact import elastic_constant
from reboundfit.errors import ReboundError
from reboundfit.params import PAPER

__all__ = ["INTERVAL_METHODS", "ErrorModel", "JointFit", "fit_joint"]

#: Interval methods accepted by :func:`fit_joint`.
INTERVAL_METHODS = ("covariance", "profile", "bootstrap")


def fit_joint(
    campaign: Campaign,
    *,
    young_modulus: float = PAPER.young_modulus,
    poisson: float = PAPER.poisson,
    k: float = PAPER.k,
    intervals: str = "profile",
    bootstrap: int = 0,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    errors: ErrorModel | None = None,
    compare_free_hc: bool = True,
    max_nfev: int | None = None,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    error_model: str | None = None,
    sigma_abs: float | None = None,
    sigma_rel: float | None = None,
    fix: dict[str, float] | None = None,
    bounds: dict[str, tuple[float | None, float | None]] | None = None,
) -> JointFit:
    """Fit α0, n and ⟨k·w⟩ to every observation of a campaign at once (Eqs 17, 22); what is fitted
    depends on the data (:func:`~reboundfit.analysis.jointfit_setup.plan`, the module docstring).

    Parameters
    ----------
    campaign
        The data (drops and measured critical heights), in SI.
    young_modulus, poisson, k
        E [Pa], ν [1] and the crack-kinetics prefactor [m^-n s^n], fixed; w = ⟨k·w⟩/k.
    intervals
        ``"covariance"`` (value ± 1.96 σ; ln⟨k·w⟩ ± 1.96 σ for ⟨k·w⟩), ``"profile"``
        (profile likelihood, the default) or ``"bootstrap"`` (percentiles).
    bootstrap, seed, progress
        Resamples when ``intervals == "bootstrap"`` (1000 if 0), their seed, and a callback
        called with 1 per resample done.
    errors
        Measurement-error model to start from (or to use, with ``error_model="fixed"``); ``None`` =
        :class:`ErrorModel` defaults (σ_abs = 1 mm, σ_rel = 3 % on rebounds, 3 % on measured h_c and
        as censoring scale).
    error_model
        ``"estimate"`` (σ_abs, σ_rel of the rebounds by maximum likelihood with the physics, the
        relative σ of measured h_c from repeats: :mod:`~reboundfit.analysis.error_estimate`) or
        ``"fixed"``; ``None`` = ``"fixed"`` when ``errors`` is given, else ``"estimate"``.
    sigma_abs, sigma_rel
        Hold σ_abs [m] or σ_rel [1] at this value (the other may still be estimated).
    fix, bounds
        Hold parameters at a value, or bound them: keys of :data:`FIT_PARAMETERS` (``alpha0``, ``n``,
        ``kw`` in SI, ``sigma_abs_mm`` in mm, ``sigma_rel``); a bound is ``(low, high)``, ``None`` for
        no bound on that side.  A held parameter is reported with ``fitted`` false and no stderr; a
        fitted value at a bound gets an ``at_bound`` warning.
    compare_free_hc
        Also fit the variant with one free h_c per indenter and compare (AIC/BIC).
    max_nfev
        Cap on iterations / function evaluations (None = generous defaults); a
        fit stopped by it is reported as not converged.
    g, hertz_constant
        Gravity [m s^-2] and the 3.29 of Eqs 11, 17.

    Returns
    -------
    JointFit
        A fit that fails to converge or a singular covariance do not raise: they are in
        ``success``, ``message`` and ``warnings``.

    Raises
    ------
    ReboundError
        When nothing at all can be fitted (no talc rebound, no clean bounce and no measured
        critical height), or for an invalid option.
    """
    t_start = time.perf_counter()
    e_mod = float(v.positive("young_modulus", young_modulus))
    nu, kk = float(v.poisson_ratio(poisson)), float(v.positive("k", k))
    if intervals not in INTERVAL_METHODS:
        raise ReboundError(f"intervals must be one of {', '.join(INTERVAL_METHODS)}, got '{intervals}'")
    kind = error_model or ("fixed" if errors is not None else "estimate")
    hold, theta_bounds, settings = user_options(kind, sigma_abs, sigma_rel, fix, bounds)
    err = _initial_errors(campaign, errors, settings)
    max_iter = 200 if max_nfev is None else max(1, int(max_nfev))
    ms = ModelSetup(float(elastic_constant(e_mod, nu)), err, g, hertz_constant, max_iter)
    log = DiagnosticLog()
    inv = inventory(campaign)
    data_warnings(campaign, inv, log)
    pl = plan(campaign, inv, log, hold)
    prob = shared_problem(campaign, ms, pl)
    prob, sol = minimise(prob, starts(prob, campaign, err, pl), pl.vary, err, max_nfev, log, settings, theta_bounds)
    if sol.errors is None:
        sol.errors = ErrorEstimate("fixed", err, np.zeros(2, bool), np.full((2, 2), np.nan), 0, n_rebounds(prob))
    sol.errors.critical_dof = crit_dof(campaign, settings)
    err = sol.errors.errors
    ms = replace(ms, errors=err)
    t_fit = time.perf_counter() - t_start
    t0 = time.perf_counter()
    unc = uncertainty(
        prob, campaign, sol, pl.vary, IntervalOptions(intervals, bootstrap, seed, progress), log, theta_bounds
    )
    t_int = time.perf_counter() - t0
    # No stderr (or one wider than the parameter's whole range: a covariance singular but for rounding)
    # and no profile interval bounded on both sides inside the range: not identified.
    bounded = np.isfinite(unc.ci).all(axis=1) & (unc.ci[:, 0] > theta_bounds[0]) & (unc.ci[:, 1] < theta_bounds[1])
    no_se = ~(unc.se <= theta_bounds[1] - theta_bounds[0])
    unidentified = unc.est & no_se & ~bounded if sol.success else np.zeros(3, dtype=bool)
    for j in np.flatnonzero(unidentified):
        unc.se[j] = np.nan
        unc.ci[j] = np.nan
        unc.cov[j, :] = unc.cov[:, j] = np.nan
        log.add(
            "underdetermined",
            f"{THETA_NAMES[j]} cannot be identified by these data (its covariance is singular): reported as "
            "null, not as a number",
        )
    stats = statistics(prob, unc.theta, pl.vary)
    _quality_notes(
        campaign,
        prob,
        unc.theta,
        stats,
        unc.theta[0] if pl.has_hc and sol.success else None,
        bool(sol.errors.estimated.any()),
        log,
    )
    indenters, residuals = per_indenter(campaign, inv, prob, unc.theta, pl.has_hc, unc.cov, unc.est)
    t1 = time.perf_counter()
    shared = SharedFit(prob, unc.theta, pl.vary, stats)
    free = _compare_free_hc(campaign, inv, shared, ms, log) if compare_free_hc and pl.has_hc else None
    if free is not None and free.success and free.lr_pvalue is not None and free.lr_pvalue < INADEQUATE_P:
        log.add(
            "model_inadequate",
            f"free-h_c likelihood-ratio test: one h_c per indenter fits better than Eq 17 with one ⟨k·w⟩ "
            f"(p = {free.lr_pvalue:.2g}, {free.lr_dof} dof): ⟨k·w⟩ or n is not common to every indenter",
        )
    t_free = time.perf_counter() - t1
    return JointFit(
        success=sol.success,
        message=sol.message if pl.talc_only_message is None else f"{sol.message}; {pl.talc_only_message}",
        fitted=[THETA_NAMES[j] for j in range(3) if pl.vary[j]],
        fixed=pl.fixed,
        parameters=parameters(unc.theta, pl.vary, pl.fixed, unc.se, unc.ci, kk, unidentified),
        interval_method=intervals,
        covariance=unc.cov,
        correlation=correlation(unc.cov, unc.se, unc.est, sol.success),
        **vars(stats),
        indenters=indenters,
        residuals=residuals,
        free_hc=free,
        warnings=list(log),
        young_modulus=e_mod,
        poisson=nu,
        k=kk,
        error_model=sol.errors.to_dict(),
        bootstrap=unc.bootstrap,
        timing_s={"fit": t_fit, "intervals": t_int, "free_hc": t_free, "total": time.perf_counter() - t_start},
    )


#: Parameters that ``fix`` and ``bounds`` name (θ in SI, σ_abs in mm, σ_rel as a fraction).
FIT_PARAMETERS = ("alpha0", "n", "kw", "sigma_abs_mm", "sigma_rel")


def user_options(
    kind: str,
    sigma_abs: float | None,
    sigma_rel: float | None,
    fix: dict[str, float] | None,
    bounds: dict[str, tuple[float | None, float | None]] | None,
) -> tuple[dict[str, float], tuple[np.ndarray, np.ndarray], ErrorSettings]:
    """Held θ values, the bounds of θ (ln for ⟨k·w⟩) and the error settings, checked."""
    fix, bounds = dict(fix or {}), dict(bounds or {})
    for what, d in (("fix", fix), ("bound", bounds)):
        for nm in d:
            if nm not in FIT_PARAMETERS:
                raise ReboundError(f"--{what} {nm}: unknown parameter (one of {', '.join(FIT_PARAMETERS)})")
    hold = {nm: float(fix[nm]) for nm in ("alpha0", "n", "kw") if nm in fix}
    for nm, val in hold.items():
        j = THETA_NAMES.index(nm)
        x = math.log(val) if j == 2 and val > 0 else val
        if not ((j == 2 and val > 0) or j < 2) or not LOWER[j] <= x <= UPPER[j]:
            raise ReboundError(f"--fix {nm}={val:g}: outside the fit's range")
    lo, hi = LOWER.copy(), UPPER.copy()
    for j, nm in enumerate(THETA_NAMES):
        if nm not in bounds:
            continue
        b_lo, b_hi = bounds[nm]
        for side, b in ((0, b_lo), (1, b_hi)):
            if b is None:
                continue
            if j == 2 and b <= 0:
                raise ReboundError(f"--bound kw: the bounds must be > 0, got {b:g}")
            x = math.log(b) if j == 2 else float(b)
            if side == 0:
                lo[j] = max(lo[j], x)
            else:
                hi[j] = min(hi[j], x)
        if not lo[j] < hi[j]:
            raise ReboundError(f"--bound {nm}: the low end must be below the high end (and inside the fit's range)")
    if "sigma_abs_mm" in fix:
        sigma_abs = float(fix["sigma_abs_mm"]) * 1e-3
    if "sigma_rel" in fix:
        sigma_rel = float(fix["sigma_rel"])
    sb = {}
    for nm, key, scale, default in (
        ("sigma_abs_mm", "abs_bounds", 1e-3, SIGMA_ABS_BOUNDS),
        ("sigma_rel", "rel_bounds", 1.0, SIGMA_REL_BOUNDS),
    ):
        if nm in bounds:
            b_lo, b_hi = bounds[nm]
            lo_v = default[0] if b_lo is None else max(default[0], float(b_lo) * scale)
            hi_v = default[1] if b_hi is None else min(default[1], float(b_hi) * scale)
            if not 0 < lo_v < hi_v:
                raise ReboundError(f"--bound {nm}: the low end must be below the high end, both > 0")
            sb[key] = (lo_v, hi_v)
    return hold, (lo, hi), ErrorSettings(kind, sigma_abs, sigma_rel, **sb)


def crit_dof(campaign: Campaign, settings: ErrorSettings) -> int:
    """Degrees of freedom of the repeats behind the critical σ (0 when assumed)."""
    if settings.kind != "estimate":
        return 0
    return critical_rel_from_repeats(campaign.critical.indenter, campaign.critical.critical_height)[1]


def _initial_errors(campaign: Campaign, errors: ErrorModel | None, settings: ErrorSettings) -> ErrorModel:
    """The error model the fit starts from: ``errors`` or the defaults, with held σ and, when estimating,
    the critical σ from repeats (the censoring scale follows it)."""
    base = settings.initial() if errors is None else errors
    if settings.sigma_abs is not None:
        base = replace(base, rebound_abs=settings.sigma_abs)
    if settings.sigma_rel is not None:
        base = replace(base, rebound_rel=settings.sigma_rel)
    if settings.kind == "estimate":
        rel, dof = critical_rel_from_repeats(campaign.critical.indenter, campaign.critical.critical_height)
        if dof > 0:
            base = replace(base, critical_rel=rel, censor_rel=None)
    return base


#: p-value below which a test of the model says it does not describe the data.
INADEQUATE_P = 1e-3


def residual_trend(prob, theta: np.ndarray) -> tuple[float, float, int] | None:
    """Slope of the clean bounces' normalised residuals against ln(h/h_c), its t-statistic and the count.

    Under the model the residuals have no trend; a clear slope says Eq 22's shape (β, the exponent of
    h_c/h) is not the data's.  None with fewer than 5 bounces or one distinct ln(h/h_c).
    """
    nb = len(prob.bounce_h)
    if nb < 5:
        return None
    r = prob.evaluate(theta[None, :], jacobian=False)[0][0]
    nt = len(prob.talc_h)
    y = r[nt : nt + nb]
    lhc = prob.log_critical_heights(theta[None, :])[0][0]
    x = np.log(prob.bounce_h) - lhc[prob.bounce_ind]
    xm = x - x.mean()
    sxx = float(xm @ xm)
    if sxx <= 0:
        return None
    b = float(xm @ (y - y.mean())) / sxx
    res = y - y.mean() - b * xm
    s2 = float(res @ res) / (nb - 2)
    se = math.sqrt(s2 / sxx) if s2 > 0 else 0.0
    return b, (b / se if se > 0 else math.inf), nb


def _quality_notes(
    campaign: Campaign,
    prob,
    theta: np.ndarray,
    stats: Statistics,
    a0: float | None,
    estimated: bool,
    log: DiagnosticLog,
) -> None:
    """Tests of the model (``model_inadequate``, naming the test), and bounces above the talc line α0·h."""
    from scipy.stats import t as t_dist

    if not estimated and stats.chi2_red is not None and stats.chi2_red > 3.0:
        log.add(
            "model_inadequate",
            f"chi2_red = {stats.chi2_red:.3g} > 3 under the fixed error model: the model or the error model does "
            "not describe the data (the stderr assume the error model is right)",
        )
    if a0 is not None:
        tr = residual_trend(prob, theta)
        if tr is not None and np.isfinite(tr[1]):
            p = 2.0 * float(t_dist.sf(abs(tr[1]), tr[2] - 2))
            if p < INADEQUATE_P:
                log.add(
                    "model_inadequate",
                    f"residual-trend test: the clean bounces' normalised residuals trend with ln(h/h_c) "
                    f"(slope {tr[0]:+.3g} per unit ln(h/h_c), t = {tr[1]:.1f}, p = {p:.2g}, {tr[2]} bounces): "
                    "Eq 22's shape does not describe the rebounds",
                )
    if a0 is None:
        return
    d = campaign.drops
    above = (d.surface == "clean") & (d.rebound_height > 0) & (a0 * d.drop_height - d.rebound_height <= 0)
    if np.any(above):
        log.add(
            "input_note",
            f"{int(above.sum())} clean bounce(s) at or above the talc line alpha0*h (noise): kept in "
            "the joint fit, which takes no log of alpha0*h - h'",
        )
