// The API client: every call goes through here, so every error is an ApiError with the
// API's own detail (field, line, column, expected) and a readable message.
const PREFIX = "/api/v1";

export class ApiError extends Error {
  constructor(status, detail, path) {
    super(describe(detail, status));
    this.name = "ApiError";
    this.status = status;
    this.detail = detail;
    this.path = path;
  }

  /** Problems as a list of {message, field, line, column, expected} (one or several). */
  get problems() {
    const d = this.detail;
    if (d && typeof d === "object" && !Array.isArray(d)) {
      return Array.isArray(d.errors) && d.errors.length ? d.errors : [d];
    }
    if (Array.isArray(d)) {  // FastAPI request validation: [{loc, msg, type}]
      return d.map((e) => ({ message: `${(e.loc ?? []).join(".")}: ${e.msg}`,
                             field: (e.loc ?? []).at(-1) }));
    }
    return [{ message: describe(d, this.status) }];
  }
}

/** One line of text for any error detail the API sends. */
export function describe(detail, status) {
  if (detail === null || detail === undefined || detail === "") return `request failed (HTTP ${status})`;
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) return detail.map((e) => `${(e.loc ?? []).join(".")}: ${e.msg}`).join("; ");
  const where = [];
  if (detail.line != null) where.push(`line ${detail.line}`);
  if (detail.column != null) where.push(`column '${detail.column}'`);
  let text = detail.message ?? JSON.stringify(detail);
  if (where.length) text += ` (${where.join(", ")})`;
  if (detail.expected) text += `; expected ${detail.expected}`;
  return text;
}

let unauthorizedHandler = null;
/** Called (once per failing request) when the API answers 401: the session has ended. */
export function onUnauthorized(handler) { unauthorizedHandler = handler; }

/**
 * api(path, {method, json, form, signal, raw}) -> parsed JSON (or text, or null for 204).
 * Throws ApiError for any non-2xx answer and for a service that cannot be reached.
 */
export async function api(path, { method = "GET", json, form, signal, quiet401 = false } = {}) {
  const init = { method, signal, credentials: "same-origin", headers: { accept: "application/json" } };
  if (json !== undefined) {
    init.headers["content-type"] = "application/json";
    init.body = JSON.stringify(json);
  } else if (form !== undefined) {
    init.body = form;
  }
  let response;
  try {
    response = await fetch(PREFIX + path, init);
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(0, `cannot reach the service (${err.message})`, path);
  }
  const type = response.headers.get("content-type") ?? "";
  let body = null;
  if (response.status !== 204) {
    body = type.includes("json") ? await response.json().catch(() => null) : await response.text();
  }
  if (!response.ok) {
    const detail = body && typeof body === "object" && "detail" in body ? body.detail : body;
    if (response.status === 401 && !quiet401 && unauthorizedHandler) unauthorizedHandler();
    throw new ApiError(response.status, detail, path);
  }
  return body;
}

/** URL of an API resource, for download links. */
export const apiUrl = (path, params) => {
  const query = params ? `?${new URLSearchParams(params)}` : "";
  return `${PREFIX}${path}${query}`;
};
