// Shared by the pore-scale run pages: statuses, durations, and where an API error belongs.
import { definition, fmt, h } from "./dom.js";

export const FINAL = new Set(["succeeded", "failed", "cancelled"]);
export const STATUSES = ["queued", "running", "succeeded", "failed", "cancelled"];

/** A status as a small coloured badge (text first: colour is never the only cue). */
export const badge = (status) => h("span", { class: `badge badge-${status}`, dataset: { status } }, status);

/** The terms of a dimensionless-groups list: each group by its label, ∞ for null. */
export const groupTerms = (groups, labels) =>
  Object.entries(groups).map(([k, v]) => definition(labels[k] ?? k, v === null ? "∞" : fmt(v, 3)));

/** A box listing warnings (nothing when there are none). */
export const warningsBox = (id, warnings) =>
  (warnings.length ? h("div", { class: "warnings", id }, h("ul", {}, warnings.map((w) => h("li", {}, w)))) : null);

/** Seconds as "42 s", "3 min 20 s", "2 h 5 min"; "" for null. */
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "";
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${s % 60} s`;
  return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min`;
}

/** Simulated time in ms, e.g. "3.2 ms". */
export const ms = (seconds) => (seconds === null || seconds === undefined ? "" : `${Number((seconds * 1e3).toPrecision(4))} ms`);

/**
 * Where each problem of a 422 from the simulations API belongs: [{name, message}] with name a
 * parameter (or null: the whole request). FastAPI's list names the field in loc (after
 * "parameters" or "changes"); a cross-field error stops at "parameters" and names the fields in
 * its text, so it goes next to each named one. A limit error says {field: "parameters.t_end"}.
 */
export function parameterProblems(err, names) {
  const d = err?.detail;
  const known = new Set(names);
  const out = [];
  const mentioned = (text) => names.filter((n) => new RegExp(`(^|[^\\w.])${n}([^\\w]|$)`).test(text));
  if (Array.isArray(d)) {
    for (const e of d) {
      const loc = (e.loc ?? []).filter((x) => x !== "body");
      const at = loc.findIndex((x) => x === "parameters" || x === "parameters_3d" || x === "changes");
      const name = at >= 0 ? loc[at + 1] : loc.at(-1);
      const msg = String(e.msg ?? "").replace(/^Value error, /, "");
      if (known.has(name)) out.push({ name, message: msg });
      else {
        const named = mentioned(msg);
        if (named.length) for (const n of named) out.push({ name: n, message: msg });
        else out.push({ name: null, message: `${loc.join(".")}: ${msg}` });
      }
    }
  } else if (d && typeof d === "object") {
    const name = String(d.field ?? "").split(".").at(-1);
    const text = `${d.message ?? ""}${d.expected ? `; expected ${d.expected}` : ""}`;
    out.push({ name: known.has(name) ? name : null, message: text });
  } else {
    out.push({ name: null, message: err?.message ?? String(d) });
  }
  return out;
}
