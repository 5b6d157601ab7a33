"""Co-simulation with a rigid body (beam/coupling.py).

References: finite differences of real steps (perturb the held body
acceleration, step, difference the root wrench) for the added mass; the
rigid-body mass matrix (beam/mass_properties.py, itself checked against
closed forms) for the added mass of a stiff wing; Newton's second law for
the whole aircraft (a constant force F on body plus damped wing ends in the
uniform acceleration F / (m_body + m_wing)); the interface-Newton strong
loop iterated to 1e-12 as the monolithic reference of the tentative-step
Aitken loop.  Small wings (4 elements), a few hundred 5 ms exchanges.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from beams import LumpedMass, member, section
from strainbeam_ros.beam.coupling import (DOFS, Cosimulation, RigidBody, TentativeStep,
                                          added_mass, added_mass_at)
from strainbeam_ros.beam.mass_properties import mass_properties, wrench_transform
from strainbeam_ros.beam.body_motion import BodyMotion
from strainbeam_ros.beam.model import Model
from strainbeam_ros.beam.newton import step_residual
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.formats.model_file import load_model

CONFIG = Path(__file__).resolve().parents[2] / "config"
DT = 5e-3
#: rows w_x, w_y, w_z of a right wing (span along -y), as config/hale_wing.yaml
RIGHT = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
#: the HALE wing's section (config/hale_wing.yaml)
HALE = dict(m=0.75, EA=1e9, GJ=1e4, EIy=2e4, EIz=4e6, inertia=(0.1, 5e-4, 0.0995),
            damping=0.01)


def _small_wing(offsets=False, gravity=(0.0, 0.0, -9.81), pos=(0.0, 0.0, 0.0), **kw):
    """4 m of the HALE wing in 4 elements (3 kg); ``offsets``: a section cg
    offset and an offset lumped mass with inertia (every mass block entry)."""
    sec = section(**{**HALE, **kw}, cg=(0.05, -0.02) if offsets else (0.0, 0.0))
    lm = ([LumpedMass("wing", 2.0, 0.5, np.array([0.1, 0.0, 0.05]),
                      np.diag([0.01, 0.02, 0.03]))] if offsets else [])
    return Model([member("wing", 4, 4.0, sec, axes=RIGHT, pos=pos)],
                 gravity=np.asarray(gravity, float), lumped_masses=lm).index()


def _wrench(readings, i=0):
    return np.concatenate([readings.root_force[i], readings.root_moment[i]])


def _fd_added_mass(sim, w, u0, du=1e-3):
    """-dW/du by central differences of tentative steps (the real,
    converged nonlinear step)."""
    tent = TentativeStep(sim)
    out = np.zeros((6, 6))
    for j in range(6):
        Ws = []
        for s in (1.0, -1.0):
            u = np.array(u0, float)
            u[j] += s * du
            sim.set_body_motion(w, u[3:], u[:3])
            Ws.append(_wrench(tent.try_step(DT)))
        out[:, j] = -(Ws[0] - Ws[1]) / (2 * du)
    tent.discard()
    sim.set_body_motion(w, u0[3:], u0[:3])
    return out


# ---------------------------------------------------------------------------
# tentative steps

def test_tentative_step_repeats_commits_and_discards():
    """A try repeats bit for bit; a committed try equals a plain step bit
    for bit; a discarded one leaves the state as it was."""
    model = _small_wing()
    a, b = Transient(model), Transient(model)
    for sim in (a, b):
        sim.set_body_motion((0.1, 0.0, 0.2), (0.5, 0.0, 0.0), (0.0, 1.0, 2.0))
        for _ in range(3):
            sim.step(DT)
    tent = TentativeStep(a)
    q0, t0 = a.q, a.t
    a.set_body_motion((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 5.0, 0.0))
    w1 = _wrench(tent.try_step(DT))
    a.set_body_motion((0.1, 0.0, 0.2), (0.5, 0.0, 0.0), (0.0, 1.0, 2.0))
    w2 = _wrench(tent.try_step(DT))
    w3 = _wrench(tent.try_step(DT))
    assert np.array_equal(w2, w3) and not np.allclose(w1, w2)
    tent.discard()
    assert a.t == t0 and np.array_equal(a.q, q0)
    tent.try_step(DT)
    tent.commit()
    b.step(DT)
    assert not tent.pending
    assert a.t == b.t and np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
    assert np.array_equal(_wrench(a.outputs()), _wrench(b.outputs()))
    with pytest.raises(RuntimeError):
        tent.commit()


# ---------------------------------------------------------------------------
# added mass

def test_added_mass_against_steps_at_rest_and_in_motion():
    """Small wing with offsets, away from the origin: the added mass from
    the iteration matrix equals finite differences of real steps (Newton
    tol 1e-12, perturbation 1e-3: truncation and noise below 1e-9 of the
    largest entry, measured 8e-13) at the static equilibrium; in motion
    (body rotation and accelerations held for 0.3 s) the solver's tangent
    leaves out the velocity terms of the convective and Coriolis loads:
    measured 3e-7, asserted 1e-5."""
    model = _small_wing(offsets=True, pos=(0.5, -0.3, 0.1))
    sim = Transient(model, tol=1e-12)
    sim.solve_static()
    A = added_mass(sim, DT)["wing"]
    ref = _fd_added_mass(sim, np.zeros(3), np.zeros(6))
    assert np.abs(A - ref).max() <= 1e-9 * np.abs(ref).max()
    w, u = np.array([0.3, -0.2, 0.5]), np.array([3.0, -2.0, 5.0, 1.0, 2.0, -1.0])
    sim.set_body_motion(w, u[3:], u[:3])
    for _ in range(60):
        sim.step(DT)
    q, t = sim.q, sim.t
    A = added_mass(sim, DT)["wing"]
    assert sim.t == t and np.array_equal(sim.q, q)        # the state is left alone
    ref = _fd_added_mass(sim, w, u)
    assert np.abs(A - ref).max() <= 1e-5 * np.abs(ref).max()


def test_added_mass_flying_wing_against_steps():
    """config/hale_wing_flight.yaml at its trim (air loads, Peters inflow
    states in the step): against finite differences of real steps to 1e-7
    of the largest entry (measured 3e-9)."""
    model = load_model(CONFIG / "hale_wing_flight.yaml")
    sim = Transient(model, tol=1e-12)
    sim.solve_static()
    A = added_mass(sim, DT)["wing"]
    ref = _fd_added_mass(sim, np.zeros(3), np.zeros(6), du=1e-2)
    assert np.abs(A - ref).max() <= 1e-7 * np.abs(ref).max()


def test_added_mass_of_a_stiff_wing_is_its_rigid_mass_matrix():
    """A wing 1e4 times stiffer (first flap mode ~ 2000 rad/s against the
    200 1/s of the exchange): its strains hardly respond within a step, so
    the added mass is the rigid-body mass matrix to the order (1 / (omega
    h))^2 ~ 1e-2: about B's origin M6(O) (symmetric); about the root point
    P, with u still the acceleration of B's origin (that of P is S u, S =
    [[I, -[P]x], [0, I]] = T(P)^T), M6(P) S."""
    model = _small_wing(offsets=True, gravity=(0, 0, 0), pos=(0.5, -0.3, 0.1),
                        EA=1e13, GJ=1e8, EIy=2e8, EIz=4e10)
    sim = Transient(model)
    props = mass_properties(model, sim.H)["members"]["wing"]
    root = np.array([0.5, -0.3, 0.1])
    refs = {"origin": props.spatial_inertia(),
            "root": props.spatial_inertia(root) @ wrench_transform(root).T}
    for about, M6 in refs.items():
        A = added_mass(sim, DT, about=about)["wing"]
        assert np.abs(A - M6).max() <= 2e-2 * np.abs(M6).max()
    # the flexible default wing keeps only part of it (sway: extension is stiff)
    A = added_mass_at(_small_wing(), np.zeros((4, 4)), DT)["wing"]
    assert 0.99 * 3.0 < A[1, 1] < 1.001 * 3.0 and A[2, 2] < 0.5 * 3.0


def test_wrench_transform_moves_the_moment():
    F, M = np.array([1.0, 2.0, 3.0]), np.array([-1.0, 0.5, 0.2])
    p = np.array([0.3, -1.0, 2.0])
    out = wrench_transform(p) @ np.concatenate([F, M])
    assert np.allclose(out, np.concatenate([F, M + np.cross(p, F)]), rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["propped_cantilever.yaml", "hale_wing_flight.yaml"])
def test_newton_residual_is_the_steps_equations(name):
    """Transient.newton_residual(h), which added_mass linearizes, after
    three converged steps of h (tol 1e-8, body accelerating upwards): its
    strain rows are at the step's tolerance (newton.step_residual, measured
    1e-10 and 7e-10) and its extra rows -- the propped cantilever's
    constraint rows beta' Phi, the flying wing's inflow rows -- below 1e-5
    of what a relative change of 1e-4 of the strains (inflow states) makes
    of them (measured 2e-7 and 5e-9): the rows are the step's equations."""
    sim = Transient(load_model(CONFIG / name), tol=1e-8)
    sim.set_body_motion((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 3.0))
    for _ in range(3):
        sim.step(DT)
    ns, s = sim.sys.ns, sim.state
    R = sim.newton_residual(DT)
    assert R.shape == (ns + sim.cons.m + (0 if sim.aero is None else
                                          sim.aero.state_strips.size * sim.aero.N),)
    assert R.size > ns
    _, scale = sim.residual(s.q, s.v, s.qdd, s.t)
    assert step_residual(R[:ns], scale) <= sim.tol
    if sim.cons.m:
        sim.state = dataclasses.replace(s, q=s.q + 1e-4 * np.abs(s.q).max())
    else:
        sim.state = dataclasses.replace(s, mu=s.mu * (1 + 1e-4))
    R2 = sim.newton_residual(DT)
    assert np.abs(R[ns:]).max() <= 1e-5 * np.abs(R2[ns:]).max()


def test_holding_a_body_motion_for_a_block():
    """Transient.holding: the body motion is in effect inside the block
    (the root wrench changes), the old one and its readings are back after
    it, and a pending input stays pending."""
    sim = Transient(_small_wing())
    bm = BodyMotion((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    sim.set_body_motion((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    before, old = _wrench(sim.outputs()), sim.body_motion
    sim.set_inputs(loads=None)
    with sim.holding(body_motion=bm):
        assert sim.body_motion is bm
        held = _wrench(sim.outputs())
    assert sim.body_motion is old and sim.pending_inputs == ("loads",)
    assert np.array_equal(_wrench(sim.outputs()), before)
    # 1 m/s^2 upwards: the wing's 3 kg weigh 3 N more
    assert held[2] == pytest.approx(before[2] - 3.0, rel=1e-9)


# ---------------------------------------------------------------------------
# coupled stability (small scale; full scale: bench/cosim_stability.py)

def _run(dof, ratio, scheme, n, force=None, size=1.0, **kw):
    """The small wing (3 kg, no gravity) on a rigid body of ``ratio`` times
    its mass, free in ``dof`` only, under a constant force ``size`` [N]."""
    j = DOFS.index(dof)
    F = np.zeros(6)
    F[j] = size
    sim = Transient(_small_wing(gravity=(0.0, 0.0, 0.0)), tol=kw.pop("wing_tol", 1e-6))
    body = RigidBody(3.0 * ratio, inertia_cm=np.eye(3), dofs=(dof,),
                     force=force or (lambda t, b: F))
    cs = Cosimulation(sim, body, DT, scheme=scheme, **kw)
    return cs, cs.run(n)["u"][:, j]


def _growth(u, skip=5):
    """Per-exchange amplification of the exchange-to-exchange oscillation
    (differences remove the smooth part)."""
    d = np.abs(np.diff(u))
    return (d[-5:].max() / d[skip:skip + 5].max()) ** (1.0 / (len(d) - skip - 5))


@pytest.mark.parametrize("dof,ratio", [("y", 0.5), ("z", 0.1)])
def test_loose_coupling_goes_unstable_below_the_added_mass(dof, ratio):
    """Loose coupling with a body lighter than the wing's added mass on the
    axis (sway: 3.0 kg, the whole wing: extension does not yield within a
    step; plunge: 1.05 kg) grows at the exchange rate, sign alternating
    (near-Nyquist), by about A / m_body per exchange (2 and 3.5 here; a
    small force and 16 exchanges keep it within what the wing's Newton
    iteration converges on)."""
    _, u = _run(dof, ratio, "loose", 16, size=1e-6)
    d = np.diff(u)[-8:]
    assert _growth(u, skip=2) > 1.5
    assert np.all(d[1:] * d[:-1] < 0)                    # alternating


@pytest.mark.parametrize("scheme,dof,ratio", [("added_mass", "y", 0.25),
                                               ("added_mass", "z", 0.05),
                                               ("added_mass", "x", 0.1), ("loose", "y", 2.0)])
def test_added_mass_on_the_body_side_is_stable(scheme, dof, ratio):
    """The same exchanges with the wing's added mass moved to the body's
    side (or loose with a body heavier than the added mass): the
    oscillation decays and the aircraft ends in the uniform acceleration F
    / (m_body + m_wing) (Newton's second law; the damped wing's transient
    has died out after 300 exchanges to 1e-6)."""
    cs, u = _run(dof, ratio, scheme, 300)
    assert _growth(u) < 1.0
    m = cs.body.mass + 3.0
    assert abs(u[-1] - 1.0 / m) <= 1e-6 / m


@pytest.mark.parametrize("dof", ["y", "z"])
def test_strong_coupling_matches_the_monolithic_reference(dof):
    """Ratio 0.25 (loose unstable in both), a 1 N sin(20 t) force: the
    tentative-step Aitken loop at tolerance 1e-6 against the interface
    Newton loop (Jacobian from the added mass) at 1e-12 with the wing's
    Newton tolerance 1e-10 in both, the fixed point of the exchange (the
    monolithic solution of the time-discrete coupled system): equal to 1e-5
    of the acceleration (tolerance times a margin for the accumulation
    over 200 exchanges of a damped system).  Loose-with-added-mass, a
    lagged scheme, is a hundred times further away at least (the check
    tells the schemes apart)."""
    def force(t, b):
        f = np.zeros(6)
        f[DOFS.index(dof)] = np.sin(20.0 * t)
        return f

    j = DOFS.index(dof)
    kw = dict(force=force, wing_tol=1e-10)
    ref_cs, ref = _run(dof, 0.25, "strong", 200, accel="newton", tol=1e-12, **kw)
    cs, u = _run(dof, 0.25, "strong", 200, accel="aitken", tol=1e-6, **kw)
    scale = np.abs(ref).max()
    assert np.abs(u - ref).max() <= 1e-5 * scale
    _, lagged = _run(dof, 0.25, "added_mass", 200, **kw)
    assert np.abs(lagged - ref).max() > 100 * np.abs(u - ref).max()
    assert max(cs.iterations) <= 10
    # each committed exchange satisfies the body's equation with the
    # wrench of the committed wing state
    W = ref_cs.wrench()
    m = ref_cs.body.mass
    assert abs(m * ref[-1] - (force(ref_cs.sim.t, None)[j] + W[j])) <= 1e-10 * scale * m
