// Plots as SVG drawn at the container's pixel width (text stays readable on a phone): time
// series with axes, legend, threshold lines and event markers, and a trajectory in the plane with
// equal axes, start and end marks, step markers and a scale bar. No library: a few helpers.

const NS = 'http://www.w3.org/2000/svg';

export function svgElement(name, attributes = {}, parent = null) {
  const element = document.createElementNS(NS, name);
  for (const [key, value] of Object.entries(attributes)) element.setAttribute(key, value);
  if (parent) parent.append(element);
  return element;
}

function text(parent, x, y, content, attributes = {}) {
  const element = svgElement('text', {x, y, ...attributes}, parent);
  element.textContent = content;
  return element;
}

// 1, 2 or 5 times a power of ten, about span / count.
export function niceStep(span, count = 5) {
  if (!(span > 0)) return 1;
  const raw = span / count;
  const power = 10 ** Math.floor(Math.log10(raw));
  const fraction = raw / power;
  return (fraction < 1.5 ? 1 : fraction < 3.5 ? 2 : fraction < 7.5 ? 5 : 10) * power;
}

export function ticks(min, max, count = 5) {
  const step = niceStep(max - min, count);
  const values = [];
  for (let v = Math.ceil(min / step) * step; v <= max + step * 1e-9; v += step) {
    values.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  }
  return values;
}

export function formatNumber(value, step) {
  const decimals = Math.max(0, Math.min(6, -Math.floor(Math.log10(step) + 1e-9)));
  return value.toFixed(decimals).replace('-', '−');
}

function extent(arrays, fallback) {
  let min = Infinity;
  let max = -Infinity;
  for (const values of arrays) {
    for (const v of values) {
      if (Number.isFinite(v)) {
        if (v < min) min = v;
        if (v > max) max = v;
      }
    }
  }
  if (min === Infinity) return fallback;
  if (min === max) return [min - 1, max + 1];
  return [min, max];
}

function plotWidth(container) {
  return Math.max(280, Math.round(container.clientWidth || 640));
}

// Draws into `container` (emptied first) and returns the svg. options:
//   series: [{name, color, xs, ys, width?, opacity?, dash?}], xDomain?, yDomain?, xLabel, yLabel,
//   hlines: [{y, label, color, dash?}], markers: [{x, color?}] (vertical ticks at the bottom),
//   band: [x0, x1] (a shaded window), height?, kind (a class name for tests and CSS),
//   onPointer(x) (a click or tap at data x).
export function timeSeries(container, options) {
  const width = plotWidth(container);
  const height = options.height ?? Math.round(Math.min(320, Math.max(200, width * 0.45)));
  const margin = {left: 56, right: 12, top: 22, bottom: 34};
  const innerW = width - margin.left - margin.right;
  const innerH = height - margin.top - margin.bottom;
  const series = options.series.filter((s) => s.xs.length > 0);
  const xDomain = options.xDomain ?? extent(series.map((s) => s.xs), [0, 1]);
  let yDomain = options.yDomain;
  if (!yDomain) {
    const extras = [(options.hlines ?? []).map((h) => h.y)];
    const [lo, hi] = extent([...series.map((s) => s.ys), ...extras], [0, 1]);
    const pad = (hi - lo) * 0.06;
    yDomain = [lo - pad, hi + pad];
  }
  const sx = (x) => margin.left + ((x - xDomain[0]) / (xDomain[1] - xDomain[0])) * innerW;
  const sy = (y) => margin.top + (1 - (y - yDomain[0]) / (yDomain[1] - yDomain[0])) * innerH;

  const svg = svgElement('svg', {
    class: `plot ${options.kind ?? ''}`, viewBox: `0 0 ${width} ${height}`,
    width, height, role: 'img', 'aria-label': options.label ?? options.yLabel ?? 'plot',
  });
  const clipId = `clip-${Math.random().toString(36).slice(2)}`;
  const clip = svgElement('clipPath', {id: clipId}, svgElement('defs', {}, svg));
  svgElement('rect', {x: margin.left, y: margin.top, width: innerW, height: innerH}, clip);

  const grid = svgElement('g', {class: 'grid'}, svg);
  const axis = svgElement('g', {class: 'axis'}, svg);
  const xStep = niceStep(xDomain[1] - xDomain[0], Math.max(2, Math.floor(innerW / 80)));
  for (const x of ticks(xDomain[0], xDomain[1], Math.max(2, Math.floor(innerW / 80)))) {
    svgElement('line', {x1: sx(x), x2: sx(x), y1: margin.top, y2: margin.top + innerH}, grid);
    text(axis, sx(x), height - margin.bottom + 14, formatNumber(x, xStep),
         {'text-anchor': 'middle'});
  }
  const yCount = Math.max(2, Math.floor(innerH / 45));
  const yStep = niceStep(yDomain[1] - yDomain[0], yCount);
  for (const y of ticks(yDomain[0], yDomain[1], yCount)) {
    svgElement('line', {x1: margin.left, x2: margin.left + innerW, y1: sy(y), y2: sy(y)}, grid);
    text(axis, margin.left - 6, sy(y) + 4, formatNumber(y, yStep), {'text-anchor': 'end'});
  }
  svgElement('rect', {x: margin.left, y: margin.top, width: innerW, height: innerH,
                      fill: 'none', stroke: '#9aa5b4'}, axis);
  if (options.xLabel) {
    text(axis, margin.left + innerW / 2, height - 4, options.xLabel, {'text-anchor': 'middle'});
  }
  if (options.yLabel) text(axis, 4, 14, options.yLabel);

  const plotArea = svgElement('g', {'clip-path': `url(#${clipId})`}, svg);
  if (options.band) {
    const [b0, b1] = options.band;
    svgElement('rect', {class: 'band', x: sx(b0), y: margin.top,
                        width: Math.max(2, sx(b1) - sx(b0)), height: innerH, fill: '#1f5fbf',
                        opacity: 0.12}, plotArea);
  }
  for (const line of options.hlines ?? []) {
    svgElement('line', {class: 'hline', x1: margin.left, x2: margin.left + innerW, y1: sy(line.y),
                        y2: sy(line.y), stroke: line.color ?? '#a4161a',
                        'stroke-dasharray': line.dash ?? '6 4'}, plotArea);
    text(plotArea, margin.left + innerW - 4, sy(line.y) - 4, line.label,
         {'text-anchor': 'end', style: `fill:${line.color ?? '#a4161a'}`});
  }
  for (const s of series) {
    // Thin out to about two points per pixel: the shape stays, the DOM stays small.
    const every = Math.max(1, Math.floor(s.xs.length / (innerW * 2)));
    let d = '';
    let pen = false;
    for (let i = 0; i < s.xs.length; i += every) {
      const y = s.ys[i];
      if (!Number.isFinite(y)) {
        pen = false;
        continue;
      }
      d += `${pen ? 'L' : 'M'}${sx(s.xs[i]).toFixed(1)},${sy(y).toFixed(1)}`;
      pen = true;
    }
    svgElement('path', {class: 'series', 'data-series': s.name, d, fill: 'none', stroke: s.color,
                        'stroke-width': s.width ?? 1.6, opacity: s.opacity ?? 1,
                        'stroke-dasharray': s.dash ?? 'none', 'stroke-linejoin': 'round'},
               plotArea);
  }
  if (options.markers?.length) {
    const marks = svgElement('g', {class: 'markers'}, plotArea);
    for (const marker of options.markers) {
      const x = sx(marker.x);
      svgElement('line', {class: 'marker', x1: x, x2: x, y1: margin.top + innerH - 10,
                          y2: margin.top + innerH, stroke: marker.color ?? '#2b7a3d',
                          'stroke-width': 1.5}, marks);
      if (marker.y !== undefined) {
        svgElement('circle', {class: 'marker-point', cx: x, cy: sy(marker.y), r: 3,
                              fill: marker.color ?? '#2b7a3d'}, marks);
      }
    }
  }
  const legend = svgElement('g', {class: 'legend'}, svg);
  let lx = Math.max(margin.left + 4, 16 + (options.yLabel ?? '').length * 6.5);
  for (const s of series.filter((entry) => entry.name)) {
    svgElement('rect', {x: lx, y: 6, width: 12, height: 3, fill: s.color}, legend);
    const label = text(legend, lx + 16, 12, s.name);
    lx += 24 + s.name.length * 6.5;
    label.setAttribute('data-last', String(s.ys[s.ys.length - 1]));
  }
  if (options.onPointer) {
    svg.style.cursor = 'crosshair';
    svg.addEventListener('click', (event) => {
      const box = svg.getBoundingClientRect();
      const px = ((event.clientX - box.left) / box.width) * width;
      const x = xDomain[0] + ((px - margin.left) / innerW) * (xDomain[1] - xDomain[0]);
      options.onPointer(Math.min(xDomain[1], Math.max(xDomain[0], x)));
    });
  }
  svg.dataset.points = String(series.reduce((n, s) => n + s.xs.length, 0));
  container.replaceChildren(svg);
  return svg;
}

// The step track in the plane, x to the right and y up with the same metres per pixel on both
// axes. steps: [{x, y}] positions after each step; the track starts at the origin.
export function trajectory(container, steps, {label = 'trajectory'} = {}) {
  const width = plotWidth(container);
  const points = [{x: 0, y: 0}, ...steps];
  const [x0, x1] = extent([points.map((p) => p.x)], [-1, 1]);
  const [y0, y1] = extent([points.map((p) => p.y)], [-1, 1]);
  const spanX = Math.max(x1 - x0, 2);
  const spanY = Math.max(y1 - y0, 2);
  // Taller than wide for a walk that is: up to 1.2× the width, at least 220 px.
  const margin = 28;
  const innerW = width - 2 * margin;
  const aspect = Math.min(1.2, Math.max(0.45, spanY / spanX));
  const height = Math.round(Math.max(220, innerW * aspect) + 2 * margin);
  const innerH = height - 2 * margin;
  const scale = Math.min(innerW / (spanX * 1.08), innerH / (spanY * 1.08));  // px per metre
  const cx = (x0 + x1) / 2;
  const cy = (y0 + y1) / 2;
  const sx = (x) => width / 2 + (x - cx) * scale;
  const sy = (y) => height / 2 - (y - cy) * scale;

  const svg = svgElement('svg', {class: 'plot trajectory', viewBox: `0 0 ${width} ${height}`,
                                 width, height, role: 'img', 'aria-label': label});
  svg.dataset.pxPerM = String(scale);
  const grid = svgElement('g', {class: 'grid'}, svg);
  const gridStep = niceStep(Math.max(innerW, innerH) / scale, 6);
  for (let gx = Math.floor((cx - width / 2 / scale) / gridStep) * gridStep; sx(gx) <= width;
       gx += gridStep) {
    svgElement('line', {x1: sx(gx), x2: sx(gx), y1: 0, y2: height}, grid);
  }
  for (let gy = Math.floor((cy - height / 2 / scale) / gridStep) * gridStep; sy(gy) >= 0;
       gy += gridStep) {
    svgElement('line', {x1: 0, x2: width, y1: sy(gy), y2: sy(gy)}, grid);
  }
  const d = points.map((p, i) => `${i ? 'L' : 'M'}${sx(p.x).toFixed(1)},${sy(p.y).toFixed(1)}`);
  svgElement('path', {class: 'track', d: d.join(''), fill: 'none', stroke: '#1f5fbf',
                      'stroke-width': 2, 'stroke-linejoin': 'round'}, svg);
  const marks = svgElement('g', {class: 'steps'}, svg);
  const radius = steps.length > 400 ? 1.2 : 2.2;
  for (const p of steps) {
    svgElement('circle', {class: 'step', cx: sx(p.x).toFixed(1), cy: sy(p.y).toFixed(1), r: radius,
                          fill: '#1f5fbf'}, marks);
  }
  const end = points[points.length - 1];
  svgElement('circle', {class: 'start', cx: sx(0), cy: sy(0), r: 6, fill: '#2b7a3d'}, svg);
  text(svg, sx(0) + 9, sy(0) + 4, 'start', {style: 'fill:#2b7a3d'});
  svgElement('rect', {class: 'end', x: sx(end.x) - 5, y: sy(end.y) - 5, width: 10, height: 10,
                      fill: '#a4161a'}, svg);
  const endLabel = text(svg, sx(end.x) + 9, sy(end.y) + 4,
                        `end (${end.x.toFixed(2)}, ${end.y.toFixed(2)}) m`,
                        {class: 'end-label', style: 'fill:#a4161a'});
  if (sx(end.x) > width * 0.6) {
    endLabel.setAttribute('x', sx(end.x) - 9);
    endLabel.setAttribute('text-anchor', 'end');
  }
  // Scale bar: a round length about a fifth of the width, bottom left.
  const barM = niceStep(innerW / scale, 4);
  const barPx = barM * scale;
  const bar = svgElement('g', {class: 'scale-bar'}, svg);
  const by = height - 12;
  svgElement('path', {d: `M${margin},${by - 5}V${by}H${margin + barPx}V${by - 5}`, fill: 'none',
                      stroke: '#1d2430', 'stroke-width': 1.5}, bar);
  text(bar, margin + barPx / 2, by - 8, `${formatNumber(barM, barM)} m`,
       {'text-anchor': 'middle', style: 'fill:#1d2430'});
  bar.dataset.metres = String(barM);
  bar.dataset.pixels = String(barPx);
  // North-up reminder: y is the phone's initial forward direction.
  text(svg, width - 6, 14, '↑ y: initial heading', {'text-anchor': 'end'});
  container.replaceChildren(svg);
  return svg;
}
