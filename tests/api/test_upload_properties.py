"""Whatever bytes are uploaded, the service answers 201 or a 4xx naming the problem: never a
5xx, never a hang (hypothesis deadline), and a rejected upload stores nothing."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sqlalchemy import func, select

from backend.db.tables import Experiment, SeriesArray

META = json.dumps({"name": "property", "rate_m3_s": 1.7e-8, "viscosity_pa_s": 1e-3})

# Raw bytes, and text that looks like a log (delimiters, digits, units, separators).
cell = st.one_of(st.from_regex(r"-?\d{1,4}([.,]\d{1,3})?", fullmatch=True),
                 st.sampled_from(["Time (min)", "P_in [bar]", "Outlet Pressure (psi)", "dP (kPa)",
                                  "nan", "", "2024-03-05 10:02", "#", "x:y"]))
line = st.tuples(st.sampled_from([",", ";", "\t"]), st.lists(cell, min_size=1, max_size=5)).map(
    lambda parts: parts[0].join(parts[1]))
log_like = st.lists(line, max_size=8).map(lambda lines: "\n".join(lines).encode())
uploads = st.one_of(st.binary(max_size=2000), log_like)


@settings(max_examples=120, deadline=2000, suppress_health_check=list(HealthCheck))
@given(raw=uploads)
def test_any_upload_is_stored_or_rejected_with_a_4xx(client, db_session, raw: bytes) -> None:
    before = db_session.scalar(select(func.count()).select_from(Experiment))
    before_series = db_session.scalar(select(func.count()).select_from(SeriesArray))
    response = client.post("/api/v1/experiments", files={"file": ("f.csv", raw)},
                           data={"metadata": META})
    assert response.status_code in (200, 201) or 400 <= response.status_code < 500, response.text
    after = db_session.scalar(select(func.count()).select_from(Experiment))
    if response.status_code >= 400:
        detail = response.json()["detail"]
        assert detail["message"]
        assert after == before
        assert db_session.scalar(select(func.count()).select_from(SeriesArray)) == before_series
