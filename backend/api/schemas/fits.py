"""Fit requests and results.

A request names a model of ``worker.models`` and how to fit it; it is checked against the
model's declared parameters at submission, so bad options are a 422, not a failed job.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from worker.models import MODELS, Model, check_fit_options, get_model

XVariable = Literal["time", "pvi"]
Loss = Literal["linear", "soft_l1", "huber", "cauchy", "arctan"]


class FitRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    model: str = Field(description=f"One of: {', '.join(sorted(MODELS))}", examples=["slim_tube"])
    x: XVariable = Field(
        default="time",
        description="Independent variable: elapsed time (s) or pore volumes injected (PV)",
    )
    T: Literal["fixed", "free"] = Field(
        default="fixed",
        description="Front transit time T: fixed from the experiment (time at one pore volume "
        "injected, or 1 PV when x is pvi) or fitted. Ignored by models without T.",
    )
    fixed: dict[str, float] = Field(default_factory=dict, description="Parameters held at values")
    free: list[str] = Field(default_factory=list, description="Parameters freed (e.g. alpha)")
    initial: dict[str, float] = Field(default_factory=dict, description="Starting values")
    bounds: dict[str, tuple[float, float]] = Field(default_factory=dict)
    loss: Loss = Field(default="linear", description="Least-squares loss; robust ones for outliers")
    error_model: Literal["relative", "absolute"] = Field(
        default="relative",
        description="'relative' fits ln(K/K0) (noise proportional to K/K0, as pressure-drop noise "
        "gives, since K/K0 = dP0/dP); 'absolute' fits K/K0 itself (e.g. digitized curves)",
    )

    @model_validator(mode="after")
    def _check_against_model(self) -> FitRequest:
        try:
            model = get_model(self.model)
        except KeyError:
            raise ValueError(
                f"model: unknown model {self.model!r}; expected one of {sorted(MODELS)}"
            ) from None
        if self.T == "free" and "T" in self.fixed:
            raise ValueError("T: T is 'free' but also given in 'fixed'")
        # The fitter's own rules, with T at its default until the experiment supplies it.
        has_t = "T" in model.parameter_names
        options = self.fit_kwargs(model.parameter("T").default if has_t else None, model=model)
        options.pop("x_unit")
        options.pop("error_model")
        check_fit_options(model, **options)
        return self

    def fit_kwargs(self, transit_time: float | None, model: Model | None = None) -> dict[str, Any]:
        """Arguments for ``worker.models.fit_model``, with T resolved from the experiment."""
        model = model or get_model(self.model)
        fixed = dict(self.fixed)
        initial = dict(self.initial)
        if "T" in model.parameter_names and transit_time is not None:
            if self.T == "fixed":
                fixed.setdefault("T", transit_time)
            else:
                initial.setdefault("T", transit_time)
        return {
            "fixed": fixed,
            "free": list(self.free),
            "initial": initial,
            "bounds": {k: tuple(v) for k, v in self.bounds.items()},
            "loss": self.loss,
            "error_model": self.error_model,
            "x_unit": "s" if self.x == "time" else "PV",
        }


class FitOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    job_id: int
    experiment_id: int
    model: str
    x_variable: str
    success: bool
    rmse: float | None
    aic: float | None
    bic: float | None
    created_at: datetime
    report: dict[str, Any]
    owner_id: int | None
