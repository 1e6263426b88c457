"""Who may call what: every operation in the OpenAPI document against every role.

The policy table must name every operation, so an endpoint added later without an entry
fails here until its access rule is decided.
"""

from __future__ import annotations

import json
import re

import pytest
from fastapi.testclient import TestClient

from backend.api.deps import SESSION_COOKIE
from tests.synthetic import metadata_for, slim_tube_log

PUBLIC, VIEWER, STAFF, ADMIN = None, "viewer", "staff", "admin"
RANK = {PUBLIC: -1, VIEWER: 0, STAFF: 1, ADMIN: 2}

POLICY = {
    "login": PUBLIC, "logout": PUBLIC, "get_health": PUBLIC,
    "get_current_user": VIEWER,
    "create_token": VIEWER, "list_tokens": VIEWER, "revoke_token": VIEWER,
    "list_users": ADMIN, "create_user": ADMIN, "update_user": ADMIN,
    "create_experiment": STAFF, "preview_experiment": STAFF,
    "create_experiments_batch": STAFF,
    "list_experiments": VIEWER, "get_experiment": VIEWER,
    "get_experiment_permeability": VIEWER, "get_experiment_raw_file": VIEWER,
    "delete_experiment": ADMIN, "update_experiment": STAFF,
    "create_fit": STAFF, "list_experiment_fits": VIEWER, "get_fit": VIEWER, "list_models": VIEWER,
    "create_comparison": STAFF, "list_experiment_comparisons": VIEWER, "get_comparison": VIEWER,
    "create_joint_fit": STAFF, "list_joint_fits": VIEWER, "get_joint_fit": VIEWER,
    "list_jobs": VIEWER, "get_job": VIEWER, "cancel_job": STAFF,
    "list_simulation_parameters": VIEWER, "estimate_simulation": VIEWER,
    "create_simulation": STAFF, "list_simulations": VIEWER, "get_simulation": VIEWER,
    "cancel_simulation": STAFF, "rerun_simulation": STAFF, "get_simulation_series": VIEWER,
    "list_simulation_snapshots": VIEWER, "get_simulation_snapshot": VIEWER,
    "get_simulation_cell_fit": VIEWER, "get_simulation_prediction": VIEWER,
    "create_sweep": STAFF, "list_sweeps": VIEWER, "get_sweep": VIEWER,
    "list_simulation_presets": VIEWER, "create_simulation_from_file": STAFF,
    "get_simulation_config": VIEWER,
    "list_literature_runs": VIEWER, "get_literature_run": VIEWER,
    "create_calibration": STAFF, "list_calibrations": VIEWER, "get_calibration": VIEWER,
    "cancel_calibration": STAFF, "create_calibration_prediction": STAFF,
    "list_calibration_predictions": VIEWER, "get_calibration_prediction": VIEWER,
}


def operations(app) -> list[tuple[str, str, str]]:
    spec = app.openapi()
    return [(op["operationId"], method.upper(), path)
            for path, item in spec["paths"].items() for method, op in item.items()]


def test_policy_names_every_operation(app) -> None:
    ids = {op_id for op_id, _, _ in operations(app)}
    assert ids - set(POLICY) == set(), "new endpoints need an access rule in POLICY"
    assert set(POLICY) - ids == set(), "POLICY names operations that no longer exist"


@pytest.mark.parametrize("who", ["anonymous", "viewer", "staff", "admin"])
def test_each_role_against_each_endpoint(app, accounts, who, idle_queue) -> None:
    account = accounts.get(who)
    role = account.role if account else PUBLIC
    with TestClient(app, headers=account.headers if account else None) as client:
        for op_id, method, path in operations(app):
            url = re.sub(r"\{[^}]+\}", "987654", path)
            response = client.request(method, url, json={} if method in ("POST", "PATCH") else None)
            needed = POLICY[op_id]
            if RANK[role] < RANK[needed]:
                expected = 401 if account is None else 403
                assert response.status_code == expected, (who, op_id, response.text)
                assert set(response.json()) == {"detail"}  # an error, never data
            else:
                assert response.status_code not in (401, 403), (who, op_id, response.text)


def _upload(client) -> dict:
    raw, truth = slim_tube_log(n_points=30)
    response = client.post("/api/v1/experiments", files={"file": ("l.csv", raw)},
                           data={"metadata": json.dumps(metadata_for(truth))})
    assert response.status_code == 201, response.text
    return response.json()


def test_ownership_of_jobs(app, accounts, client, admin_client, idle_queue) -> None:
    experiment = _upload(client)
    assert experiment["owner_id"] == accounts["staff"].id
    job = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                      json={"model": "slim_tube"}).json()["job"]
    assert job["owner_id"] == accounts["staff"].id
    with TestClient(app, headers=accounts["staff2"].headers) as other:
        refused = other.post(f"/api/v1/jobs/{job['id']}/cancel")
        assert refused.status_code == 403 and "another user" in refused.json()["detail"]
        assert other.get(f"/api/v1/jobs/{job['id']}").status_code == 200  # reads are open
    assert admin_client.post(f"/api/v1/jobs/{job['id']}/cancel").json()["status"] == "cancelled"


def _signed_in_browser(app, account) -> TestClient:
    browser = TestClient(app, base_url="https://testserver")
    response = browser.post("/api/v1/auth/login",
                            json={"email": account.email, "password": account.password})
    assert response.status_code == 200, response.text
    return browser


def test_personal_token_shown_once_and_revoked_at_once(app, accounts) -> None:
    viewer_client = _signed_in_browser(app, accounts["viewer"])
    made = viewer_client.post("/api/v1/tokens", json={"name": "my script"})
    assert made.status_code == 201
    secret = made.json()["token"]
    assert secret.startswith("stp_") and made.json()["prefix"] == secret[:12]
    listed = viewer_client.get("/api/v1/tokens").json()
    assert any(t["id"] == made.json()["id"] for t in listed)
    assert all("token" not in t for t in listed) and secret not in str(listed)
    with TestClient(app, headers={"Authorization": f"Bearer {secret}"}) as script:
        assert script.get("/api/v1/auth/me").json()["email"] == accounts["viewer"].email
        assert script.delete(f"/api/v1/tokens/{made.json()['id']}").status_code == 204
        gone = script.get("/api/v1/experiments")
        assert gone.status_code == 401 and gone.headers["www-authenticate"] == "Bearer"
    with TestClient(app, headers=accounts["staff2"].headers) as stranger:
        assert stranger.delete(f"/api/v1/tokens/{accounts['viewer'].id}").status_code == 404


def test_personal_tokens_are_made_only_from_a_session(app, accounts, viewer_client,
                                                      db_session) -> None:
    """A token made with a token would outlive its parent's revocation: refused (item 7)."""
    from sqlalchemy import func, select

    from backend.db.tables import ApiToken

    before = db_session.scalar(select(func.count()).select_from(ApiToken))
    refused = viewer_client.post("/api/v1/tokens", json={"name": "child"})
    assert refused.status_code == 403 and "browser session" in refused.json()["detail"]
    assert db_session.scalar(select(func.count()).select_from(ApiToken)) == before


def test_garbage_and_unknown_tokens_are_401(anon_client) -> None:
    for value in ("Bearer nonsense", "Bearer stp_" + "x" * 43, "Basic dXNlcjpwYXNz", "Bearer "):
        response = anon_client.get("/api/v1/experiments", headers={"Authorization": value})
        assert response.status_code == 401, value


def test_deactivated_user_is_locked_out_at_once(app, admin_client) -> None:
    created = admin_client.post("/api/v1/users", json={
        "email": "Leaver@Lab.example", "password": "leaving-soon-passphrase", "role": "staff"})
    assert created.status_code == 201 and created.json()["email"] == "leaver@lab.example"
    assert admin_client.post("/api/v1/users", json={
        "email": "leaver@lab.example", "password": "leaving-soon-passphrase"}).status_code == 409
    with TestClient(app, base_url="https://testserver") as browser:
        assert browser.post("/api/v1/auth/login", json={
            "email": "leaver@lab.example", "password": "leaving-soon-passphrase"}).status_code == 200
        assert browser.get("/api/v1/auth/me").status_code == 200
        uid = created.json()["id"]
        assert admin_client.patch(f"/api/v1/users/{uid}", json={"is_active": False}).status_code == 200
        assert browser.get("/api/v1/auth/me").status_code == 401


def test_browser_session_cookie_flags_and_logout(app, accounts) -> None:
    staff = accounts["staff"]
    with TestClient(app, base_url="https://testserver") as browser:
        response = browser.post("/api/v1/auth/login",
                                json={"email": staff.email.upper(), "password": staff.password})
        assert response.status_code == 200
        cookie = response.headers["set-cookie"]
        assert cookie.startswith(f"{SESSION_COOKIE}=sts_")
        for flag in ("HttpOnly", "Secure", "SameSite=strict", "Path=/"):
            assert flag.lower() in cookie.lower(), cookie
        assert browser.get("/api/v1/auth/me").json()["role"] == "staff"
        secret = browser.cookies[SESSION_COOKIE]
        assert browser.post("/api/v1/auth/logout").status_code == 204
    with TestClient(app, base_url="https://testserver", cookies={SESSION_COOKIE: secret}) as replay:
        assert replay.get("/api/v1/auth/me").status_code == 401  # revoked, not only forgotten


def test_sign_in_is_rate_limited(app, accounts, settings) -> None:
    admin = accounts["admin"]
    with TestClient(app) as client:
        for _ in range(settings.login_max_failures):
            wrong = client.post("/api/v1/auth/login",
                                json={"email": admin.email, "password": "not the password"})
            assert wrong.status_code == 401 and "wrong" in wrong.json()["detail"]
        limited = client.post("/api/v1/auth/login",
                              json={"email": admin.email, "password": admin.password})
        assert limited.status_code == 429
        assert 0 < int(limited.headers["retry-after"]) <= settings.login_window_s
    # An unknown e-mail answers exactly like a wrong password (from another client address,
    # since the limiter also counts per client).
    with TestClient(app, client=("10.0.0.9", 5000)) as elsewhere:
        unknown = elsewhere.post("/api/v1/auth/login",
                                 json={"email": "nobody@lab.example", "password": "whatever"})
        assert unknown.status_code == 401 and unknown.json()["detail"] == "e-mail or password is wrong"


def test_admins_cannot_lock_themselves_out(admin_client, accounts) -> None:
    me = accounts["admin"].id
    assert admin_client.patch(f"/api/v1/users/{me}", json={"role": "viewer"}).status_code == 409
    assert admin_client.patch(f"/api/v1/users/{me}", json={"is_active": False}).status_code == 409


def test_cors_is_closed_by_default(anon_client) -> None:
    preflight = anon_client.options("/api/v1/experiments", headers={
        "Origin": "https://elsewhere.example", "Access-Control-Request-Method": "GET"})
    assert "access-control-allow-origin" not in preflight.headers
    simple = anon_client.get("/api/v1/health", headers={"Origin": "https://elsewhere.example"})
    assert "access-control-allow-origin" not in simple.headers
