"""The files a run writes, kept safe: one run per file, no silent overwrite, checked up front.

Before anything is computed, :class:`RunFiles` checks a run's outputs (particle NetCDF, gridded
NetCDF, checkpoint):

- they are distinct files, and none of them is one of the run's inputs (configuration, forcing,
  ice or coastline files);
- none exists already unless the user said to overwrite it (or the run resumes into it);
- each folder exists or can be made and is writable, and each name fits the file system.

It then takes a lock on each (``NAME.lock`` beside it, through :mod:`filelock`, so the
operating system releases it when the process ends, even on SIGKILL). A second run on the same
files stops at once, naming the run that holds them. The lock file records that run (process
id, host, start time, command), and :func:`holder` tells a file some run still writes from
one whose run was killed.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
import sys
from collections.abc import Iterable, Mapping
from datetime import UTC, datetime
from pathlib import Path

from filelock import FileLock, Timeout

from floedem.errors import FloedemError

LOCK_SUFFIX = ".lock"
LONGEST_SUFFIX = ".resume.tmp"
"""The longest suffix a run adds to an output's name (temporary files); the name must leave
room for it."""


class OutputError(FloedemError):
    """An output cannot be written safely: in use, already there, an input, or unwritable."""


def lock_file(path: str | Path) -> Path:
    """The lock file of an output."""
    path = Path(path)
    return path.with_name(path.name + LOCK_SUFFIX)


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:  # e.g. a name too long to look up
        return False


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def holder(path: str | Path) -> str | None:
    """Who holds the lock of output ``path`` now, in words; None if no run holds it."""
    lock = lock_file(path)
    if not lock.exists():
        return None
    probe = FileLock(lock, timeout=0)
    try:
        probe.acquire()
    except Timeout:
        return _describe_holder(lock)
    except OSError:
        return None
    probe.release()
    return None


def _describe_holder(lock: Path) -> str:
    try:
        info = json.loads(lock.read_text())
        return (
            f"floedem run (process {info['pid']} on {info['host']}, started {info['started']}: "
            f"{info['command']})"
        )
    except (OSError, ValueError, KeyError, TypeError):
        return "another floedem run"


def _nearest_existing(folder: Path) -> Path:
    """``folder`` if it exists, else its nearest existing parent (where it would be made)."""
    existing = folder if str(folder) else Path(".")
    while not _exists(existing) and existing != existing.parent:
        existing = existing.parent
    return existing


def _name_problem(role: str, path: Path) -> str | None:
    """A file name the folder cannot hold (with the run's suffixes), in words, or None."""
    if os.sep == "/" and "\\" in path.name:
        return (
            f"{role} {path}: the name holds a backslash, which the NetCDF library reads as a "
            "folder separator; use / between folders and no backslash in file names"
        )
    try:
        longest = os.pathconf(_nearest_existing(path.parent), "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        longest = 255
    name = len(os.fsencode(path.name + LONGEST_SUFFIX))
    if name > longest:
        return (
            f"{role} {path}: file name too long ({len(os.fsencode(path.name))} bytes; this "
            f"file system takes {longest - len(LONGEST_SUFFIX)} at most for an output name)"
        )
    return None


def _folder_problem(role: str, path: Path) -> str | None:
    """Why the folder of ``path`` cannot take the file, or None."""
    existing = _nearest_existing(path.parent)
    if not existing.is_dir():
        return f"{role} {path}: {existing} is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"{role} {path}: no permission to write in the folder {existing}"
    return None


class RunFiles:
    """A run's outputs, checked against each other, the inputs and the disk, then locked.

    Args:
        outputs: what each output is (e.g. "output.path") -> its path.
        inputs: what each input is (e.g. "configuration file") -> its path.
        overwrite: existing outputs may be replaced (the user said so).
        existing: outputs allowed to exist anyway (those a resumed run continues).
    """

    def __init__(
        self,
        outputs: Mapping[str, str | Path],
        inputs: Mapping[str, str | Path] | None = None,
        overwrite: bool = False,
        existing: Iterable[str] = (),
    ) -> None:
        self.outputs = {role: Path(p) for role, p in outputs.items()}
        self.inputs = {role: Path(p) for role, p in (inputs or {}).items()}
        self.overwrite = bool(overwrite)
        self.existing = set(existing)
        self._locks: list[FileLock] = []

    def problems(self) -> list[str]:
        """Everything that stops these outputs from being written safely, one line each."""
        out: list[str] = []
        roles = list(self.outputs)
        for k, role in enumerate(roles):
            path = self.outputs[role]
            named = _name_problem(role, path)
            if named:
                out.append(named)
                continue
            for other in roles[:k]:
                if _same(path, self.outputs[other]):
                    out.append(f"{role} {path}: the same file as {other}; give another name")
            for what, source in self.inputs.items():
                if _same(path, source):
                    out.append(
                        f"{role} {path}: this is the {what}, an input of the run; give another "
                        "output name"
                    )
            if path.is_dir():
                out.append(f"{role} {path}: is a folder; give a file name")
            elif path.exists() and not self.overwrite and role not in self.existing:
                out.append(
                    f"{role} {path}: exists already; give another name, or --overwrite "
                    "(output.overwrite = true) to replace it"
                )
            folder = _folder_problem(role, path)
            if folder:
                out.append(folder)
        return out

    def check(self) -> None:
        """OutputError listing every problem, if any."""
        found = self.problems()
        if found:
            raise OutputError("; ".join(found))

    def acquire(self) -> None:
        """Check the outputs, make their folders and lock them; OutputError if a run holds one."""
        self.check()
        self._lock_all(self._record())

    @staticmethod
    def _record() -> str:
        return json.dumps(
            {
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": datetime.now(UTC).isoformat(timespec="seconds"),
                "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
            }
        )

    def _lock_all(self, record: str) -> None:
        try:
            for role, path in self.outputs.items():
                self._lock(role, path, record)
        except BaseException:
            self.release()
            raise

    def _lock(self, role: str, path: Path, record: str) -> None:
        lock = lock_file(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            file_lock = FileLock(lock, timeout=0)
            file_lock.acquire()
        except Timeout:
            raise OutputError(
                f"{role} {path}: in use by another {_describe_holder(lock)}; wait for it to end "
                "or give another output name"
            ) from None
        except OSError as exc:
            cause = "file name too long" if exc.errno == errno.ENAMETOOLONG else exc.strerror or exc
            raise OutputError(f"{role} {path}: cannot be written: {cause}") from None
        self._locks.append(file_lock)
        lock.write_text(record)

    def release(self) -> None:
        """Release the locks (and remove the lock files)."""
        while self._locks:
            file_lock = self._locks.pop()
            with contextlib.suppress(OSError):
                Path(file_lock.lock_file).unlink()
            file_lock.release()

    # As a writer of a Simulation (attached last, on a schedule that is never due): the locks
    # are held from before the writers open their files until after they have closed them.
    def open(self, simulation: object) -> None:
        """Lock again if a finished run is run further."""
        if not self._locks:
            self._lock_all(self._record())

    def write(self, simulation: object) -> None:
        """Nothing to write."""

    def close(self, simulation: object) -> None:
        """Release the locks: the run's files are closed."""
        self.release()

    def __enter__(self) -> RunFiles:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
