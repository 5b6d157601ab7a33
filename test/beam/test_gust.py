"""Gust fields (aero/gust.py).

* 1-cosine: the regulations' shape (w0/2)(1 - cos(2 pi x/L_g)) over the
  gust length, convected with the freestream (front reaches a strip at
  t_i = start + (p_i - p_0) . e_inf / V).
* Dryden: the filter sigma sqrt(T)(1 + sqrt(3) T s)/(1 + T s)^2 driven by
  unit white noise has variance sigma^2 (MIL-F-8785C normalization; the
  integral of its PSD); the discrete filter's stationary variance (a
  Lyapunov solve, independent of the simulation) is within 1% of it for
  dt = T/200, and a seeded record's sample variance is within its
  sampling error (15%) of that; same seed, same record.
* von Karman: the third-order rational fit carries the same normalization
  within 5%.
"""

import numpy as np
from scipy.linalg import expm, solve_discrete_lyapunov

from strainbeam_ros.aero.gust import OneMinusCosine, Turbulence, turbulence_filter


def test_one_minus_cosine_shape_and_convection():
    g = OneMinusCosine(length=20.0, amplitude=2.0, start=1.0, direction=(0, 0, 2))
    V = np.array([-10.0, 0.0, 0.0])                 # air moves toward -x
    p = np.array([[0.0, 0.0, 0.0], [-5.0, 0.0, 0.0]])  # second strip 5 m downstream
    v, vd = g(2.0, p, V)                            # 1 s after the front: x = 10 m = L/2
    assert np.allclose(v[0], [0, 0, 2.0]) and abs(vd[0, 2]) < 1e-12
    # the downstream strip sees the gust 0.5 s later: x = 5 m
    assert np.isclose(v[1, 2], 1.0 * (1 - np.cos(2 * np.pi * 5 / 20)))
    assert np.allclose(g(0.99, p, V)[0], 0) and np.allclose(g(3.01, p, V)[0][0], 0)
    # the rate is the time derivative
    h = 1e-6
    num = (g(1.7 + h, p, V)[0] - g(1.7 - h, p, V)[0]) / (2 * h)
    assert np.allclose(num, g(1.7, p, V)[1], rtol=1e-6, atol=1e-9)


def stationary_variance(kind, sigma, T, dt):
    A, B, C = turbulence_filter(kind, sigma, T)
    n = A.shape[0]
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n] = A * dt
    Z[:n, n] = B * dt
    E = expm(Z)
    P = solve_discrete_lyapunov(E[:n, :n], np.outer(E[:n, n], E[:n, n]) / dt)
    return C @ P @ C


def test_turbulence_variance_and_seed():
    sigma, L, V = 1.5, 50.0, 25.0
    T = L / V
    dt = T / 200
    var = stationary_variance("dryden", sigma, T, dt)
    assert abs(var / sigma ** 2 - 1) < 0.01
    assert abs(stationary_variance("von_karman", sigma, T, dt) / sigma ** 2 - 1) < 0.05
    a = Turbulence("dryden", sigma, L, 7, V, duration=2000.0, dt=dt)
    b = Turbulence("dryden", sigma, L, 7, V, duration=2000.0, dt=dt)
    assert np.array_equal(a.w, b.w)
    w = a.w[int(20 * T / dt):]                      # skip the start-up transient
    assert abs(w.var() / var - 1) < 0.15
    # frozen field: a strip 10 m downstream sees the record 0.4 s later
    p = np.array([[0.0, 0, 0], [-10.0, 0, 0]])
    v1 = a(100.0, p, np.array([-V, 0, 0]))[0]
    assert np.isclose(v1[1, 2], np.interp(100.0 - 10.0 / V, a.t, a.w))
