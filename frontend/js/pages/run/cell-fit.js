// Run page, single-cell fit (15): the fitted parameters with their intervals, or why there is no fit.
import { fmt, h, intervalText, table } from "../../dom.js";

const scaled = (v, scale) => (v === null || v === undefined ? null : v * scale);

export function drawCellFit(page) {
  const box = page.ui.cellFitBox;
  if (!box) return;   // a steady 3-D run: no K/K_init to fit
  if (page.cellFit) box.replaceChildren(...fitTable(page.cellFit));
  else box.replaceChildren(noFitLine(page.cellFitReason));
}

/** One parameter's row: label, value and 95 % interval times scale, unit. */
function fitRow(label, e, scale, unit) {
  return [label, fmt(scaled(e.value, scale), 4), intervalText(scaled(e.ci95_low, scale), scaled(e.ci95_high, scale)), unit];
}

function fitTable(c) {
  const rows = [
    fitRow("K_fin/K_init", c.k_fin_over_k_init, 1, ""), fitRow("τ", c.tau_s, 1e3, "ms"),
    c.time_scale_s ? fitRow("τ U / S", c.tau_s, 1 / c.time_scale_s, "S / U") : null,
    fitRow("t_onset", c.t_onset_s, 1e3, "ms")].filter(Boolean);
  return [h("div", { class: "table-wrap" }, table(["Parameter", "Value", "95 % interval", "Unit"], rows,
    { class: "compact", id: "cell-fit-table" })),
  h("p", { class: "hint" }, `RMSE ${fmt(c.report.rmse, 3)} on ${c.report.n_points} samples.`)];
}

function noFitLine(reason) {
  return h("p", { id: "cell-fit-reason", class: reason?.error ? "error" : "hint" }, reason?.text ?? "The fit is made when the run finishes.");
}
