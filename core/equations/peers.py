"""The peers' sticking criteria: the elastic-adhesive threshold of Thornton & Ning (1998).

DEM codes (LAMMPS, LIGGGHTS, MercuryDPM) decide whether an adhesive sphere sticks with the
purely elastic JKR criterion of

    C. Thornton and Z. Ning, "A theoretical model for the stick/bounce behaviour of
    adhesive, elastic-plastic spheres", Powder Technology 99 (1998) 154-162.

A sphere arriving at ``v`` on a JKR contact keeps ``v'² = v² − v_s²`` when it leaves, the
difference being the work of the tensile (neck) part of the JKR curve that the snap-off
leaves behind.  It sticks below the sticking velocity

    ``v_s = 1.84 (w⁵ / (ρ³ E*² R⁵))^(1/6)``,   ``e(v) = (1 − (v_s/v)²)^(1/2)`` for v > v_s.

Conventions (the thing to check when comparing with other codes)
----------------------------------------------------------------
* **Γ = w.** Thornton & Ning's Γ is the Dupré work of adhesion ``w`` (J m^-2), the one whose
  JKR pull-off load is ``1.5 π w R`` (:func:`reboundfit.equations.contact.pull_off_load`),
  not the surface energy of one face (``w = 2γ`` for like surfaces).  This is not taken on
  trust: integrating the JKR load-penetration curve (Eqs 1-3 of the paper, with
  ``P_c = 1.5 π w R``) from the snap-in at δ = 0 down to the fixed-grip snap-off at
  ``a = a0/36^(1/3)`` gives the lost work ``W_s = 7.0922 (w⁵R⁴/E*²)^(1/3)`` -- Thornton & Ning's
  7.09 -- and ``(1/2) M v_s² = W_s`` with ``M = (4/3)πR³ρ`` gives ``(2·7.0922/(4π/3))^(1/2)
  = 1.8401``, their 1.84.  ``tests/test_equations_viscoelastic.py`` repeats the integration.
  With Γ = γ (half of w) both constants would be off by 2^(5/3) and 2^(5/6).
* **E* = E/(1 − ν²).** Thornton & Ning's ``1/E* = (1 − ν1²)/E1 + (1 − ν2²)/E2``; the steel
  indenter is rigid beside rubber, so ``E* = E/(1 − ν²)`` (= 3K/4 with the paper's K).
* **R and ρ.** For a sphere on a flat ``R* = R`` and ``m* = M``.  The paper's projectiles are
  not uniform spheres, so ``ρ = M/((4/3)πR³)`` is the *effective* density of the indenter,
  built from its mass M and its radius of curvature R; it is what makes ``(4/3)πR³ρ = M``
  in the energy balance above.  For a uniform steel ball it is the steel's density.
* **w of the paper's rubber** is ``⟨k·w⟩/k`` (see :mod:`reboundfit.params`): the threshold uses
  the equilibrium (zero-speed) Dupré energy, since the elastic JKR criterion has no crack-speed
  dependence.  That is why it is 10⁵-10⁶ times lower than the paper's Eq 17 for Table I.

The prefactors are kept as Thornton & Ning print them (1.84, 7.09); the exact integral
values are given beside them.  Everything is SI and vectorised; ``v_s`` and ``v_s²/(2g)`` are
evaluated in log space (the powers 5/6 and 5/3 of small numbers).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.units import STANDARD_GRAVITY

#: Thornton & Ning's (1998) prefactor of the sticking velocity [1].
THORNTON_NING_STICKING_FACTOR: float = 1.84

#: Thornton & Ning's (1998) prefactor of the work lost to the JKR neck,
#: ``W_s = 7.09 (w⁵ R⁴ / E*²)^(1/3)`` [1].
THORNTON_NING_SEPARATION_FACTOR: float = 7.09

#: The same prefactor from the integral of the JKR curve with ``P_c = 1.5πwR`` (to 5 digits;
#: the test recomputes it): 7.0922, whence ``(2·7.0922/(4π/3))^(1/2)`` = 1.8401.
JKR_SEPARATION_FACTOR_INTEGRATED: float = 7.0922


def reduced_modulus(young_modulus: ArrayLike, poisson: ArrayLike) -> float | v.FloatArray:
    """Contact modulus of a rigid indenter on the rubber, ``E* = E/(1 − ν²)`` [Pa].

    Thornton & Ning's ``1/E* = Σ (1 − νi²)/Ei`` with the steel taken as rigid; it is ``3K/4``
    with the paper's ``K = (4/3)E/(1 − ν²)``.

    Parameters
    ----------
    young_modulus
        Young's modulus E of the rubber [Pa], > 0.
    poisson
        Poisson's ratio ν of the rubber [1], in (−1, 0.5].
    """
    e = v.positive("young_modulus", young_modulus)
    nu = v.poisson_ratio(poisson)
    return v.scalar_or_array(e / (1.0 - nu**2))


def effective_density(radius: ArrayLike, mass: ArrayLike) -> float | v.FloatArray:
    """Effective density of an indenter, ``ρ = M/((4/3)πR³)`` [kg m^-3].

    Parameters
    ----------
    radius
        Radius of curvature R of the tip [m], > 0.
    mass
        Mass M [kg], > 0.
    """
    r = v.positive("radius", radius)
    m = v.positive("mass", mass)
    return v.scalar_or_array(m / (4.0 / 3.0 * np.pi * r**3))


def log_thornton_ning_sticking_velocity(
    w: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: ArrayLike,
) -> float | v.FloatArray:
    """Natural log of the sticking velocity v_s [ln m s^-1]; see :func:`thornton_ning_sticking_velocity`.

    Needs ``w > 0`` (the log of a zero threshold is −∞).
    """
    ww = v.positive("w", w)
    r = v.positive("radius", radius)
    m = v.positive("mass", mass)
    es = v.positive("reduced_modulus", reduced_modulus)
    log_rho = np.log(m) - np.log(4.0 / 3.0 * np.pi) - 3.0 * np.log(r)
    return v.scalar_or_array(
        math.log(THORNTON_NING_STICKING_FACTOR)
        + (5.0 * np.log(ww) - 3.0 * log_rho - 2.0 * np.log(es) - 5.0 * np.log(r)) / 6.0
    )


def thornton_ning_sticking_velocity(
    w: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: ArrayLike,
) -> float | v.FloatArray:
    """Elastic-adhesive sticking velocity ``v_s = 1.84 (w⁵/(ρ³E*²R⁵))^(1/6)`` [m s^-1].

    Thornton & Ning (1998), from ``(1/2) M v_s² = W_s = 7.09 (w⁵R⁴/E*²)^(1/3)``, with
    ``ρ = M/((4/3)πR³)``.  Γ = w, the Dupré energy whose JKR pull-off load is ``1.5πwR``
    (module docstring).  Equivalently ``v_s = (2 W_s/M)^(1/2)``.

    Parameters
    ----------
    w
        Dupré work of adhesion [J m^-2], >= 0 (``⟨k·w⟩/k`` for the paper's rubber); w = 0 gives 0.
    radius
        Radius of curvature R of the indenter [m], > 0.
    mass
        Mass M of the indenter [kg], > 0.
    reduced_modulus
        ``E* = E/(1 − ν²)`` [Pa], > 0 (:func:`reduced_modulus`).

    Returns
    -------
    float or ndarray
        v_s [m s^-1].  Ball 3 of Table I on the paper's rubber: 1.58 mm/s.

    Raises
    ------
    DomainError
        Naming the parameter out of its domain.
    """
    ww, lv = _log_sticking_velocity_or_zero(w, radius, mass, reduced_modulus)
    return v.scalar_or_array(np.where(ww > 0, np.exp(lv), 0.0))


def thornton_ning_separation_energy(
    w: ArrayLike,
    radius: ArrayLike,
    reduced_modulus: ArrayLike,
) -> float | v.FloatArray:
    """Work lost to the JKR neck in one elastic impact, ``W_s = 7.09 (w⁵R⁴/E*²)^(1/3)`` [J].

    Thornton & Ning (1998); the 7.09 is the integral of the tensile part of the JKR
    load-penetration curve with ``P_c = 1.5πwR`` (Γ = w), see the module docstring.

    Parameters
    ----------
    w
        Dupré work of adhesion [J m^-2], >= 0.
    radius
        Radius of curvature R [m], > 0.
    reduced_modulus
        ``E* = E/(1 − ν²)`` [Pa], > 0.
    """
    ww = v.non_negative("w", w)
    r = v.positive("radius", radius)
    es = v.positive("reduced_modulus", reduced_modulus)
    return v.scalar_or_array(THORNTON_NING_SEPARATION_FACTOR * np.cbrt(ww**5 * r**4 / es**2))


def thornton_ning_critical_height(
    w: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: ArrayLike,
    g: float = STANDARD_GRAVITY,
) -> float | v.FloatArray:
    """Drop height equivalent to the sticking velocity, ``h_TN = v_s²/(2g)`` [m].

    Below it the ball sticks by the Thornton & Ning (1998) criterion; the counterpart of the
    paper's h_c of Eq 17.  Parameters as :func:`thornton_ning_sticking_velocity`, plus

    Parameters
    ----------
    g
        Gravity [m s^-2], > 0.

    Returns
    -------
    float or ndarray
        h_TN [m].  Ball 3 of Table I on the paper's rubber: 0.13 µm.
    """
    gg = float(v.positive("g", g))
    ww, lv = _log_sticking_velocity_or_zero(w, radius, mass, reduced_modulus)
    return v.scalar_or_array(np.where(ww > 0, np.exp(2.0 * lv - math.log(2.0 * gg)), 0.0))


def thornton_ning_restitution(speed: ArrayLike, sticking_velocity: ArrayLike) -> float | v.FloatArray:
    """Elastic-adhesive coefficient of restitution ``e = (1 − (v_s/v)²)^(1/2)`` for v > v_s, else 0 [1].

    Thornton & Ning (1998) for a perfectly elastic adhesive sphere: the rebound keeps the
    kinetic energy less the separation work ``W_s = (1/2) M v_s²``.  The ball sticks (e = 0)
    at and below v_s, and at v = 0.

    Parameters
    ----------
    speed
        Impact speed v [m s^-1], >= 0.
    sticking_velocity
        v_s [m s^-1], >= 0 (:func:`thornton_ning_sticking_velocity`).
    """
    vv = v.non_negative("speed", speed)
    vs = v.non_negative("sticking_velocity", sticking_velocity)
    vv, vs = np.broadcast_arrays(vv, vs)
    bounces = vv > vs
    ratio = np.where(bounces, vs / np.where(bounces, vv, 1.0), 1.0)
    # (1 − r)(1 + r) rather than 1 − r² keeps the digits just above v_s
    return v.scalar_or_array(np.where(bounces, np.sqrt((1.0 - ratio) * (1.0 + ratio)), 0.0))


def _log_sticking_velocity_or_zero(
    w: ArrayLike, radius: ArrayLike, mass: ArrayLike, reduced_modulus: ArrayLike
) -> tuple[v.FloatArray, v.FloatArray]:
    """Validate and broadcast ``w`` and ln v_s, the latter finite (and unused) where w = 0."""
    ww = v.non_negative("w", w)
    r = v.positive("radius", radius)
    m = v.positive("mass", mass)
    es = v.positive("reduced_modulus", reduced_modulus)
    ww, r, m, es = np.broadcast_arrays(ww, r, m, es)
    lv = np.asarray(log_thornton_ning_sticking_velocity(np.where(ww > 0, ww, 1.0), r, m, es))
    return ww, lv
