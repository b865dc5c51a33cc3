"""Sequential design at the bench: ``rebound next`` and ``rebound watch``.

After every drop the campaign measured so far is refitted with the joint fit (analysis B,
:func:`~reboundfit.fitting.joint.fit_joint`: its likelihood, censored stuck drops and its estimated
error model), warm-started at the previous round's θ.  The next drop is the candidate (indenter,
surface, height on the rig's grid) that minimises the predicted ``Σ var(θ_i)/target_i²`` after it,
the information of the drops made so far plus the candidate's expected Fisher information
(:func:`~reboundfit.plan.information.drop_information`), averaged in logs over the current estimate and
the estimate with n or ⟨k·w⟩ moved (:func:`hedge`: ±30 %, the hedge of ``rebound plan``, until the data
determine them).  A ridge of 1e-6 of an average candidate's information keeps the sum invertible when
the data do not yet determine every parameter, so the first drops are those that identify them (a
parameter the fit cannot determine is taken from the prior guess for the design only, and reported
as null).  The target is met (``done``) when every targeted parameter is fitted, not at a bound, and
its stderr is at most its target.

``done`` also needs the expected (Fisher) stderr of the drops made, at the worst hedging scenario, to
meet the target: stopping on the fit's stderr alone covered n in 72 % of 18 simulated labs.  The hedge is
twice the fit's relative stderr of n and ⟨k·w⟩ once the data determine them (at most plan's ±30 %).

Measured (``benchmarks/sequential.py --labs 40``: closed-form lab, E 1.2 MPa, n 0.7, α0 0.55, ⟨k·w⟩ 35.15,
2 % + 0.3 mm noise, Table I's six balls, 10-1000 mm in 1 mm steps, 6 starting drops, prior the paper's
rubber): σ(n) ≤ 0.005 after a median of 22 drops (90 % of labs ≤ 32), 38/40 labs within 40 drops, all
within 60 (max 54); the final 95 % interval held n in 92 % of the 40 labs.  A round on a 40-drop file:
0.17-0.20 s wall and CPU, three quarters in the fit (load average 4.6 on 2 cores); the whole command
2.8-3.2 s, mostly Python start-up and the scipy imports.  Known weakness: the information ignores the
error model's own parameters, so a design can repeat one drop just above a ball's h_c while the
estimated σ_rel drifts and σ(n) stalls (3/40 labs before the fit took σ from replicates).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reboundfit.plan import information as L
from reboundfit.plan.design import SHIFT
from reboundfit.plan.information import NAMES, drop_information

#: Candidate heights between the rig's limits (log-spaced, then rounded to the height step).
GRID_POINTS = 121


@dataclass(frozen=True)
class NextRequest:
    """What a round of ``rebound next`` depends on (SI).

    Attributes
    ----------
    indenters
        The indenters on hand (unique names).
    prior
        The guessed rubber: E [Pa], ν, k fixed; α0, n, ⟨k·w⟩ used for the design until the data
        determine them.
    targets
        Target stderr of each named parameter (alpha0 [1], n [1], kw [SI]), absolute.
    min_height, max_height, height_step
        The rig's limits and the resolution of its height scale [m].
    errors
        Error model the fit starts from (σ_abs [m], σ_rel [1]); the fit estimates σ from the data.
    robust
        Hedge the design over n, ⟨k·w⟩ moved by ±30 % (as ``rebound plan``).
    """

    indenters: tuple[L.Indenter, ...]
    prior: L.ParameterSet
    targets: dict[str, float]
    min_height: float = 0.01
    max_height: float = 1.0
    height_step: float = 0.001
    errors: L.ErrorModel = field(default_factory=L.ErrorModel)
    robust: bool = True

    def __post_init__(self) -> None:
        if not self.indenters:
            raise L.ReboundError("--indenters: give at least one indenter")
        if not self.targets:
            raise L.ReboundError("give --target NAME=STDERR (e.g. n=0.005)")
        if not (0 < self.min_height < self.max_height and math.isfinite(self.max_height)):
            raise L.ReboundError(
                f"--max-height-mm ({self.max_height * 1e3:g}) must be above --min-height-mm "
                f"({self.min_height * 1e3:g}) > 0"
            )
        if not (0 < self.height_step <= self.max_height - self.min_height):
            raise L.ReboundError(f"--height-step-mm must be > 0 and within the range, got {self.height_step * 1e3:g}")


@dataclass
class NextDrop:
    """One round: the next drop, the current errors and the predicted ones after the drop.

    Attributes
    ----------
    indenter, surface, drop_height
        The drop to make now (height [m], on the rig's grid); None when ``done``.
    done
        Every target met by the current fit.
    stderr, predicted_stderr, expected_stderr
        Current fit's stderr of alpha0 [1], n [1], kw [SI] (None where not determined), predicted
        after the next drop, and the expected (Fisher) stderr of the drops made at the estimate.
    value, ci
        Current fitted values and 95 % intervals (None where not determined).
    estimate
        The θ the design used (fitted where determined, else the prior's).
    theta
        The fit's θ (warm start of the next round), or None.
    warnings
        ``{"code", "message"}`` of the fit and of the design.
    n_drops
        Drops in the campaign.
    """

    indenter: str | None
    surface: str | None
    drop_height: float | None
    done: bool
    stderr: dict[str, float | None]
    predicted_stderr: dict[str, float | None]
    expected_stderr: dict[str, float | None]
    value: dict[str, float | None]
    ci: dict[str, tuple[float, float] | None]
    estimate: L.ParameterSet
    theta: np.ndarray | None
    warnings: list[dict[str, str]]
    n_drops: int

    def to_dict(self) -> dict[str, Any]:
        """Return the ``--json`` object (heights in mm, the rest SI)."""
        nxt = None
        if self.drop_height is not None:
            nxt = {"indenter": self.indenter, "surface": self.surface, "drop_height_mm": self.drop_height * 1e3}
        return L.json_safe(
            {
                "next": nxt,
                "done": self.done,
                "stderr": self.stderr,
                "predicted_stderr": self.predicted_stderr,
                "expected_stderr": self.expected_stderr,
                "value": self.value,
                "ci95": {k: (None if v is None else list(v)) for k, v in self.ci.items()},
                "target": None,
                "n_drops": self.n_drops,
                "warnings": self.warnings,
            }
        )


def candidate_grid(request: NextRequest) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the candidate drops ``(which, surface, height)``.

    Every indenter on clean, and talc, at log-spaced heights rounded to the rig's step [m] and kept
    within its limits.
    """
    step = request.height_step
    hs = np.geomspace(request.min_height, request.max_height, GRID_POINTS)
    hs = np.round(hs / step) * step
    lo = math.ceil(request.min_height / step - 1e-9) * step
    hi = math.floor(request.max_height / step + 1e-9) * step
    hs = np.unique(np.round(np.clip(hs, lo, hi), 12))
    m = len(request.indenters)
    which = np.concatenate([np.repeat(np.arange(m), len(hs)), np.zeros(len(hs), dtype=int)])
    surface = np.array(["clean"] * (m * len(hs)) + ["talc"] * len(hs), dtype=object)
    return which, surface, np.concatenate([np.tile(hs, m), hs])


def fit_so_far(campaign: L.Campaign, request: NextRequest, start: np.ndarray | None = None) -> Any:
    """Return the joint fit of the drops so far.

    (covariance intervals, σ estimated, no free-h_c variant), warm-started at ``start``; None when nothing can be fitted
    yet (no talc rebound, no bounce).
    """
    try:
        return L.fit_estimated(campaign, request.prior, request.errors, start)
    except L.DomainError:
        raise
    except L.ReboundError:
        return None


def _fitted(fit: Any) -> dict[str, tuple[float | None, float | None, tuple[float, float] | None]]:
    """(value, stderr, ci) of alpha0, n, kw; stderr and ci None unless fitted, not held, not at a bound."""
    out: dict[str, tuple[float | None, float | None, tuple[float, float] | None]] = {}
    at_bound: set[str] = set()
    if fit is not None and fit.theta is not None and fit.theta_bounds is not None:
        lo, hi = fit.theta_bounds
        th = np.asarray(fit.theta, dtype=float)
        tol = 1e-6 * (1.0 + np.abs(th))
        at_bound = {nm for j, nm in enumerate(NAMES) if th[j] <= lo[j] + tol[j] or th[j] >= hi[j] - tol[j]}
    for nm in NAMES:
        if fit is None or nm not in fit.fitted or nm in at_bound or not fit.success:
            out[nm] = (None, None, None)  # not determined, held or at a bound: null, not a number
            continue
        par = fit.parameters[nm]
        ok = par.stderr is not None and math.isfinite(par.stderr) and par.ci_low is not None
        out[nm] = (par.value if ok else None, par.stderr if ok else None, (par.ci_low, par.ci_high) if ok else None)
    return out


def _errors_of(fit: Any, request: NextRequest) -> L.ErrorModel:
    """Return the fit's (estimated) error model, for the information; the request's before any fit."""
    if fit is None or not fit.error_model:
        return request.errors
    em = fit.error_model
    return L.ErrorModel(
        rebound_abs=float(em["sigma_abs_m"]["value"]),
        rebound_rel=float(em["sigma_rel"]["value"]),
        critical_rel=float(em["critical_rel"]["value"]),
        censor_rel=em.get("censor_rel"),
    )


def _estimate(fitted: dict, request: NextRequest) -> L.ParameterSet:
    """Return the fitted values where the data determine them (a stderr), else the prior's (design only)."""
    changes = {nm: v for nm, (v, se, _) in fitted.items() if v is not None and se is not None}
    try:
        return request.prior.with_(**changes, name="current estimate")
    except L.ReboundError:
        return request.prior


def hedge(estimate: L.ParameterSet, shifts: dict[str, float]) -> list[tuple[str, L.ParameterSet]]:
    """Return the estimate and the estimate with n or ⟨k·w⟩ moved by ± their relative shift.

    (default ±30 %, the hedge of ``rebound plan``); moves outside n's domain are left out.
    """
    out = [("estimate", estimate)]
    for name in ("n", "kw"):
        f = shifts.get(name, SHIFT)
        for sign in (-1.0, 1.0):
            try:
                out.append(
                    (f"{name} {sign * f:+.1%}", estimate.with_(**{name: getattr(estimate, name) * (1 + sign * f)}))
                )
            except L.ReboundError:
                continue
    return out


def _shifts(fitted: dict, estimate: L.ParameterSet) -> dict[str, float]:
    """Relative hedge of n and ⟨k·w⟩.

    Twice the fit's relative stderr once the data determine it, never more than plan's ±30 % (which applies before).
    """
    out = {}
    for nm in ("n", "kw"):
        se = fitted[nm][1]
        out[nm] = SHIFT if se is None else min(SHIFT, 2.0 * se / getattr(estimate, nm))
    return out


def _worst(expected: list[tuple[L.ParameterSet, np.ndarray]]) -> dict[str, float | None]:
    """Largest expected stderr over the hedging scenarios (None when singular at any)."""
    out: dict[str, float | None] = dict.fromkeys(NAMES, 0.0)
    for p, info in expected:
        se = L.standard_errors(info, p)
        for nm in NAMES:
            cur, new = out[nm], se[nm]
            out[nm] = None if new is None or cur is None else max(cur, new)
    return out


def choose(
    campaign: L.Campaign,
    request: NextRequest,
    estimate: L.ParameterSet,
    errors: L.ErrorModel,
    observed_info: np.ndarray | None = None,
    shifts: dict[str, float] | None = None,
) -> tuple[int, np.ndarray, list[tuple[L.ParameterSet, np.ndarray]]]:
    """Index of the best candidate of :func:`candidate_grid`.

    The information after it at ``estimate``, and the expected information of the drops made at each hedging scenario
    ``(params, info)``.

    The information so far is the expected information of the drops made (at each hedging scenario)
    or, at the estimate, ``observed_info`` (the inverse of the fit's covariance) when given.
    """
    which, surface, height = candidate_grid(request)
    order = [i.name for i in request.indenters]
    d = campaign.drops
    known = np.isin(d.indenter, order)
    made = (np.array([order.index(x) for x in d.indenter[known]], dtype=int), d.surface[known], d.drop_height[known])
    sc = hedge(estimate, shifts or {}) if request.robust else [("estimate", estimate)]
    t = np.array([request.targets.get(nm, 0.0) for nm in NAMES])
    vals = []
    totals = []
    expected = []
    for s, (_, p) in enumerate(sc):
        cand = drop_information(request.indenters, which, surface, height, p, errors).info
        if len(made[0]):
            now = drop_information(request.indenters, *made, p, errors).info.sum(axis=0)
        else:
            now = np.zeros((3, 3))
        expected.append((p, now))
        if s == 0 and observed_info is not None:
            now = observed_info
        ridge = 1e-6 * np.einsum("cii->ci", cand).mean(axis=0) + 1e-300
        now = now + np.diag(ridge)
        totals.append(now)
        # variances of α0, n, ⟨k·w⟩ (= kw² var ln kw) over their targets², summed
        w = np.where(t > 0, 1.0 / np.where(t > 0, t, 1.0) ** 2, 0.0) * np.array([1.0, 1.0, p.kw**2])
        with np.errstate(all="ignore"):
            var = np.einsum("cii->ci", np.linalg.inv(now[None] + cand))
            f = var @ w
        vals.append(np.where(f > 0, np.log(f), np.inf))
    best = int(np.argmin(np.mean(vals, axis=0)))
    info_best = drop_information(
        request.indenters, which[best : best + 1], surface[best : best + 1], height[best : best + 1], estimate, errors
    ).info[0]
    return best, totals[0] + info_best, expected


def next_drop(campaign: L.Campaign, request: NextRequest, start: np.ndarray | None = None) -> NextDrop:
    """One round at the bench.

    Refit the drops so far, say whether the targets are met, and choose the next drop (module docstring).

    Parameters
    ----------
    campaign
        The drops so far (SI), possibly very few.
    request
        Indenters, prior, targets, rig limits (:class:`NextRequest`).
    start
        θ of the previous round (warm start), or None.
    """
    fit = fit_so_far(campaign, request, start)
    fitted = _fitted(fit)
    warnings = [] if fit is None else [{"code": w.code, "message": w.message} for w in fit.warnings]
    if fit is None:
        warnings.append(
            {
                "code": "underdetermined",
                "message": "nothing can be fitted yet (no talc rebound, no "
                "bounce): the next drop is chosen at the prior guess",
            }
        )
    estimate = _estimate(fitted, request)
    stderr = {nm: fitted[nm][1] for nm in NAMES}
    done = all((x := stderr[nm]) is not None and x <= t for nm, t in request.targets.items())
    errors = _errors_of(fit, request)
    observed = _observed_info(fit, fitted)
    best, after, expected = choose(campaign, request, estimate, errors, observed, _shifts(fitted, estimate))
    exp_se = _worst(expected) if fit is not None else dict.fromkeys(NAMES)
    # done only when the fit's stderr and the expected (Fisher) one at the estimate both meet the
    # target: stopping on the fit's alone, whose probit information is noisy, undercovers (docstring)
    done = done and all((x := exp_se[nm]) is not None and x <= t for nm, t in request.targets.items())
    which, surface, height = candidate_grid(request)
    pred = L.standard_errors(after, estimate)
    if observed is None:  # not every parameter determined yet: no prediction for the undetermined
        pred = {nm: (pred[nm] if stderr[nm] is not None else None) for nm in NAMES}
    return NextDrop(
        indenter=None if done else request.indenters[int(which[best])].name,
        surface=None if done else str(surface[best]),
        drop_height=None if done else float(height[best]),
        done=done,
        stderr=stderr,
        predicted_stderr=stderr if done else pred,
        expected_stderr=exp_se,
        value={nm: fitted[nm][0] for nm in NAMES},
        ci={nm: fitted[nm][2] for nm in NAMES},
        estimate=estimate,
        theta=None if fit is None or fit.theta is None else np.asarray(fit.theta, dtype=float),
        warnings=warnings,
        n_drops=len(campaign.drops.drop_height),
    )


def _observed_info(fit: Any, fitted: dict) -> np.ndarray | None:
    """Inverse of the fit's covariance of θ when every parameter is determined, else None."""
    if fit is None or any(fitted[nm][1] is None for nm in NAMES):
        return None
    cov = np.asarray(fit.covariance, dtype=float)
    if not np.all(np.isfinite(cov)):
        return None
    try:
        return np.linalg.inv(cov)
    except np.linalg.LinAlgError:
        return None


def lab_round(
    params: L.ParameterSet, indenter: L.Indenter, surface: str, height: float, errors: L.ErrorModel, seed: int
) -> float:
    """Return a simulated drop [m] (0 = stuck) from the closed-form lab."""
    return float(L.simulate_drops(params, indenter, surface, np.array([height]), errors, seed)[0])


def append_drop(campaign: L.Campaign, indenter: L.Indenter, surface: str, height: float, rebound: float) -> L.Campaign:
    """Return the campaign with one more drop (SI)."""
    d = campaign.drops
    table = dict(campaign.indenters)
    table.setdefault(indenter.name, indenter)
    return L.campaign_of(
        table,
        np.append(d.indenter, indenter.name),
        np.append(d.surface, surface),
        np.append(d.drop_height, height),
        np.append(d.rebound_height, rebound),
    )


def run_loop(
    truth: L.ParameterSet,
    request: NextRequest,
    start_drops: Sequence[tuple[str, str, float]],
    lab_errors: L.ErrorModel,
    seed: int,
    max_drops: int = 60,
) -> tuple[NextDrop, list[NextDrop]]:
    """Simulate a lab following ``next`` from ``start_drops``.

    (indenter name, surface, height [m]) until the target is met or ``max_drops``; return the last round and every
    round.
    """
    table = {i.name: i for i in request.indenters}
    campaign = L.campaign_of(table, [], [], [], [])
    for j, (nm, surf, h) in enumerate(start_drops):
        campaign = append_drop(
            campaign, table[nm], surf, h, lab_round(truth, table[nm], surf, h, lab_errors, seed * 1000 + j)
        )
    rounds: list[NextDrop] = []
    theta = None
    while True:
        r = next_drop(campaign, request, theta)
        rounds.append(r)
        theta = r.theta
        if r.done or r.n_drops >= max_drops:
            return r, rounds
        assert r.indenter is not None and r.surface is not None and r.drop_height is not None  # not done
        ind = table[r.indenter]
        rb = lab_round(truth, ind, r.surface, r.drop_height, lab_errors, seed * 1000 + r.n_drops)
        campaign = append_drop(campaign, ind, r.surface, r.drop_height, rb)


def draw_watch(campaign: L.Campaign, rounds: Sequence[NextDrop], path: Any) -> None:
    """Fig 4 (h' against h per indenter on clean, talc together.

    Eq 22 and Eq 18 at the current estimate) beside the history of the stderr of n [1], to a PNG at ``path``.
    """
    from matplotlib.figure import Figure

    last = rounds[-1]
    p = last.estimate
    d = campaign.drops
    names = [nm for nm in dict.fromkeys(d.indenter[d.surface == "clean"])]
    ncols = min(4, len(names) + 2)
    nrows = math.ceil((len(names) + 2) / ncols)
    fig = Figure(figsize=(2.3 * ncols, 2.1 * nrows), layout="constrained")
    axes = list(fig.subplots(nrows, ncols, squeeze=False).ravel())
    for extra in axes[len(names) + 2 :]:
        extra.set_visible(False)
    axes = axes[: len(names) + 2]
    for ax, nm in zip(axes, [*names, "talc"], strict=False):
        sel = (d.surface == "talc") if nm == "talc" else (d.surface == "clean") & (d.indenter == nm)
        h, r = d.drop_height[sel], d.rebound_height[sel]
        ax.plot(h * 1e3, r * 1e3, "o", ms=3, color="k" if nm == "talc" else "C0")
        grid = np.geomspace(max(h.min(), 1e-4) * 0.8, h.max() * 1.1, 200) if len(h) else np.geomspace(1e-3, 1, 2)
        if nm == "talc":
            ax.plot(grid * 1e3, p.alpha0 * grid * 1e3, "-", color="C1", lw=1)
        else:
            hc = L.indenter_critical_height(campaign.indenters[nm], p, hertz_constant=L.HERTZ_CONSTANT_PAPER)
            curve = np.asarray(L.rebound_height(grid, hc, p.alpha0, p.n), dtype=float)  # Eq 22, 0 below h_c
            ax.plot(grid * 1e3, curve * 1e3, "-", color="C1", lw=1)
        ax.set_title(nm, fontsize=8)
        ax.set_xlabel("h [mm]", fontsize=7)
        ax.tick_params(labelsize=6)
    for j in range(0, len(axes) - 1, ncols):
        axes[j].set_ylabel("h' [mm]", fontsize=7)
    ax = axes[-1]
    xs = [r.n_drops for r in rounds if r.stderr["n"] is not None]
    ax.semilogy(xs, [r.stderr["n"] for r in rounds if r.stderr["n"] is not None], "o-", ms=3)
    ax.set_xlabel("drops", fontsize=7)
    ax.set_title("stderr of n", fontsize=8)
    ax.tick_params(labelsize=6)
    fig.savefig(path, format="png", dpi=110)


def format_round(r: NextDrop, targets: dict[str, float]) -> str:
    """Return the terminal text of one round."""

    def show(v: float | None) -> str:
        return "null (not determined yet)" if v is None else f"{v:.3g}"

    lines = [f"{r.n_drops} drops so far"]
    for nm in NAMES:
        tgt = f"  (target {targets[nm]:g})" if nm in targets else ""
        shown = "null (not determined yet)" if r.stderr[nm] is None else f"{r.value[nm]:.3g} ± {r.stderr[nm]:.3g}"
        lines.append(f"  {nm:6s} {shown}{tgt}")
    if r.done:
        lines.append("done: every target is met; stop here")
    else:
        pred = ", ".join(f"{nm} {show(r.predicted_stderr[nm])}" for nm in targets)
        short = [nm for nm, t in targets.items() if (x := r.stderr[nm]) is not None and x <= t]
        if short:
            exp = ", ".join(f"{nm} {show(r.expected_stderr[nm])}" for nm in short)
            lines.append(f"not done: the fit meets the target, the expected stderr of these drops does not ({exp})")
        assert r.drop_height is not None  # a next drop unless done
        lines.append(f"next drop: {r.indenter} on {r.surface} from {r.drop_height * 1e3:.4g} mm")
        lines.append(f"  predicted stderr after it: {pred}")
    return "\n".join(lines)
