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
// A 3-D run's fieldsets (the fields its parameter table has; the rest go to the numerics).
const GROUPS_3D = [
  ["Geometry", ["geometry", "solid_fraction", "L", "n_beads", "r_min", "r_max", "porosity", "seed", "channel_gap", "spacings", "dx"]],
  ["Drive", ["drive", "U", "g"]],
  ["Fluid", ["mu", "rho0", "c"]],
  ["Asphaltene", ["C_in", "C_cr_ratio", "V_cr", "Dc"]],
  ["Deposition", ["deposition", "capture_factor", "capture_time", "deposit_viscosity_factor", "deposition_every"]],
  ["Re-entrainment", ["reentrainment", "V_release", "release_exposure", "deposit_min_age", "recapture_delay"]],
  ["Time", ["t_end", "spinup_time", "snapshot_times", "stop_when_steady", "steady_tolerance", "steady_window", "steady_min_time"]],
];
const ARRAY_ONLY = new Set(["D", "S", "nx", "ny"]);
const RATE_ONLY = new Set(["U", "Re"]);
const CHANNEL_ONLY = new Set(["channel_width", "channel_length"]);
const CUBIC_ONLY = new Set(["solid_fraction", "L"]);
const RANDOM_ONLY = new Set(["n_beads", "r_min", "r_max", "porosity", "seed"]);
const CHANNEL_3D_ONLY = new Set(["channel_gap"]);
const TABLE3_TITLE = "The paper's Table 3 as printed (repaired): constant force g = 1e-2 m/s2";

/** The grouped fieldsets, then the collapsed section with every other parameter. */
function parameterFieldsets(page) {
  const groups = (page.dimension === 3 ? GROUPS_3D : GROUPS)
    .map(([legend, list]) => [legend, list.filter((n) => page.specs.has(n))]).filter(([, list]) => list.length);
  const grouped = new Set(groups.flatMap(([, list]) => list));
  const fieldsets = groups.map(([legend, list]) => h("fieldset", {}, h("legend", {}, legend),
    list.map((n) => parameterField(page, page.specs.get(n)))));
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
  return h("fieldset", { class: "describe" }, h("legend", {}, "Run"), dimensionChoice(page),
    field("Name", ui.nameInput, "shown in the runs list"), field("Notes", ui.notesInput, "free text, shown on the run's page"));
}

/** 2-D (the paper's model) or 3-D (a sphere pack): each opens the form on its own defaults;
 *  a re-run keeps its parent's dimension. */
function dimensionChoice(page) {
  const { parent, dimension, ctx } = page;
  if (parent) return h("p", { class: "hint", id: "run-dimension" }, `${dimension}-D run, as its parent`);
  const option = (d, label) => h("label", { class: "check", for: `dimension-${d}` },
    h("input", { type: "radio", name: "dimension", id: `dimension-${d}`, value: String(d), checked: dimension === d }), label);
  const box = h("div", { class: "field", id: "run-dimension", role: "radiogroup", "aria-label": "Dimension" },
    option(2, "2-D: the paper's square array of grains"), option(3, "3-D: a sphere pack (cubic arrays, random beads)"));
  box.addEventListener("change", (ev) => {
    ev.stopPropagation();   // not a parameter change: the page opens anew on the other table
    ctx.navigate("/runs/new", ev.target.value === "3" ? new URLSearchParams({ dimension: "3" }) : undefined);
  });
  return box;
}

function actionButtons(page) {
  const { parent, ui } = page;
  ui.submit = h("button", { type: "submit", id: "submit-run", disabled: true }, parent ? "Start the re-run" : "Start the run");
  ui.reset = h("button", { type: "button", class: "secondary", id: "reset-form" },
    parent ? "Back to the parent's values" : (page.dimension === 3 ? "Back to the 3-D defaults" : "Back to the paper's Figure 7"));
  ui.literal = parent || page.dimension === 3 ? null
    : h("button", { type: "button", class: "secondary", id: "table3-form", title: TABLE3_TITLE }, "Table 3 (literal values)");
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

// Array or channel (3-D: cubic array, random pack or channel), force or rate: show the fields
// of the chosen geometry and drive only.
export function showGeometry(page) {
  const geometry = page.inputs.get("geometry")?.value;
  const drive = page.inputs.get("drive")?.value;
  const three = page.dimension === 3;
  for (const [name, input] of page.inputs) {
    const wrap = input.closest(".field");
    if (RATE_ONLY.has(name)) wrap.hidden = drive !== "rate";
    if (three) {
      if (CUBIC_ONLY.has(name)) wrap.hidden = !["sc", "bcc", "fcc"].includes(geometry);
      if (RANDOM_ONLY.has(name)) wrap.hidden = geometry !== "random";
      if (CHANNEL_3D_ONLY.has(name)) wrap.hidden = geometry !== "channel";
      continue;
    }
    if (ARRAY_ONLY.has(name)) wrap.hidden = geometry !== "array";
    if (CHANNEL_ONLY.has(name)) wrap.hidden = geometry !== "channel";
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
