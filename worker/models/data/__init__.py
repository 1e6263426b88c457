"""Paths of the tables shipped with the project (see ``README.md`` here for their provenance).

Package data, so they travel with the code: nothing at run time reads outside the project.
"""

from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent
LITERATURE_CSV = DATA_DIR / "literature" / "kk0_vs_pvi_digitized.csv"
UPSCALING_REFERENCE_CSV = DATA_DIR / "reference" / "upscaling_reference.csv"
