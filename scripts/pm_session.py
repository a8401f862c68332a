"""Streams over WebSocket checked against PROTOCOL.md 6.1 to 6.7: `pm_reference.py stream`.

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import json
import struct
import time

from pm_decode import decode_stream, finish
from pm_format import FormatError, SIGNATURE, split_chunks
from pm_websocket import ConnectionDropped, WebSocket, close_frame


class Stream:
    """One stream of a session (6.2): hello, the binary frames, end (or the server's close)."""

    def __init__(self):
        self.data, self.frames = bytearray(), []
        self.hello = self.end = self.close = None  # close: (code, reason)
        self.dropped = False  # the connection ended without a close frame
        self.t_hello = self.t_last = None


def read_stream(ws, on_frame=None, on_hello=None):
    """Reads one stream up to its `end`, or to the server's close (answered with 1000).
    on_hello(ws, stream) runs after `hello`, on_frame(ws, stream) after every binary frame."""
    s = Stream()
    while True:
        try:
            opcode, payload = ws.next_message()
        except ConnectionDropped:
            s.dropped = True
            return s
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


def stop_limits(args):
    """The stop limits asked for (6.1, 6.4): the given ones of max_faces, max_error, max_bytes."""
    limits = {"max_faces": args.faces, "max_error": args.max_error, "max_bytes": args.max_bytes}
    return {k: v for k, v in limits.items() if v is not None}


def query_limits(limits):
    # E as Python writes it (repr: shortest round trip, "5e-05" for small values; 6.1 allows an
    # exponent).
    return {k: repr(float(v)) if k == "max_error" else v for k, v in limits.items()}


def stream_message(args):
    """The `stream` message of 6.7 with the limits and rate of the command line."""
    msg = dict(type="stream", **({} if args.limit_message else stop_limits(args)))
    if args.rate is not None:
        msg["rate"] = args.rate
    return msg


# The minor version of major 1 that introduced each VSPL encoding (PROTOCOL.md 3.3).
ENCODING_MINOR = {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 4, 6: 5}


def check_format(data, hello, fmt):
    """format=1.M (6.1): no VSPL chunk uses an encoding newer than 1.M. (The HEAD, and hello's
    version, may name a newer minor when the stream uses nothing newer than 1.M: decoders of
    1.M read any minor's HEAD, section 4.)"""
    if not str(hello.get("version", "")).startswith("1."):
        raise FormatError("asked for format %s, hello says %r" % (fmt, hello.get("version")))
    minor = int(fmt.split(".")[1])
    for ctype, payload, offset in split_chunks(data):
        if ctype == "VSPL" and ENCODING_MINOR.get(payload[24], 99) > minor:
            raise FormatError("format %s: VSPL encoding %d at byte %d" % (fmt, payload[24], offset))


def verify_stream(s, args, from_batch=0, stopped=False):
    """One stream (6.2) checked and decoded: whole-chunk frames, hello and end against the
    bytes, the end reason, and the limits and rate the stream was asked for."""
    data = bytes(s.data)
    check_session(data, s.hello, s.end, 1000 if s.close is None else s.close[0], s.frames,
                  from_batch)
    out = decode_stream(data)
    out.frames = s.frames
    check_hello(out, s.hello, s.end, len(data))
    if args.format:
        check_format(data, s.hello, args.format)
    if s.end.get("batches_sent") != len(out.batches):
        raise FormatError("end batches_sent differs from the batches received")
    reason = s.end.get("reason")
    expected = ("complete" if out.complete else "stopped" if stopped
                else "limit" if stop_limits(args) else None)
    if reason != expected:
        raise FormatError("end reason %r, expected %r" % (reason, expected))
    if not stopped:
        check_limits(out, args, reason)
    if args.max_bytes is not None and len(data) > max(args.max_bytes, base_end(data)):
        raise FormatError("max_bytes %d: the stream sent %d bytes" % (args.max_bytes, len(data)))
    if args.rate:
        if not 0 < s.hello.get("rate", 0) <= args.rate:
            raise FormatError("hello rate %r, asked for %d" % (s.hello.get("rate"), args.rate))
        # (with --new-rate the cap changes mid-stream: StreamHooks.check checks the rest)
        if args.new_rate is None or 0 < args.new_rate <= args.rate:
            took, budget = s.t_last - s.t_hello, len(data) / s.hello["rate"]
            # The server's clock starts as it sends the hello (6.4); ours when we read it. A
            # hello that reaches us late (a loaded machine, a sanitizer build: 53 ms once in
            # CI) shortens what we see by as much, so 60 ms of slack besides the 10 %.
            if took < 0.9 * budget - 0.06:
                raise FormatError("rate %d: %d bytes in %.3f s" % (s.hello["rate"], len(data),
                                                                  took))
    return out


def check_limits(out, args, reason):
    """max_faces=N stops after the first batch with faces_after >= N, max_error=E after the
    first batch with error_model_after <= E (6.1): no earlier batch meets either, and a stream
    that ended on `limit` ends on a batch that meets one (or, with max_bytes, before a chunk
    that would exceed it)."""
    def meets(b):
        return ((args.faces is not None and b["faces_after"] >= args.faces) or
                (args.max_error is not None and b["error_model_after"] <= args.max_error))
    for k, b in enumerate(out.batches[:-1]):
        if meets(b):
            raise FormatError("the stream went on after batch %d (faces %d, error %r), which "
                              "meets max_faces %s / max_error %s"
                              % (k + 1, b["faces_after"], b["error_model_after"], args.faces,
                                 args.max_error))
    if reason == "limit" and args.max_bytes is None and \
            (not out.batches or not meets(out.batches[-1])):
        last = out.batches[-1] if out.batches else {"faces_after": None,
                                                    "error_model_after": None}
        raise FormatError("stream stopped after %d batches (faces %s, error %r), before "
                          "max_faces %s / max_error %s was met"
                          % (len(out.batches), last["faces_after"], last["error_model_after"],
                             args.faces, args.max_error))


def idle_wait(ws, seconds):
    """Between streams of a keep_open=1 connection (6.7): waits `seconds`, answering pings
    (unless --no-pong); returns None, or how the server ended the connection meanwhile:
    (code, reason) of its close (answered), or ("drop", "") for a TCP close."""
    deadline = time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        try:
            m = ws.next_message(left)
        except ConnectionDropped:
            return "drop", ""
        if m is None:
            return None
        if m[0] == 8:
            ws.close(1000)
            return close_frame(m[1])
        raise FormatError("message between streams: opcode %d %r" % (m[0], m[1][:200]))


DECOY_RATE = 1111  # the rate of the --replace decoy `stream` message, which tells its hello


def cmd_stream(args):
    t0 = time.monotonic()
    if args.format:  # on every connection, resumes included
        args.url = with_query(args.url, {"format": args.format})
    if args.send:
        return send_and_check(args)
    keep_open = bool(args.again or args.restart_after or args.idle is not None)
    query = dict({} if args.limit_message else query_limits(stop_limits(args)), rate=args.rate,
                 keep_open=1 if keep_open else None)
    ws = WebSocket(with_query(args.url, query))
    ws.answer_pings = not args.no_pong
    # The streams are read first and verified once the connection is done, so that decoding
    # one does not delay reading the next (a restart starts it at once).
    read, closed, s, decoy = [], None, None, None
    count = args.again + 1 + (1 if args.restart_after else 0)
    try:
        for k in range(count):
            if k and not (k == 1 and args.restart_after):  # (a restart sent its own message)
                ws.send_json(stream_message(args))
            hooks = StreamHooks(args, k)
            s = read_stream(ws, hooks.on_frame, hooks.on_hello)
            if k == 1 and args.replace and s.hello and s.hello.get("rate") == DECOY_RATE:
                decoy = s  # the decoy started before the second message arrived: restarted
                s = read_stream(ws, hooks.on_frame, hooks.on_hello)
            if s.end is None:  # the server closed (or dropped) the connection before `end`
                closed = s.close or ("drop", "")
                break
            if not keep_open:
                wait_close(ws, s)
            read.append((s, hooks, {}))
            if args.idle is not None:
                pings, t_end = len(ws.pings), time.monotonic()
                closed = idle_wait(ws, args.idle)
                read[-1][2].update(idle_seconds=round(time.monotonic() - t_end, 3),
                                   idle_pings=len(ws.pings) - pings)
                if closed:
                    break
        if closed is None and keep_open:
            ws.close(1000)  # the server answers the close and drops the connection (6.7)
            opcode, payload = ws.next_message()
            if opcode != 8 or close_frame(payload)[0] != 1000:
                raise FormatError("keep_open: our close answered with opcode %d %r"
                                  % (opcode, payload))
    finally:
        ws.sock.close()
    reports = []
    for k, (s1, hooks, extra) in enumerate(read):
        out = verify_stream(s1, args, stopped=hooks.stopped is not None or
                            hooks.restarted is not None)
        hooks.check(s1)
        report = {"bytes": len(s1.data), "frames": len(s1.frames),
                  "reason": s1.end["reason"], "next_batch": s1.end["next_batch"],
                  "faces": len(out.mesh.faces), "checksum_ok": out.complete,
                  "seconds": round(s1.t_last - s1.t_hello, 3) if s1.frames else 0.0,
                  "paused_frames": hooks.paused, "pause_pings": hooks.pause_pings,
                  "frames_after_stop": hooks.after_stop,
                  "frames_after_restart": hooks.after_restart,
                  "rate_change": hooks.rate_report, **extra}
        if k == 1 and args.replace:
            report["decoy"] = check_decoy(decoy)
        reports.append(report)
        print("stream %d: %d bytes in %d frames, %.2f s, end %s%s"
              % (k + 1, len(s1.data), len(s1.frames), report["seconds"], s1.end.get("reason"),
                 ", then idle %.2f s: %d ping(s)" % (extra["idle_seconds"], extra["idle_pings"])
                 if extra else ""))
    if args.expect_close is not None:
        return check_expected_close(args, closed, s, reports, ws)
    if closed is not None:
        raise FormatError("stream ended without hello/end (close %s %s)" % closed)
    data = bytes(s.data)
    if len(set((r["bytes"], r["faces"]) for r in reports)) > 1 and \
            not (args.stop_after or args.pause_after or args.restart_after):
        raise FormatError("streams on one connection differ: %r" % reports)
    print("stream: %d bytes in %d frames, %.2f s, end %s"
          % (len(data), len(s.frames), time.monotonic() - t0, s.end.get("reason")))
    if args.resume and not out.complete:
        out, data = resume(args.url, data, out)
    out.streams = reports
    return finish(out, args)


def check_decoy(decoy):
    """--replace: the first of two `stream` messages sent together (6.7) is replaced by the
    second (no hello of its own: None), or, if it had started when the second arrived, is
    restarted: `end` `stopped` after at most the frame in progress."""
    if decoy is None:
        return None
    if decoy.end is None or decoy.end.get("reason") != "stopped" or len(decoy.frames) > 1:
        raise FormatError("a stream message right after another: the first ran (%d frames, "
                          "end %r) instead of being replaced or stopped"
                          % (len(decoy.frames), decoy.end))
    check_frames(bytes(decoy.data), decoy.frames)
    return {"frames": len(decoy.frames), "reason": decoy.end["reason"]}


def check_expected_close(args, closed, s, reports, ws):
    """--expect-close CODE: the server ended the connection with CODE (6.5; `drop`: a close
    of any code, or none). What arrived of the stream in progress must be whole chunks, and
    from BASE on a partial stream that decodes."""
    if closed is None:
        raise FormatError("expected the server to close with %s, it did not" % args.expect_close)
    code, reason = closed
    if args.expect_close != "drop" and code != int(args.expect_close):
        raise FormatError("server closed with %s %r, expected %s"
                          % (code, reason, args.expect_close))
    result = {"close": code, "reason": reason, "streams": reports, "pings": len(ws.pings)}
    if s is not None and s.end is None:  # closed while a stream was running
        data = bytes(s.data)
        check_frames(data, s.frames)
        result.update(bytes=len(data), frames=s.frames, hello=s.hello is not None)
        if len(chunk_ends(data)) > 2:
            out = decode_stream(data)
            result.update(batches=len(out.batches), faces=len(out.mesh.faces))
        print("closed by the server with %s %s after %d bytes of a stream"
              % (code, reason or "(no reason)", len(data)))
    else:
        print("closed by the server with %s %s between streams" % (code, reason or "(no reason)"))
    if args.json:
        print(json.dumps(result))
    return 0


class StreamHooks:
    """--stop-after, --pause-after, --new-rate and --restart-after: control messages sent
    while the first stream of the connection runs (6.4, 6.7)."""

    def __init__(self, args, index):
        self.args = args
        self.index = index    # the stream's 0-based index on the connection
        self.stopped = None   # frames received when `stop` was sent
        self.paused = None    # frames received during the pause
        self.pause_pings = None
        self.after_stop = None
        self.restarted = None  # frames received when the restarting `stream` was sent
        self.after_restart = None
        self.rate_at = None   # (frames, time) when the `rate` message was sent
        self.rate_report = None

    def on_hello(self, ws, s):
        if self.args.limit_message:
            given = stop_limits(self.args)
            if given:
                ws.send_json(dict(type="limit", **given))

    def on_frame(self, ws, s):
        n, a = len(s.frames), self.args
        if a.stop_after and n == a.stop_after:
            ws.send_json({"type": "stop"})
            self.stopped = n
        if a.new_rate is not None and self.index == 0 and n == a.new_rate_after:
            ws.send_json({"type": "rate", "bytes_per_s": a.new_rate})
            self.rate_at = n, time.monotonic()
        if a.pause_after and n == a.pause_after and (self.index == 0 or not a.restart_after):
            self.pause(ws, s)
            if not a.restart_after:
                ws.send_json({"type": "resume"})
        if a.restart_after and self.index == 0 and n == a.restart_after:
            if a.replace:
                # a second `stream` before the first one started replaces it (6.7)
                ws.send_json({"type": "stream", "max_bytes": 1, "rate": DECOY_RATE})
            ws.send_json(stream_message(a))
            self.restarted = len(s.frames)

    def pause(self, ws, s):
        ws.send_json({"type": "pause"})
        deadline, self.paused, pings = time.monotonic() + self.args.pause_for, 0, len(ws.pings)
        while True:
            m = ws.next_message(max(0.0, deadline - time.monotonic()))
            if m is None:
                break
            if m[0] != 2:
                raise FormatError("paused stream: got opcode %d %r" % m)
            add_frame(s, m[1])
            self.paused += 1
        self.pause_pings = len(ws.pings) - pings

    def check(self, s):
        if self.stopped is not None:
            # "the server ends the stream after the frame in progress" (6.4)
            self.after_stop = len(s.frames) - self.stopped
            if self.after_stop > 1:
                raise FormatError("stop: %d frames after it" % self.after_stop)
        if self.restarted is not None:
            # a `stream` message while a stream runs: `end` `stopped` after the frame in
            # progress (6.7)
            self.after_restart = len(s.frames) - self.restarted
            if self.after_restart > 1:
                raise FormatError("restart: %d frames after the stream message"
                                  % self.after_restart)
        if self.paused is not None and self.paused > 1:
            # "sends nothing more until resume (the frame being written completes)"
            raise FormatError("pause: %d frames during %.2f s of pause"
                              % (self.paused, self.args.pause_for))
        if self.rate_at is not None:
            self.check_new_rate(s)

    def check_new_rate(self, s):
        """`rate` sets the cap "from now on" (6.4): after the message, leaving out the frame
        being written and the one whose credit was building at the old rate (the credit never
        exceeds one frame), the bytes take at least bytes / R seconds."""
        n, t_m = self.rate_at
        after = s.frames[n:]
        took = s.t_last - t_m if after else 0.0
        rate = self.args.new_rate
        self.rate_report = {"rate": rate, "frames_after": len(after), "bytes_after": sum(after),
                            "seconds_after": round(took, 3)}
        paced = sum(after[2:])
        if rate and took < 0.9 * paced / rate - 0.02:
            raise FormatError("rate message %d: %d bytes in %.3f s after it"
                              % (rate, sum(after), took))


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
