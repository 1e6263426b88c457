"""The fitted wall's local expansion (worker/sph/wall_fit.py) solves Stokes to its stated order.

The expansion is what every grain wall extends the fluid's flow with; a wrong coefficient in
it is a wrong wall. Checked here without the solver: in Cartesian coordinates about a surface
point (``X`` along the tangent, ``Y`` along the normal, the grain's centre at ``(0, -R)``) the
continuity and momentum residuals of the expanded ``u`` and ``p``, by central differences, at
points a distance ``eps`` from the surface point and at ``eps / 2``. The velocity is complete to
third order, so continuity is met to ``O(eps^3)`` (a halving divides the residual by 8); the
pressure to third order less its ``p3`` and ``A'''`` terms, so momentum is met to ``O(eps^2)``
(a halving divides by 4). A wrong third-order velocity term would leave an ``O(eps)`` momentum
residual (ratio 2), a wrong second-order one an ``O(1)`` residual.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from worker.sph.wall_fit import FIT_COLUMNS, _basis_p, _known_p, model_velocity

R = 1.3
MU = 0.7
COEF = dict(alpha=0.9, beta=-0.4, gamma=0.35, p0=0.2, p1=0.6, p2=-0.45, f_t=0.25, f_n=-0.3)


def fields(X: float, Y: float) -> tuple[float, float, float]:
    """``(u_X, u_Y, p)`` of the expansion at ``(X, Y)``."""
    k = 1.0 / R
    d = math.hypot(X, Y + R) - R
    tau = X
    c = COEF
    coef = np.zeros((1, FIT_COLUMNS))
    coef[0, :] = (c["alpha"], c["beta"], 0.5 * (c["p1"] - c["f_t"]) / MU, 0.0, 0.0, c["gamma"],
                  c["p2"] / MU, c["f_n"] / MU)
    ut, un = model_velocity(coef, 0, d, tau, k)
    b0, b1, b2 = _basis_p(d, tau, k)
    p = (c["p0"] * b0 + c["p1"] * b1 + c["p2"] * b2
         + _known_p(c["beta"], c["gamma"], c["f_n"], c["f_t"], MU, d, tau, k))
    return ut, un, p


def residuals(X: float, Y: float, step: float) -> tuple[float, float]:
    """``(|div u|, |mu lap u - grad p + f|)`` at ``(X, Y)`` by central differences."""
    f0 = np.array(fields(X, Y))
    fx1, fx0 = np.array(fields(X + step, Y)), np.array(fields(X - step, Y))
    fy1, fy0 = np.array(fields(X, Y + step)), np.array(fields(X, Y - step))
    dX = (fx1 - fx0) / (2 * step)
    dY = (fy1 - fy0) / (2 * step)
    lap = (fx1 + fx0 + fy1 + fy0 - 4 * f0) / (step * step)
    div = dX[0] + dY[1]
    mom = np.hypot(MU * lap[0] - dX[2] + COEF["f_t"], MU * lap[1] - dY[2] + COEF["f_n"])
    return abs(div), float(mom)


@pytest.mark.parametrize("direction", [(0.3, 0.95), (-0.6, 0.8), (0.9, 0.45)])
def test_expansion_solves_stokes_to_its_order(direction):
    ux, uy = direction
    res = {}
    for eps in (0.04, 0.02):
        res[eps] = residuals(eps * ux, eps * uy, 1e-3 * eps)
    div_ratio = res[0.04][0] / res[0.02][0]
    mom_ratio = res[0.04][1] / res[0.02][1]
    # O(eps^3) and O(eps^2); the margins allow the next order's share at eps = 0.04 R / 1.3
    assert div_ratio > 6.0, res
    assert mom_ratio > 3.0, res
    # and the residuals are small against the terms they balance (|grad p| ~ 1 here)
    assert res[0.02][1] < 0.05


def test_no_slip_on_the_surface():
    """On the surface (``d = 0``) the expanded velocity vanishes whatever the coefficients."""
    for s in (-0.3, 0.1, 0.25):
        phi = s / R
        X, Y = R * math.sin(phi), R * math.cos(phi) - R
        ut, un, _ = fields(X, Y)
        assert abs(ut) < 1e-14 and abs(un) < 1e-14
