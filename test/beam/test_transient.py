"""Transient solution of Eq. 68 (generalized-alpha, docs/theory/time-integration.md Sec. 1).

References: the static and modal solutions (themselves validated against
closed forms), the linear single-degree-of-freedom results for the
integrator (period error (omega h)^2 / 12 of the trapezoidal rule,
modal damping ratio zeta = alpha omega / 2 of stiffness-proportional
damping), energy conservation of the undamped system at rho_inf = 1, and
the second-order convergence in time of the method.
"""

import numpy as np
import pytest

from beams import DistributedLoad, LoadSet, Signal, cantilever, section, tip_load
from strainbeam_ros.errors import SolverError
from strainbeam_ros.beam.modal import solve_modes
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.transient import Transient, alpha_parameters


def run(sim, T, dt, node):
    ts, zs = [], []
    while sim.t < T - 1e-12:
        sim.step(dt)
        ts.append(sim.t)
        zs.append(sim.H[node, 0].copy())
    return np.array(ts), np.array(zs)


def test_parameters_of_chung_hulbert():
    am, af, g, b = alpha_parameters(1.0)
    assert (am, af, g, b) == pytest.approx((0.5, 0.5, 0.5, 0.25))
    am, af, g, b = alpha_parameters(0.0)
    assert (am, af) == pytest.approx((-1.0, 0.0))
    with pytest.raises(ValueError):
        alpha_parameters(1.5)


def test_step_response_mean_and_period():
    """A suddenly applied small tip force: the undamped response oscillates
    about the static deflection (max twice the static value) with the
    first modal period.  Over four whole periods the mean equals the
    static solution (1%: higher modes add a small bias); the upward
    crossings of the static value are 4 periods apart to 1% (the second
    flap mode, 2.5% of the amplitude, shifts single crossings)."""
    model = cantilever(16)
    tipn = model.stations["tip"].node
    loads = tip_load(model, force=(0, 0, 0.5))
    T1 = 1 / solve_modes(model, count=1).frequencies_hz[0]
    static = solve_static(model, loads).H[tipn, 0, 2]
    dt = T1 / 80
    sim = Transient(model, loads, rho_inf=1.0, tol=1e-9)
    ts, p = run(sim, 4 * T1, dt, tipn)
    z = p[:, 2]
    assert z.mean() == pytest.approx(static, rel=1e-2)
    assert z.max() == pytest.approx(2 * static, rel=2e-2)
    d = z - static
    up = np.where((d[:-1] < 0) & (d[1:] >= 0))[0]
    tc = ts[up] - d[up] * (ts[up + 1] - ts[up]) / (d[up + 1] - d[up])
    assert len(tc) >= 3
    assert np.diff(tc).mean() == pytest.approx(T1, rel=1e-2)


def test_free_vibration_in_the_first_mode_has_the_modal_period():
    """Released from the first mode shape (small amplitude), the tip moves
    as cos(omega_1 t): period within the trapezoidal period error
    (omega h)^2 / 12 = 5e-4 at 80 steps per period, plus 2e-4."""
    model = cantilever(16)
    md = solve_modes(model, count=1)
    T1 = 1 / md.frequencies_hz[0]
    tipn = model.stations["tip"].node
    sim = Transient(model, rho_inf=1.0, tol=1e-10, eps=1e-4 * md.strain_shapes[0])
    ts, p = run(sim, 3.2 * T1, T1 / 80, tipn)
    z = p[:, 2]
    up = np.where((z[:-1] < 0) & (z[1:] >= 0))[0]
    tc = ts[up] - z[up] * (ts[up + 1] - ts[up]) / (z[up + 1] - z[up])
    wh = 2 * np.pi / 80
    assert np.diff(tc).mean() == pytest.approx(T1 * (1 + wh ** 2 / 12), rel=2e-4)


def energy_error(model, start, dt, T=0.12):
    sim = Transient(model, rho_inf=1.0, eps=start, tol=1e-11)
    E0 = sim.energy()["total"]
    scale = sim.energy()["strain"]
    e = []
    while sim.t < T - 1e-12:
        sim.step(dt)
        e.append(sim.energy()["total"])
    return np.abs(np.array(e) - E0).max() / scale


def test_energy_is_conserved_at_rho_inf_one():
    """Free vibration under gravity released from a static deflection,
    rho_inf = 1: the total energy (strain + kinetic + gravity) is constant
    to 1e-5 in the linear range (the trapezoidal rule conserves it
    exactly there); at a large amplitude (tip 0.3 L) its error is the
    O(h^2) error of the method: below 4e-3 and ~4x smaller at h/2."""
    model = cantilever(12, gravity=(0, 0, -9.81))
    small = solve_static(model, tip_load(model, force=(0, 0, 0.05))).eps
    assert energy_error(model, small, 1e-3) < 1e-5
    large = solve_static(model, tip_load(model, force=(0, 0, 50.0))).eps
    e1 = energy_error(model, large, 1e-3)
    e2 = energy_error(model, large, 5e-4)
    assert e1 < 4e-3
    assert 3.0 < e1 / e2 < 4.8          # measured 3.6: second order (4), pre-asymptotic


def test_numerical_dissipation_below_one():
    """rho_inf < 1 damps the energy (never adds it)."""
    model = cantilever(12)
    start = solve_static(model, tip_load(model, force=(0, 0, 5.0)))
    sim = Transient(model, rho_inf=0.5, eps=start.eps)
    E0 = sim.energy()["total"]
    run(sim, 0.1, 2.5e-3, model.stations["tip"].node)
    assert sim.energy()["total"] < E0


def test_stiffness_proportional_damping_decay():
    """c = alpha k: mode i decays with zeta_i = alpha omega_i / 2.  Small
    amplitude; peak-to-peak decay of the tip after the higher modes died
    out, against exp(-zeta omega T_d) (1.5%)."""
    alpha = 2e-4
    model = cantilever(12, sec=section(damping=alpha))
    om = solve_modes(model, count=1).omega[0]
    zeta = alpha * om / 2
    start = solve_static(model, tip_load(model, force=(0, 0, 0.1)))
    sim = Transient(model, rho_inf=1.0, eps=start.eps, tol=1e-10)
    ts, p = run(sim, 0.6, 5e-4, model.stations["tip"].node)
    z = p[:, 2]
    pk = np.where((z[1:-1] > z[:-2]) & (z[1:-1] > z[2:]))[0] + 1
    pk = pk[ts[pk] > 0.15]
    ratio = (z[pk[-1]] / z[pk[0]]) ** (1 / (len(pk) - 1))
    wd = om * np.sqrt(1 - zeta ** 2)
    assert ratio == pytest.approx(np.exp(-zeta * om * 2 * np.pi / wd), rel=1.5e-2)


def test_second_order_in_time():
    """Free vibration from the first mode shape at a large amplitude (tip
    0.1 L, geometrically nonlinear), rho_inf = 1: the tip position at
    t = 0.05 s with h, h/2, h/4 against h/16 converges ~4x per halving
    (generalized alpha is second order).  Starting from a mode keeps the
    unresolved high modes (omega h > 1) out of the comparison."""
    model = cantilever(8)
    md = solve_modes(model, count=1)
    e0 = 0.1 * md.strain_shapes[0] / np.abs(md.node_shapes[0]).max()
    tipn = model.stations["tip"].node

    def at(dt):
        sim = Transient(model, rho_inf=1.0, tol=1e-11, eps=e0)
        run(sim, 0.05, dt, tipn)
        return sim.H[tipn, 0]

    ref = at(1.25e-4)
    errs = [np.linalg.norm(at(h) - ref) for h in (2e-3, 1e-3, 5e-4)]
    assert 3.5 < errs[0] / errs[1] < 4.6 and 3.5 < errs[1] / errs[2] < 4.6


def test_paper_sine_case_converges_with_mesh():
    """Paper Sec. 3.2/3.4 load history (Eq. 71) on the Table 1 cantilever:
    tip z at t = 0.5 s with 5/10/20 elements converges at second order;
    the 20-element answer is within 0.5% of the tip excursion of the
    extrapolated one (so the 20-element mesh of the paper is adequate)."""
    loads_of = lambda m: tip_load(m, force=(0, 0, 30.0), signal=Signal("sine", omega=20.0))  # noqa
    z = []
    for n in (5, 10, 20):
        m = cantilever(n)
        sim = Transient(m, loads_of(m), rho_inf=0.9)
        run(sim, 0.5, 2.5e-3, m.stations["tip"].node)
        z.append(sim.H[m.stations["tip"].node, 0, 2])
    e1, e2 = z[0] - z[1], z[1] - z[2]
    assert 3.3 < e1 / e2 < 5.3          # measured 4.6: second order in the mesh
    extrap = z[2] - e2 / 3
    assert abs(z[2] - extrap) < 5e-3 * abs(z[2])


def test_gravity_release_oscillates_about_sag():
    """Released from the undeformed shape under gravity, the tip oscillates
    about the static sag m g L^4 / (8 EI) (mean over whole periods, 1.5%)."""
    model = cantilever(12, gravity=(0, 0, -9.81))
    T1 = 1 / solve_modes(model, count=1).frequencies_hz[0]
    sag = solve_static(model).H[-1, 0, 2]
    sim = Transient(model, rho_inf=1.0, tol=1e-9)
    _, p = run(sim, 4 * T1, T1 / 80, model.stations["tip"].node)
    assert p[:, 2].mean() == pytest.approx(sag, rel=1.5e-2)
    assert sag == pytest.approx(-0.1 * 9.81 / (8 * 50.0), rel=2e-2)


def test_follower_distributed_load_transient_runs_and_settles():
    """A damped beam under a follower distributed load settles to the static
    follower solution (0.5% of the deflection)."""
    model = cantilever(10, sec=section(damping=5e-3))
    loads = LoadSet(distributed=[DistributedLoad("wing", np.array([0, 0, 20.0]), np.zeros(3),
                                                 follower=True)])
    st = solve_static(model, loads).H[-1, 0]
    sim = Transient(model, loads, rho_inf=0.8)
    run(sim, 1.0, 5e-3, model.stations["tip"].node)
    assert np.linalg.norm(sim.H[-1, 0] - st) < 5e-3 * abs(st[2])


def test_failed_step_keeps_last_good_state():
    """A step the Newton iterations cannot solve (one iteration allowed,
    impossible tolerance) is retried in substeps, then reported as
    SolverError with the state left at the last good step."""
    model = cantilever(6)
    sim = Transient(model, tip_load(model, force=(0, 0, 30.0)), max_iter=1, tol=1e-300)
    before = (sim.t, sim.eps.copy())
    with pytest.raises(SolverError):
        sim.step(1e-3)
    assert sim.t == before[0] and np.array_equal(sim.eps, before[1])
    assert sim.stats["failures"] == 1


def test_reset_and_solve_static():
    model = cantilever(8)
    loads = tip_load(model, force=(0, 0, 10.0))
    sim = Transient(model, loads)
    for _ in range(5):
        sim.step(2.5e-3)
    res = sim.solve_static()
    assert np.allclose(sim.eps, solve_static(model, loads).eps, atol=1e-9)
    assert res.converged and np.all(sim.eps_dot == 0)
    sim.reset()
    assert sim.t == 0 and np.all(sim.eps == 0)
