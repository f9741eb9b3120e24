"""Subcommands of the ``floedem`` command line, registered on the main group in ``cli.py``."""
