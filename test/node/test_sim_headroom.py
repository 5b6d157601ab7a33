"""What a tick skips and what it counts, with a fake clock (no ROS): the
root wrench / IMU readings and the lift arrows are evaluated only when
``WingSim.wants`` says something consumes them, lazily, once per good state,
and equal to the eager evaluation when they are; the run-long tick and step
time histogram; a PoseArray refilled in place equals a new one.

References: the engine's own ``Transient.outputs`` for the readings (the core
must only decide when to call it); order statistics of a known sample for
the histogram (its quantiles are bin upper edges, so within one bin width).
"""

import numpy as np
import pytest

from strainbeam_ros.node.aircraft import ON_DEMAND
from strainbeam_ros.node.diagnostics import TimeHistogram

from test_sim_flight import flight_model, real_sim


class Counted:
    """Wraps ``transient.outputs`` to count its calls."""

    def __init__(self, sim):
        self.calls = 0
        self._fn = sim.transient.outputs
        sim.transient.outputs = self

    def __call__(self):
        self.calls += 1
        return self._fn()


def test_flight_readings_only_when_wanted_and_equal_to_eager(tmp_path):
    """Not wanted: no evaluation and no root wrench / IMU outputs; wanted
    again: evaluated once for the current state (also while paused, where
    the state does not change: once, not per tick), with the same values
    as a core that always evaluates them."""
    m = flight_model(tmp_path / "w.yaml")
    lazy, clock, _ = real_sim(m)
    eager, eclock, _ = real_sim(m)
    n = Counted(lazy)
    want = {"flight": False}
    # everything else wanted, but the on-demand aircraft outputs (added mass
    # steps the stepper tentatively: it calls outputs() of its own)
    lazy.wants = lambda kind: want.get(kind, kind not in ON_DEMAND)
    for sim in (lazy, eager):
        sim.receive_body_imu([0.1, 0.0, 0.2], [1.0, 0.0, 9.81], stamp=1.0)
    for _ in range(4):
        out = lazy.tick()
        e = eager.tick()
        clock.advance(0.01)
        eclock.advance(0.01)
        assert out.root_force is None and out.imu_specific_force is None
        assert e.root_force is not None
    assert n.calls == 0
    want["flight"] = True
    out, e = lazy.tick(), eager.tick()
    assert n.calls == 1
    assert np.array_equal(out.eps, e.eps)
    assert np.allclose(out.root_force, e.root_force, rtol=1e-13, atol=1e-12)
    assert np.allclose(out.imu_specific_force, e.imu_specific_force, rtol=1e-13, atol=1e-12)
    lazy.pause(True)
    for _ in range(3):
        clock.advance(0.01)
        again = lazy.tick()
    assert n.calls == 1                         # the held state's readings are kept
    assert np.array_equal(again.root_force, out.root_force)
    lazy.pause(False)
    clock.advance(0.01)
    lazy.tick()
    assert n.calls == 2                         # a new state: evaluated again


def test_lift_arrows_only_when_wanted():
    """The lift distribution of a marker tick (an aero model) is evaluated
    only when ``wants("lift")``."""
    from conftest import REPO
    from strainbeam_ros.formats.model_file import load_model
    import test_sim_aero
    sim, clock, _ = test_sim_aero.real_sim(load_model(REPO / "config" / "hale_wing_flight.yaml"),
                                           dt=0.01, markers_rate_hz=100.0)
    calls = []
    orig = sim.lift_distribution
    sim.lift_distribution = lambda H: calls.append(1) or orig(H)
    sim.wants = lambda kind: kind != "lift"
    out = sim.tick()
    assert out.markers_due and out.lift is None and not calls
    sim.wants = lambda kind: True
    clock.advance(0.01)
    out = sim.tick()
    assert out.markers_due and out.lift is not None and len(calls) == 1


def test_time_histogram_quantiles_mean_and_max():
    """99 ticks of 1 ms and one of 50 ms: median and p99 1 ms (within one
    10 us bin), max 50 ms, mean exact; a duration past the last bin is
    counted in it and the quantile never exceeds the largest duration."""
    h = TimeHistogram(width=1e-5, bins=1000)
    for _ in range(99):
        h.add(0.001)
    h.add(0.05)                                 # beyond 1000 bins of 10 us
    assert h.n == 100 and h.counts.sum() == 100 and h.counts[-1] == 1
    for q in (0.5, 0.99):                       # the upper edge of 1 ms's bin
        assert 0.001 <= h.quantile(q) <= 0.001 + 1e-5 * (1 + 1e-9)
    assert h.quantile(1.0) == 0.05 and h.max == 0.05
    assert h.mean == pytest.approx((99 * 0.001 + 0.05) / 100, rel=1e-12)
    assert TimeHistogram().quantile(0.5) == 0.0


def test_summary_reports_tick_and_step_times(tmp_path):
    """The exit summary carries the run-long tick and step time median, p99
    and max (what bench/bench_ros.py reads)."""
    import re
    import time as _time
    m = flight_model(tmp_path / "w.yaml")
    sim, clock, _ = real_sim(m)
    sim.clock = _time.monotonic                 # real durations for the histogram
    for _ in range(3):
        sim.tick()
    assert sim.tick_times.n == 3 and sim.step_times.n == 3
    line = sim.summary()
    mt = re.search(r"tick time median ([\d.]+) p99 ([\d.]+) max ([\d.]+) ms, step time median "
                   r"([\d.]+) p99 ([\d.]+) max ([\d.]+) ms", line)
    assert mt, line
    med, p99, mx = (float(x) for x in mt.groups()[:3])
    assert 0.0 < med <= p99 <= mx
    sim.pause(True)
    sim.tick()
    assert sim.tick_times.n == 4 and sim.step_times.n == 3   # a paused tick does not step


def test_pose_array_refilled_in_place_equals_a_new_one():
    """``pose_array(..., reuse=msg)`` refills ``msg`` (same object, same
    Pose objects) with what a new message would hold; another node count
    gives a new message."""
    from strainbeam_ros.node import messages as ros_msgs
    rng = np.random.default_rng(1)

    def frames(n):
        H = np.zeros((n, 4, 3))
        H[:, 0] = rng.normal(size=(n, 3))
        for i in range(n):
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            H[i, 1:] = q.T * np.sign(np.linalg.det(q))
        return H
    stamp = ros_msgs.time_from_ns(5)
    first = ros_msgs.pose_array(frames(5), "base_link", stamp)
    poses = list(first.poses)
    H = frames(5)
    again = ros_msgs.pose_array(H, "base_link", stamp, reuse=first)
    fresh = ros_msgs.pose_array(H, "base_link", stamp)
    assert again is first and all(a is b for a, b in zip(again.poses, poses))
    assert again == fresh
    other = ros_msgs.pose_array(frames(3), "base_link", stamp, reuse=first)
    assert other is not first and len(other.poses) == 3
