// Run page, permeability section: K(t)/K_init with the fitted single-cell curve, the time axis,
// the fit's table and the deposits per cell.
import { fmt, h, statusLine } from "../../dom.js";
import { draw, TOP_LEGEND } from "../../plot.js";
import { FINAL, ms } from "../../runs.js";
import { drawCells } from "./cells.js";
import { drawSlider } from "./snapshots.js";
import { onAxis, timeAxisSelect, timeScale } from "./time-axis.js";

/** A run whose K is the result (a 3-D run without deposition): K(t) in m2, not K/K_init. */
const absoluteK = (page) => page.sim.dimension === 3 && !page.sim.parameters.deposition;

export function permeabilitySection(page) {
  const ui = page.ui;
  if (absoluteK(page)) return permeabilitySection3d(page);
  ui.timeAxis = timeAxisSelect(page.sim);
  ui.kPlot = h("div", { id: "k-plot", class: "plot", role: "img", "aria-label": "K(t)/K_init of the run with the fitted single-cell curve" });
  ui.kStatus = statusLine({ id: "k-status" });
  ui.cellFitBox = h("div", { id: "cell-fit" });
  ui.cellPlot = h("div", { id: "cell-deposits-plot", class: "plot", role: "img", "aria-label": "Deposits per grain cell against time" });
  ui.onsetBox = h("p", { class: "hint", id: "cell-onsets" });
  ui.timeAxis.addEventListener("change", () => { drawK(page); drawSlider(page); });
  return h("section", { "aria-labelledby": "k-h" }, h("h3", { id: "k-h" }, "Permeability K(t)/K_init"),
    h("div", { class: "field inline-field" }, h("label", { for: "time-axis" }, "Time axis"), ui.timeAxis),
    ui.kPlot, ui.kStatus,
    h("h4", {}, "Single-cell fit (15)"), ui.cellFitBox,
    h("h4", {}, "Deposits per grain cell"), ui.cellPlot,
    ui.onsetBox);
}

/** A steady 3-D run: K(t) against time, levelling off to the run's permeability. */
function permeabilitySection3d(page) {
  const ui = page.ui;
  ui.timeAxis = h("select", { id: "time-axis", "aria-label": "Time axis" }, h("option", { value: "ms", selected: true }, "time (ms)"));
  ui.kPlot = h("div", { id: "k-plot", class: "plot", role: "img", "aria-label": "K(t) of the 3-D run" });
  ui.kStatus = statusLine({ id: "k-status" });
  return h("section", { "aria-labelledby": "k-h" }, h("h3", { id: "k-h" }, "Permeability K(t)"), ui.kPlot, ui.kStatus);
}

async function drawAbsoluteK(page) {
  const { ui } = page;
  const d = page.series?.data ?? {};
  const t = d.t ?? [], k = d.K ?? [];
  await draw(ui.kPlot, [{ type: "scattergl", mode: "lines+markers", name: "K (run)", x: t.map((v) => v * 1e3), y: k,
    marker: { size: 3, color: "#1f4e9c" }, line: { color: "#1f4e9c", width: 1.5 } }], {
    margin: { t: 40, r: 16, b: 48, l: 72 }, legend: TOP_LEGEND, xaxis: { title: { text: "time (ms)" } },
    yaxis: { title: { text: "K (m²)" }, rangemode: "tozero", exponentformat: "e" } });
  const soFar = FINAL.has(page.sim.status) ? "" : " so far (updated while the run goes)";
  const st = page.sim.summary?.steady;
  const note = !st ? "" : st.reached ? ` Steady mode: levelled off at ${ms(st.t_stop)}, before t_end.` : " Steady mode: not levelled off by t_end.";
  const last = k.length ? ` K = ${fmt(k[k.length - 1], 4)} m².` : "";
  ui.kStatus.set(`${page.series?.n_samples ?? 0} samples${soFar}.${last}${note}`);
}

/** Draw K/K_init (and the fit), its status line, then the deposits per cell. */
export async function drawK(page) {
  if (absoluteK(page)) { await drawAbsoluteK(page); return; }
  const { ui } = page;
  const d = page.series?.data ?? {};
  const t = d.t ?? [], k = d.K_ratio ?? [];
  const ts = timeScale(page);
  const traces = kTraces(page, t, k, ts);
  ui.kPlot.dataset.axis = ui.timeAxis.value;
  await draw(ui.kPlot, traces, kLayout(t, k, ts));
  const soFar = FINAL.has(page.sim.status) ? "" : " so far (updated while the run goes)";
  ui.kStatus.set(`${page.series?.n_samples ?? 0} samples${soFar}.${steadyNote(page, ts)}${pairNote(page)}`);
  await drawCells(page, t, ts);
}

function kTraces(page, t, k, ts) {
  const traces = [{ type: "scattergl", mode: "lines+markers", name: "K/K_init (run)", x: t.map((v) => v * ts.f), y: k,
    marker: { size: 3, color: "#1f4e9c" }, line: { color: "#1f4e9c", width: 1.5 } }];
  const fit = page.cellFit?.report;
  if (fit?.curve?.x?.length) {
    traces.push({ type: "scatter", mode: "lines", name: "single-cell fit (15)", x: fit.curve.x.map((v) => v * ts.f), y: fit.curve.y,
      line: { color: "#d62728", width: 2, dash: "dash" } });
  }
  return traces;
}

function kLayout(t, k, ts) {
  const anyK = k.some((v) => v !== null && Number.isFinite(v));
  const empty = t.length ? "K/K_init starts at injection (t = 0)" : "No samples yet";
  return {
    margin: { t: 40, r: 16, b: 48, l: 64 }, legend: TOP_LEGEND,
    xaxis: { title: { text: ts.label }, zeroline: true },
    yaxis: { title: { text: "K/K_init" }, rangemode: "tozero" },
    annotations: anyK ? [] : [{ text: empty, showarrow: false, xref: "paper", yref: "paper", x: 0.5, y: 0.5 }],
  };
}

/** A paired run (lattice_pair): K is the two lattices' mean; their half-difference is the
 *  lattice-placement error left in each. */
function pairNote(page) {
  const pair = page.sim.summary?.lattice_pair;
  const k = page.sim.summary?.K_final;
  if (!pair || k == null || pair.K_relative_half_difference == null) return "";
  return ` K = ${fmt(k, 5)} m², the mean of two lattices offset dx/8 and 3dx/8 (they differ by ±${fmt(100 * pair.K_relative_half_difference, 2)} %).`;
}

/** Steady mode's outcome: where the run stopped, or that it reached t_end still moving. */
function steadyNote(page, ts) {
  const st = page.sim.summary?.steady;
  if (!st) return "";
  if (st.reached) {
    return ` Steady mode: levelled off at ${onAxis(page, st.t_stop, ts)} (K spread ${fmt(100 * st.K_spread, 2)} % over the last ${fmt(100 * st.window, 2)} % of the run), before t_end.`;
  }
  const drift = st.K_drift == null ? "" : `, drift ${fmt(100 * st.K_drift, 2)} %`;
  return ` Steady mode: not levelled off by t_end (K spread ${fmt(100 * st.K_spread, 2)} %${drift}; tolerance ${fmt(100 * st.tolerance, 2)} %).`;
}
