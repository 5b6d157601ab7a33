"""The compiled aeroelastic Newton step (beam/aero_step.py,
aero/_step_kernels.py; docs/theory/time-integration.md Sec. 3): the
condensed solve against the dense block matrix, the accepted state against
the Python-driven residual of the same equations (with a gust field, a
uniform gust and none), the mass-only refresh and the quadratic predictor.
"""

import numpy as np
import pytest

from strainbeam_ros.beam.linalg import CondensedInflow, condensed_solve_kernel, solve
from strainbeam_ros.beam.loads import LoadSet
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.formats.model_file import load_model

from test_cli import CONFIG


def test_condensed_solve_matches_the_dense_block_matrix():
    rng = np.random.default_rng(3)
    ns, n, N = 12, 5, 4
    S = rng.normal(size=(ns, ns)) + 8 * np.eye(ns)
    G = rng.normal(size=(ns, n * N))
    W = rng.normal(size=(n * N, ns))
    D = np.zeros((n * N, n * N))
    for s in range(n):
        D[s * N:(s + 1) * N, s * N:(s + 1) * N] = rng.normal(size=(N, N)) + 6 * np.eye(N)
    # strip s reaches the strains up to 2 s + 3 (root to node; the rest of
    # its columns of G and rows of W are zero: the solve skips them)
    for s in range(n):
        G[2 * s + 3:, s * N:(s + 1) * N] = 0.0
        W[s * N:(s + 1) * N, 2 * s + 3:] = 0.0
    T = np.block([[S, -G], [-W, D]])
    b = rng.normal(size=ns + n * N)
    fac = CondensedInflow.factor(S.copy(), G, W, D, N)
    assert isinstance(fac, CondensedInflow)
    x = solve(fac, b)
    ref = np.linalg.solve(T, b)
    assert np.abs(x - ref).max() < 1e-12 * np.abs(ref).max()
    # in place (the Newton loop solves into its residual buffer)
    y = b.copy()
    ptr, lo, hi = fac.runs
    assert list(zip(lo, hi)) == [(0, 2 * s + 3) for s in range(n)]
    condensed_solve_kernel(*fac.fac, fac.Dinv, fac.G, fac.DinvW, *fac.runs, y, np.empty(n * N),
                           y)
    assert np.abs(y - x).max() < 1e-14 * np.abs(x).max()
    # Sc: the condensed matrix before factoring
    assert np.allclose(fac.Sc, S - G @ np.linalg.solve(D, W), rtol=0, atol=1e-12)


def sine_gust(t, p, V=25.0):
    ph = 2 * np.pi * (t + p[:, 0] / V)
    vg, vgd = np.zeros_like(p), np.zeros_like(p)
    vg[:, 2] = np.sin(ph)
    vgd[:, 2] = 2 * np.pi * np.cos(ph)
    return vg, vgd


def rolling_wing(gust):
    tr = Transient(load_model(CONFIG / "hale_wing_flight.yaml"), loads=LoadSet(), rho_inf=0.9,
                   gust=gust)
    tr.set_inputs(flaps=np.full(len(tr.aero.flap_names), np.radians(2.0)))
    tr.solve_static()
    tr.set_body_motion((0.5, -0.3, 0.0))
    return tr


@pytest.mark.parametrize("gust", [sine_gust, (0.0, 0.0, 0.7), None],
                         ids=["field", "uniform", "none"])
def test_accepted_state_solves_the_python_driven_residual(gust):
    tr = rolling_wing(gust)
    h = 1e-3
    for _ in range(12):
        tr.step(h)
    s = tr.state
    # the structure: Transient.residual evaluates the air loads in Python
    # (strip_loads through the Python API, gust through _gust at the
    # converged strip positions), not through the kernel
    r, scale = tr.residual(s.q, s.v, s.qdd, s.t)
    assert np.abs(r).max() / scale < tr.tol
    assert tr.stats["residual"] < tr.tol
    # the inflow rows mu' - mu'_model at the same state
    rmu = tr.newton_residual(h)[tr.sys.ns:]
    ss = tr.aero.state_strips
    smu = max(np.abs(s.mud[ss]).max(),
              tr.aero.speed / tr.aero.b.min() * np.abs(s.mu[ss]).max())
    assert np.abs(rmu).max() / smu < tr.tol


def test_mass_only_refresh_replaces_most_full_refreshes():
    tr = rolling_wing(None)
    full = []
    inner = tr._tangent_aero

    def counted(*a):
        full.append(1)
        return inner(*a)
    tr._tangent_aero = counted
    for _ in range(10):
        tr.step(1e-3)
    f0, n0 = tr.stats["factorizations"], len(full)
    for _ in range(240):
        tr.step(1e-3)
        assert tr.stats["residual"] < tr.tol
    refactors = tr.stats["factorizations"] - f0
    # the rolling wing's matrix goes stale through M_FF (a refactor every
    # few steps); the mass-only refresh takes them, not the full one
    assert refactors >= 4
    assert len(full) - n0 < refactors / 2


def test_quadratic_predictor_of_aero_steps():
    tr = rolling_wing(None)
    h = 1e-3
    for _ in range(4):
        tr.step(h)
    s = tr.state
    assert s.qdd_prev2 is not None and s.mud_prev is not None
    _, _, qdd, extrapolate = tr._predict(h, quadratic=True)
    assert extrapolate
    ref = 3 * s.qdd - 3 * s.qdd_prev + s.qdd_prev2
    assert np.abs(qdd - ref).max() <= 1e-12 * np.abs(ref).max()
    # a new step size: no history of that size, the acceleration held
    _, _, qdd, extrapolate = tr._predict(2 * h, quadratic=True)
    assert not extrapolate and np.array_equal(qdd, s.qdd)


def test_quasi_steady_strips_take_the_plain_factors():
    # no inflow states: the kernel solves with the structure's factors alone
    from strainbeam_ros.formats.checker import read_yaml
    from strainbeam_ros.formats.model_file import model_from_dict
    data, _ = read_yaml(CONFIG / "hale_wing_flight.yaml")
    for surf in data["aero"]["surfaces"]:
        surf["model"] = "quasi_steady"
    tr = Transient(model_from_dict(data, "hale_wing_flight.yaml (quasi-steady)"),
                   loads=LoadSet(), rho_inf=0.9, gust=(0.0, 0.0, 0.5))
    tr.solve_static()
    tr.set_body_motion((0.5, -0.3, 0.0))
    for _ in range(20):
        tr.step(1e-3)
    assert tr.aero.n_states == 0
    assert not isinstance(tr._lu, CondensedInflow)
    r, scale = tr.residual(tr.q, tr.v, tr.qdd, tr.t)
    assert np.abs(r).max() / scale < tr.tol
