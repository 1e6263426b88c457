// Run page, one snapshot of a 3-D run: a slice through the box normal to z (the particles of
// one lattice plane coloured by speed, or C/C_in once deposition is on, with the spheres' cross
// sections), chosen by its own slider, and a 3-D view of the deposits among the grains with a
// sparse sample of the fluid coloured the same way.
import { fmt } from "../../dom.js";
import { draw, TOP_LEGEND } from "../../plot.js";

const WALL = "#9aa3ad";
const DEPOSIT = "#161616";
const SPEED_SCALE = "Viridis";
const C_SCALE = [[0, "#fff7d6"], [0.25, "#fed976"], [0.5, "#fd8d3c"], [0.75, "#e31a1c"], [1, "#800026"]];
const FLUID_3D_MAX = 4000;       // fluid markers drawn in the 3-D view (every k-th particle)
const SPHERE_MESH = 18;          // latitude steps of a sphere's surface (twice as many longitudes)
const MARGIN = { t: 36, r: 16, b: 48, l: 64 };
const um = (v) => v * 1e6;

/** The lattice planes z = (k + 1/2) dx of the box, the slider's range. */
export const planeCount = (snap) => Math.max(1, Math.round(snap.Lz / snap.dx));

/** Draw the slice (into ui.snapPlot) and the 3-D view (into ui.snapPlot3d). */
export async function drawSnapshot3d(page, snap) {
  const { snapPlot, snapPlot3d, zSlider, zLabel } = page.ui;
  snapPlot.querySelector(".empty-plot")?.remove();
  const planes = planeCount(snap);
  zSlider.max = planes - 1;
  zSlider.disabled = planes < 2;
  if (zSlider.dataset.touched !== "1") zSlider.value = Math.floor(planes / 2);
  const z0 = (Number(zSlider.value) + 0.5) * snap.dx;
  zLabel.textContent = `z = ${fmt(um(z0), 4)} µm (plane ${Number(zSlider.value) + 1} of ${planes})`;
  const colour = colourBy(snap);
  await draw(snapPlot, sliceTraces(snap, z0, colour), sliceLayout(snapPlot, snap, z0));
  await draw(snapPlot3d, volumeTraces(snap, colour), volumeLayout(snap));
  Object.assign(snapPlot.dataset, { index: String(snap.index), t: String(snap.t), nReturned: String(snap.n_returned),
    nTotal: String(snap.n_total), z: String(z0) });
  snapPlot3d.dataset.index = String(snap.index);
}

/** Fluid coloured by C/C_in once there is concentration, else by speed. */
function colourBy(snap) {
  const f = snap.fields;
  let anyC = false;
  for (let i = 0; i < f.kind.length && !anyC; i++) anyC = f.kind[i] === 0 && f.c_ratio[i] > 0;
  if (anyC) return { key: "c_ratio", title: "C/C_in", scale: C_SCALE, cmin: 0, cmax: 1, factor: 1 };
  let vmax = 0;
  for (let i = 0; i < f.kind.length; i++) if (f.kind[i] === 0) vmax = Math.max(vmax, f.speed[i]);
  return { key: "speed", title: "speed (mm/s)", scale: SPEED_SCALE, cmin: 0, cmax: vmax * 1e3 || 1, factor: 1e3 };
}

function sliceTraces(snap, z0, colour) {
  const f = snap.fields, half = 0.5 * snap.dx;
  const groups = { 0: { x: [], y: [], c: [] }, 1: { x: [], y: [] }, 2: { x: [], y: [] } };
  for (let i = 0; i < f.x.length; i++) {
    if (Math.abs(f.z[i] - z0) >= half) continue;
    const g = groups[f.kind[i]] ?? groups[1];
    g.x.push(um(f.x[i])); g.y.push(um(f.y[i]));
    if (f.kind[i] === 0) g.c.push(f[colour.key][i] * colour.factor);
  }
  const size = 7;
  return [
    { type: "scattergl", mode: "markers", name: "grain walls", x: groups[1].x, y: groups[1].y, marker: { size, color: WALL }, hoverinfo: "skip" },
    { type: "scattergl", mode: "markers", name: `fluid (${colour.title})`, x: groups[0].x, y: groups[0].y,
      marker: { size, color: groups[0].c, colorscale: colour.scale, cmin: colour.cmin, cmax: colour.cmax,
                colorbar: { title: { text: colour.title }, thickness: 14 } },
      hovertemplate: `%{x:.4g} µm, %{y:.4g} µm<br>${colour.title} %{marker.color:.3g}<extra>fluid</extra>` },
    { type: "scattergl", mode: "markers", name: "deposits", x: groups[2].x, y: groups[2].y, marker: { size, color: DEPOSIT },
      hovertemplate: "%{x:.4g} µm, %{y:.4g} µm<extra>deposit</extra>" },
  ];
}

/** The spheres' (and their periodic images') cross sections with the plane z = z0. */
function sphereSections(snap, z0) {
  const out = [];
  const style = { xref: "x", yref: "y", layer: "below", fillcolor: "#dfe3e8", line: { color: "#8a939e", width: 1 } };
  for (const s of snap.solid?.spheres ?? []) {
    for (const dz of [-snap.Lz, 0, snap.Lz]) {
      const d = s.z + dz - z0;
      if (Math.abs(d) >= s.radius) continue;
      const r = Math.sqrt(s.radius * s.radius - d * d);
      for (const dx of [-snap.Lx, 0, snap.Lx]) {
        for (const dy of [-snap.Ly, 0, snap.Ly]) {
          const x = s.x + dx, y = s.y + dy;
          if (x + r < 0 || x - r > snap.Lx || y + r < 0 || y - r > snap.Ly) continue;
          out.push({ ...style, type: "circle", x0: um(x - r), x1: um(x + r), y0: um(y - r), y1: um(y + r) });
        }
      }
    }
  }
  for (const b of snap.solid?.plates ?? []) {
    out.push({ ...style, type: "rect", x0: 0, x1: um(snap.Lx), y0: um(b.y_low), y1: um(b.y_high) });
  }
  return out;
}

function sliceLayout(div, snap, z0) {
  const width = Math.max(240, div.clientWidth - MARGIN.l - MARGIN.r - 80);
  const height = Math.min(520, width * snap.Ly / snap.Lx);
  div.style.height = `${height + MARGIN.t + MARGIN.b}px`;
  return {
    margin: MARGIN, showlegend: true, legend: TOP_LEGEND, shapes: sphereSections(snap, z0), plot_bgcolor: "#ffffff",
    xaxis: { title: { text: "x (µm), flow →" }, range: [0, um(snap.Lx)], showgrid: false, zeroline: false, constrain: "domain" },
    yaxis: { title: { text: "y (µm)" }, range: [0, um(snap.Ly)], showgrid: false, zeroline: false, scaleanchor: "x", scaleratio: 1,
             constrain: "domain" },
  };
}

/** A sphere's surface as a plotly surface trace (grey, translucent). */
function sphereSurface(s) {
  const x = [], y = [], z = [];
  for (let i = 0; i <= SPHERE_MESH; i++) {
    const th = Math.PI * i / SPHERE_MESH;
    const rx = [], ry = [], rz = [];
    for (let j = 0; j <= 2 * SPHERE_MESH; j++) {
      const ph = Math.PI * j / SPHERE_MESH;
      rx.push(um(s.x + s.radius * Math.sin(th) * Math.cos(ph)));
      ry.push(um(s.y + s.radius * Math.sin(th) * Math.sin(ph)));
      rz.push(um(s.z + s.radius * Math.cos(th)));
    }
    x.push(rx); y.push(ry); z.push(rz);
  }
  return { type: "surface", x, y, z, showscale: false, opacity: 0.35, hoverinfo: "skip", name: "grain",
    colorscale: [[0, "#b8c0c8"], [1, "#b8c0c8"]] };
}

function volumeTraces(snap, colour) {
  const f = snap.fields;
  const nFluid = f.kind.reduce((a, k) => a + (k === 0), 0);
  const every = Math.max(1, Math.ceil(nFluid / FLUID_3D_MAX));
  const fluid = { x: [], y: [], z: [], c: [] }, dep = { x: [], y: [], z: [] };
  let seen = 0;
  for (let i = 0; i < f.x.length; i++) {
    if (f.kind[i] === 2) { dep.x.push(um(f.x[i])); dep.y.push(um(f.y[i])); dep.z.push(um(f.z[i])); continue; }
    if (f.kind[i] !== 0 || seen++ % every) continue;
    fluid.x.push(um(f.x[i])); fluid.y.push(um(f.y[i])); fluid.z.push(um(f.z[i]));
    fluid.c.push(f[colour.key][i] * colour.factor);
  }
  return [
    ...(snap.solid?.spheres ?? []).map(sphereSurface),
    { type: "scatter3d", mode: "markers", name: `fluid, 1 in ${every} (${colour.title})`, x: fluid.x, y: fluid.y, z: fluid.z,
      marker: { size: 2, opacity: 0.5, color: fluid.c, colorscale: colour.scale, cmin: colour.cmin, cmax: colour.cmax }, hoverinfo: "skip" },
    { type: "scatter3d", mode: "markers", name: `deposits (${dep.x.length})`, x: dep.x, y: dep.y, z: dep.z,
      marker: { size: 3, color: DEPOSIT }, hovertemplate: "%{x:.4g}, %{y:.4g}, %{z:.4g} µm<extra>deposit</extra>" },
  ];
}

function volumeLayout(snap) {
  const axis = (label, L) => ({ title: { text: `${label} (µm)` }, range: [0, um(L)] });
  return { margin: { t: 24, r: 0, b: 0, l: 0 }, height: 480, showlegend: true, legend: TOP_LEGEND,
    scene: { xaxis: axis("x, flow", snap.Lx), yaxis: axis("y", snap.Ly), zaxis: axis("z", snap.Lz), aspectmode: "manual",
             aspectratio: { x: 1, y: snap.Ly / snap.Lx, z: snap.Lz / snap.Lx } } };
}
