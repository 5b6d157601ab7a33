"""The compiled strip kernels (aero/_kernels.py) behind AeroModel:
their per-strip complex-step derivatives in motion, every input group,
against central differences of the loads themselves (the definition of the
derivative; nothing here is shared with the kernel's complex step but the
load function), the complex specialization of the public strip_loads, and
the scatter of strip loads onto repeated nodes.

The physics of the load function (Theodorsen, Wagner, Peters, steady strip
theory, roll damping...) is validated in test_aero.py, test_aero_body.py,
test_flutter.py and test_gust.py; the linear blocks at rest against central
differences of the generalized load in test_aero.py.
"""

import os

import numpy as np
import pytest

from strainbeam_ros.aero.strips import BodyVelocity
from strainbeam_ros.beam.loads import LoadSet
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.formats.model_file import load_model

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")


@pytest.fixture(scope="module")
def moving():
    """The flying wing (16 elements, 33 strips, aileron) a few steps into a
    rolling, pitching motion, with perturbed rates, inflow states, gust
    and flap so that every term of the load function is active."""
    m = load_model(os.path.join(CONFIG, "hale_wing_flight.yaml"))
    tr = Transient(m, loads=LoadSet())
    tr.solve_static()
    tr.set_body_motion((0.3, -0.2, 0.1), (0.5, 0.2, -0.1))
    for _ in range(10):
        tr.step(2.5e-3)
    aero = tr.aero
    rng = np.random.default_rng(7)
    st = tr.sys.kin.evaluate(tr.q.reshape(-1, 4), order=1, direction=tr.v.reshape(-1, 4))
    n = aero.n
    x = dict(H=st.H[aero.nodes].copy(),
             Hd=st.forward(tr.v)[aero.nodes] + 0.1 * rng.standard_normal((n, 4, 3)),
             Hdd=rng.standard_normal((n, 4, 3)),
             mu=tr.mu + 0.1 * rng.standard_normal(tr.mu.shape),
             delta=np.array([0.05]),
             gust=rng.standard_normal((n, 3)),
             gust_rate=rng.standard_normal((n, 3)))
    body = BodyVelocity(np.array([0.5, -0.3, 0.2]), np.array([0.3, -0.2, 0.1]),
                        np.array([1.0, 0.0, -2.0]), np.array([0.5, 0.2, -0.1]))
    return aero, x, body


def _loads(aero, x, body, steady):
    return aero.strip_loads(x["H"], x["Hd"], x["Hdd"], x["mu"], delta=x["delta"],
                            v_gust=x["gust"], vdot_gust=x["gust_rate"], body=body,
                            steady=steady)


@pytest.mark.parametrize("steady", [False, True])
def test_node_jacobians_in_motion_match_central_differences(moving, steady):
    """Every column group of node_jacobians (H, H', H'', mu, flaps, gust,
    gust rate) at a moving, rotating state against central differences of
    strip_loads, all strips at once (each strip's input k perturbed
    together: the loads of a strip depend on its own inputs only, which
    this also checks).  Step 1e-6 times the input scale for H, H' and the
    gust: truncation ~(1e-6)^2 and round-off ~1e-16/1e-6 relative, so 1e-6
    of the largest derivative in the group is far above both and far below
    any wrong term.  The loads are affine in H'', mu, the flaps and the
    gust rate (apparent mass, inflow, flap lift): there the central
    difference is exact but for round-off, and a step of 1e-2 keeps that
    round-off (eps |f| / h) below 1e-6 of the (small: thin air) apparent
    mass terms.  Steady (lambda_0 = 0): the loads do not depend on mu."""
    aero, x, body = moving
    groups = ("H", "Hd", "Hdd", "mu", "delta", "gust", "gust_rate")
    jac = aero.node_jacobians(x["H"], x["Hd"], x["Hdd"], x["mu"], steady=steady, wrt=groups,
                              delta=x["delta"], v_gust=x["gust"], vdot_gust=x["gust_rate"],
                              body=body)
    n = aero.n
    for g in groups:
        df, dm = jac[g]
        base = x[g]
        m = df.shape[2]
        assert m == (base.size if g == "delta" else base[0].size)
        affine = g in ("Hdd", "mu", "delta", "gust_rate")
        h = (1e-2 if affine else 1e-6) * max(1.0, float(np.abs(base).max()))
        fd_f = np.empty_like(df)
        fd_m = np.empty_like(dm)
        for k in range(m):
            xp, xm = dict(x), dict(x)
            if g == "delta":
                e = np.zeros(base.shape)
                e[k] = h
            else:
                e = np.zeros((n, m))
                e[:, k] = h
                e = e.reshape(base.shape)
            xp[g], xm[g] = base + e, base - e
            (fp, mp), (fm, mm) = _loads(aero, xp, body, steady), _loads(aero, xm, body, steady)
            fd_f[:, :, k] = (fp - fm).reshape(n, 12) / (2 * h)
            fd_m[:, :, k] = (mp - mm) / (2 * h)
        if g == "delta":        # all strips share the deflection: the sums are what differ
            assert np.allclose(df.sum(0), fd_f.sum(0), rtol=0, atol=1e-6 * np.abs(df).max())
        else:
            assert np.abs(df - fd_f).max() <= 1e-6 * np.abs(df).max(), g
            if np.abs(dm).max() > 0:
                assert np.abs(dm - fd_m).max() <= 1e-6 * np.abs(dm).max(), g
        if steady and g == "mu":
            assert not df.any(), g
        else:
            assert np.abs(df).max() > 0, g


def test_complex_strip_loads_agree_with_the_compiled_jacobian(moving):
    """The public strip_loads accepts complex inputs (its complex
    specialization): a complex step in one entry of H, H' and mu of every
    strip gives the same derivative as node_jacobians' per-strip step
    (round-off)."""
    aero, x, body = moving
    jac = aero.node_jacobians(x["H"], x["Hd"], x["Hdd"], x["mu"], wrt=("H", "Hd", "mu"),
                              delta=x["delta"], v_gust=x["gust"], vdot_gust=x["gust_rate"],
                              body=body)
    n = aero.n
    for g, (r, c) in (("H", (3, 2)), ("Hd", (2, 0)), ("mu", (0, 3))):
        xc = dict(x)
        z = np.array(x[g], complex)
        if g == "mu":
            z[:, c] += 1e-30j
            col = c
        else:
            z[:, r, c] += 1e-30j
            col = 3 * r + c
        xc[g] = z
        f, mud = _loads(aero, xc, body, False)
        df, dm = jac[g]
        assert np.allclose(f.imag.reshape(n, 12) / 1e-30, df[:, :, col], rtol=1e-12,
                           atol=1e-12 * np.abs(df).max())
        assert np.allclose(mud.imag / 1e-30, dm[:, :, col], rtol=1e-12,
                           atol=1e-12 * np.abs(dm).max())
        # and the real parts are the real loads (complex sqrt/atan: round-off)
        f0, m0 = _loads(aero, x, body, False)
        assert np.allclose(f.real, f0, rtol=1e-13, atol=1e-13 * np.abs(f0).max())
        assert np.allclose(mud.real, m0, rtol=1e-13, atol=1e-13 * np.abs(m0).max())


def test_full_loads_accumulate_repeated_nodes(moving):
    """full_loads scatters strip loads onto the model's nodes, summing
    strips that share a node (np.add.at semantics)."""
    aero = moving[0]
    rng = np.random.default_rng(3)
    fs = rng.standard_normal((aero.n, 4, 3))
    nodes = aero.nodes
    try:
        aero.nodes = np.concatenate([nodes[:-2], nodes[:2]])    # two strips on shared nodes
        got = aero.full_loads(fs, int(nodes.max()) + 1)
        ref = np.zeros_like(got)
        np.add.at(ref, aero.nodes, fs)
    finally:
        aero.nodes = nodes
    assert np.allclose(got, ref, rtol=0, atol=1e-15)
