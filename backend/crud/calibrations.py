"""Calibrations of the pore-scale deposition rule to an experiment, and their predictions.

Submission (:func:`submit`) fits the target, validates and costs every sweep point, reuses
runs with identical parameters and queues the rest, all or nothing. :func:`advance` moves a
calibration on when its runs have finished (called by the worker after each run, by the
watchdog as a safety net, and at submission when every run is reused): it inverts the chart,
queues the confirming run, and at the end stores the result and the prediction beside the
measured curve. A calibration that cannot go on is ``failed`` with the cause in ``error``
and no result. The numerics are in :mod:`worker.models.calibration`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.crud import experiments as experiments_crud
from backend.crud import jobs as jobs_crud
from backend.crud import quotas, reports
from backend.crud import simulations as sims_crud
from backend.db import series_store
from backend.db.tables import (
    Calibration,
    CalibrationPrediction,
    Experiment,
    JobStatus,
    Simulation,
    utcnow,
)
from backend.ingest.darcy import SPIKE
from backend.settings import Settings
from backend.specs.simulations import SimilarityGroups, SPHParameters
from worker.models.calibration import (
    CalibrationError,
    fit_target,
    groups_at_rate,
    invert_1d,
    invert_2d,
    length_scale,
    predicted_curve,
    rmse,
)
from worker.models.points import usable_mask

ACTIVE = ("sweeping", "confirming", "running")
#: What one inversion gives (kept with each earlier confirming run).
INVERSION_KEYS = ("calibrated", "groups", "inversion", "tau_star_map", "length_scale_m")
FINAL = ("succeeded", "failed", "cancelled")
#: Points of the stored measured / predicted curves.
CURVE_POINTS = 400


class CalibrationInputError(ValueError):
    """A request that cannot be calibrated: answered 422 naming ``field``."""

    def __init__(self, field: str, message: str, expected: str = "") -> None:
        super().__init__(message)
        self.field, self.expected = field, expected

    def detail(self) -> dict[str, Any]:
        return {"message": str(self), "field": self.field, "expected": self.expected}


# --- the measured curve --------------------------------------------------------------------

def measured_curve(session: Session, experiment: Experiment,
                   include_spikes: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Usable (time s, K/K0) points: finite, K/K0 > 0, spikes left out unless asked."""
    series = series_store.load(session, experiment.id, ["time_s", "k_over_k0", "flags"])
    t, y = series["time_s"], series["k_over_k0"]
    keep = usable_mask(t, y)
    if not include_spikes and "flags" in series:
        keep &= (series["flags"] & SPIKE) == 0
    return t[keep], y[keep]


def darcy_velocity(experiment: Experiment) -> tuple[float, float]:
    """``(q, U = q / A)`` of an experiment; :class:`CalibrationInputError` if unknown."""
    cond = experiments_crud.conditions(experiment)
    q, area = cond.get("rate_m3_s"), cond.get("area_m2")
    missing = [n for n, v in (("rate", q), ("tube inner diameter", area)) if not v]
    if missing:
        raise CalibrationInputError(
            "experiment_id", f"experiment {experiment.id} has no {' and no '.join(missing)}: "
            "the Darcy velocity q/A maps the pore-scale time scale S/U to the tube's",
            "an experiment with its rate and tube diameter")
    return float(q), float(q) / float(area)


def transit_time(experiment: Experiment) -> float | None:
    value = experiment.summary_json.get("front_transit_time_s")
    return float(value) if value else None


def target_for(session: Session, experiment: Experiment, error_model: str,
               include_spikes: bool) -> dict[str, Any]:
    """The target fit of (21) (the T variant the data support), or a 422 naming the cause."""
    t, y = measured_curve(session, experiment, include_spikes)
    try:
        target = fit_target(t, y, transit_time(experiment), x_unit="s", error_model=error_model)
    except CalibrationError as exc:
        raise CalibrationInputError("experiment_id", f"experiment {experiment.id}: {exc}",
                                    "an experiment whose K/K0 curve (21) can be fitted to") \
            from None
    return target


# --- groups to runs ------------------------------------------------------------------------

def parameters_for(groups: dict[str, Any]) -> dict[str, Any]:
    """Canonical solver parameters for groups (``ValueError`` naming what is wrong)."""
    try:
        spec = SimilarityGroups.model_validate(groups)
        return SPHParameters.model_validate(spec.parameters()).normalised()
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ValueError(f"{where}: {first['msg']}") from None


def run_for(session: Session, settings: Settings, groups: dict[str, Any], *, owner_id: int | None,
            fresh: list[Simulation]) -> tuple[Simulation, bool]:
    """An existing run with these groups' parameters, or a new one (flushed, appended to
    ``fresh``, published by the caller). ``ValueError``/``ParameterLimitError`` if invalid."""
    parameters = parameters_for(groups)
    cost = sims_crud.estimate(session, settings, parameters)
    found = sims_crud.find_identical(session, sims_crud.canonical_sha256(parameters))
    if found is not None:
        return found, True
    for sim in fresh:   # two points of one request with identical parameters
        if sim.parameters_sha256 == sims_crud.canonical_sha256(parameters):
            return sim, True
    quotas.check_runs(session, settings, owner_id,
                                [sims_crud.cost_hours(cost, settings)])
    sim = sims_crud.new_simulation(session, settings, parameters, cost,
                                   owner_id=owner_id)  # type: ignore[arg-type]
    sim.groups = dict(groups)
    sim.name = "calibration run"
    fresh.append(sim)
    return sim, False


def sweep_values(vary: dict[str, dict[str, Any]]) -> dict[str, list[float]]:
    """The values of each varied group: ``values`` as given, else ``n`` evenly spaced from
    ``min`` to ``max``."""
    out = {}
    for name, spec in vary.items():
        if spec.get("values"):
            out[name] = sorted(float(v) for v in spec["values"])
        else:
            n, lo, hi = int(spec["n"]), float(spec["min"]), float(spec["max"])
            out[name] = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    return out


def submit(session: Session, settings: Settings, experiment: Experiment, request: dict[str, Any],
           *, owner_id: int | None) -> Calibration:
    """Fit the target, queue (or reuse) the sweep's runs, store the calibration; all or
    nothing. :class:`CalibrationInputError` names the cause of a request that cannot go."""
    darcy_velocity(experiment)
    target = target_for(session, experiment, request["error_model"], request["include_spikes"])
    values = sweep_values(request["vary"])
    names = list(values)
    if len(names) == 2 and not request.get("length_scale_m"):
        raise CalibrationInputError(
            "length_scale_m", "two varied groups need two targets: give length_scale_m (the "
            "pore-scale length S the cell stands for), so that tau U/S is the second",
            "a length in m, or vary one group")
    grid = sims_crud.sweep_points(values)
    if len(grid) > settings.sweep_max_points:
        raise CalibrationInputError("vary", f"the sweep has {len(grid)} points; this "
                                    f"installation accepts at most {settings.sweep_max_points}",
                                    f"at most {settings.sweep_max_points} points")
    base = dict(request["base_groups"])
    fresh: list[Simulation] = []
    points = []
    for k, point in enumerate(grid):
        groups = {**base, **point}
        try:
            sim, reused = run_for(session, settings, groups, owner_id=owner_id, fresh=fresh)
        except ValueError as exc:
            session.rollback()
            label = ", ".join(f"{n} = {v:g}" for n, v in point.items())
            raise CalibrationInputError(
                f"vary (point {k}: {label})", f"the solver cannot run this point: {exc}",
                "ranges within the solver's limits") from None
        points.append({"values": point, "simulation_id": sim.id, "reused": reused})
    calibration = Calibration(
        name=request.get("name") or "", experiment_id=experiment.id, owner_id=owner_id,
        status="sweeping", request=request, target=target, points=points)
    session.add(calibration)
    session.commit()
    jobs_crud.publish_or_remove(session, [s.job for s in fresh],
                                [calibration, *fresh, *[s.job for s in fresh]])
    advance(session, settings, calibration.id)
    session.refresh(calibration)
    return calibration


# --- advancing -----------------------------------------------------------------------------

def _cell_values(sim: Simulation) -> dict[str, Any] | None:
    """K_fin/K_init and tau U/S (with intervals) of a finished run's cell fit, or None."""
    fit = sim.cell_fit
    if not fit or not fit.get("success"):
        return None
    scale = (sim.summary or {}).get("time_scale_s")
    if not scale:
        return None
    p = reports.parameters_by_name(fit)

    def star(name: str) -> dict[str, float | None]:
        e = p[name]
        return {k: (e.get(k) / scale if e.get(k) is not None else None)
                for k in ("value", "ci95_low", "ci95_high")}
    k = p["k_fin_ratio"]
    return {"k_fin_ratio": {"value": k["value"], "ci95_low": k.get("ci95_low"),
                            "ci95_high": k.get("ci95_high")},
            "tau_star": star("tau"), "alpha": p.get("alpha", {}).get("value", 3.0),
            "time_scale_s": float(scale)}


def _fail(session: Session, row: Calibration | CalibrationPrediction, message: str) -> None:
    """Fail with the reason, no result; a calibration's own unfinished runs are cancelled
    (they would only keep the workers busy; runs it reused are left alone)."""
    if isinstance(row, Calibration):
        _cancel_own_runs(session, row)
    row.status = "failed"
    row.error = message[:5000]
    row.result = None
    if isinstance(row, Calibration):
        row.prediction = None
    row.finished_at = utcnow()
    session.commit()


def _run_problem(sim: Simulation | None, what: str) -> str | None:
    if sim is None:
        return f"{what} no longer exists"
    status = sim.job.status
    if status in (JobStatus.failed.value, JobStatus.cancelled.value):
        return f"{what} (simulation {sim.id}) {status}: {sim.job.error or sim.job.progress_message}"
    return None


def advance(session: Session, settings: Settings, calibration_id: int) -> None:
    """Move a calibration on as far as its runs allow (idempotent; row-locked)."""
    cal = session.scalars(select(Calibration).where(Calibration.id == calibration_id)
                          .with_for_update()).first()
    if cal is None or cal.status in FINAL:
        session.rollback()
        return
    try:
        if cal.status == "sweeping":
            _after_sweep(session, settings, cal)
        elif cal.status == "confirming":
            _after_confirmation(session, settings, cal)
    except CalibrationError as exc:
        _fail(session, cal, str(exc))
    except (ValueError, quotas.QuotaExceeded) as exc:
        _fail(session, cal, f"the confirming run could not be queued: {exc}")
    if session.in_transaction():
        session.commit()


def _chart_entry(values: dict[str, float], sim: Simulation) -> dict[str, Any]:
    """One point of the chart: the groups, the run, its K_fin/K_init (with the half-width of
    its interval) and tau U/S (None without a usable cell fit)."""
    cell = _cell_values(sim)
    k = None if cell is None else cell["k_fin_ratio"]
    return {**values, "simulation_id": sim.id,
            "k_fin_ratio": None if k is None else k["value"],
            "k_fin_half_width": None if k is None or k["ci95_high"] is None
            or k["ci95_low"] is None else 0.5 * (k["ci95_high"] - k["ci95_low"]),
            "tau_star": None if cell is None else cell["tau_star"]["value"]}


def _after_sweep(session: Session, settings: Settings, cal: Calibration) -> None:
    sims = {s.id: s for s in session.scalars(select(Simulation).where(
        Simulation.id.in_([p["simulation_id"] for p in cal.points]))).unique()}
    for p in cal.points:
        sim = sims.get(p["simulation_id"])
        label = ", ".join(f"{n} = {v:g}" for n, v in p["values"].items())
        problem = _run_problem(sim, f"the sweep's run at {label}")
        if problem:
            raise CalibrationError(problem)
    if any(not JobStatus(s.job.status).is_final for s in sims.values()):
        return
    chart = [_chart_entry(p["values"], sims[p["simulation_id"]]) for p in cal.points]
    _confirm(session, settings, cal, chart, [])


def _confirm(session: Session, settings: Settings, cal: Calibration, chart: list[dict[str, Any]],
             refinements: list[dict[str, Any]]) -> None:
    """Invert the chart and queue (or reuse) the confirming run at the calibrated groups."""
    names = list(cal.request["vary"])
    target = cal.target
    _, U = darcy_velocity(cal_experiment(session, cal))
    if len(names) == 1:
        name = names[0]
        usable = sorted((c for c in chart if c["k_fin_ratio"] is not None),
                        key=lambda c: c[name])
        inv = invert_1d([c[name] for c in usable], [c["k_fin_ratio"] for c in usable],
                        [c["tau_star"] for c in usable], target["k_fin_ratio"], name=name,
                        k_fin_half_widths=[c["k_fin_half_width"] or 0.0 for c in usable])
        calibrated = {name: {k: inv[k] for k in ("value", "ci95_low", "ci95_high")}}
        tau_star_map = inv["tau_star"]
        S_eff = length_scale(target["tau"], tau_star_map, U)
        inversion = {"method": "piecewise-linear inverse of K_fin/K_init (PCHIP for the "
                     "interpolation error)", **inv}
    else:
        S = float(cal.request["length_scale_m"])
        tau_lab = target["tau"]
        tau_target = {k: (v * U / S if v is not None else None) for k, v in tau_lab.items()}
        inv = invert_2d([{n: v for n, v in c.items() if v is not None} for c in chart],
                        (names[0], names[1]), target["k_fin_ratio"], tau_target)
        calibrated = inv["values"]
        tau_star_map = tau_target
        S_eff = {"value": S, "ci95_low": None, "ci95_high": None, "given": True}
        inversion = {"method": "bilinear surrogates of K_fin/K_init and tau U/S", **inv,
                     "tau_star_target": tau_target}
    groups = {**cal.request["base_groups"], **{n: calibrated[n]["value"] for n in calibrated}}
    fresh: list[Simulation] = []
    sim, reused = run_for(session, settings, groups, owner_id=cal.owner_id, fresh=fresh)
    cal.result = {"chart": chart, "calibrated": calibrated, "groups": groups,
                  "inversion": inversion, "tau_star_map": tau_star_map,
                  "length_scale_m": S_eff, "darcy_velocity_m_s": U,
                  "refinements": refinements, "confirm_reused": reused}
    cal.confirm_simulation_id = sim.id
    cal.status = "confirming"
    cal.updated_at = utcnow()
    session.commit()
    if fresh:
        jobs_crud.publish_or_remove(session, [sim.job], [sim, sim.job])
    if reused and JobStatus(sim.job.status).is_final:
        _after_confirmation(session, settings, cal)


def cal_experiment(session: Session, cal: Calibration) -> Experiment:
    exp = session.get(Experiment, cal.experiment_id)
    if exp is None:
        raise CalibrationError(f"experiment {cal.experiment_id} no longer exists")
    return exp


def _finished_cell(sim: Simulation | None, what: str) -> tuple[Simulation, dict[str, Any]] | None:
    """``(run, its cell values)`` once ``what`` has finished; None while it runs.

    :class:`CalibrationError` when the run is gone, failed or has no usable cell fit."""
    problem = _run_problem(sim, what)
    if problem:
        raise CalibrationError(problem)
    if not JobStatus(sim.job.status).is_final:
        return None
    cell = _cell_values(sim)
    if cell is None:
        raise CalibrationError(f"{what} (simulation {sim.id}) has no usable cell fit: "
                               f"{(sim.cell_fit or {}).get('message', 'none recorded')}")
    return sim, cell


def _after_confirmation(session: Session, settings: Settings, cal: Calibration) -> None:
    finished = _finished_cell(session.get(Simulation, cal.confirm_simulation_id)
                              if cal.confirm_simulation_id is not None else None,
                              "the confirming run")
    if finished is None:
        return
    sim, cell = finished
    result = dict(cal.result)
    k_target = cal.target["k_fin_ratio"]["value"]
    error = cell["k_fin_ratio"]["value"] - k_target
    names = list(cal.request["vary"])
    refinements = list(result.get("refinements") or [])
    if (len(names) == 1 and abs(error) > cal.request.get("tolerance", 0.02)
            and len(refinements) < cal.request.get("max_refinements", 1)):
        # The run departs from the interpolated chart: it joins the chart, and the inversion
        # is made again on the points that now bracket the target more closely.
        value = result["calibrated"][names[0]]["value"]
        refinements.append({"simulation_id": sim.id, names[0]: value,
                            "k_fin_ratio": cell["k_fin_ratio"]["value"], "k_fin_error": error,
                            **{k: result[k] for k in INVERSION_KEYS}})
        chart = list(result["chart"])
        if all(c[names[0]] != value for c in chart):
            chart.append(_chart_entry({names[0]: value}, sim))
        _confirm(session, settings, cal, chart, refinements)
        return
    # The confirming run closest to the target is the calibration's (the chart is rough at
    # the level of a few hundredths at coarse resolutions: a refinement may land further off).
    best = min(refinements, key=lambda r: abs(r["k_fin_error"]), default=None)
    if best is not None and abs(best["k_fin_error"]) < abs(error):
        sim = session.get(Simulation, best["simulation_id"])
        cell = _cell_values(sim) if sim is not None else None
        if cell is None:
            raise CalibrationError(f"the earlier confirming run (simulation "
                                   f"{best['simulation_id']}) is gone or has no cell fit")
        error = best["k_fin_error"]
        result.update({k: best[k] for k in INVERSION_KEYS})
        cal.confirm_simulation_id = sim.id
    exp = cal_experiment(session, cal)
    S_eff, U = result["length_scale_m"], result["darcy_velocity_m_s"]
    tau_s = cell["tau_star"]["value"] * S_eff["value"] / U
    T_s = float(cal.target["T"]["value"])
    t, y = measured_curve(session, exp, cal.request["include_spikes"])
    predicted = predicted_curve(t, cell["k_fin_ratio"]["value"], tau_s, T_s, cell["alpha"])
    keep = _evenly(t.size, CURVE_POINTS)
    result["confirmation"] = {
        "simulation_id": sim.id, "k_fin_ratio": cell["k_fin_ratio"], "tau_star": cell["tau_star"],
        "k_fin_error": error, "within_tolerance": abs(error) <= cal.request.get("tolerance", 0.02),
        "tau_s": tau_s, "time_scale_run_s": cell["time_scale_s"]}
    cal.result = result
    cal.prediction = {
        "model": "slim_tube", "k_fin_ratio": cell["k_fin_ratio"]["value"], "tau_s": tau_s,
        "T_s": T_s, "T_variant": cal.target["variant"], "alpha": cell["alpha"],
        "rmse": rmse(predicted, y),
        "time_s": t[keep].tolist(), "measured": y[keep].tolist(),
        "predicted": predicted[keep].tolist()}
    cal.status = "succeeded"
    cal.error = None
    cal.finished_at = cal.updated_at = utcnow()
    session.commit()


def _evenly(n: int, limit: int) -> np.ndarray:
    return np.arange(n) if n <= limit else np.unique(np.linspace(0, n - 1, limit).round()
                                                       .astype(int))


def progress(session: Session, cal: Calibration) -> tuple[float, str]:
    """Fraction done and a message, from the runs' own progress."""
    if cal.status == "succeeded":
        return 1.0, "done"
    if cal.status in ("failed", "cancelled"):
        return 0.0, cal.status
    ids = [p["simulation_id"] for p in cal.points]
    sims = list(session.scalars(select(Simulation).where(Simulation.id.in_(ids))).unique())
    done = sum(JobStatus(s.job.status).is_final for s in sims)
    sweep = sum((1.0 if JobStatus(s.job.status).is_final else s.job.progress) for s in sims)
    n = max(len(ids), 1)
    if cal.status == "sweeping":
        return 0.85 * sweep / n, f"sweep: {done} of {len(ids)} runs done"
    sim = session.get(Simulation, cal.confirm_simulation_id) if cal.confirm_simulation_id else None
    frac = sim.job.progress if sim is not None else 0.0
    return 0.85 + 0.15 * frac, f"confirming run: {frac:.0%}"


def cancel(session: Session, cal: Calibration) -> None:
    """Stop a calibration; its own queued or running runs are cancelled, reused ones kept."""
    if cal.status in FINAL:
        return
    _cancel_own_runs(session, cal)
    cal.status = "cancelled"
    cal.error = "cancelled by request"
    cal.result = cal.prediction = None
    cal.finished_at = utcnow()
    session.commit()


def _cancel_own_runs(session: Session, cal: Calibration) -> None:
    own = [p["simulation_id"] for p in cal.points if not p.get("reused")]
    if cal.confirm_simulation_id is not None and not (cal.result or {}).get("confirm_reused"):
        own.append(cal.confirm_simulation_id)
    for sim in session.scalars(select(Simulation).where(Simulation.id.in_(own))).unique():
        if not JobStatus(sim.job.status).is_final:
            jobs_crud.request_cancel(session, sim.job)


# --- predictions at another rate -----------------------------------------------------------

def submit_prediction(session: Session, settings: Settings, cal: Calibration, *,
                      rate_m3_s: float | None, experiment: Experiment | None,
                      owner_id: int | None) -> CalibrationPrediction:
    """Queue (or reuse) the run for the calibration's groups at another rate."""
    q1, _ = darcy_velocity(cal_experiment(session, cal))
    if experiment is not None:
        q2, _ = darcy_velocity(experiment)
        field = "experiment_id"
    else:
        q2, field = float(rate_m3_s), "rate_m3_s"
    ratio = q2 / q1
    groups = groups_at_rate(cal.result["groups"], ratio)
    fresh: list[Simulation] = []
    try:
        sim, _ = run_for(session, settings, groups, owner_id=owner_id, fresh=fresh)
    except ValueError as exc:
        session.rollback()
        raise CalibrationInputError(field, f"at {ratio:.3g} times the calibration's rate "
                                    f"V_cr/U is {groups['V_cr_over_U']:.3g}; the solver "
                                    f"cannot run it: {exc}", "a rate within the solver's "
                                    "limits") from None
    row = CalibrationPrediction(
        calibration_id=cal.id, experiment_id=experiment.id if experiment else None,
        owner_id=owner_id, rate_m3_s=q2, status="running", groups=groups, simulation_id=sim.id)
    session.add(row)
    session.commit()
    jobs_crud.publish_or_remove(session, [s.job for s in fresh],
                                [row, *fresh, *[s.job for s in fresh]])
    advance_prediction(session, row.id)
    session.refresh(row)
    return row


def advance_prediction(session: Session, prediction_id: int) -> None:
    row = session.scalars(select(CalibrationPrediction)
                          .where(CalibrationPrediction.id == prediction_id)
                          .with_for_update()).first()
    if row is None or row.status in FINAL:
        session.rollback()
        return
    try:
        _finish_prediction(session, row)
    except CalibrationError as exc:
        _fail(session, row, str(exc))
    if session.in_transaction():
        session.commit()


def _finish_prediction(session: Session, row: CalibrationPrediction) -> None:
    finished = _finished_cell(session.get(Simulation, row.simulation_id)
                              if row.simulation_id else None, "the prediction's run")
    if finished is None:
        return
    sim, cell = finished
    cal = session.get(Calibration, row.calibration_id)
    q1, _ = darcy_velocity(cal_experiment(session, cal))
    ratio = row.rate_m3_s / q1
    U1 = cal.result["darcy_velocity_m_s"]
    U2 = U1 * ratio
    S_eff = cal.result["length_scale_m"]["value"]
    tau_s = cell["tau_star"]["value"] * S_eff / U2
    T_s = float(cal.target["T"]["value"]) / ratio   # the front's PV lag kept, at the new rate
    out: dict[str, Any] = {
        "rate_ratio": ratio, "darcy_velocity_m_s": U2, "k_fin_ratio": cell["k_fin_ratio"],
        "tau_star": cell["tau_star"], "tau_s": tau_s, "T_s": T_s, "alpha": cell["alpha"],
        "groups_changed": {"V_cr_over_U": [cal.result["groups"]["V_cr_over_U"],
                                           row.groups["V_cr_over_U"]]},
    }
    exp = session.get(Experiment, row.experiment_id) if row.experiment_id else None
    if exp is not None:
        T_exp = transit_time(exp)
        if T_exp and cal.target["variant"] == "T fixed":
            T_s = out["T_s"] = T_exp
        t, y = measured_curve(session, exp)
        predicted = predicted_curve(t, cell["k_fin_ratio"]["value"], tau_s, T_s, cell["alpha"])
        keep = _evenly(t.size, CURVE_POINTS)
        out.update(rmse=rmse(predicted, y), time_s=t[keep].tolist(),
                   measured=y[keep].tolist(), predicted=predicted[keep].tolist())
    else:
        t_cal, _ = measured_curve(session, cal_experiment(session, cal))
        t = np.linspace(0.0, float(t_cal.max()) / ratio, CURVE_POINTS)
        out.update(rmse=None, time_s=t.tolist(), measured=None,
                   predicted=predicted_curve(t, cell["k_fin_ratio"]["value"], tau_s, T_s,
                                             cell["alpha"]).tolist())
    row.result = out
    row.status = "succeeded"
    row.finished_at = utcnow()
    session.commit()


def advance_for_simulation(session: Session, settings: Settings, simulation_id: int) -> None:
    """After a run ends: advance every active calibration and prediction that waits on it."""
    for cal in list(session.scalars(select(Calibration).where(
            Calibration.status.in_(ACTIVE)))):
        ids = {p["simulation_id"] for p in cal.points} | {cal.confirm_simulation_id}
        if simulation_id in ids:
            advance(session, settings, cal.id)
    for row in list(session.scalars(select(CalibrationPrediction).where(
            CalibrationPrediction.status.in_(ACTIVE),
            CalibrationPrediction.simulation_id == simulation_id))):
        advance_prediction(session, row.id)


def advance_all(session: Session, settings: Settings) -> None:
    """The watchdog's safety net: advance every active calibration and prediction."""
    for cal_id in list(session.scalars(select(Calibration.id).where(
            Calibration.status.in_(ACTIVE)))):
        advance(session, settings, cal_id)
    for row_id in list(session.scalars(select(CalibrationPrediction.id).where(
            CalibrationPrediction.status.in_(ACTIVE)))):
        advance_prediction(session, row_id)


def finite(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None
