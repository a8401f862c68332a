#!/usr/bin/env python3
"""Independent reference decoder for the pmstream `.pm` format (proto/PROTOCOL.md).

This script is a clean-room implementation of proto/PROTOCOL.md, written from the document
alone (not from pmstream's C++ code), and used as a conformance check: if it decodes the
files and streams that pmstream writes to the same meshes, the document is complete enough
for a third party to implement a client. Python 3 standard library only; the Draco base mesh
is decoded with the stock `draco_decoder` command-line tool (PROTOCOL.md 3.2).

Sub-commands:
  decode FILE.pm [--faces N] [--dump OUT.txt]
      Parse and verify the whole file (CRCs, HEAD, BASE, every VSPL batch), apply every
      vertex split and compare the finest-LOD checksum (3.5) with HEAD. With --faces N, keep
      only the batches up to the finest batch boundary with at most N faces, as a partial
      stream cut after that chunk (2.4). --dump writes the resulting mesh as text.
  stream ws://HOST:PORT/v1/stream/ID [--faces N] [--max-bytes B] [--limit-message] [--rate R]
         [--again N] [--stop-after F] [--pause-after F [--pause-for S]] [--send KIND]
         [--dump OUT.txt]
      Stream a model over WebSocket (section 6) with a minimal client on a raw socket,
      decode the binary frames with the same decoder and verify the checksum of a full
      stream. --faces N asks the server for max_faces=N (query, 6.1), or with
      --limit-message in a `limit` control message sent after hello (6.4). --resume then
      fetches the rest with from_batch and checksum (6.3) and verifies the whole.
      --max-bytes B asks for max_bytes=B (query, or the `limit` message). --again N opens
      the stream with keep_open=1 and sends N `stream` messages (6.7): N+1 streams on one
      connection, each verified on its own with the same limits and rate. --stop-after F
      and --pause-after F [--pause-for S] send `stop`, or `pause` then `resume`, after F
      binary frames (6.4) and check what the server does. --send KIND sends a bad message
      (or the largest allowed) after hello and checks the close code of 6.5.
  http http://HOST:PORT/v1/models/ID [--batches K]
      The HTTP endpoints of 6.6: the model list and detail against the file they describe
      (its rate-distortion table against the decoded batches), If-None-Match, and a Range
      that ends on the boundary of batch K, decoded as a partial stream.

Exit status: 0 ok, 1 malformed input or mismatch (the message says what), 2 usage error.
"""

import argparse
import base64
import hashlib
import http.client
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.parse

SIGNATURE = b"\x89PMS\r\n\x1a\n"
ABSENT = 0xFFFFFFFF
DECODER_VERSION = (1, 2)


class FormatError(Exception):
    """A stream that breaks a rule of PROTOCOL.md (or disagrees with its own checksum)."""


class LocatedError(FormatError):
    """A FormatError whose message already names the batch, split and record."""


# ---------------------------------------------------------------------------------------------
# CRC-32C (2.2)

def _crc32c_table():
    table = []
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
        table.append(c)
    return table


_CRC_TABLE = _crc32c_table()


def crc32c(data, crc=0):
    """CRC-32C of `data`; pass a previous result as `crc` to continue it."""
    crc ^= 0xFFFFFFFF
    table = _CRC_TABLE
    for byte in data:
        crc = table[(crc ^ byte) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


# ---------------------------------------------------------------------------------------------
# Small helpers

def bitlen(x):
    return x.bit_length()


def f32_bits(value_bytes):
    """The u32 bit pattern of a little-endian f32 given as 4 bytes."""
    return struct.unpack("<I", value_bytes)[0]


def f32_from_bits(bits):
    return struct.unpack("<f", struct.pack("<I", bits))[0]


def is_finite_f32_bits(bits):
    return (bits >> 23) & 0xFF != 0xFF


def div_trunc(x, y):
    """x / y truncated toward zero (3.6)."""
    q = abs(x) // abs(y)
    return q if (x >= 0) == (y >= 0) else -q


def rnd(x, y):
    """x / y rounded, halves up (3.6.6)."""
    if y < 0:
        x, y = -x, -y
    return (2 * x + y) // (2 * y)


# ---------------------------------------------------------------------------------------------
# Chunks (2)

def split_chunks(data, max_payload=64 << 20):
    """Yields (type, payload, offset) for every whole chunk after the signature.

    Stops at the end of the data on a chunk boundary; raises on a truncated chunk, a bad CRC
    or a bad type.
    """
    if len(data) < 8:
        raise FormatError("truncated signature (%d bytes)" % len(data))
    if data[:8] != SIGNATURE:
        raise FormatError("bad signature")
    pos = 8
    while pos < len(data):
        if len(data) - pos < 8:
            raise FormatError("truncated chunk at byte %d" % pos)
        ctype = data[pos:pos + 4]
        (length,) = struct.unpack_from("<I", data, pos + 4)
        if not all(65 <= c <= 90 or 97 <= c <= 122 for c in ctype):
            raise FormatError("chunk type at byte %d is not four ASCII letters" % pos)
        if length > max_payload:
            raise FormatError("chunk at byte %d: length %d over the cap" % (pos, length))
        end = pos + 8 + length
        if len(data) < end + 4:
            raise FormatError("truncated chunk at byte %d" % pos)
        (crc,) = struct.unpack_from("<I", data, end)
        if crc32c(data[pos:end]) != crc:
            raise FormatError("CRC mismatch in %s chunk at byte %d" % (ctype.decode(), pos))
        yield ctype.decode("ascii"), data[pos + 8:end], pos
        pos = end + 4


# ---------------------------------------------------------------------------------------------
# HEAD (3.1)

HEAD_FIELDS = ("version_major", "version_minor", "flags", "bits", "origin", "step",
               "base_vertices", "base_faces", "vsplit_count", "full_vertices", "full_faces",
               "batch_count", "finest_checksum", "base_error", "base_error_model")


def parse_head(payload):
    if len(payload) < 4:
        raise FormatError("HEAD payload too short for the version")
    major, minor = struct.unpack_from("<HH", payload, 0)
    if major != DECODER_VERSION[0]:
        word = "newer" if major > DECODER_VERSION[0] else "older"
        raise FormatError("format version %d.%d is %s than this decoder (%d.%d)"
                          % (major, minor, word, *DECODER_VERSION))
    if minor <= DECODER_VERSION[1] and len(payload) != 80:
        raise FormatError("HEAD payload is %d bytes, not 80" % len(payload))
    if len(payload) < 80:
        raise FormatError("HEAD payload is %d bytes, under 80" % len(payload))
    h = {"version_major": major, "version_minor": minor}
    (h["flags"], h["bits"]) = struct.unpack_from("<IB", payload, 4)
    h["origin"] = struct.unpack_from("<3d", payload, 12)
    (h["step"],) = struct.unpack_from("<d", payload, 36)
    (h["base_vertices"], h["base_faces"], h["vsplit_count"], h["full_vertices"],
     h["full_faces"], h["batch_count"], h["finest_checksum"]) = struct.unpack_from("<7I",
                                                                                   payload, 44)
    h["base_error_bits"] = f32_bits(payload[72:76])
    h["base_error_model_bits"] = f32_bits(payload[76:80])
    check_head(h)
    return h


def check_head(h):
    if h["flags"] & 0xFFFF:
        raise FormatError("HEAD has unknown critical flags 0x%04x" % (h["flags"] & 0xFFFF))
    if not 8 <= h["bits"] <= 24:
        raise FormatError("HEAD bits %d not in [8, 24]" % h["bits"])
    finite = all(v == v and abs(v) != float("inf") for v in (*h["origin"], h["step"]))
    if not finite or not h["step"] > 0:
        raise FormatError("HEAD origin or step not finite, or step <= 0")
    if h["base_vertices"] < 1:
        raise FormatError("HEAD base_vertices is 0")
    n = h["vsplit_count"]
    if h["full_vertices"] != h["base_vertices"] + n:
        raise FormatError("HEAD full_vertices != base_vertices + vsplit_count")
    if not h["base_faces"] + n <= h["full_faces"] <= h["base_faces"] + 2 * n:
        raise FormatError("HEAD full_faces out of range")
    if (n == 0 and h["batch_count"] != 0) or (n > 0 and not 1 <= h["batch_count"] <= n):
        raise FormatError("HEAD batch_count out of range")
    for key in ("base_error_bits", "base_error_model_bits"):
        if not is_finite_f32_bits(h[key]):
            raise FormatError("HEAD %s is not finite" % key[:-5])


# ---------------------------------------------------------------------------------------------
# BASE (3.2)

def parse_base(payload, head):
    if len(payload) < 12:
        raise FormatError("BASE payload too short")
    encoding = payload[0]
    nv, nf = struct.unpack_from("<II", payload, 4)
    if nv != head["base_vertices"] or nf != head["base_faces"]:
        raise FormatError("BASE counts %d/%d differ from HEAD" % (nv, nf))
    if encoding == 0:
        positions, faces = parse_raw_base(payload[12:], nv, nf)
    elif encoding == 1:
        positions, faces = decode_draco_base(payload[12:], nv, nf)
    else:
        raise FormatError("base mesh encoding %d is not supported" % encoding)
    limit = (1 << head["bits"]) - 1
    for p in positions:
        if not all(0 <= c <= limit for c in p):
            raise FormatError("BASE position %r off the %d-bit grid" % (p, head["bits"]))
    for f in faces:
        if not all(0 <= i < nv for i in f):
            raise FormatError("BASE face %r has an index >= %d" % (f, nv))
    return positions, faces


def parse_raw_base(data, nv, nf):
    if len(data) != 12 * nv + 12 * nf:
        raise FormatError("raw BASE is %d bytes, expected %d" % (len(data), 12 * (nv + nf)))
    coords = struct.unpack_from("<%di" % (3 * nv), data, 0)
    idx = struct.unpack_from("<%dI" % (3 * nf), data, 12 * nv)
    positions = [list(coords[3 * i:3 * i + 3]) for i in range(nv)]
    faces = [list(idx[3 * i:3 * i + 3]) for i in range(nf)]
    return positions, faces


def read_varint(data, pos):
    """A Draco varint (LEB128); returns (value, next position)."""
    value, shift = 0, 0
    while True:
        if pos >= len(data) or shift > 63:
            raise FormatError("BASE Draco header truncated")
        b = data[pos]
        value |= (b & 0x7F) << shift
        pos, shift = pos + 1, shift + 7
        if not b & 0x80:
            return value, pos


def check_draco_header(data, nv, nf):
    """What PROTOCOL.md 3.2 has a decoder check before Draco runs (Draco spec: DracoHeader,
    then the edgebreaker connectivity header)."""
    if len(data) < 12 or data[:5] != b"DRACO":
        raise FormatError("BASE Draco bitstream has no DRACO header")
    major, minor, geometry, method = data[5], data[6], data[7], data[8]
    (flags,) = struct.unpack_from("<H", data, 9)
    if (major, minor) != (2, 2) or geometry != 1 or method != 1 or flags != 0:
        raise FormatError("BASE Draco header %d.%d type %d method %d flags %d not allowed"
                          % (major, minor, geometry, method, flags))
    traversal = data[11]
    vertices, pos = read_varint(data, 12)
    faces, pos = read_varint(data, pos)
    if pos + 1 > len(data):
        raise FormatError("BASE Draco header truncated")
    attribute_data = data[pos]
    symbols, pos = read_varint(data, pos + 1)
    split_symbols, pos = read_varint(data, pos)
    if traversal not in (0, 2) or attribute_data != 0:
        raise FormatError("BASE Draco edgebreaker traversal %d / attribute data %d not allowed"
                          % (traversal, attribute_data))
    if vertices != nv or faces != nf or symbols > nf or split_symbols > symbols:
        raise FormatError("BASE Draco header announces %d vertices, %d faces, %d symbols, %d "
                          "split symbols for %d vertices and %d faces"
                          % (vertices, faces, symbols, split_symbols, nv, nf))


def decode_draco_base(data, nv, nf):
    check_draco_header(data, nv, nf)
    if 12 * nv + 12 * nf > 64 << 20:
        raise FormatError("BASE mesh of %d vertices and %d faces over the payload cap" % (nv, nf))
    with tempfile.TemporaryDirectory(prefix="pm_reference-") as tmp:
        drc, ply = os.path.join(tmp, "base.drc"), os.path.join(tmp, "base.ply")
        with open(drc, "wb") as f:
            f.write(data)
        try:
            run = subprocess.run(["draco_decoder", "-i", drc, "-o", ply],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        except FileNotFoundError:
            raise FormatError("draco_decoder not found (Debian package draco)")
        if run.returncode != 0 or not os.path.exists(ply):
            raise FormatError("draco_decoder failed: %s" % run.stdout.decode(errors="replace"))
        with open(ply, "rb") as f:
            positions, faces = read_ply(f.read())
    if len(positions) != nv or len(faces) != nf:
        raise FormatError("Draco base has %d vertices and %d faces, BASE says %d and %d"
                          % (len(positions), len(faces), nv, nf))
    return positions, faces


PLY_TYPES = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
             "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I",
             "uint32": "I", "float": "f", "float32": "f", "double": "d", "float64": "d"}


def read_ply(data):
    """A small PLY reader (ascii and binary_little_endian): x y z per vertex, triangles."""
    end = data.find(b"end_header")
    if end < 0:
        raise FormatError("PLY without end_header")
    body_start = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii").splitlines()
    fmt, elements = None, []
    for line in header:
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property":
            elements[-1][2].append(words[1:])
    if fmt == "ascii":
        return _read_ply_ascii(data[body_start:], elements)
    if fmt == "binary_little_endian":
        return _read_ply_binary(data, body_start, elements)
    raise FormatError("unsupported PLY format %s" % fmt)


def _read_ply_ascii(body, elements):
    tokens = body.split()
    pos, positions, faces = 0, [], []
    for name, count, props in elements:
        for _ in range(count):
            row = {}
            for prop in props:
                if prop[0] == "list":
                    n = int(tokens[pos])
                    row[prop[-1]] = [int(t) for t in tokens[pos + 1:pos + 1 + n]]
                    pos += 1 + n
                else:
                    row[prop[-1]] = float(tokens[pos]) if PLY_TYPES[prop[0]] in "fd" \
                        else int(tokens[pos])
                    pos += 1
            _ply_row(name, row, positions, faces)
    return positions, faces


def _read_ply_binary(data, pos, elements):
    positions, faces = [], []
    for name, count, props in elements:
        for _ in range(count):
            row = {}
            for prop in props:
                if prop[0] == "list":
                    cfmt, ifmt = "<" + PLY_TYPES[prop[1]], PLY_TYPES[prop[2]]
                    (n,) = struct.unpack_from(cfmt, data, pos)
                    pos += struct.calcsize(cfmt)
                    row[prop[-1]] = list(struct.unpack_from("<%d%s" % (n, ifmt), data, pos))
                    pos += n * struct.calcsize(ifmt)
                else:
                    vfmt = "<" + PLY_TYPES[prop[0]]
                    (row[prop[-1]],) = struct.unpack_from(vfmt, data, pos)
                    pos += struct.calcsize(vfmt)
            _ply_row(name, row, positions, faces)
    return positions, faces


def _ply_row(name, row, positions, faces):
    if name == "vertex":
        positions.append([row["x"], row["y"], row["z"]])
    elif name == "face":
        idx = row.get("vertex_indices", row.get("vertex_index"))
        if idx is None or len(idx) != 3:
            raise FormatError("PLY face is not a triangle")
        faces.append(list(idx))


# ---------------------------------------------------------------------------------------------
# The mesh and vertex splits (1)

class Mesh:
    """Positions (grid units) and faces in PM order, with the faces around every vertex."""

    def __init__(self, positions, faces):
        self.pos = [list(p) for p in positions]
        self.faces = [list(f) for f in faces]
        self.vfaces = [set() for _ in self.pos]
        for fi, f in enumerate(self.faces):
            for v in f:
                self.vfaces[v].add(fi)

    def check_manifold(self):
        """The base mesh must be an oriented manifold (3.2, checked by the client): no
        repeated corner, every directed edge in at most one face, one fan per vertex."""
        edges = set()
        for f in self.faces:
            if len(set(f)) != 3:
                raise FormatError("base face %r repeats a vertex" % f)
            for k in range(3):
                edge = (f[k], f[(k + 1) % 3])
                if edge in edges:
                    raise FormatError("base edge %r is in two faces the same way" % (edge,))
                edges.add(edge)
        for v in range(len(self.pos)):
            self.fan(v)

    def fan(self, v):
        """Faces around v in fan order as (face, a, b), and whether the fan is closed."""
        corners = {}
        for fi in self.vfaces[v]:
            f = self.faces[fi]
            k = f.index(v)
            corners[fi] = (f[(k + 1) % 3], f[(k + 2) % 3])
        by_b = {}
        a_set = set()
        for fi, (a, b) in corners.items():
            by_b[b] = fi
            a_set.add(a)
        if not corners:
            return [], False
        starts = [fi for fi, (a, b) in corners.items() if b not in a_set]
        closed = not starts
        if len(starts) > 1:
            raise FormatError("vertex %d is not manifold (fan in pieces)" % v)
        start = min(corners) if closed else starts[0]
        order, fi = [], start
        while True:
            a, b = corners[fi]
            order.append((fi, a, b))
            nxt = by_b.get(a)
            if nxt is None or nxt == start:
                break
            fi = nxt
            if len(order) > len(corners):
                raise FormatError("vertex %d has an inconsistent fan" % v)
        if len(order) != len(corners):
            raise FormatError("vertex %d is not manifold (fan in pieces)" % v)
        return order, closed

    def canonical_fan(self, v):
        """nb of 3.6.4 and whether the fan is closed."""
        order, closed = self.fan(v)
        nb = [b for _, _, b in order]
        if not closed and order:
            nb.append(order[-1][1])
        if closed and nb:
            k = nb.index(min(nb))
            nb = nb[k:] + nb[:k]
        return nb, closed

    def split(self, vs, vl, vr, vs_pos, vt_pos):
        """Applies one vertex split (section 1); raises FormatError if it is invalid."""
        n = len(self.pos)
        if vs >= n or (vl != ABSENT and vl >= n) or (vr != ABSENT and vr >= n):
            raise FormatError("split references a vertex that does not exist")
        if vl == ABSENT and vr == ABSENT:
            raise FormatError("split has no wing")
        if vs in (vl, vr) or (vl != ABSENT and vl == vr):
            raise FormatError("split repeats a vertex")
        order, closed = self.fan(vs)
        neighbours = {a for _, a, _ in order} | {b for _, _, b in order}
        for w in (vl, vr):
            if w != ABSENT and w not in neighbours:
                raise FormatError("wing %d is not a neighbour of %d" % (w, vs))
        first = next((i for i, (_, _, b) in enumerate(order) if vl != ABSENT and b == vl), None)
        last = next((i for i, (_, a, _) in enumerate(order) if vr != ABSENT and a == vr), None)
        if closed and (first is None or last is None):
            raise FormatError("split of %d: a wing or a run end is missing on a closed fan" % vs)
        moved = []
        if first is not None or last is not None:
            i = 0 if first is None else first
            j = len(order) - 1 if last is None else last
            while True:
                moved.append(order[i])
                if i == j:
                    break
                i = (i + 1) % len(order)
        for _, a, b in moved:
            if (vl != ABSENT and a == vl) or (vr != ABSENT and b == vr):
                raise FormatError("split of %d would move a face that stays with it" % vs)
        vt = n
        self.pos[vs] = list(vs_pos)
        self.pos.append(list(vt_pos))
        self.vfaces.append(set())
        for fi, _, _ in moved:
            f = self.faces[fi]
            f[f.index(vs)] = vt
            self.vfaces[vs].discard(fi)
            self.vfaces[vt].add(fi)
        if vl != ABSENT:
            self._add_face([vs, vt, vl])
        if vr != ABSENT:
            self._add_face([vt, vs, vr])

    def _add_face(self, f):
        fi = len(self.faces)
        self.faces.append(f)
        for v in f:
            self.vfaces[v].add(fi)

    def checksum(self):
        """finest_checksum of 3.5."""
        crc = 0
        flat = [c for p in self.pos for c in p]
        crc = crc32c(struct.pack("<%di" % len(flat), *flat), crc)
        idx = [i for f in self.faces for i in f]
        return crc32c(struct.pack("<%dI" % len(idx), *idx), crc)


# ---------------------------------------------------------------------------------------------
# Range decoder and binarizations (3.6.1, 3.6.2)

class RangeDecoder:
    def __init__(self, data):
        self.data, self.pos, self.overrun = data, 5, False
        if len(data) < 5 or data[0] != 0:
            raise FormatError("range-coded payload must start with a 0 byte and hold 5 bytes")
        self.code = int.from_bytes(data[0:5], "big") & 0xFFFFFFFF
        if self.code == 0xFFFFFFFF:
            raise FormatError("range coder start code is 0xFFFFFFFF")
        self.range = 0xFFFFFFFF

    def _next_byte(self):
        if self.pos >= len(self.data):
            self.overrun = True
            return 0
        b = self.data[self.pos]
        self.pos += 1
        return b

    def _normalize(self):
        while self.range < (1 << 24):
            self.range = (self.range << 8) & 0xFFFFFFFF
            self.code = ((self.code << 8) | self._next_byte()) & 0xFFFFFFFF

    def bit(self, ctx, i):
        """A bit with context ctx[i] (a list of probabilities, updated in place)."""
        p = ctx[i]
        bound = (self.range >> 11) * p
        if self.code < bound:
            self.range = bound
            ctx[i] = p + ((2048 - p) >> 5)
            b = 0
        else:
            self.code -= bound
            self.range -= bound
            ctx[i] = p - (p >> 5)
            b = 1
        self._normalize()
        return b

    def direct(self):
        self.range >>= 1
        if self.code >= self.range:
            self.code -= self.range
            b = 1
        else:
            b = 0
        self._normalize()
        return b

    def finish(self):
        if self.overrun:
            raise FormatError("range decoder read past the end of the payload")
        if self.pos != len(self.data):
            raise FormatError("coded payload has %d unread bytes" % (len(self.data) - self.pos))


class UInt:
    def __init__(self):
        self.exp = [1024] * 40
        self.mant = [1024] * 40

    def read(self, rd):
        e = 0
        while e < 39 and rd.bit(self.exp, e):
            e += 1
        n = 1
        for i in range(e - 1, -1, -1):
            b = rd.bit(self.mant, e) if i == e - 1 else rd.direct()
            n = 2 * n + b
        return n - 1


class SInt:
    def __init__(self):
        self.ctx = [1024, 1024]  # zero, sign
        self.mag = UInt()

    def read(self, rd):
        if not rd.bit(self.ctx, 0):
            return 0
        negative = rd.bit(self.ctx, 1)
        value = self.mag.read(rd) + 1
        return -value if negative else value


class Index:
    def __init__(self):
        self.trees = {}

    def read(self, rd, size):
        if size > 32:
            t = None
        else:
            t = self.trees.setdefault(size, [1024] * 64)
        node, value = 1, 0
        for _ in range(bitlen(size - 1)):
            if t is not None:
                b = rd.bit(t, node)
                node = 2 * node + b
            else:
                b = rd.direct()
            value = 2 * value + b
        if value >= size:
            raise FormatError("index %d not below %d" % (value, size))
        return value


class Models:
    """The models of 3.6.3, kept for the whole stream."""

    def __init__(self):
        self.round_size, self.vs_first, self.vs_gap = UInt(), UInt(), UInt()
        self.wings = [1024, 1024]  # wings_both, wing_l
        self.vs_flag = [1024] * 16
        self.vl_index, self.vr_offset, self.placement = Index(), Index(), Index()
        self.edge = [[SInt() for _ in range(3)] for _ in range(18)]
        self.offset = [[SInt() for _ in range(3)] for _ in range(18)]
        self.offset_rest = [[SInt() for _ in range(3)] for _ in range(18)]
        self.error_delta, self.model_delta = SInt(), SInt()


# ---------------------------------------------------------------------------------------------
# Coded records (3.6.4 - 3.6.6)

def prediction(mesh, nb, il, ir, p):
    """P and sigma of 3.6.6 (il or ir is None for a missing wing)."""
    K = len(nb)
    if K > 4096:
        return [0, 0, 0], 0
    if il is not None and ir is not None:
        T = [nb[(il + t) % K] for t in range((ir - il) % K + 1)]
        A = [nb[(ir + t) % K] for t in range((il - ir) % K + 1)]
    else:
        T, A = [nb[il if il is not None else ir]], nb
    ST = [sum(mesh.pos[v][a] for v in T) for a in range(3)]
    SA = [sum(mesh.pos[v][a] for v in A) for a in range(3)]
    kT, kA = len(T), len(A)
    det = (kT + 1) * (kA + 1) - 1
    P = [div_trunc(kA * ST[a] - kT * SA[a], det) for a in range(3)]
    s = sum(abs(mesh.pos[v][a] - p[a]) for v in nb for a in range(3))
    return P, min(17, bitlen(s // (3 * K)))


def frame(mesh, nb, closed, p):
    """(N, z, t1, t2) of 3.6.6 for encoding 2; N is None without a frame."""
    K = len(nb)
    none = (None, 2, 0, 1)
    if K < 2 or K > 256:
        return none
    n = [0, 0, 0]
    terms = K if closed else K - 1
    for i in range(terms):
        x = [mesh.pos[nb[(i + 1) % K]][a] - p[a] for a in range(3)]
        y = [mesh.pos[nb[i]][a] - p[a] for a in range(3)]
        n[0] += x[1] * y[2] - x[2] * y[1]
        n[1] += x[2] * y[0] - x[0] * y[2]
        n[2] += x[0] * y[1] - x[1] * y[0]
    mags = [abs(c) for c in n]
    big = max(mags)
    if big == 0:
        return none
    z = mags.index(big)
    shift = max(0, bitlen(big) - 16)
    N = [c >> shift for c in n]
    t1, t2 = [a for a in range(3) if a != z]
    return N, z, t1, t2


class BatchState:
    """What the records of a coded batch carry from one record to the next."""

    def __init__(self, payload, encoding, prev_e_bits, prev_m_bits):
        if len(payload) < (5 if encoding == 2 else 4) + 5:
            raise FormatError("coded VSPL payload too short")
        self.encoding = encoding
        self.error_shift, self.model_shift = payload[0], payload[1]
        (self.edge_weight,) = struct.unpack_from("<h", payload, 2)
        self.offset_shift = payload[4] if encoding == 2 else 0
        if max(self.error_shift, self.model_shift, self.offset_shift) > 31:
            raise FormatError("coded VSPL shift over 31")
        self.rd = RangeDecoder(payload[5 if encoding == 2 else 4:])
        self.prev_e = prev_e_bits >> self.error_shift
        self.prev_m = prev_m_bits >> self.model_shift
        self.decoded = 0  # records decoded so far


def decode_vs(st, models, mesh, first, prev_vs, n0, marked):
    rd = st.rd
    if first:
        vs = models.vs_first.read(rd)
        if vs >= n0:
            raise FormatError("vs_first %d not below %d" % (vs, n0))
        return vs
    limit = min(n0 - 1, prev_vs + 1024)
    if st.encoding == 1:
        g = models.vs_gap.read(rd)
        v = prev_vs + 1
        while v <= limit:
            if v not in marked:
                if g == 0:
                    return v
                g -= 1
            v += 1
        raise FormatError("vs gap leads past the round's range")
    for v in range(prev_vs + 1, limit + 1):
        if v in marked:
            continue
        if rd.bit(models.vs_flag, min(len(mesh.vfaces[v]), 15)):
            return v
    raise FormatError("no vs flag set in the round's range")


def decode_wings(st, models, nb, closed):
    rd, K = st.rd, len(nb)
    if closed or rd.bit(models.wings, 0):
        has_l = has_r = True
    elif rd.bit(models.wings, 1):
        has_l, has_r = True, False
    else:
        has_l, has_r = False, True
    il = ir = None
    if has_l:
        il = models.vl_index.read(rd, K)
        if has_r:
            ir = (il + 1 + models.vr_offset.read(rd, K - 1)) % K
    else:
        ir = models.vr_offset.read(rd, K)
    return il, ir


def decode_edge(st, models, mesh, nb, closed, P, sigma, p, limit):
    rd = st.rd
    if st.encoding == 1:
        R = [models.edge[sigma][a].read(rd) for a in range(3)]
    else:
        N, z, t1, t2 = frame(mesh, nb, closed, p)
        u = models.edge[sigma][0].read(rd)
        v = models.edge[sigma][1].read(rd)
        w = models.edge[sigma][2].read(rd)
        C = 0 if N is None else rnd(-(N[t1] * u + N[t2] * v), N[z])
        R = [0, 0, 0]
        R[t1], R[t2], R[z] = u, v, w + C
    D = [R[a] + ((st.edge_weight * P[a] + 128) >> 8) for a in range(3)]
    if not all(-limit <= d <= limit for d in D):
        raise FormatError("edge vector %r out of range" % D)
    return D


def decode_positions(st, models, D, sigma, p, limit):
    rd = st.rd
    j = models.placement.read(rd, 17)
    if st.encoding == 1:
        sigma_o, step = sigma, 1
    else:
        L = abs(D[0]) + abs(D[1]) + abs(D[2])
        sigma_o = min(17, bitlen(L // 3))
        step = 1 if st.offset_shift == 0 else max(1, L >> st.offset_shift)
    rho = min(17, bitlen(step))
    vs_pos, vt_pos = [0, 0, 0], [0, 0, 0]
    for a in range(3):
        o = models.offset[sigma_o][a].read(rd)
        if step > 1:
            if not -limit <= o <= limit:
                raise FormatError("placement offset out of range")
            o = o * step + models.offset_rest[rho][a].read(rd)
        q = p[a] - o
        vs_pos[a] = (16 * q - j * D[a] + 7) >> 4
        vt_pos[a] = vs_pos[a] + D[a]
        if not (0 <= vs_pos[a] <= limit and 0 <= vt_pos[a] <= limit):
            raise FormatError("decoded position off the grid")
    return vs_pos, vt_pos


def decode_errors(st, models):
    rd = st.rd
    e = st.prev_e - models.error_delta.read(rd)
    m = st.prev_m - models.model_delta.read(rd)
    if not 0 <= e < (1 << (32 - st.error_shift)) or not 0 <= m < (1 << (32 - st.model_shift)):
        raise FormatError("decoded error out of range")
    st.prev_e, st.prev_m = e, m
    return e << st.error_shift, m << st.model_shift


def decode_coded_batch(payload, encoding, count, mesh, models, prev_bits, head, on_record):
    """Decodes and applies `count` coded records; on_record(record) checks each one."""
    st = BatchState(payload, encoding, *prev_bits)
    limit = (1 << head["bits"]) - 1
    try:
        _decode_rounds(st, count, mesh, models, limit, on_record)
        st.rd.finish()
    except LocatedError:
        raise
    except FormatError as e:
        raise FormatError("coded record %d, near byte %d of the coded bytes: %s"
                          % (st.decoded, st.rd.pos, e))


def _decode_rounds(st, count, mesh, models, limit, on_record):
    """The rounds of 3.6.5 until `count` records are decoded."""
    done = 0
    while done < count:
        k = models.round_size.read(st.rd) + 1
        if k > count - done:
            raise FormatError("round of %d splits, only %d left in the batch" % (k, count - done))
        n0 = len(mesh.pos)
        marked = set()
        prev_vs = None
        for r in range(k):
            vs = decode_vs(st, models, mesh, r == 0, prev_vs, n0, marked)
            nb, closed = mesh.canonical_fan(vs)
            if len(nb) < 2:
                raise FormatError("vertex %d has fewer than 2 neighbours" % vs)
            il, ir = decode_wings(st, models, nb, closed)
            p = mesh.pos[vs]
            P, sigma = prediction(mesh, nb, il, ir, p)
            D = decode_edge(st, models, mesh, nb, closed, P, sigma, p, limit)
            vs_pos, vt_pos = decode_positions(st, models, D, sigma, p, limit)
            e_bits, m_bits = decode_errors(st, models)
            vl = nb[il] if il is not None else ABSENT
            vr = nb[ir] if ir is not None else ABSENT
            on_record((vs, vl, vr, vs_pos, vt_pos, e_bits, m_bits))
            st.decoded += 1
            marked.add(vs)
            marked.update(nb)
            prev_vs = vs
        done += k


def parse_raw_records(data, count):
    if len(data) != 44 * count:
        raise FormatError("raw VSPL records are %d bytes, expected %d" % (len(data), 44 * count))
    records = []
    for k in range(count):
        vs, vl, vr, *c = struct.unpack_from("<3I6i", data, 44 * k)
        e_bits, m_bits = struct.unpack_from("<II", data, 44 * k + 36)
        records.append((vs, vl, vr, c[0:3], c[3:6], e_bits, m_bits))
    return records


# ---------------------------------------------------------------------------------------------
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
    elif encoding in (1, 2):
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


# ---------------------------------------------------------------------------------------------
# WebSocket client (6, RFC 6455)

WS_GUID = b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11"


class WebSocket:
    def __init__(self, url, timeout=30):
        u = urllib.parse.urlsplit(url)
        if u.scheme != "ws":
            raise FormatError("only ws:// URLs are supported")
        self.timeout = timeout
        self.sock = socket.create_connection((u.hostname, u.port or 80), timeout=timeout)
        self.buf = bytearray()
        self.parts, self.msg_op = [], None
        self._handshake(u.netloc, u.path + ("?" + u.query if u.query else ""))

    def _handshake(self, host, target):
        key = base64.b64encode(os.urandom(16))
        request = ("GET %s HTTP/1.1\r\nHost: %s\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                   "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n\r\n"
                   % (target, host, key.decode()))
        self.sock.sendall(request.encode())
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise FormatError("connection closed during the handshake")
            self.buf += chunk
        head, rest = bytes(self.buf).split(b"\r\n\r\n", 1)
        self.buf = bytearray(rest)
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        headers = {k.strip().lower(): v.strip() for k, v in
                   (line.split(":", 1) for line in lines[1:] if ":" in line)}
        if status != 101:
            body = self.buf.decode(errors="replace").strip()
            raise FormatError("server refused the stream: HTTP %d %s" % (status, body))
        expected = base64.b64encode(hashlib.sha1(key + WS_GUID).digest()).decode()
        if headers.get("sec-websocket-accept") != expected:
            raise FormatError("bad Sec-WebSocket-Accept")

    def _parse_frame(self):
        """(fin, opcode, payload) of the next whole frame in the buffer, or None."""
        buf = self.buf
        if len(buf) < 2:
            return None
        b0, b1 = buf[0], buf[1]
        if b1 & 0x80:
            raise FormatError("server sent a masked frame")
        length, at = b1 & 0x7F, 2
        if length == 126:
            if len(buf) < 4:
                return None
            (length,), at = struct.unpack_from(">H", buf, 2), 4
        elif length == 127:
            if len(buf) < 10:
                return None
            (length,), at = struct.unpack_from(">Q", buf, 2), 10
        if len(buf) < at + length:
            return None
        payload = bytes(buf[at:at + length])
        del buf[:at + length]
        return b0 & 0x80, b0 & 0x0F, payload

    def next_message(self, timeout=None):
        """(opcode, payload) of the next whole message (1 text, 2 binary, 8 close), answering
        pings; None if no whole message arrived within timeout seconds (None: wait)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            frame = self._parse_frame()
            if frame is None:
                if deadline is not None:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        return None
                    self.sock.settimeout(left)
                try:
                    chunk = self.sock.recv(1 << 20)
                except socket.timeout:
                    if deadline is None:
                        raise
                    return None
                finally:
                    self.sock.settimeout(self.timeout)
                if not chunk:
                    raise FormatError("connection dropped")
                self.buf += chunk
                continue
            fin, opcode, payload = frame
            if opcode == 9:
                self.send(10, payload)
            elif opcode == 10:
                continue
            elif opcode == 8:
                return 8, payload
            else:
                if opcode != 0:
                    self.msg_op, self.parts = opcode, []
                self.parts.append(payload)
                if fin:
                    return self.msg_op, b"".join(self.parts)

    def send(self, opcode, payload):
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            header = struct.pack(">BB", 0x80 | opcode, 0x80 | n)
        elif n < 65536:
            header = struct.pack(">BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            header = struct.pack(">BBQ", 0x80 | opcode, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def send_json(self, msg):
        self.send(1, json.dumps(msg).encode())

    def close(self, code=1000):
        try:
            self.send(8, struct.pack(">H", code))
        except OSError:
            pass


def close_frame(payload):
    """(code, reason) of a close frame's payload (RFC 6455 5.5.1; 1005: no code)."""
    if len(payload) < 2:
        return 1005, ""
    return struct.unpack(">H", payload[:2])[0], payload[2:].decode("utf-8", errors="replace")


class Stream:
    """One stream of a session (6.2): hello, the binary frames, end (or the server's close)."""

    def __init__(self):
        self.data, self.frames = bytearray(), []
        self.hello = self.end = self.close = None  # close: (code, reason)
        self.t_hello = self.t_last = None


def read_stream(ws, on_frame=None, on_hello=None):
    """Reads one stream up to its `end`, or to the server's close (answered with 1000).
    on_hello(ws, stream) runs after `hello`, on_frame(ws, stream) after every binary frame."""
    s = Stream()
    while True:
        opcode, payload = ws.next_message()
        if opcode == 1:
            msg = json.loads(payload.decode("utf-8"))
            if msg.get("type") == "hello" and s.hello is None:
                s.hello, s.t_hello = msg, time.monotonic()
                if on_hello:
                    on_hello(ws, s)
            elif msg.get("type") == "end" and s.hello is not None:
                s.end = msg
                return s
            else:
                raise FormatError("unexpected server message %r" % msg)
        elif opcode == 2:
            if s.hello is None:
                raise FormatError("binary frame before hello")
            add_frame(s, payload)
            if on_frame:
                on_frame(ws, s)
        elif opcode == 8:
            s.close = close_frame(payload)
            ws.close(1000)  # echo the close (RFC 6455 5.5.1)
            return s
        else:
            raise FormatError("unexpected WebSocket opcode %d" % opcode)


def add_frame(s, payload):
    s.data += payload
    s.frames.append(len(payload))
    s.t_last = time.monotonic()


def wait_close(ws, s):
    """After `end` without keep_open the server closes (6.2): reads its close, answers it."""
    opcode, payload = ws.next_message()
    if opcode != 8:
        raise FormatError("message after end (opcode %d), expected the close" % opcode)
    s.close = close_frame(payload)
    ws.close(1000)


def with_query(url, params):
    """url with params (a dict; None values left out) appended to its query."""
    query = "&".join("%s=%s" % (k, v) for k, v in params.items() if v is not None)
    return url + ("&" if "?" in url else "?") + query if query else url


def stream_bytes(url):
    """Streams a model on its own connection; returns (binary bytes, hello, end, close code,
    frame sizes)."""
    ws = WebSocket(url)
    try:
        s = read_stream(ws)
        if s.end is not None:
            wait_close(ws, s)
    finally:
        ws.sock.close()
    return bytes(s.data), s.hello, s.end, s.close[0] if s.close else None, s.frames


def chunk_ends(data):
    """Byte offsets where the signature and every whole chunk end."""
    ends, pos = [8], 8
    while pos + 8 <= len(data):
        pos += 12 + struct.unpack_from("<I", data, pos + 4)[0]
        ends.append(pos)
    return ends


def check_frames(data, frames, resumed=False):
    """Binary frames carry whole chunks, the first one starting with the signature (6), or
    with a VSPL chunk for a resumed stream (6.3)."""
    if resumed:
        data = SIGNATURE + data  # chunk_ends() walks chunks after an 8-byte signature
    ends, at = set(chunk_ends(data)), 8 if resumed else 0
    for k, size in enumerate(frames):
        at += size
        if at not in ends:
            raise FormatError("binary frame %d ends inside a chunk (byte %d)" % (k + 1, at))
    if resumed and len(data) > 8 and data[8:12] not in (b"VSPL", b"DONE"):
        raise FormatError("resumed stream does not start with VSPL or DONE")


def check_session(data, hello, end, close_code, frames, from_batch):
    """What section 6.2 says of one session: hello, end, close 1000, whole-chunk frames."""
    if hello is None or end is None:
        raise FormatError("stream ended without hello/end (close %s)" % close_code)
    if close_code != 1000:
        raise FormatError("server closed with %s" % close_code)
    if end.get("bytes_sent") != len(data):
        raise FormatError("end says %s bytes, received %d" % (end.get("bytes_sent"), len(data)))
    if hello.get("from_batch") != from_batch:
        raise FormatError("hello from_batch %r, asked for %d" % (hello.get("from_batch"),
                                                                from_batch))
    check_frames(data, frames, from_batch > 0)


def check_hello(out, hello, end, total):
    """hello and end against the decoded stream (6.2)."""
    if end.get("reason") == "complete" and not out.complete:
        raise FormatError("end says complete but the stream has no DONE")
    if out.complete and hello.get("bytes") != total:
        raise FormatError("hello says %s bytes, complete stream is %d" % (hello.get("bytes"),
                                                                        total))
    if "%08x" % out.head["finest_checksum"] != hello.get("finest_checksum"):
        raise FormatError("hello finest_checksum differs from HEAD")
    if "%d.%d" % (out.head["version_major"], out.head["version_minor"]) != hello.get("version"):
        raise FormatError("hello version %r differs from HEAD" % hello.get("version"))
    if hello.get("batches") != out.head["batch_count"]:
        raise FormatError("hello batches differ from HEAD")
    if end.get("next_batch") != len(out.batches):
        raise FormatError("end next_batch differs from the batches received")


# Messages a client can send to provoke the errors of 6.5 (opcode, payload, close code the
# document gives; None: not an error, the stream must run on as usual).
SEND_KINDS = {
    "unknown-type": (1, b'{"type":"no_such_message"}', 1008),
    "bad-json": (1, b'{"type":"pause"', 1007),
    "no-type": (1, b'{"bytes_per_s":1000}', 1007),
    "wrong-field": (1, b'{"type":"rate","bytes_per_s":"fast"}', 1008),
    "binary": (2, b"\x89PMS\r\n\x1a\n", 1003),
    "oversized": (1, None, 1009),   # 4097 bytes
    "max-size": (1, None, None),    # 4096 bytes: the largest message allowed
    "stream": (1, b'{"type":"stream"}', 1008),  # without keep_open=1
}
STREAM_NEEDS_KEEP_OPEN = "stream needs a connection opened with keep_open=1"


def padded_message(size):
    """A `resume` message (harmless when not paused) padded to exactly size bytes."""
    base = len(json.dumps({"type": "resume", "pad": ""}))
    return json.dumps({"type": "resume", "pad": "x" * (size - base)}).encode()


def send_kind(ws, kind):
    opcode, payload, _ = SEND_KINDS[kind]
    if payload is None:
        payload = padded_message(4097 if kind == "oversized" else 4096)
    ws.send(opcode, payload)


def base_end(data):
    """Bytes up to the end of BASE (signature, HEAD and BASE are always sent, 6.1)."""
    ends = chunk_ends(data)
    return ends[2] if len(ends) > 2 else len(data)


def verify_stream(s, args, from_batch=0, stopped=False):
    """One stream (6.2) checked and decoded: whole-chunk frames, hello and end against the
    bytes, the end reason, and the limits and rate the stream was asked for."""
    data = bytes(s.data)
    check_session(data, s.hello, s.end, 1000 if s.close is None else s.close[0], s.frames,
                  from_batch)
    out = decode_stream(data)
    out.frames = s.frames
    check_hello(out, s.hello, s.end, len(data))
    if s.end.get("batches_sent") != len(out.batches):
        raise FormatError("end batches_sent differs from the batches received")
    reason = s.end.get("reason")
    limited = args.faces is not None or args.max_bytes is not None
    expected = ("complete" if out.complete else "stopped" if stopped
                else "limit" if limited else None)
    if reason != expected:
        raise FormatError("end reason %r, expected %r" % (reason, expected))
    if args.faces is not None and out.batches and reason == "limit":
        check_faces_limit(out, args.faces)
    if args.max_bytes is not None and len(data) > max(args.max_bytes, base_end(data)):
        raise FormatError("max_bytes %d: the stream sent %d bytes" % (args.max_bytes, len(data)))
    if args.rate:
        if not 0 < s.hello.get("rate", 0) <= args.rate:
            raise FormatError("hello rate %r, asked for %d" % (s.hello.get("rate"), args.rate))
        took, budget = s.t_last - s.t_hello, len(data) / s.hello["rate"]
        if took < 0.9 * budget - 0.02:
            raise FormatError("rate %d: %d bytes in %.3f s" % (s.hello["rate"], len(data), took))
    return out


def cmd_stream(args):
    t0 = time.monotonic()
    if args.send:
        return send_and_check(args)
    limits = {"max_faces": args.faces, "max_bytes": args.max_bytes}
    given = {k: v for k, v in limits.items() if v is not None}
    hooks = StreamHooks(args)
    query = dict({} if args.limit_message else given, rate=args.rate,
                 keep_open=1 if args.again else None)
    ws = WebSocket(with_query(args.url, query))
    reports = []
    try:
        for k in range(args.again + 1):
            if k:
                msg = dict(type="stream", **({} if args.limit_message else given))
                if args.rate is not None:
                    msg["rate"] = args.rate
                ws.send_json(msg)
            s = read_stream(ws, hooks.on_frame, hooks.on_hello)
            if s.end is not None and not args.again:
                wait_close(ws, s)
            out = verify_stream(s, args, stopped=hooks.stopped is not None)
            hooks.check(s)
            reports.append({"bytes": len(s.data), "frames": len(s.frames),
                            "reason": s.end["reason"], "next_batch": s.end["next_batch"],
                            "faces": len(out.mesh.faces), "checksum_ok": out.complete,
                            "seconds": round(s.t_last - s.t_hello, 3),
                            "paused_frames": hooks.paused, "frames_after_stop": hooks.after_stop})
            print("stream %d: %d bytes in %d frames, %.2f s, end %s"
                  % (k + 1, len(s.data), len(s.frames), s.t_last - s.t_hello,
                     s.end.get("reason")))
            hooks.reset()
        if args.again:
            ws.close(1000)  # the server answers the close and drops the connection (6.7)
            opcode, payload = ws.next_message()
            if opcode != 8 or close_frame(payload)[0] != 1000:
                raise FormatError("keep_open: our close answered with opcode %d %r"
                                  % (opcode, payload))
    finally:
        ws.sock.close()
    data = bytes(s.data)
    if len(set((r["bytes"], r["faces"]) for r in reports)) > 1 and \
            not (args.stop_after or args.pause_after):
        raise FormatError("streams on one connection differ: %r" % reports)
    print("stream: %d bytes in %d frames, %.2f s, end %s"
          % (len(data), len(s.frames), time.monotonic() - t0, s.end.get("reason")))
    if args.resume and not out.complete:
        out, data = resume(args.url, data, out)
    out.streams = reports
    return finish(out, args)


class StreamHooks:
    """--stop-after and --pause-after: control messages sent while a stream runs (6.4)."""

    def __init__(self, args):
        self.args = args
        self.reset()

    def reset(self):
        self.stopped = None   # frames received when `stop` was sent
        self.paused = None    # frames received during the pause
        self.after_stop = None

    def on_hello(self, ws, s):
        if self.args.limit_message:
            given = {k: v for k, v in (("max_faces", self.args.faces),
                                       ("max_bytes", self.args.max_bytes)) if v is not None}
            if given:
                ws.send_json(dict(type="limit", **given))

    def on_frame(self, ws, s):
        n = len(s.frames)
        if self.args.stop_after and n == self.args.stop_after:
            ws.send_json({"type": "stop"})
            self.stopped = n
        if self.args.pause_after and n == self.args.pause_after:
            ws.send_json({"type": "pause"})
            deadline, self.paused = time.monotonic() + self.args.pause_for, 0
            while True:
                m = ws.next_message(max(0.0, deadline - time.monotonic()))
                if m is None:
                    break
                if m[0] != 2:
                    raise FormatError("paused stream: got opcode %d %r" % m)
                add_frame(s, m[1])
                self.paused += 1
            ws.send_json({"type": "resume"})

    def check(self, s):
        if self.stopped is not None:
            # "the server ends the stream after the frame in progress" (6.4)
            self.after_stop = len(s.frames) - self.stopped
            if self.after_stop > 1:
                raise FormatError("stop: %d frames after it" % self.after_stop)
        if self.paused is not None and self.paused > 1:
            # "sends nothing more until resume (the frame being written completes)"
            raise FormatError("pause: %d frames during %.2f s of pause"
                              % (self.paused, self.args.pause_for))


def send_and_check(args):
    """--send KIND: a message of 6.5 right after hello; the server closes with the code the
    document gives (or, for an allowed message, streams on as usual)."""
    _, _, code = SEND_KINDS[args.send]
    ws = WebSocket(with_query(args.url, {"rate": args.rate}))
    try:
        s = read_stream(ws, on_hello=lambda ws, s: send_kind(ws, args.send))
        if s.end is not None:
            if code is not None:
                # an end may come first only if the stream finished before the message arrived
                raise FormatError("%s: stream ended %r, expected close %d"
                                  % (args.send, s.end.get("reason"), code))
            wait_close(ws, s)
    finally:
        ws.sock.close()
    if code is None:
        out = verify_stream(s, args)
        print("%s: stream verified, end %s" % (args.send, s.end.get("reason")))
        return finish(out, args)
    got, reason = s.close if s.close else (None, "")
    if got != code:
        raise FormatError("%s: server closed with %s %r, PROTOCOL.md 6.5 says %d"
                          % (args.send, got, reason, code))
    if not reason and code != 1009:  # 6.5: a reason text (1009 comes from the WebSocket layer)
        raise FormatError("%s: close %d without a reason text" % (args.send, got))
    if args.send == "stream" and reason != STREAM_NEEDS_KEEP_OPEN:
        raise FormatError("stream without keep_open: close reason %r, 6.7 says %r"
                          % (reason, STREAM_NEEDS_KEEP_OPEN))
    check_frames(bytes(s.data), s.frames)
    print("%s: closed with %d %s after %d bytes" % (args.send, got, reason or "(no reason)",
                                                      len(s.data)))
    if args.json:
        print(json.dumps({"close": got, "reason": reason, "bytes": len(s.data)}))
    return 0


def resume(url, data, out):
    """Resumes a partial stream (6.3): from_batch=K&checksum=C, bytes appended to the old."""
    k = len(out.batches)
    query = "from_batch=%d&checksum=%08x" % (k, out.head["finest_checksum"])
    more, hello, end, close_code, frames = stream_bytes(
        url + ("&" if "?" in url else "?") + query)
    check_session(more, hello, end, close_code, frames, k)
    data += more
    out = decode_stream(data)
    check_hello(out, hello, end, len(data))
    if end.get("batches_sent") != len(out.batches) - k:
        raise FormatError("resumed end batches_sent differs from the batches received")
    print("resume: from batch %d, %d bytes in %d frames, end %s"
          % (k, len(more), len(frames), end.get("reason")))
    return out, data


def check_faces_limit(out, n):
    """max_faces=N: the stream stops after the first batch with faces_after >= N (6.1)."""
    faces = [b["faces_after"] for b in out.batches]
    if faces[-1] < n and not out.complete:
        raise FormatError("stream stopped at %d faces, before max_faces %d" % (faces[-1], n))
    if len(faces) > 1 and faces[-2] >= n:
        raise FormatError("stream went past the first batch with >= %d faces" % n)


# ---------------------------------------------------------------------------------------------
# HTTP delivery (6.6)

def http_get(netloc, path, headers=None):
    """(status, headers with lower-case names, body) of GET path."""
    conn = http.client.HTTPConnection(netloc, timeout=30)
    try:
        conn.request("GET", path, headers=headers or {})
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()


def http_json(netloc, path):
    status, headers, body = http_get(netloc, path)
    if status != 200:
        raise FormatError("GET %s: HTTP %d %s" % (path, status, body[:200]))
    if not headers.get("content-type", "").startswith("application/json"):
        raise FormatError("GET %s: Content-Type %r" % (path, headers.get("content-type")))
    return json.loads(body.decode("utf-8"))


def check_model_entry(entry, out, data, etag, where):
    """The fields 6.6 gives a model in the list and the detail, against the decoded file."""
    h = out.head
    expected = {"id": entry.get("id"), "bytes": len(data), "batches": h["batch_count"],
                "finest_checksum": "%08x" % h["finest_checksum"],
                "base_vertices": h["base_vertices"], "base_faces": h["base_faces"],
                "full_vertices": h["full_vertices"], "full_faces": h["full_faces"],
                "vsplits": h["vsplit_count"], "base_bytes": base_end(data), "etag": etag}
    for k, v in expected.items():
        if entry.get(k) != v:
            raise FormatError("%s: %s is %r, the file says %r" % (where, k, entry.get(k), v))


def rate_distortion(out, data):
    """The rate-distortion table 6.6 describes, computed from the decoded file: one row for
    the base mesh and one per batch."""
    h, ends = out.head, chunk_ends(data)
    vspl_ends = [end for end, start in zip(ends[1:], ends) if data[start:start + 4] == b"VSPL"]
    rows = [{"batches": 0, "bytes": base_end(data), "vertices": h["base_vertices"],
             "faces": h["base_faces"], "error": f32_from_bits(h["base_error_model_bits"]),
             "error_quadric": f32_from_bits(h["base_error_bits"])}]
    for k, (b, end) in enumerate(zip(out.batches, vspl_ends)):
        rows.append({"batches": k + 1, "bytes": end, "vertices": b["vertices_after"],
                     "faces": b["faces_after"], "error": b["error_model_after"],
                     "error_quadric": b["error_after"]})
    return rows


def cmd_http(args):
    """GET /v1/models, /v1/models/{id} and /v1/models/{id}.pm (whole, If-None-Match, and a
    Range ending on a batch boundary), checked against each other and the decoded file."""
    u = urllib.parse.urlsplit(args.url)
    model = u.path.rstrip("/").rsplit("/", 1)[-1]
    if u.scheme != "http" or not u.path.startswith("/v1/models/"):
        raise FormatError("expected http://HOST:PORT/v1/models/ID")
    pm_path = "/v1/models/%s.pm" % model
    status, headers, data = http_get(u.netloc, pm_path)
    if status != 200:
        raise FormatError("GET %s: HTTP %d" % (pm_path, status))
    etag = headers.get("etag")
    if not etag or headers.get("content-length") != str(len(data)):
        raise FormatError("GET %s: ETag %r, Content-Length %r" % (pm_path, etag,
                                                                headers.get("content-length")))
    out = decode_stream(data)
    if not out.complete or not verify_checksum(out):
        raise FormatError("GET %s: not a complete stream" % pm_path)
    listing = http_json(u.netloc, "/v1/models")
    entries = [m for m in listing.get("models", []) if m.get("id") == model]
    if len(entries) != 1:
        raise FormatError("/v1/models lists %s %d times" % (model, len(entries)))
    check_model_entry(entries[0], out, data, etag, "/v1/models")
    detail = http_json(u.netloc, u.path)
    check_model_entry(detail, out, data, etag, u.path)
    if detail.get("version") != "%d.%d" % (out.head["version_major"], out.head["version_minor"]):
        raise FormatError("%s: version %r" % (u.path, detail.get("version")))
    table, expected = detail.get("rate_distortion"), rate_distortion(out, data)
    if table != expected:
        raise FormatError("%s: rate_distortion differs from the file\nserver %r\nfile   %r"
                          % (u.path, table, expected))
    print("http: %s and %s agree with %s (%d rows)" % ("/v1/models", u.path, pm_path,
                                                      len(table)))
    status, headers, body = http_get(u.netloc, pm_path, {"If-None-Match": etag})
    if status != 304 or body:
        raise FormatError("If-None-Match %s: HTTP %d, %d bytes" % (etag, status, len(body)))
    k = out.head["batch_count"] // 2 if args.batches is None else args.batches
    end = table[k]["bytes"]
    status, headers, part = http_get(u.netloc, pm_path, {"Range": "bytes=0-%d" % (end - 1)})
    content_range = "bytes 0-%d/%d" % (end - 1, len(data))
    if status != 206 or headers.get("content-range") != content_range or len(part) != end:
        raise FormatError("Range bytes=0-%d: HTTP %d, Content-Range %r, %d bytes"
                          % (end - 1, status, headers.get("content-range"), len(part)))
    partial = decode_stream(part)
    if partial.complete or len(partial.batches) != k or \
            len(partial.mesh.faces) != table[k]["faces"]:
        raise FormatError("Range to batch %d: decoded %d batches, %d faces"
                          % (k, len(partial.batches), len(partial.mesh.faces)))
    status, headers, rest = http_get(u.netloc, pm_path, {"Range": "bytes=%d-" % end})
    if status != 206 or part + rest != data:
        raise FormatError("Range bytes=%d-: HTTP %d, %d bytes" % (end, status, len(rest)))
    print("http: If-None-Match 304; Range to batch %d: %d bytes, %d faces, partial; the rest "
          "completes it" % (k, len(part), len(partial.mesh.faces)))
    out.frames = []
    return finish(out, args)


# ---------------------------------------------------------------------------------------------

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    dec = sub.add_parser("decode", help="decode and verify a .pm file")
    dec.add_argument("file")
    st = sub.add_parser("stream", help="stream a model over WebSocket and verify it")
    st.add_argument("url")
    st.add_argument("--rate", type=int, help="ask the server for at most R bytes/s")
    st.add_argument("--limit-message", action="store_true",
                    help="send --faces as a `limit` message after hello, not in the query")
    st.add_argument("--resume", action="store_true",
                    help="after a partial stream, resume it to the end (from_batch, 6.3)")
    st.add_argument("--max-bytes", type=int, help="ask for max_bytes=B (query or --limit-message)")
    st.add_argument("--again", type=int, default=0, metavar="N",
                    help="keep_open=1 and N `stream` messages: N+1 streams on one connection "
                         "(6.7), each with the same limits and rate")
    st.add_argument("--stop-after", type=int, metavar="F", help="send `stop` after F frames")
    st.add_argument("--pause-after", type=int, metavar="F",
                    help="send `pause` after F frames, then `resume` after --pause-for")
    st.add_argument("--pause-for", type=float, default=0.5, metavar="S",
                    help="seconds of pause (default 0.5)")
    st.add_argument("--send", choices=sorted(SEND_KINDS),
                    help="send a bad (or a largest allowed) message after hello and check the "
                         "close code of 6.5")
    ht = sub.add_parser("http", help="check the HTTP endpoints of a model (6.6)")
    ht.add_argument("url", help="http://HOST:PORT/v1/models/ID")
    ht.add_argument("--batches", type=int, metavar="K",
                    help="Range request to the end of batch K (default: half the batches)")
    ht.add_argument("--json", action="store_true", help="also print a JSON line")
    ht.set_defaults(dump=None)
    for p in (dec, st):
        p.add_argument("--faces", type=int, help="stop at N faces (batch boundary)")
        p.add_argument("--dump", help="write the decoded mesh as text")
        p.add_argument("--json", action="store_true", help="also print a JSON line")
    args = parser.parse_args(argv)
    try:
        return {"decode": cmd_decode, "stream": cmd_stream, "http": cmd_http}[args.command](args)
    except FormatError as e:
        print("pm_reference: error: %s" % e, file=sys.stderr)
        return 1
    except OSError as e:
        print("pm_reference: error: %s" % e, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
