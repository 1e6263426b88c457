"""Fit, comparison and joint-fit jobs as they are specified: which models, fitted how.

A specification names models of ``worker.models`` and how to fit them. It is checked at
submission by the fitter's own rules (``check_fit_options``), and against the experiment's
conditions by the router, so bad options are a 422, not a failed job; the worker reads the
stored job parameters back through the same classes.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from backend.specs.text import Line
from worker.models import MODELS, check_fit_options, get_model, with_t_variants

XVariable = Literal["time", "pvi"]
Loss = Literal["linear", "soft_l1", "huber", "cauchy", "arctan"]
TMode = Literal["fixed", "free"]
ComparisonTMode = Literal["fixed", "free", "both"]
ErrorModel = Literal["relative", "absolute"]


class ModelOptions(BaseModel):
    """One model and its parameter options."""

    model_config = ConfigDict(extra="forbid")

    model: str = Field(description=f"One of: {', '.join(sorted(MODELS))}", examples=["slim_tube"])
    fixed: dict[str, float] = Field(default_factory=dict, description="Parameters held at values")
    free: list[str] = Field(default_factory=list, description="Parameters freed (e.g. alpha)")
    initial: dict[str, float] = Field(default_factory=dict, description="Starting values")
    bounds: dict[str, tuple[float, float]] = Field(default_factory=dict)

    def options(self, T: TMode, transit_time: float | None) -> dict[str, Any]:
        """``fixed``/``free``/``initial``/``bounds`` for the fitter, with T from the experiment.

        ``transit_time`` is the experiment's front transit time in x units (s, or 1 PV).
        """
        model = get_model(self.model)
        fixed, initial = dict(self.fixed), dict(self.initial)
        if "T" in model.parameter_names and transit_time is not None:
            if T == "fixed":
                fixed.setdefault("T", transit_time)
            else:
                initial.setdefault("T", transit_time)
        return {"fixed": fixed, "free": list(self.free), "initial": initial,
                "bounds": {k: tuple(v) for k, v in self.bounds.items()}}

    def check(self, T: TMode, loss: str, where: str = "") -> None:
        """Raise ``ValueError`` naming the problem (prefixed by ``where`` in a list)."""
        try:
            model = get_model(self.model)
        except KeyError:
            raise ValueError(f"{where}model: unknown model {self.model!r}; "
                             f"expected one of {sorted(MODELS)}") from None
        if T == "free" and "T" in self.fixed:
            raise ValueError(f"{where}T: T is 'free' but also given in 'fixed'")
        # The fitter's own rules, with T at its default until the experiment supplies it.
        default_t = model.parameter("T").default if "T" in model.parameter_names else None
        try:
            check_fit_options(model, loss=loss, **self.options(T, default_t))
        except ValueError as exc:
            raise ValueError(f"{where}{exc}") from None


class FitSettings(BaseModel):
    """How a curve is fitted: against what, with which loss and error model."""

    model_config = ConfigDict(extra="forbid")

    x: XVariable = Field(
        default="time",
        description="Independent variable: elapsed time (s) or pore volumes injected (PV)")
    T: TMode = Field(
        default="fixed",
        description="Front transit time T: fixed from the experiment (time at one pore volume "
        "injected, or 1 PV when x is pvi) or fitted. Ignored by models without T.")
    loss: Loss = Field(default="linear", description="Least-squares loss; robust ones for outliers")
    error_model: ErrorModel = Field(
        default="relative",
        description="'relative' fits ln(K/K0) (noise proportional to K/K0, as pressure-drop noise "
        "gives, since K/K0 = dP0/dP); 'absolute' fits K/K0 itself (e.g. digitized curves)")

    segment: int | None = Field(
        default=None, ge=0, le=10000,
        description="Fit only this constant-rate segment (index in the experiment's segments): "
        "K/K0 against the segment's own K0, x counted from the segment's start, T from its rate")
    include_spikes: bool = Field(
        default=False,
        description="Fit the points flagged 'spike' too (by default they are kept and shown "
        "but left out of fits); points with a missing value are never fitted")

    @property
    def x_unit(self) -> str:
        return "s" if self.x == "time" else "PV"

    def common(self) -> dict[str, Any]:
        return {"loss": self.loss, "error_model": self.error_model, "x_unit": self.x_unit}


class FitRequest(FitSettings, ModelOptions):
    """One model fitted to one experiment's K/K0 curve."""

    @model_validator(mode="after")
    def _check(self) -> FitRequest:
        self.check(self.T, self.loss)
        return self

    def fit_kwargs(self, transit_time: float | None) -> dict[str, Any]:
        """Arguments for ``worker.models.fit_model`` (without data and conditions)."""
        return {**self.options(self.T, transit_time), **self.common()}


class ModelSpec(ModelOptions):
    label: Line | None = Field(default=None, max_length=100,
                              description="Name of this row (default: the model name)")


class ComparisonRequest(FitSettings):
    """Several models fitted to one experiment and ranked by AIC, in one job.

    By default (``T="both"``) every model with a front transit time ``T`` is ranked twice,
    side by side: ``T`` fixed from the experiment and ``T`` fitted, labelled "(T fixed)" and
    "(T free)" (a lagging front otherwise hides the paper's model behind a T-free one).
    """

    T: ComparisonTMode = Field(
        default="both",
        description="Front transit time T of the models that have one: 'both' (default) ranks "
        "a T-fixed and a T-free row for each, labelled '<model> (T fixed)' and "
        "'<model> (T free)'; 'fixed' or 'free' gives one row per model. A model whose "
        "'fixed' names T keeps that value (one row).")
    models: list[str | ModelSpec] = Field(min_length=1, max_length=20, examples=[
        ["slim_tube", "long_tube", "civan_power_law", "wang_civan"]])

    @property
    def specs(self) -> list[ModelSpec]:
        return [ModelSpec(model=m) if isinstance(m, str) else m for m in self.models]

    @model_validator(mode="after")
    def _check(self) -> ComparisonRequest:
        labels = [s.label or s.model for s in self.specs]
        duplicated = sorted({label for label in labels if labels.count(label) > 1})
        if duplicated:
            raise ValueError(f"models: {duplicated} appear twice; give each a distinct 'label'")
        for i, spec in enumerate(self.specs):
            modes = ("fixed",) if self.T == "both" and "T" in spec.fixed else \
                ("fixed", "free") if self.T == "both" else (self.T,)
            for mode in modes:
                spec.check(mode, self.loss, where=f"models[{i}].")
        return self

    def fit_specs(self, transit_time: float | None) -> list[dict[str, Any]]:
        """The rows to fit (``worker.models.compare_models`` specs), T variants expanded."""
        specs = [{"model": spec.model, "label": spec.label or spec.model,
                  **spec.options("free", None)} for spec in self.specs]
        return with_t_variants(specs, transit_time, self.T)


class JointFitRequest(FitSettings, ModelOptions):
    """One model fitted to several experiments at once, some parameters shared."""

    experiment_ids: list[int] = Field(min_length=2, max_length=50,
                                      description="Experiments fitted together")
    shared: list[str] = Field(min_length=1, description="Parameters common to all experiments")

    @model_validator(mode="after")
    def _check(self) -> JointFitRequest:
        self.check(self.T, self.loss)
        if len(set(self.experiment_ids)) != len(self.experiment_ids):
            raise ValueError("experiment_ids: an experiment is listed twice")
        names = get_model(self.model).parameter_names
        for name in self.shared:
            if name not in names:
                raise ValueError(f"shared: {self.model} has no parameter {name!r}; "
                                 f"expected some of {list(names)}")
        if "T" in names and self.T == "fixed" and self.x == "time":
            raise ValueError("T: each experiment has its own transit time; fit against x='pvi' "
                             "(T = 1 PV for all) or let T be 'free'")
        return self
