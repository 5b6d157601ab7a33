"""The campaign's trim analysis (strainbeam_ros.campaign, analysis type trim).

A small campaign on config/hale_aircraft_free.yaml (the free-flying HALE
aircraft): an axis over the body mass, level flight at 25 m/s solving for
alpha, elevator and thrust.  Checks:

* every case's trim columns (pitch, alpha, controls, thrust, residual) and
  the kept quantities at the trimmed state (root wrench of each root
  member, station positions, gauges; max = min, a static state) equal
  ``aero.trim.trim`` called directly on the same overridden model (the
  same computation, so to round-off: 1e-12 relative);
* the same campaign on a Dask LocalCluster (one worker) is bit-identical
  to the serial engine;
* a trim that fails (no gravity) is a failed case with its error, the
  others run;
* bad trim options fail before anything runs, naming file, key, reason.
"""

from __future__ import annotations

import copy
import os

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from conftest import REPO
from strainbeam_ros.campaign.driver import local_cluster, run_campaign
from strainbeam_ros.campaign.spec import load_campaign
from strainbeam_ros.cli import main

MODEL = REPO / "config" / "hale_aircraft_free.yaml"
MASSES = [10.0, 12.0]
SPEED = 25.0


def write(path, doc):
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def trim_campaign(tmp, masses=MASSES, extra_cases=None, analysis=None):
    doc = {"model": str(MODEL),
           "analysis": analysis or {"type": "trim", "speed": SPEED,
                                    "controls": ["elevator"], "thrusters": ["prop"]},
           "matrix": {"mass": {"path": "model.body.mass", "values": list(masses)}},
           "outputs": {"stations": ["root.wing_right", "root.tail_left", "right_tip"],
                       "gauges": ["right_root_upper"]}}
    if extra_cases:
        doc["cases"] = extra_cases
    return write(tmp / "campaign.yaml", doc)


def table(out):
    return pq.read_table(os.path.join(out, "results.parquet")).to_pydict()


def test_trim_campaign_equals_library(tmp_path):
    from strainbeam_ros.aero.trim import trim
    from strainbeam_ros.beam.outputs import gauge_matrix
    from strainbeam_ros.formats.model_file import model_from_dict

    camp = load_campaign(trim_campaign(tmp_path))
    s = run_campaign(camp, tmp_path / "out", engine="serial")
    assert (s.total, s.ok, s.failed) == (2, 2, 0)
    res = table(tmp_path / "out")
    base = yaml.safe_load(MODEL.read_text())
    for i, m in enumerate(MASSES):
        assert res["mass"][i] == m and res["status"][i] == "ok"
        doc = copy.deepcopy(base)
        doc["body"]["mass"] = m
        model = model_from_dict(doc, str(MODEL))
        ref = trim(model, SPEED, controls=["elevator"], thrusters=["prop"])
        assert ref.converged

        def same(col, x):
            assert res[col][i] == pytest.approx(float(x), rel=1e-12, abs=1e-14), col

        same("trim.pitch", ref.pitch)
        same("trim.alpha", ref.alpha)
        same("trim.control.elevator", ref.controls["elevator"])
        same("trim.thrust.prop", ref.thrust["prop"])
        same("trim.residual", ref.residual["relative"])
        assert res["trim.residual"][i] < 1e-8          # trimmed: the balances vanish
        for member in ("wing_right", "tail_left"):
            w = ref.root_wrench[member]
            for j, c in enumerate(("fx", "fy", "fz")):
                for suf in (".max", ".min"):
                    same(f"root.{member}.{c}{suf}", w["force"][j])
            for j, c in enumerate(("mx", "my", "mz")):
                for suf in (".max", ".min"):
                    same(f"root.{member}.{c}{suf}", w["moment"][j])
        tip = model.stations["right_tip"].node
        for j, c in enumerate("xyz"):
            same(f"right_tip.{c}.max", ref.H[tip, 0, j])
            same(f"right_tip.{c}.min", ref.H[tip, 0, j])
            assert res[f"right_tip.{c}.t_max"][i] == 0.0
        g = gauge_matrix(model, [x for x in model.gauges if x.name == "right_root_upper"])
        same("right_root_upper.strain.max", (g @ ref.eps.ravel())[0])
    # a heavier aircraft flies at a larger angle of attack at the same speed
    assert res["trim.alpha"][1] > res["trim.alpha"][0]

    # the envelope command reads the trimmed states
    code = main(["envelope", str(tmp_path / "out"), "--station", "root.wing_right"])
    assert code == 0


def test_trim_on_a_local_cluster_equals_serial_and_a_failed_trim(tmp_path):
    """One worker process: the same bits as the serial engine; a case with
    no gravity cannot be trimmed and is recorded as failed, the others run."""
    distributed = pytest.importorskip("distributed")
    bad = [{"id": "no_gravity", "values": {"mass": 10.0},
            "set": {"model.gravity": [0.0, 0.0, 0.0]}}]
    camp = load_campaign(trim_campaign(tmp_path, masses=[10.0], extra_cases=bad))
    cluster = local_cluster(1, dashboard=None)
    try:
        with distributed.Client(cluster) as client:
            s = run_campaign(camp, tmp_path / "dask", client=client)
    finally:
        cluster.close()
    assert (s.total, s.ok, s.failed) == (2, 1, 1)
    run_campaign(camp, tmp_path / "serial", engine="serial")
    a, b = table(tmp_path / "dask"), table(tmp_path / "serial")
    assert a["status"] == ["ok", "failed"] and b["status"] == a["status"]
    assert "SolverError" in a["error"][1] and "gravity" in a["error"][1], a["error"][1]
    for k in a:
        if k.startswith(("trim.", "root.", "right_")):
            assert a[k][0] == b[k][0], k                  # bit for bit
            assert np.isnan(a[k][1]), k                   # the failed case has no values


def _bad(tmp_path, capsys, analysis, *fragments):
    cfile = trim_campaign(tmp_path, analysis=analysis)
    code = main(["campaign", str(cfile), "--out", str(tmp_path / "out"), "--serial"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("strainbeam: error: "), err
    for f in ("campaign.yaml",) + fragments:
        assert f in err, (f, err)
    assert not (tmp_path / "out").exists()


def test_bad_trim_options(tmp_path, capsys):
    _bad(tmp_path, capsys, {"type": "trim"}, "analysis.speed", "missing required key")
    _bad(tmp_path, capsys, {"type": "trim", "speed": 25.0, "bnak": 0.1},
         "analysis.bnak", "unknown key", "did you mean 'bank'")
    _bad(tmp_path, capsys, {"type": "trim", "speed": "fast"}, "analysis.speed")
    _bad(tmp_path, capsys, {"type": "trim", "speed": -1.0}, "analysis.speed")
    _bad(tmp_path, capsys, {"type": "trim", "speed": 25.0, "controls": "elevator"},
         "analysis.controls", "a list of names")
    _bad(tmp_path, capsys, {"type": "trim", "speed": 25.0, "controls": ["elevatr"]},
         "analysis.controls[0]", "unknown control 'elevatr'", "elevator")
    _bad(tmp_path, capsys, {"type": "trim", "speed": 25.0, "thrusters": ["jet"]},
         "analysis.thrusters[0]", "unknown thruster 'jet'", "prop")
