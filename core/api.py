"""The notebook API: :func:`fit`, :func:`fit_batch`, :func:`predict` and :func:`simulate` (``reboundfit.fit``, ...).

:func:`fit`, :func:`fit_batch`, :func:`predict` and :func:`simulate`, exposed as ``reboundfit.fit`` etc.

Thin wrappers over the jobs the CLI runs (:func:`reboundfit.run.fit.run_fit`,
:func:`reboundfit.fitting.prediction.predict`, the simulation's ``load_scene``/``parse_scene``/
``simulate_scene``) that take DataFrames, paths or plain values and return typed results with
pandas tables.  ``import reboundfit`` does not import this module until one of them is used.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from reboundfit.campaign.read import CsvText, as_sources, is_frame, read_campaign
from reboundfit.campaign.sequence import Sequences, file_kind
from reboundfit.catalog import resolve_indenter
from reboundfit.diagnostics import Diagnostic, InputError
from reboundfit.fitting.prediction import Prediction
from reboundfit.fitting.prediction import predict as _predict
from reboundfit.fitting.result import FitResult
from reboundfit.params import PAPER, ParameterSet, load_parameters_filled
from reboundfit.run.batch import BatchResult, Sample, SampleResult, find_samples, map_samples
from reboundfit.run.fit import FitReport, resolve_settings, run_fit
from reboundfit.settings import FitSettings
from reboundfit.simulation.runner import SimulationResult, simulate_scene
from reboundfit.simulation.scene import Scene, load_scene, parse_scene

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "BatchRun",
    "FitReport",
    "FitResult",
    "Prediction",
    "SimulationRun",
    "fit",
    "fit_batch",
    "predict",
    "simulate",
]


def _as_list(x: Any) -> list[Any]:
    if x is None:
        return []
    if is_frame(x) or isinstance(x, str | Path) or not isinstance(x, Sequence):
        return [x]
    return list(x)


def fit(
    drops: Any,
    critical: Any = None,
    *,
    settings: FitSettings | None = None,
    config: str | Path | Mapping[str, Any] | None = None,
    progress: Callable[[int], None] | None = None,
    **options: Any,
) -> FitReport:
    """Fit a rebound campaign both ways (the paper's procedure and the joint fit), in memory.

    Parameters
    ----------
    drops
        The drops: a DataFrame with the columns of a drops CSV file (e.g. ``indenter, diameter_mm,
        mass_g, surface, drop_height_mm, rebound_height_mm``), a CSV path, or a list of them; or bounce
        sequences: :class:`~reboundfit.campaign.sequence.Sequences` (e.g. from
        :func:`~reboundfit.campaign.sequence.read_phyphox`) or bounce-sequence / acoustic CSV paths
        (``critical`` then None), fitted as ``rebound fit`` fits them (``result.sequence``).
    critical
        Measured critical heights (DataFrame with ``indenter, critical_height_mm``, or a path), or None.
    settings
        A :class:`~reboundfit.settings.FitSettings` (default: the paper's rubber, every option at its
        default).
    config
        A fit file (TOML) or its parsed dict, layered over ``settings``.
    progress
        Called with 1 per bootstrap resample done.
    **options
        Settings as SI keywords, layered last: ``young_modulus`` [Pa], ``poisson``, ``k`` [m^-n s^n]
        (w = ⟨k·w⟩/k), ``procedure_n`` (n of the paper's procedure, 0.55, or ``"auto"``), ``bootstrap``
        (resamples, 0: profile-likelihood intervals), ``seed``, ``error_model`` (``"estimate"`` or
        ``"fixed"``), ``sigma_abs`` [m] and ``sigma_rel`` (hold σ), ``fix`` and ``bounds``
        (``{"n": 0.55}``, ``{"alpha0": (0.4, 0.8)}``), ``bulk_loss`` (``"viscoelastic"``: also fit
        the dissipative constant A to the talc drops) and ``model`` (``"dynamics"``: also refit with
        the time-resolved dynamics). See :class:`~reboundfit.settings.FitSettings`.

    Returns
    -------
    FitReport
        A :class:`~reboundfit.fitting.result.FitResult` (the numbers, ``.params`` for lmfit) with its
        report: ``.parameters`` and ``.indenters`` DataFrames, ``.figures()``, ``.write(folder)``, ``.to_dict()``.

    Raises
    ------
    InputError
        Bad input, naming the DataFrame (or file), the 1-based row and the column; or a bad setting,
        naming it (:class:`~reboundfit.settings.SettingsError`).
    """
    resolved = resolve_settings(settings, config, options)  # a bad option is named before any reading
    if progress is not None and not callable(progress):
        raise InputError(f"fit(): progress must be callable or None, got {type(progress).__name__}")
    if critical is None and _sequences(drops):  # bounce sequences or acoustic impact times: their own reader
        paths = drops if isinstance(drops, Sequences) else [str(x) for x in _as_list(drops)]
        return run_fit(paths, None, settings=resolved, progress=progress)
    sources = as_sources(_as_list(drops), "drops") + as_sources(_as_list(critical), "critical")
    read_notes: list[Diagnostic] = []
    campaign = read_campaign(sources, warnings=read_notes, ball_density=resolved.ball_density)
    notes: list[Diagnostic | str] = list(read_notes)
    names = [s.name if isinstance(s, CsvText) else str(s) for s in sources]
    return run_fit(campaign, None, settings=resolved, progress=progress, warnings=notes, files=names)


@dataclass(frozen=True)
class BatchRun:
    """The result of :func:`fit_batch`: one fit per sample, in the order given, and their summary table."""

    batch: BatchResult

    @property
    def samples(self) -> list[SampleResult]:
        """One result per sample (``.result`` its :class:`FitReport`, or ``.error``), in the order given."""
        return self.batch.samples

    @property
    def results(self) -> dict[str, FitReport | None]:
        """Each sample's fit by name (``None`` for a sample that failed)."""
        return {s.sample.name: s.result for s in self.batch.samples}

    @property
    def failed(self) -> list[SampleResult]:
        """The samples that failed, each with its ``.error``."""
        return self.batch.failed

    @property
    def summary(self) -> pd.DataFrame:
        """The rows of a batch's ``summary.csv``, indexed by sample (SI; NaN where not estimated)."""
        import pandas as pd

        from reboundfit.report.batch_summary import SUMMARY_COLUMNS

        return pd.DataFrame.from_records(self.batch.summary, columns=list(SUMMARY_COLUMNS)).set_index("sample")

    def __repr__(self) -> str:
        ok = len(self.samples) - len(self.failed)
        lines = [f"BatchRun: {ok} of {len(self.samples)} samples fitted"]
        lines += [f"  {s.sample.name}: {s.error}" for s in self.failed]
        return "\n".join(lines)


def _batch_samples(samples: Any) -> list[Sample]:
    """Return the samples of folder paths, DataFrames of drops, or (drops, critical) pairs; a mapping names them."""
    items = list(samples.items()) if isinstance(samples, Mapping) else [(None, x) for x in _as_list(samples)]
    out: list[Sample] = []
    for i, (name, item) in enumerate(items):
        if isinstance(item, str | Path):
            sample = find_samples([item])[0]
            out.append(sample if name is None else Sample(str(name), sample.folder, sample.files, sample.config))
            continue
        label = f"sample {i + 1}" if name is None else str(name)
        drops, critical = (item, None) if is_frame(item) or not isinstance(item, tuple | list) else (*item, None)[:2]
        if len(item if isinstance(item, tuple | list) else ()) > 2:
            raise InputError(f"fit_batch(): {label}: expected (drops, critical), got {len(item)} items")
        sources = as_sources(_as_list(drops), f"{label}: drops") + as_sources(_as_list(critical), f"{label}: critical")
        out.append(Sample(label, Path(f"<{label}>"), [Path(s) if isinstance(s, str) else s for s in sources], None))
    names = [s.name for s in out]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"fit_batch(): two samples named {twice[0]!r}: name them with a dict")
    if not out:
        raise InputError("fit_batch(): no sample given")
    return out


def fit_batch(
    samples: Any,
    executor: Executor | None = None,
    *,
    settings: FitSettings | None = None,
    config: str | Path | Mapping[str, Any] | None = None,
    progress: Callable[[int, int, SampleResult], None] | None = None,
    **options: Any,
) -> BatchRun:
    """Fit several samples, each on its own, on any executor; in memory, like :func:`fit`.

    Parameters
    ----------
    samples
        Sample folders (as ``rebound fit A/ B/``: their CSV files and ``fit.toml``), DataFrames of drops,
        or ``(drops, critical)`` pairs; a list (named after the folder, or ``sample 1``, ``sample 2``, …)
        or a dict name → sample.
    executor
        Any :class:`concurrent.futures.Executor`: a ``ProcessPoolExecutor``, or a cluster's, e.g.
        ``dask.distributed.Client(...).get_executor()``; ``None``: one after another in this process.
        One task per sample (:func:`reboundfit.run.batch.fit_sample`); the results do not depend on it.
    settings, config, **options
        The settings of every sample, as for :func:`fit`; a folder's ``fit.toml`` is layered over them.
    progress
        Called as ``progress(done, total, sample_result)`` as each sample finishes.

    Returns
    -------
    BatchRun
        ``.summary`` (a DataFrame, one row per sample), ``.results`` (name → :class:`FitReport`),
        ``.failed`` (each with its error: a failing sample does not stop the others).

    Raises
    ------
    InputError
        A bad sample argument or setting (before any fit).
    """
    resolved = resolve_settings(settings, config, options)
    if executor is not None and not isinstance(executor, Executor):
        raise InputError(f"fit_batch(): executor must be a concurrent.futures.Executor, got {type(executor).__name__}")
    items = _batch_samples(samples)
    slots: list[SampleResult | None] = [None] * len(items)

    def done(i: int, outcome: Any) -> None:
        slots[i] = outcome.result
        if progress is not None:
            progress(sum(r is not None for r in slots), len(items), outcome.result)

    map_samples(items, resolved, executor, done)
    return BatchRun(BatchResult(None, [r for r in slots if r is not None]))


def _sequences(drops: Any) -> bool:
    """Whether ``drops`` is :class:`Sequences` or bounce-sequence / acoustic CSV paths (by their header)."""
    if isinstance(drops, Sequences):
        return True
    items = _as_list(drops)
    return bool(items) and all(
        isinstance(x, str | Path) and Path(x).is_file() and file_kind(x) in ("sequence", "acoustic") for x in items
    )


def _parameters(params: Any) -> ParameterSet:
    if params is None:
        return PAPER
    if isinstance(params, ParameterSet):
        return params
    if isinstance(params, FitResult):
        p = params.joint_parameter_set()
        if p is None:
            raise InputError("the fit has no joint-fit value for all of alpha0, n and kw: it cannot predict")
        return p
    if isinstance(params, str | Path):
        # A fit's report.json that left α0, n or ⟨k·w⟩ null is refused (nothing filled in silently).
        return load_parameters_filled(
            params, how="pass a ParameterSet, e.g. reboundfit.params.PAPER.with_(alpha0=..., n=..., kw=...)"
        )[0]
    raise InputError(f"params: expected a FitResult, a parameter file path or None, got {type(params).__name__}")


def predict(
    ball: int | None = None,
    projectile: int | None = None,
    diameter_mm: float | None = None,
    mass_g: float | None = None,
    params: Any = None,
    heights_mm: Sequence[float] | None = None,
) -> Prediction:
    """Critical height (Eq 17) and rebound curve (Eq 22) of one indenter.

    Parameters
    ----------
    ball, projectile
        A Table I indenter by number, or
    diameter_mm, mass_g
        a custom one (diameter of curvature [mm], mass [g]).
    params
        The rubber: a :class:`FitResult` (its joint fit), a ``report.json`` or parameter-set path,
        a :class:`~reboundfit.params.ParameterSet`, or None for the paper's.
    heights_mm
        Drop heights [mm] (default: a grid from 0.5·h_c to 30·h_c).

    Returns
    -------
    Prediction
        ``.critical_height`` [m] and ``.table`` (a DataFrame of h, h' and stuck).
    """
    indenter = resolve_indenter(ball, projectile, diameter_mm, mass_g)
    from reboundfit.fitting.prediction import heights_from_mm

    heights = heights_from_mm(heights_mm)
    return _predict(indenter, _parameters(params), heights, alpha0_rate=_alpha0_rate(params))


def _alpha0_rate(params: Any) -> tuple[float, float] | None:
    """(m, v_ref) of a fit with the power-law α0(v) (``alpha0_model="power"``), else None."""
    joint = params.joint if isinstance(params, FitResult) else None
    if joint is None or "m" not in joint.parameters:
        return None
    m, v_ref = joint.parameters["m"].value, joint.parameters["v_ref"].value
    return None if m is None or v_ref is None else (float(m), float(v_ref))


@dataclass(frozen=True)
class SimulationRun:
    """The result of :func:`simulate`: the simulation's own result and its tables as DataFrames."""

    result: SimulationResult

    @property
    def scene(self) -> Scene:
        """The validated scene."""
        return self.result.scene

    @property
    def drops(self) -> pd.DataFrame:
        """Every simulated drop, one row each (SI columns).

        ``drop_height_m`` and ``rebound_height_m`` are the heights as measured (with the scene's
        noise), the same numbers ``simulate --out`` writes to drops.csv, so ``fit(run.drops)`` fits
        what a lab would have recorded; the noise-free heights are ``true_drop_height_m`` and
        ``true_rebound_height_m``.
        """
        import pandas as pd

        frame = pd.DataFrame.from_records(self.result.drops.to_records())
        true = {"drop_height_m": "true_drop_height_m", "rebound_height_m": "true_rebound_height_m"}
        measured = {"measured_drop_height_m": "drop_height_m", "measured_rebound_height_m": "rebound_height_m"}
        return frame.rename(columns=true).rename(columns=measured)

    @property
    def critical(self) -> pd.DataFrame | None:
        """The critical heights the scene asked for, or None."""
        import pandas as pd

        c = self.result.critical
        return None if c is None else pd.DataFrame.from_records(c.to_records())

    def to_dict(self) -> dict[str, Any]:
        """Return the ``rebound simulate --json`` object."""
        return self.result.to_dict()

    def __repr__(self) -> str:
        from reboundfit.report.terminal import simulation_lines

        return "\n".join(simulation_lines(self))

    def _repr_html_(self) -> str:
        import html

        from reboundfit.report.terminal import simulation_lines

        return "<pre>" + html.escape("\n".join(simulation_lines(self))) + "</pre>"


def _scene(scene: Any) -> Scene:
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, Mapping):
        return parse_scene(scene, "<scene dict>")
    if isinstance(scene, Path):
        return load_scene(scene)
    if isinstance(scene, str):
        if "\n" not in scene and ("=" not in scene or scene.endswith(".toml") or Path(scene).exists()):
            return load_scene(scene)
        import tomllib

        try:
            data = tomllib.loads(scene)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"malformed TOML ({exc})", file="<scene text>") from None
        return parse_scene(data, "<scene text>")
    raise InputError(f"scene: expected a path, TOML text or a dict, got {type(scene).__name__}")


def simulate(scene: Any, *, workers: int = 1) -> SimulationRun:
    """Simulate a scene (a TOML file path, TOML text, or the parsed dict); see ``rebound simulate``.

    Returns
    -------
    SimulationRun
        ``.drops`` (and ``.critical``) as DataFrames, ``.result`` the simulation's own result.
    """
    return SimulationRun(simulate_scene(_scene(scene), workers=workers))
