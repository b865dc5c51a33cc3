r"""In-memory campaign: drops (talc and clean) and measured critical heights, in SI.

This is the data model shared by the CSV reader (:mod:`reboundfit.campaign.read`),
the analyses and ``rebound simulate``.  Plain numpy arrays, no pandas.

The columns of the campaign CSV files and their unit kinds (pure Python: the CLI's help reads them).

Writing (:func:`write_drops_csv`, :func:`write_critical_csv`): campaign CSVs that
:func:`reboundfit.campaign.read.read_campaign` reads back whole, in the same columns and number format as
``rebound simulate`` has always written (mm and g, ``%.10g``, ``0`` for a stuck drop, ``\n`` line ends), so
files without odd names come out byte-identical.  A text field is quoted (RFC 4180: ``"``, with ``""`` for a
quote inside) when it holds a comma, a quote or a line break, starts with ``#`` (else it would read as a
comment line), or starts or ends with white space; nothing else is quoted.  Names with control characters or
line separators cannot be read back and are refused by the reader (the scene loader refuses them before
simulating).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import repeat
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.catalog import Indenter
from reboundfit.diagnostics import DomainError, InputError, ReboundError
from reboundfit.units import STANDARD_GRAVITY

#: Column stems of each kind of file, and the kind of unit each takes.
DROP_COLUMNS: dict[str, str] = {
    "indenter": "name",
    "diameter": "length",
    "mass": "mass",
    "surface": "text",
    "drop_height": "length",
    "rebound_height": "length",
}
CRITICAL_COLUMNS: dict[str, str] = {
    "indenter": "name",
    "diameter": "length",
    "mass": "mass",
    "critical_height": "length",
}
#: Columns that may be absent (the indenter then must be a catalog name).
OPTIONAL_COLUMNS: frozenset[str] = frozenset({"diameter", "mass"})
#: Further optional columns of a drops file, and their kinds: ``status`` of the drop (``stuck``,
#: ``bounced``, ``not_measured``; see :data:`STATUSES`), and what the ball is made of, for the mass
#: check only (``density_kg_m3``: its mean density, or its shell's with ``shell_thickness_*``;
#: ``hollow``: ``yes``/``no``, a hollow ball's mass and diameter are then taken as given).
DROP_OPTIONAL_COLUMNS: dict[str, str] = {
    "status": "text",
    "density": "density",
    "shell_thickness": "length",
    "hollow": "text",
    "rebound_height_sd": "length",
}
#: The optional column of a known reading error of each rebound height (``rebound_height_sd_mm``): a
#: standard deviation [m] added in quadrature to the estimated error model's σ(h'), var = σ_model² + sd²
#: (an empty cell: none known for that row; ignored on a stuck row, h' = 0).
KNOWN_SD_COLUMN = "rebound_height_sd"
#: Units of a density column, to kg m^-3 (``density_kg_m3``, ``density_g_cm3``).
DENSITY_SUFFIXES: dict[str, float] = {"kg_m3": 1.0, "g_cm3": 1e3}
#: Values of the ``status`` column: ``stuck`` (rebound 0 or empty), ``bounced`` (rebound > 0, or empty:
#: it bounced but the height was not read), ``not_measured`` (rebound empty); an empty status is read from
#: the rebound cell (a number: measured, 0 = stuck; empty: not measured).
STATUSES: tuple[str, ...] = ("stuck", "bounced", "not_measured")


SURFACES = ("clean", "talc")

#: Columns of a drops file that measure the rebound in place of the heights (issue 19), and their kinds:
#: ``restitution`` e = √(h'/h) [1] beside ``drop_height``, or ``impact_speed`` and ``rebound_speed`` in
#: place of both heights (h = v²/2g).
FORM_COLUMNS: dict[str, str] = {"restitution": "ratio", "impact_speed": "speed", "rebound_speed": "speed"}
#: Units of a speed column, to m s^-1 (``impact_speed_m_s``).
SPEED_SUFFIXES: dict[str, float] = {"m_s": 1.0, "cm_s": 1e-2, "mm_s": 1e-3}
#: The forms of a drops file: name -> (the column of the drop, the column of the rebound).
DROP_FORMS: dict[str, tuple[str, str]] = {
    "heights": ("drop_height", "rebound_height"),
    "restitution": ("drop_height", "restitution"),
    "speeds": ("impact_speed", "rebound_speed"),
}
_FORM_STEMS = frozenset(c for pair in DROP_FORMS.values() for c in pair)
#: How a message shows a missing column of a form (with an example unit).
_SHOWN = {"drop_height": "drop_height_mm", "rebound_height": "rebound_height_mm", "impact_speed": "impact_speed_m_s"}
_SHOWN |= {"rebound_speed": "rebound_speed_m_s", "restitution": "restitution"}


def drop_form(stems: Iterable[str], path: str | None = None) -> str:
    """Name the form of a drops file (a key of :data:`DROP_FORMS`) from its column stems.

    Raises
    ------
    InputError
        Neither form, or two at once (naming the file and the column missing or in the way).
    """
    given = set(stems) & _FORM_STEMS
    for form, pair in DROP_FORMS.items():
        if given == set(pair):
            return form
    forms = "; ".join(f"{f}: {' + '.join(p)}" for f, p in DROP_FORMS.items())
    rebound = [c for c in ("rebound_height", "restitution", "rebound_speed") if c in given]
    if len(rebound) > 1 or ("drop_height" in given and "impact_speed" in given):
        two = rebound if len(rebound) > 1 else ["drop_height", "impact_speed"]
        msg = f"{two[0]} and {two[1]} measure the same thing: give one form ({forms})"
        raise InputError(msg, file=path, column=two[1])
    missing = next(
        (c for pair in DROP_FORMS.values() if set(pair) & given for c in pair if c not in given), "rebound_height"
    )
    raise InputError(
        f"missing required column in the header (drops file; the forms are {forms})", file=path, column=_SHOWN[missing]
    )


@dataclass(frozen=True)
class FormHeights:
    """The heights of a drops file's rows, whatever the form they were measured in (SI).

    Attributes
    ----------
    form
        The form read (a key of :data:`DROP_FORMS`).
    drop_height
        h [m], > 0.
    rebound_height
        h' [m], >= 0 (0: stuck), NaN where the rebound was not read (an empty cell).
    """

    form: str
    drop_height: np.ndarray
    rebound_height: np.ndarray


def heights_from_forms(
    columns: Mapping[str, ArrayLike],
    *,
    path: str | None = None,
    rows: ArrayLike | None = None,
    headers: Mapping[str, str] | None = None,
) -> FormHeights:
    """Convert the parsed columns of a drops file, in any of its forms, to drop and rebound heights [m].

    Parameters
    ----------
    columns
        Column stem -> values in SI (a dict of arrays or a DataFrame): ``drop_height`` [m] with
        ``rebound_height`` [m] or ``restitution`` e [1]; or ``impact_speed`` and ``rebound_speed``
        [m s^-1].  NaN in the rebound column: not read; 0: stuck.  Other columns are ignored.
    path, rows, headers
        For messages: the file, each value's data row, and the header of each stem as written.

    Returns
    -------
    FormHeights
        h' = e²·h for a restitution (e = √(h'/h), Eq 18's α0 = e² on talc), h = v²/(2g) and
        h' = v'²/(2g) for speeds (free fall, Eq 8, g = :data:`~reboundfit.units.STANDARD_GRAVITY`).

    Raises
    ------
    InputError
        Naming file, row and column: an empty or non-positive drop (h, v), a negative rebound, or a
        rebound above its drop (e > 1, v' > v, h' > h: a ball cannot rise above its release).
    """
    form = drop_form(columns.keys(), path)
    first, second = DROP_FORMS[form]
    a = np.asarray(columns[first], dtype=float).reshape(-1)
    b = np.asarray(columns[second], dtype=float).reshape(-1)
    at = np.arange(1, a.size + 1) if rows is None else np.asarray(rows).reshape(-1)
    names = dict(headers or {})

    def fail(i: int, stem: str, msg: str) -> InputError:
        return InputError(msg, file=path, row=int(at[i]), column=names.get(stem, stem))

    bad = np.flatnonzero(~(a > 0))
    if bad.size:
        i = int(bad[0])
        raise fail(i, first, "empty cell (a value is required)" if np.isnan(a[i]) else f"must be > 0, got {a[i]:g}")
    bad = np.flatnonzero(~np.isnan(b) & ~(np.isfinite(b) & (b >= 0)))
    if bad.size:
        raise fail(int(bad[0]), second, f"must be >= 0 (0 = stuck), got {b[bad[0]]:g}")
    over = np.flatnonzero(b > (1.0 if form == "restitution" else a))
    if over.size:
        i = int(over[0])
        what = "restitution above 1" if form == "restitution" else f"rebound above its drop ({b[i]:g} > {a[i]:g})"
        raise fail(i, second, f"{what}: a ball cannot rise above its release; is the column the right one?")
    if form == "heights":
        return FormHeights(form, a, b)
    if form == "restitution":
        return FormHeights(form, a, b * b * a)
    return FormHeights(form, a * a / (2.0 * STANDARD_GRAVITY), b * b / (2.0 * STANDARD_GRAVITY))


@dataclass(frozen=True)
class Drops:
    """One row per drop.

    Attributes
    ----------
    indenter
        Indenter name of each drop (object array of str).
    surface
        ``"clean"`` or ``"talc"`` (object array of str).
    drop_height
        h [m], > 0.
    rebound_height
        h' [m], >= 0; 0 means the ball stuck.
    row
        1-based data row in the source file, for messages (0 if synthetic).
    source
        Source file of each row (object array of str).
    rebound_sd
        Known reading error of h' [m], >= 0, NaN where none is known (default: none); 0 on a stuck row.
    rebound_sd_column
        The header(s) it was read from, as written (``""``: no such column).
    """

    indenter: np.ndarray
    surface: np.ndarray
    drop_height: np.ndarray
    rebound_height: np.ndarray
    row: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    rebound_sd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rebound_sd_column: str = ""

    def __post_init__(self) -> None:
        n = len(self.drop_height)
        object.__setattr__(self, "indenter", np.asarray(self.indenter, dtype=object))
        object.__setattr__(self, "surface", np.asarray(self.surface, dtype=object))
        object.__setattr__(self, "drop_height", v.positive("drop_height", self.drop_height).reshape(-1))
        object.__setattr__(self, "rebound_height", v.non_negative("rebound_height", self.rebound_height).reshape(-1))
        if len(self.row) == 0:
            object.__setattr__(self, "row", np.zeros(n, dtype=int))
        if len(self.source) == 0:
            object.__setattr__(self, "source", np.full(n, "", dtype=object))
        sd = np.asarray(self.rebound_sd, dtype=float).reshape(-1)
        sd = np.full(n, np.nan) if sd.size == 0 else sd
        if np.any(~np.isnan(sd) & ~(np.isfinite(sd) & (sd >= 0))):
            raise DomainError("rebound_sd", "a known reading error must be finite and >= 0")
        object.__setattr__(self, "rebound_sd", sd)
        lengths = {len(self.indenter), len(self.surface), n, len(self.rebound_height), len(self.row), len(self.source)}
        lengths.add(len(sd))
        if len(lengths) != 1:
            raise ReboundError("drops: columns have different lengths")
        if not set(self.surface) <= set(SURFACES):
            bad = [s for s in self.surface if s not in SURFACES]
            raise ReboundError(f"drops: unknown surface '{bad[0]}' (expected clean or talc)")

    def __len__(self) -> int:
        return len(self.drop_height)

    def select(self, mask: np.ndarray) -> Drops:
        """Return the drops where ``mask`` is true."""
        return Drops(
            self.indenter[mask],
            self.surface[mask],
            self.drop_height[mask],
            self.rebound_height[mask],
            self.row[mask],
            self.source[mask],
            self.rebound_sd[mask],
            self.rebound_sd_column,
        )

    def indenter_codes(self, names: Sequence[str]) -> np.ndarray:
        """Each drop's position of its indenter in ``names``.

        (-1 if not there): one pass over the drops in place of a comparison of every drop's name per indenter.
        """
        return name_codes(self.indenter, names)

    @property
    def stuck(self) -> np.ndarray:
        """True where the ball stuck (h' = 0)."""
        return self.rebound_height == 0

    @property
    def known_variance(self) -> np.ndarray:
        """Known reading variance sd² of each h' [m²]: 0 where none is known and on a stuck row."""
        sd = np.where(self.stuck | np.isnan(self.rebound_sd), 0.0, self.rebound_sd)
        return sd * sd


def name_codes(values: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Return the position in ``names`` of each of ``values`` (-1 if not there), in one pass."""
    index = {nm: i for i, nm in enumerate(names)}
    vals = np.asarray(values).tolist()
    return np.fromiter(map(index.get, vals, repeat(-1, len(vals))), dtype=np.intp, count=len(vals))


def rows_by_name(values: np.ndarray, names: Sequence[str]) -> list[np.ndarray]:
    """Return the row indices of each of ``names`` in ``values`` (ascending), in ``O(N log N)`` for all of them.

    In place of ``values == name`` per name, which costs N·M and made many indenters quadratic (issue 20).
    """
    codes = name_codes(values, names)
    order = np.argsort(codes, kind="stable")
    bounds = np.searchsorted(codes[order], np.arange(len(names) + 1))
    return [order[bounds[i] : bounds[i + 1]] for i in range(len(names))]


@dataclass(frozen=True)
class CriticalHeights:
    """Measured critical release altitudes, one per indenter.

    Attributes
    ----------
    indenter
        Indenter names (object array of str).
    critical_height
        h_c [m], > 0.
    row, source
        As in :class:`Drops`.
    """

    indenter: np.ndarray
    critical_height: np.ndarray
    row: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))

    def __post_init__(self) -> None:
        n = len(self.critical_height)
        object.__setattr__(self, "indenter", np.asarray(self.indenter, dtype=object))
        object.__setattr__(self, "critical_height", v.positive("critical_height", self.critical_height).reshape(-1))
        if len(self.row) == 0:
            object.__setattr__(self, "row", np.zeros(n, dtype=int))
        if len(self.source) == 0:
            object.__setattr__(self, "source", np.full(n, "", dtype=object))

    def __len__(self) -> int:
        return len(self.critical_height)


@dataclass(frozen=True)
class Unread:
    """Drops whose rebound height was not read: in no fit, but not stuck either (0 means stuck).

    Attributes
    ----------
    indenter, surface
        As in :class:`Drops` (object arrays of str).
    drop_height
        h [m], > 0.
    status
        ``"bounced"`` (it bounced, the height was not read) or ``"not_measured"`` (object array of str).
    row, source
        As in :class:`Drops`.
    """

    indenter: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    surface: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    drop_height: np.ndarray = field(default_factory=lambda: np.zeros(0))
    status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    row: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))

    def __post_init__(self) -> None:
        for name in ("indenter", "surface", "status", "source"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=object).reshape(-1))
        object.__setattr__(self, "drop_height", np.asarray(self.drop_height, dtype=float).reshape(-1))
        object.__setattr__(self, "row", np.asarray(self.row, dtype=int).reshape(-1))
        n = {len(getattr(self, k)) for k in ("indenter", "surface", "drop_height", "status", "row", "source")}
        if len(n) != 1:
            raise ReboundError("unread drops: columns have different lengths")

    def __len__(self) -> int:
        return len(self.drop_height)


@dataclass(frozen=True)
class Campaign:
    """A lab campaign: drops, optional measured critical heights, and the indenters used.

    Attributes
    ----------
    drops
        All drops, talc and clean.
    critical
        Measured critical heights (possibly empty).
    indenters
        Every indenter named in ``drops`` or ``critical``, by name.
    unread
        Drops whose rebound height was not read (an empty rebound cell, or ``status`` ``bounced`` or
        ``not_measured`` without a height): kept out of ``drops`` and of every fit.
    """

    drops: Drops
    critical: CriticalHeights
    indenters: dict[str, Indenter]
    unread: Unread = field(default_factory=Unread)

    def __post_init__(self) -> None:
        names = set(self.drops.indenter) | set(self.critical.indenter)
        missing = sorted(names - set(self.indenters))
        if missing:
            raise ReboundError(f"campaign: no size and mass for indenter '{missing[0]}'")

    @property
    def talc(self) -> Drops:
        """Drops on the talc-dusted (non-adhesive) surface."""
        return self.drops.select(self.drops.surface == "talc")

    @property
    def clean(self) -> Drops:
        """Drops on the clean (adhesive) surface."""
        return self.drops.select(self.drops.surface == "clean")


@dataclass(frozen=True)
class ErrorModel:
    """Measurement-error model of a campaign (all standard deviations).

    Defaults: σ_abs = 1 mm and σ_rel = 3 % on every rebound height (talc and
    clean, a video reading), 3 % on a measured critical height, and a censoring
    scale equal to the critical-height scale (3 % in ln h).

    Attributes
    ----------
    rebound_abs
        Absolute σ of a clean rebound height [m].
    rebound_rel
        Relative σ of a clean rebound height [1]; ``σ = sqrt(abs² + (rel·h')²)``.
    talc_abs, talc_rel
        The same for talc rebounds; ``None`` = as for clean rebounds.
    critical_rel
        σ of ln h_c for a measured critical height [1] (a relative error).
    censor_rel
        Scale s of the probit censoring term in ln h [1]; ``None`` = ``critical_rel``.
    sigma_from
        Where σ(h') is evaluated: ``"model"`` (default: the fit is redone twice with σ
        taken at the model's h', an iteratively reweighted least squares that removes
        the downward bias of weighting by the noisy observation) or ``"observed"``
        (σ at the observed h', one pass).
    """

    rebound_abs: float = 1e-3
    rebound_rel: float = 0.03
    talc_abs: float | None = None
    talc_rel: float | None = None
    critical_rel: float = 0.03
    censor_rel: float | None = None
    sigma_from: str = "model"

    def __post_init__(self) -> None:
        if self.sigma_from not in ("model", "observed"):
            raise DomainError("sigma_from", f"must be 'model' or 'observed', got {self.sigma_from!r}")
        for name in ("rebound_abs", "rebound_rel", "talc_abs", "talc_rel"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, float(v.non_negative(name, value)))
        object.__setattr__(self, "critical_rel", float(v.positive("critical_rel", self.critical_rel)))
        if self.censor_rel is not None:
            object.__setattr__(self, "censor_rel", float(v.positive("censor_rel", self.censor_rel)))
        if self.rebound_abs == 0 and self.rebound_rel == 0:
            raise DomainError("rebound_abs", "rebound_abs and rebound_rel cannot both be 0")
        if self.talc_sigma_abs == 0 and self.talc_sigma_rel == 0:
            raise DomainError("talc_abs", "talc_abs and talc_rel cannot both be 0")

    @property
    def talc_sigma_abs(self) -> float:
        """Absolute σ of a talc rebound [m]."""
        return self.rebound_abs if self.talc_abs is None else self.talc_abs

    @property
    def talc_sigma_rel(self) -> float:
        """Relative σ of a talc rebound [1]."""
        return self.rebound_rel if self.talc_rel is None else self.talc_rel

    @property
    def censor_scale(self) -> float:
        """Scale s of the censoring probit in ln h [1]."""
        return self.critical_rel if self.censor_rel is None else self.censor_rel

    def rebound_sigma(self, rebound_height, talc: bool = False, known=None):
        """Return σ(h') = sqrt(σ_abs² + (σ_rel h')² + sd²) [m], ``known`` = sd² [m²] (None: 0)."""
        h = np.asarray(rebound_height, dtype=float)
        a, r = (self.talc_sigma_abs, self.talc_sigma_rel) if talc else (self.rebound_abs, self.rebound_rel)
        if known is None:
            return np.sqrt(a * a + (r * h) ** 2)
        return np.sqrt(a * a + (r * h) ** 2 + known)

    def to_dict(self) -> dict[str, float | str]:
        """JSON-ready dict of the resolved standard deviations (SI)."""
        return {
            "rebound_abs_m": self.rebound_abs,
            "rebound_rel": self.rebound_rel,
            "talc_abs_m": self.talc_sigma_abs,
            "talc_rel": self.talc_sigma_rel,
            "critical_rel": self.critical_rel,
            "censor_rel": self.censor_scale,
            "sigma_from": self.sigma_from,
        }


# -- writing a campaign's CSVs --------------------------------------------------------------------

#: Header of a drops file, as ``rebound fit`` reads it.
DROPS_HEADER = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"
#: Header of a critical-heights file.
CRITICAL_HEADER = "indenter,diameter_mm,mass_g,critical_height_mm"


def format_number(x: float) -> str:
    """Return a number as the CSVs hold it: ``0`` for zero, else 10 significant digits (``%.10g``)."""
    return "0" if x == 0 else f"{x:.10g}"


def quote_field(text: str) -> str:
    """``text`` as one CSV field: quoted only where a reader would otherwise split or skip it."""
    s = str(text)
    if any(c in s for c in ',"\r\n') or s.startswith("#") or s != s.strip():
        return '"' + s.replace('"', '""') + '"'
    return s


def _write(path: str | Path, header: str, rows: Iterable[Iterable[str]]) -> None:
    lines = [header, *(",".join(r) for r in rows)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_drops_csv(path: str | Path, table: Any) -> None:
    """Write the measured drops of a :class:`~reboundfit.simulation.runner.DropTable` (mm and g; 0 = stuck).

    Parameters
    ----------
    path
        The CSV file.
    table
        Needs ``indenter``, ``surface`` (str), ``diameter`` [m], ``mass`` [kg],
        ``measured_drop_height`` and ``measured_rebound_height`` [m], one entry per drop.
    """
    # Column by column, each name quoted once: one Python call per cell cost 2 s at 10^5 drops.
    names = [str(x) for x in table.indenter]
    surfaces = [str(x) for x in table.surface]
    quoted = {s: quote_field(s) for s in {*names, *surfaces}}
    columns = (
        [quoted[s] for s in names],
        _numbers(table.diameter),
        _numbers(table.mass),
        [quoted[s] for s in surfaces],
        _numbers(table.measured_drop_height),
        _numbers(table.measured_rebound_height),
    )
    _write(path, DROPS_HEADER, zip(*columns, strict=True))


def _numbers(values: Any, scale: float = 1e3) -> list[str]:
    """Return :func:`format_number` of every value times ``scale`` (m → mm, kg → g)."""
    return [format_number(x) for x in (np.asarray(values, dtype=float) * scale).tolist()]


def write_critical_csv(path: str | Path, critical: Any) -> None:
    """Write the measured critical heights of a :class:`~reboundfit.simulation.runner.CriticalTable` (mm and g).

    Parameters
    ----------
    path
        The CSV file.
    critical
        Needs ``indenter`` (str), ``diameter`` [m], ``mass`` [kg] and ``measured`` [m] lists.
    """
    names = [quote_field(x) for x in critical.indenter]
    columns = (names, _numbers(critical.diameter), _numbers(critical.mass), _numbers(critical.measured))
    _write(path, CRITICAL_HEADER, zip(*columns, strict=True))
