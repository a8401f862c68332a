// Hostile input: every prefix of a small file either decodes to a batch boundary (a valid
// partial stream, 2.4) or throws PmError; random bit flips (with the chunk CRC left as it was,
// and recomputed so that the flip reaches the decoder's checks) throw PmError or, where the
// flip is harmless, decode to the same mesh; never another exception, never a hang. With
// python3, the flips are also given to scripts/pm_reference.py: the same streams are refused,
// with the same messages.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import { PmDecoder, PmError, crc32c, decodePmSync } from '../src/pmstream.js';
import {
  FIXTURE, ROOT, buildPm, chunks, concat, draco, env, icospherePly, makeChunk, rng,
  tmpPath, writeTmp,
} from './helpers.js';

const fixture = new Uint8Array(fs.readFileSync(FIXTURE));

/** Decodes; returns {ok, out} or {ok: false, error} for a PmError; rethrows anything else. */
function attempt(bytes, d) {
  try {
    return { ok: true, out: decodePmSync(bytes, d) };
  } catch (e) {
    if (e instanceof PmError) return { ok: false, error: e };
    throw new Error(`not a PmError: ${e && e.stack}`);
  }
}

/** The checksum after each chunk boundary (feeding chunk by chunk): offset -> checksum. */
function boundaries(bytes, d) {
  const dec = new PmDecoder(d);
  const out = new Map();
  let pos = 0;
  for (const c of chunks(bytes)) {
    const end = c.offset + 12 + c.length;
    dec.push(bytes.subarray(pos, end));
    pos = end;
    if (c.type !== 'HEAD') out.set(end, dec.checksum());
  }
  return out;
}

function checkPrefixes(bytes, d, which) {
  const good = boundaries(bytes, d);
  let partial = 0, refused = 0;
  for (const n of which) {
    const r = attempt(bytes.subarray(0, n), d);
    if (good.has(n)) {
      assert.ok(r.ok, `prefix ${n} (a chunk boundary after BASE) refused: ${r.error && r.error.message}`);
      assert.equal(r.out.decoder.checksum(), good.get(n), `prefix ${n}: mesh`);
      assert.equal(r.out.complete, n === bytes.length);
      partial++;
    } else {
      assert.ok(!r.ok, `prefix ${n} (inside a chunk, or before BASE) accepted`);
      assert.match(r.error.message, /^(truncated (chunk at byte \d+|signature \(\d bytes\))|stream ends before BASE)$/,
        `prefix ${n}`);
      refused++;
    }
  }
  return { partial, refused };
}

let smallPm = null;
function small() {
  if (!smallPm) {
    const ply = writeTmp('ico.ply', icospherePly(2)); // 162 vertices, 320 faces
    smallPm = buildPm(ply, ['--base-faces', '24', '--base-encoding', 'raw']);
  }
  return smallPm;
}

test('every prefix of a small .pm decodes to a batch boundary or throws PmError', { timeout: 120000 }, async (t) => {
  const d = await draco();
  if (env.build) {
    const { bytes } = small();
    const all = Array.from({ length: bytes.length + 1 }, (_, i) => i);
    const r = checkPrefixes(bytes, d, all);
    t.diagnostic(`small file: ${bytes.length} bytes, ${r.partial} valid partial streams, ${r.refused} refused`);
    assert.ok(r.partial >= 4);
  } else {
    t.diagnostic('PM_BUILD is not set: the fixture, a sample of its prefixes only');
  }
  // The fixture (Draco base, mixed encodings): its first 1200 prefixes, the bytes around every
  // chunk boundary and a random sample of the others.
  const r = rng(11);
  const which = new Set(Array.from({ length: 1200 }, (_, i) => i));
  for (const c of chunks(fixture)) for (let k = -3; k <= 3; k++) which.add(c.offset + 12 + c.length + k);
  for (let i = 0; i < 400; i++) which.add(Math.floor(r() * fixture.length));
  checkPrefixes(fixture, d, [...which].filter((n) => n >= 0 && n <= fixture.length).sort((a, b) => a - b));
});

/** Flips bit `bit` of byte `pos`; with fix, recomputes the CRC of the chunk holding pos. */
function flip(bytes, pos, bit, fix) {
  const out = bytes.slice();
  out[pos] ^= 1 << bit;
  if (fix) {
    const c = chunks(bytes).find((x) => pos >= x.offset && pos < x.offset + 12 + x.length);
    if (c && pos < c.offset + 8 + c.length) { // not when the flip is in the CRC itself
      // The CRC over the chunk's original extent, where it was (a changed length moves nothing).
      const end = c.offset + 8 + c.length;
      new DataView(out.buffer).setUint32(end, crc32c(out, 0, c.offset, end), true);
    }
  }
  return out;
}

function checkFlips(bytes, d, count, seed, what) {
  const r = rng(seed);
  const original = decodePmSync(bytes, d);
  const stats = { refused: 0, harmless: 0, messages: new Map() };
  for (let i = 0; i < count; i++) {
    const fix = i % 4 !== 0; // a quarter with the CRC left as it was
    const pos = Math.floor(r() * bytes.length), bit = Math.floor(r() * 8);
    const res = attempt(flip(bytes, pos, bit, fix), d);
    if (res.ok) {
      // Harmless: a reserved byte, a newer minor, an informational flag... the same mesh.
      assert.equal(res.out.complete, true, `${what}: flip ${pos}.${bit} accepted but not complete`);
      assert.equal(res.out.decoder.checksum(), original.head.finestChecksum, `${what}: flip ${pos}.${bit}`);
      stats.harmless++;
    } else {
      if (!fix) {
        assert.match(res.error.message, /^(CRC mismatch|bad signature|chunk|truncated|bytes after DONE)/,
          `${what}: flip ${pos}.${bit} without CRC fix`);
      }
      stats.refused++;
      const kind = res.error.message.replace(/\d+/g, 'N');
      stats.messages.set(kind, (stats.messages.get(kind) || 0) + 1);
    }
  }
  // The Draco module still works after all that.
  assert.equal(decodePmSync(bytes, d).complete, true, `${what}: a clean decode after the flips`);
  return stats;
}

test('random bit flips throw PmError or decode to the same mesh', { timeout: 120000 }, async (t) => {
  const d = await draco();
  const s1 = checkFlips(fixture, d, 300, 5, 'fixture');
  t.diagnostic(`fixture: ${s1.refused} refused, ${s1.harmless} harmless; ${s1.messages.size} kinds of message`);
  if (env.build) {
    const pm = buildPm(env.sample, []);
    const s2 = checkFlips(pm.bytes, d, 300, 6, 'sample');
    t.diagnostic(`sample: ${s2.refused} refused, ${s2.harmless} harmless`);
    // Flips aimed at the Draco bitstream and at the coded splits, CRC recomputed.
    const c = chunks(pm.bytes);
    const r = rng(9);
    for (const target of [c[1], c[2], c[c.length - 2]]) {
      for (let i = 0; i < 60; i++) {
        const pos = target.offset + 8 + Math.floor(r() * target.length);
        attempt(flip(pm.bytes, pos, Math.floor(r() * 8), true), d);
      }
    }
    assert.equal(decodePmSync(pm.bytes, d).complete, true, 'Draco still decodes after damaged bitstreams');
  }
});

test('random chunks and garbage after a valid start throw PmError', async () => {
  const d = await draco();
  const c = chunks(fixture);
  const start = fixture.subarray(0, c[2].offset);
  const r = rng(3);
  for (let i = 0; i < 300; i++) {
    const len = Math.floor(r() * 200);
    const body = new Uint8Array(len).map(() => Math.floor(r() * 256));
    const type = ['VSPL', 'DONE', 'BASE', 'HEAD', 'vspl', 'Xxxx'][i % 6];
    const chunk = i % 2 === 1;
    const stream = chunk ? concat(start, makeChunk(type, body)) : concat(start, body);
    const res = attempt(stream, d);
    if (res.ok) {
      // Only an optional chunk (or nothing at all) is harmless here.
      assert.ok(chunk ? type[0] === type[0].toLowerCase() : len === 0, `accepted ${chunk ? type : 'garbage'}`);
    }
  }
  // A VSPL with random coded bytes after a valid header: refused, never another error.
  const hdr = fixture.slice(c[3].offset + 8, c[3].offset + 8 + 28);
  for (let i = 0; i < 200; i++) {
    const body = new Uint8Array(5 + Math.floor(r() * 300)).map(() => Math.floor(r() * 256));
    body[5] = 0; // the range coder's first byte
    const p = concat(hdr, Uint8Array.of(Math.floor(r() * 6), Math.floor(r() * 6)),
      Uint8Array.of(Math.floor(r() * 256), Math.floor(r() * 256), Math.floor(r() * 8)), body);
    p[24] = 1 + (i % 6);
    const res = attempt(concat(fixture.subarray(0, c[3].offset), makeChunk('VSPL', p)), d);
    assert.equal(res.ok, false);
  }
});

function havePython() {
  const r = spawnSync('python3', ['-c', 'print(1)']);
  return r.status === 0;
}

test('bit flips: the same streams refused as by scripts/pm_reference.py, with the same messages', { timeout: 180000 }, async (t) => {
  if (!env.build) {
    t.skip('PM_BUILD is not set (the path of pmstream-build): skipped');
    return;
  }
  if (!havePython()) {
    t.skip('python3 is missing: skipped');
    return;
  }
  const d = await draco();
  // The small mesh in every VSPL encoding (a raw base: no draco_decoder needed).
  const ply = writeTmp('ico-py.ply', icospherePly(2));
  const variants = [[], ['--format', '1.1'], ['--format', '1.2'], ['--format', '1.3'],
    ['--format', '1.4'], ['--format', '1.4', '--mode', 'segment'], ['--vsplit-encoding', 'raw']];
  const r = rng(21);
  const files = [], flips = [];
  for (const options of variants) {
    const { bytes } = buildPm(ply, ['--base-faces', '24', '--base-encoding', 'raw', ...options]);
    for (let i = 0; i < 40; i++) {
      const pos = 8 + Math.floor(r() * (bytes.length - 8)), bit = Math.floor(r() * 8);
      const bad = flip(bytes, pos, bit, i % 5 !== 0);
      files.push(writeTmp(`flip${files.length}.pm`, bad));
      flips.push({ pos, bit, bad, options });
    }
    if (options.length) continue;
    // Hand-made topology errors in the raw base mesh (CRC recomputed): a repeated corner, a
    // face given twice (its directed edges twice), one turned over, a vertex with two fans.
    const base = chunks(bytes)[1];
    const p0 = base.offset + 8;
    const nv = new DataView(bytes.buffer, bytes.byteOffset).getUint32(p0 + 4, true);
    const fpos = (f, k) => p0 + 12 + 12 * nv + 12 * f + 4 * k;
    const edits = [
      (dv) => dv.setUint32(fpos(3, 1), dv.getUint32(fpos(3, 0), true), true),
      (dv) => { for (let k = 0; k < 3; k++) dv.setUint32(fpos(5, k), dv.getUint32(fpos(2, k), true), true); },
      (dv) => { const a = dv.getUint32(fpos(7, 1), true); dv.setUint32(fpos(7, 1), dv.getUint32(fpos(7, 2), true), true); dv.setUint32(fpos(7, 2), a, true); },
      (dv) => dv.setUint32(fpos(9, 0), dv.getUint32(fpos(0, 0), true), true),
      (dv) => dv.setUint32(fpos(11, 2), nv - 1, true),
    ];
    for (const [k, edit] of edits.entries()) {
      const bad = bytes.slice();
      edit(new DataView(bad.buffer));
      new DataView(bad.buffer).setUint32(base.offset + 8 + base.length, crc32c(bad, 0, base.offset, base.offset + 8 + base.length), true);
      files.push(writeTmp(`flip${files.length}.pm`, bad));
      flips.push({ pos: -1, bit: k, bad, options: ['base edit'] });
    }
  }
  const driver = [
    'import json, sys',
    'sys.dont_write_bytecode = True',
    `sys.path.insert(0, ${JSON.stringify(path.join(ROOT, 'scripts'))})`,
    'from pm_decode import decode_stream, verify_checksum',
    'from pm_format import FormatError',
    'for name in sys.argv[1:]:',
    '    try:',
    '        verify_checksum(decode_stream(open(name, "rb").read()))',
    '        print(json.dumps(None))',
    '    except FormatError as e:',
    '        print(json.dumps(str(e)))',
  ].join('\n');
  const py = execFileSync('python3', ['-c', driver, ...files], { maxBuffer: 1 << 24 }).toString().trim().split('\n');
  assert.equal(py.length, files.length);
  let agreed = 0;
  for (let i = 0; i < flips.length; i++) {
    const { pos, bit, bad, options } = flips[i];
    const js = attempt(bad, d);
    const jsMsg = js.ok ? null : js.error.message;
    assert.equal(jsMsg, JSON.parse(py[i]), `${options.join(' ')} flip ${pos}.${bit}: JS and Python disagree`);
    agreed++;
  }
  t.diagnostic(`${agreed} flips: same outcome and message`);
});

test('a split with a wing not adjacent to vs, hand-made on a built file, is refused', async (t) => {
  if (!env.build) {
    t.skip('PM_BUILD is not set (the path of pmstream-build): skipped');
    return;
  }
  const d = await draco();
  const pm = buildPm(env.sample, ['--vsplit-encoding', 'raw']);
  const c = chunks(pm.bytes);
  const k = 4; // the third VSPL
  const dec = new PmDecoder(d);
  dec.push(pm.bytes.subarray(0, c[k].offset));
  const payload = pm.bytes.slice(c[k].offset + 8, c[k].offset + 8 + c[k].length);
  const dv = new DataView(payload.buffer);
  const first = dv.getUint32(0, true);
  const vs = dv.getUint32(28, true);
  const n = dec._mesh.fan(vs);
  const around = new Set([vs, ...dec._mesh.fanA.subarray(0, n), ...dec._mesh.fanB.subarray(0, n)]);
  let w = 0;
  while (around.has(w)) w++;
  for (const [off, name] of [[32, 'vl'], [36, 'vr']]) {
    const p = payload.slice();
    new DataView(p.buffer).setUint32(off, w, true);
    const bad = concat(pm.bytes.subarray(0, c[k].offset), makeChunk('VSPL', p), pm.bytes.subarray(c[k].offset + 12 + c[k].length));
    const res = attempt(bad, d);
    assert.equal(res.ok, false, `${name} not adjacent accepted`);
    assert.equal(res.error.message, `batch ${k - 1}, split ${first} (record 0): wing ${w} is not a neighbour of ${vs}`);
  }
});
