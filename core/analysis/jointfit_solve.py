"""Stage 2 of the joint fit: the minimum, the bounds, the covariance and the intervals.

:func:`minimise` runs a few batched Levenberg-Marquardt starts and polishes the best with lmfit's
``least_squares`` (trust-region reflective, analytic Jacobian, no χ² rescaling: the residuals are
already normalised by their σ).  :func:`uncertainty` then clips to the bounds, takes the
Gauss-Newton covariance and makes the intervals (covariance, profile or bootstrap).
"""

from __future__ import annotations

import math
import time
import warnings as pywarnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.analysis.error_estimate import ErrorEstimate, fit_errors, full_covariance, sandwich_covariance
from reboundfit.analysis.error_model import ErrorModel, ErrorSettings
from reboundfit.analysis.joint_result import THETA_NAMES, BootstrapSummary
from reboundfit.analysis.jointfit_setup import LOWER, UPPER
from reboundfit.analysis.likelihood import Problem
from reboundfit.analysis.solver import covariance, solve
from reboundfit.analysis.uncertainty import bootstrap, percentile_interval, profile_interval, strata_of
from reboundfit.constants import Z95
from reboundfit.diagnostics import DiagnosticLog
from reboundfit.jsonsafe import finite_or_none

if TYPE_CHECKING:
    from collections.abc import Callable

    from reboundfit.campaign.data import Campaign


@dataclass
class Solution:
    """The point found by :func:`minimise`."""

    theta: np.ndarray
    success: bool
    message: str
    covar_lm: np.ndarray | None  # lmfit's covariance of the varied components, when trusted
    errors: ErrorEstimate | None = None  # the error model (estimated or fixed) of the fit


@dataclass
class Uncertainty:
    """Bounds, covariance and intervals of θ (ln⟨k·w⟩ for the third component)."""

    theta: np.ndarray  # θ clipped to the bounds it reached
    at_bound: np.ndarray
    est: np.ndarray  # estimated: varied and not at a bound
    cov: np.ndarray  # 3×3, NaN where not estimated
    se: np.ndarray
    ci: np.ndarray  # 3×2
    bootstrap: BootstrapSummary | None = None


#: Above this many observations the multi-start and the error model's first estimate run on every k-th
#: observation of each indenter (about this many in all); the whole campaign is then solved from there.
MULTISTART_OBSERVATIONS = 20_000


@dataclass(frozen=True)
class IntervalOptions:
    """How the intervals are made (see :func:`~reboundfit.analysis.jointfit.fit_joint`)."""

    method: str = "profile"
    bootstrap: int = 0
    seed: int = 0
    progress: Callable[[int], None] | None = None


def minimise(
    prob: Problem,
    starts: np.ndarray,
    vary: np.ndarray,
    err: ErrorModel,
    max_nfev: int | None,
    log: DiagnosticLog,
    settings: ErrorSettings | None = None,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[Problem, Solution]:
    """The minimum of the negative log-likelihood; returns the (possibly reweighted) problem and it.

    With ``settings.estimating``, σ_abs and σ_rel are estimated with the physics
    (:func:`~reboundfit.analysis.error_estimate.fit_errors`); the solution's ``errors`` says what was used.
    """
    max_iter = 200 if max_nfev is None else max(1, int(max_nfev))
    lo, hi = (LOWER, UPPER) if bounds is None else bounds
    every = -(-prob.n_obs // MULTISTART_OBSERVATIONS)
    if every > 1:
        # A big campaign: the basin (and the error model to start from) is found on a thinned copy, then
        # the whole campaign is solved from there; the copy's notes are not the campaign's, so not logged.
        thin = _at_sigma(prob.thinned(every), starts, vary, err, settings, DiagnosticLog(), lo, hi, max_iter)
        starts, err = thin.theta[None, :], thin.err
    at = _at_sigma(prob, starts, vary, err, settings, log, lo, hi, max_iter, warm=every > 1)
    prob, theta, lm_conv, est = at.prob, at.theta, at.converged, at.est
    lm_out = lmfit_polish(prob, theta, vary, max_nfev, log, lo, hi)
    covar_lm = None
    if lm_out is not None:
        th_lm, ok_lm, msg_lm, covar_lm = lm_out
        s_lm = float(prob.objective(th_lm[None, :])[0])
        s_pre = at.objective
        if s_lm <= s_pre + 1e-9 * (1.0 + abs(s_pre)):
            theta, success = th_lm, ok_lm and (lm_conv or max_nfev is None)
            message = msg_lm
        else:
            success, covar_lm = lm_conv, None
            message = "batched Levenberg-Marquardt (lmfit found a worse point)"
    else:
        success = lm_conv
        message = "batched Levenberg-Marquardt (lmfit failed)"
    if max_nfev is not None:
        # A capped run: confirm with a full solve from the result whether it had converged.
        chk = solve(prob, theta[None, :], vary, lo, hi, max_iter=200)
        s_here = float(prob.objective(theta[None, :])[0])
        if float(chk.objective[0]) < s_here - 1e-6 * (1.0 + s_here):
            success = False
    if not success:
        message = f"the fit did not converge ({message})"
        log.add(
            "fit_failed",
            "the joint fit did not converge: the values are the last iterate and no uncertainty is reported",
        )
    return prob, Solution(theta, bool(success), message, covar_lm, est)


@dataclass
class _AtSigma:
    """The minimum at the error model's σ (before the lmfit polish)."""

    prob: Problem
    theta: np.ndarray
    objective: float
    converged: bool
    err: ErrorModel
    est: ErrorEstimate | None


def _at_sigma(
    prob: Problem,
    starts: np.ndarray,
    vary: np.ndarray,
    err: ErrorModel,
    settings: ErrorSettings | None,
    log: DiagnosticLog,
    lo: np.ndarray,
    hi: np.ndarray,
    max_iter: int,
    warm: bool = False,
) -> _AtSigma:
    """The best of the starts, reweighted (σ at the model's h'), then with σ estimated if asked.

    ``warm``: the one start is already the minimum for ``err`` (found on a thinned copy), so it is not
    first refitted at the observed-h' weights that the reweighting replaces at once.
    """
    estimating = settings is not None and settings.estimating
    if warm and (err.sigma_from == "model" or estimating):
        theta, lm_conv, pre, ib = starts[0].copy(), True, None, 0
    else:
        pre = solve(prob, starts, vary, lo, hi, max_iter=max_iter)
        ib = int(np.argmin(pre.objective))
        theta = pre.theta[ib].copy()
        lm_conv = bool(pre.converged[ib])
    if err.sigma_from == "model":
        # Iteratively reweighted: σ(h') at the model's h', two passes (weights frozen in the last one).
        for _ in range(2):
            prob = prob.reweighted(theta, err)
            pre = solve(prob, theta[None, :], vary, lo, hi, max_iter=max_iter)
            ib = 0
            theta = pre.theta[0].copy()
            lm_conv = bool(pre.converged[0])
    est = None
    if estimating:
        prob, theta, err, est = fit_errors(prob, theta, vary, lo, hi, settings, err, log, max_iter=max_iter)
        pre = solve(prob, theta[None, :], vary, lo, hi, max_iter=max_iter)
        ib = 0
        theta = pre.theta[0].copy()
        lm_conv = bool(pre.converged[0])
    return _AtSigma(prob, theta, float(pre.objective[ib]), lm_conv, err, est)


def lmfit_polish(
    prob: Problem,
    theta: np.ndarray,
    vary: np.ndarray,
    max_nfev: int | None,
    log: DiagnosticLog,
    lower: np.ndarray = LOWER,
    upper: np.ndarray = UPPER,
) -> tuple[np.ndarray, bool, str, np.ndarray | None] | None:
    """lmfit ``least_squares`` from ``theta`` with the analytic Jacobian; None if lmfit fails."""
    import lmfit

    names = ("alpha0", "n", "log_kw")
    params = lmfit.Parameters()
    for j, nm in enumerate(names):
        params.add(nm, value=float(theta[j]), min=float(lower[j]), max=float(upper[j]), vary=bool(vary[j]))
    vidx = np.flatnonzero(vary)
    base = theta.copy()

    def unpack(p: lmfit.Parameters) -> np.ndarray:
        th = base.copy()
        for j, nm in enumerate(names):
            th[j] = p[nm].value
        return th[None, :]

    def resid(p: lmfit.Parameters) -> np.ndarray:
        r, _ = prob.evaluate(unpack(p), jacobian=False)
        return r[0]

    def jac(p: lmfit.Parameters) -> np.ndarray:
        _, j = prob.evaluate(unpack(p))
        return j[0][:, vidx]

    if len(prob.residual_obs()) <= len(vidx):  # the residual count, without evaluating them
        log.add("fit_note", "as many parameters as residuals: the fit is exact and has no uncertainty")
    try:
        mini = lmfit.Minimizer(resid, params, scale_covar=False, nan_policy="raise")
        kws: dict[str, Any] = {"jac": jac}
        if max_nfev is not None:
            kws["max_nfev"] = int(max_nfev)
        # lmfit warns (e.g. sqrt of a negative covariance diagonal) instead of failing: catch, report, go on.
        with pywarnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
            pywarnings.simplefilter("always")
            res = mini.minimize(method="least_squares", **kws)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError, RuntimeError) as exc:
        log.add("fit_note", f"lmfit failed ({exc.__class__.__name__}: {exc}); the batched solver's result is used")
        return None
    for w in caught:
        log.add("fit_note", f"lmfit: {w.message}")
    th = unpack(res.params)[0]
    covar = getattr(res, "covar", None)
    if not getattr(res, "errorbars", False) or covar is None:
        covar = None
        log.add(
            "fit_note",
            "lmfit could not estimate uncertainties (stderr None); the Gauss-Newton covariance is tried instead",
        )
    else:
        covar = np.asarray(covar, dtype=float)
        if covar.shape != (len(vidx), len(vidx)) or not np.all(np.isfinite(covar)):
            covar = None
    stderrs = [res.params[nm].stderr for nm in names if res.params[nm].vary]
    if covar is not None and any(s is None or not np.isfinite(s) for s in stderrs):
        covar = None
    return th, bool(res.success), f"lmfit least_squares: {res.message}", covar


def _clip_to_bounds(
    theta: np.ndarray, vary: np.ndarray, log: DiagnosticLog, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    span = upper - lower
    at_lo = vary & (theta - lower <= 1e-6 * span)
    at_hi = vary & (upper - theta <= 1e-6 * span)
    for j in np.flatnonzero(at_lo | at_hi):
        nm = THETA_NAMES[j]
        bval = lower[j] if at_lo[j] else upper[j]
        shown = math.exp(bval) if nm == "kw" else bval
        log.add(
            "at_bound",
            f"{nm} is at its bound {shown:g}: its stderr and interval are not reported, the other "
            "uncertainties are conditional on it",
        )
    return np.where(at_lo, lower, np.where(at_hi, upper, theta)), at_lo | at_hi


def uncertainty(
    prob: Problem,
    campaign: Campaign,
    sol: Solution,
    vary: np.ndarray,
    opts: IntervalOptions,
    log: DiagnosticLog,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> Uncertainty:
    """Clip θ to its bounds, then its covariance, standard errors and 95 % intervals."""
    lo, hi = (LOWER, UPPER) if bounds is None else bounds
    s_min = float(prob.objective(sol.theta[None, :])[0])
    theta, at_bound = _clip_to_bounds(sol.theta, vary, log, lo, hi)
    est = vary & ~at_bound
    cov_full = np.full((3, 3), np.nan)
    if sol.success and est.any():
        if sol.covar_lm is not None and not at_bound.any():
            cov = sol.covar_lm
        else:
            cov, cov_note = covariance(prob, theta, est)
            if cov is None:
                log.add("fit_note", f"covariance not available: {cov_note}; stderr not reported")
        inflate = np.ones(3)
        ee = sol.errors
        if cov is not None and ee is not None and ee.estimated.any():
            cov_t, cov_log = full_covariance(prob, theta, est, ee)
            if cov_t is None:
                log.add(
                    "fit_note",
                    "the Hessian over the physics and the error model is not positive definite: the stderr "
                    "are conditional on the estimated sigma (its uncertainty is not included)",
                )
            else:
                ee.cov_log = cov_log
                # Never below the robust (sandwich) stderr: see error_estimate.sandwich_covariance.
                sand = sandwich_covariance(prob, theta, est)
                if sand is not None:
                    d = np.sqrt(np.maximum(np.diag(sand) / np.diag(cov_t), 1.0))
                    cov_t = cov_t * np.outer(d, d)
                inflate[est] = np.sqrt(np.diag(cov_t) / np.diag(cov))
                cov = cov_t
        if cov is not None:
            idx = np.flatnonzero(est)
            cov_full[np.ix_(idx, idx)] = cov
    else:
        inflate = np.ones(3)
    se = np.sqrt(np.where(np.diag(cov_full) > 0, np.diag(cov_full), np.nan))
    out = Uncertainty(theta, at_bound, est, cov_full, se, np.full((3, 2), np.nan))
    if sol.success:
        for j in np.flatnonzero(est):
            if np.isfinite(se[j]):
                out.ci[j] = theta[j] - Z95 * se[j], theta[j] + Z95 * se[j]
        if opts.method == "profile" and est.any():
            _profile_all(prob, out, s_min, vary, log, inflate, lo, hi)
        elif opts.method == "bootstrap" and est.any():
            nboot = int(opts.bootstrap) if int(opts.bootstrap) > 0 else 1000
            if int(opts.bootstrap) <= 0:
                log.add("fit_note", "bootstrap intervals asked with no resample count: 1000 resamples used")
            out.bootstrap = _bootstrap_all(campaign, prob, out, vary, nboot, opts, log, lo, hi)
    if opts.method != "bootstrap" and int(opts.bootstrap) > 0:
        log.add("fit_note", f"bootstrap={opts.bootstrap} ignored: intervals='{opts.method}'")
    return out


def _profile_all(
    prob: Problem,
    u: Uncertainty,
    s_min: float,
    vary: np.ndarray,
    log: DiagnosticLog,
    inflate: np.ndarray,
    lower: np.ndarray = LOWER,
    upper: np.ndarray = UPPER,
) -> None:
    """Profile intervals at the fitted σ, widened about θ by ``inflate`` (full/conditional stderr: the
    share of an estimated σ's uncertainty, which a profile at fixed σ misses)."""
    default_step = np.array([0.01, 0.05, 0.1])
    for j in np.flatnonzero(u.est):
        step = u.se[j] / inflate[j] if np.isfinite(u.se[j]) and u.se[j] > 0 else default_step[j]
        path = u.cov[:, j] / u.cov[j, j] if np.isfinite(u.cov[j, j]) and u.cov[j, j] > 0 else None
        lo, hi, s_best = profile_interval(prob, u.theta, s_min, j, vary, lower, upper, float(step), path=path)
        if s_best < s_min - 1e-3:
            log.add(
                "fit_note",
                f"the profile of {THETA_NAMES[j]} found a better fit (chi2 lower by {s_min - s_best:.3g}): "
                "the fit may not be at the global minimum",
            )
        for col, end in ((0, lo), (1, hi)):
            side = "lower" if col == 0 else "upper"
            if end.value is not None:
                u.ci[j, col] = u.theta[j] + inflate[j] * (end.value - u.theta[j])
            elif end.at_bound and j < 2:
                # α0 and n have physical bounds: the interval honestly extends to them.
                u.ci[j, col] = lower[j] if col == 0 else upper[j]
                log.add(
                    "fit_note",
                    f"profile of {THETA_NAMES[j]}: the 95 % interval extends to its {side} bound {u.ci[j, col]:g}",
                )
            else:
                u.ci[j, col] = np.nan
                log.add(
                    "fit_note",
                    f"profile of {THETA_NAMES[j]}: {side} end {end.note}; not reported (the data do not bound it)",
                )


def _bootstrap_all(
    campaign: Campaign,
    prob: Problem,
    u: Uncertainty,
    vary: np.ndarray,
    nboot: int,
    opts: IntervalOptions,
    log: DiagnosticLog,
    lower: np.ndarray = LOWER,
    upper: np.ndarray = UPPER,
) -> BootstrapSummary:
    d = campaign.drops
    keys = [f"{s}/{nm}" for s, nm in zip(d.surface, d.indenter, strict=True)]
    strata = strata_of(prob, keys)
    t0 = time.perf_counter()
    samples, conv = bootstrap(prob, u.theta, vary, lower, upper, strata, nboot, seed=opts.seed, progress=opts.progress)
    good = samples[conv]
    if conv.sum() < 0.9 * nboot:
        log.add("fit_note", f"only {int(conv.sum())} of {nboot} bootstrap refits converged; the intervals use those")
    std: dict[str, float | None] = {}
    for j in np.flatnonzero(u.est):
        col = good[:, j]
        lo, hi = percentile_interval(col)
        if lo is not None:
            u.ci[j] = lo, hi
        else:
            u.ci[j] = np.nan
            log.add("fit_note", f"bootstrap interval of {THETA_NAMES[j]} not available (too few converged refits)")
        vals = np.exp(col) if j == 2 else col
        std[THETA_NAMES[j]] = finite_or_none(np.std(vals, ddof=1)) if len(vals) > 1 else None
    return BootstrapSummary(int(nboot), int(conv.sum()), int(opts.seed), std, time.perf_counter() - t0)
