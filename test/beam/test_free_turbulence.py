"""Continuous turbulence frozen in the world in free flight (issue 17;
docs/theory/gusts.md Sec. 4): a load file's Dryden/von Karman record is
mapped to a spatial series along the flight direction (x = V t, Taylor's
frozen turbulence) and sampled at each strip's world position.

References: Taylor's hypothesis itself (a frozen field met by two points a
distance d apart along the path at speed V is the same series delayed by
d / V: exact for the piecewise-linear record, checked to round-off); the
prescribed-motion generator of aero/gust.py (the same seed gives the same
series at the reference point, so the same variance, to round-off); the
record's statistics themselves are test/beam/test_gust.py's."""

import dataclasses
import pathlib

import numpy as np

from strainbeam_ros.formats.model_file import load_model

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"
FREE = CONFIG / "hale_aircraft_free.yaml"
SEED = 7


def _quasi(m):
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="quasi_steady") for s in m.aero.surfaces))
    return m


def _trimmed(speed=25.0):
    from strainbeam_ros.aero.trim import trim
    from strainbeam_ros.beam.transient import Transient
    m = _quasi(load_model(FREE))
    r = trim(m, speed, controls=["elevator"])
    sim = Transient(m)
    return m, r, r.apply(sim)


def _load_file(tmp_path, m, kind="dryden", duration=8.0):
    from strainbeam_ros.formats.load_file import load_loads
    p = tmp_path / "turb.yaml"
    p.write_text(f"gusts:\n  - {{type: {kind}, sigma: 1.5, length_scale: 60.0, seed: {SEED},"
                 f" duration: {duration}, dt: 0.01, start: 0.0}}\n")
    return load_loads(p, m)


def _strip(m, aero, member):
    """Index of the strip of ``member`` nearest its root."""
    idx = [i for i, n in enumerate(aero.nodes)
           if m.members[m.node_member[n]].name == member]
    return min(idx, key=lambda i: m.node_s[aero.nodes[i]])


def test_tail_meets_what_the_wing_met_delayed_by_distance_over_speed(tmp_path):
    """The tail root strip's gust series is the wing root strip's delayed
    by their distance along the flight direction over the airspeed (exact
    sample shift, to round-off), and the free transient flies through it."""
    m, r, sim = _trimmed()
    # in effect now: the state is the reset's (the anchor)
    sim.apply_inputs_now(loads=_load_file(tmp_path, m))
    aero = sim.aero
    H = sim.H
    iw, it = _strip(m, aero, "wing_right"), _strip(m, aero, "tail_right")
    f = sim.flight
    R = f.rotation
    va = R @ f.velocity
    V = float(np.linalg.norm(va))
    pw, pt = H[aero.nodes[iw], 0], H[aero.nodes[it], 0]
    delay = float((R @ (pw - pt)) @ va) / V / V          # the tail is behind: > 0
    assert delay > 0.1                                   # the tail arm over 25 m/s
    t = np.linspace(1.0, 6.0, 401)
    vw = np.array([sim._gust(tk - delay, H)[0][iw] for tk in t])
    vt = np.array([sim._gust(tk, H)[0][it] for tk in t])
    assert np.abs(vw[:, 2]).max() > 0.5                  # a real signal (sigma 1.5 m/s)
    np.testing.assert_allclose(vt, vw, rtol=0, atol=1e-12)
    # and not the same at zero delay (the test can fail)
    v0 = np.array([sim._gust(tk, H)[0][iw] for tk in t])
    assert np.abs(v0 - vt).max() > 0.1
    w0 = f.velocity[2]
    for _ in range(20):
        sim.step(0.005)
    assert np.all(np.isfinite(sim.q)) and abs(sim.flight.velocity[2] - w0) > 1e-5


def test_same_seed_same_series_and_variance_as_prescribed_motion(tmp_path):
    """At the file's freestream the series a strip meets in free flight
    (straight path, each strip at its own arrival time) is the
    prescribed-motion generator's for the same seed, to round-off, so its
    variance is the same (the record's own statistics against sigma^2 are
    test/beam/test_gust.py's)."""
    from strainbeam_ros.beam.transient import Transient
    m, r, sim = _trimmed()
    V = float(np.linalg.norm(m.aero.freestream))
    loads = _load_file(tmp_path, m, duration=60.0)
    sim.apply_inputs_now(loads=loads)
    H = sim.H
    t = np.arange(0.5, 55.0, 0.01)
    pm = load_model(CONFIG / "hale_aircraft.yaml")
    pre = Transient(pm).set_inputs(loads=_load_file(tmp_path, pm, duration=60.0))
    pre.step(0.001)
    Hp = pre.H
    aero_p = pre.aero
    iw = _strip(m, sim.aero, "wing_right")
    ip = _strip(pm, aero_p, "wing_right")
    # the free strip is where the prescribed one is, up to the trim's deformation:
    # compare each with the record at its own arrival time instead
    g = loads.gusts[0]
    R = sim.flight.rotation
    e = R @ sim.flight.velocity / V
    # arrival delay of the free strip relative to the reference point (Sec. 4)
    d_free = -float((R @ H[sim.aero.nodes[iw], 0]) @ e) / V
    d_pre = float(g.delays(Hp[aero_p.nodes[ip], 0][None], aero_p.V_inf)[0][0])
    vf = np.array([sim._gust(tk + d_free, H)[0][iw, 2] for tk in t])
    vp = np.array([pre._gust(tk + d_pre, Hp)[0][ip, 2] for tk in t])
    assert abs(V - 25.0) < 1e-12 and np.std(vp) > 0.5
    np.testing.assert_allclose(vf, vp, rtol=0, atol=1e-11)
    assert abs(np.var(vf) - np.var(vp)) <= 1e-9 * np.var(vp)


def test_other_speed_keeps_the_spatial_scale(tmp_path):
    """Trimmed at another speed than the file's freestream the record is
    regenerated for T = L / V with the same seed: the spatial series is the
    one of the prescribed generator built for that airspeed (x = V t)."""
    from strainbeam_ros.aero.gust import Turbulence
    m, r, sim = _trimmed(speed=30.0)
    loads = _load_file(tmp_path, m)
    sim.apply_inputs_now(loads=loads)
    f = sim.flight
    va = f.rotation @ f.velocity
    V = float(np.linalg.norm(va))
    field = loads.gusts[0].in_world(f.position, f.rotation, va, 0.0)
    # the stepper's field is this one (same samples where the strips are)
    H = sim.H
    pw = f.position + H[sim.aero.nodes, 0] @ f.rotation.T
    np.testing.assert_allclose(sim._gust(2.0, H)[0] @ f.rotation.T,
                               field(2.0, pw + va * 2.0)[0], rtol=0, atol=1e-12)
    ref = Turbulence("dryden", 1.5, 60.0, SEED, V, 8.0, 0.01)
    np.testing.assert_allclose(field.w, ref.w, rtol=0, atol=1e-14)
    np.testing.assert_allclose(field.x, ref.t * V, rtol=1e-15, atol=0)
    assert abs(V - 30.0) < 0.05 and not np.allclose(field.w, loads.gusts[0].w)
