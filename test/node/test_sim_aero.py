"""Air-load inputs of the simulation core (``WingSim``) with a fake clock:
air_velocity, gust, flaps/<name>, air_density, the lift distribution, and
the flying default wing (config/hale_wing_flight.yaml) trimmed so that its
lift carries its weight.  No ROS.

References: the engine's own static aeroelastic solution
(``solve_static`` with ``AeroModel.set_speed`` / ``delta`` set directly:
the core must only pass the inputs through), and the weight m g of the
wing (0.75 kg/m x 16 m x 9.81 m/s^2 = 117.72 N) for the trim.
"""

import numpy as np
import pytest

from conftest import REPO
from strainbeam_ros.aero import AirData
from strainbeam_ros.beam.loads import LoadSet
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.formats.model_file import load_model
from strainbeam_ros.node.params import defaults
from strainbeam_ros.node.sim import WingSim

from test_sim import FakeClock, fake_sim

FLIGHT = REPO / "config" / "hale_wing_flight.yaml"
WEIGHT = 0.75 * 16.0 * 9.81


@pytest.fixture(scope="module")
def flight_model():
    return load_model(FLIGHT)


def real_sim(model, **kw):
    clock = FakeClock()
    logs = []
    sim = WingSim(model, {**defaults(), **kw}, clock=clock, stamp_clock=clock.ns,
                  log=lambda level, text, throttle=False: logs.append((level, text)))
    return sim, clock, logs


def test_air_inputs_reach_the_air_model_and_time_out(flight_model):
    """air_velocity (FRD: the body moving forward at 20 m/s and sinking at
    1 m/s is (20, 0, 1) FRD = (20, 0, -1) FLU) gives the freestream (-20, 0,
    1); a gust is a uniform field; flaps set delta by name; after
    body_motion_timeout the air data and gust return to the model's
    freestream and still air with a warning, while the flap (a held input)
    stays."""
    sim, clock, logs = real_sim(flight_model, body_axes="FRD", body_motion_timeout=0.5,
                                dt=0.01)
    ae = sim.aero
    V0 = ae.V_inf.copy()
    assert sim.receive_air_velocity([20.0, 0.0, 1.0]) is None
    assert sim.receive_gust([0.0, 0.0, -2.0]) is None         # FRD down = FLU up
    assert sim.receive_flap("aileron", 0.1) is None
    sim.tick()
    assert np.array_equal(ae.V_inf, [-20.0, 0.0, 1.0])
    assert np.array_equal(ae.delta, [0.1])
    v, vd = sim.transient.gust(0.3, np.zeros((4, 3)))
    assert np.array_equal(v, np.tile([0.0, 0.0, 2.0], (4, 1))) and not vd.any()
    d = sim.diagnostics()
    assert d["air_velocity_held"] is True and d["active_flaps"] == 1
    clock.advance(0.6)
    sim.tick()
    assert np.array_equal(ae.V_inf, V0) and sim.transient.gust is None
    assert np.array_equal(ae.delta, [0.1])
    warns = [t for lv, t in logs if lv == "warning"]
    assert any("back to the model's freestream" in w for w in warns)
    assert any("still air" in w for w in warns)
    assert sim.receive_gust([0, 0, 0]) is None and "gust" not in sim.inputs["air"]


def test_bad_air_inputs_rejected(flight_model, model_without_aero):
    sim, clock, _ = real_sim(flight_model, max_airspeed=50.0, max_flap_deflection=0.3)
    assert "no flap" in sim.receive_flap("rudder", 0.1)
    assert sim.receive_flap("aileron", float("nan"))
    assert "max_flap_deflection" in sim.receive_flap("aileron", 0.31)
    assert "max_airspeed" in sim.receive_air_velocity([60.0, 0, 0])
    assert "below min_airspeed" in sim.receive_air_velocity([0.0, 0, 0])
    assert sim.receive_gust([0, np.inf, 0])
    assert sim.receive_gust([0, 0, 1.0], frame="map")
    assert sim.rejected == 7 and len(sim.inputs["air"]) == 0 and len(sim.inputs["flaps"]) == 0
    fsim, _, _, _ = fake_sim(model_without_aero)
    assert "no 'aero'" in fsim.receive_air_velocity([20.0, 0, 0])
    assert "no 'aero'" in fsim.receive_flap("aileron", 0.1)


@pytest.fixture
def model_without_aero(tiny_model):
    return load_model(tiny_model)


def test_static_with_held_air_data_and_flap_is_the_engines(flight_model):
    """~/solve_static with a held airspeed of 22 m/s, a 0.05 rad aileron
    and air_density 0.08 equals the engine's static solution of the same
    model with the air scaled to 22 m/s at rho = 0.08 and flaps 0.05 (round-off)."""
    sim, clock, _ = real_sim(flight_model, air_density=0.08)
    assert sim.receive_air_velocity([22.0, 0.0, 0.0]) is None
    assert sim.receive_flap("aileron", 0.05) is None
    ok, msg = sim.solve_static()
    assert ok, msg
    air = BeamSystem(flight_model).aero.air.at_speed(22.0)
    ref = solve_static(flight_model, LoadSet(), air=AirData(air.velocity, 0.08),
                       flaps={"aileron": 0.05})
    assert np.allclose(sim.eps, ref.eps, atol=1e-10, rtol=0)


def test_flying_default_wing_is_trimmed_and_shows_its_lift(flight_model):
    """config/hale_wing_flight.yaml at its static aeroelastic equilibrium:
    the strips' vertical air force (per unit span x width) carries the
    weight m g = 117.72 N to 1e-6 (the root axes are written with 9 digits,
    a relative lift error of ~2e-8; the static Newton tolerance); the lift distribution output is per unit span, upward, and on
    marker ticks only."""
    p = {**defaults(), "model_file": str(FLIGHT), "start_static": True, "markers_rate_hz": 50.0}
    clock = FakeClock()
    sim = WingSim.from_params(p, clock=clock, stamp_clock=clock.ns)
    out = sim.tick()
    assert out.markers_due and out.lift is not None
    o, f = out.lift
    lift = float(np.sum(f[:, 2] * sim.aero.width))
    assert lift == pytest.approx(WEIGHT, rel=1e-6)
    assert np.all(f[:, 2] > 0) and np.allclose(o, out.H[sim.aero.nodes, 0])
    clock.advance(0.01)
    assert sim.tick().lift is None                    # 50 Hz markers at 100 Hz


def test_trimmed_wing_puts_no_vertical_force_on_the_body(flight_model):
    """In trim the air loads carry the weight, so the free-body balance of
    the wing (beam/outputs.py: applied, gravity and air loads) leaves no
    vertical force at the root: |f_z| below 1e-6 of the weight (the lift
    residual of the trim), while the root bending moment is the lift's
    moment minus the weight's and not zero."""
    p = {**defaults(), "model_file": str(FLIGHT), "start_static": True}
    clock = FakeClock()
    sim = WingSim.from_params(p, clock=clock, stamp_clock=clock.ns)
    out = sim.tick()
    fz = float(out.root_force[0, 2])
    assert abs(fz) < 1e-6 * WEIGHT
    assert np.abs(out.root_moment[0]).max() > 1.0



def test_air_data_without_flow_is_refused_and_lift_never_nan(flight_model):
    """Strip theory needs flow: an air velocity below min_airspeed, or a gust
    cancelling the freestream, is rejected and counted (kind range), so the
    published lift stays finite."""
    p = {**defaults(), "model_file": str(FLIGHT), "start_static": True, "markers_rate_hz": 100.0}
    clock = FakeClock()
    sim = WingSim.from_params(p, clock=clock, stamp_clock=clock.ns)
    before = sim.rejected
    assert "min_airspeed" in sim.receive_air_velocity([1e-300, 0.0, 0.0])
    V0 = -np.asarray(sim.aero.V_inf, float)            # the body's air velocity
    assert "min_airspeed" in sim.receive_gust(V0)     # gust = freestream: no flow left
    assert sim.rejected == before + 2
    out = sim.tick()
    assert out.lift is not None and np.all(np.isfinite(out.lift[1]))
