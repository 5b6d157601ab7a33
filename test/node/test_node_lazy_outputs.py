"""wing_node builds and publishes a topic only for a subscriber, and
evaluates the root wrench / IMU readings only when one of their topics has
one (docs/node.md "Timing"): mechanisms, in this process (the node spun by
the probe's executor), no timing.
"""

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray, WrenchStamped

from strainbeam_ros.node.wire import Wires

from test_sim_flight import flight_model


def test_topics_without_subscribers_cost_nothing(probe, inproc_node, tmp_path, monkeypatch):
    built = []
    orig = Wires.poses
    monkeypatch.setattr(Wires, "poses",
                        lambda *a, **k: built.append(1) or orig(*a, **k))
    m = flight_model(tmp_path / "w.yaml")
    node = inproc_node(model_file=m.source, rate_hz=100.0, start_static=True)
    calls = []
    outputs = node.core.transient.outputs
    node.core.transient.outputs = lambda: calls.append(1) or outputs()
    probe.spin_until(lambda: node.core.ticks >= 20, 30, "20 ticks")
    assert not built and not calls          # no subscriber on poses, root_wrench, imu
    poses = probe.collect("poses", PoseArray)
    probe.spin_until(lambda: len(poses) >= 3, 30, "poses once subscribed")
    assert built and not calls              # poses do not need the flight outputs
    wrench = probe.collect("root_wrench/wing", WrenchStamped)
    probe.spin_until(lambda: len(wrench) >= 3, 30, "root_wrench once subscribed")
    assert calls
    f = wrench[-1][1].wrench.force
    # held at its static equilibrium the 1 m, 1 kg/m wing hangs its weight on the root
    assert np.isfinite([f.x, f.y, f.z]).all() and f.z == pytest.approx(-9.81, rel=1e-4)


def test_events_executor_runs_the_node_to_stop_after(start_node, tiny_model, tmp_path):
    """``executor: events`` spins the process with rclpy's EventsExecutor:
    the node ticks until stop_after and exits cleanly with its summary;
    a value outside single | events is refused at start-up."""
    import subprocess
    import sys

    from conftest import child_env
    node = start_node({"model_file": str(tiny_model), "executor": "events",
                       "stop_after": 0.3})
    assert node.proc.wait(60) == 0
    log = node.log()
    assert "30 ticks, simulated 0.300 s" in log and "tick time median" in log
    bad = subprocess.run([sys.executable, "-m", "strainbeam_ros.node.wing_node", "--ros-args",
                          "-p", "executor:=multi", "-p", f"model_file:={tiny_model}"],
                         capture_output=True, text=True, env=child_env(), timeout=60)
    assert bad.returncode == 2 and "executor" in bad.stderr
