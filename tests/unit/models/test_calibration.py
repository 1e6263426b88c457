"""The calibration's numerics: target fit (T variant by AIC), chart inversion with intervals,
the two-group surrogate, the length scale and the groups at another rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from worker.models import slim_tube
from worker.models.calibration import (
    CalibrationError,
    fit_target,
    groups_at_rate,
    invert_1d,
    invert_2d,
    length_scale,
)

# The coarse chart measured at S/dx = 20, two cells (tests/integration/test_calibration_pipeline.py)
VALUES = [1.5, 2.25, 3.0]
K_FINS = [0.712, 0.494, 0.275]
TAUS = [2.81, 1.97, 1.04]


def test_target_fit_takes_the_t_variant_the_data_support():
    t = np.linspace(0.0, 40000.0, 250)
    noise = 1 + 0.005 * np.random.default_rng(2).standard_normal(t.size)
    lagging = slim_tube(t, 0.3, 3000.0, 18000.0) * noise       # the front needs 2 PV
    fit = fit_target(t, lagging, 9000.0)
    assert fit["variant"] == "T free"
    assert abs(fit["T"]["value"] - 18000.0) / 18000.0 < 0.05
    assert abs(fit["k_fin_ratio"]["value"] - 0.3) < 0.02
    on_time = slim_tube(t, 0.3, 3000.0, 9000.0) * noise
    fit = fit_target(t, on_time, 9000.0)
    assert fit["variant"] == "T fixed" and fit["T"]["value"] == 9000.0
    assert {v["label"] for v in fit["variants"]} == {"slim_tube (T fixed)", "slim_tube (T free)"}


def test_target_fit_refuses_a_curve_without_impairment_or_points():
    t = np.linspace(0.0, 1000.0, 50)
    with pytest.raises(CalibrationError, match="no impairment"):
        fit_target(t, np.ones_like(t) + 1e-3 * np.sin(t), 500.0)
    with pytest.raises(CalibrationError, match="at least 6"):
        fit_target(t[:4], np.ones(4), 500.0)


def test_inverse_of_a_linear_chart_is_exact_and_carries_the_target_interval():
    v = [1.0, 2.0, 3.0]
    k = [0.8, 0.6, 0.4]           # K = 1 - 0.2 v
    inv = invert_1d(v, k, [3.0, 2.0, 1.0], {"value": 0.5, "ci95_low": 0.48, "ci95_high": 0.52})
    assert inv["value"] == pytest.approx(2.5)
    assert inv["interpolation_error"] == pytest.approx(0.0, abs=1e-12)
    # +-0.02 in K is +-0.1 in v on this chart
    assert inv["ci95_low"] == pytest.approx(2.4) and inv["ci95_high"] == pytest.approx(2.6)
    assert inv["tau_star"]["value"] == pytest.approx(1.5)
    assert inv["bracket"][0]["value"] == 2.0 and inv["bracket"][1]["value"] == 3.0


def test_inverse_of_a_curved_chart_widens_by_the_interpolation_error():
    v = np.array([0.5, 1.0, 2.0, 4.0])
    k = np.exp(-0.5 * v)          # curved: the linear inverse errs between the points
    inv = invert_1d(v, k, [1, 1, 1, 1], {"value": 0.5, "ci95_low": 0.5, "ci95_high": 0.5})
    truth = -2 * math.log(0.5)    # 1.386
    assert inv["interpolation_error"] > 0.01
    assert inv["ci95_low"] <= truth <= inv["ci95_high"]
    assert abs(inv["value"] - truth) <= inv["interpolation_error"] + 0.05


def test_a_target_outside_the_chart_names_the_range_and_the_value():
    with pytest.raises(CalibrationError, match=r"spans 0.275 to 0.712.*0.100.*widen"):
        invert_1d(VALUES, K_FINS, TAUS, {"value": 0.10})
    with pytest.raises(CalibrationError, match="at least two"):
        invert_1d(VALUES, [0.5, math.nan, math.nan], TAUS, {"value": 0.5})


def test_the_measured_chart_inverts_to_the_value_the_confirming_run_used():
    inv = invert_1d(VALUES, K_FINS, TAUS, {"value": 0.40, "ci95_low": 0.39, "ci95_high": 0.41})
    assert 2.25 < inv["value"] < 3.0
    assert inv["value"] == pytest.approx(2.25 + 0.75 * (0.494 - 0.40) / (0.494 - 0.275))
    assert inv["ci95_low"] < inv["value"] < inv["ci95_high"]
    assert TAUS[2] < inv["tau_star"]["value"] < TAUS[1]


def test_two_groups_from_two_targets_on_a_bilinear_chart():
    pts = []
    for a in (1.0, 2.0, 3.0):
        for c in (0.3, 0.5, 0.7):
            pts.append({"V_cr_over_U": a, "C_cr_ratio": c,
                        "k_fin_ratio": 1.0 - 0.2 * a + 0.3 * c, "tau_star": 3.0 - 0.5 * a + c})
    a0, c0 = 2.2, 0.45
    inv = invert_2d(pts, ("V_cr_over_U", "C_cr_ratio"),
                    {"value": 1.0 - 0.2 * a0 + 0.3 * c0, "ci95_low": None, "ci95_high": None},
                    {"value": 3.0 - 0.5 * a0 + c0})
    assert inv["values"]["V_cr_over_U"]["value"] == pytest.approx(a0, abs=1e-6)
    assert inv["values"]["C_cr_ratio"]["value"] == pytest.approx(c0, abs=1e-6)
    with pytest.raises(CalibrationError, match="cannot reach the targets"):
        invert_2d(pts, ("V_cr_over_U", "C_cr_ratio"), {"value": 0.05}, {"value": 1.0})


def test_length_scale_maps_tau_through_the_darcy_velocity():
    S = length_scale({"value": 3000.0, "ci95_low": 2900.0, "ci95_high": 3100.0},
                     {"value": 1.5, "ci95_low": 1.5, "ci95_high": 1.5}, 5.5e-4)
    assert S["value"] == pytest.approx(3000.0 * 5.5e-4 / 1.5)
    assert S["ci95_high"] / S["value"] - 1 == pytest.approx(100 / 3000)


def test_groups_at_another_rate_scale_only_v_cr_over_u():
    groups = {"V_cr_over_U": 2.5, "C_cr_ratio": 0.5, "Re": 1.0, "Pe": 200.0, "S_over_dx": 20}
    at = groups_at_rate(groups, 2.0)
    assert at == {**groups, "V_cr_over_U": 1.25}
    with pytest.raises(ValueError, match="rate ratio"):
        groups_at_rate(groups, 0.0)


def test_the_runs_own_k_fin_intervals_widen_the_calibrated_interval():
    target = {"value": 0.5, "ci95_low": 0.49, "ci95_high": 0.51}
    bare = invert_1d([1.0, 2.0, 3.0], [0.8, 0.6, 0.4], [3, 2, 1], target)
    wide = invert_1d([1.0, 2.0, 3.0], [0.8, 0.6, 0.4], [3, 2, 1], target,
                     k_fin_half_widths=[0.02, 0.02, 0.02])
    assert wide["value"] == bare["value"] == pytest.approx(2.5)
    assert wide["chart_k_fin_half_width"] == pytest.approx(0.02)
    # half-width in K: hypot(0.01, 0.02); on this chart 5 units of v per unit of K
    assert wide["ci95_high"] - 2.5 == pytest.approx(5 * math.hypot(0.01, 0.02))
