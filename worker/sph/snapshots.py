"""Snapshot and series files.

Snapshot ``snapshots/snap_NNNN.npz`` (compressed NumPy archive), one per requested time:

    t         float, injection time (s)
    x, y      float64[N], positions (m), domain [0, Lx) x [0, Ly)
    kind      int8[N], 0 fluid, 1 wall, 2 deposit
    vx, vy    float64[N], velocity (m/s); speed = hypot(vx, vy)
    speed     float64[N]
    c_ratio   float64[N], C / C_in
    pressure  float64[N], modified pressure (Pa); solids carry the Neumann extrapolation
    Lx, Ly    float, domain size

Series ``series.csv`` (header line, then one row per sample) and ``series.npz`` (key
``series``, columns as ``columns``): t (injection time, negative during spin-up), K (m2),
K_ratio = K / K_init (K_init: K when injection starts; NaN before), deposits (count),
mean_speed (m/s, fluid), max_density_error (max |rho/rho0 - 1|), mach (max speed / c),
fluid_mass (kg per m of depth, fluid plus deposits), then the drive columns and per-cell
deposit counts of :func:`worker.sph.diagnostics.series_columns`. Snapshots also carry
``t_dimensionless`` (``t U / S``).

3-D snapshot (:func:`write_snapshot_3d`, same name pattern): ``dimension = 3``, ``t``, ``x, y,
z``, ``kind``, ``vx, vy, vz``, ``speed``, ``c_ratio`` (``C / C_in``; zeros in a run without deposition),
``pressure``, ``Lx, Ly, Lz``, ``dx`` (the lattice spacing), and the solid: ``sphere_centres``
(n x 3, m) and ``sphere_radii`` of a pack (empty for the channel), ``channel_gap`` (0 for a
pack).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from worker.sph.diagnostics import SERIES_COLUMNS


def write_snapshot(path: Path, t: float, state, C_in: float, Lx: float, Ly: float, *,
                   t_dimensionless: float = float("nan")) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    speed = np.hypot(state.vx, state.vy)
    np.savez_compressed(path, t=t, t_dimensionless=t_dimensionless, x=state.x, y=state.y,
                        kind=state.kind, vx=state.vx, vy=state.vy, speed=speed,
                        c_ratio=state.C / C_in, pressure=state.P, Lx=Lx, Ly=Ly)


def write_snapshot_3d(path: Path, t: float, state, geom, *, C_in: float = 1.0) -> None:
    """A 3-D run's particles and its solid (the format in the module docstring)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    speed = np.sqrt(state.vx ** 2 + state.vy ** 2 + state.vz ** 2)
    c_ratio = state.C / C_in
    pack = geom.pack
    centres = pack.centres if pack is not None else np.zeros((0, 3))
    radii = pack.radii if pack is not None else np.zeros(0)
    np.savez_compressed(path, dimension=3, t=t, x=state.x, y=state.y, z=state.z,
                        kind=state.kind, vx=state.vx, vy=state.vy, vz=state.vz, speed=speed,
                        c_ratio=c_ratio, pressure=state.P, Lx=geom.Lx, Ly=geom.Ly, Lz=geom.Lz,
                        dx=geom.dx,
                        sphere_centres=centres, sphere_radii=radii, channel_gap=geom.gap)


def write_series(out_dir: Path, series: np.ndarray,
                 columns: tuple[str, ...] = SERIES_COLUMNS) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out_dir / "series.npz", series=series, columns=np.array(columns))
    np.savetxt(out_dir / "series.csv", series, delimiter=",", header=",".join(columns),
               comments="", fmt="%.10g")


def read_series(out_dir: Path) -> dict[str, np.ndarray]:
    with np.load(Path(out_dir) / "series.npz") as z:
        arr = z["series"]
        cols = [str(c) for c in z["columns"]]
    return {c: arr[:, k] for k, c in enumerate(cols)}
