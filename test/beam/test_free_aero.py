"""Air loads of the free aircraft (issue 17, docs/theory/flight-dynamics.md):
one flap name on several surfaces with a per-surface sign, the steady wind
input and gusts fixed in the world and convected past the aircraft.

References: the shared-flap tables are checked against the model with one
name per surface (the same strip formulas, docs/theory/aerodynamics.md Sec.
6), so the only new thing tested is the mapping; the convection against the
closed-form arrival time x / V of a frozen field (Taylor's hypothesis,
docs/theory/gusts.md)."""

import copy
import dataclasses
import pathlib

import numpy as np
import pytest

from strainbeam_ros.aero.strips import AeroModel, Flap
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.formats.model_file import load_model

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"


def hale(shared=True):
    """config/hale_aircraft.yaml; ``shared``: the elevator one name on both
    tail halves, the aileron one name on both wings with sign -1 on the left."""
    m = load_model(CONFIG / "hale_aircraft.yaml")
    if shared:
        surfs = []
        for s in m.aero.surfaces:
            f = s.flaps[0]
            name = "aileron" if "aileron" in f.name else "elevator"
            sign = -1.0 if f.name == "aileron_left" else 1.0
            surfs.append(dataclasses.replace(s, flaps=(dataclasses.replace(
                f, name=name, sign=sign),)))
        m.aero = dataclasses.replace(m.aero, surfaces=tuple(surfs))
    return m


def test_one_flap_name_moves_every_surface_with_its_sign():
    """The shared elevator (sign +1 on both tail halves) gives the strip
    tables of the two separate elevators deflected together; the shared
    aileron (sign -1 on the left wing) those of right +d, left -d.  The
    antisymmetric deflection of the mirror-symmetric aircraft adds no lift
    and no pitching moment (to round-off) and rolls it; the symmetric one
    no rolling or yawing moment."""
    sep, sh = AeroModel(hale(False)), AeroModel(hale(True))
    assert sh.flap_names == ["aileron", "elevator"]
    i = {n: k for k, n in enumerate(sep.flap_names)}
    np.testing.assert_array_equal(sh.cl_delta[:, 1], sep.cl_delta[:, i["elevator_right"]]
                                  + sep.cl_delta[:, i["elevator_left"]])
    np.testing.assert_array_equal(sh.cm_delta[:, 0], sep.cm_delta[:, i["aileron_right"]]
                                  - sep.cm_delta[:, i["aileron_left"]])
    m = hale(True)
    sys = BeamSystem(m)
    st = sys.kin.evaluate(m.eps0, order=0)
    H = st.H[sys.aero.nodes]

    def wrench(delta):
        f, _ = sys.aero.strip_loads(H, delta=np.asarray(delta, float), steady=True)
        F = f[:, 0].sum(0)
        M = np.cross(H[:, 0], f[:, 0]).sum(0)
        return F, M

    F0, M0 = wrench([0.0, 0.0])
    Fa, Ma = wrench([0.05, 0.0])
    Fe, Me = wrench([0.0, 0.05])
    dFa, dMa, dFe, dMe = Fa - F0, Ma - M0, Fe - F0, Me - M0
    scale = abs(dFe[2]) + abs(dMa[0])
    assert dFe[2] > 0 and abs(dMa[0]) > 1.0            # elevator lifts, aileron rolls
    assert abs(dFa[2]) < 1e-12 * scale and abs(dMa[1]) < 1e-11 * scale
    assert abs(dMe[0]) < 1e-12 * scale and abs(dMe[2]) < 1e-12 * scale
    # the right aileron down lifts the right (-y) wing: M_x = y F_z < 0
    assert dMa[0] < 0


def test_file_shares_a_flap_name_with_a_sign(tmp_path):
    """The model file says it as ``sign: -1`` under the same name; a name
    twice on one surface or a sign other than +-1 is refused by key."""
    import yaml
    raw = yaml.safe_load((CONFIG / "hale_aircraft.yaml").read_text())
    for s in raw["aero"]["surfaces"]:
        f = s["flaps"][0]
        if "aileron" in f["name"]:
            f["sign"] = -1 if f["name"] == "aileron_left" else 1
            f["name"] = "aileron"
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(raw))
    m = load_model(p)
    a = AeroModel(m)
    assert a.flap_names == ["aileron", "elevator_right", "elevator_left"]
    ref = AeroModel(hale(True))
    np.testing.assert_array_equal(a.cl_delta[:, 0], ref.cl_delta[:, 0])
    bad = copy.deepcopy(raw)
    bad["aero"]["surfaces"][1]["flaps"][0]["sign"] = 2
    p.write_text(yaml.safe_dump(bad))
    with pytest.raises(Exception, match=r"aero\.surfaces\[1\]\.flaps\[0\]\.sign.*\+1 or -1"):
        load_model(p)
    bad = copy.deepcopy(raw)
    bad["aero"]["surfaces"][0]["flaps"].append(dict(bad["aero"]["surfaces"][0]["flaps"][0]))
    p.write_text(yaml.safe_dump(bad))
    with pytest.raises(Exception, match=r"aero\.surfaces\[0\]\.flaps\[1\]\.name.*duplicate"):
        load_model(p)


def test_shared_flap_is_one_linear_input():
    """The linearization has one flap column per name (the input moves all
    its surfaces): B_delta of the shared aileron is the right aileron's
    column minus the left's."""
    sep, sh = hale(False), hale(True)
    out = {}
    for key, m in (("sep", sep), ("sh", sh)):
        sys = BeamSystem(m)
        st = sys.kin.evaluate(m.eps0, order=2)
        out[key] = (sys.aero.linear_blocks(st), sys.aero.flap_names)
    (bs, ns), (bh, nh) = out["sep"], out["sh"]
    col = {n: bs["B_delta"][:, k] for k, n in enumerate(ns)}
    np.testing.assert_allclose(bh["B_delta"][:, nh.index("aileron")],
                               col["aileron_right"] - col["aileron_left"], rtol=0,
                               atol=1e-12 * np.abs(bs["B_delta"]).max())
