"""Full recovery study: 50 seeds x (1 %, 5 %) noise for every new model; prints a markdown table.

Run: ``PYTHONPATH=. python validation/recovery_study.py > /tmp/recovery.md`` (a few minutes).
Cases and counting rules are those of ``tests/unit/models/test_recovery_new_models.py``.
"""

from __future__ import annotations

import time

from tests.unit.models.test_recovery_new_models import CASES, NOISE, run_case


def main() -> None:
    print("| model | noise | trials | covered per parameter (identifiable and inside the 95 % CI) | s |")
    print("| --- | --- | --- | --- | --- |")
    for case in sorted(CASES):
        for sigma in NOISE:
            t0 = time.perf_counter()
            covered, n = run_case(case, sigma, range(50))
            cells = ", ".join(f"{k} {v}/{n}" for k, v in covered.items())
            print(f"| {case} | {sigma:.0%} | {n} | {cells} | {time.perf_counter() - t0:.0f} |",
                  flush=True)


if __name__ == "__main__":
    main()
