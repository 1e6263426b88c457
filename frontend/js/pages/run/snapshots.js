// Run page, particle snapshots section: the time slider, the velocity-arrow toggle, and loading
// the chosen snapshot (stale answers dropped).
import { api } from "../../api.js";
import { fmt, h, statusLine } from "../../dom.js";
import { purge } from "../../plot.js";
import { FINAL, ms } from "../../runs.js";
import { drawSnapshot } from "./snapshot-plot.js";
import { drawSnapshot3d } from "./snapshot-plot-3d.js";
import { timeScaleSeconds } from "./time-axis.js";

const MAX_PARTICLES = 20000;
const MAX_PARTICLES_3D = 200000;   // a slice needs every particle of its plane: no subset
const SLIDER_SETTLE_MS = 120;

export function snapshotSection(page) {
  const ui = page.ui;
  ui.slider = h("input", { type: "range", id: "snapshot-slider", min: 0, max: 0, step: 1, value: 0, disabled: true });
  ui.sliderLabel = h("output", { id: "snapshot-label", for: "snapshot-slider" });
  ui.arrows = h("input", { type: "checkbox", id: "show-velocity" });
  ui.snapPlot = h("div", { id: "snapshot-plot", class: "plot snapshot", role: "img", "aria-label": "Particle snapshot coloured by C/C_in" });
  ui.snapStatus = statusLine({ id: "snapshot-status" });
  ui.slider.addEventListener("input", () => onSliderInput(page));
  ui.arrows.addEventListener("change", () => showSnapshot(page));
  if (page.sim.dimension === 3) return snapshotSection3d(page);
  return h("section", { "aria-labelledby": "snap-h" }, h("h3", { id: "snap-h" }, "Particle snapshots"),
    h("div", { class: "snapshot-controls" },
      h("div", { class: "field slider-field" }, h("label", { for: "snapshot-slider" }, "Snapshot (injection time)"), ui.slider, ui.sliderLabel),
      h("label", { class: "check", for: "show-velocity" }, ui.arrows, "velocity arrows")),
    ui.snapPlot, ui.snapStatus,
    h("p", { class: "hint" }, "Pore space coloured by C/C_in, deposits near-black, grains and walls grey; equal scales on both axes."));
}

/** A 3-D run's snapshots: the time slider, a slice normal to z with its own slider, and the
 *  3-D view of deposits among the grains. */
function snapshotSection3d(page) {
  const ui = page.ui;
  ui.zSlider = h("input", { type: "range", id: "slice-slider", min: 0, max: 0, step: 1, value: 0, disabled: true });
  ui.zLabel = h("output", { id: "slice-label", for: "slice-slider" });
  ui.snapPlot.setAttribute("aria-label", "Slice of the particle snapshot normal to z");
  ui.snapPlot3d = h("div", { id: "snapshot-plot-3d", class: "plot snapshot", role: "img",
    "aria-label": "3-D view of the deposits among the grains, with a sample of the fluid" });
  ui.zSlider.addEventListener("input", () => {
    ui.zSlider.dataset.touched = "1";
    clearTimeout(page.snapTimer);
    page.snapTimer = setTimeout(() => { if (page.lastSnap) drawSnapshot3d(page, page.lastSnap); }, SLIDER_SETTLE_MS);
  });
  return h("section", { "aria-labelledby": "snap-h" }, h("h3", { id: "snap-h" }, "Particle snapshots"),
    h("div", { class: "snapshot-controls" },
      h("div", { class: "field slider-field" }, h("label", { for: "snapshot-slider" }, "Snapshot (injection time)"), ui.slider, ui.sliderLabel),
      h("div", { class: "field slider-field" }, h("label", { for: "slice-slider" }, "Slice (lattice plane normal to z)"), ui.zSlider, ui.zLabel)),
    ui.snapPlot, ui.snapStatus,
    h("p", { class: "hint" }, "The slice: the particles of one lattice plane, fluid coloured by speed (by C/C_in once flocs are "
      + "injected), deposits near-black, grain walls grey over the spheres' cross sections; equal scales on both axes."),
    ui.snapPlot3d,
    h("p", { class: "hint" }, "3-D view: the grains, every deposit particle, and one fluid particle in k (drag to turn it)."));
}

/** Moving the slider stops following the latest snapshot (unless moved onto it while running). */
function onSliderInput(page) {
  page.followLatest = !FINAL.has(page.sim.status) && Number(page.ui.slider.value) === page.snapshots.length - 1;
  drawSlider(page);
  clearTimeout(page.snapTimer);
  page.snapTimer = setTimeout(() => showSnapshot(page), SLIDER_SETTLE_MS);
}

/** The slider's range and label for page.snapshots (on the latest while following it). */
export function drawSlider(page) {
  const { slider, sliderLabel } = page.ui;
  const n = page.snapshots.length;
  slider.max = Math.max(0, n - 1);
  slider.disabled = n < 2;
  if (!n) { sliderLabel.textContent = "no snapshots yet"; return; }
  if (page.followLatest) slider.value = n - 1;
  const s = page.snapshots[Number(slider.value)];
  const scale = timeScaleSeconds(page);
  const star = scale ? `, t U / S = ${fmt(s.t / scale, 3)}` : "";
  sliderLabel.textContent = `t = ${ms(s.t)}${star} (${Number(slider.value) + 1} of ${n})`;
  slider.setAttribute("aria-valuetext", sliderLabel.textContent);
}

/** Load and draw the snapshot the slider points at; a newer call wins over an older one. */
export async function showSnapshot(page) {
  const { snapPlot, snapStatus } = page.ui;
  if (!page.snapshots.length) { showNoSnapshot(page); return; }
  const k = page.snapshots[Number(page.ui.slider.value)].index;
  const mine = ++page.snapSeq;
  snapPlot.dataset.loading = "1";
  snapStatus.set(`Loading snapshot ${k}…`);
  try {
    const three = page.sim.dimension === 3;
    const most = three ? MAX_PARTICLES_3D : MAX_PARTICLES;
    const snap = await api(`/simulations/${page.id}/snapshots/${k}?max_particles=${most}&velocity=${!three && page.ui.arrows.checked}`,
      { signal: page.signal });
    if (mine !== page.snapSeq) return;
    page.lastSnap = snap;
    await (three ? drawSnapshot3d(page, snap) : drawSnapshot(page, snap));
    if (mine !== page.snapSeq) return;
    page.shownIndex = k;
    delete snapPlot.dataset.loading;
    snapStatus.set(snapshotText(k, snap));
  } catch (err) {
    if (err.name === "AbortError" || mine !== page.snapSeq) return;
    delete snapPlot.dataset.loading;
    snapStatus.set(`Could not load snapshot ${k}: ${err.message}`, "error");
  }
}

function showNoSnapshot(page) {
  const { snapPlot, snapStatus } = page.ui;
  purge(snapPlot);
  const text = FINAL.has(page.sim.status) ? "This run has no snapshots." : "The first snapshot is taken at injection.";
  snapPlot.replaceChildren(h("p", { class: "hint empty-plot" }, text));
  snapStatus.set("");
}

function snapshotText(k, snap) {
  const deposits = snap.fields.kind.reduce((a, v) => a + (v === 2), 0);
  const partial = snap.n_returned < snap.n_total;
  return `Snapshot ${k}: t = ${ms(snap.t)}, ${snap.n_total} particles${partial ? ` (${snap.n_returned} drawn)` : ""}, `
    + `${deposits} deposit particles${partial ? " drawn" : ""}.`;
}
