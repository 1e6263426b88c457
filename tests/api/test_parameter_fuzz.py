"""Hypothesis over the run-parameter schema: no value within the documented ranges, alone or
in combination, may crash the estimate (issue 15, item 4). Every answer is a 200 or a 422
that names a field; any exception escaping the handler fails the test."""

from __future__ import annotations

import typing
from typing import Any, Literal

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from backend.api.deps import _settings, get_current_user
from backend.specs.simulations import SimilarityGroups, SimilarityGroups3D, SPHParameters

FLOAT_MAX = 1e300  # unbounded ranges: any finite positive value


def _float_strategy(info: Any) -> st.SearchStrategy[float]:
    lo, hi, exclude_min = -FLOAT_MAX, FLOAT_MAX, False
    for item in info.metadata:
        if getattr(item, "gt", None) is not None:
            lo, exclude_min = float(item.gt), True
        if getattr(item, "ge", None) is not None:
            lo = float(item.ge)
        if getattr(item, "le", None) is not None:
            hi = float(item.le)
    edges = [v for v in (lo, hi) if abs(v) < FLOAT_MAX and not (exclude_min and v == lo)]
    tiny = [lo * (1 + 1e-12) + 1e-300] if exclude_min else []
    return st.one_of(st.floats(lo, hi, exclude_min=exclude_min, allow_nan=False,
                               allow_infinity=False),
                     st.sampled_from(edges + tiny + [1e-200 if lo <= 0 else lo * 1e3][: hi >= 1e-200]))


def _int_strategy(info: Any) -> st.SearchStrategy[int]:
    lo, hi = -(2**31), 2**31 - 1
    for item in info.metadata:
        if getattr(item, "ge", None) is not None:
            lo = int(item.ge)
        if getattr(item, "gt", None) is not None:
            lo = int(item.gt) + 1
        if getattr(item, "le", None) is not None:
            hi = int(item.le)
    return st.integers(lo, hi)


def _strategy(info: Any) -> st.SearchStrategy[Any] | None:
    annotation = info.annotation
    args = typing.get_args(annotation)
    optional = type(None) in args
    if optional:
        annotation = next(a for a in args if a is not type(None))
    if typing.get_origin(annotation) is Literal:
        base: st.SearchStrategy[Any] = st.sampled_from(typing.get_args(annotation))
    elif annotation is bool:
        base = st.booleans()
    elif annotation is int:
        base = _int_strategy(info)
    elif annotation is float:
        base = _float_strategy(info)
    else:
        return None  # lists (snapshot times): tested elsewhere
    return st.one_of(st.none(), base) if optional else base


def _request_strategy(model: Any) -> st.SearchStrategy[dict[str, Any]]:
    fields = {name: s for name, info in model.model_fields.items()
              if (s := _strategy(info)) is not None}
    return st.fixed_dictionaries({}, optional=fields)


@pytest.fixture(scope="module")
def estimator(migrated):
    """The app in-process, signed in, with a small particle cap so each case is quick."""
    from backend.main import create_app
    from backend.settings import get_settings

    app = create_app()
    small = get_settings().model_copy(update={"sph_max_particles": 20_000})
    app.dependency_overrides[_settings] = lambda: small
    app.dependency_overrides[get_current_user] = lambda: type("U", (), {"id": 1, "role": "viewer"})()
    with TestClient(app, raise_server_exceptions=True) as client:
        yield client


def _check(client: TestClient, body: dict[str, Any]) -> None:
    response = client.post("/api/v1/simulations/estimate", json=body)
    assert response.status_code in (200, 422), (body, response.status_code, response.text)
    if response.status_code == 422:
        detail = response.json()["detail"]
        fields = [detail["field"]] if isinstance(detail, dict) else [e["loc"] for e in detail]
        assert all(fields), response.text


FUZZ = settings(max_examples=300, deadline=None, derandomize=True,
                suppress_health_check=list(HealthCheck))


@FUZZ
@given(parameters=_request_strategy(SPHParameters))
def test_parameters_never_crash_the_estimate(estimator, parameters) -> None:
    _check(estimator, {"parameters": parameters})


@FUZZ
@given(groups=_request_strategy(SimilarityGroups))
def test_groups_never_crash_the_estimate(estimator, groups) -> None:
    _check(estimator, {"groups": groups})


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(groups=_request_strategy(SimilarityGroups3D),
       n_beads=st.one_of(st.none(), st.integers(2, 16)))
def test_3d_groups_never_crash_the_estimate(estimator, groups, n_beads) -> None:
    """The 3-D groups over their ranges (a random pack's bead count kept to 16 of its 200:
    the pack is built for each example, 200 beads in about 5 s; the count is not a group)."""
    groups.pop("n_beads", None)
    if n_beads is not None:
        groups["n_beads"] = n_beads
    _check(estimator, {"dimension": 3, "groups_3d": groups})


@pytest.mark.parametrize("parameters", [{"dx": 5e-4}, {"D": 1e-200}, {"D": 1e-200, "S": 1e-2},
                                        {"mu": 1e-300}, {"g": 1e-300}, {"Dc": 0.0}])
def test_reported_cases(estimator, parameters) -> None:
    _check(estimator, {"parameters": parameters})


def test_reported_cases_name_their_fields(estimator) -> None:
    tiny_grain = estimator.post("/api/v1/simulations/estimate", json={"parameters": {"D": 1e-200}})
    assert tiny_grain.status_code == 422
    assert "need D >= 0.05 S" in tiny_grain.text and tiny_grain.json()["detail"][0]["loc"] == [
        "body", "parameters"]
    coarse = estimator.post("/api/v1/simulations/estimate", json={"parameters": {"dx": 5e-4}})
    assert coarse.status_code == 422 and coarse.json()["detail"]["field"] == "parameters.dx"


def test_an_unexpected_error_is_a_json_500(migrated, caplog) -> None:
    """The last-resort middleware answers (and logs) instead of letting the error escape."""
    from backend.main import create_app

    app = create_app()

    @app.get("/api/v1/test-boom")
    def boom() -> None:
        raise RuntimeError("deliberate")

    with TestClient(app, raise_server_exceptions=True) as client:
        response = client.get("/api/v1/test-boom")
        assert response.status_code == 500
        assert response.json()["detail"].startswith("internal error ")
        assert client.get("/api/v1/health").status_code == 200
    assert any("deliberate" in (r.exc_text or "") or r.exc_info for r in caplog.records)


def test_non_finite_inputs_in_a_422_are_written_as_text(estimator) -> None:
    response = estimator.post("/api/v1/simulations/estimate", content=b'{"parameters": {"mu": Infinity}}',
                              headers={"Content-Type": "application/json"})
    assert response.status_code == 422
