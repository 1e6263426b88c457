"""Sweeps: one pore-scale run per point of a one- or two-parameter grid, and their summary."""

from __future__ import annotations

import typing
from collections import Counter
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import func, select

from backend.api.deps import CurrentUser, SessionDep, SettingsDep, StaffUser
from backend.api.routes.simulations import (
    cell_fit_problem,
    costed,
    time_scale_s,
    validated_parameters,
)
from backend.api.schemas.common import MAX_ID, Page, ResourceId
from backend.api.schemas.simulations import SweepOut, SweepPoint, SweepRequest
from backend.crud import reports
from backend.crud import simulations as crud
from backend.db.tables import Simulation, Sweep
from backend.specs.simulations import SERVICE_FIELDS, SimilarityGroups
from worker.sph.config import SPHConfig

router = APIRouter(prefix="/sweeps", tags=["sweeps"])

#: Parameters a sweep may vary: the numeric ones (int parameters take integer values).
NUMERIC_PARAMETERS = {name: hint for name, hint in typing.get_type_hints(SPHConfig).items()
                      if hint in (int, float, float | None) and name not in SERVICE_FIELDS}
#: Groups a sweep over ``base_groups`` may vary.
NUMERIC_GROUPS = {name: info.annotation for name, info in SimilarityGroups.model_fields.items()
                  if info.annotation in (int, float)}
#: Groups a point reports (from the run's measured or target groups).
REPORTED_GROUPS = ("Re", "Pe", "V_cr_over_U", "C_cr_ratio", "capture_over_h",
                   "deposit_viscosity_ratio", "D_over_S", "S_over_dx", "Ma")


def _cell_value(sim: Simulation, name: str) -> float | None:
    if cell_fit_problem(sim) is not None:
        return None
    return reports.parameter_value(sim.cell_fit, name)


def _point(sim: Simulation) -> SweepPoint:
    tau = _cell_value(sim, "tau")
    scale = time_scale_s(sim)
    groups = (sim.summary or {}).get("dimensionless_groups") or \
        sim.estimate.get("dimensionless_groups", {})
    return SweepPoint(values=sim.sweep_point or {}, simulation_id=sim.id,
                      status=sim.job.status, progress=sim.job.progress,
                      k_fin_over_k_init=_cell_value(sim, "k_fin_ratio"), tau_s=tau,
                      tau_dimensionless=tau / scale if tau is not None and scale else None,
                      groups={k: groups.get(k) for k in REPORTED_GROUPS if k in groups})


def sweep_out(session: SessionDep, sweep: Sweep) -> SweepOut:
    sims = list(session.scalars(select(Simulation).where(Simulation.sweep_id == sweep.id)
                                .order_by(Simulation.id)).unique().all())
    points = [_point(s) for s in sims]
    return SweepOut(id=sweep.id, name=sweep.name, by_groups=sweep.base_groups is not None,
                    varied=sweep.varied, n_points=sweep.n_points,
                    created_at=sweep.created_at, owner_id=sweep.owner_id,
                    status_counts=dict(Counter(p.status for p in points)), points=points)


def sweep_or_404(session: SessionDep, sweep_id: ResourceId) -> Sweep:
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
    by_groups = request.base_groups is not None
    allowed = NUMERIC_GROUPS if by_groups else NUMERIC_PARAMETERS
    if by_groups and "base" in request.model_fields_set:
        raise HTTPException(422, {"message": "give either base or base_groups, not both",
                                  "field": "base_groups", "expected": "one of them"})
    for name, values in request.vary.items():
        field = f"vary.{name}"
        if name not in allowed:
            kind = "group" if by_groups else "parameter"
            raise HTTPException(422, {"message": f"{name} cannot be varied", "field": field,
                                      "expected": f"a numeric {kind}: one of "
                                      f"{', '.join(sorted(allowed))}"})
        if not values:
            raise HTTPException(422, {"message": f"{name} has no values", "field": field,
                                      "expected": "a non-empty list of numbers"})
        if allowed[name] is int and any(v != int(v) for v in values):
            raise HTTPException(422, {"message": f"{name} takes whole numbers", "field": field,
                                      "expected": "integers"})
    grid = crud.sweep_points(request.vary)
    if len(grid) > settings.sweep_max_points:
        raise HTTPException(422, {"message": f"the sweep has {len(grid)} points; this installation "
                                  f"accepts at most {settings.sweep_max_points}", "field": "vary",
                                  "expected": f"at most {settings.sweep_max_points} points"})
    base_groups = request.base_groups.model_dump() if by_groups else None
    if by_groups:
        try:
            base = validated_parameters(request.base_groups.parameters(), ("body", "base_groups"))
        except ValueError as exc:
            raise HTTPException(422, {"message": str(exc), "field": "base_groups",
                                      "expected": "groups that give a valid run"}) from None
    else:
        base = request.base.normalised()
    points = []
    for k, point in enumerate(grid):
        values = {n: int(v) if allowed[n] is int else v for n, v in point.items()}
        loc = ("body", "vary", f"point {k}: {values}")
        if by_groups:
            try:
                groups = SimilarityGroups.model_validate({**base_groups, **values})
                merged = groups.parameters()
            except ValueError as exc:   # pydantic's ValidationError is a ValueError
                raise HTTPException(422, {"message": str(exc), "field": ".".join(loc[1:]),
                                          "expected": "groups within their ranges"}) from None
        else:
            merged = {**base, **values}
            if "t_end" in values and request.base.snapshot_times is None:
                merged["snapshot_times"] = None
        parameters = validated_parameters(merged, loc)
        cost = costed(session, settings, parameters, ("body", "vary", f"point {k}"))
        points.append((values, parameters, cost))
    sweep = crud.submit_sweep(session, settings, request.name, base, points,
                              {n: list(v) for n, v in request.vary.items()}, owner_id=user.id,
                              base_groups=base_groups)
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
    """Per point: the varied values, the run's status, its groups, K_fin/K_init and tau (in
    s and in S / U): over V_cr_over_U and C_cr_ratio, the design chart of the deposition."""
    return sweep_out(session, sweep_or_404(session, sweep_id))
