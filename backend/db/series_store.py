"""Numeric arrays to and from database blobs (raw little-endian bytes plus dtype)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db.models import SeriesArray


def to_rows(experiment_id: int | None, arrays: Mapping[str, np.ndarray]) -> list[SeriesArray]:
    rows = []
    for name, values in arrays.items():
        arr = np.ascontiguousarray(values)
        dtype = arr.dtype.newbyteorder("<")
        rows.append(
            SeriesArray(
                experiment_id=experiment_id,
                name=name,
                dtype=dtype.str,
                length=int(arr.size),
                data=arr.astype(dtype, copy=False).tobytes(),
            )
        )
    return rows


def load(session: Session, experiment_id: int, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """Read an experiment's arrays by name in one query (all of them when ``names`` is None)."""
    query = select(SeriesArray.name, SeriesArray.dtype, SeriesArray.data).where(
        SeriesArray.experiment_id == experiment_id
    )
    if names is not None:
        query = query.where(SeriesArray.name.in_(list(names)))
    return {
        name: np.frombuffer(data, dtype=np.dtype(dtype))
        for name, dtype, data in session.execute(query)
    }
