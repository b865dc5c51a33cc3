"""Expected Fisher information of single drops under the joint fit's likelihood.

The parameters are those of the joint fit, ``θ = (α0, n, ln⟨k·w⟩)``, with ``m`` appended,
``θ = (α0, n, ln⟨k·w⟩, m)``, for a rate-dependent α0(v) = α0 (v/v_ref)^m (the fit's
``alpha0_model="power"``; α0 is then α0(v_ref)); every indenter's critical height follows from
Eq 17 (at α0(v_c) with the power law).  The likelihood is the fit's own
(:mod:`reboundfit.fitting.likelihood`), so the residuals, their Jacobians and the
Eq 17 coefficients are taken from a :class:`~reboundfit.fitting.likelihood.Problem`
built on the planned drops.  Per drop, the *expected* information at θ is

* talc drop: ``JᵀJ`` with ``J = ∂h'/∂θ / σ(α0 h)`` (a Gaussian rebound, Eq 18 with α0 only);
* clean drop: the outcome (stuck or bounce) is the fit's probit in
  ``z = ln(h/h_c)/s``, whose expected information is
  ``φ(z)² / (Φ(z) Φ(−z)) · (∂z/∂θ)(∂z/∂θ)ᵀ``; when it bounces (probability Φ(z)) the
  rebound height adds ``JᵀJ`` with ``J = ∂h'_Eq22/∂θ / σ(h'_Eq22)``, so that part is
  weighted by Φ(z).

σ(h') = sqrt(σ_abs² + (σ_rel h')²) is taken at the model's h' (the fit's default,
iteratively reweighted).  The information of a campaign is the sum over its drops and
its inverse the predicted covariance of θ.

The one place where :mod:`reboundfit.plan` reaches into the rest of reboundfit.

Every name the planner uses from the fitting, simulation, data and I/O code is imported
here and nowhere else, so a rename elsewhere is fixed in this file alone.
Heavy modules (scipy, lmfit) are imported by the functions that need them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from reboundfit.campaign.data import Campaign, CriticalHeights, Drops
from reboundfit.catalog import CATALOG, Indenter, lookup
from reboundfit.diagnostics import DomainError, InputError, ReboundError
from reboundfit.equations.heights import rebound_height
from reboundfit.equations.model import indenter_critical_height
from reboundfit.equations.viscoelastic import ZERO_CELSIUS, kw_at, log10_shift
from reboundfit.fitting.likelihood import ErrorModel, Problem, build_problem
from reboundfit.fitting.temperature import PAPER_TG, fit_temperature_series
from reboundfit.fitting.temperature import _wlf_setup as wlf_setup
from reboundfit.outputs import json_safe
from reboundfit.params import PAPER, ParameterSet, load_parameters
from reboundfit.report.format import md_text
from reboundfit.units import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY

__all__ = [
    "CATALOG",
    "HERTZ_CONSTANT_PAPER",
    "PAPER",
    "PAPER_TG",
    "STANDARD_GRAVITY",
    "ZERO_CELSIUS",
    "Campaign",
    "DomainError",
    "Drops",
    "ErrorModel",
    "Indenter",
    "InputError",
    "ParameterSet",
    "Problem",
    "ReboundError",
    "build_problem",
    "campaign_of",
    "fit_campaign",
    "fit_estimated",
    "fit_series",
    "indenter_critical_height",
    "json_safe",
    "kw_at",
    "load_parameters",
    "lookup",
    "md_text",
    "read_campaign",
    "rebound_height",
    "simulate_drops",
    "simulate_power_drops",
    "wlf_setup",
]


def campaign_of(indenters: dict[str, Indenter], names, surfaces, drop_heights, rebound_heights) -> Campaign:
    """Return a campaign of drops only (no measured critical height), in SI."""
    drops = Drops(
        np.asarray(names, dtype=object),
        np.asarray(surfaces, dtype=object),
        np.asarray(drop_heights, dtype=float),
        np.asarray(rebound_heights, dtype=float),
    )
    empty = CriticalHeights(np.zeros(0, dtype=object), np.zeros(0))
    return Campaign(drops, empty, dict(indenters))


def simulate_drops(
    params: ParameterSet,
    indenter: Indenter,
    surface: str,
    drop_heights: np.ndarray,
    errors: ErrorModel,
    seed: int,
    alpha0_rate: tuple[float, float] | None = None,
) -> np.ndarray:
    """Draw the rebound heights [m] of one indenter's drops on one surface.

    0 = stuck. They are drawn from the closed-form model with the noise of ``errors``
    (:func:`~reboundfit.simulation.closed_form.synthetic_campaign`), or with ``alpha0_rate = (m, v_ref)``
    from the power-law α0(v) model (:func:`simulate_power_drops`).
    """
    from reboundfit.simulation.closed_form import synthetic_campaign

    h = np.asarray(drop_heights, dtype=float)
    if alpha0_rate is not None:
        return simulate_power_drops(params, indenter, surface, h, errors, seed, alpha0_rate)
    if surface == "talc":
        c = synthetic_campaign(
            params, (), talc_indenters=(indenter,), talc_heights=h, measured_critical=False, errors=errors, seed=seed
        )
    else:
        c = synthetic_campaign(
            params,
            (indenter,),
            clean_heights=h,
            talc_indenters=(),
            measured_critical=False,
            max_height=float(h.max()) * 1.001,
            errors=errors,
            seed=seed,
        )
    return np.asarray(c.drops.rebound_height, dtype=float)


def simulate_power_drops(
    params: ParameterSet,
    indenter: Indenter,
    surface: str,
    drop_heights: np.ndarray,
    errors: ErrorModel,
    seed: int,
    alpha0_rate: tuple[float, float],
) -> np.ndarray:
    """Draw rebound heights [m] (0 = stuck) with α0(v) = α0 (v/v_ref)^m, ``alpha0_rate = (m, v_ref)``.

    The fit's power-law model: on talc h' = α0(v) h; on the clean surface the drop sticks when
    h ≤ h_c exp(s ε) (h_c of Eq 17 at α0(v_c)), else h' is Eq 22 with α0(v).  The noise is
    ``errors``' (σ_abs, σ_rel, censoring scale s), a normal truncated to (0, h) as in
    :func:`~reboundfit.simulation.closed_form.synthetic_campaign`.
    """
    from reboundfit.equations.heights import alpha0_power_law, critical_height_power_alpha0

    m, v_ref = (float(x) for x in alpha0_rate)
    rng = np.random.default_rng(seed)
    h = np.asarray(drop_heights, dtype=float)
    a0 = np.clip(alpha0_power_law(params.alpha0, m, v_ref, h), 0.0, 1.0)
    if surface == "talc":
        mean = a0 * h
        sigma = np.asarray(errors.rebound_sigma(mean, talc=True), dtype=float) * np.ones_like(h)
        stuck = np.zeros(len(h), dtype=bool)
    else:
        hc = float(critical_height_power_alpha0(indenter_critical_height(indenter, params), params.n, m, v_ref))
        stuck = h <= hc * np.exp(errors.censor_scale * rng.standard_normal(len(h)))
        mean = np.asarray(rebound_height(h, hc, a0, params.n), dtype=float)
        sigma = np.asarray(errors.rebound_sigma(mean), dtype=float) * np.ones_like(h)
    y = mean + sigma * rng.standard_normal(len(h))
    for _ in range(100):  # redraw outside (0, h), as synthetic_campaign does
        bad = ~stuck & ~((y > 0) & (y < h))
        if not bad.any():
            break
        y[bad] = mean[bad] + sigma[bad] * rng.standard_normal(int(bad.sum()))
    y = np.clip(y, 1e-6 * h, 0.999 * h)
    return np.where(stuck, 0.0, y)


def fit_campaign(campaign: Campaign, params: ParameterSet, errors: ErrorModel, alpha0_model: str = "constant") -> Any:
    """Return the joint fit (analysis B of ``rebound fit``) with a fixed error model, covariance only.

    The campaigns are simulated from the model, so the outlier screen (a second, Student-t fit) is not
    run on them; ``alpha0_model`` is the fit's (``"power"``: α0(v) = α0 (v/v_ref)^m, θ gains m).

    Returns the :class:`~reboundfit.fitting.joint.JointFit`.
    """
    from reboundfit.fitting.joint import fit_joint

    return fit_joint(
        campaign,
        young_modulus=params.young_modulus,
        poisson=params.poisson,
        k=params.k,
        intervals="covariance",
        errors=errors,
        compare_free_hc=False,
        screen_outliers=False,
        alpha0_model=alpha0_model,
    )


def fit_estimated(campaign: Campaign, params: ParameterSet, errors: ErrorModel, start: np.ndarray | None) -> Any:
    """Return the joint fit with the error model estimated from ``errors``.

    (held there while the data cannot estimate it, with a warning), covariance only, warm-started at θ ``start``
    (``rebound next``).
    """
    from reboundfit.fitting.joint import fit_joint

    return fit_joint(
        campaign,
        young_modulus=params.young_modulus,
        poisson=params.poisson,
        k=params.k,
        intervals="covariance",
        errors=errors,
        error_model="estimate",
        compare_free_hc=False,
        start=start,
    )


def fit_series(campaigns: list[tuple[float, Campaign]], params: ParameterSet, **wlf: float | None) -> Any:
    """Return ``rebound fit --temperature-series``'s fit of ``(T [K], campaign)`` pairs.

    ``wlf``: ``t_ref`` [K], ``c1`` [1], ``c2`` [K], ``t_g`` [K] as
    :func:`~reboundfit.fitting.temperature.fit_temperature_series` takes them; E, ν and k from ``params``.
    """
    return fit_temperature_series(
        campaigns, young_modulus=params.young_modulus, poisson=params.poisson, k=params.k, **wlf
    )


def read_campaign(paths) -> Campaign:
    """``rebound fit``'s CSV reader."""
    from reboundfit.campaign.read import read_campaign as _read

    return _read(paths)


#: Names of the reported parameters, in the order of θ (``NAMES + ("m",)`` with a power-law α0(v)).
NAMES: tuple[str, str, str] = ("alpha0", "n", "kw")
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def names_of(alpha0_rate: tuple[float, float] | None) -> tuple[str, ...]:
    """Names of θ: :data:`NAMES`, with ``"m"`` appended for a power-law α0(v) (``alpha0_rate`` not None)."""
    return NAMES if alpha0_rate is None else (*NAMES, "m")


def theta_of(params: ParameterSet, alpha0_rate: tuple[float, float] | None = None) -> np.ndarray:
    """θ = (α0, n, ln⟨k·w⟩), and m of ``alpha0_rate = (m, v_ref)`` when given, of a parameter set."""
    theta = [params.alpha0, params.n, math.log(params.kw)]
    return np.array(theta if alpha0_rate is None else [*theta, float(alpha0_rate[0])])


def fit_v_ref(campaign: Campaign) -> float:
    """Return the v_ref [m s^-1] the joint fit's power-law α0(v) takes on ``campaign``.

    Read from :func:`~reboundfit.fitting.joint.power_setup` itself (the geometric mean impact speed of
    the talc rebounds), so that the plan's α0 = α0(v_ref) is the one the fit will report.
    """
    from reboundfit.diagnostics import DiagnosticLog
    from reboundfit.fitting.joint import Plan, power_setup

    prob = build_problem(campaign, 1.0, ErrorModel(), "shared")
    none = (np.zeros(3), np.ones(3))
    out = power_setup(
        campaign, prob, np.zeros((1, 3)), Plan(np.ones(3, dtype=bool)), none, STANDARD_GRAVITY, DiagnosticLog()
    )
    return float(out[3])


def model_curve(
    indenter: Indenter, params: ParameterSet, drop_heights: np.ndarray, alpha0_rate: tuple[float, float] | None
) -> tuple[float, np.ndarray]:
    """Return h_c [m] (Eq 17) and h' [m] (Eq 22) at ``drop_heights`` [m], with α0(v) for ``alpha0_rate = (m, v_ref)``.

    ``rebound predict``'s :func:`~reboundfit.fitting.prediction.predict`.
    """
    from reboundfit.fitting.prediction import predict

    pred = predict(indenter, params, np.asarray(drop_heights, dtype=float), alpha0_rate=alpha0_rate)
    return float(pred.critical_height), np.asarray(pred.rebound_heights, dtype=float)


def m_bounds() -> tuple[float, float]:
    """Return the joint fit's bounds of m [1] (:data:`reboundfit.fitting.joint.M_BOUNDS`)."""
    from reboundfit.fitting.joint import M_BOUNDS

    return float(M_BOUNDS[0]), float(M_BOUNDS[1])


@dataclass(frozen=True)
class DropInformation:
    """Expected information and predicted outcome of a list of drops.

    Attributes
    ----------
    info
        ``(N, 3, 3)`` expected Fisher information of each drop about θ.
    p_stick
        Probability that each drop sticks [1] (0 for talc drops).
    rebound
        Model rebound height h' [m] (Eq 18 on talc, Eq 22 on clean; 0 below h_c).
    critical_height
        h_c [m] of each drop's indenter (Eq 17).
    """

    info: np.ndarray
    p_stick: np.ndarray
    rebound: np.ndarray
    critical_height: np.ndarray


def drop_information(
    indenters: Sequence[Indenter],
    which: np.ndarray,
    surface: np.ndarray,
    drop_height: np.ndarray,
    params: ParameterSet,
    errors: ErrorModel,
    alpha0_rate: tuple[float, float] | None = None,
) -> DropInformation:
    """Return the expected information of each drop (module docstring) at the parameters ``params``.

    Parameters
    ----------
    indenters
        The indenters (unique names).
    which
        Index into ``indenters`` of each drop.
    surface
        ``"clean"`` or ``"talc"`` of each drop.
    drop_height
        h [m] of each drop, > 0.
    params
        The rubber at which the information is evaluated (E, ν and k fixed, θ from α0, n, ⟨k·w⟩).
    errors
        The fit's error model (σ_abs, σ_rel and the censoring scale s).
    alpha0_rate
        ``(m [1], v_ref [m s^-1])`` of a power-law α0(v) = α0 (v/v_ref)^m (``params.alpha0`` is
        α0(v_ref)): the fit's power-law problem, θ with m, ``info`` ``(N, 4, 4)``; None: α0 constant.
    """
    from scipy.special import log_ndtr

    which = np.asarray(which, dtype=int)
    surface = np.asarray(surface, dtype=object)
    h = np.asarray(drop_height, dtype=float)
    table = {i.name: i for i in indenters}
    if len(table) != len(indenters):
        raise ReboundError("indenter names must be unique")
    names = np.array([indenters[j].name for j in which], dtype=object)
    # Every drop enters as a bounce (a placeholder h' = h/2), so each one gets its residual rows.
    camp = campaign_of(table, names, surface, h, 0.5 * h)
    order = [i.name for i in indenters]
    theta = theta_of(params, alpha0_rate)[None, :]
    prob = build_problem(camp, params.elastic_constant, errors, "shared", names=order)
    if alpha0_rate is not None:  # as power_setup does, at the given v_ref
        offset = 0.5 * math.log(2.0 * STANDARD_GRAVITY) - math.log(float(alpha0_rate[1]))
        prob = replace(prob, power=True, speed_offset=offset)
    prob = prob.reweighted(theta, errors)
    _, jac_b = prob.evaluate(theta)
    assert jac_b is not None  # the Jacobian was asked for
    jac = jac_b[0]
    blocks = prob.residual_blocks()
    lhc, dlhc = prob.log_critical_heights(theta)
    lhc, dlhc = lhc[0], dlhc[0]
    talc_model, clean_model = prob.model_rebounds(theta)

    n = len(h)
    info = np.zeros((n, theta.shape[1], theta.shape[1]))
    p_stick = np.zeros(n)
    rebound = np.zeros(n)
    src = prob.obs_src
    obs_block = prob.obs_block
    t_src = src[obs_block == "talc"]
    c_src = src[obs_block == "clean"]
    jt = jac[blocks == "talc"]
    info[t_src] = jt[:, :, None] * jt[:, None, :]
    rebound[t_src] = talc_model
    if len(c_src):
        ind = prob.bounce_ind
        s = prob.censor_scale
        z = (np.log(prob.bounce_h) - lhc[ind]) / s
        log_pb = log_ndtr(z)
        log_ps = log_ndtr(-z)
        # φ(z)²/(Φ(z)Φ(−z)) in logs: finite for any z (it decays like z·φ(z) on either side).
        w = np.exp(-z * z - 2.0 * _LOG_SQRT_2PI - log_pb - log_ps)
        dz = -dlhc[ind] / s
        jc = jac[blocks == "clean"]
        pb = np.exp(log_pb)
        info[c_src] = pb[:, None, None] * jc[:, :, None] * jc[:, None, :] + w[:, None, None] * (
            dz[:, :, None] * dz[:, None, :]
        )
        p_stick[c_src] = np.exp(log_ps)
        rebound[c_src] = clean_model
    hc = np.exp(lhc)[which]
    return DropInformation(info, p_stick, rebound, hc)


def covariance(info: np.ndarray) -> np.ndarray | None:
    """Inverse of a total information matrix ``(p, p)`` (p = 3, or 4 with m), or None when it is singular."""
    scale = np.sqrt(np.diag(info))
    if not np.all(np.isfinite(info)) or np.any(scale <= 0):
        return None
    hn = info / np.outer(scale, scale)
    cond = np.linalg.cond(hn)
    if not np.isfinite(cond) or cond > 1e12:
        return None
    cov = np.linalg.inv(hn) / np.outer(scale, scale)
    if np.any(np.diag(cov) <= 0):
        return None
    return cov


def standard_errors(info: np.ndarray, params: ParameterSet) -> dict[str, float | None]:
    """Predicted standard errors of α0 [1], n [1] and ⟨k·w⟩ [SI] (and m [1]) from a total information.

    ⟨k·w⟩'s is ⟨k·w⟩·σ(ln⟨k·w⟩), as the joint fit reports it; m's is given for a ``(4, 4)``
    information (θ with m); all None when the information is singular (the design cannot
    determine every parameter).
    """
    names = NAMES if info.shape[-1] == 3 else (*NAMES, "m")
    cov = covariance(info)
    if cov is None:
        return dict.fromkeys(names)
    se = np.sqrt(np.diag(cov))
    out: dict[str, float | None] = {"alpha0": float(se[0]), "n": float(se[1]), "kw": float(params.kw * se[2])}
    if len(names) == 4:
        out["m"] = float(se[3])
    return out


#: ln 10, the factor between log10 a_T and ln a_T.
LN10 = math.log(10.0)


def series_gradient(temperatures: np.ndarray, t_ref: float, n: float, c1: float, c2: float) -> np.ndarray:
    """Return ∂θ_T/∂φ of every temperature, ``(m, 3, m + 4)``: the series' chain rule (Eqs 6-7 with WLF).

    θ_T = (α0_T, n, ln⟨k·w⟩_ref + n·ln10·log10 a_T(T; C1, C2)) is the constant-temperature θ at T and
    φ = (α0_1 … α0_m, n, ln⟨k·w⟩_ref, C1, C2) the series' parameters, as in
    :mod:`reboundfit.fitting.temperature`, so that a temperature's information I_T about θ_T is
    ``Gᵀ I_T G`` about φ.

    Parameters
    ----------
    temperatures, t_ref
        T of each temperature and T_ref [K].
    n
        The crack-kinetics exponent [1].
    c1, c2
        The WLF constants at T_ref [1], [K].
    """
    temps = np.asarray(temperatures, dtype=float)
    m = len(temps)
    lg = np.atleast_1d(log10_shift(temps, t_ref, c1, c2))
    g = np.zeros((m, 3, m + 4))
    for i, t in enumerate(temps):
        x = t - t_ref
        g[i, 0, i] = 1.0
        g[i, 1, m] = 1.0
        g[i, 2, m], g[i, 2, m + 1] = LN10 * lg[i], 1.0
        g[i, 2, m + 2] = n * LN10 * (-x / (c2 + x))
        g[i, 2, m + 3] = n * LN10 * c1 * x / (c2 + x) ** 2
    return g
