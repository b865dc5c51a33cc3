"""The Williams-Landel-Ferry shift of the crack law, and ⟨k·w⟩ at any temperature.

The paper writes the crack law as ``G − w = w·Φ(a_T V)`` with ``Φ = k·Vⁿ`` (Eqs 6-7): the temperature
enters only through the WLF shift factor a_T.  With ``Φ(a_T V) = k_ref (a_T V)ⁿ``::

    log10 a_T = −C1 (T − T_ref) / (C2 + T − T_ref)       (a_T [1], C1 [1], C2 [K])
    ⟨k·w⟩(T) = ⟨k·w⟩_ref · a_T(T)ⁿ                       (w independent of T)

The universal constants C1ᵍ = 17.44, C2ᵍ = 51.6 K hold at T_g; at another reference temperature
``C1 = C1ᵍ C2ᵍ / (C2ᵍ + T_ref − T_g)`` and ``C2 = C2ᵍ + T_ref − T_g``.  The WLF form holds from
T_g to about T_g + 100 K.  Temperatures are in kelvin here; °C only at the edges.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v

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
        from reboundfit.diagnostics import DomainError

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
        from reboundfit.diagnostics import DomainError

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
