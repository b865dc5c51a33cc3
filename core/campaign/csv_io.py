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
written quoted (``"#2 steel"``, as :mod:`reboundfit.campaign.csv_write` does) and read whole.
Lines end at ``\n``, ``\r\n`` or ``\r`` only (not at U+2028 or U+0085); a quoted field may not
span lines, and a name with a control character or a line separator is refused with the name shown.
Numbers are read strictly: ASCII digits, an optional sign, one decimal point (or comma in a ``;``
file) and an exponent; no ``_``, no other digits, no ``inf``/``nan``; in a ``;`` file ``1.000`` is
refused as an ambiguous thousands separator.
Everything else that is wrong is refused with an :class:`~reboundfit.errors.InputError` that names
the file, the 1-based data row (the k-th line after the header) and the column.

Exact duplicate rows are kept (they are repeated measurements) and reported as warnings.
The csv module is used (no pandas), so reading costs no heavy import.
"""

from __future__ import annotations

import csv
import re
import unicodedata
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from reboundfit.campaign import csv_assemble
from reboundfit.campaign.columns import CRITICAL_COLUMNS, DROP_COLUMNS, OPTIONAL_COLUMNS
from reboundfit.campaign.csv_fast import NUMBER, SAME_VALUE_RTOL, fast_drops
from reboundfit.campaign.csv_model import Collected, Column, CsvText, DropBlock, IndenterInfo, coded
from reboundfit.campaign.data import SURFACES, Campaign
from reboundfit.catalog import CATALOG, Indenter, lookup
from reboundfit.diagnostics import Diagnostic
from reboundfit.errors import InputError
from reboundfit.inputs import CSV_LIMIT, STDIN_NAME, STDIN_PATH, read_input_text
from reboundfit.units import LENGTH_SUFFIXES, MASS_SUFFIXES

#: A given size or mass of a catalog name further than this from Table I is reported.
CATALOG_RTOL: float = 0.01

_SUFFIXES = {"length": LENGTH_SUFFIXES, "mass": MASS_SUFFIXES}
_EXAMPLE_UNIT = {"length": "mm", "mass": "g"}
_THOUSANDS = re.compile(r"[+-]?[0-9]{1,3}(?:\.[0-9]{3})+", re.ASCII)
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
# Control characters other than tab, line feed and carriage return (code points below 32).
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f]")
# Fields are bounded by the file's size limit, not by csv's default 131,072 characters.
csv.field_size_limit(max(csv.field_size_limit(), CSV_LIMIT))


def read_campaign(
    paths: str | Path | Sequence[str | Path | CsvText], *, warnings: list[Diagnostic] | None = None
) -> Campaign:
    """Read one or more campaign CSV files into a :class:`~reboundfit.campaign.data.Campaign`.

    Parameters
    ----------
    paths
        CSV files (drops and/or critical heights), in any order; at least one must hold drops.
        A :class:`CsvText` is parsed like a file of that name.
    warnings
        If given, the warnings are appended to it as :class:`~reboundfit.diagnostics.Diagnostic`
        objects (``duplicate_rows``; ``input_note`` for ignored columns and catalog mismatches;
        ``unit_suspect`` for values implausible in their column's unit).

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
    if isinstance(paths, str | Path):
        paths = [paths]
    if not paths:
        raise InputError("no campaign file given")
    col = Collected()
    seen: set[Path | str] = set()
    for p in paths:
        if isinstance(p, CsvText):
            _parse_text(p.text, p.name, col)
            continue
        if str(p) == STDIN_PATH:  # standard input: read once, named <stdin> in messages
            if STDIN_PATH in seen:
                raise InputError("standard input ('-') given twice; it can be read only once")
            seen.add(STDIN_PATH)
            _read_file(STDIN_NAME, col, source=STDIN_PATH)
            continue
        try:
            key = Path(p).resolve()
        except (OSError, RuntimeError):  # a symbolic-link loop: reading names it
            read_input_text(p, what="CSV file", limit=CSV_LIMIT)
            raise
        if key in seen:
            col.warn("input_note", f"{p}: file given twice; read once")
            continue
        seen.add(key)
        _read_file(str(p), col)
    if not col.drops:
        col.warn("input_note", "no drops file among the inputs: only critical heights were read")
    indenters = _resolve_indenters(col)
    csv_assemble.warn_units(col, indenters)
    campaign = csv_assemble.build(col, indenters)  # warns of duplicate rows too
    if warnings is not None:
        warnings.extend(col.warnings)
    return campaign


def _read_file(path: str, col: Collected, source: str | None = None) -> None:
    """Read one file into ``col``; ``path`` names it in messages, ``source`` (default ``path``) is read."""
    text = _read_text(path if source is None else source, shown=path)
    _parse_text(text, path, col)


def _parse_text(text: str, path: str, col: Collected) -> None:
    lines = text.split("\n") if "\r" not in text else _LINE_BREAK.split(text)
    # Skip leading blank and comment lines up to the header.
    start = 0
    while start < len(lines) and (not lines[start].strip() or lines[start].startswith("#")):
        start += 1
    if start == len(lines):
        raise InputError("file is empty (no header line)", file=path)
    header_line = lines[start]
    delimiter = _delimiter(header_line)
    decimal_comma = delimiter == ";"
    header = [h.strip() for h in _cells(header_line, delimiter, path, None)]
    kind, columns, ignored = _columns(header, path)
    if ignored:
        col.warn("input_note", f"{path}: ignored column(s) {', '.join(repr(c) for c in ignored)}")
    ncols = len(header)
    body = lines[start + 1 :]
    # A quoted field anywhere below the header is for the row reader (the fast path splits at delimiters).
    quoted = text.count('"') != sum(line.count('"') for line in lines[: start + 1])
    if kind == "drops" and "\x00" not in text and not quoted and fast_drops(body, delimiter, ncols, columns, path, col):
        return
    data_rows = 0
    pending: list[tuple[str, str, float, float, int]] = []
    for row_no, line in enumerate(body, start=1):
        if not line.strip() or line.startswith("#"):
            continue
        cells = _cells(line, delimiter, path, row_no)
        if all(not c.strip() for c in cells):
            continue
        if len(cells) != ncols:
            hint = ""
            if delimiter == "," and len(cells) > ncols:
                hint = " (a decimal comma in a comma-delimited file? use '.' for decimals or ';' as the delimiter)"
            raise InputError(f"has {len(cells)} fields but the header has {ncols}{hint}", file=path, row=row_no)
        data_rows += 1
        if kind == "drops":
            pending.append(_drop_row(cells, columns, path, row_no, decimal_comma, col))
        else:
            _critical_row(cells, columns, path, row_no, decimal_comma, col)
    if data_rows == 0:
        raise InputError("has a header but no data rows", file=path)
    if kind == "drops":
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
        )
        col.drops.append(block)
        col.heights.setdefault((path, columns["drop_height"].header), []).append(block.drop_height)


def _cells(line: str, delimiter: str, path: str, row: int | None) -> list[str]:
    """The fields of one physical line (quotes honoured; a quoted field may not run past the line)."""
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


def _read_text(source: str, shown: str) -> str:
    text = read_input_text(source, what="CSV file", limit=CSV_LIMIT)
    path = shown
    if not text.strip():
        raise InputError("file is empty", file=path)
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
    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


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
            suffix = name.rpartition("_")[2]
            if suffix not in _SUFFIXES[unit_kind]:
                allowed = ", ".join(f"_{s}" for s in _SUFFIXES[unit_kind])
                raise InputError(f"unknown unit suffix '_{suffix}' (use one of {allowed})", file=path, column=raw)
            factor = _SUFFIXES[unit_kind][suffix]
        else:
            factor = 1.0
        if stem in parsed:
            raise InputError(f"column given twice (also as '{parsed[stem].header}')", file=path, column=raw)
        parsed[stem] = Column(i, raw, stem, factor)
    if "critical_height" in parsed:
        kind, wanted = "critical", CRITICAL_COLUMNS
    elif {"surface", "drop_height", "rebound_height"} & set(parsed):
        kind, wanted = "drops", DROP_COLUMNS
    else:
        raise InputError(
            "cannot tell the kind of file from its header: a drops file needs indenter, surface, "
            "drop_height_mm, rebound_height_mm; a critical-heights file needs indenter, critical_height_mm",
            file=path,
        )
    for stem, unit_kind in wanted.items():
        if stem not in parsed and stem not in OPTIONAL_COLUMNS:
            shown = stem if unit_kind in ("name", "text") else f"{stem}_{_EXAMPLE_UNIT[unit_kind]}"
            raise InputError(f"missing required column in the header ({kind} file)", file=path, column=shown)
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
    if name in ("indenter", "surface"):
        return name, None
    stem, sep, _suffix = name.rpartition("_")
    if not sep:
        return None, None
    for known, unit_kind in (*DROP_COLUMNS.items(), *CRITICAL_COLUMNS.items()):
        if stem == known and unit_kind in _SUFFIXES:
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
    for stem in ("diameter", "mass"):
        if stem not in columns:
            continue
        cc = columns[stem]
        x = _number(cells[cc.index], path, row, cc.header, decimal_comma)
        if x is None:
            continue
        if x <= 0:
            raise InputError(f"{stem} must be > 0, got {x:g}", file=path, row=row, column=cc.header)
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


def _drop_row(cells, columns, path, row, decimal_comma, col: Collected) -> tuple[str, str, float, float, int]:
    name = _indenter(cells, columns, path, row, decimal_comma, col)
    sc = columns["surface"]
    surface = cells[sc.index].strip().lower()
    if surface not in SURFACES:
        shown = cells[sc.index].strip() or "(empty)"
        raise InputError(f"unknown surface '{shown}' (expected clean or talc)", file=path, row=row, column=sc.header)
    h = _required(cells, columns, "drop_height", path, row, decimal_comma)
    hp = _required(cells, columns, "rebound_height", path, row, decimal_comma)
    hcol, hpcol = columns["drop_height"].header, columns["rebound_height"].header
    if h <= 0:
        raise InputError(
            f"drop height must be > 0, got {h / columns['drop_height'].factor:g}", file=path, row=row, column=hcol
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
    return name, surface, h, hp, row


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
