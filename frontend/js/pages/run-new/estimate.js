// New-run page, cost estimate: asked of the API after every change (debounced, stale answers
// dropped), drawn with the dimensionless groups and warnings; the submit button waits for it.
import { api } from "../../api.js";
import { definition as dt, fmt, h } from "../../dom.js";
import { duration, groupTerms, warningsBox } from "../../runs.js";
import { showGeometry } from "./form.js";
import { clearErrors, showProblems, showRefusal } from "./problems.js";
import { estimateParameters, readForm, request, runBody, same } from "./values.js";

const DEBOUNCE_MS = 300;
const GROUP_LABELS = { U: "U, Darcy velocity (m/s)", Re: "Re", Pe: "Pe", Ma: "Ma", V_cr_over_U: "V_cr / U",
  cell_Reynolds: "cell Reynolds c dx / ν", spacings_per_side: "spacings per cube side", K_estimate: "K estimated (m²)",
  U_estimate: "U estimated (m/s)", Ma_estimate: "Ma estimated", g_L_over_c2: "g L / c²", radius_over_dx: "smallest radius / dx",
  throat_spacings: "narrowest gap / dx" };

export function estimateSection(page) {
  const ui = page.ui;
  ui.estimateBox = h("section", { id: "estimate", class: "estimate", "aria-labelledby": "estimate-h", "aria-live": "polite", dataset: { state: "pending" } });
  ui.estimateNote = h("p", { id: "estimate-note", class: "hint" });
  ui.estimateBox.append(h("h3", { id: "estimate-h" }, "Cost estimate"), ui.estimateNote);
  return ui.estimateBox;
}

/** The estimate's state: pending | ok | error, with the note under its heading. */
function markEstimate(page, state, note) {
  page.ui.estimateBox.dataset.state = state;
  page.ui.estimateNote.textContent = note;
}

/** On input or change: the estimate is out of date until the debounced one answers. */
export function changed(page) {
  // A "change" event after "input" (leaving the field) changes nothing: keep the estimate.
  const now = readForm(page);
  if (page.okFor !== null && !now.problems.length && page.okFor === JSON.stringify(request(page, now.values))) return;
  showGeometry(page);
  page.ui.submit.disabled = true;
  page.okFor = null;
  markEstimate(page, "pending", "Updating…");
  clearTimeout(page.timer);
  page.timer = setTimeout(() => estimate(page), DEBOUNCE_MS);
}

export async function estimate(page) {
  const { ui } = page;
  const mine = ++page.seq;
  const { values, problems } = readForm(page);
  clearErrors(page);
  if (problems.length) {
    showProblems(page, problems);
    markEstimate(page, "error", "Out of date: fix the marked values.");
    ui.status.set("Fix the marked values.", "error");
    return;
  }
  const differing = markChanged(page, values);
  const signature = JSON.stringify(request(page, values));
  ui.status.set("Estimating the cost…");
  try {
    const answer = await api("/simulations/estimate", { method: "POST", json: runBody(page, estimateParameters(page, values)), signal: page.signal });
    if (mine !== page.seq) return;  // a newer change is on its way
    drawEstimate(page, answer.estimate);
    page.okFor = signature;
    markEstimate(page, "ok", "");
    ui.submit.disabled = false;
    ui.status.set(changesText(page, [...differing], values), "ok");
  } catch (err) {
    if (err.name === "AbortError" || mine !== page.seq) return;
    markEstimate(page, "error", "Out of date: these parameters are refused.");
    if (!showRefusal(page, err)) ui.status.set(`Could not estimate the cost: ${err.message}`, "error");
  }
}

/** Mark the fields whose value differs from the starting one; returns their names. */
function markChanged(page, values) {
  const differing = new Set(page.names.filter((n) => n in values && !same(values[n], page.base[n])));
  for (const [name, input] of page.inputs) input.closest(".field").classList.toggle("changed", differing.has(name));
  return differing;
}

/** The status line once estimated: what differs from the parent, Table 3 or Figure 7 (or that
 *  the steady-permeability preset is run as it is). */
function changesText(page, changes, values) {
  const { parent, startName } = page;
  if (parent) return changes.length ? `Changes from run #${parent.id}: ${changes.join(", ")}.` : `No changes: the re-run repeats run #${parent.id}.`;
  const sent = request(page, values);
  if (!Object.keys(sent).length) return page.dimension === 3 ? "The 3-D defaults as they are." : "Table 3 as it is (literal values).";
  if (page.steadySent && JSON.stringify(sent) === page.steadySent) {
    return "The steady permeability of one cell as it is.";
  }
  return changes.length ? `Changed from ${startName}: ${changes.join(", ")}.` : `${startName[0].toUpperCase()}${startName.slice(1)} as it is.`;
}

function drawEstimate(page, e) {
  const { estimateBox, estimateNote } = page.ui;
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
      groupTerms(e.dimensionless_groups ?? {}, GROUP_LABELS)),
    warningsBox("est-warnings", e.warnings),
  ].filter(Boolean));
}
