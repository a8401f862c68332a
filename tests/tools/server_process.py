"""What the Python tests of tests/tools share: a real pmstream-server on a free loopback port,
and a headless Chromium that opens a page until the page has posted its result."""

import argparse
import functools
import http.server
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time


class Failure(Exception):
    """A check failed (the message says which)."""


def start_server(tools, models, log, *options):
    """Starts tools.server on 127.0.0.1, any free port, one thread; returns (process, port)
    once it has logged that it listens. Its stdout and stderr go to the file `log`."""
    logf = open(log, "wb")
    proc = subprocess.Popen([tools.server, "--models", models, "--listen", "127.0.0.1:0",
                             "--threads", "1", *options], stdout=logf, stderr=logf)
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        m = re.search(r"event=listening.* port=(\d+)", open(log).read())
        if m:
            return proc, int(m.group(1))
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    raise Failure("pmstream-server did not start:\n%s" % open(log).read())


def stop_server(proc):
    """SIGTERM, then SIGKILL if it has not exited within 10 s."""
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def run_chromium(chromium, tmp, url, done, timeout, *flags):
    """Opens url in a fresh headless Chromium (a profile of its own in tmp) until the event
    `done` is set; True if it was within timeout seconds. Chromium is killed either way; when
    the page posted nothing, its stderr is shown."""
    profile = tempfile.mkdtemp(prefix="profile-", dir=tmp)
    proc = subprocess.Popen([chromium, "--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                             "--no-first-run", "--no-default-browser-check",
                             "--disable-extensions", "--user-data-dir=" + profile, *flags, url],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            # Its singleton files go to TMPDIR: into tmp, which is removed (it
                            # is killed, so it cannot remove them itself).
                            env=dict(os.environ, TMPDIR=tmp), start_new_session=True)
    try:
        return done.wait(timeout)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        if not done.is_set():
            sys.stderr.write(err.decode(errors="replace")[-4000:])


class PageOrigin:
    """A page's own origin on 127.0.0.1 (any free port): GETs go to `handler` (an http.server
    handler class, built with `handler_options`), POST /result takes the JSON report the page
    posts when it is done; open() shows one of its pages in a fresh headless Chromium and
    returns that report."""

    def __init__(self, handler, **handler_options):
        outer = self
        self.result = None
        self.got = threading.Event()

        class Handler(handler):
            def do_POST(self):
                body = self.rfile.read(int(self.headers.get("Content-Length", "0")))
                outer.result = json.loads(body)
                outer.got.set()
                self.send_response(204)
                self.end_headers()

            def log_message(self, *args):
                pass

        factory = functools.partial(Handler, **handler_options) if handler_options else Handler
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), factory)
        self.port = self.httpd.server_address[1]
        self.origin = "http://127.0.0.1:%d" % self.port
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def open(self, chromium, tmp, path, timeout, *flags):
        """Opens origin + path (or a whole http:// address: a page elsewhere that reports
        here) until the page posts its report; returns the report."""
        self.result = None
        self.got.clear()
        url = path if path.startswith("http") else self.origin + path
        if not run_chromium(chromium, tmp, url, self.got, timeout, *flags):
            raise Failure("the page posted no result within %d s (%s)" % (timeout, url))
        return self.result

    def close(self):
        self.httpd.shutdown()


SKIP = 77


def browser_test_main(doc, name, run, missing=None):
    """The main() of a test that runs pages in headless Chromium against real servers: parses
    --build --server --sample, skips (77) without chromium or when missing() names what else
    is missing, then runs run(tools, tmp, chromium) in a temporary folder it removes after.
    Returns the exit code: 0 pass, 1 fail, 77 skipped."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("--build", required=True)
    p.add_argument("--server", required=True)
    p.add_argument("--sample", required=True)
    tools = p.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    why = "no chromium" if not chromium else missing() if missing else None
    if why:
        print("skipped: %s (scripts/setup.sh installs it)" % why)
        return SKIP
    tmp = tempfile.mkdtemp(prefix="pm-%s-test-" % name)
    try:
        t0 = time.monotonic()
        run(tools, tmp, chromium)
        print("%s: passed in %.1f s" % (name, time.monotonic() - t0))
        return 0
    except (Failure, subprocess.SubprocessError) as e:
        print("FAIL %s: %s" % (name, e))
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
