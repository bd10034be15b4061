// The status area: one line of news (ok / busy / error) and the current diagnostics as a list whose
// entries jump to their line.

export class StatusArea {
  /** handlers: onGoToLine(line) */
  constructor(lineElement, listElement, handlers) {
    this.line = lineElement;
    this.list = listElement;
    this.handlers = handlers;
  }

  show(kind, text, hint) {
    this.line.className = `status-line status-${kind}`;
    this.line.textContent = hint ? `${text} (${hint})` : text;
  }

  info(text) {
    this.show("info", text);
  }

  ok(text) {
    this.show("ok", text);
  }

  warn(text, hint) {
    this.show("warn", text, hint);
  }

  error(text, hint) {
    this.show("error", text, hint);
  }

  /** Shows an ApiError or any thrown value, prefixed with what was being done. */
  failure(doing, err) {
    const code = err && err.code ? `${err.code}: ` : "";
    this.error(`${doing} failed: ${code}${(err && err.message) || err}`, err && err.hint);
    if (err && Array.isArray(err.diagnostics) && err.diagnostics.length) this.showDiagnostics(err.diagnostics);
  }

  showDiagnostics(diagnostics) {
    this.list.replaceChildren();
    for (const d of diagnostics || []) {
      const item = document.createElement("li");
      item.className = `diagnostic diagnostic-${d.severity === "warning" ? "warning" : "error"}`;
      const where = d.line ? `${d.line}:${d.col ?? 1} ` : "";
      const hint = d.hint ?? d.help;
      item.textContent = `${where}${d.code}: ${d.message}${hint ? ` (hint: ${hint})` : ""}`;
      if (d.line) {
        item.classList.add("diagnostic-link");
        item.addEventListener("click", () => this.handlers.onGoToLine(d.line));
      }
      this.list.append(item);
    }
  }
}

/** "2 errors, 1 warning" for a diagnostics list. */
export function countDiagnostics(diagnostics) {
  const errors = diagnostics.filter((d) => d.severity !== "warning").length;
  const warnings = diagnostics.length - errors;
  const parts = [];
  if (errors) parts.push(`${errors} error${errors === 1 ? "" : "s"}`);
  if (warnings) parts.push(`${warnings} warning${warnings === 1 ? "" : "s"}`);
  return parts.join(", ");
}
