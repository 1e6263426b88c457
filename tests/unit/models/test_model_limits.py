"""Limits and edge cases of (15), (21), (22) and the log-cosh helper."""

import math

import numpy as np
import pytest

from worker.models import cells_in_series, log_cosh, long_tube, single_cell, slim_tube


def test_log_cosh_does_not_overflow_and_is_exact():
    x = np.array([-1e6, -50.0, -1.0, 0.0, 0.5, 50.0, 1e6])
    with np.errstate(over="raise", invalid="raise"):  # exp(-2|x|) may underflow to 0: harmless
        values = log_cosh(x)
    assert np.all(np.isfinite(values))
    assert values[0] == pytest.approx(1e6 - math.log(2.0), rel=1e-15)
    small = np.abs(x) < 100
    np.testing.assert_allclose(values[small], np.log(np.cosh(x[small])), rtol=1e-14, atol=1e-15)


def test_slim_tube_tends_to_final_ratio_late():
    t = np.array([1e3, 1e5, 1e8])
    np.testing.assert_allclose(slim_tube(t, 0.17, 5.0, 100.0), 0.17, rtol=1e-12)


def test_slim_tube_starts_at_one_when_tau_small_relative_to_T():
    # At t = 0 the exact deficit is beta tau/(2 alpha T) ln(1 + exp(-2 alpha)) (about 1.0e-5 for
    # tau/T = 0.01): assert the formula to 1e-12 and the limit to 2e-5.
    k, tau, T, alpha = 0.17, 1.0, 100.0, 3.0
    beta = (1 / k - 1) / 2
    deficit = beta * tau / (2 * alpha * T) * math.log1p(math.exp(-2 * alpha))
    value = float(slim_tube(0.0, k, tau, T, alpha))
    assert 1.0 / value - 1.0 == pytest.approx(deficit, rel=1e-9)
    assert abs(value - 1.0) < 2e-5


def test_slim_tube_is_finite_for_extreme_times_and_ratios():
    t = np.array([-1e9, -1.0, 0.0, 1e9])
    with np.errstate(over="raise", invalid="raise"):
        values = slim_tube(t, 0.001, 1e-3, 1e4, alpha=20.0)
    assert np.all(np.isfinite(values))
    assert values[0] == pytest.approx(1.0, abs=1e-12)
    assert values[-1] == pytest.approx(0.001, rel=1e-9)


def test_slim_tube_tends_to_long_tube_as_tau_over_T_shrinks():
    t = np.linspace(0.0, 200.0, 401)
    gaps = [np.max(np.abs(slim_tube(t, 0.17, tau, 100.0) - long_tube(t, 0.17, 100.0)))
            for tau in (5.0, 0.5, 0.05)]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.02


def test_slim_tube_tends_to_single_cell_as_T_shrinks():
    t = np.linspace(-5.0, 20.0, 251)
    gap = np.max(np.abs(slim_tube(t, 0.17, 5.0, 1e-6) - single_cell(t, 0.17, 5.0)))
    assert gap < 1e-6


def test_single_cell_runs_from_one_to_final_ratio():
    assert single_cell(-100.0, 0.17, 5.0) == pytest.approx(1.0, abs=1e-12)
    assert single_cell(1e4, 0.17, 5.0) == pytest.approx(0.17, rel=1e-12)
    # Half of the resistance increase at t_onset + tau/2.
    half = single_cell(2.0 + 2.5, 0.17, 5.0, t_onset=2.0)
    assert 1 / half - 1 == pytest.approx(0.5 * (1 / 0.17 - 1), rel=1e-12)


def test_long_tube_pieces_and_onset():
    t = np.array([-1.0, 0.0, 50.0, 100.0, 150.0]) + 10.0
    np.testing.assert_allclose(
        long_tube(t, 0.2, 100.0, t_onset=10.0), [1.0, 1.0, 1 / (1 + 4 * 0.5), 0.2, 0.2]
    )


def test_cells_in_series_is_memory_safe_and_keeps_shape():
    t = np.linspace(0.0, 200.0, 50).reshape(5, 10)
    values = cells_in_series(t, 0.17, 5.0, 100.0, n_cells=20000)
    assert values.shape == (5, 10)
    np.testing.assert_allclose(values, slim_tube(t, 0.17, 5.0, 100.0), atol=2e-4)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: slim_tube(1.0, 0.0, 5.0, 100.0), "k_fin_ratio"),
        (lambda: slim_tube(1.0, 0.2, -5.0, 100.0), "tau"),
        (lambda: slim_tube(1.0, 0.2, 5.0, 0.0), "T"),
        (lambda: long_tube(1.0, 0.2, math.nan), "T"),
        (lambda: single_cell(1.0, 0.2, 0.0), "tau"),
        (lambda: cells_in_series(1.0, 0.2, 5.0, 100.0, n_cells=0), "n_cells"),
    ],
)
def test_model_functions_reject_bad_parameters_by_name(call, name):
    with pytest.raises(ValueError, match=name):
        call()
