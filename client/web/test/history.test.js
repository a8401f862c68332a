// The split history (PmDecoder option history, Mesh.goToVertices): after moving to any batch
// boundary received, in any order, the mesh is exactly the LOD a fresh decode stopped there
// gives (positions, faces, checksum); batches that arrive while the mesh is coarsened still
// apply to the finest mesh; a batch that fails leaves the history usable.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { PmDecoder, PmError, decodePmSync } from '../src/pmstream.js';
import { FIXTURE, buildPm, chunks, draco, env, fixCrc, rng } from './helpers.js';

function meshOf(dec) {
  const m = dec.mesh;
  return {
    positions: Array.from(dec._mesh.positions.subarray(0, 3 * m.vertexCount)),
    faces: Array.from(m.faces.subarray(0, 3 * m.faceCount)),
  };
}

/** The LOD after each batch boundary (0: base), from fresh decodes stopped there. */
function lodsOf(bytes, d) {
  const whole = decodePmSync(bytes, d);
  const lods = [];
  for (let k = 0; k <= whole.batches.length; k++) {
    const faces = k === 0 ? whole.head.baseFaces : whole.batches[k - 1].faces;
    const lod = decodePmSync(bytes, d, { maxFaces: faces });
    lods.push({ ...meshOf(lod.decoder), checksum: lod.decoder.checksum() });
  }
  return lods;
}

async function checkHistory(bytes, what) {
  const d = await draco();
  const lods = lodsOf(bytes, d);
  const dec = new PmDecoder(d, { history: true });
  const events = [...dec.push(bytes), ...dec.end()];
  assert.equal(dec.complete, true, what);
  // Every split as the batches applied it, (vs, vt) pairs: what a move between two LODs
  // must report it undid or redid.
  const applied = [];
  for (const e of events) if (e.type === 'batch') applied.push(...e.splits);
  const baseVertices = dec.head.baseVertices;
  const last = lods.length - 1;
  assert.ok(last >= 2, `${what}: needs at least two batches`);
  // Every boundary down from the finest, then up from the base, then a random walk.
  const order = [];
  for (let k = last; k >= 0; k--) order.push(k);
  for (let k = 1; k <= last; k++) order.push(k);
  const r = rng(7);
  for (let i = 0; i < 40; i++) order.push(Math.floor(r() * (last + 1)));
  order.push(last);
  for (const k of order) {
    const from = dec.mesh.vertexCount;
    const got = dec.goToLod(k);
    const lo = Math.min(from, got.vertices) - baseVertices, hi = Math.max(from, got.vertices) - baseVertices;
    assert.deepEqual(Array.from(got.splits), applied.slice(2 * lo, 2 * hi),
      `${what}: the splits moved from ${from} to ${got.vertices} vertices, in the order applied`);
    assert.equal(got.faces, lods[k].faces.length / 3, `${what}: faces at ${k}`);
    assert.equal(dec.checksum(), lods[k].checksum, `${what}: checksum at ${k}`);
    const m = meshOf(dec);
    assert.deepEqual(m.faces, lods[k].faces, `${what}: faces at ${k}`);
    assert.deepEqual(m.positions, lods[k].positions, `${what}: positions at ${k}`);
  }
  assert.equal(dec.checksum(), dec.head.finestChecksum, `${what}: back at the finest mesh`);
  assert.throws(() => dec.goToLod(last + 1), PmError);
  assert.throws(() => dec.goToLod(-1), PmError);
  return lods;
}

test('goToLod reaches every batch boundary exactly (mixed raw and coded batches)', async () => {
  await checkHistory(new Uint8Array(fs.readFileSync(FIXTURE)), 'fixture');
});

test('goToLod on the sample and the corpus meshes', async (t) => {
  if (!env.build) return t.skip('PM_BUILD is not set (the path of pmstream-build): skipped');
  await checkHistory(buildPm(env.sample).bytes, 'sample');
  if (!env.meshes) return;
  for (const name of ['fandisk.ply', 'truck.ply']) {
    await checkHistory(buildPm(path.join(env.meshes, name)).bytes, name);
  }
});

test('batches that arrive while the mesh is coarsened apply to the finest mesh', async () => {
  const d = await draco();
  const bytes = new Uint8Array(fs.readFileSync(FIXTURE));
  const c = chunks(bytes);
  const vspl = c.filter((x) => x.type === 'VSPL');
  const cut = vspl[Math.floor(vspl.length / 2)].offset;
  const dec = new PmDecoder(d, { history: true });
  dec.push(bytes.subarray(0, cut));
  const received = dec.batches.length;
  dec.goToLod(0);
  dec.push(bytes.subarray(cut));
  dec.end();
  assert.equal(dec.complete, true);
  assert.equal(dec.checksumOk, true);
  assert.ok(dec.batches.length > received);
  dec.goToLod(1);
  const lod1 = decodePmSync(bytes, d, { maxFaces: dec.batches[0].faces });
  assert.equal(dec.checksum(), lod1.decoder.checksum());
});

test('a batch that fails leaves the history at the last boundary, still usable', async () => {
  const d = await draco();
  const bytes = new Uint8Array(fs.readFileSync(FIXTURE));
  const vspl = chunks(bytes).filter((x) => x.type === 'VSPL');
  const bad = bytes.slice();
  const target = vspl[vspl.length - 1];
  // Scramble the second half of the last batch's payload, its CRC fixed: the header and the
  // first records are intact, so some splits apply before the batch fails.
  for (let i = target.length >> 1; i < target.length; i++) bad[target.offset + 8 + i] ^= 0x5a;
  fixCrc(bad, target.offset);
  const lods = lodsOf(bytes, d);
  const dec = new PmDecoder(d, { history: true });
  assert.throws(() => dec.push(bad), PmError);
  const k = dec.batches.length;
  assert.equal(k, vspl.length - 1, 'the batches before the scrambled one were applied');
  assert.equal(dec.checksum(), lods[k].checksum);
  dec.goToLod(0);
  assert.equal(dec.checksum(), lods[0].checksum);
  dec.goToLod(k);
  assert.equal(dec.checksum(), lods[k].checksum);
});

test('goToLod without the history option is refused', async () => {
  const d = await draco();
  const dec = new PmDecoder(d);
  dec.push(new Uint8Array(fs.readFileSync(FIXTURE)));
  assert.throws(() => dec.goToLod(0), /history/);
});
