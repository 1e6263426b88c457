"""The 3-D run's time loop and outputs (worker/sph/simulation3d.py): parameters resolved,
snapshots at the requested times, a cancelled run continued bit for bit, the run file."""

import json

import numpy as np
import pytest

from worker.sph.kernel import KIND_WALL
from worker.sph.run3d import config_toml_3d, table_from_file
from worker.sph.simulation3d import (
    SERIES_COLUMNS_3D,
    config_3d,
    load_checkpoint_3d,
    resolve_parameters_3d,
    run_3d,
)
from worker.sph.snapshots import read_series
from worker.sph.solver3d import Config3D, Solver3D

# A coarse simple-cubic cell (10 spacings: about 1,000 particles), 150 steps.
CELL = {"geometry": "sc", "solid_fraction": 0.125, "L": 1.0e-4, "spacings": 10}


def short_run(**extra) -> dict:
    """Parameters for 150 steps of the coarse cell, snapshots at 0, 60 and 120 steps."""
    p = resolve_parameters_3d({**CELL, **extra})
    dt = Solver3D(config_3d(p)).dt
    p["t_end"] = 150 * dt
    p["snapshot_times"] = [0.0, 60 * dt, 120 * dt]
    p["sample_every"] = 5
    return p


def test_parameters_are_resolved_into_what_the_run_does():
    """g and t_end left unset are sized (and then stored), given ones kept; snapshots
    spread over [0, t_end]; an unknown key is named."""
    p = resolve_parameters_3d(CELL)
    assert p["dimension"] == 3 and p["g"] > 0 and p["t_end"] > 0
    assert len(p["snapshot_times"]) == 11 and p["snapshot_times"][-1] == pytest.approx(p["t_end"])
    q = resolve_parameters_3d({**CELL, "g": 0.25, "t_end": 1e-3})
    assert q["g"] == 0.25 and q["t_end"] == 1e-3
    assert resolve_parameters_3d(p) == p   # resolving is idempotent: one stored form
    assert p["wall_extrapolation_cap"] == 3.0     # a cubic array's: Config3D's
    pack = {"geometry": "random", "n_beads": 4, "porosity": 0.4, "spacings": 12}
    assert resolve_parameters_3d(pack)["wall_extrapolation_cap"] == 1.5
    assert resolve_parameters_3d({**pack, "wall_extrapolation_cap": 2.0})[
        "wall_extrapolation_cap"] == 2.0
    with pytest.raises(ValueError, match=r"unknown 3-D configuration keys: \['spacing'\]"):
        resolve_parameters_3d({"spacing": 10})
    with pytest.raises(ValueError, match="solid_fraction"):
        resolve_parameters_3d({**CELL, "solid_fraction": 0.8})


def test_snapshots_series_and_a_cancelled_run_continued_bit_for_bit(tmp_path):
    p = short_run()
    whole = run_3d(p, tmp_path / "whole", chunk_steps=25)
    assert whole.status == "finished" and whole.summary["steps"] == 150
    snaps = sorted((tmp_path / "whole" / "snapshots").glob("snap_*.npz"))
    assert len(snaps) == 3
    with np.load(snaps[1]) as z:
        assert int(z["dimension"]) == 3 and z["x"].size == whole.summary["geometry"]["n_particles"]
        assert float(z["t"]) == pytest.approx(p["snapshot_times"][1])
        assert z["sphere_centres"].shape == (1, 3) and z["sphere_radii"][0] > 0
        assert np.all(z["speed"][z["kind"] == KIND_WALL] == 0.0)   # walls stay put
    series = read_series(tmp_path / "whole")
    assert list(series) == list(SERIES_COLUMNS_3D)
    assert series["K"][-1] == pytest.approx(whole.summary["K_final"], rel=1e-12)
    assert series["K"][-1] > series["K"][1] > 0   # the flow is starting up

    calls = []
    cut = run_3d(p, tmp_path / "cut", chunk_steps=25,
                 should_cancel=lambda: (calls.append(1), len(calls) >= 3)[1])
    assert cut.status == "cancelled" and cut.state.step == 75
    ckpt = cut.checkpoints[-1]
    arrays, step, _extra, config = load_checkpoint_3d(ckpt)
    assert step == 75 and config["dimension"] == 3
    rest = run_3d(p, tmp_path / "cut", chunk_steps=25, restart_from=ckpt)
    assert rest.status == "finished"
    np.testing.assert_array_equal(rest.series["K"], whole.series["K"])
    np.testing.assert_array_equal(rest.state.x, whole.state.x)
    assert len(sorted((tmp_path / "cut" / "snapshots").glob("snap_*.npz"))) == 3


def test_a_checkpoint_is_continued_only_with_its_physics(tmp_path):
    p = short_run()
    cut = run_3d(p, tmp_path, chunk_steps=25, should_cancel=lambda: True)
    with pytest.raises(ValueError, match=r"different physics: \['mu'\]"):
        run_3d({**p, "mu": 2e-3}, tmp_path, restart_from=cut.checkpoints[-1])


def test_the_run_file_round_trips(tmp_path):
    p = resolve_parameters_3d(CELL)
    path = tmp_path / "run.toml"
    path.write_text(config_toml_3d(p, ["a header"]))
    assert path.read_text().startswith("# a header\n[sph3d]\n")
    table = table_from_file(path)
    assert resolve_parameters_3d(table) == p
    assert Config3D(**{k: v for k, v in table.items() if k != "snapshot_times"}).g == p["g"]
    json.dumps(p)   # stored as JSON


def test_a_deposition_run_is_continued_bit_for_bit(tmp_path):
    """Constant rate, 100 steps of spin-up then 900 of injection with deposition (the first
    deposit at about step 550): cancelled at step 700, after deposits have formed, and
    continued, the run ends with the uninterrupted series, kinds
    and concentrations (the checkpoint carries C, changed_at, the counters and the drive)."""
    from worker.sph.solver3d import build_geometry, matched_sound_speed

    base = resolve_parameters_3d({**CELL, "spacings": 12, "drive": "rate", "U": 1.0,
                                  "deposition": True, "g": 1.0, "t_end": 1.0})
    geom = build_geometry(config_3d(base))
    c = matched_sound_speed(config_3d(base), geom)
    U = 0.02 * c
    p = resolve_parameters_3d({**base, "U": U, "V_cr": 0.5 * U, "g": U * 1e-6 / 4.3e-10,
                               "snapshot_times": None, "t_end": 1.0})
    dt = Solver3D(config_3d(p)).dt
    p.update(spinup_time=100 * dt, t_end=900 * dt, sample_every=10,
             snapshot_times=[0.0, 450 * dt, 900 * dt])
    whole = run_3d(p, tmp_path / "whole", chunk_steps=50)
    assert whole.summary["deposits"] > 0 and whole.summary["K_init"] > 0
    series = whole.series
    assert np.isnan(series["K_ratio"][series["t"] < 0]).all()   # no K_init before injection
    assert series["K_ratio"][-1] < 1.0 and series["mean_C"][-1] > 0
    calls = []
    cut = run_3d(p, tmp_path / "cut", chunk_steps=50,
                 should_cancel=lambda: (calls.append(1), len(calls) >= 14)[1])
    assert cut.status == "cancelled" and cut.state.step == 700
    assert int((cut.state.kind == 2).sum()) > 0     # deposits exist at the cut
    rest = run_3d(p, tmp_path / "cut", chunk_steps=50, restart_from=cut.checkpoints[-1])
    for name in SERIES_COLUMNS_3D:
        np.testing.assert_array_equal(rest.series[name], whole.series[name], err_msg=name)
    np.testing.assert_array_equal(rest.state.kind, whole.state.kind)
    np.testing.assert_array_equal(rest.state.C, whole.state.C)
    assert rest.summary["deposits_made"] == whole.summary["deposits_made"]
    with np.load(tmp_path / "whole" / "snapshots" / "snap_0002.npz") as z:
        assert (z["kind"] == 2).sum() == whole.summary["deposits"]
        assert z["c_ratio"].max() == pytest.approx(1.0)
