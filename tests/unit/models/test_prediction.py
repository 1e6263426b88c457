"""The slim-tube prediction from a cell fit: (21) at the cell fit's K_fin/K_init, tau, alpha
and a given or fitted T, on the usable measured points."""

from __future__ import annotations

import numpy as np
import pytest

from worker.models import single_cell, slim_tube
from worker.models.points import fixed_subset, usable_mask, usable_points
from worker.models.prediction import CellFit, PredictionError, predict_slim_tube

CELL = CellFit(k_fin_ratio=0.3, tau=600.0, alpha=3.0)
T_TRUE = 1800.0


def test_a_given_T_gives_the_harmonic_mean_of_the_cells_along_the_tube() -> None:
    """(21) is the harmonic mean of (15) over onsets spread evenly on [0, T]: checked by
    quadrature, independently of slim_tube's closed form."""
    t = np.linspace(0.0, 4 * T_TRUE, 200)
    onsets = np.linspace(0.0, T_TRUE, 20_001)
    cells = single_cell(t[:, None], CELL.k_fin_ratio, CELL.tau, CELL.alpha, onsets[None, :])
    harmonic = 1.0 / np.trapezoid(1.0 / cells, onsets, axis=1) * T_TRUE
    result = predict_slim_tube(t, harmonic, CELL, T=T_TRUE)
    np.testing.assert_allclose(result.predicted, harmonic, rtol=1e-6)
    np.testing.assert_array_equal(result.predicted,
                                  slim_tube(t, CELL.k_fin_ratio, CELL.tau, T_TRUE, CELL.alpha))
    assert result.T == T_TRUE and result.T_ci95 is None and result.rmse < 1e-6


def test_a_fitted_T_recovers_the_tube_that_made_the_curve() -> None:
    t = np.linspace(0.0, 4 * T_TRUE, 300)
    y = slim_tube(t, CELL.k_fin_ratio, CELL.tau, T_TRUE, CELL.alpha)
    result = predict_slim_tube(t, y, CELL, fit_T=True)
    assert result.T == pytest.approx(T_TRUE, rel=1e-6)
    low, high = result.T_ci95
    assert low is None or low <= result.T
    assert high is None or result.T <= high
    assert result.rmse < 1e-6


def test_only_usable_points_are_compared() -> None:
    t = np.array([0.0, 60.0, np.nan, 180.0, 240.0, 300.0])
    y = np.array([1.0, 0.9, 0.8, np.inf, 0.0, 0.7])
    np.testing.assert_array_equal(usable_mask(t, y), [True, True, False, False, False, True])
    result = predict_slim_tube(t, y, CELL, T=T_TRUE)
    np.testing.assert_array_equal(result.time, [0.0, 60.0, 300.0])
    np.testing.assert_array_equal(result.measured, [1.0, 0.9, 0.7])
    np.testing.assert_array_equal(usable_points(t, y)[0], result.time)


@pytest.mark.parametrize(("t", "T", "reason"), [
    ([0.0, 1.0, np.nan], 100.0, "too_few_points"),
    ([0.0, 1.0, 2.0], None, "no_T"),
    ([0.0, 1.0, 2.0], 0.0, "no_T"),
])
def test_what_cannot_be_predicted_says_why(t, T, reason) -> None:
    with pytest.raises(PredictionError) as caught:
        predict_slim_tube(t, [1.0, 0.9, 0.8], CELL, T=T)
    assert caught.value.reason == reason


def test_a_fixed_subset_is_sorted_repeatable_and_all_when_small() -> None:
    np.testing.assert_array_equal(fixed_subset(5, 10, seed=0), np.arange(5))
    np.testing.assert_array_equal(fixed_subset(5, 0, seed=0), np.arange(5))
    a = fixed_subset(1000, 50, seed=3)
    assert a.size == 50 and np.all(np.diff(a) > 0)
    np.testing.assert_array_equal(a, fixed_subset(1000, 50, seed=3))
