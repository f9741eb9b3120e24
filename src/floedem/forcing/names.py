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
            ("sithick", "hi", "sea_ice_thickness", "sit", "hice", "thickness"),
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
