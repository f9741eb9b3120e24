"""The signals that stop a run cleanly: Ctrl-C, and what batch schedulers and closing terminals
send. Kept apart (it imports nothing heavy) so that the command's entry point can install its
handlers before numpy and numba load."""

from __future__ import annotations

import signal

STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
"""SIGINT, SIGTERM and SIGHUP, where the platform has them."""
