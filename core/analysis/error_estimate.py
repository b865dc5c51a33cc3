"""The estimated error model: σ_abs and σ_rel of the rebound heights by maximum likelihood with the physics.

With σ(h')² = σ_abs² + (σ_rel·h')² unknown, −2 ln L of the Gaussian rebound blocks is
``Σ [e_i²/σ_i² + ln σ_i²]``: the least-squares trick alone cannot estimate σ.  The fit is profiled:
:func:`fit_errors` alternates the physics fit at fixed σ (the batched Levenberg-Marquardt of
:mod:`~reboundfit.analysis.likelihood`) with the two-parameter ML step of
:func:`~reboundfit.analysis.error_model.ml_sigma` for (ln σ_abs, ln σ_rel), until both settle.  The
log term carries the factor c = (N − p)/N (N rebound heights, p physics parameters), the REML-like
correction that makes a constant σ come out as Σe²/(N − p) instead of the ML Σe²/N, which is biased
low when N is small.  σ is evaluated at the model's h' (as for the fixed model).

:func:`full_covariance` then takes the covariance of (θ, ln σ_abs, ln σ_rel) from the Hessian of
the whole objective (central differences, σ at the fitted model heights), so that the physics
stderr include the uncertainty of σ through the cross terms.  Talc and clean rebounds share σ; the
relative σ of a measured h_c comes from repeats where there are some (an indenter with ≥ 2
measured h_c), else the default 3 %, and the censoring scale follows it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from reboundfit.analysis.error_model import (
    SIGMA_ABS_BOUNDS,
    SIGMA_REL_BOUNDS,
    ErrorModel,
    ErrorSettings,
    ml_sigma,
)
from reboundfit.analysis.likelihood import Problem
from reboundfit.analysis.solver import solve
from reboundfit.diagnostics import DiagnosticLog

#: Rebound heights needed per estimated parameter (physics + σ), plus a margin, to estimate σ.
PER_PARAMETER = 2
#: Δ(−2 ln L) of a one-parameter 95 % limit.
CHI2_95 = 3.841458820694124
MARGIN = 4


@dataclass
class ErrorEstimate:
    """The error model a fit used, and how it was obtained.

    Attributes
    ----------
    kind
        ``"estimated"`` (some σ estimated) or ``"fixed"``.
    errors
        The resolved :class:`ErrorModel`.
    estimated
        Whether σ_abs, σ_rel were estimated (held or fixed otherwise).
    cov_log
        2×2 covariance of (ln σ_abs, ln σ_rel) (NaN where not estimated), from :func:`full_covariance`.
    critical_dof
        Degrees of freedom of the repeats behind ``errors.critical_rel`` (0: the default assumed).
    n_rebounds
        Rebound heights (talc and clean) that informed σ.
    """

    kind: str
    errors: ErrorModel
    estimated: np.ndarray
    cov_log: np.ndarray
    critical_dof: int
    n_rebounds: int
    dof_factor: float = 1.0
    at_floor: tuple[bool, bool] = (False, False)

    def stderr(self, j: int) -> float | None:
        """stderr of σ_abs (j = 0) [m] or σ_rel (j = 1) [1], by the delta method from ln σ; None if held."""
        var = self.cov_log[j, j]
        if not self.estimated[j] or not np.isfinite(var) or var <= 0:
            return None
        value = self.errors.rebound_abs if j == 0 else self.errors.rebound_rel
        return value * math.sqrt(float(var))

    def to_dict(self) -> dict[str, Any]:
        """``report.json``'s ``"error_model"``."""
        e = self.errors
        return {
            "kind": self.kind,
            "sigma_abs_m": {
                "value": e.rebound_abs,
                "stderr": self.stderr(0),
                "fitted": bool(self.estimated[0] or self.at_floor[0]),
            },
            "sigma_rel": {
                "value": e.rebound_rel,
                "stderr": self.stderr(1),
                "fitted": bool(self.estimated[1] or self.at_floor[1]),
            },
            "critical_rel": {
                "value": e.critical_rel,
                "from_repeats": self.critical_dof > 0,
                "dof": self.critical_dof,
            },
            "censor_rel": e.censor_scale,
            "sigma_from": e.sigma_from,
            "n_rebounds": self.n_rebounds,
            "dof_factor": self.dof_factor,
        }


def _rebound_parts(prob: Problem, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals e = h' − model [m] (as in the likelihood) and model h' ≥ 0 [m] of every rebound height."""
    r = prob.evaluate(theta[None, :], jacobian=False)[0][0]
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    e = np.concatenate([r[:nt] * prob.talc_sig, r[nt : nt + nb] * prob.bounce_sig])
    talc, clean = prob.model_rebounds(theta)
    return e, np.concatenate([talc, np.maximum(clean, 0.0)])


def n_rebounds(prob: Problem) -> int:
    """Rebound heights of a problem (talc and clean bounces)."""
    return len(prob.talc_h) + len(prob.bounce_h)


def fit_errors(
    prob: Problem,
    theta: np.ndarray,
    vary: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    settings: ErrorSettings,
    err: ErrorModel,
    log: DiagnosticLog,
    *,
    max_iter: int = 200,
    max_rounds: int = 40,
) -> tuple[Problem, np.ndarray, ErrorModel, ErrorEstimate]:
    """Alternate the physics fit at fixed σ with the ML step for σ; returns problem, θ, σ and the estimate."""
    hold = (settings.sigma_abs is not None, settings.sigma_rel is not None)
    nreb = n_rebounds(prob)
    n_est = 2 - sum(hold)
    p_phys = int(np.sum(vary))
    need = PER_PARAMETER * (p_phys + n_est) + MARGIN
    dof_factor = max(nreb - p_phys, 1) / max(nreb, 1)
    nan2 = np.full((2, 2), np.nan)
    if nreb < need:
        log.add(
            "underdetermined",
            f"the error model could not be estimated: {nreb} rebound height(s) for {p_phys + n_est} parameters "
            f"(at least {need} needed); the fixed sigma_abs = {err.rebound_abs * 1e3:g} mm and "
            f"sigma_rel = {err.rebound_rel:g} are assumed",
        )
        return prob, theta, err, ErrorEstimate("fixed", err, np.zeros(2, bool), nan2, 0, nreb)
    x = np.log([err.rebound_abs, err.rebound_rel])
    th = theta.copy()
    upper_limit = False
    for attempt in range(2):
        for _ in range(max_rounds):
            e, m = _rebound_parts(prob, th)
            x_new = np.array(ml_sigma(e, m, (x[0], x[1]), hold, dof_factor, (settings.abs_bounds, settings.rel_bounds)))
            err = replace(
                err,
                rebound_abs=err.rebound_abs if hold[0] else math.exp(x_new[0]),
                rebound_rel=err.rebound_rel if hold[1] else math.exp(x_new[1]),
            )
            prob = prob.reweighted(th, err)
            sol = solve(prob, th[None, :], vary, lower, upper, max_iter=max_iter)
            th_new = sol.theta[0]
            done = np.all(np.abs(x_new - x) < 1e-5) and np.all(np.abs(th_new - th) <= 1e-8 * (1 + np.abs(th)))
            x, th = x_new, th_new
            if done:
                break
        collapsed = not hold[0] and not hold[1] and x[0] <= math.log(settings.abs_bounds[0]) + 1e-6
        if attempt or not collapsed:
            break
        # σ_abs collapsed to its floor: the data cannot tell it from 0, and a σ ≈ σ_rel·h' puts nearly all
        # the weight on the lowest rebounds (the physics stderr then claim a precision the scatter lacks).
        # Hold it at the largest value the data allow (−2 ln L within 3.84 of its minimum: the 95 % upper limit).
        e, m = _rebound_parts(prob, th)
        up = _abs_upper_limit(e, m, x, dof_factor, settings)
        x[0] = math.log(up)
        err = replace(err, rebound_abs=up)
        hold = (True, hold[1])
        upper_limit = True
    if upper_limit:
        log.add(
            "fit_note",
            f"sigma_abs is not distinguishable from 0 in these data: held at its 95 % upper limit "
            f"{err.rebound_abs * 1e3:.3g} mm (a conservative weighting of the lowest rebounds)",
        )
    floors = [False, False]
    hold = (hold[0] and not upper_limit, hold[1])
    for j, nm, bnd, default, unit in (
        (0, "sigma_abs_mm", settings.abs_bounds, SIGMA_ABS_BOUNDS, 1e3),
        (1, "sigma_rel", settings.rel_bounds, SIGMA_REL_BOUNDS, 1.0),
    ):
        if hold[j] or (j == 0 and upper_limit):
            continue
        for side, b in enumerate(bnd):
            if abs(x[j] - math.log(b)) <= 1e-6:
                floors[j] = True
                if b == default[side]:
                    log.add("fit_note", f"the estimated {nm} is negligible (at its floor {b * unit:g}): held there")
                else:
                    log.add(
                        "at_bound",
                        f"{nm} is at its bound {b * unit:g}: its stderr is not reported, the other uncertainties "
                        "are conditional on it",
                    )
    estimated = np.array([not hold[0] and not floors[0], not hold[1] and not floors[1]])
    kind = "estimated" if estimated.any() else "fixed"
    return prob, th, err, ErrorEstimate(kind, err, estimated, nan2.copy(), 0, nreb, dof_factor, (floors[0], floors[1]))


def _sigma_objective(e2: np.ndarray, m2: np.ndarray, a: float, r: float, c: float) -> float:
    s = a * a + r * r * m2
    return float(np.sum(e2 / s + c * np.log(s)))


def _abs_upper_limit(e: np.ndarray, m: np.ndarray, x: np.ndarray, c: float, settings: ErrorSettings) -> float:
    """The largest σ_abs [m] whose profile objective (σ_rel re-fitted) is within 3.84 of the minimum (95 %)."""
    e2, m2 = e * e, m * m
    f_min = _sigma_objective(e2, m2, math.exp(x[0]), math.exp(x[1]), c)
    best = settings.abs_bounds[0]
    for a in np.geomspace(settings.abs_bounds[0], settings.abs_bounds[1], 121):
        lr = ml_sigma(e, m, (math.log(a), x[1]), (True, False), c, (settings.abs_bounds, settings.rel_bounds))[1]
        if _sigma_objective(e2, m2, float(a), math.exp(lr), c) <= f_min + CHI2_95:
            best = float(a)
    return best


def full_covariance(
    prob: Problem, theta: np.ndarray, est: np.ndarray, ee: ErrorEstimate
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Covariance of the estimated θ and of (ln σ_abs, ln σ_rel) from the Hessian of the whole objective.

    Returns
    -------
    cov_theta, cov_log
        ``(k, k)`` over ``est`` and the 2×2 of ln σ (NaN where held); ``(None, None)`` when the Hessian is
        not positive definite (the caller then keeps the covariance at fixed σ).
    """
    talc_m, clean_m = prob.model_rebounds(theta)
    m2 = np.concatenate([talc_m, np.maximum(clean_m, 0.0)]) ** 2
    nt = len(prob.talc_h)
    c = ee.dof_factor
    x0 = np.log([ee.errors.rebound_abs, ee.errors.rebound_rel])
    ti = np.flatnonzero(est)
    si = np.flatnonzero(ee.estimated)
    k, q = len(ti), len(si)
    if k == 0:
        return None, None

    nb = len(prob.bounce_h)
    raw: dict[bytes, np.ndarray] = {}  # unscaled residuals per θ: the stencil moves σ at fixed θ 2/3 of the time

    def objective(z: np.ndarray) -> float:
        th = theta.copy()
        th[ti] = z[:k]
        x = x0.copy()
        x[si] = z[k:]
        s2 = math.exp(2 * x[0]) + math.exp(2 * x[1]) * m2
        sig = np.sqrt(s2)
        key = th.tobytes()
        if key not in raw:
            raw[key] = prob.evaluate(th[None, :], jacobian=False, unscaled=True)[0][0]
        r = raw[key].copy()
        r[:nt] /= sig[:nt]
        r[nt : nt + nb] /= sig[nt:]
        return float(np.sum(r * r) + c * np.sum(np.log(s2)))

    z0 = np.concatenate([theta[ti], x0[si]])
    # Steps: a tenth of a rough stderr (θ from its magnitude, ln σ from the count of rebounds).
    step = np.concatenate(
        [1e-4 * np.maximum(np.abs(theta[ti]), 1.0), np.full(q, 0.3 / math.sqrt(max(ee.n_rebounds, 1)))]
    )
    nz = k + q
    f0 = objective(z0)
    hess = np.empty((nz, nz))
    for a in range(nz):
        for b in range(a, nz):
            if a == b:
                zp, zm = z0.copy(), z0.copy()
                zp[a] += step[a]
                zm[a] -= step[a]
                hess[a, a] = (objective(zp) - 2 * f0 + objective(zm)) / step[a] ** 2
            else:
                vals = []
                for sa, sb in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                    z = z0.copy()
                    z[a] += sa * step[a]
                    z[b] += sb * step[b]
                    vals.append(objective(z))
                hess[a, b] = hess[b, a] = (vals[0] - vals[1] - vals[2] + vals[3]) / (4 * step[a] * step[b])
    if not np.all(np.isfinite(hess)):
        return None, None
    scale = np.sqrt(np.abs(np.diag(hess)))
    if np.any(scale == 0):
        return None, None
    hn = hess / np.outer(scale, scale)
    try:
        w = np.linalg.eigvalsh(hn)
    except np.linalg.LinAlgError:
        return None, None
    if w.min() <= 1e-10 * w.max():
        return None, None
    cov = 2.0 * np.linalg.inv(hn) / np.outer(scale, scale)  # the objective is −2 ln L
    cov_log = np.full((2, 2), np.nan)
    cov_log[np.ix_(si, si)] = cov[k:, k:]
    return cov[:k, :k], cov_log


def sandwich_covariance(prob: Problem, theta: np.ndarray, est: np.ndarray) -> np.ndarray | None:
    """Robust (sandwich, HC3-like) covariance of the estimated θ, valid even when the σ are wrong.

    ``B M B`` with the bread ``B = (JᵀJ)⁻¹`` and the meat ``M = Σ_o s_o s_oᵀ``, ``s_o = Σ r J / (1 − h_o)``
    summed over each observation's residuals, ``h_o`` its leverage.  An estimated σ_abs can collapse
    towards 0 on a small campaign, putting nearly all the weight on the lowest rebounds; the
    model-based covariance then claims a precision the scatter does not have, and this one does not.
    """
    r, jac = prob.evaluate(theta[None, :])
    j = jac[0][:, est]
    r = r[0]
    if j.size == 0 or not np.all(np.isfinite(j)) or not np.all(np.isfinite(r)):
        return None
    try:
        bread = np.linalg.inv(j.T @ j)
    except np.linalg.LinAlgError:
        return None
    lev = np.einsum("ij,jk,ik->i", j, bread, j)
    obs = prob.residual_obs()
    n_obs = int(obs.max()) + 1 if obs.size else 0
    score = np.zeros((n_obs, j.shape[1]))
    np.add.at(score, obs, r[:, None] * j)
    lev_o = np.zeros(n_obs)
    np.add.at(lev_o, obs, lev)
    score /= (1.0 - np.minimum(lev_o, 0.9))[:, None]
    cov = bread @ (score.T @ score) @ bread
    return cov if np.all(np.isfinite(cov)) and np.all(np.diag(cov) > 0) else None
