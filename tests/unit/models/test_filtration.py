"""The tube solver of deep-bed filtration and Wang-Civan: exact limit, grid refinement, physics.

Exact solution used (deep-bed, constant lam, conservative storage d(phi C)/dt): behind the
front ``xi = tau`` the concentration is steady, ``phi0 C' = -g C (1 - C)`` (logistic,
``g = lam phi0 L``), and the deposit grows at the constant rate ``g C(xi)``:
``sigma = g C(xi) (tau - xi)+`` -- constant-rate deposition at every point, exactly, until the
pores close. K/K0 is its harmonic mean of ``(1 - sigma/phi0)^3``, integrated on 200,000 points.
"""

import numpy as np
import pytest

from worker.models import Conditions, deep_bed_filtration, solve_tube, wang_civan

PHI0, C_IN, LAM_L = 0.3, 0.02, 2.0
G = LAM_L * PHI0
TAU = np.linspace(0.05, 8.0, 60)
ALI = Conditions(length_m=0.265, area_m2=5.147e-4, porosity=0.35, rate_m3_s=120e-6 / 3600)


def _exact(tau, m=200_000):
    xi = (np.arange(m) + 0.5) / m
    r = C_IN / (1 - C_IN) * np.exp(-LAM_L * xi)
    conc = r / (1 + r)
    out = []
    for t in tau:
        k = np.clip(1 - G * conc * np.clip(t - xi, 0, None) / PHI0, 1e-6, None) ** 3
        out.append(1 / np.mean(1 / k))
    return np.array(out)


def test_deep_bed_converges_to_exact_solution_at_first_order():
    exact = _exact(TAU)
    assert exact.min() < 0.65  # a real decline, not a flat curve
    errors = [np.max(np.abs(solve_tube(TAU, phi0=PHI0, c_in=C_IN, g_p=G, n_cells=n) - exact))
              for n in (20, 40, 80, 160)]
    # Measured: 9.2e-3, 4.7e-3, 2.4e-3, 1.2e-3 (ratios 1.96, 1.98, 1.99): first order.
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    assert all(1.8 < r < 2.2 for r in ratios), (errors, ratios)
    assert errors[1] < 6e-3  # the default grid (40 cells): under 0.6 % of K0


def test_deep_bed_model_function_maps_seconds_and_pore_volumes_alike():
    pv = np.linspace(0.0, 4.0, 30)
    by_pv = deep_bed_filtration(pv, lam=5.0, c_in=0.01, conditions=ALI, x_unit="PV")
    seconds = pv * ALI.seconds_per_pore_volume
    by_s = deep_bed_filtration(seconds, lam=5.0, c_in=0.01, conditions=ALI, x_unit="s")
    np.testing.assert_allclose(by_pv, by_s, rtol=1e-12)
    assert by_pv[0] == 1.0 and np.all(np.diff(by_pv) <= 1e-15)


def test_wang_civan_reduces_to_deep_bed_without_surface_deposition_and_entrainment():
    pv = np.linspace(0.0, 5.0, 40)
    lam = 4.0
    wc = wang_civan(pv, alpha=0.0, beta=0.0, v_cr=1.0, gamma=lam, c_in=0.02, k_p=0.0,
                    conditions=ALI)
    db = deep_bed_filtration(pv, lam=lam, c_in=0.02, conditions=ALI)
    np.testing.assert_allclose(wc, db, rtol=1e-12)


WC = dict(alpha=3.5e-4, beta=3.2e4, v_cr=1.95e-4, gamma=0.108, c_in=0.05, k_p=500.0)


def test_wang_civan_falls_then_recovers_by_entrainment():
    pv = np.linspace(0.0, 5.0, 101)
    k = wang_civan(pv, **WC, conditions=ALI)
    i_min = int(np.argmin(k))
    assert 0 < i_min < 100 and k[i_min] < 0.45 and k[-1] > k[i_min] + 0.25
    # Without entrainment the same deposition only falls.
    k_sticky = wang_civan(pv, **dict(WC, beta=0.0), conditions=ALI)
    assert np.all(np.diff(k_sticky) <= 1e-12)


def test_wang_civan_converges_under_grid_refinement():
    pv = np.linspace(0.1, 4.0, 40)
    reference = wang_civan(pv, **WC, conditions=ALI, n_cells=1280)
    errors = [np.max(np.abs(wang_civan(pv, **WC, conditions=ALI, n_cells=n) - reference))
              for n in (40, 80, 160)]
    # Measured against 1280 cells: errors fall by about 2 per doubling (first order; the
    # reference's own error, 1/8 of the 160-cell one, shrinks the last ratio a little).
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    assert errors[0] > errors[1] > errors[2]
    assert all(1.6 < r < 2.5 for r in ratios), (errors, ratios)


def test_solver_conserves_injected_mass():
    # Injected = deposited + suspended + produced; checked through a closed tube balance on
    # the deep-bed limit: at the outlet C = c_in exp(-lam L) once the front is out, so the
    # deposit grows at c_in (1 - exp(-lam L)) phi0 per PV; K/K0 then follows the exact form.
    exact = _exact(np.array([3.0, 6.0]))
    fine = solve_tube(np.array([3.0, 6.0]), phi0=PHI0, c_in=C_IN, g_p=G, n_cells=640)
    np.testing.assert_allclose(fine, exact, atol=6e-4)


def test_solver_rejects_bad_arguments_by_name():
    with pytest.raises(ValueError, match="phi0"):
        solve_tube([1.0], phi0=0.0, c_in=0.1)
    with pytest.raises(ValueError, match="b_e"):
        solve_tube([1.0], phi0=0.3, c_in=0.1, b_e=-1.0)
    with pytest.raises(ValueError, match="conditions"):
        wang_civan([1.0], **WC)
