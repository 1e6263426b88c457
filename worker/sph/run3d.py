"""3-D run files and the sizing rule (``python -m worker.sph run3d``; the solver is
:mod:`worker.sph.solver3d`, the time loop and outputs :mod:`worker.sph.simulation3d`).

The file is TOML or JSON with the fields of :class:`~worker.sph.solver3d.Config3D` (and
``snapshot_times``) under a ``[sph3d]`` table, or a deposition run's dimensionless groups
under ``[similarity3d]`` (:mod:`worker.sph.similarity3d`). Without ``g`` (and with the
force drive) the body force is sized as the validation runs size it (docs/sph3d.md): a
superficial velocity of 0.005 c with the permeability estimated beforehand (the cubic
arrays' drag table interpolated, Kozeny-Carman for random packs), and at most
``g L / c^2 = 0.003`` so that the pores' pressure differences keep the density variation
small. Without ``t_end`` the ceiling is 30 acoustic crossings of the cube.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from worker.sph.config import toml_value
from worker.sph.geometry3d import Geometry3D
from worker.sph.similarity3d import SimilaritySpec3D
from worker.sph.solver3d import Config3D, matched_sound_speed

#: Keys of a ``[sph3d]`` table besides Config3D's fields.
FILE_ONLY_KEYS = ("snapshot_times",)

#: Bounds of the automatic body force (docs/sph3d.md, "Choosing g").
MACH_TARGET = 0.005
PRESSURE_DENSITY_BOUND = 0.003
CEILING_CROSSINGS = 30.0


def _read(path: Path) -> dict[str, Any]:
    text = path.read_text()
    return json.loads(text) if path.suffix == ".json" else tomllib.loads(text)


def table_from_file(path: str | Path) -> dict[str, Any]:
    """The 3-D run a file describes, as ``[sph3d]`` fields (unknown names are an error that
    lists them): its ``[sph3d]`` table, or the fields its ``[similarity3d]`` table of
    dimensionless groups gives (:class:`~worker.sph.similarity3d.SimilaritySpec3D`)."""
    path = Path(path)
    data = _read(path)
    if "similarity3d" in data:
        if "sph3d" in data:
            raise ValueError(f"{path}: give either [sph3d] fields or [similarity3d] groups, "
                             "not both")
        try:
            return SimilaritySpec3D.from_dict(dict(data["similarity3d"])).parameters()
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: [similarity3d]: {exc}") from None
    if "sph3d" not in data:
        raise ValueError(f"{path}: expected a [sph3d] table with the 3-D run's fields or a "
                         "[similarity3d] table of its groups")
    table = dict(data["sph3d"])
    names = {f.name for f in fields(Config3D)} | set(FILE_ONLY_KEYS)
    unknown = sorted(set(table) - names)
    if unknown:
        raise ValueError(f"{path}: unknown [sph3d] keys {unknown}")
    return table


def config3d_from_file(path: str | Path) -> tuple[Config3D, set[str]]:
    """The configuration of a ``[sph3d]`` file and the names it sets."""
    table = {k: v for k, v in table_from_file(path).items() if k not in FILE_ONLY_KEYS}
    return Config3D(**table), set(table)


def config_toml_3d(parameters: dict[str, Any], header: list[str] | None = None) -> str:
    """A 3-D run's parameters as the ``[sph3d]`` file the CLI reads (None values left out:
    the default or the sizing rule applies); :func:`table_from_file` reads it back."""
    lines = [f"# {line}" for line in header or []]
    lines.append("[sph3d]")
    for name in [f.name for f in fields(Config3D)] + list(FILE_ONLY_KEYS):
        if parameters.get(name) is not None:
            lines.append(f"{name} = {toml_value(parameters[name])}")
    return "\n".join(lines) + "\n"


def estimated_permeability(cfg: Config3D, geom: Geometry3D) -> float:
    """A first estimate of K (m2) to size the drive: the pack's
    (:meth:`~worker.sph.sphere_packs.SpherePack.estimated_permeability`: the cubic arrays'
    drag table, Kozeny-Carman for random packs), plane Poiseuille for the channel."""
    if geom.pack is None:
        return geom.gap ** 2 / 12.0
    return geom.pack.estimated_permeability()


def size_run(cfg: Config3D, given: set[str], geom: Geometry3D) -> None:
    """Fill the body force and the ceiling the file left out (see the module notes)."""
    c = cfg.c if cfg.c is not None else matched_sound_speed(cfg, geom)
    L = geom.Lx
    if cfg.drive == "force" and "g" not in given:
        K = estimated_permeability(cfg, geom)
        cfg.g = min(MACH_TARGET * c * cfg.nu / K, PRESSURE_DENSITY_BOUND * c * c / L)
    if "t_end" not in given:
        cfg.t_end = CEILING_CROSSINGS * L / c
