// The Φ panel: the feasibility database (paper, Section "Incorporating Feedback") of the
// selected run, or aggregated over every run on the run's scene (the switch), as a table:
// CG key, stream, attempts, successes, φ.  Click a header to sort (again: reverse); the text
// filter keeps the rows whose key or stream contains it.  The CG keys of a selected
// refinement failure (topic "failure": {run, cg_keys}) are highlighted and scrolled into view.

import { get } from "./api.js";
import { clear, fmt, h } from "./dom.js";
import { on, state } from "./state.js";

const COLUMNS = [
  { name: "key", label: "CG key", numeric: false },
  { name: "stream", label: "stream", numeric: false },
  { name: "attempts", label: "attempts", numeric: true },
  { name: "successes", label: "successes", numeric: true },
  { name: "phi", label: "φ", numeric: true },
];

let els = null;
let rows = []; // the rows of the shown Φ, as the server gave them
let shown = null; // {run, scope} shown
let scene = null; // the shown run's scene key
let sort = { column: "key", descending: false };
let highlight = new Set();
let scrollPending = false; // scroll the first highlighted row into view at the next render
let wanted = null; // the run to show: the selected one, or the run of a selected failure
let generation = 0;

export function mount(el) {
  els = {
    title: h("h2", {}, "Φ: the feasibility database"),
    summary: h("span", { class: "note" }, "Select a run to see its Φ."),
    scope: h(
      "select",
      { dataset: { testid: "phi-scope" }, onchange: () => load(true) },
      h("option", { value: "run" }, "this run"),
      h("option", { value: "scene" }, "the run's scene (all runs)"),
    ),
    filter: h("input", { type: "search", placeholder: "filter keys and streams", dataset: { testid: "phi-filter" }, oninput: render }),
    head: h("tr"),
    body: h("tbody"),
  };
  els.table = h("table", { class: "phi", dataset: { testid: "phi-table" } }, h("thead", {}, els.head), els.body);
  for (const col of COLUMNS) {
    els.head.append(h("th", { class: col.numeric ? "sortable num" : "sortable", dataset: { sort: col.name }, onclick: () => sortBy(col.name) }, col.label));
  }
  el.append(
    els.title,
    h(
      "div",
      { class: "row" },
      h("label", {}, "Φ of ", els.scope),
      els.filter,
      h("button", { type: "button", dataset: { testid: "phi-reload" }, onclick: () => load(true) }, "reload"),
      els.summary,
    ),
    els.table,
  );
  wanted = state.run;
  on("run", (run) => {
    wanted = run;
    if (visible()) load();
  });
  on("tab", (tab) => tab === "phi" && load());
  on("failure", (failure) => {
    highlight = new Set((failure && failure.cg_keys) || []);
    scrollPending = highlight.size > 0;
    if (failure && failure.run !== null && failure.run !== undefined) wanted = failure.run;
    if (visible()) load();
    else render();
  });
  if (visible()) load();
}

function visible() {
  return state.tab === "phi";
}

// Fetch the Φ of the selected run (or its scene) unless it is already shown (`force`: again).
async function load(force = false) {
  const run = wanted;
  const scope = els.scope.value;
  if (run === null || run === undefined) return;
  if (!force && shown && shown.run === run && shown.scope === scope) {
    render();
    return;
  }
  const gen = ++generation;
  els.summary.textContent = "loading…";
  try {
    const own = await get(`/runs/${run}/feasibility`);
    let data = own;
    if (scope === "scene") data = await get(`/scenes/${encodeURIComponent(own.scene)}/feasibility`);
    if (gen !== generation) return;
    scene = own.scene;
    rows = data.rows;
    shown = { run, scope };
    els.title.textContent = scope === "scene" ? `Φ of the scene of run ${run}` : `Φ of run ${run}`;
    els.title.title = scope === "scene" ? `scene ${scene}` : "";
    Object.assign(els.table.dataset, { run: String(run), scope });
    render();
  } catch (err) {
    if (gen === generation) els.summary.textContent = `cannot load Φ: ${err.message}`;
  }
}

function sortBy(column) {
  sort = { column, descending: sort.column === column ? !sort.descending : COLUMNS.find((c) => c.name === column).numeric };
  render();
}

function compare(a, b) {
  const col = COLUMNS.find((c) => c.name === sort.column);
  const x = a[col.name];
  const y = b[col.name];
  let d;
  if (col.numeric) {
    const [u, v] = [x ?? -Infinity, y ?? -Infinity];
    d = u < v ? -1 : u > v ? 1 : 0;
  }
  else d = String(x ?? "").localeCompare(String(y ?? ""));
  if (d === 0) d = a.key.localeCompare(b.key);
  return sort.descending ? -d : d;
}

function render() {
  const text = els.filter.value.trim().toLowerCase();
  const kept = rows.filter((r) => !text || r.key.toLowerCase().includes(text) || String(r.stream ?? "").toLowerCase().includes(text));
  kept.sort(compare);
  for (const th of els.head.children) {
    const active = th.dataset.sort === sort.column;
    th.setAttribute("aria-sort", active ? (sort.descending ? "descending" : "ascending") : "none");
    th.dataset.arrow = active ? (sort.descending ? "▼" : "▲") : "";
  }
  const frag = document.createDocumentFragment();
  let first = null;
  for (const r of kept) {
    const hit = highlight.has(r.key);
    const tr = h(
      "tr",
      { dataset: { key: r.key }, class: hit ? "highlight" : null },
      h("td", { class: "mono" }, r.key),
      h("td", { class: "mono" }, r.stream ?? "—"),
      h("td", { class: "num" }, String(r.attempts)),
      h("td", { class: "num" }, String(r.successes)),
      h("td", { class: "num" }, fmt(r.phi, 3), h("span", { class: "phi-bar" }, h("span", { style: { width: `${Math.round(100 * (r.phi ?? 0))}%` } }))),
    );
    if (hit && !first) first = tr;
    frag.append(tr);
  }
  clear(els.body).append(frag);
  const missing = [...highlight].filter((k) => !rows.some((r) => r.key === k));
  els.summary.textContent = `${kept.length} of ${rows.length} keys` + (missing.length ? ` · not in this Φ: ${missing.join(", ")}` : "");
  if (first && scrollPending && visible()) {
    scrollPending = false;
    first.scrollIntoView({ block: "center" });
  }
}
