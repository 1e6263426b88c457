// Run page, summary: the run's facts, dimensionless groups, warnings and all its parameters.
import { definition as dt, fmt, h, table } from "../../dom.js";
import { groupTerms, ms, warningsBox } from "../../runs.js";

const GROUP_LABELS = { U: "U (m/s)", Re: "Re", Pe: "Pe", Ma: "Ma", V_cr_over_U: "V_cr / U", cell_Reynolds: "cell Re",
  spacings_per_side: "spacings per side", K_estimate: "K estimated (m²)", U_estimate: "U estimated (m/s)",
  Ma_estimate: "Ma estimated", g_L_over_c2: "g L / c²", radius_over_dx: "smallest radius / dx",
  throat_spacings: "narrowest gap / dx" };
const timestamp = (iso) => iso.slice(0, 19).replace("T", " ");
const signedPercent = (x) => `${x >= 0 ? "+" : ""}${(100 * x).toFixed(1)} %`;

/** The (empty) summary box; drawSummary fills it. */
export function summarySection(page) {
  page.ui.summaryBox = h("div", { id: "run-summary" });
  return page.ui.summaryBox;
}

export function drawSummary(page) {
  const sim = page.sim;
  page.ui.summaryBox.replaceChildren(...[factsList(sim), groupsList(sim), warningsBox("run-warnings", sim.warnings),
    parametersDetails(sim.parameters)].filter(Boolean));
}

function geometryText(p) {
  return p.geometry === "array" ? `array ${p.nx} × ${p.ny}, D ${fmt(p.D * 1e6, 4)} µm, S ${fmt(p.S * 1e6, 4)} µm`
    : `channel ${fmt(p.channel_width * 1e6, 4)} µm × ${fmt(p.channel_length * 1e6, 4)} µm`;
}

const LATTICES = { sc: "simple cubic", bcc: "body-centred cubic", fcc: "face-centred cubic" };

function geometryText3d(p) {
  if (LATTICES[p.geometry]) return `${LATTICES[p.geometry]} cell, c ${fmt(p.solid_fraction, 4)}, L ${fmt(p.L * 1e6, 4)} µm`;
  if (p.geometry === "random") {
    return `random pack: ${p.n_beads} beads of ${fmt(2e6 * p.r_min, 4)}-${fmt(2e6 * p.r_max, 4)} µm, porosity ${fmt(p.porosity, 3)} (seed ${p.seed})`;
  }
  return `channel, gap ${fmt(p.channel_gap * 1e6, 4)} µm`;
}

/** A 3-D run's facts: the pack, the resolution, and (once finished) its K. */
function factsList3d(sim) {
  const p = sim.parameters, e = sim.estimate ?? {}, s = sim.summary ?? {};
  const dx = s.geometry?.dx;
  return h("dl", { class: "summary inline", id: "run-facts" },
    dt("Geometry", `3-D ${geometryText3d(p)}`), dx ? dt("dx", `${fmt(dx * 1e6, 4)} µm`) : null,
    dt("Particles", String(sim.n_particles)), dt("Steps", String(sim.n_steps)), dt("dt (s)", fmt(e.dt_s, 4)),
    dt("t_end", ms(sim.t_end_s)), dt("μ (Pa s)", fmt(p.mu, 4)), dt("g (m/s²)", fmt(p.g, 4)),
    s.K_final ? dt("K final (m²)", h("span", { id: "run-k-final" }, fmt(s.K_final, 4))) : null,
    s.porosity ? dt("Porosity", fmt(s.porosity, 4)) : null,
    s.zick_homsy_drag ? dt("Zick-Homsy drag K", fmt(s.zick_homsy_drag, 4)) : null,
    s.drag_reference ? dt("Stokes reference K", h("span", { id: "run-drag-reference" },
      `${fmt(s.drag_reference, 4)} (SPH ${signedPercent(s.zick_homsy_drag / s.drag_reference - 1)})`)) : null,
    dt("Created", timestamp(sim.created_at ?? "")), sim.finished_at ? dt("Finished", timestamp(sim.finished_at)) : null);
}

function factsList(sim) {
  if (sim.dimension === 3) return factsList3d(sim);
  const p = sim.parameters;
  const e = sim.estimate ?? {};
  return h("dl", { class: "summary inline", id: "run-facts" },
    dt("Geometry", geometryText(p)), dt("dx", `${fmt(p.dx * 1e6, 4)} µm`), dt("Particles", String(sim.n_particles)),
    dt("Steps", String(sim.n_steps)), dt("dt (s)", fmt(e.dt_s, 4)), dt("Injection time", ms(sim.t_end_s)),
    dt("Spin-up", ms(p.spinup_time)), dt("μ (Pa s)", fmt(p.mu, 4)), dt("V_cr (m/s)", fmt(p.V_cr, 4)),
    dt("C_cr/C_in", fmt(p.C_cr_ratio, 3)), dt("Created", timestamp(sim.created_at ?? "")),
    sim.finished_at ? dt("Finished", timestamp(sim.finished_at)) : null,
    sim.deliveries > 1 ? dt("Deliveries", String(sim.deliveries)) : null,
    sim.resumed_from_steps.length ? dt("Resumed from step", sim.resumed_from_steps.join(", ")) : null);
}

function groupsList(sim) {
  const groups = sim.dimensionless_groups ?? {};
  if (!Object.keys(groups).length) return null;
  return h("dl", { class: "summary inline", id: "run-groups", "aria-label": "Dimensionless groups" }, groupTerms(groups, GROUP_LABELS));
}

function parametersDetails(p) {
  const rows = Object.entries(p).map(([k, v]) => [k, Array.isArray(v) ? v.map((x) => fmt(x, 4)).join(", ") : String(v)]);
  return h("details", {}, h("summary", {}, "All parameters"), h("div", { class: "table-wrap" },
    table(["Parameter", "Value"], rows, { class: "compact", id: "run-parameters" })));
}
