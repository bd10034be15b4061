// The live slider loop: at most ONE `set` in flight. While one is out, later changes are merged into
// one pending set (newest value per name) that goes as soon as the answer frame arrives, so a fast
// drag never queues stale work.

// A set whose answer never came (a lost frame) stops blocking after this long.
const STALE_MS = 3000;

export class SetPipeline {
  /** send(message) returns the message id, or null when it could not be sent. */
  constructor(send) {
    this.send = send;
    this.inFlight = null; // {id, input, sent}
    this.pending = null; // {values, input}
  }

  /** Queues changed values; `input` is the performance.now() of the input event that made them. */
  queue(values, input) {
    this.pending = { values: { ...(this.pending ? this.pending.values : {}), ...values }, input };
    if (this.inFlight && performance.now() - this.inFlight.sent > STALE_MS) this.inFlight = null;
    this.flush();
  }

  flush() {
    if (this.inFlight || !this.pending) return;
    const { values, input } = this.pending;
    const id = this.send({ type: "set", values });
    if (id === null) return; // not connected: the compile on reconnect carries the values
    this.pending = null;
    this.inFlight = { id, input, sent: performance.now() };
  }

  /** The frame for `id` arrived: returns its {id, input, sent} (null if not ours) and sends the next. */
  answered(id) {
    if (!this.inFlight || this.inFlight.id !== id) return null;
    const done = this.inFlight;
    this.inFlight = null;
    this.flush();
    return done;
  }

  /** The set `id` was refused (no frame follows): stop waiting for it. */
  refused(id) {
    if (this.inFlight && this.inFlight.id === id) {
      this.inFlight = null;
      this.flush();
    }
  }

  /** Names whose newest value has not been sent yet. */
  pendingNames() {
    return this.pending ? Object.keys(this.pending.values) : [];
  }

  /** Forgets values not sent yet (the page is about to compile with other values). */
  dropPending() {
    this.pending = null;
  }

  reset() {
    this.inFlight = null;
    this.pending = null;
  }
}
