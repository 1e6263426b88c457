// Experiment page, shared by its forms: a submit that keeps its button disabled while it works,
// and a queued job followed to its stored result.
import { api } from "../../api.js";
import { follow } from "../../jobs.js";

/** Run work with the button disabled; an error (not an abort) goes to the status line. */
export async function whileBusy(button, status, work) {
  button.disabled = true;
  try {
    await work();
  } catch (e) {
    if (e.name !== "AbortError") status.set(e.message, "error");
  } finally { button.disabled = false; }
}

/** Follow the job (progress on status, cancellable) to its result; an Error if it did not succeed. */
export async function jobResult(job, { status, cancelButton, signal, label, what }) {
  const done = await follow(job, { status, cancelButton, signal, label });
  if (done.status !== "succeeded") throw new Error(`${what} ${done.status}${done.error ? `: ${done.error}` : ""}`);
  return api(done.result_url.replace(/^\/api\/v1/, ""), { signal });
}
