"""Diagnostics the time loop calls: the permeability series (12, 13) and run statistics.

Darcy velocity (12) is taken as the superficial velocity ``u = sum_i v_i w_i / A`` over the
pore particles (fluid and deposits, the latter at rest), ``A`` the domain area; this is the
paper's ``phi sum v w / sum w`` with ``phi`` the discrete pore fraction ``sum w / A``, so the
lattice's porosity error does not enter ``K`` twice. Permeability (13): ``K = u_x mu / (rho0 g)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID

SERIES_COLUMNS = ("t", "K", "K_ratio", "deposits", "mean_speed", "max_density_error", "mach",
                  "fluid_mass")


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


class SeriesRecorder:
    """Samples (t, K, K/K_init, deposits, mean speed, max |rho/rho0 - 1|, Mach, pore mass)."""

    def __init__(self, mu: float, rho0: float, g: float, c: float, area: float) -> None:
        self.mu, self.rho0, self.g, self.c, self.area = mu, rho0, g, c, area
        self.rows: list[tuple[float, ...]] = []
        self.K_init: float | None = None

    def permeability(self, state) -> float:
        sx, *_ = _moments(state.vx, state.vy, state.rho, state.mass, state.kind, self.rho0)
        return sx / self.area * self.mu / (self.rho0 * self.g) if self.g != 0 else 0.0

    def sample(self, t: float, state) -> tuple[float, ...]:
        sx, sp, smax, derr, nf, nd, mp = _moments(state.vx, state.vy, state.rho, state.mass,
                                                   state.kind, self.rho0)
        K = sx / self.area * self.mu / (self.rho0 * self.g) if self.g != 0 else 0.0
        ratio = K / self.K_init if self.K_init else float("nan")
        row = (t, K, ratio, float(nd), sp / max(nf, 1), derr, smax / self.c, mp)
        self.rows.append(row)
        return row

    def as_array(self) -> np.ndarray:
        return np.array(self.rows, dtype=float).reshape(-1, len(SERIES_COLUMNS))

    def load(self, arr: np.ndarray, K_init: float | None) -> None:
        self.rows = [tuple(float(v) for v in r) for r in np.asarray(arr).reshape(-1, len(SERIES_COLUMNS))]
        self.K_init = K_init
