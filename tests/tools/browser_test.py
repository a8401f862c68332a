#!/usr/bin/env python3
"""A web page uses pmstream-server from another origin, in headless Chromium (PROTOCOL.md 6.8).

Usage: browser_test.py --build EXE --server EXE --sample PLY

Builds a .pm of the sample with the real pmstream-build, starts real pmstream-servers and
serves tests/tools/browser_page.html from an origin of its own (another port). The page reads
the model list, a Range of the file, a conditional request and the whole file with fetch(), and
streams the model with the browser's WebSocket; the bytes must be the .pm file's. Three servers:
the default (every origin allowed; also two streams on one kept connection, the second asked
for by the page's own text message), one with --token and --allow-origin naming the page (the
token in a header makes the browser send preflights), and one that allows another origin only
(the browser must refuse the page every read, and the server the WebSocket). Exit 0 pass,
1 fail, 77 skipped (no chromium).
"""

import hashlib
import http.server
import json
import os
import re
import subprocess
import sys
import time
import urllib.request

from server_process import (Failure, PageOrigin, browser_test_main, start_server,
                            stop_server)

HERE = os.path.dirname(os.path.abspath(__file__))
TOKEN = "browser-secret"



def expect(cond, what, result):
    if not cond:
        raise Failure("%s\npage result: %s" % (what, json.dumps(result, indent=1)))


def wait_ready(port, model, token=""):
    """Until the server lists the model as ready (it validates models after it listens)."""
    deadline = time.monotonic() + 15
    request = urllib.request.Request("http://127.0.0.1:%d/v1/models" % port)
    if token:
        request.add_header("Authorization", "Bearer " + token)
    while time.monotonic() < deadline:
        with urllib.request.urlopen(request) as r:
            models = json.load(r)["models"]
        if any(m["id"] == model and m["state"] == "ready" for m in models):
            return
        time.sleep(0.05)
    raise Failure("model %s never became ready" % model)


class PageServer(PageOrigin):
    """The page's own origin: GET /page is browser_page.html, POST /result what it saw."""

    def __init__(self):
        page = open(os.path.join(HERE, "browser_page.html"), "rb").read()

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                if self.path.split("?")[0] != "/page":
                    self.send_error(404)
                    return
                self.send_response(200)
                self.send_header("Content-Type", "text/html; charset=utf-8")
                self.send_header("Content-Length", str(len(page)))
                self.end_headers()
                self.wfile.write(page)

        super().__init__(Handler)

    def visit(self, chromium, tmp, query, timeout=60):
        """Opens the page in a fresh headless Chromium; returns what it posted."""
        return self.open(chromium, tmp, "/page?" + query, timeout, "--disable-gpu")


def metric(port, name):
    with urllib.request.urlopen("http://127.0.0.1:%d/metrics" % port) as r:
        text = r.read().decode()
    m = re.search(r"^%s (\d+)$" % re.escape(name), text, re.M)
    return int(m.group(1)) if m else None


def check_allowed(result, pm_bytes, what):
    size = len(pm_bytes)
    sha = hashlib.sha256(pm_bytes).hexdigest()
    expect("http_error" not in result, what + ": the page could not read over HTTP", result)
    expect(result["list_status"] == 200 and result["list"]["models"][0]["id"] == "sample",
           what + ": model list", result)
    listed = result["list"]["models"][0]
    expect(result["range_status"] == 206 and result["range_bytes"] == 100,
           what + ": a Range of 100 bytes", result)
    expect(result["content_range"] == "bytes 0-99/%d" % size,
           what + ": Content-Range readable by the page", result)
    expect(result["etag"] == listed["etag"], what + ": ETag readable by the page", result)
    expect(result["not_modified_status"] == 304, what + ": If-None-Match answered 304", result)
    expect(result["file_status"] == 200 and result["file_sha256"] == sha,
           what + ": the whole file is the .pm", result)
    expect(result["ws_open"] and result["ws_close_code"] == 1000,
           what + ": the stream opens and closes with 1000", result)
    texts = result["ws_texts"]
    expect(len(texts) == 2 and texts[0]["type"] == "hello" and texts[-1]["type"] == "end" and
           texts[-1]["reason"] == "complete" and texts[0]["bytes"] == size,
           what + ": hello, then end (complete)", result)
    expect(result["ws_bytes"] == size and result["ws_sha256"] == sha,
           what + ": the stream's binary payloads are the .pm file", result)
    # keep_open: the whole stream, then the page's own `stream` message with max_faces.
    texts = result["again_texts"]
    expect([t["type"] for t in texts] == ["hello", "end", "hello", "end"] and
           texts[1]["reason"] == "complete" and texts[3]["reason"] == "limit",
           what + ": two streams on one connection, the second limited", result)
    first, second = result["again_bytes"]
    expect(first == size and result["again_sha256"][0] == sha,
           what + ": the first stream on the kept connection is the file", result)
    expect(0 < second < size and texts[3]["bytes_sent"] == second and
           result["again_sha256"][1] == hashlib.sha256(pm_bytes[:second]).hexdigest(),
           what + ": the limited stream is a prefix of the file", result)
    expect(result["again_close_code"] == 1000, what + ": the page's close (1000) answered", result)


def run(tools, tmp, chromium):
    models = os.path.join(tmp, "models")
    os.makedirs(models)
    pm = os.path.join(models, "sample.pm")
    subprocess.run([tools.build, tools.sample, "-o", pm, "--quiet"], check=True, timeout=120)
    pm_bytes = open(pm, "rb").read()
    page = PageServer()
    procs = []
    try:
        # 1. The default: any page may read and stream.
        proc, port = start_server(tools, models, os.path.join(tmp, "any.log"))
        procs.append(proc)
        wait_ready(port, "sample")
        result = page.visit(chromium, tmp, "server=http://127.0.0.1:%d&model=sample" % port)
        check_allowed(result, pm_bytes, "default server")

        # 2. A token (in a header: preflights) and the page's origin listed.
        proc, port = start_server(tools, models, os.path.join(tmp, "listed.log"),
                                  "--token", TOKEN, "--allow-origin", page.origin)
        procs.append(proc)
        wait_ready(port, "sample", TOKEN)
        result = page.visit(chromium, tmp, "server=http://127.0.0.1:%d&model=sample&token=%s"
                            % (port, TOKEN))
        check_allowed(result, pm_bytes, "--token with --allow-origin " + page.origin)
        expect(metric(port, 'pmstream_errors_total{kind="unauthorized"}') == 0,
               "the preflights needed no token", result)

        # 3. Another origin allowed only: the browser keeps every answer from the page, and the
        # server refuses its WebSocket.
        proc, port = start_server(tools, models, os.path.join(tmp, "other.log"),
                                  "--allow-origin", "https://viewer.example.com")
        procs.append(proc)
        wait_ready(port, "sample")
        result = page.visit(chromium, tmp, "server=http://127.0.0.1:%d&model=sample" % port)
        expect("http_error" in result and "list_status" not in result,
               "a page of an origin not allowed read the model list", result)
        expect(not result["ws_open"] and result["ws_close_code"] == 1006 and result["ws_bytes"] == 0,
               "a page of an origin not allowed opened a stream", result)
        expect(metric(port, 'pmstream_errors_total{kind="forbidden_origin"}') == 1,
               "the server refused the page's WebSocket upgrade once", result)
        expect(metric(port, "pmstream_sessions_total") == 0, "no stream was started", result)
    finally:
        for p in procs:
            stop_server(p)
        page.close()


if __name__ == "__main__":
    sys.exit(browser_test_main(__doc__, "browser", run))
