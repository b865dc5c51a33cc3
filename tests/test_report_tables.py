"""parameters.csv and indenters.csv in every report folder, and the figures' labels (mathtext symbols,
user names literal, legends off the data)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from reboundfit.catalog import CATALOG, Indenter
from reboundfit.outputs import read_manifest
from reboundfit.params import PAPER
from reboundfit.report.tables import INDENTER_COLUMNS
from reboundfit.run.fit import run_fit
from reboundfit.simulation.closed_form import synthetic_campaign

#: A user name that mathtext, Markdown and CSV would all misread if it were not escaped.
ODD = 'cap $x$, "q"'
ODD_BALL = "ball $4$"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A fit of a small campaign with odd names (a same-diameter pair for Fig 6), written with its figures."""
    ball4 = CATALOG["ball4"]
    inds = [
        "ball2",
        "ball3",
        Indenter(ODD_BALL, ball4.diameter, ball4.mass, "ball"),
        "ball6",
        Indenter(ODD, 0.004, 4e-4),
    ]
    camp = synthetic_campaign(PAPER, inds, clean_factors=(0.7, 1.5, 3.0, 6.0, 12.0), seed=7)
    out = tmp_path_factory.mktemp("tables") / "out"
    result = run_fit(camp, out, files=["<campaign>"], formats=("png",))
    return result, out


def read(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def same(cell: str, value) -> bool:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return cell == ""
    if isinstance(value, bool | np.bool_):
        return cell == str(bool(value))
    if isinstance(value, int | np.integer):
        return cell == str(int(value))
    if isinstance(value, float | np.floating):
        return float(cell) == float(f"{float(value):.15g}")  # 15 significant digits, exactly
    return cell == str(value)


def test_parameters_csv_is_the_parameters_table(written):
    result, out = written
    header, rows = read(out / "parameters.csv")
    frame = result.parameters
    assert header == ["name", *frame.columns]
    assert [r[0] for r in rows] == list(frame.index)
    for r in rows:
        for col, cell in zip(frame.columns, r[1:], strict=True):
            assert same(cell, frame.loc[r[0], col]), (r[0], col, cell)
    assert float(rows[[r[0] for r in rows].index("kw")][1]) == pytest.approx(PAPER.kw, rel=0.05)


def test_indenters_csv_is_the_indenters_table(written):
    result, out = written
    header, rows = read(out / "indenters.csv")
    frame = result.indenters
    assert tuple(header) == INDENTER_COLUMNS and header[1:] == list(frame.columns)
    assert [r[0] for r in rows] == list(frame.index)
    assert ODD in [r[0] for r in rows]  # a comma and quotes in a name survive the CSV round trip
    for r in rows:
        for col, cell in zip(frame.columns, r[1:], strict=True):
            assert same(cell, frame.loc[r[0], col]), (r[0], col, cell)


def test_tables_are_in_the_manifest_and_the_report(written):
    _, out = written
    files = read_manifest(out)["files"]
    assert {"parameters.csv", "indenters.csv"} <= set(files)
    md = (out / "report.md").read_text(encoding="utf-8")
    files_section = md[md.index("## Files") :]
    assert "`parameters.csv`" in files_section and "`indenters.csv`" in files_section


def _texts(fig) -> list[str]:
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title(), ax.get_title("left")]
        out += [t.get_text() for t in ax.texts]
        leg = ax.get_legend()
        if leg is not None:
            out += [t.get_text() for t in leg.get_texts()]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    return [t for t in out if t]


def test_figure_labels_use_mathtext_symbols_and_literal_names(written):
    result, _ = written
    figs = result.figures()
    assert {"fig4_rebound", "fig5_critical_height", "fig6_constant_curvature", "fig8_master_curve"} <= set(figs)
    every = [t for f in figs.values() for t in _texts(f)]
    for code in ("h_c", "α0", "h'", "β =", "ψ ="):  # code spellings outside mathtext
        outside = [t for t in every if code in "".join(t.split("$")[::2])]
        assert not outside, (code, outside)
    f4, f5, f6, f8 = (
        figs[k] for k in ("fig4_rebound", "fig5_critical_height", "fig6_constant_curvature", "fig8_master_curve")
    )
    # every linear panel, middle row included; then the log-log view and the legend's (empty) axes
    assert {ax.get_xlabel() for ax in f4.axes[:-2]} == {"drop height $h$ [mm]"}
    assert [ax.get_xlabel() for ax in f4.axes[-2:]] == ["$h - h_c$ [mm] (log)", ""]
    assert f4.axes[0].get_ylabel() == "rebound height $h'$ [mm]"
    assert f5.axes[0].get_ylabel() == "critical height $h_c$ [mm]"
    assert f6.axes[0].get_ylabel() == "$h'/h$"
    assert f8.axes[0].get_ylabel() == r"$(\alpha_0 h - h')/h_c$"
    # user names: "$" escaped, so that mathtext shows them as typed
    titles = [ax.get_title() for ax in f4.axes]
    assert any(t.startswith(r"ball \$4\$:") for t in titles), titles
    assert any(t.startswith(r"cap \$x\$, ") for t in titles), titles
    assert r"cap \$x\$, " in " ".join(_texts(f5))


def test_fig4_procedure_curve_is_drawn_over_the_joint_curve(written):
    result, _ = written
    fig = result.figures()["fig4_rebound"]
    ax = fig.axes[0]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 100]
    assert dashed and solid
    assert min(d.get_zorder() for d in dashed) > max(s.get_zorder() for s in solid)


def test_fig5_has_error_bars(written):
    from matplotlib.collections import LineCollection

    result, _ = written
    ax = result.figures()["fig5_critical_height"].axes[0]
    bars = [c for c in ax.collections if isinstance(c, LineCollection)]
    # measured h_c (σ of the error model), clean-drop brackets, joint-fit h_c ± stderr
    assert len(bars) >= 3
    assert any("±1 s.e." in t for t in _texts(result.figures()["fig5_critical_height"]))


def test_fig6_legend_hides_no_data(written):
    result, _ = written
    fig = result.figures()["fig6_constant_curvature"]
    ax = fig.axes[0]
    fig.canvas.draw()
    leg = ax.get_legend().get_window_extent()
    axes_box = ax.get_window_extent()
    assert leg.x0 >= axes_box.x1  # outside the axes: the α0 asymptote and every curve stay visible
