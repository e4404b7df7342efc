"use strict";
// The service's page: plain JavaScript on the JSON API, no build step.
const $ = (id) => document.getElementById(id);
const state = { parameters: [], scenarios: {}, source: null, current: null };

async function api(path, options) {
  const response = await fetch(path, options);
  let body = null;
  try { body = await response.json(); } catch (e) { body = null; }
  return { ok: response.ok, status: response.status, body, headers: response.headers };
}

function fmt(v) { return typeof v === "number" ? String(Number(v.toPrecision(6))) : String(v); }

function errorText(body) {
  if (!body) return "request failed";
  if (typeof body.detail === "string") return body.detail;
  if (Array.isArray(body.detail)) return body.detail.map((d) => `${d.loc.slice(1).join(".")}: ${d.msg}`).join("; ");
  return JSON.stringify(body);
}

function buildForm() {
  const box = $("fields");
  box.textContent = "";
  let group = null;
  for (const p of state.parameters) {
    if (p.group !== group) {
      group = p.group;
      const head = document.createElement("fieldset");
      head.textContent = group;
      box.appendChild(head);
    }
    const label = document.createElement("label");
    label.title = `${p.description}; allowed ${p.range}` + (p.service_maximum != null ? `, service limit ${p.service_maximum}` : "");
    const name = document.createElement("span");
    name.innerHTML = `${p.name} <span class="unit">${p.unit && p.unit !== "1" ? "(" + p.unit + ")" : ""}</span>`;
    label.appendChild(name);
    let input;
    if (p.kind === "choice") {
      input = document.createElement("select");
      const keep = document.createElement("option");
      keep.value = ""; keep.textContent = "(keep)";
      input.appendChild(keep);
      for (const c of p.choices) {
        const o = document.createElement("option");
        o.value = c; o.textContent = c;
        input.appendChild(o);
      }
    } else {
      input = document.createElement("input");
      input.type = "number";
      input.step = p.kind === "integer" ? "1" : "any";
      if (p.minimum != null && p.min_inclusive) input.min = p.minimum;
      const top = p.service_maximum != null ? Math.min(p.service_maximum, p.maximum ?? Infinity) : p.maximum;
      if (top != null && isFinite(top)) input.max = top;
    }
    input.name = p.name;
    input.id = "param-" + p.name;
    input.dataset.kind = p.kind;
    label.appendChild(input);
    box.appendChild(label);
  }
  showPlaceholders();
}

function showPlaceholders() {
  const sc = state.scenarios[$("scenario").value];
  $("scenario-description").textContent = sc ? sc.description : "";
  for (const p of state.parameters) {
    const input = $("param-" + p.name);
    const value = sc ? sc.parameters[p.name] : p.default;
    if (input.tagName === "SELECT") input.options[0].textContent = `(keep: ${value})`;
    else input.placeholder = fmt(value);
  }
}

function formRequest() {
  const request = { parameters: {} };
  if ($("scenario").value) request.scenario = $("scenario").value;
  if ($("preset").value) request.preset = $("preset").value;
  for (const p of state.parameters) {
    const input = $("param-" + p.name);
    if (input.value === "") continue;
    request.parameters[p.name] = p.kind === "choice" ? input.value : Number(input.value);
  }
  return request;
}

async function submitRun(event) {
  event.preventDefault();
  $("submit-message").textContent = "submitting…";
  const r = await api("/runs", {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(formRequest()),
  });
  if (!r.ok) {
    const retry = r.headers.get("Retry-After");
    $("submit-message").textContent = `refused (${r.status}): ${errorText(r.body)}` + (retry ? ` — retry in ${retry} s` : "");
    $("submit-message").className = "error";
    return;
  }
  $("submit-message").className = "";
  $("submit-message").textContent = r.status === 200 ? "an identical run had already succeeded" : "submitted";
  showRun(r.body);
  refreshRuns();
}

function showRun(run) {
  state.current = run.id;
  $("current").hidden = false;
  $("run-id").textContent = run.id;
  updateRun(run);
  if (state.source) state.source.close();
  if (run.status === "queued" || run.status === "running") {
    const source = new EventSource(run.links.events);
    state.source = source;
    const onEvent = async (e) => {
      const data = JSON.parse(e.data);
      if (data.id !== state.current) return;
      updateRun(data);
      if (e.type === "end") {
        source.close();
        const full = await api(`/runs/${data.id}`);
        if (full.ok) updateRun(full.body);
        refreshRuns();
      }
    };
    source.addEventListener("progress", onEvent);
    source.addEventListener("end", onEvent);
  }
}

function updateRun(run) {
  $("run-status").textContent = run.status;
  $("run-error").textContent = run.error || "";
  $("run-progress").value = run.progress;
  $("run-percent").textContent = `${Math.round(100 * run.progress)} %`;
  $("cancel-button").hidden = !(run.status === "queued" || run.status === "running");
  const figs = $("figures");
  const downloads = $("downloads");
  if (run.links && run.status === "succeeded") {
    figs.textContent = "";
    for (const name of ["stress-strain", "compactivity", "localization"]) {
      const fig = document.createElement("figure");
      const img = document.createElement("img");
      img.src = run.links.figures[name + ".png"];
      img.alt = name + " figure";
      img.className = "figure-" + name;
      const cap = document.createElement("figcaption");
      cap.innerHTML = `${name} (<a href="${run.links.figures[name + ".svg"]}">svg</a>)`;
      fig.appendChild(img);
      fig.appendChild(cap);
      figs.appendChild(fig);
    }
    downloads.innerHTML = "Downloads: " + Object.entries(run.links.data)
      .map(([n, u]) => `<a href="${u}" download>${n}</a>`).join(" · ");
  } else if (run.links) {
    figs.textContent = "";
    downloads.textContent = "";
  }
}

async function cancelRun() {
  if (!state.current) return;
  const r = await api(`/runs/${state.current}`, { method: "DELETE" });
  if (r.ok) updateRun(r.body);
  refreshRuns();
}

async function refreshRuns() {
  const r = await api("/runs?limit=50");
  if (!r.ok) return;
  const body = $("runs-body");
  body.textContent = "";
  for (const run of r.body.items) {
    const tr = document.createElement("tr");
    tr.className = "clickable";
    const created = new Date(run.timings.created_at * 1000).toLocaleString();
    const cells = [created, run.id.slice(0, 8), run.scenario || "(custom)", run.status,
      `${Math.round(100 * run.progress)} %`, run.timings.run_time_s != null ? run.timings.run_time_s.toFixed(2) + " s" : ""];
    for (const c of cells) {
      const td = document.createElement("td");
      td.textContent = c;
      tr.appendChild(td);
    }
    tr.addEventListener("click", () => showRun(run));
    body.appendChild(tr);
  }
}

async function init() {
  const [params, scenarios, health] = await Promise.all([api("/parameters"), api("/scenarios"), api("/health")]);
  state.parameters = params.body.parameters;
  for (const s of scenarios.body) {
    state.scenarios[s.name] = s;
    const o = document.createElement("option");
    o.value = s.name; o.textContent = `${s.name}`;
    $("scenario").appendChild(o);
  }
  const keep = document.createElement("option");
  keep.value = ""; keep.textContent = `(default: ${params.body.default_preset})`;
  $("preset").appendChild(keep);
  for (const p of params.body.presets) {
    const o = document.createElement("option");
    o.value = p.name; o.textContent = p.name; o.title = p.description;
    $("preset").appendChild(o);
  }
  if (health.ok) $("health").textContent = `${health.body.workers} workers (${health.body.backend}), ${health.body.queued} queued`;
  buildForm();
  $("scenario").addEventListener("change", showPlaceholders);
  $("run-form").addEventListener("submit", submitRun);
  $("cancel-button").addEventListener("click", cancelRun);
  $("refresh").addEventListener("click", refreshRuns);
  refreshRuns();
  document.body.dataset.ready = "true";
}

init();
