"""Schemathesis against the running service, driven by the committed openapi/openapi.json:
no 5xx, and every response matches its documented status, content type and schema."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import checks

from backend.__main__ import OPENAPI_PATH

schema = schemathesis.openapi.from_path(OPENAPI_PATH)


@pytest.fixture
def service(fuzz_service):
    return fuzz_service


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case, service) -> None:
    # Every check but "schema-valid data must be accepted": a schema cannot say that an
    # upload must be a pressure log or that a model name must exist, so a schema-valid
    # request may rightly get 415 or 422. The answers are still checked against the schema.
    case.call_and_validate(base_url=service.base_url, headers=service.headers,
                           excluded_checks=[checks.positive_data_acceptance])
