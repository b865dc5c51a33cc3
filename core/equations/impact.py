"""Energy balance of the ejection: W_motor (Eq 13), W_drag (Eq 16), Γ (Eq 23).

SI and vectorised.  ``kw`` is ⟨k·w⟩ in [J m^-(2+n) s^n]: k [m^-n s^n] times
w [J m^-2] (see :mod:`reboundfit.params` for the paper's printed unit).

Hertzian impact kinematics, Eqs 8-12 and the mean crack speed, Eq 14.

The ball arrives at ``v = (2gh)^(1/2)``.  The paper takes the elastic energy
stored at maximum penetration as ``α0^(1/2) M g h`` (half the bulk loss, in the
logarithmic sense, is spent on the way in), which is where ``α0^(1/2)`` in ε comes
from.  All functions are SI and vectorised; h is the drop height [m].

Checked dimensionally: ε [m^(4/5)], κ = ε²/R [m^(3/5)], θ [1], τ [s], ⟨V⟩ [m s^-1].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.units import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY


def log_epsilon(
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> v.FloatArray:
    """Natural log of ε [ln m^(4/5)], validated; see :func:`epsilon`."""
    m = v.positive("mass", mass)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    a0 = v.resilience(alpha0)
    gg = v.positive("g", g)
    return np.asarray(
        0.2 * (np.log(2.5) + np.log(m * gg) + 0.5 * np.log(a0) + 2.0 * np.log(r) - np.log(k)), dtype=np.float64
    )


def epsilon(
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """``ε = ((5/2) M g α0^(1/2) R² / K)^(1/5)`` [m^(4/5)], defined after Eq 9.

    Parameters
    ----------
    mass
        Ball mass M [kg].
    radius
        Radius of curvature R [m].
    elastic_constant
        K [Pa].
    alpha0
        Bulk resilience α0 [1].
    g
        Gravity [m s^-2].
    """
    return v.scalar_or_array(np.exp(log_epsilon(mass, radius, elastic_constant, alpha0, g)))


def theta(alpha0: ArrayLike, hertz_constant: float = HERTZ_CONSTANT_PAPER) -> float | v.FloatArray:
    """``θ = (c/2)(256/225)^(1/5) α0^(−1/5)`` [1], Eq 11, with c = 3.29 in the paper.

    ``τ = θ δ_max / v`` is then the half-duration of an elastic Hertz impact of
    the same ball: with ``c = HERTZ_CONSTANT_EXACT`` (2.8683) it is exact, the
    paper's 3.29 (Leroy's estimate) overstates it by 14.7 %.
    """
    a0 = v.resilience(alpha0)
    c = v.positive("hertz_constant", hertz_constant)
    return v.scalar_or_array(np.exp(log_theta(a0, c)))


def log_theta(
    alpha0: ArrayLike,
    hertz_constant: ArrayLike,
) -> v.FloatArray:
    """Natural log of θ (Eq 11); arguments already validated."""
    c = np.asarray(hertz_constant, dtype=np.float64)
    return np.asarray(np.log(c / 2.0) + 0.2 * np.log(256.0 / 225.0) - 0.2 * np.log(alpha0), dtype=np.float64)


def max_contact_radius(
    drop_height: ArrayLike,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """Maximum contact radius ``a_max = ε h^(1/5)`` [m], Eq 8.

    Parameters
    ----------
    drop_height
        Release altitude h [m].
    mass, radius, elastic_constant, alpha0, g
        As in :func:`epsilon`.
    """
    h = v.positive("drop_height", drop_height)
    return v.scalar_or_array(np.exp(log_epsilon(mass, radius, elastic_constant, alpha0, g) + 0.2 * np.log(h)))


def max_penetration(
    drop_height: ArrayLike,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """Maximum penetration ``δ_max = κ h^(2/5)``, ``κ = ε²/R`` [m], Eq 9."""
    h = v.positive("drop_height", drop_height)
    r = v.positive("radius", radius)
    le = log_epsilon(mass, r, elastic_constant, alpha0, g)
    return v.scalar_or_array(np.exp(2.0 * le - np.log(r) + 0.4 * np.log(h)))


def impact_duration(
    drop_height: ArrayLike,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float | v.FloatArray:
    """Duration of penetration (= of ejection) ``τ = θκ(2g)^(−1/2) h^(−1/10)`` [s], Eqs 10-12."""
    h = v.positive("drop_height", drop_height)
    r = v.positive("radius", radius)
    a0 = v.resilience(alpha0)
    c = v.positive("hertz_constant", hertz_constant)
    le = log_epsilon(mass, r, elastic_constant, a0, g)
    lt = log_theta(a0, c)
    return v.scalar_or_array(np.exp(lt + 2.0 * le - np.log(r) - 0.5 * np.log(2.0 * g) - 0.1 * np.log(h)))


def log_speed_coefficient(
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> v.FloatArray:
    """Natural log of the prefactor ``R (2g)^(1/2) / (εθ)`` of Eq 14 [ln m^(7/10) s^-1], validated.

    ``⟨V⟩ = (R (2g)^(1/2)/(εθ)) h^(3/10)``; Eq 16 raises the same prefactor to the power n.
    """
    r = v.positive("radius", radius)
    a0 = v.resilience(alpha0)
    c = v.positive("hertz_constant", hertz_constant)
    le = log_epsilon(mass, r, elastic_constant, a0, g)
    return np.asarray(np.log(r) + 0.5 * np.log(2.0 * g) - le - log_theta(a0, c), dtype=np.float64)


def log_mean_crack_speed(
    drop_height: ArrayLike,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float,
    hertz_constant: float,
) -> v.FloatArray:
    """Natural log of ⟨V⟩ (Eq 14), validated."""
    h = v.positive("drop_height", drop_height)
    return log_speed_coefficient(mass, radius, elastic_constant, alpha0, g, hertz_constant) + 0.3 * np.log(h)


def mean_crack_speed(
    drop_height: ArrayLike,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float | v.FloatArray:
    """Estimated mean peeling speed ``⟨V⟩ = a_max/τ = (R(2g)^(1/2)/(εθ)) h^(3/10)`` [m s^-1], Eq 14."""
    return v.scalar_or_array(
        np.exp(log_mean_crack_speed(drop_height, mass, radius, elastic_constant, alpha0, g, hertz_constant))
    )


def motor_work(
    drop_height: ArrayLike,
    mass: ArrayLike,
    alpha0: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """Energy available for the ejection ``W_motor = α0 M g h`` [J], Eq 13."""
    h = v.positive("drop_height", drop_height)
    m = v.positive("mass", mass)
    a0 = v.resilience(alpha0)
    return v.scalar_or_array(a0 * m * g * h)


def log_gamma(
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    kw: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> v.FloatArray:
    """Natural log of the drag coefficient Γ [ln J m^-β] of Eq 23.

    ``W_drag = Γ h^β`` with ``Γ = π ε² kw (R (2g)^(1/2) / (εθ))^n`` and
    ``β = (4 + 3n)/10`` (Eqs 16, 23).
    """
    nn = v.exponent_n(n)
    kwv = v.positive("kw", kw)
    log_speed_coef = log_speed_coefficient(mass, radius, elastic_constant, alpha0, g, hertz_constant)
    le = log_epsilon(mass, radius, elastic_constant, alpha0, g)
    return np.asarray(np.log(np.pi) + 2.0 * le + np.log(kwv) + nn * log_speed_coef, dtype=np.float64)


def drag_work(
    drop_height: ArrayLike,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    kw: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float | v.FloatArray:
    """Interfacial dissipation during ejection [J], Eq 16.

    ``W_drag = k w π a_max² ⟨V⟩^n = π ε² kw (R(2g)^(1/2)/(εθ))^n h^((4+3n)/10)``.

    Parameters
    ----------
    drop_height
        h [m].
    mass
        M [kg].
    radius
        R [m].
    elastic_constant
        K [Pa].
    alpha0
        α0 [1].
    n
        Crack-kinetics exponent [1].
    kw
        ⟨k·w⟩ [J m^-(2+n) s^n].
    g
        Gravity [m s^-2].
    hertz_constant
        The 3.29 of Eq 11.
    """
    h = v.positive("drop_height", drop_height)
    nn = v.exponent_n(n)
    lg = log_gamma(mass, radius, elastic_constant, alpha0, nn, kw, g, hertz_constant)
    return v.scalar_or_array(np.exp(lg + (4.0 + 3.0 * nn) / 10.0 * np.log(h)))
