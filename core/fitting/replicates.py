"""The joint fit's tests of a campaign against its own structure: replicates, talc runs, contradictory drops.

The statistics are the pure functions of :mod:`reboundfit.fitting.checks`; this module applies them to a
joint fit's :class:`~reboundfit.fitting.likelihood.Problem` (its rebound rows, σ and model heights) and
turns what they find into warnings:

* :func:`replicate_sigma`: σ_abs and σ_rel from the scatter within replicate groups (same indenter, same
  surface, same drop height within :data:`~reboundfit.fitting.checks.HEIGHT_RESOLUTION`), the "pure
  error", used by the joint fit in place of the residual-based estimate, so that a misfit of the
  model's shape cannot hide in σ;
* :func:`adequacy_notes`: the lack-of-fit F test of the fitted model against that pure error
  (``model_inadequate``), the talc rate trend (``alpha0_rate_dependent``), the consistency of the talc
  α0 between indenters (``alpha0_inconsistent``), and, without replicates, a ``fit_note`` that the
  adequacy rests on the residual-trend tests only;
* :func:`contradictory_drops`: clean drops of one indenter at one height that both stuck and bounced
  (``stuck_and_bounced``, naming file and rows), bounces whose height was not read included.

False alarms measured on correct-model campaigns by ``benchmarks/false_alarms.py`` (200 seeds per kind):
the talc tests hold their 0.1 % level (rate trend 2 of 1600 campaigns, consistency 0 of 800); the
lack-of-fit test fired in 4 of 600 campaigns made of pairs (0.7 %, its σ_abs from a few agreeing low
pairs over-weights them) and 0 of 1200 with three or more replicates.
"""

from __future__ import annotations

import weakref

import numpy as np

from reboundfit.campaign.data import Campaign
from reboundfit.diagnostics import DiagnosticLog
from reboundfit.fitting import checks
from reboundfit.fitting.likelihood import SIGMA_ABS_BOUNDS, SIGMA_REL_BOUNDS, Problem

#: Replicate degrees of freedom, Σ (n_g − 1), needed before σ is taken from the pure error rather than the
#: residuals: below 10 the replicate σ² has a relative sd above sqrt(2/10) = 45 %.
MIN_REPLICATE_DOF = 10


def rebound_rows(prob: Problem) -> np.ndarray:
    """Index into the campaign's drops of each rebound row of ``prob`` (talc rows, then clean bounces)."""
    return np.asarray(prob.obs_src[: len(prob.talc_h) + len(prob.bounce_h)], dtype=int)


#: The last :func:`rebound_groups` call: (a weak reference to its drops, its rows, its groups).  A joint fit
#: asks for the same groups three times (pure error, σ_abs's upper limit, lack of fit); at 10^6 drops each
#: costs about a second.
_last_groups: list[tuple[weakref.ref, np.ndarray, np.ndarray]] = []


def rebound_groups(campaign: Campaign, prob: Problem) -> np.ndarray:
    """Replicate group of each rebound row of ``prob`` (−1: no replicate), by indenter, surface and height.

    The last call's groups are returned again (a copy) when the drops are the same object and the rows equal.
    """
    rows = rebound_rows(prob)
    d = campaign.drops
    if rows.size == 0:
        return np.zeros(0, dtype=np.int64)
    last = _last_groups[0] if _last_groups else None
    if last is not None and last[0]() is d and np.array_equal(last[1], rows):
        return last[2].copy()
    groups = checks.replicate_groups(d.indenter[rows], d.surface[rows], d.drop_height[rows])
    _last_groups[:] = [(weakref.ref(d), rows.copy(), groups.copy())]
    return groups


def replicate_sigma(campaign: Campaign, prob: Problem) -> checks.PureError | checks.Untested:
    """σ_abs [m] and σ_rel [1] of the rebound heights from replicate scatter only (REML pure error).

    Returns the :class:`~reboundfit.fitting.checks.PureError` when it can stand in for the residual
    estimate: both components determinable and at least :data:`MIN_REPLICATE_DOF` replicate dof;
    otherwise :class:`~reboundfit.fitting.checks.Untested` with the reason.  With known reading errors
    (``rebound_height_sd``) the pure error is σ_model² + sd², not the error model alone: untested, and σ
    is estimated from the residuals with the known sd² added.
    """
    rows = rebound_rows(prob)
    if rows.size == 0:
        return checks.Untested("pure_error", "no rebound heights")
    if np.any(np.asarray(prob.rebound_known()) > 0):
        return checks.Untested("pure_error", "known reading errors given: σ is estimated from the residuals")
    pe = checks.pure_error(rebound_groups(campaign, prob), campaign.drops.rebound_height[rows])
    if not pe:
        return pe
    if pe.dof < MIN_REPLICATE_DOF:
        return checks.Untested(
            "pure_error", f"only {pe.dof} replicate degrees of freedom (at least {MIN_REPLICATE_DOF} needed)"
        )
    if pe.determinable != "both":
        return checks.Untested(
            "pure_error",
            "the replicates fix only σ at one rebound height (every replicate group at a similar h'), not "
            "σ_abs and σ_rel apart",
        )
    return pe


def held_sigma(
    pe: checks.PureError, campaign: Campaign | None = None, prob: Problem | None = None
) -> tuple[float, float, bool]:
    """Return the (σ_abs [m], σ_rel [1]) the fit holds, and whether σ_abs was raised to its upper limit.

    A component at its bound of 0 is held at its 95 % upper limit; so is a σ_abs that the replicates
    cannot tell from 0 (−2 ln L of the pure error at σ_abs = 0, σ_rel profiled, within
    :data:`~reboundfit.fitting.checks.UPPER95_BOUNDARY` of its minimum), given ``campaign`` and ``prob``
    to recompute the groups.  This is the residual estimate's rule (a σ_abs ≈ 0 puts nearly all the weight
    on the lowest rebounds, whose σ then claims a precision the scatter lacks): on the paper-rubber control
    (pairs, 0.3 mm + 1.5 %) the pure error's σ_abs came out below 0.07 mm in 2 of 200 seeds, and the
    lack-of-fit test then fired on bounces of about 1 mm.  Never below the fit's floors.
    """
    raised = False
    x_abs = float(pe.sigma_abs or 0.0)
    if pe.at_bound[0] and pe.upper95[0] is not None:
        x_abs, raised = float(pe.upper95[0]), True
    elif campaign is not None and prob is not None:
        up = _abs_upper_if_indistinct(pe, campaign, prob)
        if up is not None:
            x_abs, raised = up, True
    x_rel = float(pe.sigma_rel or 0.0)
    if pe.at_bound[1] and pe.upper95[1] is not None:
        x_rel = float(pe.upper95[1])
    return max(x_abs, SIGMA_ABS_BOUNDS[0]), max(x_rel, SIGMA_REL_BOUNDS[0]), raised


def _abs_upper_if_indistinct(pe: checks.PureError, campaign: Campaign, prob: Problem) -> float | None:
    """σ_abs's one-sided 95 % profile upper limit [m] when σ_abs = 0 is within the limit, else None."""
    from scipy.optimize import minimize_scalar

    if pe.sigma_abs is None or pe.sigma_rel is None or pe.at_bound[0]:
        return None
    rows = rebound_rows(prob)
    d, q, ssu, est, unit = _scaled_within(pe, rebound_groups(campaign, prob), campaign.drops.rebound_height[rows])

    def f(a: float, rr: float) -> float:
        s2 = a + rr * q
        return float(np.sum(ssu / s2 + d * np.log(s2)))

    at_zero = minimize_scalar(lambda rr: f(0.0, rr), bounds=(1e-12, 10.0), method="bounded").fun
    if float(at_zero) - f(*est) >= checks.UPPER95_BOUNDARY:
        return None  # σ_abs > 0 is established
    up = checks._upper95(d, ssu, q, est, 0)
    return None if up is None else float(np.sqrt(up * unit))


def replicate_abs_upper(campaign: Campaign, prob: Problem) -> float | None:
    """σ_abs's one-sided 95 % profile upper limit [m] from the replicate scatter alone (None: no estimate)."""
    rows = rebound_rows(prob)
    if rows.size == 0 or np.any(np.asarray(prob.rebound_known()) > 0):
        return None
    groups = rebound_groups(campaign, prob)
    y = campaign.drops.rebound_height[rows]
    pe = checks.pure_error(groups, y)
    if not pe or pe.sigma_abs is None or pe.sigma_rel is None:
        return None
    d, q, ssu, est, unit = _scaled_within(pe, groups, y)
    up = checks._upper95(d, ssu, q, est, 0, start=est[0])
    return None if up is None else float(np.sqrt(up * unit))


def _scaled_within(
    pe: checks.PureError, groups: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, float], float]:
    """Return the replicate groups' dof, (h'/h_ref)², SS, the estimate (σ_abs², σ_rel²·h_ref²) and the unit.

    SS and the estimate are in units of σ² at h_ref (the unit [m²], returned last), in which
    :func:`~reboundfit.fitting.checks._upper95` works (the data's σ² is ~1).
    """
    a, r = pe.sigma_abs, pe.sigma_rel
    assert a is not None and r is not None  # both callers return early without them
    d, m, ss = checks._within(groups, y)
    unit = pe.sigma_combined**2
    m2 = pe.reference_rebound**2
    return d, m * m / m2, ss / unit, (a**2 / unit, r**2 * m2 / unit), unit


def _lack_of_fit_at_upper(
    campaign: Campaign,
    prob: Problem,
    data: tuple[np.ndarray, np.ndarray, np.ndarray],
    n_params: int,
    lof: checks.LackOfFit,
    sigma_abs: float,
    log: DiagnosticLog,
) -> checks.LackOfFit:
    """Return the lack-of-fit test to report: ``lof``, or the same test at σ_abs's 95 % upper limit.

    The F test weighs the rows by 1/σ², and with pairs the pure error fixes σ_abs from the few low
    rebounds whose pairs happen to agree: a σ_abs of 0.06 mm against the true 0.3 mm over-weights them,
    and the test fired in 4 of 600 correct-model campaigns of pairs (nominal 0.6).  An alarm must
    therefore also hold at the largest σ_abs the replicates allow (a supremum over that end of σ_abs's
    confidence interval, in the spirit of Berger & Boos 1994): if it does not, the test at the upper
    limit is reported with a ``fit_note`` giving both p-values.
    """
    up = replicate_abs_upper(campaign, prob)
    if up is None or up <= sigma_abs:
        return lof
    y, model, sigma = data
    wide = np.sqrt(sigma * sigma + (up * up - sigma_abs * sigma_abs))
    alt = checks.lack_of_fit(y, model, wide, rebound_groups(campaign, prob), n_params)
    if not alt or alt.p < checks.ALARM_P:
        return lof
    log.add(
        "fit_note",
        f"lack-of-fit F test: p = {lof.p:.2g} at the estimated sigma_abs = {sigma_abs * 1e3:.3g} mm, but "
        f"p = {alt.p:.2g} at its 95 % upper limit from the replicates, {up * 1e3:.3g} mm: not flagged (the "
        "replicates do not fix sigma_abs well enough to weigh the lowest rebounds)",
    )
    return alt


def adequacy_notes(
    campaign: Campaign,
    prob: Problem,
    theta: np.ndarray,
    n_params: int,
    log: DiagnosticLog,
    *,
    sigma_estimated: bool = True,
    sigma_abs: float | None = None,
) -> checks.LackOfFit | checks.Untested:
    """Lack of fit against the replicates, and the talc rate-trend and consistency tests, into ``log``.

    Parameters
    ----------
    campaign, prob, theta
        The data, the joint fit's problem (σ at the model's h') and its θ = (α0, n, ln⟨k·w⟩).
    n_params
        Physics parameters fitted.
    log
        Where ``model_inadequate``, ``alpha0_rate_dependent``, ``alpha0_inconsistent`` and the no-replicate
        ``fit_note`` go.
    sigma_estimated
        Whether σ came from the data (scales the talc trend's stderr by sqrt(max(1, χ²_red))).
    sigma_abs
        The fit's σ_abs [m]; given, a lack of fit must also hold at σ_abs's upper limit from the
        replicates (:func:`_lack_of_fit_at_upper`).

    Returns
    -------
    LackOfFit or Untested
        The lack-of-fit test (for the report), or why it could not be done.
    """
    nt, nb = len(prob.talc_h), len(prob.bounce_h)
    talc, clean = prob.model_rebounds(theta)
    y = np.concatenate([prob.talc_y, prob.bounce_y])
    model = np.concatenate([talc, np.maximum(clean, 0.0)])
    sigma = np.concatenate([prob.talc_sig, prob.bounce_sig])
    lof: checks.LackOfFit | checks.Untested = checks.Untested("lack_of_fit", "no rebound heights")
    if nt + nb:
        lof = checks.lack_of_fit(y, model, sigma, rebound_groups(campaign, prob), n_params)
    if lof and lof.p < checks.ALARM_P and sigma_abs is not None:
        lof = _lack_of_fit_at_upper(campaign, prob, (y, model, sigma), n_params, lof, sigma_abs, log)
    if lof:
        d = lof.diagnostic(checks.ALARM_P, what="the rebound heights")
        if d is not None:
            log.add(d.code, d.message)
    elif nt + nb:
        log.add(
            "fit_note",
            f"no lack-of-fit test ({lof.reason}): the model's adequacy rests on the residual-trend tests "
            "only, which are weaker; repeat drops at a few heights to test it against pure error",
        )
    if nt:
        ind = campaign.drops.indenter[rebound_rows(prob)[:nt]]
        tr = checks.rate_trend(prob.talc_h, prob.talc_y, prob.talc_sig, ind, sigma_estimated=sigma_estimated)
        if tr:
            d = tr.diagnostic(checks.ALARM_P)
            if d is not None:
                log.add(d.code, d.message)
        tc = checks.talc_consistency(ind, prob.talc_h, prob.talc_y, prob.talc_sig)
        if tc:
            d = tc.diagnostic(checks.ALARM_P)
            if d is not None:
                log.add(d.code, d.message)
    return lof


def contradictory_drops(campaign: Campaign, log: DiagnosticLog) -> None:
    """``stuck_and_bounced`` for every clean group (one indenter, one height) with stuck and bounced drops.

    A bounce whose height was not read (``status`` ``bounced`` with an empty rebound cell,
    :attr:`~reboundfit.campaign.data.Campaign.unread`) counts as bounced.
    """
    d, u = campaign.drops, campaign.unread
    bounced_unread = u.status == "bounced"
    ind = np.concatenate([d.indenter, u.indenter[bounced_unread]])
    if ind.size == 0:
        return
    found = checks.stuck_and_bounced(
        ind,
        np.concatenate([d.surface, u.surface[bounced_unread]]),
        np.concatenate([d.drop_height, u.drop_height[bounced_unread]]),
        np.concatenate([d.rebound_height, np.ones(int(bounced_unread.sum()))]),
        np.concatenate([d.row, u.row[bounced_unread]]),
        np.concatenate([d.source, u.source[bounced_unread]]),
    )
    for s in found:
        dg = s.diagnostic()
        log.add(dg.code, dg.message)


def lack_of_fit_summary(lof: checks.LackOfFit | checks.Untested) -> dict[str, object]:
    """``report.json``'s ``error_model.lack_of_fit``: F, its dof and p, or ``tested: false`` and why."""
    if not lof:
        return {"tested": False, "reason": lof.reason}
    return {
        "tested": True,
        "f": lof.f,
        "dof_lack_of_fit": lof.dof_lof,
        "dof_pure_error": lof.dof_pe,
        "p": lof.p,
        "replicate_groups": lof.n_groups,
        "alarm_p": checks.ALARM_P,
    }
