"""``strainbeam modes MODEL --state STATE`` (strainbeam_ros/cli/flight.py):
the flight and elastic modes about a trim state file written by ``trim
--out``, linearized without trimming again (aero/flight_modes.py, which
takes the file's TrimState as it takes a TrimResult).  The modes' physics
is tested in test/beam/test_trim_modes.py; here the file must give the
modes of the trim it was written from, and bad files one-line refusals."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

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


def _json(capsys, argv):
    code = main(argv)
    text, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(text)


def _eig(modes):
    return np.array([complex(*m["eigenvalue"]) for m in modes])


def test_modes_state_equals_modes_trim(tmp_path, capsys):
    """``trim --out`` then ``modes --state`` gives the eigenvalues of
    ``modes --trim`` with the same options to 1e-12 x max(1, |lambda|)
    [1/s].  Why that tolerance: the state file writes every float with
    Python's repr (17 significant digits, round-trip exact: checked below,
    the strains read back equal the trim's bit for bit), so both paths
    linearize the same state and a deterministic run agrees exactly
    (measured: 0.0; the JSON's 12 significant digits round both alike).  It is far below the linearization's own sensitivity:
    the central differences (step 1e-6) amplify a change of the strains of
    1e-12 relative into 2e-5 relative in the eigenvalues (measured), so a
    state that is not the trim's (re-trimmed, rounded in the file) fails."""
    st = tmp_path / "trim.json"
    opts = ["--speed", "25", "--climb-angle", "0.01", "--controls", "elevator"]
    assert main(["trim", str(FREE), *opts, "--out", str(st)]) == 0
    capsys.readouterr()
    a = _json(capsys, ["modes", str(FREE), "--trim", *opts, "--count", "3", "--json"])
    b = _json(capsys, ["modes", str(FREE), "--state", str(st), "--count", "3", "--json"])
    ref = trim(load_model(FREE), 25.0, climb_angle=0.01, controls=["elevator"])
    s = load_state(st)
    assert np.array_equal(s.eps, ref.eps) and np.array_equal(s.flight.velocity,
                                                             ref.flight.velocity)
    assert s.bank == 0.0 and s.climb_angle == 0.01
    # the same JSON (plus the file's name)
    assert set(b) == set(a) | {"state_file"} and b["state_file"] == str(st)
    assert b["about"] == "trim" and b["trim"] == a["trim"]
    for key in ("flight_modes", "rigid_body_modes"):
        la, lb = _eig(a[key]), _eig(b[key])
        assert len(la) == len(lb) > 0, key
        assert np.all(np.abs(la - lb) <= 1e-12 * np.maximum(1.0, np.abs(la))), key
    assert [m["name"] for m in b["flight_modes"]] == [m["name"] for m in a["flight_modes"]]
    fa, fb = np.array(a["frequencies_hz"]), np.array(b["frequencies_hz"])
    assert len(fb) == 3 and np.all(np.abs(fa - fb) <= 1e-12 * fa)
    # rigid_body_modes: {eigenvalue, frequency_hz = |im| / 2 pi} (as without air)
    for m in b["rigid_body_modes"]:
        assert set(m) == {"eigenvalue", "frequency_hz"}
        # both printed to 12 significant digits (cli/_common.py tolist)
        assert abs(m["frequency_hz"] - abs(m["eigenvalue"][1]) / (2 * np.pi)) \
            <= 1e-11 * m["frequency_hz"]


def test_old_state_file_reads_as_wings_level(tmp_path):
    """A state file without climb_angle, bank, sideslip (older files)
    reads them as 0, the level wings-level trim."""
    st = tmp_path / "old.json"
    d = {"strainbeam_trim_state": 1, "speed": 25.0, "pitch": 0.01, "alpha": 0.01,
         "controls": {}, "thrust": {}, "eps": [[0.0, 0.0, 0.0, 0.0]],
         "flight": {"position": [0, 0, 0], "quaternion": [1, 0, 0, 0],
                    "velocity": [25, 0, 0], "angular_velocity": [0, 0, 0]}}
    st.write_text(json.dumps(d))
    s = load_state(st)
    assert (s.bank, s.climb_angle, s.sideslip) == (0.0, 0.0, 0.0)


def test_modes_state_refusals(tmp_path):
    """Exit 2 with one line naming the file and the reason: --state with
    --trim or trim flags, an unreadable file, not a state file, a state of
    another model (element count, flap names)."""
    st = tmp_path / "trim.json"
    p = run("trim", FREE, "--speed", "25", "--controls", "elevator", "--out", st)
    assert p.returncode == 0, p.stderr
    d = json.loads(st.read_text())
    short = tmp_path / "short.json"
    short.write_text(json.dumps({**d, "eps": d["eps"][:-2]}))
    flap = tmp_path / "flap.json"
    flap.write_text(json.dumps({**d, "controls": {"aileron_x": 0.1}}))
    garbage = tmp_path / "run.csv"
    garbage.write_text("t,x\n0,1\n")
    cases = [
        (["--state", st, "--trim", "--speed", "25"], "--state and --trim exclude"),
        (["--state", st, "--speed", "25"], "takes no --speed"),
        (["--state", tmp_path / "missing.json"], f"{tmp_path / 'missing.json'}: cannot read"),
        (["--state", garbage], f"{garbage}: not a strainbeam trim state file"),
        (["--state", short], f"{short}: eps has shape"),
        (["--state", flap], f"{flap}: unknown control(s) aileron_x"),
    ]
    for args, frag in cases:
        p = run("modes", FREE, *args)
        assert p.returncode == 2, (args, p.stderr)
        lines = p.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("strainbeam: error: "), p.stderr
        assert frag in lines[0] and "Traceback" not in p.stderr, (frag, p.stderr)
