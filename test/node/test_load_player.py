"""load_player: arguments and load files to wrench messages, and a sine
tip load driving wing_node end to end."""

import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray, WrenchStamped

from conftest import child_env, diag_values, latest_status, wait_first
from strainbeam_ros.node import load_player as lp


def _args(*a):
    return lp.build_parser().parse_args(list(a))


def test_arguments_to_channels():
    ls = lp.loadset_from_args(_args("--station", "tip", "--force", "0", "0", "30",
                                    "--sine", "20"))
    (ch,) = lp.channels(ls, "base_link")
    assert ch.topic == "loads/tip" and ch.frame == "base_link" and not ch.follower
    t = 0.05
    f, m = ch.wrench(t)
    np.testing.assert_allclose(f, [0.0, 0.0, 30.0 * np.sin(20.0 * t)])
    np.testing.assert_allclose(m, 0.0)
    ls = lp.loadset_from_args(_args("--member", "wing", "--force", "0", "0", "2",
                                    "--frame", "local", "--ramp", "1", "3"))
    (ch,) = lp.channels(ls, "base_link")
    assert ch.topic == "distributed_loads/wing" and ch.frame == "base_link/wing"
    np.testing.assert_allclose(ch.wrench(2.0)[0], [0.0, 0.0, 1.0])
    with pytest.raises(lp.PlayerError):
        lp.loadset_from_args(_args("--force", "1", "0", "0"))           # no target


def test_schedule_says_what_to_publish_when():
    """The plain schedule: at t the sum of each channel's loads times their
    signals, nothing from the duration on, and a zero wrench per topic to
    close; bad arguments are one-line PlayerErrors."""
    a = _args("--station", "tip", "--force", "0", "0", "30", "--step", "0.5",
              "--duration", "2")
    sch = lp.schedule_from_args(a)
    assert isinstance(sch, lp.Schedule) and sch.topics == ["loads/tip"]
    ((ch, f, m),) = sch.at(0.4)
    assert ch.frame == "base_link" and f[2] == 0.0
    ((_, f, _),) = sch.at(1.0)
    assert f[2] == 30.0
    assert sch.at(2.0) == [] and sch.done(2.0) and not sch.done(1.999)
    ((_, f, m),) = sch.zeros()
    assert not f.any() and not m.any()
    for bad in (["--station", "tip", "--rate", "0"], ["--station", "tip", "--duration", "-1"],
                ["--station", "tip", "--loads", "x.yaml"]):
        with pytest.raises(lp.PlayerError):
            lp.schedule_from_args(_args(*bad))


def test_load_file_to_channels(tmp_path, tiny_model):
    f = tmp_path / "loads.yaml"
    f.write_text("""\
point_loads:
  - {station: tip, force: [0.0, 0.0, 4.0], frame: body, signal: {type: sine, omega: 10.0}}
  - {station: tip, force: [0.0, 0.0, 1.0], frame: body}
  - {station: mid, force: [0.0, 0.0, 0.0], moment: [1.0, 0.0, 0.0], frame: local}
distributed_loads:
  - {member: wing, force: [0.0, 0.0, 2.0], frame: body, signal: {type: step, t0: 0.5}}
""")
    chans = {c.topic: c for c in lp.channels(lp.loadset_from_file(str(f), str(tiny_model)),
                                             "base_link")}
    assert set(chans) == {"loads/tip", "loads/mid", "distributed_loads/wing"}
    t = 0.1
    np.testing.assert_allclose(chans["loads/tip"].wrench(t)[0],
                               [0.0, 0.0, 4.0 * np.sin(1.0) + 1.0])
    assert chans["loads/mid"].frame == "base_link/mid"
    np.testing.assert_allclose(chans["distributed_loads/wing"].wrench(0.4)[0], 0.0)
    np.testing.assert_allclose(chans["distributed_loads/wing"].wrench(0.6)[0], [0, 0, 2.0])


def test_bad_arguments_exit_2():
    r = subprocess.run([sys.executable, "-m", "strainbeam_ros.node.load_player", "--station",
                        "tip", "--force", "0", "0", "nan"], capture_output=True, text=True,
                       env=child_env(), timeout=60)
    assert r.returncode == 2 and "load_player: error:" in r.stderr


def test_sine_load_end_to_end(probe, start_node, tiny_model):
    """load_player --station tip --force 0 0 10 --sine 10 for 2 s against a
    running wing_node: the tip oscillates up and down in phase with the
    load (first mode 24.9 rad/s, well above 10 rad/s, so the response
    follows the quasi-static amplitude ~0.067 m), then the zero wrench
    removes the load and the tip returns to rest."""
    node = start_node({"model_file": str(tiny_model)})
    poses = probe.collect("poses", PoseArray)
    wrenches = probe.collect("loads/tip", WrenchStamped, qos=10)
    diags = probe.diagnostics()
    wait_first(probe, poses, node)
    n0 = len(poses)
    player = subprocess.Popen(
        [sys.executable, "-m", "strainbeam_ros.node.load_player", "--station", "tip",
         "--force", "0", "0", "10", "--sine", "10", "--duration", "2.0", "--rate", "100",
         "--subscribers", "2"],                  # wing_node and this probe
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=child_env())
    probe.spin_until(lambda: player.poll() is not None, 30, "load_player to finish")
    out = player.stdout.read()
    assert player.returncode == 0, out
    assert "zero wrenches sent" in out
    probe.spin_until(lambda: abs(poses[-1][1].poses[-1].position.z) < 1e-3, 20,
                     "the tip to settle after the zero wrench")
    z = np.array([m.poses[-1].position.z for _, m in poses[n0:]])
    assert z.max() > 0.04 and z.min() < -0.04, (z.max(), z.min())
    assert np.allclose([w.wrench.force.z for _, w in wrenches[-1:]], 0.0)
    fz = np.array([w.wrench.force.z for _, w in wrenches[:-1]])
    # ~200 at 100 Hz on an idle machine; the count is a rate, not checked
    assert len(fz) > 20 and fz.max() > 9.5 and fz.min() < -9.5
    probe.spin_until(lambda: latest_status(diags, "wing_node") is not None and
                     diag_values(latest_status(diags, "wing_node"))["active_point_loads"]
                     == "0", 10, "no active loads after the player")
    assert node.stop() == 0, node.log()


def test_use_sim_time_follows_lockstep_clock(probe, start_node, tiny_model):
    """--use-sim-time against wing_node with publish_clock at realtime_factor
    0.5: --duration 1.0 is simulated time, so the player runs ~2 s of wall
    time and its messages are stamped with /clock."""
    node = start_node({"model_file": str(tiny_model), "publish_clock": True,
                       "realtime_factor": 0.5})
    poses = probe.collect("poses", PoseArray)
    wrenches = probe.collect("loads/tip", WrenchStamped, qos=10)
    wait_first(probe, poses, node)
    player = subprocess.Popen(
        [sys.executable, "-m", "strainbeam_ros.node.load_player", "--station", "tip",
         "--force", "0", "0", "5", "--duration", "1.0", "--use-sim-time",
         "--subscribers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=child_env())
    probe.spin_until(lambda: player.poll() is not None, 30, "load_player to finish")
    out = player.stdout.read()
    assert player.returncode == 0 and "clock stalled" not in out, out
    loads = [(tw, w) for tw, w in wrenches if w.wrench.force.z != 0.0]
    assert len(loads) > 20
    stamps = [w.header.stamp.sec + 1e-9 * w.header.stamp.nanosec for _, w in loads]
    assert stamps[-1] < 100              # /clock time (from 0), not the wall clock
    sim_span = stamps[-1] - stamps[0]
    wall_span = loads[-1][0] - loads[0][0]
    # --duration in simulated time: at most 1 s of /clock, which at half
    # speed is at least ~2 s of wall time (lockstep is never faster than
    # asked; a busy machine only makes it slower)
    assert 0.5 <= sim_span <= 1.0, sim_span
    assert wall_span >= 1.6, wall_span
    assert node.stop() == 0


def test_use_sim_time_without_clock_gives_up(tmp_path):
    r = subprocess.run([sys.executable, "-m", "strainbeam_ros.node.load_player", "--station", "tip",
                        "--force", "0", "0", "5", "--use-sim-time", "--wait", "1"],
                       capture_output=True, text=True, env=child_env(), timeout=60)
    assert r.returncode == 0
    assert "no /clock" in r.stderr + r.stdout
