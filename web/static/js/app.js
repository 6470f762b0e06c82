// The workbench page: tabs over the panels, each panel a module with mount(element).
//
// Panels talk through state.js (the selected problem, run, batch) and reach the server only
// through api.js.  The page needs no build step: plain ES modules served from /static.

import { get } from "./api.js";
import * as editor from "./editor.js";
import * as phi from "./phi.js";
import * as problems from "./problems.js";
import * as run from "./run.js";
import * as runs from "./runs.js";
import { emit, on, state } from "./state.js";
import * as tree from "./tree.js";
import * as view3d from "./view3d.js";

function showTab(name) {
  for (const b of document.querySelectorAll("[data-tab]")) {
    b.setAttribute("aria-selected", String(b.dataset.tab === name));
  }
  for (const p of document.querySelectorAll("[data-panel]")) {
    p.hidden = p.dataset.panel !== name;
  }
}

async function serverStatus(el) {
  try {
    const [health, page] = await Promise.all([get("/health"), get("/workbench/config")]);
    el.textContent = `connected · lazytamp ${health.version}`;
    el.dataset.ok = "true";
    return page;
  } catch (err) {
    el.textContent = `server unreachable: ${err.message}`;
    el.dataset.ok = "false";
    return { headless: true };
  }
}

async function main() {
  for (const b of document.querySelectorAll("[data-tab]")) {
    b.addEventListener("click", () => emit("tab", b.dataset.tab));
  }
  on("tab", showTab);
  showTab(state.tab);
  const page = await serverStatus(document.querySelector("[data-testid=server-status]"));
  problems.mount(document.getElementById("problems"));
  editor.mount(document.getElementById("panel-problem"));
  run.mount(document.getElementById("panel-run"));
  tree.mount(document.getElementById("panel-tree"));
  phi.mount(document.getElementById("panel-phi"));
  runs.mount(document.getElementById("panel-runs"));
  view3d.mount(document.getElementById("panel-view3d"), page);
  document.body.dataset.ready = "true"; // the page is usable
}

main();
