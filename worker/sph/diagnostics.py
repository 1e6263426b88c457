"""Diagnostics the time loop calls: the permeability series (12, 13) and run statistics.

Darcy velocity (12) is taken as the superficial velocity ``u = sum_i v_i w_i / A`` over the
pore particles (fluid and deposits, the latter at rest), ``A`` the domain area; this is the
paper's ``phi sum v w / sum w`` with ``phi`` the discrete pore fraction ``sum w / A``, so the
lattice's porosity error does not enter ``K`` twice. Permeability (13): ``K = u_x mu / (rho0 g)``
with ``g`` the body force applied in the sampled step (constant-rate runs adjust it).

Columns: the fixed :data:`SERIES_COLUMNS`, then ``g`` (applied body force), ``tracking_error``
(``u / U - 1`` for constant-rate runs, NaN otherwise), ``t_dimensionless`` (``t U / S``, ``U``
the target or, for constant-force runs, the Darcy velocity at injection start), and one
``deposits_cell_k`` per grain along the flow (deposits with ``k S <= x < (k + 1) S``) so the
cell-by-cell onset of the paper's Figure 5 can be read off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID

SERIES_COLUMNS = ("t", "K", "K_ratio", "deposits", "mean_speed", "max_density_error", "mach",
                  "fluid_mass")
DRIVE_COLUMNS = ("g", "tracking_error", "t_dimensionless")


def series_columns(n_cells: int) -> tuple[str, ...]:
    """All columns of a run's series: fixed, drive, and one deposit count per cell."""
    return SERIES_COLUMNS + DRIVE_COLUMNS + tuple(f"deposits_cell_{k}" for k in range(n_cells))


def ordered_columns(names: set[str] | list[str]) -> list[str]:
    """Stored column names in the solver's order (cells numerically, unknown ones last)."""
    names = set(names)
    n_cells = sum(1 for n in names if n.startswith("deposits_cell_"))
    known = [c for c in series_columns(n_cells) if c in names]
    return known + sorted(names - set(known))


@njit(cache=True)
def _moments(vx, vy, rho, mass, kind, rho0):
    sx = 0.0
    sp = 0.0
    smax = 0.0
    derr = 0.0
    mass_pore = 0.0
    nf = 0
    nd = 0
    for i in range(vx.size):
        k = kind[i]
        if k == KIND_FLUID:
            sx += vx[i] * mass[i] / rho[i]
            sp2 = vx[i] * vx[i] + vy[i] * vy[i]
            sp += math.sqrt(sp2)
            smax = max(smax, sp2)
            e = abs(rho[i] / rho0 - 1.0)
            derr = max(derr, e)
            nf += 1
            mass_pore += mass[i]
        elif k == KIND_DEPOSIT:
            nd += 1
            mass_pore += mass[i]
    return sx, sp, math.sqrt(smax), derr, nf, nd, mass_pore


@njit(cache=True)
def superficial_velocity(vx, rho, mass, kind, area):
    """``u = sum_fluid v_x m / rho / A``: the Darcy velocity (12) the drive controls."""
    sx = 0.0
    for i in range(vx.size):
        if kind[i] == KIND_FLUID:
            sx += vx[i] * mass[i] / rho[i]
    return sx / area


@njit(cache=True)
def _deposits_per_cell(x, kind, cell_length, counts):
    counts[:] = 0.0
    n_cells = counts.size
    for i in range(x.size):
        if kind[i] == KIND_DEPOSIT:
            k = min(int(x[i] / cell_length), n_cells - 1)
            counts[k] += 1.0


class SeriesRecorder:
    """Samples the columns of :func:`series_columns` (see the module docstring)."""

    def __init__(self, mu: float, rho0: float, c: float, area: float, *,
                 cell_length: float, n_cells: int, U_target: float | None = None) -> None:
        self.mu, self.rho0, self.c, self.area = mu, rho0, c, area
        self.cell_length, self.n_cells = cell_length, n_cells
        self.columns = series_columns(n_cells)
        self.rows: list[tuple[float, ...]] = []
        self.K_init: float | None = None
        self.U_init: float | None = None
        self.U_target = U_target
        self._counts = np.zeros(n_cells)

    @property
    def U_ref(self) -> float | None:
        """Velocity of the dimensionless time: the target, else the Darcy velocity at K_init."""
        return self.U_target if self.U_target is not None else self.U_init

    def permeability(self, state, g: float) -> float:
        u = superficial_velocity(state.vx, state.rho, state.mass, state.kind, self.area)
        return u * self.mu / (self.rho0 * g) if g != 0 else 0.0

    def set_k_init(self, state, g: float) -> None:
        k = self.permeability(state, g)
        if k != 0.0:
            self.K_init = k
            self.U_init = superficial_velocity(state.vx, state.rho, state.mass, state.kind,
                                               self.area)

    def sample(self, t: float, state, g: float, tracking_error: float) -> tuple[float, ...]:
        sx, sp, smax, derr, nf, nd, mp = _moments(state.vx, state.vy, state.rho, state.mass,
                                                   state.kind, self.rho0)
        K = sx / self.area * self.mu / (self.rho0 * g) if g != 0 else 0.0
        ratio = K / self.K_init if self.K_init else float("nan")
        u_ref = self.U_ref
        t_star = t * u_ref / self.cell_length if u_ref else float("nan")
        _deposits_per_cell(state.x, state.kind, self.cell_length, self._counts)
        row = (t, K, ratio, float(nd), sp / max(nf, 1), derr, smax / self.c, mp,
               g, tracking_error, t_star, *self._counts.tolist())
        self.rows.append(row)
        return row

    def as_array(self) -> np.ndarray:
        return np.array(self.rows, dtype=float).reshape(-1, len(self.columns))

    def as_dict(self) -> dict[str, np.ndarray]:
        arr = self.as_array()
        return {c: arr[:, k] for k, c in enumerate(self.columns)}

    def load(self, arr: np.ndarray, K_init: float | None, U_init: float | None) -> None:
        width = len(self.columns)
        arr = np.asarray(arr, dtype=float)
        if arr.ndim == 2 and 0 < arr.shape[1] < width:   # a checkpoint from before a column
            arr = np.hstack([arr, np.full((arr.shape[0], width - arr.shape[1]), np.nan)])
        self.rows = [tuple(float(v) for v in r) for r in arr.reshape(-1, width)]
        self.K_init = K_init
        self.U_init = U_init


#: Columns a paired run's series takes the larger member's value of (the rest: the mean).
MAXIMUM_COLUMNS = ("max_density_error", "mach")


class SeriesMean:
    """A paired run's series (``SPHConfig.lattice_pair``): its two lattices' samples, row by
    row (both step in lock-step, so their rows share ``t``), averaged; the maxima of
    :data:`MAXIMUM_COLUMNS`; ``K_ratio`` from the mean ``K`` and the mean ``K_init``; and one
    column more, ``K_half_difference``, ``|K_a - K_b| / 2``, the phase error left between the
    lattices (docs/sph-validation.md, "The lattice pair")."""

    def __init__(self, a: SeriesRecorder, b: SeriesRecorder) -> None:
        self.members = (a, b)
        self.columns = a.columns + ("K_half_difference",)
        self.n_cells = a.n_cells
        self.cell_length = a.cell_length
        self._maximum = [a.columns.index(c) for c in MAXIMUM_COLUMNS]
        self._K, self._ratio = a.columns.index("K"), a.columns.index("K_ratio")
        # The mean rows so far, extended as the members sample (steady mode asks at every
        # sample), and the members' row lists they came from: a reload starts them afresh.
        self._done = np.empty((0, len(self.columns)))
        self._made_from: tuple[list, list] = (a.rows, b.rows)

    @property
    def K_init(self) -> float | None:
        a, b = (m.K_init for m in self.members)
        return None if a is None or b is None else 0.5 * (a + b)

    @property
    def U_init(self) -> float | None:
        a, b = (m.U_init for m in self.members)
        return None if a is None or b is None else 0.5 * (a + b)

    @property
    def U_ref(self) -> float | None:
        return self.members[0].U_target if self.members[0].U_target is not None else self.U_init

    def as_array(self) -> np.ndarray:
        a, b = self.members
        if self._made_from[0] is not a.rows or self._made_from[1] is not b.rows:
            self._done = np.empty((0, len(self.columns)))
            self._made_from = (a.rows, b.rows)
        start, n = self._done.shape[0], min(len(a.rows), len(b.rows))
        if n > start:
            self._done = np.vstack([self._done, self._mean_of(a.rows[start:n], b.rows[start:n])])
        out = self._done.copy()
        k_init = self.K_init           # K_ratio: set once the spin-up ends, for all rows
        out[:, self._ratio] = out[:, self._K] / k_init if k_init else np.nan
        return out

    def _mean_of(self, rows_a: list, rows_b: list) -> np.ndarray:
        width = len(self.members[0].columns)
        a = np.array(rows_a, dtype=float).reshape(-1, width)
        b = np.array(rows_b, dtype=float).reshape(-1, width)
        mean = 0.5 * (a + b)
        mean[:, self._maximum] = np.maximum(a[:, self._maximum], b[:, self._maximum])
        half = 0.5 * np.abs(a[:, self._K] - b[:, self._K])
        return np.hstack([mean, half[:, None]])

    def as_dict(self) -> dict[str, np.ndarray]:
        arr = self.as_array()
        return {c: arr[:, k] for k, c in enumerate(self.columns)}
