// Page 6: choose an experiment and a finished run; the run's cell fit, up-scaled with the
// slim-tube model (21) and the experiment's transit time T (fixed or fitted), over the
// measured K/K0.
import { api, ApiError } from "../api.js";
import { field, fmt, h, statusLine } from "../dom.js";
import { draw } from "../plot.js";
import { ms } from "../runs.js";

export async function render(view, ctx) {
  const signal = ctx.signal;
  const q = ctx.query;
  const chosen = { experiment: q.get("experiment") ?? "", run: q.get("run") ?? "", T: q.get("T") === "fit" ? "fit" : "fixed" };
  const [experiments, runs] = await Promise.all([
    api("/experiments?limit=200&sort=name&order=asc", { signal }),
    api("/simulations?status=succeeded&limit=200", { signal }),
  ]);
  // A run named in the link but not among the newest finished ones is still offered.
  if (chosen.run && !runs.items.some((r) => String(r.id) === chosen.run)) {
    try { runs.items.unshift(await api(`/simulations/${Number(chosen.run)}`, { signal })); } catch (err) {
      if (err.name === "AbortError") throw err;
    }
  }

  const go = (changes) => {
    const next = new URLSearchParams({ ...chosen, ...changes });
    for (const [k, v] of [...next]) if (v === "" || (k === "T" && v === "fixed")) next.delete(k);
    ctx.navigate("/prediction", next);
  };
  const experimentSelect = h("select", { id: "pred-experiment", name: "experiment" },
    h("option", { value: "" }, experiments.items.length ? "— choose an experiment —" : "no experiments stored"),
    experiments.items.map((e) => h("option", { value: String(e.id), selected: String(e.id) === chosen.experiment },
      `${e.name}${e.test_date ? ` (${e.test_date})` : ""}`)));
  const runSelect = h("select", { id: "pred-run", name: "run" },
    h("option", { value: "" }, runs.items.length ? "— choose a run —" : "no finished runs"),
    runs.items.map((r) => h("option", { value: String(r.id), selected: String(r.id) === chosen.run }, runLabel(r))));
  const radio = (value, label) => h("label", { class: "radio" },
    h("input", { type: "radio", name: "T", value, checked: chosen.T === value, onChange: () => go({ T: value }) }), label);
  experimentSelect.addEventListener("change", () => go({ experiment: experimentSelect.value }));
  runSelect.addEventListener("change", () => go({ run: runSelect.value }));

  const plot = h("div", { id: "prediction-plot", class: "plot", role: "img", "aria-label": "Measured K/K0 and the up-scaled slim-tube curve" });
  const result = h("div", { id: "prediction-result" });
  const status = statusLine({ id: "prediction-status" });
  view.append(
    h("h2", {}, "Slim-tube prediction from a pore-scale run"),
    h("p", { class: "lead" }, "The run's single-cell fit (K_fin/K_init, τ) is up-scaled with the slim-tube curve (21); T is the experiment's time at one pore volume injected, or fitted."),
    h("form", { id: "prediction-form", class: "inline-form", onSubmit: (ev) => ev.preventDefault() },
      field("Experiment", experimentSelect), field("Run", runSelect),
      h("fieldset", { class: "toggle" }, h("legend", {}, "Transit time T"), radio("fixed", "fixed: one pore volume"), radio("fit", "fitted"))),
    status, result, plot);

  if (!chosen.experiment || !chosen.run) {
    status.set("Choose an experiment and a finished run.");
    plot.hidden = true;
    return;
  }
  const eid = Number(chosen.experiment), rid = Number(chosen.run);
  let p;
  try {
    p = await api(`/simulations/${rid}/prediction?experiment=${eid}&T=${chosen.T}`, { signal });
  } catch (err) {
    if (err.name === "AbortError" || !(err instanceof ApiError) || ![404, 409, 422].includes(err.status)) throw err;
    plot.hidden = true;
    const tryFit = err.status === 422 && chosen.T === "fixed" && err.detail?.field === "T";
    status.set(err.status === 409 ? `Run #${rid} cannot be up-scaled: ${err.message}` : `No prediction: ${err.message}`, "error");
    status.setAttribute("role", "alert");
    if (tryFit) {
      result.replaceChildren(h("p", {}, "T cannot be fixed for this experiment: ",
        h("button", { type: "button", id: "try-fit", onClick: () => go({ T: "fit" }) }, "try T = fit")));
    }
    return;
  }
  const hours = (xs) => xs.map((v) => v / 3600);
  result.replaceChildren(h("dl", { class: "summary inline", id: "prediction-summary" },
    dt("T", `${fmt(p.T_s / 3600, 4)} h (${p.T_mode === "fit" ? "fitted" : "one pore volume"})`),
    p.T_ci95 ? dt("T 95 %", `${fmt(p.T_ci95[0] / 3600, 4)} … ${fmt(p.T_ci95[1] / 3600, 4)} h`) : null,
    dt("K_fin/K_init", fmt(p.k_fin_over_k_init, 4)), dt("τ", ms(p.tau_s)), dt("α", fmt(p.alpha, 3)),
    dt("RMSE (K/K0)", h("span", { id: "prediction-rmse" }, fmt(p.rmse, 3))),
    dt("Experiment", h("a", { href: `#/experiments/${eid}` }, experiments.items.find((e) => e.id === eid)?.name ?? `#${eid}`)),
    dt("Run", h("a", { href: `#/runs/${rid}` }, `#${rid}`))));
  await draw(plot, [
    { type: "scattergl", mode: "markers", name: "K/K0 measured", x: hours(p.measured.time_s), y: p.measured.k_over_k0,
      marker: { size: 3, color: "#1f4e9c" } },
    { type: "scatter", mode: "lines", name: `slim-tube curve (21) from run #${rid}`, x: hours(p.predicted.time_s), y: p.predicted.k_over_k0,
      line: { color: "#d62728", width: 2.5 } },
  ], { margin: { t: 40, r: 16, b: 48, l: 64 }, legend: { orientation: "h", x: 0, y: 1, yanchor: "bottom" },
    xaxis: { title: { text: "time (h)" } }, yaxis: { title: { text: "K/K0" }, rangemode: "tozero" } });
  status.set(`${p.measured.time_s.length} measured points; RMSE ${fmt(p.rmse, 3)}.`, "ok");
}

function runLabel(r) {
  const p = r.parameters;
  const geometry = p.geometry === "array" ? `array ${p.nx}×${p.ny}` : "channel";
  return `#${r.id} — ${geometry}, dx ${fmt(p.dx * 1e6, 3)} µm, ${ms(r.t_end_s)}, V_cr ${fmt(p.V_cr, 3)} m/s`;
}

const dt = (term, value) => h("div", {}, h("dt", {}, term), h("dd", {}, value));
