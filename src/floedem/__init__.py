"""floedem: discrete-element simulation of sea-ice dynamics (Li et al., 2014)."""

from importlib.metadata import PackageNotFoundError, version

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import FloedemError, FloedemWarning, InputError, SimulationError, StabilityError
from floedem.forcing.fields import FunctionField, SurfaceTilt, UniformField, VortexField
from floedem.forcing.gridded import GriddedField, SeaSurfaceHeightTilt
from floedem.model import Model
from floedem.parameters import (
    ContactParameters,
    DragParameters,
    IceParameters,
    ModelParameters,
    PlasticityParameters,
)
from floedem.state import ParticleState

try:
    __version__ = version("floedem")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "ContactParameters",
    "DragParameters",
    "FloedemError",
    "FloedemWarning",
    "FunctionField",
    "GriddedField",
    "IceParameters",
    "InputError",
    "Model",
    "ModelParameters",
    "OpenBoundary",
    "ParticleState",
    "PlasticityParameters",
    "SeaSurfaceHeightTilt",
    "SimulationError",
    "StabilityError",
    "SurfaceTilt",
    "UniformField",
    "VortexField",
    "Walls",
    "__version__",
]
