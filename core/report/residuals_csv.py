"""``residuals.csv``: the joint fit's residual of every observation, one row each (SI).

Columns (:data:`RESIDUAL_COLUMNS`): ``block`` (``talc``, ``clean``, ``stuck`` or ``critical``),
``indenter``, ``source`` (the input file) and ``row`` (its 1-based data row), ``drop_height_m``
(h [m]; empty for a critical height), ``value_m`` (data − model [m]; for ``stuck`` rows h − h_c) and
``normalized`` (the residual over its σ; for ``stuck`` rows the censoring residual
sqrt(−2 ln Φ) ≥ 0).  An empty cell is a value that is not defined or not finite.  Floats are
written with ``repr`` (they read back exactly).  This replaces the per-observation list that
``report.json`` used to hold: at 10^5–10^6 drops that list was tens of megabytes of indented JSON.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from reboundfit.analysis.joint_result import JointFit

#: The file's name in a report folder.
RESIDUALS_FILE = "residuals.csv"
#: Its columns, in order.
RESIDUAL_COLUMNS: tuple[str, ...] = ("block", "indenter", "source", "row", "drop_height_m", "value_m", "normalized")


#: Rows formatted at a time: bounds the memory of the text (one str per cell) on big campaigns.
_CHUNK = 50_000


def write_residuals(joint: JointFit, path: str | Path) -> int:
    """Write ``joint.residuals`` to ``path`` as CSV; return the number of rows.

    The text is what ``csv.writer`` writes for the rows of :class:`~reboundfit.analysis.joint_result.Residual`
    (``repr`` of floats, ``None`` as an empty cell, names quoted when they need it), made a column
    at a time: per-row writing was most of the time of writing a big campaign's report.
    """
    res = joint.residuals
    with open(path, "w", encoding="utf-8", newline="") as f:
        csv.writer(f, lineterminator="\n").writerow(RESIDUAL_COLUMNS)
        for start in range(0, len(res), _CHUNK):
            k = slice(start, start + _CHUNK)
            cells = (
                _text_cells(res.block[k]),
                _text_cells(res.indenter[k]),
                _text_cells(res.source[k]),
                map(str, res.row[k].tolist()),
                _float_cells(res.drop_height_m[k], repeats=True),
                _float_cells(res.value_m[k]),
                _float_cells(res.normalized[k]),
            )
            f.write("\n".join(map(",".join, zip(*cells, strict=True))) + "\n")
    return len(res)


def _text_cells(values: np.ndarray) -> list[str]:
    """A column of str as ``csv.writer`` writes each cell (quoted if it holds a delimiter, quote or line break)."""
    cells = values.tolist()
    written = {x: _csv_cell(x) for x in set(cells)}  # a few distinct names and files
    if all(w == x for x, w in written.items()):
        return cells
    return [written[x] for x in cells]


def _csv_cell(x: str) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([x, ""])  # a second, empty cell: a lone "" would be quoted
    return buf.getvalue()[: -len(",\n")]


def _float_cells(x: np.ndarray, *, repeats: bool = False) -> list[str]:
    """``repr`` of each float, ``""`` where not finite; ``repeats``: format each distinct value once
    (drop heights repeat down a campaign)."""
    if repeats and x.size:
        distinct, at = np.unique(x.view(np.int64), return_inverse=True)  # bit patterns: 0.0 and -0.0 differ
        if 4 * distinct.size < x.size:
            return np.array(_float_cells(distinct.view(np.float64)), dtype=object)[at].tolist()
    cells = list(map(repr, x.tolist()))
    for j in np.flatnonzero(~np.isfinite(x)).tolist():
        cells[j] = ""
    return cells


def residuals_pointer(joint: JointFit) -> dict[str, object]:
    """What ``report.json`` says in place of the residual list: the file, its row count and columns."""
    return {"file": RESIDUALS_FILE, "rows": len(joint.residuals), "columns": list(RESIDUAL_COLUMNS)}
