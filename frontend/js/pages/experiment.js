// Page 3: one experiment. K/K0 (or K in mD) against time or pore volumes injected, flagged
// points marked, fitted models overlaid with their parameters, residuals, fits and a model
// comparison run on the job queue, CSV downloads, and published curves (GET /literature)
// overlaid for comparison. Each section is a module of experiment/; they share one page object.
import { h, statusLine } from "../dom.js";
import { calibrationSection } from "./experiment/calibration.js";
import { comparisonSection, drawComparison } from "./experiment/comparison.js";
import { correctionSection } from "./experiment/correction.js";
import { redraw } from "./experiment/curve-plot.js";
import { loadExperiment } from "./experiment/data.js";
import { fitForm } from "./experiment/fit-form.js";
import { drawFits, fitsSection } from "./experiment/fits.js";
import { historySection, segmentsSection } from "./experiment/records.js";
import { summaryList } from "./experiment/summary.js";
import { toolbar } from "./experiment/toolbar.js";

export async function render(view, ctx) {
  const page = await loadExperiment(ctx, Number(ctx.params[0]));
  const { experiment } = page;
  view.append(
    h("div", { class: "title-row" }, h("h2", {}, experiment.name), h("a", { href: "#/experiments" }, "← all experiments")),
    summaryList(page), toolbar(page), ...plotParts(page),
    fitsSection(page),
    ctx.canWrite ? fitForm(page) : "",  // native append would write a null as text
    ctx.canWrite ? correctionSection(page) : "",
    historySection(experiment), comparisonSection(page), calibrationSection(page));
  drawFits(page);
  drawComparison(page);
  await redraw(page);
}

/** The curve plot and its status, the segments table (when there are several), the residuals. */
function plotParts(page) {
  const ui = page.ui;
  ui.mainPlot = h("div", { id: "main-plot", class: "plot", role: "img", "aria-label": "Permeability curve" });
  ui.residualPlot = h("div", { id: "residual-plot", class: "plot small", role: "img", "aria-label": "Residuals of the shown fits" });
  ui.plotStatus = statusLine({ id: "plot-status" });
  return [ui.mainPlot, ui.plotStatus, page.experiment.segments.length > 1 ? segmentsSection(page.experiment) : "",
    h("h3", {}, "Residuals (measured − model, K/K0)"), ui.residualPlot];
}
