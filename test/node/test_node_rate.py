"""Timing of wing_node in its own process, as mechanisms that hold on a
busy machine: outputs arrive stamped with simulated time that is never
ahead of the receipt time; overrunning ticks are counted and not queued;
/clock lockstep and use_sim_time follow their clocks.  No wall-clock rate
windows here: the achieved rate is a benchmark figure (bench/bench_node.py),
and the core's counting of overruns and skipped ticks is tested with a fake
clock in test_sim.py.

Allowance: a stamp is read from the node's clock before the message is
sent, the receipt time after it arrives in another process; both clocks
are the same system clock, read 2 ms apart at most in the wrong order.
"""

import os
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock

from conftest import diag_values, latest_status, wait_first


def _stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _t(c):
    return c.sec + 1e-9 * c.nanosec


def _collect_with_system_time(probe, topic, typ):
    out = []
    probe.node.create_subscription(typ, topic, lambda m: out.append((time.time(), m)),
                                   qos_profile_sensor_data)
    return out


def test_outputs_arrive_stamped_never_ahead(probe, start_node, tiny_model):
    """Poses keep arriving; each stamp is simulated time on the node's
    clock, later than the one before and never later than its receipt;
    /diagnostics carries the documented keys."""
    node = start_node({"model_file": str(tiny_model), "rate_hz": 100.0})
    poses = _collect_with_system_time(probe, "poses", PoseArray)
    diags = probe.diagnostics()
    wait_first(probe, poses, node)
    i0 = len(poses)
    probe.spin_until(lambda: len(poses) - i0 >= 50, 30, "50 poses")
    window = poses[i0:]
    sim = np.array([_stamp(m) for _, m in window])
    recv = np.array([t for t, _ in window])
    assert np.all(np.diff(sim) > 0)
    assert (sim - recv).max() < 0.002
    probe.spin_until(lambda: latest_status(diags, "wing_node") is not None, 10, "diagnostics")
    v = diag_values(latest_status(diags, "wing_node"))
    for key in ("sim_time", "tick_rate_hz", "real_time_factor", "compute_real_time_factor",
                "step_time_mean_ms", "step_time_max_ms", "newton_iterations", "residual",
                "constraint_violation", "substeps_per_tick", "tick_overruns", "ticks_skipped",
                "rejected_messages", "solver_failures", "paused", "active_point_loads",
                "active_distributed_loads", "solver_error", "rerun_dropped", "model_file"):
        assert key in v
    assert node.stop() == 0


def test_overrunning_ticks_are_counted_not_queued(probe, start_node, tiny_model):
    """dt = 1e-5 s at rate_hz 1000 makes every tick 100 solver steps of the flying wing
    (air loads and inflow states), far longer than the 1 ms period: each tick still
    advances exactly 1 ms of simulated time
    (simulated time falls behind wall time, never runs ahead), skipped
    ticks are not replayed in a burst (a burst would arrive within a
    millisecond; each message here is at least a tick of work after the
    one before), and diagnostics reports the overruns with WARN (ERROR
    when the lag behind the wall clock passes lag_error_s).  A busier
    machine only makes ticks slower, which none of this minds."""
    # 100 steps of the flying wing take about 9 ms here (9x the 1 ms period)
    # since the aeroelastic Newton loop is compiled (issue 18): at 100 Hz
    # they no longer overran reliably (nor did the default wing's)
    flying = os.path.join(os.path.dirname(__file__), "..", "..", "config",
                          "hale_wing_flight.yaml")
    period = 1e-3
    node = start_node({"rate_hz": 1.0 / period, "dt": 1.0e-5,
                       "model_file": os.path.abspath(flying)})
    poses = _collect_with_system_time(probe, "poses", PoseArray)
    diags = probe.diagnostics()
    wait_first(probe, poses, node)
    i0 = len(poses)
    probe.spin_until(lambda: len(poses) - i0 >= 20, 90, "20 poses")
    # the last 10: the stamp epoch moves back while early ticks would be
    # ahead of the clock (a late start on a loaded machine); once the
    # overrunning simulation has fallen behind it stays put
    window = poses[-10:]
    sim = np.array([_stamp(m) for _, m in window])
    recv = np.array([t for t, _ in window])
    d = np.diff(sim)
    # consecutive ticks a period apart (a best-effort message lost: a multiple)
    np.testing.assert_allclose(d, period * np.round(d / period), atol=1e-6)
    assert np.all(np.round(d / period) >= 1)
    assert (sim[-1] - sim[0]) / (recv[-1] - recv[0]) < 0.85
    assert np.all(sim - recv < 0.002)
    assert np.median(np.diff(recv)) > 1.2 * period
    probe.spin_until(lambda: latest_status(diags, "wing_node") is not None
                     and int(diag_values(latest_status(diags, "wing_node"))["tick_overruns"])
                     > 0, 10, "tick_overruns > 0")
    # WARN for the overruns, or ERROR once the honest lag passes lag_error_s
    # (the simulation falls about 8 ms behind the wall clock per tick here)
    assert any(st.level in (DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
               for _, a in diags for st in a.status)
    assert node.stop() == 0


def test_publish_clock_lockstep(probe, start_node, tiny_model):
    """publish_clock with realtime_factor 2 at rate_hz 50: /clock starts at
    0 and steps by exactly 1/rate_hz = 0.02 s of simulated time per tick;
    poses carry the same time base; it never runs faster than twice wall
    time (lockstep: slower when the machine is busy, never faster)."""
    node = start_node({"model_file": str(tiny_model), "publish_clock": True,
                       "realtime_factor": 2.0, "rate_hz": 50.0, "dt": 0.02})
    clock = []
    probe.node.create_subscription(Clock, "/clock",
                                   lambda m: clock.append((time.monotonic(), m)), 10)
    poses = probe.collect("poses", PoseArray)
    wait_first(probe, clock, node, what="/clock")
    i0 = len(clock)
    probe.spin_until(lambda: len(clock) - i0 >= 40 and len(poses) > 0, 30, "40 /clock ticks")
    c = np.array([_t(m.clock) for _, m in clock[i0:]])
    w = np.array([t for t, _ in clock[i0:]])
    d = np.diff(c)
    np.testing.assert_allclose(d, 0.02 * np.round(d / 0.02), atol=1e-9)
    assert np.all(np.round(d / 0.02) >= 1)
    assert _t(clock[0][1].clock) < 60                      # from 0, not the wall clock
    assert (c[-1] - c[0]) / (w[-1] - w[0]) <= 2.1          # never faster than asked
    clock_times = {round(_t(m.clock), 6) for _, m in clock}
    assert round(_stamp(poses[-1][1]), 6) in clock_times    # the same time base
    assert node.stop() == 0


def test_use_sim_time_ticks_follow_external_clock(probe, start_node, tiny_model):
    """use_sim_time: the ticks follow /clock from another node; when that
    clock stops, so does the simulation."""
    from builtin_interfaces.msg import Time
    node = start_node({"model_file": str(tiny_model), "use_sim_time": True})
    poses = probe.collect("poses", PoseArray)
    pub = probe.node.create_publisher(Clock, "/clock", 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30, "wing_node on /clock")
    ns = 1_000_000_000

    def clock_at(t):
        c = Clock()
        k = int(round(t * ns))
        c.clock = Time(sec=k // ns, nanosec=k % ns)
        pub.publish(c)

    # /clock runs until the node has ticked on it (the node subscribes to
    # /clock before its timer exists: on a busy machine that set-up takes
    # a while, and ROS time that does not move fires no timer)
    t = 1.0
    end = time.monotonic() + 60
    while len(poses) < 20 and time.monotonic() < end:
        clock_at(t)
        t += 0.01
        probe.spin(0.005)
    assert len(poses) >= 20, "no ticks on the external clock"
    t -= 0.01                            # the last time published
    # clock stopped: the ticks stop (once the node has worked off what it
    # already received, which takes longer on a busy machine)
    end = time.monotonic() + 20
    while True:
        n_running = len(poses)
        probe.spin(0.5)
        if len(poses) == n_running or time.monotonic() > end:
            break
    probe.spin(0.5)
    assert len(poses) == n_running
    stamps = [_stamp(m) for _, m in poses]
    assert 1.0 <= stamps[-1] <= t + 1e-6     # the external time base
    assert node.stop() == 0
