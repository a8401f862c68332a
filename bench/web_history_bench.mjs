#!/usr/bin/env node
// The browser client's LOD moves: going to the middle batch of a received stream by decoding
// it again up to there (what the viewer's LOD slider did before) against PmDecoder's split
// history (goToLod down, and back to the finest LOD), and what the history costs a whole
// decode (decoders with and without it, alternating). All in this node process.
//
// Usage: node bench/web_history_bench.mjs [--runs N] MODEL.pm...
// Needs client/web's npm packages (scripts/setup.sh). Times are medians of N runs (default 7).

import fs from 'node:fs';
import { performance } from 'node:perf_hooks';
import { loadDracoNode } from '../client/web/src/draco_node.js';
import { PmDecoder, decodePmSync } from '../client/web/src/pmstream.js';

const argv = process.argv.slice(2);
let runs = 7;
const files = [];
for (let i = 0; i < argv.length; ++i) {
  if (argv[i] === '--runs') runs = Number(argv[++i]);
  else if (argv[i].startsWith('--')) throw new Error(`unknown option ${argv[i]}`);
  else files.push(argv[i]);
}
if (files.length === 0 || !(runs >= 1)) {
  console.error('usage: node bench/web_history_bench.mjs [--runs N] MODEL.pm...');
  process.exit(2);
}

const median = (xs) => [...xs].sort((a, b) => a - b)[xs.length >> 1];
const ms = (x) => x.toFixed(1);
function timed(fn) {
  const t0 = performance.now();
  fn();
  return performance.now() - t0;
}

const draco = await loadDracoNode();
console.log('| model | decode, plain / with history | to batch k of n: decode again | goToLod(k) | ' +
            'goToLod(n) | log |');
console.log('|---|---|---|---|---|---|');
for (const file of files) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const whole = { plain: [], history: [] };
  let dec = null;
  for (let r = 0; r < runs; r++) {
    for (const history of [false, true]) {
      const d = new PmDecoder(draco, { history });
      whole[history ? 'history' : 'plain'].push(timed(() => { d.push(bytes); d.end(); }));
      if (history) dec = d;
    }
  }
  if (!dec.complete) throw new Error(`${file}: the stream did not decode completely`);
  const n = dec.batches.length, k = n >> 1;
  const again = [], down = [], up = [];
  for (let r = 0; r < runs; r++) {
    again.push(timed(() => decodePmSync(bytes, draco, { maxFaces: dec.batches[k - 1].faces })));
    down.push(timed(() => dec.goToLod(k)));
    up.push(timed(() => dec.goToLod(n)));
  }
  if (dec.checksum() !== dec.head.finestChecksum) throw new Error(`${file}: not back at the finest LOD`);
  const logMb = (4 * dec._mesh.logLen) / 1e6;
  console.log(`| ${file.split('/').pop()} | ${ms(median(whole.plain))} / ${ms(median(whole.history))} ms | ` +
              `${k} of ${n}: ${ms(median(again))} ms | ${ms(median(down))} ms | ${ms(median(up))} ms | ` +
              `${logMb.toFixed(1)} MB |`);
}
