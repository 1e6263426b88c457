// Run page, one particle snapshot drawn as in the paper's Figures 4-6: fluid coloured by C/C_in,
// deposits, grains and walls, optional velocity arrows, at equal scales on both axes.
import { fmt } from "../../dom.js";
import { draw, TOP_LEGEND } from "../../plot.js";

const ARROW_COLUMNS = 28;
// C/C_in: light (clean fluid) to dark red (injected); deposits are near-black, grains grey.
const C_SCALE = [[0, "#fff7d6"], [0.25, "#fed976"], [0.5, "#fd8d3c"], [0.75, "#e31a1c"], [1, "#800026"]];
const WALL = "#9aa3ad";
const DEPOSIT = "#161616";
const MARGIN = { t: 36, r: 16, b: 48, l: 64 };
const COLORBAR_PX = 80;
const um = (v) => v * 1e6;
const umOrNull = (v) => (v === null ? null : um(v));

export async function drawSnapshot(page, snap) {
  const { snapPlot, arrows } = page.ui;
  const f = snap.fields;
  snapPlot.querySelector(".empty-plot")?.remove();
  const groups = groupByKind(f);
  const frame = fitFrame(snapPlot, snap, page.sim.parameters.dx);
  const traces = particleTraces(groups, frame);
  if (arrows.checked && f.vx) traces.push(velocityTrace(f, 0, snap.Lx));
  await draw(snapPlot, traces, snapshotLayout(snap, frame));
  snapPlot.dataset.index = String(snap.index);
  snapPlot.dataset.t = String(snap.t);
  snapPlot.dataset.nReturned = String(snap.n_returned);
  snapPlot.dataset.nTotal = String(snap.n_total);
}

/** Particles by kind: 0 fluid (with C/C_in), 1 grains and walls (and any unknown kind), 2 deposits. */
function groupByKind(f) {
  const groups = { 0: { x: [], y: [], c: [] }, 1: { x: [], y: [] }, 2: { x: [], y: [] } };
  for (let i = 0; i < f.x.length; i++) {
    const g = groups[f.kind[i]] ?? groups[1];
    g.x.push(f.x[i]); g.y.push(f.y[i]);
    if (f.kind[i] === 0) groups[0].c.push(f.c_ratio[i]);
  }
  return groups;
}

/** Size the div to the periodic domain [0, Lx] x [0, Ly] (equal scales), the colour bar beside
 *  the domain, and the markers to one particle spacing dx. Returns {size, domainEnd}. */
function fitFrame(snapPlot, snap, dx) {
  const spanX = snap.Lx, spanY = snap.Ly;
  const paperW = Math.max(240, snapPlot.clientWidth - MARGIN.l - MARGIN.r);
  const availW = paperW - COLORBAR_PX;
  const heightPx = Math.min(560, Math.max(140, availW * spanY / spanX));
  const plotW = Math.min(availW, heightPx * spanX / spanY);
  snapPlot.style.height = `${heightPx + MARGIN.t + MARGIN.b}px`;
  const pxPerM = plotW / spanX;
  return { size: Math.max(1.5, Math.min(14, pxPerM * dx * 1.05)), domainEnd: plotW / paperW };
}

function particleTraces(groups, { size, domainEnd }) {
  const fluid = groups[0];
  return [
    { type: "scattergl", mode: "markers", name: "grains / walls", x: groups[1].x.map(um), y: groups[1].y.map(um),
      marker: { size, color: WALL }, hoverinfo: "skip" },
    { type: "scattergl", mode: "markers", name: "fluid (C/C_in)", x: fluid.x.map(um), y: fluid.y.map(um),
      marker: { size, color: fluid.c, cmin: 0, cmax: 1, colorscale: C_SCALE,
                colorbar: { title: { text: "C/C_in" }, thickness: 14, len: 1, y: 0.5, x: domainEnd + 0.015, xanchor: "left" } },
      text: fluid.c.map((c) => `C/C_in ${fmt(c, 3)}`), hovertemplate: "%{x:.4g} µm, %{y:.4g} µm<br>%{text}<extra>fluid</extra>" },
    { type: "scattergl", mode: "markers", name: "deposits", x: groups[2].x.map(um), y: groups[2].y.map(um),
      marker: { size, color: DEPOSIT }, hovertemplate: "%{x:.4g} µm, %{y:.4g} µm<extra>deposit</extra>" },
  ];
}

function snapshotLayout(snap, { domainEnd }) {
  return {
    margin: MARGIN, showlegend: true, legend: TOP_LEGEND, shapes: solidShapes(snap),
    xaxis: { title: { text: "x (µm), flow →" }, range: [um(0), um(snap.Lx)], domain: [0, domainEnd], showgrid: false, zeroline: false, constrain: "domain" },
    yaxis: { title: { text: "y (µm)" }, range: [um(0), um(snap.Ly)], showgrid: false, zeroline: false, scaleanchor: "x", scaleratio: 1, constrain: "domain" },
    plot_bgcolor: "#ffffff",
  };
}

/** One fluid particle per cell of a coarse grid (ARROW_COLUMNS across [xmin, xmin + spanX]). */
function arrowParticles(f, xmin, cell) {
  const chosen = new Map();
  for (let i = 0; i < f.x.length; i++) {
    if (f.kind[i] !== 0) continue;
    const key = `${Math.floor((f.x[i] - xmin) / cell)},${Math.floor(f.y[i] / cell)}`;
    if (!chosen.has(key)) chosen.set(key, i);
  }
  return [...chosen.values()];
}

// Arrows on a coarse grid of fluid particles: one per cell, length by speed (largest = one cell).
function velocityTrace(f, xmin, spanX) {
  const cell = spanX / ARROW_COLUMNS;
  const chosen = arrowParticles(f, xmin, cell);
  let vmax = 0;
  for (const i of chosen) vmax = Math.max(vmax, Math.hypot(f.vx[i], f.vy[i]));
  const x = [], y = [];
  if (vmax > 0) for (const i of chosen) pushArrow(f, i, cell, vmax, x, y);
  return { type: "scatter", mode: "lines", name: `velocity (longest ${fmt(vmax * 1e3, 3)} mm/s)`, x: x.map(umOrNull),
    y: y.map(umOrNull), line: { color: "#0b3d91", width: 1 }, hoverinfo: "skip" };
}

/** Particle i's arrow (shaft and head, each ended by null): 0.9 cell long at speed vmax. */
function pushArrow(f, i, cell, vmax, x, y) {
  const speed = Math.hypot(f.vx[i], f.vy[i]);
  if (!(speed > 0)) return;
  const L = 0.9 * cell * speed / vmax, ux = f.vx[i] / speed, uy = f.vy[i] / speed;
  const x1 = f.x[i] + L * ux, y1 = f.y[i] + L * uy, head = 0.35 * L;
  const c = Math.cos(0.45), s = Math.sin(0.45);
  x.push(f.x[i], x1, null, x1 - head * (ux * c - uy * s), x1, x1 - head * (ux * c + uy * s), null);
  y.push(f.y[i], y1, null, y1 - head * (uy * c + ux * s), y1, y1 - head * (uy * c - ux * s), null);
}

/** The solid drawn under the particles, from the snapshot's own layout (snap.solid, metres):
 * its grains as discs and its plates as bands across the domain; nothing when it has none. */
function solidShapes(snap) {
  const style = { xref: "x", yref: "y", layer: "below", fillcolor: "#dfe3e8", line: { color: "#8a939e", width: 1 } };
  const solid = snap.solid || { grains: [], plates: [] };
  const grains = solid.grains.map((g) => ({ ...style, type: "circle",
    x0: um(g.x - g.radius), x1: um(g.x + g.radius), y0: um(g.y - g.radius), y1: um(g.y + g.radius) }));
  const plates = solid.plates.map((b) => ({ ...style, type: "rect", x0: 0, x1: um(snap.Lx), y0: um(b.y_low), y1: um(b.y_high) }));
  return [...grains, ...plates];
}
