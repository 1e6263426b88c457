"""The digitized literature curves (``shared/data/literature/kk0_vs_pvi_digitized.csv``) as runs.

One run is one distinct (Source, injection rate, permeability, temperature); each carries its
K/K0 versus pore volumes injected and its :class:`Conditions` in SI units.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from worker.models.conditions import Conditions

CM3_PER_H = 1e-6 / 3600.0  # m3/s


@dataclass(frozen=True)
class LiteratureRun:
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


def load_runs(path: str | Path) -> list[LiteratureRun]:
    """Runs in file order, points sorted by PVI; duplicated PVI values are kept."""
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
            rate_m3_s=float(rate) * CM3_PER_H, k0_m2=float(perm) * 9.8692e-16,
        )
        author = first["FirstAuthor"].split()[-1]
        label = f"{author} {first['Year']} q={float(rate):g} cm3/h K={float(perm):g} mD T={float(temp):g} C"
        runs.append(LiteratureRun(label, source, first["FirstAuthor"], int(first["Year"]),
                                  float(rate), float(perm), float(temp), pvi[order], k[order],
                                  conditions))
    return runs
