// Follow a queued job to its end, showing its progress; the database is the source of truth.
import { api } from "./api.js";
import { sleep } from "./dom.js";

const FINAL = new Set(["succeeded", "failed", "cancelled"]);

/**
 * Poll job until final; status.set(...) shows progress. Returns the final job.
 * A cancel button (optional) asks the API to cancel and stays disabled while not running.
 */
export async function follow(job, { status, cancelButton, signal, label = job.kind }) {
  const onCancel = async () => {
    cancelButton.disabled = true;
    try { await api(`/jobs/${job.id}/cancel`, { method: "POST", signal }); }
    catch (err) { status.set(`cancel refused: ${err.message}`, "error"); }
  };
  if (cancelButton) { cancelButton.hidden = false; cancelButton.disabled = false; cancelButton.onclick = onCancel; }
  try {
    while (!FINAL.has(job.status)) {
      const pct = Math.round((job.progress ?? 0) * 100);
      status.set(`${label} ${job.status} ${pct} %${job.progress_message ? ` — ${job.progress_message}` : ""}`);
      await sleep(400, signal);
      job = await api(`/jobs/${job.id}`, { signal });
    }
  } finally {
    if (cancelButton) { cancelButton.hidden = true; cancelButton.onclick = null; }
  }
  return job;
}
