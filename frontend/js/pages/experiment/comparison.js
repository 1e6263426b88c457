// Experiment page, model comparison: the latest comparison's ranking, and the form that queues one.
import { api, apiUrl } from "../../api.js";
import { field, fmt, h, statusLine, table } from "../../dom.js";
import { jobResult, whileBusy } from "./forms.js";

const DEFAULT_COMPARISON = ["slim_tube", "long_tube", "single_cell", "civan_power_law"];

export function comparisonSection(page) {
  page.ui.compareBox = h("div", { id: "comparison" });
  return h("section", { "aria-labelledby": "cmp-h" }, h("h3", { id: "cmp-h" }, "Model comparison"), page.ui.compareBox,
    page.ctx.canWrite ? comparisonForm(page) : null);
}

export function drawComparison(page) {
  const box = page.ui.compareBox;
  const latest = page.state.comparisons.at(-1);
  if (!latest) { box.replaceChildren(h("p", { class: "hint" }, "No comparison yet.")); return; }
  const r = latest.report;
  box.replaceChildren(
    h("p", {}, `Comparison #${latest.id} (${r.n_points} points against ${r.x_unit === "s" ? "time" : "PVI"}, ${r.loss} loss, ${r.error_model} errors): best `,
      h("strong", {}, r.best ?? "none"), ". ", h("a", { href: apiUrl(`/comparisons/${latest.id}`, { format: "csv" }), download: "" }, "ranking CSV")),
    rankingTable(r.rows));
}

function rankingTable(rows) {
  const ranked = [...rows].sort((a, b) => (a.rank ?? 1e9) - (b.rank ?? 1e9));
  return h("div", { class: "table-wrap" }, table(["Rank", "Model", "Status", "AIC", "ΔAIC", "Akaike weight", "RMSE", "Free parameters"],
    ranked.map((row) => [row.rank ?? "—", row.label, row.status === "ok" ? "ok" : `${row.status}: ${row.message ?? ""}`,
      fmt(row.aic, 5), fmt(row.delta_aic, 3), fmt(row.akaike_weight, 3), fmt(row.rmse, 3), row.n_free ?? ""]),
    { id: "comparison-table", class: "compact" }));
}

/** Queue the comparison of the ticked models, follow it, then show its ranking. */
async function runComparison(page, chosen, x, tMode, status, cancel) {
  status.set("Queueing the comparison…");
  const accepted = await api(`/experiments/${page.id}/comparisons`, { method: "POST", signal: page.signal,
    json: { models: chosen, x: x.value, T: tMode.value } });
  page.state.comparisons.push(await jobResult(accepted.job, { status, cancelButton: cancel, signal: page.signal,
    label: "comparison", what: "comparison" }));
  drawComparison(page);
  status.set("Comparison done.", "ok");
}

function comparisonForm(page) {
  const boxes = page.models.map((m) => h("label", { class: "check" },
    h("input", { type: "checkbox", name: "models", value: m.name, checked: DEFAULT_COMPARISON.includes(m.name) }), m.name));
  const x = h("select", { id: "cmp-x", name: "x" }, h("option", { value: "time" }, "time"), h("option", { value: "pvi" }, "pore volumes injected"));
  const tMode = h("select", { id: "cmp-T", name: "T" },
    h("option", { value: "both" }, "both, side by side"), h("option", { value: "fixed" }, "fixed at one pore volume"),
    h("option", { value: "free" }, "fitted"));
  const status = statusLine({ id: "cmp-status" });
  const cancel = h("button", { type: "button", class: "secondary", hidden: true, id: "cmp-cancel" }, "Cancel comparison");
  const button = h("button", { type: "submit", id: "cmp-button" }, "Compare models");
  return h("form", { id: "cmp-form", class: "inline-form", onSubmit: (ev) => {
    ev.preventDefault();
    const chosen = boxes.map((b) => b.querySelector("input")).filter((i) => i.checked).map((i) => i.value);
    if (!chosen.length) { status.set("Tick at least one model.", "error"); return undefined; }
    return whileBusy(button, status, () => runComparison(page, chosen, x, tMode, status, cancel));
  } }, h("fieldset", { class: "checks" }, h("legend", {}, "Models to compare"), boxes), field("Against", x),
  field("Front transit time T", tMode), h("div", { class: "actions" }, button, cancel), status);
}
