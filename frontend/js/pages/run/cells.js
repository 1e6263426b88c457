// Run page, deposits per grain cell: the cell-by-cell onset of the paper's Figure 5.
import { draw, TOP_LEGEND } from "../../plot.js";
import { onAxis } from "./time-axis.js";

const cellNumber = (column) => Number(column.split("_").at(-1));

/** Deposit count of each grain cell against time t (s), on the axis ts; then the onsets. */
export async function drawCells(page, t, ts) {
  const { ui } = page;
  const d = page.series?.data ?? {};
  const names = Object.keys(d).filter((c) => /^deposits_cell_\d+$/.test(c)).sort((a, b) => cellNumber(a) - cellNumber(b));
  const traces = names.map((c) => ({ type: "scattergl", mode: "lines", name: `cell ${cellNumber(c) + 1}`,
    x: t.map((v) => v * ts.f), y: d[c], line: { width: 1.5 } }));
  ui.cellPlot.dataset.cells = String(names.length);
  await draw(ui.cellPlot, traces, {
    margin: { t: 40, r: 16, b: 48, l: 64 }, legend: TOP_LEGEND, height: 260,
    xaxis: { title: { text: ts.label } }, yaxis: { title: { text: "deposit particles" }, rangemode: "tozero" },
  });
  ui.onsetBox.textContent = onsetText(page, ts);
}

/** "Onset per cell (10 % of its deposit): cell 1: …; mean delay between cells …." or "". */
function onsetText(page, ts) {
  const summary = page.sim.summary;
  const onsets = summary?.cell_onset_times;
  if (!Array.isArray(onsets) || !onsets.length) return "";
  const cells = onsets.map((v, i) => `cell ${i + 1}: ${v === null ? "none" : onAxis(page, v, ts)}`).join(", ");
  const delay = summary.cell_onset_delay;
  const delayText = delay !== null && delay !== undefined ? `; mean delay between cells ${onAxis(page, delay, ts)}` : "";
  return `Onset per cell (10 % of its deposit): ${cells}${delayText}.`;
}
