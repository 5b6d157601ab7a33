"""Virtual sensors: what strain gauges and pose trackers on the wing read.

The strain-based formulation solves directly for the quantities a strain
gauge measures.  A gauge bonded along the span at the surface point (y, z)
of the cross section (local frame, m) reads the axial surface strain
(docs/theory/beam.md Sec. 2)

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
