// /record: turns the phone's browser into a sensor streaming to a new session.

import {api, apiKey, setApiKey} from './api.js';
import {messageLine} from './dom.js';
import {Batcher, samplesOf, Sender} from './recorder.js';

const BATCH_MS = 1000;
const $ = (id) => document.getElementById(id);
const ui = {
  start: $('start'), stop: $('stop'), state: $('state'), steps: $('steps'), distance: $('distance'),
  sent: $('sent'), queued: $('queued'), rate: $('rate'), session: $('session'), wake: $('wake'),
  message: $('message'), mode: $('mode'), stepLength: $('step-length'), key: $('api-key'),
};

let recording = null;  // {id, batcher, sender, timer, cut: [], events, firstEventMs, wakeLock}

const messages = messageLine(ui.message);
function setState(text) {
  ui.state.textContent = text;
}

function deviceId() {
  let id = localStorage.getItem('pedonav.device_id');
  if (!id) {
    id = `browser-${crypto.getRandomValues(new Uint32Array(2)).join('')}`;
    localStorage.setItem('pedonav.device_id', id);
  }
  return id;
}

function newSessionId() {
  const random = crypto.getRandomValues(new Uint32Array(1))[0].toString(36);
  return `phone-${Date.now().toString(36)}-${random}`;
}

ui.key.value = apiKey();
ui.key.addEventListener('change', () => setApiKey(ui.key.value.trim()));

async function keepAwake() {
  if (!('wakeLock' in navigator)) {
    ui.wake.textContent = 'no Wake Lock API: keep the screen on yourself';
    return;
  }
  try {
    recording.wakeLock = await navigator.wakeLock.request('screen');
    ui.wake.textContent = 'kept awake';
    recording.wakeLock.addEventListener('release', () => {
      ui.wake.textContent = 'may sleep';
    });
  } catch (error) {
    ui.wake.textContent = `not kept awake (${error.message})`;
  }
}
document.addEventListener('visibilitychange', () => {
  // The lock is released when the page is hidden; take it again when it is back.
  if (recording && !recording.stopping && document.visibilityState === 'visible') keepAwake();
});
window.addEventListener('online', () => recording?.sender?.retry());

function onAck(ack) {
  if (!ack.duplicate) {
    ui.steps.textContent = String(ack.steps);
    ui.distance.textContent = ack.distance_m.toFixed(1);
  }
  ui.sent.textContent = String(recording.sender.sent);
}

function onSendState(error) {
  const sender = recording.sender;
  ui.queued.textContent = String(sender.pending);
  if (error) {
    setState(`sending failed, retrying (${sender.pending} waiting)`);
    messages.error(error.message);
  } else if (!recording.stopping) {
    setState('recording');
    if (ui.message.classList.contains('error')) ui.message.textContent = '';
  }
}

// The session is made on the first reading, when we know whether there is a gyroscope. PUT with
// our own id is idempotent, so a retried creation cannot make two.
async function createSession(hasGyroscope) {
  const settings = {mode: ui.mode.value, gyroscope: hasGyroscope};
  const stepLength = Number(ui.stepLength.value);
  if (ui.stepLength.value !== '' && Number.isFinite(stepLength)) {
    settings.step_length_m = stepLength;
  }
  const body = {name: `phone ${new Date().toLocaleString()}`, device_id: deviceId(), settings};
  for (let pause = 500; ; pause = Math.min(8000, pause * 2)) {
    try {
      await api.putSession(recording.id, body);
      return;
    } catch (error) {
      if (!error.retryable) throw error;
      messages.error(`${error.message}; retrying`);
      await new Promise((resolve) => setTimeout(resolve, pause));
    }
  }
}

function onMotion(event) {
  const samples = samplesOf(event);
  if (!samples.accelerometer) return;
  recording.events += 1;
  recording.firstEventMs ??= event.timeStamp;
  recording.lastEventMs = event.timeStamp;
  recording.batcher.add(samples);
  if (recording.events === 1) {
    setState('creating the session');
    createSession(samples.gyroscope !== null).then(() => {
      recording.sender = new Sender(recording.id, {
        onAck, onState: onSendState,
        onRejected: (batch, error) =>
          messages.error(`batch ${batch.seq} refused: ${error.message}`),
      });
      for (const batch of recording.cut.splice(0)) recording.sender.push(batch);
      ui.session.replaceChildren(link(recording.id));
      setState('recording');
    }).catch((error) => {
      messages.error(`Could not create the session: ${error.message}`);
      stopListening();
      reset();
    });
  }
}

function link(id) {
  const a = document.createElement('a');
  a.href = `index.html#/session/${encodeURIComponent(id)}`;
  a.textContent = id;
  return a;
}

function cutBatch() {
  const batch = recording.batcher.cut();
  if (batch) {
    if (recording.sender) recording.sender.push(batch);
    else recording.cut.push(batch);
  }
  ui.queued.textContent = String((recording.sender?.pending ?? 0) + recording.cut.length);
  const seconds = (recording.lastEventMs - recording.firstEventMs) / 1000;
  if (seconds > 0) ui.rate.textContent = `${((recording.events - 1) / seconds).toFixed(0)} Hz`;
}

function stopListening() {
  window.removeEventListener('devicemotion', onMotion);
  clearInterval(recording.timer);
}

function reset() {
  recording?.wakeLock?.release().catch(() => {});
  recording = null;
  ui.start.disabled = false;
  ui.stop.disabled = true;
}

ui.start.addEventListener('click', async () => {
  ui.message.textContent = '';
  if (typeof DeviceMotionEvent === 'undefined') {
    messages.error('This browser gives no motion sensors to web pages.');
    return;
  }
  if (!window.isSecureContext) {
    messages.error(
        'Motion sensors need a secure page: open this page over https (see the README).');
  }
  // iOS asks the user, and only from a tap.
  if (typeof DeviceMotionEvent.requestPermission === 'function') {
    try {
      const answer = await DeviceMotionEvent.requestPermission();
      if (answer !== 'granted') {
        messages.error('Motion sensors were not allowed; allow them in the browser settings.');
        return;
      }
    } catch (error) {
      messages.error(`Motion sensors: ${error.message}`);
      return;
    }
  }
  recording = {id: newSessionId(), batcher: new Batcher(), sender: null, cut: [], events: 0,
               firstEventMs: null, lastEventMs: null, stopping: false, wakeLock: null};
  ui.start.disabled = true;
  ui.stop.disabled = false;
  ui.steps.textContent = '0';
  ui.distance.textContent = '0.0';
  ui.sent.textContent = '0';
  setState('waiting for the sensors');
  window.addEventListener('devicemotion', onMotion);
  recording.timer = setInterval(cutBatch, BATCH_MS);
  keepAwake();
  setTimeout(() => {
    if (recording && recording.events === 0) {
      messages.error('No motion readings arrive: this device or browser gives pages no accelerometer.');
    }
  }, 3000);
});

ui.stop.addEventListener('click', async () => {
  if (!recording) return;
  if (!recording.stopping) {
    recording.stopping = true;
    stopListening();
    cutBatch();
  }
  if (!recording.sender) {  // nothing ever arrived, or the session is still being created
    setState(recording.events ? 'creating the session' : 'stopped');
    if (!recording.events) reset();
    return;
  }
  ui.stop.disabled = true;
  setState(`sending the last ${recording.sender.pending} batches`);
  if (!(await recording.sender.drain(20000))) {
    setState(`${recording.sender.pending} batches not sent yet`);
    messages.error('The server cannot be reached; tap Stop again to retry sending and ending.');
    ui.stop.disabled = false;
    return;
  }
  try {
    const ended = await api.end(recording.id);
    ui.steps.textContent = String(ended.summary.steps);
    ui.distance.textContent = ended.summary.distance_m.toFixed(1);
    setState('ended');
    const id = recording.id;
    messages.info(`Session ended: ${ended.summary.steps} steps, ` +
             `${ended.summary.distance_m.toFixed(1)} m.`);
    ui.message.append(' ', link(id));
    reset();
  } catch (error) {
    messages.error(`Could not end the session: ${error.message}; tap Stop again.`);
    ui.stop.disabled = false;
  }
});
