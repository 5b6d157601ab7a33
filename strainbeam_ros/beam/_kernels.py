"""Compiled (numba) kernels of the kinematics (docs/theory/beam.md Secs. 2-3):
the index of the three modules that hold them, one implementation each.

* :mod:`._exp_kernels`: element exponentials and their strain derivatives
  (``exp_kernel``; Sec. 2 "Element exponential"), and ``_jit``, the numba
  decorator (``cache=True``) of every beam and strip kernel (``_nb``: numba);
* :mod:`._tree_kernels`: the tree recursions (``tree_topology``,
  ``tree_kernel``, ``forward_kernel``, ``adjoint_kernel``, ``w_kernel``,
  ``jacobian_kernel``; Secs. 2-3);
* :mod:`._mass_kernels`: the load Hessian (``hessian_kernel``; Sec. 3) and
  the generalized mass (``mass_matrix_kernel``, ``csr_matmul``;
  docs/theory/equations-of-motion.md Sec. 1).

:mod:`.kinematics` holds the topology and the Python API and calls them
through this module (``from . import _kernels as _k``), as do
:mod:`.system` and :mod:`._eom_kernels`.  Compiled once and kept on disk
(``cache=True``); the earlier vectorized numpy code took 25-40 numpy calls
per residual evaluation.
"""

from __future__ import annotations

from ._exp_kernels import _jit, _nb, exp_kernel
from ._mass_kernels import csr_matmul, hessian_kernel, mass_matrix_kernel
from ._tree_kernels import (adjoint_kernel, forward_kernel, jacobian_kernel, tree_kernel,
                            tree_topology, w_kernel)

__all__ = ["exp_kernel", "tree_topology", "tree_kernel", "forward_kernel", "adjoint_kernel",
           "w_kernel", "jacobian_kernel", "hessian_kernel", "csr_matmul",
           "mass_matrix_kernel", "_jit", "_nb"]
