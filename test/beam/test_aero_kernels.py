"""The compiled strip kernels (aero/_kernels.py) behind AeroModel:
their per-strip analytic derivatives in motion, every input group,
against central differences of the loads themselves (the definition of the
derivative) and against complex steps through the complex specialization
of the public strip_loads (exact to round-off: the reference the analytic
tangent must meet to 1e-10), and the scatter of strip loads onto repeated
nodes.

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


GROUPS = ("H", "Hd", "Hdd", "mu", "delta", "gust", "gust_rate")


def complex_step_tangent(aero, x, body, steady, h=1e-30):
    """Test-only reference for the analytic tangent: complex-step
    derivatives (Im f(x + i h) / h, exact to round-off: no subtractive
    cancellation) of every strip's (f, mu_dot) through the complex
    specialization of the public strip_loads, one input column of every
    strip at a time (a strip's loads depend on its own inputs only; the
    flap deflections are shared, so their column is each strip's own
    derivative too).  Returns node_jacobians' layout: name -> (df (n, 12,
    m), dm (n, N, m))."""
    n = aero.n
    out = {}
    for g in GROUPS:
        base = np.asarray(x[g])
        m = base.size if g == "delta" else base[0].size
        df = np.empty((n, 12, m))
        dm = np.empty((n, aero.N, m))
        for k in range(m):
            z = np.array(base, complex)
            if g == "delta":
                z[k] += 1j * h
            else:
                z.reshape(n, -1)[:, k] += 1j * h
            f, mud = _loads(aero, dict(x, **{g: z}), body, steady)
            df[:, :, k] = f.imag.reshape(n, 12) / h
            dm[:, :, k] = mud.imag / h
        out[g] = (df, dm)
    return out


@pytest.fixture(scope="module")
def quasi_steady(moving):
    """The same wing with quasi-steady strips (lambda_0 = 0, no inflow
    rates), at the same inputs."""
    import dataclasses
    from strainbeam_ros.aero.strips import AeroModel, AeroSpec
    aero, x, body = moving
    spec = aero.spec
    qs = AeroSpec(spec.air_density, spec.freestream,
                  tuple(dataclasses.replace(sf, model="quasi_steady") for sf in spec.surfaces))
    q = AeroModel(aero.model, qs)
    assert q.quasi.all()
    return q, x, body


@pytest.mark.parametrize("case", ["unsteady", "steady", "quasi_steady"])
def test_analytic_tangent_matches_complex_step(moving, quasi_steady, case):
    """The analytic strip tangent (node_jacobians, aero/_kernels.py
    strip_tangents, docs/theory/aerodynamics.md Sec. 5.1) against complex
    steps of the load function at a deformed, rolling and pitching,
    gusty, flapped state with perturbed rates and inflow states: every
    block (d f and d mu_dot with respect to H, H', H'', mu, the flaps,
    the gust and its rate) agrees to 1e-10 of the block's largest entry,
    and to 1e-10 per entry relative where the entry is not negligible
    (above 1e-6 of the block's scale).  Steady (lambda_0 = 0) and
    quasi-steady strips take the other branches of the load function."""
    aero, x, body = quasi_steady if case == "quasi_steady" else moving
    steady = case == "steady"
    jac = aero.node_jacobians(x["H"], x["Hd"], x["Hdd"], x["mu"], steady=steady, wrt=GROUPS,
                              delta=x["delta"], v_gust=x["gust"], vdot_gust=x["gust_rate"],
                              body=body)
    ref = complex_step_tangent(aero, x, body, steady)
    nonzero = set()
    for g in GROUPS:
        for k, name in ((0, "f"), (1, "mu_dot")):
            got, want = jac[g][k], ref[g][k]
            assert got.shape == want.shape, (g, name)
            scale = float(np.abs(want).max())
            err = float(np.abs(got - want).max())
            if scale == 0.0:
                assert err == 0.0, (g, name)
                continue
            nonzero.add((g, name))
            assert err <= 1e-10 * scale, (g, name, err, scale)
            big = np.abs(want) > 1e-6 * scale
            assert np.all(np.abs(got - want)[big] <= 1e-10 * np.abs(want)[big]), (g, name)
    # the blocks that must carry a derivative: every load block (but d f /
    # d mu when lambda_0 = 0); mu_dot depends on V and w34 (H, H', the
    # gust) and on mu, not on H'', the flaps or the gust rate
    want = {(g, "f") for g in GROUPS} - ({("mu", "f")} if steady or case == "quasi_steady"
                                          else set())
    if case != "quasi_steady":
        want |= {(g, "mu_dot") for g in ("H", "Hd", "mu", "gust")}
    assert nonzero == want
    if case == "quasi_steady":
        assert not any(jac[g][1].any() for g in GROUPS)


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


@pytest.fixture(scope="module")
def stepping():
    """The flying wing stepping in a rolling, pitching motion through a
    gust with the aileron out (the transient's tangent at such an iterate)."""
    m = load_model(os.path.join(CONFIG, "hale_wing_flight.yaml"))

    def gust(t, p):
        vg = np.zeros_like(p)
        vgd = np.zeros_like(p)
        vg[:, 2] = np.sin(2 * np.pi * (t + p[:, 0] / 25.0))
        vgd[:, 2] = 2 * np.pi * np.cos(2 * np.pi * (t + p[:, 0] / 25.0))
        return vg, vgd
    tr = Transient(m, loads=LoadSet(), gust=gust)
    tr.set_inputs(flaps=np.full(len(tr.aero.flap_names), np.radians(2.0)))
    tr.solve_static()
    tr.set_body_motion((0.5, -0.3, 0.1), (0.2, 0.1, -0.1))
    for _ in range(10):
        tr.step(2.5e-3)
    return tr


def test_iteration_blocks_are_the_linear_blocks_along_the_increment(stepping):
    """AeroModel.iteration_blocks (one chain of the node derivatives
    combined along the Newton increment (1, gp, bp)) against the separate
    blocks of linear_blocks at the same moving, gusty, flapped iterate:
    T_A = K_A + gp C_A - bp M_A, W = W_eps + gp W_epsd, the diagonal blocks
    of A_mu, the same G_mu (round-off); and the transient's coupled
    iteration matrix solves like the dense one assembled from the separate
    blocks."""
    tr = stepping
    aero, sys_ = tr.aero, tr.sys
    h = 2.5e-3
    bp, gp, cmu = 1.0 / (0.25 * h * h), 0.5 / (0.25 * h), 0.5 * h
    rng = np.random.default_rng(5)
    q = tr.q + 1e-3 * rng.standard_normal(tr.q.shape)
    v = tr.v + 1e-2 * rng.standard_normal(tr.q.shape)
    qdd = tr.qdd + 1e-1 * rng.standard_normal(tr.q.shape)
    mu = tr.mu + 0.05 * rng.standard_normal(tr.mu.shape)
    t1 = tr.t + h
    st = sys_.kin.evaluate(q.reshape(-1, 4), order=2, direction=v.reshape(-1, 4))
    Hd = st.forward(v)
    acc = st.forward(qdd) + st.accel_quadratic(Hdot=Hd)
    vg, vgd = tr._gust(t1, st.H)
    nd = aero.nodes
    kw = dict(delta=tr._flaps(t1), v_gust=vg, vdot_gust=vgd, body=tr._air(t1))
    assert np.abs(kw["delta"]).max() > 0 and np.abs(vg).max() > 0
    lb = aero.linear_blocks(st, mu, Hd[nd], acc[nd], inputs=False, **kw)
    it = aero.iteration_blocks(st, mu, Hd[nd], acc[nd], bp, gp, **kw)

    def close(a, b):
        return np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
    assert close(it["T_A"], lb["K_A"] + gp * lb["C_A"] - bp * lb["M_A"])
    assert close(it["W"], lb["W_eps"] + gp * lb["W_epsd"])
    assert close(it["G_mu"], lb["G_mu"])
    nss, N = it["A_mu_blocks"].shape[:2]
    Amu = lb["A_mu"].reshape(nss, N, nss, N).copy()
    ar = np.arange(nss)
    assert np.array_equal(Amu[ar, :, ar, :], it["A_mu_blocks"])
    Amu[ar, :, ar, :] = 0.0
    assert not Amu.any()
    # the coupled iteration matrix, dense, from the separate blocks
    from strainbeam_ros.beam.body_motion import body_tangent, gyroscopic
    _, dR, _ = sys_.external_force(st, tr.loads, t1, tangent=True)
    S = (bp * (sys_.M_FF(st) + lb["M_A"]) + gp * (sys_.C - lb["C_A"]) + sys_.K - dR
         - lb["K_A"])
    body = tr.body_state(t1)
    assert body is not None and body.rotating
    S = S + body_tangent(sys_, st, body, Hd) + gp * gyroscopic(sys_, st, body)
    nm = lb["A_mu"].shape[0]
    T = np.block([[S, -lb["G_mu"]],
                  [-(lb["W_eps"] + gp * lb["W_epsd"]), np.eye(nm) / cmu - lb["A_mu"]]])
    fac = tr._tangent_aero(q, v, qdd, mu, h, bp, gp, cmu)
    b = rng.standard_normal(T.shape[0])
    x = fac.solve(b.copy())
    assert np.abs(T @ x - b).max() <= 1e-9 * np.abs(T).max() * np.abs(x).max()
