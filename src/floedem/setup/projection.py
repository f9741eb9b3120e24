"""Map coordinates: between longitude/latitude (degrees) and the model's plane x, y (m).

The model integrates in a plane. A :class:`MapProjection` ties that plane to the Earth: by
default a transverse Mercator projection centred on the domain (conformal, true scale on its
central meridian, so distances in a sea the size of the Bohai are off by less than 0.1%), or any
projected coordinate reference system pyproj understands (an EPSG code, a PROJ string, WKT).
Vectors given eastward/northward (wind and current files) are turned into the plane's x/y
components by :meth:`MapProjection.rotate_to_plane`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from floedem.errors import InputError
from floedem.forcing.fields import coriolis_parameter

if TYPE_CHECKING:
    import pyproj

DERIVATIVE_STEP_DEGREES = 1.0e-4
"""Step (degrees) of the central differences that find east and north in the plane."""


@dataclass(frozen=True)
class MapProjection:
    """A projection between lon/lat (degrees, WGS 84) and the model plane (m).

    Args:
        crs: a projected CRS ("EPSG:32651", a PROJ string, WKT); if None, a transverse Mercator
            centred on (``lon_0``, ``lat_0``) with x, y = 0 there.
        lon_0, lat_0: centre of the default projection (degrees); required when ``crs`` is None.
    """

    crs: str | None = None
    lon_0: float | None = None
    lat_0: float | None = None
    _forward: pyproj.Transformer = field(init=False, repr=False, compare=False)
    _inverse: pyproj.Transformer = field(init=False, repr=False, compare=False)
    _crs: pyproj.CRS = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        import pyproj  # here, so that a model without a map does not load it

        if self.crs is None:
            if self.lon_0 is None or self.lat_0 is None:
                raise InputError(
                    "projection: give either crs or both lon_0 and lat_0 (degrees) for the "
                    "default transverse Mercator"
                )
            if not (-180.0 <= self.lon_0 <= 360.0 and -90.0 < self.lat_0 < 90.0):
                raise InputError(
                    f"projection: lon_0 = {self.lon_0}, lat_0 = {self.lat_0}; allowed "
                    "-180 <= lon_0 <= 360 and -90 < lat_0 < 90 (degrees)"
                )
            text = (
                f"+proj=tmerc +lat_0={self.lat_0} +lon_0={self.lon_0} +k=1 +x_0=0 +y_0=0 "
                "+ellps=WGS84 +units=m +no_defs"
            )
        else:
            text = self.crs
        try:
            crs = pyproj.CRS.from_user_input(text)
        except pyproj.exceptions.CRSError as exc:
            raise InputError(
                f"projection.crs = {text!r}: not a coordinate system ({exc})"
            ) from None
        if not crs.is_projected:
            raise InputError(
                f"projection.crs = {text!r}: a geographic CRS; the model needs a projected one "
                "in metres (leave crs unset for a transverse Mercator centred on the domain)"
            )
        geographic = pyproj.CRS.from_epsg(4326)
        object.__setattr__(self, "_crs", crs)
        object.__setattr__(
            self, "_forward", pyproj.Transformer.from_crs(geographic, crs, always_xy=True)
        )
        object.__setattr__(
            self, "_inverse", pyproj.Transformer.from_crs(crs, geographic, always_xy=True)
        )

    def to_plane(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plane coordinates x, y (m) of points at longitude/latitude (degrees)."""
        x, y = self._forward.transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(x, float), np.asarray(y, float)

    def to_lonlat(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Longitude and latitude (degrees) of plane points x, y (m)."""
        lon, lat = self._inverse.transform(np.asarray(x, float), np.asarray(y, float))
        return np.asarray(lon, float), np.asarray(lat, float)

    def east_north_axes(
        self, lon: np.ndarray, lat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Unit vectors of east (ex, ey) and north (nx, ny) in the plane at lon/lat points."""
        lon = np.asarray(lon, float)
        lat = np.asarray(lat, float)
        step = DERIVATIVE_STEP_DEGREES
        xw, yw = self.to_plane(lon - step, lat)
        xe, ye = self.to_plane(lon + step, lat)
        xs, ys = self.to_plane(lon, lat - step)
        xn, yn = self.to_plane(lon, lat + step)
        ex, ey = xe - xw, ye - yw
        nx, ny = xn - xs, yn - ys
        e_norm = np.hypot(ex, ey)
        n_norm = np.hypot(nx, ny)
        return ex / e_norm, ey / e_norm, nx / n_norm, ny / n_norm

    def rotate_to_plane(
        self, lon: np.ndarray, lat: np.ndarray, east: np.ndarray, north: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """x, y components of vectors given eastward and northward at lon/lat points."""
        ex, ey, nx, ny = self.east_north_axes(lon, lat)
        return east * ex + north * nx, east * ey + north * ny

    def coriolis(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Coriolis parameter f = 2 Omega sin(latitude) (1/s) at plane points x, y (m)."""
        _, lat = self.to_lonlat(x, y)
        return np.asarray(coriolis_parameter(lat), float)

    @property
    def wkt(self) -> str:
        """The plane's coordinate system as WKT, for output metadata."""
        return self._crs.to_wkt()

    def cf_grid_mapping(self) -> dict:
        """CF grid-mapping attributes of the plane's coordinate system."""
        attrs = {k: v for k, v in self._crs.to_cf().items() if v is not None}
        attrs["crs_wkt"] = self.wkt
        return attrs

    def describe(self) -> dict:
        """JSON-serialisable description, for output metadata."""
        return {"crs": self.crs, "lon_0": self.lon_0, "lat_0": self.lat_0}


def lonlat_extent_centre(lon: np.ndarray, lat: np.ndarray) -> tuple[float, float]:
    """Centre (degrees) of the lon/lat bounding box of some points, for a default projection."""
    lon = np.asarray(lon, float)
    lat = np.asarray(lat, float)
    if lon.size == 0 or not (np.isfinite(lon).all() and np.isfinite(lat).all()):
        raise InputError("projection: cannot centre on an empty or non-finite set of points")
    return 0.5 * (float(lon.min()) + float(lon.max())), 0.5 * (float(lat.min()) + float(lat.max()))
