"""Domain checks that name the offending parameter.

Each check converts its argument to a float array, refuses NaN and infinities,
and raises :class:`~reboundfit.errors.DomainError` naming the parameter.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reboundfit.errors import DomainError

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
