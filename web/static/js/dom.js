// Small DOM helpers shared by the panels (no framework).

// h("div", {class: "x", onclick: fn, dataset: {testid: "y"}}, child, "text", ...)
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k.startsWith("on") && typeof v === "function") el.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(el.dataset, v);
    else if (k === "class") el.className = v;
    else if (k === "style" && typeof v === "object") Object.assign(el.style, v);
    else if (k in el && typeof v !== "string") el[k] = v;
    else el.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

export function clear(el) {
  while (el.firstChild) el.removeChild(el.firstChild);
  return el;
}

// Show each message of `fields` ({path: msg}) next to the element of `form` whose
// data-field is that path (or the longest prefix of it); the rest in `fallback`.
export function showFieldErrors(form, fields, fallback) {
  for (const old of form.querySelectorAll(".field-error")) old.remove();
  for (const el of form.querySelectorAll(".invalid")) el.classList.remove("invalid");
  const rest = [];
  for (const [path, msg] of Object.entries(fields)) {
    let target = null;
    for (let p = path; p && !target; p = p.replace(/(\.[^.\[\]]*|\[\d+\])$/, "")) {
      target = form.querySelector(`[data-field="${CSS.escape(p)}"]`);
      if (p.replace(/(\.[^.\[\]]*|\[\d+\])$/, "") === p) break;
    }
    if (target) {
      target.classList.add("invalid");
      target.after(h("span", { class: "field-error", dataset: { errorFor: path } }, msg));
    } else rest.push(`${path}: ${msg}`);
  }
  if (fallback) fallback.textContent = rest.join("; ");
}

export function fmt(x, digits = 2) {
  if (x === null || x === undefined) return "—";
  if (typeof x === "number") return Number.isInteger(x) ? String(x) : x.toFixed(digits);
  return String(x);
}
