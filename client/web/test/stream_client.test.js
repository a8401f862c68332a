// streamModel's decoding in slices (page_slices.js), with a scripted stand-in for the
// browser's WebSocket (node 20 has none; tests/tools/viewer_test.py runs the same code in
// Chromium against the real pmstream-server). Frames that arrive at once are decoded in
// slices that give the event loop turns; a close is acted on only after the frames before it
// are decoded, so a resume asks for the right batch.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { PmDecoder, decodePm, decodePmSync } from '../src/pmstream.js';
import { streamModel } from '../src/stream_client.js';
import { FIXTURE, buildPm, chunks, draco, env } from './helpers.js';

// A WebSocket that plays a script: connection i gets script[i](url) -> [message...], where a
// message is a string (text), a Uint8Array (binary) or {close: code}. Everything arrives in
// one go, as from a fast link.
function scriptedSocket(script, urls) {
  return class {
    constructor(url) {
      urls.push(url);
      this.readyState = 0;
      this.sent = [];
      const messages = script[urls.length - 1](new URL(url));
      setTimeout(() => {
        this.readyState = 1;
        this.onopen?.();
        for (const m of messages) {
          if (m.close) {
            this.readyState = 3;
            this.onclose({ code: m.close, reason: '' });
            return;
          }
          this.onmessage({ data: typeof m === 'string' ? m : m.slice().buffer });
        }
      }, 0);
    }
    send(text) { this.sent.push(text); }
    close() { this.readyState = 3; }
  };
}

const hello = (bytes) => JSON.stringify({ type: 'hello', bytes: bytes.length, finest_checksum: 'c0ffee00' });
const end = JSON.stringify({ type: 'end', reason: 'complete' });

/** A stream whose first connection drops after `cutBatches` batches (all sent in one frame). */
async function runCutStream(bytes, cutBatches, sliceMs) {
  const c = chunks(bytes);
  const vspl = c.filter((x) => x.type === 'VSPL');
  const cut = vspl[cutBatches].offset;
  const urls = [];
  const script = [
    () => [hello(bytes), bytes.subarray(0, cut), { close: 1006 }],
    (url) => {
      const from = Number(url.searchParams.get('from_batch'));
      return [hello(bytes), bytes.subarray(vspl[from].offset), end, { close: 1000 }];
    },
  ];
  const d = await draco();
  const decoder = new PmDecoder(d);
  const events = [];
  // Turns the event loop gets while the stream runs (a timer chain, as a page's frames).
  let turns = 0;
  let ticking = true;
  const tick = () => { if (ticking) { turns += 1; setTimeout(tick, 0); } };
  setTimeout(tick, 0);
  const result = await streamModel({
    server: 'ws://127.0.0.1:1', model: 'm', decoder, sliceMs,
    onEvent: (e) => events.push(e), WebSocketImpl: scriptedSocket(script, urls),
  });
  ticking = false;
  return { result, events, urls, decoder, turns };
}

test('a resume asks for the batches decoded before the drop, also when decoding in slices', async () => {
  const bytes = new Uint8Array(fs.readFileSync(FIXTURE));
  const whole = decodePmSync(bytes, await draco());
  for (const sliceMs of [0, 1e-6, 8]) {
    const { result, events, urls, decoder } = await runCutStream(bytes, 2, sliceMs);
    assert.equal(urls.length, 2, `sliceMs ${sliceMs}`);
    assert.match(urls[1], /from_batch=2&checksum=c0ffee00/, `sliceMs ${sliceMs}`);
    assert.equal(result.connections, 2);
    assert.equal(result.end.reason, 'complete');
    assert.deepEqual(events, whole.events, `sliceMs ${sliceMs}: the events of a decode in one go`);
    assert.equal(decoder.complete, true);
    assert.equal(decoder.checksum(), decoder.head.finestChecksum);
  }
});

test('frames that arrive at once are decoded in slices that give the event loop turns', async (t) => {
  if (!env.build) {
    t.skip('PM_BUILD is not set (the path of pmstream-build): skipped');
    return;
  }
  const { bytes } = buildPm(env.sample, []);
  const d = await draco();
  const whole = decodePmSync(bytes, d);
  const batches = whole.batches.length;
  assert.ok(batches >= 8, `${batches} batches`);
  // A slice of (almost) no time: a turn after every piece of the frame, so at least one for
  // every 4 KB of the stream.
  const sliced = await runCutStream(bytes, Math.floor(batches / 2), 1e-6);
  assert.deepEqual(sliced.events, whole.events);
  assert.ok(sliced.result.yields >= Math.floor(bytes.length / 4096) - 2,
            `${sliced.result.yields} turns for ${bytes.length} bytes`);
  assert.ok(sliced.turns >= 3, `the timer ran ${sliced.turns} times`);
  // sliceMs 0: each frame in one go, no turns taken.
  const oneGo = await runCutStream(bytes, Math.floor(batches / 2), 0);
  assert.deepEqual(oneGo.events, whole.events);
  assert.equal(oneGo.result.yields, 0);
  // decodePm (the viewer's LOD slider) slices too, and gives the same mesh.
  for (const maxFaces of [undefined, whole.batches[Math.floor(batches / 3)].faces]) {
    const a = await decodePm(bytes, d, { maxFaces, sliceMs: 1e-6 });
    const b = decodePmSync(bytes, d, { maxFaces });
    assert.deepEqual(a.events, b.events);
    assert.equal(a.decoder.checksum(), b.decoder.checksum());
    assert.equal(a.checksumOk, b.checksumOk);
  }
});
