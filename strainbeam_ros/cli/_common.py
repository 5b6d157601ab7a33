"""Shared pieces of the ``strainbeam`` commands: the one-line-error parser,
argument types, model/load input, JSON and table output, the progress bar."""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ..errors import SolverError

PROG = "strainbeam"
EXIT_INPUT = 2
EXIT_SOLVER = 3
EXIT_INTERNAL = 1

COMPONENTS = ("eps_x", "k_x", "k_y", "k_z")
COMPONENT_NAMES = ("extension", "twist", "flat bending", "edge bending")


class UsageError(Exception):
    """A bad command line (exit 2)."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and an exception, not
    usage text and sys.exit, so main() prints them uniformly."""

    def error(self, message):
        sub = self.prog[len(PROG):].strip()
        hint = f"see '{self.prog} --help'"
        raise UsageError(f"{sub + ': ' if sub else ''}{message} ({hint})")


def positive_float(text):
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return x


def positive_int(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return n


def rho_inf_arg(text):
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (0.0 <= x <= 1.0):
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return x


def load_inputs(args):
    from ..formats.model_file import load_model
    from ..formats.load_file import load_loads
    from ..beam.loads import LoadSet

    model = load_model(args.model)
    loads = load_loads(args.loads, model) if getattr(args, "loads", None) else LoadSet()
    return model, loads


def tolist(x):
    """numpy -> plain JSON-able Python (floats rounded to 12 significant
    digits to keep the output readable)."""
    if isinstance(x, dict):
        return {k: tolist(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [tolist(v) for v in x]
    if isinstance(x, np.ndarray):
        return tolist(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(f"{float(x):.12g}")
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def dump_json(obj) -> str:
    try:
        return json.dumps(tolist(obj), indent=2, allow_nan=False)
    except ValueError:
        raise SolverError("the solution contains NaN or Inf") from None


def stations_json(model, H) -> dict:
    return {name: {"member": st.member, "s": st.s, "node": int(st.node),
                   "position": H[st.node, 0], "axes": H[st.node, 1:4]}
            for name, st in model.stations.items()}


def table(headers, rows) -> str:
    """Fixed-width text table; numbers formatted by the caller."""
    cols = list(zip(*([headers] + rows))) if rows else [[h] for h in headers]
    widths = [max(len(str(c)) for c in col) for col in cols]
    lines = ["  ".join(str(h).ljust(w) for h, w in zip(headers, widths)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    for r in rows:
        lines.append("  ".join(str(c).rjust(w) if i else str(c).ljust(w)
                               for i, (c, w) in enumerate(zip(r, widths))).rstrip())
    return "\n".join(lines)


def model_summary(model, path, loads, loads_path) -> str:
    n_m = len(model.members)
    text = (f"model: {path} ({n_m} member{'s' * (n_m != 1)}, {model.n_elements} elements, "
            f"{model.n_nodes} nodes)")
    if loads_path:
        text += (f"\nloads: {loads_path} ({len(loads.point)} point, "
                 f"{len(loads.distributed)} distributed"
                 f"{', body motion' if loads.body_motion is not None else ''})")
    return text


class Progress:
    """Plain text progress bar on a terminal stream (no dependency)."""

    def __init__(self, stream, total, enabled):
        self.stream, self.total, self.enabled = stream, total, enabled
        self.t_start = time.monotonic()
        self.last = -1.0
        self.width = 30

    def update(self, t, force=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.last < 0.1:
            return
        self.last = now
        frac = min(max(t / self.total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = now - self.t_start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        eta_txt = f"ETA {eta:5.0f} s" if math.isfinite(eta) else "ETA     ? s"
        self.stream.write(f"\r[{bar}] {100 * frac:5.1f}%  t = {t:<9.4g}/ {self.total:.4g} s  "
                          f"{eta_txt}  ")
        self.stream.flush()

    def close(self, done=True):
        """Finish the bar (at 100% when ``done``) and end its line."""
        if self.enabled:
            if done:
                self.update(self.total, force=True)
            self.stream.write("\n")


def isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
