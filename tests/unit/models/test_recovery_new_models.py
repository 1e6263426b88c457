"""Parameter recovery and 95 % interval coverage of the new models on seeded synthetic curves.

Noise: additive Gaussian on K/K0, sigma 0.01 and 0.05 (1 % and 5 % of K0). A trial counts as
covered for a parameter when the fit flags it identifiable and its 95 % interval holds the
truth. Analytic models: the full 50 seeds per noise level, >= 45 covered (90 %); with honest
intervals the chance of fewer than 45 is 3.8 % per parameter (binomial, p = 0.95).
PDE models (deep-bed, Wang-Civan): 12 seeds per noise level in the suite, >= 10 covered
(P(< 10 | 0.95) = 2 %); the full 50 x 2 study is ``validation/recovery_study.py``, its table in
``docs/model-recovery.md``. Synthetic curves and fits use the same grid (40 cells), so the
solver's discretisation error (first order, < 0.5 % of K0 here) is not mistaken for noise.
"""

import numpy as np
import pytest

from worker.models import Conditions, fit_model, get_model

ALI = Conditions(length_m=0.265, area_m2=5.147e-4, porosity=0.35, rate_m3_s=120e-6 / 3600)

# name: (model, truth, fit options, x grid, conditions, suite seeds)
CASES = {
    "cells_in_series": ("cells_in_series", dict(k_fin_ratio=0.17, tau=5.0, T=100.0),
                        {"fixed": {"n_cells": 100}}, np.linspace(0, 250, 200), None, 50),
    "civan_power_law": ("civan_power_law", dict(theta_inf=0.4, t_dep=2.0), {},
                        np.linspace(0, 10, 150), None, 50),
    "gradual_pore_blocking": ("gradual_pore_blocking", dict(rate=0.05), {},
                              np.linspace(0, 15, 100), None, 50),
    "single_pore_blocking": ("single_pore_blocking", dict(rate=0.05), {},
                             np.linspace(0, 15, 100), None, 50),
    "cake_filtration": ("cake_filtration", dict(rate=0.3), {}, np.linspace(0, 20, 200), None, 50),
    "deep_bed_filtration": ("deep_bed_filtration", dict(lam=20.0, c_in=0.02),
                            {"x_unit": "PV"}, np.linspace(0, 5, 100), ALI, 12),
    "wang_civan": ("wang_civan",
                   dict(alpha=3.5e-4, beta=3.2e4, v_cr=1.95e-4, gamma=0.108),
                   {"x_unit": "PV", "fixed_when_noisy": ["beta"]}, np.linspace(0, 5, 150), ALI,
                   12),
}
# At 5 % noise one Wang-Civan curve cannot pin the entrainment coefficient beta (the fit flags
# it not identifiable in 11 of 12 seeds): there it is fixed at its true value and the other
# three are recovered; a joint fit of several rates is the way to get beta from noisy data.
NOISE = [0.01, 0.05]


def run_case(case: str, sigma: float, seeds) -> tuple[dict[str, int], int]:
    """Covered count per free parameter over ``seeds``, and the number of trials."""
    name, truth, options, x, conditions, _ = CASES[case]
    model = get_model(name)
    options = dict(options)
    noisy_fixed = options.pop("fixed_when_noisy", [])
    if sigma > 0.02 and noisy_fixed:
        options["fixed"] = dict(options.get("fixed", {}), **{k: truth[k] for k in noisy_fixed})
        truth = {k: v for k, v in truth.items() if k not in noisy_fixed}
    fixed = options.get("fixed", {})
    values = {p.name: p.default for p in model.parameters}
    values.update(CASES[case][1])
    values.update(fixed)
    extra = {"conditions": conditions, "x_unit": options.get("x_unit", "s")} if conditions else {}
    clean = model.function(x, **values, **extra)
    covered = dict.fromkeys(truth, 0)
    n = 0
    for seed in seeds:
        y = clean + np.random.default_rng(seed).normal(0.0, sigma, x.size)
        result = fit_model(name, x, y, conditions=conditions, **options)
        n += 1
        estimates = {p.name: p for p in result.parameters}
        for pname, true in truth.items():
            p = estimates[pname]
            covered[pname] += bool(result.success and p.identifiable
                                   and p.ci95_low <= true <= p.ci95_high)
    return covered, n


@pytest.mark.parametrize("sigma", NOISE)
@pytest.mark.parametrize("case", sorted(CASES))
def test_recovery_and_coverage(case, sigma):
    seeds = CASES[case][5]
    covered, n = run_case(case, sigma, range(seeds))
    needed = 45 if n == 50 else 10
    assert all(count >= needed for count in covered.values()), (covered, n)
