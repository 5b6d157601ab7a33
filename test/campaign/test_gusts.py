"""The CS-25.341(a) discrete gust (campaign/gusts.py) and per-case
turbulence seeds (campaign/cases.py).

Reference values: CS-25 Book 1, CS 25.341(a)(5)(i): U_ref = 17.07 m/s EAS
at sea level, 13.41 m/s at 15 000 ft (4572 m), 6.36 m/s at 60 000 ft
(18 288 m), linear between; U_ds = U_ref F_g (H/107)^(1/6); the gust
U(s) = U_ds/2 (1 - cos(pi s/H)), 0 <= s <= 2H.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import yaml

from strainbeam_ros.campaign import gusts
from strainbeam_ros.campaign.cases import apply_case, build_case, case_seed, expand_cases
from strainbeam_ros.campaign.spec import load_campaign
from conftest import REPO

CONFIG = REPO / "config"


def test_reference_gust_velocity_table():
    assert gusts.reference_gust_velocity(0.0) == pytest.approx(17.07, abs=1e-12)
    assert gusts.reference_gust_velocity(4572.0) == pytest.approx(13.41, abs=1e-12)
    assert gusts.reference_gust_velocity(18288.0) == pytest.approx(6.36, abs=1e-12)
    assert gusts.reference_gust_velocity(2286.0) == pytest.approx(15.24, abs=1e-12)
    assert gusts.reference_gust_velocity(11430.0) == pytest.approx(9.885, abs=1e-12)
    with pytest.raises(ValueError, match="outside"):
        gusts.reference_gust_velocity(20000.0)


def test_design_gust_velocity_and_alleviation():
    assert gusts.design_gust_velocity(107.0, 0.0) == pytest.approx(17.07, rel=1e-14)
    assert gusts.design_gust_velocity(9.0, 0.0, 0.8) == pytest.approx(
        17.07 * 0.8 * (9 / 107) ** (1 / 6), rel=1e-14)
    with pytest.raises(ValueError, match="9..107"):
        gusts.design_gust_velocity(120.0, 0.0)
    # F_g: sea level 0.5 (F_gz + F_gm), 1 at Z_mo
    Z, R1, R2 = 12500.0, 0.8, 0.7
    F0 = 0.5 * (1 - Z / 76200 + math.sqrt(R2 * math.tan(math.pi * R1 / 4)))
    assert gusts.alleviation_factor(0.0, Z, R1, R2) == pytest.approx(F0, rel=1e-14)
    assert gusts.alleviation_factor(Z, Z, R1, R2) == pytest.approx(1.0, rel=1e-14)
    assert gusts.alleviation_factor(Z / 2, Z, R1, R2) == pytest.approx((1 + F0) / 2)


def test_gust_campaign_writes_the_formula_into_the_library_gust():
    """config/campaign_gusts.yaml: each case's gust, built by the load
    file reader into the solver's 1-cosine gust, peaks at U_ds (true
    airspeed) after H and lasts 2H."""
    camp = load_campaign(CONFIG / "campaign_gusts.yaml")
    cases = expand_cases(camp)
    assert len(cases) == 20
    rho = camp.model_doc["aero"]["air_density"]
    for c in (cases[0], cases[-1]):
        model, loads = build_case(camp, c)
        H, sign = c.values["H"], c.values["sign"]
        U = 6.36 * 0.1 * (H / 107) ** (1 / 6) * math.sqrt(1.225 / rho)
        g = loads.gusts[0]
        assert model.aero.freestream[0] == c.values["speed"]
        V = abs(c.values["speed"])
        p = np.zeros((1, 3))                      # the reference point: front at t = start
        Vinf = np.array([-V, 0.0, 0.0])
        w_peak = g(0.5 + H / V, p, Vinf)[0][0, 2]
        assert w_peak == pytest.approx(sign * U, rel=1e-12)
        assert g(0.5 + 2 * H / V * (1 + 1e-9), p, Vinf)[0][0, 2] == 0.0
        assert g(0.5 + 2 * H / V * (1 - 1e-6), p, Vinf)[0][0, 2] != 0.0


def test_static_example_campaign_expands():
    camp = load_campaign(CONFIG / "campaign_static.yaml")
    cases = expand_cases(camp)
    assert [c.id for c in cases][:2] == ["F_y=-200.0,F_z=-30.0", "F_y=-200.0,F_z=0.0"]
    assert cases[-1].id == "soft_flap" and len(cases) == 10


def test_turbulence_seed_from_the_case_id(tmp_path):
    (tmp_path / "turb.yaml").write_text(yaml.safe_dump({"gusts": [
        {"type": "von_karman", "sigma": 1.0, "length_scale": 100.0, "seed": 7,
         "duration": 2.0}]}))
    doc = {"model": str(CONFIG / "hale_wing_aero.yaml"), "loads": "turb.yaml",
           "analysis": {"type": "transient", "duration": 1.0, "dt": 0.01},
           "matrix": {"sigma": {"path": "loads.gusts[0].sigma", "values": [0.5, 1.0]}}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(doc))
    camp = load_campaign(tmp_path / "c.yaml")
    cases = expand_cases(camp)
    seeds = [apply_case(camp, c)[1]["gusts"][0]["seed"] for c in cases]
    assert seeds == [zlib.crc32(f"{c.id}/gusts[0]".encode()) & 0x7FFFFFFF for c in cases]
    assert seeds[0] != seeds[1] and seeds == [case_seed(c.id, 0) for c in cases]
    assert seeds == [apply_case(camp, c)[1]["gusts"][0]["seed"] for c in cases]
    camp.turbulence_seed = "file"
    assert apply_case(camp, cases[0])[1]["gusts"][0]["seed"] == 7


def test_flutter_campaign_equals_flutter_sweep(tmp_path):
    """A flutter sweep over two torsional stiffness variants of the HALE
    wing equals beam.flutter.flutter_sweep called on the same models."""
    import copy
    from strainbeam_ros.beam.flutter import flutter_sweep
    from strainbeam_ros.campaign.driver import run_campaign
    from strainbeam_ros.campaign.store import read_results
    from strainbeam_ros.formats.checker import read_yaml
    from strainbeam_ros.formats.model_file import model_from_dict

    doc = {"model": str(CONFIG / "hale_wing_aero.yaml"),
           "analysis": {"type": "flutter", "speeds": [28.0, 36.0], "refine": False},
           "matrix": {"GJ": {"path": "model.members[0].section.stiffness.GJ",
                             "values": [1.0e4, 1.5e4]}},
           # 4 elements (and strips): a coarse wing, cheap linearizations
           "cases": [], "discrete_gust": None}
    del doc["cases"], doc["discrete_gust"]
    doc["matrix"]["n"] = {"path": "model.members[0].elements", "values": [4]}
    (tmp_path / "f.yaml").write_text(yaml.safe_dump(doc))
    s = run_campaign(load_campaign(tmp_path / "f.yaml"), tmp_path / "out", engine="serial")
    assert s.ok == 2
    res = read_results(tmp_path / "out")
    base, _ = read_yaml(CONFIG / "hale_wing_aero.yaml")
    for i, GJ in enumerate(res["GJ"]):
        m = copy.deepcopy(base)
        m["members"][0]["section"]["stiffness"]["GJ"] = GJ
        m["members"][0]["elements"] = 4
        ref = flutter_sweep(model_from_dict(m), [28.0, 36.0], refine=False)
        got = res["flutter.speed.max"][i]
        if ref.flutter_speed is None:
            assert math.isnan(got)
        else:
            assert got == ref.flutter_speed
    # the stiffer wing flutters later (or not in the sweep)
    f = res["flutter.speed.max"]
    assert not math.isnan(f[0]) and (math.isnan(f[1]) or f[1] > f[0])
