"""Compiled kernels of the per-tick outputs: node quaternions (Shepperd's
method) and the flight readings (root wrench, virtual IMUs).

At 1 kHz the numpy forms of these were many small array operations each
(about 0.17 ms for the quaternions of 33 nodes and 0.15 ms for the
readings, thread CPU per tick); one compiled loop each does the same
arithmetic in a few microseconds.  Compiled once into the package's
kernel cache (:mod:`._kernel_cache`, ``_jit`` of :mod:`._exp_kernels`).
"""

from __future__ import annotations

import math

from ._exp_kernels import _jit


@_jit
def quaternions_kernel(a, out):
    """a (n, 3, 3) C-contiguous axes (rows w_x, w_y, w_z, body frame) ->
    out (n, 4) unit quaternions (x, y, z, w), w >= 0: Shepperd's method,
    the arithmetic of :func:`.quaternion.quaternions_from_axes` per row
    (R = a^T: columns w_x, w_y, w_z)."""
    n = a.shape[0]
    for m in range(n):
        # R[i, j] = a[m, j, i]
        R00 = a[m, 0, 0]
        R11 = a[m, 1, 1]
        R22 = a[m, 2, 2]
        R01 = a[m, 1, 0]
        R10 = a[m, 0, 1]
        R02 = a[m, 2, 0]
        R20 = a[m, 0, 2]
        R12 = a[m, 2, 1]
        R21 = a[m, 1, 2]
        tr = R00 + R11 + R22
        # the largest of w, x, y, z (first of equals, as argmax)
        k = 0
        best = tr
        if R00 > best:
            k = 1
            best = R00
        if R11 > best:
            k = 2
            best = R11
        if R22 > best:
            k = 3
        if k == 0:
            four = 1.0 + tr
        elif k == 1:
            four = 1.0 + R00 - R11 - R22
        elif k == 2:
            four = 1.0 + R11 - R00 - R22
        else:
            four = 1.0 + R22 - R00 - R11
        s = math.sqrt(max(four, 0.0)) * 2.0
        d0 = (R21 - R12) / s
        d1 = (R02 - R20) / s
        d2 = (R10 - R01) / s
        p01 = (R01 + R10) / s
        p02 = (R02 + R20) / s
        p12 = (R12 + R21) / s
        q4 = 0.25 * s
        if k == 0:
            x, y, z, w = d0, d1, d2, q4
        elif k == 1:
            x, y, z, w = q4, p01, p02, d0
        elif k == 2:
            x, y, z, w = p01, q4, p12, d1
        else:
            x, y, z, w = p02, p12, q4, d2
        nrm = math.sqrt(x * x + y * y + z * z + w * w)
        x /= nrm
        y /= nrm
        z /= nrm
        w /= nrm
        if w < 0.0:
            x, y, z, w = -x, -y, -z, -w
        out[m, 0] = x
        out[m, 1] = y
        out[m, 2] = z
        out[m, 3] = w


@_jit
def readings_kernel(H, Hd, has_rate, acc, f, inert, g, w_body, group_root, root_nodes,
                    imu_nodes, F, M, fsp, om):
    """Root wrench and IMU readings in one pass (beam/outputs.py; theory in
    docs/theory/outputs.md).

    H, Hd (N, 4, 3) node state and its rate (Hd read only when has_rate),
    acc (N, 4, 3) inertial accelerations, f and inert (N, 4, 3) applied
    (plus constraint) and inertial loads: the loads on the tree are
    f - inert; g (3,) gravity, w_body (3,) body angular velocity [rad/s],
    all body frame.  group_root (N,) root node of each node's tree,
    root_nodes (nr,), imu_nodes (ni,).  Writes F, M (nr, 3) [N, N m] (wing
    on body, moment about the root point) and fsp [m/s^2], om [rad/s]
    (ni, 3) in each IMU node's local frame."""
    N = H.shape[0]
    nr = root_nodes.shape[0]
    for r in range(nr):
        rn = root_nodes[r]
        F0 = 0.0
        F1 = 0.0
        F2 = 0.0
        # Y[b, c] = sum_n sum_k H[n, k, b] f[n, k, c] (moments about the origin)
        Y01 = Y02 = Y10 = Y12 = Y20 = Y21 = 0.0
        for n in range(N):
            if group_root[n] != rn:
                continue
            F0 += f[n, 0, 0] - inert[n, 0, 0]
            F1 += f[n, 0, 1] - inert[n, 0, 1]
            F2 += f[n, 0, 2] - inert[n, 0, 2]
            X01 = X02 = X10 = X12 = X20 = X21 = 0.0
            for k in range(4):
                h0 = H[n, k, 0]
                h1 = H[n, k, 1]
                h2 = H[n, k, 2]
                l0 = f[n, k, 0] - inert[n, k, 0]
                l1 = f[n, k, 1] - inert[n, k, 1]
                l2 = f[n, k, 2] - inert[n, k, 2]
                X01 += h0 * l1
                X02 += h0 * l2
                X10 += h1 * l0
                X12 += h1 * l2
                X20 += h2 * l0
                X21 += h2 * l1
            Y01 += X01
            Y02 += X02
            Y10 += X10
            Y12 += X12
            Y20 += X20
            Y21 += X21
        p0 = H[rn, 0, 0]
        p1 = H[rn, 0, 1]
        p2 = H[rn, 0, 2]
        F[r, 0] = F0
        F[r, 1] = F1
        F[r, 2] = F2
        # sum (p_n x f_n0 + w_i x f_i) - p0 x F
        M[r, 0] = (Y12 - Y21) - (p1 * F2 - p2 * F1)
        M[r, 1] = (Y20 - Y02) - (p2 * F0 - p0 * F2)
        M[r, 2] = (Y01 - Y10) - (p0 * F1 - p1 * F0)
    for i in range(imu_nodes.shape[0]):
        n = imu_nodes[i]
        a0 = acc[n, 0, 0] - g[0]
        a1 = acc[n, 0, 1] - g[1]
        a2 = acc[n, 0, 2] - g[2]
        # elastic rotation rate w_el = 1/2 sum_i w_i x w_i' (body frame)
        e0 = 0.0
        e1 = 0.0
        e2 = 0.0
        if has_rate:
            X01 = X02 = X10 = X12 = X20 = X21 = 0.0
            for k in range(1, 4):
                X01 += H[n, k, 0] * Hd[n, k, 1]
                X02 += H[n, k, 0] * Hd[n, k, 2]
                X10 += H[n, k, 1] * Hd[n, k, 0]
                X12 += H[n, k, 1] * Hd[n, k, 2]
                X20 += H[n, k, 2] * Hd[n, k, 0]
                X21 += H[n, k, 2] * Hd[n, k, 1]
            e0 = 0.5 * (X12 - X21)
            e1 = 0.5 * (X20 - X02)
            e2 = 0.5 * (X01 - X10)
        o0 = w_body[0] + e0
        o1 = w_body[1] + e1
        o2 = w_body[2] + e2
        for j in range(3):
            fsp[i, j] = H[n, 1 + j, 0] * a0 + H[n, 1 + j, 1] * a1 + H[n, 1 + j, 2] * a2
            om[i, j] = H[n, 1 + j, 0] * o0 + H[n, 1 + j, 1] * o1 + H[n, 1 + j, 2] * o2
