"""The ``rebound fit`` job as a library function: read → analysis A → analysis B → outputs.

:func:`run_fit` reads the campaign CSV files (:mod:`reboundfit.campaign.read`), runs the paper's
procedure (:mod:`reboundfit.fitting.procedure`, analysis A) and the joint fit of all the data
(:func:`reboundfit.fitting.joint.fit_joint`, analysis B), then :meth:`FitResult.write` puts
``report.md``, ``report.json`` and the figures into an output folder that appears only when
everything has been written (:func:`reboundfit.outputs.atomic_output_dir`).  Heavy libraries load
inside the stages that need them: lmfit/scipy in the joint fit, matplotlib in the figures, pandas
in the tables of :class:`FitResult`.

The opt-in model comparisons of ``rebound fit``: ``--bulk-loss viscoelastic`` and ``--model dynamics``.

Both run after the closed-form analyses and leave them untouched: the default fit's numbers do not
change.  :func:`run_bulk_loss` fits the viscoelastic dissipative constant A to the talc drops
(:mod:`reboundfit.fitting.variants`); :func:`run_dynamics` refits α0, n, ⟨k·w⟩ with the
time-resolved dynamics (:mod:`reboundfit.fitting.variants`), started from the joint fit.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from reboundfit.campaign.data import Campaign
from reboundfit.campaign.read import read_campaign
from reboundfit.diagnostics import Diagnostic, ReboundError
from reboundfit.fitting.checks import alpha0_conflict
from reboundfit.fitting.joint import fit_joint, user_options
from reboundfit.fitting.likelihood import ErrorSettings
from reboundfit.fitting.procedure import PAPER_N, ProcedureResult, paper_procedure
from reboundfit.fitting.result import FitResult, JointFit
from reboundfit.outputs import atomic_output_dir, check_output_dir
from reboundfit.provenance import provenance
from reboundfit.report import documents, json_report, tables, terminal
from reboundfit.report import figures as figure_files
from reboundfit.report.figures import BUILDERS, draw_all, model_figure_names
from reboundfit.settings import FitSettings, keyword_layer, read_settings
from reboundfit.validate import young_modulus_diagnostic

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from reboundfit.campaign.sequence import Sequences
    from reboundfit.fitting.variants import BulkLossFit, DynamicFit

#: Values of ``bulk_loss`` (``--bulk-loss``).
BULK_LOSS_MODELS: tuple[str, ...] = ("constant", "viscoelastic")
#: Values of ``model`` (``--model``).
FIT_MODELS: tuple[str, ...] = ("closed-form", "dynamics")


def run_bulk_loss(result: FitResult) -> tuple[BulkLossFit | None, str | None]:
    """Fit A and the constant α0 to the campaign's talc drops; ``(fit, None)`` or ``(None, reason)``."""
    from reboundfit.fitting.variants import fit_bulk_loss

    d = result.campaign.drops
    talc = (d.surface == "talc") & (d.rebound_height > 0)
    if not talc.any():
        return None, "bulk loss: no talc drops with a rebound"
    inds = result.campaign.indenters
    names = d.indenter[talc]
    try:
        fit = fit_bulk_loss(
            d.drop_height[talc],
            d.rebound_height[talc],
            [inds[n].radius for n in names],
            [inds[n].mass for n in names],
            young_modulus=result.young_modulus,
            poisson=result.poisson,
            indenter=names,
            reading_sd=d.rebound_sd[talc] if d.rebound_sd_column else None,
        )
    except ReboundError as exc:
        return None, f"bulk loss: {exc}"
    result.warnings.extend(_bulk_loss_notes(fit))
    return fit, None


def _bulk_loss_notes(fit: BulkLossFit) -> list[Diagnostic]:
    """Caveats of the bulk-loss fit a reader must see: a parameter or σ_abs held at its bound."""
    from reboundfit.diagnostics import Diagnostic

    notes = []
    for m, what in ((fit.viscoelastic, "the dissipative constant A"), (fit.constant, "the constant α0")):
        if m.parameter_at_bound:
            notes.append(
                Diagnostic("fit_note", f"bulk loss: {what} sits at its search bound; its interval is not a fit's")
            )
        if m.sigma_abs_at_floor:
            notes.append(
                Diagnostic(
                    "fit_note",
                    f"bulk loss ({m.name}): σ_abs sits at its floor {fit.sigma_abs_floor * 1e3:.3g} mm; "
                    "the talc residuals show no absolute noise under this model",
                )
            )
        if m.sigma_rel_at_floor:
            notes.append(
                Diagnostic(
                    "fit_note",
                    f"bulk loss ({m.name}): σ_rel sits at its floor 1e-6; "
                    "the talc residuals show no relative noise under this model",
                )
            )
    return notes


def run_dynamics(result: FitResult) -> tuple[DynamicFit | None, str | None]:
    """Refit with the dynamics fidelity from the joint fit's optimum; ``(fit, None)`` or ``(None, reason)``."""
    from reboundfit.fitting.variants import fit_dynamics

    start = {n: result.joint_parameter(n) for n in ("alpha0", "n", "kw")}
    if any(x is None for x in start.values()):
        return None, "dynamics fit: needs the closed-form joint fit's α0, n and ⟨k·w⟩ as its start"
    try:
        fit = fit_dynamics(
            result.campaign,
            young_modulus=result.young_modulus,
            poisson=result.poisson,
            k=result.k,
            start=start,  # type: ignore[arg-type]
        )
    except ReboundError as exc:
        return None, f"dynamics fit: {exc}"
    return fit, None


#: Figure formats written by default (``formats=`` / ``--figures png,svg,pdf`` for more).
FIGURE_FORMATS: tuple[str, ...] = figure_files.DEFAULT_FORMATS


class NothingFitted(ReboundError):
    """Neither analysis could estimate anything from the data."""


@dataclass(repr=False)
class FitReport(FitResult):
    """A :class:`~reboundfit.fitting.result.FitResult` with its report.

    What :func:`run_fit` and :func:`reboundfit.fit` return.

    ``.parameters`` and ``.indenters`` (pandas tables), ``.figures()``, ``.write(folder)``,
    ``.to_dict()`` (the report.json object), a short repr and an HTML display for a notebook.
    """

    def to_dict(self) -> dict[str, Any]:
        """Return the report object (what ``report.json`` holds and ``--json`` prints)."""
        return json_report.report_dict(self)

    @property
    def parameters(self) -> pd.DataFrame:
        """α0, n, ⟨k·w⟩, w, β, ψ (joint fit) and n from ψ, n from β (procedure), one row each (SI)."""
        return tables.parameters_frame(self)

    @property
    def indenters(self) -> pd.DataFrame:
        """One row per indenter: size, mass, counts and critical heights [m] (measured, procedure, fits)."""
        return tables.indenters_frame(self)

    def figures(self) -> dict[str, Figure]:
        """Return the report's figures as :class:`matplotlib.figure.Figure` objects (name → figure)."""
        figs = draw_all(self)[0]
        extra = model_figure_names(self)
        return {**figs, **draw_all(self, extra)[0]} if extra else figs

    def write(
        self,
        folder: str | Path,
        *,
        force: bool = False,
        plots: bool = True,
        formats: str | Sequence[str] = FIGURE_FORMATS,
        stage: Callable[[str], None] | None = None,
        notebook: bool = False,
    ) -> Path:
        """Write the whole report into ``folder``, all or nothing.

        It holds ``report.md``, ``report.html``, ``report.json``, ``residuals.csv``, the tables and the figures.

        ``formats`` are the figure formats (default PNG only; any that matplotlib writes, e.g.
        ``("png", "svg", "pdf")``).  ``stage`` is called with ``"figures"`` and ``"writing"`` as each starts.
        ``notebook``: also write ``report.ipynb`` (and the ``fit.toml`` it reads), which rebuilds the report
        from the same input files (:func:`reboundfit.report.documents.write_notebook`).

        Raises
        ------
        InputError
            If ``folder`` exists and is not empty, unless ``force``; for an unknown format; or, with
            ``notebook``, an input that is not a file (standard input, a DataFrame).
        """
        if plots:
            formats = figure_files.figure_formats(formats)
        if notebook:
            documents.notebook_inputs(self)  # refused before anything is drawn
        inputs = [f for f in self.files if not f.startswith("<")]  # "<DataFrame …>" names no file
        check_output_dir(folder, force, inputs=inputs)
        with atomic_output_dir(folder, force, inputs=inputs, command="fit") as tmp:
            if plots:
                _tell(stage, "figures")
                t = time.perf_counter()
                only = (*BUILDERS, *model_figure_names(self))
                saved, notes = figure_files.write_figures(self, tmp / "figures", formats, only=only)
                self.figure_files = {name: [str(p.relative_to(tmp)) for p in ps] for name, ps in saved.items()}
                self.figure_notes = notes
                self.timings["plots"] = time.perf_counter() - t
            _tell(stage, "writing")
            t = time.perf_counter()
            documents.write_reports(self, tmp, notebook=notebook, final=Path(folder))
            self.timings["write"] = time.perf_counter() - t
        self.out = str(Path(folder))
        return Path(folder)

    def __repr__(self) -> str:
        return terminal.fit_repr(self)

    def _repr_html_(self) -> str:
        return terminal.fit_html(self)


def _read_inputs(
    paths: Any, s: FitSettings, files: Sequence[str] | None, warnings: Sequence[Diagnostic | str], surface: str | None
) -> tuple[Sequences | None, Campaign, list[str], list[Diagnostic | str]]:
    """Read the inputs: bounce sequences (their pairs as drops), or campaign files, or a campaign given."""
    seq = _sequence_input(paths, s)
    inputs: Sequence[str | Path] | Campaign
    if seq is not None:  # the pairs as drops for the standard analyses; the sequence fit after them
        inputs, files, warnings = seq.to_campaign(), sorted(set(seq.source.tolist())), [*warnings, *seq.warnings]
    else:
        inputs = cast("Sequence[str | Path] | Campaign", paths)  # _sequence_input takes every Sequences
    campaign, names, notes = _read(inputs, files, warnings, s.young_modulus, s.ball_density, surface)
    return seq, campaign, names, notes


def _check_options(s: FitSettings) -> None:
    """Check the error model's and the parameters' options together (what each alone cannot)."""
    sigma_abs, sigma_rel = s.fix.get("sigma_abs"), s.fix.get("sigma_rel")
    ErrorSettings(s.error_model, sigma_abs, sigma_rel)
    user_options(s.error_model, sigma_abs, sigma_rel, dict(s.fix), dict(s.bounds))


def _joint_options(s: FitSettings) -> dict[str, Any]:
    """Return the joint fit's error-model, likelihood and adhesion options of the settings (SI)."""
    return {
        "error_model": s.error_model,
        "sigma_abs": s.fix.get("sigma_abs"),
        "sigma_rel": s.fix.get("sigma_rel"),
        "fix": {nm: val for nm, val in s.fix.items() if nm not in ("sigma_abs", "sigma_rel")},
        "bounds": dict(s.bounds),
        "likelihood": s.likelihood,
        "nu": s.nu,
        "screen_outliers": s.screen_outliers,
        "alpha0_model": s.alpha0_model,
        "adhesion_level": s.adhesion_level,
    }


def _check_fitted(result: FitReport) -> None:
    """Add the α0 conflict of the two analyses, if any; raise :class:`NothingFitted` if neither fitted."""
    conflict = alpha0_conflict(result.procedure, result.joint)
    if conflict is not None:
        result.warnings.append(conflict)
    if not result.something_fitted():
        why = "; ".join([*result.procedure.notes[:3], *([result.joint_error] if result.joint_error else [])])
        raise NothingFitted(f"nothing could be fitted from {', '.join(result.files) or 'the data'}: {why}")


def run_fit(
    paths: Sequence[str | Path] | Campaign | Sequences,
    out: str | Path | None = "rebound-report",
    *,
    settings: FitSettings | None = None,
    config: str | Path | Mapping[str, Any] | None = None,
    force: bool = False,
    plots: bool = True,
    formats: str | Sequence[str] = FIGURE_FORMATS,
    progress: Callable[[int], None] | None = None,
    stage: Callable[[str], None] | None = None,
    warnings: Sequence[Diagnostic | str] = (),
    files: Sequence[str] | None = None,
    surface: str | None = None,
    **options: Any,
) -> FitReport:
    """Read, analyse and write a ``rebound fit`` report.

    Parameters
    ----------
    paths
        Campaign CSV files (drops, and optionally critical heights), or a campaign already read.
    out
        Output folder (``None``: compute only, write nothing).
    settings
        The fit's settings (:class:`~reboundfit.settings.FitSettings`); default: the paper's rubber and
        the defaults of every option.
    config
        A fit file (TOML) or its parsed dict, layered over ``settings``.
    force
        Replace an existing non-empty ``out`` that rebound wrote.
    plots, formats
        Write the figures, in these formats (default PNG only; checked before any work).
    progress
        Called with 1 per bootstrap resample done.
    stage
        Called with the name of each stage as it starts (``"reading"``, ``"procedure"``,
        ``"joint fit"``, ``"figures"``, ``"writing"``): long on big campaigns, so a program can show it.
    warnings, files
        The reader's warnings and the names of the inputs, when ``paths`` is a campaign already read.
    surface
        ``"talc"`` or ``"clean"``: the surface of every drop of files without a ``surface`` column (a
        reading option, not a fit setting; see :func:`~reboundfit.campaign.read.read_campaign`).
    **options
        Settings as SI keywords, layered last (they win): every field of
        :class:`~reboundfit.settings.FitSettings` (``young_modulus`` [Pa], ``poisson``, ``k``
        [m^-n s^n], ``procedure_n``, ``bootstrap``, ``seed``, ``error_model``, ``bulk_loss``, ``model``,
        ``fix``, ``bounds``) and ``sigma_abs`` [m] / ``sigma_rel`` [1] to hold σ.

    Raises
    ------
    InputError
        Bad input files or settings (nothing is written).
    NothingFitted
        If neither analysis could estimate anything (nothing is written).
    """
    s = resolve_settings(settings, config, options)
    if plots and out is not None:
        formats = figure_files.figure_formats(formats)
    _check_options(s)  # before reading: a bad option is named before any work
    timings: dict[str, float] = {}
    _tell(stage, "reading")
    t = time.perf_counter()
    seq, campaign, names, notes = _read_inputs(paths, s, files, warnings, surface)
    timings["read"] = time.perf_counter() - t
    if out is not None:
        check_output_dir(out, force, inputs=names)  # refuse before the fit, after the (cheap) input checks
    _tell(stage, "procedure")
    t = time.perf_counter()
    procedure = _procedure(campaign, s.young_modulus, s.poisson, s.k, s.procedure_n, notes)
    timings["procedure"] = time.perf_counter() - t
    _tell(stage, "joint fit")
    t = time.perf_counter()
    opts = _joint_options(s)
    joint, joint_error = _joint(campaign, s.young_modulus, s.poisson, s.k, s.bootstrap, s.seed, progress, opts)
    timings["joint"] = time.perf_counter() - t
    result = FitReport(
        files=names,
        campaign=campaign,
        procedure=procedure,
        joint=joint,
        joint_error=joint_error,
        young_modulus=s.young_modulus,
        poisson=s.poisson,
        k=s.k,
        bootstrap=s.bootstrap,
        seed=s.seed,
        warnings=[w if isinstance(w, Diagnostic) else Diagnostic("input_note", str(w)) for w in notes],
        timings=timings,
        provenance=provenance(_input_rows(campaign, names)),
        config=s.to_config(),
        settings=s,
    )
    _check_fitted(result)
    _opt_in_models(result, s.bulk_loss, s.model)
    if seq is not None:
        _sequence_fits(result, seq, s)
    if out is not None:
        result.write(out, force=force, plots=plots, formats=formats, stage=stage)
    return result


def resolve_settings(
    settings: FitSettings | None, config: str | Path | Mapping[str, Any] | None, options: Mapping[str, Any]
) -> FitSettings:
    """Return the settings of a run: ``settings`` (or the defaults), then the fit file, then the keywords.

    Raises
    ------
    SettingsError
        A setting unknown, of the wrong type or out of its domain, naming where it came from.
    """
    layers: list[Mapping[str, Any]] = [settings.as_layer()] if settings is not None else []
    if isinstance(config, str | Path):
        layers.append(read_settings(config))
    elif config is not None:
        from reboundfit.settings import parse_settings

        layers.append(parse_settings(config, "config"))
    layers.append(keyword_layer(options, "run_fit()"))
    return FitSettings.layered(*layers)


def _read(
    paths: Sequence[str | Path] | Campaign,
    files: Sequence[str] | None,
    warnings: Sequence[Diagnostic | str],
    E: float,
    ball_density: float | None = None,
    surface: str | None = None,
) -> tuple[Campaign, list[str], list[Diagnostic | str]]:
    """Return the campaign (read, or given), the inputs' names, and the reader's and the flags' warnings."""
    notes: list[Diagnostic | str] = list(warnings)
    if isinstance(paths, Campaign):
        campaign, names = paths, list(files or [])
    else:
        read_notes: list[Diagnostic] = []
        campaign = read_campaign(list(paths), warnings=read_notes, ball_density=ball_density, surface=surface)
        names = [str(p) for p in paths]
        notes += read_notes
    notes += [d for d in (young_modulus_diagnostic(E),) if d is not None]
    return campaign, names, notes


def _sequence_input(paths: Any, s: FitSettings) -> Sequences | None:
    """Bounce sequences, when the inputs are sequence or acoustic files (or :class:`Sequences`); else None."""
    from reboundfit.campaign.sequence import Sequences, file_kind, read_sequences

    if isinstance(paths, Sequences):
        return paths
    if isinstance(paths, Campaign) or not paths:
        return None
    items = [paths] if isinstance(paths, str | Path) else list(paths)
    if any(not isinstance(p, str | Path) or str(p) == "-" for p in items):
        return None
    kinds = [file_kind(p) if Path(p).is_file() else None for p in items]
    if all(k is None for k in kinds):
        return None
    if any(k in (None, "phyphox") for k in kinds):
        bad = next(p for p, k in zip(items, kinds, strict=True) if k in (None, "phyphox"))
        why = (
            "a phyphox export names no ball, surface nor release height: read it with "
            "reboundfit.campaign.sequence.read_phyphox and fit the result"
            if file_kind(bad) == "phyphox"
            else "bounce-sequence or acoustic files are fitted on their own, not with drops or critical-height files"
        )
        raise ReboundError(f"{bad}: {why}")
    return read_sequences(items, air_drag=s.air_drag, air_density=s.air_density)


def _sequence_fits(result: FitResult, seq: Sequences, s: FitSettings) -> None:
    """Run the errors-in-variables fit of the sequences and the naive pairs fit beside it; notes as warnings."""
    from reboundfit.fitting.sequence import fit_sequences

    t = time.perf_counter()
    E, nu, dt = s.young_modulus, s.poisson, s.timing_error
    result.sequence = fit_sequences(seq, young_modulus=E, poisson=nu, timing_error=dt)
    result.sequence_naive = fit_sequences(seq, naive=True, young_modulus=E, poisson=nu, timing_error=dt)
    result.timings["sequence"] = time.perf_counter() - t
    for note in result.sequence.notes:
        result.warnings.append(Diagnostic("underdetermined", f"sequence fit: {note}"))
    if not result.sequence.converged:
        result.warnings.append(Diagnostic("fit_failed", "sequence fit: no covariance at the minimum"))


def _opt_in_models(result: FitResult, bulk_loss: str, model: str) -> None:
    """``--bulk-loss viscoelastic`` and ``--model dynamics``, each beside the closed form, timed."""
    if bulk_loss == "viscoelastic":
        t = time.perf_counter()
        result.bulk_loss, result.bulk_loss_error = run_bulk_loss(result)
        result.timings["bulk_loss"] = time.perf_counter() - t
    if model == "dynamics":
        t = time.perf_counter()
        result.dynamics, result.dynamics_error = run_dynamics(result)
        result.timings["dynamics"] = time.perf_counter() - t


def _tell(stage: Callable[[str], None] | None, name: str) -> None:
    if stage is not None:
        stage(name)


def _input_rows(campaign: Campaign, names: Sequence[str]) -> list[tuple[str, int]]:
    """Each input with the number of data rows read from it (drops and critical heights)."""
    counts: Counter[str] = Counter()
    for column in (campaign.drops.source, campaign.critical.source):
        for source, n in Counter(column.tolist()).items():
            counts[str(source)] += n
    return [(name, counts[name]) for name in names]


def _procedure(
    campaign: Campaign, E: float, nu: float, k: float, n_assumed: float | str, notes: list[Diagnostic | str]
) -> ProcedureResult:
    """Analysis A with n assumed, or with ``"auto"`` re-run with its own n from ψ."""
    auto = isinstance(n_assumed, str) and n_assumed.strip().lower() == "auto"
    if isinstance(n_assumed, str) and not auto:
        try:
            n_assumed = float(n_assumed)
        except ValueError:
            raise ReboundError(f"--procedure-n must be a number or 'auto', got {n_assumed!r}") from None
    first = paper_procedure(campaign, young_modulus=E, poisson=nu, k=k, n_assumed=PAPER_N if auto else float(n_assumed))
    if not auto:
        return first
    n_psi = first.n_from_psi.value
    if n_psi is None or not 0 < n_psi < 2:
        notes.append(
            Diagnostic("procedure_note", f"--procedure-n auto: no n from ψ, so the procedure assumes n = {PAPER_N}")
        )
        return first
    notes.append(
        Diagnostic("procedure_note", f"--procedure-n auto: the procedure assumes its own n from ψ, {n_psi:.4g}")
    )
    return paper_procedure(campaign, young_modulus=E, poisson=nu, k=k, n_assumed=n_psi)


def _joint(
    campaign: Campaign,
    E: float,
    nu: float,
    k: float,
    bootstrap: int,
    seed: int,
    progress: Callable[[int], None] | None,
    errs: dict[str, Any] | None = None,
) -> tuple[JointFit | None, str | None]:
    """Run analysis B; ``(fit, None)``, or ``(None, reason)`` when nothing could be fitted."""
    intervals = "bootstrap" if bootstrap > 0 else "profile"
    try:
        fit = fit_joint(
            campaign,
            young_modulus=E,
            poisson=nu,
            k=k,
            intervals=intervals,
            bootstrap=bootstrap,
            seed=seed,
            progress=progress,
            **(errs or {}),
        )
    except ReboundError as exc:
        return None, f"joint fit: {exc}"
    return fit, None
