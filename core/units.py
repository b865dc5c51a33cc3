"""Physical and numerical constants used by the model (SI).

The single table of parameter names, symbols and SI units, and unit suffixes.

Every model and every report in reboundfit names its parameters from
:data:`PARAMETERS`; ``tests/test_units.py`` walks all of them and checks
them against this table (in the manner of nanite's model registry).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ParameterInfo:
    """Name, symbol, SI unit and meaning of one model parameter."""

    name: str
    symbol: str
    unit: str
    description: str


#: Unit of ``<k.w>``: k [m^-n s^n] times w [J m^-2].  The exponent depends on n;
#: for the paper's n = 0.55 this reads J m^-2.55 s^0.55.
KW_UNIT = "J m^-(2+n) s^n"

PARAMETERS: dict[str, ParameterInfo] = {
    p.name: p
    for p in (
        ParameterInfo("alpha0", "α0", "1", "bulk resilience h'/h on a non-adhesive (talc) surface"),
        ParameterInfo("resilience_percent", "R", "%", "rebound resilience 100·α0 of ISO 4662 (Eqs 18, 22)"),
        ParameterInfo("restitution", "e0", "1", "coefficient of restitution √α0 on talc (Eqs 18, 22)"),
        ParameterInfo("h_c", "h_c", "m", "critical drop height below which the ball sticks (Eq 17)"),
        ParameterInfo("kw", "⟨k·w⟩", KW_UNIT, "crack-drag prefactor times Dupré energy (Eq 17)"),
        ParameterInfo("w", "w", "J m^-2", "Dupré (thermodynamic) work of adhesion"),
        ParameterInfo("n", "n", "1", "crack-kinetics exponent, G - w = w k V^n (Eq 7)"),
        ParameterInfo("beta", "β", "1", "master-curve slope, β = (4+3n)/10 (Eqs 25-26)"),
        ParameterInfo("psi", "ψ", "1", "slope of log h_c against log diameter (Eq 19)"),
        ParameterInfo("k", "k", "m^-n s^n", "crack-kinetics prefactor (Eq 7)"),
        ParameterInfo("young_modulus", "E", "Pa", "Young's modulus of the rubber"),
        ParameterInfo("poisson", "ν", "1", "Poisson's ratio of the rubber"),
        ParameterInfo("elastic_constant", "K", "Pa", "K = (4/3) E / (1 - ν²)"),
        ParameterInfo("radius", "R", "m", "radius of curvature of the indenter"),
        ParameterInfo("diameter", "D", "m", "diameter of curvature of the indenter"),
        ParameterInfo("mass", "M", "kg", "mass of the indenter"),
        ParameterInfo("drop_height", "h", "m", "release altitude (bottom of ball to surface)"),
        ParameterInfo("rebound_height", "h'", "m", "rebound height"),
    )
}

LENGTH_SUFFIXES: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}
MASS_SUFFIXES: dict[str, float] = {"kg": 1.0, "g": 1e-3, "mg": 1e-6}


#: Standard acceleration of gravity [m s^-2].
STANDARD_GRAVITY: float = 9.80665

#: The paper's constant in the Hertz impact duration, Eq 11 (total contact time
#: ``T = 3.29 (M^2/(E*^2 R v))^(1/5)``), taken from Leroy's approximate treatment.
HERTZ_CONSTANT_PAPER: float = 3.29

#: Exact half-duration factor of a Hertz impact: ``t_half = I * delta_max / v`` with
#: ``I = int_0^1 dx / sqrt(1 - x^(5/2)) = (2/5) B(2/5, 1/2)`` = 1.47163.
HERTZ_HALF_TIME_FACTOR: float = 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)

#: Exact value of the paper's 3.29: ``2 I (15/16)^(2/5)`` = 2.8683.  Using it in
#: Eqs 11 and 17 gives the exact elastic contact time.
HERTZ_CONSTANT_EXACT: float = 2.0 * HERTZ_HALF_TIME_FACTOR * (15.0 / 16.0) ** 0.4

#: Names accepted where a Hertz constant can be chosen by name.
HERTZ_CONSTANTS: dict[str, float] = {
    "paper": HERTZ_CONSTANT_PAPER,
    "exact": HERTZ_CONSTANT_EXACT,
}

#: The standard normal 97.5 % quantile: a two-sided 95 % interval is ±Z95 standard errors.
Z95 = 1.959963984540054
