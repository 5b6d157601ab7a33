"""The flight-stack inputs and outputs of the simulation core (``WingSim``)
with a fake clock: body_imu / body_accel (FLU and FRD axes, the rate
filter, sample-and-hold, timeout, rejections), nodal_loads, root wrench
and virtual IMU outputs.  No ROS, no DDS, no wall-clock timing.

References: REP-103 (FLU) and the FRD axes of PX4 (a rotation of pi about
x), the rotation between NED and ENU worlds written out as a matrix here;
Newton's second law for a rigid body (specific force, centripetal
acceleration of a point of a spinning rigid body); the engine's own
``solve_static`` for the physics the core must only pass through.
"""

import math

import numpy as np
import pytest

from strainbeam_ros.beam.loads import LoadSet, PointLoad
from strainbeam_ros.beam.quaternion import quat_to_matrix
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node import flight
from strainbeam_ros.node.params import defaults
from strainbeam_ros.node.sim import WingSim

from test_sim import FakeClock, fake_sim, run  # noqa: F401  (the fake-clock helpers)

G = 9.81


@pytest.fixture
def model(tiny_model):
    return load_model(tiny_model)


def flight_model(path, stiff=False, gravity=-G):
    """The test cantilever (1 m, 1 kg/m, span along -y) with gravity and two
    IMUs; ``stiff``: 1e4 times stiffer (a near-rigid wing)."""
    k = 1.0e4 if stiff else 1.0
    path.write_text(f"""\
gravity: [0.0, 0.0, {gravity}]
members:
  - name: wing
    root:
      position: [0.0, 0.0, 0.0]
      axes: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    length: 1.0
    elements: 4
    section:
      mass_per_length: 1.0
      cg: [0.0, 0.0]
      inertia: {{xx: 1.3e-3, yy: 5.0e-5, zz: 1.25e-3}}
      stiffness: {{EA: {1e6 * k}, GJ: {80.0 * k}, EIy: {50.0 * k}, EIz: {1.25e3 * k}}}
      damping: 0.01
stations:
  tip: {{member: wing, s: 1.0}}
imus:
  - {{name: tip_imu, member: wing, s: 1.0}}
  - {{name: mid_imu, member: wing, s: 0.5}}
""")
    return load_model(path)


def real_sim(model, **kw):
    clock = FakeClock()
    logs = []
    p = {**defaults(), "dt": 0.01, **kw}
    sim = WingSim(model, p, clock=clock, stamp_clock=clock.ns,
                  log=lambda level, text, throttle=False: logs.append((level, text)))
    return sim, clock, logs


# ------------------------------------------------------------------ frames
def test_frd_vectors_and_attitude_become_flu():
    """FRD -> FLU is the rotation of pi about x: (x, y, z) -> (x, -y, -z);
    an FRD attitude in a NED world becomes q_ENU_FLU with R = R_EN R R_FB,
    R_EN = [[0,1,0],[1,0,0],[0,0,-1]] (NED -> ENU), R_FB = diag(1,-1,-1)."""
    assert np.array_equal(flight.to_flu([1.0, 2.0, 3.0], "FRD"), [1.0, -2.0, -3.0])
    assert np.array_equal(flight.to_flu([1.0, 2.0, 3.0], "FLU"), [1.0, 2.0, 3.0])
    R_EN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    R_FB = np.diag([1.0, -1.0, -1.0])
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        got = quat_to_matrix(flight.attitude_to_flu(q, "FRD"))
        assert np.allclose(got, R_EN @ quat_to_matrix(q) @ R_FB, atol=1e-12)
    # level flight heading north in PX4 (identity in NED/FRD) is heading
    # north in ENU/FLU: body x along world y (north), body z up
    R = quat_to_matrix(flight.attitude_to_flu([0, 0, 0, 1.0], "FRD"))
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0]) and np.allclose(R @ [0, 0, 1], [0, 0, 1])


def test_body_imu_held_in_flu_for_frd_input(model):
    """An FRD sample (PX4 at rest: specific force (0, 0, -9.81)) is held
    as FLU (0, 0, +9.81) and handed to the stepper as a sample-and-hold
    specific-force BodyMotion."""
    sim, tr, clock, _ = fake_sim(model, body_axes="FRD")
    assert sim.receive_body_imu([0.1, 0.2, 0.3], [0.0, 0.0, -G], "base_link_frd") is None
    s = sim.body_motion["imu"]
    assert np.array_equal(s.w, [0.1, -0.2, -0.3]) and np.array_equal(s.f, [0.0, 0.0, G])
    run(sim, clock, 1)
    bm = tr.body_motion
    assert bm.specific_force
    w, alpha, f = bm.values(123.0)        # held whatever the time
    assert np.array_equal(w, [0.1, -0.2, -0.3]) and np.array_equal(f, [0.0, 0.0, G])
    assert np.array_equal(alpha, np.zeros(3))    # first sample: no derivative yet
    assert sim.diagnostics()["body_motion_held"] is True


def test_bad_body_messages_rejected_and_counted(model):
    """NaN, Inf, a foreign frame, absurd rate / specific force / angular
    acceleration, a non-unit quaternion, a nodal_loads array of the wrong
    layout: none is held, each counted by kind, the report is WARN."""
    sim, tr, clock, _ = fake_sim(model, max_angular_velocity=10.0, max_specific_force=100.0)
    assert sim.receive_body_imu([np.nan, 0, 0], [0, 0, G])
    assert sim.receive_body_imu([0, 0, 0], [0, np.inf, G])
    assert "not the body frame" in sim.receive_body_imu([0, 0, 0], [0, 0, G], "map")
    assert sim.receive_body_imu([0, 0, 0], [0, 0, G], "base_link_frd")   # FLU: no _frd frame
    assert "max_angular_velocity" in sim.receive_body_imu([11.0, 0, 0], [0, 0, G])
    assert "max_specific_force" in sim.receive_body_imu([0, 0, 0], [0, 0, 101.0])
    assert "unit quaternion" in sim.receive_body_imu([0, 0, 0], [0, 0, G],
                                                     orientation=[0, 0, 0, 2.0])
    assert sim.receive_body_accel([0, 0, np.nan])
    assert "max_angular_acceleration" in sim.receive_body_accel([0, 0, 1e4])
    n = model.n_nodes
    assert "layout" in sim.receive_nodal_loads(np.zeros(6 * (n - 1)), [n - 1, 6])
    assert sim.receive_nodal_loads(np.zeros(6 * n + 1), [n, 6])          # data too long
    assert sim.receive_nodal_loads(np.zeros(6 * n), [6, n])               # transposed
    bad = np.zeros((n, 6))
    bad[-1, 2] = np.nan
    assert sim.receive_nodal_loads(bad.ravel(), [n, 6])
    assert sim.rejected == 13
    assert sim.rejected_by_kind["non_finite"] == 4
    assert sim.rejected_by_kind["frame"] == 2
    assert sim.rejected_by_kind["range"] == 4
    assert sim.rejected_by_kind["layout"] == 3
    assert len(sim.body_motion) == 0 and len(sim.nodal_loads) == 0
    run(sim, clock, 2)
    assert getattr(tr, "body_motion", None) is None
    rep = sim.report()
    assert rep.level == "WARN" and rep.values["rejected_messages"] == 13


def test_body_motion_timeout_back_to_gravity_with_a_warning(model):
    """Held while renewed; not renewed for body_motion_timeout: dropped
    (the stepper gets None: the model's gravity, no motion), one warning,
    counted; 0 holds forever."""
    sim, tr, clock, logs = fake_sim(model, body_motion_timeout=0.5)
    sim.receive_body_imu([0, 0, 1.0], [0, 0, G])
    for _ in range(4):
        run(sim, clock, 10)                 # 0.1 s
        sim.receive_body_imu([0, 0, 1.0], [0, 0, G])
    assert tr.body_motion is not None
    run(sim, clock, 60)                     # 0.6 s without a message
    assert tr.body_motion is None and "imu" not in sim.body_motion
    warns = [t for lv, t in logs if lv == "warning"]
    assert len(warns) == 1 and "back to the model's gravity" in warns[0]
    assert sim.diagnostics()["body_motion_timeouts"] == 1
    sim2, tr2, clock2, _ = fake_sim(model, body_motion_timeout=0.0)
    sim2.receive_body_imu([0, 0, 1.0], [0, 0, G])
    run(sim2, clock2, 500)
    assert tr2.body_motion is not None


def test_angular_acceleration_filter_closed_form(model):
    """w = a t sampled every dt: the finite difference is a exactly, so the
    backward-Euler low-pass gives alpha_k = a (1 - r^k), r = tau/(tau+dt)
    (k samples after the first); tau = 0: a from the second sample; a held
    body_accel replaces the filtered value and its expiry brings it back."""
    a = np.array([0.0, 0.5, -2.0])
    dt, tau = 0.01, 0.03
    sim, tr, clock, _ = fake_sim(model, body_accel_tau=tau)
    r = tau / (tau + dt)
    for k in range(20):
        sim.receive_body_imu(a * k * dt, [0, 0, G], stamp=1000.0 + k * dt)
        assert np.allclose(sim.body_motion["imu"].alpha, a * (1 - r ** k), rtol=1e-9,
                           atol=1e-12)
    sim0, _, _, _ = fake_sim(model, body_accel_tau=0.0)
    sim0.receive_body_imu(np.zeros(3), [0, 0, G], stamp=5.0)
    sim0.receive_body_imu(a * dt, [0, 0, G], stamp=5.0 + dt)
    assert np.allclose(sim0.body_motion["imu"].alpha, a, rtol=1e-9)
    # a stamp that does not advance leaves alpha as it was
    before = sim0.body_motion["imu"].alpha
    sim0.receive_body_imu(a * 5 * dt, [0, 0, G], stamp=5.0 + dt)
    assert np.array_equal(sim0.body_motion["imu"].alpha, before)
    # body_accel wins while held
    sim.receive_body_accel([1.0, 2.0, 3.0])
    run(sim, clock, 1)
    assert np.array_equal(tr.body_motion.values(0.0)[1], [1.0, 2.0, 3.0])


# ------------------------------------------------------------------ physics
def test_specific_force_at_rest_is_gravity_and_scales_the_root_force(tmp_path):
    """Newton: an IMU at rest reads +g up, so holding f = (0, 0, 9.81)
    gives exactly the static state under the model's gravity (round-off);
    f = 2.5 g up (a 2.5 g pull-up) gives the root force -m f (total mass m
    = 1 kg, the exact discrete equilibrium of the root wrench), and the
    static solution the engine finds with a gravity of -2.5 g."""
    m = flight_model(tmp_path / "w.yaml")
    sim, clock, _ = real_sim(m)
    ref = solve_static(m, LoadSet())
    sim.receive_body_imu([0, 0, 0], [0, 0, G])
    ok, msg = sim.solve_static()
    assert ok, msg
    assert np.allclose(sim.eps, ref.eps, atol=1e-12, rtol=0)
    sim.pause(True)
    out = sim.tick()
    assert out.root_members == ["wing"]
    assert np.allclose(out.root_force[0], [0, 0, -G], atol=1e-10)
    sim.receive_body_imu([0, 0, 0], [0, 0, 2.5 * G])
    assert sim.solve_static()[0]
    out = sim.tick()
    assert np.allclose(out.root_force[0], [0, 0, -2.5 * G], atol=1e-10)
    m25 = flight_model(tmp_path / "w25.yaml", gravity=-2.5 * G)
    ref25 = solve_static(m25, LoadSet())
    assert np.allclose(sim.eps, ref25.eps, atol=1e-9)
    # the root moment of that equilibrium about the root point: the wing's
    # weight times the centroid's arm, from the nodes' own positions
    assert out.root_moment[0][0] > 0 and abs(out.root_moment[0][0]) <= 2.5 * G * 0.5 + 1e-9


def test_stiff_spinning_wing_imu_reads_rigid_body_kinematics(tmp_path):
    """A near-rigid wing whose body spins at Omega about z (fed as FRD,
    PX4's axes: w = (0, 0, -Omega), f = (0, 0, -9.81)): the tip IMU at p =
    (0, -1, 0) reads f + Omega x (Omega x p) = (0, Omega^2, 9.81) (body),
    i.e. (-Omega^2, 0, 9.81) in its frame (x outboard = -y, y forward, z
    up), and the rate (0, 0, Omega).  Tolerance: the static deflection of
    the stiff wing tilts the frame by ~1e-5 rad."""
    m = flight_model(tmp_path / "stiff.yaml", stiff=True)
    sim, clock, _ = real_sim(m, body_axes="FRD")
    Om = 2.0
    assert sim.receive_body_imu([0, 0, -Om], [0, 0, -G], "base_link") is None
    assert sim.solve_static()[0]
    sim.pause(True)
    out = sim.tick()
    i = out.imus.index("tip_imu")
    assert np.allclose(out.imu_specific_force[i], [-Om ** 2, 0.0, G], atol=1e-4)
    assert np.allclose(out.imu_angular_velocity[i], [0.0, 0.0, Om], atol=Om * 1e-5)
    j = out.imus.index("mid_imu")
    assert np.allclose(out.imu_specific_force[j], [-0.5 * Om ** 2, 0.0, G], atol=1e-4)
    assert out.imu_orientation is None
    # with an attitude: the IMU frame in the world is attitude * node frame
    q = flight.attitude_to_flu([0, 0, math.sin(0.2), math.cos(0.2)], "FRD")
    sim.receive_body_imu([0, 0, -Om], [0, 0, -G], orientation=[0, 0, math.sin(0.2),
                                                               math.cos(0.2)])
    out = sim.tick()
    R = quat_to_matrix(out.imu_orientation[i])
    Rn = out.H[m.imus[i].node, 1:4].T            # columns w_x, w_y, w_z
    assert np.allclose(R, quat_to_matrix(q) @ Rn, atol=1e-9)


def test_nodal_loads_equal_point_loads_and_zero_removes(tmp_path):
    """A nodal_loads array with one row at the tip node is the same dead
    point load as loads/tip (the engine's static solution); an all-zero
    array removes it; rows show as load arrows."""
    m = flight_model(tmp_path / "w.yaml", gravity=0.0)
    sim, clock, _ = real_sim(m)
    tip = m.stations["tip"].node
    a = np.zeros((m.n_nodes, 6))
    a[tip] = [0.0, 0.0, 3.0, 0.1, 0.0, 0.0]
    assert sim.receive_nodal_loads(a.ravel(), [m.n_nodes, 6]) is None
    assert sim.solve_static()[0]
    ref = solve_static(m, LoadSet(point=[PointLoad(tip, np.array([0, 0, 3.0]),
                                                   np.array([0.1, 0, 0]))]))
    assert np.allclose(sim.eps, ref.eps, atol=1e-12)
    out = sim.tick()
    assert [(n, f.tolist(), fol) for n, f, fol in out.point_loads] == [(tip, [0, 0, 3.0],
                                                                         False)]
    assert sim.diagnostics()["active_nodal_loads"] == 1
    # with a data_offset
    assert sim.receive_nodal_loads(np.r_[7.0, np.zeros(6 * m.n_nodes)], [m.n_nodes, 6],
                                   offset=1) is None
    assert len(sim.nodal_loads) == 0
    assert sim.solve_static()[0]
    assert np.allclose(sim.eps, solve_static(m, LoadSet()).eps, atol=1e-12)


def test_outputs_of_every_tick_finite_and_absent_for_a_fake(tmp_path, model):
    """Every tick of the real stepper carries a finite root wrench per root
    member and a reading per IMU; a stepper without ``outputs`` (the fake)
    gives none."""
    m = flight_model(tmp_path / "w.yaml")
    sim, clock, _ = real_sim(m)
    sim.receive_body_imu([0.1, 0.0, 0.2], [1.0, 0.0, G])
    for _ in range(5):
        out = sim.tick()
        clock.advance(0.01)
        assert out.root_force.shape == (1, 3) and out.imu_specific_force.shape == (2, 3)
        assert np.all(np.isfinite(out.root_moment)) and np.all(np.isfinite(
            out.imu_angular_velocity))
    fsim, _, fclock, _ = fake_sim(model)
    assert fsim.tick().root_force is None


def test_rate_filter_restarts_when_the_sender_clock_goes_back():
    """A sender that restarts its clock (stamps going back) restarts the
    angular-rate derivative at zero instead of freezing the last alpha;
    stamps closer than MIN_DT give no derivative."""
    from strainbeam_ros.node.flight import RateDifferentiator
    f = RateDifferentiator()
    f.update([0, 0, 0], 1000.00, 0.0)
    a = f.update([0, 0, 1.0], 1000.01, 0.0)
    assert a[2] == pytest.approx(100.0)
    assert np.all(f.update([0, 0, 1.0], 1.00, 0.0) == 0.0)        # clock went back
    assert f.t == 1.00
    assert np.all(f.update([0, 0, 5.0], 1.00 + 1e-9, 0.0) == 0.0)  # too close: unchanged
