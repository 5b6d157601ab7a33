"""Campaign file (YAML) -> validated :class:`Campaign`.

The format is documented key by key in ``docs/campaigns.md``.  Errors are
``ModelError(campaign file, dotted key, reason)`` with the line number,
worded like the model and load files' (formats/checker.py).  The model and
load files the campaign names are read here as plain documents (the
overrides act on them before they are built into objects, cases.py).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from ..errors import ModelError
from ..formats.checker import Checker, describe, read_yaml

__all__ = ["Campaign", "Axis", "ExplicitCase", "DiscreteGust", "load_campaign",
           "campaign_from_dict", "ANALYSES"]

#: analysis type -> (required, optional) option keys
ANALYSES = {
    "static": ((), ("method",)),
    "transient": (("duration", "dt"), ("rho_inf", "start")),
    "flutter": (("speeds",), ("refine",)),
    "trim": (("speed",), ("climb_angle", "bank", "controls", "thrusters")),
}
_TOP_REQUIRED = ("model", "analysis")
_TOP_OPTIONAL = ("name", "description", "loads", "matrix", "cases", "discrete_gust",
                 "turbulence_seed", "outputs")
_OUTPUT_KEYS = ("stations", "gauges", "series", "series_every")
_GUST_KEYS = ("path", "H", "altitude", "F_g", "airspeed", "sign", "start")


@dataclass
class Axis:
    """A matrix axis: ``name`` (a results column), the key ``paths`` it
    sets (may be empty: a parameter read by discrete_gust), ``values``."""

    name: str
    paths: list
    values: list
    key: str                      # key path of the axis in the campaign file


@dataclass
class ExplicitCase:
    """An entry of ``cases``: id, axis values, raw overrides {path: value}."""

    id: str
    values: dict
    set: dict
    key: str


@dataclass
class DiscreteGust:
    """``discrete_gust``: a CS-25.341(a) 1-cosine gust (gusts.py) written
    into the load file's gust entry at ``path``.  H, altitude, F_g, sign:
    a number or the name of an axis."""

    path: str
    H: object
    altitude: object
    F_g: object = 1.0
    airspeed: str = "tas"
    sign: object = 1.0
    start: float = 0.0


@dataclass
class Campaign:
    """A validated campaign file.  ``model_doc`` / ``loads_doc``: the parsed
    model and load documents (plain data) and their line maps."""

    source: str
    model_path: str
    loads_path: str
    model_doc: object
    model_lines: dict
    loads_doc: object
    loads_lines: dict
    analysis: dict
    axes: list = field(default_factory=list)
    cases: list = field(default_factory=list)
    gust: DiscreteGust = None
    turbulence_seed: str = "per_case"
    stations: list = None         # None: every root and named station
    gauges: list = None           # None: every gauge
    series: bool = False
    series_every: int = 1
    name: str = ""
    lines: dict = field(default_factory=dict)

    def checker(self) -> Checker:
        return Checker(self.source, self.lines)


def load_campaign(path) -> Campaign:
    """Read and validate the campaign file at ``path`` (the model and load
    files it names are resolved relative to its folder)."""
    data, lines = read_yaml(path)
    return campaign_from_dict(data, str(path), lines, os.path.dirname(os.path.abspath(path)))


def _axis_ref(ck, value, path, axis_names, minimum=None, strict=False):
    """A number, or the name of a matrix axis."""
    if isinstance(value, str):
        if value not in axis_names:
            raise ck.error(path, f"'{value}' is not a matrix axis (axes: "
                                 f"{', '.join(axis_names) or 'none'})")
        return value
    return ck.number(value, path, minimum, strict)


def campaign_from_dict(data, source="<campaign>", lines=None, base_dir=".") -> Campaign:
    """Validate a campaign given as plain data; relative model and load
    paths are taken from ``base_dir``."""
    ck = Checker(source, lines)
    if data is None:
        raise ck.error("", "the file is empty; expected a mapping with 'model' and 'analysis'")
    ck.mapping(data, "", _TOP_REQUIRED, _TOP_OPTIONAL, what="a campaign mapping")
    name = ck.string(data["name"], "name") if data.get("name") is not None else ""

    def file_path(key):
        rel = ck.string(data[key], key)
        return rel if os.path.isabs(rel) else os.path.normpath(os.path.join(base_dir, rel))

    model_path = file_path("model")
    model_doc, model_lines = _read_doc(ck, "model", model_path)
    loads_path = loads_doc = None
    loads_lines = {}
    if data.get("loads") is not None:
        loads_path = file_path("loads")
        loads_doc, loads_lines = _read_doc(ck, "loads", loads_path)

    # ---- analysis ----
    raw = data["analysis"]
    if not isinstance(raw, dict) or "type" not in raw:
        raise ck.error("analysis.type", f"missing required key 'type' (one of: "
                                        f"{', '.join(ANALYSES)})")
    ty = ck.string(raw["type"], "analysis.type", tuple(ANALYSES))
    req, opt = ANALYSES[ty]
    ck.mapping(raw, "analysis", ("type",) + req, opt, what=f"a {ty} analysis mapping")
    analysis = {"type": ty}
    if ty == "trim":
        # SI like the library's trim (aero/trim.py): speed [m/s], angles [rad]
        analysis["speed"] = ck.number(raw["speed"], "analysis.speed", 0.0, True)
        analysis["climb_angle"] = ck.number(raw.get("climb_angle", 0.0), "analysis.climb_angle",
                                            -1.5, maximum=1.5)
        analysis["bank"] = ck.number(raw.get("bank", 0.0), "analysis.bank", -1.5, maximum=1.5)
        for k in ("controls", "thrusters"):
            if raw.get(k) is None:
                analysis[k] = [] if k == "controls" else None
                continue
            names = [ck.string(v, f"analysis.{k}[{i}]")
                     for i, v in enumerate(ck.sequence(raw[k], f"analysis.{k}",
                                                       "a list of names"))]
            for i, v in enumerate(names):
                if v in names[:i]:
                    raise ck.error(f"analysis.{k}[{i}]", f"'{v}' is listed twice")
            analysis[k] = names
    if ty == "static":
        analysis["method"] = ck.string(raw.get("method", "newton"), "analysis.method",
                                       ("newton", "fixed_point"))
    elif ty == "transient":
        analysis["duration"] = ck.number(raw["duration"], "analysis.duration", 0.0, True)
        analysis["dt"] = ck.number(raw["dt"], "analysis.dt", 0.0, True)
        if analysis["duration"] / analysis["dt"] > 10_000_000:
            raise ck.error("analysis.dt", "more than 1e7 steps per case")
        analysis["rho_inf"] = ck.number(raw.get("rho_inf", 0.9), "analysis.rho_inf", 0.0,
                                        maximum=1.0)
        analysis["start"] = ck.string(raw.get("start", "rest"), "analysis.start",
                                      ("rest", "static"))
    elif ty == "flutter":
        sp = raw["speeds"]
        if isinstance(sp, dict):
            ck.mapping(sp, "analysis.speeds", ("from", "to", "step"), ())
            v0 = ck.number(sp["from"], "analysis.speeds.from", 0.0, True)
            v1 = ck.number(sp["to"], "analysis.speeds.to", v0, True)
            dv = ck.number(sp["step"], "analysis.speeds.step", 0.0, True)
            n = int(round((v1 - v0) / dv)) + 1
            if n > 10_000:
                raise ck.error("analysis.speeds.step", f"{n} speeds; at most 10000")
            speeds = [v0 + i * dv for i in range(n)]
        else:
            ck.sequence(sp, "analysis.speeds", "a list of speeds or {from, to, step}", 2)
            speeds = [ck.number(v, f"analysis.speeds[{i}]", 0.0, True) for i, v in enumerate(sp)]
            if any(b <= a for a, b in zip(speeds, speeds[1:])):
                raise ck.error("analysis.speeds", "speeds must be ascending")
        analysis["speeds"] = speeds
        refine = raw.get("refine", True)
        if not isinstance(refine, bool):
            raise ck.error("analysis.refine", f"expected true or false, got {describe(refine)}")
        analysis["refine"] = refine

    camp = Campaign(source, model_path, loads_path, model_doc, model_lines, loads_doc,
                    loads_lines, analysis, name=name, lines=lines or {})

    # ---- matrix ----
    if data.get("matrix") is not None:
        m = data["matrix"]
        if not isinstance(m, dict):
            raise ck.error("matrix", f"expected a mapping of named axes, got {describe(m)}")
        if not m:
            raise ck.error("matrix", "the matrix is empty: give at least one axis")
        for axname, ax in m.items():
            key = f"matrix.{axname}"
            ck.name(axname, key, "axis name")
            ck.mapping(ax, key, ("values",), ("path", "paths"),
                       what="an axis mapping with 'values' and 'path'")
            if "path" in ax and "paths" in ax:
                raise ck.error(key + ".paths", "give 'path' or 'paths', not both")
            if "paths" in ax:
                paths = [ck.string(p, f"{key}.paths[{i}]")
                         for i, p in enumerate(ck.sequence(ax["paths"], key + ".paths"))]
            elif "path" in ax:
                paths = [ck.string(ax["path"], key + ".path")]
            else:
                paths = []
            values = ck.sequence(ax["values"], key + ".values", "a list of values", 1)
            camp.axes.append(Axis(axname, paths, list(values), key))
    axis_names = [a.name for a in camp.axes]

    # ---- explicit cases ----
    if data.get("cases") is not None:
        raw_cases = ck.sequence(data["cases"], "cases", "a list of cases", 1)
        for i, c in enumerate(raw_cases):
            key = f"cases[{i}]"
            ck.mapping(c, key, ("id",), ("values", "set"), what="a case mapping with 'id'")
            cid = c["id"]
            if isinstance(cid, bool) or not isinstance(cid, (str, int)):
                raise ck.error(key + ".id", f"expected a string, got {describe(cid)}")
            vals = c.get("values") or {}
            if not isinstance(vals, dict):
                raise ck.error(key + ".values", f"expected a mapping axis: value, got "
                                                f"{describe(vals)}")
            for a in vals:
                if a not in axis_names:
                    raise ck.error(f"{key}.values.{a}", f"'{a}' is not a matrix axis (axes: "
                                                        f"{', '.join(axis_names) or 'none'})")
            sets = c.get("set") or {}
            if not isinstance(sets, dict):
                raise ck.error(key + ".set", f"expected a mapping key-path: value, got "
                                             f"{describe(sets)}")
            camp.cases.append(ExplicitCase(str(cid), dict(vals), dict(sets), key))
    if not camp.axes and not camp.cases:
        raise ck.error("matrix", "the campaign has no cases: give a 'matrix' and/or 'cases'")

    # ---- discrete gust ----
    if data.get("discrete_gust") is not None:
        g = ck.mapping(data["discrete_gust"], "discrete_gust", ("path", "H", "altitude"),
                       ("F_g", "airspeed", "sign", "start"))
        gp = "discrete_gust"
        camp.gust = DiscreteGust(
            ck.string(g["path"], gp + ".path"),
            _axis_ref(ck, g["H"], gp + ".H", axis_names, 0.0, True),
            _axis_ref(ck, g["altitude"], gp + ".altitude", axis_names),
            _axis_ref(ck, g.get("F_g", 1.0), gp + ".F_g", axis_names, 0.0),
            ck.string(g.get("airspeed", "tas"), gp + ".airspeed", ("tas", "eas")),
            _axis_ref(ck, g.get("sign", 1.0), gp + ".sign", axis_names),
            ck.number(g.get("start", 0.0), gp + ".start"))
        if not camp.gust.path.startswith("loads."):
            raise ck.error(gp + ".path", "must be a key path into the load file "
                                         "('loads.gusts[0]')")
        if loads_doc is None:
            raise ck.error(gp, "needs a load file ('loads') with a gust entry to fill")
    if data.get("turbulence_seed") is not None:
        camp.turbulence_seed = ck.string(data["turbulence_seed"], "turbulence_seed",
                                         ("per_case", "file"))

    # ---- outputs ----
    if data.get("outputs") is not None:
        o = ck.mapping(data["outputs"], "outputs", (), _OUTPUT_KEYS)
        if o.get("stations") is not None:
            camp.stations = [ck.string(s, f"outputs.stations[{i}]") for i, s in
                             enumerate(ck.sequence(o["stations"], "outputs.stations",
                                                   min_len=1))]
        if o.get("gauges") is not None:
            camp.gauges = [ck.string(s, f"outputs.gauges[{i}]") for i, s in
                           enumerate(ck.sequence(o["gauges"], "outputs.gauges"))]
        if o.get("series") is not None:
            if not isinstance(o["series"], bool):
                raise ck.error("outputs.series", f"expected true or false, got "
                                                 f"{describe(o['series'])}")
            camp.series = o["series"]
        if o.get("series_every") is not None:
            camp.series_every = ck.integer(o["series_every"], "outputs.series_every", 1)
    return camp


def _read_doc(ck, key, path):
    try:
        return read_yaml(path)
    except ModelError as exc:
        if exc.key == "<file>":
            raise ck.error(key, f"cannot read {path}: {exc.reason}") from None
        raise
