"""The sign-in rate limit counts per account and per address independently (issue 15 item 1).

A success clears only its own account's failures; an address lock-out lets through a browser
that has signed in to the account before (known-device cookie), so the users behind one NAT
address are not locked out by someone else's failures.
"""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from backend.api.deps import _settings
from backend.auth.devices import DEVICE_COOKIE

LOGIN = "/api/v1/auth/login"


@pytest.fixture
def limited_app(app, settings):
    """Small limits so the tests stay short: 3 per account, 6 per address."""
    small = settings.model_copy(update={"login_max_failures": 3,
                                        "login_max_failures_per_address": 6})
    app.dependency_overrides[_settings] = lambda: small
    yield app
    app.dependency_overrides.clear()


def _browser(app, address: str) -> TestClient:
    return TestClient(app, base_url="https://testserver", client=(address, 5000))


def _try(client: TestClient, account, password: str | None = None) -> int:
    return client.post(LOGIN, json={"email": account.email,
                                    "password": password or "not the password"}).status_code


def test_a_success_on_another_account_does_not_clear_failures(limited_app, accounts) -> None:
    admin, viewer = accounts["admin"], accounts["viewer"]
    with _browser(limited_app, "10.1.0.1") as attacker:
        codes = []
        for _ in range(3):  # the old bypass: wrong admin guesses, then one good viewer sign-in
            codes += [_try(attacker, admin), _try(attacker, admin)]
            assert _try(attacker, viewer, viewer.password) == 200
        # 3 failures against the admin: locked after the third, whatever the viewer did
        assert codes[:3] == [401, 401, 401] and set(codes[3:]) == {429}, codes
        assert _try(attacker, admin, admin.password) == 429
    # The account lock holds from every address (guessing one password from many is slow too)
    with _browser(limited_app, "10.1.0.2") as elsewhere:
        response = elsewhere.post(LOGIN, json={"email": admin.email, "password": admin.password})
        assert response.status_code == 429 and "this account" in response.json()["detail"]
        assert 0 < int(response.headers["retry-after"]) <= 300


def test_success_clears_its_own_account(limited_app, accounts) -> None:
    staff = accounts["staff"]
    with _browser(limited_app, "10.2.0.1") as browser:
        for _ in range(4):  # two typos then the right password, twice over: never locked
            assert [_try(browser, staff), _try(browser, staff)] == [401, 401]
            assert _try(browser, staff, staff.password) == 200


def test_address_lock_out_spares_known_browsers(limited_app, accounts) -> None:
    staff, staff2, viewer = accounts["staff"], accounts["staff2"], accounts["viewer"]
    address = "10.3.0.1"  # a lab behind one NAT address
    with _browser(limited_app, address) as colleague:
        assert _try(colleague, staff2, staff2.password) == 200  # signed in before: known
        assert colleague.cookies.get(DEVICE_COOKIE)
    with _browser(limited_app, address) as sprayer:
        # spraying: two guesses each at many e-mails stays under every account's limit
        codes = [_try(sprayer, type("A", (), {"email": f"user{k}@lab.example"}))
                 for k in range(3) for _ in range(2)]
        assert codes == [401] * 6
        assert _try(sprayer, type("A", (), {"email": "user9@lab.example"})) == 429
        refused = sprayer.post(LOGIN, json={"email": viewer.email, "password": viewer.password})
        assert refused.status_code == 429 and "this address" in refused.json()["detail"]
    # A browser new to the account is refused like the sprayer ...
    with _browser(limited_app, address) as newcomer:
        assert _try(newcomer, staff, staff.password) == 429
    # ... the colleague's browser, known to its account, still signs in
    with _browser(limited_app, address) as colleague_again:
        colleague_again.cookies.set(DEVICE_COOKIE, colleague.cookies.get(DEVICE_COOKIE),
                                    domain="testserver.local", path=LOGIN)
        assert _try(colleague_again, staff2, staff2.password) == 200
        # its cookie vouches only for its own account
        assert _try(colleague_again, staff, staff.password) == 429
    # and a different address is unaffected
    with _browser(limited_app, "10.3.0.2") as other_site:
        assert _try(other_site, viewer, viewer.password) == 200


def test_device_cookie_cannot_be_forged(limited_app, accounts) -> None:
    from backend.auth import devices

    class Fake:
        id = accounts["viewer"].id
        password_hash = "$argon2id$guessed"
    forged = devices.issue(Fake(), 3600)
    with _browser(limited_app, "10.4.0.1") as sprayer:
        for k in range(6):
            _try(sprayer, type("A", (), {"email": f"x{k}@lab.example"}))
        sprayer.cookies.set(DEVICE_COOKIE, forged, domain="testserver.local", path=LOGIN)
        viewer = accounts["viewer"]
        assert _try(sprayer, viewer, viewer.password) == 429
