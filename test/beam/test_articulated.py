"""The articulated (composite-body) factorization of the iteration matrix
(beam/articulated.py, docs/theory/time-integration.md Sec. 5): the O(n)
solve equals the dense solve of the same matrix to round-off on a chain and
on a branched tree, with lumped masses and the element mass off the
reference line, and the transient that uses it converges to the same
states as the dense path (within the Newton tolerance)."""

import numpy as np
import pytest

from beams import (LoadSet, LumpedMass, Model, Signal, Station, cantilever, member, rot_z,
                   section, tip_load)
from strainbeam_ros.beam import articulated as art
from strainbeam_ros.beam.body_motion import BodyMotion
from strainbeam_ros.beam.linalg import Factors, solve
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.beam.transient import Transient

# mass off the reference line with products of inertia, and damping: every
# block of the node mass and both element blocks are non-trivial
SEC = section(cg=(0.01, -0.02), products=(1e-6, 2e-6, 3e-6), damping=1e-3)


def _lumped(member_name, s, m, cg, inertia):
    return LumpedMass(member_name, s, m, np.asarray(cg, float), np.diag(inertia))


def chain():
    return cantilever(9, sec=SEC, lumped=[_lumped("wing", 0.5, 0.3, (0.02, 0.01, -0.03),
                                                  (1e-3, 2e-3, 3e-3)),
                                          _lumped("wing", 1.0, 0.1, (0.0, 0.05, 0.0),
                                                  (1e-4, 1e-4, 2e-4))])


def split():
    """A root member splitting into two branches at its tip (kinks), a
    third branch off mid-span, lumped masses on two of them."""
    return Model([member("root", 5, 0.5, sec=SEC),
                  member("front", 4, 0.5, sec=SEC, parent="root", s=0.5, axes=rot_z(0.3)),
                  member("rear", 3, 0.5, parent="root", s=0.5, axes=rot_z(-0.3)),
                  member("fin", 2, 0.2, parent="root", s=0.2,
                         axes=[[0, 0, 1], [0, 1, 0], [-1, 0, 0]])],
                 lumped_masses=[_lumped("front", 0.5, 0.3, (0.01, 0.02, -0.03), (1e-3, 2e-3, 3e-3)),
                                _lumped("rear", 0.25, 0.2, (0.0, 0.05, 0.0), (1e-3, 1e-3, 1e-3))],
                 stations={"tip": Station("tip", "front", 0.5)}).index()


def _check_solve(model, seed):
    sys_ = BeamSystem(model)
    items = art.plan(sys_)
    assert items is not None
    rng = np.random.default_rng(seed)
    q = sys_.eps0 + 0.1 * rng.standard_normal(sys_.ns)    # a large deformation
    st = sys_.kin.evaluate(q.reshape(-1, 4), order=1)
    for bp, gp in ((4e6, 2e3), (1.3e3, 30.0)):            # mass- and stiffness-dominated
        A = bp * sys_.M_FF(st) + sys_.K + gp * sys_.C
        fac = Factors(*art.factor(items, sys_, st, bp, gp))
        assert fac.method == "articulated"
        b = rng.standard_normal(sys_.ns)
        x = solve(fac, b)
        xd = np.linalg.solve(A, b)
        # round-off: backward error near the machine epsilon, and the two
        # solutions as close as the condition number allows
        assert np.abs(A @ x - b).max() <= 1e-13 * np.abs(A).max() * np.abs(x).max()
        cond = np.linalg.cond(A)
        assert np.abs(x - xd).max() <= 20 * cond * 2.2e-16 * np.abs(xd).max()
    return items


def test_articulated_solve_equals_dense_on_a_chain():
    items = _check_solve(chain(), 1)
    types = items[2:].reshape(-1, 5)[:, 0]
    assert (types == 2).sum() == 9 and (types == 1).sum() == 0


def test_articulated_solve_equals_dense_on_a_branched_tree():
    items = _check_solve(split(), 2)
    types = items[2:].reshape(-1, 5)[:, 0]
    # three kinked member roots (rigid children) and 14 elements
    assert (types == 1).sum() == 3 and (types == 2).sum() == 14


def _run(model, loads, thr, tol, steps, dt, body=None):
    sim = Transient(model, loads, rho_inf=0.9, tol=tol)
    sim.articulated_min_elements = thr
    if body is not None:
        sim.set_body_motion(*body)
    its = 0
    for _ in range(steps):
        sim.step(dt)
        its += sim.stats["iterations"]
    return sim, its


@pytest.mark.parametrize("case", ["chain", "split", "body"])
def test_articulated_transient_converges_to_the_dense_states(case):
    """The articulated matrix leaves out the load stiffness and the body
    tangent, so its iterates differ from the dense path's, but both converge
    to the same states: their distance from a tightly converged run is of
    the size of the dense path's own (tol 1e-6), and the iteration counts
    match."""
    body = None
    if case == "split":
        model = split()
        loads = tip_load(model, force=(0, 3.0, 20.0), moment=(0.5, 0, 0),
                         signal=Signal("sine", omega=20.0))
    else:
        model = cantilever(24, sec=SEC, gravity=(0, 0, -9.81),
                           lumped=[_lumped("wing", 1.0, 0.05, (0.0, 0.03, 0.0),
                                           (1e-4, 1e-4, 1e-4))])
        loads = tip_load(model, force=(0, 0, 30.0), follower=True,
                         signal=Signal("sine", omega=20.0))
        if case == "body":
            body = ((0.3, -0.2, 0.1), (0.0, 0.0, 0.0), (0.0, 0.0, 5.0))
    steps, dt = 60, 2.5e-3
    ref, _ = _run(model, loads, 10 ** 9, 1e-11, steps, dt, body)
    tight, _ = _run(model, loads, 1, 1e-11, steps, dt, body)
    dense, it_d = _run(model, loads, 10 ** 9, 1e-6, steps, dt, body)
    fast, it_a = _run(model, loads, 1, 1e-6, steps, dt, body)
    for sim in (tight, fast):
        assert sim.stats["factor_method"] == "articulated"
    assert dense.stats["factor_method"] in ("cholesky", "lu")
    scale = np.abs(ref.q).max()
    # converged tightly, the two paths give the same states (the residual
    # is the same; only the iterates differ)
    assert np.abs(tight.q - ref.q).max() < 1e-7 * scale
    # at the default tolerance each path is as far from the converged
    # states as the other
    e_dense = np.abs(dense.q - ref.q).max() / scale
    e_fast = np.abs(fast.q - ref.q).max() / scale
    assert e_fast < max(2 * e_dense, 1e-7)
    # the load stiffness and body tangent left out cost no iterations here
    assert abs(it_a - it_d) <= 0.1 * it_d


def test_constrained_models_keep_the_dense_matrix():
    """A constrained model (a propped cantilever: the tip pinned) keeps the
    dense saddle-point matrix however many elements it has; the same model
    unconstrained takes the articulated one."""
    from beams import Constraint, NodeRef
    pin = Constraint("prop", "pin", NodeRef("wing", 1.0))
    for cons, method in (((pin,), ("lu",)), ((), ("articulated",))):
        model = cantilever(24, constraints=cons)
        sim = Transient(model, tip_load(model, moment=(0, 0.5, 0), station="mid"),
                        rho_inf=0.9)
        sim.articulated_min_elements = 1
        sim.step(1e-3)
        assert sim.stats["factor_method"] in method


def test_mass_coupling_across_elements_is_refused():
    """The recursion needs the node mass to couple only nodes of one
    element: a block between nodes of two different elements (or a
    non-symmetric mass) makes plan() decline, and the stepper then keeps
    the dense matrix."""
    import scipy.sparse as sp
    sys_ = BeamSystem(chain())
    assert art.plan(sys_) is not None
    a, b = sys_.kin.elem_mid[0], sys_.kin.elem_mid[3]
    extra = sp.coo_matrix(([1e-3, 1e-3], ([4 * a, 4 * b], [4 * b, 4 * a])),
                          shape=sys_.M4.shape)
    M4 = sys_.M4
    sys_.M4 = (M4 + extra).tocsr()
    assert art.plan(sys_) is None
    sys_.M4 = (M4 + sp.coo_matrix(([1e-3], ([4 * a], [4 * a + 1])), shape=M4.shape)).tocsr()
    assert art.plan(sys_) is None
