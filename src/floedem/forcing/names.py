"""Names by which files call the fields floedem reads: one list for the forcing and the ice.

A variable is found by its usual names (in order, case-insensitively), then by its CF
``standard_name``; a name the user gives wins. Coordinates likewise.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from floedem.errors import InputError

if TYPE_CHECKING:
    import xarray as xr

VARIABLE_NAMES: dict[str, dict[str, tuple[tuple[str, ...], tuple[str, ...]]]] = {
    # kind: {component: (usual variable names, CF standard names)}
    "wind": {
        "u": (("u10", "U10", "u10m", "uas", "10u"), ("eastward_wind", "x_wind")),
        "v": (("v10", "V10", "v10m", "vas", "10v"), ("northward_wind", "y_wind")),
    },
    "current": {
        "u": (
            ("uo", "ucur", "water_u", "vozocrtx", "u_surface"),
            (
                "eastward_sea_water_velocity",
                "surface_eastward_sea_water_velocity",
                "sea_water_x_velocity",
            ),
        ),
        "v": (
            ("vo", "vcur", "water_v", "vomecrty", "v_surface"),
            (
                "northward_sea_water_velocity",
                "surface_northward_sea_water_velocity",
                "sea_water_y_velocity",
            ),
        ),
    },
    "ice": {
        "concentration": (
            ("siconc", "sic", "ice_conc", "aice", "ci", "concentration"),
            ("sea_ice_area_fraction",),
        ),
        "thickness": (
            # thickness where there is ice; volume per cell area; either (the user says)
            (
                *("sithick", "sithic", "iicethic"),
                *("hi", "sivol", "sivolu", "heff"),
                *("sea_ice_thickness", "sit", "hice", "thickness"),
            ),
            ("sea_ice_thickness",),
        ),
    },
    "ssh": {
        "ssh": (
            ("zos", "ssh", "sossheig", "zeta", "sea_surface_height"),
            (
                "sea_surface_height_above_geoid",
                "sea_surface_height_above_sea_level",
                "sea_surface_height_above_mean_sea_level",
            ),
        ),
    },
}

ATMOSPHERE_NAMES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # quantity of floedem.forcing.atmosphere: (usual names: ERA5, CMIP, ...; CF standard names)
    "air_temperature": (("t2m", "2t", "tas", "t2"), ("air_temperature",)),
    "dew_point": (("d2m", "2d", "td2m"), ("dew_point_temperature",)),
    "specific_humidity": (("huss", "q2m", "q2"), ("specific_humidity",)),
    "pressure": (("msl", "psl", "slp", "mslp"), ("air_pressure_at_mean_sea_level",)),
    "shortwave": (
        ("ssrd", "rsds", "avg_sdswrf", "msdwswrf", "swdown"),
        (
            "surface_downwelling_shortwave_flux_in_air",
            "integral_wrt_time_of_surface_downwelling_shortwave_flux_in_air",
        ),
    ),
    "longwave": (
        ("strd", "rlds", "avg_sdlwrf", "msdwlwrf", "lwdown"),
        (
            "surface_downwelling_longwave_flux_in_air",
            "integral_wrt_time_of_surface_downwelling_longwave_flux_in_air",
        ),
    ),
    "snowfall": (
        ("sf", "prsn", "avg_tsrwe", "msr", "snowfall"),
        ("snowfall_flux", "lwe_thickness_of_snowfall_amount", "snowfall_amount"),
    ),
    "precipitation": (
        ("tp", "pr", "avg_tprate", "mtpr", "precip"),
        ("precipitation_flux", "lwe_thickness_of_precipitation_amount", "precipitation_amount"),
    ),
}
"""Names of the air's quantities in reanalysis files (ERA5 first)."""

OCEAN_NAMES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "water_temperature": (
        ("thetao", "sst", "analysed_sst", "tos", "votemper", "temp"),
        ("sea_water_potential_temperature", "sea_surface_temperature", "sea_water_temperature"),
    ),
    "salinity": (("so", "sos", "vosaline", "salt"), ("sea_water_salinity",)),
}
"""Names of the mixed layer's quantities in ocean files (CMEMS first)."""

THICKNESS_KINDS = ("thickness", "volume_per_area")
"""What an ice-thickness variable holds: the floes' own thickness (ice volume per ice area, as
SIMIP ``sithick``) or ice volume per cell area (the grid-cell mean, CICE ``hi``, SIMIP
``sivol``, PIOMAS ``heff``), which is the thickness times the concentration."""

THICKNESS_KIND_OF_NAME = {
    "sithick": "thickness",
    "sithic": "thickness",
    "iicethic": "thickness",
    "hi": "volume_per_area",
    "sivol": "volume_per_area",
    "sivolu": "volume_per_area",
    "heff": "volume_per_area",
}
"""Variable names whose kind is known (case-insensitive); other names are ambiguous."""

COORDINATE_NAMES = {
    "time": ("time", "valid_time", "time_counter", "t"),
    "lon": ("longitude", "lon", "nav_lon", "long", "x_lon"),
    "lat": ("latitude", "lat", "nav_lat", "y_lat"),
    "x": ("x", "projection_x_coordinate", "easting", "xc"),
    "y": ("y", "projection_y_coordinate", "northing", "yc"),
}


def find_variable(
    ds: xr.Dataset,
    names: tuple[str, ...],
    standard_names: tuple[str, ...],
    what: str,
    source: str,
    given: str | None = None,
    hint: str = "",
) -> str:
    """Name of the data variable of ``ds`` that holds ``what``: ``given``, else the first of
    ``names`` present (any case), else one whose standard_name is in ``standard_names``.
    ``source`` names the file in the error; ``hint`` ends it."""
    available = ", ".join(map(str, ds.data_vars)) or "none"
    if given is not None:
        if given not in ds.data_vars:
            raise InputError(
                f"{source} has no variable {given!r} ({what}); its variables are: {available}"
            )
        return given
    lower = {str(k).lower(): str(k) for k in ds.data_vars}
    for name in names:
        if name.lower() in lower:
            return lower[name.lower()]
    for name, da in ds.data_vars.items():
        if str(da.attrs.get("standard_name", "")) in standard_names:
            return str(name)
    raise InputError(
        f"{source}: no {what} variable (looked for names {', '.join(names)} or standard_name "
        f"{', '.join(standard_names)}); its variables are: {available}{hint}"
    )


def thickness_kind(name: str, attrs: dict, declared: str | None, where: str) -> str:
    """What the thickness variable ``name`` holds, one of :data:`THICKNESS_KINDS`.

    ``declared`` (the user's word) wins; else the name (:data:`THICKNESS_KIND_OF_NAME`), else
    the CF ``cell_methods`` ("area: mean where sea_ice" is a thickness, "area: mean where sea"
    a volume per cell area). Anything else is ambiguous: an InputError asking the user to say.
    """
    if declared is not None:
        if declared not in THICKNESS_KINDS:
            raise InputError(
                f"{where}: thickness kind {declared!r}; allowed {', '.join(THICKNESS_KINDS)}"
            )
        return declared
    known = THICKNESS_KIND_OF_NAME.get(str(name).lower())
    if known is not None:
        return known
    methods = " ".join(str(attrs.get("cell_methods", "")).lower().split())
    if "where sea_ice" in methods:
        return "thickness"
    if "where sea" in methods:
        return "volume_per_area"
    raise InputError(
        f"{where}: a thickness by its name, but the name does not say whether it is the "
        "floes' thickness or ice volume per cell area (the grid-cell mean, thickness times "
        "concentration), and its cell_methods do not either; say which with "
        "thickness_kind='thickness' or 'volume_per_area' (in a configuration "
        "domain.ice_thickness_kind)"
    )
