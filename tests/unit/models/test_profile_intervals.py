"""Profile-likelihood intervals: exact on linear models, open where the data do not bound."""

import json
import math

import numpy as np
import pytest
from scipy.special import stdtrit

from worker.models import Model, Parameter, fit_model
from worker.models.fitting.profile import profile_interval


def _line(x, a, b):
    return a + b * np.asarray(x, dtype=float)


def _line_jacobian(x, a, b):
    x = np.asarray(x, dtype=float)
    return a + b * x, {"a": np.ones_like(x), "b": x}


LINE = Model("line", "y = a + b x", _line,
             (Parameter("a", False, 0.0, -10.0, 10.0, "intercept"),
              Parameter("b", False, 1.0, -10.0, 10.0, "slope")),
             jacobian=_line_jacobian, interval_method="profile")


def _linear_problem(seed: int = 3):
    rng = np.random.default_rng(seed)
    design = np.column_stack([np.ones(40), np.linspace(0, 1, 40), np.linspace(0, 1, 40) ** 2])
    y = design @ np.array([1.0, -2.0, 0.5]) + rng.normal(0.0, 0.05, 40)
    best, ssr, *_ = np.linalg.lstsq(design, y, rcond=None)
    n, p = design.shape
    s2 = float(ssr[0]) / (n - p)
    t = float(stdtrit(n - p, 0.975))
    half = t * np.sqrt(s2 * np.diag(np.linalg.inv(design.T @ design)))
    return design, y, best, s2, t, half


@pytest.mark.parametrize("index", [0, 1, 2])
@pytest.mark.parametrize("step_fraction", [0.3, 2.5])
def test_profile_of_a_linear_model_is_the_exact_t_interval(index, step_fraction):
    # For a model linear in its parameters S(c) - S0 = (c - c_hat)^2 / (X^T X)^-1_jj exactly, so
    # the profile limits are c_hat +- t s sqrt((X^T X)^-1_jj). Tolerance: the search locates a
    # limit to 1e-3 of its first step (here 0.3 or 2.5 half-widths, so the bracket is found by
    # doubling or at once) and the conditional fits stop at ftol 1e-8: 3e-3 of the half-width
    # bounds both, while a wrong threshold (chi2 3.84 instead of t^2 = 4.03 at 37 dof) would
    # be off by 2.4 %.
    design, y, best, s2, t, half = _linear_problem()
    interval = profile_interval(
        lambda theta: design @ theta - y, best, index,
        (np.full(3, -np.inf), np.full(3, np.inf)), t**2 * s2,
        scales=np.ones(3), first_step=step_fraction * half[index], log_scale=False)
    assert interval.bounded
    assert interval.low == pytest.approx(best[index] - half[index], abs=3e-3 * half[index])
    assert interval.high == pytest.approx(best[index] + half[index], abs=3e-3 * half[index])


def test_profile_and_wald_agree_through_fit_model_on_a_line():
    x = np.linspace(0.0, 2.0, 30)
    y = _line(x, 0.4, 1.5) + np.random.default_rng(0).normal(0.0, 0.1, x.size)
    profiled = fit_model(LINE, x, y)
    wald = fit_model(LINE, x, y, interval_method="wald")
    for p, w in zip(profiled.parameters, wald.parameters):
        assert p.interval_method == "profile" and w.interval_method == "wald"
        assert p.identifiable and p.ci95_low_bounded and p.ci95_high_bounded
        half = w.ci95_high - w.value
        assert p.ci95_low == pytest.approx(w.ci95_low, abs=3e-3 * half)
        assert p.ci95_high == pytest.approx(w.ci95_high, abs=3e-3 * half)


def _saturating(x, rate):
    return 1.0 - np.exp(-rate * np.asarray(x, dtype=float))


SATURATING = Model("saturating", "y = 1 - exp(-k x)", _saturating,
                   (Parameter("rate", False, 1.0, 0.0, 1e3, "rate k"),))


def test_a_side_the_data_do_not_bound_is_reported_open():
    # Points only where the curve has saturated (k x >= 25): any k above about 1 fits as well,
    # so the profile is bounded below (k >= 1.0 here) and open above. Wald gives no interval at
    # all (standard error ~1e6 times the value), and "auto" profiles such a parameter too.
    x = np.linspace(5.0, 10.0, 40)
    y = _saturating(x, 5.0) + np.random.default_rng(1).normal(0.0, 0.01, x.size)
    result = fit_model(SATURATING, x, y)
    (rate,) = result.parameters
    assert rate.interval_method == "profile"
    assert rate.ci95_high is None and rate.ci95_high_bounded is False
    assert rate.ci95_low is not None and rate.ci95_low_bounded is True
    assert 0.3 < rate.ci95_low < 1.5  # exp(-5 k) must stay within the noise: k >~ 0.7
    assert rate.identifiable is False
    d = result.to_dict()
    assert d["parameters"][0]["ci95_high"] is None and d["parameters"][0]["interval_method"] == "profile"
    assert json.loads(json.dumps(d, allow_nan=False)) == d


def test_profile_needs_the_linear_loss():
    x = np.linspace(0.0, 2.0, 30)
    with pytest.raises(ValueError, match="profile"):
        fit_model(LINE, x, _line(x, 0.4, 1.5), loss="soft_l1", interval_method="profile")
    with pytest.raises(ValueError, match="interval_method"):
        fit_model(LINE, x, _line(x, 0.4, 1.5), interval_method="bootstrap")
    robust = fit_model(LINE, x, _line(x, 0.4, 1.5) + 0.01 * np.sin(7 * x), loss="soft_l1")
    assert all(p.interval_method == "wald" for p in robust.parameters)
    assert math.isfinite(robust.parameters[0].ci95_low)
