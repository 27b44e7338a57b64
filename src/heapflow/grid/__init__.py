"""Finite-volume solver of the thick-flow equations, Eq. (e1), on a fixed grid.

- :mod:`._kernels`: numba kernels (explicit loops, preallocated outputs).
- :mod:`._reference`: their plain-NumPy twins, same signatures.
- :mod:`.solver`: :func:`solve_grid`, the driver behind ``heapflow.solve``.

Importing this package does not compile anything; the kernels compile (or load from
the numba cache) on first use.
"""

from .solver import SCHEMES, solve_grid

__all__ = ["SCHEMES", "solve_grid"]
