"""Profile-likelihood confidence intervals for least-squares fits.

Why: the Wald interval ``value +- t stderr`` linearises the model at the optimum. Where the fit
surface is curved (a threshold parameter such as Wang-Civan's entrainment ``beta``) it is too
short on one side, and where the data barely constrain a parameter it cannot say "at least" or
"at most". The profile interval follows the surface itself.

Rule: with ``S(c)`` the weighted sum of squared residuals minimised over the other free
parameters while parameter ``j`` is held at ``c``, and ``S0`` the minimum of the full fit, the
95 % interval is the set ``{c : S(c) - S0 <= F(0.95; 1, n - p) s^2}``, ``s^2 = S0 / (n - p)``
(the F-based likelihood-ratio interval with the estimated noise; ``F(0.95; 1, m) = t(0.975,
m)^2``). For a model linear in its parameters it is exactly the Student-t interval.

Search: outward from the optimum in steps that double, in ``ln c`` for positive parameters
(``c`` otherwise), starting at the Wald half-width; the first point past the threshold brackets
the limit, which regula falsi (Illinois) then locates to ``1e-3`` of the first step. A side whose
profile stays below the threshold up to the parameter's bound, or over six decades (``ln``
coordinates) or 1,000 first steps (linear ones), is *not bounded by the data*: the interval
runs to the bound on that side, and is reported as open there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

ResidualFunction = Callable[[np.ndarray], np.ndarray]
JacobianMatrix = Callable[[np.ndarray], np.ndarray]

_LOG_SPAN = math.log(1e6)  # ln-coordinate search stops six decades from the optimum
_LINEAR_STEPS = 1e3  # linear-coordinate search stops 1,000 first steps from the optimum
_MAX_DOUBLINGS = 16
_XTOL = 1e-3  # limit located to this fraction of the first step
_SCREEN_NFEV = 10  # evaluations per free parameter for each restart screened at a crossing


@dataclass(frozen=True)
class ProfileInterval:
    """A profile interval; ``low``/``high`` are ``None`` on a side the data do not bound."""

    low: float | None
    high: float | None
    evaluations: int

    @property
    def bounded(self) -> bool:
        """Whether the data bound both sides."""
        return self.low is not None and self.high is not None


class ProfileError(RuntimeError):
    """A profile could not be evaluated (a conditional fit failed or gave a non-finite cost)."""


def profile_interval(
    residuals: ResidualFunction,
    best: np.ndarray,
    index: int,
    bounds: tuple[np.ndarray, np.ndarray],
    delta_ssr: float,
    *,
    scales: np.ndarray,
    first_step: float,
    log_scale: bool,
    jacobian: JacobianMatrix | None = None,
    restarts: Sequence[np.ndarray] = (),
) -> ProfileInterval:
    """Profile interval of parameter ``index`` of a least-squares problem (module docstring).

    ``residuals(theta)`` returns the weighted residual vector at the full free vector ``theta``;
    ``best`` is its minimiser, ``bounds`` the (lower, upper) arrays, ``delta_ssr`` the rise of
    the sum of squares that marks the limit (``t^2 s^2`` for 95 %), ``scales`` typical parameter
    sizes (for the conditional fits), ``first_step`` the first step in the search coordinate
    (``ln c`` when ``log_scale``; the Wald half-width is a good choice). ``jacobian``, if given,
    returns the full Jacobian matrix of ``residuals``. ``restarts`` are further full parameter
    vectors (e.g. the distinct end points of the fit's multistart) whose other components seed
    conditional fits wherever the warm-started one says the profile has crossed the threshold:
    fit surfaces with several basins (Wang-Civan at 5 % noise) otherwise trap the warm-started
    fits, overstate ``S(c)`` and give too short an interval. Raises :class:`ProfileError` when a
    conditional fit breaks down.
    """
    best = np.asarray(best, dtype=float)
    lower, upper = (np.asarray(b, dtype=float) for b in bounds)
    value = float(best[index])
    if log_scale and not value > 0.0:
        raise ValueError("log_scale needs a positive parameter value")
    if not (math.isfinite(delta_ssr) and delta_ssr > 0.0):
        raise ValueError(f"delta_ssr must be finite and > 0, got {delta_ssr!r}")
    if not (math.isfinite(first_step) and first_step > 0.0):
        raise ValueError(f"first_step must be finite and > 0, got {first_step!r}")
    profile = _Profile(residuals, best, index, lower, upper, scales, jacobian, restarts)
    target = profile.ssr(value) + delta_ssr

    to_value = math.exp if log_scale else float
    origin = math.log(value) if log_scale else value
    limits = []
    for direction in (-1.0, 1.0):
        bound = lower[index] if direction < 0 else upper[index]
        reach = _LOG_SPAN if log_scale else _LINEAR_STEPS * first_step
        end = origin + direction * reach
        if math.isfinite(bound) and (bound > 0.0 or not log_scale):
            bound_u = math.log(bound) if log_scale else bound
            end = max(end, bound_u) if direction < 0 else min(end, bound_u)
        limits.append(_side(profile, origin, end, direction, first_step, target, -delta_ssr,
                            to_value))
        profile.reset()
    return ProfileInterval(limits[0], limits[1], profile.evaluations)


def _side(profile: _Profile, origin: float, end: float, direction: float, first_step: float,
          target: float, origin_excess: float, to_value: Callable[[float], float]) -> float | None:
    """Where the profile crosses ``target`` between ``origin`` and ``end``; None if it does not."""
    if (end - origin) * direction <= 0.0:
        return None  # already at the bound
    inner, inner_excess, step = origin, origin_excess, first_step
    for _ in range(_MAX_DOUBLINGS):
        outer = origin + direction * step
        last = (outer - end) * direction >= 0.0
        if last:
            outer = end
        excess = profile.ssr(to_value(outer)) - target
        if excess > 0.0 and profile.restarts:  # confirm the crossing from the other starts
            excess = profile.ssr(to_value(outer), thorough=True) - target
        if excess > 0.0:
            return to_value(_crossing(lambda u: profile.ssr(to_value(u)) - target,
                                      inner, inner_excess, outer, excess, _XTOL * first_step))
        if last:
            return None
        inner, inner_excess, step = outer, excess, 2.0 * step
    return None


def _crossing(f: Callable[[float], float], a: float, fa: float, b: float, fb: float,
              xtol: float, max_iter: int = 40) -> float:
    """Root of ``f`` bracketed by ``fa <= 0 < fb`` (Illinois regula falsi).

    The bracket is kept from the values already computed, never re-evaluated: a conditional
    fit from another warm start may land a little differently, and a re-evaluated end could
    lose the sign change (as scipy's ``brentq`` requires it).
    """
    side = 0
    for _ in range(max_iter):
        if abs(b - a) <= xtol:
            break
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc = f(c)
        if fc > 0.0:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
    return b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)


class _Profile:
    """``S(c)``: the sum of squares minimised over the other parameters, warm-started."""

    def __init__(self, residuals: ResidualFunction, best: np.ndarray, index: int,
                 lower: np.ndarray, upper: np.ndarray, scales: np.ndarray,
                 jacobian: JacobianMatrix | None, restarts: Sequence[np.ndarray]):
        self.residuals, self.best, self.index = residuals, best, index
        self.others = np.array([i for i in range(best.size) if i != index], dtype=int)
        self.lower, self.upper = lower[self.others], upper[self.others]
        self.scales = np.asarray(scales, dtype=float)[self.others]
        self.jacobian = jacobian
        self.restarts = [np.clip(np.asarray(r, dtype=float)[self.others], self.lower, self.upper)
                         for r in restarts]
        self.evaluations = 0
        self.reset()

    def reset(self) -> None:
        self.start = self.best[self.others].copy()

    def full(self, c: float, rest: np.ndarray) -> np.ndarray:
        theta = self.best.copy()
        theta[self.index] = c
        theta[self.others] = rest
        return theta

    def ssr(self, c: float, thorough: bool = False) -> float:
        """``S(c)`` from the warm start; ``thorough`` also screens the restarts and keeps the best.

        ``thorough`` redoes the warm-started fit (it is only asked for to confirm a crossing).
        """
        self.evaluations += 1
        if self.others.size == 0:
            r = self.residuals(self.full(c, self.start))
            cost = float(r @ r)
        else:
            cost, rest = self._fit(c, np.clip(self.start, self.lower, self.upper), None)
            if thorough and self.restarts:
                screened = [self._fit(c, start, _SCREEN_NFEV * self.others.size)
                            for start in [self.best[self.others], *self.restarts]]
                best_cost, best_rest = min(screened, key=lambda pair: pair[0])
                if best_cost < cost:
                    polished = self._fit(c, best_rest, None)
                    cost, rest = min([(best_cost, best_rest), polished], key=lambda pair: pair[0])
            if math.isfinite(cost):
                self.start = rest
        if not math.isfinite(cost):
            raise ProfileError(f"non-finite sum of squares at {c!r}")
        return cost

    def _fit(self, c: float, start: np.ndarray, max_nfev: int | None) -> tuple[float, np.ndarray]:
        """Conditional least squares at ``c`` from ``start``: (sum of squares, other parameters)."""
        jac: Callable[[np.ndarray], np.ndarray] | str = "2-point"
        if self.jacobian is not None:
            jacobian = self.jacobian
            jac = lambda rest: jacobian(self.full(c, rest))[:, self.others]  # noqa: E731
        try:
            fit = least_squares(lambda rest: self.residuals(self.full(c, rest)), start,
                                jac=jac, bounds=(self.lower, self.upper), method="trf",
                                x_scale=self.scales, max_nfev=max_nfev or 100 * self.others.size)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise ProfileError(f"conditional fit failed: {exc}") from None
        cost = 2.0 * float(fit.cost)
        return (cost if math.isfinite(cost) else math.inf), fit.x
