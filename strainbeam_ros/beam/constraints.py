"""Displacement constraints (paper Sec. 2.7; docs/theory/constraints.md).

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

A constraint between two nodes that are already rigidly connected (a
child member's root node and its parent's node, two child roots at the
same parent node), or an absolute one on a node that cannot move (a
clamped root), joins nothing new: its equations vanish identically, so it
gets no rows (``redundant``; reported with zero reaction) instead of
making the saddle-point matrix singular.  Any other linear dependence
among the constraint equations at the initial state (e.g. an absolute pin
and an absolute weld on the same node) is refused with a ModelError
naming the constraints, since the saddle-point matrix would be singular
(this includes a weld within one element of a clamp or of another weld:
the 4 strains of that element cannot take 6 independent equations).
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError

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
            redundant = _rigidly_connected(model, a, b)
            rows = 0 if redundant else (6 if c.type == "weld" else 3)
            self.items.append(dict(name=c.name, type=c.type, a=a, b=b, p0=H0[a, 0].copy(),
                                   W0=H0[a, 1:].copy(), Q0=Q0, row=m, rows=rows,
                                   redundant=redundant))
            m += rows
        self.m = m
        self._check_independent()

    def _check_independent(self):
        """Refuse constraint sets whose equations are linearly dependent at
        the initial state (the saddle-point matrix would be singular)."""
        if not self.m:
            return
        st = self.kin.evaluate(np.asarray(self.model.eps0, float).reshape(-1, 4), order=1)
        _, A = self.evaluate(st)
        norms = np.linalg.norm(A, axis=1)
        zero = norms <= 1e-12 * max(norms.max(), 1e-300)
        An = A / np.where(zero, 1.0, norms)[:, None]
        sv = np.linalg.svd(An, compute_uv=False)
        rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size else 0
        if rank == self.m and not zero.any():
            return
        # name the constraints involved: greedily keep independent rows
        bad, kept = [], np.zeros((0, An.shape[1]))
        for it in self.items:
            for r in range(it["row"], it["row"] + it["rows"]):
                trial = np.vstack([kept, An[r]])
                if not zero[r] and np.linalg.matrix_rank(trial, tol=1e-9) > kept.shape[0]:
                    kept = trial
                elif it["name"] not in bad:
                    bad.append(it["name"])
        i = [it["name"] for it in self.items].index(bad[0]) if bad else 0
        raise ModelError(self.model.source, f"constraints[{i}]",
                         f"the constraint equations are not independent ({rank} independent "
                         f"of {self.m}): '{', '.join(bad)}' repeat(s) what other constraints "
                         f"or the structure already fix, e.g. a pin and a weld on the same "
                         f"node, or a weld less than two elements away from a clamped root "
                         f"or another weld (an element has 4 strains and cannot take the 6 "
                         f"equations of a weld); remove the duplicate or refine the mesh")

    def evaluate(self, st):
        """Phi (m,) and A = dPhi/d eps (m, n_s) at a KinState of order >= 1."""
        ns = self.kin.n_elements * 4
        Phi = np.zeros(self.m)
        A = np.zeros((self.m, ns))
        J = _NodeJacobians(st, self._nodes())
        H = st.H
        for it in self.items:
            a, b, r = it["a"], it["b"], it["row"]
            if not it["rows"]:
                continue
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
                    dWhat = np.tensordot(it["Q0"], J[b, 1:], axes=(1, 0))
                # phi_i = <W_a, A_i W_hat>: contract pairwise (BLAS), not as
                # one three-operand einsum (10x slower at n_s ~ 160)
                Phi[r + 3:r + 6] = _A_ROT.reshape(3, 9) @ (Wa @ What.T).ravel()
                Ja = J[a, 1:]                                   # (3, 3, n_s)
                Ar = _A_ROT.reshape(3, 9) @ np.einsum("acs,bc->abs", Ja, What).reshape(9, -1)
                if dWhat is not None:
                    Ar = Ar + _A_ROT.reshape(3, 9) @ np.einsum(
                        "ac,bcs->abs", Wa, dWhat).reshape(9, -1)
                A[r + 3:r + 6] = Ar
        return Phi, A

    def hessian(self, st, lam):
        """sum_i lam_i d2 Phi_i / d eps_j d eps_k (n_s, n_s); st of order 2."""
        ns = self.kin.n_elements * 4
        N = self.kin.n_nodes
        f = np.zeros((N, 4, 3))
        cross = np.zeros((ns, ns))
        J = _NodeJacobians(st, self._nodes())
        for it in self.items:
            a, b, r = it["a"], it["b"], it["row"]
            if not it["rows"]:
                continue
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
                    c = np.einsum("acs,act->st", J[a, 1:],
                                  np.tensordot(B, J[b, 1:], axes=(1, 0)), optimize=True)
                    cross += c + c.T
        return st.hessian_contract(f) + cross

    def reactions(self, st, lam):
        """List of dicts {name, type, force (3,), moment (3,), violation}:
        the reaction the constraint applies to node ``a`` (body frame)."""
        Phi, _ = self.evaluate(st)
        out = []
        for it in self.items:
            r = it["row"]
            if it["redundant"]:
                # indeterminate: the rigid connection carries it all
                out.append(dict(name=it["name"], type=it["type"], force=np.zeros(3),
                                moment=np.zeros(3), violation=0.0, redundant=True))
                continue
            force = -lam[r:r + 3]
            moment = np.zeros(3)
            if it["rows"] == 6:
                moment = -(st.H[it["a"], 1:].T @ lam[r + 3:r + 6])
            out.append(dict(name=it["name"], type=it["type"], force=force, moment=moment,
                            violation=float(np.abs(Phi[r:r + it["rows"]]).max()),
                            redundant=False))
        return out

    def violation(self, st):
        """Largest position violation / span and orientation violation."""
        if not self.m:
            return 0.0
        Phi, _ = self.evaluate(st)
        pos = max([np.abs(Phi[it["row"]:it["row"] + 3]).max() for it in self.items
                   if it["rows"]])
        return float(pos / self.span)

    def _nodes(self):
        if not hasattr(self, "_node_list"):
            nodes = set()
            for it in self.items:
                if it["rows"]:
                    nodes.add(it["a"])
                    if it["b"] is not None:
                        nodes.add(it["b"])
            self._node_list = sorted(nodes)
        return self._node_list


class _NodeJacobians:
    """``J[n]`` (4, 3, n_s) for the constrained nodes only: the Jacobian
    rows of a few nodes cost O(n_e) each, while ``KinState.J`` forms all
    N of them.  Uses the full ``st.J`` when it is already formed or when
    the state does not expose its transfer factors."""

    def __init__(self, st, nodes):
        ns = st.kin.n_elements * 4
        full = getattr(st, "_J", None)
        if full is None and nodes:
            try:
                G, W, Df = st.G, st.W, st.kin.Df
            except AttributeError:
                G = None
            if G is not None:
                idx = np.asarray(nodes)
                ne = st.kin.n_elements
                # J[n, a, c, e, j] = sum_{k in {e, n_e+e}} D[n, k] (G_n W_k,j)[a, c]
                X = np.einsum("nab,kjbc->nkjac", G[idx], W) * Df[idx][:, :, None, None, None]
                X = X.reshape(len(idx), 2, ne, 4, 4, 3).sum(axis=1)
                Jn = X.transpose(0, 3, 4, 1, 2).reshape(len(idx), 4, 3, ns)
                self._rows = dict(zip(nodes, Jn))
                return
        full = st.J
        self._rows = {n: full[n].reshape(4, 3, ns) for n in nodes}

    def __getitem__(self, key):
        if isinstance(key, tuple):
            return self._rows[key[0]][key[1:]]
        return self._rows[key]


def _anchor(model, n):
    """The nearest node at or upstream of node ``n`` whose frame depends on
    a strain (an element's mid or end node), or -1 for a node rigidly fixed
    to a clamped root: two nodes with the same anchor move rigidly together."""
    root_of = {int(r): i for i, r in enumerate(model.member_root_node)}
    while n in root_of:
        i = root_of[n]
        if model.members[i].parent is None:
            return -1
        n = int(model.member_attach_node[i])
    return int(n)


def _rigidly_connected(model, a, b):
    """True when the constraint can never be violated: nodes a and b (b None:
    the body frame) are rigidly connected whatever the strains."""
    return _anchor(model, a) == (-1 if b is None else _anchor(model, b))
