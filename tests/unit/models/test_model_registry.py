"""The model registry: lookup, declared parameters and data-driven starting points."""

import numpy as np
import pytest

from worker.models import MODELS, Parameter, get_model, propose_initial, slim_tube


def test_registered_models_and_defaults():
    assert {"slim_tube", "long_tube", "single_cell"} <= set(MODELS)
    slim = get_model("slim_tube")
    assert slim.parameter_names == ("k_fin_ratio", "tau", "T", "alpha", "t_onset")
    assert slim.fixed_by_default == {"alpha", "t_onset"}
    alpha = slim.parameter("alpha")
    assert (alpha.default, alpha.lower, alpha.upper) == (3.0, 0.1, 20.0)
    assert not alpha.unit_time_like
    assert slim.parameter("tau").unit_time_like and slim.parameter("tau").lower > 0
    assert get_model("long_tube").fixed_by_default == {"t_onset"}
    assert get_model("single_cell").parameter_names == ("k_fin_ratio", "tau", "alpha", "t_onset")


def test_unknown_model_is_key_error_listing_names():
    with pytest.raises(KeyError, match="known models.*long_tube.*single_cell.*slim_tube.*wang_civan"):
        get_model("no_such_model")


def test_parameter_rejects_inconsistent_bounds():
    with pytest.raises(ValueError, match="lower"):
        Parameter("x", False, 0.5, 1.0, 0.0, "bad")


@pytest.mark.parametrize("name", ["slim_tube", "long_tube", "single_cell"])
def test_proposed_starts_are_complete_and_inside_bounds(name):
    model = get_model(name)
    x = np.linspace(0.0, 300.0, 500)
    y = slim_tube(x, 0.2, 5.0, 100.0)
    starts = propose_initial(model, x, y)
    assert starts
    for start in starts:
        assert set(start) == set(model.parameter_names)
        for p in model.parameters:
            assert p.lower <= start[p.name] <= p.upper


def test_slim_tube_starts_read_plateau_and_decline_span_from_data():
    x = np.linspace(0.0, 300.0, 500)
    best = propose_initial(get_model("slim_tube"), x, slim_tube(x, 0.2, 5.0, 100.0))[0]
    assert best["k_fin_ratio"] == pytest.approx(0.2, rel=0.05)
    assert best["T"] + best["tau"] == pytest.approx(105.0, rel=0.15)


def test_flat_data_give_usable_starts():
    x = np.linspace(0.0, 1.0, 30)
    start = propose_initial(get_model("slim_tube"), x, np.ones(30))[0]
    assert 0.0 < start["k_fin_ratio"] < 1.0 and start["tau"] > 0 and start["T"] > 0
