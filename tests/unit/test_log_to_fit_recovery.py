"""Parameter recovery through the whole numeric path: a noisy synthetic log is parsed,
its permeability derived, and model (21) fitted, as the upload and the fit job do."""

from __future__ import annotations

import numpy as np
import pytest

from backend.ingest.pipeline import ingest
from tests.synthetic import metadata_for, slim_tube_log
from worker.models import fit_model

SEEDS = range(100)


def _fit(seed: int, noise: float, give_k0: bool):
    raw, truth = slim_tube_log(noise=noise, seed=seed)
    meta = metadata_for(truth) | ({"k0_m2": truth.k0_m2} if give_k0 else {})
    result = ingest(raw, meta)
    # Relative errors: the noise is on dP, so it is proportional to K/K0 (as the API default).
    fit = fit_model("slim_tube", result.parsed.time_s, result.derived.k_over_k0,
                    error_model="relative")
    return truth, {p.name: p for p in fit.parameters}


@pytest.mark.parametrize("noise", [0.01, 0.05])
def test_truth_inside_95_percent_intervals_with_known_k0(noise: float) -> None:
    # dP noise of 1 % / 5 % (relative, Gaussian) on 300 points; K0 given, so K/K0 carries
    # no common scale error and the intervals can be checked for coverage: 100 seeds, each
    # parameter's truth inside its 95 % interval in at least 89 (P(< 89 | 0.95) ~ 0.4 %).
    # Seen: 92-96. ln(1 + e) is biased by e^2/2, which costs k_fin_ratio a few points.
    inside = {"k_fin_ratio": 0, "tau": 0, "T": 0}
    for seed in SEEDS:
        truth, params = _fit(seed, noise, give_k0=True)
        for name, true_value in (("k_fin_ratio", truth.k_fin_ratio), ("tau", truth.tau_s),
                                 ("T", truth.T_s)):
            p = params[name]
            assert p.identifiable, (seed, name)
            inside[name] += p.ci95_low <= true_value <= p.ci95_high
    assert all(count >= 89 for count in inside.values()), inside


def test_recovery_with_baseline_k0_is_within_the_baseline_error() -> None:
    # K0 from the first three points (the default baseline) carries ~1 %/sqrt(3) error that
    # scales every K/K0 alike; the fitted K_fin/K_init then moves with it. Estimates stay
    # within 3 % (k_fin_ratio, T) and 10 % (tau) at 1 % noise.
    for seed in range(5):
        truth, params = _fit(seed, 0.01, give_k0=False)
        assert params["k_fin_ratio"].value == pytest.approx(truth.k_fin_ratio, rel=0.03)
        assert params["T"].value == pytest.approx(truth.T_s, rel=0.03)
        assert params["tau"].value == pytest.approx(truth.tau_s, rel=0.10)


def test_noise_free_log_recovers_parameters_to_rounding() -> None:
    truth, params = _fit(0, 0.0, give_k0=False)
    # The default baseline (first three points) already sits 3e-4 below K/K0 = 1, because
    # (21) starts to fall at t = 0: estimates agree to 1e-3.
    assert params["k_fin_ratio"].value == pytest.approx(truth.k_fin_ratio, rel=1e-3)
    assert params["tau"].value == pytest.approx(truth.tau_s, rel=1e-3)
    assert params["T"].value == pytest.approx(truth.T_s, rel=1e-3)
    assert np.isfinite(params["T"].stderr)
