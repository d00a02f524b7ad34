// The dashboard's and the recorder's pure functions, in node without a browser (node --test):
// plot scales and labels, DeviceMotion events to samples, batching, heading unwrapping. The pages
// themselves run in headless Chromium (tests/browser).
import assert from 'node:assert/strict';
import {test} from 'node:test';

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
