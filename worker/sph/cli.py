"""Command line: ``python -m worker.sph run CONFIG [-o OUT] [--restart CKPT] [--threads N]``.

``CONFIG`` is TOML or JSON with the fields of :class:`~worker.sph.config.SPHConfig`
(optionally under a ``[sph]`` table), or a run by its dimensionless groups under a
``[similarity]`` table (:class:`~worker.sph.similarity.SimilaritySpec`; e.g.
``examples/sph/paper_figure7.toml``). A run downloaded from the API
(``GET /api/v1/simulations/{id}/config.toml``) is such a file. Writes ``summary.json``,
``series.csv``/``.npz``, snapshots and checkpoints to ``OUT`` (default: ``CONFIG``'s name
without suffix, beside it) and draws a progress bar on stderr; ``--steady`` stops the run
once K has levelled off (:mod:`~worker.sph.steady`, ``t_end`` the ceiling);
``--lattice-pair`` steps two lattices and reports their mean K (``SPHConfig.lattice_pair``).
``python -m worker.sph fit OUT`` fits (15) to a run. ``python -m worker.sph run3d CONFIG
[-o OUT]`` runs a 3-D run on a sphere pack from a ``[sph3d]`` file or from a deposition
run's groups under ``[similarity3d]`` (:mod:`~worker.sph.run3d`; e.g.
``examples/sph/sc_array_3d.toml``, ``examples/sph/sc_deposition_3d_groups.toml``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from worker.sph.similarity import config_from_file


def _bar(fraction: float, t: float, rate: float) -> None:
    width = 30
    done = round(width * fraction)
    sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] {100 * fraction:5.1f}%  "
                     f"t = {t:.4g} s  {rate:.3g} particle-steps/s")
    sys.stderr.flush()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m worker.sph",
                                     description="Pore-scale SPH solver")
    sub = parser.add_subparsers(dest="command", required=True)
    p_run = sub.add_parser("run", help="run a simulation from a TOML/JSON config")
    p_run.add_argument("config", type=Path)
    p_run.add_argument("-o", "--out", type=Path, default=None)
    p_run.add_argument("--restart", type=Path, default=None, help="checkpoint to continue")
    p_run.add_argument("--threads", type=int, default=None)
    p_run.add_argument("--no-progress", action="store_true")
    p_run.add_argument("--fit", action="store_true", help="fit (15) to K/K_init at the end")
    p_run.add_argument("--steady", nargs="?", type=float, const=-1.0, default=None,
                       metavar="TOL", help="stop once K has levelled off (steady mode; TOL: "
                       "the spread over the trailing window, default the file's or 0.01); "
                       "t_end is the ceiling")
    p_run.add_argument("--lattice-pair", action="store_true",
                       help="step two lattices (offsets dx/8, 3dx/8) and report their mean K "
                       "(an array with the fitted walls and no deposition; twice the cost)")
    p_fit = sub.add_parser("fit", help="fit the single-cell model (15) to a run folder")
    p_fit.add_argument("out", type=Path)
    p_3d = sub.add_parser("run3d", help="3-D run on a sphere pack: steady permeability or "
                          "deposition ([sph3d] fields or [similarity3d] groups)")
    p_3d.add_argument("config", type=Path)
    p_3d.add_argument("-o", "--out", type=Path, default=None)
    p_3d.add_argument("--threads", type=int, default=None)
    args = parser.parse_args(argv)

    if args.command == "run3d":
        return _run3d(args)

    if args.command == "fit":
        from worker.sph.postprocess import fit_run
        print(json.dumps(fit_run(args.out), indent=2))
        return 0

    from worker.sph.simulation import run

    cfg = config_from_file(args.config)
    if args.threads is not None:
        cfg.threads = args.threads
    if args.steady is not None:
        cfg.stop_when_steady = True
        if args.steady > 0:
            cfg.steady_tolerance = args.steady
    if args.lattice_pair:
        cfg.lattice_pair = True
    if args.steady is not None or args.lattice_pair:
        cfg.validate()
    out = args.out if args.out is not None else args.config.with_suffix("")
    result = run(cfg, out, restart_from=args.restart,
                 progress=None if args.no_progress else _bar)
    if not args.no_progress:
        sys.stderr.write("\n")
    s = result.summary
    print(f"{result.status}: {s['steps']} steps, dt = {s['dt']:.4g} s, "
          f"{s['geometry']['n_total']} particles, K_final = {s['K_final']:.5g} m2, "
          f"deposits = {s['deposits']}; outputs in {out}")
    if s["steady"] is not None:
        st = s["steady"]
        print(f"steady at t = {st['t_stop']:.4g} s (K spread {st['K_spread']:.3g} over the last "
              f"{st['window']:g} of the run)" if st["reached"] else
              f"not levelled off by t_end (K spread {st['K_spread']:.3g}, drift "
              f"{st['K_drift']:.3g}; tolerance {st['tolerance']:g})")
    if "lattice_pair" in s:
        pair = s["lattice_pair"]
        print(f"lattice pair: K_final is the mean of {pair['K_final'][0]:.5g} (offset dx/8) "
              f"and {pair['K_final'][1]:.5g} m2 (3dx/8), which differ by "
              f"+-{100 * pair['K_relative_half_difference']:.3g} %")
    for w in s["warnings"]:
        print("warning:", w)
    if args.fit:
        from worker.sph.postprocess import fit_run
        fit = fit_run(out)
        (out / "fit_single_cell.json").write_text(json.dumps(fit, indent=2))
        vals = {p["name"]: p["value"] for p in fit["parameters"]}
        print(f"fit (15): K_fin/K_init = {vals.get('k_fin_ratio')}, tau = {vals.get('tau')} s")
    return 0


def _run3d(args: argparse.Namespace) -> int:
    from worker.sph.run3d import table_from_file
    from worker.sph.simulation3d import resolve_parameters_3d, run_3d

    parameters = resolve_parameters_3d(table_from_file(args.config))
    out = args.out if args.out is not None else args.config.with_suffix("")
    result = run_3d(parameters, out, threads=args.threads or 1)
    s = result.summary
    steady = s["steady"] is not None and s["steady"]["reached"]
    print(f"{'steady' if steady else 'not levelled off by t_end'}: {s['steps']} steps, "
          f"{s['geometry']['n_particles']} particles, K_final = {s['K_final']:.5g} m2"
          + (f", Zick-Homsy drag {s['zick_homsy_drag']:.4g} (the Stokes reference "
             f"{s['drag_reference']:.4g})" if "zick_homsy_drag" in s else "")
          + f", max density variation {100 * s['max_density_error']:.2f} %; outputs in {out}")
    for warning in s["warnings"]:
        print(f"warning: {warning}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
