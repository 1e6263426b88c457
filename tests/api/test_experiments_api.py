"""The experiments API on the session's real database (PostgreSQL in CI, else SQLite)."""

from __future__ import annotations

import csv
import hashlib
import io
import json

import numpy as np
import pytest
from sqlalchemy import func, select

from backend.db.tables import Experiment, RawFile, SeriesArray
from tests.synthetic import metadata_for, slim_tube_log
from worker.models import slim_tube


def upload(client, raw: bytes, metadata: dict | str, filename: str = "log.csv"):
    data = {"metadata": metadata if isinstance(metadata, str) else json.dumps(metadata)}
    return client.post("/api/v1/experiments", files={"file": (filename, raw, "text/csv")},
                       data=data)


def stored_counts(db_session) -> tuple[int, int, int]:
    return tuple(db_session.scalar(select(func.count()).select_from(m))
                 for m in (Experiment, RawFile, SeriesArray))


def test_upload_derives_permeability_and_reads_back(client) -> None:
    raw, truth = slim_tube_log(n_points=120)
    response = upload(client, raw, metadata_for(truth, "Run A"))
    assert response.status_code == 201, response.text
    body = response.json()
    assert response.headers["location"] == f"/api/v1/experiments/{body['id']}"
    assert body["n_points"] == 120 and body["name"] == "Run A"
    # Noise-free log whose first points sit at K/K0 = 1 to 1e-4: K0 to 0.1 %.
    assert body["k0_m2"] == pytest.approx(truth.k0_m2, rel=1e-3)
    assert body["k0_md"] == pytest.approx(truth.k0_m2 / 9.8692e-16, rel=1e-3)
    assert body["raw_sha256"] == hashlib.sha256(raw).hexdigest()
    assert body["owner_id"] is not None
    t_end = 119 * 120.0
    assert body["pvi_end"] == pytest.approx(truth.rate_m3_s * t_end / truth.pore_volume_m3, rel=1e-6)

    series = client.get(body["permeability_url"], params={"columns": "all"}).json()
    assert series["n_points"] == 120
    data = {k: np.array(v, dtype=float) for k, v in series["data"].items()}
    assert series["units"]["k_md"] == "mD" and series["units"]["dp_pa"] == "Pa"
    expected = slim_tube(data["time_s"], truth.k_fin_ratio, truth.tau_s, truth.T_s)
    # Pressures were written with 5 decimals of psi: K/K0 good to about 1e-6.
    np.testing.assert_allclose(data["k_over_k0"] * body["k0_m2"] / truth.k0_m2, expected,
                               rtol=1e-5)
    np.testing.assert_allclose(data["k_md"] * 9.8692e-16, data["k_m2"], rtol=1e-12)
    np.testing.assert_allclose(data["dp_psi"] * 6894.757293168, data["dp_pa"], rtol=1e-12)

    again = client.get(f"/api/v1/experiments/{body['id']}").json()
    assert again["summary"]["front_transit_time_s"] == pytest.approx(truth.T_s, rel=1e-3)

    raw_back = client.get(f"/api/v1/experiments/{body['id']}/raw")
    assert raw_back.content == raw
    assert raw_back.headers["x-content-sha256"] == body["raw_sha256"]


def test_permeability_as_csv_by_query_and_accept_header(client) -> None:
    raw, truth = slim_tube_log(n_points=50)
    exp = upload(client, raw, metadata_for(truth)).json()
    by_query = client.get(f"{exp['permeability_url']}?format=csv&columns=all")
    by_accept = client.get(f"{exp['permeability_url']}?columns=all",
                           headers={"Accept": "text/csv"})
    assert by_query.headers["content-type"].startswith("text/csv")
    assert by_query.text == by_accept.text
    rows = list(csv.DictReader(io.StringIO(by_query.text)))
    assert len(rows) == 50
    as_json = client.get(exp["permeability_url"]).json()["data"]
    assert [float(r["k_over_k0"]) for r in rows] == pytest.approx(as_json["k_over_k0"], rel=1e-9)
    assert rows[0]["source_line"] == "3"


def test_permeability_column_selection(client) -> None:
    raw, truth = slim_tube_log(n_points=10)
    url = upload(client, raw, metadata_for(truth)).json()["permeability_url"]
    default = client.get(url).json()
    assert default["columns"] == ["time_s", "time_h", "pvi", "dp_pa", "rate_m3_s", "k_m2",
                                  "k_md", "k_over_k0", "flags"]
    picked = client.get(url, params={"columns": "k_over_k0,time_s"}).json()
    assert picked["columns"] == ["k_over_k0", "time_s"]
    assert picked["data"]["k_over_k0"] == default["data"]["k_over_k0"]
    bad = client.get(url, params={"columns": "k_over_k0,porosity"})
    assert bad.status_code == 422
    assert bad.json()["detail"]["field"] == "columns" and "porosity" in bad.json()["detail"]["message"]


def test_same_upload_twice_is_idempotent(client, db_session) -> None:
    raw, truth = slim_tube_log(n_points=40)
    first = upload(client, raw, metadata_for(truth))
    # Same file, same metadata written with another key order: the same record.
    reordered = json.dumps(dict(reversed(list(metadata_for(truth).items()))))
    second = upload(client, raw, reordered)
    assert (first.status_code, second.status_code) == (201, 200)
    assert first.json()["id"] == second.json()["id"]
    assert stored_counts(db_session)[0] == 1
    other = upload(client, raw, metadata_for(truth, "another name"))
    assert other.status_code == 201 and other.json()["id"] != first.json()["id"]


def test_list_filters_and_paginates(client) -> None:
    for i, day in enumerate(["2024-01-10", "2024-02-10", "2024-03-10"]):
        raw, truth = slim_tube_log(n_points=20, seed=i)
        meta = metadata_for(truth, f"Flood {i}") | {"test_date": day}
        assert upload(client, raw, meta).status_code == 201
    page = client.get("/api/v1/experiments", params={"limit": 2}).json()
    assert page["total"] == 3 and len(page["items"]) == 2
    rest = client.get("/api/v1/experiments", params={"limit": 2, "offset": 2}).json()
    assert len(rest["items"]) == 1
    assert {e["name"] for e in page["items"] + rest["items"]} == {"Flood 0", "Flood 1", "Flood 2"}
    named = client.get("/api/v1/experiments", params={"name": "flood 1"}).json()
    assert [e["name"] for e in named["items"]] == ["Flood 1"]
    dated = client.get("/api/v1/experiments",
                       params={"date_from": "2024-02-01", "date_to": "2024-02-28"}).json()
    assert [e["name"] for e in dated["items"]] == ["Flood 1"]


def test_delete_removes_everything(client, admin_client, db_session) -> None:
    raw, truth = slim_tube_log(n_points=30)
    exp = upload(client, raw, metadata_for(truth)).json()
    assert admin_client.delete(f"/api/v1/experiments/{exp['id']}").status_code == 204
    assert client.get(f"/api/v1/experiments/{exp['id']}").status_code == 404
    assert admin_client.delete(f"/api/v1/experiments/{exp['id']}").status_code == 404
    assert stored_counts(db_session) == (0, 0, 0)


@pytest.mark.parametrize(
    ("raw", "metadata", "expected_status", "expected"),
    [
        (b"", {"name": "x"}, None, {}),
        (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n0,1,0\n2,abc,0\n4,3,0\n",
         {"name": "x", "rate_m3_s": 1e-8, "viscosity_pa_s": 1e-3}, 422, {"line": 3}),
        (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n0,10,0\n2,11,0\n4,12,0\n",
         "{not json", 422, {"field": "metadata"}),
        (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n0,10,0\n2,11,0\n4,12,0\n",
         {"name": "x", "rate_m3_s": 1e-8, "viscosity_pa_s": 1e-3, "porosity": 1.5}, 422,
         {"field": "porosity"}),
    ],
    ids=["empty-file", "non-numeric-cell", "metadata-not-json", "porosity-out-of-range"],
)
def test_rejections_name_the_problem_and_store_nothing(client, db_session, raw, metadata,
                                                       expected_status, expected) -> None:
    response = upload(client, raw, metadata)
    assert 400 <= response.status_code < 500, response.text
    if expected_status:
        assert response.status_code == expected_status
    detail = response.json()["detail"]
    assert detail["message"]
    for key, value in expected.items():
        assert detail[key] == value, detail
    assert stored_counts(db_session) == (0, 0, 0)


def test_missing_file_field_is_422(client) -> None:
    response = client.post("/api/v1/experiments", data={"metadata": "{}"})
    assert response.status_code == 422
    assert any("file" in err["loc"] for err in response.json()["detail"])


def test_upload_over_limit_is_413_while_streaming(migrated, db_session, monkeypatch) -> None:
    from fastapi.testclient import TestClient

    from backend.main import create_app
    from backend.settings import Settings

    limit = 20_000
    app = create_app(Settings(max_upload_bytes=limit))
    raw, truth = slim_tube_log(n_points=2000)
    assert len(raw) > limit
    boundary = "testboundary"
    body = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"metadata\"\r\n\r\n"
            f"{json.dumps(metadata_for(truth))}\r\n--{boundary}\r\nContent-Disposition: "
            f"form-data; name=\"file\"; filename=\"big.csv\"\r\nContent-Type: text/csv\r\n\r\n"
            ).encode() + raw + f"\r\n--{boundary}--\r\n".encode()
    sent = []

    def chunks():  # no Content-Length: the limit must be enforced on the stream itself
        for i in range(0, len(body), 4096):
            sent.append(i)
            yield body[i:i + 4096]

    with TestClient(app) as client:
        declared = client.post("/api/v1/experiments", content=body, headers={
            "content-type": f"multipart/form-data; boundary={boundary}"})
        assert declared.status_code == 413
        streamed = client.post("/api/v1/experiments", content=chunks(), headers={
            "content-type": f"multipart/form-data; boundary={boundary}"})
        assert streamed.status_code == 413, streamed.text
        assert "limit" in streamed.json()["detail"]["message"]
    assert stored_counts(db_session) == (0, 0, 0)


def test_list_as_csv_defuses_formulas_in_text_but_keeps_numbers(client) -> None:
    raw, truth = slim_tube_log(n_points=20)
    meta = metadata_for(truth, "=HYPERLINK(\"http://evil\",\"x\")") | {
        "notes": "@SUM(A1:A9) and -2+3", "temperature_c": -12.5}
    assert upload(client, raw, meta).status_code == 201
    text = client.get("/api/v1/experiments", params={"format": "csv"}).text
    row = next(csv.DictReader(io.StringIO(text)))
    assert row["name"] == "'=HYPERLINK(\"http://evil\",\"x\")"
    assert row["notes"] == "'@SUM(A1:A9) and -2+3"
    assert row["temperature_c"] == "-12.5"  # a number, not defused
    assert float(row["k0_md"]) == pytest.approx(truth.k0_m2 / 9.8692e-16, rel=1e-3)
