// Run page, time axis: the t U / S or ms choice, and times written on the chosen axis.
import { fmt, h } from "../../dom.js";
import { ms } from "../../runs.js";

/** Constant-rate runs default to t U / S (the similarity time, comparable between runs);
 *  constant-force runs (whose U is only known once measured) to ms. */
export function timeAxisSelect(sim) {
  const byRate = sim.parameters.drive === "rate";
  return h("select", { id: "time-axis", "aria-label": "Time axis" },
    h("option", { value: "dimensionless", selected: byRate }, "t U / S"),
    h("option", { value: "ms", selected: !byRate }, "injection time (ms)"));
}

/** The run's S / U in seconds: from the cell fit, else the summary, else the estimate. */
export const timeScaleSeconds = (page) =>
  page.cellFit?.time_scale_s ?? page.sim.summary?.time_scale_s ?? page.sim.estimate?.dimensionless_groups?.time_scale_s;

/** Seconds to the chosen axis: {f, label}, t U / S (f = U / S) or ms. */
export function timeScale(page) {
  const scale = timeScaleSeconds(page);
  if (page.ui.timeAxis.value === "dimensionless" && scale) {
    return { f: 1 / scale, label: "t U / S (S / U = " + ms(scale) + "); negative: spin-up" };
  }
  return { f: 1e3, label: "injection time (ms); negative: spin-up" };
}

/** A time in seconds as the axis writes it: t U / S to 3 digits, or ms. */
export const onAxis = (page, seconds, ts) =>
  (page.ui.timeAxis.value === "dimensionless" ? fmt(seconds * ts.f, 3) : ms(seconds));
