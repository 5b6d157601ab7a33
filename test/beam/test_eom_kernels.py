"""The compiled equation-of-motion path (beam/_eom_kernels.py) through its
public faces: the one residual (``Transient.residual``, ``balance``), the
factored solves (beam/linalg.py), the compiled Newton loop against the
Python loop (``Transient.compiled_loop``) under the Newton policy
(beam/newton.py), and the reuse of the last evaluation by the flight
outputs.

The references here are independent of the kernels: dense linear algebra
(numpy.linalg.solve), the residual assembled from its parts by the dense
Jacobian J_he (docs/theory/equations-of-motion.md: r = J^T (M H'' - f) + K (q - eps0)
+ C qd), and the same stepper with its compiled loop switched off.
"""

import dataclasses

import numpy as np
import pytest

from strainbeam_ros.beam import linalg
from strainbeam_ros.beam.body_motion import BodyMotion, body_accel
from strainbeam_ros.beam.loads import LoadSet, PointLoad, Signal
from strainbeam_ros.beam.newton import NewtonPolicy
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.errors import SolverError

from beams import cantilever, section


def _spd(n, rng):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


def _assert_solves(fac, A, b):
    """linalg.solve with ``fac`` equals numpy's solve of A x = b to
    round-off (1e-12 of |x|; condition numbers ~10), and so does the
    version writing into ``out``."""
    ref = np.linalg.solve(A, b)
    x = linalg.solve(fac, b)
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    out = np.full_like(b, np.nan)
    assert linalg.solve(fac, b, out=out) is out
    np.testing.assert_array_equal(out, x)


@pytest.mark.parametrize("symmetric", [True, False])
def test_factored_solve_matches_dense_solve(symmetric):
    """linalg.factor (Cholesky for a symmetric positive definite matrix,
    LU otherwise) and linalg.solve solve A x = b to round-off, for a
    C-ordered matrix (factored in place on its transposed view) and a
    Fortran-ordered one alike."""
    rng = np.random.default_rng(1)
    n = 37
    A = _spd(n, rng) if symmetric else _spd(n, rng) + rng.normal(size=(n, n))
    b = rng.normal(size=n)
    fac = linalg.factor(A.copy(), symmetric=symmetric)
    assert fac.method == ("cholesky" if symmetric else "lu")
    _assert_solves(fac, A, b)
    if not symmetric:
        fac_f = linalg.factor(np.asfortranarray(A), symmetric=False)
        assert fac_f.method == "lu"
        _assert_solves(fac_f, A, b)


def test_indefinite_symmetric_matrix_falls_back_to_lu():
    """A symmetric matrix that is not positive definite (a buckled
    tangent) gets LU with pivoting, still solved exactly."""
    rng = np.random.default_rng(2)
    n = 20
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    A = Q @ np.diag(np.linspace(-3.0, 5.0, n) + 0.05) @ Q.T
    fac = linalg.factor(A.copy(), symmetric=True)
    assert fac.method == "lu"
    b = rng.normal(size=n)
    x = linalg.solve(fac, b)
    np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-10)


def test_static_correction_is_minus_the_solve_and_refuses_singular():
    """linalg.solve_correction(T, r) = -T^-1 r (numpy's solve, round-off)
    and None for a singular T."""
    rng = np.random.default_rng(5)
    n = 15
    T = _spd(n, rng) + rng.normal(size=(n, n))
    r = rng.normal(size=n)
    d = linalg.solve_correction(T.copy(), r)
    ref = -np.linalg.solve(T, r)
    np.testing.assert_allclose(d, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    T[:, 3] = 0.0
    assert linalg.solve_correction(T, r) is None


def _moving_case():
    model = cantilever(8, gravity=(0, 0, -9.81), sec=section(damping=1e-3))
    loads = LoadSet([PointLoad(model.stations["tip"].node, np.array([0.0, 3.0, 20.0]),
                               np.array([0.5, 0.0, 0.0]), signal=Signal("sine", omega=20.0)),
                     PointLoad(model.stations["mid"].node, np.array([0.0, 0.0, 5.0]),
                               np.array([0.0, 0.2, 0.0]), follower=True)])
    return model, loads


def _dense_terms(sim, q, v, qdd, t):
    """(H, acc, f, inert, r) assembled with the dense J_he, the scipy
    sparse mass M4, the node load matrix and body_accel."""
    sys = sim.sys
    st1 = sys.kin.evaluate(q.reshape(-1, 4), order=1, direction=v.reshape(-1, 4))
    J = st1.J_flat()
    Hd = (J @ v).reshape(-1, 4, 3)
    acc = (J @ qdd).reshape(-1, 4, 3) + st1.accel_quadratic(Hdot=Hd)
    acc = acc + body_accel(sim.body_state(t), st1.H, Hd)
    f, _ = sys.node_load_matrix(st1, sim.loads, t)
    inert = (sys.M4 @ acc.reshape(-1, 3)).reshape(-1, 4, 3)
    r = J.T @ (inert - f).ravel() + sys.K @ (q - sys.eps0) + sys.C @ v
    return st1.H, acc, f, inert, r


def test_residual_equals_dense_assembly():
    """The compiled residual at an arbitrary moving state equals
    J^T (M (J qdd + J' qd + H_b) - f) + K (q - eps0) + C qd assembled with
    the dense J_he, the scipy sparse mass M4 and the node load matrix
    (dead and follower forces and moments, gravity, body motion); its
    scale is the largest nodal force component (|M H''|, |f|, |K (q -
    eps0) + C qd|)."""
    model, loads = _moving_case()
    sim = Transient(model, loads)
    sim.set_body_motion((0.3, -0.2, 0.1), (1.0, 0.5, -0.2), (0.0, 2.0, 9.0))
    rng = np.random.default_rng(3)
    ns = sim.sys.ns
    q = sim.sys.eps0 + rng.normal(size=ns) * 0.05
    v = rng.normal(size=ns)
    qdd = rng.normal(size=ns) * 10
    t = 0.037
    r, scale = sim.residual(q, v, qdd, t)
    _, _, f, inert, ref = _dense_terms(sim, q, v, qdd, t)
    np.testing.assert_allclose(r, ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    sys = sim.sys
    fel = sys.K @ (q - sys.eps0) + sys.C @ v
    assert scale == pytest.approx(max(np.abs(inert).max(), np.abs(f).max(),
                                      np.abs(fel).max()), rel=1e-12)


def test_balance_of_a_reset_state_is_the_dense_equilibrium():
    """After reset to a moving state the stepper's balance() terms equal
    the dense assembly at (q, v, qdd) with its consistent accelerations
    (node positions, accelerations with the body motion, loads, inertia),
    and those accelerations satisfy Eq. 68: |r| below 1e-10 of the force
    scale (a dense solve's round-off)."""
    model, loads = _moving_case()
    sim = Transient(model, loads)
    sim.set_body_motion((0.3, -0.2, 0.1), (1.0, 0.5, -0.2), (0.0, 2.0, 9.0))
    rng = np.random.default_rng(6)
    ns = sim.sys.ns
    sim.reset(eps=(sim.sys.eps0 + rng.normal(size=ns) * 0.05).reshape(-1, 4),
              eps_dot=rng.normal(size=ns).reshape(-1, 4))
    st, Hd, acc, f, inert = sim.balance()
    H, acc_d, f_d, inert_d, r = _dense_terms(sim, sim.q, sim.v, sim.qdd, sim.t)
    np.testing.assert_allclose(st.H, H, rtol=0, atol=1e-15)
    for got, ref in ((acc, acc_d), (f, f_d), (inert, inert_d)):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    assert np.abs(r).max() < 1e-10 * np.abs(inert_d).max()


@pytest.mark.parametrize("policy", [NewtonPolicy(),
                                    NewtonPolicy(refresh_rate=0.1, accept_rate=0.05,
                                                 accept_margin=0.3)])
def test_compiled_loop_matches_python_loop(policy):
    """The compiled Newton loop of an unconstrained structural model and
    the stepper's Python loop (the one constrained and aeroelastic models
    take) are the same iteration under the same Newton policy (the default
    one and a stricter one, whose constants reach the compiled loop as
    arguments): 300 steps of a damped beam under gravity, a sine tip
    force and moment and a follower load (LU tangents), and of one under
    dead loads only (Cholesky), agree to round-off (1e-12 of the strain
    range; the iteration counts and factorizations are equal)."""
    model, loads = _moving_case()
    tip = model.stations["tip"].node
    dead = LoadSet([PointLoad(tip, np.array([0.0, 0.0, 30.0]), np.zeros(3),
                              signal=Signal("sine", omega=20.0))])
    counts = []
    for case in (loads, dead):
        fast = Transient(model, case, rho_inf=0.8)
        slow = Transient(model, case, rho_inf=0.8)
        fast.policy = slow.policy = policy
        slow.compiled_loop = False
        its_f, its_s = [], []
        for _ in range(300):
            fast.step(1e-3)
            slow.step(1e-3)
            its_f.append(fast.stats["iterations"])
            its_s.append(slow.stats["iterations"])
        assert its_f == its_s
        assert fast.stats["factorizations"] == slow.stats["factorizations"] > 1
        span = np.abs(fast.q - fast.sys.eps0).max()
        assert span > 1e-3
        np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12 * span)
        np.testing.assert_allclose(fast.v, slow.v, rtol=0, atol=1e-10 * np.abs(fast.v).max())
        counts.append((sum(its_f), fast.stats["factorizations"]))
    if policy != NewtonPolicy():
        # the stricter policy did change the iteration (else the comparison
        # above would not show that the kernel reads it)
        default = []
        for case in (loads, dead):
            sim = Transient(model, case, rho_inf=0.8)
            for _ in range(300):
                sim.step(1e-3)
                default.append(sim.stats["iterations"])
        assert sum(c[0] for c in counts) != sum(default)


def test_outputs_reuse_the_last_evaluation():
    """Transient.outputs() after a step takes the step's final residual
    terms when the step was accepted on its residual (stats['acceptance']
    'residual'); the readings equal those of a fresh evaluation at the
    same state (round-off; reassigning the state forgets the cache), and a
    changed body motion at the same time (set_body_motion applies at once)
    is not served from the cache; a load set given to set_inputs waits for
    the next step."""
    model, loads = _moving_case()
    sim = Transient(model, loads)
    sim.set_body_motion((0.3, 0.0, 0.1), (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    for _ in range(30):
        sim.step(1e-3)
    hits = 0
    for _ in range(30):
        sim.step(1e-3)
        hits += sim.stats["acceptance"] == "residual"
        a = sim.outputs()
        sim.state = dataclasses.replace(sim.state)
        b = sim.outputs()
        np.testing.assert_allclose(a.root_force, b.root_force, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(a.root_moment, b.root_moment, rtol=1e-13, atol=1e-12)
    assert hits > 0
    before = sim.outputs().root_force.copy()
    sim.set_inputs(loads=LoadSet())                    # pending: not this state's
    np.testing.assert_array_equal(sim.outputs().root_force, before)
    # B accelerating at 10 g instead of 1 g (rotation kept): ~0.1 kg x 9 g
    sim.set_body_motion((0.3, 0.0, 0.1), (0.0, 0.0, 0.0), (0.0, 0.0, 10 * 9.81))
    after = sim.outputs().root_force
    assert np.abs(after - before).max() > 1.0


def test_compiled_loop_reports_nonfinite_residual():
    """A NaN load reaches the compiled loop as a non-finite residual: the
    step fails with SolverError after the substep retries and the state
    is left at the last good step (the same StepState)."""
    model, _ = _moving_case()
    tip = model.stations["tip"].node
    sim = Transient(model, LoadSet([PointLoad(tip, np.array([0.0, 0.0, 1.0]), np.zeros(3))]))
    sim.step(1e-3)
    state = sim.state
    q, t = sim.q.copy(), sim.t
    sim.set_inputs(loads=LoadSet([PointLoad(tip, np.array([0.0, 0.0, np.nan]), np.zeros(3))]))
    with pytest.raises(SolverError):
        sim.step(1e-3)
    assert sim.state is state and sim.t == t
    np.testing.assert_array_equal(sim.q, q)


def test_cholesky_used_only_for_symmetric_tangents():
    """The stepper factors by Cholesky when its iteration matrix is
    symmetric by construction (dead forces, no body motion) and by LU
    when follower loads or a rotating body make it unsymmetric."""
    model = cantilever(6)
    tip = model.stations["tip"].node
    dead = Transient(model, LoadSet([PointLoad(tip, np.array([0.0, 0.0, 5.0]), np.zeros(3))]))
    dead.step(1e-3)
    assert dead.stats["factor_method"] == "cholesky"
    fol = Transient(model, LoadSet([PointLoad(tip, np.array([0.0, 0.0, 5.0]), np.zeros(3),
                                              follower=True)]))
    fol.step(1e-3)
    assert fol.stats["factor_method"] == "lu"
    rot = Transient(model, LoadSet(body_motion=BodyMotion((0.0, 0.0, 2.0))))
    rot.step(1e-3)
    assert rot.stats["factor_method"] == "lu"


@pytest.mark.parametrize("block_diagonal", [True, False])
def test_condensed_inflow_solve_matches_the_coupled_matrix(block_diagonal):
    """The aeroelastic iteration matrix [[S, -G], [-W, D]] solved by
    eliminating the inflow states (D block diagonal, one N x N block per
    strip) equals numpy's solve of the whole matrix; a D with coupling
    between strips is factored whole."""
    rng = np.random.default_rng(4)
    ns, n, N = 12, 5, 3
    S = _spd(ns, rng) + rng.normal(size=(ns, ns))
    G = rng.normal(size=(ns, n * N))
    W = rng.normal(size=(n * N, ns))
    D = np.zeros((n * N, n * N))
    for i in range(n):
        D[i * N:(i + 1) * N, i * N:(i + 1) * N] = 10 * np.eye(N) + rng.normal(size=(N, N))
    if not block_diagonal:
        D[0, -1] = 0.5
    fac = linalg.CondensedInflow.factor(S.copy(), G, W, D, N)
    assert isinstance(fac, linalg.CondensedInflow) == block_diagonal
    T = np.block([[S, -G], [-W, D]])
    b = rng.normal(size=ns + n * N)
    _assert_solves(fac, T, b)
