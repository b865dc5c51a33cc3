"""Unit plausibility: warn when a value fits its unit so badly that another unit was surely meant.

Each check returns a :class:`~reboundfit.diagnostics.Diagnostic` with code ``unit_suspect`` (or
``None``) that names the column or flag and the likely unit.  The thresholds are wide: a real
campaign (drops of 5 mm to a few metres, steel or rubber balls, rubbers of 0.1-100 MPa) never
trips them, a slip of a factor 1000 (or 10 for cm/mm) on a typical value does.

Domain checks that name the offending parameter.

Each check converts its argument to a float array, refuses NaN and infinities,
and raises :class:`~reboundfit.diagnostics.DomainError` naming the parameter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reboundfit.diagnostics import Diagnostic, DomainError

FloatArray = NDArray[np.float64]


def finite(name: str, value: ArrayLike) -> FloatArray:
    """Return ``value`` as a float array, refusing NaN and infinities."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DomainError(name, f"must be a number, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise DomainError(name, "must be finite (got NaN or infinity)")
    return arr


def positive(name: str, value: ArrayLike) -> FloatArray:
    """Return ``value`` as a float array, requiring every element > 0."""
    arr = finite(name, value)
    if np.any(arr <= 0):
        raise DomainError(name, f"must be > 0, got {_show(arr[arr <= 0])}")
    return arr


def non_negative(name: str, value: ArrayLike) -> FloatArray:
    """Return ``value`` as a float array, requiring every element >= 0."""
    arr = finite(name, value)
    if np.any(arr < 0):
        raise DomainError(name, f"must be >= 0, got {_show(arr[arr < 0])}")
    return arr


def exponent_n(value: ArrayLike, name: str = "n") -> FloatArray:
    """Crack-kinetics exponent n: 0 < n < 2 (Eq 17's exponent 10/(6-3n) diverges at 2)."""
    arr = finite(name, value)
    if np.any((arr <= 0) | (arr >= 2)):
        bad = arr[(arr <= 0) | (arr >= 2)]
        raise DomainError(name, f"must satisfy 0 < n < 2, got {_show(bad)}")
    return arr


def resilience(value: ArrayLike, name: str = "alpha0") -> FloatArray:
    """Bulk resilience α0: 0 < α0 <= 1."""
    arr = finite(name, value)
    if np.any((arr <= 0) | (arr > 1)):
        bad = arr[(arr <= 0) | (arr > 1)]
        raise DomainError(name, f"must satisfy 0 < alpha0 <= 1, got {_show(bad)}")
    return arr


def poisson_ratio(value: ArrayLike, name: str = "poisson") -> FloatArray:
    """Poisson's ratio ν: -1 < ν <= 0.5."""
    arr = finite(name, value)
    if np.any((arr <= -1) | (arr > 0.5)):
        bad = arr[(arr <= -1) | (arr > 0.5)]
        raise DomainError(name, f"must satisfy -1 < poisson <= 0.5, got {_show(bad)}")
    return arr


def scalar_or_array(arr: FloatArray) -> float | FloatArray:
    """Return a Python float for 0-d results, the array otherwise."""
    return float(arr) if np.ndim(arr) == 0 else arr


def _show(bad: FloatArray) -> str:
    flat = np.ravel(bad)
    return f"{flat[0]:g}" if flat.size else "?"


#: Every drop height under this [m] in one column: probably metres (or cm) written under a smaller unit.
MIN_PLAUSIBLE_DROP: float = 5e-3
#: Any drop height over this [m]: probably mm written under cm or m.
MAX_PLAUSIBLE_DROP: float = 20.0
#: Density of the bearing steel of Table I's balls [kg m^-3].
STEEL_DENSITY: float = 7850.0
#: A mass more than this factor from a steel sphere of the same diameter is flagged.
DENSITY_FACTOR: float = 30.0
#: Plausible Young's moduli of a rubber-like solid [Pa].
YOUNG_MODULUS_RANGE: tuple[float, float] = (1e4, 1e10)

_LENGTH_UNITS = ("um", "mm", "cm", "m")
_MASS_UNITS = ("mg", "g", "kg")


def _neighbour(units: Sequence[str], unit: str, step: int) -> str | None:
    if unit not in units:
        return None
    i = units.index(unit) + step
    return units[i] if 0 <= i < len(units) else None


def height_column_diagnostic(
    values_m: Sequence[float], header: str, path: str, what: str = "drop height"
) -> Diagnostic | None:
    """Warn if a drop-height (or critical-height, ``what``) column holds values implausible in its unit.

    Parameters
    ----------
    values_m
        The column's drop heights, converted to SI [m].
    header
        The column as written (``drop_height_mm``); its suffix is the unit.
    path
        The file, for the message.
    """
    if not values_m:
        return None
    unit = header.rpartition("_")[2].lower()
    top, low = max(values_m), min(values_m)
    if top < MIN_PLAUSIBLE_DROP:
        guess = _better_unit(unit, top, +1)
        return Diagnostic(
            "unit_suspect",
            f"{path}, column '{header}': every {what} is under {MIN_PLAUSIBLE_DROP * 1e3:g} mm "
            f"(largest {top / _factor(unit):.4g} {unit}); were they written in {guess}?",
        )
    if top > MAX_PLAUSIBLE_DROP:
        guess = _better_unit(unit, top, -1)
        return Diagnostic(
            "unit_suspect",
            f"{path}, column '{header}': {what}s up to {top:.4g} m (smallest {low:.4g} m) are over "
            f"{MAX_PLAUSIBLE_DROP:g} m; were they written in {guess}?",
        )
    return None


def _better_unit(unit: str, top_m: float, step: int) -> str:
    """Return the nearest length unit (larger for ``step=+1``) that makes the largest height plausible."""
    if unit not in _LENGTH_UNITS:
        return "another unit"
    i = _LENGTH_UNITS.index(unit)
    candidates = _LENGTH_UNITS[i + 1 :] if step > 0 else _LENGTH_UNITS[:i][::-1]
    for other in candidates:
        rescaled = top_m * _factor(other) / _factor(unit)
        if MIN_PLAUSIBLE_DROP <= rescaled <= MAX_PLAUSIBLE_DROP:
            return other
    return candidates[0] if candidates else "another unit"


def _factor(unit: str) -> float:
    return {"um": 1e-6, "mm": 1e-3, "cm": 1e-2, "m": 1.0}.get(unit, 1.0)


#: With a declared density, a mass more than this factor from the sphere (or shell) it implies is flagged:
#: any slip of a factor 10 or more in a unit (mass, diameter, shell, density) trips it.
DECLARED_DENSITY_FACTOR: float = 3.0
#: Mean densities of any real ball [kg m^-3], hollow (a ping-pong ball: 81) to solid tungsten (19 300): a slip of
#: 1000 in a mass unit or of 10 in a diameter unit takes every real ball outside.
BALL_DENSITY_RANGE: tuple[float, float] = (30.0, 25000.0)
#: Plausible densities of a hollow ball's shell material [kg m^-3] (from foams to tungsten).
SHELL_DENSITY_RANGE: tuple[float, float] = (100.0, 25000.0)


def density_diagnostic(
    name: str,
    diameter: float,
    mass: float,
    mass_header: str,
    diameter_header: str,
    kind: str = "custom",
    *,
    density: float | None = None,
    shell_thickness: float | None = None,
    hollow: bool = False,
) -> Diagnostic | None:
    """Warn if an indenter's mass does not fit its diameter and what it is made of (a unit slip).

    The expected mass is that of a sphere of diameter D: solid, M = ρ·πD³/6, or a shell of thickness t,
    M = ρ·π(D³ − (D − 2t)³)/6.  ρ is the declared ``density`` (the ball's mean density, or its shell's when
    ``shell_thickness`` is given), tolerance :data:`DECLARED_DENSITY_FACTOR`; without one, a shell's
    implied density must lie in :data:`SHELL_DENSITY_RANGE`, a ``hollow`` ball without a shell thickness
    is taken as given (no check), and anything else is compared with a solid steel sphere (Table I's
    balls) within :data:`DENSITY_FACTOR` for a Table I name, while a ball of another name must have a mean
    density within :data:`BALL_DENSITY_RANGE` (an ``input_note`` says so when it is far from steel).

    Parameters
    ----------
    name
        The indenter.
    diameter, mass
        D [m] and M [kg], as read.
    mass_header, diameter_header
        The columns they came from (their suffixes are the units).
    kind
        ``"ball"``, ``"projectile"`` or ``"custom"`` (for the message only).
    density
        Declared density ρ [kg m^-3] (``density_kg_m3`` column or the ``ball_density`` keyword).
    shell_thickness
        Shell thickness t [m] of a hollow ball, 0 < t <= D/2.
    hollow
        The ball is hollow (``hollow`` column): without t or ρ its mass and diameter are taken as given.
    """
    if shell_thickness is not None and not 0 < shell_thickness <= diameter / 2:
        return Diagnostic(
            "unit_suspect",
            f"indenter '{name}': shell thickness {shell_thickness * 1e3:.4g} mm is more than the radius "
            f"{diameter * 5e2:.4g} mm; another unit meant?",
        )
    solid = math.pi / 6.0 * diameter**3
    volume = solid if shell_thickness is None else solid - math.pi / 6.0 * (diameter - 2 * shell_thickness) ** 3
    what = "a sphere" if shell_thickness is None else f"a shell {shell_thickness * 1e3:.4g} mm thick"
    unit = mass_header.rpartition("_")[2].lower()
    if density is not None:
        ratio, factor = mass / (density * volume), DECLARED_DENSITY_FACTOR
        ref = f"{what} of density {density:.4g} kg/m^3"
    elif shell_thickness is not None:
        implied = mass / volume
        lo, hi = SHELL_DENSITY_RANGE
        if lo <= implied <= hi:
            return None
        other = _neighbour(_MASS_UNITS, unit, -1 if implied > hi else +1) or "another unit"
        return Diagnostic(
            "unit_suspect",
            f"indenter '{name}': mass {mass * 1e3:.4g} g in {what} of diameter {diameter * 1e3:.4g} mm means a "
            f"shell density of {implied:.3g} kg/m^3, outside {lo:g}-{hi:g}; was column '{mass_header}' written in "
            f"{other}? (or column '{diameter_header}' or the shell thickness in another unit)",
        )
    elif hollow:
        return None
    elif kind == "custom":
        return _any_ball(name, diameter, mass, mass_header, diameter_header)
    else:
        ratio, factor = mass / (solid * STEEL_DENSITY), DENSITY_FACTOR
        ref = "a steel sphere"
    if 1.0 / factor <= ratio <= factor:
        return None
    if ratio > factor:
        other = _neighbour(_MASS_UNITS, unit, -1) or "a smaller unit"
        how = f"{ratio:.3g} times"
    else:
        other = _neighbour(_MASS_UNITS, unit, +1) or "a larger unit"
        how = f"1/{1.0 / ratio:.3g} of"
    hint = (
        ""
        if density is not None
        else "; if the ball is not solid steel, give its density_kg_m3 (or hollow = yes, or shell_thickness_mm)"
    )
    return Diagnostic(
        "unit_suspect",
        f"indenter '{name}': mass {mass * 1e3:.4g} g is {how} {ref} of its diameter "
        f"{diameter * 1e3:.4g} mm; was column '{mass_header}' written in {other}? "
        f"(or column '{diameter_header}' in another unit){hint}",
    )


def _any_ball(name: str, diameter: float, mass: float, mass_header: str, diameter_header: str) -> Diagnostic | None:
    """Return a ball of undeclared material.

    ``unit_suspect`` outside :data:`BALL_DENSITY_RANGE`, an ``input_note`` when it is far from steel (so the reading is
    not silent), else ``None``.
    """
    rho = mass / (math.pi / 6.0 * diameter**3)
    lo, hi = BALL_DENSITY_RANGE
    unit = mass_header.rpartition("_")[2].lower()
    if not lo <= rho <= hi:
        other = _neighbour(_MASS_UNITS, unit, -1 if rho > hi else +1) or "another unit"
        ratio = rho / STEEL_DENSITY
        how = f"{ratio:.3g} times" if ratio > 1 else f"1/{1.0 / ratio:.3g} of"
        return Diagnostic(
            "unit_suspect",
            f"indenter '{name}': mass {mass * 1e3:.4g} g and diameter {diameter * 1e3:.4g} mm give a mean density of "
            f"{rho:.3g} kg/m^3 ({how} a steel sphere), outside any ball's {lo:g}-{hi:g}; was column "
            f"'{mass_header}' written in {other}? (or column '{diameter_header}' in another unit)",
        )
    ratio = rho / STEEL_DENSITY
    if 1.0 / DENSITY_FACTOR <= ratio <= DENSITY_FACTOR:
        return None
    return Diagnostic(
        "input_note",
        f"indenter '{name}': mean density {rho:.3g} kg/m^3 (1/{1.0 / ratio:.3g} of steel): read as a hollow or "
        "light ball; say so with a density_kg_m3 or hollow column (or check the mass and diameter units)",
    )


def young_modulus_diagnostic(young_modulus: float, flag: str = "--young-modulus") -> Diagnostic | None:
    """Warn if E [Pa] lies outside 10 kPa-10 GPa (MPa or GPa meant, or kPa as Pa)."""
    lo, hi = YOUNG_MODULUS_RANGE
    if lo <= young_modulus <= hi:
        return None
    if young_modulus < lo:
        guess = "MPa (e.g. 0.89 for 0.89e6 Pa)" if young_modulus < 1e3 else "kPa"
        return Diagnostic(
            "unit_suspect",
            f"{flag} {young_modulus:g} Pa is below 10 kPa, far softer than any rubber; was it meant in "
            f"{guess}? {flag} takes pascals",
        )
    return Diagnostic(
        "unit_suspect",
        f"{flag} {young_modulus:g} Pa is above 10 GPa, stiffer than any rubber; kPa written as Pa? "
        f"{flag} takes pascals",
    )


def predict_units_diagnostics(
    diameter: float | None = None,
    mass: float | None = None,
    critical_height: float | None = None,
    *,
    where: str = "predict",
) -> list[Diagnostic]:
    """Check the units of the values ``predict`` is given: a custom indenter's D [m] and M [kg], an h_c [m].

    A mass about 1000x off a steel sphere of its diameter (``--mass-g`` given in kg or mg), a diameter
    outside 0.1 mm-1 m, and a critical height outside the plausible drop heights
    (:data:`MIN_PLAUSIBLE_DROP`-:data:`MAX_PLAUSIBLE_DROP`) each give ``unit_suspect``.
    """
    out: list[Diagnostic] = []
    if diameter is not None and not (1e-4 <= diameter <= 1.0):
        out.append(
            Diagnostic(
                "unit_suspect",
                f"{where}: diameter {diameter * 1e3:.4g} mm is outside 0.1 mm-1 m; was --diameter-mm given in "
                f"{'m or cm' if diameter < 1e-4 else 'um'}? it takes millimetres",
            )
        )
    elif diameter is not None and mass is not None:
        ratio = mass / (math.pi / 6.0 * diameter**3 * STEEL_DENSITY)
        if not 1.0 / DENSITY_FACTOR <= ratio <= DENSITY_FACTOR:
            how, unit = (f"{ratio:.3g} times", "mg") if ratio > DENSITY_FACTOR else (f"1/{1.0 / ratio:.3g} of", "kg")
            out.append(
                Diagnostic(
                    "unit_suspect",
                    f"{where}: mass {mass * 1e3:.4g} g is {how} a steel sphere of diameter {diameter * 1e3:.4g} mm; "
                    f"was --mass-g given in {unit}? it takes grams (or --diameter-mm in another unit)",
                )
            )
    if critical_height is not None:
        d = height_column_diagnostic([critical_height], "critical_height_m", where, what="critical height")
        if d is not None:
            out.append(d)
    return out
