"""Displacement constraints (paper Sec. 2.7; docs/theory/constraints.md).

Every check compares against a reference that needs no trust in the
constraint code: Euler-Bernoulli closed forms (statically indeterminate
beams, clamped-pinned and clamped-clamped frequencies), exact symmetry
and proportionality arguments, free-body equilibrium, "a constraint that
joins nothing new changes nothing", energy conservation, finite
differences.  Tolerances follow from the discretization: the strain-based
element has constant strain, so deflections and frequencies converge at
second order in the element length (shown where the tolerance depends on
it).  Section: the paper's Table 1 beam unless stated (EI_y = 50 N m^2
flap, EI_z = 1250 N m^2 edge, GJ = 80 N m^2, m = 0.1 kg/m), span along +x,
z up; "flap" is bending in z.

Constraint violations are asserted below 1e-8 of the span in statics and
1e-6 in long transients (issue 4); the measured values are far smaller
(statics ~1e-16, transients ~1e-10, see docs/studies.md).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from strainbeam_ros.beam.constraints import ConstraintSet
from strainbeam_ros.errors import ModelError
from strainbeam_ros.beam.loads import DistributedLoad, LoadSet, PointLoad
from strainbeam_ros.beam.modal import solve_modes
from strainbeam_ros.formats.model_file import model_from_dict
from strainbeam_ros.beam.static import solve_static
from strainbeam_ros.beam.transient import Transient

EI, GJ, MASS, IXX, L = 50.0, 80.0, 0.1, 1.3e-4, 1.0
SEC = {"mass_per_length": MASS, "inertia": {"xx": IXX, "yy": 5.0e-6, "zz": 1.25e-4},
       "stiffness": {"EA": 1.0e6, "GJ": GJ, "EIy": EI, "EIz": 1250.0}}
I3 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
STATIC_VIOLATION = 1e-8      # of the span (issue 4)
TRANSIENT_VIOLATION = 1e-6   # of the span (issue 4)

# joined-beam geometry of config/joined_beam.yaml: two 1 m members from
# y = +-0.25 m meeting at x = sqrt(1 - 0.25^2), y = 0
_C = float(np.sqrt(0.9375))
FRONT_AXES = [[_C, -0.25, 0.0], [0.25, _C, 0.0], [0.0, 0.0, 1.0]]
REAR_AXES = [[_C, 0.25, 0.0], [-0.25, _C, 0.0], [0.0, 0.0, 1.0]]


# ---------------------------------------------------------------- helpers
def member(name, n, length=L, pos=(0, 0, 0), axes=I3, sec=SEC, parent=None, s=None):
    m = {"name": name, "length": length, "elements": n, "section": copy.deepcopy(sec)}
    if parent is None:
        m["root"] = {"position": list(pos), "axes": axes}
    else:
        m["root"] = {"parent": parent, "s": s, "axes": axes}
    return m


def build(members, constraints=(), stations=None):
    d = {"members": list(members)}
    if constraints:
        d["constraints"] = list(constraints)
    if stations:
        d["stations"] = stations
    return model_from_dict(d)


def pin(name, a, b=None):
    c = {"name": name, "type": "pin", "a": {"member": a[0], "s": a[1]}}
    if b is not None:
        c["b"] = {"member": b[0], "s": b[1]}
    return c


def weld(name, a, b=None):
    c = pin(name, a, b)
    c["type"] = "weld"
    return c


def point(model, station, force=(0, 0, 0), moment=(0, 0, 0)):
    return PointLoad(model.stations[station].node, np.asarray(force, float),
                     np.asarray(moment, float))


def node_xz(model, res, mem):
    nodes = model.member_nodes(mem)
    return model.node_s[nodes], res.H[nodes, 0]


def scaled_section(factor):
    sec = copy.deepcopy(SEC)
    sec["stiffness"] = {k: v * factor for k, v in sec["stiffness"].items()}
    return sec


def joined(n, typ="weld"):
    con = {"name": "joint", "type": typ, "a": {"member": "front", "s": 1.0},
           "b": {"member": "rear", "s": 1.0}}
    return build([member("front", n, pos=(0, 0.25, 0), axes=FRONT_AXES),
                  member("rear", n, pos=(0, -0.25, 0), axes=REAR_AXES)], [con],
                 {"front_tip": {"member": "front", "s": 1.0},
                  "rear_tip": {"member": "rear", "s": 1.0}})


def assert_static_violation(res):
    assert res.constraint_violation < STATIC_VIOLATION
    for r in res.reactions:
        assert r["violation"] < STATIC_VIOLATION * L


# --------------------------------------------------- statically indeterminate
def test_propped_cantilever_uniform_load():
    """Clamped at x = 0, absolute pin at x = L, uniform load w (small: linear).

    Reference (Euler-Bernoulli, e.g. Roark's Formulas, Table 8.1 case 2e):
    prop reaction R = 3 w L / 8, deflection
    v(x) = w x^2 (3 L^2 - 5 L x + 2 x^2) / (48 EI), largest w L^4 / (185 EI).
    The reaction comes out exact on every mesh (observed 4..64 elements; the
    nonlinear membrane correction is ~(w L^3 / EI)^2 ~ 1e-8 at this load),
    hence 1e-6.  The deflection converges at second order: error / largest
    deflection 3.8e-2 (8 el.), 9.4e-3 (16), 2.4e-3 (32); asserted < 1.2e-2
    at 16 elements and an error ratio 16 -> 32 of 4 +- 0.5.
    """
    w = 0.01
    errs = {}
    for n in (8, 16, 32):
        m = build([member("b", n)], [pin("prop", ("b", L))])
        loads = LoadSet(distributed=[DistributedLoad("b", np.array([0, 0, -w]), np.zeros(3))])
        res = solve_static(m, loads)
        assert_static_violation(res)
        R = res.reactions[0]["force"]
        assert R[2] == pytest.approx(3 * w * L / 8, rel=1e-6)
        assert abs(R[1]) < 1e-12
        x, p = node_xz(m, res, "b")
        exact = -w * x ** 2 * (3 * L ** 2 - 5 * L * x + 2 * x ** 2) / (48 * EI)
        errs[n] = np.abs(p[:, 2] - exact).max() / (w * L ** 4 / (185 * EI))
        assert abs(p[-1, 2]) < STATIC_VIOLATION * L
    assert errs[16] < 1.2e-2
    assert 3.5 < errs[16] / errs[32] < 4.5


def test_cantilever_pinned_at_mid_span_tip_load():
    """Clamped root, absolute pin at x = a = L/2, tip force P (overhang).

    Reference (Euler-Bernoulli superposition: cantilever tip-load deflection
    at a, P a^2 (3L - a)/(6 EI), cancelled by the prop, R a^3/(3 EI)):
    R = P (3L - a) / (2a) = 2.5 P and tip deflection
    -P L^3/(3EI) + R a^2 (3L - a)/(6 EI).  Observed relative errors of R:
    4.0e-2 (4 el.), 9.5e-3 (8), 2.4e-3 (16), 5.9e-4 (32): second order;
    asserted at 32 elements with the h^2 constant (< 1e-3) and its order.
    """
    P, a = 0.1, 0.5
    R_ref = P * (3 * L - a) / (2 * a)
    z_ref = -P * L ** 3 / (3 * EI) + R_ref * a ** 2 * (3 * L - a) / (6 * EI)
    err = {}
    for n in (8, 16, 32):
        m = build([member("b", n)], [pin("prop", ("b", a))], {"tip": {"member": "b", "s": L}})
        res = solve_static(m, LoadSet(point=[point(m, "tip", (0, 0, -P))]))
        assert_static_violation(res)
        R = res.reactions[0]["force"][2]
        z = res.H[m.stations["tip"].node, 0, 2]
        err[n] = (abs(R / R_ref - 1), abs(z / z_ref - 1))
    assert err[32][0] < 1e-3 and err[32][1] < 3e-3
    assert 3.5 < err[16][0] / err[32][0] < 4.5
    assert 3.5 < err[16][1] / err[32][1] < 4.5


def test_clamped_clamped_by_absolute_weld_point_load():
    """Clamped root, absolute weld at the tip: a clamped-clamped beam with a
    point load P at x = a (b = L - a).

    Reference (Euler-Bernoulli, Roark Table 8.1 case 1d): reaction at the
    far end R_B = P a^2 (a + 3b) / L^3, fixing moment M_B = P a^2 b / L^2
    (about +y here: the wall resists the beam's end turning from +x
    toward +z).  Second-order convergence (relative error of R_B 4.0e-2 at
    4 elements, 5.9e-4 at 32); asserted < 1e-3 at 32 elements.
    """
    P, a = 1e-3, 0.25
    b = L - a
    RB, MB = P * a ** 2 * (a + 3 * b) / L ** 3, P * a ** 2 * b / L ** 2
    err = {}
    for n in (16, 32):
        m = build([member("b", n)], [weld("wall", ("b", L))], {"p": {"member": "b", "s": a}})
        res = solve_static(m, LoadSet(point=[point(m, "p", (0, 0, -P))]))
        assert_static_violation(res)
        r = res.reactions[0]
        err[n] = (abs(r["force"][2] / RB - 1), abs(r["moment"][1] / MB - 1))
        assert abs(r["force"][1]) < 1e-15 and abs(r["moment"][0]) < 1e-15
        assert abs(r["moment"][2]) < 1e-15
        # the tip frame stays put: orientation part of the weld
        assert np.abs(res.H[m.member_nodes("b")[-1], 1:] - np.eye(3)).max() < 1e-12
    assert err[32][0] < 1e-3 and err[32][1] < 1e-3
    assert 3.0 < err[16][0] / err[32][0] < 5.0


@pytest.mark.parametrize("kind", ["weld", "pin"])
def test_coincident_cantilevers_share_load_by_stiffness(kind):
    """Two coincident cantilevers (same root, same axis), the second with
    the whole stiffness matrix scaled by 3, joined at their tips; a tip load
    on the first.  Reference: with identical strain fields the two members'
    internal forces are in ratio 1:3 at every section, so equilibrium and
    compatibility hold with the first carrying F/4 and the second 3F/4 and
    no moment through the joint -- exactly, also at large deflection
    (here the tip turns by ~0.3 rad).  So: joint reaction on the first
    member = -3F/4, zero moment, equal strains, and each member deflects as
    one cantilever of stiffness 4k under F (same mesh).  Tolerance: the
    Newton tolerance (relative 1e-10).
    """
    F = np.array([0.0, 20.0, 150.0])
    stations = {"ta": {"member": "a", "s": L}, "tb": {"member": "b", "s": L}}
    cons = [(weld if kind == "weld" else pin)("joint", ("a", L), ("b", L))]
    m = build([member("a", 8), member("b", 8, sec=scaled_section(3.0))], cons, stations)
    res = solve_static(m, LoadSet(point=[point(m, "ta", F)]))
    assert_static_violation(res)
    r = res.reactions[0]
    np.testing.assert_allclose(r["force"], -0.75 * F, rtol=0, atol=1e-8 * np.abs(F).max())
    np.testing.assert_allclose(r["moment"], 0.0, atol=1e-8 * np.abs(F).max())
    ea, eb = res.eps[m.member_elements("a")], res.eps[m.member_elements("b")]
    np.testing.assert_allclose(ea, eb, rtol=0, atol=1e-9 * np.abs(ea).max())
    single = build([member("c", 8, sec=scaled_section(4.0))], stations={"t": {"member": "c", "s": L}})
    rs = solve_static(single, LoadSet(point=[point(single, "t", F)]))
    np.testing.assert_allclose(res.H[m.stations["ta"].node], rs.H[single.stations["t"].node],
                               atol=1e-9)
    assert np.linalg.norm(rs.H[single.stations["t"].node, 0] - [L, 0, 0]) > 0.2  # nonlinear


def test_relative_weld_between_differently_oriented_frames():
    """The same 1:3 load sharing when the second member's local frame is
    turned by 90 deg about the span (w_y -> +z, w_z -> -y) and its bending
    stiffnesses are swapped to match (so in the body frame it is the same
    beam, 3x stiffer): the weld must keep the *initial relative* rotation
    between the two tip frames (Q0 != I).  Reference as above (exact)."""
    F = np.array([0.0, 30.0, 100.0])
    sec_b = scaled_section(3.0)
    k = sec_b["stiffness"]
    k["EIy"], k["EIz"] = k["EIz"], k["EIy"]
    inertia = sec_b["inertia"]
    inertia["yy"], inertia["zz"] = inertia["zz"], inertia["yy"]
    turned = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
    stations = {"ta": {"member": "a", "s": L}, "tb": {"member": "b", "s": L}}
    m = build([member("a", 6), member("b", 6, axes=turned, sec=sec_b)],
              [weld("joint", ("a", L), ("b", L))], stations)
    res = solve_static(m, LoadSet(point=[point(m, "ta", F)]))
    assert_static_violation(res)
    r = res.reactions[0]
    np.testing.assert_allclose(r["force"], -0.75 * F, atol=1e-8 * np.abs(F).max())
    np.testing.assert_allclose(r["moment"], 0.0, atol=1e-8 * np.abs(F).max())
    Wa = res.H[m.stations["ta"].node, 1:]
    Wb = res.H[m.stations["tb"].node, 1:]
    np.testing.assert_allclose(Wa @ Wb.T, np.array(I3) @ np.array(turned).T, atol=1e-10)


def test_symmetric_joined_beam_halves_a_vertical_tip_load():
    """The joined beam is mirror-symmetric about the x-z plane; a vertical
    force F at the common tip (applied to the front member's tip node) is
    carried half by each member.  Reference: the symmetry -- the rear
    member's share is the mirror image of the front's and both add up to
    F, so the weld passes exactly F_z / 2 and no x force to the rear
    member, at any deflection (here 15 % of the span).  Both tips, and
    every pair of mirror nodes, stay mirror images."""
    m = joined(8)
    F = 60.0
    res = solve_static(m, LoadSet(point=[point(m, "front_tip", (0, 0, F))]))
    assert_static_violation(res)
    r = res.reactions[0]
    assert res.H[m.stations["front_tip"].node, 0, 2] > 0.1
    assert r["force"][2] == pytest.approx(-F / 2, rel=1e-9)
    assert abs(r["force"][0]) < 1e-8 * F
    pf = res.H[m.member_nodes("front"), 0]
    pr = res.H[m.member_nodes("rear"), 0]
    np.testing.assert_allclose(pf * [1, -1, 1], pr, atol=1e-10)


# ------------------------------------------------------------- equilibrium
def test_absolute_weld_reaction_balances_overhang_load():
    """Absolute weld at mid-span of a cantilever, large tip force and
    moment (dead) on the overhang.  Reference: free body of the overhang
    (s in [L/2, L]) -- the weld reaction balances the applied load exactly,
    force = -F and moment = -(M + (p_tip - p_weld) x F) with the deformed
    positions; and the inboard half, clamped at both ends and unloaded,
    stays unstrained.  Exact (to the Newton tolerance)."""
    F = np.array([3.0, 20.0, -40.0])
    M = np.array([1.0, -2.0, 3.0])
    m = build([member("b", 8)], [weld("w", ("b", 0.5))],
              {"tip": {"member": "b", "s": L}, "w": {"member": "b", "s": 0.5}})
    res = solve_static(m, LoadSet(point=[point(m, "tip", F, M)]))
    assert_static_violation(res)
    pt, pw = res.H[m.stations["tip"].node, 0], res.H[m.stations["w"].node, 0]
    assert np.linalg.norm(pt - [L, 0, 0]) > 0.02                 # visibly deformed
    r = res.reactions[0]
    np.testing.assert_allclose(r["force"], -F, atol=1e-9 * np.abs(F).max())
    np.testing.assert_allclose(r["moment"], -(M + np.cross(pt - pw, F)), atol=1e-9 * 40)
    assert np.abs(res.eps[:4]).max() < 1e-12


def test_load_on_an_absolute_weld_node_is_taken_by_the_weld():
    """A force and moment applied at the node of an absolute weld on a
    cantilever's tip (clamped-clamped beam loaded only at its clamped end).
    Reference: the beam carries nothing (strain stays zero) and the weld
    reaction is minus the applied load."""
    F, M = np.array([5.0, -7.0, 11.0]), np.array([0.3, -0.2, 0.1])
    m = build([member("b", 6)], [weld("w", ("b", L))], {"tip": {"member": "b", "s": L}})
    res = solve_static(m, LoadSet(point=[point(m, "tip", F, M)]))
    r = res.reactions[0]
    np.testing.assert_allclose(r["force"], -F, atol=1e-10)
    np.testing.assert_allclose(r["moment"], -M, atol=1e-10)
    assert np.abs(res.eps).max() < 1e-12
    assert_static_violation(res)


# ---------------------------------------------------- nothing new, refusals
def _split(n=4):
    """A main member with a child at mid-span turned 90 deg (toward +y),
    and a second child at the same node turned -90 deg."""
    ax_l = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
    ax_r = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    return [member("main", n), member("left", n, axes=ax_l, parent="main", s=0.5),
            member("right", n, axes=ax_r, parent="main", s=0.5)]


_SPLIT_STATIONS = {"tip": {"member": "main", "s": 1.0}, "lt": {"member": "left", "s": 1.0},
                   "rt": {"member": "right", "s": 1.0}}


def _split_loads(m):
    return LoadSet(point=[point(m, "tip", (0, 5, 30), (1, 0, 0)),
                          point(m, "lt", (2, 0, -20)), point(m, "rt", (0, 0, 10), (0, 2, 0))])


@pytest.mark.parametrize("cons", [
    [weld("j", ("main", 0.5), ("left", 0.0))],              # parent node - child root
    [pin("j", ("left", 0.0), ("main", 0.5))],
    [weld("j", ("left", 0.0), ("right", 0.0))],             # two child roots, same node
    [weld("j", ("main", 0.0))],                             # absolute weld on the clamp
    [weld("j", ("left", 0.0), ("right", 0.0)), pin("prop", ("main", 1.0))],
], ids=["parent-child", "pin-child-parent", "child-child", "abs-at-clamp", "with-real"])
def test_constraint_joining_nothing_new_changes_nothing(cons):
    """Reference: the model without the constraint.  A child member's root
    node is rigidly attached to its parent's node (constant kink), so a weld
    (or pin) between them, between two child roots at the same node, or an
    absolute weld on a clamped root can never be violated: static, modal
    and transient results must be identical (to round-off), and such a
    constraint reports a zero reaction (flagged ``redundant``)."""
    real = [c for c in cons if c["name"] != "j"]
    m1 = build(_split(), cons, _SPLIT_STATIONS)
    m0 = build(_split(), real, _SPLIT_STATIONS)
    r1, r0 = solve_static(m1, _split_loads(m1)), solve_static(m0, _split_loads(m0))
    np.testing.assert_allclose(r1.H, r0.H, atol=1e-12)
    by_name = {r["name"]: r for r in r1.reactions}
    if real:
        assert by_name["j"]["redundant"] and not np.any(by_name["j"]["force"])
        np.testing.assert_allclose(by_name["prop"]["force"], r0.reactions[0]["force"],
                                   atol=1e-9)
    f1 = solve_modes(m1, count=5).frequencies_hz
    f0 = solve_modes(m0, count=5).frequencies_hz
    np.testing.assert_allclose(f1, f0, rtol=1e-9)
    s1, s0 = Transient(m1, _split_loads(m1)), Transient(m0, _split_loads(m0))
    for _ in range(3):
        s1.step(0.0025)
        s0.step(0.0025)
    np.testing.assert_allclose(s1.H, s0.H, atol=1e-9)


def test_dependent_constraints_are_refused():
    """A pin and a weld on the same node repeat three equations: the
    saddle-point matrix would be singular, so the model is refused with a
    ModelError naming the constraints (not a solver failure later)."""
    m = build([member("b", 4)], [pin("p", ("b", L)), weld("w", ("b", L))])
    with pytest.raises(ModelError) as info:
        solve_static(m)
    assert "not independent" in str(info.value) and "'w'" in str(info.value)


def test_weld_one_element_from_the_clamp_is_refused():
    """An absolute weld at the end of a member's first element would put 6
    equations on that element's 4 strains (singular saddle point): refused
    with a ModelError that says so; two elements away it is accepted."""
    m = build([member("b", 4)], [weld("w", ("b", 0.25))])
    with pytest.raises(ModelError) as info:
        solve_static(m)
    assert "4 strains" in str(info.value)
    m = build([member("b", 4)], [weld("w", ("b", 0.5))])
    assert solve_static(m).converged


def test_non_coincident_nodes_are_refused():
    """Two nodes of a relative constraint must coincide initially; the
    error says by how much (here the two parallel tips are 0.1 m apart)."""
    m = build([member("a", 2), member("b", 2, pos=(0, 0.1, 0))],
              [weld("j", ("a", L), ("b", L))])
    with pytest.raises(ModelError) as info:
        solve_static(m)
    assert "0.1 m apart" in str(info.value)


# ------------------------------------------------------------------- modal
def _closest(freqs, target):
    return freqs[np.argmin(np.abs(freqs - target))]


def test_constrained_frequencies_match_euler_bernoulli():
    """Reference (Euler-Bernoulli, e.g. Blevins, Formulas for Natural
    Frequency and Mode Shape, Table 8-1): clamped-pinned (absolute pin at
    the tip) first flap omega = 3.9266^2 sqrt(EI/(m L^4)), clamped-clamped
    (absolute weld at the tip) 4.7300^2 sqrt(EI/(m L^4)); torsion
    (uniform shaft, GJ and I_xx): the pin leaves the tip free to twist,
    (pi/2) sqrt(GJ/I_xx)/L, the weld clamps it, pi sqrt(GJ/I_xx)/L.
    Second-order convergence: flap errors at 8/16/32 elements 2.2e-2,
    5.1e-3, 1.1e-3 (pin) and 3.8e-2, 8.9e-3, 2.0e-3 (weld); the converged
    value sits ~3e-4 below Euler-Bernoulli (rotary inertia I_yy = 5e-6
    kg m, which it neglects).  Asserted: < 3e-3 at 32 elements and error
    ratio 16 -> 32 > 3.
    """
    wb = np.sqrt(EI / (MASS * L ** 4))
    wt = np.sqrt(GJ / IXX) / L
    refs = {"pin": (3.9266 ** 2 * wb, 0.5 * np.pi * wt), "weld": (4.7300 ** 2 * wb, np.pi * wt)}
    for kind, (w_flap, w_tor) in refs.items():
        err = {}
        for n in (16, 32):
            con = (pin if kind == "pin" else weld)("tipcon", ("b", L))
            m = build([member("b", n)], [con])
            om = solve_modes(m, count=6).omega
            err[n] = (abs(om[0] / w_flap - 1), abs(_closest(om, w_tor) / w_tor - 1))
            assert om[0] == pytest.approx(_closest(om, w_flap))   # lowest mode is flap
        assert err[32][0] < 3e-3 and err[32][1] < 3e-3, (kind, err)
        assert err[16][0] / err[32][0] > 3, (kind, err)


def test_relative_pin_of_coincident_cantilevers_frequency():
    """Two coincident Table 1 cantilevers pinned at their tips move as one
    cantilever of twice the mass and stiffness in bending (same frequency:
    1.8751^2 sqrt(EI/(m L^4)) = 78.6 rad/s), while the anti-symmetric
    motions are removed.  Reference: the single cantilever on the same mesh
    (identical to 1e-9)."""
    m2 = build([member("a", 10), member("b", 10)], [pin("j", ("a", L), ("b", L))])
    m1 = build([member("c", 10)])
    f2 = solve_modes(m2, count=1).omega[0]
    f1 = solve_modes(m1, count=1).omega[0]
    assert f2 == pytest.approx(f1, rel=1e-9)
    assert f1 == pytest.approx(1.8751 ** 2 * np.sqrt(EI / MASS), rel=2e-3)


# ----------------------------------------------- derivatives of the equations
def test_constraint_jacobian_and_curvature_match_finite_differences():
    """A (dPhi/d eps) and the curvature sum_i lam_i d2 Phi_i against central
    differences (step 1e-6: truncation ~1e-12, round-off ~1e-10 relative),
    at a deformed state of the joined beam (relative weld between frames
    turned by 29 deg) plus an absolute pin and weld elsewhere."""
    m = build([member("front", 3, pos=(0, 0.25, 0), axes=FRONT_AXES),
               member("rear", 3, pos=(0, -0.25, 0), axes=REAR_AXES)],
              [weld("joint", ("front", 1.0), ("rear", 1.0)),
               pin("p", ("front", 0.5)), weld("w", ("rear", 2 / 3))])
    from strainbeam_ros.beam.system import BeamSystem
    sys_ = BeamSystem(m)
    H0 = sys_.kin.evaluate(sys_.eps0.reshape(-1, 4), order=0).H
    cons = ConstraintSet(m, sys_.kin, H0)
    rng = np.random.default_rng(4)
    eps = 0.2 * rng.standard_normal(sys_.ns)
    lam = rng.standard_normal(cons.m)
    st = sys_.kin.evaluate(eps.reshape(-1, 4), order=2)
    _, A = cons.evaluate(st)
    Hs = cons.hessian(st, lam)
    h = 1e-6
    A_fd = np.zeros_like(A)
    G_fd = np.zeros_like(Hs)
    for j in range(sys_.ns):
        e = np.zeros(sys_.ns)
        e[j] = h
        sp, sm = (sys_.kin.evaluate((eps + s * e).reshape(-1, 4), order=1) for s in (1, -1))
        (Pp, Ap), (Pm, Am) = cons.evaluate(sp), cons.evaluate(sm)
        A_fd[:, j] = (Pp - Pm) / (2 * h)
        G_fd[:, j] = (Ap.T @ lam - Am.T @ lam) / (2 * h)
    np.testing.assert_allclose(A, A_fd, atol=1e-8 * np.abs(A).max())
    np.testing.assert_allclose(Hs, G_fd, atol=1e-7 * np.abs(Hs).max())
    # the fast per-node Jacobian equals the full one
    st.J  # noqa: B018  (form the full Jacobian; evaluate then uses it)
    _, A_full = cons.evaluate(st)
    np.testing.assert_allclose(A, A_full, rtol=0, atol=1e-14 * np.abs(A).max())


# ------------------------------------------------------------ static methods
def test_fixed_point_agrees_with_newton_with_constraints():
    """The paper's fixed-point iteration with the constraint saddle point
    (Eqs. 69-70) and Newton converge to the same equilibrium of the joined
    beam under a moderate tip load (tip deflection ~5 % of the span) and
    of the propped cantilever under 100 N/m.  Reference: each other, to
    the solver tolerance (1e-10 relative residual -> ~1e-9 m)."""
    m = joined(6)
    loads = LoadSet(point=[point(m, "front_tip", (0, 5.0, 15.0))])
    rn = solve_static(m, loads)
    rf = solve_static(m, loads, method="fixed_point")
    assert np.abs(rn.H[:, 0, 2]).max() > 0.04
    np.testing.assert_allclose(rf.H, rn.H, atol=1e-9)
    np.testing.assert_allclose(rf.reactions[0]["force"], rn.reactions[0]["force"], atol=1e-7)
    assert_static_violation(rn)
    assert_static_violation(rf)
    m2 = build([member("b", 12)], [pin("prop", ("b", L))])
    l2 = LoadSet(distributed=[DistributedLoad("b", np.array([0, 0, -100.0]), np.zeros(3))])
    rn, rf = solve_static(m2, l2), solve_static(m2, l2, method="fixed_point")
    np.testing.assert_allclose(rf.H, rn.H, atol=1e-9)
    np.testing.assert_allclose(rf.reactions[0]["force"], rn.reactions[0]["force"], rtol=1e-8)


# ---------------------------------------------------------------- transient
def _released(n, tip_force, rho_inf):
    """Joined beam released at rest from its static shape under a vertical
    common-tip force, no load afterwards (consistent initial state)."""
    m = joined(n)
    rs = solve_static(m, LoadSet(point=[point(m, "front_tip", (0, 0, tip_force))]))
    return m, Transient(m, LoadSet(), rho_inf=rho_inf, eps=rs.eps)


def _run(sim, m, duration, dt):
    E0 = sim.energy()["total"]
    E, viol, gap = [], 0.0, 0.0
    a, b = m.stations["front_tip"].node, m.stations["rear_tip"].node
    while sim.t < duration - 1e-9:
        sim.step(dt)
        E.append(sim.energy()["total"])
        viol = max(viol, sim.stats["constraint_violation"])
        gap = max(gap, float(np.linalg.norm(sim.H[a, 0] - sim.H[b, 0])))
    return E0, np.array(E), viol, gap


@pytest.mark.filterwarnings("ignore:rho_inf = 1 with constraints:RuntimeWarning")
def test_joined_beam_small_free_vibration_conserves_energy_at_rho_1():
    """Undamped joined beam (weld) in free vibration at rho_inf = 1 (no
    numerical dissipation), released from a 3 mm (0.3 % span) static
    deflection: 600 steps of 2.5 ms (about 25 periods of the first mode).
    Reference: energy conservation (constraint forces do no work).
    Observed: |E/E0 - 1| < 1e-4; asserted < 5e-4.  Constraint violation
    asserted < 1e-6 of the span (observed ~1e-12), tips together likewise."""
    m, sim = _released(6, 1.0, 1.0)
    E0, E, viol, gap = _run(sim, m, 1.5, 0.0025)
    assert np.abs(E / E0 - 1).max() < 5e-4
    assert viol < TRANSIENT_VIOLATION and gap < TRANSIENT_VIOLATION * L


def test_joined_beam_large_free_vibration_rho_09_bounded():
    """Released from a 12 % span deflection (40 N), rho_inf = 0.9, 1.5 s.
    Reference: energy may only decrease (numerical dissipation of the high
    modes; observed -0.8 % after 1.5 s, monotone trend) and never exceed
    the initial energy by more than the integration error (asserted
    +1e-3); violation < 1e-6 of the span (observed < 1e-10)."""
    m, sim = _released(6, 40.0, 0.9)
    E0, E, viol, gap = _run(sim, m, 1.5, 0.0025)
    assert E.max() / E0 - 1 < 1e-3
    assert E[-1] / E0 - 1 > -0.03
    assert viol < TRANSIENT_VIOLATION and gap < TRANSIENT_VIOLATION * L


def test_constrained_transient_warns_without_dissipation():
    """rho_inf = 1 released the large-amplitude joined beam above into
    growing multipliers until Newton failed (index-3 integration needs some
    dissipation); a constrained Transient warns above 0.95."""
    m = joined(2)
    with pytest.warns(RuntimeWarning, match="rho_inf"):
        Transient(m, LoadSet(), rho_inf=1.0)


def H0_rel(m):
    """Initial relative rotation W_front W_rear^T of the two tip frames."""
    return np.array(FRONT_AXES) @ np.array(REAR_AXES).T


def test_joined_beam_forced_tips_stay_together():
    """Paper Sec. 3.3 load, 60 sin(20 t) N at the common tip, on a 6 + 6
    element joined beam, 0.4 s at the paper's step 0.002 s, rho_inf = 0.9.
    Reference: the weld (paper Fig. 12 reports a tip difference ~1e-7 of
    the span).  Asserted: tip difference and violation < 1e-6 of the span,
    orientation of the two tip frames equal to 1e-8, while the tip moves
    by more than 5 % of the span."""
    from strainbeam_ros.beam.loads import Signal
    m = joined(6)
    pl = point(m, "front_tip", (0, 0, 60.0))
    pl.signal = Signal("sine", omega=20.0)
    sim = Transient(m, LoadSet(point=[pl]), rho_inf=0.9)
    a, b = m.stations["front_tip"].node, m.stations["rear_tip"].node
    zmax = gap = rot = 0.0
    while sim.t < 0.4 - 1e-9:
        sim.step(0.002)
        H = sim.H
        gap = max(gap, float(np.linalg.norm(H[a, 0] - H[b, 0])))
        rot = max(rot, float(np.abs(H[a, 1:] @ H[b, 1:].T - H0_rel(m)).max()))
        zmax = max(zmax, abs(H[a, 0, 2]))
    assert zmax > 0.05
    assert gap < TRANSIENT_VIOLATION * L
    assert sim.stats["constraint_violation"] < TRANSIENT_VIOLATION
    assert rot < 1e-8
