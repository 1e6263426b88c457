"""3-D runs from a file and the command line (worker/sph/run3d.py, `python -m worker.sph run3d`)."""

import csv
import json
import math
from pathlib import Path

import pytest

from worker.sph.cli import main
from worker.sph.run3d import config3d_from_file, estimated_permeability, size_run
from worker.sph.solver3d import Config3D, build_geometry, matched_sound_speed
from worker.sph.sphere_array_drag import ZICK_HOMSY_SC

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "sph" / "sc_array_3d.toml"


def test_the_example_runs_from_the_command_line_to_zick_and_homsy(tmp_path, capsys):
    """The shipped example (simple cubic, c = 0.125, 16 spacings) through the CLI: steady,
    its summary and series agree, and the drag is Zick and Homsy's 4.292 within 6 % (measured
    -4.5 %, the resolution's error: docs/sph3d.md)."""
    assert main(["run3d", str(EXAMPLE), "-o", str(tmp_path / "sc")]) == 0
    assert "steady" in capsys.readouterr().out
    s = json.loads((tmp_path / "sc" / "summary.json").read_text())
    with open(tmp_path / "sc" / "series.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert s["steady"]["reached"] and len(rows) > 10
    assert float(rows[-1]["K"]) == pytest.approx(s["K_final"], rel=1e-9)
    assert abs(s["zick_homsy_drag"] / ZICK_HOMSY_SC[0.125] - 1) < 0.06
    assert s["max_density_error"] < 0.01
    # the body force the file left out was sized by the documented rule
    cfg, given = config3d_from_file(EXAMPLE)
    geom = build_geometry(cfg)
    c = matched_sound_speed(cfg, geom)
    g = min(0.005 * c * cfg.nu / estimated_permeability(cfg, geom), 0.003 * c * c / geom.Lx)
    assert s["config"]["g"] == pytest.approx(g, rel=1e-12)


def test_estimates_and_sizing():
    """The drive is sized from a permeability estimate: the cubic arrays' drag table (at a
    tabulated fraction, the table itself: Zick and Homsy's 4.292 for simple cubic, the Stokes
    reference's 23.1093 for BCC at c = 0.4, two spheres a cube); given values are kept."""
    cfg, given = config3d_from_file(EXAMPLE)
    geom = build_geometry(cfg)
    a = float(geom.pack.radii[0])
    assert estimated_permeability(cfg, geom) == pytest.approx(
        cfg.L ** 3 / (6 * math.pi * a * 4.292), rel=1e-9)
    bcc = Config3D(geometry="bcc", solid_fraction=0.4, L=1e-4, spacings=8)
    bcc_geom = build_geometry(bcc)
    a = float(bcc_geom.pack.radii[0])
    assert estimated_permeability(bcc, bcc_geom) == pytest.approx(
        bcc.L ** 3 / (6 * math.pi * a * 2 * 23.1093), rel=1e-9)
    cfg.g = 0.5
    size_run(cfg, given | {"g"}, geom)
    assert cfg.g == 0.5 and cfg.t_end == pytest.approx(30 * geom.Lx / matched_sound_speed(cfg, geom))


def test_bad_files_name_what_is_wrong(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[sph3d]\ngeometry = \"sc\"\nspacing = 16\n")
    with pytest.raises(ValueError, match=r"unknown \[sph3d\] keys \['spacing'\]"):
        config3d_from_file(bad)
    bad.write_text("[sph]\ngeometry = \"array\"\n")
    with pytest.raises(ValueError, match=r"\[sph3d\] table"):
        config3d_from_file(bad)
    bad.write_text("[sph3d]\ngeometry = \"hexagonal\"\n")
    cfg, _ = config3d_from_file(bad)
    with pytest.raises(ValueError, match="geometry must be one of"):
        cfg.validate()
