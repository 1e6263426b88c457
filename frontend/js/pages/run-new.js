// Page 4: a new pore-scale run (or a re-run of one with changes). The form is built from the
// API's parameter table (units, ranges, Table 3 defaults) and opens on the paper's Figure 7 run
// (the preset "paper_figure7"), with Table 3's literal values one click away; every change
// asks the API for the cost estimate (debounced, stale answers dropped) and shows its errors
// at their fields.
import { api, ApiError } from "../api.js";
import { field, fmt, h, setFieldError, statusLine } from "../dom.js";
import { duration, parameterProblems } from "../runs.js";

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
const GROUP_LABELS = { U: "U, Darcy velocity (m/s)", Re: "Re", Pe: "Pe", Ma: "Ma", V_cr_over_U: "V_cr / U",
  cell_Reynolds: "cell Reynolds c dx / ν" };
const DEBOUNCE_MS = 300;
const DEFAULT_SNAPSHOTS = 11;

/** The text an input shows for a parameter value. */
function shown(value, type) {
  if (value === null || value === undefined) return "";
  if (type === "list[float]") return value.map((v) => String(Number(v.toPrecision(12)))).join(", ");
  return String(value);
}

function isDefaultSpread(times, tEnd) {
  if (!Array.isArray(times) || times.length !== DEFAULT_SNAPSHOTS) return false;
  return times.every((t, k) => Math.abs(t - tEnd * k / (DEFAULT_SNAPSHOTS - 1)) <= 1e-12 * Math.max(tEnd, 1e-300));
}

/** Equal values; lists of numbers (snapshot times) to the 12 digits the form shows. */
function same(a, b) {
  if (Array.isArray(a) && Array.isArray(b)) {
    return a.length === b.length && a.every((v, k) => Math.abs(v - b[k]) <= 1e-11 * Math.max(Math.abs(v), Math.abs(b[k]), 1e-300));
  }
  return JSON.stringify(a) === JSON.stringify(b);
}

export async function render(view, ctx) {
  const signal = ctx.signal;
  const parentId = ctx.query.get("parent") ? Number(ctx.query.get("parent")) : null;
  const [table, parent, presetList] = await Promise.all([
    api("/simulations/parameters", { signal }),
    parentId ? api(`/simulations/${parentId}`, { signal }) : null,
    api("/simulations/presets", { signal }),
  ]);
  const specs = new Map(table.map((p) => [p.name, p]));
  const names = table.map((p) => p.name);
  const figure7 = presetList.find((p) => p.name === "paper_figure7");
  // Table 3 (the solver's defaults): what a new run's request is the difference from.
  const table3 = Object.fromEntries(table.map((p) => [p.name, p.default]));
  // What the form starts from: the paper's Figure 7 run, or the parent's parameters.
  const base = {};
  for (const p of table) {
    base[p.name] = parent ? parent.parameters[p.name] ?? p.default
      : (figure7 && p.name in figure7.parameters ? figure7.parameters[p.name] : p.default);
  }
  const startName = parent ? `run #${parent.id}` : "the paper's Figure 7";
  const parentDefaultSnapshots = parent ? isDefaultSpread(parent.parameters.snapshot_times, parent.parameters.t_end) : true;
  if (parent && parentDefaultSnapshots) base.snapshot_times = null;

  const inputs = new Map();
  function makeInput(p) {
    const id = `p-${p.name}`;
    let input;
    if (p.type === "bool") {
      input = h("input", { id, name: p.name, type: "checkbox", checked: !!base[p.name] });
    } else if (p.choices) {
      input = h("select", { id, name: p.name }, p.choices.map((c) => h("option", { value: c, selected: c === base[p.name] }, c)));
    } else {
      input = h("input", { id, name: p.name, type: "text", autocomplete: "off", spellcheck: false,
        inputmode: p.type === "int" ? "numeric" : "decimal",
        placeholder: p.type === "list[float]" ? "default: 11 evenly over [0, t_end]" : p.type === "float | null" ? "automatic" : null });
      input.value = shown(base[p.name], p.type);
    }
    inputs.set(p.name, input);
    const unit = p.unit ? ` (${p.unit})` : "";
    const range = rangeText(p);
    const parentValue = p.name === "snapshot_times" && parentDefaultSnapshots ? "default" : shown(parent?.parameters[p.name], p.type);
    const from = parent ? `parent: ${parentValue || "automatic"}` : `Table 3: ${shown(p.default, p.type) || "automatic"}`;
    // (the Figure 7 value is the field's starting value; the hint keeps Table 3's)
    const hint = [p.description, range, from].filter(Boolean).join(" · ");
    if (p.type === "bool") {
      const hintEl = h("small", { id: `${id}-hint`, class: "hint" }, hint);
      input.setAttribute("aria-describedby", `${id}-hint ${id}-error`);
      return h("div", { class: "field check-field", dataset: { name: p.name } },
        h("label", { class: "check", for: id }, input, p.name), hintEl, h("p", { id: `${id}-error`, class: "field-error", role: "alert" }));
    }
    const wrap = field(`${p.name}${unit}`, input, hint);
    wrap.dataset.name = p.name;
    return wrap;
  }

  const grouped = new Set(GROUPS.flatMap(([, list]) => list));
  const fieldsets = GROUPS.map(([legend, list]) => h("fieldset", {}, h("legend", {}, legend),
    list.filter((n) => specs.has(n)).map((n) => makeInput(specs.get(n)))));
  const advanced = table.filter((p) => !grouped.has(p.name));
  const estimateBox = h("section", { id: "estimate", class: "estimate", "aria-labelledby": "estimate-h", "aria-live": "polite", dataset: { state: "pending" } });
  const estimateNote = h("p", { id: "estimate-note", class: "hint" });
  estimateBox.append(h("h3", { id: "estimate-h" }, "Cost estimate"), estimateNote);
  const generalProblem = h("div", { id: "params-problem", class: "file-problem", role: "alert" });
  const status = statusLine({ id: "run-form-status" });
  const submit = h("button", { type: "submit", id: "submit-run", disabled: true }, parent ? "Start the re-run" : "Start the run");
  const reset = h("button", { type: "button", class: "secondary", id: "reset-form" }, parent ? "Back to the parent's values" : "Back to the paper's Figure 7");
  const literal = parent ? null : h("button", { type: "button", class: "secondary", id: "table3-form",
    title: "The paper's Table 3 as printed (repaired): constant force g = 1e-2 m/s2" }, "Table 3 (literal values)");
  const nameInput = h("input", { id: "run-name", name: "name", type: "text", maxlength: 200, autocomplete: "off",
    value: parent ? parent.name : (figure7 ? "Paper Figure 7" : "") });
  const notesInput = h("textarea", { id: "run-notes", name: "notes", rows: 2, maxlength: 10000 }, parent ? parent.notes : "");
  const describe = h("fieldset", { class: "describe" }, h("legend", {}, "Run"),
    field("Name", nameInput, "shown in the runs list"), field("Notes", notesInput, "free text, shown on the run's page"));
  const form = h("form", { id: "run-form", novalidate: true }, describe, fieldsets,
    h("details", { id: "advanced" }, h("summary", {}, `Numerics and output (${advanced.length} more)`),
      h("div", { class: "grid" }, advanced.map(makeInput))),
    generalProblem,
    h("div", { class: "actions" }, submit, reset, literal), status);

  // Array or channel, force or rate: show the fields of the chosen geometry and drive only.
  function showGeometry() {
    const geometry = inputs.get("geometry")?.value;
    const drive = inputs.get("drive")?.value;
    for (const [name, input] of inputs) {
      const wrap = input.closest(".field");
      if (ARRAY_ONLY.has(name)) wrap.hidden = geometry !== "array";
      if (CHANNEL_ONLY.has(name)) wrap.hidden = geometry !== "channel";
      if (RATE_ONLY.has(name)) wrap.hidden = drive !== "rate";
    }
  }

  /** {values, problems}: every parameter as the form holds it, and the inputs that do not parse. */
  function read() {
    const values = {}, problems = [];
    for (const [name, input] of inputs) {
      const p = specs.get(name);
      if (p.type === "bool") { values[name] = input.checked; continue; }
      if (p.choices) { values[name] = input.value; continue; }
      const raw = input.value.trim();
      if (p.type === "list[float]") {
        if (!raw) { values[name] = null; continue; }
        const list = raw.split(/[\s,;]+/).filter(Boolean).map(Number);
        if (list.some((v) => !Number.isFinite(v))) problems.push({ name, message: "a list of numbers separated by commas" });
        values[name] = list;
        continue;
      }
      if (!raw) {
        if (p.type === "float | null") values[name] = null;
        else problems.push({ name, message: "a value is needed" });
        continue;
      }
      const v = Number(raw);
      if (!Number.isFinite(v)) problems.push({ name, message: `"${raw}" is not a number` });
      else if (p.type === "int" && !Number.isInteger(v)) problems.push({ name, message: "a whole number is needed" });
      values[name] = v;
    }
    return { values, problems };
  }

  /** What is sent: a new run's values that differ from Table 3, or a re-run's changes. */
  function request(values) {
    const out = {};
    const reference = parent ? base : table3;
    for (const name of names) {
      if (!(name in values)) continue;
      if (!same(values[name], reference[name])) out[name] = values[name];
    }
    if (parent && !parentDefaultSnapshots && values.snapshot_times === null) out.snapshot_times = null;
    return out;
  }
  /** Full parameters for the estimate: the re-run's merge is the API's (parent + changes). */
  function estimateParameters(values) {
    const changes = request(values);
    if (!parent) return changes;
    const merged = { ...parent.parameters, ...changes };
    if ("t_end" in changes && !("snapshot_times" in changes)) merged.snapshot_times = null;
    return merged;
  }

  function clearErrors() {
    for (const input of inputs.values()) setFieldError(input, "");
    generalProblem.replaceChildren();
  }
  function showProblems(problems) {
    const byField = new Map();
    for (const p of problems) {
      if (p.name && inputs.has(p.name)) byField.set(p.name, [...(byField.get(p.name) ?? []), p.message]);
      else generalProblem.append(h("p", { class: "error" }, p.message));
    }
    for (const [name, messages] of byField) {
      const input = inputs.get(name);
      setFieldError(input, [...new Set(messages)].join("\n"));
      const wrap = input.closest(".field");
      if (wrap?.hidden) generalProblem.append(h("p", { class: "error" }, `${name}: ${messages.join("; ")}`));
      // An error in the collapsed section opens it, so the message is seen.
      const details = input.closest("details");
      if (details) details.open = true;
    }
  }

  let seq = 0, timer = null, okFor = null;
  function changed() {
    // A "change" event after "input" (leaving the field) changes nothing: keep the estimate.
    const now = read();
    if (okFor !== null && !now.problems.length && okFor === JSON.stringify(request(now.values))) return;
    showGeometry();
    submit.disabled = true;
    okFor = null;
    estimateBox.dataset.state = "pending";
    estimateNote.textContent = "Updating…";
    clearTimeout(timer);
    timer = setTimeout(estimate, DEBOUNCE_MS);
  }

  async function estimate() {
    const mine = ++seq;
    const { values, problems } = read();
    clearErrors();
    if (problems.length) {
      showProblems(problems);
      estimateBox.dataset.state = "error";
      estimateNote.textContent = "Out of date: fix the marked values.";
      status.set("Fix the marked values.", "error");
      return;
    }
    const differing = new Set(names.filter((n) => n in values && !same(values[n], base[n])));
    for (const [name, input] of inputs) input.closest(".field").classList.toggle("changed", differing.has(name));
    const parameters = estimateParameters(values);
    const signature = JSON.stringify(request(values));
    status.set("Estimating the cost…");
    try {
      const answer = await api("/simulations/estimate", { method: "POST", json: { parameters }, signal });
      if (mine !== seq) return;  // a newer change is on its way
      drawEstimate(answer.estimate);
      okFor = signature;
      estimateBox.dataset.state = "ok";
      estimateNote.textContent = "";
      submit.disabled = false;
      const changes = [...differing];
      const isTable3 = !parent && !Object.keys(request(values)).length;
      status.set(parent ? (changes.length ? `Changes from run #${parent.id}: ${changes.join(", ")}.` : `No changes: the re-run repeats run #${parent.id}.`)
        : isTable3 ? "Table 3 as it is (literal values)."
        : (changes.length ? `Changed from ${startName}: ${changes.join(", ")}.` : `${startName[0].toUpperCase()}${startName.slice(1)} as it is.`), "ok");
    } catch (err) {
      if (err.name === "AbortError" || mine !== seq) return;
      estimateBox.dataset.state = "error";
      estimateNote.textContent = "Out of date: these parameters are refused.";
      if (err instanceof ApiError && err.status === 422) {
        showProblems(parameterProblems(err, names));
        status.set("The API refuses these parameters; see the marked fields.", "error");
      } else {
        status.set(`Could not estimate the cost: ${err.message}`, "error");
      }
    }
  }

  function drawEstimate(e) {
    const g = e.dimensionless_groups ?? {};
    estimateBox.replaceChildren(...[
      h("h3", { id: "estimate-h" }, "Cost estimate"), estimateNote,
      h("dl", { class: "summary inline" },
        dt("Particles", h("span", { id: "est-particles" }, String(e.n_particles))),
        dt("Fluid particles", String(e.n_fluid)),
        dt("Steps", h("span", { id: "est-steps" }, String(e.n_steps))),
        dt("dt (s)", fmt(e.dt_s, 4)),
        dt("Particle-steps", fmt(e.particle_steps, 3)),
        dt("Expected time", h("span", { id: "est-time" }, duration(e.expected_minutes * 60) || "< 1 s")),
        dt("Throughput (particle-steps/s)", `${fmt(e.throughput_particle_steps_per_s, 3)} (${e.throughput_source})`)),
      h("dl", { class: "summary inline", id: "est-groups", "aria-label": "Dimensionless groups" },
        Object.entries(g).map(([k, v]) => dt(GROUP_LABELS[k] ?? k, v === null ? "∞" : fmt(v, 3)))),
      e.warnings.length ? h("div", { class: "warnings", id: "est-warnings" }, h("ul", {}, e.warnings.map((w) => h("li", {}, w)))) : null,
    ].filter(Boolean));
  }

  form.addEventListener("input", changed);
  form.addEventListener("change", changed);
  function load(values) {
    for (const [name, input] of inputs) {
      const p = specs.get(name);
      if (p.type === "bool") input.checked = !!values[name];
      else input.value = shown(values[name], p.type);
    }
    changed();
  }
  reset.addEventListener("click", () => load(base));
  literal?.addEventListener("click", () => { nameInput.value = "Table 3"; load(table3); });

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    if (submit.disabled) return;
    const { values } = read();
    if (okFor !== JSON.stringify(request(values))) return;
    submit.disabled = true;
    status.set(parent ? "Starting the re-run…" : "Starting the run…");
    try {
      let accepted;
      if (parent) {
        accepted = await api(`/simulations/${parent.id}/rerun`, { method: "POST", json: { changes: request(values) }, signal });
      } else {
        accepted = await api("/simulations", { method: "POST", signal, json: {
          parameters: request(values), new_run: false, name: nameInput.value.trim(), notes: notesInput.value } });
      }
      const q = accepted.existing ? new URLSearchParams({ existing: "1" }) : undefined;
      ctx.navigate(`/runs/${accepted.simulation.id}`, q);
    } catch (err) {
      if (err.name === "AbortError") return;
      clearErrors();
      if (err instanceof ApiError && err.status === 422) {
        showProblems(parameterProblems(err, names));
        status.set("The API refuses these parameters; see the marked fields.", "error");
      } else {
        status.set(`Could not start the run: ${err.message}`, "error");
        submit.disabled = false;
      }
    }
  });

  view.append(
    h("div", { class: "title-row" },
      h("h2", {}, parent ? `Re-run #${parent.id} with changes` : "New pore-scale run"),
      parent ? h("a", { href: `#/runs/${parent.id}` }, `← run #${parent.id}`) : h("a", { href: "#/runs" }, "← all runs")),
    h("p", { class: "lead" }, parent
      ? "The form holds the parent's parameters; only what you change is sent, and the new run links back to its parent."
      : "The form opens on the paper's Figure 7 run: its geometry and resolution, constant rate, deposition and re-entrainment (SI units; "
        + "each field's hint gives Table 3's value, and \"Table 3 (literal values)\" loads them all). The estimate follows every change."),
    h("div", { class: "run-form-layout" }, form, estimateBox));
  showGeometry();
  await estimate();
}

function rangeText(p) {
  if (p.type === "bool" || p.choices || p.type === "list[float]") return "";
  const lo = p.minimum === null ? null : `${p.exclusive_minimum ? ">" : "≥"} ${p.minimum}`;
  const hi = p.maximum === null ? null : `≤ ${p.maximum}`;
  return [lo, hi].filter(Boolean).join(", ");
}

const dt = (term, value) => h("div", {}, h("dt", {}, term), h("dd", {}, value));
