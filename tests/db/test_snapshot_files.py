"""A stored snapshot file read into the API's payload: the particle columns as written, a
fixed subset when asked, and the solid of the run's geometry."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from backend.db.snapshot_files import SnapshotFileMissing, read_snapshot
from worker.sph.config import SPHConfig
from worker.sph.geometry import build_geometry
from worker.sph.kernel import KIND_FLUID, KIND_WALL
from worker.sph.snapshots import write_snapshot

CFG = SPHConfig(D=2.0e-4, S=2.5e-4, nx=2, ny=1, dx=2.5e-4 / 24)


@pytest.fixture
def stored(tmp_path):
    g = build_geometry(CFG)
    rng = np.random.default_rng(1)
    n = g.n_total
    state = SimpleNamespace(x=g.x, y=g.y, kind=g.kind, vx=rng.normal(size=n),
                            vy=rng.normal(size=n), C=rng.random(n), P=rng.random(n))
    path = tmp_path / "snapshots" / "snap_0003.npz"
    write_snapshot(path, 1.5e-3, state, 2.0, g.Lx, g.Ly, t_dimensionless=0.25)
    return g, state, path


def test_the_payload_carries_the_particles_and_the_grains_of_the_geometry(stored) -> None:
    g, state, path = stored
    body = read_snapshot(path, 3, dataclasses.asdict(CFG), velocity=True)
    assert (body["index"], body["t"], body["t_dimensionless"]) == (3, 1.5e-3, 0.25)
    assert (body["Lx"], body["Ly"]) == (g.Lx, g.Ly)
    assert body["n_total"] == body["n_returned"] == g.n_total
    fields = body["fields"]
    assert list(fields) == ["x", "y", "kind", "c_ratio", "speed", "vx", "vy"]
    np.testing.assert_array_equal(fields["x"], g.x.astype(np.float32))
    np.testing.assert_array_equal(fields["kind"], g.kind)
    assert fields["kind"].dtype == np.int8 and fields["c_ratio"].dtype == np.float32
    np.testing.assert_allclose(fields["c_ratio"], state.C / 2.0, rtol=1e-6)

    solid = body["solid"]
    assert solid["geometry"] == "array" and solid["plates"] == []
    assert [set(grain) for grain in solid["grains"]] == [{"x", "y", "radius"}] * 2
    centres = np.array([(grain["x"], grain["y"]) for grain in solid["grains"]])
    np.testing.assert_allclose(centres, [(CFG.S / 2, CFG.S / 2), (1.5 * CFG.S, CFG.S / 2)])
    radius = np.array([grain["radius"] for grain in solid["grains"]])
    inside = (np.hypot(g.x[:, None] - centres[:, 0], g.y[:, None] - centres[:, 1])
              <= radius).any(axis=1)
    assert inside[g.kind == KIND_WALL].all() and not inside[g.kind == KIND_FLUID].any()


def test_a_subset_without_velocities(stored) -> None:
    g, _, path = stored
    body = read_snapshot(path, 3, dataclasses.asdict(CFG), max_particles=50)
    assert body["n_total"] == g.n_total and body["n_returned"] == 50
    assert list(body["fields"]) == ["x", "y", "kind", "c_ratio", "speed"]
    again = read_snapshot(path, 3, dataclasses.asdict(CFG), max_particles=50)
    np.testing.assert_array_equal(body["fields"]["x"], again["fields"]["x"])


def test_parameters_that_make_no_geometry_give_no_solid(stored) -> None:
    _, _, path = stored
    assert read_snapshot(path, 3, {"not_a_field": 1})["solid"] is None


def test_a_missing_file_is_named(tmp_path) -> None:
    with pytest.raises(SnapshotFileMissing):
        read_snapshot(tmp_path / "snap_0000.npz", 0, dataclasses.asdict(CFG))
