"""Published K/K0 curves shipped with the project, for overlaying on an experiment's plot."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, status
from pydantic import BaseModel, Field

from backend.api.deps import CurrentUser
from worker.models.literature import LiteratureRun, shipped_runs

router = APIRouter(prefix="/literature", tags=["literature"])


class LiteratureConditions(BaseModel):
    """The study's conditions as printed, in its own lab units."""

    rate_cm3_h: float
    velocity_cm_h: float | None
    permeability_md: float
    temperature_c: float
    porosity: float | None = Field(description="Fraction")
    core_length_cm: float | None
    core_area_cm2: float | None
    rock_type: str
    api_gravity: float | None
    asphaltene_wt_pct: float | None


class LiteratureRunOut(BaseModel):
    """One digitized published flood: K/K0 against pore volumes injected, with its source."""

    id: str = Field(description="Stable slug: author, year, rate, permeability, temperature")
    label: str
    source: str = Field(description="DOI of the study (doi.org/...)")
    first_author: str
    year: int
    conditions: LiteratureConditions
    n_points: int
    pvi: list[float]
    k_over_k0: list[float]


class LiteratureOut(BaseModel):
    """Every shipped run, with a note on how the values were obtained."""

    provenance: str
    runs: list[LiteratureRunOut]


PROVENANCE = ("Digitized from published figures by a third party (approximate, a few percent); "
              "never the authors' own tables. Table and provenance: worker/models/data/.")


def _out(run: LiteratureRun) -> LiteratureRunOut:
    return LiteratureRunOut(
        id=run.run_id, label=run.label, source=run.source, first_author=run.first_author,
        year=run.year, n_points=int(run.pvi.size), pvi=run.pvi.tolist(),
        k_over_k0=run.k_ratio.tolist(),
        conditions=LiteratureConditions(
            rate_cm3_h=run.rate_cm3_h, velocity_cm_h=run.velocity_cm_h,
            permeability_md=run.permeability_md, temperature_c=run.temperature_c,
            porosity=run.porosity, core_length_cm=run.core_length_cm,
            core_area_cm2=run.core_area_cm2, rock_type=run.rock_type,
            api_gravity=run.api_gravity, asphaltene_wt_pct=run.asphaltene_wt_pct))


@router.get("", response_model=LiteratureOut, operation_id="list_literature_runs")
def list_literature(_user: CurrentUser) -> LiteratureOut:
    """All digitized literature runs (20 runs, about 1,200 points in all) with sources and
    conditions."""
    return LiteratureOut(provenance=PROVENANCE, runs=[_out(r) for r in shipped_runs()])


@router.get("/{run_id}", response_model=LiteratureRunOut, operation_id="get_literature_run")
def get_literature(_user: CurrentUser, run_id: str) -> LiteratureRunOut:
    """One run by its id."""
    for run in shipped_runs():
        if run.run_id == run_id:
            return _out(run)
    raise HTTPException(status.HTTP_404_NOT_FOUND, f"no literature run {run_id!r}; "
                        "GET /api/v1/literature lists them")
