"""Honest lag: diagnostics report how far the outputs' time is behind the
clock that drives the node (``lag_s``; the wall clock, or /clock under
use_sim_time), the age of the body sample a tick used (``input_age_s``,
echoed per tick), WARN above one tick and ERROR above ``lag_error_s``.
The core with a fake clock and a fake stepper (exact numbers), then
wing_node under use_sim_time with /clock run faster than it can follow."""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock as ClockMsg

from conftest import diag_values
from strainbeam_ros.node import messages as ros_msgs
from test_sim import fake_sim, model  # noqa: F401  (fixture)

PERIOD = 0.01


def test_lag_behind_a_faster_clock_warns_then_errors(model):  # noqa: F811
    """use_sim_time, /clock 3 periods per tick (the node follows a third
    of it): the lag grows by 0.02 s per tick, exactly clock - stamp; the
    report goes WARN once it is above one tick (nothing else is wrong: no
    overrun is counted under an external clock) and ERROR above
    lag_error_s, naming the clock."""
    sim, tr, clock, _ = fake_sim(model, use_sim_time=True, lag_error_s=0.5)
    out = sim.tick()
    assert sim.lag_s == 0.0
    assert sim.report().level == "OK"
    lags = []
    for k in range(1, 40):
        clock.advance(3 * PERIOD)
        out = sim.tick()
        lags.append(sim.lag_s)
        assert sim.lag_s == pytest.approx((clock.ns() - out.stamp_ns) * 1e-9, abs=1e-12)
        if k == 2:
            rep = sim.report()
            assert rep.level == "WARN" and "behind the /clock clock" in rep.message
            assert rep.values["lag_s"] == pytest.approx(0.04, abs=1e-9)
    np.testing.assert_allclose(np.diff(lags), 2 * PERIOD, atol=1e-9)
    rep = sim.report()
    assert rep.level == "ERROR" and "lag_error_s" in rep.message
    assert rep.values["lag_s"] == pytest.approx(0.78, abs=1e-9)
    assert rep.values["lag_max_s"] == rep.values["lag_s"]
    assert rep.values["tick_overruns"] == 0 and rep.values["ticks_skipped"] == 0


def test_lag_on_the_wall_clock_and_a_deliberate_hold(model):  # noqa: F811
    """Wall clock: ticks 1.5 periods apart fall behind (skipped ticks are
    not replayed) and the lag says by how much; a pause is not lag (OK,
    "paused"), and the first tick after it stamps with the clock again
    (the epoch restarts; stamps never go back)."""
    sim, tr, clock, _ = fake_sim(model)
    stamps = []
    for _ in range(20):
        stamps.append(sim.tick().stamp_ns)
        clock.advance(1.5 * PERIOD)
    assert sim.lag_s == pytest.approx(19 * 0.5 * PERIOD, abs=1e-9)
    assert "behind the wall clock" in sim.report().message
    sim.pause(True)
    sim.tick()
    clock.advance(PERIOD)
    sim.report()                    # the window of the last skipped tick is over
    for _ in range(100):
        stamps.append(sim.tick().stamp_ns)
        clock.advance(PERIOD)
    rep = sim.report()
    assert rep.level == "OK" and rep.message == "paused" and rep.values["lag_s"] > 1.0
    sim.pause(False)
    for _ in range(5):
        stamps.append(sim.tick().stamp_ns)
        clock.advance(PERIOD)
    assert sim.lag_s == 0.0 and sim.report().level == "OK"
    assert np.all(np.diff(stamps) >= 0)
    assert abs(stamps[-5] - (clock.ns() - 5 * int(PERIOD * 1e9))) <= 10


def test_input_age_and_echoed_stamp(model):  # noqa: F811
    """The tick's input is the held body sample: its stamp rides with the
    outputs (TickOutput.input_stamp_ns, published on body_sample_stamp)
    and its age at the outputs' time is reported; none held: None / -1."""
    sim, tr, clock, _ = fake_sim(model)
    out = sim.tick()
    assert out.input_stamp_ns is None and sim.report().values["input_age_s"] == -1.0
    clock.advance(PERIOD)
    s = clock.ns() - 3_000_000
    assert sim.receive_body_imu([0, 0, 0], [0, 0, 9.81], stamp=s * 1e-9, stamp_ns=s) is None
    out = sim.tick()
    assert out.input_stamp_ns == s
    v = sim.report().values
    assert v["input_age_s"] == pytest.approx((out.stamp_ns - s) * 1e-9, abs=1e-12)
    assert v["input_stamp"] == pytest.approx(s * 1e-9)


def _set_param(probe, node_name, name, value: float):
    req = SetParameters.Request()
    req.parameters = [ParameterMsg(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))]
    res = probe.call(SetParameters, f"{node_name}/set_parameters", req)
    assert res.results[0].successful, res.results[0].reason


def test_node_behind_a_fast_clock_reports_it(probe, start_node):
    """wing_node (default wing, 100 solver steps per tick) under
    use_sim_time, /clock advanced 40 ms every 10 ms of wall time by the
    test: the node cannot follow; /diagnostics goes WARN with lag_s above
    one tick (lag_error_s large), then ERROR once lag_error_s is lowered
    below the lag, and lag_s is /clock minus the outputs' time (the
    reports' header stamp is /clock)."""
    node = start_node({"use_sim_time": True, "rate_hz": 100.0, "dt": 1e-4,
                       "lag_error_s": 1000.0})
    statuses = []

    def on_diag(arr):
        for st in arr.status:
            if "wing_node" in st.name:
                statuses.append((ros_msgs.stamp_seconds(arr.header.stamp), st))
    from diagnostic_msgs.msg import DiagnosticArray
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    pub = probe.node.create_publisher(ClockMsg, "/clock", 10)
    t = {"clock": 1000.0}

    def advance():
        t["clock"] += 0.04
        pub.publish(ClockMsg(clock=ros_msgs.time_from_ns(int(round(t["clock"] * 1e9)))))
    probe.spin_until(lambda: node.proc.poll() is not None or len(statuses) > 0, 60,
                     "the node's diagnostics")
    assert node.proc.poll() is None, node.log()
    probe.node.create_timer(0.01, advance)

    def level_seen(level):
        def seen():
            assert node.proc.poll() is None, node.log()
            return any(st.level == level for _, st in statuses)
        return seen
    probe.spin_until(level_seen(DiagnosticStatus.WARN), 30, "a WARN report")
    st = next(st for _, st in statuses if st.level == DiagnosticStatus.WARN)
    v = diag_values(st)
    assert "behind the /clock clock" in st.message
    assert float(v["lag_s"]) > PERIOD and v["tick_overruns"] == "0"
    assert float(v["sim_time"]) > 0.0
    _set_param(probe, "wing_node", "lag_error_s", 0.05)
    probe.spin_until(level_seen(DiagnosticStatus.ERROR), 30, "an ERROR report")
    stamp, st = next((s, st) for s, st in statuses if st.level == DiagnosticStatus.ERROR)
    v = diag_values(st)
    assert "lag_error_s" in st.message and float(v["lag_s"]) > 0.05
    # the lag is /clock minus the outputs' time (at the tick; the report
    # comes later, on /clock's newer time)
    assert float(v["lag_s"]) <= stamp - (1000.0 + float(v["sim_time"])) + 1e-6
    assert node.stop() == 0
