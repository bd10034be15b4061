// The Generate and Edit boxes: one model job at a time, its progress and a Cancel button; an edit's
// diff is shown to accept or reject, a generated program replaces the text as one undoable step.
import { countDiagnostics } from "./status.js";

export class LlmBoxes {
  /**
   * els: generateInput, generateButton, editInput, editButton, progress, cancelButton, diffBox,
   *      diffSummary, diffText, acceptButton, rejectButton
   * handlers: send(message) -> id | null, getText(), fileName(), applyText(text), status (a StatusArea)
   */
  constructor(els, handlers) {
    this.els = els;
    this.handlers = handlers;
    this.job = null; // {id, kind}
    this.proposal = null; // the text of an edit waiting for Accept / Reject

    els.generateButton.addEventListener("click", () => this.start("generate"));
    els.editButton.addEventListener("click", () => this.start("edit"));
    els.generateInput.addEventListener("keydown", (e) => { if (e.key === "Enter") this.start("generate"); });
    els.editInput.addEventListener("keydown", (e) => { if (e.key === "Enter") this.start("edit"); });
    els.cancelButton.addEventListener("click", () => this.cancel());
    els.acceptButton.addEventListener("click", () => this.accept());
    els.rejectButton.addEventListener("click", () => this.closeDiff());
    this.showBusy(false);
  }

  start(kind) {
    if (this.job) return;
    const input = kind === "generate" ? this.els.generateInput : this.els.editInput;
    const words = input.value.trim();
    if (!words) {
      this.handlers.status.warn(kind === "generate" ? "Describe the shape to generate first" : "Write the edit instruction first");
      return;
    }
    const message = kind === "generate"
      ? { type: "generate", prompt: words }
      : { type: "edit", text: this.handlers.getText(), instruction: words, name: this.handlers.fileName() };
    const id = this.handlers.send(message);
    if (id === null) {
      this.handlers.status.error(`Cannot ${kind}: not connected to the server`);
      return;
    }
    this.closeDiff();
    this.job = { id, kind };
    this.showBusy(true, kind === "generate" ? "generating…" : "editing…");
  }

  cancel() {
    if (this.job) this.handlers.send({ type: "cancel", id: this.job.id });
  }

  /** Takes the progress / llm / error messages of the running job; returns true if it did. */
  onMessage(msg) {
    if (!this.job || msg.id !== this.job.id) return false;
    if (msg.type === "progress") {
      this.els.progress.textContent = msg.message || "";
      return true;
    }
    const { kind } = this.job;
    this.job = null;
    this.showBusy(false);
    const status = this.handlers.status;
    if (msg.type === "error") {
      status.error(`${kind} failed: ${msg.code}: ${msg.message}`, msg.hint);
    } else if (msg.cancelled) {
      status.info(`${kind} cancelled`);
    } else if (!msg.ok || typeof msg.text !== "string") {
      const diagnostics = msg.diagnostics || [];
      const first = diagnostics[0];
      status.error(`${kind} failed${diagnostics.length ? ` (${countDiagnostics(diagnostics)})` : ""}`, first && `${first.code}: ${first.message}`);
      if (diagnostics.length) status.showDiagnostics(diagnostics);
    } else if (kind === "generate") {
      this.handlers.applyText(msg.text);
      status.ok("Generated a program (Ctrl+Z undoes it)");
    } else {
      this.showDiff(msg);
      status.info("The model proposes an edit: Accept or Reject it above the code");
    }
    return true;
  }

  onDisconnect() {
    if (!this.job) return;
    this.job = null;
    this.showBusy(false);
    this.handlers.status.error("The model job was lost with the connection");
  }

  showDiff(msg) {
    this.proposal = msg.text;
    const changes = Array.isArray(msg.changes) ? msg.changes.length : msg.changes;
    const summary = [msg.kind, changes !== undefined && changes !== null ? `${changes} change${changes === 1 ? "" : "s"}` : ""];
    this.els.diffSummary.textContent = `Proposed edit${summary.some(Boolean) ? ` (${summary.filter(Boolean).join(", ")})` : ""}`;
    const lines = (msg.diff || "").split("\n").map((line) => {
      const span = document.createElement("span");
      span.textContent = `${line}\n`;
      if (line.startsWith("+") && !line.startsWith("+++")) span.className = "diff-add";
      else if (line.startsWith("-") && !line.startsWith("---")) span.className = "diff-del";
      else if (line.startsWith("@@")) span.className = "diff-hunk";
      return span;
    });
    this.els.diffText.replaceChildren(...lines);
    this.els.diffBox.hidden = false;
  }

  accept() {
    if (this.proposal !== null) this.handlers.applyText(this.proposal);
    this.handlers.status.ok("Edit accepted (Ctrl+Z undoes it)");
    this.closeDiff();
  }

  closeDiff() {
    this.proposal = null;
    this.els.diffBox.hidden = true;
    this.els.diffText.replaceChildren();
  }

  showBusy(busy, text = "") {
    this.els.progress.textContent = text;
    this.els.cancelButton.hidden = !busy;
    this.els.generateButton.disabled = busy;
    this.els.editButton.disabled = busy;
  }
}
