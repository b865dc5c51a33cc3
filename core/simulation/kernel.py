"""The whole contact of many simple drops at once: rebound heights and sticking, nothing else.

The drops of the dynamics fit and of the critical-height search are all of one kind: ``bulk_loss``
(optional) and ``adhesion`` (optional), method ``"auto"``, no weight in contact, no air drag, no
``viscoelastic_loss``.  For them :func:`reboundfit.simulation.dynamics.simulate_drops` builds, per
drop, a validated :class:`~reboundfit.simulation.effects.ScaledContact`, a ``ContactResult`` with its
energy balance and a ``DropResult``: about half of the fit's time went into that bookkeeping.
:func:`outcomes` computes the same scaled coefficients as arrays (the formulas of
:func:`~reboundfit.simulation.effects.scaled_contact`, validated once per model), solves the exact
phases as arrays (the Hertz loading ``x_t = 1``; the talc unloading ``y_out² = r``; the pinned phase
of :func:`~reboundfit.simulation.contact.pinned_phase`) and integrates the receding contacts with the
same batch integrator, field, events and tolerance as
:func:`~reboundfit.simulation.contact.simulate_contacts`, the drops in the same order: the rebound
heights are those of ``simulate_drops`` to rounding (tested to 1e-12 relative).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from reboundfit.diagnostics import DomainError
from reboundfit.simulation import contact as ct


def qualifies(model: Any) -> bool:
    """Tell whether :func:`outcomes` can simulate ``model`` (a ``DropModel``): the simple kind above."""
    return (
        model.method == "auto"
        and not model.gravity_in_contact
        and model.terminal_speed2 is None
        and model.dissipative_constant is None
    )


def _columns(models: Sequence[Any]) -> dict[str, np.ndarray]:
    """Collect per-drop arrays of the models' constants (each distinct model validated once)."""
    seen: dict[int, Any] = {}
    for m in models:
        if id(m) not in seen:
            m.scaled(1.0)  # the checks of scaled_contact (DomainError naming the parameter)
            seen[id(m)] = m
    adh = [m.adhesion if m.adhesion is not None else (math.nan, math.nan, math.nan) for m in models]
    return {
        "mass": np.array([m.mass for m in models], dtype=float),
        "radius": np.array([m.radius for m in models], dtype=float),
        "K": np.array([m.elastic_constant for m in models], dtype=float),
        "alpha0": np.array([1.0 if m.alpha0 is None else m.alpha0 for m in models], dtype=float),
        "g": np.array([m.g for m in models], dtype=float),
        "w": np.array([a[0] for a in adh], dtype=float),
        "k": np.array([a[1] for a in adh], dtype=float),
        "n": np.array([a[2] for a in adh], dtype=float),
        "rayleigh": np.array([math.inf if m.rayleigh is None else m.rayleigh for m in models], dtype=float),
        "adhesive": np.array([m.adhesion is not None for m in models], dtype=bool),
    }


def outcomes(
    models: Sequence[Any], drop_heights: Sequence[float], compiled: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Simulate rebound heights [m] and separation of drops of the kind :func:`qualifies` names.

    Parameters
    ----------
    models
        Drop models (:class:`~reboundfit.simulation.dynamics.DropModel`), all with ``qualifies``; the
        drops of one ``rtol`` are integrated together, as in ``simulate_drops``.
    drop_heights
        h [m] of each drop (from rest; the impact speed is ``√(2gh)``, the flights are exact).
    compiled
        Integrate the receding contacts with numba's kernel when it is installed (:func:`backend`).

    Returns
    -------
    rebound_height, separated
        h' [m] (0 for a drop that sticks) and the separation flags, one per drop.
    """
    rtols = np.array([m.rtol for m in models], dtype=float)
    heights = np.asarray(drop_heights, dtype=float)
    out_h, out_sep = np.zeros(len(models)), np.zeros(len(models), dtype=bool)
    for rtol in dict.fromkeys(rtols.tolist()):
        idx = np.flatnonzero(rtols == rtol)
        out_h[idx], out_sep[idx] = _outcomes([models[int(i)] for i in idx], heights[idx], rtol, compiled)
    return out_h, out_sep


def _outcomes(models: Sequence[Any], h: np.ndarray, rtol: float, compiled: bool) -> tuple[np.ndarray, np.ndarray]:
    """Simulate :func:`outcomes` for drops of one ``rtol``."""
    c = _columns(models)
    v = np.sqrt(2.0 * c["g"] * h)
    s = np.sqrt(c["alpha0"])
    k_load, k_unload = c["K"] / s, c["K"] * s
    length = np.exp(0.4 * (np.log(1.25 * c["mass"]) + 2.0 * np.log(v) - np.log(k_load) - 0.5 * np.log(c["radius"])))
    ratio = k_unload / k_load
    y_out = np.where(c["adhesive"], 0.0, -np.sqrt(ratio))  # talc: y_out² = r x_t^(5/2), x_t = 1
    separated = ~c["adhesive"]
    sticky = np.flatnonzero(c["adhesive"])
    if sticky.size:
        y_s, sep_s = _adhesive(c, sticky, v[sticky], length[sticky], k_unload[sticky], ratio[sticky], rtol, compiled)
        y_out[sticky], separated[sticky] = y_s, sep_s
    v_out = -y_out * v
    return np.where(separated, v_out * v_out / (2.0 * c["g"]), 0.0), separated


def _adhesive(c, idx, v, length, k_unload, ratio, rtol, compiled) -> tuple[np.ndarray, np.ndarray]:
    """Solve the adhesive drops ``idx``: exit ``y`` (scaled) and separation; pinned phase, then receding."""
    radius = c["radius"][idx]
    time = length / v
    a_s = np.sqrt(radius * length)
    g_s = 3.0 * k_unload * length**1.5 / (8.0 * math.pi * np.sqrt(radius))
    w_hat = c["w"][idx] / g_s
    ln_speed = np.log(time / a_s)
    ln_cap = np.log(c["rayleigh"][idx]) + ln_speed
    # the pinned unloading (contact.pinned_phase with x_t = α_t = 1, no gravity)
    omega = np.sqrt(1.875 * ratio)
    x_eq = np.full(idx.size, 1.0 / 3.0)
    amp = 1.0 - x_eq
    gap = np.sqrt(w_hat)
    x_d = 1.0 - gap
    stuck = x_d - x_eq <= -amp
    y = np.zeros(idx.size)
    sep = np.zeros(idx.size, dtype=bool)
    live = np.flatnonzero(~stuck)
    if not live.size:
        return y, sep
    with np.errstate(invalid="ignore"):
        tau = 2.0 * np.arcsin(np.sqrt(gap / (2.0 * amp))) / omega
        y_d = -omega * np.sqrt(gap * (amp + (x_d - x_eq)))
    L = live
    y0 = np.array([x_d[L], y_d[L], np.ones(L.size), ct.LOADING_TIME + tau[L], np.zeros(L.size), np.zeros(L.size)])
    lam0 = np.where(ln_cap[L] < 700.0, 1.0 / (1.0 + np.exp(np.minimum(ln_cap[L], 700.0))), 0.0)
    params = np.array(
        [
            w_hat[L],
            ln_speed[L],
            np.log(w_hat[L]) + np.log(c["k"][idx][L]),
            1.0 / c["n"][idx][L],
            ln_cap[L],
            -0.625 * ratio[L],
            np.zeros(L.size),
            1.875 * ratio[L],
            lam0,
        ]
    )
    y[L], ends = _receding(y0, params, rtol * ct.TOL_FACTOR, compiled)
    sep[L] = ends == 0
    return y, sep


def _receding(y0: np.ndarray, params: np.ndarray, tol: float, compiled: bool) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the receding contacts: exit ``y`` and end event (0 separation, 1 stuck)."""
    solver = (receding_solver() if compiled else None) or ct.integrate
    sol = solver(ct._receding_field, y0, params, ct._RECEDING_END, tol, tol)
    return sol.y[1], sol.event


def _compiled_integrate(rhs, y0, params, events, rtol, atol, first_step=1e-2) -> ct.BatchSolution:
    """Integrate like :func:`reboundfit.simulation.contact.integrate`, the receding contact compiled, drop by drop."""
    if rhs is not ct._receding_field or tuple(events) != ct._RECEDING_END or first_step != 1e-2:
        return ct.integrate(rhs, y0, params, events, rtol, atol, first_step)
    y0 = np.ascontiguousarray(y0, dtype=float)
    out = np.empty_like(y0)
    ends = np.empty(y0.shape[1], dtype=np.int64)
    nfev = np.empty(y0.shape[1], dtype=np.int64)
    compiled()(y0, np.ascontiguousarray(params, dtype=float), rtol, atol, out, ends, nfev)
    if (ends == -2).any():
        raise DomainError("dynamics", "the step size underflowed before the contact ended")
    if (ends < 0).any():
        raise DomainError("dynamics", "the contact did not end within 100000 steps")
    return ct.BatchSolution(out, ends, nfev)


def receding_solver() -> Any:
    """Return the compiled receding-contact integrator (the signature of ``contact.integrate``), or ``None``."""
    return None if compiled() is None else _compiled_integrate


#: The compiled :func:`_receding_all`, ``False`` until the first call looks (``None``: numpy path).
_KERNEL: Any = False
#: Environment variable that selects the path: ``numpy`` (the default install's) or ``auto``.
KERNEL_ENV = "REBOUNDFIT_KERNEL"


def compiled() -> Any:
    """Return the numba-compiled receding-contact kernel, or ``None`` (no numba, or ``REBOUNDFIT_KERNEL=numpy``).

    numba is imported on the first call only (``import reboundfit`` stays light); ``njit(cache=True)``
    writes the machine code beside this file (or, if that is read-only, in numba's user-wide cache, or
    ``NUMBA_CACHE_DIR``), so later processes load it instead of compiling.
    """
    global _KERNEL
    if _KERNEL is False:
        _KERNEL = None
        if os.environ.get(KERNEL_ENV, "auto").strip().lower() != "numpy":
            try:
                import numba
            except Exception:  # absent, or broken: the numpy path (report.json names the path taken)
                return None
            g = globals()
            for name in ("_rhs", "_dp_step", "_sign", "_locate", "_receding_one", "_receding_all"):
                if not hasattr(g[name], "py_func"):  # compiled once per process
                    g[name] = numba.njit(cache=True)(g[name])
            _KERNEL = g["_receding_all"]
    return _KERNEL


def backend() -> str:
    """Name the compiled path of this process: ``"numba"`` or ``"numpy"``."""
    return "numpy" if compiled() is None else "numba"


# ----------------------------------------------------------------------------------------------
# The compiled path (optional: ``pip install reboundfit[fast]``)
# ----------------------------------------------------------------------------------------------

# One drop's receding contact, written in scalar Python that numba compiles: the algorithm of
# contact.integrate (DP5(4), scipy's error norm, the Illinois event location) for one column.
_A_ROWS = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B_ROW = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E_ROW = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])


def _rhs(y, p, out):
    """Write d(state)/dσ of one drop into ``out``: the scalar twin of ``contact._receding_field``."""
    x, u, al = y[0], y[1], y[2]
    w_hat, ln_speed, ln_wk, inv_n, ln_cap, force, gamma, ce, lam0 = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    attached = al > 0.0
    q = al * al - x
    drive = q * q - al * w_hat if attached else x * x
    moving = attached and drive > 0.0
    lv = ln_speed + (math.log(drive if moving else 1.0) - math.log(al if attached else 1.0) - ln_wk) * inv_n
    lv = min(lv, ln_cap)
    e = math.exp(-abs(lv))
    lam = (e if lv > 0.0 else 1.0) / (1.0 + e)
    phi = (1.0 if lv > 0.0 else e) / (1.0 + e)
    if not moving:
        lam, phi = (1.0, 0.0) if attached else (lam0, 1.0 - lam0)
        if attached:
            drive = 0.0
    f = (force * (3.0 * al * x - al * al * al) if attached else 0.0) + gamma
    out[0] = lam * u
    out[1] = lam * f
    out[2] = -phi
    out[3] = lam
    out[4] = ce * drive * phi
    out[5] = ce * al * w_hat * phi if attached else 0.0


def _dp_step(y, f0, h, p, k, y_new, err, tmp):
    """Take one DP5(4) step of size ``h``: fill ``y_new``, ``k[6]`` (its derivative) and ``err``."""
    m = y.size
    for j in range(m):
        k[0, j] = f0[j]
    for s in range(1, 6):
        for j in range(m):
            dy = 0.0
            for r in range(s):
                a = _A_ROWS[s, r]
                if a != 0.0:
                    dy += a * k[r, j]
            tmp[j] = y[j] + h * dy
        _rhs(tmp, p, k[s])
    for j in range(m):
        acc = 0.0
        for r in range(6):
            b = _B_ROW[r]
            if b != 0.0:
                acc += b * k[r, j]
        y_new[j] = y[j] + h * acc
    _rhs(y_new, p, k[6])
    for j in range(m):
        acc = 0.0
        for r in range(7):
            e = _E_ROW[r]
            if e != 0.0:
                acc += e * k[r, j]
        err[j] = h * acc


def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def _locate(y, f0, h, p, index, tol, k, y_t, err, tmp):
    """Locate where ``y[index]`` reaches 0 inside the step ``h`` (Illinois), state into ``y_t``; its evaluations."""
    lo, hi = 0.0, h
    g_lo = y[index]
    _dp_step(y, f0, hi, p, k, y_t, err, tmp)
    g_hi = y_t[index]
    side = 0
    nfev = 6
    for _ in range(30):
        trial = lo - g_lo * (hi - lo) / (g_hi - g_lo)
        if not (math.isfinite(trial) and lo < trial < hi):
            trial = 0.5 * (lo + hi)
        _dp_step(y, f0, trial, p, k, y_t, err, tmp)
        nfev += 6
        g = y_t[index]
        if abs(g) <= tol:
            break
        same = _sign(g) == _sign(g_lo)
        if same:
            lo, g_lo_new, g_hi_new = trial, g, g_hi
        else:
            hi, g_lo_new, g_hi_new = trial, g_lo, g
        if same and side == 1:
            g_hi_new = 0.5 * g_hi_new
        if not same and side == -1:
            g_lo_new = 0.5 * g_lo_new
        side = 1 if same else -1
        g_lo, g_hi = g_lo_new, g_hi_new
    y_t[index] = 0.0
    return nfev


def _receding_one(y0, p, rtol, atol, out):
    """Integrate one receding contact to its first event, the state into ``out``.

    Returns the event (α = 0: 0, stuck: 1; −1 too many steps, −2 step underflow) and the evaluations.
    """
    m = y0.size
    y, f, y_new = y0.copy(), np.empty(m), np.empty(m)
    k, err, tmp = np.empty((7, m)), np.empty(m), np.empty(m)
    _rhs(y, p, f)
    h = 1e-2
    fev = 1
    for _ in range(100_000):
        _dp_step(y, f, h, p, k, y_new, err, tmp)
        fev += 6
        acc = 0.0
        for j in range(m):
            scale = atol + rtol * max(abs(y[j]), abs(y_new[j]))
            acc += (err[j] / scale) ** 2
        norm = math.sqrt(acc / m)
        ok = norm <= 1.0
        factor = 10.0 if norm == 0.0 else min(max(0.9 * norm**-0.2, 0.2), 10.0)
        which = -1  # contact._RECEDING_END: separation (α = 0 downwards) first, then stuck (y = 0 upwards)
        a, b = y[2], y_new[2]
        frac = a / (a - b) if (a > 0.0 and b <= 0.0) else math.inf
        if frac < math.inf:
            which = 0
        a, b = y[1], y_new[1]
        if a < 0.0 and b >= 0.0 and a / (a - b) < frac:
            which = 1
        if ok and which >= 0:
            extra = _locate(y, f, h, p, 2 if which == 0 else 1, 1e-3 * rtol, k, out, err, tmp)
            return which, fev + extra
        if ok:
            y[:] = y_new
            f[:] = k[6]
            h = h * factor
        else:
            h = h * min(factor, 1.0)
        if h < 1e-14:
            return -2, fev
    return -1, fev


def _receding_all(y0, params, rtol, atol, out, events, nfev):
    """Run :func:`_receding_one` for every column of ``y0`` (states, drops) and ``params``."""
    for i in range(y0.shape[1]):
        events[i], nfev[i] = _receding_one(y0[:, i].copy(), params[:, i].copy(), rtol, atol, out[:, i])
