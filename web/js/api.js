// The pedonav HTTP API from the browser: JSON requests with the API key (if one is set) as
// `Authorization: Bearer KEY`, and RFC 9457 problem+json errors turned into readable messages.

const KEY_STORAGE = 'pedonav.api_key';

export function apiKey() {
  try {
    return localStorage.getItem(KEY_STORAGE) || '';
  } catch {
    return '';  // storage disabled (private mode): no key
  }
}

export function setApiKey(key) {
  if (key) localStorage.setItem(KEY_STORAGE, key);
  else localStorage.removeItem(KEY_STORAGE);
}

// An error from the API or the network. `status` is 0 when no answer came back.
export class ApiError extends Error {
  constructor(status, title, detail, pointer = '') {
    const where = pointer ? ` (at ${pointer})` : '';
    super(detail ? `${title}: ${detail}${where}` : title);
    this.status = status;
    this.title = title;
    this.detail = detail;
    this.pointer = pointer;
  }
  // True when sending the same request again later may succeed.
  get retryable() {
    return this.status === 0 || this.status === 429 || this.status >= 500;
  }
}

async function problemOf(response) {
  const type = response.headers.get('content-type') || '';
  const text = await response.text();
  if (type.includes('json')) {
    try {
      const problem = JSON.parse(text);
      const hint = response.status === 401 ? ' (enter it under “API key”)' : '';
      return new ApiError(response.status, problem.title || response.statusText,
                          (problem.detail || '') + hint, problem.pointer || '');
    } catch {
      // fall through: a body that is not the JSON it claims
    }
  }
  return new ApiError(response.status, `HTTP ${response.status} ${response.statusText}`.trim(),
                      text.slice(0, 200));
}

// Sends a request; returns the parsed JSON (or the Response when `raw`), throws ApiError.
export async function request(path, {method = 'GET', json, body, headers = {}, raw = false,
                                     signal} = {}) {
  const all = {...headers};
  const key = apiKey();
  if (key) all.Authorization = `Bearer ${key}`;
  if (json !== undefined) {
    all['Content-Type'] = 'application/json';
    body = JSON.stringify(json);
  }
  let response;
  try {
    response = await fetch(path, {method, headers: all, body, signal});
  } catch (error) {
    if (error.name === 'AbortError') throw error;
    throw new ApiError(0, 'Network error', `${method} ${path} got no answer (${error.message})`);
  }
  if (!response.ok) throw await problemOf(response);
  if (raw) return response;
  if (response.status === 204) return null;
  return response.json();
}

const session = (id) => `/v1/sessions/${encodeURIComponent(id)}`;

export const api = {
  listSessions: (limit, cursor) =>
    request(`/v1/sessions?limit=${limit}${cursor ? `&cursor=${encodeURIComponent(cursor)}` : ''}`),
  getSession: (id) => request(session(id)),
  createSession: (body) => request('/v1/sessions', {method: 'POST', json: body}),
  putSession: (id, body) => request(session(id), {method: 'PUT', json: body}),
  deleteSession: (id) => request(session(id), {method: 'DELETE'}),
  reprocess: (id, settings) => request(session(id), {method: 'PATCH', json: {settings}}),
  uploadRecording: (id, form, query = '') =>
    request(`${session(id)}/recording${query}`, {method: 'POST', body: form}),
  postBatch: (id, batch) => request(`${session(id)}/batches`, {method: 'POST', json: batch}),
  end: (id) => request(`${session(id)}/end`, {method: 'POST'}),
  steps: (id, since, limit = 10000) =>
    request(`${session(id)}/steps?since=${since}&limit=${limit}`),
  // sinceTNs null: from the beginning (a point at t_ns = 0 included).
  track: (id, sinceTNs, limit = 10000) =>
    request(`${session(id)}/track?limit=${limit}` +
            (sinceTNs == null ? '' : `&since_t_ns=${sinceTNs}`)),
  summary: (id) => request(`${session(id)}/summary`),
  // {ticket, expires_in_s}: opens GET .../events?ticket= (an EventSource sends no key).
  eventsTicket: (id) => request(`${session(id)}/events/ticket`, {method: 'POST'}),
  signal: (id, fromTNs, toTNs) =>
    request(`${session(id)}/signal?from_t_ns=${fromTNs}&to_t_ns=${toTNs}`),
  trajectoryFile: (id, format) =>
    request(`${session(id)}/trajectory?format=${format}`, {raw: true}),
};

// Every step since `since` (pages of up to 10000), in index order.
export async function allSteps(id, since = 0) {
  const steps = [];
  for (;;) {
    const page = await api.steps(id, since);
    steps.push(...page.steps);
    if (!page.more) return {steps, next: page.next_since};
    since = page.next_since;
  }
}

// Every track point after `sinceTNs`, in time order.
export async function allTrack(id, sinceTNs = null) {
  const points = [];
  for (;;) {
    const page = await api.track(id, sinceTNs);
    points.push(...page.points);
    if (page.points.length > 0) sinceTNs = page.points[page.points.length - 1].t_ns;
    if (!page.more) return {points, next: sinceTNs};
  }
}

// Saves a response body as a file through a temporary link (the key travels in the header, so a
// plain <a href> would not do when the server needs one).
export async function download(response, filename) {
  const blob = await response.blob();
  const url = URL.createObjectURL(blob);
  const link = document.createElement('a');
  link.href = url;
  link.download = filename;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
