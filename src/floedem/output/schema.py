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
    "concentration": (
        "floe concentration within the particle (floe coverage: fraction N of its disk "
        "covered by floes; not the sea-ice area fraction of a grid cell)",
        "1",
        None,
    ),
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
    "particles_left": ("particles that have left through open boundaries since the start", "1"),
    "particles_merged": (
        "particles crushed and merged into a neighbour since the start (Sec. 2.3; the "
        "neighbour took their mass)",
        "1",
    ),
    "particles_removed": (
        "particles removed as melted by the thermodynamics since the start (below the "
        "removal thickness)",
        "1",
    ),
}

THERMO_GRID_FIELDS = (
    "sisnthick", "sitemptop", "sidmassgrowthbot", "sidmassmeltbot", "sidmassmelttop",
    "sidmassgrowthwat",
)  # fmt: skip
"""Gridded fields written when the thermodynamics runs."""

THERMO_PARTICLE_VARIABLES: dict[str, tuple[str, str, str | None]] = {
    "snow_depth": ("snow depth on the floes", "m", "surface_snow_thickness"),
    "surface_temperature": (
        "floe top surface temperature (snow or ice)",
        "K",
        "sea_ice_surface_temperature",
    ),
    "basal_growth_rate": (
        "basal growth of the floes in the last thermodynamic step (< 0: melt)",
        "m s-1",
        None,
    ),
    "top_melt_rate": ("top melt of the floes in the last thermodynamic step", "m s-1", None),
}
"""(time, particle) variables written when the thermodynamics runs."""

THERMO_RUN_VARIABLES: dict[str, tuple[str, str]] = {
    # (time,) budget series since the start of the run
    "ice_grown": ("ice grown by the thermodynamics since the start", "kg"),
    "ice_melted": ("ice melted by the thermodynamics since the start", "kg"),
    "ice_removed": ("ice of particles removed as melted, below the removal thickness", "kg"),
    "ice_pending": ("ice frozen in open water between particles, not yet a particle", "kg"),
    "snow_fallen": ("snow fallen on the floes since the start (water equivalent)", "kg"),
    "snow_melted": ("snow melted since the start", "kg"),
    "heat_into_ice": ("heat into the ice and its open water from air and ocean", "J"),
    "heat_to_ocean": ("heat passed to the ocean where a particle's ice had all melted", "J"),
    "mass_budget_error": ("mass(t) + left + pending + melted + removed - mass(0) - grown", "kg"),
    "heat_budget_error": ("L (grown - melted - snow melted) + heat in - heat to ocean", "J"),
}
"""(time,) variables written when the thermodynamics runs: its budget."""

BOND_PARTICLE_VARIABLES: dict[str, tuple[str, str, str | None]] = {
    "bond_count": ("intact bonds of refrozen ice the particle has (to particles and coasts)",
                   "1", None),
    "bond_stress": ("largest edge stress F_n/A + |M| w/2I of the particle's bonds, tension "
                    "positive", "Pa", None),
    "bond_damage": ("fraction of the particle's bonds broken since the start (NaN: none ever)",
                    "1", None),
}  # fmt: skip
"""(time, particle) variables written when bonds form (``[refreezing]``)."""

FLOE_ID_VARIABLE = {
    "floe_id": ("floe (cluster of bonded particles) the particle belongs to, numbered from 0 "
                "in order of each floe's lowest particle; -1: not in the model", "1", None),
}  # fmt: skip
"""Written with ``refreezing.floe_ids = true``."""

BOND_RUN_VARIABLES: dict[str, tuple[str, str]] = {
    "bonds_intact": ("intact bonds", "1"),
    "bonds_formed": ("bonds formed since the start", "1"),
    "bonds_broken": ("bonds broken since the start", "1"),
    "bonds_broken_tension": ("bonds broken in tension and bending since the start", "1"),
    "bonds_broken_shear": ("bonds broken in shear since the start", "1"),
    "bonds_broken_ridging": ("bonds broken by ridging of a particle since the start", "1"),
    "bonds_broken_gone": ("bonds lost with a particle that left the model", "1"),
    "floe_count": ("floes: clusters of bonded particles, single particles included", "1"),
    "landfast_floe_count": ("floes bonded to a coast", "1"),
    "largest_floe_area": ("ice area of the largest floe", "m2"),
    "fsd_exponent": ("exponent alpha of a power law n(d) ~ d^-alpha fitted to the floes' "
                     "equivalent diameters above fsd_diameter_min (maximum likelihood)", "1"),
    "fsd_exponent_error": ("standard error of fsd_exponent", "1"),
    "fsd_diameter_min": ("smallest floe diameter of the power-law fit (Kolmogorov-Smirnov)", "m"),
    "fsd_floes_fitted": ("floes in the power-law fit", "1"),
}  # fmt: skip
"""(time,) variables written when bonds form: counts and the floe size distribution."""

PARTICLE_NAMES = tuple(PARTICLE_VARIABLES)
"""The (time, particle) variables every floedem particle file has."""

_KERNEL = "Wendland C2 kernel W over particles within the kernel radius"

GRID_VARIABLES: dict[str, dict[str, str]] = {
    "siconc": {
        "long_name": "sea-ice area fraction",
        "standard_name": "sea_ice_area_fraction",
        "units": "1",
        "cell_methods": "area: mean",
        "comment": (
            "SIMIP siconc, CICE aice (as a fraction, not %): ice area N pi D^2/4 of the "
            "particles spread over the cells by area of overlap, divided by the cell area"
        ),
    },
    "bond_damage": {
        "long_name": "fraction of bonds broken since the start",
        "units": "1",
        "comment": "bonds of refrozen ice lost over lost plus intact, of the particles whose "
        "centre lies in the cell (a pair counts at both ends); NaN where none ever had a bond "
        "(runs with [refreezing])",
    },
    "sisnthick": {
        "long_name": "snow thickness (mean over the ice-covered part of the cell)",
        "standard_name": "surface_snow_thickness",
        "units": "m",
        "cell_methods": "area: mean where sea_ice",
        "comment": "SIMIP sisnthick: the particles' snow volume h_s N pi D^2/4 spread over the "
        "cells by area of overlap, over their ice area; NaN where there is no ice "
        "(thermodynamic runs)",
    },
    "sitemptop": {
        "long_name": "surface temperature of sea ice (mean over the ice-covered part)",
        "standard_name": "sea_ice_surface_temperature",
        "units": "K",
        "cell_methods": "area: mean where sea_ice",
        "comment": "SIMIP sitemptop: the floes' top temperature weighted by their ice area "
        "(thermodynamic runs)",
    },
    "sidmassgrowthbot": {
        "long_name": "sea-ice mass change from basal growth",
        "standard_name": "tendency_of_sea_ice_amount_due_to_congelation_ice_accumulation",
        "units": "kg m-2 s-1",
        "cell_methods": "area: mean",
        "comment": "SIMIP sidmassgrowthbot: the particles' basal growth in the last "
        "thermodynamic step, rho_i dh/dt N pi D^2/4 spread over the cells, per cell area",
    },
    "sidmassmeltbot": {
        "long_name": "sea-ice mass change from bottom melt",
        "standard_name": "tendency_of_sea_ice_amount_due_to_basal_melting",
        "units": "kg m-2 s-1",
        "cell_methods": "area: mean",
        "comment": "SIMIP sidmassmeltbot: as sidmassgrowthbot, for basal melt (<= 0)",
    },
    "sidmassmelttop": {
        "long_name": "sea-ice mass change from surface melt",
        "standard_name": "tendency_of_sea_ice_amount_due_to_surface_melting",
        "units": "kg m-2 s-1",
        "cell_methods": "area: mean",
        "comment": "SIMIP sidmassmelttop: the particles' top melt (<= 0)",
    },
    "sidmassgrowthwat": {
        "long_name": "sea-ice mass change from growth in open water (< 0: lateral melt)",
        "units": "kg m-2 s-1",
        "cell_methods": "area: mean",
        "comment": "SIMIP sidmassgrowthwat with floedem's lateral melt where negative: the "
        "open water of each particle's disk freezing (or melting its floes)",
    },
    "sithick": {
        "long_name": "sea-ice thickness (mean over the ice-covered part of the cell)",
        "standard_name": "sea_ice_thickness",
        "units": "m",
        "cell_methods": "area: mean where sea_ice",
        "comment": "SIMIP sithick: sivol / siconc; NaN where there is no ice",
    },
    "sivol": {
        "long_name": "sea-ice volume per area",
        "standard_name": "sea_ice_thickness",
        "units": "m",
        "cell_methods": "area: mean",
        "comment": (
            "SIMIP sivol, CICE hi: ice volume h N pi D^2/4 of the particles spread over the "
            "cells by area of overlap, divided by the cell area; conserves the ice volume"
        ),
    },
    "concentration": {
        "long_name": "kernel mean of the floe concentration N within the particles (the "
        "paper's concentration; the sea-ice area fraction is siconc)",
        "units": "1",
        "comment": (
            f"sum W N A / sum W A, A = pi D^2/4, {_KERNEL}; the particle concentration as "
            "Li et al. (2014) contour it, not an area fraction; 0 where no particle is in reach"
        ),
    },
    "thickness": {
        "long_name": "kernel mean thickness of the ice (weighted by ice area)",
        "units": "m",
        "comment": f"sum W h N A / sum W N A, {_KERNEL}; NaN where no particle is in reach",
    },
    "u": {
        "long_name": "sea-ice velocity, x component of the model plane (mass-weighted kernel mean)",
        "standard_name": "sea_ice_x_velocity",
        "units": "m s-1",
    },
    "v": {
        "long_name": "sea-ice velocity, y component of the model plane (mass-weighted kernel mean)",
        "standard_name": "sea_ice_y_velocity",
        "units": "m s-1",
    },
    "siu": {
        "long_name": "sea-ice velocity, eastward component",
        "standard_name": "eastward_sea_ice_velocity",
        "units": "m s-1",
        "comment": "SIMIP siu (here east, not the model grid's x), CICE uvelE: u, v rotated",
    },
    "siv": {
        "long_name": "sea-ice velocity, northward component",
        "standard_name": "northward_sea_ice_velocity",
        "units": "m s-1",
        "comment": "SIMIP siv (here north, not the model grid's y), CICE vvelN: u, v rotated",
    },
    "sidivvel": {
        "long_name": "divergence of the sea-ice velocity field",
        "standard_name": "divergence_of_sea_ice_velocity",
        "units": "s-1",
        "comment": "SIMIP sidivvel, CICE divu: du/dx + dv/dy of the gridded u, v (centred)",
    },
    "sishevel": {
        "long_name": "maximum shear of the sea-ice velocity field",
        "standard_name": "maximum_over_coordinate_rotation_of_sea_ice_horizontal_shear_strain_rate",
        "units": "s-1",
        "comment": (
            "SIMIP sishevel, CICE shear: sqrt((du/dx - dv/dy)^2 + (du/dy + dv/dx)^2) of the "
            "gridded u, v (centred differences)"
        ),
    },
    "sistressave": {
        "long_name": "average normal stress in sea ice",
        "standard_name": "sea_ice_average_normal_horizontal_stress",
        "units": "N m-1",
        "comment": (
            "SIMIP sistressave, CICE sig1+sig2 over 2 (unnormalised): (s11 + s22)/2 of the "
            "Love-Weber contact stress s = (1/A) sum f (x) l of the contacts whose midpoint is "
            "in the cell, A the cell area; negative in compression"
        ),
    },
    "sistressmax": {
        "long_name": "maximum shear stress in sea ice",
        "standard_name": "maximum_over_coordinate_rotation_of_sea_ice_horizontal_shear_stress",
        "units": "N m-1",
        "comment": (
            "SIMIP sistressmax, CICE (sig1-sig2)/2 (unnormalised): "
            "sqrt(((s11 - s22)/2)^2 + s12^2) of the same cell stress"
        ),
    },
}
"""Gridded fields (``floedem.analysis.gridding``, ``GriddedWriter``): SIMIP/CICE names and CF
attributes. siu, siv only with a map projection; sistressave, sistressmax only in the gridded
output of a run (they need the contact forces, which an output file does not hold)."""

GRID_ALIASES = {"area_fraction": "siconc", "ice_volume_per_area": "sivol"}
"""Names gridded fields had before the SIMIP names (floedem 0.x), still accepted by plots."""

STRESS_FIELDS = ("sistressave", "sistressmax")
"""Gridded fields that need the model's contact forces."""

GRID_FIELDS = (
    *sorted(n for n in GRID_VARIABLES if n not in STRESS_FIELDS),
    *GRID_ALIASES,
    "speed",
)
"""Fields a gridded figure can draw: the gridded variables, their old names and the speed."""
