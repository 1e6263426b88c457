"""Experiments: upload a slim-tube log (or several in one batch), list, read, correct the
metadata, read the derived series, delete."""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

import orjson
from fastapi import (
    APIRouter,
    File,
    Form,
    HTTPException,
    Query,
    Request,
    Response,
    UploadFile,
    status,
)
from fastapi.responses import StreamingResponse

from backend.api import batch_upload
from backend.api.content_disposition import attachment
from backend.api.csv_export import rows_to_csv
from backend.api.deps import AdminUser, CurrentUser, SessionDep, SettingsDep, StaffUser, may_manage
from backend.api.lookups import experiment_or_404
from backend.api.schemas.batch import BatchResult
from backend.api.schemas.common import MAX_ID, IsoDate, Page, ResourceId
from backend.api.schemas.experiments import (
    AuditEntry,
    ExperimentListItem,
    ExperimentOut,
    ExperimentPatch,
    ExperimentPreview,
    PermeabilitySeries,
    PreviewRows,
)
from backend.api.series_format import (
    COLUMNS,
    DEFAULT_COLUMNS,
    build_columns,
    select_columns,
    units_of,
)
from backend.api.series_stream import SeriesReader
from backend.crud import experiments as crud
from backend.db.session import session_factory
from backend.db.tables import Experiment
from backend.ingest.darcy import FLAG_BITS
from backend.ingest.errors import IngestError
from backend.ingest.units import MILLIDARCY_M2
from backend.specs.text import Line, control_character_problem, first_control_character

router = APIRouter(prefix="/experiments", tags=["experiments"])


def to_out(experiment: Experiment, session: SessionDep | None = None) -> ExperimentOut:
    """The API shape of an experiment; its audit list when a session is given."""
    audit = crud.audit_of(session, experiment.id) if session is not None else []
    return ExperimentOut(
        audit=[AuditEntry.model_validate(a) for a in audit],
        segments=crud.segments_of(experiment),
        id=experiment.id,
        name=experiment.name,
        test_date=experiment.test_date,
        temperature_c=experiment.temperature_c,
        created_at=experiment.created_at,
        raw_filename=experiment.raw_filename,
        raw_sha256=experiment.raw_sha256,
        raw_size_bytes=experiment.raw_size_bytes,
        n_points=experiment.n_points,
        k0_m2=experiment.k0_m2,
        k0_md=experiment.k0_m2 / MILLIDARCY_M2,
        final_k_over_k0=experiment.final_k_over_k0,
        pvi_end=experiment.pvi_end,
        metadata=experiment.metadata_json,
        summary=experiment.summary_json,
        parse=experiment.parse_json,
        permeability_url=f"/api/v1/experiments/{experiment.id}/permeability",
        owner_id=experiment.owner_id,
    )


def to_list_item(experiment: Experiment) -> ExperimentListItem:
    return ExperimentListItem(
        id=experiment.id, name=experiment.name, test_date=experiment.test_date,
        temperature_c=experiment.temperature_c, created_at=experiment.created_at,
        n_points=experiment.n_points, k0_m2=experiment.k0_m2,
        k0_md=experiment.k0_m2 / MILLIDARCY_M2, final_k_over_k0=experiment.final_k_over_k0,
        pvi_end=experiment.pvi_end,
        mean_rate_m3_s=experiment.summary_json.get("mean_rate_m3_s"),
        owner_id=experiment.owner_id, url=f"/api/v1/experiments/{experiment.id}")


def _parse_metadata_field(text: str | None) -> dict[str, Any]:
    if text is None or not text.strip():
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise IngestError(
            f"metadata is not valid JSON: {exc.msg} at character {exc.pos}",
            field="metadata", expected="a JSON object of test metadata",
        ) from None
    if not isinstance(value, dict):
        raise IngestError("metadata must be a JSON object", field="metadata",
                          expected='a JSON object such as {"name": "Run 7"}')
    found = first_control_character(value)
    if found is not None:
        path, problem = found
        raise IngestError(f"metadata.{path}: {problem}", field=f"metadata.{path}",
                          expected="text without control characters")
    return value


def _upload_filename(file: UploadFile) -> str:
    """The uploaded file's name, refused (422) when it holds control characters."""
    name = file.filename or "upload"
    problem = control_character_problem(name)
    if problem:
        raise IngestError(f"file: the file name has a {problem}", field="file.filename",
                          expected="a file name without control characters")
    return name


def _content_type(file: UploadFile) -> str | None:
    """The declared content type, dropped when it is not plain printable text."""
    value = file.content_type
    return None if value is None or control_character_problem(value) else value[:200]


# What an upload (stored or only previewed) can be refused for.
UPLOAD_ERRORS: dict[int | str, dict] = {
    413: {"description": "File over the configured size limit"},
    415: {"description": "Unreadable encoding"},
    422: {"description": "The log or metadata cannot be used; detail names line/field"},
}


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=ExperimentOut,
    operation_id="create_experiment",
    responses={
        200: {"model": ExperimentOut, "description": "Identical upload already stored"},
        **UPLOAD_ERRORS,
    },
)
def create_experiment(
    session: SessionDep,
    user: StaffUser,
    response: Response,
    file: Annotated[UploadFile, File(description="The pressure log as exported by the lab")],
    metadata: Annotated[
        str | None, Form(description="JSON object of test metadata (name, rate, viscosity...)")
    ] = None,
    sheet: Annotated[str | None, Form(max_length=200, description="For a workbook (.xlsx, .ods): the "
                                      "sheet's name or 1-based number; the first sheet by default")] = None,
) -> ExperimentOut:
    """Upload a log with its metadata; the permeability curve is derived at once.

    The same file with the same metadata returns the stored record (200) instead of a copy.
    """
    user_metadata = _parse_metadata_field(metadata)
    filename = _upload_filename(file)
    raw = file.file.read()  # the size limit was enforced while the body streamed in
    experiment, created = crud.create_from_upload(
        session, raw, filename=filename, content_type=_content_type(file),
        user_metadata=user_metadata, owner_id=user.id, sheet=sheet,
    )
    if not created:
        response.status_code = status.HTTP_200_OK
    response.headers["Location"] = f"/api/v1/experiments/{experiment.id}"
    return to_out(experiment, session)


@router.post(
    "/batch",
    response_model=BatchResult,
    operation_id="create_experiments_batch",
    responses={
        200: {"description": "Every file's outcome in order (201, 409, 413, 415, 422...); the "
                             "request succeeded even when some files did not"},
        413: {"description": "Request body over the batch limit (BATCH_MAX_BYTES); nothing stored"},
        422: {"description": "Too many files, or the shared metadata is not a JSON object; "
                             "nothing stored"},
    },
)
def create_experiments_batch(
    session: SessionDep,
    user: StaffUser,
    settings: SettingsDep,
    files: Annotated[list[UploadFile], File(description="The pressure logs (text or workbooks), "
                                            "each stored as its own experiment")],
    metadata: Annotated[
        str | None, Form(description="JSON object of test metadata applied to every file, as "
                         "for create_experiment; without a name, each test is named by its "
                         "file's block, else by its file name")
    ] = None,
    sheet: Annotated[str | None, Form(max_length=200, description="For the workbooks in the "
                                      "batch: the sheet's name or 1-based number; text files "
                                      "ignore it")] = None,
) -> BatchResult:
    """Upload several logs with shared metadata; each good file becomes its own experiment
    (its own transaction) and each file's outcome is reported on its own, in order.

    Answers 200 with one entry per file (``status`` 201 stored, 409 already stored, 413 /
    415 / 422 refused with the single upload's detail plus the file name); a failing file
    stores nothing and never stops the others. More than ``BATCH_MAX_FILES`` files, or shared
    metadata that is not a JSON object, refuses the whole request (422) before any file.
    """
    refused = batch_upload.too_many_files(len(files), settings.batch_max_files)
    if refused is not None:
        raise refused
    shared = _parse_metadata_field(metadata)
    return batch_upload.store_batch(session, files, shared_metadata=shared, sheet=sheet,
                                    owner_id=user.id, max_bytes=settings.max_upload_bytes)


PREVIEW_ROWS = 20
PREVIEW_COLUMNS = ("source_line", "time_s", "time_h", "pvi", "p_in_pa", "p_out_pa", "dp_pa",
                   "dp_psi", "rate_cm3_h", "k_md", "k_over_k0", "flags")


@router.post(
    "/preview",
    response_model=ExperimentPreview,
    operation_id="preview_experiment",
    responses=UPLOAD_ERRORS,
)
def preview_experiment(
    session: SessionDep,
    _user: StaffUser,
    file: Annotated[UploadFile, File(description="The pressure log as exported by the lab")],
    metadata: Annotated[
        str | None, Form(description="JSON object of test metadata, as for create_experiment")
    ] = None,
    sheet: Annotated[str | None, Form(max_length=200, description="Workbook sheet, as for "
                                      "create_experiment")] = None,
) -> Response:
    """Parse and check an upload exactly as ``create_experiment`` would, storing nothing.

    Answers the detected columns with their units, the metadata as it would be used, the
    summary and the first rows, or the same 4xx error the upload would get.
    """
    user_metadata = _parse_metadata_field(metadata)
    _upload_filename(file)
    preview = crud.preview_upload(session, file.file.read(), user_metadata, sheet)
    head = {name: values[:PREVIEW_ROWS] for name, values in preview.arrays.items()}
    rows = build_columns(head, PREVIEW_COLUMNS)
    summary = preview.summary
    body = ExperimentPreview(
        filename=file.filename or "upload",
        n_points=int(preview.result.parsed.time_s.size),
        k0_md=float(summary["k0_m2"]) / MILLIDARCY_M2,
        final_k_over_k0=summary.get("final_k_over_k0"),
        pvi_end=summary.get("pvi_end"),
        metadata=preview.metadata, summary=summary, parse=preview.parse,
        warnings=list(preview.result.parsed.warnings),
        rows=PreviewRows(columns=list(rows), units=units_of(rows), data={}),
        existing_experiment_id=preview.existing_id,
    ).model_dump(mode="json")
    body["rows"]["data"] = rows  # numpy arrays, NaN as null, written by orjson
    return Response(orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


# The keys of crud.SORTABLE (checked by a test).
SortKey = Literal["created_at", "name", "test_date", "temperature_c", "n_points", "k0",
                  "final_k_over_k0", "pvi_end"]


LIST_CSV_COLUMNS = ("id", "name", "test_date", "temperature_c", "n_points", "k0_md",
                    "final_k_over_k0", "pvi_end", "mean_rate_m3_s", "created_at", "owner_id")


@router.get("", response_model=Page[ExperimentListItem], operation_id="list_experiments",
            responses={200: {"content": {"text/csv": {}},
                             "description": "JSON page (default) or CSV table of the page"}})
def list_experiments(
    session: SessionDep,
    _user: CurrentUser,
    settings: SettingsDep,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0,
    name: Annotated[Line | None, Query(max_length=200, description="Substring of the name "
                                       "(% and _ match themselves)")] = None,
    date_from: Annotated[IsoDate | None, Query(description="Test date on or after")] = None,
    date_to: Annotated[IsoDate | None, Query(description="Test date on or before")] = None,
    sort: Annotated[SortKey, Query(description="Column to sort by (k0: baseline K0)")] = "created_at",
    order: Annotated[Literal["asc", "desc"], Query(description="Sort direction; empty values "
                                                   "come last either way")] = "desc",
    format: Annotated[Literal["json", "csv"], Query(description="json or csv")] = "json",
) -> Page[ExperimentListItem] | Response:
    limit = min(limit, settings.page_size_max)
    rows, total = crud.list_experiments(session, limit=limit, offset=offset, name=name,
                                        date_from=date_from, date_to=date_to, sort=sort,
                                        order=order)
    items = [to_list_item(r) for r in rows]
    if format == "csv":
        table = [[getattr(e, c) for c in LIST_CSV_COLUMNS] + [r.metadata_json.get("notes")]
                 for e, r in zip(items, rows)]
        return Response(rows_to_csv((*LIST_CSV_COLUMNS, "notes"), table), media_type="text/csv",
                        headers={"Content-Disposition": attachment("experiments.csv")})
    return Page(items=items, total=total, limit=limit, offset=offset)


@router.get("/{experiment_id:int}", response_model=ExperimentOut, operation_id="get_experiment")
def get_experiment(session: SessionDep, _user: CurrentUser, experiment_id: ResourceId) -> ExperimentOut:
    return to_out(experiment_or_404(session, experiment_id), session)


@router.patch(
    "/{experiment_id:int}", response_model=ExperimentOut, operation_id="update_experiment",
    responses={403: {"description": "Another user's experiment (staff correct their own)"},
               409: {"description": "Another experiment holds the same file with this metadata"},
               422: {"description": "The corrected metadata cannot be used; detail names the field"}})
def update_experiment(session: SessionDep, user: StaffUser, experiment_id: ResourceId,
                      patch: ExperimentPatch) -> ExperimentOut:
    """Correct metadata without uploading again: the curve is derived again from the stored
    raw file, fits and comparisons made on the old curve are marked stale (kept), and the
    change (who, when, each field old and new, why) is added to the experiment's audit list.

    Staff correct their own experiments, admins anyone's. A change that leaves the metadata
    as used unchanged records nothing.
    """
    experiment = experiment_or_404(session, experiment_id)
    if not may_manage(user, experiment.owner_id):
        raise HTTPException(status.HTTP_403_FORBIDDEN,
                            f"experiment {experiment_id} belongs to another user; only an admin "
                            "may correct it")
    try:
        experiment, _changed = crud.update_metadata(session, experiment, patch.metadata,
                                                    user_id=user.id, reason=patch.reason)
    except IngestError:
        session.rollback()
        raise
    except crud.IdentityConflict as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, {
            "message": str(exc), "field": "metadata",
            "expected": f"metadata that differs from experiment {exc.other_id}'s"}) from None
    return to_out(experiment, session)


@router.get(
    "/{experiment_id:int}/permeability",
    operation_id="get_experiment_permeability",
    response_model=PermeabilitySeries,
    responses={200: {"content": {"text/csv": {}}, "description": "JSON (default) or CSV"}},
)
def get_permeability(
    session: SessionDep,
    _user: CurrentUser,
    request: Request,
    experiment_id: ResourceId,
    format: Annotated[Literal["json", "csv"] | None, Query(description="Overrides Accept")] = None,
    columns: Annotated[str | None, Query(
        description=f"Comma-separated subset of {', '.join(COLUMNS)}, or 'all'; "
        f"default {', '.join(DEFAULT_COLUMNS)}", max_length=1000)] = None,
) -> Response:
    """Per-point series: time, pore volumes injected, dP, rate, K (m2, mD), K/K0, flags.

    Streamed in chunks (bounded memory, whatever the length of the log)."""
    experiment = experiment_or_404(session, experiment_id)
    try:
        names = select_columns(columns)
    except ValueError as exc:
        raise HTTPException(422,
                            {"message": str(exc), "field": "columns"}) from None
    reader = SeriesReader(session_factory(), experiment.id, names)
    wants_csv = format == "csv" or (
        format is None and "text/csv" in request.headers.get("accept", "")
    )
    if wants_csv:
        filename = f"experiment-{experiment.id}-permeability.csv"
        return StreamingResponse(reader.csv(), media_type="text/csv",
                                 headers={"Content-Disposition": attachment(filename)})
    head = {
        "experiment_id": experiment.id,
        "n_points": experiment.n_points,
        "columns": list(reader.names),
        "units": {name: COLUMNS[name][0] for name in reader.names},
        "flag_bits": FLAG_BITS,
    }
    return StreamingResponse(reader.json(head), media_type="application/json")


@router.delete("/{experiment_id:int}", status_code=status.HTTP_204_NO_CONTENT,
               operation_id="delete_experiment")
def delete_experiment(session: SessionDep, _admin: AdminUser, experiment_id: ResourceId) -> Response:
    """Delete an experiment with its raw file, series, jobs and fits (admins only)."""
    crud.delete_experiment(session, experiment_or_404(session, experiment_id).id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/{experiment_id:int}/raw", operation_id="get_experiment_raw_file",
            responses={200: {"content": {"application/octet-stream": {}}}})
def get_raw_file(session: SessionDep, _user: CurrentUser, experiment_id: ResourceId) -> Response:
    """The uploaded file, byte for byte (its SHA-256 is in the experiment's record)."""
    experiment = experiment_or_404(session, experiment_id)
    raw = crud.raw_file(session, experiment.id)
    return Response(raw.content, media_type="application/octet-stream", headers={
        "Content-Disposition": attachment(experiment.raw_filename),
        "X-Content-SHA256": experiment.raw_sha256,
    })
