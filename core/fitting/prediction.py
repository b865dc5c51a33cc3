"""The ``rebound predict`` job as a library function: h_c and a rebound curve."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.catalog import Indenter
from reboundfit.equations import peers
from reboundfit.equations.model import default_height_grid, indenter_critical_height, rebound_curve
from reboundfit.params import ParameterSet
from reboundfit.units import HERTZ_CONSTANT_PAPER, PARAMETERS, STANDARD_GRAVITY, Z95

if TYPE_CHECKING:
    import pandas as pd


@dataclass(frozen=True)
class ThorntonNing:
    """The elastic-adhesive sticking threshold of Thornton & Ning (1998) for one indenter (SI).

    ``v_s = 1.84 (w⁵/(ρ³E*²R⁵))^(1/6)`` with ``ρ = M/((4/3)πR³)``, ``E* = E/(1 − ν²)`` and
    Γ = w = ⟨k·w⟩/k (the Dupré energy whose JKR pull-off load is 1.5πwR); the equivalent drop
    height ``h_TN = v_s²/(2g)`` and ``e(v) = (1 − (v_s/v)²)^(1/2)`` above it
    (:mod:`reboundfit.equations.peers`).
    """

    sticking_velocity: float
    critical_height: float
    w: float
    reduced_modulus: float
    effective_density: float

    def restitution(self, drop_heights: ArrayLike, g: float = STANDARD_GRAVITY) -> v.FloatArray:
        """Elastic restitution e(v) [1] at the impact speed ``v = √(2gh)`` of each drop height h [m]."""
        h = v.non_negative("drop_height", drop_heights)
        return np.asarray(peers.thornton_ning_restitution(np.sqrt(2.0 * g * h), self.sticking_velocity), dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """``{"sticking_velocity_m_s", "critical_height_m", ...}`` (SI)."""
        return {
            "sticking_velocity_m_s": self.sticking_velocity,
            "critical_height_m": self.critical_height,
            "w_J_m2": self.w,
            "reduced_modulus_Pa": self.reduced_modulus,
            "effective_density_kg_m3": self.effective_density,
            "convention": "Gamma = w = <k.w>/k (JKR pull-off 1.5 pi w R); E* = E/(1 - nu^2)",
            "reference": "Thornton & Ning, Powder Technology 99 (1998) 154-162",
        }


def thornton_ning(
    indenter: Indenter, *, young_modulus: float, poisson: float, w: float, g: float = STANDARD_GRAVITY
) -> ThorntonNing:
    """Thornton & Ning's (1998) sticking velocity and drop height for ``indenter`` on a rubber.

    Parameters
    ----------
    indenter
        The ball or projectile (R = D/2 [m], M [kg]).
    young_modulus
        E of the rubber [Pa], > 0.
    poisson
        ν of the rubber [1].
    w
        Dupré work of adhesion Γ = w [J m^-2], >= 0 (the paper's ``⟨k·w⟩/k``).
    g
        Gravity [m s^-2].
    """
    r, m = indenter.radius, indenter.mass
    es = float(peers.reduced_modulus(young_modulus, poisson))
    return ThorntonNing(
        sticking_velocity=float(peers.thornton_ning_sticking_velocity(w, r, m, es)),
        critical_height=float(peers.thornton_ning_critical_height(w, r, m, es, g=g)),
        w=float(w),
        reduced_modulus=es,
        effective_density=float(peers.effective_density(r, m)),
    )


@dataclass(frozen=True)
class Prediction:
    """Critical height and rebound curve of one indenter on one rubber (SI)."""

    indenter: Indenter
    params: ParameterSet
    critical_height: float
    drop_heights: v.FloatArray
    rebound_heights: v.FloatArray
    hertz_constant: float
    #: Standard error of ln h_c [1] propagated from the fit's covariance, and the 95 % interval [m].
    critical_height_log_stderr: float | None = None
    critical_height_interval: tuple[float, float] | None = None
    #: 95 % band of h'(h) at ``drop_heights`` [m] (low, high), from the covariance.
    rebound_band: tuple[v.FloatArray, v.FloatArray] | None = None
    covariance: ParameterCovariance | None = None
    #: (m [1], v_ref [m s^-1]) of a rate-dependent α0(v) = α0 (v/v_ref)^m, or None (α0 constant).
    alpha0_rate: tuple[float, float] | None = None

    def __repr__(self) -> str:
        return "\n".join(prediction_lines(self))

    def _repr_html_(self) -> str:
        import html

        return "<pre>" + html.escape("\n".join(prediction_lines(self))) + "</pre>"

    @property
    def stuck(self) -> np.ndarray:
        """Boolean array: True where the ball sticks (h <= h_c)."""
        return self.drop_heights <= self.critical_height

    @property
    def thornton_ning(self) -> ThorntonNing:
        """The peers' elastic-adhesive threshold for the same indenter and rubber (w = ⟨k·w⟩/k)."""
        p = self.params
        return thornton_ning(self.indenter, young_modulus=p.young_modulus, poisson=p.poisson, w=p.w)

    @property
    def table(self) -> pd.DataFrame:
        """The rebound curve as a DataFrame: ``drop_height_m``, ``rebound_height_m``, ``ratio``, ``stuck``."""
        import pandas as pd

        return pd.DataFrame(
            {
                "drop_height_m": self.drop_heights,
                "rebound_height_m": self.rebound_heights,
                "ratio": self.rebound_heights / self.drop_heights,
                "stuck": self.stuck,
            }
        )

    def to_dict(self) -> dict[str, Any]:
        """Return the ``--json`` object: SI units throughout.

        ``peers`` holds Thornton & Ning's threshold (the interval is ``null`` without a covariance).
        """
        tn = self.thornton_ning
        return {
            "critical_height_m": self.critical_height,
            "critical_height_interval_m": (
                None if self.critical_height_interval is None else list(self.critical_height_interval)
            ),
            "critical_height_log_stderr": self.critical_height_log_stderr,
            "indenter": {
                "name": self.indenter.name,
                "diameter_m": self.indenter.diameter,
                "mass_kg": self.indenter.mass,
            },
            "parameters": self.params.to_dict(),
            "alpha0_rate": None
            if self.alpha0_rate is None
            else {"m": self.alpha0_rate[0], "v_ref_m_s": self.alpha0_rate[1], "law": "alpha0 (v/v_ref)^m"},
            "hertz_constant": self.hertz_constant,
            "curve": [
                {"drop_height_m": float(h), "rebound_height_m": float(r)}
                for h, r in zip(self.drop_heights, self.rebound_heights, strict=True)
            ],
            "peers": {
                "thornton_ning": tn.to_dict()
                | {
                    "restitution": [
                        {"drop_height_m": float(h), "e": float(e)}
                        for h, e in zip(self.drop_heights, tn.restitution(self.drop_heights), strict=True)
                    ]
                }
            },
        }


@dataclass(frozen=True)
class ParameterCovariance:
    """Covariance of fitted parameters: ``names`` of (alpha0, n, kw), ``kw`` as ln⟨k·w⟩ (``report.json``)."""

    names: tuple[str, ...]
    matrix: np.ndarray

    @classmethod
    def from_report(cls, data: dict[str, Any], source: str = "<report>") -> ParameterCovariance | None:
        """Return the ``"covariance"`` of a fit's ``report.json`` dict, or None when it has none."""
        from reboundfit.diagnostics import InputError

        entry = data.get("covariance") if isinstance(data, dict) else None
        if entry is None:
            return None
        try:
            names = tuple(str(x) for x in entry["names"])
            mat = np.array(entry["matrix"], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{source}: covariance: needs names and a square matrix") from None
        if (
            not names
            or any(nm not in ("alpha0", "n", "kw") for nm in names)
            or mat.shape != (len(names), len(names))
            or not np.all(np.isfinite(mat))
            or np.any(np.diag(mat) < 0)
        ):
            raise InputError(f"{source}: covariance: names of alpha0, n, kw and a finite square matrix")
        return cls(names, mat)


def load_covariance(path) -> ParameterCovariance | None:
    """Return the covariance of a fit's ``report.json`` (None for a parameter file without one)."""
    from reboundfit.inputs import JSON_LIMIT, read_input_text
    from reboundfit.params import parse_json_text

    data = parse_json_text(read_input_text(path, what="parameter JSON file", limit=JSON_LIMIT), str(path))
    return ParameterCovariance.from_report(data, str(path))


def _theta(params: ParameterSet, names: tuple[str, ...]) -> np.ndarray:
    return np.array([math.log(params.kw) if nm == "kw" else getattr(params, nm) for nm in names])


def _with(params: ParameterSet, names: tuple[str, ...], x: np.ndarray) -> ParameterSet:
    vals: dict[str, Any] = {nm: (math.exp(val) if nm == "kw" else float(val)) for nm, val in zip(names, x, strict=True)}
    return replace(params, **vals)


def log_critical_height_stderr(
    indenter: Indenter, params: ParameterSet, cov: ParameterCovariance, hertz_constant: float = HERTZ_CONSTANT_PAPER
) -> float:
    """σ of ln h_c (Eq 17) from the covariance, linearised (central differences), with the correlations."""
    x0 = _theta(params, cov.names)
    grad = np.empty(len(x0))
    for j in range(len(x0)):
        step = 1e-6 * max(abs(x0[j]), 1.0)
        xp, xm = x0.copy(), x0.copy()
        xp[j] += step
        xm[j] -= step
        hp = indenter_critical_height(indenter, _with(params, cov.names, xp), hertz_constant=hertz_constant)
        hm = indenter_critical_height(indenter, _with(params, cov.names, xm), hertz_constant=hertz_constant)
        grad[j] = (math.log(hp) - math.log(hm)) / (2 * step)
    return math.sqrt(max(float(grad @ cov.matrix @ grad), 0.0))


def rebound_band(
    indenter: Indenter,
    params: ParameterSet,
    cov: ParameterCovariance,
    drop_heights: np.ndarray,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    draws: int = 400,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """2.5 and 97.5 % of h'(h) [m] over parameter draws from the covariance (seeded, so reproducible)."""
    from reboundfit.diagnostics import DomainError

    rng = np.random.default_rng(seed)
    x0 = _theta(params, cov.names)
    xs = rng.multivariate_normal(x0, cov.matrix, size=draws, method="eigh")
    curves = []
    for x in xs:
        try:
            curves.append(
                rebound_curve(indenter, _with(params, cov.names, x), drop_heights, hertz_constant=hertz_constant)
            )
        except DomainError:  # a draw outside the parameters' domain (e.g. alpha0 > 1)
            continue
    arr = np.array(curves)
    return np.percentile(arr, 2.5, axis=0), np.percentile(arr, 97.5, axis=0)


def heights_from_mm(heights_mm: Any) -> list[float] | None:
    """Drop heights [m] from a number or a sequence of numbers [mm]; text and booleans are refused by name.

    ``heights_mm='25'`` once predicted 2 mm and 5 mm (a string iterated character by character).
    """
    from numbers import Real

    from reboundfit.diagnostics import DomainError

    if heights_mm is None:
        return None
    if isinstance(heights_mm, str | bytes):
        raise DomainError("heights_mm", f"must be a number or a list of numbers [mm], got the text {heights_mm!r}")
    items = [heights_mm] if isinstance(heights_mm, Real) or np.ndim(heights_mm) == 0 else list(np.ravel(heights_mm))
    out = []
    for h in items:
        if isinstance(h, bool | np.bool_) or not isinstance(h, Real):
            raise DomainError("heights_mm", f"must hold numbers [mm], got {h!r}")
        out.append(float(h) * 1e-3)
    return out


def predict_warnings(indenter: Indenter, drop_heights: ArrayLike | None) -> list[Any]:
    """``unit_suspect`` for a custom indenter whose mass or diameter is implausible, and for drop heights.

    A Table I indenter is not checked (its values are the paper's).
    """
    out = []
    if indenter.kind == "custom":
        out += v.predict_units_diagnostics(indenter.diameter, indenter.mass)
    if drop_heights is not None:
        h = np.atleast_1d(np.asarray(drop_heights, dtype=float))
        if h.size:
            d = v.height_column_diagnostic([float(h.min()), float(h.max())], "mm", "predict", what="--height")
            if d is not None:
                out.append(d)
    return out


def predict(
    indenter: Indenter,
    params: ParameterSet,
    drop_heights: ArrayLike | None = None,
    *,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    covariance: ParameterCovariance | None = None,
    alpha0_rate: tuple[float, float] | None = None,
) -> Prediction:
    """Predict h_c (Eq 17) and h'(h) (Eq 22) for ``indenter`` on ``params``.

    Parameters
    ----------
    indenter
        The ball or projectile.
    params
        Rubber and adhesion parameters.
    drop_heights
        Drop heights [m]; default: a log grid from 0.5·h_c to 30·h_c.
    hertz_constant
        The 3.29 of Eqs 11 and 17.
    covariance
        The fit's covariance (:meth:`ParameterCovariance.from_report`): h_c gets a 95 % interval
        ``h_c·exp(±1.96 σ_ln)`` (linearised in ln h_c, with the correlations) and the curve a band.
    alpha0_rate
        ``(m, v_ref)`` of a power-law α0(v) = α0·(v/v_ref)^m (``params.alpha0`` is α0(v_ref)): h_c is
        Eq 17 at α0(v_c) and h' is Eq 22 with α0(v) (:func:`~reboundfit.equations.heights.alpha0_power_law`,
        :func:`~reboundfit.equations.heights.critical_height_power_alpha0`).  Not with ``covariance``
        (its matrix has no row for m).
    """
    if alpha0_rate is not None:
        return _predict_power(indenter, params, drop_heights, hertz_constant, covariance, alpha0_rate)
    hc = indenter_critical_height(indenter, params, hertz_constant=hertz_constant)
    h = default_height_grid(hc) if drop_heights is None else np.sort(v.positive("drop_height", drop_heights))
    hp = rebound_curve(indenter, params, h, hertz_constant=hertz_constant)
    h = np.asarray(h, dtype=float)
    if covariance is None:
        return Prediction(indenter, params, hc, h, hp, hertz_constant)
    se = log_critical_height_stderr(indenter, params, covariance, hertz_constant)
    band = rebound_band(indenter, params, covariance, h, hertz_constant)
    interval = (hc * math.exp(-Z95 * se), hc * math.exp(Z95 * se))
    return Prediction(indenter, params, hc, h, hp, hertz_constant, se, interval, band, covariance)


def prediction_lines(p: Any) -> list[str]:
    """Lines of the plain repr of a :class:`~reboundfit.fitting.prediction.Prediction`."""
    hc = p.critical_height
    band = p.critical_height_interval
    L = [
        f"<Prediction: {p.indenter.name} (D = {_mm_text(p.indenter.diameter)} mm, M = {p.indenter.mass * 1e3:.4g} g) "
        f"on {p.params.name}>",
        f"  h_c = {_mm_text(hc)} mm" + (f", 95 % interval {_mm_text(band[0])}-{_mm_text(band[1])} mm" if band else ""),
        f"  α0 = {_g_text(p.params.alpha0)}, n = {_g_text(p.params.n)}, "
        f"⟨k·w⟩ = {_g_text(p.params.kw)} {PARAMETERS['kw'].unit}",
        f"  curve: {len(p.drop_heights)} drop heights, {_mm_text(float(p.drop_heights.min()))}-"
        f"{_mm_text(float(p.drop_heights.max()))} mm (.table, .to_dict())",
    ]
    return L


def _mm_text(x: float) -> str:
    return f"{x * 1e3:.4g}"


def _g_text(x: float | None) -> str:
    return "null" if x is None else f"{x:.4g}"


def _predict_power(
    indenter: Indenter,
    params: ParameterSet,
    drop_heights: ArrayLike | None,
    hertz_constant: float,
    covariance: ParameterCovariance | None,
    alpha0_rate: tuple[float, float],
) -> Prediction:
    """:func:`predict` with α0(v) = α0 (v/v_ref)^m (see its ``alpha0_rate``)."""
    from reboundfit.diagnostics import InputError
    from reboundfit.equations.heights import alpha0_power_law, critical_height_power_alpha0, rebound_height

    if covariance is not None:
        raise InputError("a covariance band is not available with a rate-dependent alpha0 (no row for m)")
    m, v_ref = (float(x) for x in alpha0_rate)
    hc0 = indenter_critical_height(indenter, params, hertz_constant=hertz_constant)
    hc = float(critical_height_power_alpha0(hc0, params.n, m, v_ref))
    h = default_height_grid(hc) if drop_heights is None else np.sort(v.positive("drop_height", drop_heights))
    h = np.asarray(h, dtype=float)
    a0 = np.clip(alpha0_power_law(params.alpha0, m, v_ref, h), 0.0, 1.0)
    hp = np.asarray(rebound_height(h, hc, a0, params.n), dtype=float)
    return Prediction(indenter, params, hc, h, hp, hertz_constant, alpha0_rate=(m, v_ref))
