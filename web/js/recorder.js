// The phone recorder's engine: DeviceMotionEvent readings → canonical samples → one-second
// batches with sequence numbers → a send queue that keeps what failed and retries it in order.

import {api} from './api.js';

const DEG_TO_RAD = Math.PI / 180;

// One devicemotion event as canonical samples. W3C DeviceOrientation: the device frame is x to the
// right of the screen, y to its top, z out of the screen (Android's body frame);
// accelerationIncludingGravity is m/s² (+9.81 on z lying face up); rotationRate is deg/s with
// alpha about z, beta about x and gamma about y. t_ns is the event's time on the page's clock.
export function samplesOf(event) {
  const t_ns = Math.round(event.timeStamp * 1e6);
  const out = {t_ns, accelerometer: null, gyroscope: null};
  const a = event.accelerationIncludingGravity;
  if (a && Number.isFinite(a.x) && Number.isFinite(a.y) && Number.isFinite(a.z)) {
    out.accelerometer = [t_ns, a.x, a.y, a.z];
  }
  const r = event.rotationRate;
  if (r && Number.isFinite(r.alpha) && Number.isFinite(r.beta) && Number.isFinite(r.gamma)) {
    out.gyroscope = [t_ns, r.beta * DEG_TO_RAD, r.gamma * DEG_TO_RAD, r.alpha * DEG_TO_RAD];
  }
  return out;
}

// Collects samples and cuts them into batches; seq counts the batches cut, from 0.
export class Batcher {
  constructor() {
    this.seq = 0;
    this.accelerometer = [];
    this.gyroscope = [];
    this.lastT = {accelerometer: -Infinity, gyroscope: -Infinity};
  }

  add(samples) {
    for (const sensor of ['accelerometer', 'gyroscope']) {
      const sample = samples[sensor];
      // The API wants each sensor's timestamps non-decreasing; a repeated one keeps the first.
      if (!sample || sample[0] <= this.lastT[sensor]) continue;
      this.lastT[sensor] = sample[0];
      this[sensor].push(sample);
    }
  }

  // The batch of everything added since the last cut, or null when nothing was.
  cut() {
    if (this.accelerometer.length === 0 && this.gyroscope.length === 0) return null;
    const batch = {seq: this.seq++, accelerometer: this.accelerometer};
    if (this.gyroscope.length) batch.gyroscope = this.gyroscope;
    this.accelerometer = [];
    this.gyroscope = [];
    return batch;
  }
}

// Sends batches in sequence order, one at a time. A batch that fails for a reason that may pass
// (no network, 5xx, 429) stays at the head of the queue and is retried with a growing pause; one
// the server refuses (4xx) is dropped and reported, since sending it again cannot succeed.
export class Sender {
  constructor(sessionId, {onAck, onState, onRejected}) {
    this.sessionId = sessionId;
    this.queue = [];
    this.sent = 0;
    this.failures = 0;
    this.busy = false;
    this.retryMs = 500;
    this.callbacks = {onAck, onState, onRejected};
  }

  push(batch) {
    this.queue.push(batch);
    this.pump();
  }

  get pending() {
    return this.queue.length;
  }

  async pump() {
    if (this.busy) return;
    this.busy = true;
    while (this.queue.length) {
      const batch = this.queue[0];
      let ack;
      try {
        ack = await api.postBatch(this.sessionId, batch);
      } catch (error) {
        if (!error.retryable) {
          this.queue.shift();
          this.callbacks.onRejected?.(batch, error);
          continue;
        }
        this.failures += 1;
        this.callbacks.onState?.(error);
        await new Promise((resolve) => {
          this.wake = resolve;
          setTimeout(resolve, this.retryMs);
        });
        this.retryMs = Math.min(8000, this.retryMs * 2);
        continue;
      }
      this.queue.shift();
      this.sent += 1;
      this.retryMs = 500;
      this.callbacks.onAck?.(ack);
      this.callbacks.onState?.(null);
    }
    this.busy = false;
    this.callbacks.onState?.(null);
  }

  // Retry now (the network came back).
  retry() {
    this.retryMs = 500;
    this.wake?.();
  }

  // Resolves true once the queue is empty, false after timeoutMs.
  async drain(timeoutMs) {
    const until = performance.now() + timeoutMs;
    while (this.queue.length || this.busy) {
      if (performance.now() > until) return false;
      this.retry();
      await new Promise((resolve) => setTimeout(resolve, 100));
    }
    return true;
  }
}
