// New-run page, values: the form read into parameters, compared, and turned into the request.

/** The text an input shows for a parameter value. */
export function shown(value, type) {
  if (value === null || value === undefined) return "";
  if (type === "list[float]") return value.map((v) => String(Number(v.toPrecision(12)))).join(", ");
  return String(value);
}

/** Equal values; lists of numbers (snapshot times) to the 12 digits the form shows. */
export function same(a, b) {
  if (Array.isArray(a) && Array.isArray(b)) {
    return a.length === b.length && a.every((v, k) => Math.abs(v - b[k]) <= 1e-11 * Math.max(Math.abs(v), Math.abs(b[k]), 1e-300));
  }
  return JSON.stringify(a) === JSON.stringify(b);
}

/** {values, problems}: every parameter as the form holds it, and the inputs that do not parse. */
export function readForm(page) {
  const values = {}, problems = [];
  for (const [name, input] of page.inputs) {
    const p = page.specs.get(name);
    if (p.type === "bool") values[name] = input.checked;
    else if (p.choices) values[name] = input.value;
    else readText(name, p.type, input.value.trim(), values, problems);
  }
  return { values, problems };
}

/** A text input's value into values[name]; what does not parse into problems. */
function readText(name, type, raw, values, problems) {
  if (type === "list[float]") {
    if (!raw) { values[name] = null; return; }
    const list = raw.split(/[\s,;]+/).filter(Boolean).map(Number);
    if (list.some((v) => !Number.isFinite(v))) problems.push({ name, message: "a list of numbers separated by commas" });
    values[name] = list;
    return;
  }
  const nullable = type.endsWith("| null");
  if (!raw) {
    if (nullable) values[name] = null;
    else problems.push({ name, message: "a value is needed" });
    return;
  }
  const v = Number(raw);
  if (!Number.isFinite(v)) problems.push({ name, message: `"${raw}" is not a number` });
  else if (type.startsWith("int") && !Number.isInteger(v)) problems.push({ name, message: "a whole number is needed" });
  values[name] = v;
}

/** What is sent: a new run's values that differ from Table 3, or a re-run's changes. */
export function request(page, values) {
  const out = {};
  const reference = page.parent ? page.base : page.table3;
  for (const name of page.names) {
    if (!(name in values)) continue;
    if (!same(values[name], reference[name])) out[name] = values[name];
  }
  if (page.parent && !page.parentDefaultSnapshots && values.snapshot_times === null) out.snapshot_times = null;
  return out;
}

/** Full parameters for the estimate: the re-run's merge is the API's (parent + changes). */
export function estimateParameters(page, values) {
  const changes = request(page, values);
  if (!page.parent) return changes;
  const merged = { ...page.parent.parameters, ...changes };
  delete merged.dimension;   // said by the request's own dimension field
  if ("t_end" in changes && !("snapshot_times" in changes)) merged.snapshot_times = null;
  return merged;
}

/** The body of an estimate or a new run: 2-D parameters, or a 3-D run's parameters_3d. */
export function runBody(page, parameters) {
  return page.dimension === 3 ? { dimension: 3, parameters_3d: parameters } : { parameters };
}
