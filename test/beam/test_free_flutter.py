"""Flutter of the free flexible aircraft (aero/free_flutter.py, ``strainbeam
flutter MODEL --trim``; docs/theory/flight-dynamics.md Sec. 7): trimmed
and linearized with the rigid-body states at every speed.

References: the crossing and its Brent refinement are checked against an
independent evaluation (a fresh trim and flight-mode analysis at the
refined speed: the crossing root's damping is zero there, to the Brent
tolerance); the sweep's flight modes are those of aero/flight_modes.py at
each speed; the comparison with the clamped wing (config/hale_wing_aero.yaml,
flutter 32.54 m/s, docs/validation.md) is a measured trend, stated in the
docs, not a published figure."""

import dataclasses
import json
import pathlib

import numpy as np

from strainbeam_ros.formats.model_file import load_model

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"
FREE = CONFIG / "hale_aircraft_free.yaml"


def _quasi(m):
    m.aero = dataclasses.replace(m.aero, surfaces=tuple(
        dataclasses.replace(s, model="quasi_steady") for s in m.aero.surfaces))
    return m


def test_crossing_is_refined_on_the_crossing_root():
    """Every root counted (flight=()): the flexible aircraft's phugoid
    turns unstable between 27 and 30 m/s (quasi-steady strips; the trend of
    Patil, Hodges & Cesnik 2001, J. Aircraft 38(1): the flexible HALE
    aircraft's phugoid destabilizes with speed and deformation); the sweep
    refines the crossing with Brent's method and a fresh trim there gives
    that root a damping ratio of zero within 1e-5 (the Brent tolerance
    1e-5 V times d zeta / dV ~ 0.01 s/m); its frequency is the phugoid's."""
    from strainbeam_ros.aero.flight_modes import flight_modes
    from strainbeam_ros.aero.free_flutter import free_flutter_sweep
    from strainbeam_ros.aero.trim import trim
    m = _quasi(load_model(FREE))
    res, extra = free_flutter_sweep(m, [24.0, 27.0, 30.0], controls=["elevator"], flight=())
    assert [p["speed"] for p in res.sweep] == [24.0, 27.0, 30.0]
    ph = [next(x for x in e["flight_modes"] if x["name"] == "phugoid") for e in extra]
    z = [x["damping_ratio"] for x in ph]
    assert z[0] > z[1] > 0 > z[2]
    Vf = res.flutter_speed
    assert Vf is not None and 27.0 < Vf < 30.0
    fm = flight_modes(m, trim(m, Vf, controls=["elevator"]))
    p = next(x for x in fm.flight_modes if x["name"] == "phugoid")
    assert abs(p["damping_ratio"]) < 1e-5, p
    assert abs(res.flutter_frequency_hz - p["frequency_hz"]) < 1e-4 * p["frequency_hz"]
    # the default search leaves the flight modes out: no crossing here
    res2, _ = free_flutter_sweep(m, [24.0, 30.0], controls=["elevator"])
    assert res2.flutter_speed is None
    assert res2.sweep[1]["growth_oscillatory"] < 0.0


def test_cli_flutter_trim_json(capsys):
    """``flutter --trim --json`` on the free HALE aircraft (Peters inflow):
    today's flutter keys plus ``flight_modes`` and ``trim`` per speed; the
    eigenvalues per speed are flight_modes'; the aeroelastic roots of the
    free aircraft stay damped at 32 and 34 m/s, above the clamped wing's
    flutter speed of 32.54 m/s (body freedom and the trimmed shape raise
    it: docs/theory/flight-dynamics.md Sec. 7)."""
    from strainbeam_ros.cli import main
    code = main(["flutter", str(FREE), "--trim", "--speeds", "30:34:2", "--controls",
                 "elevator", "--json"])
    text, err = capsys.readouterr()
    assert code == 0, err
    d = json.loads(text)
    for k in ("flutter_speed", "flutter_frequency_hz", "divergence_speed", "sweep", "modes"):
        assert k in d
    assert [p["speed"] for p in d["sweep"]] == [30.0, 32.0, 34.0]
    for p in d["sweep"]:
        names = {x["name"] for x in p["flight_modes"]}
        assert {"phugoid", "dutch_roll", "roll", "spiral", "heading"} <= names, names
        assert "elevator" in p["trim"]["controls"]
    assert d["flutter_speed"] is None and d["divergence_speed"] is None
    assert d["trim_failed_at"] is None
    assert d["modes"] and all("crosses_at" in t for t in d["modes"])
    # the phugoid is in the sweep (unstable at 32 m/s: a flight-dynamic
    # instability, reported per speed, not flutter)
    ph = next(x for x in d["sweep"][1]["flight_modes"] if x["name"] == "phugoid")
    assert ph["damping_ratio"] < 0.0
    bad = main(["flutter", str(CONFIG / "hale_wing_aero.yaml"), "--trim", "--speeds",
                "30:32:2"])
    assert bad == 2


def test_sweep_ends_where_the_trim_fails():
    """Near the wing's divergence (37.2 m/s clamped, docs/validation.md) the
    trim from 30 m/s finds no balance at 40 m/s: the sweep keeps the speeds
    before and says where and why it ended; an unknown control is an
    error, not an empty sweep."""
    import pytest
    from strainbeam_ros.aero.free_flutter import free_flutter_sweep, to_json
    m = _quasi(load_model(FREE))
    res, extra = free_flutter_sweep(m, [30.0, 40.0], controls=["elevator"])
    assert [p["speed"] for p in res.sweep] == [30.0] and len(extra) == 1
    d = to_json(res, extra)
    assert d["trim_failed_at"]["speed"] == 40.0 and "trim" in d["trim_failed_at"]["reason"]
    with pytest.raises(ValueError, match="nose"):
        free_flutter_sweep(m, [30.0, 32.0], controls=["nose"])
