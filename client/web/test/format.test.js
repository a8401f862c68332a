// Unit tests that need no tools: CRC-32C, the exact integer helpers, the mixed-encodings
// fixture (tests/tools/reference_mixed_encodings.pm.bin: raw, 1, 2, raw, 2, 1, 2), versions,
// optional and unknown chunks, hand-made bad splits, Draco trailing bytes, limits. When
// python3 is there, the fixture's mesh is compared with scripts/pm_reference.py's dump.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import {
  PmDecoder, PmError, crc32c, decodePm, decodePmSync,
} from '../src/pmstream.js';
import { bitlen, divTrunc, floorDiv, rnd } from '../src/pm_format.js';
import {
  FIXTURE, ROOT, chunks, concat, draco, fixCrc, makeChunk, rng, runStatus, tmpPath,
} from './helpers.js';

const fixture = new Uint8Array(fs.readFileSync(FIXTURE));

function expectPmError(fn, pattern, what) {
  let err = null;
  try {
    fn();
  } catch (e) {
    err = e;
  }
  assert.ok(err, `${what}: accepted`);
  assert.ok(err instanceof PmError, `${what}: ${err && err.stack}`);
  if (pattern) assert.match(err.message, pattern, what);
  return err;
}

/** The fixture with the chunk at index k (of chunks()) replaced by `replacement` bytes. */
function replaceChunk(bytes, k, replacement) {
  const c = chunks(bytes)[k];
  return concat(bytes.subarray(0, c.offset), replacement, bytes.subarray(c.offset + 12 + c.length));
}

function payloadOf(bytes, k) {
  const c = chunks(bytes)[k];
  return bytes.slice(c.offset + 8, c.offset + 8 + c.length);
}

test('CRC-32C check value and continuation', () => {
  const s = new TextEncoder().encode('123456789');
  assert.equal(crc32c(s), 0xe3069283);
  const r = rng(1);
  const data = new Uint8Array(1000).map(() => Math.floor(r() * 256));
  for (const cut of [0, 1, 7, 8, 9, 500, 999, 1000]) {
    assert.equal(crc32c(data.subarray(cut), crc32c(data.subarray(0, cut))), crc32c(data));
    assert.equal(crc32c(data, 0, 3, cut + (cut < 997 ? 3 : 0)), crc32c(data.slice(3, cut + (cut < 997 ? 3 : 0))));
  }
});

test('exact integer helpers agree with BigInt (Python semantics) up to 2^53', () => {
  const r = rng(7);
  const big = (x) => BigInt(x);
  const pyFloor = (x, y) => {
    let q = x / y;
    if ((x % y !== 0n) && ((x < 0n) !== (y < 0n))) q -= 1n;
    return q;
  };
  for (let i = 0; i < 20000; i++) {
    const scale = 2 ** Math.floor(r() * 52);
    const x = Math.floor((r() - 0.5) * scale * 2);
    let y = Math.floor((r() - 0.5) * 2 ** Math.floor(r() * 40));
    if (y === 0) y = 1;
    assert.equal(big(floorDiv(x, y)), pyFloor(big(x), big(y)), `floorDiv ${x} ${y}`);
    const t = big(x) / big(y); // BigInt division truncates
    assert.equal(big(divTrunc(x, y)), t, `divTrunc ${x} ${y}`);
    if (Math.abs(2 * x + y) < 2 ** 53) {
      const [xx, yy] = y < 0 ? [-big(x), -big(y)] : [big(x), big(y)];
      assert.equal(big(rnd(x, y)), pyFloor(2n * xx + yy, 2n * yy), `rnd ${x} ${y}`);
    }
    const u = Math.abs(x);
    assert.equal(bitlen(u), u === 0 ? 0 : big(u).toString(2).length, `bitlen ${u}`);
  }
  assert.equal(bitlen(2 ** 52), 53);
  assert.equal(bitlen(2 ** 32 - 1), 32);
  assert.equal(bitlen(2 ** 32), 33);
});

test('the mixed-encodings fixture decodes: encodings 0, 1, 2 mixed, checksum of HEAD', async () => {
  const d = await draco();
  const out = await decodePm(fixture, d);
  assert.equal(out.complete, true);
  assert.equal(out.checksumOk, true);
  assert.equal(out.decoder.checksum(), out.head.finestChecksum);
  assert.deepEqual(out.batches.map((b) => b.encoding), [0, 1, 2, 0, 2, 1, 2]);
  assert.deepEqual(out.batches.map((b) => [b.vertices, b.faces]),
    [[20, 36], [52, 100], [116, 228], [244, 484], [500, 996], [1012, 2020], [1839, 3674]]);
  assert.deepEqual(out.batches.map((b) => b.error),
    [0.60546875, 0.4140625, 0.162109375, 0.09326171875, 0.056396484375, 0.0257568359375, 0]);
  assert.equal(out.head.version, '1.2');
  const types = out.events.map((e) => e.type);
  assert.deepEqual(types, ['head', 'base', ...Array(7).fill('batch'), 'done']);
  // Every batch event: the (vs, vt) pairs of its splits, vt numbered in order.
  for (const ev of out.events.filter((e) => e.type === 'batch')) {
    assert.equal(ev.splits.length, 2 * ev.count);
    for (let k = 0; k < ev.count; k++) {
      assert.equal(ev.splits[2 * k + 1], out.head.baseVertices + ev.first + k);
      assert.ok(ev.splits[2 * k] < ev.splits[2 * k + 1]);
    }
  }
  // gridToModel: origin + g * step, into a float32 array indexed like the mesh (or offset).
  const all = out.decoder.gridToModel(new Float32Array(3 * out.mesh.vertexCount));
  const part = out.decoder.gridToModel(new Float32Array(30), 100, 110, 0);
  assert.deepEqual(part, all.subarray(300, 330));
  for (let a = 0; a < 3; a++) {
    assert.equal(all[3 * 7 + a], Math.fround(out.head.origin[a] + out.mesh.positions[3 * 7 + a] * out.head.step));
  }
});

function havePython() {
  try {
    execFileSync('python3', ['-c', 'import struct'], { stdio: 'ignore' });
    execFileSync('draco_decoder', ['--help'], { stdio: 'ignore' });
    return true;
  } catch (e) {
    return e.status !== undefined && e.code !== 'ENOENT' && e.status !== 127;
  }
}

test('the fixture agrees with scripts/pm_reference.py (grid positions and faces, full and --faces)', async (t) => {
  if (!havePython()) {
    t.skip('python3 or draco_decoder missing: skipped');
    return;
  }
  const d = await draco();
  for (const faces of [undefined, 500]) {
    const dump = tmpPath(`ref${faces}.txt`);
    const args = [path.join(ROOT, 'scripts', 'pm_reference.py'), 'decode', FIXTURE, '--dump', dump];
    if (faces !== undefined) args.push('--faces', String(faces));
    execFileSync('python3', args, { stdio: ['ignore', 'pipe', 'pipe'] });
    const lines = fs.readFileSync(dump, 'utf8').split('\n');
    const out = decodePmSync(fixture, d, { maxFaces: faces });
    const v = lines.filter((l) => l.startsWith('v ')).map((l) => l.split(' ').slice(1, 4).map(Number));
    const f = lines.filter((l) => l.startsWith('f ')).map((l) => l.split(' ').slice(1, 4).map(Number));
    assert.equal(out.mesh.vertexCount, v.length);
    assert.equal(out.mesh.faceCount, f.length);
    assert.deepEqual(Array.from(out.mesh.positions.subarray(0, 3 * v.length)), v.flat());
    assert.deepEqual(Array.from(out.mesh.faces.subarray(0, 3 * f.length)), f.flat());
  }
});

test('format versions: a newer or older major is refused, a newer minor is read', async () => {
  const d = await draco();
  const head = payloadOf(fixture, 0);
  for (const [major, word] of [[2, 'newer'], [0, 'older']]) {
    const p = head.slice();
    p[0] = major;
    const bad = replaceChunk(fixture, 0, makeChunk('HEAD', p));
    const err = expectPmError(() => decodePmSync(bad, d), null, `major ${major}`);
    assert.equal(err.message, `format version ${major}.2 is ${word} than this decoder (1.5)`);
  }
  // A newer minor may add HEAD fields at the end (skipped); the same payload size is fine too.
  const p = concat(head, Uint8Array.of(1, 2, 3, 4));
  p[2] = 9;
  const newer = decodePmSync(replaceChunk(fixture, 0, makeChunk('HEAD', p)), d);
  assert.equal(newer.complete, true);
  assert.equal(newer.head.version, '1.9');
  // The current or an older minor must be exactly 80 bytes.
  const p2 = concat(head, Uint8Array.of(0, 0, 0, 0));
  expectPmError(() => decodePmSync(replaceChunk(fixture, 0, makeChunk('HEAD', p2)), d),
    /^HEAD payload is 84 bytes, not 80$/, 'long HEAD');
  // Critical flags are refused, informational ones read.
  const pf = head.slice();
  pf[4] = 1;
  expectPmError(() => decodePmSync(replaceChunk(fixture, 0, makeChunk('HEAD', pf)), d),
    /unknown critical flags 0x0001/, 'critical flag');
  pf[4] = 0;
  pf[6] = 1;
  assert.equal(decodePmSync(replaceChunk(fixture, 0, makeChunk('HEAD', pf)), d).complete, true);
});

test('optional chunks are skipped anywhere after HEAD; unknown critical ones refused', async () => {
  const d = await draco();
  const c = chunks(fixture);
  const opt = makeChunk('teSt', Uint8Array.of(1, 2, 3));
  const at = (k) => c[k].offset;
  const withOpt = concat(fixture.subarray(0, at(1)), opt, fixture.subarray(at(1), at(4)), opt,
    makeChunk('zzzz', new Uint8Array(0)), fixture.subarray(at(4)));
  const out = decodePmSync(withOpt, d);
  assert.equal(out.complete, true);
  assert.equal(out.events.filter((e) => e.type === 'skipped').length, 3);
  assert.equal(out.decoder.unknownOptional, 3);
  // Before HEAD, even an optional chunk is an error.
  expectPmError(() => decodePmSync(concat(fixture.subarray(0, 8), opt, fixture.subarray(8)), d),
    /^first chunk is teSt, not HEAD$/, 'optional before HEAD');
  // An optional chunk with a bad CRC is refused like any other.
  const badOpt = opt.slice();
  badOpt[9] ^= 1;
  expectPmError(() => decodePmSync(concat(fixture.subarray(0, at(1)), badOpt, fixture.subarray(at(1))), d),
    /^CRC mismatch in teSt chunk at byte 100$/, 'optional chunk CRC');
  // Unknown critical chunks, chunks out of order, a non-letter type.
  const crit = concat(fixture.subarray(0, at(2)), makeChunk('ABCD', new Uint8Array(4)), fixture.subarray(at(2)));
  expectPmError(() => decodePmSync(crit, d), new RegExp(`^unexpected ABCD chunk at byte ${at(2)}$`), 'unknown critical');
  const twoHeads = concat(fixture.subarray(0, at(2)), fixture.subarray(at(0), at(1)), fixture.subarray(at(2)));
  expectPmError(() => decodePmSync(twoHeads, d), /^unexpected HEAD chunk at byte/, 'second HEAD');
  const noBase = concat(fixture.subarray(0, at(1)), fixture.subarray(at(2)));
  expectPmError(() => decodePmSync(noBase, d), /^unexpected VSPL chunk at byte 100$/, 'VSPL before BASE');
  const earlyDone = concat(fixture.subarray(0, at(3)), fixture.subarray(at(9)));
  expectPmError(() => decodePmSync(earlyDone, d), /^DONE after 1 of 7 batches$/, 'early DONE');
  const skipped = concat(fixture.subarray(0, at(3)), fixture.subarray(at(4)));
  expectPmError(() => decodePmSync(skipped, d), /^batch 2: first_index 48, expected 16$/, 'missing batch');
  const bad = fixture.slice();
  bad[at(2) + 2] = 0x31; // '1' in the type
  expectPmError(() => decodePmSync(bad, d), new RegExp(`^chunk type at byte ${at(2)} is not four ASCII letters$`), 'type');
  expectPmError(() => decodePmSync(concat(fixture, Uint8Array.of(0)), d),
    new RegExp(`^bytes after DONE at byte ${fixture.length}$`), 'byte after DONE');
  const sig = fixture.slice();
  sig[3] = 0x54;
  expectPmError(() => decodePmSync(sig, d), /^bad signature$/, 'signature');
  expectPmError(() => decodePmSync(fixture.subarray(0, 5), d), /^truncated signature \(5 bytes\)$/, 'short signature');
  expectPmError(() => decodePmSync(fixture.subarray(0, 100), d), /^stream ends before BASE$/, 'no BASE');
  expectPmError(() => decodePmSync(fixture.subarray(0, at(3) + 9), d),
    new RegExp(`^truncated chunk at byte ${at(3)}$`), 'truncated VSPL');
  // A length over the cap is refused from the 8-byte prefix alone.
  const dec = new PmDecoder(d, { maxChunkPayload: 500 });
  dec.push(fixture.subarray(0, at(2)));
  expectPmError(() => dec.push(fixture.subarray(at(2), at(2) + 8)),
    new RegExp(`^chunk at byte ${at(2)}: length 732 over the cap$`), 'cap');
  expectPmError(() => dec.push(fixture.subarray(0, 1)), /length 732 over the cap/, 'refuses after an error');
});

test('a hand-made split whose vl is not a neighbour of vs is refused, the mesh kept', async () => {
  const d = await draco();
  const c = chunks(fixture);
  // Batch 4 (chunk 5) is raw: 44-byte records after the 28-byte batch header.
  const payload = payloadOf(fixture, 5);
  const dv = new DataView(payload.buffer);
  assert.equal(payload[24], 0);
  const dec = new PmDecoder(d);
  dec.push(fixture.subarray(0, c[5].offset));
  const baseSum = dec.checksum();
  const vs = dv.getUint32(28, true), vr = dv.getUint32(36, true);
  const m = dec._mesh;
  const n = m.fan(vs);
  const around = new Set([vs, vr, ...m.fanA.subarray(0, n), ...m.fanB.subarray(0, n)]);
  let w = 0;
  while (around.has(w)) w++;
  assert.ok(w < m.vertexCount);
  dv.setUint32(32, w, true); // record 0's vl
  const err = expectPmError(() => dec.push(makeChunk('VSPL', payload)),
    new RegExp(`^batch 4, split 112 \\(record 0\\): wing ${w} is not a neighbour of ${vs}$`), 'non-adjacent vl');
  assert.equal(dec.checksum(), baseSum, 'the mesh is the one after batch 3 again');
  assert.equal(dec.mesh.vertexCount, 116);
  assert.throws(() => dec.push(new Uint8Array(1)), (e) => e === err, 'refuses further input');
  // A wing repeating vs, a wing beyond the vertices, no wing at all: refused by the record checks.
  const p1 = new DataView(payloadOf(fixture, 2).buffer);
  const vs1 = p1.getUint32(28, true), vr1 = p1.getUint32(36, true);
  for (const [vl, vrr, msg] of [[vs1, vr1, 'record repeats a vertex'], [1 << 20, vr1, 'record references vertex >= 4'],
    [0xffffffff, 0xffffffff, 'record has no wing']]) {
    const p = payloadOf(fixture, 2);
    const pv = new DataView(p.buffer);
    pv.setUint32(32, vl, true);
    pv.setUint32(36, vrr, true);
    const bad = replaceChunk(fixture, 2, makeChunk('VSPL', p));
    expectPmError(() => decodePmSync(bad, d), new RegExp(`^batch 1, split 0 \\(record 0\\): ${msg.replace(/[()]/g, '\\$&')}`), msg);
  }
  // A split late in a batch fails: the earlier splits of that batch are undone too.
  const p = payloadOf(fixture, 2);
  new DataView(p.buffer).setUint32(28 + 44 * 15 + 4, 0xffffffff, true);
  new DataView(p.buffer).setUint32(28 + 44 * 15 + 8, 0xffffffff, true);
  const dec2 = new PmDecoder(d);
  const evs = dec2.push(fixture.subarray(0, c[2].offset));
  assert.deepEqual(evs.map((e) => e.type), ['head', 'base']);
  const base0 = dec2.checksum();
  expectPmError(() => dec2.push(makeChunk('VSPL', p)), /^batch 1, split 15 \(record 15\): record has no wing$/, 'late');
  assert.equal(dec2.checksum(), base0);
  assert.equal(dec2.mesh.faceCount, dec2.head.baseFaces);
});

test('coded batches: a changed batch header or coded byte is refused with batch, split, byte', async () => {
  const d = await draco();
  // Batch 3 (chunk 4) is coded with encoding 2.
  const p = payloadOf(fixture, 4);
  assert.equal(p[24], 2);
  const cases = [
    [(q) => { q[24] = 7; }, /^vsplit encoding 7 is not supported$/],
    [(q) => { new DataView(q.buffer).setUint32(4, 0, true); }, /^batch 3: count 0 out of range$/],
    [(q) => { new DataView(q.buffer).setUint32(12, 229, true); }, /^batch 3: faces_after 229, records give 228$/],
    [(q) => { q[16] ^= 1; }, /^batch 3: error_after differs from the last record's error$/],
    [(q) => { q[28] = 32; }, /^batch 3, split 48: coded VSPL shift over 31$/],
    [(q) => { q[33] = 1; }, /^batch 3, split 48: range-coded payload must start with a 0 byte/],
    [(q) => { q[100] ^= 0x55; }, /^batch 3, split \d+( \(record \d+\))?: /],
  ];
  for (const [edit, pattern] of cases) {
    const q = p.slice();
    edit(q);
    expectPmError(() => decodePmSync(replaceChunk(fixture, 4, makeChunk('VSPL', q)), d), pattern, String(pattern));
  }
  // Bytes appended to the coded payload: unread bytes.
  const longer = concat(p, Uint8Array.of(0, 0));
  expectPmError(() => decodePmSync(replaceChunk(fixture, 4, makeChunk('VSPL', longer)), d),
    /^batch 3, split 112: coded record 64, near byte \d+ of the coded bytes: coded payload has 2 unread bytes$/, 'unread');
});

test('Draco BASE: header checks before Draco, trailing bytes refused, every object freed', async () => {
  const d = await draco();
  const base = payloadOf(fixture, 1);
  assert.equal(base[0], 1);
  const bad = (edit) => {
    const q = base.slice();
    edit(q);
    return replaceChunk(fixture, 1, makeChunk('BASE', q));
  };
  // Draco bitstream from payload offset 12: "DRACO", 2.2, mesh, edgebreaker, flags.
  expectPmError(() => decodePmSync(bad((q) => { q[12] = 0x64; }), d), /^BASE Draco bitstream has no DRACO header$/, 'magic');
  expectPmError(() => decodePmSync(bad((q) => { q[18] = 3; }), d), /^BASE Draco header 2.3 type 1 method 1 flags 0 not allowed$/, 'version');
  expectPmError(() => decodePmSync(bad((q) => { q[4] += 1; }), d), /^BASE counts \d+\/\d+ differ from HEAD$/, 'counts');
  expectPmError(() => decodePmSync(bad((q) => { q[0] = 2; }), d), /^base mesh encoding 2 is not supported$/, 'encoding');
  const trailing = replaceChunk(fixture, 1, makeChunk('BASE', concat(base, Uint8Array.of(0))));
  expectPmError(() => decodePmSync(trailing, d), /^Draco base mesh: bytes after the end of the bitstream$/, 'trailing');
  const cut = replaceChunk(fixture, 1, makeChunk('BASE', base.subarray(0, base.length - 1)));
  expectPmError(() => decodePmSync(cut, d), /^Draco base mesh: decoder failed/, 'cut bitstream');
  // No Draco module given.
  expectPmError(() => decodePmSync(fixture, null), /no Draco decoder module was given/, 'no draco');
  // Decoding many times does not grow Draco's heap (every Draco object is destroyed).
  for (let i = 0; i < 50; i++) decodePmSync(fixture.subarray(0, chunks(fixture)[2].offset), d);
  const heap = d.HEAPU8.length;
  for (let i = 0; i < 500; i++) decodePmSync(fixture.subarray(0, chunks(fixture)[2].offset), d);
  assert.equal(d.HEAPU8.length, heap, 'Draco heap grew');
});

test('limits: counts are checked before anything is allocated from them', async () => {
  const d = await draco();
  const head = payloadOf(fixture, 0);
  // HEAD announcing a finest mesh of 2^30 vertices (consistent counts, 1 batch).
  const p = head.slice();
  const dv = new DataView(p.buffer);
  const bv = dv.getUint32(44, true), bf = dv.getUint32(48, true);
  const n = 2 ** 30;
  dv.setUint32(52, n, true);
  dv.setUint32(56, bv + n, true);
  dv.setUint32(60, bf + n, true);
  dv.setUint32(64, 1, true);
  expectPmError(() => decodePmSync(replaceChunk(fixture, 0, makeChunk('HEAD', p)), d),
    /^HEAD: a finest mesh of \d+ vertices and \d+ faces is over this decoder's limit/, 'HEAD limit');
  // A raw VSPL's count must match its bytes; a coded one is at most 8 per byte.
  const v = payloadOf(fixture, 2);
  new DataView(v.buffer).setUint32(4, 17, true);
  expectPmError(() => decodePmSync(replaceChunk(fixture, 2, makeChunk('VSPL', v)), d),
    /^batch 1: vertices_after 20 wrong$/, 'count vs vertices_after');
  new DataView(v.buffer).setUint32(8, 21, true);
  expectPmError(() => decodePmSync(replaceChunk(fixture, 2, makeChunk('VSPL', v)), d),
    /^raw VSPL records are 704 bytes, expected 748$/, 'raw count');
  const coded = payloadOf(fixture, 3);
  const cv = new DataView(coded.buffer);
  cv.setUint32(4, 8 * (coded.length - 28) + 1, true);
  cv.setUint32(8, 20 + 8 * (coded.length - 28) + 1, true);
  const withCount = fixCrc(replaceChunk(fixture, 3, makeChunk('VSPL', coded)), chunks(fixture)[3].offset);
  expectPmError(() => decodePmSync(withCount, d), /^batch 2: count \d+ (over 8 times the coded bytes|out of range)$/, 'coded count');
});

test('the fan normal and C(u, v) of 3.6.6 are exact past 2^53 (BigInt paths)', async () => {
  const { Lane, bigFrame, frame, frameC } = await import('../src/pm_coder.js');
  const r = rng(13);
  const mesh = { positions: new Int32Array(3 * 40) };
  const lane = new Lane();
  const other = new Lane();
  lane.grow(64);
  other.grow(64);
  for (let iter = 0; iter < 2000; iter++) {
    const big = iter % 2 === 0;
    const span = big ? 2 ** 24 : 2 ** 12;
    for (let i = 0; i < mesh.positions.length; i++) mesh.positions[i] = Math.floor(r() * span);
    const K = 3 + Math.floor(r() * 30);
    lane.K = other.K = K;
    lane.closed = other.closed = r() < 0.5;
    for (let i = 0; i < K; i++) lane.nb[i] = other.nb[i] = 1 + i;
    for (let a = 0; a < 3; a++) lane.p[a] = other.p[a] = mesh.positions[a];
    frame(mesh, lane);
    // The exact normal, computed independently with BigInt.
    const P = (v, a) => BigInt(mesh.positions[3 * v + a]) - BigInt(lane.p[a]);
    const n = [0n, 0n, 0n];
    for (let i = 0; i < (lane.closed ? K : K - 1); i++) {
      const x = lane.nb[(i + 1) % K], y = lane.nb[i];
      n[0] += P(x, 1) * P(y, 2) - P(x, 2) * P(y, 1);
      n[1] += P(x, 2) * P(y, 0) - P(x, 0) * P(y, 2);
      n[2] += P(x, 0) * P(y, 1) - P(x, 1) * P(y, 0);
    }
    const m = n.map((c) => (c < 0n ? -c : c));
    const mx = m.reduce((a, b) => (b > a ? b : a));
    if (mx === 0n) {
      assert.equal(lane.hasFrame, false);
      continue;
    }
    const shift = BigInt(Math.max(0, mx.toString(2).length - 16));
    assert.equal(lane.hasFrame, true);
    assert.equal(lane.z, m.indexOf(mx));
    assert.deepEqual(Array.from(lane.N), n.map((c) => Number(c >> shift)));
    if (!big) { // the double path and the BigInt path agree
      bigFrame(mesh, other, other.closed ? K : K - 1);
      assert.deepEqual(Array.from(other.N), Array.from(lane.N));
      assert.equal(other.z, lane.z);
    }
    // C(u, v) = rnd(-(N[t1] u + N[t2] v), N[z]) for residuals up to 2^40.
    const u = Math.floor((r() - 0.5) * 2 ** (big ? 41 : 20)), v = Math.floor((r() - 0.5) * 2 ** (big ? 41 : 20));
    let x = -(BigInt(lane.N[lane.t1]) * BigInt(u) + BigInt(lane.N[lane.t2]) * BigInt(v));
    let y = BigInt(lane.N[lane.z]);
    if (y < 0n) { x = -x; y = -y; }
    const num = 2n * x + y, den = 2n * y;
    let q = num / den;
    if (num % den !== 0n && num < 0n) q -= 1n;
    assert.equal(frameC(lane, u, v), Number(q));
  }
});

/** A hand-made stream: signature, HEAD, a raw BASE of these positions and faces, DONE. */
function rawStream(positions, faces, { checksum } = {}) {
  const nv = positions.length / 3, nf = faces.length / 3;
  const head = new Uint8Array(80);
  const hv = new DataView(head.buffer);
  hv.setUint16(0, 1, true);
  hv.setUint16(2, 5, true);
  head[8] = 10; // bits
  hv.setFloat64(36, 0.5, true); // step
  hv.setUint32(44, nv, true);
  hv.setUint32(48, nf, true);
  hv.setUint32(56, nv, true);
  hv.setUint32(60, nf, true);
  const body = new Uint8Array(12 * (nv + nf));
  const bv = new DataView(body.buffer);
  positions.forEach((x, i) => bv.setInt32(4 * i, x, true));
  faces.forEach((x, i) => bv.setUint32(12 * nv + 4 * i, x, true));
  hv.setUint32(68, checksum ?? crc32c(body), true); // positions then faces: the body itself
  const base = concat(Uint8Array.of(0, 0, 0, 0, nv, 0, 0, 0, nf, 0, 0, 0), body);
  return concat(Uint8Array.of(0x89, 0x50, 0x4d, 0x53, 0x0d, 0x0a, 0x1a, 0x0a), makeChunk('HEAD', head),
    makeChunk('BASE', base), makeChunk('DONE', new Uint8Array(0)));
}

test('hand-made raw streams: a tetrahedron decodes; a bowtie vertex, a bad checksum are refused', () => {
  const tetra = [0, 0, 0, 1000, 0, 0, 0, 1000, 0, 0, 0, 1000];
  const tf = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];
  const out = decodePmSync(rawStream(tetra, tf), null);
  assert.equal(out.complete, true);
  assert.deepEqual(out.events.map((e) => e.type), ['head', 'base', 'done']);
  assert.deepEqual(Array.from(out.mesh.faces), tf);
  const model = out.decoder.gridToModel(new Float32Array(12));
  assert.deepEqual(Array.from(model), tetra.map((g) => g * 0.5));
  // Two tetrahedra sharing vertex 0 only: its faces make two fans.
  const bow = [...tetra, 0, 0, 1023, 1023, 0, 1023, 1023, 1023, 1023];
  const bf = [...tf, 0, 5, 4, 0, 4, 6, 0, 6, 5, 4, 5, 6];
  expectPmError(() => decodePmSync(rawStream(bow, bf), null), /^vertex 0 is not manifold \(fan in pieces\)$/, 'bowtie');
  // Off the grid, an index out of range, a wrong checksum.
  expectPmError(() => decodePmSync(rawStream([...tetra.slice(0, 11), 1024], tf), null),
    /^BASE position \[0, 0, 1024\] off the 10-bit grid$/, 'grid');
  expectPmError(() => decodePmSync(rawStream(tetra, [...tf.slice(0, 11), 4]), null),
    /^BASE face \[1, 2, 4\] has an index >= 4$/, 'index');
  const bad = decodePmSync.bind(null, rawStream(tetra, tf, { checksum: 1234 }), null);
  expectPmError(bad, /^finest checksum [0-9a-f]{8}, HEAD says 000004d2$/, 'checksum');
  const dec = new PmDecoder(null);
  const evs = dec.push(rawStream(tetra, tf, { checksum: 1234 }));
  assert.equal(evs[evs.length - 1].checksumOk, false);
  assert.equal(dec.complete, false);
});

test('pm_decode_cli.js prints the summary (and JSON); exit 1 on bad input, 2 on usage', () => {
  const cli = path.join(ROOT, 'client', 'web', 'src', 'pm_decode_cli.js');
  const out = execFileSync(process.execPath, [cli, FIXTURE, '--json']).toString().trim().split('\n');
  assert.match(out[0], /^batches 7\/7, vertices 1839, faces 3674, checksum ok, [\d.]+ ms$/);
  const j = JSON.parse(out[1]);
  assert.equal(j.complete, true);
  assert.equal(j.checksum_ok, true);
  assert.deepEqual(j.batches.map((b) => b.encoding), [0, 1, 2, 0, 2, 1, 2]);
  const part = execFileSync(process.execPath, [cli, FIXTURE, '--faces', '500']).toString();
  assert.match(part, /^batches 4\/7, vertices 244, faces 484, partial: 240 of 1835 splits/);
  const bad = tmpPath('cli-bad.pm');
  fs.writeFileSync(bad, fixture.subarray(0, 1000));
  let r = runStatus(process.execPath, [cli, bad]);
  assert.equal(r.status, 1);
  assert.match(r.stderr, /^pm_decode_cli: error: truncated chunk at byte 945\n$/);
  r = runStatus(process.execPath, [cli]);
  assert.equal(r.status, 2);
});

