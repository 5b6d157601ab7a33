"""Envelope table, convex hull and potato plots (campaign/envelope.py).

Closed form: under a dead tip moment M alone (no gravity, no other load),
the wrench the wing exerts on the body at the root is exactly (0, M)
whatever the deflection (moment equilibrium of the whole beam; beam/
outputs.py).  So the envelope of a set of such static cases is known:
each root moment component's max and min is the largest and smallest
applied component, set by the case that applied it.  The hull is checked
against scipy.spatial.ConvexHull (Qhull, an independent implementation)
and by containment of every point.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import yaml
from scipy.spatial import ConvexHull

from conftest import write_cantilever
from strainbeam_ros.campaign.driver import run_campaign
from strainbeam_ros.campaign.envelope import convex_hull, envelope
from strainbeam_ros.campaign.spec import load_campaign
from strainbeam_ros.campaign.store import read_results
from strainbeam_ros.cli import main

#: case -> dead tip moment (body frame) [N m]
MOMENTS = {"A": [1.0, -2.0, 0.5], "B": [-1.5, 1.0, 0.0], "C": [0.2, 3.0, -1.0],
           "D": [0.0, 0.0, 2.0]}


@pytest.fixture(scope="module")
def moment_campaign(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("env")
    write_cantilever(tmp / "wing.yaml", n=4)
    (tmp / "loads.yaml").write_text(yaml.safe_dump(
        {"point_loads": [{"station": "tip", "force": [0.0, 0.0, 0.0],
                          "moment": [0.0, 0.0, 0.0]}]}))
    doc = {"model": "wing.yaml", "loads": "loads.yaml", "analysis": {"type": "static"},
           "cases": [{"id": k, "set": {"loads.point_loads[0].moment": v}}
                     for k, v in MOMENTS.items()],
           "outputs": {"stations": ["root.wing", "tip"]}}
    (tmp / "c.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    out = tmp / "out"
    s = run_campaign(load_campaign(tmp / "c.yaml"), out, engine="serial")
    assert s.ok == 4
    return out


def test_envelope_of_dead_tip_moments_is_exact(moment_campaign):
    res = read_results(moment_campaign)
    rows = {r["quantity"]: r for r in envelope(res, "root.wing")}
    assert set(rows) == {f"root.wing.{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz")}
    M = np.array(list(MOMENTS.values()))
    names = list(MOMENTS)
    for j, c in enumerate(("mx", "my", "mz")):
        r = rows[f"root.wing.{c}"]
        assert r["max"] == pytest.approx(M[:, j].max(), rel=1e-12, abs=1e-12)
        assert r["min"] == pytest.approx(M[:, j].min(), rel=1e-12, abs=1e-12)
        assert r["case_max"] == names[int(np.argmax(M[:, j]))]
        assert r["case_min"] == names[int(np.argmin(M[:, j]))]
        assert r["t_max"] == 0.0
    for c in ("fx", "fy", "fz"):
        assert abs(rows[f"root.wing.{c}"]["max"]) < 1e-12
    # the tip really moved (the closed form holds at a deflected state)
    tip = {r["quantity"]: r for r in envelope(res, "tip")}
    assert tip["tip.z"]["max"] - tip["tip.z"]["min"] > 0.01


def test_potato_plot_cli(moment_campaign, capsys, tmp_path):
    code = main(["envelope", str(moment_campaign), "--station", "root.wing",
                 "--pairs", "My:Mx,my:mz", "--plots", str(tmp_path),
                 "--csv", str(tmp_path / "env.csv")])
    out, err = capsys.readouterr()
    assert code == 0, err
    png = tmp_path / "potato_root.wing.my_root.wing.mx.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # (my, mx): A(-2, 1), B(1, -1.5), C(3, 0.2) span the hull; D(0, 0) is inside
    line = next(l for l in out.splitlines() if "my_root.wing.mx.png" in l)
    crit = set(line.split("critical cases: ")[1].rstrip(")").split(", "))
    assert crit == {"A", "B", "C"}
    assert "root.wing.my" in out and (tmp_path / "env.csv").exists()
    code = main(["envelope", str(moment_campaign), "--pairs", "My:Qx"])
    assert code == 2 and "no quantity 'qx'" in capsys.readouterr().err


def _inside(P, hull, tol):
    V = P[hull]
    E = np.roll(V, -1, axis=0) - V
    for p in P:
        cr = E[:, 0] * (p[1] - V[:, 1]) - E[:, 1] * (p[0] - V[:, 0])
        if np.any(cr < -tol):
            return False
    return True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hull_contains_every_point_and_matches_qhull(seed):
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(400, 2)) * [3.0, 0.5]
    P = np.vstack([P, P[:50]])                      # duplicates
    h = convex_hull(P)
    assert _inside(P, h, 1e-12)
    assert set(map(tuple, P[h])) == set(map(tuple, P[ConvexHull(P).vertices]))
    # counter-clockwise and strictly convex
    V = P[h]
    E = np.roll(V, -1, axis=0) - V
    assert np.all(E[:, 0] * np.roll(E, -1, axis=0)[:, 1]
                  - E[:, 1] * np.roll(E, -1, axis=0)[:, 0] > 0)


def test_hull_degenerate_sets():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]], float)
    assert sorted(convex_hull(sq).tolist()) == [0, 1, 2, 3]     # edge midpoint: no vertex
    line = np.array([[0, 0], [1, 1], [2, 2], [0.5, 0.5]], float)
    assert sorted(convex_hull(line).tolist()) == [0, 2]
    assert convex_hull(np.array([[1.0, 2.0], [1.0, 2.0]])).tolist() == [0]
