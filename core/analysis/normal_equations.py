"""The Jacobian of the joint fit's residuals in compact form, and its normal equations.

Every residual of :class:`reboundfit.analysis.likelihood.Problem` depends on θ through its
indenter's ln h_c, α0 and n only.  Its row of the Jacobian is therefore
``a·∂ln h_c/∂θ + b·e_n + c·e_α0``: three numbers a row, and one ``(M, P)`` matrix of ln h_c
gradients.  The batched solver needs only ``Jᵀ W r`` and ``Jᵀ W J``; from the factors they cost a few
passes over the rows, where the dense ``(B, N, P)`` Jacobian costs ``N·P²`` operations and as many
bytes as the campaign has observations times 8P.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


@dataclass
class CompactJacobian:
    """The Jacobian of :meth:`Problem.evaluate_compact`, without the ``(B, N, P)`` array.

    ``d`` is ``∂ln h_c/∂θ`` per indenter ``(B, M, P)``; each block gives its rows' factors.  Its
    normal equations (:meth:`normal_equations`) cost a few passes over ``(B, N)`` arrays, where
    ``JᵀJ`` of the dense Jacobian costs ``N·P²`` and ``(B, N, P)`` of memory.
    """

    d: np.ndarray
    blocks: list[JacobianBlock]
    n_rows: int
    #: The order in which the per-indenter sums are added up (None: as numbered).
    order: np.ndarray | None = None

    def dense(self) -> np.ndarray:
        """The Jacobian ``(B, N, P)``."""
        bsz, _, npar = self.d.shape
        jac = np.zeros((bsz, self.n_rows, npar))
        with np.errstate(all="ignore"):
            for blk in self.blocks:
                jb = jac[:, blk.rows, :]
                if blk.a is not None:
                    np.multiply(blk.a[:, :, None], np.take(self.d, blk.ind, axis=1), out=jb)
                if blk.b is not None:
                    jb[:, :, 1] += blk.b
                if blk.c is not None:
                    jb[:, :, 0] += blk.c
        return jac

    def normal_equations(self, r: np.ndarray, w: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Gradient ``Jᵀ W r`` ``(B, P)`` and Gauss-Newton matrix ``Jᵀ W J`` ``(B, P, P)``.

        ``w`` are per-residual weights ``(B, N)`` (None: 1).  Sums over the rows of each indenter are
        taken first (over slices where its rows are consecutive, else ``bincount``), then multiplied by ``D``,
        the indenters added in ``order``.
        """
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
                            sums[key] += _per_indenter(wa * other, blk.ind, m, blk.segments)
                for col, x in ((1, blk.b), (0, blk.c)):
                    if x is not None:
                        wx = x if ww is None else ww * x
                        g[:, col] += _row_dot(wx, rr)
                        hess[:, col, col] += _row_dot(wx, x)
                        if col == 1 and blk.c is not None:
                            cross = _row_dot(wx, blk.c)
                            hess[:, 0, 1] += cross
                            hess[:, 1, 0] += cross
            if self.order is not None:
                d = d[:, self.order]
                sums = {key: v[:, self.order] for key, v in sums.items()}
            g += np.einsum("bk,bkp->bp", sums["ar"], d)
            hess += np.einsum("bk,bkp,bkq->bpq", sums["aa"], d, d)
            for col, key in ((1, "ab"), (0, "ac")):
                t = np.einsum("bk,bkp->bp", sums[key], d)
                hess[:, :, col] += t
                hess[:, col, :] += t
        return g, hess


def _row_dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Σ_i x[b, i] y[b, i]`` per row ``(B,)``, without the product array."""
    return np.einsum("bn,bn->b", x, y)


def _per_indenter(
    x: np.ndarray, ind: np.ndarray, m: int, segments: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Sums of ``x`` ``(B, n)`` over the rows of each indenter ``ind`` ``(n,)``: ``(B, m)``.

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
