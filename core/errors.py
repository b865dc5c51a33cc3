"""Exceptions raised by reboundfit.

Every error a user can trigger is a :class:`ReboundError`; the CLI turns it into
a one-line message and exit code 2.
"""

from __future__ import annotations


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
