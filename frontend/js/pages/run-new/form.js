// New-run page, the form: name and notes, the parameter fieldsets, the collapsed numerics, the
// buttons; only the fields of the chosen geometry and drive are shown.
import { field, h, statusLine } from "../../dom.js";
import { parameterField } from "./inputs.js";
import { shown } from "./values.js";

const GROUPS = [
  ["Geometry", ["geometry", "D", "S", "nx", "ny", "channel_width", "channel_length", "dx"]],
  ["Drive", ["drive", "U", "Re", "g"]],
  ["Fluid", ["mu", "rho0", "c"]],
  ["Asphaltene", ["C_in", "C_cr_ratio", "V_cr", "Dc"]],
  ["Deposition", ["deposition", "capture_factor", "capture_time", "deposit_viscosity_factor", "deposition_every"]],
  ["Re-entrainment", ["reentrainment", "V_release", "release_exposure", "deposit_min_age", "recapture_delay"]],
  ["Time", ["t_end", "spinup_time", "snapshot_times", "stop_when_steady", "steady_tolerance", "steady_window", "steady_min_time"]],
];
const ARRAY_ONLY = new Set(["D", "S", "nx", "ny"]);
const RATE_ONLY = new Set(["U", "Re"]);
const CHANNEL_ONLY = new Set(["channel_width", "channel_length"]);
const TABLE3_TITLE = "The paper's Table 3 as printed (repaired): constant force g = 1e-2 m/s2";

/** The grouped fieldsets, then the collapsed section with every other parameter. */
function parameterFieldsets(page) {
  const grouped = new Set(GROUPS.flatMap(([, list]) => list));
  const fieldsets = GROUPS.map(([legend, list]) => h("fieldset", {}, h("legend", {}, legend),
    list.filter((n) => page.specs.has(n)).map((n) => parameterField(page, page.specs.get(n)))));
  const advanced = page.table.filter((p) => !grouped.has(p.name));
  const more = h("details", { id: "advanced" }, h("summary", {}, `Numerics and output (${advanced.length} more)`),
    h("div", { class: "grid" }, advanced.map((p) => parameterField(page, p))));
  return [fieldsets, more];
}

function describeFieldset(page) {
  const { parent, figure7, ui } = page;
  ui.nameInput = h("input", { id: "run-name", name: "name", type: "text", maxlength: 200, autocomplete: "off",
    value: parent ? parent.name : (figure7 ? "Paper Figure 7" : "") });
  ui.notesInput = h("textarea", { id: "run-notes", name: "notes", rows: 2, maxlength: 10000 }, parent ? parent.notes : "");
  return h("fieldset", { class: "describe" }, h("legend", {}, "Run"),
    field("Name", ui.nameInput, "shown in the runs list"), field("Notes", ui.notesInput, "free text, shown on the run's page"));
}

function actionButtons(page) {
  const { parent, ui } = page;
  ui.submit = h("button", { type: "submit", id: "submit-run", disabled: true }, parent ? "Start the re-run" : "Start the run");
  ui.reset = h("button", { type: "button", class: "secondary", id: "reset-form" }, parent ? "Back to the parent's values" : "Back to the paper's Figure 7");
  ui.literal = parent ? null : h("button", { type: "button", class: "secondary", id: "table3-form", title: TABLE3_TITLE }, "Table 3 (literal values)");
  ui.steady = parent || !page.steady ? null
    : h("button", { type: "button", class: "secondary", id: "steady-form", title: page.steadyTitle }, "Steady permeability (one cell)");
  return h("div", { class: "actions" }, ui.submit, ui.reset, ui.literal, ui.steady);
}

/** The whole form; its elements go to page.ui and its inputs to page.inputs. */
export function buildForm(page) {
  const ui = page.ui;
  const [fieldsets, more] = parameterFieldsets(page);
  ui.generalProblem = h("div", { id: "params-problem", class: "file-problem", role: "alert" });
  ui.status = statusLine({ id: "run-form-status" });
  const describe = describeFieldset(page);
  ui.form = h("form", { id: "run-form", novalidate: true }, describe, fieldsets, more, ui.generalProblem, actionButtons(page), ui.status);
  return ui.form;
}

// Array or channel, force or rate: show the fields of the chosen geometry and drive only.
export function showGeometry(page) {
  const geometry = page.inputs.get("geometry")?.value;
  const drive = page.inputs.get("drive")?.value;
  for (const [name, input] of page.inputs) {
    const wrap = input.closest(".field");
    if (ARRAY_ONLY.has(name)) wrap.hidden = geometry !== "array";
    if (CHANNEL_ONLY.has(name)) wrap.hidden = geometry !== "channel";
    if (RATE_ONLY.has(name)) wrap.hidden = drive !== "rate";
  }
}

/** Put values into the inputs (reset, Table 3, steady permeability). */
export function loadValues(page, values) {
  for (const [name, input] of page.inputs) {
    const p = page.specs.get(name);
    if (p.type === "bool") input.checked = !!values[name];
    else input.value = shown(values[name], p.type);
  }
}
