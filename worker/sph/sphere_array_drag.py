"""Stokes drag of simple, body-centred and face-centred cubic arrays of spheres: the reference
values and an interpolation between them.

The drag per sphere is Zick and Homsy's ``F = 6 pi mu a U K_ZH`` (``U`` the superficial
velocity), so a conventional cube of side ``L`` holding ``n`` spheres has the permeability
``k = L^3 / (6 pi a n K_ZH)`` (force balance; :func:`array_permeability`).

Sources:

* simple cubic: Zick and Homsy (1982, J. Fluid Mech. 115:13), the values quoted in issue 17;
* body- and face-centred cubic: computed by ``validation/stokes_sphere_arrays.py`` (the
  periodic Stokeslet by Ewald summation and the method of fundamental solutions, checked
  against the simple-cubic values above to their last digit and against Hasimoto's dilute
  constant; docs/sph3d.md, "BCC and FCC arrays against a Stokes reference of our own"),
  because Zick and Homsy's BCC and FCC tables were not at hand;
* the dilute constants ``alpha`` of ``K_ZH = 1 / (1 - alpha c^(1/3) + ...)``: the same module
  (1.76012 for simple cubic, Hasimoto's 1.7601).

The suite re-solves the BCC and FCC entries and checks them against this table
(``tests/unit/sph/test_sphere_array_reference.py``).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from scipy.interpolate import CubicSpline

#: Zick and Homsy (1982), simple cubic: ``K_ZH`` at solid fractions ``c``.
ZICK_HOMSY_SC = {0.125: 4.292, 0.343: 15.4, 0.5236: 42.1}
#: ``K_ZH`` of body- and face-centred cubic arrays (validation/stokes_sphere_arrays.py, 800
#: sources, 1,600 at c = 0.6; the digits shown are converged).
COMPUTED_BCC_FCC = {
    "bcc": {0.05: 2.569697, 0.1: 3.765566, 0.2: 7.041672, 0.3: 12.65732, 0.4: 23.1093,
            0.5: 44.0257, 0.6: 88.873},
    "fcc": {0.05: 2.569254, 0.1: 3.764590, 0.2: 7.05318, 0.3: 12.79277, 0.4: 23.9150,
            0.5: 47.9675, 0.6: 107.654},
}
#: ``K_ZH`` tables by lattice, the values :func:`drag_coefficient` interpolates.
DRAG_TABLES = {"sc": ZICK_HOMSY_SC, **COMPUTED_BCC_FCC}
#: Dilute constants: ``K_ZH -> 1 / (1 - alpha c^(1/3))`` as ``c -> 0``.
DILUTE_ALPHA = {"sc": 1.76012, "bcc": 1.79186, "fcc": 1.79175}
#: Spheres per conventional cube.
SPHERES_PER_CUBE = {"sc": 1, "bcc": 2, "fcc": 4}


def drag_coefficient(lattice: str, c: float) -> float:
    """``K_ZH`` of ``lattice`` at solid fraction ``c``, interpolated in the table.

    ``log K_ZH`` against ``x = c^(1/3)`` (the variable of the dilute expansion) by a cubic
    spline through ``(0, 0)`` with the dilute slope ``alpha`` there and the table's points
    (not-a-knot at the last one, extended past it). Checked against fresh solves at fractions
    not in the tables (tests/unit/sph/test_sphere_array_reference.py): within 2.5 % for simple
    cubic (three published points), within 0.5 % for BCC and FCC."""
    if lattice not in DRAG_TABLES:
        raise ValueError(f"lattice must be one of {sorted(DRAG_TABLES)}, got {lattice!r}")
    if not c > 0.0:
        raise ValueError(f"solid fraction must be > 0, got {c}")
    return math.exp(float(_log_drag_spline(lattice)(math.pow(c, 1.0 / 3.0))))


@cache
def _log_drag_spline(lattice: str) -> CubicSpline:
    table = DRAG_TABLES[lattice]
    cs = sorted(table)
    x = np.concatenate([[0.0], np.cbrt(cs)])
    y = np.concatenate([[0.0], np.log([table[k] for k in cs])])
    return CubicSpline(x, y, bc_type=((1, DILUTE_ALPHA[lattice]), "not-a-knot"))


def array_permeability(lattice: str, c: float, L: float, a: float) -> float:
    """The permeability (m2) of the array whose conventional cube has side ``L`` and spheres
    of radius ``a``, from :func:`drag_coefficient`."""
    return L ** 3 / (6.0 * math.pi * a * SPHERES_PER_CUBE[lattice] * drag_coefficient(lattice, c))
