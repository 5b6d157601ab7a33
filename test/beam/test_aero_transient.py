"""Aeroelastic transient (beam/transient.py): the nonlinear beam with
Peters inflow states in one generalized-alpha step, against the exact
solution (matrix exponential) of its own linearization at small amplitude,
on the Goland wing (config/goland_wing.yaml) below and above its flutter
speed (137 m/s, see test_flutter.py).

References: Chung & Hulbert, J. Appl. Mech. 60 (1993) and Arnold & Bruls,
Multibody Syst. Dyn. 18 (2007): the scheme is second-order accurate, so the
error against expm falls by 4 when dt halves (docs/theory/time-integration.md Sec. 3; docs/validation.md).
The initial state is the real part of the flutter-mode eigenvector
(strain, strain rate, inflow states), scaled to a tip twist of ~1e-4 rad,
so the nonlinear terms are ~1e-4 of the response and the unresolved high
modes are not excited.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.beam.flutter import linearize
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.formats.checker import read_yaml
from strainbeam_ros.formats.model_file import load_model, model_from_dict

from test_cli import CONFIG


def run_mode(V, dt, T=0.5):
    m = load_model(CONFIG / "goland_wing.yaml")
    sys = BeamSystem(m)
    ns = sys.ns
    lin = linearize(m, speed=V, system=sys)
    A = lin.A
    ev, vec = np.linalg.eig(A)
    i = int(np.argmin(np.abs(ev - 70j)))          # the flutter (bending-torsion) root
    v = vec[:, i] / vec[:ns, i][np.argmax(np.abs(vec[:ns, i]))]
    x0 = np.real(v)
    x0 *= 1e-4 / (np.abs(x0[:ns]).max() * m.members[0].length)
    eps0 = lin.static.eps.ravel()
    st0 = sys.kin.evaluate(eps0.reshape(-1, 4), order=1)
    aero = sys.aero
    mu = aero.steady_states(st0.H[aero.nodes])
    mu[aero.state_strips] += x0[2 * ns:].reshape(len(aero.state_strips), -1)
    tr = Transient(m, system=sys, eps=(eps0 + x0[:ns]).reshape(-1, 4),
                       eps_dot=x0[ns:2 * ns].reshape(-1, 4), mu=mu, rho_inf=0.9, tol=1e-10)
    tip = m.stations["tip"].node
    Jtip = st0.J[tip, 0].reshape(3, -1)
    Ph = expm(A * dt)
    x = x0.copy()
    z_nl, z_lin = [], []
    for _ in range(int(round(T / dt))):
        tr.step(dt)
        x = Ph @ x
        z_nl.append(tr.H[tip, 0, 2] - st0.H[tip, 0, 2])
        z_lin.append((Jtip @ x[:ns])[2])
    return np.array(z_nl), np.array(z_lin), ev[i]


def growth(z):
    n = len(z) // 6
    return np.abs(z[-n:]).max() / np.abs(z[:n]).max()


def test_below_flutter_decays_like_the_linear_model_second_order():
    z4, l4, root = run_mode(130.0, 0.004)
    z2, l2, _ = run_mode(130.0, 0.002)
    assert root.real < 0
    e4 = np.abs(z4 - l4).max() / np.abs(l4).max()
    e2 = np.abs(z2 - l2).max() / np.abs(l2).max()
    assert e2 < 0.03
    assert 3.5 < e4 / e2 < 4.5                  # second order
    assert growth(z2) < 0.5 and abs(growth(z2) / growth(l2) - 1) < 0.01


def test_above_flutter_grows_like_the_linear_model():
    z, l, root = run_mode(145.0, 0.002)
    assert root.real > 0
    assert growth(z) > 2.0 and abs(growth(z) / growth(l) - 1) < 0.01
    assert np.abs(z - l).max() / np.abs(l).max() < 0.06


def test_static_aeroelastic_equilibrium_is_a_rest_state():
    """Started at the static equilibrium of the HALE wing at 3 deg root
    incidence with the steady inflow states (lambda = 0, i.e. mu = -g w34,
    docs/theory/aerodynamics.md Sec. 3), the transient stays there: the air loads with inflow
    equal the static ones.  With mu = 0 instead it does not (the check can
    fail)."""
    data, _ = read_yaml(CONFIG / "hale_wing_aero.yaml")
    th = math.radians(3.0)
    data["members"][0]["root"]["axes"] = [[0, -1, 0], [math.cos(th), 0, math.sin(th)],
                                          [-math.sin(th), 0, math.cos(th)]]
    m = model_from_dict(data)
    res = solve_static(m)
    assert res.H[-1, 0, 2] > 0.5                # a flexible wing, well bent
    tr = Transient(m, eps=res.eps, rho_inf=0.9, tol=1e-9)
    for _ in range(20):
        tr.step(0.01)
    assert np.abs(tr.eps - res.eps).max() < 1e-7 * np.abs(res.eps).max()
    tr0 = Transient(m, eps=res.eps, mu=np.zeros((tr.aero.n, tr.aero.N)), rho_inf=0.9)
    for _ in range(20):
        tr0.step(0.01)
    assert np.abs(tr0.eps - res.eps).max() > 1e-3 * np.abs(res.eps).max()
