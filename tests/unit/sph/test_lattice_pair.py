"""The paired run (``lattice_pair``): two lattices of one geometry stepped together, reported
as their mean; its series, steady verdict, checkpoints, restart and refusals."""

import json
import math

import numpy as np
import pytest

from worker.sph import SPHConfig, geometry, run
from worker.sph.checkpoint import PARTNER_PREFIX, load_checkpoint

S = 2.5e-4


def coarse(**over) -> SPHConfig:
    """c = 0.5 at S/dx = 24 (2 ms of a constant force: the flow is still starting up, so
    the two lattices' K differ by more than round-off)."""
    opts = {"D": S * math.sqrt(2.0 / math.pi), "S": S, "nx": 1, "ny": 1, "dx": S / 24,
            "deposition": False, "inject": False, "t_end": 2e-3, "series_every": 2,
            "wall_condition": "surface", "density_diffusion": "antuono", "lattice_pair": True}
    return SPHConfig(**{**opts, **over})


def single(cfg: SPHConfig, offset: float, monkeypatch):
    """One run of ``cfg`` on the lattice at ``offset`` alone."""
    with monkeypatch.context() as m:
        m.setattr(geometry, "lattice_offset", lambda _cfg: offset)
        return run(SPHConfig.from_dict({**cfg.to_dict(), "lattice_pair": False}))


@pytest.fixture(scope="module")
def paired(tmp_path_factory):
    out = tmp_path_factory.mktemp("pair")
    return run(coarse(checkpoint_every=40), out), out


def test_the_series_is_the_two_lattices_mean(paired, monkeypatch):
    """Sample for sample, the paired series is the mean of the runs on the lattices at dx/8
    and 3dx/8 alone (to round-off: the members are independent solvers), the maxima columns
    the larger of the two, K_ratio the mean K over the mean K_init, and K_half_difference
    half their difference, which is not zero (so the test sees which lattice is which)."""
    res, _ = paired
    a, b = (single(coarse(), o, monkeypatch) for o in geometry.PAIR_OFFSETS)
    s = res.series
    assert s["t"].size == a.series["t"].size == b.series["t"].size > 10
    assert np.array_equal(s["t"], a.series["t"])
    np.testing.assert_allclose(s["K"], 0.5 * (a.series["K"] + b.series["K"]), rtol=1e-12)
    half = 0.5 * np.abs(a.series["K"] - b.series["K"])
    np.testing.assert_allclose(s["K_half_difference"], half, rtol=1e-12, atol=1e-30)
    assert half[-1] > 1e-4 * abs(s["K"][-1])
    np.testing.assert_array_equal(
        s["mach"], np.maximum(a.series["mach"], b.series["mach"]))
    k_init = 0.5 * (a.summary["K_init"] + b.summary["K_init"])
    np.testing.assert_allclose(s["K_ratio"], s["K"] / k_init, rtol=1e-12)
    pair = res.summary["lattice_pair"]
    assert pair["offsets"] == list(geometry.PAIR_OFFSETS)
    assert pair["K_final"] == pytest.approx([a.summary["K_final"], b.summary["K_final"]],
                                            rel=1e-12)
    assert res.summary["K_final"] == pytest.approx(np.mean(pair["K_final"]), rel=1e-12)
    assert [g["lattice_offset"] for g in pair["geometry"]] == list(geometry.PAIR_OFFSETS)
    assert [g["n_total"] for g in pair["geometry"]] == [
        a.summary["geometry"]["n_total"], b.summary["geometry"]["n_total"]]


def test_one_checkpoint_holds_both_lattices_and_a_restart_is_bit_for_bit(paired, tmp_path):
    res, out = paired
    checkpoints = sorted((out / "checkpoints").glob("ckpt_*.npz"))
    assert len(checkpoints) >= 2
    first, extra, _ = load_checkpoint(checkpoints[0])
    second, extra2, _ = load_checkpoint(checkpoints[0], PARTNER_PREFIX)
    assert first.step == second.step
    assert not np.array_equal(first.y[:10], second.y[:10])    # the other lattice
    assert set(extra) == set(extra2)
    again = run(coarse(checkpoint_every=40), tmp_path, restart_from=checkpoints[0])
    for name in ("K", "K_half_difference", "mach", "K_ratio"):
        assert np.array_equal(again.series[name], res.series[name]), name
    for name, arr in res.state.arrays().items():
        assert np.array_equal(arr, getattr(again.state, name)), name


def test_cancel_then_resume_finishes_the_same_pair(tmp_path):
    whole = run(coarse())
    calls: list[float] = []
    cut = run(coarse(chunk_steps=20), tmp_path,
              progress=lambda f, t, r: calls.append(f), should_cancel=lambda: len(calls) >= 2)
    assert cut.status == "cancelled"
    resumed = run(coarse(), tmp_path / "resumed",
                  restart_from=sorted((tmp_path / "checkpoints").glob("*.npz"))[-1])
    assert resumed.status == "finished"
    assert np.array_equal(resumed.series["K"], whole.series["K"])
    assert resumed.summary["lattice_pair"]["K_final"] == whole.summary["lattice_pair"]["K_final"]


def test_steady_mode_judges_the_mean_and_stops_both_lattices_together():
    res = run(coarse(drive="rate", U=1e-4, integrator="verlet", t_end=2e-2,
                     stop_when_steady=True, steady_tolerance=0.005))
    steady = res.summary["steady"]
    assert steady["reached"] and steady["t_stop"] < 2e-2
    assert res.series["t"][-1] == pytest.approx(steady["t_stop"])
    tail = res.series["K"][res.series["t"] >= 0.75 * steady["t_stop"]]
    assert (tail.max() - tail.min()) / tail.mean() <= 0.005


def test_a_single_lattice_checkpoint_is_not_continued_as_a_pair(tmp_path):
    run(coarse(lattice_pair=False, t_end=3e-4, checkpoint_every=20), tmp_path)
    ckpt = sorted((tmp_path / "checkpoints").glob("*.npz"))[0]
    with pytest.raises(ValueError, match="lattice_pair"):
        run(coarse(t_end=3e-4), tmp_path / "b", restart_from=ckpt)
    with pytest.raises(KeyError, match="no second lattice"):
        load_checkpoint(ckpt, PARTNER_PREFIX)


@pytest.mark.parametrize("over, named", [
    ({"deposition": True}, "deposition True"),
    ({"wall_condition": "paper"}, "wall_condition 'paper'"),
    ({"geometry": "channel"}, "geometry 'channel'"),
])
def test_lattice_pair_is_refused_where_it_does_not_apply(over, named):
    with pytest.raises(ValueError, match="lattice_pair needs") as err:
        SPHConfig.from_dict({**coarse().to_dict(), **over})
    assert named in str(err.value)


def test_the_cli_runs_a_pair_and_says_so(tmp_path, capsys):
    from worker.sph.cli import main

    cfg = coarse(lattice_pair=False)
    path = tmp_path / "cell.json"
    path.write_text(json.dumps(cfg.to_dict()))
    assert main(["run", str(path), "-o", str(tmp_path / "out"), "--no-progress",
                 "--lattice-pair"]) == 0
    text = capsys.readouterr().out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    a, b = summary["lattice_pair"]["K_final"]
    assert f"mean of {a:.5g} (offset dx/8) and {b:.5g} m2 (3dx/8)" in text, text
    with pytest.raises(ValueError, match="lattice_pair needs"):
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps({**cfg.to_dict(), "deposition": True}))
        main(["run", str(bad), "--no-progress", "--lattice-pair"])
