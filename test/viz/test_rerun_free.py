"""The rerun mirror's world view in free flight (viz/world_view.py): the
aircraft's entities under /world/aircraft moved by a Transform3D per tick,
B's trail and the ground grid in the odom frame, tick by tick and batched
by the worker, read back from the .rrd (rr.chunk.RrdReader)."""

import math

import numpy as np

from conftest import write_cantilever
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.viz.frame import MirrorFrame
from strainbeam_ros.viz.rerun_mirror import RerunMirror
from strainbeam_ros.viz.world_view import WorldView

from test_rerun import _seconds, read_blueprint, read_rrd


def _frames(model, n=30, dt=0.02, V=25.0, z0=500.0):
    """A straight climb at V along x, yawing slowly: positions and
    orientations with closed forms."""
    out = []
    H = np.zeros((model.n_nodes, 4, 3))
    H[:, 0, 1] = -np.linspace(0.0, 1.0, model.n_nodes)
    H[:, 1:4] = np.eye(3)
    for k in range(n):
        t = (k + 1) * dt
        yaw = 0.1 * t
        q = np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
        out.append(MirrorFrame(t, H, np.zeros((model.n_elements, 4)),
                               body_position=np.array([V * t, 0.0, z0 + 2.0 * t]),
                               body_orientation=q))
    return out


def test_world_view_round_trip(tmp_path):
    model = load_model(write_cantilever(tmp_path / "w.yaml"))
    for worker in (False, True):
        path = tmp_path / f"free_{worker}.rrd"
        frames = _frames(model)
        mirror = RerunMirror(model, "save", path=str(path), world_view=True,
                             ground_altitude=480.0, start_position=[0.0, 0.0, 500.0])
        if worker:
            mirror.start_worker(batch=7)
        for fr in frames:
            mirror.submit(fr)
        mirror.close()
        cols, values, times = read_rrd(path)
        # the transform of every tick, on its sim_time
        tr = values["/world/aircraft:Transform3D:translation"]
        tt = [_seconds(v) for v in times["/world/aircraft:Transform3D:translation"]]
        assert len(tr) == len(frames)
        order = np.argsort(tt)
        for k, i in enumerate(order):
            assert abs(tt[i] - frames[k].t) < 1e-6
            np.testing.assert_allclose(np.ravel(tr[i]), frames[k].body_position, rtol=1e-6)
        quat = values["/world/aircraft:Transform3D:quaternion"]
        np.testing.assert_allclose(np.ravel(quat[order[-1]]), frames[-1].body_orientation, atol=1e-6)
        # the body entities live under the transform
        assert "/world/aircraft/beam:LineStrips3D:strips" in values
        assert "/world/beam:LineStrips3D:strips" not in values
        # the trail: a point every 0.1 s of simulated time, the last strip is the path
        strips = values["/world/trail:LineStrips3D:strips"]
        st = [_seconds(v) for v in times["/world/trail:LineStrips3D:strips"]]
        last = np.array(strips[int(np.argmax(st))][0])
        expect_t = [fr.t for fr in frames][::5]
        assert last.shape == (len(expect_t), 3)
        np.testing.assert_allclose(last[:, 0], 25.0 * np.array(expect_t), rtol=1e-6)
        # the ground grid, static, at ground_altitude
        g = values["/world/ground:LineStrips3D:strips"][0]
        assert len(g) == 2 * (2 * 20 + 1)
        assert all(abs(p[2] - 480.0) < 1e-9 for s in g for p in s)
        bp = read_blueprint(path)
        track = [v for ent in bp.values() for k, v in ent.items() if "tracking_entity" in k]
        assert track == ["/world/aircraft"]


def test_trail_restarts_when_time_goes_back():
    w = WorldView(10.0, trail_step=0.1)
    for t in (0.0, 0.05, 0.1, 0.2):
        w._add(t, [t, 0.0, 0.0])
    assert [p[0] for p in w.trail] == [0.0, 0.1, 0.2]
    w._add(0.0, [5.0, 0.0, 0.0])                 # a reset
    assert [p[0] for p in w.trail] == [5.0]
    assert w.spacing == 20.0                     # nice_ceil(2 x 10 m)


def test_prescribed_mirror_keeps_world_paths(tmp_path):
    model = load_model(write_cantilever(tmp_path / "w.yaml"))
    path = tmp_path / "p.rrd"
    mirror = RerunMirror(model, "save", path=str(path))
    fr = _frames(model, n=2)[0]
    mirror.submit(MirrorFrame(fr.t, fr.H, fr.eps))
    mirror.close()
    _, values, _ = read_rrd(path)
    assert "/world/beam:LineStrips3D:strips" in values
    assert not any(k.startswith("/world/trail") or k.startswith("/world/ground")
                   for k in values)
