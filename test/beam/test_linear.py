"""Linear state-space model (beam/linear.py, `strainbeam linearize`) of
the HALE wing with air (config/hale_wing_aero.yaml) at 25 m/s.

Checks, each against an independent solution:
* its eigenvalues in near-vacuum (rho = 1e-9 kg/m^3) are the structural
  modes (beam/modal.py, an independent eigen-solve of K and M_FF): the
  air adds nothing, so relative 1e-6;
* its DC gains from flap and tip force to the tip deflection equal central
  differences of the nonlinear static aeroelastic solution (1e-5: the
  O(delta^2) error of the differences);
* its response to a small 1-cosine gust (inputs gust:z and gust_rate:z,
  simulated exactly for piecewise-linear inputs with scipy.signal.lsim)
  equals the nonlinear Transient to 5e-4 of the peak at dt = 0.005 s,
  the difference falling at second order in dt (the generalized-alpha
  time discretization error, not a model difference);
* the .npz and .mat files written by the CLI load back unchanged.
"""

import numpy as np
import pytest
import scipy.io
from scipy.signal import lsim

from strainbeam_ros.aero.strips import AeroSpec
from strainbeam_ros.beam.transient import Transient
from strainbeam_ros.beam.linear import state_space
from strainbeam_ros.beam.modal import solve_modes
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.formats.load_file import loads_from_dict
from strainbeam_ros.formats.model_file import load_model

from test_cli import CONFIG, run

HALE = CONFIG / "hale_wing_aero.yaml"


def test_eigenvalues_in_vacuum_are_the_structural_modes():
    m = load_model(HALE)
    m.aero = AeroSpec(1e-9, m.aero.freestream, m.aero.surfaces)
    ssm = state_space(m, inputs=["flap:aileron"], outputs=["station:tip:z"])
    ev = np.linalg.eigvals(ssm.A)
    w = np.sort(np.abs(ev.imag[ev.imag > 1e-3]))
    m.aero = None
    modes = solve_modes(m, count=6)
    for om in modes.omega:
        assert np.min(np.abs(w - om)) < 1e-6 * om


def test_dc_gains_match_the_nonlinear_static_solution():
    m = load_model(HALE)
    ssm = state_space(m, inputs=["flap:aileron", "force:tip:z"],
                      outputs=["station:tip:z", "root:wing:My"])
    dc = -ssm.C @ np.linalg.solve(ssm.A, ssm.B)
    tip = m.stations["tip"].node
    e0 = m.member_elements("wing")[0]
    k = m.sections[e0].stiffness[2]

    def static(d):
        res = solve_static(m, loads_from_dict(d, m))
        return np.array([res.H[tip, 0, 2], k @ (res.eps[e0] - m.eps0[e0])])

    h = 1e-3
    fd_flap = (static({"flaps": [{"name": "aileron", "deflection": h}]})
               - static({"flaps": [{"name": "aileron", "deflection": -h}]})) / (2 * h)
    P = 0.05
    fd_force = (static({"point_loads": [{"station": "tip", "force": [0, 0, P]}]})
                - static({"point_loads": [{"station": "tip", "force": [0, 0, -P]}]})) / (2 * P)
    np.testing.assert_allclose(dc[:, 0], fd_flap, rtol=1e-5)
    np.testing.assert_allclose(dc[:, 1], fd_force, rtol=1e-5)
    assert fd_flap[0] > 0 and fd_force[0] > 0        # trailing edge down lifts the tip


def one_cos(t, w0, L, V, t0):
    x = V * (t - t0)
    inside = (x >= 0) & (x <= L)
    w = np.where(inside, 0.5 * w0 * (1 - np.cos(2 * np.pi * x / L)), 0.0)
    wd = np.where(inside, 0.5 * w0 * np.sin(2 * np.pi * x / L) * 2 * np.pi * V / L, 0.0)
    return w, wd


def test_gust_response_nonlinear_vs_linear():
    m = load_model(HALE)
    w0, L, V, t0, T = 0.05, 10.0, 25.0, 0.05, 1.5
    ssm = state_space(m, inputs=["gust:z", "gust_rate:z"], outputs=["station:tip:z"])
    tt = np.linspace(0.0, T, 6001)
    w, wd = one_cos(tt, w0, L, V, t0)
    _, y, _ = lsim((ssm.A, ssm.B, ssm.C, ssm.D), np.stack([w, wd], 1), tt)
    loads = loads_from_dict({"gusts": [{"type": "one_minus_cosine", "length": L,
                                        "amplitude": w0, "start": t0}]}, m)
    tip = m.stations["tip"].node
    errs = []
    for dt in (0.01, 0.005):
        tr = Transient(m, loads=loads, rho_inf=0.9, tol=1e-9)
        ts, zs = [0.0], [0.0]
        while tr.t < T - 1e-9:
            tr.step(dt)
            ts.append(tr.t)
            zs.append(tr.H[tip, 0, 2])
        zl = np.interp(ts, tt, y)
        peak = np.abs(zl).max()
        assert peak > 1e-2
        errs.append(np.abs(np.array(zs) - zl).max() / peak)
    # measured 7.5e-4 and 1.8e-4: second order in dt, the small-amplitude
    # nonlinearity (tip 1.7 cm on 16 m) far below
    assert errs[1] < 5e-4 and 3.0 < errs[0] / errs[1] < 5.0


def test_cli_writes_npz_and_mat(tmp_path):
    for ext in ("npz", "mat"):
        out = tmp_path / f"ss.{ext}"
        proc = run("linearize", HALE, "--inputs", "flap:aileron,force:tip:z",
                   "--outputs", "gauge:root_upper,station:tip:z", "--out", out)
        assert proc.returncode == 0, proc.stderr
        d = np.load(out) if ext == "npz" else scipy.io.loadmat(out)
        assert d["A"].shape == (392, 392) and d["B"].shape == (392, 2)
        assert d["C"].shape == (2, 392) and d["D"].shape == (2, 2)
        names = [str(np.ravel(x)[0]) if ext == "mat" else str(x)
                 for x in np.ravel(d["input_names"])]
        assert names == ["flap:aileron", "force:tip:z"]
    proc = run("linearize", HALE, "--inputs", "flap:rudder", "--out", tmp_path / "x.npz")
    assert proc.returncode == 2 and "flap:rudder" in proc.stderr


def test_flap_step_nonlinear_vs_linear_and_sweep_eigenvalues():
    """A 0.01 rad aileron deflection ramped in over 0.1 s (a step smoothed so
    that the time discretization stays second order) on the HALE wing at
    25 m/s: the nonlinear Transient (flap schedule from a load file)
    against the linear model's response (lsim, exact for piecewise-linear
    inputs), within 1e-3 of the peak (time discretization at dt = 5 ms);
    and the state matrix's eigenvalues are the flutter sweep's at 25 m/s."""
    from strainbeam_ros.beam.flutter import flutter_sweep
    m = load_model(HALE)
    ssm = state_space(m, inputs=["flap:aileron"], outputs=["station:tip:z"])
    ev = np.sort_complex(np.linalg.eigvals(ssm.A))
    sw = np.sort_complex(flutter_sweep(m, [25.0, 26.0], refine=False).sweep[0]["eigenvalues"])
    assert np.abs(ev - sw).max() < 1e-8 * np.abs(ev).max()
    d0, t0, t1, T, dt = 0.01, 0.02, 0.12, 1.0, 0.005
    tt = np.linspace(0.0, T, 4001)
    u = d0 * np.clip((tt - t0) / (t1 - t0), 0.0, 1.0)
    _, y, _ = lsim((ssm.A, ssm.B, ssm.C, ssm.D), u[:, None], tt)   # exact for this input
    loads = loads_from_dict({"flaps": [{"name": "aileron", "deflection": d0,
                                        "signal": {"type": "ramp", "t0": t0, "t1": t1}}]}, m)
    tr = Transient(m, loads=loads, rho_inf=0.9, tol=1e-9)
    tip = m.stations["tip"].node
    ts, zs = [0.0], [0.0]
    while tr.t < T - 1e-9:
        tr.step(dt)
        ts.append(tr.t)
        zs.append(tr.H[tip, 0, 2])
    zl = np.interp(ts, tt, y)
    assert np.abs(zl).max() > 1e-2
    assert np.abs(np.array(zs) - zl).max() < 1e-3 * np.abs(zl).max()
