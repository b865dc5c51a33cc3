"""Fitting α0, n and ⟨k·w⟩ with the time-resolved dynamics instead of the closed form.

The closed-form joint fit (:mod:`reboundfit.fitting.likelihood`) predicts each indenter's h_c
from Eq 17 (the crack speed replaced by ⟨V⟩ = a_max/τ) and h'(h) from Eq 22.  Here both come from
the contact dynamics of :mod:`reboundfit.simulation.dynamics` (the ``bulk_loss`` + ``adhesion``
effects, the batch integrator ``method="auto"``):

* the model h' of every talc drop and clean bounce is the simulated rebound height (a bounce that
  the dynamics say sticks has h' = 0);
* each indenter's h_c is the dynamics' own critical height, found by the lockstep search
  :func:`~reboundfit.simulation.dynamics.critical_heights_and_rebounds` (all indenters together,
  warm-started from the previous evaluation's values moved as Eq 17's h_c moves), the rebounds
  simulated in its first round, all through :func:`reboundfit.simulation.kernel.outcomes` (numba's
  compiled receding contact when it is installed, the numpy batch integrator otherwise).

The residuals are those of the closed-form likelihood, block for block (talc, clean, the probit
censoring ``sqrt(−2 ln Φ(·/s))`` of bounces and of stuck drops, measured critical heights), with
the same σ: the weights are those of the closed-form problem reweighted at the closed-form joint
fit's optimum and then frozen, so the two models' χ² (= −2 ln L + const) and AIC = χ² + 2k, BIC =
χ² + k ln N (k = 3) are comparable term by term.  ``scipy.optimize.least_squares`` minimises χ² over
θ = (α0, n, ln⟨k·w⟩) with forward finite differences, the three points of a Jacobian simulated
together (``least_squares(workers=...)``: one lockstep search for all of them); the standard errors
are from ``(JᵀJ)^(-1)`` at the optimum (σ known, no χ² rescaling, as the closed-form fit).

Bulk-loss convention of the dynamics: loading with ``K/√α0``, unloading with ``√α0·K`` (the
switch at maximum compression, :func:`reboundfit.simulation.effects.bulk_loss_moduli`), so that
talc gives h'/h = α0 exactly at every height.

A rate-dependent bulk loss fitted to talc drops: the viscoelastic A against a constant α0.

The paper takes the talc resilience h'/h = α0 as one constant.  A viscoelastic sphere
(Brilliantov et al. 1996; Kuwabara & Kono 1987) has instead a restitution that falls with the
impact speed, with one material constant, the dissipative constant A [s].  On talc (no adhesion)
a drop from h rebounds to

    ``h' = α0(h) h``,   ``α0(h) = e(x²)²``,   ``x² = β v^(1/5)``,   ``v = √(2gh)``,
    ``β = (3/2) A ((4/3)E*√R/M)^(2/5)``.

The fit uses the *exact* e(x²): the reduced equation of motion integrated once on a grid of x²
and splined (:func:`reboundfit.equations.viscoelastic.restitution_reduced`, within 1e-6 of the
direct integration), the physics of ``rebound simulate``'s ``viscoelastic_loss``.  The [1/4] Padé
approximant of Müller & Pöschel (2011) (``restitution_pade``) is not used here: it is up to 0.1 %
off in e² at these speeds, which biased A by ~0.5 %, several standard errors of a 27-drop campaign.

:func:`fit_bulk_loss` fits A to the talc drops of every indenter at once, and fits the constant-α0
model to the same drops with the same likelihood, so that AIC/BIC compare them.

Error model (both fits): ``σ(h')² = σ_abs² + (σ_rel h')²`` with h' the *model's* rebound height
(as the joint fit's default ``sigma_from="model"``), σ_abs and σ_rel both estimated by maximum
likelihood jointly with the model parameter: the Gaussian negative log-likelihood in
(θ, ln σ_abs, ln σ_rel) is minimised by Fisher scoring (Newton steps on the expected information,
with step halving) within bounds
σ_abs >= resolution/√12 (1 µm when the resolution is unknown), 1e-6 <= σ_rel <= 1, which keep
either σ from degenerating to 0.  Each model has k = 3 estimated parameters in
AIC = 2k − 2 ln L and BIC = k ln N − 2 ln L.  The stderr of A (and α0) is from the inverse of the
expected Fisher information of all three parameters, ``Σ ∂μ∂μᵀ/V + ½ ∂V∂Vᵀ/V²`` (V = σ², which
depends on the model h' and so on A); a σ held at its bound leaves the matrix.  As in least
squares, the variance is scaled by N/(N − k) (the ML σ² divide by N) and the 95 % interval uses
Student's t with N − k degrees of freedom: without these the interval covered the truth in 87 of
100 simulated 27-drop campaigns (benchmarks/bulk_loss_round_trip.py).  A is fitted in ln A, its
95 % interval is ``A exp(±t se(ln A))``, α0's is ``α0 ± t se``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.campaign.data import Campaign
from reboundfit.diagnostics import DomainError
from reboundfit.equations import viscoelastic
from reboundfit.equations.contact import elastic_constant as elastic_constant_of
from reboundfit.equations.peers import reduced_modulus as reduced_modulus_of
from reboundfit.fitting.likelihood import ErrorModel, Problem, build_problem
from reboundfit.simulation import dynamics, kernel
from reboundfit.units import STANDARD_GRAVITY

#: Bounds of σ_rel in its ML search [1].
_SIGMA_REL_MIN, _SIGMA_REL_MAX = 1e-6, 1.0
#: Floor of σ_abs when the reading resolution is not known [m].
_SIGMA_ABS_FLOOR = 1e-6


@dataclass(frozen=True)
class ModelFit:
    """One model fitted to the talc drops.

    Attributes
    ----------
    name
        ``"viscoelastic"`` or ``"constant"``.
    value, stderr, ci_low, ci_high
        A [s] or α0 [1], its standard error and 95 % interval.
    sigma_rel
        ML estimate of σ_rel [1].
    log_likelihood, aic, bic
        ln L at the optimum and the criteria (k = 3: the parameter, σ_abs, σ_rel).
    sigma_abs
        ML estimate of σ_abs [m].
    sigma_abs_at_floor, sigma_rel_at_floor
        True when σ_abs (σ_rel) sits at its floor (the data carry no measurable absolute
        (relative) noise under this model).
    parameter_at_bound
        True when A (α0) sits at its search bound (its interval is then not a likelihood interval).
    """

    name: str
    value: float
    stderr: float
    ci_low: float
    ci_high: float
    sigma_rel: float
    log_likelihood: float
    aic: float
    bic: float
    sigma_abs: float = math.nan
    sigma_abs_at_floor: bool = False
    parameter_at_bound: bool = False
    sigma_rel_at_floor: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (SI)."""
        return {
            "value": self.value,
            "stderr": self.stderr,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "unit": "s" if self.name == "viscoelastic" else "1",
            "sigma_abs_m": self.sigma_abs,
            "sigma_rel": self.sigma_rel,
            "sigma_abs_at_floor": self.sigma_abs_at_floor,
            "sigma_rel_at_floor": self.sigma_rel_at_floor,
            "parameter_at_bound": self.parameter_at_bound,
            "log_likelihood": self.log_likelihood,
            "aic": self.aic,
            "bic": self.bic,
        }


@dataclass(frozen=True)
class BulkLossFit:
    """The viscoelastic and the constant-α0 bulk loss fitted to the same talc drops (SI).

    Attributes
    ----------
    viscoelastic, constant
        The two fits (A [s] and α0 [1]), each with its own ML σ_abs and σ_rel.
    sigma_abs_floor
        Lower bound of σ_abs in both fits [m].
    n_drops
        Talc drops fitted.
    heights
        Per (indenter, drop height): ``{"indenter", "drop_height_m", "alpha0_viscoelastic",
        "alpha0_observed_mean", "n"}``, α0(h) = e(√(2gh))² of the fitted A.
    reduced_modulus
        E* = E/(1−ν²) used [Pa].
    """

    viscoelastic: ModelFit
    constant: ModelFit
    sigma_abs_floor: float
    n_drops: int
    heights: list[dict[str, Any]] = field(default_factory=list)
    reduced_modulus: float = math.nan
    #: Talc drops with a known reading sd (``reading_sd``), added as + sd² to σ² (0: none).
    n_known: int = 0

    @property
    def delta_aic(self) -> float:
        """AIC(viscoelastic) − AIC(constant): negative favours the rate-dependent loss."""
        return self.viscoelastic.aic - self.constant.aic

    @property
    def delta_bic(self) -> float:
        """BIC(viscoelastic) − BIC(constant)."""
        return self.viscoelastic.bic - self.constant.bic

    @property
    def verdict(self) -> str:
        """A sentence on the comparison (|ΔAIC| < 2: no preference)."""
        d = self.delta_aic
        if abs(d) < 2:
            return "the talc data do not tell the two bulk-loss models apart (|ΔAIC| < 2)"
        better = "viscoelastic (rate-dependent)" if d < 0 else "constant α0"
        return f"the talc data favour the {better} bulk loss (ΔAIC = {d:.3g})"

    def to_dict(self) -> dict[str, Any]:
        """Return the ``"bulk_loss"`` object of report.json (SI)."""
        return {
            "model": "viscoelastic",
            "restitution": (
                "exact viscoelastic Hertz e(x^2), x^2 = beta v^(1/5), integrated and splined "
                "(within 1e-6); alpha0(h) = e(sqrt(2 g h))^2"
            ),
            "error_model": (
                "sigma^2 = sigma_abs^2 + (sigma_rel h'_model)^2"
                + (f" + sd^2 (known, {self.n_known} drops)" if self.n_known else "")
                + ", sigma_abs and sigma_rel by ML per model (k = 3), stderr from the full Fisher information"
            ),
            "dissipative_constant": self.viscoelastic.to_dict(),
            "constant_alpha0": self.constant.to_dict(),
            "sigma_abs_floor_m": self.sigma_abs_floor,
            "reduced_modulus_Pa": self.reduced_modulus,
            "n_drops": self.n_drops,
            "delta_aic": self.delta_aic,
            "delta_bic": self.delta_bic,
            "verdict": self.verdict,
            "alpha0_by_height": self.heights,
            "clean_surface_alpha0": (
                "the clean-surface analyses (procedure A, joint fit B) keep one constant alpha0; "
                "alpha0(h) is not put into Eq 22"
            ),
        }


def _x2_per_a(h: ArrayLike, r: ArrayLike, m: ArrayLike, es: float, g: float) -> v.FloatArray:
    """``x²/A = (β/A) v^(1/5)`` of each drop [s^-1], ``v = √(2gh)``: x² is linear in A."""
    return np.asarray(viscoelastic.beta(1.0, r, m, es), dtype=float) * np.sqrt(2.0 * g * np.asarray(h)) ** 0.2


def talc_alpha0(
    drop_height: ArrayLike,
    dissipative_constant: float,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: float,
    g: float = STANDARD_GRAVITY,
) -> v.FloatArray:
    """α0(h) = e(√(2gh))² of a viscoelastic sphere on talc [1], e the exact restitution.

    e is :func:`reboundfit.equations.viscoelastic.restitution_exact` (the integrated equation of
    motion, interpolated on its master curve e(x²)), the physics that ``rebound simulate``'s
    ``viscoelastic_loss`` integrates; not the Padé approximant, which is up to 0.1 % off in e² here.

    Parameters
    ----------
    drop_height
        h [m], > 0.
    dissipative_constant
        A [s], >= 0.
    radius, mass
        R [m] and M [kg] of the indenter (broadcast with h).
    reduced_modulus
        E* = E/(1−ν²) [Pa].
    g
        Gravity [m s^-2].
    """
    h = v.positive("drop_height", drop_height)
    b = viscoelastic.beta(dissipative_constant, radius, mass, reduced_modulus)
    e = viscoelastic.restitution_exact(np.sqrt(2.0 * g * h), b)
    return np.asarray(e, dtype=float) ** 2


def _t975(dof: int) -> float:
    """Two-sided 95 % quantile of Student's t [1]."""
    from scipy.special import stdtrit

    return float(stdtrit(dof, 0.975))


def _log_likelihood(resid: np.ndarray, var: np.ndarray) -> float:
    return float(-0.5 * np.sum(resid**2 / var + np.log(2.0 * np.pi * var)))


def _fit_one(
    name: str,
    predict: Callable[[float], tuple[np.ndarray, np.ndarray]],
    x0: float,
    bounds: tuple[float, float],
    hp: np.ndarray,
    sigma_abs_floor: float,
    log_param: bool,
    known: np.ndarray | float = 0.0,
) -> ModelFit:
    """ML fit of (θ, ln σ_abs, ln σ_rel); ``predict(θ)`` gives the model h' and ∂h'/∂θ [m].

    ``known``: each h''s known reading variance sd² [m²], added to σ_abs² + (σ_rel·h')² (fixed).
    """
    mu0, _ = predict(x0)
    rms = float(np.sqrt(np.mean((hp - mu0) ** 2)))
    lo_sa, hi_sa = math.log(sigma_abs_floor), math.log(max(float(np.max(hp)), 10.0 * sigma_abs_floor))
    lo = np.array([bounds[0], lo_sa, math.log(_SIGMA_REL_MIN)])
    hi = np.array([bounds[1], hi_sa, math.log(_SIGMA_REL_MAX)])

    def evaluate(p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """nll, its gradient, the expected Fisher information, V and μ at p = (θ, ln σ_abs, ln σ_rel)."""
        mu, dmu = predict(float(p[0]))
        sa2, sr2 = math.exp(2.0 * p[1]), math.exp(2.0 * p[2])
        var = sa2 + sr2 * mu * mu + known
        r = hp - mu
        zero = np.zeros_like(mu)
        dm = np.stack([dmu, zero, zero])  # ∂μ/∂p
        dv = np.stack([2.0 * sr2 * mu * dmu, zero + 2.0 * sa2, 2.0 * sr2 * mu * mu])  # ∂V/∂p
        grad = dm @ (-r / var) + dv @ (0.5 * (1.0 / var - r * r / var**2))
        # expected Fisher information: Σ ∂μ∂μᵀ/V + ½ ∂V∂Vᵀ/V²
        info = (dm / var) @ dm.T + 0.5 * (dv / var**2) @ dv.T
        return 0.5 * float(np.sum(r * r / var + np.log(var))), grad, info, var, mu

    def scoring(p: np.ndarray) -> tuple[float, np.ndarray]:
        """Fisher scoring with step halving inside the box [lo, hi] (3 parameters: no BLAS-threaded optimiser)."""
        f, g, info, _, _ = evaluate(p)
        for _ in range(500):
            # a parameter at a bound whose gradient pushes it outward stays there
            free = ~(((p <= lo) & (g > 0)) | ((p >= hi) & (g < 0)))
            step = np.zeros(3)
            step[free] = -np.linalg.lstsq(info[np.ix_(free, free)], g[free], rcond=None)[0]
            t = 1.0
            while t > 1e-12:
                q = np.clip(p + t * step, lo, hi)
                fq, gq, iq, _, _ = evaluate(q)
                if fq <= f:
                    break
                t *= 0.5
            else:
                return f, p
            done = f - fq < 1e-13 * (1.0 + abs(f)) and float(np.max(np.abs(q - p))) < 1e-10
            p, f, g, info = q, fq, gq, iq
            if done:
                break
        return f, p

    # two starts for the split of the noise between σ_abs and σ_rel (all-absolute, all-relative)
    starts = ((rms, 1e-3), (sigma_abs_floor * 10.0, rms / max(float(np.mean(np.abs(mu0))), 1e-300)))
    fits = [scoring(np.clip([x0, math.log(max(sa, 1e-300)), math.log(max(sr, 1e-300))], lo, hi)) for sa, sr in starts]
    best = min(fits, key=lambda fp: fp[0])[1]
    theta, ln_sa, ln_sr = (float(x) for x in best)
    _, _, info, var, mu = evaluate(best)
    # a σ parameter held at its lower bound is not estimated there: it leaves the covariance
    free = [0] + [i for i in (1, 2) if best[i] > lo[i] + 1e-6]
    try:
        cov = np.linalg.inv(info[np.ix_(free, free)])
    except np.linalg.LinAlgError:  # a singular information: the data do not determine the parameter
        cov = np.full((len(free), len(free)), math.inf)
    n, k = hp.size, 3
    # small-sample corrections of an interval on estimated σ's, as in least squares: the ML
    # variances divide by N, not N − k, and the quantile is Student's t with N − k dof
    se = math.sqrt(cov[0, 0] * n / (n - k)) if cov[0, 0] > 0 else math.inf
    z = _t975(n - k)
    ll = _log_likelihood(hp - mu, var)
    if log_param:
        value = math.exp(theta)
        stderr, ci_lo, ci_hi = value * se, value * math.exp(-z * se), value * math.exp(z * se)
    else:
        value, stderr, ci_lo, ci_hi = theta, se, theta - z * se, theta + z * se
    at_bound = not (bounds[0] + 1e-9 < theta < bounds[1] - 1e-9)
    return ModelFit(
        name,
        value,
        stderr,
        ci_lo,
        ci_hi,
        math.exp(ln_sr),
        log_likelihood=ll,
        aic=2 * k - 2 * ll,
        bic=k * math.log(n) - 2 * ll,
        sigma_abs=math.exp(ln_sa),
        sigma_abs_at_floor=ln_sa <= lo_sa + 1e-6,
        sigma_rel_at_floor=ln_sr <= math.log(_SIGMA_REL_MIN) + 1e-6,
        parameter_at_bound=at_bound,
    )


def fit_bulk_loss(
    drop_height: ArrayLike,
    rebound_height: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    *,
    young_modulus: float,
    poisson: float,
    resolution: float | None = None,
    indenter: ArrayLike | None = None,
    g: float = STANDARD_GRAVITY,
    reading_sd: ArrayLike | None = None,
) -> BulkLossFit:
    """Fit the viscoelastic A [s] and, for comparison, a constant α0 to talc drops (module docstring).

    Parameters
    ----------
    drop_height, rebound_height
        h and h' of each talc drop [m] (h > 0, h' >= 0).
    radius, mass
        R [m] and M [kg] of each drop's indenter.
    young_modulus, poisson
        E [Pa] and ν of the rubber (E* = E/(1−ν²)).
    resolution
        Reading resolution of h' [m], > 0, if known: σ_abs is kept >= resolution/√12 (the
        rounding's own σ).  ``None``: σ_abs >= 1 µm.
    indenter
        Names of the drops' indenters (for the α0(h) table); default one group.
    g
        Gravity [m s^-2].
    reading_sd
        Known reading error of each h' [m] (the ``rebound_height_sd`` column; NaN: none), added in
        quadrature to the fitted σ_abs, σ_rel; ``None``: none.

    Raises
    ------
    DomainError
        With fewer than 5 talc drops (three parameters and σ's split need more), or fewer than
        2 distinct impact speeds (A and α0 are then the same thing).
    """
    h = np.atleast_1d(np.asarray(v.positive("drop_height", drop_height), dtype=float))
    hp = np.atleast_1d(np.asarray(v.non_negative("rebound_height", rebound_height), dtype=float))
    r = np.broadcast_to(np.asarray(v.positive("radius", radius), dtype=float), h.shape)
    m = np.broadcast_to(np.asarray(v.positive("mass", mass), dtype=float), h.shape)
    floor = _SIGMA_ABS_FLOOR if resolution is None else float(v.positive("resolution", resolution)) / math.sqrt(12.0)
    if h.size < 5:
        raise DomainError("drop_height", f"the bulk-loss fit needs >= 5 talc drops, got {h.size}")
    if np.unique(np.round(np.sqrt(2 * g * h) * (r**0.1) * m ** (-0.4), 12)).size < 2:
        raise DomainError("drop_height", "the bulk-loss fit needs talc drops at >= 2 distinct impact speeds")
    es = float(reduced_modulus_of(young_modulus, poisson))
    names = np.broadcast_to(np.asarray(["all"] if indenter is None else indenter, dtype=object), h.shape)
    known: np.ndarray | float = 0.0
    n_known = 0
    if reading_sd is not None:
        sd = np.broadcast_to(np.asarray(reading_sd, dtype=float), h.shape)
        known = np.where(np.isnan(sd), 0.0, sd) ** 2
        n_known = int(np.sum(~np.isnan(sd)))

    ratio = float(np.sum(hp * h) / np.sum(h * h))
    constant = _fit_one("constant", lambda a0: (a0 * h, h), ratio, (1e-9, 10.0), hp, floor, False, known)

    c = _x2_per_a(h, r, m, es, g)  # x² = A c

    def visc(ln_a: float) -> tuple[np.ndarray, np.ndarray]:
        x2 = math.exp(ln_a) * c
        e = np.asarray(viscoelastic.restitution_reduced(x2), dtype=float)
        de = np.asarray(viscoelastic.restitution_reduced_slope(x2), dtype=float)  # de/d ln x² = de/d ln A
        return e * e * h, 2.0 * e * de * h

    # ln A keeps every drop on the tabulated curve (e >= 0.025) and above e = 1 − 1e-7
    bounds = (math.log(1e-7 / float(c.max())), math.log(viscoelastic.MASTER_X2_RANGE[1] / float(c.max())))
    ln_a0 = _start_ln_a(h, c, min(max(ratio, 0.01), 0.9999))
    vfit = _fit_one("viscoelastic", visc, ln_a0, bounds, hp, floor, True, known)

    rows = []
    for name in dict.fromkeys(names.tolist()):
        sel = names == name
        for hh in np.unique(h[sel]):
            s2 = sel & (h == hh)
            rows.append(
                {
                    "indenter": str(name),
                    "drop_height_m": float(hh),
                    "alpha0_viscoelastic": float(talc_alpha0(hh, vfit.value, r[s2][0], m[s2][0], es, g)),
                    "alpha0_observed_mean": float(np.mean(hp[s2] / h[s2])),
                    "n": int(s2.sum()),
                }
            )
    return BulkLossFit(vfit, constant, floor, int(h.size), rows, es, n_known)


def _start_ln_a(h: np.ndarray, c: np.ndarray, target: float) -> float:
    """Ln A making α0 = e² at the median drop equal to ``target`` (bisection in ln x² on the table)."""
    i = int(np.argsort(h)[h.size // 2])
    lo, hi = (math.log(x) for x in viscoelastic.MASTER_X2_RANGE)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(viscoelastic.restitution_reduced(math.exp(mid))) ** 2 > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi) - math.log(float(c[i]))


#: Names of θ, in order.
PARAMETER_NAMES: tuple[str, ...] = ("alpha0", "n", "kw")
_LOWER = np.array([0.02, 0.05, -math.inf])
_UPPER = np.array([0.999, 2.5, math.inf])
#: Relative bracket of the dynamics' h_c search: far below the change a finite-difference step makes.
CRITICAL_TOLERANCE = 1e-6
#: Ratio of the first trial heights of a warm-started h_c search: one θ, several (finite differences).
WARM_SPACING = (2.0 ** (1 / 256), 2.0 ** (1 / 4096))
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
    kernel
        The integrator of the receding contacts: ``"numba"`` (compiled) or ``"numpy"``
        (:func:`reboundfit.simulation.kernel.backend`).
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
    kernel: str = "numpy"

    def to_dict(self) -> dict[str, Any]:
        """Return the ``"dynamics_fit"`` object of report.json (SI)."""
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
            "kernel": self.kernel,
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
        self.last_hc = np.full(len(self.inds), math.nan)
        self.warm = False
        self.seen: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}  # θ → (residuals, h_c [m])
        self.last17 = np.zeros(len(self.inds))  # ln h_c of Eq 17 where ``starts`` were found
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

    def simulate(self, thetas: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Find h_c [m] (θ, indenter) and simulate h' [m] of the talc drops and clean bounces, in lockstep.

        Every search of every θ runs together, the rebounds in its first round.
        """
        p = self.prob
        models = [m for theta in thetas for m in self.models(theta, True)]
        # warm start: the last h_c of the dynamics moved as Eq 17's h_c moves from there to each θ
        lhc17, _ = self.prob.log_critical_heights(np.array(thetas))
        starts = None
        if self.starts is not None:
            starts = (np.array(self.starts)[None, :] * np.exp(lhc17 - self.last17[None, :])).ravel().tolist()
        # predicted so, h_c is within 1e-3 for a finite-difference point, a few % after a step of the optimiser
        spacing = WARM_SPACING[len(thetas) > 1] if self.warm else 2.0
        drops: list[dynamics.DropModel] = []
        for theta in thetas:
            talc_m, adh_m = self.models(theta, False), self.models(theta, True)
            drops += [talc_m[i] for i in p.talc_ind] + [adh_m[i] for i in p.bounce_ind]
        heights = [float(h) for h in np.concatenate([p.talc_h, p.bounce_h])] * len(thetas)
        found, hp = dynamics.critical_heights_and_rebounds(
            models, CRITICAL_TOLERANCE, starts, spacing, compiled=True, drops=(drops, heights)
        )
        self.warm = True
        self.last17 = lhc17[-1]
        hc = np.array([s.critical_height for s in found]).reshape(len(thetas), len(self.inds))
        self.starts = [float(x) for x in hc[-1]]
        self.last_hc = hc[-1]
        hp = hp.reshape(len(thetas), -1)
        return hc, hp[:, : len(p.talc_h)], hp[:, len(p.talc_h) :]

    def residuals_many(self, thetas: list[np.ndarray]) -> list[np.ndarray]:
        """Compute the residuals at each θ, the drops of all of them simulated together."""
        self.evaluations += len(thetas)
        p = self.prob
        hcs, talcs, cleans = self.simulate(thetas)
        lhcs = np.log(hcs)
        out = []
        for lhc, talc, clean in zip(lhcs[:, None, :], talcs, cleans, strict=True):
            rs = [(p.talc_y - talc) / p.talc_sig, (p.bounce_y - clean) / p.bounce_sig]
            if len(p.bounce_h):
                rs.append(p.censoring(np.log(p.bounce_h)[None, :] - lhc[:, p.bounce_ind], -1.0)[0][0])
            if len(p.stuck_h):
                rs.append(p.censoring(lhc[:, p.stuck_ind] - np.log(p.stuck_h)[None, :], 1.0)[0][0])
            if len(p.crit_lnhc):
                rs.append((p.crit_lnhc - lhc[0, p.crit_ind]) / p.crit_sig)
            out.append(np.concatenate(rs))
        if len(thetas) == 1:  # a point the optimiser may accept: its result is reused at the end
            self.seen[np.asarray(thetas[0], dtype=float).tobytes()] = (out[0], hcs[0])
        return out

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Compute the residuals at one θ."""
        return self.residuals_many([theta])[0]

    def map(self, fun: Callable[[np.ndarray], np.ndarray], thetas: Iterable[np.ndarray]) -> list[np.ndarray]:
        """Map ``fun`` over ``thetas`` for ``least_squares(workers=...)``: the finite-difference points together.

        ``fun`` is scipy's wrapper of :meth:`residuals`; the points' residuals are computed here in one
        batch instead, the numbers ``fun`` would return (``x`` copied, 1-d float arrays).
        """
        return [np.atleast_1d(np.asarray(r, dtype=float)) for r in self.residuals_many([np.array(t) for t in thetas])]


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
    theta0 = _start_theta(start)
    prob = prob0.reweighted(theta0[None, :], err) if err.sigma_from == "model" else prob0
    closed_r, _ = prob.evaluate(theta0[None, :], jacobian=False)
    closed_chi2 = float(np.sum(closed_r**2))
    closed_lhc, _ = prob.log_critical_heights(theta0[None, :])

    model = _Model(campaign, prob, K, k, rtol, g)
    # the dynamics' h_c sits below Eq 17's by ~0.64: start each search there
    model.starts = [0.64 * math.exp(x) for x in closed_lhc[0]]
    model.last17 = np.asarray(closed_lhc[0], dtype=float)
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
        workers=model.map,
    )
    seconds = time.perf_counter() - t
    theta = sol.x
    key = np.asarray(theta, dtype=float).tobytes()
    if key not in model.seen:
        model.residuals(theta)
    r, hc = model.seen[key]
    chi2 = float(np.sum(r**2))
    values, stderr = _values_and_stderr(theta, sol.jac)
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
        kernel=kernel.backend(),
    )


def _start_theta(start: dict[str, float]) -> np.ndarray:
    """Return θ = (α0, n, ln⟨k·w⟩) of a checked starting point ``{"alpha0", "n", "kw"}``."""
    for name in PARAMETER_NAMES:
        if name not in start or not (start[name] > 0 and math.isfinite(start[name])):
            raise DomainError(f"start.{name}", f"must be a finite number > 0, got {start.get(name)!r}")
    return np.array([start["alpha0"], start["n"], math.log(start["kw"])])


def _values_and_stderr(theta: np.ndarray, jac: np.ndarray) -> tuple[dict[str, float], dict[str, float | None]]:
    """Return α0, n, ⟨k·w⟩ at θ and their stderr from the Gauss-Newton covariance ``(JᵀJ)⁻¹``."""
    try:
        se = np.sqrt(np.clip(np.diag(np.linalg.inv(jac.T @ jac)), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(3, math.nan)
    kw = math.exp(theta[2])
    values = {"alpha0": float(theta[0]), "n": float(theta[1]), "kw": kw}
    stderr: dict[str, float | None] = {"alpha0": _finite(se[0]), "n": _finite(se[1]), "kw": _finite(kw * se[2])}
    return values, stderr


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
