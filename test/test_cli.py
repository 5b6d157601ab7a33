"""The ``strainbeam`` command line (strainbeam_ros.cli).

Error paths run the real command (``python -m strainbeam_ros``) in a
subprocess and check: non-zero exit (2 input, 3 solver), exactly one line
on stderr naming the file, key and reason, no traceback.  Success paths
check the documented JSON keys and CSV columns; their physics is checked
loosely here against Euler-Bernoulli (Table 1 beam, first flap frequency
1.8751^2 sqrt(EI_y/(m L^4)) / 2 pi = 12.52 Hz, docs/validation.md) and
in depth by the solver tests.
"""

import csv
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from strainbeam_ros.cli import main

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
TABLE1 = str(CONFIG / "paper_table1.yaml")
TABLE1_LOADS = str(CONFIG / "paper_table1_loads.yaml")
TABLE1_SINE = str(CONFIG / "paper_table1_sine.yaml")


def run(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("STRAINBEAM_TRACEBACK", None)
    return subprocess.run([sys.executable, "-m", "strainbeam_ros", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)


def assert_one_line_error(proc, code, *fragments):
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("strainbeam: error: "), lines[0]
    assert "Traceback" not in proc.stderr
    for frag in fragments:
        assert frag in lines[0], (frag, lines[0])
    return lines[0]


def call(capsys, *args):
    """In-process run of main(); (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------
# error paths (subprocess)
# --------------------------------------------------------------------------

def test_no_command():
    assert_one_line_error(run(), 2, "a command is required")


def test_missing_model_file(tmp_path):
    path = tmp_path / "missing.yaml"
    assert_one_line_error(run("static", path), 2, str(path), "No such file")


def test_bad_model_names_file_key_reason(tmp_path):
    path = tmp_path / "bad.yaml"
    text = (CONFIG / "paper_table1.yaml").read_text().replace("GJ: 80.0", "GJ: .nan")
    path.write_text(text)
    assert_one_line_error(run("modes", path), 2, str(path),
                          "members[0].section.stiffness.GJ", "must be finite")


def test_bad_argument():
    assert_one_line_error(run("transient", TABLE1, "--loads", TABLE1_SINE, "--duration", "1",
                              "--dt", "-0.1"), 2, "--dt", "> 0")


def test_solver_failure_exits_3(tmp_path):
    loads = tmp_path / "huge.yaml"
    loads.write_text("point_loads:\n  - {station: tip, force: [0, 0, 1.0e+5], "
                     "signal: {type: step}}\n")
    line = assert_one_line_error(run("transient", TABLE1, "--loads", loads, "--duration", "0.1",
                                     "--dt", "0.05", "--quiet"), 3, TABLE1, "transient")
    assert "fail" in line or "converge" in line


# --------------------------------------------------------------------------
# error paths (in process, same code)
# --------------------------------------------------------------------------

def test_bad_load_file(tmp_path, capsys):
    loads = tmp_path / "loads.yaml"
    loads.write_text("point_loads:\n  - {station: tpi, force: [0, 0, 1]}\n")
    code, out, err = call(capsys, "static", TABLE1, "--loads", loads)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("strainbeam: error: ")
    assert str(loads) in err and "point_loads[0].station" in err and "did you mean 'tip'" in err


def test_malformed_model_yaml(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text("members: [\n")
    code, _, err = call(capsys, "static", path)
    assert code == 2 and err.count("\n") == 1 and "malformed YAML" in err and "line" in err


def test_unknown_method(capsys):
    code, _, err = call(capsys, "static", TABLE1, "--method", "secant")
    assert code == 2 and err.count("\n") == 1 and "invalid choice" in err


def test_transient_loads_optional(capsys):
    # --loads is optional since issue 16 item 6 (test/test_cli_flight.py)
    code, _, err = call(capsys, "transient", TABLE1, "--duration", "0.01", "--dt", "0.01")
    assert code == 0, err


@pytest.mark.parametrize("args,frag", [
    (["modes", TABLE1, "--count", "0"], "--count"),
    (["modes", TABLE1, "--count", "two"], "--count"),
    (["transient", TABLE1, "--loads", TABLE1_SINE, "--duration", "nan", "--dt", "0.1"],
     "--duration"),
    (["transient", TABLE1, "--loads", TABLE1_SINE, "--duration", "1", "--dt", "0.1",
      "--rho-inf", "1.5"], "--rho-inf"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_arguments_one_line(capsys, args, frag):
    code, _, err = call(capsys, *args)
    assert code == 2 and err.count("\n") == 1 and frag in err
    assert err.startswith("strainbeam: error: ")


def test_unwritable_csv(tmp_path, capsys):
    out_path = tmp_path / "no_such_dir" / "out.csv"
    code, _, err = call(capsys, "transient", TABLE1, "--loads", TABLE1_SINE, "--duration",
                        "0.01", "--dt", "0.005", "--csv", out_path)
    assert code == 2 and err.count("\n") == 1 and str(out_path) in err


def test_help_and_version(capsys):
    code, out, _ = call(capsys, "--help")
    assert code == 0 and "static" in out and "transient" in out
    code, out, _ = call(capsys, "--version")
    assert code == 0 and "strainbeam" in out


# --------------------------------------------------------------------------
# success paths (need the solver modules)
# --------------------------------------------------------------------------

def test_static_json_subprocess():
    proc = run("static", TABLE1, "--loads", TABLE1_LOADS, "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["converged"] is True and doc["iterations"] >= 1
    assert set(doc["stations"]) == {"mid", "tip"}
    tip = doc["stations"]["tip"]
    assert len(tip["position"]) == 3 and len(tip["axes"]) == 3
    assert all(len(r) == 3 for r in tip["axes"])
    assert len(doc["strain"]) == 20 and all(len(e) == 4 for e in doc["strain"])
    assert len(doc["nodes"]) == 41
    assert doc["nodes"][-1] == tip["position"]
    # Fy = 200 N, Fz = 30 N: the tip moves toward +y and +z and inward
    x, y, z = tip["position"]
    assert y > 0 and z > 0 and x < 1.0
    # axes rows orthonormal
    for i in range(3):
        for j in range(3):
            dot = sum(a * b for a, b in zip(tip["axes"][i], tip["axes"][j]))
            assert dot == pytest.approx(1.0 if i == j else 0.0, abs=1e-9)
    assert set(doc["gauges"]) == {"root_upper", "root_lower"}
    assert doc["constraints"] == []


def test_static_fixed_point_matches_newton(capsys):
    code, out, _ = call(capsys, "static", TABLE1, "--loads", TABLE1_LOADS, "--json")
    assert code == 0
    newton = json.loads(out)["stations"]["tip"]["position"]
    code, out, _ = call(capsys, "static", TABLE1, "--loads", TABLE1_LOADS, "--json",
                        "--method", "fixed_point")
    assert code == 0
    doc = json.loads(out)
    assert doc["method"] == "fixed_point"
    assert doc["stations"]["tip"]["position"] == pytest.approx(newton, abs=1e-6)


def test_static_human_summary(capsys):
    code, out, err = call(capsys, "static", TABLE1, "--loads", TABLE1_LOADS)
    assert code == 0 and err == ""
    assert "converged" in out and "station" in out
    lines = [ln for ln in out.splitlines() if ln.startswith("tip ")]
    assert len(lines) == 1 and len(lines[0].split()) >= 6


def test_static_without_loads_is_undeformed(capsys):
    code, out, _ = call(capsys, "static", TABLE1, "--json")
    assert code == 0
    assert json.loads(out)["stations"]["tip"]["position"] == pytest.approx([1, 0, 0],
                                                                           abs=1e-12)


def test_modes_json(capsys):
    code, out, _ = call(capsys, "modes", TABLE1, "--count", "4", "--json")
    assert code == 0
    doc = json.loads(out)
    f = doc["frequencies_hz"]
    assert len(f) == 4 and f == sorted(f)
    f1 = 1.8751 ** 2 * math.sqrt(50.0 / 0.1) / (2 * math.pi)      # 12.52 Hz
    assert f[0] == pytest.approx(f1, rel=0.01)
    shapes = doc["mode_shapes"]
    assert len(shapes) == 4
    assert len(shapes[0]["strain"]) == 20 and len(shapes[0]["nodes"]) == 41
    assert shapes[0]["dominant_strain"] == "flat bending"
    assert doc["about"] == "undeformed state"


def test_modes_about_equilibrium(capsys):
    code, out, _ = call(capsys, "modes", TABLE1, "--loads", TABLE1_LOADS, "--json",
                        "--count", "2")
    assert code == 0
    doc = json.loads(out)
    assert doc["about"] == "static equilibrium" and len(doc["frequencies_hz"]) == 2


def test_modes_human_table(capsys):
    code, out, _ = call(capsys, "modes", TABLE1, "--count", "3")
    assert code == 0 and "frequency [Hz]" in out
    lines = out.splitlines()
    sep = next(i for i, ln in enumerate(lines) if ln.startswith("----"))
    rows = [ln.split() for ln in lines[sep + 1:] if ln.strip()]
    assert [r[0] for r in rows] == ["1", "2", "3"]
    assert all(float(r[1]) > 0 for r in rows)


def test_transient_csv_to_stdout_subprocess():
    proc = run("transient", TABLE1, "--loads", TABLE1_SINE, "--duration", "0.02",
               "--dt", "0.005")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""                  # not a terminal: no progress bar
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert [float(r["t"]) for r in rows] == pytest.approx([0, 0.005, 0.01, 0.015, 0.02])
    for col in ("tip.x", "tip.y", "tip.z", "mid.z", "tip.ry", "beam.root.k_y",
                "root_upper.strain", "iterations"):
        assert col in rows[0], col
    assert float(rows[0]["tip.x"]) == pytest.approx(1.0)
    # F_z = 30 sin(20 t) pushes the tip up: z > 0 and k_y < 0 (docs/theory/beam.md Sec. 2)
    assert float(rows[-1]["tip.z"]) > 0 and float(rows[-1]["beam.root.k_y"]) < 0


def test_transient_csv_file_and_every(tmp_path, capsys):
    out_path = tmp_path / "out.csv"
    code, out, err = call(capsys, "transient", TABLE1, "--loads", TABLE1_SINE, "--duration",
                          "0.025", "--dt", "0.005", "--every", "2", "--rho-inf", "1.0",
                          "--csv", out_path)
    assert code == 0, err
    assert str(out_path) in out                  # summary goes to stdout
    with open(out_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    # steps 2, 4 and the last (5) are written after the initial row
    assert [float(r["t"]) for r in rows] == pytest.approx([0, 0.01, 0.02, 0.025])


def test_transient_uneven_duration(tmp_path, capsys):
    out_path = tmp_path / "out.csv"
    code, _, err = call(capsys, "transient", TABLE1, "--loads", TABLE1_SINE, "--duration",
                        "0.012", "--dt", "0.005", "--csv", out_path)
    assert code == 0, err
    with open(out_path, newline="") as fh:
        t = [float(r["t"]) for r in csv.DictReader(fh)]
    assert t == pytest.approx([0, 0.005, 0.01, 0.012])


def test_shipped_hale_wing_static(capsys):
    code, out, _ = call(capsys, "static", CONFIG / "hale_wing.yaml", "--json")
    assert code == 0
    tip = json.loads(out)["stations"]["tip"]["position"]
    # right wing along -y sags under its own weight
    assert tip[1] < -10 and tip[2] < 0


def test_constraint_reactions_in_json(tmp_path, capsys):
    model = yaml.safe_load((CONFIG / "paper_table1.yaml").read_text())
    model["constraints"] = [{"name": "prop", "type": "pin", "a": {"member": "beam", "s": 1.0}}]
    path = tmp_path / "propped.yaml"
    path.write_text(yaml.safe_dump(model))
    loads = tmp_path / "loads.yaml"
    loads.write_text("point_loads:\n  - {station: mid, force: [0, 0, 10]}\n")
    code, out, err = call(capsys, "static", path, "--loads", loads, "--json")
    assert code == 0, err
    cons = json.loads(out)["constraints"]
    assert [c["name"] for c in cons] == ["prop"]
    assert len(cons[0]["force"]) == 3 and len(cons[0]["moment"]) == 3
    assert cons[0]["violation"] < 1e-8


def test_progress_bar_only_on_a_terminal():
    from strainbeam_ros.cli import Progress as _Progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    bar = _Progress(stream, 2.0, enabled=True)
    bar.update(0.5, force=True)
    bar.close()
    text = stream.getvalue()
    assert "\r[" in text and " 25.0%" in text and "100.0%" in text and text.endswith("\n")
    quiet = io.StringIO()
    bar = _Progress(quiet, 2.0, enabled=False)
    bar.update(1.0, force=True)
    bar.close()
    assert quiet.getvalue() == ""


# --------------------------------------------------------------------------
# flight-stack coupling: body motion, root wrench, IMUs
# --------------------------------------------------------------------------

HALE = ROOT / "config" / "hale_wing.yaml"
MANOEUVRE = ROOT / "config" / "manoeuvre_loads.yaml"


def test_static_json_root_wrench_and_imus(tmp_path, capsys):
    """Weight of the default wing (0.75 kg/m x 16 m) at a 2.5 g apparent
    gravity (1.5 g up plus the model's gravity): the wing pulls the body
    down by 2.5 m L g exactly (statics), and the wingtip IMU reads 2.5 g."""
    lp = tmp_path / "bm.yaml"
    lp.write_text("body_motion:\n  linear_acceleration: [0, 0, 14.715]\n")
    code, out, _ = call(capsys, "static", HALE, "--loads", lp, "--json")
    assert code == 0
    doc = json.loads(out)
    w = doc["root_wrench"]["wing"]
    assert set(w) == {"force", "moment"}
    assert w["force"][2] == pytest.approx(-0.75 * 16 * 2.5 * 9.81, rel=1e-9)
    assert w["moment"][0] > 0                 # right wing (-y) pulled down: +x moment
    tip = doc["imus"]["wingtip"]
    assert math.hypot(*tip["specific_force"]) == pytest.approx(2.5 * 9.81, rel=1e-6)
    assert tip["angular_velocity"] == pytest.approx([0, 0, 0], abs=1e-12)
    for key in ("stations", "strain", "nodes", "gauges", "constraints"):   # unchanged keys
        assert key in doc


def test_modes_with_body_motion(tmp_path, capsys):
    lp = tmp_path / "spin.yaml"
    lp.write_text("body_motion:\n  angular_velocity: [0, 0, 1.0]\n")
    code, out, _ = call(capsys, "modes", TABLE1, "--loads", lp, "--count", "4", "--json")
    assert code == 0
    spun = json.loads(out)["frequencies_hz"]
    code, out, _ = call(capsys, "modes", TABLE1, "--count", "4", "--json")
    still = json.loads(out)["frequencies_hz"]
    assert all(f > 0 for f in spun) and spun != still


def test_transient_csv_root_wrench_and_imu_columns(tmp_path, capsys):
    out_path = tmp_path / "m.csv"
    code, _, _ = call(capsys, "transient", HALE, "--loads", MANOEUVRE, "--duration", "0.06",
                      "--dt", "0.02", "--csv", out_path)
    assert code == 0
    rows = list(csv.DictReader(out_path.open()))
    cols = rows[0].keys()
    for c in ("fx", "fy", "fz", "mx", "my", "mz"):
        assert f"root.wing.{c}" in cols
    for imu in ("wingtip", "wing_mid"):
        for c in ("fx", "fy", "fz", "wx", "wy", "wz"):
            assert f"{imu}.{c}" in cols
    assert list(cols)[-1] == "iterations" and "tip.z" in cols
    # released unstressed at t = 0, the wing starts to fall: the root pulls
    # down by less than the weight, and the wingtip IMU reads less than 1 g
    fz = [float(r["root.wing.fz"]) for r in rows]
    assert all(-0.75 * 16 * 9.81 < f < 0 for f in fz)
    assert 0 <= float(rows[0]["wingtip.fz"]) < 9.81
