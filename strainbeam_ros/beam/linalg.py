"""Dense linear algebra of the Newton iterations: factorizations of the
iteration matrices and the solves with them (docs/theory/time-integration.md
Secs. 2-3, docs/theory/statics.md).

* :func:`factor` / :func:`solve`: the transient's iteration matrix,
  factored once and solved many times (modified Newton) by the compiled
  triangular solves of :func:`lu_solve_kernel` (also called from the
  compiled Newton loop, beam/_eom_kernels.py); Cholesky when the matrix is
  symmetric positive definite, LU otherwise.
* :class:`CondensedInflow`: the coupled structure-inflow iteration matrix
  of an aeroelastic model, solved by eliminating the per-strip inflow
  blocks.
* :func:`solve_correction`: the static Newton correction ``-T^-1 r``
  (factored and solved once, in place).

All matrices are dimensionless containers here: the units are those of
the caller's equations (strain rows [N, N m], multiplier rows).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg as sla
from scipy.linalg.lapack import dgetrf as _getrf, dgetrs as _getrs

from ._kernels import _jit
from .articulated import KIND as _ARTICULATED, solve_kernel as _articulated_solve

__all__ = ["Factors", "CondensedInflow", "factor", "solve", "solve_correction",
           "lu_solve_kernel", "condensed_solve_kernel", "NO_FACTORS"]

_KIND = {0: "lu", 1: "cholesky", 2: "lu", _ARTICULATED: "articulated"}


class Factors(NamedTuple):
    """Factors of an n x n matrix A for :func:`lu_solve_kernel` (unpack
    as ``*fac``): ``lu`` (n, n) Fortran order, ``piv`` (n,) int32 0-based
    row interchanges, ``kind`` 0 (getrf of A), 1 (Cholesky A = U^T U, U in
    the upper triangle), 2 (getrf of A^T) or 3 (the articulated factors of
    beam/articulated.py: ``lu`` and ``piv`` hold its packed arrays)."""

    lu: np.ndarray
    piv: np.ndarray
    kind: int

    @property
    def method(self) -> str:
        """'cholesky', 'lu' or 'articulated'."""
        return _KIND[self.kind]


#: placeholder factors for a kernel call without a matrix
NO_FACTORS = Factors(np.zeros((1, 1), order="F"), np.zeros(1, np.int32), 0)


def factor(S, symmetric=False) -> Factors:
    """Factors of a square matrix S (S may be overwritten).  ``symmetric``
    (S symmetric up to round-off by construction): Cholesky when positive
    definite (a third less work than LU, which dominates the refactor from
    about 50 elements on; its upper triangle is read), else LU with partial
    pivoting."""
    if symmetric:
        try:
            # S.T is the Fortran-ordered view of S (no copy); equal to S
            c, _ = sla.cho_factor(S.T, lower=False, check_finite=False)
            if np.all(np.isfinite(np.diagonal(c))):
                return Factors(c, NO_FACTORS.piv, 1)
        except np.linalg.LinAlgError:   # not positive definite
            pass
    if S.flags.c_contiguous:
        # S.T is Fortran-ordered: factored in place, no copy (S is not
        # needed afterwards)
        lu, piv = sla.lu_factor(S.T, overwrite_a=True, check_finite=False)
        return Factors(lu, piv, 2)
    lu, piv = sla.lu_factor(S, check_finite=False)
    return Factors(np.asfortranarray(lu), piv, 0)


def solve(fac, b, out=None):
    """x = A^-1 b (b (n,)) for the factors of A: :class:`Factors` or a
    :class:`CondensedInflow`; ``out``: the array to write x into."""
    if isinstance(fac, CondensedInflow):
        return fac.solve(b, out)
    x = np.empty_like(b) if out is None else out
    lu_solve_kernel(*fac, b, x)
    return x


class CondensedInflow:
    """The coupled iteration matrix of an aeroelastic model,

        T = [[S, -G], [-W, D]],   S (n_s, n_s) structure, D (n_mu, n_mu) inflow,

    solved by eliminating the inflow states: D is block diagonal, one
    N x N block per strip with inflow states (each strip's Peters states
    depend only on its own motion), so

        (S - G D^-1 W) x1 = b1 + G D^-1 b2,   x2 = D^-1 (b2 + W x1)

    leaves one n_s x n_s factorization (the 64 strains of the flying wing
    instead of its 328 unknowns) and small block solves.  Built by
    :meth:`factor`, which falls back to the whole matrix (:class:`Factors`)
    when D is not block diagonal."""

    def __init__(self, Dinv, G, DinvW, fac, runs=None):
        self.Dinv, self.G, self.DinvW, self.fac = Dinv, G, DinvW, fac
        self.ns = G.shape[0]
        #: (ptr, lo, hi): per strip s the runs lo[r]:hi[r], r in
        #: ptr[s]:ptr[s+1], of the structure rows its columns of G and rows
        #: of D^-1 W can reach (the strains between the root and its node);
        #: the solve skips the rest, which are zero
        self.runs = _strip_runs(G, DinvW, Dinv.shape[0]) if runs is None else runs

    @property
    def method(self) -> str:
        """The factorization of the condensed structure block."""
        return self.fac.method

    @classmethod
    def factor(cls, S, G, W, D, N):
        """CondensedInflow of T (class docstring) with N inflow states per
        strip, or the :class:`Factors` of the whole T."""
        ns, nm = S.shape[0], D.shape[0]
        n = nm // N if N else 0
        if n * N != nm or n == 0:
            if nm == 0:
                return factor(S)
            return factor(np.block([[S, -G], [-W, D]]))
        blocks = D.reshape(n, N, n, N)
        diag = blocks[np.arange(n), :, np.arange(n), :].copy()     # (n, N, N)
        rest = blocks.copy()
        rest[np.arange(n), :, np.arange(n), :] = 0.0
        if np.any(rest):
            return factor(np.block([[S, -G], [-W, D]]))
        Dinv = np.linalg.inv(diag)
        DinvW = np.einsum("sij,sjk->sik", Dinv, W.reshape(n, N, ns)).reshape(nm, ns)
        Sc = S - G @ DinvW
        # G and D^-1 W in Fortran order: the compiled solve runs down their
        # columns (axpy loops, which vectorize; a row dot product is a
        # serial reduction); it is typed (and cached) for these layouts
        keep = Sc.copy()
        out = cls(np.ascontiguousarray(Dinv), np.asfortranarray(G),
                  np.asfortranarray(DinvW), factor(Sc))
        #: the condensed matrix S - G D^-1 W before factoring (the
        #: aeroelastic step refactors it with a new mass part alone,
        #: beam/aero_step.py)
        out.Sc = keep
        return out

    def solve(self, b, out=None):
        """x = T^-1 b (b (n_s + n_mu,); compiled: condensed_solve_kernel,
        which the aeroelastic Newton loop calls directly)."""
        x = np.empty_like(b) if out is None else out
        condensed_solve_kernel(*self.fac, self.Dinv, self.G, self.DinvW, *self.runs,
                               np.ascontiguousarray(b, float), np.empty(self.G.shape[1]), x)
        return x


def _strip_runs(G, DinvW, n):
    """The row runs of CondensedInflow.runs from the nonzero pattern of G
    (n_s, n N) and D^-1 W (n N, n_s)."""
    ns = G.shape[0]
    N = G.shape[1] // n if n else 0
    nz = ((G.reshape(ns, n, N) != 0.0).any(axis=2).T
          | (DinvW.reshape(n, N, ns) != 0.0).any(axis=1))        # (n, n_s)
    ptr, lo, hi = [0], [], []
    for row in nz:
        d = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
        lo.extend(np.flatnonzero(d == 1))
        hi.extend(np.flatnonzero(d == -1))
        ptr.append(len(lo))
    return (np.array(ptr, np.int64), np.array(lo, np.int64), np.array(hi, np.int64))


def solve_correction(T, r):
    """-T^-1 r, or None when T is singular or the result not finite.  T
    (C order, n x n) is overwritten: LAPACK getrf factors its memory in
    place as the Fortran-order T^T and getrs solves with the transpose, so
    neither a copy nor a transposition is made (np.linalg.solve copies to
    Fortran order; scipy.linalg.solve adds a condition estimate and input
    checks: 1.5-2x the factorization at 80 strains)."""
    lu, piv, info = _getrf(T.T, overwrite_a=1)
    if info != 0:
        return None
    d, info = _getrs(lu, piv, r, trans=1)
    if info != 0 or not np.all(np.isfinite(d)):
        return None
    return -d


@_jit
def lu_solve_kernel(lu, piv, kind, b, x):
    """x = A^-1 b from the factors of A (Fortran order, column-oriented
    loops): kind 0, LAPACK getrf (scipy.linalg.lu_factor: unit lower L and
    U in ``lu``, 0-based row interchanges ``piv``); kind 1, Cholesky
    A = U^T U (scipy.linalg.cho_factor, upper: U in the upper triangle;
    piv unused); kind 2, getrf of A^T (P A^T = L U, so A = U^T L^T P: the
    factorization made in place on the Fortran view of a C-ordered A); kind
    3, the articulated factors (beam/articulated.py: O(n) recursion over
    the member tree, docs/theory/time-integration.md Sec. 5)."""
    if kind == 3:
        _articulated_solve(lu, piv, b, x)
        return
    n = b.shape[0]
    for i in range(n):
        x[i] = b[i]
    if kind == 2:
        for j in range(n):          # U^T y = b (lower, column j of U contiguous)
            acc = x[j]
            for i in range(j):
                acc -= lu[i, j] * x[i]
            x[j] = acc / lu[j, j]
        for j in range(n - 1, -1, -1):   # L^T w = y (unit upper)
            acc = x[j]
            for i in range(j + 1, n):
                acc -= lu[i, j] * x[i]
            x[j] = acc
        for i in range(n - 1, -1, -1):   # x = P^T w
            p = piv[i]
            if p != i:
                t = x[i]
                x[i] = x[p]
                x[p] = t
        return
    if kind == 1:
        for j in range(n):          # U^T y = b
            acc = x[j]
            for i in range(j):
                acc -= lu[i, j] * x[i]
            x[j] = acc / lu[j, j]
    else:
        for i in range(n):
            p = piv[i]
            if p != i:
                t = x[i]
                x[i] = x[p]
                x[p] = t
        for j in range(n):          # L y = P b
            xj = x[j]
            if xj != 0.0:
                for i in range(j + 1, n):
                    x[i] -= lu[i, j] * xj
    for j in range(n - 1, -1, -1):  # U x = y
        x[j] /= lu[j, j]
        xj = x[j]
        if xj != 0.0:
            for i in range(j):
                x[i] -= lu[i, j] * xj


@_jit
def condensed_solve_kernel(lu, piv, kind, Dinv, G, DinvW, ptr, lo, hi, b, y, x):
    """x = T^-1 b for the condensed coupled matrix of :class:`CondensedInflow`
    (lu, piv, kind: the factors of S - G D^-1 W; Dinv (n, N, N) the strips'
    inverted inflow blocks; G (n_s, n_mu), DinvW (n_mu, n_s), Fortran order;
    ptr, lo, hi: CondensedInflow.runs, the rows of each strip's block that
    can be nonzero): y = D^-1 b2 strip by strip, x1 = (S - G D^-1 W)^-1
    (b1 + G y), x2 = y + D^-1 W x1, each product summed in the order of
    the dense one.  y (n_mu,) scratch; x may be b (in place).  n = 0: the
    plain solve."""
    ns = G.shape[0]
    n = Dinv.shape[0]
    N = Dinv.shape[1]
    for s in range(n):
        for i in range(N):
            acc = 0.0
            for j in range(N):
                acc += Dinv[s, i, j] * b[ns + s * N + j]
            y[s * N + i] = acc
    nm = n * N
    for i in range(ns):
        x[i] = b[i]
    for s in range(n):              # b1 + G y, column by column
        for k in range(s * N, (s + 1) * N):
            yk = y[k]
            for r in range(ptr[s], ptr[s + 1]):
                for i in range(lo[r], hi[r]):
                    x[i] += G[i, k] * yk
    x1 = x[:ns]
    lu_solve_kernel(lu, piv, kind, x1, x1)
    x2 = x[ns:]
    for k in range(nm):
        x2[k] = y[k]
    for s in range(n):              # y + D^-1 W x1, strip by strip
        for r in range(ptr[s], ptr[s + 1]):
            for i in range(lo[r], hi[r]):
                xi = x1[i]
                for k in range(s * N, (s + 1) * N):
                    x2[k] += DinvW[k, i] * xi
