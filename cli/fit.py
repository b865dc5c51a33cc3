"""``rebound fit``: reduce a campaign (CSV files) to α0, h_c, ⟨k·w⟩, w, n, β, ψ with uncertainties.

``rebound fit A/ B/ C/ --out cmp``: a batch over sample folders, one report each and a summary.
"""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from reboundfit.cli.common import (
    EXIT_BAD_INPUT,
    QUIET_OPTION,
    STYLE_OPTION,
    VERBOSE_OPTION,
    fail,
    print_json,
    print_warnings,
    stop_children,
    user_errors,
    verbosity,
)
from reboundfit.cli.console import ProgressCounter, StageLine

if TYPE_CHECKING:
    from reboundfit.run.fit import FitReport
    from reboundfit.settings import FitSettings


def fit_folders(
    folders: list[Path],
    out: Path,
    force: bool,
    json_out: bool,
    plots: bool,
    settings: FitSettings,
    show: bool = True,
    formats: str = "png",
    jobs: int | None = None,
    style: str | None = None,
) -> None:
    """``rebound fit A/ B/ --out cmp``: one sample per folder (:func:`reboundfit.run.batch.run_batch`).

    ``jobs`` worker processes (default: the usable cores; 1: in this process) fit the samples.
    Exit code 2 if any sample failed (the others are fitted and written, the summary says why).
    """
    from reboundfit.diagnostics import ReboundError
    from reboundfit.report.figures.context import resolve_style, use_style
    from reboundfit.run.batch import FIGURE_MODULES, FIT_MODULES, process_pool, run_batch, usable_cores

    files = [str(f) for f in folders if not f.is_dir()]
    if files:
        raise ReboundError(
            f"give either sample folders or CSV files, not both ({', '.join(files[:3])} is a file): "
            "a batch takes one folder per sample"
        )
    tty = show and sys.stderr.isatty() and not json_out

    def progress(done: int, total: int, res) -> None:
        if tty:
            typer.echo(f"[{done}/{total}] {res.sample.name}: {'fitted' if res.ok else 'failed'}", err=True)
        if done == total and pool is not None:  # the workers exit (about 0.5 s each) while the summary is drawn
            pool.shutdown(wait=False)

    workers = min(usable_cores() if jobs is None else jobs, len(folders))
    style_file = resolve_style(style) if plots else None
    # The workers start first: their imports overlap this process's (matplotlib's style, the summary's).
    pool = process_pool(workers, style_file, FIT_MODULES + (FIGURE_MODULES if plots else ())) if workers > 1 else None
    try:
        with use_style(style_file):
            batch = run_batch(
                folders, out, force=force, progress=progress, plots=plots, formats=formats, settings=settings,
                executor=pool,
            )  # fmt: skip
    except BaseException:
        if pool is not None:  # a refusal, Ctrl-C (the signal handler stopped them already): stop the workers
            stop_children(grace=0.5)
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    if pool is not None:
        pool.shutdown()
    for res in batch.failed:
        typer.echo(f"error: sample {res.sample.name}: {res.error}", err=True)
    if json_out:
        print_json({"samples": batch.summary, "out": str(out)})
    else:
        from reboundfit.report.batch_summary import format_summary_table

        typer.echo(format_summary_table(batch.summary))
        typer.echo(f"\nbatch written to {out}/ (summary.md, summary.html, summary.csv, one report folder per sample)")
    if batch.failed:
        raise typer.Exit(EXIT_BAD_INPUT)


def series_folders(
    folders: list[Path], out: Path | None, force: bool, json_out: bool, plots: bool, settings: FitSettings, formats: str
) -> None:
    """``rebound fit A/ B/ --temperature-series``: one fit through the WLF shift (:mod:`reboundfit.run.batch`)."""
    from reboundfit.run.batch import run_temperature_series

    res = run_temperature_series(folders, out, force=force, plots=plots, formats=formats, settings=settings)
    print_warnings(res.warnings)
    if json_out:
        print_json(res.report)
    else:
        from reboundfit.report.markdown import series_lines

        typer.echo("\n".join(series_lines(res.report["temperature_series"])))
        if out is not None:
            typer.echo(f"\nreport written to {out}/ (report.md, report.json{', figures/' if res.figures else ''})")


class ErrorModel(StrEnum):
    """``--error-model`` values."""

    estimate = "estimate"
    fixed = "fixed"


class BulkLoss(StrEnum):
    """``--bulk-loss`` values."""

    constant = "constant"
    viscoelastic = "viscoelastic"


class Model(StrEnum):
    """``--model`` values."""

    closed_form = "closed-form"
    dynamics = "dynamics"


class Alpha0Model(StrEnum):
    """``--alpha0`` values."""

    constant = "constant"
    power = "power"


class Likelihood(StrEnum):
    """``--likelihood`` values."""

    gaussian = "gaussian"
    student_t = "student-t"


#: Exit code when the input was readable but nothing at all could be fitted.
EXIT_NOTHING_FITTED = 1
#: The report folder when --out is not given (and --json is not either).
DEFAULT_OUT = Path("rebound-report")

# The options of ``rebound fit``, one alias each, so that its signature is one short line per option.

# str, not Path: Path("./-") is "-", which would read stdin
FilesArg = Annotated[
    list[str],
    typer.Argument(
        metavar="CSV...",
        help="Campaign CSV files: drops, and optionally critical heights ('-': stdin; './-' is a file); or sample "
        "folders (a batch: one report per folder, and summary.csv).",
    ),
]
OutOpt = Annotated[
    Path | None,
    typer.Option(
        "-o",
        "--out",
        help="Output folder (report.md, report.json, figures) [default: rebound-report; "
        "with --json and no --out nothing is written].",
    ),
]
ForceOpt = Annotated[
    bool,
    typer.Option("--force", help="Replace an earlier rebound report in --out (never a folder rebound did not write)."),
]
JsonOutOpt = Annotated[bool, typer.Option("--json", help="Print the result object (SI) to stdout.")]
NoPlotsOpt = Annotated[bool, typer.Option("--no-plots", help="Do not draw the figures.")]
FiguresOpt = Annotated[
    str,
    typer.Option("--figures", metavar="FORMATS", help="Figure formats, comma-separated: png (default), svg, pdf, ..."),
]
BootstrapOpt = Annotated[
    int | None,
    typer.Option(
        "--bootstrap", min=0, help="Bootstrap resamples for the joint fit's intervals (0: profile likelihood)."
    ),
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Seed of the bootstrap (0 <= seed < 2**32; default 0).")]
YoungModulusOpt = Annotated[
    float | None, typer.Option("--young-modulus", help="Young's modulus E of the rubber [Pa] (default 0.89e6).")
]
BulkLossOpt = Annotated[
    BulkLoss | None,
    typer.Option(
        "--bulk-loss",
        help="Also fit a rate-dependent talc loss: 'viscoelastic' (dissipative constant A, Padé e(v)) "
        "beside the constant α0 (default 'constant': α0 only).",
    ),
]
ModelOpt = Annotated[
    Model | None,
    typer.Option(
        "--model",
        help="'dynamics': also refit α0, n, ⟨k·w⟩ with the time-resolved dynamics (slow: seconds to minutes) "
        "beside the closed form (default 'closed-form').",
    ),
]
PoissonOpt = Annotated[float | None, typer.Option("--poisson", help="Poisson's ratio ν of the rubber (default 0.5).")]
KOpt = Annotated[
    float | None, typer.Option("--k", help="Crack-kinetics prefactor k [m^-n s^n] (SI; default 1440); w = ⟨k·w⟩/k.")
]
ProcedureNOpt = Annotated[
    str | None,
    typer.Option(
        "--procedure-n",
        help="n assumed by the paper's procedure in Eq 17 (default the paper's 0.55), or 'auto': its own n from ψ.",
    ),
]
FixOpt = Annotated[
    list[str] | None,
    typer.Option("--fix", metavar="NAME=VALUE", help="Hold alpha0, n, kw, sigma_abs_mm or sigma_rel (repeatable)."),
]
BoundOpt = Annotated[
    list[str] | None,
    typer.Option("--bound", metavar="NAME=LO:HI", help="Bound a fitted parameter; LO or HI may be empty (repeatable)."),
]
ConditionOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--condition",
        metavar="KEY=VALUE",
        help="A test condition for the reports, e.g. temperature_c=23, operator=AB (repeatable; as [conditions]).",
    ),
]
ConfigOpt = Annotated[
    Path | None,
    typer.Option("--config", help="A fit file (TOML) with these options; flags override it (report.json 'config')."),
]
ErrorModelOpt = Annotated[
    ErrorModel | None,
    typer.Option(
        "--error-model",
        help="estimate: σ_abs and σ_rel of the rebound heights fitted with the physics; fixed: 1 mm and 3 %.",
    ),
]
SigmaAbsMmOpt = Annotated[float | None, typer.Option("--sigma-abs-mm", help="Hold σ_abs of a rebound height [mm].")]
SigmaRelOpt = Annotated[float | None, typer.Option("--sigma-rel", help="Hold σ_rel of a rebound height (0.03 = 3 %).")]
Alpha0ModelOpt = Annotated[
    Alpha0Model | None,
    typer.Option("--alpha0", help="'power': fit α0(v) = α0·(v/v_ref)^m with the adhesion (default 'constant')."),
]
LikelihoodOpt = Annotated[
    Likelihood | None,
    typer.Option("--likelihood", help="Scatter of the rebound heights: 'gaussian' (default) or 'student-t' (robust)."),
]
NuOpt = Annotated[
    float | None, typer.Option("--nu", help="Degrees of freedom of the Student-t likelihood (default 4).")
]
NoOutlierScreenOpt = Annotated[
    bool, typer.Option("--no-outlier-screen", help="Do not look for outlying rebounds (the screen runs by default).")
]
AdhesionLevelOpt = Annotated[
    float | None,
    typer.Option("--adhesion-level", help="p below which the test against h' = α0·h declares adhesion (default 0.01)."),
]
BallDensityOpt = Annotated[
    float | None,
    typer.Option("--ball-density", help="Mean density of balls the CSV does not describe [kg m^-3] (unit checks)."),
]
SurfaceOpt = Annotated[
    str | None,
    typer.Option(
        "--surface",
        help="talc or clean: the surface of every drop, for drops files without a surface column "
        "(a file that has one is refused).",
    ),
]
TimingErrorSOpt = Annotated[
    float | None,
    typer.Option(
        "--timing-error-s", help="Hold σ of an acoustic flight time [s] (default: estimated from the scatter)."
    ),
]
AirDragOpt = Annotated[
    float | None,
    typer.Option("--air-drag", help="Drag coefficient C_d of the balls: correct acoustic apexes for air drag (0.47)."),
]
AirDensityOpt = Annotated[
    float | None,
    typer.Option("--air-density", help="Air density of the --air-drag correction [kg m^-3] (default 1.204)."),
]
TemperatureSeriesOpt = Annotated[
    bool,
    typer.Option(
        "--temperature-series",
        help="Sample folders at several temperatures (fit.toml [conditions] temperature_c): one fit through the "
        "WLF shift, shared n and ⟨k·w⟩_ref, α0 per temperature.",
    ),
]
WlfC1Opt = Annotated[float | None, typer.Option("--wlf-c1", help="Temperature series: hold WLF C1 at T_ref [1].")]
WlfC2Opt = Annotated[float | None, typer.Option("--wlf-c2", help="Temperature series: hold WLF C2 at T_ref [K].")]
WlfTgCOpt = Annotated[
    float | None,
    typer.Option(
        "--wlf-tg-c", help="Temperature series: the universal WLF constants (17.44, 51.6 K) at this T_g [°C]."
    ),
]
TRefCOpt = Annotated[
    float | None,
    typer.Option(
        "--t-ref-c", help="Temperature series: reference temperature [°C] (default: the middle of the series)."
    ),
]
NotebookOpt = Annotated[
    bool,
    typer.Option(
        "--notebook", help="Also write report.ipynb (and its fit.toml): re-reads the CSVs, refits, shows all."
    ),
]
JobsOpt = Annotated[
    int | None,
    typer.Option("--jobs", min=1, help="Worker processes of a batch over sample folders [default: the usable cores]."),
]
TimingsOpt = Annotated[bool, typer.Option("--timings", hidden=True, help="Print stage timings to stderr.")]


def columns_help() -> str:
    """Return the CSV columns and unit suffixes ``rebound fit`` reads, from the reader's own tables."""
    from reboundfit.campaign.data import CRITICAL_COLUMNS, DROP_COLUMNS, OPTIONAL_COLUMNS
    from reboundfit.units import LENGTH_SUFFIXES, MASS_SUFFIXES

    example = {"length": "mm", "mass": "g"}

    def listing(columns: dict[str, str]) -> str:
        names = []
        for stem, kind in columns.items():
            name = f"{stem}_{example[kind]}" if kind in example else stem
            names.append(f"[{name}]" if stem in OPTIONAL_COLUMNS else name)
        return ", ".join(names)

    def suffixes(table: dict[str, float]) -> str:
        return " ".join(f"_{s}" for s in table)

    return (
        "\b\nCSV files (any order of files and columns; header names any case):\n"
        f"  drops:            {listing(DROP_COLUMNS)}\n"
        f"  critical heights: {listing(CRITICAL_COLUMNS)}\n"
        f"  unit suffixes:    lengths {suffixes(LENGTH_SUFFIXES)}; masses {suffixes(MASS_SUFFIXES)}\n"
        "  [bracketed] columns may be left out (or empty) for the Table I names ball1-ball6,\n"
        "  projectile1-projectile4; surface is clean or talc; a rebound height of 0 means stuck.\n"
        "  In place of the heights: drop_height_mm + restitution (e = sqrt(h'/h)), or\n"
        "  impact_speed_m_s + rebound_speed_m_s (h = v^2/2g).\n"
        "  Optional rebound_height_sd_mm: a known reading error of each h' (sigma^2 = sigma_model^2 + sd^2).\n"
        "  '-' as a file reads one CSV from standard input.\n"
        "\n\b\nExamples:\n"
        "  rebound fit drops.csv critical_heights.csv -o report\n"
        "  rebound fit drops.csv --json > result.json      (writes nothing to disk)\n"
        "  cat drops.csv | rebound fit - -q -o report"
    )


def register(app: typer.Typer) -> None:
    """Add ``fit`` to ``app``."""
    app.command("fit", epilog=columns_help())(fit_cmd)


def _fit_settings(given: dict[str, Any]) -> FitSettings:
    """Return the settings of ``rebound fit``: its ``--config`` file, then its flags (:mod:`reboundfit.settings`).

    ``given`` holds :func:`fit_cmd`'s options as given (``None``: not given).
    """
    from reboundfit.settings import FitSettings, flag_layer, read_settings

    flags = {
        "young_modulus": given["young_modulus"],
        "poisson": given["poisson"],
        "k": given["k"],
        "procedure_n": given["procedure_n"],
        "bootstrap": given["bootstrap"],
        "seed": given["seed"],
        "error_model": given["error_model"],
        "bulk_loss": given["bulk_loss"],
        "model": given["model"],
        "sigma_abs_mm": given["sigma_abs_mm"],
        "sigma_rel": given["sigma_rel"],
        "alpha0_model": given["alpha0_model"],
        "likelihood": given["likelihood"],
        "nu": given["nu"],
        "screen_outliers": False if given["no_outlier_screen"] else None,
        "adhesion_level": given["adhesion_level"],
        "ball_density": given["ball_density"],
        "timing_error": given["timing_error_s"],
        "air_drag": given["air_drag"],
        "air_density": given["air_density"],
        "wlf_c1": given["wlf_c1"],
        "wlf_c2": given["wlf_c2"],
        "wlf_tg_c": given["wlf_tg_c"],
        "t_ref_c": given["t_ref_c"],
    }
    config = given["config"]
    layers = [read_settings(config)] if config is not None else []
    fix, bound, condition = given["fix"] or [], given["bound"] or [], given["condition"] or []
    return FitSettings.layered(*layers, flag_layer(flags, fix, bound, condition))


def _fit_sample_folders(
    files: list[str],
    out: Path | None,
    force: bool,
    json_out: bool,
    no_plots: bool,
    figures: str,
    settings: FitSettings,
    notebook: bool,
    temperature_series: bool,
    jobs: int | None,
    style: str,
    level: int,
) -> bool:
    """Fit a temperature series or a batch of sample folders, if that is what was asked; return whether it was."""
    if temperature_series:
        series_folders(
            [Path(f) for f in files],
            out or (None if json_out else DEFAULT_OUT),
            force,
            json_out,
            not no_plots,
            settings,
            figures,
        )
        return True
    if any(Path(f).is_dir() for f in files):
        if notebook:
            raise fail("--notebook writes one fit's notebook: give CSV files, not sample folders", code=EXIT_BAD_INPUT)
        fit_folders(
            [Path(f) for f in files], out or DEFAULT_OUT, force, json_out, not no_plots, settings, level >= 0, figures,
            jobs, style,
        )  # fmt: skip
        return True
    return False


def _fit_csv_files(
    files: list[str],
    out: Path | None,
    force: bool,
    json_out: bool,
    no_plots: bool,
    figures: str,
    settings: FitSettings,
    surface: str | None,
    notebook: bool,
    jobs: int | None,
    style: str,
    level: int,
) -> tuple[FitReport, Path | None]:
    """Fit the CSV files of one campaign and write its report (and notebook); return the fit and its folder."""
    from reboundfit.report.figures.context import use_style
    from reboundfit.run.fit import NothingFitted, run_fit

    if jobs is not None:
        raise fail("--jobs fits the samples of a batch in parallel: give sample folders", code=EXIT_BAD_INPUT)
    if out is None and not json_out:
        out = DEFAULT_OUT
    if notebook and (out is None or any(str(f) == "-" for f in files)):
        why = "an --out folder" if out is None else "the inputs as files (standard input cannot be read again)"
        raise fail(f"--notebook needs {why}", code=EXIT_BAD_INPUT)
    if notebook:
        from reboundfit.outputs import check_output_dir

        assert out is not None  # --notebook needs --out (above)
        check_output_dir(out, force, inputs=[str(f) for f in files])  # refused before the fit, as without it

    stages = StageLine(enabled=level >= 0 and not json_out)
    with (
        ProgressCounter(settings.bootstrap, "bootstrap", enabled=level >= 0 and not json_out) as counter,
        use_style(None if no_plots else style),
    ):
        try:
            result = run_fit(
                [str(f) for f in files],
                None if notebook else out,
                force=force,
                plots=not no_plots,
                progress=counter.update if counter.enabled else None,
                formats=figures,
                stage=stages,
                settings=settings,
                surface=surface,
            )
            if notebook:  # run_fit writes no notebook: the write step does (an output, not a fit setting)
                assert out is not None
                result.write(out, force=force, plots=not no_plots, formats=figures, stage=stages, notebook=True)
        except NothingFitted as exc:
            raise fail(str(exc), code=EXIT_NOTHING_FITTED) from None
        finally:
            stages.clear()
    return result, out


def _print_fit(result: FitReport, out: Path | None, json_out: bool, notebook: bool, timings: bool, level: int) -> None:
    """Print a fit's warnings, timings and summary (or its result object with ``--json``)."""
    from reboundfit.report.documents import format_summary

    print_warnings(result.warnings, codes=("unit_suspect",))
    if timings or level > 0:
        typer.echo("timings [s]: " + " ".join(f"{k}={v:.4f}" for k, v in result.timings.items()), err=True)
    if json_out:
        print_json(result.to_dict())
    elif level >= 0:
        typer.echo(format_summary(result))
        more = (", residuals.csv" if result.joint is not None else "") + (", figures/" if result.figure_files else "")
        more += ", report.ipynb, fit.toml" if notebook else ""
        typer.echo(
            f"\nreport written to {out}/ (report.md, report.html, report.json, parameters.csv, parameters.tex, "
            f"indenters.csv, heights.csv{more})"
        )


@user_errors
def fit_cmd(
    files: FilesArg,
    out: OutOpt = None,
    force: ForceOpt = False,
    json_out: JsonOutOpt = False,
    no_plots: NoPlotsOpt = False,
    figures: FiguresOpt = "png",
    bootstrap: BootstrapOpt = None,
    seed: SeedOpt = None,
    young_modulus: YoungModulusOpt = None,
    bulk_loss: BulkLossOpt = None,
    model: ModelOpt = None,
    poisson: PoissonOpt = None,
    k: KOpt = None,
    procedure_n: ProcedureNOpt = None,
    fix: FixOpt = None,
    bound: BoundOpt = None,
    condition: ConditionOpt = None,
    config: ConfigOpt = None,
    error_model: ErrorModelOpt = None,
    sigma_abs_mm: SigmaAbsMmOpt = None,
    sigma_rel: SigmaRelOpt = None,
    alpha0_model: Alpha0ModelOpt = None,
    likelihood: LikelihoodOpt = None,
    nu: NuOpt = None,
    no_outlier_screen: NoOutlierScreenOpt = False,
    adhesion_level: AdhesionLevelOpt = None,
    ball_density: BallDensityOpt = None,
    surface: SurfaceOpt = None,
    timing_error_s: TimingErrorSOpt = None,
    air_drag: AirDragOpt = None,
    air_density: AirDensityOpt = None,
    temperature_series: TemperatureSeriesOpt = False,
    wlf_c1: WlfC1Opt = None,
    wlf_c2: WlfC2Opt = None,
    wlf_tg_c: WlfTgCOpt = None,
    t_ref_c: TRefCOpt = None,
    notebook: NotebookOpt = False,
    jobs: JobsOpt = None,
    timings: TimingsOpt = False,
    style: str = STYLE_OPTION,
    quiet: bool = QUIET_OPTION,
    verbose: bool = VERBOSE_OPTION,
) -> None:
    """Fit a rebound campaign two ways (the paper's procedure and a joint fit) and write a report."""
    given = dict(locals())  # the first statement: exactly the options as given, for the settings
    from reboundfit.report.figures.context import resolve_style

    level = verbosity(quiet, verbose)
    resolve_style(None if no_plots else style)  # a bad --style is refused before the fit
    settings = _fit_settings(given)
    if surface is not None and (notebook or temperature_series or any(Path(f).is_dir() for f in files)):
        why = "--notebook (the notebook re-reads the CSVs as they are)" if notebook else "sample folders"
        raise fail(f"--surface applies to the CSV files of one fit, not with {why}", code=EXIT_BAD_INPUT)
    if _fit_sample_folders(
        files, out, force, json_out, no_plots, figures, settings, notebook, temperature_series, jobs, style, level
    ):
        return
    result, out = _fit_csv_files(
        files, out, force, json_out, no_plots, figures, settings, surface, notebook, jobs, style, level
    )
    _print_fit(result, out, json_out, notebook, timings, level)
