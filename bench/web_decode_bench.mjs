#!/usr/bin/env node
// The browser client's decode time: pmstream's JavaScript decoder (client/web/src) on a whole
// .pm stream against Draco's own WebAssembly decoder (the one three.js ships, which a page
// would use for a single-rate Draco file) on the full mesh at the same quantization, both in
// this node process, and the two native command-line decoders for scale.
//
// Usage: node bench/web_decode_bench.mjs --build PMSTREAM_BUILD --client PMSTREAM_CLIENT
//                                        [--runs N] [--bits B] MESH...
// Needs client/web's npm packages (scripts/setup.sh) and Debian's draco_encoder/draco_decoder.
// Times are medians of N runs (default 9) after one warm-up; "cold" is the first decode in
// the process (the JIT not yet warm), which is what a page pays for its first model.

import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { performance } from 'node:perf_hooks';
import { loadDracoNode } from '../client/web/src/draco_node.js';
import { decodePmSync } from '../client/web/src/pmstream.js';

function parseArgs(argv) {
  const args = { runs: 9, bits: 14, meshes: [] };
  for (let i = 0; i < argv.length; ++i) {
    const a = argv[i];
    if (a === '--build') args.build = argv[++i];
    else if (a === '--client') args.client = argv[++i];
    else if (a === '--runs') args.runs = Number(argv[++i]);
    else if (a === '--bits') args.bits = Number(argv[++i]);
    else if (a.startsWith('--')) throw new Error(`unknown option ${a}`);
    else args.meshes.push(a);
  }
  if (!args.build || !args.client || args.meshes.length === 0 || !(args.runs >= 1)) {
    throw new Error('usage: web_decode_bench.mjs --build EXE --client EXE [--runs N] [--bits B] MESH...');
  }
  return args;
}

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

function timeIt(runs, fn) {
  const cold0 = performance.now();
  fn();
  const cold = performance.now() - cold0;
  const times = [];
  for (let r = 0; r < runs; ++r) {
    const t0 = performance.now();
    fn();
    times.push(performance.now() - t0);
  }
  return { cold, median: median(times) };
}

function timeProcess(runs, exe, argv) {
  const times = [];
  for (let r = 0; r < runs; ++r) {
    const t0 = performance.now();
    execFileSync(exe, argv, { stdio: 'ignore' });
    times.push(performance.now() - t0);
  }
  return median(times);
}

// Draco's full-mesh decode as a page would do it: the mesh, then its positions and faces.
function dracoDecode(draco, bytes) {
  const decoder = new draco.Decoder();
  const mesh = new draco.Mesh();
  try {
    const status = decoder.DecodeArrayToMesh(bytes, bytes.length, mesh);
    if (!status.ok()) throw new Error(`Draco: ${status.error_msg()}`);
    const attr = decoder.GetAttribute(mesh, decoder.GetAttributeId(mesh, draco.POSITION));
    const n = mesh.num_points() * 3;
    const ptr = draco._malloc(n * 4);
    decoder.GetAttributeDataArrayForAllPoints(mesh, attr, draco.DT_FLOAT32, n * 4, ptr);
    const positions = new Float32Array(draco.HEAPF32.buffer, ptr, n).slice();
    draco._free(ptr);
    const m = mesh.num_faces() * 3;
    const fptr = draco._malloc(m * 4);
    decoder.GetTrianglesUInt32Array(mesh, m * 4, fptr);
    const faces = new Uint32Array(draco.HEAPU32.buffer, fptr, m).slice();
    draco._free(fptr);
    return { positions, faces };
  } finally {
    draco.destroy(mesh);
    draco.destroy(decoder);
  }
}

const args = parseArgs(process.argv.slice(2));
const draco = await loadDracoNode();
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'pm-web-bench-'));
const rows = [];
try {
  for (const mesh of args.meshes) {
    const name = path.basename(mesh);
    const pm = path.join(tmp, 'm.pm'), drc = path.join(tmp, 'm.drc');
    execFileSync(args.build, [mesh, '-o', pm, '--bits', String(args.bits), '--quiet']);
    execFileSync('draco_encoder', ['-i', mesh, '-o', drc, '-qp', String(args.bits), '-cl', '7'],
      { stdio: 'ignore' });
    const pmBytes = new Uint8Array(fs.readFileSync(pm));
    const drcBytes = new Int8Array(fs.readFileSync(drc));
    let faces = 0;
    const js = timeIt(args.runs, () => { faces = decodePmSync(pmBytes, draco).decoder.mesh.faceCount; });
    const wasm = timeIt(args.runs, () => dracoDecode(draco, drcBytes));
    const out = path.join(tmp, 'out.ply');
    const native = timeProcess(args.runs, args.client, ['decode', pm, '-o', out]);
    const nativeDraco = timeProcess(args.runs, 'draco_decoder', ['-i', drc, '-o', out]);
    rows.push({ name, faces, pm: pmBytes.length, drc: drcBytes.length, js, wasm, native, nativeDraco });
  }
} finally {
  fs.rmSync(tmp, { recursive: true, force: true });
}

const f1 = (x) => x.toFixed(1);
console.log(`node ${process.version}, ${os.cpus()[0].model}, ${args.runs} runs, ${args.bits} bits\n`);
console.log('| mesh | faces | .pm bytes | Draco cl 7 bytes | JS .pm decode ms (cold) | Draco wasm ms (cold) | JS / wasm | pmstream-client decode ms | draco_decoder ms |');
console.log('|---|---|---|---|---|---|---|---|---|');
for (const r of rows) {
  console.log(`| ${r.name} | ${r.faces} | ${r.pm} | ${r.drc} | ${f1(r.js.median)} (${f1(r.js.cold)}) | ` +
    `${f1(r.wasm.median)} (${f1(r.wasm.cold)}) | ${(r.js.median / r.wasm.median).toFixed(2)}x | ` +
    `${f1(r.native)} | ${f1(r.nativeDraco)} |`);
}
