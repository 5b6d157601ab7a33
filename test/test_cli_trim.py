"""``strainbeam trim`` (strainbeam_ros/cli/flight.py): the documented JSON
keys, the state file, and one-line refusals.  The trim's physics is tested
in test/beam/test_trim.py (an independent rigid aircraft, a second-path
force balance); here the CLI must report the same numbers as the API."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from strainbeam_ros.aero.trim import load_state, trim
from strainbeam_ros.cli import main
from strainbeam_ros.formats.model_file import load_model

ROOT = Path(__file__).resolve().parent.parent
FREE = ROOT / "config" / "hale_aircraft_free.yaml"


def run(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("STRAINBEAM_TRACEBACK", None)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return subprocess.run([sys.executable, "-m", "strainbeam_ros", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)


def test_trim_json_and_state_file(tmp_path, capsys):
    out = tmp_path / "trim.yaml"
    code = main(["trim", str(FREE), "--speed", "25", "--climb-angle", "0.02",
                 "--controls", "elevator", "--json", "--out", str(out)])
    text, err = capsys.readouterr()
    assert code == 0, err
    assert "warning" not in err, err
    d = json.loads(text)
    for k in ("pitch", "alpha", "sideslip", "controls", "thrust", "root_wrench", "residual",
              "flight", "tip_positions", "converged"):
        assert k in d, k
    assert set(d["controls"]) == {"elevator"} and set(d["thrust"]) == {"prop"}
    assert set(d["root_wrench"]) == {"wing_right", "wing_left", "tail_right", "tail_left",
                                     "fin"}
    ref = trim(load_model(FREE), 25.0, climb_angle=0.02, controls=["elevator"])
    assert d["alpha"] == pytest.approx(ref.alpha, rel=1e-11)
    assert d["thrust"]["prop"] == pytest.approx(ref.thrust["prop"], rel=1e-11)
    assert d["pitch"] == pytest.approx(d["alpha"] + 0.02, abs=1e-11)
    assert d["tip_positions"]["right_tip"]["position"][2] > 1.0
    s = load_state(out)
    assert s.controls["elevator"] == pytest.approx(d["controls"]["elevator"], rel=1e-11)
    assert math.isclose(s.speed, 25.0)


@pytest.mark.parametrize("args,frag", [
    (["--speed", "25", "--controls", "flap"], "unknown control 'flap'"),
    (["--speed", "25", "--thrusters", "jet"], "unknown thruster 'jet'"),
    (["--speed", "-3"], "--speed"),
    (["--speed", "25", "--bank", "2.0"], "--bank"),
])
def test_trim_refusals_are_one_line(args, frag):
    p = run("trim", FREE, *args)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("strainbeam: error: "), p.stderr
    assert frag in lines[0] and "Traceback" not in p.stderr


def test_unbalanced_least_squares_trim_is_flagged(capsys):
    """Without the elevator the free aircraft has two unknowns (alpha,
    thrust) for three balances (F_x, F_z, M_y): the least-squares trim stops
    with a pitching moment left.  The CLI keeps its numbers and exit code
    and says on stderr that the aircraft is not in equilibrium."""
    code = main(["trim", str(FREE), "--speed", "25", "--json"])
    text, err = capsys.readouterr()
    d = json.loads(text)
    assert code == 0 and d["residual"]["relative"] > 1e-3
    assert "warning" in err and "balances unsatisfied" in err and "--controls" in err, err


def test_trim_needs_aero():
    p = run("trim", ROOT / "config" / "paper_table1.yaml", "--speed", "25")
    assert p.returncode == 2 and "needs a model with an 'aero' block" in p.stderr, p.stderr


def test_modes_trim_json(capsys):
    """``modes --trim``: flight modes named, elastic frequencies apart; the
    numbers are those of aero/flight_modes.py (tested against a rigid
    aircraft in test/beam/test_trim_modes.py)."""
    code = main(["modes", str(FREE), "--trim", "--speed", "25", "--controls", "elevator",
                 "--count", "3", "--json"])
    text, err = capsys.readouterr()
    assert code == 0, err
    d = json.loads(text)
    names = {m["name"] for m in d["flight_modes"]}
    assert {"phugoid", "short_period", "dutch_roll", "roll", "spiral"} <= names
    for m in d["flight_modes"]:
        assert set(m) >= {"name", "eigenvalue", "frequency_hz", "damping_ratio"}
        assert len(m["eigenvalue"]) == 2
    assert len(d["frequencies_hz"]) == 3 and d["frequencies_hz"][0] > 0.5
    assert d["rigid_body_modes"] and d["trim"]["controls"]["elevator"] > 0


def test_modes_trim_needs_speed():
    p = run("modes", FREE, "--trim")
    assert p.returncode == 2 and "needs --speed" in p.stderr, p.stderr


def test_transient_starts_from_the_trim_state(tmp_path, capsys):
    """``transient --state`` of a trim state file: the free aircraft flies
    on at the trimmed body velocity (no --loads); the CSV's first and last
    rows carry the same body velocity (1e-8 m/s) and B advanced 25 m/s x t."""
    import csv
    import io
    st = tmp_path / "trim.json"
    assert main(["trim", str(FREE), "--speed", "25", "--controls", "elevator",
                 "--out", str(st)]) == 0
    capsys.readouterr()
    out = tmp_path / "run.csv"
    code = main(["transient", str(FREE), "--state", str(st), "--duration", "0.1",
                 "--dt", "0.005", "--csv", str(out), "--quiet"])
    assert code == 0, capsys.readouterr()[1]
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    s = load_state(st)
    for row in (rows[0], rows[-1]):
        for k, c in enumerate("xyz"):
            assert float(row[f"body.v{c}"]) == pytest.approx(s.flight.velocity[k], abs=1e-8)
    # level flight: B's world position advances at the airspeed, horizontally
    assert float(rows[-1]["body.x"]) == pytest.approx(float(rows[-1]["t"]) * 25.0, rel=1e-9)
    assert abs(float(rows[-1]["body.z"]) - 20000.0) < 1e-8      # the file's altitude
    p = run("transient", FREE, "--state", tmp_path / "run.csv", "--duration", "0.01",
            "--dt", "0.005")
    assert p.returncode == 2 and "--state" in p.stderr and "not a strainbeam trim state" \
        in p.stderr, p.stderr


def test_linearize_trim_writes_the_free_model(tmp_path, capsys):
    """``linearize --trim``: the free aircraft's A, B, C, D with names; its
    eigenvalues are the flight and elastic modes of ``modes --trim``."""
    import numpy as np
    from strainbeam_ros.aero.flight_modes import flight_modes
    out = tmp_path / "ss.npz"
    code = main(["linearize", str(FREE), "--trim", "--speed", "25", "--controls", "elevator",
                 "--inputs", "flap:elevator,thrust:prop,gust:z",
                 "--outputs", "body:wy,attitude:pitch,gauge:right_root_upper",
                 "--out", str(out)])
    text, err = capsys.readouterr()
    assert code == 0, err
    d = np.load(out)
    assert list(d["input_names"]) == ["flap:elevator", "thrust:prop", "gust:z"]
    assert d["B"].shape == (d["A"].shape[0], 3) and d["C"].shape == (3, d["A"].shape[0])
    assert len(d["state_names"]) == d["A"].shape[0] and "attitude:yaw" in list(d["state_names"])
    m = load_model(FREE)
    fm = flight_modes(m, trim(m, 25.0, controls=["elevator"]))
    ev = np.linalg.eigvals(d["A"])
    for x in fm.flight_modes:
        lam = complex(*x["eigenvalue"])
        assert np.min(np.abs(ev - lam)) < 1e-6 * max(1.0, abs(lam))
    p = run("linearize", FREE, "--trim", "--speed", "25", "--inputs", "flap:nose",
            "--out", tmp_path / "x.npz")
    assert p.returncode == 2 and "unknown input 'flap:nose'" in p.stderr, p.stderr


def test_linearize_trim_sensor_outputs(tmp_path, capsys):
    """``linearize --trim`` takes the sensor names (root wrench, IMUs, B's
    IMU, odometry) with Peters inflow (the file's unsteady strips); the
    position states are named odom:x|y|z and odom:z reads its own state;
    an unknown root member is refused by name."""
    import numpy as np
    out = tmp_path / "ss.npz"
    outs = "root_force:wing_right:z,root_moment:wing_right:x,imu:right_tip:fz,imu:body:fz,odom:z,odom:pitch"
    code = main(["linearize", str(FREE), "--trim", "--speed", "25", "--controls", "elevator",
                 "--inputs", "flap:elevator,gust:z", "--outputs", outs, "--out", str(out)])
    text, err = capsys.readouterr()
    assert code == 0, err
    d = np.load(out)
    names = list(d["state_names"])
    assert names[-3:] == ["odom:x", "odom:y", "odom:z"] and len(names) == d["A"].shape[0]
    assert any(n.startswith("inflow:") for n in names)
    assert d["C"][4, -1] == 1.0 and abs(d["D"][0, 1]) > 0 and abs(d["D"][3, 1]) > 0
    p = run("linearize", FREE, "--trim", "--speed", "25", "--outputs", "root_force:nose:z",
            "--out", tmp_path / "x.npz")
    assert p.returncode == 2 and "root_force:nose:z" in p.stderr, p.stderr
