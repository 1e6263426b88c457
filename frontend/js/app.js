// Entry point: who is signed in, the navigation, and a small hash router.
// Each page is a module exporting render(view, ctx); ctx.signal aborts when the page is left,
// so a slow answer can never draw over the page that replaced it.
import { api, onUnauthorized } from "./api.js";
import { h } from "./dom.js";
import * as loginPage from "./pages/login.js";
import * as experimentsPage from "./pages/experiments.js";
import * as uploadPage from "./pages/upload.js";
import * as experimentPage from "./pages/experiment.js";
import * as runNewPage from "./pages/run-new.js";
import * as runsPage from "./pages/runs.js";
import * as runPage from "./pages/run.js";
import * as predictionPage from "./pages/prediction.js";
import * as sweepsPage from "./pages/sweeps.js";
import * as sweepPage from "./pages/sweep.js";
import * as calibrationPage from "./pages/calibration.js";

const ROUTES = [
  { path: /^\/login$/, page: loginPage, public: true },
  { path: /^\/experiments$/, page: experimentsPage, nav: "experiments" },
  { path: /^\/experiments\/(\d+)$/, page: experimentPage, nav: "experiments" },
  { path: /^\/upload$/, page: uploadPage, nav: "upload", role: "staff" },
  { path: /^\/runs\/new$/, page: runNewPage, nav: "new-run", role: "staff" },
  { path: /^\/runs$/, page: runsPage, nav: "runs" },
  { path: /^\/runs\/(\d+)$/, page: runPage, nav: "runs" },
  { path: /^\/sweeps$/, page: sweepsPage, nav: "runs" },
  { path: /^\/sweeps\/(\d+)$/, page: sweepPage, nav: "runs" },
  { path: /^\/prediction$/, page: predictionPage, nav: "prediction" },
  { path: /^\/calibrations\/(\d+)$/, page: calibrationPage, nav: "experiments" },
];
const NAV = [
  { key: "experiments", href: "#/experiments", label: "Experiments" },
  { key: "upload", href: "#/upload", label: "Upload a log", role: "staff" },
  { key: "runs", href: "#/runs", label: "Pore-scale runs" },
  { key: "new-run", href: "#/runs/new", label: "New run", role: "staff" },
  { key: "prediction", href: "#/prediction", label: "Prediction" },
];
const RANK = { viewer: 0, staff: 1, admin: 2 };

const state = { user: null, controller: null, generation: 0 };
export const canWrite = (user) => !!user && RANK[user.role] >= RANK.staff;

function parseHash() {
  const raw = location.hash.replace(/^#/, "") || "/experiments";
  const [path, query = ""] = raw.split("?");
  return { path, query: new URLSearchParams(query) };
}

export function navigate(path, query) {
  const q = query && [...query].length ? `?${query}` : "";
  const target = `#${path}${q}`;
  if (location.hash === target) route(); else location.hash = target;
}

function drawHeader() {
  const nav = document.getElementById("nav");
  const { path } = parseHash();
  const current = ROUTES.find((r) => r.path.test(path));
  nav.replaceChildren(...NAV.filter((n) => state.user && (!n.role || RANK[state.user.role] >= RANK[n.role]))
    .map((n) => h("a", { href: n.href, "aria-current": current?.nav === n.key ? "page" : null }, n.label)));
  const who = document.getElementById("who");
  who.replaceChildren();
  if (state.user) {
    who.append(h("span", { class: "user" }, `${state.user.email} (${state.user.role})`),
      h("button", { type: "button", id: "logout", onClick: logout }, "Sign out"));
  }
}

// The session cookie is HttpOnly; this marker only saves a 401 round trip when signed out.
const MARKER = "slimtube.signedIn";
export const rememberSignIn = (yes) => { if (yes) localStorage.setItem(MARKER, "1"); else localStorage.removeItem(MARKER); };

async function logout() {
  try { await api("/auth/logout", { method: "POST" }); } catch { /* signed out either way */ }
  rememberSignIn(false);
  state.user = null;
  navigate("/login");
}

async function route() {
  state.controller?.abort(new DOMException("page left", "AbortError"));
  const controller = new AbortController();
  state.controller = controller;
  const generation = ++state.generation;
  const { path, query } = parseHash();
  const match = ROUTES.find((r) => r.path.test(path));
  const view = document.getElementById("view");
  // data-route: which address this page is for, so that a test (or a script) waiting for
  // "ready" after a click does not take the previous page's "ready" for the new one's.
  const fresh = h("div", { class: "page", dataset: { state: "loading", route: location.hash }, "aria-busy": "true" },
                  h("p", { class: "loading" }, "Loading…"));
  view.replaceChildren(fresh);
  if (!match) {
    finish(fresh, "error", h("p", { class: "error" }, `No page at ${path}. `, h("a", { href: "#/experiments" }, "Experiments")));
    return;
  }
  if (!match.public && !state.user) {
    navigate("/login", new URLSearchParams({ next: location.hash }));
    return;
  }
  drawHeader();
  if (match.role && RANK[state.user.role] < RANK[match.role]) {
    finish(fresh, "error", h("p", { class: "error" }, `This page needs the ${match.role} role; you are signed in as ${state.user.role}.`));
    return;
  }
  const ctx = {
    user: state.user, query, params: path.match(match.path).slice(1), signal: controller.signal,
    alive: () => generation === state.generation, navigate, canWrite: canWrite(state.user),
    signedIn: async (user) => { state.user = user; rememberSignIn(true); drawHeader(); },
    reload: () => route(),  // draw the current page again from fresh data
  };
  // The page builds into the document (plots need their size) under the loading line;
  // only finish() marks it ready, or replaces it with the error.
  const body = h("div", { class: "page-body" });
  fresh.append(body);
  try {
    await match.page.render(body, ctx);
    if (ctx.alive()) finish(fresh, "ready", body);
  } catch (err) {
    if (err?.name === "AbortError" || !ctx.alive()) return;
    finish(fresh, "error", h("p", { class: "error", role: "alert" }, `Could not load this page: ${err.message}`));
  }
}

function finish(page, stateName, ...children) {
  page.replaceChildren(...children);
  page.dataset.state = stateName;
  page.removeAttribute("aria-busy");
  const heading = page.querySelector("h2");
  document.title = `${heading ? `${heading.textContent} — ` : ""}Slim-tube asphaltene service`;
}

onUnauthorized(() => {
  rememberSignIn(false);
  if (!state.user) return;
  state.user = null;
  drawHeader();
  navigate("/login", new URLSearchParams({ next: location.hash, expired: "1" }));
});

async function start() {
  if (localStorage.getItem(MARKER)) {
    try { state.user = await api("/auth/me", { quiet401: true }); } catch { state.user = null; rememberSignIn(false); }
  }
  drawHeader();
  window.addEventListener("hashchange", route);
  await route();
}
start();
