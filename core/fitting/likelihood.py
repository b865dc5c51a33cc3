"""Negative log-likelihood of a whole campaign under the closed-form model, vectorised.

The joint fit (:mod:`reboundfit.fitting.joint`) stacks one residual block per kind of
observation.  Each residual ``r`` is normalised so that the sum of squares is
``−2 ln L`` up to a constant, hence ordinary least squares minimises the right
negative log-likelihood:

========  ==========================================  ==========================================
block     observation                                  residual
========  ==========================================  ==========================================
talc      rebound h' on a talc-dusted surface          ``(h' − α0 h)/σ(h')``
clean     rebound h' > 0 on the clean surface          ``(h' − h'_model(h; h_c))/σ(h')``, Eq 22
bounce    the same drop bounced, so h > h_c            ``sqrt(−2 ln Φ(ln(h/h_c)/s))``
stuck     the ball stuck (h' = 0), so h ≤ h_c          ``sqrt(−2 ln Φ(ln(h_c/h)/s))``
critical  a measured critical height h_c,meas          ``(ln h_c,meas − ln h_c)/σ_c``
========  ==========================================  ==========================================

with ``σ(h') = sqrt(σ_abs² + (σ_rel h')²)`` evaluated at the *observed* h' (fixed
weights, so the fit is a plain weighted least squares and every refit of the
bootstrap sees the same weights), Φ the standard normal CDF and ``s`` the
censoring scale: the stuck/bounce outcome is modelled as ``h`` against an
effective critical height ``h_c·exp(s·ε)``, ε ~ N(0, 1), i.e. a probit in
``ln(h/h_c)``.  ``sqrt(−2 ln Φ(z))`` is smooth, tends to 0 for z → +∞ (a drop far
from the threshold carries no information) and to ``|z|`` for z → −∞ (a drop on
the wrong side is penalised like a Gaussian residual of z standard deviations).

The clean-bounce model ``h' = α0 h (1 − (h_c/h)^(1−β))`` is continued
analytically below h_c, where it is negative: a bounce that the current
parameters say should have stuck is penalised smoothly (never a NaN nor a flat
zero).  The continuation is made linear in ``u = (1−β) ln(h_c/h)`` beyond
``u = 3`` (h < h_c/1000) so that it cannot overflow.

Everything is vectorised over a *batch* of parameter vectors (shape ``(B, P)``)
with analytic Jacobians, so that the bootstrap refits and the profile likelihood
are cheap; :func:`reboundfit.fitting.solver.solve` is a small batched Levenberg-Marquardt solver with
box bounds.

Two parametrisations share the residuals:

* ``"shared"`` — ``θ = (α0, n, ln⟨k·w⟩)``; every indenter's ln h_c follows from
  Eq 17 (``ln h_c = 10/(6−3n) · ln(A/B)``, linear in ln⟨k·w⟩);
* ``"free"`` — ``θ = (α0, n, ln h_c,1, …, ln h_c,M)``; one free critical height per
  indenter (the variant that checks whether one ⟨k·w⟩ describes every indenter).

The measurement-error model of a campaign: the σ of every kind of observation (SI).

The Jacobian of the joint fit's residuals in compact form, and its normal equations.

Every residual of :class:`reboundfit.fitting.likelihood.Problem` depends on θ through its
indenter's ln h_c, α0 and n only.  Its row of the Jacobian is therefore
``a·∂ln h_c/∂θ + b·e_n + c·e_α0``: three numbers a row, and one ``(M, P)`` matrix of ln h_c
gradients.  The batched solver needs only ``Jᵀ W r`` and ``Jᵀ W J``; from the factors they cost a few
passes over the rows, where the dense ``(B, N, P)`` Jacobian costs ``N·P²`` operations and as many
bytes as the campaign has observations times 8P.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal, overload

import numpy as np

from reboundfit import validate as v
from reboundfit.campaign.data import Campaign, ErrorModel, name_codes
from reboundfit.diagnostics import DomainError
from reboundfit.equations.heights import critical_exponent
from reboundfit.units import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY

#: Bounds of an estimated σ_abs [m] and σ_rel [1] (a σ at its lower bound is negligible, not missing).
SIGMA_ABS_BOUNDS = (1e-6, 1.0)
SIGMA_REL_BOUNDS = (1e-4, 1.0)
#: Relative σ of a measured h_c assumed when the data hold no repeats to estimate it.
DEFAULT_CRITICAL_REL = 0.03


@dataclass(frozen=True)
class ErrorSettings:
    """What the caller says about the error model.

    Attributes
    ----------
    kind
        ``"estimate"`` (σ_abs and σ_rel by maximum likelihood with the physics) or ``"fixed"``.
    sigma_abs, sigma_rel
        Values held [m], [1]; ``None`` = estimated (``"estimate"``) or the default (``"fixed"``).
    """

    kind: str = "estimate"
    sigma_abs: float | None = None
    sigma_rel: float | None = None
    abs_bounds: tuple[float, float] = SIGMA_ABS_BOUNDS
    rel_bounds: tuple[float, float] = SIGMA_REL_BOUNDS

    def __post_init__(self) -> None:
        if self.kind not in ("estimate", "fixed"):
            raise DomainError("error_model", f"must be 'estimate' or 'fixed', got {self.kind!r}")
        if self.sigma_abs is not None:
            object.__setattr__(self, "sigma_abs", float(v.positive("sigma_abs", self.sigma_abs)))
        if self.sigma_rel is not None:
            object.__setattr__(self, "sigma_rel", float(v.positive("sigma_rel", self.sigma_rel)))

    @property
    def estimating(self) -> bool:
        """Whether any σ of the rebounds is estimated."""
        return self.kind == "estimate" and (self.sigma_abs is None or self.sigma_rel is None)

    def initial(self) -> ErrorModel:
        """Return the error model to start from (held values, else the defaults)."""
        d = ErrorModel()
        return ErrorModel(
            rebound_abs=d.rebound_abs if self.sigma_abs is None else self.sigma_abs,
            rebound_rel=d.rebound_rel if self.sigma_rel is None else self.sigma_rel,
        )


def critical_rel_from_repeats(indenter, critical_height) -> tuple[float, int]:
    """Pooled relative σ of measured critical heights from repeats (σ of ln h_c) and its degrees of freedom.

    Only indenters with ≥ 2 measured h_c contribute; ``(DEFAULT_CRITICAL_REL, 0)`` when none does.
    """
    ind = np.asarray(indenter, dtype=object)
    lh = np.log(np.asarray(critical_height, dtype=float))
    ss, dof = 0.0, 0
    for nm in sorted(set(ind.tolist())):
        x = lh[ind == nm]
        if x.size >= 2:
            ss += float(np.sum((x - x.mean()) ** 2))
            dof += x.size - 1
    if dof == 0 or ss <= 0:
        return DEFAULT_CRITICAL_REL, 0
    return max(math.sqrt(ss / dof), 1e-3), dof


def ml_sigma(
    resid: np.ndarray,
    model: np.ndarray,
    log_start: tuple[float, float],
    hold: tuple[bool, bool],
    dof_factor: float = 1.0,
    bounds: tuple[tuple[float, float], tuple[float, float]] = (SIGMA_ABS_BOUNDS, SIGMA_REL_BOUNDS),
    known: np.ndarray | float | None = None,
) -> tuple[float, float]:
    """Maximum-likelihood ln σ_abs, ln σ_rel of residuals ``resid`` [m] at model heights ``model`` [m].

    Minimises ``Σ e²/σ² + c ln σ²`` with ``σ² = σ_abs² + (σ_rel·h')² + sd²``; ``c = dof_factor`` = (N − p)/N
    makes the estimate of a constant σ the unbiased ``Σe²/(N − p)`` (a REML-like correction for the p
    physics parameters fitted to the same residuals).  Held components stay at their start.  ``known``:
    each residual's known reading variance sd² [m²] (the ``rebound_height_sd`` column; None: 0), fixed.
    """
    e2 = np.asarray(resid, dtype=float) ** 2
    m2 = np.asarray(model, dtype=float) ** 2
    k2 = 0.0 if known is None else np.asarray(known, dtype=float)
    c = float(dof_factor)
    lo = np.log([bounds[0][0], bounds[1][0]])
    hi = np.log([bounds[0][1], bounds[1][1]])
    free = ~np.asarray(hold, dtype=bool)
    x = np.where(free, np.clip(np.asarray(log_start, dtype=float), lo, hi), np.asarray(log_start, dtype=float))

    neg_e2, two_e2 = -e2, 2 * e2
    buf = np.empty((7, e2.size))  # every pass writes into these: no 8 MB array made per pass at 10^6 rows
    r, s, ss, g1, g2, t, u = buf

    def objective(x: np.ndarray) -> float:
        # σ² = a + r + k² and f = Σ e²/σ² + c ln σ², left in ``r`` and ``s`` for derivatives() at this x.
        a = math.exp(2 * x[0])
        np.multiply(math.exp(2 * x[1]), m2, out=r)
        np.add(a, r, out=s)
        np.add(s, k2, out=s)
        np.divide(e2, s, out=t)
        np.log(s, out=u)
        np.multiply(c, u, out=u)
        return float(np.sum(np.add(t, u, out=t)))

    def derivatives(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # At the x of the last objective(): g1 = −e²/s² + c/s, g2 = 2e²/s³ − c/s², grad = Σ g1·2·(a, r),
        # h_uu = Σ g2·4·a·a + g1·4·a, h_vv likewise, h_uv = Σ g2·4·a·r, each as written, in that order.
        a = math.exp(2 * x[0])
        np.multiply(s, s, out=ss)
        np.divide(neg_e2, ss, out=g1)
        np.add(g1, np.divide(c, s, out=t), out=g1)
        np.divide(two_e2, np.power(s, 3, out=g2), out=g2)
        np.subtract(g2, np.divide(c, ss, out=t), out=g2)
        grad_u = np.sum(np.multiply(np.multiply(g1, 2, out=t), a, out=t))
        grad = np.array([grad_u, np.sum(np.multiply(np.multiply(g1, 2, out=t), r, out=t))])
        np.multiply(g2, 4, out=u)  # g2·4, kept in u
        np.multiply(np.multiply(u, a, out=t), a, out=t)
        h_uu = np.sum(np.add(t, np.multiply(np.multiply(g1, 4, out=ss), a, out=ss), out=t))
        np.multiply(np.multiply(u, r, out=t), r, out=t)
        h_vv = np.sum(np.add(t, np.multiply(np.multiply(g1, 4, out=ss), r, out=ss), out=t))
        h_uv = np.sum(np.multiply(np.multiply(u, a, out=t), r, out=t))
        return grad, np.array([[h_uu, h_uv], [h_uv, h_vv]])

    # A damped Newton step in (ln σ_abs, ln σ_rel), projected on the bounds: two parameters, analytic
    # derivatives, a few iterations (this runs once per round of every fit).  The derivatives are
    # computed only at an accepted point that the loop goes on from.
    f = objective(x)
    grad, hess = derivatives(x)
    lam = 1e-3
    for _ in range(100):
        act = free & ~((x <= lo) & (grad > 0)) & ~((x >= hi) & (grad < 0))
        if not act.any():
            break
        h = hess * np.outer(act, act) + np.diag(np.where(act, lam * (1.0 + np.abs(np.diag(hess))), 1.0))
        step = -np.linalg.solve(h, np.where(act, grad, 0.0))
        xn = np.where(free, np.clip(x + step, lo, hi), x)
        fn = objective(xn)
        if np.isfinite(fn) and fn <= f:
            small = np.max(np.abs(xn - x)) < 1e-9
            x, f = xn, fn
            lam = max(lam / 10.0, 1e-12)
            if small:
                break
            grad, hess = derivatives(x)
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    return float(x[0]), float(x[1])


@dataclass
class JacobianBlock:
    """Rows ``rows`` of a Jacobian: row i is ``a_i·D[k_i] + b_i·e_n + c_i·e_α0`` (see :class:`CompactJacobian`).

    ``a``, ``b``, ``c`` are ``(B, n)`` arrays or ``None`` (zero); ``ind`` holds k_i, the indenter of
    each row (needed with ``a``).
    """

    rows: slice
    ind: np.ndarray | None = None
    a: np.ndarray | None = None
    b: np.ndarray | None = None
    c: np.ndarray | None = None
    #: (indenters, first row of each) when each indenter's rows are consecutive: sums over slices.
    segments: tuple[np.ndarray, np.ndarray] | None = None
    #: Factor of e_m (θ's fourth component, the exponent m of α0(v) = α0 (v/v_ref)^m), or None.
    e: np.ndarray | None = None


@dataclass
class CompactJacobian:
    """The Jacobian of :meth:`Problem.evaluate_compact`, without the ``(B, N, P)`` array.

    ``d`` is ``∂ln h_c/∂θ`` per indenter ``(B, M, P)``; each block gives its rows' factors.  Its
    normal equations (:meth:`normal_equations`) cost a few passes over ``(B, N)`` arrays, where
    ``JᵀJ`` of the dense Jacobian costs ``N·P²`` and ``(B, N, P)`` of memory.
    """

    d: np.ndarray | None
    blocks: list[JacobianBlock]
    n_rows: int
    #: The order in which the per-indenter sums are added up (None: as numbered).
    order: np.ndarray | None = None
    #: With ``d`` None (the free-h_c parametrisation): ``∂ln h_c,k/∂θ = e_(2+k)``, for a batch of this size.
    free_batch: int = 0

    def dense_d(self) -> np.ndarray:
        """``∂ln h_c/∂θ`` ``(B, M, P)`` as an array (the free parametrisation's one-hot rows expanded)."""
        if self.d is not None:
            return self.d
        m = self.n_indenters
        d = np.zeros((self.free_batch, m, 2 + m))
        d[:, np.arange(m), 2 + np.arange(m)] = 1.0
        return d

    @property
    def n_indenters(self) -> int:
        """M, the number of indenters (columns of ln h_c)."""
        if self.d is not None:
            return self.d.shape[1]
        return self._m

    _m: int = 0

    def dense(self) -> np.ndarray:
        """Return the Jacobian ``(B, N, P)``."""
        d_all = self.dense_d()
        bsz, _, npar = d_all.shape
        jac = np.zeros((bsz, self.n_rows, npar))
        with np.errstate(all="ignore"):
            for blk in self.blocks:
                jb = jac[:, blk.rows, :]
                if blk.a is not None:
                    np.multiply(blk.a[:, :, None], np.take(d_all, _rows(blk.ind), axis=1), out=jb)
                if blk.b is not None:
                    jb[:, :, 1] += blk.b
                if blk.c is not None:
                    jb[:, :, 0] += blk.c
                if blk.e is not None:
                    jb[:, :, 3] += blk.e
        return jac

    @overload
    def normal_equations(
        self, r: np.ndarray, w: np.ndarray | None = None, *, structured: Literal[False] = False
    ) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def normal_equations(
        self, r: np.ndarray, w: np.ndarray | None = None, *, structured: Literal[True]
    ) -> tuple[np.ndarray, ArrowMatrix]: ...

    def normal_equations(
        self, r: np.ndarray, w: np.ndarray | None = None, *, structured: bool = False
    ) -> tuple[np.ndarray, np.ndarray | ArrowMatrix]:
        """Return the gradient ``Jᵀ W r`` ``(B, P)`` and Gauss-Newton matrix ``Jᵀ W J`` ``(B, P, P)``.

        ``w`` are per-residual weights ``(B, N)`` (None: 1).  Sums over the rows of each indenter are
        taken first (over slices where its rows are consecutive, else ``bincount``), then multiplied by ``D``,
        the indenters added in ``order``.

        In the free-h_c parametrisation (``d`` None) ``JᵀWJ`` is an arrowhead: a 2x2 block of (α0, n),
        their coupling to each ln h_c, and a diagonal.  With ``structured`` it is returned as an
        :class:`ArrowMatrix` (``O(B·M)`` memory and time, where the dense matrix costs ``B·M²``);
        without, expanded.
        """
        if self.d is None:
            return self._normal_equations_free(r, w, structured)
        d = self.d
        bsz, m, npar = d.shape
        g = np.zeros((bsz, npar))
        hess = np.zeros((bsz, npar, npar))
        sums = {key: np.zeros((bsz, m)) for key in ("ar", "aa", "ab", "ac")}
        with np.errstate(all="ignore"):
            for blk in self.blocks:
                rr = r[:, blk.rows]
                ww = None if w is None else w[:, blk.rows]
                if blk.a is not None:
                    wa = blk.a if ww is None else ww * blk.a
                    for key, other in (("ar", rr), ("aa", blk.a), ("ab", blk.b), ("ac", blk.c)):
                        if other is not None:
                            sums[key] += _per_indenter(wa * other, _rows(blk.ind), m, blk.segments)
                _add_global_terms(blk, rr, ww, g, hess)
            if any(blk.e is not None for blk in self.blocks):
                _add_m_column(self.blocks, r, w, g, hess, sums, m)
            if self.order is not None:
                d = d[:, self.order]
                sums = {key: v[:, self.order] for key, v in sums.items()}
            g += np.einsum("bk,bkp->bp", sums["ar"], d)
            hess += np.einsum("bk,bkp,bkq->bpq", sums["aa"], d, d)
            for col, key in ((1, "ab"), (0, "ac"), (3, "ae")):
                if key not in sums:
                    continue
                t = np.einsum("bk,bkp->bp", sums[key], d)
                hess[:, :, col] += t
                hess[:, col, :] += t
        return g, hess

    def _normal_equations_free(
        self, r: np.ndarray, w: np.ndarray | None, structured: bool
    ) -> tuple[np.ndarray, np.ndarray | ArrowMatrix]:
        bsz, m = r.shape[0], self.n_indenters
        g = np.zeros((bsz, 2 + m))
        gg = np.zeros((bsz, 2, 2))
        gl = np.zeros((bsz, 2, m))
        ll = np.zeros((bsz, m))
        with np.errstate(all="ignore"):
            for blk in self.blocks:
                rr = r[:, blk.rows]
                ww = None if w is None else w[:, blk.rows]
                if blk.a is not None:
                    wa = blk.a if ww is None else ww * blk.a
                    g[:, 2:] += _per_indenter(wa * rr, _rows(blk.ind), m, blk.segments)
                    ll += _per_indenter(wa * blk.a, _rows(blk.ind), m, blk.segments)
                    for col, other in ((1, blk.b), (0, blk.c)):
                        if other is not None:
                            gl[:, col, :] += _per_indenter(wa * other, _rows(blk.ind), m, blk.segments)
                _add_global_terms(blk, rr, ww, g, gg)
        arrow = ArrowMatrix(gg, gl, ll)
        return g, (arrow if structured else arrow.dense())


@dataclass
class ArrowMatrix:
    """A batch of symmetric arrowhead matrices ``[[G, C], [Cᵀ, diag(L)]]``: ``G`` ``(B, 2, 2)``, ``C`` ``(B, 2, M)``.

    The Gauss-Newton matrix of the free-h_c variant (α0 and n couple to every ln h_c, the ln h_c to
    nothing else).  Everything the solver does with it (masking, damping, solving, quadratic forms)
    costs ``O(B·M)``; a linear solve eliminates the diagonal block (Schur complement, 2x2).
    """

    gg: np.ndarray
    gl: np.ndarray
    ll: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        """As the dense ``(B, P, P)``."""
        p = 2 + self.ll.shape[1]
        return (self.ll.shape[0], p, p)

    def __getitem__(self, rows) -> ArrowMatrix:
        return ArrowMatrix(self.gg[rows], self.gl[rows], self.ll[rows])

    def __setitem__(self, rows, other: ArrowMatrix) -> None:
        self.gg[rows], self.gl[rows], self.ll[rows] = other.gg, other.gl, other.ll

    def dense(self) -> np.ndarray:
        """Return the ``(B, P, P)`` array."""
        bsz, p, _ = self.shape
        out = np.zeros((bsz, p, p))
        out[:, :2, :2] = self.gg
        out[:, :2, 2:] = self.gl
        out[:, 2:, :2] = np.swapaxes(self.gl, 1, 2)
        idx = 2 + np.arange(p - 2)
        out[:, idx, idx] = self.ll
        return out

    def diagonal(self) -> np.ndarray:
        """Return the diagonal ``(B, P)``."""
        return np.concatenate([np.einsum("bpp->bp", self.gg), self.ll], axis=1)

    def masked(self, keep: np.ndarray) -> ArrowMatrix:
        """Rows and columns where ``keep`` ``(B, P)`` is False set to zero."""
        kg, kl = keep[:, :2], keep[:, 2:]
        return ArrowMatrix(
            self.gg * kg[:, :, None] * kg[:, None, :], self.gl * kg[:, :, None] * kl[:, None, :], self.ll * kl
        )

    def plus_diagonal(self, v: np.ndarray) -> ArrowMatrix:
        """Return the matrix plus ``diag(v)``, ``v`` ``(B, P)``."""
        gg = self.gg.copy()
        gg[:, 0, 0] += v[:, 0]
        gg[:, 1, 1] += v[:, 1]
        return ArrowMatrix(gg, self.gl, self.ll + v[:, 2:])

    def finite_or_zero(self) -> ArrowMatrix:
        """Non-finite entries set to 0."""
        return ArrowMatrix(*(np.where(np.isfinite(x), x, 0.0) for x in (self.gg, self.gl, self.ll)))

    def finite_rows(self) -> np.ndarray:
        """Rows ``(B,)`` whose every entry is finite."""
        return (
            np.all(np.isfinite(self.gg), axis=(1, 2))
            & np.all(np.isfinite(self.gl), axis=(1, 2))
            & np.all(np.isfinite(self.ll), axis=1)
        )

    def quadratic(self, x: np.ndarray) -> np.ndarray:
        """``xᵀ A x`` per row ``(B,)``."""
        xg, xl = x[:, :2], x[:, 2:]
        return (
            np.einsum("bp,bpq,bq->b", xg, self.gg, xg)
            + 2.0 * np.einsum("bp,bpk,bk->b", xg, self.gl, xl)
            + np.einsum("bk,bk,bk->b", xl, self.ll, xl)
        )

    def solve(self, y: np.ndarray) -> np.ndarray:
        """``A⁻¹ y`` per row, ``y`` ``(B, P)``, by eliminating the diagonal block.

        A zero diagonal entry (an ln h_c nothing constrains) gets a zero component, as the minimum-norm
        solution of the dense system would when its gradient is zero too.
        """
        yg, yl = y[:, :2], y[:, 2:]
        inv = np.where(self.ll > 0, 1.0 / np.where(self.ll > 0, self.ll, 1.0), 0.0)
        cw = self.gl * inv[:, None, :]
        schur = self.gg - np.einsum("bpk,bqk->bpq", cw, self.gl)
        rhs = yg - np.einsum("bpk,bk->bp", cw, yl)
        try:
            xg = np.linalg.solve(schur, rhs[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            xg = np.einsum("bpq,bq->bp", np.linalg.pinv(schur), rhs)
        xl = (yl - np.einsum("bpk,bp->bk", self.gl, xg)) * inv
        return np.concatenate([xg, xl], axis=1)


def _add_m_column(
    blocks: list[JacobianBlock],
    r: np.ndarray,
    w: np.ndarray | None,
    g: np.ndarray,
    hess: np.ndarray,
    sums: dict[str, np.ndarray],
    m: int,
) -> None:
    """Return the terms of the normal equations that the e_m factors add (θ_3 = m of the power-law α0(v)).

    Kept apart from the α0, n, ln h_c terms, so that a fit without m sums exactly as before.
    """
    sums["ae"] = np.zeros_like(sums["ar"])
    for blk in blocks:
        if blk.e is None:
            continue
        rr = r[:, blk.rows]
        ww = None if w is None else w[:, blk.rows]
        we = blk.e if ww is None else ww * blk.e
        g[:, 3] += _row_dot(we, rr)
        hess[:, 3, 3] += _row_dot(we, blk.e)
        for col, x in ((1, blk.b), (0, blk.c)):
            if x is not None:
                cross = _row_dot(we, x)
                hess[:, 3, col] += cross
                hess[:, col, 3] += cross
        if blk.a is not None:
            sums["ae"] += _per_indenter(we * blk.a, _rows(blk.ind), m, blk.segments)


def _row_dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Σ_i x[b, i] y[b, i]`` per row ``(B,)``, without the product array."""
    return np.einsum("bn,bn->b", x, y)


def _add_global_terms(blk: JacobianBlock, rr: np.ndarray, ww: np.ndarray | None, g: np.ndarray, h: np.ndarray) -> None:
    """Add one block's terms of the global columns, n (``b``, column 1) and α0 (``c``, column 0), in place.

    ``g`` is the gradient ``(B, P)``; ``h`` the Gauss-Newton matrix, whose [0:2, 0:2] corner they fill.
    """
    for col, x in ((1, blk.b), (0, blk.c)):
        if x is not None:
            wx = x if ww is None else ww * x
            g[:, col] += _row_dot(wx, rr)
            h[:, col, col] += _row_dot(wx, x)
            if col == 1 and blk.c is not None:
                cross = _row_dot(wx, blk.c)
                h[:, 0, 1] += cross
                h[:, 1, 0] += cross


def _rows(ind: np.ndarray | None) -> np.ndarray:
    """Return a block's indenter index, which every block with an ``a`` factor has."""
    if ind is None:
        raise AssertionError("a block with an indenter factor has an indenter index")
    return ind


def _per_indenter(
    x: np.ndarray, ind: np.ndarray, m: int, segments: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Sum of ``x`` ``(B, n)`` over the rows of each indenter ``ind`` ``(n,)``: ``(B, m)``.

    With ``segments`` (each indenter's rows consecutive) a sum over slices, quicker than ``bincount``.
    """
    if segments is not None:
        out = np.zeros((x.shape[0], m))
        out[:, segments[0]] = np.add.reduceat(x, segments[1], axis=1)
        return out
    if x.shape[0] == 1:
        return np.bincount(ind, weights=x[0], minlength=m)[None, :]
    flat = (ind[None, :] + m * np.arange(x.shape[0])[:, None]).ravel()
    return np.bincount(flat, weights=x.ravel(), minlength=m * x.shape[0]).reshape(x.shape[0], m)


#: Linear continuation of exp(u) beyond this u (see the module docstring).
_U_MAX = 3.0
#: z beyond which a censoring residual is taken as 0: there sqrt(−2 ln Φ(z)) < 4·10⁻¹², its square
#: below 1.6·10⁻²³ (seven orders of magnitude under one ulp of a χ² of 1) and dr/dz below
#: 2·10⁻¹¹; scipy's ``log_ndtr`` (~50-90 ns a value) is then not worth calling.
_Z_FAR = 10.0
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def indenter_coefficients(radius, mass, elastic_constant, g=STANDARD_GRAVITY, hertz_constant=HERTZ_CONSTANT_PAPER):
    """Coefficients p, q of ``ln(A/B) = p + q n + ln⟨k·w⟩ − (8−n)/10 ln α0`` (Eq 17).

    ``ln h_c = 10/(6−3n) · ln(A/B)``.  Rearranged from :func:`reboundfit.equations.heights.log_a_coefficient`
    and :func:`reboundfit.equations.heights.log_b_coefficient`, so that the n-dependence is explicit
    (and differentiable): ``p`` collects the terms free of n, ``q`` the factors of n.

    Returns
    -------
    p, q
        Arrays [1] of the shape of the broadcast inputs.
    """
    r = v.positive("radius", radius)
    m = v.positive("mass", mass)
    k = v.positive("elastic_constant", elastic_constant)
    c = v.positive("hertz_constant", hertz_constant)
    ln25 = math.log(2.5)
    lmg = np.log(m * g)
    lk = np.log(k)
    lr = np.log(r)
    c1 = math.log(2.0 / float(c)) + 0.2 * math.log(225.0 / 256.0)
    p = 0.4 * ln25 + 0.8 * lr + math.log(math.pi) - 0.6 * lmg - 0.4 * lk
    q = c1 - 0.2 * ln25 + 0.6 * lr + 0.5 * math.log(2.0 * g) - 0.2 * lmg + 0.2 * lk
    return p, q


@dataclass
class Problem:
    """The observations of a campaign, arranged for vectorised residuals.

    Built by :func:`build_problem`.  Observation order: talc drops, clean
    bounces, stuck drops, measured critical heights.  Residual order: talc,
    clean (height), bounce (censoring), stuck (censoring), critical.

    Attributes
    ----------
    kind
        ``"shared"`` or ``"free"``.
    names
        Indenter names, one per column of ln h_c.
    p, q
        Eq 17 coefficients per indenter (see :func:`indenter_coefficients`).
    """

    kind: str
    names: list[str]
    p: np.ndarray
    q: np.ndarray
    talc_h: np.ndarray
    talc_y: np.ndarray
    talc_sig: np.ndarray
    talc_ind: np.ndarray
    bounce_h: np.ndarray
    bounce_y: np.ndarray
    bounce_sig: np.ndarray
    bounce_ind: np.ndarray
    stuck_h: np.ndarray
    stuck_ind: np.ndarray
    crit_lnhc: np.ndarray
    crit_ind: np.ndarray
    crit_sig: float
    censor_scale: float
    #: For each observation: (block, index into the campaign's drops or critical heights).
    obs_block: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    obs_src: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    #: α0 rate dependent, α0(v) = α0·(v/v_ref)^m with θ = (α0, n, ln⟨k·w⟩, m) (``"shared"`` only).
    power: bool = False
    #: ½ ln(2g) − ln v_ref [ln(m^-1/2)]: ln(v/v_ref) = ½ ln h + this, for v = sqrt(2 g h).
    speed_offset: float = 0.0
    #: Known reading variance sd² [m²] of each talc rebound and clean bounce (the ``rebound_height_sd``
    #: column; 0 where none), added to the error model's σ² wherever it is formed.
    talc_known: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bounce_known: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_params(self) -> int:
        """Length of θ."""
        return 3 + int(self.power) if self.kind == "shared" else 2 + len(self.names)

    @property
    def n_obs(self) -> int:
        """Number of observations (each drop once, each measured h_c once)."""
        return len(self.talc_h) + len(self.bounce_h) + len(self.stuck_h) + len(self.crit_lnhc)

    @property
    def n_gaussian(self) -> int:
        """Number of Gaussian residuals (talc, clean heights, critical heights)."""
        return len(self.talc_h) + len(self.bounce_h) + len(self.crit_lnhc)

    def rebound_known(self) -> np.ndarray | float:
        """Known reading variance sd² [m²] of every rebound height, talc then clean (0 where none is known).

        The scalar 0.0 when the campaign has no ``rebound_height_sd`` column, so that every σ² formed with
        it is, bit for bit, the σ² without it.
        """
        if not len(self.talc_known) and not len(self.bounce_known):
            return 0.0
        return np.concatenate([self.talc_known, self.bounce_known])

    def residual_obs(self) -> np.ndarray:
        """Observation index of each residual (a bounce has two residuals)."""
        nt, nb, ns, nc = len(self.talc_h), len(self.bounce_h), len(self.stuck_h), len(self.crit_lnhc)
        ob = np.arange(nt, nt + nb)
        return np.concatenate([np.arange(nt), ob, ob, np.arange(nt + nb, nt + nb + ns + nc)])

    def residual_blocks(self) -> np.ndarray:
        """Block label of each residual."""
        nt, nb, ns, nc = len(self.talc_h), len(self.bounce_h), len(self.stuck_h), len(self.crit_lnhc)
        return np.array(
            ["talc"] * nt + ["clean"] * nb + ["bounce"] * nb + ["stuck"] * ns + ["critical"] * nc, dtype=object
        )

    # ------------------------------------------------------------------ model
    def log_critical_heights(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ln h_c per indenter and its gradient: shapes ``(B, M)`` and ``(B, M, P)``."""
        b = theta.shape[0]
        m = len(self.names)
        if self.kind == "free":
            lhc = theta[:, 2:].copy()
            d = np.zeros((b, m, theta.shape[1]))  # (B, M, 2 + M): the solver uses evaluate_compact's one-hot form
            d[:, np.arange(m), 2 + np.arange(m)] = 1.0
            return lhc, d
        a0 = theta[:, 0:1]
        n = theta[:, 1:2]
        lkw = theta[:, 2:3]
        la0 = np.log(a0)
        e = 10.0 / (6.0 - 3.0 * n)
        if self.power:
            return self._log_critical_heights_power(theta, e)
        dd = self.p[None, :] + self.q[None, :] * n + lkw - (8.0 - n) / 10.0 * la0
        lhc = e * dd
        d = np.empty((b, m, 3))
        d[:, :, 0] = -e * (8.0 - n) / (10.0 * a0)
        d[:, :, 1] = 0.3 * e * e * dd + e * (self.q[None, :] + la0 / 10.0)
        d[:, :, 2] = e
        return lhc, d

    def _log_critical_heights_power(self, theta: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ln h_c of Eq 17 at α0(v_c), v_c = sqrt(2 g h_c), with α0(v) = α0 (v/v_ref)^m, and its gradient.

        Eq 17 is ``ln h_c = e·(D − k ln α0(v_c))`` with e = 10/(6−3n), k = (8−n)/10, D = p + q n + ln⟨k·w⟩,
        and ``ln α0(v_c) = ln α0 + m (½ ln h_c + L)`` (L = ½ ln 2g − ln v_ref).  The fixed point is linear in
        ln h_c: ``ln h_c = e (D − k ln α0 − k m L) / (1 + e k m / 2)``; it exists for 1 + e k m/2 > 0
        (m > −0.86 at n = 0.55; the fit bounds m to [−0.8, 1]).  At m = 0 it is Eq 17.
        """
        b = theta.shape[0]
        m_ = len(self.names)
        a0, n, lkw, mm = theta[:, 0:1], theta[:, 1:2], theta[:, 2:3], theta[:, 3:4]
        la0 = np.log(a0)
        k = (8.0 - n) / 10.0
        big_l = self.speed_offset
        num = self.p[None, :] + self.q[None, :] * n + lkw - k * la0 - k * mm * big_l
        den = 1.0 + e * k * mm / 2.0
        lhc = e * num / den
        d = np.empty((b, m_, 4))
        d[:, :, 0] = -e * k / (a0 * den)
        # d/dn: de/dn = 0.3 e², dk/dn = −0.1, dnum/dn = q + 0.1 ln α0 + 0.1 m L, dden/dn = (m/2)(0.3 e² k − 0.1 e)
        dnum = self.q[None, :] + 0.1 * la0 + 0.1 * mm * big_l
        dden = mm / 2.0 * (0.3 * e * e * k - 0.1 * e)
        d[:, :, 1] = (0.3 * e * e * num + e * dnum) / den - lhc * dden / den
        d[:, :, 2] = e / den
        d[:, :, 3] = -e * k * big_l / den - lhc * (e * k / 2.0) / den
        return lhc, d

    def alpha0_at(self, theta: np.ndarray, log_h: np.ndarray) -> np.ndarray:
        """α0(v) = α0 (v/v_ref)^m at drop heights exp(log_h) ``(B, n)`` (α0 itself without the power law)."""
        a0 = theta[:, 0:1]
        if not self.power:
            return np.broadcast_to(a0, (theta.shape[0], np.shape(log_h)[-1]))
        return a0 * np.exp(theta[:, 3:4] * (0.5 * np.asarray(log_h)[None, :] + self.speed_offset))

    def log_kw_implied(self, i: int, log_hc: float, alpha0: float, n: float) -> float:
        """ln⟨k·w⟩ that gives indenter ``i`` the critical height ``exp(log_hc)`` at (α0, n): Eq 17 inverted."""
        return log_hc / critical_exponent(n) - (self.p[i] + self.q[i] * n - (8.0 - n) / 10.0 * math.log(alpha0))

    def evaluate(
        self, theta: np.ndarray, jacobian: bool = True, *, unscaled: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Residuals ``(B, N)`` and their Jacobian ``(B, N, P)`` at a batch of θ.

        With ``unscaled`` (residuals only), the talc and clean blocks hold h' − model [m], not yet
        divided by σ(h'): a caller varying σ at fixed θ divides them itself (bit for bit the same).
        The dense Jacobian is expanded from :meth:`evaluate_compact`'s factors (the solver never forms it).
        """
        r, cj = self.evaluate_compact(theta, derivatives=jacobian and not unscaled, unscaled=unscaled)
        return r, None if cj is None else cj.dense()

    def evaluate_compact(
        self, theta: np.ndarray, derivatives: bool = True, *, unscaled: bool = False, rebounds_only: bool = False
    ) -> tuple[np.ndarray, CompactJacobian | None]:
        """Residuals ``(B, N)`` and their Jacobian as per-row factors (:class:`CompactJacobian`).

        Every residual depends on θ through its indenter's ln h_c, α0 and n only, so its row of the
        Jacobian is ``a·∂ln h_c/∂θ + b·e_n + c·e_α0``: three numbers a row instead of P.

        Evaluated under ``np.errstate(all="ignore")``: a non-finite value marks
        a trial step as rejected by :func:`~reboundfit.fitting.solver.solve`, it never reaches a report.
        Each block is written into one preallocated array (no concatenation: at
        10^5-10^6 observations every copy costs milliseconds).  ``rebounds_only`` (without derivatives):
        only the talc and clean rebound residuals, ``(B, n_talc + n_bounce)``, the censoring and
        critical-height terms not computed (the same numbers as the full vector's first columns).
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        derivatives = derivatives and not rebounds_only
        nt, nb, ns, nc = len(self.talc_h), len(self.bounce_h), len(self.stuck_h), len(self.crit_lnhc)
        r = np.empty((theta.shape[0], nt + 2 * nb + ns + nc))
        sig_t, sig_b = (1.0, 1.0) if unscaled else (self.talc_sig, self.bounce_sig)
        blocks: list[JacobianBlock] = []
        with np.errstate(all="ignore"):
            if self.kind == "free":  # ∂ln h_c,k/∂θ = e_(2+k): kept implicit (CompactJacobian.free_batch)
                lhc, dlhc = theta[:, 2:].copy(), None
            else:
                lhc, dlhc = self.log_critical_heights(theta)
            a0 = theta[:, 0:1]
            n = theta[:, 1:2]
            # talc: h' = α0 h (α0(v) h with the power law: α0(v) = α0 s, s = (v/v_ref)^m)
            if nt and self.power:
                sv = np.exp(theta[:, 3:4] * self._log_speed_talc)
                np.divide(self.talc_y - a0 * sv * self.talc_h, sig_t, out=r[:, :nt])
                if derivatives:
                    ct = -sv * self.talc_h / sig_t
                    blocks.append(JacobianBlock(slice(0, nt), c=ct, e=ct * a0 * self._log_speed_talc))
            elif nt:
                np.divide(self.talc_y - a0 * self.talc_h, sig_t, out=r[:, :nt])
                if derivatives:
                    blocks.append(JacobianBlock(slice(0, nt), c=np.broadcast_to(-self.talc_h / sig_t, (len(a0), nt))))
            # clean bounces: Eq 22, analytically continued below h_c
            if nb:
                h = self.bounce_h
                x = lhc[:, self.bounce_ind] - self._log_bounce_h
                c = (6.0 - 3.0 * n) / 10.0
                u = c * x
                if np.any(u > _U_MAX):
                    eu = np.exp(np.minimum(u, _U_MAX))
                    one_m = 1.0 - eu * (1.0 + np.maximum(u - _U_MAX, 0.0))
                else:  # the usual case, bit for bit the same
                    eu = np.exp(u)
                    one_m = 1.0 - eu
                sv = np.exp(theta[:, 3:4] * self._log_speed_bounce) if self.power else None
                a0h = a0 * h if sv is None else a0 * sv * h
                np.divide(self.bounce_y - a0h * one_m, sig_b, out=r[:, nt : nt + nb])
                if derivatives:
                    # d(residual) = a0 h e^u du/σ − h (1 − e^u) dα0/σ, du = c dln h_c − 0.3 x dn.
                    t = a0h * eu / sig_b
                    ab = (t * c, -0.3 * x * t, -h * one_m / sig_b if sv is None else -sv * h * one_m / sig_b)
                    em = None if sv is None else -a0h * one_m / sig_b * self._log_speed_bounce
                    blocks.append(JacobianBlock(slice(nt, nt + nb), self.bounce_ind, *ab, self._bounce_segments, em))
                if rebounds_only:
                    return r[:, : nt + nb], None
                # bounce censoring: h > h_c; ln(h/h_c) = −x exactly
                _, f = self.censoring(-x, -1.0, derivatives, out=r[:, nt + nb : nt + 2 * nb])
                if derivatives:
                    rows = slice(nt + nb, nt + 2 * nb)
                    blocks.append(JacobianBlock(rows, self.bounce_ind, f, segments=self._bounce_segments))
            if rebounds_only:
                return r[:, :nt], None
            if ns:
                o = nt + 2 * nb
                x = lhc[:, self.stuck_ind] - self._log_stuck_h[None, :]
                _, f = self.censoring(x, 1.0, derivatives, out=r[:, o : o + ns])
                if derivatives:
                    blocks.append(JacobianBlock(slice(o, o + ns), self.stuck_ind, f, segments=self._stuck_segments))
            if nc:
                o = nt + 2 * nb + ns
                np.divide(self.crit_lnhc - lhc[:, self.crit_ind], self.crit_sig, out=r[:, o:])
                if derivatives:
                    a = np.full((len(a0), nc), -1.0 / self.crit_sig)
                    blocks.append(JacobianBlock(slice(o, o + nc), self.crit_ind, a))
        if not derivatives:
            return r, None
        cj = CompactJacobian(dlhc, blocks, r.shape[1], self._name_order)
        if dlhc is None:
            cj.free_batch, cj._m = theta.shape[0], len(self.names)
        return r, cj

    @cached_property
    def _log_bounce_h(self) -> np.ndarray:
        return np.log(self.bounce_h)

    @cached_property
    def _log_speed_talc(self) -> np.ndarray:
        return 0.5 * np.log(self.talc_h) + self.speed_offset  # ln(v/v_ref)

    @cached_property
    def _log_speed_bounce(self) -> np.ndarray:
        return 0.5 * self._log_bounce_h + self.speed_offset

    @cached_property
    def _log_stuck_h(self) -> np.ndarray:
        return np.log(self.stuck_h)

    @cached_property
    def _name_order(self) -> np.ndarray:
        # Sums over indenters in the order of their names: the same numbers whatever the numbering.
        return np.argsort(np.array(self.names, dtype=object), kind="stable")

    @cached_property
    def _bounce_segments(self) -> tuple[np.ndarray, np.ndarray] | None:
        return _segments(self.bounce_ind)

    @cached_property
    def _stuck_segments(self) -> tuple[np.ndarray, np.ndarray] | None:
        return _segments(self.stuck_ind)

    def censoring(
        self, x: np.ndarray, sign: float, derivatives: bool = False, out: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Censoring residuals sqrt(−2 ln Φ(x/s)) ``(B, n)`` and their derivatives with respect to ln h_c.

        ``x`` is ln(h/h_c) (a bounce) or ln(h_c/h) (a stuck drop), and ``sign`` (−1 or +1) its
        derivative with respect to ln h_c; ``out`` receives the residuals.

        ``log_ndtr`` and the logarithms of the derivative are evaluated only where z = x/s is below
        :data:`_Z_FAR`; beyond it the residual and its derivative are 0 (r and dr/dz are below 4·10⁻¹² and
        2·10⁻¹¹ there), and in a large campaign most drops lie there.
        """
        from scipy.special import log_ndtr

        s = self.censor_scale
        z = x / s
        near = ~(z >= _Z_FAR)  # NaN stays "near", so that it reaches the residual and rejects the step
        whole = bool(near.all())
        zn = z if whole else z[near]
        lpn = log_ndtr(zn)
        qn = np.multiply(lpn, -2.0)
        np.maximum(qn, 0.0, out=qn)
        if whole:
            r = np.sqrt(qn, out=out)
        else:
            r = np.zeros_like(z) if out is None else out
            r[...] = 0.0
            r[near] = np.sqrt(qn)
        if not derivatives:
            return r, None
        # dr/dz = −φ(z)/(Φ(z) r), in logs; 0 where r underflows to 0 (z ≳ 38).
        pos = qn > 0
        qn[~pos] = 1.0
        np.log(qn, out=qn)
        qn *= 0.5  # ln r
        en = np.multiply(zn, -0.5)
        en *= zn
        en -= _LOG_SQRT_2PI
        en -= lpn
        en -= qn
        np.exp(en, out=en)
        np.negative(en, out=en)
        en[~pos] = 0.0  # dr/dz
        if whole:
            e = en
        else:
            e = np.zeros_like(z)
            e[near] = en
        e *= sign / s
        return r, e

    def thinned(self, every: int) -> Problem:
        """Every ``every``-th talc drop, bounce and stuck drop of each indenter, and every measured h_c.

        The same likelihood, a fraction of the work: where a campaign is large, the multi-start that picks
        the basin runs on it (:func:`~reboundfit.fitting.joint.minimise`).
        """
        return self.subset(
            *(_every_per_indenter(ind, every) for ind in (self.talc_ind, self.bounce_ind, self.stuck_ind))
        )

    def subset(self, talc: np.ndarray, bounce: np.ndarray, stuck: np.ndarray) -> Problem:
        """Return the problem of these talc, bounce and stuck rows (index arrays) and every measured h_c.

        Its observations' campaign rows (``obs_block``, ``obs_src``) are not kept: it is for fitting only.
        """
        from dataclasses import replace

        t, b, s = talc, bounce, stuck
        return replace(
            self,
            talc_h=self.talc_h[t],
            talc_y=self.talc_y[t],
            talc_sig=self.talc_sig[t],
            talc_ind=self.talc_ind[t],
            bounce_h=self.bounce_h[b],
            bounce_y=self.bounce_y[b],
            bounce_sig=self.bounce_sig[b],
            bounce_ind=self.bounce_ind[b],
            stuck_h=self.stuck_h[s],
            stuck_ind=self.stuck_ind[s],
            talc_known=self.talc_known[t] if len(self.talc_known) else self.talc_known,
            bounce_known=self.bounce_known[b] if len(self.bounce_known) else self.bounce_known,
            obs_block=np.zeros(0, dtype=object),
            obs_src=np.zeros(0, dtype=int),
        )

    def model_rebounds(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Model h' [m] of the talc drops and of the clean bounces at one θ (Eq 22, 0 below h_c)."""
        th = np.atleast_2d(np.asarray(theta, dtype=float))[:1]
        talc = self.alpha0_at(th, np.log(self.talc_h))[0] * self.talc_h
        if len(self.bounce_h):
            lhc, _ = self.log_critical_heights(th)
            c = (6.0 - 3.0 * th[0, 1]) / 10.0
            u = np.minimum(c * (lhc[0, self.bounce_ind] - np.log(self.bounce_h)), 0.0)
            clean = -self.alpha0_at(th, self._log_bounce_h)[0] * self.bounce_h * np.expm1(u)
        else:
            clean = np.zeros(0)
        return talc, clean

    def reweighted(
        self, theta: np.ndarray, errors: ErrorModel, *, model: tuple[np.ndarray, np.ndarray] | None = None
    ) -> Problem:
        """Return a copy with σ(h') evaluated at the model's h' at ``theta`` (see ``ErrorModel.sigma_from``).

        ``model``: :meth:`model_rebounds` at ``theta`` when the caller has it already (not computed again).
        """
        from dataclasses import replace

        talc, clean = self.model_rebounds(theta) if model is None else model
        kt, kb = self.talc_known, self.bounce_known
        return replace(
            self,
            talc_sig=errors.rebound_sigma(talc, talc=True, known=kt if len(kt) else None),
            bounce_sig=errors.rebound_sigma(clean, known=kb if len(kb) else None),
        )

    def downweighted(self, weights: np.ndarray) -> Problem:
        """Return a copy whose talc and clean rebound σ are divided by sqrt(w): weights ``w`` ``(n_talc + n_bounce,)``.

        A weighted least-squares fit with weights w/σ² is the plain fit of this copy, so the solver,
        the covariance and the profile see the weights without knowing of them: the iteratively
        reweighted Student-t fit (:func:`~reboundfit.fitting.joint.fit_student_t`) uses it.  The
        censoring and critical-height residuals are not weighted.
        """
        from dataclasses import replace

        w = np.asarray(weights, dtype=float)
        nt = len(self.talc_h)
        if w.shape != (nt + len(self.bounce_h),) or not np.all(w > 0):
            raise ValueError("one weight > 0 per talc and clean rebound is needed")
        root = np.sqrt(w)
        return replace(self, talc_sig=self.talc_sig / root[:nt], bounce_sig=self.bounce_sig / root[nt:])

    def objective(self, theta: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
        """``Σ w r²`` (= −2 ln L + const) per row of θ; +inf where not finite."""
        r, _ = self.evaluate(theta, jacobian=False)
        s = weighted_ss(r, self._res_weights(weights, r.shape[0]))
        return np.where(np.isfinite(s), s, np.inf)

    def _res_weights(self, weights: np.ndarray | None, bsz: int) -> np.ndarray | None:
        if weights is None:
            return None
        return np.asarray(weights, dtype=float)[:, self.residual_obs()]


def _every_per_indenter(ind: np.ndarray, every: int) -> np.ndarray:
    """Return the indices (sorted) of every ``every``-th row of each indenter's rows, starting with its first."""
    order = np.argsort(ind, kind="stable")
    grouped = ind[order]
    rank = np.arange(len(ind)) - np.searchsorted(grouped, grouped, side="left")
    return np.sort(order[rank % every == 0])


def _by_indenter(rows: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``rows`` grouped by indenter.

    The groups in the order the indenters first appear, each in campaign order: it depends on the order of the drops
    only (not on how indenters are numbered), and rows that are already grouped stay as they are.
    """
    c = codes[rows]
    if c.size == 0:
        return rows
    uniq, first = np.unique(c, return_index=True)
    rank = np.zeros(int(uniq.max()) + 1, dtype=int)
    rank[uniq] = np.argsort(np.argsort(first))
    return rows[np.argsort(rank[c], kind="stable")]


def _segments(ind: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(indenter of each run, first row of each run) when each indenter's rows are one run, else None."""
    if len(ind) == 0:
        return None
    starts = np.flatnonzero(np.r_[True, ind[1:] != ind[:-1]])
    runs = ind[starts]
    return (runs, starts) if len(np.unique(runs)) == len(runs) else None


def weighted_ss(r: np.ndarray, w: np.ndarray | None) -> np.ndarray:
    """``Σ w r²`` over each row of ``r`` ``(B, N)`` (``w`` None: 1); no floating-point warnings."""
    with np.errstate(all="ignore"):
        return np.sum(r * r, axis=1) if w is None else np.sum(w * r * r, axis=1)


def build_problem(
    campaign: Campaign,
    elastic_constant: float,
    errors: ErrorModel,
    kind: str = "shared",
    names: list[str] | None = None,
    *,
    g: float = STANDARD_GRAVITY,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    drop_mask: np.ndarray | None = None,
) -> Problem:
    """Arrange a campaign's observations for :meth:`Problem.evaluate`.

    Parameters
    ----------
    campaign
        The data.
    elastic_constant
        K [Pa].
    errors
        The measurement-error model.
    kind
        ``"shared"`` (Eq 17 for every indenter) or ``"free"`` (one ln h_c per indenter).
    names
        Indenters that get an ln h_c column; default every indenter of the campaign.
        Clean drops and critical heights of other indenters are left out (used by
        the free variant, whose stuck-only indenters contribute nothing at the
        supremum of their likelihood).
    drop_mask
        Drops to use (default all); talc drops that stuck are always left out.
    """
    if kind not in ("shared", "free"):
        raise ValueError(f"unknown problem kind {kind!r}")
    all_names = list(campaign.indenters) if names is None else list(names)
    rad = np.array([campaign.indenters[nm].radius for nm in all_names], dtype=float)
    mas = np.array([campaign.indenters[nm].mass for nm in all_names], dtype=float)
    if all_names:
        p, q = indenter_coefficients(rad, mas, elastic_constant, g=g, hertz_constant=hertz_constant)
    else:
        p = q = np.zeros(0)
    d = campaign.drops
    keep = np.ones(len(d), dtype=bool) if drop_mask is None else np.asarray(drop_mask, dtype=bool)
    talc = keep & (d.surface == "talc") & (d.rebound_height > 0)
    codes = d.indenter_codes(all_names)
    clean = keep & (d.surface == "clean") & (codes >= 0)
    bounce = clean & (d.rebound_height > 0)
    stuck = clean & (d.rebound_height == 0)
    ti = np.flatnonzero(talc)
    # Each indenter's bounces (and stuck drops) in consecutive rows, in campaign order within it: the
    # solver then sums them per indenter over contiguous slices (see normal_equations.JacobianBlock).
    bi = _by_indenter(np.flatnonzero(bounce), codes)
    si = _by_indenter(np.flatnonzero(stuck), codes)
    crit = campaign.critical
    crit_codes = name_codes(crit.indenter, all_names)
    ci = np.flatnonzero(crit_codes >= 0)
    known = d.known_variance if d.rebound_sd_column else None  # None: every σ exactly as without the column

    return Problem(
        kind=kind,
        names=all_names,
        p=np.asarray(p, dtype=float).reshape(-1),
        q=np.asarray(q, dtype=float).reshape(-1),
        talc_h=d.drop_height[ti],
        talc_y=d.rebound_height[ti],
        talc_sig=errors.rebound_sigma(d.rebound_height[ti], talc=True, known=None if known is None else known[ti]),
        talc_ind=codes[ti],
        bounce_h=d.drop_height[bi],
        bounce_y=d.rebound_height[bi],
        bounce_sig=errors.rebound_sigma(d.rebound_height[bi], known=None if known is None else known[bi]),
        bounce_ind=codes[bi],
        stuck_h=d.drop_height[si],
        stuck_ind=codes[si],
        crit_lnhc=np.log(crit.critical_height[ci]) if len(ci) else np.zeros(0),
        crit_ind=crit_codes[ci],
        crit_sig=errors.critical_rel,
        censor_scale=errors.censor_scale,
        obs_block=np.array(
            ["talc"] * len(ti) + ["clean"] * len(bi) + ["stuck"] * len(si) + ["critical"] * len(ci), dtype=object
        ),
        obs_src=np.concatenate([ti, bi, si, ci]).astype(int),
        talc_known=np.zeros(0) if known is None else known[ti],
        bounce_known=np.zeros(0) if known is None else known[bi],
    )
