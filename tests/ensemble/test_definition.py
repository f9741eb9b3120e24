"""Ensemble members: --vary lists and ranges, the product, Latin hypercubes, random members,
validation of all members at once, and the manifest that guards an ensemble's folder."""

from __future__ import annotations

import json

import numpy as np
import pytest

from floedem.config import ConfigError
from floedem.ensemble.definition import (
    MANIFEST,
    check_manifest,
    define,
    from_configs,
    parse_variation,
)

from .conftest import invoke, tiny


def test_lists_and_ranges() -> None:
    v = parse_variation("drag.air_drag_coefficient=0.001:0.003:5")
    assert v.key == "drag.air_drag_coefficient"
    assert v.values == (0.001, 0.0015, 0.002, 0.0025, 0.003)  # both ends, evenly spaced
    assert parse_variation("domain.seed=0:30:4").values == (0, 10, 20, 30)  # whole numbers
    assert parse_variation("contact.restitution=0.2, 0.5").values == (0.2, 0.5)
    mixed = parse_variation('plasticity.contact_length="cell",facet')
    assert mixed.values == ("cell", "facet")
    tilt = parse_variation("forcing.tilt_gradient=[1e-6, 0.0],[0.0, 1e-6]")
    assert tilt.values == ([1e-6, 0.0], [0.0, 1e-6])  # commas inside brackets are kept
    assert parse_variation("drag.air_drag_coefficient=0.001:0.003").bounds == (0.001, 0.003)


@pytest.mark.parametrize(
    "text, words",
    [
        ("drag.air_drag_coefficient", "KEY=VALUES"),
        ("restitution=0.5", "section.key"),
        ("contact.restitution=", "no values"),
        ("contact.restitution=0.1:0.9:2.5", "whole number"),
        ("contact.restitution=0.1:0.9:1", "count of 1"),
        ("contact.restitution=0.1,,0.2", "empty value"),
    ],
)
def test_bad_vary_syntax(text: str, words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        parse_variation(text)


def test_product_of_values_and_random_members(tmp_path) -> None:
    e = define(
        tiny(tmp_path),
        tmp_path / "e",
        vary=["drag.water_drag_coefficient=0.003,0.006", "contact.restitution=0.2:0.6:3"],
        members=2,
        seed=7,
        settings=["domain.jitter=20"],
    )
    assert len(e.members) == 2 * 3 * 2
    assert e.parameters == ("drag.water_drag_coefficient", "contact.restitution", "domain.seed")
    points = {
        (m.values["drag.water_drag_coefficient"], m.values["contact.restitution"])
        for m in e.members
    }
    assert points == {(a, b) for a in (0.003, 0.006) for b in (0.2, 0.4, 0.6)}
    seeds = {m.values["domain.seed"] for m in e.members}
    assert len(seeds) == 2  # the same two seeds at every point
    for m in e.members:  # each member's configuration holds its values and its own folder
        assert (
            m.config.parameters.drag.water_drag_coefficient
            == m.values["drag.water_drag_coefficient"]
        )
        assert m.config.parameters.contact.restitution == m.values["contact.restitution"]
        assert m.config.domain.seed == m.values["domain.seed"]
        assert m.config.domain.jitter == 20.0
        assert m.folder == (tmp_path / "e" / m.name).resolve()
    assert [m.name for m in e.members][:2] == ["member-000", "member-001"]


def test_latin_hypercube(tmp_path) -> None:
    n = 8
    e = define(
        tiny(tmp_path),
        tmp_path / "e",
        vary=["drag.water_drag_coefficient=0.002:0.006", "contact.restitution=0.1:0.9"],
        sample=f"lhs:{n}",
        seed=3,
    )
    assert len(e.members) == n
    for key, (low, high) in (
        ("drag.water_drag_coefficient", (0.002, 0.006)),
        ("contact.restitution", (0.1, 0.9)),
    ):
        values = np.array([m.values[key] for m in e.members])
        assert np.all((values >= low) & (values <= high))
        strata = np.floor((values - low) / (high - low) * n).astype(int)
        assert sorted(strata) == list(range(n))  # one point in each of the n strata
    again = define(
        tiny(tmp_path),
        tmp_path / "e",
        vary=["drag.water_drag_coefficient=0.002:0.006", "contact.restitution=0.1:0.9"],
        sample=f"lhs:{n}",
        seed=3,
    )
    assert [m.values for m in again.members] == [m.values for m in e.members]  # seeded
    with pytest.raises(ConfigError, match="with --sample lhs:N every --vary is a range"):
        define(tiny(tmp_path), tmp_path / "e", vary=["contact.restitution=0.1,0.9"], sample="lhs:4")
    with pytest.raises(ConfigError, match="expected lhs:N"):
        define(
            tiny(tmp_path), tmp_path / "e", vary=["contact.restitution=0.1:0.9"], sample="sobol:4"
        )


def test_every_bad_member_is_named_at_once(tmp_path) -> None:
    with pytest.raises(ConfigError) as info:
        define(
            tiny(tmp_path),
            tmp_path / "e",
            vary=["contact.restitution=0.5,1.5", "drag.water_drag_coefficient=-1,0.004"],
        )
    lines = info.value.problems
    # member-000 (0.5, -1), member-002 (1.5, -1) and member-003 (1.5, 0.004) are bad; 001 is fine
    assert any(
        line.startswith("member-000") and "drag.water_drag_coefficient = -1" in line
        for line in lines
    )
    assert any(
        line.startswith("member-002") and "contact.restitution = 1.5" in line for line in lines
    )
    assert any(
        line.startswith("member-003") and "less than or equal to 1" in line for line in lines
    )
    assert not any(line.startswith("member-001") for line in lines)
    with pytest.raises(ConfigError, match=r"every member: time\.days"):
        define(
            tiny(tmp_path),
            tmp_path / "e",
            vary=["contact.restitution=0.2,0.5"],
            settings=["time.days=-1"],
        )


def test_unknown_key_names_close_matches(tmp_path) -> None:
    r = invoke(
        "ensemble",
        tiny(tmp_path),
        "--vary",
        "drag.air_drag_coeficient=0.001,0.002",
        "--out",
        str(tmp_path / "e"),
    )
    assert r.exit_code == 2
    assert (
        "drag.air_drag_coeficient" in r.output
        and "did you mean drag.air_drag_coefficient" in r.output
    )
    r = invoke("ensemble", tiny(tmp_path), "--vary", "drags.x=1,2", "--out", str(tmp_path / "e"))
    assert r.exit_code == 2 and "unknown section 'drags'" in r.output
    assert not (tmp_path / "e").exists()  # nothing was written


def test_random_members_need_jitter(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"domain\.jitter > 0"):
        define(tiny(tmp_path), tmp_path / "e", members=3)
    with pytest.raises(ConfigError, match="do not --vary it too"):
        define(
            tiny(tmp_path),
            tmp_path / "e",
            vary=["domain.seed=1,2"],
            members=3,
            settings=["domain.jitter=20"],
        )


def test_manifest_guards_the_folder(tmp_path) -> None:
    folder = tmp_path / "e"
    first = define(tiny(tmp_path), folder, vary=["contact.restitution=0.2,0.5"])
    manifest = check_manifest(first)
    assert json.loads((folder / MANIFEST).read_text())["ensemble_id"] == manifest["ensemble_id"]
    same = define(tiny(tmp_path), folder, vary=["contact.restitution=0.2,0.5"])
    assert check_manifest(same)["ensemble_id"] == manifest["ensemble_id"]  # a rerun
    other = define(tiny(tmp_path), folder, vary=["contact.restitution=0.2,0.6"])
    with pytest.raises(ConfigError) as info:
        check_manifest(other)
    text = "\n".join(info.value.problems)
    assert "holds another ensemble" in text and "0.5} -> {'contact.restitution': 0.6}" in text
    changed_base = define(
        tiny(tmp_path), folder, vary=["contact.restitution=0.2,0.5"], settings=["time.days=0.2"]
    )
    with pytest.raises(ConfigError, match=r"time.days: 0.1 -> 0.2"):
        check_manifest(changed_base)
    stranger = tmp_path / "mine"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("my notes")
    with pytest.raises(ConfigError, match="holds other files"):
        check_manifest(define(tiny(tmp_path), stranger, vary=["contact.restitution=0.2,0.5"]))
    assert (stranger / "notes.txt").read_text() == "my notes"


def test_from_configs_finds_the_varied_keys(tmp_path) -> None:
    from floedem.config import load_config

    configs = [load_config(tiny(tmp_path), [f"contact.restitution={e}"]) for e in (0.2, 0.4)]
    e = from_configs(configs, tmp_path / "e")
    assert e.parameters == ("contact.restitution",)
    assert [m.values for m in e.members] == [
        {"contact.restitution": 0.2},
        {"contact.restitution": 0.4},
    ]


def test_an_edited_member_configuration_is_refused(tmp_path) -> None:
    from floedem.ensemble.definition import MEMBER_CONFIG, write_member_configs

    e = define(tiny(tmp_path), tmp_path / "e", vary=["contact.restitution=0.2,0.5"])
    check_manifest(e)
    write_member_configs(e)
    path = tmp_path / "e" / "member-001" / MEMBER_CONFIG
    edited = path.read_text().replace("restitution = 0.5", "restitution = 0.9")
    path.write_text(edited)
    with pytest.raises(ConfigError, match=r"member-001/config\.toml: differs"):
        write_member_configs(e)
    assert path.read_text() == edited  # left as the user wrote it


JAM_DIAMETER = 1000.0
"""The jam scenario's particle diameter (m), as tiny() leaves it."""


def test_members_are_refused_for_initial_overlaps_before_anything_runs(tmp_path) -> None:
    """The start-up overlap check of floedem run is part of the validation: a jitter past the
    bound is refused for every member it breaks, each named with its seed, and nothing is
    written; with clear_overlaps the members are valid and the definition records it."""
    from floedem.safety import PAIR_OVERLAP_TOLERANCE

    jitter = 2 * PAIR_OVERLAP_TOLERANCE * JAM_DIAMETER / 4  # twice the bound of domain.jitter
    folder = tmp_path / "e"
    settings = [f"domain.jitter={jitter}"]
    with pytest.raises(ConfigError) as info:
        define(tiny(tmp_path), folder, members=3, seed=1, settings=settings)
    lines = info.value.problems
    assert lines and all("initial overlap" in line for line in lines)
    assert all("--clear-overlaps" in line for line in lines)
    named = {line.split(" ")[0] for line in lines}
    assert named <= {"member-000", "member-001", "member-002"} and named
    assert all("domain.seed=" in line for line in lines)
    assert not folder.exists()
    cleared = define(
        tiny(tmp_path), folder, members=3, seed=1, settings=settings, clear_overlaps=True
    )
    assert cleared.clear_overlaps and cleared.definition["how"]["clear_overlaps"] is True
    # the CLI says the same, with exit status 2 and no traceback
    r = invoke("ensemble", tiny(tmp_path), "--members", "3", "--seed", "1", "--set",
               f"domain.jitter={jitter}", "--out", str(folder))  # fmt: skip
    assert r.exit_code == 2, r.output
    assert "initial overlap" in r.output and "Traceback" not in r.output
    assert not folder.exists()


def test_clear_overlaps_is_part_of_the_definition(tmp_path) -> None:
    folder = tmp_path / "e"
    settings = ["domain.jitter=20"]
    with_clearing = define(
        tiny(tmp_path), folder, members=2, settings=settings, clear_overlaps=True
    )
    check_manifest(with_clearing)
    without = define(tiny(tmp_path), folder, members=2, settings=settings)
    assert without.definition != with_clearing.definition
    with pytest.raises(ConfigError, match=r"--clear-overlaps: True -> False"):
        check_manifest(without)
    # an ensemble without clearing keeps the definition it had before the option existed
    assert "clear_overlaps" not in without.definition["how"]


def test_jitter_help_states_the_start_up_bound(tmp_path) -> None:
    """domain.jitter's description gives the bound of safety's pair check, and the bound is
    right: just below it every seed passes the start-up check, at twice it some are refused."""
    from floedem.config import load_config
    from floedem.errors import InputError
    from floedem.safety import PAIR_OVERLAP_TOLERANCE, check_initial_overlaps
    from floedem.scenarios.common import IceCover

    text = IceCover.model_fields["jitter"].description
    assert f"D/{4 / PAIR_OVERLAP_TOLERANCE:g}" in text
    assert f"{PAIR_OVERLAP_TOLERANCE * 1000 / 4:g} m for D = 1000 m" in text
    assert "--clear-overlaps" in text and "PAIR_OVERLAP_TOLERANCE" in text
    bound = PAIR_OVERLAP_TOLERANCE * JAM_DIAMETER / 4
    refused = 0
    for seed in range(6):
        for jitter, must_pass in ((0.99 * bound, True), (2 * bound, False)):
            config = load_config(tiny(tmp_path), [f"domain.jitter={jitter}", f"domain.seed={seed}"])
            try:
                check_initial_overlaps(config.build().model)
            except InputError:
                assert not must_pass, (seed, jitter)
                refused += 1
    assert refused > 0
