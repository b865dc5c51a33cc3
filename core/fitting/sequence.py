"""The errors-in-variables fit of bounce sequences: each apex is the rebound of one impact and the drop of the next.

The model of one sequence (release height H_0 = y_0, known):

* true apexes ``H_{k+1} = f(H_k)·(1 + ε_k)``, ε_k ~ N(0, σ_b²): the bounce-to-bounce variability
  (relative), with f the clean rebound of Eq 22 (``α0 h (1 − (h_c/h)^(1−β))``, h_c from Eq 17 with
  α0, n, ⟨k·w⟩) or ``α0 h`` on talc (Eq 18);
* observed apexes ``y_k = H_k + η_k``: the reading error, σ_r [m] for read heights; for acoustic apexes
  ``η_k = (dH/dT)_k·τ_k`` with τ the error of the flight time, σ_T [s], consecutive flight times sharing
  an impact time (correlation −½).

Linearised about the observations (``f(H_k) ≈ f(y_k) − f'(y_k) η_k``), the transition residuals
``e_k = y_{k+1} − f(y_k) ≈ f(y_k) ε_k + η_{k+1} − f'(y_k) η_k`` of a sequence are jointly Gaussian with
covariance ``C = diag(σ_b² f(y_k)²) + J Σ_η Jᵀ``, J the bidiagonal matrix (1 at k+1, −f'(y_k) at k):
consecutive residuals are correlated through their shared apex, which is how its reading error enters
once, not twice.  ``−2 ln L = Σ_seq (eᵀC⁻¹e + ln det C)`` plus the sticking terms: an impact from apex y
that stuck says h_c > y, one that bounced h_c < y, each a probit ``Φ(±ln(y/h_c)/s)`` with
``s² = s_c² + (σ_r/y)²`` (s_c the censoring scale of :class:`~reboundfit.campaign.data.ErrorModel`).

σ_b and σ_r are separately identifiable only through that correlation (and the different height
dependence); either at its lower bound is reported as null with the reason.  The *naive* fit (``naive=True``)
takes each (h, h′) pair as independent with error in h′ only, ``C = diag(σ_b² f² + σ_r²)``: the fit of
the pairs as a drops file, shown beside for comparison.

Intervals are Wald intervals from the observed information (numerical Hessian of −ln L) in
(α0, n, ln⟨k·w⟩), with the Student-t quantile of (Gaussian residuals − free parameters) degrees of
freedom, since σ_b and σ_r are estimated from the same residuals; their coverage is measured by
``benchmarks/sequences.py`` (docs/inputs.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reboundfit.campaign.sequence import Sequences
from reboundfit.diagnostics import DomainError
from reboundfit.equations.contact import elastic_constant
from reboundfit.fitting.likelihood import indenter_coefficients
from reboundfit.params import PAPER
from reboundfit.units import STANDARD_GRAVITY

#: Names of the fitted vector, in order: α0 [1], n [1], ln⟨k·w⟩, ln σ_b, ln σ_r (σ_r [m] or σ_T [s]).
NAMES = ("alpha0", "n", "ln_kw", "ln_sigma_b", "ln_sigma_r")
_BOUNDS = ((0.02, 1.0), (0.02, 1.98), (math.log(1e-8), math.log(1e8)), (math.log(1e-5), 0.0), (math.log(1e-7), 0.0))
#: Censoring scale s_c of the sticking terms [1] (as the drops likelihood's default).
CENSOR_REL = 0.03


@dataclass(frozen=True)
class SequenceParameter:
    """One reported number: value, standard error and interval (``None`` and a ``note`` if not determined)."""

    name: str
    value: float | None
    stderr: float | None
    low: float | None
    high: float | None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (SI)."""
        return {"value": self.value, "stderr": self.stderr, "low": self.low, "high": self.high, "note": self.note}


@dataclass
class SequenceFit:
    """The result of :func:`fit_sequences`.

    Attributes
    ----------
    parameters
        ``alpha0`` [1], ``n`` [1], ``kw`` [J m^-(2+n) s^n], ``sigma_b`` [1], and ``sigma_r`` [m] (video)
        or ``sigma_t`` [s] (acoustic), each a :class:`SequenceParameter`.
    critical_heights
        h_c [m] per indenter from the fitted parameters (Eq 17).
    brackets
        Per indenter, (h_c above, h_c below) [m] from the sticking impacts (:meth:`Sequences.brackets`).
    """

    method: str
    parameters: dict[str, SequenceParameter]
    critical_heights: dict[str, float | None]
    brackets: dict[str, tuple[float | None, float | None]]
    n_sequences: int
    n_transitions: int
    n_stuck: int
    nll: float
    converged: bool
    level: float
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (SI)."""
        return {
            "method": self.method,
            "level": self.level,
            "parameters": {k: p.to_dict() for k, p in self.parameters.items()},
            "critical_heights_m": self.critical_heights,
            "brackets_m": {k: {"above": a, "below": b} for k, (a, b) in self.brackets.items()},
            "sequences": self.n_sequences,
            "transitions": self.n_transitions,
            "stuck": self.n_stuck,
            "converged": self.converged,
            "notes": list(self.notes),
        }


@dataclass
class _Data:
    """Sequences padded to one length M: transitions (S, M), their apexes and masks."""

    h: np.ndarray  # (S, M) apex k (drop)
    y: np.ndarray  # (S, M) apex k+1 (rebound), 0 if stuck
    gauss: np.ndarray  # (S, M) bool: a Gaussian transition (rebound > 0)
    valid: np.ndarray  # (S, M) bool: an impact (bounced or stuck)
    clean: np.ndarray  # (S,) bool
    ind: np.ndarray  # (S,) indenter code
    eta: np.ndarray  # (S, M+1, M+1) reading covariance per unit σ_r² (release row 0)
    p: np.ndarray
    q: np.ndarray
    names: list[str]
    acoustic: bool


def _data(seq: Sequences, young_modulus: float, poisson: float, g: float) -> _Data:
    names = sorted(seq.indenters)
    code = {nm: i for i, nm in enumerate(names)}
    m = max(len(a) - 1 for a in seq.apex)
    s = len(seq)
    h, y = np.ones((s, m)), np.ones((s, m))
    gauss, valid = np.zeros((s, m), bool), np.zeros((s, m), bool)
    eta = np.zeros((s, m + 1, m + 1))
    for i, a in enumerate(seq.apex):
        k = len(a) - 1
        h[i, :k], y[i, :k] = a[:-1], a[1:]
        valid[i, :k] = True
        gauss[i, :k] = a[1:] > 0
        if seq.dh_dt is None:
            eta[i, np.arange(1, k + 1), np.arange(1, k + 1)] = 1.0
        else:
            d = np.nan_to_num(seq.dh_dt[i])
            for j in range(1, k + 1):
                eta[i, j, j] = d[j] ** 2
                if j + 1 <= k:
                    eta[i, j, j + 1] = eta[i, j + 1, j] = -0.5 * d[j] * d[j + 1]
        # Padding: identity so the Cholesky stays defined; its residuals are 0.
        eta[i, np.arange(k + 1, m + 1), np.arange(k + 1, m + 1)] = 1.0
    radius = np.array([seq.indenters[nm].diameter / 2 for nm in names])
    mass = np.array([seq.indenters[nm].mass for nm in names])
    p, q = indenter_coefficients(radius, mass, float(elastic_constant(young_modulus, poisson)), g)
    return _Data(
        h, y, gauss, valid, seq.surface == "clean", np.array([code[x] for x in seq.indenter]), eta,
        np.asarray(p), np.asarray(q), names, seq.dh_dt is not None,
    )  # fmt: skip


def _log_hc(d: _Data, a0: float, n: float, lkw: float) -> np.ndarray:
    """Ln h_c per indenter, Eq 17 (``10/(6−3n)·ln(A/B)``)."""
    return 10.0 / (6.0 - 3.0 * n) * (d.p + d.q * n + lkw - (8.0 - n) / 10.0 * math.log(a0))


def _nll(theta: np.ndarray, d: _Data, naive: bool, fixed_r: float | None, censor: float) -> float:
    """−ln L of all sequences at θ = (α0, n, ln⟨k·w⟩, ln σ_b, ln σ_r) (see the module docstring)."""
    from scipy.special import log_ndtr

    a0, n, lkw, lsb, lsr = theta
    sb2 = math.exp(2 * lsb)
    sr2 = fixed_r**2 if fixed_r is not None else math.exp(2 * lsr)
    lhc = _log_hc(d, a0, n, lkw)[d.ind][:, None]  # (S, 1)
    one_b = 1.0 - (4.0 + 3.0 * n) / 10.0
    ratio = np.exp(np.minimum(one_b * (lhc - np.log(d.h)), 3.0))  # (h_c/h)^(1−β), capped as the drops fit
    clean = d.clean[:, None]
    f = np.where(clean, a0 * d.h * (1.0 - ratio), a0 * d.h)
    fp = np.where(clean, a0 * (1.0 - (1.0 - one_b) * ratio), a0)
    e = np.where(d.gauss, d.y - f, 0.0)
    s, m = e.shape
    jac = np.zeros((s, m, m + 1))
    idx = np.arange(m)
    jac[:, idx, idx + 1] = 1.0
    if not naive:
        jac[:, idx, idx] = -fp
    cov = sr2 * (jac @ d.eta @ jac.transpose(0, 2, 1))
    if naive:
        cov = cov * np.eye(m)
    cov = cov + np.eye(m) * (sb2 * f * f)[:, :, None]
    pad = ~d.gauss
    cov[:, idx, idx] = np.where(pad, 1.0, cov[:, idx, idx])
    cov = np.where(pad[:, :, None] | pad[:, None, :], np.eye(m), cov)
    try:
        chol = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return 1e300
    z = np.linalg.solve(chol, e[:, :, None])[:, :, 0]
    out = 0.5 * float(np.sum(z * z)) + float(np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2))))
    # Sticking and bouncing: probits in ln(h/h_c), clean impacts only.
    srel2 = (np.zeros_like(d.h) if d.acoustic else sr2 / d.h**2) * 1.0
    srel2[:, 0] = 0.0  # the release height is set, not read
    scale = np.sqrt(censor**2 + srel2)
    zc = (np.log(d.h) - lhc) / scale
    zc = np.where(d.gauss, zc, -zc)
    use = d.valid & clean
    return out - float(np.sum(log_ndtr(zc[use])))


def fit_sequences(
    seq: Sequences,
    *,
    young_modulus: float = PAPER.young_modulus,
    poisson: float = PAPER.poisson,
    naive: bool = False,
    timing_error: float | None = None,
    reading_error: float | None = None,
    level: float = 0.95,
    censor_rel: float = CENSOR_REL,
    g: float = STANDARD_GRAVITY,
) -> SequenceFit:
    """Fit α0, n, ⟨k·w⟩ and the two noise levels to bounce sequences (errors in variables).

    Parameters
    ----------
    seq
        The sequences (:func:`reboundfit.campaign.sequence.read_sequences`).
    young_modulus, poisson
        E [Pa] and ν [1] of the rubber (K of Eq 17).
    naive
        Fit the (h, h′) pairs as independent drops with error in h′ only (for comparison).
    timing_error
        σ_T of a flight time [s] (acoustic sequences), held; ``None``: estimated from the scatter.
    reading_error
        σ_r of a read apex [m] (video sequences), held; ``None``: estimated from the scatter.
    level
        Confidence level of the intervals.
    censor_rel
        Censoring scale s_c of the sticking terms [1].
    g
        Gravity [m s^-2].
    """
    from statistics import NormalDist

    from scipy.optimize import minimize

    d = _data(seq, young_modulus, poisson, g)
    fixed = timing_error if d.acoustic else reading_error
    notes: list[str] = []
    has_clean = bool(d.clean.any())
    start = _start(d, naive, fixed, censor_rel)

    def obj(x: np.ndarray) -> float:
        return _nll(x, d, naive, fixed, censor_rel)

    res = minimize(obj, start, method="L-BFGS-B", bounds=_BOUNDS, options={"ftol": 1e-12, "gtol": 1e-7})
    res = minimize(obj, res.x, method="L-BFGS-B", bounds=_BOUNDS, options={"ftol": 1e-13, "gtol": 1e-8})
    x = np.clip(res.x, [b[0] for b in _BOUNDS], [b[1] for b in _BOUNDS])
    free = [0, 1, 2, 3] + ([] if fixed is not None else [4])
    if not has_clean:
        free = [0, 3] + ([] if fixed is not None else [4])
        notes.append("no clean-surface sequence: n and ⟨k·w⟩ are not determined by talc bounces")
    at_bound = {i for i in free if abs(x[i] - _BOUNDS[i][0]) < 1e-3 or abs(x[i] - _BOUNDS[i][1]) < 1e-3}
    for i in sorted(at_bound & {3, 4}):
        what = "σ_b (bounce-to-bounce)" if i == 3 else "the reading error"
        notes.append(f"{what} is at its lower bound: the data do not separate it from the other noise")
    use = [i for i in free if i not in at_bound]
    cov = _covariance(obj, x, use)
    dof = int(d.gauss.sum()) - len(use)
    z = _t_quantile(0.5 + level / 2, dof) if dof > 0 else NormalDist().inv_cdf(0.5 + level / 2)
    params = _report(x, use, cov, z, fixed, d.acoustic, at_bound, notes, has_clean)
    lhc = _log_hc(d, x[0], x[1], x[2])
    hcs = {nm: (float(math.exp(lhc[i])) if has_clean else None) for i, nm in enumerate(d.names)}
    n_tr = int(d.gauss.sum())
    return SequenceFit(
        method="naive pairs" if naive else "errors in variables",
        parameters=params,
        critical_heights=hcs,
        brackets=seq.brackets(),
        n_sequences=len(seq),
        n_transitions=n_tr,
        n_stuck=int((d.valid & ~d.gauss).sum()),
        nll=float(res.fun),
        converged=cov is not None,
        level=level,
        notes=notes,
    )


def _t_quantile(p: float, dof: int) -> float:
    """Student-t quantile with ``dof`` degrees of freedom (the σ's are estimated from the same residuals)."""
    from scipy.special import stdtrit

    return float(stdtrit(dof, p))


def _start(d: _Data, naive: bool, fixed: float | None, censor: float) -> np.ndarray:
    """Return a start: α0 from the highest impacts' ratios, then the best (n, ln⟨k·w⟩) of a grid."""
    ratio = d.y[d.gauss] / d.h[d.gauss]
    top = d.h[d.gauss] >= np.quantile(d.h[d.gauss], 0.75)
    a0 = float(np.clip(np.median(ratio[top]) * 1.05, 0.05, 0.99))
    sr = math.log(fixed if fixed is not None else (1e-4 if d.acoustic else 1e-3))
    best, best_x = math.inf, None
    for n in (0.3, 0.6, 0.9, 1.2):
        for lkw in np.linspace(-8, 12, 21):
            x = np.array([a0, n, lkw, math.log(0.02), sr])
            v = _nll(x, d, naive, fixed, censor)
            if v < best:
                best, best_x = v, x
    if best_x is None:
        raise DomainError("sequences", "no start of the grid gives a finite likelihood")
    return best_x


def _covariance(obj, x: np.ndarray, use: list[int]) -> np.ndarray | None:
    """Inverse of the numerical Hessian of −ln L over the parameters ``use`` (None if not positive definite)."""
    k = len(use)
    hess = np.zeros((k, k))
    step = np.array([1e-4 * max(abs(x[i]), 0.1) for i in use])
    f0 = obj(x)

    def at(a: int, b: int, sa: float, sb: float) -> float:
        xx = x.copy()
        xx[use[a]] += sa * step[a]
        xx[use[b]] += sb * step[b]
        return obj(xx)

    for a in range(k):
        for b in range(a, k):
            if a == b:
                val = (at(a, a, 1, 0) - 2 * f0 + at(a, a, -1, 0)) / step[a] ** 2
            else:
                val = (at(a, b, 1, 1) - at(a, b, 1, -1) - at(a, b, -1, 1) + at(a, b, -1, -1)) / (4 * step[a] * step[b])
            hess[a, b] = hess[b, a] = val
    try:
        cov = np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(cov)) or np.any(np.diag(cov) <= 0):
        return None
    return cov


def _report(x, use, cov, z, fixed, acoustic, at_bound, notes, has_clean) -> dict[str, SequenceParameter]:
    """Return the reported parameters: Wald intervals (ln scale for ⟨k·w⟩ and the σ's), null where not determined."""
    out: dict[str, SequenceParameter] = {}
    rname = "sigma_t" if acoustic else "sigma_r"
    labels = [("alpha0", 0, False), ("n", 1, False), ("kw", 2, True), ("sigma_b", 3, True), (rname, 4, True)]
    for name, i, log in labels:
        if i == 4 and fixed is not None:
            out[name] = SequenceParameter(name, float(fixed), None, None, None, "held (given)")
            continue
        if i in (1, 2) and not has_clean:
            out[name] = SequenceParameter(name, None, None, None, None, "not determined: no clean-surface sequence")
            continue
        if i in at_bound:
            out[name] = SequenceParameter(name, None, None, None, None, "at a bound: not determined by these data")
            continue
        if cov is None or i not in use:
            out[name] = SequenceParameter(name, None, None, None, None, "no covariance: the fit is not determined")
            continue
        se = float(math.sqrt(cov[use.index(i), use.index(i)]))
        v = float(x[i])
        if log and z * se > 20.0:  # the likelihood is flat over decades: no number to give
            out[name] = SequenceParameter(name, None, None, None, None, "not determined: the likelihood is flat")
            continue
        if log:
            out[name] = SequenceParameter(
                name, math.exp(v), math.exp(v) * se, math.exp(v - z * se), math.exp(v + z * se)
            )
        else:
            out[name] = SequenceParameter(name, v, se, v - z * se, v + z * se)
    return out
