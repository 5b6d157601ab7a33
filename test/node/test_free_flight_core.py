"""``flight_mode: free`` in the node core (WingSim, node/free_flight.py) with a
fake free-flight stepper and a fake clock: no ROS, no solver.

The fake stepper flies a point mass (the model's body mass, no air) under
world gravity and its thrust, so its states have closed forms: free fall
z = z0 - g t^2 / 2 (the trapezoidal position update of a velocity linear
in t is exact), a specific force of T/m along the thruster in level
attitude, 0 in free fall.  What is tested is the core's mechanism: inputs
into ``set_inputs(thrust=, wind=)``, refused flight-stack inputs, the REP-105
frame conversions (against rotation matrices built by hand), the hold
below ground or on a diverged state (no NaN out, ERROR, no more steps
until reset), trim and reset.  The real stepper's physics is F1's and F2's
(test/beam/)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from conftest import write_cantilever
from strainbeam_ros.beam.free_flight import FlightState, quat_from_euler
from strainbeam_ros.beam.loads import LoadSet
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node import free_flight as ff
from strainbeam_ros.node.params import StartupError, defaults, validate
from strainbeam_ros.node.sim import WingSim

G = 9.81
MASS = 50.0


class FakeClock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t

    def advance(self, dt):
        self.t += dt


def free_model(tmp_path, z0=100.0, world="ENU", v0=(0.0, 0.0, 0.0), thrusters=True):
    path = write_cantilever(tmp_path / "free.yaml", n=4)
    data = yaml.safe_load(path.read_text())
    del data["gravity"]                         # the world's default (9.81 down)
    data["body"] = {"mass": MASS, "inertia": {"xx": 10.0, "yy": 10.0, "zz": 10.0}}
    if thrusters:
        data["body"]["thrusters"] = [{"name": "prop", "position": [0.0, 0.0, 0.0],
                                      "direction": [1.0, 0.0, 0.0]}]
    pos = [0.0, 0.0, z0] if world == "ENU" else [0.0, 0.0, -z0]
    data["free_flight"] = {"world": world, "initial": {"position": pos,
                                                       "velocity": list(v0)}}
    path.write_text(yaml.safe_dump(data))
    return load_model(path)


class FakeFree:
    """A point mass in free flight (the Stepper protocol plus ``flight``,
    ``set_flight``, ``reset(eps=)`` and the thrust / wind inputs)."""

    def __init__(self, model, aero=True):
        from strainbeam_ros.aero.strips import AirData
        # the air's half of the stepper the core talks to (no air loads here)
        self.aero = SimpleNamespace(air=AirData(np.array([-20.0, 0.0, 0.0]), 0.09),
                                    flap_names=["elevator"]) if aero else None
        self.model = model
        spec = model.free_flight
        self.spec = spec
        self.g_w = np.asarray(model.gravity, float)
        self.dirs = {t.name: np.asarray(t.direction) for t in model.body.thrusters}
        self.inputs = []
        self.thrust = {}
        self.wind = np.zeros(3)
        self.loads = LoadSet()
        self.stats = dict(iterations=2, residual=1e-10, substeps=1, constraint_violation=0.0)
        self.nan = False
        self.steps = 0
        self._n = (model.n_nodes, model.n_elements)
        self.reset()

    def reset(self, eps=None, eps_dot=None, mu=None):
        self.t = 0.0
        self.H = np.zeros((self._n[0], 4, 3))
        self.eps = np.zeros((self._n[1], 4)) if eps is None else np.array(eps, float)
        s = self.spec
        self.p = np.array(s.position, float)
        self.q = np.array(s.quaternion, float)
        self.v = np.zeros(3) if s.velocity is None else np.array(s.velocity, float)
        self.w = np.array(s.angular_velocity, float)
        self.a = self._accel()

    def _R(self):
        w, x, y, z = self.q
        from strainbeam_ros.beam.quaternion import quat_to_matrix
        return quat_to_matrix([x, y, z, w])

    def _accel(self):
        F = sum((T * self.dirs[n] for n, T in self.thrust.items()), np.zeros(3))
        return F / MASS + self._R().T @ self.g_w          # B components, w = 0

    @property
    def state(self):
        return (self.t, self.p.copy(), self.v.copy(), self.eps.copy())

    @state.setter
    def state(self, s):
        self.t, self.p, self.v, self.eps = s[0], s[1].copy(), s[2].copy(), s[3].copy()

    @property
    def flight(self):
        v = np.full(3, np.nan) if self.nan else self.v.copy()
        return FlightState(self.p.copy(), self.q.copy(), v, self.w.copy(), self.a.copy(),
                           np.zeros(3))

    def set_flight(self, fs):
        self.p = np.array(fs.position, float)
        self.q = np.array(fs.quaternion, float)
        self.v = np.array(fs.velocity, float)
        self.w = np.array(fs.angular_velocity, float)

    def set_inputs(self, **kw):
        self.inputs.append(kw)
        if "thrust" in kw:
            self.thrust = dict(kw["thrust"])
        if "wind" in kw:
            self.wind = np.array(kw["wind"], float)
        return self

    def step(self, h):
        self.steps += 1
        a = self._accel()
        v1 = self.v + h * a
        R = self._R()
        self.p = self.p + 0.5 * h * (R @ self.v + R @ v1)
        self.v, self.a = v1, a
        self.t += h

    def solve_static(self):
        raise AssertionError("no static solution in free flight")

    def lift_distribution(self):
        return None


def make_sim(model, aero=True, **params):
    p = defaults()
    p.update(flight_mode="free", dt=0.01, rate_hz=100.0)
    p.update(params)
    assert validate(p) == []
    clock = FakeClock()
    tr = FakeFree(model, aero)
    logs = []
    sim = WingSim(model, p, transient=tr, clock=clock, stamp_clock=lambda: 10**18,
                  log=lambda lvl, text, throttle=False: logs.append((lvl, text)))
    return sim, tr, clock, logs


def run(sim, clock, n):
    outs = []
    for _ in range(n):
        outs.append(sim.tick())
        clock.advance(0.01)
    return outs


# ---------------------------------------------------------------- parameters
def test_flight_mode_validation():
    p = defaults()
    assert p["flight_mode"] == "prescribed" and p["trim_controls"] == []
    p["flight_mode"] = "flying"
    assert any(e.startswith("flight_mode:") for e in validate(p))
    p = defaults()
    p["start_trimmed"] = True
    assert any("start_trimmed: needs flight_mode free" in e for e in validate(p))
    p = defaults()
    p.update(flight_mode="free", start_static=True)
    assert any(e.startswith("start_static:") for e in validate(p))
    p = defaults()
    p["trim_controls"] = ["elevator", " "]
    assert any(e.startswith("trim_controls:") for e in validate(p))


def test_free_needs_a_free_flight_model(tmp_path):
    model = load_model(write_cantilever(tmp_path / "w.yaml"))
    p = defaults()
    p["flight_mode"] = "free"
    with pytest.raises(StartupError, match="no 'free_flight' block"):
        WingSim(model, p, model_file="w.yaml", transient=FakeFree(free_model(tmp_path)))


# ---------------------------------------------------------------- inputs
def test_thrust_and_wind_reach_the_stepper(tmp_path):
    model = free_model(tmp_path)
    sim, tr, clock, _ = make_sim(model)
    assert sim.receive_thrust("prop", 100.0) is None
    assert sim.receive_wind([3.0, -1.0, 0.5], "odom") is None
    assert sim.receive_gust([0.0, 0.0, 2.0], "") is None
    sim.tick()
    assert tr.thrust == {"prop": 100.0}
    np.testing.assert_array_equal(tr.wind, [3.0, -1.0, 2.5])     # wind + gust, ENU world
    # a zero gust removes it; the wind stays
    sim.receive_gust([0.0, 0.0, 0.0])
    sim.tick()
    np.testing.assert_array_equal(tr.wind, [3.0, -1.0, 0.5])
    # unchanged inputs are not handed over again
    n = len(tr.inputs)
    sim.tick()
    assert len(tr.inputs) == n


def test_bad_free_flight_messages_are_rejected_and_counted(tmp_path):
    model = free_model(tmp_path)
    sim, tr, clock, _ = make_sim(model)
    assert "no thruster 'jet'" in sim.receive_thrust("jet", 1.0)
    assert "NaN" in sim.receive_thrust("prop", math.nan)
    assert "max_force" in sim.receive_thrust("prop", 2e6)
    assert "world frame 'odom'" in sim.receive_wind([1.0, 0, 0], "base_link")
    assert "NaN" in sim.receive_wind([math.inf, 0, 0])
    assert "max_airspeed" in sim.receive_gust([500.0, 0, 0], "odom")
    # the node is the vehicle: no body motion or air velocity from outside
    for reason in (sim.receive_body_imu([0, 0, 0], [0, 0, 9.81]),
                   sim.receive_body_accel([0, 0, 0])):
        assert reason == ff.NOT_IN_FREE_FLIGHT
    assert sim.rejected == 8
    assert sim.rejected_by_kind["unknown_target"] == 3
    assert sim.rejected_by_kind["frame"] == 1
    sim.tick()
    assert tr.thrust == {"prop": 0.0}                    # nothing accepted
    d = sim.diagnostics()
    assert d["flight_mode"] == "free" and d["active_thrusts"] == 0


def test_wind_needs_aero(tmp_path):
    model = free_model(tmp_path)
    sim, tr, clock, _ = make_sim(model, aero=False)
    assert "no 'aero' block" in sim.receive_wind([1.0, 0.0, 0.0])
    sim.tick()
    assert not any("wind" in kw for kw in tr.inputs)


def test_thrust_in_prescribed_mode_is_refused(tmp_path):
    model = free_model(tmp_path)
    p = defaults()
    from test_sim import FakeTransient
    clock = FakeClock()
    sim = WingSim(model, p, transient=FakeTransient(model, clock), clock=clock)
    assert "flight_mode free" in sim.receive_thrust("prop", 1.0)
    assert "flight_mode free" in sim.receive_wind([1.0, 0.0, 0.0])
    assert sim.tick().flight is None


def test_thrust_times_out_with_load_timeout(tmp_path):
    model = free_model(tmp_path)
    sim, tr, clock, logs = make_sim(model, load_timeout=0.5)
    sim.receive_thrust("prop", 10.0)
    run(sim, clock, 10)
    assert tr.thrust == {"prop": 10.0}
    run(sim, clock, 60)
    assert tr.thrust == {"prop": 0.0}
    assert any("thrust/prop: no message" in t for _, t in logs)


# ---------------------------------------------------------------- outputs
def test_free_fall_odom_and_body_imu(tmp_path):
    """Free fall from rest: z = z0 - g t^2/2, v_z = -g t, specific force 0;
    then full thrust along x: specific force T/m forward (and + g up would
    be a resting IMU; here it still falls: f = (T/m, 0, 0))."""
    model = free_model(tmp_path, z0=100.0)
    sim, tr, clock, _ = make_sim(model)
    out = run(sim, clock, 50)[-1]
    t = out.t
    assert t == pytest.approx(0.5)
    f = out.flight
    np.testing.assert_allclose(f.position, [0.0, 0.0, 100.0 - 0.5 * G * t * t], atol=1e-12)
    np.testing.assert_allclose(f.velocity, [0.0, 0.0, -G * t], atol=1e-12)
    np.testing.assert_allclose(f.orientation, [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(f.specific_force, 0.0, atol=1e-12)
    np.testing.assert_allclose(f.acceleration, [0.0, 0.0, -G], atol=1e-12)
    sim.receive_thrust("prop", 200.0)
    f = run(sim, clock, 2)[-1].flight
    np.testing.assert_allclose(f.specific_force, [200.0 / MASS, 0.0, 0.0], atol=1e-12)


def test_frames_of_a_ned_model(tmp_path):
    """A NED model: odom is ENU, base_link FLU.  B (FRD) pitched up 10 deg,
    heading 30 deg east of north; the output attitude must be R_ENU_NED
    R_NED_FRD R_FRD_FLU (matrices written out here), the position (e, n, -d)."""
    spec_q = quat_from_euler(0.0, math.radians(10.0), math.radians(30.0))   # wxyz, FRD->NED
    fs = FlightState(np.array([100.0, 50.0, -20.0]), spec_q, np.array([25.0, 1.0, 2.0]),
                     np.array([0.1, 0.2, 0.3]), np.zeros(3), np.zeros(3))
    out = ff.flight_output(fs, "NED", [0.0, 0.0, G])
    np.testing.assert_allclose(out.position, [50.0, 100.0, 20.0])
    np.testing.assert_allclose(out.velocity, [25.0, -1.0, -2.0])
    np.testing.assert_allclose(out.angular_velocity, [0.1, -0.2, -0.3])
    cy, sy = math.cos(math.radians(30)), math.sin(math.radians(30))
    cp, sp = math.cos(math.radians(10)), math.sin(math.radians(10))
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    R_ned_frd = Rz @ Ry
    R_enu_ned = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    R_frd_flu = np.diag([1.0, -1.0, -1.0])
    from strainbeam_ros.beam.quaternion import quat_to_matrix
    np.testing.assert_allclose(quat_to_matrix(out.orientation),
                               R_enu_ned @ R_ned_frd @ R_frd_flu, atol=1e-12)
    # at rest: the IMU reads +g along the FLU z axis rotated into base_link
    R_enu_flu = R_enu_ned @ R_ned_frd @ R_frd_flu
    np.testing.assert_allclose(out.specific_force, R_enu_flu.T @ [0.0, 0.0, G], atol=1e-12)


def test_ned_wind_goes_into_the_model_world(tmp_path):
    model = free_model(tmp_path, world="NED")
    sim, tr, clock, _ = make_sim(model)
    sim.receive_wind([1.0, 2.0, 3.0], "odom")              # east, north, up
    sim.tick()
    np.testing.assert_array_equal(tr.wind, [2.0, 1.0, -3.0])  # north, east, down
    assert sim.tick().flight.position[2] == pytest.approx(100.0, abs=0.01)


# ---------------------------------------------------------------- holds
def test_below_ground_holds_and_reports_until_reset(tmp_path):
    """From 1 m in free fall the ground (altitude 0) is reached at
    sqrt(2/g) = 0.4515 s: the node holds the last state above it, reports
    ERROR, steps no more, publishes no NaN; reset flies again."""
    model = free_model(tmp_path, z0=1.0)
    sim, tr, clock, logs = make_sim(model)
    outs = run(sim, clock, 80)
    t_ground = math.sqrt(2.0 / G)
    held = outs[-1]
    assert held.t == pytest.approx(math.floor(t_ground / 0.01) * 0.01)
    assert held.flight.position[2] >= 0.0
    assert sim.flight_hold.startswith("below ground")
    steps = tr.steps
    run(sim, clock, 10)
    assert tr.steps == steps                              # held: no more steps
    rep = sim.report()
    assert rep.level == "ERROR" and "below ground" in rep.message
    assert rep.values["flight_holds"] == 1
    for o in outs:
        assert np.all(np.isfinite(o.H)) and np.all(np.isfinite(o.flight.position))
    # a new thrust message does not resume (only reset or trim do)
    sim.receive_thrust("prop", 5.0)
    run(sim, clock, 3)
    assert tr.steps == steps
    ok, msg = sim.reset()
    assert ok and "initial state" in msg and "1 thrust(s) kept" in msg
    assert sim.flight_hold == "" and sim.t == 0.0
    run(sim, clock, 5)
    assert tr.steps == steps + 5 and tr.thrust == {"prop": 5.0}
    assert sim.report().level == "OK"


def test_a_start_below_ground_refuses_to_start(tmp_path):
    model = free_model(tmp_path, z0=5.0)
    with pytest.raises(StartupError, match="initial state is below ground: B's origin at "
                                           "altitude 5 m < ground_altitude 10 m"):
        make_sim(model, ground_altitude=10.0)


def test_ground_altitude_counts_every_node(tmp_path):
    model = free_model(tmp_path, z0=10.0)
    sim, tr, clock, _ = make_sim(model, ground_altitude=9.0)
    tr.H[-1, 0] = [0.0, -1.0, -1.5]                       # a node 1.5 m below B
    tr.step(0.0)
    sim._check_state(clock())
    assert "node" in sim.flight_hold and "8.5" in sim.flight_hold


def test_diverged_state_holds_and_never_publishes_nan(tmp_path):
    model = free_model(tmp_path)
    sim, tr, clock, _ = make_sim(model)
    good = run(sim, clock, 5)[-1]
    tr.nan = True
    outs = run(sim, clock, 5)
    assert sim.flight_hold.startswith("diverged")
    for o in outs:
        assert o.t == good.t
        for v in (o.flight.position, o.flight.velocity, o.flight.orientation,
                  o.flight.specific_force):
            assert np.all(np.isfinite(v))
    assert sim.report().level == "ERROR"
    tr.nan = False
    sim.reset()
    assert sim.tick().flight is not None and sim.flight_hold == ""


def test_faster_than_max_airspeed_is_diverged(tmp_path):
    model = free_model(tmp_path, v0=(150.0, 0.0, 0.0))
    sim, tr, clock, _ = make_sim(model)
    sim.tick()
    assert sim.flight_hold == ""
    sim.set_params({"max_airspeed": 100.0})
    sim.tick()
    assert "exceeds max_airspeed" in sim.flight_hold
    assert sim.solve_static()[0] is False


# ---------------------------------------------------------------- trim and reset
def fake_trim(calls):
    def trim(model, speed, climb_angle=0.0, bank=0.0, controls=(), thrusters=()):
        calls.append(dict(speed=speed, controls=controls, thrusters=thrusters))
        fs = FlightState(np.array([0.0, 0.0, 500.0]), quat_from_euler(0.0, 0.05, 0.0),
                         np.array([speed, 0.0, 0.0]), np.zeros(3))
        eps = np.full((model.n_elements, 4), 1e-4)
        return SimpleNamespace(pitch=0.05, alpha=0.05, controls={"elevator": -0.02},
                               thrust={"prop": 12.5}, eps=eps, flight=fs)
    return trim


def test_start_trimmed_trim_service_and_reset(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(ff, "_trim_function", lambda: fake_trim(calls))
    model = free_model(tmp_path, v0=(20.0, 0.0, 0.0))
    sim, tr, clock, logs = make_sim(model, start_trimmed=True, trim_controls=["elevator"])
    sim.start_trimmed()                     # what from_params does
    assert calls == [dict(speed=20.0, controls=("elevator",), thrusters=("prop",))]
    assert tr.thrust == {"prop": 12.5}
    np.testing.assert_array_equal(tr.eps, 1e-4)
    assert sim.current_flaps() == {"elevator": -0.02}
    flaps = [kw["flaps"] for kw in tr.inputs if "flaps" in kw]
    assert flaps[-1] == {"elevator": -0.02}               # the trim's, into the stepper
    sim.receive_flap("elevator", 0.05)
    sim.tick()
    assert [kw["flaps"] for kw in tr.inputs if "flaps" in kw][-1] == {"elevator": 0.05}
    out = sim.tick()
    np.testing.assert_allclose(out.flight.velocity, [20.0, 0.0, 0.0], atol=0.2)
    # a thrust message overrides the trim's; reset keeps it and returns to the trim
    sim.receive_thrust("prop", 30.0)
    run(sim, clock, 20)
    assert tr.thrust == {"prop": 30.0}
    ok, msg = sim.reset()
    assert ok and "trimmed start state" in msg and sim.t == 0.0
    # at the file's initial position (100 m), not the trim's (500 m); solved once
    assert tr.p[2] == 100.0 and len(calls) == 1
    # ~/trim at a new trim_speed: solved again, t = 0
    sim.set_params({"trim_speed": 30.0})
    ok, msg = sim.trim()
    assert ok and "trimmed at 30 m/s" in msg and "prop 12.5 N" in msg
    assert calls[-1]["speed"] == 30.0


def test_unbalanced_trim_is_reported(tmp_path, monkeypatch):
    """A least-squares trim that leaves the balances unsatisfied (no
    trim_controls: alpha and thrust against three balances) still starts,
    but the message and the start-up log say it is not balanced."""
    def unbalanced(*a, **kw):
        r = fake_trim([])(*a, **kw)
        r.residual = {"relative": 0.025}
        return r
    monkeypatch.setattr(ff, "_trim_function", lambda: unbalanced)
    model = free_model(tmp_path, v0=(20.0, 0.0, 0.0))
    sim, tr, clock, logs = make_sim(model, start_trimmed=True)
    sim.start_trimmed()
    assert any(lv == "warning" and "not balanced" in m and "trim_controls" in m
               for lv, m in logs), logs
    ok, msg = sim.trim()
    assert ok and "not balanced (relative residual 0.025)" in msg
    monkeypatch.setattr(ff, "_trim_function", lambda: fake_trim([]))
    ok, msg = sim.trim()
    assert ok and "not balanced" not in msg


def test_trim_is_placed_at_the_initial_position_and_heading(tmp_path):
    """A trim (position 0, heading 0, pitch 0.05 rad) flown from a file
    starting at (10, 20, 100) m heading 60 deg: the attitude must be
    Rz(60 deg) Ry(0.05) (rotation matrices written out here)."""
    path = write_cantilever(tmp_path / "h.yaml", n=4)
    data = yaml.safe_load(path.read_text())
    del data["gravity"]
    data["body"] = {"mass": MASS}
    data["free_flight"] = {"initial": {"position": [10.0, 20.0, 100.0],
                                       "attitude": {"yaw": math.radians(60.0)}}}
    path.write_text(yaml.safe_dump(data))
    model = load_model(path)
    sim, tr, clock, _ = make_sim(model)
    res = fake_trim([])(model, 25.0)
    sim._apply_trim(res)
    np.testing.assert_array_equal(tr.p, [10.0, 20.0, 100.0])
    np.testing.assert_array_equal(tr.v, [25.0, 0.0, 0.0])
    c, s_ = math.cos(math.radians(60.0)), math.sin(math.radians(60.0))
    cp, sp = math.cos(0.05), math.sin(0.05)
    R = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0],
                                                                   [-sp, 0, cp]])
    from strainbeam_ros.beam.free_flight import quat_to_matrix as q2m_wxyz
    np.testing.assert_allclose(q2m_wxyz(tr.q), R, atol=1e-12)


def test_failed_trim_leaves_the_state(tmp_path, monkeypatch):
    from strainbeam_ros.errors import SolverError

    def bad(model, speed, **kw):
        raise SolverError("trim did not converge")
    monkeypatch.setattr(ff, "_trim_function", lambda: bad)
    model = free_model(tmp_path)
    sim, tr, clock, _ = make_sim(model)
    run(sim, clock, 3)
    t = sim.t
    ok, msg = sim.trim()
    assert not ok and "did not converge" in msg and sim.t == t
    with pytest.raises(StartupError, match="start_trimmed: trim failed"):
        sim.start_trimmed()


# ---------------------------------------------------------------- the real stepper
def real_free_model(tmp_path, yaw=0.0):
    """The IMU test cantilever (test_sim_flight.flight_model) with a 50 kg
    body and a thruster, in free flight from 100 m, heading ``yaw``."""
    from test_sim_flight import flight_model
    path = tmp_path / "imu.yaml"
    flight_model(path, stiff=True)
    data = yaml.safe_load(path.read_text())
    del data["gravity"]
    data["body"] = {"mass": MASS, "inertia": {"xx": 10.0, "yy": 10.0, "zz": 10.0},
                    "thrusters": [{"name": "prop", "position": [0.0, 0.0, 0.0],
                                   "direction": [1.0, 0.0, 0.0]}]}
    data["free_flight"] = {"initial": {"position": [0.0, 0.0, 100.0],
                                       "attitude": {"yaw": yaw}}}
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_real_stepper_free_fall_and_imu_orientation(tmp_path):
    """F1's Transient through the core: a free fall from rest is exact
    (z = z0 - g t^2/2: uniform gravity leaves the near-rigid wing
    unstrained and the trapezoidal position update is exact for a velocity
    linear in t); the virtual IMUs' orientation is the body's attitude
    (yaw 90 deg) times the node frame."""
    from strainbeam_ros.beam.quaternion import quaternions_from_axes
    p = defaults()
    p.update(flight_mode="free", model_file=real_free_model(tmp_path, yaw=math.pi / 2),
             dt=0.01)
    clock = FakeClock()
    sim = WingSim.from_params(p, clock=clock)
    outs = run(sim, clock, 20)
    o = outs[-1]
    assert sim.flight_hold == "" and sim.solver_error == ""
    t = o.t
    np.testing.assert_allclose(o.flight.position, [0.0, 0.0, 100.0 - 0.5 * G * t * t],
                               atol=1e-9)
    np.testing.assert_allclose(o.flight.specific_force, 0.0, atol=1e-8)
    q_yaw = np.array([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    np.testing.assert_allclose(o.flight.orientation, q_yaw, atol=1e-12)
    assert o.imu_orientation is not None
    nodes = [u.node for u in sim.model.imus]
    from strainbeam_ros.beam.quaternion import quat_multiply
    expect = quat_multiply(q_yaw, quaternions_from_axes(o.H[nodes, 1:4]))
    np.testing.assert_allclose(o.imu_orientation, expect, atol=1e-12)


def _state_file(path, model, **over):
    d = {"strainbeam_trim_state": 1, "speed": 22.0, "pitch": 0.03, "alpha": 0.03,
         "world": "ENU", "controls": {"elevator": 0.01}, "thrust": {"prop": 7.5},
         "flight": {"position": [0.0, 0.0, 300.0], "quaternion": [1.0, 0.0, 0.0, 0.0],
                    "velocity": [22.0, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 0.0]},
         "eps": np.full((model.n_elements, 4), 2e-4).tolist()}
    d.update(over)
    import json                      # JSON: also YAML, whichever the state file reader is
    path.write_text(json.dumps(d))
    return str(path)


def test_start_state_file_and_reset(tmp_path):
    model = free_model(tmp_path)
    f = _state_file(tmp_path / "trim.json", model)
    sim, tr, clock, logs = make_sim(model, start_state=f)
    sim.start_trimmed()                        # what from_params does
    assert tr.thrust == {"prop": 7.5} and sim.current_flaps() == {"elevator": 0.01}
    np.testing.assert_array_equal(tr.eps, 2e-4)
    assert tr.p[2] == 100.0 and tr.v[0] == 22.0          # placed at the file's start
    run(sim, clock, 10)
    assert sim.reset()[0] and tr.p[2] == 100.0 and sim.t == 0.0
    for bad, match in (({"world": "NED"}, "world NED"), ({"eps": [[0.0] * 4]}, "elements"),
                       ({"thrust": {"jet": 1.0}}, "unknown thruster")):
        g = _state_file(tmp_path / "bad.json", model, **bad)
        sim, tr, clock, _ = make_sim(model, start_state=g)
        with pytest.raises(StartupError, match=match):
            sim.start_trimmed()
    p = defaults()
    p.update(start_state=f)
    assert any(e.startswith("start_state:") for e in validate(p))


def test_hale_aircraft_starts_trimmed_and_holds_level_flight():
    """config/hale_aircraft_free.yaml through the core with F2's trim and
    the real stepper: start_trimmed at 25 m/s places it at its 20 km start
    with the trim's elevator and thrust held, and 0.3 s later it still flies
    level: pitch rate below 2e-3 rad/s and climb rate below 0.02 m/s (measured
    here 1.8e-4 rad/s and 2.1e-3 m/s: the start of the discrete integration
    from a trim converged to 1e-11; without the trim's elevator the pitch
    rate is 0.047 rad/s and the climb rate 0.075 m/s at that time)."""
    from strainbeam_ros.beam.quaternion import quat_to_matrix
    p = defaults()
    p.update(flight_mode="free", model_file="hale_aircraft_free.yaml", dt=0.005,
             start_trimmed=True, trim_speed=25.0, trim_controls=["elevator"])
    clock = FakeClock()
    sim = WingSim.from_params(p, clock=clock)
    assert sim.current_flaps()["elevator"] == pytest.approx(sim.trim_result.controls["elevator"])
    assert set(sim.current_thrust()) == {"prop"} and sim.current_thrust()["prop"] > 0.0
    f0 = sim.tick().flight
    np.testing.assert_allclose(f0.position[2], 20000.0, atol=0.01)
    o = run(sim, clock, 30)[-1]
    assert sim.flight_hold == "" and sim.solver_error == ""
    f = o.flight
    assert abs(f.angular_velocity[1]) < 2e-3
    assert abs((quat_to_matrix(f.orientation) @ f.velocity)[2]) < 0.02
    assert np.linalg.norm(f.velocity) == pytest.approx(25.0, rel=1e-3)
