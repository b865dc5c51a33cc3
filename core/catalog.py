"""Table I of the paper: the ten indenters (six balls, four projectiles)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from reboundfit.diagnostics import DomainError, ReboundError


def _positive(name: str, value: object) -> float:
    """``value`` as a float > 0, with :func:`reboundfit.validate.positive`'s messages.

    Pure Python, so that the catalog (``rebound catalog``) does not import numpy.
    """
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise DomainError(name, f"must be a number, got {value!r}") from exc
    if not math.isfinite(x):
        raise DomainError(name, "must be finite (got NaN or infinity)")
    if x <= 0:
        raise DomainError(name, f"must be > 0, got {x:g}")
    return x


@dataclass(frozen=True)
class Indenter:
    """A rigid indenter with a spherical tip.

    Attributes
    ----------
    name
        Label, e.g. ``ball3``.
    diameter
        Diameter of curvature D [m] (Table I).
    mass
        Mass M [kg].
    kind
        ``"ball"``, ``"projectile"`` or ``"custom"``.
    """

    name: str
    diameter: float
    mass: float
    kind: str = "custom"

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", _positive("diameter", self.diameter))
        object.__setattr__(self, "mass", _positive("mass", self.mass))

    @property
    def radius(self) -> float:
        """Radius of curvature ``R = D/2`` [m]."""
        return self.diameter / 2.0


_TABLE_I = (  # (name, diameter [mm], mass [g])
    ("ball1", 2, 0.033),
    ("ball2", 3, 0.112),
    ("ball3", 4, 0.262),
    ("ball4", 6, 0.876),
    ("ball5", 8, 2.092),
    ("ball6", 10, 4.077),
    ("projectile1", 4, 0.173),
    ("projectile2", 4, 0.327),
    ("projectile3", 3, 0.262),
    ("projectile4", 6, 0.262),
)

#: Table I, keyed by name, in SI.
CATALOG: dict[str, Indenter] = {
    name: Indenter(name, d * 1e-3, m * 1e-3, name.rstrip("0123456789")) for name, d, m in _TABLE_I
}


def _table_number(what: str, number: object, top: int) -> int:
    """Return ``number`` as a Python int in 1..top: any integer type (numpy's too), never a bool, a float or text."""
    import operator

    if isinstance(number, bool) or type(number).__name__ in ("bool", "bool_"):
        raise DomainError(what, f"must be a number 1-{top}, got the boolean {number!r}")
    try:
        k = operator.index(number)  # type: ignore[arg-type]  # int, numpy integers; refuses floats and strings
    except TypeError:
        raise DomainError(what, f"Table I has {what}s 1-{top}: give a whole number, got {number!r}") from None
    if not 1 <= k <= top:
        raise DomainError(what, f"Table I has {what}s 1-{top}, got {k}")
    return k


def ball(number: int) -> Indenter:
    """Steel ball no. ``number`` (1-6) of Table I (any integer type; a bool is refused)."""
    return CATALOG[f"ball{_table_number('ball', number, 6)}"]


def projectile(number: int) -> Indenter:
    """Projectile no. ``number`` (1-4) of Table I (any integer type; a bool is refused)."""
    return CATALOG[f"projectile{_table_number('projectile', number, 4)}"]


# resolve_indenter's arguments are named ball and projectile, like these functions.
_ball, _projectile = ball, projectile


def lookup(name: str) -> Indenter | None:
    """Catalog entry for ``name`` (case and spaces ignored), or ``None``."""
    return CATALOG.get(name.strip().lower().replace(" ", "").replace("_", ""))


def resolve_indenter(
    ball: int | None = None,
    projectile: int | None = None,
    diameter_mm: float | None = None,
    mass_g: float | None = None,
) -> Indenter:
    """Return the indenter named by exactly one of: a ball number, a projectile number, or a diameter [mm] and mass [g].

    Raises
    ------
    ReboundError
        Unless exactly one choice is made (and a custom indenter has both its diameter and mass).
    """
    chosen = sum(x is not None for x in (ball, projectile)) + (diameter_mm is not None or mass_g is not None)
    if chosen != 1:
        raise ReboundError("give exactly one of ball=N, projectile=N, or diameter_mm=D with mass_g=M")
    if ball is not None:
        return _ball(ball)
    if projectile is not None:
        return _projectile(projectile)
    if diameter_mm is None or mass_g is None:
        raise ReboundError("a custom indenter needs both diameter_mm and mass_g")
    return Indenter(f"custom D={diameter_mm:g}mm M={mass_g:g}g", diameter_mm * 1e-3, mass_g * 1e-3)
