"""Re-entrainment with hysteresis: no deposit/fluid flicker, but strong shear still erodes."""

from pathlib import Path

import numba
import numpy as np
import pytest

from worker.sph import SPHConfig
from worker.sph.geometry import build_geometry
from worker.sph.integrator import Solver, State
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID

TINY = Path(__file__).resolve().parents[3] / "examples" / "sph" / "tiny.toml"
STEPS = 6000


def _run(steps: int, **over) -> tuple[Solver, np.ndarray]:
    """Tiny cell, flow spun up, then every fluid particle loaded with C_in (deposits form at
    once); returns the solver and each particle's number of releases over ``steps`` steps."""
    cfg = SPHConfig.from_file(TINY)
    cfg.reentrainment = True
    cfg.sort_every = 0             # particles are followed by index here
    for k, v in over.items():
        setattr(cfg, k, v)
    g = build_geometry(cfg)
    s = Solver(cfg, g, State.initial(cfg, g))
    while s.state.step < s.n_spinup_steps:
        s.step()
    s.state.C[s.state.kind == KIND_FLUID] = cfg.C_in
    releases = np.zeros(g.n_total, np.int64)
    was = s.state.kind == KIND_DEPOSIT
    for _ in range(steps):
        s.step()
        now = s.state.kind == KIND_DEPOSIT
        releases += was & ~now
        was = now
    return s, releases


@pytest.fixture(autouse=True)
def one_thread():
    """The solver is driven directly here (run() would set cfg.threads): 204 particles."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def test_hysteresis_stops_flicker_and_high_shear_still_releases():
    # without hysteresis surface particles flip between deposit and fluid every few steps
    s0, rel0 = _run(STEPS, deposit_min_age=0.0, recapture_delay=0.0)
    assert rel0.max() > 20 and s0.deposits_released > 200
    # with the default hysteresis (h / V_release each way) a particle can complete at most
    # one cycle per (min age + recapture delay); the deposit itself is as large
    s1, rel1 = _run(STEPS)
    cycle = s1.min_age_steps + s1.recapture_steps
    assert cycle > 1000
    assert rel1.max() <= STEPS // cycle + 1
    assert s1.deposits_released < 0.05 * s0.deposits_released
    n0 = (s0.state.kind == KIND_DEPOSIT).sum()
    n1 = (s1.state.kind == KIND_DEPOSIT).sum()
    assert n1 > 0.5 * n0
    # five times the forcing: the shear erodes most of the (old enough) deposit
    s1.drive.g *= 5.0   # the constant-force drive holds the applied g
    r = s1.deposits_released
    for _ in range(1500):
        s1.step()
    assert s1.deposits_released - r > 0.5 * n1
    assert (s1.state.kind == KIND_DEPOSIT).sum() <= 0.5 * n1   # at most half remains
