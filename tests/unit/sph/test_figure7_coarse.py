"""The paper's Figure 7 at a coarse resolution: three regions, cells in turn, a deep fall.

The preset ``paper_figure7`` (S/dx = 60, four cells) takes about 16 minutes on two threads;
its figures are in docs/sph-figure7.md from ``validation/paper_figure7.py``. Here the same
groups run at S/dx = 30 with two cells, V_cr/U scaled for the coarser rule (the capture acts
one spacing from a deposit, so the stall width in spacings, not in S, is what the group
fixes), in steady mode with t_end 4 S/U as the ceiling. Measured on this configuration
(2026-12-18, Courant 0.5, sealed pores joining the deposit, attachment time 0.1 S/U): steady
at t U/S = 2.02, K/K_init 0.260 at the end, fit K_fin/K_init 0.274 and tau 1.32 S/U, onsets
0.36 and 0.72 S/U; re-measured on 2026-12-23, K/K_init 0.256 at the end (the run uses the
paper's wall condition, so its lattice is the cell-centred one throughout). With the
attachment time at 0.25 S/U: steady at 2.35-3.60 over four replicates whose capture draws
differ, K/K_init 0.246-0.294 at the end, tau 1.94-2.27 S/U: the bounds below are several
such spreads wide."""

from __future__ import annotations

import numpy as np
import pytest

from worker.sph import run
from worker.sph.postprocess import fit_single_cell
from worker.sph.presets import PAPER_FIGURE7
from worker.sph.similarity import SimilaritySpec

# One thread: the suite runs this beside another test process, and two threads on the one
# free core took 153 s against 54 s for one (the results do not depend on the thread count).
COARSE = {"S_over_dx": 30.0, "V_cr_over_U": 2.5, "nx": 2, "snapshot_times": [],
          "series_every": 100, "threads": 1}


@pytest.fixture(scope="module")
def coarse_run():
    spec = SimilaritySpec.from_dict({**PAPER_FIGURE7.to_dict(), **COARSE})
    return spec, run(spec.to_config())


def test_region_one_is_flat_until_the_first_deposits(coarse_run):
    """Before the first deposit K/K_init stays within the ripple of the rate drive: measured
    0.979-1.005 (2026-12-23; S/dx = 30 puts this geometry's throat at 6 spacings, so the
    lattice is registered to it), 0.990-1.010 on the cell-centred lattice. K_init is one
    sample of that ripple, taken here near a crest. Bound 3 %: a third of the ripple above
    the measured, and far short of region two's fall (to under half)."""
    _, res = coarse_run
    s = res.series
    t, k, dep = s["t_dimensionless"], s["K_ratio"], s["deposits"]
    before = (t >= 0) & (dep == 0)
    assert before.sum() >= 10                       # the front needs time to reach C_cr
    assert np.nanmax(np.abs(k[before] - 1.0)) < 0.03


def test_region_two_falls_well_below_half_and_region_three_is_stable(coarse_run):
    """Stable: steady mode stopped the run before its ceiling because over the last quarter
    K/K_init and the deposit count each varied by at most 2 % (the issue's criterion)."""
    _, res = coarse_run
    s = res.series
    steady = res.summary["steady"]
    assert steady["reached"], steady
    assert steady["K_spread"] <= 0.02 and steady["deposit_spread"] <= 0.02
    t = s["t_dimensionless"]
    last = t >= 0.75 * t[-1]
    for name in ("K_ratio", "deposits"):
        v = s[name][last]
        assert (v.max() - v.min()) / v.mean() <= 0.02, name
    assert s["K_ratio"][-1] < 0.5
    # region II: K falls over the deposit's growth, never rising by more than the ripple
    growing = (s["deposits"] > 0) & ~last
    k = s["K_ratio"][growing]
    assert np.all(np.diff(k) < 0.03)


def test_single_cell_fit_gives_a_deep_impairment(coarse_run):
    spec, res = coarse_run
    s = res.series
    fit = fit_single_cell(s["t"], s["K_ratio"])
    v = {p["name"]: p["value"] for p in fit["parameters"]}
    assert 0.05 < v["k_fin_ratio"] < 0.4
    assert fit["rmse"] < 0.05
    assert v["tau"] / spec.time_scale > 0.1


def test_the_first_cell_deposits_first_and_the_next_in_turn(coarse_run):
    spec, res = coarse_run
    onsets = res.summary["cell_onset_times"]
    assert all(t is not None for t in onsets)
    assert onsets[0] < onsets[1]
    assert res.summary["cell_onset_delay"] / spec.time_scale > 0.1


def test_the_run_stays_numerically_sound(coarse_run):
    _, res = coarse_run
    assert res.summary["max_density_error"] < 0.1
    assert res.summary["max_mach"] < 0.1
    assert res.summary["drive"]["max_abs_tracking_error"] < 0.1
