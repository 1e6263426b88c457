"""A run's particle snapshots, read from its results folder into the API's payload.

The files are the solver's ``snapshots/snap_NNNN.npz`` (format: :mod:`worker.sph.snapshots`);
the payload adds the solid (grains or plate) the run's parameters describe, so that a plot can
draw it under the particles. A 3-D snapshot (``dimension = 3`` in the file) adds ``z`` (and
``vz``) and carries its solid itself: the spheres of the pack, or the channel's plates.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from backend.settings import Settings
from worker.models.points import fixed_subset
from worker.sph.config import SPHConfig
from worker.sph.geometry import solid_layout

#: Per-particle columns always sent, and the velocity columns sent when asked for.
FIELDS = ("x", "y", "kind", "c_ratio", "speed")
VELOCITY_FIELDS = ("vx", "vy")
FIELDS_3D = ("x", "y", "z", "kind", "c_ratio", "speed")
VELOCITY_FIELDS_3D = ("vx", "vy", "vz")


class SnapshotFileMissing(FileNotFoundError):
    """A snapshot the database lists whose file is not in the results folder."""


def snapshot_path(settings: Settings, results_path: str, file: str) -> Path:
    """Where a run's snapshot file lies: the results root, the run's folder, the file."""
    return settings.results_path / results_path / file


def solid(parameters: dict[str, Any]) -> dict[str, Any] | None:
    """The solid of a run, as :func:`worker.sph.geometry.solid_layout` gives it, in metres;
    None when the stored parameters no longer make a configuration."""
    try:
        cfg = SPHConfig.from_dict(parameters)
        layout = solid_layout(cfg)
    except (TypeError, ValueError):
        return None
    return {"geometry": layout.geometry, "grains": [asdict(g) for g in layout.grains],
            "plates": [asdict(p) for p in layout.plates]}


def solid_3d(z: Any) -> dict[str, Any]:
    """The solid a 3-D snapshot file carries: its pack's spheres, or the channel's two plates
    (normal to y, each spanning x and z)."""
    centres, radii = z["sphere_centres"], z["sphere_radii"]
    if radii.size:
        return {"geometry": "pack", "grains": [], "plates": [], "spheres": [
            {"x": float(c[0]), "y": float(c[1]), "z": float(c[2]), "radius": float(r)}
            for c, r in zip(centres, radii)]}
    Ly, gap = float(z["Ly"]), float(z["channel_gap"])
    y0 = 0.5 * (Ly - gap)   # geometry3d.channel_geometry: one plate's depth below the gap
    return {"geometry": "channel", "grains": [], "spheres": [],
            "plates": [{"y_low": 0.0, "y_high": y0}, {"y_low": y0 + gap, "y_high": Ly}]}


def read_snapshot(path: Path, index: int, parameters: dict[str, Any], *, max_particles: int = 0,
                  velocity: bool = False) -> dict[str, Any]:
    """The payload of one snapshot: times, domain, the solid, and the per-particle columns
    (float32, ``kind`` int8) of at most ``max_particles`` (a fixed subset, 0: all).

    Raises :class:`SnapshotFileMissing` when the file is not there."""
    if not path.is_file():
        raise SnapshotFileMissing(path)
    with np.load(path) as z:
        three_d = "dimension" in z.files and int(z["dimension"]) == 3
        names = ([*FIELDS_3D, *(VELOCITY_FIELDS_3D if velocity else ())] if three_d
                 else [*FIELDS, *(VELOCITY_FIELDS if velocity else ())])
        n = int(z["kind"].size)
        keep = fixed_subset(n, max_particles, seed=index)
        fields = {k: z[k][keep] for k in names}
        t_star = float(z["t_dimensionless"]) if "t_dimensionless" in z.files else float("nan")
        body = {"index": index, "t": float(z["t"]),
                "t_dimensionless": t_star if np.isfinite(t_star) else None,
                "Lx": float(z["Lx"]), "Ly": float(z["Ly"]),
                "n_total": n, "n_returned": int(fields["x"].size),
                "dimension": 3 if three_d else 2}
        if three_d:
            body["Lz"] = float(z["Lz"])
            body["dx"] = float(z["dx"])
            body["solid"] = solid_3d(z)
    if not three_d:
        body["solid"] = solid(parameters)
    body["fields"] = {k: (v.astype(np.float32) if v.dtype.kind == "f" else v.astype(np.int8))
                      for k, v in fields.items()}
    return body
