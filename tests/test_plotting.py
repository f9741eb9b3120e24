"""Figures and films from a small floedem run; time parsing."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import itertools
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from matplotlib import animation
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.contour import QuadContourSet
from matplotlib.figure import Figure
from PIL import Image

from floedem import (
    FloedemWarning,
    InputError,
    Model,
    OpenBoundary,
    ParticleState,
    UniformField,
    Walls,
)
from floedem.analysis.gridding import RegularGrid, grid_snapshot
from floedem.output.netcdf import NetCDFWriter
from floedem.plotting import (
    animate,
    parse_time,
    plot_contours,
    plot_particles,
    plot_velocity,
    plot_walls,
    snapshot_figure,
    time_series_figure,
)
from floedem.setup.initial_ice import lattice_positions
from floedem.setup.projection import MapProjection
from floedem.simulation import Simulation, TimeInterval

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> str:
    """A 30-minute run of 50 particles drifting in a walled box, output every 5 minutes."""
    pos = lattice_positions(0, 10e3, 0, 5e3, 1000.0)
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    model = Model(
        state,
        walls=Walls.box(-1e3, -1e3, 16e3, 6e3),
        open_boundaries=[OpenBoundary(start=(15e3, -1e3), end=(15e3, 6e3), outward=(1.0, 0.0))],
        wind=UniformField(10.0, 2.0),
    )
    path = tmp_path_factory.mktemp("run") / "run.nc"
    sim = Simulation(model, stop_time=1800.0)
    sim.add_writer(NetCDFWriter(path, {"scenario": "plot test"}), TimeInterval(300.0))
    sim.run()
    return str(path)


@pytest.fixture
def ds(run_file):
    with xr.open_dataset(run_file) as opened:
        yield opened.load()


def saved_png(fig: Figure, path) -> bytes:
    fig.savefig(path, dpi=60)
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 2000
    return data


def colorbar_labels(fig: Figure) -> list[str]:
    return [a.get_ylabel() or a.get_xlabel() for a in fig.axes[1:]]


# --- snapshot figures --------------------------------------------------------------------------


def test_thickness_snapshot_draws_true_size_disks_in_km(ds, tmp_path) -> None:
    fig = snapshot_figure(ds, "0.5h", "thickness")
    saved_png(fig, tmp_path / "thickness.png")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x (km)" and ax.get_ylabel() == "y (km)"
    assert ax.get_aspect() == 1.0
    assert ax.get_title() == f"plot test, thickness, t = {1800.0 / 86400:.2f} d"
    disks = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    assert len(disks) == 1
    np.testing.assert_allclose(disks[0].get_offsets()[:, 0], ds.x.values[-1] / 1e3)
    assert "thickness (m)" in colorbar_labels(fig)
    walls = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(walls) == 2  # the walls and the open boundary
    x0, x1 = ax.get_xlim()
    assert x0 <= -1.0 and x1 >= 16.0  # the walls are in view, in km


def test_concentration_snapshot_is_in_percent(ds, tmp_path) -> None:
    fig = snapshot_figure(ds, 0.0, "concentration")
    saved_png(fig, tmp_path / "concentration.png")
    assert "floe concentration within the particle (%)" in colorbar_labels(fig)
    disks = next(c for c in fig.axes[0].collections if isinstance(c, EllipseCollection))
    np.testing.assert_allclose(disks.get_array(), 80.0)
    # colour limits around a single value are widened but never past 100%
    assert disks.norm.vmin < 80.0 < disks.norm.vmax <= 100.0


def test_snapshot_with_velocity_arrows(ds, tmp_path) -> None:
    fig = snapshot_figure(ds, "10min", "speed", velocity=True, every=4)
    saved_png(fig, tmp_path / "velocity.png")
    ax = fig.axes[0]
    quivers = [c for c in ax.collections if c.__class__.__name__ == "Quiver"]
    assert len(quivers) == 1
    assert len(quivers[0].U) == int(np.ceil(ds.sizes["particle"] / 4))
    assert "speed (m/s)" in colorbar_labels(fig)
    assert ax.get_title() == f"plot test, speed, t = {600.0 / 86400:.2f} d"


def test_snapshot_with_contours(ds, tmp_path) -> None:
    for field, label in (
        ("thickness", "floe thickness, kernel mean (m)"),
        ("concentration", "floe concentration within the particles, kernel mean (%)"),
    ):
        fig = snapshot_figure(ds, "30min", field, contours=True, grid_spacing=500.0)
        saved_png(fig, tmp_path / f"contours_{field}.png")
        assert label in colorbar_labels(fig)
        assert not any(isinstance(c, EllipseCollection) for c in fig.axes[0].collections)
        filled = [c for c in fig.axes[0].collections if isinstance(c, QuadContourSet)]
        assert len(filled) == 1 and filled[0].get_clip_path() is not None  # inside the walls
    fig = snapshot_figure(ds, "30min", "area_fraction", contours=True, velocity=True)
    saved_png(fig, tmp_path / "contours_area.png")


def test_snapshot_accepts_a_path_and_an_extent(run_file, tmp_path) -> None:
    fig = snapshot_figure(run_file, "1h", extent=(0.0, 5e3, 0.0, 5e3))
    saved_png(fig, tmp_path / "zoom.png")
    assert fig.axes[0].get_xlim() == pytest.approx((0.0, 5.0))
    # 1 h is past the end of the run: the nearest output time, 30 min, is drawn
    assert fig.axes[0].get_title() == f"plot test, thickness, t = {1800.0 / 86400:.2f} d"


def test_snapshot_errors(ds) -> None:
    with pytest.raises(InputError, match="field"):
        snapshot_figure(ds, 0.0, "salinity")
    with pytest.raises(InputError, match="field: 'diameter' is not on the grid"):
        snapshot_figure(ds, 0.0, "diameter", contours=True)
    with pytest.raises(InputError, match="every"):
        snapshot_figure(ds, 0.0, velocity=True, every=0)
    with pytest.raises(InputError, match="time"):
        snapshot_figure(ds, "soon")
    with pytest.raises(InputError, match="extent"):
        snapshot_figure(ds, 0.0, extent=(1.0, 0.0, 0.0, 1.0))


# --- drawing functions -------------------------------------------------------------------------


def test_plot_particles_skips_nan_and_plain_disks_have_no_colorbar() -> None:
    fig = Figure()
    ax = fig.add_subplot()
    x = np.array([0.0, 1000.0, np.nan, 3000.0])
    disks = plot_particles(ax, x, np.zeros(4), 800.0)
    assert len(disks.get_offsets()) == 3 and len(fig.axes) == 1
    x0, x1 = ax.get_xlim()
    assert x0 <= -0.4 and x1 >= 3.4  # the whole disks are in view
    fig2 = Figure()
    ax2 = fig2.add_subplot()
    coloured = plot_particles(
        ax2, x, np.zeros(4), 800.0, [0.5, 0.6, 0.7, np.nan], field="thickness", vmin=0.0
    )
    assert len(coloured.get_offsets()) == 2 and len(fig2.axes) == 2
    assert coloured.norm.vmin == 0.0 and coloured.norm.vmax == pytest.approx(0.6)


def test_plot_walls_velocity_and_contours_on_axes(ds, tmp_path) -> None:
    fig = Figure()
    ax = fig.add_subplot()
    lines = plot_walls(ax, ds.wall_segments.values)
    assert len(lines.get_segments()) == 4
    assert plot_walls(ax, np.zeros((0, 4))) is None
    snap = ds.isel(time=-1)
    arrows = plot_velocity(ax, snap.x, snap.y, snap.u, snap.v, every=1, reference=0.5)
    assert len(arrows.U) == ds.sizes["particle"]
    grid = RegularGrid.covering(-1e3, 16e3, -1e3, 6e3, 500.0)
    gridded = grid_snapshot(snap, grid)
    filled = plot_contours(ax, gridded, "thickness")
    assert filled is not None
    saved_png(fig, tmp_path / "axes.png")
    with pytest.raises(InputError, match="one time"):
        plot_contours(ax, grid_snapshot(ds.isel(time=[0, 1]), grid), "thickness")
    with pytest.raises(InputError, match="segments"):
        plot_walls(ax, np.zeros((3, 3)))


# --- time series and films ---------------------------------------------------------------------


def test_time_series_figure(ds, run_file, tmp_path) -> None:
    fig = time_series_figure(ds)
    saved_png(fig, tmp_path / "series.png")
    labels = [a.get_ylabel() for a in fig.axes]
    assert "kinetic energy (J)" in labels and "largest thickness (m)" in labels
    mass_line = fig.axes[0].lines[0].get_ydata()
    assert np.abs(mass_line).max() < 1e-12  # the total mass is conserved
    assert fig.axes[2].get_xlabel() == "time (d)"
    saved_png(time_series_figure(run_file), tmp_path / "series2.png")


def test_animate_writes_a_gif_with_fixed_colours(ds, tmp_path) -> None:
    path = animate(ds, tmp_path / "film.gif", field="thickness", fps=5, max_frames=3)
    assert path == tmp_path / "film.gif" and path.stat().st_size > 1000
    with Image.open(path) as im:
        assert im.n_frames == 3
    contours = animate(
        ds, tmp_path / "contours.gif", "concentration", contours=True, velocity=True, stride=3
    )
    with Image.open(contours) as im:
        assert im.n_frames == 3  # output times 0, 15 and 30 min


def test_animate_mp4_falls_back_to_gif_without_ffmpeg(ds, tmp_path) -> None:
    target = tmp_path / "film.mp4"
    if animation.writers.is_available("ffmpeg"):
        assert animate(ds, target, max_frames=2) == target
        assert target.stat().st_size > 0
    else:
        with pytest.warns(FloedemWarning, match="ffmpeg"):
            path = animate(ds, target, max_frames=2)
        assert path == tmp_path / "film.gif" and path.stat().st_size > 1000
        assert not target.exists()


def test_animate_errors(ds, tmp_path) -> None:
    with pytest.raises(InputError, match="fps"):
        animate(ds, tmp_path / "a.gif", fps=0)
    with pytest.raises(InputError, match="stride"):
        animate(ds, tmp_path / "a.gif", stride=0)
    with pytest.raises(InputError, match="max_frames"):
        animate(ds, tmp_path / "a.gif", max_frames=0)


# --- parse_time --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "seconds"),
    [
        ("4.5d", 4.5 * 86400),
        ("12h", 43200.0),
        ("30min", 1800.0),
        ("90s", 90.0),
        ("3600", 3600.0),
        ("3600s", 3600.0),
        (" 2 days ", 172800.0),
        ("1.5 hours", 5400.0),
        (".5d", 43200.0),
        ("1e3s", 1000.0),
        ("0", 0.0),
        (7200, 7200.0),
        (12.5, 12.5),
    ],
)
def test_parse_time(text, seconds) -> None:
    assert parse_time(text) == pytest.approx(seconds, rel=1e-15)


@pytest.mark.parametrize(
    "text", ["", "abc", "5x", "4.5 m", "-1h", "1e400s", "d", "1.2.3h", None, True, -5.0, np.inf]
)
def test_parse_time_errors(text) -> None:
    with pytest.raises(InputError, match="time"):
        parse_time(text)


# --- figures fit to publish --------------------------------------------------------------------
def test_concentration_bands_stop_at_100_percent(ds) -> None:
    """Gridded concentrations a little above 100% (smoothing at a packed edge) must not get a
    band above 100% (or below 0)."""
    from floedem.plotting import FIELD_STYLES, _band_edges

    style = FIELD_STYLES["concentration"]
    edges = _band_edges(-2.0, 101.3, 11, False, style)
    assert edges[0] == 0.0 and edges[-1] == 100.0 and np.all(np.diff(edges) > 0)
    unclipped = _band_edges(-2.0, 101.3, 11, False)
    assert unclipped[-1] > 100.0 and unclipped[0] < 0.0  # what the locator alone gives
    fig = snapshot_figure(ds, "30min", field="concentration", contours=True)
    bar = fig.axes[1]
    low, high = sorted(bar.get_ylim() if bar.get_ylim()[1] > 1 else bar.get_xlim())
    assert low >= 0.0 and high <= 100.0


def test_walls_and_open_boundaries_have_a_legend(ds) -> None:
    fig = snapshot_figure(ds, "30min")
    legend = fig.axes[0].get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == ["wall", "open boundary"]


def test_arrows_are_thinned_to_the_view_and_outlined() -> None:
    """A 200 km x 4 km strip of 1 km particles: at most about MAX_ARROWS_ALONG arrows along
    it, and outlined arrows (visible on dark colours)."""
    import matplotlib.pyplot as plt

    from floedem.plotting import ARROW_EDGE, MAX_ARROWS_ALONG, arrow_stride

    x, y = np.meshgrid(np.arange(0.0, 200e3, 1e3), np.arange(0.0, 4e3, 1e3))
    x, y = x.ravel(), y.ravel()
    stride = arrow_stride(x, y, 4, (0.0, 200e3, -50e3, 50e3))
    spacing = np.sqrt(200e3 * 3e3 * stride / x.size)  # between drawn arrows
    assert spacing >= 200e3 / MAX_ARROWS_ALONG * (1 - 1e-9)
    assert arrow_stride(x, y, 4, (0.0, 10e3, 0.0, 4e3)) == 4  # zoomed in: as asked
    fig, ax = plt.subplots()
    arrows = plot_velocity(ax, x, y, np.ones_like(x), np.zeros_like(x), every=stride)
    assert len(arrows.get_offsets()) <= x.size // stride + 1
    assert tuple(arrows.get_edgecolor()[0][:3]) == matplotlib.colors.to_rgb(ARROW_EDGE)
    plt.close(fig)


def test_a_long_channel_is_split_into_stacked_panels(ds) -> None:
    """A view 20 times longer than wide gets panels of about PANEL_ASPECT, covering it all."""
    from floedem.plotting import PANEL_ASPECT, _panel_extents

    views = _panel_extents((0.0, 200e3, 0.0, 10e3), None)
    assert len(views) == int(np.ceil(20 / PANEL_ASPECT))
    assert views[0][0] == 0.0 and views[-1][1] == 200e3
    assert all(a[1] == b[0] for a, b in itertools.pairwise(views))
    assert _panel_extents((0.0, 10e3, 0.0, 5e3), None) == [(0.0, 10e3, 0.0, 5e3)]
    fig = snapshot_figure(ds, "30min", panels=3, velocity=True)
    maps = [ax for ax in fig.axes if ax.get_xlabel() == "x (km)"]
    assert len(maps) == 3
    spans = [ax.get_xlim() for ax in maps]
    assert spans[0][1] == pytest.approx(spans[1][0]) and spans[1][1] == pytest.approx(spans[2][0])
    assert len(fig.axes) == 4  # and one colour bar
    assert [ax.get_legend() is not None for ax in maps] == [True, False, False]


def run_to_file(model: Model, path, stop_time: float):
    """Run ``model`` to ``stop_time`` (s) with particle output every 300 s; the file's path."""
    sim = Simulation(model, stop_time=stop_time)
    sim.add_writer(NetCDFWriter(path), TimeInterval(300.0))
    sim.run()
    return path


def test_land_of_a_coastline_is_stored_and_shaded(tmp_path) -> None:
    """A run whose walls carry land (a coastline) stores the land's rings, and maps shade it."""
    from matplotlib.collections import PolyCollection
    from shapely.geometry import box

    from floedem.plotting import LAND_COLOUR
    from floedem.setup.geography import CoastWalls

    island = box(4e3, 1e3, 6e3, 3e3)
    walls = CoastWalls(land=island)
    walls.add_polygon(list(island.exterior.coords))
    pos = np.array([[1e3, 1e3], [9e3, 3e3]])
    path = run_to_file(Model(ParticleState.from_floes(pos, 1000.0, 0.8, 0.2), walls=walls),
                       tmp_path / "island.nc", 600.0)  # fmt: skip
    with xr.open_dataset(path) as ds:
        ring = np.column_stack([ds.land_x.values, ds.land_y.values])
        fig = snapshot_figure(ds.load(), "10min")
    assert np.isnan(ring[-1]).all()
    np.testing.assert_allclose(
        sorted(map(tuple, ring[:-2])), sorted(map(tuple, np.asarray(island.exterior.coords)[:-1]))
    )
    shaded = [c for c in fig.axes[0].collections if isinstance(c, PolyCollection)]
    land = [c for c in shaded if tuple(c.get_facecolor()[0][:3]) == (float(LAND_COLOUR),) * 3]
    assert len(land) == 1
    np.testing.assert_allclose(land[0].get_paths()[0].vertices[:4].min(axis=0), (4.0, 1.0))


def test_an_island_drawn_as_a_bare_wall_ring_is_stored_as_land(tmp_path) -> None:
    """Bare walls (no coastline): a box with an island ring inside; the ring's inside, which
    holds no ice, is the land stored and shaded; the sea (the box less the island) is not."""
    import shapely
    from shapely.geometry import Polygon, box

    from floedem.boundaries import Walls
    from floedem.setup.initial_ice import lattice_at_sea

    walls = Walls.box(0.0, 0.0, 20e3, 10e3)
    island = [(8e3, 3e3), (12e3, 3e3), (12e3, 7e3), (8e3, 7e3)]
    walls.add_polygon(island)
    pos = lattice_at_sea(box(0.0, 0.0, 20e3, 10e3), 1000.0, walls=walls)
    assert not shapely.contains_xy(Polygon(island), pos[:, 0], pos[:, 1]).any()  # none on it
    land = walls.islands(pos)
    assert len(land.geoms) == 1 and land.geoms[0].equals(Polygon(island))
    path = run_to_file(Model(ParticleState.from_floes(pos, 1000.0, 0.8, 0.2), walls=walls),
                       tmp_path / "ring.nc", 300.0)  # fmt: skip
    with xr.open_dataset(path) as ds:
        ring = np.column_stack([ds.land_x.values, ds.land_y.values])
    assert Polygon(ring[:-1]).equals(Polygon(island))
    # an island ring with no box around it: the sea is outside every face
    alone = Walls().add_polygon(island)
    assert alone.islands(pos).geoms[0].equals(Polygon(island))
    # a box without islands stores no land
    assert Walls.box(0.0, 0.0, 20e3, 10e3).islands(pos).is_empty


def test_a_long_view_follows_the_ice_under_an_overview(ds) -> None:
    """A 200 km channel whose ice sits in its last 20 km (a jam at the boom): the panels show
    the ice's stretch only, and a strip above shows the whole channel with it marked."""
    long = ds.copy(deep=True)
    channel = np.array(
        [[0.0, -1e3, 200e3, -1e3], [0.0, 6e3, 200e3, 6e3], [200e3, -1e3, 200e3, 6e3]]
    )
    long = long.drop_vars(["wall_segments", "open_boundaries"]).assign(
        wall_segments=(("wall", "segment_end"), channel)
    )
    long["x"] = long["x"] + 185e3
    fig = snapshot_figure(long, "0.5h")
    maps = [ax for ax in fig.axes if ax.get_xlabel() == "x (km)"]
    overview, panels = maps[0], maps[1:]
    assert overview.get_xlim()[0] < 5 and overview.get_xlim()[1] > 195
    ice = long["x"].isel(time=-1).values / 1e3
    for ax in panels:
        assert ax.get_xlim()[0] > 150  # the empty channel is not drawn
    assert min(ax.get_xlim()[0] for ax in panels) < np.nanmin(ice) - 0.5
    assert max(ax.get_xlim()[1] for ax in panels) > np.nanmax(ice) + 0.5
    assert "plot test" in overview.get_title()
    # ice along the whole channel: no overview, the panels cover it all
    spread = long.copy()
    spread["x"] = (ds["x"] - 0.0) * 19.0
    fig = snapshot_figure(spread, "0.5h")
    maps = [ax for ax in fig.axes if ax.get_xlabel() == "x (km)"]
    assert maps[0].get_xlim()[1] - maps[0].get_xlim()[0] < 100  # split panels, no overview
    assert min(a.get_xlim()[0] for a in maps) < 5 and max(a.get_xlim()[1] for a in maps) > 195


# --- maps: scale bar, projection, gridded files, labels ------------------------------------------

MAP = MapProjection(lon_0=121.0, lat_0=40.0)
ISLAND = [(8e3, 4e3), (12e3, 4e3), (12e3, 8e3), (8e3, 8e3)]


@pytest.fixture(scope="module")
def map_files(tmp_path_factory) -> tuple[Path, Path]:
    """10 minutes of ice drifting on a transverse Mercator map centred at 121°E, 40°N: a 20 by
    12 km walled sea with a 4 km island, the particle file sea.nc and, beside it, the gridded
    file sea_grid.nc (1 km cells), named as ``floedem run`` names them."""
    from shapely.geometry import box

    from floedem.output.gridded import GriddedWriter
    from floedem.setup.initial_ice import lattice_at_sea

    walls = Walls.box(0.0, 0.0, 20e3, 12e3)
    walls.add_polygon(ISLAND)
    pos = lattice_at_sea(box(0.0, 0.0, 20e3, 12e3), 1000.0, walls=walls)
    model = Model(
        ParticleState.from_floes(pos, 1000.0, 0.8, 0.2),
        walls=walls,
        wind=UniformField(8.0, 3.0),
        projection=MAP,
    )
    folder = tmp_path_factory.mktemp("map")
    particles, gridded = folder / "sea.nc", folder / "sea_grid.nc"
    sim = Simulation(model, stop_time=600.0)
    metadata = {"scenario": "map test", "run_id": "run-1"}
    sim.add_writer(NetCDFWriter(particles, metadata), TimeInterval(300.0))
    sim.add_writer(GriddedWriter(gridded, 1000.0, run_id="run-1"), TimeInterval(300.0))
    sim.run()
    return particles, gridded


def scale_bar_parts(ax) -> list:
    return [a for a in [*ax.patches, *ax.texts] if a.get_gid() == "scale bar"]


def figure_notes_text(fig: Figure) -> str:
    return " ".join(t.get_text() for t in fig.texts)


def test_the_scale_bar_is_true_on_the_ground_where_it_lies() -> None:
    """On World Mercator near 60°N the plane stretches distances about 1/cos(60°) = 2 times:
    the bar's ends are its labelled length apart on the ellipsoid, so it is twice that long in
    plane metres (a bar measured in the plane would be wrong by a factor 2)."""
    from pyproj import Geod

    from floedem.plotting import plot_scale_bar

    mercator = MapProjection(crs="EPSG:3395")
    x, y = mercator.to_plane(np.array([8.0, 12.0]), np.array([59.0, 61.0]))
    extent = (float(x[0]), float(x[1]), float(y[0]), float(y[1]))
    fig = Figure()
    ax = fig.add_subplot()
    bar = plot_scale_bar(ax, mercator, extent)
    geod = Geod(ellps="WGS84")
    lon, lat = mercator.to_lonlat(
        np.array([bar.start[0], bar.end[0]]), np.array([bar.start[1], bar.end[1]])
    )
    assert geod.inv(lon[0], lat[0], lon[1], lat[1])[2] == pytest.approx(bar.length, rel=1e-6)
    stretch = (bar.end[0] - bar.start[0]) / bar.length
    assert stretch == pytest.approx(1.0 / np.cos(np.radians(lat[0])), rel=0.01)
    # a round length (1, 2 or 5 times a power of ten) of at most a fifth of the map's width
    mantissa = bar.length / 10.0 ** np.floor(np.log10(bar.length))
    assert any(np.isclose(mantissa, m) for m in (1.0, 2.0, 5.0))
    edge_lon, edge_lat = mercator.to_lonlat(np.array(extent[:2]), np.array([bar.start[1]] * 2))
    width = geod.inv(edge_lon[0], edge_lat[0], edge_lon[1], edge_lat[1])[2]
    assert 0.4 * 0.2 * width <= bar.length <= 0.2 * width
    assert bar.label == f"{bar.length / 1000:g} km"
    parts = scale_bar_parts(ax)
    assert len(parts) == 3 and bar.label in [p.get_text() for p in parts if hasattr(p, "get_text")]
    with pytest.raises(InputError, match="extent"):
        plot_scale_bar(ax, mercator, (1.0, 0.0, 0.0, 1.0))


def test_a_particle_map_names_its_projection_and_has_a_scale_bar(map_files, ds) -> None:
    import pyproj

    from floedem.plotting import projection_label

    with xr.open_dataset(map_files[0]) as opened:
        fig = snapshot_figure(opened.load(), "10min", "thickness")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "longitude"
    notes = figure_notes_text(fig)
    for part in ("Transverse Mercator", "121°E", "40°N", "WGS 84"):
        assert part in notes
    assert len(scale_bar_parts(ax)) == 3
    # a coordinate system with a name is named, with its EPSG code
    utm = projection_label(MapProjection(crs="EPSG:32651"))
    assert pyproj.CRS.from_epsg(32651).name in utm and "EPSG:32651" in utm
    # a plane without a map has neither
    plain = snapshot_figure(ds, "30min")
    assert not scale_bar_parts(plain.axes[0]) and "projection" not in figure_notes_text(plain)


def test_the_gridded_file_is_drawn_as_a_map_with_its_coast(map_files, tmp_path) -> None:
    """sea_grid.nc drawn as sea.nc is: lon/lat graticule, the land (read from sea.nc beside it)
    shaded over the field, the walls, a scale bar and the projection named."""
    import shutil

    from matplotlib.collections import PolyCollection

    from floedem.plotting import LAND_COLOUR, grid_figure

    particles, gridded = map_files
    fig = grid_figure(gridded, "10min", "siconc")
    saved_png(fig, tmp_path / "grid_map.png")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "longitude" and ax.get_ylabel() == "latitude"
    assert all(t.get_text().endswith(("E", "W")) for t in ax.get_xticklabels())
    walls = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_label() == "wall"]
    assert len(walls) == 1 and len(walls[0].get_segments()) == 8  # the box and the island
    filled = next(c for c in ax.collections if isinstance(c, QuadContourSet))
    land = [
        c for c in ax.collections
        if isinstance(c, PolyCollection)
        and tuple(c.get_facecolor()[0][:3]) == (float(LAND_COLOUR),) * 3
    ]  # fmt: skip
    assert len(land) == 1 and land[0].get_zorder() > filled.get_zorder()
    np.testing.assert_allclose(land[0].get_paths()[0].vertices[:4].min(axis=0), (8.0, 4.0))
    assert len(scale_bar_parts(ax)) == 3
    assert "Transverse Mercator" in figure_notes_text(fig)
    assert "1 km cells" in figure_notes_text(fig)
    # without its particle file beside it: a warning, and a map without coast
    lone = tmp_path / "lone_grid.nc"
    shutil.copy(gridded, lone)
    with pytest.warns(FloedemWarning, match="lone.nc"):
        fig = grid_figure(lone, "10min", "siconc")
    assert fig.axes[0].get_xlabel() == "longitude"
    assert not [c for c in fig.axes[0].collections if isinstance(c, LineCollection) and
                c.get_label() == "wall"]  # fmt: skip
    # a particle file of another run is not taken for this one's coast
    shutil.copy(gridded, tmp_path / "other_grid.nc")
    with xr.open_dataset(particles) as opened:
        other = opened.load()
    other.attrs["run_id"] = "run-2"
    other.to_netcdf(tmp_path / "other.nc")
    with pytest.warns(FloedemWarning, match="another run"):
        grid_figure(tmp_path / "other_grid.nc", "10min", "siconc")
    # the coast may be named; a missing one is an error
    named = grid_figure(lone, "10min", "siconc", coast=particles)
    assert [c for c in named.axes[0].collections if isinstance(c, LineCollection) and
            c.get_label() == "wall"]  # fmt: skip
    with pytest.raises(InputError, match="coast"):
        grid_figure(gridded, "10min", "siconc", coast=tmp_path / "missing.nc")


def test_floe_concentration_and_sea_ice_concentration_are_told_apart(map_files) -> None:
    """A particle's N is the floe concentration within the particle; the grid's siconc, the
    ice area over the cell area, is the sea-ice concentration. Labels and titles say which."""
    from floedem.plotting import grid_figure

    with xr.open_dataset(map_files[0]) as opened:
        ds = opened.load()
    figures = {
        "particle": snapshot_figure(ds, "10min", "concentration"),
        "kernel mean": snapshot_figure(ds, "10min", "concentration", contours=True),
        "siconc": snapshot_figure(ds, "10min", "siconc", contours=True),
        "grid file": grid_figure(map_files[1], "10min", "siconc"),
    }
    bars = {name: colorbar_labels(fig)[0] for name, fig in figures.items()}
    assert bars["particle"] == "floe concentration within the particle (%)"
    assert "floe concentration within the particles" in bars["kernel mean"]
    assert bars["siconc"] == bars["grid file"] == "sea-ice concentration (%)"
    for name in ("particle", "kernel mean"):
        assert "sea-ice" not in bars[name] + figures[name].axes[0].get_title()
    assert "sea-ice concentration" in figures["grid file"].axes[0].get_title()
    # the file says what N is, and gives it no sea-ice standard name
    assert "floe concentration within the particle" in ds.concentration.attrs["long_name"]
    assert "standard_name" not in ds.concentration.attrs


# --- contours: smoothed, not the particles' lattice ----------------------------------------------


def lattice_dataset(kind: str, diameter: float) -> xr.Dataset:
    """One output time of a uniform cover: a lattice of particles of N = 0.8, h = 0.2 m over
    90 by 60 km, at rest."""
    pos = lattice_positions(0.0, 90e3, 0.0, 60e3, diameter, kind)
    n = len(pos)
    one = np.ones((1, n))
    data = {
        "x": pos[None, :, 0], "y": pos[None, :, 1], "u": 0.0 * one, "v": 0.0 * one,
        "diameter": diameter * one, "concentration": 0.8 * one, "thickness": 0.2 * one,
        "mass": 917.0 * 0.2 * 0.8 * np.pi / 4 * diameter**2 * one,
    }  # fmt: skip
    return xr.Dataset(
        {name: (("time", "particle"), values) for name, values in data.items()},
        coords={"time": ("time", [0.0], {"units": "s"})},
    )


@pytest.mark.parametrize("kind", ["square", "hexagonal"])
def test_contours_of_a_uniform_cover_are_uniform_not_the_lattice(kind, monkeypatch) -> None:
    """What "not lattice-patterned" means here: for a uniform lattice of 3 km particles, the
    siconc that ``--contours`` draws varies by less than 2% (relative standard deviation over
    the cells further than a smoothing radius and a diameter from the ice edge) on the default
    cells (half a diameter) and on 5 km cells, and by less than a quarter of what spreading
    each particle over its own disk gives on the same cells (the gridded output's siconc:
    14% and 4% on the square lattice); its mean is the lattice's ice cover, and the ice area
    is conserved."""
    from floedem import plotting
    from floedem.analysis.floes import particle_areas
    from floedem.analysis.gridding import ice_area_fraction

    diameter = 3000.0
    ds = lattice_dataset(kind, diameter)
    drawn: list[xr.Dataset] = []
    real = plotting.contour_fields
    monkeypatch.setattr(
        plotting, "contour_fields", lambda *a, **k: drawn.append(real(*a, **k)) or drawn[-1]
    )
    cover = np.pi / 4 if kind == "square" else np.pi / (2 * np.sqrt(3))
    x, y = ds.x.values[0], ds.y.values[0]
    for spacing in (None, 5000.0):
        fig = snapshot_figure(ds, 0.0, "siconc", contours=True, grid_spacing=spacing)
        gridded = drawn[-1].isel(time=0)
        radius = gridded.attrs["smoothing_radius"]
        cells = float(gridded.x[1] - gridded.x[0])
        assert radius == plotting.default_smoothing_radius(diameter, cells)
        assert f"over {radius / 1000:g} km" in figure_notes_text(fig)
        margin = radius + diameter
        inner = np.ix_(
            (gridded.y.values > margin) & (gridded.y.values < 60e3 - margin),
            (gridded.x.values > margin) & (gridded.x.values < 90e3 - margin),
        )
        field = gridded.siconc.values[inner]
        spread = field.std() / field.mean()
        assert spread < 0.02, (spacing, spread)
        assert field.mean() == pytest.approx(0.8 * cover, rel=0.01)
        np.testing.assert_allclose(gridded.sithick.values[inner], 0.2, rtol=1e-12)
        total = particle_areas(0.8, np.full(x.size, diameter)).sum()
        cell_area = cells**2
        assert (gridded.siconc.values * cell_area).sum() == pytest.approx(total, rel=1e-12)
        grid = RegularGrid(
            float(gridded.x[0]), float(gridded.y[0]), cells, cells, gridded.x.size, gridded.y.size
        )
        own_disk = ice_area_fraction(x, y, diameter, 0.8, grid)[inner]
        assert spread < 0.25 * own_disk.std() / own_disk.mean()
        if kind == "square":
            assert own_disk.std() / own_disk.mean() > 0.04  # the lattice shows


def test_smoothing_keeps_the_ice_off_land_and_conserves_it() -> None:
    from floedem.analysis.gridding import smoothed_per_area
    from floedem.plotting import land_cells

    grid = RegularGrid.covering(0.0, 20e3, 0.0, 10e3, 1000.0)
    x, y = np.array([9.6e3, 3e3, np.nan, 50e3]), np.array([5e3, 5e3, 5e3, 5e3])
    area = np.array([1e6, 2e6, 1e6, 1e6])  # a NaN particle and one outside the grid: left out
    ring = np.array([[10e3, 0.0], [20e3, 0.0], [20e3, 10e3], [10e3, 10e3], [np.nan, np.nan]])
    land = land_cells(grid, ring[:, 0], ring[:, 1])
    assert land.sum() == 100  # the right half of the cells
    out = smoothed_per_area(x, y, area, grid, 3000.0, sea=~land)[0]
    assert not out[land].any()
    assert (out * grid.cell_area).sum() == pytest.approx(3e6, rel=1e-12)
    # the particle beside the coast keeps its whole area at sea, the other is unchanged
    free = smoothed_per_area(x, y, area, grid, 3000.0)[0]
    assert (free[land] > 0).any() and (free * grid.cell_area).sum() == pytest.approx(3e6)
    left = grid.x < 7e3
    np.testing.assert_allclose(out[:, left], free[:, left], rtol=1e-12)
    with pytest.raises(InputError, match="radius"):
        smoothed_per_area(x, y, area, grid, 0.0)
    with pytest.raises(InputError, match="amounts"):
        smoothed_per_area(x, y, area[:2], grid, 3000.0)
    with pytest.raises(InputError, match="sea"):
        smoothed_per_area(x, y, area, grid, 3000.0, sea=np.ones((2, 2), dtype=bool))
