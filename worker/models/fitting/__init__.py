"""Least-squares fits of registered models to K/K_init data, with honest uncertainty.

Rules the results follow (they are what the API and reports show):

- Covariance: ``s^2 (J^T W J)^-1`` from the Jacobian at the solution, by SVD of the column-scaled
  Jacobian; ``s^2 = sum(W r^2) / (n - p)``. ``W`` holds the user weights and, for a robust loss,
  the iteratively-reweighted-least-squares weights ``rho'((r/f_scale)^2)``, so outliers that the
  loss discounts do not inflate the error bars.
- 95 % confidence intervals, by ``interval_method``: "wald" ``value +- t(0.975, n - p) * stderr``
  (Student t, n - p dof); "profile" the profile-likelihood interval of
  :mod:`worker.models.fitting.profile` (``S(c) - S0 <= t(0.975, n - p)^2 s^2``), which may be open on a
  side the data do not bound (that bound ``None``, ``ci95_*_bounded`` False); "auto" (default)
  profiles every free parameter of a model registered with ``interval_method="profile"`` (the
  PDE models) and any parameter the Wald rules below flag practically not identifiable (finite
  but too large a standard error, or on a bound), and uses Wald intervals for the rest.
  Profiles need ``loss="linear"``; with a robust loss "auto" means Wald.
- A free parameter is *not identifiable* (``identifiable=False``, CI ``None``) when any holds:
  its Jacobian column is zero; it loads on a direction whose singular value is below
  ``1e-10`` of the largest (the data cannot tell it from the others); its standard error exceeds
  its scale (``|value|`` for parameters bounded below by 0, the x span of the data for location
  parameters such as ``t_onset``); or it sits on a bound. Its standard error is still reported
  when finite. A profiled parameter is identifiable when its profile interval is bounded on
  both sides (practical identifiability); a structurally non-identifiable one (zero column or
  null direction) is never profiled and gets no interval.
- Information criteria, Gaussian likelihood with ``k`` = number of free parameters and
  ``SSR`` the weighted sum of squared residuals: ``AIC = n ln(SSR/n) + 2k``,
  ``BIC = n ln(SSR/n) + k ln n``. Comparable between models fitted to the same data and weights.
- Residuals are ``y - model``, unweighted; ``rmse`` is their root mean square.

``fit_model`` raises ``ValueError`` for invalid input only; numerical trouble on valid input gives
a :class:`FitResult` with ``success=False`` and the reason in ``message``. Joint fits
(:mod:`worker.models.joint`) follow the same rules over their stacked problem.

Where each piece lives:

- :mod:`.plan`: the fit plan (free and fixed parameters, bounds, starts) and the option and data
  checks (:func:`check_fit_options` for services).
- :mod:`.solve`: weighted residuals and the multistart bounded least squares.
- :mod:`.uncertainty`: covariance, identifiability, Wald and profile intervals of a solved fit.
- :mod:`.profile`: the profile-likelihood interval of one parameter of any least-squares problem.
- :mod:`.result`: :class:`ParameterEstimate`, :class:`FitResult` and their JSON-safe summaries.
- :mod:`.single`: :func:`fit_model`, which puts the pieces together for one curve.
"""

from worker.models.fitting.plan import (
    ERROR_MODELS,
    INTERVAL_METHODS,
    LOSSES,
    FitPlan,
    bind_conditions,
    check_fit_options,
)
from worker.models.fitting.result import FitResult, ParameterEstimate
from worker.models.fitting.single import fit_model

__all__ = [
    "ERROR_MODELS",
    "INTERVAL_METHODS",
    "LOSSES",
    "FitPlan",
    "FitResult",
    "ParameterEstimate",
    "bind_conditions",
    "check_fit_options",
    "fit_model",
]
