// The one WebSocket to the server: JSON messages with ids, binary geometry frames, reconnect with
// backoff (0.5 s doubling to 5 s).
import { token } from "./api.js";

const FIRST_DELAY_MS = 500;
const MAX_DELAY_MS = 5000;

// Answers that settle a request() promise; progress messages and frames do not.
const FINAL_ANSWERS = new Set(["program", "state", "formatted", "diagnostics", "defaults", "llm", "error"]);

export class Connection {
  /**
   * handlers: onOpen(isReconnect), onClose(retryMs), onMessage(msg, receivedAt),
   * onFrame(arrayBuffer, receivedAt)
   */
  constructor(handlers) {
    this.handlers = handlers;
    this.socket = null;
    this.connected = false;
    this.opened = false;
    this.delay = FIRST_DELAY_MS;
    this.nextId = 1;
    this.waiting = new Map(); // id -> {resolve}
  }

  url() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    return `${scheme}://${location.host}/ws?token=${encodeURIComponent(token)}`;
  }

  connect() {
    let socket;
    try {
      socket = new WebSocket(this.url());
    } catch (err) {
      this.scheduleReconnect();
      return;
    }
    socket.binaryType = "arraybuffer";
    this.socket = socket;
    socket.addEventListener("open", () => {
      const isReconnect = this.opened;
      this.opened = true;
      this.connected = true;
      this.delay = FIRST_DELAY_MS;
      this.handlers.onOpen(isReconnect);
    });
    socket.addEventListener("message", (event) => this.receive(event));
    socket.addEventListener("close", () => {
      if (this.socket !== socket) return;
      this.connected = false;
      this.socket = null;
      this.failWaiting();
      this.scheduleReconnect();
    });
    // "error" is always followed by "close", which does the work.
    socket.addEventListener("error", () => {});
  }

  scheduleReconnect() {
    const delay = this.delay;
    this.delay = Math.min(this.delay * 2, MAX_DELAY_MS);
    this.handlers.onClose(delay);
    setTimeout(() => this.connect(), delay);
  }

  receive(event) {
    const receivedAt = performance.now();
    if (typeof event.data !== "string") {
      this.handlers.onFrame(event.data, receivedAt);
      return;
    }
    let msg;
    try {
      msg = JSON.parse(event.data);
    } catch {
      this.handlers.onMessage({ type: "error", code: "protocol", message: "unreadable message from server" }, receivedAt);
      return;
    }
    this.handlers.onMessage(msg, receivedAt);
    const waiter = msg.id !== undefined && this.waiting.get(msg.id);
    if (waiter && FINAL_ANSWERS.has(msg.type)) {
      this.waiting.delete(msg.id);
      waiter.resolve(msg);
    }
  }

  /** Sends a message with a fresh id and returns the id, or null when not connected. */
  send(msg) {
    if (!this.connected || !this.socket) return null;
    const id = msg.id ?? `c${this.nextId++}`;
    this.socket.send(JSON.stringify({ ...msg, id }));
    return id;
  }

  /** Sends a message and resolves with its final answer (an `error` message when disconnected). */
  request(msg) {
    const id = this.send(msg);
    if (id === null) {
      return Promise.resolve({ type: "error", code: "disconnected", message: "not connected to the server" });
    }
    return new Promise((resolve) => this.waiting.set(id, { resolve }));
  }

  failWaiting() {
    for (const { resolve } of this.waiting.values()) {
      resolve({ type: "error", code: "disconnected", message: "the connection to the server was lost" });
    }
    this.waiting.clear();
  }
}
