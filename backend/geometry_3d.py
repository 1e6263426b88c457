"""The 3-D particle geometries the service builds to check, cost and store a request.

One request needs a run's particles several times: the parameter check sizes the drive from
them (:func:`worker.sph.simulation3d.resolve_parameters_3d`), the estimate counts them and
takes the step from them, the dimensionless groups read the pack, and submitting does the
estimate again. A random pack at the 200-bead cap takes about a second to lay, so they are
built once, by configuration, and kept read-only for the calls that follow.
"""

from __future__ import annotations

import functools
import json

from worker.sph import solver3d
from worker.sph.geometry3d import Geometry3D

#: Config3D fields that the run's sizing fills in and that do not change its particles.
_NOT_GEOMETRY = ("g", "t_end")


def geometry_3d(cfg: solver3d.Config3D) -> Geometry3D:
    """:func:`worker.sph.solver3d.build_geometry` of ``cfg``, read-only, built once for the
    configurations of the last few requests."""
    fields = {k: v for k, v in cfg.to_dict().items() if k not in _NOT_GEOMETRY}
    return _geometry(json.dumps(fields, sort_keys=True))


@functools.lru_cache(maxsize=2)  # a request's geometry or two: bounds the memory it holds
def _geometry(fields_json: str) -> Geometry3D:
    geom = solver3d.build_geometry(solver3d.Config3D(**json.loads(fields_json)))
    arrays = [geom.x, geom.y, geom.z, geom.kind, geom.sd, geom.nx, geom.ny, geom.nz]
    if geom.pack is not None:
        arrays += [geom.pack.centres, geom.pack.radii]
    for array in arrays:
        array.flags.writeable = False
    return geom
