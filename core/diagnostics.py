"""What goes wrong: the exceptions reboundfit raises and the warnings it gives, as data.

Every error a user can trigger is a :class:`ReboundError`; the CLI turns it into
a one-line message and exit code 2.

Warnings as data: a code a pipeline can test and a message a person can read.

Every warning reboundfit gives about a run (reader, procedure, joint fit, report) is a :class:`Diagnostic`.
``report.json`` lists them as ``{"code": ..., "message": ...}`` objects, ``report.md`` and stderr show the
messages, and a :class:`DiagnosticLog` keeps each one once, whichever stage noticed it first.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

#: The codes, with what each means. A new code is added here first, so the table stays the single list.
CODES: dict[str, str] = {
    "unit_suspect": "a column's or flag's values are implausible for its unit (another unit meant?)",
    "duplicate_rows": "identical rows in the input, kept as independent repeats",
    "indenters_suspect": "more indenters than half the drops: is the indenter column a per-drop ID?",
    "input_note": "something in the input was read in a way the user should know (skipped, reordered, merged)",
    "procedure_note": "a step of the paper's procedure could not be done or was done with a caveat",
    "procedure_n_mismatch": "n from ψ or β contradicts the n the procedure assumed (t test on its dof, p < 0.001)",
    "alpha0_conflict": "two estimates of α0 (talc, joint fit, master-curve intercept) disagree by more than 3σ",
    "model_inadequate": "the closed-form model does not describe the data (the test is named)",
    "no_adhesion": "the clean bounces show no evidence of adhesion: h_c = 0 is not rejected (boundary LR test)",
    "outlier": "a rebound lies further from the model than a correct-model campaign of this size allows (rows named)",
    "alpha0_rate_dependent": "the talc resilience h'/h trends with impact speed (alpha0 ∝ v^m, m ≠ 0)",
    "alpha0_inconsistent": "the talc alpha0 differs between indenters more than their scatter allows",
    "stuck_and_bounced": "clean drops of one indenter at one height both stuck and bounced (file and rows named)",
    "underdetermined": "the data cannot identify a parameter; it is reported as null",
    "at_bound": "a fitted value sits at a bound",
    "fit_failed": "the joint fit did not converge or could not run",
    "fit_note": "a caveat of the joint fit (interval, covariance, variant)",
    "figure_note": "a figure could not be drawn or was drawn with a caveat",
    "track_scale_suspect": "a video track's flights give a g more than 5 % (and 3σ) from 9.80665 with the scale given",
    "track_flights_inconsistent": "a video track's flights curve differently (χ² p < 0.001): drag, perspective, timing",
    "temperature_inconsistent": "one temperature of a series disagrees with the WLF shift of the others (named)",
    "track_note": "a video track was read with a caveat (a bounce cut, an apex extrapolated)",
}


@dataclass(frozen=True)
class Diagnostic:
    """One warning.

    Parameters
    ----------
    code
        One of :data:`CODES`.
    message
        One readable sentence; names the file, row, column, flag or parameter concerned.
    """

    code: str
    message: str

    def __post_init__(self) -> None:
        if self.code not in CODES:
            raise ValueError(f"unknown diagnostic code {self.code!r}; add it to reboundfit.diagnostics.CODES")

    def to_dict(self) -> dict[str, str]:
        """Return the ``report.json`` form, ``{"code", "message"}``."""
        return {"code": self.code, "message": self.message}

    def __str__(self) -> str:
        return self.message


@dataclass
class DiagnosticLog:
    """An ordered collection of diagnostics in which each (code, message) appears once."""

    items: list[Diagnostic] = field(default_factory=list)

    def add(self, code: str, message: str) -> Diagnostic:
        """Record a warning unless the same one is already there; return it."""
        d = Diagnostic(code, message)
        if d not in self.items:
            self.items.append(d)
        return d

    def extend(self, diagnostics: Iterable[Diagnostic]) -> None:
        """Add several, keeping the first of any repeats."""
        for d in diagnostics:
            if d not in self.items:
                self.items.append(d)

    def codes(self) -> list[str]:
        """Return the codes, in order (repeats of a code with other messages included)."""
        return [d.code for d in self.items]

    def to_list(self) -> list[dict[str, str]]:
        """Return the ``report.json`` form."""
        return [d.to_dict() for d in self.items]

    def __iter__(self) -> Iterator[Diagnostic]:
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)


class ReboundError(ValueError):
    """Base class of every user-facing reboundfit error."""


class DomainError(ReboundError):
    """A parameter is outside its physical domain.

    Parameters
    ----------
    parameter
        Name of the offending parameter, as in the parameter table.
    message
        What is wrong with it.
    """

    def __init__(self, parameter: str, message: str) -> None:
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}")


class InputError(ReboundError):
    """A problem in an input file, located by file, row and column.

    Parameters
    ----------
    message
        What is wrong.
    file
        Path of the file, as the user gave it.
    row
        1-based data row (the header is row 0 / not counted), or ``None``.
    column
        Column name, or ``None``.
    """

    def __init__(
        self,
        message: str,
        file: str | None = None,
        row: int | None = None,
        column: str | None = None,
    ) -> None:
        self.file = file
        self.row = row
        self.column = column
        where = []
        if file is not None:
            where.append(str(file))
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column '{column}'")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
