"""Invalid input to fit_model raises ValueError that names the offending parameter or field."""

import math

import numpy as np
import pytest

from worker.models import fit_model, slim_tube

X = np.linspace(0.0, 250.0, 50)
Y = slim_tube(X, 0.17, 5.0, 100.0)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(fixed={"beta": 1.0}), "fixed: unknown parameter 'beta'"),
        (dict(free=["gamma"]), "free: unknown parameter 'gamma'"),
        (dict(initial={"Tau": 1.0}), "initial: unknown parameter 'Tau'"),
        (dict(bounds={"k": (0, 1)}), "bounds: unknown parameter 'k'"),
        (dict(bounds={"tau": (5.0, 1.0)}), "bounds for parameter 'tau'"),
        (dict(bounds={"T": (2.0, 2.0)}), "bounds for parameter 'T'"),
        (dict(bounds={"T": (2.0,)}), "bounds for parameter 'T' must be a .lower, upper. pair"),
        (dict(bounds={"tau": (None, 5.0)}), "bounds for parameter 'tau': lower"),
        (dict(initial={"k_fin_ratio": 1.5}), "initial value of parameter 'k_fin_ratio'.*outside"),
        (dict(initial={"tau": math.nan}), "initial value of parameter 'tau'"),
        (dict(fixed={"alpha": 50.0}), "fixed value of parameter 'alpha'.*outside"),
        (dict(fixed={"T": math.inf}), "fixed value of parameter 'T'"),
        (dict(initial={"alpha": 2.0}), "parameter 'alpha', which is fixed"),
        (dict(fixed={"T": 1.0}, free=["T"]), "'T' is both in fixed and in free"),
        (dict(fixed={"k_fin_ratio": 0.2, "tau": 5.0, "T": 100.0}), "all parameters .* are fixed"),
        (dict(loss="l2"), "loss"),
        (dict(x_unit=""), "x_unit"),
        (dict(curve_points=1), "curve_points"),
        (dict(weights=np.ones(49)), "weights"),
        (dict(weights=-np.ones(50)), "weights"),
        (dict(f_scale=0.0), "f_scale"),
    ],
)
def test_invalid_options_are_named(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        fit_model("slim_tube", X, Y, **kwargs)


def test_non_finite_data_are_named_with_index():
    y = Y.copy()
    y[7] = math.nan
    with pytest.raises(ValueError, match="y has non-finite values, first at index 7"):
        fit_model("slim_tube", X, y)
    x = X.copy()
    x[3] = math.inf
    with pytest.raises(ValueError, match="x has non-finite values, first at index 3"):
        fit_model("slim_tube", x, Y)


def test_shape_and_count_errors():
    with pytest.raises(ValueError, match="same length"):
        fit_model("slim_tube", X, Y[:-1])
    with pytest.raises(ValueError, match="x must be 1-D"):
        fit_model("slim_tube", X.reshape(5, 10), Y.reshape(5, 10))
    with pytest.raises(ValueError, match="3 points is too few for 3 free parameters"):
        fit_model("slim_tube", X[:3], Y[:3])
    fit_model("slim_tube", X[:4], Y[:4])  # n = p + 1 is enough to run


def test_unknown_model_is_a_value_error_listing_known_models():
    with pytest.raises(ValueError, match="unknown model 'civan'.*slim_tube"):
        fit_model("civan", X, Y)
