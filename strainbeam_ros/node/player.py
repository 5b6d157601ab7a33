"""What ``load_player`` and ``motion_player`` share: waiting for
subscribers and for /clock, the one spin loop that plays a schedule on a
timer, and the command-line frame (``--ros-args``, signals, exit codes).

Both players are rclpy nodes with a ``run(executor, stop)`` method and the
attributes ``done`` (the schedule is over) and ``stalled`` (no /clock, or
/clock stood still for :data:`CLOCK_STALL_S`); ``stop()`` is True once a
signal asks to stop.
"""

from __future__ import annotations

import signal as _signal
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType

from .common import first_line
from .load_schedule import PlayerError

CLOCK_STALL_S = 5.0      # --use-sim-time: give up when /clock stops this long


def player_clock(node, use_sim_time: bool):
    """The time base of a player: the node's ROS clock (/clock) with
    ``use_sim_time``, else the steady clock."""
    return node.get_clock() if use_sim_time else Clock(clock_type=ClockType.STEADY_TIME)


def wait_for_subscribers(node, ex, publishers, count: int, wait: float, stop, hint: str = ""):
    """Spin ``ex`` until every publisher of ``publishers`` has ``count``
    subscribers, ``wait`` seconds [wall] passed or ``stop()``; then warn
    about the topics still short of them (``hint`` appended)."""
    t_end = time.monotonic() + wait

    def missing():
        return [p.topic_name for p in publishers if p.get_subscription_count() < count]
    while time.monotonic() < t_end and not stop() and missing():
        ex.spin_once(timeout_sec=0.02)
    short = missing()
    if short:
        node.get_logger().warning(f"fewer than {count} subscriber(s) on {', '.join(short)} "
                                  f"after {wait:g} s; publishing anyway{hint}")


def wait_for_clock(node, ex, clock, wait: float, stop):
    """Spin ``ex`` until ``clock`` (/clock) has a time, at most ``max(wait,
    1)`` seconds [wall]; else log an error and set ``node.stalled``."""
    limit = max(wait, 1.0)
    t_end = time.monotonic() + limit
    while clock.now().nanoseconds == 0 and not stop():
        if time.monotonic() > t_end:
            node.get_logger().error(
                f"no /clock after {limit:g} s (--use-sim-time needs a node with "
                "publish_clock: true)")
            node.stalled = True
            return
        ex.spin_once(timeout_sec=0.05)


def start_clock(node, ex, stop):
    """The players' time base once their subscribers are there
    (:func:`player_clock`), after waiting for /clock with
    ``node.use_sim_time`` (at most ``max(node.wait, 1)`` s).  Returns
    (clock, start time [ns] on it)."""
    clock = player_clock(node, node.use_sim_time)
    if node.use_sim_time:
        wait_for_clock(node, ex, clock, node.wait, stop)
    return clock, clock.now().nanoseconds


def run_notes(node, stop) -> str:
    """The end of a player's summary line: why it stopped early, if it did."""
    return ((" (interrupted)" if stop() else "")
            + (" (clock stalled)" if node.stalled else ""))


def spin_timer(node, ex, clock, rate: float, tick, stop, use_sim_time: bool):
    """The players' spin loop: ``tick()`` on a timer of ``1/rate`` seconds
    on ``clock`` (and once at once unless ``node.stalled``), spinning
    ``ex`` until ``node.done``, ``stop()``, ``node.stalled`` or rclpy
    shutdown; with ``use_sim_time`` it sets ``node.stalled`` (and warns)
    when /clock has not moved for :data:`CLOCK_STALL_S` wall seconds (the
    clock's owner may have gone: do not hang).  The timer is destroyed
    before it returns."""
    timer = node.create_timer(1.0 / rate, tick, clock=clock)
    if not node.stalled:
        tick()
    last = (clock.now().nanoseconds, time.monotonic())
    while not node.done and not stop() and not node.stalled and rclpy.ok():
        ex.spin_once(timeout_sec=0.05)
        if use_sim_time:
            now_ns = clock.now().nanoseconds
            if now_ns != last[0]:
                last = (now_ns, time.monotonic())
            elif time.monotonic() - last[1] > CLOCK_STALL_S:
                node.get_logger().warning(
                    f"/clock has not moved for {CLOCK_STALL_S:g} s; stopping")
                node.stalled = True
    node.destroy_timer(timer)


def play(prog: str, argv, prepare) -> int:
    """The command-line frame both players share: strip ``--ros-args``,
    ``prepare(rest)`` (parses the remaining arguments, raises PlayerError
    for bad input, returns ``(make_node, quiet)``), initialise ROS without
    its signal handlers (SIGINT/SIGTERM end playback cleanly: the player
    still zeroes what it published), run the node, print its summary line.
    Exit codes: 0, 2 for bad input, 130 when interrupted."""
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else argv)
    try:
        rest = remove_ros_args(argv)[1:]
    except Exception as exc:
        print(f"{prog}: error: bad --ros-args: {first_line(exc)}", file=sys.stderr)
        return 2
    try:
        make_node, quiet = prepare(rest)
    except PlayerError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:
        print(f"{prog}: error: cannot initialise ROS: {first_line(exc)}", file=sys.stderr)
        return 2
    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True

    old = {s: _signal.signal(s, on_signal) for s in (_signal.SIGINT, _signal.SIGTERM)}
    node = None
    rc = 0
    try:
        node = make_node()
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        try:
            line = node.run(ex, lambda: stop["flag"])
        except PlayerError as exc:       # found out against the running node
            print(f"{prog}: error: {exc}", file=sys.stderr)
            rc = 2
        else:
            if not quiet:
                print(f"{prog}: {line}", flush=True)
        ex.shutdown()
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = 130
    finally:
        for s, h in old.items():
            _signal.signal(s, h)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
