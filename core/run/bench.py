"""``rebound bench``: what accuracy costs in time.

Drops
    The paper's ball 3 on the paper's rubber (effects ``bulk_loss`` + ``adhesion``)
    at a height near its critical height (1.05 h_c) and far from it (10 h_c), with
    h_c the dynamics' own critical height.  The closed form (Eq 18) is compared with
    the dynamics at rtol 1e-3, 1e-6, 1e-9 and 1e-12: the default integrator ``auto``
    (exact phases, drops integrated together; timed on a batch of :data:`DYNAMICS_BATCH`
    drops) and several solve_ivp methods (one drop at a time): median time per drop over
    repeats, and the error in h' against a DOP853 reference at rtol 1e-13.  For the closed
    form that error is the *model* error of the paper's approximation ⟨V⟩ = a_max/τ, not a numerical one.
Uncertainties
    Covariance stderr, profile likelihood and bootstrap (100 and 1000 resamples)
    of the joint fit (:func:`uncertainty_section`, provided by ``reboundfit.run.bench``).

What the joint fit's uncertainties cost in time (rows for ``rebound bench``).

On a sample-like campaign (all ten Table I indenters, talc runs with balls 3
and 6, a measured h_c each) drawn from the paper's parameters with the default
error model and a fixed seed (:func:`reboundfit.simulation.closed_form.sample_like_campaign`),
time :func:`reboundfit.fitting.joint.fit_joint` with each interval method.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from reboundfit.catalog import CATALOG
from reboundfit.equations.heights import rebound_height_energy
from reboundfit.equations.model import indenter_critical_height
from reboundfit.fitting.joint import fit_joint
from reboundfit.params import PAPER, ParameterSet
from reboundfit.report.figures.context import adjust, figure_size, legend_below, pyplot, series_style
from reboundfit.simulation import dynamics
from reboundfit.simulation.closed_form import sample_like_campaign

#: Seed of the benchmark campaign.
BENCH_SEED = 20240601

_METHODS = (
    ("covariance", "covariance", 0),
    ("profile", "profile", 0),
    ("bootstrap-100", "bootstrap", 100),
    ("bootstrap-1000", "bootstrap", 1000),
)
_SHOWN = ("alpha0", "n", "kw", "w")


def uncertainty_rows(quick: bool = False) -> list[dict[str, Any]]:
    """One row per interval method: its time and the 95 % intervals it gives.

    Parameters
    ----------
    quick
        One timed run per method (a few tenths of a second in all) instead of
        the median of five.

    Returns
    -------
    list of dict
        ``{"method", "time_s", "interval_time_s", "intervals": {param: [lo, hi]}, "values": {param: value}}``
        where ``time_s`` is the whole :func:`fit_joint` call (fit, intervals and
        the free-h_c comparison) [s], ``interval_time_s`` the intervals alone [s],
        and ``intervals`` are in SI (``kw`` in J m^-(2+n) s^n, ``w`` in J m^-2).
    """
    campaign = sample_like_campaign(seed=BENCH_SEED)
    kwargs: dict[str, Any] = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson, "k": PAPER.k}
    fit_joint(campaign, intervals="covariance", **kwargs)  # warm-up: lmfit and scipy imports
    repeats = 1 if quick else 5
    rows: list[dict[str, Any]] = []
    for label, method, nboot in _METHODS:
        times: list[float] = []
        itimes: list[float] = []
        result = None
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = fit_joint(campaign, intervals=method, bootstrap=nboot, seed=0, **kwargs)
            times.append(time.perf_counter() - t0)
            itimes.append(result.timing_s["intervals"])
        assert result is not None
        ps = result.parameters
        rows.append(
            {
                "method": label,
                "time_s": statistics.median(times),
                "interval_time_s": statistics.median(itimes),
                "intervals": {p: [ps[p].ci_low, ps[p].ci_high] for p in _SHOWN},
                "values": {p: ps[p].value for p in _SHOWN},
            }
        )
    return rows


def main() -> None:  # pragma: no cover - a manual entry point
    """Print the rows as a table (``python -m reboundfit.run.bench``)."""
    rows = uncertainty_rows(quick=False)
    print(f"{'method':<16}{'time [s]':>10}{'intervals [s]':>15}  alpha0 / n / kw 95 % intervals")
    for r in rows:
        iv = r["intervals"]
        txt = "  ".join(f"{p} [{iv[p][0]:.4g}, {iv[p][1]:.4g}]" for p in ("alpha0", "n", "kw"))
        print(f"{r['method']:<16}{r['time_s']:>10.4f}{r['interval_time_s']:>15.4f}  {txt}")


if __name__ == "__main__":  # pragma: no cover
    main()


RTOLS: tuple[float, ...] = (1e-3, 1e-6, 1e-9, 1e-12)
REFERENCE_RTOL = 1e-13
REFERENCE_METHOD = "DOP853"
#: Methods of the full bench, and the rtols at which each is timed (implicit ones are slow).
METHODS_FULL: dict[str, tuple[float, ...]] = {
    "auto": RTOLS,
    "DOP853": RTOLS,
    "RK45": RTOLS,
    "LSODA": RTOLS,
    "Radau": (1e-3, 1e-6, 1e-9),
}
METHODS_QUICK: dict[str, tuple[float, ...]] = {"auto": RTOLS, "DOP853": RTOLS, "RK45": (1e-3, 1e-6, 1e-9)}
HEIGHT_FACTORS: tuple[tuple[str, float], ...] = (("near", 1.05), ("far", 10.0))
CLOSED_FORM_BATCH = 100_000
#: Drops integrated together when ``auto`` is timed (the size of a sweep); time per drop = batch / size.
DYNAMICS_BATCH = 300
#: The target: an adhesive drop to 1e-6 relative accuracy in less than this per drop under ``auto`` [s].
TARGET_TIME = 1e-3


@dataclass(frozen=True)
class BenchSetup:
    """The drop the bench times.

    Attributes
    ----------
    params
        Rubber and adhesion parameters.
    indenter
        Catalog name.
    critical_height
        The dynamics' h_c [m] (bisection at the reference tolerance).
    eq17_critical_height
        Eq 17's h_c with the paper's constant [m].
    """

    params: ParameterSet
    indenter: str
    critical_height: float
    eq17_critical_height: float


def _model(params: ParameterSet, name: str, rtol: float, method: str) -> dynamics.DropModel:
    ind = CATALOG[name]
    return dynamics.DropModel(
        mass=ind.mass,
        radius=ind.radius,
        elastic_constant=params.elastic_constant,
        alpha0=params.alpha0,
        adhesion=(params.w, params.k, params.n),
        rtol=rtol,
        method=method,
    )


def setup(params: ParameterSet = PAPER, indenter: str = "ball3") -> BenchSetup:
    """Find the dynamics' critical height of ``indenter`` (reference tolerance) and Eq 17's."""
    ref = _model(params, indenter, REFERENCE_RTOL, REFERENCE_METHOD)
    hc = dynamics.critical_height(ref, tolerance=1e-9).critical_height
    return BenchSetup(params, indenter, hc, indenter_critical_height(CATALOG[indenter], params))


def _median_time(func: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def closed_form_rebound(params: ParameterSet, name: str, heights: np.ndarray) -> np.ndarray:
    """Eq 18 rebound heights [m] of ``name`` (paper's Hertz constant), vectorised."""
    ind = CATALOG[name]
    h_prime = rebound_height_energy(
        heights,
        mass=ind.mass,
        radius=ind.radius,
        elastic_constant=params.elastic_constant,
        alpha0=params.alpha0,
        n=params.n,
        kw=params.kw,
    )
    return np.asarray(h_prime, dtype=float)


def drop_rows(
    quick: bool = False,
    repeats: int | None = None,
    bench: BenchSetup | None = None,
    progress: Callable[[str], None] | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[BenchSetup, list[dict[str, Any]]]:
    """Time the closed form and the dynamics near and far from h_c.

    Parameters
    ----------
    quick
        Fewer methods and repeats (finishes in well under 30 s).
    repeats
        Timings per configuration (median reported); default 5 quick, 15 full.
    bench
        A precomputed :func:`setup`.
    progress
        Called with a label before each configuration.
    on_row
        Called with each row as soon as it is measured (``rebound bench`` prints it then).

    Returns
    -------
    setup, rows
        Each row: ``height`` ("near"/"far"), ``drop_height_m``, ``model``
        ("closed form" or "dynamics"), ``method``, ``rtol``, ``time_per_drop_s``,
        ``rebound_height_m``, ``reference_rebound_height_m``, ``abs_error_m``,
        ``rel_error``, ``residual_rel`` (energy residual / kinetic_in), ``nfev``, ``stuck``.
    """
    b = setup() if bench is None else bench
    reps = repeats if repeats is not None else (5 if quick else 15)
    methods = METHODS_QUICK if quick else METHODS_FULL
    rows: list[dict[str, Any]] = []

    def add(row: dict[str, Any]) -> None:
        rows.append(row)
        if on_row is not None:
            on_row(row)

    for label, factor in HEIGHT_FACTORS:
        h = factor * b.critical_height
        ref = dynamics.simulate_drop(_model(b.params, b.indenter, REFERENCE_RTOL, REFERENCE_METHOD), h)
        ref_h = ref.rebound_height
        # Closed form: one vectorised batch of 1e5 drops, time per drop = batch time / 1e5.
        if progress:
            progress(f"{label}: closed form")
        batch = np.full(CLOSED_FORM_BATCH, h)
        t_batch, out = _median_time(partial(closed_form_rebound, b.params, b.indenter, batch), max(3, reps // 3))
        cf = float(out[0])
        add(
            _row(
                label,
                h,
                "closed form",
                "Eq 18",
                None,
                t_batch / CLOSED_FORM_BATCH,
                cf,
                ref_h,
                None,
                0,
                cf == 0.0,
                batch_time=t_batch,
            )
        )
        for method, rtols in methods.items():
            for rtol in rtols:
                if progress:
                    progress(f"{label}: {method} rtol {rtol:g}")
                t, d = _time_drop(_model(b.params, b.indenter, rtol, method), h, reps)
                e = d.contact.energy
                add(
                    _row(
                        label,
                        h,
                        "dynamics",
                        method,
                        rtol,
                        t,
                        d.rebound_height,
                        ref_h,
                        e["residual_J"] / e["kinetic_in_J"],
                        d.contact.nfev,
                        d.stuck,
                    )
                )
    return b, rows


def _time_drop(model: dynamics.DropModel, h: float, repeats: int) -> tuple[float, dynamics.DropResult]:
    """Median time per drop and the drop: a batch of :data:`DYNAMICS_BATCH` under ``auto``, else one drop."""
    if model.method == dynamics.AUTO_METHOD:
        n = DYNAMICS_BATCH
        dynamics.simulate_drops([model] * 10, [h] * 10)  # warm-up
        t, out = _median_time(lambda: dynamics.simulate_drops([model] * n, [h] * n), repeats)
        return t / n, out[0]
    dynamics.simulate_drop(model, h)  # warm-up
    return _median_time(lambda: dynamics.simulate_drop(model, h), repeats)


def _row(label, h, model, method, rtol, t, reb, ref, residual, nfev, stuck, batch_time=None) -> dict[str, Any]:
    err = abs(reb - ref)
    row = {
        "height": label,
        "drop_height_m": h,
        "model": model,
        "method": method,
        "rtol": rtol,
        "time_per_drop_s": t,
        "rebound_height_m": reb,
        "reference_rebound_height_m": ref,
        "abs_error_m": err,
        "rel_error": err / ref if ref > 0 else None,
        "residual_rel": residual,
        "nfev": nfev,
        "stuck": bool(stuck),
    }
    if batch_time is not None:
        row["batch_size"] = CLOSED_FORM_BATCH
        row["batch_time_s"] = batch_time
    return row


def uncertainty_section(quick: bool) -> list[dict[str, Any]]:
    """Rows of the uncertainties section: covariance, profile likelihood, bootstrap 100 and 1000.

    Delegates to ``reboundfit.run.bench.uncertainty_rows`` (the joint fit's own benchmark).
    """
    return uncertainty_rows(quick)


# ----------------------------------------------------------------------------------------------
# Presentation
# ----------------------------------------------------------------------------------------------


def format_drop_header(b: BenchSetup) -> str:
    """Return the lines of the drops table above its rows."""
    return "\n".join(
        [
            f"Drops: {b.indenter} on the paper's rubber, effects bulk_loss + adhesion; dynamics h_c = "
            f"{b.critical_height * 1e3:.3f} mm (Eq 17: {b.eq17_critical_height * 1e3:.3f} mm)",
            f"reference: {REFERENCE_METHOD} at rtol {REFERENCE_RTOL:g}; time = median per drop "
            f"(closed form: a vectorised batch of {CLOSED_FORM_BATCH:.0e} drops / {CLOSED_FORM_BATCH:.0e}; "
            f"auto: exact phases + drops integrated together, a batch of {DYNAMICS_BATCH} / {DYNAMICS_BATCH})",
            "",
            f"{'height':<16} {'model':<12} {'method':<7} {'rtol':>6} {'time/drop':>10} {'h_prime [mm]':>13} "
            f"{'|err| [mm]':>10} {'rel err':>8} {'E resid':>8} {'nfev':>5}",
        ]
    )


def format_drop_row(r: dict[str, Any]) -> str:
    """One row of the drops table."""
    rtol = "-" if r["rtol"] is None else f"{r['rtol']:.0e}"
    rel = "-" if r["rel_error"] is None else f"{r['rel_error']:.1e}"
    res = "-" if r["residual_rel"] is None else f"{r['residual_rel']:.0e}"
    where = f"{r['height']} {r['drop_height_m'] * 1e3:.1f}mm"
    return (
        f"{where:<16} {r['model']:<12} {r['method']:<7} {rtol:>6} {_fmt_time(r['time_per_drop_s']):>10} "
        f"{r['rebound_height_m'] * 1e3:13.6f} {r['abs_error_m'] * 1e3:10.1e} {rel:>8} {res:>8} "
        f"{r['nfev']:5d}"
    )


def format_drop_footer(rows: Sequence[dict[str, Any]]) -> str:
    """Return the line under the drops table (the closed form's batch), or ``""``."""
    cf = [r for r in rows if r["model"] == "closed form"]
    return f"\nclosed form: {CLOSED_FORM_BATCH:.0e} drops in {cf[0]['batch_time_s'] * 1e3:.1f} ms" if cf else ""


def format_drop_table(b: BenchSetup, rows: Sequence[dict[str, Any]]) -> str:
    """Return the drops table as plain text."""
    footer = format_drop_footer(rows)
    return "\n".join([format_drop_header(b), *map(format_drop_row, rows)]) + ("\n" + footer if footer else "")


def format_uncertainty_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return the uncertainties rows of :func:`uncertainty_section` as plain text."""
    if not rows:
        return "Uncertainties: (no rows)"
    params = list(rows[0].get("intervals", {}))
    lines = [
        "Uncertainties of the joint fit (sample-like synthetic campaign): time and 95 % intervals",
        f"{'method':<16} {'fit+CI [s]':>10} {'CI [s]':>8}  " + "  ".join(f"{p:<22}" for p in params),
    ]
    for r in rows:
        cells = []
        for p in params:
            lo, hi = r["intervals"][p]
            cells.append(f"{_cell(lo)} .. {_cell(hi)}" if lo is not None and hi is not None else "-")
        lines.append(
            f"{r['method']:<16} {r['time_s']:10.3f} {r['interval_time_s']:8.3f}  "
            + "  ".join(f"{c:<22}" for c in cells)
        )
    return "\n".join(lines)


def _cell(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_cell(v) for v in x) + "]"
    return "-" if x is None else str(x)


def _fmt_time(t: float) -> str:
    if t < 1e-6:
        return f"{t * 1e9:.0f} ns"
    if t < 1e-3:
        return f"{t * 1e6:.1f} µs"
    if t < 1.0:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def error_time_figure(b: BenchSetup, rows: Sequence[dict[str, Any]]) -> Any:
    """Log-log plot of the relative error in h' against the time per drop."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=figure_size(1, 6.0, 4.8))
    floor = 1e-16
    for label, _ in HEIGHT_FACTORS:
        sub = [r for r in rows if r["height"] == label]
        methods = sorted({r["method"] for r in sub if r["model"] == "dynamics"})
        for i, method in enumerate(methods):
            pts = [r for r in sub if r["method"] == method]
            x = [r["time_per_drop_s"] for r in pts]
            y = [max(r["rel_error"] or floor, floor) for r in pts]
            ident = series_style(i)  # a marker per method, a line style per height: never colour alone
            ax.plot(
                x,
                y,
                marker=ident["marker"],
                color=ident["color"],
                mfc=ident["color"] if label == "near" else "white",
                ls="-" if label == "near" else "--",
                ms=4,
                label=f"{method}, {label} $h_c$",
            )
            # The rtol of the loosest and the tightest point of one series only (every method runs the same
            # tolerances): one label per point, or per series, overlapped.
            ends = ((pts[0], x[0], y[0]), (pts[-1], x[-1], y[-1])) if pts and i == 0 and label == "near" else ()
            for r, xx, yy in ends:
                ax.annotate(f"rtol {r['rtol']:.0e}", (xx, yy), fontsize="x-small", xytext=(3, 2),
                            textcoords="offset points")  # fmt: skip
        for r in sub:
            if r["model"] == "closed form":
                ax.plot(
                    r["time_per_drop_s"],
                    max(r["rel_error"] or floor, floor),
                    marker="*",
                    ms=9,
                    color="k",
                    ls="none",
                    label=f"closed form (Eq 18), {label} $h_c$" if label == "near" else None,
                    mfc="k" if label == "near" else "w",
                )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time per drop [s]")
    ax.set_ylabel("relative error in $h'$")
    ax.set_title(
        f"{b.indenter}, error against DOP853 at rtol 1e-13\n"
        f"near = 1.05 $h_c$, far = 10 $h_c$ ($h_c$ = {b.critical_height * 1e3:.2f} mm)",
        fontsize="small",
    )
    # Below the axes: inside, it covered the points.
    legend_below(ax, fontsize="small", ncol=2, anchor=-0.24)
    adjust(fig, left=0.14, right=0.97, top=0.9, bottom=0.42)
    return fig


TARGET_RTOLS: tuple[float, ...] = (1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9)


def target_rows(b: BenchSetup, method: str = "auto", repeats: int = 15, goal: float = 1e-6) -> list[dict[str, Any]]:
    """For each height, the loosest rtol (of :data:`TARGET_RTOLS`) whose h' is within ``goal`` relative error.

    The target is met when that drop costs less than :data:`TARGET_TIME` (per drop of a batch of
    :data:`DYNAMICS_BATCH` under ``auto``).
    """
    out = []
    for label, factor in HEIGHT_FACTORS:
        h = factor * b.critical_height
        ref = dynamics.simulate_drop(_model(b.params, b.indenter, REFERENCE_RTOL, REFERENCE_METHOD), h).rebound_height
        row: dict[str, Any] = {"height": label, "drop_height_m": h, "method": method, "goal": goal}
        row.update(rtol=None, time_per_drop_s=None, rel_error=None, met=False, target_time_s=TARGET_TIME)
        for rtol in TARGET_RTOLS:
            t, d = _time_drop(_model(b.params, b.indenter, rtol, method), h, repeats)
            rel = abs(d.rebound_height - ref) / ref
            if rel <= goal:
                row.update(rtol=rtol, time_per_drop_s=t, rel_error=rel, met=t < TARGET_TIME)
                break
        out.append(row)
    return out


def format_target_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return the target rows as plain text."""
    lines = [
        f"Target: an adhesive drop to 1e-6 relative accuracy in < {_fmt_time(TARGET_TIME)} per drop "
        f"(auto: in a batch of {DYNAMICS_BATCH}; the loosest rtol that reaches it)"
    ]
    for r in rows:
        if r["rtol"] is None:
            lines.append(f"  {r['height']:<5} {r['method']}: not reached down to rtol {TARGET_RTOLS[-1]:g}")
            continue
        lines.append(
            f"  {r['height']:<5} {r['method']} rtol {r['rtol']:.0e}: {_fmt_time(r['time_per_drop_s'])} per drop, "
            f"rel. error {r['rel_error']:.1e} -> {'met' if r['met'] else 'NOT met'}"
        )
    return "\n".join(lines)
