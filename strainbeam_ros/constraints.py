"""Displacement constraints (paper Sec. 2.7, formulation.md Sec. 6).

Each constraint contributes an independent set of equations Phi(eps) = 0:

* pin  (position): ``p_a - p_b`` (relative) or ``p_a - p_a0`` (absolute),
  3 equations;
* weld (position and orientation): the pin's 3 plus 3 orientation
  equations, the vector part of the rotation between the frame of ``a``
  and the frame ``W_hat`` it must keep (``W_hat = Q0 W_b`` with ``Q0 =
  W_a0 W_b0^T`` for a relative weld, ``W_a0`` for an absolute one):
  ``phi_x = (w_y . what_z - w_z . what_y) / 2`` and cyclic.  At
  coincidence their Jacobian is the relative small rotation in the local
  frame of ``a``, so the saddle-point matrix is non-singular (the paper's
  12 equations of Eq. 58 are rank deficient).

Everything is bilinear in the node matrices, so the exact second
derivative ``sum_i lambda_i d2 Phi_i`` follows from
``KinState.hessian_contract`` plus one cross term.  Multipliers are the
generalized constraint forces: the residual is ``... + A^T lambda``.  The
reaction on node ``a`` is ``force = -lambda_p`` (body frame, N) and
``moment = -W_a^T lambda_r`` (body frame, N m).
"""

from __future__ import annotations

import numpy as np

from .errors import ModelError

# phi_i = <W_a, A_i W_hat>
_A_ROT = np.zeros((3, 3, 3))
_A_ROT[0, 1, 2], _A_ROT[0, 2, 1] = 0.5, -0.5
_A_ROT[1, 2, 0], _A_ROT[1, 0, 2] = 0.5, -0.5
_A_ROT[2, 0, 1], _A_ROT[2, 1, 0] = 0.5, -0.5


class ConstraintSet:
    """The model's constraints as equations on a KinState.

    ``m`` equations in total; ``evaluate(st)`` -> (Phi (m,), A (m, n_s));
    ``hessian(st, lam)`` -> sum_i lam_i d2 Phi_i / d eps2 (n_s, n_s)."""

    def __init__(self, model, kin, H0):
        self.model = model
        self.kin = kin
        self.items = []
        span = max(1e-12, float(np.ptp(H0[:, 0], axis=0).max()))
        self.span = span
        m = 0
        for i, c in enumerate(model.constraints):
            a = c.a.node
            b = c.b.node if c.b is not None else None
            if b is not None:
                gap = float(np.linalg.norm(H0[a, 0] - H0[b, 0]))
                if gap > 1e-6 * span:
                    raise ModelError(model.source, f"constraints[{i}]",
                                     f"'{c.name}': nodes {c.a.member}@{c.a.s:g} and "
                                     f"{c.b.member}@{c.b.s:g} do not coincide in the initial "
                                     f"configuration (they are {gap:.6g} m apart)")
                if a == b:
                    raise ModelError(model.source, f"constraints[{i}]",
                                     f"'{c.name}': a and b are the same node")
            Q0 = H0[a, 1:] @ H0[b, 1:].T if b is not None else None
            rows = 6 if c.type == "weld" else 3
            self.items.append(dict(name=c.name, type=c.type, a=a, b=b, p0=H0[a, 0].copy(),
                                   W0=H0[a, 1:].copy(), Q0=Q0, row=m, rows=rows))
            m += rows
        self.m = m

    def evaluate(self, st):
        """Phi (m,) and A = dPhi/d eps (m, n_s) at a KinState of order >= 1."""
        ns = self.kin.n_elements * 4
        Phi = np.zeros(self.m)
        A = np.zeros((self.m, ns))
        J = st.J.reshape(st.J.shape[0], 4, 3, ns)
        H = st.H
        for it in self.items:
            a, b, r = it["a"], it["b"], it["row"]
            if b is None:
                Phi[r:r + 3] = H[a, 0] - it["p0"]
                A[r:r + 3] = J[a, 0]
            else:
                Phi[r:r + 3] = H[a, 0] - H[b, 0]
                A[r:r + 3] = J[a, 0] - J[b, 0]
            if it["rows"] == 6:
                Wa = H[a, 1:]
                if b is None:
                    What, dWhat = it["W0"], None
                else:
                    What = it["Q0"] @ H[b, 1:]
                    dWhat = np.einsum("ik,kcs->ics", it["Q0"], J[b, 1:])
                Phi[r + 3:r + 6] = np.einsum("iab,ac,bc->i", _A_ROT, Wa, What)
                Ar = np.einsum("iab,acs,bc->is", _A_ROT, J[a, 1:], What)
                if dWhat is not None:
                    Ar = Ar + np.einsum("iab,ac,bcs->is", _A_ROT, Wa, dWhat)
                A[r + 3:r + 6] = Ar
        return Phi, A

    def hessian(self, st, lam):
        """sum_i lam_i d2 Phi_i / d eps_j d eps_k (n_s, n_s); st of order 2."""
        ns = self.kin.n_elements * 4
        N = self.kin.n_nodes
        f = np.zeros((N, 4, 3))
        cross = np.zeros((ns, ns))
        J = st.J.reshape(N, 4, 3, ns)
        for it in self.items:
            a, b, r = it["a"], it["b"], it["row"]
            lp = lam[r:r + 3]
            f[a, 0] += lp
            if b is not None:
                f[b, 0] -= lp
            if it["rows"] == 6:
                lr = lam[r + 3:r + 6]
                Al = np.einsum("i,iab->ab", lr, _A_ROT)
                if b is None:
                    f[a, 1:] += Al @ it["W0"]
                else:
                    Q0 = it["Q0"]
                    f[a, 1:] += Al @ Q0 @ st.H[b, 1:]
                    f[b, 1:] += Q0.T @ Al.T @ st.H[a, 1:]
                    B = Al @ Q0
                    c = np.einsum("acs,ab,bct->st", J[a, 1:], B, J[b, 1:])
                    cross += c + c.T
        return st.hessian_contract(f) + cross

    def reactions(self, st, lam):
        """List of dicts {name, type, force (3,), moment (3,), violation}:
        the reaction the constraint applies to node ``a`` (body frame)."""
        Phi, _ = self.evaluate(st)
        out = []
        for it in self.items:
            r = it["row"]
            force = -lam[r:r + 3]
            moment = np.zeros(3)
            if it["rows"] == 6:
                moment = -(st.H[it["a"], 1:].T @ lam[r + 3:r + 6])
            out.append(dict(name=it["name"], type=it["type"], force=force, moment=moment,
                            violation=float(np.abs(Phi[r:r + it["rows"]]).max())))
        return out

    def violation(self, st):
        """Largest position violation / span and orientation violation."""
        if not self.m:
            return 0.0
        Phi, _ = self.evaluate(st)
        pos = max([np.abs(Phi[it["row"]:it["row"] + 3]).max() for it in self.items])
        return float(pos / self.span)
