"""Rate steps split a log into segments, each with its own K0; pore volumes continue."""

import numpy as np
import pytest

from backend.ingest.darcy import derive
from backend.ingest.metadata import build_metadata
from backend.ingest.parser import parse_log
from backend.ingest.segments import segment_starts

from .helpers import csv_bytes


def _rows(rates, dps, step_min=2):
    return [f"{i * step_min},{dp},{q}" for i, (q, dp) in enumerate(zip(rates, dps))]


def test_steps_blips_and_noise():
    rng = np.random.default_rng(0)
    q = (np.r_[np.full(20, 60.0), np.full(15, 120.0), np.full(10, 30.0)]
         * (1 + 0.003 * rng.standard_normal(45)))
    assert segment_starts(q) == [0, 20, 35]
    blip = np.full(30, 60.0)
    blip[10] = 90.0  # one sample: a rate_change flag, not a segment
    blip[20:22] = 80.0  # two samples: still not held
    assert segment_starts(blip) == [0]
    assert segment_starts(np.full(5, 1.0)) == [0]
    assert segment_starts(np.r_[np.full(5, 1.0), np.full(2, 2.0)]) == [0]  # too short at the end


def test_two_rate_log_has_two_segments_with_own_k0_and_continuing_pvi():
    # Clean Darcy: K = q mu L / (A dP). Rate 60 then 120 cm3/h; dP doubles at the step (same K),
    # then rises 25 % in the second segment (K falls to 0.8 of its value at the step).
    rates = [60] * 10 + [120] * 10
    dps = [1.0] * 10 + [2.0] * 5 + [2.5] * 5
    log = parse_log(csv_bytes("Time (min),dP (bar),Rate (cm3/h)", *_rows(rates, dps)))
    d = derive(log, build_metadata({}, {"name": "s", "viscosity_pa_s": 1e-3, "pore_volume_m3": 100e-6}))
    segs = d.summary.segments
    assert [(s["start"], s["stop"]) for s in segs] == [(0, 10), (10, 20)]
    assert [s["rate_cm3_h"] for s in segs] == pytest.approx([60, 120])
    assert d.segment.tolist() == [0] * 10 + [1] * 10
    # Both segments' K0 equal (the step changes dP, not K); K/K0 of segment 1 ends at 0.8.
    assert segs[1]["k0_m2"] == pytest.approx(segs[0]["k0_m2"], rel=1e-12)
    assert segs[1]["final_k_over_k0"] == pytest.approx(0.8)
    np.testing.assert_allclose(d.k_over_k0_segment[10:15], 1.0)
    # Pore volumes continue: 60 cm3/h for 18 min = 18 cm3, the step interval at the mean
    # (90 cm3/h for 2 min = 3 cm3), then 120 cm3/h for 18 min = 36 cm3: 57 cm3 of 100.
    assert segs[1]["pvi_start"] == pytest.approx(21 / 100)
    assert d.pvi[-1] == pytest.approx(57 / 100)
    assert segs[0]["pvi_end"] == pytest.approx(18 / 100)


def test_later_segment_k0_skips_spikes_and_missing_values():
    rates = [60] * 8 + [120] * 8
    dps = [1.0] * 8 + ["", 9.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
    rows = [f"{i * 2},{dp},{q}" for i, (q, dp) in enumerate(zip(rates, dps))]
    log = parse_log(csv_bytes("Time (min),dP (bar),Rate (cm3/h)", *rows))
    d = derive(log, build_metadata({}, {"name": "s", "viscosity_pa_s": 1e-3}))
    seg = d.summary.segments[1]
    assert seg["start"] == 8
    # First valid points of segment 1 are rows 10, 11, 12 (8 missing, 9 a spike: 2 -> 9 -> 2).
    assert seg["k0_m2"] == pytest.approx(d.k_m2[10])
    assert d.k_over_k0_segment[9] == pytest.approx(2.0 / 9.0)


def test_rate_from_metadata_is_one_segment():
    log = parse_log(csv_bytes("Time (min),dP (bar)", "0,1", "2,1", "4,2"))
    d = derive(log, build_metadata({}, {"name": "s", "viscosity_pa_s": 1e-3, "rate_m3_s": 1e-8}))
    assert len(d.summary.segments) == 1 and d.summary.segments[0]["n_points"] == 3
    np.testing.assert_allclose(d.k_over_k0_segment, d.k_over_k0)
