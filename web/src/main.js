// The editor page of `pcgc serve`: wires the code pane, the 3D view, the parameter panel, the undo
// history, the files and the model boxes to the server (docs/editor.md is the protocol).
import "./style.css";
import { Connection } from "./connection.js";
import { CodeEditor } from "./editor.js";
import { exportProgram, FileStore, lastOpenedFile, loadSession, NoticeBar, useWorkspace } from "./files.js";
import { decodeFrame } from "./frame.js";
import { History } from "./history.js";
import { LlmBoxes } from "./llm.js";
import { ParamPanel } from "./panel.js";
import { SetPipeline } from "./set_pipeline.js";
import { countDiagnostics, StatusArea } from "./status.js";
import { ShapeView } from "./view.js";

const COMPILE_DELAY_MS = 30; // a pause in typing; the server also drops a compile a newer one overtakes
const MAX_TIMINGS = 20000;

const $ = (id) => document.getElementById(id);

// ---- page state ----
let values = {}; // the parameter values the page shows (ahead of the server during a drag)
let parts = []; // [{name, line}] of the last good program
let session = { mode: "file", files: [], targets: [], limits: {} };
let fileOpen = false;
let compileTimer = null;
let latestCompile = null; // {id, text}: program answers to older compiles are stale
let awaitingProgramFrame = null; // id of the good program whose frame comes next
let hoverPart = null;
let caretPart = null;
let caretLine = 1;
let resolveReady;

const hooks = {
  timings: [],
  ready: new Promise((resolve) => { resolveReady = resolve; }),
  lastProgram: null,
  connected: false,
  frames: 0,
  positions: () => (view ? view.positions() : new Float32Array(0)),
  triangleCount: () => (view ? view.triangleCount() : 0),
  visibleParts: () => (view ? view.visibleParts() : []),
  setParam: (name, value, options) => panel.input(name, value, options),
  getText: () => editor.getText(),
  setText: (text) => editor.setText(text, { asTyping: true }),
  undo: () => undo(),
  redo: () => redo(),
  diagnostics: () => editor.diagnostics(),
  screenPoint: (point) => (view ? view.screenPoint(point) : null), // client {x, y} of a scene point
  highlighted: () => ({ part: view ? view.highlighted : null, line: editor.partLine }),
  goToLine: (line) => goToLine(line),
};
window.pcgcEditor = hooks;

// ---- the parts of the page ----
const status = new StatusArea($("status-line"), $("diagnostics"), { onGoToLine: (line) => goToLine(line) });
const history = new History();
const files = new FileStore();
const notice = new NoticeBar($("notice"));

const editor = new CodeEditor($("code"), {
  onType: () => textEdited(),
  onCaretLine: (line) => {
    caretLine = line;
    caretPart = partOnLine(line);
    refreshHighlight();
  },
});

const view = createView();

const panel = new ParamPanel($("param-pane"), {
  onInput: (name, value) => paramInput(name, value),
  onFinish: () => {
    pushHistory();
    files.saveDraft(editor.getText(), values);
  },
});

const connection = new Connection({
  onOpen: (isReconnect) => connected(isReconnect),
  onClose: (retryMs) => disconnected(retryMs),
  onMessage: (msg) => handleMessage(msg),
  onFrame: (buffer, receivedAt) => handleFrame(buffer, receivedAt),
});

const setPipeline = new SetPipeline((msg) => connection.send(msg));

const llm = new LlmBoxes({
  generateInput: $("generate-input"),
  generateButton: $("generate-button"),
  editInput: $("edit-input"),
  editButton: $("edit-button"),
  progress: $("llm-progress"),
  cancelButton: $("cancel-button"),
  diffBox: $("diff-box"),
  diffSummary: $("diff-summary"),
  diffText: $("diff-text"),
  acceptButton: $("accept-button"),
  rejectButton: $("reject-button"),
}, {
  send: (msg) => connection.send(msg),
  getText: () => editor.getText(),
  fileName: () => files.name,
  applyText: (text) => replaceText(text),
  status,
});

function createView() {
  try {
    return new ShapeView($("view-pane"), {
      onHoverPart: (name) => {
        hoverPart = name;
        refreshHighlight();
      },
      onClickPart: (name) => {
        const part = parts.find((p) => p.name === name);
        if (part && part.line) editor.revealLine(part.line);
      },
    });
  } catch (err) {
    status.error(`The 3D view could not start (WebGL): ${err.message}`);
    return null;
  }
}

// ---- text and compiling ----

function textEdited() {
  updateDirty();
  clearTimeout(compileTimer);
  compileTimer = setTimeout(() => {
    compileTimer = null;
    compile();
    pushHistory(); // one history entry per pause in typing, not per keystroke
    files.saveDraft(editor.getText(), values); // kept per pause too: a keystroke stays cheap
  }, COMPILE_DELAY_MS);
}

/**
 * Sends the current text and values; the answer is a `program` message and a frame. `exact` (undo,
 * redo, a reconnect, opening a file) asks the server to keep every value; otherwise it keeps only
 * those whose parameter's default did not change, so a new default in an `in` line (typed, an
 * accepted edit, a reload) shows.
 */
function compile({ exact = false } = {}) {
  if (!connection.connected || !fileOpen) return; // (re)connecting compiles when it is back
  const text = editor.getText();
  const limit = session.limits && session.limits.source_bytes;
  if (limit && new TextEncoder().encode(text).length > limit) {
    latestCompile = null;
    status.error(`The program is over the ${limit}-byte limit: not compiled`);
    return;
  }
  const id = connection.send({ type: "compile", text, values, name: files.name, exact });
  latestCompile = id === null ? null : { id, text };
}

/** Runs a compile the typing debounce still holds, so undo and saving see the present state. */
function flushTyping() {
  if (compileTimer === null) return;
  clearTimeout(compileTimer);
  compileTimer = null;
  compile();
  pushHistory();
}

/** Replaces the whole text as one undoable step (an accepted edit, defaults, a reload). */
function replaceText(text) {
  flushTyping();
  editor.setText(text);
  compile();
  pushHistory();
  files.saveDraft(text, values);
  updateDirty();
}

// ---- the server's messages ----

function handleMessage(msg) {
  switch (msg.type) {
    case "program":
      onProgram(msg);
      break;
    case "state":
      onState(msg);
      break;
    case "progress":
    case "llm":
      llm.onMessage(msg);
      break;
    case "disk":
      onDisk(msg).catch((err) => status.failure("Checking the file on disk", err));
      break;
    case "error":
      if (llm.onMessage(msg)) break;
      setPipeline.refused(msg.id);
      status.error(`${msg.code || "error"}: ${msg.message || "the server refused a message"}`, msg.hint);
      break;
    default:
      break; // formatted / defaults / diagnostics answers go to the request that asked
  }
}

function onProgram(msg) {
  if (!latestCompile || msg.id !== latestCompile.id) return; // a newer compile is on its way
  hooks.lastProgram = msg;
  const diagnostics = msg.diagnostics || [];
  editor.setDiagnostics(diagnostics);
  status.showDiagnostics(diagnostics);
  if (!msg.ok) {
    const kept = hooks.frames > 0 ? ": showing the last good shape" : "";
    status.error(`${countDiagnostics(diagnostics) || "errors"}${kept}`);
    return;
  }
  values = { ...(msg.values || {}) };
  history.amendPresent({ text: latestCompile.text, values });
  parts = Array.isArray(msg.parts) ? msg.parts : [];
  if (view) view.setParts(parts.map((p) => p.name));
  panel.setParams((msg.params || []).map((p) => ({ ...p, value: values[p.name] ?? p.value })));
  awaitingProgramFrame = msg.id;
  caretPart = partOnLine(caretLine);
  refreshHighlight();
  const news = countDiagnostics(diagnostics);
  if (news) status.warn(`Compiled with ${news}`);
  else status.ok("Compiled");
}

function onState(msg) {
  if (msg.ok !== false) {
    if (msg.warnings && msg.warnings.length) status.warn(`${countDiagnostics(msg.warnings)} for these values`, msg.warnings[0].message);
    return; // the page's values are already ahead of the server's
  }
  setPipeline.refused(msg.id);
  const diagnostics = msg.diagnostics || [];
  status.error(`Value refused: ${diagnostics.length ? diagnostics[0].message : "out of range"}`, diagnostics[0] && (diagnostics[0].hint ?? diagnostics[0].help));
  status.showDiagnostics(diagnostics);
  // Back to the server's values, except where a newer value is still to be sent.
  const pending = new Set(setPipeline.pendingNames());
  const kept = Object.fromEntries(Object.entries(msg.values || {}).filter(([name]) => !pending.has(name)));
  Object.assign(values, kept);
  panel.setValues(kept);
}

function handleFrame(buffer, receivedAt) {
  let frame;
  try {
    frame = decodeFrame(buffer);
  } catch (err) {
    status.error(`Unreadable geometry frame: ${err.message}`);
    return;
  }
  const decoded = performance.now();
  performance.mark("pcgc:frame");
  const set = setPipeline.answered(frame.header.id); // sends the next pending set right away
  const forProgram = awaitingProgramFrame !== null && frame.header.id === awaitingProgramFrame;
  if (!set && !forProgram) return; // a superseded compile's shape: its program was not shown either
  if (!view) return;
  let timing;
  try {
    timing = view.applyFrame(frame.header, frame.arrays);
  } catch (err) {
    status.error(`Could not show the geometry: ${err.message}`);
    return;
  }
  hooks.frames += 1;
  if (set) recordTiming(set, receivedAt, decoded, timing, frame.header, buffer.byteLength);
  if (forProgram) {
    awaitingProgramFrame = null;
    if (!view.framed) view.frameShape();
    resolveReady(true);
  }
}

function recordTiming(set, received, decoded, { uploaded, rendered }, header, bytes) {
  hooks.timings.push({
    input: set.input,
    sent: set.sent,
    received,
    decoded,
    uploaded,
    rendered,
    compute_ms: header.compute_ms ?? null,
    bytes,
  });
  if (hooks.timings.length > MAX_TIMINGS) hooks.timings.shift();
  try {
    performance.measure("pcgc:set", { start: set.input, end: rendered });
    performance.measure("pcgc:server", { start: set.sent, end: received });
    performance.measure("pcgc:apply", { start: received, end: rendered });
  } catch {
    // measure() with timestamps is missing in very old browsers; the timings array has it all
  }
  // The timeline keeps every entry: drop old ones so a long session does not grow without bound.
  if (hooks.timings.length % 500 === 0) {
    performance.clearMarks("pcgc:input");
    performance.clearMarks("pcgc:frame");
  }
}

// ---- parameters ----

function paramInput(name, value) {
  const input = performance.now();
  performance.mark("pcgc:input");
  values[name] = value;
  setPipeline.queue({ [name]: value }, input);
}

function resetParams() {
  const defaults = panel.defaults();
  if (Object.keys(defaults).length === 0) return;
  Object.assign(values, defaults);
  panel.setValues(defaults);
  setPipeline.queue(defaults, performance.now());
  pushHistory();
  files.saveDraft(editor.getText(), values);
  status.info("Parameters reset to their defaults");
}

async function setAsDefaults() {
  flushTyping();
  const answer = await connection.request({ type: "defaults", text: editor.getText(), values, name: files.name });
  if (answer.type === "defaults" && answer.ok !== false && typeof answer.text === "string") {
    replaceText(answer.text);
    status.ok("The current values are now the defaults in the in lines (not saved yet)");
  } else {
    reportAnswer("Set as defaults", answer);
  }
}

// ---- history ----

function currentState() {
  return { text: editor.getText(), values };
}

function pushHistory() {
  history.push(currentState());
  updateHistoryButtons();
}

function undo() {
  flushTyping();
  history.push(currentState()); // a slider moved without finishing still counts as a step
  restore(history.undo());
}

function redo() {
  flushTyping();
  restore(history.redo());
}

function restore(state) {
  updateHistoryButtons();
  if (!state) return;
  setPipeline.dropPending(); // a drag's unsent value must not land after the restored values
  editor.setText(state.text);
  values = state.values;
  panel.setValues(values);
  compile({ exact: true });
  files.saveDraft(state.text, values);
  updateDirty();
}

function updateHistoryButtons() {
  $("undo-button").disabled = !history.canUndo();
  $("redo-button").disabled = !history.canRedo();
}

// ---- files ----

async function openFile(name) {
  flushTyping();
  const opened = await files.open(name);
  setPipeline.dropPending();
  editor.setText(opened.text);
  values = opened.values;
  history.reset(currentState());
  updateHistoryButtons();
  fileOpen = true;
  notice.hide();
  if (view) view.framed = false; // a new file gets its own camera
  selectFileInList(files.name);
  updateDirty();
  if (connection.connected) {
    compile({ exact: true });
    connection.send({ type: "watch", name: files.name });
  }
  if (opened.restored) {
    status.info(`Restored your unsaved edits of ${files.name}`);
    const since = opened.changedOnDisk ? " The file has changed on disk since you made them." : "";
    notice.show(`Your unsaved edits of ${files.name} were restored from this browser.${since}`, [
      { label: "Load the file from disk", run: () => replaceText(files.savedText) },
      { label: "Keep mine", run: () => {} },
    ]);
  } else if (!files.exists) {
    status.info(`${files.name} does not exist yet: it is written on the first save`);
  }
}

async function save() {
  if (!fileOpen) return;
  flushTyping();
  const text = editor.getText();
  const answer = await connection.request({ type: "format", text, name: files.name });
  const formatted = answer.type === "formatted" && answer.ok !== false && typeof answer.text === "string";
  const toSave = formatted ? answer.text : text;
  if (formatted && toSave !== text && editor.getText() === text) replaceText(toSave);
  try {
    await files.save(toSave);
  } catch (err) {
    status.failure(`Saving ${files.name}`, err);
    return;
  }
  files.saveDraft(editor.getText(), values);
  updateDirty();
  if (formatted) status.ok(`Saved ${files.name}`);
  else status.warn(`Saved ${files.name} without formatting`, answerProblem(answer));
}

async function onDisk(msg) {
  if (!fileOpen || msg.name !== files.name) return;
  if (msg.mtime !== undefined && msg.mtime === files.mtime) return; // our own save
  const disk = await files.fetch(files.name);
  if (disk.text === files.savedText) {
    files.mtime = disk.mtime;
    return;
  }
  if (disk.text === editor.getText()) {
    files.markSaved(disk, files.name);
    updateDirty();
    return;
  }
  notice.show(`${files.name} changed on disk.`, [
    {
      label: "Reload",
      run: () => {
        files.markSaved(disk, files.name);
        replaceText(disk.text);
      },
    },
    {
      label: "Keep mine",
      run: () => {
        files.markSaved(disk, files.name); // the editor text now differs from the disk: unsaved
        updateDirty();
      },
    },
  ]);
}

async function exportCurrent() {
  const target = session.targets[$("export-target").selectedIndex];
  if (!target || !fileOpen) return;
  flushTyping();
  status.info(`Exporting to ${target.label || target.name}…`);
  try {
    const fileName = await exportProgram({ text: editor.getText(), values, target, name: files.name });
    status.ok(`Exported ${fileName}`);
  } catch (err) {
    status.failure(`Export to ${target.label || target.name}`, err);
  }
}

function updateDirty() {
  const dirty = files.isDirty(editor.getText());
  $("save-button").textContent = dirty ? "Save •" : "Save";
  document.title = `${dirty ? "• " : ""}${files.name || "pcgc"} — pcgc editor`;
}

function selectFileInList(name) {
  const select = $("file-select");
  if (![...select.options].some((o) => o.value === name)) select.append(new Option(name, name));
  select.value = name;
}

// ---- connection ----

function connected(isReconnect) {
  hooks.connected = true;
  const indicator = $("connection");
  indicator.className = "connection connected";
  indicator.textContent = "connected";
  if (fileOpen) {
    compile({ exact: true }); // after a reconnect the server has forgotten the program
    connection.send({ type: "watch", name: files.name });
  }
  if (isReconnect) status.info("Reconnected to the server");
}

function disconnected(retryMs) {
  hooks.connected = false;
  setPipeline.reset();
  llm.onDisconnect();
  latestCompile = null;
  const indicator = $("connection");
  indicator.className = "connection disconnected";
  indicator.textContent = `disconnected: retrying in ${(retryMs / 1000).toFixed(1)} s`;
}

// ---- part <-> line highlighting ----

function partOnLine(line) {
  const part = parts.find((p) => p.line === line);
  return part ? part.name : null;
}

function refreshHighlight() {
  const name = hoverPart ?? caretPart;
  const part = parts.find((p) => p.name === name);
  // Deferred: this runs inside CodeMirror's update listener, which must not dispatch.
  queueMicrotask(() => {
    if (view) view.highlightPart(name);
    editor.highlightLine(part && part.line ? part.line : null);
  });
}

function goToLine(line) {
  const { doc } = editor.view.state;
  if (line < 1 || line > doc.lines) return;
  editor.view.dispatch({ selection: { anchor: doc.line(line).from }, scrollIntoView: true });
  editor.focus();
}

// ---- small helpers ----

function answerProblem(answer) {
  if (answer.type === "error") return `${answer.code}: ${answer.message}`;
  const first = (answer.diagnostics || [])[0];
  return first ? `${first.code}: ${first.message}` : "";
}

function reportAnswer(doing, answer) {
  const diagnostics = answer.diagnostics || [];
  status.error(`${doing} failed`, answerProblem(answer));
  if (diagnostics.length) status.showDiagnostics(diagnostics);
}

// ---- top bar and keys ----

function wireTopBar() {
  $("file-select").addEventListener("change", (event) => {
    openFile(event.target.value).catch((err) => status.failure(`Opening ${event.target.value}`, err));
  });
  $("save-button").addEventListener("click", () => save());
  $("export-button").addEventListener("click", () => exportCurrent());
  $("defaults-button").addEventListener("click", () => setAsDefaults());
  $("reset-button").addEventListener("click", () => resetParams());
  $("undo-button").addEventListener("click", () => undo());
  $("redo-button").addEventListener("click", () => redo());
  $("edges-toggle").addEventListener("change", (event) => view && view.setEdgesVisible(event.target.checked));

  // Capturing, so the page's undo, redo and save win over CodeMirror and the sliders' inputs; the
  // prompt boxes keep their own text undo.
  window.addEventListener("keydown", (event) => {
    if (!(event.ctrlKey || event.metaKey) || event.altKey) return;
    const key = event.key.toLowerCase();
    if (key === "s") {
      event.preventDefault();
      event.stopPropagation();
      save();
      return;
    }
    const inPromptBox = event.target instanceof Element && event.target.closest(".native-undo");
    if ((key !== "z" && key !== "y") || inPromptBox) return;
    event.preventDefault();
    event.stopPropagation();
    if (key === "y" || event.shiftKey) redo();
    else undo();
  }, true);
  window.addEventListener("beforeunload", (event) => {
    if (!files.isDirty(editor.getText())) return;
    files.saveDraft(editor.getText(), values); // the last keystrokes, if the pause had not come yet
    event.preventDefault();
    event.returnValue = ""; // the draft is in localStorage, but the file on disk is not saved
  });
}

function showSession() {
  const fileSelect = $("file-select");
  fileSelect.replaceChildren(...session.files.map((name) => new Option(name, name)));
  fileSelect.disabled = session.mode !== "folder" || session.files.length < 2;
  const targetSelect = $("export-target");
  targetSelect.replaceChildren(...session.targets.map((t) => {
    const option = new Option(t.ext ? `${t.name} (${t.ext})` : t.name, t.name);
    option.title = t.label || t.name;
    return option;
  }));
  $("export-button").disabled = session.targets.length === 0;
  editor.setNodes(session.nodes);
}

async function start() {
  wireTopBar();
  updateHistoryButtons();
  connection.connect();
  try {
    const answer = await loadSession();
    session = {
      ...session,
      ...answer,
      files: Array.isArray(answer.files) ? answer.files : [],
      targets: Array.isArray(answer.targets) ? answer.targets : [],
    };
  } catch (err) {
    status.failure("Loading the session", err);
    return;
  }
  useWorkspace(session.workspace);
  showSession();
  if (session.files.length === 0) {
    status.warn("No .pcg files here to edit");
    return;
  }
  const name = lastOpenedFile(session.files);
  try {
    await openFile(name);
  } catch (err) {
    status.failure(`Opening ${name}`, err);
  }
}

start().catch((err) => status.failure("Starting the editor", err));
