// Small DOM helpers: build elements without innerHTML (no injection from API text).

/** h("tag", {attrs, onClick: fn, dataset: {...}}, ...children) -> Element */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs ?? {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith("on") && typeof value === "function") {
      el.addEventListener(key.slice(2).toLowerCase(), value);
    } else if (key === "dataset") {
      Object.assign(el.dataset, value);
    } else if (key === "class") {
      el.className = value;
    } else if (key in el && typeof value !== "string") {
      el[key] = value;
    } else {
      el.setAttribute(key, value === true ? "" : value);
    }
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : String(child));
  }
}

/** A number with `digits` significant digits; "" for null/NaN. */
export function fmt(value, digits = 4) {
  if (value === null || value === undefined || Number.isNaN(Number(value))) return "";
  const v = Number(value);
  if (v !== 0 && (Math.abs(v) >= 1e6 || Math.abs(v) < 1e-3)) return v.toExponential(digits - 1);
  return String(Number(v.toPrecision(digits)));
}

/** A 95 % interval "low … high"; an end the data do not bound is null (open on that side),
 *  and `unbounded` stands for both ends null. */
export function intervalText(low, high, unbounded = "not identifiable") {
  if (low === null && high === null) return unbounded;
  if (low === null) return `≤ ${fmt(high, 4)} (open below)`;
  if (high === null) return `≥ ${fmt(low, 4)} (open above)`;
  return `${fmt(low, 4)} … ${fmt(high, 4)}`;
}

/** One term of a definition list (<dl class="summary">): <div><dt>term</dt><dd>value</dd></div>. */
export const definition = (term, value) => h("div", {}, h("dt", {}, term), h("dd", {}, value));

/** A table: headers (strings or elements) and rows (arrays of cells). */
export function table(headers, rows, attrs = {}) {
  return h("table", attrs,
    h("thead", {}, h("tr", {}, headers.map((x) => (x instanceof Node ? x : h("th", { scope: "col" }, x))))),
    h("tbody", {}, rows.map((r) => (r instanceof Node ? r : h("tr", {}, r.map((c) => h("td", {}, c)))))));
}

/** A labelled input: <label for=id>text</label><input id=id ...> inside a .field, with an
 *  error slot the input is described by. */
export function field(labelText, input, hint) {
  const id = input.id || (input.id = `f-${input.name || Math.random().toString(36).slice(2)}`);
  const errId = `${id}-error`;
  const hintEl = hint ? h("small", { id: `${id}-hint`, class: "hint" }, hint) : null;
  input.setAttribute("aria-describedby", [hintEl ? hintEl.id : null, errId].filter(Boolean).join(" "));
  return h("div", { class: "field" }, h("label", { for: id }, labelText), input, hintEl,
           h("p", { id: errId, class: "field-error", role: "alert" }));
}

export function setFieldError(input, message) {
  const slot = document.getElementById(`${input.id}-error`);
  if (slot) slot.textContent = message ?? "";
  if (message) input.setAttribute("aria-invalid", "true");
  else input.removeAttribute("aria-invalid");
}

/** A status line (role=status) whose text and kind (info | error | ok) can be set. */
export function statusLine(attrs = {}) {
  const el = h("p", { role: "status", class: "status", ...attrs });
  el.set = (text, kind = "info") => { el.textContent = text ?? ""; el.dataset.kind = kind; };
  return el;
}

export const sleep = (ms, signal) => new Promise((resolve, reject) => {
  const timer = setTimeout(resolve, ms);
  signal?.addEventListener("abort", () => { clearTimeout(timer); reject(signal.reason); }, { once: true });
});
