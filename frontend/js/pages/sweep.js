// Page 5d: one sweep and its design chart: K_fin/K_init and τ U / S of every finished point
// against the first varied parameter, one line per value of the second (all from the API's
// GET /sweeps/{id}); polled while points are queued or running.
import { api } from "../api.js";
import { fmt, h, sleep, statusLine, table } from "../dom.js";
import { draw } from "../plot.js";
import { badge, FINAL } from "../runs.js";

const POLL_MS = 3000;

/** Traces of one chart: y(point) against the first varied name, grouped by the second. */
export function chartTraces(sweep, y) {
  const [xName, groupName] = Object.keys(sweep.varied);
  const groups = new Map();
  for (const p of sweep.points) {
    const key = groupName ? p.values[groupName] : null;
    if (!groups.has(key)) groups.set(key, []);
    groups.get(key).push(p);
  }
  return [...groups.entries()].sort((a, b) => (a[0] ?? 0) - (b[0] ?? 0)).map(([key, pts]) => {
    const done = pts.filter((p) => p[y] !== null && p[y] !== undefined).sort((a, b) => a.values[xName] - b.values[xName]);
    return { type: "scatter", mode: "lines+markers", name: groupName ? `${groupName} = ${fmt(key, 3)}` : y,
      x: done.map((p) => p.values[xName]), y: done.map((p) => p[y]),
      customdata: done.map((p) => p.simulation_id), hovertemplate: `${xName} %{x}<br>%{y:.3g}<br>run #%{customdata}<extra></extra>` };
  });
}

export async function render(view, ctx) {
  const id = Number(ctx.params[0]);
  let sweep = await api(`/sweeps/${id}`, { signal: ctx.signal });
  const [xName] = Object.keys(sweep.varied);
  const kPlot = h("div", { id: "chart-k", class: "plot", role: "img", "aria-label": `K_fin/K_init against ${xName}` });
  const tauPlot = h("div", { id: "chart-tau", class: "plot", role: "img", "aria-label": `tau U / S against ${xName}` });
  const tableBox = h("div", { id: "sweep-points" });
  const live = statusLine({ id: "sweep-live" });
  view.append(
    h("div", { class: "title-row" }, h("h2", {}, sweep.name ? `Sweep #${id}: ${sweep.name}` : `Sweep #${id}`),
      h("div", { class: "links" }, h("a", { href: "#/sweeps" }, "← all sweeps"), h("a", { href: `#/runs?sweep_id=${id}` }, "its runs"))),
    h("p", { class: "lead" }, `Design chart over ${Object.keys(sweep.varied).join(" and ")}`
      + `${sweep.by_groups ? " (dimensionless groups)" : ""}: each point is a pore-scale run and its single-cell fit (15).`),
    live,
    h("section", { "aria-labelledby": "chart-h" }, h("h3", { id: "chart-h" }, "K_fin/K_init"), kPlot,
      h("h3", {}, "τ U / S"), tauPlot),
    h("section", { "aria-labelledby": "points-h" }, h("h3", { id: "points-h" }, "Points"), tableBox));

  async function drawAll() {
    const counts = Object.entries(sweep.status_counts).map(([k, v]) => `${v} ${k}`).join(", ");
    live.set(`${sweep.n_points} points: ${counts}.`);
    const layout = (title) => ({ margin: { t: 30, r: 16, b: 48, l: 64 }, height: 300,
      legend: { orientation: "h", x: 0, y: 1, yanchor: "bottom" },
      xaxis: { title: { text: xName }, type: xName.endsWith("over_U") || xName === "V_cr" ? "log" : "linear" },
      yaxis: { title: { text: title }, rangemode: "tozero" } });
    const kTraces = chartTraces(sweep, "k_fin_over_k_init");
    kPlot.dataset.points = String(kTraces.reduce((n, t) => n + t.x.length, 0));
    await draw(kPlot, kTraces, layout("K_fin/K_init"));
    await draw(tauPlot, chartTraces(sweep, "tau_dimensionless"), layout("τ U / S"));
    const names = Object.keys(sweep.varied);
    tableBox.replaceChildren(h("div", { class: "table-wrap" }, table(
      [...names, "Run", "Status", "K_fin/K_init", "τ U / S", "τ (ms)"],
      sweep.points.map((p) => [...names.map((n) => fmt(p.values[n], 4)),
        h("a", { href: `#/runs/${p.simulation_id}` }, `#${p.simulation_id}`), badge(p.status),
        p.k_fin_over_k_init === null ? "" : fmt(p.k_fin_over_k_init, 3),
        p.tau_dimensionless === null ? "" : fmt(p.tau_dimensionless, 3),
        p.tau_s === null ? "" : fmt(p.tau_s * 1e3, 3)]),
      { class: "compact", id: "sweep-table" })));
  }
  await drawAll();
  (async () => {
    while (sweep.points.some((p) => !FINAL.has(p.status))) {
      await sleep(POLL_MS, ctx.signal);
      try {
        sweep = await api(`/sweeps/${id}`, { signal: ctx.signal });
        await drawAll();
      } catch (err) {
        if (err.name === "AbortError") return;
        live.set(`Could not refresh the sweep: ${err.message}`, "error");
      }
    }
  })().catch(() => { /* aborted: the page was left */ });
}
