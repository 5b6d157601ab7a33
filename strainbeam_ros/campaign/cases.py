"""Case expansion and overrides.

A case is the cartesian product point of the matrix axes (or an entry of
``cases``) and the list of overrides it applies: ``(key path, value)``
with key paths ``model.<path>`` / ``loads.<path>`` into the model and load
documents, in the files' own dotted syntax (``members[0].section.
stiffness.EIy``, ``point_loads[0].force[2]``).  Every case is a pure
function of the campaign and its id: the documents are deep-copied and
the overrides applied in a fixed order (turbulence seeds, axes in file
order, discrete gust, the case's own ``set``), and a random turbulence's
seed comes from the case id (crc32), never from the worker or the clock.
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import re
import zlib
from dataclasses import dataclass, field

from ..errors import ModelError
from . import gusts as _gusts

__all__ = ["Case", "expand_cases", "apply_case", "build_case", "parse_path",
           "validate_cases", "case_seed"]

_SEG = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_]*)|\[(-?\d+)\]")


@dataclass
class Case:
    """id, index (order in the campaign), values {axis: value}, overrides
    [(key path, value, campaign key)]."""

    id: str
    index: int
    values: dict
    overrides: list = field(default_factory=list)


def parse_path(text):
    """'loads.point_loads[0].force[2]' -> ('loads', ['point_loads', 0,
    'force', 2]); ValueError with the reason when malformed."""
    if not isinstance(text, str):
        raise ValueError(f"a key path must be a string, got {text!r}")
    pos, segs = 0, []
    while pos < len(text):
        m = _SEG.match(text, pos)
        if not m or (pos == 0 and text.startswith(".")):
            raise ValueError(f"malformed key path '{text}' at character {pos + 1}")
        segs.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if len(segs) < 2 or segs[0] not in ("model", "loads"):
        raise ValueError(f"key path '{text}' must start with 'model.' or 'loads.' and name "
                         f"a key inside that file")
    return segs[0], segs[1:]


def _dotted(segs) -> str:
    out = ""
    for s in segs:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def _set(doc, segs, value, file):
    """Set doc[segs] = value; the parent must exist (a missing last key of
    a mapping is created and left to the format's own check)."""
    node = doc
    for i, s in enumerate(segs):
        last = i == len(segs) - 1
        where = _dotted(segs[:i]) or "the top level"
        if isinstance(s, int):
            if not isinstance(node, list):
                raise KeyError(f"{file} has no list at {where} (found "
                               f"{type(node).__name__}) for index [{s}]")
            if not -len(node) <= s < len(node):
                raise KeyError(f"{file}: {where} has {len(node)} entr"
                               f"{'y' if len(node) == 1 else 'ies'}, no [{s}]")
        else:
            if not isinstance(node, dict):
                raise KeyError(f"{file} has no mapping at {where} (found "
                               f"{type(node).__name__}) for key '{s}'")
            if s not in node and not last:
                close = difflib.get_close_matches(s, [k for k in node if isinstance(k, str)],
                                                  n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise KeyError(f"{file}: {where} has no key '{s}'{hint}")
        if last:
            node[s] = copy.deepcopy(value)
        else:
            node = node[s]


def case_seed(case_id: str, i: int) -> int:
    """Seed [0, 2^31) of the i-th turbulence gust of a case."""
    return zlib.crc32(f"{case_id}/gusts[{i}]".encode()) & 0x7FFFFFFF


def _fmt(v):
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)          # round-trips: the id names the exact value
    if isinstance(v, str) and re.fullmatch(r"[A-Za-z0-9_.+-]+", v):
        return v
    return None


def expand_cases(camp) -> list:
    """Every case of the campaign, in order: the matrix's cartesian
    product (first axis slowest), then the explicit ``cases``.  Matrix
    case ids are ``axis=value,...`` (a non-scalar value by its index,
    ``axis#i``).  Duplicate ids are an error."""
    ck = camp.checker()
    cases = []
    seen = {}
    if camp.axes:
        sizes = [len(a.values) for a in camp.axes]
        n = math.prod(sizes)
        if n > 1_000_000:
            raise ck.error("matrix", f"{n} cases; at most 1000000")
        for k in range(n):
            idx, r = [], k
            for s in reversed(sizes):
                idx.append(r % s)
                r //= s
            idx.reverse()
            vals, parts = {}, []
            for a, j in zip(camp.axes, idx):
                v = a.values[j]
                vals[a.name] = v
                f = _fmt(v)
                parts.append(f"{a.name}={f}" if f is not None else f"{a.name}#{j}")
            cid = ",".join(parts)
            if cid in seen:
                raise ck.error(camp.axes[0].key, f"duplicate case id '{cid}' (an axis lists "
                                                 f"the same value twice)")
            seen[cid] = "matrix"
            cases.append(Case(cid, len(cases), vals))
    for ec in camp.cases:
        if ec.id in seen:
            raise ck.error(ec.key + ".id", f"duplicate case id '{ec.id}' (already used by "
                                           f"{seen[ec.id]})")
        seen[ec.id] = ec.key
        cases.append(Case(ec.id, len(cases), dict(ec.values)))
    explicit = {ec.id: ec for ec in camp.cases}
    for c in cases:
        c.overrides = _overrides(camp, c, explicit.get(c.id))
    return cases


def _overrides(camp, case, ec):
    out = []
    for a in camp.axes:
        if a.name in case.values:
            for i, p in enumerate(a.paths):
                out.append((p, case.values[a.name],
                            f"{a.key}.paths[{i}]" if len(a.paths) > 1 else f"{a.key}.path"))
    if ec is not None:
        for p, v in ec.set.items():
            out.append((p, v, f"{ec.key}.set.{p}"))
    return out


def _param(camp, case, v, key):
    if isinstance(v, str):
        if v not in case.values:
            raise ModelError(camp.source, key, f"case '{case.id}' gives no value for axis "
                                               f"'{v}'")
        v = case.values[v]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(camp.source, key, f"axis value {v!r} of case '{case.id}' is not "
                                               f"a number")
    return float(v)


def apply_case(camp, case):
    """(model document, load document) of the case: deep copies of the
    campaign's with its overrides applied.  ModelError(campaign file, key,
    reason) for a key path that does not exist in the documents."""
    docs = {"model": copy.deepcopy(camp.model_doc),
            "loads": copy.deepcopy(camp.loads_doc) if camp.loads_doc is not None else None}
    files = {"model": camp.model_path, "loads": camp.loads_path}
    loads = docs["loads"]
    if camp.turbulence_seed == "per_case" and isinstance(loads, dict):
        for i, g in enumerate(loads.get("gusts") or []):
            if isinstance(g, dict) and g.get("type") in ("dryden", "von_karman"):
                g["seed"] = case_seed(case.id, i)

    def put(path, value, key):
        try:
            which, segs = parse_path(path)
        except ValueError as exc:
            raise ModelError(camp.source, key, str(exc)) from None
        if docs[which] is None:
            raise ModelError(camp.source, key, f"'{path}': the campaign names no "
                                               f"{'load' if which == 'loads' else which} file")
        try:
            _set(docs[which], segs, value, files[which])
        except KeyError as exc:
            raise ModelError(camp.source, key, f"'{path}' does not exist: {exc.args[0]}") \
                from None

    ovs = list(case.overrides)
    tail = [o for o in ovs if ".set." in o[2]]
    for p, v, key in ovs:
        if ".set." not in key:
            put(p, v, key)
    if camp.gust is not None:
        g = camp.gust
        H = _param(camp, case, g.H, "discrete_gust.H")
        alt = _param(camp, case, g.altitude, "discrete_gust.altitude")
        Fg = _param(camp, case, g.F_g, "discrete_gust.F_g")
        sign = _param(camp, case, g.sign, "discrete_gust.sign")
        rho = None
        if g.airspeed == "tas":
            try:
                rho = float(docs["model"]["aero"]["air_density"])
            except (KeyError, TypeError, ValueError):
                raise ModelError(camp.source, "discrete_gust.airspeed",
                                 f"'tas' needs the model's aero.air_density "
                                 f"({camp.model_path} has none)") from None
        try:
            which, segs = parse_path(g.path)
            base = docs["loads"]
            for s in segs:
                base = base[s]
        except (ValueError, KeyError, IndexError, TypeError):
            raise ModelError(camp.source, "discrete_gust.path",
                             f"'{g.path}' does not exist in {camp.loads_path}") from None
        try:
            entry = _gusts.discrete_gust_entry(H, alt, Fg, rho, sign, g.start, base)
        except ValueError as exc:
            raise ModelError(camp.source, "discrete_gust", f"case '{case.id}': {exc}") \
                from None
        put(g.path, entry, "discrete_gust.path")
    for p, v, key in tail:
        put(p, v, key)
    return docs["model"], docs["loads"]


def build_case(camp, case, docs=None):
    """(Model, LoadSet) of the case, built and validated by the model and
    load file readers: their errors name the file (with the case) and the
    key path, as for the files themselves."""
    from ..formats.load_file import loads_from_dict
    from ..formats.model_file import model_from_dict
    from ..beam.loads import LoadSet

    mdoc, ldoc = docs if docs is not None else apply_case(camp, case)
    tag = f" (case '{case.id}')"
    model = model_from_dict(mdoc, camp.model_path + tag, camp.model_lines)
    model.source = camp.model_path
    loads = (loads_from_dict(ldoc, model, camp.loads_path + tag, camp.loads_lines)
             if ldoc is not None else LoadSet())
    return model, loads


def validate_cases(camp, cases, keep_going=False):
    """Apply and build every case before anything runs.  A key path that
    does not exist, or that the file format does not know, is always an
    error (raised); a value the model or load file rejects is raised too
    unless ``keep_going``: then {case id: message} of the invalid cases is
    returned (recorded as failed)."""
    bad = {}
    cache = {}
    for c in cases:
        mdoc, ldoc = apply_case(camp, c)       # path errors: raised
        key = json.dumps([mdoc, ldoc], sort_keys=True, default=str)
        if key in cache and cache[key] is None:     # the same documents built already
            continue
        try:
            model, _ = build_case(camp, c, (mdoc, ldoc))
        except ModelError as exc:
            # an unknown key is a mistake of the campaign file (a path the
            # override spelt wrong), never a case's value: always an error
            if not keep_going or str(exc.reason).startswith("unknown key"):
                raise
            cache[key] = bad[c.id] = str(exc)
            continue
        cache[key] = None
        if camp.analysis["type"] == "trim":
            _check_trim(camp, model)
        if camp.analysis["type"] != "flutter":
            from .quantities import Probe
            try:                        # the kept stations and gauges exist: always an error
                Probe(model, camp.stations, camp.gauges, camp.source)
            except ModelError as exc:
                raise camp.checker().relocate(exc) from None
    return bad


def _check_trim(camp, model):
    """The trim's model needs aero and gravity, and the named controls and
    thrusters must exist: mistakes of the campaign file, raised before any
    case runs (ModelError naming the campaign's analysis key)."""
    ck = camp.checker()
    an = camp.analysis
    if model.aero is None:
        raise ck.error("analysis.type", f"trim needs a model with an 'aero' block "
                                        f"({camp.model_path} has none)")
    flaps = list(dict.fromkeys(f.name for s in model.aero.surfaces for f in s.flaps))
    body = getattr(model, "body", None)
    thr = [t.name for t in body.thrusters] if body is not None else []
    for k, have, what in (("controls", flaps, "flaps"), ("thrusters", thr, "thrusters")):
        for i, n in enumerate(an[k] or ()):
            if n not in have:
                raise ck.error(f"analysis.{k}[{i}]", f"unknown {k[:-1]} '{n}' (the model's "
                                                     f"{what}: {', '.join(have) or 'none'})")
