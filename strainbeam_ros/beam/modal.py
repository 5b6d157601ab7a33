"""Natural frequencies and mode shapes about a static equilibrium.

Linearizing Eq. 68 about a static state ``eps_s`` (at rest, so the
velocity terms vanish) gives ``M_FF(eps_s) x'' + K_t x = 0`` with the
tangent ``K_t = K - dR_ext/d eps`` (+ constraint curvature).  Constraints
are eliminated with a null-space basis ``Z`` of their Jacobian ``A``
(``x = Z q``), so the eigenproblem is ``Z^T K_t Z q = w^2 Z^T M_FF Z q``.
Follower loads make ``K_t`` non-symmetric; the general eigensolver is
then used and complex pairs are reported by their real frequency.

A singular ``M_FF`` (massless elements between lumped masses, as in stick
models condensed from finite elements) has infinite frequencies in the
directions ``Z`` that move no mass.  Those directions carry no inertia
(``M Z = 0``), so condensing them out statically (Guyan) is exact:
``K* = K_yy - K_yz K_zz^-1 K_zy`` on the massive directions ``Y``; the
finite frequencies follow from ``K* u = w^2 Y^T M Y u`` and their count is
reported (``finite_modes``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .body_motion import gyroscopic, quadratic_modes
from .static import StaticProblem, solve_static
from .system import BeamSystem


@dataclass
class ModalResult:
    """frequencies_hz (ascending, count), omega (rad/s), strain_shapes
    (count, n_e, 4), node_shapes (count, N, 3) body-frame position shapes
    (each normalized to unit largest node displacement), static (the
    StaticResult linearized about, or None for the undeformed state)."""

    frequencies_hz: np.ndarray
    omega: np.ndarray
    strain_shapes: np.ndarray
    node_shapes: np.ndarray
    static: object = None
    #: how many finite-frequency modes the model has (its inertial degrees
    #: of freedom after constraints); fewer than the strains when M_FF is
    #: singular
    finite_modes: int = 0
    #: strain directions that move no mass (infinite frequencies, dropped)
    massless_dofs: int = 0
    #: free models (free_flight block): the rigid-body modes' frequencies
    #: [Hz] as computed (zero up to round-off without air; six of them),
    #: reported apart from the elastic ``frequencies_hz``
    #: (docs/theory/free-flight.md Sec. 7); empty for a clamped model
    rigid_body_modes: np.ndarray = None
    #: body-DOF part (count, 6) of each elastic mode: [u (3) m, phi (3) rad]
    #: of B, with the same scaling as the strain shapes (free models)
    body_shapes: np.ndarray = None


def solve_modes(model, loads=None, count: int = 6, system: BeamSystem = None,
                static=None) -> ModalResult:
    """Lowest ``count`` modes of ``model``.

    ``loads`` None: about the undeformed (stress-free) state, without
    gravity (the undeformed state is not an equilibrium under gravity, so
    its load stiffness would not belong to any vibration about it).  A
    LoadSet (possibly empty): about the static equilibrium under those
    loads plus the model's gravity, with their load stiffness.
    ``static``: a StaticResult to linearize about instead of solving."""
    sys = system or BeamSystem(model)
    if getattr(model, "free_flight", None) is not None:
        return _free_modes(model, sys, loads, count, static)
    # a model with air loads vibrates about its static aeroelastic equilibrium
    has_load = loads is not None or sys.aero is not None
    if static is None and has_load:
        static = solve_static(model, loads, system=sys)
    eps = static.eps.ravel() if static is not None else sys.eps0.copy()
    lam = static.lam if static is not None else np.zeros(0)
    # structural modes: the air loads shape the equilibrium, their
    # stiffness belongs to the aeroelastic model (beam/flutter.py)
    prob = StaticProblem(sys, loads if has_load else None, aero=False)
    st = sys.kin.evaluate(eps.reshape(-1, 4), order=2)
    _, T, _, _ = prob.residual(eps, lam if lam.size else np.zeros(prob.cons.m),
                               1.0 if (has_load or static is not None) else 0.0)
    ns = sys.ns
    Kt = T[:ns, :ns]
    sys.require_mass("modal analysis")
    M = sys.M_FF(st)
    if prob.cons.m:
        _, A = prob.cons.evaluate(st)
        Z = sla.null_space(A)
        Kr, Mr = Z.T @ Kt @ Z, Z.T @ M @ Z
    else:
        Z = None
        Kr, Mr = Kt, M
    Zm = sys.mass_null_space(Mr)
    n_inf = Zm.shape[1]
    if n_inf:
        Y = sla.null_space(Zm.T)
        Kyy, Kyz = Y.T @ Kr @ Y, Y.T @ Kr @ Zm
        Kzy, Kzz = Zm.T @ Kr @ Y, Zm.T @ Kr @ Zm
        G = -np.linalg.solve(Kzz, Kzy)          # massless response to the massive ones
        Kc, Mc = Kyy + Kyz @ G, Y.T @ Mr @ Y
        back = Y + Zm @ G
    else:
        Kc, Mc, back = Kr, Mr, None
    n_fin = Kc.shape[0]
    count = int(min(count, n_fin))
    symmetric = np.allclose(Kc, Kc.T, rtol=1e-9, atol=1e-12 * np.abs(Kc).max())
    # a rotating body frame (loads.body_motion): gyroscopic matrix, so a
    # quadratic eigenproblem (beam/body_motion.py); its stiffness is in Kt.
    # It moves no massless direction (G Z = 0, as M J Z = 0), so the static
    # condensation above stays exact.
    Gr = None
    if prob.body is not None and prob.body.rotating:
        Gr = gyroscopic(sys, st, prob.body)
        Gr = Gr if Z is None else Z.T @ Gr @ Z
        if back is not None:
            Gr = Y.T @ Gr @ Y
    if Gr is not None:
        omega, vec = quadratic_modes(Kc, Gr, Mc, count)
        count = omega.size
        w2 = omega * np.abs(omega)
    elif symmetric:
        # all eigenpairs, then the lowest: the subset driver loses accuracy
        # when M_FF is badly conditioned (nearly massless sections)
        w2, vec = sla.eigh(0.5 * (Kc + Kc.T), 0.5 * (Mc + Mc.T))
        w2, vec = w2[:count], vec[:, :count]
    else:
        w2, vec = sla.eig(Kc, Mc)
        order = np.argsort(np.abs(w2))
        w2, vec = w2[order][:count], vec[:, order][:, :count]
        w2, vec = w2.real, vec.real
    if back is not None:
        vec = back @ vec
    if Gr is None:
        omega = np.sqrt(np.abs(w2)) * np.sign(w2)
    x = vec if Z is None else Z @ vec
    Jp = st.J[:, 0].reshape(sys.N, 3, ns)
    nodes = np.einsum("ncs,sk->knc", Jp, x)
    scale = np.abs(nodes).reshape(count, -1).max(axis=1)
    scale[scale == 0] = 1.0
    # sign convention: largest node component positive
    big = np.abs(nodes.reshape(count, -1)).argmax(axis=1)
    sign = np.sign(nodes.reshape(count, -1)[np.arange(count), big])
    sign[sign == 0] = 1.0
    f = sign / scale
    return ModalResult(omega / (2 * np.pi), omega, (x * f).T.reshape(count, -1, 4),
                       nodes * f[:, None, None], static, finite_modes=n_fin,
                       massless_dofs=n_inf)


#: rigid-body modes of a free model without air (docs/theory/free-flight.md Sec. 7)
N_RIGID = 6


def _free_modes(model, sys, loads, count, static):
    """Modes of a free model (free_flight block) without air, about its
    undeformed state (or ``static``'s strains): the free-fall state, where
    uniform gravity and the rigid acceleration cancel (no load stiffness).
    The body DOFs x_B = [u, phi] join the strains; the linearization is

        [[M_FF, M_FB], [M_BF, M_BB]] [q; x_B]'' + [[K, 0], [0, 0]] [q; x_B] = 0

    (docs/theory/free-flight.md Sec. 7), solved as one symmetric pencil:
    its six lowest eigenvalues are the rigid-body modes (zero up to
    round-off), the rest the elastic ones."""
    from ..errors import ModelError
    from .free_flight import mass_blocks
    if loads is not None and (loads.point or loads.distributed):
        raise ModelError(model.source, "free_flight",
                         "modes of a free model are about its free-fall state: applied "
                         "loads are not supported (air and trim: flight modes)")
    eps = static.eps.ravel() if static is not None else sys.eps0.copy()
    st = sys.kin.evaluate(eps.reshape(-1, 4), order=2)
    ns = sys.ns
    M_FB, M_BB = mass_blocks(sys, st, model.body)
    M = np.block([[sys.M_FF(st), M_FB], [M_FB.T, M_BB]])
    if not np.all(np.linalg.eigvalsh(M_BB) > 1e-12 * max(np.abs(M_BB).max(), 1e-300)):
        raise ModelError(model.source, "body",
                         "the free model's rigid-body inertia is singular (no mass or "
                         "inertia about some axis): it has no modes")
    K = np.zeros((ns + 6, ns + 6))
    K[:ns, :ns] = sys.K
    # the whole pencil: its six lowest are the rigid-body modes (reported
    # as computed, a check of the coupling: a wrong M_FB/M_BB gives them
    # stiffness)
    d = np.sqrt(np.maximum(np.abs(np.diag(M)), 1e-300))
    w2 = np.sort(sla.eigvalsh(K / np.outer(d, d), M / np.outer(d, d)))
    rigid = np.sqrt(np.abs(w2[:N_RIGID])) * np.sign(w2[:N_RIGID]) / (2 * np.pi)
    # the elastic ones from the pencil with the body DOFs condensed out:
    # exact, as they carry no stiffness (x_B'' = -M_BB^-1 M_BF q'')
    B = np.linalg.solve(M_BB, M_FB.T)
    Mc = sys.M_FF(st) - M_FB @ B
    w2, vec = sla.eigh(sys.K, 0.5 * (Mc + Mc.T))
    count = int(min(count, ns))
    om = np.sqrt(np.abs(w2)) * np.sign(w2)
    omega = om[:count]
    x = vec[:, :count]
    xb = -B @ x
    # node displacement: elastic part plus the rigid motion of B
    G = st.J[:, 0].reshape(sys.N, 3, ns)
    nodes = np.einsum("ncs,sk->knc", G, x)
    nodes = nodes + xb[:3].T[:, None, :] + np.cross(xb[3:].T[:, None, :], st.H[None, :, 0])
    scale = np.abs(nodes).reshape(count, -1).max(axis=1)
    scale[scale == 0] = 1.0
    big = np.abs(nodes.reshape(count, -1)).argmax(axis=1)
    sign = np.sign(nodes.reshape(count, -1)[np.arange(count), big])
    sign[sign == 0] = 1.0
    f = sign / scale
    return ModalResult(omega / (2 * np.pi), omega, (x * f).T.reshape(count, -1, 4),
                       nodes * f[:, None, None], static, finite_modes=ns,
                       massless_dofs=0, rigid_body_modes=rigid, body_shapes=(xb * f).T)
