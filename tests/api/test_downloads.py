"""Downloads: file names in Content-Disposition (item 5) and streamed series (item 2)."""

from __future__ import annotations

import csv
import io
import json
from urllib.parse import unquote

import numpy as np
import pytest

from backend.api.content_disposition import attachment
from tests.synthetic import metadata_for, slim_tube_log


def _upload(client, filename: str = "log.csv", n_points: int = 30) -> dict:
    raw, truth = slim_tube_log(n_points=n_points)
    response = client.post("/api/v1/experiments", files={"file": (filename, raw)},
                           data={"metadata": json.dumps(metadata_for(truth))})
    assert response.status_code == 201, response.text
    return response.json()


@pytest.mark.parametrize("name", ["данные-τ.csv", 'quote"and\\slash.csv', "tab\there.csv",
                                  "plain-name.csv", "€ 100 %.txt"])
def test_header_offers_the_exact_name(name: str) -> None:
    value = attachment(name)
    value.encode("latin-1")  # a header must be Latin-1 (here: ASCII)
    assert value.isascii()
    if "filename*=" in value:
        encoded = value.split("filename*=UTF-8''", 1)[1]
        assert unquote(encoded) == name.replace("\\", "_")
        fallback = value.split('filename="', 1)[1].split('"', 1)[0]
        assert '"' not in fallback and "\\" not in fallback
    else:
        assert value == f'attachment; filename="{name}"'


def test_raw_download_with_a_non_latin1_name(client) -> None:
    experiment = _upload(client, filename="данные-τ.csv")
    assert experiment["raw_filename"] == "данные-τ.csv"
    response = client.get(f"/api/v1/experiments/{experiment['id']}/raw")
    assert response.status_code == 200
    disposition = response.headers["content-disposition"]
    assert unquote(disposition.split("filename*=UTF-8''", 1)[1]) == "данные-τ.csv"
    assert 'filename="______-_.csv"' in disposition


def _stored(experiment_id: int) -> dict[str, np.ndarray]:
    from backend.db import series_store
    from backend.db.session import session_factory

    with session_factory()() as session:
        return series_store.load(session, experiment_id)


@pytest.mark.parametrize("chunk", [7, 64, 100_000])
def test_streamed_series_equal_the_stored_arrays(client, monkeypatch, chunk) -> None:
    """Chunk boundaries anywhere: every value reads back to the stored double exactly."""
    from backend.api import series_stream
    from backend.api.series_format import COLUMNS

    monkeypatch.setattr(series_stream, "CHUNK_POINTS", chunk)
    experiment = _upload(client, n_points=333)
    stored = _stored(experiment["id"])
    url = f"/api/v1/experiments/{experiment['id']}/permeability"
    response = client.get(url, params={"format": "csv", "columns": "all"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert len(rows) == 333
    body = client.get(url, params={"columns": "all"}).json()
    assert body["n_points"] == 333 and body["columns"] == list(rows[0])
    for name in body["columns"]:
        _unit, source, factor = COLUMNS[name]
        expected = stored[source] / factor if factor != 1.0 else stored[source]
        from_csv = np.array([float(r[name]) if r[name] else np.nan for r in rows])
        from_json = np.array([np.nan if v is None else v for v in body["data"][name]], dtype=float)
        np.testing.assert_array_equal(from_csv, expected.astype(float), err_msg=name)
        np.testing.assert_array_equal(from_json, expected.astype(float), err_msg=name)
    assert rows[0]["source_line"] == "3" and "." not in rows[0]["flags"]  # integers stay integers


def test_csv_cells_for_nan_and_integral_values() -> None:
    from backend.api.series_format import to_csv

    text = to_csv({"a": np.array([1.0, np.nan, 120.0, -0.5, 1e-20]),
                   "b": np.array([3, 0, 10, 7, 2**40], dtype=np.int64)})
    assert text == "a,b\n1.0,3\n,0\n120.0,10\n-0.5,7\n1e-20,1099511627776\n"
    mixed = to_csv({"i": np.array([1, 2]), "x": np.array([0.5, np.inf]), "j": np.array([4, 5])})
    assert mixed == "i,x,j\n1,0.5,4\n2,,5\n"
    assert to_csv({"x": np.array([])}) == "x\n"
