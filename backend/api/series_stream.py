"""Per-point series streamed in chunks: bounded memory, whatever the log's length.

A 2-million-point log is 16 MB per stored array and some 500 MB as CSV; nothing here holds
more than one chunk of it. Each chunk is read from the database as a byte range of the
stored arrays (SQLite: incremental blob reads; PostgreSQL: ``substr`` on the column, stored
uncompressed so that a slice is read without the rest), converted to lab units and written
with orjson, whose number formatting is native code. The generators are
synchronous: Starlette runs each step in the thread pool, off the event loop.

CSV numbers are the shortest text that reads back to the same double (integral values
without ``.0``); empty cells are NaN. JSON is the same document as before, written
column by column.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import orjson
from sqlalchemy import func, literal_column, select
from sqlalchemy.orm import Session, sessionmaker

from backend.api.series_format import COLUMNS, csv_rows
from backend.db.tables import SeriesArray

#: Points per chunk: small enough that formatting one chunk holds the GIL for a few ms.
CHUNK_POINTS = 16_384


def _layout(session: Session, experiment_id: int) -> dict[str, tuple[np.dtype, int]]:
    rows = session.execute(select(SeriesArray.name, SeriesArray.dtype, SeriesArray.length)
                           .where(SeriesArray.experiment_id == experiment_id))
    return {name: (np.dtype(dtype), length) for name, dtype, length in rows}


def _slices(session: Session, experiment_id: int, layout: dict[str, tuple[np.dtype, int]],
            sources: set[str], n_points: int, chunk: int) -> Iterator[dict[str, np.ndarray]]:
    """Points ``[start, start + chunk)`` of the named stored arrays, chunk after chunk.

    SQLite: incremental blob reads (a byte range by ``substr`` would walk the blob's
    overflow pages from its start each time, quadratic in the length). Elsewhere: ``substr``
    on the column, one query per chunk and item size."""
    connection = session.connection()
    if connection.dialect.name == "sqlite":
        yield from _sqlite_slices(connection, experiment_id, layout, sources, n_points, chunk)
        return
    by_size: dict[int, list[str]] = {}
    for name in sources:
        by_size.setdefault(layout[name][0].itemsize, []).append(name)
    for start in range(0, n_points, chunk):
        stop = min(start + chunk, n_points)
        out: dict[str, np.ndarray] = {}
        for size, names in by_size.items():
            piece = func.substr(SeriesArray.data, start * size + 1, (stop - start) * size)
            query = select(SeriesArray.name, piece).where(
                SeriesArray.experiment_id == experiment_id, SeriesArray.name.in_(names))
            for name, data in session.execute(query):
                out[name] = np.frombuffer(bytes(data), dtype=layout[name][0])
        yield out


def _sqlite_slices(connection, experiment_id: int,  # noqa: ANN001
                   layout: dict[str, tuple[np.dtype, int]], sources: set[str], n_points: int,
                   chunk: int) -> Iterator[dict[str, np.ndarray]]:
    rowids = dict(connection.execute(
        select(SeriesArray.name, literal_column("series_arrays.rowid"))
        .where(SeriesArray.experiment_id == experiment_id,
               SeriesArray.name.in_(sorted(sources)))).all())
    raw = connection.connection.driver_connection
    blobs = {name: raw.blobopen("series_arrays", "data", rowids[name], readonly=True)
             for name in sources}
    try:
        for start in range(0, n_points, chunk):
            count = min(chunk, n_points - start)
            yield {name: np.frombuffer(blob.read(count * layout[name][0].itemsize),
                                       dtype=layout[name][0])
                   for name, blob in blobs.items()}
    finally:
        for blob in blobs.values():
            blob.close()


def _in_units(name: str, stored: dict[str, np.ndarray]) -> np.ndarray:
    _unit, source, factor = COLUMNS[name]
    values = stored[source]
    return values / factor if factor != 1.0 else values


class SeriesReader:
    """The stored columns of one experiment that a request asked for, read chunk by chunk."""

    def __init__(self, factory: sessionmaker[Session], experiment_id: int,
                 names: tuple[str, ...], chunk: int | None = None) -> None:
        self.factory, self.experiment_id = factory, experiment_id
        self.chunk = chunk or CHUNK_POINTS
        with factory() as session:
            self.layout = _layout(session, experiment_id)
        # the requested columns the experiment has (an outlet pressure may be absent)
        self.names = tuple(n for n in names if COLUMNS[n][1] in self.layout)
        self.n_points = max((length for _d, length in self.layout.values()), default=0)

    def _chunks(self, names: tuple[str, ...], points: int) -> Iterator[dict[str, np.ndarray]]:
        sources = {COLUMNS[n][1] for n in names}
        with self.factory() as session:
            for stored in _slices(session, self.experiment_id, self.layout, sources,
                                  self.n_points, points):
                yield {n: _in_units(n, stored) for n in names}

    def csv(self) -> Iterator[bytes]:
        yield (",".join(self.names) + "\n").encode()
        for columns in self._chunks(self.names, self.chunk):
            yield csv_rows(columns)

    def json(self, head: dict) -> Iterator[bytes]:
        """``head`` (without ``data``) then ``"data": {column: [...]}``, column by column."""
        yield orjson.dumps(head)[:-1] + b',"data":{'
        for k, name in enumerate(self.names):
            yield (b"," if k else b"") + orjson.dumps(name) + b":["
            first = True
            # one column at a time: as many numbers per chunk as a CSV chunk of 8 columns
            for columns in self._chunks((name,), self.chunk * 8):
                values = columns[name]
                if values.size:
                    yield (b"" if first else b",") + orjson.dumps(
                        values, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1]
                    first = False
            yield b"]"
        yield b"}}"
