"""What the command-line tests share: a tiny jam configuration and a way to run the CLI."""

from __future__ import annotations

from click.testing import CliRunner

from floedem.cli import main

TINY = """
[run]
scenario = "jam"
[time]
days = {days}
[domain]
width = 3000.0
loose_length = 12000.0
[forcing]
current_speed = 0.3
{sections}[output]
path = "{out}"
interval_hours = 0.5
checkpoint_interval_hours = 1.0
grid_spacing = 1000.0
"""


def tiny(tmp_path, name: str = "tiny", days: float = 0.1, sections: str = "") -> str:
    """A tiny jam run's TOML file (``sections``: more TOML before [output]); its path."""
    path = tmp_path / f"{name}.toml"
    path.write_text(TINY.format(days=days, out=tmp_path / f"{name}.nc", sections=sections))
    return str(path)


def invoke(*args: str):
    """Run ``floedem ARGS`` in-process."""
    return CliRunner().invoke(main, list(args))
