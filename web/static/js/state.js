// Shared selection and a tiny publish/subscribe bus between the panels.
//
// Topics: "problem" (a problem id was selected), "problems-changed" (the list must reload),
// "run" (a run id was selected), "runs-changed", "batch" (a batch id), "tab" (a tab name),
// "failure" (a refinement failure {run, cg_keys} was selected, for the Φ panel),
// "problem-edited" (the 3D view stored an edit {problem, saved} of a problem).

const listeners = new Map();

export const state = { problem: null, selection: [], run: null, batch: null, tab: "problem" };

export function on(topic, fn) {
  if (!listeners.has(topic)) listeners.set(topic, new Set());
  listeners.get(topic).add(fn);
  return () => listeners.get(topic).delete(fn);
}

export function emit(topic, value) {
  if (topic in state) state[topic] = value;
  for (const fn of listeners.get(topic) || []) {
    try {
      fn(value);
    } catch (err) {
      console.error(`listener of ${topic}`, err);
    }
  }
}
