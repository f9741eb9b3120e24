"""floedem: discrete-element simulation of sea-ice dynamics (Li et al., 2014)."""

# The public names load their modules on first use, so that ``import floedem`` (and the
# command line's start, which installs its signal handlers first) stays light.
_EXPORTS = {
    "OpenBoundary": "floedem.boundaries",
    "Walls": "floedem.boundaries",
    "FloedemError": "floedem.errors",
    "FloedemWarning": "floedem.errors",
    "InputError": "floedem.errors",
    "SimulationError": "floedem.errors",
    "StabilityError": "floedem.errors",
    "FunctionField": "floedem.forcing.fields",
    "SurfaceTilt": "floedem.forcing.fields",
    "UniformField": "floedem.forcing.fields",
    "VortexField": "floedem.forcing.fields",
    "GriddedField": "floedem.forcing.gridded",
    "SeaSurfaceHeightTilt": "floedem.forcing.gridded",
    "Model": "floedem.model",
    "ContactParameters": "floedem.parameters",
    "DragParameters": "floedem.parameters",
    "IceParameters": "floedem.parameters",
    "ModelParameters": "floedem.parameters",
    "PlasticityParameters": "floedem.parameters",
    "ParticleState": "floedem.state",
}


def __getattr__(name: str):
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("floedem")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            value = "0+unknown"
        globals()[name] = value
        return value
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'floedem' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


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
