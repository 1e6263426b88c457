// Run page, results: the series, snapshots and cell fit loaded and drawn, and the polling that
// follows a queued or running run to its end (never after the page is left).
import { api } from "../../api.js";
import { sleep } from "../../dom.js";
import { FINAL } from "../../runs.js";
import { drawCellFit } from "./cell-fit.js";
import { drawK } from "./permeability.js";
import { drawProgress } from "./progress.js";
import { drawSlider, showSnapshot } from "./snapshots.js";

const POLL_MS = 1000;
const MAX_POLL_MS = 10000;
const SERIES_EVERY_MS = 3000;

/** The single-cell fit of a succeeded run, or the reason there is none (page.cellFitReason). */
async function loadCellFit(page) {
  const sim = page.sim;
  page.cellFit = null;
  if (sim.status !== "succeeded") {
    page.cellFitReason = { text: FINAL.has(sim.status) ? `No fit: the run ${sim.status}.` : "The fit is made when the run finishes." };
    return;
  }
  if (sim.cell_fit_status === "failed") {  // known from the run itself: no 409 to ask for
    page.cellFitReason = { text: `No fitted curve: ${sim.cell_fit_message}` };
    return;
  }
  try {
    page.cellFit = await api(`/simulations/${page.id}/cell-fit`, { signal: page.signal });
    page.cellFitReason = null;
  } catch (err) {
    if (err.name === "AbortError") throw err;
    page.cellFitReason = { text: `No fitted curve: ${err.message}`, error: err.status !== 409 };
  }
}

/** Load the series and snapshot list (and, when final, the cell fit) and draw them. */
export async function loadResults(page, { final = false } = {}) {
  const [series, snapshots] = await Promise.all([
    api(`/simulations/${page.id}/series`, { signal: page.signal }), api(`/simulations/${page.id}/snapshots`, { signal: page.signal })]);
  if (final) await loadCellFit(page);
  page.series = series;
  const newSnapshot = snapshots.length !== page.snapshots.length;
  page.snapshots = snapshots;
  drawSlider(page);
  drawCellFit(page);
  await drawK(page);
  if (newSnapshot && (page.followLatest || page.shownIndex === null)) await showSnapshot(page);
}

// Poll until the run is final; then load the final results once, and only then say so.
export async function followRun(page) {
  const poll = { lastResults: Date.now(), failures: 0 };
  while (!FINAL.has(page.sim.status)) {
    await sleep(poll.failures ? Math.min(MAX_POLL_MS, POLL_MS * 2 ** poll.failures) : POLL_MS, page.signal);
    if (!(await pollOnce(page, poll))) return;
  }
  page.ui.liveBox.dataset.final = "loading";
  await loadResults(page, { final: true });
  page.ui.liveBox.dataset.final = "1";
  page.followLatest = false;
}

/** One poll: the run again, and its results every SERIES_EVERY_MS. False: stop following. */
async function pollOnce(page, poll) {
  try {
    page.sim = await api(`/simulations/${page.id}`, { signal: page.signal });
    if (poll.failures) page.ui.liveStatus.set("");
    poll.failures = 0;
    drawProgress(page);
    if (!FINAL.has(page.sim.status) && Date.now() - poll.lastResults > SERIES_EVERY_MS) {
      poll.lastResults = Date.now();
      await loadResults(page);
    }
  } catch (err) {
    if (err.name === "AbortError") return false;
    poll.failures++;
    page.ui.liveStatus.set(`Lost contact with the API (${err.message}); retrying.`, "error");
    if (err.status === 404 || err.status === 401) return false;
  }
  return true;
}
