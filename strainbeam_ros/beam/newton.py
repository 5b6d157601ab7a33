"""The Newton policy: one set of iteration constants for statics and the
transient (docs/theory/time-integration.md Sec. 2; the static load
stepping: docs/theory/statics.md).

Both solvers iterate ``x <- x - T^-1 r(x)``; they differ in the matrix
``T`` and in what "converged" means, but the numbers that decide it live
here, in :class:`NewtonPolicy`, and nowhere else: ``beam/static.py``
(``_newton_at``, ``_newton``), the Python loop of ``Transient._step`` and
the compiled loop ``_eom_kernels.newton_kernel`` (which takes them as
arguments) read the same object.

The transient (modified Newton, one factorization kept over many
iterations and steps):

* the iteration matrix is refactored at the iterate when there is none,
  or when the residual contracted by less than ``refresh_rate`` (0.25:
  rel_k / rel_{k-1} > 0.25) and the matrix was not factored in this step;
* a step is accepted when the relative residual (:func:`step_residual`)
  is below ``tol`` and the constraint violation ``max |Phi| / span`` below
  ``constraint_tol_transient`` (1e-10);
* unconstrained structural models may accept without another residual
  evaluation (a posteriori): after the second correction, when the
  measured contraction rate is below ``accept_rate`` (0.1) and predicts a
  residual ``rate * rel`` below ``accept_margin * tol`` (0.5 tol), or
  when the correction is at the round-off floor, ``max |dq| <=
  step_floor * max |q|`` (1e-14);
* a step that fails in ``max_iter`` iterations (default
  ``max_iter_transient``, 12) is retried in ``substeps`` (2, 4, 8, 16)
  substeps.

Statics (full Newton on the exact tangent, automatic load stepping; at
most ``max_iter_static`` (30) iterations per load step, the fixed-point
method ``max_iter_fixed_point`` (2000) in all):

* converged at an iterate after the first when the relative residual
  (:func:`static_residual`) is below ``tol`` and the constraint violation
  below ``constraint_tol_static`` (1e-12), or after a correction when the
  residual or the relative correction ``|d|_2 / max(|eps|_2,
  correction_floor)`` is below ``tol``;
* diverged after ``diverge_after`` (3) iterations when the residual grew
  by ``diverge_growth`` (1e3) over the best so far and is above
  ``diverge_floor`` (1e-3);
* load steps: a step whose first correction turns a member by more than
  ``max_step_rotation`` (0.5 rad) is refused (the increment shrinks by
  0.8 max_step_rotation / rotation, within [0.1, 0.5]); the load-factor
  increment doubles after a step of at most ``easy_iterations`` (6)
  iterations whose first correction turned a member less than half
  ``max_step_rotation``, halves on any other failure, and the solve gives
  up below ``min_load_increment`` (1e-5).

The two relative residuals are different norms, kept so because each
solver's results (iteration counts, converged states) depend on its own:

* :func:`static_residual` (``StaticResult.residual``): the 2-norm ratio
  ``|r|_2 / max(|K (eps - eps0)|_2, lf |R_ext|_2)``;
* :func:`step_residual` (``Transient.stats['residual']``): the max-norm
  ratio ``max_i |r_i| / F``, with ``F`` the largest component of any
  nodal force term (inertia ``M H''``, applied loads with gravity and air
  loads, and the elastic and damping forces ``K (q - eps0) + C qd``);
  the compiled kernels compute ``F`` as they assemble the residual
  (``_eom_kernels.loads_kernel``).

Both floor their denominator at ``SCALE_FLOOR`` (1e-300) so that a state
with no force at all has a finite ratio.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NewtonPolicy", "POLICY", "SCALE_FLOOR", "static_residual", "static_scale",
           "step_residual"]

#: smallest force scale [N] of a relative residual (a state without force)
SCALE_FLOOR = 1e-300


@dataclass(frozen=True)
class NewtonPolicy:
    """The constants of the Newton iterations (module docstring).  All
    dimensionless; the tolerance ``tol`` stays an argument of the solvers,
    and so does ``max_iter``, whose defaults are the ``max_iter_*``
    fields."""

    # iterations per transient step (before substeps), per static load
    # step, and of the fixed-point method
    max_iter_transient: int = 12
    max_iter_static: int = 30
    max_iter_fixed_point: int = 2000
    # transient (modified Newton)
    refresh_rate: float = 0.25
    accept_rate: float = 0.1
    accept_margin: float = 0.5
    step_floor: float = 1e-14
    constraint_tol_transient: float = 1e-10
    #: the inflow residual's scale floor, relative to (V / b_min) V of the
    #: strips (a wing at rest at zero incidence)
    inflow_floor: float = 1e-12
    #: massless strains of the initial state settle to 0.01 tol
    settle_tol: float = 0.01
    substeps: tuple = (1, 2, 4, 8, 16)
    # statics (full Newton with load stepping)
    constraint_tol_static: float = 1e-12
    correction_floor: float = 1e-12
    diverge_after: int = 3
    diverge_growth: float = 1e3
    diverge_floor: float = 1e-3
    max_step_rotation: float = 0.5
    easy_iterations: int = 6
    min_load_increment: float = 1e-5
    # trim (aero/trim.py: damped Gauss-Newton on the six balances of B,
    # docs/theory/flight-dynamics.md Sec. 2): largest step of an angle unknown
    # (alpha, sideslip, a control) [rad], backtracking factor, smallest step
    # fraction before SolverError, relative step below which a
    # least-squares trim has stopped
    trim_max_angle_step: float = 0.1
    trim_backtrack: float = 0.5
    trim_min_fraction: float = 1e-3
    trim_step_floor: float = 1e-12

    def compiled_args(self):
        """(refresh_rate, accept_rate, accept_margin, step_floor): the
        arguments of ``_eom_kernels.newton_kernel`` after ``max_iter``."""
        return (float(self.refresh_rate), float(self.accept_rate), float(self.accept_margin),
                float(self.step_floor))

    def refresh(self, rate, fresh):
        """Refactor the iteration matrix: the residual contracted by less
        than ``refresh_rate`` and the matrix is not from this step."""
        return rate > self.refresh_rate and not fresh

    def accept_a_posteriori(self, rate, rel, tol, dmax, qmax):
        """Accept without another residual: the contraction ``rate``
        predicts ``rate * rel < accept_margin * tol``, or the correction
        ``dmax`` is at the round-off floor of the state size ``qmax``."""
        return ((rate < self.accept_rate and rate * rel < self.accept_margin * tol)
                or dmax <= self.step_floor * qmax)


#: the policy every solver uses unless given another
POLICY = NewtonPolicy()


def static_residual(r, scale):
    """The static relative residual ``|r|_2 / scale`` (r: the n_s strain
    rows; scale: :func:`static_scale`)."""
    return float(np.linalg.norm(r) / scale)


def static_scale(f_int, R_ext, load_factor=1.0):
    """``max(|f_int|_2, load_factor |R_ext|_2, SCALE_FLOOR)`` [N, N m]:
    the denominator of :func:`static_residual`."""
    return max(np.linalg.norm(f_int), load_factor * np.linalg.norm(R_ext), SCALE_FLOOR)


def step_residual(r, scale):
    """The transient relative residual ``max |r| / scale`` (r: the n_s
    strain rows; scale: the largest nodal force component the residual
    kernels return, floored at SCALE_FLOOR)."""
    return float(np.abs(r).max() / scale)
