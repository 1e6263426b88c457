"""Calibrating the pore-scale deposition rule to a lab curve, and predicting other rates.

Pure numerics: the lab curve's target fit, the inversion of the design chart (K_fin/K_init
and tau U/S of pore-scale runs over one or two deposition groups), the time-scale mapping and
the groups at another injection rate. The service (``worker/calibration_job.py``) runs the
pore-scale runs and stores what these functions return.

Time-scale mapping (spec, "Driving: constant flow rate, and similarity"): a run with given
groups is the same physics at any ``U`` with every time scaled by ``S / U``; a run's
``tau U / S`` (``tau_star``) maps to a lab ``tau`` in seconds through the Darcy velocity of the
tube, ``U_lab = q / A``, and the pore-scale length ``S`` the cell stands for:
``tau_lab = tau_star S / U_lab``. ``S`` is not the bead size (a cell's deposit kinetics at the
bead scale are orders of magnitude faster than a slim tube's decline), so with one varied group
the calibration *infers* it, ``S_eff = tau_lab U_lab / tau_star``, and with two varied groups it
takes ``S`` as given and matches ``tau_star = tau_lab U_lab / S`` as a second target.

Intervals: the target's 95 % interval of K_fin/K_init, widened in quadrature by the runs'
own K_fin/K_init intervals (their cell fits of (15)), is carried through the inverse map;
the interpolation error is estimated as the difference between the piecewise-linear and the
monotone cubic (PCHIP) inverse and added in quadrature to each half-width.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import least_squares

from worker.models.comparison import compare_models, with_t_variants
from worker.models.slim_tube import slim_tube

#: A curve whose fitted K_fin/K_init is above this has no impairment to calibrate to.
NO_IMPAIRMENT = 0.98
#: Groups a calibration may vary (the deposition rule's), with the direction of K_fin in each.
CALIBRATION_GROUPS = ("V_cr_over_U", "C_cr_ratio")


class CalibrationError(ValueError):
    """A calibration that cannot be made, with the reason (the chart cannot reach, ...)."""


def _param(fit: dict[str, Any], name: str) -> dict[str, Any]:
    return next(p for p in fit["parameters"] if p["name"] == name)


def _entry(fit: dict[str, Any], name: str) -> dict[str, float | None]:
    p = _param(fit, name)
    return {"value": p["value"], "ci95_low": p.get("ci95_low"), "ci95_high": p.get("ci95_high")}


def _value(entry: Mapping[str, float | None]) -> float:
    """An entry's ``value``: always a number (only its interval bounds may be None)."""
    value = entry["value"]
    assert value is not None, "an entry's value is a number"
    return float(value)


def fit_target(x: Any, y: Any, transit_time: float | None, *, x_unit: str = "s",
               error_model: str = "relative") -> dict[str, Any]:
    """(21) fitted to the lab curve with ``T`` fixed (one pore volume) and ``T`` free, the
    variant the data support (lower AIC) chosen; raises :class:`CalibrationError` when no
    variant fits or the curve shows no impairment.

    Returns ``variant`` ("T fixed"/"T free"), ``k_fin_ratio``, ``tau``, ``T`` (each ``value``,
    ``ci95_low``, ``ci95_high``, in x units), ``rmse``, ``n_points`` and ``variants`` (label,
    AIC, delta-AIC, RMSE of each)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 6:
        raise CalibrationError(f"the curve has {x.size} usable K/K0 points; a fit of (21) "
                               "needs at least 6")
    specs = with_t_variants(["slim_tube"], transit_time, "both")
    result = compare_models(specs, x, y, x_unit=x_unit, error_model=error_model)
    best = result.best
    if best is None:
        reasons = "; ".join(f"{r.label}: {r.status} ({r.message})" for r in result.rows)
        raise CalibrationError(f"(21) could not be fitted to the curve: {reasons}")
    assert best.fit is not None  # only rows with a converged fit are ranked
    fit = best.fit.to_dict()
    k_fin = _entry(fit, "k_fin_ratio")
    if _value(k_fin) > NO_IMPAIRMENT:
        raise CalibrationError(f"the curve shows no impairment to calibrate to: K_fin/K_init "
                               f"of (21) is {k_fin['value']:.3f} (> {NO_IMPAIRMENT})")
    return {
        "model": "slim_tube", "x_unit": x_unit, "error_model": error_model,
        "variant": "T free" if best.t_mode == "free" else "T fixed",
        "k_fin_ratio": k_fin, "tau": _entry(fit, "tau"), "T": _entry(fit, "T"),
        "alpha": _param(fit, "alpha")["value"], "rmse": fit["rmse"],
        "n_points": int(x.size),
        "variants": [{"label": r.label, "T_mode": r.t_mode, "status": r.status,
                      "aic": r.aic, "delta_aic": r.delta_aic,
                      "rmse": None if r.fit is None else float(r.fit.rmse)}
                     for r in result.rows],
    }


def _half_widths(value: float, low: float | None, high: float | None) -> tuple[float, float]:
    lo = value - low if low is not None and math.isfinite(low) else 0.0
    hi = high - value if high is not None and math.isfinite(high) else 0.0
    return max(lo, 0.0), max(hi, 0.0)


def invert_1d(values: Sequence[float], k_fins: Sequence[float], taus_star: Sequence[float],
              target: dict[str, float | None], *, name: str = "V_cr_over_U",
              k_fin_half_widths: Sequence[float] | None = None) -> dict[str, Any]:
    """The group value whose K_fin/K_init is the target's, from sweep points.

    ``values`` the group at each point, ``k_fins`` and ``taus_star`` the runs' K_fin/K_init
    and tau U/S; ``k_fin_half_widths`` the half-widths of the runs' own K_fin/K_init
    intervals (from their cell fits), interpolated to the value and added in quadrature to the
    target's. The points are sorted; the chart must be monotone in the group between the
    points that bracket the target (it is for V_cr/U and C_cr/C_in: docs/sph-figure7.md).
    :class:`CalibrationError` when the chart cannot reach the target (naming the range it
    spans) or fewer than two points are usable. Returns ``value`` with ``ci95_low`` /
    ``ci95_high`` (from the target's interval and the interpolation error),
    ``interpolation_error``, ``tau_star`` (interpolated at the value, with its interval) and
    ``bracket`` (the two points)."""
    v = np.asarray(values, dtype=float)
    k = np.asarray(k_fins, dtype=float)
    ts = np.asarray(taus_star, dtype=float)
    hw = np.zeros_like(k) if k_fin_half_widths is None else \
        np.nan_to_num(np.asarray(k_fin_half_widths, dtype=float), nan=0.0)
    ok = np.isfinite(v) & np.isfinite(k) & np.isfinite(ts)
    if ok.sum() < 2:
        raise CalibrationError(f"the chart has {int(ok.sum())} usable points; the inversion "
                               "needs at least two runs with a cell fit")
    order = np.argsort(v[ok])
    v, k, ts, hw = v[ok][order], k[ok][order], ts[ok][order], hw[ok][order]
    kt = _value(target)
    lo_k, hi_k = float(k.min()), float(k.max())
    if not lo_k <= kt <= hi_k:
        raise CalibrationError(
            f"the chart cannot reach the target: over {name} from {v[0]:g} to {v[-1]:g} its "
            f"K_fin/K_init spans {lo_k:.3f} to {hi_k:.3f}, the experiment's is {kt:.3f}; "
            f"widen the range of {name}")
    # the first segment that brackets the target
    seg = next(i for i in range(v.size - 1)
               if min(k[i], k[i + 1]) <= kt <= max(k[i], k[i + 1]))
    monotone = bool(np.all(np.diff(k) <= 0) or np.all(np.diff(k) >= 0))

    def linear(kk: float) -> float:
        k0, k1 = k[seg], k[seg + 1]
        if k1 == k0:
            return float(0.5 * (v[seg] + v[seg + 1]))
        w = min(max((kk - k0) / (k1 - k0), 0.0), 1.0)
        return float(v[seg] + w * (v[seg + 1] - v[seg]))

    value = linear(kt)
    interp_err = 0.0
    if monotone and v.size >= 3:
        inc = np.all(np.diff(k) > 0)
        kk, vv = (k, v) if inc else (k[::-1], v[::-1])
        if np.all(np.diff(kk) > 0):
            interp_err = abs(float(PchipInterpolator(kk, vv)(kt)) - value)
    # the target's interval through the same segment (clipped to the chart)
    k_lo, k_hi = _half_widths(kt, target.get("ci95_low"), target.get("ci95_high"))
    w_seg = (value - v[seg]) / (v[seg + 1] - v[seg]) if v[seg + 1] != v[seg] else 0.5
    chart_hw = float(hw[seg] + w_seg * (hw[seg + 1] - hw[seg]))
    k_lo, k_hi = math.hypot(k_lo, chart_hw), math.hypot(k_hi, chart_hw)
    ends = sorted([linear(kt - k_lo), linear(kt + k_hi)])
    lo_w, hi_w = value - ends[0], ends[1] - value
    lo_w, hi_w = math.hypot(lo_w, interp_err), math.hypot(hi_w, interp_err)
    w = (value - v[seg]) / (v[seg + 1] - v[seg])
    tau_star = float(ts[seg] + w * (ts[seg + 1] - ts[seg]))
    tau_ends = sorted(float(ts[seg] + ((e - v[seg]) / (v[seg + 1] - v[seg]))
                            * (ts[seg + 1] - ts[seg])) for e in (value - lo_w, value + hi_w))
    return {"name": name, "value": value, "ci95_low": value - lo_w, "ci95_high": value + hi_w,
            "interpolation_error": interp_err, "chart_k_fin_half_width": chart_hw,
            "monotone": monotone,
            "tau_star": {"value": tau_star, "ci95_low": tau_ends[0], "ci95_high": tau_ends[1]},
            "bracket": [{"value": float(v[i]), "k_fin_ratio": float(k[i]),
                         "tau_star": float(ts[i])} for i in (seg, seg + 1)]}


def _surface(p1: np.ndarray, p2: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares ``z ~ a + b p1 + c p2 + d p1 p2`` and its RMS residual."""
    a = np.column_stack([np.ones_like(p1), p1, p2, p1 * p2])
    coef, *_ = np.linalg.lstsq(a, z, rcond=None)
    resid = z - a @ coef
    dof = max(z.size - 4, 1)
    return coef, float(math.sqrt(float(resid @ resid) / dof)) if z.size > 4 else 0.0


def _eval(coef: np.ndarray, x1: float, x2: float) -> float:
    return float(coef[0] + coef[1] * x1 + coef[2] * x2 + coef[3] * x1 * x2)


def invert_2d(points: Sequence[dict[str, float]], names: tuple[str, str],
              target_k: dict[str, float | None], target_tau_star: dict[str, float | None]
              ) -> dict[str, Any]:
    """Two groups from two targets (K_fin/K_init and tau U/S) through a bilinear surrogate
    of each over the sweep points; intervals by the surrogate's Jacobian from the targets'
    half-widths and the surrogates' RMS residuals. :class:`CalibrationError` when the
    surrogate's solution lies outside the swept box (the chart cannot reach the targets)."""
    pts = [p for p in points if all(math.isfinite(p.get(k, math.nan))
                                    for k in (*names, "k_fin_ratio", "tau_star"))]
    if len(pts) < 4:
        raise CalibrationError(f"a two-group calibration needs at least 4 runs with a cell "
                               f"fit; {len(pts)} are usable")
    p1 = np.array([p[names[0]] for p in pts])
    p2 = np.array([p[names[1]] for p in pts])
    ck, rk = _surface(p1, p2, np.array([p["k_fin_ratio"] for p in pts]))
    ct, rt = _surface(p1, p2, np.array([p["tau_star"] for p in pts]))
    box = (np.array([p1.min(), p2.min()]), np.array([p1.max(), p2.max()]))
    scale = np.maximum(box[1] - box[0], 1e-12)
    kt, tt = _value(target_k), _value(target_tau_star)

    def resid(q: np.ndarray) -> np.ndarray:
        return np.array([(_eval(ck, *q) - kt), (_eval(ct, *q) - tt) / max(abs(tt), 1e-12)])

    start = 0.5 * (box[0] + box[1])
    sol = least_squares(resid, start, x_scale=scale)
    q = sol.x
    miss = np.abs(resid(q))
    inside = np.all(q >= box[0] - 1e-9 * scale) and np.all(q <= box[1] + 1e-9 * scale)
    if not inside or miss[0] > 0.01 or miss[1] > 0.05:
        raise CalibrationError(
            f"the chart cannot reach the targets (K_fin/K_init {kt:.3f}, tau U/S {tt:.3g}) "
            f"within {names[0]} {box[0][0]:g}-{box[1][0]:g} and {names[1]} "
            f"{box[0][1]:g}-{box[1][1]:g}: the closest point of the surrogate misses K_fin by "
            f"{miss[0]:.3f} and tau U/S by {100 * miss[1]:.0f} %; widen the ranges")
    jac = np.array([[ck[1] + ck[3] * q[1], ck[2] + ck[3] * q[0]],
                    [ct[1] + ct[3] * q[1], ct[2] + ct[3] * q[0]]])
    hk = max(_half_widths(kt, target_k.get("ci95_low"), target_k.get("ci95_high")))
    ht = max(_half_widths(tt, target_tau_star.get("ci95_low"),
                          target_tau_star.get("ci95_high")))
    sigma = np.diag([math.hypot(hk, rk) ** 2, math.hypot(ht, rt) ** 2])
    try:
        inv = np.linalg.inv(jac)
        cov = inv @ sigma @ inv.T
        half = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        half = np.array([math.inf, math.inf])
    return {"names": list(names),
            "values": {n: {"value": float(q[i]), "ci95_low": float(q[i] - half[i]),
                           "ci95_high": float(q[i] + half[i])} for i, n in enumerate(names)},
            "surrogate_rms": {"k_fin_ratio": rk, "tau_star": rt}}


def length_scale(tau_lab_s: dict[str, float | None], tau_star: dict[str, float | None],
                 darcy_velocity: float) -> dict[str, float | None]:
    """``S_eff = tau_lab U_lab / tau_star`` (m), with the interval from both intervals (the
    relative half-widths added in quadrature)."""
    value = _value(tau_lab_s) * darcy_velocity / _value(tau_star)
    rel = []
    for e in (tau_lab_s, tau_star):
        lo, hi = _half_widths(_value(e), e.get("ci95_low"), e.get("ci95_high"))
        rel.append(max(lo, hi) / abs(_value(e)))
    r = math.hypot(*rel)
    return {"value": value, "ci95_low": value * max(1.0 - r, 0.0), "ci95_high": value * (1 + r)}


def groups_at_rate(groups: dict[str, Any], rate_ratio: float) -> dict[str, Any]:
    """The dimensionless groups of the same fluid and medium at ``rate_ratio`` times the rate.

    With ``U`` scaled by the rate: ``V_cr / U`` falls as 1/ratio (``V_cr`` is a property of
    the fluid and the deposit); ``C_cr / C_in``, the capture distance, the deposit viscosity,
    ``D / S`` and ``V_release / V_cr`` do not change. ``Re`` and ``Pe`` rise with the rate in
    the lab, but the run keeps its own (Stokes flow, ``Re`` well below the lab's inertia
    threshold either way; ``Pe >> 1`` either way), and the capture time (in S/U) is kept as the
    numerical attachment regularisation it is (docs/calibration.md)."""
    if not (math.isfinite(rate_ratio) and rate_ratio > 0):
        raise ValueError(f"rate ratio must be a finite number > 0, got {rate_ratio!r}")
    out = dict(groups)
    out["V_cr_over_U"] = float(groups["V_cr_over_U"]) / rate_ratio
    return out


def predicted_curve(t: Any, k_fin_ratio: float, tau_s: float, T_s: float,
                    alpha: float = 3.0) -> np.ndarray:
    """(21) with the pore-scale run's K_fin/K_init, its tau mapped to seconds and the tube's
    ``T`` (s)."""
    return slim_tube(np.asarray(t, dtype=float), k_fin_ratio, tau_s, T_s, alpha)


def rmse(a: Any, b: Any) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.sqrt(np.mean((a - b) ** 2)))
