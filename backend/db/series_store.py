"""Numeric arrays to and from database blobs (raw little-endian bytes plus dtype)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from backend.db.tables import SeriesArray, SimulationSeries


def _encode(values: np.ndarray) -> tuple[str, int, bytes]:
    arr = np.ascontiguousarray(values)
    dtype = arr.dtype.newbyteorder("<")
    return dtype.str, int(arr.size), arr.astype(dtype, copy=False).tobytes()


def to_rows(experiment_id: int | None, arrays: Mapping[str, np.ndarray]) -> list[SeriesArray]:
    rows = []
    for name, values in arrays.items():
        dtype, length, data = _encode(values)
        rows.append(SeriesArray(experiment_id=experiment_id, name=name, dtype=dtype,
                                length=length, data=data))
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


def replace_simulation_series(session: Session, simulation_id: int,
                              arrays: Mapping[str, np.ndarray]) -> None:
    """Store a run's series columns, replacing what an earlier write of the run stored."""
    session.execute(delete(SimulationSeries).where(SimulationSeries.simulation_id == simulation_id))
    for name, values in arrays.items():
        dtype, length, data = _encode(values)
        session.add(SimulationSeries(simulation_id=simulation_id, name=name, dtype=dtype,
                                     length=length, data=data))


def load_simulation_series(session: Session, simulation_id: int) -> dict[str, np.ndarray]:
    query = select(SimulationSeries.name, SimulationSeries.dtype, SimulationSeries.data).where(
        SimulationSeries.simulation_id == simulation_id)
    return {name: np.frombuffer(data, dtype=np.dtype(dtype))
            for name, dtype, data in session.execute(query)}
