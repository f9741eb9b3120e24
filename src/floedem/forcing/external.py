"""What the time step reads of the forcing: one named record instead of sixteen slots.

Units: SI. :meth:`floedem.Model._forcing_tuple` fills a :class:`ForcingArrays` from the model's
wind, current and tilt; the compiled step (:func:`floedem.integrate.advance_particles`) takes
its fields as positional arguments in this order (numba passes them as a plain tuple), which
``tests/forcing/test_external.py`` checks against the kernel's own argument names.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ForcingArrays(NamedTuple):
    """The forcing of one batch of steps, as the kernels read it."""

    wind_kind: int  # FieldKind of the wind
    wind_p: np.ndarray  # its parameter vector
    wind_s: np.ndarray  # (n, 2) per-particle samples (FieldKind.SAMPLED)
    wind_g: np.ndarray  # gridded records (GRIDDED; a dummy otherwise)
    wind_l: np.ndarray  # gridded lookup table (GRIDDED; a dummy otherwise)
    cur_kind: int  # the same for the ocean current
    cur_p: np.ndarray
    cur_s: np.ndarray
    cur_g: np.ndarray
    cur_l: np.ndarray
    tilt_kind: int  # TiltKind of the sea-surface tilt
    tilt_p: np.ndarray
    tilt_g: np.ndarray
    tilt_l: np.ndarray
    coriolis: np.ndarray  # f per particle (1/s)
    problems: np.ndarray  # first forcing problem per particle (gridded fields; else 1 row)
