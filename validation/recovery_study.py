"""Full recovery study: 50 seeds x (1 %, 5 %) noise for every new model; prints a markdown table.

Run: ``PYTHONPATH=. python validation/recovery_study.py [case ...] > /tmp/recovery.md`` (a few
minutes for all cases; name cases, e.g. ``wang_civan``, to run only those).
Cases and counting rules are those of ``tests/unit/models/test_recovery_new_models.py``.
"""

from __future__ import annotations

import sys
import time

from tests.unit.models.test_recovery_new_models import CASES, NOISE, run_case


def main(cases: list[str] | None = None) -> None:
    print("| model | noise | trials | covered per parameter (interval holds the truth) "
          "| open intervals | s |")
    print("| --- | --- | --- | --- | --- | --- |")
    for case in cases or sorted(CASES):
        for sigma in NOISE:
            t0 = time.perf_counter()
            covered, open_sided, n = run_case(case, sigma, range(50))
            cells = ", ".join(f"{k} {v}/{n}" for k, v in covered.items())
            opened = ", ".join(f"{k} {v}" for k, v in open_sided.items() if v) or "none"
            print(f"| {case} | {sigma:.0%} | {n} | {cells} | {opened} | "
                  f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or None)
