"""Model description: members, sections, lumped masses, stations, constraints.

Plain data, validated on construction by :mod:`strainbeam_ros.formats.model_file`
(YAML parsing) and indexed here into the node/element numbering the solver
uses.  Units are SI throughout (m, kg, N, s, rad).

Frames
------
* Body frame B: the frame every position, axis and dead load is given in.
  In ROS it is the node's ``frame_id`` (REP-103: x forward, y left, z up).
* Local frame w at every node: rows ``w_x`` (along the beam), ``w_y``,
  ``w_z`` of a 3x3 matrix, resolved in B.

Numbering
---------
Elements are numbered member by member in file order, root to tip; the
strain vector stacks ``[eps_x, k_x, k_y, k_z]`` per element (index
``4*e + j``).  Each member owns ``2*n_e + 1`` nodes (three per element,
shared end nodes), numbered the same way.  A child member's root node sits
at its parent's node with a rotated frame; it is a node of its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class Section:
    """Cross-section properties of one element (paper Eqs. 10-12).

    mass_per_length m [kg/m]; cg (r_y, r_z) [m] centre of mass in the local
    frame; inertia: 3x3 symmetric tensor of mass moments of inertia per unit
    length about the reference axis [kg m] with the paper's convention
    (I_xx torsional, I_yy flat, I_zz edge; off-diagonals I_xy, I_xz, I_yz
    as in Eq. 10); stiffness: 4x4 symmetric positive definite matrix k in
    the order (extension, twist, k_y bending, k_z bending) [N, N m, N m^2];
    damping: stiffness-proportional coefficient alpha [s] (c = alpha k).

    Wing geometry of the section (the one place both the aerodynamic
    strips and the viewer's wing surface read it): chord [m] and
    reference_axis, the position of the beam reference line as a fraction
    of the chord behind the leading edge (0 leading edge, 1 trailing edge);
    the chord lies along the local -w_y direction from the leading edge
    (w_y points toward the leading edge).  None: not given in the file
    (see :meth:`Model.chords` for the defaults).
    """

    mass_per_length: float
    cg: tuple
    inertia: np.ndarray
    stiffness: np.ndarray
    damping: float = 0.0
    chord: Optional[float] = None
    reference_axis: Optional[float] = None

    def mass_matrix(self) -> np.ndarray:
        """Cross-sectional inertia matrix M^cs (paper Eq. 10) as 4x4.

        Acts on H = [p; w_x; w_y; w_z] (each entry stands for a 3x3 diagonal
        block in the paper).  r_x = 0: the reference line carries no axial
        mass offset.
        """
        m = self.mass_per_length
        ry, rz = self.cg
        inertia = np.asarray(self.inertia, float)
        ixx, iyy, izz = inertia[0, 0], inertia[1, 1], inertia[2, 2]
        ixy, ixz, iyz = inertia[0, 1], inertia[0, 2], inertia[1, 2]
        return np.array([
            [m, 0.0, m * ry, m * rz],
            [0.0, 0.5 * (iyy + izz - ixx), ixy, ixz],
            [m * ry, ixy, 0.5 * (izz + ixx - iyy), iyz],
            [m * rz, ixz, iyz, 0.5 * (ixx + iyy - izz)],
        ])

    def gravity_matrix(self) -> np.ndarray:
        """N(s) of Eq. 18 as a 4-vector [m, m r_x, m r_y, m r_z]."""
        m = self.mass_per_length
        return np.array([m, 0.0, m * self.cg[0], m * self.cg[1]])


@dataclass(frozen=True)
class Member:
    """One beam member: a chain of elements from its root.

    root_position: (3,) body-frame position of a root member's root [m]
    (ignored for a child, whose root is its parent's node).  root_axes:
    3x3, rows w_x, w_y, w_z; in the body frame for a root member, relative
    to the parent's local frame at the attachment node for a child (the
    paper's D_nm kink).  parent/parent_s: name and arc length [m] of the
    attachment node.  element_lengths [m], sections (one per element),
    initial_strain (n_e, 4): stress-free strain eps0 (pre-twist k_x,
    initial curvature k_y/k_z: curved beams).
    """

    name: str
    root_position: np.ndarray
    root_axes: np.ndarray
    element_lengths: np.ndarray
    sections: tuple
    initial_strain: np.ndarray
    parent: Optional[str] = None
    parent_s: Optional[float] = None

    @property
    def n_elements(self) -> int:
        return len(self.element_lengths)

    @property
    def length(self) -> float:
        return float(np.sum(self.element_lengths))

    def node_arc_lengths(self) -> np.ndarray:
        """Arc length s [m] from the member root of each of its nodes."""
        ds = np.asarray(self.element_lengths, float)
        ends = np.concatenate([[0.0], np.cumsum(ds)])
        s = np.empty(2 * len(ds) + 1)
        s[0::2] = ends
        s[1::2] = ends[:-1] + 0.5 * ds
        return s


@dataclass(frozen=True)
class LumpedMass:
    """Point mass at a node: mass [kg], cg (3,) in the node's local frame
    [m], inertia 3x3 about its own centre of mass, local frame [kg m^2]."""

    member: str
    s: float
    mass: float
    cg: np.ndarray
    inertia: np.ndarray
    node: int = -1


@dataclass(frozen=True)
class Station:
    """A named node for loads and outputs."""

    name: str
    member: str
    s: float
    node: int = -1


@dataclass(frozen=True)
class NodeRef:
    member: str
    s: float
    node: int = -1


@dataclass(frozen=True)
class Constraint:
    """Displacement constraint (paper Sec. 2.7): ``type`` 'pin' (position
    only) or 'weld' (position and orientation).  ``b`` None fixes node
    ``a`` to the body frame (absolute), otherwise a and b stay together
    (relative)."""

    name: str
    type: str
    a: NodeRef
    b: Optional[NodeRef] = None


@dataclass(frozen=True)
class Gauge:
    """Virtual strain gauge on the surface point (y, z) [m] of the section
    at a node; reads eps_x - y k_z + z k_y of the element it belongs to."""

    name: str
    member: str
    s: float
    y: float = 0.0
    z: float = 0.0
    node: int = -1


@dataclass(frozen=True)
class Imu:
    """A virtual strapped-down IMU glued at a node: reads the specific
    force and angular velocity of that node, in its local frame."""

    name: str
    member: str
    s: float
    node: int = -1


@dataclass
class Model:
    """A validated beam model plus its node/element topology.

    Build it with :func:`strainbeam_ros.formats.model_file.load_model` (from YAML)
    or directly, then call :meth:`index` (done by the loader) to resolve
    node numbers.
    """

    members: list
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lumped_masses: list = field(default_factory=list)
    stations: dict = field(default_factory=dict)
    constraints: list = field(default_factory=list)
    gauges: list = field(default_factory=list)
    source: str = "<model>"
    #: aerodynamic description (:class:`~strainbeam_ros.aero.strips.AeroSpec`) or None
    aero: Optional[object] = None
    imus: list = field(default_factory=list)
    #: the rigid part (:class:`~strainbeam_ros.beam.free_flight.RigidPart`) or None
    body: Optional[object] = None
    #: free flight (:class:`~strainbeam_ros.beam.free_flight.FreeFlightSpec`) or None:
    #: B prescribed; with it ``gravity`` is a WORLD-frame vector
    #: (docs/theory/free-flight.md Sec. 3)
    free_flight: Optional[object] = None

    # ---- topology, filled by index() ----
    def index(self) -> "Model":
        """Number nodes and elements; resolve every (member, s) reference.

        Raises ModelError (via node_at) for references off the nodes.
        """
        from ..errors import ModelError

        self.member_index = {m.name: i for i, m in enumerate(self.members)}
        n_el = sum(m.n_elements for m in self.members)
        self.n_elements = n_el
        self.elem_first = []      # first element of each member
        self.node_first = []      # first node of each member
        e0 = n0 = 0
        for m in self.members:
            self.elem_first.append(e0)
            self.node_first.append(n0)
            e0 += m.n_elements
            n0 += 2 * m.n_elements + 1
        self.n_nodes = n0
        self.ds = np.concatenate([np.asarray(m.element_lengths, float) for m in self.members])
        self.elem_member = np.concatenate(
            [np.full(m.n_elements, i) for i, m in enumerate(self.members)]).astype(int)
        # node -> element start node / mid / end, and the parent tree
        self.elem_start = np.empty(n_el, int)
        self.elem_mid = np.empty(n_el, int)
        self.elem_end = np.empty(n_el, int)
        self.member_root_node = np.array(self.node_first, int)
        self.member_attach_node = np.full(len(self.members), -1, int)
        for i, m in enumerate(self.members):
            e = np.arange(m.n_elements) + self.elem_first[i]
            local = np.arange(m.n_elements)
            self.elem_start[e] = self.node_first[i] + 2 * local
            self.elem_mid[e] = self.node_first[i] + 2 * local + 1
            self.elem_end[e] = self.node_first[i] + 2 * local + 2
            if m.parent is not None:
                if m.parent not in self.member_index:
                    raise ModelError(self.source, f"members[{i}].root.parent",
                                     f"unknown member '{m.parent}'")
                if self.member_index[m.parent] >= i:
                    raise ModelError(self.source, f"members[{i}].root.parent",
                                     f"parent member '{m.parent}' must be listed before '{m.name}'")
                self.member_attach_node[i] = self.node_at(
                    m.parent, m.parent_s, f"members[{i}].root")
        # node arc lengths, owning member
        self.node_member = np.concatenate(
            [np.full(2 * m.n_elements + 1, i) for i, m in enumerate(self.members)]).astype(int)
        self.node_s = np.concatenate([m.node_arc_lengths() for m in self.members])
        # element containing each node for strain lookups (root node -> first element)
        self.node_element = np.empty(n0, int)
        for e in range(n_el):
            self.node_element[[self.elem_start[e], self.elem_mid[e], self.elem_end[e]]] = e
        for i, m in enumerate(self.members):
            self.node_element[self.node_first[i]] = self.elem_first[i]
        self.eps0 = np.concatenate([np.asarray(m.initial_strain, float).reshape(-1, 4)
                                    for m in self.members])
        self.sections = [sec for m in self.members for sec in m.sections]
        # resolve references
        for k, st in list(self.stations.items()):
            self.stations[k] = Station(st.name, st.member, st.s,
                                       self.node_at(st.member, st.s, f"stations.{k}"))
        self.lumped_masses = [
            LumpedMass(lm.member, lm.s, lm.mass, np.asarray(lm.cg, float),
                       np.asarray(lm.inertia, float),
                       self.node_at(lm.member, lm.s, f"lumped_masses[{i}]"))
            for i, lm in enumerate(self.lumped_masses)]
        self.gauges = [
            Gauge(g.name, g.member, g.s, g.y, g.z, self.node_at(g.member, g.s, f"gauges[{i}]"))
            for i, g in enumerate(self.gauges)]
        self.imus = [Imu(u.name, u.member, u.s, self.node_at(u.member, u.s, f"imus[{i}]"))
                     for i, u in enumerate(self.imus)]
        cons = []
        for i, c in enumerate(self.constraints):
            a = NodeRef(c.a.member, c.a.s, self.node_at(c.a.member, c.a.s, f"constraints[{i}].a"))
            b = None
            if c.b is not None:
                b = NodeRef(c.b.member, c.b.s, self.node_at(c.b.member, c.b.s,
                                                             f"constraints[{i}].b"))
            cons.append(Constraint(c.name, c.type, a, b))
        self.constraints = cons
        return self

    def node_at(self, member: str, s: float, key: str = "s") -> int:
        """Global node number of the node at arc length ``s`` [m] of
        ``member``; ModelError naming the nearest nodes when off the nodes
        by more than 1e-6 of the member length."""
        from ..errors import ModelError

        if member not in self.member_index:
            raise ModelError(self.source, key + ".member",
                             f"unknown member '{member}' (members: "
                             f"{', '.join(self.member_index)})")
        i = self.member_index[member]
        mem = self.members[i]
        s_nodes = mem.node_arc_lengths()
        try:
            s = float(s)
        except (TypeError, ValueError):
            raise ModelError(self.source, key + ".s", f"expected a number, got {s!r}")
        k = int(np.argmin(np.abs(s_nodes - s)))
        if abs(s_nodes[k] - s) > 1e-6 * mem.length:
            lo = s_nodes[s_nodes <= s]
            hi = s_nodes[s_nodes >= s]
            near = []
            if lo.size:
                near.append(f"{lo[-1]:.6g}")
            if hi.size:
                near.append(f"{hi[0]:.6g}")
            raise ModelError(self.source, key + ".s",
                             f"s = {s:.6g} m is not on a node of member '{member}' "
                             f"(length {mem.length:.6g} m); nearest nodes at s = "
                             f"{' and '.join(near)} m")
        return self.node_first[i] + k

    def member_nodes(self, member: str) -> np.ndarray:
        """Global node numbers of a member, root to tip."""
        i = self.member_index[member]
        return self.node_first[i] + np.arange(2 * self.members[i].n_elements + 1)

    def member_elements(self, member: str) -> np.ndarray:
        i = self.member_index[member]
        return self.elem_first[i] + np.arange(self.members[i].n_elements)

    @property
    def n_strains(self) -> int:
        return 4 * self.n_elements

    #: default chord as a fraction of the member length, when the file gives none
    DEFAULT_CHORD_FRACTION = 0.0625
    #: default reference axis (fraction of chord behind the leading edge)
    DEFAULT_REFERENCE_AXIS = 0.5

    def chords(self) -> np.ndarray:
        """(n_e,) chord of every element [m], global element order: the
        section's ``chord``, else 1/16 of its member's length (a slender
        wing's proportions; only the viewer uses a default, an aerodynamic
        surface needs a chord given)."""
        out = []
        for mem in self.members:
            d = self.DEFAULT_CHORD_FRACTION * mem.length
            out += [sec.chord if sec.chord is not None else d for sec in mem.sections]
        return np.asarray(out, float)

    def reference_axes(self) -> np.ndarray:
        """(n_e,) position of the beam reference line in each element's chord,
        as a fraction of the chord behind the leading edge (default 0.5)."""
        return np.asarray([sec.reference_axis if sec.reference_axis is not None
                           else self.DEFAULT_REFERENCE_AXIS
                           for mem in self.members for sec in mem.sections], float)
