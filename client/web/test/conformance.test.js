// The JavaScript decoder against the real tools: every .pm variant pmstream-build writes
// (every VSPL encoding 0 to 6, raw and Draco bases, 8 to 24 bits) decodes to the finest
// checksum of HEAD with the batch table of `pmstream-client info --json`, and intermediate
// LODs equal `pmstream-client decode --faces N` (positions in model units bit for bit, faces in
// order). With PMSTREAM_TEST_MESHES, the real-mesh corpus too.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { performance } from 'node:perf_hooks';
import { decodePm, decodePmSync } from '../src/pmstream.js';
import {
  FIXTURE, buildPm, clientDecode, clientInfo, draco, env, needTools,
} from './helpers.js';

// pmstream-build options that change the coded bytes (as tests/tools/reference_decoder_test.py)
// and the older formats (--format 1.M writes only 1.M's encodings).
const VARIANTS = [
  { options: [], encodings: [6] },
  { options: ['--lattice', '4', '--base-encoding', 'raw'] },
  { options: ['--lattice', '6', '--base-faces', '400', '--metric', 'average'] },
  { options: ['--mode', 'segment', '--bits', '8'], encodings: [5] },
  { options: ['--mode', 'half', '--vsplit-encoding', 'raw'], encodings: [0] },
  { options: ['--bits', '24', '--fast'] },
  { options: ['--format', '1.0'], encodings: [0] },
  { options: ['--format', '1.1'], encodings: [1] },
  { options: ['--format', '1.2'], encodings: [2] },
  { options: ['--format', '1.3'], encodings: [3] },
  { options: ['--format', '1.4'], encodings: [4] },
  { options: ['--format', '1.4', '--mode', 'segment'], encodings: [5] },
];

/** The batch rows of `info --json` (vertices, faces, error, error_model), base row left out. */
function infoBatches(info) {
  return info.lods.filter((r) => r.batch !== 'base').map((r) => [r.vertices, r.faces, r.error, r.error_model]);
}

function jsBatches(out) {
  return out.batches.map((b) => [b.vertices, b.faces, b.errorQuadric, b.error]);
}

/** Checks a full decode against HEAD and `info --json`; returns the decode. */
async function checkFull(pm, dracoModule) {
  const out = await decodePm(pm.bytes, dracoModule);
  assert.equal(out.complete, true, `${pm.path}: not complete`);
  assert.equal(out.checksumOk, true);
  assert.equal(out.decoder.checksum(), out.head.finestChecksum);
  assert.equal(out.mesh.vertexCount, out.head.fullVertices);
  assert.equal(out.mesh.faceCount, out.head.fullFaces);
  const info = clientInfo(pm.path);
  assert.deepEqual(jsBatches(out), infoBatches(info), `${pm.path}: batch table differs from info --json`);
  return out;
}

/** The JS mesh equals the client's PLY: same counts, float32 positions bit for bit, same faces. */
function assertSameMesh(out, ply, what) {
  const { mesh } = out;
  assert.equal(mesh.vertexCount, ply.positions.length / 3, `${what}: vertex count`);
  assert.equal(mesh.faceCount, ply.faces.length / 3, `${what}: face count`);
  const model = out.decoder.gridToModel(new Float32Array(3 * mesh.vertexCount));
  for (let i = 0; i < model.length; i++) {
    if (!Object.is(model[i], ply.positions[i])) {
      assert.fail(`${what}: vertex ${Math.floor(i / 3)} axis ${i % 3}: JS ${model[i]}, client ${ply.positions[i]}`);
    }
  }
  const faces = mesh.faces.subarray(0, 3 * mesh.faceCount);
  for (let i = 0; i < faces.length; i++) {
    if (faces[i] !== ply.faces[i]) {
      const f = Math.floor(i / 3);
      assert.fail(`${what}: face ${f}: JS ${faces.subarray(3 * f, 3 * f + 3)}, client ${ply.faces.subarray(3 * f, 3 * f + 3)}`);
    }
  }
}

/** LODs at and between batch boundaries against `decode --faces N`. */
async function checkLods(pm, dracoModule, full) {
  const faces = full.batches.map((b) => b.faces);
  const base = full.head.baseFaces;
  const wanted = [base, faces[0], faces[1] + 1, faces[Math.floor(faces.length / 2)],
    faces[faces.length - 1] - 1, base - 1];
  for (const n of wanted) {
    const out = await decodePm(pm.bytes, dracoModule, { maxFaces: n });
    const boundary = Math.max(base, ...faces.filter((f) => f <= n));
    assert.equal(out.mesh.faceCount, boundary, `--faces ${n}: the finest batch boundary <= N`);
    assert.equal(out.complete, n >= full.head.fullFaces);
    // The client picks any split count; at a batch boundary N it gives that boundary.
    const ply = clientDecode(pm.path, boundary);
    assertSameMesh(out, ply, `${pm.path} --faces ${n} (boundary ${boundary})`);
    if (n !== boundary && n >= base) {
      const between = clientDecode(pm.path, n);
      assert.ok(between.faces.length / 3 >= boundary && between.faces.length / 3 <= n);
    }
  }
  assertSameMesh(full, clientDecode(pm.path), `${pm.path} full`);
}

test('sample: every build variant and encoding decodes like pmstream-client', async (t) => {
  if (!needTools(t, { client: true })) return;
  const d = await draco();
  const seen = new Set();
  for (const v of VARIANTS) {
    await t.test(v.options.join(' ') || '(default)', async () => {
      const pm = buildPm(env.sample, v.options);
      const full = await checkFull(pm, d);
      const encodings = new Set(full.batches.map((b) => b.encoding));
      for (const e of encodings) seen.add(e);
      if (v.encodings) assert.deepEqual([...encodings], v.encodings, 'VSPL encodings');
      if (v.options.includes('raw') && v.options.includes('--base-encoding')) {
        assert.equal(full.events.find((e) => e.type === 'base').encoding, 0);
      }
      await checkLods(pm, d, full);
    });
  }
  assert.deepEqual([...seen].sort(), [0, 1, 2, 3, 4, 5, 6], 'every VSPL encoding covered');
});

test('mixed-encodings fixture (raw, 1, 2, raw, 2, 1, 2) decodes like pmstream-client', async (t) => {
  if (!needTools(t, { client: true })) return;
  const d = await draco();
  const pm = { path: FIXTURE, bytes: new Uint8Array(fs.readFileSync(FIXTURE)) };
  const full = await checkFull(pm, d);
  assert.deepEqual(full.batches.map((b) => b.encoding), [0, 1, 2, 0, 2, 1, 2]);
  await checkLods(pm, d, full);
});

test('corpus (PMSTREAM_TEST_MESHES): every mesh under 300k faces, and knot-1m if fast enough', async (t) => {
  if (!env.meshes) {
    t.skip('PMSTREAM_TEST_MESHES is not set (a folder of real meshes): skipped');
    return;
  }
  if (!needTools(t, { client: true })) return;
  const d = await draco();
  const names = fs.readdirSync(env.meshes).filter((f) => /\.(ply|obj)$/.test(f)).sort();
  assert.ok(names.length > 0, `no meshes in ${env.meshes}`);
  for (const name of names) {
    if (name === 'knot-1m.ply') continue;
    await t.test(name, async (st) => {
      const pm = buildPm(path.join(env.meshes, name), []);
      const full = await checkFull(pm, d);
      if (full.head.fullFaces >= 300000) {
        st.diagnostic(`${name}: ${full.head.fullFaces} faces, LODs not compared`);
        return;
      }
      if (full.batches.length >= 2) await checkLods(pm, d, full);
      else assertSameMesh(full, clientDecode(pm.path), `${name} full`);
    });
  }
  // knot-1m: 1M faces (the C++ builder takes about 5 s, the JS decode about 3 s): the full
  // mesh against the client's.
  const knot = path.join(env.meshes, 'knot-1m.ply');
  if (fs.existsSync(knot)) {
    await t.test('knot-1m.ply', async (st) => {
      const pm = buildPm(knot, []);
      const t0 = performance.now();
      const out = decodePmSync(pm.bytes, d);
      const ms = performance.now() - t0;
      st.diagnostic(`knot-1m: ${out.mesh.vertexCount} vertices, ${out.mesh.faceCount} faces decoded in ${ms.toFixed(0)} ms`);
      assert.equal(out.complete, true);
      assert.ok(ms < 10000, `knot-1m decode took ${ms} ms`);
      assert.deepEqual(jsBatches(out), infoBatches(clientInfo(pm.path)));
      assertSameMesh(out, clientDecode(pm.path), 'knot-1m full');
    });
  }
});
