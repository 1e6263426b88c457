"""Gaps are data: missing-value markers keep the point (flagged, out of K and K0); spikes are
flagged by a robust rule and kept."""

import math

import numpy as np
import pytest

from backend.ingest.darcy import MISSING_VALUE, NONPOSITIVE_DP, SPIKE, derive
from backend.ingest.metadata import build_metadata
from backend.ingest.missing import fill_time, hold_rate, is_missing
from backend.ingest.parser import parse_log
from backend.ingest.pipeline import ingest
from backend.ingest.spikes import find_spikes
from tests.synthetic import metadata_for, slim_tube_log

from .helpers import csv_bytes, raises_ingest

MARKERS = ["", " ", "NaN", "nan", "NAN", "n/a", "N/A", "NA", "na", "n.a.", "-", "--", "---", "#N/A",
           "#n/a", "null", "NULL", '""', " - "]
Q = 60e-6 / 3600


def _meta(**kw):
    return build_metadata({}, {"name": "t", "viscosity_pa_s": 1e-3, "rate_m3_s": Q, **kw})


@pytest.mark.parametrize("marker", MARKERS, ids=[repr(m) for m in MARKERS])
@pytest.mark.parametrize("delimiter", [",", ";", "\t"])
def test_each_marker_in_a_pressure_column_is_a_missing_point(marker, delimiter):
    assert is_missing(marker)
    raw = csv_bytes(*(delimiter.join(r) for r in [
        ["Time (min)", "Inlet Pressure (psi)", "Outlet Pressure (psi)"],
        ["0", "110", "100"], ["2", "111", "100"], ["4", marker, "100"], ["6", "112", "100"],
        ["8", "113", "100"]]))
    log = parse_log(raw)
    assert log.missing.tolist() == [False, False, True, False, False]
    assert math.isnan(log.p_in_pa[2]) and log.p_out_pa[2] == pytest.approx(100 * 6894.757, rel=1e-6)
    assert log.missing_cells == {"Inlet Pressure (psi)": 1}
    d = derive(log, _meta())
    assert d.flags[2] == MISSING_VALUE  # not also 'dP <= 0'
    assert math.isnan(d.k_m2[2]) and np.isfinite(np.delete(d.k_m2, 2)).all()
    assert d.summary.n_flagged["missing_value"] == 1 and d.summary.n_points == 5


@pytest.mark.parametrize("token", ["7O1", "l00", "1,2,3", "12 psi", "?", "x"])
def test_other_tokens_are_still_a_422_naming_line_and_column(token):
    raw = csv_bytes("Time (min);dP (psi)", "0;10", "2;10", f"4;{token}", "6;10")
    err = raises_ingest(parse_log, raw)
    assert (err.line, err.column, err.status_code) == (4, "dP (psi)", 422)


def test_one_dropped_sample_in_a_600_row_test_is_kept_flagged_and_out_of_k0():
    raw, truth = slim_tube_log(n_points=600, noise=0.001, seed=5)
    lines = raw.decode().splitlines()
    # Drop the inlet pressure of the 3rd data row (inside the default 3-point baseline).
    cells = lines[4].split(",")
    lines[4] = f"{cells[0]},,{cells[2]}"
    result = ingest(("\n".join(lines) + "\n").encode(), metadata_for(truth))
    flags = result.derived.flags
    assert result.summary.n_points == 600
    assert np.flatnonzero(flags & MISSING_VALUE).tolist() == [2]
    assert result.summary.n_flagged["missing_value"] == 1
    # K0 from the first three valid points: rows 0, 1 and 3.
    assert result.summary.k0_m2 == pytest.approx(np.median(result.derived.k_m2[[0, 1, 3]]))
    assert result.parsed.missing_cells == {"Inlet Pressure (psi)": 1}


def test_missing_time_is_filled_between_neighbours_and_flagged():
    log = parse_log(csv_bytes("Time (min),dP (bar)", "n/a,1", "2,1", ",1", "6,1", "8,1", "-,1"))
    np.testing.assert_allclose(log.time_s, [0, 120, 240, 360, 480, 600])
    assert log.missing.tolist() == [True, False, True, False, False, True]


def test_a_time_column_with_one_value_is_refused():
    err = raises_ingest(parse_log, csv_bytes("Time (min),dP (bar)", "n/a,1", "2,1", ",1", "-,1"))
    assert err.column == "Time (min)"


def test_missing_rate_is_held_for_pore_volumes_but_not_used_for_k():
    log = parse_log(csv_bytes("Time (h),dP (bar),Rate (cm3/h)", "0,1,60", "1,1,60", "2,1,", "3,1,60"))
    d = derive(log, _meta(pore_volume_m3=60e-6))
    np.testing.assert_allclose(d.pvi, [0, 1, 2, 3])
    assert math.isnan(d.k_m2[2]) and d.flags[2] == MISSING_VALUE


def test_fill_and_hold_helpers():
    np.testing.assert_allclose(fill_time(np.array([np.nan, np.nan, 2.0, 3.0, np.nan])), [0, 1, 2, 3, 4])
    np.testing.assert_allclose(hold_rate(np.array([np.nan, 2.0, np.nan, 3.0, np.nan])), [2, 2, 2, 3, 3])


def _noisy_dp(n=400, seed=1, noise=0.01):
    rng = np.random.default_rng(seed)
    trend = 1e5 * (1 + 2 * np.linspace(0, 1, n) ** 2)
    return trend * (1 + noise * rng.standard_normal(n))


def test_isolated_spikes_are_found_and_nothing_else():
    dp = _noisy_dp()
    spikes = [37, 150, 151 + 50, 399 - 1]
    dp[spikes[0]] *= 1.5
    dp[spikes[1]] *= 0.6  # downward
    dp[spikes[2]] *= 1.3
    dp[spikes[3]] *= 2.0
    assert np.flatnonzero(find_spikes(dp)).tolist() == spikes


def test_steps_trends_ends_and_noise_free_logs_are_not_spikes():
    n = 300
    step = np.where(np.arange(n) < 150, 1e5, 2e5) * (1 + 0.01 * np.random.default_rng(2).standard_normal(n))
    assert not find_spikes(step).any()
    smooth = 1e5 / np.linspace(1, 0.2, n)  # impairment: monotone, noise-free
    assert not find_spikes(smooth).any()
    ends = _noisy_dp()
    ends[0] *= 3
    ends[-1] *= 3
    assert not find_spikes(ends).any()
    assert not find_spikes(np.array([1.0, 5.0, 1.0])).any()  # too short to judge


def test_spike_neighbours_skip_missing_points():
    dp = _noisy_dp(n=50)
    dp[20] *= 2
    dp[21] = np.nan
    assert np.flatnonzero(find_spikes(dp)).tolist() == [20]


def test_spike_is_kept_flagged_and_left_out_of_k0():
    rows = ["0,1.00", "2,5.00", "4,1.01", "6,0.99", "8,1.02", "10,1.00", "12,0.98"]
    d = derive(parse_log(csv_bytes("Time (min),dP (bar)", *rows)), _meta())
    assert d.flags[1] == SPIKE and np.isfinite(d.k_m2[1])
    assert d.summary.n_flagged["spike"] == 1
    # K0 = median K of the first three valid non-spike points: rows 0, 2, 3.
    assert d.summary.k0_m2 == pytest.approx(np.median(d.k_m2[[0, 2, 3]]))
    assert not (d.flags & NONPOSITIVE_DP).any()
