// A session's live event stream (GET /v1/sessions/ID/events, Server-Sent Events) as the session
// view follows it. A browser's EventSource sends no headers, so the API key cannot go with it:
// each connection opens with a short-lived read ticket in the URL (POST .../events/ticket, sent
// with the key). After an error, once a ticket has expired or the connection broke, the stream is
// opened again with a new ticket from the step after the last one received (`since`).
//
// Every step arrives as it is detected; what costs more (the session, summary and track) is
// refreshed at most once a second after a step, every 5 s without one (a phone standing still
// still sends batches: their counts move), and once more when the session ends.

const MIN_REFRESH_MS = 1000;
const IDLE_REFRESH_MS = 5000;
const RETRY_BASE_MS = 1000;
const RETRY_MAX_MS = 15000;

// The stream's URL: the ticket in the query, never the key.
export function eventsUrl(id, ticket, since, generation = null) {
  const query = new URLSearchParams({since: String(since), ticket});
  if (generation !== null) query.set('generation', String(generation));
  return `/v1/sessions/${encodeURIComponent(id)}/events?${query}`;
}

// Milliseconds to wait before a refresh, so that refreshes start at least `minMs` apart; the last
// one started at `lastMs` (null: none yet).
export function refreshDelayMs(lastMs, nowMs, minMs = MIN_REFRESH_MS) {
  if (lastMs === null) return 0;
  return Math.max(0, Math.min(minMs, lastMs + minMs - nowMs));
}

// The wait before reopening after `failures` failures in a row: 1 s, 2 s, 4 s, … up to 15 s.
export function retryDelayMs(failures) {
  return Math.min(RETRY_MAX_MS, RETRY_BASE_MS * 2 ** Math.max(0, failures - 1));
}

export class LiveStream {
  // handlers: {ticket(): Promise<string>, step(step), reset(fromIndex), refresh(): Promise,
  //            end(): Promise, error(error)}; env (tests): {EventSource, now, setTimeout, clearTimeout}.
  constructor(id, since, handlers, env = globalThis) {
    this.id = id;
    this.next = since;  // the index of the next step wanted
    this.generation = null;  // of the steps received, once the stream has named it
    this.handlers = handlers;
    this.env = {EventSource: env.EventSource, now: env.now ?? (() => Date.now()),
                setTimeout: env.setTimeout.bind(env), clearTimeout: env.clearTimeout.bind(env)};
    this.source = null;
    this.failures = 0;
    this.lastRefreshMs = null;
    this.refreshTimer = null;
    this.refreshing = false;
    this.refreshWanted = false;
    this.idleTimer = null;
    this.openTimer = null;
    this.closed = false;
  }

  async open() {
    if (this.closed) return;
    let ticket;
    try {
      ticket = await this.handlers.ticket();
    } catch (error) {
      if (this.closed) return;
      this.handlers.error(error);
      if (error.retryable !== false) this.retry();
      else this.close();  // no such session, or the key was refused: asking again will not help
      return;
    }
    if (this.closed) return;
    const source = new this.env.EventSource(eventsUrl(this.id, ticket, this.next, this.generation));
    this.source = source;
    source.addEventListener('open', () => {
      this.failures = 0;
    });
    this.armIdleRefresh();
    source.addEventListener('step', (event) => this.onStep(event));
    source.addEventListener('end', () => this.onEnd());
    source.addEventListener('reset', (event) => this.onReset(event));
    source.addEventListener('generation', (event) => this.onGeneration(event));
    // A refused ticket (expired: 401) closes an EventSource for good; a broken connection would be
    // retried by the browser with the same, perhaps expired, ticket. Either way: a new ticket.
    source.onerror = () => {
      if (this.source !== source) return;
      this.dropSource();
      this.retry();
    };
  }

  onStep(event) {
    let step;
    try {
      step = JSON.parse(event.data);
    } catch {
      return;
    }
    if (!Number.isInteger(step?.index) || step.index < this.next) return;  // seen already
    this.next = step.index + 1;
    this.handlers.step(step);
    this.scheduleRefresh();
  }

  // Steps from `from_index` on were recomputed (a gap filled late, a reprocess): the view drops
  // them, and the stream sends them again.
  onReset(event) {
    let reset;
    try {
      reset = JSON.parse(event.data);
    } catch {
      return;
    }
    if (!Number.isInteger(reset?.from_index) || reset.from_index >= this.next) return;
    this.next = reset.from_index;
    if (Number.isInteger(reset.generation)) this.generation = reset.generation;
    this.handlers.reset?.(reset.from_index);
    this.scheduleRefresh();
  }

  // The generation of the steps the stream sends, when it was opened without one.
  onGeneration(event) {
    try {
      const {generation} = JSON.parse(event.data);
      if (Number.isInteger(generation) && this.generation === null) this.generation = generation;
    } catch {
      // not ours: ignored
    }
  }

  // One refresh at a time: one asked for while another runs starts after it (a slow network never
  // queues them up).
  scheduleRefresh() {
    if (this.refreshTimer !== null || this.closed) return;
    if (this.refreshing) {
      this.refreshWanted = true;
      return;
    }
    const delay = refreshDelayMs(this.lastRefreshMs, this.env.now());
    this.refreshTimer = this.env.setTimeout(async () => {
      this.refreshTimer = null;
      if (this.closed) return;
      this.lastRefreshMs = this.env.now();
      this.armIdleRefresh();
      this.refreshing = true;
      try {
        await this.handlers.refresh();
      } catch (error) {
        this.handlers.error(error);
      }
      this.refreshing = false;
      if (this.refreshWanted) {
        this.refreshWanted = false;
        this.scheduleRefresh();
      }
    }, delay);
  }

  // A refresh IDLE_REFRESH_MS after the last one, unless a step brings one sooner.
  armIdleRefresh() {
    this.env.clearTimeout(this.idleTimer);
    if (this.closed) return;
    this.idleTimer = this.env.setTimeout(() => {
      this.idleTimer = null;
      this.scheduleRefresh();
    }, IDLE_REFRESH_MS);
  }

  onEnd() {
    this.close();
    this.handlers.end().catch((error) => this.handlers.error(error));
  }

  retry() {
    if (this.closed) return;
    this.failures += 1;
    this.env.clearTimeout(this.openTimer);
    this.openTimer = this.env.setTimeout(() => this.open(), retryDelayMs(this.failures));
  }

  dropSource() {
    this.source?.close();
    this.source = null;
  }

  close() {
    this.closed = true;
    this.dropSource();
    this.env.clearTimeout(this.refreshTimer);
    this.env.clearTimeout(this.idleTimer);
    this.env.clearTimeout(this.openTimer);
    this.refreshTimer = null;
    this.idleTimer = null;
  }
}
