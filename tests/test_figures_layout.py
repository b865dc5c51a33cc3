"""The figures a journal takes (issue 21 items 2-3): no text on text, no legend on data, series that
differ by more than colour, under the house and the paper style; the user's style wins in the library;
the paper style embeds its fonts; the shipped styles are found as package data."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.container import ErrorbarContainer
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.text import Text

import reboundfit
from reboundfit.report.figures.context import STYLES, prediction_figure, save_figure, style_path, use_style
from reboundfit.report.figures.simulation import timeseries_figure

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"


@pytest.fixture(scope="module")
def result():
    return reboundfit.fit(pd.read_csv(SAMPLE / "drops.csv"), pd.read_csv(SAMPLE / "critical_heights.csv"))


@pytest.fixture(scope="module")
def prediction(result):
    return reboundfit.predict(ball=3, params=result)


@pytest.fixture(scope="module")
def series():
    from reboundfit.simulation.contact import TimeSeries

    t = np.linspace(0.0, 2e-3, 200)
    d = 1e-5 * np.sin(np.pi * t / t[-1])
    cols = {"time_s": t, "penetration_m": d, "contact_radius_m": 3 * d, "force_N": 50 * d / d.max()}
    cols |= {"kinetic_J": 1e-6 * np.cos(np.pi * t / t[-1]) ** 2, "elastic_J": 1e-6 * np.sin(np.pi * t / t[-1]) ** 2}
    phases = [("approach", 0.0), ("loading", 4e-4), ("unloading", 1e-3)]
    phase = ["approach" if x < 4e-4 else "loading" if x < 1e-3 else "unloading" for x in t]
    return TimeSeries(columns=cols, phases=phases, phase=phase)


@pytest.fixture(scope="module")
def plan():
    from reboundfit.catalog import CATALOG
    from reboundfit.fitting.likelihood import ErrorModel
    from reboundfit.params import PAPER
    from reboundfit.plan import PlanRequest, plan_campaign

    balls = tuple(CATALOG[n] for n in ("ball1", "ball3", "ball5"))
    return plan_campaign(PlanRequest(PAPER, balls, 24, 0.01, 1.0, ErrorModel(rebound_abs=1e-3, rebound_rel=0.03)))


def bench_figure():
    """The bench's error-against-time figure on made-up rows (three methods, seven tolerances, two heights)."""
    from types import SimpleNamespace

    from reboundfit.run.bench import HEIGHT_FACTORS, error_time_figure

    rows = [
        {"height": lab, "method": m, "model": "dynamics", "rtol": rtol, "time_per_drop_s": 1e-3 * (1 + i) / rtol**0.1,
         "rel_error": rtol * (3 + i) * (1 + j)}
        for j, (lab, _f) in enumerate(HEIGHT_FACTORS)
        for i, m in enumerate(("DOP853", "RK45", "Radau"))
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
    ]  # fmt: skip
    rows += [{"height": lab, "method": "-", "model": "closed form", "rtol": None, "time_per_drop_s": 2e-6,
              "rel_error": 1e-3} for lab, _f in HEIGHT_FACTORS]  # fmt: skip
    return error_time_figure(SimpleNamespace(indenter="ball3", critical_height=0.084), rows)


def figures(result, prediction, series, plan=None) -> dict:
    """Every library figure, drawn in the active style (and the plan's and bench's figures, given a plan)."""
    from reboundfit.plan.sheet import figure as plan_figure

    return {
        **result.figures(),
        "predict": prediction_figure([prediction]),
        "timeseries": timeseries_figure(series, "one drop"),
        **({} if plan is None else {"plan": plan_figure(plan), "bench": bench_figure()}),
    }


def texts(fig) -> list[tuple[str, object]]:
    """(group, Text or Legend) of everything written on ``fig``; a legend counts as one box, tick labels
    of one axis as one group (matplotlib spaces those itself)."""
    out: list[tuple[str, object]] = []
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        for t in (ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label, *ax.texts):
            out.append((f"ax{i}:{id(t)}", t))
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            lo, hi = sorted(axis.get_view_interval())
            ticks = [*axis.get_major_ticks(), *axis.get_minor_ticks()]
            drawn = [t for t in ticks if lo - 1e-9 * (hi - lo) <= t.get_loc() <= hi + 1e-9 * (hi - lo)]
            out += [(f"ax{i}:{name}ticks", lab) for t in drawn for lab in (t.label1, t.label2)]
        out += [(f"ax{i}:offset", axis.get_offset_text()) for axis in (ax.xaxis, ax.yaxis)]
        if ax.get_legend() is not None:
            out.append((f"ax{i}:legend", ax.get_legend()))
        out += [(f"ax{i}:legend{j}", a) for j, a in enumerate(ax.artists) if isinstance(a, Legend)]
    out += [(f"fig:{id(t)}", t) for t in fig.texts]
    out += [(f"fig:legend{j}", lg) for j, lg in enumerate(fig.legends)]
    return [(g, a) for g, a in out if a.get_visible() and (not isinstance(a, Text) or a.get_text().strip())]


def data_points(ax) -> np.ndarray:
    """Display coordinates of the data markers of ``ax`` inside its view (lines with markers, scatters)."""
    pts = []
    for line in ax.get_lines():
        if line.get_marker() in ("None", None, "", " ") or not line.get_visible():
            continue
        xy = np.column_stack([np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)])
        pts.append(xy)
    for coll in ax.collections:
        off = np.asarray(coll.get_offsets(), float)
        if off.ndim == 2 and off.shape[0] and coll.get_offset_transform() is ax.transData:
            pts.append(off)
    if not pts:
        return np.empty((0, 2))
    xy = np.concatenate(pts)
    xy = xy[np.isfinite(xy).all(axis=1)]
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    xy = xy[(xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)]
    return ax.transData.transform(xy) if xy.size else np.empty((0, 2))


def collisions(fig) -> list[str]:
    """Pairs of overlapping texts and legends, and legends over data points, of a drawn figure."""
    fig.draw_without_rendering()
    r = fig.canvas.get_renderer()
    boxes = [(g, a, a.get_window_extent(r)) for g, a in texts(fig)]
    bad = []
    for (g1, a1, b1), (g2, a2, b2) in itertools.combinations(boxes, 2):
        if g1 == g2 and g1.endswith("ticks"):
            continue
        ov_w = min(b1.x1, b2.x1) - max(b1.x0, b2.x0)
        ov_h = min(b1.y1, b2.y1) - max(b1.y0, b2.y0)
        if ov_w > 1.0 and ov_h > 1.0:
            bad.append(f"{_name(a1)!r} overlaps {_name(a2)!r}")
    for _g, a, b in boxes:
        if isinstance(a, Legend):
            for ax in fig.axes:
                xy = data_points(ax)
                inside = (xy[:, 0] > b.x0 + 1) & (xy[:, 0] < b.x1 - 1) & (xy[:, 1] > b.y0 + 1) & (xy[:, 1] < b.y1 - 1)
                if inside.any():
                    bad.append(f"legend {_name(a)!r} covers {int(inside.sum())} data point(s)")
    return bad


def _name(a) -> str:
    if isinstance(a, Legend):
        return "legend: " + ", ".join(t.get_text() for t in a.get_texts())[:60]
    return a.get_text()[:60]


def _key(handle) -> tuple | None:
    """What tells a legend entry apart besides colour: marker, open or filled, dash pattern; None if blank."""
    if isinstance(handle, ErrorbarContainer):
        return ("errorbar", *(_key(handle.lines[0]) or ()))
    if not isinstance(handle, Line2D):
        return (type(handle).__name__,)
    marker = handle.get_marker()
    marker = None if marker in ("None", None, "", " ") else marker
    dashes = None if handle.get_linestyle() in ("None", "", " ") else handle._unscaled_dash_pattern
    if marker is None and dashes is None:
        return None
    fill = to_rgba(handle.get_markerfacecolor())
    open_ = marker is not None and (fill[3] == 0 or fill[:3] == (1.0, 1.0, 1.0))
    return (str(marker), open_, repr(dashes))


def same_but_colour(fig) -> list[str]:
    """Pairs of entries of one legend that differ only by colour."""
    bad = []
    legends = [ax.get_legend() for ax in fig.axes] + [a for ax in fig.axes for a in ax.artists] + list(fig.legends)
    for lg in (x for x in legends if isinstance(x, Legend)):
        entries = [(t.get_text(), _key(h)) for t, h in zip(lg.get_texts(), lg.legend_handles, strict=True)]
        entries = [(t, k) for t, k in entries if k is not None]
        bad += [f"{t1!r} ~ {t2!r}" for (t1, k1), (t2, k2) in itertools.combinations(entries, 2) if k1 == k2]
    return bad


@pytest.mark.parametrize("style", STYLES)
def test_no_text_collides_no_legend_covers_data_series_differ_by_more_than_colour(
    style, result, prediction, series, plan
):
    with use_style(style):
        figs = figures(result, prediction, series, plan)
    problems = {}
    for name, fig in figs.items():
        FigureCanvasAgg(fig)
        found = collisions(fig) + same_but_colour(fig)
        if found:
            problems[name] = found
    assert problems == {}


def test_collision_check_finds_a_legend_on_data_and_labels_on_labels():
    """The checks can fail: a legend over the points, two texts in one place, two entries told by colour only."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], "o", color="C0", label="a")
    ax.plot([0, 1], [1, 0], "o", color="C1", label="b")
    ax.text(0.5, 0.5, "here", transform=ax.transAxes)
    ax.text(0.5, 0.5, "there", transform=ax.transAxes)
    ax.legend(loc="center", bbox_to_anchor=(0.02, 0.02, 0.1, 0.1), bbox_transform=ax.transAxes)
    found = collisions(fig)
    assert any("overlaps" in f for f in found) and any("covers" in f for f in found)
    assert same_but_colour(fig) == ["'a' ~ 'b'"]


def _sizes(figs: dict) -> dict[tuple[str, int, str], float]:
    """Font size of every axis label and title, by figure, axes and kind."""
    out = {}
    for name, fig in figs.items():
        for i, ax in enumerate(fig.axes):
            for kind, t in (("x", ax.xaxis.label), ("y", ax.yaxis.label), ("title", ax.title)):
                if t.get_text():
                    out[(name, i, kind)] = t.get_fontsize()
            lg = ax.get_legend()
            if lg is not None:
                out[(name, i, "legend")] = lg.get_texts()[0].get_fontsize()
    return out


def _colours(fig) -> set[tuple[float, float, float]]:
    """The colours (not greys) of the lines, markers and collections of ``fig``."""
    colours = set()
    for ax in fig.axes:
        for line in ax.get_lines():
            colours |= {to_rgba(line.get_color()), to_rgba(line.get_markerfacecolor())}
        for coll in ax.collections:
            colours |= {tuple(c) for c in coll.get_facecolors()}
    return {c[:3] for c in colours if c[3] > 0 and not (c[0] == c[1] == c[2])}


def test_the_users_font_size_and_style_reach_every_library_figure(result, prediction, series):
    import matplotlib.style

    cycle = [to_rgba(c) for c in matplotlib.style.library["tableau-colorblind10"]["axes.prop_cycle"].by_key()["color"]]
    with matplotlib.rc_context({"font.size": 13.0}), matplotlib.style.context("tableau-colorblind10"):
        figs = figures(result, prediction, series)
        used = {name: _colours(fig) for name, fig in figs.items()}  # "C0" resolves in the active cycle
    sizes = _sizes(figs)
    assert len(sizes) > 30
    # Every label, title and legend is a named size relative to the user's font.size: none is fixed in
    # points (an absolute 7 or 7.5 pt would be 0.538 or 0.577 of 13 pt).
    scale = {round(f, 3) for f in matplotlib.font_manager.font_scalings.values() if f is not None}
    assert {k: round(v / 13.0, 3) in scale for k, v in sizes.items()} == dict.fromkeys(sizes, True)
    assert all(figs[n].axes[0].xaxis.label.get_fontsize() == 13.0 for n in ("fig5_critical_height", "predict"))
    for name, coloured in used.items():
        assert coloured, name
        # The first series has the user's first colour; no colour comes from outside the user's cycle.
        assert cycle[0][:3] in coloured, name
        assert coloured <= {c[:3] for c in cycle}, (name, coloured - {c[:3] for c in cycle})


def test_paper_style_sizes_pdf_fonts_and_svg_text(tmp_path, result, prediction):
    with use_style("paper"):
        figs = result.figures()
        pred = prediction_figure([prediction])
        one, two = pred.get_size_inches()[0], figs["residuals"].get_size_inches()[0]
        assert one == pytest.approx(85 / 25.4, abs=0.01) and two == pytest.approx(175 / 25.4, abs=0.01)
        assert figs["fig4_rebound"].get_size_inches()[0] == pytest.approx(175 / 25.4, abs=0.01)
        assert figs["fig5_critical_height"].get_size_inches()[0] == pytest.approx(85 / 25.4, abs=0.01)
        assert figs["fig5_critical_height"].axes[0].xaxis.label.get_fontsize() == 8.0
        pdf, svg = save_figure(pred, tmp_path / "predict", ("pdf", "svg"))
    data = pdf.read_bytes()
    assert b"/FontFile2" in data and b"/Subtype /Type3" not in data  # TrueType embedded, no Type 3
    text = svg.read_text()
    assert "<text" not in text and "font-family" not in text and "@font-face" not in text and "url(http" not in text


def test_the_shipped_styles_are_package_data_that_matplotlib_reads():
    import tomllib

    for name in STYLES:
        path = style_path(name)
        assert path.is_file() and path.parent.name == "figures"
        rc = matplotlib.rc_params_from_file(str(path), use_default_template=False)
        assert rc["font.size"] in (8.0, 9.0)
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "*.mplstyle" in data["reboundfit.report.figures"]


def test_cli_style_refuses_a_missing_file_in_one_line(tmp_path):
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "reboundfit", "predict", "--ball", "3", "--plot", str(tmp_path / "p.png"),
         "--style", str(tmp_path / "nope.mplstyle")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and re.search(r"--style .*nope\.mplstyle", r.stderr)
    assert not (tmp_path / "p.png").exists()
