// The 3D view's place on the page: the server's viser view in an iframe, showing the selected
// run (live, while it runs) or, before a run is chosen, the selected problem.  viser's page
// learns what to show from the websocket address in its `websocket` query parameter
// (ws://host:port/run/ID or /problem/ID).  The iframe reloads only while the 3D tab is open,
// since each load is a fresh viser client that draws its scene anew.  Headless: a note.
//
// A problem's view poses it by dragging its objects and stores each drop.  The page learns of
// those edits by polling GET /workbench/edits (every POLL_MS, with the number of the last edit
// it saw) and emits "problem-edited" {problem, saved} for each: the editor reloads the
// document.  An edit of a problem that has runs is stored as a new problem (`saved`), which the
// view's tab shows from then on: the page selects it without reloading the iframe.

import { get } from "./api.js";
import { h } from "./dom.js";
import { emit, on, state } from "./state.js";

const POLL_MS = 1000;

export function viewUrl(host, port, selection) {
  const base = `http://${host}:${port}/`;
  if (!selection) return base;
  return `${base}?websocket=ws://${host}:${port}/${selection.kind}/${selection.id}`;
}

function note(el, text) {
  el.append(h("p", { class: "note", dataset: { testid: "view3d-note" } }, text));
}

const key = (selection) => (selection ? `${selection.kind}/${selection.id}` : "");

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
  let shows = null; // what the frame shows now (its URL's, or the problem an edit moved it to)

  const refresh = () => {
    if (el.hidden) return; // loads when the tab opens
    caption.textContent = selection ? `showing ${selection.kind} ${selection.id}` : "choose a problem or a run";
    if (key(selection) === key(shows) && frame.getAttribute("src")) return;
    frame.setAttribute("src", viewUrl(host, page.viser_port, selection));
    shows = selection;
  };
  on("run", (id) => { if (id != null) { selection = { kind: "run", id }; refresh(); } });
  on("problem", (id) => { if (id != null) { selection = { kind: "problem", id }; refresh(); } });
  on("tab", (name) => { if (name === "view3d") setTimeout(refresh, 0); });
  refresh();
  followEdits((edit) => {
    if (shows && shows.kind === "problem" && shows.id === edit.problem) shows = { kind: "problem", id: edit.saved };
    emit("problem-edited", edit);
  });
}

// poll the view's stored edits; `seen(edit)` for each one made after the page loaded
function followEdits(seen) {
  let seq = null;
  const poll = async () => {
    try {
      const answer = await get(`/workbench/edits?since=${seq ?? 0}`);
      if (seq !== null) for (const edit of answer.edits) seen(edit);
      seq = answer.seq;
    } catch (err) {
      console.warn("cannot read the 3D view's edits", err);
    }
    setTimeout(poll, POLL_MS);
  };
  poll();
}
