r"""Write campaign CSVs that :func:`reboundfit.campaign.read.read_campaign` reads back whole.

The same columns and number format as ``rebound simulate`` has always written (mm and g, ``%.10g``,
``0`` for a stuck drop, ``\n`` line ends), so files without odd names come out byte-identical.  A
text field is quoted (RFC 4180: ``"``, with ``""`` for a quote inside) when it holds a comma, a quote
or a line break, starts with ``#`` (else it would read as a comment line), or starts or ends with
white space; nothing else is quoted.  Names with control characters or line separators cannot be read
back and are refused by the reader (the scene loader refuses them before simulating).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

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
    _write(
        path,
        DROPS_HEADER,
        (
            (
                quote_field(table.indenter[i]),
                format_number(table.diameter[i] * 1e3),
                format_number(table.mass[i] * 1e3),
                quote_field(table.surface[i]),
                format_number(table.measured_drop_height[i] * 1e3),
                format_number(table.measured_rebound_height[i] * 1e3),
            )
            for i in range(len(table.indenter))
        ),
    )


def write_critical_csv(path: str | Path, critical: Any) -> None:
    """Write the measured critical heights of a :class:`~reboundfit.simulation.runner.CriticalTable` (mm and g).

    Parameters
    ----------
    path
        The CSV file.
    critical
        Needs ``indenter`` (str), ``diameter`` [m], ``mass`` [kg] and ``measured`` [m] lists.
    """
    _write(
        path,
        CRITICAL_HEADER,
        (
            (quote_field(name), format_number(d * 1e3), format_number(m * 1e3), format_number(hc * 1e3))
            for name, d, m, hc in zip(
                critical.indenter, critical.diameter, critical.mass, critical.measured, strict=True
            )
        ),
    )
