// Files: the session, loading and saving the open file, drafts of unsaved work in localStorage (a
// page reload never loses it), export downloads, and the notice bar for a file changed on disk.
import { attachmentName, request, requestJson } from "./api.js";

// Keys carry the server's workspace id: localStorage is shared by every `pcgc serve` on this
// origin, and another folder's table.pcg is not this one's.
let workspace = "";
const draftKey = (name) => `pcgc:draft:${workspace}:${name}`;
const lastFileKey = () => `pcgc:last-file:${workspace}`;

/** Drafts and the last file are kept per workspace (the id /api/session gives). */
export function useWorkspace(id) {
  workspace = typeof id === "string" ? id : "";
}

export function loadSession() {
  return requestJson("/api/session");
}

export class FileStore {
  constructor() {
    this.name = null;
    this.savedText = ""; // the text on disk as last read or written
    this.mtime = null;
    this.exists = false;
  }

  fetch(name) {
    return requestJson(`/api/file?name=${encodeURIComponent(name)}`);
  }

  /**
   * Opens a file: {text, values, restored}. `restored` says the text is this browser's unsaved draft,
   * not the file on disk.
   */
  async open(name) {
    const file = await this.fetch(name);
    this.markSaved(file, name);
    storageSet(lastFileKey(), this.name);
    const draft = readDraft(this.name);
    if (!draft || typeof draft.text !== "string") return { text: this.savedText, values: {}, restored: false };
    // The draft was made on top of `base`, the file as it then was. Unsaved edits are restored even
    // if the file changed since (the notice offers the disk's); slider values only if it did not.
    const sameBase = draft.base === this.savedText;
    if (draft.text !== draft.base && draft.text !== this.savedText) {
      return { text: draft.text, values: draft.values || {}, restored: true, changedOnDisk: !sameBase };
    }
    return { text: this.savedText, values: sameBase ? draft.values || {} : {}, restored: false };
  }

  /** Writes `text` (already formatted) to the file; resolves to the server's {name, text, mtime}. */
  async save(text) {
    const saved = await requestJson(`/api/file?name=${encodeURIComponent(this.name)}`, {
      method: "PUT",
      json: { text, format: false },
    });
    this.markSaved({ ...saved, text: saved.text ?? text, exists: true }, this.name);
    return saved;
  }

  markSaved(file, name) {
    this.name = file.name || name;
    this.savedText = file.text ?? "";
    this.mtime = file.mtime ?? null;
    this.exists = file.exists !== false;
  }

  isDirty(text) {
    return this.name !== null && text !== this.savedText;
  }

  saveDraft(text, values) {
    if (this.name !== null) storageSet(draftKey(this.name), JSON.stringify({ text, values, base: this.savedText }));
  }
}

/** The file the page had open last time, if the session still lists it. */
export function lastOpenedFile(files) {
  const last = storageGet(lastFileKey());
  return files.includes(last) ? last : files[0];
}

/** POST /api/export and download the answer under the name its Content-Disposition gives. */
export async function exportProgram({ text, values, target, name }) {
  const response = await request("/api/export", { method: "POST", json: { text, values, target: target.name, name } });
  const stem = (name || "program").replace(/\.pcg$/, "");
  const ext = !target.ext || target.ext.startsWith(".") ? target.ext || "" : `.${target.ext}`;
  const fileName = attachmentName(response.headers.get("Content-Disposition"), `${stem}${ext}`);
  const url = URL.createObjectURL(await response.blob());
  const link = document.createElement("a");
  link.href = url;
  link.download = fileName;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
  return fileName;
}

/** A bar above the editor with a message and buttons (file changed on disk, draft restored). */
export class NoticeBar {
  constructor(element) {
    this.element = element;
  }

  /** actions: [{label, run}]; any button also closes the bar. */
  show(message, actions) {
    const text = document.createElement("span");
    text.textContent = message;
    const buttons = actions.map(({ label, run }) => {
      const button = document.createElement("button");
      button.type = "button";
      button.textContent = label;
      button.addEventListener("click", () => {
        this.hide();
        run();
      });
      return button;
    });
    this.element.replaceChildren(text, ...buttons);
    this.element.hidden = false;
  }

  hide() {
    this.element.hidden = true;
    this.element.replaceChildren();
  }
}

function readDraft(name) {
  try {
    return JSON.parse(storageGet(draftKey(name)) || "null");
  } catch {
    return null;
  }
}

// localStorage can be disabled or full: drafts are a convenience, never an error.
function storageGet(key) {
  try {
    return window.localStorage.getItem(key);
  } catch {
    return null;
  }
}

function storageSet(key, value) {
  try {
    window.localStorage.setItem(key, value);
  } catch {
    // ignored: see above
  }
}
