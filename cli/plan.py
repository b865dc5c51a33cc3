"""``rebound next`` (the drop to make now, and when to stop) and ``rebound watch`` (refit as rows arrive).

``rebound plan``: design a campaign (which drops on talc, which on clean, from where) before the first drop.
"""

from __future__ import annotations

import time
from functools import partial
from pathlib import Path
from typing import Any

import typer

from reboundfit.cli.common import (
    QUIET_OPTION,
    STYLE_OPTION,
    VERBOSE_OPTION,
    print_json,
    print_warnings,
    user_errors,
    verbosity,
)


def register(app: typer.Typer) -> None:
    """Add ``plan``, ``next`` and ``watch`` to ``app``."""
    app.command(
        "plan",
        epilog="\b\nExamples:\n  rebound plan --indenters ball1,ball3,ball6 --drops 60\n"
        "  rebound plan --indenters ball3,big:12:6.5 --target n=0.02 --check 20 -o plan",
    )(plan_cmd)
    app.command(
        "next",
        epilog="\b\nExample:\n  rebound next drops.csv --indenters ball3,ball4,ball6 --young-modulus 1.2e6 "
        "--target n=0.005",
    )(next_cmd)
    app.command(
        "watch",
        epilog="\b\nExample:\n  rebound watch drops.csv --indenters ball3,ball4,ball6 --target n=0.005 --png watch.png",
    )(watch_cmd)


def check_in_parallel(plan, check: int, seed: int, jobs: int | None, show: bool) -> None:
    """``--check K --jobs N``: the K campaigns on N worker processes, a progress counter on a terminal."""
    from reboundfit.cli.console import ProgressCounter
    from reboundfit.plan.design import CHECK_CHUNK, check_plan
    from reboundfit.run.batch import process_pool, usable_cores

    workers = min(usable_cores() if jobs is None else jobs, -(-check // CHECK_CHUNK))
    pool = process_pool(workers) if workers > 1 else None
    with ProgressCounter(check, "check", enabled=show) as counter:
        try:
            check_plan(plan, check, seed, executor=pool, progress=counter.update)
        except BaseException:
            if pool is not None:  # Ctrl-C: the signal handler stopped the workers; drop what was queued
                pool.shutdown(wait=False, cancel_futures=True)
            raise
    if pool is not None:
        pool.shutdown()


_TEMPS = typer.Option(
    None, "--temperatures-c", help="Plan a temperature series at these temperatures [°C], comma-separated."
)
_T_REF = typer.Option(None, "--t-ref-c", help="Temperature series: reference temperature [°C] (default: the middle).")
_TG = typer.Option(None, "--wlf-tg-c", help="Temperature series: hold the universal WLF constants at this T_g [°C].")
_C1 = typer.Option(None, "--wlf-c1", help="Temperature series: hold WLF C1 at T_ref [1].")
_C2 = typer.Option(None, "--wlf-c2", help="Temperature series: hold WLF C2 at T_ref [K].")
_RANGE = typer.Option(
    None,
    "--temperature-range-c",
    help="Temperature series: choose its temperatures from LO:HI [°C] (--n-temperatures).",
)
_N_TEMPS = typer.Option(
    None,
    "--n-temperatures",
    help="Temperature series: choose K temperatures (of --temperature-range-c or --temperatures-c).",
)
_OPTIMISE = typer.Option(
    None,
    "--optimise",
    help="Minimise var of: n (default), a list like n,kw or n=2,kw=1, or d-optimal (a chosen temperature "
    "series' temperatures: d-optimal by default).",
)
_STEP = typer.Option(
    None, "--temperature-step-c", help="Step of the --temperature-range-c candidates [°C] (default 1)."
)


def _series(request, temperatures_c: str | None, wlf: dict, refused: dict, check: tuple[int, int], json_out: bool,
            level: int, choose: dict) -> bool:  # fmt: skip
    """``--temperatures-c`` (or ``--temperature-range-c``): plan and print the series; return False without it."""
    from reboundfit.diagnostics import ReboundError

    if temperatures_c is None and choose["--temperature-range-c"] is None:
        for flag, val in (*wlf.items(), *choose.items()):
            if val is not None and flag != "criterion":
                needs = {"--n-temperatures": "--temperatures-c or --temperature-range-c"}
                needs["--temperature-step-c"] = "--temperature-range-c"
                raise ReboundError(f"{flag} needs " + needs.get(flag, "--temperatures-c"))
        return False
    for flag, given in refused.items():
        if given:
            raise ReboundError(f"{flag} is not available with --temperatures-c yet")
    sp = _series_plan(request, temperatures_c, wlf, choose)
    from reboundfit.plan.sheet import format_series, series_dict

    if check[0]:
        from reboundfit.plan.design import check_series

        check_series(sp, check[0], check[1])

    if json_out:
        print_json(series_dict(sp))
    elif level >= 0:
        typer.echo(format_series(sp))
    return True


@user_errors
def plan_cmd(
    indenters: str = typer.Option(
        ..., "--indenters", help="Indenters on hand: Table I names and/or custom NAME:D_MM:M_G, comma-separated."
    ),
    drops: int | None = typer.Option(
        None, "--drops", help="Budget: total drops, talc and clean (the cap with --target)."
    ),
    min_height_mm: float = typer.Option(10.0, "--min-height-mm", help="Lowest drop height of the rig [mm]."),
    max_height_mm: float = typer.Option(1000.0, "--max-height-mm", help="Highest drop height of the rig [mm]."),
    guess: list[str] | None = typer.Option(
        None,
        "--guess",
        help="Guessed NAME=VALUE for alpha0, n or kw (SI), or m and v_ref [m/s] of α0(v) = α0·(v/v_ref)^m; "
        "repeatable. Others: --params or the paper.",
    ),
    params_file: Path | None = typer.Option(
        None, "--params", help="Guess from a parameter JSON or a fit's report.json."
    ),
    young_modulus: float | None = typer.Option(None, "--young-modulus", help="Young's modulus E of the rubber [Pa]."),
    poisson: float | None = typer.Option(None, "--poisson", help="Poisson's ratio ν of the rubber."),
    k: float | None = typer.Option(None, "--k", help="Crack-kinetics prefactor k [m^-n s^n] (SI); w = ⟨k·w⟩/k."),
    sigma_rel: float = typer.Option(0.03, "--sigma-rel", help="Expected relative σ of a rebound height [1]."),
    sigma_abs_mm: float = typer.Option(1.0, "--sigma-abs-mm", help="Expected absolute σ of a rebound height [mm]."),
    target: list[str] | None = typer.Option(
        None, "--target", help="Smallest budget reaching NAME=STDERR (n=0.01, kw=5%, alpha0=0.005); repeatable."
    ),
    optimise: str | None = _OPTIMISE,
    local: bool = typer.Option(
        False, "--local", help="Optimise at the guess only (default: hedged over n, ⟨k·w⟩ off by ±30 %)."
    ),
    check: int = typer.Option(
        0, "--check", min=0, help="Simulate and fit K campaigns of the plan; report the scatter."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the --check simulations."),
    jobs: int | None = typer.Option(
        None, "--jobs", min=1, help="Worker processes of --check [default: the usable cores]."
    ),
    grid_points: int = typer.Option(121, "--grid-points", min=2, help="Candidate heights between the limits."),
    temperatures_c: str | None = _TEMPS,
    t_ref_c: float | None = _T_REF,
    wlf_tg_c: float | None = _TG,
    wlf_c1: float | None = _C1,
    wlf_c2: float | None = _C2,
    temperature_range_c: str | None = _RANGE,
    n_temperatures: int | None = _N_TEMPS,
    temperature_step_c: float | None = _STEP,
    out: Path | None = typer.Option(
        None, "-o", "--out", help="Write plan.csv, plan.md, plan.png, plan.json to this folder."
    ),
    force: bool = typer.Option(False, "--force", help="Replace an existing non-empty --out folder."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object (heights in mm, stderr in SI)."),
    style: str = STYLE_OPTION,
    quiet: bool = QUIET_OPTION,
    verbose: bool = VERBOSE_OPTION,
) -> None:
    """Plan a campaign: surfaces and heights that minimise the predicted error of n (or others)."""
    from reboundfit.plan import plan_campaign
    from reboundfit.plan.design import build_request

    level = verbosity(quiet, verbose)
    inputs = [] if params_file is None else [params_file]
    request, targets = build_request(
        indenters=indenters,
        drops=drops,
        min_height_mm=min_height_mm,
        max_height_mm=max_height_mm,
        guess=guess or [],
        params_file=params_file,
        young_modulus=young_modulus,
        poisson=poisson,
        k=k,
        sigma_rel=sigma_rel,
        sigma_abs_mm=sigma_abs_mm,
        target=target or [],
        optimise=optimise or "n",
        local=local,
        check=check,
        grid_points=grid_points,
    )
    wlf = {"--t-ref-c": t_ref_c, "--wlf-tg-c": wlf_tg_c, "--wlf-c1": wlf_c1, "--wlf-c2": wlf_c2}
    choose = {"--temperature-range-c": temperature_range_c, "--n-temperatures": n_temperatures,
              "--temperature-step-c": temperature_step_c, "criterion": optimise}  # fmt: skip
    refused = {"--target": target, "-o/--out": out, "--jobs": jobs}
    if _series(request, temperatures_c, wlf, refused, (check, seed), json_out, level, choose):
        return
    if out is not None:
        from reboundfit.outputs import check_output_dir
        from reboundfit.report.figures.context import resolve_style

        resolve_style(style)
        check_output_dir(out, force, inputs=inputs)
    plan = plan_campaign(request, targets or None, max_drops=drops)
    if check:
        check_in_parallel(plan, check, seed, jobs, level >= 0 and not json_out)
    _emit(plan, out, force, inputs, style, seed, check, json_out, level)


def _emit(plan, out: Path | None, force: bool, inputs: list, style: str, seed: int, check: int, json_out: bool,
          level: int) -> None:  # fmt: skip
    """Write the plan's sheet to ``out`` (if given) and print it (JSON, or the summary unless quiet)."""
    from reboundfit.plan.sheet import format_plan, plan_dict, write_sheet

    if out is not None:
        from reboundfit.outputs import atomic_output_dir
        from reboundfit.report.figures.context import use_style

        with use_style(style), atomic_output_dir(out, force, inputs=inputs, command="plan") as tmp:
            write_sheet(plan, tmp, seed=seed, check=check or None)
    if json_out:
        print_json(plan_dict(plan, seed=seed, check=check or None))
        return
    if level < 0:
        return
    typer.echo(format_plan(plan))
    if out is not None:
        typer.echo(f"\nplan written to {out}/ (plan.csv, plan.md, plan.png, plan.json)")


def _celsius(items: list[str], flag: str) -> list[float]:
    """Parse temperatures [°C] of ``flag``; return them in K."""
    from reboundfit.plan import information as L

    temps = []
    for item in items:
        try:
            t = float(item)
        except ValueError:
            raise L.ReboundError(f"{flag}: not a temperature in °C: '{item.strip()}'") from None
        if not (-273.15 < t < 1000.0):
            raise L.ReboundError(f"{flag}: must be in (-273.15, 1000) °C, got {t:g}")
        temps.append(t + L.ZERO_CELSIUS)
    return temps


def _series_plan(request, temperatures_c: str | None, wlf: dict[str, float | None], choose: dict[str, Any]):
    """``--temperatures-c`` or ``--temperature-range-c``: the planned series (°C at the flags, K inside)."""
    from reboundfit.plan import information as L
    from reboundfit.plan.design import plan_temperature_series

    def kelvin(x: float | None) -> float | None:
        return None if x is None else x + L.ZERO_CELSIUS

    given: dict[str, Any] = dict(t_ref=kelvin(wlf["--t-ref-c"]), c1=wlf["--wlf-c1"], c2=wlf["--wlf-c2"])
    given["t_g"] = kelvin(wlf["--wlf-tg-c"])
    span, k, step = choose["--temperature-range-c"], choose["--n-temperatures"], choose["--temperature-step-c"]
    if span is not None and temperatures_c is not None:
        raise L.ReboundError("give --temperature-range-c or --temperatures-c (the candidates), not both")
    if span is None and step is not None:
        raise L.ReboundError("--temperature-step-c needs --temperature-range-c")
    if k is None:
        if span is not None:
            raise L.ReboundError("--temperature-range-c needs --n-temperatures K (how many to choose)")
        return plan_temperature_series(request, _celsius(str(temperatures_c).split(","), "--temperatures-c"), **given)
    return _chosen_series(request, temperatures_c, span, int(k), step, given, choose["criterion"])


def _chosen_series(request, temperatures_c, span, k: int, step, given: dict, optimise: str | None):
    """``--n-temperatures K``: choose K of the candidates (a range's grid, or ``--temperatures-c``) and plan them."""
    import numpy as np

    from reboundfit.plan import information as L
    from reboundfit.plan.design import (
        MAX_TEMPERATURE_CANDIDATES,
        TEMPERATURE_STEP,
        candidate_temperatures,
        choose_temperatures,
        parse_criterion,
    )

    if span is None:
        flag, temps = "--temperatures-c", _celsius(temperatures_c.split(","), "--temperatures-c")
    else:
        flag, (lo, sep, hi) = "--temperature-range-c", span.partition(":")
        if not sep:
            raise L.ReboundError(f"--temperature-range-c must be LO:HI in °C (e.g. 10:40), got '{span}'")
        lo_k, hi_k = _celsius([lo, hi], flag)
        if not hi_k > lo_k:
            raise L.ReboundError(f"--temperature-range-c: LO must be below HI, got '{span}'")
        dt = TEMPERATURE_STEP if step is None else float(step)
        if not (dt > 0 and np.isfinite(dt)):
            raise L.ReboundError(f"--temperature-step-c must be > 0, got {step:g}")
        count = int(np.floor((hi_k - lo_k) / dt + 1e-9)) + 1
        if count > MAX_TEMPERATURE_CANDIDATES:
            raise L.ReboundError(f"--temperature-range-c: {count} candidates of {dt:g} K (at most "
                                 f"{MAX_TEMPERATURE_CANDIDATES}): give a larger --temperature-step-c")  # fmt: skip
        temps = list(lo_k + dt * np.arange(count))
    cands, notes = candidate_temperatures(temps, given["t_g"], flag)
    criterion = None if optimise is None else parse_criterion(optimise)
    return choose_temperatures(request, cands, k, **given, criterion=criterion, notes=notes)


def _request(indenters, target, guess, params_file, young_modulus, poisson, k, lo, hi, step, s_rel, s_abs, local):
    from reboundfit.plan import information as L
    from reboundfit.plan.design import parse_guesses, parse_indenters, parse_targets
    from reboundfit.plan.sequential import NextRequest

    inds = parse_indenters(indenters)
    targets = parse_targets(list(target or []))
    base = L.PAPER if params_file is None else L.load_parameters(params_file)
    changes: dict[str, float] = dict(parse_guesses(list(guess or [])))
    for name, value in (("young_modulus", young_modulus), ("poisson", poisson), ("k", k)):
        if value is not None:
            changes[name] = value
    prior = base.with_(**changes, name="prior guess")
    ref = {"alpha0": prior.alpha0, "n": prior.n, "kw": prior.kw}
    absolute = {nm: v * ref[nm] if rel else v for nm, (v, rel) in targets.items()}
    for name, val in (("--min-height-mm", lo), ("--max-height-mm", hi), ("--height-step-mm", step)):
        if not val > 0:
            raise L.ReboundError(f"{name} must be > 0, got {val:g}")
    errors = L.ErrorModel(rebound_abs=s_abs * 1e-3, rebound_rel=s_rel)
    return NextRequest(tuple(inds), prior, absolute, lo * 1e-3, hi * 1e-3, step * 1e-3, errors, not local)


_IND = typer.Option(..., "--indenters", help="Indenters on hand: Table I names and/or NAME:D_MM:M_G, comma-separated.")
_TARGET = typer.Option(None, "--target", help="Stop when NAME=STDERR is reached (n=0.005, kw=5%); repeatable.")
_GUESS = typer.Option(None, "--guess", help="Prior NAME=VALUE for alpha0, n or kw (SI), used until the data decide.")
_PARAMS = typer.Option(None, "--params", help="Prior from a parameter JSON or a fit's report.json.")
_E = typer.Option(None, "--young-modulus", help="Young's modulus E of the rubber [Pa].")
_NU = typer.Option(None, "--poisson", help="Poisson's ratio ν of the rubber.")
_K = typer.Option(None, "--k", help="Crack-kinetics prefactor k [m^-n s^n].")
_LO = typer.Option(10.0, "--min-height-mm", help="Lowest drop height of the rig [mm].")
_HI = typer.Option(1000.0, "--max-height-mm", help="Highest drop height of the rig [mm].")
_OPTIMISE = typer.Option(
    None,
    "--optimise",
    help="Minimise var of: n (default), a list like n,kw or n=2,kw=1, or d-optimal (a chosen temperature "
    "series' temperatures: d-optimal by default).",
)
_STEP = typer.Option(1.0, "--height-step-mm", help="Resolution of the rig's height scale [mm].")
_SREL = typer.Option(0.03, "--sigma-rel", help="Starting relative σ of a rebound [1] (then estimated).")
_SABS = typer.Option(1.0, "--sigma-abs-mm", help="Starting absolute σ of a rebound [mm] (then estimated).")
_LOCAL = typer.Option(False, "--local", help="Design at the estimate only (default: hedged over n, ⟨k·w⟩ ±30 %).")


@user_errors
def next_cmd(
    drops: Path = typer.Argument(..., help="Drops CSV (as for rebound fit)."),
    crit: Path | None = typer.Argument(None, help="Critical-heights CSV (optional)."),
    indenters: str = _IND,
    target: list[str] | None = _TARGET,
    guess: list[str] | None = _GUESS,
    params_file: Path | None = _PARAMS,
    young_modulus: float | None = _E,
    poisson: float | None = _NU,
    k: float | None = _K,
    min_height_mm: float = _LO,
    max_height_mm: float = _HI,
    height_step_mm: float = _STEP,
    sigma_rel: float = _SREL,
    sigma_abs_mm: float = _SABS,
    local: bool = _LOCAL,
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object (heights in mm, stderr in SI)."),
) -> None:
    """Fit the drops so far; print the most informative next drop and whether the target is met."""
    from reboundfit.plan import information as L
    from reboundfit.plan.sequential import format_round, next_drop

    req = _request(
        indenters,
        target,
        guess,
        params_file,
        young_modulus,
        poisson,
        k,
        min_height_mm,
        max_height_mm,
        height_step_mm,
        sigma_rel,
        sigma_abs_mm,
        local,
    )
    campaign = L.read_campaign([drops] + ([crit] if crit is not None else []))
    r = next_drop(campaign, req)
    if json_out:
        print_json(r.to_dict() | {"target": req.targets})
        return
    print_warnings(f"{w['code']}: {w['message']}" for w in r.warnings)
    typer.echo(format_round(r, req.targets))


@user_errors
def watch_cmd(
    drops: Path = typer.Argument(..., help="Drops CSV, followed as rows are appended."),
    crit: Path | None = typer.Argument(None, help="Critical-heights CSV (optional)."),
    indenters: str = _IND,
    target: list[str] | None = _TARGET,
    guess: list[str] | None = _GUESS,
    params_file: Path | None = _PARAMS,
    young_modulus: float | None = _E,
    poisson: float | None = _NU,
    k: float | None = _K,
    min_height_mm: float = _LO,
    max_height_mm: float = _HI,
    height_step_mm: float = _STEP,
    sigma_rel: float = _SREL,
    sigma_abs_mm: float = _SABS,
    local: bool = _LOCAL,
    png: Path = typer.Option(Path("watch.png"), "--png", help="Fig 4 and the stderr history, redrawn each round."),
    interval: float = typer.Option(1.0, "--interval", help="Seconds between looks at the file."),
    once: bool = typer.Option(False, "--once", help="One round, then exit (scripts and tests)."),
) -> None:
    """Follow DROPS as rows are appended: refit, redraw, print the next drop; stop at the target."""
    from reboundfit.cli.common import check_plot_format, write_atomic
    from reboundfit.plan import information as L
    from reboundfit.plan.sequential import draw_watch, format_round, next_drop

    check_plot_format(png)
    req = _request(
        indenters,
        target,
        guess,
        params_file,
        young_modulus,
        poisson,
        k,
        min_height_mm,
        max_height_mm,
        height_step_mm,
        sigma_rel,
        sigma_abs_mm,
        local,
    )
    paths = [drops] + ([crit] if crit is not None else [])
    rounds: list[Any] = []
    seen, theta, shown = None, None, set()
    try:
        while True:
            stamp = tuple((p.stat().st_mtime_ns, p.stat().st_size) for p in paths)
            if stamp != seen:
                seen = stamp
                try:
                    campaign = L.read_campaign(paths)
                except L.InputError as exc:
                    if once:
                        raise
                    typer.echo(f"waiting: {exc}", err=True)  # a row being typed; look again
                    time.sleep(interval)
                    continue
                r = next_drop(campaign, req, theta)
                theta, rounds = r.theta, [*rounds, r]
                print_warnings(f"{w['code']}: {w['message']}" for w in r.warnings if w["code"] not in shown)
                shown |= {w["code"] for w in r.warnings}
                write_atomic(png, partial(draw_watch, campaign, rounds), force=True)
                typer.echo(format_round(r, req.targets) + f"\n  (figure: {png})\n")
                if r.done or once:
                    return
            time.sleep(interval)
    except KeyboardInterrupt:
        typer.echo("stopped; the drops file was not touched", err=True)
        raise typer.Exit(130) from None
