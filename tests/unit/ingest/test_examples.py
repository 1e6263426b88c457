"""Every synthetic example file goes through the whole pipeline and recovers the model's K0."""

from pathlib import Path

import numpy as np
import pytest

from backend.ingest.pipeline import ingest

EXAMPLES = sorted(p for p in (Path(__file__).parents[3] / "examples").iterdir()
                  if p.suffix in {".csv", ".tsv", ".txt"})


def test_examples_exist():
    assert len(EXAMPLES) >= 4


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_parses(path):
    result = ingest(path.read_bytes(), {})
    assert "SYNTHETIC" in path.read_bytes().decode(result.parsed.encoding)
    assert result.parsed.n_rows > 100
    # generated with K_init = 4.93e-12 m2 and K_fin/K_init = 0.3, 0.3 % noise
    assert result.summary.k0_m2 == pytest.approx(4.93e-12, rel=0.02)
    assert result.summary.final_k_over_k0 == pytest.approx(0.3, abs=0.02)
    assert np.all(np.diff(result.parsed.time_s) >= 0)


def test_example_3_flags_rate_step_and_gap():
    path = next(p for p in EXAMPLES if p.name.startswith("synthetic_3"))
    result = ingest(path.read_bytes(), {"name": "override"})
    assert result.metadata.name == "override"
    assert result.summary.viscosity_rule == "refutas"
    assert result.summary.n_flagged["rate_change"] == 1
    assert result.summary.n_flagged["logging_gap"] == 1
