// The dashboard's session list: newest first, a page of PAGE_SIZE at a time, each row a link to
// the session's view.

import {api} from './api.js';
import {cell} from './dom.js';

const PAGE_SIZE = 20;

export class SessionList {
  constructor(messages) {
    this.messages = messages;
    this.rows = document.getElementById('sessions');
    this.pageInfo = document.getElementById('page-info');
    this.cursors = [null];  // cursor of each page shown so far; the last is the current page
    this.nextCursor = null;
    document.getElementById('older').addEventListener('click', () => {
      if (!this.nextCursor) return;
      this.cursors.push(this.nextCursor);
      this.load().catch((error) => messages.error(error.message));
    });
    document.getElementById('newer').addEventListener('click', () => {
      if (this.cursors.length > 1) this.cursors.pop();
      this.load().catch((error) => messages.error(error.message));
    });
  }

  async load() {
    const page = await api.listSessions(PAGE_SIZE, this.cursors[this.cursors.length - 1]);
    this.nextCursor = page.next_cursor;
    this.rows.replaceChildren();
    for (const s of page.sessions) this.rows.append(sessionRow(s));
    if (page.sessions.length === 0) {
      const row = document.createElement('tr');
      const td = cell(this.cursors.length > 1 ? 'no more sessions'
                                              : 'no sessions yet: upload one below');
      td.colSpan = 6;
      row.append(td);
      this.rows.append(row);
    }
    document.getElementById('newer').disabled = this.cursors.length <= 1;
    document.getElementById('older').disabled = !this.nextCursor;
    this.pageInfo.textContent = `page ${this.cursors.length}`;
  }

  clear() {
    this.rows.replaceChildren();
  }
}

function sessionRow(s) {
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
  return row;
}
