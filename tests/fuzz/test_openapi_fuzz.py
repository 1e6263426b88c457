"""Schemathesis against the running service, driven by the committed openapi/openapi.json,
with every check: no 5xx, every response matching its documented status, content type and
schema, invalid data refused, valid data not refused with a status the API does not use
for semantic refusals.

Bounded: 25 examples per operation, 150 for the four operations that take run parameters
(50 did not find issue 15's ``D = 1e-200`` crash, 100 did; this configuration finds it in
three of the four on the code before the fix), at most 1,675 cases in all;
about 2 minutes on two shared cores (see docs/service.md). Run as the live service's
admin; the token-revoking operation is left out so the run keeps its credentials.
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.config import SchemathesisConfig

from backend.__main__ import OPENAPI_PATH
from tests.fuzz.conftest import FUZZ_TOKEN

#: Statuses a schema-valid request may rightly get: the schema cannot say that an upload
#: must be a pressure log (415, 422), that an id exists (404), that a job is still
#: cancellable (409), that a cross-field rule holds (422) or that a limit is not reached
#: (429; 403 for a token made with a token). 400, 405 and every 5xx stay failures.
ACCEPTABLE_FOR_VALID_DATA = ["2xx", "403", "404", "409", "413", "415", "422", "429"]

def _config(*extra: str) -> SchemathesisConfig:
    return SchemathesisConfig.from_dict({"checks": {"positive_data_acceptance": {
        "expected-statuses": [*ACCEPTABLE_FOR_VALID_DATA, *extra]}}})


def _schema(config: SchemathesisConfig):  # noqa: ANN202
    # A fresh load for each selection: derived schemas share their filters.
    return schemathesis.openapi.from_path(OPENAPI_PATH, config=config).exclude(
        operation_id="revoke_token")


PARAMETER_OPERATIONS = ("^(estimate_simulation|create_simulation|create_sweep|"
                        "rerun_simulation)$")
general = _schema(_config()).exclude(operation_id_regex=PARAMETER_OPERATIONS).exclude(
    operation_id="login")
parameters = _schema(_config()).include(operation_id_regex=PARAMETER_OPERATIONS)
# sign-in: a well-formed e-mail and password that are no account's are rightly a 401
login = _schema(_config("401")).include(operation_id="login")


@general.auth()
@parameters.auth()
@login.auth()
class PersonalToken:
    """Sign every case in with the live service's admin token (so auth is not fuzzed away)."""

    def get(self, case, context) -> str:  # noqa: ANN001
        return FUZZ_TOKEN

    def set(self, case, data: str, context) -> None:  # noqa: ANN001
        case.headers = {**(case.headers or {}), "Authorization": f"Bearer {data}"}


def _check(case, fuzz_service) -> None:  # noqa: ANN001
    case.call_and_validate(base_url=fuzz_service.base_url)


@general.parametrize()
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case, fuzz_service) -> None:
    _check(case, fuzz_service)


@login.parametrize()
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_sign_in_conforms(case, fuzz_service) -> None:
    _check(case, fuzz_service)


@parameters.parametrize()
@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_run_parameter_operations_conform(case, fuzz_service) -> None:
    _check(case, fuzz_service)


def test_no_secrets_in_the_server_log(fuzz_service) -> None:
    """After all that traffic, the server's log holds neither the token nor a password."""
    import httpx

    httpx.post(f"{fuzz_service.base_url}/api/v1/auth/login",
               json={"email": "fuzz@lab.example", "password": "fuzzing-admin-passphrase"})
    log = fuzz_service.log_path.read_text(errors="replace")
    assert "/api/v1/auth/login" in log  # the log is the access log we think it is
    assert FUZZ_TOKEN not in log and FUZZ_TOKEN[4:] not in log
    assert "fuzzing-admin-passphrase" not in log and "sts_" not in log
