"""Pore-scale runs: submit (with a cost estimate), watch, cancel, re-run, read the results."""

from __future__ import annotations

import tomllib
from typing import Annotated, Any, Literal

import orjson
from fastapi import APIRouter, File, Form, HTTPException, Query, Request, Response, UploadFile, status
from fastapi import Path as PathParam
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from backend.api.content_disposition import attachment
from backend.api.csv_export import csv_response
from backend.api.deps import CurrentUser, SessionDep, SettingsDep, StaffUser, may_manage
from backend.api.lookups import experiment_or_404
from backend.api.schemas.common import MAX_ID, Page, ResourceId
from backend.api.schemas.simulations import (
    CellFitOut,
    EstimateOut,
    PredictionOut,
    RerunRequest,
    SimulationAccepted,
    SimulationOut,
    SimulationRequest,
    SnapshotInfo,
    SnapshotOut,
)
from backend.api.series_format import to_csv
from backend.crud import jobs as jobs_crud
from backend.crud import reports
from backend.crud import simulations as crud
from backend.crud.simulations import ParameterLimitError
from backend.db import series_store
from backend.db.snapshot_files import SnapshotFileMissing, read_snapshot, snapshot_path
from backend.db.tables import Experiment, JobStatus, Simulation, SimulationSnapshot
from backend.settings import Settings
from backend.specs.simulations import (
    SERVICE_FIELDS,
    SPH3DParameters,
    SPHParameters,
    parameter_table,
)
from backend.specs.text import Line, Text
from worker.models.points import fixed_subset
from worker.models.prediction import MIN_POINTS, PredictionError, predict_slim_tube
from worker.sph.config import SPHConfig, config_toml
from worker.sph.diagnostics import ordered_columns
from worker.sph.presets import presets
from worker.sph.run3d import config_toml_3d
from worker.sph.simulation3d import DIMENSION_KEY, is_3d

router = APIRouter(prefix="/simulations", tags=["simulations"])

PREDICTION_POINTS = 2_000


def simulation_out(sim: Simulation) -> SimulationOut:
    job = sim.job
    summary = sim.summary or {}
    groups = summary.get("dimensionless_groups") or sim.estimate.get("dimensionless_groups", {})
    warnings = summary.get("warnings", sim.estimate.get("warnings", []))
    eta = None
    if job.status == JobStatus.running.value and sim.particle_steps_per_s:
        eta = (sim.n_steps - sim.steps_done) * sim.n_particles / sim.particle_steps_per_s
    base = f"/api/v1/simulations/{sim.id}"
    return SimulationOut(
        id=sim.id, name=sim.name or "", notes=sim.notes or "", groups=sim.groups,
        dimension=3 if is_3d(sim.parameters) else 2,
        status=job.status, progress=job.progress,
        progress_message=job.progress_message, error=job.error, created_at=sim.created_at,
        started_at=job.started_at, finished_at=job.finished_at, heartbeat_at=job.heartbeat_at,
        steps_done=sim.steps_done, n_steps=sim.n_steps, n_particles=sim.n_particles,
        simulated_time_s=sim.simulated_time_s, t_end_s=sim.parameters["t_end"],
        particle_steps_per_s=sim.particle_steps_per_s, eta_s=eta, estimate=sim.estimate,
        dimensionless_groups=groups, warnings=warnings, parameters=sim.parameters,
        summary=sim.summary,
        cell_fit_status="pending" if sim.cell_fit is None else (
            "ok" if sim.cell_fit.get("success") else "failed"),
        cell_fit_message=cell_fit_problem(sim),
        provenance=job.provenance, parent_id=sim.parent_id, sweep_id=sim.sweep_id,
        sweep_point=sim.sweep_point, deliveries=job.deliveries,
        resumed_from_steps=list(sim.resumed_from_steps or []),
        checkpoint_step=sim.checkpoint_step, cancel_requested=job.cancel_requested,
        owner_id=sim.owner_id, job_id=job.id, job_url=f"/api/v1/jobs/{job.id}",
        links={"self": base, "series": f"{base}/series", "snapshots": f"{base}/snapshots",
               "cell_fit": f"{base}/cell-fit", "prediction": f"{base}/prediction",
               "config": f"{base}/config.toml"})


def simulation_or_404(session: SessionDep, simulation_id: ResourceId) -> Simulation:
    sim = session.get(Simulation, simulation_id)
    if sim is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"simulation {simulation_id} not found")
    return sim


def relocated(exc: ValidationError, loc: tuple[str | int, ...]) -> RequestValidationError:
    """A model's validation errors as the request's, reported under ``loc``."""
    errors = [{**e, "loc": (*loc, *e["loc"])} for e in exc.errors(include_url=False)]
    for e in errors:  # the ctx of a ValueError holds the exception object itself
        if "ctx" in e:
            e["ctx"] = {k: str(v) for k, v in e["ctx"].items()}
    return RequestValidationError(errors)


def validated_parameters(data: dict[str, Any], loc: tuple[str | int, ...]) -> dict[str, Any]:
    """Parameters from a merged dict, with pydantic's errors reported at ``loc``."""
    try:
        if is_3d(data):
            fields = {k: v for k, v in data.items() if k != DIMENSION_KEY}
            return SPH3DParameters.model_validate(fields).normalised()
        return SPHParameters.model_validate(data).normalised()
    except ValidationError as exc:
        raise relocated(exc, loc) from None


def costed(session: SessionDep, settings: Settings, parameters: dict[str, Any],
           loc: tuple[str, ...] = ("body", "parameters")) -> crud.Cost:
    try:
        return crud.estimate(session, settings, parameters)
    except ParameterLimitError as exc:
        raise HTTPException(422, exc.detail(loc)) from None


def accepted(sim: Simulation, existing: bool, response: Response,
             ignored_fields: list[str] | None = None) -> SimulationAccepted:
    url = f"/api/v1/simulations/{sim.id}"
    response.headers["Location"] = url
    if existing:
        response.status_code = status.HTTP_200_OK
    return SimulationAccepted(simulation=simulation_out(sim), simulation_url=url,
                              existing=existing, ignored_fields=ignored_fields or [])


@router.get("/parameters", operation_id="list_simulation_parameters")
def list_parameters(_user: CurrentUser, dimension: Annotated[int, Query(
        ge=2, le=3, description="2: the paper's 2-D model; 3: runs on sphere packs")] = 2,
) -> list[dict[str, Any]]:
    """Every solver parameter: default (2-D: the paper's Table 3), unit, range, description."""
    return parameter_table(dimension)


@router.get("/presets", operation_id="list_simulation_presets")
def list_presets(_user: CurrentUser) -> list[dict[str, Any]]:
    """Named configurations the new-run form starts from: the paper's Figure 7 run (by its
    dimensionless groups) first, Table 3 taken literally second, then the steady permeability
    of one cell."""
    out = []
    for preset in presets().values():
        parameters = preset.parameters()
        for k in SERVICE_FIELDS:
            parameters.pop(k, None)
        out.append({"name": preset.name, "title": preset.title,
                    "description": preset.description, "parameters": parameters,
                    "groups": preset.groups.to_dict() if preset.groups else None})
    return out


@router.post("/estimate", response_model=EstimateOut, operation_id="estimate_simulation")
def estimate_simulation(session: SessionDep, settings: SettingsDep, _user: CurrentUser,
                        request: SimulationRequest) -> EstimateOut:
    """Validate parameters and estimate the cost (particles, steps, minutes); stores nothing."""
    parameters = request.normalised()
    cost = costed(session, settings, parameters, request.parameters_loc)
    return EstimateOut(parameters=parameters, estimate=crud.estimate_report(cost, parameters),
                       ignored_fields=request.ignored_fields)


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=SimulationAccepted,
             operation_id="create_simulation",
             responses={200: {"model": SimulationAccepted,
                              "description": "An identical run exists and is returned"}})
def create_simulation(session: SessionDep, settings: SettingsDep, user: StaffUser,
                      request: SimulationRequest, response: Response) -> SimulationAccepted:
    """Queue a pore-scale run; identical parameters return the existing run unless
    ``new_run`` is set. Poll the simulation URL for progress."""
    parameters = request.normalised()
    costed(session, settings, parameters, request.parameters_loc)
    groups = request.stored_groups
    try:
        sim, existing = crud.submit(session, settings, parameters, owner_id=user.id,
                                    new_run=request.new_run, name=request.name,
                                    notes=request.notes, groups=groups)
    except ParameterLimitError as exc:
        raise HTTPException(422, exc.detail(request.parameters_loc)) from None
    return accepted(sim, existing, response, request.ignored_fields)


MAX_CONFIG_FILE_BYTES = 64 * 1024
RUN_FILE_TABLES = "[sph], [similarity], [sph3d] or [similarity3d] table"


@router.post("/from-file", status_code=status.HTTP_202_ACCEPTED,
             response_model=SimulationAccepted, operation_id="create_simulation_from_file",
             responses={200: {"model": SimulationAccepted,
                              "description": "An identical run exists and is returned"}})
def create_simulation_from_file(
    session: SessionDep, settings: SettingsDep, user: StaffUser, response: Response,
    file: Annotated[UploadFile, File(description="A run file of the CLI (TOML or JSON): "
                                     "[sph] solver fields, [similarity] groups, [sph3d] "
                                     "3-D fields or [similarity3d] 3-D groups")],
    name: Annotated[Line, Form(max_length=200)] = "",
    notes: Annotated[Text, Form(max_length=10_000)] = "",
    new_run: Annotated[bool, Form()] = False,
) -> SimulationAccepted:
    """Queue the run a CLI configuration file describes, as it is: its CLI-only keys
    (``checkpoint_every``, ``threads``, ``chunk_steps``) are ignored and listed in
    ``ignored_fields``; everything else is validated as ``POST /simulations`` does."""
    raw = file.file.read(MAX_CONFIG_FILE_BYTES + 1)
    if len(raw) > MAX_CONFIG_FILE_BYTES:
        raise HTTPException(413, f"file: a run file is at most {MAX_CONFIG_FILE_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
        is_json = (file.filename or "").lower().endswith(".json")
        data = orjson.loads(text) if is_json else tomllib.loads(text)
    except (UnicodeDecodeError, orjson.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise HTTPException(422, {"message": f"file: not a TOML/JSON run file: {exc}",
                                  "field": "file", "expected": RUN_FILE_TABLES}) from None
    if not isinstance(data, dict):
        raise HTTPException(422, {"message": "file: the run file must be a table",
                                  "field": "file", "expected": RUN_FILE_TABLES})
    if "sph3d" in data and "similarity3d" in data:
        raise HTTPException(422, {"message": "file: give either [sph3d] fields or "
                                  "[similarity3d] groups, not both", "field": "file",
                                  "expected": "one [sph3d] or [similarity3d] table"})
    if "sph3d" in data:
        body: dict[str, Any] = {"dimension": 3, "parameters_3d": data["sph3d"]}
    elif "similarity3d" in data:
        body = {"dimension": 3, "groups_3d": data["similarity3d"]}
    elif "similarity" in data:
        body = {"groups": data["similarity"]}
        if data.get("sph"):
            raise HTTPException(422, {"message": "file: [sph] overrides beside [similarity] are "
                                      "not accepted by the service", "field": "file.sph",
                                      "expected": "groups only, or an [sph] file"})
    else:
        body = {"parameters": data.get("sph", data)}
    try:
        request = SimulationRequest.model_validate({**body, "name": name, "notes": notes,
                                                    "new_run": new_run})
    except ValidationError as exc:
        raise relocated(exc, ("file",)) from None
    return create_simulation(session, settings, user, request, response)


@router.get("", response_model=Page[SimulationOut], operation_id="list_simulations")
def list_simulations(
    session: SessionDep, settings: SettingsDep, _user: CurrentUser,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0,
    status_: Annotated[JobStatus | None, Query(alias="status")] = None,
    sweep_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
) -> Page[SimulationOut]:
    limit = min(limit, settings.page_size_max)
    rows, total = crud.list_simulations(session, limit=limit, offset=offset,
                                        status=status_.value if status_ else None,
                                        sweep_id=sweep_id)
    return Page(items=[simulation_out(s) for s in rows], total=total, limit=limit,
                offset=offset)


@router.get("/{simulation_id:int}", response_model=SimulationOut, operation_id="get_simulation")
def get_simulation(session: SessionDep, _user: CurrentUser,
                   simulation_id: ResourceId) -> SimulationOut:
    """Status, progress, simulated time, speed, ETA, dimensionless groups, warnings."""
    return simulation_out(simulation_or_404(session, simulation_id))


@router.get("/{simulation_id:int}/config.toml", operation_id="get_simulation_config",
            responses={200: {"content": {"application/toml": {}},
                             "description": "The run's parameters as the CLI's file"}})
def get_config_file(session: SessionDep, _user: CurrentUser,
                    simulation_id: ResourceId) -> Response:
    """The run's parameters as the TOML file ``python -m worker.sph run`` takes, so a run
    started in the browser can be repeated on a workstation."""
    sim = simulation_or_404(session, simulation_id)
    if is_3d(sim.parameters):
        header = [f"simulation {sim.id}" + (f": {sim.name}" if sim.name else ""),
                  "run with: python -m worker.sph run3d this-file.toml -o out/"]
        return Response(config_toml_3d(sim.parameters, header), media_type="application/toml",
                        headers={"Content-Disposition": attachment(f"simulation-{sim.id}.toml")})
    header = [f"simulation {sim.id}" + (f": {sim.name}" if sim.name else ""),
              "run with: python -m worker.sph run this-file.toml -o out/"]
    if sim.groups:
        header.append("specified by the dimensionless groups: " + ", ".join(
            f"{k} = {v}" for k, v in sim.groups.items() if not isinstance(v, list)))
    text = config_toml(sim.parameters, header)
    return Response(text, media_type="application/toml", headers={
        "Content-Disposition": attachment(f"simulation-{sim.id}.toml")})


@router.post("/{simulation_id:int}/cancel", response_model=SimulationOut,
             operation_id="cancel_simulation",
             responses={403: {"description": "Another user's run"},
                        409: {"description": "The run has already finished"}})
def cancel_simulation(session: SessionDep, user: StaffUser,
                      simulation_id: ResourceId) -> SimulationOut:
    """Stop a run within a few seconds; what was computed is kept (status ``cancelled``)."""
    sim = simulation_or_404(session, simulation_id)
    if not may_manage(user, sim.owner_id):
        raise HTTPException(status.HTTP_403_FORBIDDEN, f"simulation {simulation_id} belongs "
                            "to another user; only an admin may cancel it")
    if JobStatus(sim.job.status).is_final:
        raise HTTPException(status.HTTP_409_CONFLICT, f"simulation {simulation_id} has "
                            f"already finished with status {sim.job.status}")
    jobs_crud.request_cancel(session, sim.job)
    return simulation_out(sim)


@router.post("/{simulation_id:int}/rerun", status_code=status.HTTP_202_ACCEPTED,
             response_model=SimulationAccepted, operation_id="rerun_simulation")
def rerun_simulation(session: SessionDep, settings: SettingsDep, user: StaffUser,
                     simulation_id: ResourceId, request: RerunRequest,
                     response: Response) -> SimulationAccepted:
    """A new run with the parent's parameters and the given changes, linked to its parent."""
    parent = simulation_or_404(session, simulation_id)
    merged = {**parent.parameters, **request.changes}
    if "t_end" in request.changes and "snapshot_times" not in request.changes:
        merged["snapshot_times"] = None  # re-spread the default snapshots over the new t_end
    parameters = validated_parameters(merged, ("body", "changes"))
    costed(session, settings, parameters, ("body", "changes"))
    sim, _ = crud.submit(session, settings, parameters, owner_id=user.id, new_run=True,
                         parent_id=parent.id)
    return accepted(sim, False, response)


@router.get("/{simulation_id:int}/series", operation_id="get_simulation_series",
            responses={200: {"content": {"application/json": {}, "text/csv": {}},
                             "description": "Columns t (s), K (m2), K_ratio, deposits, "
                             "mean_speed (m/s), max_density_error, mach, fluid_mass, g "
                             "(m/s2, applied), tracking_error, t_dimensionless (t U/S), "
                             "deposits_cell_k per grain cell"}})
def get_series(session: SessionDep, _user: CurrentUser, request: Request,
               simulation_id: ResourceId,
               format: Annotated[Literal["json", "csv"] | None,
                                 Query(description="Overrides Accept")] = None) -> Response:
    """The run's time series so far (written every few seconds while it runs)."""
    sim = simulation_or_404(session, simulation_id)
    stored = series_store.load_simulation_series(session, sim.id)
    series = {c: stored[c] for c in ordered_columns(stored)}
    if format == "csv" or (format is None and "text/csv" in request.headers.get("accept", "")):
        return csv_response(to_csv(series), f"simulation-{sim.id}-series.csv")
    body = {"simulation_id": sim.id, "status": sim.job.status, "columns": list(series),
            "n_samples": int(next(iter(series.values())).size) if series else 0,
            "data": series}
    return Response(orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


@router.get("/{simulation_id:int}/snapshots", response_model=list[SnapshotInfo],
            operation_id="list_simulation_snapshots")
def list_snapshots(session: SessionDep, _user: CurrentUser,
                   simulation_id: ResourceId) -> list[SnapshotInfo]:
    sim = simulation_or_404(session, simulation_id)
    return [SnapshotInfo(index=s.index, t=s.t, n_particles=s.n_particles, deposits=s.deposits,
                         url=f"/api/v1/simulations/{sim.id}/snapshots/{s.index}")
            for s in crud.snapshots(session, sim.id)]


@router.get("/{simulation_id:int}/snapshots/{index}", response_model=SnapshotOut,
            operation_id="get_simulation_snapshot")
def get_snapshot(
    session: SessionDep, settings: SettingsDep, _user: CurrentUser, simulation_id: ResourceId,
    index: Annotated[int, PathParam(ge=0, le=MAX_ID)],
    max_particles: Annotated[int, Query(
        ge=0, le=10_000_000, description="Downsample to at most this many, a fixed random "
        "subset (0: all)")] = 0,
    velocity: Annotated[bool, Query(description="Include vx, vy")] = False,
) -> Response:
    """Particles of one snapshot for plotting (positions, kind, C/C_in, speed), and the solid
    (grains or plate) to draw under them."""
    sim = simulation_or_404(session, simulation_id)
    snap = session.get(SimulationSnapshot, (sim.id, index))
    if snap is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND,
                            f"simulation {sim.id} has no snapshot {index}")
    try:
        body = read_snapshot(snapshot_path(settings, sim.results_path, snap.path), index,
                             sim.parameters, max_particles=max_particles, velocity=velocity)
    except SnapshotFileMissing:
        raise HTTPException(status.HTTP_410_GONE, f"snapshot file {snap.path} of simulation "
                            f"{sim.id} is missing from the results directory") from None
    return Response(orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


def cell_fit_problem(sim: Simulation) -> str | None:
    """Why the run has no usable cell fit (None when it has one)."""
    if sim.cell_fit is None:
        return (f"simulation {sim.id} has no cell fit yet (status {sim.job.status}); it is "
                "made when the run finishes")
    if not sim.cell_fit.get("success"):
        return (f"the cell fit of simulation {sim.id} failed: "
                f"{sim.cell_fit.get('message', 'no reason recorded')}")
    return None


def time_scale_s(sim: Simulation) -> float | None:
    """``S / U`` of the run (the unit of ``t U / S``): the target U of a constant-rate run,
    else the Darcy velocity measured at injection start (from the summary)."""
    if sim.summary and sim.summary.get("time_scale_s"):
        return float(sim.summary["time_scale_s"])
    try:
        cfg = SPHConfig.from_dict({k: v for k, v in sim.parameters.items()
                                   if k != "snapshot_times"})
    except (TypeError, ValueError):
        return None
    U = cfg.target_velocity
    return cfg.cell_length / U if U else None


def dimensionless_entry(entry: dict[str, float | None], scale: float | None
                        ) -> dict[str, float | None]:
    """An estimate with its interval in units of ``S / U``."""
    if not scale:
        return {k: None for k in entry}
    return {k: (v / scale if v is not None else None) for k, v in entry.items()}


def finished_cell_fit(sim: Simulation) -> dict[str, Any]:
    problem = cell_fit_problem(sim)
    if problem is not None:
        raise HTTPException(status.HTTP_409_CONFLICT, problem)
    return sim.cell_fit


@router.get("/{simulation_id:int}/cell-fit", response_model=CellFitOut,
            operation_id="get_simulation_cell_fit",
            responses={409: {"description": "The run has not finished, or the fit failed"}})
def get_cell_fit(session: SessionDep, _user: CurrentUser,
                 simulation_id: ResourceId) -> CellFitOut:
    """The single-cell model (15) fitted to K(t)/K_init: K_fin/K_init and tau, with intervals."""
    sim = simulation_or_404(session, simulation_id)
    report = finished_cell_fit(sim)
    scale = time_scale_s(sim)
    tau = reports.estimate(report, "tau")
    onset = reports.estimate(report, "t_onset")
    return CellFitOut(simulation_id=sim.id,
                      k_fin_over_k_init=reports.estimate(report, "k_fin_ratio"),
                      tau_s=tau, t_onset_s=onset, time_scale_s=scale,
                      tau_dimensionless=dimensionless_entry(tau, scale),
                      t_onset_dimensionless=dimensionless_entry(onset, scale),
                      report=report)


@router.get("/{simulation_id:int}/prediction", response_model=PredictionOut,
            operation_id="get_simulation_prediction",
            responses={409: {"description": "The run has no cell fit yet"}})
def get_prediction(
    session: SessionDep, _user: CurrentUser, simulation_id: ResourceId,
    experiment: Annotated[int, Query(ge=1, le=MAX_ID, description="Experiment id")],
    T: Annotated[Literal["fixed", "fit"], Query(
        description="fixed: T = time at one pore volume injected; fit: T fitted")] = "fixed",
) -> PredictionOut:
    """The slim-tube curve (21) from the run's cell fit and the experiment's T, beside the
    measured K/K0 (both on at most 2,000 points of the experiment's time axis)."""
    sim = simulation_or_404(session, simulation_id)
    cell = reports.cell_fit(finished_cell_fit(sim))
    exp: Experiment = experiment_or_404(session, experiment)
    series = series_store.load(session, exp.id, ["time_s", "k_over_k0"])
    try:
        prediction = predict_slim_tube(
            series["time_s"], series["k_over_k0"], cell, fit_T=T == "fit",
            T=exp.summary_json.get("front_transit_time_s") if T == "fixed" else None)
    except PredictionError as exc:
        raise HTTPException(422, _prediction_problem(exc, exp)) from None
    keep = fixed_subset(prediction.time.size, PREDICTION_POINTS, seed=0)
    time_s = prediction.time[keep].tolist()
    return PredictionOut(
        simulation_id=sim.id, experiment_id=exp.id, T_mode=T, T_s=prediction.T,
        T_ci95=list(prediction.T_ci95) if prediction.T_ci95 is not None else None,
        k_fin_over_k_init=cell.k_fin_ratio, tau_s=cell.tau, alpha=cell.alpha,
        rmse=prediction.rmse,
        measured={"time_s": time_s, "k_over_k0": prediction.measured[keep].tolist()},
        predicted={"time_s": time_s, "k_over_k0": prediction.predicted[keep].tolist()})


def _prediction_problem(exc: PredictionError, exp: Experiment) -> dict[str, str]:
    """The 422 detail of a prediction that cannot be made."""
    if exc.reason == "too_few_points":
        return {"message": f"experiment {exp.id} has fewer than {MIN_POINTS} usable K/K0 points",
                "field": "experiment"}
    if exc.reason == "no_T":
        return {"message": f"experiment {exp.id} has no time at one pore volume injected "
                "(pore volume or rate missing)", "field": "T", "expected": "fit"}
    return {"message": f"T could not be fitted: {exc}", "field": "T"}
