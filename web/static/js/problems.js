// The problems panel (sidebar): the stored problems, paged and filtered by domain, family and
// split, each with its domain's summary (object counts, the goal in words: GET /problems); a
// generate form (POST /problems/generate, its choices from GET /domains), the upload of a
// problem JSON file (POST /problems) and the delete of the selected problem.
//
// A click on a row selects that problem (emit "problem"); the checkboxes make the selection
// of a batch (emit "selection").  The page knows no domain: columns and choices come from the
// server.

import { del, get, post, qs } from "./api.js";
import { clear, fmt, h, showFieldErrors } from "./dom.js";
import { emit, on, state } from "./state.js";

const PAGE = 20;
let domainsPromise = null;

// The installed domains (GET /domains), fetched once for the page; the server's default first.
export function loadDomains() {
  if (!domainsPromise) {
    domainsPromise = get("/domains")
      .then((r) => [...r.domains].sort((a, b) => (b.name === r.default) - (a.name === r.default)))
      .catch((err) => {
        domainsPromise = null;
        throw err;
      });
  }
  return domainsPromise;
}

export function familiesOf(domains, name) {
  const found = domains.filter((d) => !name || d.name === name).flatMap((d) => d.families);
  return [...new Set(found)];
}

// <select> of `values` (an optional leading "" choice named `any`), keeping `current`
export function choices(attrs, values, current, any) {
  const options = any === undefined ? [] : [h("option", { value: "" }, any)];
  for (const v of values) options.push(h("option", { value: v }, v));
  const el = h("select", attrs, options);
  el.value = values.includes(current) ? current : any === undefined ? values[0] ?? "" : "";
  return el;
}

const view = { offset: 0, total: 0, filters: { domain: "", family: "", split: "" } };
const selection = new Set();
let ui = null;

function summaryColumns(rows) {
  const keys = [];
  for (const r of rows) {
    for (const k of Object.keys(r.summary?.objects || {})) if (!keys.includes(k)) keys.push(k);
  }
  return keys;
}

function toggleSelected(id, checked) {
  if (checked) selection.add(id);
  else selection.delete(id);
  emit("selection", [...selection].sort((a, b) => a - b));
}

// one problem as two table rows: its fields and object counts, then its goal in words
function problemRows(p, columns) {
  const box = h("input", {
    type: "checkbox",
    checked: selection.has(p.id),
    dataset: { selectProblem: p.id },
    onclick: (ev) => ev.stopPropagation(),
    onchange: (ev) => toggleSelected(p.id, ev.target.checked),
  });
  const objects = p.summary?.objects || {};
  const selected = p.id === state.problem ? "selected" : null;
  const select = () => emit("problem", p.id);
  const main = h(
    "tr",
    { dataset: { problemId: p.id }, class: selected, title: p.name, onclick: select },
    h("td", {}, box),
    h("td", {}, p.id),
    h("td", { class: "domain", title: p.domain }, p.domain),
    h("td", {}, fmt(p.family)),
    h("td", {}, fmt(p.split)),
    h("td", {}, fmt(p.seed)),
    columns.map((k) => h("td", { class: "num", dataset: { column: k } }, fmt(objects[k]))),
  );
  const goal = h(
    "tr",
    { class: ["goal-line", selected].filter(Boolean).join(" "), dataset: { goalOf: p.id }, onclick: select },
    h("td"),
    h("td", { colspan: 5 + columns.length, class: "goal", dataset: { column: "goal" } }, p.summary ? p.summary.goal_text : "—"),
  );
  return [main, goal];
}

function renderTable(rows) {
  const columns = summaryColumns(rows);
  const head = ["", "id", "domain", "family", "split", "seed", ...columns];
  clear(ui.table).append(
    h("thead", {}, h("tr", {}, head.map((c) => h("th", {}, c))), h("tr", { class: "goal-line" }, h("th"), h("th", { colspan: head.length - 1 }, "goal"))),
    h("tbody", {}, rows.flatMap((p) => problemRows(p, columns))),
  );
  const last = Math.min(view.offset + rows.length, view.total);
  ui.pageInfo.textContent = view.total
    ? `${view.offset + 1}–${last} of ${view.total}`
    : "no problems stored";
  ui.prev.disabled = view.offset === 0;
  ui.next.disabled = view.offset + PAGE >= view.total;
  ui.del.disabled = state.problem === null;
}

async function refresh() {
  try {
    const page = await get(`/problems${qs({ ...view.filters, limit: PAGE, offset: view.offset })}`);
    view.total = page.total;
    if (view.offset > 0 && view.offset >= page.total) {
      view.offset = Math.max(0, Math.floor((page.total - 1) / PAGE) * PAGE);
      return refresh();
    }
    renderTable(page.problems);
    ui.table.dataset.loaded = String(Date.now());
  } catch (err) {
    ui.message.textContent = `cannot list problems: ${err.message}`;
  }
}

function filterBar(domains) {
  const setFilter = (key) => (ev) => {
    view.filters[key] = ev.target.value;
    view.offset = 0;
    if (key === "domain") {
      const fam = familiesOf(domains, ev.target.value);
      ui.filterFamily.replaceWith((ui.filterFamily = familyFilter(fam)));
      view.filters.family = "";
    }
    refresh();
  };
  const familyFilter = (fam) =>
    choices({ dataset: { testid: "filter-family" }, onchange: setFilter("family") }, fam, "", "any family");
  ui.filterFamily = familyFilter(familiesOf(domains, ""));
  const splits = [...new Set(domains.flatMap((d) => d.splits))];
  return h(
    "div",
    { class: "row filters" },
    choices({ dataset: { testid: "filter-domain" }, onchange: setFilter("domain") }, domains.map((d) => d.name), "", "any domain"),
    ui.filterFamily,
    choices({ dataset: { testid: "filter-split" }, onchange: setFilter("split") }, splits, "", "any split"),
  );
}

async function removeSelected() {
  const id = state.problem;
  if (id === null) return;
  try {
    await del(`/problems/${id}`);
    ui.message.textContent = `deleted problem ${id}`;
    if (selection.delete(id)) emit("selection", [...selection]);
    emit("problem", null);
    emit("problems-changed");
  } catch (err) {
    ui.message.textContent = `cannot delete problem ${id}: ${err.message}`;
  }
}

function generateForm(domains) {
  const message = h("p", { class: "note", dataset: { testid: "generate-message" } });
  const label = (text, input) => [h("label", {}, text), h("span", {}, input)];
  const family = () => form.querySelector("[name=family]");
  const domain = choices({ name: "domain", dataset: { field: "domain" } }, domains.map((d) => d.name), domains[0]?.name);
  domain.addEventListener("change", () => {
    family().replaceWith(choices({ name: "family", dataset: { field: "family" } }, familiesOf(domains, domain.value)));
  });
  const splits = [...new Set(domains.flatMap((d) => d.splits))];
  const form = h(
    "form",
    { class: "grid", dataset: { testid: "generate-form" }, novalidate: true },
    label("domain", domain),
    label("family", choices({ name: "family", dataset: { field: "family" } }, familiesOf(domains, domain.value))),
    label("split", choices({ name: "split", dataset: { field: "split" } }, splits, "test")),
    label("count", h("input", { type: "number", name: "count", value: "2", min: "1", dataset: { field: "count" } })),
    label("seed", h("input", { type: "number", name: "seed", value: "0", dataset: { field: "seed" } })),
    h("span"),
    h("button", { type: "submit", class: "primary", dataset: { testid: "generate-submit" } }, "Generate"),
  );
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const data = Object.fromEntries(new FormData(form));
    const body = { ...data, count: Number(data.count), seed: Number(data.seed) };
    showFieldErrors(form, {}, message);
    try {
      const { ids } = await post("/problems/generate", body);
      message.textContent = `generated ${ids.length} problem${ids.length === 1 ? "" : "s"}: ${ids.join(", ")}`;
      emit("problems-changed");
    } catch (err) {
      showFieldErrors(form, err.fields || {}, message);
      if (!message.textContent && !Object.keys(err.fields || {}).length) message.textContent = err.message;
    }
  });
  return [form, message];
}

async function upload(file, form, message) {
  showFieldErrors(form, {}, message);
  let doc;
  try {
    doc = JSON.parse(await file.text());
  } catch (err) {
    message.textContent = `${file.name} is not JSON: ${err.message}`;
    return;
  }
  try {
    const { id } = await post("/problems", doc);
    message.textContent = `uploaded ${file.name} as problem ${id}`;
    emit("problems-changed");
    emit("problem", id);
  } catch (err) {
    showFieldErrors(form, err.fields || {}, message);
    message.textContent = `${file.name} refused: ${message.textContent || err.message}`;
  }
}

function uploadForm() {
  const message = h("p", { class: "note", dataset: { testid: "upload-message" } });
  const input = h("input", { type: "file", accept: ".json,application/json", dataset: { testid: "upload-input", field: "document" } });
  const form = h("form", { class: "row" }, h("label", {}, "problem JSON "), input);
  input.addEventListener("change", async () => {
    if (input.files.length) await upload(input.files[0], form, message);
    input.value = "";
  });
  return [form, message];
}

export async function mount(el) {
  ui = {
    table: h("table", { class: "problems", dataset: { testid: "problems-table" } }),
    pageInfo: h("span", { class: "note", dataset: { testid: "page-info" } }),
    prev: h("button", { type: "button", dataset: { testid: "page-prev" }, onclick: () => { view.offset = Math.max(0, view.offset - PAGE); refresh(); } }, "‹ prev"),
    next: h("button", { type: "button", dataset: { testid: "page-next" }, onclick: () => { view.offset += PAGE; refresh(); } }, "next ›"),
    del: h("button", { type: "button", class: "danger", disabled: true, dataset: { testid: "delete-problem" }, onclick: removeSelected }, "Delete selected"),
    message: h("p", { class: "note", dataset: { testid: "problems-message" } }),
  };
  on("problems-changed", refresh);
  on("problem", () => {
    for (const tr of ui.table.querySelectorAll("tr[data-problem-id], tr[data-goal-of]")) {
      const id = Number(tr.dataset.problemId ?? tr.dataset.goalOf);
      tr.classList.toggle("selected", id === state.problem);
    }
    ui.del.disabled = state.problem === null;
  });
  const filters = h("div", { class: "row" });
  const generate = h("div");
  el.append(
    h("h2", {}, "Problems"),
    filters,
    h("div", { class: "table-scroll" }, ui.table),
    h("div", { class: "row" }, ui.prev, ui.pageInfo, ui.next, ui.del),
    ui.message,
    h("h3", {}, "Generate"),
    generate,
    h("h3", {}, "Upload"),
    ...uploadForm(),
  );
  refresh();
  try {
    const domains = await loadDomains();
    filters.replaceWith(filterBar(domains));
    generate.append(...generateForm(domains));
  } catch (err) {
    generate.append(h("p", { class: "error" }, `cannot read the domains: ${err.message}`));
  }
}
