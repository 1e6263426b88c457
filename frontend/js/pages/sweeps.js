// Page 5c: sweeps, newest first; each links to its design chart.
import { api } from "../api.js";
import { fmt, h, table } from "../dom.js";

export async function render(view, ctx) {
  const page = await api("/sweeps?limit=100", { signal: ctx.signal });
  const rows = page.items.map((s) => [
    h("a", { href: `#/sweeps/${s.id}` }, `#${s.id}`),
    s.name || "",
    Object.entries(s.varied).map(([k, v]) => `${k}: ${v.map((x) => fmt(x, 3)).join(", ")}`).join("; "),
    s.by_groups ? "groups" : "parameters",
    Object.entries(s.status_counts).map(([k, v]) => `${v} ${k}`).join(", "),
    s.created_at.slice(0, 16).replace("T", " "),
  ]);
  view.append(
    h("div", { class: "title-row" }, h("h2", {}, "Sweeps"), h("a", { href: "#/runs" }, "← all runs")),
    h("p", { class: "lead" }, "A sweep runs one pore-scale simulation per point of a grid over one or two deposition "
      + "parameters; its page draws the map from those parameters to K_fin/K_init and τ U / S (the design chart)."),
    page.items.length
      ? h("div", { class: "table-wrap" }, table(["Sweep", "Name", "Varied", "By", "Runs", "Created"], rows, { id: "sweeps", class: "list" }))
      : h("p", { id: "no-sweeps", class: "hint" }, "No sweeps yet: POST /api/v1/sweeps with base_groups and vary (see docs/simulations.md)."));
}
