"""The physical effects of ``rebound simulate``, each as its own term.

A drop with no effect is a purely elastic Hertz impact.  Each named effect adds
one term, and nothing of an effect is computed unless the scene names it:

``bulk_loss``
    Rate-independent bulk hysteresis.  Loading follows Hertz with the modulus
    ``K_l = K/√α0``, unloading with ``K_u = √α0·K``; the switch happens at the
    turnaround (a force jump there is expected).  The elastic energy at δ_max,
    measured with the rubber's K, is then ``√α0·M g h`` -- exactly the assumption
    behind the paper's ε (Eqs 8-9) -- the energy returned is ``α0 M g h`` (Eq 13),
    and a talc drop gives ``h'/h = α0`` at every height and impact speed.  The loss
    is ``(K_l − K_u)/K_l`` of the energy stored at the turnaround.
``adhesion``
    JKR unloading (Eqs 2-7) with the contact radius a as a state.  Loading follows
    Hertz (``a = √(Rδ)``).  From the turnaround on, ``P = K_u (3aδ/2 − a³/(2R))``
    (Hertz plus a flat punch of radius a) and ``G = K_u 3/(8πa) (a²/R − δ)²``.
    While ``G ≤ w`` the edge is pinned; when ``G > w`` it recedes at
    ``V = ((G/w − 1)/k)^(1/n)`` (Eqs 6-7).  No other damping is added: the edge loss
    is exactly the crack drag ``∫(G − w) 2πa V dt`` plus the interface work
    ``∫ w 2πa V dt = w π a_max²``.  Optionally V is capped at the Rayleigh speed.
``viscoelastic_loss``
    Rate-dependent bulk loss, the alternative to ``bulk_loss`` (a scene naming both is refused).  The
    normal force of the viscoelastic Hertz contact (Kuwabara & Kono 1987; Brilliantov, Spahn, Hertzsch &
    Pöschel 1996) ``F = K√R (δ^(3/2) + (3/2)A√δ·dδ/dt)``, K = (4/3)E* the paper's elastic constant and A
    [s] the dissipative constant (:func:`reboundfit.equations.viscoelastic.contact_force`).  Its
    dissipative part is ``A·(∂F_el/∂δ)·dδ/dt`` with the contact stiffness ``∂F_el/∂δ = (3/2)K a``
    (a = √(Rδ) for Hertz); with ``adhesion`` the same stiffness at fixed a, ``(3/2)K a`` of the JKR
    flat-punch term, gives the dissipative force ``(3/2)A K a·dδ/dt`` of the pinned and receding contact
    (the model's assumption, in the spirit of Brilliantov, Albers, Spahn & Pöschel 2007), while the crack
    sees only the elastic G.  Without adhesion the contact ends when F returns to zero, with δ > 0: the
    rubber surface lags behind the ball and recovers freely afterwards (``δ + (3/2)A dδ/dt = 0``), which
    dissipates the elastic energy ``(2/5)K√R δ_end^(5/2)`` it still holds; ``viscous_loss_J`` is the work
    of the dissipative force in contact plus that recovery, so the energy budget closes.  A talc drop
    gives ``h'/h = e(v)²``, e the coefficient of restitution of
    :func:`reboundfit.equations.viscoelastic.restitution_integrated`.
``gravity_in_contact``
    The ball's weight acts during contact (Hertz impact theory neglects it).
``air_drag``
    Quadratic drag ``½ ρ C_d A v²`` (``A = πR²``) in flight.  Without it, flight is
    exact ballistic motion and nothing is integrated.

The functions below are the terms in SI.  :func:`scaled_contact` turns them into
the dimensionless coefficients that :mod:`reboundfit.simulation.dynamics` integrates: lengths
in units of the Hertz δ_max, speeds in units of the impact speed v, energies in
units of ``½Mv²``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reboundfit import validate as v
from reboundfit.diagnostics import DomainError


@dataclass(frozen=True)
class EffectSpec:
    """One effect a scene may name.

    Attributes
    ----------
    name
        The name used in ``effects = [...]``.
    parameters
        The scene keys it needs (``table.key``).
    fidelities
        The fidelities that can simulate it.
    description
        One line for help texts.
    """

    name: str
    parameters: tuple[str, ...]
    fidelities: tuple[str, ...]
    description: str


EFFECTS: dict[str, EffectSpec] = {
    e.name: e
    for e in (
        EffectSpec(
            "bulk_loss",
            ("rubber.alpha0",),
            ("energy-balance", "dynamics"),
            "rate-independent bulk hysteresis, talc h'/h = alpha0 at every height",
        ),
        EffectSpec(
            "adhesion",
            ("adhesion.w", "adhesion.k", "adhesion.n"),
            ("energy-balance", "dynamics"),
            "JKR unloading with crack kinetics G - w = w k V^n (clean surface only)",
        ),
        EffectSpec(
            "gravity_in_contact",
            (),
            ("dynamics",),
            "the ball's weight acts during contact (neglected by Hertz impact theory)",
        ),
        EffectSpec(
            "air_drag",
            ("air_drag.density", "air_drag.drag_coefficient"),
            ("energy-balance", "dynamics"),
            "quadratic air drag in flight",
        ),
        EffectSpec(
            "viscoelastic_loss",
            ("rubber.dissipative_constant_s",),
            ("energy-balance", "dynamics"),
            "rate-dependent bulk loss F = K sqrt(R)(d^1.5 + 1.5 A sqrt(d) d'), talc h'/h = e(v)^2",
        ),
    )
}

#: Valid effect names, in documentation order.
EFFECT_NAMES: tuple[str, ...] = tuple(EFFECTS)

#: Effects of which a scene (or an indenter) may name at most one: two models of the bulk loss.
EXCLUSIVE_EFFECTS: tuple[str, str] = ("bulk_loss", "viscoelastic_loss")


# ----------------------------------------------------------------------------------------------
# bulk_loss
# ----------------------------------------------------------------------------------------------


def bulk_loss_moduli(elastic_constant: float, alpha0: float) -> tuple[float, float]:
    """Return the loading and unloading moduli ``(K/√α0, √α0·K)`` [Pa] of the ``bulk_loss`` effect.

    Their ratio ``K_u/K_l = α0`` is the talc resilience h'/h, at every impact speed.
    """
    if isinstance(elastic_constant, float) and isinstance(alpha0, float):
        # Plain floats (once per simulated drop): checked with math, the same arithmetic as below.
        if 0.0 < elastic_constant < math.inf and 0.0 < alpha0 <= 1.0:
            s = math.sqrt(alpha0)
            return float(elastic_constant) / s, float(elastic_constant) * s
    k = float(v.positive("elastic_constant", elastic_constant))
    a0 = float(v.resilience(alpha0))
    s = math.sqrt(a0)
    return k / s, k * s


# ----------------------------------------------------------------------------------------------
# adhesion
# ----------------------------------------------------------------------------------------------


def jkr_elastic_energy(modulus: float, radius: float, contact_radius: float, penetration: float) -> float:
    """Elastic energy of the JKR contact ``U = K(3aδ²/4 − a³δ/(2R) + 3a⁵/(20R²))`` [J].

    ``∂U/∂δ = P`` and ``∂U/∂(πa²) = G`` at fixed δ; at ``δ = a²/R`` it is the Hertz
    energy ``(2/5)K√R δ^(5/2)``.
    """
    a, d = contact_radius, penetration
    return modulus * (0.75 * a * d * d - a**3 * d / (2.0 * radius) + 0.15 * a**5 / radius**2)


def rayleigh_speed(young_modulus: float, poisson: float, density: float) -> float:
    """Rayleigh wave speed ``c_R ≈ (0.862 + 1.14ν)/(1 + ν) · √(E/(2(1+ν)ρ))`` [m s^-1] (Viktorov).

    The upper bound of a crack speed in the rubber.
    """
    e = float(v.positive("young_modulus", young_modulus))
    nu = float(v.poisson_ratio(poisson))
    rho = float(v.positive("density", density))
    shear = e / (2.0 * (1.0 + nu))
    return (0.862 + 1.14 * nu) / (1.0 + nu) * math.sqrt(shear / rho)


# ----------------------------------------------------------------------------------------------
# air_drag (closed forms of vertical quadratic drag)
# ----------------------------------------------------------------------------------------------


def terminal_speed_squared(mass, radius, air_density, drag_coefficient, g):
    """``v_t² = 2Mg/(ρ C_d πR²)`` [m² s^-2] of quadratic drag on a sphere of radius R."""
    m = v.positive("mass", mass)
    r = v.positive("radius", radius)
    rho = v.positive("air_density", air_density)
    cd = v.positive("drag_coefficient", drag_coefficient)
    return v.scalar_or_array(2.0 * m * g / (rho * cd * np.pi * r * r))


def fall_speed(drop_height, g, vt2):
    """Impact speed after a fall from rest through h with quadratic drag [m s^-1].

    ``v² = v_t² (1 − exp(−2gh/v_t²))`` (written with ``expm1``; → 2gh as v_t → ∞).
    """
    h = v.positive("drop_height", drop_height)
    return v.scalar_or_array(np.sqrt(-vt2 * np.expm1(-2.0 * g * h / vt2)))


def rise_height(speed, g, vt2):
    """Apex height of a vertical launch at speed v against quadratic drag [m].

    ``h' = (v_t²/(2g)) ln(1 + v²/v_t²)`` (written with ``log1p``; → v²/(2g) as v_t → ∞).
    """
    u = v.non_negative("speed", speed)
    return v.scalar_or_array(vt2 / (2.0 * g) * np.log1p(u * u / vt2))


# ----------------------------------------------------------------------------------------------
# Dimensionless contact model for the dynamics
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ScaledAdhesion:
    """Dimensionless coefficients of the ``adhesion`` term.

    With ``x = δ/δ_s``, ``α = a/a_s`` (``a_s = √(Rδ_s)``), ``s = t v/δ_s``:
    ``Ĝ = G/G_s = (α² − x)²/α`` (``G_s = 3K_u δ_s^(3/2)/(8π√R)``) and the
    dimensionless crack speed ``V̂ = V δ_s/(v a_s)`` obeys
    ``ln V̂ = ln_speed + (ln((α²−x)² − αŵ) − ln α − ln(ŵ k))/n``.

    Attributes
    ----------
    w_hat
        ŵ = w/G_s.
    ln_speed
        ln(t_s/a_s), with t_s [s] and a_s [m] (so that ``V̂ = V t_s/a_s`` is dimensionless).
    ln_wk
        ln(ŵ) + ln(k) (k in SI).
    inv_n
        1/n.
    ln_cap
        ln of the Rayleigh cap ``c_R t_s/a_s``, or +inf without a cap.
    """

    w_hat: float
    ln_speed: float
    ln_wk: float
    inv_n: float
    ln_cap: float


@dataclass(frozen=True)
class ScaledContact:
    """The contact of one drop in dimensionless form (see :func:`scaled_contact`).

    Attributes
    ----------
    ratio
        ``r = K_u/K_l`` (α0 with ``bulk_loss``, 1 without).
    gravity
        ``γ = g δ_s/v²`` with ``gravity_in_contact``, else 0.
    adhesion
        Adhesion coefficients, or ``None`` (talc, or adhesion not simulated).
    length, time, speed, energy, force
        Scales δ_s [m], t_s [s], v [m s^-1], ½Mv² [J], Mv²/δ_s [N].
    radius_scale
        a_s = √(R δ_s) [m].
    damping
        ``c = (3/2)A/t_s`` with ``viscoelastic_loss`` (0 without): the scaled force is
        ``(5/4)√x (x + c·y)`` (Hertz), and ``c = (4/5)^(2/5) β v^(1/5)`` with Müller & Pöschel's β.
    """

    ratio: float
    gravity: float
    adhesion: ScaledAdhesion | None
    length: float
    time: float
    speed: float
    energy: float
    force: float
    radius_scale: float
    damping: float = 0.0


def scaled_contact(
    mass: float,
    radius: float,
    elastic_constant: float,
    impact_speed: float,
    *,
    alpha0: float | None,
    adhesion: tuple[float, float, float] | None,
    gravity: float | None,
    rayleigh: float | None = None,
    dissipative_constant: float | None = None,
) -> ScaledContact:
    """Build the dimensionless contact of one impact from the named effects only.

    Parameters
    ----------
    mass, radius, elastic_constant
        M [kg], R [m], K [Pa].
    impact_speed
        v [m s^-1].
    alpha0
        α0 when ``bulk_loss`` is simulated, else ``None``.
    adhesion
        ``(w, k, n)`` when ``adhesion`` is simulated, else ``None``.
    gravity
        g [m s^-2] when ``gravity_in_contact`` is simulated, else ``None``.
    rayleigh
        Rayleigh cap c_R [m s^-1], or ``None``.
    dissipative_constant
        A [s] when ``viscoelastic_loss`` is simulated, else ``None`` (exclusive with ``alpha0``).
    """
    if dissipative_constant is not None:
        if alpha0 is not None:
            raise DomainError("dissipative_constant", "viscoelastic_loss and bulk_loss are alternatives: give one")
        if not (dissipative_constant > 0.0 and math.isfinite(dissipative_constant)):
            raise DomainError("dissipative_constant", f"must be > 0 and finite, got {dissipative_constant!r}")
    k_load, k_unload = (
        bulk_loss_moduli(elastic_constant, alpha0) if alpha0 is not None else (elastic_constant, elastic_constant)
    )
    for name, value in (
        ("mass", mass),
        ("radius", radius),
        ("elastic_constant", k_load),
        ("impact_speed", impact_speed),
    ):
        if not (value > 0.0 and math.isfinite(value)):
            raise DomainError(name, f"must be > 0 and finite, got {value!r}")
    # Hertz δ_max of the loading modulus, in plain floats (this runs once per drop; inputs validated upstream).
    length = math.exp(
        0.4 * (math.log(1.25 * mass) + 2.0 * math.log(impact_speed) - math.log(k_load) - 0.5 * math.log(radius))
    )
    time = length / impact_speed
    a_s = math.sqrt(radius * length)
    scaled_adh = None
    if adhesion is not None:
        scaled_adh = scaled_adhesion(k_unload, radius, length, time, a_s, *adhesion, rayleigh=rayleigh)
    return ScaledContact(
        ratio=k_unload / k_load,
        gravity=0.0 if gravity is None else gravity * length / impact_speed**2,
        adhesion=scaled_adh,
        length=length,
        time=time,
        speed=impact_speed,
        energy=0.5 * mass * impact_speed**2,
        force=mass * impact_speed**2 / length,
        radius_scale=a_s,
        damping=0.0 if dissipative_constant is None else 1.5 * dissipative_constant / time,
    )


def scaled_adhesion(
    k_unload: float,
    radius: float,
    length: float,
    time: float,
    a_s: float,
    w: float,
    k: float,
    n: float,
    rayleigh: float | None = None,
) -> ScaledAdhesion:
    """Dimensionless coefficients of the adhesion term (called only for adhesive drops)."""
    g_s = 3.0 * k_unload * length**1.5 / (8.0 * math.pi * math.sqrt(radius))
    w_hat = w / g_s
    ln_speed = math.log(time / a_s)
    cap = math.inf if rayleigh is None else math.log(rayleigh) + ln_speed
    return ScaledAdhesion(w_hat, ln_speed, math.log(w_hat) + math.log(k), 1.0 / n, cap)


def scaled_elastic_energy(ratio: float, alpha: float, x: float) -> float:
    """Dimensionless JKR elastic energy ``U/(½Mv²) = (5/2) r (3αx²/4 − α³x/2 + 3α⁵/20)``."""
    return 2.5 * ratio * (0.75 * alpha * x * x - 0.5 * alpha**3 * x + 0.15 * alpha**5)
