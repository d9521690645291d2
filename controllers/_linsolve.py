"""A small dense solve for the controllers' compiled steps: :func:`lu_solve`, Gaussian
elimination with partial pivoting (LAPACK dgesv's algorithm, the row with the largest |pivot|
first), for the square input maps of a step (B̄ = SᵀB, B2 = ΩᵀB; m ≤ ~10), no allocation.

It is defined in :mod:`controllers.dongxu_kernels`, whose fused Dong–Xu step calls it inside a
kernel: numba's cache tracks a kernel's own file only, so a kernel may call only kernels of its
file (``mmrbd/_jit.py``). Other controllers call it from Python, through this module.
"""

from __future__ import annotations

from .dongxu_kernels import lu_solve

__all__ = ["lu_solve"]
