"""Strip-theory aerodynamics that follow the deformation.

Implements ``docs/theory/aerodynamics.md``:
one strip per node of every lifting member, each strip seeing the air
velocity relative to its own section (freestream, body motion, the node's
elastic velocity, gust), with thin-airfoil unsteady loads in the
large-motion lift/drag form (docs/theory/aerodynamics.md Sec. 2) and Peters' finite-state
inflow (Peters, Karunamoorthy & Cao 1995) in the acceleration-free ``mu``
form (docs/theory/aerodynamics.md Sec. 3), or quasi-steady (``lambda_0 = 0``).

Frames and signs
----------------
Per strip the section axes are ``a_x = s w_x, a_y = w_y, a_z = s w_z``
(rows of the node's H, body frame B), ``s = +1`` when the undeformed
``w_z`` of the member root points up (``+z_B``, REP-103), else ``-1`` (a
mirrored left wing); upper surface toward ``+a_z``.  ``w_y`` points to the
leading edge (as :class:`~strainbeam_ros.beam.model.Section` documents).
Chordwise, the reference axis (the beam line) is at ``x = a b`` with
Theodorsen's ``a = 2 f - 1`` (``f`` = ``reference_axis``, fraction of the
chord behind the leading edge).

Relative air velocity at a strip (B components, m/s)::

    v_rel = V_inf - v_B + v_gust - w_B x p - pdot

``V_inf`` is the model's ``freestream`` (air relative to the body origin
in steady flight, constant in B components); ``w_B`` is B's angular
velocity and ``v_B`` an extra velocity of B's origin relative to the air,
both in a :class:`BodyVelocity` (zero by default).  The solvers fill its
rotation from the structural
:class:`~strainbeam_ros.beam.body_motion.BodyMotion` (the same ``w``,
``alpha`` that load the structure), so a rolling wing gets roll damping;
``v_B`` stays a user perturbation (``AeroModel.body``).  ``U_T = -v_rel .
a_y``, ``U_P = v_rel . a_z``, ``alpha = atan2(U_P, U_T)``, ``q = rho
V^2/2``.

Apparent mass needs the inertial acceleration of each strip relative to the
(still) air.  With the freestream held constant in B while B rotates, B's
origin accelerates inertially by ``A_0 = v_B' - w_B x (V_inf - v_B)`` (a
steady pull-up at pitch rate q: the centripetal ``q V``, which cancels the
``V alpha'`` term of the noncirculatory load, as in Theodorsen's theory for
a steady curved path); the strip point's is ``A_0 + w_B' x p + w_B x (w_B
x p) + 2 w_B x p' + p''``.  The structural ``linear_acceleration`` of a
BodyMotion is *not* fed to the air: it loads the structure only (what the
air sees of B's translation is ``V_inf`` and ``v_B``).

Loads (per unit span, docs/theory/aerodynamics.md Sec. 2; N, N m per m)::

    Gamma_v = V (alpha - alpha_0) + b (1/2 - a) omega - lambda_0
    L = rho b cl_alpha V Gamma_v + q c cl_delta delta           along e_L
    D = q c cd0                                                  along e_D
    Nnc = pi rho b^2 wdot_m                                      along a_z
    M = q c^2 (cm0 + cm_delta delta) + b (1/2 + a)(L cos a + D sin a)
        + a b Nnc - pi rho b^3 (U_T omega / 2 + b omegadot / 8)   about a_x

applied at the node (the beam line), lumped with the solver's own nodal
weights of a uniform distributed load (trapezoidal: ``ds/4, ds/2, ds/4``
per element), as loads conjugate to H: ``f[0] += w F``, ``f[2] += w M a_z``
(the virtual work of a moment M about ``a_x`` is ``M a_z . delta w_y``).

Implementation
--------------
The node-level load function is compiled (numba,
:mod:`._kernels`): one scalar loop over the strips, the only
implementation of these formulas.  This module holds the strips, the
inflow matrices, the generalized matrices and the Python API.

Tangent
-------
All derivatives of the node-level load function (with respect to a node's
H, its rate H', its acceleration H'', its inflow states and the inputs)
are analytic (docs/theory/aerodynamics.md Sec. 5.1): compiled, strip by
strip, since a strip's loads depend only on its own node's H, H', H'', its
own inflow states, the flaps, its gust and the body motion (36 + N +
n_flaps + 6 inputs, one forward-mode pass per strip).  They are chained
with ``J_he`` (:mod:`strainbeam_ros.beam.kinematics`) into the generalized
stiffness, damping, apparent mass and inflow couplings.  About a state at
rest (every static equilibrium, every flutter linearization) the result is
the exact Jacobian of the generalized aerodynamic force; in motion the
velocity-Jacobian products ``d(J_he eps')/d eps`` are not included (the
same approximation the transient's Newton tangent makes for inertia).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..errors import ModelError
from ..beam.kinematics import Kinematics
from . import _kernels as _ak, _step_kernels as _sk
from . import tangent as _tg

#: Peters inflow states per strip unless the surface says otherwise (docs/theory/
#: aerodynamics.md Sec. 3: N = 6-8; the truncation stops improving near N = 10)
DEFAULT_INFLOW_STATES = 8

MODELS = ("unsteady", "quasi_steady")


# --------------------------------------------------------------------------
# model description
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Flap:
    """A control surface on the strips whose arc length s [m] lies in
    ``s_range``: cl += sign cl_delta delta, cm_c/4 += sign cm_delta delta
    (per rad; delta > 0 trailing edge down, toward -a_z).  One name may
    appear on several surfaces: the one input ``delta`` of that name moves
    them all (a symmetric elevator on two tail halves), ``sign`` = -1 on a
    surface deflects it the other way (an aileron pair;
    docs/theory/aerodynamics.md Sec. 6)."""

    name: str
    s_range: tuple
    cl_delta: float
    cm_delta: float = 0.0
    sign: float = 1.0


@dataclass(frozen=True)
class Surface:
    """Aerodynamic properties of one lifting member.  Chord and reference
    axis are the member's section fields (``Model.chords()``,
    ``Model.reference_axes()``).  lift_slope [1/rad]; cl0, cm0 (about the
    quarter chord), cd0 [-]; model 'unsteady' | 'quasi_steady';
    inflow_states: Peters states per strip (unsteady)."""

    member: str
    lift_slope: float = 2.0 * math.pi
    cl0: float = 0.0
    cm0: float = 0.0
    cd0: float = 0.0
    model: str = "unsteady"
    flaps: tuple = ()
    inflow_states: int = DEFAULT_INFLOW_STATES


@dataclass(frozen=True)
class AeroSpec:
    """The model file's ``aero`` block: air_density [kg/m^3], freestream
    (3,) [m/s] air velocity relative to the body, body frame; surfaces."""

    air_density: float
    freestream: tuple
    surfaces: tuple = ()

    def with_speed(self, speed: float) -> "AeroSpec":
        """The same spec with the freestream vector scaled to magnitude
        ``speed`` [m/s] (its direction kept)."""
        v = np.asarray(self.freestream, float)
        n = float(np.linalg.norm(v))
        if n == 0.0:
            raise ValueError("freestream is zero: no direction to scale")
        return AeroSpec(self.air_density, tuple(v * (float(speed) / n)), self.surfaces)

    @property
    def air(self) -> "AirData":
        """The spec's air data (freestream and density)."""
        return AirData(self.freestream, self.air_density)

    def build(self, model) -> "AeroModel":
        """The AeroModel of ``model`` for this spec.  The beam layer never
        imports the aerodynamics: a model with ``aero`` carries this spec,
        and :class:`~strainbeam_ros.beam.system.BeamSystem` asks it for
        its strips (dependency injection through the model)."""
        return AeroModel(model, self)


@dataclass(frozen=True)
class AirData:
    """Air data of the strips at one instant: ``velocity`` (3,) [m/s] the
    freestream, the air's velocity relative to the body origin in steady
    flight, body-frame components (the model file's ``freestream``; a
    body flying forward along +x_B sees ``velocity = (-V, 0, 0)``), and
    ``density`` [kg/m^3].  The one description of the air an
    :class:`AeroModel` and the solvers take (``Transient.set_inputs(air=...)``,
    ``solve_static(..., air=...)``, ``linearize(..., air=...)``)."""

    velocity: tuple
    density: float

    def __post_init__(self):
        v = np.array(self.velocity, float).reshape(-1)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"AirData.velocity must be 3 finite numbers [m/s], got "
                             f"{self.velocity!r}")
        rho = float(self.density)
        if not (np.isfinite(rho) and rho > 0.0):
            raise ValueError(f"AirData.density must be > 0 [kg/m^3], got {self.density!r}")
        object.__setattr__(self, "velocity", tuple(float(x) for x in v))
        object.__setattr__(self, "density", rho)

    @property
    def speed(self) -> float:
        """|velocity| [m/s]."""
        return float(np.linalg.norm(self.velocity))

    def at_speed(self, speed: float) -> "AirData":
        """The same direction and density at magnitude ``speed`` [m/s]."""
        v = np.asarray(self.velocity, float)
        n = float(np.linalg.norm(v))
        if n == 0.0:
            raise ValueError("freestream is zero: no direction to scale")
        return AirData(tuple(v * (float(speed) / n)), self.density)


@dataclass
class BodyVelocity:
    """The motion of the body frame B relative to the (still, inertial) air
    that strip theory sees at one instant, beyond steady flight at
    ``freestream`` (all B components): ``velocity`` v_B of B's origin [m/s]
    and its rate as seen in B [m/s^2] (a sideslip or sink-rate perturbation
    that the node can update without rewriting the freestream; a constant
    one is the same as a changed freestream), and B's ``angular_velocity``
    [rad/s] and ``angular_acceleration`` [rad/s^2].

    Not a second description of the body motion: the transient and static
    solvers build the rotation from the structural
    :class:`~strainbeam_ros.beam.body_motion.BodyMotion`
    (:meth:`AeroModel.air_motion`); the angular fields of
    ``AeroModel.body`` are for the air loads used on their own (strip
    checks, studies) and add to the BodyMotion's if both are given.
    Default: none."""

    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: free flight (docs/theory/flight-dynamics.md Sec. 3): the air's own
    #: velocity at B's origin [m/s, B] (the wind rotated into B) in place of
    #: the freestream; ``velocity`` is then B's whole velocity relative to
    #: the world.  None: the freestream (prescribed motion).
    freestream: Optional[np.ndarray] = None


REST = BodyVelocity()


def flight_air(velocity, angular_velocity, acceleration, angular_acceleration, wind_B):
    """The :class:`BodyVelocity` the strips see in free flight
    (docs/theory/flight-dynamics.md Sec. 3): B's velocity v and angular
    velocity w relative to the world [m/s, rad/s, B], their rates as seen in
    B (v', w') and the steady wind rotated into B (wind_B = R^T W [m/s]).
    The strips' air-relative origin acceleration must be v' + w x v (the
    air does not accelerate); the kernels form ``A_0 = v_B' - w x
    (V_inf - v_B)`` with ``V_inf = wind_B``, so the rate passed is
    ``v' + w x wind_B`` (the rate in B of the wind's B components is
    ``-w x wind_B``)."""
    v = np.asarray(velocity, float)
    w = np.asarray(angular_velocity, float)
    W = np.asarray(wind_B, float)
    # w x W by components (np.cross's formulas; its axis handling costs ten
    # times the arithmetic for two 3-vectors)
    wW = np.array([w[1] * W[2] - w[2] * W[1], w[2] * W[0] - w[0] * W[2],
                   w[0] * W[1] - w[1] * W[0]])
    return BodyVelocity(v, w, np.asarray(acceleration, float) + wW,
                        np.asarray(angular_acceleration, float), W)


# --------------------------------------------------------------------------
# Peters finite-state inflow (docs/theory/aerodynamics.md Sec. 3)
# --------------------------------------------------------------------------

def peters_matrices(N: int):
    """Peters, Karunamoorthy & Cao (1995) inflow matrices for N states.

    Returns (A, b, c, g, h_inf): ``A lambda' + (V/b) lambda = c w34'``,
    ``lambda_0 = b.lambda / 2``; ``g = A^-1 c`` and ``h_inf = b.g / 2`` of
    the acceleration-free form ``lambda = mu + g w34``.
    """
    N = int(N)
    if N < 1:
        raise ValueError(f"inflow states must be >= 1, got {N}")
    D = np.zeros((N, N))
    for n in range(2, N + 1):
        D[n - 1, n - 2] = 1.0 / (2 * n)
    for n in range(1, N):
        D[n - 1, n] = -1.0 / (2 * n)
    bv = np.array([(-1) ** (n - 1) * math.factorial(N + n - 1)
                   / (math.factorial(N - n - 1) * math.factorial(n) ** 2)
                   for n in range(1, N)] + [(-1) ** (N + 1)], float)
    cv = 2.0 / np.arange(1, N + 1)
    dv = np.zeros(N)
    dv[0] = 0.5
    A = D + np.outer(dv, bv) + np.outer(cv, dv) + 0.5 * np.outer(cv, bv)
    g = np.linalg.solve(A, cv)
    return A, bv, cv, g, 0.5 * float(bv @ g)


def peters_lift_deficiency(k, N: int = DEFAULT_INFLOW_STATES):
    """C_N(k) = 1 - (ik/2) b^T (ik A + I)^-1 c, the finite-state model's
    equivalent of Theodorsen's C(k) at reduced frequencies k (array)."""
    A, bv, cv, _, _ = peters_matrices(N)
    k = np.atleast_1d(np.asarray(k, float))
    out = np.empty(k.shape, complex)
    I = np.eye(len(bv))
    for i, kk in enumerate(k.ravel()):
        out.flat[i] = 1.0 - 0.5j * kk * (bv @ np.linalg.solve(1j * kk * A + I, cv))
    return out


# --------------------------------------------------------------------------
# the aerodynamic model of one beam model
# --------------------------------------------------------------------------

class AeroModel:
    """Strips, inflow states and loads of a model with an ``aero`` spec.

    Strips: one per node of each surface member (nodes ``self.nodes``,
    global numbers), width ``self.width`` [m] = the nodal weight of a
    uniform distributed load, semichord ``b`` [m] and Theodorsen ``a`` as
    the width-weighted mean of the adjacent elements' sections (exact
    total area for any chord distribution).  Inflow states: ``mu`` (n_strips,
    N) [m/s]; rows of quasi-steady strips are inert (zero) and are left out
    of :attr:`state_strips`.  Flap deflections ``self.delta`` (n_flaps,)
    [rad], in the order of :attr:`flap_names`.
    """

    def __init__(self, model, spec: AeroSpec = None):
        spec = spec if spec is not None else model.aero
        self.model = model
        self._spec = spec
        #: the air data (AirData): the one home of the freestream and the
        #: density (``V_inf``, ``rho``, ``speed`` and ``spec`` read it)
        self.air = spec.air
        chords = model.chords()
        refs = model.reference_axes()
        ds = model.ds
        nodes, width, b, a, cla, a0, cd0, cm0, quasi = ([] for _ in range(9))
        flaps = []
        flap_rows = []
        Ns = {s.inflow_states for s in spec.surfaces if s.model == "unsteady"}
        if len(Ns) > 1:
            raise ModelError(model.source, "aero.surfaces",
                             "all unsteady surfaces must use the same inflow_states")
        self.N = Ns.pop() if Ns else DEFAULT_INFLOW_STATES
        self.A, self.bv, self.cv, self.g, self.h_inf = peters_matrices(self.N)
        self.Ainv = np.linalg.inv(self.A)
        for k, surf in enumerate(spec.surfaces):
            i = model.member_index[surf.member]
            mem = model.members[i]
            for j, sec in enumerate(mem.sections):
                if sec.chord is None:
                    raise ModelError(model.source, f"aero.surfaces[{k}].chord",
                                     f"member '{surf.member}' is a lifting surface but element "
                                     f"{j} has no chord (give 'chord'/'chords' here or the "
                                     f"section's 'chord')")
            els = model.member_elements(surf.member)
            mn = model.member_nodes(surf.member)
            w = np.zeros(len(mn))
            wc = np.zeros(len(mn))
            wa = np.zeros(len(mn))
            loc = np.arange(len(els))
            for off, frac in ((0, 0.25), (1, 0.5), (2, 0.25)):
                np.add.at(w, 2 * loc + off, frac * ds[els])
                np.add.at(wc, 2 * loc + off, frac * ds[els] * chords[els])
                np.add.at(wa, 2 * loc + off, frac * ds[els] * chords[els] * (2 * refs[els] - 1))
            c_n = wc / w
            nodes.append(mn)
            width.append(w)
            b.append(0.5 * c_n)
            a.append(wa / wc)           # chord-weighted: the mean of a b over b
            cla.append(np.full(len(mn), surf.lift_slope))
            a0.append(np.full(len(mn), -surf.cl0 / surf.lift_slope))
            cd0.append(np.full(len(mn), surf.cd0))
            cm0.append(np.full(len(mn), surf.cm0))
            quasi.append(np.full(len(mn), surf.model == "quasi_steady"))
            s_nodes = model.node_s[mn]
            for fl in surf.flaps:
                lo, hi = sorted(fl.s_range)
                inside = (s_nodes >= lo - 1e-9) & (s_nodes <= hi + 1e-9)
                flaps.append(fl)
                flap_rows.append((k, inside))
        self.nodes = np.concatenate(nodes).astype(int)
        self.n = len(self.nodes)
        self.width = np.concatenate(width)
        self.b = np.concatenate(b)
        self.a = np.concatenate(a)
        self.cla = np.concatenate(cla)
        self.alpha0 = np.concatenate(a0)
        self.cd0 = np.concatenate(cd0)
        self.cm0 = np.concatenate(cm0)
        self.quasi = np.concatenate(quasi)
        # upper-surface sign from the undeformed frames (children resolved
        # through the tree): +1 when w_z points up in B
        H0 = Kinematics(model).evaluate(model.eps0, order=0).H
        self.sign = np.where(H0[self.nodes, 3, 2] >= 0.0, 1.0, -1.0)
        # flaps: per strip derivative tables (n, n_flaps), one column per
        # flap NAME (first appearance order): a name on several surfaces is
        # one input moving them all, each with its own sign (Flap.sign)
        self.flap_names = list(dict.fromkeys(fl.name for fl in flaps))
        nf = len(self.flap_names)
        self.cl_delta = np.zeros((self.n, nf))
        self.cm_delta = np.zeros((self.n, nf))
        offs = np.cumsum([0] + [len(x) for x in nodes])
        for fl, (k, inside) in zip(flaps, flap_rows):
            j = self.flap_names.index(fl.name)
            rows = offs[k] + np.flatnonzero(inside)
            self.cl_delta[rows, j] += fl.sign * fl.cl_delta
            self.cm_delta[rows, j] += fl.sign * fl.cm_delta
        self.delta = np.zeros(nf)
        self.body = BodyVelocity()
        self.state_strips = np.flatnonzero(~self.quasi)
        self.n_states = self.N * len(self.state_strips)

    # ------------------------------------------------------------ air data
    @property
    def air(self) -> AirData:
        """The air data the strips see (AirData: freestream [m/s, B] and
        density [kg/m^3]).  Written by the stepper when an input changes
        (``Transient.set_inputs(air=...)``) and by :meth:`set_speed`."""
        return self._air

    @air.setter
    def air(self, value: AirData):
        if not isinstance(value, AirData):
            raise TypeError(f"air must be an AirData, got {type(value).__name__}")
        self._air = value
        self._V = np.asarray(value.velocity, float)

    @property
    def V_inf(self) -> np.ndarray:
        """Freestream (3,) [m/s, B]: ``air.velocity`` (a copy)."""
        return self._V.copy()

    @property
    def rho(self) -> float:
        """Air density [kg/m^3]: ``air.density``."""
        return self._air.density

    @property
    def spec(self) -> AeroSpec:
        """The model's aero spec with the current air data (freestream and
        density cannot drift from :attr:`air`)."""
        a = self._air
        if (a.velocity, a.density) == (tuple(self._spec.freestream), self._spec.air_density):
            return self._spec
        return AeroSpec(a.density, a.velocity, self._spec.surfaces)

    def set_speed(self, speed: float):
        """Scale the freestream to magnitude ``speed`` [m/s] (direction and
        density kept)."""
        self.air = self._air.at_speed(speed)

    @property
    def speed(self) -> float:
        """|freestream| [m/s]."""
        return self._air.speed

    def with_air(self, air: AirData = None, delta=None) -> "AeroModel":
        """This model with other air data and/or held flap deflections
        (``delta`` (n_flaps,) [rad]): a shallow copy sharing the strips (the
        static solver and the linearization evaluate a given flight
        condition without changing the stepper's model).  ``self`` when
        both are None."""
        if air is None and delta is None:
            return self
        import copy
        other = copy.copy(self)
        if air is not None:
            other.air = air
        if delta is not None:
            other.delta = self.flap_vector(delta)
        return other

    # ------------------------------------------------------------ inputs
    def flap_vector(self, flaps) -> np.ndarray:
        """Held flap deflections as the (n_flaps,) array [rad] in the order
        of :attr:`flap_names`, from an array of that length or a mapping
        name -> deflection (flaps not named: 0).  ValueError for an unknown
        name or a wrong length."""
        nf = len(self.flap_names)
        if isinstance(flaps, dict):
            d = np.zeros(nf)
            for name, val in flaps.items():
                if name not in self.flap_names:
                    raise ValueError(f"unknown flap '{name}' (the model has "
                                     f"{', '.join(self.flap_names) or 'none'})")
                d[self.flap_names.index(name)] = float(val)
            return d
        d = np.array(flaps, float).reshape(-1)
        if d.shape != (nf,):
            raise ValueError(f"expected {nf} flap deflections, got {d.size}")
        return d

    def flap_deflection(self, loads=None, t: float = 0.0, held=None) -> np.ndarray:
        """The flap deflections the strips see at time ``t`` [s]: the held
        ones (``held``, default :attr:`delta`; (n_flaps,) [rad]) plus the
        load case's flap schedules (``loads.flaps``, aero/gust.py
        FlapInput).  The one place this sum is formed (static, transient,
        linearization and the air-load report call it)."""
        from .gust import flap_deflections
        base = self.delta if held is None else self.flap_vector(held)
        return base + flap_deflections(loads, self.flap_names, t)

    def gust_field(self, loads):
        """The load case's gusts (``loads.gusts``) as one field ``(t, p) ->
        (v_gust, vdot_gust)`` convected at the current freestream, or None."""
        from .gust import gust_field
        return gust_field(loads, self._V)

    def world_gust_field(self, loads, p_B, R, v_air, t_now):
        """The load case's gusts as fields frozen in the air (free flight;
        aero/gust.py ``in_world``), or None; a gust without a world form
        (turbulence) raises ValueError."""
        from .gust import world_gust_field
        return world_gust_field(loads, p_B, R, v_air, t_now)

    def air_motion(self, bs=None) -> BodyVelocity:
        """The body motion the strips see: ``self.body`` (the air-relative
        velocity perturbation) with B's rotation from ``bs``, a
        :class:`~strainbeam_ros.beam.body_motion.BodyState` of the
        structural body motion (or None: ``self.body`` alone).  The one
        place the structural rotation enters the air (static, transient,
        linearization and the air-load report call it)."""
        if bs is None or not (np.any(bs.w) or np.any(bs.alpha)):
            return self.body
        b = self.body
        return BodyVelocity(np.asarray(b.velocity, float), np.asarray(b.angular_velocity, float)
                            + bs.w, np.asarray(b.acceleration, float),
                            np.asarray(b.angular_acceleration, float) + bs.alpha)

    #: the strips' body motion in free flight (module function flight_air)
    flight_air = staticmethod(flight_air)

    def body_air_motion(self, body_motion, t: float, g) -> BodyVelocity:
        """:meth:`air_motion` of a
        :class:`~strainbeam_ros.beam.body_motion.BodyMotion` (or None) at
        time ``t`` [s] (``g`` (3,) [m/s^2] the model's gravity in B)."""
        return self.air_motion(None if body_motion is None else body_motion.state(t, g))

    @staticmethod
    def chain(Jn, D):
        """sum_n Jn_n^T D_n Jn_n (n_s, n_s) for per-strip node Jacobians D
        (n, 12, 12) and Jn (n, 12, n_s): the generalized matrix of a
        node-level derivative."""
        return _tg.chain(Jn, D)

    # ------------------------------------------------------ node level
    def _packed(self):
        """The per-strip constants of the kernels (aero/_kernels.py),
        built once (the strips do not change; the speed and body motion
        enter per call through :meth:`_air_vectors`)."""
        P = getattr(self, "_P", None)
        if P is None:
            P = np.ascontiguousarray(np.stack(
                [self.sign, self.b, self.a, self.cla, self.alpha0, self.cd0, self.cm0,
                 self.quasi.astype(float), self.width], axis=1))
            self._P = P
            self._pet = np.ascontiguousarray(np.stack([self.bv, self.g, self.Ainv @ self.g]))
            self._Ainv_c = np.ascontiguousarray(self.Ainv)
            self._cld = np.ascontiguousarray(self.cl_delta, float)
            self._cmd = np.ascontiguousarray(self.cm_delta, float)
        return P

    # ------------------------------------------- the compiled Newton step
    #: the compiled Newton iterations of an aeroelastic step
    #: (aero/_step_kernels.py; driven by beam/aero_step.py, which reaches
    #: it here, not by import) and its status "evaluate the gust"
    newton_kernel = staticmethod(_sk.aero_newton_kernel)
    NEED_GUST = _sk.NEED_GUST

    def kernel_args(self, delta, body):
        """The strip arguments of :attr:`newton_kernel` for one step: the
        strip nodes and unsteady strips, the packed constants of
        :meth:`strip_loads`, the air vectors of ``body`` (BodyVelocity)
        and the flap deflections ``delta`` (n_flaps,) [rad]."""
        P = self._packed()
        return (self.nodes, self.state_strips, P, self._cld, self._cmd,
                self._air_vectors(body), self._pet, self._Ainv_c, self.h_inf, self.rho,
                np.ascontiguousarray(delta, float))

    def _air_vectors(self, body):
        """(4, 3) real: V_inf - v_B, w_B, w_B', and A_0 = v_B' - w_B x
        (V_inf - v_B), the inertial acceleration of B's origin relative to
        the air with the freestream constant in B (module docstring)."""
        body = body or self.body
        air = np.empty((4, 3))
        V = self._V if getattr(body, "freestream", None) is None else body.freestream
        air[0] = V - np.asarray(body.velocity, float)
        air[1] = body.angular_velocity
        air[2] = body.angular_acceleration
        air[3] = body.acceleration
        (w0, w1, w2), (u0, u1, u2) = air[1].tolist(), air[0].tolist()
        if w0 or w1 or w2:              # (by hand: np.cross costs more than a strip call)
            air[3, 0] -= w1 * u2 - w2 * u1
            air[3, 1] -= w2 * u0 - w0 * u2
            air[3, 2] -= w0 * u1 - w1 * u0
        return air

    def _inputs(self, H, Hd, Hdd, mu, delta, v_gust, vdot_gust, dtype):
        """The strip inputs as C-contiguous, writeable arrays of one dtype
        (absent rates, states and gusts: shared zeros, which the kernels
        never write).  Writeable: numba types a read-only array apart and
        would compile (and cache) another copy of the kernel for every
        mix of read-only and writeable arguments."""
        n = self.n
        zeros = self.__dict__.setdefault("_zeros", {})

        def c(x, shape):
            if x is None:
                z = zeros.get((shape, dtype))
                if z is None:
                    z = zeros[(shape, dtype)] = np.zeros(shape, dtype)
                return z
            x = np.asarray(x)
            if x.shape != shape:
                x = np.broadcast_to(x, shape)
            if x.dtype == dtype and x.flags.c_contiguous and x.flags.writeable:
                return x
            return np.array(x, dtype, order="C")
        return (c(H, (n, 4, 3)), c(Hd, (n, 4, 3)), c(Hdd, (n, 4, 3)), c(mu, (n, self.N)),
                c(self.delta if delta is None else delta, (len(self.delta),)),
                c(v_gust, (n, 3)), c(vdot_gust, (n, 3)))

    def strip_loads(self, H, Hd=None, Hdd=None, mu=None, delta=None, v_gust=None,
                    vdot_gust=None, body: BodyVelocity = None, steady=False, details=False):
        """Node-level load function of every strip (compiled:
        :func:`~strainbeam_ros.aero._kernels.strip_loads`).

        H, Hd, Hdd: (n, 4, 3) the strip nodes' H, H' = J eps', H'' (B, m
        and m/s, m/s^2; rates relative to B); mu (n, N) inflow states [m/s];
        delta (n_flaps,) [rad]; v_gust, vdot_gust (n, 3) [m/s, m/s^2] in B;
        body: the air-relative body motion (default ``self.body``);
        ``steady``: lambda_0 = 0 (static equilibrium; also the quasi-steady
        strips).  Complex inputs are allowed (complex-step derivatives).
        Returns f (n, 4, 3) loads conjugate to H [N, N m] and mu_dot (n, N)
        [m/s^2]; with ``details`` also a dict of per-strip quantities
        (U_T, U_P, V [m/s], alpha [rad], q [Pa], lift, drag,
        normal_apparent [N/m], moment [N m/m], w34 [m/s], lambda0 [m/s],
        omega [rad/s]).
        """
        P = self._packed()
        cplx = any(np.iscomplexobj(x) for x in (H, Hd, Hdd, mu, delta, v_gust, vdot_gust)
                   if x is not None)
        dt = np.dtype(complex if cplx else float)
        args = self._inputs(H, Hd, Hdd, mu, delta, v_gust, vdot_gust, dt)
        n = self.n
        f = np.empty((n, 4, 3), dt)
        mud = np.empty((n, self.N), dt)
        det = np.empty((n, len(_ak.DETAILS)), dt)
        _ak.strip_loads(*args, P, self._cld, self._cmd, self._air_vectors(body), self._pet,
                        self._Ainv_c, self.h_inf, self.rho, bool(steady), f, mud, det)
        if not details:
            return f, mud
        return f, mud, {k: det[:, j] for j, k in enumerate(_ak.DETAILS)}

    def steady_states(self, H, v_gust=None, body: BodyVelocity = None):
        """Inflow states of the steady state at rest (lambda = 0):
        mu = -g w34 (docs/theory/aerodynamics.md Sec. 3: *not* mu = 0)."""
        _, _, d = self.strip_loads(H, steady=True, details=True, v_gust=v_gust, body=body)
        mu = -np.outer(d["w34"], self.g)
        mu[self.quasi] = 0.0
        return mu

    # ---------------------------------------------- node-level tangent
    #: the input groups of node_jacobians, in the kernel's column order
    _GROUPS = ("H", "Hd", "Hdd", "mu", "delta", "gust", "gust_rate")

    def _node_tangent(self, H, Hd, Hdd, mu, steady, delta, v_gust, vdot_gust, body):
        """df (n, 12, m), dm (n, N, m): every strip's derivatives over all
        its inputs (columns in the order of :attr:`_GROUPS`; compiled:
        :func:`~strainbeam_ros.aero._kernels.strip_tangents`), and the
        strip loads f (n, 4, 3) there."""
        P = self._packed()
        args = self._inputs(H, Hd, Hdd, mu, delta, v_gust, vdot_gust, np.dtype(float))
        m = 36 + self.N + len(self.delta) + 6
        df = np.empty((self.n, 12, m))
        dm = np.empty((self.n, self.N, m))
        fs = np.empty((self.n, 4, 3))
        _ak.strip_tangents(*args, P, self._cld, self._cmd, self._air_vectors(body), self._pet,
                           self._Ainv_c, self.h_inf, self.rho, bool(steady), df, dm, fs)
        return df, dm, fs

    def _group_slices(self):
        sizes = (12, 12, 12, self.N, len(self.delta), 3, 3)
        offs = np.concatenate([[0], np.cumsum(sizes)])
        return {name: slice(int(offs[k]), int(offs[k + 1]))
                for k, name in enumerate(self._GROUPS)}

    def node_jacobians(self, H, Hd=None, Hdd=None, mu=None, steady=False, wrt=("H",),
                       delta=None, v_gust=None, vdot_gust=None, body: BodyVelocity = None):
        """Derivatives of (f, mu_dot) of every strip with respect to its own
        node quantities, analytic (docs/theory/aerodynamics.md Sec. 5.1),
        strip by strip in compiled code
        (:func:`~strainbeam_ros.aero._kernels.strip_tangents`).

        wrt: any of 'H', 'Hd', 'Hdd' (each 12 inputs, H's row-major
        entries), 'mu' (N), 'delta' (n_flaps), 'gust' (3), 'gust_rate' (3);
        body: the air-relative body motion (default ``self.body``).  Returns
        a dict name -> (df (n, 12, m), dmud (n, N, m)) [loads conjugate to H
        and inflow rates per unit of the input].
        """
        for name in wrt:
            if name not in self._GROUPS:
                raise ValueError(name)
        df, dm, _ = self._node_tangent(H, Hd, Hdd, mu, steady, delta, v_gust, vdot_gust,
                                       body)
        sl = self._group_slices()
        return {name: (df[:, :, sl[name]], dm[:, :, sl[name]])
                for name in self._GROUPS if name in wrt}

    # ------------------------------------------------ generalized forces
    def full_loads(self, f_strips, N_nodes):
        """Scatter strip loads (n, 4, 3) onto all nodes (N, 4, 3)."""
        f = np.zeros((N_nodes, 4, 3))
        _ak.scatter_add(f, self.nodes, np.ascontiguousarray(f_strips, float))
        return f

    def static_force(self, st, tangent=False, delta=None, body: BodyVelocity = None):
        """Generalized air load of the static problem at ``st`` (rest,
        lambda = 0; flap deflections ``delta`` [rad], default self.delta;
        ``body`` the air-relative body motion, a steady rotation in a
        static problem, default ``self.body``):
        R_A (n_s,) and, with ``tangent``, dR_A/d eps (n_s, n_s; ``st`` of
        order 2), exact."""
        H = st.H[self.nodes]
        if not tangent:
            fs, _ = self.strip_loads(H, delta=delta, steady=True, body=body)
            return st.adjoint(self.full_loads(fs, st.H.shape[0])), None
        df, _, fs = self._node_tangent(H, None, None, None, True, delta, None, None, body)
        f = self.full_loads(fs, st.H.shape[0])
        R = st.adjoint(f)
        Jn, sup = _tg.strip_jacobian_rows(self, st)
        dR = st.hessian_contract(f) + _tg.chain(Jn, df[:, _tg.F_ROWS, self._group_slices()["H"]],
                                                sup)
        return R, dR

    def linear_blocks(self, st, mu0=None, Hd=None, Hdd=None, inputs=True, delta=None,
                      v_gust=None, vdot_gust=None, body: BodyVelocity = None):
        """Linearization about the state at rest ``st`` (order 2) with inflow
        states ``mu0`` (default the steady ones).  Generalized matrices
        (docs/theory/linearization.md): ``K_A = dR_A/d eps``, ``C_A = dR_A/d eps'``,
        ``M_A = -dR_A/d eps''`` (n_s, n_s), ``G_mu = dR_A/d mu`` (n_s, n_mu)
        and the inflow rows ``mu' = W_eps d eps + W_epsd d eps' + A_mu mu``
        over the unsteady strips' states (n_mu = N n_unsteady, strip-major),
        plus input columns for the flaps (``B_delta``, ``Bmu_delta``), a
        uniform gust velocity along each B axis (``B_gust``, ``Bmu_gust``)
        and its rate (``B_gust_rate``: apparent mass only).
        With node rates ``Hd``, ``Hdd`` (n, 4, 3) of a moving state: the same
        derivatives there, without the d(J eps')/d eps products (the Newton
        tangent of the transient takes the combination
        :meth:`iteration_blocks`).  Implemented in :mod:`.tangent`.
        """
        return _tg.linear_blocks(self, st, mu0, Hd, Hdd, inputs, delta, v_gust, vdot_gust,
                                 body)

    def iteration_blocks(self, st, mu, Hd, Hdd, bp, gp, delta=None, v_gust=None,
                         vdot_gust=None, body: BodyVelocity = None):
        """The air blocks of the transient's iteration matrix at the iterate
        ``st`` (order 2) with strip-node rates ``Hd``, ``Hdd`` (n, 4, 3) and
        inflow states ``mu`` (n, N) [m/s], along the Newton increment whose
        strains, rates and accelerations move as (1, gp, bp) [1, 1/s,
        1/s^2]: ``T_A = K_A + gp C_A - bp M_A`` (n_s, n_s) [N], ``G_mu``
        (n_s, n_mu), ``W = W_eps + gp W_epsd`` (n_mu, n_s) and the diagonal
        blocks ``A_mu_blocks`` (n_unsteady, N, N) [1/s] of A_mu (the blocks
        of :meth:`linear_blocks`; implemented in :mod:`.tangent`)."""
        return _tg.iteration_blocks(self, st, mu, Hd, Hdd, bp, gp, delta, v_gust, vdot_gust,
                                    body)

    def distribution(self, st, delta=None, body: BodyVelocity = None):
        """Steady air loads at the static state ``st``: the strip loads
        (n, 4, 3) conjugate to H (nodal, times the strip width) and the dict
        of per-strip quantities of :meth:`strip_loads` (per unit span)."""
        H = st.H[self.nodes]
        fs, _, d = self.strip_loads(H, steady=True, details=True, delta=delta, body=body)
        return fs, d
