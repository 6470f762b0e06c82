// The 3D view's place on the page: the server's viser view in an iframe, showing the selected
// run (live, while it runs) or, before a run is chosen, the selected problem.  viser's page
// learns what to show from the websocket address in its `websocket` query parameter
// (ws://host:port/run/ID or /problem/ID).  The iframe reloads only while the 3D tab is open,
// since each load is a fresh viser client that draws its scene anew.  Headless: a note.

import { h } from "./dom.js";
import { on, state } from "./state.js";

export function viewUrl(host, port, selection) {
  const base = `http://${host}:${port}/`;
  if (!selection) return base;
  return `${base}?websocket=ws://${host}:${port}/${selection.kind}/${selection.id}`;
}

function note(el, text) {
  el.append(h("p", { class: "note", dataset: { testid: "view3d-note" } }, text));
}

export function mount(el, page) {
  if (!page || !page.viser_port) {
    note(el, page && page.headless
      ? "This server runs headless (--headless): there is no 3D view."
      : "This server has no 3D view.");
    return;
  }
  const host = location.hostname;
  const frame = h("iframe", { class: "viser", title: "3D view", dataset: { testid: "viser-frame" } });
  const caption = h("p", { class: "note", dataset: { testid: "view3d-showing" } });
  el.append(caption, frame);
  let selection = state.run != null ? { kind: "run", id: state.run }
    : state.problem != null ? { kind: "problem", id: state.problem } : null;

  const refresh = () => {
    if (el.hidden) return; // loads when the tab opens
    const url = viewUrl(host, page.viser_port, selection);
    if (frame.getAttribute("src") !== url) frame.setAttribute("src", url);
    caption.textContent = selection ? `showing ${selection.kind} ${selection.id}` : "choose a problem or a run";
  };
  on("run", (id) => { if (id != null) { selection = { kind: "run", id }; refresh(); } });
  on("problem", (id) => { if (id != null) { selection = { kind: "problem", id }; refresh(); } });
  on("tab", (name) => { if (name === "view3d") setTimeout(refresh, 0); });
  refresh();
}
