// A solver configuration as a form, generated from the server's JSON schema
// (GET /solver-config: LAZY's configuration of Algorithm 1 plus the run options), so a new
// option appears without a page edit: an enum (Literal) field is a select, a boolean a
// checkbox, an integer / number a number input, anything else a text input; an optional
// field (a null branch in its anyOf) gets an empty choice that stands for null.
//
// Each input's name is the config field; its data-field is the path the server's 422 names
// (`configs[0].search`), so showFieldErrors puts a message next to it.
//
// Named configurations (the `named` of GET /solver-config: one per method of the paper's
// result tables, e.g. "beam1"): the `name` field is a select of them; choosing one fills the
// configuration's fields with that configuration's values ("(none)": the defaults), which the
// user may then change; the request sends the name with every field, the fields winning.

import { get } from "./api.js";
import { h } from "./dom.js";

let cached = null;

// {schema, defaults} of GET /solver-config, fetched once per page
export function solverConfig() {
  if (!cached) cached = get("/solver-config").catch((err) => { cached = null; throw err; });
  return cached;
}

// "search=beam, beam_width=3": the fields that differ from the defaults ("default" if none);
// a configuration started from a named one: "beam1" and the fields that differ from it
export function configSummary(config, defaults, named) {
  const name = config && config.name;
  const base = name && named && named[name] ? { ...defaults, ...named[name].config } : defaults;
  const parts = name ? [name] : [];
  for (const [k, v] of Object.entries(config || {})) {
    if (k === "name" || (base && JSON.stringify(base[k]) === JSON.stringify(v))) continue;
    parts.push(`${k}=${v === null ? "none" : typeof v === "object" ? JSON.stringify(v) : v}`);
  }
  return parts.length ? parts.join(", ") : "default";
}

function deref(node, defs) {
  let x = node || {};
  for (let i = 0; i < 20 && x.$ref; i++) x = defs[x.$ref.split("/").pop()] || {};
  if (x.allOf && x.allOf.length === 1) return deref(x.allOf[0], defs);
  return x;
}

// what kind of input a schema property needs: {kind, choices, optional, min, max, ...}
export function fieldSpec(prop, defs = {}) {
  let p = deref(prop, defs);
  let optional = false;
  if (p.anyOf || p.oneOf) {
    const branches = (p.anyOf || p.oneOf).map((b) => deref(b, defs));
    optional = branches.some((b) => b.type === "null");
    const rest = branches.filter((b) => b.type !== "null");
    const values = rest.flatMap((b) => b.enum || ("const" in b ? [b.const] : []));
    p = rest.length === 1 ? rest[0] : values.length ? { enum: values } : { type: "string" };
  }
  const choices = p.enum || ("const" in p ? [p.const] : null);
  let kind = "text";
  if (choices) kind = "select";
  else if (p.type === "boolean") kind = "checkbox";
  else if (p.type === "integer" || p.type === "number") kind = "number";
  else if (p.type === "object" || p.type === "array") kind = "json";
  return {
    kind,
    choices,
    optional,
    integer: p.type === "integer",
    min: p.minimum ?? p.exclusiveMinimum,
    max: p.maximum ?? p.exclusiveMaximum,
    title: prop.title || "",
    description: prop.description || p.description || "",
  };
}

function inputFor(name, spec, value, path) {
  const common = {
    name,
    title: spec.description,
    "aria-label": spec.title || name,
    dataset: { field: path, configField: name },
  };
  if (spec.kind === "select") {
    const options = spec.choices.map((c) => h("option", { value: String(c) }, String(c)));
    if (spec.optional) options.unshift(h("option", { value: "" }, "(none)"));
    const select = h("select", common, options);
    select.value = value === null || value === undefined ? "" : String(value);
    return select;
  }
  if (spec.kind === "checkbox") return h("input", { ...common, type: "checkbox", checked: !!value });
  if (spec.kind === "number") {
    return h("input", {
      ...common,
      type: "number",
      step: spec.integer ? "1" : "any",
      min: spec.min,
      max: spec.max,
      placeholder: spec.optional ? "none" : null,
      value: value === null || value === undefined ? "" : String(value),
    });
  }
  const text = spec.kind === "json" && value !== null && value !== undefined ? JSON.stringify(value) : value;
  return h("input", { ...common, type: "text", placeholder: spec.optional ? "none" : null, value: text ?? "" });
}

// Show `value` in an input made by inputFor.
function writeInput(input, spec, value) {
  if (spec.kind === "checkbox") input.checked = !!value;
  else if (value === null || value === undefined) input.value = "";
  else input.value = spec.kind === "json" ? JSON.stringify(value) : String(value);
}

// The value an input stands for; what cannot be read is sent as typed, for the server to name.
function readInput(input, spec) {
  if (spec.kind === "checkbox") return input.checked;
  const raw = input.value.trim();
  if (raw === "") return spec.optional ? null : spec.kind === "text" ? "" : null;
  if (spec.kind === "select") return spec.choices.find((c) => String(c) === raw) ?? raw;
  if (spec.kind === "number") return Number.isFinite(Number(raw)) ? Number(raw) : raw;
  if (spec.kind === "json") {
    try {
      return JSON.parse(raw);
    } catch {
      return raw;
    }
  }
  return raw;
}

// One configuration's inputs (label / input pairs of a grid) for `configs[index]`, filled
// with `values` (the defaults when a field is missing).  Returns {element, read(),
// renumber(i)} (renumber: the inputs now stand for `configs[i]`).
export function configFields(config, values, index) {
  const { schema, defaults } = config;
  const named = config.named || {};
  const defs = schema.$defs || schema.definitions || {};
  const specs = {};
  const inputs = {};
  const grid = h("div", { class: "grid config-grid" });
  for (const [name, prop] of Object.entries(schema.properties || {})) {
    const spec = (specs[name] = fieldSpec(prop, defs));
    const value = name in values ? values[name] : defaults[name];
    const input = (inputs[name] = inputFor(name, spec, value, `configs[${index}].${name}`));
    grid.append(
      h("label", { title: spec.description }, spec.title || name),
      h("div", { class: "cell" }, input),
    );
  }
  const chooser = inputs.name;
  if (chooser && chooser.tagName === "SELECT") {
    for (const option of chooser.options) {
      if (named[option.value]) option.title = named[option.value].description;
    }
    chooser.dataset.testid = "named-config";
    chooser.addEventListener("change", () => {
      const chosen = named[chooser.value];
      chooser.title = chosen ? chosen.description : specs.name.description;
      // the fields a named configuration sets; "(none)": those fields back to their defaults
      const fields = Object.keys(Object.values(named)[0]?.config || {});
      for (const field of fields) {
        if (field === "name" || !inputs[field]) continue;
        writeInput(inputs[field], specs[field], chosen ? chosen.config[field] : defaults[field]);
      }
    });
  }
  const read = () => {
    const out = {};
    for (const input of grid.querySelectorAll("[data-config-field]")) {
      out[input.name] = readInput(input, specs[input.name]);
    }
    return out;
  };
  const renumber = (i) => {
    for (const input of grid.querySelectorAll("[data-config-field]")) {
      input.dataset.field = `configs[${i}].${input.name}`;
    }
  };
  return { element: grid, read, renumber };
}
