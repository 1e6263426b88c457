// Experiment page, data: everything the page shows, fetched at once, with the flagged points
// sorted out and the time <-> PVI map; the page object the sections share.
import { api } from "../../api.js";

const SERIES_COLUMNS = "time_s,time_h,pvi,k_md,k_over_k0,flags,source_line,segment,k_over_k0_segment";

/** Missing values have no K (drawn as ticks on the x axis); spikes have their own trace; every
 *  other flag is marked with a cross. Indices of each kind. */
function flagIndices(d, bits) {
  const flagged = [], missing = [], spikes = [];
  for (let i = 0; i < d.time_s.length; i++) {
    if (d.flags[i] & bits.missing_value) missing.push(i);
    else if (d.flags[i] & bits.spike) spikes.push(i);
    else if (d.flags[i]) flagged.push(i);
  }
  return { flagged, missing, spikes };
}

/** time <-> pvi for fits made against the other variable (both non-decreasing). */
function timePviMap(d) {
  const mapIdx = [];
  for (let i = 0; i < d.time_s.length; i++) if (Number.isFinite(d.time_s[i]) && Number.isFinite(d.pvi[i])) mapIdx.push(i);
  return { tS: mapIdx.map((i) => d.time_s[i]), pv: mapIdx.map((i) => d.pvi[i]) };
}

/** The view's choices from the address: ?x=pvi, ?y=k, ?overlay=<published run>. */
function viewState(query, fits, comparisons) {
  return { x: query.get("x") === "pvi" ? "pvi" : "time", y: query.get("y") === "k" ? "k" : "ratio",
           fits, shown: new Set(fits.filter((f) => f.success).slice(-3).map((f) => f.id)), comparisons,
           overlay: query.get("overlay") ?? "" };
}

export async function loadExperiment(ctx, id) {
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
  const d = series.data;
  return {
    id, ctx, signal, experiment, series, models, literature, calibrations, d, n: d.time_s.length,
    state: viewState(ctx.query, fits, comparisons),
    publishedRuns: new Map(literature.runs.map((r) => [r.id, r])),
    spikeBit: series.flag_bits.spike,
    ...flagIndices(d, series.flag_bits), ...timePviMap(d), ui: {},
  };
}
