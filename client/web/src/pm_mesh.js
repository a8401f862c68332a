// The mesh, its vertex splits, canonical fan and finest-LOD checksum (PROTOCOL.md 1, 3.5).
//
// A port of scripts/pm_mesh.py on flat typed arrays: positions and faces in PM order,
// allocated once for the finest mesh, and the faces around every vertex as a doubly linked
// list of corners (corner c = 3 * face + slot), so that a split moves a corner from vs to vt
// in O(1). The fan of a vertex is rebuilt from its corners with per-vertex stamps (no
// allocation). Splits can be undone to the start of the batch (rollback), so that a batch
// that fails leaves the mesh at the last batch boundary. With a history (keepHistory()), every
// split stays logged, and the mesh moves to any vertex count it has had by undoing or redoing
// them (goToVertices()): a page coarsens and refines again without decoding anything.

import { ABSENT, PmError, crc32c, pyList } from './pm_format.js';

const NEXT = Int32Array.of(1, 2, 0);
const PREV = Int32Array.of(2, 0, 1);
const LITTLE_ENDIAN = new Uint8Array(Uint32Array.of(1).buffer)[0] === 1;
// A logged split: vs, vs's other position (before the split while it is applied, after it
// while it is undone: undo and redo swap it with the mesh's), vl, vr (-1 if absent), the
// number m of corners moved to vt, those m corners, then m again (so that the log reads
// backwards as well as forwards). vt's position stays in the positions array when undone.
const REC_HEAD = 7;

function grow(arr, n) {
  if (arr.length >= n) return arr;
  const out = new arr.constructor(Math.max(n, 2 * arr.length));
  out.set(arr);
  return out;
}

export class Mesh {
  /**
   * Room for maxVertices vertices and maxFaces faces: the finest mesh of HEAD, and as many faces
   * as the splits could make (base faces + 2 per split), so that a batch whose records make more
   * faces than it says fails at its end, with the Python's message.
   */
  constructor(maxVertices, maxFaces) {
    this.maxVertices = maxVertices;
    this.maxFaces = maxFaces;
    this.positions = new Int32Array(3 * maxVertices);
    this.faces = new Uint32Array(3 * maxFaces);
    this.vertexCount = 0;
    this.faceCount = 0;
    this.vhead = new Int32Array(maxVertices).fill(-1); // first corner at the vertex, or -1
    this.vdeg = new Uint32Array(maxVertices); // faces around the vertex (F(v) of 3.6.5)
    this.cnext = new Int32Array(3 * maxFaces);
    this.cprev = new Int32Array(3 * maxFaces);
    // Per-vertex stamps: the a and b corners of the last fan, and b's slot in it.
    this.stampA = new Uint32Array(maxVertices);
    this.stampB = new Uint32Array(maxVertices);
    this.slotB = new Int32Array(maxVertices);
    this.stamp = 0;
    // The last fan: fanC (corner at v), fanA, fanB of each face in fan order.
    this.gC = new Int32Array(16);
    this.gA = new Int32Array(16);
    this.gB = new Int32Array(16);
    this.fanC = new Int32Array(16);
    this.fanA = new Int32Array(16);
    this.fanB = new Int32Array(16);
    this.fanN = 0;
    this.fanClosed = false;
    this.nb = new Int32Array(16); // the last canonical fan
    // Log of the splits since beginBatch() (all of them with a history), records of REC_HEAD
    // + m + 1 entries; the mesh is the one after the records before logAt (= logLen unless
    // goToVertices() went back). batchStart: where the batch being applied began.
    this.log = new Int32Array(1024);
    this.logLen = 0;
    this.logAt = 0;
    this.batchStart = 0;
    this.logging = false;
    this.history = false;
    this.historyFrom = 0; // vertex count when the history began
  }

  /**
   * Keeps every split from now on (about 46 bytes each), so that goToVertices() can move the
   * mesh to any vertex count it has had since.
   */
  keepHistory() {
    if (this.history) return;
    this.history = true;
    this.logLen = this.logAt = this.batchStart = 0;
    this.historyFrom = this.vertexCount;
  }

  /** The largest vertex count goToVertices() can reach (the mesh's finest so far). */
  get historyVertices() {
    let n = this.vertexCount;
    for (let at = this.logAt; at < this.logLen; at += REC_HEAD + this.log[at + 6] + 1) n++;
    return n;
  }

  /**
   * Undoes or redoes logged splits until the mesh has n vertices (keepHistory() first; n between
   * the vertex count then and historyVertices). Throws PmError outside that range. Returns the
   * splits undone or redone as (vs, vt) pairs in the order they were first applied, whichever
   * the direction (what a geomorph between the two LODs needs).
   */
  goToVertices(n) {
    if (!this.history) throw new PmError('goToVertices needs keepHistory()');
    if (!Number.isInteger(n) || n < this.historyFrom || n > this.historyVertices) {
      throw new PmError(`no LOD of ${n} vertices in the history (${this.historyFrom} to ${this.historyVertices})`);
    }
    const moved = new Uint32Array(2 * Math.abs(n - this.vertexCount));
    for (let i = moved.length; this.vertexCount > n;) {
      // Undone last to first: the pairs are filled from the end.
      moved[--i] = this.vertexCount - 1;
      moved[--i] = this.log[this._recordStart(this.logAt)];
      this.logAt = this._undo(this.logAt);
    }
    for (let i = 0; this.vertexCount < n; i += 2) {
      moved[i] = this.log[this.logAt];
      moved[i + 1] = this.vertexCount;
      this.logAt = this._redo(this.logAt);
    }
    return moved;
  }

  /** goToVertices(historyVertices): back to the finest mesh, where new splits may be applied. */
  goToLast() {
    while (this.logAt < this.logLen) this.logAt = this._redo(this.logAt);
  }

  _nextStamp() {
    if (this.stamp >= 0xfffffff0) {
      this.stampA.fill(0);
      this.stampB.fill(0);
      this.stamp = 0;
    }
    return ++this.stamp;
  }

  _link(c, v) {
    const h = this.vhead[v];
    this.cnext[c] = h;
    this.cprev[c] = -1;
    if (h >= 0) this.cprev[h] = c;
    this.vhead[v] = c;
    this.vdeg[v] += 1;
  }

  _unlink(c, v) {
    const p = this.cprev[c], n = this.cnext[c];
    if (p >= 0) this.cnext[p] = n; else this.vhead[v] = n;
    if (n >= 0) this.cprev[n] = p;
    this.vdeg[v] -= 1;
  }

  /**
   * Sets the base mesh (LOD 0) and checks that it is an oriented manifold (3.2, checked by the
   * client): no repeated corner, every directed edge in at most one face, one fan per vertex.
   */
  setBase(positions, faces) {
    const nv = positions.length / 3, nf = faces.length / 3;
    if (nv > this.maxVertices || nf > this.maxFaces) throw new PmError('base mesh larger than HEAD says');
    this.positions.set(positions);
    this.faces.set(faces);
    this.vertexCount = nv;
    this.faceCount = nf;
    if (this.history) {
      this.logLen = this.logAt = this.batchStart = 0;
      this.historyFrom = nv;
    }
    const F = this.faces;
    let repeat = -1;
    for (let f = 0; f < nf; f++) {
      const x = F[3 * f], y = F[3 * f + 1], z = F[3 * f + 2];
      if (x === y || y === z || x === z) {
        repeat = f;
        break;
      }
    }
    for (let c = 3 * nf - 1; c >= 0; c--) this._link(c, F[c]);
    // The first directed edge that repeats, in face order (edge k of face f is corner 3f + k
    // to the next corner): per vertex, the second-smallest corner of each outgoing edge.
    const min1 = this.slotB, min2 = new Int32Array(nv);
    const seen = this.stampA;
    let dup = -1;
    for (let u = 0; u < nv; u++) {
      const stu = this._nextStamp();
      for (let c = this.vhead[u]; c >= 0; c = this.cnext[c]) {
        const w = F[c - (c % 3) + NEXT[c % 3]];
        if (seen[w] !== stu) {
          seen[w] = stu;
          min1[w] = c;
          min2[w] = -1;
        } else if (c < min1[w]) {
          min2[w] = min1[w];
          min1[w] = c;
        } else if (min2[w] < 0 || c < min2[w]) {
          min2[w] = c;
        }
      }
      for (let c = this.vhead[u]; c >= 0; c = this.cnext[c]) {
        const w = F[c - (c % 3) + NEXT[c % 3]];
        if (min2[w] >= 0 && (dup < 0 || min2[w] < dup)) dup = min2[w];
      }
    }
    if (repeat >= 0 && (dup < 0 || repeat <= Math.floor(dup / 3))) {
      throw new PmError(`base face ${pyList(F.subarray(3 * repeat, 3 * repeat + 3))} repeats a vertex`);
    }
    if (dup >= 0) {
      const u = F[dup], w = F[dup - (dup % 3) + NEXT[dup % 3]];
      throw new PmError(`base edge (${u}, ${w}) is in two faces the same way`);
    }
    for (let v = 0; v < nv; v++) this.fan(v);
  }

  /**
   * The faces around v in fan order: fanC[i] (the corner at v), fanA[i], fanB[i] for
   * i < fanN (the return value); fanClosed. Throws PmError if v is not manifold.
   */
  fan(v) {
    const deg = this.vdeg[v];
    if (this.gC.length < deg) {
      const n = Math.max(deg, 2 * this.gC.length);
      this.gC = new Int32Array(n); this.gA = new Int32Array(n); this.gB = new Int32Array(n);
      this.fanC = new Int32Array(n); this.fanA = new Int32Array(n); this.fanB = new Int32Array(n);
    }
    const F = this.faces, gC = this.gC, gA = this.gA, gB = this.gB, cnext = this.cnext;
    let n = 0;
    for (let c = this.vhead[v]; c >= 0; c = cnext[c]) {
      const k = c % 3, f3 = c - k;
      gC[n] = c;
      gA[n] = F[f3 + NEXT[k]];
      gB[n] = F[f3 + PREV[k]];
      n++;
    }
    this.fanN = 0;
    this.fanClosed = false;
    if (n === 0) return 0;
    // Around a manifold vertex every a and every b appears once (the base mesh is checked, and
    // a valid split keeps directed edges unique): next(i) is the face whose b is a_i.
    return n <= 24 ? this._orderSmall(v, n) : this._orderLarge(v, n);
  }

  // fan() for a few faces: linear searches, no memory but the gathered corners.
  _orderSmall(v, n) {
    const gC = this.gC, gA = this.gA, gB = this.gB;
    let starts = 0, start = -1;
    for (let i = 0; i < n; i++) {
      const b = gB[i];
      let j = 0;
      while (j < n && gA[j] !== b) j++;
      if (j === n) {
        starts++;
        start = i;
      }
    }
    if (starts > 1) throw new PmError(`vertex ${v} is not manifold (fan in pieces)`);
    const closed = starts === 0;
    if (closed) {
      start = 0;
      for (let i = 1; i < n; i++) if (gC[i] < gC[start]) start = i;
    }
    const fanC = this.fanC, fanA = this.fanA, fanB = this.fanB;
    let m = 0, i = start;
    for (;;) {
      fanC[m] = gC[i]; fanA[m] = gA[i]; fanB[m] = gB[i];
      m++;
      const a = gA[i];
      let nxt = 0;
      while (nxt < n && gB[nxt] !== a) nxt++;
      if (nxt === n || nxt === start) break;
      i = nxt;
      if (m > n) throw new PmError(`vertex ${v} has an inconsistent fan`);
    }
    if (m !== n) throw new PmError(`vertex ${v} is not manifold (fan in pieces)`);
    this.fanN = n;
    this.fanClosed = closed;
    return n;
  }

  // fan() for many faces: per-vertex stamps (which vertices are an a or a b, and b's slot).
  _orderLarge(v, n) {
    const gC = this.gC, gA = this.gA, gB = this.gB;
    const stampA = this.stampA, stampB = this.stampB, slotB = this.slotB;
    const st = this._nextStamp();
    for (let i = 0; i < n; i++) {
      stampB[gB[i]] = st; slotB[gB[i]] = i; stampA[gA[i]] = st;
    }
    let starts = 0, start = -1;
    for (let i = 0; i < n; i++) {
      if (stampA[gB[i]] !== st) {
        starts++;
        start = i;
      }
    }
    if (starts > 1) throw new PmError(`vertex ${v} is not manifold (fan in pieces)`);
    const closed = starts === 0;
    if (closed) {
      start = 0;
      for (let i = 1; i < n; i++) if (gC[i] < gC[start]) start = i;
    }
    const fanC = this.fanC, fanA = this.fanA, fanB = this.fanB;
    let m = 0, i = start;
    for (;;) {
      fanC[m] = gC[i]; fanA[m] = gA[i]; fanB[m] = gB[i];
      m++;
      const a = gA[i];
      if (stampB[a] !== st) break;
      const nxt = slotB[a];
      if (nxt === start) break;
      i = nxt;
      if (m > n) throw new PmError(`vertex ${v} has an inconsistent fan`);
    }
    if (m !== n) throw new PmError(`vertex ${v} is not manifold (fan in pieces)`);
    this.fanN = n;
    this.fanClosed = closed;
    return n;
  }

  /** nb of 3.6.4 into this.nb; returns K (this.fanClosed says whether the fan is closed). */
  canonicalFan(v) {
    const n = this.fan(v);
    if (this.nb.length < n + 1) this.nb = new Int32Array(Math.max(n + 1, 2 * this.nb.length));
    const nb = this.nb;
    if (n === 0) return 0;
    const fanB = this.fanB;
    if (!this.fanClosed) {
      for (let i = 0; i < n; i++) nb[i] = fanB[i];
      nb[n] = this.fanA[n - 1];
      return n + 1;
    }
    let k = 0;
    for (let i = 1; i < n; i++) if (fanB[i] < fanB[k]) k = i;
    for (let i = 0; i < n; i++) nb[i] = fanB[(k + i) % n];
    return n;
  }

  /** Starts logging splits so that rollback() can undo them. */
  beginBatch() {
    if (!this.history) this.logLen = this.logAt = 0;
    this.batchStart = this.logLen;
    this.logging = true;
  }

  /** Keeps the splits since beginBatch(). */
  commit() {
    if (!this.history) this.logLen = this.logAt = 0;
    this.batchStart = this.logLen;
    this.logging = false;
  }

  /** Undoes every split since beginBatch() (the mesh is as it was then). */
  rollback() {
    let end = this.logLen;
    while (end > this.batchStart) end = this._undo(end);
    this.logLen = this.logAt = end;
    this.logging = false;
  }

  // Undoes the split whose record ends at log[end] (the last one applied); returns where the
  // record begins. The record stays in the log (for _redo).
  _undo(end) {
    const log = this.log, F = this.faces, P = this.positions;
    const m = log[end - 1];
    const h = this._recordStart(end);
    const vs = log[h];
    const vt = this.vertexCount - 1;
    const added = (log[h + 4] >= 0 ? 1 : 0) + (log[h + 5] >= 0 ? 1 : 0);
    for (let k = 0; k < added; k++) {
      const f = this.faceCount - 1;
      for (let s = 0; s < 3; s++) this._unlink(3 * f + s, F[3 * f + s]);
      this.faceCount = f;
    }
    for (let k = h + REC_HEAD; k < h + REC_HEAD + m; k++) {
      const c = log[k];
      this._unlink(c, vt);
      F[c] = vs;
      this._link(c, vs);
    }
    this._swapPosition(vs, h);
    if (!this.history) {
      P[3 * vt] = 0; P[3 * vt + 1] = 0; P[3 * vt + 2] = 0;
    }
    this.vhead[vt] = -1;
    this.vdeg[vt] = 0;
    this.vertexCount = vt;
    return h;
  }

  // Where the record that ends at log[end] begins (its last entry repeats its m).
  _recordStart(end) {
    return end - 1 - this.log[end - 1] - REC_HEAD;
  }

  // Exchanges the position of vs with the one in the record at log[h].
  _swapPosition(vs, h) {
    const P = this.positions, log = this.log;
    for (let a = 0; a < 3; a++) {
      const x = P[3 * vs + a];
      P[3 * vs + a] = log[h + 1 + a];
      log[h + 1 + a] = x;
    }
  }

  // Applies again the split whose record begins at log[h] (undone by _undo); returns where
  // the next record begins.
  _redo(h) {
    const log = this.log, F = this.faces;
    const vs = log[h], vl = log[h + 4], vr = log[h + 5], m = log[h + 6];
    const vt = this.vertexCount;  // (its position was left in place by _undo)
    this._swapPosition(vs, h);
    this.vertexCount = vt + 1;
    for (let k = h + REC_HEAD; k < h + REC_HEAD + m; k++) {
      const c = log[k];
      F[c] = vt;
      this._unlink(c, vs);
      this._link(c, vt);
    }
    if (vl >= 0) this._addFace(vs, vt, vl);
    if (vr >= 0) this._addFace(vt, vs, vr);
    return h + REC_HEAD + m + 1;
  }

  /** Applies one vertex split (section 1); throws PmError (mesh unchanged) if it is invalid. */
  split(vs, vl, vr, sx, sy, sz, tx, ty, tz) {
    const n = this.vertexCount;
    if (vs >= n || (vl !== ABSENT && vl >= n) || (vr !== ABSENT && vr >= n)) {
      throw new PmError('split references a vertex that does not exist');
    }
    if (vl === ABSENT && vr === ABSENT) throw new PmError('split has no wing');
    if (vs === vl || vs === vr || (vl !== ABSENT && vl === vr)) throw new PmError('split repeats a vertex');
    const len = this.fan(vs);
    this.splitFan(vs, vl, vr, sx, sy, sz, tx, ty, tz, this.fanC, this.fanA, this.fanB, len, this.fanClosed);
  }

  /**
   * split() with the fan of vs already known (fan(vs) as it is now: its corners, a, b, length
   * and closedness), and vs, vl, vr already checked (existing, distinct, a wing present).
   */
  splitFan(vs, vl, vr, sx, sy, sz, tx, ty, tz, fanC, fanA, fanB, len, closed) {
    if (this.logAt !== this.logLen) throw new PmError('split applied to a coarsened mesh (goToLast() first)');
    for (let w = 0; w < 2; w++) {
      const x = w === 0 ? vl : vr;
      if (x === ABSENT) continue;
      let i = 0;
      while (i < len && fanA[i] !== x && fanB[i] !== x) i++;
      if (i === len) throw new PmError(`wing ${x} is not a neighbour of ${vs}`);
    }
    let first = -1, last = -1;
    if (vl !== ABSENT) for (let i = 0; i < len; i++) if (fanB[i] === vl) { first = i; break; }
    if (vr !== ABSENT) for (let i = 0; i < len; i++) if (fanA[i] === vr) { last = i; break; }
    if (closed && (first < 0 || last < 0)) {
      throw new PmError(`split of ${vs}: a wing or a run end is missing on a closed fan`);
    }
    let moved = 0, i0 = 0;
    if (first >= 0 || last >= 0) {
      i0 = first < 0 ? 0 : first;
      const j = last < 0 ? len - 1 : last;
      let i = i0;
      for (;;) {
        moved++;
        if ((vl !== ABSENT && fanA[i] === vl) || (vr !== ABSENT && fanB[i] === vr)) {
          throw new PmError(`split of ${vs} would move a face that stays with it`);
        }
        if (i === j) break;
        i = i + 1 === len ? 0 : i + 1;
      }
    }
    const n = this.vertexCount;
    const added = (vl !== ABSENT ? 1 : 0) + (vr !== ABSENT ? 1 : 0);
    if (n >= this.maxVertices) throw new PmError('split makes more vertices than HEAD full_vertices');
    if (this.faceCount + added > this.maxFaces) throw new PmError('split makes more faces than the splits can');
    const P = this.positions, F = this.faces;
    if (this.logging || this.history) {
      const need = this.logLen + REC_HEAD + moved + 1;
      if (this.log.length < need) this.log = grow(this.log, need);
      const log = this.log;
      let p = this.logLen;
      log[p++] = vs; log[p++] = P[3 * vs]; log[p++] = P[3 * vs + 1]; log[p++] = P[3 * vs + 2];
      log[p++] = vl === ABSENT ? -1 : vl;
      log[p++] = vr === ABSENT ? -1 : vr;
      log[p++] = moved;
      for (let k = 0, i = i0; k < moved; k++, i = i + 1 === len ? 0 : i + 1) log[p++] = fanC[i];
      log[p++] = moved;
      this.logLen = this.logAt = p;
    }
    const vt = n;
    P[3 * vs] = sx; P[3 * vs + 1] = sy; P[3 * vs + 2] = sz;
    P[3 * vt] = tx; P[3 * vt + 1] = ty; P[3 * vt + 2] = tz;
    this.vertexCount = n + 1;
    for (let k = 0, i = i0; k < moved; k++, i = i + 1 === len ? 0 : i + 1) {
      const c = fanC[i];
      F[c] = vt;
      this._unlink(c, vs);
      this._link(c, vt);
    }
    if (vl !== ABSENT) this._addFace(vs, vt, vl);
    if (vr !== ABSENT) this._addFace(vt, vs, vr);
  }

  _addFace(x, y, z) {
    const f = this.faceCount, F = this.faces;
    F[3 * f] = x; F[3 * f + 1] = y; F[3 * f + 2] = z;
    this.faceCount = f + 1;
    this._link(3 * f, x);
    this._link(3 * f + 1, y);
    this._link(3 * f + 2, z);
  }

  /** The checksum of 3.5 (CRC-32C of positions as i32 LE, then faces as u32 LE) of the mesh now. */
  checksum() {
    const pos = this.positions.subarray(0, 3 * this.vertexCount);
    const idx = this.faces.subarray(0, 3 * this.faceCount);
    if (LITTLE_ENDIAN) {
      const crc = crc32c(new Uint8Array(pos.buffer, pos.byteOffset, pos.byteLength));
      return crc32c(new Uint8Array(idx.buffer, idx.byteOffset, idx.byteLength), crc);
    }
    const le = (arr) => {
      const out = new Uint8Array(4 * arr.length);
      const dv = new DataView(out.buffer);
      for (let i = 0; i < arr.length; i++) dv.setUint32(4 * i, arr[i] >>> 0, true);
      return out;
    };
    return crc32c(le(idx), crc32c(le(pos)));
  }
}
