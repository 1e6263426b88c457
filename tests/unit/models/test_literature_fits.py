"""Every model on every digitized literature run terminates with a status; Wang-Civan (with
entrainment) beats the monotone models on Ali & Islam's 120 cm3/h run, which falls then
recovers. The report with the per-run winners is ``validation/literature_fits.py``."""

import json
import math

import numpy as np
import pytest

from worker.models import MODELS, compare_models
from worker.models.data import LITERATURE_CSV
from worker.models.literature import load_runs

CSV = LITERATURE_CSV
SPECS = [{"model": name, "free": ["t_onset"]} for name in sorted(MODELS)]
# Wald intervals for the sweep over all runs (profile intervals of the PDE models cost ~5 s a
# fit); the profile intervals get their own termination test on a subset below.
WALD_SPECS = [{**spec, "interval_method": "wald"} for spec in SPECS]
PROFILED = [name for name in sorted(MODELS) if MODELS[name].interval_method == "profile"]
MONOTONE = ["slim_tube", "long_tube", "single_cell", "cells_in_series", "civan_power_law",
            "gradual_pore_blocking", "single_pore_blocking", "cake_filtration",
            "deep_bed_filtration"]


@pytest.fixture(scope="module")
def runs():
    return load_runs(CSV)


def test_runs_are_the_twenty_of_the_readme(runs):
    assert len(runs) == 20
    assert sum(r.first_author.startswith("L. Minssieux") for r in runs) == 6
    assert sum(r.first_author.startswith("M.A. Ali") for r in runs) == 3


def _check_terminates(result):
    d = result.to_dict()
    json.dumps(d, allow_nan=False)  # no NaN anywhere
    for row in result.rows:
        assert row.status in {"ok", "not_converged", "invalid", "failed"}
        assert row.message
        if row.status in {"ok", "not_converged"}:
            assert math.isfinite(row.fit.aic) and np.all(np.isfinite(row.fit.residuals))
            assert np.all(np.isfinite(row.fit.curve_y))


@pytest.mark.timeout(900)
def test_every_model_on_every_run_ends_with_a_status(runs):
    # About 90 s here (the long Minssieux runs take most); no exceptions, no NaN.
    statuses = {}
    for run in runs:
        result = compare_models(WALD_SPECS, run.pvi, run.k_ratio, x_unit="PV",
                                conditions=run.conditions, curve_points=50)
        _check_terminates(result)
        assert len(result.rows) == len(MODELS) and result.best is not None
        for row in result.rows:
            statuses[row.status] = statuses.get(row.status, 0) + 1
    # Only the 5-point Minssieux run is too short for Wang-Civan's 5 free parameters.
    assert statuses.get("invalid", 0) <= 1 and statuses.get("failed", 0) == 0
    assert statuses["ok"] >= 180, statuses


def test_profile_intervals_terminate_on_real_curves(runs):
    """The PDE models' default (profile-likelihood) intervals on the three Ali & Islam runs
    (~5 s a Wang-Civan fit): a status, finite or open (None) bounds, valid JSON."""
    chosen = [r for r in runs if r.first_author.startswith("M.A. Ali")]
    assert PROFILED  # the registry still marks the PDE models for profile intervals
    for run in chosen:
        result = compare_models([{"model": name, "free": ["t_onset"]} for name in PROFILED],
                                run.pvi, run.k_ratio, x_unit="PV", conditions=run.conditions,
                                curve_points=50)
        _check_terminates(result)
        for row in result.rows:
            if row.status == "ok":  # (a profile may fall back to Wald; None: no interval)
                methods = {p["interval_method"] for p in row.fit.to_dict()["parameters"]
                           if not p["fixed"]}
                assert "profile" in methods and methods <= {"profile", "wald", None}, methods


def test_entrainment_beats_monotone_models_on_ali_islam_120(runs):
    (ali,) = [r for r in runs if r.first_author.startswith("M.A. Ali") and r.rate_cm3_h == 120]
    assert np.argmin(ali.k_ratio) < ali.k_ratio.size - 3  # falls, then recovers
    result = compare_models(SPECS, ali.pvi, ali.k_ratio, x_unit="PV", conditions=ali.conditions)
    wc = result.row("wang_civan")
    assert wc.status == "ok" and result.best.label == "wang_civan"
    for name in MONOTONE:
        row = result.row(name)
        assert row.aic is None or row.aic > wc.aic + 10.0, (name, row.aic, wc.aic)
    # Measured: Wang-Civan AIC -74.6 (rmse 0.039) against -55.7 for the best monotone model.
