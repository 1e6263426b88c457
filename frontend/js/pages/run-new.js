// Page 4: a new pore-scale run (or a re-run of one with changes). The form is built from the
// API's parameter table (units, ranges, Table 3 defaults) and opens on the paper's Figure 7 run
// (the preset "paper_figure7"), with Table 3's literal values one click away; every change
// asks the API for the cost estimate (debounced, stale answers dropped) and shows its errors
// at their fields. Each section is a module of run-new/; they share one page object.
import { h } from "../dom.js";
import { changed, estimate, estimateSection } from "./run-new/estimate.js";
import { buildForm, loadValues, showGeometry } from "./run-new/form.js";
import { loadStart } from "./run-new/start.js";
import { submitRun } from "./run-new/submit.js";
import { readForm, request } from "./run-new/values.js";

const NEW_RUN_LEAD = "The form opens on the paper's Figure 7 run: its geometry and resolution, constant rate, deposition and re-entrainment (SI units; "
  + "each field's hint gives Table 3's value, and \"Table 3 (literal values)\" loads them all; \"Steady permeability (one cell)\" loads the "
  + "run that gives one cell's K in the fewest steps). The estimate follows every change.";
const RERUN_LEAD = "The form holds the parent's parameters; only what you change is sent, and the new run links back to its parent.";
const NEW_3D_LEAD = "A 3-D run on a periodic sphere pack: one unit cell of a simple-cubic, body-centred or face-centred cubic array, "
  + "or a random pack of beads at a target porosity (seeded). The form opens on one simple-cubic cell at solid fraction 0.125; "
  + "left empty, the body force g and t_end are sized by the solver (a Mach number of 0.005 on the estimated K, 30 acoustic "
  + "crossings), and steady mode stops the run once K has levelled off. The estimate follows every change.";

export async function render(view, ctx) {
  const page = await loadStart(ctx);
  const form = buildForm(page);
  const estimateBox = estimateSection(page);
  wireForm(page);
  view.append(titleRow(page.parent), h("p", { class: "lead" }, page.parent ? RERUN_LEAD : (page.dimension === 3 ? NEW_3D_LEAD : NEW_RUN_LEAD)),
    h("div", { class: "run-form-layout" }, form, estimateBox));
  showGeometry(page);
  await estimate(page);
}

function wireForm(page) {
  const { ui } = page;
  const reload = (values) => { loadValues(page, values); changed(page); };
  ui.form.addEventListener("input", () => changed(page));
  ui.form.addEventListener("change", () => changed(page));
  ui.reset.addEventListener("click", () => reload(page.base));
  ui.literal?.addEventListener("click", () => { ui.nameInput.value = "Table 3"; reload(page.table3); });
  ui.steady?.addEventListener("click", () => {
    ui.nameInput.value = "Steady permeability";
    loadValues(page, page.steady);
    // what the form sends for the preset (an empty snapshot list reads as the default spread)
    page.steadySent = JSON.stringify(request(page, readForm(page).values));
    changed(page);
  });
  ui.form.addEventListener("submit", (ev) => submitRun(page, ev));
}

function titleRow(parent) {
  return h("div", { class: "title-row" },
    h("h2", {}, parent ? `Re-run #${parent.id} with changes` : "New pore-scale run"),
    parent ? h("a", { href: `#/runs/${parent.id}` }, `← run #${parent.id}`) : h("a", { href: "#/runs" }, "← all runs"));
}
