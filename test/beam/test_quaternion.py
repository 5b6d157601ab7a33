"""beam/quaternion.py, the one module of the quaternion helpers: the
Hamilton product composes rotations (R(a b) = R(a) R(b), the defining
property of the Hamilton convention with scalar last), and the node-frame
quaternion of a frame inverts quat_to_matrix (up to the sign of q)."""

from __future__ import annotations

import numpy as np

from strainbeam_ros.beam.quaternion import quat_multiply, quat_to_matrix, quaternions_from_axes


def test_product_composes_rotations_and_frames_round_trip():
    rng = np.random.default_rng(7)
    for _ in range(20):
        a, b = rng.normal(size=(2, 4))
        a /= np.linalg.norm(a)
        b /= np.linalg.norm(b)
        np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)),
                                   quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-14)
        R = quat_to_matrix(a)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
        q = quaternions_from_axes(R.T[None])[0]            # rows of R.T: the axes
        np.testing.assert_allclose(q, a * np.sign(a[3]), atol=1e-12)
    # a rotation of pi/2 about z takes x to y
    qz = np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
    np.testing.assert_allclose(quat_to_matrix(qz) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                               atol=1e-15)
    # broadcast over (n, 4)
    qs = np.stack([qz, qz])
    np.testing.assert_allclose(quat_multiply(qs, qs)[:, 2:], np.tile([1.0, 0.0], (2, 1)),
                               atol=1e-15)


def test_euler_angles_invert_the_zyx_composition():
    """euler_from_matrix inverts R = Rz(yaw) Ry(pitch) Rx(roll), built here
    from the elementary rotations (not from quat_from_euler), and
    quat_from_euler builds the same R."""
    from strainbeam_ros.beam.quaternion import euler_from_matrix, quat_from_euler

    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    rng = np.random.default_rng(3)
    for _ in range(20):
        e = rng.uniform([-3.0, -1.5, -3.0], [3.0, 1.5, 3.0])
        R = rz(e[2]) @ ry(e[1]) @ rx(e[0])
        np.testing.assert_allclose(euler_from_matrix(R), e, atol=1e-12)
        np.testing.assert_allclose(quat_to_matrix(quat_from_euler(*e)), R, atol=1e-14)
