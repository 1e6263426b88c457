"""Sweeps: one pore-scale run per point of a one- or two-parameter grid, and their summary."""

from __future__ import annotations

import typing
from collections import Counter
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import func, select

from backend.api.deps import CurrentUser, SessionDep, SettingsDep, StaffUser
from backend.api.routes.simulations import cell_fit_problem, costed, validated_parameters
from backend.api.schemas.common import MAX_ID, Page, ResourceId
from backend.api.schemas.simulations import SERVICE_FIELDS, SweepOut, SweepPoint, SweepRequest
from backend.crud import simulations as crud
from backend.db.models import Simulation, Sweep
from worker.sph.config import SPHConfig

router = APIRouter(prefix="/sweeps", tags=["sweeps"])

#: Parameters a sweep may vary: the numeric ones (int parameters take integer values).
NUMERIC_PARAMETERS = {name: hint for name, hint in typing.get_type_hints(SPHConfig).items()
                      if hint in (int, float, float | None) and name not in SERVICE_FIELDS}


def _cell_value(sim: Simulation, name: str) -> float | None:
    if cell_fit_problem(sim) is not None:
        return None
    return next((p["value"] for p in sim.cell_fit["parameters"] if p["name"] == name), None)


def sweep_out(session: SessionDep, sweep: Sweep) -> SweepOut:
    sims = list(session.scalars(select(Simulation).where(Simulation.sweep_id == sweep.id)
                                .order_by(Simulation.id)).unique().all())
    points = [SweepPoint(values=s.sweep_point or {}, simulation_id=s.id, status=s.job.status,
                         progress=s.job.progress, k_fin_over_k_init=_cell_value(s, "k_fin_ratio"),
                         tau_s=_cell_value(s, "tau")) for s in sims]
    return SweepOut(id=sweep.id, name=sweep.name, varied=sweep.varied, n_points=sweep.n_points,
                    created_at=sweep.created_at, owner_id=sweep.owner_id,
                    status_counts=dict(Counter(p.status for p in points)), points=points)


def get_or_404(session: SessionDep, sweep_id: ResourceId) -> Sweep:
    sweep = session.get(Sweep, sweep_id)
    if sweep is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"sweep {sweep_id} not found")
    return sweep


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=SweepOut,
             operation_id="create_sweep")
def create_sweep(session: SessionDep, settings: SettingsDep, user: StaffUser,
                 request: SweepRequest, response: Response) -> SweepOut:
    """Queue one run per combination of the varied values (all validated first: a bad point
    rejects the whole sweep, naming it, and nothing is stored)."""
    for name, values in request.vary.items():
        field = f"vary.{name}"
        if name not in NUMERIC_PARAMETERS:
            raise HTTPException(422, {"message": f"{name} cannot be varied", "field": field,
                                      "expected": f"one of {', '.join(sorted(NUMERIC_PARAMETERS))}"})
        if not values:
            raise HTTPException(422, {"message": f"{name} has no values", "field": field,
                                      "expected": "a non-empty list of numbers"})
        if NUMERIC_PARAMETERS[name] is int and any(v != int(v) for v in values):
            raise HTTPException(422, {"message": f"{name} takes whole numbers", "field": field,
                                      "expected": "integers"})
    grid = crud.sweep_points(request.vary)
    if len(grid) > settings.sweep_max_points:
        raise HTTPException(422, {"message": f"the sweep has {len(grid)} points; this installation "
                                  f"accepts at most {settings.sweep_max_points}", "field": "vary",
                                  "expected": f"at most {settings.sweep_max_points} points"})
    base = request.base.normalised()
    points = []
    for k, point in enumerate(grid):
        values = {n: int(v) if NUMERIC_PARAMETERS[n] is int else v for n, v in point.items()}
        merged = {**base, **values}
        if "t_end" in values and request.base.snapshot_times is None:
            merged["snapshot_times"] = None
        parameters = validated_parameters(merged, ("body", "vary", f"point {k}: {values}"))
        cost = costed(session, settings, parameters, ("body", "vary", f"point {k}"))
        points.append((values, parameters, cost))
    sweep = crud.submit_sweep(session, settings, request.name, base, points,
                              {n: list(v) for n, v in request.vary.items()}, owner_id=user.id)
    response.headers["Location"] = f"/api/v1/sweeps/{sweep.id}"
    return sweep_out(session, sweep)


@router.get("", response_model=Page[SweepOut], operation_id="list_sweeps")
def list_sweeps(session: SessionDep, settings: SettingsDep, _user: CurrentUser,
                limit: Annotated[int, Query(ge=1, le=1000)] = 50,
                offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0) -> Page[SweepOut]:
    limit = min(limit, settings.page_size_max)
    total = session.scalar(select(func.count()).select_from(Sweep)) or 0
    rows = session.scalars(select(Sweep).order_by(Sweep.id.desc()).limit(limit).offset(offset))
    return Page(items=[sweep_out(session, s) for s in rows], total=total, limit=limit,
                offset=offset)


@router.get("/{sweep_id}", response_model=SweepOut, operation_id="get_sweep")
def get_sweep(session: SessionDep, _user: CurrentUser, sweep_id: ResourceId) -> SweepOut:
    """Per point: the varied values, the run's status and its K_fin/K_init and tau."""
    return sweep_out(session, get_or_404(session, sweep_id))
