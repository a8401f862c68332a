#!/usr/bin/env python3
"""Streaming-server benchmark: pmstream-server against nginx on the same .pm bytes.

For each K in --clients (default 1,100,1000) it runs, in the same run on the same machine:
  nginx  + wrk                     : the .pm file as a static file over HTTP (the peer),
                                   with keep-alive and with a new connection per request
                                   ("Connection: close"), the peers of the WebSocket runs
                                   that reuse connections and that connect per stream
  pmstream-server + wrk            : the same file from GET /v1/models/{id}.pm
  pmstream-server + pmstream-client load --discard : WebSocket streams (the product path)
  pmstream-server + pmstream-client load --discard --reuse-connection : the same streams one
                                   after another on one WebSocket per session (keep_open,
                                   PROTOCOL.md 6.7), as wrk reuses keep-alive connections
  pmstream-server + pmstream-client load           : streams decoded and verified
and prints one table: throughput, requests or streams per second, latency percentiles, server
CPU seconds and peak resident memory. Then it measures the server's resident memory per idle
session (sessions held open at a 1 byte/s cap) and the upgrade-to-base-mesh latency at 100
sessions: client side (connect included) from the load client, server side (upgrade or stream
message -> base mesh written) from the server's pmstream_base_latency_seconds histogram, whose
buckets are read before and after each WebSocket run.

  bench/server_bench.py --build build --pm out/bunny.pm [--clients 1,100,1000] [--seconds 10]
                        [--skip-decode] [--skip-reuse] [--server-args "..."]

Only the Python standard library; nginx and wrk come from Debian (scripts/setup.sh --bench).
The load generators share the two cores with the server, as in any single-machine run: the
table reports the generators' CPU time too, so their share is visible.
"""
import argparse
import json
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url, timeout=20.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=1) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.1)
    raise RuntimeError(f"{url} did not answer within {timeout} s")


def proc_cpu_seconds(pid):
    """utime + stime of a process and its reaped children, from /proc."""
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    return (int(fields[11]) + int(fields[12])) / ticks


def proc_rss_kib(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def tree_pids(pid):
    """pid and its children (nginx workers)."""
    out = [pid]
    try:
        kids = open(f"/proc/{pid}/task/{pid}/children").read().split()
        for k in kids:
            out += tree_pids(int(k))
    except OSError:
        pass
    return out


def tree_cpu(pid):
    return sum(proc_cpu_seconds(p) for p in tree_pids(pid))


def tree_rss(pid):
    return sum(proc_rss_kib(p) for p in tree_pids(pid))


class Sampler:
    """Peak RSS of a process tree, sampled while a run goes on."""

    def __init__(self, pid):
        self.pid = pid
        self.peak = tree_rss(pid)

    def sample(self):
        self.peak = max(self.peak, tree_rss(self.pid))


WRK_LUA = """
done = function(summary, latency, requests)
  io.write(string.format('{"requests":%d,"bytes":%d,"duration_us":%d,"errors":%d,' ..
    '"p50_us":%d,"p90_us":%d,"p99_us":%d,"max_us":%d}\\n',
    summary.requests, summary.bytes, summary.duration,
    summary.errors.connect + summary.errors.read + summary.errors.write +
    summary.errors.status + summary.errors.timeout,
    latency:percentile(50), latency:percentile(90), latency:percentile(99), latency.max))
end
"""


def run_measured(cmd, server_pid, seconds_hint):
    """Runs cmd to completion, sampling the server; returns (stdout, server cpu s, peak rss KiB,
    generator cpu s)."""
    sampler = Sampler(server_pid)
    cpu0 = tree_cpu(server_pid)
    r0 = os.times()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while p.poll() is None:
        sampler.sample()
        time.sleep(0.2)
    out, err = p.communicate()
    r1 = os.times()
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {err.strip()[-500:]}")
    gen_cpu = (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system)
    return out, tree_cpu(server_pid) - cpu0, sampler.peak, gen_cpu


def wrk(url, clients, seconds, server_pid, lua_path, new_connection=False):
    threads = min(2, clients)
    cmd = ["wrk", "-t", str(threads), "-c", str(clients), "-d", f"{seconds}s", "--latency",
           "-s", lua_path, url] + (["-H", "Connection: close"] if new_connection else [])
    out, cpu, rss, gen_cpu = run_measured(cmd, server_pid, seconds)
    line = [l for l in out.splitlines() if l.startswith("{")][-1]
    j = json.loads(line)
    secs = j["duration_us"] / 1e6
    return {
        "throughput": j["bytes"] / secs, "per_s": j["requests"] / secs, "ok": j["requests"],
        "failed": j["errors"], "p50": j["p50_us"] / 1e3, "p99": j["p99_us"] / 1e3,
        "max": j["max_us"] / 1e3, "server_cpu": cpu, "server_rss": rss, "gen_cpu": gen_cpu,
    }


def server_histogram(port, name):
    """Cumulative bucket counts {le: count} of one histogram on the server's /metrics ({} if
    the server does not answer: the run itself then reports the error)."""
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5) as r:
            text = r.read().decode()
    except OSError:
        return {}
    out = {}
    for m in re.finditer(name + r'_bucket\{le="([^"]+)"\} (\d+)', text):
        out[float("inf") if m.group(1) == "+Inf" else float(m.group(1))] = int(m.group(2))
    return out


def histogram_quantile(before, after, q):
    """q-quantile in ms of the observations between two snapshots, interpolated within the
    bucket as Prometheus' histogram_quantile does; None without observations."""
    bounds = sorted(after)
    counts = [after[b] - before.get(b, 0) for b in bounds]
    total = counts[-1] if counts else 0
    if total == 0:
        return None
    rank = q * total
    prev_bound, prev_count = 0.0, 0
    for b, c in zip(bounds, counts):
        if c >= rank:
            if b == float("inf"):
                return prev_bound * 1e3
            return (prev_bound + (b - prev_bound) * (rank - prev_count) / max(1, c - prev_count)) * 1e3
        prev_bound, prev_count = b, c
    return None


def load(client, url, clients, seconds, server_pid, discard, extra=(), metrics_port=None):
    cmd = [client, "load", url, "--clients", str(clients), "--duration", str(seconds),
           "--json"] + (["--discard"] if discard else []) + list(extra)
    hist0 = server_histogram(metrics_port, "pmstream_base_latency_seconds") if metrics_port else {}
    out, cpu, rss, gen_cpu = run_measured(cmd, server_pid, seconds)
    hist1 = server_histogram(metrics_port, "pmstream_base_latency_seconds") if metrics_port else {}
    j = json.loads(out[out.index("{"):])
    full = j["latency_ms"].get("full", {})
    srv_base = histogram_quantile(hist0, hist1, 0.99) if hist1 else None
    n = hist1.get(float("inf"), 0) - hist0.get(float("inf"), 0) if hist1 else 0
    within_20 = (hist1.get(0.02, 0) - hist0.get(0.02, 0)) / n if n else None
    return {
        "server_base_p99": srv_base, "server_base_within_20ms": within_20,
        "connections": j.get("connections", 0),
        "throughput": j["throughput_bytes_per_s"], "per_s": j["sessions_ok"] / j["seconds"],
        "ok": j["sessions_ok"], "failed": j["sessions_failed"], "p50": full.get("p50", 0),
        "p99": full.get("p99", 0), "max": full.get("max", 0), "server_cpu": cpu,
        "server_rss": rss, "gen_cpu": j.get("cpu_seconds", gen_cpu),
        "base_p99": j["latency_ms"].get("base", {}).get("p99", 0),
    }


NGINX_CONF = """
worker_processes 2;
daemon off;
pid {tmp}/nginx.pid;
error_log {tmp}/nginx-error.log warn;
events {{ worker_connections 4096; }}
http {{
  access_log off;
  sendfile on;
  tcp_nopush on;
  keepalive_requests 1000000;
  client_body_temp_path {tmp}/body;
  proxy_temp_path {tmp}/proxy;
  fastcgi_temp_path {tmp}/fastcgi;
  uwsgi_temp_path {tmp}/uwsgi;
  scgi_temp_path {tmp}/scgi;
  types {{ application/octet-stream pm; }}
  server {{
    listen 127.0.0.1:{port};
    root {root};
  }}
}}
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build", help="build folder with server/ and client/")
    ap.add_argument("--pm", required=True, help="the .pm file to serve")
    ap.add_argument("--clients", default="1,100,1000")
    ap.add_argument("--seconds", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2, help="server threads and nginx workers")
    ap.add_argument("--idle-sessions", type=int, default=1000)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--server-args", default="",
                    help="more pmstream-server options, e.g. \"--frame-time 0 --frame-bytes 64k\"")
    # nginx runs with access_log off (NGINX_CONF): by default the server logs no line per
    # stream either, so that both serve without a per-request log; "info" measures it.
    ap.add_argument("--server-log-level", default="warn",
                    help="pmstream-server --log-level (default warn: no session_end line per stream)")
    ap.add_argument("--skip-decode", action="store_true",
                    help="leave out the decode+verify rows (client-CPU bound on large models)")
    ap.add_argument("--skip-reuse", action="store_true",
                    help="leave out the reused-connection rows")
    args = ap.parse_args()

    server_exe = os.path.join(args.build, "server", "pmstream-server")
    client_exe = os.path.join(args.build, "client", "pmstream-client")
    for exe in (server_exe, client_exe):
        if not os.access(exe, os.X_OK):
            sys.exit(f"missing {exe}: build it first (cmake --build {args.build})")
    for tool in ("nginx", "wrk"):
        if not shutil.which(tool) and not os.path.exists(f"/usr/sbin/{tool}"):
            sys.exit(f"missing {tool}: scripts/setup.sh --bench installs it")
    nginx_exe = shutil.which("nginx") or "/usr/sbin/nginx"

    tmp = tempfile.mkdtemp(prefix="pm-server-bench-")
    os.chmod(tmp, 0o755)  # nginx workers run as an unprivileged user when started as root
    models = os.path.join(tmp, "models")
    os.makedirs(models)
    for d in ("body", "proxy", "fastcgi", "uwsgi", "scgi"):
        os.makedirs(os.path.join(tmp, d))
    model_id = os.path.splitext(os.path.basename(args.pm))[0]
    shutil.copy(args.pm, os.path.join(models, model_id + ".pm"))
    size = os.path.getsize(args.pm)
    lua = os.path.join(tmp, "report.lua")
    open(lua, "w").write(WRK_LUA)

    sport, nport = free_port(), free_port()
    open(os.path.join(tmp, "nginx.conf"), "w").write(
        NGINX_CONF.format(tmp=tmp, port=nport, root=models))
    server = subprocess.Popen([server_exe, "--models", models, "--listen", f"127.0.0.1:{sport}",
                               "--threads", str(args.threads), "--max-sessions", "100000",
                               "--max-sessions-per-ip", "100000",
                               "--log-level", args.server_log_level] + args.server_args.split(),
                              stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp, "server.log"), "w"))
    nginx = subprocess.Popen([nginx_exe, "-c", os.path.join(tmp, "nginx.conf"), "-p", tmp],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows, extra = [], {}
    try:
        wait_http(f"http://127.0.0.1:{sport}/healthz")
        wait_http(f"http://127.0.0.1:{nport}/{model_id}.pm")
        ws = f"ws://127.0.0.1:{sport}/v1/stream/{model_id}"
        # Memory per idle session, first, on the fresh server (after the runs below its RSS sits
        # at their high-water mark and new sessions reuse freed memory): sessions held open at
        # 1 byte/s after their first chunk.
        idle = args.idle_sessions
        rss0 = proc_rss_kib(server.pid)
        p = subprocess.Popen([client_exe, "load", ws, "--clients", str(idle), "--duration", "12",
                              "--rate", "1", "--discard", "--json"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(8)
        rss1 = proc_rss_kib(server.pid)
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
        extra["idle_sessions"] = idle
        extra["idle_rss_kib_before"] = rss0
        extra["idle_rss_kib_with_sessions"] = rss1
        extra["idle_kib_per_session"] = (rss1 - rss0) / idle
        for k in [int(x) for x in args.clients.split(",")]:
            runs = [
                ("nginx static + wrk", nginx.pid,
                 lambda: wrk(f"http://127.0.0.1:{nport}/{model_id}.pm", k, args.seconds, nginx.pid, lua)),
                ("nginx static + wrk, new conn", nginx.pid,
                 lambda: wrk(f"http://127.0.0.1:{nport}/{model_id}.pm", k, args.seconds, nginx.pid, lua,
                             new_connection=True)),
                ("pmstream HTTP .pm + wrk", server.pid,
                 lambda: wrk(f"http://127.0.0.1:{sport}/v1/models/{model_id}.pm", k, args.seconds,
                             server.pid, lua)),
                ("pmstream WS stream, discard", server.pid,
                 lambda: load(client_exe, ws, k, args.seconds, server.pid, True,
                              metrics_port=sport)),
                ("pmstream WS reused conn, discard", server.pid,
                 lambda: load(client_exe, ws, k, args.seconds, server.pid, True,
                              ["--reuse-connection"], metrics_port=sport)),
                ("pmstream WS stream, decode+verify", server.pid,
                 lambda: load(client_exe, ws, k, args.seconds, server.pid, False,
                              metrics_port=sport)),
            ]
            if args.skip_decode:
                runs = [r for r in runs if "decode" not in r[0]]
            if args.skip_reuse:
                runs = [r for r in runs if "reused" not in r[0]]
            for name, _, fn in runs:
                try:
                    r = fn()
                except RuntimeError as e:
                    r = {"error": str(e)}
                r.update(name=name, clients=k)
                rows.append(r)
                print(f"  done: K={k} {name}", file=sys.stderr)

        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{sport}/metrics", timeout=2) as r:
                extra["metrics_tail"] = [l for l in r.read().decode().splitlines()
                                         if l.startswith("pmstream_") and "bucket" not in l][:40]
        except OSError:
            pass
    finally:
        server.send_signal(signal.SIGTERM)
        nginx.send_signal(signal.SIGQUIT)
        for p in (server, nginx):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()

    if args.json:
        print(json.dumps({"file_bytes": size, "rows": rows, **extra}, indent=1))
        return
    print(f"file: {args.pm} ({size} bytes), {args.seconds} s per run, server threads / nginx "
          f"workers: {args.threads}, machine: {os.cpu_count()} cores")
    hdr = f"| {'K':>4} | {'run':<34} | {'MB/s':>8} | {'vs nginx':>8} | {'req|streams/s':>13} | " \
          f"{'ok':>7} | {'failed':>6} | {'p50 ms':>7} | {'p99 ms':>7} | {'srv CPU s':>9} | " \
          f"{'srv peak RSS MiB':>16} | {'gen CPU s':>9} |"
    print(hdr)
    print("|" + "|".join("-" * (len(c)) for c in hdr.split("|")[1:-1]) + "|")
    # Each run against the nginx run that uses connections the same way: keep-alive for wrk
    # and reused WebSocket connections, a new connection per request for the WebSocket runs
    # that connect per stream (wrk with "Connection: close").
    nginx_tp = {}
    for r in rows:
        if r["name"].startswith("nginx") and "throughput" in r:
            nginx_tp[(r["clients"], "new conn" in r["name"])] = r["throughput"]
    for r in rows:
        if "error" in r:
            print(f"| {r['clients']:>4} | {r['name']:<34} | error: {r['error'][:120]}")
            continue
        new_conn = "new conn" in r["name"] or (r["name"].startswith("pmstream WS")
                                               and "reused" not in r["name"])
        peer = nginx_tp.get((r["clients"], new_conn))
        ratio = r["throughput"] / peer if peer else 0
        print(f"| {r['clients']:>4} | {r['name']:<34} | {r['throughput'] / 1e6:8.1f} | "
              f"{ratio:8.2f} | {r['per_s']:13.1f} | {r['ok']:>7} | {r['failed']:>6} | "
              f"{r['p50']:7.2f} | {r['p99']:7.2f} | {r['server_cpu']:9.2f} | "
              f"{r['server_rss'] / 1024:16.1f} | {r['gen_cpu']:9.2f} |")
    if "idle_kib_per_session" in extra:
        print(f"idle sessions: {extra['idle_sessions']}, server RSS {extra['idle_rss_kib_before']} KiB "
              f"-> {extra['idle_rss_kib_with_sessions']} KiB, "
              f"{extra['idle_kib_per_session']:.1f} KiB per idle session")
    for r in rows:
        if r.get("base_p99") and r["clients"] == 100:
            connect = "stream message to base" if "reused" in r["name"] else "connect included"
            srv = r.get("server_base_p99")
            within = r.get("server_base_within_20ms")
            print(f"time to base mesh at 100 sessions, p99: client side ({connect}) "
                  f"{r['base_p99']:.2f} ms, server side (upgrade or stream message -> base "
                  f"written) {srv if srv is None else round(srv, 2)} ms"
                  + (f", {within * 100:.1f} % within 20 ms" if within is not None else "")
                  + f" ({r['name']}, {r['connections']} connections for {r['ok']} streams)")
    for l in extra.get("metrics_tail", []):
        print("  " + l)


if __name__ == "__main__":
    main()
