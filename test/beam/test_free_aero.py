"""Air loads of the free aircraft (issue 17, docs/theory/flight-dynamics.md):
one flap name on several surfaces with a per-surface sign, the steady wind
input and gusts fixed in the world and convected past the aircraft.

References: the shared-flap tables are checked against the model with one
name per surface (the same strip formulas, docs/theory/aerodynamics.md Sec.
6), so the only new thing tested is the mapping; the convection against the
closed-form arrival time x / V of a frozen field (Taylor's hypothesis,
docs/theory/gusts.md)."""

import copy
import dataclasses
import pathlib

import numpy as np
import pytest

from strainbeam_ros.aero.strips import AeroModel
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.formats.model_file import load_model

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"


def hale(shared=True):
    """config/hale_aircraft.yaml; ``shared``: the elevator one name on both
    tail halves, the aileron one name on both wings with sign -1 on the left."""
    m = load_model(CONFIG / "hale_aircraft.yaml")
    if shared:
        surfs = []
        for s in m.aero.surfaces:
            f = s.flaps[0]
            name = "aileron" if "aileron" in f.name else "elevator"
            sign = -1.0 if f.name == "aileron_left" else 1.0
            surfs.append(dataclasses.replace(s, flaps=(dataclasses.replace(
                f, name=name, sign=sign),)))
        m.aero = dataclasses.replace(m.aero, surfaces=tuple(surfs))
    return m


def test_one_flap_name_moves_every_surface_with_its_sign():
    """The shared elevator (sign +1 on both tail halves) gives the strip
    tables of the two separate elevators deflected together; the shared
    aileron (sign -1 on the left wing) those of right +d, left -d.  The
    antisymmetric deflection of the mirror-symmetric aircraft adds no lift
    and no pitching moment (to round-off) and rolls it; the symmetric one
    no rolling or yawing moment."""
    sep, sh = AeroModel(hale(False)), AeroModel(hale(True))
    assert sh.flap_names == ["aileron", "elevator"]
    i = {n: k for k, n in enumerate(sep.flap_names)}
    np.testing.assert_array_equal(sh.cl_delta[:, 1], sep.cl_delta[:, i["elevator_right"]]
                                  + sep.cl_delta[:, i["elevator_left"]])
    np.testing.assert_array_equal(sh.cm_delta[:, 0], sep.cm_delta[:, i["aileron_right"]]
                                  - sep.cm_delta[:, i["aileron_left"]])
    m = hale(True)
    sys = BeamSystem(m)
    st = sys.kin.evaluate(m.eps0, order=0)
    H = st.H[sys.aero.nodes]

    def wrench(delta):
        f, _ = sys.aero.strip_loads(H, delta=np.asarray(delta, float), steady=True)
        F = f[:, 0].sum(0)
        M = np.cross(H[:, 0], f[:, 0]).sum(0)
        return F, M

    F0, M0 = wrench([0.0, 0.0])
    Fa, Ma = wrench([0.05, 0.0])
    Fe, Me = wrench([0.0, 0.05])
    dFa, dMa, dFe, dMe = Fa - F0, Ma - M0, Fe - F0, Me - M0
    scale = abs(dFe[2]) + abs(dMa[0])
    assert dFe[2] > 0 and abs(dMa[0]) > 1.0            # elevator lifts, aileron rolls
    assert abs(dFa[2]) < 1e-12 * scale and abs(dMa[1]) < 1e-11 * scale
    assert abs(dMe[0]) < 1e-12 * scale and abs(dMe[2]) < 1e-12 * scale
    # the right aileron down lifts the right (-y) wing: M_x = y F_z < 0
    assert dMa[0] < 0


def test_file_shares_a_flap_name_with_a_sign(tmp_path):
    """The model file says it as ``sign: -1`` under the same name; a name
    twice on one surface or a sign other than +-1 is refused by key."""
    import yaml
    raw = yaml.safe_load((CONFIG / "hale_aircraft.yaml").read_text())
    for s in raw["aero"]["surfaces"]:
        f = s["flaps"][0]
        if "aileron" in f["name"]:
            f["sign"] = -1 if f["name"] == "aileron_left" else 1
            f["name"] = "aileron"
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(raw))
    m = load_model(p)
    a = AeroModel(m)
    assert a.flap_names == ["aileron", "elevator_right", "elevator_left"]
    ref = AeroModel(hale(True))
    np.testing.assert_array_equal(a.cl_delta[:, 0], ref.cl_delta[:, 0])
    bad = copy.deepcopy(raw)
    bad["aero"]["surfaces"][1]["flaps"][0]["sign"] = 2
    p.write_text(yaml.safe_dump(bad))
    with pytest.raises(Exception, match=r"aero\.surfaces\[1\]\.flaps\[0\]\.sign.*\+1 or -1"):
        load_model(p)
    bad = copy.deepcopy(raw)
    bad["aero"]["surfaces"][0]["flaps"].append(dict(bad["aero"]["surfaces"][0]["flaps"][0]))
    p.write_text(yaml.safe_dump(bad))
    with pytest.raises(Exception, match=r"aero\.surfaces\[0\]\.flaps\[1\]\.name.*duplicate"):
        load_model(p)


def test_shared_flap_is_one_linear_input():
    """The linearization has one flap column per name (the input moves all
    its surfaces): B_delta of the shared aileron is the right aileron's
    column minus the left's."""
    sep, sh = hale(False), hale(True)
    out = {}
    for key, m in (("sep", sep), ("sh", sh)):
        sys = BeamSystem(m)
        st = sys.kin.evaluate(m.eps0, order=2)
        out[key] = (sys.aero.linear_blocks(st), sys.aero.flap_names)
    (bs, ns), (bh, nh) = out["sep"], out["sh"]
    col = {n: bs["B_delta"][:, k] for k, n in enumerate(ns)}
    np.testing.assert_allclose(bh["B_delta"][:, nh.index("aileron")],
                               col["aileron_right"] - col["aileron_left"], rtol=0,
                               atol=1e-12 * np.abs(bs["B_delta"]).max())


# ---------------------------------------------------------------- free flight

FREE = CONFIG / "hale_aircraft_free.yaml"
_PEAK = {}


def quasi(m):
    """The aircraft with quasi-steady strips on every surface."""
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="quasi_steady") for s in m.aero.surfaces))
    return m


def unsteady(m):
    """The aircraft with Peters inflow (8 states per strip) on every surface."""
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="unsteady") for s in m.aero.surfaces))
    return m


def trimmed_sim(wind=None, inflow=False):
    from strainbeam_ros.aero.trim import trim
    from strainbeam_ros.beam.transient import Transient
    m = load_model(FREE)
    m = unsteady(m) if inflow else quasi(m)
    r = trim(m, 25.0, controls=["elevator"], wind=wind)
    sim = Transient(m)
    if wind is not None:
        sim.set_inputs(wind=wind)
    return m, r, r.apply(sim)


@pytest.mark.parametrize("inflow", [False, True])
def test_trimmed_aircraft_flies_straight_and_level(inflow):
    """The trim (a static solution balanced through the root wrenches) is
    an equilibrium of the free-flight dynamics (the monolithic step with
    the strips seeing the body state; quasi-steady strips, and Peters
    inflow starting from its steady states): the consistent accelerations
    at the start vanish (1e-8 m/s^2; the trim's balances close to 1e-12 of
    the weight) and after 1 s at dt 5 ms the body velocity and attitude are
    unchanged (1e-8) while B moved 25 m along the flight path."""
    m, r, sim = trimmed_sim(inflow=inflow)
    f0 = sim.flight
    assert np.abs(f0.acceleration).max() < 1e-8 and np.abs(f0.angular_acceleration).max() < 1e-8
    for _ in range(200):
        sim.step(0.005)
    f = sim.flight
    np.testing.assert_allclose(f.velocity, f0.velocity, atol=1e-8)
    np.testing.assert_allclose(f.angular_velocity, 0.0, atol=1e-8)
    np.testing.assert_allclose(f.quaternion, f0.quaternion, atol=1e-8)
    np.testing.assert_allclose(f.position, [25.0, 0.0, 20000.0], atol=1e-7)


def test_steady_wind_is_galilean():
    """A steady wind W moves the air: the aircraft trimmed in it has the
    same attitude, controls and shape, its world velocity shifted by W
    (the strips see wind minus body velocity, docs/theory/flight-dynamics.md
    Sec. 3), and the free step keeps it in equilibrium; in prescribed
    motion the wind adds to the freestream (the static solution of
    freestream V + W equals that of V with wind W)."""
    W = np.array([3.0, -2.0, 0.5])
    m, r0, _ = trimmed_sim()
    m, r, sim = trimmed_sim(W)
    assert r.pitch == pytest.approx(r0.pitch, abs=1e-12)
    assert r.controls["elevator"] == pytest.approx(r0.controls["elevator"], abs=1e-12)
    R = r.flight.rotation
    np.testing.assert_allclose(r.flight.velocity, r0.flight.velocity + R.T @ W, atol=1e-12)
    f0 = sim.flight
    assert np.abs(f0.acceleration).max() < 1e-8 and np.abs(f0.angular_acceleration).max() < 1e-8
    for _ in range(20):
        sim.step(0.005)
    np.testing.assert_allclose(sim.flight.velocity, f0.velocity, atol=1e-8)
    # prescribed motion
    from strainbeam_ros.aero.strips import AirData
    from strainbeam_ros.beam.transient import Transient
    pm = load_model(CONFIG / "hale_aircraft.yaml")
    Wp = np.array([0.0, 0.0, 1.0])
    s1 = Transient(pm)
    s1.set_inputs(wind=Wp)
    a = s1.solve_static()
    s2 = Transient(pm)
    s2.set_inputs(air=AirData(np.asarray(pm.aero.freestream) + Wp, pm.aero.air_density))
    b = s2.solve_static()
    np.testing.assert_allclose(a.eps, b.eps, rtol=0, atol=1e-12 * np.abs(b.eps).max())
    with pytest.raises(ValueError, match="wind must be 3 finite numbers"):
        s1.set_inputs(wind=[1.0, np.nan, 0.0])


def test_world_gust_is_convected_past_the_aircraft():
    """A 1-cosine gust fixed in the world (frozen in the air): in
    prescribed motion it equals the load-file gust convected at the
    freestream (aero/gust.py OneMinusCosine with start x0 / V, the closed
    form x = V (t - t_i) of docs/theory/gusts.md) to round-off, velocity and
    rate; in free flight the wing (x = 0) meets it 10 m / 25 m/s = 0.4 s
    before the tail (x = -10 m)."""
    from strainbeam_ros.aero.gust import OneMinusCosine, WorldOneMinusCosine
    from strainbeam_ros.beam.transient import Transient
    pm = load_model(CONFIG / "hale_aircraft.yaml")
    x0, L, w0 = 5.0, 8.0, 1.5
    a = Transient(pm).set_inputs(gust=WorldOneMinusCosine(L, w0, origin=(x0, 0, 0)))
    from strainbeam_ros.beam.loads import LoadSet
    b = Transient(pm).set_inputs(loads=LoadSet(gusts=[OneMinusCosine(L, w0, start=x0 / 25.0)]))
    a.step(1e-4)
    b.step(1e-4)
    H = a.H
    for t in np.linspace(0.0, 1.2, 49):
        (va, ra), (vb, rb) = a._gust(t, H), b._gust(t, H)
        np.testing.assert_allclose(va, vb, rtol=0, atol=1e-13)
        np.testing.assert_allclose(ra, rb, rtol=0, atol=1e-12)
    m, r, sim = trimmed_sim()
    sim.set_inputs(gust=WorldOneMinusCosine(10.0, 1.0, origin=(5.0, 0, 0)))
    sim.step(0.005)
    aero = sim.aero
    wing = np.isin(aero.nodes, m.member_nodes("wing_right"))
    tail = np.isin(aero.nodes, m.member_nodes("tail_right"))
    # wing root at s = 25 t - 5: the gust peak (s = 5) at t = 0.4 s; the tail then at s = -5
    vg, _ = sim._gust(0.4, sim.H)
    R = sim.flight.rotation
    vw = vg @ R.T                                  # back to the world
    assert abs(vw[wing][0, 2] - 1.0) < 1e-3        # root strip at the peak (attitude ~0.012)
    assert np.all(vw[tail] == 0.0)
    vg, _ = sim._gust(0.8, sim.H)
    assert abs((vg @ R.T)[tail][0, 2] - 1.0) < 1e-2 and np.all((vg @ R.T)[wing] == 0.0)


@pytest.mark.parametrize("inflow", [False, True])
def test_symmetric_aircraft_stays_symmetric_in_a_symmetric_gust(inflow):
    """The mirror-symmetric aircraft (x-z plane) flying into a vertical
    1-cosine gust: the lateral motion (side velocity, roll and yaw rates,
    the quaternion's x and z parts) stays zero to round-off (1e-12 of the
    longitudinal response) and the tips stay mirror images, while the gust
    moves the aircraft (heave and pitch rates of order 0.1); with Peters
    inflow the lag of the circulatory lift (Wagner, Kuessner) makes the
    heave response smaller than the quasi-steady strips'."""
    from strainbeam_ros.aero.gust import WorldOneMinusCosine
    m, r, sim = trimmed_sim(inflow=inflow)
    sim.set_inputs(gust=WorldOneMinusCosine(10.0, 1.0, origin=(5.0, 0, 0)))
    lat, lon = 0.0, 0.0
    for _ in range(160):
        sim.step(0.005)
        f = sim.flight
        lat = max(lat, abs(f.velocity[1]), abs(f.angular_velocity[0]),
                  abs(f.angular_velocity[2]), abs(f.quaternion[1]), abs(f.quaternion[3]))
        lon = max(lon, abs(f.velocity[2] - r.flight.velocity[2]), abs(f.angular_velocity[1]))
    assert lon > 0.01
    assert lat < 1e-12 * max(lon, 1.0)
    _PEAK[inflow] = lon
    if len(_PEAK) == 2:
        assert _PEAK[True] < 0.9 * _PEAK[False]
    H = sim.H
    pr = H[m.stations["right_tip"].node, 0]
    pl = H[m.stations["left_tip"].node, 0]
    np.testing.assert_allclose(pl, pr * [1, -1, 1], rtol=0, atol=1e-12 * np.abs(pr).max())


def test_load_file_gust_is_frozen_in_the_air_in_free_flight():
    """A load set's 1-cosine gust in free flight becomes a field frozen in
    the air, placed so that its front meets the reference point at
    ``start`` on the straight path from the last reset: the same strip
    gusts (to round-off) as the explicit world gust of that placement;
    the transient runs from it (the load file's route)."""
    from strainbeam_ros.aero.gust import OneMinusCosine, WorldOneMinusCosine
    from strainbeam_ros.beam.loads import LoadSet
    m, r, sim = trimmed_sim()
    sim.set_inputs(loads=LoadSet(gusts=[OneMinusCosine(10.0, 1.0, start=0.2)]))
    sim.step(0.005)
    f = sim.flight
    R = f.rotation
    va = R @ r.flight.velocity                       # world velocity of the trim
    ref = WorldOneMinusCosine(10.0, 1.0, origin=r.flight.position + va * 0.2,
                              axis=va / np.linalg.norm(va),
                              direction=R @ np.array([0.0, 0.0, 1.0]))
    other = Transient_like(m, r, ref)
    for t in (0.19, 0.25, 0.4, 0.6):
        va_, _ = sim._gust(t, sim.H)
        vb_, _ = other._gust(t, sim.H)
        np.testing.assert_allclose(va_, vb_, rtol=0, atol=1e-13)
    assert np.abs(sim._gust(0.4, sim.H)[0]).max() > 0.5


def Transient_like(m, r, field):
    from strainbeam_ros.beam.transient import Transient
    sim = Transient(m)
    r.apply(sim)
    sim.set_inputs(gust=field)
    sim.step(0.005)
    return sim


def test_load_file_thrust_schedule(tmp_path):
    """A load file's ``thrust`` schedule adds to the held thrust: a step
    of +5 N from t = 0 flies the same (to round-off) as the held input
    raised by 5 N, and the aircraft speeds up; a thruster the body does not
    have is refused by key."""
    from strainbeam_ros.formats.load_file import load_loads
    p = tmp_path / "thrust.yaml"
    p.write_text("thrust: [{name: prop, force: 5.0, signal: {type: step, t0: 0.0}}]\n")
    m, r, a = trimmed_sim()
    a.set_inputs(loads=load_loads(p, m))
    _, _, b = trimmed_sim()
    b.set_inputs(thrust={"prop": r.thrust["prop"] + 5.0})
    for _ in range(40):
        a.step(0.005)
        b.step(0.005)
    np.testing.assert_allclose(a.flight.velocity, b.flight.velocity, rtol=0, atol=1e-12)
    assert a.flight.velocity[0] > r.flight.velocity[0] + 1e-3
    p.write_text("thrust: [{name: jet, force: 5.0}]\n")
    with pytest.raises(Exception, match=r"thrust\[0\]\.name.*jet"):
        load_loads(p, m)


def test_iteration_matrix_carries_the_air_loads_derivatives(monkeypatch):
    """The free step's iteration matrix with air loads (beam/free_inflow.py
    air_blocks: the strips' node Jacobians along the consistent strain
    increments, central differences along the body increments) against
    forward differences of the whole residual at fixed inflow states
    ('fd'), at a perturbed iterate of the gust-free trimmed HALE aircraft
    with Peters inflow: the body columns and the body block to 1e-5 of the
    block (the differences' accuracy), the strain block and the body rows'
    strain columns to 1e-4 (what the structural step also leaves out: the
    strain derivative of J at fixed node rates; measured 1e-6 and 3e-5).
    Without the air terms the body columns and the strain block miss by
    ten times more than that (asserted, so the comparison can fail)."""
    from strainbeam_ros.beam import free_inflow, free_step as fsm
    m, r, sim = trimmed_sim(inflow=True)
    for _ in range(3):
        sim.step(0.005)
    s, h = sim.state, 0.005
    fs = s.flight
    am, af, gamma, bn = sim.am, sim.af, sim.gamma, sim.beta
    cb = h * gamma * (1 - af) / (1 - am)
    bp, gp = (1 - am) / (bn * h * h * (1 - af)), gamma / (bn * h)
    q, v, qdd = s.q + 1e-4, s.v + 1e-3, s.qdd
    beta, betad = fs.beta + 0.01, fs.betad + 0.1
    z, _ = sim.free.advance(fs, beta, h)
    mu = s.mu + 0.01
    mats = {}
    for meth in ("analytic", "fd"):
        _, R0, _ = fsm.residual(sim, q, v, qdd, beta, betad, z, s.t + h, mu)
        mats[meth] = fsm.iteration_matrix(sim, fs, q, v, qdd, beta, betad, z, R0, s.t + h, h,
                                          bp, gp, cb, meth, mu=mu)
    monkeypatch.setattr(free_inflow, "air_blocks", lambda *a: None)
    _, R0, _ = fsm.residual(sim, q, v, qdd, beta, betad, z, s.t + h, mu)
    bare = fsm.iteration_matrix(sim, fs, q, v, qdd, beta, betad, z, R0, s.t + h, h, bp, gp, cb,
                                "analytic", mu=mu)
    A, F = mats["analytic"], mats["fd"]
    ns = sim.sys.ns
    for sl, tol in ((np.s_[:ns, ns:], 1e-5), (np.s_[ns:, ns:], 1e-5), (np.s_[:ns, :ns], 1e-4),
                    (np.s_[ns:, :ns], 1e-4)):
        scale = np.abs(F[sl]).max()
        assert np.abs(A[sl] - F[sl]).max() < tol * scale
        if sl != np.s_[ns:, ns:]:
            assert np.abs(bare[sl] - F[sl]).max() > 10 * tol * scale
