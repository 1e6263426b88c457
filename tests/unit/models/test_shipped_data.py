"""The project carries its own data: the shipped tables are the ones their README describes,
and no code or test reads a folder outside the repository at run time."""

import hashlib
import re
from pathlib import Path

import numpy as np

from worker.models.data import DATA_DIR, LITERATURE_CSV, UPSCALING_REFERENCE_CSV
from worker.models.literature import load_runs, shipped_runs

REPO_ROOT = Path(__file__).resolve().parents[3]


def _digests_in_readme() -> dict[str, str]:
    text = (DATA_DIR / "README.md").read_text(encoding="utf-8")
    return {name: digest for digest, name in re.findall(r"^\s+([0-9a-f]{64})\s+(\S+)$", text, re.M)}


def test_shipped_tables_match_the_digests_of_their_provenance() -> None:
    digests = _digests_in_readme()
    assert set(digests) == {"literature/kk0_vs_pvi_digitized.csv", "reference/upscaling_reference.csv"}
    for name, digest in digests.items():
        assert hashlib.sha256((DATA_DIR / name).read_bytes()).hexdigest() == digest, name


def test_literature_runs_have_sources_conditions_and_unique_ids() -> None:
    runs = load_runs()
    assert [r.run_id for r in runs] == [r.run_id for r in shipped_runs()]
    assert len({r.run_id for r in runs}) == len(runs) == 20
    assert sum(r.pvi.size for r in runs) == sum(1 for _ in open(LITERATURE_CSV)) - 1
    for run in runs:
        assert run.source.startswith("doi.org/10.")
        assert np.all(np.diff(run.pvi) >= 0) and np.all(run.k_ratio > 0)
        assert run.conditions.rate_m3_s > 0 and 0 < run.porosity < 1
        assert run.rock_type


def test_reference_table_has_both_transit_times() -> None:
    table = np.genfromtxt(UPSCALING_REFERENCE_CSV, delimiter=",", names=True)
    assert sorted(set(table["T_s"].tolist())) == [100.0, 500.0]
    assert table.size == 44


def test_nothing_reads_outside_the_repository() -> None:
    # Any path built from the repository's parent, or a literal ../shared, in code or tests.
    pattern = re.compile(r"\.\./shared|parent\s*/\s*[\"']shared[\"']|parents\[\d\]\s*/\s*[\"']shared")
    offenders = []
    for folder in ("backend", "worker", "tests", "validation", "bench", "scripts", "examples", "frontend"):
        for path in (REPO_ROOT / folder).rglob("*"):
            if path.suffix not in {".py", ".sh", ".js", ".html", ".toml"} or path == Path(__file__):
                continue
            if pattern.search(path.read_text(encoding="utf-8", errors="replace")):
                offenders.append(str(path.relative_to(REPO_ROOT)))
    assert offenders == []
