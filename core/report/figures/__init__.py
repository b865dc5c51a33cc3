"""Saving the ``rebound fit`` figures to files.

The figures are drawn by :func:`reboundfit.report.figures.draw_all`; this module also writes them.

The figures of a ``rebound fit`` report, in the manner of the paper's Figs 4-8, plus residuals.

:func:`draw_all` returns :class:`matplotlib.figure.Figure` objects (made without pyplot, so no
backend is chosen and no figure manager holds them) in the active style: the user's rcParams in the
library, the style ``--style`` names in the CLI (``house`` by default; :func:`context.use_style`).
matplotlib's global rcParams and backend stay as the user set them.  Axes are in mm where
they carry a length (the paper's units); the data behind them are SI.  Layouts are hand-set (no
tight bounding box, which costs one more full draw per file) and titles sit at a fixed height.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from reboundfit.diagnostics import InputError
from reboundfit.fitting.result import FitResult
from reboundfit.report.figures import paper, residuals
from reboundfit.report.figures.context import FigureContext, save_figure, style, tick_lines, ticks_in_view
from reboundfit.report.format import FIGURE_CAPTIONS

if TYPE_CHECKING:
    from matplotlib.figure import Figure


#: rc settings of these figures on top of the active style: a fixed title height skips the
#: automatic title placement, which measures every tick label at every draw.
FIT_RC = {"axes.titley": 1.0, "axes.titlepad": 4.0}

#: Figure name → function drawing it (a Figure, or the reason it is not drawn).
BUILDERS: dict[str, Callable[[FigureContext], Figure | str]] = {
    "fig4_rebound": paper.fig4_rebound,
    "fig5_critical_height": paper.fig5_critical_height,
    "fig6_constant_curvature": lambda c: paper.fig67_constant(c, "diameter"),
    "fig7_constant_mass": lambda c: paper.fig67_constant(c, "mass"),
    "fig8_master_curve": paper.fig8_master_curve,
    "residuals": residuals.residuals,
}
assert list(BUILDERS) == list(FIGURE_CAPTIONS)

#: The opt-in models' figures (``--bulk-loss viscoelastic``, ``--model dynamics``): drawn only when
#: named in ``only`` (see :func:`model_figure_names`), so the default report's figures do not change.
MODEL_BUILDERS: dict[str, Callable[[FigureContext], Figure | str]] = {
    "bulk_loss_talc": residuals.bulk_loss_talc,
    "dynamics_residuals": residuals.dynamics_residuals,
}


def model_figure_names(result: FitResult) -> list[str]:
    """Return the names of :data:`MODEL_BUILDERS` that ``result`` has the data for."""
    names = []
    if getattr(result, "bulk_loss", None) is not None:
        names.append("bulk_loss_talc")
    if getattr(result, "dynamics", None) is not None:
        names.append("dynamics_residuals")
    return names


def draw_all(result: FitResult, only: Sequence[str] | None = None) -> tuple[dict[str, Figure], list[str]]:
    """Draw every figure the data allow.

    Parameters
    ----------
    result
        The fit.
    only
        Names of the figures to draw (default: all of :data:`~reboundfit.report.format.FIGURE_CAPTIONS`).

    Returns
    -------
    dict, list of str
        ``{name: Figure}`` in report order, and notes on the figures not drawn and why.
    """
    ctx = FigureContext(result)
    figs: dict[str, Figure] = {}
    notes: list[str] = []
    with style(FIT_RC):
        for name in BUILDERS if only is None else only:
            fig = (BUILDERS.get(name) or MODEL_BUILDERS[name])(ctx)
            if isinstance(fig, str):
                notes.append(f"{name} not drawn: {fig}")
            else:
                ticks_in_view(fig)
                figs[name] = fig
    return figs, notes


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
