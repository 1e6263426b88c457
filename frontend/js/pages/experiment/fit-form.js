// Experiment page, "Run a fit": model, x variable, transit time, loss, error model, points;
// the fit runs on the job queue and is added to the table and the plot.
import { api } from "../../api.js";
import { field, fmt, h, statusLine } from "../../dom.js";
import { redraw } from "./curve-plot.js";
import { drawFits } from "./fits.js";
import { jobResult, whileBusy } from "./forms.js";

const options = (pairs) => pairs.map(([value, label]) => h("option", { value }, label));

function fitInputs(page) {
  const { models, experiment } = page;
  const segments = experiment.segments.length > 1
    ? experiment.segments.map((seg) => [String(seg.index), `segment ${seg.index} (${fmt(seg.rate_cm3_h, 3)} cm³/h)`]) : [];
  return {
    model: h("select", { id: "fit-model", name: "model" },
      models.map((m) => h("option", { value: m.name, selected: m.name === "slim_tube" }, `${m.name} — ${m.title}`))),
    x: h("select", { id: "fit-x", name: "x" }, options([["time", "time"], ["pvi", "pore volumes injected"]])),
    T: h("select", { id: "fit-T", name: "T" }, options([["fixed", "fixed: front transit time"], ["free", "fitted"]])),
    loss: h("select", { id: "fit-loss", name: "loss" }, ["linear", "soft_l1", "huber", "cauchy", "arctan"].map((l) => h("option", { value: l }, l))),
    err: h("select", { id: "fit-error-model", name: "error_model" }, options([["relative", "relative (ln K/K0)"], ["absolute", "absolute (K/K0)"]])),
    withSpikes: h("input", { type: "checkbox", id: "fit-include-spikes", name: "include_spikes" }),
    segment: h("select", { id: "fit-segment", name: "segment" }, h("option", { value: "" }, "whole log"), options(segments)),
  };
}

const fitRequest = (f) => ({ model: f.model.value, x: f.x.value, T: f.T.value, loss: f.loss.value, error_model: f.err.value,
  include_spikes: f.withSpikes.checked, segment: f.segment.value === "" ? null : Number(f.segment.value) });

/** Queue the fit, follow it, then add it to the table (shown when it converged) and redraw. */
async function runFit(page, f, status, cancel) {
  const { signal } = page;
  status.set("Queueing the fit…");
  const accepted = await api(`/experiments/${page.id}/fits`, { method: "POST", signal, json: fitRequest(f) });
  const fit = await jobResult(accepted.job, { status, cancelButton: cancel, signal, label: `fit of ${f.model.value}`, what: "fit" });
  page.state.fits.push(fit);
  if (fit.success) page.state.shown.add(fit.id);
  drawFits(page);
  await redraw(page);
  status.set(fit.success ? `Fit #${fit.id} done: RMSE ${fmt(fit.rmse, 3)}, AIC ${fmt(fit.aic, 5)}.` : `Fit #${fit.id} did not converge: ${fit.report.message}`, fit.success ? "ok" : "error");
}

export function fitForm(page) {
  const f = fitInputs(page);
  const status = statusLine({ id: "fit-status" });
  const cancel = h("button", { type: "button", class: "secondary", hidden: true, id: "fit-cancel" }, "Cancel fit");
  const button = h("button", { type: "submit", id: "fit-button" }, "Run fit");
  const form = h("form", { id: "fit-form", class: "inline-form", onSubmit: (ev) => {
    ev.preventDefault();
    return whileBusy(button, status, () => runFit(page, f, status, cancel));
  } }, field("Model", f.model), field("Against", f.x), field("Transit time T", f.T), field("Loss", f.loss), field("Error model", f.err),
  field("Points", f.segment), h("label", { class: "check" }, f.withSpikes, "fit spikes too"),
  h("div", { class: "actions" }, button, cancel), status);
  return h("section", { "aria-labelledby": "run-fit-h" }, h("h3", { id: "run-fit-h" }, "Run a fit"), form);
}
