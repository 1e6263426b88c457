"""Experiments: store an ingested upload atomically and idempotently, read it back."""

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
from backend.db.models import Experiment, FitResult, Job, ModelComparison, RawFile, SeriesArray
from backend.ingest.pipeline import IngestResult, ingest

# Per-point arrays kept for every experiment, all SI; lab units are derived on read.
STORED_SERIES = ("time_s", "source_line", "p_in_pa", "p_out_pa", "dp_pa", "rate_m3_s",
                 "k_m2", "k_over_k0", "pvi", "flags")


def identity_sha256(raw_sha256: str, user_metadata: Mapping[str, Any]) -> str:
    """Same file with the same metadata gives the same key, whatever the JSON key order."""
    canonical = json.dumps(user_metadata, sort_keys=True, separators=(",", ":"), default=str)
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
) -> tuple[Experiment, bool]:
    """Parse, derive and store one upload; return ``(experiment, created)``.

    Raises ``IngestError`` before anything is written, so a rejected upload stores nothing.
    An identical earlier upload (same bytes, same metadata) is returned instead of a copy.
    """
    raw_sha = hashlib.sha256(raw).hexdigest()
    key = identity_sha256(raw_sha, user_metadata)
    existing = find_by_identity(session, key)
    if existing is not None:
        return existing, False

    result = ingest(raw, user_metadata)
    experiment = _experiment_row(result, raw, raw_sha, key, filename, dict(user_metadata))
    experiment.owner_id = owner_id
    experiment.raw_file = RawFile(content=raw, content_type=content_type)
    session.add(experiment)
    try:
        session.flush()
        session.add_all(series_store.to_rows(experiment.id, _series_arrays(result)))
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
    """How the file was read: encoding, delimiter, decimal separator, header, columns."""
    parsed = result.parsed
    return _jsonable({
        "encoding": parsed.encoding,
        "delimiter": parsed.delimiter,
        "decimal_separator": parsed.decimal_separator,
        "start_time": parsed.start_time.isoformat() if parsed.start_time else None,
        "header": parsed.header,
        "columns": [_jsonable(c) for c in parsed.columns],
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


def preview_upload(session: Session, raw: bytes, user_metadata: Mapping[str, Any]) -> Preview:
    """Parse and derive exactly as :func:`create_from_upload` would, writing nothing.

    Raises the same ``IngestError``. ``existing_id`` names the stored experiment that an
    upload of these bytes with this metadata would return instead of a copy.
    """
    key = identity_sha256(hashlib.sha256(raw).hexdigest(), user_metadata)
    existing = find_by_identity(session, key)
    result = ingest(raw, user_metadata)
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
    for model in (FitResult, ModelComparison, Job, SeriesArray, RawFile):
        session.execute(delete(model).where(model.experiment_id == experiment_id))
    session.execute(delete(Experiment).where(Experiment.id == experiment_id))
    session.commit()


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
