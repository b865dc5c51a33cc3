"""The CSV reader's in-memory collection: columns found, indenters seen, drops and critical rows read.

Shared by the row reader (:mod:`reboundfit.campaign.csv_io`), its column-wise fast path
(:mod:`~reboundfit.campaign.csv_fast`) and the assembly into a campaign (:mod:`~reboundfit.campaign.csv_assemble`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from reboundfit.diagnostics import Diagnostic


@dataclass(frozen=True)
class Column:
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

    def __len__(self) -> int:
        return len(self.drop_height)


def coded(values: Sequence[str]) -> tuple[list[str], np.ndarray]:
    """(labels, code) of a sequence of str, the labels in order of first appearance."""
    index: dict[str, int] = {}
    code = np.fromiter((index.setdefault(x, len(index)) for x in values), dtype=np.intp, count=len(values))
    return list(index), code


@dataclass
class Collected:
    drops: list[DropBlock] = field(default_factory=list)
    critical: list[tuple[str, float, int, str]] = field(default_factory=list)
    indenters: dict[str, IndenterInfo] = field(default_factory=dict)
    warnings: list[Diagnostic] = field(default_factory=list)
    #: Drop-height column values [m] by (file, header), for the unit check.
    heights: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)

    def warn(self, code: str, message: str) -> None:
        d = Diagnostic(code, message)
        if d not in self.warnings:
            self.warnings.append(d)


@dataclass(frozen=True)
class CsvText:
    """CSV text already in memory (a DataFrame, see :mod:`reboundfit.campaign.frames`), named for messages."""

    name: str
    text: str


def objects(items: Iterable[str]) -> np.ndarray:
    values = list(items)
    arr = np.empty(len(values), dtype=object)
    arr[:] = values
    return arr
