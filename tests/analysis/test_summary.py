"""``floedem info``'s account of the particles: merged ones are not counted as gone out of
the model (issue 26, item 9)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr

from ..cli.conftest import invoke, tiny

MERGING = "[plasticity]\nmerge_ratio = 0.99\n"
"""A yielding particle 1% smaller than its partner is crushed into it: merges within hours."""


@pytest.fixture(scope="module")
def merged_run(tmp_path_factory) -> str:
    """A small jam in which ice is crushed into neighbours and none leaves the model."""
    folder = tmp_path_factory.mktemp("merge")
    cfg = tiny(folder, "merge", days=0.1, sections=MERGING)
    result = invoke("run", cfg, "--quiet")
    assert result.exit_code == 0, result.output
    return str(folder / "merge.nc")


def _gone_and_mass(path: str) -> tuple[int, np.ndarray, np.ndarray]:
    with xr.open_dataset(path) as ds:
        inside = np.isfinite(ds.x.values)
        gone = int((inside.any(axis=0) & ~inside[-1]).sum())
        return gone, np.nansum(ds.mass.values, axis=1), ds.mass_left.values


def test_info_counts_merged_particles_as_merged_not_left(merged_run) -> None:
    gone, mass, mass_left = _gone_and_mass(merged_run)
    assert gone > 0  # the run merges
    assert np.all(mass_left == 0.0)  # and nothing went through the open boundary:
    np.testing.assert_allclose(mass, mass[0], rtol=1e-12)  # the mass stayed in the model
    r = invoke("info", merged_run)
    assert r.exit_code == 0, r.output
    particles = re.search(r"^particles: +(.*)$", r.output, re.MULTILINE)[1]
    assert "have left" not in particles
    assert f"{gone:,} merged into neighbours" in particles
    mass_line = re.search(r"^total mass: +(.*)$", r.output, re.MULTILINE)[1]
    assert "left" not in mass_line


def test_a_file_without_the_counts_is_told_apart_by_its_mass(merged_run) -> None:
    """Files written before the counts existed: with no mass gone through open boundaries,
    every particle gone was merged; with some, the split is not claimed."""
    from floedem.analysis.summary import particle_fates, summary

    gone, _, _ = _gone_and_mass(merged_run)
    names = ["particles_left", "particles_merged", "particles_removed"]
    with xr.open_dataset(merged_run) as ds:
        old = ds.drop_vars(names).load()
    fates = particle_fates(old)
    assert fates["merged"] == gone and fates["left"] == 0
    text = dict(summary(old))["particles"]
    assert f"{gone:,} merged into neighbours" in text and "have left" not in text
    some_left = old.assign(mass_left=old.mass_left + 1.0)
    text = dict(summary(some_left))["particles"]
    assert "not told apart" in text and "which took their mass" not in text
