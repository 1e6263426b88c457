"""Grid-refinement tables of the tube solver (deep-bed exact solution; Wang-Civan vs 1280 cells).

Run: ``PYTHONPATH=. python validation/filtration_refinement.py``; output is in
``docs/model-filtration.md``.
"""

from __future__ import annotations

import numpy as np

from tests.unit.models.test_filtration import ALI, C_IN, PHI0, TAU, WC, G, _exact
from worker.models import solve_tube, wang_civan


def main() -> None:
    exact = _exact(TAU)
    print("| cells | deep-bed max error vs exact | ratio | Wang-Civan max error vs 1280 cells | ratio |")
    print("| --- | --- | --- | --- | --- |")
    pv = np.linspace(0.1, 4.0, 40)
    reference = wang_civan(pv, **WC, conditions=ALI, n_cells=1280)
    prev = None
    for n in (10, 20, 40, 80, 160, 320):
        e1 = float(np.max(np.abs(solve_tube(TAU, phi0=PHI0, c_in=C_IN, g_p=G, n_cells=n) - exact)))
        e2 = float(np.max(np.abs(wang_civan(pv, **WC, conditions=ALI, n_cells=n) - reference)))
        r1 = f"{prev[0] / e1:.2f}" if prev else "-"
        r2 = f"{prev[1] / e2:.2f}" if prev else "-"
        print(f"| {n} | {e1:.2e} | {r1} | {e2:.2e} | {r2} |")
        prev = (e1, e2)


if __name__ == "__main__":
    main()
