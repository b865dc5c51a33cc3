"""Analysis B of ``rebound fit``: one joint maximum-likelihood fit of a whole campaign.

The shared parameters are α0, n and ⟨k·w⟩ (fitted as ln⟨k·w⟩: the exponent
10/(6−3n) of Eq 17 is large, so h_c is linear in ln⟨k·w⟩ but not in ⟨k·w⟩);
E, ν and k are fixed by the caller, and w = ⟨k·w⟩/k.  Every indenter's h_c
follows from Eq 17, and every observation of the campaign enters the
likelihood of :mod:`reboundfit.fitting.likelihood` (talc rebounds, clean rebounds
through Eq 22, stuck drops and bounces as censored observations of h_c, and
measured critical heights), each with the measurement-error model of
:class:`~reboundfit.fitting.likelihood.ErrorModel`.

The fit itself is the batched Levenberg-Marquardt solver of :mod:`~reboundfit.fitting.solver`
(analytic Jacobian, no χ² rescaling of the covariance since the residuals are already normalised by
their σ), from the best of a few starts over a grid of n (the exponent makes the problem multi-modal
far from the optimum).  lmfit is not needed for it: an lmfit ``least_squares`` polish from its
solution moved no digit of the sample's results, so it went; the result offers lmfit's objects
instead (:func:`~reboundfit.fitting.result.lmfit_parameters`).  Uncertainties: Gauss-Newton covariance,
profile likelihood (default) or a stratified bootstrap
(:mod:`reboundfit.fitting.intervals`).  A variant with one free h_c per indenter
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

The stages: :mod:`~reboundfit.fitting.joint` (inventory, plan, starts),
:mod:`~reboundfit.fitting.joint` (minimum, covariance, intervals),
:mod:`~reboundfit.fitting.joint` (reported numbers), :mod:`~reboundfit.fitting.joint`;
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

Stage 1 of the joint fit: what the data hold, what they can determine, and where to start.

:func:`inventory` counts each indenter's observations, :func:`plan` decides from them which of
θ = (α0, n, ln⟨k·w⟩) is fitted (and says why the others are held), :func:`data_warnings` notes
what in the data a reader should know, and :func:`starts` gives the multi-start points.

The estimated error model: σ_abs and σ_rel of the rebound heights by maximum likelihood with the physics.

With σ(h')² = σ_abs² + (σ_rel·h')² unknown, −2 ln L of the Gaussian rebound blocks is
``Σ [e_i²/σ_i² + ln σ_i²]``: the least-squares trick alone cannot estimate σ.  The fit is profiled:
:func:`fit_errors` alternates the physics fit at fixed σ (the batched Levenberg-Marquardt of
:mod:`~reboundfit.fitting.likelihood`) with the two-parameter ML step of
:func:`~reboundfit.fitting.likelihood.ml_sigma` for (ln σ_abs, ln σ_rel), until both settle.  The
log term carries the factor c = (N − p)/N (N rebound heights, p physics parameters), the REML-like
correction that makes a constant σ come out as Σe²/(N − p) instead of the ML Σe²/N, which is biased
low when N is small.  σ is evaluated at the model's h' (as for the fixed model).

:func:`full_covariance` then takes the covariance of (θ, ln σ_abs, ln σ_rel) from the Hessian of
the whole objective (central differences, σ at the fitted model heights), so that the physics
stderr include the uncertainty of σ through the cross terms.  Talc and clean rebounds share σ; the
relative σ of a measured h_c comes from repeats where there are some (an indenter with ≥ 2
measured h_c), else the default 3 %, and the censoring scale follows it.

Where drops repeat at one height (:mod:`~reboundfit.fitting.replicates`: ≥ 10 replicate dof, σ_abs
and σ_rel separable), σ_abs and σ_rel come from the scatter within the replicate groups alone (the pure
error) and are held, not estimated with the physics: a misfit of the model's shape would otherwise be
absorbed into σ.  The lack-of-fit F test then compares the fitted rebounds with that pure error.

Stage 2 of the joint fit: the minimum, the bounds, the covariance and the intervals.

:func:`minimise` runs a few batched Levenberg-Marquardt starts and solves the best to convergence
(analytic Jacobian, no χ² rescaling: the residuals are already normalised by their σ).
:func:`uncertainty` then clips to the bounds, takes the Gauss-Newton covariance and makes the
intervals (covariance, profile or bootstrap).

Stage 3 of the joint fit: the reported numbers, from θ, its covariance and its intervals.

:func:`parameters` turns θ = (α0, n, ln⟨k·w⟩) into the reported α0, n, ⟨k·w⟩, w, β, ψ (β and ψ
through Eqs 26 and 19); :func:`statistics` gives χ² and the information criteria;
:func:`per_indenter` the fitted h_c of every indenter and the residual of every observation.

The free-h_c variant of the joint fit: one free ln h_c per indenter, α0 and n shared.

It answers the paper's implicit claim that one ⟨k·w⟩ describes every indenter: the variant is
compared with the shared model by AIC/BIC and a likelihood-ratio test (:func:`compare_free_hc`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from reboundfit import validate as v
from reboundfit.campaign.data import Campaign, rows_by_name
from reboundfit.diagnostics import Diagnostic, DiagnosticLog, ReboundError
from reboundfit.equations.contact import elastic_constant
from reboundfit.equations.heights import beta_from_n, critical_exponent, psi_from_n
from reboundfit.fitting import replicates
from reboundfit.fitting.checks import DEFAULT_NU, OUTLIER_LEVEL, Outliers
from reboundfit.fitting.intervals import CHI2_95, bootstrap, percentile_interval, profile_interval, strata_of
from reboundfit.fitting.likelihood import (
    SIGMA_ABS_BOUNDS,
    SIGMA_REL_BOUNDS,
    ErrorModel,
    ErrorSettings,
    Problem,
    build_problem,
    critical_rel_from_repeats,
    ml_sigma,
)
from reboundfit.fitting.result import (
    REPORTED,
    THETA_NAMES,
    AdhesionTest,
    BootstrapSummary,
    Correlation,
    FreeHcComparison,
    FreeHeight,
    IndenterFit,
    JointFit,
    JointParameter,
    Residuals,
)
from reboundfit.fitting.solver import covariance, covariance_diagonal, solve
from reboundfit.outputs import finite_or_none
from reboundfit.params import PAPER
from reboundfit.units import HERTZ_CONSTANT_PAPER, PARAMETERS, STANDARD_GRAVITY, Z95

__all__ = ["INTERVAL_METHODS", "ErrorModel", "JointFit", "fit_joint"]

#: Bounds of θ = (α0, n, ln⟨k·w⟩).
LOWER = np.array([1e-3, 0.02, math.log(1e-8)])
UPPER = np.array([1.0, 1.9, math.log(1e10)])
#: Bounds of a free ln h_c [ln m] (0.1 µm to 10 km).
LNHC_BOUNDS = (math.log(1e-7), math.log(1e4))
#: Names of θ with the power-law α0(v) = α0 (v/v_ref)^m (its fourth component m); the first three are
#: :data:`THETA_NAMES`, so ``NAMES[j]`` names component j of either model.
NAMES = (*THETA_NAMES, "m")
#: Bounds of m (the fixed point of Eq 17 at α0(v_c) needs 1 + e k m/2 > 0, m > −0.86 at n = 0.55).
M_BOUNDS = (-0.8, 1.0)
#: Starting values of n for the multi-start.
N_STARTS = (0.25, 0.55, 0.9, 1.3)


@dataclass(frozen=True)
class ModelSetup:
    """The model constants of a fit: elastic constant K [Pa], error model, gravity [m s^-2], 3.29 of Eq 17."""

    elastic: float
    errors: ErrorModel
    g: float
    hertz_constant: float
    max_iter: int = 200


@dataclass
class Inventory:
    """Counts of each indenter's observations."""

    names: list[str]
    n_talc: dict[str, int]
    n_bounce: dict[str, int]
    n_stuck: dict[str, int]
    n_crit: dict[str, int]
    bounce_heights: dict[str, int]  # distinct heights of bounces
    located: list[str]  # indenters whose h_c the data locate (a bounce or a measured h_c)
    stuck_only: list[str]

    @property
    def has_talc(self) -> bool:
        """Whether any talc drop rebounded."""
        return sum(self.n_talc.values()) > 0


@dataclass
class Plan:
    """Which of θ the data determine; the others are held at ``fixed``."""

    vary: np.ndarray  # (vary α0, vary n, vary ln⟨k·w⟩)
    fixed: dict[str, float] = field(default_factory=dict)
    talc_only_message: str | None = None
    held: dict[str, float] = field(default_factory=dict)  # held by the user (a subset of fixed)
    locates_hc: bool = False  # some indenter's h_c is located by the data

    @property
    def vary_n(self) -> bool:
        return bool(self.vary[1])

    @property
    def vary_kw(self) -> bool:
        return bool(self.vary[2])

    @property
    def has_hc(self) -> bool:
        """Whether the critical heights enter the fit (⟨k·w⟩ fitted, or held with h_c located)."""
        return self.vary_kw or ("kw" in self.held and self.locates_hc)

    def value(self, j: int, default: float) -> float:
        """Return the held value of θ_j (ln for ⟨k·w⟩), else ``default``."""
        nm = ("alpha0", "n", "kw")[j]
        if nm not in self.fixed:
            return default
        return math.log(self.fixed[nm]) if j == 2 else self.fixed[nm]


def inventory(c: Campaign) -> Inventory:
    """Count the talc rebounds, clean bounces, stuck drops and measured h_c of each indenter."""
    d = c.drops
    names = list(c.indenters)
    talc = d.surface == "talc"
    clean = d.surface == "clean"
    stuck = d.rebound_height == 0
    n_talc, n_bounce, n_stuck, n_crit, bh = {}, {}, {}, {}, {}
    crit_rows = rows_by_name(c.critical.indenter, names)
    for nm, mine, crit in zip(names, rows_by_name(d.indenter, names), crit_rows, strict=True):
        t, cl, st = talc[mine], clean[mine], stuck[mine]
        n_talc[nm] = int(np.sum(t & ~st))
        n_bounce[nm] = int(np.sum(cl & ~st))
        n_stuck[nm] = int(np.sum(cl & st))
        n_crit[nm] = int(crit.size)
        bh[nm] = len(np.unique(d.drop_height[mine][cl & ~st]))
    located = [nm for nm in names if n_bounce[nm] > 0 or n_crit[nm] > 0]
    stuck_only = [nm for nm in names if nm not in located and n_stuck[nm] > 0]
    return Inventory(names, n_talc, n_bounce, n_stuck, n_crit, bh, located, stuck_only)


def plan(campaign: Campaign, inv: Inventory, log: DiagnosticLog, hold: dict[str, float] | None = None) -> Plan:
    """Decide what is fitted (see :func:`~reboundfit.fitting.joint.fit_joint`); note what is held.

    ``hold`` (``alpha0``, ``n``, ``kw`` in SI) are held by the user at these values, whatever the data.

    Raises
    ------
    ReboundError
        When nothing at all can be fitted.
    """
    vary_a0 = inv.has_talc or sum(inv.n_bounce.values()) > 0
    vary_kw = len(inv.located) > 0
    geoms = {(campaign.indenters[nm].radius, campaign.indenters[nm].mass) for nm in inv.located}
    need = 2 if inv.has_talc else 3
    n_info = len(geoms) >= 2 or any(inv.bounce_heights[nm] >= need for nm in inv.located)
    vary_n = vary_kw and n_info
    held = dict(hold or {})
    if not vary_a0 and not vary_kw and not (inv.located and held):
        raise ReboundError(
            "nothing can be fitted: the campaign has no talc rebound, no clean bounce and no measured "
            "critical height (stuck drops alone only bound h_c from below)"
        )
    out = Plan(np.array([vary_a0, vary_n, vary_kw]), held=held, locates_hc=len(inv.located) > 0)
    if "kw" in held and len(inv.located) > 0:
        # ⟨k·w⟩ held: α0 and n still follow from the located h_c and the bounces.
        out.vary[1] = n_info
    for j, nm in enumerate(("alpha0", "n", "kw")):
        if nm in held:
            out.vary[j] = False
            out.fixed[nm] = float(held[nm])
    vary_a0, vary_n, vary_kw = (bool(x) for x in out.vary)
    if not vary_a0 and "alpha0" not in held:
        out.fixed["alpha0"] = PAPER.alpha0
        log.add(
            "underdetermined",
            f"alpha0 held at the paper's {PAPER.alpha0}: no talc rebound or clean bounce constrains it "
            "(⟨k·w⟩ scales as alpha0^((8-n)/10))",
        )
    if (vary_kw or "kw" in held) and not vary_n and "n" not in held:
        out.fixed["n"] = PAPER.n
        log.add(
            "underdetermined",
            f"n held at the paper's {PAPER.n}: the data do not determine it (it needs h_c located for two "
            "indenters of different size or mass, or bounces of one indenter at several heights)",
        )
    if not vary_kw and "kw" not in held:
        out.talc_only_message = (
            "only alpha0 could be fitted (from the talc drops): n and ⟨k·w⟩ need clean-surface drops that bounce "
            "(at several heights, ideally for several indenters) and/or measured critical heights"
        )
        log.add("underdetermined", out.talc_only_message)
    return out


def shared_problem(campaign: Campaign, ms: ModelSetup, pl: Plan) -> Problem:
    """Return the residuals of the shared model (the talc drops alone when no h_c is located)."""
    if pl.has_hc:
        return build_problem(campaign, ms.elastic, ms.errors, "shared", g=ms.g, hertz_constant=ms.hertz_constant)
    return build_problem(
        campaign,
        ms.elastic,
        ms.errors,
        "shared",
        g=ms.g,
        hertz_constant=ms.hertz_constant,
        drop_mask=campaign.drops.surface == "talc",
        names=[],
    )


def _where(d, i: int) -> str:
    """``file:row`` of drop ``i`` (or the row alone)."""
    return f"{d.source[i]}:{d.row[i]}" if d.source[i] else str(d.row[i])


def data_warnings(c: Campaign, inv: Inventory, log: DiagnosticLog) -> None:
    """Note talc drops that stuck, indenters that only stuck, and heights over many decades.

    Duplicate rows are the reader's to report (:mod:`reboundfit.campaign.read`), once.
    """
    d = c.drops
    bad_talc = np.flatnonzero((d.surface == "talc") & (d.rebound_height == 0))
    if bad_talc.size:
        rows = ", ".join(_where(d, i) for i in bad_talc[:5])
        log.add(
            "input_note",
            f"{bad_talc.size} talc drop(s) with a zero rebound left out of the fit "
            f"(a talc-dusted surface should not hold the ball; rows {rows})",
        )
    m = len(inv.names)
    if len(d) and m > len(d) / 2:
        first = ", ".join(_where(d, i) for i in range(min(3, len(d))))
        log.add(
            "indenters_suspect",
            f"{m} indenters for {len(d)} drops (more than one for every two drops): is column 'indenter' a "
            f"per-drop ID ({first})? Every name is fitted as its own ball with its own h_c; give each ball one "
            "name (ball3, or a size such as d4mm)",
        )
    stuck_rows = rows_by_name(d.indenter, inv.stuck_only)
    for nm, idx in zip(inv.stuck_only, stuck_rows, strict=True):
        hmax = float(np.max(d.drop_height[idx][d.surface[idx] == "clean"]))
        log.add(
            "input_note",
            f"every clean drop of {nm} stuck: its data only say h_c > {hmax * 1e3:.4g} mm "
            "(censored; it enters the shared fit as a lower bound)",
        )
    if len(d):
        h = d.drop_height
        span = float(np.log10(h.max() / h.min()))
        if span >= 3:
            log.add(
                "input_note",
                f"drop heights span {span:.1f} decades ({h.min() * 1e3:.3g} to {h.max() * 1e3:.4g} mm); "
                "the fit is weighted by the error model, the residuals are listed per drop",
            )


def alpha0_start(c: Campaign, errors: ErrorModel) -> float:
    """α0 from a weighted regression of the talc rebounds (else from the highest clean bounce)."""
    d = c.drops
    t = (d.surface == "talc") & (d.rebound_height > 0)
    if np.any(t):
        h, y = d.drop_height[t], d.rebound_height[t]
        w = 1.0 / errors.rebound_sigma(y, talc=True, known=d.known_variance[t] if d.rebound_sd_column else None) ** 2
        return float(np.clip(np.sum(w * h * y) / np.sum(w * h * h), 0.01, 1.0))
    b = (d.surface == "clean") & (d.rebound_height > 0)
    if np.any(b):
        return float(np.clip(1.05 * np.max(d.rebound_height[b] / d.drop_height[b]), 0.01, 1.0))
    return PAPER.alpha0


def lnkw_start(prob: Problem, a0: float, n: float) -> float:
    """ln⟨k·w⟩ implied by the located critical heights at (α0, n), median over indenters.

    Each indenter's ln h_c is the mean of its measured ones, else the median over its clean bounces of
    ln h_c from Eq 22 inverted, else ln of its lowest bounce − 2; vectorised over indenters (sorts and
    ``bincount``, no per-indenter loop: issue 20).
    """
    cc = (6.0 - 3.0 * n) / 10.0
    m = len(prob.names)
    lhc = np.full(m, np.nan)
    if len(prob.crit_lnhc):
        cnt = np.bincount(prob.crit_ind, minlength=m)
        tot = np.bincount(prob.crit_ind, weights=prob.crit_lnhc, minlength=m)
        has = cnt > 0
        lhc[has] = tot[has] / cnt[has]
    if len(prob.bounce_h):
        h, y, ind = prob.bounce_h, prob.bounce_y, prob.bounce_ind
        ratio = y / (a0 * h)
        ok = ratio < 0.98
        with np.errstate(all="ignore"):
            val = np.log(h[ok]) + np.log1p(-ratio[ok]) / cc
        med = _group_median(val, ind[ok], m)
        lowest = np.full(m, np.inf)
        np.minimum.at(lowest, ind, h)
        fallback = np.where(np.isfinite(lowest), np.log(np.where(np.isfinite(lowest), lowest, 1.0)) - 2.0, np.nan)
        todo = np.isnan(lhc)
        lhc[todo] = np.where(np.isnan(med[todo]), fallback[todo], med[todo])
    located = ~np.isnan(lhc)
    if not located.any():
        return math.log(PAPER.kw)
    est = lhc[located] / critical_exponent(n) - (
        prob.p[located] + prob.q[located] * n - (8.0 - n) / 10.0 * math.log(a0)
    )
    return float(np.clip(np.median(est), LOWER[2] + 1.0, UPPER[2] - 1.0))


def _group_median(values: np.ndarray, groups: np.ndarray, m: int) -> np.ndarray:
    """Return the median of ``values`` in each group 0..m-1 (NaN for an empty group).

    The groups' rows are gathered by one sort of the (integer) groups, and each group's two middle order
    statistics found by ``np.partition``: the values themselves are never sorted.
    """
    out = np.full(m, np.nan)
    if not len(values):
        return out
    order = np.argsort(groups, kind="stable")
    v_s = values[order]
    cnt = np.bincount(groups, minlength=m)
    first = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    for k in np.flatnonzero(cnt).tolist():
        seg = v_s[first[k] : first[k] + cnt[k]]
        lo, hi = (cnt[k] - 1) // 2, cnt[k] // 2
        part = np.partition(seg, (lo, hi))
        out[k] = 0.5 * (part[lo] + part[hi])
    return out


def starts(prob: Problem, campaign: Campaign, errors: ErrorModel, pl: Plan) -> np.ndarray:
    """Return the starting points θ, one per n of the grid (one when n is held)."""
    a0 = alpha0_start(campaign, errors) if pl.vary[0] else pl.value(0, PAPER.alpha0)
    n_grid = N_STARTS if pl.vary_n else (pl.value(1, PAPER.n),)
    lkw0 = pl.value(2, math.log(PAPER.kw))
    return np.array([[a0, n0, lnkw_start(prob, a0, n0) if pl.vary_kw else lkw0] for n0 in n_grid])


#: Rebound heights needed per estimated parameter (physics + σ), plus a margin, to estimate σ.
PER_PARAMETER = 2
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
    #: Where σ_abs, σ_rel came from: ``"replicates"`` (the pure error of replicate drops, held in the fit),
    #: ``"residuals"`` (estimated with the physics) or ``"assumed"`` (fixed or held by the caller).
    source: str = ""
    #: Degrees of freedom Σ(n_g − 1) and stderr (σ_abs [m], σ_rel [1]) of the replicate estimate.
    replicate_dof: int = 0
    replicate_stderr: tuple[float | None, float | None] = (None, None)
    #: The lack-of-fit F test against the replicates (``report.json``'s ``error_model.lack_of_fit``).
    lack_of_fit: dict[str, Any] | None = None
    #: Residual degrees of freedom of the estimated σ: rebound heights − physics parameters − estimated σ
    #: (None when no σ is estimated: the intervals then use the normal quantile).
    residual_dof: int | None = None
    #: Effective (Satterthwaite) degrees of freedom of each θ's variance, from :func:`interval_dof` (inf: σ
    #: does not move it, or σ not estimated).
    interval_dof: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))

    def quantile_residual(self) -> float:
        """Return the two-sided 95 % t quantile on :attr:`residual_dof` (1.96 when no σ is estimated)."""
        if self.residual_dof is None or not self.estimated.any():
            return Z95
        from scipy.special import stdtrit

        return float(stdtrit(max(self.residual_dof, 1), 0.975))

    def quantiles(self) -> np.ndarray:
        """Return the two-sided 95 % quantile of each θ's interval [1].

        Student's t on :attr:`interval_dof` (1.96 where it is infinite).
        """
        from scipy.special import stdtrit

        dof = np.asarray(self.interval_dof, dtype=float)
        fin = np.isfinite(dof)
        out = np.full(len(dof), Z95)
        out[fin] = stdtrit(np.maximum(dof[fin], 1.0), 0.975)
        return out

    def stderr(self, j: int) -> float | None:
        """Stderr of σ_abs (j = 0) [m] or σ_rel (j = 1) [1], by the delta method from ln σ; None if held."""
        if self.source == "replicates":
            return self.replicate_stderr[j]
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
            "source": self.source or ("residuals" if self.kind == "estimated" else "assumed"),
            "dof": self.replicate_dof if self.source == "replicates" else None,
            "lack_of_fit": self.lack_of_fit,
            "residual_dof": self.residual_dof if self.estimated.any() else None,
            "interval_dof": {
                nm: finite_or_none(round(float(x), 2)) for nm, x in zip(NAMES, self.interval_dof, strict=False)
            },
        }


def _rebound_parts(
    prob: Problem,
    theta: np.ndarray,
    z: np.ndarray | None = None,
    model: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals e = h' − model [m] (as in the likelihood) and model h' ≥ 0 [m] of every rebound height.

    ``z`` (:func:`rebound_z` of ``prob`` at ``theta``) and ``model`` (``prob.model_rebounds(theta)``), when
    the caller has them, are used instead of evaluating them again.
    """
    r = rebound_z(prob, theta) if z is None else z
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    e = np.concatenate([r[:nt] * prob.talc_sig, r[nt : nt + nb] * prob.bounce_sig])
    talc, clean = prob.model_rebounds(theta) if model is None else model
    return e, np.concatenate([talc, np.maximum(clean, 0.0)])


def known_errors(campaign: Campaign, prob: Problem) -> dict[str, Any] | None:
    """``report.json``'s ``error_model.known_errors``: the ``rebound_height_sd`` column and its use, or None.

    ``rows``: the fitted rebound heights (talc and clean bounces) with a known sd, ``median_m`` their median
    sd [m] (None without any); each enters as var = σ_model(h')² + sd².
    """
    d = campaign.drops
    if not d.rebound_sd_column:
        return None
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    rows = prob.obs_src[: nt + nb] if len(prob.obs_src) else np.zeros(0, dtype=int)
    sd = d.rebound_sd[rows]
    sd = sd[~np.isnan(sd)]
    return {
        "column": d.rebound_sd_column,
        "rows": int(sd.size),
        "median_m": float(np.median(sd)) if sd.size else None,
    }


def n_rebounds(prob: Problem) -> int:
    """Rebound heights of a problem (talc and clean bounces)."""
    return len(prob.talc_h) + len(prob.bounce_h)


def _sigma_at_bounds(
    x: Sequence[float] | np.ndarray,
    free: Sequence[bool],
    bounds: Sequence[tuple[float, float]],
    prob: Problem,
    log: DiagnosticLog,
    at_bound_note: str = "",
) -> list[bool]:
    """Return which of the free (ln σ_abs, ln σ_rel) ``x`` sit at a bound, and log each.

    At its default floor a σ is negligible (``fit_note``: held there); at a bound the user set it is
    ``at_bound`` (its stderr not reported; ``at_bound_note`` is appended to that message).
    """
    floors = [False, False]
    for j, nm, bnd, default, unit in (
        (0, "sigma_abs_mm", bounds[0], SIGMA_ABS_BOUNDS, 1e3),
        (1, "sigma_rel", bounds[1], SIGMA_REL_BOUNDS, 1.0),
    ):
        if not free[j]:
            continue
        for side, b in enumerate(bnd):
            if abs(x[j] - math.log(b)) <= 1e-6:
                floors[j] = True
                if b == default[side]:
                    beside = " beside the known reading errors" if np.any(np.asarray(prob.rebound_known()) > 0) else ""
                    log.add(
                        "fit_note", f"the estimated {nm} is negligible{beside} (at its floor {b * unit:g}): held there"
                    )
                else:
                    log.add("at_bound", f"{nm} is at its bound {b * unit:g}: its stderr is not reported{at_bound_note}")
    return floors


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
            f"sigma_rel = {err.rebound_rel:g} are assumed"
            + (" (on top of the known reading errors)" if np.any(np.asarray(prob.rebound_known()) > 0) else ""),
        )
        return prob, theta, err, ErrorEstimate("fixed", err, np.zeros(2, bool), nan2, 0, nreb)
    x = np.log([err.rebound_abs, err.rebound_rel])
    th = theta.copy()
    for _ in range(max_rounds):
        model = prob.model_rebounds(th)
        e, m = _rebound_parts(prob, th, model=model)
        bnds = (settings.abs_bounds, settings.rel_bounds)
        x_new = np.array(ml_sigma(e, m, (x[0], x[1]), hold, dof_factor, bnds, known=prob.rebound_known()))
        err = replace(
            err,
            rebound_abs=err.rebound_abs if hold[0] else math.exp(x_new[0]),
            rebound_rel=err.rebound_rel if hold[1] else math.exp(x_new[1]),
        )
        prob = prob.reweighted(th, err, model=model)
        sol = solve(prob, th[None, :], vary, lower, upper, max_iter=max_iter)
        th_new = sol.theta[0]
        done = np.all(np.abs(x_new - x) < 1e-5) and np.all(np.abs(th_new - th) <= 1e-8 * (1 + np.abs(th)))
        x, th = x_new, th_new
        if done:
            break
    # A σ_abs (or σ_rel) at its floor is where the data put it (purely relative noise has σ_abs = 0): it is
    # held there, and the sandwich covariance of :func:`uncertainty` guards the physics stderr against the
    # weight this gives the lowest rebounds.  (Holding σ_abs at its 95 % upper limit instead made the n
    # intervals 1.4-1.6x too wide under purely relative noise.)
    floors = _sigma_at_bounds(
        x,
        (not hold[0], not hold[1]),
        (settings.abs_bounds, settings.rel_bounds),
        prob,
        log,
        ", the other uncertainties are conditional on it",
    )
    estimated = np.array([not hold[0] and not floors[0], not hold[1] and not floors[1]])
    kind = "estimated" if estimated.any() else "fixed"
    dof = max(nreb - p_phys - int(estimated.sum()), 1)
    return (
        prob,
        th,
        err,
        ErrorEstimate(kind, err, estimated, nan2.copy(), 0, nreb, dof_factor, (floors[0], floors[1]), residual_dof=dof),
    )


#: Likelihoods of the rebound heights that :func:`fit_joint` accepts.
LIKELIHOODS = ("gaussian", "student_t")
#: Cap on the rounds of the iteratively reweighted Student-t fit.
IRLS_ROUNDS = 200


def rebound_z(prob: Problem, theta: np.ndarray) -> np.ndarray:
    """Normalised residuals (h' − model)/σ of the talc and clean rebounds at θ, σ as held by ``prob`` [1]."""
    return prob.evaluate_compact(theta[None, :], derivatives=False, rebounds_only=True)[0][0]


@dataclass
class StudentT:
    """The iteratively reweighted Student-t fit of :func:`fit_student_t`.

    ``plain`` holds σ(h') at the model (unweighted: its residuals are e/σ, for the outlier test and the
    residual table), ``weighted`` the same σ over sqrt(w) (its least squares is the t fit at the weights
    ``w``), ``theta`` and ``errors`` the fitted θ and σ.
    """

    plain: Problem
    weighted: Problem
    theta: np.ndarray
    errors: ErrorModel
    weights: np.ndarray
    converged: bool
    rounds: int


def fit_student_t(
    prob: Problem,
    theta: np.ndarray,
    vary: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    err: ErrorModel,
    estimate: tuple[bool, bool],
    nu: float,
    *,
    dof_factor: float = 1.0,
    sigma_bounds: tuple[tuple[float, float], tuple[float, float]] = (SIGMA_ABS_BOUNDS, SIGMA_REL_BOUNDS),
    max_iter: int = 200,
    tol: float = 1e-6,
) -> StudentT:
    """Maximum likelihood of θ (and σ_abs, σ_rel where ``estimate``) with Student-t(ν) rebound heights.

    The rebound heights' −2 ln L becomes ``Σ (ν+1) ln(1 + r²/ν) + ln σ²`` (r = e/σ, σ(h') at the model
    as for the Gaussian); censoring and measured-h_c terms stay Gaussian.  Maximised by EM, which is
    iteratively reweighted least squares: each round takes the weights w = (ν+1)/(ν+r²)
    (:func:`~reboundfit.fitting.checks.student_t_weights`), the σ step of
    :func:`~reboundfit.fitting.likelihood.ml_sigma` on sqrt(w)·e (the M step of the scale), and the
    physics fit at σ/sqrt(w) (:meth:`~reboundfit.fitting.likelihood.Problem.downweighted`), until θ and
    σ settle (ln σ and the weights within ``tol``, θ within 0.01·``tol`` relative).  A 6σ reading gets
    weight 0.125 at ν = 4: one bad group can no longer own σ.
    """
    from reboundfit.fitting.checks import student_t_weights

    hold = (not estimate[0], not estimate[1])
    x = np.log([err.rebound_abs, err.rebound_rel])
    th = theta.copy()
    converged = False
    rounds = 0
    # The model heights and z at the current (plain, θ) are computed once and reused by the next round.
    model = prob.model_rebounds(th)
    plain = prob.reweighted(th, err, model=model)
    z = rebound_z(plain, th)
    w = student_t_weights(z, nu)
    for rounds in range(1, IRLS_ROUNDS + 1):  # noqa: B007 - the count is returned
        if not all(hold):
            e, m = _rebound_parts(plain, th, z, model)
            # sqrt(w)·e has variance σ² at weight w; the known sd² is part of σ², fixed
            known = prob.rebound_known()
            x_new = np.array(ml_sigma(np.sqrt(w) * e, m, (x[0], x[1]), hold, dof_factor, sigma_bounds, known=known))
            err = replace(err, rebound_abs=math.exp(x_new[0]), rebound_rel=math.exp(x_new[1]))
            plain = prob.reweighted(th, err, model=model)  # the E step's weights, the M step's σ
        else:
            x_new = x
        weighted = plain.downweighted(w)
        sol = solve(weighted, th[None, :], vary, lower, upper, max_iter=max_iter)
        th_new = sol.theta[0]
        model = prob.model_rebounds(th_new)
        plain = prob.reweighted(th_new, err, model=model)
        z = rebound_z(plain, th_new)
        w_new = student_t_weights(z, nu)
        done = (
            np.all(np.abs(x_new - x) < tol)
            and np.all(np.abs(th_new - th) <= 0.01 * tol * (1 + np.abs(th)))
            and np.all(np.abs(w_new - w) < tol)
        )
        x, th, w = x_new, th_new, w_new
        if done:
            converged = bool(sol.converged[0])
            break
    return StudentT(plain, plain.downweighted(w), th, err, w, converged, rounds)


def gaussian_scale_ratio(nu: float) -> float:
    """Return the Student-t(ν) maximum-likelihood scale of N(0, 1) data [1] (< 1; 0.831 at ν = 4, 0.733 at ν = 2).

    The fixed point ``s² = E[(ν+1) z² / (ν + z²/s²)]``, z ~ N(0, 1), by Gauss-Hermite quadrature.  A
    residual divided by the t scale is larger than one divided by the Gaussian σ by 1/s: the outlier
    test multiplies by s so that its threshold, calibrated on N(0, 1), keeps its false-flag rate.
    """
    z, wq = np.polynomial.hermite_e.hermegauss(120)
    wq = wq / wq.sum()
    s2 = 1.0
    for _ in range(500):
        new = float(np.sum(wq * (nu + 1.0) * z * z / (nu + z * z / s2)))
        if abs(new - s2) < 1e-14:
            break
        s2 = new
    return math.sqrt(s2)


def _sigma_objective(
    e2: np.ndarray, m2: np.ndarray, a: float, r: float, c: float, known: np.ndarray | float = 0.0
) -> float:
    s = a * a + r * r * m2 + known
    return float(np.sum(e2 / s + c * np.log(s)))


def _abs_upper_limit(
    e: np.ndarray, m: np.ndarray, x: np.ndarray, c: float, settings: ErrorSettings, known: np.ndarray | float = 0.0
) -> float:
    """Return the largest σ_abs [m] whose profile objective (σ_rel re-fitted) is within 3.84 of the minimum (95 %).

    ``known``: the rebounds' known reading variance sd² [m²] (:meth:`Problem.rebound_known`).
    """
    e2, m2 = e * e, m * m
    f_min = _sigma_objective(e2, m2, math.exp(x[0]), math.exp(x[1]), c, known)
    best = settings.abs_bounds[0]
    bnds = (settings.abs_bounds, settings.rel_bounds)
    for a in np.geomspace(settings.abs_bounds[0], settings.abs_bounds[1], 121):
        lr = ml_sigma(e, m, (math.log(a), x[1]), (True, False), c, bnds, known=known)[1]
        if _sigma_objective(e2, m2, float(a), math.exp(lr), c, known) <= f_min + CHI2_95:
            best = float(a)
    return best


def full_covariance(
    prob: Problem, theta: np.ndarray, est: np.ndarray, ee: ErrorEstimate, nu: float | None = None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Covariance of the estimated θ and of (ln σ_abs, ln σ_rel) from the Hessian of the whole objective.

    ``nu``: the rebound heights are Student-t(ν) (their terms ``(ν+1) ln(1 + r²/ν)``, see
    :func:`fit_student_t`), else Gaussian (``r²``).

    Returns
    -------
    cov_theta, cov_log
        ``(k, k)`` over ``est`` and the 2×2 of ln σ (NaN where held); ``(None, None)`` when the Hessian is
        not positive definite (the caller then keeps the covariance at fixed σ).
    """
    talc_m, clean_m = prob.model_rebounds(theta)
    m2 = np.concatenate([talc_m, np.maximum(clean_m, 0.0)]) ** 2
    known = prob.rebound_known()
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
        s2 = math.exp(2 * x[0]) + math.exp(2 * x[1]) * m2 + known
        sig = np.sqrt(s2)
        key = th.tobytes()
        if key not in raw:
            raw[key] = prob.evaluate(th[None, :], jacobian=False, unscaled=True)[0][0]
        r = raw[key].copy()
        r[:nt] /= sig[:nt]
        r[nt : nt + nb] /= sig[nt:]
        if nu is not None:
            reb = r[: nt + nb]
            t_terms = (nu + 1.0) * np.sum(np.log1p(reb * reb / nu))
            return float(t_terms + np.sum(r[nt + nb :] ** 2) + c * np.sum(np.log(s2)))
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


def interval_dof(prob: Problem, theta: np.ndarray, est: np.ndarray, ee: ErrorEstimate) -> np.ndarray:
    """Satterthwaite degrees of freedom of each estimated θ's variance (inf elsewhere).

    The variance v_j of θ_j at fixed σ is a function of x = (ln σ_abs, ln σ_rel), whose covariance C is
    ``ee.cov_log``; ``ν_j = 2 v_j² / (∇v_jᵀ C ∇v_j)`` (∇ by central differences, the covariance redone with
    σ moved).  A θ whose precision rests on a poorly estimated σ (n from a few low bounces, where σ_abs
    dominates) gets few dof and a wide t quantile; under a single σ estimated from N rebounds ν_j ≈ N − p,
    the classical t interval.  On 3 balls × 5 heights + 5 talc drops (no measured h_c, 1 mm + 3 %, seeds 0-7) ν(n) runs
    from 4 to 14, where the residual dof are 12; on the sample campaign it is ≈ 580 (dof 199).
    """
    out = np.full(len(theta), np.inf)
    si = np.flatnonzero(ee.estimated)
    ti = np.flatnonzero(est)
    if not si.size or not ti.size or not np.all(np.isfinite(ee.cov_log[np.ix_(si, si)])):
        return out
    base, _ = covariance(prob, theta, est)
    if base is None:
        return out
    v0 = np.diag(base)
    grad = np.zeros((len(ti), len(si)))
    for col, i in enumerate(si):
        # A secant over ±1 sd of ln σ (not a tangent): v_j is far from linear in ln σ_abs where σ_abs is
        # poorly known (a σ_abs 5x too small barely moves v_j locally, and halves it at the truth).
        delta = float(np.clip(math.sqrt(ee.cov_log[i, i]), 0.05, 2.0))
        vs = []
        for sgn in (1.0, -1.0):
            f = math.exp(sgn * delta)
            e = ee.errors
            e = replace(e, rebound_abs=e.rebound_abs * f) if i == 0 else replace(e, rebound_rel=e.rebound_rel * f)
            c, _ = covariance(prob.reweighted(theta, e), theta, est)
            if c is None:
                return out
            vs.append(np.diag(c))
        grad[:, col] = (vs[0] - vs[1]) / (2.0 * delta)
    c_log = ee.cov_log[np.ix_(si, si)]
    var_v = np.einsum("ji,ik,jk->j", grad, c_log, grad)
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = np.where(var_v > 0, 2.0 * v0 * v0 / var_v, np.inf)
    out[ti] = np.maximum(nu, 1.0)
    return out


def sandwich_covariance(prob: Problem, theta: np.ndarray, est: np.ndarray) -> np.ndarray | None:
    """Robust (sandwich, HC2-like) covariance of the estimated θ, valid even when the σ are wrong.

    ``B M B`` with the bread ``B = (JᵀJ)⁻¹`` and the meat ``M = Σ_o s_o s_oᵀ``, ``s_o = Σ r J / √(1 − h_o)``
    summed over each observation's residuals, ``h_o`` its leverage.  An estimated σ_abs can collapse
    towards 0 on a small campaign, putting nearly all the weight on the lowest rebounds; the
    model-based covariance then claims a precision the scatter does not have, and this one does not.
    HC2 (√(1 − h)) is unbiased when the model is right; HC3 (1 − h) over-corrected the high-leverage
    lowest rebounds: under purely relative noise (3 balls × 5 heights, 100 seeds) its median stderr(n)
    was 1.37× the scatter of n, HC2's 0.81× (so the model-based stderr, 0.96×, is kept).
    """
    r, jac = prob.evaluate(theta[None, :])
    assert jac is not None  # the Jacobian was asked for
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
    score /= np.sqrt(1.0 - np.minimum(lev_o, 0.9))[:, None]
    cov = bread @ (score.T @ score) @ bread
    return cov if np.all(np.isfinite(cov)) and np.all(np.diag(cov) > 0) else None


@dataclass
class Solution:
    """The point found by :func:`minimise`."""

    theta: np.ndarray
    success: bool
    message: str
    errors: ErrorEstimate | None = None  # the error model (estimated or fixed) of the fit
    student_t: StudentT | None = None  # the Student-t fit (its unweighted problem, weights), when asked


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
    """How the intervals are made (see :func:`~reboundfit.fitting.joint.fit_joint`)."""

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
    nu: float | None = None,
) -> tuple[Problem, Solution]:
    """Return the minimum of the negative log-likelihood; returns the (possibly reweighted) problem and it.

    With ``settings.estimating``, σ_abs and σ_rel are estimated with the physics
    (:func:`~reboundfit.fitting.joint.fit_errors`); the solution's ``errors`` says what was used.
    With ``nu`` the rebound heights are Student-t(ν): the Gaussian minimum is the start of
    :func:`fit_student_t`, and the problem returned holds its weights (σ/sqrt(w)).
    """
    max_iter = 200 if max_nfev is None else max(1, int(max_nfev))
    lo, hi = (LOWER, UPPER) if bounds is None else bounds
    every = -(-prob.n_obs // MULTISTART_OBSERVATIONS)
    if every > 1:
        # A big campaign: the basin (and the error model to start from) is found on a thinned copy, then
        # the whole campaign is solved from there; the copy's notes are not the campaign's, so not logged.
        thin = _at_sigma(prob.thinned(every), starts, vary, err, settings, DiagnosticLog(), lo, hi, max_iter)
        starts, err = thin.theta[None, :], thin.err
    # With a Student-t likelihood the Gaussian minimum is only the start: its notes on σ are not kept.
    gauss_log = log if nu is None else DiagnosticLog()
    at = _at_sigma(prob, starts, vary, err, settings, gauss_log, lo, hi, max_iter, warm=every > 1)
    prob, theta, lm_conv, est = at.prob, at.theta, at.converged, at.est
    st = None
    if nu is not None:
        for dg in gauss_log:
            if not (dg.code in ("fit_note", "at_bound") and "sigma_" in dg.message):
                log.add(dg.code, dg.message)
        st, est = _student_t_stage(prob, theta, vary, lo, hi, at.err, est, settings, nu, log, max_iter)
        prob, theta, lm_conv = st.weighted, st.theta, lm_conv and st.converged
    success = lm_conv
    message = "batched Levenberg-Marquardt: converged" if lm_conv else "batched Levenberg-Marquardt"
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
    return prob, Solution(theta, bool(success), message, est, st)


def _student_t_stage(
    prob: Problem,
    theta: np.ndarray,
    vary: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    err: ErrorModel,
    est: ErrorEstimate | None,
    settings: ErrorSettings | None,
    nu: float,
    log: DiagnosticLog,
    max_iter: int,
) -> tuple[StudentT, ErrorEstimate | None]:
    """Return the Student-t fit from the Gaussian minimum; σ re-estimated wherever the caller left it free.

    The Gaussian pass may have held σ_abs at an upper limit or σ_rel at its floor because outliers
    inflated one of them; the t fit estimates both afresh (when the data hold enough rebounds).
    """
    sb = (SIGMA_ABS_BOUNDS, SIGMA_REL_BOUNDS) if settings is None else (settings.abs_bounds, settings.rel_bounds)
    nreb = n_rebounds(prob)
    p_phys = int(np.sum(vary))
    free = (False, False)
    if settings is not None and settings.estimating:
        free = (settings.sigma_abs is None, settings.sigma_rel is None)
        if nreb < PER_PARAMETER * (p_phys + sum(free)) + MARGIN:
            free = (False, False)  # fit_errors has said so
    dof_factor = max(nreb - p_phys, 1) / max(nreb, 1)
    st = fit_student_t(
        prob, theta, vary, lo, hi, err, free, nu, dof_factor=dof_factor, sigma_bounds=sb, max_iter=max_iter
    )
    if not st.converged:
        log.add(
            "fit_note",
            f"the Student-t fit had not settled after {st.rounds} reweighting rounds: its last iterate is used",
        )
    if est is None:
        return st, None
    x = (math.log(st.errors.rebound_abs), math.log(st.errors.rebound_rel))
    floors = _sigma_at_bounds(x, free, sb, prob, log)
    estimated = np.array([free[0] and not floors[0], free[1] and not floors[1]])
    kind = "estimated" if estimated.any() else "fixed"
    out = ErrorEstimate(
        kind, st.errors, estimated, np.full((2, 2), np.nan), 0, nreb, dof_factor, (floors[0], floors[1])
    )
    return st, out


@dataclass
class _AtSigma:
    """The minimum at the error model's σ."""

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
    """Return the best of the starts, reweighted (σ at the model's h'), then with σ estimated if asked.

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
        assert settings is not None  # estimating says so
        prob, theta, err, est = fit_errors(prob, theta, vary, lo, hi, settings, err, log, max_iter=max_iter)
        pre = solve(prob, theta[None, :], vary, lo, hi, max_iter=max_iter)
        ib = 0
        theta = pre.theta[0].copy()
        lm_conv = bool(pre.converged[0])
    assert pre is not None  # a warm start is refitted by the reweighting or the σ estimate
    return _AtSigma(prob, theta, float(pre.objective[ib]), lm_conv, err, est)


def _clip_to_bounds(
    theta: np.ndarray, vary: np.ndarray, log: DiagnosticLog, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    span = upper - lower
    at_lo = vary & (theta - lower <= 1e-6 * span)
    at_hi = vary & (upper - theta <= 1e-6 * span)
    for j in np.flatnonzero(at_lo | at_hi):
        nm = NAMES[j]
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
    nu: float | None = None,
    settings: ErrorSettings | None = None,
) -> Uncertainty:
    """Clip θ to its bounds, then its covariance, standard errors and 95 % intervals.

    ``nu``: Student-t rebound heights, whose Hessian :func:`full_covariance` takes.  With σ estimated
    (``settings`` given) the 95 % quantile is Student's t: on each θ's Satterthwaite dof for the
    covariance intervals, on the residual dof for the profile; on a campaign of at most
    :data:`SIGMA_PROFILE_MAX` rebound heights the profile re-estimates σ in every inner fit (the profile of
    the whole likelihood), elsewhere it is taken at the fitted σ and widened by the full/conditional stderr.
    """
    lo, hi = (LOWER, UPPER) if bounds is None else bounds
    s_min = float(prob.objective(sol.theta[None, :])[0])
    theta, at_bound = _clip_to_bounds(sol.theta, vary, log, lo, hi)
    est = vary & ~at_bound
    npar = len(sol.theta)
    cov_full = np.full((npar, npar), np.nan)
    if sol.success and est.any():
        cov, cov_note = covariance(prob, theta, est)
        if cov is None:
            log.add("fit_note", f"covariance not available: {cov_note}; stderr not reported")
        inflate = np.ones(npar)
        guard = np.ones(npar)  # the sandwich's widening alone (the profile with σ re-estimated needs only it)
        ee = sol.errors
        if cov is not None and ee is not None and ee.estimated.any():
            cov_t, cov_log = full_covariance(prob, theta, est, ee, nu)
            if cov_t is None or cov_log is None:
                log.add(
                    "fit_note",
                    "the Hessian over the physics and the error model is not positive definite: the stderr "
                    "are conditional on the estimated sigma (its uncertainty is not included)",
                )
            else:
                ee.cov_log = cov_log
                ee.interval_dof = interval_dof(prob, theta, est, ee)
                # Never below the robust (sandwich) stderr: see error_estimate.sandwich_covariance.
                sand = sandwich_covariance(prob, theta, est)
                if sand is not None:
                    d = np.sqrt(np.maximum(np.diag(sand) / np.diag(cov_t), 1.0))
                    cov_t = cov_t * np.outer(d, d)
                    guard[est] = d
                inflate[est] = np.sqrt(np.diag(cov_t) / np.diag(cov))
                cov = cov_t
        if cov is not None:
            idx = np.flatnonzero(est)
            cov_full[np.ix_(idx, idx)] = cov
    else:
        inflate = guard = np.ones(npar)
    se = np.sqrt(np.where(np.diag(cov_full) > 0, np.diag(cov_full), np.nan))
    out = Uncertainty(theta, at_bound, est, cov_full, se, np.full((npar, 2), np.nan))
    # With σ estimated, the 95 % intervals use Student's t on each θ's Satterthwaite dof (the profile's level
    # is t² on the residual dof): the normal 1.96 ignores σ's own scatter.
    z = np.full(npar, Z95)
    if sol.errors is not None:
        q = sol.errors.quantiles()
        z[: len(q)] = q
    if sol.success:
        for j in np.flatnonzero(est):
            if np.isfinite(se[j]):
                out.ci[j] = theta[j] - z[j] * se[j], theta[j] + z[j] * se[j]
        if opts.method == "profile" and est.any():
            ee = sol.errors
            inner = None
            level = z * z
            # Not with Student-t rebounds: the σ-profiled inner fit's −2 ln L is Gaussian in the IRLS-weighted
            # residuals, and its minimum does not match theirs (the 95 % intervals came out 1e-9 wide in every
            # campaign of the coverage cell 3x5-t4-student); the profile at the fitted σ, widened, serves.
            gaussian = nu is None
            if (
                gaussian
                and settings is not None
                and ee is not None
                and ee.estimated.any()
                and ee.n_rebounds <= SIGMA_PROFILE_MAX
            ):
                inner, s_min = _sigma_profiled(prob, theta, ee, settings, lo, hi)
                tq = ee.quantile_residual()
                level, inflate = np.full(len(theta), tq * tq), guard
            _profile_all(prob, out, s_min, vary, log, inflate, lo, hi, level_delta=level, inner_fit=inner)
        elif opts.method == "bootstrap" and est.any():
            nboot = int(opts.bootstrap) if int(opts.bootstrap) > 0 else 1000
            if int(opts.bootstrap) <= 0:
                log.add("fit_note", "bootstrap intervals asked with no resample count: 1000 resamples used")
            out.bootstrap = _bootstrap_all(campaign, prob, out, vary, nboot, opts, log, lo, hi)
    if opts.method != "bootstrap" and int(opts.bootstrap) > 0:
        log.add("fit_note", f"bootstrap={opts.bootstrap} ignored: intervals='{opts.method}'")
    return out


#: Rebound heights up to which the profile intervals re-estimate σ in every inner fit (above it σ is known
#: well enough that the profile at the fitted σ, widened by the full/conditional stderr, is as good).
SIGMA_PROFILE_MAX = 400


def _full_objective(prob: Problem, theta: np.ndarray, err: ErrorModel, c: float) -> float:
    """−2 ln L + const with σ estimated: Σ r² + c Σ ln σ² over the rebound heights (σ at the model's h')."""
    talc, clean = prob.model_rebounds(theta)
    known = prob.rebound_known()
    s2 = err.rebound_sigma(np.concatenate([talc, np.maximum(clean, 0.0)]), known=None if np.ndim(known) == 0 else known)
    s2 = s2**2
    return float(prob.objective(theta[None, :])[0]) + c * float(np.sum(np.log(s2)))


def _sigma_profiled(
    prob: Problem, theta: np.ndarray, ee: ErrorEstimate, settings: ErrorSettings, lo: np.ndarray, hi: np.ndarray
) -> tuple[Callable, float]:
    """Return the inner fit of a profile that re-estimates σ as well, and the minimum it is measured from.

    Each inner fit is the physics fit at the current σ (warm, from the previous point on the same side),
    then the ML σ of its residuals (:func:`~reboundfit.fitting.likelihood.ml_sigma`, a σ at its floor
    free to leave it), the objective the whole −2 ln L (:func:`_full_objective`): moving θ_j away from
    its best value may raise σ_abs, which the profile at the fitted σ ignored.  One alternation per point
    (the points are close along a profile): a fit of 3 balls × 5 heights takes ~0.6 s instead of 0.3 s.

    Measured on 3 balls × 5 heights + 5 talc drops (no measured h_c, 1 mm + 3 %, seeds 0-199, ``fit_joint``
    profile intervals): n covered in 91.0 % (α0 94.5 %, ⟨k·w⟩ 93.5 %); before (3.84 at the fitted σ, σ_abs
    held at its upper limit when it collapsed) 90 % of seeds 0-99.  The exact test (σ re-estimated to
    convergence, likelihood ratio of the true n at t²(ν)) holds in 92.5 % of 120 seeds: the rest of the
    shortfall is n̂'s own non-normal scatter on so small a campaign (sd(n̂)/median stderr 1.29).
    Under purely relative noise (0 + 3 %, seeds 0-99): n covered in 98 %, sd(n̂)/median stderr 1.01
    (before 0.70, σ_abs held at its upper limit in 83 of 100).
    """
    c = ee.dof_factor
    hold = (settings.sigma_abs is not None, settings.sigma_rel is not None)
    bnds = (settings.abs_bounds, settings.rel_bounds)
    x0 = (math.log(max(ee.errors.rebound_abs, bnds[0][0])), math.log(max(ee.errors.rebound_rel, bnds[1][0])))
    state = {side: (prob, x0) for side in (-1.0, 1.0)}

    def inner_fit(th: np.ndarray, mask: np.ndarray, j: int) -> tuple[float, np.ndarray, np.ndarray]:
        side = 1.0 if th[j] >= theta[j] else -1.0
        p_cur, x = state[side]
        res = solve(p_cur, th[None, :], mask, lo, hi, max_iter=200, stop_on_prediction=True)
        th2 = res.theta[0]
        model = p_cur.model_rebounds(th2)  # θ's, not σ's: prob's too
        e, m = _rebound_parts(p_cur, th2, model=model)
        x = ml_sigma(e, m, x, hold, c, bnds, known=p_cur.rebound_known())
        err2 = replace(ee.errors, rebound_abs=math.exp(x[0]), rebound_rel=math.exp(x[1]))
        p2 = prob.reweighted(th2, err2, model=model)
        state[side] = (p2, x)
        grad = 2.0 * res.gradient[0] if res.gradient is not None else np.full(len(th2), np.nan)
        return _full_objective(p2, th2, err2, c), grad, th2

    return inner_fit, _full_objective(prob, theta, ee.errors, c)


def _profile_all(
    prob: Problem,
    u: Uncertainty,
    s_min: float,
    vary: np.ndarray,
    log: DiagnosticLog,
    inflate: np.ndarray,
    lower: np.ndarray = LOWER,
    upper: np.ndarray = UPPER,
    level_delta: np.ndarray | None = None,
    inner_fit: Callable | None = None,
) -> None:
    """Profile intervals at the fitted σ.

    Widened about θ by ``inflate`` (full/conditional stderr: the share of an estimated σ's uncertainty, which a profile
    at fixed σ misses); ``level_delta[j]`` is the rise of −2 ln L at an end of θ_j (3.84 = 1.96², or t² on its dof when
    σ is estimated; None: 3.84).
    """
    default_step = np.array([0.01, 0.05, 0.1, 0.02])
    for j in np.flatnonzero(u.est):
        step = u.se[j] / inflate[j] if np.isfinite(u.se[j]) and u.se[j] > 0 else default_step[j]
        path = u.cov[:, j] / u.cov[j, j] if np.isfinite(u.cov[j, j]) and u.cov[j, j] > 0 else None
        lo, hi, s_best = profile_interval(
            prob,
            u.theta,
            s_min,
            int(j),
            vary,
            lower,
            upper,
            float(step),
            path=path,
            level_delta=CHI2_95 if level_delta is None else float(level_delta[j]),
            inner_fit=inner_fit if np.sum(u.est) > 1 else None,
        )
        if s_best < s_min - 1e-3:
            log.add(
                "fit_note",
                f"the profile of {NAMES[j]} found a better fit (chi2 lower by {s_min - s_best:.3g}): "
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
                    f"profile of {NAMES[j]}: the 95 % interval extends to its {side} bound {u.ci[j, col]:g}",
                )
            else:
                u.ci[j, col] = np.nan
                log.add(
                    "fit_note",
                    f"profile of {NAMES[j]}: {side} end {end.note}; not reported (the data do not bound it)",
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
            log.add("fit_note", f"bootstrap interval of {NAMES[j]} not available (too few converged refits)")
        vals = np.exp(col) if j == 2 else col
        std[NAMES[j]] = finite_or_none(np.std(vals, ddof=1)) if len(vals) > 1 else None
    return BootstrapSummary(int(nboot), int(conv.sum()), int(opts.seed), std, time.perf_counter() - t0)


_BLOCKS = ("talc", "clean", "bounce", "stuck", "critical")


def _entry(value, stderr, lo, hi, unit: str, reason: str | None = None) -> JointParameter:
    v_ = finite_or_none(value)
    if v_ is None:
        return JointParameter(None, None, None, None, unit, reason or "underdetermined: the data do not determine it")
    return JointParameter(v_, finite_or_none(stderr), finite_or_none(lo), finite_or_none(hi), unit)


def _psi(n: float) -> float:
    """ψ of Eq 19, NaN outside the domain of n (an interval end may lie there)."""
    return float(psi_from_n(n)) if np.isfinite(n) and 0 < n < 2 else np.nan


def _beta(n: float) -> float:
    """β of Eq 26, NaN outside the domain of n."""
    return float(beta_from_n(n)) if np.isfinite(n) and 0 < n < 2 else np.nan


def bound_reason(j: int, theta: np.ndarray) -> str:
    """``at_bound: ...`` for θ_j sitting at a bound of the fit's range (the bound value is not a measurement)."""
    nm = THETA_NAMES[j]
    shown = math.exp(theta[j]) if j == 2 else theta[j]
    return (
        f"at_bound: the fit put {nm} at the bound {shown:g} of its search range; a value at a bound is not a "
        "measurement"
    )


def parameters(
    theta: np.ndarray,
    vary: np.ndarray,
    fixed: dict[str, float],
    se: np.ndarray,
    ci: np.ndarray,
    k: float,
    unidentified: np.ndarray | None = None,
    at_bound: np.ndarray | None = None,
    v_ref: float | None = None,
) -> dict[str, JointParameter]:
    """Return α0, n, ⟨k·w⟩, w, β, ψ with their stderr and interval.

    None where the data do not determine them, for the ``unidentified``
    components of θ: fitted, but with a singular covariance, and for the components ``at_bound``: a fitted value at a
    bound of the search range is not a measurement); with the power-law α0(v) (θ of length 4) also ``m`` [1] and
    ``v_ref`` [m s^-1] (α0 is then α0(v_ref)).

    Every None carries its reason (``underdetermined: ...``, ``at_bound: ...``); β and ψ share n's,
    w shares ⟨k·w⟩'s.
    """
    npar = len(theta)
    un = np.zeros(npar, dtype=bool) if unidentified is None else np.asarray(unidentified, dtype=bool)
    ab = np.zeros(npar, dtype=bool) if at_bound is None else np.asarray(at_bound, dtype=bool) & np.asarray(vary, bool)
    why = [
        bound_reason(j, theta)
        if ab[j]
        else "underdetermined: fitted, but its covariance is singular (the data do not identify it)"
        if un[j]
        else "underdetermined: the data do not determine it"
        for j in range(3)
    ]
    vary_kw = (bool(vary[2]) or "kw" in fixed) and not un[2] and not ab[2]
    out: dict[str, JointParameter] = {}
    a0_known = (bool(vary[0]) or "alpha0" in fixed) and not un[0] and not ab[0]
    n_known = (bool(vary[1]) or ("n" in fixed and vary_kw)) and not un[1] and not ab[1]
    out["alpha0"] = _entry(theta[0] if a0_known else None, se[0], ci[0, 0], ci[0, 1], PARAMETERS["alpha0"].unit, why[0])
    n_why = why[1] if not n_known else why[2]  # n known but ⟨k·w⟩ not: n means nothing without adhesion
    if n_known and vary_kw:
        n = theta[1]
        out["n"] = _entry(n, se[1], ci[1, 0], ci[1, 1], "1")
        # dβ/dn = 0.3 and dψ/dn = 30/(6−3n)² (Eqs 26, 19); ψ decreases with n, so its interval swaps ends.
        out["beta"] = _entry(_beta(n), 0.3 * se[1], _beta(ci[1, 0]), _beta(ci[1, 1]), "1")
        dpsi = 30.0 / (6.0 - 3.0 * n) ** 2
        out["psi"] = _entry(_psi(n), dpsi * se[1], _psi(ci[1, 1]), _psi(ci[1, 0]), "1")
    else:
        for nm in ("n", "beta", "psi"):
            out[nm] = _entry(None, None, None, None, "1", n_why)
    if vary_kw:
        kw = math.exp(theta[2])
        lo, hi = np.exp(ci[2, 0]), np.exp(ci[2, 1])
        out["kw"] = _entry(kw, kw * se[2], lo, hi, PARAMETERS["kw"].unit)
        out["w"] = _entry(kw / k, kw * se[2] / k, lo / k, hi / k, PARAMETERS["w"].unit)
    else:
        out["kw"] = _entry(None, None, None, None, PARAMETERS["kw"].unit, why[2])
        out["w"] = _entry(None, None, None, None, PARAMETERS["w"].unit, why[2])
    ordered = {nm: out[nm] for nm in REPORTED}
    if npar > 3:
        m_known = (bool(vary[3]) or "m" in fixed) and not un[3] and not ab[3]
        m_why = None if m_known else ("at_bound: m is at a bound of its range" if ab[3] else why[1])
        ordered["m"] = _entry(theta[3] if m_known else None, se[3], ci[3, 0], ci[3, 1], "1", m_why)
        ordered["v_ref"] = _entry(v_ref, None, None, None, "m s^-1")
    held = tuple(([*THETA_NAMES, "m"][j]) for j in range(npar) if ab[j])
    if held:  # the others' uncertainties hold these at their bounds: say so beside each measured one
        ordered = {
            nm: replace(p, conditional_on=held) if p.value is not None and p.stderr is not None else p
            for nm, p in ordered.items()
        }
    return ordered


def correlation(cov: np.ndarray, se: np.ndarray, est: np.ndarray, success: bool) -> Correlation | None:
    """Correlation of the estimated components (None if none or the fit failed)."""
    idx = [j for j in range(len(se)) if est[j] and np.isfinite(se[j])]
    if not idx or not success:
        return None
    sub = cov[np.ix_(idx, idx)]
    corr = sub / np.outer(se[idx], se[idx])
    return Correlation([NAMES[j] for j in idx], np.clip(corr, -1.0, 1.0).tolist())


@dataclass(frozen=True)
class Statistics:
    """χ² (all blocks and Gaussian blocks), χ²_red, AIC, BIC (see :mod:`reboundfit.fitting.joint`)."""

    chi2: float
    chi2_gaussian: float
    chi2_red: float | None
    chi2_blocks: dict[str, float]
    ndata: int
    nvarys: int
    aic: float
    bic: float


def statistics(prob: Problem, theta: np.ndarray, vary: np.ndarray) -> Statistics:
    """Fit statistics at ``theta``."""
    r_all = prob.evaluate(theta[None, :], jacobian=False)[0][0]
    # The block of each residual as a small integer: comparing 10^6 str objects five times cost more.
    index = {b: i for i, b in enumerate(_BLOCKS)}
    labels = prob.residual_blocks().tolist()
    blocks = np.fromiter(map(index.__getitem__, labels), dtype=np.intp, count=len(labels))
    gauss = (blocks == index["talc"]) | (blocks == index["clean"]) | (blocks == index["critical"])
    chi2 = float(np.sum(r_all**2))
    chi2_gauss = float(np.sum(r_all[gauss] ** 2))
    nv = int(vary.sum())
    dof = prob.n_gaussian - nv
    ndata = prob.n_obs
    return Statistics(
        chi2=chi2,
        chi2_gaussian=chi2_gauss,
        chi2_red=chi2_gauss / dof if dof > 0 else None,
        chi2_blocks={b: float(np.sum(r_all[blocks == index[b]] ** 2)) for b in _BLOCKS},
        ndata=ndata,
        nvarys=nv,
        aic=chi2 + 2.0 * nv,
        bic=chi2 + nv * math.log(max(ndata, 1)),
    )


def _residual_rows(
    campaign: Campaign, prob: Problem, theta: np.ndarray, lhc: np.ndarray | None
) -> tuple[Residuals, np.ndarray]:
    """Every observation's residual, and the mask of the Gaussian ones (all but ``stuck``).

    Columnar (no per-observation Python work): at 10^5-10^6 drops a loop here cost seconds.
    """
    d, crit = campaign.drops, campaign.critical
    r_all = prob.evaluate(theta[None, :], jacobian=False)[0][0]
    nt, nb, ns = len(prob.talc_h), len(prob.bounce_h), len(prob.stuck_h)
    a0, n = theta[0], theta[1]
    # (block, observation rows in the drops or critical table, h or None, data - model, r index)
    parts: list[tuple[str, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]] = []
    i = prob.obs_src[:nt]
    parts.append(("talc", i, d.drop_height[i], d.rebound_height[i] - a0 * prob.talc_h, np.arange(nt)))
    if lhc is not None:
        i = prob.obs_src[nt : nt + nb]
        h = d.drop_height[i]
        # Eq 22, unclipped; in ln h_c (an h_c near ⟨k·w⟩'s lower bound underflows exp to 0)
        model = -a0 * h * np.expm1((6.0 - 3.0 * n) / 10.0 * (lhc[prob.bounce_ind] - np.log(h)))
        parts.append(("clean", i, h, d.rebound_height[i] - model, nt + np.arange(nb)))
        i = prob.obs_src[nt + nb : nt + nb + ns]
        h = d.drop_height[i]
        parts.append(("stuck", i, h, h - np.exp(lhc[prob.stuck_ind]), nt + 2 * nb + np.arange(ns)))
        nc = len(prob.crit_lnhc)
        i = prob.obs_src[nt + nb + ns : nt + nb + ns + nc]
        value = crit.critical_height[i] - np.exp(lhc[prob.crit_ind])
        parts.append(("critical", i, None, value, nt + 2 * nb + ns + np.arange(nc)))
    # The problem groups each block's rows by indenter; the table lists them in campaign order.
    parts = [_campaign_order(*part) for part in parts]
    tables = [crit if block == "critical" else d for block, *_ in parts]
    labels = np.array([block for block, *_ in parts], dtype=object)
    res = Residuals(
        labels.repeat([len(p[1]) for p in parts]),
        _concat([t.indenter[p[1]] for t, p in zip(tables, parts, strict=True)], object),
        _concat([t.source[p[1]] for t, p in zip(tables, parts, strict=True)], object),
        _concat([t.row[p[1]] for t, p in zip(tables, parts, strict=True)], int),
        _concat([np.full(len(p[1]), np.nan) if p[2] is None else p[2] for p in parts], float),
        _concat([p[3] for p in parts], float),
        _concat([r_all[p[4]] for p in parts], float),
    )
    return res, res.block != "stuck"


def _campaign_order(block: str, rows: np.ndarray, h: np.ndarray | None, value: np.ndarray, ridx: np.ndarray):
    o = np.argsort(rows, kind="stable")
    return block, rows[o], None if h is None else h[o], value[o], ridx[o]


def _concat(arrays: list[np.ndarray], dtype) -> np.ndarray:
    return np.concatenate(arrays).astype(dtype, copy=False) if arrays else np.zeros(0, dtype=dtype)


def _residual_rms(res: Residuals, gaussian: np.ndarray, names: list[str]) -> dict[str, float | None]:
    """Root mean square of each indenter's Gaussian residuals (None if it has none).

    Each indenter's residuals are averaged in the order of the observations (talc, clean, critical),
    so the sum rounds as it always has.
    """
    z = res.normalized[gaussian]
    index = {nm: i for i, nm in enumerate(names)}
    code = np.fromiter(map(index.__getitem__, res.indenter[gaussian]), dtype=np.intp, count=len(z))
    order = np.argsort(code, kind="stable")
    bounds = np.searchsorted(code[order], np.arange(len(names) + 1))
    out: dict[str, float | None] = {}
    for i, nm in enumerate(names):
        mine = z[order[bounds[i] : bounds[i + 1]]]
        out[nm] = finite_or_none(math.sqrt(float(np.mean(np.square(mine))))) if mine.size else None
    return out


def per_indenter(
    campaign: Campaign,
    inv: Inventory,
    prob: Problem,
    theta: np.ndarray,
    vary_kw: bool,
    cov: np.ndarray,
    est: np.ndarray,
    null_reason: str | None = None,
) -> tuple[list[IndenterFit], Residuals]:
    """Every indenter's fitted h_c (with its stderr from the covariance) and every observation's residual.

    ``null_reason``: the fitted h_c are reported None with this reason (⟨k·w⟩ at a bound: an h_c from it
    would be a number of the search range, not of the data); the residuals are still those at ``theta``.
    """
    crit = campaign.critical
    lhc = dlhc = None
    if vary_kw and prob.names:
        lhc_b, dlhc_b = prob.log_critical_heights(theta[None, :])
        lhc, dlhc = lhc_b[0], dlhc_b[0]
    residuals, gaussian = _residual_rows(campaign, prob, theta, lhc)
    if null_reason is not None:
        lhc = None
    rms = _residual_rms(residuals, gaussian, list(inv.names))
    idx_of = {nm: i for i, nm in enumerate(prob.names)}
    eidx = np.flatnonzero(est)
    sub = cov[np.ix_(eidx, eidx)] if eidx.size else np.zeros((0, 0))
    out = []
    for nm in inv.names:
        hc = se_hc = None
        if lhc is not None and nm in idx_of:
            i = idx_of[nm]
            hc = math.exp(lhc[i])
            if dlhc is not None and eidx.size and np.all(np.isfinite(sub)):
                gvec = dlhc[i, eidx]
                var = float(gvec @ sub @ gvec)
                se_hc = hc * math.sqrt(var) if var >= 0 else None
        meas = crit.critical_height[crit.indenter == nm]
        out.append(
            IndenterFit(
                indenter=nm,
                diameter_m=campaign.indenters[nm].diameter,
                mass_kg=campaign.indenters[nm].mass,
                critical_height_fitted_m=finite_or_none(hc),
                critical_height_fitted_stderr_m=finite_or_none(se_hc),
                critical_height_measured_m=finite_or_none(float(np.exp(np.mean(np.log(meas))))) if len(meas) else None,
                n_clean=inv.n_bounce[nm],
                n_stuck=inv.n_stuck[nm],
                n_talc=inv.n_talc[nm],
                n_critical=inv.n_crit[nm],
                residual_rms=rms[nm],
                critical_height_fitted_reason=null_reason if nm in idx_of else None,
            )
        )
    return out, residuals


@dataclass(frozen=True)
class SharedFit:
    """What the variant needs of the shared model's fit."""

    problem: Problem  # its residuals (the variant reuses their σ)
    theta: np.ndarray
    vary: np.ndarray
    stats: Statistics


def _problem(campaign: Campaign, names: list[str], shared: SharedFit, ms: ModelSetup) -> Problem:
    """Return the free-h_c problem, with the σ of the shared fit's rebounds so that χ² compare like with like."""
    sp = shared.problem
    if list(names) == list(sp.names):
        return replace(sp, kind="free")  # every indenter located: the same observations, the same σ
    prob = build_problem(campaign, ms.elastic, ms.errors, "free", names=names, g=ms.g, hertz_constant=ms.hertz_constant)
    nt_s, nb_s = len(sp.talc_h), len(sp.bounce_h)
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    n_drops = len(campaign.drops)

    def shared_sigma(src_s: np.ndarray, sig_s: np.ndarray, src: np.ndarray, own: np.ndarray) -> np.ndarray:
        # σ of the shared fit for the drops it has (indexed by drop row), the variant's own elsewhere.
        full, has = np.zeros(n_drops), np.zeros(n_drops, dtype=bool)
        full[src_s], has[src_s] = sig_s, True
        return np.where(has[src], full[src], own)

    return replace(
        prob,
        talc_sig=shared_sigma(sp.obs_src[:nt_s], sp.talc_sig, prob.obs_src[:nt], prob.talc_sig),
        bounce_sig=shared_sigma(
            sp.obs_src[nt_s : nt_s + nb_s], sp.bounce_sig, prob.obs_src[nt : nt + nb], prob.bounce_sig
        ),
    )


def compare_free_hc(
    campaign: Campaign, inv: Inventory, shared: SharedFit, ms: ModelSetup, log: DiagnosticLog
) -> FreeHcComparison | None:
    """Fit the variant with one free ln h_c per indenter and compare it with the shared model.

    Both models see the same σ for every rebound (those of the shared fit), so that their χ² differ
    only by the fit, and AIC/BIC and the likelihood-ratio test compare like with like.  Indenters
    whose clean drops all stuck (and have no measured h_c) get a free h_c whose likelihood is maximal
    (its censoring terms vanish) at any h_c well above their highest drop: they add a parameter and
    nothing to χ².  None when no indenter's h_c is located.
    """
    from scipy.special import chdtrc

    names = list(inv.located)
    if not names:
        return None
    prob = _problem(campaign, names, shared, ms)
    lhc_all = shared.problem.log_critical_heights(shared.theta[None, :])[0][0]
    lhc0 = lhc_all[[shared.problem.names.index(nm) for nm in names]]
    m = len(names)
    need = 2 if inv.has_talc else 3
    n_free = bool(shared.vary[1]) and any(inv.bounce_heights[nm] >= need for nm in names)
    vary_f = np.concatenate([[bool(shared.vary[0]), n_free], np.ones(m, dtype=bool)])
    lo = np.concatenate([LOWER[:2], np.full(m, LNHC_BOUNDS[0])])
    hi = np.concatenate([UPPER[:2], np.full(m, LNHC_BOUNDS[1])])
    th0 = np.concatenate([shared.theta[:2], np.clip(lhc0, LNHC_BOUNDS[0] + 1, LNHC_BOUNDS[1] - 1)])
    res = solve(prob, th0[None, :], vary_f, lo, hi, max_iter=ms.max_iter)
    thf, s_free, ok = res.theta[0], float(res.objective[0]), bool(res.converged[0])
    k_free = int(vary_f.sum()) + len(inv.stuck_only)
    aic = s_free + 2.0 * k_free
    bic = s_free + k_free * math.log(max(shared.stats.ndata, 1))
    span = hi - lo
    at_b = vary_f & ((thf - lo <= 1e-6 * span) | (hi - thf <= 1e-6 * span))
    est = vary_f & ~at_b
    var, note = covariance_diagonal(prob, thf, est) if est.any() else (None, "no parameter")
    sef = np.full(len(thf), np.nan)
    if var is not None:
        sef[np.flatnonzero(est)] = np.sqrt(var)
    elif ok:
        log.add("fit_note", f"free-h_c variant: covariance not available ({note})")
    blocks = prob.residual_blocks()
    r = prob.evaluate(thf[None, :], jacobian=False)[0][0]
    gauss = (blocks == "talc") | (blocks == "clean") | (blocks == "critical")
    dof = prob.n_gaussian - int(vary_f.sum())
    a0f, nf = thf[0], thf[1]
    crit_h: dict[str, FreeHeight] = {}
    implied: dict[str, float | None] = {}
    pulls: dict[str, float | None] = {}
    for i, nm in enumerate(names):
        lh = thf[2 + i]
        hc = math.exp(lh)
        crit_h[nm] = FreeHeight(hc, finite_or_none(hc * sef[2 + i]), bool(at_b[2 + i]))
        implied[nm] = finite_or_none(math.exp(prob.log_kw_implied(i, lh, a0f, nf)))
        pulls[nm] = finite_or_none((lh - lhc0[i]) / sef[2 + i]) if np.isfinite(sef[2 + i]) else None
    d = campaign.drops
    lower_bounds = {
        nm: float(np.max(d.drop_height[(d.indenter == nm) & (d.surface == "clean")])) for nm in inv.stuck_only
    }
    dchi = max(shared.stats.chi2 - s_free, 0.0)
    ddof = k_free - shared.stats.nvarys
    p_lr = float(chdtrc(ddof, dchi)) if ddof > 0 else None
    out = FreeHcComparison(
        success=ok,
        aic=aic,
        bic=bic,
        chi2=s_free,
        chi2_red=float(np.sum(r[gauss] ** 2)) / dof if dof > 0 else None,
        nvarys=k_free,
        delta_aic=aic - shared.stats.aic,
        delta_bic=bic - shared.stats.bic,
        lr_pvalue=p_lr,
        lr_dof=ddof,
        alpha0=finite_or_none(a0f),
        n=finite_or_none(nf) if n_free else None,
        critical_heights=crit_h,
        critical_height_lower_bounds_m=lower_bounds,
        kw_implied=implied,
        pull_vs_shared=pulls,
        verdict="",
    )
    return replace(out, verdict=verdict(out, names, inv, lhc0))


def verdict(c: FreeHcComparison, names: list[str], inv: Inventory, lhc0: np.ndarray) -> str:
    """One readable answer to "does one ⟨k·w⟩ describe every indenter?"."""
    if not c.success:
        return "The free-h_c variant did not converge, so the comparison is inconclusive."
    if c.lr_dof <= 0 or len(names) + len(inv.stuck_only) < 2:
        return (
            "Only one indenter locates h_c, so the free-h_c variant is the shared model reparametrised: "
            "the data cannot test whether one ⟨k·w⟩ describes several indenters."
        )
    kws = [x for x in c.kw_implied.values() if x is not None]
    spread = f" (⟨k·w⟩ implied per indenter: {min(kws):.3g} to {max(kws):.3g} J m^-(2+n) s^n)" if kws else ""
    stats = f"ΔAIC = {c.delta_aic:+.1f}, ΔBIC = {c.delta_bic:+.1f}" + (
        f", likelihood-ratio p = {c.lr_pvalue:.2g}" if c.lr_pvalue is not None else ""
    )
    worst = [(abs(p), nm) for nm, p in c.pull_vs_shared.items() if p is not None]
    worst_txt = ""
    if worst:
        _, nm = max(worst)
        worst_txt = (
            f" The largest departure is {nm}: free h_c = {c.critical_heights[nm].value * 1e3:.4g} mm against "
            f"{math.exp(lhc0[names.index(nm)]) * 1e3:.4g} mm from the shared ⟨k·w⟩ ({c.pull_vs_shared[nm]:+.1f} σ)."
        )
    if c.delta_aic < -10 and c.delta_bic < 0:
        return (
            f"No: one ⟨k·w⟩ does not describe every indenter. The free-h_c variant fits much better ({stats})"
            f"{spread}.{worst_txt}"
        )
    if c.delta_aic < -2:
        return (
            f"Doubtful: the free-h_c variant fits somewhat better ({stats}){spread}; one ⟨k·w⟩ is a fair but "
            f"not a complete description.{worst_txt}"
        )
    return (
        f"Yes: one ⟨k·w⟩ describes every indenter. Freeing h_c per indenter ({c.lr_dof} more parameter(s)) does not "
        f"fit meaningfully better ({stats}){spread}."
    )


#: Interval methods accepted by :func:`fit_joint`.
INTERVAL_METHODS = ("covariance", "profile", "bootstrap")


# fit_joint's keyword compare_free_hc shadows the function inside it.
_compare_free_hc = compare_free_hc


def _checked_options(
    young_modulus: float, poisson: float, k: float, intervals: str, likelihood: str, nu: float, alpha0_model: str
) -> tuple[float, float | None, float, float, float]:
    """Check :func:`fit_joint`'s model options.

    Returns
    -------
    tuple
        ν of the Student-t fits [1], the same ν or None when the likelihood is Gaussian, E [Pa], Poisson's
        ratio ν [1] and k [m^-n s^n].
    """
    if alpha0_model not in ALPHA0_MODELS:
        raise ReboundError(f"alpha0_model must be one of {', '.join(ALPHA0_MODELS)}, got '{alpha0_model}'")
    if likelihood not in LIKELIHOODS:
        raise ReboundError(f"likelihood must be one of {', '.join(LIKELIHOODS)}, got '{likelihood}'")
    nu_t = float(v.positive("nu", nu))
    nu_fit = nu_t if likelihood == "student_t" else None
    e_mod = float(v.positive("young_modulus", young_modulus))
    nu, kk = float(v.poisson_ratio(poisson)), float(v.positive("k", k))
    if intervals not in INTERVAL_METHODS:
        raise ReboundError(f"intervals must be one of {', '.join(INTERVAL_METHODS)}, got '{intervals}'")
    return nu_t, nu_fit, e_mod, nu, kk


def _refit_options(given: dict[str, Any]) -> dict[str, Any]:
    """Return the keywords of :func:`fit_joint`, as given, that its refits repeat (outlier screen, rate verdict)."""
    refit_options: dict[str, Any] = {
        "young_modulus": given["young_modulus"],
        "poisson": given["poisson"],
        "k": given["k"],
        "errors": given["errors"],
        "max_nfev": given["max_nfev"],
        "g": given["g"],
        "hertz_constant": given["hertz_constant"],
        "error_model": given["error_model"],
        "sigma_abs": given["sigma_abs"],
        "sigma_rel": given["sigma_rel"],
        "fix": given["fix"],
        "bounds": given["bounds"],
        "alpha0_model": given["alpha0_model"],
    }
    return refit_options


def _null_options(given: dict[str, Any], e_mod: float, nu: float, kk: float, kind: str) -> dict[str, Any]:
    """Return the keywords of :func:`fit_joint`'s null model h' = α0·h (n and ⟨k·w⟩ neither held nor bounded).

    ``given`` holds the keywords as given; ``e_mod`` [Pa], ``nu`` [1], ``kk`` [m^-n s^n] are E, Poisson's ratio
    and k as checked, ``kind`` the error model's kind.
    """
    null_options = {
        "young_modulus": e_mod,
        "poisson": nu,
        "k": kk,
        "intervals": given["intervals"],
        "bootstrap": given["bootstrap"],
        "seed": given["seed"],
        "errors": given["errors"],
        "error_model": kind,
        "sigma_abs": given["sigma_abs"],
        "sigma_rel": given["sigma_rel"],
        "fix": {nm: x for nm, x in (given["fix"] or {}).items() if nm != "n" and nm != "kw"},
        "bounds": {nm: x for nm, x in (given["bounds"] or {}).items() if nm != "n" and nm != "kw"},
        "max_nfev": given["max_nfev"],
        "g": given["g"],
        "hertz_constant": given["hertz_constant"],
        "compare_free_hc": False,
        # the null is α0(v) = α0 (v/v_ref)^m when the fit's α0 is (issue 18 item 1)
        "alpha0_model": given["alpha0_model"],
    }
    return null_options


def _error_setup(
    campaign: Campaign,
    errors: ErrorModel | None,
    error_model: str | None,
    sigma_abs: float | None,
    sigma_rel: float | None,
    fix: dict[str, float] | None,
    bounds: dict[str, tuple[float | None, float | None]] | None,
    max_nfev: int | None,
    e_mod: float,
    nu: float,
    g: float,
    hertz_constant: float,
) -> tuple[str, dict[str, float], tuple[np.ndarray, np.ndarray], ErrorSettings, ErrorModel, ModelSetup]:
    """Return :func:`fit_joint`'s error model and the model's constants (E [Pa] and Poisson's ν [1] checked).

    Returns
    -------
    tuple
        The error model's kind (``"estimate"`` or ``"fixed"``), the held parameters, the bounds of θ, the
        error settings, the starting :class:`ErrorModel` and the :class:`ModelSetup`.
    """
    kind = error_model or ("fixed" if errors is not None else "estimate")
    hold, theta_bounds, settings = user_options(kind, sigma_abs, sigma_rel, fix, bounds)
    err = _initial_errors(campaign, errors, settings)
    max_iter = 200 if max_nfev is None else max(1, int(max_nfev))
    ms = ModelSetup(float(elastic_constant(e_mod, nu)), err, g, hertz_constant, max_iter)
    return kind, hold, theta_bounds, settings, err, ms


def _plan_problem(
    campaign: Campaign, ms: ModelSetup, hold: dict[str, float]
) -> tuple[DiagnosticLog, Inventory, Plan, Problem]:
    """Take the inventory of a campaign, warn about its data, plan what is fitted and build the problem."""
    log = DiagnosticLog()
    inv = inventory(campaign)
    data_warnings(campaign, inv, log)
    replicates.contradictory_drops(campaign, log)
    pl = plan(campaign, inv, log, hold)
    prob = shared_problem(campaign, ms, pl)
    return log, inv, pl, prob


def _minimum(
    campaign: Campaign,
    ms: ModelSetup,
    pl: Plan,
    prob: Problem,
    err: ErrorModel,
    settings: ErrorSettings,
    theta_bounds: tuple[np.ndarray, np.ndarray],
    start: np.ndarray | None,
    alpha0_model: str,
    g: float,
    max_nfev: int | None,
    log: DiagnosticLog,
    nu_fit: float | None,
) -> tuple[Problem, Solution, ErrorSettings, tuple[np.ndarray, np.ndarray], float | None, ErrorModel, ModelSetup]:
    """Find :func:`fit_joint`'s minimum, σ held from replicate scatter when there is some.

    Returns
    -------
    tuple
        The (possibly reweighted, power-law) problem, the :class:`Solution` (``errors`` set), the error
        settings (σ from replicates held in them), the bounds of θ, v_ref [m s^-1] (None unless
        ``alpha0_model == "power"``), and the fitted error model with the :class:`ModelSetup` holding it.
    """
    # Replicate drops: σ from their scatter (pure error), held, so that a misfit cannot hide in σ.
    # Not with Student-t rebounds: the pure error is a Gaussian estimate that gross readings inflate (3 % of them
    # took σ_rel from 0.015 to 0.042 on the paper-rubber control), and the t fit estimates σ robustly itself.
    robust = nu_fit is not None
    pe = (
        replicates.replicate_sigma(campaign, prob)
        if settings.kind == "estimate" and not hold_sigma(settings) and not robust
        else None
    )
    if pe:
        s_abs, s_rel, raised = replicates.held_sigma(pe, campaign, prob)
        if raised:
            log.add(
                "fit_note",
                f"sigma_abs is not distinguishable from 0 in the replicate scatter: held at its 95 % upper limit "
                f"{s_abs * 1e3:.3g} mm (a conservative weighting of the lowest rebounds)",
            )
        settings = replace(settings, sigma_abs=s_abs, sigma_rel=s_rel)
        err = replace(err, rebound_abs=s_abs, rebound_rel=s_rel)
        ms = replace(ms, errors=err)
        prob = shared_problem(campaign, ms, pl)
    theta0 = starts(prob, campaign, err, pl)
    if start is not None and np.all(np.isfinite(start)):  # a warm start: the only start of the varied components
        theta0 = np.where(pl.vary, np.clip(np.asarray(start, dtype=float), *theta_bounds), theta0[0])[None, :]
    v_ref = None
    if alpha0_model == "power":
        prob, theta0, theta_bounds, v_ref = power_setup(campaign, prob, theta0, pl, theta_bounds, g, log)
    prob, sol = minimise(prob, theta0, pl.vary, err, max_nfev, log, settings, theta_bounds, nu_fit)
    if sol.errors is None:
        sol.errors = ErrorEstimate("fixed", err, np.zeros(2, bool), np.full((2, 2), np.nan), 0, n_rebounds(prob))
    if pe:
        sol.errors = replace(
            sol.errors,
            kind="estimated",
            source="replicates",
            replicate_dof=pe.dof,
            replicate_stderr=(pe.sigma_abs_stderr, pe.sigma_rel_stderr),
        )
    sol.errors.critical_dof = crit_dof(campaign, settings)
    err = sol.errors.errors
    ms = replace(ms, errors=err)
    return prob, sol, settings, theta_bounds, v_ref, err, ms


def _uncertainty_stage(
    prob: Problem,
    campaign: Campaign,
    sol: Solution,
    pl: Plan,
    interval_options: IntervalOptions,
    log: DiagnosticLog,
    theta_bounds: tuple[np.ndarray, np.ndarray],
    nu_fit: float | None,
    settings: ErrorSettings,
) -> tuple[Uncertainty, np.ndarray, float]:
    """Return the covariance and intervals of :func:`fit_joint`'s minimum, the unidentified components and the time.

    Returns
    -------
    tuple
        The :class:`Uncertainty` (stderr, interval and covariance NaN for an unidentified component), the mask
        of unidentified components (each with an ``underdetermined`` warning) and the time of the intervals [s].
    """
    t0 = time.perf_counter()
    unc = uncertainty(
        prob,
        campaign,
        sol,
        pl.vary,
        interval_options,
        log,
        theta_bounds,
        nu_fit,
        settings,
    )
    t_int = time.perf_counter() - t0
    # No stderr (or one wider than the parameter's whole range: a covariance singular but for rounding)
    # and no profile interval bounded on both sides inside the range: not identified.
    bounded = np.isfinite(unc.ci).all(axis=1) & (unc.ci[:, 0] > theta_bounds[0]) & (unc.ci[:, 1] < theta_bounds[1])
    no_se = ~(unc.se <= theta_bounds[1] - theta_bounds[0])
    unidentified = unc.est & no_se & ~bounded if sol.success else np.zeros(len(unc.se), dtype=bool)
    for j in np.flatnonzero(unidentified):
        unc.se[j] = np.nan
        unc.ci[j] = np.nan
        unc.cov[j, :] = unc.cov[:, j] = np.nan
        log.add(
            "underdetermined",
            f"{NAMES[j]} cannot be identified by these data (its covariance is singular): reported as "
            "null, not as a number",
        )
    return unc, unidentified, t_int


@dataclass
class _AtMinimum:
    """What :func:`fit_joint`'s stages after the minimum share: the data, the plan, the solution, its intervals."""

    campaign: Campaign
    inv: Inventory
    pl: Plan
    prob: Problem
    sol: Solution
    unc: Uncertainty
    unidentified: np.ndarray
    theta_bounds: tuple[np.ndarray, np.ndarray]
    settings: ErrorSettings
    err: ErrorModel
    v_ref: float | None
    log: DiagnosticLog


def _checks_at_minimum(
    at: _AtMinimum, nu_t: float, refit_options: dict[str, Any], screen_outliers: bool
) -> tuple[Statistics, list[IndenterFit], Residuals, dict[str, Any] | None]:
    """Test the fit's adequacy, tabulate its residuals and screen the rebounds for outliers.

    Returns
    -------
    tuple
        The fit statistics, the per-indenter results, the residual table and ``without_outliers`` (the rows
        left out and the Gaussian fit of the rest; None when the screen flags none or does not run).
    """
    campaign, inv, pl, prob, sol, unc, log = at.campaign, at.inv, at.pl, at.prob, at.sol, at.unc, at.log
    theta_bounds = at.theta_bounds
    assert sol.errors is not None  # set by _minimum
    stats = statistics(prob, unc.theta, pl.vary)
    _quality_notes(
        campaign,
        prob,
        unc.theta,
        stats,
        unc.theta[0] if pl.has_hc and sol.success else None,
        bool(sol.errors.estimated.any()) or sol.errors.source == "replicates",  # then the lack-of-fit F test
        log,
    )
    if sol.success:
        lof = replicates.adequacy_notes(
            campaign, prob, unc.theta, int(np.sum(pl.vary)), log, sigma_abs=sol.errors.errors.rebound_abs
        )
        sol.errors.lack_of_fit = replicates.lack_of_fit_summary(lof)
    # The residual table is e/σ, not e/(σ/sqrt(w)): a down-weighted reading shows how far off it is.
    plain = prob if sol.student_t is None else sol.student_t.plain
    kw_at_bound = bound_reason(2, unc.theta) if unc.at_bound[2] else None
    indenters, residuals = per_indenter(campaign, inv, plain, unc.theta, pl.has_hc, unc.cov, unc.est, kw_at_bound)
    without = None
    if screen_outliers and sol.success:
        without = _screen_outliers(campaign, prob, sol, unc.theta, pl.vary, theta_bounds, nu_t, log, refit_options)
    return stats, indenters, residuals, without


def _free_hc_stage(
    at: _AtMinimum, stats: Statistics, ms: ModelSetup, compare_free_hc: bool, alpha0_model: str
) -> tuple[FreeHcComparison | None, float]:
    """Fit the variant with one free h_c per indenter when asked and possible; return it and its time [s]."""
    campaign, inv, pl, prob, unc, log = at.campaign, at.inv, at.pl, at.prob, at.unc, at.log
    t1 = time.perf_counter()
    shared = SharedFit(prob, unc.theta, pl.vary, stats)
    free = None
    if compare_free_hc and pl.has_hc and alpha0_model == "power":
        log.add("fit_note", "the free-h_c comparison is not made with alpha0_model='power' (not implemented for it)")
    elif compare_free_hc and pl.has_hc:
        free = _compare_free_hc(campaign, inv, shared, ms, log)
    if free is not None and free.success and free.lr_pvalue is not None and free.lr_pvalue < INADEQUATE_P:
        log.add(
            "model_inadequate",
            f"free-h_c likelihood-ratio test: one h_c per indenter fits better than Eq 17 with one ⟨k·w⟩ "
            f"(p = {free.lr_pvalue:.2g}, {free.lr_dof} dof): ⟨k·w⟩ or n is not common to every indenter",
        )
    t_free = time.perf_counter() - t1
    return free, t_free


def _joint_fit_of(
    at: _AtMinimum,
    stats: Statistics,
    indenters: list[IndenterFit],
    residuals: Residuals,
    free: FreeHcComparison | None,
    without: dict[str, Any] | None,
    e_mod: float,
    nu: float,
    kk: float,
    intervals: str,
    likelihood: str,
    nu_fit: float | None,
    timing: dict[str, float],
) -> JointFit:
    """Return the :class:`JointFit` of :func:`fit_joint`'s stages (before the adhesion verdict).

    ``e_mod`` [Pa], ``nu`` [1] and ``kk`` [m^-n s^n] are E, Poisson's ratio and k; ``timing`` [s] the stages' times.
    """
    campaign, pl, prob, sol, unc, log = at.campaign, at.pl, at.prob, at.sol, at.unc, at.log
    unidentified, theta_bounds, settings, err, v_ref = at.unidentified, at.theta_bounds, at.settings, at.err, at.v_ref
    assert sol.errors is not None  # set by _minimum
    return JointFit(
        success=sol.success,
        message=sol.message if pl.talc_only_message is None else f"{sol.message}; {pl.talc_only_message}",
        fitted=[NAMES[j] for j in range(len(pl.vary)) if pl.vary[j]],
        fixed=pl.fixed,
        parameters=parameters(
            unc.theta, pl.vary, pl.fixed, unc.se, unc.ci, kk, unidentified, unc.at_bound, v_ref=v_ref
        ),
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
        error_model={**sol.errors.to_dict(), "known_errors": known_errors(campaign, prob)},
        bootstrap=unc.bootstrap,
        likelihood={"kind": likelihood, "nu": nu_fit},
        without_outliers=without,
        timing_s=timing,
        neg2_loglik=neg2_loglik(prob, unc.theta, err, settings, stats),
        problem=prob,
        theta=unc.theta.copy(),
        vary=pl.vary.copy(),
        theta_bounds=(np.asarray(theta_bounds[0], float), np.asarray(theta_bounds[1], float)),
    )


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
    likelihood: str = "gaussian",
    nu: float = DEFAULT_NU,
    screen_outliers: bool = True,
    alpha0_model: str = "constant",
    adhesion_level: float | None = None,
    start: np.ndarray | None = None,
) -> JointFit:
    """Fit α0, n and ⟨k·w⟩ to every observation of a campaign at once (Eqs 17, 22).

    What is fitted depends on the data (:func:`plan`); adhesion at all is a verdict (:func:`with_adhesion_verdict`).

    Parameters
    ----------
    campaign
        The data (drops and measured critical heights), in SI.
    young_modulus, poisson, k, error_model, alpha0_model, likelihood, nu, screen_outliers, adhesion_level
        The fit setting of the same name, in SI (:class:`reboundfit.settings.FitSettings`); ``error_model``
        None: ``"fixed"`` when ``errors`` is given, else ``"estimate"``; ``adhesion_level`` None: 0.01.
    sigma_abs, sigma_rel
        Hold σ_abs [m] or σ_rel [1] at this value (the other may still be estimated).
    fix, bounds
        Hold or bound parameters, as the settings' ``fix`` and ``bounds`` (keys of :data:`FIT_PARAMETERS`, SI;
        a bound is ``(low, high)``, None: open); held: ``fitted`` false, no stderr; at a bound: ``at_bound``.
    intervals
        ``"covariance"`` (value ± 1.96 σ; ln⟨k·w⟩ ± 1.96 σ for ⟨k·w⟩), ``"profile"`` (profile likelihood,
        the default) or ``"bootstrap"`` (percentiles).
    bootstrap, seed, progress
        Resamples when ``intervals == "bootstrap"`` (1000 if 0), their seed, a callback called with 1 per resample.
    errors
        The :class:`ErrorModel` to start from (or to use, with ``error_model="fixed"``); None: its defaults.
    compare_free_hc
        Also fit the variant with one free h_c per indenter and compare (AIC/BIC).
    start
        A warm start θ = (α0, n, ln⟨k·w⟩): the only start of the varied components (None: the grid over n).
    max_nfev
        Cap on iterations (None: generous defaults); a fit stopped by it is reported as not converged.
    g, hertz_constant
        Gravity [m s^-2] and the 3.29 of Eqs 11, 17.

    Returns
    -------
    JointFit
        Non-convergence or a singular covariance do not raise: they are in ``success``, ``message``,
        ``warnings``; with ``alpha0_model="power"``, ``parameters`` also hold ``m`` and ``v_ref``.

    Raises
    ------
    ReboundError
        When nothing can be fitted (no talc rebound, no clean bounce, no measured h_c), or an option is invalid.
    """
    given = dict(locals())  # the first statement: exactly the keywords as given, for the refits below
    t_start = time.perf_counter()
    nu_t, nu_fit, e_mod, pois, kk = _checked_options(young_modulus, poisson, k, intervals, likelihood, nu, alpha0_model)
    refit_options = _refit_options(given)
    kind, hold, theta_bounds, settings, err, ms = _error_setup(
        campaign, errors, error_model, sigma_abs, sigma_rel, fix, bounds, max_nfev, e_mod, pois, g, hertz_constant
    )
    log, inv, pl, prob = _plan_problem(campaign, ms, hold)
    prob, sol, settings, theta_bounds, v_ref, err, ms = _minimum(
        campaign, ms, pl, prob, err, settings, theta_bounds, start, alpha0_model, g, max_nfev, log, nu_fit
    )
    t_fit = time.perf_counter() - t_start
    interval_options = IntervalOptions(intervals, bootstrap, seed, progress)
    unc, unidentified, t_int = _uncertainty_stage(
        prob, campaign, sol, pl, interval_options, log, theta_bounds, nu_fit, settings
    )
    at = _AtMinimum(campaign, inv, pl, prob, sol, unc, unidentified, theta_bounds, settings, err, v_ref, log)
    stats, indenters, residuals, without = _checks_at_minimum(at, nu_t, refit_options, screen_outliers)
    free, t_free = _free_hc_stage(at, stats, ms, compare_free_hc, alpha0_model)
    timing = {"fit": t_fit, "intervals": t_int, "free_hc": t_free, "total": time.perf_counter() - t_start}
    fit = _joint_fit_of(
        at, stats, indenters, residuals, free, without, e_mod, pois, kk, intervals, likelihood, nu_fit, timing
    )
    null_options = _null_options(given, e_mod, pois, kk, kind)
    fit = with_adhesion_verdict(fit, campaign, inv, pl, null_options, level=adhesion_level, unidentified=unidentified)
    if alpha0_model == "constant" and any(w.code == "alpha0_rate_dependent" for w in fit.warnings):
        options = {**refit_options, "intervals": intervals, "likelihood": likelihood, "nu": nu_t}
        fit = rate_dependent_verdict(fit, campaign, options, adhesion_level)
    fit.timing_s["total"] = time.perf_counter() - t_start
    return fit


#: Rebound heights below which the outlier screen is not run (a t fit of fewer cannot tell a tail).
OUTLIER_MIN_REBOUNDS = 10
#: ν of the outlier screen's Student-t fit: heavier-tailed than the fit's default 4, so that a group of
#: agreeing bad readings (real-like case 3: 3 of 15) cannot widen σ enough to hide itself (at ν = 4 it
#: held σ_abs at 18 mm and only one of the three rows crossed the threshold; at ν = 2, 10 mm and all three).
SCREEN_NU = 2.0
#: Bounds of σ_abs [m] and σ_rel [1] in the screen's t fit (:func:`fit_student_t`'s default).
SIGMA_BOUNDS = (SIGMA_ABS_BOUNDS, SIGMA_REL_BOUNDS)
#: Convergence tolerance of the screen's t fit (residuals to ~1e-3 σ are all a threshold test needs).
SCREEN_TOL = 1e-3


def st_free(sol: Solution) -> tuple[bool, bool]:
    """Which of σ_abs, σ_rel the outlier screen's t fit estimates (those the fit could estimate)."""
    ee = sol.errors
    if ee is None:
        return (False, False)
    free = ee.kind == "estimated" or any(ee.at_floor)
    return (free, free)


def _screen_threshold(n: int, dof: np.ndarray) -> np.ndarray:
    """|r| above which a residual is flagged: Šidák over ``n`` tests at :data:`OUTLIER_LEVEL`, Student's t(dof).

    ``dof`` [1]: each residual's degrees of freedom (:func:`_screen_dof`; inf where σ is not estimated).
    """
    from scipy.special import ndtri, stdtrit

    alpha = -math.expm1(math.log1p(-OUTLIER_LEVEL) / max(n, 1))
    dof = np.asarray(dof, dtype=float)
    t = -stdtrit(np.where(np.isfinite(dof), np.maximum(dof, 1.0), 1.0), alpha / 2.0)
    return np.where(np.isfinite(dof), t, -ndtri(alpha / 2.0))


def t_scale_efficiency(nu: float) -> float:
    """Return the degrees of freedom per reading [1] of the Student-t(ν) scale fitted to N(0, 1) data (0.70 at ν = 2).

    The sandwich variance of ln σ̂² of the t(ν) maximum likelihood on Gaussian data is (B/A²)/N, B = E[g²]
    and A = E[∂g/∂ln σ²] with g = 1 − (ν+1) u/(ν+u), u = z²/s², s = :func:`gaussian_scale_ratio`; a σ̂²
    with k dof has variance 2/k, so the t scale of N readings is worth 2A²/B · N dof (1 for ν → ∞).
    """
    z, wq = np.polynomial.hermite_e.hermegauss(120)
    wq = wq / wq.sum()
    u = z * z / gaussian_scale_ratio(nu) ** 2
    g = 1.0 - (nu + 1.0) * u / (nu + u)
    a = float(np.sum(wq * (nu + 1.0) * nu * u / (nu + u) ** 2))
    return 2.0 * a * a / float(np.sum(wq * g * g))


def _screen_estimated(st: StudentT, free: tuple[bool, bool]) -> list[bool]:
    """Which of σ_abs, σ_rel the screen's t fit estimated: free in it and not at a bound (held there)."""
    sig = (st.errors.rebound_abs, st.errors.rebound_rel)
    return [f and lo * (1 + 1e-6) < s < hi * (1 - 1e-6) for f, s, (lo, hi) in zip(free, sig, SIGMA_BOUNDS, strict=True)]


def _screen_dof(prob: Problem, st: StudentT, free: tuple[bool, bool], p: int) -> np.ndarray:
    """Return each rebound's degrees of freedom [1] for the screen: its σ̂'s, from the t fit's scale leverage.

    σ_i² = σ_abs² + (σ_rel·h'_i)² + sd_i² (the error model); d_i = ∂ln σ_i²/∂(ln σ_abs, ln σ_rel)
    over the estimated σ, and the leverage ``h_i = d_iᵀ (Σ d dᵀ)⁻¹ d_i`` (Σ h_i = number of σ estimated)
    says how many readings inform σ_i: var(ln σ̂_i²) ≈ 2 h_i / (k_ν (N − p)/N), so the residual's dof is
    k_ν (N − p)/(N h_i) with k_ν = :func:`t_scale_efficiency`.  A low reading, whose σ is the σ_abs that
    the few low readings estimate, gets fewer dof than a high one (simulated paper scene: ~30 against
    ~140 of 205).  inf everywhere when the t fit held σ.
    """
    n = n_rebounds(prob)
    sig = (st.errors.rebound_abs, st.errors.rebound_rel)
    inside = _screen_estimated(st, free)
    if not any(inside):
        return np.full(n, np.inf)
    _, m = _rebound_parts(st.plain, st.theta)
    a2, r2m2 = sig[0] ** 2, (sig[1] * m) ** 2
    s2 = a2 + r2m2 + prob.rebound_known()
    d = np.stack([2.0 * a2 / s2 * np.ones(n), 2.0 * r2m2 / s2], axis=1)[:, list(np.flatnonzero(inside))]
    lev = np.einsum("ij,jk,ik->i", d, np.linalg.pinv(d.T @ d), d)
    return t_scale_efficiency(SCREEN_NU) * max(n - p, 1) / (n * np.maximum(lev, 1e-12))


def _screen_test(
    st: StudentT, theta: np.ndarray, free: tuple[bool, bool], p: int, nu: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, Outliers]:
    """Return the screen's r [1], the tested rows, their thresholds [1] and the test of them (:func:`outliers`)."""
    from reboundfit.fitting.checks import outliers

    # r = e/σ_t times the t scale of N(0, 1) data where the t fit estimated σ (e/σ as it is where σ is held).
    z = rebound_z(st.plain, theta) * (gaussian_scale_ratio(nu) if any(_screen_estimated(st, free)) else 1.0)
    # A clean bounce from below the fitted h_c (the model h' < 0 there) is stuck_and_bounced's finding: its
    # residual measures the drop-to-drop scatter of h_c (Eq 17), not a reading, and is not tested here.
    _, clean = st.plain.model_rebounds(theta)
    idx = np.flatnonzero(np.concatenate([np.ones(len(st.plain.talc_h), dtype=bool), clean > 0]))
    # Each residual's σ is estimated from the residuals: Student's t with that σ̂'s dof (_screen_dof), not
    # N(0, 1).  outliers() applies its own N(0, 1) threshold, so the residuals it sees are scaled by the ratio.
    thr = _screen_threshold(idx.size, _screen_dof(st.plain, st, free, p)[idx])
    thr_normal = outliers(np.zeros(idx.size), nu, OUTLIER_LEVEL).threshold
    return z, idx, thr, outliers(z[idx] * (thr_normal / thr), nu, OUTLIER_LEVEL)


def _refit_without(
    campaign: Campaign, mask: np.ndarray, refit_options: dict[str, Any]
) -> tuple[JointFit | None, dict[str, dict[str, float | None]], str]:
    """Return the Gaussian fit of the drops not in ``mask``, its α0, n, ⟨k·w⟩ (± stderr), and a note on it."""
    d = campaign.drops
    sub = Campaign(d.select(~mask), campaign.critical, campaign.indenters)
    try:
        refit = fit_joint(
            sub,
            **refit_options,
            likelihood="gaussian",
            screen_outliers=False,
            compare_free_hc=False,
            intervals="covariance",
        )
    except ReboundError as exc:
        return None, {}, f"the fit without them could not run ({exc})"
    params: dict[str, dict[str, float | None]] = {}
    for nm in refit.parameters:
        if nm in ("w", "beta", "psi"):
            continue
        params[nm] = {"value": refit.parameters[nm].value, "stderr": refit.parameters[nm].stderr}
    shown_p = ", ".join(
        f"{nm} = {p['value']:.4g} ± {p['stderr']:.2g}" if p["stderr"] is not None else f"{nm} = {p['value']:.4g}"
        for nm, p in params.items()
        if p["value"] is not None
    )
    return refit, params, f"without them (Gaussian fit of the other rows): {shown_p or 'nothing could be fitted'}"


def _screen_outliers(
    campaign: Campaign,
    prob: Problem,
    sol: Solution,
    theta: np.ndarray,
    vary: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    nu: float,
    log: DiagnosticLog,
    refit_options: dict[str, Any],
) -> dict[str, Any] | None:
    """Flag outlying rebounds (``outlier``, naming file and row) and refit without them.

    The test residuals are those of a Student-t fit with ν = :data:`SCREEN_NU` (the main fit when it is
    one with that ν, else one run from the main minimum; ``nu`` is the main fit's), r = e/σ_t times
    :func:`gaussian_scale_ratio` (the t scale of N(0, 1) data) where that fit estimated σ; a Gaussian
    fit's own residuals would not do, as the outliers inflate its σ and hide themselves.  A row is
    flagged beyond the Šidák threshold of a 1 % family-wise level over the tested rows, taken from
    Student's t with the dof of that row's σ̂ (:func:`_screen_dof`: a low rebound's σ is the σ_abs of the
    few low readings).  Clean bounces from below the fitted h_c are not tested (stuck_and_bounced's).
    Measured (``benchmarks/outlier_probe.py``, 400 seeds each, load 3-4.5): 6 of 400 correct-model
    paper-rubber controls flagged (1.5 %; 5 of 200 with N − p dof for every row), 5 of 400 null
    variants of real-like case 4 (1.25 %; 9 of 200), 7 of 400 simulated paper scenes (1.75 %; 13 of
    200), 2 of 200 coverage ``3x5`` campaigns (5 of 200); ``benchmarks/robust.py --part 3`` (case 3's
    15 readings, 100 seeds): null flagged 1 (1), bad group named exactly in 81 (88) unrounded.
    Returns ``without_outliers``: the rows left out and the Gaussian fit of the rest (α0, n, ⟨k·w⟩ with
    stderr), or None when nothing is flagged.
    """
    if n_rebounds(prob) < OUTLIER_MIN_REBOUNDS or sol.errors is None:
        return None
    st = sol.student_t
    if st is not None and nu != SCREEN_NU:
        theta = st.theta
        st = None
    nu = SCREEN_NU
    if st is None:
        ee = sol.errors
        st = fit_student_t(
            prob,
            theta,
            vary,
            bounds[0],
            bounds[1],
            ee.errors,
            st_free(sol),
            nu,
            dof_factor=ee.dof_factor,
            tol=SCREEN_TOL,
        )
        theta = st.theta
    z, idx, thr, res = _screen_test(st, theta, st_free(sol), int(np.sum(vary)), nu)
    if not res.flags.any():
        return None
    flagged = idx[res.rows]
    d = campaign.drops
    drop_rows = st.plain.obs_src[flagged]  # talc and clean rebounds: residual i is observation i
    order = np.lexsort((d.row[drop_rows], d.source[drop_rows].astype(str)))
    drop_rows, zs = drop_rows[order], z[flagged][order]
    lo, hi = float(np.min(thr[res.rows])), float(np.max(thr[res.rows]))
    thr_shown = f"{lo:.2f}" if hi - lo < 0.005 else f"{lo:.2f}-{hi:.2f}"
    mask = np.zeros(len(d), dtype=bool)
    mask[drop_rows] = True
    rows = [
        {"source": str(d.source[i]), "row": int(d.row[i]), "normalized": float(zr)}
        for i, zr in zip(drop_rows, zs, strict=True)
    ]
    shown = "; ".join(f"{_where(d, i)} (r = {zr:+.1f})" for i, zr in zip(drop_rows[:10], zs[:10], strict=True))
    refit, params, note = _refit_without(campaign, mask, refit_options)
    main = "the Student-t fit down-weights them" if sol.student_t is not None else "the main (Gaussian) fit keeps them"
    log.add(
        "outlier",
        f"{len(rows)} rebound(s) beyond {thr_shown} sigma of the Student-t (nu = {nu:g}) fit: {shown}"
        f"{' ...' if len(rows) > 10 else ''} (a correct-model campaign of {idx.size} tested rebounds has one "
        f"this far with "
        f"probability {OUTLIER_LEVEL:.0%}); {main}; {note}",
    )
    return {
        "rows": rows,
        "threshold": float(np.min(thr[res.rows])),
        "nu": nu,
        "likelihood": "gaussian",
        "success": None if refit is None else bool(refit.success),
        "parameters": params,
        "error_model": None
        if refit is None
        else {
            "sigma_abs_m": refit.error_model.get("sigma_abs_m", {}).get("value"),
            "sigma_rel": refit.error_model.get("sigma_rel", {}).get("value"),
        },
    }


#: Models of α0 that :func:`fit_joint` accepts.
ALPHA0_MODELS = ("constant", "power")


def power_setup(
    campaign: Campaign,
    prob: Problem,
    theta0: np.ndarray,
    pl: Plan,
    bounds: tuple[np.ndarray, np.ndarray],
    g: float,
    log: DiagnosticLog,
) -> tuple[Problem, np.ndarray, tuple[np.ndarray, np.ndarray], float]:
    """Return the power-law α0(v) = α0 (v/v_ref)^m: its problem, starts (m = 0), bounds and v_ref [m s^-1].

    v_ref is the geometric mean impact speed sqrt(2 g h) of the talc drops that rebounded (of the clean
    bounces when there is no talc drop), so that α0 is the resilience at the middle of the talc data's
    speeds and its correlation with m is small.  The model (see README, "Rate-dependent α0"): on talc
    h' = α0(v) h; on the clean surface Eq 22 with α0(v), ``h' = α0(v) h − α0(v) h_c^(1−β) h^β``, and h_c
    from Eq 17 at α0(v_c), v_c = sqrt(2 g h_c) (:meth:`~reboundfit.fitting.likelihood.Problem.log_critical_heights`).
    m is fitted when the rebounds span at least three distinct drop heights, else held at 0 (and said).
    """
    d = campaign.drops
    reb = (d.rebound_height > 0) & ((d.surface == "talc") | (d.surface == "clean"))
    talc = reb & (d.surface == "talc")
    use = talc if talc.any() else reb
    h = d.drop_height[use]
    v_ref = float(np.exp(np.mean(0.5 * np.log(2.0 * g * h)))) if h.size else math.sqrt(2.0 * g)
    prob = replace(prob, power=True, speed_offset=0.5 * math.log(2.0 * g) - math.log(v_ref))
    distinct = len(np.unique(np.round(d.drop_height[reb], 6)))
    vary_m = bool(pl.vary[0]) and distinct >= 3
    pl.vary = np.append(pl.vary, vary_m)
    if not vary_m:
        pl.fixed["m"] = 0.0
        log.add(
            "underdetermined",
            f"m of alpha0(v) = alpha0 (v/v_ref)^m held at 0: the rebounds are at {distinct} distinct drop "
            "height(s), at least 3 are needed to fit a rate dependence",
        )
    theta0 = np.column_stack([theta0, np.zeros(len(theta0))])
    lo = np.append(bounds[0], M_BOUNDS[0])
    hi = np.append(bounds[1], M_BOUNDS[1])
    return prob, theta0, (lo, hi), v_ref


#: Parameters that ``fix`` and ``bounds`` name (θ in SI, σ_abs in mm, σ_rel as a fraction).
FIT_PARAMETERS = ("alpha0", "n", "kw", "sigma_abs", "sigma_rel")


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
    hold: dict[str, float] = {nm: float(fix[nm]) for nm in ("alpha0", "n", "kw") if nm in fix}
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
    if "sigma_abs" in fix:
        sigma_abs = float(fix["sigma_abs"])
    if "sigma_rel" in fix:
        sigma_rel = float(fix["sigma_rel"])
    sb = {}
    for nm, key, scale, default in (
        ("sigma_abs", "abs_bounds", 1.0, SIGMA_ABS_BOUNDS),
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


def hold_sigma(settings: ErrorSettings) -> bool:
    """Whether the caller holds σ_abs or σ_rel (then the replicates do not replace them)."""
    return settings.sigma_abs is not None or settings.sigma_rel is not None


def crit_dof(campaign: Campaign, settings: ErrorSettings) -> int:
    """Degrees of freedom of the repeats behind the critical σ (0 when assumed)."""
    if settings.kind != "estimate":
        return 0
    return critical_rel_from_repeats(campaign.critical.indenter, campaign.critical.critical_height)[1]


def _initial_errors(campaign: Campaign, errors: ErrorModel | None, settings: ErrorSettings) -> ErrorModel:
    """Return the error model the fit starts from.

    ``errors`` or the defaults, with held σ and, when estimating, the critical σ from repeats (the censoring scale
    follows it).
    """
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
    """Test of the model (``model_inadequate``, naming the test), and bounces above the talc line α0·h."""
    from scipy.special import stdtr

    if not estimated and stats.chi2_red is not None and stats.chi2_red > 3.0:
        log.add(
            "model_inadequate",
            f"chi2_red = {stats.chi2_red:.3g} > 3 under the fixed error model: the model or the error model does "
            "not describe the data (the stderr assume the error model is right)",
        )
    if a0 is not None:
        tr = residual_trend(prob, theta)
        if tr is not None and np.isfinite(tr[1]):
            p = 2.0 * float(stdtr(tr[2] - 2, -abs(tr[1])))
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


# ----------------------------------------------------------------------------- the adhesion verdict

#: p below which :func:`with_adhesion_verdict` declares adhesion.  1 % rather than 5 %: the χ̄² mixture
#: is anti-conservative when n is fitted (Davies' problem, see :func:`with_adhesion_verdict`), and a
#: false "adhesion" prints an h_c, ⟨k·w⟩ and n that the data do not hold, whereas a missed weak
#: adhesion still reports α0 and says "no evidence".  Measured by ``benchmarks/adhesion_verdict.py``
#: (200 seeds per no-adhesion shape entered as clean): false "adhesion" in 0/200 golf-on-marble, 1/200
#: marbles-on-paper and 2/200 steel-ball campaigns (p < 0.05 in 1-2.5 %: the mixture is, if anything,
#: conservative here); power (50 seeds, bounces only) 76 % when ball 3's h_c is 0.01 mm under drops of
#: 20 mm-1 m, 100 % from 0.1 mm; 64 % at h_c = 2 mm and 100 % at 10 mm for 0.8-1.1 m golf-ball drops.
ADHESION_P = 0.01


def neg2_loglik(prob: Problem, theta: np.ndarray, err: ErrorModel, settings: ErrorSettings, stats: Statistics) -> float:
    """−2 ln L at θ up to a constant: the rebound σ profiled at θ by maximum likelihood, the rest as fitted.

    The rebound blocks enter as ``Σ e²/σ² + ln σ²`` with σ² = σ_abs² + (σ_rel·h')², the σ that the
    error model estimates (:func:`~reboundfit.fitting.likelihood.ml_sigma` with c = 1, the ML and not the
    REML-like estimate, so that two models' values compare as likelihoods) and the held ones as held;
    the censoring and measured-h_c terms as in χ².  Both fits of a likelihood ratio use this function.
    """
    e, m = _rebound_parts(prob, theta)
    other = stats.chi2 - stats.chi2_blocks["talc"] - stats.chi2_blocks["clean"]
    if err.sigma_from == "observed":
        sig = np.concatenate([prob.talc_sig, prob.bounce_sig])
        return float(np.sum((e / sig) ** 2) + np.sum(np.log(sig * sig)) + other)
    x = (math.log(err.rebound_abs), math.log(err.rebound_rel))
    if settings.estimating and len(e):
        hold = (settings.sigma_abs is not None, settings.sigma_rel is not None)
        x = ml_sigma(e, m, x, hold, 1.0, (settings.abs_bounds, settings.rel_bounds), known=prob.rebound_known())
    s2 = math.exp(2 * x[0]) + math.exp(2 * x[1]) * m * m + prob.rebound_known()
    return float(np.sum(e * e / s2 + np.log(s2)) + other)


def null_campaign(campaign: Campaign) -> Campaign:
    """Return the campaign under the null model: every bouncing clean drop as a talc drop (h' = α0·h)."""
    from reboundfit.campaign.data import Drops

    d = campaign.drops
    surface = np.where(d.rebound_height > 0, "talc", d.surface).astype(object)
    return Campaign(
        Drops(d.indenter, surface, d.drop_height, d.rebound_height, d.row, d.source, d.rebound_sd, d.rebound_sd_column),
        campaign.critical,
        campaign.indenters,
    )


def _not_tested(reason: str, method: str = "none", verdict: str = "not_tested") -> AdhesionTest:
    return AdhesionTest(verdict, method, None, None, None, None, None, None, None, None, reason)


#: Warnings about the adhesive model's own fit, dropped with it when the data show no adhesion.
_ADHESIVE_MODEL_CODES = frozenset({"at_bound", "underdetermined", "fit_note", "fit_failed", "model_inadequate"})


def with_adhesion_verdict(
    fit: JointFit,
    campaign: Campaign,
    inv: Inventory,
    pl: Plan,
    null_options: dict[str, Any],
    level: float | None = None,
    unidentified: np.ndarray | None = None,
) -> JointFit:
    """Test the adhesive model against h' = α0·h and record the verdict; with no adhesion, report the null model.

    * Stuck clean drops or measured critical heights are direct evidence: the null model gives them zero
      likelihood (verdict ``adhesion``, method ``direct``, no test).
    * With clean bounces only, the null model h' = α0·h is fitted to every bounce, talc and clean, with
      the same error model (estimated σ re-estimated under it), and LR = 2(ln L_adhesive − ln L_null)
      (:func:`neg2_loglik`) is referred to the χ̄² mixture ``½χ²(df−1) + ½χ²(df)``
      (:func:`~reboundfit.fitting.checks.chibar_pvalue`, Self & Liang 1987): h_c → 0 (ln⟨k·w⟩ → −∞) is
      on the edge of the parameter space, so the naive χ²(df) p is too large.  df = 1 (⟨k·w⟩) plus 1
      when n is fitted.  Caveat (Davies 1977, 1987): under the null n is not identified (h' = α0·h
      whatever n), so the mixture is only approximate with n free; its false-alarm rate was measured
      on no-adhesion campaigns instead of trusted (``benchmarks/adhesion_verdict.py``).
    * p < ``level`` (default :data:`ADHESION_P`): verdict ``adhesion``, the fit unchanged.  Otherwise
      ``no_adhesion`` (code ``no_adhesion``): the reported numbers become those of the null fit (α0 with its
      stderr and interval, χ², the error model, the residuals), n, ⟨k·w⟩, w, β, ψ and every fitted h_c
      are None with the reason, the free-h_c variant is dropped and the rejected model's notes on n and
      ⟨k·w⟩ (values at their bounds) are left out.
    * ``not_tested``: no clean bounce (nothing to test), ⟨k·w⟩ held by the user, a fit that failed, or an
      adhesive fit whose α0 the data do not identify (``unidentified[0]``: a singular covariance away
      from the bounds, e.g. bounces at one height and no talc): a test without power would call that "no
      adhesion" and report the α0 of h' = α0·h, which assumes what it cannot test.
    """
    from reboundfit.fitting.checks import chibar_pvalue

    level = ADHESION_P if level is None else float(level)
    if not 0.0 < level < 1.0:
        raise ReboundError(f"adhesion_level must be between 0 and 1, got {level:g}")
    n_stuck, n_crit, n_bounce = sum(inv.n_stuck.values()), len(campaign.critical), sum(inv.n_bounce.values())
    if n_stuck or n_crit:
        what = " and ".join(
            x
            for x in (
                f"{n_stuck} stuck clean drop(s)" if n_stuck else "",
                f"{n_crit} measured critical height(s)" if n_crit else "",
            )
            if x
        )
        return replace(
            fit,
            adhesion=_not_tested(
                f"{what}: h' = α0·h never sticks, so they are direct evidence of adhesion (no test needed)",
                "direct",
                "adhesion",
            ),
        )
    if n_bounce == 0:
        return replace(fit, adhesion=_not_tested("no clean-surface drop bounced: the data say nothing of adhesion"))
    if "kw" in pl.held:
        return replace(fit, adhesion=_not_tested("⟨k·w⟩ held by the user: adhesion assumed, not tested"))
    if not fit.success or fit.neg2_loglik is None:
        return replace(fit, adhesion=_not_tested("the adhesive fit did not converge: adhesion was not tested"))
    if unidentified is not None and bool(unidentified[0]):
        return replace(
            fit,
            adhesion=_not_tested(
                "the data do not identify alpha0 of the adhesive model (singular covariance: bounces at too few "
                "heights), so they cannot tell adhesion from a lower alpha0: adhesion was not tested"
            ),
        )
    null = fit_joint(null_campaign(campaign), **null_options)
    null_name = "h' = α0·h"
    if not null.success or null.neg2_loglik is None:
        return replace(fit, adhesion=_not_tested("the null model h' = α0·h did not converge: adhesion was not tested"))
    if null_options.get("alpha0_model") == "power":
        null_name = "h' = α0(v)·h with α0(v) = α0 (v/v_ref)^m"
    lr = max(null.neg2_loglik - fit.neg2_loglik, 0.0)
    df = 1 + int(pl.vary_n)
    p = float(chibar_pvalue(lr, df))
    a0 = null.parameters["alpha0"]
    tested = "⟨k·w⟩ and n" if df == 2 else "⟨k·w⟩"
    stat = f"LR = {lr:.3g} for {tested}, χ̄² p = {p:.2g}"
    if p < level:
        reason = f"h_c = 0 rejected against {null_name} ({stat} < {level:g})"
        test = AdhesionTest(
            "adhesion", "chibar2", lr, df, p, level, fit.neg2_loglik, null.neg2_loglik, a0.value, a0.stderr, reason
        )
        return replace(fit, adhesion=test)
    hmin = float(np.min(campaign.drops.drop_height[(campaign.drops.surface == "clean")]))
    reason = (
        f"the clean bounces show no evidence of adhesion: h_c = 0 is not rejected against {null_name} "
        f"({stat} ≥ {level:g}); "
        f"h_c is indistinguishable from 0 below the lowest clean drop ({hmin * 1e3:.4g} mm)"
    )
    test = AdhesionTest(
        "no_adhesion", "chibar2", lr, df, p, level, fit.neg2_loglik, null.neg2_loglik, a0.value, a0.stderr, reason
    )
    return _no_adhesion_fit(fit, null, test, campaign)


def rate_dependent_verdict(
    fit: JointFit, campaign: Campaign, options: dict[str, Any], level: float | None = None
) -> JointFit:
    """Redo the adhesion test with α0(v) = α0 (v/v_ref)^m in both models.

    Called when ``alpha0_rate_dependent`` fired on a constant-α0 fit (issue 18 item 1: the null is "α0
    alone, or the rate-dependent α0").

    A resilience rising with impact speed lowers h'/h at the low drops as adhesion does: against the
    constant-α0 null, 35 of 40 non-adhesive steel campaigns with α0 rising 0.48 → 0.60 (2 cm-1 m) were
    declared adhesive, 0 of 100 with this (``benchmarks/adhesion_verdict.py``, ``steel rising``).
    Here the adhesive and the null model both get α0(v) (:func:`fit_joint` with
    ``alpha0_model="power"``, whose verdict uses the power-law null).  ``no_adhesion`` there: that fit
    is reported (α0, m and v_ref of the null, the rest null) with a ``fit_note``; ``adhesion``: the
    constant-α0 fit is kept, with the power test's verdict.  Only a χ̄² verdict is redone: direct
    evidence (stuck drops, measured h_c) and an untested verdict stay as they are.
    """
    if fit.adhesion is None or fit.adhesion.method != "chibar2":
        return fit
    powered = fit_joint(
        campaign, **{**options, "alpha0_model": "power", "compare_free_hc": False, "adhesion_level": level}
    )
    test = powered.adhesion
    if test is None or test.verdict == "not_tested":
        return fit
    note = Diagnostic(
        "fit_note",
        "alpha0_rate_dependent: adhesion tested with alpha0(v) = alpha0 (v/v_ref)^m in both models "
        f"({test.verdict}: {test.reason})",
    )
    if test.verdict == "no_adhesion":
        msg = "; the alpha0 model is alpha0(v) = alpha0 (v/v_ref)^m because alpha0_rate_dependent fired"
        return replace(powered, warnings=[*powered.warnings, note], message=powered.message + msg)
    return replace(fit, adhesion=test, warnings=[*fit.warnings, note])


def _no_adhesion_fit(fit: JointFit, null: JointFit, test: AdhesionTest, campaign: Campaign) -> JointFit:
    """Return the fit to report when the data do not support adhesion: the null model's numbers, adhesion null."""
    why = f"no_adhesion: {test.reason}"
    params = {
        nm: (
            null.parameters[nm]
            if nm == "alpha0"
            else JointParameter(None, None, None, None, fit.parameters[nm].unit, why)
        )
        for nm in REPORTED
    }
    for nm in ("m", "v_ref"):  # the power-law null α0(v) = α0 (v/v_ref)^m: its m and v_ref are reported
        if nm in null.parameters:
            params[nm] = null.parameters[nm]
    d = campaign.drops
    clean_keys = {(str(s), int(r)) for s, r, surf in zip(d.source, d.row, d.surface, strict=True) if surf == "clean"}
    res = null.residuals
    block = np.array(
        [
            "clean" if b == "talc" and (str(s), int(r)) in clean_keys else b
            for b, s, r in zip(res.block, res.source, res.row, strict=True)
        ],
        dtype=object,
    )
    residuals = Residuals(block, res.indenter, res.source, res.row, res.drop_height_m, res.value_m, res.normalized)
    blocks = {b: float(np.sum(np.square(res.normalized[block == b]))) for b in _BLOCKS}
    indenters = []
    for row in fit.indenters:
        nr = null.indenter(row.indenter)
        indenters.append(
            replace(
                row,
                critical_height_fitted_m=None,
                critical_height_fitted_stderr_m=None,
                critical_height_fitted_reason=why if row.n_clean or row.n_stuck else None,
                residual_rms=None if nr is None else nr.residual_rms,
            )
        )
    log = DiagnosticLog()
    # The data's notes stay (the reader's, the replicate, talc and outlier checks, indenters_suspect);
    # the rejected model's own (n, ⟨k·w⟩ at their bounds, its σ, its profiles, its adequacy) go.
    log.extend(w for w in fit.warnings if w.code not in _ADHESIVE_MODEL_CODES)
    null_is = (
        "α0 and m are those of h' = α0(v)·h, α0(v) = α0 (v/v_ref)^m,"
        if "m" in null.parameters
        else "α0 is that of h' = α0·h"
    )
    log.add(
        "no_adhesion",
        f"{test.reason}; h_c, ⟨k·w⟩, w, n, β, ψ and the Thornton–Ning figures are not reported, {null_is} "
        "fitted to every bounce",
    )
    for w in null.warnings:
        if w.code in ("fit_note", "at_bound", "fit_failed", "model_inadequate") or (
            w.code == "underdetermined" and not w.message.startswith("only alpha0")
        ):
            log.add(w.code, f"null model h' = α0·h: {w.message}")
    message = null.message.split("; only alpha0")[0]
    null_model = "h' = α0(v)·h" if "m" in null.parameters else "h' = α0·h"
    return replace(
        fit,
        success=null.success,
        message=f"no adhesion: {null_model} reported ({message}); the adhesive model (Eq 22) was fitted and not "
        "supported by the data",
        fitted=list(null.fitted),
        fixed=dict(null.fixed),
        parameters=params,
        covariance=null.covariance,
        correlation=null.correlation,
        chi2=null.chi2,
        chi2_red=null.chi2_red,
        chi2_gaussian=null.chi2_gaussian,
        chi2_blocks=blocks,
        ndata=null.ndata,
        nvarys=null.nvarys,
        aic=null.aic,
        bic=null.bic,
        indenters=indenters,
        residuals=residuals,
        free_hc=None,
        warnings=list(log),
        error_model=dict(null.error_model),
        bootstrap=null.bootstrap,
        timing_s={**fit.timing_s, "null_model": null.timing_s.get("total", 0.0)},
        adhesion=test,
        neg2_loglik=null.neg2_loglik,
        problem=null.problem,
        theta=null.theta,
        vary=null.vary,
        theta_bounds=null.theta_bounds,
    )
