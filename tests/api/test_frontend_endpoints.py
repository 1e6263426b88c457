"""Endpoints the pages need: upload preview, list sorting, the model catalogue."""

from __future__ import annotations

import json
import typing

import pytest

from backend.api.routes.experiments import SortKey
from backend.crud.experiments import SORTABLE
from tests.api.test_experiments_api import stored_counts, upload
from tests.synthetic import metadata_for, slim_tube_log
from worker.models import MODELS


def preview(client, raw: bytes, metadata: dict | str, filename: str = "log.csv"):
    data = {"metadata": metadata if isinstance(metadata, str) else json.dumps(metadata)}
    return client.post("/api/v1/experiments/preview",
                       files={"file": (filename, raw, "text/csv")}, data=data)


def test_preview_matches_what_saving_stores_and_stores_nothing(client, db_session) -> None:
    raw, truth = slim_tube_log(n_points=60)
    meta = metadata_for(truth, "Run P")
    response = preview(client, raw, meta, filename="run-p.csv")
    assert response.status_code == 200, response.text
    shown = response.json()
    assert stored_counts(db_session) == (0, 0, 0)
    assert shown["filename"] == "run-p.csv" and shown["n_points"] == 60
    columns = {c["role"]: c for c in shown["parse"]["columns"]}
    assert columns["time"]["unit"] == "min" and columns["time"]["unit_source"] == "header"
    assert columns["p_in"]["name"] == "Inlet Pressure (psi)" and columns["p_in"]["unit"] == "psi"
    assert shown["parse"]["delimiter"] == ","
    assert shown["existing_experiment_id"] is None
    rows = shown["rows"]
    assert rows["units"]["time_h"] == "h" and rows["units"]["k_md"] == "mD"
    assert all(len(rows["data"][c]) == 20 for c in rows["columns"])
    assert rows["data"]["source_line"][:2] == [3, 4]  # comment line, header, then data

    stored = upload(client, raw, meta, filename="run-p.csv").json()
    assert shown["k0_md"] == pytest.approx(stored["k0_md"], rel=1e-12)
    assert shown["final_k_over_k0"] == pytest.approx(stored["final_k_over_k0"], rel=1e-12)
    assert shown["summary"] == stored["summary"]
    assert shown["metadata"] == stored["metadata"]
    series = client.get(f"/api/v1/experiments/{stored['id']}/permeability",
                        params={"columns": "time_h,k_over_k0"}).json()["data"]
    assert rows["data"]["k_over_k0"] == pytest.approx(series["k_over_k0"][:20], rel=1e-12)
    assert rows["data"]["time_h"] == pytest.approx(series["time_h"][:20], rel=1e-12)
    again = preview(client, raw, meta).json()
    assert again["existing_experiment_id"] == stored["id"]


@pytest.mark.parametrize(
    ("raw", "metadata", "expected"),
    [
        (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n0,1,0\n2,abc,0\n4,3,0\n",
         {"name": "x", "rate_m3_s": 1e-8, "viscosity_pa_s": 1e-3},
         {"line": 3, "column": "Inlet Pressure (psi)"}),
        (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n0,10,0\n2,11,0\n4,12,0\n",
         {"name": "x", "rate_m3_s": 1e-8, "viscosity_pa_s": 1e-3, "porosity": 1.5},
         {"field": "porosity"}),
        (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n0,10,0\n2,11,0\n4,12,0\n",
         "[1, 2]", {"field": "metadata"}),
    ],
    ids=["bad-cell", "porosity-out-of-range", "metadata-not-object"],
)
def test_preview_answers_the_same_errors_as_saving(client, db_session, raw, metadata,
                                                   expected) -> None:
    shown, saved = preview(client, raw, metadata), upload(client, raw, metadata)
    assert shown.status_code == saved.status_code == 422
    assert shown.json() == saved.json()
    for key, value in expected.items():
        assert shown.json()["detail"][key] == value
    assert stored_counts(db_session) == (0, 0, 0)


def test_preview_needs_staff(viewer_client, anon_client) -> None:
    raw, truth = slim_tube_log(n_points=10)
    assert preview(viewer_client, raw, metadata_for(truth)).status_code == 403
    assert preview(anon_client, raw, metadata_for(truth)).status_code == 401


def test_list_sorts_by_each_column_with_empty_values_last(client) -> None:
    temperatures = [80.0, None, 20.0, 50.0]
    for i, temperature in enumerate(temperatures):
        raw, truth = slim_tube_log(n_points=20 + i, seed=i, k_fin_ratio=0.2 + 0.1 * i)
        meta = metadata_for(truth, f"Flood {'DBCA'[i]}") | {"test_date": f"2024-0{i + 1}-01"}
        if temperature is not None:
            meta["temperature_c"] = temperature
        assert upload(client, raw, meta).status_code == 201

    def names(**params) -> list[str]:
        page = client.get("/api/v1/experiments", params=params)
        assert page.status_code == 200, page.text
        return [e["name"] for e in page.json()["items"]]

    assert names(sort="name", order="asc") == ["Flood A", "Flood B", "Flood C", "Flood D"]
    assert names(sort="name", order="desc") == ["Flood D", "Flood C", "Flood B", "Flood A"]
    # D 80 C, B none, C 20 C, A 50 C; points D 20, B 21, C 22, A 23; dates D first.
    assert names(sort="temperature_c", order="asc") == ["Flood C", "Flood A", "Flood D", "Flood B"]
    assert names(sort="temperature_c", order="desc") == ["Flood D", "Flood A", "Flood C", "Flood B"]
    assert names(sort="n_points", order="desc") == ["Flood A", "Flood C", "Flood B", "Flood D"]
    assert names(sort="test_date", order="asc") == ["Flood D", "Flood B", "Flood C", "Flood A"]
    finals = [e["final_k_over_k0"] for e in client.get(
        "/api/v1/experiments", params={"sort": "final_k_over_k0", "order": "asc"}).json()["items"]]
    assert finals == sorted(finals)
    # Sorting and paging together: two pages cover every row once.
    first = names(sort="name", order="asc", limit=2)
    second = names(sort="name", order="asc", limit=2, offset=2)
    assert first + second == ["Flood A", "Flood B", "Flood C", "Flood D"]
    bad = client.get("/api/v1/experiments", params={"sort": "owner"})
    assert bad.status_code == 422 and "sort" in json.dumps(bad.json()["detail"])


def test_sort_keys_are_the_sortable_columns() -> None:
    assert set(typing.get_args(SortKey)) == set(SORTABLE)


def test_model_catalogue_lists_every_model_with_its_parameters(viewer_client, anon_client) -> None:
    response = viewer_client.get("/api/v1/models")
    assert response.status_code == 200, response.text
    catalogue = {m["name"]: m for m in response.json()}
    assert set(catalogue) == set(MODELS)
    slim = catalogue["slim_tube"]
    assert [p["name"] for p in slim["parameters"]] == list(MODELS["slim_tube"].parameter_names)
    k_fin = next(p for p in slim["parameters"] if p["name"] == "k_fin_ratio")
    assert (k_fin["lower"], k_fin["upper"], k_fin["unit"]) == (0.001, 1.0, "1")
    tau = next(p for p in slim["parameters"] if p["name"] == "tau")
    assert tau["upper"] is None and tau["unit"] == "s"
    assert anon_client.get("/api/v1/models").status_code == 401
