"""``rebound predict`` and ``rebound catalog``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from reboundfit.cli.common import (
    QUIET_OPTION,
    STYLE_OPTION,
    VERBOSE_OPTION,
    check_plot_format,
    print_json,
    print_warnings,
    refuse_overwrite,
    user_errors,
    verbosity,
    write_atomic,
)


def register(app: typer.Typer) -> None:
    """Add the commands of this module to ``app``."""
    app.command(
        "predict",
        epilog="\b\nExamples:\n  rebound predict --ball 3\n  rebound predict --diameter-mm 5 --mass-g 0.5 "
        "--height 100 --height 300 --json\n  rebound predict --ball 3 --params report/report.json --plot curve.png",
    )(predict_cmd)
    app.command("catalog", epilog="\b\nExamples:\n  rebound catalog\n  rebound catalog --json")(catalog_cmd)


def resolve_indenter(ball: int | None, projectile: int | None, diameter_mm: float | None, mass_g: float | None):
    """Return the indenter named by the mutually exclusive options."""
    from reboundfit import catalog
    from reboundfit.diagnostics import ReboundError

    chosen = sum(x is not None for x in (ball, projectile)) + (diameter_mm is not None or mass_g is not None)
    if chosen != 1:
        raise ReboundError("give exactly one of --ball N, --projectile N, or --diameter-mm D --mass-g M")
    if ball is not None:
        return catalog.ball(ball)
    if projectile is not None:
        return catalog.projectile(projectile)
    if diameter_mm is None or mass_g is None:
        raise ReboundError("a custom indenter needs both --diameter-mm and --mass-g")
    return catalog.Indenter(f"custom D={diameter_mm:g}mm M={mass_g:g}g", diameter_mm * 1e-3, mass_g * 1e-3)


#: What ``predict`` tells a user whose --params report lacks n, ⟨k·w⟩ or α0.
FILL_HOW = (
    "give them with --n, --kw (SI) and --alpha0, or --assume-paper-adhesion to use the paper's "
    "(n = 0.55, ⟨k·w⟩ = 35.15 J m^-(2+n) s^n, alpha0 = 0.625)"
)


def resolve_parameters(
    params_file: Path | None,
    young_modulus: float | None,
    poisson: float | None,
    given: dict[str, float | None] | None = None,
    assume_paper: bool = False,
):
    """Return the parameter set.

    The paper's, or a file's, with material overrides; and the notes on what is not the file's (a fit's report that left
    n, ⟨k·w⟩ or α0 null is refused unless ``given`` or ``assume_paper``).
    """
    from reboundfit.params import PAPER, load_parameters_filled

    known: dict[str, float] = {nm: x for nm, x in (given or {}).items() if x is not None}
    notes: list[str] = []
    if params_file is None:
        params = PAPER.with_(**known) if known else PAPER
        notes = [f"{nm} = {x:.4g} is given, in place of the paper's" for nm, x in known.items()]
    else:
        params, notes = load_parameters_filled(params_file, known, assume_paper=assume_paper, how=FILL_HOW)
    changes = {}
    if young_modulus is not None:
        changes["young_modulus"] = young_modulus
    if poisson is not None:
        changes["poisson"] = poisson
    return (params.with_(**changes) if changes else params), notes


def series_parameters(params_file: Path | None, temperature_c: float, extrapolate: bool, given: dict):
    """Return (parameters, covariance, notes) at ``temperature_c`` [°C] from a temperature series' report.json."""
    from reboundfit.diagnostics import ReboundError
    from reboundfit.equations.viscoelastic import celsius_to_kelvin
    from reboundfit.fitting.temperature import series_at
    from reboundfit.inputs import JSON_LIMIT, read_input_text
    from reboundfit.params import parse_json_text

    if params_file is None:
        raise ReboundError("--temperature-c needs --params REPORT (a 'rebound fit --temperature-series' report.json)")
    if given.get("n") is not None or given.get("kw") is not None:
        raise ReboundError("--temperature-c takes n and ⟨k·w⟩ from the series: not with --n or --kw")
    data = parse_json_text(read_input_text(params_file, what="parameter JSON file", limit=JSON_LIMIT), str(params_file))
    series = data.get("temperature_series") if isinstance(data, dict) else None
    if not isinstance(series, dict):
        raise ReboundError(f"{params_file}: no temperature_series (write it with 'rebound fit --temperature-series')")
    st = series_at(series, float(celsius_to_kelvin(temperature_c)), extrapolate=extrapolate, alpha0=given.get("alpha0"))
    return st.params, st.covariance, st.notes


def _fit_rate(params_file: Path | None, cov: Any) -> tuple[tuple[float, float] | None, Any]:
    """Return the α0(v) = α0 (v/v_ref)^m of a report fitted with ``--alpha0 power`` (else None), and the covariance.

    Its covariance has no row for m: with α0(v) the interval is dropped, with a warning.
    """
    if params_file is None:
        return None, cov
    from reboundfit.params import rate_of_report

    m, v_ref = rate_of_report(params_file)  # a fit with --alpha0 power: its α0(v), never a constant α0
    rate = None if m is None or v_ref is None else (m, v_ref)
    if rate is not None and cov is not None:
        print_warnings(
            ["the fit's alpha0(v) = alpha0 (v/v_ref)^m is used; its covariance has no row for m: no interval"]
        )
        cov = None
    return rate, cov


@user_errors
def predict_cmd(
    ball: int | None = typer.Option(None, "--ball", help="Table I ball number (1-6)."),
    projectile: int | None = typer.Option(None, "--projectile", help="Table I projectile number (1-4)."),
    diameter_mm: float | None = typer.Option(
        None, "--diameter-mm", help="Custom indenter: diameter of curvature [mm]."
    ),
    mass_g: float | None = typer.Option(None, "--mass-g", help="Custom indenter: mass [g]."),
    params_file: Path | None = typer.Option(None, "--params", help="Parameter set JSON (or a fit's report.json)."),
    young_modulus: float | None = typer.Option(None, "--young-modulus", help="Override E [Pa]."),
    poisson: float | None = typer.Option(None, "--poisson", help="Override Poisson's ratio ν."),
    n_given: float | None = typer.Option(None, "--n", help="Crack-kinetics exponent n [1] (overrides --params)."),
    kw_given: float | None = typer.Option(None, "--kw", help="⟨k·w⟩ [J m^-(2+n) s^n] (SI; overrides --params)."),
    alpha0_given: float | None = typer.Option(None, "--alpha0", help="Bulk resilience α0 [1] (overrides --params)."),
    assume_paper_adhesion: bool = typer.Option(
        False,
        "--assume-paper-adhesion",
        help="Use the paper's n, ⟨k·w⟩ (and α0) where the --params fit did not determine them (said on stderr).",
    ),
    temperature_c: float | None = typer.Option(
        None,
        "--temperature-c",
        help="Predict at this temperature [°C] from a --params report of 'rebound fit --temperature-series'.",
    ),
    extrapolate: bool = typer.Option(
        False, "--extrapolate", help="Allow --temperature-c outside the measured temperatures (α0 then from --alpha0)."
    ),
    height_mm: list[float] | None = typer.Option(None, "--height", help="Drop height [mm]; repeatable."),
    hertz: str = typer.Option("paper", "--hertz", help="Hertz time constant: 'paper' (3.29) or 'exact' (2.868)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object (SI units)."),
    plot: Path | None = typer.Option(None, "--plot", help="Write h'/h against h to this PNG/SVG/PDF file."),
    force: bool = typer.Option(False, "--force", help="Replace an existing --plot file."),
    style: str = STYLE_OPTION,
    quiet: bool = QUIET_OPTION,
    verbose: bool = VERBOSE_OPTION,
) -> None:
    """Critical height h_c (Eq 17) and rebound curve h'(h) (Eq 22) of one indenter."""
    from reboundfit.diagnostics import ReboundError
    from reboundfit.fitting.prediction import predict
    from reboundfit.units import HERTZ_CONSTANTS

    level = verbosity(quiet, verbose)
    if hertz not in HERTZ_CONSTANTS:
        raise ReboundError(f"--hertz must be one of {', '.join(HERTZ_CONSTANTS)}, got '{hertz}'")
    if plot is not None:
        from reboundfit.report.figures.context import resolve_style

        check_plot_format(plot)
        refuse_overwrite(plot, force)
        resolve_style(style)
    indenter = resolve_indenter(ball, projectile, diameter_mm, mass_g)
    given = {"alpha0": alpha0_given, "n": n_given, "kw": kw_given}
    if temperature_c is not None:
        params, cov, notes = series_parameters(params_file, temperature_c, extrapolate, given)
    else:
        params, notes = resolve_parameters(params_file, young_modulus, poisson, given, assume_paper_adhesion)
    heights = None
    if height_mm:
        if any(not (h > 0) for h in height_mm):
            raise ReboundError("--height must be > 0 mm")
        heights = [h * 1e-3 for h in height_mm]
    from reboundfit.fitting.prediction import predict_warnings

    print_warnings(predict_warnings(indenter, heights))
    if young_modulus is not None:
        from reboundfit.validate import young_modulus_diagnostic

        print_warnings([d for d in (young_modulus_diagnostic(young_modulus),) if d is not None])
    from reboundfit.fitting.prediction import load_covariance

    if temperature_c is None:
        cov = load_covariance(params_file) if params_file is not None else None
    elif notes:
        print_warnings(notes)
        notes = []
    if notes:
        if cov is not None:
            notes.append("the fit's covariance is not used: it does not cover the values that are not the fit's")
            cov = None
        print_warnings(notes)
    rate, cov = _fit_rate(params_file if temperature_c is None else None, cov)
    pred = predict(indenter, params, heights, hertz_constant=HERTZ_CONSTANTS[hertz], covariance=cov, alpha0_rate=rate)
    if plot is not None:
        from reboundfit.report.figures.context import prediction_figure, save_figure, use_style

        with use_style(style):
            write_atomic(plot, lambda tmp: save_figure(prediction_figure([pred]), tmp), force=force)
    if json_out:
        print_json(pred.to_dict())
        return
    typer.echo(format_prediction(pred))
    if plot is not None and level >= 0:
        typer.echo(f"plot written to {plot}")


def _hc_pm(pred) -> str:
    """`` ± σ`` of h_c [mm] (linearised from the fit's covariance), or nothing."""
    se = pred.critical_height_log_stderr
    return "" if se is None else f" ± {pred.critical_height * se * 1e3:.2g}"


def _hc_interval(pred) -> str:
    iv = pred.critical_height_interval
    return "" if iv is None else f"; 95 % interval {iv[0] * 1e3:.4g} to {iv[1] * 1e3:.4g} mm from the fit's covariance"


HP_MM = "h' [mm]"
HP_RATIO = "h'/h"


def format_prediction(pred) -> str:
    """Human-readable table of a :class:`~reboundfit.fitting.prediction.Prediction`."""
    p, ind = pred.params, pred.indenter
    tn = pred.thornton_ning
    ratio = f"{pred.critical_height / tn.critical_height:.3g}" if tn.critical_height > 0 else "∞"
    lines = [
        f"indenter   {ind.name}: diameter of curvature {ind.diameter * 1e3:.4g} mm, mass {ind.mass * 1e3:.4g} g",
        f"rubber     {p.name}: E = {p.young_modulus / 1e6:.4g} MPa, ν = {p.poisson:.3g}, α0 = {p.alpha0:.4g}",
        f"adhesion   n = {p.n:.4g}, k = {p.k:.4g} m^-n s^n, ⟨k·w⟩ = {p.kw:.4g} J m^-(2+n) s^n, "
        f"w = {p.w * 1e3:.4g} mJ/m²",
        f"critical height h_c = {pred.critical_height * 1e3:.4g}{_hc_pm(pred)} mm  "
        f"(Eq 17, Hertz constant {pred.hertz_constant:.4g}){_hc_interval(pred)}",
        f"peers      Thornton & Ning (1998), elastic JKR with Γ = w: v_s = {tn.sticking_velocity * 1e3:.4g} mm/s, "
        f"h_TN = v_s²/(2g) = {tn.critical_height * 1e6:.4g} µm  (h_c/h_TN = {ratio})",
        "",
        f"{'h [mm]':>12} {HP_MM:>14} {HP_RATIO:>10}  outcome  {'e_TN(v)':>9}",
    ]
    e_tn = tn.restitution(pred.drop_heights)
    for h, hp, s, e in zip(pred.drop_heights, pred.rebound_heights, pred.stuck, e_tn, strict=True):
        lines.append(f"{h * 1e3:12.4g} {hp * 1e3:14.4g} {hp / h:10.4f}  {'stuck  ' if s else 'bounces'}  {e:9.6f}")
    return "\n".join(lines)


@user_errors
def catalog_cmd(json_out: bool = typer.Option(False, "--json", help="Print JSON (SI units).")) -> None:
    """Print Table I: the ten indenters with diameter of curvature and mass."""
    from reboundfit.catalog import CATALOG

    if json_out:
        print_json(
            [{"name": i.name, "kind": i.kind, "diameter_m": i.diameter, "mass_kg": i.mass} for i in CATALOG.values()]
        )
        return
    typer.echo(f"{'indenter':<12} {'kind':<11} {'diameter [mm]':>13} {'mass [g]':>9}")
    for i in CATALOG.values():
        typer.echo(f"{i.name:<12} {i.kind:<11} {i.diameter * 1e3:13.4g} {i.mass * 1e3:9.4g}")
