// Decoding a whole or partial stream: the `VSPL` batches applied (PROTOCOL.md 2.3, 2.4, 3.3).
//
// A port of scripts/pm_decode.py as an incremental decoder: push() takes any slice of the
// stream and returns the events of the chunks it completed. The mesh (pm_mesh.js) is
// allocated once, from HEAD, for the finest mesh, and after every event it is a valid mesh:
// LOD n is a prefix of its vertex and face arrays. A batch that fails is undone, so after an
// error the mesh is the last batch boundary (a valid partial stream); the decoder then
// refuses further input with the same PmError.

import {
  ABSENT, ChunkReader, DEFAULT_MAX_CHUNK_PAYLOAD, LocatedError, PmError, f32FromBits, hex8,
  isFiniteF32Bits, parseBase, parseHead, viewOf,
} from './pm_format.js';
import { Mesh } from './pm_mesh.js';
import { Models, decodeCodedBatch } from './pm_coder.js';
import { DEFAULT_SLICE_MS, SliceFeeder } from './page_slices.js';

/** Default cap on HEAD's finest mesh (vertices and faces each): the arrays are allocated from it. */
export const DEFAULT_MAX_MESH_ELEMENTS = 1 << 24;

function checkRecord(vs, vl, vr, vsPos, vtPos, eBits, mBits, n, limit) {
  if (vs >= n || (vl !== ABSENT && vl >= n) || (vr !== ABSENT && vr >= n)) {
    throw new PmError(`record references vertex >= ${n}`);
  }
  if (vl === ABSENT && vr === ABSENT) throw new PmError('record has no wing');
  if (vs === vl || vs === vr || (vl !== ABSENT && vl === vr)) throw new PmError('record repeats a vertex');
  for (let a = 0; a < 3; a++) {
    if (!(vsPos[a] >= 0 && vsPos[a] <= limit && vtPos[a] >= 0 && vtPos[a] <= limit)) {
      throw new PmError('record position off the grid');
    }
  }
  if (!isFiniteF32Bits(eBits) || !isFiniteF32Bits(mBits)) throw new PmError('record error is not finite');
}

export class PmDecoder {
  /**
   * @param draco an initialized Draco decoder module (needed only for a Draco BASE; may be null)
   * @param options.maxFaces stop (event 'stopped', the rest ignored) before the first VSPL whose
   *   faces_after exceeds it, as if the stream had been cut there (a partial stream, 2.4)
   * @param options.maxChunkPayload the chunk length cap (default 64 MiB, 2.2)
   * @param options.maxMeshVertices, options.maxMeshFaces caps on HEAD's finest mesh (default 2^24)
   * @param options.history keep every split applied (about 46 bytes each), so that goToLod()
   *   can move the mesh back to any batch boundary received, and forward again, at once
   */
  constructor(draco, options = {}) {
    this.draco = draco || null;
    this.maxFaces = options.maxFaces ?? null;
    this.maxChunkPayload = options.maxChunkPayload ?? DEFAULT_MAX_CHUNK_PAYLOAD;
    this.maxMeshVertices = options.maxMeshVertices ?? DEFAULT_MAX_MESH_ELEMENTS;
    this.maxMeshFaces = options.maxMeshFaces ?? DEFAULT_MAX_MESH_ELEMENTS;
    this.history = options.history ?? false;
    this.reader = new ChunkReader(this.maxChunkPayload);
    this._head = null;
    this._mesh = null; // pm_mesh.Mesh
    this.mesh = null; // the public view: {positions, faces, vertexCount, faceCount}
    this.models = null;
    this.stage = 'head'; // head, base, batches, done, stopped, ended
    this.error = null;
    this.splitsReceived = 0;
    this.prevBits = null;
    this.batches = []; // per batch: index, first, count, vertices, faces, error, errorQuadric, encoding
    this.unknownOptional = 0;
    this.checksumOk = null; // set by DONE
    this._complete = false;
  }

  /** The parsed HEAD fields (pm_format.parseHead), or null before HEAD. */
  get head() {
    return this._head;
  }

  /** True after DONE with the finest checksum verified. */
  get complete() {
    return this._complete;
  }

  /** Stream bytes consumed as whole chunks so far (the signature included). */
  get bytesDecoded() {
    return this.reader.offset;
  }

  /**
   * Feeds a slice of the stream (a Uint8Array; it is not kept unless a chunk stays incomplete,
   * then the incomplete part is copied). Returns the events of the chunks it completed, in
   * order. Throws PmError on a broken rule (with .events: the events before the error in this
   * call); after that every call throws the same error.
   */
  push(bytes) {
    if (this.error) throw this.error;
    const events = [];
    if (!(bytes instanceof Uint8Array)) {
      if (bytes instanceof ArrayBuffer) bytes = new Uint8Array(bytes);
      else if (ArrayBuffer.isView(bytes)) bytes = new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
      else throw new TypeError('PmDecoder.push takes a Uint8Array');
    }
    if (this.stage === 'stopped') return events;
    try {
      if (this.stage === 'done' || this.stage === 'ended') {
        if (bytes.length) {
          throw new PmError(this.stage === 'done' ? `bytes after DONE at byte ${this.reader.offset}`
                                                  : 'bytes after the end of the stream');
        }
        return events;
      }
      this.reader.append(bytes);
      for (;;) {
        const chunk = this.reader.next();
        if (chunk === null) break;
        this._chunk(chunk, events);
        if (this.stage === 'done') {
          if (this.reader.pending) throw new PmError(`bytes after DONE at byte ${this.reader.offset}`);
          break;
        }
        if (this.stage === 'stopped') break;
      }
      this.reader.detach();
    } catch (e) {
      this._fail(e, events);
    }
    return events;
  }

  /**
   * Declares the end of the stream. A stream that ends on a chunk boundary after BASE is a valid
   * partial stream (2.4): returns [] (or [{type:'partial', ...}] when DONE is missing). Any other
   * ending throws PmError ("truncated chunk at byte N", "stream ends before BASE", ...).
   */
  end() {
    if (this.error) throw this.error;
    const events = [];
    if (this.stage === 'done' || this.stage === 'stopped' || this.stage === 'ended') return events;
    try {
      const err = this.reader.endError();
      if (err) throw err;
      if (!this._mesh || this.stage === 'base' || this.stage === 'head') {
        throw new PmError('stream ends before BASE');
      }
      this.stage = 'ended';
      events.push({ type: 'partial', batches: this.batches.length, splits: this.splitsReceived });
    } catch (e) {
      this._fail(e, events);
    }
    return events;
  }

  _fail(e, events) {
    if (this._mesh && this._mesh.logging) this._mesh.rollback();
    this._syncMesh();
    if (e instanceof PmError) e.events = events;
    this.error = e;
    throw e;
  }

  _syncMesh() {
    if (this._mesh) {
      this.mesh.vertexCount = this._mesh.vertexCount;
      this.mesh.faceCount = this._mesh.faceCount;
    }
  }

  _chunk(chunk, events) {
    const { type, payload, offset } = chunk;
    if (this.stage === 'head') {
      if (type !== 'HEAD') throw new PmError(`first chunk is ${type}, not HEAD`);
      const head = parseHead(payload);
      if (head.fullVertices > this.maxMeshVertices || head.fullFaces > this.maxMeshFaces) {
        throw new PmError(`HEAD: a finest mesh of ${head.fullVertices} vertices and ${head.fullFaces} ` +
                          `faces is over this decoder's limit (${this.maxMeshVertices} vertices, ` +
                          `${this.maxMeshFaces} faces)`);
      }
      try {
        this._mesh = new Mesh(head.fullVertices, head.baseFaces + 2 * head.vsplitCount);
        if (this.history) this._mesh.keepHistory();
        this.models = new Models(head.fullVertices);
      } catch (e) {
        if (e instanceof RangeError) {
          throw new PmError(`HEAD: cannot allocate a mesh of ${head.fullVertices} vertices and ${head.fullFaces} faces`);
        }
        throw e;
      }
      this._head = head;
      this.mesh = {
        positions: this._mesh.positions,
        faces: this._mesh.faces.subarray(0, 3 * head.fullFaces), // the finest mesh's faces
        vertexCount: 0,
        faceCount: 0,
      };
      this.prevBits = [head.baseErrorBits, head.baseErrorModelBits];
      this.stage = 'base';
      events.push({ type: 'head', head, offset, end: offset + chunk.bytes });
      return;
    }
    const c0 = type.charCodeAt(0);
    if (c0 >= 97) { // an optional chunk: skipped (its CRC was checked)
      this.unknownOptional += 1;
      events.push({ type: 'skipped', chunk: type, offset, length: payload.length });
      return;
    }
    if (type === 'BASE' && this.stage === 'base') {
      const base = parseBase(payload, this._head, this.draco, this.maxChunkPayload);
      this._mesh.setBase(base.positions, base.faces);
      this.stage = 'batches';
      this._syncMesh();
      events.push({
        type: 'base', vertices: this._mesh.vertexCount, faces: this._mesh.faceCount,
        encoding: base.encoding, error: this._head.baseErrorModel, offset, end: offset + chunk.bytes,
      });
      return;
    }
    if (type === 'VSPL' && this.stage === 'batches') {
      if (this.maxFaces !== null && payload.length >= 16 &&
          viewOf(payload).getUint32(12, true) > this.maxFaces) {
        this.stage = 'stopped';
        events.push({ type: 'stopped', reason: 'maxFaces', offset, batches: this.batches.length });
        return;
      }
      events.push(this._applyVspl(payload, offset, offset + chunk.bytes));
      return;
    }
    if (type === 'DONE' && this.stage === 'batches') {
      const head = this._head;
      if (this.batches.length !== head.batchCount) {
        throw new PmError(`DONE after ${this.batches.length} of ${head.batchCount} batches`);
      }
      this.stage = 'done';
      const got = this._mesh.checksum();
      this.checksumOk = got === head.finestChecksum;
      this._complete = this.checksumOk;
      const ev = { type: 'done', checksumOk: this.checksumOk, checksum: got, offset, end: offset + chunk.bytes };
      if (!this.checksumOk) {
        ev.message = `finest checksum ${hex8(got)}, HEAD says ${hex8(head.finestChecksum)}`;
      }
      events.push(ev);
      return;
    }
    throw new PmError(`unexpected ${type} chunk at byte ${offset}`);
  }

  /** Checks, decodes and applies one VSPL chunk; returns its 'batch' event. */
  _applyVspl(payload, offset, end) {
    const head = this._head, mesh = this._mesh;
    if (payload.length < 28) throw new PmError('VSPL payload too short');
    const dv = viewOf(payload);
    const first = dv.getUint32(0, true), count = dv.getUint32(4, true);
    const vAfter = dv.getUint32(8, true), fAfter = dv.getUint32(12, true);
    const eaBits = dv.getUint32(16, true), maBits = dv.getUint32(20, true);
    const encoding = payload[24];
    const batchNo = this.batches.length + 1;
    const where = `batch ${batchNo}`;
    if (first !== this.splitsReceived) {
      throw new PmError(`${where}: first_index ${first}, expected ${this.splitsReceived}`);
    }
    if (!(count >= 1 && count <= head.vsplitCount - first)) throw new PmError(`${where}: count ${count} out of range`);
    if (vAfter !== head.baseVertices + first + count) throw new PmError(`${where}: vertices_after ${vAfter} wrong`);
    if (fAfter > head.fullFaces) throw new PmError(`${where}: faces_after over full_faces`);
    if (first + count === head.vsplitCount) {
      if (batchNo !== head.batchCount || fAfter !== head.fullFaces) {
        throw new PmError(`${where} holds the last split but is not the last batch`);
      }
    } else if (batchNo >= head.batchCount) {
      throw new PmError(`${where}: more batches than batch_count`);
    }
    const limit = (1 << head.bits) - 1;
    const data = payload.subarray(28);
    if (encoding === 0) {
      if (data.length !== 44 * count) {
        throw new PmError(`raw VSPL records are ${data.length} bytes, expected ${44 * count}`);
      }
    } else if (encoding >= 1 && encoding <= 6) {
      if (count > 8 * data.length) throw new PmError(`${where}: count ${count} over 8 times the coded bytes`);
    } else {
      throw new PmError(`vsplit encoding ${encoding} is not supported`);
    }
    // count is now backed by the payload's bytes.
    const splits = new Uint32Array(2 * count);
    let applied = 0, lastE = 0, lastM = 0;
    const onRecord = (vs, vl, vr, vsPos, vtPos, eBits, mBits, lane) => {
      const k = applied;
      try {
        checkRecord(vs, vl, vr, vsPos, vtPos, eBits, mBits, mesh.vertexCount, limit);
        splits[2 * k] = vs;
        splits[2 * k + 1] = mesh.vertexCount;
        if (lane) { // a coded record: the fan of vs is the one it was decoded with
          mesh.splitFan(vs, vl, vr, vsPos[0], vsPos[1], vsPos[2], vtPos[0], vtPos[1], vtPos[2],
                        lane.fanC, lane.fanA, lane.fanB, lane.fanN, lane.closed);
        } else {
          mesh.split(vs, vl, vr, vsPos[0], vsPos[1], vsPos[2], vtPos[0], vtPos[1], vtPos[2]);
        }
      } catch (e) {
        if (e instanceof PmError) throw new LocatedError(`${where}, split ${first + k} (record ${k}): ${e.message}`);
        throw e;
      }
      lastE = eBits;
      lastM = mBits;
      applied += 1;
    };
    mesh.goToLast(); // (after goToLod: the splits apply to the finest mesh received)
    mesh.beginBatch(); // undone by _fail if the batch fails
    if (encoding === 0) {
      const rv = viewOf(data);
      const vsPos = new Int32Array(3), vtPos = new Int32Array(3);
      for (let k = 0; k < count; k++) {
        const o = 44 * k;
        for (let a = 0; a < 3; a++) {
          vsPos[a] = rv.getInt32(o + 12 + 4 * a, true);
          vtPos[a] = rv.getInt32(o + 24 + 4 * a, true);
        }
        onRecord(rv.getUint32(o, true), rv.getUint32(o + 4, true), rv.getUint32(o + 8, true),
                 vsPos, vtPos, rv.getUint32(o + 36, true), rv.getUint32(o + 40, true));
      }
    } else {
      try {
        decodeCodedBatch(data, encoding, count, mesh, this.models, this.prevBits, head,
                         (l) => onRecord(l.vs, l.vl, l.vr, l.vsPos, l.vtPos, l.eBits, l.mBits, l));
      } catch (e) {
        if (e instanceof LocatedError || !(e instanceof PmError)) throw e;
        throw new LocatedError(`${where}, split ${first + applied}: ${e.message}`);
      }
    }
    if (mesh.faceCount !== fAfter) {
      throw new PmError(`${where}: faces_after ${fAfter}, records give ${mesh.faceCount}`);
    }
    if (lastE !== eaBits || lastM !== maBits) {
      throw new PmError(`${where}: error_after differs from the last record's error`);
    }
    mesh.commit();
    this.splitsReceived += count;
    this.prevBits = [eaBits, maBits];
    const info = {
      index: batchNo - 1,
      first,
      count,
      vertices: vAfter,
      faces: fAfter,
      error: f32FromBits(maBits),
      errorQuadric: f32FromBits(eaBits),
      encoding,
      offset,
      end,
    };
    this.batches.push(info);
    this._syncMesh();
    return { type: 'batch', ...info, splits };
  }

  /**
   * Model-unit coordinates (origin + g * step, rounded to float32 as the C++ client writes them)
   * of vertices [fromVertex, toVertex) into out (a Float32Array), vertex i at out[3 * (i -
   * fromVertex + outVertex)]; outVertex defaults to fromVertex (out indexed like the mesh).
   */
  gridToModel(out, fromVertex = 0, toVertex = this.mesh ? this.mesh.vertexCount : 0, outVertex = fromVertex) {
    const head = this._head;
    if (!head) throw new PmError('gridToModel before HEAD');
    const pos = this._mesh.positions;
    const o0 = head.origin[0], o1 = head.origin[1], o2 = head.origin[2], step = head.step;
    let j = 3 * outVertex;
    for (let i = 3 * fromVertex; i < 3 * toVertex; i += 3, j += 3) {
      out[j] = o0 + pos[i] * step;
      out[j + 1] = o1 + pos[i + 1] * step;
      out[j + 2] = o2 + pos[i + 2] * step;
    }
    return out;
  }

  /**
   * Moves the mesh to the LOD after `batches` of the batches received (0: the base mesh), by
   * undoing or redoing splits (options.history). Later batches still apply: they first bring
   * the mesh back to the finest LOD received. Returns {batches, vertices, faces, splits}:
   * splits holds the (vs, vt) pairs undone or redone, in the order they were first applied.
   */
  goToLod(batches) {
    if (!this.history) throw new PmError('goToLod needs the history option');
    if (!this._head || this.stage === 'head' || this.stage === 'base') throw new PmError('goToLod before BASE');
    if (!Number.isInteger(batches) || batches < 0 || batches > this.batches.length) {
      throw new PmError(`goToLod(${batches}): ${this.batches.length} batches received`);
    }
    const vertices = batches === 0 ? this._head.baseVertices : this.batches[batches - 1].vertices;
    const splits = this._mesh.goToVertices(vertices);
    this._syncMesh();
    return { batches, vertices: this.mesh.vertexCount, faces: this.mesh.faceCount, splits };
  }

  /** The checksum of section 3.5 (CRC-32C, a u32 number) of the current mesh, or null before BASE. */
  checksum() {
    if (!this._mesh || this.stage === 'head' || this.stage === 'base') return null;
    return this._mesh.checksum();
  }
}

/**
 * Decodes a whole file or a valid partial stream (Uint8Array). With maxFaces, keeps the
 * batches up to the finest batch boundary with at most maxFaces faces (as `pm_reference.py
 * decode --faces N`). Verifies the finest checksum when every split is applied (throws
 * PmError if it differs). Returns {decoder, head, mesh, events, batches, complete,
 * checksumOk, stopped}. It gives the page a turn every sliceMs of decoding (default 8; 0:
 * decodes in one go, as decodePmSync).
 */
export async function decodePm(bytes, draco, { maxFaces, sliceMs = DEFAULT_SLICE_MS, ...options } = {}) {
  if (!(sliceMs > 0)) return decodePmSync(bytes, draco, { maxFaces, ...options });
  // In slices (page_slices.js): a page that decodes a large stream stays responsive.
  const decoder = new PmDecoder(draco, { maxFaces, ...options });
  const events = [];
  const feeder = new SliceFeeder(sliceMs);
  await feeder.feed(decoder, bytes, (event) => events.push(event));
  events.push(...decoder.end());
  return finishDecode(decoder, events);
}

/** decodePm without the promise and in one go (Draco must already be initialized). */
export function decodePmSync(bytes, draco, { maxFaces, ...options } = {}) {
  const decoder = new PmDecoder(draco, { maxFaces, ...options });
  const events = decoder.push(bytes);
  events.push(...decoder.end());
  return finishDecode(decoder, events);
}

// The result of a whole decode: checks the finest mesh's checksum when all splits came.
function finishDecode(decoder, events) {
  const head = decoder.head;
  let checksumOk = false;
  if (decoder.stage === 'done') {
    if (!decoder.checksumOk) {
      const err = new PmError(events[events.length - 1].message);
      err.events = events;
      throw err;
    }
    checksumOk = true;
  } else {
    const b = decoder.batches;
    const allSplits = b.length ? b[b.length - 1].vertices === head.fullVertices : head.vsplitCount === 0;
    if (allSplits) {
      const got = decoder.checksum();
      if (got !== head.finestChecksum) {
        throw new PmError(`finest checksum ${hex8(got)}, HEAD says ${hex8(head.finestChecksum)}`);
      }
      checksumOk = true;
    }
  }
  return {
    decoder,
    head,
    mesh: decoder.mesh,
    events,
    batches: decoder.batches,
    complete: decoder.complete,
    checksumOk,
    stopped: decoder.stage === 'stopped',
  };
}
