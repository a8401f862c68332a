// Feeding the decoder in slices: the whole file at once, chunk by chunk, byte by byte and in
// random slices give the same events and the same mesh; after every event (fed chunk by
// chunk) the mesh is that batch boundary's LOD (decodePm with maxFaces), a valid mesh.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { PmDecoder, decodePmSync } from '../src/pmstream.js';
import { FIXTURE, buildPm, chunks, draco, env, rng } from './helpers.js';

/** Feeds `bytes` in the slices given by `cuts` (offsets); returns events with the mesh's
 * checksum and counts right after each one. */
function feed(bytes, d, cuts) {
  const dec = new PmDecoder(d);
  const seen = [];
  let prev = 0;
  for (const cut of [...cuts, bytes.length]) {
    // A copy: the decoder must not keep (or depend on) the caller's buffer after push returns.
    const slice = bytes.slice(prev, cut);
    for (const ev of dec.push(slice)) {
      seen.push({ ev, checksum: dec.checksum(), vertices: dec.mesh.vertexCount, faces: dec.mesh.faceCount });
    }
    slice.fill(0xee);
    prev = cut;
  }
  for (const ev of dec.end()) seen.push({ ev, checksum: dec.checksum(), vertices: dec.mesh.vertexCount, faces: dec.mesh.faceCount });
  return { dec, seen };
}

function meshOf(dec) {
  const m = dec.mesh;
  return {
    positions: m.positions.slice(0, 3 * m.vertexCount),
    faces: m.faces.slice(0, 3 * m.faceCount),
  };
}

async function checkFeeding(bytes, what) {
  const d = await draco();
  const whole = feed(bytes, d, []);
  assert.equal(whole.dec.complete, true, `${what}: whole`);
  const events = whole.seen.map((s) => s.ev);
  const c = chunks(bytes);
  const chunkwise = feed(bytes, d, [8, ...c.map((x) => x.offset + 12 + x.length).slice(0, -1)]);
  assert.deepEqual(chunkwise.seen.map((s) => s.ev), events, `${what}: chunk by chunk`);
  // After each batch event the mesh is that boundary's LOD, as decodePm with maxFaces gives it.
  for (const s of chunkwise.seen) {
    if (s.ev.type !== 'batch') continue;
    const lod = decodePmSync(bytes, d, { maxFaces: s.ev.faces });
    assert.equal(lod.mesh.faceCount, s.faces);
    assert.equal(lod.mesh.vertexCount, s.vertices);
    assert.equal(lod.decoder.checksum(), s.checksum, `${what}: mesh after batch ${s.ev.index}`);
    assert.equal(s.vertices, s.ev.vertices);
    assert.equal(s.faces, s.ev.faces);
  }
  const bytewise = feed(bytes, d, Array.from({ length: bytes.length - 1 }, (_, i) => i + 1));
  assert.deepEqual(bytewise.seen.map((s) => s.ev), events, `${what}: byte by byte`);
  assert.deepEqual(bytewise.seen.map((s) => s.checksum), chunkwise.seen.map((s) => s.checksum));
  for (const seed of [1, 2, 3, 4]) {
    const r = rng(seed);
    const cuts = [];
    for (let pos = 0; ;) {
      // Mostly small slices, some large ones (across several chunks).
      pos += r() < 0.8 ? 1 + Math.floor(r() * 64) : 1 + Math.floor(r() * 20000);
      if (pos >= bytes.length) break;
      cuts.push(pos);
    }
    const random = feed(bytes, d, cuts);
    assert.deepEqual(random.seen.map((s) => s.ev), events, `${what}: random slices (seed ${seed})`);
    assert.deepEqual(meshOf(random.dec), meshOf(whole.dec));
  }
  assert.deepEqual(meshOf(bytewise.dec), meshOf(whole.dec));
  assert.deepEqual(meshOf(chunkwise.dec), meshOf(whole.dec));
  // Empty pushes change nothing.
  const dec = new PmDecoder(d);
  const evs = [];
  for (let i = 0; i < bytes.length; i += 4096) {
    evs.push(...dec.push(new Uint8Array(0)), ...dec.push(bytes.subarray(i, i + 4096)));
  }
  assert.deepEqual(evs, events);
}

test('fixture: whole, chunk by chunk, byte by byte and random slices agree', async () => {
  await checkFeeding(new Uint8Array(fs.readFileSync(FIXTURE)), 'fixture');
});

test('built sample (default and raw base + raw splits): feeding in slices agrees', async (t) => {
  if (!env.build) {
    t.skip('PM_BUILD is not set (the path of pmstream-build): skipped');
    return;
  }
  await checkFeeding(buildPm(env.sample, []).bytes, 'sample');
  await checkFeeding(buildPm(env.sample, ['--base-encoding', 'raw', '--vsplit-encoding', 'raw', '--bits', '20']).bytes, 'sample raw');
});

test('a stream resumed after a cut continues the same decoder (partial streams, 2.4 and 6.3)', async () => {
  const d = await draco();
  const bytes = new Uint8Array(fs.readFileSync(FIXTURE));
  const c = chunks(bytes);
  const dec = new PmDecoder(d);
  const cut = c[4].offset; // after batch 2
  const first = dec.push(bytes.subarray(0, cut));
  assert.deepEqual(first.map((e) => e.type), ['head', 'base', 'batch', 'batch']);
  assert.equal(dec.complete, false);
  assert.equal(dec.mesh.vertexCount, 52);
  const rest = dec.push(bytes.subarray(cut));
  assert.deepEqual(rest.map((e) => e.type), ['batch', 'batch', 'batch', 'batch', 'batch', 'done']);
  assert.equal(rest[rest.length - 1].checksumOk, true);
  assert.equal(dec.complete, true);
  assert.equal(dec.checksum(), dec.head.finestChecksum);
  // A partial stream ends cleanly on a chunk boundary.
  const partial = decodePmSync(bytes.subarray(0, cut), d);
  assert.equal(partial.complete, false);
  assert.equal(partial.checksumOk, false);
  assert.equal(partial.events[partial.events.length - 1].type, 'partial');
  assert.equal(partial.mesh.vertexCount, 52);
});
