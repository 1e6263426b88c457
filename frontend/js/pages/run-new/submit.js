// New-run page, submit: start the run (or the re-run with its changes) once the estimate stands.
import { api } from "../../api.js";
import { clearErrors, showRefusal } from "./problems.js";
import { readForm, request, runBody } from "./values.js";

/** POST the run; the answer's run opens (with ?existing=1 when an identical one was found). */
async function startRun(page, changes) {
  const { parent, signal, ui } = page;
  if (parent) return api(`/simulations/${parent.id}/rerun`, { method: "POST", json: { changes }, signal });
  return api("/simulations", { method: "POST", signal, json: {
    ...runBody(page, changes), new_run: false, name: ui.nameInput.value.trim(), notes: ui.notesInput.value } });
}

export async function submitRun(page, ev) {
  const { parent, ui } = page;
  ev.preventDefault();
  if (ui.submit.disabled) return;
  const { values } = readForm(page);
  if (page.okFor !== JSON.stringify(request(page, values))) return;
  ui.submit.disabled = true;
  ui.status.set(parent ? "Starting the re-run…" : "Starting the run…");
  try {
    const accepted = await startRun(page, request(page, values));
    const q = accepted.existing ? new URLSearchParams({ existing: "1" }) : undefined;
    page.ctx.navigate(`/runs/${accepted.simulation.id}`, q);
  } catch (err) {
    if (err.name === "AbortError") return;
    clearErrors(page);
    if (!showRefusal(page, err)) {
      ui.status.set(`Could not start the run: ${err.message}`, "error");
      ui.submit.disabled = false;
    }
  }
}
