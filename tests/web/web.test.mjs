// The dashboard's and the recorder's pure functions, in node without a browser (node --test):
// plot scales and labels, DeviceMotion events to samples, batching, heading unwrapping, the live
// view's event stream (tickets, reconnects, refresh timing) over a fake EventSource. The pages
// themselves run in headless Chromium (tests/browser).
import assert from 'node:assert/strict';
import {test} from 'node:test';

import {eventsUrl, LiveStream, refreshDelayMs, retryDelayMs} from '../../web/js/live-stream.js';
import {formatNumber, niceStep, ticks} from '../../web/js/plots.js';
import {Batcher, samplesOf} from '../../web/js/recorder.js';
import {unwrapDeg} from '../../web/js/session-view.js';

test('niceStep picks 1, 2 or 5 times a power of ten near span / count', () => {
  assert.equal(niceStep(10, 5), 2);
  assert.equal(niceStep(7, 5), 1);  // 1.4
  assert.equal(niceStep(20, 5), 5);  // 4
  assert.equal(niceStep(0.03, 5), 0.005);
  assert.equal(niceStep(0), 1);
  assert.equal(niceStep(NaN), 1);
});

test('ticks cover the range on the step, with an exact zero', () => {
  assert.deepEqual(ticks(0, 10), [0, 2, 4, 6, 8, 10]);
  const around = ticks(-0.3, 0.3);
  assert.ok(around.includes(0));
  assert.ok(around.every((v) => v >= -0.3 && v <= 0.3 + 1e-12), String(around));
});

test('formatNumber shows the decimals the step needs and a true minus sign', () => {
  assert.equal(formatNumber(-1.5, 0.5), '−1.5');
  assert.equal(formatNumber(12, 2), '12');
  assert.equal(formatNumber(0.125, 0.005), '0.125');
});

test('samplesOf maps a devicemotion event to canonical samples', () => {
  const event = {
    timeStamp: 12.5,
    accelerationIncludingGravity: {x: 0.1, y: 0.2, z: 9.8},
    rotationRate: {alpha: 90, beta: 180, gamma: -90},  // deg/s about z, x, y
  };
  const samples = samplesOf(event);
  assert.equal(samples.t_ns, 12_500_000);
  assert.deepEqual(samples.accelerometer, [12_500_000, 0.1, 0.2, 9.8]);
  assert.deepEqual(samples.gyroscope, [12_500_000, Math.PI, -Math.PI / 2, Math.PI / 2]);
  const partial = samplesOf({timeStamp: 1, accelerationIncludingGravity: {x: NaN, y: 0, z: 0}});
  assert.equal(partial.accelerometer, null);
  assert.equal(partial.gyroscope, null);
});

test('Batcher cuts numbered batches and drops timestamps that do not advance', () => {
  const batcher = new Batcher();
  assert.equal(batcher.cut(), null);
  batcher.add({accelerometer: [10, 0, 0, 9.8], gyroscope: null});
  batcher.add({accelerometer: [10, 1, 1, 1], gyroscope: null});  // repeated time: first kept
  batcher.add({accelerometer: [5, 1, 1, 1], gyroscope: [5, 0, 0, 0.1]});  // accelerometer back
  const first = batcher.cut();
  assert.deepEqual(first, {seq: 0, accelerometer: [[10, 0, 0, 9.8]], gyroscope: [[5, 0, 0, 0.1]]});
  batcher.add({accelerometer: [20, 0, 0, 9.8], gyroscope: null});
  const second = batcher.cut();
  assert.equal(second.seq, 1);
  assert.equal('gyroscope' in second, false);  // no empty sensor arrays
  assert.equal(batcher.cut(), null);
});

test('unwrapDeg turns through ±180° without a jump', () => {
  const degrees = unwrapDeg([3.0, -3.0, -2.9]);
  assert.ok(Math.abs(degrees[0] - (3.0 * 180) / Math.PI) < 1e-9);
  assert.ok(Math.abs(degrees[1] - ((2 * Math.PI - 3.0) * 180) / Math.PI) < 1e-9, String(degrees));
  assert.ok(degrees[2] > degrees[1]);
  assert.deepEqual(unwrapDeg([]), []);
});

test('eventsUrl carries the ticket and since, escaped, and no key', () => {
  assert.equal(eventsUrl('walk 1', 'ab12', 7), '/v1/sessions/walk%201/events?since=7&ticket=ab12');
});

test('refreshDelayMs starts refreshes at least a second apart', () => {
  assert.equal(refreshDelayMs(null, 5000), 0);
  assert.equal(refreshDelayMs(5000, 5200), 800);
  assert.equal(refreshDelayMs(5000, 6000), 0);
  assert.equal(refreshDelayMs(5000, 9000), 0);
  assert.equal(refreshDelayMs(5000, 4000), 1000);  // a clock that went back: never beyond a second
  assert.equal(refreshDelayMs(5000, 5500, 250), 0);
});

test('retryDelayMs backs off from 1 s to 15 s', () => {
  assert.deepEqual([1, 2, 3, 4, 5, 6, 50].map(retryDelayMs),
                   [1000, 2000, 4000, 8000, 15000, 15000, 15000]);
  assert.equal(retryDelayMs(0), 1000);
});

// A LiveStream over a fake EventSource and a clock the test moves.
function liveHarness({tickets = ['t1', 't2', 't3', 't4'], refreshMs = 0} = {}) {
  const h = {sources: [], steps: [], refreshes: 0, ends: 0, errors: [], timers: [], nowMs: 0,
             running: 0, mostRunning: 0};
  class FakeEventSource {
    constructor(url) {
      this.url = url;
      this.listeners = {};
      this.closed = false;
      h.sources.push(this);
    }
    addEventListener(type, listener) { (this.listeners[type] ??= []).push(listener); }
    emit(type, data) { for (const l of this.listeners[type] ?? []) l({data}); }
    fail() { this.onerror?.({}); }
    close() { this.closed = true; }
  }
  const env = {
    EventSource: FakeEventSource, now: () => h.nowMs,
    setTimeout: (fn, ms) => { const t = {fn, at: h.nowMs + ms}; h.timers.push(t); return t; },
    clearTimeout: (t) => { h.timers = h.timers.filter((x) => x !== t); },
  };
  h.advance = async (ms) => {
    const until = h.nowMs + ms;
    for (;;) {
      h.timers.sort((a, b) => a.at - b.at);
      const due = h.timers[0];
      if (!due || due.at > until) break;
      h.timers.shift();
      h.nowMs = due.at;
      due.fn();  // not awaited: a timer's task may wait for a later timer (a slow refresh)
      await new Promise((resolve) => setImmediate(resolve));
    }
    h.nowMs = until;
  };
  const queue = [...tickets];
  h.live = new LiveStream('walk', 3, {
    ticket: async () => {
      const next = queue.shift();
      if (next instanceof Error) throw next;
      return next;
    },
    step: (step) => h.steps.push(step.index),
    reset: (fromIndex) => { h.steps = h.steps.filter((index) => index < fromIndex); },
    refresh: async () => {
      h.refreshes += 1;
      h.running += 1;
      h.mostRunning = Math.max(h.mostRunning, h.running);
      if (refreshMs > 0) await new Promise((resolve) => env.setTimeout(resolve, refreshMs));
      h.running -= 1;
    },
    end: async () => { h.ends += 1; },
    error: (error) => h.errors.push(error.message),
  }, env);
  h.step = (index) => h.sources.at(-1).emit('step', JSON.stringify({index, t_ns: index}));
  return h;
}

test('LiveStream appends steps and refreshes at most once a second', async () => {
  const h = liveHarness();
  await h.live.open();
  assert.equal(h.sources[0].url, '/v1/sessions/walk/events?since=3&ticket=t1');
  h.step(3);
  await h.advance(0);
  assert.equal(h.refreshes, 1);  // the first at once
  for (let i = 4; i < 13; ++i) {  // nine steps in 900 ms
    h.step(i);
    await h.advance(100);
  }
  h.step(13);
  h.step(3);  // a repeat is ignored
  assert.deepEqual(h.steps, [3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]);
  assert.equal(h.refreshes, 1);
  await h.advance(99);
  assert.equal(h.refreshes, 1);
  await h.advance(1);
  assert.equal(h.refreshes, 2);  // one more, a second after the first
  await h.advance(4999);
  assert.equal(h.refreshes, 2);  // no step for 5 s: nothing fetched yet
  await h.advance(1);
  assert.equal(h.refreshes, 3);  // then one, for the batches of a phone standing still
  await h.advance(5000);
  assert.equal(h.refreshes, 4);
});

test('LiveStream drops the steps a reset names, takes them again, and reopens at its generation',
     async () => {
  const h = liveHarness();
  await h.live.open();
  h.sources[0].emit('generation', JSON.stringify({generation: 1}));
  for (let i = 3; i < 8; ++i) h.step(i);
  h.sources[0].fail();  // a reconnect names the generation of the steps it has
  await h.advance(1000);
  assert.equal(h.sources[1].url, '/v1/sessions/walk/events?since=8&ticket=t2&generation=1');
  h.sources[1].emit('reset', JSON.stringify({from_index: 5, generation: 2}));
  assert.deepEqual(h.steps, [3, 4]);
  h.step(5);  // the recomputed steps, sent again
  h.step(6);
  assert.deepEqual(h.steps, [3, 4, 5, 6]);
  h.sources[1].emit('reset', JSON.stringify({from_index: 9, generation: 3}));  // nothing we have
  assert.deepEqual(h.steps, [3, 4, 5, 6]);
  h.sources[1].fail();
  await h.advance(2000);
  assert.equal(h.sources[2].url, '/v1/sessions/walk/events?since=7&ticket=t3&generation=2');
});

test('LiveStream runs one refresh at a time when they take longer than a second', async () => {
  const h = liveHarness({refreshMs: 3000});
  await h.live.open();
  for (let i = 3; i < 103; ++i) {  // a step every 100 ms for 10 s, each refresh taking 3 s
    h.step(i);
    await h.advance(100);
  }
  assert.equal(h.mostRunning, 1);
  assert.ok(h.refreshes >= 3 && h.refreshes <= 4, `${h.refreshes} refreshes in 10 s`);
});

test('LiveStream reopens with a new ticket from the next step after an error', async () => {
  const h = liveHarness();
  await h.live.open();
  h.sources[0].emit('open');
  h.step(3);
  h.step(4);
  h.sources[0].fail();  // e.g. the browser's reconnect refused: the ticket expired
  assert.equal(h.sources[0].closed, true);
  await h.advance(999);
  assert.equal(h.sources.length, 1);
  await h.advance(1);
  assert.equal(h.sources.length, 2);
  assert.equal(h.sources[1].url, '/v1/sessions/walk/events?since=5&ticket=t2');
  h.sources[1].fail();  // failing again waits longer
  await h.advance(1999);
  assert.equal(h.sources.length, 2);
  await h.advance(1);
  assert.equal(h.sources[2].url, '/v1/sessions/walk/events?since=5&ticket=t3');
  h.sources[1].fail();  // an old source's late error changes nothing
  await h.advance(10000);
  assert.equal(h.sources.length, 3);
});

test('LiveStream ends with a final refresh and closes; close() stops everything', async () => {
  const h = liveHarness();
  await h.live.open();
  h.step(3);
  h.sources[0].emit('end', '{}');
  assert.equal(h.ends, 1);
  assert.equal(h.sources[0].closed, true);
  await h.advance(10000);
  assert.equal(h.refreshes, 0);  // the pending refresh gave way to the final one
  assert.equal(h.sources.length, 1);

  const closed = liveHarness();
  await closed.live.open();
  closed.step(3);
  closed.live.close();
  assert.equal(closed.sources[0].closed, true);
  await closed.advance(10000);
  assert.equal(closed.refreshes, 0);
  assert.equal(closed.sources.length, 1);
});

test('LiveStream retries a failed ticket request, and stops when retrying cannot help', async () => {
  const unavailable = Object.assign(new Error('Service Unavailable'), {retryable: true});
  const gone = Object.assign(new Error('Not Found'), {retryable: false});
  const h = liveHarness({tickets: [unavailable, 't2']});
  await h.live.open();
  assert.deepEqual(h.errors, ['Service Unavailable']);
  assert.equal(h.sources.length, 0);
  await h.advance(1000);
  assert.equal(h.sources[0].url, '/v1/sessions/walk/events?since=3&ticket=t2');

  const g = liveHarness({tickets: [gone, 't2']});
  await g.live.open();
  await g.advance(60000);
  assert.deepEqual(g.errors, ['Not Found']);
  assert.equal(g.sources.length, 0);
});
