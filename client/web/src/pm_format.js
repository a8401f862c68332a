// The `.pm` container: CRC-32C, chunks, `HEAD` and `BASE` (proto/PROTOCOL.md 2, 3.1, 3.2).
//
// A port of scripts/pm_format.py (the Python reference decoder); the same checks and
// messages. The chunk splitter here is incremental (ChunkReader) so that a stream can be fed
// in slices of any size; the Draco base mesh is decoded with an initialized Draco decoder
// module (three.js's draco_wasm_wrapper.js / draco_decoder.wasm, or Google's draco3d).

export const SIGNATURE = Uint8Array.of(0x89, 0x50, 0x4d, 0x53, 0x0d, 0x0a, 0x1a, 0x0a);
export const ABSENT = 0xffffffff;
export const DECODER_VERSION = [1, 5];
export const DEFAULT_MAX_CHUNK_PAYLOAD = 64 * 1024 * 1024;

/** Every stream that breaks a rule of PROTOCOL.md; the message names what and where. */
export class PmError extends Error {
  constructor(message) {
    super(message);
    this.name = 'PmError';
  }
}

/** A PmError whose message already names the batch, split and record. */
export class LocatedError extends PmError {
  constructor(message) {
    super(message);
    this.name = 'PmError';
  }
}

// ---------------------------------------------------------------------------------------------
// CRC-32C (2.2): slicing-by-8 tables, reflected polynomial 0x82F63B78.

const CRC_TABLES = (() => {
  const t = new Int32Array(8 * 256);
  for (let n = 0; n < 256; n++) {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? (c >>> 1) ^ 0x82f63b78 : c >>> 1;
    t[n] = c;
  }
  for (let n = 0; n < 256; n++) {
    let c = t[n];
    for (let s = 1; s < 8; s++) {
      c = t[c & 0xff] ^ (c >>> 8);
      t[s * 256 + n] = c;
    }
  }
  return t;
})();

/** Continues a raw (pre- and post-inverted) CRC state over bytes[start, end). */
export function crc32cUpdate(state, bytes, start = 0, end = bytes.length) {
  const t = CRC_TABLES;
  let c = state | 0;
  let i = start;
  for (; i < end && (i & 3); i++) c = t[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  for (; i + 8 <= end; i += 8) {
    const lo = c ^ (bytes[i] | (bytes[i + 1] << 8) | (bytes[i + 2] << 16) | (bytes[i + 3] << 24));
    c = t[1792 + (lo & 0xff)] ^ t[1536 + ((lo >>> 8) & 0xff)] ^ t[1280 + ((lo >>> 16) & 0xff)] ^
        t[1024 + (lo >>> 24)] ^ t[768 + bytes[i + 4]] ^ t[512 + bytes[i + 5]] ^
        t[256 + bytes[i + 6]] ^ t[bytes[i + 7]];
  }
  for (; i < end; i++) c = t[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return c;
}

/** CRC-32C of bytes[start, end) (a u32 number); pass a previous result as `crc` to continue it. */
export function crc32c(bytes, crc = 0, start = 0, end = bytes.length) {
  return (crc32cUpdate(~crc, bytes, start, end) ^ -1) >>> 0;
}

// ---------------------------------------------------------------------------------------------
// Small helpers (exact integer arithmetic on doubles below 2^53)

const TWO32 = 4294967296;

/** The number of bits of x >= 0 (0 for 0); exact for x < 2^53. */
export function bitlen(x) {
  if (x < TWO32) return 32 - Math.clz32(x);
  return 32 + bitlen(Math.floor(x / TWO32));
}

/** floor(x / y) for integers with |x| < 2^53, y != 0 (Python's //). */
export function floorDiv(x, y) {
  let q = Math.floor(x / y);
  // Correct a quotient rounded across an integer (only possible near 2^53).
  const r = x - q * y;
  if (y > 0) {
    if (r < 0) q -= 1; else if (r >= y) q += 1;
  } else if (r > 0) q -= 1; else if (r <= y) q += 1;
  return q;
}

/** x / y truncated toward zero (3.6). */
export function divTrunc(x, y) {
  const q = floorDiv(Math.abs(x), Math.abs(y));
  return (x >= 0) === (y >= 0) ? q : -q;
}

/** x / y rounded, halves up (3.6.6); |2x + y| < 2^53. */
export function rnd(x, y) {
  if (y < 0) {
    x = -x;
    y = -y;
  }
  return floorDiv(2 * x + y, 2 * y);
}

const F32_BUF = new DataView(new ArrayBuffer(4));

export function f32FromBits(bits) {
  F32_BUF.setUint32(0, bits, true);
  return F32_BUF.getFloat32(0, true);
}

export function isFiniteF32Bits(bits) {
  return ((bits >>> 23) & 0xff) !== 0xff;
}

/** A list as Python's %r writes it: [1, 2, 3]. */
export function pyList(values) {
  return '[' + Array.from(values).join(', ') + ']';
}

export function hex8(x) {
  return (x >>> 0).toString(16).padStart(8, '0');
}

function ascii(bytes) {
  return String.fromCharCode(...bytes);
}

function isLetter(c) {
  return (c >= 65 && c <= 90) || (c >= 97 && c <= 122);
}

// ---------------------------------------------------------------------------------------------
// Chunks (2): an incremental splitter

/**
 * Splits a stream fed in slices into whole chunks (type, payload, offset), checking the
 * signature, the type letters, the length cap (as soon as a chunk's 8-byte prefix is there)
 * and every CRC. Partial chunks are buffered.
 */
export class ChunkReader {
  constructor(maxPayload = DEFAULT_MAX_CHUNK_PAYLOAD) {
    this.maxPayload = maxPayload;
    this.buf = new Uint8Array(0); // unread bytes, starting at stream offset this.base
    this.base = 0;
    this.start = 0; // read position in buf
    this.end = 0; // bytes held in buf
    this.signatureDone = false;
  }

  /** Stream offset of the first byte not yet consumed as a whole chunk. */
  get offset() {
    return this.base + this.start;
  }

  /** Bytes buffered that do not yet form a whole chunk. */
  get pending() {
    return this.end - this.start;
  }

  /** Appends bytes (they are copied only if a chunk stays incomplete). */
  append(bytes) {
    if (bytes.length === 0) return;
    const held = this.end - this.start;
    if (held === 0) {
      // Nothing pending: read straight from the caller's bytes (copied if they stay pending).
      this.base += this.end;
      this.buf = bytes;
      this.start = 0;
      this.end = bytes.length;
      this.borrowed = true;
      return;
    }
    if (this.borrowed || this.end + bytes.length > this.buf.length) {
      const size = Math.max(held + bytes.length, 2 * held, this.borrowed ? 0 : 2 * this.buf.length);
      const nb = new Uint8Array(size);
      nb.set(this.buf.subarray(this.start, this.end));
      this.base += this.start;
      this.buf = nb;
      this.start = 0;
      this.end = held;
      this.borrowed = false;
    }
    this.buf.set(bytes, this.end);
    this.end += bytes.length;
  }

  /** Call before returning to the caller: keeps pending bytes that borrow the caller's array. */
  detach() {
    if (this.borrowed) {
      const held = this.buf.slice(this.start, this.end);
      this.base += this.start;
      this.buf = held;
      this.start = 0;
      this.end = held.length;
      this.borrowed = false;
    }
  }

  /**
   * The next whole chunk as {type, payload, offset, bytes} (payload a view, valid until the
   * next append), or null if more bytes are needed. Throws PmError on a bad signature, type,
   * length or CRC.
   */
  next() {
    const b = this.buf;
    if (!this.signatureDone) {
      const n = Math.min(8, this.end - this.start);
      for (let i = 0; i < n; i++) {
        if (b[this.start + i] !== SIGNATURE[i]) throw new PmError('bad signature');
      }
      if (n < 8) return null;
      this.start += 8;
      this.signatureDone = true;
    }
    const avail = this.end - this.start;
    if (avail < 8) return null;
    const s = this.start;
    const pos = this.base + s;
    for (let i = 0; i < 4; i++) {
      if (!isLetter(b[s + i])) {
        throw new PmError(`chunk type at byte ${pos} is not four ASCII letters`);
      }
    }
    const length = (b[s + 4] | (b[s + 5] << 8) | (b[s + 6] << 16) | (b[s + 7] << 24)) >>> 0;
    if (length > this.maxPayload) {
      throw new PmError(`chunk at byte ${pos}: length ${length} over the cap`);
    }
    if (avail < 12 + length) return null;
    const e = s + 8 + length;
    const crc = (b[e] | (b[e + 1] << 8) | (b[e + 2] << 16) | (b[e + 3] << 24)) >>> 0;
    const type = ascii(b.subarray(s, s + 4));
    if (crc32c(b, 0, s, e) !== crc) {
      throw new PmError(`CRC mismatch in ${type} chunk at byte ${pos}`);
    }
    this.start = e + 4;
    return { type, payload: b.subarray(s + 8, e), offset: pos, bytes: 12 + length };
  }

  /** The error for a stream that ends here (truncation), or null on a chunk boundary. */
  endError() {
    if (!this.signatureDone) {
      return new PmError(`truncated signature (${this.end - this.start} bytes)`);
    }
    if (this.end > this.start) return new PmError(`truncated chunk at byte ${this.offset}`);
    return null;
  }
}

/** A DataView over a Uint8Array view. */
export function viewOf(bytes) {
  return new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
}

// ---------------------------------------------------------------------------------------------
// HEAD (3.1)

export function parseHead(payload) {
  if (payload.length < 4) throw new PmError('HEAD payload too short for the version');
  const dv = viewOf(payload);
  const major = dv.getUint16(0, true);
  const minor = dv.getUint16(2, true);
  const [dmaj, dmin] = DECODER_VERSION;
  if (major !== dmaj) {
    const word = major > dmaj ? 'newer' : 'older';
    throw new PmError(`format version ${major}.${minor} is ${word} than this decoder (${dmaj}.${dmin})`);
  }
  if (minor <= dmin && payload.length !== 80) {
    throw new PmError(`HEAD payload is ${payload.length} bytes, not 80`);
  }
  if (payload.length < 80) throw new PmError(`HEAD payload is ${payload.length} bytes, under 80`);
  const h = {
    versionMajor: major,
    versionMinor: minor,
    flags: dv.getUint32(4, true),
    bits: payload[8],
    origin: [dv.getFloat64(12, true), dv.getFloat64(20, true), dv.getFloat64(28, true)],
    step: dv.getFloat64(36, true),
    baseVertices: dv.getUint32(44, true),
    baseFaces: dv.getUint32(48, true),
    vsplitCount: dv.getUint32(52, true),
    fullVertices: dv.getUint32(56, true),
    fullFaces: dv.getUint32(60, true),
    batchCount: dv.getUint32(64, true),
    finestChecksum: dv.getUint32(68, true),
    baseErrorBits: dv.getUint32(72, true),
    baseErrorModelBits: dv.getUint32(76, true),
  };
  checkHead(h);
  h.baseError = f32FromBits(h.baseErrorBits);
  h.baseErrorModel = f32FromBits(h.baseErrorModelBits);
  h.version = `${major}.${minor}`;
  h.gridMax = (1 << h.bits) - 1;
  // The grid's extent in model units (the bounding box is inside it, starting at origin).
  h.bbox = {
    min: h.origin.slice(),
    max: h.origin.map((o) => o + h.gridMax * h.step),
  };
  return h;
}

export function checkHead(h) {
  if (h.flags & 0xffff) {
    throw new PmError(`HEAD has unknown critical flags 0x${(h.flags & 0xffff).toString(16).padStart(4, '0')}`);
  }
  if (!(h.bits >= 8 && h.bits <= 24)) throw new PmError(`HEAD bits ${h.bits} not in [8, 24]`);
  const finite = [...h.origin, h.step].every((v) => Number.isFinite(v));
  if (!finite || !(h.step > 0)) throw new PmError('HEAD origin or step not finite, or step <= 0');
  if (h.baseVertices < 1) throw new PmError('HEAD base_vertices is 0');
  const n = h.vsplitCount;
  if (h.fullVertices !== h.baseVertices + n) {
    throw new PmError('HEAD full_vertices != base_vertices + vsplit_count');
  }
  if (!(h.baseFaces + n <= h.fullFaces && h.fullFaces <= h.baseFaces + 2 * n)) {
    throw new PmError('HEAD full_faces out of range');
  }
  if ((n === 0 && h.batchCount !== 0) || (n > 0 && !(h.batchCount >= 1 && h.batchCount <= n))) {
    throw new PmError('HEAD batch_count out of range');
  }
  if (!isFiniteF32Bits(h.baseErrorBits)) throw new PmError('HEAD base_error is not finite');
  if (!isFiniteF32Bits(h.baseErrorModelBits)) throw new PmError('HEAD base_error_model is not finite');
}

// ---------------------------------------------------------------------------------------------
// BASE (3.2)

/**
 * Decodes a BASE payload into positions (Int32Array, 3 per vertex) and faces (Uint32Array,
 * 3 per face), checked against HEAD and the grid. The mesh's manifoldness is checked by
 * Mesh.setBase (pm_mesh.js), as the Python's check_manifold.
 */
export function parseBase(payload, head, draco, maxPayload = DEFAULT_MAX_CHUNK_PAYLOAD) {
  if (payload.length < 12) throw new PmError('BASE payload too short');
  const dv = viewOf(payload);
  const encoding = payload[0];
  const nv = dv.getUint32(4, true);
  const nf = dv.getUint32(8, true);
  if (nv !== head.baseVertices || nf !== head.baseFaces) {
    throw new PmError(`BASE counts ${nv}/${nf} differ from HEAD`);
  }
  let positions, faces;
  if (encoding === 0) {
    ({ positions, faces } = parseRawBase(payload.subarray(12), nv, nf));
  } else if (encoding === 1) {
    ({ positions, faces } = decodeDracoBase(payload.subarray(12), nv, nf, draco, maxPayload));
  } else {
    throw new PmError(`base mesh encoding ${encoding} is not supported`);
  }
  const limit = (1 << head.bits) - 1;
  for (let i = 0; i < 3 * nv; i += 3) {
    const x = positions[i], y = positions[i + 1], z = positions[i + 2];
    if (!(x >= 0 && x <= limit && y >= 0 && y <= limit && z >= 0 && z <= limit)) {
      throw new PmError(`BASE position ${pyList([x, y, z])} off the ${head.bits}-bit grid`);
    }
  }
  for (let i = 0; i < 3 * nf; i += 3) {
    if (!(faces[i] < nv && faces[i + 1] < nv && faces[i + 2] < nv)) {
      throw new PmError(`BASE face ${pyList(faces.subarray(i, i + 3))} has an index >= ${nv}`);
    }
  }
  return { encoding, positions, faces };
}

export function parseRawBase(data, nv, nf) {
  if (data.length !== 12 * nv + 12 * nf) {
    throw new PmError(`raw BASE is ${data.length} bytes, expected ${12 * (nv + nf)}`);
  }
  const dv = viewOf(data);
  const positions = new Int32Array(3 * nv);
  for (let i = 0; i < 3 * nv; i++) positions[i] = dv.getInt32(4 * i, true);
  const faces = new Uint32Array(3 * nf);
  const off = 12 * nv;
  for (let i = 0; i < 3 * nf; i++) faces[i] = dv.getUint32(off + 4 * i, true);
  return { positions, faces };
}

/** A Draco varint (LEB128) as a BigInt; returns [value, next position]. */
function readVarint(data, pos) {
  let value = 0n;
  let shift = 0n;
  for (;;) {
    if (pos >= data.length || shift > 63n) throw new PmError('BASE Draco header truncated');
    const b = data[pos];
    value |= BigInt(b & 0x7f) << shift;
    pos += 1;
    shift += 7n;
    if (!(b & 0x80)) return [value, pos];
  }
}

/**
 * What PROTOCOL.md 3.2 has a decoder check before Draco runs (Draco spec: DracoHeader, then
 * the edgebreaker connectivity header).
 */
export function checkDracoHeader(data, nv, nf) {
  const magic = [0x44, 0x52, 0x41, 0x43, 0x4f]; // DRACO
  if (data.length < 12 || magic.some((c, i) => data[i] !== c)) {
    throw new PmError('BASE Draco bitstream has no DRACO header');
  }
  const major = data[5], minor = data[6], geometry = data[7], method = data[8];
  const flags = data[9] | (data[10] << 8);
  if (major !== 2 || minor !== 2 || geometry !== 1 || method !== 1 || flags !== 0) {
    throw new PmError(`BASE Draco header ${major}.${minor} type ${geometry} method ${method} flags ${flags} not allowed`);
  }
  const traversal = data[11];
  let vertices, faces, symbols, splitSymbols, pos;
  [vertices, pos] = readVarint(data, 12);
  [faces, pos] = readVarint(data, pos);
  if (pos + 1 > data.length) throw new PmError('BASE Draco header truncated');
  const attributeData = data[pos];
  [symbols, pos] = readVarint(data, pos + 1);
  [splitSymbols, pos] = readVarint(data, pos);
  if ((traversal !== 0 && traversal !== 2) || attributeData !== 0) {
    throw new PmError(`BASE Draco edgebreaker traversal ${traversal} / attribute data ${attributeData} not allowed`);
  }
  if (vertices !== BigInt(nv) || faces !== BigInt(nf) || symbols > BigInt(nf) || splitSymbols > symbols) {
    throw new PmError(`BASE Draco header announces ${vertices} vertices, ${faces} faces, ${symbols} symbols, ` +
                      `${splitSymbols} split symbols for ${nv} vertices and ${nf} faces`);
  }
}

/**
 * Runs Draco on the bitstream; returns {positions, faces} or throws PmError. Every Draco object
 * and every malloc'd block is freed. `whole` is false if the mesh decodes the same without the
 * last byte (Draco did not read the whole payload: trailing bytes).
 */
function runDraco(draco, data) {
  const buffer = new draco.DecoderBuffer();
  const decoder = new draco.Decoder();
  const mesh = new draco.Mesh();
  let ptr = 0;
  try {
    buffer.Init(new Int8Array(data.buffer, data.byteOffset, data.byteLength), data.byteLength);
    const status = decoder.DecodeBufferToMesh(buffer, mesh); // owned by the decoder
    if (!status.ok() || mesh.ptr === 0) return { error: status.error_msg() || 'decoding failed' };
    const nv = mesh.num_points();
    const nf = mesh.num_faces();
    const nAttr = mesh.num_attributes();
    if (nAttr !== 1) return { nv, nf, nAttr };
    const att = decoder.GetAttribute(mesh, 0); // owned by the mesh: not destroyed here
    if (att.attribute_type() !== draco.POSITION || att.num_components() !== 3 ||
        att.data_type() !== draco.DT_INT32) {
      return { nv, nf, nAttr, badAttribute: true };
    }
    const bytes = Math.max(12 * nv, 12 * nf, 4);
    ptr = draco._malloc(bytes);
    let positions = null;
    if (nv > 0) {
      if (!decoder.GetAttributeDataArrayForAllPoints(mesh, att, draco.DT_INT32, 12 * nv, ptr)) {
        return { error: 'cannot read the positions' };
      }
      positions = new Int32Array(draco.HEAP32.buffer, ptr, 3 * nv).slice();
    } else positions = new Int32Array(0);
    let faces = new Uint32Array(0);
    if (nf > 0) {
      if (!decoder.GetTrianglesUInt32Array(mesh, 12 * nf, ptr)) {
        return { error: 'cannot read the faces' };
      }
      faces = new Uint32Array(draco.HEAPU32.buffer, ptr, 3 * nf).slice();
    }
    return { nv, nf, nAttr, positions, faces };
  } catch (e) {
    return { error: `decoder threw: ${e && e.message ? e.message : e}` };
  } finally {
    if (ptr) draco._free(ptr);
    draco.destroy(mesh);
    draco.destroy(decoder);
    draco.destroy(buffer);
  }
}

function sameArray(a, b) {
  if (a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}

export function decodeDracoBase(data, nv, nf, draco, maxPayload = DEFAULT_MAX_CHUNK_PAYLOAD) {
  checkDracoHeader(data, nv, nf);
  if (12 * nv + 12 * nf > maxPayload) {
    throw new PmError(`BASE mesh of ${nv} vertices and ${nf} faces over the payload cap`);
  }
  if (!draco || typeof draco.Decoder !== 'function') {
    throw new PmError('BASE is Draco-encoded but no Draco decoder module was given');
  }
  const r = runDraco(draco, data);
  if (r.error) throw new PmError(`Draco base mesh: decoder failed: ${r.error}`);
  if (r.nv !== nv || r.nf !== nf) {
    throw new PmError(`Draco base has ${r.nv} vertices and ${r.nf} faces, BASE says ${nv} and ${nf}`);
  }
  if (r.nAttr !== 1) {
    throw new PmError(`Draco base mesh has ${r.nAttr} attributes, expected positions only`);
  }
  if (r.badAttribute) throw new PmError('Draco base mesh: the attribute is not 3 x int32 positions');
  // Draco must have read the whole payload (3.2). Its JS API does not say how many bytes it
  // read, so the bitstream is decoded once more without its last byte: if that still gives
  // the same mesh, the last byte was not part of the bitstream.
  if (data.length > 12) {
    const cut = runDraco(draco, data.subarray(0, data.length - 1));
    if (!cut.error && cut.nv === nv && cut.nf === nf && cut.positions &&
        sameArray(cut.positions, r.positions) && sameArray(cut.faces, r.faces)) {
      throw new PmError('Draco base mesh: bytes after the end of the bitstream');
    }
  }
  return { positions: r.positions, faces: r.faces };
}
