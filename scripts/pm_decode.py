"""Decoding a whole or partial stream: the `VSPL` batches applied (PROTOCOL.md 2.3, 2.4, 3.3).

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import json
import struct
import sys

from pm_coder import Models, decode_coded_batch, parse_raw_records
from pm_format import (ABSENT, FormatError, LocatedError, f32_from_bits, is_finite_f32_bits,
                       parse_base, parse_head, split_chunks)
from pm_mesh import Mesh


# The stream (2.3, 3.3)

class Decoded:
    """The result of decoding a stream: header, mesh, per-batch table, completeness."""

    def __init__(self):
        self.head = None
        self.mesh = None
        self.batches = []  # dicts: first_index, count, vertices_after, faces_after, encoding
        self.complete = False
        self.unknown_optional = 0
        self.frames = []  # binary frame sizes of a WebSocket stream
        self.streams = []  # per-stream summaries of a WebSocket connection


def check_record(rec, n, limit):
    vs, vl, vr, vs_pos, vt_pos, e_bits, m_bits = rec
    if vs >= n or (vl != ABSENT and vl >= n) or (vr != ABSENT and vr >= n):
        raise FormatError("record references vertex >= %d" % n)
    if vl == ABSENT and vr == ABSENT:
        raise FormatError("record has no wing")
    if vs in (vl, vr) or (vl != ABSENT and vl == vr):
        raise FormatError("record repeats a vertex")
    if not all(0 <= c <= limit for c in (*vs_pos, *vt_pos)):
        raise FormatError("record position off the grid")
    if not is_finite_f32_bits(e_bits) or not is_finite_f32_bits(m_bits):
        raise FormatError("record error is not finite")


def apply_vspl(payload, out, models, state):
    """Checks, decodes and applies one VSPL chunk."""
    head, mesh = out.head, out.mesh
    if len(payload) < 28:
        raise FormatError("VSPL payload too short")
    first, count, v_after, f_after = struct.unpack_from("<4I", payload, 0)
    ea_bits, ma_bits = struct.unpack_from("<II", payload, 16)
    encoding = payload[24]
    batch_no = len(out.batches) + 1
    where = "batch %d" % batch_no
    if first != state["splits"]:
        raise FormatError("%s: first_index %d, expected %d" % (where, first, state["splits"]))
    if not 1 <= count <= head["vsplit_count"] - first:
        raise FormatError("%s: count %d out of range" % (where, count))
    if v_after != head["base_vertices"] + first + count:
        raise FormatError("%s: vertices_after %d wrong" % (where, v_after))
    if f_after > head["full_faces"]:
        raise FormatError("%s: faces_after over full_faces" % where)
    if first + count == head["vsplit_count"]:
        if batch_no != head["batch_count"] or f_after != head["full_faces"]:
            raise FormatError("%s holds the last split but is not the last batch" % where)
    elif batch_no >= head["batch_count"]:
        raise FormatError("%s: more batches than batch_count" % where)
    limit = (1 << head["bits"]) - 1
    records = []

    def on_record(rec):
        k = len(records)
        try:
            check_record(rec, len(mesh.pos), limit)
            mesh.split(rec[0], rec[1], rec[2], rec[3], rec[4])
        except FormatError as e:
            raise LocatedError("%s, split %d (record %d): %s" % (where, first + k, k, e))
        records.append(rec)

    if encoding == 0:
        for rec in parse_raw_records(payload[28:], count):
            on_record(rec)
    elif encoding in (1, 2, 3, 4, 5, 6):
        if count > 8 * (len(payload) - 28):
            raise FormatError("%s: count %d over 8 times the coded bytes" % (where, count))
        try:
            decode_coded_batch(payload[28:], encoding, count, mesh, models, state["prev_bits"],
                               head, on_record)
        except LocatedError:
            raise
        except FormatError as e:
            raise LocatedError("%s, split %d: %s" % (where, first + len(records), e))
    else:
        raise FormatError("vsplit encoding %d is not supported" % encoding)
    if len(mesh.faces) != f_after:
        raise FormatError("%s: faces_after %d, records give %d" % (where, f_after,
                                                                   len(mesh.faces)))
    if records[-1][5] != ea_bits or records[-1][6] != ma_bits:
        raise FormatError("%s: error_after differs from the last record's error" % where)
    state["splits"] += count
    state["prev_bits"] = (ea_bits, ma_bits)
    out.batches.append({"first_index": first, "count": count, "vertices_after": v_after,
                        "faces_after": f_after, "encoding": encoding,
                        "error_after": f32_from_bits(ea_bits),
                        "error_model_after": f32_from_bits(ma_bits)})


def decode_stream(data, max_faces=None):
    """Decodes a complete or partial stream (bytes); returns a Decoded.

    With max_faces, stops before the first VSPL whose faces_after exceeds it, as if the
    stream had been cut there (a partial stream, 2.4).
    """
    out = Decoded()
    models = Models()
    state = {"splits": 0, "prev_bits": None}
    stage = "head"  # head, base, batches, done
    for ctype, payload, offset in split_chunks(data):
        if stage == "done":
            raise FormatError("bytes after DONE at byte %d" % offset)
        if stage == "head":
            if ctype != "HEAD":
                raise FormatError("first chunk is %s, not HEAD" % ctype)
            out.head = parse_head(payload)
            state["prev_bits"] = (out.head["base_error_bits"], out.head["base_error_model_bits"])
            stage = "base"
        elif ctype[0].islower():
            out.unknown_optional += 1
        elif ctype == "BASE" and stage == "base":
            out.mesh = Mesh(*parse_base(payload, out.head))
            out.mesh.check_manifold()
            stage = "batches"
        elif ctype == "VSPL" and stage == "batches":
            if max_faces is not None and len(payload) >= 16 and \
                    struct.unpack_from("<I", payload, 12)[0] > max_faces:
                return out
            apply_vspl(payload, out, models, state)
        elif ctype == "DONE" and stage == "batches":
            if len(out.batches) != out.head["batch_count"]:
                raise FormatError("DONE after %d of %d batches" % (len(out.batches),
                                                                    out.head["batch_count"]))
            if offset + 12 + len(payload) != len(data):
                raise FormatError("bytes after DONE at byte %d" % (offset + 12 + len(payload)))
            out.complete = True
            stage = "done"
        else:
            raise FormatError("unexpected %s chunk at byte %d" % (ctype, offset))
    if out.mesh is None:
        raise FormatError("stream ends before BASE")
    return out


def verify_checksum(out):
    """Compares the finest-LOD checksum when every split is applied; returns True if so."""
    if len(out.batches) and out.batches[-1]["vertices_after"] != out.head["full_vertices"]:
        return False
    if out.head["vsplit_count"] and not out.batches:
        return False
    got = out.mesh.checksum()
    if got != out.head["finest_checksum"]:
        raise FormatError("finest checksum %08x, HEAD says %08x" % (got,
                                                                     out.head["finest_checksum"]))
    return True


def write_dump(out, path):
    """Canonical text: header, grid positions and model positions in PM order, then faces."""
    h, mesh = out.head, out.mesh
    with open(path, "w") as f:
        f.write("pm_reference dump\n")
        f.write("bits %d origin %r %r %r step %r\n" % (h["bits"], *h["origin"], h["step"]))
        f.write("vertices %d faces %d\n" % (len(mesh.pos), len(mesh.faces)))
        for p in mesh.pos:
            model = [h["origin"][a] + p[a] * h["step"] for a in range(3)]
            f.write("v %d %d %d %r %r %r\n" % (*p, *model))
        for face in mesh.faces:
            f.write("f %d %d %d\n" % tuple(face))


def summary(out, checked):
    return ("batches %d/%d, vertices %d, faces %d, %s"
            % (len(out.batches), out.head["batch_count"], len(out.mesh.pos),
               len(out.mesh.faces),
               "checksum ok" if checked else "partial: %d of %d splits"
               % (len(out.mesh.pos) - out.head["base_vertices"], out.head["vsplit_count"])))


def finish(out, args):
    checked = verify_checksum(out)
    if args.dump:
        write_dump(out, args.dump)
    print(summary(out, checked))
    if args.json:
        print(json.dumps({"complete": out.complete, "checksum_ok": checked,
                          "vertices": len(out.mesh.pos), "faces": len(out.mesh.faces),
                          "batches": out.batches, "frames": out.frames,
                          "streams": out.streams}))
    return 0


def cmd_decode(args):
    with open(args.file, "rb") as f:
        data = f.read()
    out = decode_stream(data, args.faces)
    if args.faces is None and not out.complete:
        print("pm_reference: warning: partial stream (no DONE), checksum not verified",
              file=sys.stderr)
    return finish(out, args)
