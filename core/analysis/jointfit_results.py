"""Stage 3 of the joint fit: the reported numbers, from θ, its covariance and its intervals.

:func:`parameters` turns θ = (α0, n, ln⟨k·w⟩) into the reported α0, n, ⟨k·w⟩, w, β, ψ (β and ψ
through Eqs 26 and 19); :func:`statistics` gives χ² and the information criteria;
:func:`per_indenter` the fitted h_c of every indenter and the residual of every observation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reboundfit.analysis.joint_result import (
    REPORTED,
    THETA_NAMES,
    Correlation,
    IndenterFit,
    JointParameter,
    Residuals,
)
from reboundfit.analysis.jointfit_setup import Inventory
from reboundfit.analysis.likelihood import Problem
from reboundfit.campaign.data import Campaign
from reboundfit.equations.exponents import beta_from_n, psi_from_n
from reboundfit.jsonsafe import finite_or_none
from reboundfit.units import PARAMETERS

_BLOCKS = ("talc", "clean", "bounce", "stuck", "critical")


def _entry(value, stderr, lo, hi, unit: str) -> JointParameter:
    return JointParameter(finite_or_none(value), finite_or_none(stderr), finite_or_none(lo), finite_or_none(hi), unit)


def _psi(n: float) -> float:
    """ψ of Eq 19, NaN outside the domain of n (an interval end may lie there)."""
    return float(psi_from_n(n)) if np.isfinite(n) and 0 < n < 2 else np.nan


def _beta(n: float) -> float:
    """β of Eq 26, NaN outside the domain of n."""
    return float(beta_from_n(n)) if np.isfinite(n) and 0 < n < 2 else np.nan


def parameters(
    theta: np.ndarray,
    vary: np.ndarray,
    fixed: dict[str, float],
    se: np.ndarray,
    ci: np.ndarray,
    k: float,
    unidentified: np.ndarray | None = None,
) -> dict[str, JointParameter]:
    """α0, n, ⟨k·w⟩, w, β, ψ with stderr and interval (None where the data do not determine them,
    and for the ``unidentified`` components of θ: fitted, but with a singular covariance)."""
    un = np.zeros(3, dtype=bool) if unidentified is None else np.asarray(unidentified, dtype=bool)
    vary_kw = (bool(vary[2]) or "kw" in fixed) and not un[2]
    out: dict[str, JointParameter] = {}
    a0_known = (bool(vary[0]) or "alpha0" in fixed) and not un[0]
    n_known = (bool(vary[1]) or ("n" in fixed and vary_kw)) and not un[1]
    out["alpha0"] = _entry(theta[0] if a0_known else None, se[0], ci[0, 0], ci[0, 1], PARAMETERS["alpha0"].unit)
    if n_known and vary_kw:
        n = theta[1]
        out["n"] = _entry(n, se[1], ci[1, 0], ci[1, 1], "1")
        # dβ/dn = 0.3 and dψ/dn = 30/(6−3n)² (Eqs 26, 19); ψ decreases with n, so its interval swaps ends.
        out["beta"] = _entry(_beta(n), 0.3 * se[1], _beta(ci[1, 0]), _beta(ci[1, 1]), "1")
        dpsi = 30.0 / (6.0 - 3.0 * n) ** 2
        out["psi"] = _entry(_psi(n), dpsi * se[1], _psi(ci[1, 1]), _psi(ci[1, 0]), "1")
    else:
        for nm in ("n", "beta", "psi"):
            out[nm] = _entry(None, None, None, None, "1")
    if vary_kw:
        kw = math.exp(theta[2])
        lo, hi = np.exp(ci[2, 0]), np.exp(ci[2, 1])
        out["kw"] = _entry(kw, kw * se[2], lo, hi, PARAMETERS["kw"].unit)
        out["w"] = _entry(kw / k, kw * se[2] / k, lo / k, hi / k, PARAMETERS["w"].unit)
    else:
        out["kw"] = _entry(None, None, None, None, PARAMETERS["kw"].unit)
        out["w"] = _entry(None, None, None, None, PARAMETERS["w"].unit)
    return {nm: out[nm] for nm in REPORTED}


def correlation(cov: np.ndarray, se: np.ndarray, est: np.ndarray, success: bool) -> Correlation | None:
    """Correlation of the estimated components (None if none or the fit failed)."""
    idx = [j for j in range(3) if est[j] and np.isfinite(se[j])]
    if not idx or not success:
        return None
    sub = cov[np.ix_(idx, idx)]
    corr = sub / np.outer(se[idx], se[idx])
    return Correlation([THETA_NAMES[j] for j in idx], np.clip(corr, -1.0, 1.0).tolist())


@dataclass(frozen=True)
class Statistics:
    """χ² (all blocks and Gaussian blocks), χ²_red, AIC, BIC (see :mod:`reboundfit.analysis.jointfit`)."""

    chi2: float
    chi2_gaussian: float
    chi2_red: float | None
    chi2_blocks: dict[str, float]
    ndata: int
    nvarys: int
    aic: float
    bic: float


def statistics(prob: Problem, theta: np.ndarray, vary: np.ndarray) -> Statistics:
    """Fit statistics at ``theta``."""
    r_all = prob.evaluate(theta[None, :], jacobian=False)[0][0]
    # The block of each residual as a small integer: comparing 10^6 str objects five times cost more.
    index = {b: i for i, b in enumerate(_BLOCKS)}
    labels = prob.residual_blocks().tolist()
    blocks = np.fromiter(map(index.__getitem__, labels), dtype=np.intp, count=len(labels))
    gauss = (blocks == index["talc"]) | (blocks == index["clean"]) | (blocks == index["critical"])
    chi2 = float(np.sum(r_all**2))
    chi2_gauss = float(np.sum(r_all[gauss] ** 2))
    nv = int(vary.sum())
    dof = prob.n_gaussian - nv
    ndata = prob.n_obs
    return Statistics(
        chi2=chi2,
        chi2_gaussian=chi2_gauss,
        chi2_red=chi2_gauss / dof if dof > 0 else None,
        chi2_blocks={b: float(np.sum(r_all[blocks == index[b]] ** 2)) for b in _BLOCKS},
        ndata=ndata,
        nvarys=nv,
        aic=chi2 + 2.0 * nv,
        bic=chi2 + nv * math.log(max(ndata, 1)),
    )


def _residual_rows(
    campaign: Campaign, prob: Problem, theta: np.ndarray, lhc: np.ndarray | None
) -> tuple[Residuals, np.ndarray]:
    """Every observation's residual, and the mask of the Gaussian ones (all but ``stuck``).

    Columnar (no per-observation Python work): at 10^5-10^6 drops a loop here cost seconds.
    """
    d, crit = campaign.drops, campaign.critical
    r_all = prob.evaluate(theta[None, :], jacobian=False)[0][0]
    nt, nb, ns = len(prob.talc_h), len(prob.bounce_h), len(prob.stuck_h)
    a0, n = theta[0], theta[1]
    # (block, observation rows in the drops or critical table, h or None, data - model, r index)
    parts: list[tuple[str, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]] = []
    i = prob.obs_src[:nt]
    parts.append(("talc", i, d.drop_height[i], d.rebound_height[i] - a0 * prob.talc_h, np.arange(nt)))
    if lhc is not None:
        i = prob.obs_src[nt : nt + nb]
        h = d.drop_height[i]
        hc = np.exp(lhc[prob.bounce_ind])
        model = -a0 * h * np.expm1((6.0 - 3.0 * n) / 10.0 * (np.log(hc) - np.log(h)))  # Eq 22, unclipped
        parts.append(("clean", i, h, d.rebound_height[i] - model, nt + np.arange(nb)))
        i = prob.obs_src[nt + nb : nt + nb + ns]
        h = d.drop_height[i]
        parts.append(("stuck", i, h, h - np.exp(lhc[prob.stuck_ind]), nt + 2 * nb + np.arange(ns)))
        nc = len(prob.crit_lnhc)
        i = prob.obs_src[nt + nb + ns : nt + nb + ns + nc]
        value = crit.critical_height[i] - np.exp(lhc[prob.crit_ind])
        parts.append(("critical", i, None, value, nt + 2 * nb + ns + np.arange(nc)))
    # The problem groups each block's rows by indenter; the table lists them in campaign order.
    parts = [_campaign_order(*part) for part in parts]
    tables = [crit if block == "critical" else d for block, *_ in parts]
    labels = np.array([block for block, *_ in parts], dtype=object)
    res = Residuals(
        labels.repeat([len(p[1]) for p in parts]),
        _concat([t.indenter[p[1]] for t, p in zip(tables, parts, strict=True)], object),
        _concat([t.source[p[1]] for t, p in zip(tables, parts, strict=True)], object),
        _concat([t.row[p[1]] for t, p in zip(tables, parts, strict=True)], int),
        _concat([np.full(len(p[1]), np.nan) if p[2] is None else p[2] for p in parts], float),
        _concat([p[3] for p in parts], float),
        _concat([r_all[p[4]] for p in parts], float),
    )
    return res, res.block != "stuck"


def _campaign_order(block: str, rows: np.ndarray, h: np.ndarray | None, value: np.ndarray, ridx: np.ndarray):
    o = np.argsort(rows, kind="stable")
    return block, rows[o], None if h is None else h[o], value[o], ridx[o]


def _concat(arrays: list[np.ndarray], dtype) -> np.ndarray:
    return np.concatenate(arrays).astype(dtype, copy=False) if arrays else np.zeros(0, dtype=dtype)


def _residual_rms(res: Residuals, gaussian: np.ndarray, names: list[str]) -> dict[str, float | None]:
    """Root mean square of each indenter's Gaussian residuals (None if it has none).

    Each indenter's residuals are averaged in the order of the observations (talc, clean, critical),
    so the sum rounds as it always has.
    """
    z = res.normalized[gaussian]
    index = {nm: i for i, nm in enumerate(names)}
    code = np.fromiter(map(index.__getitem__, res.indenter[gaussian]), dtype=np.intp, count=len(z))
    order = np.argsort(code, kind="stable")
    bounds = np.searchsorted(code[order], np.arange(len(names) + 1))
    out: dict[str, float | None] = {}
    for i, nm in enumerate(names):
        mine = z[order[bounds[i] : bounds[i + 1]]]
        out[nm] = finite_or_none(math.sqrt(float(np.mean(np.square(mine))))) if mine.size else None
    return out


def per_indenter(
    campaign: Campaign,
    inv: Inventory,
    prob: Problem,
    theta: np.ndarray,
    vary_kw: bool,
    cov: np.ndarray,
    est: np.ndarray,
) -> tuple[list[IndenterFit], Residuals]:
    """Every indenter's fitted h_c (with its stderr from the covariance) and every observation's residual."""
    crit = campaign.critical
    lhc = dlhc = None
    if vary_kw and prob.names:
        lhc_b, dlhc_b = prob.log_critical_heights(theta[None, :])
        lhc, dlhc = lhc_b[0], dlhc_b[0]
    residuals, gaussian = _residual_rows(campaign, prob, theta, lhc)
    rms = _residual_rms(residuals, gaussian, list(inv.names))
    idx_of = {nm: i for i, nm in enumerate(prob.names)}
    eidx = np.flatnonzero(est)
    sub = cov[np.ix_(eidx, eidx)] if eidx.size else np.zeros((0, 0))
    out = []
    for nm in inv.names:
        hc = se_hc = None
        if lhc is not None and nm in idx_of:
            i = idx_of[nm]
            hc = math.exp(lhc[i])
            if eidx.size and np.all(np.isfinite(sub)):
                gvec = dlhc[i, eidx]
                var = float(gvec @ sub @ gvec)
                se_hc = hc * math.sqrt(var) if var >= 0 else None
        meas = crit.critical_height[crit.indenter == nm]
        out.append(
            IndenterFit(
                indenter=nm,
                diameter_m=campaign.indenters[nm].diameter,
                mass_kg=campaign.indenters[nm].mass,
                critical_height_fitted_m=finite_or_none(hc),
                critical_height_fitted_stderr_m=finite_or_none(se_hc),
                critical_height_measured_m=finite_or_none(float(np.exp(np.mean(np.log(meas))))) if len(meas) else None,
                n_clean=inv.n_bounce[nm],
                n_stuck=inv.n_stuck[nm],
                n_talc=inv.n_talc[nm],
                n_critical=inv.n_crit[nm],
                residual_rms=rms[nm],
            )
        )
    return out, residuals
