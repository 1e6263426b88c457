// Experiment page, the curve and residual plots: measured K (flagged points, spikes and missing
// values marked), a published curve, the shown fits, segment bands; residuals of the shown fits.
import { fmt } from "../../dom.js";
import { draw } from "../../plot.js";
import { COLORS, fitLabel, fitX, flagText, pviToX, residualPoints, segmentScale, xMeasured } from "./curves.js";

/** Draw both plots for the current choices (x, y, overlay, shown fits). */
export async function redraw(page) {
  const { state } = page;
  const scale = state.y === "k" ? page.experiment.k0_md : 1;
  const xs = xMeasured(page);
  const ys = scale === 1 ? page.d.k_over_k0 : page.d.k_md;
  const traces = [measuredTrace(state, xs, ys), flaggedTrace(page, xs, ys), publishedTrace(page, scale),
    spikesTrace(page, xs, ys), missingTrace(page, xs)].filter(Boolean);
  const residualTraces = addFitTraces(page, scale, traces);
  const xTitle = state.x === "time" ? "time (h)" : "pore volumes injected";
  page.ui.plotStatus.set(pointsText(page));
  await drawMain(page, traces, xTitle);
  await drawResiduals(page, residualTraces, xTitle);
}

function measuredTrace(state, xs, ys) {
  return { type: "scattergl", mode: "markers", name: state.y === "k" ? "K measured (mD)" : "K/K0 measured",
    x: xs, y: ys, marker: { size: 3, color: "#1f4e9c" }, hovertemplate: "%{x:.4g}, %{y:.4g}<extra>measured</extra>" };
}

/** The points of the index list: x, y and the names of their flags. */
function flaggedPoints(page, list, xs, ys) {
  return { x: list.map((i) => xs[i]), y: list.map((i) => ys[i]), text: list.map((i) => flagText(page, page.d.flags[i])) };
}

function flaggedTrace(page, xs, ys) {
  const { flagged } = page;
  if (!flagged.length) return null;
  return { type: "scattergl", mode: "markers", name: `flagged (${flagged.length})`, ...flaggedPoints(page, flagged, xs, ys),
    marker: { size: 7, symbol: "x", color: "#e8590c" }, hovertemplate: "%{text}<extra>flagged</extra>" };
}

function spikesTrace(page, xs, ys) {
  const { spikes } = page;
  if (!spikes.length) return null;
  return { type: "scattergl", mode: "markers", name: `spikes (${spikes.length})`, ...flaggedPoints(page, spikes, xs, ys),
    marker: { size: 9, symbol: "diamond-open", color: "#c2255c", line: { width: 2 } }, hovertemplate: "%{text}<extra>spike</extra>" };
}

/** Missing values have no K: ticks on the x axis. */
function missingTrace(page, xs) {
  const { missing, d } = page;
  if (!missing.length) return null;
  return { type: "scatter", mode: "markers", name: `missing values (${missing.length})`,
    x: missing.map((i) => xs[i]), y: missing.map(() => 0), yaxis: "y", cliponaxis: false,
    text: missing.map((i) => `line ${d.source_line?.[i] ?? "?"}: ${flagText(page, d.flags[i])}`),
    marker: { size: 12, symbol: "line-ns-open", color: "#868e96", line: { width: 2 } }, hovertemplate: "%{text}<extra>missing</extra>" };
}

// Published curves are K/K0 against PVI; on the time axis they follow this log's PVI.
function publishedTrace(page, scale) {
  const published = page.publishedRuns.get(page.state.overlay);
  if (!published) return null;
  return { type: "scatter", mode: "lines+markers", name: `published: ${published.label}`, x: pviToX(page, published.pvi),
    y: published.k_over_k0.map((v) => v * scale), line: { color: "#7f7f7f", dash: "dot", width: 1.5 },
    marker: { size: 4, color: "#7f7f7f" }, hovertemplate: `%{x:.4g}, %{y:.4g}<extra>${published.first_author} ${published.year}</extra>` };
}

/** Each shown fit's curve onto traces (in its table colour); returns their residual traces. */
function addFitTraces(page, scale, traces) {
  const residualTraces = [];
  page.state.fits.forEach((fit, k) => {
    if (!page.state.shown.has(fit.id) || !fit.success) return;
    const color = COLORS[k % COLORS.length];
    traces.push({ type: "scatter", mode: "lines", name: fitLabel(fit), x: fitX(page, fit),
      y: fit.report.curve.y.map((v) => (v === null ? null : v * scale * segmentScale(page, fit))), line: { color, width: 2 } });
    const r = residualPoints(page, fit);
    if (r) residualTraces.push({ type: "scattergl", mode: "markers", name: fitLabel(fit), x: r.x, y: r.y, marker: { size: 3, color } });
  });
  return residualTraces;
}

function pointsText(page) {
  const { flagged, spikes, missing } = page;
  const parts = [flagged.length ? `${flagged.length} flagged (×)` : "", spikes.length ? `${spikes.length} spikes (◇, not fitted by default)` : "",
    missing.length ? `${missing.length} missing values (| on the axis, no K)` : ""].filter(Boolean);
  return `${page.n} points${parts.length ? `, ${parts.join(", ")}` : ""}.`;
}

// Segments (rate steps) as alternating bands with their rate written on top.
function segmentBands(page) {
  const segs = page.experiment.segments.length > 1 ? page.experiment.segments : [];
  const band = (seg) => (page.state.x === "time" ? [seg.t_start_s / 3600, seg.t_end_s / 3600] : [seg.pvi_start, seg.pvi_end]);
  const shapes = segs.map((seg, k) => ({ type: "rect", xref: "x", yref: "paper", x0: band(seg)[0], x1: band(seg)[1], y0: 0, y1: 1,
    fillcolor: k % 2 ? "rgba(31,78,156,0.07)" : "rgba(47,158,68,0.07)", line: { width: 0 }, layer: "below" }));
  const annotations = segs.map((seg) => ({ xref: "x", yref: "paper", x: (band(seg)[0] + band(seg)[1]) / 2, y: 1.02, showarrow: false,
    text: `segment ${seg.index}: ${fmt(seg.rate_cm3_h, 3)} cm³/h`, font: { size: 11 } }));
  return { shapes, annotations, count: segs.length };
}

async function drawMain(page, traces, xTitle) {
  const { mainPlot } = page.ui;
  const { shapes, annotations, count } = segmentBands(page);
  mainPlot.dataset.segments = String(count);
  await draw(mainPlot, traces, { shapes, annotations, xaxis: { title: { text: xTitle } },
    yaxis: { title: { text: page.state.y === "k" ? "K (mD)" : "K/K0" }, rangemode: "tozero" } });
}

async function drawResiduals(page, residualTraces, xTitle) {
  const { mainPlot, residualPlot } = page.ui;
  const any = residualTraces.length > 0;
  await draw(residualPlot, any ? residualTraces : [{ type: "scattergl", mode: "markers", x: [], y: [], name: "no fit shown" }],
    { xaxis: { title: { text: xTitle }, range: any ? undefined : mainPlot.layout?.xaxis?.range },
      yaxis: { title: { text: "residual" }, zeroline: true }, showlegend: residualTraces.length > 1,
      annotations: any ? [] : [{ text: "Show a fit to see its residuals", showarrow: false, xref: "paper", yref: "paper", x: 0.5, y: 0.5 }] });
}
