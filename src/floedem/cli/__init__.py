"""The floedem command line (``floedem``, or ``python -m floedem.cli``)."""


def __getattr__(name: str):
    if name == "main":  # the click group, loaded on first use (see floedem.cli.entry)
        from floedem.cli.commands import main

        return main
    raise AttributeError(f"module 'floedem.cli' has no attribute {name!r}")


__all__ = ["main"]
