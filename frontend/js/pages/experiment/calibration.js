// Experiment page, pore-scale calibration: the calibrations of the deposition rule to this curve
// (page #/calibrations/{id}) and the form that starts one.
import { api } from "../../api.js";
import { field, fmt, h, statusLine, table } from "../../dom.js";
import { whileBusy } from "./forms.js";

const CALIBRATION_HINT = "V_cr/U of the deposition rule varied over a sweep of pore-scale runs (the paper's Figure 7 groups held), "
  + "inverted for this curve's K_fin/K_init; the runs take minutes each at S/dx = 20.";

export function calibrationSection(page) {
  return h("section", { "aria-labelledby": "cal-h" }, h("h3", { id: "cal-h" }, "Pore-scale calibration"), calibrationList(page),
    page.ctx.canWrite ? calibrationForm(page) : null);
}

function calibrationList(page) {
  const items = page.calibrations.items;
  if (!items.length) return h("p", { class: "hint", id: "calibrations" }, "No calibration yet.");
  return h("div", { class: "table-wrap", id: "calibrations" }, table(["#", "Status", "Calibrated", "K_fin/K_init target", "RMSE"],
    items.map((c) => {
      const name = Object.keys(c.request.vary)[0];
      const v = c.result?.calibrated?.[name];
      return [h("a", { href: `#/calibrations/${c.id}` }, `#${c.id}${c.name ? ` ${c.name}` : ""}`), c.status,
        v ? `${name} = ${fmt(v.value, 4)}` : "", fmt(c.target.k_fin_ratio.value, 3), fmt(c.prediction?.rmse, 3)];
    }), { class: "compact" }));
}

function calibrationInputs() {
  const num = (name, value, step = "any") => h("input", { id: `cal-${name}`, name, type: "number", value, step, min: "0", required: true });
  return { vmin: num("vmin", "1.5"), vmax: num("vmax", "3"), n: num("n", "4", "1"),
    dx: num("s-over-dx", "20"), nx: num("nx", "2", "1"), tEnd: num("t-end", "3"),
    steady: h("input", { id: "cal-steady", name: "steady", type: "checkbox", checked: true }) };
}

/** POST the calibration and open its page. */
async function startCalibration(page, f, status) {
  status.set("Fitting the target and queueing the sweep…");
  const body = { experiment_id: page.id, vary: { V_cr_over_U: { min: Number(f.vmin.value), max: Number(f.vmax.value), n: Number(f.n.value) } },
    base_groups: { S_over_dx: Number(f.dx.value), nx: Number(f.nx.value), t_end: Number(f.tEnd.value), stop_when_steady: f.steady.checked } };
  const accepted = await api("/calibrations", { method: "POST", signal: page.signal, json: body });
  location.hash = `#/calibrations/${accepted.calibration.id}`;
}

function calibrationForm(page) {
  const f = calibrationInputs();
  const status = statusLine({ id: "cal-form-status" });
  const button = h("button", { type: "submit", id: "cal-button" }, "Calibrate");
  return h("form", { id: "cal-form", class: "inline-form", onSubmit: (ev) => {
    ev.preventDefault();
    return whileBusy(button, status, () => startCalibration(page, f, status));
  } }, h("p", { class: "hint" }, CALIBRATION_HINT),
  field("V_cr/U from", f.vmin), field("V_cr/U to", f.vmax), field("sweep points", f.n), field("resolution S/dx", f.dx), field("cells along the flow", f.nx),
  field("t_end (S/U)", f.tEnd), h("label", { class: "check" }, f.steady, "stop each run once K/K_init levels off"),
  h("div", { class: "actions" }, button), status);
}
