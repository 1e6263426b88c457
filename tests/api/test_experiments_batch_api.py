"""Batch upload (POST /api/v1/experiments/batch) on the session's real database: each file's
outcome on its own, limits, roles, nothing half-stored."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select
from sqlalchemy.exc import OperationalError

from backend.api import deps
from backend.api.batch_upload import name_from_filename
from backend.db.tables import Experiment, ExperimentAudit, RawFile, SeriesArray
from backend.settings import Settings, get_settings
from tests.spreadsheets import xlsx_bytes
from tests.synthetic import metadata_for, slim_tube_log

URL = "/api/v1/experiments/batch"
BAD_LOG = (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n"
           b"0,1010,1000\n2,1011,1000\n4,abc,1000\n6,1013,1000\n")


def batch(client, files: list[tuple[str, bytes]], metadata: dict | str | None = None, **form):
    data = dict(form)
    if metadata is not None:
        data["metadata"] = metadata if isinstance(metadata, str) else json.dumps(metadata)
    return client.post(URL, files=[("files", (name, raw)) for name, raw in files], data=data)


def counts(db_session) -> tuple[int, ...]:
    db_session.expire_all()
    return tuple(db_session.scalar(select(func.count()).select_from(m))
                 for m in (Experiment, RawFile, SeriesArray, ExperimentAudit))


def shared(truth) -> dict:
    """Rate and viscosity for every file; no name, so each file names its own test."""
    meta = metadata_for(truth)
    del meta["name"]
    return meta


def workbook(n_points: int = 40, sheets: tuple[str, ...] = ("Export",)) -> bytes:
    """A workbook whose metadata block names the test and gives the temperature."""
    rows: list[list[object]] = [["Sample", "Workbook run"], ["Temperature", "60 C"], [],
                                ["Time (min)", "Inlet Pressure (psi)", "Outlet Pressure (psi)"]]
    rows += [[2.0 * i, 1010.0 + 0.1 * i, 1000.0] for i in range(n_points)]
    return xlsx_bytes({name: rows if k == len(sheets) - 1 else [["not", "this"]]
                       for k, name in enumerate(sheets)})


def test_mixed_batch_reports_each_file_in_order(client, db_session) -> None:
    good, truth = slim_tube_log(n_points=60)
    other, _ = slim_tube_log(n_points=45, k_fin_ratio=0.5)
    book = workbook()  # (a workbook's bytes hold the time it was written)
    response = batch(client, [("run-a.csv", good), ("book.xlsx", book),
                              ("broken.csv", BAD_LOG), ("run-a-again.csv", good),
                              ("run-b.csv", other)], shared(truth))
    assert response.status_code == 200, response.text
    body = response.json()
    assert (body["n_files"], body["n_created"], body["n_duplicates"], body["n_failed"]) == (5, 3, 1, 1)
    items = body["items"]
    assert [i["index"] for i in items] == [0, 1, 2, 3, 4]
    assert [i["filename"] for i in items] == ["run-a.csv", "book.xlsx", "broken.csv",
                                              "run-a-again.csv", "run-b.csv"]
    assert [i["status"] for i in items] == [201, 201, 422, 409, 201]

    csv_item, xlsx_item, bad, duplicate, last = items
    # A CSV and a workbook in one batch, each derived as a single upload would be.
    assert csv_item["experiment"]["name"] == "run-a"  # no name anywhere: the file name
    assert csv_item["experiment"]["n_points"] == 60 and csv_item["detail"] is None
    assert csv_item["experiment"]["summary"]["k0_m2"] == pytest.approx(truth.k0_m2, rel=1e-3)
    assert xlsx_item["experiment"]["name"] == "Workbook run"  # the file's own block names it
    assert xlsx_item["experiment"]["n_points"] == 40
    assert last["experiment"]["n_points"] == 45
    stored = client.get(xlsx_item["experiment"]["url"]).json()
    assert stored["parse"]["format"] == "xlsx" and stored["temperature_c"] == 60
    assert stored["metadata"]["viscosity_pa_s"] == truth.viscosity_pa_s  # shared metadata applied
    assert stored["owner_id"] is not None

    # The bad file's detail is the single upload's, naming the file, line and column.
    assert bad["experiment"] is None
    assert bad["detail"]["file"] == "broken.csv"
    assert bad["detail"]["line"] == 4 and "Inlet" in bad["detail"]["column"]
    single = client.post("/api/v1/experiments", files={"file": ("broken.csv", BAD_LOG)},
                         data={"metadata": json.dumps(metadata_for(truth))})
    assert single.status_code == 422
    assert {k: v for k, v in bad["detail"].items() if k != "file"} == single.json()["detail"]

    # The same bytes with the same metadata, under another file name (so another default
    # name): 409 naming the experiment stored just before.
    assert duplicate["detail"]["existing_experiment_id"] == csv_item["experiment"]["id"]
    assert f"experiment {csv_item['experiment']['id']}" in duplicate["detail"]["message"]
    assert counts(db_session)[:2] == (3, 3)

    # The whole batch again: nothing new, every good file a 409.
    again = batch(client, [("run-a.csv", good), ("book.xlsx", book)], shared(truth)).json()
    assert [i["status"] for i in again["items"]] == [409, 409]
    assert [i["detail"]["existing_experiment_id"] for i in again["items"]] == [
        csv_item["experiment"]["id"], xlsx_item["experiment"]["id"]]
    assert counts(db_session)[:2] == (3, 3)


def test_shared_name_and_values_win_over_the_files_block_as_in_a_single_upload(client) -> None:
    raw, truth = slim_tube_log(n_points=30)
    body = batch(client, [("book.xlsx", workbook()), ("log.csv", raw)],
                 {**shared(truth), "name": "Series 7", "temperature_c": 25}).json()
    assert [i["status"] for i in body["items"]] == [201, 201]
    for item in body["items"]:
        assert item["experiment"]["name"] == "Series 7"
        assert client.get(item["experiment"]["url"]).json()["temperature_c"] == 25


def test_a_name_from_the_file_name_survives_a_correction(client) -> None:
    raw, truth = slim_tube_log(n_points=30)
    item = batch(client, [("C:\\lab\\exports\\flood 12.csv", raw)], shared(truth)).json()["items"][0]
    assert item["status"] == 201 and item["experiment"]["name"] == "flood 12"
    patched = client.patch(item["experiment"]["url"], json={
        "metadata": {"viscosity_pa_s": 2 * truth.viscosity_pa_s}, "reason": "remeasured"})
    assert patched.status_code == 200, patched.text
    assert patched.json()["name"] == "flood 12"
    assert patched.json()["k0_m2"] == pytest.approx(2 * item["experiment"]["summary"]["k0_m2"], rel=1e-9)


def test_shared_sheet_applies_to_workbooks_only(client) -> None:
    raw, truth = slim_tube_log(n_points=30)
    body = batch(client, [("two-sheets.xlsx", workbook(sheets=("Notes", "Run"))), ("log.csv", raw)],
                 shared(truth), sheet="Run").json()
    assert [i["status"] for i in body["items"]] == [201, 201], body
    assert client.get(body["items"][0]["experiment"]["url"]).json()["parse"]["sheet"] == "Run"
    wrong = batch(client, [("two-sheets.xlsx", workbook(sheets=("Notes", "Run")))], shared(truth),
                  sheet="Missing").json()["items"][0]
    assert wrong["status"] == 422 and wrong["detail"]["field"] == "sheet"
    assert "Notes" in wrong["detail"]["message"] + wrong["detail"].get("expected", "")


@pytest.mark.parametrize(("failure", "status"), [
    (RuntimeError("disk full (simulated)"), 500),
    (OperationalError("INSERT", {}, Exception("server closed the connection (simulated)")), 503)])
def test_a_file_failing_while_stored_leaves_nothing_and_the_rest_go_on(
        client, db_session, monkeypatch, failure, status) -> None:
    from backend.crud import experiments as crud_module

    real = crud_module.series_store.to_rows
    calls = []

    def failing_second(experiment_id, arrays):
        calls.append(experiment_id)
        if len(calls) == 2:
            raise failure
        return real(experiment_id, arrays)

    monkeypatch.setattr(crud_module.series_store, "to_rows", failing_second)
    logs = [slim_tube_log(n_points=20 + k) for k in range(3)]
    body = batch(client, [(f"f{k}.csv", raw) for k, (raw, _) in enumerate(logs)],
                 shared(logs[0][1])).json()
    assert [i["status"] for i in body["items"]] == [201, status, 201]
    assert "not stored" in body["items"][1]["detail"]["message"]
    assert "simulated" not in json.dumps(body)  # internals stay in the log
    assert body["n_failed"] == 1
    # Two experiments, each with its raw file, all its series and its upload audit entry;
    # nothing at all of the failed one (its experiment row had been flushed, then rolled back).
    n_series = len(db_session.scalars(select(SeriesArray.name).where(
        SeriesArray.experiment_id == body["items"][0]["experiment"]["id"])).all())
    assert n_series > 5
    assert counts(db_session) == (2, 2, 2 * n_series, 2)
    names = set(db_session.scalars(select(Experiment.name)))
    assert names == {"f0", "f2"}
    monkeypatch.setattr(crud_module.series_store, "to_rows", real)
    retry = batch(client, [("f1.csv", logs[1][0])], shared(logs[0][1])).json()["items"][0]
    assert retry["status"] == 201 and retry["experiment"]["n_points"] == 21


def _multipart(parts: list[tuple[str, str | None, bytes]]) -> tuple[bytes, str]:
    """A multipart body written by hand (httpx would percent-encode a file name's control
    characters; curl and scripts send them as they are)."""
    boundary = "batchboundary"
    body = b""
    for name, filename, content in parts:
        disposition = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        body += f"--{boundary}\r\nContent-Disposition: {disposition}\r\n\r\n".encode() + content + b"\r\n"
    return body + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


def test_file_names_with_control_characters_are_refused_per_file(client, db_session) -> None:
    logs = [slim_tube_log(n_points=20 + k)[0] for k in range(3)]
    _, truth = slim_tube_log(n_points=20)
    body, content_type = _multipart([
        ("metadata", None, json.dumps(shared(truth)).encode()),
        ("files", "bad\x1bname.csv", logs[0]), ("files", "tab\there.csv", logs[1]),
        ("files", "fine.csv", logs[2])])
    response = client.post(URL, content=body, headers={"content-type": content_type})
    assert response.status_code == 200, response.text
    items = response.json()["items"]
    assert [i["status"] for i in items] == [422, 422, 201]
    assert items[0]["filename"] == "bad\x1bname.csv"
    first = items[0]["detail"]
    assert first["field"] == "file.filename" and "U+001B at position 3" in first["message"]
    assert "U+0009" in items[1]["detail"]["message"]
    assert counts(db_session)[0] == 1
    # Percent-encoded by the client (as browsers and httpx do), the name is only text.
    encoded = batch(client, [("odd\x01name.csv", logs[0])], shared(truth)).json()["items"][0]
    assert encoded["status"] == 201 and encoded["filename"] == "odd%01name.csv"


def _limited_app(**limits):
    from backend.main import create_app

    custom = Settings(**limits)
    app = create_app(custom)
    app.dependency_overrides[deps._settings] = lambda: custom
    return app


def test_too_many_files_refuses_the_whole_batch(accounts, db_session) -> None:
    assert get_settings().batch_max_files == 50
    raw, truth = slim_tube_log(n_points=20)
    app = _limited_app(batch_max_files=2)
    with TestClient(app, headers=accounts["staff"].headers) as client:
        response = batch(client, [("a.csv", raw), ("b.csv", raw + b"\n"), ("c.csv", raw + b"\n\n")],
                         shared(truth))
        assert response.status_code == 422
        detail = response.json()["detail"]
        assert detail["field"] == "files" and "3 files" in detail["message"]
        assert "at most 2" in detail["expected"]
        assert counts(db_session) == (0, 0, 0, 0)
        assert batch(client, [("a.csv", raw), ("b.csv", raw + b"\n")],
                     shared(truth)).json()["n_created"] == 2


def test_per_file_size_limit_and_batch_body_limit(accounts, db_session) -> None:
    small, truth = slim_tube_log(n_points=30)
    big, _ = slim_tube_log(n_points=2000)
    limit = 20_000
    assert len(small) < limit < len(big)
    app = _limited_app(max_upload_bytes=limit, batch_max_bytes=3 * limit)
    with TestClient(app, headers=accounts["staff"].headers) as client:
        # The batch body may exceed the single upload's limit; each file may not.
        body = batch(client, [("big.csv", big), ("small.csv", small)], shared(truth))
        assert body.status_code == 200, body.text
        big_item, small_item = body.json()["items"]
        assert big_item["status"] == 413 and big_item["detail"]["file"] == "big.csv"
        assert f"{limit} bytes" in big_item["detail"]["message"]
        assert small_item["status"] == 201
        assert len(big) + len(small) > limit  # so the body itself was over the ordinary limit
        # Over the batch body limit: refused whole, before any file is stored.
        medium, _ = slim_tube_log(n_points=600)
        assert 3 * len(medium) < 3 * limit < 4 * len(medium)
        over = batch(client, [(f"m{k}.csv", medium + b"\n" * k) for k in range(4)], shared(truth))
        assert over.status_code == 413, over.text
        assert f"{3 * limit} bytes" in over.json()["detail"]["message"]
        assert counts(db_session)[0] == 1
        # Three of them fit.
        fits = batch(client, [(f"m{k}.csv", medium + b"\n" * k) for k in range(3)], shared(truth))
        assert [i["status"] for i in fits.json()["items"]] == [201] * 3
        # The single upload keeps its own limit.
        single = client.post("/api/v1/experiments", files={"file": ("big.csv", big)},
                             data={"metadata": json.dumps(metadata_for(truth))})
        assert single.status_code == 413


def test_shared_metadata_must_be_an_object_and_files_are_required(client, db_session) -> None:
    raw, truth = slim_tube_log(n_points=20)
    for bad in ("not json", "[1, 2]"):
        response = batch(client, [("a.csv", raw)], bad)
        assert response.status_code == 422 and response.json()["detail"]["field"] == "metadata"
    assert client.post(URL, data={"metadata": "{}"}).status_code == 422
    # A bad shared value fails every file, each naming the field.
    items = batch(client, [("a.csv", raw), ("b.csv", raw + b"\n")],
                  {**shared(truth), "porosity": 2}).json()["items"]
    assert [(i["status"], i["detail"]["field"]) for i in items] == [(422, "porosity")] * 2
    assert counts(db_session) == (0, 0, 0, 0)


@pytest.mark.parametrize(("who", "expected"), [("viewer", 403), (None, 401)])
def test_viewers_and_anonymous_callers_store_nothing(app, accounts, db_session, who, expected) -> None:
    raw, truth = slim_tube_log(n_points=20)
    headers = accounts[who].headers if who else None
    with TestClient(app, headers=headers) as client:
        response = batch(client, [("a.csv", raw)], metadata_for(truth))
        assert response.status_code == expected and set(response.json()) == {"detail"}
    assert counts(db_session) == (0, 0, 0, 0)


def test_admin_may_batch_upload_and_owns_the_results(admin_client, accounts) -> None:
    raw, truth = slim_tube_log(n_points=20)
    item = batch(admin_client, [("a.csv", raw)], shared(truth)).json()["items"][0]
    assert item["status"] == 201
    assert admin_client.get(item["experiment"]["url"]).json()["owner_id"] == accounts["admin"].id


@pytest.mark.parametrize(("filename", "name"), [
    ("run 7.csv", "run 7"), ("C:\\lab\\run.8.xlsx", "run.8"), ("/tmp/log", "log"),
    (".hidden", ".hidden"), ("", "upload"), (" .csv", "upload"), ("x" * 300 + ".csv", "x" * 200)])
def test_the_name_a_file_name_gives(filename, name) -> None:
    assert name_from_filename(filename) == name
