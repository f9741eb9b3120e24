"""Ice blown onshore against a jagged coast with islands never crosses a wall."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from floedem import Model, UniformField
from floedem.setup.geography import Coastline
from floedem.setup.initial_ice import ice_in_polygon

D = 500.0
BOX = (0.0, 0.0, 16e3, 12e3)


def jagged_land(rng: np.random.Generator) -> shapely.Geometry:
    """Land north of a jagged shore near y = 9 km, and two jagged islands."""
    xs = np.arange(-1e3, 17e3 + 1, 250.0)
    shore = np.column_stack([xs, 9e3 + rng.uniform(-400.0, 400.0, xs.size)])
    land = Polygon([*shore, (17e3, 14e3), (-1e3, 14e3)])
    for cx, cy, r in [(5e3, 6.2e3, 900.0), (11e3, 6.8e3, 700.0)]:
        phi = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        rho = r * rng.uniform(0.6, 1.0, phi.size)
        land = land.union(
            Polygon(np.column_stack([cx + rho * np.cos(phi), cy + rho * np.sin(phi)]))
        )
    return land


def test_no_particle_crosses_the_coast(rng: np.random.Generator) -> None:
    coast = Coastline(jagged_land(rng))
    walls, opens = coast.boundaries(BOX, open_sides=())
    assert not opens and walls.count > 100
    state = ice_in_polygon(box(0.0, 2.5e3, 16e3, 8.5e3), D, 0.9, 0.3, coastline=coast, walls=walls)
    state.velocity[:, 1] = 0.5  # onshore, and the wind keeps pushing
    model = Model(state, walls=walls, wind=UniformField(5.0, 25.0))
    dt = model.time_step_limits().automatic
    lines = coast.wall_lines(BOX)
    sea = coast.sea_polygon(BOX)
    start_y = state.position[:, 1].copy()
    for _ in range(25):
        model.step(40, dt)
        x, y = model.state.position.T
        assert shapely.contains_xy(sea, x, y).all()  # every centre on the sea side
    moved = model.state.position[:, 1] - start_y
    gap = shapely.distance(shapely.points(model.state.position), lines)
    assert moved.max() > 0.3 * D  # the ice did move onshore ...
    assert (gap < 0.5 * D).sum() > 20  # ... and presses on the coast and the islands
