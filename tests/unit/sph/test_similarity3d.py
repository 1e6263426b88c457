"""3-D deposition runs by their dimensionless groups (worker/sph/similarity3d.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from worker.sph.run3d import table_from_file
from worker.sph.similarity3d import SimilaritySpec3D
from worker.sph.simulation3d import resolve_parameters_3d, run_3d

#: A short run on a coarse simple-cubic cell (10 spacings a side): about 900 steps, enough
#: for the first deposits after the spin-up.
TINY = {"spacings": 10, "Re": 1.0, "V_cr_over_U": 0.6, "t_end": 0.15, "spinup": 0.1}


def test_groups_give_the_documented_dimensional_values():
    """U from Re, Dc from Pe, the speeds from U, the times from L / U, the cell from d and the
    solid fraction, a random pack's radii from d and the size ratio, and c the larger of the
    Mach and the density limits (module docstring), each recomputed here from its formula."""
    spec = SimilaritySpec3D(Re=0.4, Pe=100.0, V_cr_over_U=0.8, V_release_over_V_cr=3.0,
                            capture_time=0.2, t_end=2.0, spinup=0.1, snapshot_times=[1.0])
    p = spec.parameters()
    nu, d = 1.0e-6, 1.6e-4
    U = 0.4 * nu / d
    L = 0.5 * d * (4 * math.pi / (3 * 0.125)) ** (1 / 3)
    T = L / U
    assert p["U"] == pytest.approx(U, rel=1e-12) and p["L"] == pytest.approx(L, rel=1e-12)
    assert p["Dc"] == pytest.approx(U * d / 100.0) and p["V_cr"] == pytest.approx(0.8 * U)
    assert p["V_release"] == pytest.approx(3.0 * 0.8 * U)
    assert p["capture_time"] == pytest.approx(0.2 * T) and p["t_end"] == pytest.approx(2.0 * T)
    assert p["spinup_time"] == pytest.approx(0.1 * T) and p["snapshot_times"] == [
        pytest.approx(T)]
    assert p["steady_min_time"] == pytest.approx(2.0 * T)    # steady mode's earliest stop
    K0 = L ** 3 / (6 * math.pi * 0.5 * d * 4.292)           # Zick and Homsy at c = 0.125
    assert spec.clean_permeability == pytest.approx(K0, rel=1e-9)
    assert p["g"] == pytest.approx(nu * U / K0)
    c_density = math.sqrt(nu * U / (0.1 * K0) * L / 0.03)
    c_mach = 3.0 * U / (1 - 0.125) / math.sqrt(0.1) / 0.1
    assert p["c"] == pytest.approx(max(c_density, c_mach), rel=1e-12)
    assert p["drive"] == "rate" and p["deposition"] and p["reentrainment"]

    pack = SimilaritySpec3D(geometry="random", n_beads=4, porosity=0.45, size_ratio=0.8)
    r_min, r_max = pack.radii
    assert r_min / r_max == pytest.approx(0.8) and r_min + r_max == pytest.approx(d)
    q = pack.parameters()
    assert (q["r_min"], q["r_max"], q["n_beads"]) == (r_min, r_max, 4)
    assert q["t_end"] == pytest.approx(pack.t_end * pack.pack.L / pack.U)


def test_same_groups_at_another_scale_give_the_same_dimensionless_run():
    """Doubling the bead diameter and tripling the viscosity changes every dimensional value
    and no group: K/K_init, the deposit count and the times in units of L / U must agree.
    Not bit for bit (every dimensional value differs in its last bits and the particle motion
    amplifies round-off): 1e-6 on K/K_init, where a physical change moves it by 1e-3 or
    more."""
    a = SimilaritySpec3D(**TINY)
    b = SimilaritySpec3D(**TINY, d=3.2e-4, mu=3.0e-3)
    ra = run_3d(resolve_parameters_3d(a.parameters()))
    rb = run_3d(resolve_parameters_3d(b.parameters()))
    assert b.time_scale != pytest.approx(a.time_scale)
    np.testing.assert_allclose(rb.series["t"] / b.time_scale, ra.series["t"] / a.time_scale,
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(rb.series["K_ratio"], ra.series["K_ratio"], rtol=1e-6)
    np.testing.assert_array_equal(rb.series["deposits"], ra.series["deposits"])
    assert ra.series["deposits"][-1] > 0          # the run reached the deposition it scales


def test_a_similarity3d_file_is_the_spec_s_run(tmp_path):
    """``python -m worker.sph run3d`` reads a ``[similarity3d]`` table as the groups' run;
    unknown groups and a file with both tables are errors naming what is wrong."""
    path = tmp_path / "groups.toml"
    path.write_text('[similarity3d]\ngeometry = "bcc"\nsolid_fraction = 0.3\nspacings = 12\n'
                    "Re = 0.5\nstop_when_steady = true\n")
    spec = SimilaritySpec3D(geometry="bcc", solid_fraction=0.3, spacings=12, Re=0.5,
                            extra={"stop_when_steady": True})
    assert table_from_file(path) == spec.parameters()
    assert SimilaritySpec3D.from_dict(spec.to_dict()) == spec     # the mapping round-trips
    path.write_text("[similarity3d]\nReynolds = 0.5\n")
    with pytest.raises(ValueError, match=r"\[similarity3d\]: unknown 3-D similarity keys"):
        table_from_file(path)
    path.write_text("[similarity3d]\nRe = 0.5\n[sph3d]\nspacings = 12\n")
    with pytest.raises(ValueError, match="not both"):
        table_from_file(path)


def test_bad_groups_name_the_group():
    with pytest.raises(ValueError, match="geometry"):
        SimilaritySpec3D(geometry="channel").validate()
    with pytest.raises(ValueError, match="solid_fraction"):
        SimilaritySpec3D(geometry="sc", solid_fraction=0.6).validate()
    with pytest.raises(ValueError, match="Re"):
        SimilaritySpec3D(Re=0).validate()
    with pytest.raises(ValueError, match="V_release_over_V_cr"):
        SimilaritySpec3D(V_release_over_V_cr=0.5).validate()
    with pytest.raises(ValueError, match="d: a bead diameter of 1e-200 m"):
        SimilaritySpec3D(d=1e-200).validate()


def test_the_shipped_example_is_the_default_groups_at_16_spacings():
    """examples/sph/sc_deposition_3d_groups.toml is the spec's defaults (the paper's Re and
    Pe, V_cr / U = 0.5) at 16 spacings in steady mode: what docs/sph3d.md measures."""
    from pathlib import Path

    example = (Path(__file__).resolve().parents[3] / "examples" / "sph"
               / "sc_deposition_3d_groups.toml")
    spec = SimilaritySpec3D(spacings=16, extra={"stop_when_steady": True,
                                                "steady_tolerance": 0.02, "sample_every": 100})
    assert table_from_file(example) == spec.parameters()


@pytest.mark.parametrize("groups", [{"spacings": 13}, {"geometry": "random", "n_beads": 4,
                                                      "porosity": 0.45, "spacings": 17}])
def test_report_step_is_the_solver_s(groups):
    """The report's step and its cost per time unit come from the spacing alone (no lattice
    laid): they equal the step of the geometry the solver builds from the same groups."""
    from worker.sph.solver3d import build_geometry, time_step_limits

    spec = SimilaritySpec3D(**groups)
    cfg = spec.config()
    geom = build_geometry(cfg)
    limits = time_step_limits(cfg, geom.dx, geom.h, cfg.c)
    report = spec.report()
    assert report["dt"] == min(limits.values())
    assert report["limiting_step"] == min(limits, key=limits.__getitem__)
