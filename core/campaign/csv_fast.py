"""The column-wise fast path of the drops reader: a clean file parsed by numpy's C text reader.

Any doubt (a quote, a bad or empty cell, a wrong field count, a bad name or surface, a size that conflicts
across rows) makes :func:`fast_drops` record nothing and return False, and the row reader of
:mod:`reboundfit.campaign.csv_io` reads the file again, naming the file, row and column as it always did.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Sequence

import numpy as np

from reboundfit.campaign.csv_model import Collected, Column, DropBlock, IndenterInfo
from reboundfit.campaign.data import SURFACES
from reboundfit.catalog import lookup

#: Relative tolerance for two rows giving "the same" size or mass (unit conversions round).
SAME_VALUE_RTOL: float = 1e-6
#: A number as the reader accepts it (ASCII digits, sign, one point, exponent).
NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
# A character that no number of NUMBER holds (see _fast_numbers).
_NOT_IN_NUMBERS = re.compile(r"[^0-9+\-.eE\n]")


def fast_drops(
    body: list[str], delimiter: str, ncols: int, columns: dict[str, Column], path: str, col: Collected
) -> bool:
    """Read a drops file column by column (vectorised); False, having recorded nothing, at the first doubt.

    The row-by-row reader then reads the file again and raises the located error (file, row,
    column) exactly as it always has: this path only ever accepts a file that one accepts, and
    records the same values (the same float operations, in the same order).  The caller sends
    files with a quote in their data lines to the row reader.

    ``numpy.loadtxt`` splits the lines at the delimiter (no quote handling) and converts the
    height columns with ``PyOS_string_to_double`` after skipping whitespace on both sides, as
    Python's ``float`` does after ``str.strip``; what it accepts beyond :data:`NUMBER` is
    ``inf`` and ``nan`` (refused here as not finite) and nothing else (no ``_``, no non-ASCII
    digit).  A ``;`` file's heights, with their decimal commas, go through :func:`_fast_numbers`.
    """
    n = len(body)
    while n and not body[n - 1].strip():  # trailing blank lines (the file's last line break)
        n -= 1
    lines, rows = body[:n], None
    table = _load(lines, delimiter, ncols, columns)
    if table is None or len(table) != len(lines) or _starts_with_hash(table, columns):
        # Comment lines, blank lines or rows of blank fields: skip them as the row reader does.
        keep = [i for i, line in enumerate(lines, start=1) if not _skipped(line, delimiter)]
        lines = [lines[i - 1] for i in keep]
        rows = np.array(keep, dtype=int)
        table = _load(lines, delimiter, ncols, columns)
        if table is None or len(table) != len(lines):
            return False
    if len(lines) == 0:
        return False
    del lines
    if rows is None:
        rows = np.arange(1, len(table) + 1)
    decimal_comma = delimiter == ";"

    names = _categories(table[f"f{columns['indenter'].index}"], _canonical_name)
    surfaces = _categories(table[f"f{columns['surface'].index}"], _surface)
    if names is None or surfaces is None:
        return False
    labels, code = names

    hcol, hpcol = columns["drop_height"], columns["rebound_height"]
    xh, xhp = _heights(table, hcol, decimal_comma), _heights(table, hpcol, decimal_comma)
    if xh is None or xhp is None:
        return False
    h, hp = xh * hcol.factor, xhp * hpcol.factor
    if np.any(h <= 0) or np.any(hp < 0) or np.any(hp > h):
        return False

    first_at = np.full(len(labels), len(code))
    np.minimum.at(first_at, code, np.arange(len(code)))
    given: dict[tuple[str, str], tuple[float, str, int, str]] = {}
    for stem in ("diameter", "mass"):
        if stem not in columns:
            continue
        cc = columns[stem]
        parsed = _sizes(table[f"f{cc.index}"], decimal_comma)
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
    col.heights.setdefault((path, hcol.header), []).append(h)
    return True


def _load(lines: list[str], delimiter: str, ncols: int, columns: dict[str, Column]) -> np.ndarray | None:
    """The lines as a record array (fields ``f0``, ``f1``, ...; the heights as floats but in a ``;``
    file, the rest as str), or None if numpy refuses them (a field count, an empty or bad height)."""
    as_float = set() if delimiter == ";" else {columns["drop_height"].index, columns["rebound_height"].index}
    dtype = np.dtype([(f"f{i}", np.float64 if i in as_float else object) for i in range(ncols)])
    if not lines:
        return np.zeros(0, dtype=dtype)
    try:
        return np.loadtxt(lines, dtype=dtype, delimiter=delimiter, comments=None, quotechar=None, ndmin=1)
    except ValueError:
        return None


def _starts_with_hash(table: np.ndarray, columns: dict[str, Column]) -> bool:
    """True if a line read as data begins with ``#``: a comment line, for the row reader's rules."""
    return any(raw.startswith("#") for raw in set(table[f"f{columns['indenter'].index}"]))


def _skipped(line: str, delimiter: str) -> bool:
    """The row reader's skipped lines: blank, ``#`` comments, and rows of blank fields (no quotes here)."""
    return not line.strip() or line[0] == "#" or not line.replace(delimiter, "").strip()


def _categories(cells: np.ndarray, canonical) -> tuple[list[str], np.ndarray] | None:
    """(labels, code) of a column of str: ``labels[code[k]]`` is row k's canonical value; None if one is refused."""
    raw_values = list(set(cells))
    labels: list[str] = []
    index: dict[str, int] = {}
    lut: dict[str, int] = {}
    for raw in raw_values:
        value = canonical(raw)
        if value is None:
            return None
        if value not in index:
            index[value] = len(labels)
            labels.append(value)
        lut[raw] = index[value]
    code = np.fromiter(map(lut.__getitem__, cells), dtype=np.intp, count=len(cells))
    return labels, code


def _canonical_name(raw: str) -> str | None:
    name = raw.strip()
    if not name or any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in name):
        return None
    entry = lookup(name)
    return entry.name if entry is not None else name


def _surface(raw: str) -> str | None:
    s = raw.strip().lower()
    return s if s in SURFACES else None


def _heights(table: np.ndarray, c: Column, decimal_comma: bool) -> np.ndarray | None:
    """A required number column (values in the file's unit), or None at any doubt."""
    x = table[f"f{c.index}"]
    if x.dtype == object:
        parsed = _fast_numbers(x.tolist(), decimal_comma, optional=False)
        return None if parsed is None else parsed[0]
    x = np.ascontiguousarray(x)
    return x if np.all(np.isfinite(x)) else None


def _sizes(cells: np.ndarray, decimal_comma: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """An optional number column as (values, given), or None at any doubt.

    A size or mass repeats down its indenter's rows, so each distinct cell is parsed once.
    """
    raw_values = list(set(cells))
    parsed = _fast_numbers(raw_values, decimal_comma, optional=True)
    if parsed is None:
        return None
    lut = {raw: k for k, raw in enumerate(raw_values)}
    k = np.fromiter(map(lut.__getitem__, cells), dtype=np.intp, count=len(cells))
    return parsed[0][k], parsed[1][k]


def _fast_numbers(cells: Sequence[str], decimal_comma: bool, *, optional: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """A column of numbers as (values, given), or None if any cell would not pass :func:`_number`.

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
