"""beam/_output_kernels.readings_kernel against the readings' defining sums
written out independently with numpy's cross products (docs/theory/outputs.md;
beam/outputs.py docstring): the wing-on-body wrench of each root member
F = sum_n f_n0, M = sum_n [(p_n - p0) x f_n0 + sum_i w_i x f_ni] over the
nodes of its tree, and the IMU specific force W (a - g) and angular rate
W (w_body + 1/2 sum_i w_i x w_i') in the node frame (rows W of H[n, 1:])."""

from __future__ import annotations

import numpy as np

from strainbeam_ros.beam._output_kernels import readings_kernel


def test_readings_kernel_matches_the_defining_sums():
    rng = np.random.default_rng(11)
    N = 7
    H = rng.normal(size=(N, 4, 3))
    Hd = rng.normal(size=(N, 4, 3))
    acc = rng.normal(size=(N, 4, 3))
    f = rng.normal(size=(N, 4, 3)) * 100.0
    inert = rng.normal(size=(N, 4, 3)) * 10.0
    g = np.array([0.0, 0.0, -9.81])
    wb = np.array([0.1, -0.2, 0.05])
    group_root = np.array([0, 0, 0, 0, 4, 4, 4], np.intp)      # two trees
    root_nodes = np.array([0, 4], np.intp)
    imu_nodes = np.array([2, 6], np.intp)
    F, M = np.empty((2, 3)), np.empty((2, 3))
    fsp, om = np.empty((2, 3)), np.empty((2, 3))
    for has_rate in (True, False):
        readings_kernel(H, Hd, has_rate, acc, f, inert, g, wb, group_root, root_nodes,
                        imu_nodes, F, M, fsp, om)
        load = f - inert
        for r, rn in enumerate(root_nodes):
            nodes = np.flatnonzero(group_root == rn)
            Fr = load[nodes, 0].sum(axis=0)
            Mr = sum(np.cross(H[n, 0] - H[rn, 0], load[n, 0])
                     + sum(np.cross(H[n, i], load[n, i]) for i in (1, 2, 3)) for n in nodes)
            np.testing.assert_allclose(F[r], Fr, rtol=1e-13, atol=1e-12)
            np.testing.assert_allclose(M[r], Mr, rtol=1e-13, atol=1e-11)
        for i, n in enumerate(imu_nodes):
            W = H[n, 1:]
            w_el = (0.5 * sum(np.cross(H[n, k], Hd[n, k]) for k in (1, 2, 3))
                    if has_rate else np.zeros(3))
            np.testing.assert_allclose(fsp[i], W @ (acc[n, 0] - g), rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(om[i], W @ (wb + w_el), rtol=1e-13, atol=1e-13)
