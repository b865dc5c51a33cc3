"""Kinetics of adherence: the crack drag law, Eqs 6-7.

``G − w = w Φ(a_T, V)`` (Eq 6) with ``Φ = k V^n`` (Eq 7).  Φ is dimensionless,
so k has units [m^-n s^n] and V is in [m s^-1].

Adhesive (JKR) contact of a rigid sphere on an elastic half-space, Eqs 1-5.

All functions are vectorised and SI: lengths [m], loads [N], moduli [Pa],
energies per area [J m^-2].

Corrections to the paper's printed text
---------------------------------------
* Eq 3 is printed ``δ = a²/R − 2(a²K − PR)/3aKR``.  The bracket then mixes
  ``a²K`` [N] with ``PR`` [N m] and is dimensionally wrong.  The JKR
  penetration is ``δ = a²/R − 2(a³K − PR)/(3aKR) = a²/(3R) + 2P/(3aK)``
  (Johnson, Kendall & Roberts 1971; Maugis & Barquins 1978), i.e. ``a³``.
* Eq 4, ``G = (1/2)(1 − ν²) K_I²/E`` with ``K_I = (P1 − P)/(4πa³)^(1/2)`` and
  ``(1 − ν²)/E = 4/(3K)``, gives ``G = (P1 − P)²/(6πKa³) = (P1 − P)²/(6πRP1)``,
  which is Eq 5 as printed (checked, no correction).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.diagnostics import DomainError


def elastic_constant(young_modulus: ArrayLike, poisson: ArrayLike) -> float | v.FloatArray:
    """Elastic constant ``K = (4/3) E / (1 − ν²)`` [Pa] (text before Eq 1).

    Parameters
    ----------
    young_modulus
        Young's modulus E [Pa], > 0.
    poisson
        Poisson's ratio ν [1], in (−1, 0.5].

    Returns
    -------
    float or ndarray
        K [Pa].  The paper's E = 0.89 MPa, ν = 0.5 gives K = 1.582 MPa.
    """
    e = v.positive("young_modulus", young_modulus)
    nu = v.poisson_ratio(poisson)
    return v.scalar_or_array(4.0 / 3.0 * e / (1.0 - nu**2))


def pull_off_load(radius: ArrayLike, w: ArrayLike) -> float | v.FloatArray:
    """JKR pull-off load under fixed load, ``P = −(3/2) π w R`` [N].

    Parameters
    ----------
    radius
        Sphere radius R [m].
    w
        Dupré energy of adhesion [J m^-2], >= 0.
    """
    r = v.positive("radius", radius)
    ww = v.non_negative("w", w)
    return v.scalar_or_array(-1.5 * np.pi * ww * r)


def contact_radius(
    load: ArrayLike, radius: ArrayLike, elastic_constant: ArrayLike, w: ArrayLike
) -> float | v.FloatArray:
    """Equilibrium JKR contact radius a under load P [m], Eq 1.

    ``a³ = (R/K) [P + 3πwR + sqrt(6πwRP + (3πwR)²)]``.

    Parameters
    ----------
    load
        Applied load P [N] (negative is tensile), >= the pull-off load −(3/2)πwR.
    radius
        Sphere radius R [m].
    elastic_constant
        K [Pa].
    w
        Dupré energy [J m^-2], >= 0.  ``w = 0`` is the Hertz contact.
    """
    p = v.finite("load", load)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    ww = v.non_negative("w", w)
    c = 3.0 * np.pi * ww * r
    disc = 2.0 * c * p + c**2
    # A tiny negative discriminant at the pull-off point is rounding, not physics.
    tol = 1e-12 * np.maximum(c**2, 1e-300)
    if np.any(disc < -tol):
        raise DomainError("load", "is below the JKR pull-off load -(3/2)πwR: no contact exists")
    a3 = r / k * (p + c + np.sqrt(np.maximum(disc, 0.0)))
    if np.any(a3 < 0):
        raise DomainError("load", "must be >= 0 for a non-adhesive (w = 0) contact")
    return v.scalar_or_array(np.cbrt(a3))


def apparent_load(contact_radius: ArrayLike, radius: ArrayLike, elastic_constant: ArrayLike) -> float | v.FloatArray:
    """Apparent (Hertzian) load ``P1 = a³K/R`` [N], Eq 2."""
    a = v.non_negative("contact_radius", contact_radius)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    return v.scalar_or_array(a**3 * k / r)


def penetration(
    contact_radius: ArrayLike, load: ArrayLike, radius: ArrayLike, elastic_constant: ArrayLike
) -> float | v.FloatArray:
    """Elastic penetration δ of the sphere [m], Eq 3 (corrected).

    ``δ = a²/R − 2(a³K − PR)/(3aKR) = a²/(3R) + 2P/(3aK)``.  The paper prints
    ``a²K`` where ``a³K`` is meant (see the module docstring).
    """
    a = v.positive("contact_radius", contact_radius)
    p = v.finite("load", load)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    return v.scalar_or_array(a**2 / r - 2.0 * (a**3 * k - p * r) / (3.0 * a * k * r))


def load_from_penetration(
    contact_radius: ArrayLike, penetration: ArrayLike, radius: ArrayLike, elastic_constant: ArrayLike
) -> float | v.FloatArray:
    """Load P on a contact of radius a at penetration δ [N] (Eq 3 solved for P).

    ``P = K (3aδ/2 − a³/(2R))``: a Hertz contact plus a flat punch of radius a.
    """
    a = v.non_negative("contact_radius", contact_radius)
    d = v.finite("penetration", penetration)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    return v.scalar_or_array(k * (1.5 * a * d - a**3 / (2.0 * r)))


def energy_release_rate(apparent_load: ArrayLike, load: ArrayLike, radius: ArrayLike) -> float | v.FloatArray:
    """Strain energy release rate ``G = (P1 − P)²/(6πRP1)`` [J m^-2], Eq 5."""
    p1 = v.positive("apparent_load", apparent_load)
    p = v.finite("load", load)
    r = v.positive("radius", radius)
    return v.scalar_or_array((p1 - p) ** 2 / (6.0 * np.pi * r * p1))


def energy_release_rate_at_radius(
    contact_radius: ArrayLike, load: ArrayLike, radius: ArrayLike, elastic_constant: ArrayLike
) -> float | v.FloatArray:
    """G of a contact of radius a under load P [J m^-2], Eqs 2 and 5 combined.

    ``G = (a³K/R − P)²/(6πKa³)``.
    """
    a = v.positive("contact_radius", contact_radius)
    p = v.finite("load", load)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    p1 = a**3 * k / r
    return v.scalar_or_array((p1 - p) ** 2 / (6.0 * np.pi * k * a**3))


def energy_release_rate_at_penetration(
    contact_radius: ArrayLike, penetration: ArrayLike, radius: ArrayLike, elastic_constant: ArrayLike
) -> float | v.FloatArray:
    """G of a contact of radius a at penetration δ [J m^-2], Eqs 3 and 5 combined.

    ``G = (3K/(8πa)) (a²/R − δ)²``, the displacement-controlled form
    (``= E*(δ − a²/R)²/(2πa)`` with ``E* = 3K/4``).
    """
    a = v.positive("contact_radius", contact_radius)
    d = v.finite("penetration", penetration)
    r = v.positive("radius", radius)
    k = v.positive("elastic_constant", elastic_constant)
    return v.scalar_or_array(3.0 * k / (8.0 * np.pi * a) * (a**2 / r - d) ** 2)


def drag_function(speed: ArrayLike, k: ArrayLike, n: ArrayLike) -> float | v.FloatArray:
    """Dimensionless drag ``Φ = k V^n`` [1], Eq 7.

    Parameters
    ----------
    speed
        Crack speed V [m s^-1], >= 0.
    k
        Prefactor [m^-n s^n], > 0.
    n
        Exponent [1], 0 < n < 2.
    """
    vv = v.non_negative("speed", speed)
    kk = v.positive("k", k)
    nn = v.exponent_n(n)
    return v.scalar_or_array(kk * vv**nn)


def driving_energy(speed: ArrayLike, w: ArrayLike, k: ArrayLike, n: ArrayLike) -> float | v.FloatArray:
    """Energy release rate that drives a crack at speed V, ``G = w (1 + k V^n)`` [J m^-2], Eq 6."""
    ww = v.positive("w", w)
    return v.scalar_or_array(ww * (1.0 + np.asarray(drag_function(speed, k, n))))


def crack_speed(g: ArrayLike, w: ArrayLike, k: ArrayLike, n: ArrayLike) -> float | v.FloatArray:
    """Crack (peeling) speed V solving ``G − w = w k V^n`` [m s^-1], Eqs 6-7 inverted.

    ``V = ((G/w − 1)/k)^(1/n)`` for G > w; the edge is pinned (V = 0) for G <= w.
    Evaluated in log space because 1/n is large for small n.

    Parameters
    ----------
    g
        Strain energy release rate G [J m^-2], >= 0.
    w
        Dupré energy [J m^-2], > 0.
    k
        Prefactor [m^-n s^n], > 0.
    n
        Exponent [1], 0 < n < 2.
    """
    gg = v.non_negative("G", g)
    ww = v.positive("w", w)
    kk = v.positive("k", k)
    nn = v.exponent_n(n)
    excess = gg / ww - 1.0
    out = np.zeros(np.broadcast(gg, ww, kk, nn).shape)
    moving = np.broadcast_to(excess > 0, out.shape)
    if np.any(moving):
        ex = np.broadcast_to(excess, out.shape)[moving]
        kb = np.broadcast_to(kk, out.shape)[moving]
        nb = np.broadcast_to(nn, out.shape)[moving]
        out[moving] = np.exp((np.log(ex) - np.log(kb)) / nb)
    return v.scalar_or_array(out)
