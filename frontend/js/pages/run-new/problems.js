// New-run page, problems: errors shown at their fields (or above the buttons when no field fits).
import { ApiError } from "../../api.js";
import { h, setFieldError } from "../../dom.js";
import { parameterProblems } from "../../runs.js";

export function clearErrors(page) {
  for (const input of page.inputs.values()) setFieldError(input, "");
  page.ui.generalProblem.replaceChildren();
}

/** problems: [{name, message}]; name null (or unknown) for the whole request. */
export function showProblems(page, problems) {
  const { inputs, ui } = page;
  const byField = new Map();
  for (const p of problems) {
    if (p.name && inputs.has(p.name)) byField.set(p.name, [...(byField.get(p.name) ?? []), p.message]);
    else ui.generalProblem.append(h("p", { class: "error" }, p.message));
  }
  for (const [name, messages] of byField) showFieldProblems(page, name, messages);
}

function showFieldProblems(page, name, messages) {
  const input = page.inputs.get(name);
  setFieldError(input, [...new Set(messages)].join("\n"));
  const wrap = input.closest(".field");
  if (wrap?.hidden) page.ui.generalProblem.append(h("p", { class: "error" }, `${name}: ${messages.join("; ")}`));
  // An error in the collapsed section opens it, so the message is seen.
  const details = input.closest("details");
  if (details) details.open = true;
}

/** A 422 from the API shown at the fields it names; false for any other error. */
export function showRefusal(page, err) {
  if (!(err instanceof ApiError && err.status === 422)) return false;
  showProblems(page, parameterProblems(err, page.names));
  page.ui.status.set("The API refuses these parameters; see the marked fields.", "error");
  return true;
}
