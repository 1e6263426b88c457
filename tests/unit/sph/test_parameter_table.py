"""The parameter table (worker/sph/parameters.py) covers the solver's fields and groups, its
defaults lie in its own ranges, and docs/sph.md carries the table as generated."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from worker.sph.config import SPHConfig
from worker.sph.parameters import CHOICES, GROUPS, PARAMETERS, markdown_table
from worker.sph.similarity import SimilaritySpec

DOC = Path(__file__).resolve().parents[3] / "docs" / "sph.md"


def test_every_solver_field_and_group_is_described() -> None:
    assert set(PARAMETERS) == {f.name for f in dataclasses.fields(SPHConfig)}
    assert set(GROUPS) == {f.name for f in dataclasses.fields(SimilaritySpec)} - {"extra"}
    assert all(spec.description for spec in (*PARAMETERS.values(), *GROUPS.values()))


def test_defaults_lie_in_the_allowed_ranges() -> None:
    config = SPHConfig()
    for name, spec in PARAMETERS.items():
        value = getattr(config, name)
        if name in CHOICES:
            assert value in CHOICES[name], name
        elif value is not None and not isinstance(value, (list, bool)):
            assert spec.ge is None or value >= spec.ge, name
            assert spec.gt is None or value > spec.gt, name
            assert spec.le is None or value <= spec.le, name


def test_docs_carry_the_generated_table() -> None:
    text = DOC.read_text()
    found = re.search(r"<!-- parameters:[^\n]*-->\n(.*?)<!-- end parameters -->", text, re.S)
    assert found, "docs/sph.md lost its parameter-table markers"
    assert found.group(1) == markdown_table(), \
        "docs/sph.md is out of date: python -m worker.sph.parameters gives the table"
