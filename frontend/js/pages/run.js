// Page 5b: one pore-scale run. Live progress (polled while queued or running, never after the
// page is left), K(t)/K_init with the fitted single-cell curve (15), particle snapshots as in
// the paper's Figures 4-6 with a time slider and optional velocity arrows, cancel and re-run.
// Each section is a module of run/; they share one page object (the run, what is loaded, the
// elements in page.ui).
import { api } from "../api.js";
import { FINAL } from "../runs.js";
import { headerParts, showExistingNotice } from "./run/header.js";
import { permeabilitySection } from "./run/permeability.js";
import { actionsRow, drawProgress, liveSection } from "./run/progress.js";
import { followRun, loadResults } from "./run/results.js";
import { showSnapshot, snapshotSection } from "./run/snapshots.js";
import { summarySection } from "./run/summary.js";

export async function render(view, ctx) {
  const id = Number(ctx.params[0]);
  const sim = await api(`/simulations/${id}`, { signal: ctx.signal });
  const page = newPage(ctx, id, sim);
  view.append(...[...headerParts(page), liveSection(page), actionsRow(page), summarySection(page),
    permeabilitySection(page), snapshotSection(page)].filter(Boolean));
  if (ctx.query.get("existing") === "1") showExistingNotice(page);
  drawProgress(page);
  await openResults(page);
}

/** The state the sections share: the run as last fetched, what is loaded, and the elements. */
function newPage(ctx, id, sim) {
  return {
    id, ctx, signal: ctx.signal, sim,
    mayManage: ctx.canWrite && (ctx.user.role === "admin" || ctx.user.id === sim.owner_id),
    series: null, snapshots: [], cellFit: null, cellFitReason: null, followLatest: true, shownIndex: null,
    snapSeq: 0, snapTimer: null, ui: {},
  };
}

/** A final run opens on its last snapshot; an unfinished one is followed until it ends. */
async function openResults(page) {
  if (FINAL.has(page.sim.status)) {
    await loadResults(page, { final: true });
    page.followLatest = false;
    if (!page.snapshots.length) await showSnapshot(page);
    page.ui.liveBox.dataset.final = "1";
    return;
  }
  await loadResults(page);
  if (!page.snapshots.length) await showSnapshot(page);
  followRun(page).catch((err) => {
    if (err?.name === "AbortError" || !page.ctx.alive()) return;
    page.ui.liveStatus.set(`Stopped following the run: ${err.message}`, "error");
  });
}
