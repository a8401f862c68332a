// The range decoder, binarizations, models and coded vertex-split records (PROTOCOL.md 3.6).
//
// A port of scripts/pm_coder.py. Integers stay below 2^53 where the format bounds them (the
// range coder's state is u32, kept as non-negative doubles); the two sums that a crafted
// stream can push past 2^53 (the fan normal and C(u, v) of 3.6.6) fall back to BigInt.
// The placement prediction does the same binary64 operations in the same order as the Python.

import {
  ABSENT, PmError, LocatedError, bitlen, divTrunc, floorDiv, rnd, pyList, viewOf,
} from './pm_format.js';

const TWO53 = 9007199254740992;

// ---------------------------------------------------------------------------------------------
// Range decoder and binarizations (3.6.1, 3.6.2)

export class RangeDecoder {
  constructor(data) {
    this.data = data;
    this.pos = 5;
    this.overrun = false;
    if (data.length < 5 || data[0] !== 0) {
      throw new PmError('range-coded payload must start with a 0 byte and hold 5 bytes');
    }
    this.code = ((data[1] << 24) | (data[2] << 16) | (data[3] << 8) | data[4]) >>> 0;
    if (this.code === 0xffffffff) throw new PmError('range coder start code is 0xFFFFFFFF');
    this.range = 0xffffffff;
  }

  _normalize() {
    while (this.range < 0x1000000) {
      this.range = (this.range * 256) >>> 0;
      let b = 0;
      if (this.pos >= this.data.length) this.overrun = true;
      else b = this.data[this.pos++];
      this.code = ((this.code << 8) | b) >>> 0;
    }
  }

  /** A bit with context ctx[i] (a Uint16Array of probabilities, updated in place). */
  bit(ctx, i) {
    const p = ctx[i];
    const bound = (this.range >>> 11) * p;
    let b;
    if (this.code < bound) {
      this.range = bound;
      ctx[i] = p + ((2048 - p) >> 5);
      b = 0;
    } else {
      this.code -= bound;
      this.range -= bound;
      ctx[i] = p - (p >> 5);
      b = 1;
    }
    if (this.range < 0x1000000) this._normalize();
    return b;
  }

  direct() {
    this.range = this.range >>> 1;
    let b = 0;
    if (this.code >= this.range) {
      this.code -= this.range;
      b = 1;
    }
    if (this.range < 0x1000000) this._normalize();
    return b;
  }

  finish() {
    if (this.overrun) throw new PmError('range decoder read past the end of the payload');
    if (this.pos !== this.data.length) {
      throw new PmError(`coded payload has ${this.data.length - this.pos} unread bytes`);
    }
  }
}

function contexts(n) {
  return new Uint16Array(n).fill(1024);
}

export class UInt {
  constructor() {
    this.exp = contexts(40);
    this.mant = contexts(40);
  }

  read(rd) {
    let e = 0;
    while (e < 39 && rd.bit(this.exp, e)) e += 1;
    let n = 1;
    for (let i = e - 1; i >= 0; i--) {
      const b = i === e - 1 ? rd.bit(this.mant, e) : rd.direct();
      n = 2 * n + b;
    }
    return n - 1;
  }
}

export class SInt {
  constructor() {
    this.ctx = contexts(2); // zero, sign
    this.mag = new UInt();
  }

  read(rd) {
    if (!rd.bit(this.ctx, 0)) return 0;
    const negative = rd.bit(this.ctx, 1);
    const value = this.mag.read(rd) + 1;
    return negative ? -value : value;
  }
}

export class Index {
  constructor() {
    this.trees = new Array(33).fill(null);
  }

  read(rd, size) {
    let t = null;
    if (size <= 32) {
      t = this.trees[size];
      if (t === null) t = this.trees[size] = contexts(64);
    }
    let node = 1, value = 0;
    for (let k = bitlen(size - 1); k > 0; k--) {
      let b;
      if (t !== null) {
        b = rd.bit(t, node);
        node = 2 * node + b;
      } else {
        b = rd.direct();
      }
      value = 2 * value + b;
    }
    if (value >= size) throw new PmError(`index ${value} not below ${size}`);
    return value;
  }
}

function sintTable() {
  const out = [];
  for (let s = 0; s < 18; s++) out.push([new SInt(), new SInt(), new SInt()]);
  return out;
}

/** Per-record scratch of a group (encoding 6 decodes up to four fronts before their backs). */
export class Lane {
  constructor() {
    this.nb = new Int32Array(16);
    this.fanC = new Int32Array(16); // the fan of vs (Mesh.fan) when it was decoded
    this.fanA = new Int32Array(16);
    this.fanB = new Int32Array(16);
    this.fanN = 0;
    this.K = 0;
    this.vs = 0;
    this.closed = false;
    this.p = new Float64Array(3);
    this.il = -1;
    this.ir = -1;
    this.P = new Float64Array(3);
    this.sigma = 0;
    this.D = new Float64Array(3);
    this.N = new Float64Array(3);
    this.hasFrame = false;
    this.z = 2; this.t1 = 0; this.t2 = 1;
    this.Q = new Float64Array(3);
    // The decoded record.
    this.vl = ABSENT; this.vr = ABSENT;
    this.vsPos = new Float64Array(3);
    this.vtPos = new Float64Array(3);
    this.eBits = 0; this.mBits = 0;
  }

  grow(n) {
    n = Math.max(n, 2 * this.nb.length);
    this.nb = new Int32Array(n);
    this.fanC = new Int32Array(n);
    this.fanA = new Int32Array(n);
    this.fanB = new Int32Array(n);
  }
}

/** The models of 3.6.3, kept for the whole stream (with the decoder's scratch). */
export class Models {
  constructor(maxVertices) {
    this.roundSize = new UInt();
    this.vsFirst = new UInt();
    this.vsGap = new UInt();
    this.wings = contexts(2); // wings_both, wing_l
    this.vsFlag = contexts(16);
    this.vlIndex = new Index();
    this.vrOffset = new Index();
    this.placement = new Index();
    this.wingGap = new Index(); // encodings 4 to 6
    this.wingStart = new Index();
    this.edge = sintTable();
    this.offset = sintTable();
    this.offsetRest = sintTable();
    this.placeResidual = sintTable();
    this.errorDelta = new SInt();
    this.modelDelta = new SInt();
    // Scratch: the marks of a round (a stamp per vertex), the lanes of a group, the ring.
    this.mark = new Uint32Array(maxVertices);
    this.markStamp = 0;
    this.lanes = [new Lane(), new Lane(), new Lane(), new Lane()];
    this.ring = new Float64Array(48);
    this.keys = new Float64Array(32);
    this.order = new Int32Array(32);
    this.S = new Float64Array(13);
  }

  newRound() {
    if (this.markStamp >= 0xfffffff0) {
      this.mark.fill(0);
      this.markStamp = 0;
    }
    return ++this.markStamp;
  }
}

// ---------------------------------------------------------------------------------------------
// Coded records (3.6.4 - 3.6.6)

/** P and sigma of 3.6.6 into lane.P, lane.sigma (il or ir is -1 for a missing wing). */
export function prediction(mesh, lane) {
  const nb = lane.nb, K = lane.K, il = lane.il, ir = lane.ir, p = lane.p, pos = mesh.positions;
  if (K > 4096) {
    lane.P[0] = lane.P[1] = lane.P[2] = 0;
    lane.sigma = 0;
    return;
  }
  let st0 = 0, st1 = 0, st2 = 0, sa0 = 0, sa1 = 0, sa2 = 0, kT, kA;
  if (il >= 0 && ir >= 0) {
    kT = ((ir - il) % K + K) % K + 1;
    for (let t = 0; t < kT; t++) {
      const v = 3 * nb[(il + t) % K];
      st0 += pos[v]; st1 += pos[v + 1]; st2 += pos[v + 2];
    }
    kA = ((il - ir) % K + K) % K + 1;
    for (let t = 0; t < kA; t++) {
      const v = 3 * nb[(ir + t) % K];
      sa0 += pos[v]; sa1 += pos[v + 1]; sa2 += pos[v + 2];
    }
  } else {
    const v = 3 * nb[il >= 0 ? il : ir];
    st0 = pos[v]; st1 = pos[v + 1]; st2 = pos[v + 2];
    kT = 1;
    kA = K;
    for (let t = 0; t < K; t++) {
      const u = 3 * nb[t];
      sa0 += pos[u]; sa1 += pos[u + 1]; sa2 += pos[u + 2];
    }
  }
  const det = (kT + 1) * (kA + 1) - 1;
  lane.P[0] = divTrunc(kA * st0 - kT * sa0, det);
  lane.P[1] = divTrunc(kA * st1 - kT * sa1, det);
  lane.P[2] = divTrunc(kA * st2 - kT * sa2, det);
  let s = 0;
  for (let t = 0; t < K; t++) {
    const u = 3 * nb[t];
    s += Math.abs(pos[u] - p[0]) + Math.abs(pos[u + 1] - p[1]) + Math.abs(pos[u + 2] - p[2]);
  }
  lane.sigma = Math.min(17, bitlen(floorDiv(s, 3 * K)));
}

/** (N, z, t1, t2) of 3.6.6 for encoding 2 into the lane; lane.hasFrame false without a frame. */
export function frame(mesh, lane) {
  const nb = lane.nb, K = lane.K, p = lane.p, pos = mesh.positions;
  lane.hasFrame = false;
  lane.z = 2; lane.t1 = 0; lane.t2 = 1;
  if (K < 2 || K > 256) return;
  const terms = lane.closed ? K : K - 1;
  let big = 0;
  for (let i = 0; i < K; i++) {
    const u = 3 * nb[i];
    big = Math.max(big, Math.abs(pos[u] - p[0]), Math.abs(pos[u + 1] - p[1]), Math.abs(pos[u + 2] - p[2]));
  }
  let n0 = 0, n1 = 0, n2 = 0;
  if (terms * 2 * big * big < TWO53) {
    for (let i = 0; i < terms; i++) {
      const xv = 3 * nb[(i + 1) % K], yv = 3 * nb[i];
      const x0 = pos[xv] - p[0], x1 = pos[xv + 1] - p[1], x2 = pos[xv + 2] - p[2];
      const y0 = pos[yv] - p[0], y1 = pos[yv + 1] - p[1], y2 = pos[yv + 2] - p[2];
      n0 += x1 * y2 - x2 * y1;
      n1 += x2 * y0 - x0 * y2;
      n2 += x0 * y1 - x1 * y0;
    }
  } else {
    return bigFrame(mesh, lane, terms);
  }
  const m0 = Math.abs(n0), m1 = Math.abs(n1), m2 = Math.abs(n2);
  const mx = Math.max(m0, m1, m2);
  if (mx === 0) return;
  const z = m0 === mx ? 0 : m1 === mx ? 1 : 2;
  const shift = Math.max(0, bitlen(mx) - 16);
  const d = 2 ** shift;
  lane.N[0] = Math.floor(n0 / d); lane.N[1] = Math.floor(n1 / d); lane.N[2] = Math.floor(n2 / d);
  setAxes(lane, z);
}

function setAxes(lane, z) {
  lane.hasFrame = true;
  lane.z = z;
  lane.t1 = z === 0 ? 1 : 0;
  lane.t2 = z === 2 ? 1 : 2;
}

// The fan normal in exact integers, for rings whose sums could pass 2^53 (24-bit grids).
export function bigFrame(mesh, lane, terms) {
  const nb = lane.nb, K = lane.K, pos = mesh.positions;
  const p0 = BigInt(lane.p[0]), p1 = BigInt(lane.p[1]), p2 = BigInt(lane.p[2]);
  let n0 = 0n, n1 = 0n, n2 = 0n;
  for (let i = 0; i < terms; i++) {
    const xv = 3 * nb[(i + 1) % K], yv = 3 * nb[i];
    const x0 = BigInt(pos[xv]) - p0, x1 = BigInt(pos[xv + 1]) - p1, x2 = BigInt(pos[xv + 2]) - p2;
    const y0 = BigInt(pos[yv]) - p0, y1 = BigInt(pos[yv + 1]) - p1, y2 = BigInt(pos[yv + 2]) - p2;
    n0 += x1 * y2 - x2 * y1;
    n1 += x2 * y0 - x0 * y2;
    n2 += x0 * y1 - x1 * y0;
  }
  const abs = (x) => (x < 0n ? -x : x);
  const m = [abs(n0), abs(n1), abs(n2)];
  let mx = m[0];
  if (m[1] > mx) mx = m[1];
  if (m[2] > mx) mx = m[2];
  if (mx === 0n) return;
  const z = m[0] === mx ? 0 : m[1] === mx ? 1 : 2;
  const shift = BigInt(Math.max(0, mx.toString(2).length - 16));
  lane.N[0] = Number(n0 >> shift); lane.N[1] = Number(n1 >> shift); lane.N[2] = Number(n2 >> shift);
  setAxes(lane, z);
}

/** C(u, v) = rnd(-(N[t1] u + N[t2] v), N[z]) of 3.6.6, exact. */
export function frameC(lane, u, v) {
  if (!lane.hasFrame) return 0;
  const N = lane.N;
  if (Math.abs(u) < 2 ** 34 && Math.abs(v) < 2 ** 34) {
    return rnd(-(N[lane.t1] * u + N[lane.t2] * v), N[lane.z]);
  }
  let x = -(BigInt(N[lane.t1]) * BigInt(u) + BigInt(N[lane.t2]) * BigInt(v));
  let y = BigInt(N[lane.z]);
  if (y < 0n) {
    x = -x;
    y = -y;
  }
  const num = 2n * x + y, den = 2n * y;
  let q = num / den;
  if (num % den !== 0n && num < 0n) q -= 1n; // floor
  return Number(q);
}

function planeSums(S, a0, a1, a2, b0, b1, b2, c0, c1, c2) {
  const e0 = b0 - a0, e1 = b1 - a1, e2 = b2 - a2;
  const f0 = c0 - a0, f1 = c1 - a1, f2 = c2 - a2;
  const n0 = e1 * f2 - e2 * f1;
  const n1 = e2 * f0 - e0 * f2;
  const n2 = e0 * f1 - e1 * f0;
  const d = n0 * a0 + n1 * a1 + n2 * a2;
  S[0] += n0 * n0;
  S[1] += n0 * n1;
  S[2] += n0 * n2;
  S[3] += n1 * n1;
  S[4] += n1 * n2;
  S[5] += n2 * n2;
  S[6] += d * n0;
  S[7] += d * n1;
  S[8] += d * n2;
  S[9] += n0;
  S[10] += n1;
  S[11] += n2;
  S[12] += d;
}

/**
 * The prediction Q of vs(after) of encodings 3, 4 and 6 (3.6.6) into lane.Q; returns false where
 * it is not defined. Binary64, every operation in the order of the Python (and PROTOCOL.md).
 */
export function predictPlacement(mesh, lane, limit, models) {
  const K = lane.K;
  if (K < 3 || K > 256) return false;
  const nb = lane.nb, p = lane.p, pos = mesh.positions, il = lane.il, ir = lane.ir;
  if (models.ring.length < 3 * K) models.ring = new Float64Array(3 * K);
  const ring = models.ring;
  for (let i = 0; i < K; i++) {
    const u = 3 * nb[i];
    ring[3 * i] = pos[u] - p[0];
    ring[3 * i + 1] = pos[u + 1] - p[1];
    ring[3 * i + 2] = pos[u + 2] - p[2];
  }
  const d0 = lane.D[0], d1 = lane.D[1], d2 = lane.D[2];
  let y0 = -d0 * 0.5, y1 = -d1 * 0.5, y2 = -d2 * 0.5;
  const run = ((ir - il) % K + K) % K;
  const S = models.S;
  let flatness = 0.0;
  for (let iter = 0; iter < 3; iter++) {
    const t0 = y0 + d0, t1 = y1 + d1, t2 = y2 + d2;
    S.fill(0);
    for (let i = 0; i < K; i++) {
      const j = 3 * ((i + 1) % K), k = 3 * i;
      if (((i - il) % K + K) % K < run) {
        planeSums(S, t0, t1, t2, ring[j], ring[j + 1], ring[j + 2], ring[k], ring[k + 1], ring[k + 2]);
      } else {
        planeSums(S, y0, y1, y2, ring[j], ring[j + 1], ring[j + 2], ring[k], ring[k + 1], ring[k + 2]);
      }
    }
    const l = 3 * il, r3 = 3 * ir;
    planeSums(S, y0, y1, y2, t0, t1, t2, ring[l], ring[l + 1], ring[l + 2]);
    planeSums(S, t0, t1, t2, y0, y1, y2, ring[r3], ring[r3 + 1], ring[r3 + 2]);
    const trace = S[0] + S[3] + S[5];
    if (!(trace > 0) || !Number.isFinite(trace)) return false;
    const r = trace * 1e-7;
    // det of the plain matrix (its cofactors, as _cofactors computes them)
    {
      const m00 = S[0], m01 = S[1], m02 = S[2], m11 = S[3], m12 = S[4], m22 = S[5];
      const c00 = m11 * m22 - m12 * m12;
      const c01 = m02 * m12 - m01 * m22;
      const c02 = m01 * m12 - m02 * m11;
      const detPlain = m00 * c00 + m01 * c01 + m02 * c02;
      const third = trace / 3;
      flatness = detPlain / (third * third * third);
    }
    const m00 = S[0] + r, m01 = S[1], m02 = S[2], m11 = S[3] + r, m12 = S[4], m22 = S[5] + r;
    const c00 = m11 * m22 - m12 * m12;
    const c01 = m02 * m12 - m01 * m22;
    const c02 = m01 * m12 - m02 * m11;
    const c11 = m00 * m22 - m02 * m02;
    const c12 = m01 * m02 - m00 * m12;
    const c22 = m00 * m11 - m01 * m01;
    const det = m00 * c00 + m01 * c01 + m02 * c02;
    if (!(det > 0) || !Number.isFinite(det)) return false;
    const v0 = S[6] + r * (y0 + d0 * 0.5), v1 = S[7] + r * (y1 + d1 * 0.5), v2 = S[8] + r * (y2 + d2 * 0.5);
    let x0 = (c00 * v0 + c01 * v1 + c02 * v2) / det;
    let x1 = (c01 * v0 + c11 * v1 + c12 * v2) / det;
    let x2 = (c02 * v0 + c12 * v1 + c22 * v2) / det;
    const g0 = S[9], g1 = S[10], g2 = S[11];
    const w0 = (c00 * g0 + c01 * g1 + c02 * g2) / det;
    const w1 = (c01 * g0 + c11 * g1 + c12 * g2) / det;
    const w2 = (c02 * g0 + c12 * g1 + c22 * g2) / det;
    const den = g0 * w0 + g1 * w1 + g2 * w2;
    if (den > 0) {
      const u = (g0 * x0 + g1 * x1 + g2 * x2 - S[12]) / den;
      x0 = x0 - u * w0;
      x1 = x1 - u * w1;
      x2 = x2 - u * w2;
    }
    y0 = y0 - x0;
    y1 = y1 - x1;
    y2 = y2 - x2;
  }
  if (!(flatness > 1e-8)) return false;
  const lim = 2 ** 30;
  if (!(Math.abs(y0) < lim && Math.abs(y1) < lim && Math.abs(y2) < lim)) return false;
  const Q = lane.Q;
  Q[0] = p[0] + Math.floor(y0 + 0.5);
  Q[1] = p[1] + Math.floor(y1 + 0.5);
  Q[2] = p[2] + Math.floor(y2 + 0.5);
  return Q[0] >= 0 && Q[0] <= limit && Q[1] >= 0 && Q[1] <= limit && Q[2] >= 0 && Q[2] <= limit;
}

/** What the records of a coded batch carry from one record to the next. */
export class BatchState {
  constructor(payload, encoding, prevEBits, prevMBits) {
    const header = encoding === 1 ? 4 : 5; // encodings 2 to 6 add offset_shift
    if (payload.length < header + 5) throw new PmError('coded VSPL payload too short');
    this.encoding = encoding;
    this.errorShift = payload[0];
    this.modelShift = payload[1];
    this.edgeWeight = viewOf(payload).getInt16(2, true);
    this.offsetShift = encoding !== 1 ? payload[4] : 0;
    if (Math.max(this.errorShift, this.modelShift, this.offsetShift) > 31) {
      throw new PmError('coded VSPL shift over 31');
    }
    this.rd = new RangeDecoder(payload.subarray(header));
    this.prevE = Math.floor(prevEBits / 2 ** this.errorShift);
    this.prevM = Math.floor(prevMBits / 2 ** this.modelShift);
    this.decoded = 0; // records decoded so far
  }
}

function decodeVs(st, models, mesh, first, prevVs, n0, stamp) {
  const rd = st.rd;
  if (first) {
    const vs = models.vsFirst.read(rd);
    if (vs >= n0) throw new PmError(`vs_first ${vs} not below ${n0}`);
    return vs;
  }
  const limit = Math.min(n0 - 1, prevVs + 1024);
  const mark = models.mark;
  if (st.encoding === 1) {
    let g = models.vsGap.read(rd);
    for (let v = prevVs + 1; v <= limit; v++) {
      if (mark[v] !== stamp) {
        if (g === 0) return v;
        g -= 1;
      }
    }
    throw new PmError("vs gap leads past the round's range");
  }
  const vdeg = mesh.vdeg;
  for (let v = prevVs + 1; v <= limit; v++) {
    if (mark[v] === stamp) continue;
    if (rd.bit(models.vsFlag, Math.min(vdeg[v], 15))) return v;
  }
  throw new PmError("no vs flag set in the round's range");
}

function sqDist(pos, v, p) {
  const a = pos[3 * v] - p[0], b = pos[3 * v + 1] - p[1], c = pos[3 * v + 2] - p[2];
  return a * a + b * b + c * c;
}

function decodeWings(st, models, mesh, lane) {
  const rd = st.rd, K = lane.K, closed = lane.closed;
  let hasL, hasR;
  if (closed || rd.bit(models.wings, 0)) {
    hasL = hasR = true;
  } else if (rd.bit(models.wings, 1)) {
    hasL = true;
    hasR = false;
  } else {
    hasL = false;
    hasR = true;
  }
  lane.il = lane.ir = -1;
  if (closed && st.encoding >= 4) { // canonical wings: vl before vr
    const gap = models.wingGap.read(rd, K - 1) + 1;
    let rank = models.wingStart.read(rd, K - gap);
    const m = K - gap;
    if (m <= 32) { // vl's rank among the starts, nearest pairs first (then by start)
      const keys = models.keys, order = models.order, nb = lane.nb, pos = mesh.positions, p = lane.p;
      for (let a = 0; a < m; a++) {
        const key = sqDist(pos, nb[a], p) + sqDist(pos, nb[a + gap], p);
        let j = a;
        while (j > 0 && keys[j - 1] > key) { // stable insertion: equal keys keep a's order
          keys[j] = keys[j - 1];
          order[j] = order[j - 1];
          j--;
        }
        keys[j] = key;
        order[j] = a;
      }
      rank = order[rank];
    }
    lane.il = rank;
    lane.ir = rank + gap;
    return;
  }
  if (hasL) {
    lane.il = models.vlIndex.read(rd, K);
    if (hasR) lane.ir = (lane.il + 1 + models.vrOffset.read(rd, K - 1)) % K;
  } else {
    lane.ir = models.vrOffset.read(rd, K);
  }
}

function decodeEdge(st, models, mesh, lane, limit) {
  const rd = st.rd, sigma = lane.sigma, D = lane.D, P = lane.P;
  let r0, r1, r2;
  if (st.encoding === 1) {
    const e = models.edge[sigma];
    r0 = e[0].read(rd);
    r1 = e[1].read(rd);
    r2 = e[2].read(rd);
  } else {
    frame(mesh, lane);
    const e = models.edge[sigma];
    const u = e[0].read(rd);
    const v = e[1].read(rd);
    const w = e[2].read(rd);
    const rz = w + frameC(lane, u, v);
    const z = lane.z;
    // R[t1] = u, R[t2] = v, R[z] = w + C (t1 < t2 the other two axes)
    if (z === 0) { r0 = rz; r1 = u; r2 = v; } else if (z === 1) { r0 = u; r1 = rz; r2 = v; } else { r0 = u; r1 = v; r2 = rz; }
  }
  const ew = st.edgeWeight;
  D[0] = r0 + floorDiv(ew * P[0] + 128, 256);
  D[1] = r1 + floorDiv(ew * P[1] + 128, 256);
  D[2] = r2 + floorDiv(ew * P[2] + 128, 256);
  for (let a = 0; a < 3; a++) {
    if (!(D[a] >= -limit && D[a] <= limit)) throw new PmError(`edge vector ${pyList(D)} out of range`);
  }
}

function decodePositions(st, models, lane, limit, guess) {
  const rd = st.rd, D = lane.D, p = lane.p, vsPos = lane.vsPos, vtPos = lane.vtPos;
  if (guess) { // encodings 3, 4, 6 with a prediction: vs(after) as its residual, in the frame
    const L = Math.abs(D[0]) + Math.abs(D[1]) + Math.abs(D[2]);
    const sigmaO = Math.min(17, bitlen(floorDiv(L, 3)));
    const pr = models.placeResidual[sigmaO];
    const u = pr[0].read(rd), v = pr[1].read(rd), w = pr[2].read(rd);
    if (Math.max(Math.abs(u), Math.abs(v)) > limit) throw new PmError('placement residual out of range');
    const res = [0, 0, 0];
    res[lane.t1] = u;
    res[lane.t2] = v;
    res[lane.z] = w + frameC(lane, u, v);
    const Q = lane.Q;
    for (let a = 0; a < 3; a++) {
      if (!(res[a] >= -limit && res[a] <= limit)) throw new PmError('placement residual out of range');
      vsPos[a] = Q[a] + res[a];
      vtPos[a] = vsPos[a] + D[a];
      if (!(vsPos[a] >= 0 && vsPos[a] <= limit && vtPos[a] >= 0 && vtPos[a] <= limit)) {
        throw new PmError('decoded position off the grid');
      }
    }
    return;
  }
  const j = models.placement.read(rd, 17);
  let sigmaO, step;
  if (st.encoding === 1) {
    sigmaO = lane.sigma;
    step = 1;
  } else {
    const L = Math.abs(D[0]) + Math.abs(D[1]) + Math.abs(D[2]);
    sigmaO = Math.min(17, bitlen(floorDiv(L, 3)));
    step = st.offsetShift === 0 ? 1 : Math.max(1, Math.floor(L / 2 ** st.offsetShift));
  }
  const rho = Math.min(17, bitlen(step));
  for (let a = 0; a < 3; a++) {
    let o = models.offset[sigmaO][a].read(rd);
    if (step > 1) {
      if (!(o >= -limit && o <= limit)) throw new PmError('placement offset out of range');
      o = o * step + models.offsetRest[rho][a].read(rd);
    }
    const q = p[a] - o;
    vsPos[a] = floorDiv(16 * q - j * D[a] + 7, 16);
    vtPos[a] = vsPos[a] + D[a];
    if (!(vsPos[a] >= 0 && vsPos[a] <= limit && vtPos[a] >= 0 && vtPos[a] <= limit)) {
      throw new PmError('decoded position off the grid');
    }
  }
}

function decodeErrors(st, models, lane) {
  const rd = st.rd;
  const e = st.prevE - models.errorDelta.read(rd);
  const m = st.prevM - models.modelDelta.read(rd);
  if (!(e >= 0 && e < 2 ** (32 - st.errorShift)) || !(m >= 0 && m < 2 ** (32 - st.modelShift))) {
    throw new PmError('decoded error out of range');
  }
  st.prevE = e;
  st.prevM = m;
  lane.eBits = e * 2 ** st.errorShift;
  lane.mBits = m * 2 ** st.modelShift;
}

/**
 * Decodes and applies `count` coded records; onRecord(lane) checks and applies each one
 * (lane.vs, vl, vr, vsPos, vtPos, eBits, mBits).
 */
export function decodeCodedBatch(payload, encoding, count, mesh, models, prevBits, head, onRecord) {
  const st = new BatchState(payload, encoding, prevBits[0], prevBits[1]);
  const limit = (1 << head.bits) - 1;
  try {
    decodeRounds(st, count, mesh, models, limit, onRecord);
    st.rd.finish();
  } catch (e) {
    if (e instanceof LocatedError || !(e instanceof PmError)) throw e;
    throw new PmError(`coded record ${st.decoded}, near byte ${st.rd.pos} of the coded bytes: ${e.message}`);
  }
}

function decodeRounds(st, count, mesh, models, limit, onRecord) {
  // Encoding 6 codes a round's records in groups of 4: the fronts, then the rest of each.
  const groupSize = st.encoding === 6 ? 4 : 1;
  const lanes = models.lanes;
  const mark = models.mark;
  const pos = mesh.positions;
  let done = 0;
  while (done < count) {
    const k = models.roundSize.read(st.rd) + 1;
    if (k > count - done) throw new PmError(`round of ${k} splits, only ${count - done} left in the batch`);
    const n0 = mesh.vertexCount;
    const stamp = models.newRound();
    let prevVs = -1;
    for (let g0 = 0; g0 < k; g0 += groupSize) {
      const gEnd = Math.min(k, g0 + groupSize);
      for (let r = g0; r < gEnd; r++) {
        const lane = lanes[r - g0];
        const vs = decodeVs(st, models, mesh, r === 0, prevVs, n0, stamp);
        const K = mesh.canonicalFan(vs);
        if (K < 2) throw new PmError(`vertex ${vs} has fewer than 2 neighbours`);
        if (lane.nb.length < K + 1) lane.grow(K + 1);
        const nb = lane.nb, mnb = mesh.nb, fn = mesh.fanN;
        for (let i = 0; i < K; i++) nb[i] = mnb[i];
        // The fan of vs, for the split: a group's earlier splits do not touch it (3.6.5).
        const fc = lane.fanC, fa = lane.fanA, fb = lane.fanB, mc = mesh.fanC, ma = mesh.fanA, mb = mesh.fanB;
        for (let i = 0; i < fn; i++) {
          fc[i] = mc[i]; fa[i] = ma[i]; fb[i] = mb[i];
        }
        lane.fanN = fn;
        lane.K = K;
        lane.vs = vs;
        lane.closed = mesh.fanClosed;
        lane.p[0] = pos[3 * vs]; lane.p[1] = pos[3 * vs + 1]; lane.p[2] = pos[3 * vs + 2];
        decodeWings(st, models, mesh, lane);
        prediction(mesh, lane);
        decodeEdge(st, models, mesh, lane, limit);
        mark[vs] = stamp;
        for (let i = 0; i < K; i++) mark[lane.nb[i]] = stamp;
        prevVs = vs;
      }
      for (let r = g0; r < gEnd; r++) {
        const lane = lanes[r - g0];
        let guess = false;
        if ((st.encoding === 3 || st.encoding === 4 || st.encoding === 6) && lane.closed) {
          // (lane's frame is decodeEdge's: the mesh has not changed since the front.)
          guess = predictPlacement(mesh, lane, limit, models);
        }
        decodePositions(st, models, lane, limit, guess);
        decodeErrors(st, models, lane);
        lane.vl = lane.il >= 0 ? lane.nb[lane.il] : ABSENT;
        lane.vr = lane.ir >= 0 ? lane.nb[lane.ir] : ABSENT;
        st.decoded += 1;
      }
      // The group's splits touch disjoint fans: applied after it, as after each record.
      for (let r = g0; r < gEnd; r++) onRecord(lanes[r - g0]);
    }
    done += k;
  }
}
