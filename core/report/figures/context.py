"""What the ``rebound fit`` figures share.

The data, colours and markers per indenter, the model curves of both analyses, and small axis helpers.  matplotlib is
imported inside the helpers.

The styles of reboundfit's figures, saving them, and the predict figure (h'/h against h, Figs 6-7).

Figures are :class:`matplotlib.figure.Figure` objects made without pyplot: no backend is selected
and the global rcParams are never written.  The library draws in the user's rcParams and style
(only :data:`TECHNICAL_RC` is added, inside :func:`style`); the CLI applies a shipped style
(``house.mplstyle``, ``paper.mplstyle``, package data) or the user's file with :func:`use_style`
around the whole job.  Each indenter has one identity, :func:`series_style`: the active cycle's
colour, a marker and a line style.  matplotlib is imported inside the functions so that importing
reboundfit stays light.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from reboundfit.equations.heights import rebound_height
from reboundfit.equations.model import indenter_critical_height, rebound_curve
from reboundfit.fitting.procedure import geometric_mean
from reboundfit.fitting.result import FitResult
from reboundfit.report.format import format_pm, indenter_order, plain_label

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from reboundfit.fitting.prediction import Prediction

#: rc settings every figure needs whatever the style: SVG ids that do not change run after run, and
#: names drawn literally (see format.plain_label) whatever the user's TeX setting.  No looks: those
#: are the user's rcParams in the library, and a shipped style (:data:`STYLES`) in the CLI.
TECHNICAL_RC: dict[str, Any] = {"svg.hashsalt": "reboundfit", "text.usetex": False}

#: The styles shipped as package data (``<name>.mplstyle`` beside this module); ``--style`` also takes
#: ``none`` (the user's rcParams, as in the library) or the path of a ``.mplstyle`` file.
STYLES: tuple[str, ...] = ("house", "paper")

#: Gutter between two columns [in] (175 mm = 2 x 85 mm + 5 mm): a double-column figure's width is
#: ``2 * figure.figsize[0] + DOUBLE_GUTTER_IN`` under a layout-managing style (see :func:`figure_size`).
DOUBLE_GUTTER_IN = 5.0 / 25.4


def style_path(name: str) -> Path:
    """Return the path of a shipped style file (``"house"`` or ``"paper"``), found with importlib.resources."""
    from importlib.resources import files

    if name not in STYLES:
        raise ValueError(f"no shipped style {name!r} (one of {', '.join(STYLES)})")
    return Path(str(files("reboundfit.report.figures").joinpath(f"{name}.mplstyle")))


def resolve_style(spec: str | Path | None) -> Path | None:
    """Return the style file ``spec`` names (``None`` for ``"none"``: the user's rcParams).

    Parameters
    ----------
    spec
        ``"house"`` or ``"paper"`` (the shipped files, :func:`style_path`), the path of a ``.mplstyle``
        file, or ``None``/``"none"``.

    Raises
    ------
    InputError
        If ``spec`` names no shipped style and no existing file.
    """
    if spec is None or str(spec) == "none":
        return None
    from reboundfit.diagnostics import InputError

    path = style_path(str(spec)) if str(spec) in STYLES else Path(spec)
    if not path.is_file():
        raise InputError(f"--style {spec}: not house, paper, none or an existing .mplstyle file")
    return path


@contextmanager
def use_style(spec: str | Path | None) -> Iterator[None]:
    """Apply a figure style (see :func:`resolve_style`) for a ``with`` block; rcParams restored after."""
    path = resolve_style(spec)
    if path is None:
        yield
        return
    import matplotlib.style

    with matplotlib.style.context(str(path)):
        yield


@contextmanager
def style(extra: Mapping[str, Any] | None = None) -> Iterator[None]:
    """Apply :data:`TECHNICAL_RC` (and ``extra``) over the user's rcParams for a ``with`` block; restored after."""
    import matplotlib

    rc: Any = {**TECHNICAL_RC, **(extra or {})}  # matplotlib types its keys as literals
    with matplotlib.rc_context(rc):
        yield


def layout_managed() -> bool:
    """Return whether the active style lays figures out itself (``figure.constrained_layout.use``, as paper does)."""
    import matplotlib

    return bool(matplotlib.rcParams["figure.constrained_layout.use"])


def figure_size(columns: int, width: float, height: float) -> tuple[float, float]:
    """Return a figure's size [in]: its hand-set ``(width, height)``, or journal columns under a managed layout.

    Under a style that lays figures out (:func:`layout_managed`, e.g. ``paper``) the width is one
    column, ``figure.figsize[0]`` (85 mm in paper), or two, ``2 * figure.figsize[0] + 5 mm`` (175 mm),
    and the height keeps the hand-set aspect ratio.
    """
    import matplotlib

    if not layout_managed():
        return (width, height)
    single = float(matplotlib.rcParams["figure.figsize"][0])
    w = single if columns == 1 else 2 * single + DOUBLE_GUTTER_IN
    return (w, w * height / width)


def adjust(fig: Figure, **margins: float) -> None:
    """Call ``fig.subplots_adjust(**margins)`` unless a layout engine places the axes (no warning then)."""
    if fig.get_layout_engine() is None:
        fig.subplots_adjust(**margins)


def legend_below(ax: Axes, *args: Any, anchor: float = -0.2, **kwargs: Any) -> Any:
    """Put a legend below ``ax``, clear of its x label: the figure's, under a managed layout, else the axes'.

    Under a managed layout (:func:`layout_managed`) a figure legend ``"outside lower left"`` gets its
    own room; with hand-set margins it hangs ``anchor`` axes heights below the axes, in the margin the
    caller left for it.  ``args`` and ``kwargs`` go to ``legend``.
    """
    if layout_managed():
        fig = ax.get_figure()
        assert fig is not None  # the axes are on a figure
        return fig.legend(*args, loc="outside lower left", **kwargs)
    return ax.legend(*args, loc="upper left", bbox_to_anchor=(-0.02, anchor), borderaxespad=0.0, **kwargs)


#: Markers and line styles of the indenters, by index (with the colour of the active cycle).
_MARKERS = "osD^v<>phP*"
_LINESTYLES: tuple[Any, ...] = (
    "-",
    "--",
    "-.",
    ":",
    (0, (5, 1)),
    (0, (3, 1, 1, 1, 1, 1)),
    (0, (1, 2)),
    (0, (8, 2, 2, 2)),
    (0, (4, 1, 1, 1)),
    (0, (2, 2, 6, 2)),
    (0, (6, 3)),
)


def series_style(index: int) -> dict[str, Any]:
    """Return the identity of series ``index``: colour of the active cycle, marker and line style.

    Markers and line styles cycle with different periods from most colour cycles, so two indenters
    never differ by colour alone (the first 11 all differ by marker and by line style).
    """
    import matplotlib

    colours = matplotlib.rcParams["axes.prop_cycle"].by_key().get("color") or ["k"]
    return {
        "color": colours[index % len(colours)],
        "marker": _MARKERS[index % len(_MARKERS)],
        "linestyle": _LINESTYLES[index % len(_LINESTYLES)],
    }


class FigureFactory:
    """Makes styled figures with a pyplot-like ``subplots``/``figure``, touching no global state."""

    @staticmethod
    def figure(**kwargs: Any) -> Figure:
        """Return a new :class:`~matplotlib.figure.Figure` (the active style, :data:`TECHNICAL_RC`)."""
        from matplotlib.figure import Figure

        with style():
            return Figure(**kwargs)

    @staticmethod
    def subplots(nrows: int = 1, ncols: int = 1, **kwargs: Any) -> tuple[Figure, Any]:
        """Return a figure and its axes like ``pyplot.subplots`` (figure keywords such as ``figsize``)."""
        from matplotlib.figure import Figure

        sub = {k: kwargs.pop(k) for k in ("sharex", "sharey", "squeeze", "subplot_kw", "gridspec_kw") if k in kwargs}
        with style():
            fig = Figure(**kwargs)
            return fig, fig.subplots(nrows, ncols, **sub)

    @staticmethod
    def close(fig: Any) -> None:
        """Nothing to do: these figures belong to no pyplot figure manager (kept for pyplot-style callers)."""


def pyplot() -> FigureFactory:
    """Return a pyplot-like factory of figures (``.subplots``, ``.figure``) that leaves the backend alone."""
    return FigureFactory()


def save_figure(
    fig: Any,
    path: str | Path,
    formats: Sequence[str] | None = None,
    *,
    tight: bool = True,
    png_compress_level: int | None = None,
) -> list[Path]:
    """Save ``fig`` to ``path`` (its suffix), or to ``path`` with each of ``formats``, in the active style.

    Metadata dates are dropped so that the same data give byte-identical SVGs.

    Parameters
    ----------
    fig
        A matplotlib figure.
    path
        Target file; with ``formats`` its suffix is replaced by each format.
    formats
        File formats such as ``("png", "svg")``.
    tight
        Crop to a tight bounding box (costs one more draw per file).
    png_compress_level
        zlib level for PNG files (``None``: matplotlib's default).
    """
    p = Path(path)
    targets = [p] if formats is None else [p.with_suffix(f".{f}") for f in formats]
    for t in targets:
        suffix = t.suffix.lower()
        meta = {"Date": None} if suffix in (".svg", ".pdf") else None
        extra = (
            {"pil_kwargs": {"compress_level": png_compress_level}}
            if suffix == ".png" and png_compress_level is not None
            else {}
        )
        with style({"savefig.bbox": "tight" if tight else "standard"}), _quiet_font_subsetting():
            fig.savefig(t, metadata=meta, **extra)
    return targets


@contextmanager
def _quiet_font_subsetting() -> Iterator[None]:
    """Silence fontTools' log lines while fonts are embedded (Type 42 PDFs of ``--style paper``).

    fontTools logs "'created' timestamp seems very low" for DejaVu's subset: nothing is wrong with the
    file, and the line would reach the user's terminal.
    """
    import logging

    log = logging.getLogger("fontTools")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def prediction_figure(predictions: Sequence[Prediction]) -> Figure:
    """Make the figure of h'/h against h (log h, Eq 22) with the α0 asymptote and each h_c (Eq 17) marked.

    The model is drawn as lines; the heights asked for are marked on them with ticks (no dots: those
    would read as data).  Thornton & Ning's e(v)² is drawn where it falls inside the y range of
    the model (0 to 1.15 α0) and said in its legend entry when it runs above it.
    """
    import numpy as np
    from matplotlib.figure import Figure

    a0 = predictions[0].params.alpha0
    top = 1.15 * a0
    with style():
        fig = Figure(figsize=figure_size(1, 5.0, 5.0))
        ax = fig.subplots()
        for i, pred in enumerate(predictions):
            ident = series_style(i)
            hc = pred.critical_height
            grid = np.geomspace(hc * (1 + 1e-9), max(pred.drop_heights.max(), 30 * hc), 400)
            ratio = rebound_curve(pred.indenter, pred.params, grid, hertz_constant=pred.hertz_constant) / grid
            label = f"{plain_label(pred.indenter.name)} ($h_c$ = {hc * 1e3:.3g} mm)"
            (line,) = ax.plot(grid * 1e3, ratio, color=ident["color"], ls=ident["linestyle"], label=label)
            c = line.get_color()
            ax.axvline(hc * 1e3, color=c, ls=":", lw=0.8)
            ax.annotate(
                "$h_c$", (hc * 1e3, 0.02), xytext=(3, 0), textcoords="offset points", fontsize="x-small", color=c
            )
            ax.plot(pred.drop_heights * 1e3, pred.rebound_heights / pred.drop_heights, "|", color=c, ms=9, mew=1.2,
                    label="prediction at the heights asked" if i == 0 else None)  # fmt: skip
            if pred.covariance is not None:
                from reboundfit.fitting.prediction import rebound_band

                lo, hi = rebound_band(pred.indenter, pred.params, pred.covariance, grid, pred.hertz_constant)
                ax.fill_between(grid * 1e3, lo / grid, hi / grid, color=c, alpha=0.2, lw=0, label="95 % band (fit)")
            # The peers' elastic criterion: h'/h = e(v)², its h_TN far off the left of the axis.
            tn = pred.thornton_ning
            e2 = tn.restitution(grid) ** 2
            lab = f"Thornton & Ning $e(v)^2$ ($h_{{TN}}$ = {tn.critical_height * 1e6:.3g} µm)"
            if np.nanmin(e2) > top:
                lo_hi = sorted({f"{np.nanmin(e2):.2f}", f"{np.nanmax(e2):.2f}"})
                lab += f": {' to '.join(lo_hi)} here, above the axis"
            ax.plot(grid * 1e3, np.where(e2 <= top, e2, np.nan), color=c, ls="-.", lw=0.8, label=lab)
        ax.axhline(a0, color="0.3", ls="--", lw=0.8, label=rf"$\alpha_0$ = {a0:.3g} (talc)")
        ax.set_xscale("log")
        log_ticks(ax.xaxis)
        ax.set_xlabel("drop height $h$ [mm]")
        ax.set_ylabel("$h'/h$")
        ax.set_ylim(0, top)  # the model's range: e(v)² would stretch it to 1
        # Below the axes: inside, the curves fill the lower left and the α0 line the top.
        legend_below(ax, fontsize="small", anchor=-0.18)
        adjust(fig, left=0.13, right=0.97, bottom=0.42, top=0.97)
    return fig


class FigureContext:
    """Data shared by the figures of one fit."""

    def __init__(self, result: FitResult) -> None:
        self.result = result
        self.camp = result.campaign
        self.proc = result.procedure
        self.joint = result.joint
        self.names = indenter_order(self.camp.indenters)
        ident = {n: series_style(i) for i, n in enumerate(self.names)}
        self.color = {n: s["color"] for n, s in ident.items()}
        self.marker = {n: s["marker"] for n, s in ident.items()}
        self.linestyle = {n: s["linestyle"] for n, s in ident.items()}
        crit = self.camp.critical
        self.hc_meas = {n: geometric_mean(crit.critical_height[crit.indenter == n]) for n in set(crit.indenter)}
        self.pset = result.joint_parameter_set()
        self.hc_fit: dict[str, float] = {}
        self.hc_fit_stderr: dict[str, float] = {}
        for n in self.names:
            row = None if self.joint is None else self.joint.indenter(n)
            hc = None if row is None else row.critical_height_fitted_m
            if hc is None and self.pset is not None:
                hc = indenter_critical_height(self.camp.indenters[n], self.pset)
            if hc is not None and math.isfinite(hc) and hc > 0:
                self.hc_fit[n] = float(hc)
                se = None if row is None else row.critical_height_fitted_stderr_m
                if se is not None and math.isfinite(se) and se >= 0:
                    self.hc_fit_stderr[n] = float(se)

    def alpha0(self) -> float | None:
        """Return the joint fit's α0, else the procedure's."""
        a = self.result.joint_parameter("alpha0")
        return a if a is not None else self.proc.alpha0.value

    def drops(self, name: str, surface: str):
        """Return the drops of one indenter on one surface."""
        d = self.camp.drops
        return d.select((d.indenter == name) & (d.surface == surface))

    def curve(self, name: str, h: np.ndarray) -> np.ndarray | None:
        """Shared-model h'(h) [m] of the joint fit."""
        hc = self.hc_fit.get(name)
        if hc is None or self.pset is None:
            return None
        return np.asarray(rebound_height(h, hc, self.pset.alpha0, self.pset.n))

    def procedure_curve(self, name: str, h: np.ndarray) -> np.ndarray | None:
        """Return the paper's procedure h'(h) [m]: Eq 22 with its α0, its n assumed and its h_c."""
        hc = self.proc.critical_heights.get(name)
        a0 = self.proc.alpha0.value
        if hc is None or a0 is None:
            return None
        return np.asarray(rebound_height(h, hc, a0, self.proc.n_assumed))

    def hc_bracket(self, name: str) -> tuple[float, float] | None:
        """``(low, high)`` [m] of h_c from the clean drops: the highest stuck and the lowest bounced drop height.

        ``None`` unless the indenter both stuck and bounced.  With noise the two can cross (a stick
        above a bounce); the interval between them is then where the transition was seen.
        """
        clean = self.drops(name, "clean")
        stuck, bounced = clean.drop_height[clean.stuck], clean.drop_height[~clean.stuck]
        if not stuck.size or not bounced.size:
            return None
        a, b = float(stuck.max()), float(bounced.min())
        return (min(a, b), max(a, b))

    def psi_band(self, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """±1 standard-error band [m] of the ψ regression line ln h_c = a + ψ ln D at diameters ``grid`` [m].

        The regression of :mod:`reboundfit.fitting.procedure` redone on the same points, for the
        covariance of slope and intercept; ``None`` with fewer than 3 points, or if it does not give
        back the procedure's ψ.
        """
        proc = self.proc
        if proc.psi.value is None or proc.psi_intercept is None:
            return None
        crit = self.camp.critical
        rows = np.isin(crit.indenter.astype(str), list(proc.psi_indenters))
        x = np.log([self.camp.indenters[n].diameter for n in crit.indenter[rows]])
        y = np.log(crit.critical_height[rows])
        if x.size < 3:
            return None
        xm = x.mean()
        sxx = float(((x - xm) ** 2).sum())
        b = float(((x - xm) * (y - y.mean())).sum() / sxx)
        a = float(y.mean() - b * xm)
        if not math.isclose(b, proc.psi.value, rel_tol=1e-9, abs_tol=1e-12):
            return None
        s2 = float(((y - a - b * x) ** 2).sum() / (x.size - 2))
        lx = np.log(grid)
        se = np.sqrt(s2 * (1.0 / x.size + (lx - xm) ** 2 / sxx))
        mid = a + b * lx
        return np.exp(mid - se), np.exp(mid + se)

    def label(self, name: str) -> str:
        """Legend label of an indenter, its name shown literally."""
        ind = self.camp.indenters[name]
        return f"{plain_label(name)} (D {ind.diameter * 1e3:.3g} mm, M {ind.mass * 1e3:.3g} g)"


def pm(value: float | None, stderr: float | None) -> str:
    """``value ± stderr`` for a label."""
    return format_pm(value, stderr)


def single(ctx: FigureContext, figsize=(4.8, 3.5), right: float = 0.97, columns: int = 1) -> tuple[Figure, Axes]:
    """Return a figure with one axes: fixed margins, or the style's layout and column width (:func:`figure_size`)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figure_size(columns, *figsize))
    ax = fig.subplots()
    adjust(fig, left=0.13, right=right, bottom=0.135, top=0.92)
    return fig, ax


def log_ticks(axis, subs=(1.0, 2.0, 5.0)) -> None:
    """Log axis with plain-number labels at 1, 2, 5 × 10^k (or ``subs``)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(subs=subs, numticks=15))
    axis.set_major_formatter(FuncFormatter(lambda x, _p: f"{x:g}"))
    axis.set_minor_locator(LogLocator(subs=[float(k) for k in range(2, 10)], numticks=15))
    axis.set_minor_formatter(NullFormatter())


def proxy(**kw: Any) -> Any:
    """Return a legend handle that draws nothing on the axes."""
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def ticks_in_view(fig: Figure) -> None:
    """Make every axis of ``fig`` build Tick objects only for the ticks inside its view limits.

    matplotlib's locators also return ticks beyond the limits (a LogLocator one decade further on
    each side), and the axis builds a Tick (two lines, two labels, a grid line) for each before it
    drops those outside: on the report's log axes, most of the minor ticks.  The ticks drawn are the
    same.  Call once the axes' scales and locators are set.
    """
    from matplotlib.ticker import FixedLocator, NullLocator

    in_view = _in_view_class()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for which in (axis.major, axis.minor):
                if not isinstance(which.locator, (in_view, NullLocator, FixedLocator)):
                    which.locator = in_view(which.locator)


def tick_lines(fig: Figure) -> None:
    """Draw the tick marks and grid lines of every axis of ``fig`` as one line per axis and kind.

    matplotlib draws each tick as a Tick: a mark, a grid line, a label and their hidden twins on the
    other side, each a separate artist with its own transforms and graphics context.  Here the
    marks of an axis' major ticks are drawn as the markers of one :class:`~matplotlib.lines.Line2D`
    (the Tick's own marker, size, width and colour), its grid lines as one line of separate
    segments (the Tick's grid line style), at the locations matplotlib would draw; the Ticks keep
    only their labels, which place the axis label as before.  An unlabelled minor tick shows only
    its mark, so minor Ticks are not built at all (~80 Python objects each; ~80 of them on the
    report's log axes) and their marks are drawn the same way.  Axes whose ticks also have a mark
    or label on the other side keep matplotlib's Ticks.  Call after :func:`ticks_in_view`.
    """
    from matplotlib.ticker import NullFormatter, NullLocator

    lines = _tick_lines_class()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            major = axis.majorTicks[0]
            if not isinstance(axis.get_major_locator(), NullLocator) and not (
                major.tick2line.get_visible() or major.label2.get_visible()
            ):
                ax.add_artist(lines(axis, major, None))
                axis.set_tick_params(which="major", tick1On=False, gridOn=False)
            minor = axis.minorTicks[0]
            if (
                not isinstance(axis.get_minor_locator(), NullLocator)
                and isinstance(axis.get_minor_formatter(), NullFormatter)
                and not (minor.tick2line.get_visible() or minor.label2.get_visible())
            ):
                ax.add_artist(lines(axis, minor, axis.get_minor_locator()))
                axis.set_minor_locator(NullLocator())


@functools.cache
def _tick_lines_class() -> type:
    """Return the artist of :func:`tick_lines` (made on first use: matplotlib loads lazily)."""
    from matplotlib.artist import Artist
    from matplotlib.lines import Line2D

    class TickLines(Artist):
        """The tick marks and grid lines of one axis (major ticks, or minor with ``locator``)."""

        def __init__(self, axis: Any, proto: Any, locator: Any) -> None:
            super().__init__()
            self.target = axis
            self.locator = locator  # None: the axis' major locator, read at draw time
            self.is_x = axis.axis_name == "x"
            ax = axis.axes
            self.marks = None
            if proto.tick1line.get_visible():
                self.marks = Line2D([], [])
                self.marks.update_from(proto.tick1line)
                self.marks.set_transform(
                    ax.get_xaxis_transform("tick1") if self.is_x else ax.get_yaxis_transform("tick1")
                )
            self.grid = None
            if proto.gridline.get_visible():
                self.grid = Line2D([], [])
                self.grid.update_from(proto.gridline)
                self.grid.set_transform(ax.get_xaxis_transform("grid") if self.is_x else ax.get_yaxis_transform("grid"))
                self.grid.set_clip_path(ax.patch)
            # Drawn just before the axes' own axis artists (same zorder, added earlier): the marks lie
            # outside the axes clear of the labels, and the x grid lines go down before the y ones.
            self.set_zorder(axis.get_zorder())
            self.set_clip_on(False)

        def locations(self) -> np.ndarray:
            """Return the tick locations matplotlib would draw: in view, no minor one on a major tick."""
            axis = self.target
            locs = np.asarray((self.locator or axis.get_major_locator())(), dtype=float)
            if locs.size == 0:
                return locs
            tr = axis.get_transform()
            lo, hi = sorted(tr.transform(np.asarray(axis.get_view_interval(), dtype=float)))
            t = tr.transform(locs)
            if self.locator is not None and axis.remove_overlapping_locs:
                major = tr.transform(np.asarray(axis.get_major_locator()(), dtype=float))
                if major.size:
                    on_major = np.isclose(t[:, None], major[None, :], atol=(hi - lo) * 1e-5, rtol=0).any(axis=1)
                    locs, t = locs[~on_major], t[~on_major]
            tol = (hi - lo) * 1e-10  # matplotlib's test of a tick inside the view
            return locs[(t >= lo - tol) & (t <= hi + tol)]

        def draw(self, renderer: Any) -> None:
            axis = self.target
            if not self.get_visible() or not axis.get_visible() or not axis.axes.axison:
                return
            locs = self.locations()
            fig = self.get_figure(root=False)
            assert fig is not None  # drawn, so on a figure
            if self.grid is not None:
                # One line of segments [loc, loc] x [0, 1], split by NaN: the grid lines of the Ticks
                seg = np.repeat(locs, 3)
                seg[2::3] = np.nan
                across = np.tile([0.0, 1.0, np.nan], locs.size)
                self.grid.set_data((seg, across) if self.is_x else (across, seg))
                self.grid.set_figure(fig)
                self.grid.draw(renderer)
            if self.marks is not None:
                zeros = np.zeros_like(locs)
                self.marks.set_data((locs, zeros) if self.is_x else (zeros, locs))
                self.marks.set_figure(fig)
                self.marks.draw(renderer)
            self.stale = False

    return TickLines


@functools.cache
def _in_view_class() -> type:
    """Return the locator wrapper of :func:`ticks_in_view` (a class made on first use: matplotlib loads lazily)."""
    from matplotlib.ticker import Locator

    class InView(Locator):
        """The ticks of ``base`` inside the view limits (with a margin wider than matplotlib's own test)."""

        def __init__(self, base: Locator) -> None:
            self.base = base
            self.axis = base.axis

        def set_axis(self, axis: Any) -> None:
            self.axis = axis
            self.base.set_axis(axis)

        def tick_values(self, vmin: float, vmax: float) -> Any:
            return self.base.tick_values(vmin, vmax)

        def view_limits(self, vmin: float, vmax: float) -> Any:
            return self.base.view_limits(vmin, vmax)

        def nonsingular(self, v0: float, v1: float) -> Any:
            return self.base.nonsingular(v0, v1)

        def __call__(self) -> Any:
            locs = np.asarray(self.base())
            if self.axis is None or locs.size == 0:
                return locs
            tr = cast(Any, self.axis).get_transform()  # an Axis here, never a dummy one
            lo, hi = sorted(tr.transform(np.asarray(self.axis.get_view_interval(), dtype=float)))
            tol = 1e-6 * (hi - lo)  # matplotlib draws a tick within 1e-10 of the span: keep every one of those
            with np.errstate(invalid="ignore", divide="ignore"):
                t = tr.transform(locs.astype(float))
            return locs[(t >= lo - tol) & (t <= hi + tol)]

    return InView
