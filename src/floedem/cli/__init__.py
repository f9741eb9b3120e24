"""The floedem command line."""

from floedem.cli.main import main

__all__ = ["main"]
