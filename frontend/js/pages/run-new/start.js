// New-run page, starting point: the parameter table, the parent (for a re-run) and the presets,
// and the values the form opens on.
import { api } from "../../api.js";

const DEFAULT_SNAPSHOTS = 11;

/** Snapshot times spread as the solver's default: 11 evenly over [0, t_end]. */
function isDefaultSpread(times, tEnd) {
  if (!Array.isArray(times) || times.length !== DEFAULT_SNAPSHOTS) return false;
  return times.every((t, k) => Math.abs(t - tEnd * k / (DEFAULT_SNAPSHOTS - 1)) <= 1e-12 * Math.max(tEnd, 1e-300));
}

/** What the form starts from: the paper's Figure 7 run, or the parent's parameters. */
function startValues(table, parent, figure7) {
  const base = {};
  for (const p of table) {
    base[p.name] = parent ? parent.parameters[p.name] ?? p.default
      : (figure7 && p.name in figure7.parameters ? figure7.parameters[p.name] : p.default);
  }
  return base;
}

/** The page object the sections share (the form's inputs and elements are added by them). */
export async function loadStart(ctx) {
  const signal = ctx.signal;
  const parentId = ctx.query.get("parent") ? Number(ctx.query.get("parent")) : null;
  const [table, parent, presetList] = await Promise.all([
    api("/simulations/parameters", { signal }),
    parentId ? api(`/simulations/${parentId}`, { signal }) : null,
    api("/simulations/presets", { signal }),
  ]);
  const figure7 = presetList.find((p) => p.name === "paper_figure7");
  const base = startValues(table, parent, figure7);
  const parentDefaultSnapshots = parent ? isDefaultSpread(parent.parameters.snapshot_times, parent.parameters.t_end) : true;
  if (parent && parentDefaultSnapshots) base.snapshot_times = null;
  return {
    ctx, signal, table, parent, figure7, base, parentDefaultSnapshots,
    specs: new Map(table.map((p) => [p.name, p])),
    names: table.map((p) => p.name),
    // Table 3 (the solver's defaults): what a new run's request is the difference from.
    table3: Object.fromEntries(table.map((p) => [p.name, p.default])),
    startName: parent ? `run #${parent.id}` : "the paper's Figure 7",
    inputs: new Map(), ui: {}, seq: 0, timer: null, okFor: null,
  };
}
