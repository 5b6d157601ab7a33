"""The flexible aircraft in free flight: B's motion solved with the strains.

docs/theory/free-flight.md is the derivation; the section numbers below
refer to it.  Without a ``free_flight`` block in the model nothing here
runs and B's motion is prescribed (beam/body_motion.py).

State (Sec. 1): the strains (q, q', q''), the body velocities
``beta = [v, w]`` (velocity of B's origin relative to the world and the
angular velocity, both B components [m/s, rad/s]), their rates
``beta' = [v', w']``, the attitude quaternion ``zeta`` (wxyz, B -> world)
and the world position ``p_w`` [m] of B's origin.  The inertial
acceleration of B's origin is ``a = v' + w x v`` and ``alpha = w'``: the
strain equations (Eq. 68 with the body-motion terms of beam/body_motion.py)
take them through a :class:`~.body_motion.BodyState`.

Body equations (Sec. 2): the virtual work of a rigid virtual motion of B
(translation du, rotation dphi) on every node load conjugate to H, plus
the rigid part's Newton-Euler equations about B's origin,

    r_B = Gamma(H)^T (M (H'' + H_b) - f) + r_rigid(beta, beta', g_B) - thrust = 0,

``Gamma`` the six rigid motions of the node rows (``e_k`` on the position
rows; ``e_k x h`` on every row), i.e. minus the sum of the members' root
wrenches about B's origin.  Gravity is a world vector rotated into B,
``g_B = R(zeta)^T g_w``, on every mass (Sec. 3).

Time integration (Sec. 4): generalized-alpha for beta as for the inflow
states (first-order variable with its auxiliary rate b, the same
alpha_m, alpha_f, gamma), the attitude by the midpoint rotation
``zeta_{n+1} = zeta_n * exp(h (w_n + w_{n+1}) / 4)`` (renormalised) and
the position by the trapezoidal rule on ``R v``; both second order.  The
Newton iteration is monolithic (Sec. 5; beam/free_step.py): unknowns the
strain increment and the body-velocity increment, the iteration matrix the
strain block of the structural step plus the body coupling blocks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import quaternion as _q
from . import _free_kernels as _fk
from .body_motion import BodyState, body_accel, skew

__all__ = ["Thruster", "RigidPart", "FreeFlightSpec", "FlightState", "BodyStep",
           "quat_to_matrix", "quat_multiply", "quat_exp", "quat_from_euler", "world_gravity",
           "node_velocities", "rigid_basis", "mass_blocks", "FreeBody"]

WORLDS = ("ENU", "NED")
_NO_THRUST = np.zeros(0)


# ----------------------------------------------------------------------
# quaternions, wxyz, B -> world (docs/theory/free-flight.md Sec. 4): the
# contract's scalar-first order, views of beam/quaternion.py (x, y, z, w)

_XYZW = [1, 2, 3, 0]
_WXYZ = [3, 0, 1, 2]


def quat_to_matrix(z) -> np.ndarray:
    """R (3, 3) of the unit quaternion z = (w, x, y, z): world = R @ B."""
    return _q.quat_to_matrix(np.asarray(z, float)[_XYZW])


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product a * b of wxyz quaternions (4,)."""
    return _q.quat_multiply(np.asarray(a, float)[_XYZW], np.asarray(b, float)[_XYZW])[_WXYZ]


def quat_exp(theta) -> np.ndarray:
    """Unit quaternion (wxyz) of the rotation vector theta (3,) [rad]."""
    return _q.quat_from_rotvec(theta)[_WXYZ]


def _normalize(z):
    return z / np.linalg.norm(z)


def _cross(a, b):
    """a x b of two 3-vectors (np.cross's axis handling costs ten times the
    arithmetic at this size)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def moment_sum(H, X):
    """sum over the node rows of H[n, a] x X[n, a]: H (N, 4, 3), X (N, 4, 3,
    ...) -> (3, ...) (the moment rows of the rigid motions, Sec. 2)."""
    C = np.tensordot(H, X, axes=([0, 1], [0, 1]))     # C[j, k, ...] = sum H_j X_k
    return np.stack([C[1, 2] - C[2, 1], C[2, 0] - C[0, 2], C[0, 1] - C[1, 0]])


def quat_from_euler(roll, pitch, yaw) -> np.ndarray:
    """wxyz quaternion of the Z-Y-X (yaw, pitch, roll) Euler angles [rad]:
    R = Rz(yaw) Ry(pitch) Rx(roll), B -> world (aerospace convention)."""
    return _q.quat_from_euler(roll, pitch, yaw)[_WXYZ]


def world_gravity(world: str, given=None) -> np.ndarray:
    """The world-frame gravity [m/s^2]: ``given`` (3,) or the default of the
    world frame ((0, 0, -9.81) ENU, (0, 0, +9.81) NED)."""
    if given is not None:
        return np.asarray(given, float)
    return np.array([0.0, 0.0, -9.81 if world == "ENU" else 9.81])


# ----------------------------------------------------------------------
# model data (formats/flight_file.py parses them)

@dataclass(frozen=True)
class Thruster:
    """A thruster of the rigid part: name, position (3,) [m, B] (where the
    thrust acts), direction (3,) unit vector [B] (thrust T > 0 pushes B
    along it)."""

    name: str
    position: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True)
class RigidPart:
    """The rigid part of the aircraft (fuselage, payload, systems): mass
    [kg], cg (3,) [m, B], inertia (3, 3) [kg m^2] about the cg in B axes,
    thrusters (tuple of :class:`Thruster`).  Zero mass and inertia is a
    massless hub."""

    mass: float = 0.0
    cg: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    thrusters: tuple = ()

    def mass_matrix(self) -> np.ndarray:
        """(6, 6) spatial inertia about B's origin, B axes, acting on
        [a, alpha] (Sec. 2): [[m I, -m [c]x], [m [c]x, I_c - m [c]x^2]]."""
        m, C = self.mass, skew(self.cg)
        return np.block([[m * np.eye(3), -m * C], [m * C, self.inertia - m * C @ C]])

    def residual(self, beta, betad, g_B, thrust=None) -> np.ndarray:
        """Newton-Euler of the rigid part about B's origin (6,) [N, N m]:
        inertial force and moment minus gravity and thrust (Sec. 2;
        compiled: :func:`._free_kernels.rigid_residual_kernel`)."""
        out = np.empty(6)
        T = _NO_THRUST if thrust is None else np.asarray(thrust, float)[:len(self.thrusters)]
        d, p = self._thrusters(len(T))
        _fk.rigid_residual_kernel(np.asarray(beta, float), np.asarray(betad, float),
                                  np.asarray(g_B, float), float(self.mass),
                                  np.asarray(self.cg, float), np.asarray(self.inertia, float),
                                  T, d, p, out)
        return out

    def _thrusters(self, n):
        """(directions, positions) (n, 3) of the first n thrusters, cached."""
        c = self.__dict__.get("_thr")
        if c is None or c[0].shape[0] != n:
            ths = self.thrusters[:n]
            c = (np.array([np.asarray(t.direction, float) for t in ths]).reshape(-1, 3),
                 np.array([np.asarray(t.position, float) for t in ths]).reshape(-1, 3))
            object.__setattr__(self, "_thr", c)
        return c


@dataclass(frozen=True)
class FreeFlightSpec:
    """The ``free_flight`` block: world ('ENU' | 'NED'), initial position
    (3,) [m, world], quaternion (4,) wxyz B -> world, velocity (3,) [m/s, B]
    (None: not given, -freestream of an aero model, else zero),
    angular_velocity (3,) [rad/s, B]."""

    world: str = "ENU"
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    velocity: np.ndarray = None
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class FlightState:
    """Read-out of B's motion: position (3,) [m, world], quaternion (4,)
    [wxyz, B -> world], velocity (3,) [m/s, B], angular_velocity (3,)
    [rad/s, B], acceleration (3,) [m/s^2, B: inertial acceleration of B's
    origin, v' + w x v], angular_acceleration (3,) [rad/s^2, B]."""

    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def rotation(self) -> np.ndarray:
        """R (3, 3), world = R @ B."""
        return quat_to_matrix(self.quaternion)


@dataclass(frozen=True)
class BodyStep:
    """The body part of the integrator state (StepState.flight): p (3,)
    [m, world], zeta (4,) wxyz, beta (6,) [v, w] (B), betad (6,) their
    rates, b (6,) the generalized-alpha auxiliary rate (Sec. 4), betad_prev
    the previous step's rates."""

    p: np.ndarray
    zeta: np.ndarray
    beta: np.ndarray
    betad: np.ndarray
    b: np.ndarray
    #: the previous step's rates (the predictor's extrapolation; None after a reset)
    betad_prev: np.ndarray = None

    def flight_state(self) -> FlightState:
        v, w = self.beta[:3], self.beta[3:]
        return FlightState(self.p.copy(), self.zeta.copy(), v.copy(), w.copy(),
                           self.betad[:3] + _cross(w, v), self.betad[3:].copy())


# ----------------------------------------------------------------------
# node-level terms

def body_state(beta, betad, g_B) -> BodyState:
    """The BodyState the strain equations see (Sec. 1): w, alpha = w',
    a = v' + w x v, f0 = a - g_B (B components)."""
    v, w = beta[:3], beta[3:]
    a = betad[:3] + _cross(w, v)
    return BodyState(w.copy(), betad[3:].copy(), a, a - g_B)


def node_velocities(H, Hd, beta) -> np.ndarray:
    """(N, 4, 3) inertial velocities of the node rows, B components:
    V = e_0 v + w x H + H' (Sec. 6)."""
    V = np.cross(beta[3:][None, None, :], H) + Hd
    V[:, 0] += beta[:3]
    return V


def rigid_basis(H) -> np.ndarray:
    """Gamma (6, N, 4, 3): the node-row motion of the six rigid motions of
    B (unit translations along B's axes on the position rows, unit
    rotations e_k x h on every row), Sec. 2."""
    N = H.shape[0]
    G = np.zeros((6, N, 4, 3))
    for k in range(3):
        G[k, :, 0, k] = 1.0
        G[3 + k] = np.cross(np.eye(3)[k][None, None, :], H)
    return G


def rigid_project(H, Y) -> np.ndarray:
    """Gamma^T Y (6,): resultant force and moment about B's origin of node
    loads Y (N, 4, 3)."""
    # (np.cross: the residual's round-off as before, which the symmetric
    # lateral checks of the linear model sit close to; moment_sum sums in
    # another order)
    return np.concatenate([Y[:, 0].sum(axis=0), np.cross(H, Y).sum(axis=(0, 1))])


def mass_blocks(sys, st, rigid=None):
    """(M_FB (n_s, 6), M_BB (6, 6)): the coupling of the strain and body
    accelerations (Sec. 2, the paper's Sec. 2.6 names): M_FB[:, k] =
    J^T M Gamma_k, M_BB = Gamma^T M Gamma + the rigid part's spatial
    inertia (B's origin, B axes); M_BF = M_FB^T."""
    G = rigid_basis(st.H)
    MG = np.stack([sys.mass_times(G[k]) for k in range(6)])
    M_FB = np.stack([st.adjoint(MG[k]) for k in range(6)], axis=1)
    M_BB = np.einsum("inac,jnac->ij", G, MG)
    if rigid is not None:
        M_BB = M_BB + rigid.mass_matrix()
    return M_FB, 0.5 * (M_BB + M_BB.T)


# ----------------------------------------------------------------------
class FreeBody:
    """The free-flight half of a Transient: the body residual, the
    kinematics update and the read-outs (beam/transient.py calls it).

    sys: BeamSystem; rigid: RigidPart (None: massless hub); spec:
    FreeFlightSpec; g_world (3,) [m/s^2]."""

    def __init__(self, sys, rigid, spec, g_world):
        self.sys = sys
        self.rigid = rigid if rigid is not None else RigidPart()
        self.spec = spec
        self.g_world = np.asarray(g_world, float)
        self.thruster_names = tuple(t.name for t in self.rigid.thrusters)
        self.thrust = np.zeros(len(self.thruster_names))
        self.m_members = float(sys.Nw[:, 0].sum())
        self.m_total = self.m_members + self.rigid.mass

    # -- gravity in B (Sec. 3): the system's gravity attributes follow the
    # attitude of the evaluation (every Eq. 68 term then sees g_B)
    def rotation(self, zeta) -> np.ndarray:
        """R (3, 3) of the attitude zeta (wxyz): world = R @ B (the last
        one kept: an evaluation asks for it three times; do not modify)."""
        key = np.asarray(zeta, float).tolist()
        c = self.__dict__.get("_rot")
        if c is not None and c[0] == key:
            return c[1]
        R = np.empty((3, 3))
        _fk.attitude_matrix(np.array(key), R)
        self._rot = (key, R)
        return R

    def g_body(self, zeta) -> np.ndarray:
        R = self.rotation(zeta)
        g = self.g_world
        # R^T g_w, column by column
        return R[0] * g[0] + R[1] * g[1] + R[2] * g[2]

    def set_gravity(self, g_B):
        sys = self.sys
        g = np.asarray(g_B, float)
        if not np.array_equal(g, sys.g):
            sys.g = g.copy()
            sys.f_gravity = sys.Nw[:, :, None] * g[None, None, :]

    # -- kinematics (Sec. 4)
    @staticmethod
    def advance(s: BodyStep, beta1, h):
        """(zeta_{n+1}, p_{n+1}) from the step's start and the end velocity
        (compiled: :func:`._free_kernels.advance_kernel`)."""
        z1, p1 = np.empty(4), np.empty(3)
        _fk.advance_kernel(np.asarray(s.zeta, float), np.asarray(s.p, float),
                           np.asarray(s.beta, float), np.asarray(beta1, float), float(h), z1, p1)
        return z1, p1

    def rigid_residual(self, beta, betad, g_B):
        return self.rigid.residual(beta, betad, g_B, self.thrust)

    def body_rows(self, H, f, inert, beta, betad, g_B):
        """r_B (6,) and its force scale from the last residual's node loads
        (N, 4, 3) (f applied incl. gravity and air, inert = M (H'' + H_b);
        compiled: :func:`._free_kernels.body_rows_kernel`)."""
        rp = self.rigid
        c = self.__dict__.get("_rigid_args")
        if c is None:
            c = self._rigid_args = (float(rp.mass), np.asarray(rp.cg, float),
                                    np.ascontiguousarray(rp.inertia, float))
        T = np.asarray(self.thrust, float)[:len(rp.thrusters)]
        d, p = rp._thrusters(len(T))
        rB = np.empty(6)
        big = _fk.body_rows_kernel(H, f, inert, np.asarray(beta, float), np.asarray(betad, float),
                                   np.asarray(g_B, float), *c, T, d, p, rB)
        return rB, big

    # -- read-outs (Sec. 6)
    def momentum(self, st, Hd, s: BodyStep):
        """(linear (3,) [kg m/s], angular (3,) [kg m^2/s] about the world
        origin), world frame, of everything."""
        H = st.H
        V = node_velocities(H, Hd, s.beta)
        MV = self.sys.mass_times(V)
        P = MV[:, 0].sum(axis=0)
        hB = np.cross(H, MV).sum(axis=(0, 1))
        rp = self.rigid
        v, w = s.beta[:3], s.beta[3:]
        vc = v + np.cross(w, rp.cg)
        P = P + rp.mass * vc
        hB = hB + rp.mass * np.cross(rp.cg, vc) + np.asarray(rp.inertia) @ w
        R = quat_to_matrix(s.zeta)
        Pw = R @ P
        return Pw, R @ hB + np.cross(s.p, Pw)

    def energy(self, st, Hd, q, s: BodyStep):
        """dict kinetic (rigid motion included), strain, gravity (world
        potential) and total [J]."""
        sys = self.sys
        V = node_velocities(st.H, Hd, s.beta)
        T = 0.5 * float(np.sum(V * sys.mass_times(V)))
        rp = self.rigid
        v, w = s.beta[:3], s.beta[3:]
        vc = v + np.cross(w, rp.cg)
        T += 0.5 * rp.mass * float(vc @ vc) + 0.5 * float(w @ np.asarray(rp.inertia) @ w)
        U = sys.strain_energy(q)
        g_B = self.g_body(s.zeta)
        S = np.einsum("na,nac->c", sys.Nw, st.H) + rp.mass * np.asarray(rp.cg, float)
        Vg = -float(g_B @ S) - self.m_total * float(self.g_world @ s.p)
        return dict(kinetic=T, strain=U, gravity=Vg, total=T + U + Vg)

    # -- the member trees (Sec. 5): J of a node is zero outside the strain
    # columns of its own tree, and the mass couples the nodes of one element
    def groups(self, strip_nodes=None):
        """[(nodes, strain columns, strips, M4 block)] per member tree (root
        node), cached: the strips are the indices into ``strip_nodes`` (the
        aero model's strip nodes) of the tree's nodes; the M4 block the
        tree's rows of the node mass (CSR).  One group of everything when
        the mass couples two trees."""
        g = self.__dict__.get("_groups")
        if g is None:
            sys = self.sys
            kin, model = sys.kin, sys.model
            gr = np.asarray(kin.group_root)
            sn = np.zeros(0, int) if strip_nodes is None else np.asarray(strip_nodes, int)
            M4 = sys.M4.tocsr()
            g, covered = [], 0
            for r in np.unique(gr):
                nodes = np.flatnonzero(gr == r)
                els = np.flatnonzero(gr[np.asarray(model.elem_mid)] == r)
                cols = (4 * els[:, None] + np.arange(4)[None, :]).ravel()
                rows = (4 * nodes[:, None] + np.arange(4)[None, :]).ravel()
                Mg = M4[rows][:, rows].tocsr()
                covered += abs(Mg).sum()
                g.append((nodes, cols, np.flatnonzero(gr[sn] == r), Mg))
            if not np.isclose(covered, abs(M4).sum(), rtol=1e-14, atol=0.0):
                g = [(np.arange(sys.N), np.arange(sys.ns), np.arange(sn.size), M4)]
            self._groups = g
        return g

    # -- the strain-strain block of the iteration matrix at g_B and the
    # body state of the iterate (as Transient._tangent), with the body
    # rows' strain columns
    def strain_block(self, st2, J, Hd, loads, t, bs, bp, gp, Y):
        """(S (n_s, n_s), Bq (6, n_s)): beta' M_FF + gamma' C + K - dR_ext/d
        eps + the centrifugal/Euler stiffness + gamma' times the gyroscopic
        matrix (Sec. 5), and the body rows' strain columns, the consistent
        increment dA = J (beta' + P^T + 2 gamma' Omega^T) projected by the
        rigid motions plus the moment arm J x Y (Y = inert - f, the node
        loads of the iterate).  The mass terms in one product per member
        tree: J^T M dA."""
        sys = self.sys
        ns = sys.ns
        _, dR, _ = sys.external_force(st2, loads, t, tangent=True)
        S = sys.K - dR
        if sys.has_damping:
            S += gp * sys.C
        S += st2.hessian_contract(sys.mass_times(body_accel(bs, st2.H, Hd)))
        X = bp * np.eye(3) + bs.P + 2.0 * gp * bs.Omega
        Bq = np.zeros((6, ns))
        H = st2.H
        for nodes, cols, _, Mg in self.groups():
            nc = len(cols)
            Jg = J[nodes][..., cols]                                 # (Ng, 4, 3, nc)
            dA = np.matmul(X, Jg.reshape(-1, 3, nc))                  # X_bc J_cs
            MdA = (Mg @ dA.reshape(-1, 3 * nc)).reshape(len(nodes), 4, 3, nc)
            S[np.ix_(cols, cols)] += Jg.reshape(-1, nc).T @ MdA.reshape(-1, nc)
            Bq[:3, cols] = MdA[:, 0].sum(axis=0)
            C = np.tensordot(Jg, Y[nodes], axes=([0, 1], [0, 1]))   # (3, nc, 3): J_j Y_k
            Bq[3:, cols] = (moment_sum(H[nodes], MdA)
                            + np.stack([C[1, :, 2] - C[2, :, 1], C[2, :, 0] - C[0, :, 2],
                                        C[0, :, 1] - C[1, :, 0]]))
        return S, Bq
