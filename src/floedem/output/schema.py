"""Names, units and attributes of everything floedem writes: one source for the writers,
the gridding, the plots and the command line. Units are UDUNITS strings (CF conventions).

A new output field is added here first; the writer that fills it and the readers that
expect it then import the name from this module.
"""

from __future__ import annotations

PARTICLE_VARIABLES: dict[str, tuple[str, str, str | None]] = {
    # name: (long name, units, CF standard name or None)
    "x": ("particle centre, x coordinate", "m", "projection_x_coordinate"),
    "y": ("particle centre, y coordinate", "m", "projection_y_coordinate"),
    "u": ("ice velocity, x component", "m s-1", "sea_ice_x_velocity"),
    "v": ("ice velocity, y component", "m s-1", "sea_ice_y_velocity"),
    "diameter": ("particle diameter", "m", None),
    "concentration": ("ice concentration of the particle", "1", "sea_ice_area_fraction"),
    "thickness": ("mean floe thickness of the particle", "m", "sea_ice_thickness"),
    "mass": ("particle mass", "kg", None),
}


LONLAT_VARIABLES = {
    "lon": ("particle centre, longitude", "degrees_east", "longitude"),
    "lat": ("particle centre, latitude", "degrees_north", "latitude"),
}
"""Variables written only when the model has a map projection."""

GRID_MAPPING = "crs"
"""Name of the CF grid-mapping variable."""

RUN_VARIABLES: dict[str, tuple[str, str]] = {
    # name: (long name, units); (time,) variables of the particle file
    "step": ("steps taken", "1"),
    "time_step": ("time step of the batch that ended at this time", "s"),
    "mass_left": ("mass that has left through open boundaries", "kg"),
    "kinetic_energy": ("kinetic energy of the ice", "J"),
}

PARTICLE_NAMES = tuple(PARTICLE_VARIABLES)
"""The (time, particle) variables every floedem particle file has."""

GRID_VARIABLES: dict[str, dict[str, str]] = {
    "concentration": {
        "long_name": "ice concentration (kernel mean of the particle concentrations)",
        "units": "1",
        "comment": (
            "sum W N A / sum W A over particles within the kernel radius, A = pi D^2/4, "
            "Wendland C2 kernel W; the particle concentration as Li et al. (2014) contour it; "
            "0 where no particle is within reach"
        ),
    },
    "area_fraction": {
        "long_name": "sea ice area fraction",
        "standard_name": "sea_ice_area_fraction",
        "units": "1",
        "comment": (
            "ice area N pi D^2/4 of the particles spread over the cells by area of overlap, "
            "divided by the cell area"
        ),
    },
    "thickness": {
        "long_name": "sea ice thickness (mean over the ice-covered area)",
        "standard_name": "sea_ice_thickness",
        "units": "m",
        "comment": (
            "sum W h N A / sum W N A over particles within the kernel radius, Wendland C2 "
            "kernel W; NaN where no particle is within reach"
        ),
    },
    "ice_volume_per_area": {
        "long_name": "sea ice volume per unit area",
        "units": "m",
        "comment": (
            "ice volume h N pi D^2/4 of the particles spread over the cells by area of overlap, "
            "divided by the cell area; conserves the ice volume"
        ),
    },
    "u": {
        "long_name": "ice velocity, x component (mass-weighted kernel mean)",
        "standard_name": "sea_ice_x_velocity",
        "units": "m s-1",
    },
    "v": {
        "long_name": "ice velocity, y component (mass-weighted kernel mean)",
        "standard_name": "sea_ice_y_velocity",
        "units": "m s-1",
    },
}
"""Gridded fields (``floedem.analysis.gridding``, ``GriddedWriter``): CF attributes."""

GRID_FIELDS = (*sorted(GRID_VARIABLES), "speed")
"""Fields a gridded figure can draw: the gridded variables and the speed from (u, v)."""
