"""3-D run files and the sizing rule (``python -m worker.sph run3d``; the solver is
:mod:`worker.sph.solver3d`, the time loop and outputs :mod:`worker.sph.simulation3d`).

The file is TOML or JSON with the fields of :class:`~worker.sph.solver3d.Config3D` (and
``snapshot_times``) under a ``[sph3d]`` table. Without ``g`` (and with the force drive) the
body force is sized as the validation runs size it (docs/sph3d.md): a superficial velocity
of 0.005 c with the permeability estimated beforehand (Zick and Homsy's table interpolated
for simple-cubic arrays, Kozeny-Carman otherwise), and at most ``g L / c^2 = 0.003`` so that
the pores' pressure differences keep the density variation small. Without ``t_end`` the
ceiling is 30 acoustic crossings of the cube.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from worker.sph.config import toml_value
from worker.sph.geometry3d import Geometry3D
from worker.sph.solver3d import ZICK_HOMSY_SC, Config3D, matched_sound_speed

#: Keys of a ``[sph3d]`` table besides Config3D's fields.
FILE_ONLY_KEYS = ("snapshot_times",)

#: Bounds of the automatic body force (docs/sph3d.md, "Choosing g").
MACH_TARGET = 0.005
PRESSURE_DENSITY_BOUND = 0.003
CEILING_CROSSINGS = 30.0


def table_from_file(path: str | Path) -> dict[str, Any]:
    """The ``[sph3d]`` table of a run file (unknown names are an error that lists them)."""
    path = Path(path)
    text = path.read_text()
    data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    if "sph3d" not in data:
        raise ValueError(f"{path}: expected a [sph3d] table with the 3-D run's fields")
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
    """A first estimate of K (m2) to size the drive: Zick and Homsy for simple-cubic arrays
    (log-interpolated in the solid fraction), Kozeny-Carman for the other packs, plane
    Poiseuille for the channel."""
    if geom.pack is None:
        return geom.gap ** 2 / 12.0
    pack = geom.pack
    phi = 1.0 - pack.solid_volume_fraction()
    if cfg.geometry == "sc":
        cs = sorted(ZICK_HOMSY_SC)
        c = min(max(cfg.solid_fraction, cs[0]), cs[-1])
        kzh = float(np.exp(np.interp(math.log(c), np.log(cs),
                                     np.log([ZICK_HOMSY_SC[v] for v in cs]))))
        return pack.L ** 3 / (6.0 * math.pi * float(pack.radii[0]) * kzh)
    d = float(2.0 * (pack.radii ** 3).sum() / (pack.radii ** 2).sum())
    return d * d * phi ** 3 / (180.0 * (1.0 - phi) ** 2)


def size_run(cfg: Config3D, given: set[str], geom: Geometry3D) -> None:
    """Fill the body force and the ceiling the file left out (see the module notes)."""
    c = cfg.c if cfg.c is not None else matched_sound_speed(cfg, geom)
    L = geom.Lx
    if cfg.drive == "force" and "g" not in given:
        K = estimated_permeability(cfg, geom)
        cfg.g = min(MACH_TARGET * c * cfg.nu / K, PRESSURE_DENSITY_BOUND * c * c / L)
    if "t_end" not in given:
        cfg.t_end = CEILING_CROSSINGS * L / c
