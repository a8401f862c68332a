// Decoding a large stream takes seconds (knot-1m: about 2.4 s), and a page that decodes it in
// one go neither draws nor answers input meanwhile. A SliceFeeder feeds the decoder in small
// pieces and gives the page back whenever a slice of time has been used, so the mesh shown
// keeps sharpening while the bytes that came at once are decoded.

export const DEFAULT_SLICE_MS = 8;
// Small: a piece holds about one batch (bunny.ply's and knot-1m's are 6 kB at most), and a
// batch is decoded whole once its last piece arrives.
const PIECE_BYTES = 4096;

/** Lets the page draw and handle input, then continues (scheduler.yield where there is one). */
export function yieldToPage() {
  const scheduler = globalThis.scheduler;
  if (scheduler && typeof scheduler.yield === 'function') return scheduler.yield();
  return new Promise((resolve) => setTimeout(resolve, 0));
}

const now = () => globalThis.performance.now();

export class SliceFeeder {
  /** sliceMs: the longest the decoder runs before the page gets a turn (0: never yields). */
  constructor(sliceMs = DEFAULT_SLICE_MS) {
    this.sliceMs = sliceMs;
    this.sliceStart = now();
    this.yields = 0;       // turns given back to the page
    this.longestMs = 0;    // the longest run without one
  }

  /** Starts a slice: call when work starts after the page was idle (waiting for bytes). */
  begin() {
    this.sliceStart = now();
  }

  /** Pushes `bytes` into `decoder` piece by piece, calling onEvent(event) for each event. */
  async feed(decoder, bytes, onEvent) {
    const pieces = this.sliceMs > 0 ? PIECE_BYTES : Math.max(bytes.length, 1);
    for (let at = 0; at < bytes.length; at += pieces) {
      for (const event of decoder.push(bytes.subarray(at, at + pieces))) onEvent(event);
      await this.pause();
    }
  }

  /** Yields to the page if this slice's time is used up. */
  async pause() {
    const used = now() - this.sliceStart;
    this.longestMs = Math.max(this.longestMs, used);
    if (this.sliceMs <= 0 || used < this.sliceMs) return;
    this.yields += 1;
    await yieldToPage();
    this.sliceStart = now();
  }
}
