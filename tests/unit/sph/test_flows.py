"""Flow validation at coarse resolution (fine resolutions: validation/sph_validation.py)."""

import numpy as np
import pytest

from worker.sph import SPHConfig, run
from worker.sph.kernel import KIND_FLUID

K_REF = 1.143e-10   # spec: Taylor-Hood FE Stokes solution at the paper's geometry


@pytest.mark.parametrize("integrator", ["verlet", "midpoint"])
def test_plane_poiseuille_within_2_percent(integrator):
    """Body-force-driven channel, 20 particles across, steady after one H^2/nu (residual of
    the slowest transient mode exp(-pi^2) ~ 5e-5), with either time integrator."""
    H = 1.0e-4
    cfg = SPHConfig(geometry="channel", channel_width=H, channel_length=5e-5, dx=H / 20,
                    deposition=False, inject=False, t_end=H * H / 1e-6, series_every=200,
                    integrator=integrator)
    res = run(cfg)
    st = res.state
    f = st.kind == KIND_FLUID
    y = st.y[f]
    ua = cfg.g / (2 * cfg.nu) * y * (H - y)
    err = np.abs(st.vx[f] - ua).max() / ua.max()
    assert err < 0.02, err
    assert np.abs(st.vy[f]).max() < 1e-3 * ua.max()


def _array_permeability(n: int) -> tuple[float, dict]:
    cfg = SPHConfig(nx=1, ny=1, dx=2.5e-4 / n, deposition=False, inject=False, t_end=3.0e-3,
                    series_every=20)
    res = run(cfg)
    return res.summary["K_final"], res.series


def test_square_array_permeability_coarse_and_converging():
    """At 20 and 40 spacings per cell (4 and 8 across the throat) the error is 13 % and 5 %;
    the fine resolutions that meet the spec's 5 % are in validation/ (docs/sph-validation.md).
    Here: within 7 % at 40, the error shrinking by refinement, and the series levelled off."""
    k20, _ = _array_permeability(20)
    k40, s40 = _array_permeability(40)
    e20 = abs(k20 / K_REF - 1)
    e40 = abs(k40 / K_REF - 1)
    assert e40 < 0.07, (k40, e40)
    assert e40 < 0.6 * e20, (e20, e40)
    K = s40["K"]
    last = K[3 * len(K) // 4:]
    assert (last.max() - last.min()) / last.mean() < 0.015     # levelled off (acoustic ripple)
