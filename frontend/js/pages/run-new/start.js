// New-run page, starting point: the parameter table, the parent (for a re-run) and the presets,
// and the values the form opens on.
import { api } from "../../api.js";

const DEFAULT_SNAPSHOTS = 11;

/** Snapshot times spread as the solver's default: 11 evenly over [0, t_end]. */
function isDefaultSpread(times, tEnd) {
  if (!Array.isArray(times) || times.length !== DEFAULT_SNAPSHOTS) return false;
  return times.every((t, k) => Math.abs(t - tEnd * k / (DEFAULT_SNAPSHOTS - 1)) <= 1e-12 * Math.max(tEnd, 1e-300));
}

/** A preset's values over Table 3's (the parameters a preset leaves out keep their default). */
function presetValues(table, preset) {
  return Object.fromEntries(table.map((p) => [p.name,
    preset && p.name in preset.parameters ? preset.parameters[p.name] : p.default]));
}

/** What the form starts from: the paper's Figure 7 run, or the parent's parameters. */
function startValues(table, parent, figure7) {
  if (!parent) return presetValues(table, figure7);
  return Object.fromEntries(table.map((p) => [p.name, parent.parameters[p.name] ?? p.default]));
}

/** The page object the sections share (the form's inputs and elements are added by them).
 *  A 3-D run (?dimension=3, or a 3-D parent) has its own parameter table and defaults (one
 *  simple-cubic cell) and no 2-D presets. */
export async function loadStart(ctx) {
  const signal = ctx.signal;
  const parentId = ctx.query.get("parent") ? Number(ctx.query.get("parent")) : null;
  const parent = parentId ? await api(`/simulations/${parentId}`, { signal }) : null;
  const dimension = parent ? parent.dimension : (ctx.query.get("dimension") === "3" ? 3 : 2);
  const [table, presetList] = await Promise.all([
    api(`/simulations/parameters?dimension=${dimension}`, { signal }),
    dimension === 2 ? api("/simulations/presets", { signal }) : [],
  ]);
  const figure7 = presetList.find((p) => p.name === "paper_figure7");
  const steady = presetList.find((p) => p.name === "steady_permeability");
  const base = startValues(table, parent, figure7);
  if (dimension === 3 && !parent) base.stop_when_steady = true;   // a 3-D run asks for its K
  const parentDefaultSnapshots = parent ? isDefaultSpread(parent.parameters.snapshot_times, parent.parameters.t_end) : true;
  if (parent && parentDefaultSnapshots) base.snapshot_times = null;
  return {
    ctx, signal, dimension, table, parent, figure7, base, parentDefaultSnapshots,
    specs: new Map(table.map((p) => [p.name, p])),
    names: table.map((p) => p.name),
    // Table 3 (the solver's defaults): what a new run's request is the difference from.
    table3: Object.fromEntries(table.map((p) => [p.name, p.default])),
    // The steady permeability of one cell (rate drive, fitted walls, steady mode), one click away.
    steady: steady ? presetValues(table, steady) : null,
    steadyTitle: steady ? steady.description : "",
    steadySent: null,   // the request the preset makes once loaded (run-new.js)
    startName: parent ? `run #${parent.id}` : (dimension === 3 ? "the 3-D defaults" : "the paper's Figure 7"),
    defaultsName: dimension === 3 ? "3-D default" : "Table 3",
    inputs: new Map(), ui: {}, seq: 0, timer: null, okFor: null,
  };
}
