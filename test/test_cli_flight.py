"""``strainbeam`` command-line gaps for flight work (issue 16 item 6):
``transient --start static`` and without ``--loads``, ``linearize`` with
body-motion inputs and root-wrench / IMU outputs, ``flutter --json`` mode
tracks.  The physics of the linear model and of the tracking is checked
in test/beam/test_linear_body.py and test/beam/test_flutter_tracking.py;
here the commands, their options and their documented keys."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from strainbeam_ros.cli import main

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
TABLE1 = str(CONFIG / "paper_table1.yaml")
TABLE1_LOADS = str(CONFIG / "paper_table1_loads.yaml")
HALE = str(CONFIG / "hale_wing.yaml")
HALE_AERO = str(CONFIG / "hale_wing_aero.yaml")


def call(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------
# transient --start static, no --loads

def test_transient_start_static_stays_at_equilibrium(tmp_path, capsys):
    """Constant loads (the paper's Sec. 3.1 tip force, a large deflection:
    tip 0.086 m sideways) from --start static: the response is the static
    solution of ``strainbeam static`` / solve_static at every step.
    Tolerance: the transient's Newton accepts a step at a relative residual
    of 1e-6 (Transient tol), so the state may drift by about 1e-6 of the
    deflection per step; 1e-6 m over 10 steps of a 0.086 m deflection is that
    bound with margin, and 1e3 times below the 1e-3 m a start from rest
    oscillates by within one step (checked below)."""
    from strainbeam_ros.beam.static import solve_static
    from strainbeam_ros.formats.load_file import load_loads
    from strainbeam_ros.formats.model_file import load_model
    model = load_model(TABLE1)
    res = solve_static(model, load_loads(TABLE1_LOADS, model))
    tip = res.H[model.stations["tip"].node, 0]
    out = tmp_path / "s.csv"
    code, text, err = call(capsys, "transient", TABLE1, "--loads", TABLE1_LOADS,
                           "--duration", "0.01", "--dt", "0.001", "--start", "static",
                           "--csv", out)
    assert code == 0, err
    assert "start: static equilibrium" in text
    rows = read_csv(out)
    assert len(rows) == 11
    for r in rows:
        p = np.array([float(r[f"tip.{c}"]) for c in "xyz"])
        assert np.abs(p - tip).max() < 1e-6, (r["t"], p - tip)
    assert abs(tip[1]) > 0.05                     # a large deflection, not the rest shape
    # from rest (the default) the same run leaves the rest shape at once
    out2 = tmp_path / "r.csv"
    code, _, err = call(capsys, "transient", TABLE1, "--loads", TABLE1_LOADS,
                        "--duration", "0.01", "--dt", "0.001", "--csv", out2)
    assert code == 0, err
    r0 = read_csv(out2)
    assert float(r0[0]["tip.y"]) == pytest.approx(0.0, abs=1e-12)
    assert abs(float(r0[-1]["tip.y"]) - tip[1]) > 1e-3


def test_transient_without_loads_runs(tmp_path, capsys):
    """No --loads: gravity only (the HALE wing has gravity).  From rest the
    wing sags (tip z decreases); from --start static it stays at the
    gravity equilibrium (tolerance as above)."""
    out = tmp_path / "g.csv"
    code, text, err = call(capsys, "transient", HALE, "--duration", "0.02", "--dt", "0.01",
                           "--csv", out)
    assert code == 0, err
    rows = read_csv(out)
    assert float(rows[-1]["tip.z"]) < float(rows[0]["tip.z"])
    out2 = tmp_path / "gs.csv"
    code, text, err = call(capsys, "transient", HALE, "--duration", "0.02", "--dt", "0.01",
                           "--start", "static", "--csv", out2)
    assert code == 0, err
    rows = read_csv(out2)
    z = [float(r["tip.z"]) for r in rows]
    assert z[0] < -1e-3                            # the sagged equilibrium
    assert max(z) - min(z) < 1e-6


def test_transient_bad_start(capsys):
    code, _, err = call(capsys, "transient", TABLE1, "--duration", "1", "--dt", "0.1",
                        "--start", "moving")
    assert code == 2 and err.count("\n") == 1 and "--start" in err


# --------------------------------------------------------------------------
# linearize: body-motion inputs, root wrench and IMU outputs, no aero needed

def test_linearize_structural_model_with_body_inputs(tmp_path, capsys):
    out = tmp_path / "ss.npz"
    code, text, err = call(capsys, "linearize", HALE, "--inputs",
                           "body_accel:z,body_alpha:x,body_rate:y",
                           "--outputs", "root_force:wing:z,root_moment:wing:x,imu:wingtip:wx",
                           "--out", out)
    assert code == 0, err
    assert "structural, no air" in text
    d = np.load(out)
    assert list(d["input_names"]) == ["body_accel:z", "body_alpha:x", "body_rate:y"]
    assert list(d["output_names"]) == ["root_force:wing:z", "root_moment:wing:x",
                                       "imu:wingtip:wx"]
    n = d["A"].shape[0]
    assert n == 2 * 4 * 16 and d["B"].shape == (n, 3) and d["D"].shape == (3, 3)
    # feedthrough: the wing's inertia into the root force, the body rate
    # into the IMU rate (test/beam/test_linear_body.py checks the values)
    assert d["D"][0, 0] < 0 and abs(d["D"][2, 2]) > 0.5


def test_linearize_default_input_without_aero(tmp_path, capsys):
    code, text, err = call(capsys, "linearize", HALE, "--out", tmp_path / "ss.mat")
    assert code == 0, err
    assert "(body_accel:z)" in text


@pytest.mark.parametrize("args,frag", [
    (["--inputs", "flap:aileron"], "needs a model with 'aero'"),
    (["--speed", "20"], "--speed"),
    (["--outputs", "imu:nose:fz"], "an IMU of wingtip, wing_mid"),
    (["--inputs", "body_accel:w"], "body_accel:<x|y|z>"),
])
def test_linearize_bad_names_one_line(tmp_path, capsys, args, frag):
    code, _, err = call(capsys, "linearize", HALE, *args, "--out", tmp_path / "ss.npz")
    assert code == 2 and err.count("\n") == 1 and frag in err, err


# --------------------------------------------------------------------------
# flutter --json: tracked modes

def test_flutter_json_modes(capsys):
    code, text, err = call(capsys, "flutter", HALE_AERO, "--speeds", "31.5:33.5:0.5", "--json")
    assert code == 0, err
    doc = json.loads(text)
    for key in ("flutter_speed", "flutter_frequency_hz", "divergence_speed", "sweep"):
        assert key in doc
    modes = doc["modes"]
    assert modes and set(modes[0]) == {"id", "speeds", "eigenvalues", "frequency_hz",
                                       "damping_ratio", "neutral", "crosses_at"}
    assert [m["id"] for m in modes] == list(range(len(modes)))
    crossing = [m for m in modes if m["crosses_at"] is not None]
    assert len(crossing) == 1 and not crossing[0]["neutral"]
    # linear interpolation over 0.5 m/s vs the Brent-refined speed (measured
    # 0.002 m/s apart; test/beam/test_flutter_tracking.py bounds it properly)
    assert abs(crossing[0]["crosses_at"] - doc["flutter_speed"]) < 0.05
    assert any(m["neutral"] for m in modes)
    m = crossing[0]
    assert len(m["speeds"]) == len(m["eigenvalues"]) == len(m["frequency_hz"]) == 5


def test_transient_start_static_with_air(tmp_path, capsys):
    """An aero model (HALE wing at 25 m/s) with a tip force of 50 N and a
    nose-up tip moment of 50 N m: --start static begins at the static
    aeroelastic equilibrium (solve_static with the air loads: the twist
    makes lift, tip z 7.3 m against 3.3 m without air) with the steady
    inflow states, and the transient stays there (tolerance as in
    test_transient_start_static_stays_at_equilibrium, relative to a 7 m
    deflection here: 1e-6 m is 1.4e-7 of it)."""
    from strainbeam_ros.beam.static import solve_static
    from strainbeam_ros.formats.load_file import load_loads
    from strainbeam_ros.formats.model_file import load_model
    lf = tmp_path / "tip.yaml"
    lf.write_text("point_loads:\n  - {station: tip, force: [0.0, 0.0, 50.0], "
                  "moment: [0.0, -50.0, 0.0], frame: body}\n")
    model = load_model(HALE_AERO)
    res = solve_static(model, load_loads(str(lf), model))
    tip = res.H[model.stations["tip"].node, 0]
    assert tip[2] > 7.0                            # the air doubles the deflection
    out = tmp_path / "a.csv"
    code, _, err = call(capsys, "transient", HALE_AERO, "--loads", lf, "--duration", "0.05",
                        "--dt", "0.01", "--start", "static", "--csv", out)
    assert code == 0, err
    for r in read_csv(out):
        p = np.array([float(r[f"tip.{c}"]) for c in "xyz"])
        assert np.abs(p - tip).max() < 1e-6, (r["t"], p - tip)
