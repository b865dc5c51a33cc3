"""The figure of a single drop's contact history (``rebound simulate --out`` of a one-drop scene)."""

from __future__ import annotations

from typing import Any

import numpy as np

from reboundfit.report.figures.context import figure_size, pyplot
from reboundfit.simulation.contact import TimeSeries


def timeseries_figure(series: TimeSeries, title: str = "") -> Any:
    """Make the figure of penetration and contact radius, force, and energies against time (a drop's contact)."""
    plt = pyplot()
    c = {k: np.asarray(v) for k, v in series.columns.items()}
    t = c["time_s"] * 1e3
    fig, axes = plt.subplots(2, 2, figsize=figure_size(2, 8.0, 5.6))
    ax = axes[0, 0]
    ax.plot(t, c["penetration_m"] * 1e6, label=r"penetration $\delta$")
    ax.plot(t, c["contact_radius_m"] * 1e6, ls="--", label="contact radius $a$")
    ax.set_ylabel(r"$\delta$, $a$ [µm]")
    ax.legend(fontsize="small")
    ax = axes[0, 1]
    ax.plot(t, c["force_N"] * 1e3, color="C2")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("force $P$ [mN]")
    ax = axes[1, 0]
    ax.plot(c["penetration_m"] * 1e6, c["force_N"] * 1e3, color="C3")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel(r"penetration $\delta$ [µm]")
    ax.set_ylabel("force $P$ [mN]")
    ax = axes[1, 1]
    styles = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)))
    for (key, label), ls in zip(
        (
            ("kinetic_J", "kinetic"),
            ("elastic_J", "elastic"),
            ("bulk_loss_J", "bulk loss"),
            ("crack_drag_J", "crack drag"),
            ("interface_work_J", "interface work"),
            ("viscous_loss_J", "viscous loss"),
        ),
        styles,
        strict=True,
    ):
        if key in c and np.any(c[key] != 0):
            ax.plot(t, c[key] * 1e6, ls=ls, label=label)
    ax.set_ylabel("energy [µJ]")
    ax.legend(fontsize="small")
    for a in (axes[0, 0], axes[0, 1], axes[1, 1]):
        a.set_xlabel("time [ms]")
    span = float(t[-1] - t[0]) if t.size else 0.0
    last = -np.inf
    for name, start in series.phases[1:]:
        for a in (axes[0, 0], axes[0, 1], axes[1, 1]):
            a.axvline(start * 1e3, color="0.6", ls=":", lw=0.7)
        if start * 1e3 - last > 0.08 * span:  # phase names closer than that overlapped
            axes[0, 1].annotate(name, (start * 1e3, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2),
                                textcoords="offset points", fontsize="x-small", color="0.4", rotation=90,
                                va="top")  # fmt: skip
            last = start * 1e3
    if title:
        fig.suptitle(title, fontsize="medium")
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    return fig
