"""Parameter recovery and confidence-interval coverage on synthetic curves with known truth.

Noise is additive Gaussian on K/K_init with sigma 0.01 and 0.05 (1 % and 5 % of K_init, absolute).
Each case uses 20 fixed seeds: every estimate within 4 standard errors of the truth, and the truth
inside the 95 % CI in at least 17 of 20 seeds (85 %). With honest intervals a parameter misses
that with probability about 1.6 %; intervals that are too narrow fail it.
"""

import numpy as np
import pytest

from worker.models import fit_model, get_model

SEEDS = range(20)
NOISE_LEVELS = [0.01, 0.05]

CASES = {
    "slim_tube_T_free": ("slim_tube", dict(k_fin_ratio=0.17, tau=5.0, T=100.0), {}, 250.0, 200),
    "slim_tube_T_fixed": (
        "slim_tube", dict(k_fin_ratio=0.17, tau=5.0, T=100.0), {"fixed": {"T": 100.0}}, 250.0, 200,
    ),
    "slim_tube_pore_volumes": (
        "slim_tube", dict(k_fin_ratio=0.3, tau=0.2, T=1.0), {"x_unit": "PV"}, 3.0, 150,
    ),
    "long_tube": ("long_tube", dict(k_fin_ratio=0.17, T=100.0), {}, 250.0, 200),
    "single_cell": ("single_cell", dict(k_fin_ratio=0.17, tau=5.0), {}, 15.0, 100),
}


@pytest.mark.parametrize("sigma", NOISE_LEVELS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_recovery_and_ci_coverage(case, sigma):
    name, truth, options, x_max, n = CASES[case]
    x = np.linspace(0.0, x_max, n)
    clean = get_model(name).function(x, **truth)
    fixed = options.get("fixed", {})
    free_truth = {k: v for k, v in truth.items() if k not in fixed}
    covered = dict.fromkeys(free_truth, 0)
    for seed in SEEDS:
        y = clean + np.random.default_rng(seed).normal(0.0, sigma, n)
        result = fit_model(name, x, y, **options)
        assert result.success, result.message
        estimates = {p.name: p for p in result.parameters}
        for pname, true_value in free_truth.items():
            p = estimates[pname]
            assert p.identifiable, (seed, p)
            assert abs(p.value - true_value) < 4 * p.stderr, (seed, p)
            covered[pname] += p.ci95_low <= true_value <= p.ci95_high
        assert estimates.get("T") is None or estimates["T"].fixed == ("T" in fixed)
    assert all(count >= 17 for count in covered.values()), covered


def test_time_like_parameters_carry_the_x_unit():
    x = np.linspace(0.0, 3.0, 120)
    y = get_model("slim_tube").function(x, k_fin_ratio=0.3, tau=0.2, T=1.0)
    result = fit_model("slim_tube", x, y, x_unit="PV", fixed={"T": 1.0})
    units = {p.name: p.unit for p in result.parameters}
    assert units == {"k_fin_ratio": "1", "tau": "PV", "T": "PV", "alpha": "1", "t_onset": "PV"}
    assert result.values["T"] == 1.0 and result.values["tau"] == pytest.approx(0.2, rel=1e-6)


SHIFTED = dict(k_fin_ratio=0.17, tau=8.0, T=100.0, alpha=2.0, t_onset=10.0)


def _shifted_curve():
    x = np.linspace(-20.0, 250.0, 600)
    noise = np.random.default_rng(3).normal(0.0, 0.002, x.size)
    return x, get_model("slim_tube").function(x, **SHIFTED) + noise


@pytest.mark.parametrize("extra", ["alpha", "t_onset"])
def test_alpha_or_onset_can_be_freed_on_request(extra):
    x, y = _shifted_curve()
    fixed = {name: SHIFTED[name] for name in ("alpha", "t_onset") if name != extra}
    result = fit_model("slim_tube", x, y, free=[extra], fixed=fixed)
    assert result.n_free == 4
    for p in result.parameters:
        if p.name in fixed:
            assert p.fixed
            continue
        assert p.identifiable, p
        assert abs(p.value - SHIFTED[p.name]) < 4 * p.stderr, p


def test_alpha_tau_and_onset_together_are_flagged_degenerate():
    # (15) and (21) see alpha, tau and t_onset only through 2 alpha/tau and
    # alpha (1 + 2 t_onset/tau): one exact null direction, whatever the data.
    x, y = _shifted_curve()
    result = fit_model("slim_tube", x, y, free=["alpha", "t_onset"])
    flags = {p.name: p.identifiable for p in result.parameters}
    assert flags == {"k_fin_ratio": True, "tau": False, "T": True, "alpha": False, "t_onset": False}
    assert result.values["T"] == pytest.approx(100.0, rel=1e-2)


def test_weights_downweight_noisy_points():
    x = np.linspace(0.0, 250.0, 300)
    sigma = np.where(x > 150.0, 0.2, 0.005)
    clean = get_model("slim_tube").function(x, k_fin_ratio=0.17, tau=5.0, T=100.0)
    y = clean + np.random.default_rng(0).normal(0.0, 1.0, x.size) * sigma
    weighted = fit_model("slim_tube", x, y, weights=1.0 / sigma**2)
    unweighted = fit_model("slim_tube", x, y)
    k_w = next(p for p in weighted.parameters if p.name == "k_fin_ratio")
    k_u = next(p for p in unweighted.parameters if p.name == "k_fin_ratio")
    assert k_w.stderr < k_u.stderr
    assert abs(k_w.value - 0.17) < 4 * k_w.stderr
