// Run page, progress: the live box (badge, bar, step detail, error) and the cancel / re-run actions.
import { api } from "../../api.js";
import { fmt, h, statusLine } from "../../dom.js";
import { badge, duration, FINAL, ms } from "../../runs.js";
import { drawSummary } from "./summary.js";

/** The live box; its elements go to page.ui. */
export function liveSection(page) {
  const ui = page.ui;
  ui.statusBadge = h("span", { id: "run-badge" });
  ui.progress = h("progress", { id: "run-progress", max: 1, value: 0, "aria-label": "Progress of the run" });
  ui.progressText = h("span", { id: "progress-text", class: "progress-text" });
  ui.progressDetail = h("p", { id: "progress-detail", class: "hint" });
  ui.runError = h("p", { id: "run-error", class: "error", role: "alert" });
  ui.liveStatus = statusLine({ id: "live-status" });
  ui.liveBox = h("section", { id: "run-live", "aria-labelledby": "live-h", dataset: { status: page.sim.status } },
    h("h3", { id: "live-h", class: "sr-only" }, "Progress"),
    h("div", { class: "progress-row" }, ui.statusBadge, ui.progress, ui.progressText), ui.progressDetail, ui.runError, ui.liveStatus);
  return ui.liveBox;
}

/** Cancel and re-run, for those who may write (the cancel button exists for everyone, unshown). */
export function actionsRow(page) {
  const { id, ctx, ui } = page;
  ui.actionStatus = statusLine({ id: "run-action-status" });
  ui.cancelButton = h("button", { type: "button", id: "cancel-run", class: "secondary", hidden: true,
    onClick: () => cancelRun(page) }, "Cancel run");
  if (!ctx.canWrite) return null;
  const rerunLink = h("a", { class: "button", id: "rerun-link", href: `#/runs/new?parent=${id}` }, "Re-run with changes");
  return h("div", { class: "actions" }, ui.cancelButton, rerunLink, ui.actionStatus);
}

/** Show page.sim's status, progress and errors, then its summary. */
export function drawProgress(page) {
  const { sim, ui } = page;
  ui.statusBadge.replaceChildren(badge(sim.status));
  ui.progress.value = sim.progress ?? 0;
  ui.progressText.textContent = `${Math.round((sim.progress ?? 0) * 1000) / 10} %`;
  recordProgress(ui.liveBox, sim);
  ui.progressDetail.replaceChildren(...progressParts(sim).flatMap((p, i) => (i ? [" · ", p] : [p])));
  ui.runError.textContent = sim.error ? `The run ${sim.status}: ${sim.error}` : "";
  ui.cancelButton.hidden = !page.mayManage || FINAL.has(sim.status);
  ui.cancelButton.disabled = sim.cancel_requested;
  drawSummary(page);
}

/** Status and progress on the live box's data, with the last 50 distinct progress values seen. */
function recordProgress(liveBox, sim) {
  liveBox.dataset.status = sim.status;
  liveBox.dataset.progress = String(sim.progress ?? 0);
  const seen = liveBox.dataset.seen ? liveBox.dataset.seen.split(",") : [];
  if (seen.at(-1) !== String(sim.progress)) liveBox.dataset.seen = [...seen, sim.progress].slice(-50).join(",");
}

/** The detail line's parts: steps, simulated time, speed, ETA, queue wait, cancel, message. */
function progressParts(sim) {
  const parts = [`step ${sim.steps_done} of ${sim.n_steps}`];
  if (sim.simulated_time_s !== null) parts.push(`simulated ${ms(sim.simulated_time_s)} of ${ms(sim.t_end_s)} injection`);
  if (sim.particle_steps_per_s) parts.push(h("span", { id: "run-speed" }, `${fmt(sim.particle_steps_per_s, 3)} particle-steps/s`));
  if (sim.eta_s !== null && sim.status === "running") parts.push(h("span", { id: "run-eta" }, `ETA ${duration(sim.eta_s)}`));
  if (sim.status === "queued") parts.push(`waiting for a worker (estimate ${duration((sim.estimate.expected_minutes ?? 0) * 60)})`);
  if (sim.cancel_requested && !FINAL.has(sim.status)) parts.push("cancel requested");
  if (sim.progress_message && !/^step \d/.test(sim.progress_message)) parts.push(sim.progress_message);
  return parts;
}

async function cancelRun(page) {
  const { ui } = page;
  ui.cancelButton.disabled = true;
  ui.actionStatus.set("Asking the worker to stop…");
  try {
    page.sim = await api(`/simulations/${page.id}/cancel`, { method: "POST", signal: page.signal });
    drawProgress(page);
    ui.actionStatus.set("Cancel requested: the run stops within a few seconds and keeps what it computed.", "ok");
  } catch (err) {
    if (err.name === "AbortError") return;
    ui.actionStatus.set(`Cancel refused: ${err.message}`, "error");
    ui.cancelButton.disabled = false;
  }
}
