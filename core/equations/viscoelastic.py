"""Rate-dependent bulk loss: the viscoelastic Hertz contact, its restitution; the WLF shift of the crack law.

The paper takes the bulk resilience α0 as a constant.  In the quasi-static viscoelastic
theory of Kuwabara & Kono (1987) and Brilliantov, Spahn, Hertzsch & Pöschel (1996, Phys.
Rev. E 53, 5382) the normal force of a Hertz contact gains a dissipative term, and the
coefficient of normal restitution falls with the impact speed as ``1 − C1 β v^(1/5) + …``.

The force, for a rigid sphere on the rubber
-------------------------------------------
    ``F = (4/3) E* R^(1/2) (δ^(3/2) + (3/2) A δ^(1/2) dδ/dt)``,   ``E* = E/(1 − ν²)``.

Brilliantov et al. write ``F = (2Y R_eff^(1/2) / (3(1 − ν²))) (ξ^(3/2) + (3/2) A ξ^(1/2) dξ/dt)``
for two spheres *of the same material* (Y, ν): their contact modulus ``1/E* = 2(1 − ν²)/Y``
makes ``(4/3)E* = 2Y/(3(1 − ν²))``, so the two forms are one.  For a rigid steel ball on
rubber ``E* = E/(1 − ν²)`` and the prefactor is ``(4/3)E* R^(1/2) = K R^(1/2)``, K being the
paper's elastic constant; R_eff = R and the effective mass is M.  A [s] is the dissipative
constant (a combination of the rubber's two viscosities, Brilliantov et al. 1996).

The contact ends when F returns to zero, *before* δ = 0: on the way out the rubber surface
lags behind the ball, which leaves it with ``dδ/dt = −δ/((3/2)A)``.  An attractive force is
never applied (the Brilliantov/Pöschel convention, also in Müller & Pöschel 2011).

The characteristic parameter
----------------------------
With ``u = δ/δ0``, ``s = t v/δ0``, ``δ0 = (M v²/(K R^(1/2)))^(2/5)`` the equation of motion
``M d²δ/dt² = −F`` becomes ``u'' = −u^(1/2) (u + x² u')`` with ``u(0) = 0``, ``u'(0) = 1`` and the
single dimensionless number

    ``x² = β v^(1/5)``,   ``β = (3/2) A (K R^(1/2)/M)^(2/5)``   [β in m^(-1/5) s^(1/5)],

so e depends on v only through x² (Müller & Pöschel's ``v* = β^(1/2) v^(1/10)`` is x).

The Padé approximation
----------------------
Müller & Pöschel, "Collision of viscoelastic spheres: compact expressions for the coefficient
of normal restitution", Phys. Rev. E 84, 021302 (2011), give rational approximants of the
exact series ``e = 1 + Σ h_k x^k``.  The [1/4] approximant implemented here,

    ``e ≈ (1 + a1 x) / (1 + a1 x + b2 x² + b3 x³ + b4 x⁴)``,
    ``a1 = 0.501086, b2 = 1.15345, b3 = 0.577977, b4 = 0.532178``,

was NOT read in the paper's printed text (not reachable here): the coefficients are those of a
public script (``getA.py``, computing A "according to a [1/4] pade approximant (see PRE 84
021302 (2011))").  They are checked three ways, in ``tests/test_equations_viscoelastic.py``:
their Taylor series is ``1 − b2 x² + (a1 b2 − b3) x³ + …`` with ``b2`` = C1 = 1.15344 of
Schwager & Pöschel (1998) / Ramírez et al. (1999) (closed form :data:`C1`), a vanishing x³ term
(0.577978 − 0.577977) and an x⁴ term 0.79827 = (3/5)C1² = C2; and the integrated equation of
motion agrees within 0.3 % for x² <= 0.5 (e >= 0.60) and 1.2 % at x² = 1 (e = 0.39).  The
approximant overestimates e as x grows.  If the paper's own coefficients differ, only the
four constants below change.

The exact restitution
---------------------
:func:`restitution_reduced` (and :func:`restitution_exact`, with the Padé's signature) gives the
integrated e(x²) itself, from a master curve built once (:data:`MASTER_POINTS` integrations over
:data:`MASTER_X2_RANGE`, splined; within 1e-6 of :func:`integrate_reduced`).  The bulk-loss fit
(:mod:`reboundfit.fitting.variants`) uses it; the Padé remains the fast closed form of the
energy-balance fidelity of ``rebound simulate``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.diagnostics import DomainError

#: Numerator coefficient a1 of the [1/4] Padé approximant of e(x) (Müller & Pöschel 2011;
#: provenance in the module docstring) [1].
PADE_A1: float = 0.501086

#: Denominator coefficients b1..b4 (b1 = a1) of the same approximant [1].
PADE_B: tuple[float, float, float, float] = (0.501086, 1.15345, 0.577977, 0.532178)

#: First coefficient of ``e = 1 − C1 x² + C2 x⁴ − …``,
#: ``C1 = Γ(3/5) √π / (2^(1/5) 5^(2/5) Γ(21/10))`` = 1.15344 (Schwager & Pöschel 1998;
#: Ramírez, Pöschel, Brilliantov & Schwager 1999) [1].
C1: float = math.gamma(0.6) * math.sqrt(math.pi) / (2.0**0.2 * 5.0**0.4 * math.gamma(2.1))

#: Second coefficient, ``C2 = (3/5) C1²`` = 0.79825 (Ramírez et al. 1999) [1].
C2: float = 0.6 * C1**2


def contact_force(
    penetration: ArrayLike,
    penetration_rate: ArrayLike,
    radius: ArrayLike,
    reduced_modulus: ArrayLike,
    dissipative_constant: ArrayLike,
) -> float | v.FloatArray:
    """Viscoelastic Hertz force ``F = (4/3)E*√R (δ^(3/2) + (3/2)A√δ dδ/dt)`` [N] (Brilliantov et al. 1996).

    The formula as it stands: it turns negative (attractive) on the way out once
    ``δ + (3/2)A dδ/dt < 0``, which is where the contact ends; the caller stops there.

    Parameters
    ----------
    penetration
        δ [m], >= 0.
    penetration_rate
        dδ/dt [m s^-1], positive while loading.
    radius
        Radius of curvature R of the rigid indenter [m], > 0.
    reduced_modulus
        ``E* = E/(1 − ν²)`` of the rubber [Pa], > 0.
    dissipative_constant
        A [s], >= 0 (A = 0 is the elastic Hertz force).
    """
    d = v.non_negative("penetration", penetration)
    rate = v.finite("penetration_rate", penetration_rate)
    r = v.positive("radius", radius)
    es = v.positive("reduced_modulus", reduced_modulus)
    a = v.non_negative("dissipative_constant", dissipative_constant)
    return v.scalar_or_array(4.0 / 3.0 * es * np.sqrt(r) * np.sqrt(d) * (d + 1.5 * a * rate))


def log_beta(
    dissipative_constant: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: ArrayLike,
) -> float | v.FloatArray:
    """Natural log of β [ln m^(-1/5) s^(1/5)], needs A > 0; see :func:`beta`."""
    a = v.positive("dissipative_constant", dissipative_constant)
    r = v.positive("radius", radius)
    m = v.positive("mass", mass)
    es = v.positive("reduced_modulus", reduced_modulus)
    return v.scalar_or_array(
        math.log(1.5) + np.log(a) + 0.4 * (math.log(4.0 / 3.0) + np.log(es) + 0.5 * np.log(r) - np.log(m))
    )


def beta(
    dissipative_constant: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: ArrayLike,
) -> float | v.FloatArray:
    """Characteristic damping ``β = (3/2) A ((4/3)E*√R/M)^(2/5)`` [m^(-1/5) s^(1/5)].

    Müller & Pöschel (2011), with their ``ρ = 2Y√R_eff/(3(1 − ν²))`` read as ``(4/3)E*√R`` for a
    rigid sphere on the rubber (module docstring).  ``β v^(1/5)`` is the dimensionless x² on
    which e depends.

    Parameters
    ----------
    dissipative_constant
        A [s], >= 0.
    radius
        Radius of curvature R [m], > 0.
    mass
        Mass M [kg], > 0.
    reduced_modulus
        ``E* = E/(1 − ν²)`` [Pa], > 0.
    """
    a = v.non_negative("dissipative_constant", dissipative_constant)
    a, r, m, es = np.broadcast_arrays(
        a, v.positive("radius", radius), v.positive("mass", mass), v.positive("reduced_modulus", reduced_modulus)
    )
    lb = np.asarray(log_beta(np.where(a > 0, a, 1.0), r, m, es))
    return v.scalar_or_array(np.where(a > 0, np.exp(lb), 0.0))


def restitution_pade(speed: ArrayLike, beta: ArrayLike) -> float | v.FloatArray:
    """Coefficient of normal restitution e(v) from the [1/4] Padé approximant [1] (Müller & Pöschel 2011).

    ``e = (1 + a1 x)/(1 + a1 x + b2 x² + b3 x³ + b4 x⁴)`` with ``x = β^(1/2) v^(1/10)``;
    coefficients and their checks in the module docstring.  e(0) = 1, e → 0 as v → ∞.

    Parameters
    ----------
    speed
        Impact speed v [m s^-1], >= 0.
    beta
        β [m^(-1/5) s^(1/5)], >= 0 (:func:`beta`).
    """
    vv = v.non_negative("speed", speed)
    bb = v.non_negative("beta", beta)
    x = np.sqrt(bb) * vv**0.1
    b1, b2, b3, b4 = PADE_B
    den = 1.0 + x * (b1 + x * (b2 + x * (b3 + x * b4)))
    return v.scalar_or_array((1.0 + PADE_A1 * x) / den)


@dataclass(frozen=True)
class Collision:
    """One viscoelastic collision integrated in the reduced variables of the module docstring.

    Attributes
    ----------
    restitution
        e = −(dδ/dt at the end)/v [1].
    duration
        Contact time in units of ``δ0/v`` [1].
    max_penetration
        Largest δ in units of δ0 [1]; ``(5/4)^(2/5)`` = 1.0934 in the elastic limit.
    end_penetration
        δ when F returns to zero, in units of δ0 [1] (> 0: the surface lags behind).
    """

    restitution: float
    duration: float
    max_penetration: float
    end_penetration: float


def integrate_reduced(x2: float, rtol: float = 1e-10) -> Collision:
    """Integrate ``u'' = −u^(1/2)(u + x² u')`` from ``u = 0, u' = 1`` until the force returns to zero.

    The reduced form of ``M d²δ/dt² = −F(δ, dδ/dt)`` (module docstring), integrated with
    scipy's ``solve_ivp`` (DOP853).  The contact ends at the first zero of ``u + x² u'`` on the
    way out, where F changes sign, before u = 0.

    Parameters
    ----------
    x2
        ``x² = β v^(1/5)`` [1], >= 0.
    rtol
        Relative tolerance of the integrator [1], in (0, 1e-3].
    """
    from scipy.integrate import solve_ivp

    xx = float(v.non_negative("x2", x2))
    tol = float(v.positive("rtol", rtol))
    if tol > 1e-3:
        raise DomainError("rtol", f"must be <= 1e-3 for a meaningful reference, got {tol:g}")

    def rhs(_s: float, y: v.FloatArray) -> list[float]:
        u, du = y
        return [du, -math.sqrt(max(u, 0.0)) * (u + xx * du)]

    def force_zero(_s: float, y: v.FloatArray) -> float:
        return float(y[0] + xx * y[1])

    def turning(_s: float, y: v.FloatArray) -> float:
        return float(y[1])

    force_zero.terminal = True  # type: ignore[attr-defined]
    force_zero.direction = -1  # type: ignore[attr-defined]
    turning.direction = -1  # type: ignore[attr-defined]
    # the elastic contact lasts 2·1.4716·(5/4)^(2/5) = 3.22 reduced units; damping only shortens it
    sol = solve_ivp(
        rhs, (0.0, 20.0), [0.0, 1.0], method="DOP853", rtol=tol, atol=tol * 1e-3, events=(force_zero, turning)
    )
    if sol.status != 1 or not sol.t_events[0].size:
        raise RuntimeError(f"viscoelastic collision did not end (x2 = {xx:g}): {sol.message}")
    end = sol.y_events[0][0]
    peak = sol.y_events[1][0][0] if sol.t_events[1].size else float("nan")
    return Collision(
        restitution=float(-end[1]),
        duration=float(sol.t_events[0][0]),
        max_penetration=float(peak),
        end_penetration=float(end[0]),
    )


def restitution_integrated(
    speed: ArrayLike,
    dissipative_constant: ArrayLike,
    radius: ArrayLike,
    mass: ArrayLike,
    reduced_modulus: ArrayLike,
    rtol: float = 1e-10,
) -> float | v.FloatArray:
    """Return the reference e(v) [1] from the integrated equation of motion ``M δ'' = −F(δ, δ')``.

    Each speed is one :func:`integrate_reduced` call with ``x² = β v^(1/5)`` (about 4 ms each).
    Gravity is left out during the contact, as in the theory behind the Padé approximant; for
    ball 3 on the paper's rubber Mg is 6 % of the peak force at 0.1 m/s, 0.4 % at 1 m/s.

    Parameters
    ----------
    speed
        Impact speed v [m s^-1], >= 0.
    dissipative_constant
        A [s], >= 0.
    radius
        Radius of curvature R [m], > 0.
    mass
        Mass M [kg], > 0.
    reduced_modulus
        ``E* = E/(1 − ν²)`` [Pa], > 0.
    rtol
        Relative tolerance of the integrator [1].
    """
    vv = v.non_negative("speed", speed)
    x2 = np.asarray(beta(dissipative_constant, radius, mass, reduced_modulus)) * vv**0.2
    out = np.array([integrate_reduced(float(x), rtol).restitution for x in np.ravel(x2)])
    return v.scalar_or_array(out.reshape(np.shape(x2)))


#: Range of x² = β v^(1/5) of the tabulated exact restitution [1]: e = 0.99988 to 0.025.
MASTER_X2_RANGE: tuple[float, float] = (1e-4, 10.0)

#: Nodes of the tabulated curve, log-spaced in x² (the spline of ln((1 − e)/x²) in ln x² through
#: 101 nodes is within 4e-7 of the integrated e over the whole range; tested to 1e-6).
MASTER_POINTS: int = 101


@functools.lru_cache(maxsize=1)
def _master_curve() -> Any:
    """Cubic spline of ``ln q(t)``, ``q = (1 − e)/x²``, ``t = ln x²``, through integrated nodes.

    q is smooth and bounded (q → C1 as x → 0, q ~ 1/x² as e → 0), so the spline is accurate with
    few nodes; built on first use (``MASTER_POINTS`` calls of :func:`integrate_reduced` at rtol 1e-10,
    about 0.3 s) and kept for the process.
    """
    from scipy.interpolate import CubicSpline

    t = np.linspace(math.log(MASTER_X2_RANGE[0]), math.log(MASTER_X2_RANGE[1]), MASTER_POINTS)
    x2 = np.exp(t)
    e = np.array([integrate_reduced(float(x), 1e-10).restitution for x in x2])
    return CubicSpline(t, np.log((1.0 - e) / x2))


def restitution_reduced(x2: ArrayLike) -> float | v.FloatArray:
    """Exact coefficient of restitution e(x²) of the viscoelastic Hertz contact [1].

    The solution of the reduced equation of motion (:func:`integrate_reduced`, the physics the
    ``viscoelastic_loss`` effect of ``rebound simulate`` integrates), tabulated once over
    :data:`MASTER_X2_RANGE` and interpolated (:func:`_master_curve`, within 1e-6 of the integrated
    e).  Below the range the series ``1 − C1 x² + C2 x⁴`` (error < 1e-8 there); above it (e < 0.025)
    each value is integrated directly (about 5 ms each).

    Parameters
    ----------
    x2
        ``x² = β v^(1/5)`` [1], >= 0.
    """
    xx = np.atleast_1d(np.asarray(v.non_negative("x2", x2), dtype=float))
    lo, hi = MASTER_X2_RANGE
    out = 1.0 - C1 * xx + C2 * xx * xx
    mid = (xx >= lo) & (xx <= hi)
    if mid.any():
        out[mid] = 1.0 - xx[mid] * np.exp(_master_curve()(np.log(xx[mid])))
    for i in np.flatnonzero(xx > hi):
        out.flat[i] = integrate_reduced(float(xx.flat[i]), 1e-10).restitution
    return v.scalar_or_array(out.reshape(np.shape(x2)))


def restitution_reduced_slope(x2: ArrayLike) -> float | v.FloatArray:
    """``d e / d ln x²`` of :func:`restitution_reduced` [1] (analytic on the spline, used by the fit).

    Parameters
    ----------
    x2
        ``x² = β v^(1/5)`` [1], in ``[0, MASTER_X2_RANGE[1]]`` (beyond it the slope is not tabulated).
    """
    xx = np.atleast_1d(np.asarray(v.non_negative("x2", x2), dtype=float))
    lo, hi = MASTER_X2_RANGE
    if np.any(xx > hi):
        raise DomainError("x2", f"the tabulated slope covers x2 <= {hi:g}, got {float(xx.max()):g}")
    out = -C1 * xx + 2.0 * C2 * xx * xx
    mid = xx >= lo
    if mid.any():
        s = _master_curve()
        t = np.log(xx[mid])
        out[mid] = -xx[mid] * np.exp(s(t)) * (1.0 + s(t, 1))
    return v.scalar_or_array(out.reshape(np.shape(x2)))


def restitution_exact(speed: ArrayLike, beta: ArrayLike) -> float | v.FloatArray:
    """Exact e(v) of the viscoelastic Hertz contact [1]: :func:`restitution_reduced` at ``x² = β v^(1/5)``.

    The same signature as :func:`restitution_pade`, without its approximation error (up to 0.1 %
    in e² at the paper's drop heights, 1.2 % in e at x² = 1).

    Parameters
    ----------
    speed
        Impact speed v [m s^-1], >= 0.
    beta
        β [m^(-1/5) s^(1/5)], >= 0 (:func:`beta`).
    """
    vv = v.non_negative("speed", speed)
    bb = v.non_negative("beta", beta)
    return restitution_reduced(bb * vv**0.2)


# ----------------------------------------------------------------------------------------------
# The temperature: the WLF shift of the crack law (issue 23)
# ----------------------------------------------------------------------------------------------
#
# The Williams-Landel-Ferry shift of the crack law, and ⟨k·w⟩ at any temperature.
#
# The paper writes the crack law as ``G − w = w·Φ(a_T V)`` with ``Φ = k·Vⁿ`` (Eqs 6-7): the temperature
# enters only through the WLF shift factor a_T.  With ``Φ(a_T V) = k_ref (a_T V)ⁿ``::
#
#     log10 a_T = −C1 (T − T_ref) / (C2 + T − T_ref)       (a_T [1], C1 [1], C2 [K])
#     ⟨k·w⟩(T) = ⟨k·w⟩_ref · a_T(T)ⁿ                       (w independent of T)
#
# The universal constants C1ᵍ = 17.44, C2ᵍ = 51.6 K hold at T_g; at another reference temperature
# ``C1 = C1ᵍ C2ᵍ / (C2ᵍ + T_ref − T_g)`` and ``C2 = C2ᵍ + T_ref − T_g``.  The WLF form holds from
# T_g to about T_g + 100 K.  Temperatures are in kelvin here; °C only at the edges.

#: The universal WLF constants at T_g: C1ᵍ [1] and C2ᵍ [K].
C1_UNIVERSAL = 17.44
C2_UNIVERSAL = 51.6
#: 0 °C in kelvin.
ZERO_CELSIUS = 273.15


def log10_shift(temperature: ArrayLike, t_ref: float, c1: float, c2: float) -> float | v.FloatArray:
    """Return log10 a_T [1], the WLF shift factor of the crack law (the paper's Φ(a_T V)).

    Parameters
    ----------
    temperature, t_ref
        T and the reference temperature T_ref [K].
    c1, c2
        The WLF constants at T_ref: C1 [1] and C2 [K]; ``C2 + T − T_ref`` must be > 0.

    Raises
    ------
    DomainError
        ``C2 + T − T_ref ≤ 0`` (beyond the WLF pole).
    """
    x = np.asarray(temperature, dtype=float) - float(t_ref)
    den = float(c2) + x
    if np.any(den <= 0):
        raise DomainError(
            "temperature", f"beyond the WLF pole: C2 + T − T_ref must be > 0 (got {float(np.min(den)):.4g} K)"
        )
    out = -float(c1) * x / den
    return float(out) if out.ndim == 0 else out


def constants_at(
    t_ref: float, t_g: float, c1_g: float = C1_UNIVERSAL, c2_g: float = C2_UNIVERSAL
) -> tuple[float, float]:
    """Return (C1 [1], C2 [K]) at T_ref from the constants (C1ᵍ, C2ᵍ) at T_g [K] (the universal ones by default).

    ``C1 = C1ᵍ C2ᵍ / (C2ᵍ + T_ref − T_g)``, ``C2 = C2ᵍ + T_ref − T_g``: the same a_T(T) for every T.
    """
    c2 = c2_g + float(t_ref) - float(t_g)
    if c2 <= 0:
        raise DomainError("t_ref", f"T_ref = {float(t_ref):.4g} K lies below the WLF pole of T_g (T_ref − T_g ≤ −C2ᵍ)")
    return c1_g * c2_g / c2, c2


def kw_at(temperature: ArrayLike, kw_ref: float, n: float, t_ref: float, c1: float, c2: float) -> float | v.FloatArray:
    """Return ⟨k·w⟩(T) = ⟨k·w⟩_ref · a_T(T)ⁿ [J m^-(2+n) s^n] (w independent of T; Eqs 6-7 with Φ(a_T V)).

    Parameters
    ----------
    temperature, t_ref
        T and T_ref [K].
    kw_ref
        ⟨k·w⟩ at T_ref [J m^-(2+n) s^n].
    n
        The crack-kinetics exponent [1].
    c1, c2
        The WLF constants at T_ref [1], [K].
    """
    lg = np.asarray(log10_shift(temperature, t_ref, c1, c2), dtype=float)
    out = float(kw_ref) * np.exp(float(n) * math.log(10.0) * lg)
    return float(out) if out.ndim == 0 else out


def celsius_to_kelvin(t_c: ArrayLike) -> float | v.FloatArray:
    """Return T [K] from T [°C]."""
    out = np.asarray(t_c, dtype=float) + ZERO_CELSIUS
    return float(out) if out.ndim == 0 else out
