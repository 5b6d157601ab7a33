"""The rerun mirror: an .rrd written by ``rerun_mode: save`` holds the beam
and the strain series on the sim_time timeline (read back with
rr.chunk.RrdReader, pyarrow only); ``serve`` binds to loopback.  The
recording is checked as data, not pixels: the blueprint (camera, linked
time axes, tab order), the wing surface mesh against the closed-form
geometry of a twisted straight beam, the load arrows' fixed scale, the
units in the series names."""

import socket
import time
from pathlib import Path

import numpy as np
import pytest

import rerun as rr  # noqa: E402  (a requirement: a broken install must fail, not skip)

from strainbeam_ros.formats.model_file import load_model  # noqa: E402
from strainbeam_ros.viz.frame import MirrorFrame  # noqa: E402
from strainbeam_ros.viz.rerun_mirror import RerunMirror, parse_serve_address  # noqa: E402
from strainbeam_ros.beam.transient import Transient  # noqa: E402


def read_rrd(path):
    """{column name: [values per row]} and {column: [sim_time per row]}."""
    store = rr.chunk.RrdReader(str(path)).stream().collect()
    columns = [c.name if hasattr(c, "name") else str(c)
               for c in store.schema().component_columns()]
    values, times = {}, {}
    for chunk in store.stream():
        rb = chunk.to_record_batch()
        names = rb.schema.names
        st = rb.column(names.index("sim_time")).to_pylist() if "sim_time" in names else None
        entity = (rb.schema.metadata or {}).get(b"rerun:entity_path", b"").decode()
        for i, n in enumerate(names):
            if ":" not in n:
                continue
            key = n if n.startswith("/") else f"{entity}:{n}"
            values.setdefault(key, []).extend(rb.column(i).to_pylist())
            if st is not None:
                times.setdefault(key, []).extend(st)
    return columns, values, times


def read_blueprint(path):
    """{entity: {component: value of the first row}} of the blueprint store
    (a one-element batch unwrapped to its element)."""
    reader = rr.chunk.RrdReader(str(path))
    stores = reader.blueprints()
    assert len(stores) == 1, stores
    out = {}
    for chunk in reader.stream(store=stores[0]):
        rb = chunk.to_record_batch()
        entity = (rb.schema.metadata or {}).get(b"rerun:entity_path", b"").decode()
        for i, n in enumerate(rb.schema.names):
            if ":" in n:
                v = rb.column(i).to_pylist()[0]
                if isinstance(v, list) and len(v) == 1:
                    v = v[0]
                out.setdefault(entity, {})[n] = v
    return out


def _seconds(v):
    if hasattr(v, "total_seconds"):
        return v.total_seconds()
    return float(v) * 1e-9


def test_mirror_save_contains_beam_and_strain(tmp_path, tiny_model):
    model = load_model(tiny_model)
    path = tmp_path / "mirror.rrd"
    mirror = RerunMirror(model, "save", path=str(path), gauge_names=["root_upper", "root_lower"])
    tip = model.stations["tip"].node
    from strainbeam_ros.beam.loads import LoadSet, PointLoad
    sim = Transient(model, LoadSet(point=[PointLoad(tip, np.array([0.0, 0.0, 5.0]), np.zeros(3))]))
    n = 20
    for k in range(n):
        sim.step(0.01)
        mirror.log(MirrorFrame(sim.t, sim.H, sim.eps, gauges=[1e-4 * k, -1e-4 * k],
                               point_loads=[(tip, [0.0, 0.0, 5.0], False)]))
    mirror.close()
    cols, values, times = read_rrd(path)
    joined = " ".join(cols)
    for c in ("/world/beam:LineStrips3D:strips", "/world/frames:Arrows3D:vectors",
              "/world/loads:Arrows3D:vectors", "/strain/k_y:Scalars:scalars",
              "/strain/eps_x:Scalars:scalars", "/gauges:Scalars:scalars",
              "/strain/k_y:SeriesLines:names"):
        assert c in joined, (c, cols)
    strips = values["/world/beam:LineStrips3D:strips"]
    assert len(strips) == n
    last = np.array(strips[-1][0])
    np.testing.assert_allclose(last, sim.H[:, 0], atol=1e-5)       # float32 in rerun
    ky = values["/strain/k_y:Scalars:scalars"]
    assert len(ky) == n and len(ky[-1]) == model.n_elements
    np.testing.assert_allclose(ky[-1], sim.eps[:, 2], rtol=1e-9)
    t = [_seconds(v) for v in times["/strain/k_y:Scalars:scalars"]]
    np.testing.assert_allclose(sorted(t), 0.01 * np.arange(1, n + 1), atol=1e-6)
    names = values["/strain/k_y:SeriesLines:names"][0]
    # 6 elements on 1 m: element mid points at s = 1/12, 3/12, ... m
    assert names[0] == "s=0.0833 m [1/m]" and len(names) == model.n_elements


def test_node_save_mode_writes_rrd_and_exits(start_node, tiny_model, tmp_path):
    """wing_node with rerun_mode save and stop_after 1 s: exits 0 on its own;
    one beam and one strain row per tick (100), sim_time up to 1 s."""
    path = tmp_path / "node.rrd"
    node = start_node({"model_file": str(tiny_model), "rerun_mode": "save",
                       "rerun_path": str(path), "stop_after": 1.0})
    node.proc.wait(60)
    assert node.proc.returncode == 0, node.log()
    assert str(path) in node.log()
    cols, values, times = read_rrd(path)
    assert len(values["/world/beam:LineStrips3D:strips"]) == 100
    assert len(values["/strain/k_y:Scalars:scalars"]) == 100
    assert len(values["/gauges:Scalars:scalars"]) == 100
    t = sorted(_seconds(v) for v in times["/strain/k_y:Scalars:scalars"])
    assert abs(t[-1] - 1.0) < 1e-6 and abs(t[0] - 0.01) < 1e-6


def test_parse_serve_address():
    assert parse_serve_address("") == ("127.0.0.1", 9876)
    assert parse_serve_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_serve_address("rerun+http://127.0.0.1:9877/proxy") == ("127.0.0.1", 9877)
    assert parse_serve_address(":9100") == ("127.0.0.1", 9100)
    with pytest.raises(ValueError):
        parse_serve_address("host:70000")


def _listening(port):
    """Local addresses listening on ``port`` (IPv4, from /proc/net/tcp)."""
    out = []
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        parts = line.split()
        local, state = parts[1], parts[3]
        ip_hex, port_hex = local.split(":")
        if int(port_hex, 16) == port and state == "0A":
            ip = ".".join(str(int(ip_hex[i:i + 2], 16)) for i in (6, 4, 2, 0))
            out.append(ip)
    return out


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs /proc/net/tcp")
def test_serve_binds_to_loopback_by_default(tiny_model):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    model = load_model(tiny_model)
    mirror = RerunMirror(model, "serve", url=f":{port}")
    try:
        deadline = time.monotonic() + 5
        while not _listening(port) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _listening(port) == ["127.0.0.1"]
        assert "127.0.0.1" in mirror.target
    finally:
        mirror.close()


# ------------------------------------------------------------------ issue 10
REPO = Path(__file__).resolve().parents[2]


def _hale():
    return load_model(REPO / "config" / "hale_wing.yaml")


def test_blueprint_frames_the_wing_and_links_time(tmp_path):
    """The default blueprint of the default wing (root at the origin, span
    along -y, leading edge +x, z up): the 3D eye looks along the chord at
    the middle of the span (eye and target at the same y = -8 m, eye ahead
    of the leading edge at +x, above), the gauges lead the right column, the
    strain tabs open on k_y, every time series view is linked to the global
    time cursor; the recording is named after the model."""
    from strainbeam_ros.viz.geometry import model_name
    model = _hale()
    path = tmp_path / "bp.rrd"
    m = RerunMirror(model, "save", path=str(path), gauge_names=[g.name for g in model.gauges])
    m.close()
    bp = read_blueprint(path)
    views = {e: c for e, c in bp.items() if "ViewBlueprint:class_identifier" in c}
    by_origin = {c["ViewBlueprint:space_origin"]: e for e, c in views.items()}
    v3 = by_origin["/world"]
    assert views[v3]["ViewBlueprint:class_identifier"] == "3D"
    eye = np.array(bp[v3 + "/EyeControls3D"]["EyeControls3D:position"])
    target = np.array(bp[v3 + "/EyeControls3D"]["EyeControls3D:look_target"])
    up = np.array(bp[v3 + "/EyeControls3D"]["EyeControls3D:eye_up"])
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-6)
    np.testing.assert_allclose([eye[1], target[1]], [-8.0, -8.0], atol=1e-5)   # mid span
    assert eye[0] > 5.0 and abs(target[0]) < 1e-6      # ahead of the leading edge, on the line
    look = target - eye
    elevation = np.degrees(np.arctan2(-look[2], np.hypot(look[0], look[1])))
    assert 10.0 < elevation < 40.0                     # above, so the chord width shows
    assert bp[v3 + "/LineGrid3D"]["LineGrid3D:spacing"] == 1.0
    # time series: units in the titles, all linked (LinkAxis.LinkToGlobal = 2)
    ts = [e for e, c in views.items() if c["ViewBlueprint:class_identifier"] == "TimeSeries"]
    assert sorted(views[e]["ViewBlueprint:space_origin"] for e in ts) == [
        "/gauges", "/strain/eps_x", "/strain/k_x", "/strain/k_y", "/strain/k_z"]
    for e in ts:
        assert bp[e + "/TimeAxis"]["TimeAxis:link"] == 2, views[e]
        name = views[e]["ViewBlueprint:display_name"]
        assert name.endswith("[1/m]") or name.endswith("[µε]"), name
    tabs = [c for c in bp.values() if "ContainerBlueprint:active_tab" in c]
    assert len(tabs) == 1
    assert tabs[0]["ContainerBlueprint:active_tab"] == "view/" + by_origin["/strain/k_y"].split(
        "/")[-1]
    # the text panel and the recording's name
    assert "TextDocument" in [c["ViewBlueprint:class_identifier"] for c in views.values()]
    cols, values, _ = read_rrd(path)
    assert values["/__properties:RecordingInfo:name"] == [[model_name(model)]] == [["hale_wing"]]
    text = values["/description:TextDocument:text"][0][0]
    assert "hale_wing" in text and "0.1 m per N" in text


def _twisted_cantilever(chord=0.3, ref=0.25, n=8, L=2.0):
    import dataclasses
    from beams import cantilever, section
    sec = dataclasses.replace(section(), chord=chord, reference_axis=ref)
    return cantilever(n=n, L=L, sec=sec)


def test_surface_mesh_is_the_chord_turned_with_the_frames(tmp_path):
    """Closed form (a straight beam under a uniform twist rate k_x turns
    each section by theta = k_x s about its axis, no bending): a cantilever
    along +x with w_y = +y, chord c = 0.3 m, reference axis 0.25 c behind
    the leading edge, k_x = 0.4 rad/m over 2 m.  The surface has two
    vertices per node, the leading edge at x = s, 0.25 c (cos theta,
    sin theta) and the trailing edge 0.75 c the other way: the width is the
    chord at every node and the tip chord is turned by k_x L = 0.8 rad from
    the root's.  Tolerance 1e-5 m: rerun stores float32."""
    from strainbeam_ros.beam.kinematics import Kinematics
    model = _twisted_cantilever()
    kx = 0.4
    eps = np.zeros((model.n_elements, 4))
    eps[:, 1] = kx
    H = Kinematics(model).evaluate(eps, order=0).H
    path = tmp_path / "surf.rrd"
    m = RerunMirror(model, "save", path=str(path))
    m.log(MirrorFrame(0.1, H, eps))
    m.close()
    _, values, _ = read_rrd(path)
    v = np.array(values["/world/surface:Mesh3D:vertex_positions"][-1])
    tri = np.array(values["/world/surface:Mesh3D:triangle_indices"][-1])
    N = model.n_nodes
    assert v.shape == (2 * N, 3)
    assert tri.shape == (2 * (N - 1), 3) and tri.max() == 2 * N - 1
    s = model.node_s
    th = kx * s
    c, a = 0.3, 0.25
    le = np.stack([s, a * c * np.cos(th), a * c * np.sin(th)], axis=1)
    te = np.stack([s, -(1 - a) * c * np.cos(th), -(1 - a) * c * np.sin(th)], axis=1)
    np.testing.assert_allclose(v[0::2], le, atol=1e-5)
    np.testing.assert_allclose(v[1::2], te, atol=1e-5)
    width = np.linalg.norm(v[0::2] - v[1::2], axis=1)
    np.testing.assert_allclose(width, c, atol=1e-5)
    d0, d1 = v[0] - v[1], v[-2] - v[-1]
    turn = np.arccos(d0 @ d1 / (np.linalg.norm(d0) * np.linalg.norm(d1)))
    np.testing.assert_allclose(turn, kx * 2.0, atol=1e-5)
    # undeformed edges as a static reference: 1 member -> line, LE, TE
    ref = values["/world/reference:LineStrips3D:strips"][0]
    assert len(ref) == 3
    np.testing.assert_allclose(np.array(ref[1])[:, 1], a * c, atol=1e-6)


def test_surface_colours_and_legend_follow_the_strain(tmp_path):
    """Surface coloured by k_y on a blue-white-red scale: positive k_y
    reddish, negative bluish, zero white; the colour limit grows to the
    next step above the largest |k_y| (0.23 -> 0.3 1/m) and the legend
    labels say so, with the unit."""
    from strainbeam_ros.beam.kinematics import Kinematics
    model = _twisted_cantilever()
    kin = Kinematics(model)
    path = tmp_path / "col.rrd"
    m = RerunMirror(model, "save", path=str(path))
    eps = np.zeros((model.n_elements, 4))
    eps[:4, 2] = 0.23       # root half bent one way
    eps[4:, 2] = -0.05      # tip half a little the other way
    m.log(MirrorFrame(0.1, kin.evaluate(eps, order=0).H, eps))
    m.close()
    _, values, _ = read_rrd(path)
    col = np.array(values["/world/surface:Mesh3D:vertex_colors"][-1], dtype=np.int64)
    rgb = np.stack([(col >> 24) & 255, (col >> 16) & 255, (col >> 8) & 255], axis=1)
    assert rgb[0, 0] > rgb[0, 2] + 50           # root: red
    assert rgb[-1, 2] > rgb[-1, 0]              # tip: blue
    assert m.surface_limit == pytest.approx(0.3)
    labels = values["/world/legend/labels:Points3D:labels"][-1]
    assert labels[0] == "+0.3 1/m" and labels[2] == "-0.3 1/m"


def test_load_arrows_have_one_scale_per_recording(tmp_path):
    """Arrows of 0.8, 5 and 20 N over three ticks: every arrow is
    load_scale * |F| long (one scale for the recording; the default wing's
    is 16 m / (0.75 kg/m * 16 m * 9.81 m/s^2) = 0.136 m/N rounded down to
    0.1 m/N) and labelled with its magnitude in N."""
    from strainbeam_ros.viz.geometry import default_load_scale
    model = _hale()
    assert default_load_scale(model) == pytest.approx(0.1)
    sim = Transient(model)
    tip = model.stations["tip"].node
    path = tmp_path / "loads.rrd"
    m = RerunMirror(model, "save", path=str(path))
    forces = [0.8, 5.0, 20.0]
    for k, f in enumerate(forces):
        m.log(MirrorFrame(0.01 * (k + 1), sim.H, sim.eps,
                          point_loads=[(tip, [0.0, 0.0, f], False)]))
    m.log(MirrorFrame(0.04, sim.H, sim.eps))                 # load gone: arrows cleared
    m.close()
    _, values, times = read_rrd(path)
    vecs = [np.array(v) for v in values["/world/loads:Arrows3D:vectors"] if v]
    labels = [lab for lab in values["/world/loads:Arrows3D:labels"] if lab]
    assert len(vecs) == 3
    lengths = np.array([np.linalg.norm(v[0]) for v in vecs])
    np.testing.assert_allclose(lengths, 0.1 * np.array(forces), rtol=1e-6)
    assert [lab[0] for lab in labels] == ["0.8 N", "5 N", "20 N"]
    assert [_seconds(t) for t in times["/world/loads:Clear:is_recursive"]] == [
        pytest.approx(0.04)]


def test_load_arrows_batched_like_tick_by_tick(tmp_path):
    """The worker's batched path (log_batch, arrows as columns with a
    changing count per tick) writes the same arrows as tick by tick: 2, 0
    (cleared) and 1 arrows at 0.1 m/N, labels in N."""
    model = _hale()
    sim = Transient(model)
    tip, mid = model.stations["tip"].node, model.stations["mid"].node
    loads = [[(tip, [0.0, 0.0, 3.0], False), (mid, [0.0, 4.0, 0.0], False)], [],
             [(tip, [0.0, 0.0, -7.0], False)]]
    path = tmp_path / "batched.rrd"
    m = RerunMirror(model, "save", path=str(path))
    m.log_batch([MirrorFrame(0.01 * (k + 1), sim.H, sim.eps, point_loads=pl)
                 for k, pl in enumerate(loads)])
    m.close()
    _, values, times = read_rrd(path)
    vecs = [np.array(v) for v in values["/world/loads:Arrows3D:vectors"] if v]
    t = [_seconds(x) for x, v in zip(times["/world/loads:Arrows3D:vectors"],
                                     values["/world/loads:Arrows3D:vectors"]) if v]
    assert t == [pytest.approx(0.01), pytest.approx(0.03)]
    np.testing.assert_allclose(vecs[0], [[0, 0, 0.3], [0, 0.4, 0]], atol=1e-7)
    np.testing.assert_allclose(vecs[1], [[0, 0, -0.7]], atol=1e-7)
    labels = [lab for lab in values["/world/loads:Arrows3D:labels"] if lab]
    assert labels == [["3 N", "4 N"], ["7 N"]]
    assert [_seconds(x) for x in times["/world/loads:Clear:is_recursive"]] == [
        pytest.approx(0.02)]


def test_series_names_units_and_gradient(tmp_path):
    """Element series named by arc length with the unit, coloured root to
    tip along a gradient (the green channel of the viridis-like map grows
    monotonically), five stations visible by default; extension and gauges
    in microstrain: the logged values are 1e6 times the strains."""
    model = _hale()
    names = [g.name for g in model.gauges]
    sim = Transient(model)
    path = tmp_path / "units.rrd"
    m = RerunMirror(model, "save", path=str(path), gauge_names=names)
    g = np.array([1e-4, -1e-4, 2e-5, -2e-5, 5e-5])
    eps = sim.eps.copy()
    eps[:, 0] = 3e-6
    m.log(MirrorFrame(0.01, sim.H, eps, g))
    m.close()
    _, values, _ = read_rrd(path)
    ky = values["/strain/k_y:SeriesLines:names"][0]
    assert ky[0] == "s=0.5 m [1/m]" and ky[-1] == "s=15.5 m [1/m]" and len(ky) == 16
    assert values["/strain/eps_x:SeriesLines:names"][0][3] == "s=3.5 m [µε]"
    assert values["/gauges:SeriesLines:names"][0] == [f"{n} [µε]" for n in names]
    col = np.array(values["/strain/k_y:SeriesLines:colors"][0], dtype=np.int64)
    green = (col >> 16) & 255
    assert np.all(np.diff(green) > 0)
    vis = values["/strain/k_y:SeriesLines:visible_series"][0]
    assert sum(vis) == 5 and vis[0] and vis[-1]
    np.testing.assert_allclose(values["/strain/eps_x:Scalars:scalars"][-1], 3.0, rtol=1e-9)
    np.testing.assert_allclose(values["/gauges:Scalars:scalars"][-1], 1e6 * g, rtol=1e-9)


def test_frames_at_stations_short_or_all(tmp_path):
    """Node frames: by default three arrows per station (4 on the default
    wing), 0.4 chord long; ``frames='all'``: three per node; both interfaces
    of the node (submit via the worker, close) unchanged."""
    model = _hale()
    sim = Transient(model)
    for frames, count in (("stations", 3 * len(model.stations)), ("all", 3 * model.n_nodes)):
        path = tmp_path / f"frames_{frames}.rrd"
        m = RerunMirror(model, "save", path=str(path), frames=frames)
        m.start_worker(max_queue=10)
        for k in range(3):
            m.submit(MirrorFrame(0.01 * (k + 1), sim.H, sim.eps))
        m.close()
        assert m.errors == [] and m.dropped == 0
        _, values, _ = read_rrd(path)
        vec = np.array(values["/world/frames:Arrows3D:vectors"][-1])
        assert vec.shape == (count, 3)
        np.testing.assert_allclose(np.linalg.norm(vec, axis=1), 0.4, rtol=1e-6)
    with pytest.raises(ValueError):
        RerunMirror(model, "save", path=str(tmp_path / "x.rrd"), frames="some")
