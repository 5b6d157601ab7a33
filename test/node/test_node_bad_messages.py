"""Bad input never stops the node or reaches the solver; solver failures
hold the last good state and recover."""

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray, WrenchStamped
from std_msgs.msg import Float64MultiArray

from conftest import diag_values, latest_status, wait_first
from strainbeam_ros.node import messages as ros_msgs
from strainbeam_ros.errors import SolverError
from strainbeam_ros.node.stepper import Stepper
from strainbeam_ros.node.wing_node import WingNode

BAD = [
    ("NaN", ros_msgs.wrench_stamped([math.nan, 0.0, 1.0])),
    ("Inf", ros_msgs.wrench_stamped([0.0, 0.0, 1.0], [0.0, math.inf, 0.0])),
    ("unknown frame", ros_msgs.wrench_stamped([0.0, 0.0, 1.0], frame_id="map")),
    ("other station's frame", ros_msgs.wrench_stamped([0.0, 0.0, 1.0],
                                                      frame_id="base_link/mid")),
    ("absurd magnitude", ros_msgs.wrench_stamped([0.0, 0.0, 1.0e12])),
]


def test_bad_messages_rejected_counted_node_alive(probe, start_node, tiny_model):
    """NaN, Inf, unknown frame and |F| > max_force on a node in another
    process: it keeps publishing finite data, ignores them, and
    /diagnostics reports rejected_messages = 5 (WARN in that second)."""
    node = start_node({"model_file": str(tiny_model), "max_force": 1.0e4})
    poses = probe.collect("poses", PoseArray)
    strain = probe.collect("strain", Float64MultiArray)
    diags = probe.diagnostics()
    wait_first(probe, poses, node)
    pubs = {t: probe.publisher(t, WrenchStamped) for t in ("loads/tip", "distributed_loads/wing")}
    for i, (what, msg) in enumerate(BAD):
        topic = "loads/tip" if i % 2 == 0 else "distributed_loads/wing"
        probe.publish_matched(pubs[topic], msg)
    probe.spin(0.3)
    n0 = len(poses)
    probe.spin_until(lambda: len(poses) - n0 > 20, 20, "poses after the bad messages")
    assert node.proc.poll() is None, node.log()
    for _, m in poses[n0:]:
        P, Q = ros_msgs.pose_array_to_numpy(m)
        assert np.all(np.isfinite(P)) and np.all(np.isfinite(Q))
    undeformed_tip = poses[0][1].poses[-1].position
    assert abs(poses[-1][1].poses[-1].position.z - undeformed_tip.z) < 1e-12
    for _, m in strain[-5:]:
        assert np.all(np.isfinite(np.asarray(m.data)))
    probe.spin_until(lambda: latest_status(diags, "wing_node") is not None and
                     diag_values(latest_status(diags, "wing_node"))["rejected_messages"] == "5",
                     10, "rejected_messages = 5 in /diagnostics")
    levels = [st.level for _, a in diags for st in a.status if "wing_node" in st.name]
    assert DiagnosticStatus.WARN in levels
    assert "rejected message" in node.log()
    assert node.stop() == 0


class FlakyTransient(Stepper):
    """The real stepper, failing while ``broken`` (the engine itself is
    trusted to raise SolverError; here the failure is injected through the
    core's stepper, not by patching the node).  Implements the Stepper
    protocol (and FlightStepper) by handing everything else to the real one."""

    def __init__(self, real):
        self.real = real
        self.broken = False
        self.calls = 0

    def step(self, h):
        self.calls += 1
        if self.broken:
            raise SolverError("injected failure", t=self.real.t)
        self.real.step(h)

    def reset(self):
        self.real.reset()

    def solve_static(self):
        return self.real.solve_static()

    def outputs(self):
        return self.real.outputs()

    t = property(lambda self: self.real.t)
    H = property(lambda self: self.real.H)
    eps = property(lambda self: self.real.eps)
    stats = property(lambda self: self.real.stats)
    aero = property(lambda self: self.real.aero)
    loads = property(lambda self: self.real.loads)

    def set_inputs(self, **inputs):
        return self.real.set_inputs(**inputs)

    def lift_distribution(self):
        return self.real.lift_distribution()


class FlakyNode(WingNode):
    def make_core(self, params):
        core = super().make_core(params)
        core.transient = FlakyTransient(core.transient)
        return core


def test_solver_failure_holds_state_and_recovers(probe, inproc_node, tiny_model):
    """A SolverError holds the last good state (outputs keep coming with
    it), diagnostics says ERROR with the reason; once the solver works
    again, the next load change lets it run again.  (The retry timing is
    tested on the core with a fake clock, test_sim.py.)"""
    node = inproc_node(model_file=str(tiny_model), cls=FlakyNode)
    flaky = node.core.transient
    poses = probe.collect("poses", PoseArray)
    diags = probe.diagnostics()
    probe.spin_until(lambda: len(poses) > 3, 20, "poses")
    pub = probe.publisher("loads/tip", WrenchStamped)
    probe.publish_matched(pub, ros_msgs.wrench_stamped([0.0, 0.0, 5.0]))
    probe.spin_until(lambda: "tip" in node.core.point_loads, 10, "load held")
    flaky.broken = True
    probe.spin_until(lambda: node.core.solver_error != "", 10, "solver error state")
    t_hold = node.core.t
    z_hold = float(node.core.H[-1, 0, 2])
    n0 = len(poses)
    probe.spin_until(lambda: len(poses) > n0 + 15, 20, "outputs while held")
    # the newest messages (past any that were on their way at the failure)
    z = {m.poses[-1].position.z for _, m in poses[-8:]}
    assert z == {z_hold}, "the held state is published"
    assert node.core.t == t_hold
    probe.spin_until(lambda: any(st.level == DiagnosticStatus.ERROR and "wing_node" in st.name
                                 and "injected" in diag_values(st).get("solver_error", "")
                                 for _, a in diags for st in a.status), 10, "ERROR diagnostics")
    flaky.broken = False
    probe.publish_matched(pub, ros_msgs.wrench_stamped([0.0, 0.0, 4.0]))
    probe.spin_until(lambda: node.core.solver_error == "", 10, "recovery")
    probe.spin_until(lambda: node.core.t > t_hold + 0.05, 10, "time advancing again")
    assert int(diag_values(latest_status(diags, "wing_node"))["solver_failures"]) >= 1
