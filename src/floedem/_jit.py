"""Numba settings, set in one place.

``kernel`` compiles a small scalar function that other kernels inline; ``parallel_kernel``
compiles a loop over particles with ``prange``. Both cache their machine code on disk so that a
second run starts without compiling. Set ``NUMBA_DISABLE_JIT=1`` to run everything as plain
Python (slow, but useful for coverage and debugging).

Numba's cache checks only the source file of the function it compiled, not the files of the
kernels inlined into it: after an edit (or an upgrade) elsewhere it would silently run stale
machine code. So the cache lives in a folder named after a hash of all of floedem's source
(under ``$XDG_CACHE_HOME/floedem/numba``, default ``~/.cache``): any change to the code gives a
fresh cache. A ``NUMBA_CACHE_DIR`` set by the user is respected as it is.
"""

import hashlib
import os
from pathlib import Path

import numba

PACKAGE_ROOT = Path(__file__).resolve().parent
HASH_LENGTH = 16
"""Hex digits of the source hash in the cache folder's name."""


def source_hash() -> str:
    """A hash of every Python source file of the package (names and contents)."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_ROOT.rglob("*.py")):
        digest.update(path.relative_to(PACKAGE_ROOT).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:HASH_LENGTH]


def kernel_cache_dir() -> Path:
    """The folder for compiled kernels of this exact source."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "floedem" / "numba" / source_hash()


def _use_source_keyed_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = kernel_cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:  # no writable cache home: numba's own default (next to the sources)
        return
    numba.config.CACHE_DIR = str(folder)


_use_source_keyed_cache()

kernel = numba.njit(cache=True, fastmath=False, nogil=True)
"""Decorator for serial compiled kernels."""

inline_kernel = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")
"""Decorator for a kernel that takes arrays (or the constants record) and is called once per
particle or per contact: numba inlines it into its caller, so the arrays are not passed on every
call (a call with twenty array arguments costs more than the contact it computes; one with three
arrays, as a gridded lookup, still doubles its cost). Kernels of scalars only stay ``kernel``:
LLVM inlines those, and inlining them here too only lengthens the first compile."""


def parallel_kernel(func):
    """Decorator for compiled kernels whose outer loop is a ``numba.prange``."""
    return numba.njit(cache=True, fastmath=False, nogil=True, parallel=True)(func)
