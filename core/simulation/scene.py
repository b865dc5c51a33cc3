"""Scenes for ``rebound simulate``: a TOML file parsed into a validated :class:`Scene`.

A scene names the rubber, the effects to simulate, their parameters, the
indenters and their drop heights, the fidelity and the measurement noise.
Everything is converted to SI here; the units of a scene file are the ones its
keys name (``_mm``, ``_g``) or the SI unit of the table below.

Tables and keys (see ``sample_data/scenes/*.toml`` for documented examples)::

    [rubber]            young_modulus [Pa], poisson [1], alpha0 [1] (bulk_loss),
                        dissipative_constant_s [s] (viscoelastic_loss),
                        density [kg m^-3] (adhesion.rayleigh_cap),
                        temperature_c [°C] (needs [wlf]: [adhesion] is then at t_ref_c)
    [wlf]               t_ref_c [°C], and c1 [1], c2 [K] or tg_c [°C] (the universal
                        constants at T_g): k(T) = k·a_Tⁿ, w independent of T
    [adhesion]          w [J m^-2] or kw [J m^-(2+n) s^n], k [m^-n s^n], n [1],
                        rayleigh_cap [bool]                    (effect adhesion)
    [air_drag]          density [kg m^-3], drag_coefficient [1] (effect air_drag)
    [[indenter]]        name (catalog name, list of catalog names, or a label),
                        diameter_mm, mass_g (custom), surface ("clean" | "talc"),
                        drop_heights_mm | drop_heights_hc | sweep, repeats,
                        hc_window = [low, high] (keep heights within low..high h_c),
                        effects (overrides [simulation].effects for this indenter)
    [simulation]        fidelity ("energy-balance" | "dynamics"), effects, rtol,
                        method, hertz_constant, bounces, gravity [m s^-2]
    [noise]             rebound_abs_mm, rebound_rel, threshold_rel, resolution_mm, seed
    [critical_heights]  indenters, rel, resolution_mm, tolerance

Errors are :class:`~reboundfit.diagnostics.InputError` on one line that name the file
and the table and key at fault.

Typed access to a parsed scene TOML, with one-line messages naming the file, table and key.

The scene model of ``rebound simulate``: rubber, effects' parameters, runs, noise (SI, validated).

The ``[[indenter]]`` tables of a scene: indenters, their surface, effects and drop heights (sweeps).

A scene's drops are counted from these tables before anything is allocated
(:func:`planned_drops`), and an indenter's name goes into CSVs and reports, so it must be one
plain line (:func:`check_name`).
"""

from __future__ import annotations

import math
import tomllib
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from reboundfit import catalog
from reboundfit.catalog import Indenter
from reboundfit.diagnostics import InputError
from reboundfit.equations.contact import elastic_constant
from reboundfit.equations.peers import reduced_modulus
from reboundfit.inputs import SCENE_LIMIT, read_input_bytes
from reboundfit.simulation.effects import EFFECT_NAMES, EFFECTS, EXCLUSIVE_EFFECTS
from reboundfit.units import HERTZ_CONSTANTS, STANDARD_GRAVITY

__all__ = [
    "Adhesion",
    "AirDrag",
    "CriticalSpec",
    "Heights",
    "Noise",
    "Rubber",
    "Run",
    "Scene",
    "load_scene",
    "parse_scene",
]


class SceneReader:
    """Typed getters that raise :class:`InputError` naming the file, table and key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, where: str, message: str) -> InputError:
        return InputError(f"{where}: {message}", file=self.source)

    def keys(self, t: Mapping[str, Any], valid: tuple[str, ...], where: str) -> None:
        for key in t:
            if key not in valid:
                raise self.error(where, f"unknown key '{key}' (valid: {', '.join(valid)})")

    def table(self, data: Mapping[str, Any], name: str, required: bool, why: str = "") -> Mapping[str, Any]:
        t = data.get(name)
        if t is None:
            if required:
                reason = f" (required by {why})" if why else ""
                raise self.error(f"[{name}]", f"table is missing{reason}")
            return {}
        if not isinstance(t, Mapping):
            raise self.error(f"[{name}]", "must be a table")
        return t

    def _raw_number(self, t: Mapping[str, Any], key: str, where: str) -> float:
        if key not in t:
            raise self.error(f"{where} {key}", "is required")
        x = t[key]
        if isinstance(x, bool) or not isinstance(x, int | float):
            raise self.error(f"{where} {key}", f"must be a number, got {x!r}")
        x = float(x)
        if not math.isfinite(x):
            raise self.error(f"{where} {key}", f"must be finite, got {x}")
        return x

    def number(self, t: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
        if key not in t and default is not None:
            return default
        return self._raw_number(t, key, where)

    def positive(self, t: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
        x = self.number(t, key, where, default)
        if not x > 0:
            raise self.error(f"{where} {key}", f"must be > 0, got {x:g}")
        return x

    def non_negative(self, t: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
        x = self.number(t, key, where, default)
        if x < 0:
            raise self.error(f"{where} {key}", f"must be >= 0, got {x:g}")
        return x

    def integer(
        self, t: Mapping[str, Any], key: str, where: str, default: int | None = None, minimum: int | None = None
    ) -> int:
        if key not in t:
            if default is None:
                raise self.error(f"{where} {key}", "is required")
            return default
        x = t[key]
        if isinstance(x, bool) or not isinstance(x, int):
            raise self.error(f"{where} {key}", f"must be an integer, got {x!r}")
        if minimum is not None and x < minimum:
            raise self.error(f"{where} {key}", f"must be >= {minimum}, got {x}")
        return int(x)

    def boolean(self, t: Mapping[str, Any], key: str, where: str, default: bool) -> bool:
        if key not in t:
            return default
        x = t[key]
        if not isinstance(x, bool):
            raise self.error(f"{where} {key}", f"must be true or false, got {x!r}")
        return x

    def numbers(self, t: Mapping[str, Any], key: str, where: str) -> tuple[float, ...]:
        x = t[key]
        if not isinstance(x, list):
            raise self.error(f"{where} {key}", f"must be a list of numbers, got {x!r}")
        out = []
        for item in x:
            if isinstance(item, bool) or not isinstance(item, int | float) or not math.isfinite(float(item)):
                raise self.error(f"{where} {key}", f"must be a list of finite numbers, got {item!r}")
            out.append(float(item))
        return tuple(out)

    def choice(self, t: Mapping[str, Any], key: str, valid: tuple[str, ...], where: str, default: str | None) -> str:
        if key not in t:
            if default is None:
                raise self.error(f"{where} {key}", f"is required ({' or '.join(valid)})")
            return default
        x = t[key]
        table = {c.lower(): c for c in valid}
        if isinstance(x, str) and x.strip().lower() in table:
            return table[x.strip().lower()]
        raise self.error(f"{where} {key}", f"must be one of {', '.join(valid)}, got {x!r}")

    def effects(self, t: Mapping[str, Any], where: str, default: tuple[str, ...] | None) -> tuple[str, ...]:
        if "effects" not in t:
            return () if default is None else default
        x = t["effects"]
        if not isinstance(x, list) or not all(isinstance(e, str) for e in x):
            raise self.error(f"{where} effects", f"must be a list of effect names, got {x!r}")
        out = []
        for e in x:
            name = e.strip()
            if name not in EFFECTS:
                raise self.error(f"{where} effects", f"unknown effect '{e}' (valid effects: {', '.join(EFFECT_NAMES)})")
            out.append(name)
        if len(set(out)) != len(out):
            dup = next(e for e in out if out.count(e) > 1)
            raise self.error(f"{where} effects", f"effect '{dup}' is named twice")
        if all(e in out for e in EXCLUSIVE_EFFECTS):
            a, b = EXCLUSIVE_EFFECTS
            raise self.error(
                f"{where} effects",
                f"'{a}' and '{b}' are two models of the bulk loss (constant alpha0, or the rate-dependent "
                "viscoelastic force): name one",
            )
        return tuple(out)


@dataclass(frozen=True)
class Rubber:
    """The rubber half-space.

    Attributes
    ----------
    young_modulus
        E [Pa].
    poisson
        ν [1].
    alpha0
        Bulk resilience α0 [1] (``None`` when ``bulk_loss`` is not simulated).
    density
        ρ [kg m^-3] (``None`` unless the Rayleigh cap needs it).
    dissipative_constant
        A [s] of ``viscoelastic_loss`` (``None`` when it is not simulated).
    temperature
        T [K] (``[rubber] temperature_c``), with ``[wlf]``; ``None`` when not given.
    """

    young_modulus: float
    poisson: float
    alpha0: float | None = None
    density: float | None = None
    dissipative_constant: float | None = None
    #: T [K] of the rubber (``[rubber] temperature_c``), or None (the [adhesion] values as given).
    temperature: float | None = None

    @property
    def elastic_constant(self) -> float:
        """``K = (4/3)E/(1 − ν²)`` [Pa]."""
        return float(elastic_constant(self.young_modulus, self.poisson))

    @property
    def reduced_modulus(self) -> float:
        """``E* = E/(1 − ν²)`` [Pa] (the rubber against a rigid indenter)."""
        return float(reduced_modulus(self.young_modulus, self.poisson))


@dataclass(frozen=True)
class Adhesion:
    """Parameters of the ``adhesion`` effect (Eqs 5-7).

    Attributes
    ----------
    w
        Dupré energy [J m^-2].
    k
        Crack-kinetics prefactor [m^-n s^n].
    n
        Crack-kinetics exponent [1].
    rayleigh_cap
        Cap the crack speed at the rubber's Rayleigh wave speed (dynamics only).
    """

    w: float
    k: float
    n: float
    rayleigh_cap: bool = False

    @property
    def kw(self) -> float:
        """⟨k·w⟩ [J m^-(2+n) s^n]."""
        return self.k * self.w


@dataclass(frozen=True)
class AirDrag:
    """Parameters of the ``air_drag`` effect: ``F = ½ ρ C_d A v²`` with ``A = πR²``.

    Attributes
    ----------
    density
        Air density ρ [kg m^-3].
    drag_coefficient
        C_d [1].
    """

    density: float
    drag_coefficient: float


@dataclass(frozen=True)
class Noise:
    """Measurement noise on the recorded rebound heights.

    ``h'_measured = h' + sqrt(abs² + (rel·h')²)·ε``, redrawn while outside (0, h]
    (a truncated normal), then rounded to ``resolution`` (never to 0 for a ball that
    bounced).  ``threshold_rel`` (energy-balance only) scatters the sticking threshold
    from drop to drop: a ball sticks when ``h ≤ h_c·exp(threshold_rel·ε)``.

    Attributes
    ----------
    rebound_abs
        Absolute σ [m].
    rebound_rel
        Relative σ [1].
    threshold_rel
        σ of ln h_c for the sticking threshold of each drop [1].
    resolution
        Recording resolution [m] (0 = none).
    seed
        Seed of the generator (all noise of a scene, drops first, then critical heights).
    """

    rebound_abs: float = 0.0
    rebound_rel: float = 0.0
    threshold_rel: float = 0.0
    resolution: float = 0.0
    seed: int = 0

    @property
    def active(self) -> bool:
        """True when any noise is drawn."""
        return bool(self.rebound_abs or self.rebound_rel or self.threshold_rel)


@dataclass(frozen=True)
class Heights:
    """Drop heights of a run.

    Attributes
    ----------
    values
        Heights [m] (``relative`` false) or multiples of the indenter's h_c.
    relative
        True when ``values`` are multiples of h_c (the h_c of the scene's fidelity).
    window
        ``(low, high)``: keep only heights within low·h_c .. high·h_c, or ``None``.
    """

    values: tuple[float, ...]
    relative: bool = False
    window: tuple[float, float] | None = None


@dataclass(frozen=True)
class Run:
    """One indenter dropped on one surface from a set of heights.

    Attributes
    ----------
    indenter
        The indenter.
    surface
        ``"clean"`` or ``"talc"``.
    heights
        Its drop heights.
    repeats
        Drops per height.
    effects
        Effects simulated for this run (adhesion only on a clean surface).
    """

    indenter: Indenter
    surface: str
    heights: Heights
    repeats: int
    effects: frozenset[str]

    @property
    def adhesive(self) -> bool:
        """True when the run simulates adhesion."""
        return "adhesion" in self.effects


@dataclass(frozen=True)
class CriticalSpec:
    """Measured critical heights to write (``[critical_heights]``).

    Attributes
    ----------
    indenters
        Names of the indenters (each has a clean run).
    rel
        σ of ln h_c of a measurement [1].
    resolution
        Recording resolution [m].
    tolerance
        Relative width at which the dynamics bisection stops [1].
    """

    indenters: tuple[str, ...]
    rel: float = 0.0
    resolution: float = 0.0
    tolerance: float = 1e-6


@dataclass(frozen=True)
class Scene:
    """A validated scene, SI throughout.

    Attributes
    ----------
    source
        File it came from (for messages).
    rubber, adhesion, air_drag
        Parameters (``adhesion``/``air_drag`` are ``None`` when not simulated).
    runs
        The drops to simulate, in scene order.
    fidelity
        ``"energy-balance"`` (closed form, Eqs 17-23) or ``"dynamics"`` (solve_ivp).
    effects
        Scene-level effects (each run may override).
    rtol
        Relative tolerance of the dynamics.
    method
        solve_ivp method (``"auto"``: the measured best, see :mod:`reboundfit.simulation.dynamics`).
    hertz_constant
        The 3.29 of Eqs 11 and 17 (energy-balance).
    bounces
        Maximum number of bounces per release (repeat until the ball sticks).
    gravity
        g [m s^-2].
    noise
        Measurement noise.
    critical
        Measured critical heights to write, or ``None``.
    """

    source: str
    rubber: Rubber
    adhesion: Adhesion | None
    air_drag: AirDrag | None
    runs: tuple[Run, ...]
    fidelity: str = "energy-balance"
    effects: frozenset[str] = field(default_factory=frozenset)
    rtol: float = 1e-9
    method: str = "auto"
    hertz_constant: float = HERTZ_CONSTANTS["paper"]
    bounces: int = 1
    gravity: float = STANDARD_GRAVITY
    noise: Noise = field(default_factory=Noise)
    critical: CriticalSpec | None = None

    @property
    def all_effects(self) -> frozenset[str]:
        """Union of the effects simulated by any run."""
        out: frozenset[str] = frozenset()
        for r in self.runs:
            out |= r.effects
        return out


SURFACES: tuple[str, ...] = ("clean", "talc")
_SWEEP_KEYS = ("from_mm", "to_mm", "from_hc", "to_hc", "num", "spacing")


def indenter_runs(r: SceneReader, t: Mapping[str, Any], where: str, eff: frozenset[str], explicit: bool) -> list[Run]:
    surface = r.choice(t, "surface", SURFACES, where, default=None)
    indenters = _indenters(r, t, where)
    if surface == "talc" and "adhesion" in eff:
        if explicit:
            raise r.error(
                f"{where} effects",
                '\'adhesion\' contradicts surface = "talc": talc powder prevents adhesion (use surface = "clean")',
            )
        eff = eff - {"adhesion"}  # scene-level adhesion applies to the clean runs only
    if surface == "clean" and "adhesion" not in eff:
        raise r.error(
            f"{where} surface",
            '"clean" means an adhesive surface but effect \'adhesion\' is not simulated: add "adhesion" to '
            'the effects, or drop on surface = "talc" for a non-adhesive contact',
        )
    heights = _heights(r, t, where, adhesive="adhesion" in eff)
    repeats = r.integer(t, "repeats", where, default=1, minimum=1)
    if repeats > 100_000:
        raise r.error(f"{where} repeats", f"must be <= 100000, got {repeats}")
    return [Run(ind, surface, heights, repeats, eff) for ind in indenters]


def _indenters(r: SceneReader, t: Mapping[str, Any], where: str) -> list[Indenter]:
    custom = "diameter_mm" in t or "mass_g" in t
    name = t.get("name")
    if isinstance(name, list):
        if custom:
            raise r.error(f"{where} name", "a list of names takes Table I indenters only (no diameter_mm/mass_g)")
        if not name:
            raise r.error(f"{where} name", "is an empty list")
        return [_catalog_indenter(r, n, where) for n in name]
    if name is not None and not isinstance(name, str):
        raise r.error(f"{where} name", f"must be a string or a list of strings, got {name!r}")
    if not custom:
        if name is None:
            raise r.error(where, "needs name = a Table I indenter (ball1-6, projectile1-4) or diameter_mm + mass_g")
        return [_catalog_indenter(r, name, where)]
    if "diameter_mm" not in t or "mass_g" not in t:
        missing = "mass_g" if "diameter_mm" in t else "diameter_mm"
        raise r.error(f"{where} {missing}", "is required for a custom indenter (give both diameter_mm and mass_g)")
    d = r.positive(t, "diameter_mm", where) * 1e-3
    m = r.positive(t, "mass_g", where) * 1e-3
    if name is None or not name.strip():
        name = f"custom_D{d * 1e3:g}mm_M{m * 1e3:g}g"
    name = name.strip()
    check_name(r, name, where)
    if "," in name or '"' in name:
        raise r.error(f"{where} name", f"{name!r} must not contain commas or quotes (it goes into a CSV)")
    known = catalog.lookup(name)
    if known is not None and (not math.isclose(known.diameter, d) or not math.isclose(known.mass, m)):
        raise r.error(
            f"{where} name",
            f"'{name}' is the Table I indenter {known.name} (D = {known.diameter * 1e3:g} mm, "
            f"M = {known.mass * 1e3:g} g); give a custom indenter another name",
        )
    return [Indenter(name, d, m, "custom" if known is None else known.kind)]


def _catalog_indenter(r: SceneReader, name: Any, where: str) -> Indenter:
    if not isinstance(name, str):
        raise r.error(f"{where} name", f"must be a string, got {name!r}")
    check_name(r, name, where)
    ind = catalog.lookup(name)
    if ind is None:
        raise r.error(
            f"{where} name",
            f"unknown indenter '{name}': Table I has ball1-ball6 and projectile1-projectile4 "
            "(or give diameter_mm and mass_g)",
        )
    return ind


def _heights(r: SceneReader, t: Mapping[str, Any], where: str, adhesive: bool) -> Heights:
    given = [k for k in ("drop_heights_mm", "drop_heights_hc", "sweep") if k in t]
    if len(given) != 1:
        if not given:
            raise r.error(where, "needs drop heights: drop_heights_mm, drop_heights_hc or sweep")
        raise r.error(where, f"give one of drop_heights_mm, drop_heights_hc, sweep (got {', '.join(given)})")
    key = given[0]
    window = None
    if "hc_window" in t:
        lo_hi = r.numbers(t, "hc_window", where)
        if len(lo_hi) != 2 or not 0.0 < lo_hi[0] < lo_hi[1]:
            raise r.error(f"{where} hc_window", f"must be [low, high] with 0 < low < high, got {list(lo_hi)}")
        window = (lo_hi[0], lo_hi[1])
    if key == "sweep":
        values, relative = _sweep(r, t["sweep"], f"{where} sweep")
    else:
        values = r.numbers(t, key, where)
        if not values:
            raise r.error(f"{where} {key}", "is empty")
        if any(not x > 0 for x in values):
            bad = next(x for x in values if not x > 0)
            raise r.error(f"{where} {key}", f"must be > 0, got {bad:g}")
        relative = key == "drop_heights_hc"
        if not relative:
            values = tuple(x * 1e-3 for x in values)
    if (relative or window is not None) and not adhesive:
        what = "hc_window" if window is not None and not relative else key
        raise r.error(f"{where} {what}", "needs a critical height, i.e. an adhesive run (clean surface + adhesion)")
    return Heights(tuple(values), relative, window)


def _sweep(r: SceneReader, t: Any, where: str) -> tuple[tuple[float, ...], bool]:
    if not isinstance(t, Mapping):
        raise r.error(where, "must be an inline table, e.g. sweep = { from_mm = 5, to_mm = 2000, num = 30 }")
    r.keys(t, _SWEEP_KEYS, where)
    mm = "from_mm" in t or "to_mm" in t
    hc = "from_hc" in t or "to_hc" in t
    if mm == hc:
        raise r.error(where, "give from_mm and to_mm, or from_hc and to_hc")
    lo_key, hi_key = ("from_mm", "to_mm") if mm else ("from_hc", "to_hc")
    for key in (lo_key, hi_key, "num"):
        if key not in t:
            raise r.error(f"{where} {key}", "is required")
    lo = r.positive(t, lo_key, where)
    hi = r.positive(t, hi_key, where)
    num = r.integer(t, "num", where, minimum=1)
    if num > MAX_DROPS:
        raise r.error(f"{where} num", f"must be <= {MAX_DROPS:,} (the most drops a scene may ask for), got {num}")
    if hi < lo or (num > 1 and hi == lo):
        raise r.error(f"{where} {hi_key}", f"must be > {lo_key} ({lo:g}), got {hi:g}")
    spacing = r.choice(t, "spacing", ("log", "linear"), where, default="log")
    grid = np.geomspace(lo, hi, num) if spacing == "log" else np.linspace(lo, hi, num)
    if mm:
        grid = grid * 1e-3
    return tuple(float(x) for x in grid), hc


#: Unicode categories refused in names: control characters (CR, LF, TAB, U+0085, ...), format
#: characters (bidi overrides, zero-width), line and paragraph separators (U+2028, U+2029).
_BAD_CATEGORIES = ("Cc", "Cf", "Zl", "Zp")


def check_name(r: SceneReader, name: str, where: str) -> None:
    """Refuse a name with a control character or line separator, showing it with ``repr``."""
    for ch in name:
        if unicodedata.category(ch) in _BAD_CATEGORIES:
            raise r.error(
                f"{where} name",
                f"{name!r} contains the control character or line separator U+{ord(ch):04X} "
                f"({unicodedata.name(ch, 'unnamed')}); use a plain one-line name",
            )


def planned_drops(r: SceneReader, t: Mapping[str, Any], where: str) -> tuple[int, str]:
    """Releases an ``[[indenter]]`` table asks for, and how (heights × repeats × indenters), before any allocation.

    The fields are validated as integers here; everything else is validated when the run is built.
    """
    if isinstance(t.get("sweep"), Mapping) and "num" in t["sweep"]:
        heights, field = r.integer(t["sweep"], "num", f"{where} sweep", minimum=1), "sweep num"
    else:
        key = next((k for k in ("drop_heights_mm", "drop_heights_hc") if k in t), None)
        values = t.get(key) if key else None
        heights, field = (len(values), f"len({key})") if isinstance(values, list) else (1, "heights")
    repeats = r.integer(t, "repeats", where, default=1, minimum=1)
    names = t.get("name")
    count = len(names) if isinstance(names, list) and names else 1
    how = f"{field} ({heights}) × repeats ({repeats})" + (f" × {count} indenters" if count > 1 else "")
    return heights * repeats * count, how


FIDELITIES: tuple[str, ...] = ("energy-balance", "dynamics")
METHODS: tuple[str, ...] = ("auto", "RK45", "DOP853", "LSODA", "Radau", "BDF", "RK23")

_TOP_KEYS = ("rubber", "adhesion", "air_drag", "indenter", "simulation", "noise", "critical_heights", "wlf")
_RUBBER_KEYS = ("young_modulus", "poisson", "alpha0", "dissipative_constant_s", "density", "temperature_c")
_WLF_KEYS = ("c1", "c2", "tg_c", "t_ref_c")
_ADHESION_KEYS = ("w", "kw", "k", "n", "rayleigh_cap")
_AIR_KEYS = ("density", "drag_coefficient")
_INDENTER_KEYS = (
    "name",
    "diameter_mm",
    "mass_g",
    "surface",
    "drop_heights_mm",
    "drop_heights_hc",
    "sweep",
    "repeats",
    "hc_window",
    "effects",
)
_SIM_KEYS = ("fidelity", "effects", "rtol", "method", "hertz_constant", "bounces", "gravity")
_NOISE_KEYS = ("rebound_abs_mm", "rebound_rel", "threshold_rel", "resolution_mm", "seed")
_CRIT_KEYS = ("indenters", "rel", "resolution_mm", "tolerance")

#: Most drops a scene may ask for (releases × bounces).  Lowered from the 10^7 documented before
#: (issue 20: a scene at that cap ended in MemoryError): measured, 10^6 closed-form drops of one
#: indenter take 13 s of CPU and 0.85 GB peak (``rebound simulate``, ``/usr/bin/time -v``), so 10^7
#: would need ~8 GB.  Beyond it: several scenes with different seeds, their drops.csv concatenated.
MAX_DROPS = 1_000_000

#: Largest [air_drag] density [kg m^-3] and drag coefficient [1] (issue 20: 10^6 and 1000 ran for over
#: 90 s).  Measured at both caps (bounces_gravity_air.toml, 1 m drop, 20 bounces): 1.2 s of CPU; at
#: 10^6 and 1000, still running after 120 s (18 s of CPU on a loaded machine).
MAX_AIR_DENSITY = 2000.0
MAX_DRAG_COEFFICIENT = 10.0

#: Bounds of the dynamics tolerance.
RTOL_RANGE: tuple[float, float] = (1e-14, 1e-1)


# ----------------------------------------------------------------------------------------------
# Reading
# ----------------------------------------------------------------------------------------------


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file.

    Raises
    ------
    InputError
        Missing or unreadable file, malformed TOML (with its line), unknown tables or
        keys, unknown effects (listing the valid ones), a parameter missing for an
        effect, contradictory effects, or non-physical values (naming the parameter).
    """
    p = Path(path)
    try:
        raw = read_input_bytes(p, what="scene file", limit=SCENE_LIMIT)
    except FileNotFoundError:
        raise InputError("no such file", file=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror or exc})", file=str(path)) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file (is it a TOML scene?)", file=str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML: {exc}", file=str(path)) from None
    return parse_scene(data, source=str(path))


def parse_scene(data: Mapping[str, Any], source: str = "<scene>") -> Scene:
    """Validate a scene given as a dict (the parsed TOML); see :func:`load_scene`."""
    r = SceneReader(source)
    r.keys(data, _TOP_KEYS, "scene")
    sim = r.table(data, "simulation", required=False)
    r.keys(sim, _SIM_KEYS, "[simulation]")
    fidelity = r.choice(sim, "fidelity", FIDELITIES, "[simulation]", default="energy-balance")
    scene_effects = r.effects(sim, "[simulation]", default=())
    indenter_tables = _indenter_tables(r, data)
    run_effects = _run_effects(r, indenter_tables, scene_effects)
    needed: set[str] = set()
    for (eff, _), t in zip(run_effects, indenter_tables, strict=True):
        surface = str(t.get("surface", "")).strip().lower()
        needed |= {e for e in eff if not (e == "adhesion" and surface == "talc")}
    crit_table = data.get("critical_heights")
    if crit_table is not None and not isinstance(crit_table, Mapping):
        raise r.error("critical_heights", "must be a table: [critical_heights]")
    rubber, adhesion, air = _materials(r, data, needed, fidelity)
    settings = _settings(r, sim)
    _check_drop_count(r, indenter_tables, settings["bounces"])
    noise = _noise(r, r.table(data, "noise", required=False))
    if noise.threshold_rel and fidelity != "energy-balance":
        raise r.error(
            "[noise] threshold_rel",
            'scatters the closed form\'s sticking threshold; it is not defined for fidelity "dynamics"',
        )
    runs: list[Run] = []
    for i, (t, (eff, explicit)) in enumerate(zip(indenter_tables, run_effects, strict=True), start=1):
        runs.extend(indenter_runs(r, t, f"[[indenter]] #{i}", eff, explicit))
    critical = None if crit_table is None else _critical(r, crit_table, runs)
    if noise.threshold_rel and not any(run.adhesive for run in runs):
        raise r.error("[noise] threshold_rel", "needs a clean (adhesive) run: only clean drops have a threshold")
    return Scene(
        source=source,
        rubber=rubber,
        adhesion=adhesion,
        air_drag=air,
        runs=tuple(runs),
        fidelity=fidelity,
        effects=frozenset(scene_effects),
        noise=noise,
        critical=critical,
        **settings,
    )


def _indenter_tables(r: SceneReader, data: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    tables = data.get("indenter")
    if tables is None:
        raise r.error("scene", "needs at least one [[indenter]] table")
    if isinstance(tables, Mapping) or not isinstance(tables, list):
        raise r.error("indenter", "must be an array of tables: write [[indenter]], not [indenter]")
    if not tables:
        raise r.error("scene", "needs at least one [[indenter]] table")
    for i, t in enumerate(tables, start=1):
        where = f"[[indenter]] #{i}"
        if not isinstance(t, Mapping):
            raise r.error(where, "must be a table")
        r.keys(t, _INDENTER_KEYS, where)
    return tables


def _run_effects(
    r: SceneReader, tables: list[Mapping[str, Any]], scene_effects: tuple[str, ...]
) -> list[tuple[frozenset[str], bool]]:
    """Each table's effects and whether it names them itself (parameters are required only for those needed)."""
    out = []
    for i, t in enumerate(tables, start=1):
        explicit = "effects" in t
        eff = r.effects(t, f"[[indenter]] #{i}", default=None) if explicit else scene_effects
        out.append((frozenset(eff), explicit))
    return out


def _materials(
    r: SceneReader, data: Mapping[str, Any], needed: set[str], fidelity: str
) -> tuple[Rubber, Adhesion | None, AirDrag | None]:
    """Return the rubber and the parameters of the effects some run needs."""
    rubber = _rubber(r, r.table(data, "rubber", required=True), "bulk_loss" in needed, "viscoelastic_loss" in needed)
    adhesion = None
    if "adhesion" in needed:
        adhesion = _adhesion(r, r.table(data, "adhesion", required=True, why="effect 'adhesion'"))
        if rubber.temperature is not None:
            adhesion = _shifted(r, r.table(data, "wlf", required=True, why="[rubber] temperature_c"), rubber, adhesion)
        if adhesion.rayleigh_cap and rubber.density is None:
            raise r.error("[rubber] density", "is required by [adhesion] rayleigh_cap = true (Rayleigh wave speed)")
        if adhesion.rayleigh_cap and fidelity != "dynamics":
            raise r.error(
                "[adhesion] rayleigh_cap",
                "caps the crack speed of the dynamics; the energy-balance closed form has no crack speed "
                'to cap (use fidelity = "dynamics" or remove it)',
            )
    air = None
    if "air_drag" in needed:
        air = _air(r, r.table(data, "air_drag", required=True, why="effect 'air_drag'"))
    if "gravity_in_contact" in needed and fidelity != "dynamics":
        raise r.error(
            "[simulation] effects",
            "'gravity_in_contact' contradicts fidelity \"energy-balance\": the closed form (Hertz impact "
            'theory) neglects the weight during contact; use fidelity = "dynamics"',
        )
    return rubber, adhesion, air


def _settings(r: SceneReader, sim: Mapping[str, Any]) -> dict[str, Any]:
    """rtol, method, hertz_constant, bounces and gravity of ``[simulation]``."""
    rtol = r.number(sim, "rtol", "[simulation]", default=1e-9)
    if not RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]:
        raise r.error("[simulation] rtol", f"must lie in [{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g}], got {rtol:g}")
    bounces = r.integer(sim, "bounces", "[simulation]", default=1, minimum=1)
    if bounces > 10_000:
        raise r.error("[simulation] bounces", f"must be <= 10000, got {bounces}")
    return {
        "rtol": rtol,
        "method": r.choice(sim, "method", METHODS, "[simulation]", default="auto"),
        "hertz_constant": _hertz_constant(r, sim),
        "bounces": bounces,
        "gravity": r.positive(sim, "gravity", "[simulation]", default=STANDARD_GRAVITY),
    }


def _check_drop_count(r: SceneReader, tables: list[Mapping[str, Any]], bounces: int) -> None:
    """Refuse a scene whose drops (heights × repeats × indenters, × bounces) exceed :data:`MAX_DROPS`.

    Counted from the tables before any height is computed, so a huge ``num`` costs nothing.
    """
    total = 0
    terms = []
    for i, t in enumerate(tables, start=1):
        count, how = planned_drops(r, t, f"[[indenter]] #{i}")
        total += count
        terms.append(f"#{i}: {how}")
        if total * bounces > MAX_DROPS:
            times = f" × bounces ({bounces})" if bounces > 1 else ""
            raise r.error(
                "scene",
                f"asks for {total * bounces:.3g} drops ({'; '.join(terms)}){times}, more than the limit of "
                f"{MAX_DROPS:,} (about 0.85 GB of memory): lower the sweep num, the drop heights, repeats or "
                "[simulation] bounces; for more, simulate several scenes with different [noise] seed and "
                "concatenate their drops.csv",
            )


# ----------------------------------------------------------------------------------------------
# Tables
# ----------------------------------------------------------------------------------------------


def _rubber(r: SceneReader, t: Mapping[str, Any], bulk_loss: bool, viscoelastic: bool) -> Rubber:
    where = "[rubber]"
    r.keys(t, _RUBBER_KEYS, where)
    e = r.positive(t, "young_modulus", where)
    nu = r.number(t, "poisson", where)
    if not -1.0 < nu <= 0.5:
        raise r.error(f"{where} poisson", f"must satisfy -1 < poisson <= 0.5, got {nu:g}")
    alpha0 = None
    if bulk_loss:
        if "alpha0" not in t:
            raise r.error(f"{where} alpha0", "is required by effect 'bulk_loss' (talc resilience h'/h)")
        alpha0 = r.number(t, "alpha0", where)
        if not 0.0 < alpha0 <= 1.0:
            raise r.error(f"{where} alpha0", f"must satisfy 0 < alpha0 <= 1, got {alpha0:g}")
    dissipative = None
    if viscoelastic:
        if "dissipative_constant_s" not in t:
            raise r.error(
                f"{where} dissipative_constant_s",
                "is required by effect 'viscoelastic_loss' (the dissipative constant A [s])",
            )
        dissipative = r.positive(t, "dissipative_constant_s", where)
    density = r.positive(t, "density", where) if "density" in t else None
    temperature = None
    if "temperature_c" in t:
        temperature = r.number(t, "temperature_c", where) + 273.15
        if temperature <= 0:
            raise r.error(f"{where} temperature_c", f"must be above -273.15 °C, got {temperature - 273.15:g}")
    return Rubber(e, nu, alpha0, density, dissipative, temperature)


def _shifted(r: SceneReader, t: Mapping[str, Any], rubber: Rubber, adhesion: Adhesion) -> Adhesion:
    """Return the adhesion at the rubber's temperature: k(T) = k·a_T(T)ⁿ (WLF), w unchanged ([adhesion] at T_ref)."""
    from reboundfit.equations.viscoelastic import constants_at, log10_shift

    where = "[wlf]"
    r.keys(t, _WLF_KEYS, where)
    if "t_ref_c" not in t:
        raise r.error(f"{where} t_ref_c", "is required: the temperature [°C] at which [adhesion] holds")
    t_ref = r.number(t, "t_ref_c", where) + 273.15
    if "tg_c" in t:
        if "c1" in t or "c2" in t:
            raise r.error(where, "give c1 and c2, or tg_c (the universal constants at T_g), not both")
        c1, c2 = constants_at(t_ref, r.number(t, "tg_c", where) + 273.15)
    elif "c1" in t and "c2" in t:
        c1, c2 = r.positive(t, "c1", where), r.positive(t, "c2", where)
    else:
        raise r.error(where, "needs c1 and c2 [K], or tg_c [°C] (the universal constants 17.44, 51.6 K at T_g)")
    assert rubber.temperature is not None
    if c2 + rubber.temperature - t_ref <= 0:
        raise r.error(f"{where} c2", "puts [rubber] temperature_c beyond the WLF pole (C2 + T − T_ref ≤ 0)")
    lg = float(log10_shift(rubber.temperature, t_ref, c1, c2))
    return Adhesion(adhesion.w, adhesion.k * 10.0 ** (adhesion.n * lg), adhesion.n, adhesion.rayleigh_cap)


def _adhesion(r: SceneReader, t: Mapping[str, Any]) -> Adhesion:
    where = "[adhesion]"
    r.keys(t, _ADHESION_KEYS, where)
    for key in ("k", "n"):
        if key not in t:
            raise r.error(f"{where} {key}", "is required by effect 'adhesion'")
    if "w" in t and "kw" in t:
        raise r.error(where, "give w or kw (= k·w), not both")
    if "w" not in t and "kw" not in t:
        raise r.error(f"{where} w", "is required by effect 'adhesion' (or give kw = k·w)")
    k = r.positive(t, "k", where)
    n = r.number(t, "n", where)
    if not 0.0 < n < 2.0:
        raise r.error(f"{where} n", f"must satisfy 0 < n < 2, got {n:g}")
    w = r.positive(t, "w", where) if "w" in t else r.positive(t, "kw", where) / k
    cap = r.boolean(t, "rayleigh_cap", where, default=False)
    return Adhesion(w, k, n, cap)


def _air(r: SceneReader, t: Mapping[str, Any]) -> AirDrag:
    where = "[air_drag]"
    r.keys(t, _AIR_KEYS, where)
    for key in _AIR_KEYS:
        if key not in t:
            raise r.error(f"{where} {key}", "is required by effect 'air_drag'")
    rho, cd = r.positive(t, "density", where), r.positive(t, "drag_coefficient", where)
    if rho > MAX_AIR_DENSITY:
        raise r.error(
            f"{where} density",
            f"must be <= {MAX_AIR_DENSITY:g} kg m^-3 (air is 1.2, water 1000), got {rho:g}: a denser medium makes "
            "the flight a stiff problem the dynamics integrate for minutes",
        )
    if cd > MAX_DRAG_COEFFICIENT:
        raise r.error(
            f"{where} drag_coefficient",
            f"must be <= {MAX_DRAG_COEFFICIENT:g} (a sphere's is 0.47), got {cd:g}: a larger one makes the flight a "
            "stiff problem the dynamics integrate for minutes",
        )
    return AirDrag(rho, cd)


def _noise(r: SceneReader, t: Mapping[str, Any]) -> Noise:
    where = "[noise]"
    r.keys(t, _NOISE_KEYS, where)
    return Noise(
        rebound_abs=r.non_negative(t, "rebound_abs_mm", where, default=0.0) * 1e-3,
        rebound_rel=r.non_negative(t, "rebound_rel", where, default=0.0),
        threshold_rel=r.non_negative(t, "threshold_rel", where, default=0.0),
        resolution=r.non_negative(t, "resolution_mm", where, default=0.0) * 1e-3,
        seed=r.integer(t, "seed", where, default=0, minimum=0),
    )


def _hertz_constant(r: SceneReader, sim: Mapping[str, Any]) -> float:
    if "hertz_constant" not in sim:
        return HERTZ_CONSTANTS["paper"]
    raw = sim["hertz_constant"]
    if isinstance(raw, str):
        key = raw.strip().lower()
        if key not in HERTZ_CONSTANTS:
            valid = ", ".join(f'"{k}"' for k in HERTZ_CONSTANTS)
            raise r.error("[simulation] hertz_constant", f'must be {valid} or a number, got "{raw}"')
        return HERTZ_CONSTANTS[key]
    return r.positive(sim, "hertz_constant", "[simulation]")


def _critical(r: SceneReader, t: Mapping[str, Any], runs: list[Run]) -> CriticalSpec:
    where = "[critical_heights]"
    r.keys(t, _CRIT_KEYS, where)
    adhesive = {run.indenter.name: run for run in runs if run.adhesive}
    if not adhesive:
        raise r.error(where, "needs a clean run with effect 'adhesion': without adhesion there is no critical height")
    if "indenters" in t:
        names = t["indenters"]
        if not isinstance(names, list) or not all(isinstance(x, str) for x in names) or not names:
            raise r.error(f"{where} indenters", "must be a non-empty list of indenter names")
        resolved = []
        for nm in names:
            ind = catalog.lookup(nm)
            key = ind.name if ind is not None and ind.name in adhesive else nm.strip()
            if key not in adhesive:
                raise r.error(f"{where} indenters", f"'{nm}' has no clean (adhesive) run in this scene")
            resolved.append(key)
        names_t = tuple(dict.fromkeys(resolved))
    else:
        names_t = tuple(adhesive)
    tol = r.positive(t, "tolerance", where, default=1e-6)
    if not 1e-12 <= tol <= 0.1:
        raise r.error(f"{where} tolerance", f"must lie in [1e-12, 0.1], got {tol:g}")
    return CriticalSpec(
        names_t,
        rel=r.non_negative(t, "rel", where, default=0.0),
        resolution=r.non_negative(t, "resolution_mm", where, default=0.0) * 1e-3,
        tolerance=tol,
    )


# ----------------------------------------------------------------------------------------------
# Typed access with one-line messages
# ----------------------------------------------------------------------------------------------
