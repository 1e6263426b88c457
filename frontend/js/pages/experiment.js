// Page 3: one experiment. K/K0 (or K in mD) against time or pore volumes injected, flagged
// points marked, fitted models overlaid with their parameters, residuals, fits and a model
// comparison run on the job queue, CSV downloads, and published curves (GET /literature)
// overlaid for comparison.
import { api, apiUrl } from "../api.js";
import { field, fmt, h, statusLine, table } from "../dom.js";
import { follow } from "../jobs.js";
import { draw, interp } from "../plot.js";

const SERIES_COLUMNS = "time_s,time_h,pvi,k_md,k_over_k0,flags,source_line,segment,k_over_k0_segment";
const COLORS = ["#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#bcbd22"];
const DEFAULT_COMPARISON = ["slim_tube", "long_tube", "single_cell", "civan_power_law"];

export async function render(view, ctx) {
  const id = Number(ctx.params[0]);
  const signal = ctx.signal;
  const [experiment, series, fits, comparisons, models, literature, calibrations] = await Promise.all([
    api(`/experiments/${id}`, { signal }),
    api(`/experiments/${id}/permeability?columns=${SERIES_COLUMNS}`, { signal }),
    api(`/experiments/${id}/fits`, { signal }),
    api(`/experiments/${id}/comparisons`, { signal }),
    api("/models", { signal }),
    api("/literature", { signal }),
    api(`/calibrations?experiment_id=${id}`, { signal }),
  ]);
  const state = { x: ctx.query.get("x") === "pvi" ? "pvi" : "time", y: ctx.query.get("y") === "k" ? "k" : "ratio",
                  fits, shown: new Set(fits.filter((f) => f.success).slice(-3).map((f) => f.id)), comparisons,
                  overlay: ctx.query.get("overlay") ?? "" };
  const publishedRuns = new Map(literature.runs.map((r) => [r.id, r]));
  const d = series.data;
  const n = d.time_s.length;
  // Missing values have no K: they are drawn as ticks on the x axis. Spikes have their own
  // trace; every other flag is marked with a cross.
  const MISSING = series.flag_bits.missing_value, SPIKE = series.flag_bits.spike;
  const flagged = [], missing = [], spikes = [];
  for (let i = 0; i < n; i++) {
    if (d.flags[i] & MISSING) missing.push(i);
    else if (d.flags[i] & SPIKE) spikes.push(i);
    else if (d.flags[i]) flagged.push(i);
  }
  const nFlagged = flagged.length + missing.length + spikes.length;
  // time <-> pvi for fits made against the other variable (both non-decreasing).
  const mapIdx = [];
  for (let i = 0; i < n; i++) if (Number.isFinite(d.time_s[i]) && Number.isFinite(d.pvi[i])) mapIdx.push(i);
  const tS = mapIdx.map((i) => d.time_s[i]), pv = mapIdx.map((i) => d.pvi[i]);

  const mainPlot = h("div", { id: "main-plot", class: "plot", role: "img", "aria-label": "Permeability curve" });
  const residualPlot = h("div", { id: "residual-plot", class: "plot small", role: "img", "aria-label": "Residuals of the shown fits" });
  const fitsBox = h("div", { id: "fits" });
  const compareBox = h("div", { id: "comparison" });
  const plotStatus = statusLine({ id: "plot-status" });

  const s = experiment.summary;
  const meta = experiment.metadata;
  const radio = (name, value, label, checked) => h("label", { class: "radio" },
    h("input", { type: "radio", name, value, checked, onChange: () => { state[name] = value; redraw(); } }), label);

  view.append(
    h("div", { class: "title-row" }, h("h2", {}, experiment.name),
      h("a", { href: "#/experiments" }, "← all experiments")),
    h("dl", { class: "summary inline", id: "experiment-summary" },
      dt("Test date", experiment.test_date ?? "—"), dt("Temperature (°C)", fmt(experiment.temperature_c, 3) || "—"),
      dt("Rate (cm³/h)", fmt(s.mean_rate_m3_s * 3.6e9, 4)), dt("Viscosity (cP)", fmt(s.viscosity_pa_s * 1e3, 4)),
      dt("K0 (mD)", fmt(experiment.k0_md, 4)), dt("Final K/K0", fmt(experiment.final_k_over_k0, 3)),
      dt("PVI at the end", fmt(experiment.pvi_end, 3)), dt("Points", experiment.n_points),
      dt("Flagged", nFlagged), dt("Missing values", missing.length), dt("Spikes", spikes.length), dt("Tube", `${fmt(meta.tube_length_m, 4)} m × ${fmt(meta.tube_inner_diameter_m * 1e3, 3)} mm`),
      dt("File", experiment.raw_filename)),
    h("div", { class: "toolbar" },
      h("fieldset", { class: "toggle" }, h("legend", {}, "Against"),
        radio("x", "time", "time (h)", state.x === "time"), radio("x", "pvi", "pore volumes injected", state.x === "pvi")),
      h("fieldset", { class: "toggle" }, h("legend", {}, "Show"),
        radio("y", "ratio", "K/K0", state.y === "ratio"), radio("y", "k", "K (mD)", state.y === "k")),
      literatureSelect(),
      h("div", { class: "downloads" }, "Download: ",
        h("a", { id: "series-csv", href: apiUrl(`/experiments/${id}/permeability`, { format: "csv", columns: "all" }), download: "" }, "series CSV"),
        " · ", h("a", { href: apiUrl(`/experiments/${id}/raw`), download: "" }, "raw file"))),
    mainPlot, plotStatus,
    experiment.segments.length > 1 ? segmentsSection() : "",
    h("h3", {}, "Residuals (measured − model, K/K0)"), residualPlot,
    h("section", { "aria-labelledby": "fits-h" }, h("h3", { id: "fits-h" }, "Fitted models"), fitsBox),
    ctx.canWrite ? fitForm() : "",  // native append would write a null as text
    ctx.canWrite ? correctionForm() : "",
    h("section", { "aria-labelledby": "audit-h" }, h("h3", { id: "audit-h" }, "History"), auditTable()),
    h("section", { "aria-labelledby": "cmp-h" }, h("h3", { id: "cmp-h" }, "Model comparison"), compareBox,
      ctx.canWrite ? comparisonForm() : null),
    h("section", { "aria-labelledby": "cal-h" }, h("h3", { id: "cal-h" }, "Pore-scale calibration"), calibrationList(),
      ctx.canWrite ? calibrationForm() : null),
  );

  // Calibrations of the deposition rule to this curve (page #/calibrations/{id}).
  function calibrationList() {
    const items = calibrations.items;
    if (!items.length) return h("p", { class: "hint", id: "calibrations" }, "No calibration yet.");
    return h("div", { class: "table-wrap", id: "calibrations" }, table(["#", "Status", "Calibrated", "K_fin/K_init target", "RMSE"],
      items.map((c) => {
        const name = Object.keys(c.request.vary)[0];
        const v = c.result?.calibrated?.[name];
        return [h("a", { href: `#/calibrations/${c.id}` }, `#${c.id}${c.name ? ` ${c.name}` : ""}`), c.status,
          v ? `${name} = ${fmt(v.value, 4)}` : "", fmt(c.target.k_fin_ratio.value, 3), fmt(c.prediction?.rmse, 3)];
      }), { class: "compact" }));
  }

  function calibrationForm() {
    const num = (name, value, step = "any") => h("input", { id: `cal-${name}`, name, type: "number", value, step, min: "0", required: true });
    const vmin = num("vmin", "1.5"), vmax = num("vmax", "3"), n = num("n", "4", "1");
    const dx = num("s-over-dx", "20"), nx = num("nx", "2", "1"), tEnd = num("t-end", "3");
    const steady = h("input", { id: "cal-steady", name: "steady", type: "checkbox", checked: true });
    const status = statusLine({ id: "cal-form-status" });
    const button = h("button", { type: "submit", id: "cal-button" }, "Calibrate");
    return h("form", { id: "cal-form", class: "inline-form", onSubmit: async (ev) => {
      ev.preventDefault();
      button.disabled = true;
      status.set("Fitting the target and queueing the sweep…");
      try {
        const body = { experiment_id: id, vary: { V_cr_over_U: { min: Number(vmin.value), max: Number(vmax.value), n: Number(n.value) } },
          base_groups: { S_over_dx: Number(dx.value), nx: Number(nx.value), t_end: Number(tEnd.value), stop_when_steady: steady.checked } };
        const accepted = await api("/calibrations", { method: "POST", signal, json: body });
        location.hash = `#/calibrations/${accepted.calibration.id}`;
      } catch (e) {
        if (e.name !== "AbortError") status.set(e.message, "error");
      } finally { button.disabled = false; }
    } }, h("p", { class: "hint" }, "V_cr/U of the deposition rule varied over a sweep of pore-scale runs (the paper's Figure 7 groups held), "
      + "inverted for this curve's K_fin/K_init; the runs take minutes each at S/dx = 20."),
    field("V_cr/U from", vmin), field("V_cr/U to", vmax), field("sweep points", n), field("resolution S/dx", dx), field("cells along the flow", nx),
    field("t_end (S/U)", tEnd), h("label", { class: "check" }, steady, "stop each run once K/K_init levels off"),
    h("div", { class: "actions" }, button), status);
  }

  // Fit curves in the current x: hours or pore volumes, whichever variable the fit used.
  function fitX(fit) {
    const x = fit.report.curve.x;
    if (fit.x_variable === "time") return state.x === "time" ? x.map((v) => v / 3600) : interp(x, tS, pv);
    return state.x === "pvi" ? x : interp(x, pv, tS).map((v) => (v === null ? null : v / 3600));
  }
  const xMeasured = () => (state.x === "time" ? d.time_h : d.pvi);

  async function redraw() {
    const scale = state.y === "k" ? experiment.k0_md : 1;
    const xs = xMeasured();
    const ys = scale === 1 ? d.k_over_k0 : d.k_md;
    const traces = [{ type: "scattergl", mode: "markers", name: state.y === "k" ? "K measured (mD)" : "K/K0 measured",
      x: xs, y: ys, marker: { size: 3, color: "#1f4e9c" }, hovertemplate: "%{x:.4g}, %{y:.4g}<extra>measured</extra>" }];
    if (flagged.length) {
      traces.push({ type: "scattergl", mode: "markers", name: `flagged (${flagged.length})`,
        x: flagged.map((i) => xs[i]), y: flagged.map((i) => ys[i]),
        text: flagged.map((i) => flagText(d.flags[i])),
        marker: { size: 7, symbol: "x", color: "#e8590c" }, hovertemplate: "%{text}<extra>flagged</extra>" });
    }
    const published = publishedRuns.get(state.overlay);
    if (published) {
      // Published curves are K/K0 against PVI; on the time axis they follow this log's PVI.
      const px = state.x === "pvi" ? published.pvi : interp(published.pvi, pv, tS).map((v) => (v === null ? null : v / 3600));
      traces.push({ type: "scatter", mode: "lines+markers", name: `published: ${published.label}`, x: px,
        y: published.k_over_k0.map((v) => v * scale), line: { color: "#7f7f7f", dash: "dot", width: 1.5 },
        marker: { size: 4, color: "#7f7f7f" }, hovertemplate: `%{x:.4g}, %{y:.4g}<extra>${published.first_author} ${published.year}</extra>` });
    }
    if (spikes.length) {
      traces.push({ type: "scattergl", mode: "markers", name: `spikes (${spikes.length})`,
        x: spikes.map((i) => xs[i]), y: spikes.map((i) => ys[i]), text: spikes.map((i) => flagText(d.flags[i])),
        marker: { size: 9, symbol: "diamond-open", color: "#c2255c", line: { width: 2 } }, hovertemplate: "%{text}<extra>spike</extra>" });
    }
    if (missing.length) {
      traces.push({ type: "scatter", mode: "markers", name: `missing values (${missing.length})`,
        x: missing.map((i) => xs[i]), y: missing.map(() => 0), yaxis: "y", cliponaxis: false,
        text: missing.map((i) => `line ${d.source_line?.[i] ?? "?"}: ${flagText(d.flags[i])}`),
        marker: { size: 12, symbol: "line-ns-open", color: "#868e96", line: { width: 2 } }, hovertemplate: "%{text}<extra>missing</extra>" });
    }
    const residualTraces = [];
    state.fits.forEach((fit, k) => {
      if (!state.shown.has(fit.id) || !fit.success) return;
      const color = COLORS[k % COLORS.length];
      traces.push({ type: "scatter", mode: "lines", name: fitLabel(fit), x: fitX(fit),
        y: fit.report.curve.y.map((v) => (v === null ? null : v * scale * segmentScale(fit))), line: { color, width: 2 } });
      const r = residualPoints(fit);
      if (r) residualTraces.push({ type: "scattergl", mode: "markers", name: fitLabel(fit), x: r.x, y: r.y, marker: { size: 3, color } });
    });
    const xTitle = state.x === "time" ? "time (h)" : "pore volumes injected";
    const parts = [flagged.length ? `${flagged.length} flagged (×)` : "", spikes.length ? `${spikes.length} spikes (◇, not fitted by default)` : "",
      missing.length ? `${missing.length} missing values (| on the axis, no K)` : ""].filter(Boolean);
    plotStatus.set(`${n} points${parts.length ? `, ${parts.join(", ")}` : ""}.`);
    // Segments (rate steps) as alternating bands with their rate written on top.
    const segs = experiment.segments.length > 1 ? experiment.segments : [];
    const band = (seg) => (state.x === "time" ? [seg.t_start_s / 3600, seg.t_end_s / 3600] : [seg.pvi_start, seg.pvi_end]);
    const shapes = segs.map((seg, k) => ({ type: "rect", xref: "x", yref: "paper", x0: band(seg)[0], x1: band(seg)[1], y0: 0, y1: 1,
      fillcolor: k % 2 ? "rgba(31,78,156,0.07)" : "rgba(47,158,68,0.07)", line: { width: 0 }, layer: "below" }));
    const annotations = segs.map((seg) => ({ xref: "x", yref: "paper", x: (band(seg)[0] + band(seg)[1]) / 2, y: 1.02, showarrow: false,
      text: `segment ${seg.index}: ${fmt(seg.rate_cm3_h, 3)} cm³/h`, font: { size: 11 } }));
    mainPlot.dataset.segments = String(segs.length);
    await draw(mainPlot, traces, { shapes, annotations, xaxis: { title: { text: xTitle } },
      yaxis: { title: { text: state.y === "k" ? "K (mD)" : "K/K0" }, rangemode: "tozero" } });
    await draw(residualPlot, residualTraces.length ? residualTraces
      : [{ type: "scattergl", mode: "markers", x: [], y: [], name: "no fit shown" }],
    { xaxis: { title: { text: xTitle }, range: residualTraces.length ? undefined : mainPlot.layout?.xaxis?.range },
      yaxis: { title: { text: "residual" }, zeroline: true }, showlegend: residualTraces.length > 1,
      annotations: residualTraces.length ? [] : [{ text: "Show a fit to see its residuals", showarrow: false, xref: "paper", yref: "paper", x: 0.5, y: 0.5 }] });
  }

  // The fit used the points with finite x and K/K0 > 0 (spikes only when it included them),
  // in order; residuals follow them.
  function residualPoints(fit) {
    const res = fit.report.residuals;
    if (!Array.isArray(res)) return null;
    const source = fit.x_variable === "time" ? d.time_s : d.pvi;
    const xs = xMeasured(), x = [], y = [];
    let j = 0;
    for (let i = 0; i < n; i++) {
      const v = fit.report.segment != null ? d.k_over_k0_segment[i] : d.k_over_k0[i];
      if (source[i] === null || !Number.isFinite(source[i]) || v === null || !(v > 0)) continue;
      if (!fit.report.include_spikes && (d.flags[i] & SPIKE)) continue;
      if (fit.report.segment != null && d.segment && d.segment[i] !== fit.report.segment) continue;
      if (j < res.length) { x.push(xs[i]); y.push(res[j]); }
      j++;
    }
    return j === res.length ? { x, y } : null;
  }

  function flagText(bits) {
    return Object.entries(series.flag_bits).filter(([, b]) => bits & b).map(([name]) => name).join(", ");
  }

  function drawFits() {
    if (!state.fits.length) {
      fitsBox.replaceChildren(h("p", { class: "hint" }, ctx.canWrite ? "No fits yet: run one below." : "No fits yet."));
      return;
    }
    const rows = state.fits.map((fit, k) => h("tr", { dataset: { fitId: fit.id } },
      h("td", {}, h("input", { type: "checkbox", id: `show-fit-${fit.id}`, checked: state.shown.has(fit.id), disabled: !fit.success,
        "aria-label": `Show ${fitLabel(fit)} on the plot`,
        onChange: (ev) => { if (ev.target.checked) state.shown.add(fit.id); else state.shown.delete(fit.id); drawFits(); redraw(); } })),
      h("td", {}, h("span", { class: "swatch", style: `background:${COLORS[k % COLORS.length]}` }), fitLabel(fit)),
      h("td", {}, fit.x_variable === "time" ? "time" : "PVI"),
      h("td", {}, fit.success ? "converged" : h("span", { class: "error" }, `failed: ${fit.report.message ?? ""}`),
        fit.stale ? h("span", { class: "stale", title: `made before the metadata was corrected (${fit.stale_since})` }, " stale") : ""),
      h("td", { class: "num" }, fmt(fit.rmse, 3)), h("td", { class: "num" }, fmt(fit.aic, 5)), h("td", { class: "num" }, fmt(fit.bic, 5)),
      h("td", {}, h("a", { href: apiUrl(`/fits/${fit.id}`, { format: "csv" }), download: "" }, "CSV"))));
    const shown = state.fits.filter((f) => state.shown.has(f.id));
    fitsBox.replaceChildren(
      h("div", { class: "table-wrap" }, table(["Show", "Model", "Against", "Status", "RMSE", "AIC", "BIC", "Parameters"], rows, { id: "fits-table" })),
      ...shown.map((fit) => h("div", { class: "params", dataset: { fitId: fit.id } },
        h("h4", {}, `${fitLabel(fit)}: parameters (T ${fit.report.T_mode ?? ""}, ${fit.report.n_points} points, ${fit.report.excluded_points ?? 0} left out)`),
        h("div", { class: "table-wrap" }, table(["Parameter", "Value", "Std. error", "95 % interval", "Unit"],
          fit.report.parameters.map((p) => [p.name, fmt(p.value, 5), p.fixed ? "" : fmt(p.stderr, 3),
            intervalText(p),
            p.unit ?? ""]), { class: "compact params-table" })))));
  }

  function fitLabel(fit) { return fit.report.segment != null ? `#${fit.id} ${fit.model} (segment ${fit.report.segment})` : `#${fit.id} ${fit.model}`; }

  // A segment's fit is K/K0 against the segment's own K0; drawn against the experiment's.
  function segmentScale(fit) {
    const seg = fit.report.segment != null ? experiment.segments[fit.report.segment] : null;
    return seg && seg.k0_m2 ? seg.k0_m2 / experiment.k0_m2 : 1;
  }

  function segmentsSection() {
    return h("section", { "aria-labelledby": "segments-h" }, h("h3", { id: "segments-h" }, `Segments (${experiment.segments.length} rates)`),
      h("div", { class: "table-wrap" }, table(["Segment", "Points", "From (h)", "To (h)", "PVI from", "PVI to", "Rate (cm³/h)", "K0 (mD)", "Final K/K0 (segment K0)"],
        experiment.segments.map((seg) => [seg.index, seg.n_points, fmt(seg.t_start_s / 3600, 4), fmt(seg.t_end_s / 3600, 4),
          fmt(seg.pvi_start, 4), fmt(seg.pvi_end, 4), fmt(seg.rate_cm3_h, 4), fmt(seg.k0_md, 4), fmt(seg.final_k_over_k0, 3)]),
        { id: "segments-table", class: "compact segments-table" })));
  }

  // The audit list: the upload and every correction, with each changed field.
  function auditTable() {
    const changed = (a) => Object.entries(a.changes.metadata ?? {}).map(([k, v]) => `${k}: ${fmt(v.old, 5) || v.old} → ${fmt(v.new, 5) || v.new}`).join("; ");
    return h("div", { class: "table-wrap" }, table(["When", "Who", "What", "Changes", "Why"],
      experiment.audit.map((a) => [new Date(a.at).toLocaleString(), a.user_email || "—", a.action === "upload" ? "uploaded" : "corrected",
        a.action === "upload" ? a.changes.filename ?? "" : `${changed(a)}${a.changes.results_marked_stale ? ` (${a.changes.results_marked_stale} results marked stale)` : ""}`,
        a.reason ?? ""]), { id: "audit-table", class: "compact" }));
  }

  // Correct metadata without uploading again: the server derives the curve from the stored file.
  function correctionForm() {
    // 12 significant digits: a unit conversion shows 60, not 59.99999999999999.
    const num = (id, value) => h("input", { id, type: "number", step: "any",
      value: value == null || value === "" ? "" : String(Number(Number(value).toPrecision(12))) });
    const base = meta;
    const inputs = {
      viscosity: num("fix-viscosity", base.viscosity_pa_s != null ? base.viscosity_pa_s * 1e3 : (s.viscosity_pa_s * 1e3)),
      rate: num("fix-rate", base.rate_m3_s != null ? base.rate_m3_s * 3.6e9 : ""),
      length: num("fix-length", base.tube_length_m), diameter: num("fix-diameter", base.tube_inner_diameter_m * 1e3),
      start: num("fix-baseline-start", base.baseline_start_s != null ? base.baseline_start_s / 3600 : ""),
      end: num("fix-baseline-end", base.baseline_end_s != null ? base.baseline_end_s / 3600 : ""),
    };
    const reason = h("input", { id: "fix-reason", type: "text", maxlength: 2000 });
    const status = statusLine({ id: "fix-status" });
    const button = h("button", { type: "submit", id: "fix-button" }, "Save correction");
    const value = (el, factor) => (el.value === "" ? null : Number(el.value) * factor);
    const form = h("form", { id: "fix-form", class: "inline-form", onSubmit: async (ev) => {
      ev.preventDefault();
      const wanted = { viscosity_pa_s: value(inputs.viscosity, 1e-3), rate_m3_s: value(inputs.rate, 1 / 3.6e9),
        tube_length_m: value(inputs.length, 1), tube_inner_diameter_m: value(inputs.diameter, 1e-3),
        baseline_start_s: value(inputs.start, 3600), baseline_end_s: value(inputs.end, 3600) };
      const current = { viscosity_pa_s: base.viscosity_pa_s ?? s.viscosity_pa_s, rate_m3_s: base.rate_m3_s ?? null,
        tube_length_m: base.tube_length_m, tube_inner_diameter_m: base.tube_inner_diameter_m,
        baseline_start_s: base.baseline_start_s ?? null, baseline_end_s: base.baseline_end_s ?? null };
      const changes = {};
      for (const [k, v] of Object.entries(wanted)) {
        const c = current[k];
        if (v === null && c === null) continue;
        if (v !== null && c !== null && Math.abs(v - c) <= 1e-9 * Math.abs(c)) continue;
        changes[k] = v;
      }
      if (!Object.keys(changes).length) { status.set("Nothing changed.", "error"); return; }
      button.disabled = true;
      status.set("Deriving the curve again from the stored file…");
      try {
        await api(`/experiments/${id}`, { method: "PATCH", signal, json: { metadata: changes, reason: reason.value } });
        status.set("Corrected; fits made before are marked stale.", "ok");
        ctx.reload();
      } catch (e) {
        if (e.name !== "AbortError") status.set(e.message, "error");
      } finally { button.disabled = false; }
    } }, field("Viscosity (cP)", inputs.viscosity), field("Rate (cm³/h)", inputs.rate, "empty: the log's rate column"),
    field("Tube length (m)", inputs.length), field("Tube inner diameter (mm)", inputs.diameter),
    field("Baseline from (h)", inputs.start), field("Baseline to (h)", inputs.end), field("Reason", reason),
    h("div", { class: "actions" }, button), status);
    return h("section", { "aria-labelledby": "fix-h" }, h("h3", { id: "fix-h" }, "Correct metadata"), form);
  }

  // A published curve to compare with (digitized literature, shipped with the service).
  function literatureSelect() {
    const select = h("select", { id: "literature-overlay", name: "overlay", onChange: () => {
      state.overlay = select.value;
      const run = publishedRuns.get(state.overlay);
      source.replaceChildren(run ? h("a", { href: `https://${run.source}`, rel: "noopener", target: "_blank" }, run.source) : "");
      sourceNote.textContent = run ? ` ${run.conditions.rock_type}, ${fmt(run.conditions.rate_cm3_h, 3)} cm³/h, `
        + `${fmt(run.conditions.permeability_md, 3)} mD, ${fmt(run.conditions.temperature_c, 3)} °C; digitized from the published figure` : "";
      redraw();
    } }, h("option", { value: "" }, "none"),
    literature.runs.map((r) => h("option", { value: r.id, selected: r.id === state.overlay }, r.label)));
    const source = h("span", { id: "literature-source" });
    const sourceNote = h("span", { class: "hint" });
    return h("div", { class: "overlay-pick" }, field("Published curve", select), source, sourceNote);
  }

  // A profile-likelihood interval may be open on a side the data do not bound (that end null).
  function intervalText(p) {
    if (p.fixed) return "fixed";
    const low = p.ci95_low, high = p.ci95_high;
    if (low === null && high === null) return p.interval_method === "profile" ? "not bounded by the data" : "not identifiable";
    if (low === null) return `≤ ${fmt(high, 4)} (open below)`;
    if (high === null) return `≥ ${fmt(low, 4)} (open above)`;
    return `${fmt(low, 4)} … ${fmt(high, 4)}`;
  }

  function fitForm() {
    const model = h("select", { id: "fit-model", name: "model" },
      models.map((m) => h("option", { value: m.name, selected: m.name === "slim_tube" }, `${m.name} — ${m.title}`)));
    const x = h("select", { id: "fit-x", name: "x" }, h("option", { value: "time" }, "time"), h("option", { value: "pvi" }, "pore volumes injected"));
    const T = h("select", { id: "fit-T", name: "T" }, h("option", { value: "fixed" }, "fixed: front transit time"), h("option", { value: "free" }, "fitted"));
    const loss = h("select", { id: "fit-loss", name: "loss" }, ["linear", "soft_l1", "huber", "cauchy", "arctan"].map((l) => h("option", { value: l }, l)));
    const err = h("select", { id: "fit-error-model", name: "error_model" }, h("option", { value: "relative" }, "relative (ln K/K0)"), h("option", { value: "absolute" }, "absolute (K/K0)"));
    const withSpikes = h("input", { type: "checkbox", id: "fit-include-spikes", name: "include_spikes" });
    const segment = h("select", { id: "fit-segment", name: "segment" }, h("option", { value: "" }, "whole log"),
      experiment.segments.length > 1 ? experiment.segments.map((seg) => h("option", { value: String(seg.index) }, `segment ${seg.index} (${fmt(seg.rate_cm3_h, 3)} cm³/h)`)) : []);
    const status = statusLine({ id: "fit-status" });
    const cancel = h("button", { type: "button", class: "secondary", hidden: true, id: "fit-cancel" }, "Cancel fit");
    const button = h("button", { type: "submit", id: "fit-button" }, "Run fit");
    const form = h("form", { id: "fit-form", class: "inline-form", onSubmit: async (ev) => {
      ev.preventDefault();
      button.disabled = true;
      status.set("Queueing the fit…");
      try {
        const accepted = await api(`/experiments/${id}/fits`, { method: "POST", signal,
          json: { model: model.value, x: x.value, T: T.value, loss: loss.value, error_model: err.value,
                  include_spikes: withSpikes.checked, segment: segment.value === "" ? null : Number(segment.value) } });
        const job = await follow(accepted.job, { status, cancelButton: cancel, signal, label: `fit of ${model.value}` });
        if (job.status !== "succeeded") throw new Error(`fit ${job.status}${job.error ? `: ${job.error}` : ""}`);
        const fit = await api(job.result_url.replace(/^\/api\/v1/, ""), { signal });
        state.fits.push(fit);
        if (fit.success) state.shown.add(fit.id);
        drawFits();
        await redraw();
        status.set(fit.success ? `Fit #${fit.id} done: RMSE ${fmt(fit.rmse, 3)}, AIC ${fmt(fit.aic, 5)}.` : `Fit #${fit.id} did not converge: ${fit.report.message}`, fit.success ? "ok" : "error");
      } catch (e) {
        if (e.name !== "AbortError") status.set(e.message, "error");
      } finally { button.disabled = false; }
    } }, field("Model", model), field("Against", x), field("Transit time T", T), field("Loss", loss), field("Error model", err),
    field("Points", segment), h("label", { class: "check" }, withSpikes, "fit spikes too"),
    h("div", { class: "actions" }, button, cancel), status);
    return h("section", { "aria-labelledby": "run-fit-h" }, h("h3", { id: "run-fit-h" }, "Run a fit"), form);
  }

  function drawComparison() {
    const latest = state.comparisons.at(-1);
    if (!latest) { compareBox.replaceChildren(h("p", { class: "hint" }, "No comparison yet.")); return; }
    const r = latest.report;
    const rows = [...r.rows].sort((a, b) => (a.rank ?? 1e9) - (b.rank ?? 1e9));
    compareBox.replaceChildren(
      h("p", {}, `Comparison #${latest.id} (${r.n_points} points against ${r.x_unit === "s" ? "time" : "PVI"}, ${r.loss} loss, ${r.error_model} errors): best `,
        h("strong", {}, r.best ?? "none"), ". ", h("a", { href: apiUrl(`/comparisons/${latest.id}`, { format: "csv" }), download: "" }, "ranking CSV")),
      h("div", { class: "table-wrap" }, table(["Rank", "Model", "Status", "AIC", "ΔAIC", "Akaike weight", "RMSE", "Free parameters"],
        rows.map((row) => [row.rank ?? "—", row.label, row.status === "ok" ? "ok" : `${row.status}: ${row.message ?? ""}`,
          fmt(row.aic, 5), fmt(row.delta_aic, 3), fmt(row.akaike_weight, 3), fmt(row.rmse, 3), row.n_free ?? ""]),
        { id: "comparison-table", class: "compact" })));
  }

  function comparisonForm() {
    const boxes = models.map((m) => h("label", { class: "check" },
      h("input", { type: "checkbox", name: "models", value: m.name, checked: DEFAULT_COMPARISON.includes(m.name) }), m.name));
    const x = h("select", { id: "cmp-x", name: "x" }, h("option", { value: "time" }, "time"), h("option", { value: "pvi" }, "pore volumes injected"));
    const tMode = h("select", { id: "cmp-T", name: "T" },
      h("option", { value: "both" }, "both, side by side"), h("option", { value: "fixed" }, "fixed at one pore volume"),
      h("option", { value: "free" }, "fitted"));
    const status = statusLine({ id: "cmp-status" });
    const cancel = h("button", { type: "button", class: "secondary", hidden: true, id: "cmp-cancel" }, "Cancel comparison");
    const button = h("button", { type: "submit", id: "cmp-button" }, "Compare models");
    return h("form", { id: "cmp-form", class: "inline-form", onSubmit: async (ev) => {
      ev.preventDefault();
      const chosen = boxes.map((b) => b.querySelector("input")).filter((i) => i.checked).map((i) => i.value);
      if (!chosen.length) { status.set("Tick at least one model.", "error"); return; }
      button.disabled = true;
      status.set("Queueing the comparison…");
      try {
        const accepted = await api(`/experiments/${id}/comparisons`, { method: "POST", signal, json: { models: chosen, x: x.value, T: tMode.value } });
        const job = await follow(accepted.job, { status, cancelButton: cancel, signal, label: "comparison" });
        if (job.status !== "succeeded") throw new Error(`comparison ${job.status}${job.error ? `: ${job.error}` : ""}`);
        state.comparisons.push(await api(job.result_url.replace(/^\/api\/v1/, ""), { signal }));
        drawComparison();
        status.set("Comparison done.", "ok");
      } catch (e) {
        if (e.name !== "AbortError") status.set(e.message, "error");
      } finally { button.disabled = false; }
    } }, h("fieldset", { class: "checks" }, h("legend", {}, "Models to compare"), boxes), field("Against", x),
    field("Front transit time T", tMode), h("div", { class: "actions" }, button, cancel), status);
  }

  drawFits();
  drawComparison();
  await redraw();
}

const dt = (term, value) => h("div", {}, h("dt", {}, term), h("dd", {}, String(value ?? "")));
