// The Run tab: the launcher and the run view.
//
// Launcher: a configuration form generated from GET /solver-config (configform.js; LAZY's
// configuration of Algorithm 1 plus the run options), seeds and a time limit.  "Run" queues
// the selected problem with the first configuration and seed; "Batch" queues the selected
// problems x configurations x seeds ("add configuration" clones the last one).  The
// server's 422 names the field (`configs[1].beam_width`) and the message appears next to it.
//
// Run view: a run's status, counters, result message and plan.  A running run is followed
// live through GET /runs/{id}/events (Server-Sent Events: EventSource reconnects by itself
// and sends Last-Event-ID, the server resumes after it): the counters tick with
// node_expanded / stream_evaluated / skeleton_found, each skeleton found is listed with its
// actions, and each refinement failure with the skeleton, the action index where it failed
// and the stream instances that failed in that refinement (stream name and CG key, from the
// skeleton's stream_evaluated events); clicking a failure emits "failure" {run, cg_keys} for
// the Φ panel.  At the stream's `end` the view reloads the run from GET /runs/{id}.

import { get, post } from "./api.js";
import { configFields, configSummary, solverConfig } from "./configform.js";
import { clear, fmt, h, showFieldErrors } from "./dom.js";
import { emit, on, state } from "./state.js";

const ACTIVE = new Set(["queued", "running"]);
const MAX_LISTED = 500; // skeletons / failures listed; the rest are counted
const MAX_LATENCIES = 100000;

// For the benchmark: per event rendered while following a live run, the seconds from the
// event's creation (its `t`: wall-clock seconds since the epoch, time.time() in the planner's
// process) to its DOM update.
window.lazytampMetrics = window.lazytampMetrics || {};
window.lazytampMetrics.eventLatencies = window.lazytampMetrics.eventLatencies || [];
const latencies = window.lazytampMetrics.eventLatencies;

let selection = [];
let view = null; // the run view's elements
let follow = null; // the run being shown: {id, run, source, live, ...}
let launched = null; // the run this page just queued: followed live even if it is already done

export function mount(el) {
  const launcher = h("section", { class: "launcher" });
  const active = h("section", { class: "active-runs" });
  view = runViewElements();
  el.append(h("h2", {}, "Run LAZY"), launcher, active, view.root);
  on("selection", (ids) => {
    selection = Array.isArray(ids) ? ids : [];
  });
  on("run", (id) => showRun(id));
  mountActiveRuns(active);
  solverConfig()
    .then((config) => mountLauncher(launcher, config))
    .catch((err) => launcher.append(h("p", { class: "error" }, `cannot read /solver-config: ${err.message}`)));
  showRun(state.run);
}

// ---------------------------------------------------------------- launcher

function selectedProblems() {
  const ids = selection.length ? selection : state.selection || [];
  return ids.length ? ids : state.problem != null ? [state.problem] : [];
}

function parseSeeds(text) {
  const parts = text.split(",").map((s) => s.trim()).filter((s) => s !== "");
  if (!parts.length || !parts.every((s) => /^-?\d+$/.test(s))) return null;
  return parts.map(Number);
}

function mountLauncher(el, config) {
  const configs = [];
  const list = h("div", { class: "configs" });
  const seeds = h("input", { name: "seeds", value: "0", dataset: { field: "seeds" }, title: "comma-separated integers" });
  const limit = h("input", { name: "time_limit", type: "number", min: "0", step: "any", value: "60", dataset: { field: "time_limit" } });
  const message = h("p", { class: "launch-message", dataset: { testid: "launch-message" } });
  const target = h("span", { class: "note", dataset: { testid: "launch-target" } });
  const form = h("form", { class: "launch-form", novalidate: true, dataset: { testid: "launch-form" } });

  const addConfig = (values) => {
    const fields = configFields(config, values, configs.length);
    const legend = h("legend", {});
    const remove = h("button", { type: "button", class: "remove-config", dataset: { testid: "remove-config" } }, "remove");
    const fieldset = h("fieldset", { class: "config" }, legend, fields.element);
    const entry = { fields, fieldset, legend, remove };
    remove.addEventListener("click", () => {
      configs.splice(configs.indexOf(entry), 1);
      fieldset.remove();
      relabel();
    });
    configs.push(entry);
    list.append(fieldset);
    relabel();
  };
  const relabel = () => {
    configs.forEach((c, i) => {
      c.fields.renumber(i);
      clear(c.legend).append(`configuration ${i + 1} `, configs.length > 1 ? c.remove : "");
      c.fieldset.dataset.config = String(i);
    });
    describeTarget();
  };
  const describeTarget = () => {
    const n = selectedProblems().length;
    const s = parseSeeds(seeds.value);
    const runs = n * configs.length * (s ? s.length : 1);
    target.textContent =
      `Run: ${state.problem != null ? `problem #${state.problem}` : "no problem selected"} · ` +
      `Batch: ${n} problem(s) x ${configs.length} configuration(s) x ${s ? s.length : "?"} seed(s) = ${runs} run(s)`;
  };

  const launch = async (batch) => {
    showFieldErrors(form, {}, message);
    message.className = "launch-message";
    const seedList = parseSeeds(seeds.value);
    if (!seedList) return showFieldErrors(form, { seeds: "comma-separated integers, e.g. 0, 1, 2" }, message);
    const problems = batch ? selectedProblems() : state.problem != null ? [state.problem] : [];
    if (!problems.length) {
      message.textContent = "select a problem first (the problems list; its checkboxes for a batch)";
      return null;
    }
    const body = {
      problems,
      configs: batch ? configs.map((c) => c.fields.read()) : [configs[0].fields.read()],
      seeds: batch ? seedList : [seedList[0]],
      time_limit: limit.value.trim() === "" ? null : Number(limit.value),
    };
    try {
      const res = await post("/runs", body);
      message.textContent = batch
        ? `batch #${res.batch}: ${res.runs.length} run(s) queued`
        : `run #${res.runs[0]} queued`;
      emit("runs-changed", res);
      if (batch) {
        emit("batch", res.batch);
        emit("tab", "runs");
      } else {
        launched = res.runs[0];
        emit("run", res.runs[0]);
      }
    } catch (err) {
      message.classList.add("error");
      showFieldErrors(form, err.fields || {}, message);
      if (!Object.keys(err.fields || {}).length) message.textContent = err.message;
    }
    return null;
  };

  addConfig({});
  seeds.addEventListener("input", describeTarget);
  on("problem", describeTarget);
  on("selection", () => queueMicrotask(describeTarget));
  form.append(
    list,
    h("div", { class: "row" },
      h("button", { type: "button", dataset: { testid: "add-config" }, onclick: () => addConfig(configs[configs.length - 1].fields.read()) }, "add configuration")),
    h("div", { class: "grid" },
      h("label", {}, "seeds"), h("div", { class: "cell" }, seeds),
      h("label", {}, "time limit (s)"), h("div", { class: "cell" }, limit)),
    h("div", { class: "row" },
      h("button", { type: "button", class: "primary", dataset: { testid: "launch-run" }, onclick: () => launch(false) }, "Run"),
      h("button", { type: "button", dataset: { testid: "launch-batch" }, onclick: () => launch(true) }, "Batch"),
      target),
    message,
  );
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    launch(false);
  });
  el.append(form);
}

// ---------------------------------------------------------------- queued and running runs

function mountActiveRuns(el) {
  const list = h("ul", { class: "active-list", dataset: { testid: "active-runs" } });
  el.append(h("h3", {}, "Queued and running"), list);
  let timer = null;
  const refresh = async () => {
    clearTimeout(timer);
    let rows = [];
    try {
      const [running, queued] = await Promise.all([
        get("/runs?status=running&limit=20"),
        get("/runs?status=queued&limit=20"),
      ]);
      rows = [...running.runs, ...queued.runs];
    } catch {
      rows = [];
    }
    clear(list);
    if (!rows.length) list.append(h("li", { class: "note" }, "none"));
    for (const r of rows) {
      list.append(h("li", { dataset: { runId: r.id } },
        h("a", { href: "#", onclick: (e) => { e.preventDefault(); emit("run", r.id); } }, `run #${r.id}`),
        " ", h("span", { class: `badge ${r.status}` }, r.status), ` problem #${r.problem_id} · seed ${r.seed} `,
        cancelButton(r.id, "cancel-active")));
    }
    if (rows.length) timer = setTimeout(refresh, 2000);
  };
  on("runs-changed", refresh);
  refresh();
}

export function cancelButton(id, testid = "cancel-run") {
  const button = h("button", { type: "button", class: "danger", dataset: { testid } }, "cancel");
  button.addEventListener("click", async (e) => {
    e.stopPropagation();
    button.disabled = true;
    try {
      await post(`/runs/${id}/cancel`);
    } catch (err) {
      button.title = err.message;
    }
    emit("runs-changed", { cancelled: id });
  });
  return button;
}

// ---------------------------------------------------------------- run view

function counter(testid, label) {
  const value = h("b", { dataset: { testid } }, "—");
  return { value, element: h("div", { class: "counter" }, value, h("span", {}, label)) };
}

function runViewElements() {
  const c = {
    time: counter("counter-planner-time", "planner time (s)"),
    expansions: counter("counter-expansions", "expansions"),
    skeletons: counter("counter-skeletons", "skeletons"),
    evaluations: counter("counter-stream-evaluations", "stream evaluations"),
  };
  const v = {
    counters: c,
    title: h("span", {}, "No run selected"),
    status: h("span", { class: "badge", dataset: { testid: "run-status" } }),
    cancel: h("span", {}),
    info: h("p", { class: "note run-info" }, "Launch a run above, or pick one in Runs & batches."),
    message: h("p", { class: "run-message", dataset: { testid: "run-message" } }),
    plan: h("ol", { class: "plan", dataset: { testid: "plan" } }),
    skeletons: h("ol", { class: "skeleton-list", dataset: { testid: "skeleton-list" } }),
    failures: h("ul", { class: "failure-list", dataset: { testid: "failure-list" } }),
    more: h("p", { class: "note" }),
  };
  v.body = h("div", { class: "run-body", hidden: true },
    h("div", { class: "counters" }, Object.values(c).map((x) => x.element)),
    v.message,
    h("h3", {}, "Plan"), v.plan,
    h("h3", {}, "Skeletons found"), v.skeletons,
    h("h3", {}, "Refinement failures ", h("span", { class: "note" }, "(click one: its CG keys in Φ)")), v.failures, v.more);
  v.root = h("section", { class: "run-view", dataset: { testid: "run-view" } },
    h("h2", {}, v.title, " ", v.status, " ", v.cancel), v.info, v.body);
  return v;
}

function setCounters(values) {
  for (const [k, x] of Object.entries(values)) view.counters[k].value.textContent = fmt(x);
}

async function showRun(id) {
  if (follow && follow.source) follow.source.close();
  follow = null;
  for (const list of [view.plan, view.skeletons, view.failures]) clear(list);
  view.more.textContent = "";
  if (id === null || id === undefined) {
    view.title.textContent = "No run selected";
    view.info.textContent = "Launch a run above, or pick one in Runs & batches.";
    view.status.textContent = view.message.textContent = "";
    clear(view.cancel);
    view.body.hidden = true;
    return;
  }
  view.body.hidden = false;
  let run;
  try {
    run = await get(`/runs/${id}`);
  } catch (err) {
    view.title.textContent = `Run #${id}`;
    view.message.textContent = err.message;
    return;
  }
  if (state.run !== id && state.run !== null) return; // another run was selected meanwhile
  const live = ACTIVE.has(run.status) || id === launched;
  follow = { id, run, live, skeletons: new Map(), failed: new Map(), lastSeq: -1, listed: 0,
    counts: { expansions: 0, skeletons: 0, evaluations: 0 } };
  renderRun(run);
  if (live) setCounters({ time: 0, expansions: 0, skeletons: 0, evaluations: 0 });
  openEvents(follow);
}

function renderRun(run) {
  view.title.textContent = `Run #${run.id}`;
  view.status.textContent = run.status;
  view.status.className = `badge ${run.status}`;
  clear(view.cancel);
  if (ACTIVE.has(run.status)) view.cancel.append(cancelButton(run.id));
  solverConfig().then(({ defaults, named }) => {
    view.info.textContent = `problem #${run.problem_id} · seed ${run.seed} · time limit ${fmt(run.time_limit)} s` +
      ` · ${configSummary(run.config, defaults, named)}${run.batch_id != null ? ` · batch #${run.batch_id}` : ""}`;
  }).catch(() => {});
  view.message.textContent = run.message || (ACTIVE.has(run.status) ? `${run.status}…` : "");
  if (!ACTIVE.has(run.status)) {
    const s = run.stats || {};
    setCounters({ time: run.planner_seconds, expansions: s.expansions, skeletons: s.skeletons, evaluations: s.stream_evaluations });
  }
  renderPlan(run.plan);
}

// the actions of a domain's solution document: {plan: [...]} or {actions: [...]} or a list
function planActions(plan) {
  if (!plan) return [];
  if (Array.isArray(plan)) return plan;
  return plan.plan || plan.actions || [];
}

function short(value) {
  const round = (x) => (typeof x === "number" && !Number.isInteger(x) ? Number(x.toFixed(3)) : x);
  const text = JSON.stringify(value, (k, x) => round(x));
  return text && text.length > 90 ? `${text.slice(0, 87)}…` : text;
}

function renderPlan(plan) {
  clear(view.plan);
  for (const a of planActions(plan)) {
    const name = a.action || a.name || "?";
    const args = Array.isArray(a.args) ? a.args.join(" ") : "";
    const values = a.values || a.bindings || {};
    const bound = Object.entries(values).map(([k, v]) =>
      h("span", { class: "binding", title: JSON.stringify(v) }, h("code", {}, k), " = ", short(v)));
    view.plan.append(h("li", {}, h("code", { class: "action" }, `(${name}${args ? ` ${args}` : ""})`), " ", bound));
  }
}

// ---------------------------------------------------------------- live events

const HANDLERS = {
  node_expanded(f) {
    f.counts.expansions += 1;
  },
  stream_evaluated(f, e) {
    f.counts.evaluations += 1;
    if (e.outputs === null || e.outputs === undefined) {
      const keys = f.failed.get(e.skeleton_id) || new Map();
      const entry = keys.get(e.cg_key) || { stream: e.stream, key: e.cg_key, count: 0, error: e.error };
      entry.count += 1;
      keys.delete(e.cg_key); // the latest failure last
      keys.set(e.cg_key, entry);
      f.failed.set(e.skeleton_id, keys);
    }
  },
  skeleton_found(f, e) {
    f.counts.skeletons += 1;
    if (f.skeletons.size >= MAX_LISTED) return;
    const badge = h("span", { class: "badge running" }, "refining");
    const li = h("li", { value: e.skeleton_id + 1, dataset: { skeletonId: e.skeleton_id } },
      badge, " ", h("code", {}, (e.actions || []).join(" ")));
    f.skeletons.set(e.skeleton_id, badge);
    view.skeletons.append(li);
  },
  refinement_failed(f, e) {
    mark(f, e.skeleton_id, "failed");
    if (f.listed >= MAX_LISTED) {
      view.more.textContent = `… and ${++f.listed - MAX_LISTED} more failure(s)`;
      return;
    }
    f.listed += 1;
    const failing = [...(f.failed.get(e.skeleton_id) || new Map()).values()];
    const last = failing[failing.length - 1];
    const cgKeys = failing.map((x) => x.key);
    const li = h("li", { dataset: { skeletonId: e.skeleton_id, actionIndex: e.action_index }, title: "show these CG keys in Φ" },
      `skeleton #${e.skeleton_id + 1} · action ${e.action_index} `, h("code", {}, e.action || ""),
      last ? [" · failing stream ", h("code", {}, last.stream), " ", h("code", { class: "cg-key" }, last.key)] : " · no stream failed",
      failing.length > 1 ? h("span", { class: "note" }, ` (+${failing.length - 1} other key(s))`) : "");
    li.addEventListener("click", () => {
      for (const x of view.failures.querySelectorAll("li.selected")) x.classList.remove("selected");
      li.classList.add("selected");
      emit("failure", { run: f.id, cg_keys: cgKeys, skeleton_id: e.skeleton_id, action_index: e.action_index });
    });
    view.failures.append(li);
  },
  solved(f, e) {
    mark(f, e.skeleton_id, "solved");
  },
};

function mark(f, skeletonId, status) {
  const badge = f.skeletons.get(skeletonId);
  if (!badge) return;
  badge.textContent = status === "failed" ? "refinement failed" : status;
  badge.className = `badge ${status}`;
}

function onEvent(f, message) {
  if (follow !== f) return;
  const seq = message.lastEventId === "" ? null : Number(message.lastEventId);
  if (seq !== null && seq <= f.lastSeq) return; // already shown (a replay overlapping)
  if (seq !== null) f.lastSeq = seq;
  const event = JSON.parse(message.data);
  const handler = HANDLERS[message.type];
  if (handler) handler(f, event);
  if (!f.live) return;
  if (f.run.status === "queued") {
    f.run.status = "running";
    view.status.textContent = "running";
    view.status.className = "badge running";
  }
  const started = f.run.started ?? (f.firstT ??= event.t);
  const c = f.counts;
  setCounters({ time: Math.max(0, event.t - started), expansions: c.expansions, skeletons: c.skeletons, evaluations: c.evaluations });
  if (typeof event.t === "number") {
    if (latencies.length >= MAX_LATENCIES) latencies.splice(0, latencies.length - MAX_LATENCIES + 1);
    latencies.push(Date.now() / 1000 - event.t);
  }
}

async function finish(f) {
  if (follow !== f || f.done) return;
  f.done = true;
  try {
    const run = await get(`/runs/${f.id}`);
    if (follow !== f) return;
    f.run = run;
    renderRun(run);
  } catch (err) {
    view.message.textContent = err.message;
  }
  if (f.live) emit("runs-changed", { finished: f.id });
}

function openEvents(f) {
  const source = new EventSource(`/runs/${f.id}/events`);
  f.source = source;
  for (const kind of [...Object.keys(HANDLERS), "refinement_started", "feasibility_updated"]) {
    source.addEventListener(kind, (m) => onEvent(f, m));
  }
  // At `end` the server finishes the response; closing the source only then (its "error",
  // the connection ending) keeps the browser from reconnecting without aborting the request.
  source.addEventListener("end", () => {
    f.ended = true;
    f.closeTimer = setTimeout(() => source.close(), 5000);
    finish(f);
  });
  source.addEventListener("error", () => {
    // CONNECTING: the browser reconnects by itself with Last-Event-ID; CLOSED: it gave up
    if (f.ended) {
      clearTimeout(f.closeTimer);
      source.close();
    } else if (source.readyState === EventSource.CLOSED) finish(f);
  });
}
