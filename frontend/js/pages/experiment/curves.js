// Experiment page, curve helpers: measured and fitted curves in the chosen x (hours or PVI),
// residual points, labels and flag names.
import { interp } from "../../plot.js";

export const COLORS = ["#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#bcbd22"];

const hours = (v) => (v === null ? null : v / 3600);

export const xMeasured = (page) => (page.state.x === "time" ? page.d.time_h : page.d.pvi);

/** Pore volumes to the current x: as they are, or hours through this log's time <-> PVI. */
export const pviToX = (page, pvi) => (page.state.x === "pvi" ? pvi : interp(pvi, page.pv, page.tS).map(hours));

// Fit curves in the current x: hours or pore volumes, whichever variable the fit used.
export function fitX(page, fit) {
  const x = fit.report.curve.x;
  if (fit.x_variable === "time") return page.state.x === "time" ? x.map((v) => v / 3600) : interp(x, page.tS, page.pv);
  return pviToX(page, x);
}

// The fit used the points with finite x and K/K0 > 0 (spikes only when it included them),
// in order; residuals follow them.
export function residualPoints(page, fit) {
  const { d, n, spikeBit } = page;
  const res = fit.report.residuals;
  if (!Array.isArray(res)) return null;
  const source = fit.x_variable === "time" ? d.time_s : d.pvi;
  const xs = xMeasured(page), x = [], y = [];
  let j = 0;
  for (let i = 0; i < n; i++) {
    const v = fit.report.segment != null ? d.k_over_k0_segment[i] : d.k_over_k0[i];
    if (source[i] === null || !Number.isFinite(source[i]) || v === null || !(v > 0)) continue;
    if (!fit.report.include_spikes && (d.flags[i] & spikeBit)) continue;
    if (fit.report.segment != null && d.segment && d.segment[i] !== fit.report.segment) continue;
    if (j < res.length) { x.push(xs[i]); y.push(res[j]); }
    j++;
  }
  return j === res.length ? { x, y } : null;
}

export function flagText(page, bits) {
  return Object.entries(page.series.flag_bits).filter(([, b]) => bits & b).map(([name]) => name).join(", ");
}

export function fitLabel(fit) {
  return fit.report.segment != null ? `#${fit.id} ${fit.model} (segment ${fit.report.segment})` : `#${fit.id} ${fit.model}`;
}

// A segment's fit is K/K0 against the segment's own K0; drawn against the experiment's.
export function segmentScale(page, fit) {
  const { experiment } = page;
  const seg = fit.report.segment != null ? experiment.segments[fit.report.segment] : null;
  return seg && seg.k0_m2 ? seg.k0_m2 / experiment.k0_m2 : 1;
}
