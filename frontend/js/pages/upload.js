// Page 2: choose a log, fill the metadata (defaults: the paper's tube), preview how it was
// read, then save. Every error the API returns is shown next to its field, or with the
// offending line of the file. Or choose several logs that share the metadata: they go to the
// batch endpoint in one request, and a table shows each file's outcome with its link.
import { api, ApiError, describe } from "../api.js";
import { field, fmt, h, setFieldError, statusLine, table } from "../dom.js";

// name, label, SI key, factor (form value * factor = SI), input attributes, hint.
const PSI = 6894.757293168;
const FIELDS = [
  ["name", "Name", "name", null, { type: "text", required: true, maxlength: 200 }],
  ["test_date", "Test date", "test_date", null, { type: "date" }],
  ["temperature_c", "Temperature (°C)", "temperature_c", 1, { type: "number", step: "any" }],
  ["rate_cm3_h", "Injection rate (cm³/h)", "rate_m3_s", 1e-6 / 3600, { type: "number", step: "any", min: 0 }, "leave empty when the log has a rate column"],
  ["viscosity_cp", "Mixture viscosity (cP)", "viscosity_pa_s", 1e-3, { type: "number", step: "any", min: 0 }, "or blend it from oil and heptane below"],
];
const TUBE = [
  ["tube_length_m", "Tube length (m)", "tube_length_m", 1, { type: "number", step: "any", min: 0, value: "18.3" }],
  ["tube_diameter_mm", "Inner diameter (mm)", "tube_inner_diameter_m", 1e-3, { type: "number", step: "any", min: 0, value: "6.2" }],
  ["porosity", "Porosity", "porosity", 1, { type: "number", step: "any", min: 0, max: 1, value: "0.27" }],
  ["pore_volume_cm3", "Pore volume (cm³)", "pore_volume_m3", 1e-6, { type: "number", step: "any", min: 0, placeholder: "computed" }, "empty: porosity × area × length"],
];
const BLEND = [
  ["oil_viscosity_cp", "Oil viscosity (cP)", "oil_viscosity_pa_s", 1e-3, { type: "number", step: "any", min: 0 }],
  ["heptane_viscosity_cp", "Heptane viscosity (cP)", "heptane_viscosity_pa_s", 1e-3, { type: "number", step: "any", min: 0 }],
  ["heptane_fraction", "Heptane fraction (0–1)", "heptane_fraction", 1, { type: "number", step: "any", min: 0, max: 1 }],
  ["heptane_fraction_basis", "Fraction basis", "heptane_fraction_basis", null, { options: ["", "volume", "mass"] }],
  ["viscosity_rule", "Blending rule", "viscosity_rule", null, { options: ["", "refutas", "arrhenius"] }],
];
const MORE = [
  ["back_pressure_psi", "Back pressure (psi)", "back_pressure_pa", PSI, { type: "number", step: "any", min: 0 }, "when the log has no outlet pressure"],
  ["baseline_start_min", "Baseline from (min)", "baseline_start_s", 60, { type: "number", step: "any", min: 0 }],
  ["baseline_end_min", "Baseline to (min)", "baseline_end_s", 60, { type: "number", step: "any", min: 0 }],
  ["k0_md", "K0 (mD)", "k0_m2", 9.869233e-16, { type: "number", step: "any", min: 0 }, "empty: from the baseline"],
  ["pressure_unit", "Pressure unit", "pressure_unit", null, { options: ["", "psi", "psia", "psig", "bar", "kPa", "MPa", "Pa"] }, "only when the file does not say"],
  ["time_unit", "Time unit", "time_unit", null, { options: ["", "s", "min", "h"] }],
  ["rate_unit", "Rate unit", "rate_unit", null, { options: ["", "cm3/h", "mL/h", "mL/min", "cm3/min", "m3/s"] }],
  ["date_order", "Date order", "date_order", null, { options: ["", "DMY", "MDY"] }],
  ["notes", "Notes", "notes", null, { textarea: true, maxlength: 5000 }],
];

function makeInput([name, , , , attrs]) {
  if (attrs.options) {
    return h("select", { id: `up-${name}`, name },
      attrs.options.map((o) => h("option", { value: o }, o || "(from the file / default)")));
  }
  if (attrs.textarea) return h("textarea", { id: `up-${name}`, name, rows: 2, maxlength: attrs.maxlength });
  const { value, ...rest } = attrs;
  const input = h("input", { id: `up-${name}`, name, ...rest });
  if (value !== undefined) { input.value = value; input.defaultValue = value; }
  return input;
}

export async function render(view, ctx) {
  const inputs = new Map();   // SI key -> input
  const specs = [...FIELDS, ...TUBE, ...BLEND, ...MORE];
  const build = (group) => group.map((spec) => {
    const input = makeInput(spec);
    input.dataset.key = spec[2];
    if (spec[3] !== null) input.dataset.factor = spec[3];
    inputs.set(spec[2], input);
    return field(spec[1], input, spec[5]);
  });
  const fileInput = h("input", { id: "up-file", name: "file", type: "file", required: true, accept: ".csv,.txt,.tsv,.dat,.xlsx,.ods,.xls,text/*" });
  const modeSingle = h("input", { type: "radio", name: "up-mode", id: "up-mode-single", value: "single", checked: true });
  const modeBatch = h("input", { type: "radio", name: "up-mode", id: "up-mode-batch", value: "batch" });
  const modeChoice = h("div", { class: "mode-choice", role: "radiogroup", "aria-label": "How many files" },
    h("label", {}, modeSingle, " One file, previewed before saving"),
    h("label", {}, modeBatch, " Several files with the same metadata (batch)"));
  const batch = () => modeBatch.checked;
  const fileHint = h("small", { id: "up-file-mode-hint", class: "hint" });
  const resultsBox = h("section", { id: "batch-results", "aria-labelledby": "batch-results-h", hidden: true });
  inputs.set("file", fileInput);
  const fileError = h("div", { id: "file-problem", class: "file-problem", role: "alert" });
  const generalError = h("div", { id: "general-problem", class: "file-problem", role: "alert" });
  const previewBox = h("section", { id: "preview", "aria-labelledby": "preview-h", hidden: true });
  const status = statusLine({ id: "upload-status" });
  const previewButton = h("button", { type: "button", id: "preview-button", class: "secondary" }, "Preview");
  const saveButton = h("button", { type: "submit", id: "save-button", disabled: true }, "Save experiment");
  let previewed = null;  // the form state the current preview belongs to
  let fileText = null;

  const form = h("form", { id: "upload-form", class: "upload", novalidate: true },
    h("fieldset", {}, h("legend", {}, "Log file"), modeChoice,
      field("Pressure log", fileInput, "CSV, text or a workbook (.xlsx, .ods) as exported by the lab"), fileHint, fileError),
    h("fieldset", {}, h("legend", {}, "Test"), build(FIELDS)),
    h("fieldset", {}, h("legend", {}, "Tube (defaults: the paper's tube)"), build(TUBE),
      h("p", { class: "hint" }, "Only values you change here are sent; otherwise the file's header block, then the paper's tube, apply.")),
    h("details", {}, h("summary", {}, "Blend the viscosity from oil and heptane"), h("div", { class: "grid" }, build(BLEND))),
    h("details", {}, h("summary", {}, "Baseline, units and notes"), h("div", { class: "grid" }, build(MORE))),
    generalError,
    h("div", { class: "actions" }, previewButton, saveButton, status));

  // Tube fields carry defaults: send them only once the user has changed them.
  for (const input of inputs.values()) {
    input.addEventListener("input", () => { input.dataset.dirty = "1"; invalidate(); });
    input.addEventListener("change", () => { input.dataset.dirty = "1"; invalidate(); });
  }

  function metadata() {
    const meta = {};
    for (const [key, input] of inputs) {
      if (key === "file") continue;
      const raw = input.value.trim();
      if (!raw) continue;
      if (TUBE.some((s) => s[2] === key) && !input.dataset.dirty) continue;
      meta[key] = input.dataset.factor ? Number(raw) * Number(input.dataset.factor) : raw;
    }
    return meta;
  }
  const signature = () => JSON.stringify([fileInput.files[0]?.name, fileInput.files[0]?.size,
                                           fileInput.files[0]?.lastModified, metadata()]);
  function invalidate() {
    if (previewed !== null && previewed !== signature()) {
      saveButton.disabled = true;
      previewBox.dataset.stale = "1";
      status.set("The form changed: preview again before saving.");
    }
  }

  function clearErrors() {
    for (const input of inputs.values()) setFieldError(input, "");
    fileError.replaceChildren(); generalError.replaceChildren();
  }

  function showError(err) {
    if (!(err instanceof ApiError)) { status.set(err.message, "error"); return; }
    status.set(err.status === 422 || err.status === 413 || err.status === 415
      ? "The file or the metadata cannot be used; see the messages marked below." : err.message, "error");
    for (const p of err.problems) {
      const text = p.message + (p.expected ? `; expected ${p.expected}` : "");
      const input = p.field && p.field !== "file" ? inputs.get(p.field) : null;
      if (input) setFieldError(input, text);
      if (p.line != null || p.field === "file" || p.field === "files" || [413, 415].includes(err.status)) {
        fileError.append(lineProblem(p, text));
      } else if (!input) {
        generalError.append(h("p", { class: "error" }, text));
      }
    }
    (form.querySelector("[aria-invalid=true]") ?? fileError.firstChild ?? generalError.firstChild)?.scrollIntoView?.({ block: "center" });
  }

  function lineProblem(p, text) {
    const box = h("div", { class: "line-problem" },
      h("p", { class: "error" }, p.line != null ? `Line ${p.line}${p.column ? `, column '${p.column}'` : ""}: ${text}` : text));
    if (p.line != null && fileText !== null) {
      const lines = fileText.split(/\r\n|\r|\n/);
      const from = Math.max(0, p.line - 2), to = Math.min(lines.length, p.line + 1);
      box.append(h("pre", { class: "excerpt", "aria-label": `lines ${from + 1} to ${to} of the file` },
        lines.slice(from, to).map((text, i) => h("span", { class: from + i + 1 === p.line ? "bad" : null },
          `${String(from + i + 1).padStart(5)}  ${text}\n`))));
    }
    return box;
  }

  function body() {
    const data = new FormData();
    data.append("file", fileInput.files[0]);
    data.append("metadata", JSON.stringify(metadata()));
    return data;
  }

  async function doPreview() {
    clearErrors();
    saveButton.disabled = true;
    previewed = null;
    previewBox.hidden = true;
    if (!fileInput.files[0]) { setFieldError(fileInput, "Choose the log file first."); status.set("", "info"); return; }
    if (!inputs.get("name").value.trim()) { setFieldError(inputs.get("name"), "A name is needed."); return; }
    const sig = signature();
    status.set("Reading the file…");
    previewButton.disabled = true;
    try {
      fileText = await fileInput.files[0].slice(0, 20e6).text().catch(() => null);
      const shown = await api("/experiments/preview", { method: "POST", form: body(), signal: ctx.signal });
      if (sig !== signature()) { status.set("The form changed while reading: preview again."); return; }
      drawPreview(shown);
      previewed = sig;
      saveButton.disabled = false;
      status.set(shown.existing_experiment_id
        ? `Already stored: saving opens experiment ${shown.existing_experiment_id}.`
        : `Read ${shown.n_points} points. Check the columns and units, then save.`, "ok");
    } catch (err) {
      if (err.name === "AbortError") return;
      showError(err);
    } finally { previewButton.disabled = false; }
  }

  function drawPreview(p) {
    const units = p.rows.units;
    const s = p.summary;
    const m = p.metadata;
    previewBox.replaceChildren(...[
      h("h3", { id: "preview-h" }, `Preview of ${p.filename}`),
      h("div", { class: "preview-grid" },
        h("div", {}, h("h4", {}, "Columns found"),
          table(["Column in the file", "Read as", "Unit", "Unit from"],
            p.parse.columns.map((c) => [c.name, c.role, c.unit ?? "", c.unit_source ?? ""]), { id: "preview-columns" }),
          h("p", { class: "hint" }, `Delimiter ${JSON.stringify(p.parse.delimiter)}, decimal ${JSON.stringify(p.parse.decimal_separator)}, encoding ${p.parse.encoding}.`)),
        h("div", {}, h("h4", {}, "Summary"),
          h("dl", { class: "summary", id: "preview-summary" },
            dt("Points", p.n_points), dt("Duration (h)", fmt(s.duration_s / 3600, 4)),
            dt("K0 (mD)", `${fmt(p.k0_md, 4)} (${s.k0_source})`), dt("Final K/K0", fmt(p.final_k_over_k0, 3)),
            dt("PVI at the end", fmt(p.pvi_end, 3)),
            dt("Viscosity (cP)", `${fmt(s.viscosity_pa_s * 1e3, 4)} (${s.viscosity_rule})`),
            dt("Pore volume (cm³)", `${fmt(s.pore_volume_m3 * 1e6, 4)} (${s.pore_volume_source})`),
            dt("Tube", `${fmt(m.tube_length_m, 4)} m × ${fmt(m.tube_inner_diameter_m * 1e3, 3)} mm, φ ${fmt(m.porosity, 3)}`),
            dt("Rate from", s.rate_source), dt("dP from", s.dp_source),
            dt("Flagged points", Object.entries(s.n_flagged ?? {}).filter(([, n]) => n).map(([k, n]) => `${k}: ${n}`).join(", ") || "none")))),
      p.warnings.length ? h("div", { class: "warnings" }, h("h4", {}, "Warnings"), h("ul", {}, p.warnings.map((w) => h("li", {}, w)))) : null,
      h("h4", {}, `First ${p.rows.data[p.rows.columns[0]]?.length ?? 0} rows`),
      h("div", { class: "table-wrap" }, table(p.rows.columns.map((c) => ROW_LABELS[c] ?? `${c} (${units[c]})`),
        (p.rows.data[p.rows.columns[0]] ?? []).map((_, i) => p.rows.columns.map((c) => fmt(p.rows.data[c][i], 5))),
        { id: "preview-rows", class: "compact" })),
    ].filter(Boolean));
    previewBox.hidden = false;
    delete previewBox.dataset.stale;
  }

  function setMode() {
    const many = batch();
    fileInput.multiple = many;
    inputs.get("name").required = !many;
    previewButton.hidden = many;
    previewBox.hidden = true;
    previewed = null;
    clearErrors();
    fileHint.textContent = many
      ? "Choose several files. Every value below applies to each of them; an empty name means each file's own block names it, else its file name."
      : "";
    saveButton.textContent = many ? "Upload the files" : "Save experiment";
    saveButton.disabled = many ? fileInput.files.length === 0 : true;
    status.set(many && fileInput.files.length ? `${fileInput.files.length} files chosen.` : "");
  }
  modeSingle.addEventListener("change", setMode);
  modeBatch.addEventListener("change", setMode);

  function batchBody() {
    const data = new FormData();
    for (const file of fileInput.files) data.append("files", file);
    data.append("metadata", JSON.stringify(metadata()));
    return data;
  }

  async function saveBatch() {
    const n = fileInput.files.length;
    if (!n) { setFieldError(fileInput, "Choose the log files first."); return; }
    saveButton.disabled = true;
    resultsBox.hidden = true;
    status.set(`Uploading ${n} file${n === 1 ? "" : "s"}…`);
    try {
      const result = await api("/experiments/batch", { method: "POST", form: batchBody(), signal: ctx.signal });
      drawBatch(result);
      const parts = [`${result.n_created} stored`];
      if (result.n_duplicates) parts.push(`${result.n_duplicates} already stored`);
      if (result.n_failed) parts.push(`${result.n_failed} refused`);
      status.set(`${result.n_files} files: ${parts.join(", ")}.`, result.n_failed ? "error" : "ok");
    } catch (err) {
      if (err.name === "AbortError") return;
      showError(err);
    } finally { saveButton.disabled = fileInput.files.length === 0; }
  }

  function drawBatch(result) {
    const OUTCOME = { 201: "stored", 409: "already stored", 413: "too large", 415: "unreadable", 422: "refused" };
    const rows = result.items.map((item) => {
      const e = item.experiment;
      let what;
      if (e) {
        what = [h("a", { href: `#/experiments/${e.id}` }, e.name),
                ` — ${e.n_points} points, K0 ${fmt(e.k0_md, 4)} mD, final K/K0 ${fmt(e.final_k_over_k0, 3)}`];
      } else if (item.detail?.existing_experiment_id != null) {
        const id = item.detail.existing_experiment_id;
        what = ["same file and metadata as ", h("a", { href: `#/experiments/${id}` }, `experiment ${id}`)];
      } else {
        what = h("span", { class: "error" }, describe(item.detail, item.status));
      }
      return h("tr", { dataset: { status: String(item.status) }, class: e ? "ok" : "bad" },
        h("td", { class: "num" }, String(item.index + 1)), h("td", {}, item.filename),
        h("td", {}, `${OUTCOME[item.status] ?? "not stored"} (${item.status})`), h("td", {}, what));
    });
    resultsBox.replaceChildren(h("h3", { id: "batch-results-h" }, "Files uploaded"),
      h("div", { class: "table-wrap" }, table(["#", "File", "Result", "Experiment or problem"], rows, { id: "batch-table" })));
    resultsBox.hidden = false;
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    if (saveButton.disabled) return;
    if (batch()) { clearErrors(); await saveBatch(); return; }
    clearErrors();
    saveButton.disabled = true;
    status.set("Saving…");
    try {
      const e = await api("/experiments", { method: "POST", form: body(), signal: ctx.signal });
      ctx.navigate(`/experiments/${e.id}`);
    } catch (err) {
      if (err.name === "AbortError") return;
      showError(err);
      saveButton.disabled = false;
    }
  });
  previewButton.addEventListener("click", doPreview);
  fileInput.addEventListener("change", () => {
    if (batch()) { setMode(); return; }
    const name = inputs.get("name");
    if (!name.value.trim() && fileInput.files[0]) name.value = fileInput.files[0].name.replace(/\.[^.]+$/, "");
    doPreview();
  });

  view.append(h("h2", {}, "Upload a pressure log"),
    h("p", { class: "lead" }, "Choose the file, fill what the file does not say, check the preview, then save."),
    form, previewBox, resultsBox);
}

const ROW_LABELS = { source_line: "Line", time_s: "t (s)", time_h: "t (h)", pvi: "PVI", p_in_pa: "P in (Pa)",
  p_out_pa: "P out (Pa)", dp_pa: "dP (Pa)", dp_psi: "dP (psi)", rate_cm3_h: "q (cm³/h)", k_md: "K (mD)",
  k_over_k0: "K/K0", flags: "Flags" };
const dt = (term, value) => [h("dt", {}, term), h("dd", {}, String(value ?? ""))];
