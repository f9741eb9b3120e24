"""The ``floedem`` command's entry point: stop signals are handled before anything loads.

Loading numpy, numba and the compiled kernels takes a second or more; a Ctrl-C, SIGTERM or
SIGHUP in that time ends the command with one line and the shell's status (128 + the signal),
not a traceback. The commands then install their own handlers (:mod:`floedem.cli.commands`).
"""

from __future__ import annotations

import signal
import sys

from floedem.signals import STOP_SIGNALS


def _stopped_while_starting(signum: int, frame: object) -> None:
    sys.stderr.write(
        f"stopped by {signal.Signals(signum).name} while starting; nothing was written\n"
    )
    sys.exit(128 + signum)


def main() -> None:
    """Run the ``floedem`` command."""
    for s in STOP_SIGNALS:
        signal.signal(s, _stopped_while_starting)
    from floedem.cli.commands import main as command

    command()
