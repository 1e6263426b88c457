// Experiment page, toolbar: x and y choices, a published curve to overlay, the downloads.
import { apiUrl } from "../../api.js";
import { field, fmt, h } from "../../dom.js";
import { redraw } from "./curve-plot.js";

function radio(page, name, value, label) {
  return h("label", { class: "radio" }, h("input", { type: "radio", name, value, checked: page.state[name] === value,
    onChange: () => { page.state[name] = value; redraw(page); } }), label);
}

function sourceNoteText(run) {
  if (!run) return "";
  const c = run.conditions;
  return ` ${c.rock_type}, ${fmt(c.rate_cm3_h, 3)} cm³/h, ${fmt(c.permeability_md, 3)} mD, ${fmt(c.temperature_c, 3)} °C; digitized from the published figure`;
}

// A published curve to compare with (digitized literature, shipped with the service).
function literatureSelect(page) {
  const source = h("span", { id: "literature-source" });
  const sourceNote = h("span", { class: "hint" });
  const select = h("select", { id: "literature-overlay", name: "overlay", onChange: () => {
    page.state.overlay = select.value;
    const run = page.publishedRuns.get(page.state.overlay);
    source.replaceChildren(run ? h("a", { href: `https://${run.source}`, rel: "noopener", target: "_blank" }, run.source) : "");
    sourceNote.textContent = sourceNoteText(run);
    redraw(page);
  } }, h("option", { value: "" }, "none"),
  page.literature.runs.map((r) => h("option", { value: r.id, selected: r.id === page.state.overlay }, r.label)));
  return h("div", { class: "overlay-pick" }, field("Published curve", select), source, sourceNote);
}

function downloads(id) {
  return h("div", { class: "downloads" }, "Download: ",
    h("a", { id: "series-csv", href: apiUrl(`/experiments/${id}/permeability`, { format: "csv", columns: "all" }), download: "" }, "series CSV"),
    " · ", h("a", { href: apiUrl(`/experiments/${id}/raw`), download: "" }, "raw file"));
}

export function toolbar(page) {
  return h("div", { class: "toolbar" },
    h("fieldset", { class: "toggle" }, h("legend", {}, "Against"),
      radio(page, "x", "time", "time (h)"), radio(page, "x", "pvi", "pore volumes injected")),
    h("fieldset", { class: "toggle" }, h("legend", {}, "Show"),
      radio(page, "y", "ratio", "K/K0"), radio(page, "y", "k", "K (mD)")),
    literatureSelect(page),
    downloads(page.id));
}
