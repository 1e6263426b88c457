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
