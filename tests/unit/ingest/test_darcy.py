"""Darcy arithmetic, K0, PVI and every flag, with hand-checked numbers."""

import math

import numpy as np
import pytest

from backend.ingest.darcy import (
    FLAG_BITS,
    LOGGING_GAP,
    NONPOSITIVE_DP,
    PRESSURE_OVER_LIMIT,
    RATE_CHANGE,
    SPIKE,
    derive,
)
from backend.ingest.errors import IngestError
from backend.ingest.metadata import build_metadata
from backend.ingest.parser import parse_log

from .helpers import csv_bytes

Q_60_CM3_H = 60e-6 / 3600


def _log(*rows: str, header: str = "Time (min),dP (bar)") -> object:
    return parse_log(csv_bytes(header, *rows))


def _meta(**kw):
    return build_metadata({}, {"name": "t", "viscosity_pa_s": 5e-3, "rate_m3_s": Q_60_CM3_H, **kw})


def test_darcy_hand_checked():
    # q = 60 cm3/h = 1.66667e-8 m3/s, mu = 5 cP, L = 18.3 m, A = pi/4 (6.2e-3)^2 = 3.019071e-5 m2, dP = 1 bar:
    # K = 1.66667e-8 * 5e-3 * 18.3 / (3.019071e-5 * 1e5) = 1.525e-9 / 3.019071 = 5.05122e-10 m2
    #   = 5.05122e-10 / 9.8692e-13 D = 511.817 D = 511817 mD
    d = derive(_log("0,1", "2,1", "4,2"), _meta())
    assert d.k_m2[0] == pytest.approx(5.05122e-10, rel=1e-5)
    assert d.k_md[0] == pytest.approx(511817, rel=1e-5)
    assert d.dp_pa.tolist() == [1e5, 1e5, 2e5]
    # K0 = median of the first 3 valid points = 5.05122e-10; K/K0 = dP0/dP
    np.testing.assert_allclose(d.k_over_k0, [1, 1, 0.5])
    assert d.summary.k0_m2 == pytest.approx(5.05122e-10, rel=1e-5)
    assert d.summary.final_k_over_k0 == pytest.approx(0.5)
    assert d.summary.viscosity_rule == "measured" and d.summary.rate_source == "metadata"
    assert d.summary.dp_source == "dp column"


def test_dp_from_inlet_minus_outlet_and_back_pressure():
    log = _log("0,10,1", "1,10,2", "2,10,3", header="Time (s),P_in (bar),P_out (bar)")
    np.testing.assert_allclose(derive(log, _meta()).dp_pa, [9e5, 8e5, 7e5])
    log = _log("0,10", "1,11", "2,12", header="Time (s),P_in (bar)")
    d = derive(log, _meta(back_pressure_pa=1e6))
    np.testing.assert_allclose(d.dp_pa, [0, 1e5, 2e5])
    assert d.summary.dp_source == "p_in - back_pressure_pa"
    with pytest.raises(IngestError) as info:
        derive(log, _meta())
    assert info.value.field == "back_pressure_pa"


def test_pvi_trapezoid():
    # rate 60 cm3/h for 2 h, then a step to 120 cm3/h: int q dt = 120 cm3 + (60+120)/2 * 1 h = 210 cm3
    log = _log("0,1,60", "60,1,60", "120,1,60", "180,1,120", header="Time (min),dP (bar),Rate (cm3/h)")
    d = derive(log, _meta(pore_volume_m3=150e-6))
    np.testing.assert_allclose(d.pvi, [0, 60 / 150, 120 / 150, 210 / 150])
    assert d.summary.pvi_end == pytest.approx(1.4)
    assert d.summary.rate_source == "column"


def test_flags():
    log = _log(
        "0,1,60",
        "2,290,60",  # 290 bar = 29 MPa > 28 MPa
        "4,0,60",  # dP = 0
        "6,1,61",  # rate +1.67 % > 1 %
        "8,1,61.5",  # +0.8 %: not a change
        "20,1,61.5",  # step 12 min > 3 x median 2 min
        header="Time (min),dP (bar),Rate (cm3/h)",
    )
    d = derive(log, _meta())
    f = d.flags
    assert f[0] == 0
    assert f[1] == PRESSURE_OVER_LIMIT | SPIKE  # 1 -> 290 -> 0 bar: both jumps far beyond the noise
    assert f[2] == NONPOSITIVE_DP and math.isnan(d.k_m2[2])
    assert f[3] == RATE_CHANGE
    assert f[4] == 0
    assert f[5] == LOGGING_GAP
    assert d.summary.n_flagged == {"pressure_over_limit": 1, "nonpositive_dp": 1, "rate_change": 1,
                                   "logging_gap": 1, "missing_value": 0, "spike": 1}
    # the over-limit point is left out of K0: median of K at rows 0, 3, 4
    assert d.summary.k0_m2 == pytest.approx(np.median(d.k_m2[[0, 3, 4]]))
    assert FLAG_BITS == {"pressure_over_limit": 1, "nonpositive_dp": 2, "rate_change": 4, "logging_gap": 8,
                         "missing_value": 16, "spike": 32}


def test_negative_dp_gives_nan_k():
    d = derive(_log("0,1", "2,-1", "4,1"), _meta())
    assert math.isnan(d.k_m2[1]) and d.flags[1] == NONPOSITIVE_DP


def test_k0_given_and_baseline_window():
    log = _log("0,1", "2,1", "4,2", "6,4")
    d = derive(log, _meta(k0_m2=1e-9))
    assert d.summary.k0_source.startswith("given")
    np.testing.assert_allclose(d.k_over_k0, d.k_m2 / 1e-9)
    d = derive(log, _meta(baseline_start_s=200, baseline_end_s=400))  # rows at 240 s and 360 s
    assert d.summary.baseline_n_points == 2
    assert d.summary.k0_m2 == pytest.approx(np.median(d.k_m2[[2, 3]]))
    with pytest.raises(IngestError) as info:
        derive(log, _meta(baseline_start_s=1000, baseline_end_s=2000))
    assert info.value.field == "baseline_start_s"


def test_no_rate_anywhere():
    with pytest.raises(IngestError) as info:
        derive(_log("0,1", "2,1", "4,1"), build_metadata({}, {"name": "t", "viscosity_pa_s": 1e-3}))
    assert info.value.field == "rate_m3_s"


def test_no_valid_point_for_k0():
    with pytest.raises(IngestError) as info:
        derive(_log("0,0", "2,0", "4,-1"), _meta())
    assert info.value.field == "k0_m2"
