// The Runs & batches tab: the runs (newest first, paged; a click opens one in the Run tab),
// the batches, and a batch's view: solved / failed counts per solver configuration, the
// fraction of its problems solved within t seconds of planner time, one curve per
// configuration (the comparison of the paper's experiments), and its runs as CSV
// (GET /batches/{id}/runs.csv).

import { get } from "./api.js";
import { configSummary, solverConfig } from "./configform.js";
import { clear, fmt, h } from "./dom.js";
import { emit, on, state } from "./state.js";
import { cancelButton } from "./run.js";

const PAGE = 20;
const ACTIVE = new Set(["queued", "running"]);
const COLORS = ["#2f6fdf", "#d0462f", "#1f8a4c", "#b7791f", "#7a4fc2", "#14879a", "#c2417a", "#5d6677"];
const SVG = "http://www.w3.org/2000/svg";

let defaults = null;
let named = null;

export function mount(el) {
  const runs = h("section", { class: "runs-list" });
  const batches = h("section", { class: "batches-list" });
  const batch = h("section", { class: "batch-view", dataset: { testid: "batch-view" } });
  el.append(batch, runs, batches);
  solverConfig().then((c) => { defaults = c.defaults; named = c.named; }).catch(() => {}).finally(() => {
    const reloadRuns = mountRuns(runs);
    const reloadBatches = mountBatches(batches);
    const showBatch = mountBatchView(batch);
    on("runs-changed", () => { reloadRuns(); reloadBatches(); });
    on("batch", (id) => showBatch(id));
    showBatch(state.batch);
  });
}

const summary = (config) => configSummary(config, defaults, named);

// ---------------------------------------------------------------- runs

function mountRuns(el) {
  let offset = 0;
  let timer = null;
  const status = h("select", { dataset: { testid: "runs-filter-status" }, "aria-label": "status" },
    ["", "queued", "running", "solved", "failed", "cancelled", "interrupted"].map((s) => h("option", { value: s }, s || "any status")));
  const prev = h("button", { type: "button", dataset: { testid: "runs-page-prev" } }, "‹ newer");
  const next = h("button", { type: "button", dataset: { testid: "runs-page-next" } }, "older ›");
  const range = h("span", { class: "note", dataset: { testid: "runs-range" } });
  const body = h("tbody");
  const table = h("table", { class: "runs-table", dataset: { testid: "runs-table" } },
    h("thead", {}, h("tr", {}, ["run", "status", "problem", "configuration", "seed", "planner time (s)", "batch", ""].map((t) => h("th", {}, t)))),
    body);
  el.append(h("h2", {}, "Runs"), h("div", { class: "row" }, status, prev, next, range), table);

  const load = async () => {
    clearTimeout(timer);
    let page;
    try {
      page = await get(`/runs?order=desc&limit=${PAGE}&offset=${offset}${status.value ? `&status=${status.value}` : ""}`);
    } catch (err) {
      range.textContent = err.message;
      return;
    }
    clear(body);
    for (const r of page.runs) body.append(runRow(r));
    if (!page.runs.length) body.append(h("tr", {}, h("td", { colspan: 8, class: "note" }, "no runs")));
    range.textContent = page.total ? `${offset + 1}–${offset + page.runs.length} of ${page.total}` : "";
    prev.disabled = offset === 0;
    next.disabled = offset + PAGE >= page.total;
    if (page.runs.some((r) => ACTIVE.has(r.status))) timer = setTimeout(load, 2000);
  };
  prev.addEventListener("click", () => { offset = Math.max(0, offset - PAGE); load(); });
  next.addEventListener("click", () => { offset += PAGE; load(); });
  status.addEventListener("change", () => { offset = 0; load(); });
  on("run", () => {
    for (const tr of body.querySelectorAll("tr[data-run-id]")) tr.classList.toggle("selected", Number(tr.dataset.runId) === state.run);
  });
  load();
  return load;
}

function runRow(r) {
  const batch = r.batch_id == null ? "—" : h("a", {
    href: "#",
    dataset: { testid: "run-batch" },
    onclick: (e) => { e.preventDefault(); e.stopPropagation(); emit("batch", r.batch_id); },
  }, `#${r.batch_id}`);
  const tr = h("tr", { dataset: { runId: r.id }, class: r.id === state.run ? "selected" : null },
    h("td", {}, `#${r.id}`),
    h("td", {}, h("span", { class: `badge ${r.status}` }, r.status)),
    h("td", {}, `#${r.problem_id}`),
    h("td", { class: "mono config-summary" }, summary(r.config)),
    h("td", {}, String(r.seed)),
    h("td", {}, fmt(r.planner_seconds)),
    h("td", {}, batch),
    h("td", {}, ACTIVE.has(r.status) ? cancelButton(r.id, "cancel-run-row") : ""));
  tr.addEventListener("click", () => {
    emit("run", r.id);
    emit("tab", "run");
  });
  return tr;
}

// ---------------------------------------------------------------- batches

function mountBatches(el) {
  const body = h("tbody");
  el.append(h("h2", {}, "Batches"), h("table", { class: "batches-table", dataset: { testid: "batches-table" } },
    h("thead", {}, h("tr", {}, ["batch", "created", "runs", "configurations", "solved", "failed", "queued / running"].map((t) => h("th", {}, t)))),
    body));
  const load = async () => {
    let page;
    try {
      page = await get(`/batches?limit=${PAGE}`);
    } catch {
      return;
    }
    clear(body);
    for (const b of page.batches) {
      const c = b.counts;
      body.append(h("tr", { dataset: { batchId: b.id }, class: b.id === state.batch ? "selected" : null, onclick: () => emit("batch", b.id) },
        h("td", {}, `#${b.id}`), h("td", {}, new Date(b.created * 1000).toLocaleString()), h("td", {}, String(b.size)),
        h("td", {}, String(b.configs)), h("td", {}, String(c.solved)), h("td", {}, String(c.failed)),
        h("td", {}, `${c.queued} / ${c.running}`)));
    }
    if (!page.batches.length) body.append(h("tr", {}, h("td", { colspan: 7, class: "note" }, "no batches")));
  };
  on("batch", () => {
    for (const tr of body.querySelectorAll("tr[data-batch-id]")) tr.classList.toggle("selected", Number(tr.dataset.batchId) === state.batch);
  });
  load();
  return load;
}

// ---------------------------------------------------------------- one batch

function mountBatchView(el) {
  let timer = null;
  let shown = null;
  let done = null; // runs done when last shown
  const show = async (id) => {
    clearTimeout(timer);
    if (id !== shown) done = null;
    shown = id;
    if (id === null || id === undefined) {
      clear(el).append(h("p", { class: "note" }, "Pick a batch below, or launch one from the Run tab."));
      return;
    }
    let batch, groups;
    try {
      [batch, groups] = await Promise.all([get(`/batches/${id}`), get(`/batches/${id}/configs`)]);
    } catch (err) {
      clear(el).append(h("p", { class: "error" }, err.message));
      return;
    }
    if (shown !== id) return;
    if (done !== null && batch.done !== done) emit("runs-changed", { batch: id }); // lists too
    done = batch.done;
    renderBatch(el, batch, groups.configs);
    if (!batch.finished) timer = setTimeout(() => shown === id && show(id), 1000);
  };
  return show;
}

function renderBatch(el, batch, configs) {
  const rows = configs.map((c, i) => h("tr", { dataset: { config: i } },
    h("td", {}, h("span", { class: "swatch", style: { background: COLORS[i % COLORS.length] } }), ` ${i + 1}`),
    h("td", { class: "mono" }, summary(c.config)),
    h("td", {}, String(c.total)),
    h("td", { dataset: { testid: "config-solved" } }, String(c.counts.solved)),
    h("td", { dataset: { testid: "config-failed" } }, String(c.counts.failed)),
    h("td", {}, String(c.counts.queued + c.counts.running)),
    h("td", {}, fmt(median(c.solved_seconds)))));
  clear(el).append(
    h("h2", {}, `Batch #${batch.id} `, h("span", { class: `badge ${batch.finished ? "solved" : "running"}` }, batch.finished ? "finished" : "running"), " ",
      h("a", { href: `/batches/${batch.id}/runs.csv`, download: `batch-${batch.id}-runs.csv`, dataset: { testid: "csv-download" } }, "download CSV")),
    h("p", { class: "note" }, `${batch.done} of ${batch.total} runs done · time limit ${fmt(batch.time_limit)} s per run`),
    h("table", { class: "batch-configs", dataset: { testid: "batch-configs" } },
      h("thead", {}, h("tr", {}, ["", "configuration", "runs", "solved", "failed", "queued / running", "median solved time (s)"].map((t) => h("th", {}, t)))),
      h("tbody", {}, rows)),
    solveRatePlot(configs, batch.time_limit));
}

function median(xs) {
  if (!xs || !xs.length) return null;
  const m = Math.floor(xs.length / 2);
  return xs.length % 2 ? xs[m] : (xs[m - 1] + xs[m]) / 2;
}

// ---------------------------------------------------------------- the solve-rate plot

function svg(tag, attrs = {}, ...children) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== null && v !== undefined) el.setAttribute(k, String(v));
  for (const c of children.flat()) if (c !== null && c !== undefined) el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return el;
}

// about n round ticks from 0 to max (steps 1, 2 or 5 x 10^k)
export function ticks(max, n = 5) {
  if (!(max > 0)) return [0];
  const raw = max / n;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const out = [];
  for (let t = 0; t <= max + step * 1e-9; t += step) out.push(Number(t.toPrecision(12)));
  return out;
}

// The x range: up to the time limit, or (when every solve came well before it) a little past
// the slowest solve, rounded up to a tick.
function xRange(configs, timeLimit) {
  const slowest = Math.max(0, ...configs.flatMap((c) => c.solved_seconds));
  if (!(slowest > 0)) return timeLimit > 0 ? timeLimit : 1;
  const t = ticks(slowest * 1.1);
  const top = t[t.length - 1] >= slowest * 1.1 ? t[t.length - 1] : t[t.length - 1] + (t[1] - t[0]);
  return timeLimit > 0 ? Math.min(timeLimit, top) : top;
}

// x: planner time t (s); y: the fraction of the configuration's runs solved within t.
export function solveRatePlot(configs, timeLimit) {
  const W = 560, M = { l: 56, r: 16, t: 14, b: 44 }, PH = 240, LH = 18;
  const H = M.t + PH + M.b + LH * configs.length + 6;
  const PW = W - M.l - M.r;
  const xmax = xRange(configs, timeLimit);
  const X = (t) => M.l + (Math.min(t, xmax) / xmax) * PW;
  const Y = (f) => M.t + (1 - f) * PH;
  const plot = svg("svg", { viewBox: `0 0 ${W} ${H}`, width: W, height: H, class: "solve-rate-plot", "data-testid": "solve-rate-plot", role: "img" },
    svg("title", {}, "fraction of problems solved within t seconds, per configuration"));
  const axes = svg("g", { class: "axes" });
  for (const t of ticks(xmax)) {
    axes.append(svg("line", { x1: X(t), x2: X(t), y1: M.t, y2: M.t + PH, class: "grid" }),
      svg("text", { x: X(t), y: M.t + PH + 16, "text-anchor": "middle", class: "tick" }, String(t)));
  }
  for (const f of [0, 0.25, 0.5, 0.75, 1]) {
    axes.append(svg("line", { x1: M.l, x2: M.l + PW, y1: Y(f), y2: Y(f), class: "grid" }),
      svg("text", { x: M.l - 6, y: Y(f) + 4, "text-anchor": "end", class: "tick" }, `${Math.round(f * 100)}%`));
  }
  axes.append(
    svg("line", { x1: M.l, x2: M.l + PW, y1: Y(0), y2: Y(0), class: "axis" }),
    svg("line", { x1: M.l, x2: M.l, y1: M.t, y2: M.t + PH, class: "axis" }),
    svg("text", { x: M.l + PW / 2, y: M.t + PH + 34, "text-anchor": "middle", class: "label" }, "planner time t (s)"),
    svg("text", { x: 14, y: M.t + PH / 2, "text-anchor": "middle", class: "label", transform: `rotate(-90 14 ${M.t + PH / 2})` }, "fraction solved"));
  plot.append(axes);
  configs.forEach((c, i) => {
    const color = COLORS[i % COLORS.length];
    let d = `M${X(0)},${Y(0)}`;
    c.solved_seconds.forEach((t, k) => {
      d += `H${X(t).toFixed(1)}V${Y((k + 1) / Math.max(1, c.total)).toFixed(1)}`;
    });
    d += `H${X(xmax)}`;
    plot.append(svg("path", { d, class: "curve", "data-config": i, stroke: color, fill: "none", "stroke-width": 2 },
      svg("title", {}, `${i + 1}: ${summary(c.config)}`)));
    const y = M.t + PH + M.b + LH * i + 8;
    plot.append(svg("g", { class: "legend", "data-config": i },
      svg("line", { x1: M.l, x2: M.l + 22, y1: y, y2: y, stroke: color, "stroke-width": 3 }),
      svg("text", { x: M.l + 28, y: y + 4, class: "legend-text" },
        `${i + 1}: ${summary(c.config)} (${c.counts.solved}/${c.total} solved)`)));
  });
  return plot;
}
