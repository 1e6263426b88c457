// Plotly helpers: WebGL traces for long series, and a timed draw the tests and bench read.
export const PLOT_CONFIG = { responsive: true, displaylogo: false, scrollZoom: false };
/** A horizontal legend above the plot area. */
export const TOP_LEGEND = { orientation: "h", x: 0, y: 1, yanchor: "bottom" };

/** Draw with Plotly.react and resolve after the next frame; the time (ms) is kept on the div. */
export async function draw(div, traces, layout) {
  const t0 = performance.now();
  await Plotly.react(div, traces, { margin: { t: 24, r: 16, b: 48, l: 64 }, hovermode: "closest",
    legend: { orientation: "h", y: -0.2 }, ...layout }, PLOT_CONFIG);
  await new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve)));
  const ms = performance.now() - t0;
  div.dataset.plotMs = ms.toFixed(1);
  div.dataset.plotted = String(Number(div.dataset.plotted ?? 0) + 1);
  return ms;
}

/** Linear interpolation of x into (xs, ys); xs non-decreasing; ends held. */
export function interp(x, xs, ys) {
  const out = new Array(x.length);
  let j = 0;
  const n = xs.length;
  for (let i = 0; i < x.length; i++) {
    const v = x[i];
    if (v === null || !Number.isFinite(v)) { out[i] = null; continue; }
    if (v <= xs[0]) { out[i] = ys[0]; continue; }
    if (v >= xs[n - 1]) { out[i] = ys[n - 1]; continue; }
    if (v < xs[j]) j = 0;
    while (j < n - 2 && xs[j + 1] < v) j++;
    const span = xs[j + 1] - xs[j];
    out[i] = span > 0 ? ys[j] + (ys[j + 1] - ys[j]) * (v - xs[j]) / span : ys[j];
  }
  return out;
}

export const purge = (div) => { if (window.Plotly && div) Plotly.purge(div); };
