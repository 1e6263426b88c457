"""The committed OpenAPI document matches the app; regenerate with the command below."""

from backend.__main__ import OPENAPI_PATH, openapi_text


def test_openapi_document_is_current() -> None:
    assert OPENAPI_PATH.exists(), "run: python -m backend export-openapi"
    assert OPENAPI_PATH.read_text() == openapi_text(), (
        "openapi/openapi.json is stale: run `python -m backend export-openapi` and commit it"
    )


def test_operation_ids_are_stable_and_unique() -> None:
    import json

    spec = json.loads(openapi_text())
    ids = [op["operationId"] for path in spec["paths"].values() for op in path.values()]
    assert len(ids) == len(set(ids))
    assert {"create_experiment", "list_experiments", "get_experiment",
            "get_experiment_permeability", "delete_experiment", "create_fit", "get_job",
            "cancel_job"} <= set(ids)


def test_security_schemes_are_declared_on_protected_operations() -> None:
    import json

    spec = json.loads(openapi_text())
    assert set(spec["components"]["securitySchemes"]) == {"PersonalToken", "BrowserSession"}
    public = {"login", "logout", "get_health"}
    for item in spec["paths"].values():
        for op in item.values():
            declared = {name for requirement in op.get("security", []) for name in requirement}
            if op["operationId"] in public:
                assert not declared, op["operationId"]
            else:
                assert declared == {"PersonalToken", "BrowserSession"}, op["operationId"]
