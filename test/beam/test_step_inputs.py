"""One input path into the stepper (beam/step_inputs.py): ``set_inputs``
with one home per input, applied at the next step; the one function for
the flap deflection the strips see (held + scheduled) and the one for the
body rotation they see; the same input objects in the static solver and
the linearization.

The references are independent routes to the same input: a stepper
built with it (a model whose file air is the new air, the constructor's
``gust`` closure, a load set's constant flap schedule or body motion) and
put at the first stepper's initial state (``Transient.state``), so both
step from the same state with the same input: the same arithmetic, so the
states are compared for equality, and each comparison is paired with a
check that the input changed the response (so that it cannot pass by
ignoring the input).  Closed forms: the flap sum and the strip rotation
``V_inf - w x p`` of docs/theory/aerodynamics.md Secs. 1 and 6.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from strainbeam_ros.aero import AeroSpec, AirData, Flap
from strainbeam_ros.aero.gust import FlapInput
from strainbeam_ros.beam.body_motion import BodyMotion
from strainbeam_ros.beam.flutter import linearize
from strainbeam_ros.beam.kinematics import undeformed_H
from strainbeam_ros.beam.loads import LoadSet, Signal
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.beam.transient import Transient

from test_aero_body import CLA, wing

DT = 0.004
FLAP = Flap("aileron", (2.0, 4.0), cl_delta=2.0, cm_delta=-0.3)


def _wing():
    return wing(n=4, theta=0.03, lift_slope=CLA, flaps=(FLAP,))


def _pair():
    """Two steppers of the same wing from its static equilibrium."""
    m = _wing()
    eps = solve_static(m, LoadSet()).eps
    return (Transient(m, eps=eps, tol=1e-10), Transient(_wing(), eps=eps, tol=1e-10))


def _run(tr, n=6):
    for _ in range(n):
        tr.step(DT)
    return tr


def _from_state_of(a, model, **kw):
    """A stepper of ``model`` (built with the input under test) put at
    ``a``'s current state."""
    b = Transient(model, tol=1e-10, **kw)
    b.state = a.state
    return b


def test_air_input_applies_at_the_next_step_like_the_model_files_air():
    """set_inputs(air=...) leaves the current state's air (and its air
    loads) alone until the next step, then the step sees it: the same
    states as a stepper of a model whose file air is the new air, started
    from the same state, and not the states of the unchanged air."""
    a, _ = _pair()
    ref = _run(Transient(_wing(), eps=a.eps, tol=1e-10))
    air = AirData((-24.0, 0.0, 0.5), 1.0)
    m_air = _wing()
    m_air.aero = AeroSpec(air.density, air.velocity, m_air.aero.surfaces)
    b = _from_state_of(a, m_air)
    f0 = a.air_loads()
    a.set_inputs(air=air)
    assert a.pending_inputs == ("air",)
    assert a.aero.air != air
    np.testing.assert_array_equal(a.air_loads(), f0)      # not before the step
    _run(a)
    _run(b)
    assert a.pending_inputs == () and a.aero.air == air
    np.testing.assert_array_equal(a.eps, b.eps)
    np.testing.assert_array_equal(a.mu, b.mu)
    # the faster, thinner air moved the wing (1.2^2 / 1.2 more dynamic pressure)
    assert np.abs(a.eps - ref.eps).max() > 1e-3 * np.abs(ref.eps).max()
    # the spec follows the one home of the freestream (no drift)
    assert a.aero.spec.freestream == air.velocity and a.aero.spec.air_density == 1.0
    np.testing.assert_array_equal(a.aero.V_inf, air.velocity)
    # None: back to the model's air at the next step
    a.set_inputs(air=None)
    a.step(DT)
    assert a.aero.air == _wing().aero.air


def test_each_input_reaches_the_step_once():
    """Inputs given twice before a step: the last one is used; applied
    once (the home is written at the step, then left alone: a second step
    sees the same objects)."""
    tr, _ = _pair()
    bm1 = BodyMotion((0.01, 0.0, 0.0))
    bm2 = BodyMotion((0.02, 0.0, 0.0))
    tr.set_inputs(body_motion=bm1, flaps={"aileron": 0.01})
    tr.set_inputs(body_motion=bm2)
    assert tr.body_motion is None
    tr.step(DT)
    assert tr.body_motion is bm2 and tr.aero.delta.tolist() == [0.01]
    air = tr.aero.air
    tr.step(DT)
    assert tr.body_motion is bm2 and tr.aero.air is air and tr.pending_inputs == ()
    # a load set with a body motion sets it too: the last given wins
    bm3 = BodyMotion((0.03, 0.0, 0.0))
    tr.set_inputs(loads=LoadSet(body_motion=bm3))
    tr.step(DT)
    assert tr.body_motion is bm3
    tr.set_inputs(loads=LoadSet())                 # no body motion in it: kept
    tr.step(DT)
    assert tr.body_motion is bm3
    tr.set_inputs(body_motion=None)
    tr.step(DT)
    assert tr.body_motion is None and tr.body_state(tr.t) is None


@pytest.mark.parametrize("kind", ["gust", "flaps", "body_motion"])
def test_inputs_equal_the_constructors(kind):
    """A uniform gust, held flaps and a body motion through set_inputs give
    the states of a stepper built with them (a gust closure given to the
    constructor, a load set with a constant flap schedule or with the body
    motion) started from the same state, and change the response."""
    a, _ = _pair()
    ref = _run(Transient(_wing(), eps=a.eps, tol=1e-10))
    if kind == "gust":
        g = np.array([0.0, 0.0, 0.8])

        def uniform(t, p):
            return np.broadcast_to(g, p.shape).copy(), np.zeros(p.shape)
        b = _from_state_of(a, _wing(), gust=uniform)
        a.set_inputs(gust=g)
    elif kind == "flaps":
        sched = LoadSet(flaps=[FlapInput("aileron", 0.05, Signal())])
        b = _from_state_of(a, _wing(), loads=sched)
        a.set_inputs(flaps={"aileron": 0.05})
    else:
        bm = BodyMotion((0.05, 0.0, 0.0), (0.2, 0.0, 0.0))
        b = _from_state_of(a, _wing(), loads=LoadSet(body_motion=bm))
        a.set_inputs(body_motion=bm)
    _run(a)
    _run(b)
    np.testing.assert_array_equal(a.eps, b.eps)
    np.testing.assert_array_equal(a.mu, b.mu)
    assert np.abs(a.eps - ref.eps).max() > 1e-4 * np.abs(ref.eps).max()


def test_bad_inputs_are_refused_when_given():
    tr, _ = _pair()
    with pytest.raises(ValueError, match="unknown flap 'rudder'"):
        tr.set_inputs(flaps={"rudder": 0.1})
    with pytest.raises(ValueError, match="expected 1 flap"):
        tr.set_inputs(flaps=[0.1, 0.2])
    with pytest.raises(TypeError, match="AirData"):
        tr.set_inputs(air=(-20.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="gust velocity"):
        tr.set_inputs(gust=[1.0, 2.0])
    with pytest.raises(ValueError, match="density"):
        AirData((-20.0, 0.0, 0.0), 0.0)
    assert tr.pending_inputs == ()
    plain = dataclasses.replace(_wing(), aero=None).index()
    sim = Transient(plain)
    with pytest.raises(ValueError, match="needs a model with 'aero'"):
        sim.set_inputs(air=AirData((-20.0, 0.0, 0.0), 1.2))
    sim.set_inputs(loads=LoadSet())          # structural inputs are fine
    sim.step(1e-3)
    sim.set_inputs(loads=None)               # None: no loads
    sim.step(1e-3)
    assert sim.loads.is_empty()
    with pytest.raises(TypeError, match="LoadSet"):
        sim.set_inputs(loads=[1.0])


def test_flap_deflection_is_held_plus_scheduled():
    """AeroModel.flap_deflection: held deflection plus the load case's
    schedules (a ramp to 0.1 rad over 1 s and a constant -0.02), summed
    per flap; the static solver's flaps input equals the same deflection
    given as one more constant schedule and moves the equilibrium."""
    m = _wing()
    aero = BeamSystem(m).aero
    loads = LoadSet(flaps=[FlapInput("aileron", 0.1, Signal("ramp", t0=0.0, t1=1.0)),
                           FlapInput("aileron", -0.02, Signal())])
    for t in (0.0, 0.25, 2.0):
        want = 0.03 + 0.1 * min(t, 1.0) - 0.02
        got = aero.flap_deflection(loads, t, held={"aileron": 0.03})
        np.testing.assert_allclose(got, [want], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(aero.flap_deflection(None, 0.0), [0.0])
    new = solve_static(m, loads, t=0.25, flaps={"aileron": 0.03}, tol=1e-12)
    scheduled = LoadSet(flaps=loads.flaps + [FlapInput("aileron", 0.03, Signal())])
    old = solve_static(m, scheduled, t=0.25, tol=1e-12)
    plain = solve_static(m, loads, t=0.25, tol=1e-12)
    np.testing.assert_array_equal(new.eps, old.eps)
    assert np.abs(new.eps - plain.eps).max() > 1e-3 * np.abs(plain.eps).max()


def test_body_rotation_the_strips_see():
    """AeroModel.body_air_motion: the BodyMotion's rotation at t added to
    the air-relative perturbation AeroModel.body; a strip at p then sees
    the air velocity V_inf - w x p (its U_P for a roll rate p about x_B at
    span y: -p y, docs/theory/aerodynamics.md Sec. 1)."""
    m = _wing()
    aero = BeamSystem(m).aero
    bm = BodyMotion((0.3, 0.0, 0.0), (0.5, 0.0, 0.0))
    bv = aero.body_air_motion(bm, 0.0, m.gravity)
    np.testing.assert_array_equal(bv.angular_velocity, [0.3, 0.0, 0.0])
    np.testing.assert_array_equal(bv.angular_acceleration, [0.5, 0.0, 0.0])
    assert aero.body_air_motion(None, 0.0, m.gravity) is aero.body
    H0 = undeformed_H(m)
    _, _, d0 = aero.strip_loads(H0[aero.nodes], steady=True, details=True)
    _, _, d1 = aero.strip_loads(H0[aero.nodes], steady=True, details=True, body=bv)
    y = H0[aero.nodes, 0, 1]
    # U_P along a_z (~ +z_B, pitched by theta = 0.03): (w x p)_z = p_x y
    np.testing.assert_allclose(d0["U_P"] - d1["U_P"], 0.3 * y * np.cos(0.03), rtol=0,
                               atol=1e-12)


def test_lift_distribution_is_the_steps_air_evaluation():
    """Transient.lift_distribution: the strip forces per unit span of the
    step's own inputs (here a rolling body, a gust and held flaps) at its
    inflow states, without apparent mass: equal to strip_loads evaluated
    by hand with the same inputs (what node/sim.py did)."""
    tr, _ = _pair()
    bm = BodyMotion((0.05, 0.0, 0.0))
    tr.set_inputs(body_motion=bm, gust=(0.0, 0.0, 0.5), flaps={"aileron": 0.02})
    _run(tr, 3)
    pos, lift = tr.lift_distribution()
    ae = tr.aero
    st = tr.sys.kin.evaluate(tr.q.reshape(-1, 4), order=1, direction=tr.v.reshape(-1, 4))
    Hd = st.forward(tr.v)
    nd = ae.nodes
    vg = np.broadcast_to([0.0, 0.0, 0.5], (len(nd), 3)).copy()
    f = ae.strip_loads(st.H[nd], Hd[nd], None, tr.mu, delta=np.array([0.02]), v_gust=vg,
                       body=ae.air_motion(bm.state(tr.t, tr.sys.g)))[0]
    np.testing.assert_array_equal(pos, st.H[nd, 0])
    np.testing.assert_allclose(lift, f[:, 0] / ae.width[:, None], rtol=1e-14, atol=1e-12)
    assert np.abs(lift[:, 2]).max() > 1.0                 # it lifts


def test_linearize_takes_the_same_air_input():
    """linearize(speed=V) equals linearize(air=AirData at V) (the same
    input object as the stepper's) and leaves the system's AeroModel at
    that air (the condition a Transient on the same system then flies);
    the flaps input moves the equilibrium it linearizes about and is not
    left in the system."""
    m = _wing()
    sys_ = BeamSystem(m)
    air0 = sys_.aero.air
    a = linearize(m, speed=25.0, system=sys_)
    assert sys_.aero.air == air0.at_speed(25.0)
    b = linearize(m, system=BeamSystem(m), air=air0.at_speed(25.0))
    np.testing.assert_array_equal(a.A, b.A)
    assert abs(a.speed - 25.0) < 1e-12
    c = linearize(m, system=sys_, air=air0.at_speed(25.0), flaps={"aileron": 0.05})
    assert np.abs(c.static.eps - b.static.eps).max() > 1e-3 * np.abs(b.static.eps).max()
    assert not np.any(sys_.aero.delta)


def test_apply_inputs_now_acts_at_the_current_state():
    """Transient.apply_inputs_now: the inputs of set_inputs in effect at
    once (the current state's air evaluation sees them; set_inputs waits
    for the next step), equal to the evaluation of a stepper that received
    the same input through set_inputs and applied it at a reset (same state,
    same arithmetic: compared for equality); pending inputs stay pending;
    unknown names are refused."""
    a, b = _pair()
    before = a.lift_distribution()[1]
    a.set_inputs(gust=(0.0, 0.0, 0.3))
    a.apply_inputs_now(flaps={"aileron": 0.05})
    assert a.pending_inputs == ("gust",)
    now = a.lift_distribution()[1]
    assert np.abs(now - before).max() > 1e-3 * np.abs(before).max()   # the flap acts
    b.set_inputs(flaps={"aileron": 0.05})
    b.reset(eps=a.eps)                    # a reset applies the pending inputs
    np.testing.assert_array_equal(now, b.lift_distribution()[1])
    with pytest.raises(TypeError, match="unknown inputs"):
        a.apply_inputs_now(flap={"aileron": 0.0})
