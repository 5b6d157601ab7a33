"""Helpers shared by ``wing_node`` and ``load_player`` (plain Python, no rclpy):
topic tokens, one-line errors, the real-time scheduling of ``realtime_priority``."""

from __future__ import annotations

import os
import re

TOKEN_RE = re.compile(r"[^A-Za-z0-9_]")


def topic_token(name: str) -> str:
    """A station or member name as a ROS topic token (invalid characters
    become '_', a leading digit gets a '_' prefix)."""
    tok = TOKEN_RE.sub("_", name)
    if not tok or tok[0].isdigit():
        tok = "_" + tok
    return tok


def first_line(exc) -> str:
    """The first line of an exception's text, for one-line error messages;
    rcl's ``, at /path/file.c:123`` source locations are dropped."""
    text = str(exc).strip()
    if not text:
        return type(exc).__name__
    line = text.splitlines()[0]
    return re.sub(r", at /\S+:\d+", "", line)


def set_realtime(priority: int, logger) -> bool:
    """``realtime_priority``: the calling thread (and threads it starts
    later) on SCHED_FIFO at ``priority`` (1-99; 0: nothing).  Measured
    here (docs/node.md "Timing"): a 1 kHz timer with 0.3 ms of work per
    tick on a machine loaded 4x over its cores ran at 420-470 Hz (p99
    period 10 ms) on the default scheduler, at 998 Hz (p99 1.14 ms) on
    SCHED_FIFO.  The kernel's real-time throttling (95 % of each second by
    default) still leaves the core to others when ticks never end.
    ``logger``: warning / info methods (an rclpy logger).  Returns whether
    the policy was set; a refusal is a warning."""
    if priority <= 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:   # EPERM without CAP_SYS_NICE; no Linux
        logger.warning(f"realtime_priority {priority}: SCHED_FIFO refused "
                       f"({first_line(exc)}); running on the default scheduler")
        return False
    logger.info(f"realtime_priority {priority}: ticking on SCHED_FIFO")
    return True
