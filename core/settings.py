"""The settings of a fit: one :class:`FitSettings`, one grammar for every way of giving them.

A fit is configured by a TOML file (``rebound fit --config FILE``, or a batch sample's ``fit.toml``),
by command-line flags, or by keyword arguments of :func:`reboundfit.fit` / :func:`~reboundfit.run.fit.run_fit`.
All of them are read by :func:`parse_settings` against the one key table :data:`KEYS`, checked by the same
validators, and layered by :meth:`FitSettings.layered` (later layers win; ``fix`` and ``bounds`` merge).

The TOML grammar (units as the CLI flags name them, converted to SI on reading)::

    young_modulus = 890000.0      # E [Pa]
    poisson = 0.5                 # ν [1]
    k = 1440.0                    # crack-kinetics prefactor [m^-n s^n]
    procedure_n = 0.55            # n assumed by the paper's procedure (Eq 17), or "auto"
    bootstrap = 0                 # bootstrap resamples (0: profile likelihood)
    seed = 0
    error_model = "estimate"      # or "fixed"
    bulk_loss = "constant"        # or "viscoelastic"
    model = "closed-form"         # or "dynamics"
    alpha0_model = "constant"     # or "power": alpha0(v) = alpha0 (v/v_ref)^m
    likelihood = "gaussian"       # or "student_t"
    nu = 4.0                      # its degrees of freedom
    screen_outliers = true
    adhesion_level = 0.01         # p of the test against h' = alpha0 h
    ball_density = 7800.0         # kg/m^3, balls the CSV does not describe (optional)
    timing_error = 0.001          # s, sigma of an acoustic flight time (optional: estimated)
    air_drag = 0.47               # drag coefficient of the balls (optional: no drag correction)
    air_density = 1.204           # kg/m^3, of the drag correction
    wlf_c1 = 8.86                 # --temperature-series: WLF C1 at T_ref held [1] (optional; else fitted)
    wlf_c2 = 101.6                # ... and C2 [K]; or wlf_tg_c = -68.0 (universal constants at T_g [°C])
    t_ref_c = 25.0                # reference temperature [°C] (optional; default mid-series)

    [conditions]                  # the test conditions, carried into the reports (not fit settings)
    temperature_c = 23.0          # [°C], in (-273.15, 1000)
    humidity_percent = 50.0       # [%], in [0, 100]
    thickness_mm = 12.5           # [mm], > 0
    hardness = "40 IRHD"          # a string or a number; so are conditioning, instrument, operator, notes
    lot = "B-17"                  # any other key (letters, digits, _) kept as given, a string or a number

    [parameters.n]                # alpha0, n, kw (SI), sigma_abs_mm [mm], sigma_rel [1]
    value = 0.55
    vary = false                  # held at value
    [parameters.alpha0]
    min = 0.4                     # bounds of a fitted parameter
    max = 0.8

Inside the library everything is SI: a held σ_abs is ``fix["sigma_abs"]`` in metres; only this module's
edge (TOML, flags) speaks of ``sigma_abs_mm``.  ``report.json``'s ``"config"`` is
:meth:`FitSettings.to_config`, in the TOML grammar, so :meth:`FitSettings.to_toml` reproduces the run.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from reboundfit.diagnostics import InputError
from reboundfit.inputs import SCENE_LIMIT, read_input_bytes
from reboundfit.params import PAPER

#: File name of a batch sample's settings, inside the sample folder.
SAMPLE_CONFIG_NAME = "fit.toml"
#: Largest number of bootstrap resamples (each costs one refit; 10^5 is hours on a big campaign).
BOOTSTRAP_CAP = 100_000
#: Seeds are NumPy ``SeedSequence`` entropy of one 32-bit word.
SEED_CAP = 2**32

#: Fitted parameters that may be held or bounded: SI name -> (name at the edge, factor edge -> SI).
PARAMETERS: dict[str, tuple[str, float]] = {
    "alpha0": ("alpha0", 1.0),
    "n": ("n", 1.0),
    "kw": ("kw", 1.0),
    "sigma_abs": ("sigma_abs_mm", 1e-3),
    "sigma_rel": ("sigma_rel", 1.0),
}
_EDGE_PARAMETERS = {edge: (si, f) for si, (edge, f) in PARAMETERS.items()}
#: Keys of a ``[parameters.NAME]`` table.
PARAMETER_KEYS = ("value", "vary", "min", "max")
#: The test conditions the standards ask for (ISO 4662, ASTM D7121); other keys are kept as given.
CONDITION_KEYS = (
    "temperature_c",
    "humidity_percent",
    "thickness_mm",
    "hardness",
    "conditioning",
    "instrument",
    "operator",
    "notes",
)
#: The numeric conditions: name -> (low, high, low included, high included, what), the unit in the name.
NUMERIC_CONDITIONS: dict[str, tuple[float, float, bool, bool, str]] = {
    "temperature_c": (-273.15, 1000.0, False, False, "a temperature in °C"),
    "humidity_percent": (0.0, 100.0, True, True, "a relative humidity in %"),
    "thickness_mm": (0.0, math.inf, False, False, "a thickness in mm"),
}


class SettingsError(InputError):
    """A setting that is unknown, of the wrong type or out of its domain (the message names it and where)."""


def _number(where: str, x: Any) -> float:
    # numpy scalars are numbers; bool is not (True would silently be 1).
    if isinstance(x, bool) or not hasattr(x, "__float__") or isinstance(x, str):
        raise SettingsError(f"{where}: must be a number, got {x!r}")
    if getattr(x, "ndim", 0) != 0:  # an array has __float__ but is not one number
        raise SettingsError(f"{where}: must be one number, got an array of shape {getattr(x, 'shape', '?')}")
    value = float(x)
    if not math.isfinite(value):
        raise SettingsError(f"{where}: must be a finite number, got {x!r}")
    return value


def _positive(where: str, x: Any) -> float:
    value = _number(where, x)
    if value <= 0:
        raise SettingsError(f"{where}: must be > 0, got {x!r}")
    return value


def _poisson(where: str, x: Any) -> float:
    value = _number(where, x)
    if not -1 < value <= 0.5:
        raise SettingsError(f"{where}: must be a Poisson's ratio with -1 < ν <= 0.5, got {x!r}")
    return value


def _procedure_n(where: str, x: Any) -> float | str:
    if isinstance(x, str):
        if x.strip().lower() == "auto":
            return "auto"
        try:
            x = float(x)
        except ValueError:
            raise SettingsError(f'{where}: must be a number with 0 < n < 1 or "auto", got {x!r}') from None
    value = _number(where, x)
    if not 0 < value < 1:
        raise SettingsError(f'{where}: must be a number with 0 < n < 1 or "auto", got {x!r}')
    return value


def _whole(low: int, cap: int, hint: str) -> Callable[[str, Any], int]:
    def check(where: str, x: Any) -> int:
        if isinstance(x, bool) or not hasattr(x, "__index__"):
            if isinstance(x, float) and x.is_integer() and abs(x) < 2**53:
                x = int(x)
            else:
                raise SettingsError(f"{where}: must be a whole number, got {x!r}")
        value = int(x.__index__())
        if value < low or value >= cap:
            raise SettingsError(f"{where}: must be a whole number with {low} <= value < {cap}, got {value}{hint}")
        return value

    return check


def _choice(*options: str) -> Callable[[str, Any], str]:
    def check(where: str, x: Any) -> str:
        value = getattr(x, "value", x)  # an Enum member of the CLI
        if isinstance(value, str) and value not in options and value.replace("-", "_") in options:
            value = value.replace("-", "_")  # student-t on the command line, student_t inside
        if not isinstance(value, str) or value not in options:
            raise SettingsError(f"{where}: must be one of {', '.join(options)}, got {x!r}")
        return value

    return check


def _flag(where: str, x: Any) -> bool:
    if not isinstance(x, bool):
        raise SettingsError(f"{where}: must be true or false, got {x!r}")
    return x


def _level(where: str, x: Any) -> float:
    value = _number(where, x)
    if not 0 < value < 1:
        raise SettingsError(f"{where}: must be a probability with 0 < p < 1, got {x!r}")
    return value


def _nu(where: str, x: Any) -> float:
    value = _number(where, x)
    if not 0.5 <= value <= 1000:
        raise SettingsError(f"{where}: must be degrees of freedom with 0.5 <= nu <= 1000, got {x!r}")
    return value


def _optional_positive(where: str, x: Any) -> float | None:
    return None if x is None else _positive(where, x)


def _optional_celsius(where: str, x: Any) -> float | None:
    if x is None:
        return None
    value = _number(where, x)
    if not -273.15 < value < 1000:
        raise SettingsError(f"{where}: must be a temperature in °C in (-273.15, 1000), got {x!r}")
    return value


def _condition(where: str, key: Any, x: Any) -> str | float | int:
    """One test condition: a known numeric key in its domain (a float), any other a string or a number."""
    import re

    if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,63}", key):
        raise SettingsError(f"{where}: a condition's name is letters, digits and _ (it names a column)")
    if key in NUMERIC_CONDITIONS:
        lo, hi, lo_in, hi_in, what = NUMERIC_CONDITIONS[key]
        value = _number(where, x)
        if not ((lo <= value if lo_in else lo < value) and (value <= hi if hi_in else value < hi)):
            span = f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
            raise SettingsError(f"{where}: must be {what} in {span}, got {x!r}")
        return value
    if isinstance(x, str):
        if len(x) > 1000:
            raise SettingsError(f"{where}: at most 1000 characters, got {len(x)}")
        return x
    if isinstance(x, int) and not isinstance(x, bool):
        return x
    if isinstance(x, float):
        return _number(where, x)
    raise SettingsError(f"{where}: must be a string or a number, got {x!r}")


def _conditions(where: str, x: Any) -> dict[str, str | float | int]:
    """Return the ``[conditions]`` table, checked (:func:`_condition` per key)."""
    if not isinstance(x, Mapping):
        raise SettingsError(f"{where}: must be a table of KEY = value, got {type(x).__name__}")
    sep = " " if where.startswith("--") else "."  # --condition temperature_c, fit.toml: conditions.temperature_c
    return {k: _condition(f"{where}{sep}{k}", k, v) for k, v in x.items()}


@dataclass(frozen=True)
class Key:
    """One top-level setting: its check (edge value -> SI value) and its help text (with the unit)."""

    check: Callable[[str, Any], Any]
    help: str


#: The top-level settings, in the order a report lists them.
KEYS: dict[str, Key] = {
    "young_modulus": Key(_positive, "Young's modulus E of the rubber [Pa]"),
    "poisson": Key(_poisson, "Poisson's ratio ν of the rubber [1]"),
    "k": Key(_positive, "crack-kinetics prefactor k [m^-n s^n]; w = ⟨k·w⟩/k"),
    "procedure_n": Key(_procedure_n, 'n assumed by the paper\'s procedure in Eq 17, or "auto" (its own n from ψ)'),
    "bootstrap": Key(
        _whole(0, BOOTSTRAP_CAP + 1, f" (at most {BOOTSTRAP_CAP:,}; split a larger study into seeds)"),
        "bootstrap resamples of the joint fit's intervals (0: profile likelihood)",
    ),
    "seed": Key(_whole(0, SEED_CAP, ""), "seed of the bootstrap resampling"),
    "error_model": Key(_choice("estimate", "fixed"), "estimate σ_abs, σ_rel with the physics, or hold them"),
    "bulk_loss": Key(_choice("constant", "viscoelastic"), "also fit the viscoelastic talc loss beside α0"),
    "model": Key(_choice("closed-form", "dynamics"), "also refit with the time-resolved dynamics"),
    "alpha0_model": Key(
        _choice("constant", "power"), "α0 constant (the paper) or α0(v) = α0·(v/v_ref)^m fitted with the adhesion"
    ),
    "likelihood": Key(_choice("gaussian", "student_t"), "scatter of the rebound heights: Gaussian or Student-t"),
    "nu": Key(_nu, "degrees of freedom ν of the Student-t likelihood [1]"),
    "screen_outliers": Key(_flag, "look for outlying rebounds and report the fit without them"),
    "adhesion_level": Key(_level, "p below which the test against h' = α0·h declares adhesion [1]"),
    "ball_density": Key(_optional_positive, "mean density of balls the CSV does not describe (unit checks) [kg m^-3]"),
    "timing_error": Key(_optional_positive, "σ of an acoustic flight time, held (none: from the scatter) [s]"),
    "air_drag": Key(_optional_positive, "drag coefficient C_d of the balls: correct acoustic apexes for air drag [1]"),
    "air_density": Key(_positive, "air density of the air-drag correction [kg m^-3]"),
    "wlf_c1": Key(_optional_positive, "temperature series: hold the WLF C1 at T_ref [1] (default: fitted)"),
    "wlf_c2": Key(_optional_positive, "temperature series: hold the WLF C2 at T_ref [K] (default: fitted)"),
    "wlf_tg_c": Key(_optional_celsius, "temperature series: the universal WLF constants at this T_g [°C]"),
    "t_ref_c": Key(_optional_celsius, "temperature series: the reference temperature [°C] (default: mid-series)"),
}


@dataclass(frozen=True)
class FitSettings:
    """Every option of a fit (SI).

    Attributes
    ----------
    young_modulus, poisson, k
        E [Pa], ν [1] and the crack-kinetics prefactor k [m^-n s^n] (the paper's natural rubber by default).
    procedure_n
        n assumed by the paper's procedure in Eq 17 [1], or ``"auto"``.
    bootstrap, seed
        Bootstrap resamples (0: profile-likelihood intervals) and their seed.
    error_model
        ``"estimate"`` or ``"fixed"`` (1 mm and 3 % unless held in ``fix``).
    bulk_loss, model
        The opt-in models beside the closed form: ``"viscoelastic"``, ``"dynamics"``.
    alpha0_model
        ``"constant"`` or ``"power"``: α0(v) = α0·(v/v_ref)^m, fitted with n and ⟨k·w⟩.
    likelihood, nu
        The rebound heights' scatter: ``"gaussian"`` or ``"student_t"`` with ν degrees of freedom [1].
    screen_outliers
        Look for outlying rebounds (file and row named, the fit without them reported beside).
    adhesion_level
        p below which the likelihood-ratio test against h' = α0·h declares adhesion [1].
    ball_density
        Mean density of balls the CSV does not describe [kg m^-3] (for the unit checks), or None.
    wlf_c1, wlf_c2, wlf_tg_c, t_ref_c
        The temperature series (``--temperature-series``): WLF C1 [1] and C2 [K] held, or the universal
        constants at T_g [°C]; the reference temperature [°C] (None: the middle of the series).
    conditions
        The test conditions ``{key: value}`` (:data:`CONDITION_KEYS` and any other), carried into the reports;
        not fit settings.  The unit is in the key (``temperature_c`` [°C], ``thickness_mm`` [mm]).

    timing_error
        σ_T of an acoustic flight time [s], held; None: estimated with the fit from the scatter.
    air_drag, air_density
        Drag coefficient C_d [1] of the balls (None: no drag correction of acoustic apexes) and the air
        density ρ [kg m^-3] (20 °C, 1013 hPa by default).
    fix
        Held parameters ``{name: value}``: ``alpha0`` [1], ``n`` [1], ``kw`` [J m^-2 (m/s)^-n],
        ``sigma_abs`` [m], ``sigma_rel`` [1].
    bounds
        Bounds ``{name: (low, high)}`` of fitted parameters, ``None`` for an open side (same units).
    """

    young_modulus: float = PAPER.young_modulus
    poisson: float = PAPER.poisson
    k: float = PAPER.k
    procedure_n: float | str = PAPER.n
    bootstrap: int = 0
    seed: int = 0
    error_model: str = "estimate"
    bulk_loss: str = "constant"
    model: str = "closed-form"
    alpha0_model: str = "constant"
    likelihood: str = "gaussian"
    nu: float = 4.0
    screen_outliers: bool = True
    adhesion_level: float = 0.01
    ball_density: float | None = None
    timing_error: float | None = None
    air_drag: float | None = None
    air_density: float = 1.204
    wlf_c1: float | None = None
    wlf_c2: float | None = None
    wlf_tg_c: float | None = None
    t_ref_c: float | None = None
    fix: Mapping[str, float] = field(default_factory=dict)
    bounds: Mapping[str, tuple[float | None, float | None]] = field(default_factory=dict)
    conditions: Mapping[str, str | float | int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in KEYS:
            object.__setattr__(self, name, KEYS[name].check(name, getattr(self, name)))
        fix = {name: _parameter_value(f"fix[{name!r}]", name, value) for name, value in dict(self.fix).items()}
        bounds = {name: _parameter_bounds(f"bounds[{name!r}]", name, b) for name, b in dict(self.bounds).items()}
        for name in fix.keys() & bounds.keys():
            lo, hi = bounds[name]
            if (lo is not None and fix[name] < lo) or (hi is not None and fix[name] > hi):
                raise SettingsError(
                    f"{PARAMETERS[name][0]}: held at {_edge(name, fix[name])}, outside its bounds "
                    f"{_edge(name, lo)}:{_edge(name, hi)}"
                )
        object.__setattr__(self, "fix", fix)
        object.__setattr__(self, "bounds", bounds)
        object.__setattr__(self, "conditions", _conditions("conditions", self.conditions))

    @classmethod
    def layered(cls, *layers: Mapping[str, Any]) -> FitSettings:
        """Combine checked partial layers (of :func:`parse_settings`), later ones winning.

        ``fix`` and ``bounds`` merge parameter by parameter, ``conditions`` key by key.
        """
        top: dict[str, Any] = {}
        fix: dict[str, float] = {}
        bounds: dict[str, tuple[float | None, float | None]] = {}
        conditions: dict[str, str | float | int] = {}
        for layer in layers:
            top |= {k: v for k, v in layer.items() if k not in ("fix", "bounds", "conditions")}
            fix |= layer.get("fix", {})
            bounds |= layer.get("bounds", {})
            conditions |= layer.get("conditions", {})
        return cls(**top, fix=fix, bounds=bounds, conditions=conditions)

    @classmethod
    def read(cls, path: str | Path) -> FitSettings:
        """Return the settings of a TOML file (see the module docstring)."""
        return cls.layered(read_settings(path))

    def as_layer(self) -> dict[str, Any]:
        """Return these settings as a layer of :meth:`layered` (every field, SI)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def replace(self, **changes: Any) -> FitSettings:
        """Return a copy with some settings changed (SI keywords, checked)."""
        return FitSettings.layered(self.as_layer(), keyword_layer(changes, "FitSettings.replace()"))

    def to_config(self) -> dict[str, Any]:
        """Return the settings in the TOML grammar (``report.json``'s ``"config"``)."""
        params: dict[str, dict[str, Any]] = {}
        for name, (edge, _f) in PARAMETERS.items():
            entry: dict[str, Any] = {}
            if name in self.fix:
                entry.update(value=_edge(name, self.fix[name]), vary=False)
            if name in self.bounds:
                lo, hi = self.bounds[name]
                if lo is not None:
                    entry["min"] = _edge(name, lo)
                if hi is not None:
                    entry["max"] = _edge(name, hi)
            if entry:
                params[edge] = entry
        conditions = {"conditions": dict(self.conditions)} if self.conditions else {}
        return {name: getattr(self, name) for name in KEYS} | {"parameters": params} | conditions

    def to_toml(self) -> str:
        """Return a fit file that reproduces these settings."""
        return to_toml(self.to_config())


def _edge(name: str, value: float | None) -> float | None:
    """Return a parameter's SI value in the unit the TOML and the flags name (``sigma_abs_mm``)."""
    if value is None:
        return None
    f = PARAMETERS[name][1]
    return value if f == 1.0 else float(round(value / f, 12))


def _parameter_name(where: str, name: Any, edge: bool) -> tuple[str, float]:
    """SI name and factor of a parameter named at the edge (``sigma_abs_mm``) or inside (``sigma_abs``)."""
    table = _EDGE_PARAMETERS if edge else {si: (si, 1.0) for si in PARAMETERS}
    if name not in table:
        known = ", ".join(table)
        hint = ""
        if not edge and name == "sigma_abs_mm":
            hint = " (SI inside: give sigma_abs in metres)"
        elif edge and name == "sigma_abs":
            hint = " (give sigma_abs_mm in millimetres)"
        raise SettingsError(f"{where}: unknown parameter {name!r} (one of {known}){hint}")
    return table[name]


def _parameter_value(where: str, name: str, value: Any) -> float:
    if name not in PARAMETERS:
        raise SettingsError(f"{where}: unknown parameter (one of {', '.join(PARAMETERS)})")
    return _number(where, value)


def _parameter_bounds(where: str, name: str, b: Any) -> tuple[float | None, float | None]:
    if name not in PARAMETERS:
        raise SettingsError(f"{where}: unknown parameter (one of {', '.join(PARAMETERS)})")
    if isinstance(b, str | bytes) or not hasattr(b, "__len__") or len(b) != 2:
        raise SettingsError(f"{where}: must be a (low, high) pair, None for an open side, got {b!r}")
    lo, hi = (None if x is None else _number(where, x) for x in b)
    if lo is not None and hi is not None and not lo < hi:
        raise SettingsError(f"{where}: low must be < high, got {lo!r}:{hi!r}")
    return lo, hi


def parse_settings(data: Mapping[str, Any], source: str, *, edge: bool = True, flags: bool = False) -> dict[str, Any]:
    """Check one layer of settings: a parsed TOML file or flags (``edge``), or keyword arguments (SI).

    Parameters
    ----------
    data
        Top-level keys of :data:`KEYS`; ``parameters`` (``{NAME: {value, vary, min, max}}``, the TOML
        form) and, in SI form, ``fix`` / ``bounds`` (``{name: value}``, ``{name: (low, high)}``),
        ``sigma_abs`` [m] and ``sigma_rel`` [1] (held σ).  Edge names use ``sigma_abs_mm`` [mm].
        ``conditions`` (``{key: value}``, the ``[conditions]`` table) is the same everywhere.
    source
        Where the layer comes from, for messages (a file name, ``"command line"``, ``"fit()"``).
    edge
        True for a TOML file or flags (edge units and names), False for the library's SI keywords.
    flags
        The layer is command-line flags: messages name the flag (``--seed``), not the key.

    Returns
    -------
    dict
        ``{key: SI value}`` for the keys given, plus ``fix`` and ``bounds`` (possibly empty), and
        ``conditions`` when given.

    Raises
    ------
    SettingsError
        An unknown key, a value of the wrong type or out of its domain, naming the source and key.
    """
    out: dict[str, Any] = {}
    fix: dict[str, float] = {}
    bounds: dict[str, tuple[float | None, float | None]] = {}
    for key, value in data.items():
        where = "--" + key.replace("_", "-") if flags else f"{source}: {key}"
        if key == "parameters":
            _parameters_table(source, value, edge, fix, bounds)
        elif key == "conditions":
            out["conditions"] = _conditions("--condition" if flags else f"{source}: conditions", value)
        elif key in ("fix", "bounds") and not edge:
            if not isinstance(value, Mapping):
                raise SettingsError(f"{where}: must be a dict {{name: value}}, got {type(value).__name__}")
            for name, v in value.items():
                si, _ = _parameter_name(f"{where}[{name!r}]", name, edge=False)
                if key == "fix":
                    fix[si] = _number(f"{where}[{name!r}]", v)
                else:
                    bounds[si] = _parameter_bounds(f"{where}[{name!r}]", si, v)
        elif key in (("sigma_abs_mm", "sigma_rel") if edge else ("sigma_abs", "sigma_rel")):
            si, f = ("sigma_abs", 1e-3) if key == "sigma_abs_mm" else (key, 1.0)
            if value is not None:
                v = _number(where, value)
                if v < 0:
                    raise SettingsError(f"{where}: must be >= 0, got {value!r}")
                fix[si] = v * f
        elif key in KEYS:
            out[key] = KEYS[key].check(where, value)
        else:
            known = [*KEYS, "parameters"] if edge else [*KEYS, "fix", "bounds", "sigma_abs", "sigma_rel"]
            known.append("conditions")
            raise SettingsError(f"{where}: unknown setting (one of {', '.join(known)})")
    return out | {"fix": fix, "bounds": bounds}


def _parameters_table(
    source: str, value: Any, edge: bool, fix: dict[str, float], bounds: dict[str, tuple[float | None, float | None]]
) -> None:
    """``[parameters.NAME]`` tables into ``fix`` and ``bounds`` (SI)."""
    if not isinstance(value, Mapping):
        raise SettingsError(f"{source}: parameters: must be a table of [parameters.NAME] tables")
    for name, table in value.items():
        w = f"{source}: parameters.{name}"
        si, f = _parameter_name(w, name, edge)
        if not isinstance(table, Mapping):
            raise SettingsError(f"{w}: must be a table with {', '.join(PARAMETER_KEYS)}")
        for k in table:
            if k not in PARAMETER_KEYS:
                raise SettingsError(f"{w}.{k}: unknown key (one of {', '.join(PARAMETER_KEYS)})")
        vary = table.get("vary", True)
        if not isinstance(vary, bool):
            raise SettingsError(f"{w}.vary: must be true or false, got {vary!r}")
        if not vary:
            if "value" not in table:
                raise SettingsError(f"{w}: vary = false needs a value")
            fix[si] = _number(f"{w}.value", table["value"]) * f
        lo = _number(f"{w}.min", table["min"]) * f if "min" in table else None
        hi = _number(f"{w}.max", table["max"]) * f if "max" in table else None
        if lo is not None or hi is not None:
            bounds[si] = _parameter_bounds(w, si, (lo, hi))


def read_settings(path: str | Path) -> dict[str, Any]:
    """One checked layer from a TOML fit file (``--config``, or a batch sample's ``fit.toml``).

    Raises
    ------
    SettingsError
        Unreadable file, bad TOML, an unknown key or a bad value (naming the file and the key).
    """
    raw = read_input_bytes(path, what="fit configuration", limit=SCENE_LIMIT)
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SettingsError(f"{path}: not a valid TOML fit configuration ({exc})") from None
    return parse_settings(data, str(path))


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {value!r} as TOML")


def to_toml(config: Mapping[str, Any]) -> str:
    """Return a fit file of a configuration in the TOML grammar (flat keys, ``[parameters.*]``, ``[conditions]``)."""
    # TOML has no null: a setting that is None (not given) is left out, which reads back as None.
    tables = ("parameters", "conditions")
    lines = [
        f"{key} = {_toml_value(value)}" for key, value in config.items() if key not in tables and value is not None
    ]
    if config.get("conditions"):
        lines += ["", "[conditions]"] + [f"{k} = {_toml_value(v)}" for k, v in config["conditions"].items()]
    for name, table in (config.get("parameters") or {}).items():
        lines += ["", f"[parameters.{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _flag_number(flag: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SettingsError(f"{flag}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise SettingsError(f"{flag}: must be a finite number, got {text!r}")
    return value


def flag_layer(
    flags: Mapping[str, Any],
    fix_items: list[str] | tuple[str, ...] = (),
    bound_items: list[str] | tuple[str, ...] = (),
    condition_items: list[str] | tuple[str, ...] = (),
) -> dict[str, Any]:
    """One checked layer from command-line flags (``None``: not given).

    ``flags`` are top-level :data:`KEYS` and ``sigma_abs_mm`` / ``sigma_rel``; ``--fix NAME=VALUE`` and
    ``--bound NAME=LO:HI`` items name parameters as the TOML does (``sigma_abs_mm`` in mm);
    ``--condition KEY=VALUE`` items are test conditions (a number for :data:`NUMERIC_CONDITIONS`, else text).
    """
    conditions: dict[str, Any] = {}
    for item in condition_items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SettingsError(f"--condition {item}: expected KEY=VALUE")
        key = key.strip()
        conditions[key] = _flag_number(f"--condition {key}", value) if key in NUMERIC_CONDITIONS else value.strip()
    parameters: dict[str, dict[str, Any]] = {}
    for item in fix_items:
        name, sep, value = item.partition("=")
        if not sep:
            raise SettingsError(f"--fix {item}: expected NAME=VALUE")
        name = name.strip()
        _parameter_name(f"--fix {name}", name, edge=True)
        parameters.setdefault(name, {}).update(value=_flag_number(f"--fix {name}", value), vary=False)
    for item in bound_items:
        name, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        if not sep or not sep2:
            raise SettingsError(f"--bound {item}: expected NAME=LO:HI")
        name = name.strip()
        _parameter_name(f"--bound {name}", name, edge=True)
        entry = parameters.setdefault(name, {})
        if lo.strip():
            entry["min"] = _flag_number(f"--bound {name}", lo)
        if hi.strip():
            entry["max"] = _flag_number(f"--bound {name}", hi)
    given = {k: v for k, v in flags.items() if v is not None}
    given |= ({"parameters": parameters} if parameters else {}) | ({"conditions": conditions} if conditions else {})
    return parse_settings(given, "command line", flags=True)


def keyword_layer(options: Mapping[str, Any], source: str = "fit()") -> dict[str, Any]:
    """One checked layer from the library's keyword arguments (SI names and units)."""
    return parse_settings(options, source, edge=False)


#: The field names of :class:`FitSettings` (what :func:`keyword_layer` accepts, with sigma_abs, sigma_rel).
FIELDS = tuple(f.name for f in fields(FitSettings))
