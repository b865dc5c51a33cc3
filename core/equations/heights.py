"""Rebound heights: Eqs 18, 20, 22-23 and the master curve, Eq 25.

Correction to the paper's printed text
--------------------------------------
Eq 22 is printed ``Mgh' = α0Mgh − α0Mg h_c h^((4+3n)/10)``, which is not a length
times a force (``h_c h^β`` is m^(1+β)).  Eliminating Γ between Eqs 20 and 21 gives
``Mgh' = α0Mgh − α0Mg h_c^(1−β) h^β``, i.e. ``Γ = α0 M g h_c^(1−β)`` (Eq 24), which is
also what Eq 25 requires.  The exponent ``1 − β = (6−3n)/10`` was lost.

The critical release altitude h_c below which the ball sticks, Eq 17.

``W_motor = W_drag`` (Eqs 13, 16; the surface term wS is neglected since k >> 1)
gives ``h_c = (A/B)^(10/(6−3n))`` with

``A = ((2/3.29)(225/256)^(1/5))^n (5/2)^((2−n)/5) R^((4+3n)/5) (2g)^(n/2) π kw``
``B = (Mg)^((3+n)/5) K^((2−n)/5) α0^((8−n)/10)``.

Checked dimensionally: A/B has units m^((6−3n)/10), so h_c is a length; and
re-derived from Eqs 13-16 (the α0 exponent (8−n)/10 collects α0 from ε and θ).
The exponent 10/(6−3n) reaches 33 at n = 1.9, so everything is done in log space.

Exponent relations: ψ ↔ n (Eq 19) and β ↔ n (Eqs 24-26).

For geometrically similar balls (M ∝ R³), A/B ∝ R^−1 in Eq 17 and
``h_c ∝ R^ψ`` with ``ψ = −10/(6−3n)`` (Eq 19).  The master curve has slope
``β = (4+3n)/10`` (Eq 26).  All quantities are dimensionless.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.diagnostics import DomainError
from reboundfit.equations.impact import log_gamma
from reboundfit.units import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY


def log_a_coefficient(
    radius: ArrayLike,
    n: ArrayLike,
    kw: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> v.FloatArray:
    """Natural log of A of Eq 17 [ln of J m^((n−12)/10)]."""
    r = v.positive("radius", radius)
    nn = v.exponent_n(n)
    kwv = v.positive("kw", kw)
    c = v.positive("hertz_constant", hertz_constant)
    out: v.FloatArray = (
        nn * (np.log(2.0 / c) + 0.2 * np.log(225.0 / 256.0))
        + (2.0 - nn) / 5.0 * np.log(2.5)
        + (4.0 + 3.0 * nn) / 5.0 * np.log(r)
        + nn / 2.0 * np.log(2.0 * g)
        + np.log(np.pi)
        + np.log(kwv)
    )
    return out


def log_b_coefficient(
    mass: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> v.FloatArray:
    """Natural log of B of Eq 17 [ln of N m^((2n−4)/5)]."""
    m = v.positive("mass", mass)
    k = v.positive("elastic_constant", elastic_constant)
    a0 = v.resilience(alpha0)
    nn = v.exponent_n(n)
    return (3.0 + nn) / 5.0 * np.log(m * g) + (2.0 - nn) / 5.0 * np.log(k) + (8.0 - nn) / 10.0 * np.log(a0)


def log_critical_height(
    *,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    kw: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float | v.FloatArray:
    """Natural log of h_c [ln m], Eq 17.  Finite for any valid input.

    Keyword-only (the arguments are easily confused in order), mass before radius as in
    :mod:`~reboundfit.equations.impact`.

    Parameters
    ----------
    mass
        M [kg].
    radius
        Radius of curvature R [m] (half the diameter of curvature of Table I).
    elastic_constant
        K [Pa].
    alpha0
        α0 [1], in (0, 1].
    n
        Exponent [1], in (0, 2).
    kw
        ⟨k·w⟩ [J m^-(2+n) s^n].
    g
        Gravity [m s^-2].
    hertz_constant
        The 3.29 of Eqs 11 and 17; ``HERTZ_CONSTANT_EXACT`` for the exact Hertz time.
    """
    nn = v.exponent_n(n)
    la = log_a_coefficient(radius, nn, kw, g, hertz_constant)
    lb = log_b_coefficient(mass, elastic_constant, alpha0, nn, g)
    return v.scalar_or_array(10.0 / (6.0 - 3.0 * nn) * (la - lb))


def critical_height(
    *,
    mass: ArrayLike,
    radius: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    kw: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float | v.FloatArray:
    """Critical release altitude ``h_c = (A/B)^(10/(6−3n))`` [m], Eq 17.

    See :func:`log_critical_height` for the parameters (keyword-only).

    Raises
    ------
    DomainError
        If h_c over- or underflows a double (its log is still available).
    """
    lh = np.asarray(
        log_critical_height(
            mass=mass,
            radius=radius,
            elastic_constant=elastic_constant,
            alpha0=alpha0,
            n=n,
            kw=kw,
            g=g,
            hertz_constant=hertz_constant,
        )
    )
    if np.any(lh > 709.0) or np.any(lh < -744.0):
        raise DomainError("h_c", f"ln h_c = {np.ravel(lh)[0]:.4g} is outside the double range; use log_critical_height")
    return v.scalar_or_array(np.exp(lh))


def log_kw_from_critical_height(
    *,
    critical_height: float,
    mass: float,
    radius: float,
    elastic_constant: float,
    alpha0: float,
    n: float,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float:
    """ln⟨k·w⟩ [ln of J m^-(2+n) s^n] that gives the critical height h_c [m]: Eq 17 inverted in log space.

    ``ln⟨k·w⟩ = (6−3n)/10 · ln h_c − ln A(⟨k·w⟩ = 1) + ln B``; see :func:`log_critical_height` for
    the other parameters.
    """
    log_a1 = log_a_coefficient(radius, n, 1.0, g, hertz_constant)
    log_b = log_b_coefficient(mass, elastic_constant, alpha0, n, g)
    return float((6.0 - 3.0 * n) / 10.0 * math.log(critical_height) - log_a1 + log_b)


def a_coefficient(
    radius: ArrayLike,
    n: ArrayLike,
    kw: ArrayLike,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
) -> float | v.FloatArray:
    """Return a of Eq 17 [J m^((n−12)/10)]; prefer :func:`log_a_coefficient` for extreme inputs."""
    return v.scalar_or_array(np.exp(log_a_coefficient(radius, n, kw, g, hertz_constant)))


def b_coefficient(
    mass: ArrayLike,
    elastic_constant: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """B of Eq 17 [N m^((2n−4)/5)]; prefer :func:`log_b_coefficient` for extreme inputs."""
    return v.scalar_or_array(np.exp(log_b_coefficient(mass, elastic_constant, alpha0, n, g)))


def psi_from_n(n: ArrayLike) -> float | v.FloatArray:
    """``ψ = −10/(6−3n)``, the log-log slope of h_c against diameter, Eq 19."""
    nn = v.exponent_n(n)
    return v.scalar_or_array(-10.0 / (6.0 - 3.0 * nn))


def critical_exponent(n: ArrayLike) -> float | v.FloatArray:
    """``10/(6−3n)``, the exponent of A/B in Eq 17 (h_c = (A/B)^(10/(6−3n))); ψ = −10/(6−3n) of Eq 19."""
    nn = v.exponent_n(n)
    return v.scalar_or_array(10.0 / (6.0 - 3.0 * nn))


def n_from_psi(psi: ArrayLike) -> float | v.FloatArray:
    """Invert Eq 19: ``n = 2 + 10/(3ψ)``.

    ψ must be below −5/3 (n > 0); the paper's ψ = −2.28 gives n = 0.54.
    """
    p = v.finite("psi", psi)
    if np.any(p >= -5.0 / 3.0):
        raise DomainError("psi", f"must be < -5/3 for 0 < n < 2, got {np.ravel(p)[0]:g}")
    return v.scalar_or_array(2.0 + 10.0 / (3.0 * p))


def beta_from_n(n: ArrayLike) -> float | v.FloatArray:
    """``β = (4+3n)/10``, Eq 26."""
    nn = v.exponent_n(n)
    return v.scalar_or_array((4.0 + 3.0 * nn) / 10.0)


def n_from_beta(beta: ArrayLike) -> float | v.FloatArray:
    """Invert Eq 26: ``n = (10β − 4)/3``.  β = 0.564 gives n = 0.547.

    β must lie in (0.4, 1.0) for 0 < n < 2.
    """
    b = v.finite("beta", beta)
    if np.any((b <= 0.4) | (b >= 1.0)):
        raise DomainError("beta", f"must satisfy 0.4 < beta < 1 for 0 < n < 2, got {np.ravel(b)[0]:g}")
    return v.scalar_or_array((10.0 * b - 4.0) / 3.0)


def gamma_from_critical_height(
    critical_height: ArrayLike,
    mass: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """Γ of Eq 23 from h_c, ``Γ = α0 M g h_c^(1−β)`` [J m^-β], Eq 24."""
    hc = v.positive("critical_height", critical_height)
    m = v.positive("mass", mass)
    a0 = v.resilience(alpha0)
    b = np.asarray(beta_from_n(n), dtype=np.float64)
    return v.scalar_or_array(a0 * m * g * np.exp((1.0 - b) * np.log(hc)))


def rebound_height(
    drop_height: ArrayLike,
    critical_height: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
) -> float | v.FloatArray:
    """Rebound height ``h' = α0 h − α0 h_c^(1−β) h^β`` for h > h_c, else 0 [m], Eq 22.

    Written ``h' = −α0 h expm1((1−β) ln(h_c/h))`` so that it stays accurate just
    above h_c (h = h_c(1 + 1e−12) gives a relative error ~1e−4 from the input's
    own rounding, not 1) and for h >> h_c.

    Parameters
    ----------
    drop_height
        h [m], > 0.
    critical_height
        h_c [m], > 0.
    alpha0
        α0 [1].
    n
        Exponent [1]; β = (4+3n)/10.
    """
    h = v.positive("drop_height", drop_height)
    hc = v.positive("critical_height", critical_height)
    a0 = v.resilience(alpha0)
    b = np.asarray(beta_from_n(n))
    log_ratio = np.log(hc) - np.log(h)
    out = -a0 * h * np.expm1((1.0 - b) * np.minimum(log_ratio, 0.0))
    return v.scalar_or_array(np.where(log_ratio < 0.0, out, 0.0))


def eq22_rebound_unclipped(drop_height: float, critical_height: float, alpha0: float, n: float) -> float:
    """Eq 22 continued below h_c: ``h' = −α0 h expm1((6−3n)/10 · ln(h_c/h))`` [m], negative for h < h_c.

    The model of one clean bounce in the joint fit's residuals (a bounce that the model says
    should have stuck gets a negative h'); :func:`rebound_height` is the physical, clipped and
    vectorised form.  Scalars, no validation: the joint fit calls it per observation with inputs
    inside its bounds.
    """
    return (
        -alpha0 * drop_height * math.expm1((6.0 - 3.0 * n) / 10.0 * (math.log(critical_height) - math.log(drop_height)))
    )


def rebound_height_energy(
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
    """Rebound height from the energy balance ``h' = (W_motor − W_drag)/Mg`` [m], Eqs 18, 20.

    Zero where ``W_drag >= W_motor`` (the ball sticks).  Parameters as in
    :func:`reboundfit.equations.impact.drag_work`.
    """
    h = v.positive("drop_height", drop_height)
    m = v.positive("mass", mass)
    a0 = v.resilience(alpha0)
    nn = v.exponent_n(n)
    lg = log_gamma(m, radius, elastic_constant, a0, nn, kw, g, hertz_constant)
    return v.scalar_or_array(_rebound_from_log_gamma(h, m, lg, a0, (4.0 + 3.0 * nn) / 10.0, g))


def master_curve(
    reduced_height: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
) -> float | v.FloatArray:
    """Master curve ``(α0 h − h')/h_c = α0 (h/h_c)^β`` [1], Eq 25.

    Parameters
    ----------
    reduced_height
        h/h_c [1], > 0.
    alpha0
        α0 [1].
    n
        Exponent [1]; β = (4+3n)/10 (Eq 26).
    """
    x = v.positive("reduced_height", reduced_height)
    a0 = v.resilience(alpha0)
    b = np.asarray(beta_from_n(n))
    return v.scalar_or_array(a0 * np.exp(b * np.log(x)))


def rebound_height_gamma(
    drop_height: ArrayLike,
    mass: ArrayLike,
    gamma: ArrayLike,
    alpha0: ArrayLike,
    n: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """Rebound height from ``M g h' = α0 M g h − Γ h^β`` [m], Eq 23; 0 where the ball sticks.

    Parameters
    ----------
    drop_height
        h [m].
    mass
        M [kg].
    gamma
        Γ [J m^-β] (Eq 24: ``Γ = α0 M g h_c^(1−β)``).
    alpha0
        α0 [1].
    n
        Exponent [1]; β = (4+3n)/10.
    g
        Gravity [m s^-2].
    """
    h = v.positive("drop_height", drop_height)
    m = v.positive("mass", mass)
    gam = v.positive("gamma", gamma)
    a0 = v.resilience(alpha0)
    b = np.asarray(beta_from_n(n))
    return v.scalar_or_array(_rebound_from_log_gamma(h, m, np.asarray(np.log(gam), dtype=np.float64), a0, b, g))


def _rebound_from_log_gamma(
    h: v.FloatArray, m: v.FloatArray, log_gamma_: v.FloatArray, a0: v.FloatArray, beta: v.FloatArray, g: float
) -> v.FloatArray:
    """H' [m] of Eqs 20/23 from ln Γ; arguments already validated, 0 where the ball sticks."""
    # h'/(α0 h) = 1 − Γ h^(β−1)/(α0 M g): evaluate the ratio in log space.
    log_frac = log_gamma_ + (beta - 1.0) * np.log(h) - np.log(a0 * m * g)
    out = -a0 * h * np.expm1(np.minimum(log_frac, 0.0))
    return np.where(log_frac < 0.0, out, 0.0)


def alpha0_power_law(
    alpha0: ArrayLike, m: float, v_ref: float, drop_height: ArrayLike, g: float = STANDARD_GRAVITY
) -> v.FloatArray:
    """Rate-dependent resilience ``α0(v) = α0·(v/v_ref)^m`` at the impact speed v = sqrt(2 g h) [1].

    Not in the paper (whose α0 is one number): the model beside the viscoelastic one for a bulk
    resilience that rises (m > 0) or falls (m < 0) with impact speed (``rebound fit --alpha0 power``).

    Parameters
    ----------
    alpha0
        α0 at the reference speed v_ref [1].
    m
        Exponent [1].
    v_ref
        Reference impact speed [m s^-1], > 0.
    drop_height
        h [m], > 0.
    """
    h = v.positive("drop_height", drop_height)
    vr = float(v.positive("v_ref", v_ref))
    return np.asarray(np.asarray(alpha0, dtype=np.float64) * (np.sqrt(2.0 * g * h) / vr) ** float(m), dtype=np.float64)


def critical_height_power_alpha0(
    critical_height_at_vref: ArrayLike, n: float, m: float, v_ref: float, g: float = STANDARD_GRAVITY
) -> v.FloatArray:
    """h_c [m] of Eq 17 evaluated with α0(v_c), v_c = sqrt(2 g h_c), for ``α0(v) = α0 (v/v_ref)^m``.

    Eq 17 at a resilience α0' reads ``ln h_c = e (D − k ln α0')`` with e = 10/(6−3n), k = (8−n)/10; with
    ``ln α0(v_c) = ln α0 + m (½ ln h_c + L)``, L = ½ ln 2g − ln v_ref, the fixed point is linear in ln h_c:
    ``ln h_c = (ln h_c0 − e k m L)/(1 + e k m/2)``, h_c0 = Eq 17 at α0 = α0(v_ref).  It needs
    1 + e k m/2 > 0 (m > −0.86 at n = 0.55).

    Parameters
    ----------
    critical_height_at_vref
        h_c0 [m]: Eq 17 with the constant α0 = α0(v_ref).
    n, m
        Crack-kinetics exponent [1] and the power of α0(v) [1].
    v_ref
        Reference impact speed [m s^-1].
    """
    hc0 = v.positive("critical_height", critical_height_at_vref)
    e = 10.0 / (6.0 - 3.0 * float(n))
    k = (8.0 - float(n)) / 10.0
    den = 1.0 + e * k * float(m) / 2.0
    if den <= 0:
        raise DomainError("m", f"Eq 17 at alpha0(v_c) has no solution for m = {m:g} (needs 1 + e k m/2 > 0)")
    big_l = 0.5 * math.log(2.0 * g) - math.log(float(v.positive("v_ref", v_ref)))
    return np.exp((np.log(hc0) - e * k * float(m) * big_l) / den)
