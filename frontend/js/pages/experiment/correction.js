// Experiment page, "Correct metadata": fix viscosity, rate, tube or baseline without uploading
// again; the server derives the curve from the stored file.
import { api } from "../../api.js";
import { field, h, statusLine } from "../../dom.js";
import { whileBusy } from "./forms.js";

// 12 significant digits: a unit conversion shows 60, not 59.99999999999999.
const numberInput = (id, value) => h("input", { id, type: "number", step: "any",
  value: value == null || value === "" ? "" : String(Number(Number(value).toPrecision(12))) });
const valueOf = (el, factor) => (el.value === "" ? null : Number(el.value) * factor);

/** The inputs in display units (cP, cm³/h, m, mm, h), opened on the current metadata. */
function correctionInputs(meta, s) {
  return {
    viscosity: numberInput("fix-viscosity", meta.viscosity_pa_s != null ? meta.viscosity_pa_s * 1e3 : (s.viscosity_pa_s * 1e3)),
    rate: numberInput("fix-rate", meta.rate_m3_s != null ? meta.rate_m3_s * 3.6e9 : ""),
    length: numberInput("fix-length", meta.tube_length_m), diameter: numberInput("fix-diameter", meta.tube_inner_diameter_m * 1e3),
    start: numberInput("fix-baseline-start", meta.baseline_start_s != null ? meta.baseline_start_s / 3600 : ""),
    end: numberInput("fix-baseline-end", meta.baseline_end_s != null ? meta.baseline_end_s / 3600 : ""),
  };
}

/** The metadata fields (SI) whose wanted value differs from the current one (to 1e-9). */
function metadataChanges(inputs, meta, s) {
  const wanted = { viscosity_pa_s: valueOf(inputs.viscosity, 1e-3), rate_m3_s: valueOf(inputs.rate, 1 / 3.6e9),
    tube_length_m: valueOf(inputs.length, 1), tube_inner_diameter_m: valueOf(inputs.diameter, 1e-3),
    baseline_start_s: valueOf(inputs.start, 3600), baseline_end_s: valueOf(inputs.end, 3600) };
  const current = { viscosity_pa_s: meta.viscosity_pa_s ?? s.viscosity_pa_s, rate_m3_s: meta.rate_m3_s ?? null,
    tube_length_m: meta.tube_length_m, tube_inner_diameter_m: meta.tube_inner_diameter_m,
    baseline_start_s: meta.baseline_start_s ?? null, baseline_end_s: meta.baseline_end_s ?? null };
  const changes = {};
  for (const [k, v] of Object.entries(wanted)) {
    const c = current[k];
    if (v === null && c === null) continue;
    if (v !== null && c !== null && Math.abs(v - c) <= 1e-9 * Math.abs(c)) continue;
    changes[k] = v;
  }
  return changes;
}

async function saveCorrection(page, changes, reason, status) {
  status.set("Deriving the curve again from the stored file…");
  await api(`/experiments/${page.id}`, { method: "PATCH", signal: page.signal, json: { metadata: changes, reason: reason.value } });
  status.set("Corrected; fits made before are marked stale.", "ok");
  page.ctx.reload();
}

export function correctionSection(page) {
  const meta = page.experiment.metadata, s = page.experiment.summary;
  const inputs = correctionInputs(meta, s);
  const reason = h("input", { id: "fix-reason", type: "text", maxlength: 2000 });
  const status = statusLine({ id: "fix-status" });
  const button = h("button", { type: "submit", id: "fix-button" }, "Save correction");
  const form = h("form", { id: "fix-form", class: "inline-form", onSubmit: (ev) => {
    ev.preventDefault();
    const changes = metadataChanges(inputs, meta, s);
    if (!Object.keys(changes).length) { status.set("Nothing changed.", "error"); return undefined; }
    return whileBusy(button, status, () => saveCorrection(page, changes, reason, status));
  } }, field("Viscosity (cP)", inputs.viscosity), field("Rate (cm³/h)", inputs.rate, "empty: the log's rate column"),
  field("Tube length (m)", inputs.length), field("Tube inner diameter (mm)", inputs.diameter),
  field("Baseline from (h)", inputs.start), field("Baseline to (h)", inputs.end), field("Reason", reason),
  h("div", { class: "actions" }, button), status);
  return h("section", { "aria-labelledby": "fix-h" }, h("h3", { id: "fix-h" }, "Correct metadata"), form);
}
