// The dashboard: the session list (newest first, paginated), the upload form, the API key, and
// one session's view at #/session/ID.

import {api, apiKey, setApiKey} from './api.js';
import {SessionView} from './session-view.js';

const PAGE_SIZE = 20;
const main = document.getElementById('main');
const messageBox = document.getElementById('message');
let view = null;
let carriedMessage = '';  // shown again after the navigation that follows an upload

const messages = {
  error(text) {
    messageBox.className = 'message error';
    messageBox.textContent = text;
  },
  info(text) {
    messageBox.className = 'message info';
    messageBox.textContent = text;
  },
  clear() {
    messageBox.textContent = '';
  },
};

function cell(value, className = '') {
  const td = document.createElement('td');
  td.textContent = value;
  if (className) td.className = className;
  return td;
}

// --- API key -------------------------------------------------------------------------------------

const keyForm = document.getElementById('key-form');
const keyInput = document.getElementById('key-input');
const keyState = document.getElementById('key-state');
function showKeyState() {
  keyState.textContent = apiKey() ? 'API key set' : 'no API key';
}
keyForm.addEventListener('submit', (event) => {
  event.preventDefault();
  setApiKey(keyInput.value.trim());
  keyInput.value = '';
  showKeyState();
  document.getElementById('key-details').open = false;
  messages.clear();
  route();
});
document.getElementById('key-clear').addEventListener('click', () => {
  setApiKey('');
  showKeyState();
  messages.clear();
  route();
});
showKeyState();

// --- session list --------------------------------------------------------------------------------

const listSection = document.getElementById('list');
const rows = document.getElementById('sessions');
const pageInfo = document.getElementById('page-info');
const cursors = [null];  // cursor of each page shown so far; the last is the current page
let nextCursor = null;

async function loadPage() {
  const page = await api.listSessions(PAGE_SIZE, cursors[cursors.length - 1]);
  nextCursor = page.next_cursor;
  rows.replaceChildren();
  for (const s of page.sessions) {
    const row = document.createElement('tr');
    row.className = 'clickable';
    row.dataset.id = s.id;
    const name = document.createElement('td');
    const link = document.createElement('a');
    link.href = `#/session/${encodeURIComponent(s.id)}`;
    link.textContent = s.name || s.id;
    name.append(link);
    row.append(name, cell(s.device_id || '–', 'hide-narrow'),
               cell(new Date(s.created_at_ms).toLocaleString(), 'hide-narrow'),
               cell(String(s.summary.steps), 'num'), cell(s.summary.distance_m.toFixed(1), 'num'),
               cell(s.status));
    row.addEventListener('click', (event) => {
      if (event.target.tagName !== 'A') location.hash = link.getAttribute('href');
    });
    rows.append(row);
  }
  if (page.sessions.length === 0) {
    const row = document.createElement('tr');
    const td = cell(cursors.length > 1 ? 'no more sessions' : 'no sessions yet: upload one below');
    td.colSpan = 6;
    row.append(td);
    rows.append(row);
  }
  document.getElementById('newer').disabled = cursors.length <= 1;
  document.getElementById('older').disabled = !nextCursor;
  pageInfo.textContent = `page ${cursors.length}`;
}

document.getElementById('older').addEventListener('click', () => {
  if (!nextCursor) return;
  cursors.push(nextCursor);
  loadPage().catch((error) => messages.error(error.message));
});
document.getElementById('newer').addEventListener('click', () => {
  if (cursors.length > 1) cursors.pop();
  loadPage().catch((error) => messages.error(error.message));
});

// --- upload --------------------------------------------------------------------------------------

const uploadForm = document.getElementById('upload');
uploadForm.addEventListener('submit', async (event) => {
  event.preventDefault();
  const data = new FormData(uploadForm);
  const chosen = (name) => {
    const file = data.get(name);
    return file instanceof File && file.size > 0 ? file : null;
  };
  const single = chosen('recording');
  const accel = single ?? chosen('accelerometer');
  const gyro = single ? null : chosen('gyroscope');
  const hasGyro = single !== null || gyro !== null;  // other formats say themselves
  if (!accel) {
    messages.error('Choose an accelerometer file (t,x,y,z CSV), or one recording file.');
    return;
  }
  const settings = {mode: data.get('mode'), gyroscope: hasGyro};
  const stepLength = Number(data.get('step_length_m'));
  if (data.get('step_length_m') !== '' && Number.isFinite(stepLength)) {
    settings.step_length_m = stepLength;
  }
  if (data.get('calibration')) settings.calibration = {preset: data.get('calibration')};
  const query = new URLSearchParams();
  for (const name of single ? ['format'] : ['columns', 'time_unit', 'skip_lines']) {
    if (data.get(name)) query.set(name, data.get(name));
  }
  const button = uploadForm.querySelector('button[type=submit]');
  button.disabled = true;
  messages.info(`Uploading ${accel.name}${gyro ? ` and ${gyro.name}` : ''}…`);
  let id = null;
  try {
    const body = {name: data.get('name') || accel.name, settings};
    if (data.get('device_id')) body.device_id = data.get('device_id');
    id = (await api.createSession(body)).id;
    const files = new FormData();
    if (single) {
      files.append('recording', single, single.name);
    } else {
      files.append('accelerometer', accel, accel.name);
      if (gyro) files.append('gyroscope', gyro, gyro.name);
    }
    const result = await api.uploadRecording(id, files, query.size ? `?${query}` : '');
    carriedMessage = `Processed ${accel.name}: ${result.summary.steps} steps, ` +
                     `${result.summary.distance_m.toFixed(2)} m`;
    messages.info(carriedMessage);
    location.hash = `#/session/${encodeURIComponent(id)}`;
  } catch (error) {
    messages.error(`Upload failed: ${error.message}`);
    if (id) api.deleteSession(id).catch(() => {});  // no empty session left behind
  } finally {
    button.disabled = false;
  }
});

// --- routing -------------------------------------------------------------------------------------

async function route() {
  view?.stop();
  view = null;
  const match = location.hash.match(/^#\/session\/(.+)$/);
  const sessionRoot = document.getElementById('session');
  if (match) {
    listSection.hidden = true;
    sessionRoot.hidden = false;
    view = new SessionView(sessionRoot, decodeURIComponent(match[1]), messages);
    try {
      await view.start();
    } catch (error) {
      messages.error(error.message);
    }
    return;
  }
  sessionRoot.hidden = true;
  sessionRoot.replaceChildren();
  listSection.hidden = false;
  try {
    await loadPage();
  } catch (error) {
    rows.replaceChildren();
    messages.error(error.message);
  }
}

window.addEventListener('hashchange', () => {
  messages.clear();
  if (carriedMessage) messages.info(carriedMessage);
  carriedMessage = '';
  route();
});
route();
