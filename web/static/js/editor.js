// The problem editor (the "Problem" tab): a form over a problem document, generated from its
// domain's description (GET /domains): the scene form from the JSON schema of the domain's
// scene model (arrays of objects are rows with add / remove, enums selects, numbers number
// inputs, fixed tuples of numbers small input groups), the goal as rows of facts whose
// predicates and objects come from the domain (its goal predicates with their parameter types,
// and where the objects of each type are in the scene), and, where the domain can place an
// object on a support, a choice per row that asks the server to place it
// (POST /domains/{name}/place).  "Save as new problem" posts the document (POST /problems);
// every input carries data-field = the path the server's messages name
// ("scene.blocks[0].pose"), so each message appears next to its field.  A drag in the 3D view
// stores an edit of the document ("problem-edited" {problem, saved}, from view3d.js): the
// form reloads it (changes not yet saved here give way to it), or, when the edit was stored
// as a new problem (the edited one has runs), that problem is selected.

import { get, post } from "./api.js";
import { clear, h, showFieldErrors } from "./dom.js";
import { choices, loadDomains } from "./problems.js";
import { emit, on, state } from "./state.js";

let domains = [];
let doc = null; // the document being edited
let source = null; // the id of the stored problem it came from, or null
let supportChoice = {}; // object name -> the support chosen for it in this session
let ui = null;

const domainOf = (name) => domains.find((d) => d.name === name);

// a request of the form in flight: form[data-pending] counts them (0: the form is settled)
async function pending(promise) {
  const form = ui.form;
  form.dataset.pending = String(Number(form.dataset.pending || 0) + 1);
  try {
    return await promise;
  } finally {
    form.dataset.pending = String(Number(form.dataset.pending) - 1);
  }
}
const copy = (x) => JSON.parse(JSON.stringify(x));

// ---------------------------------------------------------------- schema helpers

function resolve(schema, root) {
  let s = schema || {};
  while (s.$ref) s = root.$defs?.[s.$ref.split("/").pop()] || {};
  if (Array.isArray(s.anyOf)) {
    const rest = s.anyOf.filter((b) => b.type !== "null");
    if (rest.length === 1) {
      const { anyOf, ...outer } = s;
      return { ...resolve(rest[0], root), ...outer, nullable: rest.length < anyOf.length };
    }
  }
  return s;
}

function initialValue(schema, root) {
  const s = resolve(schema, root);
  if (s.default !== undefined) return copy(s.default);
  if (s.nullable) return null;
  if (s.enum) return s.enum[0];
  if (s.prefixItems) return s.prefixItems.map(() => 0);
  if (s.type === "array") return [];
  if (s.type === "number" || s.type === "integer") return 0;
  if (s.type === "boolean") return false;
  if (s.type === "object") return newItem(s, root, []);
  return "";
}

// a new item of an array: defaults, and a "name" not used by its siblings
function newItem(schema, root, siblings) {
  const s = resolve(schema, root);
  const item = {};
  for (const [key, prop] of Object.entries(s.properties || {})) {
    if (!(s.required || []).includes(key) && resolve(prop, root).default === undefined) continue;
    item[key] = initialValue(prop, root);
  }
  if ("name" in item) {
    const used = new Set(siblings.map((o) => o.name));
    const named = resolve(s.properties.name, root);
    const pool = named.enum || Array.from({ length: siblings.length + 2 }, (_, i) => `${(s.title || "o")[0].toLowerCase()}${i + 1}`);
    item.name = pool.find((n) => !used.has(n)) ?? item.name;
  }
  return item;
}

// ---------------------------------------------------------------- widgets

function numberInput(value, field, set, extra = {}) {
  return h("input", {
    type: "number",
    step: "any",
    value: typeof value === "number" ? String(Number(value.toFixed(4))) : "", // shown rounded, kept whole
    dataset: { field },
    oninput: (ev) => set(ev.target.value === "" ? null : Number(ev.target.value)),
    ...extra,
  });
}

function tupleGroup(s, value, field, set) {
  const values = Array.isArray(value) ? [...value] : s.prefixItems.map(() => null);
  const update = () => set(values.every((v) => v === null) && s.nullable ? null : values);
  return h(
    "span",
    { class: "tuple", dataset: { field } },
    s.prefixItems.map((item, i) =>
      h(
        "label",
        { class: "tuple-item" },
        item.title || "",
        numberInput(values[i], `${field}[${i}]`, (v) => { values[i] = v; update(); }, { title: item.title, class: "small" }),
      ),
    ),
  );
}

function widget(schema, root, value, field, set) {
  const s = resolve(schema, root);
  if (s.enum) {
    const any = s.nullable ? "—" : undefined;
    return choices({ dataset: { field }, onchange: (ev) => set(ev.target.value === "" ? null : ev.target.value) }, s.enum, value ?? "", any);
  }
  if (s.prefixItems && s.prefixItems.every((p) => p.type === "number" || p.type === "integer")) {
    return tupleGroup(s, value, field, set);
  }
  if (s.type === "number" || s.type === "integer") return numberInput(value, field, set);
  if (s.type === "boolean") {
    return h("input", { type: "checkbox", checked: Boolean(value), dataset: { field }, onchange: (ev) => set(ev.target.checked) });
  }
  if (s.type === "array" && resolve(s.items, root).type === "object") return arrayRows(s, root, value || [], field, set);
  if (s.type === "object") return objectFields(s, root, value || {}, field);
  if (s.type === "string") {
    return h("input", { type: "text", value: value ?? "", dataset: { field }, oninput: (ev) => set(ev.target.value === "" && s.nullable ? null : ev.target.value) });
  }
  return jsonInput(value, field, set);
}

function jsonInput(value, field, set) {
  return h("input", {
    type: "text",
    class: "json",
    value: JSON.stringify(value ?? null),
    dataset: { field },
    onchange: (ev) => {
      try {
        set(JSON.parse(ev.target.value));
        ev.target.classList.remove("invalid");
      } catch {
        ev.target.classList.add("invalid");
      }
    },
  });
}

function objectFields(s, root, obj, field, extra = []) {
  const rows = Object.entries(s.properties || {}).map(([key, prop]) => {
    const p = resolve(prop, root);
    const set = (v) => {
      if (v === null && !(s.required || []).includes(key)) delete obj[key];
      else obj[key] = v;
      if (key === "name") renderGoal();
    };
    const input = widget(prop, root, obj[key], `${field}.${key}`, set);
    if (input.tagName === "INPUT" && obj[key] === undefined && p.default !== undefined && p.default !== null) {
      input.placeholder = String(p.default); // left out: the domain's default applies
    }
    return h("label", { class: "prop", title: p.description || "" }, h("span", {}, p.title || key), input);
  });
  return h("div", { class: "object", dataset: { field } }, ...extra, ...rows);
}

// ---------------------------------------------------------------- arrays of objects, placing

function placeChoice(field, item, index) {
  const d = domainOf(doc.domain);
  const rule = d.placement;
  const supports = rule.supports.flatMap((t) => objectsOf(t)).filter((n) => n !== item.name);
  const select = choices(
    { dataset: { field: `${field}[${index}].${rule.field}`, supportOf: item.name }, onchange: (ev) => place(item.name, ev.target.value) },
    [...new Set(supports)],
    supportChoice[item.name] ?? "",
    "—",
  );
  return h("label", { class: "prop" }, h("span", {}, rule.field), select);
}

// what each placed object rests on now (POST /domains/{name}/supports), shown in its choice
async function refreshSupports() {
  const asked = doc;
  if (!asked || !domainOf(asked.domain)?.placement) return;
  try {
    const { supports } = await pending(post(`/domains/${encodeURIComponent(asked.domain)}/supports`, { scene: asked.scene }));
    if (asked !== doc) return;
    supportChoice = { ...supports };
    for (const sel of ui.form.querySelectorAll("select[data-support-of]")) sel.value = supportChoice[sel.dataset.supportOf] ?? "";
  } catch {
    // the scene cannot be read as it stands: saving it names the field
  }
}

async function place(name, support) {
  if (!support) return;
  try {
    const res = await pending(post(`/domains/${encodeURIComponent(doc.domain)}/place`, { scene: doc.scene, object: name, support }));
    // take the placed object from the answer: the scene may have changed meanwhile
    const array = domainOf(doc.domain).placement.array;
    const moved = (res.scene[array] || []).find((o) => o.name === name);
    const items = doc.scene[array] || [];
    const at = items.findIndex((o) => o.name === name);
    if (moved && at >= 0) items[at] = moved;
    supportChoice[name] = support;
    render();
    refreshSupports();
  } catch (err) {
    showFieldErrors(ui.form, err.fields || {}, ui.rest);
    if (!Object.keys(err.fields || {}).length) ui.rest.textContent = err.message;
  }
}

function arrayRows(s, root, items, field, set) {
  const itemSchema = resolve(s.items, root);
  const d = domainOf(doc.domain);
  const placed = d.placement && field === `scene.${d.placement.array}`;
  const add = async () => {
    const item = newItem(itemSchema, root, items);
    items.push(item);
    set(items);
    const first = placed ? d.placement.supports.flatMap((t) => objectsOf(t))[0] : null;
    if (first && item.name) await place(item.name, first);
    else render();
  };
  const rows = items.map((item, i) => {
    const remove = h("button", { type: "button", class: "danger", title: "remove", dataset: { remove: `${field}[${i}]` }, onclick: () => { items.splice(i, 1); set(items); render(); refreshSupports(); } }, "✕");
    const extra = placed ? [placeChoice(field, item, i)] : [];
    return h("div", { class: "item" }, objectFields(itemSchema, root, item, `${field}[${i}]`, extra), remove);
  });
  return h(
    "div",
    { class: "array", dataset: { field } },
    rows,
    h("button", { type: "button", dataset: { add: field }, onclick: add }, `+ ${(itemSchema.title || "item").toLowerCase()}`),
  );
}

// ---------------------------------------------------------------- the goal

function objectsOf(type) {
  const d = domainOf(doc.domain);
  const names = [];
  for (const src of d.object_types[type] || []) {
    for (const item of doc.scene[src.array] || []) if (item && item[src.key] !== undefined) names.push(String(item[src.key]));
  }
  return names;
}

function factRow(fact, i) {
  const preds = domainOf(doc.domain).goal_predicates;
  const pred = preds.find((p) => p.name === fact[0]) || preds[0];
  const predicate = choices({ dataset: { field: `goal[${i}][0]` }, onchange: (ev) => { doc.goal[i] = newFact(ev.target.value); renderGoal(); } }, preds.map((p) => p.name), fact[0]);
  const args = (pred?.parameters || []).map((param, k) => {
    const options = [...new Set(param.types.flatMap((t) => objectsOf(t)))];
    const current = fact[k + 1];
    if (current !== undefined && !options.includes(current)) options.unshift(current);
    return choices({ title: param.name, dataset: { field: `goal[${i}][${k + 1}]` }, onchange: (ev) => { doc.goal[i][k + 1] = ev.target.value; } }, options, current);
  });
  const remove = h("button", { type: "button", class: "danger", title: "remove", onclick: () => { doc.goal.splice(i, 1); renderGoal(); } }, "✕");
  return h("div", { class: "fact row", dataset: { field: `goal[${i}]` } }, predicate, args, remove);
}

// a fact of predicate `name` over the first objects of the right types, each used once
function newFact(name) {
  const pred = domainOf(doc.domain).goal_predicates.find((p) => p.name === name);
  const fact = [name];
  for (const param of pred?.parameters || []) {
    const options = param.types.flatMap((t) => objectsOf(t));
    fact.push(options.find((o) => !fact.includes(o)) ?? options[0] ?? "");
  }
  return fact;
}

function renderGoal() {
  if (!ui || !doc) return;
  const preds = domainOf(doc.domain).goal_predicates;
  const add = preds.length
    ? h("button", { type: "button", dataset: { add: "goal" }, onclick: () => { doc.goal.push(newFact(preds[0].name)); renderGoal(); } }, "+ goal fact")
    : h("p", { class: "note" }, "this domain names no goal predicates");
  clear(ui.goal).append(...doc.goal.map(factRow), add);
}

// ---------------------------------------------------------------- the form

function fresh(domainName) {
  const d = domainOf(domainName);
  return { domain: d.name, name: "posed", scene: copy(d.new_scene), init: [], goal: [] };
}

function render() {
  if (!ui) return;
  clear(ui.form);
  if (!doc) {
    ui.title.textContent = "Problem";
    ui.form.append(h("p", { class: "note" }, "Select a problem in the list, or start a new one."));
    return;
  }
  const d = domainOf(doc.domain);
  ui.title.textContent = source === null ? `New ${doc.domain} problem` : `Problem ${source} (${doc.domain})`;
  if (!d) {
    ui.form.append(h("p", { class: "error" }, `domain ${doc.domain} is not installed here`));
    return;
  }
  const schema = d.scene_schema;
  ui.goal = h("div", { class: "goal", dataset: { field: "goal" } });
  ui.form.append(
    h("div", { class: "row" }, h("label", {}, "name "), h("input", { type: "text", value: doc.name || "", dataset: { field: "name" }, oninput: (ev) => { doc.name = ev.target.value; } })),
    h("h3", {}, "Scene"),
    h("div", { class: "scene" }, widget(schema, schema, doc.scene, "scene", (v) => { doc.scene = v; })),
    h("h3", {}, "Goal"),
    ui.goal,
    h("div", { class: "row", dataset: { field: "init" } }, h("button", { type: "submit", class: "primary", dataset: { testid: "editor-save" } }, "Save as new problem"), ui.rest),
  );
  renderGoal();
}

async function save(ev) {
  ev.preventDefault();
  if (!doc) return;
  showFieldErrors(ui.form, {}, ui.rest);
  const body = { domain: doc.domain, name: doc.name || "posed", scene: doc.scene, init: doc.init || [], goal: doc.goal };
  try {
    const { id } = await pending(post("/problems", body));
    source = id; // the form now shows the stored problem `id`
    render();
    refreshSupports();
    ui.message.textContent = `saved as problem ${id}`;
    ui.message.dataset.ok = "true";
    emit("problems-changed");
    emit("problem", id);
  } catch (err) {
    const fields = err.fields || {};
    showFieldErrors(ui.form, fields, ui.rest);
    ui.message.dataset.ok = "false";
    ui.message.textContent = Object.keys(fields).length ? "not saved: see the marked fields" : `not saved: ${err.message}`;
  }
}

async function open(id, reload = false) {
  if (id === null || id === undefined || (id === source && !reload)) return;
  try {
    const problem = await pending(get(`/problems/${id}`));
    doc = copy(problem.document);
    source = id;
    supportChoice = {};
    ui.message.textContent = reload ? `problem ${id} was changed in the 3D view` : "";
    render();
    refreshSupports();
  } catch (err) {
    ui.message.textContent = `cannot open problem ${id}: ${err.message}`;
  }
}

// a drag in the 3D view stored an edit of problem `problem` in problem `saved`
function edited({ problem, saved }) {
  emit("problems-changed");
  if (source !== problem && state.problem !== problem) return;
  if (saved !== problem) emit("problem", saved);
  else open(saved, true);
}

export async function mount(el) {
  ui = {
    title: h("h2", {}, "Problem"),
    form: h("form", { class: "editor", dataset: { testid: "editor-form", pending: "0" }, novalidate: true }),
    message: h("p", { class: "note", dataset: { testid: "editor-message" } }),
    rest: h("span", { class: "field-rest error" }),
    goal: null,
  };
  ui.form.addEventListener("submit", save);
  const newDomain = h("select", { dataset: { testid: "editor-domain" } });
  const start = h("button", { type: "button", dataset: { testid: "editor-new" }, onclick: () => { doc = fresh(newDomain.value); source = null; supportChoice = {}; ui.message.textContent = ""; render(); } }, "New problem");
  el.append(h("div", { class: "row" }, ui.title, h("span", { class: "spacer" }), newDomain, start), ui.form, ui.message);
  on("problem", (id) => open(id));
  on("problem-edited", edited);
  render();
  try {
    domains = await loadDomains();
    for (const d of domains) newDomain.append(h("option", { value: d.name }, d.name));
    render();
  } catch (err) {
    ui.message.textContent = `cannot read the domains: ${err.message}`;
  }
}
