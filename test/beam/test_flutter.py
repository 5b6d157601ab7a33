"""Flutter and divergence of clamped wings from the linear aeroelastic
model about the static equilibrium (beam/flutter.py) against published
values and the strip-theory closed form.

References:
* Patil, Hodges & Cesnik, J. Aircraft 38(1), 88-94 (2001), the HALE wing
  (config/hale_wing_aero.yaml), linear about the undeformed wing: flutter
  32.21 m/s at 22.61 rad/s, divergence 37.29 m/s.
* Goland, J. Appl. Mech. 12 (1945) wing (config/goland_wing.yaml) with
  strip theory: flutter about 137 m/s at about 70 rad/s, divergence about
  252 m/s (the commonly quoted benchmark values; the papers themselves
  were not available here to re-check the last digit).
* Strip-theory torsional divergence of a uniform clamped wing:
  q_D = pi^2 GJ / (4 L^2 c e cl_alpha), e = b (1/2 + a) (Bisplinghoff,
  Ashley & Halfman 1955, Sec. 8-2; docs/validation.md).

Tolerances: 2% on flutter speed and frequency (the Peters N = 8
truncation shifts the typical-section flutter speed by 0.2%, the codes the
published numbers come from differ among themselves by about 1%, and
16 elements); divergence against the closed form 0.3% (the O(ds^2) error
of 16 elements, checked by its rate).
"""

import json
import math

import numpy as np

from strainbeam_ros.beam.flutter import flutter_sweep, linearize
from strainbeam_ros.formats.model_file import load_model, model_from_dict
from strainbeam_ros.formats.checker import read_yaml

from test_cli import CONFIG, run


def q_divergence(GJ, L, c, ref, cla=2 * math.pi):
    a = 2 * ref - 1
    e = 0.5 * c * (0.5 + a)
    return math.pi ** 2 * GJ / (4 * L * L * c * e * cla)


def test_hale_wing_flutter_and_divergence():
    m = load_model(CONFIG / "hale_wing_aero.yaml")
    r = flutter_sweep(m, [31.0, 33.0, 36.0, 38.0])
    assert abs(r.flutter_speed / 32.21 - 1) < 0.02
    assert abs(2 * math.pi * r.flutter_frequency_hz / 22.61 - 1) < 0.02
    Vd = math.sqrt(2 * q_divergence(1e4, 16.0, 1.0, 0.5) / 0.0889)
    assert abs(r.divergence_speed / Vd - 1) < 3e-3
    assert abs(r.divergence_speed / 37.29 - 1) < 0.01
    # below flutter every root decays, above one oscillatory root grows
    g = [p["growth_oscillatory"] for p in r.sweep]
    assert g[0] < 0 < g[1]


def test_goland_wing_flutter_and_divergence():
    m = load_model(CONFIG / "goland_wing.yaml")
    r = flutter_sweep(m, [130.0, 140.0, 245.0, 255.0])
    assert abs(r.flutter_speed / 137.0 - 1) < 0.02
    assert abs(2 * math.pi * r.flutter_frequency_hz / 70.0 - 1) < 0.02
    c = 6 * 0.3048
    Vd = math.sqrt(2 * q_divergence(9.88e5, 20 * 0.3048, c, 0.33) / 1.225)
    assert abs(r.divergence_speed / Vd - 1) < 3e-3


def test_divergence_converges_to_closed_form_with_elements():
    """Real-root crossing of the linear model (bisected) vs q_D: the error
    falls by about 4 from 4 to 8 elements (second order)."""
    from scipy.optimize import brentq
    data, _ = read_yaml(CONFIG / "goland_wing.yaml")
    c = 6 * 0.3048
    Vd = math.sqrt(2 * q_divergence(9.88e5, 20 * 0.3048, c, 0.33) / 1.225)
    errs = []
    for n in (4, 8):
        data["members"][0]["elements"] = n
        m = model_from_dict(data)

        def real_root(V):
            ev = linearize(m, speed=V).eigenvalues()
            return ev[np.abs(ev.imag) < 1e-6 * np.abs(ev).max()].real.max()

        errs.append(abs(brentq(real_root, 0.9 * Vd, 1.1 * Vd, xtol=1e-6) / Vd - 1))
    assert errs[1] < 0.35 * errs[0] and errs[1] < 3e-3


def test_flutter_cli_json():
    proc = run("flutter", CONFIG / "goland_wing.yaml", "--speeds", "130:140:10", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert set(doc) == {"flutter_speed", "flutter_frequency_hz", "divergence_speed", "sweep",
                        "modes"}              # modes: test/beam/test_flutter_tracking.py
    assert 130 < doc["flutter_speed"] < 140 and doc["divergence_speed"] is None
    assert [p["speed"] for p in doc["sweep"]] == [130.0, 140.0]
    ev = np.array(doc["sweep"][0]["eigenvalues"])
    assert ev.shape[1] == 2 and ev.shape[0] == 2 * 64 + 33 * 8


def test_flutter_cli_refuses_a_model_without_aero():
    proc = run("flutter", CONFIG / "hale_wing.yaml", "--speeds", "10:20:5")
    assert proc.returncode == 2 and "aero" in proc.stderr
    proc = run("flutter", CONFIG / "goland_wing.yaml", "--speeds", "20:10:5")
    assert proc.returncode == 2 and "V0 < V1" in proc.stderr


def test_static_cli_reports_air_loads(tmp_path):
    """A very stiff HALE wing at 2 deg root incidence: total lift q c L
    cl_a alpha and the root bending moment lift L/2 (closed form, 1e-4:
    the stiff wing still twists ~1e-5 rad)."""
    data, _ = read_yaml(CONFIG / "hale_wing_aero.yaml")
    th = math.radians(2.0)
    data["members"][0]["root"]["axes"] = [[0, -1, 0], [math.cos(th), 0, math.sin(th)],
                                          [-math.sin(th), 0, math.cos(th)]]
    data["members"][0]["section"]["stiffness"] = {"EA": 1e12, "GJ": 1e9, "EIy": 1e10,
                                                  "EIz": 1e12}
    import yaml
    path = tmp_path / "stiff.yaml"
    path.write_text(yaml.safe_dump(data))
    proc = run("static", path, "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)["aero"]
    q = 0.5 * 0.0889 * 25.0 ** 2
    Lt = q * 1.0 * 16.0 * 2 * math.pi * th
    assert abs(doc["total_lift"] / Lt - 1) < 1e-4
    assert abs(doc["total_force"][2] / Lt - 1) < 1e-4
    assert abs(doc["root_moment"]["wing"][0] / (-Lt * 8.0) - 1) < 1e-4
    assert len(doc["strips"]) == 33
    text = run("static", path).stdout
    assert "total lift" in text and "lift [N/m]" in text


def test_transient_cli_of_an_aero_model_flies_its_gust(tmp_path):
    """`strainbeam transient` of a model with aero integrates the air loads
    (Transient): a 1-cosine upgust lifts the tip; the same run without
    the gust stays at rest (zero incidence, no gravity)."""
    loads = tmp_path / "gust.yaml"
    loads.write_text("gusts:\n  - {type: one_minus_cosine, length: 5.0, amplitude: 0.5}\n")
    quiet = tmp_path / "none.yaml"
    quiet.write_text("point_loads: []\n")
    rows = {}
    for name, path in (("gust", loads), ("none", quiet)):
        proc = run("transient", CONFIG / "hale_wing_aero.yaml", "--loads", path,
                   "--duration", "0.4", "--dt", "0.02", "--quiet")
        assert proc.returncode == 0, proc.stderr
        lines = proc.stdout.strip().splitlines()
        hdr = lines[0].split(",")
        rows[name] = np.array([float(x) for x in lines[-1].split(",")])[hdr.index("tip.z")]
    assert rows["gust"] > 1e-3 and abs(rows["none"]) < 1e-12
