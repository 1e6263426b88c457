// Page 5b: one pore-scale run. Live progress (polled while queued or running, never after the
// page is left), K(t)/K_init with the fitted single-cell curve (15), particle snapshots as in
// the paper's Figures 4-6 with a time slider and optional velocity arrows, cancel and re-run.
import { api, apiUrl } from "../api.js";
import { fmt, h, sleep, statusLine, table } from "../dom.js";
import { draw, purge } from "../plot.js";
import { badge, duration, FINAL, ms } from "../runs.js";

const POLL_MS = 1000;
const SERIES_EVERY_MS = 3000;
const MAX_PARTICLES = 20000;
const ARROW_COLUMNS = 28;
// C/C_in: light (clean fluid) to dark red (injected); deposits are near-black, grains grey.
const C_SCALE = [[0, "#fff7d6"], [0.25, "#fed976"], [0.5, "#fd8d3c"], [0.75, "#e31a1c"], [1, "#800026"]];
const WALL = "#9aa3ad";
const DEPOSIT = "#161616";
const TOP_LEGEND = { orientation: "h", x: 0, y: 1, yanchor: "bottom" };
const GROUP_LABELS = { U: "U (m/s)", Re: "Re", Pe: "Pe", Ma: "Ma", V_cr_over_U: "V_cr / U", cell_Reynolds: "cell Re" };

export async function render(view, ctx) {
  const id = Number(ctx.params[0]);
  const signal = ctx.signal;
  let sim = await api(`/simulations/${id}`, { signal });
  const mayManage = ctx.canWrite && (ctx.user.role === "admin" || ctx.user.id === sim.owner_id);
  const state = { series: null, snapshots: [], cellFit: null, cellFitReason: null, followLatest: true,
                  shownIndex: null, snapshot: null };

  // --- elements -------------------------------------------------------------------------
  const statusBadge = h("span", { id: "run-badge" });
  const progress = h("progress", { id: "run-progress", max: 1, value: 0, "aria-label": "Progress of the run" });
  const progressText = h("span", { id: "progress-text", class: "progress-text" });
  const progressDetail = h("p", { id: "progress-detail", class: "hint" });
  const runError = h("p", { id: "run-error", class: "error", role: "alert" });
  const liveStatus = statusLine({ id: "live-status" });
  const liveBox = h("section", { id: "run-live", "aria-labelledby": "live-h", dataset: { status: sim.status } },
    h("h3", { id: "live-h", class: "sr-only" }, "Progress"),
    h("div", { class: "progress-row" }, statusBadge, progress, progressText), progressDetail, runError, liveStatus);
  const actionStatus = statusLine({ id: "run-action-status" });
  const cancelButton = h("button", { type: "button", id: "cancel-run", class: "secondary", hidden: true, onClick: cancel }, "Cancel run");
  const rerunLink = ctx.canWrite ? h("a", { class: "button", id: "rerun-link", href: `#/runs/new?parent=${id}` }, "Re-run with changes") : null;
  const summaryBox = h("div", { id: "run-summary" });
  const kPlot = h("div", { id: "k-plot", class: "plot", role: "img", "aria-label": "K(t)/K_init of the run with the fitted single-cell curve" });
  const cellPlot = h("div", { id: "cell-deposits-plot", class: "plot", role: "img", "aria-label": "Deposits per grain cell against time" });
  // Time axis of the plots: t U / S (the similarity time, comparable between runs) or ms.
  // Constant-rate runs default to t U / S; constant-force runs (whose U is only known once
  // measured) to ms.
  const byRate = sim.parameters.drive === "rate";
  const timeAxis = h("select", { id: "time-axis", "aria-label": "Time axis" },
    h("option", { value: "dimensionless", selected: byRate }, "t U / S"),
    h("option", { value: "ms", selected: !byRate }, "injection time (ms)"));
  const kStatus = statusLine({ id: "k-status" });
  const cellFitBox = h("div", { id: "cell-fit" });
  const slider = h("input", { type: "range", id: "snapshot-slider", min: 0, max: 0, step: 1, value: 0, disabled: true });
  const sliderLabel = h("output", { id: "snapshot-label", for: "snapshot-slider" });
  const arrows = h("input", { type: "checkbox", id: "show-velocity" });
  const snapPlot = h("div", { id: "snapshot-plot", class: "plot snapshot", role: "img", "aria-label": "Particle snapshot coloured by C/C_in" });
  const snapStatus = statusLine({ id: "snapshot-status" });
  const noticeBox = h("div", { id: "run-notice" });

  view.append(...[
    h("div", { class: "title-row" }, h("h2", { id: "run-title" }, sim.name ? `Run #${id}: ${sim.name}` : `Run #${id}`),
      h("div", { class: "links" }, h("a", { href: "#/runs" }, "← all runs"),
        h("a", { href: `#/prediction?run=${id}` }, "Predict a slim-tube curve"),
        h("a", { href: apiUrl(`/simulations/${id}/series`, { format: "csv" }), download: "", id: "series-csv" }, "series CSV"),
        h("a", { href: apiUrl(`/simulations/${id}/config.toml`), download: "", id: "config-toml", title: "The parameters as the file `python -m worker.sph run` takes" }, "CLI config (TOML)"))),
    sim.notes ? h("p", { id: "run-notes", class: "notes" }, sim.notes) : null,
    sim.groups ? h("p", { id: "run-by-groups", class: "hint" }, "Specified by its dimensionless groups: ",
      Object.entries(sim.groups).filter(([, v]) => typeof v === "number").map(([k, v]) => `${k} = ${fmt(v, 4)}`).join(", "), ".") : null,
    noticeBox,
    h("p", { class: "lineage" },
      sim.parent_id ? ["Re-run of ", h("a", { id: "parent-link", href: `#/runs/${sim.parent_id}` }, `run #${sim.parent_id}`), ". "] : null,
      sim.sweep_id ? ["Part of ", h("a", { id: "sweep-link", href: `#/sweeps/${sim.sweep_id}` }, `sweep #${sim.sweep_id}`),
        sim.sweep_point ? ` (${Object.entries(sim.sweep_point).map(([k, v]) => `${k} = ${fmt(v, 4)}`).join(", ")})` : "", ". "] : null),
    liveBox,
    ctx.canWrite ? h("div", { class: "actions" }, cancelButton, rerunLink, actionStatus) : null,
    summaryBox,
    h("section", { "aria-labelledby": "k-h" }, h("h3", { id: "k-h" }, "Permeability K(t)/K_init"),
      h("div", { class: "field inline-field" }, h("label", { for: "time-axis" }, "Time axis"), timeAxis),
      kPlot, kStatus,
      h("h4", {}, "Single-cell fit (15)"), cellFitBox,
      h("h4", {}, "Deposits per grain cell"), cellPlot,
      h("p", { class: "hint", id: "cell-onsets" })),
    h("section", { "aria-labelledby": "snap-h" }, h("h3", { id: "snap-h" }, "Particle snapshots"),
      h("div", { class: "snapshot-controls" },
        h("div", { class: "field slider-field" }, h("label", { for: "snapshot-slider" }, "Snapshot (injection time)"), slider, sliderLabel),
        h("label", { class: "check", for: "show-velocity" }, arrows, "velocity arrows")),
      snapPlot, snapStatus,
      h("p", { class: "hint" }, "Pore space coloured by C/C_in, deposits near-black, grains and walls grey; equal scales on both axes.")),
  ].filter(Boolean));

  if (ctx.query.get("existing") === "1") {
    const again = ctx.canWrite ? h("button", { type: "button", id: "new-run-anyway", class: "secondary", onClick: newRunAnyway }, "Start a new run anyway") : null;
    noticeBox.replaceChildren(h("div", { class: "notice", role: "status" },
      h("p", {}, `A run with identical parameters already exists: this is run #${id} (${sim.status}). Nothing new was started.`), again));
  }

  // --- progress and summary --------------------------------------------------------------
  function drawProgress() {
    const pct = Math.round((sim.progress ?? 0) * 1000) / 10;
    statusBadge.replaceChildren(badge(sim.status));
    progress.value = sim.progress ?? 0;
    progressText.textContent = `${pct} %`;
    liveBox.dataset.status = sim.status;
    liveBox.dataset.progress = String(sim.progress ?? 0);
    const seen = liveBox.dataset.seen ? liveBox.dataset.seen.split(",") : [];
    if (seen.at(-1) !== String(sim.progress)) liveBox.dataset.seen = [...seen, sim.progress].slice(-50).join(",");
    const parts = [`step ${sim.steps_done} of ${sim.n_steps}`];
    if (sim.simulated_time_s !== null) parts.push(`simulated ${ms(sim.simulated_time_s)} of ${ms(sim.t_end_s)} injection`);
    if (sim.particle_steps_per_s) parts.push(h("span", { id: "run-speed" }, `${fmt(sim.particle_steps_per_s, 3)} particle-steps/s`));
    if (sim.eta_s !== null && sim.status === "running") parts.push(h("span", { id: "run-eta" }, `ETA ${duration(sim.eta_s)}`));
    if (sim.status === "queued") parts.push(`waiting for a worker (estimate ${duration((sim.estimate.expected_minutes ?? 0) * 60)})`);
    if (sim.cancel_requested && !FINAL.has(sim.status)) parts.push("cancel requested");
    if (sim.progress_message && !/^step \d/.test(sim.progress_message)) parts.push(sim.progress_message);
    progressDetail.replaceChildren(...parts.flatMap((p, i) => (i ? [" · ", p] : [p])));
    runError.textContent = sim.error ? `The run ${sim.status}: ${sim.error}` : "";
    cancelButton.hidden = !mayManage || FINAL.has(sim.status);
    cancelButton.disabled = sim.cancel_requested;
    drawSummary();
  }

  function drawSummary() {
    const p = sim.parameters;
    const e = sim.estimate ?? {};
    const geometry = p.geometry === "array" ? `array ${p.nx} × ${p.ny}, D ${fmt(p.D * 1e6, 4)} µm, S ${fmt(p.S * 1e6, 4)} µm`
      : `channel ${fmt(p.channel_width * 1e6, 4)} µm × ${fmt(p.channel_length * 1e6, 4)} µm`;
    const groups = Object.entries(sim.dimensionless_groups ?? {});
    summaryBox.replaceChildren(...[
      h("dl", { class: "summary inline", id: "run-facts" },
        dt("Geometry", geometry), dt("dx", `${fmt(p.dx * 1e6, 4)} µm`), dt("Particles", String(sim.n_particles)),
        dt("Steps", String(sim.n_steps)), dt("dt (s)", fmt(e.dt_s, 4)), dt("Injection time", ms(sim.t_end_s)),
        dt("Spin-up", ms(p.spinup_time)), dt("μ (Pa s)", fmt(p.mu, 4)), dt("V_cr (m/s)", fmt(p.V_cr, 4)),
        dt("C_cr/C_in", fmt(p.C_cr_ratio, 3)), dt("Created", (sim.created_at ?? "").slice(0, 19).replace("T", " ")),
        sim.finished_at ? dt("Finished", sim.finished_at.slice(0, 19).replace("T", " ")) : null,
        sim.deliveries > 1 ? dt("Deliveries", String(sim.deliveries)) : null,
        sim.resumed_from_steps.length ? dt("Resumed from step", sim.resumed_from_steps.join(", ")) : null),
      groups.length ? h("dl", { class: "summary inline", id: "run-groups", "aria-label": "Dimensionless groups" },
        groups.map(([k, v]) => dt(GROUP_LABELS[k] ?? k, v === null ? "∞" : fmt(v, 3)))) : null,
      sim.warnings.length ? h("div", { class: "warnings", id: "run-warnings" }, h("ul", {}, sim.warnings.map((w) => h("li", {}, w)))) : null,
      h("details", {}, h("summary", {}, "All parameters"), h("div", { class: "table-wrap" },
        table(["Parameter", "Value"], Object.entries(p).map(([k, v]) => [k, Array.isArray(v) ? v.map((x) => fmt(x, 4)).join(", ") : String(v)]),
          { class: "compact", id: "run-parameters" })))].filter(Boolean));
  }

  // --- K(t)/K_init ----------------------------------------------------------------------
  /** Seconds to the chosen axis: t U / S (scale = the run's S / U) or ms. */
  function timeScale() {
    const scale = state.cellFit?.time_scale_s ?? sim.summary?.time_scale_s ?? sim.estimate?.dimensionless_groups?.time_scale_s;
    if (timeAxis.value === "dimensionless" && scale) return { f: 1 / scale, label: "t U / S (S / U = " + ms(scale) + "); negative: spin-up" };
    return { f: 1e3, label: "injection time (ms); negative: spin-up" };
  }

  async function drawK() {
    const d = state.series?.data ?? {};
    const t = d.t ?? [], k = d.K_ratio ?? [];
    const ts = timeScale();
    const traces = [{ type: "scattergl", mode: "lines+markers", name: "K/K_init (run)", x: t.map((v) => v * ts.f), y: k,
      marker: { size: 3, color: "#1f4e9c" }, line: { color: "#1f4e9c", width: 1.5 } }];
    const fit = state.cellFit?.report;
    if (fit?.curve?.x?.length) {
      traces.push({ type: "scatter", mode: "lines", name: "single-cell fit (15)", x: fit.curve.x.map((v) => v * ts.f), y: fit.curve.y,
        line: { color: "#d62728", width: 2, dash: "dash" } });
    }
    const anyK = k.some((v) => v !== null && Number.isFinite(v));
    kPlot.dataset.axis = timeAxis.value;
    await draw(kPlot, traces, {
      margin: { t: 40, r: 16, b: 48, l: 64 }, legend: TOP_LEGEND,
      xaxis: { title: { text: ts.label }, zeroline: true },
      yaxis: { title: { text: "K/K_init" }, rangemode: "tozero" },
      annotations: anyK ? [] : [{ text: t.length ? "K/K_init starts at injection (t = 0)" : "No samples yet", showarrow: false, xref: "paper", yref: "paper", x: 0.5, y: 0.5 }],
    });
    kStatus.set(`${state.series?.n_samples ?? 0} samples${FINAL.has(sim.status) ? "" : " so far (updated while the run goes)"}.${steadyNote(ts)}`);
    await drawCells(t, ts);
  }

  /** Steady mode's outcome: where the run stopped, or that it reached t_end still moving. */
  function steadyNote(ts) {
    const st = sim.summary?.steady;
    if (!st) return "";
    if (st.reached) {
      const at = timeAxis.value === "dimensionless" ? fmt(st.t_stop * ts.f, 3) : ms(st.t_stop);
      return ` Steady mode: levelled off at ${at} (K spread ${fmt(100 * st.K_spread, 2)} % over the last ${fmt(100 * st.window, 2)} % of the run), before t_end.`;
    }
    return ` Steady mode: not levelled off by t_end (K spread ${fmt(100 * st.K_spread, 2)} % > ${fmt(100 * st.tolerance, 2)} %).`;
  }

  /** Deposit count of each grain cell: the cell-by-cell onset of the paper's Figure 5. */
  async function drawCells(t, ts) {
    const d = state.series?.data ?? {};
    const names = Object.keys(d).filter((c) => /^deposits_cell_\d+$/.test(c))
      .sort((a, b) => Number(a.split("_").at(-1)) - Number(b.split("_").at(-1)));
    const traces = names.map((c) => ({ type: "scattergl", mode: "lines", name: `cell ${Number(c.split("_").at(-1)) + 1}`,
      x: t.map((v) => v * ts.f), y: d[c], line: { width: 1.5 } }));
    cellPlot.dataset.cells = String(names.length);
    await draw(cellPlot, traces, {
      margin: { t: 40, r: 16, b: 48, l: 64 }, legend: TOP_LEGEND, height: 260,
      xaxis: { title: { text: ts.label } }, yaxis: { title: { text: "deposit particles" }, rangemode: "tozero" },
    });
    const onsets = sim.summary?.cell_onset_times;
    const onsetBox = view.querySelector("#cell-onsets");
    if (onsetBox) {
      onsetBox.textContent = Array.isArray(onsets) && onsets.length ? "Onset per cell (10 % of its deposit): " +
        onsets.map((v, i) => `cell ${i + 1}: ${v === null ? "none" : (timeAxis.value === "dimensionless" ? fmt(v * ts.f, 3) : ms(v))}`).join(", ") +
        (sim.summary.cell_onset_delay !== null && sim.summary.cell_onset_delay !== undefined ? `; mean delay between cells ${timeAxis.value === "dimensionless" ? fmt(sim.summary.cell_onset_delay * ts.f, 3) : ms(sim.summary.cell_onset_delay)}` : "") + "."
        : "";
    }
  }

  function drawCellFit() {
    if (state.cellFit) {
      const c = state.cellFit;
      const scaled = (v, scale) => (v === null || v === undefined ? null : v * scale);
      // A profile interval may be open on a side the data do not bound (that end null).
      const interval = (e, scale) => {
        const low = scaled(e.ci95_low, scale), high = scaled(e.ci95_high, scale);
        if (low === null && high === null) return "not identifiable";
        if (low === null) return `≤ ${fmt(high, 4)} (open below)`;
        if (high === null) return `≥ ${fmt(low, 4)} (open above)`;
        return `${fmt(low, 4)} … ${fmt(high, 4)}`;
      };
      const row = (label, e, scale, unit) => [label, fmt(scaled(e.value, scale), 4), interval(e, scale), unit];
      cellFitBox.replaceChildren(h("div", { class: "table-wrap" }, table(["Parameter", "Value", "95 % interval", "Unit"], [
        row("K_fin/K_init", c.k_fin_over_k_init, 1, ""), row("τ", c.tau_s, 1e3, "ms"),
        c.time_scale_s ? row("τ U / S", c.tau_s, 1 / c.time_scale_s, "S / U") : null,
        row("t_onset", c.t_onset_s, 1e3, "ms")].filter(Boolean),
      { class: "compact", id: "cell-fit-table" })),
      h("p", { class: "hint" }, `RMSE ${fmt(c.report.rmse, 3)} on ${c.report.n_points} samples.`));
    } else {
      cellFitBox.replaceChildren(h("p", { id: "cell-fit-reason", class: state.cellFitReason?.error ? "error" : "hint" },
        state.cellFitReason?.text ?? "The fit is made when the run finishes."));
    }
  }

  // --- snapshots --------------------------------------------------------------------------
  function drawSlider() {
    const n = state.snapshots.length;
    slider.max = Math.max(0, n - 1);
    slider.disabled = n < 2;
    if (!n) { sliderLabel.textContent = "no snapshots yet"; return; }
    if (state.followLatest) slider.value = n - 1;
    const s = state.snapshots[Number(slider.value)];
    const scale = state.cellFit?.time_scale_s ?? sim.summary?.time_scale_s ?? sim.estimate?.dimensionless_groups?.time_scale_s;
    const star = scale ? `, t U / S = ${fmt(s.t / scale, 3)}` : "";
    sliderLabel.textContent = `t = ${ms(s.t)}${star} (${Number(slider.value) + 1} of ${n})`;
    slider.setAttribute("aria-valuetext", sliderLabel.textContent);
  }

  let snapSeq = 0, snapTimer = null;
  async function showSnapshot() {
    const n = state.snapshots.length;
    if (!n) {
      purge(snapPlot);
      snapPlot.replaceChildren(h("p", { class: "hint empty-plot" }, FINAL.has(sim.status) ? "This run has no snapshots." : "The first snapshot is taken at injection."));
      snapStatus.set("");
      return;
    }
    const k = state.snapshots[Number(slider.value)].index;
    const mine = ++snapSeq;
    snapPlot.dataset.loading = "1";
    snapStatus.set(`Loading snapshot ${k}…`);
    try {
      const snap = await api(`/simulations/${id}/snapshots/${k}?max_particles=${MAX_PARTICLES}&velocity=${arrows.checked}`, { signal });
      if (mine !== snapSeq) return;
      await drawSnapshot(snap);
      if (mine !== snapSeq) return;
      state.shownIndex = k;
      delete snapPlot.dataset.loading;
      const deposits = snap.fields.kind.reduce((a, v) => a + (v === 2), 0);
      snapStatus.set(`Snapshot ${k}: t = ${ms(snap.t)}, ${snap.n_total} particles${snap.n_returned < snap.n_total ? ` (${snap.n_returned} drawn)` : ""}, ${deposits} deposit particles${snap.n_returned < snap.n_total ? " drawn" : ""}.`);
    } catch (err) {
      if (err.name === "AbortError" || mine !== snapSeq) return;
      delete snapPlot.dataset.loading;
      snapStatus.set(`Could not load snapshot ${k}: ${err.message}`, "error");
    }
  }

  async function drawSnapshot(snap) {
    const f = snap.fields;
    snapPlot.querySelector(".empty-plot")?.remove();
    const groups = { 0: { x: [], y: [], c: [] }, 1: { x: [], y: [] }, 2: { x: [], y: [] } };
    for (let i = 0; i < f.x.length; i++) {
      const g = groups[f.kind[i]] ?? groups[1];
      g.x.push(f.x[i]); g.y.push(f.y[i]);
      if (f.kind[i] === 0) groups[0].c.push(f.c_ratio[i]);
    }
    // The periodic domain [0, Lx] x [0, Ly]; particles sit inside it.
    const xmin = 0, xmax = snap.Lx, ymin = 0, ymax = snap.Ly;
    const spanX = xmax - xmin, spanY = ymax - ymin;
    const dx = sim.parameters.dx;
    // Size the div to the domain's aspect ratio (equal scales), the colour bar beside the
    // domain, and the markers to one particle spacing.
    const margin = { t: 36, r: 16, b: 48, l: 64 };
    const colorbarPx = 80;
    const paperW = Math.max(240, snapPlot.clientWidth - margin.l - margin.r);
    const availW = paperW - colorbarPx;
    const heightPx = Math.min(560, Math.max(140, availW * spanY / spanX));
    const plotW = Math.min(availW, heightPx * spanX / spanY);
    const domainEnd = plotW / paperW;
    snapPlot.style.height = `${heightPx + margin.t + margin.b}px`;
    const pxPerM = plotW / spanX;
    const size = Math.max(1.5, Math.min(14, pxPerM * dx * 1.05));
    const um = (v) => v * 1e6;
    const traces = [
      { type: "scattergl", mode: "markers", name: "grains / walls", x: groups[1].x.map(um), y: groups[1].y.map(um),
        marker: { size, color: WALL }, hoverinfo: "skip" },
      { type: "scattergl", mode: "markers", name: "fluid (C/C_in)", x: groups[0].x.map(um), y: groups[0].y.map(um),
        marker: { size, color: groups[0].c, cmin: 0, cmax: 1, colorscale: C_SCALE,
                  colorbar: { title: { text: "C/C_in" }, thickness: 14, len: 1, y: 0.5, x: domainEnd + 0.015, xanchor: "left" } },
        text: groups[0].c.map((c) => `C/C_in ${fmt(c, 3)}`), hovertemplate: "%{x:.4g} µm, %{y:.4g} µm<br>%{text}<extra>fluid</extra>" },
      { type: "scattergl", mode: "markers", name: "deposits", x: groups[2].x.map(um), y: groups[2].y.map(um),
        marker: { size, color: DEPOSIT }, hovertemplate: "%{x:.4g} µm, %{y:.4g} µm<extra>deposit</extra>" },
    ];
    if (arrows.checked && f.vx) traces.push(velocityTrace(f, xmin, spanX, um));
    await draw(snapPlot, traces, {
      margin, showlegend: true, legend: TOP_LEGEND, shapes: solidShapes(sim.parameters, snap, um),
      xaxis: { title: { text: "x (µm), flow →" }, range: [um(xmin), um(xmax)], domain: [0, domainEnd], showgrid: false, zeroline: false, constrain: "domain" },
      yaxis: { title: { text: "y (µm)" }, range: [um(ymin), um(ymax)], showgrid: false, zeroline: false, scaleanchor: "x", scaleratio: 1, constrain: "domain" },
      plot_bgcolor: "#ffffff",
    });
    snapPlot.dataset.index = String(snap.index);
    snapPlot.dataset.t = String(snap.t);
    snapPlot.dataset.nReturned = String(snap.n_returned);
    snapPlot.dataset.nTotal = String(snap.n_total);
  }

  // Arrows on a coarse grid of fluid particles: one per cell, length by speed (largest = one cell).
  function velocityTrace(f, xmin, spanX, um) {
    const cell = spanX / ARROW_COLUMNS;
    const chosen = new Map();
    for (let i = 0; i < f.x.length; i++) {
      if (f.kind[i] !== 0) continue;
      const key = `${Math.floor((f.x[i] - xmin) / cell)},${Math.floor(f.y[i] / cell)}`;
      if (!chosen.has(key)) chosen.set(key, i);
    }
    let vmax = 0;
    for (const i of chosen.values()) vmax = Math.max(vmax, Math.hypot(f.vx[i], f.vy[i]));
    const x = [], y = [];
    if (vmax > 0) {
      for (const i of chosen.values()) {
        const speed = Math.hypot(f.vx[i], f.vy[i]);
        if (!(speed > 0)) continue;
        const L = 0.9 * cell * speed / vmax, ux = f.vx[i] / speed, uy = f.vy[i] / speed;
        const x1 = f.x[i] + L * ux, y1 = f.y[i] + L * uy, head = 0.35 * L;
        const c = Math.cos(0.45), s = Math.sin(0.45);
        x.push(f.x[i], x1, null, x1 - head * (ux * c - uy * s), x1, x1 - head * (ux * c + uy * s), null);
        y.push(f.y[i], y1, null, y1 - head * (uy * c + ux * s), y1, y1 - head * (uy * c - ux * s), null);
      }
    }
    return { type: "scatter", mode: "lines", name: `velocity (longest ${fmt(vmax * 1e3, 3)} mm/s)`, x: x.map((v) => (v === null ? null : um(v))),
      y: y.map((v) => (v === null ? null : um(v))), line: { color: "#0b3d91", width: 1 }, hoverinfo: "skip" };
  }

  slider.addEventListener("input", () => {
    state.followLatest = !FINAL.has(sim.status) && Number(slider.value) === state.snapshots.length - 1;
    drawSlider();
    clearTimeout(snapTimer);
    snapTimer = setTimeout(showSnapshot, 120);
  });
  arrows.addEventListener("change", showSnapshot);
  timeAxis.addEventListener("change", () => { drawK(); drawSlider(); });

  // --- loading ----------------------------------------------------------------------------
  async function loadCellFit() {
    state.cellFit = null;
    if (sim.status !== "succeeded") {
      state.cellFitReason = { text: FINAL.has(sim.status) ? `No fit: the run ${sim.status}.` : "The fit is made when the run finishes." };
      return;
    }
    if (sim.cell_fit_status === "failed") {  // known from the run itself: no 409 to ask for
      state.cellFitReason = { text: `No fitted curve: ${sim.cell_fit_message}` };
      return;
    }
    try {
      state.cellFit = await api(`/simulations/${id}/cell-fit`, { signal });
      state.cellFitReason = null;
    } catch (err) {
      if (err.name === "AbortError") throw err;
      state.cellFitReason = { text: `No fitted curve: ${err.message}`, error: err.status !== 409 };
    }
  }

  async function loadResults({ final = false } = {}) {
    const [series, snapshots] = await Promise.all([
      api(`/simulations/${id}/series`, { signal }), api(`/simulations/${id}/snapshots`, { signal })]);
    if (final) await loadCellFit();
    state.series = series;
    const newSnapshot = snapshots.length !== state.snapshots.length;
    state.snapshots = snapshots;
    drawSlider();
    drawCellFit();
    await drawK();
    if (newSnapshot && (state.followLatest || state.shownIndex === null)) await showSnapshot();
  }

  async function cancel() {
    cancelButton.disabled = true;
    actionStatus.set("Asking the worker to stop…");
    try {
      sim = await api(`/simulations/${id}/cancel`, { method: "POST", signal });
      drawProgress();
      actionStatus.set("Cancel requested: the run stops within a few seconds and keeps what it computed.", "ok");
    } catch (err) {
      if (err.name === "AbortError") return;
      actionStatus.set(`Cancel refused: ${err.message}`, "error");
      cancelButton.disabled = false;
    }
  }

  async function newRunAnyway(ev) {
    ev.target.disabled = true;
    try {
      const accepted = await api("/simulations", { method: "POST", json: { parameters: sim.parameters, new_run: true }, signal });
      ctx.navigate(`/runs/${accepted.simulation.id}`);
    } catch (err) {
      if (err.name === "AbortError") return;
      noticeBox.append(h("p", { class: "error", role: "alert" }, `Could not start a new run: ${err.message}`));
      ev.target.disabled = false;
    }
  }

  // Poll until the run is final; then load the final results once, and only then say so.
  async function follow() {
    let lastResults = Date.now();
    let failures = 0;
    while (!FINAL.has(sim.status)) {
      await sleep(failures ? Math.min(10000, POLL_MS * 2 ** failures) : POLL_MS, signal);
      try {
        sim = await api(`/simulations/${id}`, { signal });
        if (failures) liveStatus.set("");
        failures = 0;
        drawProgress();
        if (!FINAL.has(sim.status) && Date.now() - lastResults > SERIES_EVERY_MS) {
          lastResults = Date.now();
          await loadResults();
        }
      } catch (err) {
        if (err.name === "AbortError") return;
        failures++;
        liveStatus.set(`Lost contact with the API (${err.message}); retrying.`, "error");
        if (err.status === 404 || err.status === 401) return;
      }
    }
    liveBox.dataset.final = "loading";
    await loadResults({ final: true });
    liveBox.dataset.final = "1";
    state.followLatest = false;
  }

  drawProgress();
  if (FINAL.has(sim.status)) {
    await loadResults({ final: true });  // opens on the last snapshot
    state.followLatest = false;
    if (!state.snapshots.length) await showSnapshot();
    liveBox.dataset.final = "1";
  } else {
    await loadResults();
    if (!state.snapshots.length) await showSnapshot();
    follow().catch((err) => {
      if (err?.name === "AbortError" || !ctx.alive()) return;
      liveStatus.set(`Stopped following the run: ${err.message}`, "error");
    });
  }
}

/** The solid drawn under the particles: the grains (array) or the plate (channel). */
function solidShapes(p, snap, um) {
  const style = { type: "circle", xref: "x", yref: "y", layer: "below", fillcolor: "#dfe3e8", line: { color: "#8a939e", width: 1 } };
  if (p.geometry === "array") {
    const out = [];
    const R = p.D / 2;
    for (let i = 0; i < p.nx; i++) {
      for (let j = 0; j < p.ny; j++) {
        const cx = (i + 0.5) * p.S, cy = (j + 0.5) * p.S;
        out.push({ ...style, x0: um(cx - R), x1: um(cx + R), y0: um(cy - R), y1: um(cy + R) });
      }
    }
    return out;
  }
  return [{ ...style, type: "rect", x0: 0, x1: um(snap.Lx), y0: um(p.channel_width), y1: um(snap.Ly) }];
}

const dt = (term, value) => h("div", {}, h("dt", {}, term), h("dd", {}, value));
