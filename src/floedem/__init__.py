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
    "Atmosphere": "floedem.forcing.atmosphere",
    "Thermodynamics": "floedem.thermodynamics",
    "FreezeUp": "floedem.thermodynamics",
    "Refreezing": "floedem.refreezing",
    "RefreezingSettings": "floedem.refreezing",
    "BondParameters": "floedem.parameters",
    "ThermodynamicsParameters": "floedem.parameters",
    "SeaSurfaceHeightTilt": "floedem.forcing.gridded",
    "Model": "floedem.model",
    "ContactParameters": "floedem.parameters",
    "DragParameters": "floedem.parameters",
    "IceParameters": "floedem.parameters",
    "ModelParameters": "floedem.parameters",
    "PlasticityParameters": "floedem.parameters",
    "ParticleState": "floedem.state",
    "Simulation": "floedem.simulation",
    "TimeInterval": "floedem.simulation",
    "IterationInterval": "floedem.simulation",
    "RunState": "floedem.simulation",
    "NetCDFWriter": "floedem.output.netcdf",
    "GriddedWriter": "floedem.output.gridded",
    "CheckpointWriter": "floedem.output.checkpoint",
    "ProgressBar": "floedem.progress",
    "MapProjection": "floedem.setup.projection",
    "lattice_positions": "floedem.setup.initial_ice",
    "ice_in_polygon": "floedem.setup.initial_ice",
    "load_config": "floedem.config",
    "build_simulation": "floedem.runner",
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
    "Atmosphere",
    "BondParameters",
    "CheckpointWriter",
    "ContactParameters",
    "DragParameters",
    "FloedemError",
    "FloedemWarning",
    "FreezeUp",
    "FunctionField",
    "GriddedField",
    "GriddedWriter",
    "IceParameters",
    "InputError",
    "IterationInterval",
    "MapProjection",
    "Model",
    "ModelParameters",
    "NetCDFWriter",
    "OpenBoundary",
    "ParticleState",
    "PlasticityParameters",
    "ProgressBar",
    "Refreezing",
    "RefreezingSettings",
    "RunState",
    "SeaSurfaceHeightTilt",
    "Simulation",
    "SimulationError",
    "StabilityError",
    "SurfaceTilt",
    "Thermodynamics",
    "ThermodynamicsParameters",
    "TimeInterval",
    "UniformField",
    "VortexField",
    "Walls",
    "__version__",
    "build_simulation",
    "ice_in_polygon",
    "lattice_positions",
    "load_config",
]
