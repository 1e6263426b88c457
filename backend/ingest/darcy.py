"""Darcy permeability, K/K0, pore volumes injected and quality flags for each logged point.

``K = q mu L / (A dP)`` with dP the measured differential column when the log has one (a
differential transducer beats the difference of two gauges at small dP), else
``p_in - p_out``, else ``p_in - back_pressure_pa``. K is NaN where dP <= 0.

K0 is ``k0_m2`` when given, else the median K of the valid points (finite K, not over the
pressure limit, not a spike) in the baseline window ``[baseline_start_s, baseline_end_s]``
(either bound may be left out), else the median of the first 3 valid points.

Flags (bitmask): PRESSURE_OVER_LIMIT when any pressure of the point, as logged and converted
(gauge or absolute alike: 1 atm is far inside the tolerance of a 28 MPa limit), exceeds
``pressure_limit_pa``; NONPOSITIVE_DP; RATE_CHANGE when the rate differs from the previous
point's by more than 1 %; LOGGING_GAP when the step to this point exceeds 3 times the median
step; MISSING_VALUE when a used cell of the row was a missing-value marker
(:mod:`backend.ingest.missing`): K is NaN there, so K0 and fits leave it out, and a missing
rate is held at the last logged one for pore volumes; SPIKE by the rule of
:mod:`backend.ingest.spikes` (kept and shown, left out of K0 and, unless asked, of fits).

A rate column with steps is split into segments (:mod:`backend.ingest.segments`), each with
its own K0; ``k_over_k0`` keeps the experiment's K0, ``k_over_k0_segment`` each segment's.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from backend.ingest.errors import IngestError
from backend.ingest.metadata import ExperimentMetadata
from backend.ingest.missing import hold_rate
from backend.ingest.parser import ParsedLog
from backend.ingest.segments import Segment, split_segments
from backend.ingest.spikes import find_spikes
from backend.ingest.units import DARCY_M2

PRESSURE_OVER_LIMIT = 1
NONPOSITIVE_DP = 2
RATE_CHANGE = 4
LOGGING_GAP = 8
MISSING_VALUE = 16
SPIKE = 32
FLAG_NAMES: dict[int, str] = {
    PRESSURE_OVER_LIMIT: "pressure_over_limit",
    NONPOSITIVE_DP: "nonpositive_dp",
    RATE_CHANGE: "rate_change",
    LOGGING_GAP: "logging_gap",
    MISSING_VALUE: "missing_value",
    SPIKE: "spike",
}
#: name -> bit, for the API (JSON keys must be strings).
FLAG_BITS: dict[str, int] = {name: bit for bit, name in FLAG_NAMES.items()}
MD_M2 = DARCY_M2 * 1e-3
BASELINE_POINTS = 3
RATE_TOLERANCE = 0.01
GAP_FACTOR = 3.0


@dataclass
class DerivedSummary:
    """One-line description of a derived series (SI plus mD)."""

    k0_m2: float
    k0_md: float
    k0_source: str
    baseline_n_points: int
    final_k_over_k0: float | None
    pvi_end: float
    n_points: int
    n_flagged: dict[str, int]
    duration_s: float
    viscosity_pa_s: float
    viscosity_rule: str
    pore_volume_m3: float
    pore_volume_source: str
    dp_source: str
    rate_source: str
    segments: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN becomes None)."""
        d = asdict(self)
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()}


@dataclass
class DerivedSeries:
    """Per-point arrays (SI, plus lab units ``*_md``, ``*_kpa``, ``*_cm3_h``, ``time_h``)."""

    time_s: np.ndarray
    dp_pa: np.ndarray
    rate_m3_s: np.ndarray
    k_m2: np.ndarray
    k_md: np.ndarray
    k_over_k0: np.ndarray
    pvi: np.ndarray
    flags: np.ndarray
    summary: DerivedSummary
    segment: np.ndarray = field(repr=False)
    k_over_k0_segment: np.ndarray = field(repr=False)
    segments: list[Segment] = field(repr=False, default_factory=list)
    # lab units, computed from the SI arrays by __post_init__
    time_h: np.ndarray = field(init=False, repr=False)
    dp_kpa: np.ndarray = field(init=False, repr=False)
    rate_cm3_h: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.time_h = self.time_s / 3600.0
        self.dp_kpa = self.dp_pa / 1e3
        self.rate_cm3_h = self.rate_m3_s * 3.6e9


def _pressure_drop(parsed: ParsedLog, meta: ExperimentMetadata) -> tuple[np.ndarray, str]:
    if parsed.dp_pa is not None:
        return parsed.dp_pa, "dp column"
    if parsed.p_in_pa is not None and parsed.p_out_pa is not None:
        return parsed.p_in_pa - parsed.p_out_pa, "p_in - p_out"
    if parsed.p_in_pa is not None and meta.back_pressure_pa is not None:
        return parsed.p_in_pa - meta.back_pressure_pa, "p_in - back_pressure_pa"
    raise IngestError(
        "the log has an inlet pressure but no outlet or differential pressure",
        field="back_pressure_pa",
        expected="an outlet pressure or dP column, or back_pressure_pa in the metadata",
    )


def flag_points(
    time_s: np.ndarray,
    dp_pa: np.ndarray,
    rate_m3_s: np.ndarray,
    pressures: list[np.ndarray],
    limit_pa: float,
    missing: np.ndarray | None = None,
) -> np.ndarray:
    """Bitmask per point (see module docstring); ``rate_m3_s`` without gaps (held)."""
    flags = np.zeros(time_s.shape, dtype=np.int64)
    missing = np.zeros(time_s.shape, dtype=bool) if missing is None else missing
    over = np.zeros(time_s.shape, dtype=bool)
    for p in pressures:
        over |= p > limit_pa
    flags[over] |= PRESSURE_OVER_LIMIT
    flags[~(dp_pa > 0) & ~missing] |= NONPOSITIVE_DP
    flags[missing] |= MISSING_VALUE
    flags[find_spikes(np.where(missing, np.nan, dp_pa))] |= SPIKE
    if rate_m3_s.size > 1:
        prev = rate_m3_s[:-1]
        changed = np.abs(rate_m3_s[1:] - prev) > RATE_TOLERANCE * np.abs(prev)
        flags[1:][changed] |= RATE_CHANGE
    dt = np.diff(time_s)
    positive = dt[dt > 0]
    if positive.size:
        gap = dt > GAP_FACTOR * np.median(positive)
        flags[1:][gap] |= LOGGING_GAP
    return flags


def derive(parsed: ParsedLog, meta: ExperimentMetadata) -> DerivedSeries:
    """Darcy K, K/K0, PVI and flags for every point of a parsed log."""
    t = parsed.time_s
    dp, dp_source = _pressure_drop(parsed, meta)
    if parsed.rate_m3_s is not None:
        if np.isnan(parsed.rate_m3_s).all():
            raise IngestError("the rate column holds no value", field="rate_m3_s",
                              expected="logged rates, or rate_m3_s in the metadata without the column")
        q, rate_source = parsed.rate_m3_s, "column"
    elif meta.rate_m3_s is not None:
        q, rate_source = np.full(t.shape, meta.rate_m3_s), "metadata"
    else:
        raise IngestError(
            "the log has no rate column and the metadata gives no rate",
            field="rate_m3_s",
            expected="rate_m3_s in the metadata (e.g. 60 cm3/h = 1.6667e-8 m3/s) or a rate column",
        )
    mu, rule = meta.mixture_viscosity()
    length, area = meta.tube_length_m, meta.area_m2
    pore_volume = float(meta.pore_volume_m3)  # type: ignore[arg-type]

    missing = parsed.missing if parsed.missing is not None else np.zeros(t.shape, dtype=bool)
    q_held = hold_rate(q)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where((dp > 0) & ~missing, q * mu * length / (area * dp), np.nan)
    pressures = [p for p in (parsed.p_in_pa, parsed.p_out_pa, parsed.dp_pa) if p is not None]
    flags = flag_points(t, dp, q_held, pressures, meta.pressure_limit_pa, missing)

    valid = np.isfinite(k) & (flags & (PRESSURE_OVER_LIMIT | SPIKE) == 0)
    if meta.k0_m2 is not None:
        k0, k0_source, n_base = meta.k0_m2, "given (k0_m2)", 0
    else:
        if meta.baseline_start_s is not None or meta.baseline_end_s is not None:
            lo = -np.inf if meta.baseline_start_s is None else meta.baseline_start_s
            hi = np.inf if meta.baseline_end_s is None else meta.baseline_end_s
            window = valid & (t >= lo) & (t <= hi)
            k0_source = f"median of valid points in [{lo:g}, {hi:g}] s"
            if not window.any():
                raise IngestError(
                    f"the baseline window [{lo:g}, {hi:g}] s holds no point with a positive pressure drop",
                    field="baseline_start_s" if meta.baseline_start_s is not None else "baseline_end_s",
                    expected=f"a window inside the log's times {t[0]:g} to {t[-1]:g} s, or k0_m2",
                )
        else:
            window = np.zeros(t.shape, dtype=bool)
            window[np.flatnonzero(valid)[:BASELINE_POINTS]] = True
            k0_source = f"median of the first {BASELINE_POINTS} valid points"
            if not window.any():
                raise IngestError(
                    "no point has a positive pressure drop, so K0 cannot be found",
                    field="k0_m2",
                    expected="a log with dP > 0, or k0_m2 in the metadata",
                )
        k0 = float(np.median(k[window]))
        n_base = int(window.sum())

    pvi = np.concatenate([[0.0], np.cumsum(0.5 * (q_held[1:] + q_held[:-1]) * np.diff(t))]) / pore_volume
    k_over_k0 = k / k0
    segments, segment_index, k_over_k0_segment = split_segments(t, pvi, q_held, k, valid, (k0, k0_source))
    finite = np.flatnonzero(np.isfinite(k_over_k0))
    summary = DerivedSummary(
        k0_m2=k0,
        k0_md=k0 / MD_M2,
        k0_source=k0_source,
        baseline_n_points=n_base,
        final_k_over_k0=float(k_over_k0[finite[-1]]) if finite.size else None,
        pvi_end=float(pvi[-1]),
        n_points=int(t.size),
        n_flagged={name: int(np.count_nonzero(flags & bit)) for bit, name in FLAG_NAMES.items()},
        duration_s=float(t[-1] - t[0]),
        viscosity_pa_s=mu,
        viscosity_rule=rule,
        pore_volume_m3=pore_volume,
        pore_volume_source=meta.pore_volume_source,
        dp_source=dp_source,
        rate_source=rate_source,
        segments=[seg.to_dict() for seg in segments],
    )
    return DerivedSeries(
        time_s=t,
        dp_pa=dp,
        rate_m3_s=q,
        k_m2=k,
        k_md=k / MD_M2,
        k_over_k0=k_over_k0,
        pvi=pvi,
        flags=flags,
        summary=summary,
        segment=segment_index,
        k_over_k0_segment=k_over_k0_segment,
        segments=segments,
    )
