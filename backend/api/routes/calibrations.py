"""Calibrations: the pore-scale deposition rule fitted to a lab curve, and predictions at
other injection rates (``backend/crud/calibrations.py``; docs/calibration.md)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import func, select

from backend.api.csv_export import csv_response, rows_to_csv
from backend.api.deps import CurrentUser, SessionDep, SettingsDep, StaffUser, may_manage
from backend.api.lookups import experiment_or_404
from backend.api.schemas.calibrations import (
    CalibrationAccepted,
    CalibrationOut,
    CalibrationPredictionOut,
    CalibrationRequest,
    PredictionRequest,
)
from backend.api.schemas.common import MAX_ID, Page, ResourceId
from backend.crud import calibrations as crud
from backend.crud.simulations import ParameterLimitError
from backend.db.tables import Calibration, CalibrationPrediction, Simulation

router = APIRouter(prefix="/calibrations", tags=["calibrations"])

SUMMARY_COLUMNS = ("quantity", "value", "ci95_low", "ci95_high", "unit")
CURVE_COLUMNS = ("time_s", "measured_k_over_k0", "predicted_k_over_k0")


def _points(session: SessionDep, cal: Calibration) -> list[dict[str, Any]]:
    sims = {s.id: s for s in session.scalars(select(Simulation).where(
        Simulation.id.in_([p["simulation_id"] for p in cal.points]))).unique()}
    out = []
    for p in cal.points:
        sim = sims.get(p["simulation_id"])
        cell = crud._cell_values(sim) if sim is not None else None
        out.append({**p, "status": sim.job.status if sim else "deleted",
                    "progress": sim.job.progress if sim else None,
                    "k_fin_ratio": cell["k_fin_ratio"]["value"] if cell else None,
                    "tau_star": cell["tau_star"]["value"] if cell else None})
    return out


def calibration_out(session: SessionDep, cal: Calibration) -> CalibrationOut:
    fraction, message = crud.progress(session, cal)
    base = f"/api/v1/calibrations/{cal.id}"
    return CalibrationOut(
        id=cal.id, name=cal.name, experiment_id=cal.experiment_id, owner_id=cal.owner_id,
        status=cal.status, error=cal.error, progress=fraction, progress_message=message,
        request=cal.request, target=cal.target, points=_points(session, cal),
        confirm_simulation_id=cal.confirm_simulation_id, result=cal.result,
        prediction=cal.prediction, created_at=cal.created_at, finished_at=cal.finished_at,
        links={"self": base, "csv": f"{base}?format=csv", "curve_csv":
               f"{base}?format=csv&table=curve", "predictions": f"{base}/predictions",
               "experiment": f"/api/v1/experiments/{cal.experiment_id}"})


def calibration_or_404(session: SessionDep, calibration_id: int) -> Calibration:
    cal = session.get(Calibration, calibration_id)
    if cal is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"calibration {calibration_id} not found")
    return cal


def _unprocessable(exc: crud.CalibrationInputError | ParameterLimitError) -> HTTPException:
    if isinstance(exc, ParameterLimitError):
        return HTTPException(422, exc.detail(("body",)))
    return HTTPException(422, exc.detail())


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=CalibrationAccepted,
             operation_id="create_calibration")
def create_calibration(session: SessionDep, settings: SettingsDep, user: StaffUser,
                       request: CalibrationRequest, response: Response) -> CalibrationAccepted:
    """Fit (21) to the experiment, queue (or reuse) one pore-scale run per sweep point; the
    workers invert the chart, run the confirming simulation and store the prediction. A
    request that cannot be calibrated (no fit-able curve, a point the solver cannot run) is
    a 422 naming the cause, and nothing is stored."""
    experiment = experiment_or_404(session, request.experiment_id)
    try:
        cal = crud.submit(session, settings, experiment, request.stored(), owner_id=user.id)
    except (crud.CalibrationInputError, ParameterLimitError) as exc:
        session.rollback()
        raise _unprocessable(exc) from None
    url = f"/api/v1/calibrations/{cal.id}"
    response.headers["Location"] = url
    return CalibrationAccepted(calibration=calibration_out(session, cal), calibration_url=url,
                               reused_runs=sum(bool(p["reused"]) for p in cal.points))


@router.get("", response_model=Page[CalibrationOut], operation_id="list_calibrations")
def list_calibrations(
    session: SessionDep, settings: SettingsDep, _user: CurrentUser,
    experiment_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
    status_: Annotated[str | None, Query(alias="status", max_length=16)] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0,
) -> Page[CalibrationOut]:
    query = select(Calibration)
    if experiment_id is not None:
        query = query.where(Calibration.experiment_id == experiment_id)
    if status_:
        query = query.where(Calibration.status == status_)
    limit = min(limit, settings.page_size_max)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.scalars(query.order_by(Calibration.id.desc()).limit(limit).offset(offset))
    return Page(items=[calibration_out(session, c) for c in rows], total=total, limit=limit,
                offset=offset)


def _entry_row(name: str, e: dict[str, Any] | None, unit: str) -> list[Any]:
    e = e or {}
    return [name, e.get("value"), e.get("ci95_low"), e.get("ci95_high"), unit]


def summary_rows(cal: Calibration) -> list[list[Any]]:
    t = cal.target
    rows = [_entry_row("target K_fin/K_init (21)", t["k_fin_ratio"], "1"),
            _entry_row("target tau (21)", t["tau"], "s"),
            _entry_row(f"target T (21, {t['variant']})", t["T"], "s"),
            ["target RMSE", t["rmse"], None, None, "1"]]
    result = cal.result or {}
    if cal.status != "succeeded":
        return [*rows, ["status", cal.status, None, None, cal.error or ""]]
    for name, e in result["calibrated"].items():
        rows.append(_entry_row(f"calibrated {name}", e, "1"))
    rows.append(_entry_row("tau U/S at the calibrated point (chart)", result["tau_star_map"], "1"))
    rows.append(_entry_row("length scale S the cell stands for", result["length_scale_m"], "m"))
    conf = result["confirmation"]
    rows.append(_entry_row("confirming run K_fin/K_init", conf["k_fin_ratio"], "1"))
    rows.append(_entry_row("confirming run tau U/S", conf["tau_star"], "1"))
    rows.append(["confirming run K_fin/K_init - target", conf["k_fin_error"], None, None, "1"])
    rows.append(["predicted tau", conf["tau_s"], None, None, "s"])
    rows.append(["prediction RMSE of K/K0", cal.prediction["rmse"], None, None, "1"])
    return rows


@router.get("/{calibration_id}", response_model=CalibrationOut, operation_id="get_calibration",
            responses={200: {"content": {"text/csv": {}},
                             "description": "JSON, or as CSV: the summary (quantities with "
                             "intervals), the sweep points, or the measured and predicted "
                             "curve"}})
def get_calibration(
    session: SessionDep, _user: CurrentUser, calibration_id: ResourceId,
    format: Annotated[Literal["json", "csv"], Query()] = "json",
    table: Annotated[Literal["summary", "points", "curve"], Query()] = "summary",
) -> CalibrationOut | Response:
    cal = calibration_or_404(session, calibration_id)
    if format == "json":
        return calibration_out(session, cal)
    if table == "summary":
        text = rows_to_csv(SUMMARY_COLUMNS, summary_rows(cal))
    elif table == "points":
        names = list(cal.request["vary"])
        columns = (*names, "simulation_id", "reused", "status", "k_fin_ratio", "tau_star")
        text = rows_to_csv(columns, ([*(p["values"][n] for n in names), p["simulation_id"],
                                      p["reused"], p["status"], p["k_fin_ratio"], p["tau_star"]]
                                     for p in _points(session, cal)))
    else:
        if cal.prediction is None:
            raise HTTPException(status.HTTP_409_CONFLICT, f"calibration {cal.id} has no "
                                f"prediction (status {cal.status})")
        p = cal.prediction
        text = rows_to_csv(CURVE_COLUMNS, zip(p["time_s"], p["measured"], p["predicted"]))
    return csv_response(text, f"calibration-{cal.id}-{table}.csv")


@router.post("/{calibration_id}/cancel", response_model=CalibrationOut,
             operation_id="cancel_calibration",
             responses={403: {"description": "Not yours to cancel"},
                        409: {"description": "Already finished"}})
def cancel_calibration(session: SessionDep, user: StaffUser,
                       calibration_id: ResourceId) -> CalibrationOut:
    """Stop: the calibration's own runs are cancelled, runs it reused are left alone."""
    cal = calibration_or_404(session, calibration_id)
    if not may_manage(user, cal.owner_id):
        raise HTTPException(status.HTTP_403_FORBIDDEN, "only its owner or an admin may cancel "
                            "this calibration")
    if cal.status in crud.FINAL:
        raise HTTPException(status.HTTP_409_CONFLICT, f"calibration {cal.id} is already "
                            f"{cal.status}")
    crud.cancel(session, cal)
    return calibration_out(session, cal)


@router.post("/{calibration_id}/predictions", status_code=status.HTTP_202_ACCEPTED,
             response_model=CalibrationPredictionOut, operation_id="create_calibration_prediction",
             responses={409: {"description": "The calibration has not succeeded"}})
def create_prediction(session: SessionDep, settings: SettingsDep, user: StaffUser,
                      calibration_id: ResourceId, request: PredictionRequest,
                      response: Response) -> CalibrationPredictionOut:
    """The calibration's groups at another rate of the same fluid and medium (V_cr/U divided
    by the rate ratio), one pore-scale run, and (21) with its tau mapped through the
    calibrated length scale; beside the experiment's measured curve when one is named."""
    cal = calibration_or_404(session, calibration_id)
    if cal.status != "succeeded":
        raise HTTPException(status.HTTP_409_CONFLICT, f"calibration {cal.id} is {cal.status}; "
                            "predictions start from a calibration that succeeded")
    experiment = None
    if request.experiment_id is not None:
        experiment = experiment_or_404(session, request.experiment_id)
    try:
        row = crud.submit_prediction(session, settings, cal, rate_m3_s=request.rate_m3_s,
                                     experiment=experiment, owner_id=user.id)
    except (crud.CalibrationInputError, ParameterLimitError) as exc:
        session.rollback()
        raise _unprocessable(exc) from None
    response.headers["Location"] = f"/api/v1/calibrations/{cal.id}/predictions/{row.id}"
    return CalibrationPredictionOut.model_validate(row)


@router.get("/{calibration_id}/predictions", response_model=list[CalibrationPredictionOut],
            operation_id="list_calibration_predictions")
def list_predictions(session: SessionDep, _user: CurrentUser,
                     calibration_id: ResourceId) -> list[CalibrationPredictionOut]:
    cal = calibration_or_404(session, calibration_id)
    rows = session.scalars(select(CalibrationPrediction)
                           .where(CalibrationPrediction.calibration_id == cal.id)
                           .order_by(CalibrationPrediction.id))
    return [CalibrationPredictionOut.model_validate(r) for r in rows]


@router.get("/{calibration_id}/predictions/{prediction_id}",
            response_model=CalibrationPredictionOut, operation_id="get_calibration_prediction")
def get_prediction(session: SessionDep, _user: CurrentUser, calibration_id: ResourceId,
                   prediction_id: ResourceId) -> CalibrationPredictionOut:
    row = session.get(CalibrationPrediction, prediction_id)
    if row is None or row.calibration_id != calibration_id:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"prediction {prediction_id} of "
                            f"calibration {calibration_id} not found")
    return CalibrationPredictionOut.model_validate(row)
