"""The free aircraft's flight-control design model, sensor outputs
(aero/free_outputs.py through aero/flight_modes.py ``free_state_space``;
docs/theory/flight-dynamics.md Sec. 5): root wrench, virtual IMUs, B's IMU
and odometry, C and D checked against the nonlinear free-flight stepper.

Reference: the nonlinear transient itself (beam/free_step.py, read out by
beam/outputs.py as the node publishes), an independent path from the
central differences of the linear model: a small step input from the trim
of the flexible HALE aircraft, the linear response (exact, by the matrix
exponential, with the feedthrough D u) against the transient's readings
minus the trim's.  Tolerance: 2.5 % of each output's largest response
over 0.6 s at dt = 1.25 ms (the time error of the step input inside the
first step on the fast elastic modes, first order in dt, and the O(du)
nonlinearity), and convergence in dt over the first 0.08 s (_check);
measured figures in the test docstrings.  A wrong D or a missing
acceleration term is an O(1) error of the early samples."""

import dataclasses
import pathlib

import numpy as np
import pytest

from strainbeam_ros.formats.model_file import load_model

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"
FREE = CONFIG / "hale_aircraft_free.yaml"

OUTS = ["root_force:wing_right:z", "root_moment:wing_right:x", "root_moment:wing_right:y",
        "root_force:tail_right:z", "imu:right_tip:fz", "imu:right_tip:wx",
        "imu:body:fx", "imu:body:fz", "imu:body:wy",
        "odom:x", "odom:z", "odom:pitch", "odom:vz", "odom:wy",
        "imu:body:wx", "odom:roll", "odom:y"]
N_LON = 14                          # the longitudinal outputs (the rest stay zero)


def _quasi(m):
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="quasi_steady") for s in m.aero.surfaces))
    return m


@pytest.fixture(scope="module")
def linear():
    from strainbeam_ros.aero.flight_modes import free_state_space
    from strainbeam_ros.aero.trim import trim
    m = _quasi(load_model(FREE))
    r = trim(m, 25.0, controls=["elevator"])
    ss = free_state_space(m, r, inputs=["flap:elevator", "thrust:prop", "gust:z"],
                          outputs=OUTS)
    return m, r, ss


def _readings(m, sim):
    """The outputs OUTS from the nonlinear state, as the node publishes them."""
    from strainbeam_ros.beam.quaternion import euler_from_matrix
    f = sim.flight
    rd = sim.outputs()
    i = {n: k for k, n in enumerate(rd.root_members)}
    u = {n: k for k, n in enumerate(rd.imus)}
    g_B = sim.free.g_body(f.quaternion)
    fsp = f.acceleration - g_B
    eu = euler_from_matrix(f.rotation)
    return np.array([rd.root_force[i["wing_right"], 2], rd.root_moment[i["wing_right"], 0],
                     rd.root_moment[i["wing_right"], 1], rd.root_force[i["tail_right"], 2],
                     rd.imu_specific_force[u["right_tip"], 2],
                     rd.imu_angular_velocity[u["right_tip"], 0],
                     fsp[0], fsp[2], f.angular_velocity[1],
                     f.position[0], f.position[2], eu[1], f.velocity[2],
                     f.angular_velocity[1], f.angular_velocity[0], eu[0], f.position[1]])


def _compare(m, r, ss, j, du, apply, T=0.6, dt=0.0025, every=8):
    from scipy.linalg import expm
    from strainbeam_ros.beam.transient import Transient
    A, B, C, D = ss["A"], ss["B"][:, j:j + 1], ss["C"], ss["D"][:, j]
    n = A.shape[0]
    sim = Transient(m)
    r.apply(sim)
    y0 = _readings(m, sim)
    # the trim's own path: the odometry position perturbation is about it
    f0 = sim.flight
    vw = f0.rotation @ f0.velocity
    ip = [OUTS.index(f"odom:{a}") for a in "xyz"]
    apply(sim)
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n] = A * dt * every
    Z[:n, n:] = B * du * dt * every
    P = expm(Z)
    x = np.zeros(n)
    lin, non = [], []
    for k in range(1, int(round(T / dt)) + 1):
        sim.step(dt)
        if k % every == 0:
            x = P[:n, :n] @ x + P[:n, n]
            lin.append(C @ x + D * du)
            y = _readings(m, sim) - y0
            y[ip] -= vw * sim.t
            non.append(y)
    return np.array(lin), np.array(non)


def _check(m, r, ss, j, du, apply, what):
    """Linear against nonlinear: over 0.6 s at dt = 1.25 ms within 2.5 % of
    each output's peak; over the first 0.08 s (where the step excites the
    fast elastic modes, the error's home) converging to the linear model
    with the step: at dt = 0.3125 ms at most 0.6 times the error at
    0.625 ms (first order: the input's discontinuity inside the first step)
    and below 0.7 % of the peak."""
    lin, non = _compare(m, r, ss, j, du, apply, dt=0.00125, every=16)
    peak = np.abs(lin).max(axis=0)
    assert np.all(peak[:N_LON] > 0), what
    assert np.abs(non[:, N_LON:]).max() < 1e-9 and np.abs(lin[:, N_LON:]).max() < 1e-9
    long = np.abs(lin - non).max(axis=0)[:N_LON] / peak[:N_LON]
    assert np.all(long < 0.025), (what, dict(zip(OUTS, np.round(long, 4))))
    errs = []
    for dt, every in ((0.000625, 32), (0.0003125, 64)):
        l2, n2 = _compare(m, r, ss, j, du, apply, T=0.08, dt=dt, every=every)
        errs.append(np.abs(l2 - n2).max(axis=0)[:N_LON] / peak[:N_LON])
    coarse, fine = errs
    info = (what, dict(zip(OUTS, np.round(fine, 5))))
    assert np.all(fine <= 0.6 * coarse + 1e-4) and np.all(fine < 0.007), info
    return lin, non, long


def test_elevator_step_sensors(linear):
    """A 2 mrad elevator step: root wrenches of wing and tail, the tip IMU,
    B's IMU, the odometry position, Euler pitch and twist (measured: below
    1.4 % of the peaks at 1.25 ms over 0.6 s, the largest on the tail's root
    force in the first samples; below 0.2 % at 0.3125 ms over 0.08 s)."""
    m, r, ss = linear
    du = 2e-3
    _, _, fine = _check(m, r, ss, 0, du, lambda s: s.set_inputs(
        flaps={"elevator": r.controls["elevator"] + du}), "elevator")
    print("elevator step, relative error", dict(zip(OUTS, np.round(fine, 5))))


def test_gust_step_sensors_feedthrough(linear):
    """A 0.025 m/s uniform upward world gust from t = 0: the air loads
    jump at once (measured: below 2.2 % of the peaks at 1.25 ms, B's IMU
    fx the largest; below 0.7 % at 0.3125 ms over 0.08 s); without the feedthrough D u the first sample of the
    wing's root force would miss by far more than the tolerance."""
    m, r, ss = linear
    du, j = 0.025, 2
    lin, non, fine = _check(m, r, ss, j, du, lambda s: s.set_inputs(gust=(0.0, 0.0, du)),
                            "gust")
    print("gust step, relative error", dict(zip(OUTS, np.round(fine, 5))))
    peak = np.abs(lin).max(axis=0)
    for name in ("root_force:wing_right:z", "imu:body:fz", "imu:right_tip:fz"):
        k = OUTS.index(name)
        assert abs(ss["D"][k, j] * du) > 0.1 * peak[k], name
        assert abs(lin[0, k] - ss["D"][k, j] * du - non[0, k]) > 0.05 * peak[k], name


def test_unknown_sensor_names_are_refused(linear):
    from strainbeam_ros.aero.flight_modes import free_state_space
    m, r, _ = linear
    for bad, word in (("root_force:nowing:z", "root members"), ("imu:nose:fz", "IMUs"),
                      ("odom:altitude", "odom:"), ("root_moment:wing_right:q", "root_force")):
        with pytest.raises(ValueError, match=word):
            free_state_space(m, r, inputs=["flap:elevator"], outputs=[bad])


def test_sensors_with_peters_inflow():
    """The file's unsteady strips (Peters inflow states in the model, their
    columns of C and D by the same differences): elevator and gust steps
    within 2.5 % of each output's peak over 0.6 s at dt = 1.25 ms, as the
    quasi-steady model (measured: below 1 % for the elevator, 2.1 % for
    the gust, B's IMU fx the largest)."""
    from strainbeam_ros.aero.flight_modes import free_state_space
    from strainbeam_ros.aero.trim import trim
    m = load_model(FREE)
    assert any(s.model == "unsteady" for s in m.aero.surfaces)
    r = trim(m, 25.0, controls=["elevator"])
    ss = free_state_space(m, r, inputs=["flap:elevator", "gust:z"], outputs=OUTS)
    assert ss["A"].shape[0] > 2 * m.n_strains + 12            # inflow states present
    for j, du, apply in ((0, 2e-3, lambda s: s.set_inputs(
            flaps={"elevator": r.controls["elevator"] + 2e-3})),
            (1, 0.025, lambda s: s.set_inputs(gust=(0.0, 0.0, 0.025)))):
        lin, non = _compare(m, r, ss, j, du, apply, dt=0.00125, every=16)
        peak = np.abs(lin).max(axis=0)
        assert np.all(peak[:N_LON] > 0)
        rel = np.abs(lin - non).max(axis=0)[:N_LON] / peak[:N_LON]
        assert np.all(rel < 0.025), dict(zip(OUTS, np.round(rel, 4)))
        # lateral: zero up to the differences' round-off (measured 4e-9 in
        # the linear model against longitudinal peaks of 1e-2 and more)
        lat = 1e-6 * peak[:N_LON].max()
        assert np.abs(non[:, N_LON:]).max() < lat and np.abs(lin[:, N_LON:]).max() < lat
