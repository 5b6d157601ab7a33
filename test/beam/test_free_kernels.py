"""The compiled per-evaluation terms of the free step (beam/_free_kernels.py)
against their closed forms in numpy (docs/theory/free-flight.md Secs. 2, 4,
5): the body rows, the rigid part's Newton-Euler rows with thrust, the
midpoint attitude update and the inflow correction with its block factors."""

import numpy as np

from strainbeam_ros.aero.strips import peters_matrices
from strainbeam_ros.beam import _free_kernels as fk
from strainbeam_ros.beam.free_flight import (BodyStep, FreeBody, RigidPart, Thruster,
                                             quat_exp, quat_multiply, quat_to_matrix)

RNG = np.random.default_rng(7)


def _rigid_numpy(beta, betad, g, m, c, Ic, thrusters, T):
    """Newton-Euler about B's origin, Sec. 2, written out with np.cross."""
    v, w = beta[:3], beta[3:]
    a = betad[:3] + np.cross(w, v)
    al = betad[3:]
    F = m * (a + np.cross(al, c) + np.cross(w, np.cross(w, c)) - g)
    M = np.cross(c, F) + Ic @ al + np.cross(w, Ic @ w)
    for th, t in zip(thrusters, T):
        fT = t * th.direction
        F, M = F - fT, M - np.cross(th.position, fT)
    return np.concatenate([F, M])


def test_rigid_rows_and_thrust():
    beta, betad, g = RNG.standard_normal(6), RNG.standard_normal(6), RNG.standard_normal(3)
    A = RNG.standard_normal((3, 3))
    Ic, c = A @ A.T + np.eye(3), RNG.standard_normal(3)
    ths = (Thruster("l", RNG.standard_normal(3), np.array([1.0, 0.0, 0.0])),
           Thruster("r", RNG.standard_normal(3), np.array([0.0, 0.6, 0.8])))
    rp = RigidPart(3.0, c, Ic, ths)
    T = np.array([4.0, -2.5])
    ref = _rigid_numpy(beta, betad, g, 3.0, c, Ic, ths, T)
    assert np.allclose(rp.residual(beta, betad, g, T), ref, rtol=1e-14, atol=1e-13)
    # no thrust: the thrusters drop out
    assert np.allclose(rp.residual(beta, betad, g), _rigid_numpy(beta, betad, g, 3.0, c, Ic,
                                                                 (), ()), rtol=1e-14, atol=1e-13)


def test_body_rows_are_the_resultant_plus_the_rigid_rows():
    """r_B = sum Y_0 (+) sum H x Y over all rows, plus the rigid rows
    (Y = inert - f), and the force scale of the rigid part's terms."""
    N = 12
    H, f, inert = (RNG.standard_normal((N, 4, 3)) for _ in range(3))
    beta, betad, g = RNG.standard_normal(6), RNG.standard_normal(6), RNG.standard_normal(3)
    body = RigidPart(2.0, RNG.standard_normal(3), np.diag([1.0, 2.0, 3.0]))

    class _Sys:
        Nw = np.ones((N, 4))
    fb = FreeBody(_Sys(), body, None, np.array([0.0, 0.0, -9.81]))
    rB, big = fb.body_rows(H, f, inert, beta, betad, g)
    Y = inert - f
    ref = np.concatenate([Y[:, 0].sum(axis=0), np.cross(H, Y).sum(axis=(0, 1))])
    ref = ref + body.residual(beta, betad, g)
    assert np.allclose(rB, ref, rtol=1e-14, atol=1e-12)
    a = betad[:3] + np.cross(beta[3:], beta[:3])
    assert np.isclose(big, max(2.0 * np.abs(a).max(), np.abs(body.inertia @ betad[3:]).max(),
                               np.abs(np.cross(beta[3:], body.inertia @ beta[3:])).max(),
                               2.0 * np.abs(g).max()), rtol=1e-14)


def test_advance_is_the_midpoint_rotation():
    z0 = RNG.standard_normal(4)
    z0 /= np.linalg.norm(z0)
    b0, b1 = RNG.standard_normal(6), RNG.standard_normal(6)
    s = BodyStep(RNG.standard_normal(3), z0, b0, np.zeros(6), np.zeros(6))
    for h in (0.01, 1e-14):               # the series branch of exp too
        z1, p1 = FreeBody.advance(s, b1, h)
        ref = quat_multiply(z0, quat_exp(0.5 * h * (b0[3:] + b1[3:])))
        ref /= np.linalg.norm(ref)
        assert np.allclose(z1, ref, rtol=0, atol=1e-15)
        pr = s.p + 0.5 * h * (quat_to_matrix(z0) @ b0[:3] + quat_to_matrix(ref) @ b1[:3])
        assert np.allclose(p1, pr, rtol=0, atol=1e-14)
    R = np.empty((3, 3))
    fk.attitude_matrix(z0, R)
    assert np.allclose(R, quat_to_matrix(z0), rtol=0, atol=1e-15)


def test_inflow_correction_solves_each_strip_block():
    """d = -(I + c (V/b) A^-1)^-1 r on the state strips, the others kept;
    partial pivoting (the blocks of a slow strip are near I, of a fast one
    dominated by A^-1)."""
    N = 6
    Ainv = np.linalg.inv(peters_matrices(N)[0])
    ss = np.array([0, 2, 3, 5])
    V, b, cmu = np.array([0.5, 20.0, 300.0, 25.0]), np.array([0.5, 1.0, 0.1, 0.7]), 0.004
    lu, piv = np.empty((4, N, N)), np.empty((4, N), np.int32)
    fk.inflow_factor_kernel(V, b, cmu, Ainv, lu, piv)
    mu, mud, mm = (RNG.standard_normal((6, N)) for _ in range(3))
    mu2, mud2, stats = np.empty_like(mu), np.empty_like(mu), np.empty(4)
    fk.inflow_correct_kernel(mu, mud, mm, ss, lu, piv, cmu, mu2, mud2, stats)
    blocks = np.eye(N)[None] + (cmu * V / b)[:, None, None] * Ainv[None]
    d = -np.linalg.solve(blocks, (mud - mm)[ss][..., None])[..., 0]
    assert np.allclose(mud2[ss] - mud[ss], d, rtol=1e-13, atol=1e-14)
    assert np.allclose(mu2[ss] - mu[ss], cmu * d, rtol=1e-13, atol=1e-16)
    assert np.array_equal(mu2[[1, 4]], mu[[1, 4]]) and np.array_equal(mud2[[1, 4]], mud[[1, 4]])
    assert np.allclose(stats, [np.abs(mud - mm)[ss].max(), np.abs(mm[ss]).max(),
                               np.abs(mud[ss]).max(), np.abs(mu[ss]).max()], rtol=0, atol=0)
