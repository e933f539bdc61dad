#!/usr/bin/python3
"""Soak and fault test: a real tryon-server under a mixed gRPC load for N seconds (issue 18).

Usage:
  scripts/soak.py --server-binary build/tryon-server --cli build/tryon \\
      --stubs build/tests/e2e/pystubs [--data ../shared/data] [--seconds 600] [--out REPORT.json] \\
      [--workers 2] [--clients 4] [--sample-seconds 10] [--seed 1] [--warm-heap-mb MB] [--work DIR]

--workers is the server's worker threads, --clients the load's Python threads.

Run it with Debian's /usr/bin/python3 (python3-grpcio, python3-protobuf). Exit 0 when the verdict
passes, 1 when it fails, 2 on bad usage or when the set-up itself fails.

What it does, all on 127.0.0.1:
- makes its own meshes (tubes written as OBJ here, encoded to Draco by `tryon convert`): small
  (1.9k triangles), medium (15k) and large (51k) sleeves, each with a straight reference, bent
  poses and several graded targets (distinct targets so the factorization cache keeps missing
  and evicting); a "slow job" (a medium target smoothed 1000 times, ~0.3 s whatever the caches
  hold) is the blocker wherever a job must wait behind another;
- starts tryon-server (tests/e2e/e2e_support.py's ServerProcess) with a token file for three
  tenants (shop-a, shop-b, shop-c), --tenant-max-queued / --tenant-max-running / --queue-size small
  enough to be hit, small caches and job retention (so every bounded store fills and evicts early
  in the run: a steady state whose memory must stay flat), and before the clock starts runs
  every target once (the caches fill) and one adapt_body (the template's adapter is built);
- drives, from --clients Python threads (grpcio), for 85% of --seconds: transfer jobs by Run,
  Submit+Watch, Submit+Get polling, several poses, meshes by asset hash (re-uploaded when
  evicted), asset uploads, Get of finished jobs; cancels of running jobs (Cancel RPC, and a Run
  call cancelled by its client) and of queued ones; expiring deadlines (timeout_ms of a running and
  of a queued job, and a gRPC deadline); bad inputs (garbage, truncated and bit-flipped Draco,
  unknown assets, bad fields, topology mismatch, bad uploads) expecting INVALID_ARGUMENT /
  NOT_FOUND; bursts over the tenant limit and floods of the whole queue expecting
  RESOURCE_EXHAUSTED; no, wrong and malformed tokens expecting UNAUTHENTICATED; another tenant's
  job ids and assets expecting NOT_FOUND; with --data holding ANSUR II and MakeHuman also
  adapt_body and Predict (and their bad inputs), else the report says they were skipped;
- samples the server's RSS, open file descriptors and threads from /proc/PID every
  --sample-seconds (and queue depth, busy workers and cache bytes from /metrics);
- when the load stops: every accepted job must have reached SUCCEEDED / FAILED / CANCELLED (seen
  on its stream or by Get); the client channels are closed and the idle server's descriptors and
  threads must be back to their start values within a small margin;
- then SIGKILLs the server while jobs are in flight: each of their clients must be answered with
  UNAVAILABLE (or another transport error) well before its deadline, a call right after the kill
  must fail fast with UNAVAILABLE; restarts a server on the same port and checks that new jobs
  succeed, on the old channels (reconnect) and on new ones; the mixed load then goes on against
  the restarted server until --seconds are over (same checks, its jobs must end too), and that
  server must exit 0 on SIGTERM.

The report (printed, and written as JSON to --out) has: requests by kind, responses by status
code (overall, by RPC method, by kind), latency p50/p99 per kind, RSS (and fds, threads) every
sample, RSS growth after the first 20% of the run, fds and threads at start and idle at the end,
hung jobs, the kill/restart figures and a PASS/FAIL verdict with the reasons.
"""

import argparse
import collections
import hashlib
import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import urllib.request

sys.dont_write_bytecode = True  # no __pycache__ in the source tree (tests/e2e, the stubs)
HERE = os.path.dirname(os.path.abspath(__file__))
E2E_DIR = os.path.join(HERE, "..", "tests", "e2e")
sys.path.insert(0, E2E_DIR)
import e2e_support  # noqa: E402

grpc = pb = tryon_pb2_grpc = health_pb2 = health_pb2_grpc = None  # imported in main()

# ---------------------------------------------------------------------------------------------
# Server configuration and thresholds

TENANTS = {"shop-a": "soak-alpha-token", "shop-b": "soak-beta-token", "shop-c": "soak-gamma-token"}
BURST_TENANT = "shop-c"      # the tenant whose bursts go over --tenant-max-queued
TENANT_MAX_QUEUED = 3        # a burst of 6 large jobs must be refused some
TENANT_MAX_RUNNING = 1       # with 2 workers and 3 tenants this limit decides who runs
QUEUE_SIZE = 5               # below 2 tenants x 3: a flood by two tenants fills the queue
# Finished jobs kept: fills in the first seconds, then evicts. Retention is bounded by count (and
# age), not bytes: a retained job keeps its request's and its result's meshes (a large job here
# ~2.4 MB), so this bound sets most of the server's steady-state memory.
JOB_RETENTION = 64
SOLVER_CACHE_MB = 48         # ~2 large factorizations: large targets keep missing and evicting
ASSET_CACHE_MB = 8           # the uploads churn through it (the decoded cache is a quarter)

# RSS after the first 20% of the run may grow at most this much (the figure: after the
# first 2 minutes of 10). Judged on medians of windows of samples, not on two single samples:
# the median of the samples in [20%, 30%] of the run against the median of the last 10% of the
# load. Under glibc's defaults (--warm-heap-mb 0) RSS swings +-4% between samples with what is in
# flight, so two single samples would differ by 5% with no leak at all; a leak moves the median of
# the last window, noise does not. With the server's default --warm-heap-mb 256 (one arena, never
# trimmed) RSS is the heap's high-water mark and stays flat unless the working set outgrows the
# warm heap: the check then only sees a leak once it is larger than that slack.
RSS_GROWTH_LIMIT = 0.05
# The idle server at the end may have at most this many more descriptors / threads than the idle
# server at the start. Start and end are both measured with no client connected; gRPC keeps a
# few lazily created objects (its executor and timer threads, an epoll or event fd) after the
# first calls, which is not a leak. A leak of one descriptor per job would be thousands here.
FD_MARGIN = 6
THREAD_MARGIN = 6
# Every call carries a deadline; these are far above the slowest job here (a 100k-triangle
# factorization, ~0.4 s alone, a few seconds on a loaded 2-core machine behind a full queue).
STREAM_TIMEOUT_S = 60
UNARY_TIMEOUT_S = 20
# An accepted job still not final this long after the load stopped is hung.
SETTLE_TIMEOUT_S = 60
# After the SIGKILL every in-flight client must have its error within this (its deadline is
# STREAM_TIMEOUT_S); a call on the dead server must fail within FAST_FAIL_S.
KILL_ANSWER_S = 10
FAST_FAIL_S = 5
# Transport errors a client may see when the server dies under it.
KILL_CODES = ("UNAVAILABLE", "INTERNAL", "UNKNOWN", "CANCELLED")

FINAL_STATES = ("SUCCEEDED", "FAILED", "CANCELLED")
CHUNK = 64 * 1024

# ---------------------------------------------------------------------------------------------
# Meshes


def tube(around, along, radius, length, bend=0.0, wrinkle=0.0, twist=0.0):
    """A sleeve: `around` x (`along`+1) vertex rings, bent above the elbow (half the length) by
    up to `bend` radians about z, with radial folds of relative depth `wrinkle` and a twist."""
    verts = []
    elbow = 0.5 * length
    for j in range(along + 1):
        y = length * j / along
        for i in range(around):
            a = 2 * math.pi * i / around + twist * y / length
            r = radius * (1 + wrinkle * math.exp(-((y - elbow) / (0.12 * length)) ** 2)
                          * math.sin(2 * math.pi * y / (0.04 * length)))
            x, z, yy = r * math.cos(a), r * math.sin(a), y
            if bend and y > elbow:
                t = min(1.0, (y - elbow) / (0.5 * length))
                ang = bend * t * t * (3 - 2 * t)
                dy = y - elbow
                x, yy = math.cos(ang) * x - math.sin(ang) * dy, elbow + math.sin(ang) * x + math.cos(ang) * dy
            verts.append((x, yy, z))
    faces = []
    for j in range(along):
        for i in range(around):
            a, b = j * around + i, j * around + (i + 1) % around
            faces.append((a, b, b + around))
            faces.append((a, b + around, a + around))
    return verts, faces


class Meshes:
    """Draco bytes of every mesh the load sends, made once by the CLI."""

    SIZES = {"S": (24, 40), "M": (64, 120), "L": (128, 200)}
    TARGETS = {"S": 3, "M": 4, "L": 6}

    def __init__(self, cli, work):
        self.cli, self.work = cli, work
        self.ref, self.poses, self.targets, self.counts = {}, {}, {}, {}
        for size, (around, along) in self.SIZES.items():
            self.ref[size] = self.encode(size + "_ref", tube(around, along, 50, 600))
            self.poses[size] = [
                self.encode(size + "_pose0", tube(around, along, 50, 600, bend=1.1, wrinkle=0.05)),
                self.encode(size + "_pose1", tube(around, along, 50, 600, bend=0.5, twist=0.3))]
            self.targets[size] = [
                self.encode("%s_target%d" % (size, k),
                            tube(around, along, 56 + 3 * k, 640 + 15 * k, twist=0.02 * k))
                for k in range(self.TARGETS[size])]
            self.counts[size] = ((along + 1) * around, 2 * along * around)
        # Distinct medium meshes uploaded again and again: they churn through the asset cache.
        around, along = self.SIZES["M"]
        self.churn = [self.encode("churn%d" % k, tube(around, along, 52 + k, 610 + 2 * k))
                      for k in range(12)]
        # One small mesh per tenant that only that tenant uploads (the cross-tenant asset check).
        around, along = self.SIZES["S"]
        self.private = {tenant: self.encode("private_" + tenant, tube(around, along, 70 + 2 * k, 650))
                        for k, tenant in enumerate(TENANTS)}

    def encode(self, name, mesh):
        verts, faces = mesh
        obj = os.path.join(self.work, name + ".obj")
        drc = os.path.join(self.work, name + ".drc")
        with open(obj, "w") as f:
            f.write("".join("v %.6f %.6f %.6f\n" % v for v in verts))
            f.write("".join("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in faces))
        proc = subprocess.run([self.cli, "convert", obj, drc], capture_output=True, text=True,
                              env=e2e_support.CHILD_ENV, timeout=120)
        if proc.returncode != 0:
            raise RuntimeError("tryon convert %s: %s" % (obj, proc.stderr))
        os.remove(obj)
        with open(drc, "rb") as f:
            return f.read()


# ---------------------------------------------------------------------------------------------
# Bookkeeping


def percentile(values, q):
    """Nearest-rank percentile; None for no values."""
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, max(0, int(math.ceil(q / 100.0 * len(s))) - 1))]


def median(values):
    s = sorted(values)
    k = len(s) // 2
    return s[k] if len(s) % 2 else round((s[k - 1] + s[k]) / 2, 2)


def summary(values):
    if not values:
        return {"n": 0}
    return {"n": len(values), "p50": round(percentile(values, 50), 2),
            "p99": round(percentile(values, 99), 2), "max": round(max(values), 2)}


class Stats:
    def __init__(self):
        self.lock = threading.Lock()
        self.requests = collections.Counter()            # action kind -> count
        self.codes = collections.Counter()               # every RPC's status code
        self.by_method = collections.defaultdict(collections.Counter)
        self.by_kind = collections.defaultdict(collections.Counter)
        self.latency = collections.defaultdict(list)     # kind -> ms of its OK outcomes
        self.figures = collections.defaultdict(list)     # named measurements (ms)
        self.counters = collections.Counter()            # named events
        self.unexpected = []
        self.unexpected_count = 0
        self.errors = []                                 # exceptions inside actions
        self.t0 = time.monotonic()                       # the load's start, once it starts

    def rpc(self, method, code):
        with self.lock:
            self.codes[code] += 1
            self.by_method[method][code] += 1

    def outcome(self, kind, code, ms=None, allowed=("OK",), detail=""):
        """One action's outcome: its code must be among `allowed`; its latency is kept when OK."""
        with self.lock:
            self.requests[kind] += 1
            self.by_kind[kind][code] += 1
            if ms is not None and code == "OK":
                self.latency[kind].append(ms)
        if code not in allowed:
            self.bad(kind, "got %s, expected %s: %s" % (code, "/".join(allowed), detail))

    def bad(self, kind, message):
        with self.lock:
            self.unexpected_count += 1
            if len(self.unexpected) < 60:
                self.unexpected.append({"t": round(time.monotonic() - self.t0, 1), "kind": kind,
                                        "what": message[:400]})

    def count(self, name, n=1):
        with self.lock:
            self.counters[name] += n

    def figure(self, name, value):
        with self.lock:
            self.figures[name].append(value)


class JobBook:
    """Every job a server accepted (a job id came back) and what became of it."""

    def __init__(self):
        self.lock = threading.Lock()
        self.jobs = {}

    def accepted(self, job_id, tenant, kind, server_gen):
        with self.lock:
            self.jobs.setdefault(job_id, {"tenant": tenant, "kind": kind, "final": None,
                                          "via": None, "gen": server_gen, "killed": False,
                                          "start_ms": None, "end_ms": None,
                                          "t": time.monotonic()})

    def final(self, job_id, state, via):
        with self.lock:
            job = self.jobs.get(job_id)
            if job is not None and job["final"] is None:
                job["final"], job["via"] = state, via

    def interval(self, job_id, start_ms, end_ms):
        with self.lock:
            job = self.jobs.get(job_id)
            if job is not None:
                job["start_ms"], job["end_ms"] = start_ms, end_ms

    def killed(self, job_id):
        with self.lock:
            if job_id in self.jobs:
                self.jobs[job_id]["killed"] = True

    def open_jobs(self, gen):
        with self.lock:
            return [(i, j["tenant"]) for i, j in self.jobs.items()
                    if j["final"] is None and j["gen"] == gen and not j["killed"]]

    def recent(self, tenant, rng, state=None):
        with self.lock:
            ids = [i for i, j in list(self.jobs.items())[-60:]
                   if j["tenant"] == tenant and j["gen"] == 0 and (state is None or j["final"] == state)]
        return rng.choice(ids) if ids else None


# ---------------------------------------------------------------------------------------------
# The server


def proc_figures(pid):
    """RSS (MiB), open descriptors and threads of a process from /proc."""
    rss = threads = None
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1]) / 1024.0
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
    fds = len(os.listdir("/proc/%d/fd" % pid))
    return rss, fds, threads


def thread_names(pid):
    """How many threads of each name (/proc/PID/task/*/comm)."""
    names = collections.Counter()
    for tid in os.listdir("/proc/%d/task" % pid):
        try:
            with open("/proc/%d/task/%s/comm" % (pid, tid)) as f:
                names[f.read().strip()] += 1
        except OSError:
            pass
    return dict(sorted(names.items()))


def scrape(metrics_port):
    """A few gauges and counters from /metrics: {name{labels}: value}."""
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    with opener.open("http://127.0.0.1:%d/metrics" % metrics_port, timeout=10) as r:
        text = r.read().decode()
    out = {}
    for line in text.splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, _, value = line.rpartition(" ")
        if name.startswith(("tryon_queue_depth", "tryon_workers", "tryon_cache_bytes",
                            "tryon_cache_evictions_total", "tryon_jobs_total",
                            "tryon_rpc_rejected_total", "tryon_cache_entries")):
            try:
                out[name] = float(value)
            except ValueError:
                pass
    return out


class Server:
    def __init__(self, binary, args, work, name):
        self.binary, self.args, self.work, self.name = binary, list(args), work, name
        self.process = e2e_support.ServerProcess(binary, self.args)
        self.pid = self.process.proc.pid

    @property
    def address(self):
        return self.process.address

    def alive(self):
        return self.process.proc.poll() is None

    def figures(self):
        return proc_figures(self.pid)

    def metrics(self):
        return scrape(self.process.metrics_port)

    def save_log(self):
        path = os.path.join(self.work, self.name + ".log")
        text = self.process.output()
        with open(path, "w") as f:
            f.write(text)
        levels = collections.Counter()
        for line in text.splitlines():
            parts = line.split(" ", 2)
            if len(parts) >= 2:
                levels[re.sub(r"\x1b\[[0-9;]*m", "", parts[1])] += 1
        self.log_levels = dict(levels.most_common())
        return path

    def kill(self):
        os.kill(self.pid, signal.SIGKILL)
        self.process.proc.wait(timeout=30)
        self.process.reader.join(timeout=5)

    def stop(self):
        return self.process.stop(timeout=60)


# ---------------------------------------------------------------------------------------------
# gRPC helpers


def code_name(code):
    return code.name if code is not None else "OK"


def new_channel(address):
    return grpc.insecure_channel(address, options=[
        ("grpc.enable_http_proxy", 0),
        ("grpc.max_receive_message_length", 64 << 20),
        ("grpc.max_send_message_length", 64 << 20),
        # Reconnect soon after the restart (gRPC's default backoff starts at 1 s, grows to 120 s).
        ("grpc.initial_reconnect_backoff_ms", 100),
        ("grpc.min_reconnect_backoff_ms", 100),
        ("grpc.max_reconnect_backoff_ms", 1000)])


def bearer(tenant):
    return (("authorization", "Bearer " + TENANTS[tenant]),)


def event_state(event):
    """The job state a final event means, or None for a non-final event."""
    kind = event.WhichOneof("event")
    if kind == "result":
        return "SUCCEEDED"
    if kind == "error":
        return "CANCELLED" if event.error.code_name == "CANCELLED" else "FAILED"
    return None


class Client:
    """One load thread's connection and helpers; every RPC is counted in Stats."""

    def __init__(self, soak, name, tenant, seed):
        self.soak, self.name, self.tenant = soak, name, tenant
        self.rng = random.Random(seed)
        self.stats, self.book, self.meshes = soak.stats, soak.book, soak.meshes
        self.reconnect()

    def reconnect(self):
        self.channel = new_channel(self.soak.server.address)
        self.stub = tryon_pb2_grpc.TryonStub(self.channel)
        self.health = health_pb2_grpc.HealthStub(self.channel)

    def close(self):
        self.channel.close()

    # --- calls --------------------------------------------------------------------------------

    def unary(self, method, request, tenant=None, metadata=None, timeout=UNARY_TIMEOUT_S):
        """(response or None, code name, details)."""
        md = bearer(tenant or self.tenant) if metadata is None else metadata
        try:
            response = getattr(self.stub, method)(request, metadata=md, timeout=timeout)
            self.stats.rpc(method, "OK")
            return response, "OK", ""
        except grpc.RpcError as e:
            code = code_name(e.code())
            self.stats.rpc(method, code)
            return None, code, e.details() or ""

    def put_asset(self, data, tenant=None, metadata=None, chunk=CHUNK):
        def chunks():
            for off in range(0, len(data), chunk):
                yield pb.AssetChunk(data=data[off:off + chunk])
        md = bearer(tenant or self.tenant) if metadata is None else metadata
        try:
            ref = self.stub.PutAsset(chunks(), metadata=md, timeout=UNARY_TIMEOUT_S)
            self.stats.rpc("PutAsset", "OK")
            return ref, "OK", ""
        except grpc.RpcError as e:
            code = code_name(e.code())
            self.stats.rpc("PutAsset", code)
            return None, code, e.details() or ""

    def stream(self, method, request, tenant=None, metadata=None, timeout=STREAM_TIMEOUT_S,
               on_event=None, kind=None):
        """Follows a Run or Watch stream: (events, code, details, call). Records the job as
        accepted (on its first event) and its final state and running interval."""
        tenant = tenant or self.tenant
        md = bearer(tenant) if metadata is None else metadata
        events = []
        call = getattr(self.stub, method)(request, metadata=md, timeout=timeout)
        code, details = "OK", ""
        try:
            for event in call:
                if not events and method == "Run":
                    self.book.accepted(event.job_id, tenant, kind or method, self.soak.gen)
                events.append(event)
                if on_event is not None:
                    on_event(event, call)
        except grpc.RpcError as e:
            code, details = code_name(e.code()), e.details() or ""
        self.stats.rpc(method, code)
        self.note_events(events)
        return events, code, details, call

    def note_events(self, events):
        if not events:
            return
        job_id = events[0].job_id
        state = event_state(events[-1])
        if state is not None:
            self.book.final(job_id, state, "stream")
            starts = [e.time_unix_ms for e in events if e.HasField("stage_started")]
            if starts:
                self.book.interval(job_id, starts[0], events[-1].time_unix_ms)

    def settle(self, job_id, tenant=None, limit_s=SETTLE_TIMEOUT_S):
        """Polls Get until the job is final; returns its state name (or NOT_FOUND, TIMEOUT)."""
        tenant = tenant or self.tenant
        end = time.monotonic() + limit_s
        delay = 0.02
        while True:
            status, code, _ = self.unary("Get", pb.GetRequest(job_id=job_id, omit_meshes=True),
                                         tenant=tenant)
            if code == "OK":
                state = pb.JobState.Name(status.state).replace("JOB_STATE_", "")
                if state in FINAL_STATES:
                    self.book.final(job_id, state, "get")
                    return state
            elif code == "NOT_FOUND":
                return "NOT_FOUND"
            elif code == "UNAVAILABLE" and not self.soak.server.alive():
                return "SERVER_DIED"   # reported as the server's death, not as hung jobs
            if time.monotonic() > end:
                return "TIMEOUT"
            time.sleep(delay)
            delay = min(0.25, delay * 1.5)

    def submit(self, request, kind, tenant=None):
        """(job_id or None, code, details)."""
        tenant = tenant or self.tenant
        response, code, details = self.unary("Submit", request, tenant=tenant)
        if code == "OK":
            self.book.accepted(response.job_id, tenant, kind, self.soak.gen)
            return response.job_id, code, details
        return None, code, details

    # --- requests -----------------------------------------------------------------------------

    def transfer(self, size, poses=1, target=None, timeout_ms=0, ref=None):
        m = self.meshes
        tgt = self.rng.choice(m.targets[size]) if target is None else target
        return pb.JobRequest(
            timeout_ms=timeout_ms, client_tag="soak-" + self.name,
            transfer=pb.TransferJob(
                source_reference=pb.MeshInput(draco=m.ref[size]) if ref is None else ref,
                source_deformed=[pb.MeshInput(draco=m.poses[size][i % 2]) for i in range(poses)],
                target=pb.MeshInput(draco=tgt) if isinstance(tgt, bytes) else tgt))

    def slow_job(self):
        """A job that holds its worker ~0.3 s (unloaded) whatever the caches hold: a medium mesh
        smoothed 1000 times (the smooth stage is not cached). The blocker of the flows that need
        a job to wait (a cached large transfer can finish in 20 ms, as fast as a burst's Submits
        arrive)."""
        request = self.transfer("M")
        request.transfer.options.smoothing = pb.SMOOTHING_TAUBIN
        request.transfer.options.smoothing_iterations = 1000
        return request

    def check_result(self, kind, events, size, poses=1):
        """A successful transfer's result: one mesh per pose, the target's counts."""
        result = events[-1].result
        nv, nf = self.meshes.counts[size]
        names = ["result"] if poses == 1 else ["result_%d" % i for i in range(poses)]
        got = [(r.name, r.num_vertices, r.num_faces, bool(r.draco)) for r in result.meshes]
        if got != [(n, nv, nf, True) for n in names]:
            self.stats.bad(kind, "result meshes %s, expected %s x (%d, %d)" % (got, names, nv, nf))

    def backoff(self, code):
        if code == "RESOURCE_EXHAUSTED":
            self.stats.count("backoff_after_resource_exhausted")
            time.sleep(self.rng.uniform(0.05, 0.3))


# ---------------------------------------------------------------------------------------------
# Actions: each sends one request pattern and checks its answer


def act_run(c, size, kind=None, poses=1):
    kind = kind or "transfer.run.%s" % size
    t = time.monotonic()
    events, code, details, _ = c.stream("Run", c.transfer(size, poses=poses), kind=kind)
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK", "RESOURCE_EXHAUSTED"), details)
    if code == "OK":
        c.check_result(kind, events, size, poses)
    c.backoff(code)


def act_run_small(c):
    act_run(c, "S")


def act_run_medium(c):
    act_run(c, "M")


def act_run_large(c):
    act_run(c, "L")


def act_run_poses(c):
    act_run(c, "M", kind="transfer.run.M.3poses", poses=3)


def tenant_assets(c):
    """This tenant's uploaded reference and target (small or medium), uploaded if needed."""
    size = c.rng.choice("SM")
    k = c.rng.randrange(len(c.meshes.targets[size]))
    return size, [("ref", c.meshes.ref[size]), ("target", c.meshes.targets[size][k])]


def act_run_asset(c):
    kind = "transfer.run.by_asset"
    size, items = tenant_assets(c)
    shas = {name: hashlib.sha256(data).hexdigest() for name, data in items}
    t = time.monotonic()
    for attempt in range(2):
        if attempt == 1 or c.rng.random() < 0.3:   # upload first now and then, always on a retry
            for name, data in items:
                ref, code, details = c.put_asset(data)
                if code != "OK" or ref.sha256 != shas[name]:
                    c.stats.outcome(kind, code, allowed=("OK",), detail="PutAsset: " + details)
                    return
        request = c.transfer(size, target=pb.MeshInput(asset_sha256=shas["target"]),
                             ref=pb.MeshInput(asset_sha256=shas["ref"]))
        events, code, details, _ = c.stream("Run", request, kind=kind)
        if code == "NOT_FOUND" and "asset" in details and attempt == 0:
            c.stats.count("asset_evicted_reuploaded")   # the documented answer: upload again
            continue
        break
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK", "RESOURCE_EXHAUSTED"), details)
    if code == "OK":
        c.check_result(kind, events, size)
    c.backoff(code)


def act_put_asset(c):
    kind = "asset.put"
    data = c.rng.choice(c.meshes.churn)
    t = time.monotonic()
    ref, code, details = c.put_asset(data)
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK",), details)
    if code == "OK" and (ref.sha256 != hashlib.sha256(data).hexdigest() or ref.size_bytes != len(data)):
        c.stats.bad(kind, "PutAsset answered %s / %d bytes" % (ref.sha256, ref.size_bytes))


def act_submit_watch(c):
    kind = "transfer.submit_watch"
    size = c.rng.choice("SM")
    t = time.monotonic()
    job_id, code, details = c.submit(c.transfer(size), kind)
    if job_id is not None:
        events, code, details, _ = c.stream("Watch", pb.WatchRequest(job_id=job_id))
        if code == "OK":
            c.check_result(kind, events, size)
        elif not events:
            c.settle(job_id)
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK", "RESOURCE_EXHAUSTED"), details)
    c.backoff(code)


def act_submit_get(c):
    kind = "transfer.submit_get"
    size = c.rng.choice("SM")
    t = time.monotonic()
    job_id, code, details = c.submit(c.transfer(size), kind)
    if job_id is None:
        c.stats.outcome(kind, code, None, ("RESOURCE_EXHAUSTED",), details)
        c.backoff(code)
        return
    state = c.settle(job_id)
    ms = (time.monotonic() - t) * 1e3
    if state != "SUCCEEDED":
        c.stats.outcome(kind, state, None, ("OK",), "job " + job_id)
        return
    status, code, details = c.unary("Get", pb.GetRequest(job_id=job_id))
    if code == "OK":
        nv, nf = c.meshes.counts[size]
        got = [(m.num_vertices, m.num_faces, bool(m.draco)) for m in status.result.meshes]
        if got != [(nv, nf, True)]:
            c.stats.bad(kind, "Get result %s" % got)
    c.stats.outcome(kind, code, ms, ("OK", "NOT_FOUND"), details)


def act_get_finished(c):
    kind = "get.finished_job"
    job_id = c.book.recent(c.tenant, c.rng, "SUCCEEDED")
    if job_id is None:
        return
    t = time.monotonic()
    status, code, details = c.unary("Get", pb.GetRequest(job_id=job_id, omit_meshes=c.rng.random() < 0.5))
    # NOT_FOUND: evicted by the retention bound (128 jobs), as documented.
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK", "NOT_FOUND"), details)
    if code == "NOT_FOUND":
        c.stats.count("get_finished_evicted")
    elif status.state != pb.JOB_STATE_SUCCEEDED:
        c.stats.bad(kind, "job %s was SUCCEEDED, Get says %s" % (job_id, pb.JobState.Name(status.state)))


def act_cancel_running(c):
    """Submit a large job, Watch it, Cancel it once it runs: the stream ends CANCELLED."""
    kind = "cancel.running"
    job_id, code, details = c.submit(c.transfer("L"), kind)
    if job_id is None:
        c.stats.outcome(kind, code, None, ("RESOURCE_EXHAUSTED",), details)
        c.backoff(code)
        return
    sent = {}

    def on_event(event, _call):
        if event.HasField("stage_started") and not sent:
            sent["t"] = time.monotonic()
            response, ccode, cdetails = c.unary("Cancel", pb.CancelRequest(job_id=job_id))
            sent["state"] = pb.JobState.Name(response.state) if ccode == "OK" else ccode
            if ccode != "OK" or response.state == pb.JOB_STATE_QUEUED:
                c.stats.bad(kind, "Cancel of running job %s answered %s %s" % (job_id, sent["state"], cdetails))

    events, code, details, _ = c.stream("Watch", pb.WatchRequest(job_id=job_id), on_event=on_event)
    if "t" in sent:
        c.stats.figure("cancel_running_to_final_ms", (time.monotonic() - sent["t"]) * 1e3)
    # OK: it finished before the cancel landed (counted in the outcome).
    c.stats.outcome(kind, code, None, ("CANCELLED", "OK"), details)
    if not events:
        c.settle(job_id)


def act_cancel_queued(c):
    """A slow job, then a small one of the same tenant: with --tenant-max-running 1 the small one
    waits; Cancel answers CANCELLED at once and its Get says CANCELLED."""
    kind = "cancel.queued"
    first, code, details = c.submit(c.slow_job(), kind + ".blocker")
    if first is None:
        c.stats.outcome(kind, code, None, ("RESOURCE_EXHAUSTED",), details)
        c.backoff(code)
        return
    second, code, details = c.submit(c.transfer("S"), kind)
    if second is not None:
        t = time.monotonic()
        response, code, details = c.unary("Cancel", pb.CancelRequest(job_id=second))
        c.stats.figure("cancel_rpc_ms", (time.monotonic() - t) * 1e3)
        state = pb.JobState.Name(response.state).replace("JOB_STATE_", "") if code == "OK" else code
        # Only CANCELLED is right unless the blocker already finished and the small one ran.
        if state != "CANCELLED":
            c.stats.count("cancel_queued_raced_" + state)
        if state == "QUEUED":
            c.stats.bad(kind, "Cancel of queued job %s left it QUEUED" % second)
        final = c.settle(second)
        c.stats.outcome(kind, final, None, ("CANCELLED", "SUCCEEDED"), "job " + second)
    else:
        c.stats.outcome(kind, code, None, ("RESOURCE_EXHAUSTED",), details)
    if c.rng.random() < 0.5:
        c.unary("Cancel", pb.CancelRequest(job_id=first))
    c.settle(first)


def act_cancel_run_stream(c):
    """A Run call cancelled by its client after `accepted`: the server cancels the job."""
    kind = "cancel.run_stream"

    def on_event(event, call):
        if event.HasField("accepted") or event.HasField("stage_started"):
            call.cancel()

    events, code, details, _ = c.stream("Run", c.transfer("L"), kind=kind, on_event=on_event)
    if not events:
        c.stats.outcome(kind, code, None, ("RESOURCE_EXHAUSTED",), details)
        c.backoff(code)
        return
    final = c.settle(events[0].job_id)
    c.stats.outcome(kind, final, None, ("CANCELLED", "SUCCEEDED"), "job " + events[0].job_id)


def deadline_outcome(c, kind, events, code, details, timeout_ms):
    """A job with timeout_ms: DEADLINE_EXCEEDED (OK when it beat its deadline)."""
    c.stats.outcome(kind, code, None, ("DEADLINE_EXCEEDED", "OK", "RESOURCE_EXHAUSTED"), details)
    if code == "OK":
        c.stats.count(kind + ".beat_its_deadline")
    if events and code == "DEADLINE_EXCEEDED":
        accepted = events[0].time_unix_ms
        c.stats.figure(kind + ".overshoot_ms", events[-1].time_unix_ms - (accepted + timeout_ms))
    c.backoff(code)


def act_deadline_job(c):
    kind = "deadline.timeout_ms"
    timeout_ms = c.rng.choice((1, 10, 25))
    events, code, details, _ = c.stream("Run", c.transfer("L", timeout_ms=timeout_ms), kind=kind)
    deadline_outcome(c, kind, events, code, details, timeout_ms)


def act_deadline_submit(c):
    kind = "deadline.submit_timeout_ms"
    timeout_ms = c.rng.choice((5, 30))
    job_id, code, details = c.submit(c.transfer("L", timeout_ms=timeout_ms), kind)
    events = []
    if job_id is not None:
        events, code, details, _ = c.stream("Watch", pb.WatchRequest(job_id=job_id))
    deadline_outcome(c, kind, events, code, details, timeout_ms)


def act_deadline_queued(c):
    """A job whose timeout_ms passes while it waits behind its tenant's running job."""
    kind = "deadline.queued_timeout_ms"
    blocker, code, details = c.submit(c.slow_job(), kind + ".blocker")
    if blocker is None:
        c.stats.outcome(kind, code, None, ("RESOURCE_EXHAUSTED",), details)
        c.backoff(code)
        return
    timeout_ms = 30
    job_id, code, details = c.submit(c.transfer("S", timeout_ms=timeout_ms), kind)
    events = []
    if job_id is not None:
        events, code, details, _ = c.stream("Watch", pb.WatchRequest(job_id=job_id))
    deadline_outcome(c, kind, events, code, details, timeout_ms)
    c.settle(blocker)


def act_deadline_grpc(c):
    """A Run whose gRPC deadline passes while the job runs: DEADLINE_EXCEEDED on the client, and
    the job is stopped (CANCELLED or DEADLINE_EXCEEDED, i.e. FAILED) on the server."""
    kind = "deadline.grpc"
    t = time.monotonic()
    events, code, details, _ = c.stream("Run", c.transfer("L"), kind=kind,
                                        timeout=c.rng.choice((0.15, 0.3)))
    c.stats.outcome(kind, code, None, ("DEADLINE_EXCEEDED", "OK", "RESOURCE_EXHAUSTED"), details)
    if code == "DEADLINE_EXCEEDED":
        c.stats.figure("deadline.grpc.answer_ms", (time.monotonic() - t) * 1e3)
    if events and event_state(events[-1]) is None:
        final = c.settle(events[0].job_id)
        if final not in ("CANCELLED", "FAILED", "SUCCEEDED"):
            c.stats.bad(kind, "job %s after its Run's deadline: %s" % (events[0].job_id, final))
    c.backoff(code)


# Bad inputs -----------------------------------------------------------------------------------


def corrupt(c, data, how):
    b = bytearray(data)
    if how == "garbage":
        return bytes(c.rng.randrange(256) for _ in range(c.rng.randrange(1, 4096)))
    if how == "truncated":
        return bytes(b[:max(1, int(len(b) * c.rng.uniform(0.02, 0.95)))])
    for _ in range(c.rng.randint(1, 16)):   # flipped bytes: may still decode to some mesh
        i = c.rng.randrange(len(b))
        b[i] = c.rng.randrange(256)
    return bytes(b)


def act_bad_draco(c):
    how = c.rng.choice(("garbage", "truncated", "flipped"))
    kind = "bad.draco_" + how
    request = c.transfer("S")
    field = c.rng.choice(("target", "source_reference", "source_deformed"))
    if field == "source_deformed":
        request.transfer.source_deformed[0].draco = corrupt(c, c.meshes.poses["S"][0], how)
    else:
        getattr(request.transfer, field).draco = corrupt(c, c.meshes.ref["S"], how)
    events, code, details, _ = c.stream("Run", request, kind=kind)
    allowed = ("INVALID_ARGUMENT", "RESOURCE_EXHAUSTED") + (("OK",) if how == "flipped" else ())
    c.stats.outcome(kind, code, None, allowed, details)
    if code == "INVALID_ARGUMENT" and how != "flipped" and field not in details:
        c.stats.bad(kind, "the message does not name the mesh %s: %s" % (field, details))
    c.backoff(code)


def act_bad_asset(c):
    kind = "bad.unknown_asset"
    sha = "%064x" % c.rng.getrandbits(256)
    request = c.transfer("S", target=pb.MeshInput(asset_sha256=sha))
    if c.rng.random() < 0.5:
        _, code, details = c.submit(request, kind)
    else:
        _, code, details, _ = c.stream("Run", request, kind=kind)
    c.stats.outcome(kind, code, None, ("NOT_FOUND",), details)
    request = c.transfer("S", target=pb.MeshInput(asset_sha256="ABC"))
    _, code, details = c.submit(request, "bad.asset_not_hex")
    c.stats.outcome("bad.asset_not_hex", code, None, ("INVALID_ARGUMENT",), details)


def bad_requests(c):
    """Requests the server must refuse at admission, INVALID_ARGUMENT."""
    good = c.transfer("S")
    cases = []

    def case(name, edit):
        r = pb.JobRequest()
        r.CopyFrom(good)
        edit(r)
        cases.append((name, r))
    case("no_job", lambda r: r.ClearField("transfer"))
    case("no_poses", lambda r: r.transfer.ClearField("source_deformed"))
    case("no_target", lambda r: r.transfer.ClearField("target"))
    case("empty_draco", lambda r: setattr(r.transfer.target, "draco", b""))
    case("smoothing_iterations", lambda r: setattr(r.transfer.options, "smoothing_iterations", 5000))
    case("quantization_bits", lambda r: setattr(r.output, "position_quantization_bits", 3))
    case("raw_and_quantized", lambda r: (setattr(r.output, "raw_positions", True),
                                         setattr(r.output, "position_quantization_bits", 12)))
    case("negative_timeout", lambda r: setattr(r, "timeout_ms", -1))
    case("mode", lambda r: setattr(r.transfer, "mode", 99))
    case("markers_mode_no_markers", lambda r: setattr(r.transfer, "mode", pb.TRANSFER_MODE_MARKERS))
    case("negative_marker", lambda r: r.transfer.markers.add(source=-1, target=0))
    case("expected_negative", lambda r: setattr(r.transfer.target, "expected_vertices", -3))
    case("client_tag", lambda r: setattr(r, "client_tag", "x" * 200))
    case("request_id", lambda r: setattr(r, "request_id", "x" * 200))
    case("format", lambda r: setattr(r.output, "format", 7))
    case("fit_repair_rounds", lambda r: (r.ClearField("transfer"), r.fit.reference_body.CopyFrom(good.transfer.source_reference),
                                         r.fit.garment.CopyFrom(good.transfer.target),
                                         r.fit.target_body.CopyFrom(good.transfer.target),
                                         setattr(r.fit.options, "repair_rounds", 21)))
    return cases


def act_bad_fields(c):
    name, request = c.rng.choice(bad_requests(c))
    kind = "bad.fields"
    if c.rng.random() < 0.5:
        _, code, details = c.submit(request, kind)
    else:
        _, code, details, _ = c.stream("Run", request, kind=kind)
    c.stats.outcome(kind, code, None, ("INVALID_ARGUMENT",), name + ": " + details)


def act_bad_mesh(c):
    """Requests admitted, then refused by the job: INVALID_ARGUMENT naming the mesh."""
    kind = "bad.mesh"
    which = c.rng.choice(("topology", "expected_vertices"))
    request = c.transfer("S")
    if which == "topology":      # a medium pose on a small reference
        request.transfer.source_deformed[0].draco = c.meshes.poses["M"][0]
    else:
        request.transfer.target.expected_vertices = c.meshes.counts["S"][0] + 1
    events, code, details, _ = c.stream("Run", request, kind=kind)
    c.stats.outcome(kind, code, None, ("INVALID_ARGUMENT", "RESOURCE_EXHAUSTED"), which + ": " + details)
    c.backoff(code)


def act_bad_upload(c):
    kind = "bad.put_asset"
    if c.rng.random() < 0.5:
        _, code, details = c.put_asset(b"\1" * (CHUNK + 1), chunk=CHUNK + 1)   # chunk over 64 KiB
    else:
        _, code, details = c.put_asset(b"")                                   # no bytes
    c.stats.outcome(kind, code, None, ("INVALID_ARGUMENT",), details)


# Tokens and tenants ---------------------------------------------------------------------------


def act_auth(c):
    how = c.rng.choice(("none", "wrong", "scheme", "unlisted"))
    kind = "auth." + how
    metadata = {"none": (), "wrong": (("authorization", "Bearer not-a-token"),),
                "scheme": (("authorization", "Basic " + TENANTS[c.tenant]),),
                "unlisted": (("authorization", "Bearer " + TENANTS[c.tenant] + "x"),)}[how]
    method = c.rng.choice(("Run", "Submit", "Get", "Cancel", "Watch", "PutAsset", "Predict"))
    if method in ("Run", "Watch"):
        request = c.transfer("S") if method == "Run" else pb.WatchRequest(job_id="j000001-00000000")
        events, code, details, _ = c.stream(method, request, metadata=metadata, kind=kind)
        if events:
            c.stats.bad(kind, "%s without a valid token streamed %d events" % (method, len(events)))
    elif method == "PutAsset":
        _, code, details = c.put_asset(c.meshes.ref["S"], metadata=metadata)
    else:
        request = {"Submit": c.transfer("S"), "Get": pb.GetRequest(job_id="j000001-00000000"),
                   "Cancel": pb.CancelRequest(job_id="j000001-00000000"),
                   "Predict": pb.PredictRequest(gender="female", measurements={"stature": 1650.0})}[method]
        response, code, details = c.unary(method, request, metadata=metadata)
        if code == "OK" and method == "Submit":
            c.book.accepted(response.job_id, c.tenant, kind, c.soak.gen)
    c.stats.outcome(kind, code, None, ("UNAUTHENTICATED",), method + ": " + details)
    if TENANTS[c.tenant] in details:
        c.stats.bad(kind, "the token is echoed in the error message")


def act_cross_tenant(c):
    """Another tenant's job id and asset are unknown: NOT_FOUND, and the job is untouched."""
    kind = "tenant.cross"
    job_id = c.book.recent(c.tenant, c.rng)
    other = c.rng.choice([t for t in TENANTS if t != c.tenant])
    if job_id is not None:
        method = c.rng.choice(("Get", "Cancel", "Watch"))
        if method == "Watch":
            events, code, details, _ = c.stream("Watch", pb.WatchRequest(job_id=job_id), tenant=other)
        else:
            request = pb.GetRequest(job_id=job_id) if method == "Get" else pb.CancelRequest(job_id=job_id)
            _, code, details = c.unary(method, request, tenant=other)
        c.stats.outcome(kind + "." + method.lower(), code, None, ("NOT_FOUND",), details)
        if code == "NOT_FOUND" and details != "job '%s' is unknown (or expired)" % job_id:
            c.stats.bad(kind, "NOT_FOUND for another tenant's job differs from an unknown one: " + details)
        status, code, _ = c.unary("Get", pb.GetRequest(job_id=job_id, omit_meshes=True))
        if code == "OK" and method == "Cancel" and status.state == pb.JOB_STATE_CANCELLED:
            with c.book.lock:
                mine = c.book.jobs[job_id]["kind"]
            if not mine.startswith(("cancel", "limit", "deadline")):
                c.stats.bad(kind, "job %s (%s) CANCELLED after another tenant's Cancel" % (job_id, mine))
    # An asset only this tenant ever uploads, named by another tenant.
    data = c.meshes.private[c.tenant]
    sha = hashlib.sha256(data).hexdigest()
    _, code, _ = c.put_asset(data)
    if code == "OK":
        request = c.transfer("S", target=pb.MeshInput(asset_sha256=sha))
        job_id, code, details = c.submit(request, kind + ".asset", tenant=other)
        c.stats.outcome(kind + ".asset", code, None, ("NOT_FOUND",), details)
        if job_id is not None:
            c.settle(job_id, tenant=other)


# Limits ---------------------------------------------------------------------------------------


def cancel_and_settle(c, ids, kind):
    for job_id, tenant in ids:
        response, code, details = c.unary("Cancel", pb.CancelRequest(job_id=job_id), tenant=tenant)
        if code == "OK" and response.state == pb.JOB_STATE_QUEUED:
            c.stats.bad(kind, "Cancel left job %s QUEUED" % job_id)
    for job_id, tenant in ids:
        final = c.settle(job_id, tenant=tenant)
        if final not in FINAL_STATES:
            c.stats.bad(kind, "job %s after Cancel: %s" % (job_id, final))


def act_tenant_burst(c):
    """A slow job, then six small ones at once from one tenant (limit 3 waiting, 1 running): the
    slow one holds the tenant's worker slot, so at most 3 wait and the rest are
    RESOURCE_EXHAUSTED."""
    kind = "limit.tenant_burst"
    ids, refused = [], []
    blocker, code, details = c.submit(c.slow_job(), kind + ".blocker", tenant=BURST_TENANT)
    if blocker is None:
        c.stats.outcome(kind + ".refused", code, None, ("RESOURCE_EXHAUSTED",), details)
        c.backoff(code)
        return
    for _ in range(2 * TENANT_MAX_QUEUED):
        job_id, code, details = c.submit(c.transfer("S"), kind, tenant=BURST_TENANT)
        if job_id is not None:
            ids.append((job_id, BURST_TENANT))
        else:
            refused.append((code, details))
    for code, details in refused:
        c.stats.outcome(kind + ".refused", code, None, ("RESOURCE_EXHAUSTED",), details)
        if code == "RESOURCE_EXHAUSTED":
            c.stats.count("resource_exhausted_tenant" if "this tenant" in details
                          else "resource_exhausted_queue")
    # At most the limit are accepted (the blocker runs or waits itself); +1 in case the blocker
    # finished during the burst (0.3 s of work against ~20 ms of Submits).
    if len(ids) > TENANT_MAX_QUEUED + 1:
        c.stats.bad(kind, "%d of %d accepted with --tenant-max-queued %d" % (len(ids), 2 * TENANT_MAX_QUEUED, TENANT_MAX_QUEUED))
    c.stats.outcome(kind, "OK" if refused else "NONE_REFUSED", None, ("OK",),
                    "%d accepted, %d refused" % (len(ids), len(refused)))
    # Let the first small one run, cancel the others (queued cancels) and the blocker.
    cancel_and_settle(c, ids[1:] + [(blocker, BURST_TENANT)], kind)
    for job_id, tenant in ids[:1]:
        c.settle(job_id, tenant=tenant)


def act_queue_flood(c):
    """Two tenants submit slow jobs in turn until the whole queue (--queue-size) is full."""
    kind = "limit.queue_flood"
    ids, saw_full = [], False
    tenants = [t for t in TENANTS if t != BURST_TENANT]
    for i in range(4 * QUEUE_SIZE):
        tenant = tenants[i % 2]
        job_id, code, details = c.submit(c.slow_job(), kind, tenant=tenant)
        if job_id is not None:
            ids.append((job_id, tenant))
            continue
        c.stats.outcome(kind + ".refused", code, None, ("RESOURCE_EXHAUSTED",), details)
        if code == "RESOURCE_EXHAUSTED":
            if "queue is full" in details:
                c.stats.count("resource_exhausted_queue")
                saw_full = True
                break
            c.stats.count("resource_exhausted_tenant")
    c.stats.outcome(kind, "OK" if saw_full else "QUEUE_NEVER_FULL", None, ("OK",), "%d accepted" % len(ids))
    cancel_and_settle(c, ids, kind)


# Body jobs ------------------------------------------------------------------------------------


def act_adapt_body(c):
    kind = "adapt_body.run"
    gender = c.rng.choice(("female", "male"))
    stature = c.rng.uniform(1550, 1850) if gender == "male" else c.rng.uniform(1500, 1750)
    request = pb.JobRequest(adapt_body=pb.AdaptBodyJob(
        gender=gender, measurements={"stature": round(stature), "weightkg": round(stature / 25.0)}))
    t = time.monotonic()
    events, code, details, _ = c.stream("Run", request, kind=kind)
    if not c.soak.body_data:
        c.stats.outcome("adapt_body.without_templates", code, None, ("FAILED_PRECONDITION",), details)
        return
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK", "RESOURCE_EXHAUSTED"), details)
    if code == "OK" and events[-1].result.meshes[0].num_vertices != 13380:
        c.stats.bad(kind, "body of %d vertices" % events[-1].result.meshes[0].num_vertices)
    c.backoff(code)


def act_predict(c):
    kind = "predict"
    request = pb.PredictRequest(gender=c.rng.choice(("female", "male")),
                                measurements={"stature": float(c.rng.randrange(1550, 1850))})
    t = time.monotonic()
    response, code, details = c.unary("Predict", request)
    if not c.soak.body_data:
        c.stats.outcome("predict.without_survey", code, None, ("FAILED_PRECONDITION",), details)
        return
    c.stats.outcome(kind, code, (time.monotonic() - t) * 1e3, ("OK",), details)
    if code == "OK" and len(response.measurements) < 90:
        c.stats.bad(kind, "%d measurements" % len(response.measurements))


def act_bad_body(c):
    if not c.soak.body_data:
        return
    kind = "bad.body"
    which = c.rng.choice(("template", "gender", "measurement", "predict_gender"))
    if which == "predict_gender":
        _, code, details = c.unary("Predict", pb.PredictRequest(gender="robot"))
        c.stats.outcome(kind, code, None, ("INVALID_ARGUMENT",), which + ": " + details)
        return
    job = {"template": pb.AdaptBodyJob(gender="female", template_name="no-such.drc"),
           "gender": pb.AdaptBodyJob(gender="robot"),
           "measurement": pb.AdaptBodyJob(gender="male", measurements={"stature": -5.0})}[which]
    events, code, details, _ = c.stream("Run", pb.JobRequest(adapt_body=job), kind=kind)
    allowed = ("NOT_FOUND",) if which == "template" else ("INVALID_ARGUMENT",)
    c.stats.outcome(kind, code, None, allowed + ("RESOURCE_EXHAUSTED",), which + ": " + details)
    c.backoff(code)


def act_health(c):
    kind = "health"
    try:
        r = c.health.Check(health_pb2.HealthCheckRequest(service="tryon.v1.Tryon"), timeout=UNARY_TIMEOUT_S)
        code = "OK" if r.status == health_pb2.HealthCheckResponse.SERVING else "NOT_SERVING"
    except grpc.RpcError as e:
        code = code_name(e.code())
    c.stats.rpc("Health.Check", code)
    c.stats.outcome(kind, code, None, ("OK",), "health needs no token")


# Weights: jobs that should succeed dominate; every fault recurs.
ACTIONS = [
    (act_run_small, 14), (act_run_medium, 10), (act_run_large, 3), (act_run_poses, 3),
    (act_run_asset, 8), (act_submit_watch, 8), (act_submit_get, 8), (act_get_finished, 5),
    (act_put_asset, 3), (act_cancel_running, 2), (act_cancel_queued, 2),
    (act_cancel_run_stream, 2), (act_deadline_job, 2), (act_deadline_submit, 1),
    (act_deadline_queued, 1), (act_deadline_grpc, 1), (act_bad_draco, 4), (act_bad_asset, 2),
    (act_bad_fields, 4), (act_bad_mesh, 2), (act_bad_upload, 1), (act_auth, 4),
    (act_cross_tenant, 3), (act_tenant_burst, 1), (act_queue_flood, 0.5),
    (act_adapt_body, 2), (act_predict, 3), (act_bad_body, 1), (act_health, 1),
]


# ---------------------------------------------------------------------------------------------
# The soak



class Soak:
    def __init__(self, args):
        self.args = args
        self.stats = Stats()
        self.book = JobBook()
        self.gen = 0              # 0: the first server, 1: the one started after the kill
        self.failures = []
        self.report = {}
        self.server = None
        self.body_data = False

    def fail(self, message):
        self.failures.append(message)
        print("FAIL: " + message, flush=True)

    # --- set-up -------------------------------------------------------------------------------

    def setup(self):
        a = self.args
        self.work = a.work or tempfile.mkdtemp(prefix="tryon-soak-")
        os.makedirs(self.work, exist_ok=True)
        t = time.monotonic()
        self.meshes = Meshes(a.cli, self.work)
        print("meshes made in %.1f s: %s" % (time.monotonic() - t, ", ".join(
            "%s %d triangles (%d KiB)" % (s, self.meshes.counts[s][1], len(self.meshes.ref[s]) >> 10)
            for s in Meshes.SIZES)), flush=True)
        tokens = os.path.join(self.work, "tokens")
        with open(tokens, "w") as f:
            f.write("# soak tenants: TENANT sha256(token)\n")
            for tenant, token in TENANTS.items():
                f.write("%s %s\n" % (tenant, hashlib.sha256(token.encode()).hexdigest()))
        self.server_args = [
            "--workers", str(a.workers), "--queue-size", str(QUEUE_SIZE),
            "--auth-tokens", tokens, "--tenant-max-queued", str(TENANT_MAX_QUEUED),
            "--tenant-max-running", str(TENANT_MAX_RUNNING), "--job-retention", str(JOB_RETENTION),
            "--solver-cache-mb", str(SOLVER_CACHE_MB), "--asset-cache-mb", str(ASSET_CACHE_MB),
            "--shutdown-grace-seconds", "10"]
        if a.warm_heap_mb is not None:
            self.server_args += ["--warm-heap-mb", str(a.warm_heap_mb)]
        self.body_skip = None
        if a.data:
            makehuman, ansur = os.path.join(a.data, "makehuman"), os.path.join(a.data, "ansur2")
            if os.path.isfile(os.path.join(makehuman, "base.obj")) and os.path.isfile(
                    os.path.join(ansur, "ANSUR_II_FEMALE_train.csv")):
                templates = os.path.join(self.work, "templates")
                os.makedirs(templates, exist_ok=True)
                proc = subprocess.run([a.cli, "template", "import-makehuman", makehuman, "-o",
                                       os.path.join(templates, "makehuman.drc")],
                                      capture_output=True, text=True, env=e2e_support.CHILD_ENV,
                                      timeout=300)
                if proc.returncode != 0:
                    raise RuntimeError("template import-makehuman: " + proc.stderr)
                self.server_args += ["--templates", templates, "--ansur-dir", ansur]
                self.body_data = True
            else:
                self.body_skip = "no makehuman/ and ansur2/ under --data %s" % a.data
        else:
            self.body_skip = "no --data given"
        if self.body_skip:
            print("adapt_body and predict SKIPPED (%s): checking FAILED_PRECONDITION instead"
                  % self.body_skip, flush=True)

    # --- sampling -----------------------------------------------------------------------------

    def sample(self, label=None):
        rss, fds, threads = self.server.figures()
        row = {"t": round(time.monotonic() - self.load_start, 1), "rss_mb": round(rss, 1),
               "fds": fds, "threads": threads, "server": self.gen}
        try:
            m = self.server.metrics()
            row["queue_depth"] = m.get("tryon_queue_depth")
            row["workers_busy"] = m.get("tryon_workers_busy")
            row["cache_mb"] = {k.split('"')[1]: round(v / 2 ** 20, 1) for k, v in m.items()
                               if k.startswith("tryon_cache_bytes")}
        except OSError as e:
            row["metrics_error"] = str(e)
        if label:
            row["label"] = label
        return row

    def sampler(self, stop):
        while not stop.wait(self.args.sample_seconds):
            if not self.server.alive():
                return   # run() reports it
            try:
                row = self.sample()
            except OSError:
                continue
            self.samples.append(row)
            print("  t=%5.0fs rss %.1f MB  fds %d  threads %d  queue %s  busy %s  requests %d"
                  % (row["t"], row["rss_mb"], row["fds"], row["threads"], row.get("queue_depth"),
                     row.get("workers_busy"), sum(self.stats.requests.values())), flush=True)

    # --- load ---------------------------------------------------------------------------------

    def client_loop(self, client, until, coverage):
        # Stops early when the server dies (the sampler reports it).
        weights = [(fn, w) for fn, w in ACTIONS if w > 0]
        fns, ws = [f for f, _ in weights], [w for _, w in weights]
        order = list(fns) if coverage else []
        client.rng.shuffle(order)
        while time.monotonic() < until and self.server.alive():
            fn = order.pop() if order else client.rng.choices(fns, ws)[0]
            try:
                fn(client)
            except Exception:  # a bug in this script, or an answer it could not parse
                self.stats.errors.append(traceback.format_exc()[-1500:])
                self.stats.bad(fn.__name__, "exception: " + traceback.format_exc()[-300:])
                time.sleep(0.1)

    def warm_up(self):
        """Before the clock: every target once (the factorization cache fills and evicts), the
        body template prepared, so the first 20% of the run is not all first-time work."""
        t = time.monotonic()
        c = Client(self, "warm-up", "shop-a", self.args.seed)
        for size in Meshes.SIZES:
            for target in self.meshes.targets[size]:
                events, code, details, _ = c.stream("Run", c.transfer(size, target=target), kind="warm_up")
                if code != "OK":
                    raise RuntimeError("warm-up %s job: %s %s" % (size, code, details))
        if self.body_data:
            events, code, details, _ = c.stream("Run", pb.JobRequest(adapt_body=pb.AdaptBodyJob(
                gender="female", measurements={"stature": 1650.0})), kind="warm_up")
            if code != "OK":
                raise RuntimeError("warm-up adapt_body job: %s %s" % (code, details))
        c.close()
        self.report["warm_up_seconds"] = round(time.monotonic() - t, 1)

    def load(self, until, first):
        """--clients threads of mixed load until `until`, RSS sampled meanwhile; the clients."""
        a = self.args
        stop = threading.Event()
        sampler = threading.Thread(target=self.sampler, args=(stop,), daemon=True)
        sampler.start()
        tenants = [t for t in TENANTS if t != BURST_TENANT]
        clients = [Client(self, ("c%d" if first else "r%d") % i, tenants[i % 2],
                          a.seed * 1000 + 100 * self.gen + i) for i in range(a.clients)]
        threads = [threading.Thread(target=self.client_loop, args=(cl, until, first and i == 0),
                                    daemon=True) for i, cl in enumerate(clients)]
        for t in threads:
            t.start()
        for t in threads:
            # Each action is bounded by its calls' deadlines (STREAM_TIMEOUT_S, and settles).
            t.join(timeout=max(0, until - time.monotonic()) + 4 * STREAM_TIMEOUT_S + SETTLE_TIMEOUT_S)
            if t.is_alive():
                self.fail("a client thread is stuck after the load ended (a call without an answer)")
        stop.set()
        sampler.join(timeout=30)
        return clients

    def settle_all(self, gen, client):
        """Every job server `gen` accepted must be final (stream or Get)."""
        opened = self.book.open_jobs(gen)
        hung, not_found = [], []
        for job_id, tenant in opened:
            state = client.settle(job_id, tenant=tenant)
            with self.book.lock:
                what = "%s (%s, %s)" % (job_id, tenant, self.book.jobs[job_id]["kind"])
            if state == "TIMEOUT":
                hung.append(what)
            elif state == "NOT_FOUND":
                not_found.append(what)
        return len(opened), hung, not_found

    def idle_check(self, start_row, clients):
        """Close every channel; the server must come back to its start fds and threads."""
        for cl in clients:
            cl.close()
        end = time.monotonic() + 20
        while True:
            row = self.sample("idle after the load")
            idle = row.get("queue_depth") == 0 and row.get("workers_busy") == 0
            ok = (row["fds"] <= start_row["fds"] + FD_MARGIN
                  and row["threads"] <= start_row["threads"] + THREAD_MARGIN)
            if (idle and ok) or time.monotonic() > end:
                break
            time.sleep(0.5)
        row["seconds_to_idle"] = round(time.monotonic() - (end - 20), 1)
        row["thread_names"] = thread_names(self.server.pid)
        self.samples.append(row)
        return row

    # --- kill and restart ---------------------------------------------------------------------

    def kill_phase(self):
        """SIGKILL with jobs in flight; every client answered; a new server on the same port."""
        out = {"clients": []}
        port = self.server.process.port
        channel = new_channel(self.server.address)
        stub = tryon_pb2_grpc.TryonStub(channel)
        tenants = list(TENANTS)
        results = []
        accepted = collections.Counter()
        lock = threading.Lock()

        maker = Client(self, "kill", "shop-a", self.args.seed + 5)  # builds the requests only

        def in_flight(i):
            tenant = tenants[i % len(tenants)]
            c = maker
            # Half slow jobs (0.3 s each whatever the caches hold): with 2 workers the six are
            # running or queued when the kill comes.
            size = "L" if i % 2 else "M (slow)"
            request = c.transfer("L", poses=1 + i % 3) if i % 2 else c.slow_job()
            t = time.monotonic()
            job_id = None
            how = "Submit+Watch" if i % 3 == 1 else "Run"
            events = []
            try:
                if how == "Run":
                    call = stub.Run(request, metadata=bearer(tenant), timeout=STREAM_TIMEOUT_S)
                else:
                    r = stub.Submit(request, metadata=bearer(tenant), timeout=UNARY_TIMEOUT_S)
                    job_id = r.job_id
                    self.book.accepted(job_id, tenant, "kill." + how, 0)
                    with lock:
                        accepted[i] += 1
                    call = stub.Watch(pb.WatchRequest(job_id=job_id), metadata=bearer(tenant),
                                      timeout=STREAM_TIMEOUT_S)
                for event in call:
                    if not events and how == "Run":
                        job_id = event.job_id
                        self.book.accepted(job_id, tenant, "kill." + how, 0)
                        with lock:
                            accepted[i] += 1
                    events.append(event)
                code, details = "OK", ""
            except grpc.RpcError as e:
                code, details = code_name(e.code()), e.details() or ""
            done = time.monotonic()
            self.stats.rpc("kill." + how, code)
            final = event_state(events[-1]) if events else None
            if job_id is not None and final is not None:
                self.book.final(job_id, final, "stream")
            elif job_id is not None:
                self.book.killed(job_id)
            with lock:
                results.append({"client": i, "call": how, "size": size, "job_id": job_id,
                                "code": code, "details": details[:160], "events": len(events),
                                "final_event": final, "t_done": done, "t_start": t})

        threads = [threading.Thread(target=in_flight, args=(i,), daemon=True) for i in range(6)]
        for t in threads:
            t.start()
            time.sleep(0.05)
        # Wait until most of them were accepted (and so are queued or running), then kill.
        wait_end = time.monotonic() + 10
        while time.monotonic() < wait_end and sum(accepted.values()) < 4:
            time.sleep(0.02)
        time.sleep(0.05)
        self.samples.append(self.sample("just before SIGKILL"))
        t_kill = time.monotonic()
        self.server.kill()
        out["killed_exit_code"] = self.server.process.proc.returncode
        for t in threads:
            t.join(timeout=STREAM_TIMEOUT_S + 5)
        if any(t.is_alive() for t in threads):
            self.fail("a client of the killed server had no answer by its deadline")
        in_flight_at_kill = 0
        for r in sorted(results, key=lambda r: r["client"]):
            r["answer_after_kill_s"] = round(r["t_done"] - t_kill, 3)
            was_in_flight = r["t_done"] >= t_kill
            r["in_flight_at_kill"] = was_in_flight
            del r["t_done"], r["t_start"]
            out["clients"].append(r)
            if not was_in_flight:
                continue
            in_flight_at_kill += 1
            if r["code"] not in KILL_CODES:
                self.fail("kill: client %d (%s) got %s, not a transport error: %s"
                          % (r["client"], r["call"], r["code"], r["details"]))
            if r["answer_after_kill_s"] > KILL_ANSWER_S:
                self.fail("kill: client %d answered %.1f s after the kill" % (r["client"], r["answer_after_kill_s"]))
        out["in_flight_at_kill"] = in_flight_at_kill
        if in_flight_at_kill == 0:
            self.fail("kill: no job was in flight at the SIGKILL")
        # A call on the dead server fails at once.
        t = time.monotonic()
        try:
            stub.Get(pb.GetRequest(job_id="j000001-00000000"), metadata=bearer("shop-a"), timeout=30)
            code = "OK"
        except grpc.RpcError as e:
            code = code_name(e.code())
        out["call_on_dead_server"] = {"code": code, "seconds": round(time.monotonic() - t, 3)}
        if code != "UNAVAILABLE" or time.monotonic() - t > FAST_FAIL_S:
            self.fail("a call on the killed server: %s after %.1f s (expected UNAVAILABLE at once)"
                      % (code, time.monotonic() - t))
        # Restart on the same port so the old channel can reconnect.
        self.server.save_log()
        out["killed_server_log_lines"] = self.server.log_levels
        self.gen = 1
        args = self.server_args + ["--listen", "127.0.0.1:%d" % port]
        t = time.monotonic()
        try:
            self.server = Server(self.args.server_binary, args, self.work, "server-restarted")
            out["restart_same_port"] = True
        except RuntimeError:
            self.server = Server(self.args.server_binary, self.server_args, self.work, "server-restarted")
            out["restart_same_port"] = False
        out["restart_seconds"] = round(time.monotonic() - t, 2)
        rss, fds, threads_n = self.server.figures()
        out["restarted_idle"] = {"rss_mb": round(rss, 1), "fds": fds, "threads": threads_n}
        # New jobs: on the old channel (reconnects) and on a new one; an old id is gone.
        checks = []
        c = Client(self, "after-restart", "shop-a", self.args.seed + 7)
        old_stub = stub if out["restart_same_port"] else c.stub
        for name, st, size in (("old channel, Run S", old_stub, "S"), ("new channel, Run M", c.stub, "M"),
                               ("new channel, Run L", c.stub, "L")):
            t = time.monotonic()
            try:
                events = list(st.Run(c.transfer(size), metadata=bearer("shop-b"), timeout=STREAM_TIMEOUT_S,
                                     wait_for_ready=True))
                code = "OK" if events and events[-1].HasField("result") else "NO_RESULT"
            except grpc.RpcError as e:
                code = code_name(e.code())
            checks.append({"check": name, "code": code, "ms": round((time.monotonic() - t) * 1e3, 1)})
        job_id, code, _ = c.submit(c.transfer("S"), "after_restart.submit", tenant="shop-a")
        if job_id:
            events, code, _, _ = c.stream("Watch", pb.WatchRequest(job_id=job_id), tenant="shop-a")
        checks.append({"check": "new channel, Submit+Watch S", "code": code})
        killed_ids = [r["job_id"] for r in out["clients"] if r["job_id"]]
        if killed_ids:
            _, code, _ = c.unary("Get", pb.GetRequest(job_id=killed_ids[0]), tenant=tenants[0])
            checks.append({"check": "a job of the killed server is unknown (jobs live in memory)",
                           "code": code, "expected": "NOT_FOUND"})
        for ch in checks:
            if ch["code"] != ch.get("expected", "OK"):
                self.fail("after the restart: %s: %s" % (ch["check"], ch["code"]))
        out["after_restart"] = checks
        c.close()
        maker.close()
        channel.close()
        rss, fds, threads_n = self.server.figures()
        out["restarted_after_checks"] = {"rss_mb": round(rss, 1), "fds": fds, "threads": threads_n}
        return out

    # --- run and report -----------------------------------------------------------------------

    def run(self):
        a = self.args
        t_begin = time.monotonic()
        load_before = os.getloadavg()
        self.setup()
        self.server = Server(a.server_binary, self.server_args, self.work, "server")
        print("tryon-server pid %d on %s, flags: %s" % (self.server.pid, self.server.address,
                                                        " ".join(self.server_args)), flush=True)
        time.sleep(1.0)  # its threads and warm heap settle
        self.load_start = time.monotonic()
        start_row = self.sample("start, idle (before any call)")
        start_row["thread_names"] = thread_names(self.server.pid)
        self.warm_up()
        self.load_start = self.stats.t0 = time.monotonic()
        start_row["t"] = -self.report["warm_up_seconds"]
        self.samples = [start_row, self.sample("after the warm-up")]
        report = self.report
        print("load for %.0f s from %d client threads, then the kill, then load on the restarted "
              "server up to %.0f s" % (0.85 * a.seconds, a.clients, a.seconds), flush=True)
        clients = self.load(self.load_start + 0.85 * a.seconds, first=True)
        self.load_seconds = time.monotonic() - self.load_start
        hung, not_found, idle = [], [], None
        if not self.server.alive():
            self.fail("tryon-server died during the load (exit %s; its log: %s)"
                      % (self.server.process.proc.returncode, self.server.save_log()))
        if self.server.alive():
            self.samples.append(self.sample("load stopped"))
            report["jobs_open_after_load"], hung, not_found = self.settle_all(0, clients[0])
            idle = self.idle_check(start_row, clients)
            report["kill"] = self.kill_phase()
            before = sum(self.stats.requests.values())
            t = time.monotonic()
            if self.server.alive() and self.load_start + a.seconds - t > 1:
                clients = self.load(self.load_start + a.seconds, first=False)
                _, hung2, not_found2 = self.settle_all(1, clients[0])
                hung, not_found = hung + hung2, not_found + not_found2
                for cl in clients:
                    cl.close()
                report["after_restart_load"] = {
                    "seconds": round(time.monotonic() - t, 1),
                    "requests": sum(self.stats.requests.values()) - before,
                    "hung": len(hung2), "server_alive": self.server.alive()}
            if self.server.alive():
                rss, fds, threads_n = self.server.figures()
                report["kill"]["restarted_at_end"] = {"rss_mb": round(rss, 1), "fds": fds,
                                                      "threads": threads_n}
                code = self.server.stop()
            else:
                code = self.server.process.proc.returncode
                self.fail("the restarted server died during its load (exit %s)" % code)
            report["kill"]["restarted_sigterm_exit_code"] = code
            if code != 0:
                self.fail("the restarted server exited %s on SIGTERM, not 0" % code)
            self.server.save_log()
            report["kill"]["restarted_server_log_lines"] = self.server.log_levels
        load_after = os.getloadavg()
        self.build_report(start_row, idle, hung, not_found, t_begin, load_before, load_after)
        return report

    def build_report(self, start_row, idle, hung, not_found, t_begin, load_before, load_after):
        a, s, r = self.args, self.stats, self.report
        r["config"] = {"seconds": a.seconds, "clients": a.clients, "workers": a.workers,
                       "sample_seconds": a.sample_seconds, "seed": a.seed,
                       "server_args": self.server_args, "nproc": os.cpu_count(),
                       "loadavg_before": [round(x, 2) for x in load_before],
                       "loadavg_after": [round(x, 2) for x in load_after],
                       "tenants": list(TENANTS), "body_jobs": "ran" if self.body_data else
                       "SKIPPED: " + str(self.body_skip)}
        r["duration_s"] = round(time.monotonic() - t_begin, 1)
        r["load_seconds"] = round(self.load_seconds, 1) if hasattr(self, "load_seconds") else None
        r["requests_by_kind"] = dict(sorted(s.requests.items()))
        r["requests_total"] = sum(s.requests.values())
        r["responses_by_code"] = dict(s.codes.most_common())
        r["responses_by_method"] = {m: dict(c.most_common()) for m, c in sorted(s.by_method.items())}
        r["outcomes_by_kind"] = {k: dict(c.most_common()) for k, c in sorted(s.by_kind.items())}
        r["latency_ms"] = {k: summary(v) for k, v in sorted(s.latency.items())}
        r["figures_ms"] = {k: summary(v) for k, v in sorted(s.figures.items())}
        r["counters"] = dict(sorted(s.counters.items()))
        # Jobs
        with self.book.lock:
            jobs = list(self.book.jobs.values())
        finals = collections.Counter(j["final"] or ("killed in flight" if j["killed"] else "not final")
                                     for j in jobs)
        r["jobs"] = {"accepted": len(jobs), "final_states": dict(finals.most_common()),
                     "hung": len(hung), "hung_ids": hung[:20],
                     "finished_but_evicted_before_seen": len(not_found)}
        if hung:
            self.fail("%d hung job(s): accepted, never final: %s" % (len(hung), hung[:5]))
        if not_found:
            self.fail("%d job(s) finished unseen and were evicted before a Get (unverified): %s"
                      % (len(not_found), not_found[:5]))
        open_jobs = [j for j in jobs if j["final"] is None and not j["killed"]]
        if open_jobs and not hung:
            self.fail("%d accepted job(s) never seen final" % len(open_jobs))
        # Running limit: intervals [first stage_started, final event] of one tenant's jobs on the
        # first server never overlap more than --tenant-max-running.
        worst = {}
        for tenant in TENANTS:
            spans = sorted((j["start_ms"], j["end_ms"]) for j in jobs
                           if j["tenant"] == tenant and j["start_ms"] is not None and j["gen"] == 0)
            points = [(st, 1) for st, _ in spans] + [(en, -1) for _, en in spans]
            points.sort(key=lambda p: (p[0], p[1]))   # an end before a start at the same ms
            level = peak = 0
            for _, d in points:
                level += d
                peak = max(peak, level)
            worst[tenant] = {"jobs_with_events": len(spans), "max_running_at_once": peak}
            if peak > TENANT_MAX_RUNNING:
                self.fail("tenant %s had %d jobs running at once (--tenant-max-running %d)"
                          % (tenant, peak, TENANT_MAX_RUNNING))
        r["tenant_running"] = worst
        r["limits_hit"] = {"resource_exhausted_tenant": s.counters.get("resource_exhausted_tenant", 0),
                           "resource_exhausted_queue": s.counters.get("resource_exhausted_queue", 0)}
        if not s.counters.get("resource_exhausted_tenant"):
            self.fail("--tenant-max-queued was never hit (no RESOURCE_EXHAUSTED for a tenant)")
        # Memory
        r["samples"] = self.samples
        load_rows = [row for row in self.samples if "label" not in row and row.get("server") == 0]
        n = self.args.seconds
        after = [row for row in load_rows if row["t"] >= 0.2 * n]
        base_win = [row["rss_mb"] for row in after if row["t"] <= 0.3 * n]
        end_win = [row["rss_mb"] for row in load_rows if row["t"] >= 0.75 * n]
        rss = {"limit_pct": RSS_GROWTH_LIMIT * 100, "start_idle_mb": start_row["rss_mb"],
               "warm_heap_mb": self.args.warm_heap_mb if self.args.warm_heap_mb is not None else "server default (256)"}
        if base_win and end_win:
            base, end = median(base_win), median(end_win)
            rss.update({"baseline_window_s": [round(0.2 * n, 1), round(0.3 * n, 1)],
                        "baseline_median_mb": base, "baseline_samples": len(base_win),
                        "end_window_s": [round(0.75 * n, 1), round(0.85 * n, 1)],
                        "end_median_mb": end, "end_samples": len(end_win),
                        "growth_pct": round(100 * (end / base - 1), 2),
                        # single samples, for comparison: the first after 20% and the last
                        "sample_at_20pct_mb": after[0]["rss_mb"], "last_sample_mb": load_rows[-1]["rss_mb"],
                        "point_growth_pct": round(100 * (load_rows[-1]["rss_mb"] / after[0]["rss_mb"] - 1), 2),
                        "max_after_20pct_mb": max(x["rss_mb"] for x in after),
                        "max_growth_pct": round(100 * (max(x["rss_mb"] for x in after) / base - 1), 2)})
            # Informational: the least-squares slope of RSS after 20% and its standard error (a
            # leak is a slope several standard errors above 0; noise is not).
            pts = [(x["t"], x["rss_mb"]) for x in after]
            if len(pts) >= 3:
                mt = sum(t for t, _ in pts) / len(pts)
                mr = sum(v for _, v in pts) / len(pts)
                sxx = sum((t - mt) ** 2 for t, _ in pts)
                slope = sum((t - mt) * (v - mr) for t, v in pts) / sxx
                resid = [v - mr - slope * (t - mt) for t, v in pts]
                se = math.sqrt(sum(e * e for e in resid) / max(1, len(pts) - 2) / sxx)
                rss["slope_mb_per_100s"] = round(100 * slope, 2)
                rss["slope_stderr_mb_per_100s"] = round(100 * se, 2)
            if rss["growth_pct"] > RSS_GROWTH_LIMIT * 100:
                self.fail("RSS grew %.1f%% after the first 20%% of the run (median %.1f -> %.1f MB; limit %.0f%%)"
                          % (rss["growth_pct"], base, end, RSS_GROWTH_LIMIT * 100))
        else:
            self.fail("too few RSS samples for the growth check (%d, %d)" % (len(base_win), len(end_win)))
        r["rss"] = rss
        r["fds"] = {"start_idle": start_row["fds"], "end_idle": idle and idle["fds"], "margin": FD_MARGIN,
                    "max_under_load": max((x["fds"] for x in load_rows), default=None)}
        r["threads"] = {"start_idle": start_row["threads"], "end_idle": idle and idle["threads"],
                        "names_start": start_row.get("thread_names"), "names_end": idle and idle.get("thread_names"),
                        "margin": THREAD_MARGIN,
                        "max_under_load": max((x["threads"] for x in load_rows), default=None)}
        if idle is not None:
            r["seconds_to_idle"] = idle.get("seconds_to_idle")
            if idle["fds"] > start_row["fds"] + FD_MARGIN:
                self.fail("idle server at the end has %d fds, %d at the start" % (idle["fds"], start_row["fds"]))
            if idle["threads"] > start_row["threads"] + THREAD_MARGIN:
                self.fail("idle server at the end has %d threads, %d at the start"
                          % (idle["threads"], start_row["threads"]))
        # Coverage and answers
        expected_kinds = {"transfer.run.S", "transfer.run.M", "transfer.run.L", "transfer.run.by_asset",
                          "transfer.submit_watch", "transfer.submit_get", "cancel.running",
                          "cancel.queued", "cancel.run_stream", "deadline.timeout_ms",
                          "deadline.submit_timeout_ms", "deadline.queued_timeout_ms", "deadline.grpc",
                          "bad.unknown_asset", "bad.fields", "bad.mesh", "bad.put_asset",
                          "limit.tenant_burst", "limit.queue_flood", "health"}
        expected_kinds |= {"adapt_body.run", "predict", "bad.body"} if self.body_data else \
            {"adapt_body.without_templates", "predict.without_survey"}
        missing = sorted(k for k in expected_kinds if not s.requests.get(k))
        if not any(k.startswith("auth.") for k in s.requests):
            missing.append("auth.*")
        if not any(k.startswith("bad.draco_") for k in s.requests):
            missing.append("bad.draco_*")
        if missing:
            self.fail("request kinds never sent: %s" % ", ".join(missing))
        r["unexpected_count"] = s.unexpected_count
        r["unexpected"] = s.unexpected
        if s.unexpected_count:
            self.fail("%d unexpected answer(s), first: %s" % (s.unexpected_count, s.unexpected[:3]))
        if s.errors:
            r["script_errors"] = s.errors[:5]
        internal = s.codes.get("INTERNAL", 0) + s.codes.get("UNKNOWN", 0)
        r["internal_or_unknown"] = internal
        r["work_dir"] = self.work
        r["failures"] = self.failures
        r["verdict"] = "PASS" if not self.failures else "FAIL"


def print_report(r):
    print("\n==== soak report ====")
    c = r.get("config", {})
    print("duration %.0f s (load %.0f s), %d clients, server workers %d, nproc %d, loadavg %s -> %s"
          % (r.get("duration_s", 0), r.get("load_seconds") or 0, c.get("clients", 0),
             c.get("workers", 0), c.get("nproc", 0), c.get("loadavg_before"), c.get("loadavg_after")))
    print("body jobs: %s" % c.get("body_jobs"))
    print("requests (%d) by kind:" % r.get("requests_total", 0))
    for k, n in r.get("requests_by_kind", {}).items():
        print("  %-34s %6d  %s" % (k, n, r["outcomes_by_kind"].get(k, {})))
    print("responses by status code: %s" % r.get("responses_by_code"))
    print("responses by method:")
    for m, codes in r.get("responses_by_method", {}).items():
        print("  %-16s %s" % (m, codes))
    print("latency (ms, OK outcomes):")
    for k, v in r.get("latency_ms", {}).items():
        print("  %-34s n=%-6d p50 %-8s p99 %-8s max %s" % (k, v["n"], v.get("p50"), v.get("p99"), v.get("max")))
    print("other figures (ms):")
    for k, v in r.get("figures_ms", {}).items():
        print("  %-34s n=%-6d p50 %-8s p99 %-8s max %s" % (k, v["n"], v.get("p50"), v.get("p99"), v.get("max")))
    print("counters: %s" % r.get("counters"))
    print("jobs: %s" % r.get("jobs"))
    print("tenant running: %s; limits hit: %s" % (r.get("tenant_running"), r.get("limits_hit")))
    print("RSS every sample (t s: MB / fds / threads):")
    print("  " + "  ".join("%s:%s/%s/%s" % (x["t"], x["rss_mb"], x["fds"], x["threads"])
                           for x in r.get("samples", [])))
    print("rss: %s" % r.get("rss"))
    print("fds: %s" % r.get("fds"))
    print("threads: %s" % r.get("threads"))
    k = r.get("kill")
    if k:
        print("kill: in flight %s, answers %s" % (k.get("in_flight_at_kill"), [
            (x["call"], x["code"], x["answer_after_kill_s"]) for x in k.get("clients", []) if x["in_flight_at_kill"]]))
        print("      call on the dead server %s; restart %.2f s same port %s; after: %s; restarted exit %s"
              % (k.get("call_on_dead_server"), k.get("restart_seconds", 0), k.get("restart_same_port"),
                 [(x["check"], x["code"]) for x in k.get("after_restart", [])], k.get("restarted_sigterm_exit_code")))
    if r.get("after_restart_load"):
        print("load on the restarted server: %s; its end: %s" % (r["after_restart_load"], k.get("restarted_at_end")))
    print("unexpected answers: %d" % r.get("unexpected_count", 0))
    for u in r.get("unexpected", [])[:10]:
        print("  %s" % u)
    print("work dir: %s" % r.get("work_dir"))
    print("VERDICT: %s" % r.get("verdict"))
    for f in r.get("failures", []):
        print("  - " + f)


def main():
    global grpc, pb, tryon_pb2_grpc, health_pb2, health_pb2_grpc
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--server-binary", required=True)
    p.add_argument("--cli", required=True)
    p.add_argument("--stubs", required=True, help="directory of tryon_pb2.py, tryon_pb2_grpc.py, health_pb2*.py")
    p.add_argument("--data", help="shared data (makehuman/, ansur2/): adapt_body and Predict")
    p.add_argument("--seconds", type=float, default=600)
    p.add_argument("--out", help="the report as JSON")
    p.add_argument("--workers", type=int, default=2, help="the server's worker threads")
    p.add_argument("--clients", type=int, default=4, help="load threads")
    p.add_argument("--sample-seconds", type=float, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--warm-heap-mb", type=int, help="passed to the server (default: its own, 256)")
    p.add_argument("--work", help="working directory (default: a new temporary one, removed on PASS)")
    args = p.parse_args()
    for path in (args.server_binary, args.cli):
        if not os.access(path, os.X_OK):
            p.error("not executable: %s" % path)
    if args.seconds < 20:
        p.error("--seconds must be at least 20")
    for k in ("http_proxy", "https_proxy", "all_proxy", "grpc_proxy", "HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY"):
        os.environ.pop(k, None)
    sys.path.insert(0, os.path.abspath(args.stubs))
    import grpc as grpc_module
    import health_pb2 as health_pb2_module
    import health_pb2_grpc as health_pb2_grpc_module
    import tryon_pb2 as pb_module
    import tryon_pb2_grpc as tryon_pb2_grpc_module
    grpc, pb, tryon_pb2_grpc = grpc_module, pb_module, tryon_pb2_grpc_module
    health_pb2, health_pb2_grpc = health_pb2_module, health_pb2_grpc_module

    signal.signal(signal.SIGTERM, e2e_support.interrupt)
    soak = Soak(args)
    try:
        report = soak.run()
    except (RuntimeError, OSError, subprocess.SubprocessError) as e:
        traceback.print_exc()
        print("soak: set-up or server failure: %s" % e)
        if soak.server is not None and soak.server.alive():
            soak.server.stop()
        return 2
    except KeyboardInterrupt:
        print("soak: interrupted")
        if soak.server is not None and soak.server.alive():
            soak.server.stop()
        return 1
    finally:
        if soak.server is not None and soak.server.alive():
            soak.server.stop()
    print_report(report)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(report, f, indent=1)
        print("report written to %s" % args.out)
    if report["verdict"] == "PASS" and not args.work:
        shutil.rmtree(soak.work, ignore_errors=True)
    return 0 if report["verdict"] == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
