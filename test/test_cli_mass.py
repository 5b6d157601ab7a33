"""``strainbeam static``: mass properties and the one-exchange added mass
(docs/cosimulation.md), and config/hale_aircraft.yaml.

References: the uniform-rod closed form of the default wing (12 kg,
centre at mid-span, m L^2/12 plus the section inertia; Patil, Hodges &
Cesnik 2001 values); the rigid-body mass matrix as the upper bound of the
added mass; the aircraft's members are clamped separately, so its wing
halves have the single wing's frequencies and mirror each other.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from strainbeam_ros.cli import main

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"


def call(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _no_gravity(tmp_path, name):
    text = (CONFIG / name).read_text().replace("gravity: [0.0, 0.0, -9.81]",
                                               "gravity: [0.0, 0.0, 0.0]")
    path = tmp_path / name
    path.write_text(text)
    return path


def test_static_json_mass_properties_of_the_undeformed_default_wing(tmp_path, capsys):
    """No gravity, no loads: the equilibrium is the undeformed wing, 12 kg
    at (0, -8, 0) m with diag(256 + 16 * 5e-4, 16 * 0.1, 256 + 16 *
    0.0995) kg m^2 about it (to round-off); no added mass without --dt."""
    code, out, err = call(capsys, "static", _no_gravity(tmp_path, "hale_wing.yaml"), "--json")
    assert code == 0, err
    doc = json.loads(out)
    mp = doc["mass_properties"]
    assert set(mp) == {"members", "total"} and list(mp["members"]) == ["wing"]
    for p in (mp["members"]["wing"], mp["total"]):
        assert set(p) == {"mass", "center_of_mass", "inertia_cm"}
        assert abs(p["mass"] - 12.0) <= 1e-12 * 12
        assert np.allclose(p["center_of_mass"], [0.0, -8.0, 0.0], rtol=0, atol=1e-12 * 8)
        J = np.diag([256.0 + 16 * 5e-4, 16 * 0.1, 256.0 + 16 * 0.0995])
        assert np.allclose(p["inertia_cm"], J, rtol=0, atol=1e-12 * 258)
    assert "added_mass" not in doc


def test_static_json_added_mass(tmp_path, capsys):
    """--dt: a 6x6 per root member, below the rigid-body mass matrix about
    the root on the diagonal (the flexible strains take part of it), the
    sway entry the whole 12 kg within 1% (extension does not yield within
    5 ms)."""
    code, out, err = call(capsys, "static", _no_gravity(tmp_path, "hale_wing.yaml"), "--json",
                          "--dt", "0.005")
    assert code == 0, err
    doc = json.loads(out)
    A = np.asarray(doc["added_mass"]["wing"])
    assert A.shape == (6, 6) and doc["added_mass_dt"] == 0.005
    # about the root: 12 kg; m L^2 / 3 = 1024 kg m^2 plus the section's
    # 16 * 5e-4 (roll, about x) and 16 * 0.0995 (yaw, about z); pitch
    # (about the span) the section's 16 * 0.1
    rigid = np.array([12.0, 12.0, 12.0, 1024 + 16 * 5e-4, 16 * 0.1, 1024 + 16 * 0.0995])
    d = np.diag(A)
    assert np.all(d > 0) and np.all(d <= rigid * (1 + 1e-9))
    assert abs(d[1] - 12.0) < 0.12 and d[2] < 6.0


def test_static_text_shows_the_mass_table(capsys):
    code, out, err = call(capsys, "static", CONFIG / "hale_wing.yaml", "--dt", "0.005")
    assert code == 0, err
    assert "mass properties at the equilibrium shape" in out
    assert "one-exchange added mass, dt = 0.005 s" in out
    line = [ln for ln in out.splitlines() if ln.startswith("(total)")][0]
    assert line.split()[1] == "12"


@pytest.mark.parametrize("dt", ["-1", "0", "nan", "x"])
def test_bad_dt_one_line(capsys, dt):
    code, _, err = call(capsys, "static", CONFIG / "hale_wing.yaml", "--dt", dt)
    assert code == 2 and err.count("\n") == 1 and "--dt" in err


def test_hale_aircraft_static_and_modes(capsys):
    """config/hale_aircraft.yaml: four root members (two 12 kg wing halves,
    two 0.75 kg tail halves at x = -10 m), mirror images of each other
    (centre of mass y opposite, equal added mass); its lowest modes are the
    single flying wing's first flap frequency, twice (the halves are
    clamped separately)."""
    code, out, err = call(capsys, "static", CONFIG / "hale_aircraft.yaml", "--json",
                          "--dt", "0.005")
    assert code == 0, err
    doc = json.loads(out)
    mem = doc["mass_properties"]["members"]
    assert list(mem) == ["wing_right", "wing_left", "tail_right", "tail_left"]
    assert abs(doc["mass_properties"]["total"]["mass"] - 25.5) <= 1e-12 * 25.5
    for r, l in (("wing_right", "wing_left"), ("tail_right", "tail_left")):
        cr, cl = np.asarray(mem[r]["center_of_mass"]), np.asarray(mem[l]["center_of_mass"])
        assert np.allclose(cr * [1, -1, 1], cl, rtol=0, atol=1e-9)
        assert np.allclose(np.diag(doc["added_mass"][r]), np.diag(doc["added_mass"][l]),
                           rtol=1e-6, atol=0)
    assert abs(mem["tail_right"]["center_of_mass"][0] + 10.0) < 1e-3
    assert abs(doc["root_wrench"]["wing_right"]["force"][2]) < 0.05 * 12 * 9.81   # trimmed
    code, out, err = call(capsys, "modes", CONFIG / "hale_aircraft.yaml", "--json",
                          "--count", "2")
    assert code == 0, err
    f = json.loads(out)["frequencies_hz"]
    code, out1, err = call(capsys, "modes", CONFIG / "hale_wing_flight.yaml", "--json",
                           "--count", "1")
    f1 = json.loads(out1)["frequencies_hz"][0]
    assert abs(f[0] - f1) <= 1e-6 * f1 and abs(f[1] - f1) <= 1e-6 * f1
