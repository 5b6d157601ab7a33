"""Load campaigns on a real Dask LocalCluster (strainbeam_ros.campaign).

Small cases on the test cantilever (test/conftest.py: Su & Cesnik Table 1
stiffness, 4 to 6 elements).  Checks:

* a campaign run on 2 worker processes equals the same cases run one by
  one with the library (load_model / loads_from_dict / solve_static /
  Transient), and is bit-identical to the serial engine;
* a worker killed mid-campaign (SIGKILL; Dask reschedules its task) and a
  driver killed and resumed both end with every case recorded exactly once
  and the same results;
* a failed case is recorded with its error and the others run;
* bad campaign files fail before any case runs, naming file, key, reason.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from conftest import REPO, child_env, write_cantilever
from strainbeam_ros.campaign.driver import local_cluster, run_campaign
from strainbeam_ros.campaign.spec import load_campaign
from strainbeam_ros.campaign.store import series_file
from strainbeam_ros.cli import main
from strainbeam_ros.errors import ModelError

distributed = pytest.importorskip("distributed")

QUANTITY_SKIP = ("wall_s", "worker")


@pytest.fixture(scope="module")
def client():
    cluster = local_cluster(2, dashboard=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def write(path: Path, doc) -> Path:
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


LOADS = {"point_loads": [{"station": "tip", "force": [0.0, 0.0, 1.0], "frame": "body",
                          "signal": {"type": "step", "t0": 0.0}}]}


def transient_campaign(tmp, n=4, duration=0.2, dt=0.01, forces=(0.5, 1.0, 1.5, 2.0),
                       extra=None, series=True):
    write_cantilever(tmp / "wing.yaml", n=n)
    write(tmp / "loads.yaml", LOADS)
    doc = {"model": "wing.yaml", "loads": "loads.yaml",
           "analysis": {"type": "transient", "duration": duration, "dt": dt},
           "matrix": {"F_z": {"path": "loads.point_loads[0].force[2]", "values": list(forces)},
                      "EIy": {"path": "model.members[0].section.stiffness.EIy",
                              "values": [40.0, 50.0]}},
           "outputs": {"stations": ["root.wing", "tip"], "series": series}}
    doc.update(extra or {})
    return write(tmp / "campaign.yaml", doc)


def table(out):
    return pq.read_table(os.path.join(out, "results.parquet")).to_pydict()


def journal_counts(out):
    counts = {}
    with open(os.path.join(out, "journal.jsonl"), encoding="utf-8") as fh:
        for line in fh:
            c = json.loads(line)["case"]
            counts[c] = counts.get(c, 0) + 1
    return counts


def assert_same_results(a, b):
    assert a["case"] == b["case"]
    for k in a:
        if k not in QUANTITY_SKIP:
            assert a[k] == b[k] or (np.allclose(a[k], b[k], rtol=0, atol=0, equal_nan=True)
                                    if isinstance(a[k][0], float) else False), k


# --------------------------------------------------------------------------
def test_campaign_equals_library_case_by_case(tmp_path, client):
    """Dask (2 workers) == the library called by hand, case by case (to
    round-off: 1e-12 relative), and == the serial engine bit for bit."""
    from strainbeam_ros.beam.transient import Transient
    from strainbeam_ros.formats.load_file import loads_from_dict
    from strainbeam_ros.formats.model_file import model_from_dict

    camp = load_campaign(transient_campaign(tmp_path))
    s = run_campaign(camp, tmp_path / "dask", client=client)
    assert (s.total, s.ok, s.failed) == (8, 8, 0)
    run_campaign(camp, tmp_path / "serial", engine="serial")
    res, ref = table(tmp_path / "dask"), table(tmp_path / "serial")
    assert_same_results(res, ref)
    assert len(set(res["worker"])) == 2          # both workers took cases
    envs = client.run(lambda: [os.environ.get(k) for k in ("OMP_NUM_THREADS",
                                                          "OPENBLAS_NUM_THREADS",
                                                          "MKL_NUM_THREADS")])
    assert all(v == ["1", "1", "1"] for v in envs.values())     # one BLAS thread

    base = yaml.safe_load((tmp_path / "wing.yaml").read_text())
    for i, cid in enumerate(res["case"]):
        mdoc = copy.deepcopy(base)
        mdoc["members"][0]["section"]["stiffness"]["EIy"] = res["EIy"][i]
        model = model_from_dict(mdoc, "wing.yaml")
        ldoc = copy.deepcopy(LOADS)
        ldoc["point_loads"][0]["force"][2] = res["F_z"][i]
        sim = Transient(model, loads=loads_from_dict(ldoc, model), rho_inf=0.9)
        fz, my, tz = [], [], []
        tip = model.stations["tip"].node
        for k in range(21):
            if k:
                sim.step(min(k * 0.01, 0.2) - sim.t)
            rd = sim.outputs()
            fz.append(rd.root_force[0][2])
            my.append(rd.root_moment[0][1])
            tz.append(np.asarray(sim.H)[tip, 0, 2])
        for col, vals in (("root.wing.fz", fz), ("root.wing.my", my), ("tip.z", tz)):
            assert res[col + ".max"][i] == pytest.approx(max(vals), rel=1e-12, abs=1e-15)
            assert res[col + ".min"][i] == pytest.approx(min(vals), rel=1e-12, abs=1e-15)
        # the series file holds the same states
        series = pq.read_table(tmp_path / "dask" / "series" / series_file(cid)).to_pydict()
        assert np.allclose(series["tip.z"], tz, rtol=1e-12, atol=1e-15)


def test_worker_killed_mid_campaign(tmp_path, client):
    """SIGKILL one worker process after a few cases: Dask reruns its task
    elsewhere; every case ends recorded exactly once, results unchanged."""
    camp = load_campaign(transient_campaign(tmp_path, n=6, duration=1.0, dt=0.005,
                                            forces=(0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0),
                                            series=False))
    pids = client.run(os.getpid)
    killed = []

    def on_result(rec, done, failed, total):
        if done == 3 and not killed:
            # the worker that did not just report is most likely mid-case
            victim = next(a for a in pids if a != rec["worker"])
            os.kill(pids[victim], signal.SIGKILL)
            killed.append(victim)

    s = run_campaign(camp, tmp_path / "killed", client=client, on_result=on_result)
    assert killed
    assert s.ok == 16 and s.failed == 0
    counts = journal_counts(tmp_path / "killed")
    assert sorted(counts) == sorted(table(tmp_path / "killed")["case"])
    assert len(counts) == 16 and set(counts.values()) == {1}
    run_campaign(camp, tmp_path / "ref", engine="serial")
    assert_same_results(table(tmp_path / "killed"), table(tmp_path / "ref"))
    client.wait_for_workers(2, timeout=120)       # the nanny restarted it
    # ... with the one-thread BLAS environment
    assert set(client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS")).values()) == {"1"}


def test_driver_killed_and_resumed(tmp_path, capsys):
    """Kill the CLI (driver and its LocalCluster, one process group) after
    some cases finished; --resume finishes the rest; each case once."""
    cfile = transient_campaign(tmp_path, n=6, duration=1.0, dt=0.005,
                               forces=(0.5, 1.0, 1.5, 2.0, 2.5, 3.0), series=True)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "strainbeam_ros", "campaign", str(cfile), "--out", str(out),
           "--quiet"]
    p = subprocess.Popen(cmd + ["--workers", "2", "--dashboard", "none"], env=child_env(),
                         cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True)
    journal = out / "journal.jsonl"
    deadline = time.monotonic() + 150
    try:
        while time.monotonic() < deadline and p.poll() is None:
            if journal.exists() and journal.read_text().count("\n") >= 3:
                break
            time.sleep(0.05)
        assert p.poll() is None, p.communicate()
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)      # (again, if an assertion came first)
        except ProcessLookupError:
            pass
        p.communicate()
    first = journal_counts(out)
    assert 3 <= len(first) < 12
    # the second run in this process (the kill was the subprocess's)
    args = ["campaign", str(cfile), "--out", str(out), "--quiet", "--serial"]
    assert main(args) == 2 and "--resume" in capsys.readouterr().err   # no overwrite
    assert main(args + ["--resume"]) == 0
    assert f"{len(first)} already done" in capsys.readouterr().out
    counts = journal_counts(out)
    assert len(counts) == 12 and set(counts.values()) == {1}
    run_campaign(load_campaign(cfile), tmp_path / "ref", engine="serial")
    assert_same_results(table(out), table(tmp_path / "ref"))
    for cid in counts:
        a = pq.read_table(out / "series" / series_file(cid)).to_pydict()
        b = pq.read_table(tmp_path / "ref" / "series" / series_file(cid)).to_pydict()
        assert a == b


def test_failed_case_is_recorded_and_the_campaign_goes_on(tmp_path, client):
    """A case whose model has no mass fails in the transient (at run time),
    a case whose value the model file rejects fails validation
    (--keep-going): both recorded with their error, the rest run."""
    extra = {"cases": [
        {"id": "massless", "values": {"F_z": 1.0},
         "set": {"model.members[0].section.mass_per_length": 0.0,
                 "model.members[0].section.inertia": {"xx": 0.0, "yy": 0.0, "zz": 0.0}}},
        {"id": "negative_EA", "set": {"model.members[0].section.stiffness.EA": -1.0}}]}
    cfile = transient_campaign(tmp_path, forces=(1.0,), extra=extra, series=False)
    camp = load_campaign(cfile)
    with pytest.raises(ModelError, match=r"wing.yaml \(case 'negative_EA'\): "
                                         r"members\[0\]\.section\.stiffness\.EA"):
        run_campaign(camp, tmp_path / "strict", client=client)
    assert not (tmp_path / "strict").exists()           # nothing ran
    s = run_campaign(camp, tmp_path / "out", client=client, keep_going=True)
    assert (s.ok, s.failed) == (2, 2)
    res = table(tmp_path / "out")
    st = dict(zip(res["case"], zip(res["status"], res["error"])))
    assert st["massless"][0] == "failed" and "mass" in st["massless"][1]
    assert st["negative_EA"][0] == "failed" and "stiffness.EA" in st["negative_EA"][1]
    assert all(st[c][0] == "ok" and st[c][1] == "" for c in st if "=" in c)
    i = res["case"].index("massless")
    assert np.isnan(res["tip.z.max"][i])


# --------------------------------------------------------------------------
# bad campaign files: a clear one-line error before any case runs

def _bad(tmp_path, capsys, mutate, *fragments):
    cfile = transient_campaign(tmp_path)
    doc = yaml.safe_load(cfile.read_text())
    mutate(doc)
    write(cfile, doc)
    code = main(["campaign", str(cfile), "--out", str(tmp_path / "out"), "--serial"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("strainbeam: error: "), err
    for f in fragments:
        assert f in err, (f, err)
    assert not (tmp_path / "out").exists()
    return err


def test_unknown_key(tmp_path, capsys):
    _bad(tmp_path, capsys, lambda d: d.update(outptus={}), "campaign.yaml", "outptus",
         "unknown key", "did you mean 'outputs'")


def test_override_path_that_does_not_exist(tmp_path, capsys):
    def m(d):
        d["matrix"]["F_z"]["path"] = "loads.point_loads[3].force[2]"
    _bad(tmp_path, capsys, m, "campaign.yaml", "matrix.F_z.path",
         "'loads.point_loads[3].force[2]' does not exist", "point_loads has 1 entry")

    def m2(d):
        d["matrix"]["EIy"]["path"] = "model.members[0].sektion.stiffness.EIy"
    _bad(tmp_path, capsys, m2, "matrix.EIy.path", "has no key 'sektion'")

    def m3(d):
        d["matrix"]["EIy"]["path"] = "wing.members[0]"
    _bad(tmp_path, capsys, m3, "matrix.EIy.path", "must start with 'model.' or 'loads.'")


def test_override_key_the_format_rejects(tmp_path, capsys):
    """A last key the path creates is checked by the model file's reader,
    with its own wording (file, case, key path, reason)."""
    def m(d):
        d["matrix"]["EIy"]["path"] = "model.members[0].section.stiffness.EIyy"
    _bad(tmp_path, capsys, m, "wing.yaml (case 'F_z=0.5,EIy=40.0')",
         "members[0].section.stiffness.EIyy", "unknown key")


def test_empty_matrix_and_no_cases(tmp_path, capsys):
    _bad(tmp_path, capsys, lambda d: d.update(matrix={}), "matrix", "the matrix is empty")

    def m(d):
        d["matrix"]["F_z"]["values"] = []
    _bad(tmp_path, capsys, m, "matrix.F_z.values", "at least 1")


def test_duplicate_case_ids(tmp_path, capsys):
    def m(d):
        d["cases"] = [{"id": "a", "values": {"F_z": 1.0}}, {"id": "a"}]
    _bad(tmp_path, capsys, m, "cases[1].id", "duplicate case id 'a'", "cases[0]")

    def m2(d):
        d["matrix"]["F_z"]["values"] = [1.0, 1.0]
    _bad(tmp_path, capsys, m2, "duplicate case id 'F_z=1.0,EIy=40.0'")

    def m3(d):
        d["cases"] = [{"id": "F_z=0.5,EIy=40.0"}]
    _bad(tmp_path, capsys, m3, "cases[0].id", "duplicate case id", "matrix")


def test_unknown_station_and_bad_analysis(tmp_path, capsys):
    def m(d):
        d["outputs"]["stations"] = ["root.wing", "tipp"]
    _bad(tmp_path, capsys, m, "outputs.stations[1]", "unknown station 'tipp'")

    def m2(d):
        d["analysis"] = {"type": "transient", "dt": 0.01}
    _bad(tmp_path, capsys, m2, "analysis.duration", "missing required key")


def test_cli_on_an_existing_scheduler(tmp_path, client, capsys):
    """--scheduler ADDRESS: the campaign runs on a cluster it did not
    start (here the module's LocalCluster, by its address)."""
    cfile = transient_campaign(tmp_path, forces=(1.0,), series=False)
    addr = client.scheduler.address
    code = main(["campaign", str(cfile), "--out", str(tmp_path / "out"), "--scheduler", addr,
                 "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert f"Dask scheduler {addr}, 2 workers" in out
    assert "2 cases: 0 already done, 2 ok and 0 failed" in out
    res = table(tmp_path / "out")
    assert set(res["worker"]) <= set(client.scheduler_info()["workers"])
