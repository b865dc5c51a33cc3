"""Read lab campaigns from CSV files into a :class:`~reboundfit.campaign.data.Campaign` (SI).

Two kinds of file, told apart by their columns (any order of files, any order of columns):

* **drops**: ``indenter, diameter_mm, mass_g, surface, drop_height_mm, rebound_height_mm``, one row
  per drop; ``surface`` is ``clean`` or ``talc`` (any case); a rebound height of 0 means the ball stuck;
* **critical heights**: ``indenter, diameter_mm, mass_g, critical_height_mm``, one measured critical
  release altitude per row (repeats of an indenter are repeated measurements).

Units come from the column suffix: lengths ``_m, _cm, _mm, _um``, masses ``_kg, _g, _mg``
(:data:`reboundfit.units.LENGTH_SUFFIXES`, :data:`~reboundfit.units.MASS_SUFFIXES`).  ``diameter_*``
and ``mass_*`` may be left empty (or left out) for the Table I names ``ball1``–``ball6`` and
``projectile1``–``projectile4``; a size or mass given on any row is the indenter's, and a different
value on another row of the same name is an error.

Also accepted: a UTF-8 byte-order mark, spaces around fields, blank lines, ``#`` comment lines, quoted
fields (``"a, b"``, with ``""`` for a quote inside one), and European spreadsheet exports (``;`` as the delimiter with
decimal commas, read correctly).

A line is a comment only if its very first character is ``#``: a name that starts with ``#`` is
written quoted (``"#2 steel"``, as :mod:`reboundfit.campaign.data` does) and read whole.
Lines end at ``
``, ``
`` or ``
`` only (not at U+2028 or U+0085); a quoted field may not
span lines, and a name with a control character or a line separator is refused with the name shown.
Numbers are read strictly: ASCII digits, an optional sign, one decimal point (or comma in a ``;``
file) and an exponent; no ``_``, no other digits, no ``inf``/``nan``; in a ``;`` file ``1.000`` is
refused as an ambiguous thousands separator.
Everything else that is wrong is refused with an :class:`~reboundfit.diagnostics.InputError` that names
the file, the 1-based data row (the k-th line after the header) and the column.

Exact duplicate rows are kept (they are repeated measurements) and reported as warnings.

How a file is read: :mod:`reboundfit.inputs` reads its bytes (regular files only, the size cap, UTF-8,
a byte-order mark dropped); the header is split here (the delimiter sniffed from the known column
names); a drops file of the six plain columns is read by ``pandas.read_csv`` (:func:`fast_drops`) and
checked column by column (:func:`record_drops`).  Any doubt (a quote, a bad or empty cell, a wrong
field count, a bad name or surface, a size that conflicts across rows, the optional columns) makes the
column path record nothing, and the row-by-row reader (the csv module, :func:`_read_rows`) reads the
rows again, naming the file, row and column of the first bad cell.

A DataFrame (:class:`FrameSource`) goes to the same validators without CSV text: its columns to
:func:`record_drops` (a numeric dtype as floats, ``NaN``/``pd.NA`` as an empty cell, text as str), or,
at any doubt, its cells to the row reader as the text a CSV file would hold (:func:`_cell`); an error
names the DataFrame, the 1-based row (``df.iloc[row - 1]``) and the column.  pandas is imported only
when a file or DataFrame is read.
"""

from __future__ import annotations

import csv
import math
import re
import unicodedata
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.campaign.data import (
    CRITICAL_COLUMNS,
    DENSITY_SUFFIXES,
    DROP_COLUMNS,
    DROP_FORMS,
    DROP_OPTIONAL_COLUMNS,
    FORM_COLUMNS,
    KNOWN_SD_COLUMN,
    OPTIONAL_COLUMNS,
    SPEED_SUFFIXES,
    STATUSES,
    SURFACES,
    Campaign,
    CriticalHeights,
    Drops,
    Unread,
    drop_form,
    heights_from_forms,
)
from reboundfit.catalog import CATALOG, Indenter, lookup
from reboundfit.diagnostics import Diagnostic, InputError
from reboundfit.equations.viscoelastic import ZERO_CELSIUS
from reboundfit.inputs import CSV_LIMIT, CSV_MEMORY_FACTOR, STDIN_NAME, STDIN_PATH, decode_utf8, read_input_bytes
from reboundfit.units import LENGTH_SUFFIXES, MASS_SUFFIXES
from reboundfit.validate import density_diagnostic, height_column_diagnostic

if TYPE_CHECKING:
    import pandas as pd


@dataclass(frozen=True)
class Column:
    """One recognised column of a CSV header: its position, its header as written, its stem."""

    index: int
    header: str  # as written in the file (stripped)
    stem: str
    factor: float  # to SI


@dataclass
class IndenterInfo:
    """What the rows say about one indenter name, with the first place each value was given."""

    first_seen: tuple[str, int]
    diameter: tuple[float, str, int, str] | None = None  # value [m], file, row, column
    mass: tuple[float, str, int, str] | None = None
    density: tuple[float, str, int, str] | None = None  # [kg m^-3]
    shell_thickness: tuple[float, str, int, str] | None = None  # [m]
    hollow: tuple[bool, str, int, str] | None = None


@dataclass(frozen=True)
class DropBlock:
    """The drops of one file, in file order (SI): one array per column.

    The names and surfaces are coded (``indenters[indenter_code[k]]`` is row k's indenter): sorting
    and comparing small integers is what makes assembling a big campaign cheap.
    """

    indenters: list[str]
    indenter_code: np.ndarray  # int, index into indenters
    surfaces: list[str]
    surface_code: np.ndarray  # int, index into surfaces
    drop_height: np.ndarray  # [m]
    rebound_height: np.ndarray  # [m]
    row: np.ndarray  # int, 1-based data row
    path: str
    rebound_sd: np.ndarray | None = None  # [m], NaN where none is known; None: no such column
    sd_header: str = ""  # the header of that column, as written

    def __len__(self) -> int:
        return len(self.drop_height)


def coded(values: Sequence[str]) -> tuple[list[str], np.ndarray]:
    """(labels, code) of a sequence of str, the labels in order of first appearance."""
    index: dict[str, int] = {}
    code = np.fromiter((index.setdefault(x, len(index)) for x in values), dtype=np.intp, count=len(values))
    return list(index), code


@dataclass
class Collected:
    """What the files read so far hold: drop blocks, critical heights, indenters and the reader's warnings."""

    drops: list[DropBlock] = field(default_factory=list)
    critical: list[tuple[str, float, int, str]] = field(default_factory=list)
    indenters: dict[str, IndenterInfo] = field(default_factory=dict)
    warnings: list[Diagnostic] = field(default_factory=list)
    #: Drop-height column values [m] by (file, header), for the unit check.
    heights: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)
    #: Drops without a rebound height read: (indenter, surface, h [m], status, row, file).
    unread: list[tuple[str, str, float, str, int, str]] = field(default_factory=list)

    def warn(self, code: str, message: str) -> None:
        """Record a warning once."""
        d = Diagnostic(code, message)
        if d not in self.warnings:
            self.warnings.append(d)


@dataclass(frozen=True)
class CsvText:
    """CSV text already in memory, read as a file of that name would be (messages name it)."""

    name: str
    text: str


@dataclass(frozen=True)
class FrameSource:
    """A pandas DataFrame given in place of a CSV file, and the name messages give it."""

    name: str
    frame: pd.DataFrame


def objects(items: Iterable[str]) -> np.ndarray:
    """Return ``items`` as a 1-D object array (of str), never a 2-D one."""
    values = list(items)
    arr = np.empty(len(values), dtype=object)
    arr[:] = values
    return arr


_MAX_WARNED_DUPLICATES = 5


def warn_duplicates(col: Collected, drops: _Sorted | None = None) -> None:
    """Warn of repeated drop rows, then of repeated critical-height rows (``drops``: the sorted drops, if made)."""
    if col.drops:
        _warn_duplicate_drops(col, drops or _sorted(col.drops))
    first: dict[tuple, tuple[str, int]] = {}
    dups: list[str] = []
    for r in col.critical:
        k = r[:2]
        if k in first:
            dups.append(_duplicate_text(r[-1], r[-2], *first[k]))
        else:
            first[k] = (r[-1], r[-2])
    _warn_duplicate_list(col, "critical-height", len(dups), dups)


def _duplicate_text(path: str, row: int, first_path: str, first_row: int) -> str:
    return f"{path} row {row} = {'' if first_path == path else first_path + ' '}row {first_row}"


def _warn_duplicate_list(col: Collected, label: str, count: int, shown_items: list[str]) -> None:
    if count:
        shown = "; ".join(shown_items[:_MAX_WARNED_DUPLICATES]) + (" ..." if count > _MAX_WARNED_DUPLICATES else "")
        col.warn("duplicate_rows", f"{count} duplicate {label} row(s) kept as repeated measurements: {shown}")


def _warn_duplicate_drops(col: Collected, s: _Sorted) -> None:
    """Warn of drops equal in indenter, surface, h and h' to an earlier one (stuck drops excepted), in reading order.

    In the campaign's sort order such drops are neighbours; each group's first in reading order is kept.
    """
    c, order = s.columns, s.order
    hp = c.rebound_height[order]
    same = np.ones(len(order), dtype=bool)  # same key as the previous one in sorted order
    same[0] = False
    for k in (s.group[order], c.drop_height[order], hp):
        same[1:] &= k[1:] == k[:-1]
    same &= hp != 0.0  # repeated stuck drops are identical by nature
    if not same.any():
        return
    starts = np.flatnonzero(~same)
    group = np.cumsum(~same) - 1
    first_read = np.minimum.reduceat(order, starts)[group]  # each group's first in reading order
    member = same.copy()
    member[:-1] |= same[1:]
    dup, first = order[member], first_read[member]
    kept = dup != first
    dup, first = dup[kept], first[kept]
    by_reading = np.argsort(dup, kind="stable")
    dup, first = dup[by_reading], first[by_reading]
    paths, rows = c.paths, c.row
    shown = [
        _duplicate_text(paths[c.path_code[i]], int(rows[i]), paths[c.path_code[j]], int(rows[j]))
        for i, j in zip(dup[:_MAX_WARNED_DUPLICATES], first[:_MAX_WARNED_DUPLICATES], strict=True)
    ]
    _warn_duplicate_list(col, "drop", int(dup.size), shown)


@dataclass(frozen=True)
class _Columns:
    """The drop blocks as one set of columns, in reading order; each code orders as its labels sort."""

    indenters: list[str]
    indenter_code: np.ndarray
    surfaces: list[str]
    surface_code: np.ndarray
    drop_height: np.ndarray
    rebound_height: np.ndarray
    row: np.ndarray
    paths: list[str]
    path_code: np.ndarray
    rebound_sd: np.ndarray
    sd_header: str


def _concatenated(blocks: list[DropBlock]) -> _Columns:
    indenters, indenter_code = _merged([(b.indenters, b.indenter_code) for b in blocks])
    surfaces, surface_code = _merged([(b.surfaces, b.surface_code) for b in blocks])
    paths, path_code = _merged([([b.path], np.zeros(len(b), dtype=np.intp)) for b in blocks])
    return _Columns(
        indenters,
        indenter_code,
        surfaces,
        surface_code,
        np.concatenate([b.drop_height for b in blocks]),
        np.concatenate([b.rebound_height for b in blocks]),
        np.concatenate([b.row for b in blocks]),
        paths,
        path_code,
        np.concatenate([np.full(len(b), np.nan) if b.rebound_sd is None else b.rebound_sd for b in blocks]),
        ", ".join(dict.fromkeys(b.sd_header for b in blocks if b.sd_header)),
    )


def _merged(parts: list[tuple[list[str], np.ndarray]]) -> tuple[list[str], np.ndarray]:
    """Codes of several blocks recoded into one sorted list of labels (so code order is string order)."""
    labels = sorted(set().union(*(p[0] for p in parts)))
    at = {x: i for i, x in enumerate(labels)}
    return labels, np.concatenate([np.array([at[x] for x in lab], dtype=np.intp)[code] for lab, code in parts])


@dataclass(frozen=True)
class _Sorted:
    """The drop columns and the campaign's order of them: by indenter, surface, h, h', source, row."""

    columns: _Columns
    group: np.ndarray  # int, one per (indenter, surface), ordered as the pairs sort
    order: np.ndarray


def _sorted(blocks: list[DropBlock]) -> _Sorted:
    c = _concatenated(blocks)
    group = c.indenter_code * len(c.surfaces) + c.surface_code
    source_row = c.path_code * (int(c.row.max(initial=0)) + 1) + c.row
    # lexsort is stable, as sorted() is: equal keys keep reading order, so the last key is needed only
    # when the reading order is not already the order of (source, row) (several files).
    if np.all(source_row[1:] > source_row[:-1]):
        return _Sorted(c, group, _order(group, c.drop_height, c.rebound_height))
    return _Sorted(c, group, np.lexsort((source_row, c.rebound_height, c.drop_height, group)))


def _order(group: np.ndarray, h: np.ndarray, hp: np.ndarray) -> np.ndarray:
    """Return ``np.lexsort((hp, h, group))``, faster.

    The ranks of the three keys and the position, made one int64 key (distinct, so an unstable sort gives the stable
    order), when it fits in 63 bits; the position is the key's remainder, so a sort of the keys (not an argsort) gives
    the order.  A height's rank is that of its distinct value (``pandas.factorize``, a hash: ``-0.0`` is ``0.0``),
    among the few distinct values sorted.
    """
    n = len(h)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    nh, ih = _ranks(h)
    nhp, ip = _ranks(hp)
    ng = int(group.max(initial=0)) + 1
    if ng * nh * nhp * n >= 2**63:
        return np.lexsort((hp, h, group))
    key = ((group.astype(np.int64) * nh + ih) * nhp + ip) * n + np.arange(n, dtype=np.int64)
    return (np.sort(key) % n).astype(np.intp, copy=False)


def _ranks(x: np.ndarray) -> tuple[int, np.ndarray]:
    """Return (the number of distinct values, each value's rank among them) of a finite float array."""
    import pandas as pd

    code, uniques = pd.factorize(x)
    rank = np.empty(len(uniques), dtype=np.int64)
    rank[np.argsort(uniques)] = np.arange(len(uniques))
    return len(uniques), rank[code]


def warn_units(col: Collected, indenters: dict[str, Indenter], ball_density: float | None = None) -> None:
    """Warn (``unit_suspect``) where a height column or a ball's size and mass look like another unit."""
    for (path, header), arrays in col.heights.items():
        values = np.concatenate(arrays)
        # The check looks at the largest and smallest height only.
        what = "critical height" if header.lower().startswith("critical_height") else "drop height"
        extremes = [float(values.min()), float(values.max())] if values.size else []
        d = height_column_diagnostic(extremes, header, path, what=what)
        if d is not None:
            col.warn(d.code, d.message)
    for name, info in col.indenters.items():
        if info.mass is None or info.diameter is None:
            continue  # a Table I value fills the gap, and the catalog check covers the rest
        ind = indenters[name]
        density = info.density[0] if info.density is not None else ball_density
        d = density_diagnostic(
            name,
            ind.diameter,
            ind.mass,
            info.mass[3],
            info.diameter[3],
            ind.kind,
            density=density,
            shell_thickness=None if info.shell_thickness is None else info.shell_thickness[0],
            hollow=info.hollow is not None and info.hollow[0],
        )
        if d is not None:
            col.warn(d.code, f"{info.mass[1]} row {info.mass[2]}: {d.message}")


def build(col: Collected, indenters: dict[str, Indenter]) -> Campaign:
    """Return the campaign, sorted; first the duplicate warnings (:func:`warn_duplicates`), from the same sort."""
    crit = sorted(col.critical, key=lambda r: (r[0], r[1], r[3], r[2]))
    if col.drops:
        s = _sorted(col.drops)
        warn_duplicates(col, s)
        c, order = s.columns, s.order
        d = Drops(
            objects(c.indenters)[c.indenter_code[order]],
            objects(c.surfaces)[c.surface_code[order]],
            c.drop_height[order],
            c.rebound_height[order],
            c.row[order],
            objects(c.paths)[c.path_code[order]],
            c.rebound_sd[order],
            c.sd_header,
        )
    else:
        warn_duplicates(col)
        d = Drops(objects([]), objects([]), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int), objects([]))
    ch = CriticalHeights(
        indenter=objects(r[0] for r in crit),
        critical_height=np.array([r[1] for r in crit], dtype=float),
        row=np.array([r[2] for r in crit], dtype=int),
        source=objects(r[3] for r in crit),
    )
    un = sorted(col.unread, key=lambda r: (r[0], r[1], r[2], r[5], r[4]))
    unread = Unread(
        objects(r[0] for r in un),
        objects(r[1] for r in un),
        np.array([r[2] for r in un], dtype=float),
        objects(r[3] for r in un),
        np.array([r[4] for r in un], dtype=int),
        objects(r[5] for r in un),
    )
    if len(unread):
        shown = "; ".join(f"{r[5]} row {r[4]}: {r[3].replace('_', ' ')}" for r in col.unread[:5])
        more = " ..." if len(col.unread) > 5 else ""
        col.warn(
            "input_note",
            f"{len(unread)} drop(s) without a rebound height ({shown}{more}): left out of the fit, and not "
            "taken as stuck (write 0, or status stuck, for a ball that stuck)",
        )
    return Campaign(d, ch, indenters, unread)


#: Relative tolerance for two rows giving "the same" size or mass (unit conversions round).
SAME_VALUE_RTOL: float = 1e-6
#: A number as the reader accepts it (ASCII digits, sign, one point, exponent).
NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
# A character that no number of NUMBER holds (see _fast_numbers).
_NOT_IN_NUMBERS = re.compile(r"[^0-9+\-.eE\n]")


def fast_drops(
    body: str,
    delimiter: str,
    ncols: int,
    columns: dict[str, Column],
    path: str,
    col: Collected,
    surface: str | None = None,
) -> bool:
    """Read the data lines of a drops file with pandas, column by column; False, having recorded nothing, at any doubt.

    The row-by-row reader then reads the file again and raises the located error (file, row, column)
    exactly as it always has: this path only ever accepts a file that one accepts, and records the
    same values (the same float operations, in the same order).  The caller sends files with a quote
    in their data lines to the row reader.  The lines are read as they are; if that fails (a comment
    line, a row of blank fields, a blank line), again without the lines the row reader skips.  See
    :func:`_frame` for how pandas reads, and :func:`record_drops` for the checks.  ``surface``: every
    drop's, for a file without the column (``columns["surface"]`` is then column ``ncols``).
    """
    decimal_comma = delimiter == ";"
    for skip in (False, True):
        read = _frame(body, delimiter, ncols, columns, skip)
        if read is not None and surface is not None:  # the surface of read_campaign(surface=...): column ncols
            read[0][ncols] = np.full(len(read[1]), surface, dtype=object)
        if read is not None and record_drops(read[0], read[1], columns, path, col, decimal_comma):
            return True
    return False


def _frame(
    body: str, delimiter: str, ncols: int, columns: dict[str, Column], skip: bool
) -> tuple[dict[int, Any], np.ndarray] | None:
    """Return the data lines as columns by index.

    (heights as float arrays, the rest as ``pandas.Categorical`` of str, see :func:`_pandas_read`) and their 1-based
    rows, read by ``pandas.read_csv``;
    None when pandas refuses the lines (a field count).

    ``keep_default_na=False, na_filter=False``: an empty cell is ``""`` and ``NaN`` is the text ``NaN``,
    as for the row reader.  Heights are read as floats by pandas' C parser, which accepts exactly
    the numbers of :data:`NUMBER` plus ``inf``/``1e999`` (refused later as not finite) and the words
    ``True``/``False`` (read as 1 and 0: if a height is 0 or 1, the text is searched for them, and if
    found the heights are read as text).  If a height does not parse (a ``;`` file's decimal comma, a
    Unicode space, an empty cell) they are read as text and checked by :func:`_fast_numbers`.  With
    ``skip``, blank lines, ``#`` comment lines and rows of blank fields are left out as the row reader
    leaves them out, keeping the file's row numbers.
    """
    end = len(body)
    while end and body[end - 1].isspace():  # trailing blank lines (the file's last line break)
        end -= 1
    rows = np.arange(1, body.count("\n", 0, end) + 2) if end else np.zeros(0, dtype=int)
    if not skip and "#" in body and (body.startswith("#") or "\n#" in body):  # "#" alone: memchr, fast
        return None  # a comment line (maybe a commented-out row that reads as data): read with skip
    if skip:
        lines = body[:end].split("\n")
        rows = np.array([i for i, line in enumerate(lines, start=1) if not _skipped(line, delimiter)], dtype=int)
        body = "\n".join(lines[i - 1] for i in rows)
        end = len(body)
    if len(rows) == 0:
        return None
    heights = [columns[stem].index for stem in DROP_FORMS[drop_form(columns)]]
    coded = [i for i in range(ncols) if i not in heights]  # names, sizes, surfaces
    table = _pandas_read(body, delimiter, ncols, heights, as_float=delimiter != ";", coded=coded)
    if table is not None and delimiter != ";" and any(np.any((table[i] == 0) | (table[i] == 1)) for i in heights):
        letters = any(c in body for c in "uUsS")  # one character each: memchr, fast; no u or s, no True/False
        if letters and any(w in body for w in ("rue", "RUE", "alse", "ALSE")):
            table = None  # True/False, maybe: read the heights as text
    if table is None:
        table = _pandas_read(body, delimiter, ncols, heights, as_float=False, coded=coded)
    if table is None or len(table[0]) != len(rows):
        return None  # pandas skipped a blank line, or refused a field count
    if body.count(delimiter, 0, end) != (ncols - 1) * len(rows):
        return None  # a short row (pandas fills it with empty cells); the row reader names it
    return table, rows


def _pandas_read(
    text: str, delimiter: str, ncols: int, heights: list[int], as_float: bool, coded: Sequence[int] = ()
) -> dict[int, Any] | None:
    """Return the columns of ``text`` read by pandas, or None if it refuses them.

    The ``heights`` columns are float64 arrays (``as_float``) or object arrays of str, as the others
    are, but for the ``coded`` columns (names, sizes, surfaces): ``pandas.Categorical`` of the text as
    written (`` ball1`` keeps its space, ``01`` stays ``01``), which the C parser codes without making
    one str per cell and :func:`_codes` takes as they are.  pandas turns categories that all read as
    numbers into numbers unless a thousands separator is set: it is set to ``"``, which the text never
    holds (the caller sends quoted files to the row reader; refused here too).  Categories that all
    read as booleans (``True``, ``false``) become booleans: then the columns are read again as str.
    """
    import io

    import pandas as pd

    if '"' in text:
        return None  # the thousands separator below, and the caller's rule: for the row reader

    dtype: dict[int, Any] = {i: object for i in range(ncols)}
    dtype.update({i: "category" for i in coded})
    dtype.update({i: (np.float64 if as_float else object) for i in heights})
    try:
        df = pd.read_csv(
            io.BytesIO(text.encode("utf-8")),
            sep=delimiter,
            header=None,
            index_col=False,
            dtype=dtype,
            keep_default_na=False,
            na_filter=False,
            quoting=3,  # csv.QUOTE_NONE: the caller sent quoted files to the row reader
            thousands='"',  # never in the text: keeps the categories str (pandas then makes no numbers of them)
            engine="c",
            encoding="utf-8",
        )
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return None
    if df.shape[1] != ncols:
        return None
    cats = [df[i].array.categories for i in coded]
    if any(c.inferred_type not in ("string", "empty") for c in cats):
        return _pandas_read(text, delimiter, ncols, heights, as_float)  # booleans: the text is lost
    return {i: df[i].array if i in coded else df[i].to_numpy() for i in range(ncols)}


def _codes(cells: Any) -> tuple[np.ndarray, list[Any]]:
    """(code, uniques) of a column by ``pandas.factorize`` (code -1 for a missing cell).

    A ``pandas.Categorical`` (a file's text column, :func:`_pandas_read`) is coded already.
    """
    import pandas as pd

    if isinstance(cells, pd.Categorical):
        return np.asarray(cells.codes, dtype=np.intp), list(cells.categories)
    code, uniques = pd.factorize(np.asarray(cells, dtype=object), use_na_sentinel=True)
    return code, list(uniques)


def _skipped(line: str, delimiter: str) -> bool:
    """Return the row reader's skipped lines: blank, ``#`` comments, and rows of blank fields (no quotes here)."""
    return not line.strip() or line[0] == "#" or not line.replace(delimiter, "").strip()


def record_drops(
    table: dict[int, Any], rows: np.ndarray, columns: dict[str, Column], path: str, col: Collected, decimal_comma: bool
) -> bool:
    """Check and record the drops of a file or DataFrame as columns; False, having recorded nothing, at any doubt.

    ``table[columns[stem].index]`` is a column: a float array (values in the column's unit, NaN for
    an empty cell), an object array of str or a ``pandas.Categorical`` of str (cells as written).  ``rows`` are
    the 1-based rows.
    """
    names = _categories(table[columns["indenter"].index], _canonical_name)
    surfaces = _categories(table[columns["surface"].index], _surface)
    if names is None or surfaces is None:
        return False
    labels, code = names
    hcol, hpcol = (columns[stem] for stem in DROP_FORMS[drop_form(columns, path)])
    xh, xhp = _heights(table[hcol.index], decimal_comma), _heights(table[hpcol.index], decimal_comma)
    if xh is None or xhp is None:
        return False
    h, hp = xh * hcol.factor, xhp * hpcol.factor
    if hcol.stem != "drop_height" or hpcol.stem != "rebound_height":  # restitution or speeds (issue 19)
        try:
            got = heights_from_forms({hcol.stem: h, hpcol.stem: hp}, path=path)
        except InputError:
            return False  # the row reader names the row
        h, hp = got.drop_height, got.rebound_height
    if np.any(h <= 0) or np.any(hp < 0) or np.any(hp > h):
        return False

    first_at = np.full(len(labels), len(code))
    np.minimum.at(first_at, code, np.arange(len(code)))
    given: dict[tuple[str, str], tuple[float, str, int, str]] = {}
    for stem in ("diameter", "mass"):
        if stem not in columns:
            continue
        cc = columns[stem]
        parsed = _sizes(table[cc.index], decimal_comma)
        if parsed is None:
            return False
        x, has = parsed
        if np.any(has & (x <= 0)):
            return False
        value = x * cc.factor
        at = np.flatnonzero(has)
        if at.size == 0:
            continue
        first = np.full(len(labels), len(code))
        np.minimum.at(first, code[at], at)
        prev = np.zeros(len(labels))
        for i, name in enumerate(labels):
            info = col.indenters.get(name)
            before = None if info is None else getattr(info, stem)
            if before is None and first[i] < len(code):
                before = (float(value[first[i]]), path, int(rows[first[i]]), cc.header)
                given[(name, stem)] = before
            prev[i] = np.nan if before is None else before[0]
        ref = prev[code[at]]
        if not np.all(np.abs(value[at] - ref) <= SAME_VALUE_RTOL * np.abs(ref)):
            return False

    # Everything checked: record, the names in order of first appearance (as the row reader meets them).
    for i in np.argsort(first_at, kind="stable"):
        name = labels[i]
        info = col.indenters.setdefault(name, IndenterInfo((path, int(rows[first_at[i]]))))
        for stem in ("diameter", "mass"):
            if (name, stem) in given:
                setattr(info, stem, given[(name, stem)])
    block = DropBlock(labels, code, surfaces[0], surfaces[1], h, hp, rows, path)
    col.drops.append(block)
    if hcol.stem == "drop_height":  # the unit checks of a height column (a speeds file has none)
        col.heights.setdefault((path, hcol.header), []).append(h)
    return True


def _categories(cells: np.ndarray, canonical) -> tuple[list[str], np.ndarray] | None:
    """(labels, code) of a column of str: ``labels[code[k]]`` is row k's canonical value; None if one is refused."""
    raw_code, raw_values = _codes(cells)
    if len(raw_code) and raw_code.min() < 0:
        return None  # a missing cell
    labels: list[str] = []
    index: dict[str, int] = {}
    lut = np.empty(len(raw_values), dtype=np.intp)
    for k, raw in enumerate(raw_values):
        value = canonical(raw) if isinstance(raw, str) else None
        if value is None:
            return None
        if value not in index:
            index[value] = len(labels)
            labels.append(value)
        lut[k] = index[value]
    return labels, lut[raw_code]


def _canonical_name(raw: str) -> str | None:
    name = raw.strip()
    if not name or any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in name):
        return None
    entry = lookup(name)
    return entry.name if entry is not None else name


def _surface(raw: str) -> str | None:
    s = raw.strip().lower()
    return s if s in SURFACES else None


def _heights(x: np.ndarray, decimal_comma: bool) -> np.ndarray | None:
    """Return a required number column (values in the file's unit), or None at any doubt."""
    if x.dtype == object:
        parsed = _fast_numbers(x.tolist(), decimal_comma, optional=False)
        return None if parsed is None else parsed[0]
    x = np.ascontiguousarray(x, dtype=float)
    return x if np.all(np.isfinite(x)) else None


def _sizes(cells: np.ndarray, decimal_comma: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """Return an optional number column as (values, given), or None at any doubt.

    A float column (a DataFrame's) has NaN where a cell is empty.  A size or mass repeats down its
    indenter's rows, so each distinct text cell is parsed once.
    """
    if getattr(cells, "dtype", None) == np.float64:
        x = np.asarray(cells, dtype=float)
        has = ~np.isnan(x)
        if not np.all(np.isfinite(x[has])):
            return None
        return np.where(has, x, 1.0), has
    code, raw_values = _codes(cells)
    if len(code) and code.min() < 0:
        return None
    parsed = _fast_numbers(list(raw_values), decimal_comma, optional=True)
    if parsed is None:
        return None
    return parsed[0][code], parsed[1][code]


def _fast_numbers(cells: Sequence[str], decimal_comma: bool, *, optional: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """Return a column of numbers as (values, given), or None if any cell would not pass :func:`_number`.

    Within the characters of :data:`NUMBER` (digits, sign, point, exponent), Python's ``float``
    accepts exactly the strings that :data:`NUMBER` matches, so one scan of the column for any
    other character, then ``float`` on each cell, is the same check.  A ``;`` file's column with a
    ``.`` anywhere (a thousands separator, or both marks) goes to :func:`_number` for its message.
    """
    stripped = [c.strip() for c in cells]
    text = "\n".join(stripped)
    if decimal_comma:
        if "." in text:
            return None
        text = text.replace(",", ".")
        stripped = text.split("\n")
    if _NOT_IN_NUMBERS.search(text) is not None:
        return None
    try:
        if optional:
            has = np.array([bool(t) for t in stripped], dtype=bool)
            x = np.array([float(t) if t else 1.0 for t in stripped], dtype=float)
        else:
            has = np.ones(len(stripped), dtype=bool)
            x = np.array(list(map(float, stripped)), dtype=float)
    except ValueError:  # an empty required cell, or digits and marks that make no number
        return None
    if not np.all(np.isfinite(x)):
        return None
    return x, has


#: A given size or mass of a catalog name further than this from Table I is reported.
CATALOG_RTOL: float = 0.01

_SUFFIXES = {"length": LENGTH_SUFFIXES, "mass": MASS_SUFFIXES}
_UNIT_TABLES = {**_SUFFIXES, "density": DENSITY_SUFFIXES, "speed": SPEED_SUFFIXES}
#: Cells of a ``hollow`` column (any case): yes or no.
_HOLLOW = {"yes": True, "y": True, "true": True, "1": True, "no": False, "n": False, "false": False, "0": False}
_EXAMPLE_UNIT = {"length": "mm", "mass": "g"}
_THOUSANDS = re.compile(r"[+-]?[0-9]{1,3}(?:\.[0-9]{3})+", re.ASCII)
# Control characters other than tab, line feed and carriage return (code points below 32).
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f]")
# Every byte but those: bytes.translate deletes them.
_NOT_CONTROL = bytes(range(32, 256)) + b"\t\n\r"
# Fields are bounded by the file's size limit, not by csv's default 131,072 characters.
csv.field_size_limit(max(csv.field_size_limit(), CSV_LIMIT))


def read_campaign(
    paths: str | Path | FrameSource | CsvText | Sequence[str | Path | FrameSource | CsvText],
    *,
    warnings: list[Diagnostic] | None = None,
    ball_density: float | None = None,
    surface: str | None = None,
) -> Campaign:
    """Read one or more campaign CSV files (or DataFrames) into a :class:`~reboundfit.campaign.data.Campaign`.

    Parameters
    ----------
    paths
        CSV files (drops and/or critical heights), in any order; at least one must hold drops.
        A :class:`FrameSource` (a DataFrame and its name) is checked column by column as a file of
        that name would be, never written out as CSV text; a :class:`CsvText` is parsed as a file of
        that name.  Only the str ``"-"`` means standard
        input; ``Path("-")`` and ``"./-"`` are files.
    warnings
        If given, the warnings are appended to it as :class:`~reboundfit.diagnostics.Diagnostic`
        objects (``duplicate_rows``; ``input_note`` for ignored columns and catalog mismatches;
        ``unit_suspect`` for values implausible in their column's unit).
    ball_density
        Mean density of every ball [kg m^-3] without a ``density_*`` column value, for the mass check
        only (``None``: a ball of unknown material is checked against solid steel).
    surface
        ``"talc"`` or ``"clean"`` (any case): the surface of every drop of every drops file, which
        then must not have a ``surface`` column (a file that has one is refused, naming it: the
        column and the option could disagree).  ``None``: each drops file needs the column.

    Returns
    -------
    Campaign
        Drops and critical heights in SI, sorted by indenter, surface and height (so that the
        order of the files does not matter), with every indenter resolved.

    Raises
    ------
    InputError
        For any unreadable, malformed or unphysical input, naming file, row and column.
    """
    if ball_density is not None:
        ball_density = _ball_density(ball_density)
    if surface is not None:
        if not isinstance(surface, str) or surface.strip().lower() not in SURFACES:
            raise InputError(f"surface must be talc or clean, got {surface!r}")
        surface = surface.strip().lower()
    if isinstance(paths, str | Path | FrameSource | CsvText):
        paths = [paths]
    if not paths:
        raise InputError("no campaign file given")
    col = Collected()
    seen: set[Path | str] = set()
    for p in paths:
        if isinstance(p, FrameSource):
            _read_frame(p, col, surface)
            continue
        if isinstance(p, CsvText):
            _parse_text(p.text, p.name, col, surface)
            continue
        if isinstance(p, str) and p == STDIN_PATH:  # standard input: read once, named <stdin> in messages
            if STDIN_PATH in seen:
                raise InputError("standard input ('-') given twice; it can be read only once")
            seen.add(STDIN_PATH)
            _read_file(STDIN_NAME, col, source=STDIN_PATH, surface=surface)
            continue
        try:
            key = Path(p).resolve()
        except (OSError, RuntimeError):  # a symbolic-link loop: reading names it
            read_input_bytes(_as_file(p), what="CSV file", limit=CSV_LIMIT, memory_factor=CSV_MEMORY_FACTOR)
            raise
        if key in seen:
            col.warn("input_note", f"{p}: file given twice; read once")
            continue
        seen.add(key)
        _read_file(str(p), col, source=_as_file(p), surface=surface)
    if not col.drops:
        col.warn("input_note", "no drops file among the inputs: only critical heights were read")
    indenters = _resolve_indenters(col)
    warn_units(col, indenters, ball_density)
    campaign = build(col, indenters)  # warns of duplicate rows too
    if warnings is not None:
        warnings.extend(col.warnings)
    return campaign


def _as_file(p: str | Path) -> Path:
    """Return a path that is never standard input (:mod:`reboundfit.inputs` reads stdin for the str ``"-"`` only)."""
    return Path(p)


def _ball_density(value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"ball_density must be a number [kg/m^3], got {value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise InputError(f"ball_density must be a finite number > 0 [kg/m^3], got {value!r}")
    return x


def _read_file(path: str, col: Collected, source: str | Path | None = None, surface: str | None = None) -> None:
    """Read one file into ``col``; ``path`` names it in messages, ``source`` (default ``path``) is read."""
    text = _read_text(path if source is None else source, shown=path)
    _parse_text(text, path, col, surface)


def _with_surface(header: list[str], path: str, surface: str | None) -> tuple[list[str], bool]:
    """Return the header with a ``surface`` column appended for ``read_campaign(surface=...)`` (True: appended).

    Only a drops file gets one (a file with a drop or rebound height column); one that has its own
    ``surface`` column is refused, naming the file.
    """
    if surface is None:
        return header, False
    stems = {_split(h.strip().lower())[0] for h in header}
    if "surface" in stems:
        raise InputError(
            f"has a surface column, and the surface was also given as {surface!r} (--surface / surface=): "
            "give one of the two",
            file=path,
        )
    heights = {"drop_height", "rebound_height", *FORM_COLUMNS}
    if not stems & heights and not any(_WIDE_REBOUND.fullmatch(h.lower()) for h in header):
        return header, False
    return [*header, "surface"], True


def _header_and_body(text: str, path: str) -> tuple[str, str]:
    """Return the header line (after leading blank and comment lines) and the text below it, line ends as LF."""
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    start, end = 0, 0
    while True:
        end = text.find("\n", start)
        header_line = text[start:] if end < 0 else text[start:end]
        if header_line.strip() and not header_line.startswith("#"):
            break
        if end < 0:
            raise InputError("file is empty (no header line)", file=path)
        start = end + 1
    return header_line, "" if end < 0 else text[end + 1 :]


def _parse_text(text: str, path: str, col: Collected, surface: str | None = None) -> None:
    """Read the CSV text of one file (its header, then its rows) into ``col`` (``surface``: :func:`read_campaign`)."""
    header_line, body = _header_and_body(text, path)
    delimiter = _delimiter(header_line)
    own = [h.strip() for h in _cells(header_line, delimiter, path, None)]
    header, added = _with_surface(own, path, surface)
    header, wide = _wide(header, path)
    kind, columns, ignored = _columns(header, path)
    if any(c.strip().lower() == TEMPERATURE_COLUMN for c in ignored):
        ignored = [c for c in ignored if c.strip().lower() != TEMPERATURE_COLUMN]
        col.warn("input_note", f"{path}: column '{TEMPERATURE_COLUMN}' is read by --temperature-series only "
                 "(a single fit's report takes its temperature from [conditions] temperature_c)")  # fmt: skip
    if ignored:
        col.warn("input_note", f"{path}: ignored column(s) {', '.join(repr(c) for c in ignored)}")
    ncols = len(header)
    # A quoted field anywhere below the header is for the row reader (a quoted field may not span lines).
    plain = not set(columns) & set(DROP_OPTIONAL_COLUMNS)  # the fast path reads the six columns only
    fast = kind == "drops" and plain and wide is None and "\x00" not in body and '"' not in body
    if fast and fast_drops(body, delimiter, len(own), columns, path, col, surface if added else None):
        return

    def cells_of_rows() -> Iterable[tuple[int, list[str]]]:
        for row_no, line in enumerate(body.split("\n"), start=1):
            if line.strip() and not line.startswith("#"):
                cells = _cells(line, delimiter, path, row_no)
                if added and len(cells) != len(own) and any(c.strip() for c in cells):
                    raise InputError(f"has {len(cells)} fields but the header has {len(own)}", file=path, row=row_no)
                yield row_no, [*cells, str(surface)] if added else cells

    _read_some_rows(cells_of_rows(), wide, kind, ncols, columns, path, col, delimiter)


def _read_rows(
    cells_of_rows: Iterable[tuple[int, list[str]]],
    kind: str,
    ncols: int,
    columns: dict[str, Column],
    path: str,
    col: Collected,
    delimiter: str,
) -> None:
    """Return the row-by-row reader: check each row's cells (str, as written) in turn, naming the first bad one."""
    decimal_comma = delimiter == ";"
    data_rows = 0
    pending: list[tuple[str, str, float, float, int, float]] = []
    unread: list[tuple[str, str, float, str, int, str]] = []
    for row_no, cells in cells_of_rows:
        if all(not c.strip() for c in cells):
            continue
        if len(cells) != ncols:
            hint = ""
            if delimiter == "," and len(cells) > ncols:
                hint = " (a decimal comma in a comma-delimited file? use '.' for decimals or ';' as the delimiter)"
            raise InputError(f"has {len(cells)} fields but the header has {ncols}{hint}", file=path, row=row_no)
        data_rows += 1
        if kind == "drops":
            name, surface, h, hp, status = _drop_row(cells, columns, path, row_no, decimal_comma, col)
            if hp is None:
                unread.append((name, surface, h, status, row_no, path))
            else:
                pending.append((name, surface, h, hp, row_no, _known_sd(cells, columns, path, row_no, decimal_comma)))
        else:
            _critical_row(cells, columns, path, row_no, decimal_comma, col)
    if data_rows == 0:
        raise InputError("has a header but no data rows", file=path)
    col.unread.extend(unread)
    if kind == "drops" and pending:
        indenters, indenter_code = coded([r[0] for r in pending])
        surfaces, surface_code = coded([r[1] for r in pending])
        block = DropBlock(
            indenters=indenters,
            indenter_code=indenter_code,
            surfaces=surfaces,
            surface_code=surface_code,
            drop_height=np.array([r[2] for r in pending], dtype=float),
            rebound_height=np.array([r[3] for r in pending], dtype=float),
            row=np.array([r[4] for r in pending], dtype=int),
            path=path,
            rebound_sd=np.array([r[5] for r in pending], dtype=float) if KNOWN_SD_COLUMN in columns else None,
            sd_header=columns[KNOWN_SD_COLUMN].header if KNOWN_SD_COLUMN in columns else "",
        )
        col.drops.append(block)
        if "drop_height" in columns:  # the unit checks of a height column (a speeds file has none)
            col.heights.setdefault((path, columns["drop_height"].header), []).append(block.drop_height)


def _cells(line: str, delimiter: str, path: str, row: int | None) -> list[str]:
    """Return the fields of one physical line (quotes honoured; a quoted field may not run past the line)."""
    try:
        return next(csv.reader([line], delimiter=delimiter, skipinitialspace=True, strict=True))
    except csv.Error as exc:
        if "unexpected end of data" in str(exc):
            shown = line if len(line) <= 60 else line[:57] + "..."
            raise InputError(
                f"a quote is left open in {shown!r}; a quoted field (a name) must end on its line",
                file=path,
                row=row,
            ) from None
    # Lenient about text after a closing quote ('"ball3" ,clean'), as spreadsheets write it.
    return next(csv.reader([line], delimiter=delimiter, skipinitialspace=True, strict=False))


def _read_text(source: str | Path, shown: str) -> str:
    """Return the text of a campaign file, read by :mod:`reboundfit.inputs`.

    (regular file, size cap, UTF-8, BOM), refused if empty or binary (a NUL byte, control characters: counted on the
    bytes).
    """
    raw = read_input_bytes(source, what="CSV file", limit=CSV_LIMIT, memory_factor=CSV_MEMORY_FACTOR)
    text = decode_utf8(raw, shown)
    path = shown
    if not text or text.isspace():  # as `not text.strip()`, without a copy of the text
        raise InputError("file is empty", file=path)
    # No byte of a multi-byte character is below 0x80: the bytes left when all others are deleted
    # (one C pass, a copy of the few left) are the control characters.
    if not raw.translate(None, _NOT_CONTROL):
        return text
    if "\x00" in text:
        raise InputError("is not a text CSV file (binary data: NUL bytes)", file=path)
    first = _CONTROL.search(text)
    if first is not None:
        count = len(_CONTROL.findall(text))
        line_no = text.count("\n", 0, first.start()) + 1
        line = text[text.rfind("\n", 0, first.start()) + 1 :].partition("\n")[0]
        shown = line if len(line) <= 60 else line[:57] + "..."
        raise InputError(
            f"is not a text CSV file ({count} control characters, the first on line {line_no}: {shown!r})",
            file=path,
        )
    return text


def _delimiter(header_line: str) -> str:
    """Return the delimiter that splits the header into the most known column names (then: the most fields).

    A column name holding ``;`` (``note;;;;;;``) does not make a comma file a ``;`` file.
    """

    def known(d: str) -> int:
        return sum(_split(c.strip().strip('"').strip().lower())[0] is not None for c in header_line.split(d))

    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: (known(d), counts[d]) if counts[d] else (-1, 0))
    return best if counts[best] else ","


#: Header names that say what a column is but not in the reader's words: (names, advice).
_RENAMES: tuple[tuple[frozenset[str], str], ...] = (
    (frozenset({"cor", "e", "coefficient_of_restitution", "restitution_coefficient", "cr"}), "name it restitution"),
    (
        frozenset({"v_in", "v", "velocity", "speed", "impact_velocity", "impact_speed", "v_impact", "vin"}),
        "name it impact_speed_m_s (and a rebound speed rebound_speed_m_s)",
    ),
)
#: The names suggested (read by another part of the reader, or soon): never themselves hinted at.
_SUGGESTED = frozenset({"restitution", "impact_speed_m_s", "rebound_speed_m_s"})
#: Stems that need a unit suffix, and the suffix to suggest.
_NEEDS_UNIT = {"drop_height": "mm", "rebound_height": "mm", "critical_height": "mm", "diameter": "mm", "mass": "g"}
#: A wide layout the reader does not melt: one column per repeat named Drop1, drop_2, Rebound3, h1, ...
_WIDE_OTHER = re.compile(r"(?:drop|rebound|bounce|repeat|trial|h)_?\d+", re.IGNORECASE)
#: The wide layout the reader melts: rebound_height_<k>_<unit>, one column per repeat of a drop height.
_WIDE_REBOUND = re.compile(r"rebound_height_(\d+)_([a-z]+)")


def _header_hints(header: list[str]) -> str:
    """Return the columns found, and how to name the ones that look meant (for a missing-column message)."""
    hints = []
    for raw in header:
        name = raw.strip().lower()
        if _split(name)[0] is not None or name in _SUGGESTED:
            continue  # a column the reader knows (or the name suggested): nothing to rename
        if name in _NEEDS_UNIT:
            hints.append(f"'{raw}': add a unit suffix such as _{_NEEDS_UNIT[name]} ({name}_{_NEEDS_UNIT[name]})")
        for names, advice in _RENAMES:
            if name in names or (len(name) > 3 and any(name.startswith(n) for n in names if len(n) > 3)):
                hints.append(f"'{raw}': {advice}")
    repeats = [raw for raw in header if _WIDE_OTHER.fullmatch(raw.strip())]
    if len(repeats) >= 2:
        hints.append(
            f"{', '.join(repeats[:4])}{' ...' if len(repeats) > 4 else ''} look like one column per repeat: give "
            "one row per drop (indenter, surface, drop_height_mm, rebound_height_mm), or name the repeats "
            "rebound_height_1_mm, rebound_height_2_mm, ..."
        )
    found = ", ".join(repr(h) for h in header[:12]) + (" ..." if len(header) > 12 else "")
    return f"; found {found}" + ("; " + "; ".join(hints) if hints else "")


def _message(exc: InputError) -> str:
    """Return what an :class:`InputError` says, without its file, row and column."""
    where = [str(exc.file)] if exc.file is not None else []
    where += [f"row {exc.row}"] if exc.row is not None else []
    where += [f"column '{exc.column}'"] if exc.column is not None else []
    prefix = ", ".join(where) + ": " if where else ""
    return str(exc)[len(prefix) :] if prefix and str(exc).startswith(prefix) else str(exc)


@dataclass(frozen=True)
class Wide:
    """A wide drops layout: ``rebound_height_<k>_<unit>`` columns, one per repeat, melted to one row a repeat.

    ``keep``: the indices of the other columns; ``repeats``: the indices of the repeat columns, by k.
    """

    keep: list[int]
    repeats: list[int]
    ncols: int
    #: The header of each repeat column, and of the long layout's rebound column.
    headers: list[str]
    long_header: str
    #: The repeat column of the row being read (for messages).
    current: list[str] = field(default_factory=lambda: [""])

    def relocated(self, exc: InputError) -> InputError:
        """``exc`` naming the repeat column it is about in place of the long layout's rebound column."""
        if exc.column != self.long_header:
            return exc
        return InputError(_message(exc), file=exc.file, row=exc.row, column=self.current[0])

    def rows(self, cells_of_rows: Iterable[tuple[int, list[str]]], path: str) -> Iterator[tuple[int, list[str]]]:
        """Each row's repeats as rows of the long layout.

        (the file's row number kept); an empty repeat cell is no repeat (a row with none at all is one drop whose
        rebound was not read).
        """
        for row, cells in cells_of_rows:
            if len(cells) != self.ncols:
                if all(not c.strip() for c in cells):
                    continue
                raise InputError(f"has {len(cells)} fields but the header has {self.ncols}", file=path, row=row)
            base = [cells[i] for i in self.keep]
            given = [(cells[i], h) for i, h in zip(self.repeats, self.headers, strict=True) if cells[i].strip()]
            for cell, header in given or [("", self.headers[0])]:
                self.current[0] = header
                yield row, [*base, cell]


def _wide(header: list[str], path: str) -> tuple[list[str], Wide | None]:
    """Return the long header of a wide ``rebound_height_<k>_<unit>`` layout and its :class:`Wide`.

    ``(header, None)`` when the layout is not wide.
    """
    found = [(i, _WIDE_REBOUND.fullmatch(h.strip().lower())) for i, h in enumerate(header)]
    reps = sorted(((int(m.group(1)), i, m.group(2)) for i, m in found if m is not None))
    if not reps or any(_split(h.strip().lower())[0] == "rebound_height" for h in header):
        return header, None
    units = {u for _, _, u in reps}
    if len(units) > 1:
        raise InputError(
            f"the repeat columns have different units ({', '.join(sorted(units))}): use one",
            file=path,
            column=header[reps[0][1]],
        )
    at = {i for _, i, _ in reps}
    keep = [i for i in range(len(header)) if i not in at]
    long_header = f"rebound_height_{units.pop()}"
    wide = Wide(keep, [i for _, i, _ in reps], len(header), [header[i] for _, i, _ in reps], long_header)
    return [header[i] for i in keep] + [long_header], wide


def _read_some_rows(
    rows: Iterable[tuple[int, list[str]]],
    wide: Wide | None,
    kind: str,
    ncols: int,
    columns: dict[str, Column],
    path: str,
    col: Collected,
    delimiter: str,
) -> None:
    """:func:`_read_rows` of a long layout, or of a wide one melted (its messages naming the repeat column)."""
    if wide is None:
        _read_rows(rows, kind, ncols, columns, path, col, delimiter)
        return
    try:
        _read_rows(wide.rows(rows, path), kind, ncols, columns, path, col, delimiter)
    except InputError as exc:
        raise wide.relocated(exc) from None


def _columns(header: list[str], path: str) -> tuple[str, dict[str, Column], list[str]]:
    parsed: dict[str, Column] = {}
    unknown: list[str] = []
    for i, raw in enumerate(header):
        name = raw.strip().lower()
        if not name:
            raise InputError("empty column name in the header", file=path, column=f"#{i + 1}")
        stem, unit_kind = _split(name)
        if stem is None:
            unknown.append(raw)
            continue
        if unit_kind is not None:
            suffix = name[len(stem) + 1 :]
            table = _UNIT_TABLES[unit_kind]
            if suffix not in table:
                allowed = ", ".join(f"_{s}" for s in table)
                raise InputError(f"unknown unit suffix '_{suffix}' (use one of {allowed})", file=path, column=raw)
            factor = table[suffix]
        else:
            factor = 1.0
        if stem in parsed:
            raise InputError(f"column given twice (also as '{parsed[stem].header}')", file=path, column=raw)
        parsed[stem] = Column(i, raw, stem, factor)
    if "critical_height" in parsed:
        # what the ball is made of
        ball = {k: u for k, u in DROP_OPTIONAL_COLUMNS.items() if k not in ("status", KNOWN_SD_COLUMN)}
        kind, wanted = "critical", {**CRITICAL_COLUMNS, **ball}
    elif {"surface", "drop_height", "rebound_height", *FORM_COLUMNS} & set(parsed):
        kind, wanted = "drops", {**DROP_COLUMNS, **DROP_OPTIONAL_COLUMNS, **FORM_COLUMNS}
        try:
            drop_form(parsed, path)  # heights, restitution or speeds: one of them, whole
        except InputError as exc:
            if "missing required column" not in str(exc):
                raise
            raise InputError(_message(exc) + _header_hints(header), file=exc.file, column=exc.column) from None
    else:
        raise InputError(
            "cannot tell the kind of file from its header: a drops file needs indenter, surface, "
            "drop_height_mm, rebound_height_mm; a critical-heights file needs indenter, critical_height_mm"
            + _header_hints(header),
            file=path,
        )
    for stem, unit_kind in wanted.items():
        optional = (*OPTIONAL_COLUMNS, *DROP_OPTIONAL_COLUMNS, *FORM_COLUMNS, "drop_height", "rebound_height")
        if stem not in parsed and stem not in optional:  # the drops' form was checked above
            shown = stem if unit_kind in ("name", "text") else f"{stem}_{_EXAMPLE_UNIT[unit_kind]}"
            raise InputError(
                f"missing required column in the header ({kind} file){_header_hints(header)}", file=path, column=shown
            )
    extra = [c.header for s, c in parsed.items() if s not in wanted]
    if "critical_height" in parsed and extra:
        raise InputError(
            "a file holds either drops or critical heights, not both: put critical_height in its own file",
            file=path,
            column=extra[0],
        )
    return kind, {s: c for s, c in parsed.items() if s in wanted}, unknown


def _split(name: str) -> tuple[str | None, str | None]:
    """Column stem and unit kind of a lower-cased header name."""
    if name in ("indenter", "surface", "status", "hollow", "restitution"):
        return name, None
    for stem in ("impact_speed", "rebound_speed"):  # the suffix m_s holds a "_"
        if name.startswith(stem + "_"):
            return stem, "speed"
    if name.startswith("density_"):
        return "density", "density"
    stem, sep, _suffix = name.rpartition("_")
    if not sep:
        return None, None
    for known, unit_kind in (*DROP_COLUMNS.items(), *DROP_OPTIONAL_COLUMNS.items(), *CRITICAL_COLUMNS.items()):
        if stem == known and unit_kind in _UNIT_TABLES:
            return stem, unit_kind
    return None, None


def _number(text: str, path: str, row: int, column: str, decimal_comma: bool) -> float | None:
    s = text.strip()
    if not s:
        return None
    if decimal_comma and _THOUSANDS.fullmatch(s):
        raise InputError(
            f"ambiguous number '{s}' in a ';'-delimited file: a thousands separator or a decimal point? "
            "write it without separators, with ',' for decimals",
            file=path,
            row=row,
            column=column,
        )
    if decimal_comma and "," in s:
        if "." in s:
            raise InputError(
                f"ambiguous number '{s}' (both '.' and ',' in a ';'-delimited file)", file=path, row=row, column=column
            )
        s = s.replace(",", ".")
    if s.lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise InputError(f"not a finite number: '{text.strip()}'", file=path, row=row, column=column)
    if not NUMBER.fullmatch(s):
        hint = " (decimal comma? use '.' or export with ';' as the delimiter)" if "," in s else ""
        if "_" in s:
            hint = " (no '_' in numbers)"
        elif any(ch.isdigit() and not ch.isascii() for ch in s):
            hint = " (only the ASCII digits 0-9)"
        raise InputError(f"not a number: {text.strip()!r}{hint}", file=path, row=row, column=column)
    x = float(s)
    if not np.isfinite(x):
        raise InputError(f"not a finite number: '{text.strip()}'", file=path, row=row, column=column)
    return x


def _required(cells, columns, stem, path, row, decimal_comma) -> float:
    c = columns[stem]
    x = _number(cells[c.index], path, row, c.header, decimal_comma)
    if x is None:
        raise InputError("empty cell (a value is required)", file=path, row=row, column=c.header)
    return x * c.factor


def _indenter(cells, columns, path, row, decimal_comma, col: Collected) -> str:
    c = columns["indenter"]
    raw = cells[c.index].strip()
    if not raw:
        raise InputError("empty indenter name", file=path, row=row, column=c.header)
    bad = [f"U+{ord(ch):04X}" for ch in raw if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp")]
    if bad:
        raise InputError(
            f"indenter name {raw!r} holds a control character or line separator ({', '.join(bad[:3])}); rename it",
            file=path,
            row=row,
            column=c.header,
        )
    entry = lookup(raw)
    name = entry.name if entry is not None else raw
    info = col.indenters.setdefault(name, IndenterInfo((path, row)))
    if "hollow" in columns:
        _hollow(cells, columns["hollow"], name, info, path, row)
    for stem in ("diameter", "mass", "density", "shell_thickness"):
        if stem not in columns:
            continue
        cc = columns[stem]
        x = _number(cells[cc.index], path, row, cc.header, decimal_comma)
        if x is None:
            continue
        if x <= 0:
            raise InputError(f"{stem.replace('_', ' ')} must be > 0, got {x:g}", file=path, row=row, column=cc.header)
        value = x * cc.factor
        prev = getattr(info, stem)
        if prev is None:
            setattr(info, stem, (value, path, row, cc.header))
        elif not np.isclose(value, prev[0], rtol=SAME_VALUE_RTOL, atol=0.0):
            raise InputError(
                f"{stem} of '{name}' is {x:g} here but {prev[0] / cc.factor:g} ({cc.header}) "
                f"in {prev[1]} row {prev[2]}",
                file=path,
                row=row,
                column=cc.header,
            )
    return name


def _hollow(cells, c: Column, name: str, info: IndenterInfo, path: str, row: int) -> None:
    raw = cells[c.index].strip()
    if not raw:
        return
    value = _HOLLOW.get(raw.lower())
    if value is None:
        raise InputError(f"hollow must be yes or no, got {raw!r}", file=path, row=row, column=c.header)
    if info.hollow is None:
        info.hollow = (value, path, row, c.header)
    elif info.hollow[0] != value:
        raise InputError(
            f"hollow of '{name}' is {raw!r} here but {'yes' if info.hollow[0] else 'no'} in {info.hollow[1]} "
            f"row {info.hollow[2]}",
            file=path,
            row=row,
            column=c.header,
        )


def _status(cells, columns, path: str, row: int) -> str:
    """Return the ``status`` cell, canonical (``stuck``, ``bounced``, ``not_measured``), or "" when empty or absent."""
    if "status" not in columns:
        return ""
    c = columns["status"]
    raw = cells[c.index].strip()
    status = re.sub(r"[\s-]+", "_", raw.lower())
    if status and status not in STATUSES:
        raise InputError(
            f"unknown status {raw!r} (expected {', '.join(STATUSES)}, or empty)", file=path, row=row, column=c.header
        )
    return status


def _drop_row(cells, columns, path, row, decimal_comma, col: Collected) -> tuple[str, str, float, float | None, str]:
    """(indenter, surface, h [m], h' [m] or None when not read, status) of one drop row."""
    name = _indenter(cells, columns, path, row, decimal_comma, col)
    sc = columns["surface"]
    surface = cells[sc.index].strip().lower()
    if surface not in SURFACES:
        shown = cells[sc.index].strip() or "(empty)"
        raise InputError(f"unknown surface '{shown}' (expected clean or talc)", file=path, row=row, column=sc.header)
    if "rebound_height" not in columns:  # restitution or speeds (issue 19), converted to heights
        return name, surface, *_form_heights(cells, columns, path, row, decimal_comma)
    h = _required(cells, columns, "drop_height", path, row, decimal_comma)
    hcol, hpcol = columns["drop_height"].header, columns["rebound_height"].header
    status = _status(cells, columns, path, row)
    x = _number(cells[columns["rebound_height"].index], path, row, hpcol, decimal_comma)
    if h <= 0:
        raise InputError(
            f"drop height must be > 0, got {h / columns['drop_height'].factor:g}", file=path, row=row, column=hcol
        )
    if x is None:  # not read: distinct from 0 (stuck)
        if status == "stuck":
            return name, surface, h, 0.0, status
        return name, surface, h, None, status or "not_measured"
    hp = x * columns["rebound_height"].factor
    scol = columns["status"].header if "status" in columns else None
    if status == "not_measured":
        raise InputError(
            f"status not_measured but a rebound height {x:g} is given; leave the cell empty",
            file=path,
            row=row,
            column=scol,
        )
    if status == "stuck" and hp != 0:
        raise InputError(
            f"status stuck but the rebound height is {x:g} (a stuck ball has 0)", file=path, row=row, column=scol
        )
    if status == "bounced" and hp == 0:
        raise InputError(
            "status bounced but the rebound height is 0 (0 means stuck; leave the cell empty if it was not read)",
            file=path,
            row=row,
            column=scol,
        )
    if hp < 0:
        raise InputError(
            f"rebound height must be >= 0 (0 = stuck), got {hp / columns['rebound_height'].factor:g}",
            file=path,
            row=row,
            column=hpcol,
        )
    if hp > h:
        raise InputError(
            f"rebound higher than its drop ({hp / columns['rebound_height'].factor:g} > "
            f"{h / columns['drop_height'].factor:g} {hcol.rpartition('_')[2]}); "
            "is the drop height the release altitude?",
            file=path,
            row=row,
            column=hpcol,
        )
    return name, surface, h, hp, status


def _known_sd(cells, columns, path: str, row: int, decimal_comma: bool) -> float:
    """Known reading error of a row's rebound height [m] (``rebound_height_sd_*``); NaN if none is given."""
    c = columns.get(KNOWN_SD_COLUMN)
    x = None if c is None else _number(cells[c.index], path, row, c.header, decimal_comma)
    if x is None:
        return math.nan
    if not (math.isfinite(x) and x >= 0):
        msg = f"a reading error must be a finite number >= 0, got {x:g}"
        raise InputError(msg, file=path, row=row, column=c.header)
    return x * c.factor


def _form_heights(cells, columns, path: str, row: int, decimal_comma: bool) -> tuple[float, float | None, str]:
    """(h [m], h' [m] or None when not read, status) of a row of a restitution or speeds file."""
    first, second = DROP_FORMS[drop_form(columns, path)]
    values = {}
    for stem in (first, second):
        x = _number(cells[columns[stem].index], path, row, columns[stem].header, decimal_comma)
        values[stem] = np.array([np.nan if x is None else x * columns[stem].factor])
    headers = {stem: c.header for stem, c in columns.items()}
    got = heights_from_forms(values, path=path, rows=[row], headers=headers)
    h, hp = float(got.drop_height[0]), float(got.rebound_height[0])
    status, where = _status(cells, columns, path, row), columns["status"].header if "status" in columns else None
    if math.isnan(hp):
        return (h, 0.0, status) if status == "stuck" else (h, None, status or "not_measured")
    if status == "not_measured" or (status == "stuck" and hp != 0) or (status == "bounced" and hp == 0):
        shown = cells[columns[second].index].strip()
        raise InputError(
            f"status {status} but {columns[second].header} is {shown} (0 = stuck, empty = not read)",
            file=path,
            row=row,
            column=where,
        )
    return h, hp, status


def _critical_row(cells, columns, path, row, decimal_comma, col: Collected) -> None:
    name = _indenter(cells, columns, path, row, decimal_comma, col)
    hc = _required(cells, columns, "critical_height", path, row, decimal_comma)
    if hc <= 0:
        raise InputError(
            f"critical height must be > 0, got {hc / columns['critical_height'].factor:g}",
            file=path,
            row=row,
            column=columns["critical_height"].header,
        )
    col.critical.append((name, hc, row, path))
    col.heights.setdefault((path, columns["critical_height"].header), []).append(np.array([hc]))  # unit check


def _resolve_indenters(col: Collected) -> dict[str, Indenter]:
    out: dict[str, Indenter] = {}
    for name, info in col.indenters.items():
        cat = CATALOG.get(name)
        if cat is None and (info.diameter is None or info.mass is None):
            path, row = info.first_seen
            missing = "diameter_mm" if info.diameter is None else "mass_g"
            raise InputError(
                f"unknown indenter '{name}' without size and mass: give diameter_mm and mass_g "
                "(catalog names are ball1-ball6, projectile1-projectile4)",
                file=path,
                row=row,
                column=missing,
            )
        diameter = info.diameter[0] if info.diameter else cat.diameter  # type: ignore[union-attr]
        mass = info.mass[0] if info.mass else cat.mass  # type: ignore[union-attr]
        if cat is not None:
            for label, given, table, unit, factor in (
                ("diameter", info.diameter, cat.diameter, "mm", 1e3),
                ("mass", info.mass, cat.mass, "g", 1e3),
            ):
                if given is not None and abs(given[0] / table - 1.0) > CATALOG_RTOL:
                    col.warn(
                        "input_note",
                        f"{given[1]} row {given[2]}: {name} {label} {given[0] * factor:.4g} {unit} differs from "
                        f"Table I ({table * factor:.4g} {unit}); using the file's value",
                    )
        kind = cat.kind if cat is not None else "custom"
        out[name] = Indenter(name, diameter, mass, kind)
    return out


def is_frame(x: Any) -> bool:
    """Whether ``x`` is a pandas DataFrame (without importing pandas when it is not loaded)."""
    import sys

    pd = sys.modules.get("pandas")
    return pd is not None and isinstance(x, pd.DataFrame)


#: Column stems whose values are numbers (a DataFrame's numeric column is taken as floats).
_NUMERIC_STEMS = frozenset({"diameter", "mass", "drop_height", "rebound_height", "critical_height"})


def _cell(x: Any) -> str:
    """One DataFrame cell as the text a CSV file would hold.

    Missing (None, NaN, ``pd.NA``, ``NaT``) is empty, a float is written to full precision (it round-trips), a bool as
    ``True``/``False`` (no number).
    """
    if x is None:
        return ""
    if isinstance(x, float | np.floating):
        return "" if math.isnan(x) else repr(float(x))
    if isinstance(x, str):
        return x
    import pandas as pd

    if x is pd.NA or x is pd.NaT:
        return ""
    return str(x)


def _frame_column(s: pd.Series, numeric: bool) -> np.ndarray:
    """Return a DataFrame column as the reader's column.

    Floats (NaN for missing) for a number column of a numeric dtype (not bool, not complex), else an object array of str
    (:func:`_cell`).
    """
    from pandas.api import types as pdt

    dt = s.dtype
    if numeric and pdt.is_numeric_dtype(dt) and not pdt.is_bool_dtype(dt) and not pdt.is_complex_dtype(dt):
        return s.to_numpy(dtype=float, na_value=np.nan)
    if pdt.is_string_dtype(dt) and dt != np.dtype(object):  # str, string[python], string[pyarrow]: missing is NA
        return s.to_numpy(dtype=object, na_value="")
    return objects(map(_cell, s.tolist()))


def _read_frame(src: FrameSource, col: Collected, surface: str | None = None) -> None:
    """Read one DataFrame into ``col``.

    The header as a file's, then the columns checked as a file's are (:func:`record_drops`), or, at any doubt, its rows'
    cells by the row reader; never via CSV text.

    Row numbers are 1-based positions (``df.iloc[row - 1]``), whatever the index.
    """
    df, path = src.frame, src.name
    if df.columns.has_duplicates:
        dup = df.columns[df.columns.duplicated()][0]
        raise InputError("column given twice", file=path, column=str(dup))
    if len(df.columns) == 0:
        raise InputError("file is empty (no header line)", file=path)
    own = [str(c).strip() for c in df.columns]
    header, added = _with_surface(own, path, surface)
    header, wide = _wide(header, path)
    kind, columns, ignored = _columns(header, path)
    if ignored:
        col.warn("input_note", f"{path}: ignored column(s) {', '.join(repr(c) for c in ignored)}")
    plain = not set(columns) & set(DROP_OPTIONAL_COLUMNS)
    if kind == "drops" and plain and wide is None and len(df):
        table = {
            c.index: _frame_column(df.iloc[:, c.index], c.stem in _NUMERIC_STEMS)
            for c in columns.values()
            if c.index < len(own)
        }
        if added:
            table[len(own)] = np.full(len(df), surface, dtype=object)
        if record_drops(table, np.arange(1, len(df) + 1), columns, path, col, decimal_comma=False):
            return
    extra = [str(surface)] if added else []
    recs = enumerate(df.itertuples(index=False, name=None), start=1)
    rows = ((i, [*(_cell(x) for x in rec), *extra]) for i, rec in recs)
    _read_some_rows(rows, wide, kind, len(header), columns, path, col, ",")


def as_sources(items: Sequence[Any], label: str) -> list[str | Path | FrameSource]:
    """Paths as they are, DataFrames as :class:`FrameSource` named ``"<label> DataFrame"`` (numbered if several)."""
    out: list[str | Path | FrameSource] = []
    n_frames = sum(is_frame(x) for x in items)
    k = 0
    for x in items:
        if is_frame(x):
            k += 1
            out.append(FrameSource(f"{label} DataFrame" + (f" #{k}" if n_frames > 1 else ""), x))
        elif isinstance(x, str | Path):
            out.append(x)
        else:
            raise InputError(f"{label}: expected a path or a pandas DataFrame, got {type(x).__name__}")
    return out


#: The optional test-temperature column of a campaign file [°C] (issue 23): the sample's temperature, the
#: alternative to the fit.toml's ``[conditions] temperature_c``.  :func:`read_campaign` leaves it out (with a note);
#: :func:`read_temperatures` reads it for ``rebound fit --temperature-series``.
TEMPERATURE_COLUMN = "temperature_c"
#: The range of a temperature [°C], open at both ends (as ``[conditions] temperature_c``).
TEMPERATURE_RANGE_C = (-273.15, 1000.0)


@dataclass(frozen=True)
class FileTemperatures:
    """The ``temperature_c`` column of one campaign file.

    Attributes
    ----------
    path
        The file as messages name it (as :attr:`~reboundfit.campaign.data.Drops.source` holds it).
    header
        The column's header as written.
    row
        1-based data row of each value (as :attr:`~reboundfit.campaign.data.Drops.row`).
    temperature
        T [K] of each row.
    """

    path: str
    header: str
    row: np.ndarray
    temperature: np.ndarray


def read_temperatures(sources: Sequence[str | Path | FrameSource | CsvText]) -> list[FileTemperatures]:
    """Read the ``temperature_c`` column [°C] of each campaign file that has one; return it in K.

    The rows are numbered as :func:`read_campaign` numbers them (the k-th line after the header; a DataFrame's
    ``df.iloc[row - 1]``), so a value belongs to the drops of that row.  Files without the column are left out.

    Raises
    ------
    InputError
        Naming file, row and column: an empty cell, not a number, or a temperature outside (-273.15, 1000) °C.
    """
    out = []
    for src in sources:
        if isinstance(src, FrameSource):
            name = next((c for c in src.frame.columns if str(c).strip().lower() == TEMPERATURE_COLUMN), None)
            if name is None:
                continue
            path, header, delimiter = src.name, str(name), ","
            rows = [(i + 1, _cell(x)) for i, x in enumerate(src.frame[name].tolist())]
        else:
            path = src.name if isinstance(src, CsvText) else str(src)
            text = src.text if isinstance(src, CsvText) else _read_text(_as_file(src), shown=path)
            header_line, body = _header_and_body(text, path)
            delimiter = _delimiter(header_line)
            cells = [h.strip() for h in _cells(header_line, delimiter, path, None)]
            at = next((i for i, h in enumerate(cells) if h.lower() == TEMPERATURE_COLUMN), None)
            if at is None:
                continue
            header, rows = cells[at], []
            for row_no, line in enumerate(body.split("\n"), start=1):
                if line.strip() and not line.startswith("#"):
                    fields = _cells(line, delimiter, path, row_no)
                    if any(f.strip() for f in fields):
                        rows.append((row_no, fields[at] if at < len(fields) else ""))
        out.append(_temperature_column(path, header, rows, delimiter == ";"))
    return out


def _temperature_column(path: str, header: str, rows: list[tuple[int, str]], decimal_comma: bool) -> FileTemperatures:
    """Check the cells of one file's ``temperature_c`` column (naming file, row and column); return them in K."""
    lo, hi = TEMPERATURE_RANGE_C
    values = []
    for row, text in rows:
        t = _number(text, path, row, header, decimal_comma)
        if t is None:
            raise InputError(
                "empty temperature: give every row its temperature, or leave the column out", file=path, row=row,
                column=header,
            )  # fmt: skip
        if not lo < t < hi:
            raise InputError(f"must be a temperature in °C in ({lo:g}, {hi:g}), got {t:g}", file=path, row=row,
                             column=header)  # fmt: skip
        values.append(t + ZERO_CELSIUS)
    if not values:
        raise InputError("has a header but no data rows", file=path)
    return FileTemperatures(path, header, np.array([r for r, _ in rows], dtype=int), np.array(values, dtype=float))
