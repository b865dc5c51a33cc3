"""Physical and numerical constants used by the model (SI)."""

from __future__ import annotations

import math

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
