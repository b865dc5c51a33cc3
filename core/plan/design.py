"""Designing a campaign: the request, the optimal design and its check on simulated campaigns.

The inputs of ``rebound plan`` are turned into a :class:`~reboundfit.plan.design.PlanRequest`.

The flags' units are in their names (``_mm``); everything past :func:`build_request` is SI.  Errors are
:class:`~reboundfit.diagnostics.ReboundError` naming the flag.

Optimal design of a rebound campaign: which drops on talc, which on the clean surface, from where.

The candidates are every indenter on hand at log-spaced heights between the rig's limits
(rounded to 3 significant figures, the heights written on the sheet), on the clean
surface, plus talc drops at the same heights (a talc rebound, Eq 18, does not depend
on the indenter in the model).  Each candidate has its expected information about
θ = (α0, n, ln⟨k·w⟩) (:mod:`~reboundfit.plan.information`); a design of N drops
has the sum.  The integer budget is allocated by a greedy sequential design followed by
Fedorov single-drop exchanges (move one drop from one candidate to another while the
criterion improves), with a tiny ridge so that a partial design is invertible.

Criteria (``--optimise``): a weighted sum of the predicted variances of n, ln⟨k·w⟩
(the relative variance of ⟨k·w⟩) and ln α0 (A-optimality on those scales; ``n`` alone
by default), or D-optimality (the determinant of the information, every parameter at
once).  With ``robust`` the criterion is averaged (in logs) over the guess and the guess
with n or ⟨k·w⟩ moved by ±30 %, so the heights hedge against a wrong guess.

``rebound plan --check K`` verifies a plan's promised errors on simulated campaigns.
K campaigns follow the plan drop for drop, drawn from the closed-form model at the guessed
parameters with the stated noise (:func:`~reboundfit.simulation.closed_form.synthetic_campaign`,
whose noise is the fit's error model), and each is fitted by the joint fit with that error
model held fixed (covariance only, no free-h_c comparison, so it is fast).  The empirical
scatter (standard deviation over the campaigns of each estimate) is reported beside the
prediction.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

import numpy as np

from reboundfit.diagnostics import ReboundError
from reboundfit.outputs import sigint_held
from reboundfit.params import rate_of_report
from reboundfit.plan import information as L
from reboundfit.plan.information import NAMES, drop_information, names_of, standard_errors

#: Relative moves of n and ⟨k·w⟩ of the sensitivity table (and of the robust criterion).
SHIFT = 0.30
#: Candidate heights per indenter (log-spaced; ~4 % apart over a 10 mm-1 m range).
GRID_POINTS = 121
#: Share of a naive design's budget dropped on talc.
NAIVE_TALC_SHARE = 0.25
#: Smallest budget accepted (three parameters).
MIN_DROPS = 3
#: Largest budget --target may reach when no --drops cap is given.
MAX_TARGET_DROPS = 20000
#: Largest --drops budget (issue 20: 10^7 ended in MemoryError).  Measured (``/usr/bin/time -v rebound
#: plan --indenters ball3,ball6 --drops N --json``): 10^4 drops 4.2 s and 95 MB, 10^5 drops 8.9 s and
#: 434 MB, so ~4 kB a drop.  An optimal design repeats: for more drops, plan 100,000 and repeat the sheet.
MAX_PLAN_DROPS = 100_000
#: Most candidate heights (--grid-points): 10,000 are 0.05 % apart over 10 mm-1 m (3.2 s, 62 MB
#: measured as above with 30 drops), finer than any rig's release.
MAX_GRID_POINTS = 10_000
#: Most simulated campaigns of ``--check`` (issue 20: 10^8 ended in MemoryError).  Each is one fit of the
#: plan's campaign (tenths of a second for a few hundred drops), so 10,000 take tens of minutes.
MAX_CHECKS = 10_000


@dataclass(frozen=True)
class Criterion:
    """What the design minimises.

    Attributes
    ----------
    kind
        ``"weighted"`` (Σ weight × predicted variance on the scales n, ln⟨k·w⟩, ln α0) or ``"d-optimal"``.
    weights
        Weight of each of alpha0, n, kw (weighted kind only).
    """

    kind: str = "weighted"
    weights: tuple[tuple[str, float], ...] = (("n", 1.0),)

    def describe(self) -> str:
        """Return a phrase for reports."""
        if self.kind == "d-optimal":
            return "D-optimal (the determinant of the information about α0, n, ln⟨k·w⟩)"
        parts = [f"{w:g}×var({_SCALE_NAME[nm]})" if w != 1 else f"var({_SCALE_NAME[nm]})" for nm, w in self.weights]
        return "minimum " + " + ".join(parts)

    def to_text(self) -> str:
        """Return the ``--optimise`` text that gives this criterion."""
        if self.kind == "d-optimal":
            return "d-optimal"
        return ",".join(nm if w == 1 else f"{nm}={w:g}" for nm, w in self.weights)


_SCALE_NAME = {"alpha0": "ln α0", "n": "n", "kw": "ln⟨k·w⟩"}


def parse_criterion(text: str) -> Criterion:
    """Parse ``--optimise``: ``n``, ``n,kw``, ``n=2,kw=1`` or ``d-optimal`` (also ``d``, ``D``)."""
    t = text.strip()
    if t.lower() in ("d", "d-optimal", "doptimal", "d_optimal"):
        return Criterion("d-optimal", ())
    weights: dict[str, float] = {}
    for item in t.split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, val = item.partition("=")
        name = name.strip()
        if name not in NAMES:
            raise L.ReboundError(f"--optimise: unknown parameter '{name}' (expected alpha0, n, kw or d-optimal)")
        w = 1.0
        if sep:
            try:
                w = float(val)
            except ValueError:
                raise L.ReboundError(f"--optimise: weight of {name} is not a number: '{val.strip()}'") from None
            if not (w > 0 and math.isfinite(w)):
                raise L.ReboundError(f"--optimise: weight of {name} must be > 0, got {val.strip()}")
        weights[name] = w
    if not weights:
        raise L.ReboundError("--optimise: give at least one of alpha0, n, kw (or d-optimal)")
    return Criterion("weighted", tuple((nm, weights[nm]) for nm in NAMES if nm in weights))


def parse_targets(items: Sequence[str]) -> dict[str, tuple[float, bool]]:
    """Parse ``--target NAME=VALUE`` items: ``n=0.01``, ``kw=5%`` (relative), ``alpha0=0.005``.

    Returns ``{name: (value, relative)}``; an absolute value is in SI (⟨k·w⟩ in J m^-(2+n) s^n).
    """
    out: dict[str, tuple[float, bool]] = {}
    for item in items:
        name, sep, val = item.partition("=")
        name, val = name.strip(), val.strip()
        if not sep:
            raise L.ReboundError(f"--target must be NAME=VALUE (e.g. n=0.01), got '{item}'")
        if name not in NAMES:
            raise L.ReboundError(f"--target: unknown parameter '{name}' (expected alpha0, n or kw)")
        rel = val.endswith("%")
        try:
            x = float(val[:-1] if rel else val)
        except ValueError:
            raise L.ReboundError(f"--target: {name} value is not a number: '{val}'") from None
        if not (x > 0 and math.isfinite(x)):
            raise L.ReboundError(f"--target: {name} must be > 0, got {val}")
        out[name] = (x / 100.0 if rel else x, rel)
    return out


@dataclass(frozen=True)
class PlanRequest:
    """Everything a plan depends on (SI).

    Attributes
    ----------
    params
        The guessed rubber (E, ν, k fixed; α0, n, ⟨k·w⟩ the fit's parameters).
    indenters
        Indenters on hand (unique names).
    drops
        Budget N (total drops, talc and clean).
    min_height, max_height
        The rig's limits [m].
    errors
        The error model the fit will use (σ_abs [m], σ_rel [1], censoring scale).
    criterion
        What to minimise.
    robust
        Average the criterion over the guess and the guess with n or ⟨k·w⟩ moved by ±30 % (the
        default; False optimises at the guess alone, which can leave a design that a wrong guess
        makes useless, see :func:`sensitivity`).
    grid_points
        Candidate heights between the limits.
    alpha0_rate
        ``(m [1], v_ref [m s^-1])`` of a guessed power-law α0(v) = α0 (v/v_ref)^m (``params.alpha0`` is
        α0(v_ref)); the design's θ then has m.  None: α0 constant.  v_ref None: the v_ref the fit will
        take on the planned drops (:func:`plan_campaign` sets it).
    """

    params: L.ParameterSet
    indenters: tuple[L.Indenter, ...]
    drops: int
    min_height: float
    max_height: float
    errors: L.ErrorModel
    criterion: Criterion = Criterion()
    robust: bool = True
    grid_points: int = GRID_POINTS
    alpha0_rate: tuple[float, float | None] | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """Names of θ: alpha0, n, kw (and m with a power-law α0(v))."""
        return names_of(None if self.alpha0_rate is None else (self.alpha0_rate[0], 0.0))

    def rate(self) -> tuple[float, float] | None:
        """Return ``(m, v_ref)`` of a power-law α0(v) once v_ref is set (:func:`plan_campaign` sets it), else None."""
        if self.alpha0_rate is None:
            return None
        m, v_ref = self.alpha0_rate
        if v_ref is None:
            raise AssertionError("v_ref is set before the design uses α0(v)")
        return m, v_ref

    def __post_init__(self) -> None:
        if not self.indenters:
            raise L.ReboundError("no indenter given")
        names = [i.name for i in self.indenters]
        if len(set(names)) != len(names):
            dup = next(nm for nm in names if names.count(nm) > 1)
            raise L.ReboundError(f"indenter '{dup}' given twice")
        if int(self.drops) < MIN_DROPS:
            raise L.DomainError("drops", f"the budget must be at least {MIN_DROPS} drops, got {self.drops}")
        if not (self.min_height > 0 and math.isfinite(self.min_height)):
            raise L.DomainError("min_height", f"must be > 0, got {self.min_height}")
        if not (self.max_height > self.min_height and math.isfinite(self.max_height)):
            raise L.DomainError(
                "max_height", f"must be above min_height ({self.max_height:g} m <= {self.min_height:g} m)"
            )
        if int(self.grid_points) < 2:
            raise L.DomainError("grid_points", f"must be >= 2, got {self.grid_points}")
        check_plan_sizes(int(self.drops), int(self.grid_points))


def check_plan_sizes(drops: int | None, grid_points: int | None, check: int | None = None) -> None:
    """Refuse a budget, grid or ``--check`` count above its cap, before anything is allocated.

    Caps: :data:`MAX_PLAN_DROPS`, :data:`MAX_GRID_POINTS`, :data:`MAX_CHECKS`
    (module constants: in Python they can be raised, at the memory and time costs their comments give).
    """
    if drops is not None and drops > MAX_PLAN_DROPS:
        raise ReboundError(
            f"--drops {drops} is above the cap of {MAX_PLAN_DROPS:,} drops (about 4 kB of memory a drop); an "
            f"optimal design repeats, so plan {MAX_PLAN_DROPS:,} drops and repeat the sheet "
            f"{-(-drops // MAX_PLAN_DROPS)} times (or raise reboundfit.plan.design.MAX_PLAN_DROPS in Python)"
        )
    if grid_points is not None and grid_points > MAX_GRID_POINTS:
        raise ReboundError(
            f"--grid-points {grid_points} is above the cap of {MAX_GRID_POINTS:,} candidate heights (0.05 % apart "
            "over 10 mm-1 m already); to go beyond, raise reboundfit.plan.design.MAX_GRID_POINTS in Python"
        )
    if check is not None and check > MAX_CHECKS:
        raise ReboundError(
            f"--check {check} is above the cap of {MAX_CHECKS:,} simulated campaigns (one fit each); for more, "
            "run several --check with different --seed and pool them (or raise reboundfit.plan.design.MAX_CHECKS)"
        )


@dataclass(frozen=True)
class Design:
    """A list of drops: indenter index, surface and height [m] of each, sorted as on the sheet."""

    which: np.ndarray
    surface: np.ndarray
    height: np.ndarray

    def __len__(self) -> int:
        return len(self.height)

    @staticmethod
    def of(which, surface, height) -> Design:
        """Return a design sorted for the lab.

        Clean drops first (talc would soil the surface), by indenter then rising height, then the talc drops in the same
        order.
        """
        which = np.asarray(which, dtype=int)
        surface = np.asarray(surface, dtype=object)
        height = np.asarray(height, dtype=float)
        order = np.lexsort((height, which, surface == "talc"))
        return Design(which[order], surface[order], height[order])

    def information(self, request: PlanRequest, params: L.ParameterSet | None = None):
        """Per-drop :class:`~reboundfit.plan.information.DropInformation` at ``params`` (default the guess)."""
        p = request.params if params is None else params
        return drop_information(
            request.indenters, self.which, self.surface, self.height, p, request.errors, request.rate()
        )

    def stderr(self, request: PlanRequest, params: L.ParameterSet | None = None) -> dict[str, float | None]:
        """Predicted standard errors of α0, n, ⟨k·w⟩ (and m) with this design at ``params``."""
        p = request.params if params is None else params
        return standard_errors(self.information(request, p).info.sum(axis=0), p)


def round_sig(x: np.ndarray, digits: int = 3) -> np.ndarray:
    """Round to ``digits`` significant figures."""
    x = np.asarray(x, dtype=float)
    e = np.floor(np.log10(np.abs(x)))
    f = 10.0 ** (digits - 1 - e)
    return np.round(x * f) / f


def candidate_heights(request: PlanRequest) -> np.ndarray:
    """Log-spaced heights [m] between the limits, rounded to 3 significant figures of a mm value, unique."""
    grid = np.geomspace(request.min_height, request.max_height, int(request.grid_points))
    mm = round_sig(grid * 1e3, 3)
    mm = np.clip(mm, request.min_height * 1e3, request.max_height * 1e3)
    return np.unique(mm) * 1e-3


def scenarios(params: L.ParameterSet) -> list[tuple[str, L.ParameterSet]]:
    """Return the guess and the guess with n or ⟨k·w⟩ moved by ±30 % (moves outside n's domain are left out)."""
    out = [("guess", params)]
    for label, name, f in (
        ("n −30 %", "n", 1 - SHIFT),
        ("n +30 %", "n", 1 + SHIFT),
        ("⟨k·w⟩ −30 %", "kw", 1 - SHIFT),
        ("⟨k·w⟩ +30 %", "kw", 1 + SHIFT),
    ):
        try:
            out.append((label, params.with_(**{name: getattr(params, name) * f})))
        except L.ReboundError:
            continue
    return out


@dataclass
class _Candidates:
    which: np.ndarray
    surface: np.ndarray
    height: np.ndarray
    info: np.ndarray  # (S, C, p, p), one slab per scenario (p = 3, or 4 with m)
    scale: np.ndarray  # (S, p): 1/α0, 1, 1 (, 1) (variances on the scales ln α0, n, ln⟨k·w⟩, m)


def _candidates(request: PlanRequest) -> _Candidates:
    hs = candidate_heights(request)
    m = len(request.indenters)
    which = np.concatenate([np.repeat(np.arange(m), len(hs)), np.zeros(len(hs), dtype=int)])
    surface = np.array(["clean"] * (m * len(hs)) + ["talc"] * len(hs), dtype=object)
    height = np.concatenate([np.tile(hs, m), hs])
    sc = scenarios(request.params) if request.robust else [("guess", request.params)]
    rate = request.rate()
    infos = [drop_information(request.indenters, which, surface, height, p, request.errors, rate).info for _, p in sc]
    scale = np.array([[1.0 / p.alpha0] + [1.0] * (len(request.names) - 1) for _, p in sc])
    return _Candidates(which, surface, height, np.stack(infos), scale)


class _Objective:
    """The criterion of a stack of information matrices ``(S, ..., p, p)`` → ``(...)`` (mean over S, in logs)."""

    def __init__(self, criterion: Criterion, scale: np.ndarray) -> None:
        self.d_opt = criterion.kind == "d-optimal"
        w = dict(criterion.weights)
        names = (*NAMES, "m")[: scale.shape[1]]
        self.w = np.array([w.get(nm, 0.0) for nm in names])[None, :] * scale**2  # (S, p)

    def __call__(self, m: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            if self.d_opt:
                sign, logdet = np.linalg.slogdet(m)
                val = np.where(sign > 0, -logdet, np.inf)
            else:
                inv = np.linalg.inv(m)
                diag = np.einsum("...ii->...i", inv)
                wshape = (self.w.shape[0],) + (1,) * (m.ndim - 3) + (m.shape[-1],)
                f = np.sum(diag * self.w.reshape(wshape), axis=-1)
                val = np.where(f > 0, np.log(f), np.inf)
        return np.mean(val, axis=0)


def _allocate(cand: _Candidates, criterion: Criterion, n_drops: int, max_passes: int = 60) -> np.ndarray:
    """Count per candidate: greedy sequential design, then Fedorov single-drop exchanges."""
    info = cand.info
    s_, c_, p_ = info.shape[:3]
    objective = _Objective(criterion, cand.scale)
    # A ridge of 1e-6 of one average drop's information keeps partial designs invertible.
    ridge = 1e-6 * np.einsum("scii->sci", info).mean(axis=1) + 1e-300
    total = np.zeros((s_, p_, p_))
    total[:, np.arange(p_), np.arange(p_)] = ridge
    counts = np.zeros(c_, dtype=int)
    chunk = max(1, n_drops // 150)  # large budgets are placed a few drops at a time, then refined
    placed = 0
    while placed < n_drops:
        k = min(chunk, n_drops - placed)
        vals = objective(total[:, None] + k * info)
        best = int(np.argmin(vals))
        counts[best] += k
        total = total + k * info[:, best]
        placed += k
    current = float(objective(total))
    for _ in range(max_passes):
        improved = False
        for a in np.flatnonzero(counts):
            if counts[a] == 0:
                continue
            less = total - info[:, a]
            vals = objective(less[:, None] + info)
            b = int(np.argmin(vals))
            if b != a and vals[b] < current - 1e-10 * (1.0 + abs(current)):
                counts[a] -= 1
                counts[b] += 1
                total = less + info[:, b]
                current = float(vals[b])
                improved = True
        if not improved:
            break
    return counts


def _spread_talc(request: PlanRequest, heights: np.ndarray) -> np.ndarray:
    """Indenter of each talc drop.

    Round robin over the indenters in rising height, so that every indenter gets a share of the talc runs (a check that
    α0 does not depend on the indenter).
    """
    order = np.argsort(heights, kind="stable")
    which = np.zeros(len(heights), dtype=int)
    which[order] = np.arange(len(heights)) % len(request.indenters)
    return which


def optimise(request: PlanRequest, drops: int | None = None, cand: _Candidates | None = None) -> Design:
    """Return the optimal design of ``drops`` drops (default ``request.drops``)."""
    n_drops = int(request.drops if drops is None else drops)
    cand = _candidates(request) if cand is None else cand
    counts = _allocate(cand, request.criterion, n_drops)
    idx = np.repeat(np.arange(len(counts)), counts)
    which = cand.which[idx].copy()
    surface = cand.surface[idx]
    height = cand.height[idx]
    talc = surface == "talc"
    which[talc] = _spread_talc(request, height[talc])
    return Design.of(which, surface, height)


def naive_design(request: PlanRequest, drops: int | None = None) -> Design:
    """Return the design of a lab without a plan, same budget.

    Assumed: a quarter of the drops (rounded, at least one) on talc, shared round robin by
    the indenters; the rest on the clean surface, shared evenly by the indenters (the first
    ones get the remainder), each indenter's drops evenly in log h over the whole height
    range (both ends included); heights rounded to 3 significant figures like the plan's.
    """
    n_drops = int(request.drops if drops is None else drops)
    m = len(request.indenters)
    n_talc = max(1, round(NAIVE_TALC_SHARE * n_drops))
    n_clean = n_drops - n_talc
    which: list[int] = []
    surface: list[str] = []
    height: list[float] = []

    def spread(count: int) -> np.ndarray:
        if count == 1:
            return np.array([math.sqrt(request.min_height * request.max_height)])
        return np.geomspace(request.min_height, request.max_height, count)

    for j in range(m):
        count = n_clean // m + (1 if j < n_clean % m else 0)
        if count:
            which.extend([j] * count)
            surface.extend(["clean"] * count)
            height.extend(spread(count))
    th = spread(n_talc)
    which.extend((np.arange(n_talc) % m).tolist())
    surface.extend(["talc"] * n_talc)
    height.extend(th)
    h = np.clip(round_sig(np.asarray(height) * 1e3, 3) * 1e-3, request.min_height, request.max_height)
    return Design.of(which, surface, h)


@dataclass
class Plan:
    """A planned campaign and its predictions.

    Attributes
    ----------
    request
        The inputs (with ``drops`` the budget actually planned).
    design, naive
        The optimal and the naive design of the same budget.
    predicted, naive_stderr
        Predicted standard errors of α0 [1], n [1], ⟨k·w⟩ [SI] of each at the guess.
    sensitivity
        One row per scenario (the guess, n or ⟨k·w⟩ moved by ±30 %), the designs fixed and the
        truth moved: ``{"scenario", "n", "kw", "plan", "naive", "plan_stuck", "naive_stuck"}``.
    target
        ``{name: {"value", "relative", "absolute"}}`` when the budget was chosen to reach targets.
    check
        Filled in by :func:`reboundfit.plan.design.check_plan`.
    """

    request: PlanRequest
    design: Design
    naive: Design
    predicted: dict[str, float | None]
    naive_stderr: dict[str, float | None]
    sensitivity: list[dict[str, Any]]
    target: dict[str, dict[str, Any]] | None = None
    check: dict[str, Any] | None = None


def sensitivity(request: PlanRequest, design: Design, naive: Design) -> list[dict[str, Any]]:
    """Predicted errors of both designs when the truth is the guess moved (see :class:`Plan`)."""
    rows = []
    for label, p in scenarios(request.params):
        di = design.information(request, p)
        dn = naive.information(request, p)
        rows.append(
            {
                "scenario": label,
                "n": p.n,
                "kw": p.kw,
                "plan": standard_errors(di.info.sum(axis=0), p),
                "naive": standard_errors(dn.info.sum(axis=0), p),
                "plan_stuck": float(di.p_stick.sum()),
                "naive_stuck": float(dn.p_stick.sum()),
            }
        )
    return rows


def _meets(se: dict[str, float | None], targets: dict[str, float]) -> bool:
    return all((x := se[nm]) is not None and x <= t for nm, t in targets.items())


def plan_campaign(
    request: PlanRequest,
    targets: dict[str, tuple[float, bool]] | None = None,
    max_drops: int | None = None,
) -> Plan:
    """Plan a campaign.

    The optimal design of ``request.drops`` drops, or with ``targets`` the smallest budget (≤ ``max_drops``, default
    20000) whose optimal design reaches them all.

    Raises
    ------
    ReboundError
        When no design within the limits can determine the parameters (for instance every
        indenter's h_c far above the highest drop), or a target cannot be reached.
    """
    given_v_ref = request.alpha0_rate is not None and request.alpha0_rate[1] is not None
    if request.alpha0_rate is not None and not given_v_ref:  # provisional: the middle of the height range
        v_mid = math.sqrt(2.0 * L.STANDARD_GRAVITY * math.sqrt(request.min_height * request.max_height))
        request = replace(request, alpha0_rate=(request.alpha0_rate[0], v_mid))
    cand = _candidates(request)
    absolute: dict[str, float] = {}
    if targets:
        for nm, (val, rel) in targets.items():
            ref = {"alpha0": request.params.alpha0, "n": request.params.n, "kw": request.params.kw}[nm]
            absolute[nm] = val * ref if rel else val
    if not absolute:
        design = optimise(request, cand=cand)
        se = design.stderr(request)
        if se["n"] is None:
            raise L.ReboundError(_singular_message(request))
        _refuse_undeterminable_n(request, se, design)
    else:
        cap = int(max_drops) if max_drops is not None else MAX_TARGET_DROPS
        if cap < MIN_DROPS:
            raise L.DomainError("drops", f"the budget must be at least {MIN_DROPS} drops, got {cap}")
        n0 = min(max(30, MIN_DROPS), cap)
        probe = optimise(request, n0, cand)
        se0 = probe.stderr(request)
        if se0["n"] is None:
            raise L.ReboundError(_singular_message(request))
        _refuse_undeterminable_n(request, se0, probe)
        # Information is additive: the errors scale like 1/sqrt(N) for a design of the same shape.
        ratio = max((cast(float, se0[nm]) / t) ** 2 for nm, t in absolute.items())  # all determinable (above)
        guess_n = max(MIN_DROPS, math.ceil(n0 * ratio))
        hi = min(guess_n, cap)
        design = optimise(request, hi, cand)
        se = design.stderr(request)
        while not _meets(se, absolute):
            if hi >= cap:
                wanted = ", ".join(f"{nm} ≤ {t:g}" for nm, t in absolute.items())
                raise L.ReboundError(
                    f"--target {wanted} needs more than {cap} drops (best reached with {cap}: "
                    + ", ".join(f"{nm} {se[nm]:.3g}" for nm in absolute if se[nm] is not None)
                    + ")"
                )
            hi = min(cap, max(hi + 1, math.ceil(hi * 1.1)))
            design = optimise(request, hi, cand)
            se = design.stderr(request)
        lo = max(MIN_DROPS - 1, math.floor(0.8 * hi))
        while hi - lo > 1:
            mid = (lo + hi) // 2
            d_mid = optimise(request, mid, cand)
            se_mid = d_mid.stderr(request)
            if _meets(se_mid, absolute):
                hi, design, se = mid, d_mid, se_mid
            else:
                lo = mid
        request = _with_drops(request, hi)
    if request.alpha0_rate is not None:
        request = _at_fit_v_ref(request, design, given_v_ref)
        se = design.stderr(request)
    naive = naive_design(request)
    plan = Plan(
        request=request,
        design=design,
        naive=naive,
        predicted=se,
        naive_stderr=naive.stderr(request),
        sensitivity=sensitivity(request, design, naive),
    )
    if absolute:
        assert targets is not None  # the absolute targets came from them
        plan.target = {
            nm: {"value": targets[nm][0], "relative": targets[nm][1], "absolute": absolute[nm]} for nm in absolute
        }
    return plan


def _at_fit_v_ref(request: PlanRequest, design: Design, given: bool) -> PlanRequest:
    """Return the request with v_ref the fit's on ``design``'s drops (so the plan's α0 is the fit's α0(v_ref)).

    A ``given`` v_ref moves α0 along the guessed α0(v) = α0 (v/v_ref)^m to the new one (the same curve);
    otherwise the guessed α0 was meant at the fit's v_ref and is kept.
    """
    assert request.alpha0_rate is not None and request.alpha0_rate[1] is not None  # set by plan_campaign
    m, v_ref = request.alpha0_rate
    assert v_ref is not None
    names = [request.indenters[j].name for j in design.which]
    bounces = np.where(design.information(request).p_stick < 0.5, design.height, 0.0)  # the expected outcome
    camp = L.campaign_of({i.name: i for i in request.indenters}, names, design.surface, design.height, bounces)
    v_fit = L.fit_v_ref(camp)
    params = request.params
    if given:
        params = params.with_(alpha0=params.alpha0 * (v_fit / v_ref) ** m)
    return replace(request, params=params, alpha0_rate=(m, v_fit))


def _with_drops(request: PlanRequest, drops: int) -> PlanRequest:
    return replace(request, drops=int(drops))


#: Predicted σ(n) [1] of the best design above which n counts as not determinable: n lies in (0, 2), and
#: with σ(n) > 0.5 the 95 % interval (± 0.98) would span the whole of it.  A guess with no adhesion to
#: speak of (h_c far below the lowest drop) predicts σ(n) of 10^7-10^8; the paper's rubber about 0.01-0.05.
N_DETERMINABLE_STDERR = 0.5


def _refuse_undeterminable_n(request: PlanRequest, se: dict[str, float | None], design: Design) -> None:
    """Refuse a plan under whose guess n is not determinable (the σ(n) it would print is not a plan)."""
    sn = se["n"]
    if sn is None or sn <= N_DETERMINABLE_STDERR:
        return
    hc = {
        i.name: L.indenter_critical_height(i, request.params, hertz_constant=L.HERTZ_CONSTANT_PAPER)
        for i in request.indenters
    }
    shown = ", ".join(f"{nm} {h * 1e3:.3g} mm" for nm, h in hc.items())
    raise L.ReboundError(
        f"under this guess n is not determinable: the best design of {len(design)} drops between "
        f"{request.min_height * 1e3:g} and {request.max_height * 1e3:g} mm predicts σ(n) = {sn:.3g} "
        f"(> {N_DETERMINABLE_STDERR:g}; n lies in (0, 2)); predicted h_c: {shown}. A guess without adhesion "
        "that the drops could see cannot be planned for: guess n and kw of an adhesive rubber (--guess), lower "
        "--min-height-mm, or use other indenters"
    )


def _singular_message(request: PlanRequest) -> str:
    hc = {
        i.name: L.indenter_critical_height(i, request.params, hertz_constant=L.HERTZ_CONSTANT_PAPER)
        for i in request.indenters
    }
    shown = ", ".join(f"{nm} {h * 1e3:.3g} mm" for nm, h in hc.items())
    return (
        f"no design between {request.min_height * 1e3:g} and {request.max_height * 1e3:g} mm can determine "
        f"alpha0, n and kw on the guessed rubber (predicted h_c: {shown}); widen the height range or use "
        "other indenters"
    )


#: Parameters a --guess may set.
GUESS_NAMES = ("alpha0", "n", "kw")
#: And those of a power-law α0(v) = α0 (v/v_ref)^m that ``rebound plan`` takes (m [1], v_ref [m s^-1]).
RATE_NAMES = ("m", "v_ref")


def parse_indenters(text: str) -> list[Any]:
    """Indenters from ``ball1,ball3,NAME:D_MM:M_G,...`` (catalog names or custom ones)."""
    out = []
    for raw in text.split(","):
        item = raw.strip()
        if not item:
            continue
        if ":" in item:
            parts = [x.strip() for x in item.split(":")]
            if len(parts) != 3 or not parts[0]:
                raise ReboundError(f"--indenters: a custom indenter is NAME:D_MM:M_G, got '{item}'")
            try:
                d_mm, m_g = float(parts[1]), float(parts[2])
            except ValueError:
                raise ReboundError(
                    f"--indenters: diameter and mass of '{parts[0]}' must be numbers, got '{item}'"
                ) from None
            if not (d_mm > 0 and m_g > 0 and math.isfinite(d_mm) and math.isfinite(m_g)):
                raise ReboundError(f"--indenters: diameter and mass of '{parts[0]}' must be > 0, got '{item}'")
            if L.lookup(parts[0]) is not None:
                # rebound fit would read the sheet's row as the Table I indenter of that name
                raise ReboundError(f"--indenters: custom indenter '{parts[0]}' has a Table I name; choose another")
            out.append(L.Indenter(parts[0], d_mm * 1e-3, m_g * 1e-3))
            continue
        found = L.lookup(item)
        if found is None:
            raise ReboundError(
                f"--indenters: unknown indenter '{item}' (Table I names ball1-ball6, projectile1-projectile4, "
                "or a custom NAME:D_MM:M_G)"
            )
        out.append(found)
    if not out:
        raise ReboundError("--indenters: give at least one indenter")
    return out


def parse_guesses(items: list[str], rate: bool = False) -> dict[str, float]:
    """``--guess NAME=VALUE`` items (alpha0, n, kw in SI; with ``rate`` also m [1] and v_ref [m s^-1])."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, val = item.partition("=")
        name = name.strip()
        if not sep:
            raise ReboundError(f"--guess must be NAME=VALUE (e.g. n=0.3), got '{item}'")
        if name not in GUESS_NAMES + (RATE_NAMES if rate else ()):
            expected = "alpha0, n, kw, m or v_ref" if rate else "alpha0, n or kw"
            raise ReboundError(f"--guess: unknown parameter '{name}' (expected {expected})")
        try:
            x = float(val)
        except ValueError:
            raise ReboundError(f"--guess: {name} value is not a number: '{val.strip()}'") from None
        if not math.isfinite(x):
            raise ReboundError(f"--guess: {name} must be finite, got {val.strip()}")
        out[name] = x
    return out


def build_request(
    *,
    indenters: str,
    drops: int | None,
    min_height_mm: float,
    max_height_mm: float,
    guess: Sequence[str] = (),
    params_file: str | Path | None = None,
    young_modulus: float | None = None,
    poisson: float | None = None,
    k: float | None = None,
    sigma_rel: float = 0.03,
    sigma_abs_mm: float = 1.0,
    target: Sequence[str] = (),
    optimise: str = "n",
    local: bool = False,
    check: int = 0,
    grid_points: int = 121,
) -> tuple[PlanRequest, dict[str, Any]]:
    """Validate the plan's inputs and build the request; return it with the parsed ``--target`` (may be empty).

    Heights are given in [mm] and σ_abs in [mm]; E [Pa], k [m^-n s^n]; a ``--params`` file (parameter JSON or
    a fit's report.json) gives the guess, overridden by ``guess`` items (``NAME=VALUE`` in SI).
    """
    check_plan_sizes(drops, grid_points, check)
    inds = parse_indenters(indenters)
    guesses = parse_guesses(list(guess), rate=True)
    rate_guess = {nm: guesses.pop(nm) for nm in RATE_NAMES if nm in guesses}
    targets = parse_targets(list(target))
    criterion = parse_criterion(optimise)
    if not (math.isfinite(min_height_mm) and min_height_mm > 0):
        raise ReboundError(f"--min-height-mm must be > 0, got {min_height_mm:g}")
    if not (math.isfinite(max_height_mm) and max_height_mm > min_height_mm):
        raise ReboundError(f"--max-height-mm ({max_height_mm:g}) must be above --min-height-mm ({min_height_mm:g})")
    if drops is None and not targets:
        raise ReboundError("give the budget --drops N, or --target NAME=STDERR")
    if drops is not None and drops < 3:
        raise ReboundError(f"--drops must be at least 3 (three parameters are fitted), got {drops}")
    if not (math.isfinite(sigma_rel) and sigma_rel >= 0):
        raise ReboundError(f"--sigma-rel must be >= 0, got {sigma_rel:g}")
    if not (math.isfinite(sigma_abs_mm) and sigma_abs_mm >= 0):
        raise ReboundError(f"--sigma-abs-mm must be >= 0, got {sigma_abs_mm:g}")
    if sigma_rel == 0 and sigma_abs_mm == 0:
        raise ReboundError("--sigma-rel and --sigma-abs-mm cannot both be 0")
    if check == 1:
        raise ReboundError("--check needs at least 2 campaigns")
    if params_file is None:
        base = L.PAPER
    else:
        from reboundfit.params import load_parameters_filled

        # A report that left alpha0, n or kw null (no adhesion found) is no guess: refused unless --guess fills it.
        base = load_parameters_filled(
            params_file, guesses, how="give them with --guess NAME=VALUE (SI), e.g. --guess n=0.55 --guess kw=35"
        )[0]
    changes: dict[str, float] = dict(guesses)
    for name, value in (("young_modulus", young_modulus), ("poisson", poisson), ("k", k)):
        if value is not None:
            changes[name] = value
    params = base.with_(**changes).with_(name="guess") if changes else base.with_(name="guess")
    alpha0_rate = _rate_guess(rate_guess, params_file)
    errors = L.ErrorModel(rebound_abs=sigma_abs_mm * 1e-3, rebound_rel=sigma_rel)
    request = PlanRequest(
        params=params,
        indenters=tuple(inds),
        drops=int(drops) if drops is not None else 30,
        min_height=min_height_mm * 1e-3,
        max_height=max_height_mm * 1e-3,
        errors=errors,
        criterion=criterion,
        robust=not local,
        grid_points=grid_points,
        alpha0_rate=alpha0_rate,
    )
    return request, targets


def _rate_guess(guess: dict[str, float], params_file: str | Path | None) -> tuple[float, float | None] | None:
    """(m, v_ref) of the guessed α0(v) = α0 (v/v_ref)^m: ``--guess m=, v_ref=`` over a power-law report's.

    None when neither gives m (α0 constant); v_ref None: the fit's on the planned drops.
    """
    m, v_ref = rate_of_report(params_file) if params_file is not None else (None, None)
    m, v_ref = guess.get("m", m), guess.get("v_ref", v_ref)
    if m is None:
        if "v_ref" in guess:
            raise ReboundError(
                "--guess v_ref needs m (--guess m=VALUE, or a --params report fitted with --alpha0 power)"
            )
        return None
    lo, hi = L.m_bounds()
    if not lo < m < hi:
        raise ReboundError(f"--guess: m must lie inside the fit's bounds ({lo:g}, {hi:g}), got {m:g}")
    if v_ref is not None and not v_ref > 0:
        raise ReboundError(f"--guess: v_ref [m/s] must be > 0, got {v_ref:g}")
    return float(m), v_ref


def simulate_plan(request: PlanRequest, design: Design, seed: int, params: L.ParameterSet | None = None) -> L.Campaign:
    """One campaign that follows ``design`` drop for drop.

    (rebound 0 = stuck), drawn at ``params`` (default the guess) with the noise of ``request.errors``.
    """
    p = request.params if params is None else params
    rebound = np.zeros(len(design))
    seeds = np.random.SeedSequence(seed).generate_state(2 * len(request.indenters))
    k = 0
    for j, ind in enumerate(request.indenters):
        for surface in ("clean", "talc"):
            rows = np.flatnonzero((design.which == j) & (design.surface == surface))
            if len(rows):
                h = design.height[rows]
                rate = request.rate()
                rebound[rows] = L.simulate_drops(p, ind, surface, h, request.errors, int(seeds[k]), rate)
            k += 1
    table = {i.name: i for i in request.indenters}
    names = [request.indenters[j].name for j in design.which]
    return L.campaign_of(table, names, design.surface, design.height, rebound)


def check_plan(
    plan: Plan,
    campaigns: int,
    seed: int = 0,
    *,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Simulate and fit ``campaigns`` campaigns of the plan; store and return the comparison.

    Campaign ``i`` is simulated from the ``i``-th state of ``SeedSequence(seed)`` and the fits are taken
    in that order, so the result does not depend on ``executor`` (any
    :class:`concurrent.futures.Executor`, given chunks of :data:`CHECK_CHUNK` campaigns; ``None``: here).
    ``progress`` is called with the number of campaigns of each chunk as it is done.

    Returns
    -------
    dict
        ``{"campaigns", "converged", "seed", "time_s", "empirical_stderr", "predicted_stderr",
        "ratio", "mean", "truth", "mean_reported_stderr"}``: per parameter (alpha0, n, kw; and m) the
        standard deviation of the converged fits' estimates, the prediction, their ratio
        (empirical / predicted), the mean estimate, the true value and the mean of the
        stderr the fits themselves reported.
    """
    if int(campaigns) < 2:
        raise L.DomainError("check", f"needs at least 2 campaigns, got {campaigns}")
    check_plan_sizes(None, None, int(campaigns))
    req = plan.request
    names = req.names
    truth = {"alpha0": req.params.alpha0, "n": req.params.n, "kw": req.params.kw}
    if req.alpha0_rate is not None:
        truth["m"] = float(req.alpha0_rate[0])
    est: dict[str, list[float]] = {nm: [] for nm in names}
    rep: dict[str, list[float]] = {nm: [] for nm in names}
    seeds = [int(s) for s in np.random.SeedSequence(seed).generate_state(int(campaigns))]
    chunks = [seeds[i : i + CHECK_CHUNK] for i in range(0, len(seeds), CHECK_CHUNK)]
    t0 = time.perf_counter()
    if executor is None:
        results: Iterable[list[tuple[list[float], list[float | None]] | None]] = (
            check_campaigns(req, plan.design, c) for c in chunks
        )
    else:
        with sigint_held():  # the executor's threads and workers start now, with SIGINT blocked
            results = executor.map(check_campaigns, [req] * len(chunks), [plan.design] * len(chunks), chunks)
    ok = 0
    for chunk, fits in zip(chunks, results, strict=True):
        for fit in fits:
            if fit is None:
                continue
            ok += 1
            for nm, x, se in zip(names, *fit, strict=True):
                est[nm].append(x)
                if se is not None:
                    rep[nm].append(se)
        if progress is not None:
            progress(len(chunk))
    out: dict[str, Any] = {
        "campaigns": int(campaigns),
        "converged": ok,
        "seed": int(seed),
        "time_s": time.perf_counter() - t0,
        "truth": truth,
        "predicted_stderr": dict(plan.predicted),
        "empirical_stderr": {},
        "ratio": {},
        "mean": {},
        "mean_reported_stderr": {},
    }
    for nm in names:
        xs = np.asarray(est[nm])
        sd = float(np.std(xs, ddof=1)) if len(xs) >= 2 else None
        pred = plan.predicted[nm]
        out["empirical_stderr"][nm] = sd
        out["ratio"][nm] = sd / pred if sd is not None and pred else None
        out["mean"][nm] = float(xs.mean()) if len(xs) else None
        out["mean_reported_stderr"][nm] = float(np.mean(rep[nm])) if rep[nm] else None
    plan.check = out
    return out


#: Campaigns of ``check_plan`` per task of an executor (a fit takes tens of ms: fewer, bigger tasks).
CHECK_CHUNK = 8


def check_campaigns(
    request: PlanRequest, design: Design, seeds: Sequence[int]
) -> list[tuple[list[float], list[float | None]] | None]:
    """Simulate and fit one campaign per seed: (α0, n, ⟨k·w⟩) and their stderr, or None if it did not converge.

    The task of :func:`check_plan` on an executor (top level, so it pickles).
    """
    out: list[tuple[list[float], list[float | None]] | None] = []
    model = "constant" if request.alpha0_rate is None else "power"
    for s in seeds:
        camp = simulate_plan(request, design, int(s))
        try:
            fit = L.fit_campaign(camp, request.params, request.errors, model)
        except L.ReboundError:
            out.append(None)
            continue
        values = [fit.value(nm) for nm in request.names]
        if not fit.success or any(x is None or not math.isfinite(x) for x in values):
            out.append(None)
            continue
        errs = [fit.stderr(nm) for nm in request.names]
        out.append(([float(x) for x in values], [None if e is None else float(e) for e in errs]))
    return out


#: Talc drops every temperature of a planned series keeps: the series fit needs α0 from talc at each T.
SERIES_MIN_TALC = 2


def _with_talc(request: PlanRequest, design: Design) -> Design:
    """Return ``design`` with at least :data:`SERIES_MIN_TALC` talc drops.

    When it has fewer, the optimal design of the remaining budget plus that many talc drops from the highest
    height (where a talc drop tells most about α0).
    """
    if int(np.sum(design.surface == "talc")) >= SERIES_MIN_TALC:
        return design
    rest = optimise(request, request.drops - SERIES_MIN_TALC)
    k = SERIES_MIN_TALC
    which = np.concatenate([rest.which, np.arange(k) % len(request.indenters)])
    surface = np.concatenate([rest.surface, np.array(["talc"] * k, dtype=object)])
    height = np.concatenate([rest.height, np.full(k, request.max_height)])
    return Design.of(which, surface, height)


#: The series' shared parameters after the α0 of each temperature in φ (as in the series fit).
SERIES_SHARED = ("n", "kw_ref", "c1", "c2")


@dataclass
class SeriesPlan:
    """A planned temperature series (issue 23): one design per temperature and the series' predicted errors.

    Attributes
    ----------
    temperatures, t_ref
        The temperatures and T_ref [K].
    c1, c2
        The WLF constants at T_ref [1], [K] (the guess when fitted, the held values otherwise).
    fitted_c
        Whether the series fit will fit C1 and C2 (as ``rebound fit --temperature-series`` does without them).
    wlf_source
        Where C1, C2 come from (the fit's own wording).
    requests, designs
        The request at each temperature (the guess with ⟨k·w⟩(T) = ⟨k·w⟩_ref·a_T(T)ⁿ, its share of the
        budget) and its optimal design.
    predicted
        Predicted standard errors of n [1], ⟨k·w⟩_ref [SI], C1 [1], C2 [K]; None where held or not determined.
    reasons
        Why an entry of ``predicted`` is None.
    alpha0_stderr
        Predicted standard error of α0 at each temperature [1] (None if not determined).
    guess
        The guessed rubber at T_ref (``kw`` is ⟨k·w⟩_ref).
    check
        Filled in by :func:`check_series`.
    choice
        Filled in by :func:`choose_temperatures`: the candidates, the chosen and the evenly spaced
        temperatures and their predicted errors.
    """

    temperatures: list[float]
    t_ref: float
    c1: float
    c2: float
    fitted_c: tuple[bool, bool]
    wlf_source: str
    requests: list[PlanRequest]
    designs: list[Design]
    predicted: dict[str, float | None]
    reasons: dict[str, str]
    alpha0_stderr: list[float | None]
    guess: L.ParameterSet
    check: dict[str, Any] | None = None
    choice: dict[str, Any] | None = None


def plan_temperature_series(
    request: PlanRequest,
    temperatures: Sequence[float],
    *,
    t_ref: float | None = None,
    c1: float | None = None,
    c2: float | None = None,
    t_g: float | None = None,
    cache: dict[tuple[float, int], Any] | None = None,
) -> SeriesPlan:
    """Plan a temperature series: the budget split evenly over the temperatures, each optimally designed.

    At each T the guess is ``request.params`` with ⟨k·w⟩(T) = ⟨k·w⟩_ref·a_T(T)ⁿ (Eqs 6-7 with the WLF shift;
    ``params.kw`` is ⟨k·w⟩_ref at T_ref, α0 the same at every T) and its design is :func:`optimise`'s for
    that T alone, keeping :data:`SERIES_MIN_TALC` talc drops (the fit's α0 at each T needs them).  Each
    temperature's expected information about θ_T (:mod:`~reboundfit.plan.information`)
    is mapped to φ = (α0 per T, n, ln⟨k·w⟩_ref, C1, C2) by the chain rule
    (:func:`~reboundfit.plan.information.series_gradient`), summed, and inverted over the entries the fit frees.

    Parameters
    ----------
    request
        The plan of one temperature; ``drops`` is the budget of the whole series.
    temperatures
        The temperatures [K] (at least two, distinct).
    t_ref
        Reference temperature [K] (default: the middle of the series, as the fit).
    c1, c2
        WLF constants at T_ref ([1], [K]) held by the fit; None: fitted (guessed at the paper's T_g, −68 °C).
    t_g
        Glass temperature [K]: the universal constants held (not with ``c1``, ``c2``).
    cache
        Each temperature's design by ``(T, share)``, filled and reused (:func:`choose_temperatures`).

    Raises
    ------
    ReboundError
        A power-law α0 guess (the series fit has a constant α0), fewer than two temperatures, a temperature
        repeated, more WLF constants to fit than the temperatures determine (the fit's own refusal), a share of
        the budget below five drops, or a series that does not determine n.
    """
    if request.alpha0_rate is not None:
        raise L.ReboundError(
            "--temperatures-c plans a constant α0 at each temperature (as the series fit assumes): drop --guess m"
        )
    temps = np.array(sorted(float(t) for t in temperatures))
    if len(temps) < 2:
        raise L.ReboundError("--temperatures-c: a temperature series needs at least two temperatures")
    if np.any(np.diff(temps) <= 0):
        raise L.ReboundError("--temperatures-c: a temperature is given twice")
    t_ref, c1_0, c2_0, fit_c, src = L.wlf_setup(temps, t_ref, c1, c2, t_g)
    m = len(temps)
    shares = [request.drops // m + (1 if i < request.drops % m else 0) for i in range(m)]
    need = MIN_DROPS + SERIES_MIN_TALC
    if min(shares) < need:
        raise L.ReboundError(
            f"--drops {request.drops} over {m} temperatures leaves {min(shares)} drops at some temperature "
            f"(at least {need} each): give --drops {need * m} or more"
        )
    p = request.params
    grads = L.series_gradient(temps, t_ref, p.n, c1_0, c2_0)
    total = np.zeros((m + 4, m + 4))
    requests, designs = [], []
    for i, t in enumerate(temps):
        req, design, info = _series_member(request, float(t), shares[i], (t_ref, c1_0, c2_0), cache)
        total += grads[i].T @ info @ grads[i]
        requests.append(req)
        designs.append(design)
    free = np.array([True] * (m + 2) + [bool(f) for f in fit_c])
    cov_free = L.covariance(total[np.ix_(free, free)])
    cov = np.full((m + 4, m + 4), np.nan)
    if cov_free is not None:
        cov[np.ix_(free, free)] = cov_free
    predicted: dict[str, float | None] = {}
    reasons: dict[str, str] = {}
    for j, nm in enumerate(SERIES_SHARED):
        var = cov[m + j, m + j]
        if not free[m + j]:
            predicted[nm], reasons[nm] = None, "held: given, not measured"
        elif not np.isfinite(var) or var <= 0:
            predicted[nm], reasons[nm] = None, "underdetermined: the planned series does not determine it"
        else:
            predicted[nm] = math.sqrt(var) * (p.kw if nm == "kw_ref" else 1.0)
    if predicted["n"] is None:
        raise L.ReboundError(
            "the planned temperature series does not determine n (singular information): widen the heights, "
            "add indenters or temperatures, or hold the WLF constants (--wlf-tg-c, or --wlf-c1 and --wlf-c2)"
        )
    a0 = [math.sqrt(cov[i, i]) if np.isfinite(cov[i, i]) and cov[i, i] > 0 else None for i in range(m)]
    return SeriesPlan(
        [float(t) for t in temps], t_ref, c1_0, c2_0, (bool(fit_c[0]), bool(fit_c[1])), src,
        requests, designs, predicted, reasons, a0, p,
    )  # fmt: skip


def _series_member(
    request: PlanRequest, t: float, share: int, wlf: tuple[float, float, float], cache: dict | None
) -> tuple[PlanRequest, Design, np.ndarray]:
    """Return one temperature's request, design and total information about θ_T (``cache``: by ``(T, share)``).

    ``wlf`` = (T_ref [K], C1 [1], C2 [K]) shifts the guess: ⟨k·w⟩(T) = ⟨k·w⟩_ref·a_T(T)ⁿ (Eqs 6-7 with WLF).
    """
    key = (round(t, 9), int(share))
    if cache is not None and key in cache:
        return cast(tuple[PlanRequest, Design, np.ndarray], cache[key])
    p = request.params
    kw_t = float(L.kw_at(t, p.kw, p.n, *wlf))
    req = replace(request, params=p.with_(kw=kw_t, name=f"guess at {t - L.ZERO_CELSIUS:g} °C"), drops=int(share))
    design = _with_talc(req, optimise(req))
    out = (req, design, design.information(req).info.sum(axis=0))
    if cache is not None:
        cache[key] = out
    return out


def _simulate_series(sp: SeriesPlan, seed: int) -> list[tuple[float, L.Campaign]]:
    """Return one simulated series of the plan: each temperature's drops drawn at its shifted guess."""
    out = []
    states = np.random.SeedSequence(seed).generate_state(4 * len(sp.temperatures) * len(sp.requests[0].indenters))
    k = 0
    for t, req, d in zip(sp.temperatures, sp.requests, sp.designs, strict=True):
        reb = np.zeros(len(d))
        for j in range(len(req.indenters)):
            for surf in ("clean", "talc"):
                sel = (d.which == j) & (d.surface == surf)
                if sel.any():
                    reb[sel] = L.simulate_drops(req.params, req.indenters[j], surf, d.height[sel], req.errors,
                                                int(states[k]))  # fmt: skip
                k += 1
        names = [req.indenters[int(j)].name for j in d.which]
        out.append((t, L.campaign_of({i.name: i for i in req.indenters}, names, d.surface, d.height, reb)))
    return out


def check_series(sp: SeriesPlan, campaigns: int, seed: int = 0) -> dict[str, Any]:
    """Simulate and fit ``campaigns`` series of the plan (``--check K``); return the scatter beside the prediction.

    Each series is drawn from the closed-form model at each temperature's shifted guess with the stated noise
    and fitted by the series fit (:func:`~reboundfit.fitting.temperature.fit_temperature_series`, its error
    model estimated, the WLF constants held or fitted as planned).  A series whose fit fails or leaves a
    parameter null is not counted for it.

    Returns
    -------
    dict
        ``{"campaigns", "converged", "seed", "time_s", "truth", "predicted_stderr", "empirical_stderr",
        "ratio", "mean"}`` over n, kw_ref [SI], c1, c2 (None where held or fewer than two fits gave it).
    """
    if int(campaigns) < 2:
        raise L.DomainError("check", f"needs at least 2 series, got {campaigns}")
    check_plan_sizes(None, None, int(campaigns))
    g = sp.guess
    truth = {"n": g.n, "kw_ref": g.kw, "c1": sp.c1, "c2": sp.c2}
    wlf: dict[str, float | None] = {"t_ref": sp.t_ref}
    wlf.update({"c1": None, "c2": None} if any(sp.fitted_c) else {"c1": sp.c1, "c2": sp.c2})
    est: dict[str, list[float]] = {nm: [] for nm in SERIES_SHARED}
    seeds = [int(s) for s in np.random.SeedSequence(seed).generate_state(int(campaigns))]
    t0, ok = time.perf_counter(), 0
    for s in seeds:
        try:
            fit = L.fit_series(_simulate_series(sp, s), g, **wlf)
        except L.ReboundError:
            continue
        ok += 1
        for nm in SERIES_SHARED:
            p = fit.parameters[nm]
            if p.fitted and p.value is not None:
                est[nm].append(float(p.value))
    out: dict[str, Any] = {"campaigns": int(campaigns), "converged": ok, "seed": int(seed),
                           "time_s": time.perf_counter() - t0, "truth": truth, "predicted_stderr": dict(sp.predicted),
                           "empirical_stderr": {}, "ratio": {}, "mean": {}}  # fmt: skip
    for nm in SERIES_SHARED:
        xs = np.asarray(est[nm])
        sd = float(np.std(xs, ddof=1)) if len(xs) >= 2 else None
        pred = sp.predicted[nm]
        out["empirical_stderr"][nm] = sd
        out["ratio"][nm] = sd / pred if sd is not None and pred else None
        out["mean"][nm] = float(xs.mean()) if len(xs) else None
    sp.check = out
    return out


#: The WLF form holds from T_g to about T_g + 100 K (docs/temperature.md): the span a chosen series keeps to [K].
WLF_SPAN = 100.0
#: Step of the candidate temperatures of ``--temperature-range-c`` [K] (``--temperature-step-c``).
TEMPERATURE_STEP = 1.0
#: Most candidate temperatures of a chosen series (each is one constant-temperature design).
MAX_TEMPERATURE_CANDIDATES = 1000


def candidate_temperatures(
    candidates: Sequence[float], t_g: float | None, label: str = "--temperature-range-c"
) -> tuple[np.ndarray, list[str]]:
    """Return the candidate temperatures [K] inside the WLF range T_g … T_g + 100 K, and a note when some were not.

    Parameters
    ----------
    candidates
        The temperatures [K] to choose from (a range's grid, or the given list).
    t_g
        The rubber's glass temperature [K]; None: the paper's, −68 °C (the guess the fit starts from).
    label
        The flag named in the messages.

    Raises
    ------
    ReboundError
        No candidate inside the WLF range, or more than :data:`MAX_TEMPERATURE_CANDIDATES`.
    """
    zc = L.ZERO_CELSIUS
    temps = np.unique(np.asarray(candidates, dtype=float))
    tg = L.PAPER_TG if t_g is None else float(t_g)
    whose = "the paper's T_g = −68 °C; give --wlf-tg-c for your rubber" if t_g is None else f"T_g = {tg - zc:g} °C"
    lo, hi = tg, tg + WLF_SPAN
    inside = temps[(temps >= lo - 1e-9) & (temps <= hi + 1e-9)]
    span = f"{lo - zc:g} to {hi - zc:g} °C (T_g to T_g + 100 K, {whose})"
    shown = f"{temps.min() - zc:g} to {temps.max() - zc:g} °C"
    if len(inside) == 0:
        raise L.ReboundError(f"{label}: {shown} is outside the range where the WLF shift holds, {span}")
    if len(inside) > MAX_TEMPERATURE_CANDIDATES:
        raise L.ReboundError(
            f"{label}: {len(inside)} candidate temperatures (at most {MAX_TEMPERATURE_CANDIDATES}): "
            "give a larger --temperature-step-c"
        )
    notes = []
    if len(inside) < len(temps):
        notes.append(
            f"{label}: candidates clipped to {inside.min() - zc:g} to {inside.max() - zc:g} °C "
            f"({len(temps) - len(inside)} of {len(temps)} outside the WLF range {span})"
        )
    return inside, notes


def _reduced(info: np.ndarray, grad: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Return one temperature's information about the shared (n, ln⟨k·w⟩_ref, C1, C2)[free], its α0 profiled out.

    ``info`` is the ``(3, 3)`` information about θ_T and ``grad`` its ``(3, 5)`` ∂θ_T/∂(α0_T, n, ln⟨k·w⟩_ref, C1,
    C2) (:func:`~reboundfit.plan.information.series_gradient`); the α0 of a temperature is in no other, so the
    series' information about the shared entries is the sum of these Schur complements.
    """
    j = grad.T @ info @ grad
    keep = np.concatenate([[True, True, True], free])
    j = j[np.ix_(keep, keep)]
    return j[1:, 1:] - np.outer(j[1:, 0], j[0, 1:]) / j[0, 0]


class _SeriesObjective:
    """The series' criterion of reduced informations ``(..., q, q)``: the constant-T planner's on the shared entries.

    Weighted: Σ weight × predicted variance of n and ln⟨k·w⟩_ref (in logs; α0 differs per temperature and is not
    weighed); D-optimal: −ln det of the information about (n, ln⟨k·w⟩_ref, and C1, C2 when fitted).
    """

    def __init__(self, criterion: Criterion, q: int) -> None:
        self.d_opt = criterion.kind == "d-optimal"
        w = dict(criterion.weights)
        if not self.d_opt and not ({"n", "kw"} & set(w)):
            w = {"n": 1.0}  # only α0 asked: its weight does not choose temperatures
        self.w = np.zeros(q)
        self.w[:2] = [w.get("n", 0.0), w.get("kw", 0.0)]

    @staticmethod
    def describe(criterion: Criterion, fitted_c: bool) -> str:
        """Return the phrase of the series' criterion for the plan."""
        if criterion.kind == "d-optimal":
            return "D-optimal (the determinant of the information about n, ln⟨k·w⟩_ref" + (
                ", C1, C2)" if fitted_c else ")"
            )
        w = {nm: x for nm, x in criterion.weights if nm in ("n", "kw")} or {"n": 1.0}
        shown = {"n": "n", "kw": "ln⟨k·w⟩_ref"}
        parts = [f"{x:g}×var({shown[nm]})" if x != 1 else f"var({shown[nm]})" for nm, x in w.items()]
        return "minimum " + " + ".join(parts)

    def __call__(self, m: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            if self.d_opt:
                sign, logdet = np.linalg.slogdet(m)
                return np.where(sign > 0, -logdet, np.inf)
            try:
                inv = np.linalg.inv(m)
            except np.linalg.LinAlgError:
                return np.full(m.shape[:-2], np.inf)
            f = np.einsum("...ii->...i", inv) @ self.w
            ok = (f > 0) & np.all(np.einsum("...ii->...i", inv) > 0, axis=-1)
            return np.where(ok, np.log(np.where(ok, f, 1.0)), np.inf)


def _exchange(s: np.ndarray, objective: _SeriesObjective, chosen: list[int], max_passes: int = 50) -> list[int]:
    """Fedorov exchanges of whole temperatures: swap a chosen one for a candidate while the criterion improves."""
    chosen = list(chosen)
    total = s[chosen].sum(axis=0)
    current = float(objective(total))
    for _ in range(max_passes):
        improved = False
        for i in range(len(chosen)):
            vals = objective(total - s[chosen[i]] + s)
            vals[chosen] = np.inf
            b = int(np.argmin(vals))
            if vals[b] < current - 1e-10 * (1.0 + abs(current)):
                total = total - s[chosen[i]] + s[b]
                chosen[i], current, improved = b, float(vals[b]), True
        if not improved:
            break
    return sorted(chosen)


def _greedy(s: np.ndarray, objective: _SeriesObjective, k: int) -> list[int]:
    """Add the temperature that lowers the criterion most, ``k`` times (a ridge keeps the first ones invertible)."""
    ridge = 1e-6 * np.einsum("pii->pi", s).mean(axis=0) + 1e-300
    total = np.diag(ridge)
    chosen: list[int] = []
    for _ in range(k):
        vals = objective(total + s)
        vals[chosen] = np.inf
        b = int(np.argmin(vals))
        chosen.append(b)
        total = total + s[b]
    return chosen


def _series_value(sp: SeriesPlan, objective: _SeriesObjective, free: np.ndarray) -> float:
    """Return the criterion of a planned series (its temperatures' reduced informations summed)."""
    grads = L.series_gradient(np.asarray(sp.temperatures), sp.t_ref, sp.guess.n, sp.c1, sp.c2)
    total = sum(
        _reduced(d.information(r).info.sum(axis=0), grads[i][:, [i, -4, -3, -2, -1]], free)
        for i, (r, d) in enumerate(zip(sp.requests, sp.designs, strict=True))
    )
    return float(objective(np.asarray(total)))


def choose_temperatures(
    request: PlanRequest,
    candidates: Sequence[float] | np.ndarray,
    k: int,
    *,
    t_ref: float | None = None,
    c1: float | None = None,
    c2: float | None = None,
    t_g: float | None = None,
    criterion: Criterion | None = None,
    notes: Sequence[str] = (),
) -> SeriesPlan:
    """Choose ``k`` of the candidate temperatures for a series, then plan it (:func:`plan_temperature_series`).

    Each candidate T gets the design of its share of the budget (``drops // k``) at the guess shifted to T; its
    information about the shared φ = (n, ln⟨k·w⟩_ref, and C1, C2 when fitted), its α0 profiled out
    (:func:`_reduced`), adds over the temperatures.  The ``k`` are chosen by greedy addition and by Fedorov
    exchanges of whole temperatures (started from the greedy set and from the evenly spaced one, the better kept)
    to minimise ``criterion`` on φ: by default D-optimality (n, ⟨k·w⟩_ref and the WLF constants at once), or
    the constant-temperature planner's weighted variances of n and ln⟨k·w⟩_ref.  The evenly spaced set is
    planned beside it (``choice["before"]``) and kept when the chosen set is not better (which can happen only
    with unequal shares of the budget).

    Parameters
    ----------
    request
        The plan of one temperature; ``drops`` is the budget of the whole series.
    candidates
        The temperatures to choose from [K] (:func:`candidate_temperatures`).
    k
        How many temperatures (at least 2, and 2 + the WLF constants fitted, as the series fit refuses).
    t_ref
        Reference temperature [K] of the guess and of the WLF constants; default the middle of the candidates.
    c1, c2, t_g
        As :func:`plan_temperature_series`.
    criterion
        What the temperatures minimise (None: D-optimal on φ); each temperature's drops follow ``request.criterion``.
    notes
        Messages to carry into ``choice["notes"]`` (the clipping of the candidates).

    Raises
    ------
    ReboundError
        ``k`` too small for what is fitted, above the number of candidates, or a share below five drops.
    """
    cands = np.unique(np.asarray(candidates, dtype=float))
    k = int(k)
    _check_choice(request, len(cands), k, 0 if t_g is not None else int(c1 is None) + int(c2 is None))
    even = np.linspace(cands.min(), cands.max(), k)
    pool = np.unique(np.concatenate([cands, even]))
    t_ref = float(0.5 * (cands.min() + cands.max())) if t_ref is None else float(t_ref)
    wlf = dict(t_ref=t_ref, c1=c1, c2=c2, t_g=t_g)
    _, c1_0, c2_0, fit_c, _ = L.wlf_setup(pool, t_ref, c1, c2, t_g)
    free = np.asarray(fit_c, dtype=bool)
    criterion = Criterion("d-optimal", ()) if criterion is None else criterion
    objective = _SeriesObjective(criterion, 2 + int(free.sum()))
    cache: dict[tuple[float, int], Any] = {}
    grads = L.series_gradient(pool, t_ref, request.params.n, c1_0, c2_0)
    s = np.stack([
        _reduced(_series_member(request, float(t), request.drops // k, (t_ref, c1_0, c2_0), cache)[2],
                 grads[i][:, [i, -4, -3, -2, -1]], free)
        for i, t in enumerate(pool)
    ])  # fmt: skip
    start = [int(np.argmin(np.abs(pool - t))) for t in even]
    sets = [_exchange(s, objective, start), _exchange(s, objective, _greedy(s, objective, k))]
    best = min(sets, key=lambda c: float(objective(s[c].sum(axis=0))))
    before = plan_temperature_series(request, [float(t) for t in even], **wlf, cache=cache)
    after = plan_temperature_series(request, [float(t) for t in pool[best]], **wlf, cache=cache)
    v_before, v_after = (_series_value(x, objective, free) for x in (before, after))
    out_notes = list(notes)
    if not v_after <= v_before:
        after, v_after = before, v_before
        out_notes.append("the evenly spaced temperatures are kept: no chosen set predicts a smaller target")
    if free.any():
        out_notes.append(
            "C1, C2 fitted: their predicted σ (and ⟨k·w⟩_ref's) are first-order at the guess; in simulation a chosen "
            "set's came out up to 4× larger and no better than evenly spaced (docs/temperature.md): trust the gain "
            "in n, check the rest with --check"
        )
    if criterion.kind != "d-optimal" and "alpha0" in dict(criterion.weights):
        out_notes.append("--optimise alpha0: α0 is each temperature's own, so its weight does not choose temperatures")
    zc = L.ZERO_CELSIUS
    after.choice = {
        "candidates_c": [round(float(t) - zc, 6) for t in cands],
        "n_temperatures": k,
        "chosen_c": [round(t - zc, 6) for t in after.temperatures],
        "evenly_spaced_c": [round(float(t) - zc, 6) for t in even],
        "criterion": _SeriesObjective.describe(criterion, bool(free.any())),
        "criterion_value": {"evenly_spaced": v_before, "chosen": v_after},
        "before": dict(before.predicted),
        "after": dict(after.predicted),
        "notes": out_notes,
    }
    return after


def _check_choice(request: PlanRequest, n_candidates: int, k: int, fitted: int) -> None:
    """Refuse a choice of ``k`` temperatures below what the fit needs (2 + ``fitted`` WLF constants) or the budget."""
    if k < 2 + fitted:
        what = {0: "⟨k·w⟩_ref with the WLF constants held", 1: "⟨k·w⟩_ref and one WLF constant"}
        hold = " (or hold them: --wlf-tg-c, or --wlf-c1 and --wlf-c2)" if fitted else ""
        raise L.ReboundError(
            f"--n-temperatures {k}: a series fitting {what.get(fitted, '⟨k·w⟩_ref, C1 and C2')} needs at least "
            f"{2 + fitted} temperatures{hold}"
        )
    if k > n_candidates:
        raise L.ReboundError(f"--n-temperatures {k} is more than the {n_candidates} candidate temperatures")
    need = MIN_DROPS + SERIES_MIN_TALC
    if request.drops // k < need:
        raise L.ReboundError(
            f"--drops {request.drops} over {k} temperatures leaves {request.drops // k} drops at some temperature "
            f"(at least {need} each): give --drops {need * k} or more"
        )
