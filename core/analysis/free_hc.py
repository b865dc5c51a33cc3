"""The free-h_c variant of the joint fit: one free ln h_c per indenter, α0 and n shared.

It answers the paper's implicit claim that one ⟨k·w⟩ describes every indenter: the variant is
compared with the shared model by AIC/BIC and a likelihood-ratio test (:func:`compare_free_hc`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from reboundfit.analysis.joint_result import FreeHcComparison, FreeHeight
from reboundfit.analysis.jointfit_results import Statistics
from reboundfit.analysis.jointfit_setup import LNHC_BOUNDS, LOWER, UPPER, Inventory, ModelSetup
from reboundfit.analysis.likelihood import Problem, build_problem
from reboundfit.analysis.solver import covariance, solve
from reboundfit.campaign.data import Campaign
from reboundfit.diagnostics import DiagnosticLog
from reboundfit.jsonsafe import finite_or_none


@dataclass(frozen=True)
class SharedFit:
    """What the variant needs of the shared model's fit."""

    problem: Problem  # its residuals (the variant reuses their σ)
    theta: np.ndarray
    vary: np.ndarray
    stats: Statistics


def _problem(campaign: Campaign, names: list[str], shared: SharedFit, ms: ModelSetup) -> Problem:
    """The free-h_c problem, with the σ of the shared fit's rebounds so that χ² compare like with like."""
    sp = shared.problem
    if list(names) == list(sp.names):
        return replace(sp, kind="free")  # every indenter located: the same observations, the same σ
    prob = build_problem(campaign, ms.elastic, ms.errors, "free", names=names, g=ms.g, hertz_constant=ms.hertz_constant)
    nt_s, nb_s = len(sp.talc_h), len(sp.bounce_h)
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    n_drops = len(campaign.drops)

    def shared_sigma(src_s: np.ndarray, sig_s: np.ndarray, src: np.ndarray, own: np.ndarray) -> np.ndarray:
        # σ of the shared fit for the drops it has (indexed by drop row), the variant's own elsewhere.
        full, has = np.zeros(n_drops), np.zeros(n_drops, dtype=bool)
        full[src_s], has[src_s] = sig_s, True
        return np.where(has[src], full[src], own)

    return replace(
        prob,
        talc_sig=shared_sigma(sp.obs_src[:nt_s], sp.talc_sig, prob.obs_src[:nt], prob.talc_sig),
        bounce_sig=shared_sigma(
            sp.obs_src[nt_s : nt_s + nb_s], sp.bounce_sig, prob.obs_src[nt : nt + nb], prob.bounce_sig
        ),
    )


def compare_free_hc(
    campaign: Campaign, inv: Inventory, shared: SharedFit, ms: ModelSetup, log: DiagnosticLog
) -> FreeHcComparison | None:
    """Fit the variant with one free ln h_c per indenter and compare it with the shared model.

    Both models see the same σ for every rebound (those of the shared fit), so that their χ² differ
    only by the fit, and AIC/BIC and the likelihood-ratio test compare like with like.  Indenters
    whose clean drops all stuck (and have no measured h_c) get a free h_c whose likelihood is maximal
    (its censoring terms vanish) at any h_c well above their highest drop: they add a parameter and
    nothing to χ².  None when no indenter's h_c is located.
    """
    from scipy.stats import chi2 as chi2_dist

    names = list(inv.located)
    if not names:
        return None
    prob = _problem(campaign, names, shared, ms)
    lhc_all = shared.problem.log_critical_heights(shared.theta[None, :])[0][0]
    lhc0 = lhc_all[[shared.problem.names.index(nm) for nm in names]]
    m = len(names)
    need = 2 if inv.has_talc else 3
    n_free = bool(shared.vary[1]) and any(inv.bounce_heights[nm] >= need for nm in names)
    vary_f = np.concatenate([[bool(shared.vary[0]), n_free], np.ones(m, dtype=bool)])
    lo = np.concatenate([LOWER[:2], np.full(m, LNHC_BOUNDS[0])])
    hi = np.concatenate([UPPER[:2], np.full(m, LNHC_BOUNDS[1])])
    th0 = np.concatenate([shared.theta[:2], np.clip(lhc0, LNHC_BOUNDS[0] + 1, LNHC_BOUNDS[1] - 1)])
    res = solve(prob, th0[None, :], vary_f, lo, hi, max_iter=ms.max_iter)
    thf, s_free, ok = res.theta[0], float(res.objective[0]), bool(res.converged[0])
    k_free = int(vary_f.sum()) + len(inv.stuck_only)
    aic = s_free + 2.0 * k_free
    bic = s_free + k_free * math.log(max(shared.stats.ndata, 1))
    span = hi - lo
    at_b = vary_f & ((thf - lo <= 1e-6 * span) | (hi - thf <= 1e-6 * span))
    est = vary_f & ~at_b
    cov, note = covariance(prob, thf, est) if est.any() else (None, "no parameter")
    sef = np.full(len(thf), np.nan)
    if cov is not None:
        sef[np.flatnonzero(est)] = np.sqrt(np.diag(cov))
    elif ok:
        log.add("fit_note", f"free-h_c variant: covariance not available ({note})")
    blocks = prob.residual_blocks()
    r = prob.evaluate(thf[None, :], jacobian=False)[0][0]
    gauss = (blocks == "talc") | (blocks == "clean") | (blocks == "critical")
    dof = prob.n_gaussian - int(vary_f.sum())
    a0f, nf = thf[0], thf[1]
    crit_h: dict[str, FreeHeight] = {}
    implied: dict[str, float | None] = {}
    pulls: dict[str, float | None] = {}
    for i, nm in enumerate(names):
        lh = thf[2 + i]
        hc = math.exp(lh)
        crit_h[nm] = FreeHeight(hc, finite_or_none(hc * sef[2 + i]), bool(at_b[2 + i]))
        implied[nm] = finite_or_none(math.exp(prob.log_kw_implied(i, lh, a0f, nf)))
        pulls[nm] = finite_or_none((lh - lhc0[i]) / sef[2 + i]) if np.isfinite(sef[2 + i]) else None
    d = campaign.drops
    lower_bounds = {
        nm: float(np.max(d.drop_height[(d.indenter == nm) & (d.surface == "clean")])) for nm in inv.stuck_only
    }
    dchi = max(shared.stats.chi2 - s_free, 0.0)
    ddof = k_free - shared.stats.nvarys
    p_lr = float(chi2_dist.sf(dchi, ddof)) if ddof > 0 else None
    out = FreeHcComparison(
        success=ok,
        aic=aic,
        bic=bic,
        chi2=s_free,
        chi2_red=float(np.sum(r[gauss] ** 2)) / dof if dof > 0 else None,
        nvarys=k_free,
        delta_aic=aic - shared.stats.aic,
        delta_bic=bic - shared.stats.bic,
        lr_pvalue=p_lr,
        lr_dof=ddof,
        alpha0=finite_or_none(a0f),
        n=finite_or_none(nf) if n_free else None,
        critical_heights=crit_h,
        critical_height_lower_bounds_m=lower_bounds,
        kw_implied=implied,
        pull_vs_shared=pulls,
        verdict="",
    )
    return replace(out, verdict=verdict(out, names, inv, lhc0))


def verdict(c: FreeHcComparison, names: list[str], inv: Inventory, lhc0: np.ndarray) -> str:
    """One readable answer to "does one ⟨k·w⟩ describe every indenter?"."""
    if not c.success:
        return "The free-h_c variant did not converge, so the comparison is inconclusive."
    if c.lr_dof <= 0 or len(names) + len(inv.stuck_only) < 2:
        return (
            "Only one indenter locates h_c, so the free-h_c variant is the shared model reparametrised: "
            "the data cannot test whether one ⟨k·w⟩ describes several indenters."
        )
    kws = [x for x in c.kw_implied.values() if x is not None]
    spread = f" (⟨k·w⟩ implied per indenter: {min(kws):.3g} to {max(kws):.3g} J m^-(2+n) s^n)" if kws else ""
    stats = f"ΔAIC = {c.delta_aic:+.1f}, ΔBIC = {c.delta_bic:+.1f}" + (
        f", likelihood-ratio p = {c.lr_pvalue:.2g}" if c.lr_pvalue is not None else ""
    )
    worst = [(abs(p), nm) for nm, p in c.pull_vs_shared.items() if p is not None]
    worst_txt = ""
    if worst:
        _, nm = max(worst)
        worst_txt = (
            f" The largest departure is {nm}: free h_c = {c.critical_heights[nm].value * 1e3:.4g} mm against "
            f"{math.exp(lhc0[names.index(nm)]) * 1e3:.4g} mm from the shared ⟨k·w⟩ ({c.pull_vs_shared[nm]:+.1f} σ)."
        )
    if c.delta_aic < -10 and c.delta_bic < 0:
        return (
            f"No: one ⟨k·w⟩ does not describe every indenter. The free-h_c variant fits much better ({stats})"
            f"{spread}.{worst_txt}"
        )
    if c.delta_aic < -2:
        return (
            f"Doubtful: the free-h_c variant fits somewhat better ({stats}){spread}; one ⟨k·w⟩ is a fair but "
            f"not a complete description.{worst_txt}"
        )
    return (
        f"Yes: one ⟨k·w⟩ describes every indenter. Freeing h_c per indenter ({c.lr_dof} more parameter(s)) does not "
        f"fit meaningfully better ({stats}){spread}."
    )
