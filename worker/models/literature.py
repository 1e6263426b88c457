"""The digitized literature curves shipped in ``worker/models/data/literature`` as runs.

One run is one distinct (Source, injection rate, permeability, temperature); each carries its
K/K0 versus pore volumes injected, the study's conditions as printed (rate, core, porosity,
permeability, temperature, oil) and its :class:`Conditions` in SI units. The table's
provenance is ``worker/models/data/README.md``.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from worker.models.conditions import Conditions
from worker.models.data import LITERATURE_CSV

CM3_PER_H = 1e-6 / 3600.0  # m3/s
MD_M2 = 9.8692e-16


@dataclass(frozen=True)
class LiteratureRun:
    """One published flood: its curve, where it comes from and under which conditions."""

    label: str
    source: str
    first_author: str
    year: int
    rate_cm3_h: float
    permeability_md: float
    temperature_c: float
    pvi: np.ndarray
    k_ratio: np.ndarray
    conditions: Conditions
    run_id: str = ""
    api_gravity: float | None = None
    asphaltene_wt_pct: float | None = None
    rock_type: str = ""
    porosity: float | None = None
    core_length_cm: float | None = None
    core_area_cm2: float | None = None
    velocity_cm_h: float | None = None


def _float(text: str) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _slug(text: str) -> str:
    return re.sub(r"[^0-9a-z]+", "-", text.lower()).strip("-")


def load_runs(path: str | Path = LITERATURE_CSV) -> list[LiteratureRun]:
    """Runs in file order, points sorted by PVI; duplicated PVI values are kept.

    ``run_id`` is a stable slug (author, year, rate, permeability, temperature), unique in the
    table.
    """
    groups: dict[tuple, list[dict]] = {}
    with open(path, newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            key = (row["Source"], row["Injection FlowRate (cc/hour)"],
                   row["Permeability (mD)"], row["Temperature (c)"])
            groups.setdefault(key, []).append(row)
    runs = []
    for (source, rate, perm, temp), rows in groups.items():
        first = rows[0]
        pvi = np.array([float(r["PoreVolume injected"]) for r in rows])
        k = np.array([float(r["K/K0"]) for r in rows])
        order = np.argsort(pvi, kind="stable")
        area = float(first["CoreArea (cm^2)"]) * 1e-4
        length = float(first["CoreLength (cm)"]) * 1e-2
        porosity = float(first["Porosity (%)"]) / 100.0
        conditions = Conditions(
            length_m=length, area_m2=area, porosity=porosity,
            rate_m3_s=float(rate) * CM3_PER_H, k0_m2=float(perm) * MD_M2,
        )
        author = first["FirstAuthor"].split()[-1]
        label = f"{author} {first['Year']} q={float(rate):g} cm3/h K={float(perm):g} mD T={float(temp):g} C"
        run_id = _slug(f"{author}-{first['Year']}-q{float(rate):g}-k{float(perm):g}-t{float(temp):g}")
        runs.append(LiteratureRun(
            label, source, first["FirstAuthor"], int(first["Year"]), float(rate), float(perm),
            float(temp), pvi[order], k[order], conditions, run_id=run_id,
            api_gravity=_float(first["API"]),
            asphaltene_wt_pct=_float(first["AsphalteneContent (wt. %)"]),
            rock_type=first["RockType"].strip(), porosity=porosity,
            core_length_cm=_float(first["CoreLength (cm)"]),
            core_area_cm2=_float(first["CoreArea (cm^2)"]),
            velocity_cm_h=_float(first["Injection Velocity (cm/hour)"]),
        ))
    return runs


@lru_cache(maxsize=1)
def shipped_runs() -> tuple[LiteratureRun, ...]:
    """The shipped table's runs, read once per process (the API serves them on every call)."""
    return tuple(load_runs(LITERATURE_CSV))
