// pmstream's `.pm` decoder for JavaScript (ES module): the public API.
//
// A port of the Python reference decoder (scripts/pm_reference.py and its modules), with its
// checks and messages, one module per job: pm_format.js (CRC-32C, chunks, HEAD, BASE),
// pm_mesh.js (the mesh, vertex splits, checksum), pm_coder.js (range decoder, models, coded
// records), pm_decode.js (the stream). draco_node.js loads three.js's Draco build in node.
//
//   const dec = new PmDecoder(draco, options);   // an initialized Draco decoder module
//   for (const ev of dec.push(bytes)) ...         // any slice of the stream, in order
//   dec.end();                                    // optional: the stream ended here
//
// Events (in stream order; push returns those of the chunks it completed):
//   {type:'head', head, offset, end}              HEAD parsed; dec.mesh allocated
//   {type:'base', vertices, faces, encoding, error, offset, end}
//   {type:'batch', index, first, count, vertices, faces, error, errorQuadric, encoding,
//    offset, end, splits}                         error: error_model_after (model units);
//                                                 splits: Uint32Array of (vs, vt) pairs
//   {type:'done', checksumOk, checksum, offset, end[, message]}
//   {type:'skipped', chunk, offset, length}       an optional chunk (CRC checked)
//   {type:'stopped', reason:'maxFaces', ...}      options.maxFaces met: the rest is ignored
//   {type:'partial', batches, splits}             from end(): a valid partial stream (2.4)
// offset/end: the chunk's byte range in the stream (end = the stream cut after it).
//
// dec.head: HEAD's fields (versionMajor, versionMinor, version, flags, bits, origin, step,
// baseVertices, baseFaces, vsplitCount, fullVertices, fullFaces, batchCount, finestChecksum,
// baseError, baseErrorModel and their bits, gridMax, bbox {min, max} of the grid).
// dec.mesh: {positions: Int32Array (3 grid values a vertex, 3 * fullVertices long),
// faces: Uint32Array (3 indices a face, 3 * fullFaces long), vertexCount, faceCount}; the
// arrays are allocated once (at HEAD) and updated in place; LOD n is a prefix of both.
// dec.gridToModel(out, from, to[, outVertex]): model units (origin + g * step, as float32).
// dec.checksum(): CRC-32C of section 3.5 of the mesh now. dec.complete: DONE with checksum ok.
// With options.history, dec.goToLod(k) moves dec.mesh to the LOD after k of the batches
// received (0: the base) by undoing or redoing splits, about 46 bytes of log a split; a
// batch that arrives meanwhile applies to the finest LOD received, as it would have.
// Errors: PmError (message: what and where), thrown by push/end; the mesh is then the last
// batch boundary and the decoder throws the same error again on any further call.

export {
  PmError, LocatedError, ChunkReader, SIGNATURE, ABSENT, DECODER_VERSION,
  DEFAULT_MAX_CHUNK_PAYLOAD, crc32c, parseHead, parseBase, checkDracoHeader, f32FromBits,
} from './pm_format.js';
export { Mesh } from './pm_mesh.js';
export { Models, RangeDecoder, decodeCodedBatch } from './pm_coder.js';
export { PmDecoder, decodePm, decodePmSync, DEFAULT_MAX_MESH_ELEMENTS } from './pm_decode.js';
export { SliceFeeder, yieldToPage, DEFAULT_SLICE_MS } from './page_slices.js';
