"""Conservation, restart equivalence, determinism, progress/cancellation, CLI, post-processing."""

import json
from pathlib import Path

import numpy as np
import pytest

from worker.sph import SPHConfig, run
from worker.sph.cli import main
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID
from worker.sph.postprocess import fit_single_cell

ROOT = Path(__file__).resolve().parents[3]
TINY = ROOT / "examples" / "sph" / "tiny.toml"


def tiny(**over) -> SPHConfig:
    cfg = SPHConfig.from_file(TINY)
    cfg.reentrainment = True
    for k, v in over.items():
        setattr(cfg, k, v)
    return cfg


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    return run(tiny(), out), out


def test_mass_and_particle_count_are_conserved_with_deposition(tiny_run):
    res, _ = tiny_run
    s = res.series
    assert res.summary["deposits"] > 0                       # the rule did fire
    assert s["deposits"][-1] == res.summary["deposits"]
    m = s["fluid_mass"]
    assert np.abs(m / m[0] - 1).max() < 1e-10
    st = res.state
    assert st.x.size == res.summary["geometry"]["n_total"]
    n_pore = ((st.kind == KIND_FLUID) | (st.kind == KIND_DEPOSIT)).sum()
    assert n_pore == res.summary["geometry"]["n_fluid"]
    assert np.isfinite(st.vx).all() and (st.x >= 0).all() and (st.x < res.summary["geometry"]["Lx"]).all()
    dep = st.kind == KIND_DEPOSIT
    # deposits are at rest once their velocity has ramped down (capture_relax_time)
    cfg = tiny()
    relax = cfg.capture_relax_steps(cfg.time_step())
    settled = dep & (st.step - st.changed_at >= relax)
    assert settled.any()
    assert (st.vx[settled] == 0).all() and (st.vy[settled] == 0).all()
    assert (st.C[dep] > 0.5).all()


def test_fluid_volume_is_held_fixed(tiny_run):
    """The non-conservative continuity equation would let the mean density drift; the
    volume constraint keeps sum m/rho over the fluid at sum m/rho0 (to round-off)."""
    st = tiny_run[0].state
    f = st.kind == KIND_FLUID
    v = (st.mass[f] / st.rho[f]).sum()
    v0 = (st.mass[f] / 1e3).sum()
    assert abs(v / v0 - 1) < 1e-12
    assert np.abs(st.rho[f] / 1e3 - 1).max() > 1e-8       # but densities are not all frozen


def test_outputs_written(tiny_run):
    _, out = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert {"Re", "Pe", "Ma", "V_cr_over_U"} <= set(summary["dimensionless_groups"])
    header = (out / "series.csv").read_text().splitlines()[0]
    assert header == ("t,K,K_ratio,deposits,mean_speed,max_density_error,mach,fluid_mass,"
                      "g,tracking_error,t_dimensionless,deposits_cell_0")
    snaps = sorted((out / "snapshots").glob("snap_*.npz"))
    assert len(snaps) == 2
    with np.load(snaps[1]) as z:
        assert abs(float(z["t"]) - 1.0e-2) < 1e-5
        assert {"x", "y", "kind", "speed", "c_ratio", "pressure"} <= set(z.files)
    assert len(list((out / "checkpoints").glob("ckpt_*.npz"))) >= 4


def test_restart_is_bit_for_bit(tiny_run, tmp_path):
    ref, out = tiny_run
    ckpt = out / "checkpoints" / "ckpt_000002000.npz"
    res = run(tiny(), tmp_path, restart_from=ckpt)
    for name, a in ref.state.arrays().items():
        assert np.array_equal(a, getattr(res.state, name)), name
    assert np.array_equal(ref.series["K"], res.series["K"])
    assert np.array_equal(ref.series["deposits"], res.series["deposits"])
    with np.load(out / "snapshots" / "snap_0001.npz") as a, \
            np.load(tmp_path / "snapshots" / "snap_0001.npz") as b:
        assert np.array_equal(a["pressure"], b["pressure"])


def test_restart_rejects_changed_physics(tiny_run, tmp_path):
    _, out = tiny_run
    with pytest.raises(ValueError, match="different physics"):
        run(tiny(mu=2e-3), tmp_path, restart_from=out / "checkpoints" / "ckpt_000001000.npz")


def test_deterministic_across_thread_counts_and_cancel_then_resume(tmp_path):
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    short = {"t_end": 3e-4, "spinup_time": 3e-4, "checkpoint_every": 0, "snapshot_times": []}
    a = run(tiny(threads=1, **short))
    calls = []
    b = run(tiny(threads=2, chunk_steps=20, **short), tmp_path,
            progress=lambda f, t, r: calls.append((f, t, r)),
            should_cancel=lambda: len(calls) >= 3)
    assert b.status == "cancelled" and len(calls) == 3
    assert 0 < calls[0][0] < calls[1][0] < 1 and calls[0][2] > 0
    ck = sorted((tmp_path / "checkpoints").glob("*.npz"))
    assert len(ck) == 1
    c = run(tiny(threads=2, **short), tmp_path / "resumed",
            restart_from=ck[0])
    assert c.status == "finished"
    for name, arr in a.state.arrays().items():
        assert np.array_equal(arr, getattr(c.state, name)), name


def test_cli_smoke(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.read_text().replace("t_end = 2.0e-2", "t_end = 1.0e-3")
                   .replace("snapshot_times = [0.0, 1.0e-2]", "snapshot_times = [0.0]"))
    rc = main(["run", str(cfg), "-o", str(tmp_path / "out"), "--no-progress"])
    assert rc == 0
    assert "finished" in capsys.readouterr().out
    assert (tmp_path / "out" / "series.npz").exists()
    assert (tmp_path / "out" / "snapshots" / "snap_0000.npz").exists()


def test_fit_single_cell_recovers_known_curve():
    from worker.models.single_cell import single_cell
    t = np.linspace(-1, 20, 200)
    y = single_cell(t, k_fin_ratio=0.3, tau=6.0, t_onset=1.0)
    fit = fit_single_cell(t, y)
    vals = {p["name"]: p["value"] for p in fit["parameters"]}
    assert vals["k_fin_ratio"] == pytest.approx(0.3, rel=1e-3)
    assert vals["tau"] == pytest.approx(6.0, rel=1e-3)


def test_an_unstable_run_stops_with_its_reason():
    """A sound speed far below the flow's (Mach ~ 10) blows up within a few hundred steps;
    the run stops there with what went wrong rather than continuing on NaNs."""
    from worker.sph.simulation import RunUnstable

    with pytest.raises(RunUnstable, match="went unstable.*raise the sound speed"):
        run(tiny(c=2e-3, dt=None, t_end=2e-2, checkpoint_every=0, snapshot_times=[]))
