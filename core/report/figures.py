"""The figures of a ``rebound fit`` report, in the manner of the paper's Figs 4-8, plus residuals.

:func:`draw_all` returns :class:`matplotlib.figure.Figure` objects (made without pyplot, so no
backend is chosen and no figure manager holds them) styled inside a :func:`plotting.style`
context: matplotlib's global rcParams and backend stay as the user set them.  Axes are in mm where
they carry a length (the paper's units); the data behind them are SI.  Layouts are hand-set (no
tight bounding box, which costs one more full draw per file) and titles sit at a fixed height.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from reboundfit.report import fig_critical, fig_models, fig_rebound, fig_residuals
from reboundfit.report.captions import FIGURE_CAPTIONS
from reboundfit.report.figure_context import FigureContext, ticks_in_view
from reboundfit.report.plotting import style

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from reboundfit.jobs.fit import FitResult

#: rc settings of these figures on top of the house style: a fixed title height skips the
#: automatic title placement, which measures every tick label at every draw.
FIT_RC = {"axes.titley": 1.0, "axes.titlepad": 4.0, "figure.dpi": 200}

#: Figure name → function drawing it (a Figure, or the reason it is not drawn).
BUILDERS: dict[str, Callable[[FigureContext], Figure | str]] = {
    "fig4_rebound": fig_rebound.fig4_rebound,
    "fig5_critical_height": fig_critical.fig5_critical_height,
    "fig6_constant_curvature": lambda c: fig_rebound.fig67_constant(c, "diameter"),
    "fig7_constant_mass": lambda c: fig_rebound.fig67_constant(c, "mass"),
    "fig8_master_curve": fig_critical.fig8_master_curve,
    "residuals": fig_residuals.residuals,
}
assert list(BUILDERS) == list(FIGURE_CAPTIONS)

#: The opt-in models' figures (``--bulk-loss viscoelastic``, ``--model dynamics``): drawn only when
#: named in ``only`` (see :func:`model_figure_names`), so the default report's figures do not change.
MODEL_BUILDERS: dict[str, Callable[[FigureContext], Figure | str]] = {
    "bulk_loss_talc": fig_models.bulk_loss_talc,
    "dynamics_residuals": fig_models.dynamics_residuals,
}


def model_figure_names(result: FitResult) -> list[str]:
    """The names of :data:`MODEL_BUILDERS` that ``result`` has the data for."""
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
        Names of the figures to draw (default: all of :data:`~reboundfit.report.captions.FIGURE_CAPTIONS`).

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
