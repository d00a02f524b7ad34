// A small PNG reader for screenshots (8-bit RGB or RGBA, not interlaced, which is what Chromium
// writes): enough to check that a picture is not blank and holds a given colour. node's zlib only.
import {inflateSync} from 'node:zlib';

const SIGNATURE = Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]);

function paeth(a, b, c) {
  const p = a + b - c;
  const pa = Math.abs(p - a);
  const pb = Math.abs(p - b);
  const pc = Math.abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// Returns {width, height, channels, pixels} with pixels as RGB(A) bytes, row after row.
export function decodePng(buffer) {
  if (!buffer.subarray(0, 8).equals(SIGNATURE)) throw new Error('not a PNG file');
  let offset = 8;
  let header = null;
  const data = [];
  while (offset < buffer.length) {
    const length = buffer.readUInt32BE(offset);
    const type = buffer.toString('latin1', offset + 4, offset + 8);
    const body = buffer.subarray(offset + 8, offset + 8 + length);
    if (type === 'IHDR') {
      header = {width: body.readUInt32BE(0), height: body.readUInt32BE(4), depth: body[8],
                colour: body[9], interlace: body[12]};
    } else if (type === 'IDAT') {
      data.push(body);
    } else if (type === 'IEND') {
      break;
    }
    offset += 12 + length;
  }
  if (!header) throw new Error('PNG without IHDR');
  const channels = {2: 3, 6: 4}[header.colour];
  if (header.depth !== 8 || !channels || header.interlace !== 0) {
    throw new Error(`unsupported PNG: depth ${header.depth}, colour type ${header.colour}`);
  }
  const raw = inflateSync(Buffer.concat(data));
  const stride = header.width * channels;
  const pixels = Buffer.alloc(stride * header.height);
  for (let y = 0; y < header.height; ++y) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const out = y * stride;
    for (let i = 0; i < stride; ++i) {
      const left = i >= channels ? pixels[out + i - channels] : 0;
      const up = y > 0 ? pixels[out - stride + i] : 0;
      const upLeft = y > 0 && i >= channels ? pixels[out - stride + i - channels] : 0;
      let value = line[i];
      if (filter === 1) value += left;
      else if (filter === 2) value += up;
      else if (filter === 3) value += (left + up) >> 1;
      else if (filter === 4) value += paeth(left, up, upLeft);
      else if (filter !== 0) throw new Error(`bad PNG filter ${filter}`);
      pixels[out + i] = value & 0xff;
    }
  }
  return {width: header.width, height: header.height, channels, pixels};
}

// Luminance spread, the number of distinct colours (6 bits a channel) and how many pixels lie
// within `tolerance` of each colour in `count` ([r, g, b] each).
export function pictureStats(image, count = {}, tolerance = 40) {
  const {pixels, channels} = image;
  const n = image.width * image.height;
  let sum = 0;
  let sumSquares = 0;
  const colours = new Set();
  const counts = Object.fromEntries(Object.keys(count).map((name) => [name, 0]));
  for (let p = 0; p < n; ++p) {
    const r = pixels[p * channels];
    const g = pixels[p * channels + 1];
    const b = pixels[p * channels + 2];
    const luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    sum += luminance;
    sumSquares += luminance * luminance;
    colours.add(((r >> 2) << 12) | ((g >> 2) << 6) | (b >> 2));
    for (const [name, [cr, cg, cb]] of Object.entries(count)) {
      if (Math.abs(r - cr) + Math.abs(g - cg) + Math.abs(b - cb) <= tolerance) counts[name] += 1;
    }
  }
  const mean = sum / n;
  return {stddev: Math.sqrt(Math.max(0, sumSquares / n - mean * mean)), colours: colours.size,
          counts};
}
