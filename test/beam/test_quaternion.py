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


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: Z-Y-X angles (roll, pitch, yaw) whose frames take every branch of
#: Shepperd's method (w, x, y, z largest), half turns and the identity
_ANGLES = [(0.1, -0.2, 0.3), (3.0, 0.1, -0.05), (0.05, 3.0, 0.1), (-0.1, 0.05, 3.05),
           (np.pi, 0.0, 0.0), (0.0, np.pi, 0.0), (0.0, 0.0, np.pi), (0.0, 0.0, 0.0),
           (2.0, -1.0, 0.5), (-2.5, 1.2, -2.9), (1.5, 1.5, 1.5), (0.7, -3.1, 2.2)]


def _frames():
    """(n, 3, 3) axes: rows w_x, w_y, w_z = columns of R."""
    return np.array([(_rz(c) @ _ry(b) @ _rx(a)).T for a, b, c in _ANGLES])


#: quaternions_from_axes of _frames() by the numpy (vectorized Shepperd)
#: implementation the compiled kernel replaced, printed with repr
_NUMPY_REF = np.array([
    [0.06407134770607115, -0.09115754934299071, 0.15343930202422257, 0.981856172866081],
    [0.9960254416680598, -0.021369333299473645, -0.05160442821680979, 0.06938050253996891],
    [-0.048072356238542294, 0.9960254416680598, -0.021369333299473648, 0.07187294143109206],
    [-0.027227326848316018, -0.0487682077786629, 0.9974485318193057, 0.044460779955638956],
    [1.0, 0.0, 0.0, 6.123233995736766e-17],
    [0.0, 1.0, 0.0, 6.123233995736766e-17],
    [0.0, 0.0, 1.0, 6.123233995736766e-17],
    [0.0, 0.0, 0.0, 1.0],
    [0.7795895376788293, -0.06828396901752035, 0.5081902780314628, 0.35961103101994546],
    [0.08236550651249346, 0.798978237568706, -0.19378051011080247, 0.5632928307104059],
    [0.024962366328673855, 0.7048936121269539, 0.024962366328673855, 0.7084340167702012],
    [-0.8402292156603257, 0.41964892709829427, -0.17291241098542945, 0.2966663804061565],
])


def test_compiled_quaternions_match_the_numpy_reference_and_scipy():
    """The compiled Shepperd kernel reproduces the numpy implementation it
    replaced (saved above) to 1e-15 on every branch, agrees with scipy's
    Rotation (an independent implementation, sign fixed to w >= 0), and
    writes into a preallocated array, also through a strided H[:, 1:4]."""
    from scipy.spatial.transform import Rotation

    axes = _frames()
    q = quaternions_from_axes(axes)
    np.testing.assert_allclose(q, _NUMPY_REF, rtol=0, atol=1e-15)
    assert np.all(q[:, 3] >= 0.0)
    sp = Rotation.from_matrix(np.transpose(axes, (0, 2, 1))).as_quat()   # x, y, z, w
    sp *= np.where(sp[:, 3] < 0, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(q, sp, rtol=0, atol=1e-15)
    # a random set (scipy's reference) and the node layout H (n, 4, 3)
    rng = np.random.default_rng(3)
    R = Rotation.random(40, random_state=rng)
    H = np.zeros((40, 4, 3))
    H[:, 0] = rng.normal(size=(40, 3))
    H[:, 1:4] = np.transpose(R.as_matrix(), (0, 2, 1))
    out = np.full((40, 4), np.nan)
    res = quaternions_from_axes(H[:, 1:4], out=out)
    assert res is out
    sp = R.as_quat()
    sp *= np.where(sp[:, 3] < 0, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(out, sp, rtol=0, atol=1e-15)
    # a single frame given as (3, 3)
    np.testing.assert_allclose(quaternions_from_axes(axes[8]), _NUMPY_REF[8:9], atol=1e-15)
