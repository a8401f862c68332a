// Streams a model over the WebSocket of PROTOCOL.md section 6 into a PmDecoder, in a browser
// (or in node with a WebSocket implementation passed in). Binary frames carry whole chunks, so
// the mesh is valid after each one; frames are decoded in arrival order, in slices of time
// that leave the page turns to draw the mesh as it sharpens. A connection that drops before
// `end` is resumed from the last batch decoded (section 6.3).

import { PmError } from './pmstream.js';
import { DEFAULT_SLICE_MS, SliceFeeder } from './page_slices.js';

export class StreamError extends Error {}

// The WebSocket URL of a model: `server` is ws://host:port or wss://host:port (an http(s)://
// address is turned into its ws(s):// twin), query parameters of section 6.1 from `params`.
export function streamUrl(server, model, params = {}) {
  const base = server.replace(/^http(s?):\/\//, 'ws$1://').replace(/\/+$/, '');
  const query = Object.entries(params)
    .filter(([, v]) => v !== undefined && v !== null && v !== '')
    .map(([k, v]) => `${encodeURIComponent(k)}=${encodeURIComponent(v)}`)
    .join('&');
  return `${base}/v1/stream/${encodeURIComponent(model)}${query ? '?' + query : ''}`;
}

// What the model's HTTP detail says after a refused upgrade, or '' when it says nothing more.
async function explainRefusal(server, model, token) {
  if (typeof fetch !== 'function') return '';
  const url = server.replace(/^ws(s?):\/\//, 'http$1://').replace(/\/+$/, '') +
    `/v1/models/${encodeURIComponent(model)}`;
  try {
    const r = await fetch(url, { headers: token ? { Authorization: `Bearer ${token}` } : {} });
    if (r.ok) return '';
    const body = (await r.text()).trim().slice(0, 200);
    return `GET ${url}: ${r.status}${body ? ' ' + body : ''}`;
  } catch (error) {
    return `GET ${url} failed too (${error.message})`;
  }
}

// Runs one stream to its end. Options:
//   server, model, token        where, what, and the server's --token if it has one
//   decoder                     a PmDecoder (fed every binary frame)
//   maxFaces, maxError, rate    section 6.1's limits and the rate cap (bytes per second)
//   resumes                     how many dropped connections to resume (default 3)
//   onEvent(event)              each decoder event (head, base, batch, done)
//   onMessage(message)          each control message (hello, end)
//   onBytes(total)              as each binary frame arrives: the stream's bytes so far
//   onFrame(bytes)              each binary frame as it arrived (a Uint8Array)
//   signal                      an AbortSignal: aborting sends `stop` (the stream then ends
//                               with `end`, reason "stopped", and resolves as usual)
//   WebSocketImpl               defaults to the global WebSocket
//   sliceMs                     the longest the decoder runs before the page gets a turn to
//                               draw (default 8 ms; 0: each frame is decoded in one go)
// Resolves with { hello, end, bytes, connections, yields, longestSliceMs } once `end`
// arrives (yields: the turns given to the page while decoding); rejects with a
// StreamError (refused, dropped too often, protocol violation) or the decoder's PmError.
export function streamModel(options) {
  const {
    server, model, token, decoder, maxFaces, maxError, rate, resumes = 3,
    onEvent = () => {}, onMessage = () => {}, onBytes = () => {}, onFrame = () => {}, signal,
    WebSocketImpl = globalThis.WebSocket, sliceMs = DEFAULT_SLICE_MS,
  } = options;
  if (!WebSocketImpl) throw new StreamError('no WebSocket implementation');
  let bytes = 0;
  let batches = 0;  // batches decoded: where a resume starts
  let haveBase = false;
  let connections = 0;
  let firstHello = null;
  let failure = null;
  // Messages and closes are handled in arrival order, but binary frames are decoded in slices
  // (page_slices.js), so they wait in this queue: a close is acted on (resolve, resume, fail)
  // only after every frame before it is decoded.
  const queue = [];
  let draining = false;
  const feeder = new SliceFeeder(sliceMs);

  return new Promise((resolve, reject) => {
    const fail = (error) => {
      if (!failure) failure = error;
      reject(failure);
    };
    const asStreamError = (error) => (error instanceof PmError || error instanceof StreamError
      ? error : new StreamError(`stream: ${error.message}`));

    const drain = async () => {
      if (draining) return;
      draining = true;
      feeder.begin();
      while (queue.length && !failure) {
        const task = queue.shift();
        try {
          await task();
        } catch (error) {
          fail(asStreamError(error));
        }
      }
      queue.length = 0;
      draining = false;
    };
    const later = (task) => {
      queue.push(task);
      drain();
    };

    const connect = () => {
      const params = { max_faces: maxFaces, max_error: maxError, rate, token };
      if (connections > 0) {
        params.from_batch = batches;
        params.checksum = firstHello.finest_checksum;
      }
      connections += 1;
      const ws = new WebSocketImpl(streamUrl(server, model, params));
      ws.binaryType = 'arraybuffer';
      let hello = null;
      let end = null;
      const stop = () => {
        if (ws.readyState === 1) ws.send(JSON.stringify({ type: 'stop' }));
      };
      signal?.addEventListener('abort', stop);
      ws.onopen = () => { if (signal?.aborted) stop(); };

      // A failed task closes this connection (its close is then ignored: `failure` is set).
      const guarded = (task) => async () => {
        try {
          await task();
        } catch (error) {
          fail(asStreamError(error));
          ws.close(1000);
        }
      };

      ws.onmessage = (message) => {
        if (failure) return;
        if (typeof message.data === 'string') {
          later(guarded(() => {
            const m = JSON.parse(message.data);
            if (m.type === 'hello') {
              hello = m;
              if (!firstHello) firstHello = m;
            } else if (m.type === 'end') {
              end = m;
            } else {
              throw new StreamError(`unknown server message type "${m.type}"`);
            }
            onMessage(m);
          }));
          return;
        }
        // Counted as they arrive, so that progress shows the link, not the decoder.
        const chunkBytes = new Uint8Array(message.data);
        bytes += chunkBytes.length;
        onFrame(chunkBytes);
        onBytes(bytes);
        later(guarded(async () => {
          if (!hello) throw new StreamError('binary frame before the hello message');
          await feeder.feed(decoder, chunkBytes, (event) => {
            if (event.type === 'batch') batches += 1;
            if (event.type === 'base') haveBase = true;
            onEvent(event);
          });
        }));
      };

      ws.onclose = (close) => {
        signal?.removeEventListener('abort', stop);
        later(() => closed(close));
      };

      const closed = (close) => {
        if (failure) return;
        if (end) {
          resolve({
            hello: firstHello, end, bytes, connections,
            yields: feeder.yields, longestSliceMs: feeder.longestMs,
          });
          return;
        }
        if (!hello) {
          // Browsers hide a refused upgrade's HTTP status (section 6.1); the model's HTTP
          // detail (section 6.6) usually says why: 404 unknown model, 401 token, 403 origin.
          const what = `the server refused the stream of "${model}" or could not be reached ` +
            `(close code ${close.code}${close.reason ? ': ' + close.reason : ''})`;
          explainRefusal(server, model, token).then(
            (why) => fail(new StreamError(why ? `${what}; ${why}` : what)));
          return;
        }
        if (close.code !== 1006 && close.code !== 1001 && close.code !== 1011) {
          fail(new StreamError(`the server closed the stream with ${close.code}` +
            (close.reason ? `: ${close.reason}` : '')));
          return;
        }
        if (!haveBase || connections > resumes) {
          fail(new StreamError(`the connection dropped (${close.code}) ` +
            (haveBase ? `after ${connections} connections` : 'before the base mesh arrived')));
          return;
        }
        if (signal?.aborted) {
          fail(new StreamError('stopped, and the connection dropped before the end message'));
          return;
        }
        connect();  // resume from the batches already decoded (section 6.3)
      };
    };
    connect();
  });
}
