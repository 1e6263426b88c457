// New-run page, parameter fields: one input per parameter of the API's table, with its unit,
// range and starting value (Table 3's or the parent's) in the hint.
import { field, h } from "../../dom.js";
import { shown } from "./values.js";

function rangeText(p) {
  if (p.type === "bool" || p.choices || p.type === "list[float]") return "";
  const lo = p.minimum === null ? null : `${p.exclusive_minimum ? ">" : "≥"} ${p.minimum}`;
  const hi = p.maximum === null ? null : `≤ ${p.maximum}`;
  return [lo, hi].filter(Boolean).join(", ");
}

/** The hint: description, range, and the parent's or Table 3's value (the Figure 7 value is the
 *  field's starting value; the hint keeps Table 3's). */
function hintText(page, p) {
  const { parent } = page;
  const parentValue = p.name === "snapshot_times" && page.parentDefaultSnapshots ? "default" : shown(parent?.parameters[p.name], p.type);
  const from = parent ? `parent: ${parentValue || "automatic"}` : `${page.defaultsName}: ${shown(p.default, p.type) || "automatic"}`;
  return [p.description, rangeText(p), from].filter(Boolean).join(" · ");
}

function inputFor(p, value, id) {
  if (p.type === "bool") return h("input", { id, name: p.name, type: "checkbox", checked: !!value });
  if (p.choices) return h("select", { id, name: p.name }, p.choices.map((c) => h("option", { value: c, selected: c === value }, c)));
  const input = h("input", { id, name: p.name, type: "text", autocomplete: "off", spellcheck: false,
    inputmode: p.type.startsWith("int") ? "numeric" : "decimal",
    placeholder: p.type === "list[float]" ? "default: 11 evenly over [0, t_end]" : p.type.endsWith("| null") ? "automatic" : null });
  input.value = shown(value, p.type);
  return input;
}

/** A checkbox with its name as the label, its hint and its error slot. */
function checkField(p, input, hint) {
  const id = input.id;
  const hintEl = h("small", { id: `${id}-hint`, class: "hint" }, hint);
  input.setAttribute("aria-describedby", `${id}-hint ${id}-error`);
  return h("div", { class: "field check-field", dataset: { name: p.name } },
    h("label", { class: "check", for: id }, input, p.name), hintEl, h("p", { id: `${id}-error`, class: "field-error", role: "alert" }));
}

/** The field of parameter p; its input goes to page.inputs. */
export function parameterField(page, p) {
  const input = inputFor(p, page.base[p.name], `p-${p.name}`);
  page.inputs.set(p.name, input);
  const hint = hintText(page, p);
  if (p.type === "bool") return checkField(p, input, hint);
  const wrap = field(`${p.name}${p.unit ? ` (${p.unit})` : ""}`, input, hint);
  wrap.dataset.name = p.name;
  return wrap;
}
