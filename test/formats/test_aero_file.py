"""The model file's ``aero`` block (formats/aero_file.py): keys as issue 9
writes them, the one place for the chord (section fields), and refusals
naming file, dotted key and reason."""

import copy
import math

import numpy as np
import pytest

from strainbeam_ros.aero.strips import AeroModel
from test_model_file import CONFIG, base, refuse, write
from strainbeam_ros.formats.model_file import load_model


def with_aero(**surface):
    d = base()
    surf = {"member": "wing", "chord": 0.2, "reference_axis": 0.4}
    surf.update(surface)
    d["aero"] = {"air_density": 1.2, "freestream": [-10.0, 0.0, 0.0], "surfaces": [surf]}
    return d


def test_issue_example_keys_parse_and_store_the_chord_in_the_sections(tmp_path):
    d = with_aero(lift_slope=6.283, cl0=0.1, cm0=-0.02, cd0=0.01, model="unsteady",
                  flaps=[{"name": "aileron", "s_range": [0.5, 1.0], "cl_delta": 1.0,
                          "cm_delta": -0.2}])
    m = load_model(write(tmp_path, d))
    assert m.aero.air_density == 1.2 and m.aero.freestream == (-10.0, 0.0, 0.0)
    s = m.aero.surfaces[0]
    assert (s.member, s.lift_slope, s.cl0, s.cm0, s.cd0, s.model) == \
        ("wing", 6.283, 0.1, -0.02, 0.01, "unsteady")
    assert s.flaps[0].name == "aileron" and s.flaps[0].s_range == (0.5, 1.0)
    # one place: the viewer's Model.chords()/reference_axes() read the surface values
    np.testing.assert_allclose(m.chords(), 0.2)
    np.testing.assert_allclose(m.reference_axes(), 0.4)
    aero = AeroModel(m)
    np.testing.assert_allclose(aero.b, 0.1)
    np.testing.assert_allclose(aero.a, -0.2)
    # flap on the strips of s in [0.5, 1.0]
    assert np.all((aero.cl_delta[:, 0] == 1.0) == (m.node_s[aero.nodes] >= 0.5))


def test_chords_per_element_and_section_chord(tmp_path):
    d = with_aero()
    del d["aero"]["surfaces"][0]["chord"]
    d["aero"]["surfaces"][0]["chords"] = [0.4, 0.3, 0.2, 0.1]
    m = load_model(write(tmp_path, d))
    np.testing.assert_allclose(m.chords(), [0.4, 0.3, 0.2, 0.1])
    # strips carry the width-weighted chord: the planform area is exact
    aero = AeroModel(m)
    assert math.isclose((2 * aero.b * aero.width).sum(), 0.25 * (0.4 + 0.3 + 0.2 + 0.1))
    # the chord given only in the section counts, an agreeing duplicate too
    d = with_aero()
    del d["aero"]["surfaces"][0]["chord"]
    d["members"][0]["section"]["chord"] = 0.3
    assert load_model(write(tmp_path, d)).chords()[0] == 0.3
    d["aero"]["surfaces"][0]["chord"] = 0.3
    assert load_model(write(tmp_path, d)).chords()[0] == 0.3


def test_disagreeing_chord_names_both_keys(tmp_path):
    d = with_aero(chord=0.2)
    d["members"][0]["section"]["chord"] = 0.25
    refuse(tmp_path, d, "aero.surfaces[0].chord", "members[0].section.chord", "0.25")
    d = with_aero(reference_axis=0.4)
    d["members"][0]["section"]["reference_axis"] = 0.5
    refuse(tmp_path, d, "aero.surfaces[0].reference_axis",
           "members[0].section.reference_axis")


def test_lifting_member_needs_a_chord(tmp_path):
    d = with_aero()
    del d["aero"]["surfaces"][0]["chord"]
    refuse(tmp_path, d, "aero.surfaces[0].chord", "no chord")


@pytest.mark.parametrize("edit,key,frag", [
    (lambda a: a.pop("air_density"), "aero.air_density", "missing"),
    (lambda a: a.update(air_density=0.0), "aero.air_density", "> 0"),
    (lambda a: a.update(freestream=[0, 0, 0]), "aero.freestream", "zero"),
    (lambda a: a.update(freestream=[1, 2]), "aero.freestream", "3 numbers"),
    (lambda a: a["surfaces"][0].update(member="tail"), "aero.surfaces[0].member", "unknown"),
    (lambda a: a["surfaces"][0].update(lift_sloap=6.0), "aero.surfaces[0].lift_sloap",
     "did you mean 'lift_slope'"),
    (lambda a: a["surfaces"][0].update(model="vlm"), "aero.surfaces[0].model", "unsteady"),
    (lambda a: a["surfaces"][0].update(chords=[1, 2]), "aero.surfaces[0].chords", "not both"),
    (lambda a: a["surfaces"][0].update(inflow_states=12), "aero.surfaces[0].inflow_states",
     "at most 10"),
    (lambda a: a["surfaces"][0].update(flaps=[{"name": "f", "s_range": [0.5, 2.0],
                                               "cl_delta": 1.0}]),
     "aero.surfaces[0].flaps[0].s_range", "beyond the tip"),
    (lambda a: a["surfaces"][0].update(flaps=[{"name": "f", "s_range": [0.5, 0.7]}]),
     "aero.surfaces[0].flaps[0].cl_delta", "missing"),
    (lambda a: a["surfaces"].append(copy.deepcopy(a["surfaces"][0])),
     "aero.surfaces[1].member", "already a surface"),
])
def test_refusals(tmp_path, edit, key, frag):
    d = with_aero()
    edit(d["aero"])
    refuse(tmp_path, d, key, frag)


def test_chords_count_must_match_elements(tmp_path):
    d = with_aero()
    del d["aero"]["surfaces"][0]["chord"]
    d["aero"]["surfaces"][0]["chords"] = [0.1, 0.2]
    refuse(tmp_path, d, "aero.surfaces[0].chords", "expected 4 chords")


def test_shipped_aero_configs():
    """config/hale_wing_aero.yaml is config/hale_wing.yaml plus air (Patil,
    Hodges & Cesnik 2001: rho 0.0889, chord 1 m, axis at 50%), without
    gravity and damping; config/goland_wing.yaml carries Goland's data
    (cg 10% chord behind the 33%-chord axis)."""
    hale = load_model(CONFIG / "hale_wing.yaml")
    m = load_model(CONFIG / "hale_wing_aero.yaml")
    assert m.aero.air_density == 0.0889
    assert m.sections[0].chord == 1.0 and m.sections[0].reference_axis == 0.5
    np.testing.assert_allclose(m.sections[0].stiffness, hale.sections[0].stiffness)
    assert not np.any(m.gravity) and m.sections[0].damping == 0.0
    g = load_model(CONFIG / "goland_wing.yaml")
    c = g.sections[0].chord
    assert math.isclose(c, 6 * 0.3048, rel_tol=1e-4) and math.isclose(g.members[0].length,
                                                                      20 * 0.3048, rel_tol=1e-4)
    assert math.isclose(-g.sections[0].cg[0], 0.10 * c, rel_tol=1e-9)
    assert g.sections[0].reference_axis == 0.33
