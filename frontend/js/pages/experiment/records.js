// Experiment page, record tables: the segments (rate steps) and the history of upload and corrections.
import { fmt, h, table } from "../../dom.js";

export function segmentsSection(experiment) {
  return h("section", { "aria-labelledby": "segments-h" }, h("h3", { id: "segments-h" }, `Segments (${experiment.segments.length} rates)`),
    h("div", { class: "table-wrap" }, table(["Segment", "Points", "From (h)", "To (h)", "PVI from", "PVI to", "Rate (cm³/h)", "K0 (mD)", "Final K/K0 (segment K0)"],
      experiment.segments.map((seg) => [seg.index, seg.n_points, fmt(seg.t_start_s / 3600, 4), fmt(seg.t_end_s / 3600, 4),
        fmt(seg.pvi_start, 4), fmt(seg.pvi_end, 4), fmt(seg.rate_cm3_h, 4), fmt(seg.k0_md, 4), fmt(seg.final_k_over_k0, 3)]),
      { id: "segments-table", class: "compact segments-table" })));
}

/** A correction's changed fields, "field: old → new; …", with the results it marked stale. */
function correctionText(a) {
  const changed = Object.entries(a.changes.metadata ?? {}).map(([k, v]) => `${k}: ${fmt(v.old, 5) || v.old} → ${fmt(v.new, 5) || v.new}`).join("; ");
  return `${changed}${a.changes.results_marked_stale ? ` (${a.changes.results_marked_stale} results marked stale)` : ""}`;
}

// The audit list: the upload and every correction, with each changed field.
export function historySection(experiment) {
  const rows = experiment.audit.map((a) => [new Date(a.at).toLocaleString(), a.user_email || "—", a.action === "upload" ? "uploaded" : "corrected",
    a.action === "upload" ? a.changes.filename ?? "" : correctionText(a), a.reason ?? ""]);
  return h("section", { "aria-labelledby": "audit-h" }, h("h3", { id: "audit-h" }, "History"),
    h("div", { class: "table-wrap" }, table(["When", "Who", "What", "Changes", "Why"], rows, { id: "audit-table", class: "compact" })));
}
