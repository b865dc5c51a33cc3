"""Figs 5 and 8 of a ``rebound fit`` report: the critical heights and the master curve.

Figs 4, 6 and 7 of a ``rebound fit`` report: rebound heights against drop height.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.catalog import Indenter
from reboundfit.equations.heights import rebound_height
from reboundfit.equations.model import indenter_critical_height
from reboundfit.report.figures.context import (
    FigureContext,
    adjust,
    figure_size,
    layout_managed,
    legend_below,
    log_ticks,
    pm,
    proxy,
    single,
)
from reboundfit.report.format import plain_label

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Relative tolerance for "the same diameter" or "the same mass" (Figs 6-7).
GROUP_RTOL = 0.01
#: Dash pattern of the paper's procedure curves (on, off in points).
PROCEDURE_DASHES = (3.0, 2.0)


def fig4_rebound(ctx: FigureContext) -> Figure | str:
    """Fig 4: h' against h, one panel per indenter on the clean surface, the talc runs, and a log-log view.

    The last panel shows every indenter's bounces against h − h_c on log-log axes (h_c of the joint
    fit, else the procedure's): near h_c, where the linear panels squeeze the data into a corner,
    h' ≈ α0 (1 − β)(h − h_c) (Eq 22), and far above it h' → α0 h.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    names = [n for n in ctx.names if len(ctx.drops(n, "clean"))]
    talc_names = [n for n in ctx.names if len(ctx.drops(n, "talc"))]
    if not names and not talc_names:
        return "no drops"
    panels = [*names, *(["__talc__"] if talc_names else []), *(["__log__"] if names else [])]
    ncols = min(4, len(panels) + 1)
    nrows = math.ceil((len(panels) + 1) / ncols)
    # A legend alone in the last row gets a short row across the figure, its entries side by side.
    alone = len(panels) % ncols == 0
    ratios = [1.0] * (nrows - 1) + [0.3 if alone else 1.0]
    height = 1.75 * (sum(ratios)) + 0.35
    fig = Figure(figsize=figure_size(2, 1.85 * ncols + 0.2, height))
    scale = (height / 5.6) ** 0.5
    margins = {"left": 0.075, "right": 0.985, "bottom": 0.075 / scale, "top": 1 - 0.05 / scale}
    spacing = {"wspace": 0.36, "hspace": 0.62, **margins}
    gs = fig.add_gridspec(nrows, ncols, height_ratios=ratios, **({} if layout_managed() else spacing))
    axes = []
    for idx, name in enumerate(panels):
        row, col = divmod(idx, ncols)
        ax = fig.add_subplot(gs[row, col])
        axes.append(ax)
        if name == "__log__":
            _log_panel(ctx, ax, names)
        else:
            hmax = _talc_panel(ctx, ax, talc_names) if name == "__talc__" else _clean_panel(ctx, ax, name)
            ax.set_xlim(0, hmax * 1.04e3)
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            # Every panel has its own h scale, so every panel says what its x axis is.
            ax.set_xlabel("drop height $h$ [mm]", fontsize="small", labelpad=1.5)
        ax.tick_params(labelsize="x-small", pad=2)
        if idx % ncols == 0:
            ax.set_ylabel("rebound height $h'$ [mm]", fontsize="small")

    _model_layer(ctx, axes, panels)
    proxies = [
        (proxy(marker="o", ls="none", color="0.55", mec="k", mew=0.3, ms=4), "clean surface: bounced"),
        (proxy(marker="o", ls="none", mfc="white", mec="0.35", mew=0.9, ms=4), "clean surface: stuck"),
        (proxy(color="0.55", lw=1.9), "joint fit (shared model)"),
        (proxy(color="k", lw=0.7, dashes=PROCEDURE_DASHES), f"paper's procedure, $n$ = {ctx.proc.n_assumed:g}"),
        (proxy(color="0.45", lw=0.9, ls=":"), r"talc line $h' = \alpha_0 h$"),
        (proxy(marker="|", ls="none", color="k", ms=8, mew=1.4), "measured $h_c$"),
    ]
    if ctx.pset is None:
        proxies.pop(2)
    row, col = divmod(len(panels), ncols)
    lax = fig.add_subplot(gs[row, :] if alone else gs[row, col])
    lax.axis("off")
    lax.legend(*zip(*proxies, strict=True), loc="center left", fontsize="x-small", borderaxespad=0.0,
               ncol=3 if alone else 1)  # fmt: skip
    return fig


def _log_panel(ctx: FigureContext, ax, names: list[str]) -> None:
    """Draw every indenter's bounces and model against h − h_c [mm] on log-log axes (Eq 22 near h_c)."""
    left_out = 0
    for name in names:
        hc = ctx.hc_fit.get(name) if ctx.pset is not None else ctx.proc.critical_heights.get(name)
        if hc is None:
            continue
        clean = ctx.drops(name, "clean")
        ok = ~clean.stuck & (clean.drop_height > hc) & (clean.rebound_height > 0)
        left_out += int((~clean.stuck & ~ok).sum())
        if not ok.any():
            continue
        x = clean.drop_height[ok] - hc
        ax.plot(x * 1e3, clean.rebound_height[ok] * 1e3, ctx.marker[name], ms=2.6, color=ctx.color[name],
                mec="k", mew=0.25, ls="none", zorder=3)  # fmt: skip
        grid = np.geomspace(x.min() / 1.5, x.max() * 1.2, 120)
        y = ctx.curve(name, hc + grid) if ctx.pset is not None else ctx.procedure_curve(name, hc + grid)
        if y is not None:
            ax.plot(grid * 1e3, np.where(y > 0, y, np.nan) * 1e3, color=ctx.color[name], ls=ctx.linestyle[name],
                    lw=0.9, zorder=2)  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    log_ticks(ax.xaxis, subs=(1.0,))
    log_ticks(ax.yaxis, subs=(1.0,))
    ax.set_xlabel("$h - h_c$ [mm] (log)", fontsize="small", labelpad=1.5)
    which = "joint fit" if ctx.pset is not None else "procedure"
    ax.set_title(f"all indenters, $h_c$ of the {which}", fontsize="small")
    if left_out:
        ax.text(0.97, 0.04, f"{left_out} bounce(s) at $h \\leq h_c$\nnot shown", transform=ax.transAxes, ha="right",
                fontsize="x-small", color="0.3")  # fmt: skip


def _talc_panel(ctx: FigureContext, ax, talc_names: list[str]) -> float:
    """Return the talc runs of every indenter in one panel; returns the highest drop [m]."""
    hmax = max(ctx.drops(n, "talc").drop_height.max() for n in talc_names)
    for n in talc_names:
        t = ctx.drops(n, "talc")
        ax.plot(
            t.drop_height * 1e3,
            t.rebound_height * 1e3,
            ctx.marker[n],
            ms=3.2,
            mfc="none",
            mec=ctx.color[n],
            mew=0.8,
            label=plain_label(n),
        )
    ax.legend(fontsize="small", loc="upper left", handletextpad=0.2, borderaxespad=0.2)
    if ctx.proc.alpha0.value is not None:
        ax.text(
            0.97,
            0.04,
            f"procedure:\n$\\alpha_0$ = {pm(ctx.proc.alpha0.value, ctx.proc.alpha0.stderr)}",
            transform=ax.transAxes,
            ha="right",
            fontsize="x-small",
            color="0.3",
        )
    return hmax


def _clean_panel(ctx: FigureContext, ax, name: str) -> float:
    """One indenter on the clean surface: bounces, stuck drops, the procedure's curve, measured h_c."""
    clean = ctx.drops(name, "clean")
    hmax = clean.drop_height.max()
    c = ctx.color[name]
    grid = np.linspace(hmax * 1e-3, hmax * 1.04, 240)
    y = ctx.procedure_curve(name, grid)
    if y is not None:
        # Above the joint fit's solid curve (zorder 2): where the two analyses agree the dashes run
        # along the coloured line instead of hiding under it.
        ax.plot(grid * 1e3, y * 1e3, color="k", lw=0.7, dashes=PROCEDURE_DASHES, zorder=2.5)
    b = ~clean.stuck
    ax.plot(
        clean.drop_height[b] * 1e3,
        clean.rebound_height[b] * 1e3,
        "o",
        ms=3,
        color=c,
        mec="k",
        mew=0.3,
        zorder=3,
    )
    if clean.stuck.any():
        ax.plot(
            clean.drop_height[~b] * 1e3,
            np.zeros(int((~b).sum())),
            "o",
            ms=3.2,
            mfc="white",
            mec=c,
            mew=0.9,
            clip_on=False,
            zorder=3,
        )
    if name in ctx.hc_meas:
        ax.plot(
            [ctx.hc_meas[name] * 1e3],
            [0],
            marker="|",
            ms=9,
            mew=1.4,
            color="k",
            ls="none",
            clip_on=False,
            zorder=4,
        )
    ind = ctx.camp.indenters[name]
    sep = "\n" if layout_managed() else ": "  # narrow journal panels: the name above its size
    ax.set_title(f"{plain_label(name)}{sep}D {ind.diameter * 1e3:.3g} mm, M {ind.mass * 1e3:.3g} g", fontsize="small")
    return hmax


def _model_layer(ctx: FigureContext, axes: list, panels: list[str]) -> None:
    """Return the joint fit's curves and the talc line on every panel, and the y limits."""
    a0 = ctx.alpha0()
    for ax, name in zip(axes, panels, strict=True):
        if name == "__log__":
            continue
        _lo, hi = ax.get_xlim()
        hmax = hi / 1.04e3
        grid = np.linspace(hmax * 1e-3, hmax * 1.04, 240)
        if a0 is not None:
            ax.plot(grid * 1e3, a0 * grid * 1e3, ":", color="0.3" if name == "__talc__" else "0.45", lw=0.9, zorder=1)
        if name == "__talc__":
            ax.set_title(rf"talc: $\alpha_0$ = {a0:.4g}" if a0 is not None else "talc", fontsize="small")
            ax.set_ylim(0, None)
            continue
        y = ctx.curve(name, grid)
        if y is not None:
            ax.plot(grid * 1e3, y * 1e3, "-", color=ctx.color[name], lw=1.9, zorder=2)
        clean = ctx.drops(name, "clean")
        top = float(clean.rebound_height.max())
        if a0 is not None:
            top = max(top, 0.8 * a0 * hmax)
        ax.set_ylim(0, top * 1.08e3 if top > 0 else None)


def constant_groups(indenters: dict, key: str, rtol: float = GROUP_RTOL) -> list[list[str]]:
    """Group (>= 2 members) of indenters sharing ``key`` ('diameter' or 'mass') within ``rtol``, largest first."""
    items = sorted(indenters.items(), key=lambda kv: getattr(kv[1], key))
    groups: list[list[str]] = []
    for name, ind in items:
        val = getattr(ind, key)
        if groups and abs(val / getattr(indenters[groups[-1][0]], key) - 1) <= rtol:
            groups[-1].append(name)
        else:
            groups.append([name])
    groups = [g for g in groups if len(g) >= 2]
    groups.sort(key=lambda g: -len(g))
    return groups


def fig67_constant(ctx: FigureContext, key: str) -> Figure | str:
    """Figs 6-7: h'/h against h for indenters of one diameter (``key="diameter"``) or one mass."""
    with_clean = {n: ctx.camp.indenters[n] for n in ctx.names if len(ctx.drops(n, "clean"))}
    groups = constant_groups(with_clean, key)
    if not groups:
        return f"no two indenters with clean drops share a {key}"
    other = "mass" if key == "diameter" else "diameter"
    group = sorted(groups[0], key=lambda n: getattr(ctx.camp.indenters[n], other))
    fig, ax = single(ctx, figsize=(6.2, 3.5), right=0.645, columns=2)
    adjust(fig, left=0.1)
    hmin = min(ctx.drops(n, "clean").drop_height.min() for n in group)
    hmax = max(ctx.drops(n, "clean").drop_height.max() for n in group)
    grid = np.geomspace(hmin / 1.2, hmax * 1.2, 300)
    for name in group:
        clean = ctx.drops(name, "clean")
        c, mk = ctx.color[name], ctx.marker[name]
        b = ~clean.stuck
        ax.plot(
            clean.drop_height[b] * 1e3,
            clean.rebound_height[b] / clean.drop_height[b],
            mk,
            ms=4,
            color=c,
            mec="k",
            mew=0.3,
            zorder=3,
        )
        if clean.stuck.any():
            ax.plot(
                clean.drop_height[~b] * 1e3,
                np.zeros(int((~b).sum())),
                mk,
                ms=4,
                mfc="white",
                mec=c,
                mew=0.9,
                clip_on=False,
                zorder=3,
            )
    ax.set_xscale("log")
    log_ticks(ax.xaxis)
    ax.set_xlim(grid[0] * 1e3, grid[-1] * 1e3)
    ax.set_ylim(-0.01, 0.7)
    ax.set_xlabel("drop height $h$ [mm]")
    ax.set_ylabel("$h'/h$")

    a0 = ctx.alpha0()
    joint = ctx.pset is not None
    ind0 = ctx.camp.indenters[group[0]]
    if ctx.pset is not None:
        # The paper's "other computed curves": the same model for indenters outside the group.
        vals = [getattr(ctx.camp.indenters[n], other) for n in group]
        for val, ls in ((min(vals) / 2.0, (0, (1, 1.5))), (max(vals) * 2.0, (0, (6, 1.5, 1, 1.5, 1, 1.5)))):
            d, m = (ind0.diameter, val) if key == "diameter" else (val, ind0.mass)
            hc = indenter_critical_height(Indenter("model", d, m), ctx.pset)
            y = np.asarray(rebound_height(grid, hc, ctx.pset.alpha0, ctx.pset.n)) / grid
            # Named in the legend, not beside the curve's end, where another indenter's data may lie.
            lab = f"model, $M$ = {m * 1e3:.3g} g" if key == "diameter" else f"model, $D$ = {d * 1e3:.3g} mm"
            ax.plot(grid * 1e3, np.where(y > 0, y, np.nan), color="0.6", ls=ls, lw=0.9, zorder=1, label=lab)
    for name in group:
        y = ctx.curve(name, grid) if joint else ctx.procedure_curve(name, grid)
        ls = ctx.linestyle[name]
        if y is not None:
            ax.plot(grid * 1e3, y / grid, color=ctx.color[name], ls=ls, lw=1.2, zorder=2)
        # One legend entry per indenter: its marker on its line style (never colour alone).
        ax.plot([], [], ctx.marker[name], color=ctx.color[name], mec="k", mew=0.3, ls=ls, lw=1.2, label=ctx.label(name))
    if a0 is not None:
        ax.axhline(a0, color="0.35", ls=":", lw=1.0, label=rf"asymptote $\alpha_0$ = {a0:.3g}", zorder=1)
    ax.set_ylim(-0.01, (a0 if a0 else 0.9) * 1.1)
    what = (
        f"constant diameter of curvature $D$ = {ind0.diameter * 1e3:.3g} mm"
        if key == "diameter"
        else f"constant mass $M$ = {ind0.mass * 1e3:.3g} g"
    )
    how = (
        (" (lines: joint fit; grey: other " + ("masses)" if key == "diameter" else "diameters)"))
        if joint
        else (" (lines: paper's procedure)")
    )
    ax.set_title(what + how, fontsize="small", loc="left")
    # Outside the axes, on the right: inside, every corner holds data, a model curve or the asymptote.
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.02, 0.5), borderaxespad=0.0)
    return fig


#: Horizontal offset (a factor on D) of the clean-drop bracket (left) and the joint fit's h_c (right),
#: so that the three estimates of one indenter's h_c stand side by side instead of on top of each other.
SIDE = 1.055


def fig5_critical_height(ctx: FigureContext) -> Figure | str:
    """Fig 5: h_c against D (log-log) with error bars, the ψ regression with its band, the joint fit's h_c.

    Error bars: a measured h_c carries the σ of ln h_c that the joint fit assumes for it (its error
    model's ``critical_rel``; none without a joint fit); left of it, the bracket the clean drops give
    (highest stuck to lowest bounced drop height); right of it, the joint fit's shared-model h_c ± its
    standard error.  The regression line of slope ψ (Eq 19) has its ±1 standard-error band.
    """
    proc = ctx.proc
    fig, ax = single(ctx, figsize=(4.8, 4.9))
    adjust(fig, left=0.13, right=0.97, bottom=0.4, top=0.94)
    crit_rel = None if ctx.joint is None else ctx.joint.error_model.get("critical_rel")
    # The error model records {"value", ...} (estimated or assumed); older results held the bare number.
    sigma = crit_rel.get("value") if isinstance(crit_rel, dict) else crit_rel
    n_brackets = _fig5_measured(ctx, ax, sigma)
    handles = _fig5_measured_legend(ctx, sigma, n_brackets)
    if proc.psi.value is not None and proc.psi_intercept is not None:
        handles.append(_fig5_psi_line(ctx, ax))
    _fig5_axes(ctx, ax)
    if not ctx.hc_meas and not ctx.hc_fit:
        return "no measured or fitted critical heights"
    if ctx.hc_fit:
        handles.insert(len(handles) - (1 if proc.psi.value is not None else 0), _fig5_fitted(ctx, ax))
    # Outside the axes, below: inside, the data run corner to corner along the ψ line.
    legend_below(ax, *zip(*handles, strict=True))
    return fig


def _fig5_measured(ctx: FigureContext, ax: Any, sigma: float | None) -> int:
    """Measured h_c ± σ and the clean drops' brackets, per indenter; returns how many brackets were drawn."""
    crit = ctx.camp.critical
    sim = set(ctx.proc.psi_indenters)
    n_brackets = 0
    for name in ctx.names:
        ind = ctx.camp.indenters[name]
        d_mm = ind.diameter * 1e3
        bracket = ctx.hc_bracket(name)
        if bracket is not None:
            lo, hi = bracket
            ax.errorbar(
                [d_mm / SIDE],
                [np.sqrt(lo * hi) * 1e3],
                yerr=[[(np.sqrt(lo * hi) - lo) * 1e3], [(hi - np.sqrt(lo * hi)) * 1e3]],
                fmt="none",
                ecolor=ctx.color[name],
                elinewidth=1.0,
                capsize=2.5,
                alpha=0.8,
                zorder=2,
            )
            n_brackets += 1
        hcs = crit.critical_height[crit.indenter == name]
        if not hcs.size:
            continue
        filled = name in sim
        ax.plot(
            np.full(hcs.size, d_mm),
            hcs * 1e3,
            ctx.marker[name],
            ms=4.5,
            color=ctx.color[name] if filled else "white",
            mec="k" if filled else ctx.color[name],
            mew=0.6 if filled else 1.1,
            ls="none",
            zorder=3,
        )
        if sigma:
            # Above the markers, caps wider than them: a bar shorter than the marker still shows.
            ax.errorbar(
                np.full(hcs.size, d_mm),
                hcs * 1e3,
                yerr=[hcs * (1 - np.exp(-sigma)) * 1e3, hcs * (np.exp(sigma) - 1) * 1e3],
                fmt="none",
                ecolor="k",
                elinewidth=0.8,
                capsize=3.5,
                capthick=0.8,
                zorder=3.5,
            )
        if not filled:
            ax.annotate(
                plain_label(name),
                (d_mm * SIDE, ctx.hc_meas[name] * 1e3),
                xytext=(5, -2),
                textcoords="offset points",
                fontsize="small",
                color="0.3",
                va="top",
            )
    return n_brackets


def _fig5_measured_legend(ctx: FigureContext, sigma: float | None, n_brackets: int) -> list[tuple[Any, str]]:
    """Legend entries of the measured points and the brackets."""
    sim = set(ctx.proc.psi_indenters)
    handles: list[tuple[Any, str]] = []
    err_note = rf" $\pm\sigma$ ({sigma:.2g} in ln $h_c$)" if sigma else ""
    if sim:
        handles.append(
            (
                proxy(marker="o", ls="none", color="0.55", mec="k", mew=0.6, ms=5.5),
                f"measured $h_c$, similar balls ({len(sim)}){err_note}",
            )
        )
    if set(ctx.hc_meas) - sim:
        handles.append(
            (
                proxy(marker="o", ls="none", mfc="white", mec="0.35", mew=1.1, ms=5.5),
                "measured $h_c$, not similar (left out)",
            )
        )
    if n_brackets:
        handles.append(
            (
                proxy(marker="_", ls="-", color="0.45", lw=1.0, ms=5),
                "clean drops: highest stuck to lowest bounced $h$",
            )
        )
    return handles


def _fig5_psi_line(ctx: FigureContext, ax: Any) -> tuple[Any, str]:
    """Return the regression line of slope ψ (Eq 19) with its band; its legend entry."""
    proc = ctx.proc
    ds = np.array([ctx.camp.indenters[n].diameter for n in proc.psi_indenters])
    grid = np.geomspace(ds.min() / 1.12, ds.max() * 1.12, 50)
    assert proc.psi.value is not None and proc.psi_intercept is not None  # drawn only where ψ was fitted
    lab = rf"regression $\psi$ = {pm(proc.psi.value, proc.psi.stderr)}"
    if proc.n_from_psi.value is not None:
        lab += f"\n→ $n$ = {pm(proc.n_from_psi.value, proc.n_from_psi.stderr)} (Eq 19)"
    h = ax.plot(
        grid * 1e3,
        np.exp(proc.psi_intercept + proc.psi.value * np.log(grid)) * 1e3,
        "-",
        color="k",
        lw=1.0,
        zorder=2,
    )[0]
    band = ctx.psi_band(grid)
    if band is not None:
        ax.fill_between(grid * 1e3, band[0] * 1e3, band[1] * 1e3, color="0.5", alpha=0.25, lw=0, zorder=1)
        lab += "; band ±1 s.e."
    return h, lab


def _fig5_axes(ctx: FigureContext, ax: Any) -> None:
    """Log axes with the indenters' diameters as ticks, labels, and the title when ψ is undefined."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    ax.set_xscale("log")
    ax.set_yscale("log")
    diam = sorted({round(ctx.camp.indenters[n].diameter * 1e3, 6) for n in ctx.names})
    ax.xaxis.set_major_locator(FixedLocator(diam))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _p: f"{x:g}"))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xlim(diam[0] / 1.25, diam[-1] * 1.25)
    log_ticks(ax.yaxis)
    ax.set_xlabel("diameter of curvature $D$ [mm]")
    ax.set_ylabel("critical height $h_c$ [mm]")
    if ctx.proc.psi.value is None:
        ax.set_title(r"$\psi$ undefined (needs measured $h_c$ of two sizes of similar balls)", fontsize="medium")


def _fig5_fitted(ctx: FigureContext, ax: Any) -> tuple[Any, str]:
    """Return the joint fit's shared-model h_c ± its standard error; its legend entry."""
    names = list(ctx.hc_fit)
    se = [ctx.hc_fit_stderr.get(n) for n in names]
    h = ax.errorbar(
        [ctx.camp.indenters[n].diameter * 1e3 * SIDE for n in names],
        [ctx.hc_fit[n] * 1e3 for n in names],
        yerr=[(0.0 if s is None else s) * 1e3 for s in se],
        fmt="x",
        color="0.15",
        ms=5,
        mew=1,
        elinewidth=0.8,
        capsize=2,
        zorder=4,
    )
    lab = "joint fit, shared-model $h_c$" + (" ± s.e." if any(s for s in se) else "")
    return h, lab


def fig8_master_curve(ctx: FigureContext) -> Figure | str:
    """Fig 8: the master curve of Eq 25 with the β regression and the joint fit."""
    proc = ctx.proc
    m = proc.master
    if m is None or not m.used.any():
        return "no master-curve points (needs α0 from talc and clean bounces of indenters with a measured h_c)"
    fig, ax = single(ctx, figsize=(4.8, 4.2))
    adjust(fig, left=0.13, right=0.97, bottom=0.27, top=0.94)
    for name in ctx.names:
        sel = (m.indenter == name) & m.used
        if sel.any():
            ax.plot(
                m.x[sel],
                m.y[sel],
                ctx.marker[name],
                ms=3.5,
                color=ctx.color[name],
                mec="k",
                mew=0.25,
                label=plain_label(name),
                zorder=3,
            )
    x = m.x[m.used]
    grid = np.geomspace(x.min() / 1.1, x.max() * 1.1, 50)
    lines = []
    if proc.beta.value is not None:
        b, a = proc.beta.value, proc.master_intercept.value
        assert a is not None  # a fitted β has its intercept
        lab = rf"regression: $\beta$ = {pm(b, proc.beta.stderr)}"
        if proc.n_from_beta.value is not None:
            lab += f" → $n$ = {pm(proc.n_from_beta.value, proc.n_from_beta.stderr)} (Eq 26)"
        lines.append(ax.plot(grid, a * grid**b, "-", color="k", lw=1.1, label=lab, zorder=2)[0])
    ax.set_xscale("log")
    ax.set_yscale("log")
    log_ticks(ax.xaxis)
    log_ticks(ax.yaxis, subs=(1.0, 1.5, 2.0, 3.0, 5.0, 7.0))
    ax.set_xlabel("reduced drop height $h/h_c$")
    ax.set_ylabel(r"$(\alpha_0 h - h')/h_c$")
    if proc.n_master_excluded:
        ax.text(
            0.98,
            0.03,
            rf"{proc.n_master_excluded} point(s) with $\alpha_0 h - h' \leq 0$ not shown",
            ha="right",
            transform=ax.transAxes,
            fontsize="small",
            color="0.3",
        )

    if ctx.pset is not None:
        lines.append(
            ax.plot(
                grid,
                ctx.pset.alpha0 * grid**ctx.pset.beta,
                "--",
                color="0.25",
                lw=0.9,
                label=rf"Eq 25 with the joint fit ($\beta$ = {ctx.pset.beta:.3f})",
                zorder=2,
            )[0]
        )
    handles, labels = ax.get_legend_handles_labels()
    pts = [(h, lab) for h, lab in zip(handles, labels, strict=True) if h not in lines]
    if lines:
        # Below the axes: inside, the upper left holds the points at large h/h_c.
        first = legend_below(ax, lines, [ln.get_label() for ln in lines], fontsize="small", anchor=-0.17)
        if first.axes is ax:
            ax.add_artist(first)
    ax.legend(
        *zip(*pts, strict=True),
        fontsize="small",
        ncol=2 if len(pts) > 5 else 1,
        loc="lower right",
        handletextpad=0.2,
        columnspacing=0.8,
        borderaxespad=0.9 if proc.n_master_excluded else 0.5,
    )
    return fig
