"""Steady mode: the levelled-off criterion on synthetic series and on a real start-up flow."""

import json

import numpy as np
import pytest

from worker.sph import SPHConfig, run
from worker.sph.steady import SteadyCriterion, drift, spread

T = np.linspace(0.0, 10.0, 401)


def test_spread_is_range_over_mean():
    assert spread(np.array([0.98, 1.0, 1.02])) == pytest.approx(0.04)
    assert spread(np.array([])) == float("inf")
    assert spread(np.zeros(3)) == float("inf")


def test_exponential_approach_stops_only_when_what_is_left_is_below_the_tolerance():
    """K = 1 - exp(-t/tau): the verdict turns at the first t where the last quarter's spread
    is <= tol, and the remaining distance to the limit there is below tol (module docstring)."""
    crit = SteadyCriterion(tolerance=0.01)
    tau = 0.8
    K = 1.0 - np.exp(-T / tau)
    first = next(k for k in range(10, T.size)
                 if crit.judge(T[:k + 1], K[:k + 1], np.zeros(k + 1)).levelled)
    assert not crit.judge(T[:first], K[:first], np.zeros(first)).levelled
    remaining = 1.0 - K[first]
    assert remaining < 0.01, remaining
    assert T[first] < 6 * tau           # and it does not wait much longer than it must


@pytest.mark.parametrize("slope", [1e-6, 1e-2, 1e3])
def test_a_rise_from_rest_never_levels_whatever_its_slope(slope):
    K = slope * T
    verdict = SteadyCriterion(tolerance=0.01).judge(T, K, np.zeros(T.size))
    assert not verdict.levelled
    assert verdict.K_spread == pytest.approx(0.25 / 0.875, rel=0.02)


def test_a_drift_counts_by_its_change_over_the_window():
    """1 + a t changes by 0.25 a t_end / (1 + 0.875 a t_end) over the last quarter."""
    crit = SteadyCriterion(tolerance=0.01)
    assert not crit.judge(T, 1.0 + 0.1 * T, np.zeros(T.size)).levelled     # 13 %
    assert crit.judge(T, 1.0 + 1e-4 * T, np.zeros(T.size)).levelled        # 0.025 %


def test_an_oscillation_levels_once_its_amplitude_is_inside_the_tolerance():
    crit = SteadyCriterion(tolerance=0.01)
    big = 1.0 + 0.02 * np.sin(40 * T)            # peak to peak 4 %
    small = 1.0 + 0.004 * np.sin(40 * T)         # 0.8 %
    assert not crit.judge(T, big, np.zeros(T.size)).levelled
    assert crit.judge(T, small, np.zeros(T.size)).levelled


def test_deposition_runs_need_deposits_and_a_levelled_count():
    crit = SteadyCriterion(tolerance=0.02, with_deposits=True)
    flat_K = np.ones(T.size)
    assert not crit.judge(T, flat_K, np.zeros(T.size)).levelled          # region I
    growing = 100.0 * T
    assert not crit.judge(T, flat_K, growing).levelled                  # still depositing
    plateau = np.full(T.size, 500.0)
    verdict = crit.judge(T, flat_K, plateau)
    assert verdict.levelled and verdict.deposit_spread == 0.0


def test_the_drift_test_sees_a_slow_tail_the_spread_does_not():
    """K on a tail 0.3 % exp(-t / 15) (t in ms, the rate drive's slow pole in a wide cell),
    judged at 10 ms: the last quarter changes by 0.04 %, inside a 0.1 % tolerance, while
    0.15 % is still to come. The spread passes it; with the time constant the drift test
    reads the change to come (slope x T = 0.3 % exp(-t/15) at the window's middle) and
    holds it back, and it passes the same series once the tail is within the tolerance."""
    t = np.linspace(0.0, 10.0, 401)
    K = 1.0 - 0.003 * np.exp(-t / 15.0)
    assert SteadyCriterion(tolerance=1e-3).judge(t, K, np.zeros(t.size)).levelled
    verdict = SteadyCriterion(tolerance=1e-3, relaxation_time=15.0).judge(t, K, np.zeros(t.size))
    assert not verdict.levelled
    assert verdict.K_spread < 1e-3
    assert verdict.K_drift == pytest.approx(0.003 * np.exp(-8.75 / 15.0), rel=0.01)
    late = np.linspace(0.0, 40.0, 1601)
    K_late = 1.0 - 0.003 * np.exp(-late / 15.0)          # 0.02 % to come at 40
    assert SteadyCriterion(tolerance=1e-3, relaxation_time=15.0).judge(
        late, K_late, np.zeros(late.size)).levelled


def test_drift_is_zero_on_a_flat_series_and_without_a_time_constant():
    t = np.linspace(0.0, 1.0, 50)
    ripple = 1.0 + 1e-4 * np.sin(2 * np.pi * 12.0 * t)
    assert drift(t, np.ones(t.size), 5.0) == 0.0
    assert drift(t, 1.0 + 0.1 * t, 0.0) == 0.0
    assert drift(t, ripple, 1.0) < 1e-4               # a ripple has no trend to speak of


def test_min_time_and_min_samples_hold_it_back():
    K = np.ones(T.size)
    assert not SteadyCriterion(min_time=20.0).judge(T, K, K).levelled
    assert not SteadyCriterion().judge(T[:6], K[:6], K[:6]).levelled    # 2 samples in window


def _channel(t_end_viscous: float, **kw) -> SPHConfig:
    H = 1.0e-4
    return SPHConfig(geometry="channel", channel_width=H, channel_length=1e-4, dx=H / 10,
                     deposition=False, inject=False, t_end=t_end_viscous * H * H / 1e-6,
                     series_every=20, integrator="verlet", **kw)


def test_steady_mode_stops_a_start_up_flow_early_at_the_converged_permeability():
    """Plane Poiseuille from rest: K(t) levels off on the time scale H^2 / (pi^2 nu). With a
    ceiling of 1.5 H^2/nu, steady mode at 0.5 % stops well before it, and K there is within
    0.5 % of the ceiling run's K (the criterion's guarantee for an exponential approach)."""
    full = run(_channel(1.5))
    stopped = run(_channel(1.5, stop_when_steady=True, steady_tolerance=0.005))
    steady = stopped.summary["steady"]
    assert steady["reached"] is True
    assert steady["t_stop"] < 0.7 * full.series["t"][-1]
    assert steady["K_spread"] <= 0.005 and steady["window_samples"] >= 8
    assert stopped.summary["K_final"] == pytest.approx(full.summary["K_final"], rel=0.005)
    assert full.summary["steady"] is None


def test_steady_mode_runs_to_the_ceiling_on_a_rising_series():
    """A ceiling of 0.05 H^2/nu ends while the flow is still accelerating: not levelled."""
    res = run(_channel(0.05, stop_when_steady=True, steady_tolerance=0.005))
    assert res.summary["steady"]["reached"] is False
    assert res.summary["steady"]["t_stop"] is None
    assert res.state.step == res.summary["n_steps"]


def test_cli_steady_flag_stops_the_run_and_says_so(tmp_path, capsys):
    from worker.sph.cli import main
    cfg = _channel(1.5)
    lines = ["[sph]"] + [f"{k} = {json.dumps(v)}" for k, v in cfg.to_dict().items()
                         if v is not None and k != "snapshot_times"]
    path = tmp_path / "channel.toml"
    path.write_text("\n".join(lines) + "\n")
    assert main(["run", str(path), "-o", str(tmp_path / "out"), "--no-progress",
                 "--steady", "0.005"]) == 0
    out = capsys.readouterr().out
    assert "steady at t = " in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["steady"]["reached"] and summary["steady"]["tolerance"] == 0.005
    assert summary["steps"] < summary["n_steps"]


#: K / S^2 of the Morris lattice, D / S = 0.4 (validation/stokes_fe.py, converged to ~1e-6).
K_FE_MORRIS = 0.0329482


def _morris(n: int, **kw) -> SPHConfig:
    S = 2.5e-4
    opts = {"wall_condition": "surface", "density_diffusion": "antuono", "integrator": "verlet",
            "series_every": 10, **kw}
    cfg = SPHConfig(D=0.4 * S, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    **opts)
    cfg.c = 0.99 * cfg.matched_sound_speed()     # the acoustic step is the viscous one
    return cfg


def test_the_rate_drive_levels_a_wide_pore_off_sooner_than_a_constant_force():
    """The steady-permeability recipe (examples/sph/steady_permeability.toml) on the Morris
    lattice at S/dx = 60 (3,324 particles): under a constant force K approaches its limit
    with the flow's slowest mode (about 3 ms here, 1.4 K / (nu phi)); the rate drive holds the
    mean flow, which takes that mode out, and leaves the loop's own slow pole (31 ms here),
    which the drift test extrapolates with. Measured: steady mode at 0.5 % stops the
    rate-driven run at 10.5 ms with K 0.28 % below the FE value (without the drift test it
    stopped at 7.9 ms, -0.35 %; the constant force's K after 30 ms, i.e. converged, is
    +0.07 %), while the force-driven run at that time is still 3.8 % low (8.5 % at 7.9 ms).
    Bounds: stop before 15 ms, K within 1 % (the tolerance plus the converged wall error,
    with room), the force-driven K more than 2 % low."""
    S = 2.5e-4
    K_ref = K_FE_MORRIS * S * S
    rate = run(_morris(60, drive="rate", U=K_ref * 1e-2 / 1e-6, t_end=20e-3,
                       stop_when_steady=True, steady_tolerance=0.005))
    steady = rate.summary["steady"]
    assert steady["reached"], steady
    t_stop = steady["t_stop"]
    assert t_stop < 15e-3
    assert abs(rate.summary["K_final"] / K_ref - 1.0) < 0.01
    force = run(_morris(60, drive="force", g=1e-2, t_end=t_stop))
    assert force.summary["K_final"] / K_ref - 1.0 < -0.02
