"""Calibration requests (the deposition groups to vary over an experiment) and their results."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from backend.specs.fits import ErrorModel
from backend.specs.text import Line
from worker.sph.presets import PAPER_FIGURE7

CalibrationGroup = Literal["V_cr_over_U", "C_cr_ratio"]


def preset_groups() -> dict[str, Any]:
    """The groups held by default: the ``paper_figure7`` preset's (snapshots off)."""
    data = PAPER_FIGURE7.to_dict()
    data["snapshot_times"] = []
    return data


class GroupRange(BaseModel):
    """The values a group takes in the sweep: ``values``, or ``n`` from ``min`` to ``max``."""

    model_config = ConfigDict(extra="forbid")

    min: float | None = Field(default=None, gt=0, description="Smallest value")
    max: float | None = Field(default=None, gt=0, description="Largest value")
    n: int = Field(default=4, ge=2, le=32, description="Points, evenly spaced")
    values: list[float] | None = Field(default=None, min_length=2, max_length=32,
                                       description="The values, instead of min/max/n")

    @model_validator(mode="after")
    def _check(self) -> GroupRange:
        if self.values is not None:
            if any(not v > 0 for v in self.values):
                raise ValueError("values must all be > 0")
            if len(set(self.values)) != len(self.values):
                raise ValueError("values must be distinct")
            return self
        if self.min is None or self.max is None:
            raise ValueError("give min and max (with n), or values")
        if not self.min < self.max:
            raise ValueError(f"min ({self.min}) must be below max ({self.max})")
        return self


class CalibrationRequest(BaseModel):
    """Which experiment, which deposition groups to vary over which ranges, the rest held."""

    model_config = ConfigDict(extra="forbid")

    experiment_id: int = Field(ge=1, le=2**31 - 1, description="The measured curve")
    name: Line = Field(default="", max_length=200)
    vary: dict[CalibrationGroup, GroupRange] = Field(
        min_length=1, max_length=2,
        description="One group (K_fin/K_init fixes it, tau gives the length scale S the cell "
        "stands for) or both (then length_scale_m is needed: tau U/S is the second target)",
        examples=[{"V_cr_over_U": {"min": 1.5, "max": 3.0, "n": 4}}])
    base_groups: dict[str, Any] = Field(
        default_factory=dict,
        description="Groups held (SimilarityGroups keys); the paper_figure7 preset's for any "
        "not given. S_over_dx, nx and t_end set the cost")
    length_scale_m: float | None = Field(
        default=None, gt=0, le=1.0,
        description="The pore-scale length S the cell stands for; needed when two groups vary")
    tolerance: float = Field(
        default=0.02, gt=0, le=0.5,
        description="The confirming run's K_fin/K_init should be within this of the target's; "
        "if it is not, the run joins the chart and the inversion is made again")
    max_refinements: int = Field(default=1, ge=0, le=3,
                                 description="How many times the inversion may be made again")
    error_model: ErrorModel = Field(default="relative", description="Of the target fit of (21)")
    include_spikes: bool = False

    def stored(self) -> dict[str, Any]:
        """The request as stored: base groups completed with the preset's."""
        data = self.model_dump(mode="json")
        data["base_groups"] = {**preset_groups(), **self.base_groups}
        for name in self.vary:
            data["base_groups"].pop(name, None)
        return data


class CalibrationOut(BaseModel):
    id: int
    name: str
    experiment_id: int
    owner_id: int | None
    status: str = Field(description="sweeping, confirming, succeeded, failed or cancelled")
    error: str | None = Field(description="Why it failed (None otherwise)")
    progress: float
    progress_message: str
    request: dict[str, Any]
    target: dict[str, Any] = Field(description="(21) fitted to the experiment (T variant the "
                                   "data support): K_fin/K_init, tau (s), T (s) with intervals")
    points: list[dict[str, Any]] = Field(description="Sweep points: groups, run id and status, "
                                         "K_fin/K_init and tau U/S once the run has finished")
    confirm_simulation_id: int | None
    result: dict[str, Any] | None = Field(description="Calibrated groups with intervals, the "
                                          "length scale, the confirming run's figures")
    prediction: dict[str, Any] | None = Field(description="(21) from the confirming run beside "
                                              "the measured K/K0, with the RMSE")
    created_at: datetime
    finished_at: datetime | None
    links: dict[str, str]


class CalibrationAccepted(BaseModel):
    calibration: CalibrationOut
    calibration_url: str
    reused_runs: int = Field(description="Sweep points served by existing identical runs")


class PredictionRequest(BaseModel):
    """Another injection rate of the same fluid and medium: a rate, or an experiment at it."""

    model_config = ConfigDict(extra="forbid")

    rate_m3_s: float | None = Field(default=None, gt=0, le=1.0, description="Rate (m3/s)")
    experiment_id: int | None = Field(default=None, ge=1, le=2**31 - 1,
                                      description="An experiment at the other rate (its rate "
                                      "is used and its curve compared)")

    @model_validator(mode="after")
    def _one(self) -> PredictionRequest:
        if (self.rate_m3_s is None) == (self.experiment_id is None):
            raise ValueError("give exactly one of rate_m3_s and experiment_id")
        return self


class CalibrationPredictionOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    calibration_id: int
    experiment_id: int | None
    rate_m3_s: float
    status: str
    error: str | None
    groups: dict[str, Any] = Field(description="The groups run: the calibration's with V_cr/U "
                                   "divided by the rate ratio")
    simulation_id: int | None
    result: dict[str, Any] | None
    created_at: datetime
    finished_at: datetime | None
