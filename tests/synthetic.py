"""Synthetic slim-tube logs with known truth, written the way a lab export looks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worker.models import slim_tube

PA_PER_PSI = 6894.757293168


@dataclass(frozen=True)
class SyntheticTruth:
    k0_m2: float
    k_fin_ratio: float
    tau_s: float
    T_s: float
    rate_m3_s: float
    viscosity_pa_s: float
    length_m: float
    area_m2: float
    pore_volume_m3: float


def slim_tube_log(
    *, n_points: int = 300, step_min: float = 2.0, k_fin_ratio: float = 0.3,
    tau_s: float = 3000.0, rate_cm3_h: float = 60.0, viscosity_cp: float = 1.0,
    k0_m2: float = 4.93e-12, noise: float = 0.0, seed: int = 0,
    back_pressure_psi: float = 1000.0,
) -> tuple[bytes, SyntheticTruth]:
    """A comma-delimited log, minutes and psi, of the paper's tube following model (21)."""
    length, diameter, porosity = 18.3, 6.2e-3, 0.27
    area = math.pi / 4 * diameter**2
    pore_volume = porosity * area * length
    rate = rate_cm3_h * 1e-6 / 3600
    mu = viscosity_cp * 1e-3
    transit = pore_volume / rate
    t = np.arange(n_points) * step_min * 60.0
    k_ratio = slim_tube(t, k_fin_ratio, tau_s, transit)
    dp = rate * mu * length / (area * k0_m2 * k_ratio)
    rng = np.random.default_rng(seed)
    dp = dp * (1.0 + noise * rng.standard_normal(n_points))
    p_out = np.full(n_points, back_pressure_psi)
    p_in = p_out + dp / PA_PER_PSI
    lines = ["# SYNTHETIC slim-tube log for tests (model (21)); not measured data",
             "Time (min),Inlet Pressure (psi),Outlet Pressure (psi)"]
    lines += [f"{a:.3f},{b:.5f},{c:.3f}" for a, b, c in zip(t / 60, p_in, p_out)]
    truth = SyntheticTruth(k0_m2, k_fin_ratio, tau_s, transit, rate, mu, length, area,
                           pore_volume)
    return ("\n".join(lines) + "\n").encode(), truth


def metadata_for(truth: SyntheticTruth, name: str = "synthetic run") -> dict:
    return {"name": name, "rate_m3_s": truth.rate_m3_s, "viscosity_pa_s": truth.viscosity_pa_s}
