"""Fitting α0, n and ⟨k·w⟩ with the time-resolved dynamics instead of the closed form.

The closed-form joint fit (:mod:`reboundfit.analysis.likelihood`) predicts each indenter's h_c
from Eq 17 (the crack speed replaced by ⟨V⟩ = a_max/τ) and h'(h) from Eq 22.  Here both come from
the contact dynamics of :mod:`reboundfit.simulation.dynamics` (the ``bulk_loss`` + ``adhesion``
effects, the batch integrator ``method="auto"``):

* the model h' of every talc drop and clean bounce is the simulated rebound height, all drops of
  the campaign integrated together in one :func:`~reboundfit.simulation.dynamics.simulate_drops`
  call (a bounce that the dynamics say sticks has h' = 0);
* each indenter's h_c is the dynamics' own critical height, found by the lockstep search
  :func:`~reboundfit.simulation.dynamics.critical_heights` (all indenters together, warm-started
  from the previous evaluation's values).

The residuals are those of the closed-form likelihood, block for block (talc, clean, the probit
censoring ``sqrt(−2 ln Φ(·/s))`` of bounces and of stuck drops, measured critical heights), with
the same σ: the weights are those of the closed-form problem reweighted at the closed-form joint
fit's optimum and then frozen, so the two models' χ² (= −2 ln L + const) and AIC = χ² + 2k, BIC =
χ² + k ln N (k = 3) are comparable term by term.  ``scipy.optimize.least_squares`` minimises χ² over
θ = (α0, n, ln⟨k·w⟩) with forward finite differences (each residual evaluation is one batch of drop
simulations plus the critical-height search); the standard errors are from ``(JᵀJ)^(-1)`` at the
optimum (σ known, no χ² rescaling, as the closed-form fit).

Bulk-loss convention of the dynamics: loading with ``K/√α0``, unloading with ``√α0·K`` (the
switch at maximum compression, :func:`reboundfit.simulation.effects.bulk_loss_moduli`), so that
talc gives h'/h = α0 exactly at every height.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reboundfit.analysis.error_model import ErrorModel
from reboundfit.analysis.likelihood import Problem, build_problem
from reboundfit.campaign.data import Campaign
from reboundfit.constants import STANDARD_GRAVITY
from reboundfit.equations.contact import elastic_constant as elastic_constant_of
from reboundfit.errors import DomainError
from reboundfit.simulation import dynamics

#: Names of θ, in order.
PARAMETER_NAMES: tuple[str, ...] = ("alpha0", "n", "kw")
_LOWER = np.array([0.02, 0.05, -math.inf])
_UPPER = np.array([0.999, 2.5, math.inf])
#: Relative bracket of the dynamics' h_c search: far below the change a finite-difference step makes.
CRITICAL_TOLERANCE = 1e-6
#: Relative finite-difference step of ``least_squares`` in θ = (α0, n, ln⟨k·w⟩).
DIFF_STEP = 1e-3


@dataclass
class DynamicFit:
    """Result of :func:`fit_dynamics` (SI).

    Attributes
    ----------
    values, stderr
        α0 [1], n [1], ⟨k·w⟩ [J m^-(2+n) s^n] and their standard errors.
    chi2, aic, bic
        Of the dynamics fit; ``closed_form_chi2/aic/bic`` the closed form's on the same residuals.
    critical_heights
        The dynamics' h_c per indenter at the optimum [m].
    residuals
        ``{"block", "indenter", "drop_height_m", "residual"}`` per residual (clean and talc heights).
    evaluations, seconds
        Residual evaluations and wall time of the fit.
    """

    values: dict[str, float]
    stderr: dict[str, float | None]
    chi2: float
    aic: float
    bic: float
    closed_form_chi2: float
    closed_form_aic: float
    closed_form_bic: float
    ndata: int
    critical_heights: dict[str, float]
    closed_form_critical_heights: dict[str, float]
    residuals: list[dict[str, Any]] = field(default_factory=list)
    closed_form_residuals: list[dict[str, Any]] = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0
    rtol: float = 1e-6
    status: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The ``"dynamics_fit"`` object of report.json (SI)."""
        units = {"alpha0": "1", "n": "1", "kw": "J m^-(2+n) s^n"}
        return {
            "model": "time-resolved dynamics (bulk_loss + adhesion, method auto)",
            "bulk_loss_convention": "K/sqrt(alpha0) loading, sqrt(alpha0) K unloading, switch at maximum compression",
            "parameters": {
                n: {"value": self.values[n], "stderr": self.stderr[n], "unit": units[n]} for n in PARAMETER_NAMES
            },
            "chi2": self.chi2,
            "aic": self.aic,
            "bic": self.bic,
            "closed_form": {"chi2": self.closed_form_chi2, "aic": self.closed_form_aic, "bic": self.closed_form_bic},
            "delta_aic": self.aic - self.closed_form_aic,
            "ndata": self.ndata,
            "critical_height_m": self.critical_heights,
            "closed_form_critical_height_m": self.closed_form_critical_heights,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "rtol": self.rtol,
            "status": self.status,
        }


class _Model:
    """The dynamics residuals of one campaign on the closed-form problem's observations."""

    def __init__(self, campaign: Campaign, problem: Problem, elastic_constant: float, k: float, rtol: float, g: float):
        self.prob = problem
        self.k = k
        self.K = elastic_constant
        self.rtol = rtol
        self.g = g
        self.inds = [campaign.indenters[n] for n in problem.names]
        self.starts: list[float] | None = None
        self.evaluations = 0

    def models(self, theta: np.ndarray, adhesive: bool) -> list[dynamics.DropModel]:
        a0, n, lkw = (float(x) for x in theta)
        adh = (math.exp(lkw) / self.k, self.k, n) if adhesive else None
        return [
            dynamics.DropModel(
                mass=i.mass,
                radius=i.radius,
                elastic_constant=self.K,
                alpha0=a0,
                adhesion=adh,
                g=self.g,
                rtol=self.rtol,
                method=dynamics.AUTO_METHOD,
            )
            for i in self.inds
        ]

    def critical_heights(self, theta: np.ndarray) -> np.ndarray:
        adhesive = self.models(theta, True)
        found = dynamics.critical_heights(adhesive, CRITICAL_TOLERANCE, self.starts)
        hc = np.array([s.critical_height for s in found])
        self.starts = [float(x) for x in hc]
        return hc

    def rebounds(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Simulated h' of the talc drops and the clean bounces, in one batch."""
        p = self.prob
        talc_m, adh_m = self.models(theta, False), self.models(theta, True)
        models = [talc_m[i] for i in p.talc_ind] + [adh_m[i] for i in p.bounce_ind]
        heights = [float(h) for h in np.concatenate([p.talc_h, p.bounce_h])]
        drops = dynamics.simulate_drops(models, heights) if models else []
        hp = np.array([d.rebound_height for d in drops], dtype=float)
        return hp[: len(p.talc_h)], hp[len(p.talc_h) :]

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        p = self.prob
        lhc = np.log(self.critical_heights(theta))[None, :]
        talc, clean = self.rebounds(theta)
        rs = [(p.talc_y - talc) / p.talc_sig, (p.bounce_y - clean) / p.bounce_sig]
        if len(p.bounce_h):
            rs.append(p.censoring(np.log(p.bounce_h)[None, :] - lhc[:, p.bounce_ind], -1.0)[0][0])
        if len(p.stuck_h):
            rs.append(p.censoring(lhc[:, p.stuck_ind] - np.log(p.stuck_h)[None, :], 1.0)[0][0])
        if len(p.crit_lnhc):
            rs.append((p.crit_lnhc - lhc[0, p.crit_ind]) / p.crit_sig)
        return np.concatenate(rs)


def _residual_rows(prob: Problem, names: list[str], r: np.ndarray) -> list[dict[str, Any]]:
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    rows = [
        {"block": "talc", "indenter": names[i], "drop_height_m": float(h), "residual": float(x)}
        for i, h, x in zip(prob.talc_ind, prob.talc_h, r[:nt], strict=True)
    ]
    order = np.argsort(prob.obs_src[nt : nt + nb], kind="stable")  # campaign order (the problem groups by indenter)
    rows += [
        {"block": "clean", "indenter": names[i], "drop_height_m": float(h), "residual": float(x)}
        for i, h, x in zip(prob.bounce_ind[order], prob.bounce_h[order], r[nt : nt + nb][order], strict=True)
    ]
    return rows


def fit_dynamics(
    campaign: Campaign,
    *,
    young_modulus: float,
    poisson: float,
    k: float,
    start: dict[str, float],
    errors: ErrorModel | None = None,
    rtol: float = 1e-6,
    g: float = STANDARD_GRAVITY,
    max_evaluations: int = 200,
    xtol: float = 1e-5,
) -> DynamicFit:
    """Fit α0, n, ⟨k·w⟩ with the dynamics fidelity (module docstring).

    Parameters
    ----------
    campaign
        The data (talc drops, clean drops with stuck ones, optional measured h_c).
    young_modulus, poisson, k
        E [Pa], ν [1] and the crack-kinetics prefactor k [m^-n s^n] (w = ⟨k·w⟩/k).
    start
        ``{"alpha0", "n", "kw"}``: the starting point (the closed-form joint fit's optimum); the
        closed form is evaluated there for the comparison, and the weights are frozen there.
    errors
        Measurement-error model (default :class:`ErrorModel`).
    rtol
        Integration tolerance of the dynamics (1e-6; the finite differences step θ by 1e-3 relative).
    max_evaluations
        Cap on residual evaluations of ``least_squares``.
    xtol
        ``least_squares``'s relative step tolerance.

    Raises
    ------
    DomainError
        Without clean drops or talc drops, or a starting value outside its domain.
    """
    from scipy.optimize import least_squares

    err = errors or ErrorModel()
    K = float(elastic_constant_of(young_modulus, poisson))
    prob0 = build_problem(campaign, K, err)
    if not len(prob0.talc_h) or not (len(prob0.bounce_h) + len(prob0.stuck_h)):
        raise DomainError("campaign", "the dynamics fit needs talc drops and clean drops")
    for name in PARAMETER_NAMES:
        if name not in start or not (start[name] > 0 and math.isfinite(start[name])):
            raise DomainError(f"start.{name}", f"must be a finite number > 0, got {start.get(name)!r}")
    theta0 = np.array([start["alpha0"], start["n"], math.log(start["kw"])])
    prob = prob0.reweighted(theta0[None, :], err) if err.sigma_from == "model" else prob0
    closed_r, _ = prob.evaluate(theta0[None, :], jacobian=False)
    closed_chi2 = float(np.sum(closed_r**2))
    closed_lhc, _ = prob.log_critical_heights(theta0[None, :])

    model = _Model(campaign, prob, K, k, rtol, g)
    # the dynamics' h_c sits below Eq 17's by ~0.64: start each search there
    model.starts = [0.64 * math.exp(x) for x in closed_lhc[0]]
    x0 = np.clip(theta0, _LOWER + 1e-9, _UPPER - 1e-9)
    t = time.perf_counter()
    sol = least_squares(
        model.residuals,
        x0,
        bounds=(_LOWER, _UPPER),
        method="trf",
        diff_step=DIFF_STEP,
        x_scale=np.array([0.05, 0.05, 0.1]),
        xtol=xtol,
        ftol=1e-8,
        max_nfev=max_evaluations,
    )
    seconds = time.perf_counter() - t
    theta = sol.x
    r = model.residuals(theta)
    hc = np.exp(np.log(model.critical_heights(theta)))
    chi2 = float(np.sum(r**2))
    jtj = sol.jac.T @ sol.jac
    try:
        cov = np.linalg.inv(jtj)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(3, math.nan)
    kw = math.exp(theta[2])
    values = {"alpha0": float(theta[0]), "n": float(theta[1]), "kw": kw}
    stderr: dict[str, float | None] = {
        "alpha0": _finite(se[0]),
        "n": _finite(se[1]),
        "kw": _finite(kw * se[2]),
    }
    ndata = prob.n_obs
    kpar = 3
    names = prob.names
    return DynamicFit(
        values=values,
        stderr=stderr,
        chi2=chi2,
        aic=chi2 + 2.0 * kpar,
        bic=chi2 + kpar * math.log(max(ndata, 1)),
        closed_form_chi2=closed_chi2,
        closed_form_aic=closed_chi2 + 2.0 * kpar,
        closed_form_bic=closed_chi2 + kpar * math.log(max(ndata, 1)),
        ndata=ndata,
        critical_heights={n: float(x) for n, x in zip(names, hc, strict=True)},
        closed_form_critical_heights={n: float(math.exp(x)) for n, x in zip(names, closed_lhc[0], strict=True)},
        residuals=_residual_rows(prob, names, r),
        closed_form_residuals=_residual_rows(prob, names, closed_r[0]),
        evaluations=model.evaluations,
        seconds=seconds,
        rtol=rtol,
        status=str(sol.message),
    )


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
