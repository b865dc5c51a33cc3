"""Equations of motion of a drop: flight, contact, flight; and the dynamic critical height.

Coordinates: δ is the penetration (positive into the rubber), ``M δ'' = −P``
(``+ M g`` only with ``gravity_in_contact``).  The ball arrives at
``v = √(2gh)`` (exact ballistic flight; with ``air_drag`` the flight is
integrated too, with a *contact* event and an *apex* event) and leaves at
``v_out``; the rebound height is ``h' = v_out²/(2g)``.

Everything is integrated in dimensionless form (:func:`reboundfit.simulation.effects.scaled_contact`):
``x = δ/δ_s`` with δ_s the Hertz δ_max of the loading modulus, ``y = δ'/v``,
``s = t v/δ_s``, ``α = a/√(Rδ_s)``, energies in units of ``½Mv²``.  The phases are:

1. **Loading** (Hertz, modulus K_l).  Integrated in ``z = √x`` with the
   regularised time ``ds/dσ = z``: ``dz/dσ = y/2``, ``dy/dσ = z(−(5/4)z³ + γ)`` --
   a polynomial field, where ``x^(3/2)`` in time has a singular third derivative at
   contact.  Event: **turnaround** ``y = 0``.
2. **Unloading without adhesion** (modulus K_u, same form).  Events:
   **separation** ``z = 0``; **stuck** ``y = 0`` upwards (only with gravity).
3. **Pinned unloading with adhesion**: a is fixed at a_max, the load
   ``P = K_u(3aδ/2 − a³/(2R))`` is linear in δ, so this phase is a harmonic
   oscillator solved exactly.  It ends at **depinning** (G = w, found in closed
   form) or, if the ball turns back first, **stuck**.  Solving it exactly also
   keeps the kink of the crack law at G = w out of the integrated segment.
4. **Receding contact**: states (x, y, α, s, D_drag, D_interface).  As a → 0,
   ``G ∝ 1/a`` and ``V → ∞``; the dissipation rates ``2πa(G−w)V`` and
   ``2πawV`` then grow like ``a^(−1/n)`` (integrable, but in time they would make
   the step size collapse).  Instead of the variable ``a^((n+1)/n)`` (which
   regularises a but not the dissipation integrals) we use the Sundman time
   ``dt/dσ = 1/(1 + V̂)``: ``dα/dσ = −V̂/(1+V̂)`` ∈ (−1, 0], every rate is bounded,
   ``α = 0`` is crossed transversally (event **separation**), and the Rayleigh
   cap (V ≤ c_R) fits in without a change of variable.  ``V̂`` is evaluated in
   log space (the exponent 1/n is large for small n).  Event **stuck**: the ball
   moves back down while a > 0.

With ``viscoelastic_loss`` (force ``(5/4)√x(x + c·y)``, c = (3/2)A/t_s) no phase has a closed form:
the loading and the unloading are integrated in the same ``z = √x`` and ``ds/dσ = z`` (still a
polynomial field) with the viscous work as a fourth state, and the unloading ends at the event
**force zero** ``z(z² + c·y) = 0`` with δ > 0; with ``adhesion`` the receding phase (with the
dissipative force ``(5/4)c·α·y`` and its work as a seventh state) starts at the turnaround and takes
the pinned part in its stride (V̂ = 0 while G <= w).

The crack drag and the interface work are integrated as extra states, so the
energy residual ``kinetic_in − kinetic_out − losses`` measures the solver's
accuracy (it closes to the tolerance; see the tests).

Two integrators share these phases.  ``method = "auto"`` (the default) solves every phase that has a
closed form exactly (the loading and talc unloading without gravity, the pinned unloading) and
integrates the rest for all the drops of a call together
(:mod:`reboundfit.simulation.contact`, a vectorised Dormand–Prince 5(4)).  A solve_ivp method
name (``"DOP853"``, ``"RK45"``, ...) integrates each phase of each drop with ``solve_ivp``
(:mod:`reboundfit.simulation.contact`); it is the reference of the tests and of ``rebound
bench``, and it records the time series of a single drop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from reboundfit.diagnostics import DomainError
from reboundfit.equations.heights import log_critical_height
from reboundfit.simulation import effects as fx
from reboundfit.simulation import kernel
from reboundfit.simulation.contact import ContactResult, TimeSeries, crossing_event, simulate_contact, simulate_contacts
from reboundfit.units import HERTZ_CONSTANT_EXACT

__all__ = [
    "ContactResult",
    "CriticalSearch",
    "DropModel",
    "DropResult",
    "TimeSeries",
    "critical_height",
    "critical_heights",
    "fall_with_drag",
    "rise_with_drag",
    "simulate_contact",
    "simulate_drop",
    "simulate_drops",
]

#: ``method = "auto"``: exact phases + the vectorised integrator of all drops together.
AUTO_METHOD = "auto"
#: solve_ivp method of the flights with air drag, and of a recorded (``--out``) single drop under "auto".
#: Measured with ``rebound bench``: the problem is not stiff (LSODA is no faster at equal accuracy;
#: Radau costs 4-20x more per drop), and DOP853 reaches every accuracy in the least solve_ivp time.
SCIPY_METHOD = "DOP853"


def solve_ivp_method(method: str) -> str:
    """Return the solve_ivp method for ``method`` (``"auto"`` = :data:`SCIPY_METHOD`)."""
    return SCIPY_METHOD if method == AUTO_METHOD else method


@dataclass(frozen=True)
class DropModel:
    """Everything needed to simulate drops of one indenter with the named effects (picklable).

    Attributes
    ----------
    mass, radius, elastic_constant
        M [kg], R [m], K [Pa].
    alpha0
        α0 if ``bulk_loss`` is simulated, else ``None``.
    adhesion
        ``(w, k, n)`` if ``adhesion`` is simulated, else ``None``.
    gravity_in_contact
        Whether the weight acts during contact.
    terminal_speed2
        ``v_t²`` [m² s^-2] if ``air_drag`` is simulated, else ``None``.
    rayleigh
        Rayleigh cap c_R [m s^-1] or ``None``.
    g
        Gravity [m s^-2].
    rtol, method
        Integration settings (``"auto"`` or a solve_ivp method).
    dissipative_constant
        A [s] if ``viscoelastic_loss`` is simulated, else ``None`` (exclusive with ``alpha0``).
    """

    mass: float
    radius: float
    elastic_constant: float
    alpha0: float | None = None
    adhesion: tuple[float, float, float] | None = None
    gravity_in_contact: bool = False
    terminal_speed2: float | None = None
    rayleigh: float | None = None
    g: float = 9.80665
    rtol: float = 1e-9
    method: str = "auto"
    dissipative_constant: float | None = None

    def scaled(self, impact_speed: float) -> fx.ScaledContact:
        """Return the dimensionless contact at ``impact_speed`` [m s^-1]."""
        return fx.scaled_contact(
            self.mass,
            self.radius,
            self.elastic_constant,
            impact_speed,
            alpha0=self.alpha0,
            adhesion=self.adhesion,
            gravity=self.g if self.gravity_in_contact else None,
            rayleigh=self.rayleigh,
            dissipative_constant=self.dissipative_constant,
        )


@dataclass
class DropResult:
    """One simulated drop, SI.

    Attributes
    ----------
    drop_height, rebound_height
        h and h' [m] (h' = 0 when stuck).
    impact_speed
        v at contact [m s^-1].
    contact
        The contact outcome.
    air_drag
        Energy lost to air in both flights [J] (0 without ``air_drag``).
    """

    drop_height: float
    rebound_height: float
    impact_speed: float
    contact: ContactResult
    air_drag: float = 0.0

    @property
    def stuck(self) -> bool:
        """True when the ball stuck."""
        return not self.contact.separated


def _check_height(drop_height: float) -> None:
    if not (drop_height > 0.0 and math.isfinite(drop_height)):
        raise DomainError("drop_height", f"must be > 0 and finite, got {drop_height!r}")


def _impact_speed(model: DropModel, drop_height: float) -> float:
    if model.terminal_speed2 is None:
        return math.sqrt(2.0 * model.g * drop_height)
    return fall_with_drag(drop_height, model.g, model.terminal_speed2, model.rtol, model.method)


def _after_contact(model: DropModel, drop_height: float, v_in: float, contact: ContactResult) -> DropResult:
    """Return the drop from its contact: the rebound flight to the apex, and the energy lost to air."""
    g, m = model.g, model.mass
    air = 0.0
    if model.terminal_speed2 is not None:
        air = m * g * drop_height - 0.5 * m * v_in * v_in
    if not contact.separated:
        return DropResult(drop_height, 0.0, v_in, contact, air)
    v_out = contact.exit_speed
    if model.terminal_speed2 is None:
        rise = v_out * v_out / (2.0 * g)
    else:
        rise = rise_with_drag(v_out, g, model.terminal_speed2, model.rtol, model.method)
        air += 0.5 * m * v_out * v_out - m * g * rise
    # With the weight in contact the ball leaves from δ_end (above the surface if < 0).
    start = -contact.end_penetration if model.gravity_in_contact else 0.0
    return DropResult(drop_height, start + rise, v_in, contact, air)


def simulate_drop(model: DropModel, drop_height: float, record: bool = False) -> DropResult:
    """Simulate one drop from rest at ``drop_height`` [m] to the apex of the rebound.

    With ``record`` the contact's time series is kept (integrated with solve_ivp, :data:`SCIPY_METHOD`
    under ``"auto"``, for its dense output).
    """
    if not record:
        return simulate_drops([model], [drop_height])[0]
    _check_height(drop_height)
    v_in = _impact_speed(model, drop_height)
    contact = simulate_contact(model.scaled(v_in), model.rtol, solve_ivp_method(model.method), record=True)
    return _after_contact(model, drop_height, v_in, contact)


def simulate_drops(models: Sequence[DropModel], drop_heights: Sequence[float]) -> list[DropResult]:
    """Simulate drops (``models[i]`` from rest at ``drop_heights[i]`` [m]), the contacts of "auto" together.

    The models may differ (indenters, effects); those whose method is a solve_ivp name are integrated
    one by one.
    """
    if len(models) != len(drop_heights):
        raise DomainError("drop_heights", f"{len(drop_heights)} heights for {len(models)} models")
    for h in drop_heights:
        _check_height(h)
    speeds = [_impact_speed(m, h) for m, h in zip(models, drop_heights, strict=True)]
    scaled = [m.scaled(v) for m, v in zip(models, speeds, strict=True)]
    contacts: list[ContactResult | None] = [None] * len(models)
    together: dict[float, list[int]] = {}
    for i, m in enumerate(models):
        if m.method == AUTO_METHOD:
            together.setdefault(m.rtol, []).append(i)
        else:
            contacts[i] = simulate_contact(scaled[i], m.rtol, m.method)
    if together:
        for rtol, idx in together.items():
            for i, c in zip(idx, simulate_contacts([scaled[i] for i in idx], rtol), strict=True):
                contacts[i] = c
    return [
        _after_contact(m, h, v, c)  # type: ignore[arg-type]
        for m, h, v, c in zip(models, drop_heights, speeds, contacts, strict=True)
    ]


_ev_ground = crossing_event(0, -1)  # the falling ball reaches the surface
_ev_apex = crossing_event(1, -1)  # the rising ball stops


def fall_with_drag(drop_height: float, g: float, vt2: float, rtol: float = 1e-9, method: str = "auto") -> float:
    """Impact speed [m s^-1] of a fall from rest through ``drop_height`` with quadratic drag.

    Integrated (event **contact**: the height reaches 0) in units of h and √(2gh):
    ``dẑ/dt̂ = −v̂``, ``dv̂/dt̂ = (1 − b v̂²)/2`` with ``b = 2gh/v_t²``.
    """
    from scipy.integrate import solve_ivp

    b = 2.0 * g * drop_height / vt2

    def rhs(_t, state):
        _z, u = state.tolist()
        return [-u, 0.5 * (1.0 - b * u * u)]

    sol = solve_ivp(
        rhs, (0.0, 1e6), [1.0, 0.0], method=solve_ivp_method(method), rtol=rtol, atol=rtol * 1e-3, events=_ev_ground
    )
    if sol.t_events[0].size == 0:
        raise DomainError("drop_height", "the fall with air drag did not reach the surface")
    return float(sol.y_events[0][0][1]) * math.sqrt(2.0 * g * drop_height)


def rise_with_drag(speed: float, g: float, vt2: float, rtol: float = 1e-9, method: str = "auto") -> float:
    """Apex height [m] of a vertical launch at ``speed`` with quadratic drag.

    Integrated (event **apex**: the speed reaches 0) in units of v²/(2g) and v:
    ``dẑ/dt̂ = v̂``, ``dv̂/dt̂ = −(1 + b v̂²)/2`` with ``b = v²/v_t²``.
    """
    from scipy.integrate import solve_ivp

    if speed <= 0.0:
        return 0.0
    b = speed * speed / vt2

    def rhs(_t, state):
        _z, u = state.tolist()
        return [u, -0.5 * (1.0 + b * u * u)]

    ev = _ev_apex
    sol = solve_ivp(
        rhs, (0.0, 1e6), [0.0, 1.0], method=solve_ivp_method(method), rtol=rtol, atol=rtol * 1e-3, events=ev
    )
    return float(sol.y_events[0][0][0]) * speed * speed / (2.0 * g)


# ----------------------------------------------------------------------------------------------
# Critical height by bisection
# ----------------------------------------------------------------------------------------------


@dataclass
class CriticalSearch:
    """Result of :func:`critical_height`.

    Attributes
    ----------
    critical_height
        h_c [m]: the geometric mean of the final bracket.
    low, high
        Highest drop found to stick and lowest found to bounce [m].
    evaluations
        Drops simulated.
    estimate
        Eq 17's h_c (exact Hertz constant) used as the starting point [m].
    """

    critical_height: float
    low: float
    high: float
    evaluations: int
    estimate: float


def eq17_estimate(model: DropModel) -> float:
    """Eq 17 with the exact Hertz constant for ``model`` (α0 = 1 without ``bulk_loss``) [m]."""
    if model.adhesion is None:
        raise DomainError("adhesion", "a critical height needs the 'adhesion' effect")
    w, k, n = model.adhesion
    a0 = 1.0 if model.alpha0 is None else model.alpha0
    ln_hc = log_critical_height(
        radius=model.radius,
        mass=model.mass,
        elastic_constant=model.elastic_constant,
        alpha0=a0,
        n=n,
        kw=k * w,
        g=model.g,
        hertz_constant=HERTZ_CONSTANT_EXACT,
    )
    return math.exp(float(ln_hc))


#: Heights tried at once by the critical-height search under "auto" (one per solve_ivp drop otherwise).
SEARCH_POINTS = 15
_BRACKET_OCTAVES = 200


def critical_height(model: DropModel, tolerance: float = 1e-6, start: float | None = None) -> CriticalSearch:
    """Critical drop height of the dynamics: bracket and bisect in log h on stuck/bounces.

    Parameters
    ----------
    model
        An adhesive drop model.
    tolerance
        Stop when ``high/low − 1 <= tolerance``.
    start
        First guess [m]; default Eq 17 with the exact Hertz constant.

    Raises
    ------
    DomainError
        Without adhesion, or if no bracket is found within 2^±200 of the start.
    """
    return critical_heights([model], tolerance, None if start is None else [start])[0]


class _Search:
    """One critical-height search: the bracket first (octaves around the start), then the bisection."""

    def __init__(self, model: DropModel, start: float | None, spacing: float = 2.0) -> None:
        self.model = model
        self.spacing = spacing
        self.estimate = eq17_estimate(model)
        self.start = self.estimate if start is None else start
        self.points = SEARCH_POINTS if model.method == AUTO_METHOD else 1
        self.width = max(self.points, 2)
        self.first = -(self.width // 2)  # lowest octave of the next bracketing grid
        self.low = self.high = math.nan
        self.evals = 0

    def bracketed(self) -> bool:
        return math.isfinite(self.low)

    def done(self, tolerance: float) -> bool:
        return self.bracketed() and self.high / self.low - 1.0 <= tolerance

    def trials(self) -> np.ndarray:
        if self.bracketed():
            return self.low * (self.high / self.low) ** (np.arange(1, self.points + 1) / (self.points + 1))
        if abs(self.first) * math.log2(self.spacing) > _BRACKET_OCTAVES:
            raise DomainError("h_c", "no drop height within 2^±200 of the start at which the ball sticks and bounces")
        return self.start * self.spacing ** np.arange(self.first, self.first + self.width, dtype=float)

    def update(self, trial: np.ndarray, bounces: np.ndarray) -> None:
        self.evals += trial.size
        i = int(np.argmax(bounces)) if bounces.any() else trial.size  # the first height that bounces
        if self.bracketed():
            self.low = float(trial[i - 1]) if i > 0 else self.low
            self.high = float(trial[i]) if i < trial.size else self.high
        elif 0 < i < trial.size:
            self.low, self.high = float(trial[i - 1]), float(trial[i])
        else:  # all bounce (look lower) or all stick (look higher), one octave of overlap
            self.first += -(self.width - 1) if i == 0 else self.width - 1

    def result(self) -> CriticalSearch:
        return CriticalSearch(math.sqrt(self.low * self.high), self.low, self.high, self.evals, self.estimate)


def _bounces(models: Sequence[DropModel], heights: list[float], compiled: bool) -> np.ndarray:
    """Tell whether each drop bounces: :func:`reboundfit.simulation.kernel.outcomes` when it can."""
    if all(kernel.qualifies(m) for m in models):
        return kernel.outcomes(models, heights, compiled)[1]
    return np.array([not d.stuck for d in simulate_drops(models, heights)])


def critical_heights(
    models: Sequence[DropModel],
    tolerance: float = 1e-6,
    starts: Sequence[float] | None = None,
    spacing: float = 2.0,
    compiled: bool = False,
) -> list[CriticalSearch]:
    """Find the critical heights of several models, their searches run in lockstep.

    Each round simulates the trial heights of every unfinished search together: under ``"auto"``
    :data:`SEARCH_POINTS` heights per search (each round keeps a sixteenth of the bracket), with a
    solve_ivp method one (a plain bisection).  See :func:`critical_height`.  The first round tries
    ``start·spacing^k`` (k = −7 … 7 under ``"auto"``), moving by 14 ratios while it finds no bracket:
    a ratio closer to 1 for a good start (a warm start) saves a round per factor 16.  With ``compiled``
    the receding contacts take numba's kernel when it is installed
    (:func:`reboundfit.simulation.kernel.outcomes`): worth its import and cache load (about 0.9 s of
    CPU) only over tens of thousands of drops, as in the dynamics fit.
    """
    return critical_heights_and_rebounds(models, tolerance, starts, spacing, compiled)[0]


def critical_heights_and_rebounds(
    models: Sequence[DropModel],
    tolerance: float = 1e-6,
    starts: Sequence[float] | None = None,
    spacing: float = 2.0,
    compiled: bool = False,
    drops: tuple[Sequence[DropModel], Sequence[float]] = ((), ()),
) -> tuple[list[CriticalSearch], np.ndarray]:
    """Run :func:`critical_heights` and simulate ``drops`` (models, heights [m]) in its first round.

    Returns the searches and the drops' rebound heights h' [m] (0 when stuck): one batch fewer than
    simulating them apart.  The drops' models must be of the kind of
    :func:`reboundfit.simulation.kernel.qualifies`, as must ``models`` when there are drops.
    """
    if not spacing > 1.0:
        raise DomainError("spacing", f"must be > 1, got {spacing!r}")
    searches = [_Search(m, None if starts is None else starts[i], spacing) for i, m in enumerate(models)]
    extra_models, extra_heights = list(drops[0]), [float(h) for h in drops[1]]
    rebounds = np.zeros(0)
    while True:
        live = [s for s in searches if not s.done(tolerance)]
        if not live:
            return [s.result() for s in searches], rebounds
        trials = [s.trials() for s in live]
        flat_models = [s.model for s, t in zip(live, trials, strict=True) for _ in t]
        heights = [float(h) for t in trials for h in t]
        if extra_models:
            hp, sep = kernel.outcomes(flat_models + extra_models, heights + extra_heights, compiled)
            bounces, rebounds = sep[: len(heights)], hp[len(heights) :]
            extra_models, extra_heights = [], []
        else:
            bounces = _bounces(flat_models, heights, compiled)
        k = 0
        for s, t in zip(live, trials, strict=True):
            s.update(t, bounces[k : k + t.size])
            k += t.size
