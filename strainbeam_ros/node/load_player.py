"""``load_player``: publish loads for ``wing_node`` from a load file or arguments.

Examples::

    load_player --station tip --force 0 0 30 --sine 20 --duration 5
    load_player --member wing --force 0 0 2 --frame local --ramp 0 2
    load_player --loads config/demo_loads.yaml --model config/hale_wing.yaml
    load_player --station tip --force 0 0 30 --ros-args -r __ns:=/left_wing

Every ``1/rate`` seconds it publishes, per topic, the sum of its loads
scaled by their signals at the time since start (load file signals
included: constant, step, ramp, sine, table), as geometry_msgs/WrenchStamped
on ``loads/<station>`` (point loads) and ``distributed_loads/<member>``
(per unit length, uniform over the member), reliable QoS.  A dead load
(``frame: body``) is stamped with ``frame_id``, a follower load
(``frame: local``) with ``<frame_id>/<station>`` or ``<frame_id>/<member>``.
After ``--duration`` seconds, or on Ctrl-C / SIGTERM, it publishes zero
wrenches on every topic (which removes the loads from the node), waits for
them to be acknowledged and exits.  With ``--use-sim-time`` the time base
is /clock (e.g. ``wing_node`` with ``publish_clock: true``): signals and
``--duration`` are then in simulated time, and the player stops when /clock
stands still for 5 s (its node has gone).
"""

from __future__ import annotations

import argparse
import sys
from typing import Optional

import rclpy
import rclpy.duration
import rclpy.parameter
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from . import messages as ros_msgs
from .load_schedule import (Channel, PlayerError, Schedule, channels,  # noqa: F401
                            loadset_from_args, loadset_from_file, schedule_from_args)
from .player import play, run_notes, spin_timer, start_clock, wait_for_subscribers


def build_parser():
    p = argparse.ArgumentParser(
        prog="load_player",
        description="Publish point and distributed loads to wing_node, then zero them.",
        epilog="ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/left_wing).")
    src = p.add_argument_group("loads from a file")
    src.add_argument("--loads", metavar="FILE", help="load file (YAML, strainbeam format)")
    src.add_argument("--model", metavar="FILE",
                     help="model the load file refers to (default: the shipped default "
                     "wing); with --station / --member: the model they are checked "
                     "against before anything is sent (without it they are checked "
                     "against the running wing_node's topics)")
    one = p.add_argument_group("one load from arguments")
    one.add_argument("--station", help="point load at this station (topic loads/<station>)")
    one.add_argument("--member", help="distributed load on this member "
                     "(topic distributed_loads/<member>, per unit length)")
    one.add_argument("--force", nargs=3, type=float, default=[0.0, 0.0, 0.0],
                     metavar=("FX", "FY", "FZ"), help="force [N or N/m]")
    one.add_argument("--moment", nargs=3, type=float, default=[0.0, 0.0, 0.0],
                     metavar=("MX", "MY", "MZ"), help="moment [N m or N m/m]")
    one.add_argument("--frame", choices=("body", "local"), default="body",
                     help="body: dead load, body-frame components; local: follower load, "
                     "components in the node's local frame (default body)")
    sig = one.add_mutually_exclusive_group()
    sig.add_argument("--sine", type=float, metavar="OMEGA",
                     help="scale by sin(OMEGA (t - t0) + phase), OMEGA in rad/s")
    sig.add_argument("--step", type=float, metavar="T0", help="0 before T0, 1 after")
    sig.add_argument("--ramp", nargs=2, type=float, metavar=("T0", "T1"),
                     help="0 before T0, linear to 1 at T1")
    one.add_argument("--phase", type=float, default=0.0, help="sine phase [rad]")
    one.add_argument("--t0", type=float, default=0.0, help="sine start time [s]")
    run = p.add_argument_group("publishing")
    run.add_argument("--rate", type=float, default=50.0, help="publish rate [Hz] (default 50)")
    run.add_argument("--duration", type=float, default=10.0,
                     help="seconds to play before the zero wrenches (default 10)")
    run.add_argument("--frame-id", default="base_link",
                     help="the node's frame_id parameter (default base_link)")
    run.add_argument("--namespace", default="",
                     help="namespace of the wing_node, e.g. /left_wing")
    run.add_argument("--wait", type=float, default=5.0,
                     help="seconds to wait for wing_node to subscribe before starting "
                     "(default 5)")
    run.add_argument("--subscribers", type=int, default=1, metavar="N",
                     help="subscribers per topic to wait for (default 1: wing_node; more "
                     "when a recorder listens too)")
    run.add_argument("--use-sim-time", action="store_true",
                     help="time base /clock instead of the wall clock")
    run.add_argument("--quiet", action="store_true", help="no summary line")
    return p


def check_target(a, model_path: str):
    """PlayerError unless ``--station`` / ``--member`` of the parsed
    arguments ``a`` is in the model file ``model_path`` (relative: the
    working directory, then the package's config folder); the error lists
    what the model has."""
    from ..errors import ModelError
    from ..formats.model_file import load_model
    from ..resources import resolve_config
    try:
        model = load_model(str(resolve_config(model_path)))
    except (ModelError, FileNotFoundError) as exc:
        raise PlayerError(f"--model: {exc}") from exc
    if a.station and a.station not in model.stations:
        raise PlayerError(f"--station {a.station}: no such station in {model_path}; its "
                          f"stations: {', '.join(model.stations) or 'none'}")
    names = [m.name for m in model.members]
    if a.member and a.member not in names:
        raise PlayerError(f"--member {a.member}: no such member in {model_path}; its "
                          f"members: {', '.join(names)}")


def missing_targets(node, topics) -> Optional[str]:
    """Why ``topics`` (relative, e.g. ``loads/nosuch``) have no wing_node
    behind them while the node's namespace has other load topics with
    subscribers (a wing_node runs there, with other stations / members),
    or None.  The reason lists the stations and members it subscribes."""
    have = {}
    ns = node.get_namespace().rstrip("/")
    for name, _ in node.get_topic_names_and_types():
        for kind in ("loads", "distributed_loads"):
            head = f"{ns}/{kind}/"
            if name.startswith(head) and "/" not in name[len(head):] \
                    and node.count_subscribers(name) > 0:
                have.setdefault(kind, []).append(name[len(head):])
    if not have:
        return None                 # no wing_node here at all: only the warning
    wanted = [t for t in topics if node.count_subscribers(node.resolve_topic_name(t)) == 0]
    if not wanted:
        return None
    return (f"no wing_node subscribes to {', '.join(wanted)} in namespace {ns or '/'}; its "
            f"stations: {', '.join(sorted(have.get('loads', []))) or 'none'}; members: "
            f"{', '.join(sorted(have.get('distributed_loads', []))) or 'none'}")


class LoadPlayer(Node):
    """Publishes a :class:`Schedule` (rclpy must be initialised).
    ``run(executor, stop)`` plays it and returns a one-line summary."""

    QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

    def __init__(self, schedule: Schedule, rate=50.0, use_sim_time=False, wait=5.0,
                 subscribers=1, namespace=""):
        super().__init__("load_player", **({"namespace": namespace} if namespace else {}))
        if use_sim_time:
            self.set_parameters([rclpy.parameter.Parameter("use_sim_time", value=True)])
        self.schedule = schedule
        self.rate = rate
        self.use_sim_time = use_sim_time
        self.wait = wait
        self.subscribers = subscribers
        self.pubs = {ch.topic: self.create_publisher(WrenchStamped, ch.topic, self.QOS)
                     for ch in schedule.channels}
        self.sent = 0
        self.t = 0.0
        self.done = False
        self.stalled = False

    def publish(self, items):
        stamp = self.get_clock().now().to_msg()
        for ch, f, m in items:
            self.pubs[ch.topic].publish(ros_msgs.wrench_stamped(f, m, ch.frame, stamp))
            self.sent += 1

    def run(self, ex, stop) -> str:
        """Wait for subscribers (and /clock), play the schedule, send the
        zero wrenches and wait for their acknowledgement.  ``stop()``:
        True once a signal asks to stop."""
        wait_for_subscribers(self, ex, self.pubs.values(), self.subscribers, self.wait, stop,
                             " (is wing_node running in this namespace and ROS_DOMAIN_ID?)")
        # a station or member the running wing_node does not have: fail
        # (naming what it has) rather than publish into the void
        why = missing_targets(self, list(self.pubs))
        if why:
            raise PlayerError(why)
        clock, start = start_clock(self, ex, stop)

        def tick():
            if self.done:
                return
            self.t = (clock.now().nanoseconds - start) * 1e-9
            if self.schedule.done(self.t):
                self.done = True
                return
            self.publish(self.schedule.at(self.t))

        spin_timer(self, ex, clock, self.rate, tick, stop, self.use_sim_time)
        self.publish(self.schedule.zeros())
        for p in self.pubs.values():
            p.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
        return (f"{self.sent} messages on "
                f"{', '.join(self.resolve_topic_name(t) for t in self.pubs)} over "
                f"{self.t:.2f} s; zero wrenches sent" + run_notes(self, stop))


def main(argv=None) -> int:
    def prepare(rest):
        a = build_parser().parse_args(rest)
        schedule = schedule_from_args(a)
        if a.model and not a.loads and (a.station or a.member):
            check_target(a, a.model)
        return (lambda: LoadPlayer(schedule, rate=a.rate, use_sim_time=a.use_sim_time,
                                   wait=a.wait, subscribers=a.subscribers,
                                   namespace=a.namespace)), a.quiet

    return play("load_player", argv, prepare)


if __name__ == "__main__":
    sys.exit(main())
