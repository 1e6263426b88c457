"""The solid layout (grains of an array, plate of a channel) is where the particle geometry
puts its solid: the signed distance of every particle is its distance to the layout."""

from __future__ import annotations

import numpy as np
import pytest

from worker.sph.config import SPHConfig
from worker.sph.geometry import build_geometry, signed_distance, solid_layout
from worker.sph.kernel import KIND_FLUID, KIND_WALL


@pytest.mark.parametrize(("D", "S", "nx", "ny"), [(2.0e-4, 2.5e-4, 2, 1), (1.0e-4, 2.5e-4, 2, 3)])
def test_the_grains_are_the_arrays_solid(D, S, nx, ny) -> None:
    cfg = SPHConfig(D=D, S=S, nx=nx, ny=ny, dx=S / 24)
    g = build_geometry(cfg)
    layout = solid_layout(cfg)
    assert layout.geometry == "array" and layout.plates == []
    assert (layout.Lx, layout.Ly) == (g.Lx, g.Ly)
    assert len(layout.grains) == nx * ny
    centres = np.array([(grain.x, grain.y) for grain in layout.grains])
    radii = np.array([grain.radius for grain in layout.grains])
    np.testing.assert_allclose(radii, D / 2)
    distance = np.hypot(g.x[:, None] - centres[None, :, 0], g.y[:, None] - centres[None, :, 1])
    to_surface = (distance - radii[None, :]).min(axis=1)
    sd = np.array([signed_distance(a, b, g.gtype, g.gparams) for a, b in zip(g.x, g.y)])
    np.testing.assert_allclose(to_surface, sd, atol=1e-15)
    assert (to_surface[g.kind == KIND_WALL] <= 0).all()
    assert (to_surface[g.kind == KIND_FLUID] > 0).all()


def test_the_plate_is_the_channels_solid() -> None:
    cfg = SPHConfig(geometry="channel", channel_width=1e-4, channel_length=5e-5, dx=1e-4 / 20)
    g = build_geometry(cfg)
    layout = solid_layout(cfg)
    assert layout.geometry == "channel" and layout.grains == []
    assert (layout.Lx, layout.Ly) == (g.Lx, g.Ly)
    (plate,) = layout.plates
    assert plate.y_low == cfg.channel_width and plate.y_high == g.Ly
    walls, fluid = g.y[g.kind == KIND_WALL], g.y[g.kind == KIND_FLUID]
    assert ((walls >= plate.y_low) & (walls < plate.y_high)).all()
    assert ((fluid > 0) & (fluid < plate.y_low)).all()
