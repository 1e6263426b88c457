// Experiment page, fitted models: the fits table (show on the plot, status, RMSE/AIC/BIC, CSV)
// and the parameter table of each shown fit.
import { apiUrl } from "../../api.js";
import { fmt, h, intervalText, table } from "../../dom.js";
import { redraw } from "./curve-plot.js";
import { COLORS, fitLabel } from "./curves.js";

export function fitsSection(page) {
  page.ui.fitsBox = h("div", { id: "fits" });
  return h("section", { "aria-labelledby": "fits-h" }, h("h3", { id: "fits-h" }, "Fitted models"), page.ui.fitsBox);
}

export function drawFits(page) {
  const { state, ui } = page;
  if (!state.fits.length) {
    ui.fitsBox.replaceChildren(h("p", { class: "hint" }, page.ctx.canWrite ? "No fits yet: run one below." : "No fits yet."));
    return;
  }
  const rows = state.fits.map((fit, k) => fitRow(page, fit, k));
  const shown = state.fits.filter((f) => state.shown.has(f.id));
  ui.fitsBox.replaceChildren(
    h("div", { class: "table-wrap" }, table(["Show", "Model", "Against", "Status", "RMSE", "AIC", "BIC", "Parameters"], rows, { id: "fits-table" })),
    ...shown.map(parametersBlock));
}

function toggleShown(page, fit, checked) {
  if (checked) page.state.shown.add(fit.id); else page.state.shown.delete(fit.id);
  drawFits(page);
  redraw(page);
}

function statusCell(fit) {
  return h("td", {}, fit.success ? "converged" : h("span", { class: "error" }, `failed: ${fit.report.message ?? ""}`),
    fit.stale ? h("span", { class: "stale", title: `made before the metadata was corrected (${fit.stale_since})` }, " stale") : "");
}

function fitRow(page, fit, k) {
  return h("tr", { dataset: { fitId: fit.id } },
    h("td", {}, h("input", { type: "checkbox", id: `show-fit-${fit.id}`, checked: page.state.shown.has(fit.id), disabled: !fit.success,
      "aria-label": `Show ${fitLabel(fit)} on the plot`, onChange: (ev) => toggleShown(page, fit, ev.target.checked) })),
    h("td", {}, h("span", { class: "swatch", style: `background:${COLORS[k % COLORS.length]}` }), fitLabel(fit)),
    h("td", {}, fit.x_variable === "time" ? "time" : "PVI"),
    statusCell(fit),
    h("td", { class: "num" }, fmt(fit.rmse, 3)), h("td", { class: "num" }, fmt(fit.aic, 5)), h("td", { class: "num" }, fmt(fit.bic, 5)),
    h("td", {}, h("a", { href: apiUrl(`/fits/${fit.id}`, { format: "csv" }), download: "" }, "CSV")));
}

// A profile-likelihood interval may be open on a side the data do not bound (that end null).
function parameterInterval(p) {
  if (p.fixed) return "fixed";
  return intervalText(p.ci95_low, p.ci95_high, p.interval_method === "profile" ? "not bounded by the data" : "not identifiable");
}

function parametersBlock(fit) {
  const r = fit.report;
  return h("div", { class: "params", dataset: { fitId: fit.id } },
    h("h4", {}, `${fitLabel(fit)}: parameters (T ${r.T_mode ?? ""}, ${r.n_points} points, ${r.excluded_points ?? 0} left out)`),
    h("div", { class: "table-wrap" }, table(["Parameter", "Value", "Std. error", "95 % interval", "Unit"],
      r.parameters.map((p) => [p.name, fmt(p.value, 5), p.fixed ? "" : fmt(p.stderr, 3), parameterInterval(p), p.unit ?? ""]),
      { class: "compact params-table" })));
}
