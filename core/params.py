"""Parameter sets: the paper's natural rubber and sets read from JSON.

The unit of ⟨k·w⟩
-----------------
The paper prints ``⟨k.w⟩ = 35.15 mJ.m^-2.55.s^0.55`` and, with
``k = 1440 m^-0.55 s^0.55``, deduces ``w = 24 mJ m^-2``.  These three cannot all
hold: 35.15 mJ/1440 is 24.4 µJ m^-2, a thousand times too small.  Eq 7 makes Φ
dimensionless, so k carries [m^-n s^n] and ``kw`` carries [J m^-(2+n) s^n].  The
reading consistent with the paper's own w, with the critical heights it reports
for millimetric balls (a few cm, see the README) and with its k, is
``kw = 35.15 J m^-2.55 s^0.55``: the "m" of "mJ" belongs to w, not to kw.  Hence
``w = kw/k = 35.15/1440 = 0.02441 J m^-2``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from reboundfit import validate as v
from reboundfit.diagnostics import DomainError, InputError
from reboundfit.equations.contact import elastic_constant
from reboundfit.equations.heights import beta_from_n, psi_from_n
from reboundfit.units import PARAMETERS

#: Fields of a parameter set, in the order reports print them.
FIELDS: tuple[str, ...] = ("young_modulus", "poisson", "alpha0", "n", "k", "kw")


@dataclass(frozen=True)
class ParameterSet:
    """An immutable set of rubber and adhesion parameters, in SI.

    Attributes
    ----------
    young_modulus
        E [Pa].
    poisson
        ν [1].
    alpha0
        Bulk resilience α0 [1].
    n
        Crack-kinetics exponent [1].
    k
        Crack-kinetics prefactor [m^-n s^n].
    kw
        ⟨k·w⟩ [J m^-(2+n) s^n].
    name
        A label for reports.
    """

    young_modulus: float
    poisson: float
    alpha0: float
    n: float
    k: float
    kw: float
    name: str = field(default="custom", compare=False)

    def __post_init__(self) -> None:
        v.positive("young_modulus", self.young_modulus)
        v.poisson_ratio(self.poisson)
        v.resilience(self.alpha0)
        v.exponent_n(self.n)
        v.positive("k", self.k)
        v.positive("kw", self.kw)
        for f in FIELDS:
            object.__setattr__(self, f, float(getattr(self, f)))

    @property
    def w(self) -> float:
        """Dupré energy ``w = kw/k`` [J m^-2]."""
        return self.kw / self.k

    @property
    def elastic_constant(self) -> float:
        """``K = (4/3)E/(1 − ν²)`` [Pa]."""
        return float(elastic_constant(self.young_modulus, self.poisson))

    @property
    def beta(self) -> float:
        """``β = (4+3n)/10`` [1], Eq 26."""
        return float(beta_from_n(self.n))

    @property
    def psi(self) -> float:
        """``ψ = −10/(6−3n)`` [1], Eq 19."""
        return float(psi_from_n(self.n))

    def with_(self, **changes: Any) -> ParameterSet:
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: each field as ``{"value", "unit"}``, plus derived w, β, ψ."""
        out: dict[str, Any] = {"name": self.name}
        values = asdict(self)
        for f in FIELDS:
            out[f] = {"value": values[f], "unit": PARAMETERS[f].unit}
        out["w"] = {"value": self.w, "unit": PARAMETERS["w"].unit}
        out["beta"] = {"value": self.beta, "unit": "1"}
        out["psi"] = {"value": self.psi, "unit": "1"}
        return out


#: The paper's natural rubber (E = 0.89 MPa, ν = 0.5, α0 = 0.625, n = 0.55,
#: k = 1440, ⟨k·w⟩ = 35.15 in SI, hence w = 24.4 mJ m^-2).
PAPER = ParameterSet(
    young_modulus=0.89e6,
    poisson=0.5,
    alpha0=0.625,
    n=0.55,
    k=1440.0,
    kw=35.15,
    name="paper (Barquins & Charmet natural rubber)",
)


def parameters_from_dict(data: dict[str, Any], source: str = "<dict>") -> ParameterSet:
    """Build a :class:`ParameterSet` from a JSON-like dict.

    Each field may be a number or an object with ``"value"`` (and optionally
    ``"unit"``, which must be the SI unit of the table).  Missing fields come
    from :data:`PAPER`.  ``k`` may be omitted when ``kw`` and ``w`` are given.
    A ``rebound fit`` report (``report.json``) is accepted as it is.

    Raises
    ------
    InputError
        If a field is malformed, has the wrong unit, or is out of its domain.
    """
    if not isinstance(data, dict):
        raise InputError("expected a JSON object of parameters", file=source)
    if "parameters" in data and isinstance(data["parameters"], dict) and "alpha0" not in data:
        data = data["parameters"]
    _refuse_unknown_keys(data, source)
    values: dict[str, float] = {}
    for f in (*FIELDS, "w"):
        if f not in data or data[f] is None:
            continue
        raw = data[f]
        if isinstance(raw, dict):
            unit = raw.get("unit")
            if unit is not None and unit != PARAMETERS[f].unit:
                raise InputError(f"unit '{unit}' is not the SI unit '{PARAMETERS[f].unit}'", file=source, column=f)
            raw = raw.get("value")
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise InputError(f"expected a finite number, got {raw!r}", file=source, column=f)
        try:
            values[f] = float(raw)
        except OverflowError:
            raise InputError(f"number out of range: {raw!r}", file=source, column=f) from None
        if not math.isfinite(values[f]) or (values[f] <= 0 and f in ("w", "k", "kw", "young_modulus")):
            raise InputError(f"must be a finite number > 0, got {raw!r}", file=source, column=f)
    w = values.pop("w", None)
    if "k" not in values and w is not None and "kw" in values:
        values["k"] = values["kw"] / w
    elif "kw" not in values and w is not None:
        values["kw"] = w * values.get("k", PAPER.k)
    merged = {f: values.get(f, getattr(PAPER, f)) for f in FIELDS}
    name = data.get("name", Path(source).name)
    if not isinstance(name, str) or len(name) > 1000 or not name.isprintable():
        raise InputError("expected a short printable text", file=source, column="name")
    if not values and w is None:  # nothing read: the paper's rubber under the file's name would be a silent default
        raise InputError(
            f"no parameter in the file (give some of {', '.join(FIELDS)}, w; the others are the paper's)",
            file=source,
        )
    try:
        return ParameterSet(**merged, name=name)
    except DomainError as exc:
        raise InputError(str(exc), file=source, column=exc.parameter) from exc


#: Keys a parameter file may hold besides :data:`FIELDS`: w (read), the derived values
#: :meth:`ParameterSet.to_dict` writes (ignored on reading), a name, and comments.
EXTRA_KEYS: tuple[str, ...] = ("w", "name", "beta", "psi", "n_from_psi", "n_from_beta", "comment", "note")
#: Keys that mark a fit's report.json (whose other keys are the report's, not misspellings).
REPORT_KEYS: tuple[str, ...] = ("generator", "provenance", "joint_fit", "procedure")


def _refuse_unknown_keys(data: dict[str, Any], source: str) -> None:
    """Refuse a parameter file with a key it does not know (a misspelling).

    A fit's report.json (one of :data:`REPORT_KEYS`) holds many other keys and is not checked for them;
    a key starting with ``_`` is a comment.  Without this, a file whose keys were all misspelt gave the
    paper's rubber under the file's name (issue 20).
    """
    import difflib

    if any(k in data for k in REPORT_KEYS):
        return
    known = (*FIELDS, *EXTRA_KEYS)
    unknown = [k for k in data if not (isinstance(k, str) and (k in known or k.startswith("_")))]
    if unknown:
        parts = []
        for k in unknown[:5]:
            close = difflib.get_close_matches(str(k), known, n=1, cutoff=0.6)
            parts.append(f"'{k}'" + (f" (did you mean '{close[0]}'?)" if close else ""))
        raise InputError(
            f"unknown key(s) {', '.join(parts)}; a parameter file holds {', '.join(FIELDS)}, w and name",
            file=source,
        )


#: Deepest JSON nesting accepted in a parameter file (a report.json nests 5 levels).
MAX_JSON_DEPTH: int = 64
#: Most digits accepted in a JSON integer (a float has 17 significant digits).
MAX_INT_DIGITS: int = 30


def _json_depth_ok(text: str, limit: int) -> bool:
    """Whether brackets outside strings nest at most ``limit`` deep (so ``json`` cannot recurse too far)."""
    import re

    depth = 0
    for m in re.finditer(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]', text):
        tok = m.group()
        if tok in "[{":
            depth += 1
            if depth > limit:
                return False
        elif tok in "]}":
            depth -= 1
    return True


def parse_json_text(text: str, source: str) -> Any:
    """Parse JSON defensively: depth limited and huge integers refused, with the file named."""

    def _int(s: str) -> int:
        if len(s.lstrip("-")) > MAX_INT_DIGITS:
            raise InputError(
                f"integer of {len(s.lstrip('-'))} digits in the JSON (at most {MAX_INT_DIGITS})", file=source
            )
        return int(s)

    if not _json_depth_ok(text, MAX_JSON_DEPTH):
        raise InputError(f"JSON nested deeper than {MAX_JSON_DEPTH} levels", file=source)
    try:
        return json.loads(text, parse_int=_int)  # NaN/Infinity are refused by name where used
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON: {exc.msg}", file=source, row=exc.lineno) from None
    except RecursionError:
        raise InputError("JSON nested too deeply", file=source) from None


def load_parameters(path: str | Path) -> ParameterSet:
    """Read a parameter set from a JSON file (a parameter file or a fit's ``report.json``)."""
    from reboundfit.inputs import JSON_LIMIT, read_input_text

    text = read_input_text(path, what="parameter JSON file", limit=JSON_LIMIT)
    return parameters_from_dict(parse_json_text(text, str(path)), source=str(path))


#: Parameters of a prediction or a plan that a fit may leave undetermined (``null`` in its report.json).
FIT_DETERMINES: tuple[str, ...] = ("alpha0", "n", "kw")
_SHOWN = {"alpha0": "alpha0", "n": "n", "kw": "⟨k·w⟩"}


def report_gaps(data: Any) -> dict[str, str]:
    """``{name: reason}`` of α0, n, ⟨k·w⟩ that a fit's ``report.json`` (as a dict) leaves null.

    ``{}`` for a parameter file (whose missing fields are the paper's by definition, :func:`parameters_from_dict`).
    """
    if not isinstance(data, dict) or "joint_fit" not in data:
        return {}
    raw = data.get("null_reasons")
    reasons: dict[str, Any] = raw if isinstance(raw, dict) else {}
    return {nm: str(reasons.get(nm) or "not determined by the fit") for nm in FIT_DETERMINES if data.get(nm) is None}


def load_parameters_filled(
    path: str | Path,
    given: dict[str, float] | None = None,
    *,
    assume_paper: bool = False,
    how: str = "give the missing values",
) -> tuple[ParameterSet, list[str]]:
    """Read a parameter file or a fit's ``report.json``; nothing the fit did not determine is filled in silently.

    Parameters
    ----------
    path
        The JSON file.
    given
        Values that override the file's (``alpha0`` [1], ``n`` [1], ``kw`` [J m^-(2+n) s^n]).
    assume_paper
        Take the paper's value (:data:`PAPER`) for a parameter the fit left null.
    how
        What the error message tells the user to do (the flags of the calling command).

    Returns
    -------
    ParameterSet, list of str
        The parameters, and one note per value that is not the fit's (for the terminal).

    Raises
    ------
    InputError
        If the file is a fit's report whose α0, n or ⟨k·w⟩ is null (e.g. ``no_adhesion``) and neither
        ``given`` nor ``assume_paper`` supplies it: the message names what is missing and why.
    """
    from reboundfit.inputs import JSON_LIMIT, read_input_text

    text = read_input_text(path, what="parameter JSON file", limit=JSON_LIMIT)
    data = parse_json_text(text, str(path))
    params = parameters_from_dict(data, source=str(path))
    given = dict(given or {})
    gaps = report_gaps(data)
    missing = [nm for nm in gaps if nm not in given and not assume_paper]
    if missing:
        names = ", ".join(_SHOWN[nm] for nm in missing)
        raise InputError(
            f"the fit did not determine {names} ({gaps[missing[0]]}), which are needed here: {how}", file=str(path)
        )
    notes = []
    fill = {nm: float(given[nm]) if nm in given else float(getattr(PAPER, nm)) for nm in gaps}
    for nm, val in fill.items():
        src = "given" if nm in given else "the paper's (--assume-paper-adhesion)"
        notes.append(f"{_SHOWN[nm]} = {val:.4g} is {src}, not the fit's: the fit did not determine it ({gaps[nm]})")
    for nm, val in given.items():
        if nm not in gaps:
            notes.append(f"{_SHOWN[nm]} = {val:.4g} is given, in place of the value in {path}")
    changes = {**fill, **{nm: float(x) for nm, x in given.items()}}
    try:
        return (params.with_(**changes) if changes else params), notes
    except DomainError as exc:
        raise InputError(str(exc), file=str(path), column=exc.parameter) from exc


def save_parameters(params: ParameterSet, path: str | Path) -> None:
    """Write a parameter set as JSON (readable by :func:`load_parameters`)."""
    Path(path).write_text(json.dumps(params.to_dict(), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def rate_of_report(path: str | Path) -> tuple[float | None, float | None]:
    """Return (m, v_ref [m s^-1]) of a report.json fitted with ``alpha0_model="power"``, (None, None) otherwise.

    A parameter set (no ``m``) or an m the fit left null gives None.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None, None  # load_parameters has read and judged this file already
    if isinstance(data, dict) and isinstance(data.get("parameters"), dict) and "alpha0" not in data:
        data = data["parameters"]  # as load_parameters reads it
    params = data if isinstance(data, dict) else {}

    def value(name: str) -> float | None:
        entry = params.get(name)
        x = entry.get("value") if isinstance(entry, dict) else None
        return float(x) if isinstance(x, int | float) and math.isfinite(x) else None

    return value("m"), value("v_ref")
