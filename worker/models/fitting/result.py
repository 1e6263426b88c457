"""What a fit reports: parameter estimates, the fit result, and their JSON-safe summaries.

The summary of a parameter (:meth:`ParameterEstimate.to_dict`) is the one single fits, joint
fits and comparisons all show, so the API reports every estimate with the same keys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from worker.models.registry import Parameter


@dataclass(frozen=True)
class ParameterEstimate:
    """A fitted (or fixed) parameter; ``stderr`` and CI are ``None`` where not meaningful."""

    name: str
    value: float
    stderr: float | None
    ci95_low: float | None
    ci95_high: float | None
    fixed: bool
    identifiable: bool | None
    unit: str
    # "wald" or "profile" when an interval is reported, None otherwise (fixed, or no interval).
    interval_method: str | None = None
    # Whether the data bound each side; False: the interval is open there (ci95 bound None,
    # it runs to the parameter's bound). None when no interval is reported.
    ci95_low_bounded: bool | None = None
    ci95_high_bounded: bool | None = None

    @classmethod
    def held(cls, parameter: Parameter, value: float, x_unit: str) -> ParameterEstimate:
        """A parameter held fixed at ``value``: no standard error, interval or identifiability."""
        return cls(parameter.name, value, None, None, None, True, None, parameter.unit_for(x_unit))

    def to_dict(self) -> dict[str, Any]:
        """The JSON-safe summary of this estimate (non-finite numbers become ``None``)."""
        return {
            "name": self.name,
            "value": json_float(self.value),
            "stderr": json_float(self.stderr),
            "ci95_low": json_float(self.ci95_low),
            "ci95_high": json_float(self.ci95_high),
            "fixed": self.fixed,
            "identifiable": self.identifiable,
            "unit": self.unit,
            "interval_method": self.interval_method,
            "ci95_low_bounded": self.ci95_low_bounded,
            "ci95_high_bounded": self.ci95_high_bounded,
        }


@dataclass(kw_only=True)
class FitSummary:
    """What every fit result reports, single or joint: the setup, correlations and outcome.

    ``error_model`` is "absolute" or "relative"; ``correlation`` is over ``correlation_names``
    (the free parameters); ``n_free`` counts them. :meth:`header_dict` and :meth:`outcome_dict`
    give the JSON-safe summary keys that single and joint reports share.
    """

    model: str
    x_unit: str
    loss: str
    error_model: str = "absolute"
    correlation_names: list[str]
    correlation: np.ndarray
    rmse: float
    aic: float
    bic: float
    n_points: int
    n_free: int
    success: bool
    status: int | None
    message: str
    nfev: int

    def header_dict(self) -> dict[str, Any]:
        """The summary keys that say what was fitted how: model, x unit, loss, error model."""
        return {"model": self.model, "x_unit": self.x_unit, "loss": self.loss,
                "error_model": self.error_model}

    def correlation_dict(self) -> dict[str, Any]:
        """The JSON-safe correlation summary: parameter ``names`` and the ``matrix``."""
        return {"names": list(self.correlation_names), "matrix": json_array(self.correlation)}

    def outcome_dict(self) -> dict[str, Any]:
        """The summary keys of how the fit came out: RMSE, AIC/BIC, sizes and solver status."""
        return {
            "rmse": json_float(self.rmse),
            "aic": json_float(self.aic),
            "bic": json_float(self.bic),
            "n_points": int(self.n_points),
            "n_free": int(self.n_free),
            "success": bool(self.success),
            "status": None if self.status is None else int(self.status),
            "message": str(self.message),
            "nfev": int(self.nfev),
        }


@dataclass(kw_only=True)
class FitResult(FitSummary):
    """Everything a fit of one curve reports. ``to_dict()`` is JSON-safe (no NaN or inf)."""

    parameters: list[ParameterEstimate]
    residuals: np.ndarray
    curve_x: np.ndarray
    curve_y: np.ndarray

    @property
    def values(self) -> dict[str, float]:
        """All parameter values by name, fixed ones included (ready for ``model.function``)."""
        return {p.name: p.value for p in self.parameters}

    def to_dict(self) -> dict[str, Any]:
        """The JSON-safe report of the fit (what the API stores and shows)."""
        return {
            **self.header_dict(),
            "parameters": [p.to_dict() for p in self.parameters],
            "correlation": self.correlation_dict(),
            "residuals": json_array(self.residuals),
            **self.outcome_dict(),
            "curve": {"x": json_array(self.curve_x), "y": json_array(self.curve_y)},
        }


def information_criteria(ssr: float, n: int, k: int) -> tuple[float, float]:
    """(AIC, BIC) of a Gaussian fit: ``n ln(SSR/n) + 2k`` and ``n ln(SSR/n) + k ln n``.

    ``ssr`` is the weighted sum of squared residuals, ``k`` the number of free parameters.
    An exact fit (``ssr`` 0) gives ``-inf``; a non-finite ``ssr`` NaN.
    """
    if not math.isfinite(ssr):
        return math.nan, math.nan
    term = n * math.log(ssr / n) if ssr > 0.0 else -math.inf
    return term + 2 * k, term + k * math.log(n)


def json_float(value: float | None) -> float | None:
    """``value`` as a float, ``None`` for ``None``, NaN or infinity (JSON has neither)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def json_array(array: np.ndarray) -> list:
    """A 1-D or 2-D array as nested lists of :func:`json_float` values."""
    array = np.asarray(array, dtype=float)
    if array.ndim == 1:
        return [json_float(v) for v in array.tolist()]
    return [json_array(row) for row in array]
