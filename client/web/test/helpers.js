// Shared helpers of the decoder's node tests: the real tools (from the environment), .pm
// files built in a temp dir, the C++ client's decodes (binary PLY) and chunk surgery.
//
// Environment: PM_BUILD (pmstream-build), PM_CLIENT (pmstream-client), PM_SAMPLE (a PLY,
// default data/bunny-lowres.ply), PMSTREAM_TEST_MESHES (optional: the real-mesh corpus).
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { loadDracoNode } from '../src/draco_node.js';
import { crc32c } from '../src/pmstream.js';

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
export const FIXTURE = path.join(ROOT, 'tests', 'tools', 'reference_mixed_encodings.pm.bin');

export const env = {
  build: process.env.PM_BUILD || null,
  client: process.env.PM_CLIENT || null,
  sample: process.env.PM_SAMPLE || path.join(ROOT, 'data', 'bunny-lowres.ply'),
  meshes: process.env.PMSTREAM_TEST_MESHES || null,
};

/** Skips the test (with a message saying why) unless PM_BUILD (and PM_CLIENT if asked) are set. */
export function needTools(t, { client = false } = {}) {
  if (!env.build) {
    t.skip('PM_BUILD is not set (the path of pmstream-build): skipped');
    return false;
  }
  if (client && !env.client) {
    t.skip('PM_CLIENT is not set (the path of pmstream-client): skipped');
    return false;
  }
  return true;
}

let tmpRoot = null;
export function tmpPath(name) {
  if (!tmpRoot) {
    tmpRoot = fs.mkdtempSync(path.join(os.tmpdir(), 'pm-js-test-'));
    process.on('exit', () => fs.rmSync(tmpRoot, { recursive: true, force: true }));
  }
  return path.join(tmpRoot, name);
}

let buildCounter = 0;
/** Builds a .pm of `input` with pmstream-build and the given options; returns its bytes and path. */
export function buildPm(input, options = []) {
  const out = tmpPath(`b${buildCounter++}.pm`);
  execFileSync(env.build, [input, '-o', out, '--quiet', ...options], { stdio: ['ignore', 'pipe', 'pipe'] });
  return { path: out, bytes: new Uint8Array(fs.readFileSync(out)) };
}

export function writeTmp(name, bytes) {
  const p = tmpPath(name);
  fs.writeFileSync(p, bytes);
  return p;
}

export function clientInfo(pm) {
  return JSON.parse(execFileSync(env.client, ['info', pm, '--json'], { maxBuffer: 1 << 26 }).toString());
}

/** pmstream-client decode PM [--faces N] -o OUT.ply: the mesh in model units (float32), faces. */
export function clientDecode(pm, faces) {
  const out = tmpPath(`d${buildCounter++}.ply`);
  const args = ['decode', pm, '-o', out];
  if (faces !== undefined) args.push('--faces', String(faces));
  execFileSync(env.client, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  const ply = readPly(fs.readFileSync(out));
  fs.rmSync(out);
  return ply;
}

/** Exit status and stderr of a command that may fail. */
export function runStatus(cmd, args) {
  try {
    execFileSync(cmd, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    return { status: 0, stderr: '' };
  } catch (e) {
    return { status: e.status, stderr: String(e.stderr) };
  }
}

const PLY_SIZES = {
  char: 1, int8: 1, uchar: 1, uint8: 1, short: 2, int16: 2, ushort: 2, uint16: 2,
  int: 4, int32: 4, uint: 4, uint32: 4, float: 4, float32: 4, double: 8, float64: 8,
};

function plyRead(dv, pos, type) {
  switch (type) {
    case 'char': case 'int8': return dv.getInt8(pos);
    case 'uchar': case 'uint8': return dv.getUint8(pos);
    case 'short': case 'int16': return dv.getInt16(pos, true);
    case 'ushort': case 'uint16': return dv.getUint16(pos, true);
    case 'int': case 'int32': return dv.getInt32(pos, true);
    case 'uint': case 'uint32': return dv.getUint32(pos, true);
    case 'float': case 'float32': return dv.getFloat32(pos, true);
    case 'double': case 'float64': return dv.getFloat64(pos, true);
    default: throw new Error(`PLY type ${type}`);
  }
}

/** A binary little-endian PLY: {positions: Float32Array (x y z), faces: Uint32Array (triangles)}. */
export function readPly(buf) {
  const bytes = new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
  const text = Buffer.from(bytes.subarray(0, Math.min(bytes.length, 4096))).toString('latin1');
  const endIdx = text.indexOf('end_header');
  if (endIdx < 0) throw new Error('PLY without end_header');
  const bodyStart = text.indexOf('\n', endIdx) + 1;
  const elements = [];
  let format = null;
  for (const line of text.slice(0, endIdx).split(/\r?\n/)) {
    const w = line.trim().split(/\s+/);
    if (w[0] === 'format') format = w[1];
    else if (w[0] === 'element') elements.push({ name: w[1], count: Number(w[2]), props: [] });
    else if (w[0] === 'property') elements[elements.length - 1].props.push(w.slice(1));
  }
  if (format !== 'binary_little_endian') throw new Error(`PLY format ${format}`);
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let pos = bodyStart;
  let positions = null, faces = null;
  for (const el of elements) {
    if (el.name === 'vertex') positions = new Float32Array(3 * el.count);
    if (el.name === 'face') faces = new Uint32Array(3 * el.count);
    for (let i = 0; i < el.count; i++) {
      for (const prop of el.props) {
        if (prop[0] === 'list') {
          const n = plyRead(dv, pos, prop[1]);
          pos += PLY_SIZES[prop[1]];
          if (el.name === 'face' && n !== 3) throw new Error('PLY face is not a triangle');
          for (let k = 0; k < n; k++) {
            const v = plyRead(dv, pos, prop[2]);
            pos += PLY_SIZES[prop[2]];
            if (el.name === 'face') faces[3 * i + k] = v;
          }
        } else {
          const v = plyRead(dv, pos, prop[0]);
          pos += PLY_SIZES[prop[0]];
          const axis = { x: 0, y: 1, z: 2 }[prop[1]];
          if (el.name === 'vertex' && axis !== undefined) positions[3 * i + axis] = v;
        }
      }
    }
  }
  return { positions, faces };
}

export async function draco() {
  return loadDracoNode();
}

/** The chunks of a stream: [{type, offset, length}] (offset of the chunk, payload length). */
export function chunks(bytes) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const out = [];
  for (let pos = 8; pos + 8 <= bytes.length;) {
    const length = dv.getUint32(pos + 4, true);
    out.push({ type: String.fromCharCode(...bytes.subarray(pos, pos + 4)), offset: pos, length });
    pos += 12 + length;
  }
  return out;
}

/** A chunk (type, length, payload, CRC-32C). */
export function makeChunk(type, payload) {
  const out = new Uint8Array(12 + payload.length);
  for (let i = 0; i < 4; i++) out[i] = type.charCodeAt(i);
  new DataView(out.buffer).setUint32(4, payload.length, true);
  out.set(payload, 8);
  new DataView(out.buffer).setUint32(8 + payload.length, crc32c(out, 0, 0, 8 + payload.length), true);
  return out;
}

/** Recomputes the CRC of the chunk at `offset` of a stream (in place). */
export function fixCrc(bytes, offset) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const length = dv.getUint32(offset + 4, true);
  dv.setUint32(offset + 8 + length, crc32c(bytes, 0, offset, offset + 8 + length), true);
  return bytes;
}

export function concat(...parts) {
  const out = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  let o = 0;
  for (const p of parts) {
    out.set(p, o);
    o += p.length;
  }
  return out;
}

/** A deterministic PRNG (mulberry32). */
export function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** An icosphere subdivided `levels` times, as an ASCII PLY (a small closed manifold mesh). */
export function icospherePly(levels) {
  const t = (1 + Math.sqrt(5)) / 2;
  let v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t],
    [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]];
  let f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
    [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
    [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]];
  for (let l = 0; l < levels; l++) {
    const mid = new Map();
    const m = (a, b) => {
      const key = a < b ? `${a},${b}` : `${b},${a}`;
      if (!mid.has(key)) {
        mid.set(key, v.length);
        v.push([(v[a][0] + v[b][0]) / 2, (v[a][1] + v[b][1]) / 2, (v[a][2] + v[b][2]) / 2]);
      }
      return mid.get(key);
    };
    const nf = [];
    for (const [a, b, c] of f) {
      const ab = m(a, b), bc = m(b, c), ca = m(c, a);
      nf.push([a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]);
    }
    f = nf;
  }
  // Onto the sphere, with a bump so that the collapses are not all alike.
  v = v.map(([x, y, z]) => {
    const r = Math.hypot(x, y, z);
    const s = (1 + 0.2 * Math.sin(3 * x / r) * Math.cos(2 * y / r)) / r;
    return [x * s, y * s, z * s];
  });
  const lines = ['ply', 'format ascii 1.0', `element vertex ${v.length}`, 'property float x',
    'property float y', 'property float z', `element face ${f.length}`,
    'property list uchar int vertex_indices', 'end_header'];
  for (const p of v) lines.push(p.map((c) => c.toFixed(6)).join(' '));
  for (const q of f) lines.push(`3 ${q.join(' ')}`);
  return lines.join('\n') + '\n';
}
