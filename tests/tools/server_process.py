"""What the Python tests of tests/tools share: a real pmstream-server on a free loopback port."""

import re
import subprocess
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
