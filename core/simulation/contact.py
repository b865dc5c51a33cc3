"""All the contacts of a scene integrated together (the default, ``method = "auto"``).

Without the weight in contact the Hertz loading is exact (``x_t = 1`` after
:data:`~reboundfit.simulation.contact.LOADING_TIME`), so is the Hertz unloading of a talc
drop, and the pinned unloading is exact anyway.  What is left -- the receding contact of the
adhesive drops, and the Hertz phases when gravity acts in contact -- is integrated for every drop
at once by :func:`reboundfit.simulation.contact.integrate` in the same variables and Sundman
time as :mod:`reboundfit.simulation.contact` (vectorised twins of its right-hand sides).

A ``viscoelastic_loss`` contact has no exact phase: its loading and unloading (or, with adhesion, its
receding contact from the turnaround) are integrated together too, with the force
``g = z(z² + c y)`` carried as a state so that "F returns to zero" is an event on a component.

A Dormand–Prince 5(4) integrator vectorised across drops, with per-drop step control and events.

``solve_ivp`` spends about 90 % of a drop's time in its own Python per step.  Here every drop of a
batch takes its step at once: the right-hand side is evaluated on arrays of shape ``(states, drops)``,
each drop keeps its own step size, error norm (scipy's: RMS of ``err/(atol + rtol·max(|y|, |y_new|))``)
and acceptance, and a drop leaves the batch at its first terminal event.  The event is located by
re-taking the crossing step with the step size found by an Illinois (regula falsi) iteration on the
event component, so the state at the event has the integrator's own accuracy (no interpolant).

What a contact produces, and the phases of it that are solved exactly.

Shared by the two integrators of the receding contact (:mod:`reboundfit.simulation.contact`,
one drop per ``solve_ivp`` call, and :mod:`reboundfit.simulation.contact`, all the drops of a
scene at once).  Scaled units as in :func:`reboundfit.simulation.effects.scaled_contact`:
``x = δ/δ_s``, ``y = δ'/v``, ``s = t v/δ_s``, ``α = a/√(Rδ_s)``, energies in units of ``½Mv²``.

One contact per ``solve_ivp`` call: the reference integrator, and the one that records time series.

The phases (see :mod:`reboundfit.simulation.dynamics`): Hertz loading in ``z = √x`` with the regularised
time ``ds/dσ = z`` (a polynomial field; event **turnaround** ``y = 0``); Hertz unloading without
adhesion (events **separation** ``z = 0`` and, with gravity, **stuck**); the pinned unloading, solved
exactly (:func:`reboundfit.simulation.contact.pinned_phase`); the receding contact in the Sundman
time ``dt/dσ = 1/(1 + V̂)`` (events **separation** ``α = 0`` and **stuck**).  Any solve_ivp method;
``dense_output`` feeds the recorder of ``--out`` time series.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from reboundfit.diagnostics import DomainError
from reboundfit.simulation import effects as fx
from reboundfit.units import HERTZ_HALF_TIME_FACTOR

#: ``rhs(y, p)`` with ``y`` of shape (states, drops) and ``p`` the per-drop parameter rows (params, drops).
Rhs = Callable[[np.ndarray, np.ndarray], np.ndarray]

# Dormand–Prince 5(4) tableau (as in scipy's RK45).
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
)
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])

_MAX_STEPS = 100_000
_EVENT_ITERATIONS = 30


@dataclass(frozen=True)
class Event:
    """A terminal event: ``y[index]`` crosses 0 going in ``direction`` (−1 down, +1 up)."""

    index: int
    direction: int


@dataclass
class BatchSolution:
    """Where each drop of a batch stopped.

    Attributes
    ----------
    y
        State at the event, shape (states, drops).
    event
        Index (into the ``events`` given) of the event that ended each drop.
    nfev
        Right-hand-side evaluations each drop took part in.
    """

    y: np.ndarray
    event: np.ndarray
    nfev: np.ndarray


def _step(rhs: Rhs, y: np.ndarray, f0: np.ndarray, h: np.ndarray, p: np.ndarray):
    """One DP5(4) step of size ``h`` (per drop): new state, its derivative, and the error vector."""
    k = [f0]
    for row in _A[1:]:
        dy = sum(a * kk for a, kk in zip(row, k, strict=False) if a != 0.0)
        k.append(rhs(y + h * dy, p))
    y_new = y + h * sum(b * kk for b, kk in zip(_B, k, strict=True) if b != 0.0)
    f_new = rhs(y_new, p)
    k.append(f_new)
    err = h * sum(e * kk for e, kk in zip(_E, k, strict=True) if e != 0.0)
    return y_new, f_new, err


def _error_norm(err: np.ndarray, y: np.ndarray, y_new: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
    return np.sqrt(np.mean((err / scale) ** 2, axis=0))


def _first_event(events: Sequence[Event], y: np.ndarray, y_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(crossed, which): per drop, whether a terminal event is crossed in the step, and the earliest one."""
    frac = np.full(y.shape[1], np.inf)
    which = np.full(y.shape[1], -1)
    for i, ev in enumerate(events):
        a, b = y[ev.index], y_new[ev.index]
        if ev.direction < 0:
            hit = (a > 0.0) & (b <= 0.0)
        else:
            hit = (a < 0.0) & (b >= 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(hit, a / (a - b), np.inf)
        better = f < frac
        frac = np.where(better, f, frac)
        which = np.where(better, i, which)
    return which >= 0, which


def _locate(rhs: Rhs, y: np.ndarray, f0: np.ndarray, h: np.ndarray, p: np.ndarray, index: np.ndarray, tol: float):
    """Return the state where ``y[index]`` reaches 0 inside the step ``h`` (Illinois iteration on the step size)."""
    cols = np.arange(y.shape[1])
    lo = np.zeros_like(h)
    hi = h.copy()
    g_lo = y[index, cols]
    y_hi, _, _ = _step(rhs, y, f0, hi, p)
    g_hi = y_hi[index, cols]
    best = y_hi
    nfev = 6
    side = np.zeros(h.size, dtype=int)
    for _ in range(_EVENT_ITERATIONS):
        trial = lo - g_lo * (hi - lo) / (g_hi - g_lo)
        trial = np.where(np.isfinite(trial) & (trial > lo) & (trial < hi), trial, 0.5 * (lo + hi))
        y_t, _, _ = _step(rhs, y, f0, trial, p)
        nfev += 6
        g = y_t[index, cols]
        best = y_t
        if np.all(np.abs(g) <= tol):
            break
        same = np.sign(g) == np.sign(g_lo)
        # Illinois: halve the stale end's value when the same end is kept twice.
        lo, g_lo_new = np.where(same, trial, lo), np.where(same, g, g_lo)
        hi, g_hi_new = np.where(same, hi, trial), np.where(same, g_hi, g)
        g_hi_new = np.where(same & (side == 1), 0.5 * g_hi_new, g_hi_new)
        g_lo_new = np.where(~same & (side == -1), 0.5 * g_lo_new, g_lo_new)
        side = np.where(same, 1, -1)
        g_lo, g_hi = g_lo_new, g_hi_new
    best[index, cols] = 0.0
    return best, nfev


def integrate(
    rhs: Rhs,
    y0: np.ndarray,
    params: np.ndarray,
    events: Sequence[Event],
    rtol: float,
    atol: float,
    first_step: float = 1e-2,
) -> BatchSolution:
    """Integrate every drop of a batch from ``y0`` to its first terminal event.

    Parameters
    ----------
    rhs
        Vectorised right-hand side ``rhs(y, p)``.
    y0
        Initial states, shape (states, drops).
    params
        Per-drop parameters, shape (params, drops); passed to ``rhs`` for the drops still running.
    events
        Terminal events; every drop must reach one.
    rtol, atol
        Tolerances (as in solve_ivp).
    first_step
        Initial step [the independent variable's unit].

    Raises
    ------
    DomainError
        If a drop reaches no event within the step limit or its step size underflows.
    """
    y0 = np.asarray(y0, dtype=float)
    n = y0.shape[1]
    out_y = np.empty_like(y0)
    out_event = np.full(n, -1)
    out_nfev = np.zeros(n, dtype=int)
    live = np.arange(n)
    y = y0.copy()
    p = np.asarray(params, dtype=float)
    f = rhs(y, p)
    h = np.full(n, first_step)
    fev = 1
    for _ in range(_MAX_STEPS):
        if live.size == 0:
            return BatchSolution(out_y, out_event, out_nfev)
        y_new, f_new, err = _step(rhs, y, f, h, p)
        fev += 6
        norm = _error_norm(err, y, y_new, rtol, atol)
        ok = norm <= 1.0
        with np.errstate(divide="ignore"):
            factor = np.clip(0.9 * norm**-0.2, 0.2, 10.0)
        crossed, which = _first_event(events, y, y_new)
        crossed &= ok
        if crossed.any():
            c = np.flatnonzero(crossed)
            index = np.array([events[i].index for i in which[c]])
            y_e, extra = _locate(rhs, y[:, c], f[:, c], h[c], p[:, c], index, tol=1e-3 * rtol)
            out_y[:, live[c]] = y_e
            out_event[live[c]] = which[c]
            out_nfev[live[c]] = fev + extra
        y = np.where(ok, y_new, y)
        f = np.where(ok, f_new, f)
        h = h * np.where(ok, factor, np.minimum(factor, 1.0))
        if np.any(h < 1e-14):
            raise DomainError("dynamics", "the step size underflowed before the contact ended")
        keep = ~crossed
        if not keep.all():
            live, y, f, h, p = live[keep], y[:, keep], f[:, keep], h[keep], p[:, keep]
    raise DomainError("dynamics", f"the contact did not end within {_MAX_STEPS} steps")


#: Scaled duration of the Hertz loading without gravity, ``∫₀¹ dx/√(1 − x^(5/2))`` (half of 2.9432).
LOADING_TIME: float = HERTZ_HALF_TIME_FACTOR


@dataclass
class TimeSeries:
    """Contact history of one drop, SI (columns of the ``--out`` time series CSV).

    Attributes
    ----------
    columns
        Column name (with unit suffix) → list of values.
    phases
        ``(phase name, start time [s])`` in order.
    phase
        Phase name of each row.
    """

    columns: dict[str, list[float]]
    phases: list[tuple[str, float]]
    phase: list[str]


@dataclass
class ContactResult:
    """Outcome of one contact, SI.

    Attributes
    ----------
    separated
        False when the ball stuck.
    exit_speed
        Upward speed at separation [m s^-1] (0 when stuck).
    contact_time
        Duration of the contact [s] (``None`` when stuck).
    max_penetration, max_contact_radius
        δ_max [m], a_max [m] (at the turnaround).
    end_penetration
        δ at separation (or where the ball stuck) [m]; negative = above the undeformed surface.
    energy
        kinetic_in_J, kinetic_out_J, bulk_loss_J, crack_drag_J, interface_work_J,
        elastic_stored_J, gravity_work_J, residual_J, and viscous_loss_J with ``viscoelastic_loss``.
    nfev
        Right-hand-side evaluations (0 for phases solved exactly).
    end_phase
        Phase in which the contact ended.
    """

    separated: bool
    exit_speed: float
    contact_time: float | None
    max_penetration: float
    max_contact_radius: float
    end_penetration: float
    energy: dict[str, float]
    nfev: int
    end_phase: str
    series: TimeSeries | None = None


@dataclass(frozen=True)
class Turnaround:
    """State at maximum penetration (scaled): ``x_t``, ``s_t`` and the bulk loss of the switch of modulus."""

    x: float
    s: float
    bulk: float

    @property
    def alpha(self) -> float:
        """Scaled contact radius at the turnaround, ``α_t = √x_t`` (Hertz loading)."""
        return math.sqrt(self.x)


def turnaround(sc: fx.ScaledContact, z_t: float, s_t: float) -> Turnaround:
    """Return the turnaround from the loading's end ``z_t = √x_t``, ``s_t``; bulk loss ``(1 − r) x_t^(5/2)``."""
    x_t = z_t * z_t
    return Turnaround(x_t, s_t, (1.0 - sc.ratio) * x_t * x_t * z_t)


def exact_loading(sc: fx.ScaledContact) -> Turnaround:
    """Hertz loading without gravity: ``x_t = 1`` by the choice of δ_s, after :data:`LOADING_TIME`."""
    return turnaround(sc, 1.0, LOADING_TIME)


@dataclass(frozen=True)
class Pinned:
    """The pinned unloading, a harmonic oscillator about ``x_eq`` (solved exactly).

    Attributes
    ----------
    stuck
        The ball turns back before G reaches w (it sticks with the edge pinned).
    x_eq, amp, omega
        Centre, amplitude and angular frequency of the oscillation.
    duration
        Scaled time to depinning (or to the turn back when stuck).
    x, y
        State at depinning (or where it turned back).
    """

    stuck: bool
    x_eq: float
    amp: float
    omega: float
    duration: float
    x: float
    y: float


def pinned_phase(sc: fx.ScaledContact, t: Turnaround) -> Pinned:
    """Solve the pinned unloading: ``P = K_u(3aδ/2 − a³/(2R))`` is linear in δ at fixed a = a_max."""
    adh = sc.adhesion
    assert adh is not None
    alpha_t = t.alpha
    omega = math.sqrt(1.875 * sc.ratio * alpha_t)
    x_eq = alpha_t * alpha_t / 3.0 + sc.gravity / omega**2
    amp = t.x - x_eq
    gap = math.sqrt(alpha_t * adh.w_hat)  # x_t − x at depinning (G = w)
    x_d = t.x - gap
    if x_d - x_eq <= -amp:
        return Pinned(True, x_eq, amp, omega, math.pi / omega, x_eq - amp, 0.0)
    tau = 2.0 * math.asin(math.sqrt(gap / (2.0 * amp))) / omega
    y_d = -omega * math.sqrt(gap * (amp + (x_d - x_eq)))
    return Pinned(False, x_eq, amp, omega, tau, x_d, y_d)


@dataclass(frozen=True)
class ContactEnd:
    """How a contact ended (scaled): state, stored elastic energy, the crack's and the viscous losses."""

    separated: bool
    y: float
    x: float
    s: float
    elastic: float
    drag: float
    interface: float
    phase: str
    viscous: float = 0.0


def finish_contact(
    sc: fx.ScaledContact, t: Turnaround, end: ContactEnd, nfev: int, series: TimeSeries | None = None
) -> ContactResult:
    """Return the SI :class:`ContactResult` with its energy balance (the residual measures the integration)."""
    sep = end.separated
    visc = end.viscous
    ke_out = end.y * end.y if sep else 0.0
    stored = 0.0 if sep else end.elastic
    gravity = 2.0 * sc.gravity * end.x
    e = sc.energy
    energy = {
        "kinetic_in_J": e,
        "kinetic_out_J": ke_out * e,
        "bulk_loss_J": t.bulk * e,
        "crack_drag_J": end.drag * e,
        "interface_work_J": end.interface * e,
        "elastic_stored_J": stored * e,
        "gravity_work_J": gravity * e,
        "residual_J": (1.0 - ke_out - t.bulk - end.drag - end.interface - stored - visc + gravity) * e,
    }
    if sc.damping > 0.0:
        energy["viscous_loss_J"] = visc * e
    return ContactResult(
        separated=sep,
        exit_speed=-end.y * sc.speed if sep else 0.0,
        contact_time=end.s * sc.time if sep else None,
        max_penetration=t.x * sc.length,
        max_contact_radius=t.alpha * sc.radius_scale,
        end_penetration=end.x * sc.length,
        energy=energy,
        nfev=nfev,
        end_phase=end.phase,
        series=series,
    )


def exact_hertz_unloading(sc: fx.ScaledContact, t: Turnaround) -> ContactEnd:
    """Hertz unloading without gravity or adhesion: ``y_out² = r x_t^(5/2)``, time ``LOADING_TIME·x_t^(-1/4)/√r``.

    The unloading field is the loading one with time scaled by √r (and x_t = 1 without gravity).
    """
    r = sc.ratio
    y = -math.sqrt(r * t.x * t.x * math.sqrt(t.x))
    return ContactEnd(True, y, 0.0, t.s + LOADING_TIME * t.x**-0.25 / math.sqrt(r), 0.0, 0.0, 0.0, "unloading")


def pinned_stuck_end(sc: fx.ScaledContact, t: Turnaround, p: Pinned) -> ContactEnd:
    """Return the end of a contact that sticks while pinned."""
    u_el = fx.scaled_elastic_energy(sc.ratio, t.alpha, p.x)
    return ContactEnd(False, 0.0, p.x, t.s + p.duration, u_el, 0.0, 0.0, "pinned")


def viscous_hertz_end(separated: bool, z: float, y: float, s: float, dissipated: float) -> ContactEnd:
    """End of a non-adhesive viscoelastic contact at F = 0 (or stuck under its weight).

    At separation the surface still holds the Hertz energy ``x_e^(5/2)`` (δ_end > 0); it recovers
    freely (``x + c·y = 0``), its dissipative force doing the work ``∫ (5/4)x^(3/2) dx = x_e^(5/2)``,
    which is added to the viscous loss.
    """
    x = z * z
    u_el = x * x * abs(z)
    if separated:
        return ContactEnd(True, y, x, s, 0.0, 0.0, 0.0, "unloading", dissipated + u_el)
    return ContactEnd(False, y, x, s, u_el, 0.0, 0.0, "unloading", dissipated)


_SPAN = 1e3  # generous σ span of a phase (a phase lasts ~1-10 in σ units)


def _atol(rtol: float) -> float:
    # Every state is O(1) in the scaled units, so the absolute tolerance equals rtol.
    return rtol


# ----------------------------------------------------------------------------------------------
# Right-hand sides (plain floats and math: no numpy per call)
# ----------------------------------------------------------------------------------------------


def _hertz_rhs(ratio: float, gamma: float):
    """Loading/unloading Hertz field in (z, y, s) with ds/dσ = z."""
    c = -1.25 * ratio
    if gamma == 0.0:

        def rhs(_t, state):
            z, u, _s = state.tolist()
            return [0.5 * u, c * z * z * z * z, z]

    else:

        def rhs(_t, state):
            z, u, _s = state.tolist()
            return [0.5 * u, z * (c * z * z * z + gamma), z]

    return rhs


def viscous_hertz_rhs(damping: float, gamma: float):
    """Viscoelastic Hertz field in (z, y, s, D_viscous) with ds/dσ = z (``viscoelastic_loss`` only).

    ``dz/dσ = y/2``, ``dy/dσ = z(−(5/4)z(z² + c y) + γ)``, ``dD/dσ = (5/2) c z² y²`` (the power of the
    dissipative force ``(5/4)c√x·y``), ``ds/dσ = z``.  Built only for viscoelastic drops (tested).
    """
    c = damping

    def rhs(_t, state):
        z, u, _s, _d = state.tolist()
        return [0.5 * u, z * (-1.25 * z * (z * z + c * u) + gamma), z, 2.5 * c * z * z * u * u]

    return rhs


def _force_zero(damping: float):
    """Event: the viscoelastic force ``∝ z(z² + c y)`` returns to zero on the way out (δ > 0 when c > 0)."""

    def event(_t, state):
        z, u = state[0], state[1]
        return z * (z * z + damping * u)

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = -1  # type: ignore[attr-defined]
    return event


def receding_rhs(sc: fx.ScaledContact):
    """Receding JKR contact in (x, y, α, s, D_drag, D_interface) with the Sundman time dt/dσ = 1/(1+V̂).

    With ``viscoelastic_loss`` a seventh state D_viscous and the dissipative force ``(5/4)c α y`` of the
    contact stiffness at fixed a (see :mod:`reboundfit.simulation.effects`).  Built only for adhesive
    drops (a talc drop never calls it; tested).
    """
    adh = sc.adhesion
    assert adh is not None
    w_hat, ln_speed, ln_wk, inv_n, ln_cap = adh.w_hat, adh.ln_speed, adh.ln_wk, adh.inv_n, adh.ln_cap
    force = -0.625 * sc.ratio
    gamma = sc.gravity
    ce = 1.875 * sc.ratio
    exp = math.exp
    if math.isfinite(ln_cap):
        e_cap = exp(-ln_cap) if ln_cap > 0 else 1.0 / exp(ln_cap)
        lam0, phi0 = e_cap / (1.0 + e_cap), 1.0 / (1.0 + e_cap)
    else:
        lam0, phi0 = 0.0, 1.0
    c = sc.damping
    if c > 0.0:
        plain = _receding_core(sc, w_hat, ln_speed, ln_wk, inv_n, ln_cap, force, gamma, ce, lam0, phi0)

        def viscous(_t, state):
            u, al = state[1], state[2]
            out = plain(_t, state[:6])
            lam = out[3]
            if al > 0.0:
                out[1] -= lam * 1.25 * c * al * u
                out.append(lam * 2.5 * c * al * u * u)
            else:
                out.append(0.0)
            return out

        return viscous
    return _receding_core(sc, w_hat, ln_speed, ln_wk, inv_n, ln_cap, force, gamma, ce, lam0, phi0)


def _receding_core(sc, w_hat, ln_speed, ln_wk, inv_n, ln_cap, force, gamma, ce, lam0, phi0):
    """Return the receding field of :func:`receding_rhs` without the viscous term (six states)."""
    log, exp = math.log, math.exp

    def rhs(_t, state):
        x, u, al, _s, _dd, _di = state.tolist()
        if al > 0.0:
            q = al * al - x
            drive = q * q - al * w_hat  # α(Ĝ − ŵ)
            if drive > 0.0:
                lv = ln_speed + (log(drive) - log(al) - ln_wk) * inv_n
                if lv > ln_cap:
                    lv = ln_cap
                if lv > 0.0:
                    e = exp(-lv)
                    lam = e / (1.0 + e)
                    phi = 1.0 / (1.0 + e)
                else:
                    e = exp(lv)
                    lam = 1.0 / (1.0 + e)
                    phi = e * lam
            else:
                drive, lam, phi = 0.0, 1.0, 0.0
            f = force * (3.0 * al * x - al * al * al) + gamma
            return [lam * u, lam * f, -phi, lam, ce * drive * phi, ce * al * w_hat * phi]
        # α ≤ 0 only inside the step that crosses the separation event: continue the α → 0 limit.
        return [lam0 * u, lam0 * gamma, -phi0, lam0, ce * x * x * phi0, 0.0]

    return rhs


def crossing_event(index: int, direction: int):
    """Return a terminal solve_ivp event: ``state[index]`` crosses 0 in ``direction``."""

    def event(_t, state):
        return state[index]

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = direction  # type: ignore[attr-defined]
    return event


_ev_turnaround = crossing_event(1, -1)  # velocity reaches 0: maximum penetration
_ev_stuck = crossing_event(1, 1)  # the ball moves back in while still attached
_ev_hertz_separation = crossing_event(0, -1)  # penetration returns to 0
_ev_crack_separation = crossing_event(2, -1)  # the scaled contact radius α reaches 0


def simulate_contact(
    sc: fx.ScaledContact, rtol: float = 1e-9, method: str = "DOP853", record: bool = False, samples: int = 200
) -> ContactResult:
    """Integrate one contact from the impact to separation or sticking with ``solve_ivp``.

    Parameters
    ----------
    sc
        The dimensionless contact (:func:`reboundfit.simulation.effects.scaled_contact`).
    rtol
        Relative tolerance (absolute tolerance = rtol on the O(1) scaled states).
    method
        solve_ivp method.
    record
        Also return the time series (``samples`` points per phase).
    """
    from scipy.integrate import solve_ivp

    opts = {"method": method, "rtol": rtol, "atol": _atol(rtol), "dense_output": record}
    r, gamma = sc.ratio, sc.gravity
    series = _Recorder(sc, samples) if record else None

    if sc.damping > 0.0:
        return _viscous_contact(sc, opts, series)

    # 1. Loading (Hertz, modulus K_l).
    load = solve_ivp(_hertz_rhs(1.0, gamma), (0.0, _SPAN), [0.0, 1.0, 0.0], events=_ev_turnaround, **opts)
    nfev = load.nfev
    if load.status != 1 or load.t_events[0].size == 0:
        raise DomainError("dynamics", f"loading did not reach the turnaround ({load.message})")
    z_t, _, s_t = (float(c) for c in load.y_events[0][0])
    t = turnaround(sc, z_t, s_t)
    if series is not None:
        series.hertz("loading", load, 1.0, 0.0, load.t_events[0][0])

    def done(end: ContactEnd) -> ContactResult:
        return finish_contact(sc, t, end, nfev, None if series is None else series.result())

    if sc.adhesion is None:
        # 2. Unloading without adhesion (Hertz, modulus K_u).
        events = [_ev_hertz_separation, _ev_stuck] if gamma > 0.0 else [_ev_hertz_separation]
        un = solve_ivp(_hertz_rhs(r, gamma), (0.0, _SPAN), [z_t, 0.0, s_t], events=events, **opts)
        nfev += un.nfev
        if un.status != 1:
            raise DomainError("dynamics", f"unloading did not end ({un.message})")
        separated = un.t_events[0].size > 0
        k = 0 if separated else 1
        z_e, y_e, s_e = (float(c) for c in un.y_events[k][0])
        if series is not None:
            series.hertz("unloading", un, r, t.bulk, un.t_events[k][0])
        x_e = 0.0 if separated else z_e * z_e
        return done(ContactEnd(separated, y_e, x_e, s_e, r * z_e**4 * abs(z_e), 0.0, 0.0, "unloading"))

    # 3. Pinned unloading: an exact harmonic oscillator about x_eq.
    p = pinned_phase(sc, t)
    if series is not None:
        series.pinned(t.alpha, p.x_eq, p.amp, p.omega, s_t, p.duration, t.bulk)
    if p.stuck:
        return done(pinned_stuck_end(sc, t, p))

    # 4. Receding contact with the Sundman time.
    y0 = [p.x, p.y, t.alpha, s_t + p.duration, 0.0, 0.0]
    rec = solve_ivp(receding_rhs(sc), (0.0, _SPAN), y0, events=[_ev_crack_separation, _ev_stuck], **opts)
    nfev += rec.nfev
    if rec.status != 1:
        raise DomainError("dynamics", f"the receding contact did not end ({rec.message})")
    separated = rec.t_events[0].size > 0
    k = 0 if separated else 1
    x_e, y_e, al_e, s_e, drag, iface = (float(c) for c in rec.y_events[k][0])
    if series is not None:
        series.receding(rec, t.bulk, rec.t_events[k][0], rec.y_events[k][0], separated)
    u_el = fx.scaled_elastic_energy(r, max(al_e, 0.0), x_e)
    return done(ContactEnd(separated, y_e, x_e, s_e, u_el, drag, iface, "receding"))


def _viscous_contact(sc: fx.ScaledContact, opts: dict, series: _Recorder | None) -> ContactResult:
    """Return a ``viscoelastic_loss`` contact.

    Viscous Hertz loading, then the viscous Hertz unloading to F = 0 or, with adhesion, the viscous receding contact
    from the turnaround (its pinned part included).
    """
    from scipy.integrate import solve_ivp

    c, gamma = sc.damping, sc.gravity
    field = viscous_hertz_rhs(c, gamma)
    load = solve_ivp(field, (0.0, _SPAN), [0.0, 1.0, 0.0, 0.0], events=_ev_turnaround, **opts)
    nfev = load.nfev
    if load.status != 1 or load.t_events[0].size == 0:
        raise DomainError("dynamics", f"loading did not reach the turnaround ({load.message})")
    z_t, _, s_t, d_t = (float(q) for q in load.y_events[0][0])
    t = turnaround(sc, z_t, s_t)
    if series is not None:
        series.viscous_hertz("loading", load, load.t_events[0][0])

    def done(end: ContactEnd) -> ContactResult:
        return finish_contact(sc, t, end, nfev, None if series is None else series.result())

    if sc.adhesion is None:
        events = [_force_zero(c), _ev_stuck] if gamma > 0.0 else [_force_zero(c)]
        un = solve_ivp(field, (0.0, _SPAN), [z_t, 0.0, s_t, d_t], events=events, **opts)
        nfev += un.nfev
        if un.status != 1:
            raise DomainError("dynamics", f"unloading did not end ({un.message})")
        separated = un.t_events[0].size > 0
        k = 0 if separated else 1
        z_e, y_e, s_e, d_e = (float(q) for q in un.y_events[k][0])
        if series is not None:
            series.viscous_hertz("unloading", un, un.t_events[k][0])
        return done(viscous_hertz_end(separated, z_e, y_e, s_e, d_e))

    y0 = [t.x, 0.0, t.alpha, s_t, 0.0, 0.0, d_t]
    rec = solve_ivp(receding_rhs(sc), (0.0, _SPAN), y0, events=[_ev_crack_separation, _ev_stuck], **opts)
    nfev += rec.nfev
    if rec.status != 1:
        raise DomainError("dynamics", f"the receding contact did not end ({rec.message})")
    separated = rec.t_events[0].size > 0
    k = 0 if separated else 1
    x_e, y_e, al_e, s_e, drag, iface, visc = (float(q) for q in rec.y_events[k][0])
    if series is not None:
        series.receding(rec, 0.0, rec.t_events[k][0], rec.y_events[k][0], separated)
    u_el = fx.scaled_elastic_energy(1.0, max(al_e, 0.0), x_e)
    return done(ContactEnd(separated, y_e, x_e, s_e, u_el, drag, iface, "receding", visc))


# ----------------------------------------------------------------------------------------------
# Recording (only for single drops written with --out)
# ----------------------------------------------------------------------------------------------


class _Recorder:
    """Collects the SI time series of a contact, phase by phase."""

    def __init__(self, sc: fx.ScaledContact, samples: int) -> None:
        self.sc = sc
        self.n = max(int(samples), 2)
        self.cols: dict[str, list[float]] = {
            k: []
            for k in (
                "time_s",
                "penetration_m",
                "contact_radius_m",
                "force_N",
                "kinetic_J",
                "elastic_J",
                "bulk_loss_J",
                "crack_drag_J",
                "interface_work_J",
                "gravity_work_J",
                "residual_J",
            )
        }
        if sc.damping > 0.0:
            self.cols["viscous_loss_J"] = []
        self.phases: list[tuple[str, float]] = []
        self.phase: list[str] = []

    def _row(self, s, x, alpha, p_hat, ke, u_el, bulk, drag, iface, visc=0.0):
        sc = self.sc
        self.phase.append(self.phases[-1][0])
        gw = 2.0 * sc.gravity * x
        res = 1.0 - ke - u_el - bulk - drag - iface - visc + gw
        if sc.damping > 0.0:
            self.cols["viscous_loss_J"].append(float(visc * sc.energy))
        for key, val in (
            ("time_s", s * sc.time),
            ("penetration_m", x * sc.length),
            ("contact_radius_m", alpha * sc.radius_scale),
            ("force_N", p_hat * sc.force),
            ("kinetic_J", ke * sc.energy),
            ("elastic_J", u_el * sc.energy),
            ("bulk_loss_J", bulk * sc.energy),
            ("crack_drag_J", drag * sc.energy),
            ("interface_work_J", iface * sc.energy),
            ("gravity_work_J", gw * sc.energy),
            ("residual_J", res * sc.energy),
        ):
            self.cols[key].append(float(val))

    def hertz(self, name, sol, ratio, bulk, sigma_end):
        for i, sig in enumerate(np.linspace(0.0, sigma_end, self.n)):
            z, u, s = sol.sol(sig)
            z = max(float(z), 0.0)
            if i == 0:
                self.phases.append((name, float(s) * self.sc.time))
            self._row(s, z * z, z, 1.25 * ratio * z**3, u * u, ratio * z**5, bulk, 0.0, 0.0)

    def viscous_hertz(self, name, sol, sigma_end):
        c = self.sc.damping
        for i, sig in enumerate(np.linspace(0.0, sigma_end, self.n)):
            z, u, s, d = (float(q) for q in sol.sol(sig))
            z = max(z, 0.0)
            if i == 0:
                self.phases.append((name, s * self.sc.time))
            self._row(s, z * z, z, 1.25 * z * (z * z + c * u), u * u, z**5, 0.0, 0.0, 0.0, d)

    def pinned(self, alpha, x_eq, amp, omega, s0, duration, bulk):
        r = self.sc.ratio
        self.phases.append(("pinned", s0 * self.sc.time))
        for tau in np.linspace(0.0, duration, self.n):
            x = x_eq + amp * math.cos(omega * tau)
            y = -amp * omega * math.sin(omega * tau)
            p_hat = 0.625 * r * (3.0 * alpha * x - alpha**3)
            self._row(s0 + tau, x, alpha, p_hat, y * y, fx.scaled_elastic_energy(r, alpha, x), bulk, 0.0, 0.0)

    def receding(self, sol, bulk, sigma_end, end_state, separated):
        r, c = self.sc.ratio, self.sc.damping
        last = self.n - 1
        for i, sig in enumerate(np.linspace(0.0, sigma_end, self.n)):
            # The last row is the event's own state: the dense output only interpolates it, and at a
            # separation the contact radius is zero by the event's definition, not to rounding.
            state = end_state if i == last else sol.sol(sig)
            x, u, al, s, drag, iface, *visc = (float(q) for q in state)
            al = 0.0 if i == last and separated else max(al, 0.0)
            if i == 0:
                self.phases.append(("receding", s * self.sc.time))
            p_hat = 0.625 * r * (3.0 * al * x - al**3) + 1.25 * c * al * u
            u_el = fx.scaled_elastic_energy(r, al, x)
            self._row(s, x, al, p_hat, u * u, u_el, bulk, drag, iface, visc[0] if visc else 0.0)

    def result(self) -> TimeSeries:
        return TimeSeries(self.cols, self.phases, self.phase)


#: The integrator runs at ``TOL_FACTOR × rtol``: a DP5(4) pair's global error is a larger multiple of its
#: local tolerance than DOP853's; with 0.25 the energy residual and |Δh'| stay within a few rtol (tested).
TOL_FACTOR = 0.25
_TURNAROUND = (Event(1, -1),)
_HERTZ_END = (Event(0, -1), Event(1, 1))  # separation, stuck
_RECEDING_END = (Event(2, -1), Event(1, 1))  # separation (α = 0), stuck
_VISCOUS_END = (Event(4, -1), Event(1, 1))  # F = 0 (the contact ends), stuck


def _hertz_field(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(z, y, s) with ds/dσ = z; p rows: −(5/4)r, γ."""
    z, u = y[0], y[1]
    return np.stack((0.5 * u, z * (p[0] * z * z * z + p[1]), z))


def _receding_params(scs: Sequence[fx.ScaledContact]) -> np.ndarray:
    """Rows: ŵ, ln_speed, ln(ŵk), 1/n, ln cap, −(5/8)r, γ, (15/8)r, λ0 (1/(1+V̂) at the cap, for α ≤ 0)."""
    rows = []
    for sc in scs:
        a = sc.adhesion
        assert a is not None
        lam0 = 1.0 / (1.0 + math.exp(a.ln_cap)) if a.ln_cap < 700.0 else 0.0  # no cap: ln_cap = +inf
        rows.append(
            (a.w_hat, a.ln_speed, a.ln_wk, a.inv_n, a.ln_cap, -0.625 * sc.ratio, sc.gravity, 1.875 * sc.ratio, lam0)
        )
    return np.array(rows, dtype=float).T


def _receding_field(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(x, y, α, s, D_drag, D_interface) in the Sundman time dt/dσ = 1/(1 + V̂), V̂ in log space."""
    x, u, al = y[0], y[1], y[2]
    w_hat, ln_speed, ln_wk, inv_n, ln_cap, force, gamma, ce, lam0 = p
    attached = al > 0.0
    q = al * al - x
    drive = np.where(attached, q * q - al * w_hat, x * x)  # α(Ĝ − ŵ); the α → 0 limit past separation
    moving = attached & (drive > 0.0)
    safe_al = np.where(attached, al, 1.0)
    lv = ln_speed + (np.log(np.where(moving, drive, 1.0)) - np.log(safe_al) - ln_wk) * inv_n
    lv = np.minimum(lv, ln_cap)
    e = np.exp(-np.abs(lv))
    big = lv > 0.0
    lam = np.where(big, e, 1.0) / (1.0 + e)  # 1/(1 + V̂)
    phi = np.where(big, 1.0, e) / (1.0 + e)  # V̂/(1 + V̂)
    lam = np.where(moving, lam, np.where(attached, 1.0, lam0))
    phi = np.where(moving, phi, np.where(attached, 0.0, 1.0 - lam0))
    drive = np.where(attached & ~moving, 0.0, drive)
    f = np.where(attached, force * (3.0 * al * x - al * al * al), 0.0) + gamma
    iface = np.where(attached, ce * al * w_hat * phi, 0.0)
    return np.stack((lam * u, lam * f, -phi, lam, ce * drive * phi, iface))


def _viscous_hertz_field(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(z, y, s, D_viscous, g) with ds/dσ = z and g = z(z² + c y) the scaled force/(5/4); p rows: c, γ."""
    z, u, g = y[0], y[1], y[4]
    c, gamma = p[0], p[1]
    du = z * (gamma - 1.25 * g)
    dg = 1.5 * z * z * u + 0.5 * c * u * u + c * z * du
    return np.stack((0.5 * u, du, z, 2.5 * c * z * z * u * u, dg))


def _viscous_receding_field(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Return the receding field plus the dissipative force ``(5/4)c α y`` and its work D_viscous (7th state)."""
    out = _receding_field(y[:6], p[:9])
    u, al, c = y[1], y[2], p[9]
    attached = al > 0.0
    lam = out[3]
    visc = np.where(attached, 1.25 * c * al * u, 0.0)
    out[1] = out[1] - lam * visc
    return np.vstack((out, lam * 2.0 * visc * u))


def _viscous_contacts(scs: Sequence[fx.ScaledContact], rtol: float) -> list[ContactResult]:
    """``viscoelastic_loss`` contacts.

    The viscous Hertz loading of all of them together, then the viscous Hertz unloading to F = 0 of the non-adhesive
    ones and the viscous receding contact of the others.
    """
    tol = rtol * TOL_FACTOR
    n = len(scs)
    p = np.array([[sc.damping, sc.gravity] for sc in scs]).T
    y0 = np.tile(np.array([[0.0], [1.0], [0.0], [0.0], [0.0]]), n)
    load = integrate(_viscous_hertz_field, y0, p, _TURNAROUND, tol, tol)
    nfev = load.nfev.copy()
    turns = [turnaround(sc, float(load.y[0, j]), float(load.y[2, j])) for j, sc in enumerate(scs)]
    ends: dict[int, ContactEnd] = {}
    plain = [j for j, sc in enumerate(scs) if sc.adhesion is None]
    if plain:
        y1 = load.y[:, plain].copy()
        y1[1] = 0.0
        y1[4] = y1[0] ** 3
        un = integrate(_viscous_hertz_field, y1, p[:, plain], _VISCOUS_END, tol, tol)
        for k, j in enumerate(plain):
            z, u, s, d, _g = (float(q) for q in un.y[:, k])
            ends[j] = viscous_hertz_end(bool(un.event[k] == 0), z, u, s, d)
            nfev[j] += un.nfev[k]
    sticky = [j for j, sc in enumerate(scs) if sc.adhesion is not None]
    if sticky:
        y2 = np.array([[turns[j].x, 0.0, turns[j].alpha, turns[j].s, 0.0, 0.0, float(load.y[3, j])] for j in sticky]).T
        params = np.vstack((_receding_params([scs[j] for j in sticky]), [[scs[j].damping for j in sticky]]))
        rec = integrate(_viscous_receding_field, y2, params, _RECEDING_END, tol, tol)
        for k, j in enumerate(sticky):
            x, u, al, s, drag, iface, visc = (float(q) for q in rec.y[:, k])
            u_el = fx.scaled_elastic_energy(1.0, max(al, 0.0), x)
            ends[j] = ContactEnd(bool(rec.event[k] == 0), u, x, s, u_el, drag, iface, "receding", visc)
            nfev[j] += rec.nfev[k]
    return [finish_contact(sc, turns[j], ends[j], int(nfev[j])) for j, sc in enumerate(scs)]


def _loading(scs: Sequence[fx.ScaledContact], rtol: float) -> tuple[list[Turnaround], np.ndarray]:
    """Turnarounds of all drops: exact without gravity, integrated together with it."""
    out: list[Turnaround | None] = [None if sc.gravity > 0.0 else exact_loading(sc) for sc in scs]
    nfev = np.zeros(len(scs), dtype=int)
    heavy = [i for i, t in enumerate(out) if t is None]
    if heavy:
        y0 = np.tile(np.array([[0.0], [1.0], [0.0]]), len(heavy))
        p = np.array([[-1.25, scs[i].gravity] for i in heavy]).T
        sol = integrate(_hertz_field, y0, p, _TURNAROUND, rtol * TOL_FACTOR, rtol * TOL_FACTOR)
        for j, i in enumerate(heavy):
            out[i] = turnaround(scs[i], float(sol.y[0, j]), float(sol.y[2, j]))
            nfev[i] = sol.nfev[j]
    return out, nfev  # type: ignore[return-value]


def _hertz_unloading(scs, turns, idx, rtol, nfev) -> dict[int, ContactEnd]:
    """Non-adhesive unloading: exact without gravity, integrated together with it."""
    ends = {i: exact_hertz_unloading(scs[i], turns[i]) for i in idx if scs[i].gravity == 0.0}
    heavy = [i for i in idx if scs[i].gravity > 0.0]
    if heavy:
        y0 = np.array([[np.sqrt(turns[i].x), 0.0, turns[i].s] for i in heavy]).T
        p = np.array([[-1.25 * scs[i].ratio, scs[i].gravity] for i in heavy]).T
        sol = integrate(_hertz_field, y0, p, _HERTZ_END, rtol * TOL_FACTOR, rtol * TOL_FACTOR)
        for j, i in enumerate(heavy):
            z, y, s = (float(c) for c in sol.y[:, j])
            sep = sol.event[j] == 0
            r = scs[i].ratio
            ends[i] = ContactEnd(sep, y, 0.0 if sep else z * z, s, r * z**4 * abs(z), 0.0, 0.0, "unloading")
            nfev[i] += sol.nfev[j]
    return ends


def _receding(scs, turns, idx, rtol, nfev) -> dict[int, ContactEnd]:
    """Adhesive unloading: the exact pinned phase, then every receding contact integrated together."""
    ends: dict[int, ContactEnd] = {}
    starts = []
    for i in idx:
        p = pinned_phase(scs[i], turns[i])
        if p.stuck:
            ends[i] = pinned_stuck_end(scs[i], turns[i], p)
        else:
            starts.append((i, (p.x, p.y, turns[i].alpha, turns[i].s + p.duration, 0.0, 0.0)))
    if starts:
        live = [i for i, _ in starts]
        y0 = np.array([s for _, s in starts], dtype=float).T
        sol = integrate(
            _receding_field,
            y0,
            _receding_params([scs[i] for i in live]),
            _RECEDING_END,
            rtol * TOL_FACTOR,
            rtol * TOL_FACTOR,
        )
        for j, i in enumerate(live):
            x, y, al, s, drag, iface = (float(c) for c in sol.y[:, j])
            u_el = fx.scaled_elastic_energy(scs[i].ratio, max(al, 0.0), x)
            ends[i] = ContactEnd(bool(sol.event[j] == 0), y, x, s, u_el, drag, iface, "receding")
            nfev[i] += sol.nfev[j]
    return ends


def simulate_contacts(scs: Sequence[fx.ScaledContact], rtol: float) -> list[ContactResult]:
    """Every contact of ``scs`` from the impact to separation or sticking, integrated together.

    Parameters
    ----------
    scs
        Dimensionless contacts (:func:`reboundfit.simulation.effects.scaled_contact`), any mix of
        effects.
    rtol
        Relative tolerance (absolute tolerance = rtol on the O(1) scaled states).
    """
    visc = [i for i, sc in enumerate(scs) if sc.damping > 0.0]
    if not visc:
        return _elastic_contacts(scs, rtol)
    out: list[ContactResult | None] = [None] * len(scs)
    rest = [i for i, sc in enumerate(scs) if sc.damping == 0.0]
    for i, c in zip(visc, _viscous_contacts([scs[i] for i in visc], rtol), strict=True):
        out[i] = c
    if rest:
        for i, c in zip(rest, _elastic_contacts([scs[i] for i in rest], rtol), strict=True):
            out[i] = c
    return out  # type: ignore[return-value]


def _elastic_contacts(scs: Sequence[fx.ScaledContact], rtol: float) -> list[ContactResult]:
    """Return the contacts without ``viscoelastic_loss`` (exact phases where they have a closed form)."""
    turns, nfev = _loading(scs, rtol)
    plain = [i for i, sc in enumerate(scs) if sc.adhesion is None]
    sticky = [i for i, sc in enumerate(scs) if sc.adhesion is not None]
    ends = _hertz_unloading(scs, turns, plain, rtol, nfev)
    ends.update(_receding(scs, turns, sticky, rtol, nfev))
    return [finish_contact(sc, turns[i], ends[i], int(nfev[i])) for i, sc in enumerate(scs)]
