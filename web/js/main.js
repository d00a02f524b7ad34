// The dashboard: the API key, the session list and the upload form (session-list.js,
// upload-form.js), and one session's view at #/session/ID (session-view.js).

import {apiKey, setApiKey} from './api.js';
import {messageLine} from './dom.js';
import {SessionList} from './session-list.js';
import {SessionView} from './session-view.js';
import {wireUploadForm} from './upload-form.js';

const messages = messageLine(document.getElementById('message'));
const list = new SessionList(messages);
let view = null;
let carriedMessage = '';  // shown again after the navigation that follows an upload

// --- API key -------------------------------------------------------------------------------------

const keyInput = document.getElementById('key-input');
const keyState = document.getElementById('key-state');
function showKeyState() {
  keyState.textContent = apiKey() ? 'API key set' : 'no API key';
}
document.getElementById('key-form').addEventListener('submit', (event) => {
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

wireUploadForm(document.getElementById('upload'), messages, (id, message) => {
  carriedMessage = message;
  messages.info(message);
  location.hash = `#/session/${encodeURIComponent(id)}`;
});

// --- routing -------------------------------------------------------------------------------------

async function route() {
  view?.stop();
  view = null;
  const match = location.hash.match(/^#\/session\/(.+)$/);
  const listSection = document.getElementById('list');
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
    await list.load();
  } catch (error) {
    list.clear();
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
