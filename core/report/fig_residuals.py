"""The residuals figure of a ``rebound fit`` report."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.report.figure_context import FigureContext, log_ticks, proxy
from reboundfit.report.format import plain_label

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from reboundfit.analysis.joint_result import Residuals


def residuals(ctx: FigureContext) -> Figure | str:
    """The joint fit's normalised residuals and the master-curve regression's, side by side."""
    from matplotlib.figure import Figure

    m = ctx.proc.master
    has_master = m is not None and m.used.sum() >= 2 and ctx.proc.beta.value is not None
    fig = Figure(figsize=(7.4, 3.1))
    axes = fig.subplots(1, 2)
    fig.subplots_adjust(left=0.075, right=0.85, bottom=0.15, top=0.91, wspace=0.3)
    ax = axes[1]
    if has_master:
        u = m.used
        lx, ly = np.log(m.x[u]), np.log(m.y[u])
        pred = math.log(ctx.proc.master_intercept.value) + ctx.proc.beta.value * lx
        cols = [ctx.color.get(n, "0.5") for n in m.indenter[u]]
        ax.scatter(m.x[u], ly - pred, s=9, c=cols, marker="o", edgecolors="k", linewidths=0.2, zorder=3)
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_xscale("log")
        log_ticks(ax.xaxis)
        ax.set_xlabel("reduced drop height $h/h_c$")
        ax.set_ylabel("ln residual of the Eq 25 regression")
        ax.set_title("(b) master curve (paper's procedure)", fontsize=8)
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
    ax.set_title("(a) joint fit", fontsize=8)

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
    handles = [proxy(marker="o", ls="none", color=ctx.color[n], mec="k", mew=0.3, label=plain_label(n)) for n in shown]
    if pts:
        handles += [proxy(ls="none", label=" ")]
        handles += [
            proxy(marker=block_marker.get(b, "o"), ls="none", color="0.6", mec="k", mew=0.3, label=b) for b in pts
        ]
    fig.legend(
        handles=handles, loc="center left", bbox_to_anchor=(0.855, 0.5), fontsize=6.5, frameon=False, handletextpad=0.2
    )
    return fig


def _points(ctx: FigureContext, res: Residuals) -> dict[str, tuple[np.ndarray, np.ndarray, list[Any]]]:
    """Per block (in order of first appearance): h [mm] (the measured, else fitted, h_c for a critical
    height), normalised residual and colour of each residual that can be drawn."""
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
