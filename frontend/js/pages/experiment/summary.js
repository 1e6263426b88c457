// Experiment page, summary: the experiment's facts as a definition list.
import { definition as dt, fmt, h } from "../../dom.js";

export function summaryList(page) {
  const { experiment, flagged, missing, spikes } = page;
  const s = experiment.summary;
  const meta = experiment.metadata;
  const nFlagged = flagged.length + missing.length + spikes.length;
  return h("dl", { class: "summary inline", id: "experiment-summary" },
    dt("Test date", experiment.test_date ?? "—"), dt("Temperature (°C)", fmt(experiment.temperature_c, 3) || "—"),
    dt("Rate (cm³/h)", fmt(s.mean_rate_m3_s * 3.6e9, 4)), dt("Viscosity (cP)", fmt(s.viscosity_pa_s * 1e3, 4)),
    dt("K0 (mD)", fmt(experiment.k0_md, 4)), dt("Final K/K0", fmt(experiment.final_k_over_k0, 3)),
    dt("PVI at the end", fmt(experiment.pvi_end, 3)), dt("Points", experiment.n_points),
    dt("Flagged", nFlagged), dt("Missing values", missing.length), dt("Spikes", spikes.length),
    dt("Tube", `${fmt(meta.tube_length_m, 4)} m × ${fmt(meta.tube_inner_diameter_m * 1e3, 3)} mm`),
    dt("File", experiment.raw_filename));
}
