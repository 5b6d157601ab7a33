"""Linear aeroelastic model about a static equilibrium; flutter and divergence.

``docs/theory/linearization.md``: about the static aeroelastic
equilibrium ``eps_s`` at a flight speed (steady air loads, lambda = 0, at
rest), the perturbation state ``x = [d eps; d eps'; d mu]`` obeys
``E x' = F x + G u`` with

    E = blockdiag(I, M_FF + M_A, I)
    F = [[0, I, 0], [-(K_t - K_A), -(C - C_A), G_mu], [W_eps, W_epsd, A_mu]]

``K_t`` the structural tangent at eps_s (stiffness minus the load
stiffness of gravity and the other loads), ``C`` the structural damping;
``K_A, C_A, M_A, G_mu`` and the inflow rows from
:meth:`AeroModel.linear_blocks` (exact, analytic).  Flutter: an
oscillatory eigenvalue's real part crosses zero; divergence: a real one
does.  Every speed re-solves the static equilibrium (the linear model of a
very flexible wing depends on its deflection).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ..errors import ModelError, SolverError
from .flutter_tracking import ModeTrack, track_modes  # noqa: F401  (re-exported)
from .static import StaticProblem, solve_static
from .system import BeamSystem

#: |imag| [rad/s] below which an eigenvalue counts as real (divergence)
REAL_TOL = 1e-6


@dataclass
class LinearAeroelastic:
    """E x' = F x (+ G u): state x = [d eps (n_s); d eps' (n_s); d mu
    (n_mu)]; speed [m/s]; static: the StaticResult linearized about;
    blocks: the aerodynamic blocks of AeroModel.linear_blocks."""

    E: np.ndarray
    F: np.ndarray
    speed: float
    static: object
    blocks: dict
    ns: int
    n_mu: int
    M: np.ndarray = None
    C: np.ndarray = None
    K: np.ndarray = None
    #: the AeroModel linearized (None for a structural model), the body
    #: motion of the load case (BodyState or None) and the flap deflections
    #: [rad] of the equilibrium (beam/linear.py builds its outputs on them)
    aero: object = None
    body: object = None
    delta: np.ndarray = None

    @property
    def A(self) -> np.ndarray:
        """State matrix E^-1 F (E is the identity but for the mass block)."""
        ns = self.ns
        A = self.F.copy()
        A[ns:2 * ns] = sla.solve(self.M, self.F[ns:2 * ns], assume_a="gen")
        return A

    def eigenvalues(self) -> np.ndarray:
        """All eigenvalues s [1/s] (complex), unsorted."""
        return np.linalg.eigvals(self.A)


def linearize(model, loads=None, speed: float = None, system: BeamSystem = None,
              eps_start=None, static=None, air=None, flaps=None) -> LinearAeroelastic:
    """Linear aeroelastic model of ``model`` (with an ``aero`` block) about
    its static equilibrium under its air loads at ``speed`` [m/s] (the
    freestream scaled to that magnitude; default as given), the model's
    gravity and ``loads`` (a LoadSet).  ``air`` (AirData, default the
    system's) and ``flaps`` (held deflections [rad]) as in
    ``Transient.set_inputs``; ``speed`` rescales ``air``.  The system's
    AeroModel is left at this air (as ``set_speed`` did: a Transient built
    on the same system then flies at the linearized condition); the held
    flaps apply to this linearization only.  Constrained models are
    refused."""
    sys = system or BeamSystem(model)
    if sys.aero is None:
        raise ModelError(model.source, "aero", "the model has no 'aero' block")
    if model.constraints:
        raise ModelError(model.source, "constraints",
                         "aeroelastic linearization of constrained models is not supported")
    air = sys.aero.air if air is None else air
    if speed is not None:
        air = air.at_speed(speed)
    sys.aero.air = air
    aero = sys.aero.with_air(None, flaps)
    if static is None:
        static = solve_static(model, loads, system=sys, eps_start=eps_start, air=air,
                              flaps=flaps)
    eps = static.eps.ravel()
    st = sys.kin.evaluate(eps.reshape(-1, 4), order=2)
    prob = StaticProblem(sys, loads, aero=False)
    _, Kt, _, _ = prob.residual(eps, np.zeros(0))
    # a steady body rotation of the load case: in the strips' air
    # velocities (as in the equilibrium) and as the gyroscopic matrix
    delta = aero.flap_deflection(loads, 0.0)
    blk = aero.linear_blocks(st, delta=delta, body=aero.air_motion(prob.body))
    ns = sys.ns
    nm = blk["A_mu"].shape[0]
    M = sys.M_FF(st) + blk["M_A"]
    C = sys.C - blk["C_A"]
    if prob.body is not None and prob.body.rotating:
        from .body_motion import gyroscopic
        C = C + gyroscopic(sys, st, prob.body)
    K = Kt - blk["K_A"]
    n = 2 * ns + nm
    E = np.eye(n)
    E[ns:2 * ns, ns:2 * ns] = M
    F = np.zeros((n, n))
    F[:ns, ns:2 * ns] = np.eye(ns)
    F[ns:2 * ns, :ns] = -K
    F[ns:2 * ns, ns:2 * ns] = -C
    F[ns:2 * ns, 2 * ns:] = blk["G_mu"]
    F[2 * ns:, :ns] = blk["W_eps"]
    F[2 * ns:, ns:2 * ns] = blk["W_epsd"]
    F[2 * ns:, 2 * ns:] = blk["A_mu"]
    return LinearAeroelastic(E, F, aero.speed, static, blk, ns, nm, M, C, K, aero=aero,
                             body=prob.body, delta=delta)


def linearize_structure(model, loads=None, system: BeamSystem = None,
                        eps_start=None) -> LinearAeroelastic:
    """Linear structural model (no air; an 'aero' block is ignored) about
    the static equilibrium under ``loads`` (a LoadSet, its body motion
    included: centrifugal stiffness in K, gyroscopic matrix in C) and the
    model's gravity: ``E x' = F x`` with x = [d eps; d eps'] (n_mu = 0),
    speed 0.  Constrained models are refused."""
    sys = system or BeamSystem(model)
    if model.constraints:
        raise ModelError(model.source, "constraints",
                         "linearization of constrained models is not supported")
    sys.require_mass("linearization")
    prob = StaticProblem(sys, loads, aero=False)
    static = solve_static(model, loads, system=sys, eps_start=eps_start) \
        if sys.aero is None else _solve_static_without_air(sys, prob, eps_start)
    eps = static.eps.ravel()
    st = sys.kin.evaluate(eps.reshape(-1, 4), order=2)
    _, K, _, _ = prob.residual(eps, np.zeros(0))
    ns = sys.ns
    M = sys.M_FF(st)
    C = np.array(sys.C, float, copy=True)
    if prob.body is not None and prob.body.rotating:
        from .body_motion import gyroscopic
        C = C + gyroscopic(sys, st, prob.body)
    E = np.eye(2 * ns)
    E[ns:, ns:] = M
    F = np.zeros((2 * ns, 2 * ns))
    F[:ns, ns:] = np.eye(ns)
    F[ns:, :ns] = -K
    F[ns:, ns:] = -C
    return LinearAeroelastic(E, F, 0.0, static, {}, ns, 0, M, C, K, body=prob.body)


def _solve_static_without_air(sys, prob, eps_start):
    from .static import _newton
    from .newton import POLICY
    eps = sys.eps0.copy() if eps_start is None else np.array(eps_start, float).ravel()
    res = _newton(prob, eps, np.zeros(prob.cons.m), 1e-10, POLICY.max_iter_static, POLICY)
    if not res.converged:
        raise SolverError(f"static solution did not converge ({res.iterations} iterations, "
                          f"relative residual {res.residual:.3g})")
    return res


@dataclass
class FlutterResult:
    """flutter_speed [m/s] and flutter_frequency_hz (None if no flutter in
    the sweep), divergence_speed [m/s] (None if none), sweep: list of
    dicts {speed, eigenvalues (complex array), growth_oscillatory (largest
    sigma/|s| of the oscillatory roots), frequency [rad/s] of that root,
    growth_real (largest real root [1/s])}."""

    flutter_speed: float = None
    flutter_frequency_hz: float = None
    divergence_speed: float = None
    sweep: list = field(default_factory=list)

    def modes(self) -> list:
        """The roots tracked across the sweep's speeds (:func:`track_modes`)."""
        return track_modes([p["speed"] for p in self.sweep],
                           [p["eigenvalues"] for p in self.sweep])

    def to_json(self) -> dict:
        """flutter_speed, flutter_frequency_hz, divergence_speed, sweep
        (every speed's eigenvalues as [re, im] [1/s]) and ``modes``: the
        :func:`track_modes` tracks."""
        return dict(flutter_speed=self.flutter_speed,
                    flutter_frequency_hz=self.flutter_frequency_hz,
                    divergence_speed=self.divergence_speed,
                    sweep=[dict(speed=float(p["speed"]),
                                eigenvalues=[[float(z.real), float(z.imag)]
                                             for z in p["eigenvalues"]])
                           for p in self.sweep],
                    modes=[m.to_json() for m in self.modes()])


#: growth measure of a root: sigma/|s| (minus the damping ratio); roots
#: within this of zero count as neutral (undamped stiff modes, e.g. the
#: extension of an EA = 1e9 N wing, come out at +-1e-12 from round-off)
NEUTRAL = 1e-8


def _growth(eig):
    """(largest sigma/|s| of the oscillatory roots minus NEUTRAL, that
    root's |imag| [rad/s], largest real part [1/s] of the real roots)."""
    osc = np.abs(eig.imag) > REAL_TOL * max(1.0, float(np.abs(eig).max()))
    go, wo = -np.inf, 0.0
    if osc.any():
        rel = np.where(osc, eig.real / np.maximum(np.abs(eig), 1e-300), -np.inf)
        k = int(np.argmax(rel))
        go, wo = float(rel[k]) - NEUTRAL, float(abs(eig.imag[k]))
    gr = float(np.max(np.where(~osc, eig.real, -np.inf))) if (~osc).any() else -np.inf
    return go, wo, gr


def flutter_sweep(model, speeds, loads=None, refine: bool = True,
                  system: BeamSystem = None) -> FlutterResult:
    """Eigenvalues of the linear aeroelastic model at every speed of
    ``speeds`` [m/s] (ascending), each about its own static equilibrium.
    Flutter: the first speed interval where the largest real part of the
    oscillatory roots turns positive; divergence: the same for real roots.
    With ``refine`` the crossing is located by the secant/bisection
    method (Brent) on re-linearizations, not interpolated."""
    from scipy.optimize import brentq
    sys = system or BeamSystem(model)
    speeds = np.asarray(speeds, float)
    res = FlutterResult()
    prev = None
    eps = None
    statics = {}

    def at(V, eps_start=None):
        lin = linearize(model, loads, V, system=sys, eps_start=eps_start)
        return lin, lin.eigenvalues()

    for V in speeds:
        try:
            lin, eig = at(V, eps)
        except SolverError:
            if res.divergence_speed is None and prev is not None:
                res.divergence_speed = float(V)   # no static equilibrium beyond
            break
        eps = lin.static.eps
        statics[float(V)] = eps
        go, wo, gr = _growth(eig)
        res.sweep.append(dict(speed=float(V), eigenvalues=eig, growth_oscillatory=go,
                              growth_real=gr, frequency=wo))
        if prev is not None:
            V0, go0, wo0, gr0, e0 = prev
            if res.flutter_speed is None and go0 < 0.0 <= go:
                Vf, wf = _cross(at, V0, V, go0, go, wo0, wo, 0, e0, refine, brentq)
                res.flutter_speed, res.flutter_frequency_hz = Vf, wf / (2 * np.pi)
            if res.divergence_speed is None and gr0 < 0.0 <= gr:
                Vd, _ = _cross(at, V0, V, gr0, gr, 0.0, 0.0, 2, e0, refine, brentq)
                res.divergence_speed = Vd
        prev = (float(V), go, wo, gr, eps)
    return res


def _cross(at, V0, V1, g0, g1, w0, w1, which, eps0, refine, brentq):
    """Speed (and frequency [rad/s]) where growth ``which`` (0 oscillatory,
    2 real) crosses zero between V0 and V1.  The refinement follows the
    crossing root itself (the root nearest the one that is unstable at V1),
    whose sigma/|s| (or sigma) is smooth in V, with Brent's method."""
    Vl = V0 + (V1 - V0) * (-g0) / (g1 - g0)
    wl = w0 + (w1 - w0) * (Vl - V0) / (V1 - V0)
    if not refine:
        return float(Vl), float(wl)
    eig1 = at(V1, eps0)[1]
    if which == 0:
        rel = np.where(np.abs(eig1.imag) > 0, eig1.real / np.abs(eig1), -np.inf)
        z1 = eig1[int(np.argmax(rel))]
    else:
        z1 = eig1[int(np.argmax(np.where(np.abs(eig1.imag) <= REAL_TOL * np.abs(eig1).max(),
                                         eig1.real, -np.inf)))]
    z1 = complex(z1.real, abs(z1.imag))

    def root(V):
        e = at(V, eps0)[1]
        e = e[e.imag >= 0] if which == 0 else e
        return e[int(np.argmin(np.abs(e - z1)))]

    def fn(V):
        z = root(V)
        return z.real / abs(z) if which == 0 else z.real

    try:
        Vc = brentq(fn, V0, V1, xtol=1e-5 * V1)
    except (ValueError, SolverError):
        return float(Vl), float(wl)
    return float(Vc), float(abs(root(Vc).imag))
