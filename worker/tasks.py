"""Celery tasks: the one place where numerics meet the database.

Each task loads its inputs by job id, runs pure code from ``worker.models`` or ``worker.sph``,
and writes status, progress, results and provenance back to the job row; the claim,
heartbeat and finish around each body are in :mod:`worker.job_lifecycle`.
"""

from __future__ import annotations

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend import queue
from backend.crud import calibrations as calibrations_crud
from backend.crud import experiments as experiments_crud
from backend.db import series_store
from backend.db.session import session_factory
from backend.db.tables import Experiment, FitResult, JointFit, ModelComparison, Simulation
from backend.ingest.darcy import SPIKE
from backend.settings import get_settings
from backend.specs.fits import ComparisonRequest, FitRequest, JointFitRequest
from worker import watchdog  # noqa: F401 - connects the worker's start-up hooks
from worker.celery_app import celery_app
from worker.job_lifecycle import JobContext, retrying
from worker.models import compare_models, fit_joint, fit_model
from worker.models.points import usable_mask
from worker.simulation_job import simulation_body


@celery_app.task(name=queue.TASK_FIT, bind=True, max_retries=5)
def run_fit(self, job_id: int) -> None:  # noqa: ANN001
    """Fit a permeability model to one experiment's K/K0 curve and store the report."""
    retrying(self, job_id, _fit_body)


@celery_app.task(name=queue.TASK_COMPARISON, bind=True, max_retries=5)
def run_comparison(self, job_id: int) -> None:  # noqa: ANN001
    """Fit several models to one experiment and rank them by AIC."""
    retrying(self, job_id, _comparison_body)


@celery_app.task(name=queue.TASK_JOINT_FIT, bind=True, max_retries=5)
def run_joint_fit(self, job_id: int) -> None:  # noqa: ANN001
    """Fit one model to several experiments with shared parameters."""
    retrying(self, job_id, _joint_fit_body)


@celery_app.task(name=queue.TASK_SIMULATION, bind=True, max_retries=5)
def run_simulation(self, job_id: int) -> None:  # noqa: ANN001
    """Run (or resume from its last checkpoint) a pore-scale SPH simulation; then move on
    the calibrations and predictions that wait for it."""
    retrying(self, job_id, simulation_body)
    advance_waiting(job_id)


def advance_waiting(job_id: int) -> None:
    """Advance the calibrations and predictions that use the run of this job (the watchdog
    does the same every round, in case this one is lost)."""
    settings = get_settings()
    with session_factory(settings)() as session:
        sim_id = session.scalar(select(Simulation.id).where(Simulation.job_id == job_id))
        if sim_id is not None:
            calibrations_crud.advance_for_simulation(session, settings, sim_id)


class Curve:
    """One experiment's K/K0 curve as a fit sees it: usable points, conditions, T.

    Usable: finite x and K/K0 > 0 (so never a point with a missing value), and not a spike
    unless ``include_spikes``. With ``segment``: only that segment's points, K/K0 against its
    own K0, x counted from its first point (``x_offset``), its rate and K0 as conditions.
    """

    def __init__(self, session: Session, experiment_id: int, x_variable: str,
                 include_spikes: bool = False, segment: int | None = None) -> None:
        experiment = session.get(Experiment, experiment_id)
        if experiment is None:
            raise LookupError(f"experiment {experiment_id} no longer exists")
        series = series_store.load(session, experiment.id, ["time_s", "pvi", "k_over_k0", "flags",
                                                            "segment", "k_over_k0_segment"])
        x = series["time_s"] if x_variable == "time" else series["pvi"]
        y = series["k_over_k0"]
        keep = np.ones(x.shape, dtype=bool)
        if not include_spikes and "flags" in series:
            keep &= (series["flags"] & SPIKE) == 0
        self.conditions = experiments_crud.conditions(experiment)
        self.transit_time = (experiment.summary_json.get("front_transit_time_s")
                             if x_variable == "time" else 1.0)
        self.x_offset = 0.0
        if segment is not None:
            info = experiments_crud.segment_of(experiment, segment)
            if "segment" in series:
                y = series["k_over_k0_segment"]
                keep &= series["segment"] == segment
            self.x_offset = float(info["t_start_s"] if x_variable == "time" else info["pvi_start"])
            x = x - self.x_offset
            self.conditions = {**self.conditions, "rate_m3_s": info["rate_m3_s"],
                               "k0_m2": info["k0_m2"] or self.conditions["k0_m2"]}
            pore_volume = self.conditions.get("pore_volume_m3")
            if x_variable == "time" and pore_volume and info["rate_m3_s"]:
                self.transit_time = pore_volume / info["rate_m3_s"]
        usable = keep & usable_mask(x, y)
        self.experiment = experiment
        self.x, self.y = x[usable], y[usable]
        self.excluded_points = int((~usable).sum())

    def annotate(self, report: dict, segment: int | None) -> None:
        """Record the restriction in a report and put its curve back on the experiment's x."""
        report["segment"] = segment
        report["x_offset"] = self.x_offset
        curve = report.get("curve")
        if self.x_offset and isinstance(curve, dict) and isinstance(curve.get("x"), list):
            curve["x"] = [None if v is None else v + self.x_offset for v in curve["x"]]


def _fit_body(ctx: JobContext) -> None:
    job, session = ctx.job, ctx.session
    request = FitRequest.model_validate(job.parameters)
    ctx.progress(0.05, "loading series")
    curve = Curve(session, job.experiment_id, request.x, request.include_spikes, request.segment)
    ctx.progress(0.1, f"fitting {request.model} to {curve.x.size} points")
    result = fit_model(request.model, curve.x, curve.y, conditions=curve.conditions,
                       **request.fit_kwargs(curve.transit_time))
    report = result.to_dict()
    report["T_mode"] = request.T
    report["excluded_points"] = curve.excluded_points
    report["include_spikes"] = request.include_spikes
    curve.annotate(report, request.segment)
    ctx.progress(0.95, "storing result")
    session.add(FitResult(
        job_id=job.id, experiment_id=curve.experiment.id, owner_id=job.owner_id,
        model=request.model, x_variable=request.x, success=bool(report["success"]),
        rmse=report.get("rmse"), aic=report.get("aic"), bic=report.get("bic"), report=report,
    ))
    session.commit()


def _comparison_body(ctx: JobContext) -> None:
    job, session = ctx.job, ctx.session
    request = ComparisonRequest.model_validate(job.parameters)
    ctx.progress(0.05, "loading series")
    curve = Curve(session, job.experiment_id, request.x, request.include_spikes, request.segment)
    specs = request.fit_specs(curve.transit_time)
    ctx.progress(0.1, f"fitting {len(specs)} models to {curve.x.size} points")
    result = compare_models(specs, curve.x, curve.y, conditions=curve.conditions,
                            **request.common())
    report = result.to_dict()
    report["T_mode"] = request.T
    report["excluded_points"] = curve.excluded_points
    report["include_spikes"] = request.include_spikes
    curve.annotate(report, request.segment)
    ctx.progress(0.95, "storing result")
    session.add(ModelComparison(job_id=job.id, experiment_id=curve.experiment.id,
                                owner_id=job.owner_id, best_model=report.get("best"),
                                report=report))
    session.commit()


def _joint_fit_body(ctx: JobContext) -> None:
    job, session = ctx.job, ctx.session
    request = JointFitRequest.model_validate(job.parameters)
    ctx.progress(0.05, "loading series")
    curves = [Curve(session, eid, request.x, request.include_spikes, request.segment)
              for eid in request.experiment_ids]
    # T differs between experiments; with x = pvi it is 1 PV for all, else it is fitted.
    options = request.options(request.T, 1.0 if request.x == "pvi" else None)
    datasets = [{"x": c.x, "y": c.y, "conditions": c.conditions,
                 "label": f"experiment {c.experiment.id}"} for c in curves]
    ctx.progress(0.1, f"fitting {request.model} to {len(curves)} experiments")
    result = fit_joint(request.model, datasets, request.shared, **options, **request.common())
    report = result.to_dict()
    report["T_mode"] = request.T
    ctx.progress(0.95, "storing result")
    session.add(JointFit(job_id=job.id, owner_id=job.owner_id, model=request.model,
                         experiment_ids=list(request.experiment_ids),
                         success=bool(report["success"]), report=report))
    session.commit()
