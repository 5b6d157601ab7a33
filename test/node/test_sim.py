"""The simulation core of wing_node (``WingSim``) with a fake clock: no ROS,
no DDS, no wall-clock timing.  Every tick is called by the test at a clock
time it chooses, and solver failures or slow steps come from a fake
transient (the real solver is trusted to raise ``SolverError``; its own
tests are in test/beam/).  Physics references: the engine's own
``solve_static`` (the core must add no physics)."""

from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from conftest import REPO
from strainbeam_ros.beam.loads import DistributedLoad, LoadSet, PointLoad
from strainbeam_ros.beam.outputs import gauge_strains
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.errors import SolverError
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node.params import (RETRY_INTERVAL_S, StartupError, check_change,
                                        defaults)
from strainbeam_ros.node.inputs import (HeldInputs, Rejected, Wrench, check_wrench,
                                        wrench_is_follower)
from strainbeam_ros.node.sim import WingSim
from strainbeam_ros.node.stepper import Stepper

ZERO = (0.0, 0.0, 0.0)


class FakeClock:
    """Seconds that move only when the test (or a fake step) says so."""

    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t

    def advance(self, dt):
        self.t += dt

    def ns(self):
        return int(round(self.t * 1e9))


class FakeTransient(Stepper):
    """The stepper interface the core uses (the Stepper protocol; no
    flight outputs, no aero).  ``cost``: clock seconds one step takes;
    ``fail``: exception raised by step (None: steps succeed); ``nan``: step
    returns a non-finite state."""

    aero = None
    body_motion = None

    def __init__(self, model, clock, cost=0.0):
        self.clock = clock
        self.cost = cost
        self.fail = None
        self.nan = False
        self.calls = 0
        self.loads = LoadSet()
        self.stats = dict(iterations=3, residual=1e-9, substeps=1, constraint_violation=0.0)
        self._shape = (model.n_nodes, 4, 3), (model.n_elements, 4)
        self.reset()

    def reset(self):
        self.t = 0.0
        self.H = np.zeros(self._shape[0])
        self.eps = np.zeros(self._shape[1])

    def set_inputs(self, **inputs):
        # the real stepper applies them at the next step; the fake at once
        if "loads" in inputs:
            self.loads = inputs["loads"] if inputs["loads"] is not None else LoadSet()
        if "body_motion" in inputs:
            self.body_motion = inputs["body_motion"]
        return self

    def step(self, h):
        self.calls += 1
        self.clock.advance(self.cost)
        if self.fail is not None:
            raise self.fail
        self.t += h
        self.eps = self.eps + h
        if self.nan:
            self.eps = self.eps * np.nan

    def solve_static(self):
        self.eps = np.full(self._shape[1], 0.5)
        return SimpleNamespace(iterations=7)


def params(**kw):
    return {**defaults(), "dt": 0.01, **kw}


@pytest.fixture
def model(tiny_model):
    return load_model(tiny_model)


def fake_sim(model, clock=None, cost=0.0, **kw):
    clock = clock or FakeClock()
    tr = FakeTransient(model, clock, cost)
    logs = []
    sim = WingSim(model, params(**kw), transient=tr, clock=clock, stamp_clock=clock.ns,
                  log=lambda level, text, throttle=False: logs.append((level, text)))
    return sim, tr, clock, logs


def run(sim, clock, n, period=0.01):
    """n ticks, each at the next period of the clock."""
    out = None
    for _ in range(n):
        out = sim.tick()
        clock.advance(period)
    return out


# ------------------------------------------------------------------ inputs
def test_frame_rule_and_wrench_checks():
    """docs/node.md, load frame rule and rejected messages."""
    kw = dict(body_frame="base_link", own_frame="base_link/tip", max_force=100.0,
              max_moment=10.0)
    assert wrench_is_follower("", "base_link", "base_link/tip") is False
    assert wrench_is_follower("/base_link", "base_link", "base_link/tip") is False
    assert wrench_is_follower("base_link/tip", "base_link", "base_link/tip") is True
    w = check_wrench([0, 0, 5.0], [1.0, 0, 0], "/base_link/tip", **kw)
    assert isinstance(w, Wrench) and w.follower and w.force[2] == 5.0
    for force, moment, frame, kind in [
            ([np.nan, 0, 0], ZERO, "", "non_finite"),
            (ZERO, [0, np.inf, 0], "", "non_finite"),
            ([0, 0, 1.0], ZERO, "map", "frame"),
            ([0, 0, 1.0], ZERO, "base_link/mid", "frame"),
            ([0, 0, 101.0], ZERO, "", "force"),
            (ZERO, [0, 0, 10.5], "", "moment")]:
        with pytest.raises(Rejected) as e:
            check_wrench(force, moment, frame, **kw)
        assert e.value.kind == kind
    with pytest.raises(Rejected, match="N/m exceeds max_force"):
        check_wrench([0, 0, 101.0], ZERO, "", per_length=True, **kw)


def test_held_loads_replace_renew_remove(model):
    """A load is held until replaced; the same value again is a renewal,
    not a change; a zero wrench removes it; the solver gets the LoadSet of
    the held loads at the next tick (stations resolved to nodes)."""
    sim, tr, clock, _ = fake_sim(model)
    assert sim.receive_point_load("tip", [0, 0, 5.0], ZERO, "") is None
    assert sim.receive_distributed_load("wing", [0, 0, 2.0], ZERO, "base_link/wing") is None
    assert tr.loads.point == []                  # applied on the next tick only
    sim.tick()
    (pl,) = tr.loads.point
    assert pl.node == model.stations["tip"].node and pl.force[2] == 5.0 and not pl.follower
    (dl,) = tr.loads.distributed
    assert dl.member == "wing" and dl.follower
    v = sim.inputs_version
    sim.receive_point_load("tip", [0, 0, 5.0], ZERO, "")
    assert sim.inputs_version == v
    sim.receive_point_load("tip", [0, 0, 6.0], ZERO, "")
    assert sim.inputs_version == v + 1
    sim.receive_point_load("tip", ZERO, ZERO, "")
    assert "tip" not in sim.point_loads
    sim.tick()
    assert tr.loads.point == [] and len(tr.loads.distributed) == 1
    d = sim.diagnostics()
    assert d["active_point_loads"] == 0 and d["active_distributed_loads"] == 1


def test_load_timeout_drops_loads_not_renewed(model):
    """load_timeout 0.3 s on the core's clock: renewed loads stay, a load
    not renewed for more than 0.3 s is dropped at the next tick (logged);
    0 holds for ever."""
    sim, tr, clock, logs = fake_sim(model, load_timeout=0.3)
    sim.receive_point_load("tip", [0, 0, 5.0], ZERO, "")
    sim.receive_point_load("mid", [0, 0, 1.0], ZERO, "")
    present = []
    for _ in range(5):                           # 0.5 s, tip renewed every 0.1 s
        clock.advance(0.1)
        sim.receive_point_load("tip", [0, 0, 5.0], ZERO, "")
        sim.tick()
        present.append("mid" in sim.point_loads)
    assert present == [True, True, True, False, False]
    assert "tip" in sim.point_loads and "mid" not in sim.point_loads
    assert [pl.name for pl in tr.loads.point] == ["tip"]
    assert any("loads/mid" in text and "removed" in text for _, text in logs)
    sim.set_params({"load_timeout": 0.0})
    clock.advance(100.0)
    sim.tick()
    assert "tip" in sim.point_loads


def test_generic_held_inputs_with_own_timeout():
    """HeldInputs is the mechanism later inputs (body motion, air data)
    use: a table of its own with its own timeout."""
    h = HeldInputs("body_motion", timeout=0.05)
    assert h.put("imu", {"omega": 1.0}, now=0.0)
    assert not h.put("imu", {"omega": 1.0}, now=0.04)     # renewal
    assert h.expire(0.08, h.timeout) == []
    assert h.expire(0.1, h.timeout) == ["imu"] and len(h) == 0


def test_rejected_messages_counted_by_kind(model):
    """NaN, Inf, unknown frame, another station's frame and |F| > max_force:
    none is held or reaches the solver; each is counted, by kind; the
    report of that second is WARN, the next one OK."""
    sim, tr, clock, _ = fake_sim(model, max_force=1.0e4)
    bad = [([np.nan, 0, 1.0], ZERO, ""), ([0, 0, 1.0], [0, np.inf, 0], ""),
           ([0, 0, 1.0], ZERO, "map"), ([0, 0, 1.0], ZERO, "base_link/mid"),
           ([0, 0, 1.0e12], ZERO, "")]
    for i, (f, m, frame) in enumerate(bad):
        if i % 2:
            reason = sim.receive_distributed_load("wing", f, m, frame)
        else:
            reason = sim.receive_point_load("tip", f, m, frame)
        assert reason
    assert sim.receive_point_load("nowhere", [0, 0, 1.0], ZERO, "") == "no station 'nowhere'"
    assert sim.rejected == 6
    assert sim.rejected_by_kind == {"frame": 2, "non_finite": 2, "force": 1, "moment": 0,
                                    "unknown_target": 1, "range": 0, "layout": 0,
                                    "undecodable": 0}
    assert len(sim.point_loads) == 0 and len(sim.distributed_loads) == 0
    run(sim, clock, 3)
    assert tr.loads.point == [] and np.all(np.isfinite(sim.eps))
    rep = sim.report()
    assert rep.level == "WARN" and "6 message(s) rejected" in rep.message
    assert rep.values["rejected_messages"] == 6
    run(sim, clock, 3)
    assert sim.report().level == "OK"


# ------------------------------------------------------------------ failures
def test_solver_failure_holds_state_and_retries_once_a_second(model):
    """A SolverError holds the last good state (outputs keep coming with
    it), the report says ERROR; no retry while the loads are the same, a
    retry at most once per RETRY_INTERVAL_S of the clock once they change
    (also under a stream of new loads, one per tick); recovery clears it."""
    sim, tr, clock, logs = fake_sim(model)
    sim.receive_point_load("tip", [0, 0, 5.0], ZERO, "")
    run(sim, clock, 3)
    t_good, eps_good = sim.t, sim.eps.copy()
    tr.fail = SolverError("injected failure", t=tr.t)
    out = run(sim, clock, 1)
    assert sim.solver_error == "injected failure" and sim.solver_failures == 1
    assert out.t == t_good and np.array_equal(out.eps, eps_good)
    calls = tr.calls
    run(sim, clock, 300)                         # 3 s, same loads: never retried
    assert tr.calls == calls
    rep = sim.report()
    assert rep.level == "ERROR" and "injected" in rep.values["solver_error"]
    assert rep.values["solver_failures"] == 1
    # a stream of new loads for 3.5 s: one retry per second, not per tick
    # (the first at once: the last failure is 3 s old)
    retried_at = []
    for k in range(350):
        sim.receive_point_load("tip", [0, 0, 7.0 + 0.01 * k], ZERO, "")
        n = tr.calls
        run(sim, clock, 1)
        if tr.calls > n:
            retried_at.append(clock.t - 0.01)
    assert len(retried_at) == 4 and sim.solver_failures == 5
    np.testing.assert_allclose(np.diff(retried_at), RETRY_INTERVAL_S, atol=0.0101)
    assert any(level == "error" for level, _ in logs)
    # the solver works again: the next retry (not before RETRY_INTERVAL_S
    # after the last one) recovers
    tr.fail = None
    sim.receive_point_load("tip", [0, 0, 4.0], ZERO, "")
    while clock.t - retried_at[-1] < RETRY_INTERVAL_S - 0.0101:
        run(sim, clock, 1)
        assert sim.solver_error
    run(sim, clock, 3)
    assert sim.solver_error == "" and sim.t > t_good
    assert any("recovered" in text for _, text in logs)
    assert sim.report().level == "OK"


def test_non_finite_state_is_a_failure_and_resets(model):
    sim, tr, clock, _ = fake_sim(model)
    run(sim, clock, 2)
    t_good = sim.t
    tr.nan = True
    out = run(sim, clock, 1)
    assert "non-finite" in sim.solver_error and out.t == t_good
    assert tr.t == 0.0 and np.all(np.isfinite(out.eps))


# ------------------------------------------------------------------ commands
def test_pause_reset_and_static(model):
    """pause freezes simulated time (outputs keep coming, same stamp);
    reset goes back to t = 0 keeping the loads; solve_static jumps to the
    static state and reports the static solution's iterations (7 here), not
    the last transient step's (3)."""
    sim, tr, clock, _ = fake_sim(model)
    sim.receive_point_load("tip", [0, 0, 5.0], ZERO, "")
    run(sim, clock, 5)
    assert sim.pause(True) == "paused"
    outs = [run(sim, clock, 1) for _ in range(4)]
    assert len({o.t for o in outs}) == 1 and len({o.stamp_ns for o in outs}) == 1
    assert all(o.advanced == 0.0 for o in outs)
    ok, msg = sim.solve_static()
    assert ok and msg.endswith(", 7 iterations") and np.all(sim.eps == 0.5)
    ok, msg = sim.reset()
    assert ok and "1 load(s) kept" in msg and sim.t == 0.0 and "tip" in sim.point_loads
    assert sim.pause(False) == "running"
    run(sim, clock, 2)
    assert abs(sim.t - 0.02) < 1e-12


def test_static_service_reports_the_static_iterations(tiny_model):
    """The real solver: solve_static's message gives the iteration count of
    the static solution (equal to beam.static.solve_static's from the same
    start), not the iterations of the last transient step (the old bug)."""
    clock = FakeClock()
    sim = WingSim.from_params(params(model_file=str(tiny_model)), clock=clock,
                              stamp_clock=clock.ns)
    sim.tick()                                   # unloaded: the state stays eps0
    step_iters = sim.transient.stats["iterations"]
    f = np.array([0.0, 0.0, 30.0])
    sim.receive_point_load("tip", f, ZERO, "")
    ok, msg = sim.solve_static()
    ref = solve_static(sim.model, LoadSet(point=[PointLoad(sim.model.stations["tip"].node, f,
                                                           np.zeros(3))]))
    assert ok and msg.endswith(f", {ref.iterations} iterations"), msg
    assert ref.iterations != step_iters
    np.testing.assert_allclose(sim.H[:, 0], ref.H[:, 0], atol=1e-9)


def test_held_tip_load_settles_to_static_solution(tiny_model):
    """Constant dead tip load, damping 50 % of critical in mode 1: after
    1.5 s of simulated time (150 ticks of 4 substeps of 2.5 ms) the state
    equals solve_static's (residual motion e^-(zeta w t) ~ 1e-8 of the
    deflection), and the gauges read the gauge map of that strain."""
    clock = FakeClock()
    sim = WingSim.from_params(params(model_file=str(tiny_model), dt=0.0025, gauge_bias=1e-4,
                                     gauges=["tip_top wing 1.0 0.0 0.01"]),
                              clock=clock, stamp_clock=clock.ns)
    f = np.array([0.0, 0.0, 10.0])
    sim.receive_point_load("tip", f, ZERO, "")
    out = run(sim, clock, 150)
    assert abs(out.t - 1.5) < 1e-9 and sim.last_substeps == 4
    model = sim.model
    tip = model.stations["tip"].node
    ref = solve_static(model, LoadSet(point=[PointLoad(tip, f, np.zeros(3))]))
    assert ref.H[tip, 0, 2] > 0.05
    scale = np.max(np.abs(ref.H[:, 0] - model.members[0].root_position))
    np.testing.assert_allclose(out.H[:, 0], ref.H[:, 0], atol=1e-6 * scale)
    np.testing.assert_allclose(out.H[:, 1:4], ref.H[:, 1:4], atol=1e-6)
    np.testing.assert_allclose(out.eps, ref.eps, atol=1e-6 * np.max(np.abs(ref.eps)))
    assert sim.gauge_names == ["root_upper", "root_lower", "tip_top"]
    expect = np.asarray(gauge_strains(model, out.eps), float).ravel()
    np.testing.assert_allclose(out.gauges[:2], expect + 1e-4, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("frame,follower", [("", False), ("base_link/wing", True)])
def test_distributed_load_static(tiny_model, frame, follower):
    """distributed_loads/<member>: force per unit length, uniform over the
    member, the frame rule with '<frame_id>/<member>'."""
    clock = FakeClock()
    sim = WingSim.from_params(params(model_file=str(tiny_model)), clock=clock,
                              stamp_clock=clock.ns)
    q = np.array([3.0, 0.0, 20.0])
    sim.receive_distributed_load("wing", q, ZERO, frame)
    assert sim.solve_static()[0]
    ref = solve_static(sim.model, LoadSet(distributed=[DistributedLoad(
        "wing", q, np.zeros(3), follower=follower)]))
    np.testing.assert_allclose(sim.H[:, 0], ref.H[:, 0], atol=1e-7)


def test_joined_beam_in_the_core(tmp_path):
    """A constrained model (config/joined_beam.yaml coarsened to 6 + 6
    elements, damped): a held common-tip load settles to the engine's
    constrained static solution; the two welded tips stay together (< 1e-6
    of the 1 m span) on every tick; constraint_violation is in the
    diagnostics."""
    data = yaml.safe_load((REPO / "config" / "joined_beam.yaml").read_text())
    for m in data["members"]:
        m["elements"] = 6
        m["section"] = dict(m["section"], damping=0.005)   # zeta_1 ~ 0.25
    path = tmp_path / "joined_small.yaml"
    path.write_text(yaml.safe_dump(data))
    clock = FakeClock()
    sim = WingSim.from_params(params(model_file=str(path), dt=0.0025), clock=clock,
                              stamp_clock=clock.ns)
    a, b = sim.model.stations["front_tip"].node, sim.model.stations["rear_tip"].node
    F = np.array([0.0, 0.0, 20.0])
    sim.receive_point_load("front_tip", F, ZERO, "")
    gap = 0.0
    for _ in range(150):
        out = run(sim, clock, 1)
        gap = max(gap, float(np.linalg.norm(out.H[a, 0] - out.H[b, 0])))
    ref = solve_static(sim.model, LoadSet(point=[PointLoad(a, F, np.zeros(3))]))
    assert ref.H[a, 0, 2] > 0.02 and gap < 1e-6
    np.testing.assert_allclose(out.H[:, 0], ref.H[:, 0], atol=1e-5 * abs(ref.H[a, 0, 2]))
    v = sim.diagnostics()["constraint_violation"]
    assert v == sim.transient.stats["constraint_violation"] and v < 1e-8


# ------------------------------------------------------------------ outputs
def test_gauge_noise_reproducible_with_seed(model):
    """gauge_seed s > 0 gives the same noise sequence every run; another
    seed another one; the sample standard deviation of 4000 readings is
    gauge_noise within 5 standard errors (se of a sample sd: sd/sqrt(2N),
    1.1 %), the mean is the bias within 5 standard errors."""
    def readings(seed, n=1000):
        sim, _, clock, _ = fake_sim(model, gauge_seed=seed, gauge_noise=2e-5, gauge_bias=1e-4)
        sim.pause(True)                          # the strain stays 0
        return np.array([run(sim, clock, 1).gauges for _ in range(n)])
    a, b, c = readings(42), readings(42), readings(43)
    assert a.shape == (1000, 2)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    noise = a.ravel() - 1e-4
    n = noise.size
    assert abs(noise.std(ddof=1) / 2e-5 - 1.0) < 5.0 / np.sqrt(2 * n)
    assert abs(noise.mean()) < 5.0 * 2e-5 / np.sqrt(n)
    assert not np.array_equal(readings(0, 5), readings(0, 5))   # 0: a fresh seed


def test_stamps_never_ahead_of_the_clock(model):
    """Stamps are epoch + t on the stamp clock, never ahead of it: a late
    first tick and skipped ticks move the epoch back, never forward, and
    stamps never go back; with publish_clock they are t from 0."""
    sim, tr, clock, _ = fake_sim(model)
    stamps, lag = [], []
    for k in range(40):
        out = sim.tick()
        stamps.append(out.stamp_ns)
        lag.append((clock.ns() - out.stamp_ns) * 1e-9)
        clock.advance(0.01 if k != 20 else 0.5)  # one long stall
    assert np.all(np.diff(stamps) > 0) and min(lag) >= 0.0
    # at the rate the stamps are the clock; after the stall simulated time
    # went on by 0.01 per tick while the clock jumped 0.5 s: the stamps lag
    # by 0.49 s (the epoch is never moved forward)
    np.testing.assert_allclose(lag[:21], 0.0, atol=1e-6)
    np.testing.assert_allclose(lag[21:], 0.49, atol=1e-6)
    sim2, _, clock2, _ = fake_sim(model, publish_clock=True)
    outs = [run(sim2, clock2, 1) for _ in range(3)]
    assert [o.stamp_ns for o in outs] == [int(round(o.t * 1e9)) for o in outs] == \
        [10_000_000, 20_000_000, 30_000_000]


def test_overruns_and_skipped_ticks_are_counted(model):
    """A step that takes 26 ms of the clock at 100 Hz: every tick overruns;
    the ticks the timer skipped (the gaps between tick starts) are counted,
    not replayed: each tick still advances exactly 10 ms of simulated time.
    With use_sim_time neither is counted (the external clock sets the pace)."""
    sim, tr, clock, _ = fake_sim(model, cost=0.026)
    ts = []
    for _ in range(10):
        ts.append(sim.tick().t)                  # the next tick comes when this one ends
    assert sim.overruns == 10
    assert sim.skipped == 9 * 2                  # 26 ms gaps: 2 periods missed each
    np.testing.assert_allclose(np.diff(ts), 0.01, atol=1e-12)
    rep = sim.report()
    assert rep.level == "WARN" and "10 tick overrun(s), 18 skipped" in rep.message
    sim2, _, clock2, _ = fake_sim(model, cost=0.026, use_sim_time=True)
    for _ in range(10):
        sim2.tick()
    assert sim2.overruns == 0 and sim2.skipped == 0


def test_markers_every_fifth_tick_and_disabled(model):
    sim, tr, clock, _ = fake_sim(model, markers_rate_hz=20.0)
    sim.pause(True)                              # also while paused
    due = [run(sim, clock, 1).markers_due for _ in range(12)]
    assert due == [True, False, False, False, False] * 2 + [True, False]
    sim.set_params({"markers_rate_hz": 0.0})
    assert not any(run(sim, clock, 1).markers_due for _ in range(10))


def test_diagnostics_values(model):
    """The values over a window of the fake clock: 50 ticks in 0.5 s, each
    step 2 ms: 100 Hz, real-time factor 1, step mean 2 ms, compute real-time
    factor 10 ms / 2 ms = 5; keys as docs/node.md lists them."""
    sim, tr, clock, _ = fake_sim(model, cost=0.001)   # 2 substeps of 1 ms (dt 5 ms)
    sim.set_params({"dt": 0.005})
    sim.report()                                 # start a window now
    for _ in range(50):
        sim.tick()
        clock.advance(0.01 - 0.002)
    v = sim.report(rerun_dropped=3).values
    assert list(v) == ["sim_time", "tick_rate_hz", "real_time_factor",
                       "compute_real_time_factor", "step_time_mean_ms", "step_time_max_ms",
                       "newton_iterations", "residual", "constraint_violation",
                       "substeps_per_tick", "tick_overruns", "ticks_skipped",
                       "rejected_messages", "solver_failures", "paused", "active_point_loads",
                       "active_distributed_loads", "solver_error", "rerun_dropped",
                       "model_file", "body_motion_held", "body_motion_timeouts",
                       "active_nodal_loads", "air_velocity_held", "active_flaps",
                       "lag_s", "lag_max_s", "input_stamp", "input_age_s", "lockstep",
                       "lockstep_samples", "lockstep_silence_s", "lockstep_stamp_gaps",
                       "lockstep_waiting",
                       "tentative_steps", "tentative_failures",
                       "flight_mode", "flight_hold", "flight_holds", "active_thrusts"]
    assert v["tick_rate_hz"] == pytest.approx(100.0, rel=1e-9)
    assert v["real_time_factor"] == pytest.approx(1.0, rel=1e-9)
    assert v["step_time_mean_ms"] == pytest.approx(2.0, rel=1e-9)
    assert v["step_time_max_ms"] == pytest.approx(2.0, rel=1e-9)
    assert v["compute_real_time_factor"] == pytest.approx(5.0, rel=1e-9)
    assert v["substeps_per_tick"] == 2 and v["newton_iterations"] == 3
    assert v["sim_time"] == pytest.approx(0.5) and v["rerun_dropped"] == 3
    assert v["tick_overruns"] == 0 and v["ticks_skipped"] == 0 and v["paused"] is False


def test_stop_after_and_timer_period(model):
    sim, tr, clock, logs = fake_sim(model, stop_after=0.05)
    run(sim, clock, 4)
    assert not sim.finished
    run(sim, clock, 1)
    assert sim.finished and any("stop_after" in t for _, t in logs)
    assert fake_sim(model)[0].timer_period() == pytest.approx(0.01)
    assert fake_sim(model, publish_clock=True, realtime_factor=2.0,
                    rate_hz=50.0)[0].timer_period() == pytest.approx(0.01)
    assert fake_sim(model, realtime_factor=0.5)[0].timer_period() == pytest.approx(0.02)


def test_runtime_parameter_changes(model):
    """Read-only parameters are refused at run time, run-time ones go
    through validate; rate changes ask for a new timer."""
    p = params()
    assert "read-only" in check_change(p, {"model_file": "/tmp/x.yaml"})
    assert "rate_hz" in check_change(p, {"rate_hz": -3.0})
    assert "publish_clock" in check_change(p, {"realtime_factor": 4.0})
    assert check_change(p, {"max_force": 1000.0, "not_ours": 1}) is None
    sim = fake_sim(model)[0]
    assert sim.set_params({"rate_hz": 50.0}) is True
    assert sim.set_params({"max_force": 5.0}) is False


def test_startup_errors_are_one_line(tmp_path, tiny_model):
    bad = tmp_path / "bad.yaml"
    bad.write_text("members: [{name: w, length: -1}]\n")
    for p, fragment in [(params(model_file=str(bad)), str(bad)),
                        (params(model_file="/nonexistent/w.yaml"), "model_file"),
                        (params(model_file=str(tiny_model), rate_hz=0.0), "rate_hz"),
                        (params(model_file=str(tiny_model), gauges=["g wing 7.0 0 0"]),
                         "gauges")]:
        with pytest.raises(StartupError) as e:
            WingSim.from_params(p)
        assert fragment in str(e.value) and "\n" not in str(e.value)


def test_non_finite_static_solution_is_refused(model):
    """A static 'solution' with NaN is not published: solve_static reports
    failure and the core goes back to the initial state."""
    sim, tr, clock, _ = fake_sim(model)
    run(sim, clock, 3)

    def nan_static():
        tr.eps = np.full(tr.eps.shape, np.nan)
        return SimpleNamespace(iterations=2)
    tr.solve_static = nan_static
    ok, msg = sim.solve_static()
    assert not ok and "non-finite" in msg
    assert np.all(np.isfinite(sim.eps)) and tr.t == 0.0


def test_messages_the_adapter_cannot_take_are_counted():
    """WingSim.reject: what the middleware could not even hand over is
    counted with the other rejections, by kind."""
    p = defaults()
    clock = FakeClock()
    sim = WingSim.from_params(p, clock=clock, stamp_clock=clock.ns)
    before = sim.rejected
    assert sim.reject("undecodable", "conversion failed") == "conversion failed"
    assert sim.rejected == before + 1 and sim.rejected_by_kind["undecodable"] == 1
