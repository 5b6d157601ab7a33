"""The model file's ``aero`` block -> :class:`~strainbeam_ros.aero.strips.AeroSpec`.

Called by :mod:`.model_file` after the members are parsed.  Keys (SI,
documented in docs/file-formats.md)::

    aero:
      air_density: 0.0889          # kg/m^3, > 0
      freestream: [-25.0, 0, 0]    # m/s, air velocity relative to the body, body frame
      surfaces:
        - member: wing
          chord: 1.0               # m (or per element: chords: [...]); stored in the
          reference_axis: 0.5      #   member's section fields (one place for the chord)
          lift_slope: 6.283        # 1/rad (default 2 pi)
          cl0: 0.0                 # default 0
          cm0: 0.0                 # about the quarter chord, default 0
          cd0: 0.0                 # default 0
          model: unsteady          # unsteady (Peters inflow) | quasi_steady
          inflow_states: 8         # Peters states per strip (unsteady), 1..10
          flaps: [{name: aileron, s_range: [12.0, 16.0], cl_delta: 1.0, cm_delta: -0.2,
                   sign: 1}]            # +1 | -1 (default +1)

A flap name may appear on several surfaces (once per surface): the one
input of that name moves them all, ``sign: -1`` deflecting a surface the
other way (ailerons on a left and a right wing).

The chord and reference axis are the members' section keys ``chord`` /
``reference_axis`` (read by the viewer too): a surface value is stored into
the sections of its member, and a section value that disagrees with it is an
error naming both keys.  A lifting member must have a chord, from either
place (the viewer's default chord does not count).
"""

from __future__ import annotations

import dataclasses
import math

from ..aero.strips import MODELS, AeroSpec, Flap, Surface

_AERO_KEYS = ("air_density", "freestream", "surfaces")
_SURF_KEYS = ("member",)
_SURF_OPTIONAL = ("chord", "chords", "reference_axis", "lift_slope", "cl0", "cm0", "cd0",
                  "model", "flaps", "inflow_states")
_FLAP_KEYS = ("name", "s_range", "cl_delta")
_FLAP_OPTIONAL = ("cm_delta", "sign")
#: relative tolerance of a section chord agreeing with the surface's
AGREE_RTOL = 1e-9
#: most Peters states accepted (docs/theory/aerodynamics.md Sec. 3: N > 10 gets worse)
MAX_INFLOW_STATES = 10


def parse_aero(raw, path, ck, members: dict, section_keys: list):
    """Validate the ``aero`` mapping; returns (AeroSpec, members) with the
    surface members' sections carrying the surface chord / reference axis.
    ``members``: name -> Member in file order; ``section_keys[i]``:
    'section' or 'sections' as written for member i."""
    ck.mapping(raw, path, _AERO_KEYS, what="a mapping {air_density, freestream, surfaces}")
    rho = ck.number(raw["air_density"], path + ".air_density", 0.0, strict=True)
    vinf = ck.vector(raw["freestream"], path + ".freestream", 3)
    if not any(vinf):
        raise ck.error(path + ".freestream", "the freestream must not be zero (its direction "
                                             "defines the flight direction)")
    surfs = ck.sequence(raw["surfaces"], path + ".surfaces", "a list of surfaces", min_len=1)
    names = list(members)
    out = []
    seen_members: dict = {}
    members = dict(members)
    for k, rs in enumerate(surfs):
        sp = f"{path}.surfaces[{k}]"
        ck.mapping(rs, sp, _SURF_KEYS, _SURF_OPTIONAL, what="a surface mapping")
        name = ck.member_ref(rs["member"], sp + ".member", members)
        if name in seen_members:
            raise ck.error(sp + ".member", f"member '{name}' is already a surface "
                                           f"({seen_members[name]})")
        seen_members[name] = sp
        mem = members[name]
        i = names.index(name)
        ne = mem.n_elements
        if "chord" in rs and "chords" in rs:
            raise ck.error(sp + ".chords", "give either 'chord' or 'chords', not both")
        chords = None
        if rs.get("chord") is not None:
            chords = [ck.number(rs["chord"], sp + ".chord", 0.0, strict=True)] * ne
            ckey = [sp + ".chord"] * ne
        elif rs.get("chords") is not None:
            lst = ck.sequence(rs["chords"], sp + ".chords", f"a list of {ne} chords (one "
                              f"per element of '{name}')")
            if len(lst) != ne:
                raise ck.error(sp + ".chords", f"expected {ne} chords (one per element of "
                                               f"'{name}'), got {len(lst)}")
            chords = [ck.number(c, f"{sp}.chords[{j}]", 0.0, strict=True)
                      for j, c in enumerate(lst)]
            ckey = [f"{sp}.chords[{j}]" for j in range(ne)]
        ref = None
        if rs.get("reference_axis") is not None:
            ref = ck.number(rs["reference_axis"], sp + ".reference_axis", 0.0, maximum=1.0)
        skey = section_keys[i]
        new_secs = []
        for j, sec in enumerate(mem.sections):
            where = (f"members[{i}].section" if skey == "section"
                     else f"members[{i}].sections[{j}]")
            c, r = sec.chord, sec.reference_axis
            if chords is not None:
                if c is not None and not math.isclose(c, chords[j], rel_tol=AGREE_RTOL):
                    raise ck.error(ckey[j], f"chord {chords[j]:g} m disagrees with "
                                            f"{where}.chord = {c:g} m (give it in one place)")
                c = chords[j]
            if ref is not None:
                if r is not None and not math.isclose(r, ref, rel_tol=AGREE_RTOL,
                                                      abs_tol=1e-12):
                    raise ck.error(sp + ".reference_axis",
                                   f"reference_axis {ref:g} disagrees with "
                                   f"{where}.reference_axis = {r:g} (give it in one place)")
                r = ref
            if c is None:
                raise ck.error(sp + ".chord", f"member '{name}' is a lifting surface but "
                                              f"{where} has no chord: give 'chord' or "
                                              f"'chords' here or the section's 'chord'")
            new_secs.append(dataclasses.replace(sec, chord=c, reference_axis=r))
        members[name] = dataclasses.replace(mem, sections=tuple(new_secs))
        cla = ck.number(rs.get("lift_slope", 2 * math.pi), sp + ".lift_slope", 0.0, strict=True)
        model = ck.string(rs.get("model", "unsteady"), sp + ".model", MODELS)
        nin = 8
        if rs.get("inflow_states") is not None:
            nin = ck.integer(rs["inflow_states"], sp + ".inflow_states", 1)
            if nin > MAX_INFLOW_STATES:
                raise ck.error(sp + ".inflow_states",
                               f"at most {MAX_INFLOW_STATES} (Peters' truncation gets less "
                               f"accurate beyond), got {nin}")
        flaps = []
        seen_flaps: dict = {}           # per surface: a name once on each surface
        if rs.get("flaps") is not None:
            for q, rf in enumerate(ck.sequence(rs["flaps"], sp + ".flaps")):
                fp = f"{sp}.flaps[{q}]"
                ck.mapping(rf, fp, _FLAP_KEYS, _FLAP_OPTIONAL, what="a flap mapping")
                fname = ck.unique_name(rf["name"], fp + ".name", seen_flaps, "flap name")
                sr = ck.vector(rf["s_range"], fp + ".s_range", 2, 0.0)
                if sr[1] <= sr[0]:
                    raise ck.error(fp + ".s_range", f"expected [s0, s1] with s0 < s1, got "
                                                    f"[{sr[0]:g}, {sr[1]:g}]")
                if sr[1] > mem.length * (1 + 1e-9):
                    raise ck.error(fp + ".s_range", f"s1 = {sr[1]:g} m is beyond the tip of "
                                                    f"'{name}' (length {mem.length:g} m)")
                sign = ck.number(rf.get("sign", 1), fp + ".sign")
                if sign not in (1.0, -1.0):
                    raise ck.error(fp + ".sign", f"expected +1 or -1, got {sign:g}")
                flaps.append(Flap(fname, (float(sr[0]), float(sr[1])),
                                  ck.number(rf["cl_delta"], fp + ".cl_delta"),
                                  ck.number(rf.get("cm_delta", 0.0), fp + ".cm_delta"),
                                  float(sign)))
        out.append(Surface(name, cla,
                           ck.number(rs.get("cl0", 0.0), sp + ".cl0"),
                           ck.number(rs.get("cm0", 0.0), sp + ".cm0"),
                           ck.number(rs.get("cd0", 0.0), sp + ".cd0", 0.0),
                           model, tuple(flaps), nin))
    unsteady = {s.inflow_states for s in out if s.model == "unsteady"}
    if len(unsteady) > 1:
        raise ck.error(path + ".surfaces", "all unsteady surfaces must use the same "
                                           "inflow_states")
    return AeroSpec(rho, tuple(float(v) for v in vinf), tuple(out)), members
