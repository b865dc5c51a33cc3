"""The last step of reading: duplicate and unit warnings, and the arrays of a :class:`Campaign` (SI)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reboundfit.campaign.csv_model import Collected, DropBlock, objects
from reboundfit.campaign.data import Campaign, CriticalHeights, Drops
from reboundfit.catalog import Indenter
from reboundfit.plausibility import density_diagnostic, height_column_diagnostic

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
    """Drops equal in indenter, surface, h and h' to an earlier one (stuck drops excepted), in reading order.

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
    # lexsort is stable, as sorted() is: equal keys keep reading order.
    return _Sorted(c, group, np.lexsort((source_row, c.rebound_height, c.drop_height, group)))


def warn_units(col: Collected, indenters: dict[str, Indenter]) -> None:
    for (path, header), arrays in col.heights.items():
        values = np.concatenate(arrays)
        # The check looks at the largest and smallest height only.
        d = height_column_diagnostic([float(values.min()), float(values.max())] if values.size else [], header, path)
        if d is not None:
            col.warn(d.code, d.message)
    for name, info in col.indenters.items():
        if info.mass is None or info.diameter is None:
            continue  # a Table I value fills the gap, and the catalog check covers the rest
        ind = indenters[name]
        d = density_diagnostic(name, ind.diameter, ind.mass, info.mass[3], info.diameter[3], ind.kind)
        if d is not None:
            col.warn(d.code, f"{info.mass[1]} row {info.mass[2]}: {d.message}")


def build(col: Collected, indenters: dict[str, Indenter]) -> Campaign:
    """The campaign, sorted; first the duplicate warnings (:func:`warn_duplicates`), from the same sort."""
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
        )
    else:
        warn_duplicates(col)
        d = Drops(objects([]), objects([]), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int), objects([]))
    c = CriticalHeights(
        indenter=objects(r[0] for r in crit),
        critical_height=np.array([r[1] for r in crit], dtype=float),
        row=np.array([r[2] for r in crit], dtype=int),
        source=objects(r[3] for r in crit),
    )
    return Campaign(d, c, indenters)
