"""Numba settings, set in one place.

``kernel`` compiles a small scalar function that other kernels inline; ``parallel_kernel``
compiles a loop over particles with ``prange``. Both cache their machine code on disk so that a
second run starts without compiling. Set ``NUMBA_DISABLE_JIT=1`` to run everything as plain
Python (slow, but useful for coverage and debugging).
"""

import numba

kernel = numba.njit(cache=True, fastmath=False, nogil=True)
"""Decorator for serial compiled kernels."""


def parallel_kernel(func):
    """Decorator for compiled kernels whose outer loop is a ``numba.prange``."""
    return numba.njit(cache=True, fastmath=False, nogil=True, parallel=True)(func)
