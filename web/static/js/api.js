// The REST client of the workbench: JSON in and out, the access token, field errors.
//
// Reads (GET) never need the token. A write refused with 401 asks for the token once (a
// dialog), keeps it in this tab's sessionStorage and retries; later writes send it.
// A refused request throws ApiError: `status`, the server's `detail` text and `fields`,
// the messages keyed by the field they name ("scene.blocks[0].pose: ..." -> fields
// {"scene.blocks[0].pose": "..."}), so a form can show each next to its field.

const TOKEN_KEY = "lazytamp-token";

export class ApiError extends Error {
  constructor(status, detail, fields) {
    super(detail || `HTTP ${status}`);
    this.status = status;
    this.detail = detail || "";
    this.fields = fields || {};
  }
}

// "a.b[0].c: msg; d: msg2" -> {"a.b[0].c": "msg", "d": "msg2"}
export function parseFieldErrors(detail) {
  const fields = {};
  if (typeof detail !== "string") return fields;
  for (const part of detail.split("; ")) {
    const m = part.match(/^([A-Za-z_][\w.\[\]]*): (.*)$/s);
    if (m) fields[m[1]] = fields[m[1]] ? `${fields[m[1]]}; ${m[2]}` : m[2];
  }
  return fields;
}

export function token() {
  return sessionStorage.getItem(TOKEN_KEY);
}

function askToken() {
  const dialog = document.getElementById("token-dialog");
  const input = dialog.querySelector("input[name=token]");
  input.value = "";
  return new Promise((resolve) => {
    dialog.addEventListener(
      "close",
      () => resolve(dialog.returnValue === "ok" && input.value ? input.value : null),
      { once: true },
    );
    dialog.showModal();
  });
}

async function send(method, path, body, headers) {
  const init = { method, headers: { ...headers } };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = typeof body === "string" ? body : JSON.stringify(body);
  }
  if (method !== "GET" && token()) init.headers.Authorization = `Bearer ${token()}`;
  return fetch(path, init);
}

export async function request(method, path, body) {
  let res = await send(method, path, body, {});
  if (res.status === 401 && method !== "GET") {
    const t = await askToken();
    if (t) {
      sessionStorage.setItem(TOKEN_KEY, t);
      res = await send(method, path, body, {});
    }
  }
  const text = await res.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = text;
  }
  if (!res.ok) {
    const detail = data && typeof data === "object" ? data.detail : String(data || "");
    const message = typeof detail === "string" ? detail : JSON.stringify(detail);
    throw new ApiError(res.status, message, parseFieldErrors(message));
  }
  return data;
}

export const get = (path) => request("GET", path);
export const post = (path, body) => request("POST", path, body ?? {});
export const del = (path) => request("DELETE", path);

// query string from an object, leaving out null / undefined / ""
export function qs(params) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) {
    if (v !== null && v !== undefined && v !== "") q.set(k, String(v));
  }
  const s = q.toString();
  return s ? `?${s}` : "";
}
