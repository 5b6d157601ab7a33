"""Virtual sensors: what strain gauges and pose trackers on the wing read.

The strain-based formulation solves directly for the quantities a strain
gauge measures.  A gauge bonded along the span at the surface point (y, z)
of the cross section (local frame, m) reads the axial surface strain
(formulation.md Sec. 2)

    eps_axial = eps_x - y k_z + z k_y                     [-]

of the element it sits on.  A gauge at a node shared by two elements reads
the mean of both (the strain is constant per element).
"""

from __future__ import annotations

import numpy as np


def gauge_matrix(model, gauges=None) -> np.ndarray:
    """Linear map G (n_gauges, n_strains) with readings = G @ eps.ravel().

    gauges: list of Gauge (default: the model's)."""
    gauges = model.gauges if gauges is None else gauges
    Gm = np.zeros((len(gauges), model.n_strains))
    for i, g in enumerate(gauges):
        els = _elements_at_node(model, g.node)
        for e in els:
            Gm[i, 4 * e:4 * e + 4] += np.array([1.0, 0.0, g.z, -g.y]) / len(els)
    return Gm


def _elements_at_node(model, node):
    """Elements of the node's own member that contain it (1 or 2)."""
    els = [e for e in range(model.n_elements)
           if node in (model.elem_start[e], model.elem_mid[e], model.elem_end[e])]
    return els or [int(model.node_element[node])]


def gauge_strains(model, eps, gauges=None) -> np.ndarray:
    """Surface strains [-] read by the gauges for strains eps (n_e, 4)."""
    return gauge_matrix(model, gauges) @ np.ravel(eps)


def surface_strain(eps, y, z) -> np.ndarray:
    """eps_x - y k_z + z k_y for strains (..., 4) at section point (y, z) [m]."""
    eps = np.asarray(eps, float)
    return eps[..., 0] - y * eps[..., 3] + z * eps[..., 2]


def node_positions(H) -> np.ndarray:
    """(N, 3) body-frame node positions [m] from node matrices (N, 4, 3)."""
    return np.asarray(H)[:, 0, :]


def node_rotations(H) -> np.ndarray:
    """(N, 3, 3) rotation matrices whose columns are w_x, w_y, w_z in the
    body frame (local -> body), e.g. for ROS pose quaternions."""
    return np.swapaxes(np.asarray(H)[:, 1:, :], 1, 2)


def rotation_to_quaternion(Rm) -> np.ndarray:
    """(..., 3, 3) proper rotations -> (..., 4) unit quaternions (x, y, z, w),
    vectorized (Shepperd's method, branch per largest component)."""
    Rm = np.asarray(Rm, float)
    shp = Rm.shape[:-2]
    R = Rm.reshape(-1, 3, 3)
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    cand = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    k = cand.argmax(axis=1)
    q = np.empty((R.shape[0], 4))
    # w largest
    s = np.sqrt(np.maximum(1.0 + tr, 1e-300)) * 2
    w_ = np.stack([(R[:, 2, 1] - R[:, 1, 2]) / s, (R[:, 0, 2] - R[:, 2, 0]) / s,
                   (R[:, 1, 0] - R[:, 0, 1]) / s, 0.25 * s], axis=1)
    sx = np.sqrt(np.maximum(1.0 + R[:, 0, 0] - R[:, 1, 1] - R[:, 2, 2], 1e-300)) * 2
    x_ = np.stack([0.25 * sx, (R[:, 0, 1] + R[:, 1, 0]) / sx, (R[:, 0, 2] + R[:, 2, 0]) / sx,
                   (R[:, 2, 1] - R[:, 1, 2]) / sx], axis=1)
    sy = np.sqrt(np.maximum(1.0 + R[:, 1, 1] - R[:, 0, 0] - R[:, 2, 2], 1e-300)) * 2
    y_ = np.stack([(R[:, 0, 1] + R[:, 1, 0]) / sy, 0.25 * sy, (R[:, 1, 2] + R[:, 2, 1]) / sy,
                   (R[:, 0, 2] - R[:, 2, 0]) / sy], axis=1)
    sz = np.sqrt(np.maximum(1.0 + R[:, 2, 2] - R[:, 0, 0] - R[:, 1, 1], 1e-300)) * 2
    z_ = np.stack([(R[:, 0, 2] + R[:, 2, 0]) / sz, (R[:, 1, 2] + R[:, 2, 1]) / sz, 0.25 * sz,
                   (R[:, 1, 0] - R[:, 0, 1]) / sz], axis=1)
    q = np.choose(k[:, None], [w_, x_, y_, z_])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q.reshape(shp + (4,))
