#!/usr/bin/python3
"""End-to-end: a non-C++ shop backend drives tryon-server over gRPC with grpcio.

Usage: python_interop_test.py TRYON_SERVER TRYON_CLI STUBS_DIR DATA_DIR [unittest args]

Starts a real tryon-server on a free loopback port, makes its own meshes (a bent grid, a copy of
it moved by a known similarity map, and a differently shaped target of the same topology),
converts them to Draco with the `tryon convert` CLI, then checks the API from Python: health,
chunked PutAsset, Run (events and result geometry), Submit/Get/Watch, and the error codes.
The server is always stopped with SIGTERM in a finally, and must exit 0.
"""

import hashlib
import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402
import urllib.request

if len(sys.argv) < 5:
    sys.exit(__doc__)
SERVER_BIN, CLI_BIN, STUBS_DIR, DATA_DIR = sys.argv[1:5]
sys.path.insert(0, STUBS_DIR)

import grpc  # noqa: E402
import health_pb2  # noqa: E402
import health_pb2_grpc  # noqa: E402
import tryon_pb2 as pb  # noqa: E402
import tryon_pb2_grpc  # noqa: E402

CHUNK = 64 * 1024
RPC_TIMEOUT_S = 30
# Child processes (and grpcio) must not route loopback traffic through a proxy.
CHILD_ENV = e2e_support.CHILD_ENV
for _k in ("http_proxy", "https_proxy", "all_proxy", "grpc_proxy",
           "HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY"):
    os.environ.pop(_k, None)


# ---------------------------------------------------------------------------------------------
# The server process




SERVER = None  # set in main()
WORK = None    # temporary directory, set in main()


# ---------------------------------------------------------------------------------------------
# Meshes: written and parsed here, converted by the CLI


def grid(n, shape):
    """An n x n vertex grid over [0,1]^2, two triangles per cell; shape(u, v) -> (x, y, z)."""
    verts = [shape(i / (n - 1), j / (n - 1)) for j in range(n) for i in range(n)]
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i, (j + 1) * n + i + 1
            faces.append((a, b, d))
            faces.append((a, d, c))
    return verts, faces


def bent(u, v):  # the source: a sheet bent in z
    return (u, v, 0.3 * math.sin(math.pi * u) + 0.1 * v * v)


def other_shape(u, v):  # the target: same topology, a different (larger, twisted) shape
    x, y = 1.4 * u - 0.2, 1.1 * v + 0.15 * u
    return (x, y, 0.25 * math.cos(2.0 * v) - 0.2 * u * u + 0.05 * math.sin(5 * u))


def rotation(axis, angle):
    x, y, z = axis
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


# The known map: a similarity (rotation about a slanted axis, uniform scale) plus a translation.
# Sumner-Popovic frames (fourth vertex n / sqrt|n|) reproduce such a map exactly on any target.
MAP_A = [[1.2 * e for e in row] for row in rotation((0.3, -0.5, 0.8), 0.6)]
MAP_T = (0.4, -0.25, 0.7)


def apply_affine(a, t, verts):
    return [tuple(sum(a[r][k] * p[k] for k in range(3)) + t[r] for r in range(3)) for p in verts]


def centroid(verts):
    n = float(len(verts))
    return tuple(sum(p[k] for p in verts) / n for k in range(3))


def write_obj(path, verts, faces):
    with open(path, "w") as f:
        f.write("# written by python_interop_test.py\n")
        for p in verts:
            f.write("v %.9g %.9g %.9g\n" % p)
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))


def read_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                verts.append(tuple(float(x) for x in parts[1:4]))
            elif parts[0] == "f":
                faces.append(tuple(int(x.split("/")[0]) - 1 for x in parts[1:]))
    return verts, faces


def cli(*args, check=True):
    proc = subprocess.run([CLI_BIN, *args], capture_output=True, text=True, env=CHILD_ENV,
                          timeout=60)
    if check and proc.returncode != 0:
        raise AssertionError("tryon %s exited %d\nstdout:\n%s\nstderr:\n%s"
                             % (" ".join(args), proc.returncode, proc.stdout, proc.stderr))
    return proc


def obj_to_drc(name, verts, faces):
    obj = os.path.join(WORK, name + ".obj")
    drc = os.path.join(WORK, name + ".drc")
    write_obj(obj, verts, faces)
    cli("convert", obj, drc)
    with open(drc, "rb") as f:
        return f.read()


def drc_to_obj(name, data):
    drc = os.path.join(WORK, name + ".drc")
    obj = os.path.join(WORK, name + ".obj")
    with open(drc, "wb") as f:
        f.write(data)
    cli("convert", drc, obj)
    return read_obj(obj)


def max_deviation(actual, expected):
    return max(math.dist(p, q) for p, q in zip(actual, expected))


def bbox_diagonal(verts):
    lo = [min(p[k] for p in verts) for k in range(3)]
    hi = [max(p[k] for p in verts) for k in range(3)]
    return math.dist(lo, hi)


# ---------------------------------------------------------------------------------------------
# gRPC helpers


def channel():
    return grpc.insecure_channel(SERVER.address, options=[
        ("grpc.enable_http_proxy", 0),
        ("grpc.max_receive_message_length", 64 << 20),
        ("grpc.max_send_message_length", 64 << 20)])


def put_asset(stub, data, chunk=CHUNK):
    def chunks():
        for off in range(0, len(data), chunk):
            yield pb.AssetChunk(data=data[off:off + chunk])
    return stub.PutAsset(chunks(), timeout=RPC_TIMEOUT_S)


def run_events(stub, request):
    """All events of a Run stream and the final status: (events, None) or (events, RpcError)."""
    events = []
    try:
        for event in stub.Run(request, timeout=RPC_TIMEOUT_S):
            events.append(event)
    except grpc.RpcError as e:
        return events, e
    return events, None


def by_hash(sha):
    return pb.MeshInput(asset_sha256=sha)


class Fixture:
    """Meshes and their Draco bytes, made once."""
    made = False

    @classmethod
    def make(cls):
        if cls.made:
            return
        cls.ref_v, cls.faces = grid(20, bent)
        cls.def_v = apply_affine(MAP_A, MAP_T, cls.ref_v)
        cls.tgt_v, tgt_faces = grid(20, other_shape)
        assert tgt_faces == cls.faces
        cls.ref = obj_to_drc("source_ref", cls.ref_v, cls.faces)
        cls.deformed = obj_to_drc("source_deformed", cls.def_v, cls.faces)
        cls.target = obj_to_drc("target", cls.tgt_v, cls.faces)
        # The expected result: the map's linear part on the target, about the target's centroid,
        # moved by the source's centroid motion.
        c_t, c_r, c_d = centroid(cls.tgt_v), centroid(cls.ref_v), centroid(cls.def_v)
        shift = tuple(c_t[k] + c_d[k] - c_r[k] for k in range(3))
        centred = [tuple(p[k] - c_t[k] for k in range(3)) for p in cls.tgt_v]
        cls.expected = apply_affine(MAP_A, shift, centred)
        cls.tolerance = 1e-4 * bbox_diagonal(cls.expected)
        cls.made = True


def inline_transfer(ref=None, deformed=None, target=None):
    F = Fixture
    return pb.JobRequest(transfer=pb.TransferJob(
        source_reference=pb.MeshInput(draco=F.ref if ref is None else ref),
        source_deformed=[pb.MeshInput(draco=F.deformed if deformed is None else deformed)],
        target=pb.MeshInput(draco=F.target if target is None else target)))


# ---------------------------------------------------------------------------------------------
# Tests


class InteropTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        Fixture.make()
        cls.channel = channel()
        cls.stub = tryon_pb2_grpc.TryonStub(cls.channel)
        cls.health = health_pb2_grpc.HealthStub(cls.channel)

    @classmethod
    def tearDownClass(cls):
        cls.channel.close()

    def assertGeometry(self, obj_verts, obj_faces, expected=None):
        F = Fixture
        expected = F.expected if expected is None else expected
        self.assertEqual(len(obj_verts), len(F.tgt_v), "vertex count of the result")
        self.assertEqual(obj_faces, F.faces, "the result keeps the target's faces in order")
        dev = max_deviation(obj_verts, expected)
        self.assertLess(dev, F.tolerance,
                        "the similarity map is not reproduced on the target (max deviation %g)"
                        % dev)

    # --- health -------------------------------------------------------------------------------

    def test_health_serving(self):
        for service in ("", "tryon.v1.Tryon"):
            with self.subTest(service=service):
                r = self.health.Check(health_pb2.HealthCheckRequest(service=service),
                                      timeout=RPC_TIMEOUT_S)
                self.assertEqual(r.status, health_pb2.HealthCheckResponse.SERVING)

    def test_health_unknown_service_not_found(self):
        with self.assertRaises(grpc.RpcError) as cm:
            self.health.Check(health_pb2.HealthCheckRequest(service="no.such.Service"),
                              timeout=RPC_TIMEOUT_S)
        self.assertEqual(cm.exception.code(), grpc.StatusCode.NOT_FOUND)

    def test_metrics_endpoint(self):
        url = "http://127.0.0.1:%d/metrics" % SERVER.metrics_port
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
        with opener.open(url, timeout=10) as r:
            self.assertEqual(r.status, 200)
            body = r.read().decode()
        self.assertIn("# TYPE", body)

    # --- assets -------------------------------------------------------------------------------

    def test_put_asset_sha256(self):
        ref = put_asset(self.stub, Fixture.ref)
        self.assertEqual(ref.sha256, hashlib.sha256(Fixture.ref).hexdigest())
        self.assertEqual(ref.size_bytes, len(Fixture.ref))

    def test_put_asset_many_chunks(self):
        # A 120 x 120 grid is well over 64 KiB: several chunks.
        v, f = grid(120, bent)
        data = obj_to_drc("big", v, f)
        self.assertGreater(len(data), 2 * CHUNK)
        ref = put_asset(self.stub, data)
        self.assertEqual(ref.sha256, hashlib.sha256(data).hexdigest())
        self.assertEqual(ref.size_bytes, len(data))
        # Uploading again gives the same id.
        self.assertEqual(put_asset(self.stub, data).sha256, ref.sha256)

    def test_put_asset_chunk_over_limit(self):
        with self.assertRaises(grpc.RpcError) as cm:
            put_asset(self.stub, b"\0" * (CHUNK + 1), chunk=CHUNK + 1)
        self.assertEqual(cm.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)

    def test_put_asset_empty(self):
        with self.assertRaises(grpc.RpcError) as cm:
            self.stub.PutAsset(iter(()), timeout=RPC_TIMEOUT_S)
        self.assertEqual(cm.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)

    # --- Run ------------------------------------------------------------------------------------

    def test_run_by_asset_hash(self):
        F = Fixture
        shas = [put_asset(self.stub, d).sha256 for d in (F.ref, F.deformed, F.target)]
        for sha, data in zip(shas, (F.ref, F.deformed, F.target)):
            self.assertEqual(sha, hashlib.sha256(data).hexdigest())
        request = pb.JobRequest(
            client_tag="python-interop",
            transfer=pb.TransferJob(source_reference=by_hash(shas[0]),
                                    source_deformed=[by_hash(shas[1])],
                                    target=by_hash(shas[2])))
        events, error = run_events(self.stub, request)
        self.assertIsNone(error, "Run failed: %s" % (error and error.details()))
        kinds = [e.WhichOneof("event") for e in events]
        self.assertEqual(kinds[0], "accepted")
        self.assertEqual(kinds[-1], "result")
        self.assertTrue(all(e.job_id == events[0].job_id and e.job_id for e in events))
        finished = [e.stage_finished.name for e in events if e.HasField("stage_finished")]
        for stage in ("decode", "validate", "prepare", "decode_poses", "transfer", "encode"):
            self.assertIn(stage, finished)
        self.assertLess(finished.index("decode"), finished.index("validate"))
        self.assertLess(finished.index("transfer"), finished.index("encode"))
        started = [e.stage_started.name for e in events if e.HasField("stage_started")]
        self.assertEqual(started, finished)
        times = [e.time_unix_ms for e in events]
        self.assertEqual(times, sorted(times))
        self.assertGreater(times[0], 1.5e12)

        result = events[-1].result
        self.assertEqual(len(result.meshes), 1)
        mesh = result.meshes[0]
        self.assertEqual(mesh.name, "result")
        self.assertEqual(mesh.num_vertices, len(F.tgt_v))
        self.assertEqual(mesh.num_faces, len(F.faces))
        self.assertGreaterEqual(result.queue_ms, 0)
        self.assertGreater(result.run_ms, 0)
        if result.stages:  # JobResult.stages, when filled, lists the same stages
            self.assertEqual([s.name for s in result.stages], finished)
        with open(os.path.join(WORK, "result_by_hash.drc"), "wb") as f:
            f.write(mesh.draco)
        verts, faces = drc_to_obj("result_by_hash", mesh.draco)
        self.assertGeometry(verts, faces)

    def test_run_inline_two_poses(self):
        F = Fixture
        # Pose 1: the known map; pose 0: the identity (the result is the target itself).
        request = pb.JobRequest(transfer=pb.TransferJob(
            source_reference=pb.MeshInput(draco=F.ref, expected_vertices=len(F.ref_v),
                                          expected_faces=len(F.faces)),
            source_deformed=[pb.MeshInput(draco=F.ref), pb.MeshInput(draco=F.deformed)],
            target=pb.MeshInput(draco=F.target)))
        events, error = run_events(self.stub, request)
        self.assertIsNone(error, "Run failed: %s" % (error and error.details()))
        result = events[-1].result
        self.assertEqual([m.name for m in result.meshes], ["result_0", "result_1"])
        progress = [e.progress.fraction for e in events if e.HasField("progress")]
        self.assertTrue(progress and progress[-1] == 1.0, progress)
        verts, faces = drc_to_obj("result_pose0", result.meshes[0].draco)
        self.assertGeometry(verts, faces, expected=F.tgt_v)
        verts, faces = drc_to_obj("result_pose1", result.meshes[1].draco)
        self.assertGeometry(verts, faces)

    def test_run_quantized_output(self):
        request = inline_transfer()
        request.output.position_quantization_bits = 14
        events, error = run_events(self.stub, request)
        self.assertIsNone(error, "Run failed: %s" % (error and error.details()))
        mesh = events[-1].result.meshes[0]
        verts, _ = drc_to_obj("result_q14", mesh.draco)
        self.assertEqual(len(verts), len(Fixture.tgt_v))
        # 14 bits over the bounding box: about 1e-4 of it per step.
        self.assertLess(max_deviation(verts, Fixture.expected),
                        2e-3 * bbox_diagonal(Fixture.expected))

    # --- Submit / Get / Watch -----------------------------------------------------------------

    def test_submit_get_watch(self):
        submitted = self.stub.Submit(inline_transfer(), timeout=RPC_TIMEOUT_S)
        self.assertTrue(submitted.job_id)
        self.assertGreaterEqual(submitted.queue_position, 0)
        deadline = time.monotonic() + 60
        while True:
            status = self.stub.Get(pb.GetRequest(job_id=submitted.job_id, omit_meshes=True),
                                   timeout=RPC_TIMEOUT_S)
            if status.state in (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED,
                                pb.JOB_STATE_CANCELLED):
                break
            self.assertLess(time.monotonic(), deadline, "job still %s after 60 s"
                            % pb.JobState.Name(status.state))
            time.sleep(0.05)
        self.assertEqual(pb.JobState.Name(status.state), "JOB_STATE_SUCCEEDED",
                         status.error.message)
        self.assertEqual(status.job_id, submitted.job_id)
        self.assertEqual(status.job_type, "transfer")
        self.assertFalse(status.HasField("error"))
        self.assertEqual(len(status.result.meshes), 1)
        self.assertEqual(status.result.meshes[0].draco, b"", "omit_meshes=true still sent bytes")
        self.assertEqual(status.result.meshes[0].num_vertices, len(Fixture.tgt_v))
        stage_names = [s.name for s in status.stages]
        for stage in ("decode", "validate", "prepare", "decode_poses", "transfer", "encode"):
            self.assertIn(stage, stage_names)

        full = self.stub.Get(pb.GetRequest(job_id=submitted.job_id), timeout=RPC_TIMEOUT_S)
        verts, faces = drc_to_obj("result_get", full.result.meshes[0].draco)
        self.assertGeometry(verts, faces)

        # A late watcher sees the whole history, from accepted to result, then OK.
        events = list(self.stub.Watch(pb.WatchRequest(job_id=submitted.job_id),
                                      timeout=RPC_TIMEOUT_S))
        kinds = [e.WhichOneof("event") for e in events]
        self.assertEqual(kinds[0], "accepted")
        self.assertEqual(kinds[-1], "result")
        self.assertTrue(all(e.job_id == submitted.job_id for e in events))
        self.assertEqual([e.stage_finished.name for e in events if e.HasField("stage_finished")],
                         stage_names)
        self.assertEqual(events[-1].result.meshes[0].draco, full.result.meshes[0].draco)

        # Cancelling a finished job leaves it finished.
        cancelled = self.stub.Cancel(pb.CancelRequest(job_id=submitted.job_id),
                                     timeout=RPC_TIMEOUT_S)
        self.assertEqual(pb.JobState.Name(cancelled.state), "JOB_STATE_SUCCEEDED")

    # --- errors ---------------------------------------------------------------------------------

    def assertRunFails(self, request, code):
        events, error = run_events(self.stub, request)
        self.assertIsNotNone(error, "Run succeeded, expected %s" % code.name)
        self.assertEqual(error.code(), code, error.details())
        return events, error

    def test_unknown_asset_not_found(self):
        unknown = hashlib.sha256(b"never uploaded").hexdigest()
        request = inline_transfer()
        request.transfer.target.CopyFrom(by_hash(unknown))
        _, error = self.assertRunFails(request, grpc.StatusCode.NOT_FOUND)
        self.assertIn(unknown, error.details())
        with self.assertRaises(grpc.RpcError) as cm:
            self.stub.Submit(request, timeout=RPC_TIMEOUT_S)
        self.assertEqual(cm.exception.code(), grpc.StatusCode.NOT_FOUND)

    def test_malformed_asset_hash_invalid(self):
        request = inline_transfer()
        request.transfer.target.CopyFrom(by_hash("ABC"))
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("target", error.details())

    def test_garbage_draco_invalid_argument(self):
        request = inline_transfer(target=b"this is not a draco bitstream" * 4)
        events, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("target", error.details(), "the message should name the mesh")
        errors = [e.error for e in events if e.HasField("error")]
        if errors:  # the stream may carry the error as its last event too
            self.assertEqual(errors[-1].code_name, "INVALID_ARGUMENT")
            self.assertEqual(errors[-1].code, grpc.StatusCode.INVALID_ARGUMENT.value[0])
            self.assertIn("target", errors[-1].message)
        self.assertFalse(any(e.HasField("result") for e in events))

    def test_garbage_draco_submit_then_get_failed(self):
        request = inline_transfer(ref=b"\x00\x01garbage\xff" * 10)
        job_id = self.stub.Submit(request, timeout=RPC_TIMEOUT_S).job_id
        deadline = time.monotonic() + 30
        while True:
            status = self.stub.Get(pb.GetRequest(job_id=job_id), timeout=RPC_TIMEOUT_S)
            if status.state in (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED,
                                pb.JOB_STATE_CANCELLED) or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        self.assertEqual(pb.JobState.Name(status.state), "JOB_STATE_FAILED")
        self.assertEqual(status.error.code_name, "INVALID_ARGUMENT")
        self.assertIn("source_reference", status.error.message)

    def test_missing_target_invalid_argument(self):
        request = inline_transfer()
        request.transfer.ClearField("target")
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("target", error.details())

    def test_no_pose_invalid_argument(self):
        request = inline_transfer()
        del request.transfer.source_deformed[:]
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("source_deformed", error.details())

    def test_expected_vertices_mismatch_invalid_argument(self):
        request = inline_transfer()
        request.transfer.target.expected_vertices = len(Fixture.tgt_v) + 1
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("target", error.details())

    def test_mismatched_topology_invalid_argument(self):
        v, f = grid(15, other_shape)
        request = inline_transfer(target=obj_to_drc("target_15", v, f))
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("target", error.details())

    def test_run_raw_positions(self):
        # Opt-in: the result as little-endian float32 x y z per vertex, no Draco bytes; the
        # target's faces stay the client's.
        F = Fixture
        request = inline_transfer()
        request.output.raw_positions = True
        events, error = run_events(self.stub, request)
        self.assertIsNone(error, "Run failed: %s" % (error and error.details()))
        mesh = events[-1].result.meshes[0]
        self.assertEqual(mesh.draco, b"")
        n = len(F.tgt_v)
        self.assertEqual(mesh.num_vertices, n)
        self.assertEqual(len(mesh.positions_f32), 12 * n)
        values = struct.unpack("<%df" % (3 * n), mesh.positions_f32)
        verts = [values[3 * i:3 * i + 3] for i in range(n)]
        dev = max_deviation(verts, F.expected)
        self.assertLess(dev, F.tolerance, "raw positions off by %g" % dev)

    def test_raw_positions_with_quantization_invalid_argument(self):
        request = inline_transfer()
        request.output.raw_positions = True
        request.output.position_quantization_bits = 12
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("raw_positions", error.details())

    def test_bad_quantization_invalid_argument(self):
        request = inline_transfer()
        request.output.position_quantization_bits = 3
        self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)

    def test_empty_request_invalid_argument(self):
        self.assertRunFails(pb.JobRequest(), grpc.StatusCode.INVALID_ARGUMENT)

    def test_adapt_body_without_template_is_failed_precondition(self):
        # This server runs without --templates: the job is refused at once, saying what to do.
        request = pb.JobRequest(adapt_body=pb.AdaptBodyJob(
            gender="female", measurements={"stature": 1650.0, "waistcircumference": 780.0}))
        self.assertRunFails(request, grpc.StatusCode.FAILED_PRECONDITION)
        with self.assertRaises(grpc.RpcError) as cm:
            self.stub.Submit(request, timeout=RPC_TIMEOUT_S)
        self.assertEqual(cm.exception.code(), grpc.StatusCode.FAILED_PRECONDITION)
        self.assertIn("import-makehuman", cm.exception.details())

    def test_fit_on_meshes_that_are_not_bodies_is_invalid_argument(self):
        # Sleeve tubes 400 mm long are no person: the fit job says which mesh and why.
        F = Fixture
        request = pb.JobRequest(fit=pb.FitJob(reference_body=pb.MeshInput(draco=F.ref),
                                              garment=pb.MeshInput(draco=F.deformed),
                                              target_body=pb.MeshInput(draco=F.target)))
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("reference_body", error.details())
        # An option out of range is refused before any work, by its field's name.
        request.fit.options.repair_rounds = 21
        _, error = self.assertRunFails(request, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("fit.options.repair_rounds", error.details())

    def test_unknown_job_id_not_found(self):
        for name, call in (
                ("Get", lambda: self.stub.Get(pb.GetRequest(job_id="j-no-such-job"),
                                              timeout=RPC_TIMEOUT_S)),
                ("Cancel", lambda: self.stub.Cancel(pb.CancelRequest(job_id="j-no-such-job"),
                                                    timeout=RPC_TIMEOUT_S)),
                ("Watch", lambda: list(self.stub.Watch(pb.WatchRequest(job_id="j-no-such-job"),
                                                       timeout=RPC_TIMEOUT_S)))):
            with self.subTest(rpc=name):
                with self.assertRaises(grpc.RpcError) as cm:
                    call()
                self.assertEqual(cm.exception.code(), grpc.StatusCode.NOT_FOUND)
                self.assertIn("j-no-such-job", cm.exception.details())


class RealDataTest(unittest.TestCase):
    """A real draped T-shirt from the shared data (skipped, saying so, without it)."""

    TEE = "garments/korosteleva2021_tees"

    def test_real_garment_similarity(self):
        folder = os.path.join(DATA_DIR, self.TEE)
        if not os.path.isdir(folder):
            self.skipTest("shared data not found at %s" % folder)
        objs = sorted(os.path.join(root, n) for root, _, names in os.walk(folder)
                      for n in names if n.endswith("_sim.obj"))
        if not objs:
            self.skipTest("no *_sim.obj under %s" % folder)
        # Through the CLI and back, so the vertex order is the one tryon reads.
        drc = os.path.join(WORK, "tee.drc")
        cli("convert", objs[0], drc)
        ref_obj = os.path.join(WORK, "tee_ref.obj")
        cli("convert", drc, ref_obj)
        ref_v, faces = read_obj(ref_obj)
        self.assertGreater(len(ref_v), 1000)
        # Centimetres, as shipped. The source pose: the known map. The target: the same tee
        # graded a size larger (non-uniform scale about its centroid).
        def_v = apply_affine(MAP_A, MAP_T, ref_v)
        c_r = centroid(ref_v)
        tgt_v = [(c_r[0] + 1.08 * (p[0] - c_r[0]), c_r[1] + 1.03 * (p[1] - c_r[1]),
                  c_r[2] + 1.12 * (p[2] - c_r[2])) for p in ref_v]
        def_data = obj_to_drc("tee_deformed", def_v, faces)
        tgt_data = obj_to_drc("tee_target", tgt_v, faces)
        with open(drc, "rb") as f:
            ref_data = f.read()
        with channel() as ch:
            stub = tryon_pb2_grpc.TryonStub(ch)
            ref_sha = put_asset(stub, ref_data).sha256
            self.assertEqual(ref_sha, hashlib.sha256(ref_data).hexdigest())
            events, error = run_events(stub, pb.JobRequest(transfer=pb.TransferJob(
                source_reference=by_hash(ref_sha),
                source_deformed=[pb.MeshInput(draco=def_data), pb.MeshInput(draco=def_data)],
                target=pb.MeshInput(draco=tgt_data))))
        self.assertIsNone(error, "Run failed: %s" % (error and error.details()))
        result = events[-1].result
        c_t, c_d = centroid(tgt_v), centroid(def_v)
        expected = apply_affine(MAP_A, tuple(c_t[k] + c_d[k] - c_r[k] for k in range(3)),
                                [tuple(p[k] - c_t[k] for k in range(3)) for p in tgt_v])
        for i, mesh in enumerate(result.meshes):
            verts, out_faces = drc_to_obj("tee_result_%d" % i, mesh.draco)
            self.assertEqual(len(verts), len(tgt_v))
            self.assertEqual(out_faces, faces)
            dev = max_deviation(verts, expected)
            self.assertLess(dev, 1e-4 * bbox_diagonal(expected), "max deviation %g cm" % dev)


class BodyApiTest(unittest.TestCase):
    """Predict and adapt_body from Python, on a second server with the survey and a template."""

    @classmethod
    def setUpClass(cls):
        cls.server = None
        makehuman = os.path.join(DATA_DIR, "makehuman")
        ansur = os.path.join(DATA_DIR, "ansur2")
        if not (os.path.isdir(makehuman) and os.path.isdir(ansur)):
            raise unittest.SkipTest("shared data missing: %s, %s" % (makehuman, ansur))
        templates = os.path.join(WORK, "templates")
        os.makedirs(templates)
        cli("template", "import-makehuman", makehuman, "-o",
            os.path.join(templates, "makehuman.drc"))
        cls.server = e2e_support.ServerProcess(
            SERVER_BIN, ("--ansur-dir", ansur, "--templates", templates))
        cls.channel = grpc.insecure_channel(cls.server.address)
        cls.stub = tryon_pb2_grpc.TryonStub(cls.channel)

    @classmethod
    def tearDownClass(cls):
        if cls.server is not None:
            cls.channel.close()
            code = cls.server.stop()
            if code != 0:
                raise AssertionError("second tryon-server exited %s" % code)

    def test_predict_keeps_given_values(self):
        response = self.stub.Predict(pb.PredictRequest(
            gender="male", measurements={"stature": 1800.0, "weightkg": 85.0}),
            timeout=RPC_TIMEOUT_S)
        by_name = {m.name: m for m in response.measurements}
        self.assertEqual(by_name["stature"].value, 1800.0)
        self.assertEqual(by_name["stature"].source, "given")
        chest = by_name["chestcircumference"]
        self.assertEqual(chest.source, "predicted")
        # An 1800 mm, 85 kg man: chest around 1000-1100 mm; the survey's SD given both is ~40 mm.
        self.assertTrue(950 < chest.value < 1150, chest.value)
        self.assertTrue(10 < chest.stddev < 80, chest.stddev)

    def test_cli_predict_and_adapt_body(self):
        # The same capabilities as a shop's data team would use them from the shell.
        proc = cli("predict", "--server", self.server.address, "--gender", "female",
                   "--measure", "stature=1650", "--format", "json")
        rows = {m["name"]: m for m in json.loads(proc.stdout)["measurements"]}
        self.assertEqual(rows["stature"]["source"], "given")
        self.assertEqual(rows["waistcircumference"]["source"], "predicted")
        out = os.path.join(WORK, "body.obj")
        proc = cli("run", "adapt-body", "--server", self.server.address, "--gender", "female",
                   "--measure", "stature=1650", "--measure", "waistcircumference=780",
                   "--pose", os.path.join(DATA_DIR, "makehuman", "poses", "walk1.bvh"),
                   "--frame", "7", "-o", out)
        self.assertIn("waistcircumference", proc.stdout)
        self.assertIn("stage adapt", proc.stdout)
        with open(out) as f:
            vertices = sum(1 for line in f if line.startswith("v "))
        self.assertEqual(vertices, 13380)

    def test_adapt_body_meets_the_given_measurements(self):
        request = pb.JobRequest(adapt_body=pb.AdaptBodyJob(
            gender="female", measurements={"stature": 1620.0, "buttockcircumference": 1000.0}))
        events, error = run_events(self.stub, request)
        self.assertIsNone(error, error and error.details())
        result = events[-1].result
        self.assertEqual(result.meshes[0].num_vertices, 13380)
        given = [m for m in result.measurements if m.source == "given"]
        self.assertEqual(len(given), 2)
        for m in given:
            self.assertTrue(m.HasField("measured"), m.name)
            self.assertAlmostEqual(m.measured, m.value, delta=1.0, msg=m.name)


def main():
    global SERVER, WORK
    for path in (SERVER_BIN, CLI_BIN):
        if not os.access(path, os.X_OK):
            sys.exit("not executable: %s" % path)
    signal.signal(signal.SIGTERM, e2e_support.interrupt)
    signal.signal(signal.SIGALRM, e2e_support.interrupt)
    signal.alarm(110)  # below the ctest TIMEOUT of 120 s
    WORK = tempfile.mkdtemp(prefix="tryon-e2e-py-")
    ok = False
    code = None
    try:
        SERVER = e2e_support.ServerProcess(SERVER_BIN)
        print("tryon-server pid %d on %s (metrics %d)"
              % (SERVER.proc.pid, SERVER.address, SERVER.metrics_port), flush=True)
        try:
            program = unittest.main(argv=[sys.argv[0], *sys.argv[5:]], exit=False, verbosity=2)
            ok = program.result.wasSuccessful()
        finally:
            code = SERVER.stop()
            print("tryon-server exited with code %s" % code, flush=True)
            if code != 0 or not ok:
                print("---- tryon-server output ----\n" + SERVER.output(), flush=True)
    finally:
        shutil.rmtree(WORK, ignore_errors=True)
    if code != 0:
        print("FAIL: tryon-server did not exit 0 on SIGTERM (exit code %s)" % code)
    return 0 if ok and code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
