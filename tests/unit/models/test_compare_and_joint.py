"""compare_models ranks by AIC and never raises for one bad model; fit_joint shares parameters."""

import json

import numpy as np
import pytest

from worker.models import compare_models, fit_joint, slim_tube, with_t_variants

X = np.linspace(0.0, 250.0, 150)
Y = slim_tube(X, 0.17, 5.0, 100.0) + np.random.default_rng(4).normal(0.0, 0.01, X.size)


def test_comparison_ranks_by_aic_with_weights_and_keeps_failed_rows():
    specs = ["slim_tube", "long_tube", "cake_filtration", "civan_power_law",
             {"model": "slim_tube", "label": "bad", "fixed": {"nope": 1.0}},
             "wang_civan"]  # no conditions: invalid, with the reason
    result = compare_models(specs, X, Y)
    rows = {r.label: r for r in result.rows}
    assert [r.label for r in result.rows] == ["slim_tube", "long_tube", "cake_filtration",
                                             "civan_power_law", "bad", "wang_civan"]
    assert result.best.label == "slim_tube" and rows["slim_tube"].delta_aic == 0.0
    assert rows["bad"].status == "invalid" and "nope" in rows["bad"].message
    assert rows["wang_civan"].status == "invalid" and "needs" in rows["wang_civan"].message
    ranked = result.ranked
    assert [r.rank for r in ranked] == [1, 2, 3, 4]
    aics = [r.aic for r in ranked]
    assert aics == sorted(aics)
    assert sum(r.akaike_weight for r in ranked) == pytest.approx(1.0)
    for r in ranked:
        assert r.delta_aic == pytest.approx(r.aic - aics[0])
    d = result.to_dict()
    json.dumps(d, allow_nan=False)
    assert set(d) == {"criterion", "x_unit", "n_points", "loss", "error_model", "best", "rows"}
    assert set(d["rows"][0]) == {"label", "model", "status", "message", "rank", "aic", "aicc",
                                 "bic", "delta_aic", "akaike_weight", "rmse", "n_free", "fit",
                                 "T_mode"}
    assert d["rows"][4]["fit"] is None and d["rows"][4]["rank"] is None


LAG_MODELS = ["slim_tube", "long_tube", "civan_power_law", "single_cell", "cake_filtration"]


def _lagging_front():
    """(21) against pore volumes injected, with a front that needs two pore volumes."""
    x = np.linspace(0.0, 5.0, 200)
    noise = 1.0 + 0.01 * np.random.default_rng(0).standard_normal(x.size)
    return x, slim_tube(x, 0.17, 0.5, 2.0) * noise


def test_t_fixed_at_one_pore_volume_hides_the_paper_model_and_both_variants_show_it():
    """Measured: T fixed at 1 PV ranks Civan's power law first (slim tube ~114 behind);
    T fixed and free side by side rank the slim tube with T free first by ~890."""
    x, y = _lagging_front()
    fixed = compare_models(with_t_variants(LAG_MODELS, 1.0, "fixed"), x, y, x_unit="PV",
                           error_model="relative")
    assert fixed.best.label == "civan_power_law"
    assert fixed.row("slim_tube").delta_aic > 50
    both = compare_models(with_t_variants(LAG_MODELS, 1.0, "both"), x, y, x_unit="PV",
                          error_model="relative")
    labels = [r.label for r in both.rows]
    assert labels[:4] == ["slim_tube (T fixed)", "slim_tube (T free)", "long_tube (T fixed)",
                          "long_tube (T free)"]
    assert "civan_power_law" in labels and "civan_power_law (T fixed)" not in labels
    assert both.best.label == "slim_tube (T free)" and both.best.t_mode == "free"
    assert both.row("civan_power_law").delta_aic > 100
    fitted_t = both.best.fit.to_dict()
    T = next(p for p in fitted_t["parameters"] if p["name"] == "T")
    assert abs(T["value"] - 2.0) < 0.05 and not T["fixed"]
    assert both.row("slim_tube (T fixed)").t_mode == "fixed"
    assert both.to_dict()["rows"][1]["T_mode"] == "free"
    assert both.row("civan_power_law").t_mode is None


def test_t_variants_keep_a_spec_that_fixes_t_and_reject_an_unknown_mode():
    specs = with_t_variants([{"model": "slim_tube", "label": "mine", "fixed": {"T": 3.0}},
                             "single_cell"], 1.0)
    assert [(s["label"], s["T_mode"], s.get("fixed", {}).get("T")) for s in specs] == [
        ("mine", "fixed", 3.0), ("single_cell", None, None)]
    assert [s["T_mode"] for s in with_t_variants(["slim_tube"], None)] == ["free"]
    one = with_t_variants(["slim_tube"], 2.5, "fixed")
    assert one[0]["label"] == "slim_tube" and one[0]["fixed"]["T"] == 2.5
    with pytest.raises(ValueError, match="T mode"):
        with_t_variants(["slim_tube"], 1.0, "sometimes")


def test_comparison_rejects_a_malformed_spec_list():
    with pytest.raises(ValueError, match="duplicate"):
        compare_models(["slim_tube", "slim_tube"], X, Y)
    with pytest.raises(ValueError, match="list"):
        compare_models("slim_tube", X, Y)
    with pytest.raises(ValueError, match="unknown keys"):
        compare_models([{"model": "slim_tube", "oops": 1}], X, Y)


def _runs(seed0=0, sigma=0.01):
    x = np.linspace(0.0, 300.0, 120)
    out = []
    for i, (k, T) in enumerate([(0.2, 80.0), (0.35, 120.0), (0.5, 150.0)]):
        y = slim_tube(x, k, 6.0, T) + np.random.default_rng(seed0 + i).normal(0, sigma, x.size)
        out.append({"x": x, "y": y, "label": f"run{i}"})
    return out


def test_joint_fit_shares_tau_and_keeps_the_rest_per_dataset():
    result = fit_joint("slim_tube", _runs(), shared=["tau"])
    assert result.success and result.shared_names == ("tau",)
    (tau,) = result.shared
    assert tau.identifiable and tau.ci95_low < 6.0 < tau.ci95_high
    truths = [(0.2, 80.0), (0.35, 120.0), (0.5, 150.0)]
    for d, (k, T) in zip(result.datasets, truths):
        assert d.values["tau"] == tau.value
        est = {p.name: p for p in d.parameters}
        assert est["k_fin_ratio"].ci95_low < k < est["k_fin_ratio"].ci95_high
        assert abs(est["T"].value - T) < 4 * est["T"].stderr
    assert result.n_free == 1 + 2 * 3 and result.n_points == 360
    assert result.correlation_names[:2] == ["tau", "k_fin_ratio[run0]"]
    d = result.to_dict()
    json.dumps(d, allow_nan=False)
    assert {"shared", "datasets", "shared_names", "correlation", "aic", "bic"} <= set(d)
    assert d["datasets"][0]["parameters"][1]["shared"] is True


def test_joint_interval_coverage_of_the_shared_parameter():
    # 20 seeds at 2 % noise: the shared tau inside its 95 % interval in >= 17.
    inside = 0
    for seed in range(20):
        result = fit_joint("slim_tube", _runs(seed0=10 * seed, sigma=0.02), shared=["tau"])
        (tau,) = result.shared
        inside += tau.ci95_low <= 6.0 <= tau.ci95_high
    assert inside >= 17, inside


def test_joint_fit_rejects_bad_input():
    with pytest.raises(ValueError, match="not a free parameter"):
        fit_joint("slim_tube", _runs(), shared=["alpha"])
    with pytest.raises(ValueError, match="at least two"):
        fit_joint("slim_tube", _runs()[:1], shared=["tau"])
    with pytest.raises(ValueError, match="needs"):
        fit_joint("deep_bed_filtration", _runs(), shared=["lam"], x_unit="PV")
