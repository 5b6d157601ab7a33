"""Envelopes and correlated-load ("potato") plots of a campaign's results.

* :func:`envelope`: for every monitored quantity, its largest maximum and
  smallest minimum over the cases that ran (``status == 'ok'``), with the
  case and the time of each.
* :func:`convex_hull`: the convex hull of a point cloud (Andrew's monotone
  chain, exact in floating point comparisons: every input point is inside
  or on the hull).
* :func:`correlated_cloud`: the time-correlated pairs (a(t), b(t)) of two
  quantities of a station over every case (the case's series; a static
  campaign's single state per case).
* :func:`potato_plot`: the cloud, its hull and the critical cases (those
  owning a hull vertex) labelled, as a PNG (matplotlib, Agg backend).
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ModelError
from .store import read_results, series_file

__all__ = ["envelope", "convex_hull", "correlated_cloud", "potato_plot", "stations_of",
           "parse_pairs"]


def stations_of(results) -> list:
    """Station names with kept extremes, in column order."""
    out = []
    for col in results:
        if col.endswith(".max"):
            st = col[:-4].rsplit(".", 1)[0]
            if st not in out:
                out.append(st)
    return out


def envelope(results, station=None) -> list:
    """Rows {quantity, max, case_max, t_max, min, case_min, t_min} of every
    ``<station>.<quantity>`` column (``station`` None: all); cases that
    failed are left out.  Ties go to the first case in campaign order."""
    ok = [i for i, s in enumerate(results["status"]) if s == "ok"]
    rows = []
    for col in results:
        if not col.endswith(".max"):
            continue
        q = col[:-4]
        if station is not None and q.rsplit(".", 1)[0] != station:
            continue
        mx = np.array([results[col][i] for i in ok], float)
        mn = np.array([results[q + ".min"][i] for i in ok], float)
        row = {"quantity": q}
        for kind, arr, pick in (("max", mx, np.nanargmax), ("min", mn, np.nanargmin)):
            if arr.size == 0 or np.all(np.isnan(arr)):
                row.update({kind: np.nan, f"case_{kind}": "", f"t_{kind}": np.nan})
                continue
            j = int(pick(arr))
            row.update({kind: float(arr[j]), f"case_{kind}": results["case"][ok[j]],
                        f"t_{kind}": float(results[f"{q}.t_{kind}"][ok[j]])})
        rows.append(row)
    return rows


def convex_hull(points) -> np.ndarray:
    """Indices of the convex hull's vertices of ``points`` (n, 2),
    counter-clockwise from the lowest-x point; collinear points on an edge
    are not vertices.  Fewer than 3 distinct points: those points."""
    P = np.asarray(points, float)
    if len(P) == 0:
        return np.zeros(0, int)
    order = np.lexsort((P[:, 1], P[:, 0]))
    uniq = [order[0]]
    for k in order[1:]:
        if not np.array_equal(P[k], P[uniq[-1]]):
            uniq.append(k)
    if len(uniq) < 3:
        return np.array(uniq, int)

    def cross(o, a, b):
        return (P[a, 0] - P[o, 0]) * (P[b, 1] - P[o, 1]) - \
               (P[a, 1] - P[o, 1]) * (P[b, 0] - P[o, 0])

    lower, upper = [], []
    for k in uniq:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], k) <= 0:
            lower.pop()
        lower.append(k)
    for k in reversed(uniq):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], k) <= 0:
            upper.pop()
        upper.append(k)
    return np.array(lower[:-1] + upper[:-1], int)


def parse_pairs(text, station, results) -> list:
    """'My:Mx,My:Mz' -> [('<station>.my', '<station>.mx'), ...] (names
    case-insensitive), checked against the result columns."""
    pairs = []
    for part in str(text).split(","):
        a, sep, b = part.strip().partition(":")
        if not sep or not a or not b:
            raise ModelError("--pairs", part.strip() or "<empty>",
                             "expected QUANTITY:QUANTITY, e.g. My:Mx")
        qa, qb = f"{station}.{a.strip().lower()}", f"{station}.{b.strip().lower()}"
        for q in (qa, qb):
            if q + ".max" not in results:
                have = sorted({c[:-4].rsplit(".", 1)[1] for c in results
                               if c.endswith(".max") and c.startswith(station + ".")})
                raise ModelError("--pairs", part.strip(), f"station '{station}' has no "
                                 f"quantity '{q.rsplit('.', 1)[1]}' (it has: "
                                 f"{', '.join(have)})")
        pairs.append((qa, qb))
    return pairs


def correlated_cloud(out, results, qa, qb):
    """(a, b, case) arrays of the time-correlated values of columns qa, qb
    over every ok case: each case's series (DIR/series), or for a static
    campaign (no series) its one state."""
    xs, ys, who = [], [], []
    ok = [i for i, s in enumerate(results["status"]) if s == "ok"]
    sdir = os.path.join(str(out), "series")
    static = all(results[qa + ".t_max"][i] == 0.0 and results[qa + ".max"][i] ==
                 results[qa + ".min"][i] for i in ok)
    for i in ok:
        cid = results["case"][i]
        path = os.path.join(sdir, series_file(cid))
        if os.path.exists(path):
            import pyarrow.parquet as pq
            t = pq.read_table(path, columns=[qa, qb]).to_pydict()
            a, b = np.asarray(t[qa], float), np.asarray(t[qb], float)
        elif static:
            a = np.array([results[qa + ".max"][i]])
            b = np.array([results[qb + ".max"][i]])
        else:
            raise ModelError(str(out), "series", f"case '{cid}' has no time series: a "
                             "correlated-load plot of a transient campaign needs "
                             "'outputs: {series: true}'")
        xs.append(a)
        ys.append(b)
        who += [cid] * len(a)
    if not xs:
        return np.zeros(0), np.zeros(0), []
    return np.concatenate(xs), np.concatenate(ys), who


_UNITS = {"fx": "N", "fy": "N", "fz": "N", "mx": "N m", "my": "N m", "mz": "N m",
          "x": "m", "y": "m", "z": "m", "strain": "-"}


def potato_plot(out, results, qa, qb, png, title=None) -> dict:
    """Correlated-load plot of qa (horizontal) against qb: every case's
    cloud, the convex hull, the critical cases labelled.  Returns {png,
    points, hull: [(a, b, case)], critical: [case ids]}."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b, who = correlated_cloud(out, results, qa, qb)
    if len(a) == 0:
        raise ModelError(str(out), "results.parquet", "no case ran successfully: "
                                                      "nothing to plot")
    hull = convex_hull(np.column_stack([a, b]))
    fig, ax = plt.subplots(figsize=(7.0, 5.5), dpi=110)
    cases = list(dict.fromkeys(who))
    cmap = plt.get_cmap("viridis", max(len(cases), 2))
    idx = {c: k for k, c in enumerate(cases)}
    col = [cmap(idx[c]) for c in who]
    ax.scatter(a, b, s=4, c=col, alpha=0.6, linewidths=0, label="time-correlated states")
    if len(hull) >= 3:
        h = np.append(hull, hull[0])
        ax.plot(a[h], b[h], "-", color="crimson", lw=1.3, label="convex hull")
    ax.plot(a[hull], b[hull], "o", color="crimson", ms=4)
    critical = []
    for k in hull:
        if who[k] not in critical:
            critical.append(who[k])
    # one label per critical case, at its hull vertex farthest from the
    # centroid (in axes scaled by the cloud's spread), pushed outwards
    span = np.array([np.ptp(a) or 1.0, np.ptp(b) or 1.0])
    centre = np.array([a[hull].mean(), b[hull].mean()])
    for cid in critical:
        ks = [k for k in hull if who[k] == cid]
        d = [np.hypot(*((np.array([a[k], b[k]]) - centre) / span)) for k in ks]
        k = ks[int(np.argmax(d))]
        u = (np.array([a[k], b[k]]) - centre) / span
        u = u / (np.linalg.norm(u) or 1.0)
        ax.annotate(cid, (a[k], b[k]), fontsize=7, xytext=(14 * u[0], 14 * u[1]),
                    textcoords="offset points", color="crimson",
                    ha="left" if u[0] >= 0 else "right", va="bottom" if u[1] >= 0 else "top",
                    arrowprops=dict(arrowstyle="-", color="crimson", lw=0.5))
    ua = _UNITS.get(qa.rsplit(".", 1)[1], "")
    ub = _UNITS.get(qb.rsplit(".", 1)[1], "")
    ax.set_xlabel(f"{qa} [{ua}]")
    ax.set_ylabel(f"{qb} [{ub}]")
    ax.set_title(title or f"correlated loads: {qa} vs {qb} ({len(cases)} cases)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, bbox_inches="tight")   # the outer labels too
    plt.close(fig)
    return {"png": png, "points": len(a),
            "hull": [(float(a[k]), float(b[k]), who[k]) for k in hull],
            "critical": critical}


def load(out):
    """The results table of folder ``out`` ({column: list})."""
    return read_results(out)
