// The 3D view's place on the page.  With a viser server (not part of this build yet) the
// panel embeds it in an iframe at the port the server reports; headless, or without viser,
// it says so.

import { h } from "./dom.js";

export function mount(el, page) {
  if (page && page.viser_port) {
    const url = `${location.protocol}//${location.hostname}:${page.viser_port}/`;
    el.append(h("iframe", { class: "viser", src: url, title: "3D view", dataset: { testid: "viser-frame" } }));
    return;
  }
  const why = page && page.headless
    ? "This server runs headless (--headless): there is no 3D view."
    : "The 3D view (viser) is not part of this build yet.";
  el.append(h("p", { class: "note", dataset: { testid: "view3d-note" } }, why));
}
