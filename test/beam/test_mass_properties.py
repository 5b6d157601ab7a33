"""Rigid-body mass properties (beam/mass_properties.py).

References: the closed form of a uniform rod (mass m L, centre at mid-span,
m L^3/12 about the centre across the span) plus the integrated section
inertia; the rigid-body formulas of a point mass with its own inertia;
the kinetic energy of the discrete beam under a rigid velocity field; the
rotation and translation covariance of a rigid body.  The consistent mass
matrix integrates x and x x^T of a piecewise-linear position field
exactly, so the straight-member checks hold to round-off (1e-12 of the
largest entry: sums of ~100 products of order 1e3).
"""

from pathlib import Path

import numpy as np

from beams import LumpedMass, cantilever, member, section
from strainbeam_ros.beam.body_motion import skew
from strainbeam_ros.beam.kinematics import Kinematics
from strainbeam_ros.beam.mass_properties import mass_properties, spatial_inertia
from strainbeam_ros.beam.model import Model
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.system import BeamSystem
from strainbeam_ros.formats.model_file import load_model

CONFIG = Path(__file__).resolve().parents[2] / "config"


def _H0(model):
    return Kinematics(model).evaluate(np.asarray(model.eps0).reshape(-1, 4), order=0).H


def _close(a, b, rtol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(b).max(), 1e-300)
    assert np.abs(a - b).max() <= rtol * scale, (a, b)


def _rod(m_per_l, L, start, axes, sec_inertia):
    """(mass, centre, inertia about the centre) of a straight uniform rod
    along axes[0] from start: m L^2/12 across the span plus the section's
    per-length tensor diag(I_xx, I_yy, I_zz) (local axes, rows of ``axes``)
    times L."""
    R = np.asarray(axes, float)
    e = R[0]
    m = m_per_l * L
    c = np.asarray(start, float) + 0.5 * L * e
    J = m * L ** 2 / 12 * (np.eye(3) - np.outer(e, e)) + R.T @ np.diag(sec_inertia) @ R * L
    return m, c, J


def _combine(parts):
    m = sum(p[0] for p in parts)
    c = sum(p[0] * p[1] for p in parts) / m
    J = sum(p[2] + p[0] * ((p[1] - c) @ (p[1] - c) * np.eye(3) - np.outer(p[1] - c, p[1] - c))
            for p in parts)
    return m, c, J


def test_default_wing_undeformed_closed_form():
    """config/hale_wing.yaml (Patil, Hodges & Cesnik 2001): 16 m at 0.75
    kg/m along -y from the origin: 12 kg, centre (0, -8, 0) m; about it
    the rod's 12 * 16^2 / 12 = 256 kg m^2 about x and z plus the section's
    per-length inertia (about w_y = x: I_yy = 5e-4; about w_x = -y: I_xx =
    0.1; about w_z = z: I_zz = 0.0995 kg m) times 16 m."""
    model = load_model(CONFIG / "hale_wing.yaml")
    props = mass_properties(model, _H0(model))
    for p in (props["total"], props["members"]["wing"]):
        assert abs(p.mass - 12.0) <= 1e-12 * 12
        _close(p.center_of_mass, [0.0, -8.0, 0.0])
        _close(p.inertia_cm, np.diag([256.0 + 16 * 5e-4, 16 * 0.1, 256.0 + 16 * 0.0995]))
    assert list(props["members"]) == ["wing"]


def test_split_beam_members_and_tree():
    """config/split_beam.yaml: a root member branching into two kinked
    members: one root member holding the whole tree; each member a rod of
    the closed form (its frame from the root and the 30 deg kinks)."""
    model = load_model(CONFIG / "split_beam.yaml")
    props = mass_properties(model, _H0(model))
    assert list(props["members"]) == ["root"]
    c30, s30 = np.cos(np.pi / 6), np.sin(np.pi / 6)
    sec = (1.3e-4, 5e-6, 1.25e-4)
    parts = [_rod(0.1, 0.5, (0, 0, 0), np.eye(3), sec),
             _rod(0.1, 0.5, (0.5, 0, 0), [[c30, s30, 0], [-s30, c30, 0], [0, 0, 1]], sec),
             _rod(0.1, 0.5, (0.5, 0, 0), [[c30, -s30, 0], [s30, c30, 0], [0, 0, 1]], sec)]
    m, c, J = _combine(parts)
    for p in (props["members"]["root"], props["total"]):
        assert abs(p.mass - m) <= 1e-12 * m
        _close(p.center_of_mass, c)
        _close(p.inertia_cm, J)


def test_several_root_members_and_a_lumped_mass():
    """Two root members, one carrying a point mass with its own inertia:
    per member the rod closed form plus the point mass (mass, cg offset in
    the node's local frame, inertia turned into B); the total combines
    them by the parallel-axis theorem."""
    sec = section(m=0.2, inertia=(3e-4, 1e-4, 2e-4))
    axes_b = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    lm_cg = np.array([0.02, -0.03, 0.05])
    lm_J = np.array([[2e-4, 1e-5, 0.0], [1e-5, 3e-4, -2e-5], [0.0, -2e-5, 4e-4]])
    model = Model([member("a", 4, 1.0, sec, pos=(0.1, 0.2, 0.3)),
                   member("b", 6, 1.5, sec, axes=axes_b, pos=(-1.0, 0.0, 0.5))],
                  lumped_masses=[LumpedMass("b", 1.0, 0.4, lm_cg, lm_J)]).index()
    props = mass_properties(model, _H0(model))
    rod_a = _rod(0.2, 1.0, (0.1, 0.2, 0.3), np.eye(3), (3e-4, 1e-4, 2e-4))
    rod_b = _rod(0.2, 1.5, (-1.0, 0.0, 0.5), axes_b, (3e-4, 1e-4, 2e-4))
    p_node = np.array([-1.0, 0.0, 0.5]) + 1.0 * axes_b[0]
    point = (0.4, p_node + axes_b.T @ lm_cg, axes_b.T @ lm_J @ axes_b)
    for name, ref in (("a", rod_a), ("b", _combine([rod_b, point]))):
        p = props["members"][name]
        assert abs(p.mass - ref[0]) <= 1e-12 * ref[0]
        _close(p.center_of_mass, ref[1])
        _close(p.inertia_cm, ref[2])
    m, c, J = _combine([rod_a, rod_b, point])
    t = props["total"]
    assert abs(t.mass - m) <= 1e-12 * m
    _close(t.center_of_mass, c)
    _close(t.inertia_cm, J)


def test_deformed_shape_kinetic_energy_of_a_rigid_motion():
    """At a deformed shape (the Table 1 cantilever with a section cg offset
    and an offset lumped mass, drooping under a strong gravity) the 6x6
    spatial inertia reproduces the discrete kinetic energy 1/2 <H', M4
    H'> of any rigid velocity field (p' = v + w x p, w_i' = w x w_i):
    T = 1/2 V^T M6 V, V = [v; w], to round-off."""
    sec = section(cg=(0.01, -0.02))
    lm = [LumpedMass("wing", 0.5, 0.05, np.array([0.02, 0.03, -0.01]),
                     np.diag([2e-5, 3e-5, 4e-5]))]
    model = cantilever(n=8, sec=sec, lumped=lm, gravity=(0.0, 20.0, -600.0))
    res = solve_static(model)
    H = np.asarray(res.H)
    assert np.abs(H[-1, 0, 2]) > 0.2           # really deformed
    sys = BeamSystem(model)
    M6 = mass_properties(model, H, system=sys)["total"].spatial_inertia()
    rng = np.random.default_rng(3)
    for _ in range(3):
        V = rng.normal(size=6)
        Hd = np.cross(V[3:][None, None, :], H)
        Hd[:, 0] += V[:3]
        X = Hd.reshape(-1, 3)
        T = 0.5 * float(np.sum(X * (sys.M4 @ X)))
        assert abs(0.5 * V @ M6 @ V - T) <= 1e-12 * abs(T)


def test_rigid_rotation_and_translation_covariance():
    """Moving the whole model rigidly (root turned by R, shifted by d)
    moves the centre of mass to R c + d and turns the inertia to R J
    R^T; the mass stays."""
    sec = section(cg=(0.01, -0.02), products=(1e-6, -2e-6, 3e-6))
    lm = [LumpedMass("wing", 0.5, 0.05, np.array([0.02, 0.03, -0.01]),
                     np.diag([2e-5, 3e-5, 4e-5]))]
    ref = mass_properties(cantilever(n=6, sec=sec, lumped=lm), _H0(cantilever(n=6)))
    a = 0.7
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1.0]])
    R = R @ np.array([[1.0, 0, 0], [0, np.cos(0.4), -np.sin(0.4)], [0, np.sin(0.4), np.cos(0.4)]])
    d = np.array([1.0, -2.0, 0.5])
    moved = Model([member("wing", 6, 1.0, sec, axes=R.T, pos=d)], lumped_masses=lm).index()
    got = mass_properties(moved, _H0(moved))["total"]
    r = ref["total"]
    assert abs(got.mass - r.mass) <= 1e-13
    _close(got.center_of_mass, R @ r.center_of_mass + d)
    _close(got.inertia_cm, R @ r.inertia_cm @ R.T)


def test_spatial_inertia_of_a_point_mass():
    """A point mass m at c: M6 about the origin is [[m I, -m [c]x], [m
    [c]x, -m [c]x [c]x]] (force m (a + alpha x c), moment c x force)."""
    from strainbeam_ros.beam.mass_properties import MassProperties
    c = np.array([0.3, -0.2, 0.5])
    M6 = spatial_inertia(MassProperties(2.0, c, np.zeros((3, 3))))
    a, al = np.array([0.1, 0.2, -0.3]), np.array([0.5, -0.4, 0.2])
    force = 2.0 * (a + np.cross(al, c))
    _close(M6 @ np.concatenate([a, al]), np.concatenate([force, np.cross(c, force)]), 1e-14)
    _close(M6, M6.T, 1e-15)
    _close(M6[3:, 3:], -2.0 * skew(c) @ skew(c), 1e-15)
