"""The HTTP endpoints of PROTOCOL.md 6.6: `pm_reference.py http`.

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import http.client
import json
import urllib.parse

from pm_decode import decode_stream, finish, verify_checksum
from pm_format import FormatError, f32_from_bits
from pm_session import ENCODING_MINOR, base_end, chunk_ends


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
    # With --format 1.M, both routes describe the stream a client of 1.M gets (6.6).
    query = "?format=%s" % args.format if args.format else ""
    pm_path = "/v1/models/%s.pm%s" % (model, query)
    detail_path = u.path + query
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
    if args.format:
        minor = int(args.format.split(".")[1])
        newer = [b["encoding"] for b in out.batches if ENCODING_MINOR.get(b["encoding"], 99) > minor]
        if newer:
            raise FormatError("GET %s: VSPL encoding %d is newer than %s" % (pm_path, newer[0],
                                                                          args.format))
    else:  # the list describes the model as it is
        listing = http_json(u.netloc, "/v1/models")
        entries = [m for m in listing.get("models", []) if m.get("id") == model]
        if len(entries) != 1:
            raise FormatError("/v1/models lists %s %d times" % (model, len(entries)))
        check_model_entry(entries[0], out, data, etag, "/v1/models")
    detail = http_json(u.netloc, detail_path)
    check_model_entry(detail, out, data, etag, detail_path)
    if detail.get("version") != "%d.%d" % (out.head["version_major"], out.head["version_minor"]):
        raise FormatError("%s: version %r" % (detail_path, detail.get("version")))
    if detail.get("file") != pm_path or detail.get("stream") != "/v1/stream/%s%s" % (model, query):
        raise FormatError("%s: file %r, stream %r" % (detail_path, detail.get("file"),
                                                     detail.get("stream")))
    table, expected = detail.get("rate_distortion"), rate_distortion(out, data)
    if table != expected:
        raise FormatError("%s: rate_distortion differs from the file\nserver %r\nfile   %r"
                          % (detail_path, table, expected))
    print("http: %s agrees with %s (%d rows)" % (detail_path if args.format else
                                                "/v1/models and " + detail_path, pm_path,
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
