"""Control characters in text fields: a 422 naming the field on SQLite and PostgreSQL alike,
and nothing stored (issue 15, item 3); the name filter's % and _ match themselves (item 7)."""

from __future__ import annotations

import json

import pytest
from sqlalchemy import func, select

from backend.db.tables import ApiToken, Experiment, Job, Sweep, User
from backend.specs.text import control_character_problem, first_control_character
from tests.synthetic import metadata_for, slim_tube_log

NUL = "\x00"


@pytest.fixture(autouse=True)
def _idle(idle_queue) -> None:
    """Nothing queued here may run."""


def _upload(client, name: str = "Run 7", filename: str = "log.csv", n_points: int = 30):
    raw, truth = slim_tube_log(n_points=n_points)
    meta = {**metadata_for(truth), "name": name}
    return client.post("/api/v1/experiments", files={"file": (filename, raw)},
                       data={"metadata": json.dumps(meta)})


def _field(response) -> str:
    detail = response.json()["detail"]
    if isinstance(detail, list):
        return ".".join(str(p) for p in detail[0]["loc"])
    return detail["field"]


def test_problem_names_the_character_and_position() -> None:
    assert control_character_problem("ok name") is None
    assert "U+0000 at position 3" in control_character_problem("abc\x00")
    assert control_character_problem("two\nlines") is not None
    assert control_character_problem("two\nlines\ttab", multiline=True) is None
    assert "U+0085" in control_character_problem("x\x85", multiline=True)
    assert first_control_character({"a": [1, {"b": "x\x07"}]})[0] == "a[1].b"


def test_anonymous_sign_in_with_nul_is_422(anon_client) -> None:
    response = anon_client.post("/api/v1/auth/login",
                                json={"email": f"admin@lab.example{NUL}", "password": "x"})
    assert response.status_code == 422, response.text
    assert _field(response) == "body.email" and "U+0000" in response.text


def test_name_filter_with_nul_is_422(client) -> None:
    response = client.get("/api/v1/experiments", params={"name": f"Run{NUL}"})
    assert response.status_code == 422, response.text
    assert _field(response) == "query.name"
    assert client.get("/api/v1/jobs", params={"kind": f"fit{NUL}"}).status_code == 422


@pytest.mark.parametrize("meta", [{"name": f"Run{NUL}7"}, {"notes": f"a{NUL}b"},
                                  {f"na{NUL}me": "x"}, {"extra": {"deep": [f"{NUL}"]}}])
def test_metadata_with_nul_is_422_and_nothing_stored(client, db_session, meta) -> None:
    raw, truth = slim_tube_log(n_points=30)
    response = client.post("/api/v1/experiments", files={"file": ("log.csv", raw)},
                           data={"metadata": json.dumps({**metadata_for(truth), **meta})})
    assert response.status_code == 422, response.text
    assert _field(response).startswith("metadata")
    assert db_session.scalar(select(func.count()).select_from(Experiment)) == 0


def test_file_name_with_control_character_is_422(client, db_session) -> None:
    # Written by hand: httpx would percent-encode the NUL of a file name.
    raw, _truth = slim_tube_log(n_points=30)
    boundary = "b0undary"
    body = (f'--{boundary}\r\nContent-Disposition: form-data; name="file"; '
            f'filename="log{NUL}.csv"\r\nContent-Type: text/csv\r\n\r\n').encode() + raw + (
            f"\r\n--{boundary}--\r\n").encode()
    response = client.post("/api/v1/experiments", content=body, headers={
        "Content-Type": f"multipart/form-data; boundary={boundary}"})
    assert response.status_code == 422, response.text
    assert _field(response) == "file.filename"
    assert db_session.scalar(select(func.count()).select_from(Experiment)) == 0


def test_token_and_user_names_with_nul_are_422(client, admin_client, db_session) -> None:
    before = db_session.scalar(select(func.count()).select_from(ApiToken))
    response = client.post("/api/v1/tokens", json={"name": f"script{NUL}"})
    assert response.status_code == 422 and _field(response) == "body.name"
    assert db_session.scalar(select(func.count()).select_from(ApiToken)) == before
    for body, field in (({"email": f"new{NUL}@lab.example", "password": "p" * 12}, "body.email"),
                        ({"email": "new@lab.example", "password": "p" * 12,
                          "full_name": f"A{NUL}B"}, "body.full_name")):
        response = admin_client.post("/api/v1/users", json=body)
        assert response.status_code == 422 and _field(response) == field, response.text
    assert db_session.scalar(select(User).where(User.email.like("new%"))) is None
    staff_id = db_session.scalar(select(User.id).where(User.email == "staff2@lab.example"))
    response = admin_client.patch(f"/api/v1/users/{staff_id}", json={"full_name": "\x1b[31m"})
    assert response.status_code == 422 and _field(response) == "body.full_name"


def test_run_and_sweep_names_with_nul_are_422(client, db_session) -> None:
    small = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1.25e-5, "t_end": 2e-3}
    response = client.post("/api/v1/simulations", json={"parameters": small, "name": f"r{NUL}"})
    assert response.status_code == 422 and _field(response) == "body.name"
    # notes may have line breaks and tabs, but no other control character
    response = client.post("/api/v1/simulations", json={"parameters": small,
                                                        "notes": f"line\n\tnext{NUL}"})
    assert response.status_code == 422 and _field(response) == "body.notes"
    response = client.post("/api/v1/sweeps", json={"name": f"s{NUL}", "base": small,
                                                   "vary": {"mu": [1e-3, 2e-3]}})
    assert response.status_code == 422 and _field(response) == "body.name"
    response = client.post("/api/v1/simulations/from-file",
                           files={"file": ("run.toml", b"[sph]\nt_end = 0.002\n")},
                           data={"name": f"x{NUL}"})
    assert response.status_code == 422, response.text
    assert db_session.scalar(select(func.count()).select_from(Sweep)) == 0
    assert db_session.scalar(select(func.count()).select_from(Job)) == 0


def test_comparison_label_with_nul_is_422(client, db_session) -> None:
    experiment = _upload(client).json()
    response = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons", json={
        "models": ["slim_tube", {"model": "long_tube", "label": f"L{NUL}"}]})
    assert response.status_code == 422, response.text
    locs = [e["loc"] for e in response.json()["detail"]]
    assert ["body", "models", 1, "ModelSpec", "label"] in locs, locs
    assert db_session.scalar(select(func.count()).select_from(Job)) == 0


def test_name_filter_treats_percent_and_underscore_literally(client) -> None:
    for name in ("100% oil", "1000 oil", "a_b", "axb"):
        assert _upload(client, name=name).status_code == 201
    def names(fragment: str) -> list[str]:
        page = client.get("/api/v1/experiments", params={"name": fragment}).json()
        return sorted(item["name"] for item in page["items"])
    assert names("100%") == ["100% oil"]
    assert names("a_b") == ["a_b"]
    assert names("_") == ["a_b"]
    assert names("%") == ["100% oil"]
    assert names("oil") == ["100% oil", "1000 oil"]
