"""The batched Levenberg-Marquardt solver of the joint fit, and its Gauss-Newton covariance.

:func:`solve` minimises ``Σ w r²`` of a :class:`~reboundfit.fitting.likelihood.Problem` for a batch
of starting points at once (the multi-start, the bootstrap's resamples, the profile's inner fits),
from the compact normal equations of :mod:`reboundfit.fitting.likelihood`, never the dense
Jacobian.  :func:`covariance` is ``(JᵀJ)⁻¹`` at one point.

The free-h_c variant's Gauss-Newton matrix is an arrowhead (:class:`~reboundfit.fitting.likelihood.ArrowMatrix`)
and stays one: a step costs ``O(B·M)`` in the number of indenters M, not ``O(B·M³)`` (issue 20:
3,000 indenters x 5 drops went from 350 s to the table in ``benchmarks/indenter_scaling.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reboundfit.fitting.likelihood import ArrowMatrix, Problem, weighted_ss


@dataclass
class SolveResult:
    """Outcome of :func:`solve` for a batch.

    Attributes
    ----------
    theta
        Final parameters ``(B, P)``.
    objective
        ``Σ w r²`` at ``theta`` ``(B,)``.
    converged
        Per row ``(B,)``.
    iterations
        Iterations used (the batch maximum).
    gradient
        ``Jᵀ W r`` at ``theta`` ``(B, P)``: half the gradient of the objective (None when nothing varied).
    """

    theta: np.ndarray
    objective: np.ndarray
    converged: np.ndarray
    iterations: int
    gradient: np.ndarray | None = None


@dataclass
class _State:
    """The per-row state of :func:`solve`, updated in place by :func:`_accept`."""

    theta: np.ndarray
    grad: np.ndarray
    gn: np.ndarray | ArrowMatrix
    obj: np.ndarray
    nonfinite: np.ndarray
    lam: np.ndarray
    converged: np.ndarray
    done: np.ndarray


def _damped_step(
    hess: np.ndarray | ArrowMatrix, g: np.ndarray, free: np.ndarray, bad: np.ndarray, lam: np.ndarray, eye: np.ndarray
) -> tuple[np.ndarray, np.ndarray | ArrowMatrix]:
    """Return the Levenberg-Marquardt step of the active rows, and their Gauss-Newton matrix masked to ``free``.

    The damping is ``λ·max(diag, floor)``; fixed or bound parameters get a unit diagonal and no step, and a
    row that is not finite (``bad``) a zero step.
    """
    gfin = np.where(np.isfinite(g), g, 0.0)
    if isinstance(hess, ArrowMatrix):
        hess = hess.masked(free)
        diag = hess.diagonal()
        floor = 1e-12 * np.maximum(diag.max(axis=1, keepdims=True), 1e-300)
        dscale = np.maximum(diag, floor)
        a = hess.plus_diagonal(lam[:, None] * dscale + ~free).finite_or_zero()
        step = -a.plus_diagonal(np.broadcast_to(bad[:, None], free.shape).astype(float)).solve(gfin)
    else:
        hess = hess * free[:, :, None] * free[:, None, :]
        diag = np.einsum("bpp->bp", hess)
        floor = 1e-12 * np.maximum(diag.max(axis=1, keepdims=True), 1e-300)
        dscale = np.maximum(diag, floor)
        a = hess + (lam[:, None] * dscale)[:, :, None] * eye[None]
        a = a + (~free)[:, :, None] * eye[None]
        a = np.where(np.isfinite(a), a, 0.0) + bad[:, None, None] * eye[None]
        try:
            step = -np.linalg.solve(a, gfin[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            step = -np.einsum("bpq,bq->bp", np.linalg.pinv(a), g)
    return np.where(free, step, 0.0), hess


def _accept(
    st: _State,
    act: np.ndarray,
    th: np.ndarray,
    g: np.ndarray,
    trial: np.ndarray,
    obj_new: np.ndarray,
    g_new: np.ndarray,
    h_new: np.ndarray | ArrowMatrix,
    ftol: float,
    xtol: float,
) -> None:
    """Keep the trial points that lower the objective, adapt λ, and mark the rows that converged or stalled."""
    better = obj_new <= st.obj[act]
    gain = st.obj[act] - obj_new
    small_step = np.all(np.abs(trial - th) <= xtol * (np.abs(th) + xtol), axis=1)
    # Converged when the step changes the objective by less than ftol either way: at the minimum a
    # trial is as often a hair worse (rounding), and raising λ until the step vanishes would waste evaluations.
    conv = (np.isfinite(obj_new) & (np.abs(gain) <= ftol * (1.0 + obj_new))) | small_step
    acc = act[better]
    st.theta[acc] = trial[better]
    st.grad[acc] = g_new[better]
    st.gn[acc] = h_new[better]
    st.obj[acc] = obj_new[better]
    st.nonfinite[acc] = ~np.isfinite(obj_new[better])  # a finite objective had finite residuals and derivatives
    st.lam[act] = np.where(better, np.maximum(st.lam[act] / 3.0, 1e-12), st.lam[act] * 4.0)
    stalled = st.lam[act] > 1e12
    st.converged[act[conv]] = True
    # A stall at the bounds with a zero projected gradient is a converged constrained optimum.
    gnorm = np.max(np.abs(g), axis=1)
    st.converged[act[stalled & (gnorm <= 1e-8 * (1.0 + st.obj[act]))]] = True
    st.done[act[conv | stalled]] = True


def solve(
    problem: Problem,
    theta0: np.ndarray,
    vary: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    weights: np.ndarray | None = None,
    *,
    max_iter: int = 200,
    ftol: float = 1e-11,
    xtol: float = 1e-10,
    stop_on_prediction: bool = False,
) -> SolveResult:
    """Batched Levenberg-Marquardt with box bounds (projected steps, active set at the bounds).

    Each row of ``theta0`` is an independent problem ``min Σ_i w_i r_i(θ)²`` (the
    bootstrap passes resampling counts as ``weights``, one row per resample;
    the profile likelihood passes ``vary`` with the profiled parameter fixed).

    Parameters
    ----------
    problem, theta0
        The residuals, and the starting points ``(B, P)`` (clipped into the bounds).
    vary, lower, upper
        Which parameters vary, and their bounds, each ``(P,)``.
    weights
        Per-observation weights ``(B, n_obs)`` or ``None``.
    max_iter
        Iteration cap; rows not converged by then are flagged.
    ftol, xtol
        Relative reduction of the objective and relative step below which a row has converged.
    stop_on_prediction
        Also stop a row, without evaluating its step, when the step's predicted reduction of the objective
        (from the Gauss-Newton model) is below ``ftol``: the objective is then known to within that, though
        θ is one small step short of the minimum (``≲ sqrt(ftol·S)`` stderr).  For inner fits whose value
        alone matters (the profile likelihood); it saves the confirming evaluation.
    """
    theta = np.clip(np.atleast_2d(np.asarray(theta0, dtype=float)).copy(), lower, upper)
    bsz, npar = theta.shape
    vary = np.asarray(vary, dtype=bool)
    wres_all = problem._res_weights(weights, bsz)
    r, cj = problem.evaluate_compact(theta)
    obj = weighted_ss(r, wres_all)
    obj = np.where(np.isfinite(obj), obj, np.inf)
    lam = np.full(bsz, 1e-3)
    done = np.zeros(bsz, dtype=bool)
    converged = np.zeros(bsz, dtype=bool)
    if not vary.any() or r.shape[1] == 0:
        return SolveResult(theta, obj, np.isfinite(obj), 0)
    # The gradient and Gauss-Newton matrix of each row are kept, not its residuals and Jacobian.
    assert cj is not None  # derivatives were asked for
    grad, gn = cj.normal_equations(r, wres_all, structured=True)
    eye = np.eye(npar)
    # A row whose state is not finite everywhere is "bad" (a masked column would carry its NaN).
    nonfinite = ~(np.all(np.isfinite(r), axis=1) & _finite_normal(grad, gn))
    del r, cj
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        th = theta[act]
        g = grad[act]
        hess: np.ndarray | ArrowMatrix = gn[act]
        w = None if wres_all is None else wres_all[act]
        at_lo = (th <= lower) & (g > 0)
        at_hi = (th >= upper) & (g < 0)
        free = vary[None, :] & ~at_lo & ~at_hi
        bad = ~_finite_normal(g, hess) | nonfinite[act]
        # Columns of fixed parameters were not masked when summed: ``free`` (a subset of ``vary``) zeroes them.
        g = np.where(free, g, 0.0)
        step, hess = _damped_step(hess, g, free, bad, lam[act], eye)
        trial = np.clip(th + step, lower, upper)
        if stop_on_prediction:
            d = trial - th
            quad = hess.quadratic(d) if isinstance(hess, ArrowMatrix) else np.einsum("bp,bpq,bq->b", d, hess, d)
            pred = -(2.0 * np.einsum("bp,bp->b", g, d) + quad)
            # Only a near-Gauss-Newton step (λ ≤ 1) predicts the reduction left; a heavily damped one does not.
            quiet = ~bad & (lam[act] <= 1.0) & np.isfinite(pred) & (pred <= ftol * (1.0 + obj[act]))
            if quiet.any():
                converged[act[quiet]] = done[act[quiet]] = True
                keep = ~quiet
                if not keep.any():
                    break
                act, th, g, trial = act[keep], th[keep], g[keep], trial[keep]
                w = None if w is None else w[keep]
        r_new, cj_new = problem.evaluate_compact(trial)
        obj_new = weighted_ss(r_new, w)
        assert cj_new is not None
        g_new, h_new = cj_new.normal_equations(r_new, w, structured=True)
        obj_new = np.where(np.isfinite(obj_new) & _finite_normal(g_new, h_new), obj_new, np.inf)
        del r_new, cj_new
        state = _State(theta, grad, gn, obj, nonfinite, lam, converged, done)
        _accept(state, act, th, g, trial, obj_new, g_new, h_new, ftol, xtol)
    return SolveResult(theta, obj, converged & np.isfinite(obj), it, grad)


def _finite_normal(g: np.ndarray, hess: np.ndarray | ArrowMatrix) -> np.ndarray:
    """Rows ``(B,)`` whose gradient and Gauss-Newton matrix are finite."""
    if isinstance(hess, ArrowMatrix):
        return np.all(np.isfinite(g), axis=1) & hess.finite_rows()
    return np.all(np.isfinite(g), axis=1) & np.all(np.isfinite(hess), axis=(1, 2))


def covariance(problem: Problem, theta: np.ndarray, vary: np.ndarray) -> tuple[np.ndarray | None, str | None]:
    """Gauss-Newton covariance ``(JᵀJ)⁻¹`` of the varied parameters at ``theta`` (one row).

    The residuals are normalised by their σ, so no χ² rescaling is applied.

    Returns
    -------
    cov, problem
        ``cov`` is ``(k, k)`` over the varied parameters, or ``None`` with a
        message when the Jacobian is rank deficient or not finite.
    """
    vary = np.asarray(vary, dtype=bool)
    if not vary.any():
        return None, "no varied parameter"
    r, cj = problem.evaluate_compact(np.atleast_2d(theta))
    assert cj is not None
    h = cj.normal_equations(r)[1][0][np.ix_(vary, vary)]
    if not np.all(np.isfinite(h)):
        return None, "the Jacobian is not finite"
    scale = np.sqrt(np.diag(h))
    if np.any(scale == 0):
        return None, "the data do not constrain every parameter (a zero column in the Jacobian)"
    hn = h / np.outer(scale, scale)
    cond = np.linalg.cond(hn)
    if not np.isfinite(cond) or cond > 1e12:
        return None, f"the Jacobian is singular (condition number {cond:.2g})"
    cov = np.linalg.inv(hn) / np.outer(scale, scale)
    if not np.all(np.isfinite(cov)) or np.any(np.diag(cov) <= 0):
        return None, "the covariance matrix is not positive definite"
    return cov, None


def covariance_diagonal(problem: Problem, theta: np.ndarray, vary: np.ndarray) -> tuple[np.ndarray | None, str | None]:
    """Return the variances (diagonal of :func:`covariance`) of the varied parameters at ``theta`` (one row).

    The free-h_c variant's matrix is an arrowhead: its inverse's diagonal, positive definiteness and
    condition number follow from the 2x2 Schur complement and a rank-2 reduced problem in ``O(M)``
    (the rest of the spectrum of the normalised matrix is exactly 1).  Other problems: ``diag(covariance)``.
    """
    vary = np.asarray(vary, dtype=bool)
    if problem.kind != "free":
        cov, note = covariance(problem, theta, vary)
        return (None, note) if cov is None else (np.diag(cov).copy(), None)
    if not vary.any():
        return None, "no varied parameter"
    r, cj = problem.evaluate_compact(np.atleast_2d(theta))
    assert cj is not None
    arrow = cj.normal_equations(r, structured=True)[1]
    vg, vl = vary[:2], vary[2:]
    gg, gl, ll = arrow.gg[0][np.ix_(vg, vg)], arrow.gl[0][np.ix_(vg, vl)], arrow.ll[0][vl]
    diag = np.concatenate([np.diag(gg), ll])
    if not (np.all(np.isfinite(gg)) and np.all(np.isfinite(gl)) and np.all(np.isfinite(ll))):
        return None, "the Jacobian is not finite"
    if np.any(diag == 0):
        return None, "the data do not constrain every parameter (a zero column in the Jacobian)"
    sg, sl = np.sqrt(np.diag(gg)), np.sqrt(ll)
    gn = gg / np.outer(sg, sg)
    cn = gl / np.outer(sg, sl)  # the normalised matrix is [[gn, cn], [cnᵀ, I]]
    k = len(sg)
    if k and cn.shape[1]:
        q, _ = np.linalg.qr(cn.T)  # (M, k): the local directions that couple to the globals
        cq = cn @ q
        small = np.block([[gn, cq], [cq.T, np.eye(q.shape[1])]])
        eig = np.concatenate([np.linalg.eigvalsh(small), [1.0]])
    elif k:
        eig = np.concatenate([np.linalg.eigvalsh(gn), [1.0] if len(sl) else []])
    else:
        eig = np.array([1.0])
    if eig.min() <= 0:
        return None, "the covariance matrix is not positive definite"
    cond = eig.max() / eig.min()
    if not np.isfinite(cond) or cond > 1e12:
        return None, f"the Jacobian is singular (condition number {cond:.2g})"
    schur = gn - cn @ cn.T if k else np.zeros((0, 0))
    sinv = np.linalg.inv(schur) if k else schur
    var_g = np.diag(sinv)
    var_l = 1.0 + np.einsum("pk,pq,qk->k", cn, sinv, cn) if k else np.ones(len(sl))
    var = np.concatenate([var_g / sg**2, var_l / sl**2])
    if not np.all(np.isfinite(var)) or np.any(var <= 0):
        return None, "the covariance matrix is not positive definite"
    return var, None
