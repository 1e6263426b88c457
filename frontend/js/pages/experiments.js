// Page 1: the experiments list; sort by a column, filter by name and date, open one.
import { api, apiUrl } from "../api.js";
import { field, fmt, h } from "../dom.js";

const PAGE_SIZE = 50;
// key: column header, sort key of the API (null: not sortable), cell text.
const COLUMNS = [
  { label: "Name", sort: "name", cell: (e) => h("a", { href: `#/experiments/${e.id}` }, e.name) },
  { label: "Test date", sort: "test_date", cell: (e) => e.test_date ?? "" },
  { label: "Temperature (°C)", sort: "temperature_c", cell: (e) => fmt(e.temperature_c, 3), num: true },
  { label: "Rate (cm³/h)", sort: null, cell: (e) => fmt(e.mean_rate_m3_s == null ? null : e.mean_rate_m3_s * 3.6e9, 4), num: true },
  { label: "K0 (mD)", sort: "k0", cell: (e) => fmt(e.k0_md, 4), num: true },
  { label: "Final K/K0", sort: "final_k_over_k0", cell: (e) => fmt(e.final_k_over_k0, 3), num: true },
  { label: "Points", sort: "n_points", cell: (e) => String(e.n_points), num: true },
  { label: "Uploaded", sort: "created_at", cell: (e) => e.created_at.slice(0, 16).replace("T", " ") },
];

export async function render(view, ctx) {
  const q = ctx.query;
  const sort = q.get("sort") ?? "created_at";
  const order = q.get("order") ?? (sort === "created_at" ? "desc" : "asc");
  const offset = Math.max(0, Number(q.get("offset") ?? 0) || 0);
  const filters = { name: q.get("name") ?? "", date_from: q.get("date_from") ?? "", date_to: q.get("date_to") ?? "" };

  const params = new URLSearchParams({ limit: PAGE_SIZE, offset, sort, order });
  for (const [k, v] of Object.entries(filters)) if (v) params.set(k, v);
  const page = await api(`/experiments?${params}`, { signal: ctx.signal });

  const go = (changes) => {
    const next = new URLSearchParams({ sort, order, ...filters, offset, ...changes });
    for (const [k, v] of [...next]) if (v === "" || (k === "offset" && v === "0")) next.delete(k);
    ctx.navigate("/experiments", next);
  };

  const nameInput = h("input", { id: "filter-name", name: "name", type: "search", value: filters.name, placeholder: "part of the name" });
  const fromInput = h("input", { id: "filter-from", name: "date_from", type: "date", value: filters.date_from });
  const toInput = h("input", { id: "filter-to", name: "date_to", type: "date", value: filters.date_to });
  const filterForm = h("form", { class: "filters", role: "search", "aria-label": "Filter experiments", onSubmit: (ev) => {
    ev.preventDefault();
    go({ name: nameInput.value.trim(), date_from: fromInput.value, date_to: toInput.value, offset: 0 });
  } }, field("Name contains", nameInput), field("Test date from", fromInput), field("Test date to", toInput),
  h("button", { type: "submit" }, "Filter"),
  h("button", { type: "button", class: "secondary", onClick: () => ctx.navigate("/experiments") }, "Clear"));

  const headers = COLUMNS.map((c) => {
    if (!c.sort) return h("th", { scope: "col", class: c.num ? "num" : null }, c.label);
    const active = c.sort === sort;
    const nextOrder = active && order === "asc" ? "desc" : "asc";
    return h("th", { scope: "col", class: c.num ? "num" : null, "aria-sort": active ? (order === "asc" ? "ascending" : "descending") : "none" },
      h("button", { type: "button", class: "sort", dataset: { sort: c.sort },
        "aria-label": `Sort by ${c.label}, ${nextOrder === "asc" ? "ascending" : "descending"}`,
        onClick: () => go({ sort: c.sort, order: nextOrder, offset: 0 }) },
      c.label, h("span", { "aria-hidden": "true", class: "arrow" }, active ? (order === "asc" ? " ▲" : " ▼") : "")));
  });
  const rows = page.items.map((e) => h("tr", { dataset: { id: e.id } },
    COLUMNS.map((c) => h("td", { class: c.num ? "num" : null }, c.cell(e)))));

  const first = page.total ? offset + 1 : 0;
  const last = Math.min(offset + page.items.length, page.total);
  const csvParams = new URLSearchParams(params); csvParams.set("format", "csv");
  view.append(
    h("div", { class: "title-row" }, h("h2", {}, "Experiments"),
      ctx.canWrite ? h("a", { class: "button", href: "#/upload" }, "Upload a log") : null),
    filterForm,
    h("p", { class: "count", id: "list-count" }, page.total ? `${first}–${last} of ${page.total}` : "No experiments match.",
      " ", h("a", { href: apiUrl("/experiments", Object.fromEntries(csvParams)), download: "experiments.csv" }, "Download this page as CSV")),
    h("div", { class: "table-wrap" },
      h("table", { id: "experiments", class: "list" },
        h("caption", { class: "sr-only" }, "Experiments; column buttons sort"),
        h("thead", {}, h("tr", {}, headers)), h("tbody", {}, rows))),
    h("nav", { class: "pager", "aria-label": "Pages of experiments" },
      h("button", { type: "button", disabled: offset === 0, onClick: () => go({ offset: Math.max(0, offset - PAGE_SIZE) }) }, "Previous"),
      h("button", { type: "button", disabled: offset + PAGE_SIZE >= page.total, onClick: () => go({ offset: offset + PAGE_SIZE }) }, "Next")),
  );
}
