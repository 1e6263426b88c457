// Page 5a: the pore-scale runs, newest first; filter by status or sweep; rows of queued and
// running runs update in place (polled) until they finish or the page is left.
import { api } from "../api.js";
import { field, fmt, h, sleep, statusLine } from "../dom.js";
import { badge, FINAL, ms, STATUSES } from "../runs.js";

const PAGE_SIZE = 50;
const POLL_MS = 2000;

export async function render(view, ctx) {
  const q = ctx.query;
  const status = STATUSES.includes(q.get("status")) ? q.get("status") : "";
  const sweepId = /^\d+$/.test(q.get("sweep_id") ?? "") ? q.get("sweep_id") : "";
  const offset = Math.max(0, Number(q.get("offset") ?? 0) || 0);
  const params = new URLSearchParams({ limit: PAGE_SIZE, offset });
  if (status) params.set("status", status);
  if (sweepId) params.set("sweep_id", sweepId);
  let page = await api(`/simulations?${params}`, { signal: ctx.signal });

  const go = (changes) => {
    const next = new URLSearchParams({ status, sweep_id: sweepId, offset, ...changes });
    for (const [k, v] of [...next]) if (v === "" || (k === "offset" && v === "0")) next.delete(k);
    ctx.navigate("/runs", next);
  };

  const statusSelect = h("select", { id: "filter-status", name: "status" },
    h("option", { value: "" }, "any"), STATUSES.map((s) => h("option", { value: s, selected: s === status }, s)));
  const sweepInput = h("input", { id: "filter-sweep", name: "sweep_id", type: "text", inputmode: "numeric", value: sweepId, placeholder: "sweep id", size: 8 });
  const filters = h("form", { class: "filters", role: "search", "aria-label": "Filter runs", onSubmit: (ev) => {
    ev.preventDefault();
    go({ status: statusSelect.value, sweep_id: sweepInput.value.trim(), offset: 0 });
  } }, field("Status", statusSelect), field("Sweep", sweepInput), h("button", { type: "submit" }, "Filter"),
  h("button", { type: "button", class: "secondary", onClick: () => ctx.navigate("/runs") }, "Clear"));
  statusSelect.addEventListener("change", () => go({ status: statusSelect.value, offset: 0 }));

  const tbody = h("tbody");
  const count = h("p", { class: "count", id: "runs-count" });
  const live = statusLine({ id: "runs-live" });
  const headers = ["Run", "Name", "Status", "Progress", "Geometry", "Drive", "Particles", "Injection time", "dx (µm)", "Created", "Parent", "Sweep"];

  function drawRows() {
    tbody.replaceChildren(...page.items.map((s) => {
      const p = s.parameters;
      const pct = Math.round(s.progress * 100);
      return h("tr", { dataset: { id: s.id, status: s.status } },
        h("td", {}, h("a", { href: `#/runs/${s.id}` }, `#${s.id}`)),
        h("td", { class: "run-name", title: s.notes || null }, s.name || ""),
        h("td", {}, badge(s.status)),
        h("td", { class: "num" }, h("progress", { max: 1, value: s.progress, "aria-label": `Progress of run ${s.id}` }), ` ${pct} %`),
        h("td", {}, geometryCell(s)),
        h("td", {}, p.drive === "rate" ? (p.Re !== null && p.Re !== undefined ? `rate, Re ${fmt(p.Re, 3)}` : `rate, U ${fmt(p.U, 3)} m/s`) : "force"),
        h("td", { class: "num" }, String(s.n_particles)),
        h("td", { class: "num" }, ms(s.t_end_s)),
        h("td", { class: "num" }, s.dimension === 3 ? (s.summary?.geometry ? fmt(s.summary.geometry.dx * 1e6, 4) : "") : fmt(p.dx * 1e6, 4)),
        h("td", {}, s.created_at.slice(0, 16).replace("T", " ")),
        h("td", {}, s.parent_id ? h("a", { href: `#/runs/${s.parent_id}` }, `#${s.parent_id}`) : ""),
        h("td", {}, s.sweep_id ? h("a", { href: `#/sweeps/${s.sweep_id}` }, `#${s.sweep_id}`) : ""));
    }));
    const first = page.total ? offset + 1 : 0;
    const last = Math.min(offset + page.items.length, page.total);
    count.textContent = page.total ? `${first}–${last} of ${page.total}` : "No runs match.";
  }

  view.append(
    h("div", { class: "title-row" }, h("h2", {}, sweepId ? `Runs of sweep #${sweepId}` : "Pore-scale runs"),
      h("div", { class: "links" }, h("a", { href: "#/sweeps", id: "sweeps-link" }, "Sweeps and design charts"),
        ctx.canWrite ? h("a", { class: "button", href: "#/runs/new", id: "new-run-link" }, "New run") : null)),
    filters, count, live,
    h("div", { class: "table-wrap" }, h("table", { id: "runs", class: "list" },
      h("caption", { class: "sr-only" }, "Pore-scale runs, newest first"),
      h("thead", {}, h("tr", {}, headers.map((t) => h("th", { scope: "col" }, t)))), tbody)),
    h("nav", { class: "pager", "aria-label": "Pages of runs" },
      h("button", { type: "button", disabled: offset === 0, onClick: () => go({ offset: Math.max(0, offset - PAGE_SIZE) }) }, "Previous"),
      h("button", { type: "button", disabled: offset + PAGE_SIZE >= page.total, onClick: () => go({ offset: offset + PAGE_SIZE }) }, "Next")));
  drawRows();

  // While any shown run is queued or running, refresh the page of runs.
  (async () => {
    while (page.items.some((s) => !FINAL.has(s.status))) {
      await sleep(POLL_MS, ctx.signal);
      try {
        page = await api(`/simulations?${params}`, { signal: ctx.signal });
        live.set("");
        drawRows();
      } catch (err) {
        if (err.name === "AbortError") return;
        live.set(`Could not refresh the list: ${err.message}`, "error");
      }
    }
  })().catch(() => { /* aborted: the page was left */ });
}

/** The geometry column: the 2-D array or channel, or the 3-D pack. */
function geometryCell(s) {
  const p = s.parameters;
  if (s.dimension === 3) return p.geometry === "random" ? `3-D random pack, ${p.n_beads} beads` : `3-D ${p.geometry}`;
  return p.geometry === "array" ? `array ${p.nx}×${p.ny}` : "channel";
}
