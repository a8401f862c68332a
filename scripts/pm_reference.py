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
         [--max-error E] [--new-rate R [--new-rate-after F]] [--restart-after F [--replace]]
         [--idle S] [--no-pong] [--expect-close CODE|drop] [--dump OUT.txt]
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
      (or the largest allowed) after hello and checks the close code of 6.5. --max-error E
      asks for max_error=E (6.1). --new-rate R sends a `rate` message after
      --new-rate-after F frames and checks the cap from then on (6.4). --restart-after F
      sends a `stream` message while the first stream runs (6.7; --replace: two of them).
      --idle S waits S seconds after every stream of a keep_open=1 connection, answering
      pings (--no-pong: not answering them); --expect-close CODE|drop expects the server to
      close the connection (6.5: 1001 on shutdown, a silent peer dropped).
  http http://HOST:PORT/v1/models/ID [--batches K] [--format 1.M]
      The HTTP endpoints of 6.6: the model list and detail against the file they describe
      (its rate-distortion table against the decoded batches), If-None-Match, and a Range
      that ends on the boundary of batch K, decoded as a partial stream.

Exit status: 0 ok, 1 malformed input or mismatch (the message says what), 2 usage error.

The modules beside this script, one job each: pm_format (CRC-32C, chunks, HEAD, BASE),
pm_mesh (the mesh, vertex splits, checksum), pm_coder (range decoder, models, coded records),
pm_decode (a whole stream, the `decode` command), pm_websocket (RFC 6455 client), pm_session
(section 6 streams, the `stream` command) and pm_http (6.6, the `http` command).
"""

import argparse
import sys

sys.dont_write_bytecode = True  # no __pycache__ beside the scripts (a source tree)

from pm_decode import cmd_decode  # noqa: E402
from pm_format import FormatError, crc32c  # noqa: E402,F401 (crc32c: used by the tests)
from pm_http import cmd_http  # noqa: E402
from pm_session import SEND_KINDS, cmd_stream  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    dec = sub.add_parser("decode", help="decode and verify a .pm file")
    dec.add_argument("file")
    st = sub.add_parser("stream", help="stream a model over WebSocket and verify it")
    st.add_argument("url")
    st.add_argument("--rate", type=int, help="ask the server for at most R bytes/s")
    st.add_argument("--format", metavar="1.M",
                    help="ask for format 1.M (6.1) and check that nothing newer arrives")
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
    st.add_argument("--max-error", type=float, metavar="E",
                    help="ask for max_error=E (query or --limit-message, 6.1)")
    st.add_argument("--new-rate", type=int, metavar="R",
                    help="send a `rate` message of R bytes/s after --new-rate-after frames "
                         "and check the cap from then on (6.4)")
    st.add_argument("--new-rate-after", type=int, default=1, metavar="F",
                    help="frames before the --new-rate message (default 1)")
    st.add_argument("--restart-after", type=int, metavar="F",
                    help="keep_open=1: send a `stream` message after F frames of the first "
                         "stream, which must end `stopped`, then verify the new stream (6.7); "
                         "with --pause-after F, while paused")
    st.add_argument("--replace", action="store_true",
                    help="with --restart-after: first a `stream` message with max_bytes=1, "
                         "which the second must replace (6.7)")
    st.add_argument("--idle", type=float, metavar="S",
                    help="keep_open=1: wait S seconds after every stream (answering pings, "
                         "6.5), then go on")
    st.add_argument("--no-pong", action="store_true",
                    help="do not answer the server's pings (a silent peer, 6.5)")
    st.add_argument("--expect-close", metavar="CODE",
                    help="the server must close the connection with CODE (or `drop`: any "
                         "close, with or without a close frame) before the streams are done")
    st.add_argument("--send", choices=sorted(SEND_KINDS),
                    help="send a bad (or a largest allowed) message after hello and check the "
                         "close code of 6.5")
    ht = sub.add_parser("http", help="check the HTTP endpoints of a model (6.6)")
    ht.add_argument("url", help="http://HOST:PORT/v1/models/ID")
    ht.add_argument("--format", metavar="1.M",
                    help="ask both routes for format 1.M (6.6) and check that nothing newer "
                         "arrives")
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
