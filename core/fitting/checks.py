"""Checks of a fit: cross-checks between the analyses, and statistical tests of a campaign's adequacy.

:func:`alpha0_conflict` compares the paper's procedure (analysis A) with the joint fit (analysis B).
The tests of "honest on real data" are pure functions of arrays (SI): replicate groups and their pure
error, the lack-of-fit F test, the talc rate trend and consistency, contradictory drops, the χ̄²
p-value of a boundary test, and Student-t weights and outliers.  Each takes the rows it needs
(heights [m], σ [m], labels) and returns a small frozen dataclass with the statistic, its degrees of
freedom, the p-value and what a message needs; its ``diagnostic`` method gives the
:class:`~reboundfit.diagnostics.Diagnostic` to show when the test fires.  A test the data cannot
support returns :class:`Untested` (falsy, like ``None``, with the reason) instead; bad inputs (NaN,
mismatched lengths, heights ≤ 0) raise :class:`~reboundfit.diagnostics.DomainError` naming the parameter.

The error model is the project's: σ(h')² = σ_abs² + (σ_rel·h')² for a rebound height h' [m].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reboundfit import validate as v
from reboundfit.diagnostics import Diagnostic, DomainError
from reboundfit.fitting.procedure import ProcedureResult
from reboundfit.fitting.result import JointFit

#: Height resolution of replicate drops, (relative [1], absolute [m]): two drops are at the same height
#: when they differ by at most max(0.5 % of the height, 0.5 mm).  0.5 mm is the reading resolution of a
#: millimetre scale; 0.5 % covers a release height set by hand on a tall stand (±5 mm at 1 m).
HEIGHT_RESOLUTION: tuple[float, float] = (0.005, 5e-4)
#: p below which a ``diagnostic`` method reports its test as failed (the joint fit's INADEQUATE_P).
ALARM_P = 1e-3
#: |correlation| of the (σ_abs², σ_rel²) estimates above which only their combination is determinable.
SEPARABLE_CORRELATION = 0.99
#: Degrees of freedom of the Student-t likelihood by default (a common robust choice, Lange et al. 1989).
DEFAULT_NU = 4.0
#: Probability that a correct-model campaign gets at least one outlier flag (family-wise false flags).
OUTLIER_LEVEL = 0.01
#: Δ(−2 ln L) of a one-sided 95 % upper limit of a parameter at its bound: the χ̄² 0.5·χ²(0) + 0.5·χ²(1)
#: 95 % quantile, the χ²(1) 90 % quantile.
UPPER95_BOUNDARY = 2.705543454095404
#: Standard gravity [m s⁻²] (= reboundfit.constants.STANDARD_GRAVITY; only the speeds reported use it,
#: the slope of ln(h'/h) against ln v does not depend on g).
_G = 9.80665

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Untested:
    """A test the data cannot support; falsy, so ``if not result:`` reads like ``if result is None:``.

    Attributes
    ----------
    test
        Name of the function that declined.
    reason
        One readable sentence saying why (for a ``procedure_note``).
    """

    test: str
    reason: str

    def __bool__(self) -> Literal[False]:
        return False


# --------------------------------------------------------------------------------------------- inputs


def _labels(name: str, values: ArrayLike, n: int | None = None) -> NDArray[np.object_]:
    arr = np.asarray(values, dtype=object).ravel()
    if n is not None and arr.size != n:
        raise DomainError(name, f"has {arr.size} values, expected {n} (one per drop)")
    from pandas.api.types import infer_dtype

    if infer_dtype(arr, skipna=False) in ("string", "empty"):  # already str (one C pass): no conversion
        return arr.copy()
    return arr.astype(str).astype(object)


def _sorted_codes(labels: NDArray[np.object_]) -> tuple[list[str], IntArray]:
    """Return the distinct labels (str), sorted, and each row's position among them (a hash pass, in C)."""
    import pandas as pd

    codes, distinct = pd.factorize(labels, sort=True)
    return [str(x) for x in distinct], np.asarray(codes, dtype=np.int64)


def _sized(name: str, arr: FloatArray, n: int) -> FloatArray:
    arr = np.ravel(arr)
    if arr.size != n:
        raise DomainError(name, f"has {arr.size} values, expected {n} (one per drop)")
    return arr


def _resolution(resolution: tuple[float, float]) -> tuple[float, float]:
    try:
        rel, ab = (float(x) for x in resolution)
    except (TypeError, ValueError) as exc:
        raise DomainError("resolution", f"must be (relative, absolute [m]), got {resolution!r}") from exc
    v.non_negative("resolution", [rel, ab])
    return rel, ab


def _pair_codes(first: tuple[list[str], IntArray], second: tuple[list[str], IntArray]) -> IntArray:
    """Return the code of each row's (first, second) label pair, numbered in the order of their joined text.

    That order is the one the group ids have always followed (the labels were once joined per row); a
    pair is one key even when its joined text equals another pair's.
    """
    (a, ca), (b, cb) = first, second
    pair = ca * len(b) + cb
    present = np.flatnonzero(np.bincount(pair, minlength=len(a) * len(b))).tolist()
    ranked = sorted(present, key=lambda p: (a[p // len(b)] + b[p % len(b)], p))
    rank = np.zeros(len(a) * len(b), dtype=np.int64)
    rank[ranked] = np.arange(len(ranked))
    return rank[pair]


def _clusters(key: NDArray[Any], h: FloatArray, resolution: tuple[float, float]) -> IntArray:
    """Cluster id of every row: rows of one key whose heights lie within the resolution of the cluster's lowest.

    Anchoring each cluster at its lowest height (not chaining neighbours) keeps a cluster's span within
    one resolution however many drops it holds.  Ids follow (key, height) order.  ``key`` holds labels
    (str) or integer codes in the labels' order; the end of every cluster that could start at a row is
    found for all rows at once, so only the walk from one cluster's start to the next is a loop.
    """
    rel, ab = resolution
    codes = _sorted_codes(key)[1] if key.dtype == object else np.asarray(key, dtype=np.int64)
    order = np.lexsort((h, codes))
    ks, hs = codes[order], h[order]
    bounds = np.r_[0, np.flatnonzero(ks[1:] != ks[:-1]) + 1, hs.size]
    end = np.empty(hs.size, dtype=np.int64)
    for lo, hi in zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True):
        seg = hs[lo:hi]  # one key's heights, sorted
        end[lo:hi] = lo + np.maximum(
            np.searchsorted(seg, seg + np.maximum(rel * seg, ab), side="right"), np.arange(1, seg.size + 1)
        )
    nxt = end.tolist()
    start = np.zeros(hs.size, dtype=bool)
    i = 0
    while i < hs.size:
        start[i] = True
        i = nxt[i]
    out = np.empty(h.size, dtype=np.int64)
    out[order] = np.cumsum(start) - 1
    return out


def _replicates_only(cluster: IntArray) -> IntArray:
    """Renumber clusters of ≥ 2 rows 0..G−1 (in cluster order), −1 for the rest."""
    out = np.full(cluster.size, -1, dtype=np.int64)
    ok = cluster >= 0
    if not ok.any():
        return out
    _, inverse, counts = np.unique(cluster[ok], return_inverse=True, return_counts=True)
    new = np.cumsum(counts >= 2) - 1
    out[ok] = np.where(counts[inverse] >= 2, new[inverse], -1)
    return out


def replicate_groups(
    indenter: ArrayLike,
    surface: ArrayLike,
    drop_height: ArrayLike,
    resolution: tuple[float, float] = HEIGHT_RESOLUTION,
    rebound: ArrayLike | None = None,
) -> IntArray:
    """Replicate group of each drop: same indenter, same surface, same drop height within the resolution.

    Parameters
    ----------
    indenter, surface
        Labels of each drop (strings).
    drop_height
        Drop heights h [m], > 0.
    resolution
        (relative [1], absolute [m]): drops are at one height when within max(rel·h, abs) of the
        group's lowest drop; default 0.5 % or 0.5 mm, whichever is larger (:data:`HEIGHT_RESOLUTION`).
    rebound
        Rebound heights h' [m]; when given, stuck drops (h' = 0, censored, not a height with scatter)
        are left out of every group.

    Returns
    -------
    numpy.ndarray
        Group id 0..G−1 per drop (in indenter, surface, height order), −1 for a drop with no replicate.
    """
    h = v.positive("drop_height", drop_height).ravel()
    n = h.size
    key = _pair_codes(_sorted_codes(_labels("indenter", indenter, n)), _sorted_codes(_labels("surface", surface, n)))
    keep = np.ones(n, dtype=bool)
    if rebound is not None:
        keep = _sized("rebound", v.non_negative("rebound", rebound), n) > 0
    cl = np.full(n, -1, dtype=np.int64)
    cl[keep] = _clusters(key[keep], h[keep], _resolution(resolution))
    return _replicates_only(cl)


def _count(name: str, value: int, low: int) -> int:
    try:
        k = int(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise DomainError(name, f"must be an integer >= {low}, got {value!r}") from exc
    if k != value or k < low:
        raise DomainError(name, f"must be an integer >= {low}, got {value!r}")
    return k


def _groups(groups: ArrayLike, n: int) -> IntArray:
    g = np.ravel(np.asarray(groups))
    if g.size != n:
        raise DomainError("groups", f"has {g.size} values, expected {n} (one per row)")
    if g.size and not np.issubdtype(g.dtype, np.integer):
        raise DomainError("groups", "must be integer group ids (−1 for no replicate), as replicate_groups gives")
    return g.astype(np.int64)


# ------------------------------------------------------------------------------------------ pure error


@dataclass(frozen=True)
class PureError:
    """σ_abs and σ_rel of the error model from the scatter within replicate groups only.

    Attributes
    ----------
    sigma_abs, sigma_rel
        Estimates [m], [1]; ``None`` when ``determinable == "combined"`` (the data fix only σ at
        ``reference_rebound``).  A value at its bound is exactly 0.0 with ``at_bound`` set.
    sigma_abs_stderr, sigma_rel_stderr
        Their standard errors (expected information, delta method from the variances); ``None`` at a
        bound or when not determinable.
    upper95
        One-sided 95 % profile-likelihood upper limits (σ_abs [m], σ_rel [1]) of a σ at its bound of 0,
        else ``None`` (the boundary's χ̄² quantile, :data:`UPPER95_BOUNDARY`).
    at_bound
        Whether σ_abs, σ_rel sit at their bound of 0 (reported as such, not as a measurement of 0).
    determinable
        ``"both"``, or ``"combined"`` when |corr| of the two variance estimates exceeds
        :data:`SEPARABLE_CORRELATION` (e.g. every group at a similar h').
    correlation
        Correlation of the (σ_abs², σ_rel²) estimates (−1 when the information is singular).
    reference_rebound
        h_ref [m], the root of the dof-weighted mean of the groups' squared mean rebounds.
    sigma_combined, sigma_combined_stderr
        σ(h_ref) [m] and its stderr: always determinable.
    dof
        Σ (n_g − 1) over the groups.
    n_groups, n_rows
        Groups with ≥ 2 rows, and their rows.
    """

    def __bool__(self) -> Literal[True]:
        return True

    sigma_abs: float | None
    sigma_abs_stderr: float | None
    sigma_rel: float | None
    sigma_rel_stderr: float | None
    upper95: tuple[float | None, float | None]
    at_bound: tuple[bool, bool]
    determinable: str
    correlation: float
    reference_rebound: float
    sigma_combined: float
    sigma_combined_stderr: float
    dof: int
    n_groups: int
    n_rows: int


def _within(g: IntArray, y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per group with ≥ 2 rows: dof n − 1, mean, and Σ (y − mean)²."""
    sel = g >= 0
    _, inv, cnt = np.unique(g[sel], return_inverse=True, return_counts=True)
    ys = y[sel]
    mean = np.bincount(inv, weights=ys) / cnt
    ss = np.bincount(inv, weights=(ys - mean[inv]) ** 2)
    keep = cnt >= 2
    return (
        (cnt[keep] - 1).astype(np.float64),
        np.asarray(mean[keep], dtype=np.float64),
        np.asarray(ss[keep], dtype=np.float64),
    )


def pure_error(
    groups: ArrayLike,
    rebound: ArrayLike,
    separable_correlation: float = SEPARABLE_CORRELATION,
) -> PureError | Untested:
    """REML estimate of σ_abs and σ_rel from the scatter within replicate groups only.

    Each group g of n_g rebounds at one height is taken to share a mean μ_g (a nuisance parameter) and
    σ_g² = σ_abs² + σ_rel²·μ_g², with μ_g at the group mean.  The within-group sum of squares SS_g is
    then σ_g²·χ²(n_g − 1), independent of the means, and −2 ln L of these contrasts,
    ``Σ_g [SS_g/σ_g² + (n_g − 1) ln σ_g²]``, is the restricted (REML) likelihood: a constant σ comes out
    as ΣSS/Σ(n_g − 1), not the biased ΣSS/Σn_g.  It is minimised over σ_abs ≥ 0, σ_rel ≥ 0 with the
    overall scale profiled out and the mixing angle searched on a grid then refined, so a bound is found
    exactly.  No physics model enters: this is the "pure error" of the lack-of-fit test.  With pairs
    (one dof per group) σ̂ is biased low by about 0.2 stderr (the bias of a square root of few-dof
    variances); on 2000 simulated campaigns of 52 pairs the z-scores have sd 1.03 (σ_abs), 1.05 (σ_rel).

    Parameters
    ----------
    groups
        Group id per row (−1: no replicate, ignored), e.g. from :func:`replicate_groups`.
    rebound
        Rebound heights h' [m]; the rows of a group must have h' > 0 (leave stuck drops out).
    separable_correlation
        |corr| above which only the combined σ is reported.

    Returns
    -------
    PureError or Untested
        ``Untested`` when no group has two rows or the replicates show no scatter at all.
    """
    y = v.non_negative("rebound", rebound).ravel()
    g = _groups(groups, y.size)
    if np.any((g >= 0) & (y <= 0)):
        bad = int(g[(g >= 0) & (y <= 0)][0])
        raise DomainError("rebound", f"replicate group {bad} holds a stuck drop (h' = 0); leave stuck drops out")
    d, m, ss = _within(g, y)
    if d.size == 0:
        return Untested("pure_error", "no replicate drops (two drops of one indenter and surface at one height)")
    if not np.any(ss > 0):
        return Untested("pure_error", "the replicate drops show no scatter (identical rebound heights)")
    dof = float(d.sum())
    m2 = float(np.sum(d * m * m) / dof)  # h_ref², also the unit of σ_rel²·h'²
    q = m * m / m2

    def profiled(phi: float) -> tuple[float, float]:
        w = (1.0 - phi) + phi * q
        s = float(np.sum(ss / w)) / dof
        return dof * math.log(s) + float(np.sum(d * np.log(w))), s

    phi = _best_mixing(lambda p: profiled(p)[0])
    s = profiled(phi)[1]
    a_bound, r_bound = phi == 1.0, phi == 0.0
    a, rr = 1.0 - phi, phi  # σ_abs², σ_rel²·h_ref² in units of s

    # Expected information of (a, rr): Σ d_g/(2 σ_g⁴) (1, q_g)(1, q_g)ᵀ with σ_g² = a + rr·q_g (units of s).
    wg = d / (2.0 * (a + rr * q) ** 2)
    info = np.array([[np.sum(wg), np.sum(wg * q)], [np.sum(wg * q), np.sum(wg * q * q)]])
    det = float(info[0, 0] * info[1, 1] - info[0, 1] ** 2)
    singular = det <= 1e-12 * float(info[0, 0] * info[1, 1])
    cov = np.linalg.pinv(info)
    corr = -1.0 if singular else float(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]))
    separable = not singular and abs(corr) <= float(separable_correlation)

    sig_abs = math.sqrt(s * a) if not a_bound else 0.0
    sig_rel = math.sqrt(s * rr / m2) if not r_bound else 0.0
    se_abs = se_rel = None
    if separable:
        var_a = 1.0 / info[0, 0] if r_bound else cov[0, 0]
        var_r = 1.0 / info[1, 1] if a_bound else cov[1, 1]
        # delta method from the variance components: se(σ) = se(σ²)/(2σ)
        se_abs = None if a_bound else s * math.sqrt(var_a) / (2.0 * sig_abs)
        se_rel = None if r_bound else s * math.sqrt(var_r) / m2 / (2.0 * sig_rel)
    upper: list[float | None] = [None, None]
    if separable and (a_bound or r_bound):
        upper[0 if a_bound else 1] = _upper95(d, ss / s, q, (a, rr), 0 if a_bound else 1)
        if upper[0] is not None:
            upper[0] = math.sqrt(upper[0] * s)
        if upper[1] is not None:
            upper[1] = math.sqrt(upper[1] * s / m2)
    gvec = np.array([1.0, 1.0])  # σ² at h_ref is a + rr in units of s
    var_c = float(gvec @ cov @ gvec) * s * s
    sig_c = math.sqrt(s * (a + rr))
    return PureError(
        sigma_abs=sig_abs if separable else None,
        sigma_abs_stderr=se_abs,
        sigma_rel=sig_rel if separable else None,
        sigma_rel_stderr=se_rel,
        upper95=(upper[0], upper[1]),
        at_bound=(a_bound and separable, r_bound and separable),
        determinable="both" if separable else "combined",
        correlation=corr,
        reference_rebound=math.sqrt(m2),
        sigma_combined=sig_c,
        sigma_combined_stderr=math.sqrt(var_c) / (2.0 * sig_c),
        dof=int(dof),
        n_groups=int(d.size),
        n_rows=int(d.sum() + d.size),
    )


def _best_mixing(objective: Callable[[float], float]) -> float:
    """Return the mixing φ in [0, 1] that minimises ``objective`` (:func:`pure_error`'s profiled −2 ln L).

    φ = σ_rel²h_ref² / (σ_abs² + σ_rel²h_ref²), searched as logit t: a grid, then Brent's method in the
    best cell; φ = 0 (σ_rel at its bound) and φ = 1 (σ_abs at its bound) are compared exactly.
    """
    from scipy.optimize import minimize_scalar

    def at(t: float) -> float:
        return objective(1.0 / (1.0 + math.exp(-t)))

    u = np.linspace(-14.0, 14.0, 57)
    j = int(np.argmin([at(float(t)) for t in u]))
    lo_t = float(u[j - 1]) if j > 0 else -30.0
    hi_t = float(u[j + 1]) if j < u.size - 1 else 30.0
    r = minimize_scalar(at, bounds=(lo_t, hi_t), method="bounded", options={"xatol": 1e-10})
    phi, best = 1.0 / (1.0 + math.exp(-float(r.x))), float(r.fun)
    if at(float(u[j])) < best:
        phi, best = 1.0 / (1.0 + math.exp(-float(u[j]))), at(float(u[j]))
    tol = 1e-10 * max(1.0, abs(best))
    for edge in (0.0, 1.0):
        f_edge = objective(edge)
        if f_edge <= best + tol:
            phi, best = edge, f_edge
    return phi


def _upper95(
    d: FloatArray, ss: FloatArray, q: FloatArray, est: tuple[float, float], j: int, start: float = 0.0
) -> float | None:
    """One-sided 95 % profile upper limit of component j (0: a, 1: rr, units of the scale).

    ``ss`` is in units of the scale, ``est`` the estimate (a, rr); −2 ln L is profiled over the other
    component and the limit is where it has risen by :data:`UPPER95_BOUNDARY`, searched above ``start``
    (0 for a component at its bound; the estimate itself for one inside).
    """
    from scipy.optimize import brentq, minimize_scalar

    def f(a: float, rr: float) -> float:
        s2 = a + rr * q
        return float(np.sum(ss / s2 + d * np.log(s2)))

    fmin = f(*est)

    def prof(x: float) -> float:
        # the other component profiled over [0, 10] (units of the scale: the data's σ² is ~1)
        def other(y: float) -> float:
            return f(x, y) if j == 0 else f(y, x)

        r = minimize_scalar(other, bounds=(0.0, 10.0), method="bounded", options={"xatol": 1e-10})
        best = min(float(r.fun), other(0.0)) if x > 0 else float(r.fun)  # σ² = 0 at (0, 0)
        return best - fmin - UPPER95_BOUNDARY

    hi = max(1.0, 2.0 * start)
    while prof(hi) < 0:
        hi *= 4.0
        if hi > 1e6:
            return None
    if prof(start) >= 0:
        return float(start)
    return float(brentq(prof, start, hi, xtol=1e-12))


# --------------------------------------------------------------------------------------- lack of fit


@dataclass(frozen=True)
class LackOfFit:
    """The weighted lack-of-fit F test.

    Attributes
    ----------
    f, p
        F = (SS_lof/dof_lof)/(SS_pe/dof_pe) and its upper-tail p-value.
    ss_lof, ss_pe
        Weighted sums of squares [1]: group means against the model, and rows against their group mean.
    dof_lof, dof_pe
        c − n_params (c = groups + unreplicated rows) and N − c.
    n_rows, n_groups
        Rows tested, replicate groups among them.
    """

    def __bool__(self) -> Literal[True]:
        return True

    f: float
    p: float
    ss_lof: float
    ss_pe: float
    dof_lof: int
    dof_pe: int
    n_rows: int
    n_groups: int

    def diagnostic(self, alarm_p: float = ALARM_P, what: str = "the rebounds") -> Diagnostic | None:
        """``model_inadequate`` naming the test, when p < ``alarm_p``."""
        if self.p >= alarm_p:
            return None
        return Diagnostic(
            "model_inadequate",
            f"lack-of-fit F test: {what}' group means depart from the model more than the replicates scatter "
            f"(F = {self.f:.3g} on {self.dof_lof} and {self.dof_pe} dof, p = {self.p:.2g}, {self.n_groups} "
            "replicate groups): the model's shape does not describe the data",
        )


def lack_of_fit(
    rebound: ArrayLike,
    model: ArrayLike,
    sigma: ArrayLike,
    groups: ArrayLike,
    n_params: int,
) -> LackOfFit | Untested:
    """Classical weighted lack-of-fit F test of a fitted model against replicate scatter.

    With weights w = 1/σ² and residuals e = h' − model, the weighted residual sum of squares splits
    exactly into pure error Σ w (e − ē_g)² (rows against their group's weighted mean residual, N − c
    dof) and lack of fit Σ_g W_g ē_g² (c − p dof), where c counts the replicate groups and the
    unreplicated rows, each its own group.  Residuals rather than h' are grouped so that the small
    spread of the model within one group (heights within the resolution) is not counted as scatter.
    F = (SS_lof/(c − p))/(SS_pe/(N − c)) does not depend on the overall scale of σ (an estimated σ_abs,
    σ_rel are fine), only on the relative weights.  Measured on simulated correct-model campaigns of the
    sample's balls (56 clean bounces and 48 talc drops, two per height, β held; tests/test_fitting_checks.py):
    p < 0.05 in 5.1 % of 2000, p < 10⁻³ in 0.1 %.

    Parameters
    ----------
    rebound, model
        Observed and fitted rebound heights h' [m] of the Gaussian rows (bounces, not stuck drops).
    sigma
        σ(h') of each row [m], > 0.
    groups
        Replicate group per row (−1: none), from :func:`replicate_groups`.
    n_params
        Physics parameters fitted to these rows.

    Returns
    -------
    LackOfFit or Untested
        ``Untested`` when there are no replicates, the replicates show no scatter, or c − p ≤ 0.
    """
    from scipy.special import fdtrc

    y = v.finite("rebound", rebound).ravel()
    n = y.size
    mu = _sized("model", v.finite("model", model), n)
    w = 1.0 / _sized("sigma", v.positive("sigma", sigma), n) ** 2
    g = _groups(groups, n)
    p = _count("n_params", n_params, 0)
    # every unreplicated row its own level
    lvl = np.where(g >= 0, g, -1)
    single = lvl < 0
    lvl = lvl.copy()
    lvl[single] = (lvl.max(initial=-1) + 1) + np.arange(int(single.sum()))
    _, inv, cnt = np.unique(lvl, return_inverse=True, return_counts=True)
    c = cnt.size
    dof_pe, dof_lof = n - c, c - p
    if dof_pe <= 0:
        return Untested("lack_of_fit", "no replicate drops: the lack-of-fit test needs repeats at one height")
    if dof_lof <= 0:
        return Untested(
            "lack_of_fit", f"{c} distinct heights for {p} parameters: no degrees of freedom left for lack of fit"
        )
    e = y - mu
    wsum = np.bincount(inv, weights=w)
    ebar = np.bincount(inv, weights=w * e) / wsum
    ss_pe = float(np.sum(w * (e - ebar[inv]) ** 2))
    ss_lof = float(np.sum(wsum * ebar**2))
    if ss_pe <= 0:
        return Untested("lack_of_fit", "the replicate drops show no scatter (identical rebound heights)")
    f = (ss_lof / dof_lof) / (ss_pe / dof_pe)
    return LackOfFit(
        f=f,
        p=float(fdtrc(dof_lof, dof_pe, f)),
        ss_lof=ss_lof,
        ss_pe=ss_pe,
        dof_lof=int(dof_lof),
        dof_pe=int(dof_pe),
        n_rows=n,
        n_groups=int(np.sum(cnt >= 2)),
    )


# ---------------------------------------------------------------------------------------- rate trend


@dataclass(frozen=True)
class RateTrend:
    """Trend of the talc resilience with impact speed: α0 ∝ v^m.

    Attributes
    ----------
    slope, stderr
        m [1] of ln(h'/h) against ln v, and its stderr (scaled by sqrt(max(1, χ²_red)) when ``scaled``).
    t, p, dof
        m/stderr, its two-sided Student-t p-value, and the residual dof N − K − 1 (K intercepts).
    chi2_red
        χ²/dof of the weighted fit.
    scaled
        Whether the stderr was scaled by sqrt(χ²_red) (σ estimated and χ²_red > 1).
    speed_range
        (lowest, highest) impact speed v = sqrt(2 g h) [m s⁻¹].
    n_rows, n_indenters
        Talc drops and indenters (intercepts) in the fit.
    """

    def __bool__(self) -> Literal[True]:
        return True

    slope: float
    stderr: float
    t: float
    p: float
    dof: int
    chi2_red: float
    scaled: bool
    speed_range: tuple[float, float]
    n_rows: int
    n_indenters: int

    def diagnostic(self, alarm_p: float = ALARM_P) -> Diagnostic | None:
        """``alpha0_rate_dependent`` when p < ``alarm_p``."""
        if self.p >= alarm_p:
            return None
        return Diagnostic(
            "alpha0_rate_dependent",
            f"talc rebounds: h'/h trends with impact speed, alpha0 ∝ v^m with m = {self.slope:+.3g} ± "
            f"{self.stderr:.2g} (t = {self.t:.1f}, p = {self.p:.2g}, {self.n_rows} drops, v = "
            f"{self.speed_range[0]:.2g}-{self.speed_range[1]:.2g} m/s): the bulk resilience is rate dependent, "
            "and one alpha0 misdescribes the range",
        )


def rate_trend(
    drop_height: ArrayLike,
    rebound: ArrayLike,
    sigma: ArrayLike,
    indenter: ArrayLike | None = None,
    sigma_estimated: bool = True,
    resolution: tuple[float, float] = HEIGHT_RESOLUTION,
) -> RateTrend | Untested:
    """Weighted least-squares slope of ln(h'/h) against ln v on talc drops (v = sqrt(2 g h)).

    On talc the paper's model is h' = α0·h at every speed; a slope m ≠ 0 means α0 ∝ v^m.  The response
    is y = ln(h'/h) + ½(σ/h')², the log corrected to second order for its bias (E ln h' ≈ ln μ − σ²/2μ²,
    which would otherwise tilt the low drops, where σ_abs dominates); its σ_y = σ/h'.  With
    ``indenter`` each indenter has its own intercept (its own α0) and one common slope.  Measured on
    simulated correct-model talc runs (48 drops, four balls, 0.6-3.1 m/s): p < 0.05 in 4.7 % of 10000.

    Parameters
    ----------
    drop_height, rebound
        Talc drops' h and h' [m], both > 0.
    sigma
        σ(h') [m] of each drop, > 0.
    indenter
        Labels for per-indenter intercepts; ``None`` = one intercept.
    sigma_estimated
        Whether σ came from the data (the error model's estimate): then the stderr is scaled by
        sqrt(max(1, χ²_red)).  With a σ known a priori pass ``False``.
    resolution
        Heights closer than this count as one (see :func:`replicate_groups`); ≥ 2 distinct heights needed.

    Returns
    -------
    RateTrend or Untested
        ``Untested`` with fewer than two distinct heights for any indenter or no residual dof.
    """
    from scipy.special import stdtr

    h = v.positive("drop_height", drop_height).ravel()
    n = h.size
    y_obs = _sized("rebound", v.positive("rebound", rebound), n)
    sig = _sized("sigma", v.positive("sigma", sigma), n)
    ind = _labels("indenter", indenter, n) if indenter is not None else np.full(n, "", dtype=object)
    names, k_of = np.unique(ind, return_inverse=True)
    distinct = _clusters(ind, h, _resolution(resolution))
    if not any(np.unique(distinct[k_of == k]).size >= 2 for k in range(names.size)):
        return Untested("rate_trend", "the talc drops of every indenter are at one height: no speed range")
    x = 0.5 * np.log(2.0 * _G * h)
    y = np.log(y_obs / h) + 0.5 * (sig / y_obs) ** 2
    w = (y_obs / sig) ** 2
    wk = np.bincount(k_of, weights=w)
    xt = x - (np.bincount(k_of, weights=w * x) / wk)[k_of]
    yt = y - (np.bincount(k_of, weights=w * y) / wk)[k_of]
    sxx = float(np.sum(w * xt * xt))
    dof = n - names.size - 1
    if dof < 1 or sxx <= 0:
        return Untested("rate_trend", f"{n} talc drops for {names.size} intercepts and a slope: no residual dof")
    m = float(np.sum(w * xt * yt)) / sxx
    chi2_red = float(np.sum(w * (yt - m * xt) ** 2)) / dof
    scaled = bool(sigma_estimated and chi2_red > 1.0)
    se = math.sqrt((chi2_red if scaled else 1.0) / sxx)
    t = m / se
    v_ = np.sqrt(2.0 * _G * h)
    return RateTrend(
        slope=m,
        stderr=se,
        t=t,
        p=float(2.0 * stdtr(dof, -abs(t))),
        dof=int(dof),
        chi2_red=chi2_red,
        scaled=scaled,
        speed_range=(float(v_.min()), float(v_.max())),
        n_rows=n,
        n_indenters=int(names.size),
    )


# -------------------------------------------------------------------------------- talc consistency


@dataclass(frozen=True)
class IndenterAlpha0:
    """One indenter's talc α0 = weighted mean of h'/h [1], its stderr [1] and its number of drops."""

    indenter: str
    alpha0: float
    stderr: float
    n: int


@dataclass(frozen=True)
class TalcConsistency:
    """χ² (or F) test that every indenter's talc α0 is the same.

    Attributes
    ----------
    per_indenter
        α0 of each indenter (stderr scaled by sqrt(``scale``)).
    alpha0, alpha0_stderr
        The common weighted mean α0 [1] and its stderr.
    statistic
        χ² between indenters, Σ_k W_k (α0_k − α0)² (``kind == "chi2"``), or that over (K − 1)·scale
        (``kind == "F"``).
    dof
        K − 1.
    dof_within
        Σ (n_k − 1), the dof of the within-indenter χ².
    scale
        The pooled within-indenter χ²_red when > 1 (then the F test), else 1.
    kind, p
        ``"chi2"`` or ``"F"``, and the upper-tail p-value.
    worst
        Indenter farthest from the common α0, in its own stderr.
    """

    def __bool__(self) -> Literal[True]:
        return True

    per_indenter: tuple[IndenterAlpha0, ...]
    alpha0: float
    alpha0_stderr: float
    statistic: float
    dof: int
    dof_within: int
    scale: float
    kind: str
    p: float
    worst: str

    def diagnostic(self, alarm_p: float = ALARM_P) -> Diagnostic | None:
        """``alpha0_inconsistent`` when p < ``alarm_p``."""
        if self.p >= alarm_p:
            return None
        shown = ", ".join(f"{a.indenter} {a.alpha0:.4g} ± {a.stderr:.2g}" for a in self.per_indenter)
        stat = f"chi2 = {self.statistic:.3g}" if self.kind == "chi2" else f"F = {self.statistic:.3g}"
        return Diagnostic(
            "alpha0_inconsistent",
            f"talc runs: alpha0 differs between indenters ({shown}; {stat} on {self.dof} dof, p = {self.p:.2g}, "
            f"farthest {self.worst}): one bulk resilience does not describe every ball",
        )


def talc_consistency(
    indenter: ArrayLike,
    drop_height: ArrayLike,
    rebound: ArrayLike,
    sigma: ArrayLike,
) -> TalcConsistency | Untested:
    """Per-indenter talc α0 and the test that they are equal.

    α0_k is the weighted mean of r = h'/h with σ_r = σ/h (weights 1/σ_r²), of stderr 1/sqrt(W_k).
    χ² = Σ_k W_k (α0_k − ᾱ)² is χ²(K − 1) when σ is right.  When the pooled within-indenter
    χ²_red = Σ_k Σ W (r − α0_k)² / Σ (n_k − 1) exceeds 1 (σ too small: more scatter than the error
    model says), the test becomes F = χ²/((K − 1)·χ²_red) on (K − 1, Σ (n_k − 1)) dof, so that extra
    scatter shared by every indenter is not read as a difference between them.  Switching to F only
    when χ²_red > 1 makes the test conservative: p < 0.05 in 3.9 % of 10000 simulated correct-model
    campaigns (four balls, 12 talc drops each), against 4.6 % of 4000 for the plain χ².

    Parameters
    ----------
    indenter
        Label of each talc drop.
    drop_height, rebound
        h and h' [m], h > 0, h' ≥ 0.
    sigma
        σ(h') [m], > 0.

    Returns
    -------
    TalcConsistency or Untested
        ``Untested`` with fewer than two indenters.
    """
    from scipy.special import chdtrc, fdtrc

    h = v.positive("drop_height", drop_height).ravel()
    n = h.size
    ind = _labels("indenter", indenter, n)
    r = _sized("rebound", v.non_negative("rebound", rebound), n) / h
    w = (h / _sized("sigma", v.positive("sigma", sigma), n)) ** 2
    names, k_of, cnt = np.unique(ind, return_inverse=True, return_counts=True)
    if names.size < 2:
        return Untested("talc_consistency", "talc drops of fewer than two indenters: nothing to compare")
    wk = np.bincount(k_of, weights=w)
    ak = np.bincount(k_of, weights=w * r) / wk
    within = float(np.sum(w * (r - ak[k_of]) ** 2))
    dof_w = int(n - names.size)
    red = within / dof_w if dof_w > 0 else 1.0
    scale = max(1.0, red)
    abar = float(np.sum(wk * ak) / np.sum(wk))
    chi2 = float(np.sum(wk * (ak - abar) ** 2))
    dof = int(names.size - 1)
    if scale > 1.0:
        kind, stat = "F", chi2 / dof / scale
        p = float(fdtrc(dof, dof_w, stat))
    else:
        kind, stat = "chi2", chi2
        p = float(chdtrc(dof, chi2))
    se = np.sqrt(scale / wk)
    pull = np.abs(ak - abar) / se
    per = tuple(
        IndenterAlpha0(str(nm), float(a), float(s), int(c)) for nm, a, s, c in zip(names, ak, se, cnt, strict=True)
    )
    return TalcConsistency(
        per_indenter=per,
        alpha0=abar,
        alpha0_stderr=math.sqrt(scale / float(np.sum(wk))),
        statistic=stat,
        dof=dof,
        dof_within=dof_w,
        scale=scale,
        kind=kind,
        p=p,
        worst=str(names[int(np.argmax(pull))]),
    )


# ------------------------------------------------------------------------------- stuck and bounced


@dataclass(frozen=True)
class StuckAndBounced:
    """Clean drops of one indenter at one height of which some stuck and some bounced.

    Attributes
    ----------
    indenter
        The indenter.
    drop_height
        Mean drop height of the group [m].
    stuck, bounced
        (source file, row) of the stuck drops (h' = 0) and of the bounced ones.
    """

    indenter: str
    drop_height: float
    stuck: tuple[tuple[str, int], ...]
    bounced: tuple[tuple[str, int], ...]

    def diagnostic(self) -> Diagnostic:
        """``stuck_and_bounced``, naming the files and rows."""
        return Diagnostic(
            "stuck_and_bounced",
            f"{self.indenter} at h = {self.drop_height * 1e3:.4g} mm on the clean surface: {len(self.stuck)} drop(s) "
            f"stuck ({_where(self.stuck)}) and {len(self.bounced)} bounced ({_where(self.bounced)}): the "
            "critical height is not sharp here (h_c scatters between drops, or a drop was misread)",
        )


def _where(rows: tuple[tuple[str, int], ...], limit: int = 6) -> str:
    by_file: dict[str, list[int]] = {}
    for src, row in rows[:limit]:
        by_file.setdefault(src, []).append(row)
    text = "; ".join(
        (f"{src} " if src else "") + ("row " if len(r) == 1 else "rows ") + ", ".join(map(str, r))
        for src, r in by_file.items()
    )
    return text + (" ..." if len(rows) > limit else "")


def stuck_and_bounced(
    indenter: ArrayLike,
    surface: ArrayLike,
    drop_height: ArrayLike,
    rebound: ArrayLike,
    row: ArrayLike,
    source: ArrayLike,
    resolution: tuple[float, float] = HEIGHT_RESOLUTION,
) -> tuple[StuckAndBounced, ...]:
    """Clean drops at one height (within ``resolution``) of one indenter where some stuck and some bounced.

    Parameters
    ----------
    indenter, surface
        Labels of each drop; only ``surface == "clean"`` drops are looked at.
    drop_height, rebound
        h [m] (> 0) and h' [m] (≥ 0; 0 = stuck).
    row, source
        Data row and source file of each drop, for the message.
    resolution
        As for :func:`replicate_groups`.

    Returns
    -------
    tuple of StuckAndBounced
        One per such group, in indenter and height order (empty when none).
    """
    h = v.positive("drop_height", drop_height).ravel()
    n = h.size
    ind = _labels("indenter", indenter, n)
    clean = _labels("surface", surface, n) == "clean"
    y = _sized("rebound", v.non_negative("rebound", rebound), n)
    rows = np.ravel(np.asarray(row))
    if rows.size != n:
        raise DomainError("row", f"has {rows.size} values, expected {n} (one per drop)")
    src = _labels("source", source, n)
    idx = np.flatnonzero(clean)
    cl = _clusters(ind[idx], h[idx], _resolution(resolution))
    out = []
    by_cluster = np.argsort(
        cl, kind="stable"
    )  # each cluster's rows, ascending, without a pass over all rows per cluster
    for members in np.split(idx[by_cluster], np.flatnonzero(np.diff(cl[by_cluster])) + 1) if idx.size else ():
        stuck = members[y[members] == 0]
        bounced = members[y[members] > 0]
        if stuck.size and bounced.size:
            out.append(
                StuckAndBounced(
                    indenter=str(ind[members[0]]),
                    drop_height=float(h[members].mean()),
                    stuck=tuple((str(src[i]), int(rows[i])) for i in stuck),
                    bounced=tuple((str(src[i]), int(rows[i])) for i in bounced),
                )
            )
    return tuple(out)


# ------------------------------------------------------------------------------ boundary LR test


def chibar_pvalue(lr: ArrayLike, df: int) -> float | FloatArray:
    """p-value of a likelihood-ratio statistic whose tested parameter lies on its boundary under the null.

    When one of the df tested parameters sits on the boundary of its space under the null (h_c → 0,
    ⟨k·w⟩ ≥ 0) and the other df − 1 are interior, the LR statistic is asymptotically the χ̄² mixture
    ``0.5·χ²(df − 1) + 0.5·χ²(df)`` (Self & Liang 1987, case 5; χ²(0) is a point mass at 0), not
    χ²(df): the plain χ² p-value is up to twice too large.

    Assumptions and limits: every parameter must be identified under the null, the nuisance parameters
    interior, the boundary one-dimensional and the model regular.  Testing h_c = 0 with n free breaks
    the first: at h_c = 0 the clean model is α0·h whatever n, so n is not identified under the null
    (Davies' problem, Davies 1977, 1987) and the mixture is anti-conservative.  Then hold n fixed (df = 1,
    the mixture applies) or calibrate the LR by a parametric bootstrap: simulate campaigns from the
    null fit with its error model, refit both models, and take p as the fraction of simulated LR ≥ the
    observed one.

    Parameters
    ----------
    lr
        LR statistic 2·(ln L_alt − ln L_null) [1], ≥ 0 (values down to −1e-6 are taken as 0, the
        optimiser's rounding).
    df
        Number of parameters tested (integer ≥ 1), one of them on the boundary.

    Returns
    -------
    float or numpy.ndarray
        The p-value(s) in [0, 1].
    """
    from scipy.special import chdtrc

    x = v.finite("lr", lr)
    if np.any(x < -1e-6):
        raise DomainError("lr", f"must be >= 0 (the constrained fit cannot beat the free one), got {x.min():g}")
    k = _count("df", df, 1)
    x = np.maximum(x, 0.0)
    low = np.where(x > 0, 0.0, 1.0) if k == 1 else chdtrc(k - 1, x)
    return v.scalar_or_array(np.clip(0.5 * low + 0.5 * chdtrc(k, x), 0.0, 1.0))


# ----------------------------------------------------------------------------------- Student t


def student_t_weights(normalized_residuals: ArrayLike, nu: float = DEFAULT_NU) -> FloatArray:
    """IRLS weights of a Student-t likelihood with ν dof: w = (ν + 1)/(ν + r²) [1].

    For residuals r = e/σ normalised by the error model, iterating a weighted least-squares fit with
    weights w/σ² converges to the maximum of the t likelihood (scale σ, ν fixed); a row at r = 0 gets
    (ν + 1)/ν, a 6σ row with ν = 4 gets 0.125.

    Parameters
    ----------
    normalized_residuals
        r = (h' − model)/σ [1].
    nu
        Degrees of freedom ν > 0 (default 4; ν → ∞ gives the Gaussian's weight 1).
    """
    r = v.finite("normalized_residuals", normalized_residuals)
    nu_ = float(v.positive("nu", nu))
    return (nu_ + 1.0) / (nu_ + r * r)


@dataclass(frozen=True)
class StudentTNu:
    """ML estimate of the Student-t dof ν with its scale.

    Attributes
    ----------
    nu
        ν̂ [1].
    scale
        ML scale of the residuals at ν̂ [1] (1 when the error model's σ is the t's scale).
    at_bound
        ``"lower"`` or ``"upper"`` when ν̂ is at a bound of ``bounds`` (upper: the data look Gaussian),
        else ``None``.
    loglik
        Maximum log-likelihood.
    n
        Residuals used.
    """

    nu: float
    scale: float
    at_bound: str | None
    loglik: float
    n: int


def student_t_nu(normalized_residuals: ArrayLike, bounds: tuple[float, float] = (1.0, 100.0)) -> StudentTNu:
    """Maximum-likelihood ν (and scale) of a Student-t model of normalised residuals.

    The scale is estimated too (by the EM fixed point s² = mean(w r²), w = (ν + 1)/(ν + r²/s²)),
    because residuals normalised by a σ fitted under a Gaussian are not on the t's scale.  ln ν is
    searched on a grid over ``bounds`` and refined.  Needs ≥ 10 residuals: the tail cannot be
    estimated from fewer.
    """
    from scipy.optimize import minimize_scalar
    from scipy.special import gammaln

    r = v.finite("normalized_residuals", normalized_residuals).ravel()
    if r.size < 10:
        raise DomainError("normalized_residuals", f"needs at least 10 residuals to estimate nu, got {r.size}")
    lo, hi = (float(b) for b in v.positive("bounds", bounds))
    if not lo < hi:
        raise DomainError("bounds", f"must be (low, high) with low < high, got {bounds!r}")
    r2 = r * r
    if not np.any(r2 > 0):
        raise DomainError("normalized_residuals", "are all 0: no scale to estimate")

    def loglik(nu: float) -> tuple[float, float]:
        s2 = float(np.mean(r2))
        for _ in range(200):
            w = (nu + 1.0) / (nu + r2 / s2)
            new = float(np.mean(w * r2))
            if abs(new - s2) <= 1e-12 * s2:
                s2 = new
                break
            s2 = new
        ll = r.size * (gammaln((nu + 1) / 2) - gammaln(nu / 2) - 0.5 * math.log(nu * math.pi * s2))
        ll -= (nu + 1) / 2 * float(np.sum(np.log1p(r2 / (nu * s2))))
        return float(ll), math.sqrt(s2)

    grid = np.linspace(math.log(lo), math.log(hi), 25)
    vals = np.array([loglik(math.exp(t))[0] for t in grid])
    k = int(np.argmax(vals))
    t_best, ll_best = float(grid[k]), float(vals[k])
    a, b = float(grid[max(k - 1, 0)]), float(grid[min(k + 1, grid.size - 1)])
    res = minimize_scalar(lambda t: -loglik(math.exp(t))[0], bounds=(a, b), method="bounded")
    if -res.fun > ll_best:
        t_best, ll_best = float(res.x), float(-res.fun)
    nu = math.exp(t_best)
    at = "lower" if nu <= lo * 1.01 else "upper" if nu >= hi / 1.01 else None
    return StudentTNu(nu=nu, scale=loglik(nu)[1], at_bound=at, loglik=ll_best, n=int(r.size))


@dataclass(frozen=True)
class Outliers:
    """Outlier flags of normalised residuals.

    Attributes
    ----------
    residuals
        The normalised residuals r tested [1].
    flags
        Bool per row: |r| > ``threshold``.
    threshold
        |r| above which a row is flagged [1].
    row_level
        Two-sided per-row level of the threshold under the t(ν) model, P_t(|T| > threshold).
    p_row
        Two-sided tail probability of each row's |r| under the t(ν) model.
    level
        Probability that a correct-model campaign of this size gets ≥ 1 flag (family-wise).
    nu
        The t model's ν.
    """

    residuals: FloatArray
    flags: NDArray[np.bool_]
    threshold: float
    row_level: float
    p_row: FloatArray
    level: float
    nu: float

    @property
    def rows(self) -> IntArray:
        """Indices of the flagged rows."""
        return np.flatnonzero(self.flags)

    def diagnostic(self, row: ArrayLike | None = None, source: ArrayLike | None = None) -> Diagnostic | None:
        """One ``outlier`` warning naming the flagged rows (file and row when given), or ``None``."""
        idx = self.rows
        if idx.size == 0:
            return None
        rows = np.ravel(np.asarray(row)) if row is not None else idx + 1
        src = _labels("source", source, self.flags.size) if source is not None else np.full(self.flags.size, "")
        shown = "; ".join(
            (f"{src[i]} " if src[i] else "")
            + f"row {rows[i]} (r = {self.residuals[i]:+.1f}, p_t = {self.p_row[i]:.1g})"
            for i in idx[:10]
        )
        return Diagnostic(
            "outlier",
            f"{idx.size} rebound(s) beyond {self.threshold:.2f}σ of the model "
            f"({shown}{' ...' if idx.size > 10 else ''}): "
            f"a correct-model campaign of {self.flags.size} rows exceeds this with probability {self.level:.0%}; "
            "check these readings (the Student-t fit down-weights them)",
        )


def outliers(
    normalized_residuals: ArrayLike,
    nu: float = DEFAULT_NU,
    level: float = OUTLIER_LEVEL,
) -> Outliers:
    """Flag rows whose |r| is beyond what a correct-model campaign of this size produces.

    The threshold is the two-sided quantile of the t(ν) model at the per-row level chosen so that a
    campaign of N rows from the correct (Gaussian) error model gets at least one flag with probability
    ``level`` (1 %): the Šidák per-row level α = 1 − (1 − level)^(1/N) of |r| ~ |N(0, 1)|, i.e.
    threshold = Φ⁻¹(1 − α/2): 3.7 for N = 50, 4.1 for N = 250 (the bundled sample's size), 4.6 for
    N = 2500.  Calibrating on the campaign's own N, rather than one "typical" size, keeps the rate at
    ``level`` for any campaign (measured: 0.7 %, 1.0 %, 0.9 % of 4000 Gaussian campaigns of those sizes).
    The t model then gives each row's tail probability for the message and, through
    :func:`student_t_weights`, its weight.  A genuinely heavy-tailed scatter is flagged far more often
    than ``level`` (t(4) residuals: 97 % of campaigns of 252 rows): the rate holds for the Gaussian
    error model only.

    Parameters
    ----------
    normalized_residuals
        r = (h' − model)/σ [1], ideally from the Student-t (IRLS) fit so an outlier does not mask itself.
    nu
        ν of the t model, > 0.
    level
        Family-wise false-flag probability per campaign, 0 < level < 1.
    """
    from scipy.special import ndtri, stdtr

    r = v.finite("normalized_residuals", normalized_residuals).ravel()
    nu_ = float(v.positive("nu", nu))
    lev = float(v.positive("level", level))
    if lev >= 1:
        raise DomainError("level", f"must satisfy 0 < level < 1, got {level!r}")
    n = max(r.size, 1)
    alpha = -math.expm1(math.log1p(-lev) / n)
    thr = float(-ndtri(alpha / 2.0))
    return Outliers(
        residuals=r,
        flags=np.abs(r) > thr,
        threshold=thr,
        row_level=float(2.0 * stdtr(nu_, -thr)),
        p_row=2.0 * stdtr(nu_, -np.abs(r)),
        level=lev,
        nu=nu_,
    )


#: Disagreement, in combined standard deviations, above which two estimates conflict.
CONFLICT_SIGMAS = 3.0


def alpha0_conflict(procedure: ProcedureResult, joint: JointFit | None) -> Diagnostic | None:
    """Return the joint fit's α0 against the talc runs' α0, more than 3σ apart.

    The combined σ is the root-sum-square of the two stderr: the joint fit also sees the talc
    drops, so the two are positively correlated and this σ is conservative (fewer false alarms).
    """
    a_t = procedure.alpha0
    if joint is None or not joint.success or a_t.value is None or not a_t.stderr:
        return None
    a_j, se_j = joint.value("alpha0"), joint.stderr("alpha0")
    if a_j is None or se_j is None or "alpha0" not in joint.fitted:
        return None
    spread = math.hypot(a_t.stderr, se_j)
    gap = (a_j - a_t.value) / spread
    if abs(gap) <= CONFLICT_SIGMAS:
        return None
    return Diagnostic(
        "alpha0_conflict",
        f"the joint fit's alpha0 = {a_j:.4g} ± {se_j:.2g} is {abs(gap):.1f}σ from the talc runs' "
        f"{a_t.value:.4g} ± {a_t.stderr:.2g}: the clean bounces and the talc runs do not follow one "
        "closed-form model (another rubber, or a loss the model lacks)",
    )
