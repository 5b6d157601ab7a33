"""The compiled equation-of-motion path (beam/_eom_kernels.py): the one
residual, the factored solves, the compiled Newton loop and the reuse of
its last evaluation by the flight outputs.

The references here are independent of the kernels: dense linear algebra
(numpy.linalg.solve), the residual assembled from its parts by the dense
Jacobian J_he (docs/theory/equations-of-motion.md: r = J^T (M H'' - f) + K (q - eps0)
+ C qd), and the same stepper with its compiled loop bypassed.
"""

import numpy as np
import pytest

from strainbeam_ros.beam import _eom_kernels as eom
from strainbeam_ros.beam.body_motion import BodyMotion, body_accel
from strainbeam_ros.beam.loads import LoadSet, PointLoad, Signal
from strainbeam_ros.beam.transient import Transient, _factor

from beams import cantilever, section


def _spd(n, rng):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("symmetric", [True, False])
def test_factored_solve_matches_dense_solve(symmetric):
    """lu_solve_kernel on the factors _factor makes (Cholesky for a
    symmetric positive definite matrix, LU otherwise) solves A x = b to
    round-off: residual below 1e-12 relative (condition number ~10)."""
    rng = np.random.default_rng(1)
    n = 37
    A = _spd(n, rng) if symmetric else _spd(n, rng) + rng.normal(size=(n, n))
    fac = _factor(A.copy(), symmetric=symmetric)
    assert fac[2] == (1 if symmetric else 2)      # LU of the transposed view
    b = rng.normal(size=n)
    if not symmetric:
        # a Fortran-ordered matrix is factored as it is (kind 0)
        fac0 = _factor(np.asfortranarray(A), symmetric=False)
        assert fac0[2] == 0
        x0 = np.empty(n)
        eom.lu_solve_kernel(*fac0, b, x0)
        np.testing.assert_allclose(x0, np.linalg.solve(A, b), rtol=0,
                                   atol=1e-12 * np.abs(x0).max())
    x = np.empty(n)
    eom.lu_solve_kernel(*fac, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-12 * np.abs(x).max())


def test_indefinite_symmetric_matrix_falls_back_to_lu():
    """A symmetric matrix that is not positive definite (a buckled
    tangent) gets LU with pivoting, still solved exactly."""
    rng = np.random.default_rng(2)
    n = 20
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    A = Q @ np.diag(np.linspace(-3.0, 5.0, n) + 0.05) @ Q.T
    fac = _factor(A.copy(), symmetric=True)
    assert fac[2] == 2
    b = rng.normal(size=n)
    x = np.empty(n)
    eom.lu_solve_kernel(*fac, b, x)
    np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-10)


def _moving_case():
    model = cantilever(8, gravity=(0, 0, -9.81), sec=section(damping=1e-3))
    loads = LoadSet([PointLoad(model.stations["tip"].node, np.array([0.0, 3.0, 20.0]),
                               np.array([0.5, 0.0, 0.0]), signal=Signal("sine", omega=20.0)),
                     PointLoad(model.stations["mid"].node, np.array([0.0, 0.0, 5.0]),
                               np.array([0.0, 0.2, 0.0]), follower=True)])
    return model, loads


def test_residual_equals_dense_assembly():
    """The compiled residual at an arbitrary moving state equals
    J^T (M (J qdd + J' qd + H_b) - f) + K (q - eps0) + C qd assembled with
    the dense J_he, the scipy sparse mass M4 and the node load matrix
    (dead and follower forces and moments, gravity, body motion)."""
    model, loads = _moving_case()
    sim = Transient(model, loads)
    sim.set_body_motion((0.3, -0.2, 0.1), (1.0, 0.5, -0.2), (0.0, 2.0, 9.0))
    rng = np.random.default_rng(3)
    ns = sim.sys.ns
    q = sim.sys.eps0 + rng.normal(size=ns) * 0.05
    v = rng.normal(size=ns)
    qdd = rng.normal(size=ns) * 10
    t = 0.037
    st, r, _ = sim._residual(q, v, qdd, t)
    sys = sim.sys
    st1 = sys.kin.evaluate(q.reshape(-1, 4), order=1, direction=v.reshape(-1, 4))
    J = st1.J_flat()
    Hd = (J @ v).reshape(-1, 4, 3)
    acc = (J @ qdd).reshape(-1, 4, 3) + st1.accel_quadratic(Hdot=Hd)
    acc = acc + body_accel(sim.body_state(t), st1.H, Hd)
    f, _ = sys.node_load_matrix(st1, loads, t)
    inert = (sys.M4 @ acc.reshape(-1, 3)).reshape(-1, 4, 3)
    ref = J.T @ (inert - f).ravel() + sys.K @ (q - sys.eps0) + sys.C @ v
    np.testing.assert_allclose(r, ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    np.testing.assert_allclose(st.H, st1.H, rtol=0, atol=1e-15)


def test_compiled_loop_matches_python_loop():
    """The compiled Newton loop of an unconstrained structural model and
    the stepper's Python loop (the one constrained and aeroelastic models
    take) are the same iteration: 300 steps of a damped beam under gravity,
    a sine tip force and moment and a follower load (LU tangents), and of
    one under dead loads only (Cholesky), agree to round-off (1e-12 of the
    strain range; the iteration counts are equal)."""
    model, loads = _moving_case()
    tip = model.stations["tip"].node
    dead = LoadSet([PointLoad(tip, np.array([0.0, 0.0, 30.0]), np.zeros(3),
                              signal=Signal("sine", omega=20.0))])
    for case in (loads, dead):
        fast = Transient(model, case, rho_inf=0.8)
        slow = Transient(model, case, rho_inf=0.8)
        slow._COMPILED_LOOP = False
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


def test_outputs_reuse_the_last_evaluation():
    """Transient.outputs() after a step takes the step's final residual
    terms when the step ended on a residual evaluation; the readings equal
    those of a fresh evaluation at the same state (round-off), and a
    changed load set at the same time is not served from the cache."""
    model, loads = _moving_case()
    sim = Transient(model, loads)
    sim.set_body_motion((0.3, 0.0, 0.1), (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    for _ in range(30):
        sim.step(1e-3)
    hits = 0
    for _ in range(30):
        sim.step(1e-3)
        cached = sim._balance_cache is not None
        a = sim.outputs()
        sim._balance_cache = None
        b = sim.outputs()
        hits += cached
        np.testing.assert_allclose(a.root_force, b.root_force, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(a.root_moment, b.root_moment, rtol=1e-13, atol=1e-12)
    assert hits > 0
    before = sim.outputs().root_force.copy()
    sim.loads = LoadSet()
    after = sim.outputs().root_force
    assert np.abs(after - before).max() > 1.0          # the 20 N tip load is gone


def test_compiled_loop_reports_nonfinite_residual():
    """A NaN load reaches the compiled loop as a non-finite residual: the
    step fails with SolverError after the substep retries and the state
    is left at the last good step."""
    from strainbeam_ros.errors import SolverError
    model, _ = _moving_case()
    tip = model.stations["tip"].node
    sim = Transient(model, LoadSet([PointLoad(tip, np.array([0.0, 0.0, 1.0]), np.zeros(3))]))
    sim.step(1e-3)
    q = sim.q.copy()
    sim.loads = LoadSet([PointLoad(tip, np.array([0.0, 0.0, np.nan]), np.zeros(3))])
    with pytest.raises(SolverError):
        sim.step(1e-3)
    np.testing.assert_array_equal(sim.q, q)


def test_cholesky_used_only_for_symmetric_tangents():
    """The stepper factors by Cholesky when its iteration matrix is
    symmetric by construction (dead forces, no body motion) and by LU
    when follower loads or a rotating body make it unsymmetric."""
    model = cantilever(6)
    tip = model.stations["tip"].node
    dead = Transient(model, LoadSet([PointLoad(tip, np.array([0.0, 0.0, 5.0]), np.zeros(3))]))
    dead.step(1e-3)
    assert dead._lu[2] == 1
    fol = Transient(model, LoadSet([PointLoad(tip, np.array([0.0, 0.0, 5.0]), np.zeros(3),
                                              follower=True)]))
    fol.step(1e-3)
    assert fol._lu[2] == 2
    rot = Transient(model, LoadSet(body_motion=BodyMotion((0.0, 0.0, 2.0))))
    rot.step(1e-3)
    assert rot._lu[2] == 2


@pytest.mark.parametrize("block_diagonal", [True, False])
def test_condensed_inflow_solve_matches_the_coupled_matrix(block_diagonal):
    """The aeroelastic iteration matrix [[S, -G], [-W, D]] solved by
    eliminating the inflow states (D block diagonal, one N x N block per
    strip) equals numpy's solve of the whole matrix; a D with coupling
    between strips is factored whole."""
    from strainbeam_ros.beam.transient import _CondensedInflow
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
    fac = _CondensedInflow.factor(S, G, W, D, N)
    assert isinstance(fac, _CondensedInflow) == block_diagonal
    T = np.block([[S, -G], [-W, D]])
    b = rng.normal(size=ns + n * N)
    from strainbeam_ros.beam.transient import _solve
    x = _solve(fac, b)
    np.testing.assert_allclose(x, np.linalg.solve(T, b), rtol=0, atol=1e-12 * np.abs(x).max())
