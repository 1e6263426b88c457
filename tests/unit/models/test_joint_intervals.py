"""Joint fits report their intervals like single fits: same summary keys, profile intervals."""

import json

import numpy as np
import pytest

from worker.models import Model, Parameter, fit_joint, fit_model, slim_tube


def _decay(x, amplitude, rate):
    return amplitude * np.exp(-rate * np.asarray(x, dtype=float))


def _decay_jacobian(x, amplitude, rate):
    x = np.asarray(x, dtype=float)
    e = np.exp(-rate * x)
    return amplitude * e, {"amplitude": e, "rate": -amplitude * x * e}


PARAMETERS = (Parameter("amplitude", False, 1.0, 0.0, 10.0, "amplitude a"),
              Parameter("rate", False, 1.0, 0.0, 100.0, "decay rate k"))
DECAY = Model("decay", "y = a exp(-k x)", _decay, PARAMETERS, jacobian=_decay_jacobian)
DECAY_PROFILED = Model("decay_profiled", "y = a exp(-k x)", _decay, PARAMETERS,
                       jacobian=_decay_jacobian, interval_method="profile")


def _decays(sigma=0.2, seed=0):
    """Two short, noisy decays sharing k = 3: the likelihood of k is clearly skewed (longer
    above the estimate than below), so profile and Wald intervals differ."""
    x = np.linspace(0.0, 2.0, 10)
    return [{"x": x, "y": _decay(x, a, 3.0) + np.random.default_rng(seed + i).normal(0, sigma, 10),
             "label": f"run{i}"} for i, a in enumerate([1.0, 1.5])]


def test_profile_intervals_of_a_joint_fit_follow_the_skewed_likelihood():
    # Measured (seed 0): Wald 2.81 +- 0.85 (symmetric), profile [2.07, 3.84], 1.39 times
    # longer above the estimate than below. A joint fit that ignored interval_method would give
    # the Wald interval and fail the asymmetry and method checks.
    wald = fit_joint(DECAY, _decays(), shared=["rate"], interval_method="wald")
    profiled = fit_joint(DECAY, _decays(), shared=["rate"], interval_method="profile")
    assert wald.success and profiled.success
    (w,), (p,) = wald.shared, profiled.shared
    assert w.interval_method == "wald" and p.interval_method == "profile"
    assert p.value == w.value and p.stderr == w.stderr  # same solve, other intervals
    assert p.ci95_low_bounded is True and p.ci95_high_bounded is True and p.identifiable
    assert p.ci95_low < p.value < p.ci95_high
    wald_half = w.ci95_high - w.value
    assert w.value - w.ci95_low == pytest.approx(wald_half)
    assert (p.ci95_high - p.value) > 1.2 * (p.value - p.ci95_low)
    assert abs(p.ci95_low - w.ci95_low) > 0.05 * wald_half
    for dataset in profiled.datasets:  # per-dataset parameters are profiled too
        amplitude = next(e for e in dataset.parameters if e.name == "amplitude")
        assert amplitude.interval_method == "profile"
        assert amplitude.ci95_low < amplitude.value < amplitude.ci95_high
    shared = profiled.to_dict()["shared"][0]
    assert shared["interval_method"] == "profile" and shared["ci95_high_bounded"] is True
    json.dumps(profiled.to_dict(), allow_nan=False)


def test_auto_profiles_a_joint_fit_of_a_model_registered_for_profiles():
    # As for single fits: "auto" (the default) profiles every free parameter of such a model.
    result = fit_joint(DECAY_PROFILED, _decays(), shared=["rate"])
    single = fit_model(DECAY_PROFILED, _decays()[0]["x"], _decays()[0]["y"])
    assert {p.interval_method for p in single.parameters} == {"profile"}
    assert result.shared[0].interval_method == "profile"
    assert {e.interval_method for d in result.datasets for e in d.parameters} == {"profile"}


def test_joint_fit_summaries_carry_every_key_of_a_single_fit():
    x = np.linspace(0.0, 300.0, 120)
    runs = [{"x": x, "y": slim_tube(x, k, 6.0, T) + np.random.default_rng(i).normal(0, 0.01, x.size),
             "label": f"run{i}"} for i, (k, T) in enumerate([(0.2, 80.0), (0.35, 120.0)])]
    single = fit_model("slim_tube", x, runs[0]["y"]).to_dict()["parameters"][0]
    joint = fit_joint("slim_tube", runs, shared=["tau"]).to_dict()
    assert set(joint["shared"][0]) == set(single)
    for dataset in joint["datasets"]:
        for estimate in dataset["parameters"]:
            assert set(estimate) == set(single) | {"shared"}
    tau = joint["shared"][0]
    assert tau["interval_method"] == "wald"
    assert tau["ci95_low_bounded"] is True and tau["ci95_high_bounded"] is True
    fixed = next(e for e in joint["datasets"][0]["parameters"] if e["fixed"])
    assert fixed["interval_method"] is None and fixed["ci95_low_bounded"] is None


def test_joint_fit_checks_interval_method_like_a_single_fit():
    with pytest.raises(ValueError, match="profile"):
        fit_joint(DECAY, _decays(), shared=["rate"], loss="soft_l1", interval_method="profile")
    with pytest.raises(ValueError, match="interval_method"):
        fit_joint(DECAY, _decays(), shared=["rate"], interval_method="bootstrap")
    robust = fit_joint(DECAY_PROFILED, _decays(), shared=["rate"], loss="soft_l1")
    assert robust.shared[0].interval_method == "wald"  # "auto" with a robust loss means Wald
