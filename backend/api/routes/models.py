"""The catalogue of fittable models: names, titles and parameters, for forms and scripts."""

from __future__ import annotations

import math

from fastapi import APIRouter
from pydantic import BaseModel, Field

from backend.api.deps import CurrentUser
from worker.models import MODELS

router = APIRouter(prefix="/models", tags=["fits"])


class ParameterOut(BaseModel):
    name: str
    description: str
    default: float
    lower: float | None = Field(description="Lower bound; null when unbounded")
    upper: float | None = Field(description="Upper bound; null when unbounded")
    unit: str = Field(description="Unit with time in seconds (time-like parameters take the x unit)")
    unit_time_like: bool
    fixed_by_default: bool
    integer: bool


class ModelOut(BaseModel):
    name: str
    title: str
    description: str
    parameters: list[ParameterOut]
    required_conditions: list[str] = Field(
        description="Experiment conditions the model needs (with x = time it may need more: "
        "required_conditions_time)")
    required_conditions_time: list[str]


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


@router.get("", response_model=list[ModelOut], operation_id="list_models")
def list_models(_user: CurrentUser) -> list[ModelOut]:
    """Every model a fit or comparison may name, with its parameters and their bounds."""
    return [
        ModelOut(
            name=model.name, title=model.title, description=model.description,
            parameters=[ParameterOut(
                name=p.name, description=p.description, default=p.default,
                lower=_finite(p.lower), upper=_finite(p.upper), unit=p.unit_for("s"),
                unit_time_like=p.unit_time_like, fixed_by_default=p.name in model.fixed_by_default,
                integer=p.integer) for p in model.parameters],
            required_conditions=list(model.required_conditions),
            required_conditions_time=list(model.required_conditions_time),
        )
        for model in MODELS.values()
    ]
