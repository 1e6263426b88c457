"""Deposition resolved along the tube: deep-bed filtration and Wang and Civan (2001).

Both models share one solver of the suspended-asphaltene mass balance and the deposit kinetics
on ``0 <= x <= L``, written on the pore-volume clock ``tau`` (pore volumes injected since onset)
and the scaled position ``xi = x / L``::

    d(phi C)/d tau + phi0 dC/d xi = -dE/d tau,        C(xi=0, tau>0) = c_in,  C(., 0) = 0
    phi = phi0 - E_s - E_p,        E = E_s + E_p  (deposit volume per bulk volume)

(the dimensional ``d(phi C)/dt + u dC/dx = -dE/dt`` with ``t = tau t_PV``, ``t_PV = phi0 L/u``).
Deposit kinetics, per unit time ``t`` (converted to ``tau`` by the solver):

- deep-bed filtration: ``dE_p/dt = lambda u C`` (``E_s = 0``), ``K/K0 = (phi/phi0)^n``;
- Wang-Civan: surface deposit ``dE_s/dt = alpha phi C - r_s beta E_s (v - v_cr)+`` and
  pore-throat deposit ``dE_p/dt = gamma u C (1 + sigma_sb E_p/phi0) - beta E_p (v - v_cr)+``,
  ``v = u/phi``. With ``r_s = 1`` the total ``E`` obeys the spec's ``dE/dt = alpha phi C -
  beta E (v - v_cr)+ + gamma' u C`` (snowball in ``gamma' = gamma (1 + sigma_sb E_p/phi0)``);
  the default ``r_s = 0`` keeps surface deposits sticky (Civan 1995) and lets the flow clear the
  throat plugs only. The throat deposit sets the plugging factor ``f_p = exp(-k_p E_p/phi0)``
  and ``K/K0 = f_p (phi/phi0)^3``. The split of ``E`` into a surface part and a throat part (the
  plugging and non-plugging pathways of Gruesbeck and Collins, 1982, that Wang and Civan build
  on) is what lets the permeability fall and then recover: throat plugs form, the surface
  deposit narrows the pores until ``v`` exceeds ``v_cr``, and entrainment then clears the plugs.
  With one deposit class the local deposit at constant injection is monotone in
  time (a scalar autonomous rate law, fed by a non-decreasing concentration), so the tube K/K0
  could only fall.

The tube permeability is the harmonic mean of the local ``K`` over the cells (layers in series).

Scheme: ``n_cells`` finite volumes, first-order upwind in space, backward Euler in time, swept
from the inlet (each cell's implicit equation needs only the cell upstream at the new level,
so a step costs O(n_cells) and any step size is stable). The deposit update treats entrainment
implicitly (deposits never go negative) and deposition with the new concentration, and the
fluid sink equals the deposit gain exactly, so mass is conserved to round-off. Time steps are
uniform, ``dtau = 1/n_cells`` (Courant number 1 on the initial interstitial velocity) unless the
span needs more than ``MAX_STEPS`` steps. The error is first order in ``1/n_cells``
(``docs/model-filtration.md`` has the refinement table).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from worker.models.conditions import Conditions, pore_volumes

DEFAULT_CELLS = 40
MIN_STEPS = 50
MAX_STEPS = 2_000
_PHI_FLOOR = 1e-6  # porosity never falls below this fraction of phi0


@njit(cache=True)
def _march(tau_max, n_cells, n_steps, phi0, c_in, a_s, g_p, snowball, b_e, inv_phi_cr,
           k_p, n_exp, surface_mobility):  # pragma: no cover - compiled
    """Step the tube from tau = 0 to tau_max; returns (step times, K/K0 of the tube)."""
    dxi = 1.0 / n_cells
    dtau = tau_max / n_steps
    conc = np.zeros(n_cells)
    e_s = np.zeros(n_cells)
    e_p = np.zeros(n_cells)
    times = np.empty(n_steps + 1)
    k_avg = np.empty(n_steps + 1)
    times[0] = 0.0
    k_avg[0] = 1.0
    phi_floor = _PHI_FLOOR * phi0
    adv = phi0 / dxi
    for step in range(1, n_steps + 1):
        upstream = c_in
        inv_k_sum = 0.0
        for i in range(n_cells):
            phi = phi0 - e_s[i] - e_p[i]
            if phi < phi_floor:
                phi = phi_floor
            excess = 1.0 / phi - inv_phi_cr
            m = b_e * excess if excess > 0.0 else 0.0
            m_s = m * surface_mobility
            damp = 1.0 / (1.0 + dtau * m)
            damp_s = 1.0 / (1.0 + dtau * m_s)
            dep_s = a_s * phi
            dep_p = g_p * (1.0 + snowball * e_p[i] / phi0)
            # Conservative storage phi_new C_new - phi C_old with phi_new = phi - dtau R and the
            # sink R = a C_new - b: a quadratic a C^2 - (a + b + P) C + (b + Q) = 0, whose
            # smaller root is taken in the form that stays exact as a -> 0.
            a = dep_s * damp_s + dep_p * damp
            b = m_s * e_s[i] * damp_s + m * e_p[i] * damp
            big_p = phi / dtau + adv
            q = phi * conc[i] / dtau + adv * upstream
            s = a + b + big_p
            disc = s * s - 4.0 * a * (b + q)
            c_new = 2.0 * (b + q) / (s + math.sqrt(disc if disc > 0.0 else 0.0))
            e_s[i] = (e_s[i] + dtau * dep_s * c_new) * damp_s
            e_p[i] = (e_p[i] + dtau * dep_p * c_new) * damp
            conc[i] = c_new
            upstream = c_new
            phi_new = phi0 - e_s[i] - e_p[i]
            if phi_new < phi_floor:
                phi_new = phi_floor
            # 1 / K_local, the cube multiplied out (pow costs as much as the rest of a cell)
            r = phi0 / phi_new
            inv_k = r * r * r if n_exp == 3.0 else r ** n_exp
            if k_p != 0.0:
                inv_k *= math.exp(k_p * e_p[i] / phi0)
            inv_k_sum += inv_k
        times[step] = step * dtau
        k_avg[step] = n_cells / inv_k_sum
    return times, k_avg


def solve_tube(
    tau: ArrayLike,
    *,
    phi0: float,
    c_in: float,
    a_s: float = 0.0,
    g_p: float = 0.0,
    snowball: float = 0.0,
    b_e: float = 0.0,
    inv_phi_cr: float = 0.0,
    k_p: float = 0.0,
    n_exp: float = 3.0,
    surface_mobility: float = 1.0,
    n_cells: int = DEFAULT_CELLS,
    n_steps: int | None = None,
) -> np.ndarray:
    """Tube K/K0 at pore-volume times ``tau`` (1 for ``tau <= 0``), from the dimensionless rates:

    ``a_s = alpha t_PV``, ``g_p = gamma phi0 L`` (or ``lambda phi0 L``), ``b_e = beta phi0 L``,
    ``inv_phi_cr = v_cr / u`` (entrainment where ``1/phi > v_cr/u``).
    """
    tau = np.asarray(tau, dtype=float)
    for name, value in (("phi0", phi0), ("c_in", c_in)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    for name, value in (("a_s", a_s), ("g_p", g_p), ("snowball", snowball), ("b_e", b_e),
                        ("inv_phi_cr", inv_phi_cr), ("k_p", k_p), ("n_exp", n_exp),
                        ("surface_mobility", surface_mobility)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    if int(n_cells) != n_cells or n_cells < 1:
        raise ValueError(f"n_cells must be an integer >= 1, got {n_cells!r}")
    tau_max = float(np.max(tau)) if tau.size else 0.0
    if not math.isfinite(tau_max):
        raise ValueError("times must be finite")
    if tau_max <= 0.0:
        return np.ones_like(tau)
    if n_steps is None:
        n_steps = int(min(max(math.ceil(tau_max * n_cells), MIN_STEPS), MAX_STEPS))
    times, k_avg = _march(tau_max, int(n_cells), int(n_steps), float(phi0), float(c_in),
                          float(a_s), float(g_p), float(snowball), float(b_e),
                          float(inv_phi_cr), float(k_p), float(n_exp),
                          float(surface_mobility))
    return np.where(tau > 0.0, np.interp(tau, times, k_avg), 1.0)


def _conditions(conditions: Conditions | None, model: str) -> Conditions:
    if conditions is None:
        raise ValueError(f"model {model} needs the experiment's conditions (conditions=...)")
    return conditions


def deep_bed_filtration(
    x: ArrayLike,
    lam: float,
    c_in: float,
    n: float = 3.0,
    t_onset: float = 0.0,
    *,
    conditions: Conditions | None = None,
    x_unit: str = "PV",
    n_cells: int = DEFAULT_CELLS,
) -> np.ndarray:
    """Tube K/K0 under deep-bed filtration: ``dsigma/dt = lam u C``, ``phi = phi0 - sigma``,
    local ``K/K0 = (phi/phi0)^n``, harmonic mean along the tube.

    ``lam`` is the filtration coefficient (1/m), ``c_in`` the injected volume fraction of
    depositing asphaltene. Needs ``length_m`` and ``porosity`` (and the rate and pore volume
    when ``x`` is in seconds). Early on, with ``phi ~ phi0``, the deposit is the classical
    ``sigma = lam u c_in exp(-lam x) (t - x/v)+``.
    """
    c = _conditions(conditions, "deep_bed_filtration")
    if not (math.isfinite(lam) and lam >= 0.0):
        raise ValueError(f"lam must be finite and >= 0, got {lam!r}")
    phi0, length = _porosity_and_length(c)
    tau = pore_volumes(np.asarray(x, dtype=float), x_unit, c) - _onset_pv(t_onset, x_unit, c)
    return solve_tube(tau, phi0=phi0, c_in=c_in, g_p=lam * phi0 * length, n_exp=n,
                      n_cells=n_cells)


def wang_civan(
    x: ArrayLike,
    alpha: float,
    beta: float,
    v_cr: float,
    gamma: float,
    c_in: float = 0.05,
    sigma_sb: float = 0.0,
    k_p: float = 500.0,
    surface_entrainment: float = 0.0,
    t_onset: float = 0.0,
    *,
    conditions: Conditions | None = None,
    x_unit: str = "PV",
    n_cells: int = DEFAULT_CELLS,
) -> np.ndarray:
    """Tube K/K0 of the Wang-Civan model (module docstring): surface deposition ``alpha`` (1/s),
    entrainment ``beta`` (1/m) above the critical interstitial velocity ``v_cr`` (m/s),
    throat plugging ``gamma`` (1/m) with snowball ``sigma_sb`` and plugging factor ``k_p``.
    Entrainment clears the throat deposit at ``beta (v - v_cr)+`` and the surface deposit at
    ``surface_entrainment`` times that (0, the default: sticky surface deposits as in Civan 1995;
    1: both alike, so that the total deposit follows the spec's single equation).

    Needs ``length_m``, ``porosity``, ``area_m2`` and ``rate_m3_s`` (``u = q/A``, ``v = u/phi``).
    """
    c = _conditions(conditions, "wang_civan")
    phi0, length = _porosity_and_length(c)
    u = c.darcy_velocity
    t_pv = phi0 * length / u
    tau = pore_volumes(np.asarray(x, dtype=float), x_unit, c) - _onset_pv(t_onset, x_unit, c)
    return solve_tube(
        tau, phi0=phi0, c_in=c_in, a_s=alpha * t_pv, g_p=gamma * phi0 * length,
        snowball=sigma_sb, b_e=beta * phi0 * length, inv_phi_cr=v_cr / u, k_p=k_p, n_exp=3.0,
        surface_mobility=surface_entrainment, n_cells=n_cells,
    )


def _porosity_and_length(c: Conditions) -> tuple[float, float]:
    if c.porosity is None or c.length_m is None:
        raise ValueError("conditions: porosity and length_m are needed")
    return c.porosity, c.length_m


def _onset_pv(t_onset: float, x_unit: str, c: Conditions) -> float:
    if not math.isfinite(t_onset):
        raise ValueError(f"t_onset must be finite, got {t_onset!r}")
    return float(pore_volumes(t_onset, x_unit, c))
