"""Closed-form synthetic campaigns (Eqs 17 and 22 plus the noise of an ErrorModel).

Used by the joint fit's round-trip and coverage tests and by the uncertainty
benchmark.  The noise is exactly the one that the joint fit's likelihood
assumes (:class:`reboundfit.fitting.likelihood.ErrorModel`):

* talc rebound ``h' = α0 h + σ(α0 h) ε``;
* clean drop: it sticks when ``h ≤ h_c exp(s ε)`` (the probit censoring of
  scale s), otherwise ``h' = h'_Eq22(h; h_c) + σ(h'_Eq22) ε``, redrawn while it is not
  in (0, h) (a truncated normal; drop heights close to h_c, where the model
  rebound is comparable to σ_abs, are where this matters);
* measured critical height ``h_c exp(σ_c ε)``.

This is the energy-balance closed form, not the dynamics of ``rebound simulate``.

The ``energy-balance`` fidelity: the paper's closed form (Eqs 13, 16, 17, 18), vectorised over all drops.

``h' = α0 h − W_drag/Mg`` (W_drag with the scene's Hertz constant), ``h' = α0 h`` on talc, critical
heights from Eq 17.  Without ``bulk_loss`` α0 = 1 in every formula.

With ``viscoelastic_loss`` the constant α0 is replaced, drop by drop, by ``e(v)²``, e the [1/4] Padé
coefficient of restitution of Müller & Pöschel (2011) at the impact speed v
(:func:`reboundfit.equations.viscoelastic.restitution_pade`): a talc drop gives ``h' = e(v)² h``.  On a
clean surface the same ``e(v)²`` stands for α0 in Eqs 13, 16 and 18 (the paper's crack drag with the
energy ``e(v)·Mgh`` stored at δ_max), and Eq 17's h_c is the fixed point ``h_c = Eq17(α0 = e(√(2g h_c))²)``.
That is this model's assumption, not a result of the viscoelastic theory, which has no closed form with
crack kinetics: the ``dynamics`` fidelity integrates the combination instead.  The Padé e(v) is within
1 % of the integrated equation of motion while e >= 0.45 and overestimates it beyond.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from reboundfit import validate as v
from reboundfit.campaign.data import Campaign, CriticalHeights, Drops, ErrorModel
from reboundfit.catalog import CATALOG, Indenter
from reboundfit.diagnostics import DomainError
from reboundfit.equations import viscoelastic as ve
from reboundfit.equations.heights import log_critical_height, rebound_height
from reboundfit.equations.impact import drag_work
from reboundfit.equations.model import indenter_critical_height
from reboundfit.params import PAPER, ParameterSet
from reboundfit.simulation.effects import fall_speed, rise_height, terminal_speed_squared
from reboundfit.simulation.result import DropTable, assemble_table
from reboundfit.simulation.scene import Run, Scene


def viscoelastic_beta(scene: Scene, run: Run) -> float:
    """β [m^(-1/5) s^(1/5)] of a run with ``viscoelastic_loss`` (0 without it)."""
    a = scene.rubber.dissipative_constant
    if "viscoelastic_loss" not in run.effects or a is None:
        return 0.0
    return float(
        ve.beta(
            dissipative_constant=a,
            radius=run.indenter.radius,
            mass=run.indenter.mass,
            reduced_modulus=scene.rubber.reduced_modulus,
        )
    )


def viscoelastic_resilience(speed: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """``e(v)²`` [1] from the Padé approximant (1 where β = 0)."""
    return np.asarray(ve.restitution_pade(speed=speed, beta=beta), dtype=float) ** 2


#: Fixed-point iterations of the viscoelastic h_c (each contracts the error by ~0.1: e² ∝ v^(-1/5) roughly).
_HC_ITERATIONS = 200


def critical_heights(
    radius: np.ndarray,
    mass: np.ndarray,
    elastic_constant: float,
    alpha0: np.ndarray,
    beta: np.ndarray,
    n: float,
    kw: float,
    *,
    g: float,
    hertz_constant: float,
) -> np.ndarray:
    """Eq 17's h_c [m] per drop; where β > 0 the fixed point with α0 = e(√(2g h_c))² (module docstring)."""

    def eq17(a0: np.ndarray) -> np.ndarray:
        return np.exp(
            log_critical_height(
                radius=radius,
                mass=mass,
                elastic_constant=elastic_constant,
                alpha0=a0,
                n=n,
                kw=kw,
                g=g,
                hertz_constant=hertz_constant,
            )
        )

    alpha0 = np.asarray(alpha0, dtype=float)
    beta = np.asarray(beta, dtype=float)
    hc = np.asarray(eq17(alpha0), dtype=float)
    visc = beta > 0.0
    if not visc.any():
        return hc
    for _ in range(_HC_ITERATIONS):
        a0 = np.where(visc, viscoelastic_resilience(np.sqrt(2.0 * g * hc), beta), alpha0)
        new = np.asarray(eq17(a0), dtype=float)
        done = np.all(np.abs(new / hc - 1.0) <= 1e-14)
        hc = new
        if done:
            return hc
    raise DomainError("h_c", "the viscoelastic critical height did not converge")


def eq17_critical_height(scene: Scene, run: Run, hertz_constant: float | None = None) -> float:
    """Eq 17's h_c of an adhesive run [m] (α0 = 1 without ``bulk_loss``, e(v)² with ``viscoelastic_loss``)."""
    a = scene.adhesion
    if a is None or not run.adhesive:
        raise DomainError("h_c", f"{run.indenter.name}: no critical height without adhesion")
    a0 = scene.rubber.alpha0 if "bulk_loss" in run.effects else 1.0
    if a0 is None:
        raise DomainError("alpha0", f"{run.indenter.name}: bulk_loss needs the rubber's alpha0")
    c = scene.hertz_constant if hertz_constant is None else hertz_constant
    b = viscoelastic_beta(scene, run)
    if b > 0.0:
        hc = critical_heights(
            np.array([run.indenter.radius]),
            np.array([run.indenter.mass]),
            scene.rubber.elastic_constant,
            np.array([a0]),
            np.array([b]),
            a.n,
            a.kw,
            g=scene.gravity,
            hertz_constant=c,
        )
        return float(hc[0])
    return math.exp(
        float(
            log_critical_height(
                radius=run.indenter.radius,
                mass=run.indenter.mass,
                elastic_constant=scene.rubber.elastic_constant,
                alpha0=a0,
                n=a.n,
                kw=a.kw,
                g=scene.gravity,
                hertz_constant=c,
            )
        )
    )


def _crack_drag(
    h_eff: np.ndarray,
    mass: np.ndarray,
    radius: np.ndarray,
    elastic_constant: float,
    alpha0: np.ndarray,
    adhesive: np.ndarray,
    n: float,
    kw: float,
    g: float,
    hertz_constant: float,
) -> np.ndarray:
    """Return the crack's drag work [J] of each drop (Eq 16), 0 where the drop is not adhesive."""
    drag = np.zeros_like(h_eff)
    if np.any(adhesive):
        idx = np.flatnonzero(adhesive)
        drag[idx] = drag_work(
            h_eff[idx],
            mass=mass[idx],
            radius=radius[idx],
            elastic_constant=elastic_constant,
            alpha0=alpha0[idx],
            n=n,
            kw=kw,
            g=g,
            hertz_constant=hertz_constant,
        )
    return drag


def energy_balance_drops(
    drop_height: np.ndarray,
    mass: np.ndarray,
    radius: np.ndarray,
    elastic_constant: float,
    alpha0: np.ndarray,
    adhesive: np.ndarray,
    n: float,
    kw: float,
    *,
    g: float,
    hertz_constant: float,
    vt2: np.ndarray | None = None,
    threshold: np.ndarray | None = None,
    beta: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Closed-form drops (Eqs 13, 16, 18), vectorised: rebound heights, stuck flags, energies.

    Parameters
    ----------
    drop_height
        h [m] (release from rest).
    mass, radius
        M [kg], R [m] per drop.
    elastic_constant
        K [Pa].
    alpha0
        Effective α0 per drop (1 without ``bulk_loss``).
    adhesive
        True where the drop is on a clean surface with ``adhesion``.
    n, kw
        Crack-kinetics exponent and ⟨k·w⟩ (ignored where not adhesive).
    g, hertz_constant
        Gravity [m s^-2] and the 3.29 of Eqs 11, 16, 17.
    vt2
        Terminal speed squared per drop with ``air_drag`` [m² s^-2], else ``None``.
    threshold
        Per-drop sticking threshold [m] (``[noise] threshold_rel``); ``None`` = Eq 18's own.
    beta
        Per-drop β of ``viscoelastic_loss`` [m^(-1/5) s^(1/5)] (0 where not simulated), or ``None``:
        where β > 0, α0 is replaced by e(v)² at the impact speed and the loss goes to viscous_loss_J.

    Returns
    -------
    rebound, stuck, energy
        h' [m], bool, and the energy arrays [J] (residual 0: the closed form is an energy balance).
        Where the paper neglects the interface work wπa², interface_work_J is 0.
    """
    h = np.asarray(drop_height, dtype=float)
    drag_on = None if vt2 is None else np.isfinite(vt2)  # vt2 = inf: this drop has no air drag
    h_eff = h
    if vt2 is not None and drag_on is not None and drag_on.any():
        h_eff = h.copy()
        h_eff[drag_on] = np.asarray(fall_speed(h[drag_on], g, vt2[drag_on]), dtype=np.float64) ** 2 / (2.0 * g)
    ke_in = mass * g * h_eff
    visc = None
    if beta is not None:
        visc = np.asarray(beta) > 0.0
        if visc.any():
            alpha0 = np.array(alpha0, dtype=float, copy=True)
            alpha0[visc] = viscoelastic_resilience(np.sqrt(2.0 * g * h_eff[visc]), np.asarray(beta)[visc])
    motor = alpha0 * ke_in  # Eq 13
    drag = _crack_drag(h_eff, mass, radius, elastic_constant, alpha0, adhesive, n, kw, g, hertz_constant)
    if threshold is None:
        stuck = adhesive & (drag >= motor)
    else:
        stuck = adhesive & (h_eff <= threshold)
    ke_out = np.where(stuck, 0.0, np.maximum(motor - drag, 0.0))  # Eq 18 (times Mg)
    crack = np.where(stuck, 0.0, motor - ke_out)
    rebound_contact = ke_out / (mass * g)
    rebound = rebound_contact
    if vt2 is not None and drag_on is not None and drag_on.any():
        rebound = rebound_contact.copy()
        up = drag_on & (ke_out > 0)
        rebound[up] = np.asarray(rise_height(np.sqrt(2.0 * g * rebound_contact[up]), g, vt2[up]), dtype=np.float64)
    energy = {
        "kinetic_in_J": ke_in,
        "kinetic_out_J": ke_out,
        "bulk_loss_J": ke_in - motor,
        "crack_drag_J": crack,
        "interface_work_J": np.zeros_like(h),
        "elastic_stored_J": np.where(stuck, motor, 0.0),
    }
    if visc is not None:
        energy["viscous_loss_J"] = np.where(visc, energy["bulk_loss_J"], 0.0)
        energy["bulk_loss_J"] = np.where(visc, 0.0, energy["bulk_loss_J"])
    losses = energy["bulk_loss_J"] + energy.get("viscous_loss_J", 0.0)
    energy["residual_J"] = ke_in - ke_out - losses - crack - energy["elastic_stored_J"]
    if vt2 is not None:
        energy["air_drag_J"] = mass * g * (h - h_eff) + mass * g * (rebound_contact - rebound)
    return rebound, stuck, energy


def run_energy_balance(scene: Scene, releases: list[tuple[Run, float, int]], rng: np.random.Generator) -> DropTable:
    """Every release of the scene and its bounces in closed form (one vectorised batch per bounce)."""
    nrel = len(releases)
    runs = [r for r, _, _ in releases]
    mass = np.array([r.indenter.mass for r in runs])
    radius = np.array([r.indenter.radius for r in runs])
    a0 = scene.rubber.alpha0
    alpha0 = np.array([a0 if "bulk_loss" in r.effects else 1.0 for r in runs], dtype=float)
    adhesive = np.array([r.adhesive for r in runs], dtype=bool)
    drag_mask = np.array(["air_drag" in r.effects for r in runs], dtype=bool)
    adh = scene.adhesion
    n, kw = (adh.n, adh.kw) if adh is not None else (0.5, 1.0)
    vt2 = None
    if drag_mask.any():
        air = scene.air_drag
        assert air is not None
        vt2 = np.where(
            drag_mask, terminal_speed_squared(mass, radius, air.density, air.drag_coefficient, scene.gravity), np.inf
        )
    viscous = any("viscoelastic_loss" in r.effects for r in runs)
    beta = np.array([viscoelastic_beta(scene, r) for r in runs], dtype=float) if viscous else None
    hc = np.full(nrel, np.inf)
    if adhesive.any():
        idx = np.flatnonzero(adhesive)
        hc[idx] = critical_heights(
            radius[idx],
            mass[idx],
            scene.rubber.elastic_constant,
            alpha0[idx],
            np.zeros(idx.size) if beta is None else beta[idx],
            n,
            kw,
            g=scene.gravity,
            hertz_constant=scene.hertz_constant,
        )
    height = np.array([h for _, h, _ in releases], dtype=float)
    active = np.arange(nrel)
    parts: list[dict[str, Any]] = []
    for bounce in range(1, scene.bounces + 1):
        threshold = None
        if scene.noise.threshold_rel:
            threshold = hc[active] * np.exp(scene.noise.threshold_rel * rng.standard_normal(active.size))
        reb, stuck, energy = energy_balance_drops(
            height,
            mass[active],
            radius[active],
            scene.rubber.elastic_constant,
            alpha0[active],
            adhesive[active],
            n,
            kw,
            g=scene.gravity,
            hertz_constant=scene.hertz_constant,
            vt2=None if vt2 is None else vt2[active],
            threshold=threshold,
            beta=None if beta is None else beta[active],
        )
        parts.append(
            {
                "release": active,
                "bounce": np.full(active.size, bounce),
                "h": height,
                "reb": reb,
                "stuck": stuck,
                "energy": energy,
            }
        )
        keep = (~stuck) & (reb > 0)
        active, height = active[keep], reb[keep]
        if active.size == 0:
            break
    return assemble_table(releases, parts)


#: Clean drop heights of a sample-like campaign, as multiples of each indenter's h_c.
DEFAULT_CLEAN_FACTORS: tuple[float, ...] = (0.5, 0.8, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
#: Talc drop heights [m] of a sample-like campaign.
DEFAULT_TALC_HEIGHTS: tuple[float, ...] = (0.02, 0.04, 0.08, 0.15, 0.25, 0.4, 0.6, 1.0)


def _resolve(indenter: str | Indenter) -> Indenter:
    if isinstance(indenter, Indenter):
        return indenter
    try:
        return CATALOG[indenter]
    except KeyError:
        raise DomainError("indenter", f"unknown catalog indenter '{indenter}'") from None


def synthetic_campaign(
    params: ParameterSet = PAPER,
    indenters: Sequence[str | Indenter] = tuple(CATALOG),
    *,
    clean_factors: Sequence[float] = DEFAULT_CLEAN_FACTORS,
    clean_heights: Sequence[float] | np.ndarray | Mapping[str, Sequence[float]] | None = None,
    talc_indenters: Sequence[str | Indenter] = ("ball3", "ball6"),
    talc_heights: Sequence[float] | np.ndarray = DEFAULT_TALC_HEIGHTS,
    measured_critical: bool | Sequence[str] = True,
    max_height: float = 2.0,
    repeats: int = 1,
    errors: ErrorModel | None = None,
    seed: int = 0,
) -> Campaign:
    """Return a campaign drawn from the closed-form model with the noise of ``errors``.

    Parameters
    ----------
    params
        The true parameters (E, ν, α0, n, k, ⟨k·w⟩).
    indenters
        Indenters dropped on the clean surface (catalog names or :class:`Indenter`).
    clean_factors
        Clean drop heights as multiples of each indenter's true h_c (ignored when
        ``clean_heights`` is given); heights above ``max_height`` are dropped.
    clean_heights
        Absolute clean drop heights [m], the same for every indenter, or a mapping from
        indenter name to its heights (indenters not in it use ``clean_factors``).
    talc_indenters
        Indenters dropped on the talc-dusted surface (may be empty).
    talc_heights
        Talc drop heights [m].
    measured_critical
        ``True``: one measured h_c per clean indenter; ``False``: none; or the names
        of the indenters that have one.
    max_height
        Highest drop [m].
    repeats
        Drops per height.
    errors
        Measurement noise (default :class:`ErrorModel` defaults).
    seed
        Seed of the generator.
    """
    err = ErrorModel() if errors is None else errors
    rng = np.random.default_rng(seed)
    ind = [_resolve(i) for i in indenters]
    talc_ind = [_resolve(i) for i in talc_indenters]
    table = {i.name: i for i in (*ind, *talc_ind)}
    v.positive("max_height", max_height)
    names: list[str] = []
    surfaces: list[str] = []
    hs: list[float] = []
    ys: list[float] = []
    s = err.censor_scale
    for i in talc_ind:
        for h in np.repeat(np.asarray(talc_heights, dtype=float), repeats):
            mean = params.alpha0 * h
            y = _draw_positive(rng, mean, float(err.rebound_sigma(mean, talc=True)), h)
            names.append(i.name)
            surfaces.append("talc")
            hs.append(float(h))
            ys.append(y)
    crit_names: list[str] = []
    crit_values: list[float] = []
    for i in ind:
        hc = indenter_critical_height(i, params)
        given: Sequence[float] | np.ndarray | None
        if isinstance(clean_heights, Mapping):
            given = clean_heights.get(i.name)
        else:
            given = clean_heights
        heights = np.asarray(given, dtype=float) if given is not None else hc * np.asarray(clean_factors, dtype=float)
        heights = heights[heights <= max_height]
        for h in np.repeat(heights, repeats):
            hc_eff = hc * np.exp(s * rng.standard_normal())
            if h <= hc_eff:
                y = 0.0
            else:
                mean = float(rebound_height(h, hc, params.alpha0, params.n))
                y = _draw_positive(rng, mean, float(err.rebound_sigma(mean)), h)
            names.append(i.name)
            surfaces.append("clean")
            hs.append(float(h))
            ys.append(y)
        want = measured_critical if isinstance(measured_critical, bool) else i.name in set(measured_critical)
        if want:
            crit_names.append(i.name)
            crit_values.append(float(hc * np.exp(err.critical_rel * rng.standard_normal())))
    return _campaign(names, surfaces, hs, ys, crit_names, crit_values, table)


def _campaign(names, surfaces, hs, ys, crit_names, crit_values, table: dict[str, Indenter]) -> Campaign:
    """Return a :class:`Campaign` of synthetic rows (source "synthetic", numbered from 1)."""
    nd = len(hs)
    drops = Drops(
        np.array(names, dtype=object),
        np.array(surfaces, dtype=object),
        np.array(hs, dtype=float),
        np.array(ys, dtype=float),
        np.arange(1, nd + 1),
        np.full(nd, "synthetic", dtype=object),
    )
    critical = CriticalHeights(
        np.array(crit_names, dtype=object),
        np.array(crit_values, dtype=float),
        np.arange(1, len(crit_values) + 1),
        np.full(len(crit_values), "synthetic", dtype=object),
    )
    return Campaign(drops, critical, table)


def _draw_positive(rng: np.random.Generator, mean: float, sigma: float, upper: float) -> float:
    """Return a normal draw truncated to (0, upper): redrawn up to 100 times, then clipped."""
    for _ in range(100):
        y = mean + sigma * rng.standard_normal()
        if 0.0 < y < upper:
            return float(y)
    return float(min(max(mean, 1e-6 * upper), 0.999 * upper))


def sample_like_campaign(seed: int = 20240601, errors: ErrorModel | None = None) -> Campaign:
    """Return a campaign like the paper's.

    From its parameters: all ten Table I indenters on the clean surface below and above h_c, talc runs with balls 3 and
    6, a measured h_c each.
    """
    return synthetic_campaign(PAPER, tuple(CATALOG), errors=errors, seed=seed)


def coverage_campaign(seed: int, errors: ErrorModel | None = None) -> Campaign:
    """Return the small campaign of the coverage checks (``tests/test_coverage.py``, ``benchmarks/coverage.py``).

    Balls 2 and 4 and projectile 1 on the clean surface, seven drops each from 0.6 to 12 h_c, one
    measured h_c each, and six talc drops of ball 3 from 3 cm to 1 m, from the paper's parameters.
    """
    return synthetic_campaign(
        PAPER,
        ("ball2", "ball4", "projectile1"),
        talc_indenters=("ball3",),
        talc_heights=(0.03, 0.06, 0.12, 0.25, 0.5, 1.0),
        clean_factors=(0.6, 0.9, 1.5, 2.5, 4.0, 7.0, 12.0),
        errors=errors,
        seed=seed,
    )


def synthetic_sequences(
    params: ParameterSet = PAPER,
    indenters: Sequence[str | Indenter] = ("ball2", "ball3", "ball5"),
    *,
    release_factors: Sequence[float] = (2.0, 4.0, 8.0, 15.0, 30.0),
    max_bounces: int = 8,
    max_height: float = 2.0,
    sigma_b: float = 0.02,
    sigma_r: float = 1e-3,
    seed: int = 0,
) -> Any:
    """Bounce sequences drawn from the closed-form model with both kinds of noise (video apexes).

    Each release (``release_factors`` × the indenter's true h_c, capped at ``max_height`` [m]) bounces
    ``H_{k+1} = f(H_k)·(1 + σ_b ε)`` (Eq 22) until it sticks (``H_k ≤ h_c``: the apex after is 0) or
    ``max_bounces`` apexes; every apex but the release is read with an absolute error σ_r [m]
    (a read apex is never below 0.1·σ_r).  Returns :class:`reboundfit.campaign.sequence.Sequences`.
    """
    from reboundfit.campaign.read import objects
    from reboundfit.campaign.sequence import Sequences

    rng = np.random.default_rng(seed)
    table = {ind.name: ind for ind in map(_resolve, indenters)}
    names, apexes, releases = [], [], []
    for name, ind in table.items():
        hc = indenter_critical_height(ind, params)
        for j, factor in enumerate(release_factors):
            h = min(factor * hc, max_height)
            true, seen = h, [h]
            for _ in range(max_bounces):
                if true <= hc:
                    seen.append(0.0)
                    break
                true = float(rebound_height(true, hc, params.alpha0, params.n)) * (
                    1.0 + sigma_b * rng.standard_normal()
                )
                seen.append(max(true + sigma_r * rng.standard_normal(), 0.1 * sigma_r))
            names.append(name)
            apexes.append(np.array(seen))
            releases.append(str(j + 1))
    n = len(names)
    return Sequences(
        indenter=objects(names),
        surface=objects(["clean"] * n),
        release=objects(releases),
        source=objects(["<simulated>"] * n),
        apex=apexes,
        row=[np.arange(len(a)) for a in apexes],
        indenters=table,
    )
