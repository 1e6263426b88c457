"""(21), (22) and (16) against the project's reference table (``worker/models/data/reference``, shipped).

The table holds 8 decimals, so agreement to 5e-9 is exact; the tolerances below say why each
comparison can be only as close as it is.
"""

import numpy as np
import pytest

from worker.models import cells_in_series, long_tube, slim_tube
from worker.models.data import UPSCALING_REFERENCE_CSV

REFERENCE_CSV = UPSCALING_REFERENCE_CSV


@pytest.fixture(scope="module")
def table() -> np.ndarray:
    return np.genfromtxt(REFERENCE_CSV, delimiter=",", names=True)


def _cases(table):
    for row in table:
        yield row, dict(k_fin_ratio=row["K_fin_over_K_init"], tau=row["tau_s"], alpha=row["alpha"])


def test_closed_form_matches_reference_closed_form(table):
    for row, p in _cases(table):
        value = slim_tube(row["t_s"], T=row["T_s"], **p)
        assert abs(value - row["closed_form"]) < 1e-6, row


def test_closed_form_matches_20000_cell_series_within_discretisation_error(table):
    # The 20,000-cell sum lags (21) by about half a cell (dt/2 = T/40000): up to 1.2e-4 here.
    for row, p in _cases(table):
        value = slim_tube(row["t_s"], T=row["T_s"], **p)
        assert abs(value - row["series_sum_n20000"]) < 2e-4, row


def test_long_tube_matches_reference_limit_column(table):
    # The column is the repaired (22) itself (1 before onset, k_fin_ratio from t = T on),
    # rounded to 8 decimals: 1e-8 covers the rounding.
    for row in table:
        value = long_tube(row["t_s"], row["K_fin_over_K_init"], row["T_s"])
        assert abs(value - row["long_tube_limit"]) < 1e-8, row


@pytest.mark.parametrize("T", [100.0, 500.0])
def test_series_sum_reproduces_reference_and_approaches_closed_form(table, T):
    rows = table[table["T_s"] == T]
    p = dict(k_fin_ratio=0.17, tau=5.0, alpha=3.0)
    series = cells_in_series(rows["t_s"], T=T, n_cells=20000, **p)
    # Same sum as the reference (cells i = 0..n-1, onset i T/n): only the table's rounding
    # (5e-9) and summation round-off separate them.
    np.testing.assert_allclose(series, rows["series_sum_n20000"], rtol=0, atol=2e-8)
    np.testing.assert_allclose(series, slim_tube(rows["t_s"], T=T, **p), rtol=0, atol=2e-4)


def test_series_sum_converges_to_closed_form_at_first_order():
    t = np.linspace(0.0, 150.0, 31)
    p = dict(k_fin_ratio=0.17, tau=5.0, T=100.0)
    closed = slim_tube(t, **p)
    errors = [np.max(np.abs(cells_in_series(t, n_cells=n, **p) - closed))
              for n in (500, 1000, 2000)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.05)
