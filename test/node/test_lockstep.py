"""Lockstep with a flight stack in the node core (WingSim, no ROS): one
tick per body sample, stamps from the samples, no clock dependence,
tentative steps that leave the committed state alone, the commit by the
sample, and the plunge/sway rigid bodies closed through the core against
the offline library (beam/coupling.py Cosimulation, the reference: the
same Transient configuration, the same rigid body and exchange).
The ROS transport of the same is test_lockstep_ros.py."""

import numpy as np
import pytest

from conftest import REPO
from strainbeam_ros.beam.coupling import DOFS, Cosimulation, RigidBody
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node.params import defaults, validate
from strainbeam_ros.node.sim import WingSim
from strainbeam_ros.node.startup import make_transient

DT = 5e-3                     # one exchange = one tick = one solver step
PERIOD_NS = 5_000_000
T0_NS = 1_700_000_000_123_456_789      # a flight stack on the epoch clock

#: 4 m of the HALE wing (config/hale_wing.yaml's section) in 4 elements, no
#: gravity: the small wing of test/beam/test_coupling.py (3 kg)
SMALL_WING = """\
gravity: [0.0, 0.0, 0.0]
members:
  - name: wing
    root:
      position: [0.0, 0.0, 0.0]
      axes: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    length: 4.0
    elements: 4
    section:
      mass_per_length: 0.75
      cg: [0.0, 0.0]
      inertia: {xx: 0.1, yy: 5.0e-4, zz: 0.0995}
      stiffness: {EA: 1.0e+9, GJ: 1.0e+4, EIy: 2.0e+4, EIz: 4.0e+6}
      damping: 0.01
stations:
  tip: {member: wing, s: 4.0}
imus:
  - {name: tip_imu, member: wing, s: 4.0}
"""


class Clock:
    def __init__(self, t=50.0):
        self.t = t

    def __call__(self):
        return self.t

    def ns(self):
        return int(round(self.t * 1e9))


@pytest.fixture
def wing_file(tmp_path):
    p = tmp_path / "small_wing.yaml"
    p.write_text(SMALL_WING)
    return p


def lockstep_params(wing_file, **kw):
    return {**defaults(), "model_file": str(wing_file), "rate_hz": 1.0 / DT, "dt": DT,
            "lockstep_topic": "body_imu", **kw}


def core(wing_file, clock=None, **kw):
    clock = clock or Clock()
    logs = []
    sim = WingSim.from_params(lockstep_params(wing_file, **kw), clock=clock,
                              stamp_clock=clock.ns,
                              log=lambda level, text, throttle=False: logs.append((level, text)))
    return sim, clock, logs


def motion(k):
    """A body-motion sample k: rotation and specific force varying in time."""
    t = k * DT
    w = np.array([0.2 * np.sin(20 * t), 0.1, 0.3 * np.cos(15 * t)])
    f = np.array([0.5, -1.0, 9.81 + 2.0 * np.sin(10 * t)])
    return w, f


def wrenches(outs):
    return np.array([np.concatenate([o.root_force[0], o.root_moment[0]]) for o in outs])


def test_parameters():
    p = defaults()
    assert p["lockstep_topic"] == "" and p["lockstep_timeout"] > 0 and p["lag_error_s"] > 0
    assert any("lockstep_topic" in e for e in validate({**p, "lockstep_topic": "imu"}))
    assert any("lockstep_topic" in e for e in validate({**p, "lockstep_topic": "body_imu",
                                                        "publish_clock": True}))
    assert any("lag_error_s" in e for e in validate({**p, "lag_error_s": 0.0}))
    assert validate({**p, "lockstep_topic": "body_imu", "use_sim_time": True}) == []


def test_one_tick_per_sample_whatever_the_clock(wing_file):
    """Two cores fed the same samples, one with its clock still, one with
    its clock jumping by seconds between samples (and the stamp clock far
    off): bit-identical root wrenches, IMU readings and strains; one tick
    of simulated time per sample; each output stamped with its sample's
    stamp plus one tick, the sample's stamp echoed; no overruns, no skipped
    ticks."""
    runs = []
    for jump in (0.0, 3.7):
        sim, clock, _ = core(wing_file)
        outs = []
        for k in range(40):
            w, f = motion(k)
            clock.t += jump
            assert sim.lockstep_sample(w, f, stamp_ns=T0_NS + k * PERIOD_NS,
                                       publish=outs.append) is None
        runs.append((sim, outs))
    (a, oa), (b, ob) = runs
    assert len(oa) == len(ob) == 40 and a.ticks == 40
    assert np.array_equal(wrenches(oa), wrenches(ob))
    assert all(np.array_equal(x.imu_specific_force, y.imu_specific_force)
               and np.array_equal(x.eps, y.eps) for x, y in zip(oa, ob))
    assert [o.stamp_ns for o in oa] == [T0_NS + (k + 1) * PERIOD_NS for k in range(40)]
    assert [o.input_stamp_ns for o in oa] == [T0_NS + k * PERIOD_NS for k in range(40)]
    assert a.t == pytest.approx(40 * DT, rel=1e-12)
    for sim in (a, b):
        v = sim.report().values
        assert v["lockstep"] is True and v["lockstep_samples"] == 40
        assert v["tick_overruns"] == 0 and v["ticks_skipped"] == 0
        assert v["lockstep_stamp_gaps"] == 0 and v["lag_s"] == 0.0
        assert v["input_age_s"] == pytest.approx(DT, abs=1e-12)


def test_bad_stamps_are_rejected_and_gaps_counted(wing_file):
    sim, clock, logs = core(wing_file)
    outs = []
    w, f = motion(0)
    assert "stamp is zero" in sim.lockstep_sample(w, f, stamp_ns=0, publish=outs.append)
    assert sim.lockstep_sample(w, f, stamp_ns=T0_NS, publish=outs.append) is None
    for s in (T0_NS, T0_NS - 1):
        assert "not after" in sim.lockstep_sample(w, f, stamp_ns=s, publish=outs.append)
    assert sim.rejected_by_kind["range"] == 3 and len(outs) == 1
    assert sim.lockstep_sample(w, f, stamp_ns=T0_NS + 3 * PERIOD_NS, publish=outs.append) is None
    assert sim.lockstep_stamp_gaps == 1 and any("not one tick" in t for _, t in logs)
    assert outs[-1].stamp_ns == T0_NS + 4 * PERIOD_NS and sim.ticks == 2
    # off lockstep the calls are refused, not run
    free, _, _ = core(wing_file, lockstep_topic="")
    assert "lockstep is off" in free.lockstep_sample(w, f, stamp_ns=T0_NS)
    assert free.tentative_sample(w, f, stamp_ns=T0_NS)[2]


def test_silent_flight_stack_is_a_warning(wing_file):
    """No sample for lockstep_timeout seconds of the core's clock: the
    report says WARN (the flight stack is silent); a sample clears it."""
    sim, clock, _ = core(wing_file, lockstep_timeout=0.5)
    clock.t += 0.4
    assert sim.report().level == "OK"
    clock.t += 0.2
    rep = sim.report()
    assert rep.level == "WARN" and "silent" in rep.message
    assert rep.values["lockstep_silence_s"] == pytest.approx(0.6)
    sim.lockstep_sample(*motion(0), stamp_ns=T0_NS)
    assert sim.report().level == "OK"
    clock.t += 10.0
    sim.set_params({"lockstep_timeout": 0.0})          # 0: no report
    assert sim.report().level == "OK"


def test_tentative_steps_leave_the_committed_state(wing_file):
    """Tries with different samples, then the commit by the lockstep
    sample: bit for bit what a core without tries gives (state, filter of
    the angular rate, held sample); a try with the committed sample gives
    exactly the committed tick's root wrench and IMU readings."""
    plain, _, _ = core(wing_file)
    tried, _, _ = core(wing_file)
    po, to = [], []
    for k in range(12):
        w, f = motion(k)
        s = T0_NS + k * PERIOD_NS
        if k >= 2:
            for dw in (0.3, -0.1):
                r, stamp, reason = tried.tentative_sample(w + dw, f - dw, stamp_ns=s)
                assert reason is None and stamp == s + PERIOD_NS
            r, _, _ = tried.tentative_sample(w, f, stamp_ns=s)
        plain.lockstep_sample(w, f, stamp_ns=s, publish=po.append)
        tried.lockstep_sample(w, f, stamp_ns=s, publish=to.append)
        if k >= 2:
            assert np.array_equal(r.root_force, to[-1].root_force)
            assert np.array_equal(r.root_moment, to[-1].root_moment)
            assert np.array_equal(r.imu_specific_force, to[-1].imu_specific_force)
    assert np.array_equal(wrenches(po), wrenches(to))
    assert np.array_equal(plain.eps, tried.eps) and plain.t == tried.t
    assert tried.tentative_steps == 30 and tried.ticks == plain.ticks == 12
    # refused: a try for a tick already committed, and while paused
    assert "not after" in tried.tentative_sample(w, f, stamp_ns=s)[2]
    tried.pause(True)
    assert "paused" in tried.tentative_sample(w, f, stamp_ns=s + PERIOD_NS)[2]


def _loose_through(sim, body, T, n):
    """The flight stack's loose loop (as Cosimulation.step, scheme
    'loose') with the wing's exchange through the core's lockstep sample:
    specific force = the body's acceleration (the model has no gravity)."""
    us, outs = [body.accel.copy()], []
    for k in range(n):
        u0 = body.accel.copy()
        w = body.velocity[3:] + 0.5 * DT * (body.accel[3:] + u0[3:])
        assert sim.lockstep_sample(w, u0[:3], stamp_ns=T0_NS + k * PERIOD_NS,
                                   publish=outs.append) is None
        o = outs[-1]
        W = sum(Ti @ np.concatenate([o.root_force[i], o.root_moment[i]])
                for i, Ti in enumerate(T))
        w1 = body.velocity[3:] + DT * u0[3:]
        f = body.external(sim.t) + W - body.bias(w1)
        u1 = np.zeros(6)
        kf = body.free
        u1[kf] = np.linalg.solve(body.M6[np.ix_(kf, kf)], f[kf])
        body.velocity = body.velocity + 0.5 * DT * (u0 + u1)
        body.accel = u1
        us.append(u1)
    return np.array(us)


@pytest.mark.parametrize("dof,ratio", [("z", 1.0), ("y", 2.0)])
def test_plunge_and_sway_closed_through_the_core_equal_the_library(wing_file, dof, ratio):
    """The plunge (body of the wing's mass) and sway (twice) rigid bodies
    under a constant 1 N, loose through the lockstep core for 300 ticks:
    equal to Cosimulation's loose loop on the same model (bit for bit:
    the same Transient steps with the same inputs; the specific force of a
    model without gravity is the acceleration), and stable: the aircraft
    ends in F / (m_body + m_wing) (Newton's second law, to 1e-6 as in
    test/beam/test_coupling.py)."""
    j = DOFS.index(dof)
    F = np.zeros(6)
    F[j] = 1.0

    def body():
        return RigidBody(3.0 * ratio, inertia_cm=np.eye(3), dofs=(dof,),
                         force=lambda t, b: F)
    p = lockstep_params(wing_file)
    ref = Cosimulation(make_transient(load_model(wing_file), p), body(), DT, scheme="loose")
    u_ref = ref.run(300)["u"]
    sim, _, _ = core(wing_file)
    u = _loose_through(sim, body(), ref._T, 300)
    assert np.array_equal(u, u_ref)
    m = 3.0 * ratio + 3.0
    assert abs(u[-1, j] - 1.0 / m) <= 1e-6 / m


def test_tentative_steps_of_the_flying_wing(tmp_path):
    """config/hale_wing_flight.yaml (air loads, inflow states in the step:
    part of what a try must put back): tries with other samples between
    the committed ticks leave the run bit for bit the plain one's."""
    wing = REPO / "config" / "hale_wing_flight.yaml"
    runs = []
    for tries in (False, True):
        sim = WingSim.from_params({**lockstep_params(wing), "rate_hz": 100.0, "dt": 0.01})
        outs = []
        for k in range(8):
            w, f = motion(k)
            s = T0_NS + k * 10_000_000
            if tries:
                for dw in (0.05, -0.02):
                    assert sim.tentative_sample(w + dw, f + 3 * dw, stamp_ns=s)[2] is None
            assert sim.lockstep_sample(w, f, stamp_ns=s, publish=outs.append) is None
        runs.append((wrenches(outs), sim.transient.mu.copy(), sim.eps.copy()))
    (a, mu_a, eps_a), (b, mu_b, eps_b) = runs
    assert np.array_equal(a, b) and np.array_equal(mu_a, mu_b) and np.array_equal(eps_a, eps_b)


def _loose_paired(sim, body, T, n, accel_first=False):
    """The loose loop with the angular acceleration sent too
    (body_imu+body_accel), each tick's two parts in the given order."""
    us, outs = [body.accel.copy()], []
    for k in range(n):
        u0 = body.accel.copy()
        w = body.velocity[3:] + 0.5 * DT * (body.accel[3:] + u0[3:])
        s = T0_NS + k * PERIOD_NS
        calls = [lambda: sim.lockstep_sample(w, u0[:3], stamp_ns=s, publish=outs.append),
                 lambda: sim.lockstep_accel(u0[3:], stamp_ns=s, publish=outs.append)]
        for c in (calls[::-1] if accel_first else calls):
            assert c() is None
        assert len(outs) == k + 1
        o = outs[-1]
        W = sum(Ti @ np.concatenate([o.root_force[i], o.root_moment[i]])
                for i, Ti in enumerate(T))
        w1 = body.velocity[3:] + DT * u0[3:]
        f = body.external(sim.t) + W - body.bias(w1)
        u1 = np.zeros(6)
        kf = body.free
        u1[kf] = np.linalg.solve(body.M6[np.ix_(kf, kf)], f[kf])
        body.velocity = body.velocity + 0.5 * DT * (u0 + u1)
        body.accel = u1
        us.append(u1)
    return np.array(us)


def test_roll_closed_through_the_core_with_body_accel(wing_file):
    """lockstep_topic body_imu+body_accel: each tick takes the angular
    acceleration of its stamp (not the differentiated rate), so a rolling
    body (32 kg m^2, twice the wing's 16 about the root, under 1 N m) closed
    through the core equals Cosimulation's loose loop bit for bit whichever
    part of a tick arrives first, and ends in the uniform angular
    acceleration M / (I_body + I_wing) (to 1e-4: the bending of the
    rolling wing still settling at 300 ticks)."""
    j = DOFS.index("roll")
    F = np.zeros(6)
    F[j] = 1.0

    def body():
        return RigidBody(3.0, inertia_cm=32.0 * np.eye(3), dofs=("roll",),
                         force=lambda t, b: F)
    p = lockstep_params(wing_file, lockstep_topic="body_imu+body_accel")
    ref = Cosimulation(make_transient(load_model(wing_file), p), body(), DT, scheme="loose")
    u_ref = ref.run(300)["u"]
    for accel_first in (False, True):
        sim, _, _ = core(wing_file, lockstep_topic="body_imu+body_accel")
        u = _loose_paired(sim, body(), ref._T, 300, accel_first)
        assert np.array_equal(u, u_ref)
    assert abs(u[-1, j] * 48.0 - 1.0) <= 1e-4
    assert ref.body.velocity[3] > 0.02                 # it really rolls


def test_paired_parts_in_stamp_order_and_tries(wing_file):
    """Parts of several ticks in any interleaving run the ticks in stamp
    order once complete; a missing part holds its tick and the later ones
    (lockstep_waiting); duplicates and body_accel without pairing are
    rejected; a paired try runs once both its parts are there and equals
    the commit."""
    a, _, _ = core(wing_file, lockstep_topic="body_imu+body_accel")
    b, _, _ = core(wing_file, lockstep_topic="body_imu+body_accel")
    oa, ob = [], []
    acc = [np.array([0.5, -0.2, 0.1]) * k for k in range(6)]
    for k in range(6):
        a.lockstep_sample(*motion(k), stamp_ns=T0_NS + k * PERIOD_NS, publish=oa.append)
        a.lockstep_accel(acc[k], stamp_ns=T0_NS + k * PERIOD_NS, publish=oa.append)
    for k in range(6):                                   # all accels first, reversed
        b.lockstep_accel(acc[5 - k], stamp_ns=T0_NS + (5 - k) * PERIOD_NS, publish=ob.append)
    assert ob == [] and b.lockstep_waiting == 6
    for k in (1, 2, 0, 3, 5):
        b.lockstep_sample(*motion(k), stamp_ns=T0_NS + k * PERIOD_NS, publish=ob.append)
    assert len(ob) == 4 and b.lockstep_waiting == 2      # 4 waits for its body_imu, 5 for 4
    b.lockstep_sample(*motion(4), stamp_ns=T0_NS + 4 * PERIOD_NS, publish=ob.append)
    assert np.array_equal(wrenches(oa), wrenches(ob))
    assert [o.stamp_ns for o in ob] == [T0_NS + (k + 1) * PERIOD_NS for k in range(6)]
    s = T0_NS + 6 * PERIOD_NS
    assert "second sample" in (a.lockstep_accel(acc[1], stamp_ns=s)
                               or a.lockstep_accel(acc[1], stamp_ns=s))
    single, _, _ = core(wing_file)
    assert "lockstep_topic" in single.lockstep_accel(acc[1], stamp_ns=T0_NS)
    # a try: nothing until both parts, then the readings of the commit
    s = T0_NS + 7 * PERIOD_NS
    w, f = motion(7)
    assert b.tentative_sample(w, f, stamp_ns=s) == (None, None, None)
    r, stamp, reason = b.tentative_accel(acc[2], stamp_ns=s)
    assert reason is None and stamp == s + PERIOD_NS
    b.lockstep_accel(acc[2], stamp_ns=s, publish=ob.append)
    b.lockstep_sample(w, f, stamp_ns=s, publish=ob.append)
    assert np.array_equal(r.root_moment, ob[-1].root_moment)
