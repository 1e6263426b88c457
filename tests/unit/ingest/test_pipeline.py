"""The API's entry point: whole uploads, errors only as IngestError, and the 100,000-row speed."""

import time

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from backend.ingest.errors import IngestError
from backend.ingest.parser import parse_log
from backend.ingest.pipeline import ingest

from .helpers import csv_bytes, raises_ingest


def test_ingest_merges_header_and_user_and_uses_unit_hints():
    raw = csv_bytes("Sample: from file", "Rate: 60 cm3/h", "Viscosity: 5 cP", "Time (min),dP",
                    "0,1", "2,1", "4,1")
    result = ingest(raw, {"name": "from user", "pressure_unit": "bar"})
    assert result.metadata.name == "from user"
    assert result.derived.k_m2[0] == np.float64(result.derived.k_m2[0])
    assert result.summary.k0_m2 == result.derived.k_m2[0]
    assert result.derived.dp_pa[0] == 1e5


def test_header_metadata_error_carries_its_line():
    raw = csv_bytes("Sample: x", "Viscosity: 1 cP", "Porosity: 3", "Time (s),dP (kPa)", "0,1", "1,1", "2,1")
    err = raises_ingest(ingest, raw, {"rate_m3_s": 1e-8})
    assert (err.field, err.line) == ("porosity", 3)


def test_metadata_must_be_a_mapping():
    err = raises_ingest(ingest, b"x", ["not", "a", "dict"])
    assert err.field == "metadata"


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(
    st.binary(max_size=400),
    st.lists(st.sampled_from(["Time (min)", "dP (bar)", "P_in (psi)", "0", "1,5", "2", "-1", "", "x",
                              "2024-03-05 10:00", "10:02", ";", ",", "\t", "\n", "#", "\r\n", ":", "="]),
             max_size=60).map(lambda parts: "".join(parts).encode()),
))
def test_any_bytes_parse_or_raise_ingest_error(raw):
    try:
        parse_log(raw)
    except IngestError as err:
        assert err.status_code in (415, 422)
        err.to_detail()
    try:
        ingest(raw, {"name": "p", "viscosity_pa_s": 1e-3, "rate_m3_s": 1e-8})
    except IngestError:
        pass


def test_100k_rows_parse_fast():
    body = "\n".join(f"{i * 120.0},{1000 + i * 0.01:.3f},{500.5},{1.25}" for i in range(100_000))
    raw = ("Time (s),P_in (psi),P_out (psi),Rate (mL/min)\n" + body + "\n").encode()
    best = min(_timed(raw) for _ in range(3))
    assert best < 0.5, f"parsing 100,000 rows took {best:.3f} s"


def _timed(raw: bytes) -> float:
    start = time.perf_counter()
    log = parse_log(raw)
    elapsed = time.perf_counter() - start
    assert log.n_rows == 100_000
    return elapsed
