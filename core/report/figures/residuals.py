"""Figures of the opt-in models: the talc h'/h under both bulk losses, and the dynamics fit's residuals.

The residuals figure of a ``rebound fit`` report.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.report.figures.context import FigureContext, adjust, figure_size, log_ticks, proxy
from reboundfit.report.format import plain_label

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from reboundfit.fitting.result import Residuals


def residuals(ctx: FigureContext) -> Figure | str:
    """Return the joint fit's normalised residuals and the master-curve regression's, side by side."""
    from matplotlib.figure import Figure

    m = ctx.proc.master
    has_master = m is not None and m.used.sum() >= 2 and ctx.proc.beta.value is not None
    fig = Figure(figsize=figure_size(2, 7.4, 3.1))
    axes = fig.subplots(1, 2)
    adjust(fig, left=0.075, right=0.85, bottom=0.15, top=0.91, wspace=0.3)
    ax = axes[1]
    if has_master:
        assert m is not None and ctx.proc.beta.value is not None and ctx.proc.master_intercept.value is not None
        u = m.used
        lx, ly = np.log(m.x[u]), np.log(m.y[u])
        pred = math.log(ctx.proc.master_intercept.value) + ctx.proc.beta.value * lx
        for n in dict.fromkeys(m.indenter[u].tolist()):
            # Each indenter its own marker as well as colour (colour alone fails under colour blindness).
            sel = m.indenter[u] == n
            ax.plot(m.x[u][sel], (ly - pred)[sel], ctx.marker.get(n, "o"), ms=3.2, color=ctx.color.get(n, "0.5"),
                    mec="k", mew=0.2, ls="none", zorder=3)  # fmt: skip
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_xscale("log")
        log_ticks(ax.xaxis)
        ax.set_xlabel("reduced drop height $h/h_c$")
        ax.set_ylabel("ln residual of the Eq 25 regression")
        ax.set_title("(b) master curve (paper's procedure)", fontsize="medium")
    else:
        ax.axis("off")
        ax.text(0.5, 0.5, "no master curve", ha="center", transform=ax.transAxes)
    ax = axes[0]
    ax.set_xscale("log")
    h = ctx.camp.drops.drop_height
    wide = h.size > 0 and h.max() / h.min() > 150  # more than ~2 decades in a narrow panel: label decades only
    log_ticks(ax.xaxis, subs=(1.0,) if wide else (1.0, 2.0, 5.0))
    for yy in (-2, 2):
        ax.axhline(yy, color="0.5", ls=":", lw=0.8)  # the ±2 bands
    ax.axhline(0, color="0.3", lw=0.6)
    ax.set_xlabel("drop height $h$; measured $h_c$ for 'critical' [mm]")
    ax.set_ylabel(r"normalised residual (data − model)/$\sigma$")
    ax.set_title("(a) joint fit", fontsize="medium")

    res = None if ctx.joint is None else ctx.joint.residuals
    if not res and not has_master:
        return "no residuals (no joint fit and no master curve)"
    block_marker = {"talc": "s", "clean": "o", "bounce": "^", "stuck": "v", "critical": "D"}
    pts = {} if not res else _points(ctx, res)
    for blk, (xs, zs, cs) in pts.items():
        ax.scatter(
            xs, zs, s=9, c=cs, marker=block_marker.get(blk, "o"), edgecolors="k", linewidths=0.2, alpha=0.9, zorder=3
        )
    if not pts:
        ax.text(0.5, 0.5, "no joint fit", ha="center", transform=ax.transAxes)
    fitted = set() if not res else set(res.indenter.tolist())
    shown = [n for n in ctx.names if n in fitted or (m is not None and n in set(m.indenter))]
    mk = (lambda n: ctx.marker[n]) if has_master else (lambda n: "o")
    handles = [
        proxy(marker=mk(n), ls="none", color=ctx.color[n], mec="k", mew=0.3, label=plain_label(n)) for n in shown
    ]
    blocks = [proxy(marker=block_marker.get(b, "o"), ls="none", color="0.6", mec="k", mew=0.3, label=b) for b in pts]
    # Beside panel (b), outside both panels (a managed layout makes room for them): the indenters
    # (colour in both panels, marker in (b)) above, the blocks of (a) (marker) below.
    where = {"fontsize": "small", "frameon": False, "handletextpad": 0.2, "borderaxespad": 0.0}
    first = axes[1].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.03, 1.0), **where)
    if blocks:
        axes[1].add_artist(first)
        axes[1].legend(handles=blocks, loc="lower left", bbox_to_anchor=(1.03, 0.0), title="(a)", ncol=2, **where)
    return fig


def _points(ctx: FigureContext, res: Residuals) -> dict[str, tuple[np.ndarray, np.ndarray, list[Any]]]:
    """Return the points of the residual panel, per block.

    In order of first appearance: h [mm] (the measured, else fitted, h_c for a critical height), normalised residual
    and colour of each residual that can be drawn.
    """
    x = np.where(np.isfinite(res.drop_height_m), res.drop_height_m, np.nan)
    for name in set(res.indenter[res.block == "critical"].tolist()):
        hc = ctx.hc_meas.get(name) or ctx.hc_fit.get(name)
        x[(res.block == "critical") & (res.indenter == name) & np.isnan(x)] = np.nan if hc is None else hc
    z = res.normalized
    with np.errstate(invalid="ignore"):
        drawn = (x > 0) & np.isfinite(z)
    pts: dict[str, tuple[np.ndarray, np.ndarray, list[Any]]] = {}
    for blk in dict.fromkeys(res.block[drawn].tolist()):
        sel = drawn & (res.block == blk)
        pts[blk] = (x[sel] * 1e3, z[sel], [ctx.color.get(n, "0.5") for n in res.indenter[sel].tolist()])
    return pts


def bulk_loss_talc(ctx: FigureContext) -> Figure | str:
    """Talc h'/h against h: the data, the constant α0 and the viscoelastic α0(h) = e(√(2gh))² per indenter."""
    from matplotlib.figure import Figure

    from reboundfit.fitting.variants import talc_alpha0

    bl = ctx.result.bulk_loss
    if bl is None:
        return "no bulk-loss fit"
    fig = Figure(figsize=figure_size(1, 5.2, 3.6))
    ax = fig.subplots()
    adjust(fig, left=0.12, right=0.97, bottom=0.13, top=0.91)
    d = ctx.camp.drops
    talc = (d.surface == "talc") & (d.rebound_height > 0)
    h_all = d.drop_height[talc]
    grid = np.geomspace(h_all.min() / 1.3, h_all.max() * 1.3, 200)
    for name in ctx.names:
        sel = talc & (d.indenter == name)
        if not sel.any():
            continue
        c = ctx.color[name]
        ax.plot(
            d.drop_height[sel] * 1e3,
            d.rebound_height[sel] / d.drop_height[sel],
            ctx.marker[name],
            color=c,
            ms=4,
            mfc="none",
            label=plain_label(name),
        )
        ind = ctx.camp.indenters[name]
        a = talc_alpha0(grid, bl.viscoelastic.value, ind.radius, ind.mass, bl.reduced_modulus)
        ax.plot(grid * 1e3, a, color=c, lw=1.0)
    a0 = bl.constant.value
    ax.axhline(a0, color="0.3", ls="--", lw=0.9, label=rf"constant $\alpha_0$ = {a0:.4g}")
    ax.plot([], [], color="0.3", lw=1.0, label=f"viscoelastic, A = {bl.viscoelastic.value:.3g} s")
    ax.set_xscale("log")
    ax.set_xlabel("drop height $h$ [mm]")
    ax.set_ylabel("talc $h'/h$")
    ax.set_title(f"Bulk loss: ΔAIC (viscoelastic − constant) = {bl.delta_aic:.3g}", fontsize="medium")
    ax.legend(fontsize="small")
    return fig


def dynamics_residuals(ctx: FigureContext) -> Figure | str:
    """Normalised residuals of the talc and clean rebounds: closed form and dynamics side by side."""
    from matplotlib.figure import Figure

    dyn = ctx.result.dynamics
    if dyn is None:
        return "no dynamics fit"
    fig = Figure(figsize=figure_size(2, 7.4, 3.1))
    axes = fig.subplots(1, 2, sharey=True)
    adjust(fig, left=0.08, right=0.98, bottom=0.15, top=0.9, wspace=0.08)
    for ax, rows, title, aic in (
        (axes[0], dyn.closed_form_residuals, "(a) closed form (Eqs 17, 22)", dyn.closed_form_aic),
        (axes[1], dyn.residuals, "(b) time-resolved dynamics", dyn.aic),
    ):
        for r in rows:
            # The indenter by colour and marker (never colour alone), the block by fill.
            c = ctx.color.get(r["indenter"], "0.5")
            mk = ctx.marker.get(r["indenter"], "o")
            ax.plot(
                r["drop_height_m"] * 1e3, r["residual"], mk, color=c, ms=3.5, mfc=c if r["block"] == "clean" else "none"
            )
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_xscale("log")
        ax.set_xlabel("drop height $h$ [mm]")
        ax.set_title(f"{title}, AIC = {aic:.4g}", fontsize="medium")
    axes[0].set_ylabel("($h'$ − model)/$\\sigma$  (filled: clean, open: talc)")
    return fig
