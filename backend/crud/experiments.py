"""Experiments: store an ingested upload atomically and idempotently, read it back, correct
its metadata (the curve derived again from the stored raw file), and keep an audit list."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, is_dataclass
from datetime import date
from typing import Any

import numpy as np
from sqlalchemy import delete, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, defer

from backend.db import series_store
from backend.db.tables import (
    Experiment,
    ExperimentAudit,
    FitResult,
    Job,
    JointFit,
    ModelComparison,
    RawFile,
    SeriesArray,
    User,
    utcnow,
)
from backend.ingest.errors import IngestError
from backend.ingest.pipeline import IngestResult, ingest

# Per-point arrays kept for every experiment, all SI; lab units are derived on read.
STORED_SERIES = ("time_s", "source_line", "p_in_pa", "p_out_pa", "dp_pa", "rate_m3_s",
                 "k_m2", "k_over_k0", "pvi", "flags", "segment", "k_over_k0_segment")


def identity_sha256(raw_sha256: str, user_metadata: Mapping[str, Any], sheet: str | None = None) -> str:
    """Same file with the same metadata (and sheet, for a workbook) gives the same key,
    whatever the JSON key order."""
    canonical = json.dumps(user_metadata, sort_keys=True, separators=(",", ":"), default=str)
    if sheet:
        canonical += f"\nsheet={sheet}"
    return hashlib.sha256(f"{raw_sha256}\n{canonical}".encode()).hexdigest()


def find_by_identity(session: Session, key: str) -> Experiment | None:
    return session.scalar(select(Experiment).where(Experiment.identity_sha256 == key))


def create_from_upload(
    session: Session,
    raw: bytes,
    *,
    filename: str,
    content_type: str | None,
    user_metadata: Mapping[str, Any],
    owner_id: int | None = None,
    sheet: str | None = None,
    default_name: str | None = None,
) -> tuple[Experiment, bool]:
    """Parse, derive and store one upload; return ``(experiment, created)``.

    Raises ``IngestError`` before anything is written, so a rejected upload stores nothing.
    An identical earlier upload (same bytes, same metadata) is returned instead of a copy.
    ``default_name`` names the test when neither the metadata nor the file does (a batch
    passes the file name). It is no part of the identity (the same bytes with the same
    metadata under another file name are still the stored experiment) but is kept with the
    user's metadata, so that a later correction derives the same name again.
    """
    raw_sha = hashlib.sha256(raw).hexdigest()
    key = identity_sha256(raw_sha, user_metadata, sheet)
    existing = find_by_identity(session, key)
    if existing is not None:
        return existing, False

    result = ingest(raw, user_metadata, sheet=sheet, default_name=default_name)
    user_metadata = {**user_metadata, **result.defaults_used}
    experiment = _experiment_row(result, raw, raw_sha, key, filename, dict(user_metadata))
    experiment.owner_id = owner_id
    experiment.raw_file = RawFile(content=raw, content_type=content_type)
    session.add(experiment)
    try:
        session.flush()
        session.add_all(series_store.to_rows(experiment.id, _series_arrays(result)))
        session.add(_audit_entry(session, experiment.id, owner_id, "upload",
                                 {"filename": filename[:255], "n_points": experiment.n_points}))
        session.commit()
    except IntegrityError:
        session.rollback()
        existing = find_by_identity(session, key)
        if existing is None:
            raise
        return existing, False
    return experiment, True


def _series_arrays(result: IngestResult) -> dict[str, np.ndarray]:
    parsed, derived = result.parsed, result.derived
    arrays = {
        "time_s": parsed.time_s,
        "source_line": parsed.source_line,
        "p_in_pa": parsed.p_in_pa,
        "p_out_pa": parsed.p_out_pa,
        "dp_pa": derived.dp_pa,
        "rate_m3_s": derived.rate_m3_s,
        "k_m2": derived.k_m2,
        "k_over_k0": derived.k_over_k0,
        "pvi": derived.pvi,
        "flags": derived.flags,
        "segment": derived.segment,
        "k_over_k0_segment": derived.k_over_k0_segment,
    }
    return {name: np.asarray(arr) for name, arr in arrays.items() if arr is not None}


def front_transit_time_s(time_s: np.ndarray, pvi: np.ndarray, pore_volume_m3: float,
                         rate_m3_s: np.ndarray) -> float:
    """Time for the injected front to cross the tube: when one pore volume is injected.

    With a varying rate this is where PVI reaches 1; for a log that ends earlier it is
    extrapolated as ``V_pore / mean(q)``.
    """
    if pvi.size and np.nanmax(pvi) >= 1.0:
        return float(np.interp(1.0, pvi, time_s))
    return float(pore_volume_m3 / np.nanmean(rate_m3_s))


def _jsonable(value: Any) -> Any:
    if is_dataclass(value):
        value = asdict(value)
    if hasattr(value, "model_dump"):
        value = value.model_dump(mode="json")
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        v = value.item()
        return None if isinstance(v, float) and not np.isfinite(v) else v
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, date):
        return value.isoformat()
    return str(value)


def _finite_or_none(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if np.isfinite(value) else None


def summary_of(result: IngestResult) -> dict[str, Any]:
    """The stored summary: the ingest summary plus mean rate and front transit time."""
    meta, parsed, derived = result.metadata, result.parsed, result.derived
    summary = _jsonable(result.summary)
    summary["mean_rate_m3_s"] = _finite_or_none(np.nanmean(derived.rate_m3_s))
    summary["front_transit_time_s"] = front_transit_time_s(
        parsed.time_s, derived.pvi, meta.pore_volume_m3, derived.rate_m3_s
    )
    return summary


def parse_info_of(result: IngestResult) -> dict[str, Any]:
    """How the file was read: encoding, delimiter, decimal separator, header, columns, and
    the count of missing-value cells per column."""
    parsed = result.parsed
    return _jsonable({
        "format": parsed.source_format,
        "sheet": parsed.sheet,
        "encoding": parsed.encoding,
        "delimiter": parsed.delimiter,
        "decimal_separator": parsed.decimal_separator,
        "start_time": parsed.start_time.isoformat() if parsed.start_time else None,
        "header": parsed.header,
        "columns": [_jsonable(c) for c in parsed.columns],
        "missing_cells": parsed.missing_cells,
    })


def _experiment_row(result: IngestResult, raw: bytes, raw_sha: str, key: str, filename: str,
                    user_metadata: dict[str, Any]) -> Experiment:
    meta, parsed = result.metadata, result.parsed
    summary = summary_of(result)
    return Experiment(
        name=meta.name,
        test_date=meta.test_date,
        temperature_c=meta.temperature_c,
        identity_sha256=key,
        raw_sha256=raw_sha,
        raw_filename=filename[:255],
        raw_size_bytes=len(raw),
        n_points=int(parsed.time_s.size),
        k0_m2=float(summary["k0_m2"]),
        final_k_over_k0=_finite_or_none(summary.get("final_k_over_k0")),
        pvi_end=_finite_or_none(summary.get("pvi_end")),
        metadata_json=_jsonable(meta),
        user_metadata_json=_jsonable(user_metadata),
        parse_json=parse_info_of(result),
        summary_json=summary,
    )


@dataclass
class Preview:
    """What an upload would store, without storing it."""

    result: IngestResult
    summary: dict[str, Any]
    parse: dict[str, Any]
    metadata: dict[str, Any]
    arrays: dict[str, np.ndarray]
    existing_id: int | None


def preview_upload(session: Session, raw: bytes, user_metadata: Mapping[str, Any],
                   sheet: str | None = None) -> Preview:
    """Parse and derive exactly as :func:`create_from_upload` would, writing nothing.

    Raises the same ``IngestError``. ``existing_id`` names the stored experiment that an
    upload of these bytes with this metadata would return instead of a copy.
    """
    key = identity_sha256(hashlib.sha256(raw).hexdigest(), user_metadata, sheet)
    existing = find_by_identity(session, key)
    result = ingest(raw, user_metadata, sheet=sheet)
    return Preview(result=result, summary=summary_of(result), parse=parse_info_of(result),
                   metadata=_jsonable(result.metadata), arrays=_series_arrays(result),
                   existing_id=existing.id if existing is not None else None)


SORTABLE = {
    "created_at": Experiment.created_at, "name": Experiment.name,
    "test_date": Experiment.test_date, "temperature_c": Experiment.temperature_c,
    "n_points": Experiment.n_points, "k0": Experiment.k0_m2,
    "final_k_over_k0": Experiment.final_k_over_k0, "pvi_end": Experiment.pvi_end,
}


def list_experiments(
    session: Session, *, limit: int, offset: int, name: str | None = None,
    date_from: date | None = None, date_to: date | None = None,
    sort: str = "created_at", order: str = "desc",
) -> tuple[list[Experiment], int]:
    """A page of experiments, filtered, sorted by ``sort`` (a key of :data:`SORTABLE`, empty
    values last either way) then by id in the same direction, so pages never overlap."""
    query = select(Experiment)
    if name:
        # % and _ are the user's characters, not wildcards: escaped for LIKE.
        pattern = name.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
        query = query.where(Experiment.name.ilike(f"%{pattern}%", escape="\\"))
    if date_from:
        query = query.where(Experiment.test_date >= date_from)
    if date_to:
        query = query.where(Experiment.test_date <= date_to)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    # List rows need neither how the file was parsed nor the metadata as sent.
    light = query.options(defer(Experiment.parse_json), defer(Experiment.user_metadata_json))
    column = SORTABLE[sort]
    if order == "asc":
        ordering = (column.asc().nulls_last(), Experiment.id.asc())
    else:
        ordering = (column.desc().nulls_last(), Experiment.id.desc())
    rows = session.scalars(light.order_by(*ordering).limit(limit).offset(offset)).all()
    return list(rows), total


def raw_file(session: Session, experiment_id: int) -> RawFile:
    return session.get_one(RawFile, experiment_id)


def delete_experiment(session: Session, experiment_id: int) -> None:
    """Delete an experiment and everything hanging off it, in one transaction."""
    for model in (FitResult, ModelComparison, Job, SeriesArray, RawFile, ExperimentAudit):
        session.execute(delete(model).where(model.experiment_id == experiment_id))
    session.execute(delete(Experiment).where(Experiment.id == experiment_id))
    session.commit()


def segments_of(experiment: Experiment) -> list[dict[str, Any]]:
    """The experiment's constant-rate segments (one for a log from before segments existed)."""
    stored = experiment.summary_json.get("segments")
    if stored:
        return list(stored)
    summary = experiment.summary_json
    return [{"index": 0, "start": 0, "stop": experiment.n_points, "n_points": experiment.n_points,
             "t_start_s": 0.0, "t_end_s": summary.get("duration_s"), "pvi_start": 0.0,
             "pvi_end": experiment.pvi_end, "rate_m3_s": summary.get("mean_rate_m3_s"),
             "rate_cm3_h": (summary.get("mean_rate_m3_s") or 0) * 3.6e9, "k0_m2": experiment.k0_m2,
             "k0_md": experiment.k0_m2 / 9.8692e-16, "k0_source": summary.get("k0_source"),
             "final_k_over_k0": experiment.final_k_over_k0}]


def segment_of(experiment: Experiment, index: int) -> dict[str, Any]:
    """One segment by index; ``ValueError`` naming how many there are."""
    segments = segments_of(experiment)
    if not 0 <= index < len(segments):
        raise ValueError(f"segment: experiment {experiment.id} has {len(segments)} segment"
                         f"{'s' if len(segments) != 1 else ''} (0 to {len(segments) - 1})")
    return segments[index]


def conditions(experiment: Experiment) -> dict[str, float | None]:
    """The flood's conditions in SI, as ``worker.models.Conditions`` fields, for fits."""
    meta, summary = experiment.metadata_json, experiment.summary_json
    diameter = meta.get("tube_inner_diameter_m")
    return {
        "length_m": meta.get("tube_length_m"),
        "area_m2": math.pi / 4 * diameter**2 if diameter else None,
        "porosity": meta.get("porosity"),
        "pore_volume_m3": meta.get("pore_volume_m3") or summary.get("pore_volume_m3"),
        "rate_m3_s": summary.get("mean_rate_m3_s"),
        "viscosity_pa_s": summary.get("viscosity_pa_s"),
        "k0_m2": experiment.k0_m2,
    }


# --- corrections and the audit list --------------------------------------------------------

#: Results made on one experiment's curve (joint fits are found by their experiment list).
RESULT_MODELS = (FitResult, ModelComparison)


class IdentityConflict(Exception):
    """The corrected metadata makes this experiment identical to another stored one."""

    def __init__(self, other_id: int) -> None:
        super().__init__(f"experiment {other_id} holds the same file with the same metadata")
        self.other_id = other_id


def _audit_entry(session: Session, experiment_id: int, user_id: int | None, action: str,
                 changes: dict[str, Any], reason: str = "") -> ExperimentAudit:
    user = session.get(User, user_id) if user_id is not None else None
    return ExperimentAudit(experiment_id=experiment_id, user_id=user_id,
                           user_email=user.email if user is not None else "", action=action,
                           changes=_jsonable(changes), reason=reason or "")


def audit_of(session: Session, experiment_id: int) -> list[ExperimentAudit]:
    """The experiment's audit list, oldest first."""
    return list(session.scalars(select(ExperimentAudit).where(
        ExperimentAudit.experiment_id == experiment_id).order_by(ExperimentAudit.id)))


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    return {k: {"old": old.get(k), "new": new.get(k)}
            for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)}


def update_metadata(session: Session, experiment: Experiment, changes: Mapping[str, Any], *,
                    user_id: int | None, reason: str = "") -> tuple[Experiment, bool]:
    """Correct an experiment's metadata and derive its curve again from the stored raw file.

    ``changes`` overlays the metadata the user gave at upload (``null`` removes a value, so the
    file's block or the default applies again). The derivation runs exactly as an upload
    would and raises the same ``IngestError`` before anything is written. Fits, comparisons
    and joint fits made on the old curve are marked stale (kept); an audit entry records who,
    when, each changed field (old and new) and the derived K0 before and after. Returns
    ``(experiment, changed)``; nothing is written when the metadata as used is unchanged.
    Raises :class:`IdentityConflict` when another experiment already holds this file with
    this metadata.
    """
    if not isinstance(changes, Mapping) or not changes:
        raise IngestError("no metadata field to change", field="metadata",
                          expected='an object of fields, e.g. {"viscosity_pa_s": 0.0012}')
    user_metadata = dict(experiment.user_metadata_json)
    for name, value in changes.items():
        if value is None:
            user_metadata.pop(name, None)
        else:
            user_metadata[name] = value
    raw = raw_file(session, experiment.id).content
    sheet = (experiment.parse_json.get("sheet")
             if experiment.parse_json.get("format") in ("xlsx", "ods", "xls") else None)
    result = ingest(raw, user_metadata, sheet=sheet)
    new_metadata = _jsonable(result.metadata)
    metadata_diff = _differences(experiment.metadata_json, new_metadata)
    if not metadata_diff:
        return experiment, False
    key = identity_sha256(experiment.raw_sha256, user_metadata, sheet)
    other = find_by_identity(session, key)
    if other is not None and other.id != experiment.id:
        raise IdentityConflict(other.id)

    summary = summary_of(result)
    now = utcnow()
    audit_changes: dict[str, Any] = {
        "requested": dict(changes),
        "metadata": metadata_diff,
        "k0_m2": {"old": experiment.k0_m2, "new": float(summary["k0_m2"])},
        "final_k_over_k0": {"old": experiment.final_k_over_k0,
                            "new": _finite_or_none(summary.get("final_k_over_k0"))},
    }
    stale = 0
    for model in RESULT_MODELS:
        rows = session.scalars(select(model).where(model.experiment_id == experiment.id,
                                                   model.stale.is_(False))).all()
        for row in rows:
            row.stale, row.stale_since = True, now
        stale += len(rows)
    for joint in session.scalars(select(JointFit).where(JointFit.stale.is_(False))).all():
        if experiment.id in (joint.experiment_ids or []):
            joint.stale, joint.stale_since = True, now
            stale += 1
    audit_changes["results_marked_stale"] = stale

    experiment.name = result.metadata.name
    experiment.test_date = result.metadata.test_date
    experiment.temperature_c = result.metadata.temperature_c
    experiment.identity_sha256 = key
    experiment.n_points = int(result.parsed.time_s.size)
    experiment.k0_m2 = float(summary["k0_m2"])
    experiment.final_k_over_k0 = _finite_or_none(summary.get("final_k_over_k0"))
    experiment.pvi_end = _finite_or_none(summary.get("pvi_end"))
    experiment.metadata_json = new_metadata
    experiment.user_metadata_json = _jsonable(user_metadata)
    experiment.parse_json = parse_info_of(result)
    experiment.summary_json = summary
    session.execute(delete(SeriesArray).where(SeriesArray.experiment_id == experiment.id))
    session.add_all(series_store.to_rows(experiment.id, _series_arrays(result)))
    session.add(_audit_entry(session, experiment.id, user_id, "update_metadata", audit_changes,
                             reason))
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        other = find_by_identity(session, key)
        raise IdentityConflict(other.id if other is not None else 0) from None
    session.refresh(experiment)
    return experiment, True
