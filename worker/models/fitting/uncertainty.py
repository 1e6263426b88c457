"""Uncertainty of a solved fit: covariance, identifiability, Wald and profile intervals.

The rules (the package docstring of :mod:`worker.models.fitting` states them for users) apply
to any solved weighted least-squares problem over a vector of free parameters, so single fits
and joint fits (shared and per-dataset parameters stacked in one vector) report alike:

- Covariance ``s^2 (J^T W J)^-1`` by SVD of the column-scaled Jacobian, ``s^2 = sum(W r^2) /
  (n - p)``, ``W`` the IRLS weights of a robust loss.
- Wald interval ``value +- t(0.975, n - p) stderr``; profile interval from
  :mod:`worker.models.fitting.profile`, chosen by ``interval_method`` (see :func:`wants_profile`).
- Identifiability: zero Jacobian column, null direction, standard error above the parameter's
  scale, or sitting on a bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import stdtrit

from worker.models.fitting.profile import ProfileError, ProfileInterval, profile_interval
from worker.models.fitting.result import ParameterEstimate
from worker.models.fitting.solve import robust_weights
from worker.models.registry import Model, Parameter

_RANK_RCOND = 1e-10
_NULL_LOADING = 1e-3


@dataclass(frozen=True)
class SolvedProblem:
    """A solved weighted least-squares problem, as the uncertainty rules need it.

    ``residuals(theta)`` is the weighted residual vector over the free vector ``theta``;
    ``analytic_jacobian`` its Jacobian function when the model has one (``None``: the profile's
    conditional fits use finite differences). ``weighted`` and ``jacobian`` are both at the
    solution ``theta``; ``scales`` are typical parameter sizes; ``basins`` further end points of
    a multistart (seeds for the profile's conditional fits).
    """

    residuals: Callable[[np.ndarray], np.ndarray]
    analytic_jacobian: Callable[[np.ndarray], np.ndarray] | None
    theta: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    scales: np.ndarray
    weighted: np.ndarray
    jacobian: np.ndarray
    active_mask: np.ndarray
    success: bool
    basins: Sequence[np.ndarray] = ()


class Uncertainty:
    """Covariance, standard errors and 95 % intervals of a :class:`SolvedProblem`.

    ``names[j]`` is the model parameter that column ``j`` of the free vector holds (a joint
    fit holds the same parameter in several columns). ``interval_method`` is "auto", "wald" or
    "profile"; ``x_span`` the x range of the data (scale of location parameters).
    """

    def __init__(self, problem: SolvedProblem, model: Model, names: Sequence[str], *, loss: str,
                 f_scale: float, interval_method: str, x_span: float, x_unit: str):
        self.problem, self.model, self.names = problem, model, tuple(names)
        self.loss, self.interval_method = loss, interval_method
        self.x_span, self.x_unit = x_span, x_unit
        weighted, jacobian = problem.weighted, problem.jacobian
        n, k = weighted.size, problem.theta.size
        self.finite = bool(np.all(np.isfinite(weighted)))
        if self.finite:
            irls = robust_weights(loss, (weighted / f_scale) ** 2)
            self.s2 = float(np.sum(irls * weighted**2) / (n - k))
            self.covariance = covariance_matrix(jacobian * np.sqrt(irls)[:, None], self.s2)
        else:
            self.s2 = math.nan
            self.covariance = np.full((k, k), np.inf)
        diagonal = np.diag(self.covariance)
        finite_diagonal = np.isfinite(diagonal)
        self.stderr = np.sqrt(np.clip(np.where(finite_diagonal, diagonal, 0.0), 0.0, None))
        self.stderr[~finite_diagonal] = math.inf
        self.t_quantile = float(stdtrit(n - k, 0.975))

    def correlation(self) -> np.ndarray:
        """The correlation matrix of the free parameters (NaN where undefined)."""
        return correlation_matrix(self.covariance)

    def estimate(self, j: int) -> ParameterEstimate:
        """The estimate of free column ``j``: value, standard error, identifiability, interval."""
        problem, stderr = self.problem, float(self.stderr[j])
        p = self.model.parameter(self.names[j])
        value = float(problem.theta[j])
        unit = p.unit_for(self.x_unit)
        structural = math.isfinite(stderr) and bool(np.any(problem.jacobian[:, j] != 0.0))
        identifiable = (
            structural
            and stderr <= identifiability_scale(p, value, self.x_span)
            and problem.active_mask[j] == 0
            and not on_bound(value, (float(problem.lower[j]), float(problem.upper[j])))
        )
        reported_stderr = stderr if math.isfinite(stderr) else None
        profiled = None
        if structural and wants_profile(self.model, self.interval_method, self.loss,
                                        problem.success, identifiable):
            profiled = self._profile(j, p, value, stderr)
        if profiled is not None:
            return ParameterEstimate(
                p.name, value, reported_stderr, profiled.low, profiled.high, False,
                profiled.bounded, unit, "profile", profiled.low is not None,
                profiled.high is not None,
            )
        low = float(value - self.t_quantile * stderr) if identifiable else None
        high = float(value + self.t_quantile * stderr) if identifiable else None
        return ParameterEstimate(
            p.name, value, reported_stderr, low, high, False, bool(identifiable), unit,
            "wald" if identifiable else None, True if identifiable else None,
            True if identifiable else None,
        )

    def _profile(self, j: int, p: Parameter, value: float,
                 stderr: float) -> ProfileInterval | None:
        """Profile interval of column ``j``; None when a conditional fit breaks down."""
        problem = self.problem
        log_scale = p.lower >= 0.0 and value > 0.0
        half_width = self.t_quantile * stderr
        if log_scale:
            first_step = min(max(half_width / value, 1e-6), 1.0) if half_width > 0.0 else 0.5
        else:
            first_step = half_width if half_width > 0.0 else 0.1 * self.x_span
        try:
            return profile_interval(
                problem.residuals, problem.theta, j, (problem.lower, problem.upper),
                self.t_quantile**2 * self.s2, scales=problem.scales, first_step=first_step,
                log_scale=log_scale, jacobian=problem.analytic_jacobian,
                restarts=problem.basins)
        except (ProfileError, ValueError, ArithmeticError, np.linalg.LinAlgError):
            return None


def wants_profile(model: Model, interval_method: str, loss: str, success: bool,
                  wald_identifiable: bool) -> bool:
    """Whether a (structurally identifiable) free parameter gets a profile interval.

    Never for "wald", a robust loss or a failed fit; always for "profile"; for "auto" when the
    model is registered for profile intervals or the Wald rules find the parameter not
    identifiable.
    """
    if interval_method == "wald" or loss != "linear" or not success:
        return False
    if interval_method == "profile":
        return True
    return model.interval_method == "profile" or not wald_identifiable


def covariance_matrix(jacobian: np.ndarray, s2: float) -> np.ndarray:
    """``s2 (J^T J)^-1`` by SVD of the column-scaled J; variances along null directions are inf."""
    k = jacobian.shape[1]
    if not np.all(np.isfinite(jacobian)) or not math.isfinite(s2):
        return np.full((k, k), np.inf)
    norms = np.linalg.norm(jacobian, axis=0)
    usable = norms > 0.0
    covariance = np.full((k, k), np.nan)
    covariance[~usable, ~usable] = np.inf
    if not np.any(usable):
        return covariance
    scaled = jacobian[:, usable] / norms[usable]
    _, singular, vt = np.linalg.svd(scaled, full_matrices=False)
    keep = singular > _RANK_RCOND * singular[0]
    v_kept = vt[keep].T / singular[keep]
    sub = s2 * (v_kept @ v_kept.T) / np.outer(norms[usable], norms[usable])
    null_loading = np.abs(vt[~keep]).max(axis=0) if np.any(~keep) else np.zeros(scaled.shape[1])
    sub[np.ix_(null_loading > _NULL_LOADING, null_loading > _NULL_LOADING)] = np.inf
    idx = np.nonzero(usable)[0]
    covariance[np.ix_(idx, idx)] = sub
    return covariance


def correlation_matrix(covariance: np.ndarray) -> np.ndarray:
    """Correlations from a covariance matrix; NaN where a variance is not finite and > 0."""
    diagonal = np.diag(covariance)
    with np.errstate(all="ignore"):
        sd = np.sqrt(np.where(np.isfinite(diagonal) & (diagonal > 0.0), diagonal, np.nan))
        correlation = covariance / np.outer(sd, sd)
    correlation[~np.isfinite(correlation)] = np.nan
    return np.clip(correlation, -1.0, 1.0)


def identifiability_scale(p: Parameter, value: float, x_span: float) -> float:
    """Size a parameter's standard error is compared with: ``|value|`` if >= 0, else x span."""
    return abs(value) if p.lower >= 0.0 else x_span


def on_bound(value: float, bounds: tuple[float, float]) -> bool:
    """Whether ``value`` sits on a finite bound (within ``1e-9`` of the bounds' width)."""
    lower, upper = bounds
    width = upper - lower if math.isfinite(upper - lower) else max(abs(value), 1.0)
    tolerance = 1e-9 * width
    return (math.isfinite(lower) and value - lower <= tolerance) or (
        math.isfinite(upper) and upper - value <= tolerance
    )
