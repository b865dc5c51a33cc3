"""Time-series figures: a single drop's contact history, and a video track with its fitted flights.

The contact history is that of ``rebound simulate --out`` on a one-drop scene; the track is that of
``rebound track --png/--svg``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from reboundfit.campaign.track import TrackResult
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


def track_figure(result: TrackResult, title: str = "") -> Any:
    """Draw a video track: the frames, the fitted flights, the impacts and the apexes (mm against s).

    Heights are above the rest level (the ball's centre at contact), in mm from the track's scale
    (given, or from gravity); frames left out of the fit (beside the impacts) are drawn hollow.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=figure_size(2, 7.0, 3.8))
    t, h = result.track.time, result.height() * 1e3
    used = np.setdiff1d(np.arange(len(t)), result.excluded)
    ax.plot(t[used], h[used], ".", ms=3, color="C0", label="frames fitted")
    if len(result.excluded):
        ax.plot(t[result.excluded], h[result.excluded], "o", ms=3, mfc="none", color="0.5", label="frames left out")
    for k, (a, b) in enumerate(result.flights):
        lo, hi = result.params[a], result.params[b]
        if k == 0:  # the release: from its apex or the first frame fitted, whichever is earlier
            lo = max(lo, min(result.apex_time[0], t[result.frames[0][0]]))
        hi = min(hi, t[-1]) if result.names[b] == "u_end" else hi  # a flight the track's end cuts
        tt = np.linspace(lo, hi, 200)
        ax.plot(tt, result.flight_curve(k, tt) * 1e3, color="C1", lw=1.0, label="fitted flights" if k == 0 else None)
    ax.errorbar(
        result.apex_time, result.apex_height * 1e3, yerr=result.apex_height_sd * 1e3, fmt="v", ms=4, color="C3",
        label="apexes",
    )  # fmt: skip
    tau = result.impact_times
    ax.plot(tau, np.zeros_like(tau), "x", color="C2", ms=5, label="impacts")
    ax.axhline(0.0, color="0.4", lw=0.6)
    scale = "from gravity" if result.scale_source == "gravity" else result.scale_source.replace("_", " ")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"height above rest [mm] (scale {scale})")
    ax.legend(fontsize="small", loc="upper right")
    if title:
        ax.set_title(title, fontsize="medium")
    if fig.get_layout_engine() is None:  # a managed layout (--style paper) places the axes itself
        fig.tight_layout()
    return fig
