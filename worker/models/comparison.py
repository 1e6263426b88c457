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

The front transit time ``T`` of (21), (22) and (16): fixed at one pore volume injected it
hides the paper's model whenever the front lags (a curve made by (21) with ``T`` = 2 PV is
ranked below the Civan power law with ``T`` fixed at 1 PV, and first with ``T`` free).
:func:`with_t_variants` turns each spec of a model with ``T`` into a "T fixed" and a "T free"
row, labelled, so that both are ranked side by side; a spec that fixes ``T`` itself stays one
row. Each row reports its ``T_mode`` ("fixed", "free", or ``None`` for models without ``T``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from worker.models.fitting import FitResult, fit_model
from worker.models.fitting.result import json_float
from worker.models.registry import get_model

_SPEC_KEYS = {"model", "label", "fixed", "free", "initial", "bounds", "interval_method",
              "T_mode"}
T_MODES = ("fixed", "free", "both")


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
    t_mode: str | None = None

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
            "aic": json_float(self.aic),
            "aicc": json_float(self.aicc),
            "bic": None if fit is None else json_float(fit.bic),
            "delta_aic": json_float(self.delta_aic),
            "akaike_weight": json_float(self.akaike_weight),
            "rmse": None if fit is None else json_float(fit.rmse),
            "n_free": None if fit is None else int(fit.n_free),
            "fit": None if fit is None else fit.to_dict(),
            "T_mode": self.t_mode,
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
        ranked = [(r.rank, r) for r in self.rows if r.rank is not None]
        return [r for _rank, r in sorted(ranked, key=lambda pair: pair[0])]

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
        t_mode = spec.get("T_mode")
        try:
            fit = fit_model(spec["model"], x, y, x_unit=x_unit, loss=loss,
                            error_model=error_model, weights=weights, f_scale=f_scale,
                            curve_points=curve_points, conditions=conditions, **options)
        except ValueError as exc:
            rows.append(ComparisonRow(spec["label"], str(spec["model"]), "invalid", str(exc), None,
                                      t_mode=t_mode))
            continue
        except Exception as exc:  # noqa: BLE001 - a comparison reports, never raises
            rows.append(ComparisonRow(spec["label"], str(spec["model"]), "failed",
                                      f"{type(exc).__name__}: {exc}", None, t_mode=t_mode))
            continue
        if not math.isfinite(fit.aic) or not np.all(np.isfinite(fit.residuals)):
            status = "failed"
        elif not fit.success:
            status = "not_converged"
        else:
            status = "ok"
        rows.append(ComparisonRow(spec["label"], fit.model, status, fit.message, fit,
                                  t_mode=t_mode))
    _rank(rows)
    n_points = int(xs.size) if xs.ndim == 1 else 0
    return ComparisonResult(x_unit, n_points, loss, error_model, rows)


def with_t_variants(specs: Iterable[str | Mapping[str, Any]], transit_time: float | None,
                    mode: str = "both") -> list[dict[str, Any]]:
    """Specs with the front transit time ``T`` set for every model that has one.

    ``mode="fixed"``: ``T`` held at ``transit_time`` (the experiment's time at one pore volume
    injected, or 1 PV); ``"free"``: fitted from ``transit_time``; ``"both"``: two rows per such
    model, labelled ``"<label> (T fixed)"`` and ``"<label> (T free)"``. A spec that fixes ``T``
    itself, or a model without ``T``, gives one row as it is. ``transit_time=None`` (unknown)
    leaves ``T`` to the model's default (fitted): one row, ``T_mode`` "free".
    """
    if mode not in T_MODES:
        raise ValueError(f"T mode must be one of {list(T_MODES)}, got {mode!r}")
    out: list[dict[str, Any]] = []
    for i, spec in enumerate(_as_list(specs)):
        parsed = _parse_spec(spec, i)
        try:
            has_t = "T" in get_model(parsed["model"]).parameter_names
        except KeyError:
            has_t = False
        if not has_t or "T" in dict(parsed.get("fixed") or {}):
            parsed.setdefault("T_mode", "fixed" if has_t else None)
            out.append(parsed)
            continue
        if transit_time is None:
            out.append({**parsed, "T_mode": "free"})
            continue
        modes = ("fixed", "free") if mode == "both" else (mode,)
        for m in modes:
            variant = {**parsed, "fixed": dict(parsed.get("fixed") or {}),
                       "initial": dict(parsed.get("initial") or {}), "T_mode": m}
            if m == "fixed":
                variant["fixed"]["T"] = float(transit_time)
            else:
                variant["initial"].setdefault("T", float(transit_time))
            if mode == "both":
                variant["label"] = f"{parsed['label']} (T {m})"
            out.append(variant)
    return out


def _rank(rows: list[ComparisonRow]) -> None:
    ok = [r for r in rows if r.status == "ok"]
    if not ok:
        return
    aic = {id(r): r.aic for r in ok}
    assert all(a is not None for a in aic.values()), "a row fitted 'ok' has a finite AIC"
    best = min(a for a in aic.values() if a is not None)
    delta = {key: a - best for key, a in aic.items() if a is not None}
    total = sum(math.exp(-0.5 * d) for d in delta.values())
    for rank, r in enumerate(sorted(ok, key=lambda r: delta[id(r)]), start=1):
        r.delta_aic = delta[id(r)]
        r.rank = rank
        r.akaike_weight = math.exp(-0.5 * delta[id(r)]) / total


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
