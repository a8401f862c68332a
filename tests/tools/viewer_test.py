#!/usr/bin/env python3
"""The browser viewer (client/web/viewer/) streams real models from a real pmstream-server in
headless Chromium.

Usage: viewer_test.py --build EXE --server EXE --sample PLY

Builds a .pm of the sample with the real pmstream-build, starts a real pmstream-server, serves
client/web/ (the viewer, the JavaScript decoder and three.js from node_modules) from an origin
of its own, and opens the viewer with auto=1: it lists the models, streams one with the
browser's WebSocket into the JavaScript decoder, refines the three.js buffers batch by batch
with geomorphs, then decodes a coarser LOD again and comes back, and posts what it saw. The
final mesh must be the file's finest LOD (the HEAD checksum), every batch must have been
blended in, a face limit and a rate cap must be honoured, a refused stream must be reported
as such, a large stream (the corpus's bunny.ply, with PMSTREAM_TEST_MESHES) must be decoded
in slices that leave the page turns to draw, and the viewer served by pmstream-server itself
(--web client/web) must stream from the host it came from. Exit 0 pass, 1 fail, 77 skipped (no chromium, or client/web's npm packages
not installed: scripts/setup.sh installs both).
"""

import http.server
import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.request

from server_process import (Failure, PageOrigin, browser_test_main, start_server,
                            stop_server)

HERE = os.path.dirname(os.path.abspath(__file__))
WEB = os.path.normpath(os.path.join(HERE, "..", "..", "client", "web"))
TOKEN = "viewer-secret"


def expect(cond, what, result):
    if not cond:
        raise Failure("%s\nviewer result: %s" % (what, json.dumps(result, indent=1)))


def model_info(port, model):
    """The model's entry of /v1/models once it is ready (the server validates after listening)."""
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        with urllib.request.urlopen("http://127.0.0.1:%d/v1/models/%s" % (port, model)) as r:
            info = json.load(r)
        if info.get("state", "ready") == "ready" and "rate_distortion" in info:
            return info
        time.sleep(0.05)
    raise Failure("model %s never became ready" % model)


class WebServer(PageOrigin):
    """client/web/ as static files on an origin of its own; POST /result takes the report."""

    def __init__(self):
        class Handler(http.server.SimpleHTTPRequestHandler):
            extensions_map = dict(http.server.SimpleHTTPRequestHandler.extensions_map,
                                  **{".js": "text/javascript", ".wasm": "application/wasm"})

        super().__init__(Handler, directory=WEB)

    def visit(self, chromium, tmp, query, timeout=90, page=None):
        """Opens the viewer (this origin's, or the one at address `page`) in a fresh headless
        Chromium; returns what it posted."""
        page = page or "/viewer/index.html"
        # SwiftShader gives WebGL without a GPU; the viewer reports whether it had it.
        return self.open(chromium, tmp, "%s?auto=1&report=%s/result&%s"
                         % (page, self.origin, query), timeout, "--use-angle=swiftshader",
                         "--enable-unsafe-swiftshader", "--window-size=800,600")


class CuttingProxy:
    """A TCP proxy in front of the server that drops one connection (no close frame, both
    sockets shut) once it has passed `cut` bytes to the client: a real dropped link. Only the
    first connection to get that far is cut (the page's HTTP requests stay short of it)."""

    def __init__(self, port, cut):
        self.target, self.cut, self.connections, self.drops = port, cut, 0, 0
        self.lock = threading.Lock()
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            self.connections += 1
            upstream = socket.create_connection(("127.0.0.1", self.target))
            threading.Thread(target=self._pump, args=(client, upstream, False), daemon=True).start()
            threading.Thread(target=self._pump, args=(upstream, client, True), daemon=True).start()

    def _pump(self, src, dst, downstream):
        sent = 0
        try:
            while True:
                data = src.recv(65536)
                if not data:
                    break
                if downstream and sent + len(data) >= self.cut:
                    with self.lock:
                        cut = self.drops == 0
                        self.drops += cut
                    if cut:
                        dst.sendall(data[:self.cut - sent])
                        break
                dst.sendall(data)
                sent += len(data)
        except OSError:
            pass
        for sock in (src, dst):
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()

    def close(self):
        self.listener.close()


def check_complete(result, info, size):
    expect(result["ok"], "the viewer failed", result)
    expect(result["end"]["reason"] == "complete" and result["checksumOk"] is True,
           "the stream ends complete with the HEAD checksum verified", result)
    expect(result["bytes"] == size and result["hello"]["bytes"] == size,
           "the viewer received the whole file", result)
    expect(result["faces"] == info["full_faces"] and result["vertices"] == info["full_vertices"],
           "the viewer holds the finest LOD", result)
    expect(result["finalChecksum"] == info["finest_checksum"],
           "the decoder's mesh is the finest LOD (its checksum is HEAD's)", result)
    batches = info["batches"]
    expect(result["batches"] == batches, "every batch was applied", result)
    half = batches // 2
    expect(result["lod"]["faces"] == info["rate_distortion"][half]["faces"] and
           result["lod"]["vertices"] == info["rate_distortion"][half]["vertices"],
           "the LOD slider shows the LOD of batch %d" % half, result)
    expect(result["lodShownMatches"],
           "once the LOD slider's move down has landed, the buffers shown are exactly that LOD",
           result)
    expect(result["lodBack"]["faces"] == info["full_faces"] and result["lodBackMatches"],
           "after the LOD slider went down and back up, the buffers shown are the finest LOD",
           result)
    # With a geomorph time, each move of the slider is a geomorph (down and back up).
    morphs_expected = 2 if result["morphMs"] > 0 else 0
    expect(result["lodMorphs"] == morphs_expected,
           "the LOD slider's moves blend in by %d geomorphs" % morphs_expected, result)


def run(tools, tmp, chromium):
    models = os.path.join(tmp, "models")
    os.makedirs(models)
    pm = os.path.join(models, "sample.pm")
    subprocess.run([tools.build, tools.sample, "-o", pm, "--quiet"], check=True, timeout=120)
    size = os.path.getsize(pm)
    # A larger model from the corpus, when there is one: its frames take the page's decoder
    # far longer than a slice (case 6).
    corpus = os.environ.get("PMSTREAM_TEST_MESHES", "")
    large = os.path.join(corpus, "bunny.ply") if corpus else ""
    if large and os.path.exists(large):
        subprocess.run([tools.build, large, "-o", os.path.join(models, "large.pm"), "--quiet"],
                       check=True, timeout=600)
    else:
        large = ""
    web = WebServer()
    # The server also serves the viewer itself (--web, case 7).
    proc, port = start_server(tools, models, os.path.join(tmp, "server.log"), "--web", WEB)
    server = "ws://127.0.0.1:%d" % port
    try:
        info = model_info(port, "sample")

        # 1. The whole stream, geomorphs on.
        result = web.visit(chromium, tmp, "server=%s&model=sample&rate=0&morph=60" % server)
        check_complete(result, info, size)
        expect(result["morphs"] == info["batches"] and result["displayedMatchesTarget"],
               "every batch was blended in, and every morph landed on the exact positions",
               result)
        if result["webgl"]:
            # The mesh is drawn: it covers part of the picture, not none and not all of it.
            expect(0.02 < result["view"]["covered"] < 0.9,
                   "the rendered mesh covers 2-90 %% of the view", result)
        print("viewer: whole stream of %d B, base mesh after %.0f ms, %.2f s; WebGL %s, %d frames; "
              "%d face indices uploaded (all faces drawn at each upload: %d)"
              % (size, result["baseMs"], result["seconds"],
                 "yes, the mesh covers %.0f %% of the view" % (100 * result["view"]["covered"])
                 if result["webgl"] else "no (%s)" % result["webglError"],
                 result["framesRendered"], result["uploadedFaceInts"], result["drawnFaceInts"]))

        # 2. A face limit and a rate cap: the stream stops at the first batch with that many
        # faces, and its bytes take at least bytes / cap.
        rd = info["rate_distortion"]
        limit = rd[len(rd) // 2]["faces"] - 1
        rate = max(20000, size // 2)
        result = web.visit(chromium, tmp, "server=%s&model=sample&rate=%d&faces=%d&morph=0"
                           % (server, rate, limit))
        expect(result["ok"] and result["end"]["reason"] == "limit", "a limited stream", result)
        stop = next(row for row in rd[1:] if row["faces"] >= limit)
        expect(result["faces"] == stop["faces"] and result["bytes"] == stop["bytes"],
               "the stream stops after the first batch with %d faces" % limit, result)
        expect(result["hello"]["rate"] == rate and result["seconds"] >= 0.9 * result["bytes"] / rate,
               "the rate cap of %d B/s is honoured" % rate, result)

        # 3. The link drops mid-stream (a proxy cuts the first connection half-way): the viewer
        # resumes from the last batch it decoded and ends with the exact finest LOD.
        proxy = CuttingProxy(port, size // 2)
        try:
            result = web.visit(chromium, tmp, "server=ws://127.0.0.1:%d&model=sample&rate=%d&morph=0"
                               % (proxy.port, size * 2))
        finally:
            proxy.close()
        check_complete(result, info, size)
        expect(result["connections"] == 2 and proxy.drops == 1 and
               0 < result["end"]["bytes_sent"] < size and result["hello"]["from_batch"] > 0,
               "one drop, then one resume (its hello from a later batch) that sent only the rest",
               result)
        print("viewer: dropped after %d B (%d batches decoded), resumed with %d B more" % (
            size - result["end"]["bytes_sent"], result["hello"]["from_batch"],
            result["end"]["bytes_sent"]))

        # 4. Stop (the page presses it after 3 batches of a slow stream): the server ends the
        # stream after the frame in progress, the page keeps what arrived.
        result = web.visit(chromium, tmp, "server=%s&model=sample&rate=%d&morph=0&stopafter=3"
                           % (server, max(2000, size // 8)))
        expect(result["ok"] and result["end"]["reason"] == "stopped" and
               3 <= result["batches"] < info["batches"] and result["bytes"] < size and
               result["faces"] == rd[result["batches"]]["faces"],
               "Stop ends the stream early, with the LOD received kept", result)

        # 5. A model the server does not have: a clear error, not a hang.
        result = web.visit(chromium, tmp, "server=%s&model=nosuchmodel&rate=0" % server)
        expect(not result["ok"] and "refused" in result["error"] and "404" in result["error"]
               and result["bytes"] == 0,
               "a refused stream is reported as refused, with the server's reason", result)
        print("viewer: a refused stream says: %s" % result["error"])

        # 6. A large stream at full speed: the frames (up to 256 kB each) are decoded in
        # slices, and the page gets turns to draw in between (in one go, bunny.ply's took
        # Chromium 450 ms here).
        if large:
            large_info = model_info(port, "large")
            result = web.visit(chromium, tmp, "server=%s&model=large&rate=0&morph=0" % server,
                               timeout=300)
            expect(result["ok"] and result["checksumOk"] and result["decodeTurns"] >= 5,
                   "a large stream is decoded in slices, with turns for the page", result)
            expect(result["lodBackMatches"] and result["finalChecksum"] == large_info["finest_checksum"],
                   "the LOD slider goes down and back to the finest LOD", result)
            print("viewer: %s (%d faces): %d turns for the page while decoding, the longest "
                  "decoding run %.0f ms, the longest task %s ms, the longest frame %.0f ms; "
                  "the LOD slider to batch %d in %.1f ms, back in %.1f ms"
                  % (large, result["faces"], result["decodeTurns"], result["longestSliceMs"],
                     result["longestTaskMs"], result["longestDrawMs"], result["lod"]["batches"],
                     result["lod"]["moveMs"], result["lodBack"]["moveMs"]))
        else:
            print("viewer: case 6 skipped: PMSTREAM_TEST_MESHES has no bunny.ply")

        # 7. The viewer served by pmstream-server itself (--web client/web): "/" leads to
        # it, and with no server= it streams from the host it came from.
        with urllib.request.urlopen("http://127.0.0.1:%d/" % port, timeout=10) as r:
            expect(r.geturl().endswith("/web/viewer/index.html") and b"pmstream viewer" in r.read(),
                   "GET / leads to the viewer", {"url": r.geturl()})
        result = web.visit(chromium, tmp, "model=sample&rate=0&morph=0",
                           page="http://127.0.0.1:%d/web/viewer/index.html" % port)
        expect(result["ok"] and result["end"]["reason"] == "complete" and result["checksumOk"]
               and result["faces"] == info["full_faces"],
               "the server's own viewer page streams from its own host", result)
    finally:
        stop_server(proc)

    # 8. A server with a token: the page's token (query for the WebSocket, header for HTTP)
    # opens it; a wrong one is refused with the server's 401 text.
    proc, port = start_server(tools, models, os.path.join(tmp, "token.log"), "--token", TOKEN)
    server = "ws://127.0.0.1:%d" % port
    try:
        result = web.visit(chromium, tmp, "server=%s&model=sample&rate=0&morph=0&token=%s"
                           % (server, TOKEN))
        expect(result["ok"] and result["end"]["reason"] == "complete" and result["checksumOk"],
               "the page streams from a server with --token", result)
        result = web.visit(chromium, tmp, "server=%s&model=sample&rate=0&token=wrong" % server)
        expect(not result["ok"] and "401" in result["error"] and result["bytes"] == 0,
               "a wrong token is refused with the server's reason", result)
    finally:
        stop_server(proc)
        web.close()


def missing_packages():
    if not os.path.exists(os.path.join(WEB, "node_modules", "three", "build", "three.module.js")):
        return "client/web's npm packages are not installed (npm ci)"
    return None


if __name__ == "__main__":
    sys.exit(browser_test_main(__doc__, "viewer", run, missing_packages))
