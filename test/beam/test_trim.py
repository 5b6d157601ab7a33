"""Trim of the flexible aircraft (strainbeam_ros/aero/trim.py,
docs/theory/flight-dynamics.md Secs. 1-2).

References:
* a rigid aircraft with the same strip theory, written here independently
  of the solver: per surface the steady strip loads of
  docs/theory/aerodynamics.md Sec. 2 at the common local angle (lift
  q c cl_alpha (alpha + i) + q c cl_delta delta normal to the air, drag
  q c cd0 along it, moment q c^2 (cm0 + cm_delta delta) + (c/4) x normal
  force about the beam line at mid chord), summed over spans, with the
  weights and the thrust; the three longitudinal balances solved by
  scipy.optimize.fsolve.  The stiff aircraft (every stiffness x 1e6)
  twists by ~1e-7 rad, 1e-5 of its angle of attack, hence rtol 1e-4;
  Members are straight and uniform: mass at mid span (the fin's weight
  has a lever arm 1.25 m above B's x axis once pitched);
* the balances checked by a second path: the strip forces of the trimmed
  shape (AeroModel.distribution) plus weights plus thrust, not the root
  wrenches the solver balances;
* the flight-path kinematics: pitch = alpha + gamma in a straight climb,
  turn rate g tan(phi) / V in a coordinated turn (any flight-mechanics
  text, e.g. Etkin & Reid 1996 Sec. 4.4).
"""

import dataclasses
import json
import math
import pathlib

import numpy as np
import pytest
from scipy.optimize import fsolve

from strainbeam_ros.aero.trim import load_state, trim
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.formats.model_file import load_model

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"
FREE = CONFIG / "hale_aircraft_free.yaml"


def quasi(m):
    """The model with quasi-steady strips on every surface (the references'
    strip theory; steady results are the same with Peters inflow)."""
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="quasi_steady") for s in m.aero.surfaces))
    return m


def stiff(model, factor=1e5, whole_elevator=True):
    """The aircraft with every stiffness times ``factor``, quasi-steady
    strips; the elevator on the whole tail span (so the reference needs no
    strip lumping)."""
    m = quasi(load_model(FREE) if model is None else model)
    for i, mem in enumerate(m.members):
        secs = tuple(dataclasses.replace(s, stiffness=np.asarray(s.stiffness) * factor)
                     for s in mem.sections)
        m.members[i] = dataclasses.replace(mem, sections=secs)
    if whole_elevator:
        surfs = []
        for s in m.aero.surfaces:
            if s.member.startswith("tail"):
                s = dataclasses.replace(s, flaps=(dataclasses.replace(s.flaps[0],
                                                                      s_range=(0.0, 2.5)),))
            surfs.append(s)
        m.aero = dataclasses.replace(m.aero, surfaces=tuple(surfs))
    return m.index()


def rigid_reference(model, V):
    """(alpha, elevator, thrust) of the rigid aircraft (module docstring).
    Geometry read from the file's numbers: wing roots at x = 0 with
    incidence i_w (the root axes), tail roots at x = -10, the fin at -10;
    masses from the sections and the body block."""
    rho = model.aero.air_density
    q = 0.5 * rho * V * V
    g = 9.81
    surf = {}
    for s in model.aero.surfaces:
        mem = model.members[model.member_index[s.member]]
        wy = np.asarray(mem.root_axes, float)[1]
        inc = math.atan2(wy[2], wy[0])
        c = mem.sections[0].chord
        surf[s.member] = dict(x=float(mem.root_position[0]), i=inc, c=c, span=mem.length,
                              cla=s.lift_slope, cd0=s.cd0, cm0=s.cm0,
                              fl=s.flaps[0] if s.flaps else None, fin=s.member == "fin")
    # (x, z, weight) of each straight uniform member at its mid span (the
    # fin's centroid is 1.25 m up: its weight has an arm in the pitched
    # aircraft) and of the body
    weights = []
    for mem in model.members:
        mid = np.asarray(mem.root_position, float) + 0.5 * mem.length * np.asarray(
            mem.root_axes, float)[0]
        weights.append((mid[0], mid[2], g * sum(sec.mass_per_length * d for sec, d in
                                                zip(mem.sections, mem.element_lengths))))
    weights.append((float(model.body.cg[0]), float(model.body.cg[2]), g * model.body.mass))
    W = sum(w for _, _, w in weights)

    def balances(x):
        alpha, de, T = x
        Fx = Fz = My = 0.0          # B axes; My nose up
        for name, s in surf.items():
            if s["fin"]:
                continue            # no sideslip: no load on the fin
            d = de if (s["fl"] is not None and s["fl"].name == "elevator") else 0.0
            cld = s["fl"].cl_delta if d else 0.0
            cmd = s["fl"].cm_delta if d else 0.0
            al = alpha + s["i"]
            L = q * s["c"] * (s["cla"] * al + cld * d) * s["span"]
            D = q * s["c"] * s["cd0"] * s["span"]
            fx = -D * math.cos(alpha) + L * math.sin(alpha)
            fz = D * math.sin(alpha) + L * math.cos(alpha)
            M = (q * s["c"] ** 2 * (s["cm0"] + cmd * d) * s["span"]
                 + 0.25 * s["c"] * (L * math.cos(al) + D * math.sin(al)))
            Fx += fx
            Fz += fz
            My += M + s["x"] * fz
        Fx += -W * math.sin(alpha) + T
        Fz += -W * math.cos(alpha)
        # weight (-W sin(alpha), 0, -W cos(alpha)) in B at (x, z): nose up x F_z - z F_x
        My += sum(-x * w * math.cos(alpha) + z * w * math.sin(alpha) for x, z, w in weights)
        return [Fx / W, Fz / W, My / W]

    sol, info, ok, msg = fsolve(balances, [0.02, 0.0, 1.0], xtol=1e-14, full_output=True)
    assert ok == 1, msg
    return sol


def test_stiff_aircraft_trim_matches_the_rigid_strip_theory_aircraft():
    """Level flight at 25 m/s: alpha, elevator and thrust of the stiff
    aircraft against the rigid reference (module docstring): the
    differences fall as 1/stiffness (x 1e5 -> x 1e6: ten times smaller,
    the flexible aircraft converging to the rigid one), and at x 1e6 they
    are below 1e-4 of each value."""
    diffs = []
    for factor in (1e5, 1e6):
        m = stiff(None, factor)
        r = trim(m, 25.0, controls=["elevator"])
        assert r.converged and r.residual["relative"] < 1e-9
        ref = rigid_reference(m, 25.0)
        got = np.array([r.alpha, r.controls["elevator"], r.thrust["prop"]])
        diffs.append(got - ref)
    a, de, T = ref
    assert a > 0 and T > 0
    np.testing.assert_allclose(got, ref, rtol=1e-4)
    ratio = diffs[0][:2] / diffs[1][:2]
    np.testing.assert_allclose(ratio, 10.0, rtol=0.05)
    assert r.pitch == pytest.approx(r.alpha, abs=1e-15)
    assert r.sideslip == 0.0


def _second_path(model, r):
    """Sum of every force on the trimmed aircraft (3,) [N, B]: the strip
    loads of the trimmed shape at the trim's air, the weights, the thrust."""
    from strainbeam_ros.aero.strips import AirData
    sys = BeamSystem(model)
    R = r.flight.rotation
    aero = sys.aero.with_air(AirData(-r.flight.velocity, model.aero.air_density),
                             r.controls)
    aero.body = dataclasses.replace(aero.body, angular_velocity=r.flight.angular_velocity)
    st = sys.kin.evaluate(r.eps.reshape(-1, 4), order=1)
    fs, _ = aero.distribution(st)
    F = fs[:, 0].sum(0)
    g_B = R.T @ np.asarray(model.gravity, float)
    m_tot = float(sys.Nw[:, 0].sum()) + model.body.mass
    F = F + m_tot * g_B
    for th in model.body.thrusters:
        F = F + r.thrust.get(th.name, 0.0) * np.asarray(th.direction)
    # minus the inertial force of the whole aircraft in the steady turn:
    # m a_0 + w x (w x S), S the first mass moment about B's origin (the
    # members' from their nodal mass weights on the rows of H, the body's)
    w = r.flight.angular_velocity
    a_B = np.cross(w, r.flight.velocity)
    S = np.einsum("nr,nrk->k", sys.Nw, st.H) + model.body.mass * np.asarray(model.body.cg)
    return F - m_tot * a_B - np.cross(w, np.cross(w, S)), m_tot * 9.81


@pytest.mark.parametrize("kw", [dict(), dict(climb_angle=0.05)])
def test_flexible_trim_balances_by_a_second_path(kw):
    """The flexible HALE aircraft (tip rising ~2 m) in level flight and a
    0.05 rad climb: the forces of the strips on the deformed shape,
    the weights and the thrust add up to zero (1e-8 of the weight; the
    solver balances the root wrenches instead); the climb pitches by
    alpha + gamma and needs W sin(gamma) more thrust, within the drag
    change of the changed lift (|dT - W sin gamma| < 2 % of it)."""
    m = load_model(FREE)
    r = trim(m, 25.0, controls=["elevator"], **kw)
    assert r.converged
    F, W = _second_path(m, r)
    assert np.abs(F).max() < 1e-8 * W
    tip = r.H[m.stations["right_tip"].node, 0]
    assert tip[2] > 1.0                  # a flexible wing: the tip rises
    if kw:
        g = kw["climb_angle"]
        assert r.pitch == pytest.approx(r.alpha + g, abs=1e-12)
        r0 = trim(m, 25.0, controls=["elevator"])
        dT = r.thrust["prop"] - r0.thrust["prop"]
        assert dT == pytest.approx(W * math.sin(g), rel=0.02)


def test_coordinated_turn_and_state_file(tmp_path):
    """A 0.05 rad banked turn at 25 m/s: the turn rate g tan(phi)/V, the
    six balances closed with alpha, sideslip, elevator, aileron, rudder and
    thrust (a square system), a second-path force balance (with the
    centripetal force), and the state file round trip."""
    m = load_model(FREE)
    r = trim(m, 25.0, bank=0.05, controls=["elevator", "aileron", "rudder"])
    assert r.converged and r.residual["relative"] < 1e-9
    assert r.turn_rate == pytest.approx(9.81 * math.tan(0.05) / 25.0, rel=1e-12)
    w_world = r.flight.rotation @ r.flight.angular_velocity
    np.testing.assert_allclose(w_world, [0, 0, -r.turn_rate], atol=1e-14)
    F, W = _second_path(m, r)
    assert np.abs(F).max() < 1e-8 * W
    p = r.save(tmp_path / "trim.yaml")
    d = json.loads(pathlib.Path(p).read_text())
    assert d["strainbeam_trim_state"] == 1
    s = load_state(p)
    np.testing.assert_array_equal(s.eps, r.eps)
    assert s.controls == r.controls and s.thrust == r.thrust
    np.testing.assert_allclose(s.flight.quaternion, r.flight.quaternion, rtol=0, atol=0)
    (tmp_path / "bad.yaml").write_text("{}")
    with pytest.raises(ValueError, match="bad.yaml.*not a strainbeam trim state"):
        load_state(tmp_path / "bad.yaml")


def test_unknown_names_are_refused():
    m = load_model(FREE)
    with pytest.raises(ValueError, match="unknown control 'flap'.*aileron, elevator, rudder"):
        trim(m, 25.0, controls=["flap"])
    with pytest.raises(ValueError, match="unknown thruster 'jet'.*prop"):
        trim(m, 25.0, thrusters=["jet"])


def test_ned_world_trims_the_same_aircraft():
    """The aircraft turned into FRD axes (a rotation by pi about x of every
    position and axis) in an NED world: the same alpha, pitch and thrust to
    round-off (the trim's frames, docs/theory/flight-dynamics.md Sec. 1),
    the body velocity's z mirrored; the elevator's sign flips because the
    strips' upper surface is the one toward +z_B (docs/theory/aerodynamics.md
    Sec. 1), which FRD turns over."""
    m = load_model(FREE)
    r = trim(m, 25.0, controls=["elevator"])
    T = np.diag([1.0, -1.0, -1.0])
    n = load_model(FREE)
    for i, mem in enumerate(n.members):
        n.members[i] = dataclasses.replace(mem, root_position=T @ mem.root_position,
                                           root_axes=mem.root_axes @ T.T)
    n.body = dataclasses.replace(n.body, cg=T @ n.body.cg, thrusters=tuple(
        dataclasses.replace(t, position=T @ t.position, direction=T @ t.direction)
        for t in n.body.thrusters))
    n.free_flight = dataclasses.replace(n.free_flight, world="NED")
    n.gravity = np.array([0.0, 0.0, 9.81])
    n.index()
    rn = trim(n, 25.0, controls=["elevator"])
    assert rn.converged
    assert rn.alpha == pytest.approx(r.alpha, rel=1e-10)
    assert rn.pitch == pytest.approx(r.pitch, rel=1e-10)
    assert rn.thrust["prop"] == pytest.approx(r.thrust["prop"], rel=1e-10)
    assert rn.controls["elevator"] == pytest.approx(-r.controls["elevator"], rel=1e-10)
    np.testing.assert_allclose(rn.flight.velocity, T @ r.flight.velocity, atol=1e-12)
    # nose up in NED: a positive rotation about y (FRD's right wing)
    assert rn.flight.quaternion[2] > 0 > r.flight.quaternion[2]
