"""Schemathesis against the running service, driven by the committed openapi/openapi.json:
no 5xx, and every response matches its documented status, content type and schema."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import checks

from backend.__main__ import OPENAPI_PATH

from tests.fuzz.conftest import FUZZ_TOKEN

schema = schemathesis.openapi.from_path(OPENAPI_PATH)


@schema.auth()
class PersonalToken:
    """Sign every case in with the live service's admin token (so auth is not fuzzed away)."""

    def get(self, case, context) -> str:  # noqa: ANN001
        return FUZZ_TOKEN

    def set(self, case, data: str, context) -> None:  # noqa: ANN001
        case.headers = {**(case.headers or {}), "Authorization": f"Bearer {data}"}


@schema.parametrize()
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case, fuzz_service) -> None:
    # Every check but "schema-valid data must be accepted": a schema cannot say that an
    # upload must be a pressure log or that a model name must exist, so a schema-valid
    # request may rightly get 415 or 422. The answers are still checked against the schema.
    case.call_and_validate(base_url=fuzz_service.base_url,
                           excluded_checks=[checks.positive_data_acceptance])


def test_no_secrets_in_the_server_log(fuzz_service) -> None:
    """After all that traffic, the server's log holds neither the token nor a password."""
    import httpx

    httpx.post(f"{fuzz_service.base_url}/api/v1/auth/login",
               json={"email": "fuzz@lab.example", "password": "fuzzing-admin-passphrase"})
    log = fuzz_service.log_path.read_text(errors="replace")
    assert "/api/v1/auth/login" in log  # the log is the access log we think it is
    assert FUZZ_TOKEN not in log and FUZZ_TOKEN[4:] not in log
    assert "fuzzing-admin-passphrase" not in log and "sts_" not in log
