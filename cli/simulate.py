"""``rebound bench``: what accuracy costs in time.

``rebound simulate SCENE.toml``: simulate only the effects a scene names.
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from reboundfit.cli.common import (
    QUIET_OPTION,
    STYLE_OPTION,
    VERBOSE_OPTION,
    check_plot_format,
    print_json,
    refuse_overwrite,
    stop_children,
    user_errors,
    verbosity,
    write_atomic,
)
from reboundfit.cli.console import progress


def register(app: typer.Typer) -> None:
    """Add ``simulate`` and ``bench`` to ``app``."""
    app.command(
        "simulate",
        epilog="\b\nExamples:\n  rebound sample-data demo\n  rebound simulate demo/scenes/paper_campaign.toml -o sim\n"
        "  rebound fit sim/drops.csv sim/critical_heights.csv -o sim-report",
    )(simulate_cmd)
    app.command(
        "bench", epilog="\b\nExamples:\n  rebound bench --quick\n  rebound bench --plot bench.png --json > bench.json"
    )(bench_cmd)


@user_errors
def simulate_cmd(
    scene_file: Path = typer.Argument(..., metavar="SCENE.toml", help="Scene file (see sample_data/scenes/)."),
    out: Path | None = typer.Option(
        None,
        "-o",
        "--out",
        help="Write drops.csv (and critical_heights.csv; for a single drop its time series and plot) "
        "into this folder, atomically.",
    ),
    force: bool = typer.Option(
        False, "--force", help="Replace an earlier rebound output in --out (never a folder rebound did not write)."
    ),
    json_out: bool = typer.Option(False, "--json", help='Print {"drops": [...]} as JSON (SI units).'),
    workers: int = typer.Option(2, "--workers", help="Processes for solve_ivp-method dynamics sweeps (1 = serial)."),
    no_progress: bool = typer.Option(False, "--no-progress", help="No progress bar on stderr."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Do not plot the time series of a single drop."),
    style: str = STYLE_OPTION,
    quiet: bool = QUIET_OPTION,
    verbose: bool = VERBOSE_OPTION,
) -> None:
    """Simulate the drops of a scene (energy-balance closed form or time-resolved dynamics) and write a campaign."""
    import time

    from reboundfit.diagnostics import ReboundError
    from reboundfit.simulation.runner import simulate_scene
    from reboundfit.simulation.scene import load_scene

    level = verbosity(quiet, verbose)
    if workers < 1:
        raise ReboundError(f"--workers must be >= 1, got {workers}")
    scene = load_scene(scene_file)
    if out is not None and not no_plots:
        from reboundfit.report.figures.context import resolve_style

        resolve_style(style)
    if out is not None:
        from reboundfit.outputs import check_output_dir  # only with --out (hashlib, tempfile, ctypes.util)

        check_output_dir(out, force, inputs=[scene_file])  # refuse before spending time on the simulation

    def bar(items, length, label):
        return progress(items, length, f"simulating {label}", enabled=not no_progress and not json_out and level >= 0)

    t0 = time.perf_counter()
    result = simulate_scene(scene, workers=workers, progress=bar)
    if level > 0:
        typer.echo(f"simulated {len(result.drops)} drops in {time.perf_counter() - t0:.3f} s", err=True)
    written: list[Path] = []
    if out is not None:
        from reboundfit.report.figures.context import use_style

        with use_style(None if no_plots else style):
            written = write_outputs(result, out, force, scene_file, plots=not no_plots)
    if json_out:
        print_json(result.to_dict())
        return
    if level < 0:
        return
    typer.echo(format_result(result))
    if written:
        typer.echo("")
        typer.echo(f"wrote {', '.join(p.name for p in written)} to {out}")


def write_outputs(result, out: Path, force: bool, scene_file: Path, plots: bool = True) -> list[Path]:
    """Write the CSVs (and the single-drop time series and its plot) into ``out`` atomically."""
    from reboundfit.outputs import atomic_output_dir
    from reboundfit.run.simulate import write_simulation

    with atomic_output_dir(out, force, inputs=[scene_file], command="simulate") as tmp:
        names = write_simulation(result, tmp, scene_file, plots=plots)
    return [out / n for n in names]


def format_result(result) -> str:
    """Human-readable summary: per indenter and surface, every drop of small scenes, critical heights."""
    import numpy as np

    s = result.scene
    d = result.drops
    eff = ", ".join(sorted(s.all_effects)) or "none (elastic Hertz)"
    lines = [
        f"scene      {s.source}",
        f"fidelity   {s.fidelity}"
        + (
            f" (rtol {s.rtol:g}, method {s.method})"
            if s.fidelity == "dynamics"
            else f" (Hertz constant {s.hertz_constant:g})"
        ),
        f"effects    {eff}",
        f"drops      {len(d)} ({int(d.stuck.sum())} stuck) from {int(d.release.max()) + 1} releases",
        "",
    ]
    dyn = d.contact_time is not None
    if len(d) <= 30:
        head = f"{'indenter':<12} {'surface':<7} {'bounce':>6} {'h [mm]':>10} {'h_prime [mm]':>13} {'h_prime/h':>9}"
        if dyn:
            head += f" {'t_contact [ms]':>14} {'delta_max [um]':>14} {'a_max [um]':>10}"
        head += f" {'E resid/E_in':>12}"
        lines.append(head)
        for i in range(len(d)):
            h, hp = d.drop_height[i], d.rebound_height[i]
            row = (
                f"{d.indenter[i]:<12} {d.surface[i]:<7} {int(d.bounce[i]):>6} {h * 1e3:10.4g} "
                f"{hp * 1e3:13.5g} {hp / h:9.4f}"
            )
            if dyn:
                tc = d.contact_time[i]
                row += (
                    f" {'stuck' if np.isnan(tc) else f'{tc * 1e3:.4g}':>14} "
                    f"{d.max_penetration[i] * 1e6:14.4g} {d.max_contact_radius[i] * 1e6:10.4g}"
                )
            row += f" {d.energy['residual_J'][i] / d.energy['kinetic_in_J'][i]:12.1e}"
            lines.append(row)
    else:
        lines.append(f"{'indenter':<12} {'surface':<7} {'drops':>6} {'stuck':>6} {'h [mm]':>17} {'h_prime/h':>15}")
        keys = list(dict.fromkeys(zip(d.indenter, d.surface, strict=True)))
        for name, surf in keys:
            m = (d.indenter == name) & (d.surface == surf)
            h = d.drop_height[m]
            ratio = d.rebound_height[m] / h
            lines.append(
                f"{name:<12} {surf:<7} {int(m.sum()):>6} {int(d.stuck[m].sum()):>6} "
                f"{h.min() * 1e3:8.4g}-{h.max() * 1e3:<8.4g} {ratio.min():7.4f}-{ratio.max():<7.4f}"
            )
    if result.critical is not None:
        c = result.critical
        lines += [
            "",
            f"critical heights ({c.method}):",
            f"{'indenter':<12} {'h_c [mm]':>10} {'measured [mm]':>14} {'Eq 17 [mm]':>11} {'h_c/Eq 17':>10}",
        ]
        for name, hc, hm, e in zip(c.indenter, c.critical_height, c.measured, c.eq17, strict=True):
            lines.append(f"{name:<12} {hc * 1e3:10.4g} {hm * 1e3:14.4g} {e * 1e3:11.4g} {hc / e:10.4f}")
    return "\n".join(lines)


def _bench_rows(
    quick: bool, repeats: int | None, json_out: bool, no_uncertainties: bool, chatty: bool, pool, jobs: int
):
    """Measure the bench's drops, target and uncertainties (on ``pool`` of ``jobs`` workers if any), drops printed."""
    from reboundfit.run import bench

    def note(label: str) -> None:
        if chatty:
            typer.echo(f"  timing {label} ...", err=True)

    setup = bench.setup()
    if not json_out:  # the rows as they come: a long bench shows its progress on any stdout
        typer.echo(bench.format_drop_header(setup, jobs))

    def row(r: dict) -> None:
        if not json_out:
            typer.echo(bench.format_drop_row(r))
            sys.stdout.flush()

    setup, rows = bench.drop_rows(quick=quick, repeats=repeats, bench=setup, progress=note, on_row=row, executor=pool)
    note("target")
    target = bench.target_rows(setup, repeats=repeats or (5 if quick else 15), executor=pool)
    note("uncertainties (joint fit)")
    uncertainties = None if no_uncertainties else bench.uncertainty_section(quick, pool)
    return setup, rows, target, uncertainties


@user_errors
def bench_cmd(
    quick: bool = typer.Option(False, "--quick", help="Fewer methods and repeats (under 30 s)."),
    plot: Path | None = typer.Option(None, "--plot", help="Write the log-log error-vs-time plot (PNG/SVG/PDF)."),
    repeats: int | None = typer.Option(None, "--repeats", help="Timings per configuration (median reported)."),
    json_out: bool = typer.Option(False, "--json", help="Print the rows as JSON (SI units)."),
    force: bool = typer.Option(False, "--force", help="Replace an existing --plot file."),
    no_uncertainties: bool = typer.Option(False, "--no-uncertainties", help="Skip the joint-fit uncertainties."),
    jobs: int = typer.Option(
        1,
        "--jobs",
        min=1,
        help="Worker processes timing the rows side by side. With --jobs > 1 each time is the CPU time of its "
        "worker (time.process_time: what the row costs, which rows running at once do not inflate), not wall "
        "time; rows print in the table's order as soon as they and those above them are done.",
    ),
    style: str = STYLE_OPTION,
    quiet: bool = QUIET_OPTION,
    verbose: bool = VERBOSE_OPTION,
) -> None:
    """Time the closed form and the solve_ivp dynamics of ball 3 near and far from h_c, against the error in h'."""
    from reboundfit.diagnostics import ReboundError

    if repeats is not None and repeats < 1:
        raise ReboundError(f"--repeats must be >= 1, got {repeats}")
    if plot is not None:
        from reboundfit.report.figures.context import resolve_style

        check_plot_format(plot)
        refuse_overwrite(plot, force)
        resolve_style(style)
    level = verbosity(quiet, verbose)
    chatty = (sys.stderr.isatty() or level > 0) and not json_out and level >= 0
    pool = None
    if jobs > 1:  # started first: the workers import the bench while this process finds h_c
        from reboundfit.run.batch import process_pool

        pool = process_pool(jobs, None, ("reboundfit.run.bench",))
    try:
        setup, rows, target, uncertainties = _bench_rows(quick, repeats, json_out, no_uncertainties, chatty, pool, jobs)
    except BaseException:
        if pool is not None:  # Ctrl-C (the signal handler stopped them already) or an error: stop the workers
            stop_children(grace=0.5)
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    if pool is not None:
        pool.shutdown()
    from reboundfit.run import bench

    if plot is not None:
        from reboundfit.report.figures.context import save_figure, use_style

        with use_style(style):
            write_atomic(plot, lambda tmp: save_figure(bench.error_time_figure(setup, rows), tmp), force=force)
    if json_out:
        print_json(
            {
                "indenter": setup.indenter,
                "critical_height_m": setup.critical_height,
                "eq17_critical_height_m": setup.eq17_critical_height,
                "reference": {"method": bench.REFERENCE_METHOD, "rtol": bench.REFERENCE_RTOL},
                "drops": rows,
                "target": target,
                "uncertainties": uncertainties,
            }
        )
        return
    footer = bench.format_drop_footer(rows)
    if footer:
        typer.echo(footer)
    typer.echo("")
    typer.echo(bench.format_target_table(target))
    if uncertainties is not None:
        typer.echo("")
        typer.echo(bench.format_uncertainty_table(uncertainties))
    if plot is not None and level >= 0:
        typer.echo(f"\nplot written to {plot}")
