"""The diagnostics of :class:`~strainbeam_ros.node.sim.WingSim`: run-long
time histograms, the one-second report window, the diagnostics values
(the keys of docs/node.md "Diagnostics", in that order), their level and
the end-of-run summary line.  Plain Python: the core calls these with
itself; ``wing_node`` turns a :class:`Report` into a DiagnosticArray.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Report:
    """One diagnostics report: level ``OK`` | ``WARN`` | ``ERROR``, a message
    and the values (the keys of docs/node.md, in that order)."""

    level: str
    message: str
    values: dict


class TimeHistogram:
    """Durations [s] counted in bins of ``width`` seconds (the last bin
    takes everything longer), for the run-long median and p99 of the tick
    and step times at a cost of one increment per tick (a node runs for
    days: no list of every tick).  Quantiles are bin upper edges (within
    ``width``); mean and max are exact."""

    def __init__(self, width: float = 1e-5, bins: int = 50_000):
        self.width = float(width)
        self.counts = np.zeros(int(bins), np.int64)
        self.n = 0
        self.total = 0.0
        self.max = 0.0

    def add(self, seconds: float):
        i = int(seconds / self.width)
        self.counts[i if i < self.counts.size else -1] += 1
        self.n += 1
        self.total += seconds
        if seconds > self.max:
            self.max = seconds

    def quantile(self, q: float) -> float:
        """The q-quantile [s] (0 with nothing counted): the upper edge of
        the bin holding it, at most the largest duration."""
        if self.n == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.counts), q * self.n, side="left"))
        if k >= self.counts.size - 1:       # the last bin holds everything longer
            return self.max
        return min((k + 1) * self.width, self.max)

    @property
    def mean(self) -> float:
        return self.total / self.n if self.n else 0.0


@dataclass
class Window:
    """One report window: started at clock time ``t0`` [s] and simulated
    time ``sim0`` [s]; its ticks, the sum and max of their step times [s],
    its overruns and skipped ticks; the largest lag of its ticks [s]."""

    t0: float
    sim0: float
    ticks: int = 0
    step_sum: float = 0.0
    step_max: float = 0.0
    overruns: int = 0
    skipped: int = 0
    lag_max: float = 0.0


def diagnostics_values(sim, now: float, rerun_dropped: int = 0) -> dict:
    """The diagnostics values of ``sim`` (a WingSim) over its current
    window at clock time ``now`` [s], keys as in docs/node.md."""
    w = sim._window
    wall = max(now - w.t0, 1e-9)
    t = sim.t
    sim_adv = t - w.sim0
    step_mean = w.step_sum / w.ticks if w.ticks else 0.0
    period = 1.0 / sim.p["rate_hz"]
    return {
        "sim_time": t,
        "tick_rate_hz": w.ticks / wall,
        "real_time_factor": sim_adv / wall if sim_adv >= 0 else 0.0,
        "compute_real_time_factor": (period / step_mean) if step_mean > 0 else 0.0,
        "step_time_mean_ms": 1e3 * step_mean,
        "step_time_max_ms": 1e3 * w.step_max,
        "newton_iterations": sim.last_iterations,
        "residual": sim.last_residual,
        "constraint_violation": sim.last_violation,
        "substeps_per_tick": sim.last_substeps,
        "tick_overruns": sim.overruns,
        "ticks_skipped": sim.skipped,
        "rejected_messages": sim.rejected,
        "solver_failures": sim.solver_failures,
        "paused": sim.paused,
        "active_point_loads": len(sim.point_loads),
        "active_distributed_loads": len(sim.distributed_loads),
        "solver_error": sim.solver_error,
        "rerun_dropped": rerun_dropped,
        "model_file": sim.model_file,
        "body_motion_held": "imu" in sim.body_motion,
        "body_motion_timeouts": sim.body_motion_timeouts,
        "active_nodal_loads": len(sim._nodal_point_loads()),
        "air_velocity_held": "freestream" in sim.inputs["air"],
        "active_flaps": len(sim.inputs["flaps"]),
        # lag and lockstep (docs/node.md "Diagnostics", "Lockstep with a flight stack")
        "lag_s": sim.lag_s,
        "lag_max_s": w.lag_max,
        "input_stamp": 0.0 if sim.tick_input_ns is None else sim.tick_input_ns * 1e-9,
        "input_age_s": -1.0 if sim.input_age_s is None else sim.input_age_s,
        "lockstep": sim.lockstep,
        "lockstep_samples": sim.lockstep_samples,
        "lockstep_silence_s": sim.lockstep_silence(now) if sim.lockstep else 0.0,
        "lockstep_stamp_gaps": sim.lockstep_stamp_gaps,
        "lockstep_waiting": sim.lockstep_waiting,
        "tentative_steps": sim.tentative_steps,
        "tentative_failures": sim.tentative_failures,
        # free flight (node/free_flight.py)
        "flight_mode": sim.p.get("flight_mode", "prescribed"),
        "flight_hold": sim.flight_hold,
        "flight_holds": sim.flight_holds,
        "active_thrusts": len(sim.inputs["thrust"]) if "thrust" in sim.inputs else 0,
    }


def report_level(window: Window, solver_error: str, new_rejects: int, paused: bool,
                 lag: float = 0.0, period: float = float("inf"),
                 lag_error: float = float("inf"), clock: str = "wall",
                 silence: float = None, silence_timeout: float = 0.0):
    """``(level, message)`` of a report window: ERROR while a solver
    failure is held, or when the last tick's outputs were more than
    ``lag_error`` [s] behind the driving ``clock`` (its name for the
    message); WARN for overruns or skipped ticks, for a lag above one tick
    ``period`` [s], for a lockstep flight stack silent for ``silence`` [s]
    > ``silence_timeout`` (> 0), else for messages rejected in the window;
    else OK (``paused`` or ``running``).  The lag counts only while
    running (a paused node is deliberately behind)."""
    if solver_error:
        return "ERROR", "solver failure, holding the last good state: " + solver_error[:200]
    lagging = not paused and lag > period * (1.0 + 1e-9)
    if lagging and lag > lag_error:
        return "ERROR", (f"outputs {lag:.3f} s behind the {clock} clock (more than "
                         f"lag_error_s {lag_error:g} s): the node cannot follow it")
    if window.overruns or window.skipped:
        return "WARN", (f"{window.overruns} tick overrun(s), {window.skipped} skipped "
                        "tick(s) in the last second"
                        + (f"; outputs {lag:.3f} s behind the {clock} clock" if lagging
                           else ""))
    if lagging:
        return "WARN", f"outputs {lag:.3f} s behind the {clock} clock (more than one tick)"
    if silence is not None and silence_timeout > 0.0 and silence > silence_timeout:
        return "WARN", (f"lockstep: no body_imu sample for {silence:.1f} s (lockstep_timeout "
                        f"{silence_timeout:g} s): the flight stack is silent")
    if new_rejects:
        return "WARN", f"{new_rejects} message(s) rejected in the last second"
    return "OK", "paused" if paused else "running"


def summary_line(sim, now: float) -> str:
    """One line for the end of a run of ``sim`` (a WingSim) at clock time
    ``now`` [s]: ticks, simulated and wall time, counters, the mean step
    time and the run-long tick and step time quantiles [ms]."""
    tt, st = sim.tick_times, sim.step_times
    return (f"{sim.ticks} ticks, simulated {sim.t:.3f} s in {now - sim.started:.3f} s "
            f"of wall time, tick overruns {sim.overruns}, ticks skipped {sim.skipped}, "
            f"rejected messages {sim.rejected}, solver failures {sim.solver_failures}, "
            f"step time mean {1e3 * sim.step_total / max(sim.steps_timed, 1):.2f} ms "
            f"per tick; tick time median {1e3 * tt.quantile(0.5):.3f} p99 "
            f"{1e3 * tt.quantile(0.99):.3f} max {1e3 * tt.max:.3f} ms, step time median "
            f"{1e3 * st.quantile(0.5):.3f} p99 {1e3 * st.quantile(0.99):.3f} max "
            f"{1e3 * st.max:.3f} ms")
