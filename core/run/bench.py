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
from concurrent.futures import Executor, Future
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


def uncertainty_rows(quick: bool = False, executor: Executor | None = None) -> list[dict[str, Any]]:
    """One row per interval method: its time and the 95 % intervals it gives.

    Parameters
    ----------
    quick
        One timed run per method (a few tenths of a second in all) instead of
        the median of five.
    executor
        Time the methods side by side on this executor (``rebound bench --jobs``): each row's times are
        then the CPU time of its worker (:func:`time.process_time`) and ``interval_time_s`` is ``None``
        (:func:`fit_joint` times its intervals in wall time only); ``None``: one after another here, in
        wall time.

    Returns
    -------
    list of dict
        ``{"method", "time_s", "interval_time_s", "clock", "intervals": {param: [lo, hi]}, "values": {param:
        value}}`` where ``time_s`` is the whole :func:`fit_joint` call (fit, intervals and the free-h_c
        comparison) [s], ``interval_time_s`` the intervals alone [s], ``clock`` ``"wall"`` or ``"cpu"``,
        and ``intervals`` are in SI (``kw`` in J m^-(2+n) s^n, ``w`` in J m^-2).
    """
    repeats = 1 if quick else 5
    tasks = [(label, (label, method, nboot, repeats)) for label, method, nboot in _METHODS]
    return gather(uncertainty_row, tasks, executor)


def uncertainty_row(label: str, method: str, nboot: int, repeats: int, cpu: bool = False) -> dict[str, Any]:
    """Time :func:`fit_joint` with one interval method on the bench campaign (in any process: a task of ``--jobs``).

    ``cpu``: time in CPU time of this process (a worker's), not wall time; see :func:`uncertainty_rows`.
    """
    campaign = sample_like_campaign(seed=BENCH_SEED)
    kwargs: dict[str, Any] = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson, "k": PAPER.k}
    if not _WARM:
        fit_joint(campaign, intervals="covariance", **kwargs)  # warm-up: lmfit and scipy imports, once a process
        _WARM.append(True)
    clock = time.process_time if cpu else time.perf_counter
    times: list[float] = []
    itimes: list[float] = []
    result = None
    for _ in range(repeats):
        t0 = clock()
        result = fit_joint(campaign, intervals=method, bootstrap=nboot, seed=0, **kwargs)
        times.append(clock() - t0)
        itimes.append(result.timing_s["intervals"])
    assert result is not None
    ps = result.parameters
    return {
        "method": label,
        "time_s": statistics.median(times),
        "interval_time_s": None if cpu else statistics.median(itimes),
        "clock": "cpu" if cpu else "wall",
        "intervals": {p: [ps[p].ci_low, ps[p].ci_high] for p in _SHOWN},
        "values": {p: ps[p].value for p in _SHOWN},
    }


#: Whether this process has run :func:`uncertainty_row`'s warm-up fit.
_WARM: list[bool] = []


def gather(
    task: Callable[..., dict[str, Any]],
    tasks: Sequence[tuple[str, tuple[Any, ...]]],
    executor: Executor | None,
    progress: Callable[[str], None] | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``task(*args)`` for each ``(label, args)`` of ``tasks``; the rows in the order of ``tasks``.

    ``executor=None``: one after another here, ``progress(label)`` before each, ``on_row(row)`` after.
    Otherwise every task is submitted at once with ``cpu=True`` (each timed in its worker's CPU time),
    and ``on_row`` is called in the order of ``tasks``, each row as soon as it and every row before it
    are done.  An exception (Ctrl-C included) cancels the tasks not started and is raised.  The wait
    wakes every 0.2 s: a signal can land on one of the executor's threads (as in
    :func:`reboundfit.run.batch.map_samples`).
    """
    rows: list[dict[str, Any]] = []
    if executor is None:
        for label, args in tasks:
            if progress is not None:
                progress(label)
            rows.append(task(*args))
            if on_row is not None:
                on_row(rows[-1])
        return rows
    from concurrent.futures import FIRST_COMPLETED, wait

    from reboundfit.outputs import sigint_held

    futures: list[Future[dict[str, Any]]] = []
    try:
        with sigint_held():  # what the executor starts now inherits SIGINT blocked
            futures = [executor.submit(task, *args, cpu=True) for _, args in tasks]
        pending = set(futures)
        while len(rows) < len(futures):
            _, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            while len(rows) < len(futures) and futures[len(rows)].done():
                rows.append(futures[len(rows)].result())
                if on_row is not None:
                    on_row(rows[-1])
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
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


def _median_time(
    func: Callable[[], Any], repeats: int, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, Any]:
    times = []
    out = None
    for _ in range(repeats):
        t0 = clock()
        out = func()
        times.append(clock() - t0)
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
    executor: Executor | None = None,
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
        Called with a label before each configuration (serial runs only).
    on_row
        Called with each row as soon as it is measured (``rebound bench`` prints it then); on an
        ``executor``, in the order of the table, as soon as a row and every row above it are measured.
    executor
        Time the rows side by side on this executor (``rebound bench --jobs``), each in the CPU time of
        its worker (:func:`time.process_time`: other rows running at once do not inflate it as they
        would wall time); ``None``: one after another here, in wall time.  The references (DOP853 at
        rtol 1e-13, not timed) are computed here either way.

    Returns
    -------
    setup, rows
        Each row: ``height`` ("near"/"far"), ``drop_height_m``, ``model``
        ("closed form" or "dynamics"), ``method``, ``rtol``, ``time_per_drop_s``, ``clock``
        ("wall" or "cpu"), ``rebound_height_m``, ``reference_rebound_height_m``, ``abs_error_m``,
        ``rel_error``, ``residual_rel`` (energy residual / kinetic_in), ``nfev``, ``stuck``.
    """
    b = setup() if bench is None else bench
    reps = repeats if repeats is not None else (5 if quick else 15)
    methods = METHODS_QUICK if quick else METHODS_FULL
    tasks: list[tuple[str, tuple[Any, ...]]] = []
    for label, factor in HEIGHT_FACTORS:
        h = factor * b.critical_height
        ref_h = dynamics.simulate_drop(_model(b.params, b.indenter, REFERENCE_RTOL, REFERENCE_METHOD), h).rebound_height
        tasks.append((f"{label}: closed form", (b, label, h, ref_h, CLOSED_FORM, None, reps)))
        for method, rtols in methods.items():
            tasks += [(f"{label}: {method} rtol {rtol:g}", (b, label, h, ref_h, method, rtol, reps)) for rtol in rtols]
    return b, gather(drop_row, tasks, executor, progress, on_row)


#: The ``method`` of the closed form's rows.
CLOSED_FORM = "Eq 18"


def drop_row(
    b: BenchSetup, label: str, h: float, ref_h: float, method: str, rtol: float | None, reps: int, cpu: bool = False
) -> dict[str, Any]:
    """Time one row of the drops table (in any process: a task of ``--jobs``).

    Parameters
    ----------
    b
        The bench's :func:`setup`.
    label, h
        The height's label ("near"/"far") and the drop height [m].
    ref_h
        The reference rebound height [m] (DOP853 at rtol 1e-13).
    method, rtol
        :data:`CLOSED_FORM` (Eq 18, ``rtol`` None: a vectorised batch of :data:`CLOSED_FORM_BATCH`
        drops), or a dynamics method at this rtol.
    reps
        Timings (the median reported; the closed form's batch: ``max(3, reps // 3)``).
    cpu
        Time in CPU time of this process (:func:`time.process_time`), not wall time.
    """
    clock = time.process_time if cpu else time.perf_counter
    if method == CLOSED_FORM:
        batch = np.full(CLOSED_FORM_BATCH, h)
        run = partial(closed_form_rebound, b.params, b.indenter, batch)
        t_batch, out = _median_time(run, max(3, reps // 3), clock)
        cf = float(out[0])
        t, reb, residual, nfev, stuck = t_batch / CLOSED_FORM_BATCH, cf, None, 0, cf == 0.0
        return _row(label, h, "closed form", method, None, t, reb, ref_h, residual, nfev, stuck, t_batch, cpu)
    assert rtol is not None  # the dynamics' rows have one
    t, d = _time_drop(_model(b.params, b.indenter, rtol, method), h, reps, clock)
    e = d.contact.energy
    residual = e["residual_J"] / e["kinetic_in_J"]
    return _row(
        label, h, "dynamics", method, rtol, t, d.rebound_height, ref_h, residual, d.contact.nfev, d.stuck, cpu=cpu
    )


def _time_drop(
    model: dynamics.DropModel, h: float, repeats: int, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, dynamics.DropResult]:
    """Median time per drop and the drop: a batch of :data:`DYNAMICS_BATCH` under ``auto``, else one drop."""
    if model.method == dynamics.AUTO_METHOD:
        n = DYNAMICS_BATCH
        dynamics.simulate_drops([model] * 10, [h] * 10)  # warm-up
        t, out = _median_time(lambda: dynamics.simulate_drops([model] * n, [h] * n), repeats, clock)
        return t / n, out[0]
    dynamics.simulate_drop(model, h)  # warm-up
    return _median_time(lambda: dynamics.simulate_drop(model, h), repeats, clock)


def _row(
    label, h, model, method, rtol, t, reb, ref, residual, nfev, stuck, batch_time=None, cpu=False
) -> dict[str, Any]:
    err = abs(reb - ref)
    row = {
        "height": label,
        "drop_height_m": h,
        "model": model,
        "method": method,
        "rtol": rtol,
        "time_per_drop_s": t,
        "clock": "cpu" if cpu else "wall",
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


def uncertainty_section(quick: bool, executor: Executor | None = None) -> list[dict[str, Any]]:
    """Rows of the uncertainties section: covariance, profile likelihood, bootstrap 100 and 1000.

    Delegates to ``reboundfit.run.bench.uncertainty_rows`` (the joint fit's own benchmark; ``executor``:
    the rows side by side, in CPU time).
    """
    return uncertainty_rows(quick, executor)


# ----------------------------------------------------------------------------------------------
# Presentation
# ----------------------------------------------------------------------------------------------


def format_drop_header(b: BenchSetup, jobs: int = 1) -> str:
    """Return the lines of the drops table above its rows (``jobs`` > 1: timed in CPU time, side by side)."""
    what = "time = median wall time" if jobs == 1 else f"CPU = median CPU time of its worker ({jobs} rows at once)"
    return "\n".join(
        [
            f"Drops: {b.indenter} on the paper's rubber, effects bulk_loss + adhesion; dynamics h_c = "
            f"{b.critical_height * 1e3:.3f} mm (Eq 17: {b.eq17_critical_height * 1e3:.3f} mm)",
            f"reference: {REFERENCE_METHOD} at rtol {REFERENCE_RTOL:g}; {what} per drop "
            f"(closed form: a vectorised batch of {CLOSED_FORM_BATCH:.0e} drops / {CLOSED_FORM_BATCH:.0e}; "
            f"auto: exact phases + drops integrated together, a batch of {DYNAMICS_BATCH} / {DYNAMICS_BATCH})",
            "",
            f"{'height':<16} {'model':<12} {'method':<7} {'rtol':>6} {'time/drop' if jobs == 1 else 'CPU/drop':>10} "
            f"{'h_prime [mm]':>13} {'|err| [mm]':>10} {'rel err':>8} {'E resid':>8} {'nfev':>5}",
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
    cpu = " of CPU time" if cf and cf[0].get("clock") == "cpu" else ""
    return f"\nclosed form: {CLOSED_FORM_BATCH:.0e} drops in {cf[0]['batch_time_s'] * 1e3:.1f} ms{cpu}" if cf else ""


def format_drop_table(b: BenchSetup, rows: Sequence[dict[str, Any]], jobs: int = 1) -> str:
    """Return the drops table as plain text (``jobs``: as :func:`format_drop_header`)."""
    footer = format_drop_footer(rows)
    lines = [format_drop_header(b, jobs), *map(format_drop_row, rows)]
    return "\n".join(lines) + ("\n" + footer if footer else "")


def format_uncertainty_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return the uncertainties rows of :func:`uncertainty_section` as plain text."""
    if not rows:
        return "Uncertainties: (no rows)"
    params = list(rows[0].get("intervals", {}))
    cpu = rows[0].get("clock") == "cpu"
    lines = [
        "Uncertainties of the joint fit (sample-like synthetic campaign): time and 95 % intervals"
        + (
            "; CPU time of each row's worker, the rows side by side (CI alone: not measured in CPU time)" if cpu else ""
        ),
        f"{'method':<16} {'CPU [s]' if cpu else 'fit+CI [s]':>10} {'CI [s]':>8}  "
        + "  ".join(f"{p:<22}" for p in params),
    ]
    for r in rows:
        cells = []
        for p in params:
            lo, hi = r["intervals"][p]
            cells.append(f"{_cell(lo)} .. {_cell(hi)}" if lo is not None and hi is not None else "-")
        ci = "-" if r["interval_time_s"] is None else f"{r['interval_time_s']:.3f}"
        lines.append(f"{r['method']:<16} {r['time_s']:10.3f} {ci:>8}  " + "  ".join(f"{c:<22}" for c in cells))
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


def target_rows(
    b: BenchSetup, method: str = "auto", repeats: int = 15, goal: float = 1e-6, executor: Executor | None = None
) -> list[dict[str, Any]]:
    """For each height, the loosest rtol (of :data:`TARGET_RTOLS`) whose h' is within ``goal`` relative error.

    The target is met when that drop costs less than :data:`TARGET_TIME` (per drop of a batch of
    :data:`DYNAMICS_BATCH` under ``auto``).  ``executor``: the heights side by side, each in its worker's
    CPU time (as :func:`drop_rows`).
    """
    tasks = [(label, (b, label, factor, method, repeats, goal)) for label, factor in HEIGHT_FACTORS]
    return gather(target_row, tasks, executor)


def target_row(
    b: BenchSetup, label: str, factor: float, method: str, repeats: int, goal: float, cpu: bool = False
) -> dict[str, Any]:
    """Find the target row of one height, ``factor`` × h_c (in any process: a task of ``--jobs``; ``cpu``: CPU time)."""
    clock = time.process_time if cpu else time.perf_counter
    h = factor * b.critical_height
    ref = dynamics.simulate_drop(_model(b.params, b.indenter, REFERENCE_RTOL, REFERENCE_METHOD), h).rebound_height
    row: dict[str, Any] = {"height": label, "drop_height_m": h, "method": method, "goal": goal}
    row.update(rtol=None, time_per_drop_s=None, rel_error=None, met=False, target_time_s=TARGET_TIME)
    row["clock"] = "cpu" if cpu else "wall"
    for rtol in TARGET_RTOLS:
        t, d = _time_drop(_model(b.params, b.indenter, rtol, method), h, repeats, clock)
        rel = abs(d.rebound_height - ref) / ref
        if rel <= goal:
            row.update(rtol=rtol, time_per_drop_s=t, rel_error=rel, met=t < TARGET_TIME)
            break
    return row


def format_target_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return the target rows as plain text."""
    cpu = bool(rows) and rows[0].get("clock") == "cpu"
    lines = [
        f"Target: an adhesive drop to 1e-6 relative accuracy in < {_fmt_time(TARGET_TIME)} per drop "
        f"(auto: in a batch of {DYNAMICS_BATCH}; the loosest rtol that reaches it"
        + ("; CPU time of its worker)" if cpu else ")")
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
