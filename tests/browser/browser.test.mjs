// The dashboard and the recorder in headless Chromium against the real `pedonav serve`:
//   node browser.test.mjs --pedonav BIN --web DIR --artifacts DIR
// Starts the server on a free port with a temporary database, uploads the simulated corridor
// through the page, checks what the page shows against the API and the simulation's truth, takes
// screenshots (kept in --artifacts) and checks they are not blank, then plays the first seconds
// of the square walk (with its first right turn) into /record as devicemotion events and checks
// the session on the server against `pedonav process` of the same seconds. Live sessions are
// followed by their event stream (with a read ticket; on a server with API keys too, the first
// stream cut to make the page take a new ticket), checked by the requests the page makes.
import {spawn, execFileSync} from 'node:child_process';
import {mkdtempSync, mkdirSync, readFileSync, rmSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import {join} from 'node:path';
import {parseArgs} from 'node:util';
import {chromium} from 'playwright-core';
import {decodePng, pictureStats} from './png.mjs';

const {values: args} = parseArgs({options: {
  pedonav: {type: 'string'}, web: {type: 'string'}, artifacts: {type: 'string'},
  chromium: {type: 'string', default: '/usr/bin/chromium'},
}});
for (const name of ['pedonav', 'web', 'artifacts']) {
  if (!args[name]) throw new Error(`--${name} is required`);
}
mkdirSync(args.artifacts, {recursive: true});

let failures = 0;
function check(condition, what, detail = '') {
  console.log(`${condition ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
  if (!condition) failures += 1;
  return condition;
}
const near = (a, b, tolerance) => Math.abs(a - b) <= tolerance;
// Every wait is for a condition, with a deadline generous enough for a loaded machine: the pages'
// own waits (Playwright's default timeout, set per context), and this for the test's own state.
const DEADLINE_MS = 60000;
async function waitUntil(condition, what) {
  for (const until = Date.now() + DEADLINE_MS; !condition();) {
    if (Date.now() > until) throw new Error(`no ${what} within ${DEADLINE_MS / 1000} s`);
    await new Promise((resolve) => setTimeout(resolve, 20));
  }
}

// --- the simulated corridor and the server -------------------------------------------------------

const work = mkdtempSync(join(tmpdir(), 'pedonav-browser-'));
const corridor = join(work, 'corridor');
execFileSync(args.pedonav, ['simulate', '--scenario', 'corridor', '--out', corridor]);
const truth = JSON.parse(readFileSync(join(corridor, 'truth.json'), 'utf8'));
const square = join(work, 'square');
execFileSync(args.pedonav, ['simulate', '--scenario', 'square', '--out', square]);
const squareTruth = JSON.parse(readFileSync(join(square, 'truth.json'), 'utf8'));

function startServer(db, extra = []) {
  const child = spawn(args.pedonav, ['serve', '--port', '0', '--db', join(work, db),
                                     '--web', args.web, '--no-access-log', ...extra],
                      {stdio: ['ignore', 'ignore', 'pipe']});
  let log = '';
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not start:\n${log}`)), DEADLINE_MS);
    child.stderr.on('data', (chunk) => {
      log += chunk;
      const match = log.match(/listening on (http:\/\/127\.0\.0\.1:\d+)/);
      if (match) {
        clearTimeout(timer);
        resolve({child, base: match[1], log: () => log});
      }
    });
    child.on('exit', (code) => reject(new Error(`server exited with ${code}:\n${log}`)));
  });
}

const server = await startServer('db.sqlite');
const base = server.base;
async function apiGet(path) {
  const response = await fetch(base + path);
  if (!response.ok) throw new Error(`GET ${path}: ${response.status} ${await response.text()}`);
  return response.json();
}

const browser = await chromium.launch({
  executablePath: args.chromium, headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking',
         '--disable-component-update', '--disable-sync'],
});

async function screenshot(target, name, colours) {
  const path = join(args.artifacts, `${name}.png`);
  const png = await target.screenshot({path, ...(target.url ? {fullPage: true} : {})});
  const image = decodePng(png);
  const stats = pictureStats(image, colours);
  check(stats.stddev > 8 && stats.colours > 20, `screenshot ${name}.png is not blank`,
        `${image.width}×${image.height}, luminance stddev ${stats.stddev.toFixed(1)}, ` +
        `${stats.colours} colours`);
  for (const [colour, pixels] of Object.entries(stats.counts)) {
    check(pixels > 50, `screenshot ${name}.png shows the ${colour}`, `${pixels} pixels`);
  }
  return stats;
}

function watchErrors(page, label) {
  page.on('pageerror', (error) => check(false, `${label}: no uncaught error`, error.message));
  page.on('console', (message) => {
    const expected = /Failed to load resource|net::ERR_FAILED/;  // the failures the test causes
    if (message.type() === 'error' && !expected.test(message.text())) {
      check(false, `${label}: no console error`, message.text());
    }
  });
}

const TRACK_BLUE = [0x1f, 0x5f, 0xbf];
const THRESHOLD_RED = [0xa4, 0x16, 0x1a];

try {
  // --- dashboard: upload, pictures, summary ------------------------------------------------------
  const context = await browser.newContext({viewport: {width: 1280, height: 900},
                                            acceptDownloads: true});
  context.setDefaultTimeout(DEADLINE_MS);
  const page = await context.newPage();
  watchErrors(page, 'dashboard');
  await page.goto(`${base}/`);
  await page.waitForSelector('#sessions td:has-text("no sessions yet")');
  check(true, 'dashboard lists no sessions on a fresh database');

  await page.setInputFiles('#upload-accelerometer', join(corridor, 'accelerometer.csv'));
  await page.setInputFiles('#upload-gyroscope', join(corridor, 'gyroscope.csv'));
  await page.fill('#upload-name', 'corridor');
  await page.fill('#upload-step-length', '0.75');  // the paper's d: 88 steps make 66 m
  await page.selectOption('#upload-calibration', 'saleh2012');
  await page.click('#upload-submit');
  await page.waitForURL(/#\/session\//);
  const id = decodeURIComponent(page.url().split('#/session/')[1]);
  await page.waitForSelector('#summary tr[data-field=steps] td');
  await page.waitForSelector('#plot-signal svg[data-steps]');

  const summary = await apiGet(`/v1/sessions/${id}/summary`);
  const steps = (await apiGet(`/v1/sessions/${id}/steps?limit=10000`)).steps;
  const track = (await apiGet(`/v1/sessions/${id}/track?limit=10000`)).points;
  const cellOf = (field) => page.textContent(`#summary tr[data-field=${field}] td`);
  const shownSteps = Number(await cellOf('steps'));
  const shownDistance = Number(await cellOf('distance'));
  check(shownSteps === summary.step_mode.steps, 'summary table: steps as the API says',
        `${shownSteps}`);
  check(near(shownSteps, truth.steps, 1), 'summary table: steps match the walk',
        `${shownSteps} vs ${truth.steps}`);
  check(shownDistance === Number(summary.step_mode.distance_m.toFixed(2)),
        'summary table: distance as the API says', `${shownDistance} m`);
  check(near(shownDistance, truth.distance_m, 0.02 * truth.distance_m),
        'summary table: distance ~66 m', `${shownDistance} vs ${truth.distance_m}`);
  const insShown = await cellOf('ins_position');
  const ins = summary.ins.position_m;
  check(insShown === `(${ins.x.toFixed(1)}, ${ins.y.toFixed(1)}, ${ins.z.toFixed(1)})`,
        'summary table: INS position', insShown);
  const accelShown = await cellOf('accelerometer');
  check(accelShown.includes(`${summary.streams.accelerometer.samples} samples`) &&
        accelShown.includes(`${summary.streams.accelerometer.rate_hz.toFixed(1)} Hz`),
        'summary table: accelerometer rate', accelShown);
  check(near(summary.streams.gyroscope.rate_hz, truth.gyro_rate_hz, 1),
        'summary: gyroscope rate as simulated', `${summary.streams.gyroscope.rate_hz}`);

  // Trajectory: a dot per step, equal axes, the end where the API says, a scale bar.
  const trajectory = await page.$eval('#plot-trajectory svg', (svg) => {
    const start = svg.querySelector('circle.start');
    const end = svg.querySelector('rect.end');
    const bar = svg.querySelector('g.scale-bar');
    return {
      dots: svg.querySelectorAll('circle.step').length, pxPerM: Number(svg.dataset.pxPerM),
      start: [Number(start.getAttribute('cx')), Number(start.getAttribute('cy'))],
      end: [Number(end.getAttribute('x')) + 5, Number(end.getAttribute('y')) + 5],
      endLabel: svg.querySelector('.end-label').textContent,
      bar: {metres: Number(bar.dataset.metres), pixels: Number(bar.dataset.pixels),
            text: bar.textContent},
    };
  });
  const last = steps[steps.length - 1].position_m;
  check(trajectory.dots === steps.length, 'trajectory: a marker per step', `${trajectory.dots}`);
  check(trajectory.endLabel.includes(`${last.x.toFixed(2)}, ${last.y.toFixed(2)}`),
        'trajectory: end label is the final position', trajectory.endLabel);
  const walkedY = (trajectory.start[1] - trajectory.end[1]) / trajectory.pxPerM;
  const walkedX = (trajectory.end[0] - trajectory.start[0]) / trajectory.pxPerM;
  check(near(walkedY, last.y, 0.05) && near(walkedX, last.x, 0.05),
        'trajectory: drawn with the same metres per pixel on both axes',
        `drawn (${walkedX.toFixed(2)}, ${walkedY.toFixed(2)}) m`);
  check(near(trajectory.bar.pixels, trajectory.bar.metres * trajectory.pxPerM, 0.01) &&
        trajectory.bar.text.includes(`${trajectory.bar.metres} m`),
        'trajectory: scale bar length matches its label', trajectory.bar.text);

  // Heading: every track point, ending at the API's final heading.
  const heading = await page.$eval('#plot-heading svg', (svg) => ({
    points: Number(svg.dataset.points), finalDeg: Number(svg.dataset.finalDeg),
    markers: svg.querySelectorAll('line.marker').length,
    segments: (svg.querySelector('path.series').getAttribute('d').match(/L/g) || []).length,
  }));
  const finalTrackDeg = (track[track.length - 1].heading_rad * 180) / Math.PI;
  check(heading.points === track.length, 'heading plot: every track point', `${heading.points}`);
  check(near(heading.finalDeg, finalTrackDeg, 1e-9) &&
        near(heading.finalDeg, summary.heading.final_deg, 0.5),
        'heading plot: final heading as the API says', `${heading.finalDeg.toFixed(3)}°`);
  check(near(heading.finalDeg, (truth.final_heading_rad * 180) / Math.PI, 2),
        'heading plot: final heading within 2° of the walk');
  check(heading.markers === steps.length && heading.segments > 100,
        'heading plot: a curve and a tick per step', `${heading.segments} segments`);
  for (const plot of ['step-position', 'ins-position']) {
    const series = await page.$$eval(`#plot-${plot} path.series`, (paths) =>
      paths.map((p) => p.dataset.series));
    check(series.join() === 'x,y,z', `${plot} plot: x, y and z over time`, series.join());
  }
  const insLastY = Number(await page.$eval('#plot-ins-position .legend text:nth-of-type(2)',
                                           (t) => t.dataset.last));
  check(near(insLastY, track[track.length - 1].ins_position_m.y, 1e-9), 'INS plot ends at the INS y');

  // Step detection window: the API's steps in the first 10 s.
  const signalSteps = Number(await page.$eval('#plot-signal svg', (svg) => svg.dataset.steps));
  const first = summary.streams.accelerometer.first_t_ns;
  const expectedInWindow = steps.filter((s) => s.t_ns >= first && s.t_ns <= first + 10e9).length;
  check(signalSteps === expectedInWindow && signalSteps > 10,
        'step detection plot: the steps of its 10 s window', `${signalSteps}`);
  const levels = await page.$eval('#plot-signal svg', (svg) => ({
    kind: svg.dataset.detection,
    series: [...svg.querySelectorAll('path.series')].map((p) => p.dataset.series).join(),
  }));
  check(levels.kind === 'adaptive' && levels.series === 'raw,smoothed,arm,step level',
        'step detection plot: the default mode\'s adaptive band', levels.series);
  check((await cellOf('step_length')) === '0.750 (settings)', 'summary table: step length given');
  await page.click('#plot-signal-overview svg', {position: {x: 640, y: 60}});
  await page.waitForFunction((before) => {
    const svg = document.querySelector('#plot-signal svg');
    return svg && Number(document.getElementById('signal-start').value) > before;
  }, 0);
  check(true, 'step detection plot: a tap on the overview moves the window');

  await screenshot(page, 'dashboard-session',
                   {'track blue': TRACK_BLUE, 'threshold red': THRESHOLD_RED});
  await screenshot(await page.$('#plot-trajectory'), 'trajectory', {'track blue': TRACK_BLUE});
  await screenshot(await page.$('#plot-heading'), 'heading', {'curve blue': TRACK_BLUE});
  await screenshot(await page.$('#plot-signal'), 'step-detection', {'smoothed blue': TRACK_BLUE});

  // Downloads: the CSV has a row per step; GeoJSON needs an anchor and says so.
  const [file] = await Promise.all([page.waitForEvent('download'), page.click('#download-csv')]);
  const csv = readFileSync(await file.path(), 'utf8').trim().split('\n');
  check(csv[0] === 'index,t_s,x_m,y_m,heading_rad,length_m' && csv.length === steps.length + 1,
        'CSV download: a header and a row per step', `${csv.length} lines`);
  await page.click('#download-geojson');
  await page.waitForSelector('#message.error:has-text("anchor")');
  check(true, 'GeoJSON without an anchor: the API problem is shown as a message',
        await page.textContent('#message'));

  // Re-processing with another step length rescales the distance.
  await page.fill('#reprocess-step-length', '0.7');
  await page.click('#reprocess button[type=submit]');
  await page.waitForSelector('#message.info:has-text("Re-processed")');
  const after = await apiGet(`/v1/sessions/${id}/summary`);
  const reDistance = Number(await cellOf('distance'));
  check(after.step_length_model === 'constant' && near(after.mean_step_length_m, 0.7, 1e-9) &&
        near(reDistance, after.step_mode.steps * 0.7, 0.01),
        're-processing: distance = steps × 0.7 m', `${reDistance} m`);
  // Without a step length the default mode's Weinberg model takes over again.
  await page.fill('#reprocess-step-length', '');
  await page.click('#reprocess button[type=submit]');
  await page.waitForSelector('#summary tr[data-field=step_length] td:has-text("Weinberg")');
  const weinberg = await apiGet(`/v1/sessions/${id}/summary`);
  check(weinberg.step_length_model === 'weinberg' &&
        Number(await cellOf('distance')) === Number(weinberg.step_mode.distance_m.toFixed(2)) &&
        weinberg.step_mode.steps === after.step_mode.steps,
        're-processing without a step length: Weinberg', `${await cellOf('step_length')}, ` +
        `${await cellOf('distance')} m`);
  // A paper-mode session draws the fixed threshold T.
  await page.selectOption('#reprocess-mode', 'paper');
  await page.fill('#reprocess-step-length', '0.75');
  await page.click('#reprocess button[type=submit]');
  await page.waitForSelector('#plot-signal svg[data-detection=threshold]');
  const paper = await apiGet(`/v1/sessions/${id}/summary`);
  const hline = await page.$eval('#plot-signal', (f) => f.textContent.includes('T = 10.8 m/s²'));
  check(hline && (await page.$('#plot-signal line.hline')) !== null &&
        Number(await cellOf('steps')) === paper.step_mode.steps,
        'paper mode: the threshold T = 10.8 m/s² and its steps', `${paper.step_mode.steps}`);

  // The list shows the session; a second page appears past 20 sessions.
  for (let i = 0; i < 20; ++i) {
    await fetch(`${base}/v1/sessions`, {method: 'POST', body: JSON.stringify({name: `empty ${i}`}),
                                        headers: {'Content-Type': 'application/json'}});
  }
  await page.goto(`${base}/#/`);
  await page.waitForSelector('#sessions tr[data-id]');
  const firstPage = await page.$$eval('#sessions tr[data-id]',
                                      (rows) => rows.map((r) => r.dataset.id));
  await page.click('#older');
  await page.waitForFunction((ids) => {
    const rows = [...document.querySelectorAll('#sessions tr[data-id]')];
    return rows.length > 0 && !ids.includes(rows[0].dataset.id);
  }, firstPage);
  const secondPage = await page.$$eval('#sessions tr', (rows) => rows.map((r) => r.textContent));
  check(firstPage.length === 20 && secondPage.length === 1 && secondPage[0].includes('corridor'),
        'session list: newest first, 20 a page, the corridor on page 2');
  // A session without samples opens too (empty plots, zeros in the table).
  await page.click('#newer');
  await page.waitForSelector(`#sessions tr[data-id="${firstPage[0]}"]`);
  await page.click(`#sessions tr[data-id="${firstPage[0]}"] td:last-child`);
  await page.waitForSelector('#plot-signal svg[data-steps]');
  check((await cellOf('steps')) === '0' &&
        (await page.$$('#plot-trajectory circle.step')).length === 0,
        'an empty session opens from its row with 0 steps');

  // One file in another format: the corridor's accelerometer as a phyphox export, detected.
  const phyphox = ['"Time (s)","Acceleration x (m/s^2)","Acceleration y (m/s^2)",' +
                   '"Acceleration z (m/s^2)","Absolute acceleration (m/s^2)"'];
  for (const line of readFileSync(join(corridor, 'accelerometer.csv'), 'utf8').trim().split('\n')) {
    const row = line.split(',').map(Number);
    if (row.some((v) => !Number.isFinite(v))) continue;  // the header
    phyphox.push([...row, Math.hypot(row[1], row[2], row[3])].map((v) => v.toExponential(9))
      .join(','));
  }
  writeFileSync(join(work, 'phyphox.csv'), `${phyphox.join('\n')}\n`);
  await page.goto(`${base}/#/`);
  await page.setInputFiles('#upload-recording', join(work, 'phyphox.csv'));
  await page.fill('#upload-step-length', '0.75');
  await page.click('#upload-submit');
  await page.waitForURL((url) => url.hash.startsWith('#/session/') &&
                        !url.hash.endsWith(encodeURIComponent(id)));
  await page.waitForSelector('#summary tr[data-field=steps] td');
  const phyphoxSteps = Number(await cellOf('steps'));
  check(near(phyphoxSteps, truth.steps, 1) && (await cellOf('gyroscope')) === 'none' &&
        (await page.textContent('#message')).includes('phyphox.csv'),
        'a phyphox export uploads as one file, its format detected', `${phyphoxSteps} steps`);
  await context.close();

  // --- a phone screen ----------------------------------------------------------------------------
  const phone = await browser.newContext({viewport: {width: 390, height: 844}, deviceScaleFactor: 2,
                                          isMobile: true, hasTouch: true});
  phone.setDefaultTimeout(DEADLINE_MS);
  const phonePage = await phone.newPage();
  watchErrors(phonePage, 'phone');
  await phonePage.goto(`${base}/#/session/${encodeURIComponent(id)}`);
  await phonePage.waitForSelector('#plot-signal svg[data-steps]');
  const overflow = await phonePage.evaluate(() =>
    document.documentElement.scrollWidth - window.innerWidth);
  check(overflow <= 1, 'phone screen: no sideways scrolling', `${overflow}px`);
  await screenshot(phonePage, 'dashboard-phone', {'track blue': TRACK_BLUE});

  // --- the recorder ------------------------------------------------------------------------------
  const recorderPage = await phone.newPage();
  watchErrors(recorderPage, 'recorder');
  await recorderPage.goto(`${base}/record`);
  check(recorderPage.url().endsWith('/record.html'), '/record opens the recorder',
        recorderPage.url());
  // The first 15 s of the square: 20 steps north, then the first right turn.
  const playSeconds = 15;
  const readCsv = (name) => readFileSync(join(square, name), 'utf8').trim().split('\n')
    .filter((line) => /^[0-9.]/.test(line)).map((line) => line.split(',').map(Number));
  const accel = readCsv('accelerometer.csv').filter((row) => row[0] < playSeconds);
  const gyro = readCsv('gyroscope.csv');
  // One devicemotion event per accelerometer sample, with the latest gyroscope reading, in deg/s
  // with the W3C names: alpha about z, beta about x, gamma about y.
  const events = [];
  let g = 0;
  for (const [t, x, y, z] of accel) {
    while (g + 1 < gyro.length && gyro[g + 1][0] <= t) ++g;
    const deg = (rad) => (rad * 180) / Math.PI;
    events.push({t, a: {x, y, z}, r: {alpha: deg(gyro[g][3]), beta: deg(gyro[g][1]),
                                       gamma: deg(gyro[g][2])},
                 gyro: [t, gyro[g][1], gyro[g][2], gyro[g][3]]});
  }
  // The first batches fail to send (until two are waiting): the page must keep and retry them.
  await recorderPage.route('**/batches', (route) => route.abort('internetdisconnected'));
  await recorderPage.click('#start');
  const playing = recorderPage.evaluate(async (events) => {
    // Every reading, each at its time on the page's clock. A page starved under load dispatches
    // the late ones together, each stamped with the time the sensor took it (a sensor's reading
    // carries its own time): what the server receives does not depend on the machine's load.
    const start = performance.now();
    for (let i = 0; i < events.length;) {
      const now = (performance.now() - start) / 1000;
      for (; i < events.length && events[i].t <= now; ++i) {
        const event = new DeviceMotionEvent('devicemotion', {
          accelerationIncludingGravity: events[i].a, rotationRate: events[i].r, interval: 20});
        Object.defineProperty(event, 'timeStamp', {value: start + events[i].t * 1000});
        window.dispatchEvent(event);
      }
      await new Promise((resolve) => setTimeout(resolve, 2));
    }
    return {startMs: start, seconds: (performance.now() - start) / 1000};
  }, events);
  // The dashboard follows the session while it records, without reloading.
  await recorderPage.waitForSelector('#session a');
  const liveId = await recorderPage.textContent('#session');
  const watcher = await phone.newPage();
  watchErrors(watcher, 'live dashboard');
  const watcherRequests = [];
  watcher.on('request', (request) => watcherRequests.push(new URL(request.url())));
  await watcher.goto(`${base}/#/session/${encodeURIComponent(liveId)}`);
  await watcher.waitForSelector('#summary tr[data-field=steps] td');
  const stepsCell = '#summary tr[data-field=steps] td';
  const watcherSteps = () => watcher.textContent(stepsCell).then(Number);
  const stepsSeen = [await watcherSteps()];  // no batch is stored yet
  await watcher.evaluate(() => { window.notReloaded = true; });
  await recorderPage.waitForFunction(() =>
    Number(document.getElementById('queued').textContent) >= 2 &&
    document.getElementById('state').textContent.includes('retrying'));
  const queuedWhileOffline = Number(await recorderPage.textContent('#queued'));
  const stateOffline = await recorderPage.textContent('#state');
  check(queuedWhileOffline >= 2 && stateOffline.includes('retrying'),
        'recorder: keeps batches that failed to send',
        `${queuedWhileOffline} waiting, "${stateOffline}"`);
  await recorderPage.unroute('**/batches');
  // The recorder retries after its pause (up to 8 s); the watcher's steps grow once it has.
  await watcher.waitForFunction(({cell, before}) =>
    Number(document.querySelector(cell).textContent) > before, {cell: stepsCell,
                                                                before: stepsSeen[0]});
  stepsSeen.push(await watcherSteps());
  const statusWhileGrowing = await watcher.textContent('#session-status');
  const played = await playing;
  // The reference: the readings the page was given, at their times in the file, through
  // `pedonav process`.
  const toCsv = (rows) => `t,x,y,z\n${rows.map((row) => row.join(',')).join('\n')}\n`;
  writeFileSync(join(square, 'played_accelerometer.csv'),
                toCsv(events.map((e) => [e.t, e.a.x, e.a.y, e.a.z])));
  writeFileSync(join(square, 'played_gyroscope.csv'), toCsv(events.map((e) => e.gyro)));
  const reference = JSON.parse(execFileSync(args.pedonav, [
    'process', '--json', '--accelerometer', join(square, 'played_accelerometer.csv'),
    '--gyroscope', join(square, 'played_gyroscope.csv')]));
  await recorderPage.waitForFunction(
    () => Number(document.getElementById('steps').textContent) > 5);
  const liveSteps = Number(await recorderPage.textContent('#steps'));
  const requestsWhileLive = [...watcherRequests];
  await recorderPage.click('#stop');
  await recorderPage.waitForFunction(() => document.getElementById('state').textContent === 'ended');
  const sessionId = await recorderPage.textContent('#session');
  const recorded = await apiGet(`/v1/sessions/${encodeURIComponent(sessionId)}`);
  const truthSteps = squareTruth.step_t_ns.filter((t) => t < playSeconds * 1e9).length;
  check(recorded.status === 'ended' && recorded.missing_count === 0,
        'recorder: session ended with no batch missing', `${recorded.batches} batches`);
  check(near(recorded.batches, played.seconds, 2), 'recorder: one batch a second',
        `${recorded.batches} in ${played.seconds.toFixed(1)} s`);
  check(recorded.samples === 2 * events.length,
        'recorder: every reading stored (accelerometer and gyroscope)',
        `${recorded.samples} samples of ${2 * events.length}`);
  check(near(recorded.summary.steps, truthSteps, 3), 'recorder: the server counts the steps walked',
        `${recorded.summary.steps} vs ${truthSteps} in ${playSeconds} s`);
  const playedRate = (events.length - 1) / (events.at(-1).t - events[0].t);
  check(near(recorded.summary.streams.accelerometer.rate_hz, playedRate, 0.5),
        `recorder: accelerometer rate as played (${playedRate.toFixed(1)} Hz)`,
        `${recorded.summary.streams.accelerometer.rate_hz.toFixed(1)} Hz`);
  // The turn shows only if rotationRate's alpha reached the z axis in rad/s.
  check(reference.heading.final_deg > 45 &&
        near(recorded.summary.heading.final_deg, reference.heading.final_deg, 5),
        'recorder: the right turn, as pedonav process sees it (W3C axes, deg/s → rad/s)',
        `${recorded.summary.heading.final_deg.toFixed(1)}° vs ` +
        `${reference.heading.final_deg.toFixed(1)}°`);
  check(near(recorded.summary.steps, reference.steps, 1),
        'recorder: steps as pedonav process counts them', `${reference.steps}`);
  // The accelerometer arrives unchanged and in order: every stored magnitude is the file's, at
  // the time its event carried (the signal of the whole recording, not its first 10 s).
  const firstNs = recorded.summary.streams.accelerometer.first_t_ns;
  const storedSignal = await apiGet(`/v1/sessions/${encodeURIComponent(sessionId)}/signal` +
                                    `?from_t_ns=${firstNs}&to_t_ns=${firstNs + (playSeconds + 5) * 1e9}`);
  const stampNs = (e) => Math.round((played.startMs + e.t * 1000) * 1e6);
  check(storedSignal.points.length === events.length &&
        storedSignal.points.every((p, i) => p[0] === stampNs(events[i]) &&
          near(p[1], Math.hypot(events[i].a.x, events[i].a.y, events[i].a.z), 1e-9)),
        'recorder: accelerationIncludingGravity stored as played, at the events\' times',
        `${storedSignal.points.length} samples of ${events.length}`);
  const finalShown = Number(await recorderPage.textContent('#steps'));
  check(liveSteps > 5 && finalShown === recorded.summary.steps,
        'recorder: shows the steps coming back',
        `${liveSteps} live, ${recorded.summary.steps} at the end`);
  await screenshot(recorderPage, 'recorder', {});
  await watcher.waitForFunction(
    () => document.getElementById('session-status').textContent === 'ended');
  const watchedFinal = await watcherSteps();
  check(await watcher.evaluate(() => window.notReloaded === true) &&
        stepsSeen[1] > stepsSeen[0] && statusWhileGrowing !== 'ended' &&
        watchedFinal === recorded.summary.steps,
        'live dashboard: steps grow while the phone records, then the ended session',
        `${stepsSeen.join(' → ')} (${statusWhileGrowing}) → ${watchedFinal}`);
  // Followed by its event stream, not by polling: the steps were fetched once, when it opened.
  const liveEvents = requestsWhileLive.filter((u) => u.pathname.endsWith('/events'));
  const liveStepFetches = requestsWhileLive.filter((u) => u.pathname.endsWith('/steps'));
  check(liveEvents.length >= 1 && liveEvents.every((u) => /^[0-9a-f]{64}$/.test(
          u.searchParams.get('ticket'))) && liveStepFetches.length === 1,
        'live dashboard: follows the event stream with a ticket, no polling of the steps',
        `${liveEvents.length} streams, ${liveStepFetches.length} step fetches`);
  await screenshot(watcher, 'dashboard-live', {'track blue': TRACK_BLUE});
  await phone.close();

  // --- a server with API keys: the problem is shown, the key entered is sent -------------------
  const keyed = await startServer('keyed.sqlite', ['--api-keys', 'tester:s3cret-key-for-the-test']);
  try {
    const keyPage = await browser.newPage();
    keyPage.setDefaultTimeout(DEADLINE_MS);
    watchErrors(keyPage, 'keyed dashboard');
    await keyPage.goto(`${keyed.base}/`);
    await keyPage.waitForSelector('#message.error');
    const refused = await keyPage.textContent('#message');
    check(refused.includes('Unauthorized') && refused.includes('Bearer'),
          'API key needed: the 401 problem is shown', refused);
    await keyPage.click('#key-state');
    await keyPage.fill('#key-input', 's3cret-key-for-the-test');
    await keyPage.click('#key-form button[type=submit]');
    await keyPage.waitForSelector('#sessions td:has-text("no sessions yet")');
    const stored = await keyPage.evaluate(() => localStorage.getItem('pedonav.api_key'));
    check(stored === 's3cret-key-for-the-test' && (await keyPage.textContent('#message')) === '',
          'API key entered: kept in localStorage and the list loads');

    // Live with the key: the EventSource cannot send it, so the page opens the stream with a
    // read ticket. The first stream is cut: the page must get a new ticket and resume.
    const key = 's3cret-key-for-the-test';
    const keyedFetch = (path, init = {}) => fetch(keyed.base + path, {...init, headers: {
      Authorization: `Bearer ${key}`, 'Content-Type': 'application/json'}});
    const created = await (await keyedFetch('/v1/sessions', {method: 'POST',
      body: JSON.stringify({name: 'keyed live', settings: {step_length_m: 0.75}})})).json();
    const csvRows = (name) => readFileSync(join(corridor, name), 'utf8').trim().split('\n')
      .filter((line) => /^[0-9.]/.test(line)).map((line) => line.split(',').map(Number))
      .map(([t, x, y, z]) => [Math.round(t * 1e9), x, y, z]);
    const corridorAccel = csvRows('accelerometer.csv');
    const corridorGyro = csvRows('gyroscope.csv');
    const second = (samples, i) => samples.filter(([t]) => t >= i * 1e9 && t < (i + 1) * 1e9);
    const postSecond = (i) => keyedFetch(`/v1/sessions/${created.id}/batches`, {method: 'POST',
      body: JSON.stringify({seq: i, accelerometer: second(corridorAccel, i),
                            gyroscope: second(corridorGyro, i)})});
    await postSecond(0);
    const seen = [];
    keyPage.on('request', (request) => seen.push({url: new URL(request.url()),
                                                  method: request.method(), at: Date.now()}));
    let cut = 0;
    await keyPage.route('**/events?*', (route) => (cut++ === 0 ? route.abort('connectionreset')
                                                              : route.continue()));
    await keyPage.goto(`${keyed.base}/#/session/${encodeURIComponent(created.id)}`);
    await keyPage.waitForSelector('#summary tr[data-field=steps] td');
    const liveStart = Date.now();
    const keyedSteps = () => keyPage.textContent('#summary tr[data-field=steps] td').then(Number);
    const keyedSeen = [await keyedSteps()];
    // Every third second posted, the page shows the steps its acknowledgement counted.
    for (let i = 1; i < 12; ++i) {
      const ack = await (await postSecond(i)).json();
      if (i % 3 !== 2) continue;
      await keyPage.waitForFunction((steps) => Number(document.querySelector(
        '#summary tr[data-field=steps] td').textContent) === steps, ack.steps);
      keyedSeen.push(await keyedSteps());
    }
    // The cut stream was opened again, with a new ticket.
    await waitUntil(() => seen.filter((r) => r.url.pathname.endsWith('/events')).length >= 2,
                    'the second event stream');
    const liveMs = Date.now() - liveStart;
    const whileLive = [...seen];
    await keyedFetch(`/v1/sessions/${created.id}/end`, {method: 'POST'});
    await keyPage.waitForFunction(
      () => document.getElementById('session-status').textContent === 'ended');
    const keyedFinal = await (await keyedFetch(`/v1/sessions/${created.id}`)).json();
    const keyedShown = await keyedSteps();
    const streams = whileLive.filter((r) => r.url.pathname.endsWith('/events'));
    const tickets = whileLive.filter((r) => r.url.pathname.endsWith('/events/ticket'));
    const ticketsInUrls = streams.map((r) => r.url.searchParams.get('ticket'));
    check(streams.length >= 2 && tickets.length >= 2 && tickets.every((r) => r.method === 'POST') &&
          ticketsInUrls.every((t) => /^[0-9a-f]{64}$/.test(t)) &&
          new Set(ticketsInUrls).size === ticketsInUrls.length,
          'live with a key: the stream opens with a read ticket, a new one after it was cut',
          `${streams.length} streams, ${tickets.length} tickets`);
    check(seen.every((r) => !r.url.href.includes(key)), 'live with a key: the key is in no URL');
    const stepFetches = whileLive.filter((r) => r.url.pathname.endsWith('/steps')).length;
    const summaries = whileLive.filter((r) => r.url.pathname.endsWith('/summary')).length;
    check(stepFetches === 1 && summaries <= 2 + Math.ceil(liveMs / 1000),
          'live with a key: no polling (steps fetched once; the summary at most once a second)',
          `${stepFetches} step fetches, ${summaries} summaries in ${(liveMs / 1000).toFixed(1)} s`);
    check(keyedSeen.some((n, i) => i > 0 && n > keyedSeen[i - 1]) && keyedSeen.at(-1) > 5 &&
          keyedShown === keyedFinal.summary.steps,
          'live with a key: steps grow as batches arrive, then the ended session',
          `${keyedSeen.join(' → ')} → ${keyedShown} (${keyedFinal.summary.steps} stored)`);
    await keyPage.close();
  } finally {
    keyed.child.kill('SIGTERM');
  }
} catch (error) {
  check(false, 'browser test ran to the end', error.stack);
} finally {
  await browser.close();
  server.child.kill('SIGTERM');
  rmSync(work, {recursive: true, force: true});
}

writeFileSync(join(args.artifacts, 'README.txt'),
              'Screenshots of the last browser test run (tests/browser/browser.test.mjs).\n');
console.log(`screenshots in ${args.artifacts}`);
console.log(failures ? `${failures} checks failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
