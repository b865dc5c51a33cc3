"""The comparison figure of a batch over samples: α0, n and ⟨k·w⟩ per sample with ±1 standard error.

The summary of a batch over samples: ``summary.csv`` and ``summary.md``, one row per sample.

The numbers are the joint fit's (analysis B: α0, n, ⟨k·w⟩ with standard errors, w, β, ψ), SI, an
empty cell where the sample's fit could not estimate it; ``warnings`` counts the sample report's
warnings; ``error`` says why a sample failed (its other cells are then empty).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from reboundfit.fitting.result import FitResult
from reboundfit.report.figures.context import adjust, style
from reboundfit.report.format import fmt_g, format_pm, md_text, plain_label
from reboundfit.report.json_report import all_warnings
from reboundfit.report.tables import csv_cell, parameter_records

if TYPE_CHECKING:
    from matplotlib.figure import Figure


#: Columns of ``summary.csv``, in order.
SUMMARY_COLUMNS: tuple[str, ...] = (
    "sample",
    "alpha0",
    "alpha0_stderr",
    "n",
    "n_stderr",
    "kw",
    "kw_stderr",
    "w",
    "w_stderr",
    "resilience_percent",
    "resilience_percent_stderr",
    "restitution",
    "restitution_stderr",
    "beta",
    "psi",
    "warnings",
    "error",
)
_WITH_STDERR = ("alpha0", "n", "kw", "w", "resilience_percent", "restitution")
#: Prefix of the columns of the test conditions (``[conditions]`` of each sample's fit.toml, ``--condition``).
CONDITION_PREFIX = "condition_"


def summary_row(sample: str, result: FitResult | None, error: str | None = None) -> dict[str, Any]:
    """One row of the summary (``None`` where not estimated; a failed sample has only its name and error)."""
    row: dict[str, Any] = dict.fromkeys(SUMMARY_COLUMNS)
    row["sample"] = sample
    row["error"] = error
    if result is None:
        return row
    params = {r["name"]: r for r in parameter_records(result)}
    for name in _WITH_STDERR:
        row[name] = params[name]["value"]
        row[f"{name}_stderr"] = params[name]["stderr"]
    for name in ("beta", "psi"):
        row[name] = params[name]["value"]
    row["warnings"] = len(all_warnings(result))
    row |= {CONDITION_PREFIX + k: v for k, v in result.settings.conditions.items()}
    return row


def summary_columns(rows: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """:data:`SUMMARY_COLUMNS`, then every sample's ``condition_<key>`` in order of first appearance."""
    extra = dict.fromkeys(k for r in rows for k in r if k.startswith(CONDITION_PREFIX))
    return (*SUMMARY_COLUMNS, *extra)


def write_summary_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Write ``summary.csv``.

    :func:`summary_columns`, one row per sample, floats at full precision (empty: not estimated, or a condition the
    sample does not give).
    """
    columns = summary_columns(rows)
    with Path(path).open("w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(columns)
        w.writerows([csv_cell(r.get(c)) for c in columns] for r in rows)
    return Path(path)


def render_summary_md(rows: Sequence[dict[str, Any]], figure: str | None = None) -> str:
    """``summary.md``: the table for a person (names literal, links to each sample's report.md)."""
    failed = [r for r in rows if r["error"]]
    conds = summary_columns(rows)[len(SUMMARY_COLUMNS) :]
    L = [
        "# Rebound batch summary",
        "",
        f"{len(rows)} samples, {len(rows) - len(failed)} fitted"
        + (f", {len(failed)} failed (see below)." if failed else ".")
        + " Values: the joint fit of each sample (SI); the full reports are in the sample folders.",
        "",
        "| sample | α0 | n | ⟨k·w⟩ [J m^-(2+n) s^n] | w [J m^-2] | R [%] | e0 | β | ψ | warnings |"
        + "".join(f" {md_text(c)} |" for c in conds),
        "|---|---|---|---|---|---|---|---|---|---:|" + "---|" * len(conds),
    ]
    for r in rows:
        name = md_text(r["sample"])
        if r["error"]:
            L.append(f"| {name} | failed | | | | | | | | |" + " |" * len(conds))
            continue
        link = f"[{name}](<{r['sample']}/report.md>)" if "<" not in r["sample"] and ">" not in r["sample"] else name
        L.append(
            f"| {link} | {format_pm(r['alpha0'], r['alpha0_stderr'])} | {format_pm(r['n'], r['n_stderr'])} | "
            f"{format_pm(r['kw'], r['kw_stderr'])} | {format_pm(r['w'], r['w_stderr'])} | "
            f"{format_pm(r.get('resilience_percent'), r.get('resilience_percent_stderr'))} | "
            f"{format_pm(r.get('restitution'), r.get('restitution_stderr'))} | {fmt_g(r['beta'])} | "
            f"{fmt_g(r['psi'])} | {r['warnings']} |" + "".join(f" {md_text(_cell(r.get(c)))} |" for c in conds)
        )
    if failed:
        L += ["", "## Failed samples", ""]
        L += [f"- **{md_text(r['sample'])}**: {md_text(r['error'])}" for r in failed]
    if figure:
        L += [
            "",
            "## Comparison",
            "",
            f"![comparison]({figure})",
            "",
            "*α0, n and ⟨k·w⟩ of the joint fit per sample, with ±1 standard error bars.*",
        ]
    L += [
        "",
        "## Files",
        "",
        "- `summary.csv`: this table for a pipeline ("
        + ", ".join(summary_columns(rows))
        + "; SI, R in %, a condition's unit in its name; empty = not estimated or not given).",
        "- `<sample>/`: each sample's report folder (report.md, report.json, parameters.csv, indenters.csv, figures/).",
        "",
    ]
    return "\n".join(L)


def _cell(value: Any) -> str:
    """Return a condition's value in a table cell (empty when the sample does not give it)."""
    return "" if value is None else fmt_g(value) if isinstance(value, float) else str(value)


def format_summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return the summary for a terminal: one line per sample (α0, n, ⟨k·w⟩ ± stderr, warnings, or the failure)."""
    cells = [("sample", "alpha0", "n", "kw [J m^-(2+n) s^n]", "warnings")]
    for r in rows:
        name = " ".join(str(r["sample"]).split())
        if r["error"]:
            cells.append((name, "failed", "", "", ""))
        else:
            cells.append(
                (
                    name,
                    format_pm(r["alpha0"], r["alpha0_stderr"]),
                    format_pm(r["n"], r["n_stderr"]),
                    format_pm(r["kw"], r["kw_stderr"]),
                    str(r["warnings"]),
                )
            )
    widths = [max(len(c[i]) for c in cells) for i in range(len(cells[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)).rstrip() for line in cells)


#: (summary column, y label in mathtext) of each panel.
PANELS: tuple[tuple[str, str], ...] = (
    ("alpha0", r"$\alpha_0$"),
    ("n", r"$n$"),
    ("kw", r"$\langle k\,w\rangle$ [J m$^{-(2+n)}$ s$^{n}$]"),
)


def comparison_figure(rows: Sequence[dict[str, Any]]) -> Figure | None:
    """One panel per parameter, one point per sample with its error bar; ``None`` if no sample has a value.

    Samples without a value (failed, or not estimated) keep their place on the x axis, marked
    "n/a", so that the panels line up.
    """
    import numpy as np
    from matplotlib.figure import Figure

    if not any(r.get(col) is not None for r in rows for col, _ in PANELS):
        return None
    names = [plain_label(r["sample"]) for r in rows]
    x = np.arange(len(rows))
    with style():
        fig = Figure(figsize=(max(4.0, 2.2 + 0.45 * len(rows)), 5.6))
        axes = fig.subplots(len(PANELS), 1, sharex=True)
        adjust(fig, left=0.2, right=0.97, top=0.95, bottom=0.2 if max(map(len, names)) > 6 else 0.1, hspace=0.15)
        for ax, (col, label) in zip(axes, PANELS, strict=True):
            ys = np.array([np.nan if r.get(col) is None else r[col] for r in rows], dtype=float)
            es = np.array([np.nan if r.get(f"{col}_stderr") is None else r[f"{col}_stderr"] for r in rows], dtype=float)
            ok = np.isfinite(ys)
            ax.errorbar(
                x[ok],
                ys[ok],
                yerr=np.where(np.isfinite(es[ok]), es[ok], 0.0),
                fmt="o",
                ms=4,
                capsize=3,
                lw=1.0,
                color="#1f77b4",
                zorder=3,
            )
            for i in np.flatnonzero(~ok):
                ax.text(
                    i,
                    0.5,
                    "n/a",
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="0.45",
                )
            ax.set_ylabel(label)
            ax.margins(y=0.25)
            ax.set_xlim(-0.5, len(rows) - 0.5)
        axes[-1].set_xticks(x)
        axes[-1].set_xticklabels(
            names, rotation=30 if max(map(len, names)) > 6 else 0, ha="right" if max(map(len, names)) > 6 else "center"
        )
        axes[0].set_title("joint fit per sample (±1 standard error)", fontsize=8)
    return fig


def _series_grid(series: dict[str, Any], points: int = 41) -> Any:
    """Return a temperature grid [K] over the measured series."""
    import numpy as np

    t = np.array(series["temperatures_c"], dtype=float) + 273.15
    return np.linspace(t[0], t[-1], points)


def series_figures(series: dict[str, Any], data: Sequence[tuple[float, Any]]) -> dict[str, Figure]:
    """Return the temperature series' figures: ⟨k·w⟩(T) with WLF, h_c(T) of each indenter, the master curve.

    ``series`` is report.json's ``"temperature_series"``; ``data`` the ``(T [K], Campaign)`` fitted.
    """
    import math

    import numpy as np
    from matplotlib.figure import Figure

    from reboundfit.catalog import Indenter
    from reboundfit.equations.heights import beta_from_n
    from reboundfit.equations.model import indenter_critical_height
    from reboundfit.fitting.prediction import log_critical_height_stderr
    from reboundfit.fitting.temperature import series_at
    from reboundfit.units import Z95

    grid = _series_grid(series)
    states = [series_at(series, float(t)) for t in grid]
    figs: dict[str, Figure] = {}
    with style():
        fig = Figure(figsize=(5.5, 4.0))
        ax = fig.subplots()
        kw = np.array([s.params.kw for s in states])
        se = np.array([math.sqrt(max(s.covariance.matrix[-1, -1], 0)) if s.covariance else np.nan for s in states])
        ax.plot(grid - 273.15, kw, "k-", label="WLF shift: ⟨k·w⟩_ref·a_Tⁿ")
        ax.fill_between(grid - 273.15, kw * np.exp(-Z95 * se), kw * np.exp(Z95 * se), color="0.8", label="95 %")
        for row in series["per_temperature"]:
            if row["own_kw"] is not None and None not in row["own_kw_ci"]:
                lo, hi = row["own_kw_ci"]
                yerr = [[row["own_kw"] - lo], [hi - row["own_kw"]]]
                ax.errorbar(row["temperature_c"], row["own_kw"], yerr=yerr, fmt="o", color="C0", capsize=3)
        ax.set(yscale="log", xlabel="T [°C]", ylabel="⟨k·w⟩ [J m⁻⁽²⁺ⁿ⁾ sⁿ]", title="each temperature alone (points)")
        ax.legend(fontsize="small")
        figs["kw_vs_temperature"] = fig
        fig = Figure(figsize=(5.5, 4.0))
        ax = fig.subplots()
        for j, (nm, ind) in enumerate(series["indenters"].items()):
            indenter = Indenter(nm, 2 * ind["radius_m"], ind["mass_kg"])
            hc = np.array([indenter_critical_height(indenter, s.params) for s in states])
            sl = np.array([log_critical_height_stderr(indenter, s.params, s.covariance) for s in states])
            ax.plot(grid - 273.15, hc * 1e3, color=f"C{j % 10}", label=plain_label(nm))
            ax.fill_between(grid - 273.15, hc * 1e3 * np.exp(-Z95 * sl), hc * 1e3 * np.exp(Z95 * sl),
                            color=f"C{j % 10}", alpha=0.25)  # fmt: skip
        ax.set(yscale="log", xlabel="T [°C]", ylabel="h_c [mm] (Eq 17, 95 % band)")
        ax.legend(fontsize="x-small", ncol=2)
        figs["hc_vs_temperature"] = fig
        figs["master_curve"] = _master_curve(series, data, beta_from_n, indenter_critical_height, series_at)
    return figs


def _master_curve(series, data, beta_from_n, indenter_critical_height, series_at) -> Figure:
    """Every temperature's clean bounces as h'/(α0_T h) against h/h_c(T): one curve when the shift holds."""
    import numpy as np
    from matplotlib.figure import Figure

    from reboundfit.catalog import Indenter

    fig = Figure(figsize=(5.5, 4.0))
    ax = fig.subplots()
    for j, (t, c) in enumerate(data):
        st = series_at(series, float(t))
        d = c.drops
        ok = (d.surface == "clean") & (d.rebound_height > 0)
        hc = {}
        for nm, ind in c.indenters.items():
            hc[nm] = indenter_critical_height(Indenter(nm, 2 * ind.radius, ind.mass), st.params)
        x = d.drop_height[ok] / np.array([hc[nm] for nm in d.indenter[ok]])
        y = d.rebound_height[ok] / (st.params.alpha0 * d.drop_height[ok])
        ax.plot(x, y, ".", ms=3, color=f"C{j % 10}", label=f"{t - 273.15:g} °C")
    n = series["parameters"]["n"]["value"] or 0.55
    xs = np.geomspace(1.0, max(ax.get_xlim()[1], 2.0), 200)
    ax.plot(xs, 1 - xs ** -(1 - float(beta_from_n(n))), "k-", label="Eq 22 (series n)")
    ax.set(xscale="log", xlabel="h / h_c(T)", ylabel="h' / (α0(T)·h)", title="master curve (collapsed by a_T)")
    ax.legend(fontsize="x-small")
    return fig
