"""Batch upload: several logs with one set of metadata, each stored as its own experiment in
its own transaction and reported on its own, so one bad file never stops the others.

Each file is held to the single upload's rules: the per-file size limit, a file name without
control characters, the same parsing and metadata checks (the shared metadata plays the
part of the single upload's ``metadata`` field, so it wins over a file's own block exactly
as there). What differs: the test's name falls back to the file name when neither the shared
metadata nor the file's block gives one; a shared ``sheet`` applies to the workbooks only;
and a file already stored (same bytes, same metadata) is a 409 naming that experiment rather
than the single upload's 200, since a batch reports what it *stored*.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import UploadFile
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from backend.api.schemas.batch import BatchExperiment, BatchItem, BatchResult
from backend.crud import experiments as crud
from backend.db.tables import Experiment
from backend.ingest.errors import IngestError
from backend.ingest.spreadsheet import spreadsheet_kind
from backend.ingest.units import MILLIDARCY_M2
from backend.specs.text import control_character_problem

log = logging.getLogger(__name__)


def filename_error(name: str) -> IngestError | None:
    """Why a file name is refused (a control character, which and where), or None; the same
    rule and wording as the single upload's."""
    problem = control_character_problem(name)
    if problem is None:
        return None
    return IngestError(f"file: the file name has a {problem}", field="file.filename",
                       expected="a file name without control characters")


def name_from_filename(filename: str) -> str:
    """The test name a file gives when nothing else names it: its base name less the extension."""
    base = re.split(r"[\\/]", filename)[-1]
    stem = base.rsplit(".", 1)[0] if "." in base.lstrip(".") else base
    return (stem.strip() or "upload")[:200]


def too_many_files(n_files: int, limit: int) -> IngestError | None:
    """The whole-batch refusal for more files than the limit (nothing is stored), or None."""
    if n_files <= limit:
        return None
    return IngestError(f"files: {n_files} files in one batch; at most {limit}", field="files",
                       expected=f"at most {limit} files per batch (BATCH_MAX_FILES)")


def _brief(experiment: Experiment) -> BatchExperiment:
    return BatchExperiment(
        id=experiment.id, name=experiment.name, url=f"/api/v1/experiments/{experiment.id}",
        n_points=experiment.n_points, k0_md=experiment.k0_m2 / MILLIDARCY_M2,
        final_k_over_k0=experiment.final_k_over_k0, pvi_end=experiment.pvi_end,
        summary=experiment.summary_json)


def _refused(index: int, filename: str, status: int, detail: dict[str, Any]) -> BatchItem:
    return BatchItem(index=index, filename=filename, status=status,
                     detail={**detail, "file": filename})


def store_one(session: Session, upload: UploadFile, index: int, *,
              shared_metadata: Mapping[str, Any], sheet: str | None, owner_id: int | None,
              max_bytes: int) -> BatchItem:
    """Check and store one file of a batch; every outcome (good or bad) is a ``BatchItem``.

    A file refused or failing part-way leaves nothing behind: ``create_from_upload`` writes
    the experiment, its raw file, series and audit entry in one commit, and anything left
    pending by a failure is rolled back here before the next file.
    """
    filename = upload.filename or "upload"
    problem = filename_error(filename)
    if problem is not None:
        return _refused(index, filename, problem.status_code, problem.to_detail())
    raw = upload.file.read(max_bytes + 1)  # never more than one byte past the limit in memory
    if len(raw) > max_bytes:
        return _refused(index, filename, 413, {
            "message": f"the file is larger than the per-file limit of {max_bytes} bytes",
            "field": "file", "expected": f"at most {max_bytes} bytes (MAX_UPLOAD_BYTES)"})
    file_sheet = sheet if sheet and spreadsheet_kind(raw) is not None else None
    try:
        experiment, created = crud.create_from_upload(
            session, raw, filename=filename, content_type=upload.content_type,
            user_metadata=shared_metadata, owner_id=owner_id, sheet=file_sheet,
            default_name=name_from_filename(filename))
    except IngestError as exc:
        session.rollback()
        return _refused(index, filename, exc.status_code, exc.to_detail())
    except OperationalError:
        session.rollback()
        return _refused(index, filename, 503, {
            "message": "the database is unavailable; this file was not stored, try it again "
                       "shortly"})
    except Exception:  # noqa: BLE001 - one file's unexpected failure must not stop the batch
        session.rollback()
        log.exception("batch upload: file %d (%r) failed", index, filename)
        return _refused(index, filename, 500, {
            "message": "an internal error stopped this file; it was not stored"})
    if not created:
        return _refused(index, filename, 409, {
            "message": f"this file with this metadata is already stored as experiment "
                       f"{experiment.id} ({experiment.name!r})",
            "field": "file", "expected": "a file or metadata not stored before",
            "existing_experiment_id": experiment.id})
    return BatchItem(index=index, filename=filename, status=201, experiment=_brief(experiment))


def store_batch(session: Session, files: Sequence[UploadFile], *,
                shared_metadata: Mapping[str, Any], sheet: str | None, owner_id: int | None,
                max_bytes: int) -> BatchResult:
    """Store every file in order, each on its own; the outcomes in the same order."""
    items = [store_one(session, upload, k, shared_metadata=shared_metadata, sheet=sheet,
                       owner_id=owner_id, max_bytes=max_bytes)
             for k, upload in enumerate(files)]
    n_created = sum(item.status == 201 for item in items)
    n_duplicates = sum(item.status == 409 for item in items)
    return BatchResult(n_files=len(items), n_created=n_created, n_duplicates=n_duplicates,
                       n_failed=len(items) - n_created - n_duplicates, items=items)
