"""Campaign generation for ``rebound simulate``: drops, bounces, noise, critical heights, CSV.

Two fidelities:

``energy-balance``
    The paper's closed form, vectorised over all drops (:mod:`reboundfit.simulation.closed_form`).
``dynamics``
    :mod:`reboundfit.simulation.dynamics`: with ``method = "auto"`` each bounce of all the
    releases is simulated together (exact phases + one vectorised integration); with a solve_ivp
    method drop by drop, on two processes for sweeps.  Critical heights by bisection in log h.

The campaign CSVs have exactly the columns ``rebound fit`` reads; the measured
values (with the scene's noise) go into them, the noise-free ones into ``--json``.

Measurement noise of a simulated campaign: recorded rebound heights and measured critical heights.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from reboundfit.diagnostics import DomainError, InputError
from reboundfit.simulation import dynamics
from reboundfit.simulation.effects import rayleigh_speed, terminal_speed_squared
from reboundfit.simulation.result import CriticalTable, DropTable, SimulationResult, assemble_table
from reboundfit.simulation.scene import Run, Scene

__all__ = ["CriticalTable", "DropTable", "SimulationResult", "drop_model", "simulate_scene"]


def add_noise(scene: Scene, t: DropTable, rng: np.random.Generator | None) -> None:
    """Measured heights: truncated normal on h' within (0, recorded drop height), rounded to the resolution.

    ``rng`` may be ``None`` only for a scene without ``rebound_abs`` and ``rebound_rel`` (see :func:`draws_noise`).
    """
    noise = scene.noise
    if not (noise.rebound_abs or noise.rebound_rel or noise.resolution):
        return
    for bounce in range(1, int(t.bounce.max()) + 1):
        rows = np.flatnonzero(t.bounce == bounce)
        if bounce > 1:
            # The next drop starts from the previous apex, recorded with the same noise.
            t.measured_drop_height[rows] = t.measured_rebound_height[rows - 1]
        upper = t.measured_drop_height[rows]
        mean = t.rebound_height[rows]
        live = ~t.stuck[rows]
        y = mean.copy()
        if noise.rebound_abs or noise.rebound_rel:
            assert rng is not None
            sigma = np.hypot(noise.rebound_abs, noise.rebound_rel * mean)
            y = _truncated_normal(rng, mean, sigma, upper)
        if noise.resolution:
            res = noise.resolution
            y = np.round(y / res) * res
            y = np.minimum(np.maximum(y, res), np.floor(upper / res) * res)
            y = np.where(y > 0, y, np.minimum(mean, upper))
        t.measured_rebound_height[rows] = np.where(live, y, 0.0)


def _truncated_normal(rng: np.random.Generator, mean: np.ndarray, sigma: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Draw normals kept in (0, upper): redrawn up to 100 times, then clipped inside."""
    y = mean + sigma * rng.standard_normal(mean.size)
    bad = ~((y > 0) & (y < upper))
    for _ in range(100):
        if not bad.any():
            break
        idx = np.flatnonzero(bad)
        y[idx] = mean[idx] + sigma[idx] * rng.standard_normal(idx.size)
        bad[idx] = ~((y[idx] > 0) & (y[idx] < upper[idx]))
    if bad.any():
        y[bad] = np.minimum(np.maximum(mean[bad], 1e-6 * upper[bad]), 0.999 * upper[bad])
    return y


def draws_noise(scene: Scene) -> bool:
    """Tell whether simulating ``scene`` draws random numbers (the others need no generator, nor numpy.random)."""
    noise, crit = scene.noise, scene.critical
    return scene.fidelity == "energy-balance" or bool(noise.rebound_abs or noise.rebound_rel or (crit and crit.rel))


def critical_table(scene: Scene, hc_true: dict[str, float], rng: np.random.Generator | None) -> CriticalTable | None:
    """Return the ``[critical_heights]`` table: true h_c, with its lognormal noise and resolution, and Eq 17's.

    ``rng`` may be ``None`` only without the lognormal noise (``rel = 0``).
    """
    spec = scene.critical
    if spec is None:
        return None
    from reboundfit.simulation.closed_form import eq17_critical_height  # not loaded by scenes that need none

    by_name = {run.indenter.name: run for run in scene.runs if run.adhesive}
    names = list(spec.indenters)
    true = np.array([hc_true[n] for n in names])
    if spec.rel:
        assert rng is not None
        measured = true * np.exp(spec.rel * rng.standard_normal(true.size))
    else:
        measured = true.copy()
    if spec.resolution:
        measured = np.maximum(np.round(measured / spec.resolution) * spec.resolution, spec.resolution)
    eq17 = [eq17_critical_height(scene, by_name[n]) for n in names]
    return CriticalTable(
        indenter=names,
        diameter=[by_name[n].indenter.diameter for n in names],
        mass=[by_name[n].indenter.mass for n in names],
        critical_height=[float(x) for x in true],
        measured=[float(x) for x in measured],
        eq17=eq17,
        method="Eq 17" if scene.fidelity == "energy-balance" else "dynamics bisection",
    )


#: Energy keys of every drop (gravity_work_J, air_drag_J and viscous_loss_J are added when simulated).
ENERGY_KEYS: tuple[str, ...] = (
    "kinetic_in_J",
    "kinetic_out_J",
    "bulk_loss_J",
    "crack_drag_J",
    "interface_work_J",
    "elastic_stored_J",
    "residual_J",
)

#: Dynamics sweeps of at least this many releases use the process pool.
PARALLEL_MIN_JOBS = 24

#: ``progress(items, length, label)`` → an iterable over the same items (e.g. a progress bar).
ProgressWrapper = Callable[[Iterable[Any], int, str], Iterable[Any]]


# ----------------------------------------------------------------------------------------------
# Models from a scene
# ----------------------------------------------------------------------------------------------


def drop_model(scene: Scene, run: Run) -> dynamics.DropModel:
    """Return the dynamics model of a run: only the effects the run simulates."""
    eff = run.effects
    ind = run.indenter
    rubber = scene.rubber
    adhesion = None
    rayleigh = None
    if "adhesion" in eff:
        a = scene.adhesion
        assert a is not None
        adhesion = (a.w, a.k, a.n)
        if a.rayleigh_cap:
            assert rubber.density is not None
            rayleigh = rayleigh_speed(rubber.young_modulus, rubber.poisson, rubber.density)
    vt2 = None
    if "air_drag" in eff:
        air = scene.air_drag
        assert air is not None
        vt2 = float(terminal_speed_squared(ind.mass, ind.radius, air.density, air.drag_coefficient, scene.gravity))
    return dynamics.DropModel(
        mass=ind.mass,
        radius=ind.radius,
        elastic_constant=rubber.elastic_constant,
        alpha0=rubber.alpha0 if "bulk_loss" in eff else None,
        adhesion=adhesion,
        gravity_in_contact="gravity_in_contact" in eff,
        terminal_speed2=vt2,
        rayleigh=rayleigh,
        g=scene.gravity,
        rtol=scene.rtol,
        method=scene.method,
        dissipative_constant=rubber.dissipative_constant if "viscoelastic_loss" in eff else None,
    )


# ----------------------------------------------------------------------------------------------
# The scene
# ----------------------------------------------------------------------------------------------


def simulate_scene(scene: Scene, workers: int = 1, progress: ProgressWrapper | None = None) -> SimulationResult:
    """Simulate every drop of a scene, add the noise, and find the critical heights asked for.

    Parameters
    ----------
    scene
        A validated scene.
    workers
        Processes for dynamics sweeps (1 = serial; the pool is used from
        :data:`PARALLEL_MIN_JOBS` releases on).
    progress
        Optional wrapper of the dynamics job iterator (a progress bar).
    """
    try:
        return _simulate(scene, max(int(workers), 1), progress)
    except DomainError as exc:
        raise InputError(str(exc), file=scene.source) from exc


def _simulate(scene: Scene, workers: int, progress: ProgressWrapper | None) -> SimulationResult:
    # The generator (and numpy.random's import, ~20 ms) only for a scene that draws: the same stream either way.
    rng = np.random.default_rng(scene.noise.seed) if draws_noise(scene) else None
    hc_true = _critical_heights(scene, workers, progress)
    releases = _releases(scene, hc_true)
    if not releases:
        raise InputError("no drop heights left after hc_window: widen the window or add heights", file=scene.source)
    if scene.fidelity == "energy-balance":
        from reboundfit.simulation.closed_form import run_energy_balance

        assert rng is not None
        table = run_energy_balance(scene, releases, rng)
    else:
        table = _run_dynamics(scene, releases, workers, progress)
    add_noise(scene, table, rng)
    critical = critical_table(scene, hc_true, rng)
    series = None
    if scene.fidelity == "dynamics" and len(table) == 1:
        run, h = releases[0][0], releases[0][1]
        series = dynamics.simulate_drop(drop_model(scene, run), h, record=True).contact.series
    return SimulationResult(scene, table, critical, series)


def _critical_heights(scene: Scene, workers: int, progress: ProgressWrapper | None) -> dict[str, float]:
    """Return True h_c of every adhesive indenter that needs one (relative heights, windows, [critical_heights])."""
    need: dict[str, Run] = {}
    for run in scene.runs:
        if run.adhesive and (run.heights.relative or run.heights.window is not None):
            need.setdefault(run.indenter.name, run)
    if scene.critical is not None:
        by_name = {run.indenter.name: run for run in scene.runs if run.adhesive}
        for name in scene.critical.indenters:
            need.setdefault(name, by_name[name])
    if not need:
        return {}
    if scene.fidelity == "energy-balance":
        from reboundfit.simulation.closed_form import eq17_critical_height

        return {name: eq17_critical_height(scene, run) for name, run in need.items()}
    tol = scene.critical.tolerance if scene.critical is not None else 1e-6
    models = [drop_model(scene, run) for run in need.values()]
    if scene.method == dynamics.AUTO_METHOD:
        # All the searches in lockstep, each round's drops integrated together.
        results = [c.critical_height for c in dynamics.critical_heights(models, tol)]
    else:
        jobs = [(m, tol) for m in models]
        results = _map(_critical_job, jobs, workers, progress, "critical heights", min_jobs=2)
    return {name: hc for name, hc in zip(need, results, strict=True)}


def _critical_job(job: tuple[dynamics.DropModel, float]) -> float:
    model, tol = job
    return dynamics.critical_height(model, tolerance=tol).critical_height


def _releases(scene: Scene, hc: dict[str, float]) -> list[tuple[Run, float, int]]:
    """(run, release height [m], run index) for every release, in scene order."""
    out = []
    for k, run in enumerate(scene.runs):
        values = np.asarray(run.heights.values, dtype=float)
        if run.heights.relative:
            values = values * hc[run.indenter.name]
        if run.heights.window is not None:
            lo, hi = run.heights.window
            h_c = hc[run.indenter.name]
            values = values[(values >= lo * h_c) & (values <= hi * h_c)]
        for h in np.repeat(values, run.repeats):
            out.append((run, float(h), k))
    return out


def _run_dynamics(
    scene: Scene, releases: list[tuple[Run, float, int]], workers: int, progress: ProgressWrapper | None
) -> DropTable:
    models = [drop_model(scene, run) for run in scene.runs]
    if scene.method == dynamics.AUTO_METHOD:
        chains = _chains_together([models[k] for _, _, k in releases], [h for _, h, _ in releases], scene.bounces)
    else:
        jobs = [(models[k], h, scene.bounces) for _, h, k in releases]
        chains = _map(_chain_job, jobs, workers, progress, "drops", min_jobs=PARALLEL_MIN_JOBS)
    extra = any("gravity_in_contact" in r.effects for r in scene.runs)
    air = any("air_drag" in r.effects for r in scene.runs)
    viscous = any("viscoelastic_loss" in r.effects for r in scene.runs)
    # One part of whole columns, rows already ordered by release then bounce (not one part per drop).
    rows = [(rel, bounce, d) for rel, chain in enumerate(chains) for bounce, d in enumerate(chain, start=1)]
    contacts = [d.contact for _, _, d in rows]
    energy = {k: np.array([c.energy[k] for c in contacts]) for k in ENERGY_KEYS}
    if extra:
        energy["gravity_work_J"] = np.array([c.energy["gravity_work_J"] for c in contacts])
    if air:
        energy["air_drag_J"] = np.array([d.air_drag for _, _, d in rows])
    if viscous:
        energy["viscous_loss_J"] = np.array([c.energy.get("viscous_loss_J", 0.0) for c in contacts])
    part = {
        "release": np.array([rel for rel, _, _ in rows]),
        "bounce": np.array([bounce for _, bounce, _ in rows]),
        "h": np.array([d.drop_height for _, _, d in rows]),
        "reb": np.array([d.rebound_height for _, _, d in rows]),
        "stuck": np.array([d.stuck for _, _, d in rows]),
        "energy": energy,
        "contact_time": np.array([np.nan if c.contact_time is None else c.contact_time for c in contacts]),
        "max_penetration": np.array([c.max_penetration for c in contacts]),
        "max_contact_radius": np.array([c.max_contact_radius for c in contacts]),
        "impact_speed": np.array([d.impact_speed for _, _, d in rows]),
    }
    return assemble_table(releases, [part], dynamic=True)


def _chains_together(models: list[dynamics.DropModel], heights: list[float], bounces: int):
    """Every release and its bounces, each bounce of all the releases still bouncing simulated together."""
    chains: list[list[dynamics.DropResult]] = [[] for _ in models]
    live = list(range(len(models)))
    for _ in range(bounces):
        if not live:
            break
        drops = dynamics.simulate_drops([models[i] for i in live], [heights[i] for i in live])
        for i, d in zip(live, drops, strict=True):
            chains[i].append(d)
            heights[i] = d.rebound_height
        live = [i for i, d in zip(live, drops, strict=True) if not d.stuck and d.rebound_height > 0.0]
    return chains


def _chain_job(job: tuple[dynamics.DropModel, float, int]) -> list[dynamics.DropResult]:
    """One release and its bounces until the ball sticks or the scene's limit (solve_ivp methods)."""
    model, h, bounces = job
    out = []
    for _ in range(bounces):
        d = dynamics.simulate_drop(model, h)
        out.append(d)
        if d.stuck or not d.rebound_height > 0.0:
            break
        h = d.rebound_height
    return out


# ----------------------------------------------------------------------------------------------
# Parallel map
# ----------------------------------------------------------------------------------------------


def _map(func, jobs: list, workers: int, progress: ProgressWrapper | None, label: str, min_jobs: int) -> list:
    """``[func(j) for j in jobs]``, on a process pool when ``workers > 1`` and there are enough jobs."""
    it: Iterator[Any]
    if workers > 1 and len(jobs) >= min_jobs:
        from concurrent.futures import ProcessPoolExecutor

        chunk = max(1, len(jobs) // (workers * 8))
        with ProcessPoolExecutor(max_workers=workers) as pool:
            it = pool.map(func, jobs, chunksize=chunk)
            wrapped = progress(it, len(jobs), label) if progress is not None else it
            return list(wrapped)
    it = map(func, jobs)
    wrapped = progress(it, len(jobs), label) if progress is not None else it
    return list(wrapped)


# ----------------------------------------------------------------------------------------------
# Writers
# ----------------------------------------------------------------------------------------------
