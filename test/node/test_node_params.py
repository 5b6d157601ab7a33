"""Parameters: validation at start-up (one clear line, exit code 2,
nothing started) and at run time (refused with a reason)."""

import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rclpy.parameter import Parameter

from conftest import child_env, wait_first
from strainbeam_ros.node.params import PARAMS, TABLE, defaults, validate

DEFAULTS = {name: default for name, default, _, _ in PARAMS if default is not None}


def test_defaults_are_valid_and_documented():
    assert validate({**DEFAULTS, "use_sim_time": False}) == []
    assert validate(defaults()) == []
    for name, default, desc, _ in PARAMS:
        assert len(desc) > 20, name
    names = [p[0] for p in PARAMS]
    for required in ("model_file", "rate_hz", "dt", "rho_inf", "frame_id", "load_timeout",
                     "publish_clock", "realtime_factor", "rerun_mode", "rerun_url",
                     "rerun_path"):
        assert required in names


@pytest.mark.parametrize("change,fragment", [
    ({"rate_hz": 0.0}, "rate_hz"),
    ({"rate_hz": float("nan")}, "rate_hz"),
    ({"dt": -1.0}, "dt"),
    ({"rho_inf": 1.5}, "rho_inf"),
    ({"frame_id": ""}, "frame_id"),
    ({"frame_id": "/base_link"}, "frame_id"),
    ({"load_timeout": -1.0}, "load_timeout"),
    ({"realtime_factor": 5.0}, "publish_clock"),
    ({"publish_clock": True, "use_sim_time": True}, "use_sim_time"),
    ({"rerun_mode": "tv"}, "rerun_mode"),
    ({"rerun_mode": "serve", "rerun_url": "host:99999"}, "rerun_url"),
    ({"max_force": 0.0}, "max_force"),
    ({"gauges": ["only three words"]}, "gauges"),
    ({"rate_hz": 1.0, "dt": 1e-5}, "steps per tick"),
])
def test_validate_refuses(change, fragment):
    errs = validate({**DEFAULTS, "use_sim_time": False, **change})
    assert errs and any(fragment in e for e in errs), errs


def _run(args, timeout=60):
    return subprocess.run([sys.executable, "-m", "strainbeam_ros.node.wing_node", *args],
                          capture_output=True, text=True, env=child_env(), timeout=timeout)


@pytest.mark.parametrize("ros_args,fragment", [
    (["-p", "rate_hz:=-5.0"], "rate_hz"),
    (["-p", "newton_max_iter:=2.5"], "must be an integer"),   # a double for an integer
    (["-p", "model_file:=/nonexistent/wing.yaml"], "model_file"),
    (["-p", "rerun_mode:=television"], "rerun_mode"),
    (["-p", "publish_clock:=true", "-p", "use_sim_time:=true"], "use_sim_time"),
    # every bad value named on the one line, not the first and a count
    (["-p", "body_axes:=FRDD", "-p", "lockstep_topic:=body_imus"],
     "invalid parameter body_axes: must be one of FLU, FRD, got 'FRDD'; invalid parameter "
     "lockstep_topic"),
])
def test_bad_start_parameter_exits_with_one_line(ros_args, fragment):
    r = _run(["--ros-args", *ros_args])
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("wing_node: error:") and fragment in lines[0], lines[0]
    assert "Traceback" not in r.stderr


def test_unreadable_params_file_exits_with_one_line(tmp_path):
    bad = tmp_path / "mixed.yaml"
    bad.write_text("wing_node:\n  ros__parameters:\n    gauges: [1, 2.5]\n")
    for path in (bad, tmp_path / "missing.yaml"):
        r = _run(["--ros-args", "--params-file", str(path)])
        assert r.returncode == 2
        lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("wing_node: error:"), lines


def test_rerun_mode_off_unquoted_is_off(probe, inproc_node, tiny_model):
    """``-p rerun_mode:=off`` is the YAML boolean false: read as 'off'."""
    node = inproc_node(model_file=str(tiny_model), rerun_mode=False)
    assert node.p["rerun_mode"] == "off" and node.mirror is None


def test_ros_descriptors_come_from_the_table(probe, inproc_node, tiny_model):
    """Every parameter's ROS descriptor (what ``ros2 param describe``
    shows) is made from its row of the table: description, read-only flag
    and, for closed ranges, the range; and the table's range is what
    validate enforces."""
    node = inproc_node(model_file=str(tiny_model))
    for prm in TABLE:
        d = node.describe_parameter(prm.name)
        assert d.description == prm.description and d.read_only == (not prm.runtime)
        rng = prm.ros_range
        if rng is None:
            assert not d.floating_point_range and not d.integer_range, prm.name
        else:
            r = (d.floating_point_range or d.integer_range)[0]
            assert (r.from_value, r.to_value) == rng, prm.name
            over = rng[1] * 2 if rng[1] > 0 else 1
            assert any(prm.name in e for e in validate({**defaults(), prm.name: over}))
    assert node.describe_parameter("dt").floating_point_range[0].to_value == 0.1
    assert node.describe_parameter("newton_max_iter").integer_range[0].from_value == 1


def test_bad_model_file_exits_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("members: [{name: w, length: -1}]\n")
    r = _run(["--ros-args", "-p", f"model_file:={bad}"])
    assert r.returncode == 2
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and str(bad) in lines[0], lines


def test_params_file_and_runtime_refusal(probe, start_node, tiny_model, tmp_path):
    """A --params-file is read; run-time changes go through the validator
    (another process sets them with AsyncParameterClient)."""
    from rclpy.parameter_client import AsyncParameterClient
    pf = tmp_path / "params.yaml"
    pf.write_text(f"""\
wing_node:
  ros__parameters:
    model_file: {tiny_model}
    rate_hz: 50.0
    dt: 0.02
    max_force: 500.0
""")
    node = start_node(args=["--params-file", str(pf)])
    poses = probe.collect("poses", PoseArray)
    wait_first(probe, poses, node)
    cli = AsyncParameterClient(probe.node, "wing_node")
    probe.spin_until(lambda: cli.services_are_ready(), 10, "parameter services")

    def get(names):
        fut = cli.get_parameters(names)
        probe.spin_until(fut.done, 10, "get_parameters")
        return fut.result().values

    vals = get(["rate_hz", "max_force"])
    assert vals[0].double_value == 50.0 and vals[1].double_value == 500.0

    def set_(**kw):
        fut = cli.set_parameters([Parameter(k, value=v) for k, v in kw.items()])
        probe.spin_until(fut.done, 10, "set_parameters")
        return fut.result().results

    r = set_(rate_hz=-3.0)[0]
    assert not r.successful and "rate_hz" in r.reason
    r = set_(realtime_factor=4.0)[0]
    assert not r.successful and "publish_clock" in r.reason
    r = set_(model_file="/tmp/other.yaml")[0]
    assert not r.successful and "read-only" in r.reason
    r = set_(max_force=1000.0)[0]
    assert r.successful
    def step_of_stamps(n=30):
        """Median simulated-time step between consecutive poses (1/rate_hz;
        a lost best-effort message or a moved epoch does not move it)."""
        i0 = len(poses)
        probe.spin_until(lambda: len(poses) - i0 >= n, 30, f"{n} poses")
        st = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in poses[i0:]]
        return float(np.median(np.diff(st)))

    assert abs(step_of_stamps() - 0.02) < 1e-3              # 50 Hz from the params file
    r = set_(rate_hz=100.0)[0]             # re-times the node
    assert r.successful
    probe.spin(0.2)
    assert abs(step_of_stamps() - 0.01) < 1e-3              # 100 Hz now
    assert node.proc.poll() is None
    assert node.stop() == 0
