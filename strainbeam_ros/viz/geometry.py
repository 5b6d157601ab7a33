"""Geometry shared by the ROS outputs and the rerun mirror (no ROS, no rerun).

* Node orientations as quaternions: strainbeam_ros/beam/quaternion.py
  (the one module for them).
* Load arrows in the body frame: point forces at their node, follower
  components turned by the node's frame; distributed forces drawn at each
  element's mid node as the element's resultant q * ds (N), so point and
  distributed arrows share one scale.
"""

from __future__ import annotations

from typing import Optional

import numpy as np


def model_extent(model) -> float:
    """A length scale of the model for drawing: the sum of member lengths."""
    return float(max(sum(m.length for m in model.members), 1e-9))


def load_arrows(model, H, point_loads, distributed_loads):
    """Body-frame force arrows of the active loads.

    point_loads: iterable of (node, force(3), follower); distributed_loads:
    iterable of (member, force per length(3), follower).  Returns
    ``(origins (k, 3), vectors (k, 3) [N], kinds list of 'point'|'distributed')``.
    """
    origins, vectors, kinds = [], [], []
    for node, force, follower in point_loads:
        f = np.asarray(force, float)
        if follower:
            f = H[node, 1:4].T @ f
        origins.append(H[node, 0])
        vectors.append(f)
        kinds.append("point")
    for member, q, follower in distributed_loads:
        q = np.asarray(q, float)
        elems = model.member_elements(member)
        mids = model.elem_mid[elems]
        ds = model.ds[elems]
        if follower:
            v = np.einsum("nij,i->nj", H[mids, 1:4], q)
        else:
            v = np.broadcast_to(q, (len(mids), 3))
        v = v * ds[:, None]
        origins.extend(H[mids, 0])
        vectors.extend(v)
        kinds.extend(["distributed"] * len(mids))
    if not origins:
        return np.zeros((0, 3)), np.zeros((0, 3)), []
    return np.asarray(origins, float), np.asarray(vectors, float), kinds


def arrow_scale(vectors, extent, fraction=0.25) -> float:
    """Metres per newton so that the longest arrow is ``fraction`` of the
    model extent."""
    if len(vectors) == 0:
        return 0.0
    fmax = float(np.max(np.linalg.norm(vectors, axis=1)))
    if not np.isfinite(fmax) or fmax <= 0.0:
        return 0.0
    return fraction * extent / fmax


#: lift arrows: the largest strip force of the first frame with any is
#: drawn this fraction of the model's extent
LIFT_FRACTION = 0.1


def lift_scale(force_per_span, extent: float) -> Optional[float]:
    """The lift-arrow rule of the RViz markers and the rerun mirror: metres
    per N/m such that the largest component of ``force_per_span`` (n, 3)
    [N/m] is :data:`LIFT_FRACTION` of ``extent`` [m]; None when there is no
    positive largest component (no scale yet).  Callers fix the first
    scale they get for the whole run, so arrows compare over time."""
    f = np.asarray(force_per_span, float)
    peak = float(np.abs(f).max()) if f.size else 0.0
    return LIFT_FRACTION * extent / peak if peak > 0 else None


# ---------------------------------------------------------------- wing drawing
def model_name(model) -> str:
    """A short name for a model: its file name without folder and suffix
    (``config/hale_wing.yaml`` -> ``hale_wing``), else ``model``."""
    import os
    src = str(getattr(model, "source", "") or "")
    stem = os.path.splitext(os.path.basename(src.split(" ")[0]))[0]
    return stem if stem and not stem.startswith("<") else "model"


def undeformed_H(model) -> np.ndarray:
    """(n_nodes, 4, 3) positions and frames of the unloaded model (its
    initial strains ``eps0``), body frame [m]."""
    from ..beam.kinematics import Kinematics
    return Kinematics(model).evaluate(np.asarray(model.eps0, float).reshape(-1, 4), order=0).H


def nice_ceil(x: float, steps=(1.0, 2.0, 5.0)) -> float:
    """Smallest of ``steps`` (default 1, 2, 5) times a power of ten that is
    >= x (> 0)."""
    x = float(x)
    if not np.isfinite(x) or x <= 0.0:
        return 0.0
    e = 10.0 ** np.floor(np.log10(x))
    for m in tuple(steps) + (10.0,):
        if m * e >= x * (1 - 1e-12):
            return m * e
    return 10.0 * e  # pragma: no cover


def nice_floor(x: float) -> float:
    """Largest 1, 2 or 5 times a power of ten that is <= x (> 0)."""
    x = float(x)
    if not np.isfinite(x) or x <= 0.0:
        return 0.0
    e = 10.0 ** np.floor(np.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * e <= x * (1 + 1e-12):
            return m * e
    return e  # pragma: no cover


def model_weight(model) -> float:
    """Weight of the model [N]: its beam and lumped masses times |g|, or
    times 9.81 m/s^2 when the model has no gravity."""
    m = float(sum(sec.mass_per_length * ds for sec, ds in zip(model.sections, model.ds)))
    m += float(sum(lm.mass for lm in model.lumped_masses))
    g = float(np.linalg.norm(model.gravity)) or 9.81
    return m * g


def default_load_scale(model) -> float:
    """Metres of arrow per newton, fixed for a model: the model's length
    divided by its weight, rounded down to 1, 2 or 5 times a power of ten
    (so an arrow of the model's whole weight is at most as long as the
    model).  The default wing: 16 m / 118 N -> 0.1 m/N."""
    w = model_weight(model)
    if w <= 0.0:
        return nice_floor(0.25 * model_extent(model))   # massless: 1 N = L/4
    return nice_floor(model_extent(model) / w)


class WingSurface:
    """The wing as a ribbon: for every node a leading-edge and a
    trailing-edge vertex on the line through the node along its local w_y
    (the leading edge is toward +w_y), ``chord`` [m] apart, with the
    reference line ``reference_axis * chord`` behind the leading edge
    (:meth:`Model.chords`, :meth:`Model.reference_axes`; a node takes the
    values of the element it is numbered in, a member root those of the
    member's first element).  Vertex ``2 n`` is node n's leading edge,
    ``2 n + 1`` its trailing edge; two triangles per node interval of each
    member (members are not joined to each other: a child member starts at
    its own root node).  Built once per model; :meth:`vertices` and
    :meth:`node_values` are vectorized per call."""

    def __init__(self, model):
        self.model = model
        N, ne = model.n_nodes, model.n_elements
        chord = np.asarray(model.chords(), float)
        ref = np.asarray(model.reference_axes(), float)
        el = np.asarray(model.node_element, int)
        self.node_chord = chord[el]
        # offsets along w_y of the leading and trailing edges [m]
        self.le = ref[el] * self.node_chord
        self.te = -(1.0 - ref[el]) * self.node_chord
        tris = []
        for mem in model.members:
            nodes = np.asarray(model.member_nodes(mem.name), int)
            a, b = nodes[:-1], nodes[1:]
            # (LE_a, TE_a, LE_b) and (TE_a, TE_b, LE_b)
            tris.append(np.stack([2 * a, 2 * a + 1, 2 * b], axis=1))
            tris.append(np.stack([2 * a + 1, 2 * b + 1, 2 * b], axis=1))
        self.triangles = np.concatenate(tris).astype(np.uint32) if tris else np.zeros((0, 3),
                                                                                       np.uint32)
        # element value -> node value: the mean over the elements that share
        # the node (a smooth colour across element boundaries)
        A = np.zeros((N, ne))
        for nodes in (model.elem_start, model.elem_mid, model.elem_end):
            A[nodes, np.arange(ne)] += 1.0
        for i, mem in enumerate(model.members):   # roots: own member's first element
            A[model.node_first[i]] = 0.0
            A[model.node_first[i], model.elem_first[i]] = 1.0
        self.node_average = A / A.sum(axis=1, keepdims=True)
        self.n_vertices = 2 * N

    def vertices(self, H) -> np.ndarray:
        """``H`` (n_nodes, 4, 3) or (K, n_nodes, 4, 3) -> vertices (2 n_nodes, 3)
        or (K, 2 n_nodes, 3), body frame [m]."""
        H = np.asarray(H, float)
        pos, wy = H[..., 0, :], H[..., 2, :]
        v = np.stack([pos + self.le[:, None] * wy, pos + self.te[:, None] * wy], axis=-2)
        return v.reshape(H.shape[:-3] + (self.n_vertices, 3))

    def normals(self, H) -> np.ndarray:
        """Vertex normals: the node's w_z, twice (same shapes as :meth:`vertices`)."""
        H = np.asarray(H, float)
        wz = H[..., 3, :]
        return np.repeat(wz, 2, axis=-2)

    def node_values(self, values) -> np.ndarray:
        """(..., n_e) element values -> (..., 2 n_nodes) vertex values."""
        return np.repeat(np.asarray(values, float) @ self.node_average.T, 2, axis=-1)


#: diverging map (blue - white - red), anchors at -1, -0.5, 0, 0.5, 1
_DIVERGING = np.array([[33, 102, 172], [103, 169, 207], [247, 247, 247],
                       [239, 138, 98], [178, 24, 43]], float)
#: sequential map root -> tip (viridis anchors)
_SEQUENTIAL = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140],
                        [94, 201, 98], [253, 231, 37]], float)


def _colormap(table, u):
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    x = np.linspace(0.0, 1.0, len(table))
    out = np.empty(u.shape + (3,), np.uint8)
    for c in range(3):
        out[..., c] = np.round(np.interp(u, x, table[:, c]))
    return out


def diverging_colors(values, limit) -> np.ndarray:
    """RGB (uint8) of ``values`` on a blue-white-red scale from -limit to
    +limit (clipped)."""
    lim = float(limit) if limit and limit > 0 else 1.0
    return _colormap(_DIVERGING, 0.5 + 0.5 * np.asarray(values, float) / lim)


def gradient_colors(u) -> np.ndarray:
    """RGB (uint8) of fractions u in [0, 1] (root 0 -> tip 1), viridis-like."""
    return _colormap(_SEQUENTIAL, u)


def element_positions(model):
    """Per element: (member name, arc length s of its mid point from the
    member root [m], s / member length)."""
    out = []
    for mem in model.members:
        ds = np.asarray(mem.element_lengths, float)
        s = np.cumsum(ds) - 0.5 * ds
        out += [(mem.name, float(si), float(si / mem.length)) for si in s]
    return out


def camera(model, H0=None, elevation_deg=25.0):
    """A 3D view eye that looks along the chord at the span: returns
    ``(eye position, look target, up)`` in the body frame [m].  Up is
    against gravity (z without gravity).  The eye sits ahead of the leading
    edge (along the mean w_y of the undeformed model, taken level), raised
    by ``elevation_deg`` so the surface shows its width, the undeformed
    model's diagonal away (the span fills the view); it aims
    0.15 of the model length below the undeformed centre, between the wing
    (which sags under gravity) and the colour bar under it."""
    H0 = undeformed_H(model) if H0 is None else H0
    pos = H0[:, 0]
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    L = model_extent(model)
    g = np.asarray(model.gravity, float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
    centre = 0.5 * (lo + hi) - 0.15 * L * up
    wy = H0[:, 2].mean(axis=0)
    wy = wy - (wy @ up) * up
    if np.linalg.norm(wy) < 1e-6:       # chord vertical on average: look along x
        wy = np.array([1.0, 0.0, 0.0]) - up[0] * up
    wy /= np.linalg.norm(wy)
    size = float(max(np.linalg.norm(hi - lo), 0.25 * L, 1e-3))
    el = np.radians(elevation_deg)
    eye = centre + size * (np.cos(el) * wy + np.sin(el) * up)
    return eye, centre, up
