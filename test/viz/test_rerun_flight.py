"""The rerun mirror's flight plots: root wrench per root member and IMU
readings, logged tick by tick or batched by the worker, read back from the
.rrd (rr.chunk.RrdReader); and wing_node in save mode writing them."""

import numpy as np

from strainbeam_ros.beam.body_motion import BodyMotion
from strainbeam_ros.beam.loads import LoadSet
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.viz.frame import MirrorFrame
from strainbeam_ros.viz.rerun_mirror import RerunMirror

from test_rerun import _seconds, read_rrd


def _flight_model(tmp_path):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "node"))
    from test_sim_flight import flight_model
    return flight_model(tmp_path / "w.yaml")


def test_root_wrench_and_imu_series_round_trip(tmp_path):
    """Values logged are the values read back (float64 scalars), on the
    sim_time of their tick, for both paths (log and the batching worker)."""
    model = _flight_model(tmp_path)
    sim = Transient(model, LoadSet(body_motion=BodyMotion.hold([0, 0, 0.5], [0, 0, 0],
                                                                 [0, 0, 2 * 9.81])))
    for worker in (False, True):
        path = tmp_path / f"flight_{worker}.rrd"
        mirror = RerunMirror(model, "save", path=str(path), root_members=["wing"],
                             imu_names=["tip_imu", "mid_imu"])
        if worker:
            mirror.start_worker(batch=7)
        sim.reset()
        rows = []
        for _ in range(12):
            sim.step(0.01)
            r = sim.outputs()
            fl = (r.root_force, r.root_moment, r.imu_specific_force, r.imu_angular_velocity)
            rows.append((sim.t, fl))
            mirror.submit(MirrorFrame(sim.t, sim.H, sim.eps, root_force=fl[0],
                                      root_moment=fl[1], imu_specific_force=fl[2],
                                      imu_angular_velocity=fl[3]))
        mirror.close()
        cols, values, times = read_rrd(path)
        names = values["/flight/root_wrench/wing:SeriesLines:names"][0]
        assert names[2] == "fz [N]" and names[5] == "mz [N m]"
        got = values["/flight/root_wrench/wing:Scalars:scalars"]
        t = [_seconds(v) for v in times["/flight/root_wrench/wing:Scalars:scalars"]]
        order = np.argsort(t)
        assert len(got) == 12
        for k, i in enumerate(order):
            tk, fl = rows[k]
            assert abs(t[i] - tk) < 1e-6
            np.testing.assert_allclose(got[i], np.r_[fl[0][0], fl[1][0]], rtol=1e-12)
        imu = values["/flight/imu/tip_imu:Scalars:scalars"]
        t = [_seconds(v) for v in times["/flight/imu/tip_imu:Scalars:scalars"]]
        i = int(np.argmax(t))
        np.testing.assert_allclose(imu[i], np.r_[rows[-1][1][2][0], rows[-1][1][3][0]],
                                   rtol=1e-12)


def test_node_save_mode_records_flight_plots(start_node, tmp_path):
    """wing_node (save, stop_after 0.2 s, start_static) on a model with
    IMUs: one root wrench and one row per IMU per tick, each the weight of
    the 1 kg wing resting in its static equilibrium (-9.81 N, to the
    Newton tolerance)."""
    _flight_model(tmp_path)
    path = tmp_path / "node.rrd"
    node = start_node({"model_file": str(tmp_path / "w.yaml"), "rerun_mode": "save",
                       "rerun_path": str(path), "stop_after": 0.2,
                       "start_static": True})
    node.proc.wait(60)
    assert node.proc.returncode == 0, node.log()
    _, values, _ = read_rrd(path)
    rw = values["/flight/root_wrench/wing:Scalars:scalars"]
    assert len(rw) == 20 and len(values["/flight/imu/mid_imu:Scalars:scalars"]) == 20
    assert max(abs(r[2] + 9.81) for r in rw) < 1e-5


def test_lift_arrows_and_series(tmp_path):
    """``lift=(positions, force per span)``: arrows at the strips scaled so
    that the first largest is a tenth of the model, the vertical force per
    span as one Scalars vector per logged tick (tick by tick and batched)."""
    model = _flight_model(tmp_path)
    from strainbeam_ros.viz.geometry import model_extent
    o = np.c_[np.zeros(3), -np.array([0.0, 0.5, 1.0]), np.zeros(3)]
    f = np.array([[0, 0, 2.0], [0, 0, 4.0], [0, 0, 1.0]])
    for worker in (False, True):
        path = tmp_path / f"lift_{worker}.rrd"
        mirror = RerunMirror(model, "save", path=str(path))
        if worker:
            mirror.start_worker(batch=5)
        H = Transient(model).H
        for k in range(4):
            mirror.submit(MirrorFrame(0.01 * (k + 1), H, np.zeros((model.n_elements, 4)),
                                      lift=(o, f * (k + 1)) if k % 2 == 0 else None))
        mirror.close()
        _, values, _ = read_rrd(path)
        vec = np.array(values["/world/lift:Arrows3D:vectors"][0])
        np.testing.assert_allclose(vec[:, 2], f[:, 2] / 4.0 * 0.1 * model_extent(model),
                                   rtol=1e-6)
        rows = values["/flight/lift:Scalars:scalars"]
        assert len(rows) == 2
        np.testing.assert_allclose(sorted(r[1] for r in rows), [4.0, 12.0])
