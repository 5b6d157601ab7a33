"""The monitored quantities of a case, read from one state.

Stations and their quantities (docs/campaigns.md, "Results"):

* ``root.<member>`` of a root member: ``fx fy fz mx my mz``, the wrench
  the wing exerts on the body at the member's root (body frame B, moment
  about the root point; beam/outputs.py, docs/theory/outputs.md) [N, N m].
* ``root.<member>`` of a child member and every named station:
  ``fx mx my mz``, the section stress resultants ``K (eps - eps0)`` of the
  element(s) at that node (local frame of the element: axial force [N],
  torsion and the two bending moments [N m]; the mean of the two elements
  at a shared node, as the gauges are read).  The strain-based beam has no
  shear strain, so there are no section shear forces.
* named stations also ``x y z``: position in B [m].
* gauges: ``<gauge>.strain``, the surface strain [-] (beam/outputs.py).

Column names are ``<station>.<quantity>``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError

__all__ = ["Probe", "WRENCH", "SECTION"]

WRENCH = ("fx", "fy", "fz", "mx", "my", "mz")
SECTION = ("fx", "mx", "my", "mz")


def _elements_at(model, node):
    els = [e for e in range(model.n_elements)
           if node in (model.elem_start[e], model.elem_mid[e], model.elem_end[e])]
    return els or [int(model.node_element[node])]


class Probe:
    """Reads the kept quantities from (H, eps, root force, root moment).

    ``stations``: names as in the campaign's ``outputs.stations`` (None:
    every root and named station); ``gauges``: gauge names (None: all).
    ``names`` lists the columns in the order of :meth:`read`."""

    def __init__(self, model, stations=None, gauges=None, source="<campaign>"):
        roots = [m.name for m in model.members if m.parent is None]
        avail = [f"root.{m.name}" for m in model.members] + list(model.stations)
        if stations is None:
            stations = avail
        for i, s in enumerate(stations):
            if s not in avail:
                raise ModelError(source, f"outputs.stations[{i}]",
                                 f"unknown station '{s}' (the model has: {', '.join(avail)})")
        gnames = [g.name for g in model.gauges]
        if gauges is None:
            gauges = gnames
        for i, g in enumerate(gauges):
            if g not in gnames:
                raise ModelError(source, f"outputs.gauges[{i}]",
                                 f"unknown gauge '{g}' (the model has: "
                                 f"{', '.join(gnames) or 'none'})")
        self.names = []
        self.wrench = []            # (root index, component index)
        self.pos = []               # (node, axis)
        rows = []                   # linear-in-eps rows: section resultants, gauges
        ns = model.n_strains
        eps0 = np.asarray(model.eps0, float).ravel()

        def section_rows(node):
            els = _elements_at(model, node)
            R = np.zeros((4, ns))
            for e in els:
                R[:, 4 * e:4 * e + 4] += np.asarray(model.sections[e].stiffness) / len(els)
            return R

        for s in stations:
            if s.startswith("root.") and s[5:] in roots:
                r = roots.index(s[5:])
                for j, c in enumerate(WRENCH):
                    self.names.append(f"{s}.{c}")
                    self.wrench.append((r, j))
        lin_names = []
        for s in stations:
            if s.startswith("root.") and s[5:] in roots:
                continue
            if s.startswith("root."):
                node = int(model.member_root_node[[m.name for m in model.members]
                                                  .index(s[5:])])
                R = section_rows(node)
                rows += list(R)
                lin_names += [f"{s}.{c}" for c in SECTION]
            else:
                node = int(model.stations[s].node)
                self.pos += [(node, k) for k in range(3)]
                self.names += [f"{s}.{c}" for c in ("x", "y", "z")]
                R = section_rows(node)
                rows += list(R)
                lin_names += [f"{s}.{c}" for c in SECTION]
        if gauges:
            from ..beam.outputs import gauge_matrix
            sel = [g for g in model.gauges if g.name in gauges]
            G = gauge_matrix(model, sel)
            rows += list(G)
            lin_names += [f"{g.name}.strain" for g in sel]
        self.names += lin_names
        self.L = np.array(rows).reshape(-1, ns)
        self.offset = self.L @ eps0
        # the section-resultant rows act on eps - eps0; gauges read eps itself
        n_sec = self.L.shape[0] - (len(gauges) if gauges else 0)
        self.offset[n_sec:] = 0.0
        self.w_idx = np.array(self.wrench, int).reshape(-1, 2)
        self.p_idx = np.array(self.pos, int).reshape(-1, 2)

    def read(self, H, eps, root_force, root_moment) -> np.ndarray:
        """Values of every column at one state (H (N, 4, 3), eps (n_e, 4),
        root force / moment (n_roots, 3))."""
        out = []
        if len(self.w_idx):
            W = np.concatenate([np.asarray(root_force), np.asarray(root_moment)], axis=1)
            out.append(W[self.w_idx[:, 0], self.w_idx[:, 1]])
        if len(self.p_idx):
            out.append(np.asarray(H)[self.p_idx[:, 0], 0, self.p_idx[:, 1]])
        if self.L.shape[0]:
            out.append(self.L @ np.ravel(eps) - self.offset)
        return np.concatenate(out) if out else np.zeros(0)
