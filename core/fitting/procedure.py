"""Analysis A: the paper's own reduction procedure, step by step.

The steps follow the paper's "Experimental results and discussion":

1. **α0** from the talc runs (the rectilinear curve II of Fig 4): ``α0 = Σh'/Σh`` over every talc
   drop that bounced (each h'/h weighted by its h, which keeps low drops with few-mm rebounds from
   dominating), with a standard error from the scatter.
2. **⟨k·w⟩ from Eq 17** for each indenter with a measured critical height: Eq 17 solved for kw in log
   space, ``ln kw = (6−3n)/10·ln h_c − ln A(kw=1) + ln B``, with α0 from step 1 and an *assumed* n.
   The paper used n = 0.55 from its earlier rolling experiments (ref. 28) to draw its curves, so the
   default here is :data:`PAPER_N` = 0.55 (``n_assumed``; ``rebound fit --procedure-n`` changes it).
   ⟨k·w⟩ is the mean over the indenters, its standard error the scatter of the indenters' values.
   An indenter measured several times enters with the geometric mean of its critical heights.
3. **ψ and n from Eq 19**: the log-log regression of h_c on the diameter, over geometrically similar
   balls only (M ∝ D³: every M/D³ of the set within :data:`SIMILARITY_TOLERANCE` of each other).
   Table I projectiles are excluded (a spherical cap on a body of another shape), and so is every
   indenter that is not similar to the largest similar set; each exclusion is reported.
   ``n = 2 + 10/(3ψ)`` with its standard error by error propagation.
4. **β and n from Eqs 25-26**: the log-log regression of ``(α0 h − h')/h_c`` on ``h/h_c`` over all
   clean bounces of the indenters with a measured h_c (the master curve, Fig 8); the intercept should
   be ln α0.  Points with ``α0 h − h' <= 0`` (noise at large h) have no logarithm: they are excluded
   and listed.  ``n = (10β − 4)/3``.
5. **w = ⟨k·w⟩/k**.

Every quantity that cannot be computed from the data (no talc runs, a single indenter, projectiles
only, ...) is returned as ``None`` with a note saying why and what is missing; nothing raises.
Regressions are ordinary least squares in numpy (no scipy import).  Standard errors: from the scatter
for α0; for ⟨k·w⟩ the indenters' scatter combined with α0's error (common to all of them, through
Eq 17's B ∝ α0^((8−n)/10)); for ψ the regression's; for β the regression's combined with α0's
(refitting the master curve at α0 ± its standard error), since every ordinate (α0 h − h')/h_c
depends on α0.  The paper propagates neither.  In 200 simulated campaigns like the sample
(``reboundfit.simulation.closed_form.synthetic_campaign(repeats=2)``, seeds 0-199) the ±2 stderr intervals held the
truth in 88 % (α0), 91.5 % (⟨k·w⟩) and 90 % (β) of the trials, but only 82.5 % for ψ: Table I's
balls are similar only to about 2 %, which biases ψ (−2.28 instead of −2.30 for n = 0.55, even
without noise).

The results of the paper's procedure (analysis A): estimates with their errors, the master-curve points, notes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reboundfit import validate as v
from reboundfit.campaign.data import Campaign, rows_by_name
from reboundfit.catalog import Indenter
from reboundfit.diagnostics import Diagnostic, DomainError
from reboundfit.equations.contact import elastic_constant
from reboundfit.equations.heights import log_critical_height, log_kw_from_critical_height, n_from_beta, n_from_psi
from reboundfit.params import PAPER
from reboundfit.units import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY

#: How the note of a master-curve intercept far from the talc α0 begins (its code is ``alpha0_conflict``).
ALPHA0_CONFLICT = "master curve: its intercept"
#: How the note of an n from ψ or β far from the assumed n begins (its code is ``procedure_n_mismatch``).
N_MISMATCH = "n assumed in Eq 17"


@dataclass(frozen=True)
class Estimate:
    """A value with its standard error; ``None`` where undefined."""

    value: float | None
    stderr: float | None = None
    #: Residual degrees of freedom of the regression behind ``stderr`` (None: not a regression's).
    dof: int | None = None

    def to_dict(self) -> dict[str, float | None]:
        """``{"value", "stderr"}`` with None for undefined (never NaN)."""
        return {"value": clean_number(self.value), "stderr": clean_number(self.stderr)}


UNDEFINED = Estimate(None, None)


@dataclass(frozen=True)
class MasterPoints:
    """The clean bounces on the master curve of Eq 25 (``x = h/h_c``, ``y = (α0 h − h')/h_c``)."""

    indenter: np.ndarray
    x: np.ndarray
    y: np.ndarray
    used: np.ndarray  # bool: y > 0, entered the regression
    source: np.ndarray
    row: np.ndarray
    drop_height: np.ndarray
    rebound_height: np.ndarray


@dataclass(frozen=True)
class ProcedureResult:
    """Result of :func:`paper_procedure` (SI units).

    Attributes
    ----------
    alpha0
        Resilience from the talc runs [1], and ``n_talc`` the number of talc bounces used.
    n_assumed
        The n used in Eq 17 for ⟨k·w⟩ and for the procedure's h_c.
    kw_by_indenter
        ``{name: (measured h_c [m] (geometric mean), number of measurements, kw [J m^-(2+n) s^n])}``.
    kw, w
        Mean ⟨k·w⟩ [J m^-(2+n) s^n] and w = kw/k [J m^-2].
    psi, n_from_psi
        Slope of ln h_c on ln D over the similar balls (Eq 19) and the n it implies.
    psi_indenters, psi_excluded
        Indenters used for ψ, and ``{name: reason}`` for those left out.
    beta, n_from_beta, master_intercept
        Master-curve slope (Eq 25), n from Eq 26, and exp(intercept) (Eq 25 says it is α0).
    master
        The master-curve points, or None.
    critical_heights
        ``{name: h_c [m]}`` from Eq 17 with α0, ``n_assumed`` and the mean ⟨k·w⟩, for every indenter.
    notes
        What could not be computed and why, what was excluded.
    """

    alpha0: Estimate
    n_talc: int
    n_assumed: float
    k: float
    kw_by_indenter: dict[str, tuple[float, int, float | None]]
    kw: Estimate
    w: Estimate
    psi: Estimate
    psi_intercept: float | None
    n_from_psi: Estimate
    psi_indenters: list[str]
    psi_excluded: dict[str, str]
    beta: Estimate
    n_from_beta: Estimate
    master_intercept: Estimate
    master: MasterPoints | None
    n_master_excluded: int
    critical_heights: dict[str, float]
    notes: list[str] = field(default_factory=list)
    #: ``{name: (highest stuck, lowest bounce) [m]}`` when h_c was bracketed from the drops (no measured h_c).
    brackets: dict[str, tuple[float, float]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict in SI (None where undefined)."""
        excluded = []
        if self.master is not None:
            m = self.master
            for i in np.flatnonzero(~m.used):
                excluded.append(
                    {
                        "indenter": str(m.indenter[i]),
                        "source": str(m.source[i]),
                        "row": int(m.row[i]),
                        "drop_height_m": float(m.drop_height[i]),
                        "rebound_height_m": float(m.rebound_height[i]),
                    }
                )
        return {
            "alpha0": {**self.alpha0.to_dict(), "n_talc": self.n_talc},
            "n_assumed": self.n_assumed,
            "k": self.k,
            "kw": self.kw.to_dict(),
            "w": self.w.to_dict(),
            "kw_by_indenter": [
                {"indenter": name, "critical_height_measured_m": hc, "n_measurements": count, "kw": clean_number(kw)}
                for name, (hc, count, kw) in self.kw_by_indenter.items()
            ],
            "psi": self.psi.to_dict(),
            "n_from_psi": self.n_from_psi.to_dict(),
            "psi_indenters": list(self.psi_indenters),
            "psi_excluded": [{"indenter": k, "reason": r} for k, r in self.psi_excluded.items()],
            "beta": self.beta.to_dict(),
            "n_from_beta": self.n_from_beta.to_dict(),
            "master_intercept_alpha0": self.master_intercept.to_dict(),
            "master_points_used": 0 if self.master is None else int(self.master.used.sum()),
            "master_points_excluded": excluded,
            "critical_heights_m": {k: clean_number(x) for k, x in self.critical_heights.items()},
            "critical_height_brackets_m": {k: [lo, hi] for k, (lo, hi) in self.brackets.items()},
            "notes": list(self.notes),
        }

    def diagnostics(self) -> list[Diagnostic]:
        """Return the notes as warnings with a code (a disagreement of the two α0 is ``alpha0_conflict``)."""
        return [Diagnostic(_note_code(n), f"procedure: {n}") for n in self.notes]


def _note_code(note: str) -> str:
    if note.startswith(ALPHA0_CONFLICT):
        return "alpha0_conflict"
    if note.startswith(N_MISMATCH):
        return "procedure_n_mismatch"
    return "procedure_note"


def clean_number(x: float | None) -> float | None:
    """Return ``x`` as a float, or None where it is None or not finite."""
    return None if x is None or not math.isfinite(x) else float(x)


#: The n the paper assumed in Eq 17 (from its rolling experiments, ref. 28).
PAPER_N: float = 0.55
#: Geometric similarity: the largest and smallest M/D³ of a set differ by at most this fraction.
SIMILARITY_TOLERANCE: float = 0.10


#: Two-sided level of the ``procedure_n_mismatch`` test, shared by the n from ψ and from β (Šidák), as
#: ``checks.ALARM_P`` of the adequacy tests (checks imports this module, so the value is repeated here).
N_MISMATCH_P: float = 1e-3


def _two_sided_p(gap: float, dof: int | None) -> float:
    """Return the two-sided p [1] of a standardised gap: Student t on ``dof`` degrees of freedom, else normal."""
    from scipy.special import ndtr, stdtr

    return float(2.0 * (stdtr(dof, -abs(gap)) if dof is not None else ndtr(-abs(gap))))


def _n_mismatch(n0: float, n_psi: Estimate, n_beta: Estimate, notes: list[str]) -> None:
    """Note an n from ψ or β that contradicts the n assumed in Eq 17 (⟨k·w⟩ and h_c are then biased).

    Each estimate's gap (n̂ − n0)/stderr, its stderr combining the regression's and the h_c brackets'
    (and α0's for β), is a Student t on the regression's residual dof: ψ often rests on 3 balls (1 dof),
    where a 3σ gap has p = 0.2.  The note is raised when a p falls below :data:`N_MISMATCH_P`, Šidák
    corrected for the number of estimates tested.  Measured (``paper_procedure`` on the cells of
    ``benchmarks/coverage.py``, 200 seeds each, docs/coverage.md): 0-20.5 % of correct-model campaigns
    (82 % on ``crowded``) with the former |gap| > 3 (normal) rule, 0-1 % with this one.
    """
    tested = [
        (lb, e, e.value, e.stderr)
        for lb, e in (("ψ (Eq 19)", n_psi), ("β (Eq 26)", n_beta))
        if e.value is not None and e.stderr
    ]
    level = 1.0 - (1.0 - N_MISMATCH_P) ** (1.0 / max(len(tested), 1))
    for label, est, value, stderr in tested:
        if value is None or stderr is None:  # filtered above; says so to the type checker
            continue
        gap = (value - n0) / stderr
        p = _two_sided_p(gap, est.dof)
        if p < level:
            on = "normal" if est.dof is None else f"t on {est.dof} dof"
            notes.append(
                f"{N_MISMATCH} ({n0:g}) is contradicted by the procedure's own n from {label}: "
                f"{est.value:.4g} ± {est.stderr:.2g}, {abs(gap):.1f}σ away (p = {p:.2g}, {on}); its ⟨k·w⟩ and "
                "h_c are biased (`--procedure-n auto` re-runs it with n from ψ)"
            )


def paper_procedure(
    campaign: Campaign,
    *,
    young_modulus: float = PAPER.young_modulus,
    poisson: float = PAPER.poisson,
    k: float = PAPER.k,
    n_assumed: float = PAPER_N,
    similarity_tolerance: float = SIMILARITY_TOLERANCE,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    g: float = STANDARD_GRAVITY,
) -> ProcedureResult:
    """Run the paper's procedure (analysis A) on ``campaign``.

    Parameters
    ----------
    campaign
        Drops and measured critical heights (SI).
    young_modulus
        E [Pa].
    poisson
        ν [1].
    k
        Crack-kinetics prefactor [m^-n s^n]; only used for w = ⟨k·w⟩/k.
    n_assumed
        Exponent n used in Eq 17 to turn each h_c into ⟨k·w⟩ (the paper: 0.55).
    similarity_tolerance
        Largest relative spread of M/D³ in a set of geometrically similar balls.
    hertz_constant
        The 3.29 of Eqs 11 and 17.
    g
        Gravity [m s^-2].

    Returns
    -------
    ProcedureResult
        Every estimate, with ``None`` and a note where undefined.
    """
    E = float(v.positive("young_modulus", young_modulus))
    nu = float(v.poisson_ratio(poisson))
    kk = float(v.positive("k", k))
    n0 = float(v.exponent_n(n_assumed, "n_assumed"))
    tol = float(v.positive("similarity_tolerance", similarity_tolerance))
    model = _Model(float(elastic_constant(E, nu)), n0, hertz_constant, g)
    notes: list[str] = []
    alpha0, n_talc = _alpha0(campaign, notes)
    measured = _measured(campaign, notes)
    brackets: dict[str, tuple[float, float]] = {}
    if not measured:
        brackets = bracket_critical_heights(campaign)
        measured = {nm: (math.sqrt(lo * hi), 1) for nm, (lo, hi) in brackets.items()}
        if brackets:
            notes.append(
                f"no critical-heights file: h_c of {', '.join(sorted(brackets))} bracketed from its own drops "
                "(highest stuck, lowest bounce; the geometric middle used, its uncertainty from the bracket width)"
            )
    kw_by, kw = _kw(campaign, measured, alpha0, model, notes, brackets)
    w = Estimate(kw.value / kk, None if kw.stderr is None else kw.stderr / kk) if kw.value is not None else UNDEFINED
    psi, psi_icpt, n_psi, psi_names, psi_excluded = _psi(campaign, measured, tol, notes, brackets)
    beta, n_beta, icpt, master, n_excl = _beta(campaign, measured, alpha0, notes, brackets)
    hcs = _critical_heights(campaign, alpha0.value, kw, model)
    _n_mismatch(n0, n_psi, n_beta, notes)
    return ProcedureResult(
        alpha0=alpha0,
        n_talc=n_talc,
        n_assumed=n0,
        k=kk,
        kw_by_indenter=kw_by,
        kw=kw,
        w=w,
        psi=psi,
        psi_intercept=psi_icpt,
        n_from_psi=n_psi,
        psi_indenters=list(psi_names),
        psi_excluded=psi_excluded,
        beta=beta,
        n_from_beta=n_beta,
        master_intercept=icpt,
        master=master,
        n_master_excluded=n_excl,
        critical_heights=hcs,
        notes=notes,
        brackets=brackets,
    )


@dataclass(frozen=True)
class _Model:
    """The constants of Eq 17 in the procedure: K [Pa], n assumed, the 3.29, g [m s^-2]."""

    K: float
    n0: float
    hertz_constant: float
    g: float


def _alpha0(campaign: Campaign, notes: list[str]) -> tuple[Estimate, int]:
    """Step 1: α0 from the talc runs, and the number of talc drops used."""
    talc = campaign.talc
    bounced = talc.rebound_height > 0
    if len(talc) and not bounced.all():
        notes.append(f"{int((~bounced).sum())} talc drop(s) with h' = 0 ignored for α0 (a ball cannot stick on talc)")
    ratios = talc.rebound_height[bounced] / talc.drop_height[bounced]
    if ratios.size == 0:
        alpha0 = UNDEFINED
        notes.append("α0 undefined: no talc runs (needed for α0, ⟨k·w⟩ and the master curve β)")
    else:
        # The talc line of Fig 4 (curve II) as α0 = Σh'/Σh: each h'/h weighted by its h.  The plain mean
        # of h'/h is thrown off by low drops, whose few-mm rebounds carry a large relative error; the
        # least-squares slope through the origin over-weights the highest drops.  Standard error from
        # the scatter (a sandwich estimate, valid whatever the error model).
        h, hp = talc.drop_height[bounced], talc.rebound_height[bounced]
        slope = float(hp.sum() / h.sum())
        se = None
        if ratios.size > 1:
            n_t = ratios.size
            se = math.sqrt(n_t / (n_t - 1) * float(((hp - slope * h) ** 2).sum())) / float(h.sum())
        else:
            notes.append("α0 from a single talc drop: no standard error")
        alpha0 = Estimate(min(slope, 1.0), se)
    return alpha0, int(ratios.size)


def _measured(campaign: Campaign, notes: list[str]) -> dict[str, tuple[float, int]]:
    """Measured critical heights: geometric mean [m] and count per indenter."""
    crit = campaign.critical
    measured: dict[str, tuple[float, int]] = {}
    crit_names = sorted(set(crit.indenter))
    for name, rows in zip(crit_names, rows_by_name(crit.indenter, crit_names), strict=True):
        hc = crit.critical_height[rows]
        measured[name] = (geometric_mean(hc), int(hc.size))
    if not measured and not bracket_critical_heights(campaign):
        notes.append(
            "no measured critical heights and no indenter with both stuck and bouncing drops: ⟨k·w⟩, ψ and β "
            "of the procedure are undefined"
        )
    no_hc = sorted(set(campaign.clean.indenter) - set(measured))
    if measured and no_hc:
        notes.append(f"no measured h_c for {', '.join(no_hc)}: left out of ⟨k·w⟩ and the master curve")
    return measured


def bracket_critical_heights(campaign: Campaign) -> dict[str, tuple[float, float]]:
    """``{name: (low, high)}`` [m]: each indenter's h_c between its highest stuck and lowest bouncing clean drop.

    Only indenters with both; with noisy thresholds the two may cross, and the bracket is then their span.
    """
    clean = campaign.clean
    out: dict[str, tuple[float, float]] = {}
    names = sorted(set(clean.indenter.tolist()))
    for nm, rows in zip(names, rows_by_name(clean.indenter, names), strict=True):
        h, y = clean.drop_height[rows], clean.rebound_height[rows]
        stuck = h[y == 0]
        bounce = h[y > 0]
        if stuck.size and bounce.size:
            a, b = float(stuck.max()), float(bounce.min())
            out[nm] = (min(a, b), max(a, b))
    return out


def _bracket_sigma(lo: float, hi: float) -> float:
    """σ of ln h_c for an h_c anywhere in [lo, hi] (uniform in ln h), floored for a zero-width bracket."""
    return max(math.log(hi / lo), 0.02) / (2.0 * math.sqrt(3.0))


def _kw(
    campaign: Campaign,
    measured: dict[str, tuple[float, int]],
    alpha0: Estimate,
    model: _Model,
    notes: list[str],
    brackets: dict[str, tuple[float, float]] | None = None,
) -> tuple[dict[str, tuple[float, int, float | None]], Estimate]:
    """Step 2: ⟨k·w⟩ from Eq 17 for each indenter with a measured h_c, and their mean."""
    a0, K, n0, hertz_constant, g = alpha0.value, model.K, model.n0, model.hertz_constant, model.g
    kw_by: dict[str, tuple[float, int, float | None]] = {}
    for name, (hc, count) in measured.items():
        kw_by[name] = (hc, count, _kw_from_hc(campaign.indenters[name], hc, K, a0, n0, hertz_constant, g))
    kws = np.array([x[2] for x in kw_by.values() if x[2] is not None])
    if kws.size == 0:
        kw = UNDEFINED
        if measured and a0 is None:
            notes.append("⟨k·w⟩ undefined: Eq 17 needs α0, and there are no talc runs")
    else:
        scatter = float(kws.std(ddof=1) / math.sqrt(kws.size)) if kws.size > 1 else None
        # α0 is common to every indenter: ln kw moves by (8−n)/10 · δα0/α0 (Eq 17's B), which the scatter misses.
        from_a0 = (
            None if alpha0.stderr is None or a0 is None else float(kws.mean()) * (8.0 - n0) / 10.0 * alpha0.stderr / a0
        )
        if brackets:
            # Each bracketed h_c is uncertain by its bracket: ln kw moves by (6−3n)/10 · δ ln h_c (Eq 17).
            var = 0.0
            for nm in brackets:
                kw_nm = kw_by[nm][2]
                if kw_nm is not None:
                    var += (kw_nm * (6.0 - 3.0 * n0) / 10.0 * _bracket_sigma(*brackets[nm])) ** 2
            from_br = math.sqrt(var) / kws.size
            scatter = from_br if scatter is None else math.hypot(scatter, from_br)
        parts = [x for x in (scatter, from_a0) if x is not None]
        kw = Estimate(float(kws.mean()), math.hypot(*parts) if scatter is not None else None)
        if kws.size == 1:
            notes.append("⟨k·w⟩ from a single indenter: no standard error")
    return kw_by, kw


def _psi(
    campaign: Campaign,
    measured: dict[str, tuple[float, int]],
    tol: float,
    notes: list[str],
    brackets: dict[str, tuple[float, float]] | None = None,
) -> tuple[Estimate, float | None, Estimate, list[str], dict[str, str]]:
    """Step 3: ψ over the geometrically similar balls (Eq 19) and the n it gives.

    A bracketed h_c (no measured one) is uncertain by its bracket (:func:`_bracket_sigma` in ln h_c),
    which adds σ_b,i²(x_i − x̄)²/Sxx² to ψ's variance (x = ln D).  Without it, on a design whose brackets
    do not move from seed to seed the 1-dof regression's scatter said ±0.01 and ``procedure_n_mismatch``
    fired on 82 % of correct-model campaigns (the ``crowded`` cell).
    """
    crit = campaign.critical
    psi_names, psi_excluded = similar_balls({n: campaign.indenters[n] for n in measured}, tol)
    psi, psi_icpt, n_psi = UNDEFINED, None, UNDEFINED
    if measured:
        if len(crit):
            rows = np.isin(crit.indenter.astype(str), psi_names)
            d = np.array([campaign.indenters[n].diameter for n in crit.indenter[rows]])
            hc_rows = crit.critical_height[rows]
        else:  # bracketed from the drops: one h_c per indenter
            d = np.array([campaign.indenters[n].diameter for n in psi_names])
            hc_rows = np.array([measured[n][0] for n in psi_names])
        if len(set(d)) < 2:
            why = (
                "projectiles only"
                if measured and all(campaign.indenters[n].kind == "projectile" for n in measured)
                else (f"{len(set(d))} similar ball size(s) with a measured h_c")
            )
            notes.append(
                f"ψ undefined: needs measured h_c for at least two sizes of geometrically similar balls ({why})"
            )
        else:
            fit = _ols(np.log(d), np.log(hc_rows))
            se_psi = fit[1]
            if brackets and se_psi is not None:
                x = np.log(d) - np.log(d).mean()
                sb = np.array([_bracket_sigma(*brackets[n]) for n in psi_names])
                se_b = math.sqrt(float((sb**2 * x**2).sum())) / float((x**2).sum())
                notes.append(f"ψ's standard error includes the h_c brackets': ±{se_b:.2g} (regression: ±{se_psi:.2g})")
            psi = _combined(fit[0], se_psi, d.size - 2, se_b if brackets and se_psi is not None else 0.0)
            psi_icpt = fit[2]
            if fit[1] is None:
                notes.append("ψ from two points only: no standard error")
            n_psi = _invert(n_from_psi, psi, lambda p: 10.0 / (3.0 * p * p), "ψ", notes)
    if psi_excluded:
        proj = [k for k in psi_excluded if campaign.indenters[k].kind == "projectile"]
        other = [f"{k} ({r})" for k, r in psi_excluded.items() if k not in proj]
        parts = ([f"{', '.join(proj)} (projectiles: M not ∝ D³)"] if proj else []) + other
        notes.append("left out of ψ (not geometrically similar balls): " + "; ".join(parts))
    return psi, psi_icpt, n_psi, psi_names, psi_excluded


def _beta(
    campaign: Campaign,
    measured: dict[str, tuple[float, int]],
    alpha0: Estimate,
    notes: list[str],
    brackets: dict[str, tuple[float, float]] | None = None,
) -> tuple[Estimate, Estimate, Estimate, MasterPoints | None, int]:
    """Step 4: β from the master curve (Eq 25) and the n it gives (Eq 26).

    A bracketed h_c (no measured one) is uncertain by its bracket (:func:`_bracket_sigma` in ln h_c): each
    indenter's is moved by ± that σ in turn, the master curve refitted, and the half-differences of the
    slope and of the intercept's logarithm added in quadrature to their stderr (the indenters' bracket
    errors taken as independent).  Without it the intercept's stderr ignored that the bracket's middle
    can sit ~10 % from h_c, and ``alpha0_conflict`` fired on 35 % of correct-model sample-like campaigns
    (78 % with two drops per height); see :func:`_bracket_spread` for the numbers after.
    """
    a0 = alpha0.value
    beta, n_beta, icpt, master, n_excl = UNDEFINED, UNDEFINED, UNDEFINED, None, 0
    clean = campaign.clean
    sel = (clean.rebound_height > 0) & np.isin(clean.indenter.astype(str), list(measured))
    if a0 is not None and sel.any():
        hc_of = np.array([measured[n][0] for n in clean.indenter[sel]])
        h, hp = clean.drop_height[sel], clean.rebound_height[sel]
        x = h / hc_of
        y = (a0 * h - hp) / hc_of
        used = y > 0
        master = MasterPoints(clean.indenter[sel], x, y, used, clean.source[sel], clean.row[sel], h, hp)
        n_excl = int((~used).sum())
        if n_excl:
            bad = list(zip(clean.source[sel][~used], clean.row[sel][~used], strict=True))
            where = ", ".join(f"{s} row {r}" for s, r in bad[:5])
            notes.append(
                f"{n_excl} clean bounce(s) with α0·h − h' <= 0 left out of the master curve "
                f"(no logarithm; noise at large h): {where}{' ...' if n_excl > 5 else ''}"
            )
        if _two_distinct(x[used]):
            fit = _ols(np.log(x[used]), np.log(y[used]))
            se_beta = fit[1]
            if se_beta is not None and alpha0.stderr is not None:
                # α0 enters every y = (α0 h − h')/h_c: propagate its error by refitting at α0 ± stderr.
                slopes = []
                for a in (a0 - alpha0.stderr, a0 + alpha0.stderr):
                    yy = (a * h - hp) / hc_of
                    ok = yy > 0
                    if _two_distinct(x[ok]):
                        slopes.append(_ols(np.log(x[ok]), np.log(yy[ok]))[0])
                if len(slopes) == 2:
                    d_beta = abs(slopes[1] - slopes[0]) / 2.0
                    notes.append(
                        f"β's standard error includes α0's: ±{alpha0.stderr:.2g} in α0 moves β by "
                        f"±{d_beta:.2g} (regression alone: ±{se_beta:.2g})"
                    )
                    se_beta = math.hypot(se_beta, d_beta)
            se_licpt = fit[3]
            if brackets and se_beta is not None and se_licpt is not None:
                d_b, d_i = _bracket_spread(clean.indenter[sel], x, y, used, brackets)
                if d_b > 0 or d_i > 0:
                    notes.append(
                        f"β's and the master-curve intercept's standard errors include the h_c brackets': "
                        f"±{d_b:.2g} in β, ±{100 * d_i:.2g} % in the intercept"
                    )
                se_beta, se_licpt = math.hypot(se_beta, d_b), math.hypot(se_licpt, d_i)
            known = 0.0 if se_beta is None or fit[1] is None else math.sqrt(max(se_beta**2 - fit[1] ** 2, 0.0))
            beta = _combined(fit[0], fit[1], int(used.sum()) - 2, known)
            icpt = Estimate(math.exp(fit[2]), None if se_licpt is None else math.exp(fit[2]) * se_licpt)
            spread = math.hypot(icpt.stderr or 0.0, alpha0.stderr or 0.0)
            if spread > 0 and a0 is not None and icpt.value is not None:
                # Eq 25's intercept is α0 itself: a clear disagreement says the clean bounces and the talc
                # runs do not follow one model (or one rubber).
                gap = (icpt.value - a0) / spread
                if abs(gap) > 3.0:

                    def pm(se: float | None) -> str:  # one of the two errors may be unknown (None)
                        return "" if se is None else f" ± {se:.2g}"

                    notes.append(
                        f"{ALPHA0_CONFLICT} gives α0 = {icpt.value:.4g}{pm(icpt.stderr)}, "
                        f"{abs(gap):.1f}σ from the talc runs' {a0:.4g}{pm(alpha0.stderr)} (Eq 25: they are equal)"
                    )
            n_beta = _invert(n_from_beta, beta, lambda b: 10.0 / 3.0, "β", notes)
        else:
            notes.append("β undefined: fewer than two usable clean bounces at distinct h/h_c")
    elif a0 is not None and measured:
        notes.append("β undefined: no clean bounce of an indenter with a measured h_c")
    elif a0 is None and len(clean):
        notes.append("β undefined: the master curve needs α0 (talc runs)")
    return beta, n_beta, icpt, master, n_excl


def _bracket_spread(
    indenter: np.ndarray, x: np.ndarray, y: np.ndarray, used: np.ndarray, brackets: dict[str, tuple[float, float]]
) -> tuple[float, float]:
    """Spread of the master curve's slope β [1] and ln-intercept [1] from the bracketed h_c's uncertainty.

    x = h/h_c and y = (α0 h − h')/h_c scale as 1/h_c: moving one indenter's ln h_c by δ moves its ln x and
    ln y by −δ.  Each bracketed indenter is moved by ±:func:`_bracket_sigma` in turn and the line refitted;
    the half-differences add in quadrature.  Measured (``paper_procedure`` alone, the paper's rubber, no
    measured h_c, seeds 0-199): ``alpha0_conflict`` on 69 → 0 of 200 sample-like campaigns (1 drop per
    height), 155 → 0 with 2 drops per height, 34 → 0 with heights 0.6-12 h_c × 2, 13 → 0 on 3 balls × 5
    heights.  Its power is modest: talc rebounds 8 %, 15 %, 25 % too high fire it in 3, 27, 63 of 100
    sample-like campaigns (2, 34, 84 with 2 drops per height).
    """
    lx, ly = np.log(x[used]), np.log(y[used])
    ind = indenter[used]
    var_b = var_i = 0.0
    for nm, (lo, hi) in brackets.items():
        mine = ind == nm
        if not mine.any():
            continue
        sig = _bracket_sigma(lo, hi)
        fits = [_ols(lx - sgn * sig * mine, ly - sgn * sig * mine) for sgn in (1.0, -1.0)]
        var_b += ((fits[0][0] - fits[1][0]) / 2.0) ** 2
        var_i += ((fits[0][2] - fits[1][2]) / 2.0) ** 2
    return math.sqrt(var_b), math.sqrt(var_i)


def _critical_heights(campaign: Campaign, a0: float | None, kw: Estimate, model: _Model) -> dict[str, float]:
    """Return the procedure's h_c for every indenter (Eq 17 with α0, n_assumed and the mean ⟨k·w⟩)."""
    K, n0, hertz_constant, g = model.K, model.n0, model.hertz_constant, model.g
    hcs: dict[str, float] = {}
    if a0 is not None and kw.value is not None:
        for name, ind in sorted(campaign.indenters.items()):
            try:
                hcs[name] = float(
                    np.exp(
                        log_critical_height(
                            mass=ind.mass,
                            radius=ind.radius,
                            elastic_constant=K,
                            alpha0=a0,
                            n=n0,
                            kw=kw.value,
                            g=g,
                            hertz_constant=hertz_constant,
                        )
                    )
                )
            except DomainError:  # pragma: no cover - guarded by the validations above
                continue
    return hcs


def similar_balls(
    indenters: dict[str, Indenter], tolerance: float = SIMILARITY_TOLERANCE
) -> tuple[list[str], dict[str, str]]:
    """Return the largest set of geometrically similar balls (M/D³ within ``tolerance``), and the rest.

    Table I projectiles are always left out.  Among the others, the set is the largest window of
    M/D³ values whose largest and smallest differ by at most ``tolerance`` (ties: the window with
    more distinct diameters, then the lower M/D³).

    Returns
    -------
    list of str, dict
        Names in the set (sorted by diameter), and ``{name: reason}`` for the others.
    """
    excluded: dict[str, str] = {}
    cands = []
    for name, ind in indenters.items():
        if ind.kind == "projectile":
            excluded[name] = "projectile: a spherical cap on a body of another shape, M not ∝ D³"
        else:
            cands.append((math.log(ind.mass / ind.diameter**3), name))
    cands.sort()
    best: list[tuple[float, str]] = []
    best_key = (-1, -1)
    lim = math.log1p(tolerance)
    for i in range(len(cands)):
        j = i
        while j + 1 < len(cands) and cands[j + 1][0] - cands[i][0] <= lim:
            j += 1
        window = cands[i : j + 1]
        key = (len(window), len({indenters[n].diameter for _, n in window}))
        if key > best_key:
            best, best_key = window, key
    members = [n for _, n in best]
    if best:
        centre = float(np.mean([c for c, _ in best]))
        for c, name in cands:
            if name not in members:
                excluded[name] = (
                    f"not geometrically similar: M/D³ differs by {math.expm1(c - centre):+.0%} from the set"
                )
    members.sort(key=lambda n: indenters[n].diameter)
    return members, excluded


def geometric_mean(values: np.ndarray) -> float:
    """Geometric mean of positive values (the value itself for one: no rounding through exp(log))."""
    v = np.asarray(values, dtype=float)
    return float(v[0]) if v.size == 1 else float(np.exp(np.log(v).mean()))


def _kw_from_hc(
    ind: Indenter, hc: float, K: float, a0: float | None, n: float, hertz_constant: float, g: float
) -> float | None:
    """⟨k·w⟩ [J m^-(2+n) s^n] that gives critical height ``hc`` by Eq 17, solved in log space."""
    if a0 is None:
        return None
    lkw = log_kw_from_critical_height(
        critical_height=hc,
        mass=ind.mass,
        radius=ind.radius,
        elastic_constant=K,
        alpha0=a0,
        n=n,
        g=g,
        hertz_constant=hertz_constant,
    )
    return float(np.exp(lkw))


def _two_distinct(x: np.ndarray) -> bool:
    """Return True if the (finite) values hold at least two different numbers (a regression needs them)."""
    return x.size >= 2 and bool(np.any(x != x[0]))


def _ols(x: np.ndarray, y: np.ndarray) -> tuple[float, float | None, float, float | None]:
    """Least-squares line ``y = a + b x``: (b, se_b, a, se_a); standard errors need >= 3 points."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    xm, ym = x.mean(), y.mean()
    sxx = float(((x - xm) ** 2).sum())
    b = float(((x - xm) * (y - ym)).sum() / sxx)
    a = float(ym - b * xm)
    if x.size < 3:
        return b, None, a, None
    s2 = float(((y - a - b * x) ** 2).sum() / (x.size - 2))
    return b, math.sqrt(s2 / sxx), a, math.sqrt(s2 * (1.0 / x.size + xm**2 / sxx))


def _combined(value: float, se_fit: float | None, dof: int, se_known: float) -> Estimate:
    """Combine a regression's stderr (``dof``) with a known part into one estimate, with Satterthwaite's dof.

    The known part (an h_c bracket's, α0's propagated error) counts as exact: ν = (s_r² + s_k²)²/(s_r⁴/ν_r).
    """
    if se_fit is None:
        return Estimate(value, None)
    var = se_fit**2 + se_known**2
    dof_eff = None if se_fit == 0.0 else int(min(var**2 / (se_fit**4 / dof), 1e6))
    return Estimate(value, math.sqrt(var), dof_eff)


def _invert(func, est: Estimate, derivative, label: str, notes: list[str]) -> Estimate:
    try:
        value = float(func(est.value))
    except DomainError as exc:
        notes.append(f"n from {label} undefined: {exc}")
        return UNDEFINED
    se = None if est.stderr is None else abs(derivative(est.value)) * est.stderr
    return Estimate(value, se, est.dof)
