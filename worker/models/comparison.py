"""Fit several models to one curve and rank them by AIC (delta-AIC and Akaike weights).

A spec is a model name or a mapping ``{"model": name, "label": ..., "fixed": ..., "free": ...,
"initial": ..., "bounds": ...}``. Every model is fitted to the same ``x, y`` with the same
loss, error model and weights, so their AICs are comparable. A model whose options are invalid,
whose conditions are missing or whose fit breaks down still gets a row, with its status
("invalid" or "failed") and the reason, never an exception; only fits with ``status == "ok"``
(converged, finite AIC) are ranked.

``delta_aic = AIC - min AIC``; Akaike weight ``w_i = exp(-delta_i/2) / sum_j exp(-delta_j/2)``.
AICc (``AIC + 2k(k+1)/(n-k-1)``, ``None`` when ``n <= k + 1``) is reported beside it, since
digitized curves are short.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from worker.models.fitting import FitResult, _json_float, fit_model

_SPEC_KEYS = {"model", "label", "fixed", "free", "initial", "bounds", "interval_method"}


@dataclass
class ComparisonRow:
    label: str
    model: str
    status: str  # "ok", "not_converged", "failed", "invalid"
    message: str
    fit: FitResult | None
    rank: int | None = None
    delta_aic: float | None = None
    akaike_weight: float | None = None

    @property
    def aic(self) -> float | None:
        return None if self.fit is None else _finite(self.fit.aic)

    @property
    def aicc(self) -> float | None:
        if self.fit is None or self.aic is None:
            return None
        n, k = self.fit.n_points, self.fit.n_free
        return None if n <= k + 1 else self.aic + 2.0 * k * (k + 1) / (n - k - 1)

    def to_dict(self) -> dict[str, Any]:
        fit = self.fit
        return {
            "label": self.label,
            "model": self.model,
            "status": self.status,
            "message": self.message,
            "rank": self.rank,
            "aic": _json_float(self.aic),
            "aicc": _json_float(self.aicc),
            "bic": None if fit is None else _json_float(fit.bic),
            "delta_aic": _json_float(self.delta_aic),
            "akaike_weight": _json_float(self.akaike_weight),
            "rmse": None if fit is None else _json_float(fit.rmse),
            "n_free": None if fit is None else int(fit.n_free),
            "fit": None if fit is None else fit.to_dict(),
        }


@dataclass
class ComparisonResult:
    x_unit: str
    n_points: int
    loss: str
    error_model: str
    rows: list[ComparisonRow]

    @property
    def ranked(self) -> list[ComparisonRow]:
        return sorted((r for r in self.rows if r.rank is not None), key=lambda r: r.rank)

    @property
    def best(self) -> ComparisonRow | None:
        ranked = self.ranked
        return ranked[0] if ranked else None

    def row(self, label: str) -> ComparisonRow:
        for r in self.rows:
            if r.label == label:
                return r
        raise KeyError(label)

    def to_dict(self) -> dict[str, Any]:
        best = self.best
        return {
            "criterion": "aic",
            "x_unit": self.x_unit,
            "n_points": int(self.n_points),
            "loss": self.loss,
            "error_model": self.error_model,
            "best": None if best is None else best.label,
            "rows": [r.to_dict() for r in self.rows],
        }


def compare_models(
    specs: Iterable[str | Mapping[str, Any]],
    x: Any,
    y: Any,
    *,
    x_unit: str = "s",
    loss: str = "linear",
    error_model: str = "absolute",
    weights: Any = None,
    f_scale: float | None = None,
    curve_points: int = 400,
    conditions: Any = None,
) -> ComparisonResult:
    """Fit each spec to ``(x, y)`` and rank the converged fits by AIC (module docstring).

    Options common to all fits (``x_unit``, ``loss``, ``error_model``, ``weights``,
    ``f_scale``, ``curve_points``, ``conditions``) are those of ``fit_model``. Labels default to
    the model name and must be unique. Raises ``ValueError`` only for a malformed spec list
    (not a list, a spec without a model, duplicate labels) or invalid common data.
    """
    parsed = [_parse_spec(spec, i) for i, spec in enumerate(_as_list(specs))]
    labels = [p["label"] for p in parsed]
    duplicates = sorted({label for label in labels if labels.count(label) > 1})
    if duplicates:
        raise ValueError(f"specs: duplicate labels {duplicates}; give each spec a 'label'")
    xs = np.asarray(x, dtype=float)
    rows = []
    for spec in parsed:
        options = {k: spec[k] for k in ("fixed", "free", "initial", "bounds", "interval_method")
                   if k in spec}
        try:
            fit = fit_model(spec["model"], x, y, x_unit=x_unit, loss=loss,
                            error_model=error_model, weights=weights, f_scale=f_scale,
                            curve_points=curve_points, conditions=conditions, **options)
        except ValueError as exc:
            rows.append(ComparisonRow(spec["label"], str(spec["model"]), "invalid", str(exc), None))
            continue
        except Exception as exc:  # noqa: BLE001 - a comparison reports, never raises
            rows.append(ComparisonRow(spec["label"], str(spec["model"]), "failed",
                                      f"{type(exc).__name__}: {exc}", None))
            continue
        if not math.isfinite(fit.aic) or not np.all(np.isfinite(fit.residuals)):
            status = "failed"
        elif not fit.success:
            status = "not_converged"
        else:
            status = "ok"
        rows.append(ComparisonRow(spec["label"], fit.model, status, fit.message, fit))
    _rank(rows)
    n_points = int(xs.size) if xs.ndim == 1 else 0
    return ComparisonResult(x_unit, n_points, loss, error_model, rows)


def _rank(rows: list[ComparisonRow]) -> None:
    ok = [r for r in rows if r.status == "ok"]
    if not ok:
        return
    best = min(r.aic for r in ok)
    for r in ok:
        r.delta_aic = r.aic - best
    total = sum(math.exp(-0.5 * r.delta_aic) for r in ok)
    for rank, r in enumerate(sorted(ok, key=lambda r: r.aic), start=1):
        r.rank = rank
        r.akaike_weight = math.exp(-0.5 * r.delta_aic) / total


def _as_list(specs: Any) -> list:
    if isinstance(specs, (str, bytes, Mapping)) or not isinstance(specs, Iterable):
        raise ValueError("specs must be a list of model names or spec mappings")
    specs = list(specs)
    if not specs:
        raise ValueError("specs: give at least one model")
    return specs


def _parse_spec(spec: Any, index: int) -> dict[str, Any]:
    if isinstance(spec, str):
        return {"model": spec, "label": spec}
    if not isinstance(spec, Mapping) or "model" not in spec:
        raise ValueError(f"specs[{index}] must be a model name or a mapping with a 'model'")
    unknown = sorted(set(spec) - _SPEC_KEYS)
    if unknown:
        raise ValueError(f"specs[{index}]: unknown keys {unknown}; allowed {sorted(_SPEC_KEYS)}")
    parsed = dict(spec)
    parsed.setdefault("label", str(spec["model"]))
    return parsed


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
