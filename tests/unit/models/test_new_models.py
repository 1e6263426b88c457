"""Registry entries of the new models, their conditions, and the closed forms' limits."""

import json
import math

import numpy as np
import pytest

from worker.models import (
    MODELS,
    Conditions,
    cake_filtration,
    check_fit_options,
    civan_power_law,
    fit_model,
    get_model,
    gradual_pore_blocking,
    missing_conditions,
    single_pore_blocking,
)

TUBE = Conditions(length_m=0.265, area_m2=5.147e-4, porosity=0.35, rate_m3_s=120e-6 / 3600)

EXPECTED = {
    "slim_tube", "long_tube", "single_cell", "cells_in_series", "civan_power_law",
    "gradual_pore_blocking", "single_pore_blocking", "cake_filtration",
    "deep_bed_filtration", "wang_civan",
}


def test_every_model_is_registered_with_bounded_documented_parameters():
    assert set(MODELS) == EXPECTED
    for model in MODELS.values():
        assert model.title
        for p in model.parameters:
            assert p.description and p.lower < p.upper and p.lower <= p.default <= p.upper
    wc = get_model("wang_civan")
    assert wc.parameter_names[:4] == ("alpha", "beta", "v_cr", "gamma")
    assert {p.name: p.unit_for("PV") for p in wc.parameters}["v_cr"] == "m/s"
    assert get_model("cake_filtration").parameter("rate").unit_for("s") == "1/s"
    assert get_model("civan_power_law").fixed_by_default == {"n", "t_onset"}
    assert get_model("cells_in_series").parameter("n_cells").integer


def test_missing_conditions_names_what_an_experiment_lacks():
    assert missing_conditions("slim_tube", None) == []
    assert missing_conditions("wang_civan", TUBE) == []
    partial = Conditions(length_m=0.2, porosity=0.3)
    assert missing_conditions("deep_bed_filtration", partial, x_unit="PV") == []
    assert missing_conditions("deep_bed_filtration", partial, x_unit="s") == [
        "rate_m3_s", "pore_volume_m3"]
    assert missing_conditions("wang_civan", {"porosity": 0.3}) == [
        "length_m", "area_m2", "rate_m3_s", "pore_volume_m3"]
    with pytest.raises(ValueError, match="wang_civan needs .*'rate_m3_s'"):
        check_fit_options("wang_civan", conditions=partial, x_unit="PV")
    check_fit_options("wang_civan")  # no conditions given: options only
    check_fit_options("wang_civan", conditions=TUBE, x_unit="s")
    x = np.linspace(0, 3, 20)
    with pytest.raises(ValueError, match="needs"):
        fit_model("deep_bed_filtration", x, np.ones(20), x_unit="PV")


def test_conditions_validate_and_derive():
    assert TUBE.pore_volume == pytest.approx(0.35 * 5.147e-4 * 0.265)
    assert TUBE.seconds_per_pore_volume == pytest.approx(TUBE.pore_volume / TUBE.rate_m3_s)
    with pytest.raises(ValueError, match="porosity"):
        Conditions(porosity=1.5)
    with pytest.raises(ValueError, match="length_m"):
        Conditions(length_m=-1.0)
    with pytest.raises(ValueError, match="unknown"):
        Conditions.from_mapping({"lenght_m": 1.0})


def test_integer_setting_cannot_be_freed():
    with pytest.raises(ValueError, match="n_cells.*integer"):
        check_fit_options("cells_in_series", free=["n_cells"])
    with pytest.raises(ValueError, match="integer"):
        check_fit_options("cells_in_series", fixed={"n_cells": 2.5})


def test_power_law_history_limits():
    t = np.array([-1.0, 0.0, 1e-6, 1e-3, 1e6])
    y = civan_power_law(t, theta_inf=0.4, t_dep=2.0, n=3.0)
    assert y[0] == 1.0 and y[1] == 1.0
    # Small times: constant deposition rate theta_inf/t_dep, K/K0 ~ 1 - n theta_inf t/t_dep.
    assert 1 - y[3] == pytest.approx(3 * 0.4 * 1e-3 / 2.0, rel=2e-3)
    assert y[-1] == pytest.approx(0.6**3, rel=1e-12)


def test_diagnostic_forms_are_civans_linearisations():
    t = np.linspace(0.0, 5.0, 11)
    np.testing.assert_allclose(np.sqrt(gradual_pore_blocking(t, 0.1)), 1 - 0.1 * t)
    np.testing.assert_allclose(single_pore_blocking(t, 0.1), 1 - 0.1 * t)
    np.testing.assert_allclose(1 / cake_filtration(t, 0.1), 1 + 0.1 * t)
    assert single_pore_blocking(20.0, 0.1) > 0  # floored once the pores are closed


@pytest.mark.parametrize("name", ["civan_power_law", "gradual_pore_blocking",
                                  "single_pore_blocking", "cake_filtration"])
def test_analytic_jacobians_match_finite_differences(name):
    model = get_model(name)
    values = {p.name: p.default for p in model.parameters}
    values.update({"t_onset": 0.3})
    if "t_dep" in values:
        values.update(theta_inf=0.3, t_dep=1.5, n=2.7)
    t = np.linspace(0.5, 4.0, 30)
    _, partials = model.jacobian(t, **values)
    for pname, column in partials.items():
        h = 1e-6 * max(abs(values[pname]), 1.0)
        up, down = dict(values), dict(values)
        up[pname] += h
        down[pname] -= h
        numeric = (model.function(t, **up) - model.function(t, **down)) / (2 * h)
        np.testing.assert_allclose(column, numeric, rtol=1e-5, atol=1e-8, err_msg=pname)


def test_cells_in_series_fits_through_the_registry():
    x = np.linspace(0.0, 250.0, 120)
    clean = get_model("slim_tube").function(x, 0.2, 5.0, 100.0)
    y = clean + np.random.default_rng(0).normal(0, 0.005, x.size)
    result = fit_model("cells_in_series", x, y, fixed={"n_cells": 400})
    assert result.success and result.values["T"] == pytest.approx(100.0, rel=0.03)
    json.dumps(result.to_dict(), allow_nan=False)
    assert math.isfinite(result.aic)
