"""Load file (YAML) -> :class:`~strainbeam_ros.beam.loads.LoadSet`.

The format is documented in ``docs/file-formats.md``.  A load file refers
to a model: point loads name one of its stations, distributed loads one of
its members.  Units: N and N m for point loads, N/m and N m/m for
distributed loads, s and rad/s for signals.

``frame: body`` (default) makes a *dead* load, components fixed in the body
frame B (``follower=False``); ``frame: local`` makes a *follower* load,
components fixed in the node's local frame (w_x, w_y, w_z), turning with
the beam (``follower=True``).

Errors are ``ModelError(file, key, reason)`` with dotted key paths such as
``point_loads[0].signal.t1`` and the line number when known.
"""

from __future__ import annotations

import numpy as np


from ..beam.body_motion import BodyMotion
from ..beam.loads import DistributedLoad, LoadSet, PointLoad, Signal
from ..beam.model import Model
from .checker import LENGTH_RTOL, Checker, describe, read_yaml, unknown_value_reason

__all__ = ["load_loads", "loads_from_dict", "parse_signal"]

_FRAMES = {"body": False, "local": True}
_LOAD_COMMON = ("force", "moment", "frame", "signal")

#: keys per signal type: (required, optional)
_SIGNAL_KEYS = {
    "constant": ((), ()),
    "step": ((), ("t0",)),
    "ramp": (("t1",), ("t0",)),
    "sine": (("omega",), ("phase", "t0")),
    "table": (("t", "value"), ()),
}


def load_loads(path, model: Model) -> LoadSet:
    """Read and validate the load file at ``path`` against ``model``.

    Raises :class:`ModelError` naming the file, the dotted key and the
    reason (with line number) for any problem, including an unreadable
    file, an unknown station or member, or a bad signal.
    """
    data, lines = read_yaml(path)
    return _build_loads(data, model, Checker(str(path), lines))


def loads_from_dict(data, model: Model, source: str = "<dict>", lines: dict = None) -> LoadSet:
    """Validate loads given as plain Python data (the parsed YAML
    structure); ``source`` names it in error messages, ``lines`` (key path
    -> line, from read_yaml) adds the line numbers of its file."""
    return _build_loads(data, model, Checker(source, lines))


def parse_signal(data, path: str = "signal", source: str = "<dict>") -> Signal:
    """Validate one signal mapping ``{type: ..., ...}`` (see
    :class:`~strainbeam_ros.beam.loads.Signal`); ``None`` gives the constant
    signal.  Useful for the load player's command line."""
    return _parse_signal(data, path, Checker(source))


def _build_loads(data, model: Model, ck: Checker) -> LoadSet:
    if data is None:
        raise ck.error("", "the file is empty; expected a mapping with 'point_loads' and/or "
                           "'distributed_loads'")
    ck.mapping(data, "", (), ("description", "point_loads", "distributed_loads", "gusts",
                              "flaps", "body_motion", "thrust"),
               what="a mapping with 'point_loads', 'distributed_loads', 'body_motion', "
                    "'gusts' and/or 'flaps'")
    if "description" in data:
        ck.string(data["description"], "description")
    loads = LoadSet()
    raw_p = data.get("point_loads")
    if raw_p is not None:
        for i, raw in enumerate(ck.sequence(raw_p, "point_loads")):
            loads.point.append(_parse_point(raw, f"point_loads[{i}]", model, ck))
    raw_d = data.get("distributed_loads")
    if raw_d is not None:
        for i, raw in enumerate(ck.sequence(raw_d, "distributed_loads")):
            loads.distributed.append(_parse_distributed(raw, f"distributed_loads[{i}]",
                                                        model, ck))
    if data.get("gusts") is not None or data.get("flaps") is not None:
        _parse_air_inputs(data, loads, model, ck)
    if data.get("body_motion") is not None:
        loads.body_motion = _parse_body_motion(data["body_motion"], "body_motion", ck)
    if data.get("thrust") is not None:
        _parse_thrust(data["thrust"], loads, model, ck)
    return loads


def _parse_thrust(raw, loads, model: Model, ck: Checker):
    """``thrust: [{name, force [N], signal}]``: schedules of the model
    body's thrusters (free flight), added to the held thrust input."""
    from ..beam.loads import ThrustInput
    body = getattr(model, "body", None)
    names = [t.name for t in (body.thrusters if body is not None else ())]
    if getattr(model, "free_flight", None) is None:
        raise ck.error("thrust", f"the model {model.source} has no 'free_flight' block "
                                 f"(thrust schedules drive a free aircraft)")
    for i, r in enumerate(ck.sequence(raw, "thrust")):
        path = f"thrust[{i}]"
        ck.mapping(r, path, ("name", "force"), ("signal",), what="a thrust mapping")
        name = r["name"]
        if not isinstance(name, str) or name not in names:
            raise ck.error(path + ".name", unknown_value_reason(str(name), names, "thruster")
                           if names else f"the model {model.source} has no thrusters")
        loads.thrust.append(ThrustInput(name, ck.number(r["force"], path + ".force"),
                                        _parse_signal(r.get("signal"), path + ".signal", ck)))


#: longest turbulence record (samples) a load file may ask for: it is
#: generated whole, 8 bytes a sample
MAX_GUST_SAMPLES = 10_000_000

_GUST_KEYS = {
    "one_minus_cosine": (("length", "amplitude"), ("start", "direction", "reference")),
    "dryden": (("sigma", "length_scale", "seed", "duration"),
               ("dt", "start", "direction", "reference")),
    "von_karman": (("sigma", "length_scale", "seed", "duration"),
                   ("dt", "start", "direction", "reference")),
}


def _parse_air_inputs(data, loads, model: Model, ck: Checker):
    """``gusts`` and ``flaps`` of a load file (aero/gust.py); the model
    must have an ``aero`` block."""
    from ..aero.gust import FlapInput, OneMinusCosine, Turbulence
    key = "gusts" if data.get("gusts") is not None else "flaps"
    if getattr(model, "aero", None) is None:
        raise ck.error(key, f"the model {model.source} has no 'aero' block (gusts and flaps "
                            f"act through its air loads)")
    if data.get("gusts") is not None:
        for i, raw in enumerate(ck.sequence(data["gusts"], "gusts")):
            path = f"gusts[{i}]"
            if not isinstance(raw, dict) or "type" not in raw:
                raise ck.error(path + ".type", "missing required key 'type' (one of: "
                                               f"{', '.join(_GUST_KEYS)})")
            ty = ck.string(raw["type"], path + ".type", tuple(_GUST_KEYS))
            req, opt = _GUST_KEYS[ty]
            ck.mapping(raw, path, ("type",) + req, opt, what=f"a {ty} gust mapping")
            direction = (ck.vector(raw["direction"], path + ".direction", 3)
                         if raw.get("direction") is not None else np.array([0.0, 0.0, 1.0]))
            if not np.linalg.norm(direction) > 0:
                raise ck.error(path + ".direction", "must not be zero")
            ref = (ck.vector(raw["reference"], path + ".reference", 3)
                   if raw.get("reference") is not None else np.zeros(3))
            start = ck.number(raw.get("start", 0.0), path + ".start")
            if ty == "one_minus_cosine":
                loads.gusts.append(OneMinusCosine(
                    ck.number(raw["length"], path + ".length", 0.0, strict=True),
                    ck.number(raw["amplitude"], path + ".amplitude"), start, direction, ref))
            else:
                duration = ck.number(raw["duration"], path + ".duration", 0.0, strict=True)
                dt_g = ck.number(raw.get("dt", 0.01), path + ".dt", 0.0, strict=True)
                if duration / dt_g > MAX_GUST_SAMPLES:
                    raise ck.error(path + ".duration",
                                   f"duration / dt = {duration / dt_g:.3g} samples; at most "
                                   f"{MAX_GUST_SAMPLES:.0e} (the record is generated whole: "
                                   "shorten it or raise dt)")
                V = float(np.linalg.norm(model.aero.freestream))
                loads.gusts.append(Turbulence(
                    ty, ck.number(raw["sigma"], path + ".sigma", 0.0),
                    ck.number(raw["length_scale"], path + ".length_scale", 0.0, strict=True),
                    ck.integer(raw["seed"], path + ".seed", 0), V,
                    duration, dt_g,
                    start, direction, ref))
    if data.get("flaps") is not None:
        names = [f.name for s in model.aero.surfaces for f in s.flaps]
        for i, raw in enumerate(ck.sequence(data["flaps"], "flaps")):
            path = f"flaps[{i}]"
            ck.mapping(raw, path, ("name", "deflection"), ("signal",), what="a flap mapping")
            name = raw["name"]
            if not isinstance(name, str) or name not in names:
                raise ck.error(path + ".name", unknown_value_reason(str(name), names, "flap")
                               if names else f"the model {model.source} defines no flaps")
            loads.flaps.append(FlapInput(name, ck.number(raw["deflection"],
                                                         path + ".deflection"),
                                         _parse_signal(raw.get("signal"), path + ".signal", ck)))



_MOTION_KEYS = ("angular_velocity", "angular_acceleration", "linear_acceleration")


def _parse_body_motion(raw, path, ck: Checker) -> BodyMotion:
    """``body_motion``: constant 3-vectors, or a table ``t`` with one row
    of three per time (piecewise linear, held outside)."""
    ck.mapping(raw, path, (), ("t",) + _MOTION_KEYS,
               what="a body_motion mapping {angular_velocity, angular_acceleration, "
                    "linear_acceleration} (with 't' for a table)")
    if not any(raw.get(k) is not None for k in _MOTION_KEYS):
        raise ck.error(path, "give at least one of " + ", ".join(_MOTION_KEYS))
    if raw.get("t") is None:
        vals = {k: ck.vector(raw[k], f"{path}.{k}", 3) for k in _MOTION_KEYS
                if raw.get(k) is not None}
        return BodyMotion(vals.get("angular_velocity", np.zeros(3)),
                          vals.get("angular_acceleration"), vals.get("linear_acceleration"))
    tp = path + ".t"
    t = ck.sequence(raw["t"], tp, "a list of times", min_len=1)
    t = np.array([ck.number(x, f"{tp}[{i}]") for i, x in enumerate(t)])
    bad = np.nonzero(np.diff(t) <= 0.0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise ck.error(f"{tp}[{i}]", f"table times must increase strictly: t[{i}] = "
                                     f"{t[i]:g} s after t[{i - 1}] = {t[i - 1]:g} s")
    vals = {}
    for k in _MOTION_KEYS:
        if raw.get(k) is None:
            continue
        kp = f"{path}.{k}"
        rows = raw[k]
        if not isinstance(rows, list) or len(rows) != t.size:
            raise ck.error(kp, f"expected one row of three per time ({t.size} rows, like "
                               f"'t'), got {describe(rows)}")
        vals[k] = ck.matrix(rows, kp, t.size, 3)
    return BodyMotion(vals.get("angular_velocity", np.zeros((t.size, 3))),
                      vals.get("angular_acceleration"), vals.get("linear_acceleration"), t=t)


def _force_moment(raw, path, ck: Checker):
    if raw.get("force") is None and raw.get("moment") is None:
        raise ck.error(path + ".force", "missing 'force' or 'moment' (give at least one)")
    force = np.zeros(3)
    moment = np.zeros(3)
    if raw.get("force") is not None:
        force = ck.vector(raw["force"], path + ".force", 3)
    if raw.get("moment") is not None:
        moment = ck.vector(raw["moment"], path + ".moment", 3)
    follower = False
    if raw.get("frame") is not None:
        follower = _FRAMES[ck.string(raw["frame"], path + ".frame", tuple(_FRAMES))]
    signal = _parse_signal(raw.get("signal"), path + ".signal", ck)
    return force, moment, follower, signal


def _parse_point(raw, path, model: Model, ck: Checker) -> PointLoad:
    ck.mapping(raw, path, ("station",), _LOAD_COMMON, what="a point load mapping")
    station = raw["station"]
    if not isinstance(station, str):
        raise ck.error(path + ".station", f"expected a station name, got {describe(station)}")
    if station not in model.stations:
        if model.stations:
            reason = unknown_value_reason(station, list(model.stations), "station")
        else:
            reason = (f"unknown station '{station}' (the model {model.source} defines no "
                      f"stations)")
        raise ck.error(path + ".station", reason)
    force, moment, follower, signal = _force_moment(raw, path, ck)
    return PointLoad(node=model.stations[station].node, force=force, moment=moment,
                     follower=follower, signal=signal, name=station)


def _parse_distributed(raw, path, model: Model, ck: Checker) -> DistributedLoad:
    ck.mapping(raw, path, ("member",), _LOAD_COMMON + ("s_range",),
               what="a distributed load mapping")
    members = {m.name: m for m in model.members}
    name = ck.member_ref(raw["member"], path + ".member", members)
    force, moment, follower, signal = _force_moment(raw, path, ck)
    s_range = None
    if raw.get("s_range") is not None:
        sp = path + ".s_range"
        s0, s1 = ck.vector(raw["s_range"], sp, 2)
        mem = members[name]
        ends = np.concatenate([[0.0], np.cumsum(mem.element_lengths)])
        tol = LENGTH_RTOL * mem.length
        if not s1 > s0:
            raise ck.error(sp, f"s_range must increase (s0 < s1), got [{s0:g}, {s1:g}]")
        snapped = []
        for j, s in enumerate((s0, s1)):
            k = int(np.argmin(np.abs(ends - s)))
            if abs(ends[k] - s) > tol:
                lo = ends[ends <= s]
                hi = ends[ends >= s]
                near = [f"{x:.6g}" for x in ([lo[-1]] if lo.size else []) +
                        ([hi[0]] if hi.size else [])]
                raise ck.error(f"{sp}[{j}]",
                               f"s = {s:.6g} m is not an element boundary of member '{name}' "
                               f"(length {mem.length:.6g} m); nearest boundaries at s = "
                               f"{' and '.join(near)} m")
            snapped.append(float(ends[k]))
        s_range = (snapped[0], snapped[1])
    return DistributedLoad(member=name, force=force, moment=moment, follower=follower,
                           signal=signal, s_range=s_range)


def _parse_signal(raw, path, ck: Checker) -> Signal:
    if raw is None:
        return Signal()
    if isinstance(raw, str):          # shorthand: signal: constant
        raw = {"type": raw}
    if not isinstance(raw, dict):
        raise ck.error(path, f"expected a signal mapping {{type: ...}}, got {describe(raw)}")
    if "type" not in raw:
        raise ck.error(path + ".type", "missing required key 'type' (one of: "
                                       f"{', '.join(_SIGNAL_KEYS)})")
    ty = ck.string(raw["type"], path + ".type", tuple(_SIGNAL_KEYS))
    req, opt = _SIGNAL_KEYS[ty]
    ck.mapping(raw, path, ("type",) + req, opt, what=f"a {ty} signal mapping")
    num = lambda key, default=0.0: ck.number(raw.get(key, default), f"{path}.{key}")  # noqa: E731
    if ty == "constant":
        return Signal("constant")
    if ty == "step":
        return Signal("step", t0=num("t0"))
    if ty == "ramp":
        t0, t1 = num("t0"), num("t1")
        if not t1 > t0:
            raise ck.error(path + ".t1", f"a ramp needs t1 > t0, got t0 = {t0:g} s, "
                                         f"t1 = {t1:g} s")
        return Signal("ramp", t0=t0, t1=t1)
    if ty == "sine":
        return Signal("sine", omega=num("omega"), phase=num("phase"), t0=num("t0"))
    # table
    tp, vp = path + ".t", path + ".value"
    t = ck.sequence(raw["t"], tp, "a list of times", min_len=2)
    v = ck.sequence(raw["value"], vp, "a list of values", min_len=2)
    if len(t) != len(v):
        raise ck.error(vp, f"'t' and 'value' must have the same length, got {len(t)} and "
                           f"{len(v)}")
    t = np.array([ck.number(x, f"{tp}[{i}]") for i, x in enumerate(t)])
    v = np.array([ck.number(x, f"{vp}[{i}]") for i, x in enumerate(v)])
    bad = np.nonzero(np.diff(t) <= 0.0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise ck.error(f"{tp}[{i}]", f"table times must increase strictly: t[{i}] = "
                                     f"{t[i]:g} s after t[{i - 1}] = {t[i - 1]:g} s")
    return Signal("table", t=t, value=v)

