#!/usr/bin/env python3
"""The browser viewer's decoding in slices, against decoding each frame in one go.

Streams each .pm at full speed (rate=0, morph=0) from a real pmstream-server into the viewer
in headless Chromium (SwiftShader WebGL), alternating the page parameter slice=0 (each
WebSocket frame, up to 256 kB, decoded in one go, as before slicing) and slice=8 (the default),
and prints the medians over --runs of: the longest decoding run without a turn for the page,
the turns it gave, the page's longest task (Long Tasks API) and its longest frame (uploads and
draw; with SwiftShader the GPU work is on the CPU too, so this is far longer than on a GPU).

  bench/viewer_slices_bench.py --build build/server/pmstream-build \\
      --server build/server/pmstream-server [--runs 3] MODEL.pm...

Needs chromium and client/web's npm packages (scripts/setup.sh installs both).
"""
import argparse
import os
import shutil
import statistics
import sys
import tempfile
import types

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "tools"))
import viewer_test  # noqa: E402  (its static web server and page visit)
from server_process import start_server, stop_server  # noqa: E402

FIELDS = ("longestSliceMs", "decodeTurns", "longestTaskMs", "longestDrawMs", "seconds")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", required=True)
    p.add_argument("--server", required=True)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("pm", nargs="+")
    args = p.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        sys.exit("viewer_slices_bench: no chromium (scripts/setup.sh installs it)")
    tmp = tempfile.mkdtemp(prefix="pm-viewer-bench-")
    models = os.path.join(tmp, "models")
    os.makedirs(models)
    names = []
    for i, pm in enumerate(args.pm):
        name = "m%d" % i
        shutil.copy(pm, os.path.join(models, name + ".pm"))
        names.append((name, pm))
    tools = types.SimpleNamespace(build=args.build, server=args.server, sample=None)
    web = viewer_test.WebServer()
    proc, port = start_server(tools, models, os.path.join(tmp, "server.log"))
    rows = []
    try:
        for name, pm in names:
            viewer_test.model_info(port, name)
            got = {0: [], 8: []}
            for _ in range(args.runs):
                for slice_ms in (0, 8):
                    r = web.visit(chromium, tmp, "server=ws://127.0.0.1:%d&model=%s&rate=0&morph=0"
                                  "&slice=%d" % (port, name, slice_ms), timeout=300)
                    if not r["ok"] or not r["checksumOk"]:
                        sys.exit("viewer_slices_bench: %s failed: %s" % (pm, r.get("error")))
                    got[slice_ms].append(r)
            med = {s: {f: statistics.median(r[f] or 0 for r in got[s]) for f in FIELDS} for s in got}
            rows.append((os.path.basename(pm), os.path.getsize(pm), got[8][0]["faces"], med))
    finally:
        stop_server(proc)
        web.close()
        shutil.rmtree(tmp, ignore_errors=True)
    print("| model | bytes | faces | longest decoding run, slice=0 -> 8 | turns (8) "
          "| longest task, 0 -> 8 | longest frame, 0 -> 8 | stream seconds, 0 -> 8 |")
    print("|---|---|---|---|---|---|---|---|")
    for model, size, faces, m in rows:
        a, b = m[0], m[8]
        print("| %s | %d | %d | %.0f -> %.0f ms (%.1fx) | %d | %.0f -> %.0f ms | %.0f -> %.0f ms "
              "| %.2f -> %.2f |"
              % (model, size, faces, a["longestSliceMs"], b["longestSliceMs"],
                 a["longestSliceMs"] / max(b["longestSliceMs"], 1e-9), b["decodeTurns"],
                 a["longestTaskMs"], b["longestTaskMs"], a["longestDrawMs"], b["longestDrawMs"],
                 a["seconds"], b["seconds"]))
    print("(medians of %d runs each, alternating)" % args.runs)


if __name__ == "__main__":
    main()
