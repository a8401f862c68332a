#!/usr/bin/env node
// node client/web/src/pm_decode_cli.js MODEL.pm [--faces N] [--json] [--repeat R]
// Decodes a .pm file with the JavaScript decoder and prints a summary (like
// `pm_reference.py decode`): batches, vertices, faces, checksum, decode time in ms.
// --repeat R decodes R times and reports the fastest (timing). Exit 0 ok, 1 bad input, 2 usage.
import fs from 'node:fs';
import { performance } from 'node:perf_hooks';
import { PmError, decodePmSync } from './pmstream.js';
import { loadDracoNode } from './draco_node.js';

function usage(msg) {
  if (msg) process.stderr.write(`pm_decode_cli: ${msg}\n`);
  process.stderr.write('usage: node pm_decode_cli.js MODEL.pm [--faces N] [--json] [--repeat R]\n');
  process.exit(2);
}

const args = process.argv.slice(2);
let file = null, faces, json = false, repeat = 1;
for (let i = 0; i < args.length; i++) {
  const a = args[i];
  if (a === '--faces' || a === '--repeat') {
    const v = args[++i];
    if (v === undefined || !/^\d+$/.test(v)) usage(`${a} needs a number`);
    if (a === '--faces') faces = Number(v); else repeat = Math.max(1, Number(v));
  } else if (a === '--json') json = true;
  else if (a === '-h' || a === '--help') usage();
  else if (a.startsWith('-')) usage(`unknown option ${a}`);
  else if (file) usage('more than one file');
  else file = a;
}
if (!file) usage('no .pm file given');

try {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const draco = await loadDracoNode();
  let out, best = Infinity;
  for (let r = 0; r < repeat; r++) {
    const t0 = performance.now();
    out = decodePmSync(bytes, draco, { maxFaces: faces });
    best = Math.min(best, performance.now() - t0);
  }
  const { head, mesh, batches } = out;
  if (faces === undefined && !out.complete) {
    process.stderr.write('pm_decode_cli: warning: partial stream (no DONE), checksum not verified\n');
  }
  const state = out.checksumOk ? 'checksum ok'
    : `partial: ${mesh.vertexCount - head.baseVertices} of ${head.vsplitCount} splits`;
  console.log(`batches ${batches.length}/${head.batchCount}, vertices ${mesh.vertexCount}, ` +
              `faces ${mesh.faceCount}, ${state}, ${best.toFixed(1)} ms`);
  if (json) {
    console.log(JSON.stringify({
      complete: out.complete, checksum_ok: out.checksumOk, vertices: mesh.vertexCount,
      faces: mesh.faceCount, checksum: out.decoder.checksum(), ms: best,
      batches: batches.map((b) => ({
        first_index: b.first, count: b.count, vertices_after: b.vertices, faces_after: b.faces,
        encoding: b.encoding, error_after: b.errorQuadric, error_model_after: b.error,
      })),
    }));
  }
} catch (e) {
  if (e instanceof PmError || e.code === 'ENOENT') {
    process.stderr.write(`pm_decode_cli: error: ${e.message}\n`);
    process.exit(1);
  }
  throw e;
}
