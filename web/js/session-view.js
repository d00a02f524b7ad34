// One session: the summary table (the paper's final outputs) and its pictures: the trajectory in
// the plane, heading over time, position x/y/z over time in step mode and pure INS, and the
// accelerometer magnitude with the threshold and the detected steps over a zoomable window.
// While the session is active the view follows its event stream (live-stream.js) and updates in
// place.

import {allSteps, allTrack, api, ApiError, download} from './api.js';
import {LiveStream} from './live-stream.js';
import {timeSeries, trajectory} from './plots.js';

const COLORS = {x: '#1f5fbf', y: '#c2410c', z: '#2b7a3d'};
const WINDOWS_S = [2, 5, 10, 20, 60, 120];

const toDeg = (rad) => (rad * 180) / Math.PI;
const fixed = (value, digits) => (Number.isFinite(value) ? value.toFixed(digits) : '–');
const vector = (v, digits = 2) => `(${[v.x, v.y, v.z].filter((c) => c !== undefined)
  .map((c) => fixed(c, digits)).join(', ')})`;

// Degrees without the ±180° jumps, so a turn is one continuous curve.
export function unwrapDeg(radians) {
  const out = [];
  let offset = 0;
  for (let i = 0; i < radians.length; ++i) {
    if (i > 0) {
      const jump = radians[i] - radians[i - 1];
      if (jump > Math.PI) offset -= 2 * Math.PI;
      else if (jump < -Math.PI) offset += 2 * Math.PI;
    }
    out.push(toDeg(radians[i] + offset));
  }
  return out;
}

function element(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === 'class') node.className = value;
    else if (key.startsWith('on')) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value);
  }
  node.append(...children);
  return node;
}

function figure(id, title, note = '') {
  const body = element('div', {class: 'plot-body'});
  const caption = element('figcaption', {}, title, ' ', element('span', {class: 'note'}, note));
  return {node: element('figure', {class: 'plot', id}, caption, body), body, caption};
}

export class SessionView {
  // messages: {error(text), info(text)}
  constructor(root, id, messages) {
    this.root = root;
    this.id = id;
    this.messages = messages;
    this.steps = [];
    this.track = [];
    this.nextStep = 0;
    this.nextTrack = null;
    this.window = {start_s: 0, length_s: 10};
    this.stopped = false;
  }

  async start() {
    this.build();
    await this.reload();
    this.resize = new ResizeObserver(() => {
      clearTimeout(this.resizeTimer);
      this.resizeTimer = setTimeout(() => this.renderAll(), 120);
    });
    this.resize.observe(this.root);
  }

  stop() {
    this.stopped = true;
    this.unfollow();
    clearTimeout(this.signalTimer);
    this.resize?.disconnect();
  }

  build() {
    this.title = element('h2', {id: 'session-title'}, 'Session');
    this.status = element('span', {class: 'badge', id: 'session-status'});
    this.meta = element('p', {class: 'muted', id: 'session-meta'});

    this.mode = element('select', {id: 'reprocess-mode'},
                        element('option', {value: 'default'}, 'default'),
                        element('option', {value: 'paper'}, 'paper'));
    this.stepLength = element('input', {id: 'reprocess-step-length', type: 'number', min: '0.1',
                                        max: '3', step: '0.01'});
    const reprocess = element('form', {class: 'row', id: 'reprocess', onsubmit: (event) => {
      event.preventDefault();
      this.reprocess();
    }}, element('label', {}, 'mode', this.mode),
      element('label', {}, 'step length (m)', this.stepLength),
      element('button', {type: 'submit'}, 'Re-process'));
    const downloads = element('div', {class: 'row'},
      element('button', {class: 'secondary', type: 'button', id: 'download-csv',
                         onclick: () => this.download('csv', 'csv')}, 'Trajectory CSV'),
      element('button', {class: 'secondary', type: 'button', id: 'download-geojson',
                         onclick: () => this.download('geojson', 'geojson')}, 'GeoJSON'),
      element('button', {class: 'secondary', type: 'button', id: 'download-json',
                         onclick: () => this.download('json', 'json')}, 'JSON'));

    this.summaryBody = element('tbody');
    const summary = element('div', {class: 'table-wrap'},
                            element('table', {id: 'summary'}, this.summaryBody));

    this.figures = {
      trajectory: figure('plot-trajectory', 'Trajectory in the plane',
                         'step mode, equal axes, a dot per step'),
      heading: figure('plot-heading', 'Heading over time', 'degrees clockwise from y, unwrapped'),
      stepPosition: figure('plot-step-position', 'Position over time, step mode', 'metres'),
      insPosition: figure('plot-ins-position', 'Position over time, pure INS', 'metres'),
      overview: figure('plot-signal-overview', 'Accelerometer magnitude, whole session',
                       'smoothed, every 0.1 s; tap to move the window'),
      signal: figure('plot-signal', 'Step detection',
                     'raw and smoothed magnitude, threshold, steps'),
    };
    this.windowLength = element('select', {id: 'signal-window'},
      ...WINDOWS_S.map((s) => element('option', {value: String(s)}, `${s} s`)));
    this.windowLength.value = String(this.window.length_s);
    this.windowLength.addEventListener('change', () => {
      this.setWindow(this.window.start_s, Number(this.windowLength.value));
    });
    this.windowStart = element('input', {id: 'signal-start', type: 'range', min: '0', max: '0',
                                         step: '0.1', value: '0'});
    this.windowStart.addEventListener('input', () => {
      this.setWindow(Number(this.windowStart.value), this.window.length_s);
    });
    const shift = (factor) => () =>
      this.setWindow(this.window.start_s + factor * this.window.length_s, this.window.length_s);
    const zoom = (factor) => () => {
      const center = this.window.start_s + this.window.length_s / 2;
      const length = Math.min(120, Math.max(1, this.window.length_s * factor));
      this.setWindow(center - length / 2, length);
    };
    const controls = element('div', {class: 'controls'},
      element('label', {}, 'window', this.windowLength),
      element('label', {}, 'start', this.windowStart),
      element('button', {type: 'button', class: 'secondary', onclick: shift(-0.5),
                         'aria-label': 'earlier'}, '◀'),
      element('button', {type: 'button', class: 'secondary', onclick: shift(0.5),
                         'aria-label': 'later'}, '▶'),
      element('button', {type: 'button', class: 'secondary', onclick: zoom(0.5),
                         'aria-label': 'zoom in'}, '+'),
      element('button', {type: 'button', class: 'secondary', onclick: zoom(2),
                         'aria-label': 'zoom out'}, '−'));
    this.figures.signal.node.insertBefore(controls, this.figures.signal.body);

    const f = this.figures;
    this.root.replaceChildren(
      element('p', {}, element('a', {href: '#/'}, '← all sessions')),
      element('div', {class: 'row'}, this.title, this.status), this.meta,
      element('div', {class: 'row'}, reprocess, downloads),
      element('h3', {}, 'Summary'), summary,
      element('h3', {}, 'Pictures'),
      element('div', {class: 'grid'}, f.trajectory.node, f.heading.node, f.stepPosition.node,
              f.insPosition.node),
      element('h3', {}, 'Step detection (the paper’s picture 1)'),
      f.overview.node, f.signal.node);
  }

  // Everything from scratch (first load, after re-processing).
  async reload() {
    this.unfollow();  // the steps are recomputed: follow them again from the first
    await this.serialized(async () => {
      this.steps = [];
      this.track = [];
      this.nextStep = 0;
      this.nextTrack = null;
      await this.fetchNew();
    });
    this.setWindow(0, this.window.length_s);
  }

  // New steps and track points since the last call, and the current session and summary.
  refresh() {
    return this.serialized(() => this.fetchNew());
  }

  // Runs fetches one after another, so that a live refresh and a reload never interleave their
  // pages.
  serialized(task) {
    const run = (this.pending ?? Promise.resolve()).then(task);
    this.pending = run.catch(() => {});
    return run;
  }

  async fetchNew() {
    const [session, summary, steps, track] = await Promise.all([
      api.getSession(this.id), api.summary(this.id), allSteps(this.id, this.nextStep),
      allTrack(this.id, this.nextTrack)]);
    if (this.stopped) return;
    this.session = session;
    this.summary = summary;
    this.steps.push(...steps.steps);
    this.nextStep = steps.next;
    this.track.push(...track.points);
    this.nextTrack = track.next;
    this.renderAll();
    this.follow();
  }

  // While live: the steps come from the stream; the session, summary and new track points from
  // here, at most once a second.
  async fetchLive() {
    const [session, summary, track] = await Promise.all([
      api.getSession(this.id), api.summary(this.id), allTrack(this.id, this.nextTrack)]);
    if (this.stopped) return;
    this.session = session;
    this.summary = summary;
    this.track.push(...track.points);
    this.nextTrack = track.next;
    this.renderAll();
  }

  // Opens the event stream of an active session (once), from the next step not yet shown.
  follow() {
    if (this.stopped || this.live || this.session.status !== 'active') return;
    const live = new LiveStream(this.id, this.nextStep, {
      ticket: async () => (await api.eventsTicket(this.id)).ticket,
      step: (step) => {
        this.steps.push(step);
        this.nextStep = step.index + 1;
      },
      reset: (fromIndex) => {  // recomputed: the steps from here and the whole track come again
        this.steps = this.steps.filter((s) => s.index < fromIndex);
        this.nextStep = fromIndex;
        this.track = [];
        this.nextTrack = null;
      },
      refresh: () => this.serialized(() => this.fetchLive()),
      end: () => {
        if (this.live === live) this.live = null;
        return this.refresh();  // the final state, and any step the stream did not bring
      },
      error: (error) => this.messages.error(`Live update failed: ${error.message}`),
    });
    this.live = live;
    live.open();
  }

  unfollow() {
    this.live?.close();
    this.live = null;
  }

  // t = 0 at the session's first sample.
  originNs() {
    return this.session.summary.first_t_ns || (this.track[0]?.t_ns ?? 0);
  }

  renderAll() {
    if (!this.session) return;
    this.renderHeader();
    this.renderSummary();
    this.renderPlots();
    this.renderSignalOverview();
    if (this.signal) this.renderSignal();
  }

  renderHeader() {
    const s = this.session;
    this.title.textContent = s.name || s.id;
    this.status.textContent = s.status;
    this.status.className = `badge ${s.status}`;
    const created = new Date(s.created_at_ms).toLocaleString();
    this.meta.textContent = `id ${s.id} · device ${s.device_id || '–'} · ` +
                            `created ${created} · ` +
                            `${s.batches} batches, ${s.samples} samples` +
                            (s.missing_count ? ` · ${s.missing_count} batches missing` : '');
    if (document.activeElement !== this.stepLength) {
      // Empty for a model (Weinberg): re-processing then keeps the model.
      const constant = (s.settings.step_length_model ?? 'constant') === 'constant';
      this.stepLength.value = constant ? String(s.settings.step_length_m) : '';
      this.stepLength.placeholder = constant ? '' : 'Weinberg';
      this.mode.value = s.settings.requested.mode;
    }
  }

  renderSummary() {
    const m = this.summary;
    const s = this.session;
    const streams = m.streams || {};
    const rate = (name) => streams[name]
      ? `${streams[name].samples} samples at ${fixed(streams[name].rate_hz, 1)} Hz` : 'none';
    const rows = [
      ['status', 'Status', m.status],
      ['mode', 'Mode', m.mode],
      ['step_length', 'Step length (m)', stepLengthText(m, s.settings)],
      ['steps', 'Steps', String(m.step_mode.steps)],
      ['distance', 'Distance (m)', fixed(m.step_mode.distance_m, 2)],
      ['position', 'Final position, step mode (x, y) m',
       vector({x: m.step_mode.position_m.x, y: m.step_mode.position_m.y})],
      ['heading', 'Final heading (°)', m.heading ? fixed(m.heading.final_deg, 2) : 'no gyroscope'],
      ['ins_position', 'INS position (x, y, z) m', vector(m.ins.position_m, 1)],
      ['ins_speed', 'INS speed (m/s)', fixed(m.ins.speed_mps, 2)],
      ['ins_distance', 'INS distance from start (m)', fixed(m.ins.distance_from_start_m, 1)],
      ['duration', 'Duration (s)', fixed(m.duration_s, 2)],
      ['accelerometer', 'Accelerometer', rate('accelerometer')],
      ['gyroscope', 'Gyroscope', rate('gyroscope')],
    ];
    this.summaryBody.replaceChildren(...rows.map(([field, label, value]) =>
      element('tr', {'data-field': field}, element('th', {}, label),
              element('td', {class: 'num'}, value))));
  }

  renderPlots() {
    const f = this.figures;
    trajectory(f.trajectory.body, this.steps.map((s) => s.position_m));
    const origin = this.originNs();
    const ts = this.track.map((p) => (p.t_ns - origin) / 1e9);
    const stepTs = this.steps.map((s) => (s.t_ns - origin) / 1e9);
    const heading = unwrapDeg(this.track.map((p) => p.heading_rad));
    const headingSvg = timeSeries(f.heading.body, {
      kind: 'heading', xLabel: 'time (s)', yLabel: 'heading (°)',
      series: [{name: 'heading', color: COLORS.x, xs: ts, ys: heading}],
      yDomain: padded(heading, 2), markers: stepTs.map((x) => ({x}))});
    headingSvg.dataset.finalDeg = String(heading[heading.length - 1] ?? NaN);
    f.heading.caption.querySelector('.note').textContent =
      `degrees clockwise from y, unwrapped; final ${fixed(heading[heading.length - 1], 2)}°`;
    timeSeries(f.stepPosition.body, {
      kind: 'step-position', xLabel: 'time (s)', yLabel: 'position (m)',
      series: [{name: 'x', color: COLORS.x, xs: ts, ys: this.track.map((p) => p.position_m.x)},
               {name: 'y', color: COLORS.y, xs: ts, ys: this.track.map((p) => p.position_m.y)},
               {name: 'z', color: COLORS.z, xs: ts, ys: ts.map(() => 0)}]});
    timeSeries(f.insPosition.body, {
      kind: 'ins-position', xLabel: 'time (s)', yLabel: 'position (m)',
      series: ['x', 'y', 'z'].map((axis) => ({
        name: axis, color: COLORS[axis], xs: ts, ys: this.track.map((p) => p.ins_position_m[axis])}))});
  }

  renderSignalOverview() {
    const origin = this.originNs();
    const ts = this.track.map((p) => (p.t_ns - origin) / 1e9);
    const duration = Math.max(ts[ts.length - 1] ?? 0, 0);
    this.windowStart.max = String(Math.max(0, duration - this.window.length_s));
    this.windowStart.value = String(this.window.start_s);
    timeSeries(this.figures.overview.body, {
      kind: 'signal-overview', height: 130, xLabel: 'time (s)', yLabel: 'm/s²',
      series: [{name: 'smoothed |a|', color: COLORS.x, xs: ts,
                ys: this.track.map((p) => p.accel_magnitude_mps2), width: 1}],
      hlines: this.signal?.detection.kind === 'threshold'
        ? [{y: this.signal.detection.threshold_mps2, label: ''}] : [],
      band: [this.window.start_s, this.window.start_s + this.window.length_s],
      onPointer: (x) => this.setWindow(x - this.window.length_s / 2, this.window.length_s)});
  }

  // Moves the detail window (seconds from the first sample) and fetches its signal.
  setWindow(start_s, length_s) {
    const origin = this.originNs();
    const last = this.track.length ? (this.track[this.track.length - 1].t_ns - origin) / 1e9 : 0;
    length_s = Math.min(120, Math.max(0.5, length_s));
    start_s = Math.max(0, Math.min(start_s, Math.max(0, last - length_s)));
    this.window = {start_s, length_s};
    if (WINDOWS_S.includes(length_s)) this.windowLength.value = String(length_s);
    this.renderSignalOverview();
    clearTimeout(this.signalTimer);
    this.signalTimer = setTimeout(() => this.loadSignal(), 120);
  }

  async loadSignal() {
    const origin = this.originNs();
    const from = origin + Math.round(this.window.start_s * 1e9);
    const to = from + Math.round(this.window.length_s * 1e9);
    try {
      const signal = await api.signal(this.id, Math.max(0, from), Math.max(0, to));
      if (this.stopped) return;
      this.signal = signal;
      this.renderSignal();
      this.renderSignalOverview();
    } catch (error) {
      this.messages.error(`Step signal: ${error.message}`);
    }
  }

  renderSignal() {
    const signal = this.signal;
    const origin = this.originNs();
    const ts = signal.points.map((p) => (p[0] - origin) / 1e9);
    const smoothedAt = new Map(signal.points.map((p) => [p[0], p[2]]));
    const detection = signal.detection;
    const series = [
      {name: 'raw', color: '#9aa5b4', xs: ts, ys: signal.points.map((p) => p[1]), width: 1},
      {name: 'smoothed', color: COLORS.x, xs: ts, ys: signal.points.map((p) => p[2])}];
    let hlines = [];
    let levels = '';
    if (detection.kind === 'threshold') {
      hlines = [{y: detection.threshold_mps2, label: `T = ${detection.threshold_mps2} m/s²`}];
      levels = `T = ${detection.threshold_mps2} m/s²`;
    } else {
      // The adaptive band: arm above μ + k·σ, a step on falling below μ − h·σ.
      series.push({name: 'arm', color: '#a4161a', xs: ts, ys: signal.points.map((p) => p[3]),
                   width: 1, dash: '6 4'},
                  {name: 'step level', color: '#a4161a', xs: ts,
                   ys: signal.points.map((p) => p[4]), width: 1.4});
      levels = `adaptive band μ ± ${detection.k_sigma}σ over ${detection.window_s} s`;
    }
    const svg = timeSeries(this.figures.signal.body, {
      kind: 'signal', xLabel: 'time (s)', yLabel: '|a| (m/s²)',
      xDomain: [(signal.from_t_ns - origin) / 1e9, (signal.to_t_ns - origin) / 1e9],
      series, hlines,
      markers: signal.steps.map((s) => ({x: (s.t_ns - origin) / 1e9, y: smoothedAt.get(s.t_ns),
                                         color: '#2b7a3d'}))});
    svg.dataset.steps = String(signal.steps.length);
    svg.dataset.detection = detection.kind;
    this.figures.signal.caption.querySelector('.note').textContent =
      `raw and smoothed magnitude, ${levels}, ` +
      `${signal.steps.length} steps in ${fixed(this.window.length_s, 1)} s`;
  }

  async reprocess() {
    const settings = {...this.session.settings.requested, mode: this.mode.value};
    const length = Number(this.stepLength.value);
    if (this.stepLength.value !== '' && Number.isFinite(length)) settings.step_length_m = length;
    else settings.step_length_m = null;  // merge patch: the mode's model, or the device's length
    try {
      await api.reprocess(this.id, settings);
      await this.reload();
      this.messages.info(`Re-processed: ${this.summary.step_mode.steps} steps, ` +
                         `${fixed(this.summary.step_mode.distance_m, 2)} m`);
    } catch (error) {
      this.messages.error(`Re-processing failed: ${error.message}`);
    }
  }

  async download(format, extension) {
    try {
      const response = await api.trajectoryFile(this.id, format);
      await download(response, `pedonav-${this.id}.${extension}`);
    } catch (error) {
      this.messages.error(`Download failed: ${error.message}`);
    }
  }
}

// "0.750 (settings)" for a constant length, "Weinberg, mean 0.700" for the model.
function stepLengthText(summary, settings) {
  if ((summary.step_length_model ?? 'constant') === 'constant') {
    return `${fixed(settings.step_length_m, 3)} (${settings.step_length_source})`;
  }
  const model = summary.step_length_model === 'weinberg' ? 'Weinberg' : summary.step_length_model;
  return `${model}, mean ${fixed(summary.mean_step_length_m ?? NaN, 3)}`;
}

// A y-range that shows small wiggles as small: at least ±minHalf around the data.
function padded(values, minHalf) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const v of values) {
    if (!Number.isFinite(v)) continue;
    lo = Math.min(lo, v);
    hi = Math.max(hi, v);
  }
  if (lo === Infinity) return [-minHalf, minHalf];
  const mid = (lo + hi) / 2;
  const half = Math.max(minHalf, ((hi - lo) / 2) * 1.1);
  return [mid - half, mid + half];
}

export {ApiError};
