"""Free flight (issue 17): the flexible aircraft's rigid-body motion solved
with the strains (beam/free_flight.py, beam/free_step.py;
docs/theory/free-flight.md).  Each check names its reference."""

import numpy as np
import pytest

from strainbeam_ros.beam.free_flight import quat_to_matrix, quat_from_euler
from strainbeam_ros.beam.modal import solve_modes
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.errors import ModelError
from strainbeam_ros.formats.model_file import model_from_dict

#: the right (+y) and left (-y) members' root axes (rows w_x, w_y, w_z, B)
RIGHT = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
LEFT = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]


def section(m=0.75, EA=1e4, GJ=50.0, EIy=50.0, EIz=200.0, rot=(1e-3, 5e-4, 5e-4)):
    return dict(mass_per_length=m, inertia=dict(xx=rot[0], yy=rot[1], zz=rot[2]),
                stiffness=dict(EA=EA, GJ=GJ, EIy=EIy, EIz=EIz))


def free_model(n=4, sec=None, body=None, gravity=None, free=None, L=1.0):
    sec = sec or section()
    d = dict(members=[dict(name="right", length=L, elements=n, section=sec, root=dict(axes=RIGHT)),
                      dict(name="left", length=L, elements=n, section=sec, root=dict(axes=LEFT))],
             free_flight=free if free is not None else {})
    if body is not None:
        d["body"] = body
    if gravity is not None:
        d["gravity"] = gravity
    return model_from_dict(d)


# ---------------------------------------------------------------- free fall
def test_free_fall_without_strain():
    """A free-falling flexible body: uniform gravity and the uniform
    acceleration cancel exactly (M e_0 a = N a, docs/theory/free-flight.md
    Sec. 3), so no strain to round-off, and B's origin falls -g t^2/2
    (Newton; the trapezoidal position update is exact for a constant
    acceleration, so the tolerance is round-off).  NED world and a tilted
    attitude: gravity must be rotated into B."""
    q0 = quat_from_euler(0.3, -0.2, 0.7)
    model = free_model(body=dict(mass=2.0, cg=[0.1, 0.0, 0.05],
                                 inertia=dict(xx=0.1, yy=0.2, zz=0.25)),
                       free=dict(world="NED", initial=dict(attitude=q0.tolist())))
    assert np.allclose(model.gravity, [0, 0, 9.81])
    sim = Transient(model, rho_inf=0.8, tol=1e-10)
    dt, n = 0.01, 50
    for _ in range(n):
        sim.step(dt)
    t = n * dt
    fl = sim.flight
    assert np.allclose(fl.position, [0, 0, 0.5 * 9.81 * t * t], rtol=0, atol=1e-10)
    assert np.allclose(quat_to_matrix(fl.quaternion) @ fl.acceleration, [0, 0, 9.81], atol=1e-9)
    assert np.abs(sim.q - model.eps0.ravel()).max() < 1e-11
    assert np.allclose(fl.angular_velocity, 0.0, atol=1e-10)


# ------------------------------------------------- tumbling flexible body
def tumbling(dt, rho=1.0, T=1.0):
    """Max-over-time relative errors (P, H, E) of a tumbling flexible body in
    space (a soft two-element-per-member wing on a body with cg offset and
    a product of inertia)."""
    model = free_model(n=2, sec=section(EA=300.0, GJ=20.0, EIy=20.0, EIz=40.0),
                       body=dict(mass=1.0, cg=[0.1, 0.0, 0.05],
                                 inertia=dict(xx=0.1, yy=0.2, zz=0.25, xy=0.01)),
                       gravity=[0, 0, 0],
                       free=dict(initial=dict(angular_velocity=[0.3, 0.2, 2.0],
                                              velocity=[0.5, 0.0, 0.1])))
    eps = model.eps0.copy()
    eps[:, 2] = 0.05            # released flap bending: elastic and rigid motion exchange
    sim = Transient(model, rho_inf=rho, tol=1e-11, eps=eps)
    P0, H0 = sim.momentum()
    E0 = sim.energy()["total"]
    err = np.zeros(3)
    for _ in range(int(round(T / dt))):
        sim.step(dt)
        P, H = sim.momentum()
        E = sim.energy()["total"]
        err = np.maximum(err, [np.abs(P - P0).max() / np.abs(P0).max(),
                               np.abs(H - H0).max() / np.abs(H0).max(), abs(E - E0) / E0])
    return sim, err


def test_tumbling_body_conserves_momentum_and_energy():
    """Nothing acts on a tumbling flexible body in space (spin about a
    non-principal axis plus a released bending deformation): linear and
    angular momentum (world, about the world origin) and, at rho_inf = 1,
    the energy are constants of the motion (Newton-Euler).  The scheme
    conserves them to its time-integration error, second order: halving dt
    divides the largest error over 1 s by 3-4.7 (measured; > 2.5 asserted,
    first order would give 2) and the errors at dt = 5 ms are below 1e-4."""
    errs = []
    for dt in (0.01, 0.005):
        sim, err = tumbling(dt)
        errs.append(err)
        # rigid motion is really there: the body turned by ~2 rad
        assert abs(sim.flight.quaternion[0]) < 0.8
    e1, e2 = errs
    assert np.all(e2 < 1e-4)
    assert np.all(e1 / e2 > 2.5), e1 / e2


# ---------------------------------------------------- rigid Euler equations
def test_torque_free_precession_of_axisymmetric_body():
    """A body whose mass is all in the rigid part (the member massless):
    Euler's torque-free equations, axisymmetric I1 = I2 != I3: w3 is
    constant and (w1, w2) turns at Omega = (I3 - I1)/I1 w3 (closed form,
    e.g. Goldstein, Classical Mechanics Sec. 5.6).  Tolerance: the
    trapezoidal rule's phase error (Omega dt)^2/12 per unit phase."""
    I1, I3, w0 = 0.2, 0.35, np.array([0.4, 0.0, 3.0])
    sec = section(m=0.0, rot=(0.0, 0.0, 0.0), EA=1e6, GJ=1e4, EIy=1e4, EIz=1e4)
    model = free_model(n=2, sec=sec, gravity=[0, 0, 0],
                       body=dict(mass=5.0, inertia=dict(xx=I1, yy=I1, zz=I3)),
                       free=dict(initial=dict(angular_velocity=w0.tolist())))
    sim = Transient(model, rho_inf=1.0, tol=1e-12)
    dt, n = 0.005, 400
    for _ in range(n):
        sim.step(dt)
    Om = (I3 - I1) / I1 * w0[2]
    t = n * dt
    ref = np.array([w0[0] * np.cos(Om * t), w0[0] * np.sin(Om * t), w0[2]])
    w = sim.flight.angular_velocity
    assert abs(w[2] - w0[2]) < 1e-9
    phase_err = (Om * dt) ** 2 / 12 * Om * t
    assert np.abs(w - ref).max() < 3 * w0[0] * phase_err + 1e-9


# ------------------------------------------------------------------- modes
BLEVINS = np.array([4.73004074, 7.85320462, 10.9956078])


def test_free_free_beam_frequencies_and_rigid_modes():
    """Two cantilever members from a massless hub along +y and -y: a
    free-free uniform Euler-Bernoulli beam of length 2L, beta_n 2L = 4.7300,
    7.8532, 10.9956 (Blevins, Formulas for Natural Frequency and Mode
    Shape, Table 8-1), and six rigid-body modes at zero frequency.  The
    element converges O(ds^2): the error falls ~4x per halving (> 3
    asserted) and is below 5e-3 (relative; the third mode, error ~ (beta_n ds)^2) at
    20 elements per member.
    Rotary inertia 1e-6 kg m (Rayleigh correction ~1e-5, below that)."""
    EI, m, L = 2.0, 0.5, 1.0
    sec = section(m=m, EA=1e5, GJ=10.0, EIy=EI, EIz=100 * EI, rot=(2e-6, 1e-6, 1e-6))
    ref = BLEVINS ** 2 * np.sqrt(EI / (m * (2 * L) ** 4)) / (2 * np.pi)
    errs = []
    for n in (5, 10, 20):
        res = solve_modes(free_model(n=n, sec=sec, L=L), count=3)
        assert res.rigid_body_modes.size == 6
        # zero up to the round-off of a pencil spanning ~1e9 in omega^2
        assert np.abs(res.rigid_body_modes).max() < 1e-2 * res.frequencies_hz[0]
        errs.append(np.abs(res.frequencies_hz[:3] / ref - 1))
    errs = np.array(errs)
    assert np.all(errs[-1] < 5e-3)
    assert np.all(errs[:-1] / errs[1:] > 3.0)


# ------------------------------------------------------------------ inputs
def test_thrust_accelerates_the_aircraft():
    """A thrust T at the hub of a free aircraft in space: the total linear
    momentum grows as T t (Newton's second law for the whole system; the
    flexible wings lag and vibrate in-plane, the centre of mass does not
    care), no rotation by symmetry.  Tolerance: the time-integration
    error of the momentum (1e-4 relative, as the tumbling test bounds)."""
    model = free_model(gravity=[0, 0, 0],
                       body=dict(mass=1.5, thrusters=[dict(name="main", position=[0, 0, 0],
                                                           direction=[1, 0, 0])]))
    sim = Transient(model, rho_inf=0.9, tol=1e-10)
    sim.set_inputs(thrust={"main": 3.0})
    sim.reset()             # thrust on from t = 0 (pending inputs apply at reset)
    n, dt = 50, 0.01
    for _ in range(n):
        sim.step(dt)
    P, H = sim.momentum()
    assert abs(P[0] / (3.0 * n * dt) - 1) < 1e-4
    assert np.abs(P[1:]).max() < 1e-9 and np.abs(H).max() < 1e-8
    assert np.allclose(sim.flight.angular_velocity, 0.0, atol=1e-10)
    with pytest.raises(ValueError, match="unknown thruster 'aft'"):
        sim.set_inputs(thrust={"aft": 1.0})


def test_rollback_and_set_flight():
    """StepState carries the body state: assigning a saved state restores
    the flight state; set_flight sets it."""
    model = free_model(gravity=[0, 0, -9.81], body=dict(mass=1.0))
    sim = Transient(model)
    saved = sim.state
    sim.step(0.01)
    assert sim.flight.position[2] < 0
    sim.state = saved
    assert np.allclose(sim.flight.position, 0.0)
    sim.set_flight(velocity=[10.0, 0, 0], position=[0, 0, 100.0])
    assert np.allclose(sim.flight.velocity, [10, 0, 0])
    assert np.allclose(sim.flight.acceleration, [0, 0, -9.81], atol=1e-9)


# -------------------------------------------------------------- file errors
@pytest.mark.parametrize("patch, key", [
    (dict(body=dict(mass=-1.0)), "body.mass"),
    (dict(body=dict(inertia=dict(xx=1.0, yy=1.0))), "body.inertia.zz"),
    (dict(body=dict(inertia=dict(xx=1.0, yy=1.0, zz=3.0))), "body.inertia"),
    (dict(body=dict(thrusters=[dict(name="a", position=[0, 0, 0], direction=[2, 0, 0])])),
     "body.thrusters[0].direction"),
    (dict(body=dict(spin=1)), "body.spin"),
    (dict(free_flight=dict(world="XYZ")), "free_flight.world"),
    (dict(free_flight=dict(inital=dict(position=[0, 0, 0]))), "free_flight.inital"),
    (dict(free_flight=dict(initial=dict(speed=3.0))), "free_flight.initial.speed"),
    (dict(free_flight=dict(initial=dict(attitude=[1, 1, 0, 0]))), "free_flight.initial.attitude"),
    (dict(free_flight=dict(initial=dict(attitude=dict(rol=0.1)))),
     "free_flight.initial.attitude.rol"),
    (dict(free_flight=dict(initial=dict(velocity=[1, 2]))), "free_flight.initial.velocity"),
])
def test_model_file_errors(patch, key):
    d = dict(members=[dict(name="a", length=1.0, elements=2, section=section())])
    d.update(patch)
    with pytest.raises(ModelError) as exc:
        model_from_dict(d, "m.yaml")
    assert exc.value.key == key, str(exc.value)


def test_attitude_integration_is_second_order():
    """The attitude update (midpoint rotation, docs/theory/free-flight.md
    Sec. 4): exact for a constant angular velocity (a spin about a
    principal axis: zeta = exp(w t), closed form), and second order for a
    tumbling rigid body (asymmetric, torque-free): the attitude error
    against a dt/8 solution falls by > 3 per halving (4 for second order)."""
    sec = section(m=0.0, rot=(0.0, 0.0, 0.0), EA=1e6, GJ=1e4, EIy=1e4, EIz=1e4)

    def run(w0, dt, T=1.0):
        model = free_model(n=1, sec=sec, gravity=[0, 0, 0],
                           body=dict(mass=5.0, inertia=dict(xx=0.2, yy=0.3, zz=0.4)),
                           free=dict(initial=dict(angular_velocity=list(w0))))
        sim = Transient(model, rho_inf=1.0, tol=1e-12)
        for _ in range(int(round(T / dt))):
            sim.step(dt)
        return sim.flight.quaternion

    z = run([0.0, 0.0, 2.0], 0.05)
    assert np.allclose(z, [np.cos(1.0), 0, 0, np.sin(1.0)], atol=1e-12)
    w0 = [1.0, 0.1, 2.0]                 # near the intermediate axis: it tumbles
    ref = run(w0, 0.01 / 8)
    e = [np.linalg.norm(run(w0, dt) - ref) for dt in (0.02, 0.01)]
    assert e[0] / e[1] > 3.0, e


def test_analytic_iteration_matrix_against_differences():
    """The body coupling blocks of the iteration matrix (Sec. 5) against
    forward differences of the residual (beam/free_step.py, 'fd'): the body
    columns (M_FB / c_b, C_FB, the attitude's effect on g_B) and the body
    block to the differences' accuracy (1e-5 of the block); the body rows'
    strain columns to 2e-2 of the block, the part the structural step also
    leaves out (d J/d eps at fixed node accelerations: measured 1e-2 at
    this tumbling, strongly accelerated iterate)."""
    from strainbeam_ros.beam import free_step as fsm
    model = free_model(n=3, gravity=[0, 0, -9.81],
                       body=dict(mass=1.0, cg=[0.1, 0.0, 0.05],
                                 inertia=dict(xx=0.1, yy=0.2, zz=0.25, xy=0.01)),
                       free=dict(initial=dict(angular_velocity=[0.3, 0.2, 2.0],
                                              velocity=[0.5, 0.0, 0.1],
                                              attitude=dict(roll=0.3, pitch=0.2))))
    eps = model.eps0.copy()
    eps[:, 2] = 0.05
    sim = Transient(model, rho_inf=0.9, eps=eps)
    for _ in range(3):
        sim.step(0.01)
    s, h = sim.state, 0.01
    fs = s.flight
    am, af, gamma, bn = sim.am, sim.af, sim.gamma, sim.beta
    cb = h * gamma * (1 - af) / (1 - am)
    bp, gp = (1 - am) / (bn * h * h * (1 - af)), gamma / (bn * h)
    q, v, qdd = s.q + 1e-3, s.v + 0.01, s.qdd
    beta, betad = fs.beta + 0.01, fs.betad + 0.1
    z, _ = sim.free.advance(fs, beta, h)
    mats = {}
    for meth in ("analytic", "fd"):
        _, R0, _ = fsm.residual(sim, q, v, qdd, beta, betad, z, s.t + h)
        mats[meth] = fsm.iteration_matrix(sim, fs, q, v, qdd, beta, betad, z, R0, s.t + h, h,
                                          bp, gp, cb, meth)
    A, F = mats["analytic"], mats["fd"]
    ns = sim.sys.ns
    for sl, tol in ((np.s_[:ns, ns:], 1e-5), (np.s_[ns:, ns:], 1e-5), (np.s_[ns:, :ns], 2e-2)):
        assert np.abs(A[sl] - F[sl]).max() < tol * np.abs(F[sl]).max()


def test_singular_rigid_body_inertia_is_refused():
    """A free aircraft that is a point mass on massless members has no
    inertia about any axis through its cg: no rotational dynamics, refused
    with the key named."""
    sec = section(m=0.0, rot=(0.0, 0.0, 0.0))
    model = free_model(n=1, sec=sec, body=dict(mass=2.0))
    with pytest.raises(ModelError) as exc:
        Transient(model)
    assert exc.value.key == "body"


def test_free_free_axial_and_torsion_frequencies():
    """The same free-free beam of length 2L in extension and twist: the
    wave equation's omega_n = n pi / (2L) sqrt(EA/m), sqrt(GJ/I_xx)
    (the free-free rod and shaft, e.g. Blevins, Formulas for Natural
    Frequency and Mode Shape, Ch. 8), the
    first of each, picked by the strain energy of the mode shape;
    O(ds^2): error ratio > 3.5 per halving and < 5e-4 at 20 elements."""
    m, L, EA, GJ, Ixx = 0.5, 1.0, 4560.0, 8.1e-3, 2e-6
    sec = section(m=m, EA=EA, GJ=GJ, EIy=2.0, EIz=200.0, rot=(Ixx, 1e-6, 1e-6))
    ref = {0: np.pi / (2 * L) * np.sqrt(EA / m), 1: np.pi / (2 * L) * np.sqrt(GJ / Ixx)}
    k = np.array([EA, GJ, 2.0, 200.0])
    errs = []
    for n in (5, 10, 20):
        res = solve_modes(free_model(n=n, sec=sec, L=L), count=10)
        E = (res.strain_shapes ** 2 * k).sum(axis=1)
        dom = E.argmax(axis=1)
        errs.append([abs(res.omega[dom == j][0] / ref[j] - 1) for j in (0, 1)])
    errs = np.array(errs)
    assert np.all(errs[-1] < 5e-4)
    assert np.all(errs[:-1] / errs[1:] > 3.5)


def test_energy_with_world_gravity():
    """A tumbling flexible body falling under a world gravity (tilted start,
    gravity with a horizontal part): kinetic + strain + world gravity
    potential (docs/theory/free-flight.md Sec. 6) is conserved at rho_inf
    = 1 while ~120 J pass from potential to kinetic in 1 s; second order
    (measured ratio 3.8 per halving, > 3 asserted; error < 1e-3 J at 5 ms)."""
    model = free_model(n=2, sec=section(EA=300.0, GJ=20.0, EIy=20.0, EIz=40.0),
                       body=dict(mass=1.0, cg=[0.1, 0.0, 0.05],
                                 inertia=dict(xx=0.1, yy=0.2, zz=0.25, xy=0.01)),
                       gravity=[0, 1.0, -9.81],
                       free=dict(initial=dict(angular_velocity=[0.3, 0.2, 2.0],
                                              velocity=[0.5, 0.0, 0.1],
                                              attitude=dict(roll=0.4))))
    errs = []
    for dt in (0.01, 0.005):
        eps = model.eps0.copy()
        eps[:, 2] = 0.05
        sim = Transient(model, rho_inf=1.0, eps=eps, tol=1e-11)
        E0 = sim.energy()["total"]
        err = 0.0
        for _ in range(int(round(1.0 / dt))):
            sim.step(dt)
            err = max(err, abs(sim.energy()["total"] - E0))
        assert sim.energy()["kinetic"] > 100.0
        errs.append(err)
    assert errs[1] < 1e-3 and errs[0] / errs[1] > 3.0


def test_attitude_helpers_against_scipy():
    """wxyz helpers (views of beam/quaternion.py) against
    scipy.spatial.transform.Rotation: Z-Y-X Euler angles, rotation vector,
    Hamilton product (round-off)."""
    from scipy.spatial.transform import Rotation
    from strainbeam_ros.beam.free_flight import quat_exp, quat_multiply
    z = quat_from_euler(0.3, -0.2, 0.7)
    assert np.allclose(quat_to_matrix(z),
                       Rotation.from_euler("ZYX", [0.7, -0.2, 0.3]).as_matrix(), atol=1e-14)
    th = np.array([0.3, -0.5, 0.9])
    assert np.allclose(quat_to_matrix(quat_exp(th)), Rotation.from_rotvec(th).as_matrix(),
                       atol=1e-14)
    a, b = quat_exp([0.1, 0.2, 0.3]), quat_exp([-0.4, 0.1, 0.2])
    assert np.allclose(quat_to_matrix(quat_multiply(a, b)),
                       quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-14)


def test_body_mass_block_against_mass_properties():
    """M_BB of the body equations (Gamma^T M Gamma + the rigid part, Sec. 2)
    against the independently derived rigid-body mass properties of
    beam/mass_properties.py (spatial inertia about B's origin) plus the
    rigid part's, at a deformed shape; and the rod's closed form for the
    total mass and the pitch inertia (2 m L^3 / 3 + section inertia)."""
    from strainbeam_ros.beam.free_flight import mass_blocks
    from strainbeam_ros.beam.mass_properties import MassProperties, mass_properties
    from strainbeam_ros.beam.system import BeamSystem
    body = dict(mass=2.0, cg=[0.1, -0.05, 0.2], inertia=dict(xx=0.3, yy=0.4, zz=0.5, xz=0.02))
    model = free_model(n=4, body=body)
    sys_ = BeamSystem(model)
    eps = model.eps0.copy()
    eps[:, 2] = 0.1
    eps[:, 1] = -0.05
    st = sys_.kin.evaluate(eps, order=1)
    M_FB, M_BB = mass_blocks(sys_, st, model.body)
    tot = mass_properties(model, st.H, sys_)["total"]
    rp = model.body
    ref = tot.spatial_inertia() + MassProperties(rp.mass, rp.cg, rp.inertia).spatial_inertia()
    assert np.allclose(M_BB, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # undeformed: closed form of two uniform rods along +-y
    st0 = sys_.kin.evaluate(model.eps0, order=1)
    _, M0 = mass_blocks(sys_, st0, None)
    m, L = 0.75, 1.0
    assert np.isclose(M0[0, 0], 2 * m * L, rtol=1e-14)
    # about B's x axis: int y^2 dm plus the sections' int rho_z^2 dm (local z = B z)
    assert np.isclose(M0[3, 3], 2 * m * L ** 3 / 3 + 2 * L * 0.5 * (1e-3 + 5e-4 - 5e-4),
                      rtol=1e-12)


def test_tree_with_child_member_and_lumped_mass_conserves_momentum():
    """Wings, a fin hanging off a wing node (a child member, rotated root)
    and a lumped mass with a cg offset in one free model, tumbling in space:
    the body rows must collect every member of the tree (Newton-Euler:
    P and h_O constant; to the integration error of the tumbling test,
    1e-4 at dt = 5 ms)."""
    sec = section(EA=300.0, GJ=20.0, EIy=20.0, EIz=40.0)
    d = dict(members=[dict(name="right", length=1.0, elements=2, section=sec,
                           root=dict(axes=RIGHT)),
                      dict(name="left", length=1.0, elements=2, section=sec,
                           root=dict(axes=LEFT)),
                      dict(name="fin", length=0.5, elements=2, section=sec,
                           root=dict(parent="right", s=0.5,
                                     axes=[[0, 0, 1], [0, 1, 0], [-1, 0, 0]]))],
             lumped_masses=[dict(member="left", s=1.0, mass=0.3, cg=[0.0, 0.05, 0.0])],
             body=dict(mass=1.0, inertia=dict(xx=0.1, yy=0.2, zz=0.25)),
             gravity=[0, 0, 0],
             free_flight=dict(initial=dict(angular_velocity=[0.3, 0.2, 2.0],
                                           velocity=[0.5, 0.0, 0.1])))
    model = model_from_dict(d)
    sim = Transient(model, rho_inf=1.0, tol=1e-11)
    P0, H0 = sim.momentum()
    for _ in range(200):
        sim.step(0.005)
    P, H = sim.momentum()
    assert np.abs(P - P0).max() < 1e-4 * np.abs(P0).max()
    assert np.abs(H - H0).max() < 1e-4 * np.abs(H0).max()
    assert np.abs(sim.q).max() > 1e-4       # the tree deforms (centrifugal loads)
