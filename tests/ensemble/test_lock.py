"""One command at a time on an ensemble's folder, whatever path leads to it: the lock is the
resolved folder's, so ``link -> real`` cannot get round it (real processes)."""

from __future__ import annotations

import subprocess
import sys
import time

from floedem.ensemble.definition import MANIFEST, MEMBER_CONFIG
from floedem.ensemble.driver import lock_path

from .conftest import dask_cluster, tiny

START_SECONDS = 300
"""The longest a command may take to start (an upper bound: seconds)."""


def test_a_symlinked_folder_shares_the_lock(tmp_path) -> None:
    """The first command holds the lock while its members wait for workers (a scheduler with
    none: it holds it as long as the test needs); the second, through the link, stops at once
    and touches nothing."""
    cfg = tiny(tmp_path)
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    assert lock_path(link) == lock_path(real)
    with dask_cluster(0) as (address, _):
        args = [sys.executable, "-m", "floedem.cli", "ensemble", cfg, "--vary",
                "contact.restitution=0.3,0.7", "--scheduler", address, "--quiet"]  # fmt: skip
        first = subprocess.Popen(
            [*args, "--out", str(real)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            cwd=tmp_path,
        )
        try:
            deadline = time.time() + START_SECONDS
            configs = [real / f"member-00{k}" / MEMBER_CONFIG for k in range(2)]
            # the member configurations are written while the lock is held
            while not all(p.exists() for p in configs) and time.time() < deadline:
                assert first.poll() is None, first.communicate()[0].decode()
                time.sleep(0.05)
            assert all(p.exists() for p in configs)
            manifest = (real / MANIFEST).read_bytes()
            second = subprocess.run(
                [*args, "--out", str(link)],
                capture_output=True,
                cwd=tmp_path,
                timeout=START_SECONDS,
            )
            text = (second.stdout + second.stderr).decode()
            assert second.returncode == 2, text
            flat = " ".join(text.split())
            assert "another ensemble command is running on this folder" in flat, text
            assert str(real.resolve()) in flat and "Traceback" not in text
            assert first.poll() is None  # the first command still runs, and holds the lock
            assert (real / MANIFEST).read_bytes() == manifest
        finally:
            first.kill()
            first.wait()
