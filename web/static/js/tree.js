// The search-tree panel: LAZY's one search tree over action skeletons (paper, Algorithm 1)
// of the selected run, as stored from its events.
//
// Never the whole tree: the roots first, then the children of a node when it is opened, a
// page at a time (a "more…" row loads the next page of a wide level).  Nodes are coloured by
// status (expanded, skeleton, refinement failed, refined into the solution); a row's title
// gives depth and priority.  Clicking a node shows its action sequence from the root and, for
// a skeleton, its computation graph (stream instances, their inputs, outputs and CG keys) and
// how its refinement ended (refined, or the action and the stream instance where it failed).
// The run's skeletons are listed above the tree: clicking one opens the tree down to its node.

import { get, qs } from "./api.js";
import { clear, fmt, h } from "./dom.js";
import { emit, on, state } from "./state.js";

const PAGE = 100;
const STATUS_TEXT = {
  expanded: "expanded",
  skeleton: "skeleton",
  failed: "refinement failed",
  refined: "refined (solution)",
};

let els = null; // the panel's elements
let shown = null; // the run whose tree is shown
let generation = 0; // bumped per run shown: answers for an earlier one are dropped
let selected = null; // the selected node's row
let items = new Map(); // node id -> {node, li, toggle, row, level} of the nodes on the page

// One level of the tree: the children of `parent` (null: the roots) shown in `list`.
class Level {
  constructor(runId, parent, list) {
    this.runId = runId;
    this.parent = parent;
    this.list = list;
    this.loaded = 0;
    this.total = null;
    this.more = null; // the "more…" row
    this.pending = null; // the page being loaded
  }

  get complete() {
    return this.total !== null && this.loaded >= this.total;
  }

  // Load the next page (once at a time); resolves when it is on the page.
  next() {
    if (!this.pending) this.pending = this.fetch().finally(() => (this.pending = null));
    return this.pending;
  }

  async fetch() {
    const gen = generation;
    const page = await get(`/runs/${this.runId}/tree/children${qs({ parent: this.parent, offset: this.loaded, limit: PAGE })}`);
    if (gen !== generation) throw new Error("another run is shown");
    if (this.more) this.more.remove();
    this.total = page.total;
    const frag = document.createDocumentFragment();
    for (const node of page.nodes) frag.append(nodeItem(this.runId, node, this));
    this.loaded += page.nodes.length;
    if (!this.complete && page.nodes.length) frag.append((this.more = this.moreRow()));
    this.list.append(frag);
    return page;
  }

  moreRow() {
    const button = h("button", { type: "button", dataset: { testid: "tree-more" } }, `more… (${this.total - this.loaded} of ${this.total} not shown)`);
    button.addEventListener("click", () => {
      button.disabled = true;
      this.next().catch((err) => {
        button.disabled = false;
        button.textContent = `more… (failed: ${err.message})`;
      });
    });
    return h("li", { class: "tree-more" }, button);
  }
}

export function mount(el) {
  const reload = h("button", { type: "button", dataset: { testid: "tree-reload" }, onclick: () => show(state.run, true) }, "reload");
  els = {
    title: h("h2", {}, "Search tree"),
    summary: h("span", { class: "note" }, "Select a run to see its search tree."),
    skeletons: h("div", { class: "tree-skeletons", dataset: { testid: "tree-skeletons" } }),
    root: h("ul", { class: "tree", role: "tree", dataset: { testid: "tree-root" } }),
    detail: h("div", { class: "node-detail", dataset: { testid: "node-detail" } }, h("p", { class: "note" }, "Click a node to see its actions.")),
  };
  el.append(
    els.title,
    h("div", { class: "row" }, els.summary, reload, legend()),
    els.skeletons,
    h("div", { class: "tree-layout" }, h("div", { class: "tree-pane" }, els.root), els.detail),
  );
  on("run", () => visible() && show(state.run));
  on("tab", (tab) => tab === "tree" && shown !== state.run && show(state.run));
  if (state.run !== null && visible()) show(state.run);
}

function visible() {
  return state.tab === "tree";
}

function legend() {
  return h(
    "span",
    { class: "tree-legend" },
    Object.entries(STATUS_TEXT).map(([s, text]) => h("span", { class: "tree-status", dataset: { status: s } }, h("i", { class: "dot" }), text)),
  );
}

// Show the tree of `runId` from its roots (again, with `force`).
async function show(runId, force = false) {
  if (runId === null || runId === undefined) return;
  if (runId === shown && !force) return;
  shown = runId;
  const gen = ++generation;
  selected = null;
  items = new Map();
  clear(els.root);
  clear(els.skeletons);
  clear(els.detail).append(h("p", { class: "note" }, "Click a node to see its actions."));
  els.title.textContent = `Search tree of run ${runId}`;
  els.summary.textContent = "loading…";
  els.summary.removeAttribute("data-testid");
  const roots = new Level(runId, null, els.root);
  els.root.level = roots;
  try {
    const [page, all, skeletons] = await Promise.all([
      roots.next(),
      get(`/runs/${runId}/tree${qs({ limit: 1 })}`),
      get(`/runs/${runId}/tree/skeletons${qs({ limit: PAGE })}`),
    ]);
    if (gen !== generation) return;
    if (!page.total) els.root.append(h("li", { class: "note" }, "No stored nodes (the run recorded no events, or has not started)."));
    els.summary.textContent = `${all.total} nodes stored · ${page.total} root${page.total === 1 ? "" : "s"} · ${skeletons.total} skeleton${skeletons.total === 1 ? "" : "s"}`;
    els.summary.dataset.testid = "tree-ready";
    els.summary.dataset.run = String(runId);
    renderSkeletons(runId, skeletons);
  } catch (err) {
    if (gen === generation) els.summary.textContent = `cannot load the tree: ${err.message}`;
  }
}

function renderSkeletons(runId, list) {
  if (!list.total) return;
  const chips = h(
    "span",
    {},
    h("span", { class: "note" }, "skeletons: "),
    list.nodes.map((n) =>
      h(
        "button",
        { type: "button", class: "skeleton-chip", title: `node ${n.node_id} · depth ${n.depth} · ${STATUS_TEXT[n.status]}`, dataset: { skeletonId: n.skeleton_id, status: n.status }, onclick: () => reveal(runId, n.node_id) },
        h("i", { class: "dot" }),
        `#${n.skeleton_id + 1}`,
      ),
    ),
    list.total > list.nodes.length ? h("span", { class: "note" }, ` (first ${list.nodes.length} of ${list.total})`) : null,
  );
  els.skeletons.append(chips);
}

function nodeItem(runId, node, level) {
  const status = node.status;
  const hasKids = node.stored_children > 0;
  const li = h("li", { role: "treeitem", dataset: { nodeId: node.node_id, status } });
  const toggle = h("button", {
    type: "button",
    class: "toggle",
    "aria-label": "expand",
    dataset: { testid: "tree-toggle" },
    disabled: !hasKids,
    onclick: (ev) => {
      ev.stopPropagation();
      toggleNode(node.node_id).catch(() => {});
    },
  }, hasKids ? "▸" : "·");
  const title = [
    `node ${node.node_id}`,
    `depth ${node.depth}`,
    `priority ${fmt(node.priority, 3)}`,
    STATUS_TEXT[status] || status,
    node.children !== null && node.children !== undefined ? `${node.children} children generated, ${node.stored_children} stored` : `${node.stored_children} children stored`,
  ].join(" · ");
  const row = h(
    "div",
    { class: "node-row", title, onclick: () => select(runId, node.node_id) },
    toggle,
    h("i", { class: "dot" }),
    h("span", { class: "mono node-action" }, node.action ?? (node.depth === 0 ? "(root)" : "—")),
    node.skeleton_id !== null && node.skeleton_id !== undefined ? h("span", { class: "badge" }, `skeleton #${node.skeleton_id + 1}`) : null,
    hasKids ? h("span", { class: "node-count", title: "children stored" }, String(node.stored_children)) : null,
  );
  if (hasKids) li.setAttribute("aria-expanded", "false");
  li.append(row);
  items.set(node.node_id, { node, li, toggle, row, level, children: null });
  return li;
}

// Open (or, unless `open` is true, toggle) a node on the page; resolves once its first page
// of children is shown.
async function toggleNode(nodeId, open = false) {
  const item = items.get(nodeId);
  if (!item || !(item.node.stored_children > 0)) return;
  const isOpen = item.li.getAttribute("aria-expanded") === "true";
  if (isOpen && open) return item.children.pending;
  item.li.setAttribute("aria-expanded", String(!isOpen));
  item.toggle.textContent = isOpen ? "▸" : "▾";
  if (isOpen) {
    item.children.list.hidden = true;
    return;
  }
  if (item.children) {
    item.children.list.hidden = false;
    return item.children.pending;
  }
  const list = h("ul", { role: "group", class: "tree-children" }, h("li", { class: "note" }, "loading…"));
  item.li.append(list);
  item.children = new Level(item.level.runId, nodeId, list);
  const loading = list.firstChild;
  try {
    await item.children.next();
  } catch (err) {
    list.append(h("li", { class: "error" }, `cannot load children: ${err.message}`));
    throw err;
  } finally {
    loading.remove();
  }
}

// Open the tree down to `nodeId` (along its path from the root, loading pages as needed),
// then select it.
async function reveal(runId, nodeId) {
  const gen = generation;
  const d = await get(`/runs/${runId}/tree/nodes/${nodeId}`);
  let level = els.root.level;
  for (const step of d.path) {
    while (level && !items.has(step.node_id) && !level.complete) {
      const page = await level.next();
      if (gen !== generation || !page.nodes.length) return;
    }
    const item = items.get(step.node_id);
    if (!item) return; // not under its parent (a node whose parent was not stored)
    if (step.node_id === nodeId) break;
    await toggleNode(step.node_id, true);
    level = item.children;
  }
  const target = items.get(nodeId);
  if (!target || gen !== generation) return;
  target.row.scrollIntoView({ block: "center" });
  await select(runId, nodeId, d);
}

async function select(runId, nodeId, detail = null) {
  const item = items.get(nodeId);
  if (selected) selected.classList.remove("selected");
  selected = item ? item.row : null;
  if (selected) selected.classList.add("selected");
  const gen = generation;
  const mine = selected;
  clear(els.detail).append(h("p", { class: "note" }, "loading…"));
  try {
    const d = detail || (await get(`/runs/${runId}/tree/nodes/${nodeId}`));
    if (gen !== generation || selected !== mine) return;
    renderDetail(runId, d);
  } catch (err) {
    clear(els.detail).append(h("p", { class: "error" }, `cannot load node ${nodeId}: ${err.message}`));
  }
}

function renderDetail(runId, d) {
  const n = d.node;
  clear(els.detail).append(
    h("h3", {}, `node ${n.node_id}`),
    h(
      "p",
      {},
      h("span", { class: "tree-status", dataset: { status: n.status } }, h("i", { class: "dot" }), STATUS_TEXT[n.status] || n.status),
      ` · depth ${n.depth} · priority ${fmt(n.priority, 3)}`,
      n.children !== null && n.children !== undefined ? ` · ${n.children} children generated` : "",
    ),
    h("h3", {}, `action sequence (${d.actions.length})`),
    d.actions.length
      ? h("ol", { class: "mono node-path", dataset: { testid: "node-path" } }, d.actions.map((a) => h("li", {}, a)))
      : h("p", { class: "note", dataset: { testid: "node-path" } }, "the root: no action yet"),
  );
  if (d.skeleton) els.detail.append(...skeletonDetail(runId, d.skeleton).filter(Boolean));
  else if (n.skeleton_id !== null && n.skeleton_id !== undefined) els.detail.append(h("p", { class: "note" }, "This skeleton's events were not stored."));
}

function outcomeLine(runId, sk) {
  const failing = sk.failing;
  const p = h("p", { class: "node-outcome", dataset: { testid: "node-outcome", outcome: sk.outcome } });
  const evals = `${sk.evaluations} stream evaluation${sk.evaluations === 1 ? "" : "s"}`;
  if (sk.outcome === "refined") p.append(h("span", { class: "badge solved" }, "refined"), ` into the solution after ${evals}`);
  else if (sk.outcome === "pending") p.append(h("span", { class: "badge running" }, "not refined yet"), ` (${evals} so far)`);
  else {
    p.append(h("span", { class: "badge failed" }, "refinement failed"), ` at action ${sk.action_index} `, h("code", {}, sk.action || ""), ` after ${evals}`);
    if (failing) {
      const toPhi = () => {
        emit("failure", { run: runId, cg_keys: [failing.cg_key] });
        emit("tab", "phi");
      };
      p.append(
        h("br"),
        "failing stream ",
        h("code", {}, failing.stream),
        ", CG key ",
        h("code", {}, failing.cg_key),
        ` (failed ${failing.count}×${failing.error ? `: ${failing.error}` : ""}) `,
        h("button", { type: "button", dataset: { testid: "show-in-phi" }, onclick: toPhi }, "show in Φ"),
      );
    }
  }
  return p;
}

function skeletonDetail(runId, sk) {
  const failingKey = sk.failing ? sk.failing.cg_key : null;
  const failed = new Set(sk.failures.map((f) => f.cg_key));
  const rows = sk.cg.map((inst, i) =>
    h(
      "tr",
      { dataset: { key: inst.key }, class: inst.key === failingKey ? "failing" : failed.has(inst.key) ? "failed-once" : null },
      h("td", {}, String(i)),
      h("td", { class: "mono" }, inst.stream),
      h("td", { class: "mono" }, inst.inputs.join(", ")),
      h("td", { class: "mono" }, inst.outputs.join(", ") || "—"),
      h("td", { class: "mono" }, inst.key),
    ),
  );
  const head = h("tr", {}, ["#", "stream", "inputs", "outputs", "CG key"].map((t) => h("th", {}, t)));
  return [
    h("h3", {}, `skeleton #${sk.skeleton_id + 1}: refinement`),
    outcomeLine(runId, sk),
    h("h3", {}, `computation graph (${sk.cg.length} stream instances)`),
    h("table", { class: "cg", dataset: { testid: "node-cg" } }, h("thead", {}, head), h("tbody", {}, rows)),
    sk.cg.length ? null : h("p", { class: "note" }, "no stream instances"),
  ];
}
