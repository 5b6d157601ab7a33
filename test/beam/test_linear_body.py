"""Body-motion inputs and root-wrench / IMU outputs of the linear model
(beam/linear.py, issue 16 item 6), with and without air.

References, each independent of the linear model's derivation:
* the nonlinear static solution (Transient.solve_static, outputs()) under
  a small constant input, by central differences of step h and h/2: the
  linear model's DC gain D - C A^-1 B is their limit.  The differences'
  error is O(h^2) (measured: it falls 4x per halving), so the Richardson
  combination (4 d(h/2) - d(h)) / 3 is accurate to O(h^4) ~ 1e-9
  relative; tolerance 1e-6 relative to the largest gain of the column.
* closed forms of rigid-body inertia: a uniform body acceleration a_z on
  the straight wing of mass m = 0.75 kg/m x 16 m = 12 kg gives the root
  force -m a_z and the root moment m a_z L/2 (d'Alembert, wing on body).
* the nonlinear transient (generalized-alpha, Newton tolerance 1e-11) under
  a small smooth body-motion input vs scipy.signal.lsim of (A, B, C, D)
  (exact for the piecewise-linear input): the difference is the time
  discretization error, second order in dt (checked: it falls more than
  3x per halving of dt), 3e-5 (root wrench) to 1.2e-4 (IMU) of the peak
  at dt = 1 ms, asserted below 3e-4; without the
  feedthrough D the difference is 100x larger (D is tested, not bypassed).
"""

import numpy as np
import pytest
import yaml
from scipy.signal import lsim

from strainbeam_ros.beam.body_motion import BodyMotion
from strainbeam_ros.beam.linear import state_space
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.errors import ModelError
from strainbeam_ros.formats.load_file import loads_from_dict
from strainbeam_ros.formats.model_file import load_model, model_from_dict

from test_cli import CONFIG

MASS, HALF_SPAN = 12.0, 16.0

OUTS = ["root_force:wing:z", "root_force:wing:x", "root_moment:wing:x",
        "root_moment:wing:y", "root_moment:wing:z", "imu:tip:fz", "imu:tip:wx",
        "station:tip:z"]


def read(m, sim):
    r = sim.outputs()
    H = np.asarray(sim.H)
    k = [u.name for u in m.imus].index("tip")
    return np.array([r.root_force[0, 2], r.root_force[0, 0], r.root_moment[0, 0],
                     r.root_moment[0, 1], r.root_moment[0, 2], r.imu_specific_force[k, 2],
                     r.imu_angular_velocity[k, 0], H[m.stations["tip"].node, 0, 2]])


def hale(aero):
    d = yaml.safe_load(open(CONFIG / ("hale_wing_aero.yaml" if aero else "hale_wing.yaml")))
    d.setdefault("imus", []).append({"name": "tip", "member": "wing", "s": 16.0})
    d["imus"] = [u for u in d["imus"] if u["name"] != "wingtip"]
    return model_from_dict(d, "hale+tip imu")


def static_readings(m, name, h, speed):
    kind, ax = name.split(":")[0], name.split(":")[-1]
    e = np.zeros(3)
    if ax in "xyz":
        e["xyz".index(ax)] = 1.0
    loads = None
    if kind == "force":
        loads = loads_from_dict({"point_loads": [{"station": "tip", "force": list(h * e)}]}, m)
    sim = Transient(m, loads=loads, speed=speed)
    if kind == "body_accel":
        sim.set_inputs(body_motion=BodyMotion(linear_acceleration=h * e))
    elif kind == "body_alpha":
        sim.set_inputs(body_motion=BodyMotion(angular_acceleration=h * e))
    elif kind == "body_rate":
        sim.set_inputs(body_motion=BodyMotion(angular_velocity=h * e))
    elif kind == "flap":
        sim.set_inputs(flaps={ax: h})
    sim.solve_static()
    return read(m, sim)


def check_dc(m, inputs, h, speed=None):
    ss = state_space(m, None, inputs, OUTS, speed=speed)
    dc = ss.D - ss.C @ np.linalg.solve(ss.A, ss.B)
    for j, name in enumerate(inputs):
        d = [(static_readings(m, name, s, speed) - static_readings(m, name, -s, speed)) / (2 * s)
             for s in (h, h / 2)]
        rich = (4 * d[1] - d[0]) / 3
        scale = np.abs(rich).max()
        assert scale > 0
        err = np.abs(rich - dc[:, j]).max() / scale
        assert err < 1e-6, (name, err, rich, dc[:, j])
    return ss, dc


def test_structural_dc_gains_match_the_nonlinear_statics():
    """HALE wing with gravity (sagged equilibrium, no air): a structural
    linear model with body-motion inputs (the model has no 'aero')."""
    m = hale(False)
    inputs = ["body_accel:z", "body_accel:y", "body_alpha:x", "body_alpha:z", "force:tip:z"]
    ss, dc = check_dc(m, inputs, 1e-2)
    assert ss.linear.n_mu == 0 and ss.speed == 0.0
    # rigid inertia: the wing's weight change under a_z is exact at any shape
    assert dc[0, 0] == pytest.approx(-MASS, rel=1e-9)


def test_aero_dc_gains_match_the_nonlinear_statics():
    """HALE wing with air at 25 m/s (no gravity, straight): the body rate
    and angular acceleration also enter the strips' air velocities."""
    m = hale(True)
    inputs = ["body_rate:x", "body_rate:y", "body_alpha:x", "body_accel:z", "flap:aileron"]
    ss, dc = check_dc(m, inputs, 1e-3, speed=25.0)
    # straight wing along -y: the heave acceleration's d'Alembert load
    # -m a_z at the mid span y = -L/2 (no air load: pure bending, no twist)
    assert dc[0, 3] == pytest.approx(-MASS, rel=1e-9)
    assert dc[2, 3] == pytest.approx(MASS * HALF_SPAN / 2, rel=1e-9)
    # the IMU reads the body rate directly: D row = the local frame rows
    # (tip frame of the straight wing: x_local = -y_B), feedthrough exact
    k_wx = OUTS.index("imu:tip:wx")
    assert ss.D[k_wx, 1] == pytest.approx(-1.0, abs=1e-12)
    assert ss.D[k_wx, 0] == pytest.approx(0.0, abs=1e-12)


def transient_vs_linear(m, ss, amp, dt, T=0.1, t_end=0.4):
    t = np.arange(0.0, t_end + 1e-12, dt)
    r = np.where(t < T, 0.5 * (1 - np.cos(np.pi * np.minimum(t, T) / T)), 1.0)
    u = np.outer(r, amp)
    sim = Transient(m, tol=1e-11)
    sim.solve_static()
    base = read(m, sim)
    sim.set_inputs(body_motion=BodyMotion(linear_acceleration=np.outer(u[:, 0], [0, 0, 1]),
                                          angular_acceleration=np.outer(u[:, 1], [1, 0, 0]),
                                          t=t))
    ys = [np.zeros(len(OUTS))]
    for _ in t[1:]:
        sim.step(dt)
        ys.append(read(m, sim) - base)
    return t, u, np.array(ys)


def test_body_motion_response_nonlinear_vs_linear():
    """HALE wing with gravity: a smooth ramp (1-cosine over 0.1 s) of heave
    acceleration 1e-2 m/s^2 and roll acceleration 1e-3 rad/s^2 from the
    static equilibrium; root wrench and tip IMU of the nonlinear transient
    vs the linear model (module docstring for the tolerance)."""
    m = hale(False)
    ss = state_space(m, None, ["body_accel:z", "body_alpha:x"], OUTS)
    amp = np.array([1e-2, 1e-3])
    cols = [OUTS.index(c) for c in ("root_force:wing:z", "root_moment:wing:x",
                                    "imu:tip:fz")]
    errs = []
    for dt in (0.002, 0.001):
        t, u, ys = transient_vs_linear(m, ss, amp, dt)
        _, yl, _ = lsim((ss.A, ss.B, ss.C, ss.D), u, t)
        peak = np.abs(yl[:, cols]).max(0)
        errs.append(np.abs(ys[:, cols] - yl[:, cols]).max(0) / peak)
    assert np.all(errs[1] < 3e-4), errs
    assert np.all(errs[0] / errs[1] > 3.0), errs          # second order in dt
    # the direct feedthrough matters: without D the error is 100x larger
    _, y0, _ = lsim((ss.A, ss.B, ss.C, np.zeros_like(ss.D)), u, t)
    e0 = np.abs(ys[:, cols[:2]] - y0[:, cols[:2]]).max(0) / peak[:2]
    assert np.all(e0 > 100 * errs[1][:2]), (e0, errs[1])


def test_unknown_and_air_inputs_without_aero():
    m = load_model(CONFIG / "hale_wing.yaml")
    with pytest.raises(ModelError, match="needs a model with 'aero'"):
        state_space(m, None, ["flap:aileron"], ["station:tip:z"])
    with pytest.raises(ModelError, match="body_rate"):
        state_space(m, None, ["body_spin:z"], ["station:tip:z"])
    with pytest.raises(ModelError, match="an IMU of wingtip, wing_mid"):
        state_space(m, None, ["body_accel:z"], ["imu:nose:fz"])
    with pytest.raises(ModelError, match="a root member of wing"):
        state_space(m, None, ["body_accel:z"], ["root_force:tail:z"])


def test_structural_linearization_of_an_aero_model_ignores_the_air():
    """linearize_structure on the aero HALE wing: the air is left out, so
    its eigenvalues are the structural modes (beam/modal.py, an independent
    eigen-solve; no damping in this model, relative 1e-6 as in
    test/beam/test_linear.py) and equal those of the model without 'aero'."""
    from strainbeam_ros.beam.flutter import linearize_structure
    from strainbeam_ros.beam.modal import solve_modes
    m = load_model(CONFIG / "hale_wing_aero.yaml")
    lin = linearize_structure(m)
    assert lin.n_mu == 0 and lin.aero is None
    ev = np.linalg.eigvals(lin.A)
    w = np.sort(np.abs(ev.imag[ev.imag > 1e-3]))
    m.aero = None
    for om in solve_modes(m, count=6).omega:
        assert np.min(np.abs(w - om)) < 1e-6 * om


def test_body_rate_about_a_steady_rotation():
    """About a steady yaw rotation w0 = 0.5 rad/s of the load case (the
    equilibrium carries centrifugal loads, the linear model the gyroscopic
    matrix): the body_rate:z and body_rate:x DC gains are the central
    differences (Richardson, as in the module docstring) of the nonlinear
    statics at w0 +- h e."""
    m = hale(False)
    w0 = np.array([0.0, 0.0, 0.5])
    loads = loads_from_dict({"body_motion": {"angular_velocity": list(w0)}}, m)
    ss = state_space(m, loads, ["body_rate:z", "body_rate:x"], OUTS)
    dc = ss.D - ss.C @ np.linalg.solve(ss.A, ss.B)

    def at(w):
        sim = Transient(m, loads=loads)
        sim.set_inputs(body_motion=BodyMotion(angular_velocity=w))
        sim.solve_static()
        return read(m, sim)
    for j, k in enumerate((2, 0)):
        e = np.zeros(3)
        e[k] = 1.0
        d = [(at(w0 + s * e) - at(w0 - s * e)) / (2 * s) for s in (1e-2, 5e-3)]
        rich = (4 * d[1] - d[0]) / 3
        err = np.abs(rich - dc[:, j]).max() / np.abs(rich).max()
        assert err < 1e-6, (k, err, rich, dc[:, j])
    # the yaw rate's centrifugal tension lifts the sagged tip (d z / d w > 0)
    assert dc[OUTS.index("station:tip:z"), 0] > 1e-3, dc[:, 0]
