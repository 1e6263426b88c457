"""Identifiability flags, robust losses, information criteria and JSON-safe results."""

import json
import math

import numpy as np
import pytest

from worker.models import Model, Parameter, fit_model, slim_tube


def test_data_far_shorter_than_tau_are_flagged_not_identifiable():
    # Only the first tenth of one cell's decline (t <= 5 with tau = 50): the plateau, tau and T
    # cannot be separated. Every seed must flag at least one parameter; a flagged one gets no
    # interval, or a profile interval open on at least one side ("auto" profiles it).
    x = np.linspace(0.0, 5.0, 100)
    clean = slim_tube(x, 0.17, 50.0, 100.0)
    for seed in range(5):
        y = clean + np.random.default_rng(seed).normal(0.0, 0.01, x.size)
        result = fit_model("slim_tube", x, y)
        flagged = [p for p in result.parameters if not p.fixed and not p.identifiable]
        assert flagged, (seed, result.parameters)
        for p in flagged:
            if p.interval_method is None:
                assert p.ci95_low is None and p.ci95_high is None, p
            else:
                assert p.interval_method == "profile", p
                assert p.ci95_low_bounded is False or p.ci95_high_bounded is False, p
                assert (p.ci95_low is None) == (p.ci95_low_bounded is False), p
                assert (p.ci95_high is None) == (p.ci95_high_bounded is False), p
        json.dumps(result.to_dict(), allow_nan=False)


def test_well_sampled_curve_has_every_parameter_identifiable():
    x = np.linspace(0.0, 250.0, 200)
    y = slim_tube(x, 0.17, 5.0, 100.0) + np.random.default_rng(0).normal(0.0, 0.01, x.size)
    result = fit_model("slim_tube", x, y)
    assert all(p.identifiable for p in result.parameters if not p.fixed)


def _relative_error(result, truth):
    return sum(abs(result.values[k] - v) / v for k, v in truth.items())


def test_soft_l1_resists_gross_outliers_better_than_linear():
    truth = dict(k_fin_ratio=0.17, tau=5.0, T=100.0)
    x = np.linspace(0.0, 250.0, 200)
    clean = slim_tube(x, **truth)
    for seed in range(5):
        rng = np.random.default_rng(seed)
        y = clean + rng.normal(0.0, 0.01, x.size)
        outliers = rng.choice(x.size, 6, replace=False)
        y[outliers] += rng.choice([-1.0, 1.0], outliers.size) * 0.4
        linear = fit_model("slim_tube", x, y)
        robust = fit_model("slim_tube", x, y, loss="soft_l1")
        assert _relative_error(robust, truth) < 0.5 * _relative_error(linear, truth), seed
        # The IRLS-weighted covariance keeps the robust intervals honest.
        for p in robust.parameters:
            if not p.fixed:
                assert p.ci95_low <= truth[p.name] <= p.ci95_high, (seed, p)


@pytest.mark.parametrize("loss", ["huber", "cauchy", "arctan"])
def test_other_robust_losses_run(loss):
    x = np.linspace(0.0, 250.0, 150)
    y = slim_tube(x, 0.17, 5.0, 100.0) + np.random.default_rng(1).normal(0.0, 0.01, x.size)
    result = fit_model("slim_tube", x, y, loss=loss)
    assert result.success and result.values["T"] == pytest.approx(100.0, rel=0.05)


def test_information_criteria_and_residuals_follow_documented_forms():
    x = np.linspace(0.0, 250.0, 120)
    y = slim_tube(x, 0.17, 5.0, 100.0) + np.random.default_rng(2).normal(0.0, 0.01, x.size)
    result = fit_model("slim_tube", x, y)
    n, k = 120, 3
    np.testing.assert_allclose(result.residuals, y - slim_tube(x, **{
        name: result.values[name] for name in ("k_fin_ratio", "tau", "T")}))
    ssr = float(np.sum(result.residuals**2))
    assert result.aic == pytest.approx(n * math.log(ssr / n) + 2 * k)
    assert result.bic == pytest.approx(n * math.log(ssr / n) + k * math.log(n))
    assert result.rmse == pytest.approx(math.sqrt(ssr / n))
    assert result.n_points == n and result.n_free == k
    # The long-tube limit fits worse here (tau/T = 0.05 is not small): ranked below by AIC.
    assert fit_model("long_tube", x, y).aic > result.aic


def test_curve_spans_the_data_range():
    x = np.linspace(3.0, 250.0, 80)
    y = slim_tube(x, 0.17, 5.0, 100.0)
    result = fit_model("slim_tube", x[::-1], y[::-1], curve_points=50)
    assert result.curve_x.size == 50 and result.curve_x[0] == 3.0 and result.curve_x[-1] == 250.0
    expected = slim_tube(result.curve_x, 0.17, 5.0, 100.0)
    np.testing.assert_allclose(result.curve_y, expected, atol=1e-6)


def test_to_dict_is_json_safe_and_complete():
    x = np.linspace(0.0, 5.0, 60)
    y = slim_tube(x, 0.17, 50.0, 100.0) + np.random.default_rng(0).normal(0.0, 0.01, x.size)
    d = fit_model("slim_tube", x, y).to_dict()
    text = json.dumps(d, allow_nan=False)
    assert set(d) == {
        "model", "x_unit", "loss", "parameters", "correlation", "residuals", "rmse", "aic", "bic",
        "n_points", "n_free", "success", "status", "message", "nfev", "curve", "error_model",
    }
    assert set(d["parameters"][0]) == {
        "name", "value", "stderr", "ci95_low", "ci95_high", "fixed", "identifiable", "unit",
        "interval_method", "ci95_low_bounded", "ci95_high_bounded",
    }
    assert d["correlation"]["names"] == ["k_fin_ratio", "tau", "T"]
    assert len(d["curve"]["x"]) == 400 and len(d["residuals"]) == 60
    assert json.loads(text) == d


def _broken(t, level):
    return np.full_like(np.asarray(t, dtype=float), np.nan)


def _cake_filtration(t, rate):
    """Civan's cake filtration K0/K = 1 + C t: a model registered with no analytic Jacobian."""
    return 1.0 / (1.0 + rate * np.asarray(t, dtype=float))


def test_numerical_trouble_gives_unsuccessful_result_not_exception():
    model = Model("broken", "always NaN", _broken,
                  (Parameter("level", False, 0.5, 0.0, 1.0, "unused"),))
    x = np.linspace(0.0, 1.0, 10)
    result = fit_model(model, x, np.ones(10))
    assert not result.success and result.message.startswith("fit failed")
    json.dumps(result.to_dict(), allow_nan=False)


def test_a_new_model_fits_without_touching_the_fitter():
    model = Model("cake_filtration", "Cake filtration", _cake_filtration,
                  (Parameter("rate", False, 0.01, 0.0, 10.0, "C in K0/K = 1 + C t"),))
    x = np.linspace(0.0, 100.0, 50)
    y = _cake_filtration(x, 0.03) + np.random.default_rng(0).normal(0.0, 0.01, x.size)
    result = fit_model(model, x, y)
    (rate,) = result.parameters
    assert result.success and rate.identifiable
    assert rate.ci95_low <= 0.03 <= rate.ci95_high
