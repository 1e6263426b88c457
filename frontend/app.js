// Minimal pages over the REST API: upload, list, plot K/K0, queue a fit and overlay it.
const api = (path, options) => fetch(`/api/v1${path}`, options).then(async (r) => {
  const body = r.headers.get("content-type")?.includes("json") ? await r.json() : await r.text();
  if (!r.ok) {
    const detail = typeof body === "object" ? body.detail : body;
    throw new Error(typeof detail === "string" ? detail : JSON.stringify(detail, null, 1));
  }
  return body;
});
const fmt = (v, digits = 3) => (v === null || v === undefined ? "" : Number(v).toPrecision(digits));
let current = null;

async function loadList() {
  const page = await api("/experiments?limit=200");
  const tbody = document.querySelector("#experiments tbody");
  tbody.replaceChildren(...page.items.map((e) => {
    const tr = document.createElement("tr");
    tr.tabIndex = 0;
    for (const v of [e.name, e.test_date ?? "", e.n_points, fmt(e.k0_md), fmt(e.final_k_over_k0), fmt(e.pvi_end)]) {
      const td = document.createElement("td"); td.textContent = v; tr.append(td);
    }
    tr.addEventListener("click", () => openExperiment(e));
    tr.addEventListener("keydown", (ev) => { if (ev.key === "Enter") openExperiment(e); });
    return tr;
  }));
}

async function openExperiment(e) {
  const series = await api(`/experiments/${e.id}/permeability`);
  current = { experiment: e, series, fit: null };
  document.querySelector("#detail").hidden = false;
  document.querySelector("#detail-h").textContent = e.name;
  const fits = await api(`/experiments/${e.id}/fits`);
  current.fit = fits.filter((f) => f.x_variable === "time").at(-1) ?? null;
  draw();
}

function draw() {
  const xName = document.querySelector("#x-axis").value;
  const d = current.series.data;
  const traces = [{ x: d[xName], y: d.k_over_k0, mode: "markers", type: "scattergl",
                    name: "measured K/K0", marker: { size: 4 } }];
  const tbody = document.querySelector("#fit-params tbody");
  tbody.replaceChildren();
  if (current.fit && xName === "time_h") {
    const r = current.fit.report;
    traces.push({ x: r.curve.x.map((s) => s / 3600), y: r.curve.y, mode: "lines",
                  name: `${current.fit.model} fit` });
    for (const p of r.parameters) {
      const tr = document.createElement("tr");
      // A profile interval may be open on a side the data do not bound (that end null).
      const open = p.ci95_low === null && p.ci95_high === null;
      const ci = p.fixed ? "fixed"
        : (open && p.interval_method !== "profile") ? "not identifiable"
        : open ? "not bounded by the data"
        : `${p.ci95_low === null ? "(bound)" : fmt(p.ci95_low)} – ${p.ci95_high === null ? "(bound)" : fmt(p.ci95_high)}`;
      for (const v of [p.name, fmt(p.value, 4), ci, p.unit ?? ""]) {
        const td = document.createElement("td"); td.textContent = v; tr.append(td);
      }
      tbody.append(tr);
    }
  }
  Plotly.react("plot", traces, {
    xaxis: { title: { text: xName === "pvi" ? "pore volumes injected" : "time (h)" } },
    yaxis: { title: { text: "K/K0" } }, margin: { t: 20 },
  });
}

async function runFit() {
  const status = document.querySelector("#fit-status");
  status.className = "";
  try {
    const accepted = await api(`/experiments/${current.experiment.id}/fits`, {
      method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ model: "slim_tube", x: "time", T: "fixed" }) });
    let job = accepted.job;
    while (!["succeeded", "failed", "cancelled"].includes(job.status)) {
      status.textContent = `fit ${job.status} ${Math.round(job.progress * 100)} %`;
      await new Promise((r) => setTimeout(r, 400));
      job = await api(`/jobs/${job.id}`);
    }
    if (job.status !== "succeeded") throw new Error(job.error ?? job.status);
    current.fit = await api(job.result_url.replace("/api/v1", ""));
    status.textContent = "fit done";
    draw();
  } catch (err) { status.className = "error"; status.textContent = err.message; }
}

async function start() {
  try {
    const me = await api("/auth/me");
    document.querySelector("#who").textContent = `${me.email} (${me.role})`;
    document.querySelector("#logout").hidden = false;
    document.querySelector("#login").hidden = true;
    document.querySelector("#app").hidden = false;
    await loadList();
  } catch (err) {
    document.querySelector("#login").hidden = false;
    document.querySelector("#app").hidden = true;
  }
}

document.querySelector("#login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const form = ev.target, status = document.querySelector("#login-status");
  try {
    await api("/auth/login", { method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ email: form.email.value, password: form.password.value }) });
    status.textContent = "";
    await start();
  } catch (err) { status.className = "error"; status.textContent = err.message; }
});
document.querySelector("#logout").addEventListener("click", async () => {
  await api("/auth/logout", { method: "POST" });
  location.reload();
});
document.querySelector("#upload-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const form = ev.target, status = document.querySelector("#upload-status");
  const meta = { name: form.name.value };
  if (form.rate_cm3_h.value) meta.rate_m3_s = Number(form.rate_cm3_h.value) * 1e-6 / 3600;
  if (form.viscosity_cp.value) meta.viscosity_pa_s = Number(form.viscosity_cp.value) * 1e-3;
  const data = new FormData();
  data.append("file", form.file.files[0]);
  data.append("metadata", JSON.stringify(meta));
  status.className = "";
  try {
    const e = await api("/experiments", { method: "POST", body: data });
    status.textContent = `stored: ${e.n_points} points, K0 = ${fmt(e.k0_md)} mD`;
    await loadList();
    openExperiment(e);
  } catch (err) { status.className = "error"; status.textContent = err.message; }
});
document.querySelector("#x-axis").addEventListener("change", draw);
document.querySelector("#fit-button").addEventListener("click", runFit);
start();
