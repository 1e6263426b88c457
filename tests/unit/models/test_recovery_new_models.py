"""Parameter recovery and 95 % interval coverage of the new models on seeded synthetic curves.

Noise: additive Gaussian on K/K0, sigma 0.01 and 0.05 (1 % and 5 % of K0), every parameter of
the model's default set free at both levels. A trial counts as covered for a parameter when the
fit converges, reports an interval for it and that interval holds the truth; a profile interval
open on one side (the data do not bound it there, ``ci95_*_bounded`` False) runs to the
parameter's bound, and is counted as the honest interval it is (how many were open is reported).
Analytic models (Wald intervals): the full 50 seeds per noise level, >= 45 covered (90 %); with
honest intervals the chance of fewer than 45 is 3.8 % per parameter (binomial, p = 0.95).
PDE models (deep-bed, Wang-Civan; profile intervals): 12 seeds per noise level in the suite,
>= 10 covered (P(< 10 | 0.95) = 2 %); the full 50 x 2 study is
``validation/recovery_study.py``, its table in ``docs/model-recovery.md``. Synthetic curves and
fits use the same grid (40 cells), so the solver's discretisation error (first order, < 0.5 %
of K0 here) is not mistaken for noise.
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
                   {"x_unit": "PV"}, np.linspace(0, 5, 150), ALI, 12),
}
NOISE = [0.01, 0.05]


def covers(p, true: float) -> bool:
    """Whether a parameter estimate reports an interval and it holds ``true`` (open sides too)."""
    if p.interval_method is None:
        return False
    return ((p.ci95_low is None or p.ci95_low <= true)
            and (p.ci95_high is None or true <= p.ci95_high))


def run_case(case: str, sigma: float, seeds) -> tuple[dict[str, int], dict[str, int], int]:
    """Covered and open-interval counts per free parameter over ``seeds``; number of trials."""
    name, truth, options, x, conditions, _ = CASES[case]
    model = get_model(name)
    fixed = options.get("fixed", {})
    values = {p.name: p.default for p in model.parameters}
    values.update(truth)
    values.update(fixed)
    extra = {"conditions": conditions, "x_unit": options.get("x_unit", "s")} if conditions else {}
    clean = model.function(x, **values, **extra)
    covered = dict.fromkeys(truth, 0)
    open_sided = dict.fromkeys(truth, 0)
    n = 0
    for seed in seeds:
        y = clean + np.random.default_rng(seed).normal(0.0, sigma, x.size)
        result = fit_model(name, x, y, conditions=conditions, **options)
        n += 1
        estimates = {p.name: p for p in result.parameters}
        for pname, true in truth.items():
            p = estimates[pname]
            covered[pname] += bool(result.success and covers(p, true))
            open_sided[pname] += p.ci95_low_bounded is False or p.ci95_high_bounded is False
    return covered, open_sided, n


@pytest.mark.parametrize("sigma", NOISE)
@pytest.mark.parametrize("case", sorted(CASES))
def test_recovery_and_coverage(case, sigma):
    seeds = CASES[case][5]
    covered, _, n = run_case(case, sigma, range(seeds))
    needed = 45 if n == 50 else 10
    assert all(count >= needed for count in covered.values()), (covered, n)
