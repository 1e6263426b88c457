// Run page, header: title and links, notes, dimensionless groups, the "already exists" notice, lineage.
import { api, apiUrl } from "../../api.js";
import { fmt, h } from "../../dom.js";

const CONFIG_TITLE = "The parameters as the file `python -m worker.sph run` takes";
const assignments = (entries) => entries.map(([k, v]) => `${k} = ${fmt(v, 4)}`).join(", ");

/** The page's top, in order: title row, notes, groups line, notice slot, lineage. */
export function headerParts(page) {
  const { id, sim, ui } = page;
  ui.noticeBox = h("div", { id: "run-notice" });
  return [titleRow(id, sim), notesLine(sim), groupsLine(sim), ui.noticeBox, lineageLine(sim)];
}

function titleRow(id, sim) {
  return h("div", { class: "title-row" }, h("h2", { id: "run-title" }, sim.name ? `Run #${id}: ${sim.name}` : `Run #${id}`),
    h("div", { class: "links" }, h("a", { href: "#/runs" }, "← all runs"),
      h("a", { href: `#/prediction?run=${id}` }, "Predict a slim-tube curve"),
      h("a", { href: apiUrl(`/simulations/${id}/series`, { format: "csv" }), download: "", id: "series-csv" }, "series CSV"),
      h("a", { href: apiUrl(`/simulations/${id}/config.toml`), download: "", id: "config-toml", title: CONFIG_TITLE }, "CLI config (TOML)")));
}

const notesLine = (sim) => (sim.notes ? h("p", { id: "run-notes", class: "notes" }, sim.notes) : null);

function groupsLine(sim) {
  if (!sim.groups) return null;
  const numbers = Object.entries(sim.groups).filter(([, v]) => typeof v === "number");
  return h("p", { id: "run-by-groups", class: "hint" }, "Specified by its dimensionless groups: ", assignments(numbers), ".");
}

function lineageLine(sim) {
  const parent = sim.parent_id
    ? ["Re-run of ", h("a", { id: "parent-link", href: `#/runs/${sim.parent_id}` }, `run #${sim.parent_id}`), ". "] : null;
  const sweep = sim.sweep_id ? ["Part of ", h("a", { id: "sweep-link", href: `#/sweeps/${sim.sweep_id}` }, `sweep #${sim.sweep_id}`),
    sim.sweep_point ? ` (${assignments(Object.entries(sim.sweep_point))})` : "", ". "] : null;
  return h("p", { class: "lineage" }, parent, sweep);
}

/** Opened with ?existing=1: this run was found instead of starting an identical one. */
export function showExistingNotice(page) {
  const { id, sim, ctx, ui } = page;
  const again = ctx.canWrite ? h("button", { type: "button", id: "new-run-anyway", class: "secondary",
    onClick: (ev) => newRunAnyway(page, ev) }, "Start a new run anyway") : null;
  ui.noticeBox.replaceChildren(h("div", { class: "notice", role: "status" },
    h("p", {}, `A run with identical parameters already exists: this is run #${id} (${sim.status}). Nothing new was started.`), again));
}

async function newRunAnyway(page, ev) {
  ev.target.disabled = true;
  try {
    const { dimension, ...rest } = page.sim.parameters;
    const body = page.sim.dimension === 3 ? { dimension: 3, parameters_3d: rest } : { parameters: page.sim.parameters };
    const accepted = await api("/simulations", { method: "POST", json: { ...body, new_run: true }, signal: page.signal });
    page.ctx.navigate(`/runs/${accepted.simulation.id}`);
  } catch (err) {
    if (err.name === "AbortError") return;
    page.ui.noticeBox.append(h("p", { class: "error", role: "alert" }, `Could not start a new run: ${err.message}`));
    ev.target.disabled = false;
  }
}
