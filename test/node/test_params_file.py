"""What a PX4/ArduPilot integrator trips over in a params file: an unknown
parameter name is an error with a did-you-mean (before anything starts),
an integer is accepted where a double is meant (command line, params file,
run time), and the gauge names come on a latched topic."""

import re
import subprocess
import sys

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from conftest import child_env
from strainbeam_ros.node.params import (DOUBLES, TABLE, coerce, did_you_mean,
                                        unknown_parameters)


def _run(args, timeout=120):
    return subprocess.run([sys.executable, "-m", "strainbeam_ros.node.wing_node", *args],
                          capture_output=True, text=True, env=child_env(), timeout=timeout)


def _one_error_line(r):
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("wing_node: error:"), lines
    assert "Traceback" not in r.stderr
    return lines[0]


def test_typo_in_a_params_file_is_an_error_with_did_you_mean(tmp_path, tiny_model):
    """``body_axis: FRD`` (for body_axes) used to warn and run FLU, every
    body_imu input flipped; now the node refuses to start, naming the file
    and the parameter it meant, and nothing starts (no model is read)."""
    pf = tmp_path / "px4.yaml"
    pf.write_text(f"""\
/**:
  ros__parameters:
    model_file: {tiny_model}
    body_axis: FRD
    rate_hz: 250.0
""")
    line = _one_error_line(_run(["--ros-args", "--params-file", str(pf)]))
    assert "unknown parameter 'body_axis'" in line, line
    assert f"in params file {pf}" in line, line
    assert "did you mean 'body_axes'?" in line, line
    # on the command line: named as given to the node
    line = _one_error_line(_run(["--ros-args", "-p", f"model_file:={tiny_model}",
                                 "-p", "rate_hzz:=50.0", "-p", "gauge_sead:=3"]))
    assert "unknown parameter 'rate_hzz' given to the node (did you mean 'rate_hz'?)" in line
    assert "unknown parameter 'gauge_sead'" in line and "'gauge_seed'" in line, line


def test_unknown_parameters_helper(tmp_path):
    pf = tmp_path / "p.yaml"
    pf.write_text("wing_node:\n  ros__parameters:\n    body_axis: FRD\n")
    known = [p.name for p in TABLE] + ["use_sim_time"]
    argv = ["wing_node", "--ros-args", "--params-file", str(pf)]
    (msg,) = unknown_parameters(["body_axis", "rate_hz", "qos_overrides./poses.depth"],
                                known, argv)
    assert msg == f"unknown parameter 'body_axis' in params file {pf} (did you mean 'body_axes'?)"
    assert unknown_parameters(["rate_hz", "use_sim_time"], known, argv) == []
    assert did_you_mean("zzzz", known) == ""


def test_integer_for_a_double_on_the_command_line_runs(tiny_model):
    """``-p rate_hz:=50 -p stop_after:=1`` (integers) run as 50.0 Hz for
    1.0 s: 50 ticks, then a clean exit."""
    r = _run(["--ros-args", "-p", f"model_file:={tiny_model}", "-p", "rate_hz:=50",
              "-p", "dt:=0.02", "-p", "stop_after:=1", "-p", "wrench_reference:=[0, 0, 1]"])
    assert r.returncode == 0, r.stdout + r.stderr
    m = re.search(r"(\d+) ticks, simulated ([\d.]+) s", r.stdout + r.stderr)
    assert m and int(m.group(1)) == 50 and float(m.group(2)) == pytest.approx(1.0), r.stdout
    # a string or a boolean for a double is still refused
    line = _one_error_line(_run(["--ros-args", "-p", f"model_file:={tiny_model}",
                                 "-p", "rate_hz:=fast"]))
    assert "rate_hz: must be a finite number" in line, line
    line = _one_error_line(_run(["--ros-args", "-p", f"model_file:={tiny_model}",
                                 "-p", "dt:=true"]))
    assert "dt: must be a finite number" in line, line


def test_integers_for_doubles_in_process_and_at_run_time(probe, inproc_node, tiny_model):
    node = inproc_node(model_file=str(tiny_model), rate_hz=50, max_force=500,
                       wrench_reference=[1, 0, -2])
    assert node.p["rate_hz"] == 50.0 and type(node.p["rate_hz"]) is float
    assert node.p["max_force"] == 500.0 and type(node.p["max_force"]) is float
    assert node.p["wrench_reference"] == [1.0, 0.0, -2.0]
    assert all(type(v) is float for v in node.p["wrench_reference"])
    (r,) = node.set_parameters([Parameter("rate_hz", value=80)])
    assert r.successful, r.reason
    assert node.p["rate_hz"] == 80.0 and type(node.p["rate_hz"]) is float
    (r,) = node.set_parameters([Parameter("rate_hz", value="fast")])
    assert not r.successful and "rate_hz" in r.reason
    (r,) = node.set_parameters([Parameter("wrench_reference", value=[0.0, 1.0])])
    assert not r.successful and "wrench_reference" in r.reason
    assert node.p["rate_hz"] == 80.0
    # every double of the table is declared with dynamic typing
    for name in DOUBLES:
        assert node.describe_parameter(name).dynamic_typing, name
    assert coerce("gauge_seed", 3) == 3 and coerce("rate_hz", True) is True


def test_gauge_names_are_latched(probe, inproc_node, tiny_model):
    """``gauges/names``: one name per line, in the order of the ``gauges``
    array, kept for a subscriber that comes after the node started."""
    inproc_node(model_file=str(tiny_model), gauges=["tip_upper wing 1.0 0.0 0.01"])
    probe.spin(0.3)
    got = []
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.node.create_subscription(String, "gauges/names", got.append, qos)
    probe.spin_until(lambda: got, 10, "the latched gauge names")
    assert got[-1].data.split("\n") == ["root_upper", "root_lower", "tip_upper"]


def _player(args, timeout=60):
    return subprocess.run([sys.executable, "-m", "strainbeam_ros.node.load_player", *args],
                          capture_output=True, text=True, env=child_env(), timeout=timeout)


def test_load_player_unknown_station_against_the_model(tiny_model):
    """``--station nosuch --model FILE``: refused before ROS starts,
    listing the model's stations (members for ``--member``)."""
    r = _player(["--station", "nosuch", "--force", "0", "0", "1", "--model", str(tiny_model)])
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert "--station nosuch: no such station" in lines[0] and "mid, tip" in lines[0]
    r = _player(["--member", "spar", "--force", "0", "0", "1", "--model", str(tiny_model)])
    assert r.returncode == 2 and "members: wing" in r.stderr, r.stderr
    r = _player(["--station", "tip", "--model", "hale_aircraft.yaml", "--duration", "0"])
    assert "no such station" in r.stderr and "right_tip" in r.stderr, r.stderr


def test_load_player_unknown_station_against_the_running_node(probe, start_node, tiny_model):
    """Without --model the running wing_node's load topics say what it has:
    ``--station nosuch`` fails (exit 2) listing its stations and members."""
    from geometry_msgs.msg import PoseArray

    from conftest import wait_first
    node = start_node({"model_file": str(tiny_model)})
    poses = probe.collect("poses", PoseArray)
    wait_first(probe, poses, node)
    # --wait: how long the player's fresh DDS participant has to discover
    # the node's load subscriptions before it judges the station (2 s was
    # too short on a loaded 2-core machine: it then saw no wing_node at all)
    r = _player(["--station", "nosuch", "--force", "0", "0", "1", "--wait", "10",
                 "--duration", "0.2"])
    assert r.returncode == 2, r.stdout + r.stderr
    assert "no wing_node subscribes to loads/nosuch" in r.stderr, r.stderr
    assert "stations: mid, tip" in r.stderr and "members: wing" in r.stderr, r.stderr
    assert node.stop() == 0
