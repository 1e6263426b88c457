"""Relative (log-space) errors: the right error model for K/K0 = dP0/dP with noisy dP."""

from __future__ import annotations

import numpy as np
import pytest

from worker.models import fit_model, slim_tube

TRUTH = {"k_fin_ratio": 0.3, "tau": 30.0, "T": 90.0}


def _relative_noise_curve(seed: int, noise: float) -> tuple[np.ndarray, np.ndarray]:
    x = np.linspace(0.0, 360.0, 300)
    y = slim_tube(x, **TRUTH) / (1.0 + noise * np.random.default_rng(seed).standard_normal(x.size))
    return x, y


def test_relative_errors_give_honest_intervals_for_proportional_noise() -> None:
    # Noise proportional to y (as from noise on dP): with absolute errors the tau interval
    # under-covers badly (about 60 %); in log space each parameter's truth lies in its 95 %
    # interval in at least 89 of 100 seeds (P(< 89 | 0.95) ~ 0.4 %).
    inside = dict.fromkeys(TRUTH, 0)
    for seed in range(100):
        x, y = _relative_noise_curve(seed, 0.02)
        fit = fit_model("slim_tube", x, y, error_model="relative")
        assert fit.error_model == "relative" and fit.success
        for p in fit.parameters:
            if p.name in TRUTH:
                inside[p.name] += p.ci95_low <= TRUTH[p.name] <= p.ci95_high
    assert all(count >= 89 for count in inside.values()), inside


def test_relative_residuals_are_reported_in_y_units() -> None:
    x, y = _relative_noise_curve(1, 0.01)
    fit = fit_model("slim_tube", x, y, error_model="relative")
    predicted = slim_tube(x, **fit.values)
    np.testing.assert_allclose(fit.residuals, y - predicted, atol=1e-12)
    assert fit.rmse == pytest.approx(float(np.sqrt(np.mean((y - predicted) ** 2))))
    assert fit.to_dict()["error_model"] == "relative"


def test_relative_errors_need_positive_y_and_a_known_name() -> None:
    x, y = _relative_noise_curve(2, 0.01)
    y[5] = 0.0
    with pytest.raises(ValueError, match="index 5"):
        fit_model("slim_tube", x, y, error_model="relative")
    with pytest.raises(ValueError, match="error_model"):
        fit_model("slim_tube", x, np.abs(y) + 0.1, error_model="poisson")
