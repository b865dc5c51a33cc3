"""The report figures' tick locators build ticks only inside the view limits, and draw the same ticks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator, MaxNLocator, NullLocator

from reboundfit.report.figures.context import log_ticks, tick_lines, ticks_in_view, use_style

ROOT = Path(__file__).resolve().parents[1]


def _drawn(axis, which: str) -> list[float]:
    """Locations of the ticks matplotlib draws on ``axis`` (major or minor)."""
    lo, hi = sorted(axis.get_view_interval())
    locs = axis.get_majorticklocs() if which == "major" else axis.get_minorticklocs()
    return [float(x) for x in locs if lo * (1 - 1e-9) <= x <= hi * (1 + 1e-9)]


@pytest.mark.parametrize("log", [True, False])
def test_in_view_locators_keep_every_drawn_tick(log: bool) -> None:
    fig = Figure()
    ax = fig.subplots()
    ax.plot([3.0, 170.0], [0.2, 7.0])
    if log:
        ax.set_xscale("log")
        log_ticks(ax.xaxis)
    else:
        ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.set_xlim(3.0, 170.0)
    before = {w: _drawn(ax.xaxis, w) for w in ("major", "minor")}
    raw = {"major": len(ax.xaxis.get_majorticklocs()), "minor": len(ax.xaxis.get_minorticklocs())}
    ticks_in_view(fig)
    after = {w: _drawn(ax.xaxis, w) for w in ("major", "minor")}
    assert after == before
    assert len(ax.xaxis.get_majorticklocs()) == len(before["major"])  # nothing outside is built
    if log:
        assert len(ax.xaxis.get_minorticklocs()) == len(before["minor"]) < raw["minor"]
        assert isinstance(ax.xaxis.get_major_locator().base, LogLocator)
    ticks_in_view(fig)  # idempotent: no wrapper around a wrapper
    assert not hasattr(ax.xaxis.get_major_locator().base, "base")
    # The view can change after the wrap: the ticks follow it.
    ax.set_xlim(1.0, 1000.0)
    assert min(ax.xaxis.get_majorticklocs()) >= 1.0 and max(ax.xaxis.get_majorticklocs()) <= 1000.0
    assert np.isclose(max(ax.xaxis.get_majorticklocs()), 1000.0)


def _log_figure(with_lines: bool) -> Figure:
    fig = Figure(figsize=(3.0, 2.0), dpi=100)
    ax = fig.subplots()
    ax.plot([3.0, 170.0], [0.2, 7.0])
    ax.set_xscale("log")
    ax.set_yscale("log")
    log_ticks(ax.xaxis)
    log_ticks(ax.yaxis, subs=(1.0, 1.5, 2.0, 3.0, 5.0, 7.0))
    ax.set_xlim(3.0, 170.0)
    ticks_in_view(fig)
    if with_lines:
        tick_lines(fig)
    return fig


@pytest.mark.parametrize("log", [True, False])
def test_tick_lines_draw_the_same_pixels_with_fewer_ticks(log: bool) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    pixels = {}
    with use_style("house"):  # the house style: grid lines on, at alpha 0.3 (drawn twice they would show)
        for with_lines in (False, True):
            if log:
                fig = _log_figure(with_lines)
            else:
                fig = Figure(figsize=(3.0, 2.0), dpi=100)
                ax = fig.subplots()
                ax.plot([-1.0, 170.0], [0.2, 7.0])
                ax.xaxis.set_major_locator(MaxNLocator(4))
                ticks_in_view(fig)
                if with_lines:
                    tick_lines(fig)
            canvas = FigureCanvasAgg(fig)
            canvas.draw()
            pixels[with_lines] = np.asarray(canvas.buffer_rgba()).copy()
            axes = (fig.axes[0].xaxis, fig.axes[0].yaxis)
            n_minor = sum(len(a.minorTicks) for a in axes)
            if log:
                # matplotlib builds one minor Tick per axis up front; without the lines, one per mark
                assert (n_minor == 2) if with_lines else (n_minor > 10)
            marks = [t.tick1line.get_visible() or t.gridline.get_visible() for a in axes for t in a.majorTicks]
            assert not any(marks) if with_lines else all(marks)
    assert np.array_equal(pixels[False], pixels[True])


def test_tick_lines_leave_labelled_minor_ticks_alone() -> None:
    fig = Figure()
    ax = fig.subplots()
    ax.plot([3.0, 170.0], [0.2, 7.0])
    ax.set_xscale("log")  # matplotlib's log formatter labels some minor ticks
    tick_lines(fig)
    assert not isinstance(ax.xaxis.get_minor_locator(), NullLocator)
    assert ax.xaxis.minorTicks[0].tick1line.get_visible()


def test_notebook_figures_keep_matplotlib_ticks_so_ax_grid_restyles_them() -> None:
    # tick_lines is applied to the files only: a figure from FitResult.figures() answers ax.grid as usual.
    from reboundfit.run.fit import run_fit

    sample = sorted(str(p) for p in (ROOT / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))
    with use_style("house"):  # grid lines on (the library itself draws in the user's rcParams)
        figs = run_fit(sample, None, plots=False).figures()
    ax = figs["fig5_critical_height"].axes[0]
    assert not ax.artists and ax.xaxis.majorTicks[0].gridline.get_visible()
    ax.grid(False)
    assert not ax.xaxis.majorTicks[0].gridline.get_visible()
