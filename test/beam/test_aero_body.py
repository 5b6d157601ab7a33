"""Body motion in the air loads, and the flight outputs of aeroelastic models.

One stepper (beam/transient.py) integrates structure, inflow states and the
prescribed body motion; the body frame's rotation enters the strips' air
velocities (``w x p``, aero/strips.py) and the air loads enter the root
wrench (beam/outputs.py).

References (none of them written here):
* Strip theory of a rolling wing (e.g. Nelson, *Flight Stability and
  Automatic Control*, 2nd ed. 1998, Sec. 5.7, roll damping
  C_lp = -(C_L_alpha / 12) (1 + 3 lambda) / (1 + lambda), taper ratio
  lambda; Etkin & Reid, *Dynamics of Flight*, 3rd ed. 1996, Sec. 5.9).
  Derivation used here: a wing of span 2 s rolling at p about the flight
  direction sees at station y the extra normal velocity p y, so its
  local angle of attack changes by p y / V and its lift per unit span by
  q c a p y / V against the motion; the rolling moment is
  L_roll = -(q c a p / V) int_{-s}^{s} y^2 dy = -(2/3) q c a p s^3 / V.
  With C_l = L_roll / (q S b), S = 2 s c, b = 2 s and the rate
  p^ = p b / (2 V) = p s / V: C_lp = dC_l/dp^ = -a/6 for the rectangular
  wing (lambda = 1 in Nelson's formula).  One semispan, clamped at the
  symmetry plane, carries half of it: M_x = -q c a p s^3 / (3 V).
* Steady strip theory on a rigid wing: L' = q c a alpha, D' = q c cd0,
  M' = q c^2 cm0 + b (1/2 + a_T)(L' cos alpha + D' sin alpha) about the
  reference axis (Theodorsen's a_T), integrated in closed form.
* Equivalence of a uniform body acceleration a with a gravity -a (the
  d'Alembert principle; beam/body_motion.py); the air does not see B's
  linear acceleration (it sees the freestream), so it holds with aero on.
"""

import dataclasses
import math

import numpy as np
import pytest

from beams import member, section
from strainbeam_ros.aero.strips import AeroSpec, BodyVelocity, Surface
from strainbeam_ros.beam.body_motion import BodyMotion
from strainbeam_ros.beam.loads import LoadSet
from strainbeam_ros.beam.model import Model, Station
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.errors import ModelError


def pitched_axes(theta):
    """Right wing (span along -y), w_y forward, turned nose up by theta about w_x."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[0.0, -1.0, 0.0], [c, 0.0, s], [-s, 0.0, c]])


def wing(n=8, L=4.0, theta=0.0, stiff=1e6, chord=0.5, ref=0.4, V=20.0, rho=1.2,
         gravity=(0.0, 0.0, 0.0), **surf):
    """A right semispan clamped at the origin, freestream -V x_B."""
    sec = section(m=0.75, EA=1e9 * stiff, GJ=1e4 * stiff, EIy=2e4 * stiff, EIz=4e6 * stiff,
                  inertia=(0.1, 5e-4, 0.0995))
    sec = dataclasses.replace(sec, chord=chord, reference_axis=ref)
    m = Model([member("wing", n, L, sec, axes=pitched_axes(theta))],
              gravity=np.asarray(gravity, float),
              stations={"tip": Station("tip", "wing", L)})
    m.aero = AeroSpec(rho, (-V, 0.0, 0.0), (Surface("wing", **surf),))
    return m.index()


L, V, RHO, C, CLA = 4.0, 20.0, 1.2, 0.5, 6.0
Q = 0.5 * RHO * V * V


def _roll_moment_closed_form(p, n):
    """Continuous strip-theory moment of the semispan and its value with the
    solver's nodal lumping (trapezoidal over the 2 n node intervals, exact
    for the quadratic integrand up to the rule's error h^2 L / 6 on
    int_0^L y^2 dy = L^3 / 3, i.e. a relative h^2 / (2 L^2))."""
    cont = -Q * C * CLA * (p / V) * L ** 3 / 3
    h = L / (2 * n)
    return cont, cont * (1 + h * h / (2 * L * L))


@pytest.mark.parametrize("model", ["quasi_steady", "unsteady"])
def test_roll_damping_strip_theory(model):
    """A very stiff wing rolling steadily at p (body motion about +x_B, the
    flight direction): the static aeroelastic equilibrium's root moment
    about x is the strip-theory roll damping -q c a p L^3 / (3 V), C_lp =
    -a/6 (module docstring).  Tolerances: the lumping error is known in
    closed form (h^2 / (2 L^2): 0.78% at 4, 0.20% at 8 elements), so the
    moment must match the lumped closed form to 2e-6 (what is left: the
    nonlinearity of the strip angle, (p L / V)^2 = 1.6e-7, and the
    elastic deflection of the stiff wing, ~1e-8) and the continuous one
    with an error falling 4x per halving of h.  The transient started from
    that equilibrium stays on it (its residual holds the same rotation
    terms) and reports the same root wrench."""
    p = 0.002
    errs = []
    for n in (4, 8):
        m = wing(n=n, lift_slope=CLA, model=model)
        res = solve_static(m, LoadSet(body_motion=BodyMotion(angular_velocity=(p, 0, 0))))
        Mx = res.outputs.root_moment[0, 0]
        cont, lumped = _roll_moment_closed_form(p, n)
        assert Mx < 0                                   # damping: against the roll
        assert abs(Mx / lumped - 1) < 2e-6, (Mx, lumped)
        errs.append(Mx / cont - 1)
        # rolling coefficient of the full wing (twice the semispan)
        C_lp = (2 * Mx / (Q * (2 * L * C) * (2 * L))) / (p * L / V)
        assert abs(C_lp / (-CLA / 6) - 1) < 1.2 * h2(n)
    assert 3.9 < errs[0] / errs[1] < 4.1
    # transient from the rotating equilibrium: stays there
    m = wing(n=8, lift_slope=CLA, model=model)
    sim = Transient(m, LoadSet(body_motion=BodyMotion(angular_velocity=(p, 0, 0))),
                    tol=1e-10)
    st = sim.solve_static()
    Mx0 = st.outputs.root_moment[0, 0]
    np.testing.assert_allclose(sim.outputs().root_moment[0], st.outputs.root_moment[0],
                               rtol=1e-7, atol=1e-9 * abs(Mx0))
    for _ in range(10):
        sim.step(0.002)
    out = sim.outputs()
    assert abs(out.root_moment[0, 0] / Mx0 - 1) < 1e-6
    np.testing.assert_allclose(sim.eps, st.eps, rtol=0, atol=1e-9)


def h2(n):
    h = L / (2 * n)
    return h * h / (2 * L * L)


def test_roll_damping_builds_in_the_transient():
    """A stiff wing at rest whose body starts rolling at t = 0 (prescribed
    p, table with a 0.05 s ramp): with quasi-steady strips the root moment
    follows the strip-theory roll damping -q c a p(t) L^3 / (3 V) once the
    ramp is over (lumped closed form, tolerance 1e-6: the Newton tolerance
    and the stiff wing's deflection leave 5e-8; its inertial response to
    the ramp's rate change is damped out by rho_inf = 0 in a few steps).  Mid-ramp the root moment also holds the wing's
    inertial reaction to the roll acceleration p'; the same run without air
    (the model without 'aero') gives that part, and the difference is the
    roll damping at half the rate (linear in p) plus the flat plate's
    apparent mass (pi rho b^2 per unit span, Theodorsen's noncirculatory
    normal force for the plunge acceleration p' y of each strip: a moment
    -pi rho b^2 p' L^3 / 3, lumped like the damping).  Without the
    rotation in the air both would be zero: the mechanism that gives a
    rolling wing its damping.  Tolerance 1e-5 mid-ramp (1e-6 seen: the
    difference of two runs carries their vibration residue)."""
    p = 0.002
    m = wing(n=8, lift_slope=CLA, model="quasi_steady")
    dry = dataclasses.replace(m, aero=None).index()
    bm = BodyMotion(angular_velocity=[[0, 0, 0], [p, 0, 0]], t=[0.0, 0.05])
    sim = Transient(m, LoadSet(body_motion=bm), rho_inf=0.0, tol=1e-10)
    ref = Transient(dry, LoadSet(body_motion=bm), rho_inf=0.0, tol=1e-10)
    _, lumped = _roll_moment_closed_form(p, 8)
    seen_half = False
    for k in range(100):
        sim.step(0.001)
        ref.step(0.001)
        if abs(sim.t - 0.025) < 1e-9:
            Mx = sim.outputs().root_moment[0, 0] - ref.outputs().root_moment[0, 0]
            assert abs(ref.outputs().root_moment[0, 0]) > 0.1 * abs(lumped)  # inertia is there
            pdot = p / 0.05
            M_nc = -math.pi * RHO * (C / 2) ** 2 * pdot * lumped / (-Q * C * CLA * p / V)
            expect = 0.5 * lumped + M_nc
            assert abs(M_nc) > 0.1 * abs(expect)
            assert abs(Mx / expect - 1) < 1e-5, Mx / expect
            seen_half = True
    assert seen_half
    assert abs(sim.outputs().root_moment[0, 0] / lumped - 1) < 1e-6


def test_air_motion_combines_body_velocity_and_rotation():
    """AeroModel.air_motion: the strips see the BodyMotion's rotation on
    top of the BodyVelocity perturbation (the sink rate of test_aero),
    and with a rotation about the flight direction the apparent-mass
    origin acceleration -w x V_inf vanishes, so a steady roll adds no
    noncirculatory load at the beam line (the strips lie on the roll
    axis' normal plane: w x (w x p) is spanwise)."""
    m = wing(n=4, lift_slope=CLA)
    sys = BeamSystem(m)
    aero = sys.aero
    st = sys.kin.evaluate(m.eps0, order=1)
    bs = BodyMotion(angular_velocity=(0.01, 0, 0)).state(0.0, sys.g)
    aero.body = BodyVelocity(velocity=np.array([0.0, 0.0, -0.4]))
    air = aero.air_motion(bs)
    np.testing.assert_array_equal(air.angular_velocity, [0.01, 0, 0])
    np.testing.assert_array_equal(air.velocity, [0, 0, -0.4])
    _, _, d = aero.strip_loads(st.H[aero.nodes], steady=True, details=True, body=air)
    y = st.H[aero.nodes, 0, 1]
    np.testing.assert_allclose(d["U_P"], 0.4 - 0.01 * y, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d["normal_apparent"], 0.0, atol=1e-12)
    # no rotation: the perturbation alone, the same object
    assert aero.air_motion(None) is aero.body


def test_pullup_apparent_mass_cancels():
    """Theodorsen's noncirculatory normal force pi rho b^2 (h'' + V alpha'
    - b a alpha'') vanishes on a steady curved path at constant angle of
    attack (h'' = -V alpha', alpha'' = 0) with the reference at midchord:
    a body pitching at q with the freestream fixed in B is such a path, so
    the strips' apparent-mass load must be zero (it is 2 pi rho b^2 q V if
    B's centripetal acceleration q V were left out)."""
    m = wing(n=4, lift_slope=CLA, ref=0.5)
    sys = BeamSystem(m)
    aero = sys.aero
    st = sys.kin.evaluate(m.eps0, order=1)
    bs = BodyMotion(angular_velocity=(0, 0.05, 0)).state(0.0, sys.g)
    _, _, d = aero.strip_loads(st.H[aero.nodes], steady=True, details=True,
                               body=aero.air_motion(bs))
    np.testing.assert_allclose(d["normal_apparent"], 0.0, atol=1e-12)
    # and the pitch rate shows in the circulation (b (1/2 - a) omega term)
    np.testing.assert_allclose(np.abs(d["omega"]), 0.05, rtol=1e-12)


def test_body_acceleration_equals_gravity_with_aero():
    """d'Alembert: a uniform body acceleration a loads the structure as a
    gravity -a, and the air sees neither (it sees the freestream), so a
    flexible aeroelastic wing at incidence gives the same static
    equilibrium and the same transient (unsteady strips, inflow states)
    under gravity G as under no gravity and body acceleration -G, to
    round-off (1e-11 of the strain: the Newton tolerance is 1e-12, with
    enough iterations that neither run falls back to substeps on the first,
    impulsively loaded step)."""
    G = np.array([0.0, 0.0, -9.81])
    a = wing(n=6, theta=0.04, stiff=1.0, lift_slope=CLA, gravity=G)
    b = wing(n=6, theta=0.04, stiff=1.0, lift_slope=CLA)
    lb = LoadSet(body_motion=BodyMotion(linear_acceleration=-G))
    ra, rb = solve_static(a, LoadSet()), solve_static(b, lb)
    np.testing.assert_allclose(ra.eps, rb.eps, rtol=0, atol=1e-11 * np.abs(ra.eps).max())
    np.testing.assert_allclose(ra.outputs.root_force, rb.outputs.root_force, rtol=1e-9)
    sa = Transient(a, LoadSet(), tol=1e-12, max_iter=40)
    sb = Transient(b, lb, tol=1e-12, max_iter=40)
    assert sa.aero is not None and sa.aero.state_strips.size
    for _ in range(30):
        sa.step(0.005)
        sb.step(0.005)
    assert np.abs(sa.eps - sa.model.eps0).max() > 1e-4     # it did move
    np.testing.assert_allclose(sa.eps, sb.eps, rtol=0, atol=1e-11 * np.abs(sa.eps).max())
    np.testing.assert_allclose(sa.mu, sb.mu, rtol=0, atol=1e-9 * np.abs(sa.mu).max())
    np.testing.assert_allclose(sa.outputs().root_moment, sb.outputs().root_moment, rtol=1e-8)


@pytest.mark.parametrize("model", ["quasi_steady", "unsteady"])
def test_root_wrench_equals_air_loads_on_rigid_wing(model):
    """A very stiff wing at incidence alpha in steady flight (no gravity):
    the root wrench (wing on body, about the root, body frame) equals the
    total strip-theory loads in closed form (module docstring): force
    (-D' L, 0, L' L), moment (-L' L^2/2, -M' L, -D' L^2/2) for the right
    semispan along -y with nose-up M' about -y.  The lumping is exact for
    constant and linear integrands, so the tolerance 1e-6 covers the
    elastic deflection of the stiff wing (~1e-8 of the span) and the
    Newton tolerance; the transient started at that equilibrium (steady
    inflow states) reports the same wrench after 10 steps."""
    alpha, cd0, cm0, ref = 0.05, 0.01, -0.02, 0.4
    m = wing(n=8, theta=alpha, lift_slope=CLA, cd0=cd0, cm0=cm0, ref=ref, model=model)
    b, aT = C / 2, 2 * ref - 1
    Lp = Q * C * CLA * alpha
    Dp = Q * C * cd0
    Mp = Q * C * C * cm0 + b * (0.5 + aT) * (Lp * math.cos(alpha) + Dp * math.sin(alpha))
    F_ref = np.array([-Dp * L, 0.0, Lp * L])
    M_ref = np.array([-Lp * L * L / 2, -Mp * L, -Dp * L * L / 2])
    res = solve_static(m, LoadSet())
    tol = 1e-6 * np.abs(F_ref).max(), 1e-6 * np.abs(M_ref).max()
    np.testing.assert_allclose(res.outputs.root_force[0], F_ref, rtol=0, atol=tol[0])
    np.testing.assert_allclose(res.outputs.root_moment[0], M_ref, rtol=0, atol=tol[1])
    sim = Transient(m, eps=res.eps, tol=1e-10)
    for _ in range(10):
        sim.step(0.002)
    out = sim.outputs()
    np.testing.assert_allclose(out.root_force[0], F_ref, rtol=0, atol=tol[0])
    np.testing.assert_allclose(out.root_moment[0], M_ref, rtol=0, atol=tol[1])


def test_one_stepper_for_every_model():
    """Transient takes the aero keywords for aero models and refuses them
    without aero; two steppers of the same model step alike."""
    m = wing(n=4, theta=0.03, lift_slope=CLA)
    a = Transient(m, speed=25.0, tol=1e-9)
    b = Transient(wing(n=4, theta=0.03, lift_slope=CLA), speed=25.0, tol=1e-9)
    assert abs(a.aero.speed - 25.0) < 1e-12
    for _ in range(5):
        a.step(0.005)
        b.step(0.005)
    np.testing.assert_array_equal(a.eps, b.eps)
    np.testing.assert_array_equal(a.mu, b.mu)
    plain = dataclasses.replace(m, aero=None).index()
    with pytest.raises(ModelError):
        Transient(plain, speed=25.0)
    # reset with and without given inflow states
    a.reset(mu=np.zeros((a.aero.n, a.aero.N)))
    assert a.t == 0.0 and not np.any(a.mu)
    a.reset()
    assert np.any(a.mu)                              # steady inflow at incidence


def test_cli_transient_of_a_rolling_aero_wing(tmp_path):
    """`strainbeam transient` steps an aero model with body motion through
    the one Transient: its CSV root wrench equals the Python API's
    ``outputs()`` of the same run (to the CSV's printed digits), and a
    roll about +x_B gives the right wing (along -y) the damping moment
    mx < 0 (the air loads are in the wrench: the structure alone, rolling
    at constant rate about x, has no x moment at its root)."""
    import csv
    import subprocess
    import sys
    from pathlib import Path

    from strainbeam_ros.formats.load_file import load_loads
    from strainbeam_ros.formats.model_file import load_model
    cfg = Path(__file__).resolve().parents[2] / "config"
    loads = tmp_path / "roll.yaml"
    loads.write_text("body_motion:\n  angular_velocity: [0.2, 0.0, 0.0]\n")
    out = tmp_path / "r.csv"
    proc = subprocess.run([sys.executable, "-m", "strainbeam_ros", "transient",
                           str(cfg / "hale_wing_aero.yaml"), "--loads", str(loads),
                           "--duration", "0.06", "--dt", "0.02", "--csv", str(out), "--quiet"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    row = list(csv.DictReader(out.open()))[-1]
    m = load_model(cfg / "hale_wing_aero.yaml")
    sim = Transient(m, load_loads(loads, m))
    for _ in range(3):
        sim.step(0.02)
    r = sim.outputs()
    got = np.array([float(row[f"root.wing.{c}"]) for c in ("fx", "fy", "fz", "mx", "my", "mz")])
    ref = np.concatenate([r.root_force[0], r.root_moment[0]])
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())
    assert got[3] < 0 and abs(got[3]) > 1e-3 * np.abs(ref).max()


def test_linearization_about_a_rolling_equilibrium():
    """flutter.linearize about a steadily rolling wing: the air blocks are
    taken about the rolling state (the equilibrium's own air motion), so
    the inflow equations are at rest there (mu' = A_mu mu0 + ... = 0 at
    the linearization point: the model's mu' at mu0 vanishes to round-off)
    and mu0 differs from the non-rotating one; the structural damping
    block gains the gyroscopic matrix 2 J^T (M x Omega) J (skew)."""
    from strainbeam_ros.beam.body_motion import gyroscopic
    from strainbeam_ros.beam.flutter import linearize
    m = wing(n=6, theta=0.03, stiff=1.0, lift_slope=CLA)
    bm = BodyMotion(angular_velocity=(0.3, 0.0, 0.0))
    roll = linearize(m, LoadSet(body_motion=bm))
    still = linearize(m, LoadSet(), static=roll.static)
    sys = BeamSystem(m)
    st = sys.kin.evaluate(roll.static.eps, order=1)
    aero = sys.aero
    bs = bm.state(0.0, sys.g)
    _, mud = aero.strip_loads(st.H[aero.nodes], mu=roll.blocks["mu0"], body=aero.air_motion(bs))
    scale = (aero.speed / aero.b.min()) * np.abs(roll.blocks["mu0"]).max()
    assert np.abs(mud).max() < 1e-12 * scale
    dmu = np.abs(roll.blocks["mu0"] - still.blocks["mu0"]).max()
    assert dmu > 1e-3 * np.abs(roll.blocks["mu0"]).max()
    G = gyroscopic(sys, sys.kin.evaluate(roll.static.eps, order=2), bs)
    assert np.abs(G).max() > 0
    np.testing.assert_allclose(roll.C - still.C, G + (still.blocks["C_A"] - roll.blocks["C_A"]),
                               rtol=0, atol=1e-12 * np.abs(roll.C).max())
