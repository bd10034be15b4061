// The code pane: CodeMirror 6 with PCG highlighting, the server's diagnostics as lint, autocomplete
// and a highlighted line for the hovered part. CodeMirror's own history is left out: the page keeps
// one history across text and sliders.
import { closeBrackets, closeBracketsKeymap, completionKeymap } from "@codemirror/autocomplete";
import { defaultKeymap, indentWithTab } from "@codemirror/commands";
import { bracketMatching, indentOnInput } from "@codemirror/language";
import { forEachDiagnostic, lintGutter, lintKeymap, setDiagnostics } from "@codemirror/lint";
import { highlightSelectionMatches, searchKeymap } from "@codemirror/search";
import { Annotation, EditorState, StateEffect, StateField } from "@codemirror/state";
import {
  Decoration, EditorView, drawSelection, highlightActiveLine, highlightActiveLineGutter, keymap, lineNumbers,
} from "@codemirror/view";
import { buildNodeTable, pcgCompletion } from "./completion.js";
import { pcgHighlighting, pcgLanguage } from "./pcg_language.js";

// Marks changes the page makes itself (undo, reload): they are not typing.
const programmatic = Annotation.define();

const setPartLine = StateEffect.define();
const partLineDecoration = Decoration.line({ class: "cm-part-line" });
const partLineField = StateField.define({
  create: () => Decoration.none,
  update(decorations, tr) {
    decorations = decorations.map(tr.changes);
    for (const effect of tr.effects) {
      if (!effect.is(setPartLine)) continue;
      const line = effect.value;
      decorations = line === null || line < 1 || line > tr.state.doc.lines
        ? Decoration.none
        : Decoration.set([partLineDecoration.range(tr.state.doc.line(line).from)]);
    }
    return decorations;
  },
  provide: (field) => EditorView.decorations.from(field),
});

const darkTheme = EditorView.theme({
  "&": { height: "100%", backgroundColor: "#181a1f", color: "#d6deeb" },
  ".cm-scroller": { fontFamily: "ui-monospace, SFMono-Regular, Menlo, Consolas, monospace", fontSize: "13px" },
  ".cm-content": { caretColor: "#ffcc00" },
  ".cm-cursor": { borderLeftColor: "#ffcc00" },
  ".cm-gutters": { backgroundColor: "#15171b", color: "#5c6370", border: "none" },
  ".cm-activeLine": { backgroundColor: "#ffffff08" },
  ".cm-activeLineGutter": { backgroundColor: "#ffffff10" },
  "&.cm-focused .cm-selectionBackground, .cm-selectionBackground": { backgroundColor: "#3e4451 !important" },
  ".cm-part-line": { backgroundColor: "#ffcb6b26", boxShadow: "inset 3px 0 0 #ffcb6b" },
  ".cm-tooltip": { backgroundColor: "#22252b", color: "#d6deeb", border: "1px solid #3a3f46" },
}, { dark: true });

export class CodeEditor {
  /**
   * handlers: onType(text) after a user edit, onCaretLine(line). Ctrl+Z / Ctrl+S are the page's
   * (main.js catches them before CodeMirror sees them).
   */
  constructor(parent, handlers) {
    this.handlers = handlers;
    this.nodeTable = new Map();
    this.shown = []; // the diagnostics in the lint, as the tests read them
    this.partLine = null;
    this.view = new EditorView({
      parent,
      state: EditorState.create({
        doc: "",
        extensions: [
          lineNumbers(),
          highlightActiveLineGutter(),
          drawSelection(),
          indentOnInput(),
          bracketMatching(),
          closeBrackets(),
          highlightActiveLine(),
          highlightSelectionMatches(),
          pcgLanguage,
          pcgHighlighting,
          pcgCompletion(() => this.nodeTable),
          lintGutter(),
          partLineField,
          darkTheme,
          EditorState.tabSize.of(4),
          EditorView.lineWrapping, // the pane is narrow; PCG lines are long
          keymap.of([...closeBracketsKeymap, ...defaultKeymap, ...searchKeymap, ...completionKeymap, ...lintKeymap, indentWithTab]),
          EditorView.updateListener.of((update) => this.onUpdate(update)),
        ],
      }),
    });
  }

  onUpdate(update) {
    const typed = update.docChanged && update.transactions.some((tr) => tr.docChanged && !tr.annotation(programmatic));
    if (typed) this.handlers.onType(this.getText());
    if (update.selectionSet || update.docChanged) {
      const head = update.state.selection.main.head;
      this.handlers.onCaretLine(update.state.doc.lineAt(head).number);
    }
  }

  getText() {
    return this.view.state.doc.toString();
  }

  /**
   * Replaces the text by its smallest differing span, so the caret and scroll stay where they were.
   * `asTyping` makes it count as a user edit (onType fires); otherwise it is the page's own change.
   */
  setText(text, { asTyping = false } = {}) {
    const current = this.getText();
    if (text === current) return;
    let start = 0;
    const shortest = Math.min(text.length, current.length);
    while (start < shortest && text[start] === current[start]) start++;
    let end = 0;
    while (end < shortest - start && text[text.length - 1 - end] === current[current.length - 1 - end]) end++;
    this.view.dispatch({
      changes: { from: start, to: current.length - end, insert: text.slice(start, text.length - end) },
      annotations: asTyping ? [] : [programmatic.of(true)],
    });
  }

  setNodes(nodes) {
    this.nodeTable = buildNodeTable(nodes);
  }

  /** Shows the server's diagnostics ({code, severity, message, hint, line, col, end_line, end_col}). */
  setDiagnostics(serverDiagnostics) {
    const doc = this.view.state.doc;
    this.shown = serverDiagnostics.map((d) => ({
      code: d.code,
      severity: d.severity === "warning" ? "warning" : "error",
      message: d.message,
      hint: d.hint ?? d.help ?? "",
      line: d.line ?? null,
    }));
    const lint = serverDiagnostics.map((d, i) => {
      const shown = this.shown[i];
      const { from, to } = diagnosticRange(doc, d);
      return {
        from,
        to,
        severity: shown.severity,
        message: `${shown.code}: ${shown.message}${shown.hint ? `\nhint: ${shown.hint}` : ""}`,
        renderMessage: () => renderDiagnostic(shown),
      };
    });
    this.view.dispatch(setDiagnostics(this.view.state, lint));
  }

  /** What the lint shows now (positions mapped through later edits). */
  diagnostics() {
    const found = [];
    forEachDiagnostic(this.view.state, (d, from, to) => {
      const line = this.view.state.doc.lineAt(from).number;
      found.push({ from, to, line, severity: d.severity, message: d.message });
    });
    return found;
  }

  highlightLine(line) {
    const wanted = line ?? null;
    if (wanted === this.partLine) return;
    this.partLine = wanted;
    this.view.dispatch({ effects: setPartLine.of(wanted) });
  }

  revealLine(line) {
    if (line < 1 || line > this.view.state.doc.lines) return;
    this.view.dispatch({ effects: EditorView.scrollIntoView(this.view.state.doc.line(line).from, { y: "center" }) });
  }

  focus() {
    this.view.focus();
  }
}

/** Offsets of a 1-based, end-exclusive diagnostic span; a placeless one marks the first line. */
function diagnosticRange(doc, d) {
  if (d.line === null || d.line === undefined) return { from: 0, to: doc.line(1).to };
  const line = doc.line(clamp(d.line, 1, doc.lines));
  const from = line.from + clamp((d.col ?? 1) - 1, 0, line.length);
  let to = from;
  if (d.end_line !== null && d.end_line !== undefined) {
    const endLine = doc.line(clamp(d.end_line, 1, doc.lines));
    to = endLine.from + clamp((d.end_col ?? 1) - 1, 0, endLine.length);
  }
  if (to <= from) to = Math.min(from + 1, line.to); // an empty span still needs a visible mark
  return { from: Math.min(from, to), to };
}

function renderDiagnostic(shown) {
  const box = document.createElement("div");
  const head = document.createElement("div");
  const code = document.createElement("b");
  code.textContent = `${shown.code}: `;
  head.append(code, shown.message);
  box.append(head);
  if (shown.hint) {
    const hint = document.createElement("div");
    hint.className = "cm-diagnostic-hint";
    hint.textContent = `hint: ${shown.hint}`;
    box.append(hint);
  }
  return box;
}

function clamp(value, low, high) {
  return Math.min(Math.max(value, low), high);
}
