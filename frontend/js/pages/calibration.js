// Page 3b: one calibration of the pore-scale deposition rule to an experiment (GET
// /calibrations/{id}): its progress while the sweep and the confirming run go, the design
// chart with the target (and its interval), the sweep points, the calibrated point and the
// confirming run, and the up-scaled prediction (21) over the measured curve; predictions at
// other rates. Polled until it has finished.
import { api, apiUrl } from "../api.js";
import { field, fmt, h, sleep, statusLine, table } from "../dom.js";
import { draw } from "../plot.js";
import { badge, FINAL } from "../runs.js";

const POLL_MS = 2000;
const ACTIVE = new Set(["sweeping", "confirming", "running"]);

/** Traces of the chart: sweep points, target band, calibrated point, confirming run. */
export function chartTraces(cal) {
  const name = Object.keys(cal.request.vary)[0];
  const pts = cal.points.filter((p) => p.k_fin_ratio !== null).sort((a, b) => a.values[name] - b.values[name]);
  const all = cal.points.map((p) => p.values[name]);
  const lo = Math.min(...all), hi = Math.max(...all);
  const t = cal.target.k_fin_ratio;
  const traces = [
    { type: "scatter", mode: "lines+markers", name: "sweep points", x: pts.map((p) => p.values[name]), y: pts.map((p) => p.k_fin_ratio),
      customdata: pts.map((p) => p.simulation_id), marker: { size: 8, color: "#1f4e9c" },
      hovertemplate: `${name} %{x:.4g}<br>K_fin/K_init %{y:.3f}<br>run #%{customdata}<extra></extra>` },
    { type: "scatter", mode: "lines", name: "target (21)", x: [lo, hi], y: [t.value, t.value], line: { color: "#d62728", dash: "dash" } },
  ];
  if (t.ci95_low !== null && t.ci95_high !== null) {
    traces.push({ type: "scatter", mode: "lines", name: "target 95 %", x: [lo, hi, hi, lo, lo],
      y: [t.ci95_low, t.ci95_low, t.ci95_high, t.ci95_high, t.ci95_low], fill: "toself",
      fillcolor: "rgba(214,39,40,0.12)", line: { width: 0 }, hoverinfo: "skip" });
  }
  const earlier = cal.result?.refinements ?? [];
  if (earlier.length) {
    traces.push({ type: "scatter", mode: "markers", name: "earlier confirming runs", x: earlier.map((r) => r[name]),
      y: earlier.map((r) => r.k_fin_ratio), marker: { size: 9, symbol: "star-open", color: "#8c564b" } });
  }
  const c = cal.result?.calibrated?.[name];
  if (c) {
    traces.push({ type: "scatter", mode: "markers", name: "calibrated", x: [c.value], y: [t.value],
      error_x: { type: "data", symmetric: false, array: [c.ci95_high - c.value], arrayminus: [c.value - c.ci95_low] },
      marker: { size: 12, symbol: "diamond", color: "#2ca02c" } });
  }
  const conf = cal.result?.confirmation;
  if (conf && c) {
    traces.push({ type: "scatter", mode: "markers", name: "confirming run", x: [c.value], y: [conf.k_fin_ratio.value],
      marker: { size: 11, symbol: "star", color: "#ff7f0e" } });
  }
  return traces;
}

export async function render(view, ctx) {
  const id = Number(ctx.params[0]);
  let cal = await api(`/calibrations/${id}`, { signal: ctx.signal });
  const name = Object.keys(cal.request.vary)[0];
  const live = statusLine({ id: "cal-status" });
  const chart = h("div", { id: "cal-chart", class: "plot", role: "img", "aria-label": `K_fin/K_init against ${name}` });
  const curve = h("div", { id: "cal-prediction", class: "plot", role: "img", "aria-label": "Predicted and measured K/K0" });
  const summary = h("div", { id: "cal-summary" });
  const pointsBox = h("div", { id: "cal-points" });
  const predictionsBox = h("div", { id: "cal-predictions" });
  view.append(
    h("div", { class: "title-row" }, h("h2", {}, cal.name ? `Calibration #${id}: ${cal.name}` : `Calibration #${id}`),
      h("div", { class: "links" }, h("a", { id: "cal-experiment", href: `#/experiments/${cal.experiment_id}` }, "← its experiment"),
        h("a", { href: apiUrl(`/calibrations/${id}`, { format: "csv" }), download: "" }, "summary CSV"),
        h("a", { href: apiUrl(`/calibrations/${id}`, { format: "csv", table: "points" }), download: "" }, "points CSV"))),
    h("p", { class: "lead" }, `The deposition rule's ${name} calibrated so that a pore-scale run gives the experiment's K_fin/K_init; `
      + "its τ U / S maps to the tube's τ through the Darcy velocity q/A and the length scale S the cell stands for."),
    live,
    h("section", { "aria-labelledby": "cal-chart-h" }, h("h3", { id: "cal-chart-h" }, "Design chart and target"), chart),
    h("section", { "aria-labelledby": "cal-pred-h" }, h("h3", { id: "cal-pred-h" }, "Prediction (21) over the measurement"), curve),
    h("section", { "aria-labelledby": "cal-sum-h" }, h("h3", { id: "cal-sum-h" }, "Result"), summary),
    h("section", { "aria-labelledby": "cal-pts-h" }, h("h3", { id: "cal-pts-h" }, "Sweep points"), pointsBox),
    h("section", { "aria-labelledby": "cal-other-h" }, h("h3", { id: "cal-other-h" }, "At another rate"), predictionsBox,
      ctx.canWrite ? predictionForm() : null),
    ctx.canWrite ? h("button", { type: "button", class: "secondary", id: "cal-cancel", hidden: !ACTIVE.has(cal.status), onClick: cancel }, "Cancel calibration") : null,
  );

  async function cancel() {
    try {
      cal = await api(`/calibrations/${id}/cancel`, { method: "POST", signal: ctx.signal });
      await drawAll();
    } catch (err) { live.set(err.message, "error"); }
  }

  async function drawAll() {
    const kind = cal.status === "succeeded" ? "ok" : cal.status === "failed" ? "error" : "info";
    live.set(cal.status === "failed" ? `Failed: ${cal.error}` : `${cal.status}: ${cal.progress_message} (${Math.round(cal.progress * 100)} %)`, kind);
    live.dataset.status = cal.status;
    const button = document.getElementById("cal-cancel");
    if (button) button.hidden = !ACTIVE.has(cal.status);
    const traces = chartTraces(cal);
    chart.dataset.points = String(traces[0].x.length);
    await draw(chart, traces, { margin: { t: 30, r: 16, b: 48, l: 64 }, height: 320,
      legend: { orientation: "h", x: 0, y: 1, yanchor: "bottom" },
      xaxis: { title: { text: name } }, yaxis: { title: { text: "K_fin/K_init" }, rangemode: "tozero" } });
    const p = cal.prediction;
    if (p) {
      const hours = p.time_s.map((t) => t / 3600);
      if (!curve.dataset.rmse) curve.replaceChildren();  // the hint drawn while it ran
      await draw(curve, [
        { type: "scatter", mode: "markers", name: "measured", x: hours, y: p.measured, marker: { size: 3, color: "#1f4e9c" } },
        { type: "scatter", mode: "lines", name: `predicted (RMSE ${fmt(p.rmse, 3)})`, x: hours, y: p.predicted, line: { color: "#ff7f0e", width: 2 } },
      ], { margin: { t: 30, r: 16, b: 48, l: 64 }, height: 320, legend: { orientation: "h", x: 0, y: 1, yanchor: "bottom" },
        xaxis: { title: { text: "time (h)" } }, yaxis: { title: { text: "K/K0" }, rangemode: "tozero" } });
      curve.dataset.rmse = String(p.rmse);
    } else {
      curve.replaceChildren(h("p", { class: "hint" }, cal.status === "failed" ? "No prediction: the calibration failed." : "The prediction appears when the confirming run has finished."));
    }
    const t = cal.target;
    const row = (label, e, digits = 4, unit = "") => [label, e ? fmt(e.value, digits) : "", e && e.ci95_low !== null && e.ci95_low !== undefined ? `${fmt(e.ci95_low, digits)} – ${fmt(e.ci95_high, digits)}` : "", unit];
    const rows = [row("target K_fin/K_init (21)", t.k_fin_ratio, 3), row("target τ", t.tau, 4, "s"), row(`target T (${t.variant})`, t.T, 4, "s")];
    const r = cal.result;
    if (r && cal.status === "succeeded") {
      rows.push(row(`calibrated ${name}`, r.calibrated[name], 4), row("τ U / S at that point (chart)", r.tau_star_map, 3),
        row("length scale S the cell stands for", r.length_scale_m, 3, "m"),
        row("confirming run K_fin/K_init", r.confirmation.k_fin_ratio, 3), row("confirming run τ U / S", r.confirmation.tau_star, 3),
        ["predicted τ", fmt(r.confirmation.tau_s, 4), "", "s"], ["prediction RMSE of K/K0", fmt(cal.prediction.rmse, 3), "", ""]);
    }
    summary.replaceChildren(h("div", { class: "table-wrap" }, table(["Quantity", "Value", "95 % interval", "Unit"], rows, { class: "compact", id: "cal-summary-table" })));
    pointsBox.replaceChildren(h("div", { class: "table-wrap" }, table([name, "Run", "Reused", "Status", "K_fin/K_init", "τ U / S"],
      cal.points.map((pt) => [fmt(pt.values[name], 4), h("a", { href: `#/runs/${pt.simulation_id}` }, `#${pt.simulation_id}`), pt.reused ? "yes" : "",
        badge(pt.status), fmt(pt.k_fin_ratio, 3), fmt(pt.tau_star, 3)]), { class: "compact", id: "cal-points-table" })));
  }

  async function drawPredictions() {
    const rows = await api(`/calibrations/${id}/predictions`, { signal: ctx.signal });
    predictionsBox.replaceChildren(rows.length ? h("div", { class: "table-wrap" }, table(
      ["#", "Rate (cm³/h)", "Status", "V_cr/U run", "K_fin/K_init", "τ (s)", "RMSE"],
      rows.map((p) => [p.id, fmt(p.rate_m3_s * 3.6e9, 4), badge(p.status), fmt(p.groups.V_cr_over_U, 4),
        fmt(p.result?.k_fin_ratio?.value, 3), fmt(p.result?.tau_s, 4), p.status === "failed" ? p.error : fmt(p.result?.rmse, 3)]),
      { class: "compact", id: "cal-predictions-table" })) : h("p", { class: "hint" }, "No prediction at another rate yet."));
    return rows;
  }

  function predictionForm() {
    const rate = h("input", { id: "pred-rate", name: "rate", type: "number", min: "0", step: "any", required: true });
    const status = statusLine({ id: "pred-status" });
    return h("form", { id: "pred-form", class: "inline-form", onSubmit: async (ev) => {
      ev.preventDefault();
      try {
        await api(`/calibrations/${id}/predictions`, { method: "POST", signal: ctx.signal, json: { rate_m3_s: Number(rate.value) / 3.6e9 } });
        status.set("Prediction queued.", "ok");
        await pollPredictions();
      } catch (err) { if (err.name !== "AbortError") status.set(err.message, "error"); }
    } }, field("Rate (cm³/h)", rate, "same fluid and medium; V_cr/U is divided by the rate ratio"),
    h("div", { class: "actions" }, h("button", { type: "submit" }, "Predict")), status);
  }

  async function pollPredictions() {
    let rows = await drawPredictions();
    while (rows.some((p) => ACTIVE.has(p.status))) {
      await sleep(POLL_MS, ctx.signal);
      rows = await drawPredictions();
    }
  }

  await drawAll();
  pollPredictions().catch(() => { /* aborted: the page was left */ });
  (async () => {
    while (!FINAL.has(cal.status)) {
      await sleep(POLL_MS, ctx.signal);
      try {
        cal = await api(`/calibrations/${id}`, { signal: ctx.signal });
        await drawAll();
      } catch (err) {
        if (err.name === "AbortError") return;
        live.set(`Could not refresh the calibration: ${err.message}`, "error");
      }
    }
  })().catch(() => { /* aborted */ });
}
