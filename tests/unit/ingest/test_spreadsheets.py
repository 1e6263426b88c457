"""Spreadsheet uploads read as text exports do: round trips of numbers, gaps and dates."""

from datetime import datetime, timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from backend.ingest.darcy import MISSING_VALUE
from backend.ingest.pipeline import ingest
from backend.ingest.spreadsheet import sheet_as_text, spreadsheet_kind
from tests.spreadsheets import ods_bytes, xlsx_bytes

from .helpers import raises_ingest

WRITERS = {"xlsx": xlsx_bytes, "ods": ods_bytes}
META = {"name": "sheet", "viscosity_pa_s": 1e-3, "rate_m3_s": 1e-8}
# kPa, under the limit
finite = st.floats(min_value=1e-3, max_value=1e4, allow_nan=False, allow_infinity=False)


@pytest.mark.parametrize("kind", WRITERS)
def test_block_header_gaps_and_sheet_choice(kind):
    rows = [["Sample", "Run 7"], ["Rate", "60 cm3/h"], [],
            ["Time (min)", "Inlet Pressure (psi g)", "Outlet Pressure (psi g)"],
            [0, 110.0, 100.0], [2, None, 100.0], [4, "n/a", 100.0], [6, 113.5, 100.0]]
    raw = WRITERS[kind]({"Notes": [["nothing here"]], "Log": rows})
    assert spreadsheet_kind(raw) == kind
    result = ingest(raw, {"viscosity_pa_s": 1e-3}, sheet="Log")
    parsed = result.parsed
    assert (parsed.source_format, parsed.sheet) == (kind, "Log")
    assert result.metadata.name == "Run 7" and result.metadata.rate_m3_s == pytest.approx(60e-6 / 3600)
    np.testing.assert_allclose(parsed.time_s, [0, 120, 240, 360])
    assert parsed.source_line.tolist() == [5, 6, 7, 8]  # the sheet's rows
    assert (result.derived.flags & MISSING_VALUE).tolist() == [0, 16, 16, 0]
    assert [c.reference for c in parsed.columns[1:]] == ["gauge", "gauge"]
    same = ingest(raw, {"viscosity_pa_s": 1e-3}, sheet="2")
    np.testing.assert_array_equal(same.derived.k_m2, result.derived.k_m2)
    err = raises_ingest(ingest, raw, META, sheet="Missing")
    assert err.field == "sheet" and "Notes, Log" in err.expected


@pytest.mark.parametrize("kind", WRITERS)
def test_bad_cell_names_the_sheet_row(kind):
    raw = WRITERS[kind]({"S": [["Time (s)", "dP (bar)"], [0, 1.0], [1, "7O1"], [2, 1.0]]})
    err = raises_ingest(ingest, raw, META)
    assert (err.line, err.column, err.status_code) == (3, "dP (bar)", 422)


def test_sheet_named_for_a_text_log_is_refused():
    err = raises_ingest(ingest, b"Time (s),dP (bar)\n0,1\n1,1\n2,1\n", META, sheet="Log")
    assert err.field == "sheet"


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(sorted(WRITERS)),
       dp=st.lists(st.one_of(finite, st.none()), min_size=3, max_size=40),
       step=st.floats(min_value=0.5, max_value=1e4, allow_nan=False))
def test_numbers_and_gaps_round_trip(kind, dp, step):
    dp[0] = dp[0] or 1.0  # a first value (the parser needs a first data row with numbers)
    times = [i * step for i in range(len(dp))]
    raw = WRITERS[kind]({"Data": [["Time (s)", "dP (kPa)"], *([t, v] for t, v in zip(times, dp))]})
    parsed = ingest(raw, META).parsed
    np.testing.assert_allclose(parsed.time_s, np.array(times), rtol=1e-15)
    expected = np.array([np.nan if v is None else v * 1e3 for v in dp])
    np.testing.assert_allclose(parsed.dp_pa, expected, rtol=1e-15, equal_nan=True)
    assert parsed.missing.tolist() == [v is None for v in dp]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(sorted(WRITERS)),
       start=st.datetimes(min_value=datetime(1990, 1, 1),
                          max_value=datetime(2090, 1, 1)).map(lambda d: d.replace(microsecond=0)),
       steps=st.lists(st.integers(min_value=1, max_value=86400), min_size=2, max_size=30))
def test_dates_stored_as_spreadsheet_dates_read_as_timestamps(kind, start, steps):
    stamps = [start]
    for s in steps:
        stamps.append(stamps[-1] + timedelta(seconds=s))
    raw = WRITERS[kind]({"Data": [["Date Time", "dP (bar)"], *([t, 1.0 + i] for i, t in enumerate(stamps))]})
    text, _, _ = sheet_as_text(raw)
    assert text.decode().splitlines()[1].startswith(start.isoformat(sep=" "))
    parsed = ingest(raw, META).parsed
    assert parsed.start_time == start and parsed.time_kind == "datetime"
    np.testing.assert_allclose(parsed.time_s, [(t - start).total_seconds() for t in stamps], atol=1e-6)
