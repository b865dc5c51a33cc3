"""``rebound fit A/ B/ C/ --out cmp``: one fit per sample folder, and a summary that compares them.

A sample is a folder: its ``*.csv`` files (drops, and optionally critical heights; not searched
below the folder) and an optional ``fit.toml`` (the grammar of :mod:`reboundfit.settings`, the same as
``rebound fit --config``) whose keys override, for that sample, the settings given to
:func:`run_batch`.  The output folder holds

* ``<sample>/``: the normal report folder of each sample that could be fitted (the same writer as
  ``rebound fit``, with its own manifest);
* ``summary.csv``, ``summary.md`` and ``summary.html`` (self-contained, the comparison figure inlined:
  :func:`reboundfit.report.html.render_summary_html`): one row per sample (:mod:`reboundfit.report.batch_summary`),
  a failed sample with its error;
* ``comparison.<fmt>``: α0, n and ⟨k·w⟩ per sample with error bars (if any sample was fitted).

A sample that fails (unreadable CSV, nothing fitted, a bad ``fit.toml``) does not stop the others;
if every sample fails, nothing is written and the errors are raised together.
The whole folder is built in a temporary folder and moved into place at the end
(:func:`reboundfit.outputs.atomic_output_dir`): all of it, or nothing.

Samples run on any :class:`concurrent.futures.Executor` (``executor=None``: one after another in this
process): one picklable task per sample, :func:`fit_sample`, which fits the sample and, for a batch
folder, writes its report into a private temporary folder of its own and returns the files as bytes.
Only this (the parent) process writes into the batch's temporary folder, so the workers need no shared
file system (a cluster's do not) and an interrupted run leaves nothing behind; results are gathered in
the order the samples were given, whatever order they finish in, and a sample's result does not depend
on which worker fitted it (its seed is its settings' seed).  :func:`process_pool` is the pool of the
CLI's ``--jobs``.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from reboundfit.diagnostics import Diagnostic, InputError, ReboundError
from reboundfit.outputs import atomic_output_dir, check_output_dir, sigint_held
from reboundfit.settings import SAMPLE_CONFIG_NAME, FitSettings, read_settings

if TYPE_CHECKING:  # the fit stack is imported where it is used: --jobs's parent starts its workers first
    import reboundfit.run.fit  # named in full: the documentation resolves it as written
    from reboundfit.campaign.read import CsvText, FrameSource

#: Names in the batch folder that a sample may not take.
RESERVED = frozenset({"summary.csv", "summary.md", "summary.html", *(f"comparison.{f}" for f in ("png", "svg", "pdf"))})

#: What a worker of a batch imports as it starts (:func:`process_pool`'s ``preload``), before its first sample;
#: and, if it draws, :data:`FIGURE_MODULES`.
FIT_MODULES = ("reboundfit.run.fit", "scipy.optimize", "pandas")
FIGURE_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg")


@dataclass
class Sample:
    """One sample: its name (the folder's), CSV files (or CSV text of DataFrames) and config file (or ``None``)."""

    name: str
    folder: Path
    files: list[Path | FrameSource | CsvText]
    config: Path | None


@dataclass
class SampleResult:
    """The outcome of one sample: its fit, or the error that stopped it."""

    sample: Sample
    result: reboundfit.run.fit.FitReport | None
    error: str | None
    summary: dict[str, Any]

    @property
    def ok(self) -> bool:
        """True if the sample was fitted and its report written."""
        return self.error is None


@dataclass
class BatchResult:
    """Everything a batch wrote: the output folder and one :class:`SampleResult` per sample, in order."""

    out: Path | None
    samples: list[SampleResult]
    files: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[SampleResult]:
        """The samples that failed."""
        return [s for s in self.samples if not s.ok]

    @property
    def summary(self) -> list[dict[str, Any]]:
        """The rows of ``summary.csv`` (SI, ``None`` where not estimated)."""
        return [s.summary for s in self.samples]


def find_samples(folders: Sequence[str | Path]) -> list[Sample]:
    """Return the samples of the folders given (each folder one sample, named after it).

    Raises
    ------
    InputError
        A path that is not a folder, two samples with the same name, or a name the batch folder uses.
    """
    samples: list[Sample] = []
    seen: dict[str, Path] = {}
    for f in folders:
        folder = Path(f)
        if not folder.is_dir():
            raise InputError("not a folder (a batch takes sample folders only)", file=str(f))
        name = folder.resolve().name or str(folder)
        if name in RESERVED:
            raise InputError(f"a sample folder may not be named '{name}' (the batch writes that file)", file=str(f))
        if name in seen:
            raise InputError(f"two samples named '{name}' ({seen[name]} and {f}): rename one folder", file=str(f))
        seen[name] = folder
        csv_files = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".csv" and p.is_file())
        files: list[Path | FrameSource | CsvText] = list(csv_files)
        config = folder / SAMPLE_CONFIG_NAME
        samples.append(Sample(name, folder, files, config if config.is_file() else None))
    if not samples:
        raise InputError("no sample folder given")
    return samples


def run_batch(
    folders: Sequence[str | Path],
    out: str | Path,
    *,
    force: bool = False,
    progress: Callable[[int, int, SampleResult], None] | None = None,
    plots: bool = True,
    formats: str | Sequence[str] | None = None,
    settings: FitSettings | None = None,
    executor: Executor | None = None,
) -> BatchResult:
    """Fit every sample folder and write the reports, the summary and the comparison figure into ``out``.

    Parameters
    ----------
    folders
        Sample folders (see the module docstring).
    out
        The batch output folder (written whole at the end, or not at all).
    force
        Replace an earlier rebound output in ``out``.
    progress
        Called as ``progress(done, total, sample_result)`` after each sample.
    plots, formats
        Draw each sample's figures and the comparison figure, in these formats (``None``:
        :data:`reboundfit.run.fit.FIGURE_FORMATS`, the figures' defaults).
    settings
        The settings of every sample (:class:`~reboundfit.settings.FitSettings`; default: the defaults);
        a sample's ``fit.toml`` is layered over them.
    executor
        Where the samples are fitted (any :class:`concurrent.futures.Executor`, e.g. :func:`process_pool`),
        the largest sample first; ``None``: one after another in this process.  The results do not depend
        on it.  The summary and the comparison figure are drawn here, after the last sample (``progress``
        is called before: the caller may shut its pool down then, so that the workers exit meanwhile).

    Returns
    -------
    BatchResult
        One result per sample, in the order given; ``failed`` lists those that failed.

    Raises
    ------
    InputError
        Bad folder arguments, or no sample could be fitted (nothing is written).
    OutputRefused
        ``out`` cannot be written (checked before any fit).
    """
    from reboundfit.report.batch_summary import render_summary_md, write_summary_csv
    from reboundfit.report.figures import DEFAULT_FORMATS, figure_formats
    from reboundfit.report.html import SUMMARY_HTML, render_summary_html

    formats = figure_formats(DEFAULT_FORMATS if formats is None else formats) if plots else ()  # refused before work
    samples = find_samples(folders)
    # The files read (a DataFrame's CSV text is no file an output could overwrite).
    inputs = [p for s in samples for p in (*s.files, *([s.config] if s.config else [])) if isinstance(p, Path)]
    check_output_dir(out, force, inputs=inputs)  # refuse before fitting anything
    slots: list[SampleResult | None] = [None] * len(samples)
    with atomic_output_dir(out, force, inputs=inputs, command="fit") as tmp:

        def done(i: int, outcome: SampleOutcome) -> None:
            slots[i] = res = _place(outcome, tmp)
            if progress is not None:
                progress(sum(r is not None for r in slots), len(samples), res)

        map_samples(samples, settings or FitSettings(), executor, done, plots=plots, formats=formats, write=True)
        results = [r for r in slots if r is not None]
        if not any(r.ok for r in results):  # nothing to compare: write nothing, like any bad input
            raise InputError("no sample could be fitted: " + "; ".join(f"{r.sample.name}: {r.error}" for r in results))
        rows = [r.summary for r in results]
        write_summary_csv(rows, tmp / "summary.csv")
        figure = _comparison(rows, tmp, formats) if plots else []
        png = next((f for f in figure if f.endswith(".png")), figure[0] if figure else None)
        (tmp / "summary.md").write_text(render_summary_md(rows, png), encoding="utf-8")
        page = render_summary_html(rows, None if png is None else tmp / png)
        (tmp / SUMMARY_HTML).write_text(page, encoding="utf-8")
        written = sorted(str(p.relative_to(tmp).as_posix()) for p in tmp.rglob("*") if p.is_file())
    return BatchResult(Path(out), results, [w for w in written if not w.endswith(".rebound-tmp")])


def sample_settings(sample: Sample, settings: FitSettings) -> FitSettings:
    """Return the settings of one sample: the batch's, with the sample's ``fit.toml`` (if any) layered over them.

    Raises
    ------
    SettingsError
        A bad ``fit.toml`` (naming the file and the key).
    """
    if sample.config is None:
        return settings
    return FitSettings.layered(settings.as_layer(), read_settings(sample.config))


@dataclass
class SampleOutcome:
    """What :func:`fit_sample` sends back: the sample's result and its report folder's files (path → bytes)."""

    result: SampleResult
    files: dict[str, bytes] = field(default_factory=dict)


#: The private temporary folder a worker is writing (removed if the worker is stopped: :func:`_worker_init`).
_WRITING: list[Path] = []


def fit_sample(
    sample: Sample, settings: FitSettings, plots: bool = False, formats: Sequence[str] = (), write: bool = False
) -> SampleOutcome:
    """Fit one sample, in any process: the task each worker of a batch runs (top level, so it pickles).

    Parameters
    ----------
    sample
        The sample (CSV paths, or the CSV text of DataFrames); its ``fit.toml`` is layered over ``settings``.
    settings
        The batch's settings.  The seed is theirs, so the result does not depend on the worker.
    plots, formats
        Draw the figures, in these formats (only with ``write``).
    write
        Write the report into a private temporary folder and return its files (relative POSIX path →
        bytes); the folder is removed before returning.

    Returns
    -------
    SampleOutcome
        The result; a :class:`~reboundfit.diagnostics.ReboundError` becomes the sample's error.
    """
    from reboundfit.campaign.read import CsvText, FrameSource, read_campaign
    from reboundfit.report.batch_summary import summary_row
    from reboundfit.run.fit import run_fit

    try:
        if not sample.files:
            raise InputError("no CSV files in the sample folder", file=str(sample.folder))
        settings = sample_settings(sample, settings)
        if any(isinstance(f, FrameSource | CsvText) for f in sample.files):  # DataFrames: read as reboundfit.fit does
            read_notes: list[Diagnostic] = []
            campaign = read_campaign(list(sample.files), warnings=read_notes, ball_density=settings.ball_density)
            notes: list[Diagnostic | str] = list(read_notes)
            names = [f.name if isinstance(f, FrameSource | CsvText) else str(f) for f in sample.files]
            result = run_fit(campaign, None, settings=settings, warnings=notes, files=names)
        else:
            result = run_fit([str(f) for f in sample.files], None, settings=settings, plots=plots, formats=formats)
        files = _written(result, sample.name, plots, formats) if write else {}
    except ReboundError as exc:
        error = " ".join(str(exc).split())
        return SampleOutcome(SampleResult(sample, None, error, summary_row(sample.name, None, error)))
    return SampleOutcome(SampleResult(sample, result, None, summary_row(sample.name, result)), files)


def _written(result: reboundfit.run.fit.FitReport, name: str, plots: bool, formats: Sequence[str]) -> dict[str, bytes]:
    """Write ``result``'s report into a private temporary folder; its files as bytes (the folder removed)."""
    private = Path(tempfile.mkdtemp(prefix="rebound-sample-"))
    _WRITING.append(private)
    try:
        folder = result.write(private / name, plots=plots, formats=formats)
        return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
    finally:
        shutil.rmtree(private, ignore_errors=True)
        _WRITING.remove(private)


def _place(outcome: SampleOutcome, tmp: Path) -> SampleResult:
    """Write a sample's report files into the batch's temporary folder ``tmp/<name>``."""
    for rel, data in outcome.files.items():
        target = tmp / outcome.result.sample.name / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return outcome.result


def map_samples(
    samples: Sequence[Sample],
    settings: FitSettings,
    executor: Executor | None,
    done: Callable[[int, SampleOutcome], None],
    **task: Any,
) -> None:
    """Run :func:`fit_sample` on each sample, calling ``done(index, outcome)`` as each finishes.

    ``executor=None`` runs them here, in order; otherwise one task per sample is submitted at once, the
    largest sample (the bytes of its CSV files) first, so that the last to finish is a short one.  An
    exception (Ctrl-C included) cancels the tasks not started and is raised; nothing waits for the others.
    The wait wakes every 0.2 s: a signal can land on one of the executor's threads, and the main thread
    runs the Python handler (Ctrl-C) only once it is awake.
    """
    if executor is None:
        for i, sample in enumerate(samples):
            done(i, fit_sample(sample, settings, **task))
        return
    from concurrent.futures import FIRST_COMPLETED, wait

    futures: dict[Future[SampleOutcome], int] = {}
    try:
        with sigint_held():  # what the executor starts now (threads, workers) inherits SIGINT blocked
            for i in sorted(range(len(samples)), key=lambda i: -_size(samples[i])):
                futures[executor.submit(fit_sample, samples[i], settings, **task)] = i
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=futures.__getitem__):
                done(futures[fut], fut.result())
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def _size(sample: Sample) -> int:
    """Return the bytes of a sample's CSV files (0 for the CSV text of a DataFrame: its order is kept)."""
    return sum(f.stat().st_size for f in sample.files if isinstance(f, Path))


def usable_cores() -> int:
    """Return the cores this process may run on (``sched_getaffinity`` where there is one, else ``cpu_count``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def process_pool(jobs: int, style: str | Path | None = None, preload: Sequence[str] = ()) -> Executor:
    """Return a pool of ``jobs`` worker processes, started by ``spawn`` (the pool of ``--jobs``), starting now.

    ``style``: a matplotlib style file each worker applies before it draws (the CLI's ``--style``; a
    spawned worker does not inherit the parent's rcParams).  ``preload``: modules each worker imports
    as it starts (e.g. :data:`FIT_MODULES`), while the parent is still reading and checking its inputs.

    ``spawn``, not ``fork``: a forked child inherits the parent's threads' locks (the executor's own
    thread, BLAS, matplotlib) in whatever state they were, which can deadlock; a spawned worker is a
    fresh interpreter (its imports cost about a second, once per worker).  The workers are started
    here (one no-op task each: the executor starts a worker for each task submitted while none is
    idle), not on the first real task, so their imports overlap the caller's own work.  Workers ignore
    SIGINT (a terminal's Ctrl-C reaches the whole process group: the parent alone decides, and stops
    them) and, on SIGTERM or SIGHUP, remove the report they were writing and exit.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(
        jobs,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_worker_init,
        initargs=(None if style is None else str(style), tuple(preload)),
    )
    with sigint_held():  # the workers and the executor's thread inherit SIGINT blocked
        for _ in range(jobs):
            pool.submit(os.getpid)
    return pool


def _worker_init(style: str | None = None, preload: Sequence[str] = ()) -> None:
    """Set up a worker of :func:`process_pool`: SIGINT ignored, SIGTERM/SIGHUP clean up and exit, imports done."""
    import importlib

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked at the start (sigint_held)
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _worker_stop)
    if style is not None:
        import matplotlib.style

        matplotlib.style.use(style)
    for module in preload:
        importlib.import_module(module)


def _worker_stop(signum: int, _frame: Any) -> None:
    for folder in list(_WRITING):
        shutil.rmtree(folder, ignore_errors=True)
    os._exit(128 + signum)


def _comparison(rows: list[dict[str, Any]], tmp: Path, formats: Sequence[str]) -> list[str]:
    """Draw and save the comparison figure; its file names (none if no sample has a value)."""
    from reboundfit.report.batch_summary import comparison_figure
    from reboundfit.report.figures.context import save_figure

    fig = comparison_figure(rows)
    if fig is None:
        return []
    return [p.name for p in save_figure(fig, tmp / "comparison", formats)]


@dataclass
class SeriesRun:
    """What ``rebound fit DIR… --temperature-series`` wrote: report.json's dict, the warnings, the figures."""

    out: Path | None
    report: dict[str, Any]
    warnings: list[Any]
    figures: list[str]


def series_inputs(samples: list[Sample], settings: FitSettings) -> list[tuple[float, Any, str]]:
    """Return ``(T [K], campaign, sample name)`` of each sample (:func:`sample_series`).

    T is from the sample's fit.toml ``[conditions] temperature_c`` or its files' ``temperature_c`` column; a
    column of several temperatures splits the sample into one campaign per temperature.

    Raises
    ------
    InputError
        A sample without a temperature or without CSV files (naming its folder), or as :func:`sample_series`.
    """
    from reboundfit.campaign.read import read_campaign

    out = []
    for sample in samples:
        s = sample_settings(sample, settings)
        if not sample.files:
            raise InputError("no CSV files in the sample folder", file=str(sample.folder))
        c = read_campaign(list(sample.files), warnings=[], ball_density=s.ball_density)
        out += sample_series(sample, s, c)
    return out


def sample_series(sample: Sample, s: FitSettings, campaign: Any) -> list[tuple[float, Any, str]]:
    """Return the ``(T [K], campaign, name)`` of one sample: one, or one per value of its ``temperature_c`` column.

    Raises
    ------
    InputError
        No temperature (neither column nor ``[conditions] temperature_c``); a column value that differs from
        ``[conditions] temperature_c`` (naming both); a column of several temperatures with a file of the sample
        that has none (naming it); or a bad cell (:func:`~reboundfit.campaign.read.read_temperatures`).
    """
    import numpy as np

    from reboundfit.campaign.read import TEMPERATURE_COLUMN, CsvText, FrameSource, read_temperatures
    from reboundfit.equations.viscoelastic import ZERO_CELSIUS, celsius_to_kelvin

    cols = read_temperatures(sample.files)
    t_c = s.conditions.get("temperature_c")
    t_k = None if t_c is None else float(celsius_to_kelvin(t_c))
    where = str(sample.config or sample.folder / SAMPLE_CONFIG_NAME)
    if not cols:
        if t_k is None:
            msg = "a temperature series needs [conditions] temperature_c in each sample"
            raise InputError(f"{msg} (or a {TEMPERATURE_COLUMN} column in its files)", file=where)
        return [(t_k, campaign, sample.name)]
    for f in cols:
        if t_k is None:
            break
        bad = np.flatnonzero(np.abs(f.temperature - t_k) > 1e-6)
        if bad.size:
            i, given = int(bad[0]), t_k - ZERO_CELSIUS
            raise InputError(
                f"{f.temperature[i] - ZERO_CELSIUS:g} °C disagrees with [conditions] temperature_c = {given:g} °C "
                f"({where}): give the temperature in one place", file=f.path, row=int(f.row[i]), column=f.header,
            )  # fmt: skip
    temps = np.unique(np.concatenate([f.temperature for f in cols]))
    if len(temps) == 1:
        return [(float(temps[0]), campaign, sample.name)]
    named = {f.path for f in cols}
    missing = [p for p in sample.files if (p.name if isinstance(p, CsvText | FrameSource) else str(p)) not in named]
    if missing:
        raise InputError(
            f"has no {TEMPERATURE_COLUMN} column, but {cols[0].path} holds {len(temps)} temperatures: give every "
            "file of the sample the column (or one sample folder per temperature)",
            file=missing[0].name if isinstance(missing[0], CsvText | FrameSource) else str(missing[0]),
        )
    return [(float(t), _at_temperature(campaign, cols, float(t)), f"{sample.name} @ {t - ZERO_CELSIUS:g} °C")
            for t in temps]  # fmt: skip


def _at_temperature(campaign: Any, cols: list[Any], t: float) -> Any:
    """Return the part of ``campaign`` whose rows hold temperature ``t`` [K] (drops, critical heights, unread)."""
    import numpy as np

    from reboundfit.campaign.data import Campaign, CriticalHeights, Unread

    at = {(f.path, int(r)): float(x) for f in cols for r, x in zip(f.row, f.temperature, strict=True)}

    def rows(source: Any, row: Any) -> Any:
        return np.array([at.get((str(p), int(r))) == t for p, r in zip(source, row, strict=True)], dtype=bool)

    d, cr, u = campaign.drops, campaign.critical, campaign.unread
    md, mc, mu = rows(d.source, d.row), rows(cr.source, cr.row), rows(u.source, u.row)
    drops = d.select(md)
    critical = CriticalHeights(cr.indenter[mc], cr.critical_height[mc], cr.row[mc], cr.source[mc])
    unread = Unread(u.indenter[mu], u.surface[mu], u.drop_height[mu], u.status[mu], u.row[mu], u.source[mu])
    used = set(drops.indenter) | set(critical.indenter)
    return Campaign(drops, critical, {k: v for k, v in campaign.indenters.items() if k in used}, unread)


def run_temperature_series(
    folders: Sequence[str | Path],
    out: str | Path | None,
    *,
    force: bool = False,
    plots: bool = True,
    formats: str | Sequence[str] | None = None,
    settings: FitSettings | None = None,
) -> SeriesRun:
    """Fit sample folders at several temperatures through the WLF shift; write report.json, report.md, figures.

    Parameters
    ----------
    folders
        One sample folder per temperature (``[conditions] temperature_c`` [°C] in its fit.toml).
    out, force
        The output folder (written whole or not at all; None: nothing written) and whether to replace
        an earlier one.
    plots, formats
        Draw the figures (⟨k·w⟩ and h_c against T, the master curve), in these formats (``None``: the
        figures' defaults).
    settings
        E, ν, k and the series' keys (``wlf_c1``, ``wlf_c2`` [K], ``wlf_tg_c`` [°C], ``t_ref_c`` [°C]).
    """
    from reboundfit.equations.viscoelastic import celsius_to_kelvin
    from reboundfit.fitting.temperature import fit_temperature_series
    from reboundfit.outputs import json_safe
    from reboundfit.provenance import provenance
    from reboundfit.report.figures import DEFAULT_FORMATS, figure_formats
    from reboundfit.report.markdown import render_series_md

    s = settings or FitSettings()
    formats = figure_formats(DEFAULT_FORMATS if formats is None else formats) if plots else ()
    samples = find_samples(folders)
    inputs = [p for smp in samples for p in (*smp.files, *([smp.config] if smp.config else [])) if isinstance(p, Path)]
    if out is not None:
        check_output_dir(out, force, inputs=inputs)
    data = series_inputs(samples, s)
    kelvin = {k: None if x is None else float(celsius_to_kelvin(x)) for k, x in (("t", s.t_ref_c), ("g", s.wlf_tg_c))}
    fit = fit_temperature_series(
        [(t, c) for t, c, _ in data], young_modulus=s.young_modulus, poisson=s.poisson, k=s.k,
        t_ref=kelvin["t"], c1=s.wlf_c1, c2=s.wlf_c2, t_g=kelvin["g"],
    )  # fmt: skip
    series = fit.to_dict() | {"samples": {name: t - 273.15 for t, _, name in data}}
    rows: Counter[str] = Counter()
    for _, c, _ in data:
        rows.update(str(x) for x in (*c.drops.source.tolist(), *c.critical.source.tolist()))
    series["provenance"] = provenance([(str(p), rows[str(p)]) for p in inputs])
    rep = json_safe({"temperature_series": series, "warnings": series["warnings"]})
    if out is None:  # --json without --out: nothing is written
        return SeriesRun(None, rep, list(fit.log), [])
    with atomic_output_dir(out, force, inputs=inputs, command="fit") as tmp:
        figures = _series_figures(series, [(t, c) for t, c, _ in data], tmp, formats) if plots else []
        (tmp / "report.json").write_text(json.dumps(rep, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
        (tmp / "report.md").write_text(render_series_md(series, figures), encoding="utf-8")
    return SeriesRun(Path(out), rep, list(fit.log), figures)


def _series_figures(series: dict[str, Any], data: list[tuple[float, Any]], tmp: Path, formats: Sequence[str]):
    """Draw and save the series' figures into ``tmp/figures``; their paths relative to ``tmp``."""
    from reboundfit.report.batch_summary import series_figures
    from reboundfit.report.figures.context import save_figure

    (tmp / "figures").mkdir()
    names = []
    for name, fig in series_figures(series, data).items():
        names += [f"figures/{p.name}" for p in save_figure(fig, tmp / "figures" / name, formats)]
    return names
