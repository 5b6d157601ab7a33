"""Model file (YAML) -> validated, indexed :class:`~strainbeam_ros.beam.model.Model`.

The format is documented key by key in ``docs/file-formats.md``.  Units are
SI (m, kg, N, s, rad); positions and root axes of root members are given in
the body frame B; a child member's root axes are relative to its parent's
local frame at the attachment node.

Every problem found is raised as ``ModelError(file, key, reason)`` where
``key`` is the dotted path of the offending entry, e.g.
``members[0].section.stiffness.EA``, and ``reason`` says what is wrong in
plain words, with the line number in the file when it is known.

What is checked here (parse level):

* YAML syntax (with line and column), duplicate keys in a mapping;
* missing and unknown keys at every level (with a "did you mean" hint);
* types, finiteness (no NaN/Inf anywhere), signs (mass, inertia, damping,
  lengths), stiffness symmetry (relative 1e-9) and positive definiteness,
  inertia symmetry and physical realizability (positive semi-definite
  second-moment matrix, i.e. the triangle inequality of the moments),
  orthonormal right-handed axes (1e-6);
* names (members, stations, gauges, IMUs, constraints): unique, and valid ROS
  topic name tokens ``[A-Za-z][A-Za-z0-9_]*`` without ``__``;
* member tree (unknown parent, parent listed after child) and every
  ``(member, s)`` reference landing on a node (via ``Model.node_at``);
Mass is optional: a stiffness-only model (no mass anywhere) is a valid
model for statics, and massless elements between lumped masses are the
ordinary stick model; the dynamic analyses refuse only a model with no
mass at all (``BeamSystem.require_mass``).

Not checked here (solver's job): whether the two nodes of a relative
constraint coincide in the undeformed configuration.

The YAML reader and the validation context live in
:mod:`strainbeam_ros.formats.checker`, shared with the load file.
"""

from __future__ import annotations

import numpy as np

from ..beam.model import (Constraint, Gauge, Imu, LumpedMass, Member, Model, NodeRef, Section,
                          Station)
from ..errors import ModelError
from .checker import LENGTH_RTOL, NAME_PATTERN, Checker, describe, read_yaml, unknown_value_reason

__all__ = ["load_model", "model_from_dict", "read_yaml", "NAME_PATTERN", "MAX_ELEMENTS"]

#: largest number of elements in a model: the tangent, mass and Jacobian
#: are dense (n_s = 4 n_e), 1000 elements already mean 4000 x 4000 matrices
MAX_ELEMENTS = 1000

#: Relative tolerance on stiffness / inertia symmetry.
SYMMETRY_RTOL = 1e-9
#: Tolerance on the orthonormality of axes.
AXES_TOL = 1e-6


# --------------------------------------------------------------------------
# model file
# --------------------------------------------------------------------------

_TOP_KEYS = ("members",)
_TOP_OPTIONAL = ("description", "gravity", "lumped_masses", "stations", "gauges", "constraints",
                 "aero", "imus", "body", "free_flight")
_MEMBER_KEYS = ("name",)
_MEMBER_OPTIONAL = ("root", "length", "elements", "element_lengths", "section", "sections",
                    "initial_strain")
_SECTION_KEYS = ()
_SECTION_OPTIONAL = ("mass_per_length", "inertia", "cg", "stiffness", "stiffness_matrix", "damping", "chord", "reference_axis")
_INERTIA_KEYS = ("xx", "yy", "zz")
_INERTIA_OPTIONAL = ("xy", "xz", "yz")
_STIFFNESS_KEYS = ("EA", "GJ", "EIy", "EIz")
_LUMPED_KEYS = ("member", "s", "mass")
_LUMPED_OPTIONAL = ("cg", "inertia")
_CONSTRAINT_TYPES = ("pin", "weld")


def load_model(path) -> Model:
    """Read, validate and index the model file at ``path``.

    Returns a :class:`Model` whose ``index()`` has been called (node
    numbers resolved).  Raises :class:`ModelError` (file, dotted key,
    reason with line number) for any problem, including an unreadable file.
    """
    data, lines = read_yaml(path)
    return _build_model(data, Checker(str(path), lines))


def model_from_dict(data, source: str = "<dict>", lines: dict = None) -> Model:
    """Validate and index a model given as plain Python data (the parsed
    YAML structure: dicts, lists, numbers, strings); ``source`` names it in
    error messages, ``lines`` (key path -> line, from read_yaml) adds the
    line numbers of the file it was read from."""
    return _build_model(data, Checker(source, lines))


def _build_model(data, ck: Checker) -> Model:
    if data is None:
        raise ck.error("", "the file is empty; expected a mapping with a 'members' list")
    ck.mapping(data, "", _TOP_KEYS, _TOP_OPTIONAL, what="a mapping with a 'members' list")
    if "description" in data:
        ck.string(data["description"], "description")
    gravity = np.zeros(3)
    if data.get("gravity") is not None:
        gravity = ck.vector(data["gravity"], "gravity", 3)
    # ---- rigid part and free flight (formats/flight_file.py) ----
    body = free = None
    if data.get("body") is not None or data.get("free_flight") is not None:
        from .flight_file import parse_body, parse_free_flight
        if data.get("body") is not None:
            body = parse_body(data["body"], "body", ck)
        if data.get("free_flight") is not None:
            free = parse_free_flight(data["free_flight"], "free_flight", ck)
            if data.get("gravity") is None:
                from ..beam.free_flight import world_gravity
                gravity = world_gravity(free.world)

    # ---- members ----
    raw_members = ck.sequence(data["members"], "members", "a list of members", min_len=1)
    names: dict = {}
    members: dict = {}
    all_names = {r.get("name") for r in raw_members
                 if isinstance(r, dict) and isinstance(r.get("name"), str)}
    section_keys = []          # how each member gave its sections (for error keys)
    for i, raw in enumerate(raw_members):
        mem = _parse_member(raw, f"members[{i}]", ck, names, members, all_names)
        section_keys.append("section" if raw.get("section") is not None else "sections")
        members[mem.name] = mem
    # ---- aerodynamics (formats/aero_file.py; stores surface chords in the sections) ----
    aero = None
    if data.get("aero") is not None:
        from .aero_file import parse_aero
        aero, members = parse_aero(data["aero"], "aero", ck, members, section_keys)
    member_list = list(members.values())

    # ---- lumped masses ----
    lumped = []
    raw_lumped = data.get("lumped_masses")
    if raw_lumped is not None:
        for i, raw in enumerate(ck.sequence(raw_lumped, "lumped_masses")):
            lumped.append(_parse_lumped(raw, f"lumped_masses[{i}]", ck, members))

    # ---- stations ----
    stations = {}
    raw_st = data.get("stations")
    if raw_st is not None:
        if not isinstance(raw_st, dict):
            raise ck.error("stations", f"expected a mapping of station name -> "
                                       f"{{member, s}}, got {describe(raw_st)}")
        seen: dict = {}
        for key, raw in raw_st.items():
            path = f"stations.{key}"
            name = ck.unique_name(key, path, seen, "station name")
            ck.mapping(raw, path, ("member", "s"))
            member = ck.member_ref(raw["member"], path + ".member", members)
            s = ck.number(raw["s"], path + ".s", 0.0)
            stations[name] = Station(name, member, s)

    # ---- gauges ----
    gauges = []
    raw_g = data.get("gauges")
    if raw_g is not None:
        seen = {}
        for i, raw in enumerate(ck.sequence(raw_g, "gauges")):
            path = f"gauges[{i}]"
            ck.mapping(raw, path, ("name", "member", "s"), ("y", "z"))
            name = ck.unique_name(raw["name"], path + ".name", seen, "gauge name")
            member = ck.member_ref(raw["member"], path + ".member", members)
            s = ck.number(raw["s"], path + ".s", 0.0)
            y = ck.number(raw.get("y", 0.0), path + ".y")
            z = ck.number(raw.get("z", 0.0), path + ".z")
            gauges.append(Gauge(name, member, s, y, z))

    # ---- virtual IMUs ----
    imus = []
    raw_u = data.get("imus")
    if raw_u is not None:
        seen = {}
        for i, raw in enumerate(ck.sequence(raw_u, "imus")):
            path = f"imus[{i}]"
            ck.mapping(raw, path, ("name", "member", "s"))
            name = ck.unique_name(raw["name"], path + ".name", seen, "IMU name")
            member = ck.member_ref(raw["member"], path + ".member", members)
            s = ck.number(raw["s"], path + ".s", 0.0)
            imus.append(Imu(name, member, s))

    # ---- constraints ----
    constraints = []
    raw_c = data.get("constraints")
    if raw_c is not None:
        seen = {}
        for i, raw in enumerate(ck.sequence(raw_c, "constraints")):
            path = f"constraints[{i}]"
            ck.mapping(raw, path, ("name", "type", "a"), ("b",))
            name = ck.unique_name(raw["name"], path + ".name", seen, "constraint name")
            ctype = ck.string(raw["type"], path + ".type", _CONSTRAINT_TYPES)
            a = _parse_noderef(raw["a"], path + ".a", ck, members)
            b = None
            if raw.get("b") is not None:
                b = _parse_noderef(raw["b"], path + ".b", ck, members)
            constraints.append(Constraint(name, ctype, a, b))

    model = Model(members=member_list, gravity=gravity, lumped_masses=lumped,
                  stations=stations, constraints=constraints, gauges=gauges,
                  source=ck.source, aero=aero, imus=imus, body=body, free_flight=free)
    try:
        model.index()
    except ModelError as exc:
        raise ck.relocate(exc) from None
    for i, c in enumerate(model.constraints):
        if c.b is not None and c.a.node == c.b.node:
            raise ck.error(f"constraints[{i}].b",
                           f"constraint '{c.name}' joins node {c.a.node} to itself")
    return model


def _parse_noderef(raw, path, ck: Checker, members) -> NodeRef:
    ck.mapping(raw, path, ("member", "s"), what="a mapping {member, s}")
    member = ck.member_ref(raw["member"], path + ".member", members)
    s = ck.number(raw["s"], path + ".s", 0.0)
    return NodeRef(member, s)


def _parse_member(raw, path, ck: Checker, names: dict, members: dict,
                  all_names=frozenset()) -> Member:
    """One entry of ``members``; ``members`` holds the members parsed so far
    (possible parents), ``all_names`` every name in the file."""
    ck.mapping(raw, path, _MEMBER_KEYS, _MEMBER_OPTIONAL, what="a member mapping")
    name = ck.unique_name(raw["name"], path + ".name", names, "member name")

    # ---- discretization ----
    has_n = raw.get("elements") is not None
    has_l = raw.get("element_lengths") is not None
    if has_n == has_l:
        raise ck.error(path + (".elements" if not has_n else ".element_lengths"),
                       "give exactly one of 'elements' (with 'length') or 'element_lengths'"
                       + (" (both given)" if has_n else ""))
    if has_n:
        n = ck.integer(raw["elements"], path + ".elements", 1)
        if n > MAX_ELEMENTS:
            raise ck.error(path + ".elements", f"{n} elements is more than this solver's "
                                               f"dense matrices are meant for (at most "
                                               f"{MAX_ELEMENTS} in a member)")
        if raw.get("length") is None:
            raise ck.error(path + ".length", "missing required key 'length' (needed with "
                                             "'elements')")
        length = ck.number(raw["length"], path + ".length", 0.0, strict=True)
        lengths = np.full(n, length / n)
    else:
        lp = path + ".element_lengths"
        seq = ck.sequence(raw["element_lengths"], lp, "a list of element lengths", 1)
        if len(seq) > MAX_ELEMENTS:
            raise ck.error(lp, f"{len(seq)} elements is more than this solver's dense "
                               f"matrices are meant for (at most {MAX_ELEMENTS} in a member)")
        lengths = np.array([ck.number(v, f"{lp}[{j}]", 0.0, strict=True)
                            for j, v in enumerate(seq)])
        if raw.get("length") is not None:
            length = ck.number(raw["length"], path + ".length", 0.0, strict=True)
            total = float(np.sum(lengths))
            if abs(total - length) > LENGTH_RTOL * length:
                raise ck.error(path + ".length",
                               f"length {length:.9g} m disagrees with the sum of "
                               f"element_lengths ({total:.9g} m)")
    n = len(lengths)

    # ---- sections ----
    has_s = raw.get("section") is not None
    has_ss = raw.get("sections") is not None
    if has_s == has_ss:
        raise ck.error(path + (".section" if not has_s else ".sections"),
                       "give exactly one of 'section' (all elements) or 'sections' (one per "
                       "element)" + (" (both given)" if has_s else ""))
    if has_s:
        sec = _parse_section(raw["section"], path + ".section", ck)
        sections = tuple([sec] * n)
    else:
        sp = path + ".sections"
        seq = ck.sequence(raw["sections"], sp, "a list of sections")
        if len(seq) != n:
            raise ck.error(sp, f"expected one section per element ({n}), got {len(seq)}")
        sections = tuple(_parse_section(v, f"{sp}[{j}]", ck) for j, v in enumerate(seq))

    # ---- initial strain ----
    eps0 = np.zeros((n, 4))
    if raw.get("initial_strain") is not None:
        ip = path + ".initial_strain"
        val = raw["initial_strain"]
        if isinstance(val, list) and len(val) == 4 and not any(isinstance(v, list) for v in val):
            eps0[:] = ck.vector(val, ip, 4)
        elif isinstance(val, list) and len(val) == n and all(isinstance(v, list) for v in val):
            eps0 = ck.matrix(val, ip, n, 4)
        else:
            raise ck.error(ip, f"expected 4 numbers [eps_x, k_x, k_y, k_z] (all elements) or "
                               f"{n} rows of 4 (one per element), got {describe(val)}")

    # ---- root ----
    rp = path + ".root"
    raw_root = raw.get("root")
    if raw_root is None:
        raw_root = {}
    ck.mapping(raw_root, rp, (), ("position", "axes", "parent", "s"), what="a root mapping")
    axes = np.eye(3)
    if raw_root.get("axes") is not None:
        axes = _parse_axes(raw_root["axes"], rp + ".axes", ck)
    parent = parent_s = None
    position = np.zeros(3)
    if raw_root.get("parent") is not None:
        parent = raw_root["parent"]
        if not isinstance(parent, str):
            raise ck.error(rp + ".parent", f"expected a member name, got {describe(parent)}")
        if parent not in members:
            if parent == name:
                reason = f"member '{name}' cannot be its own parent"
            elif parent in all_names:
                reason = (f"parent member '{parent}' must be listed before '{name}' "
                          f"(members are built root first)")
            else:
                reason = unknown_value_reason(parent, list(members), "member") \
                    if members else f"unknown member '{parent}' (no member listed before)"
            raise ck.error(rp + ".parent", reason)
        if raw_root.get("position") is not None:
            raise ck.error(rp + ".position", "a child member has no 'position': its root is "
                                             "the parent's node at 's'")
        if raw_root.get("s") is None:
            raise ck.error(rp + ".s", "missing required key 's' (arc length along the "
                                      "parent where this member starts)")
        parent_s = ck.number(raw_root["s"], rp + ".s", 0.0)
    else:
        if raw_root.get("s") is not None:
            raise ck.error(rp + ".s", "'s' needs 'parent' (a root member starts at "
                                      "'position')")
        if raw_root.get("position") is not None:
            position = ck.vector(raw_root["position"], rp + ".position", 3)

    return Member(name=name, root_position=position, root_axes=axes,
                  element_lengths=lengths, sections=sections, initial_strain=eps0,
                  parent=parent, parent_s=parent_s)


def _parse_axes(raw, path, ck: Checker) -> np.ndarray:
    """3x3 rows w_x, w_y, w_z: orthonormal and right-handed within 1e-6;
    returned re-orthonormalized to machine precision (nearest rotation)."""
    a = ck.matrix(raw, path, 3, 3)
    err = np.abs(a @ a.T - np.eye(3)).max()
    if err > AXES_TOL:
        norms = np.linalg.norm(a, axis=1)
        raise ck.error(path, f"axes rows (w_x, w_y, w_z) must be orthonormal within "
                             f"{AXES_TOL:g}: |A A^T - I| = {err:.3g} (row norms "
                             f"{', '.join(f'{x:.6g}' for x in norms)})")
    det = float(np.linalg.det(a))
    if det < 0:
        raise ck.error(path, "axes are left-handed (w_x x w_y = -w_z); flip one axis")
    u, _, vt = np.linalg.svd(a)
    return u @ vt


def _parse_section(raw, path, ck: Checker) -> Section:
    ck.mapping(raw, path, _SECTION_KEYS, _SECTION_OPTIONAL, what="a section mapping")
    # mass and inertia may be left out (0): a stiffness-only section for
    # statics, or a massless element of a lumped-mass stick model
    m = ck.number(raw.get("mass_per_length", 0.0), path + ".mass_per_length", 0.0)
    cg = (0.0, 0.0)
    if raw.get("cg") is not None:
        v = ck.vector(raw["cg"], path + ".cg", 2)
        cg = (float(v[0]), float(v[1]))

    ip = path + ".inertia"
    ri = ck.mapping(raw.get("inertia", dict.fromkeys(_INERTIA_KEYS, 0.0)), ip, _INERTIA_KEYS,
                    _INERTIA_OPTIONAL, what="a mapping {xx, yy, zz, xy, xz, yz}")
    val = {k: ck.number(ri[k], f"{ip}.{k}", 0.0) for k in _INERTIA_KEYS}
    val.update({k: ck.number(ri.get(k, 0.0), f"{ip}.{k}") for k in _INERTIA_OPTIONAL})
    inertia = np.array([[val["xx"], val["xy"], val["xz"]],
                        [val["xy"], val["yy"], val["yz"]],
                        [val["xz"], val["yz"], val["zz"]]])

    has_k = raw.get("stiffness") is not None
    has_km = raw.get("stiffness_matrix") is not None
    if has_k == has_km:
        raise ck.error(path + (".stiffness" if not has_k else ".stiffness_matrix"),
                       "give exactly one of 'stiffness' {EA, GJ, EIy, EIz} or "
                       "'stiffness_matrix' (4x4)" + (" (both given)" if has_k else ""))
    if has_k:
        kp = path + ".stiffness"
        rk = ck.mapping(raw["stiffness"], kp, _STIFFNESS_KEYS, what="a mapping "
                        "{EA, GJ, EIy, EIz}")
        k = np.diag([ck.number(rk[key], f"{kp}.{key}", 0.0, strict=True)
                     for key in _STIFFNESS_KEYS])
    else:
        kp = path + ".stiffness_matrix"
        k = ck.matrix(raw["stiffness_matrix"], kp, 4, 4)
        _check_symmetric(k, kp, ck, "stiffness_matrix")
        k = 0.5 * (k + k.T)
        eig = np.linalg.eigvalsh(k)
        if not eig[0] > 0.0 or eig[0] < 1e-13 * eig[-1]:
            raise ck.error(kp, f"stiffness_matrix must be positive definite: smallest "
                               f"eigenvalue {eig[0]:.6g} (largest {eig[-1]:.6g})")
    damping = ck.number(raw.get("damping", 0.0), path + ".damping", 0.0)
    chord = ref = None
    if raw.get("chord") is not None:
        chord = ck.number(raw["chord"], path + ".chord", 0.0, strict=True)
    if raw.get("reference_axis") is not None:
        ref = ck.number(raw["reference_axis"], path + ".reference_axis", 0.0, maximum=1.0)

    sec = Section(mass_per_length=m, cg=cg, inertia=inertia, stiffness=k, damping=damping,
                  chord=chord, reference_axis=ref)
    # physical realizability: the second moments (int y^2, int yz, int z^2, ...)
    # of Eq. 10 together with m, m r form a Gram matrix, positive semi-definite
    mcs = sec.mass_matrix()
    scale = max(np.abs(mcs).max(), 1e-300)
    eig = np.linalg.eigvalsh(mcs)
    if eig[0] < -1e-9 * scale:
        second = np.diag(mcs)[1:]
        raise ck.error(ip, "section inertia is not physically possible: the cross-section "
                           "mass matrix of paper Eq. 10 is not positive semi-definite "
                           f"(smallest eigenvalue {eig[0]:.3g}; second moments int x^2, y^2, "
                           f"z^2 = {second[0]:.3g}, {second[1]:.3g}, {second[2]:.3g}); check "
                           "xx <= yy + zz (and the other triangle inequalities), the products "
                           "and that m r_y^2 <= (zz + xx - yy)/2")
    return sec


def _check_symmetric(a, path, ck: Checker, what):
    """Symmetry within SYMMETRY_RTOL, entry by entry, relative to the
    natural scale of an off-diagonal term, sqrt(|a_ii a_jj|) (or the entry
    itself when larger)."""
    d = np.sqrt(np.abs(np.outer(np.diag(a), np.diag(a))))
    scale = np.maximum(np.maximum(np.abs(a), np.abs(a.T)), d)
    scale = np.where(scale > 0, scale, 1e-300)
    rel = np.abs(a - a.T) / scale
    if rel.max() > SYMMETRY_RTOL:
        i, j = np.unravel_index(np.argmax(rel), a.shape)
        raise ck.error(path, f"{what} must be symmetric (relative tolerance "
                             f"{SYMMETRY_RTOL:g}): entry [{i}][{j}] = {a[i, j]:.9g} but "
                             f"[{j}][{i}] = {a[j, i]:.9g}")


def _parse_lumped(raw, path, ck: Checker, members) -> LumpedMass:
    ck.mapping(raw, path, _LUMPED_KEYS, _LUMPED_OPTIONAL, what="a lumped mass mapping")
    member = ck.member_ref(raw["member"], path + ".member", members)
    s = ck.number(raw["s"], path + ".s", 0.0)
    mass = ck.number(raw["mass"], path + ".mass", 0.0)
    cg = np.zeros(3)
    if raw.get("cg") is not None:
        cg = ck.vector(raw["cg"], path + ".cg", 3)
    inertia = np.zeros((3, 3))
    if raw.get("inertia") is not None:
        ip = path + ".inertia"
        inertia = ck.matrix(raw["inertia"], ip, 3, 3)
        _check_symmetric(inertia, ip, ck, "inertia")
        inertia = 0.5 * (inertia + inertia.T)
        check_rigid_inertia(inertia, ip, ck)
    return LumpedMass(member, s, mass, cg, inertia)


def check_rigid_inertia(inertia, ip, ck):
    """Refuse a symmetric 3x3 inertia tensor [kg m^2] (key path ``ip``)
    that no rigid body has: a negative principal moment, or principal
    moments violating the triangle inequality I1 <= I2 + I3."""
    eig = np.linalg.eigvalsh(inertia)
    scale = max(abs(eig[-1]), 1e-300)
    if eig[0] < -1e-9 * scale:
        raise ck.error(ip, f"inertia must be positive semi-definite: smallest principal "
                           f"moment {eig[0]:.6g}")
    # principal moments of a real body satisfy I1 <= I2 + I3
    if eig[2] > eig[0] + eig[1] + 1e-9 * scale:
        raise ck.error(ip, f"inertia is not physically possible: principal moments "
                           f"{eig[0]:.6g}, {eig[1]:.6g}, {eig[2]:.6g} violate the "
                           f"triangle inequality (largest <= sum of the other two)")

