"""Exceptions and warnings raised by floedem."""


class FloedemError(Exception):
    """Base class of floedem's errors."""


class InputError(FloedemError, ValueError):
    """Bad user input: the message names the field, the value and what is allowed."""


class StabilityError(FloedemError):
    """The requested time step would make the explicit scheme unstable."""


class SimulationError(FloedemError):
    """The run went wrong (for instance a NaN appeared in the state)."""


class FloedemWarning(UserWarning):
    """Warnings issued by floedem (e.g. a coarse user time step)."""
