"""The `.pm` container: CRC-32C, chunks, `HEAD` and `BASE` (PROTOCOL.md 2, 3.1, 3.2).

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import os
import struct
import subprocess
import tempfile


SIGNATURE = b"\x89PMS\r\n\x1a\n"
ABSENT = 0xFFFFFFFF
DECODER_VERSION = (1, 5)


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
