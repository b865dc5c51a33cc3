"""Saving the ``rebound fit`` figures to files.

The figures are drawn by :func:`reboundfit.report.figures.draw_all`; this module only writes them,
inside the same style context so that the files do not depend on the user's rcParams.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from reboundfit.errors import InputError
from reboundfit.report.figure_context import tick_lines
from reboundfit.report.figures import FIT_RC, draw_all
from reboundfit.report.plotting import save_figure, style

if TYPE_CHECKING:
    from reboundfit.jobs.fit import FitResult

#: Figure formats written by default (SVG and PDF are opt-in: they cost as much again as the PNGs).
DEFAULT_FORMATS: tuple[str, ...] = ("png",)
#: zlib level of the PNGs: 1 encodes several times faster than the default 6, files ~25 % larger.
PNG_COMPRESS_LEVEL = 1


def figure_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    """Check figure formats against what matplotlib writes; ``"png,svg"`` or ``["png", "svg"]``.

    Lower-cased, in the order given, each once.  Imports matplotlib's canvas base (not pyplot).

    Raises
    ------
    InputError
        For an empty list or a format matplotlib cannot write, naming it and the choices.
    """
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out = tuple(dict.fromkeys(str(f).strip().lower().lstrip(".") for f in items))
    if not out or "" in out:
        raise InputError(f"--figures {formats!r}: give one or more formats separated by commas, e.g. png,svg")
    from matplotlib.backend_bases import FigureCanvasBase

    supported = FigureCanvasBase.get_supported_filetypes()
    bad = [f for f in out if f not in supported]
    if bad:
        choices = ", ".join(sorted(supported))
        raise InputError(f"--figures: '{bad[0]}' is not a figure format matplotlib writes (use one of {choices})")
    return out


def write_figures(
    result: FitResult, folder: Path, formats: Sequence[str] = DEFAULT_FORMATS, only: Sequence[str] | None = None
) -> tuple[dict[str, list[Path]], list[str]]:
    """Draw and save every figure that the data allow (or those named in ``only``).

    Returns
    -------
    dict, list of str
        ``{figure name: [paths]}`` and notes on figures that were not drawn and why.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    saved: dict[str, list[Path]] = {}
    figs, notes = draw_all(result, only)
    with style(FIT_RC):
        for name, fig in figs.items():
            # Only for the files: the tick marks and grid become one artist per axis (the same pixels,
            # fewer Tick objects); figures handed to a notebook keep matplotlib's own, which ax.grid restyles.
            tick_lines(fig)
            # No tight bounding box: the layouts are hand-set, and it costs one more draw per file.
            saved[name] = save_figure(fig, folder / name, formats, tight=False, png_compress_level=PNG_COMPRESS_LEVEL)
    return saved, notes
