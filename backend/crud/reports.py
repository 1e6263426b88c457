"""Typed reads of stored reports: a fit's (``FitResult.to_dict()``, a run's cell fit
included), a model comparison's ranking rows, a joint fit's per-dataset parameters.

Routes and the calibration read reports through these, not by picking the dicts apart.
"""

from __future__ import annotations

from typing import Any

from worker.models.prediction import CellFit

Report = dict[str, Any]
#: A parameter's estimate: ``value``, ``ci95_low``, ``ci95_high``, ``stderr`` (None if unknown).
Estimate = dict[str, float | None]
ESTIMATE_KEYS = ("value", "ci95_low", "ci95_high", "stderr")


def parameter_rows(report: Report) -> list[dict[str, Any]]:
    """A fit report's parameter table, one dict per parameter (name, value, interval, ...)."""
    return list(report.get("parameters", []))


def parameters_by_name(report: Report) -> dict[str, dict[str, Any]]:
    """A fit report's parameters keyed by name."""
    return {p["name"]: p for p in parameter_rows(report)}


def parameter_value(report: Report, name: str, default: float | None = None) -> float | None:
    """The value of parameter ``name``; ``default`` when the report has no such parameter."""
    row = parameters_by_name(report).get(name)
    return default if row is None else row.get("value")


def estimate(report: Report, name: str) -> Estimate:
    """Value, interval and standard error of ``name`` (all None when the report lacks it)."""
    row = parameters_by_name(report).get(name, {})
    return {k: row.get(k) for k in ESTIMATE_KEYS}


def cell_fit(report: Report) -> CellFit:
    """What the slim-tube model (21) takes from a run's single-cell fit (alpha 3 if absent);
    KeyError when the report has no K_fin/K_init or tau (a failed fit's report)."""
    k_fin, tau = parameter_value(report, "k_fin_ratio"), parameter_value(report, "tau")
    if k_fin is None or tau is None:
        raise KeyError("the cell fit reports no K_fin/K_init or no tau")
    return CellFit(k_fin_ratio=float(k_fin), tau=float(tau),
                   alpha=float(parameter_value(report, "alpha", 3.0)))  # type: ignore[arg-type]


def ranking_rows(report: Report) -> list[dict[str, Any]]:
    """A comparison's rows, best rank first, unranked (failed) models last."""
    return sorted(report["rows"], key=lambda r: (r.get("rank") is None, r.get("rank") or 0))


def dataset_parameters(report: Report) -> list[tuple[str, list[dict[str, Any]]]]:
    """A joint fit's ``(dataset label, parameter table)`` per experiment."""
    return [(d["label"], d["parameters"]) for d in report["datasets"]]
