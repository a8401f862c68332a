#!/usr/bin/env python3
"""Conformance tests: scripts/pm_reference.py (PROTOCOL.md alone) against the C++ tools.

Usage: reference_decoder_test.py CASE --build EXE --client EXE --server EXE --sample PLY
CASE is one of: sample, partial, corrupt, corpus, stream, controls. Each builds .pm files
with the real pmstream-build, decodes them with the reference decoder and compares with
pmstream-client (or streams them from, or fetches them over HTTP of, a real pmstream-server). Exit 0 pass, 1 fail, 77 skipped (corpus
without PMSTREAM_TEST_MESHES).
"""

import argparse
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request

from server_process import Failure, start_server, stop_server

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE = os.path.join(HERE, "..", "..", "scripts", "pm_reference.py")
SKIP = 77

# pmstream-build options that change the coded bytes (`pmstream-build --help`).
BUILD_VARIANTS = [
    [],
    ["--lattice", "4", "--base-encoding", "raw"],
    ["--lattice", "6", "--base-faces", "400", "--metric", "average"],
    ["--mode", "segment", "--bits", "8"],
    ["--mode", "half", "--vsplit-encoding", "raw"],
    ["--bits", "24", "--fast"],
]



def run(cmd, expect=0, timeout=120):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout)
    if expect is not None and r.returncode != expect:
        raise Failure("%s exited %d (expected %d)\nstdout: %s\nstderr: %s"
                      % (" ".join(cmd), r.returncode, expect, r.stdout.decode(errors="replace"),
                         r.stderr.decode(errors="replace")))
    return r


def reference(*args, expect=0):
    return run([sys.executable, REFERENCE, *args], expect=expect)


def build_pm(tools, mesh, out, options):
    run([tools.build, mesh, "-o", out, "--quiet", *options])
    return out


def client_info(tools, pm):
    return json.loads(run([tools.client, "info", pm, "--json"]).stdout)


def info_batches(info):
    """(vertices, faces, error, error_model) after each batch, from `info --json` (its
    `lods` table, without the base-mesh row)."""
    return [(row["vertices"], row["faces"], row["error"], row["error_model"])
            for row in info["lods"] if row["batch"] != "base"]


def reference_decode(pm, *extra):
    r = reference("decode", pm, "--json", *extra)
    lines = r.stdout.decode().splitlines()
    if not any("checksum ok" in line for line in lines) and "--faces" not in extra:
        raise Failure("reference decode of %s did not say checksum ok: %s" % (pm, lines))
    return json.loads(lines[-1])


def check_full(tools, pm):
    """Reference decode verifies the checksum and agrees with info's batch table."""
    got = reference_decode(pm)
    if not got["checksum_ok"] or not got["complete"]:
        raise Failure("%s: reference decoder: not complete / checksum not ok" % pm)
    ref = [(b["vertices_after"], b["faces_after"], b["error_after"], b["error_model_after"])
           for b in got["batches"]]
    cxx = info_batches(client_info(tools, pm))
    if ref != cxx:
        raise Failure("%s: batch table differs\nreference %s\nclient    %s" % (pm, ref, cxx))
    return got


def read_dump(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            w = line.split()
            if w and w[0] == "v":
                verts.append([float(x) for x in w[4:7]])
            elif w and w[0] == "f":
                faces.append([int(x) for x in w[1:4]])
    return verts, faces


def read_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            w = line.split()
            if w and w[0] == "v":
                verts.append([float(x) for x in w[1:4]])
            elif w and w[0] == "f":
                faces.append([int(x.split("/")[0]) - 1 for x in w[1:4]])
    return verts, faces


def compare_meshes(ref, cxx, tolerance, what):
    (rv, rf), (cv, cf) = ref, cxx
    if len(rv) != len(cv) or len(rf) != len(cf):
        raise Failure("%s: reference %d vertices %d faces, client %d vertices %d faces"
                      % (what, len(rv), len(rf), len(cv), len(cf)))
    for i, (a, b) in enumerate(zip(rv, cv)):
        if any(abs(x - y) > tolerance for x, y in zip(a, b)):
            raise Failure("%s: vertex %d reference %r client %r" % (what, i, a, b))
    for i, (a, b) in enumerate(zip(rf, cf)):
        if a != b:
            raise Failure("%s: face %d reference %r client %r" % (what, i, a, b))


# ---------------------------------------------------------------------------------------------

# The bundled sample with its VSPL batches re-encoded as raw, 1, 2, raw, 2, 1, 2 (made once
# with pmstream's VsplitEncoder::set_encoding; pmstream-build writes only encodings 0, 2 and 3):
# encoding 1 and every switch between encodings, whose models carry over (PROTOCOL.md 3.6.3).
# (Stored as .pm.bin: the repository ignores *.pm files.)
MIXED_FIXTURE = os.path.join(HERE, "reference_mixed_encodings.pm.bin")


def case_sample(tools, tmp):
    """Every build variant of the bundled sample decodes, checksum ok, same batch table; so
    does the mixed-encoding fixture."""
    for k, options in enumerate(BUILD_VARIANTS):
        pm = build_pm(tools, tools.sample, os.path.join(tmp, "v%d.pm" % k), options)
        check_full(tools, pm)
        print("ok  sample %s" % (" ".join(options) or "(default)"))
    mixed = os.path.join(tmp, "mixed.pm")
    shutil.copyfile(MIXED_FIXTURE, mixed)
    run([tools.client, "decode", mixed, "-o", os.path.join(tmp, "mixed.ply")])
    got = check_full(tools, mixed)
    encodings = [b["encoding"] for b in got["batches"]]
    if encodings != [0, 1, 2, 0, 2, 1, 2]:
        raise Failure("mixed fixture has encodings %r" % encodings)
    print("ok  mixed encodings %r" % encodings)


def case_partial(tools, tmp):
    """--faces N at batch boundaries and between them: the dump equals the client's LOD."""
    for options in ([], ["--lattice", "4", "--base-encoding", "raw"]):
        pm = build_pm(tools, tools.sample, os.path.join(tmp, "p.pm"), options)
        head = client_info(tools, pm)
        faces = [row[1] for row in info_batches(head)]
        step = pm_step(pm)
        for n in (faces[len(faces) // 2], faces[1] + 1, faces[0]):
            dump = os.path.join(tmp, "p.txt")
            got = reference_decode(pm, "--faces", str(n), "--dump", dump)
            boundary = max(f for f in faces if f <= n) if min(faces) <= n else None
            obj = os.path.join(tmp, "p.obj")
            cxx_n = boundary if boundary is not None else n
            run([tools.client, "decode", pm, "--faces", str(cxx_n), "-o", obj])
            compare_meshes(read_dump(dump), read_obj(obj), step * 0.25,
                           "%s --faces %d" % (" ".join(options), n))
            if got["faces"] > n:
                raise Failure("--faces %d gave %d faces" % (n, got["faces"]))
            print("ok  partial %s --faces %d: %d faces" % (" ".join(options), n, got["faces"]))


def pm_step(pm):
    with open(pm, "rb") as f:
        data = f.read(8 + 8 + 80)
    return struct.unpack_from("<d", data, 16 + 36)[0]


def chunks(data):
    pos, out = 8, []
    while pos < len(data):
        length = struct.unpack_from("<I", data, pos + 4)[0]
        out.append((data[pos:pos + 4].decode(), pos, length))
        pos += 12 + length
    return out


def case_corrupt(tools, tmp):
    """A flipped byte in a VSPL payload (with and without a fixed CRC) and truncated copies
    are refused by the reference decoder, like by the client."""
    sys.path.insert(0, os.path.dirname(REFERENCE))
    sys.dont_write_bytecode = True  # no __pycache__ in the source tree
    import pm_reference
    pm = build_pm(tools, tools.sample, os.path.join(tmp, "c.pm"), [])
    data = open(pm, "rb").read()
    vspl = [(pos, length) for t, pos, length in chunks(data) if t == "VSPL"]
    pos, length = vspl[len(vspl) // 2]
    bad = []
    flipped = bytearray(data)
    flipped[pos + 8 + 28 + length // 2] ^= 0x10
    bad.append(("flipped VSPL byte", bytes(flipped)))
    recrc = bytearray(flipped)
    struct.pack_into("<I", recrc, pos + 8 + length,
                     pm_reference.crc32c(bytes(recrc[pos:pos + 8 + length])))
    bad.append(("flipped VSPL byte, CRC fixed", bytes(recrc)))
    bad.append(("truncated inside a VSPL", data[:pos + 8 + length // 2]))
    bad.append(("truncated inside the signature", data[:5]))
    bad.append(("truncated before BASE", data[:8 + 92]))
    bad.append(("byte after DONE", data + b"\0"))
    for what, blob in bad:
        path = os.path.join(tmp, "bad.pm")
        with open(path, "wb") as f:
            f.write(blob)
        r = reference("decode", path, expect=None)
        if r.returncode == 0:
            raise Failure("reference decoder accepted: %s" % what)
        cxx = run([tools.client, "decode", path, "-o", os.path.join(tmp, "bad.ply")], expect=None)
        if cxx.returncode == 0:
            raise Failure("pmstream-client accepted: %s (test assumption broken)" % what)
        print("ok  refused %s: %s" % (what, r.stderr.decode().strip()))
    # A cut on a chunk boundary after a VSPL is a valid partial stream for both.
    cut = data[:pos + 12 + length]
    path = os.path.join(tmp, "cut.pm")
    with open(path, "wb") as f:
        f.write(cut)
    r = reference("decode", path, "--json")
    got = json.loads(r.stdout.decode().splitlines()[-1])
    if got["complete"] or got["checksum_ok"] or b"partial" not in r.stderr:
        raise Failure("cut stream not reported as partial: %s %s" % (r.stdout, r.stderr))
    print("ok  cut on a chunk boundary decodes as a partial stream")


def case_corpus(tools, tmp):
    """fandisk and bunny from PMSTREAM_TEST_MESHES, default and --lattice 4."""
    corpus = os.environ.get("PMSTREAM_TEST_MESHES")
    if not corpus:
        print("PMSTREAM_TEST_MESHES not set: skipped")
        return SKIP
    cases = [("fandisk.ply", []), ("fandisk.ply", ["--lattice", "4"]), ("bunny.ply", [])]
    for name, options in cases:
        mesh = os.path.join(corpus, name)
        if not os.path.exists(mesh):
            raise Failure("%s missing from PMSTREAM_TEST_MESHES" % name)
        t0 = time.monotonic()
        pm = build_pm(tools, mesh, os.path.join(tmp, "corpus.pm"), options)
        got = check_full(tools, pm)
        print("ok  %s %s: %d batches in %.1f s" % (name, " ".join(options),
                                                   len(got["batches"]), time.monotonic() - t0))
    return 0


def check_server_frames(pm, frames):
    """pmstream's server: signature + HEAD + BASE in the first frame, DONE with the last
    batch (PROTOCOL.md 6)."""
    data = open(pm, "rb").read()
    c = chunks(data)
    first = c[1][1] + 12 + c[1][2]
    last_vspl = c[-2][1]
    if frames[0] != first:
        raise Failure("first frame is %d bytes, signature + HEAD + BASE are %d" % (frames[0],
                                                                               first))
    if len(frames) > 1 and sum(frames[:-1]) > last_vspl:
        raise Failure("DONE is not in the frame of the last batch: frames %r" % frames)


def case_stream(tools, tmp):
    """The reference WebSocket client against a real pmstream-server on loopback."""
    models = os.path.join(tmp, "models")
    os.makedirs(models)
    pm = build_pm(tools, tools.sample, os.path.join(models, "sample.pm"), [])
    build_pm(tools, tools.sample, os.path.join(models, "sample-l4.pm"), ["--lattice", "4"])
    with open(os.path.join(models, "broken.ply"), "w") as f:  # a mesh the server cannot build
        f.write("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n3\n")
    batches = info_batches(client_info(tools, pm))
    faces = [row[1] for row in batches]
    proc, port = start_server(tools, models, os.path.join(tmp, "server.log"))
    try:
        for model in ("sample", "sample-l4"):
            url = "ws://127.0.0.1:%d/v1/stream/%s" % (port, model)
            r = reference("stream", url, "--json")
            got = json.loads(r.stdout.decode().splitlines()[-1])
            if not got["checksum_ok"] or not got["complete"]:
                raise Failure("full stream of %s not verified: %s" % (model, r.stdout))
            check_server_frames(os.path.join(models, model + ".pm"), got["frames"])
            print("ok  stream %s: %s" % (model, r.stdout.decode().splitlines()[1]))
        # format=1.M (6.1): the model rewritten in the encodings of 1.M, the same mesh.
        url = "ws://127.0.0.1:%d/v1/stream/sample" % port
        for fmt in ("1.0", "1.2", "1.4"):
            r = reference("stream", url, "--format", fmt, "--resume", "--json")
            got = json.loads(r.stdout.decode().splitlines()[-1])
            if not got["checksum_ok"] or not got["complete"]:
                raise Failure("stream in format %s not verified: %s" % (fmt, r.stdout))
            print("ok  stream format %s: %s" % (fmt, r.stdout.decode().splitlines()[1]))
        # Stop after the first batch with at least N faces (N between two batch boundaries).
        n = faces[2] + 1
        url = "ws://127.0.0.1:%d/v1/stream/sample" % port
        dump = os.path.join(tmp, "s.txt")
        r = reference("stream", url, "--faces", str(n), "--json", "--dump", dump)
        got = json.loads(r.stdout.decode().splitlines()[-1])
        if got["complete"] or got["faces"] != faces[3]:
            raise Failure("stream --faces %d ended at %d faces, expected %d"
                          % (n, got["faces"], faces[3]))
        obj = os.path.join(tmp, "s.obj")
        run([tools.client, "decode", pm, "--faces", str(faces[3]), "-o", obj])
        compare_meshes(read_dump(dump), read_obj(obj), pm_step(pm) * 0.25,
                       "stream --faces %d" % n)
        print("ok  stream --faces %d: %d faces" % (n, got["faces"]))
        # The same limit as a `limit` message after hello (6.4), on a capped stream so that
        # it arrives before the batch that meets it is sent.
        r = reference("stream", url, "--faces", str(n), "--limit-message", "--rate", "10000",
                      "--json")
        got = json.loads(r.stdout.decode().splitlines()[-1])
        if got["complete"] or got["faces"] != faces[3]:
            raise Failure("limit message max_faces %d: ended at %d faces, expected %d"
                          % (n, got["faces"], faces[3]))
        print("ok  limit message max_faces %d: %d faces" % (n, got["faces"]))
        # rate=R: a stream of S bytes takes at least S / R seconds (6.4).
        size, rate = os.path.getsize(pm), 60000
        t0 = time.monotonic()
        reference("stream", url, "--rate", str(rate))
        took = time.monotonic() - t0
        if took < 0.9 * size / rate:
            raise Failure("rate %d: %d bytes in %.2f s" % (rate, size, took))
        print("ok  rate %d: %d bytes in %.2f s" % (rate, size, took))
        # Resume (6.3): the limited stream, then from_batch=K&checksum=C to the end.
        r = reference("stream", url, "--faces", str(n), "--resume", "--json")
        got = json.loads(r.stdout.decode().splitlines()[-1])
        if not got["complete"] or not got["checksum_ok"] or b"resume: from batch 4" not in r.stdout:
            raise Failure("resume after --faces %d not verified: %s" % (n, r.stdout))
        print("ok  resume from batch 4: checksum ok")
        # A refused stream is reported as the HTTP status.
        r = reference("stream", "ws://127.0.0.1:%d/v1/stream/nosuchmodel" % port, expect=1)
        if b"404" not in r.stderr:
            raise Failure("unknown model not reported as 404: %s" % r.stderr)
        print("ok  unknown model refused: %s" % r.stderr.decode().strip())
        # A mesh file that cannot be built is refused like an unknown model (6.1).
        r = reference("stream", "ws://127.0.0.1:%d/v1/stream/broken" % port, expect=1)
        if b"HTTP 404" not in r.stderr or b"could not be built" not in r.stderr:
            raise Failure("a mesh that cannot be built: %s" % r.stderr)
        print("ok  mesh that cannot be built refused: %s" % r.stderr.decode().strip())
        stream_max_error(url, batches)
        stream_rate_message(url)
    finally:
        stop_server(proc)
    # --frame-bytes 0: one chunk a frame, DONE with the last batch (PROTOCOL.md 6).
    proc, port = start_server(tools, models, os.path.join(tmp, "server0.log"),
                              "--frame-bytes", "0")
    try:
        r = reference("stream", "ws://127.0.0.1:%d/v1/stream/sample" % port, "--json")
        got = json.loads(r.stdout.decode().splitlines()[-1])
        sizes = [12 + length for _, _, length in chunks(open(pm, "rb").read())]
        expected = [8 + sizes[0]] + sizes[1:-2] + [sizes[-2] + sizes[-1]]
        if not got["checksum_ok"] or got["frames"] != expected:
            raise Failure("--frame-bytes 0: frames %r, expected %r" % (got["frames"], expected))
        print("ok  stream with --frame-bytes 0: %d frames" % len(got["frames"]))
    finally:
        stop_server(proc)


def stream_max_error(url, batches):
    """max_error=E (6.1): the stream stops after the first batch whose error_model_after is at
    most E, in the query and in a `limit` message (6.4)."""
    errors = [row[3] for row in batches]
    cases = [((errors[2] + errors[3]) / 2, [], 4),   # between two batches: the later one
             (errors[2], [], 3),                      # equal: "at most E"
             (1.0, [], 1),                            # above the base mesh's: one batch
             (0.0, [], len(errors)),                  # the finest batch: the whole stream
             (5e-05, [], len(errors)),                # sent as "5e-05": an exponent (6.1)
             ((errors[4] + errors[5]) / 2, ["--limit-message", "--rate", "10000"], 6)]
    for e, options, k in cases:
        got, _ = stream_json(url, "--max-error", repr(e), *options)
        s = got["streams"][0]
        reason = "complete" if k == len(errors) else "limit"
        if len(got["batches"]) != k or s["reason"] != reason or \
                got["batches"][-1]["error_model_after"] != errors[k - 1]:
            raise Failure("max_error %r %s: %d batches, end %s; expected %d batches, %s"
                          % (e, " ".join(options), len(got["batches"]), s["reason"], k, reason))
        print("ok  max_error %r%s: %d batch(es) (error %r), end %s"
              % (e, " in a limit message" if options else "", k, errors[k - 1], s["reason"]))
    # A sign is not allowed (6.1); an exponent is (the 5e-05 case above).
    r = reference("stream", url + "?max_error=-5e-2", expect=1)
    if b"HTTP 400" not in r.stderr:
        raise Failure("max_error=-5e-2 not refused with 400: %s" % r.stderr)
    print("ok  max_error=-5e-2 refused: %s" % r.stderr.decode().strip())


def stream_rate_message(url):
    """A `rate` message mid-stream sets the cap "from now on" (6.4): lowered, the rest of the
    stream is paced at the new cap (the reference checks bytes / R, leaving out the frame in
    progress and the one already paid for); raised to 0 (no cap), the rest comes at once."""
    old, new = 20000, 8000  # (frames of a tenth of a second at the old cap: many after it)
    got, _ = stream_json(url, "--rate", str(old), "--new-rate", str(new), "--new-rate-after", "2")
    change = got["streams"][0]["rate_change"]
    if not got["checksum_ok"] or change["frames_after"] < 4 or \
            change["seconds_after"] < 2 * change["bytes_after"] / old:
        raise Failure("rate %d then %d after 2 frames: %r (at %d the rest takes %.2f s)"
                      % (old, new, change, old, change["bytes_after"] / old))
    print("ok  rate %d, then a rate message %d after 2 frames: %d bytes in %.2f s after it"
          % (old, new, change["bytes_after"], change["seconds_after"]))
    old = 5000
    got, _ = stream_json(url, "--rate", str(old), "--new-rate", "0", "--new-rate-after", "1")
    change = got["streams"][0]["rate_change"]
    if not got["checksum_ok"] or change["seconds_after"] > 0.3 * change["bytes_after"] / old:
        raise Failure("rate %d then 0 after 1 frame: %r (at %d the rest takes %.2f s)"
                      % (old, change, old, change["bytes_after"] / old))
    print("ok  rate %d, then a rate message 0 (no cap) after 1 frame: %d bytes in %.2f s after "
          "it, not %.1f s" % (old, change["bytes_after"], change["seconds_after"],
                              change["bytes_after"] / old))


def stream_json(*args):
    """Runs `pm_reference.py stream ARGS --json`; returns (its JSON line, stdout)."""
    r = reference("stream", *args, "--json")
    lines = r.stdout.decode().splitlines()
    return json.loads(lines[-1]), r.stdout.decode()


def batch_ends(pm):
    """Byte offsets where BASE and every VSPL end (a batch boundary: row n after n batches)."""
    c = chunks(open(pm, "rb").read())
    return [pos + 12 + length for t, pos, length in c if t in ("BASE", "VSPL")]


def case_controls(tools, tmp):
    """PROTOCOL.md 6.4 to 6.7 against a real pmstream-server: more streams on one connection,
    stop, pause / resume, max_bytes, the client errors of 6.5 and the HTTP endpoints."""
    models = os.path.join(tmp, "models")
    os.makedirs(models)
    pm = build_pm(tools, tools.sample, os.path.join(models, "sample.pm"), [])
    info = client_info(tools, pm)
    faces = [row[1] for row in info_batches(info)]
    ends = batch_ends(pm)  # ends[0]: end of BASE, ends[k]: end of batch k
    size = os.path.getsize(pm)
    log = os.path.join(tmp, "server.log")
    proc, port = start_server(tools, models, log)
    url = "ws://127.0.0.1:%d/v1/stream/sample" % port
    try:
        controls_keep_open(url, faces, ends, size, port, log)
        controls_messages(tools, url, pm, faces, ends, size, tmp)
        controls_errors(url, proc)
        controls_http(port, info["header"]["base_faces"], faces)
    finally:
        stop_server(proc)
    # A server with a short idle timeout: restarts, pings, silent peers, then its shutdown.
    log = os.path.join(tmp, "server-idle.log")
    proc, port = start_server(tools, models, log, "--idle-timeout", "%gs" % IDLE_TIMEOUT)
    url = "ws://127.0.0.1:%d/v1/stream/sample" % port
    try:
        controls_restart(url, faces, ends)
        controls_idle(url)
        controls_shutdown(url, port, proc, size)
    finally:
        stop_server(proc)


def controls_keep_open(url, faces, ends, size, port, log):
    """6.7: keep_open=1, then `stream` messages: every stream delimited by its own hello and
    end, decoded and verified on its own, with the request's limits and rate each time."""
    got, _ = stream_json(url, "--again", "2")
    streams = got["streams"]
    if len(streams) != 3 or not all(s["checksum_ok"] and s["bytes"] == size for s in streams):
        raise Failure("keep_open, 3 full streams: %r" % streams)
    print("ok  keep_open: 3 full streams on one connection, each checksum ok")
    n, rate = faces[2] + 1, 40000
    got, _ = stream_json(url, "--again", "2", "--faces", str(n), "--rate", str(rate))
    streams = got["streams"]
    if len(streams) != 3 or any(s["faces"] != faces[3] or s["reason"] != "limit" or
                                s["seconds"] < 0.9 * s["bytes"] / rate - 0.02
                                for s in streams):
        raise Failure("keep_open with max_faces %d rate %d: %r" % (n, rate, streams))
    print("ok  keep_open: max_faces %d and rate %d per stream, 3 x %d faces in %s s"
          % (n, rate, faces[3], [s["seconds"] for s in streams]))
    # max_bytes counts this stream's bytes only: every stream ends at the same boundary.
    b = ends[4] + 1
    got, _ = stream_json(url, "--again", "1", "--max-bytes", str(b))
    if [s["bytes"] for s in got["streams"]] != [ends[4]] * 2:
        raise Failure("keep_open with max_bytes %d: %r, expected 2 x %d"
                      % (b, got["streams"], ends[4]))
    print("ok  keep_open: max_bytes %d per stream, 2 x %d bytes" % (b, ends[4]))
    # One event=session_end per stream (field stream: 1-based index), and the reused streams
    # are counted in pmstream_streams_reused_total (6.7): 2 + 2 + 1 so far.
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        metrics = urllib.request.urlopen("http://127.0.0.1:%d/metrics" % port).read().decode()
        m = re.search(r"^pmstream_streams_reused_total(?:\{[^}]*\})? (\d+)", metrics, re.M)
        indices = re.findall(r"event=session_end.* stream=(\d+)", open(log).read())
        if m and int(m.group(1)) == 5 and sorted(indices).count("3") == 2:
            break
        time.sleep(0.1)
    else:
        raise Failure("pmstream_streams_reused_total %s, session_end stream= %r"
                      % (m and m.group(1), indices))
    print("ok  keep_open: pmstream_streams_reused_total 5, one session_end per stream")


def controls_messages(tools, url, pm, faces, ends, size, tmp):
    """6.4: stop, pause / resume, and max_bytes in the query and in a `limit` message."""
    dump, obj = os.path.join(tmp, "c.txt"), os.path.join(tmp, "c.obj")
    # stop: end with `stopped` after the frame in progress; what arrived is a partial stream
    # of whole batches, the client's LOD at that batch boundary.
    # (Capped so that the next frame waits for credit, not written, when `stop` arrives. The
    # cap may split the opening chunks over two frames, so the third frame is the first that
    # surely holds a batch.)
    got, _ = stream_json(url, "--stop-after", "3", "--rate", "5000", "--dump", dump)
    s = got["streams"][0]
    k = len(got["batches"])
    if s["reason"] != "stopped" or got["complete"] or not 1 <= k < len(faces) or \
            got["faces"] != faces[k - 1] or s["bytes"] != ends[k]:
        raise Failure("stop after 3 frames: %r, %d batches" % (s, k))
    run([tools.client, "decode", pm, "--faces", str(got["faces"]), "-o", obj])
    compare_meshes(read_dump(dump), read_obj(obj), pm_step(pm) * 0.25, "stopped stream")
    print("ok  stop after 3 frames: end stopped, %d frame(s) after it, %d batches, %d faces = "
          "the client's LOD" % (s["frames_after_stop"], k, got["faces"]))
    # pause: nothing (but the frame being written) for 0.6 s, then resume to the end.
    pause, rate = 0.6, 12000
    got, _ = stream_json(url, "--pause-after", "2", "--pause-for", str(pause),
                         "--rate", str(rate))
    s = got["streams"][0]
    if not got["checksum_ok"] or s["frames"] <= 2 + s["paused_frames"] or \
            s["seconds"] < pause + 0.9 * size / rate - 0.05:
        raise Failure("pause / resume: %r" % s)
    print("ok  pause %.1f s after 2 frames: %d frame(s) during it, then resumed to the end "
          "in %.2f s, checksum ok" % (pause, s["paused_frames"], s["seconds"]))
    # max_bytes=B: stop before a chunk that would make the bytes exceed B; signature, HEAD
    # and BASE are always sent.
    for b in (ends[4], ends[4] + 1, ends[5] - 1, 50, size - 1, size):
        expected = max([e for e in ends if e <= b] or [ends[0]])
        if b >= size:
            expected = size
        got, _ = stream_json(url, "--max-bytes", str(b), "--dump", dump)
        s = got["streams"][0]
        batches = ends.index(expected) if expected in ends else len(faces)
        lod = faces[batches - 1] if batches else None
        if s["bytes"] != expected or (lod is not None and got["faces"] != lod) or \
                s["reason"] != ("complete" if expected == size else "limit"):
            raise Failure("max_bytes %d: %r, expected %d bytes" % (b, s, expected))
        if lod is not None and expected < size:
            run([tools.client, "decode", pm, "--faces", str(lod), "-o", obj])
            compare_meshes(read_dump(dump), read_obj(obj), pm_step(pm) * 0.25,
                           "max_bytes %d" % b)
        print("ok  max_bytes %d: %d bytes, end %s, %d faces" % (b, s["bytes"], s["reason"],
                                                               got["faces"]))
    b = ends[4] + 1
    got, _ = stream_json(url, "--max-bytes", str(b), "--limit-message", "--rate", "10000")
    if got["streams"][0]["bytes"] != ends[4] or got["streams"][0]["reason"] != "limit":
        raise Failure("limit message max_bytes %d: %r" % (b, got["streams"]))
    print("ok  limit message max_bytes %d: %d bytes" % (b, ends[4]))


def controls_errors(url, proc):
    """6.5: each bad message closes with its code (the reference checks code and reason);
    a 4096-byte message is allowed; the server then still serves a full stream."""
    kinds = ["unknown-type", "bad-json", "no-type", "wrong-field", "binary", "oversized",
             "max-size", "stream"]
    for kind in kinds:
        r = reference("stream", url, "--send", kind, "--rate", "20000")
        print("ok  %s" % r.stdout.decode().splitlines()[0])
    if proc.poll() is not None:
        raise Failure("pmstream-server exited after the bad messages")
    got, _ = stream_json(url)
    if not got["checksum_ok"]:
        raise Failure("full stream after the bad messages not verified")
    print("ok  full stream after the bad messages: checksum ok")


IDLE_TIMEOUT = 1.0  # seconds: the server pings at half of it (6.5)


def controls_restart(url, faces, ends):
    """6.7: a `stream` message while a stream runs on a keep_open=1 connection ends it with
    `end` `stopped` after the frame in progress (the reference checks at most one frame
    after the message), then the new stream runs with the message's limits; also when the
    running stream is paused; and a second `stream` message right after the first replaces
    it (or, if the first had started, restarts it in turn)."""
    n, rate = faces[2] + 1, 8000
    got, _ = stream_json(url, "--restart-after", "3", "--faces", str(n), "--rate", str(rate))
    first, second = got["streams"]
    if first["reason"] != "stopped" or first["bytes"] >= ends[4] or \
            second["reason"] != "limit" or second["faces"] != faces[3]:
        raise Failure("stream message while streaming: %r" % got["streams"])
    print("ok  stream message after 3 frames: end stopped (%d frame(s) after it, %d bytes), then "
          "a new stream with max_faces %d: %d faces"
          % (first["frames_after_restart"], first["bytes"], n, second["faces"]))
    got, _ = stream_json(url, "--pause-after", "3", "--pause-for", "0.3", "--restart-after", "3",
                         "--faces", str(n), "--rate", str(rate))
    first, second = got["streams"]
    if first["reason"] != "stopped" or second["reason"] != "limit" or \
            second["faces"] != faces[3] or second["paused_frames"] is not None:
        raise Failure("stream message while paused: %r" % got["streams"])
    print("ok  stream message while paused: end stopped, then a new stream (not paused) with "
          "max_faces %d: %d faces" % (n, second["faces"]))
    got, _ = stream_json(url, "--restart-after", "3", "--replace", "--faces", str(n), "--rate",
                         str(rate))
    first, second = got["streams"]
    if first["reason"] != "stopped" or second["reason"] != "limit" or \
            second["faces"] != faces[3]:
        raise Failure("two stream messages while streaming: %r" % got["streams"])
    decoy = second["decoy"]
    print("ok  two stream messages while streaming: the first %s, the second runs: %d faces"
          % ("replaced" if decoy is None else "restarted (%d frame(s), end %s)"
             % (decoy["frames"], decoy["reason"]), second["faces"]))


def controls_idle(url):
    """6.5: the server pings a connection idle for half its idle timeout; a client that
    answers stays connected (idle between keep_open streams, or paused), a silent one is
    dropped after the idle timeout."""
    idle = 1.6 * IDLE_TIMEOUT
    got, _ = stream_json(url, "--again", "1", "--idle", str(idle))
    if len(got["streams"]) != 2 or not all(s["checksum_ok"] for s in got["streams"]) or \
            any(s["idle_pings"] < 2 for s in got["streams"]):
        raise Failure("keep_open, idle %.1f s answering pings: %r" % (idle, got["streams"]))
    print("ok  keep_open: idle %.1f s after each of 2 streams, %s pings answered, still open"
          % (idle, [s["idle_pings"] for s in got["streams"]]))
    got, _ = stream_json(url, "--rate", "12000", "--pause-after", "2", "--pause-for", str(idle))
    s = got["streams"][0]
    if not got["checksum_ok"] or s["pause_pings"] < 2:
        raise Failure("paused %.1f s answering pings: %r" % (idle, s))
    print("ok  paused %.1f s, %d pings answered: not dropped, resumed to the end"
          % (idle, s["pause_pings"]))
    got, _ = stream_json(url, "--idle", str(4 * IDLE_TIMEOUT), "--no-pong", "--expect-close",
                         "drop")
    s = got["streams"][0]
    if got["pings"] < 1 or not 0.9 * IDLE_TIMEOUT <= s["idle_seconds"] <= IDLE_TIMEOUT + 1.5:
        raise Failure("silent peer, idle timeout %.1f s: %r" % (IDLE_TIMEOUT, got))
    print("ok  silent peer (no pong to %d ping(s)): dropped %.2f s after its stream (%s), idle "
          "timeout %.1f s" % (got["pings"], s["idle_seconds"],
                              "close %s" % got["close"] if got["close"] != "drop" else
                              "TCP close, no close frame", IDLE_TIMEOUT))


def metric(port, name):
    text = urllib.request.urlopen("http://127.0.0.1:%d/metrics" % port).read().decode()
    m = re.search(r"^%s(?:\{[^}]*\})? (\d+)" % name, text, re.M)
    return int(m.group(1)) if m else None


def controls_shutdown(url, port, proc, size):
    """6.5: SIGTERM closes every stream with 1001 (one mid-stream, what arrived being whole
    chunks, and one idle keep_open connection between streams) and the server exits 0."""
    cmd = [sys.executable, REFERENCE, "stream", url, "--json", "--expect-close", "1001"]
    clients = [subprocess.Popen(cmd + extra, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
               for extra in (["--rate", "3000"], ["--idle", "30"])]
    try:
        completed = metric(port, "pmstream_streams_completed_total")
        deadline = time.monotonic() + 20
        while metric(port, "pmstream_sessions_active") != 2 or \
                metric(port, "pmstream_streams_completed_total") < completed + 1:
            if time.monotonic() > deadline or any(c.poll() is not None for c in clients):
                raise Failure("shutdown: the two streams did not start: %r"
                              % [c.poll() for c in clients])
            time.sleep(0.05)
        time.sleep(0.2)  # a few frames of the paced stream
        proc.send_signal(signal.SIGTERM)
        results = []
        for c in clients:
            out, err = c.communicate(timeout=15)
            if c.returncode != 0:
                raise Failure("shutdown: reference exited %d: %s %s" % (c.returncode, out, err))
            results.append(json.loads(out.decode().splitlines()[-1]))
        rc = proc.wait(10)
    finally:
        for c in clients:
            if c.poll() is None:
                c.kill()
                c.wait()
    streaming, idle = results
    if rc != 0 or streaming["close"] != 1001 or idle["close"] != 1001 or \
            not streaming["hello"] or streaming["bytes"] >= size or idle["streams"] == []:
        raise Failure("shutdown: server exit %s, streaming %r, idle %r" % (rc, streaming, idle))
    print("ok  SIGTERM: 1001 %r mid-stream (after %d of %d bytes) and on an idle keep_open "
          "connection; server exit 0" % (streaming["reason"], streaming["bytes"], size))


def controls_http(port, base_faces, faces):
    """6.6: /v1/models, /v1/models/{id} (its rate-distortion table against the decoded file),
    the .pm with If-None-Match and with a Range ending on a batch boundary, also in older
    formats."""
    for k in (4, 0):
        r = reference("http", "http://127.0.0.1:%d/v1/models/sample" % port,
                      "--batches", str(k))
        lines = r.stdout.decode().splitlines()
        if "Range to batch %d" % k not in lines[1] or \
                ("%d faces" % (faces[k - 1] if k else base_faces)) not in lines[1]:
            raise Failure("http --batches %d: %s" % (k, lines))
        if k:
            print("ok  %s" % lines[0])
        print("ok  %s" % lines[1])
    # Both routes in older formats (the model rewritten): the same checks, nothing newer.
    for fmt in ("1.0", "1.3"):
        r = reference("http", "http://127.0.0.1:%d/v1/models/sample" % port, "--format", fmt)
        lines = r.stdout.decode().splitlines()
        if "?format=%s" % fmt not in lines[0] or "If-None-Match 304" not in lines[1]:
            raise Failure("http --format %s: %s" % (fmt, lines))
        print("ok  %s" % lines[0])
    r = reference("http", "http://127.0.0.1:%d/v1/models/nosuchmodel" % port, expect=1)
    if b"404" not in r.stderr:
        raise Failure("unknown model over HTTP not a 404: %s" % r.stderr)
    print("ok  unknown model over HTTP: %s" % r.stderr.decode().strip())


CASES = {"sample": case_sample, "partial": case_partial, "corrupt": case_corrupt,
         "corpus": case_corpus, "stream": case_stream, "controls": case_controls}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("case", choices=sorted(CASES))
    p.add_argument("--build", required=True)
    p.add_argument("--client", required=True)
    p.add_argument("--server", required=True)
    p.add_argument("--sample", required=True)
    tools = p.parse_args()
    tmp = tempfile.mkdtemp(prefix="pm-reference-test-")
    try:
        t0 = time.monotonic()
        rc = CASES[tools.case](tools, tmp) or 0
        print("%s: %s in %.1f s" % (tools.case, "skipped" if rc == SKIP else "passed",
                                    time.monotonic() - t0))
        return rc
    except (Failure, subprocess.TimeoutExpired) as e:
        print("FAIL %s: %s" % (tools.case, e))
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
