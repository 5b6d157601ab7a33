"""The model files of the three-node run (bench/bench_ros.py): the left
wing config/hale_wing_flight_left.yaml is the mirror image of the right
wing config/hale_wing_flight.yaml, and the tail config/tail.yaml carries
its weight.  Through the node's own start-up path (``WingSim.from_params``
with ``start_static``: the static aeroelastic equilibrium under gravity).

References: mirror symmetry in the body x-z plane (y -> -y): the physics
(structure, gravity along z, air along x, strip theory) is symmetric, so
the mirror image of the right wing's equilibrium is the left wing's:
positions (x, -y, z), forces (x, -y, z), moments as axial vectors
(-x, y, -z), gauge readings (strains) equal.  Newton's first law for the
tail: at zero incidence with the beam line on the centre of gravity the
sag gives no angle of attack along x, so no lift, and each half's root
carries its weight m g L = 0.3 kg/m x 2.5 m x 9.81 m/s^2 = 7.3575 N.
Tolerances: the two solves are separate Newton solutions to newton_tol
relative residual (1e-6 default; they converge to 1e-10 and below here),
so positions agree to 1e-8 m on a 16 m wing and forces to 1e-6 N.
"""

import numpy as np

from conftest import REPO
from strainbeam_ros.node.params import defaults
from strainbeam_ros.node.sim import WingSim

CONFIG = REPO / "config"
MIRROR = np.array([1.0, -1.0, 1.0])


def trimmed(name):
    sim = WingSim.from_params({**defaults(), "model_file": str(CONFIG / name),
                               "start_static": True})
    return sim, sim.current_readings()


def test_left_wing_is_the_mirror_image_of_the_right():
    right, rr = trimmed("hale_wing_flight.yaml")
    left, rl = trimmed("hale_wing_flight_left.yaml")
    assert right.H[-1, 0, 2] > 0.4                       # the right wing's tip is up
    assert np.allclose(left.H[:, 0], right.H[:, 0] * MIRROR, atol=1e-8)
    assert np.allclose(rl.root_force, rr.root_force * MIRROR, atol=1e-6)
    assert np.allclose(rl.root_moment, -rr.root_moment * MIRROR, atol=1e-6)
    assert abs(rr.root_moment[0, 0]) > 50.0              # a real bending moment compared
    assert np.allclose(left.gauge_values(left.eps), right.gauge_values(right.eps),
                       rtol=1e-6, atol=1e-12)
    assert left.gauge_names == right.gauge_names
    # the air loads too: the left wing is trimmed as well (root fz ~ 0, as the right)
    assert abs(rl.root_force[0, 2]) < 1e-3 * 0.75 * 16.0 * 9.81


def test_tail_halves_carry_their_weight_and_mirror():
    tail, r = trimmed("tail.yaml")
    assert r.root_members == ["right", "left"]
    w = 0.3 * 2.5 * 9.81
    assert np.allclose(r.root_force, [[0.0, 0.0, -w], [0.0, 0.0, -w]], atol=1e-6)
    m = tail.model
    right, left = (np.asarray(m.member_nodes(n)) for n in ("right", "left"))
    assert np.allclose(tail.H[left, 0], tail.H[right, 0] * MIRROR, atol=1e-8)
    assert tail.H[right[-1], 0, 2] < 0.0                 # it sags
