// One undo history of page states {text, values} across text edits, slider drags and whole-text
// replacements. Each entry is a state the page was in; `at` is the present one.
const LIMIT = 300;

export class History {
  constructor() {
    this.states = [];
    this.at = -1;
  }

  /** Resets the history to one state (a freshly loaded file). */
  reset(state) {
    this.states = [copy(state)];
    this.at = 0;
  }

  /** Records the present state; drops the redo branch. Returns false if nothing changed. */
  push(state) {
    if (this.at >= 0 && same(this.states[this.at], state)) return false;
    this.states.splice(this.at + 1);
    this.states.push(copy(state));
    if (this.states.length > LIMIT) this.states.shift();
    this.at = this.states.length - 1;
    return true;
  }

  /**
   * The server settled the present state (it drops values of parameters that no longer exist):
   * store that instead, so it does not later look like a new change.
   */
  amendPresent(state) {
    if (this.at >= 0 && this.states[this.at].text === state.text) this.states[this.at] = copy(state);
  }

  canUndo() {
    return this.at > 0;
  }

  canRedo() {
    return this.at < this.states.length - 1;
  }

  /** The state before the present one, or null. */
  undo() {
    if (!this.canUndo()) return null;
    this.at -= 1;
    return copy(this.states[this.at]);
  }

  redo() {
    if (!this.canRedo()) return null;
    this.at += 1;
    return copy(this.states[this.at]);
  }
}

function copy(state) {
  return { text: state.text, values: JSON.parse(JSON.stringify(state.values || {})) };
}

function same(a, b) {
  return a.text === b.text && canonical(a.values) === canonical(b.values);
}

// Key order differs between the server's values and the page's: compare sorted.
function canonical(values) {
  const object = values || {};
  return JSON.stringify(Object.keys(object).sort().map((key) => [key, object[key]]));
}
