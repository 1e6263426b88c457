"""Constant-rate drive and runs by dimensionless groups (spec "Driving", "Similarity")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from worker.sph import SPHConfig, run
from worker.sph.config import config_toml, dimensionless_groups
from worker.sph.drive import ConstantRate, closed_loop_slow_time
from worker.sph.similarity import SimilaritySpec, config_from_mapping

ROOT = Path(__file__).resolve().parents[3]
TINY = ROOT / "examples" / "sph" / "tiny.toml"


def tiny_rate(**over) -> SPHConfig:
    """The tiny deposition cell at a constant Darcy velocity close to its force-driven one."""
    cfg = SPHConfig.from_file(TINY)
    cfg.drive = "rate"
    cfg.U = 2.0e-3
    cfg.spinup_time = 8.0e-3      # six controller time constants (t_c = 1.25 ms here)
    cfg.reentrainment = True
    for k, v in over.items():
        setattr(cfg, k, v)
    cfg.validate()
    return cfg


@pytest.fixture(scope="module")
def rate_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rate")
    return run(tiny_rate(), out), out


def test_controller_reaches_the_force_of_the_target_on_a_model_plant():
    """On the plant du/dt = (g K / nu - u) / t_r the log-PI law settles on g = nu U / K
    for permeabilities five times apart (the loop gain does not depend on K)."""
    nu, U, t_r, dt = 1e-6, 1e-3, 1e-3, 1e-5
    for K in (1e-10, 2e-11):
        drive = ConstantRate(U, g_start=nu * U / 1e-10, response_time=5 * t_r, g_max=1e9)
        u = 0.0
        for _ in range(20_000):
            u += dt * (drive.g * K / nu - u) / t_r
            drive.update(u, dt)
        assert u == pytest.approx(U, rel=1e-4)
        assert drive.g == pytest.approx(nu * U / K, rel=1e-3)


def test_settling_time_is_the_slow_decay_of_the_loop_on_a_model_plant():
    """The drive's ``settling_time`` (steady mode's drift test extrapolates with it) is the
    rate at which the tracking error finally decays on the plant du/dt = (g K / nu - u) / t_p,
    started 2 % off: measured between 80 and 120 ms, where the fast pole (1.2 ms) is gone;
    2 % allows the log law's departure from the linearised loop at a 2 % error."""
    nu, U, K, t_p, t_c, dt = 1e-6, 1e-3, 1e-10, 1e-3, 5e-3, 1e-5
    drive = ConstantRate(U, g_start=1.02 * nu * U / K, response_time=t_c, g_max=1e9,
                         plant_time=t_p)
    T = drive.settling_time
    assert T == pytest.approx(closed_loop_slow_time(t_p, t_c, 4.0))
    assert 4.0 * t_c < T < 5.0 * t_c          # near (1 + k_p) t_c, as the module says
    u = U
    err = {}
    for k in range(1, 12_001):
        u += dt * (drive.g * K / nu - u) / t_p
        drive.update(u, dt)
        if k in (8_000, 12_000):
            err[k] = u / U - 1.0
    rate = math.log(err[8_000] / err[12_000]) / 0.04
    assert rate == pytest.approx(1.0 / T, rel=0.02)
    # without the plant's lag the pole is (1 + k_p) t_c; complex poles decay at 2 t_p / (1 + k_p)
    assert closed_loop_slow_time(0.0, t_c, 4.0) == pytest.approx(5.0 * t_c)
    assert closed_loop_slow_time(t_p, 1e-5, 4.0) == pytest.approx(2.0 * t_p / 5.0)


def test_controller_never_exceeds_its_bound():
    drive = ConstantRate(1.0, g_start=1.0, response_time=1e-3, g_max=4.0)
    for _ in range(10_000):          # a plant that never moves: the integral would run away
        drive.update(0.0, 1e-4)
        assert drive.g <= 4.0
    assert drive.g_int == 4.0


def test_rate_drive_holds_U_through_deposition(rate_run):
    res, _ = rate_run
    s = res.series
    assert res.summary["deposits"] > 0                     # the deposits did change K
    assert np.nanmin(s["K_ratio"][s["t"] > 0]) < 0.99
    after = s["t"] >= 0                                    # the spin-up is over at injection
    err = s["tracking_error"][after]
    # The flow is held to 1 % over any viscous relaxation time (5 samples = 100 steps =
    # 1.9 t_r here); single samples of this 150-particle cell carry the particle noise of
    # the velocity sum (K/K_init scatters 0.4 % before any deposit), hence 2 % for them.
    window = np.convolve(err, np.ones(5) / 5, mode="valid")
    assert np.abs(window).max() < 0.01, np.abs(window).max()
    assert np.abs(err).max() < 0.02, np.abs(err).max()
    err = np.abs(err)
    # K from the force actually applied: K rho0 g(t) / mu is the measured u = U (1 + e)
    U = tiny_rate().target_velocity
    np.testing.assert_allclose(s["K"][after] * 1e3 * s["g"][after] / 1e-3,
                               U * (1 + s["tracking_error"][after]), rtol=1e-9)
    assert res.summary["drive"]["kind"] == "rate"
    assert res.summary["drive"]["max_abs_tracking_error"] == pytest.approx(err.max())


def test_restart_mid_deposition_is_bit_for_bit_with_the_rate_drive(rate_run, tmp_path):
    res, out = rate_run
    ckpts = sorted((out / "checkpoints").glob("ckpt_*.npz"))
    assert len(ckpts) >= 2
    mid = ckpts[len(ckpts) // 2]
    again = run(tiny_rate(), tmp_path, restart_from=mid)
    for name, arr in res.state.arrays().items():
        np.testing.assert_array_equal(getattr(again.state, name), arr, err_msg=name)
    for name, col in res.series.items():
        np.testing.assert_array_equal(again.series[name], col, err_msg=name)


def groups(**over) -> SimilaritySpec:
    base = dict(Re=0.5, Pe=300.0, V_cr_over_U=6.0, S_over_dx=12, t_end=0.6, spinup=0.05,
                extra={"nx": 1, "series_every": 20})
    base.update(over)
    return SimilaritySpec(**base)


def test_groups_give_the_dimensional_values_they_name():
    spec = groups()
    cfg = spec.to_config()
    U = cfg.target_velocity
    g = dimensionless_groups(cfg)
    assert g["Re"] == pytest.approx(0.5) and g["Pe"] == pytest.approx(300.0)
    assert g["V_cr_over_U"] == pytest.approx(6.0) and g["D_over_S"] == pytest.approx(0.8)
    assert g["S_over_dx"] == pytest.approx(12)
    assert cfg.t_end == pytest.approx(0.6 * cfg.S / U)
    assert cfg.capture_time == pytest.approx(spec.capture_time * cfg.S / U)
    assert spec.peak_speed() / cfg.c <= spec.Ma_max * (1 + 1e-12)   # Mach limit respected
    # density limit: the force's drop over the whole row of cells (it can collect in one
    # throat) within density_variation_max of rho0
    drop = spec.final_force() * cfg.nx * cfg.S / cfg.c ** 2
    assert drop <= spec.density_variation_max * (1 + 1e-12)
    report = spec.report()
    assert report["steps_per_time_unit"] == pytest.approx(spec.time_scale / cfg.time_step())


def test_the_sound_speed_grows_with_the_row_the_drop_can_collect_over():
    """Density-limited groups: four cells in a row need twice the sound speed of one."""
    one, four = groups(), groups(extra={"nx": 4, "series_every": 20})
    assert one.peak_speed() / one.Ma_max < one.sound_speed()          # density-limited
    assert four.sound_speed() == pytest.approx(2.0 * one.sound_speed(), rel=1e-12)
    assert four.to_config().nx == 4


def test_same_groups_at_another_scale_give_the_same_dimensionless_series():
    """Similarity: doubling S and the viscosity changes every dimensional value and no group;
    K/K_init against t U / S must agree to round-off."""
    a = run(groups().to_config())
    b = run(groups(S=5.0e-4, mu=3.0e-3).to_config())
    assert a.summary["time_scale_s"] != pytest.approx(b.summary["time_scale_s"])
    np.testing.assert_allclose(a.series["t_dimensionless"], b.series["t_dimensionless"],
                               rtol=1e-9)
    ka, kb = a.series["K_ratio"], b.series["K_ratio"]
    keep = np.isfinite(ka)
    # Not bit for bit: every dimensional value differs in its last bits (S, dt, c, ...), and
    # the particle motion amplifies round-off; 1e-5 is ten times the largest difference seen
    # over these 520 samples (1.3e-6), a thousandth of what any physical change gives.
    np.testing.assert_allclose(kb[keep], ka[keep], rtol=1e-5, atol=1e-9)
    np.testing.assert_array_equal(a.series["deposits"], b.series["deposits"])


def test_dimensionless_and_dimensional_files_give_the_same_run(tmp_path):
    spec = groups()
    by_groups = config_from_mapping({"similarity": {**spec.to_dict()}})
    text = config_toml(by_groups.to_dict())
    path = tmp_path / "dimensional.toml"
    path.write_text(text)
    by_values = SPHConfig.from_file(path)
    assert by_values == by_groups
    a, b = run(by_groups), run(by_values)
    for name, col in a.series.items():
        np.testing.assert_array_equal(b.series[name], col, err_msg=name)


def test_bad_groups_name_the_group():
    with pytest.raises(ValueError, match="D_over_S"):
        SimilaritySpec(D_over_S=1.2).validate()
    with pytest.raises(ValueError, match="Re"):
        SimilaritySpec(Re=-1).validate()
    with pytest.raises(ValueError, match="unknown similarity keys"):
        SimilaritySpec.from_dict({"Reynolds": 1})
    assert math.isfinite(SimilaritySpec().time_scale)
