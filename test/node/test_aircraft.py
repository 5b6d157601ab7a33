"""The aircraft in one node, core side (no ROS): the whole model's wrench
on the body, its mass properties and added mass (node/aircraft.py), the
schedule of the on-demand outputs, and the model_file lookup in the
package's config folder.

Independent references: the static equilibrium under gravity alone (the
body wrench is then the total weight at the centre of mass that
beam/mass_properties.py reads off the mass blocks, itself checked against
closed forms in test/beam/test_mass_properties.py) and the rigid-body mass
matrix of a very stiff model (the rigid limit of the one-exchange added
mass, test/beam/test_coupling.py)."""

import os

import numpy as np
import pytest
import yaml

from beams import member, section
from conftest import REPO
from strainbeam_ros.beam.mass_properties import mass_properties, spatial_inertia
from strainbeam_ros.beam.model import Model
from strainbeam_ros.node.aircraft import Every, body_wrench, total_added_mass
from strainbeam_ros.node.params import StartupError, defaults, validate
from strainbeam_ros.node.sim import WingSim
from strainbeam_ros.resources import resolve_config

CONFIG = REPO / "config"
G = 9.81
RIGHT = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
LEFT = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]


def _aircraft_without_air(tmp_path):
    """config/hale_aircraft.yaml without its 'aero' block: the four
    surfaces under gravity alone."""
    data = yaml.safe_load((CONFIG / "hale_aircraft.yaml").read_text())
    data.pop("aero")
    path = tmp_path / "aircraft_dry.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _params(**kw):
    p = defaults()
    p.update(kw)
    return p


@pytest.mark.parametrize("reference", [(0.0, 0.0, 0.0), (-2.0, 0.5, 0.3)])
def test_body_wrench_under_gravity_is_the_weight_at_the_centre_of_mass(tmp_path, reference):
    """At the static equilibrium under gravity alone the four surfaces'
    wrench on the body is their weight m g acting at their centre of mass:
    F = m g, M_ref = (x_cm - r_ref) x m g (x_cm at the deformed shape),
    to round-off (the equilibrium's residual does not enter: the root
    wrench is the sum of the loads on each tree)."""
    sim = WingSim.from_params(_params(model_file=str(_aircraft_without_air(tmp_path)),
                                      start_static=True, wrench_reference=list(reference)))
    assert sim.model.aero is None and len(sim.body_outputs.root_nodes) == 4
    out = sim.tick()
    mp = mass_properties(sim.model, out.H)["total"]
    assert mp.mass == pytest.approx(2 * 16 * 0.75 + 2 * 2.5 * 0.3, rel=1e-12)   # 25.5 kg
    W = mp.mass * np.array([0.0, 0.0, -G])
    M = np.cross(mp.center_of_mass - np.array(reference), W)
    np.testing.assert_allclose(out.body_force, W, rtol=0, atol=1e-9 * mp.mass * G)
    np.testing.assert_allclose(out.body_moment, M, rtol=0, atol=1e-9 * mp.mass * G * 16.0)
    # the tail (10 m behind) pitches the body nose up about B's origin
    # and the droop moves the centre of mass: not a trivial zero
    assert abs(M[1]) > 1.0
    # the body wrench is the sum of the root wrenches moved to the reference
    F2, M2 = body_wrench(out.root_force, out.root_moment,
                         out.H[sim.body_outputs.root_nodes, 0], reference)
    np.testing.assert_array_equal(F2, out.body_force)
    np.testing.assert_array_equal(M2, out.body_moment)


def test_body_wrench_moves_moments_to_the_reference():
    F = np.array([[1.0, 2.0, 3.0], [-1.0, 0.5, 4.0]])
    M = np.array([[0.1, 0.0, -0.2], [0.3, 0.4, 0.5]])
    P = np.array([[0.0, -1.0, 0.0], [-10.0, 2.0, 1.0]])
    r = np.array([1.0, 0.0, -1.0])
    Ft, Mt = body_wrench(F, M, P, r)
    np.testing.assert_allclose(Ft, F.sum(0), rtol=0, atol=1e-15)
    expect = sum(M[i] + np.cross(P[i] - r, F[i]) for i in range(2))
    np.testing.assert_allclose(Mt, expect, rtol=0, atol=1e-14)


def _stiff_pair():
    """Two very stiff wings (1e4 times the HALE wing's stiffness, first
    flap mode ~2000 rad/s against the 200 1/s of a 5 ms exchange) at
    different root points, with section cg offsets, no gravity."""
    sec = section(m=0.75, EA=1e13, GJ=1e8, EIy=2e8, EIz=4e10, inertia=(0.1, 5e-4, 0.0995),
                  cg=(0.05, -0.02), damping=0.01)
    return Model([member("right", 4, 4.0, sec, axes=RIGHT, pos=(0.5, -0.3, 0.1)),
                  member("left", 4, 4.0, sec, axes=LEFT, pos=(-1.0, 0.3, -0.2))],
                 gravity=np.zeros(3)).index()


def test_added_mass_of_a_stiff_model_is_its_rigid_mass_matrix_about_the_reference():
    """The whole model's added mass about wrench_reference r (rows: force,
    moment about r; columns: acceleration of r): for a rigid model the
    rigid mass matrix M6(r) of the mass properties, to the order (1 /
    (omega h))^2 ~ 1e-2 of the strains' response within the step (the
    library's own rigid-limit tolerance, test/beam/test_coupling.py)."""
    model = _stiff_pair()
    ref = [1.5, -0.8, 0.5]
    p = _params(rate_hz=200.0, dt=0.005, wrench_reference=ref)
    sim = WingSim(model, p)
    sim.wants = lambda kind: True
    out = sim.tick()
    assert out.added_mass is not None and out.mass_properties is not None
    mp = mass_properties(model, out.H)
    M6 = spatial_inertia(mp["total"], ref)
    A = out.added_mass["total"]
    assert np.abs(A - M6).max() <= 2e-2 * np.abs(M6).max()
    # against B's origin the same model gives M6(0): the reference matters
    A0 = total_added_mass(out.added_mass["members"],
                          dict(zip(("right", "left"), out.H[sim.body_outputs.root_nodes, 0])))
    M60 = spatial_inertia(mp["total"])
    assert np.abs(A0 - M60).max() <= 2e-2 * np.abs(M60).max()
    # (the two differ by far more than the tolerance)
    assert np.abs(M6 - M60).max() > 5 * 2e-2 * np.abs(M6).max()
    # per member: each member's own rigid mass matrix about its root point,
    # columns B's origin (the library's layout)
    for name in ("right", "left"):
        assert set(out.mass_properties["members"]) == {"right", "left"}
        assert out.mass_properties["members"][name].mass == pytest.approx(3.0, rel=1e-12)


def test_on_demand_outputs_follow_their_period_and_wants(tiny_model):
    """Mass properties every mass_properties_period (in ticks), added mass
    once (period 0) and again after a reset, neither while nobody wants
    them."""
    p = _params(model_file=str(tiny_model), rate_hz=100.0, dt=0.01,
                mass_properties_period=0.05, added_mass_period=0.0)
    sim = WingSim.from_params(p)
    wanted = set()
    sim.wants = lambda kind: kind in wanted or kind in ("flight", "lift")
    out = sim.tick()                # the root wrench alone: no body wrench summed
    assert out.root_force is not None and out.body_force is None
    wanted.add("body_wrench")
    outs = [sim.tick() for _ in range(3)]
    assert all(o.mass_properties is None and o.added_mass is None for o in outs)
    assert all(o.body_force is not None for o in outs)
    wanted |= {"inertia", "added_mass"}
    outs = [sim.tick() for _ in range(11)]
    has_mp = [o.mass_properties is not None for o in outs]
    assert has_mp == [True, False, False, False, False] * 2 + [True]
    assert [o.added_mass is not None for o in outs] == [True] + [False] * 10
    ok, _ = sim.reset()
    assert ok
    out = sim.tick()
    assert out.added_mass is not None and out.mass_properties is not None
    # period 0 for the mass properties: once
    sim.p["mass_properties_period"] = 0.0
    sim.body_outputs.again()
    assert [sim.tick().mass_properties is not None for _ in range(3)] == [True, False, False]


def test_every():
    e = Every()
    assert [e.due(t, 0.02, 100.0) for t in range(5)] == [True, False, True, False, True]
    e = Every()
    assert [e.due(t, 0.0, 100.0) for t in range(3)] == [True, False, False]
    e.again()
    assert e.due(3, 0.0, 100.0)


def test_model_file_resolves_against_the_config_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_config("hale_aircraft.yaml") == (CONFIG / "hale_aircraft.yaml")
    assert resolve_config("config/tail.yaml") == (CONFIG / "tail.yaml")
    (tmp_path / "hale_aircraft.yaml").write_text("# the working directory comes first\n")
    assert resolve_config("hale_aircraft.yaml").resolve() == (
        tmp_path / "hale_aircraft.yaml").resolve()
    with pytest.raises(FileNotFoundError, match="config folder"):
        resolve_config("nosuch_wing.yaml")
    with pytest.raises(StartupError, match="model_file: nosuch_wing.yaml"):
        WingSim.from_params(_params(model_file="nosuch_wing.yaml"))
    os.remove(tmp_path / "hale_aircraft.yaml")
    sim = WingSim.from_params(_params(model_file="hale_aircraft.yaml", dt=0.01))
    assert sim.model_file == str(CONFIG / "hale_aircraft.yaml")
    assert [m.name for m in sim.model.members] == ["wing_right", "wing_left", "tail_right",
                                                   "tail_left"]


@pytest.mark.parametrize("value,ok", [([0.0, 0.0, 0.0], True), ([1, 0, -2], True),
                                      ([0.0, 0.0], False), (["a", 0.0, 0.0], False),
                                      ([0.0, float("nan"), 0.0], False)])
def test_wrench_reference_is_checked(value, ok):
    errs = validate(_params(wrench_reference=value))
    assert (errs == []) == ok, errs
