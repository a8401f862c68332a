#!/usr/bin/env python3
"""Runs the browser client's own tests (client/web/test/, node's test runner): the JavaScript
decoder against files of the real pmstream-build and the real pmstream-client's decodes.

Usage: web_decoder_test.py --node EXE --build EXE --client EXE --sample PLY
Exit 0 pass, 1 fail, 77 skipped (client/web's npm packages not installed: scripts/setup.sh
runs npm ci). PMSTREAM_TEST_MESHES, when set, adds the real-mesh corpus.
"""

import argparse
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
WEB = os.path.normpath(os.path.join(HERE, "..", "..", "client", "web"))
SKIP = 77


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for name in ("node", "build", "client", "sample"):
        p.add_argument("--" + name, required=True)
    args = p.parse_args()
    if not os.path.exists(os.path.join(WEB, "node_modules", "three", "package.json")):
        print("skipped: client/web's npm packages are not installed (scripts/setup.sh runs npm ci)")
        return SKIP
    env = dict(os.environ, PM_BUILD=args.build, PM_CLIENT=args.client, PM_SAMPLE=args.sample)
    tests = sorted(os.path.join("test", f) for f in os.listdir(os.path.join(WEB, "test"))
                   if f.endswith(".test.js"))
    if not tests:
        print("FAIL: no tests in client/web/test")
        return 1
    return subprocess.run([args.node, "--test", *tests], cwd=WEB, env=env).returncode


if __name__ == "__main__":
    sys.exit(main())
