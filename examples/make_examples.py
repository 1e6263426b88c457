"""Write SYNTHETIC slim-tube pressure logs in several lab export styles (seeded, deterministic).

The permeability history is the repaired slim-tube closed form of physics.md section 3, eq. (21):

    Kbar/K_init = 1 / (1 + beta + beta tau / (2 alpha T) * [lncosh(alpha (2t/tau - 1))
                                                            - lncosh(alpha (2(t - T)/tau - 1))])
    beta = (K_init/K_fin - 1) / 2,  T = V_pore / q

on the paper's tube (18.3 m, 6.2 mm ID, porosity 0.27, K_init 4.93e-12 m2); the pressure drop
is Darcy's dP = q mu L / (A K) plus noise. None of these files is a measurement.

Run: ``PYTHONPATH=. python examples/make_examples.py`` (rewrites examples/*.csv|tsv|txt).
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

from backend.ingest.units import PSI_PA
from backend.ingest.viscosity import blend

HERE = Path(__file__).resolve().parent
L_M = 18.3
D_M = 6.2e-3
AREA_M2 = math.pi / 4 * D_M**2
POROSITY = 0.27
V_PORE_M3 = POROSITY * AREA_M2 * L_M
K_INIT_M2 = 4.93e-12
K_RATIO_FINAL = 0.3
TAU_S = 3 * 3600.0
ALPHA = 3.0
BANNER = "SYNTHETIC data from examples/make_examples.py (slim-tube model eq. 21 + noise), not a measurement"


def lncosh(x: np.ndarray) -> np.ndarray:
    """ln cosh x without overflow."""
    a = np.abs(x)
    return a + np.log1p(np.exp(-2 * a)) - math.log(2)


def k_ratio(t_s: np.ndarray, front_time_s: float) -> np.ndarray:
    """Kbar / K_init of the slim tube at times t (closed form (21), repaired)."""
    beta = (1 / K_RATIO_FINAL - 1) / 2
    bracket = lncosh(ALPHA * (2 * t_s / TAU_S - 1)) - lncosh(ALPHA * (2 * (t_s - front_time_s) / TAU_S - 1))
    return 1 / (1 + beta + beta * TAU_S / (2 * ALPHA * front_time_s) * bracket)


def darcy_dp(t_s: np.ndarray, q_m3_s: np.ndarray, mu_pa_s: float, rng: np.random.Generator) -> np.ndarray:
    """Noisy pressure drop (Pa) for the model permeability at the first rate's front time."""
    k = K_INIT_M2 * k_ratio(t_s, V_PORE_M3 / q_m3_s[0])
    dp = q_m3_s * mu_pa_s * L_M / (AREA_M2 * k)
    return dp * (1 + 0.003 * rng.standard_normal(t_s.size))


def example_1(rng: np.random.Generator) -> None:
    """Plain CSV: elapsed minutes, inlet + outlet psi, `key: value` metadata block."""
    t = np.arange(0, 12 * 3600 + 1, 120.0)
    q = np.full(t.size, 60e-6 / 3600)
    dp = darcy_dp(t, q, 1.2e-3, rng)
    p_out = 500 * PSI_PA + 0.5 * PSI_PA * rng.standard_normal(t.size)
    p_in = p_out + dp
    lines = [
        f"# {BANNER}",
        "Sample: Synthetic run 1 (plain CSV)",
        "Date: 2024-03-05",
        "Rate: 60 cm3/h",
        "Viscosity: 1.2 cP",
        "Temperature: 90 C",
        "Tube length: 18.3 m",
        "Tube ID: 6.2 mm",
        "Porosity: 0.27",
        "",
        "Time (min),Inlet Pressure (psi),Outlet Pressure (psi)",
    ]
    lines += [f"{ti / 60:.0f},{pi / PSI_PA:.2f},{po / PSI_PA:.2f}" for ti, pi, po in zip(t, p_in, p_out)]
    (HERE / "synthetic_1_plain_minutes_psi.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def example_2(rng: np.random.Generator) -> None:
    """European export: semicolons, decimal commas, bar, dd.mm.yyyy timestamps over midnight, dP column,
    cp1252."""
    t = np.arange(0, 16 * 3600 + 1, 120.0)
    q = np.full(t.size, 30e-6 / 3600)
    dp = darcy_dp(t, q, 2.0e-3, rng)
    p_in = dp + 35e5 + 0.02e5 * rng.standard_normal(t.size)
    start = datetime(2024, 3, 5, 22, 0, 0)

    def dec(x: float, n: int) -> str:
        return f"{x:.{n}f}".replace(".", ",")

    lines = [
        f"# {BANNER}",
        "Sample;Synthetic run 2 (semicolon, decimal comma)",
        "Rate;30 cm3/h",
        "Viscosity;2,0 cP",
        "Temperature;90 °C",
        "Porosity;27 %",
        ";;",
        "Date Time;dP (bar);P_in (bar);Bemerkung",
    ]
    for ti, d, pi in zip(t, dp, p_in):
        stamp = (start + timedelta(seconds=float(ti))).strftime("%d.%m.%Y %H:%M:%S")
        lines.append(f"{stamp};{dec(d / 1e5, 4)};{dec(pi / 1e5, 3)};")
    (HERE / "synthetic_2_semicolon_decimal_comma_bar.csv").write_bytes(
        ("\r\n".join(lines) + "\r\n").encode("cp1252"))


def example_3(rng: np.random.Generator) -> None:
    """Tab-delimited, UTF-16 with BOM: hours, kPa, rate column in mL/min with a step, a logging gap;
    Refutas metadata."""
    t = np.arange(0, 12 * 3600 + 1, 120.0)
    t = t[(t < 9 * 3600) | (t >= 9 * 3600 + 1200)]
    q = np.where(t < 6 * 3600, 1.0e-6 / 60, 1.5e-6 / 60)
    mu, _ = blend(5.0e-3, 0.25e-3, 0.4, basis="volume", rule="refutas")
    dp = darcy_dp(t, q, mu, rng)
    p_out = 3000e3 + 2e3 * rng.standard_normal(t.size)
    p_in = p_out + dp
    lines = [
        f"# {BANNER}",
        "Sample=Synthetic run 3 (tab, hours, kPa, rate column)",
        "Oil viscosity=5.0 cP",
        "Heptane viscosity=0.25 cP",
        "Heptane fraction=40 vol%",
        "Viscosity rule=refutas",
        "Temperature=90 C",
        "",
        "Elapsed (h)\tP_in (kPa)\tP_out (kPa)\tRate (mL/min)",
    ]
    lines += [
        f"{ti / 3600:.4f}\t{pi / 1e3:.2f}\t{po / 1e3:.2f}\t{qi * 6e7:.3f}"
        for ti, pi, po, qi in zip(t, p_in, p_out, q)
    ]
    (HERE / "synthetic_3_tab_hours_kpa_rate.tsv").write_bytes(("\n".join(lines) + "\n").encode("utf-16"))


def example_4(rng: np.random.Generator) -> None:
    """UTF-8 with BOM, `[unit]` brackets, MPa, ISO 'T' timestamps, cm3/h rate column, trailing empty
    column."""
    t = np.arange(0, 10 * 3600 + 1, 120.0)
    q = np.full(t.size, 90e-6 / 3600)
    dp = darcy_dp(t, q, 1.0e-3, rng)
    p_out = 5.0e6 + 5e3 * rng.standard_normal(t.size)
    p_in = p_out + dp
    start = datetime(2024, 6, 1, 8, 30, 0)
    lines = [
        f"// {BANNER}",
        "Sample,Synthetic run 4 (MPa, brackets)",
        "Viscosity,1.0 mPa s",
        "Tube length,18.3 m",
        "Notes,synthetic; generated",
        "Timestamp,P_in [MPa],P_out [MPa],Q [cm3/h],Oven T [C],",
    ]
    for i, (ti, pi, po, qi) in enumerate(zip(t, p_in, p_out, q)):
        if i == 50:
            lines.append("# pump refilled (comment line inside the table)")
        stamp = (start + timedelta(seconds=float(ti))).strftime("%Y-%m-%dT%H:%M:%S")
        lines.append(f"{stamp},{pi / 1e6:.4f},{po / 1e6:.4f},{qi * 3.6e9:.1f},90.0,")
    (HERE / "synthetic_4_mpa_brackets_iso.txt").write_bytes(("\n".join(lines) + "\n").encode("utf-8-sig"))


def main() -> None:
    """Write all examples."""
    rng = np.random.default_rng(20240305)
    for make in (example_1, example_2, example_3, example_4):
        make(rng)


if __name__ == "__main__":
    main()
