"""Values no sea has, and text that could change what a command reads or prints, are refused
or shown as given."""

from __future__ import annotations

import subprocess
import sys

import pytest

from floedem.config import ConfigError, parse_override

from .conftest import invoke, tiny


@pytest.mark.parametrize(
    "override, words",
    [
        ("refreezing.new_thickness=1e6", ["refreezing.new_thickness = 1000000.0", "less than"]),
        ("refreezing.new_thickness=1.5", ["refreezing.new_thickness", "less than or equal to 1"]),
        ("refreezing.water_salinity=1e5", ["refreezing.water_salinity", "less than or equal"]),
        ("bonds.tensile_strength_ratio=1e300", ["bonds.tensile_strength_ratio", "less than"]),
        ("bonds.shear_strength_ratio=50", ["bonds.shear_strength_ratio", "less than"]),
        ("bonds.salinity=100", ["bonds.salinity = 100", "less than or equal to 45"]),
    ],
)
def test_absurd_values_are_refused(tmp_path, override: str, words: list[str]) -> None:
    result = invoke("run", tiny(tmp_path), "--set", override)
    assert result.exit_code == 2, result.output
    for word in words:
        assert word in result.output, result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "tiny.nc").exists()


@pytest.mark.parametrize(
    "override",
    ["refreezing.new_thickness=0.5", "refreezing.water_salinity=40", "bonds.salinity=12"],
)
def test_values_of_real_seas_are_accepted(override: str) -> None:
    from floedem.config import load_config

    config = load_config({"run": {"scenario": "jam"}}, [override])
    (section, key), value = override.split("=")[0].split("."), float(override.split("=")[1])
    assert config.as_dict()[section][key] == value


@pytest.mark.parametrize("text", ["time.days=2\ncontact.restitution=0.9", "time.days=2\r"])
def test_a_line_break_in_set_is_refused(text: str) -> None:
    with pytest.raises(ConfigError, match="line break"):
        parse_override(text)


def test_a_line_break_in_set_is_refused_by_the_command(tmp_path) -> None:
    result = invoke(
        "run", tiny(tmp_path), "--set", "time.days=0.01\ncontact.restitution=0.9", "--days", "0.01"
    )
    assert result.exit_code == 2
    assert "line break" in result.output
    assert not (tmp_path / "tiny.nc").exists()


def test_user_text_is_printed_as_given(tmp_path) -> None:
    """Emoji codes (``:b:``) and markup (``[red]``) in a name are printed as typed, by the real
    command in a terminal-less process."""
    name = str(tmp_path / "ice:b:[red]x.toml")
    result = subprocess.run(
        [sys.executable, "-m", "floedem.cli", "run", name],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 2, result.stderr
    assert "ice:b:[red]x.toml" in result.stderr, result.stderr
    assert "\N{NEGATIVE SQUARED LATIN CAPITAL LETTER B}" not in result.stderr
