#!/usr/bin/python3
"""End-to-end: the `tryon` CLI as a user runs it, against a real tryon-server.

Usage: cli_test.py TRYON_SERVER TRYON_CLI STUBS_DIR DATA_DIR [unittest args]

Starts tryon-server on a free loopback port, writes its own OBJ meshes (a bent grid, a copy moved
by a known similarity map, a differently shaped target of the same topology) and runs the CLI's
commands: run, submit/watch/get/cancel, put, health, convert, bench, demo, and its error paths
(exit 1 with "tryon: CODE: message", exit 2 for bad usage). The server is always stopped with
SIGTERM in a finally, and must exit 0.

Results are measured here, from the OBJ files written, against a truth this script computes: the
similarity map on the grids; in pattern mode (two Korosteleva tees) the identity pose and a
rigid motion of the source; the demo's two results against its elbow bend redone in Python (the
demo's own printed errors are not read).
"""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402

if len(sys.argv) < 5:
    sys.exit(__doc__)
# Absolute: the CLI runs with its working directory in the scratch dir, so a relative
# build/tryon given on the command line would not be found there.
SERVER_BIN, CLI_BIN, STUBS_DIR, DATA_DIR = (os.path.abspath(p) for p in sys.argv[1:5])

CHILD_ENV = e2e_support.CHILD_ENV
CLI_TIMEOUT_S = 90




SERVER = None
WORK = None


# ---------------------------------------------------------------------------------------------
# Meshes


def grid(n, shape):
    verts = [shape(i / (n - 1), j / (n - 1)) for j in range(n) for i in range(n)]
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i, (j + 1) * n + i + 1
            faces.append((a, b, d))
            faces.append((a, d, c))
    return verts, faces


def bent(u, v):
    return (u, v, 0.3 * math.sin(math.pi * u) + 0.1 * v * v)


def other_shape(u, v):
    return (1.4 * u - 0.2, 1.1 * v + 0.15 * u,
            0.25 * math.cos(2.0 * v) - 0.2 * u * u + 0.05 * math.sin(5 * u))


def rotation(axis, angle):
    x, y, z = axis
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


# A similarity map (rotation + uniform scale) and a translation: reproduced exactly on the target.
MAP_A = [[0.9 * e for e in row] for row in rotation((-0.2, 0.7, 0.4), 0.8)]
MAP_T = (-0.3, 0.5, 0.2)


def apply_affine(a, t, verts):
    return [tuple(sum(a[r][k] * p[k] for k in range(3)) + t[r] for r in range(3)) for p in verts]


def centroid(verts):
    return tuple(sum(p[k] for p in verts) / len(verts) for k in range(3))


def write_obj(path, verts, faces):
    with open(path, "w") as f:
        f.write("# written by cli_test.py\n")
        for p in verts:
            f.write("v %.9g %.9g %.9g\n" % p)
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))


def read_obj(path):
    verts = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                verts.append(tuple(float(x) for x in line.split()[1:4]))
    return verts


def face_lines(path):
    with open(path) as f:
        return [" ".join(line.split()) for line in f if line.startswith("f ")]


def max_deviation(a, b):
    return max(math.dist(p, q) for p, q in zip(a, b))


def bbox_diagonal(verts):
    return math.dist([min(p[k] for p in verts) for k in range(3)],
                     [max(p[k] for p in verts) for k in range(3)])


def percentile(values, q):
    """The q-th percentile (0..100) by nearest rank."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q / 100 * len(ordered)) - 1))]


def centred(verts, like):
    """verts translated so that their centroid is like's: what is left is shape, not placement."""
    c, c_like = centroid(verts), centroid(like)
    return [tuple(p[k] - c[k] + c_like[k] for k in range(3)) for p in verts]


def motion_errors(got, expected, start):
    """Mean and p95 of |got - expected| over the vertices, as fractions of the mean motion
    |expected - start|: the result that stayed at `start` scores a mean of 1.0."""
    errors = [math.dist(p, q) for p, q in zip(got, expected)]
    motion = sum(math.dist(p, q) for p, q in zip(expected, start)) / len(start)
    return sum(errors) / len(errors) / motion, percentile(errors, 95) / motion


def write_moved_obj(source, path, a, t):
    """A copy of the OBJ `source` with each `v` mapped by p -> a p + t and each `vn` turned by a
    (a rotation); every other line (vt, g, f, comments) is kept as it is, so the copy has the
    same faces, UVs and groups."""
    with open(source) as f, open(path, "w") as out:
        for line in f:
            words = line.split()
            if words and words[0] in ("v", "vn"):
                p = tuple(float(x) for x in words[1:4])
                shift = t if words[0] == "v" else (0.0, 0.0, 0.0)
                out.write("%s %.9g %.9g %.9g\n" % (words[0], *apply_affine(a, shift, [p])[0]))
            else:
                out.write(line)


def elbow_bend(verts, degrees=70.0):
    """The pose of `tryon demo` (client/demo_meshes.cc), redone here from its definition: a tube
    along +y from y = 0, everything above the elbow (half its length) turned about the z axis
    through the elbow by up to `degrees` at the top, smoothstep in the height over the upper
    half. No folds: those come on top."""
    length = max(p[1] for p in verts)
    elbow = 0.5 * length
    out = []
    for x, y, z in verts:
        if y <= elbow:
            out.append((x, y, z))
            continue
        h = min(1.0, (y - elbow) / (0.5 * length))
        angle = math.radians(degrees) * h * h * (3 - 2 * h)
        c, s = math.cos(angle), math.sin(angle)
        out.append((c * x - s * (y - elbow), elbow + s * x + c * (y - elbow), z))
    return out


def tryon(*args, env=None, timeout=CLI_TIMEOUT_S):
    return subprocess.run([CLI_BIN, *args], capture_output=True, text=True, timeout=timeout,
                          env=CHILD_ENV if env is None else env, cwd=WORK)


def describe(proc):
    return "exit %d\nstdout:\n%s\nstderr:\n%s" % (proc.returncode, proc.stdout, proc.stderr)


class CliTestCase(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix=cls.__name__ + "-", dir=WORK)
        cls.ref_v, cls.faces = grid(20, bent)
        cls.def_v = apply_affine(MAP_A, MAP_T, cls.ref_v)
        cls.tgt_v, _ = grid(20, other_shape)
        cls.ref = cls.path("source_ref.obj")
        cls.deformed = cls.path("source_deformed.obj")
        cls.target = cls.path("target.obj")
        write_obj(cls.ref, cls.ref_v, cls.faces)
        write_obj(cls.deformed, cls.def_v, cls.faces)
        write_obj(cls.target, cls.tgt_v, cls.faces)
        c_t, c_r, c_d = centroid(cls.tgt_v), centroid(cls.ref_v), centroid(cls.def_v)
        shift = tuple(c_t[k] + c_d[k] - c_r[k] for k in range(3))
        cls.expected = apply_affine(MAP_A, shift,
                                    [tuple(p[k] - c_t[k] for k in range(3)) for p in cls.tgt_v])
        cls.tolerance = 1e-4 * bbox_diagonal(cls.expected)

    @classmethod
    def path(cls, name):
        return os.path.join(cls.dir, name)

    def transfer_args(self, target=None, deformed=None):
        return ["transfer", "--source-ref", self.ref,
                "--source-deformed", self.deformed if deformed is None else deformed,
                "--target", self.target if target is None else target]

    def server_args(self):
        return ["--server", SERVER.address, "--timeout", "60"]

    def ok(self, *args, **kw):
        proc = tryon(*args, **kw)
        self.assertEqual(proc.returncode, 0, "tryon %s\n%s" % (" ".join(args), describe(proc)))
        return proc

    def assertResultObj(self, path, expected=None):
        self.assertTrue(os.path.isfile(path), "%s was not written" % path)
        verts = read_obj(path)
        self.assertEqual(len(verts), len(self.tgt_v), "vertex count of %s" % path)
        self.assertEqual(face_lines(path), face_lines(self.target),
                         "%s does not keep the target's faces" % path)
        dev = max_deviation(verts, self.expected if expected is None else expected)
        self.assertLess(dev, self.tolerance, "%s: max deviation %g" % (path, dev))


class HelpAndUsageTest(CliTestCase):
    COMMANDS = ("run", "submit", "watch", "get", "cancel", "put", "health", "bench", "convert",
                "demo")

    def test_help_lists_commands(self):
        proc = self.ok("--help")
        for command in self.COMMANDS:
            self.assertRegex(proc.stdout, r"(?m)^\s+%s\b" % command)

    def test_no_arguments_is_usage(self):
        self.assertEqual(tryon().returncode, 2)

    def test_unknown_command_is_usage(self):
        proc = tryon("frobnicate")
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("frobnicate", proc.stderr)

    def test_unknown_flag_is_usage(self):
        proc = tryon("run", *self.transfer_args(), "--no-such-flag", *self.server_args())
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("no-such-flag", proc.stderr)
        proc = tryon("health", "--bogus", *self.server_args())
        self.assertEqual(proc.returncode, 2, describe(proc))

    def test_run_transfer_help(self):
        proc = self.ok("run", "transfer", "--help")
        self.assertIn("--source-ref", proc.stdout)

    def test_version(self):
        self.assertIn("tryon", self.ok("--version").stdout)

    def test_server_help_and_bad_flag(self):
        proc = subprocess.run([SERVER_BIN, "--help"], capture_output=True, text=True,
                              timeout=30, env=CHILD_ENV)
        self.assertEqual(proc.returncode, 0, describe(proc))
        self.assertIn("--listen", proc.stdout)
        proc = subprocess.run([SERVER_BIN, "--no-such-flag"], capture_output=True, text=True,
                              timeout=30, env=CHILD_ENV)
        self.assertNotEqual(proc.returncode, 0, describe(proc))
        self.assertIn("no-such-flag", proc.stderr + proc.stdout)


class RunTest(CliTestCase):
    def test_run_obj(self):
        out = self.path("out.obj")
        proc = self.ok("run", *self.transfer_args(), "-o", out, *self.server_args())
        self.assertRegex(proc.stdout, r"job \S+ accepted")
        for stage in ("decode", "validate", "prepare", "decode_poses", "transfer", "encode"):
            self.assertRegex(proc.stdout, r"(?m)^\s*stage %s\s+[\d.]+ ms" % stage)
        self.assertIn("wrote " + out, proc.stdout)
        self.assertResultObj(out)

    def test_run_raw_result(self):
        # --raw-result: raw float32 positions rebuilt on the target here; the same vertices as
        # the Draco result (both are the solve rounded to float32), the target's faces.
        raw = self.path("raw.obj")
        proc = self.ok("run", *self.transfer_args(), "--raw-result", "-o", raw,
                       *self.server_args())
        self.assertIn("wrote " + raw, proc.stdout)
        self.assertRegex(proc.stdout, r"(?m)^\s*stage encode\s+[\d.]+ ms.*raw=1")
        self.assertResultObj(raw)
        draco = self.path("raw_vs_draco.obj")
        self.ok("run", *self.transfer_args(), "-o", draco, *self.server_args())
        self.assertEqual(read_obj(raw), read_obj(draco))

    def test_raw_result_refuses_quantization(self):
        proc = tryon("run", *self.transfer_args(), "--raw-result", "--quantization-bits", "12",
                     *self.server_args())
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("--raw-result", proc.stderr)

    def test_run_drc_round_trip(self):
        out = self.path("out.drc")
        self.ok("run", *self.transfer_args(), "-o", out, *self.server_args())
        self.assertTrue(os.path.isfile(out))
        back = self.path("out_from_drc.obj")
        proc = self.ok("convert", out, back)
        self.assertIn("%d vertices" % len(self.tgt_v), proc.stdout)
        self.assertResultObj(back)

    def test_run_two_poses(self):
        out = self.path("poses.obj")
        self.ok("run", "transfer", "--source-ref", self.ref, "--source-deformed", self.ref,
                "--source-deformed", self.deformed, "--target", self.target, "-o", out,
                *self.server_args())
        self.assertFalse(os.path.exists(out))
        self.assertResultObj(self.path("poses_0.obj"), expected=self.tgt_v)  # identity pose
        self.assertResultObj(self.path("poses_1.obj"))

    def test_run_inputs_as_drc(self):
        drcs = []
        for obj in (self.ref, self.deformed, self.target):
            drc = obj[:-4] + ".drc"
            self.ok("convert", obj, drc)
            drcs.append(drc)
        out = self.path("from_drc_inputs.obj")
        self.ok("run", "transfer", "--source-ref", drcs[0], "--source-deformed", drcs[1],
                "--target", drcs[2], "-o", out, *self.server_args())
        self.assertResultObj(out)

    def test_server_from_environment(self):
        env = dict(CHILD_ENV, TRYON_SERVER=SERVER.address)
        self.assertIn("SERVING", self.ok("health", env=env).stdout)

    def test_health(self):
        proc = self.ok("health", *self.server_args())
        self.assertEqual(proc.stdout.strip(), "SERVING")

    def test_connection_flags_before_the_command(self):
        # As git and kubectl take their global flags: --server/--timeout before the command.
        proc = self.ok("--server", SERVER.address, "--timeout", "60", "health")
        self.assertEqual(proc.stdout.strip(), "SERVING")
        out = self.path("global_flags.obj")
        self.ok("--server=" + SERVER.address, "--timeout=60", "run", *self.transfer_args(),
                "-o", out)
        self.assertResultObj(out)
        # A command that reaches no server takes them too, and has no use for them.
        self.ok("--server", SERVER.address, "convert", self.target, self.path("global.drc"))
        proc = tryon("--server")
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("--server needs a value", proc.stderr)


class MarkersTest(CliTestCase):
    def test_markers_and_a_glob_of_poses(self):
        # The same bent sheet meshed at another resolution (other topology), four corner markers,
        # two poses given as one glob: one result each, in the target's vertex order.
        n, m = 20, 13
        tgt_v, tgt_faces = grid(m, bent)
        target = self.path("sheet13.obj")
        write_obj(target, tgt_v, tgt_faces)
        poses_dir = os.path.join(self.dir, "poses")
        os.makedirs(poses_dir, exist_ok=True)
        shifts = [(0.0, 0.0, 0.0), (0.5, -0.2, 0.1)]
        for k, t in enumerate(shifts):
            write_obj(os.path.join(poses_dir, "pose_%d.obj" % k),
                      apply_affine(MAP_A, t, self.ref_v), self.faces)
        markers = self.path("markers.txt")
        with open(markers, "w") as f:
            f.write("# corners: source index, target index\n")
            for (i, j) in ((0, 0), (1, 0), (0, 1), (1, 1)):
                f.write("%d %d\n" % (j * (n - 1) * n + i * (n - 1), j * (m - 1) * m + i * (m - 1)))
        out = self.path("sheet_out.obj")
        view = self.path("view.obj")
        proc = self.ok("run", "transfer", "--source-ref", self.ref, "--source-deformed",
                       os.path.join(poses_dir, "pose_*.obj"), "--target", target, "--markers",
                       markers, "-o", out, "--correspondence-view", view, *self.server_args())
        for stage in ("icp", "match_triangles", "prepare", "transfer"):
            self.assertRegex(proc.stdout, r"(?m)^\s*stage %s\s+[\d.]+ ms" % stage)
        # The job's own correspondence: the target, the source laid onto it and the pair lines.
        # The source is the same bent surface at another resolution, so each deformed vertex lies
        # on the target: within a target grid spacing of its nearest target vertex.
        groups = {}
        current = None
        with open(view) as f:
            for line in f:
                word = line.split()
                if not word:
                    continue
                if word[0] == "o":
                    current = groups.setdefault(word[1], {"v": [], "f": 0, "l": 0})
                elif word[0] == "v":
                    current["v"].append(tuple(float(x) for x in word[1:4]))
                elif word[0] in ("f", "l"):
                    current[word[0]] += 1
        self.assertEqual(sorted(groups), ["deformed_source", "pairs", "target"])
        self.assertEqual(len(groups["target"]["v"]), len(tgt_v))
        self.assertEqual(len(groups["deformed_source"]["v"]), len(self.ref_v))
        self.assertEqual(groups["deformed_source"]["f"], len(self.faces))
        self.assertGreater(groups["pairs"]["l"], len(self.faces) // 20)
        spacing = 1.0 / (m - 1)
        worst = max(min(math.dist(p, q) for q in tgt_v) for p in groups["deformed_source"]["v"])
        self.assertLess(worst, spacing)
        for k, t in enumerate(shifts):
            path = self.path("sheet_out_%d.obj" % k)
            verts = read_obj(path)
            self.assertEqual(len(verts), len(tgt_v), path)
            # A similarity arrives exactly in shape; the placement follows the corresponding
            # points, so compare after removing the mean offset: within 1% of the sheet's size.
            expected = apply_affine(MAP_A, t, tgt_v)
            c_got, c_exp = centroid(verts), centroid(expected)
            moved = [tuple(p[q] - c_got[q] + c_exp[q] for q in range(3)) for p in verts]
            self.assertLess(max_deviation(moved, expected), 0.01 * bbox_diagonal(expected), path)

    def test_bad_marker_file_names_the_line(self):
        markers = self.path("bad_markers.txt")
        with open(markers, "w") as f:
            f.write("0 0\n1 two\n")
        proc = tryon("run", *self.transfer_args(), "--markers", markers, *self.server_args())
        self.assertNotEqual(proc.returncode, 0, describe(proc))
        self.assertIn("bad_markers.txt:2", proc.stderr)


class JobCommandsTest(CliTestCase):
    def test_submit_watch_get_cancel(self):
        proc = self.ok("submit", *self.transfer_args(), *self.server_args())
        job_id = proc.stdout.strip()
        self.assertRegex(job_id, r"^\S+$", "submit should print just the job id")
        proc = self.ok("watch", job_id, *self.server_args())
        self.assertIn("accepted", proc.stdout)
        self.assertRegex(proc.stdout, r"stage transfer")
        self.assertIn("result: 1 mesh", proc.stdout)

        proc = self.ok("get", job_id, "--format", "json", *self.server_args())
        status = json.loads(proc.stdout)
        self.assertEqual(status["jobId"], job_id)
        self.assertEqual(status["state"], "JOB_STATE_SUCCEEDED")
        self.assertEqual(status["jobType"], "transfer")
        self.assertIn("transfer", [s["name"] for s in status["stages"]])
        self.assertEqual(status["result"]["meshes"][0]["numVertices"], len(self.tgt_v))

        proc = self.ok("get", job_id, *self.server_args())
        self.assertIn("JOB_STATE_SUCCEEDED", proc.stdout)
        out = self.path("got.obj")
        self.ok("get", job_id, "-o", out, *self.server_args())
        self.assertResultObj(out)
        out = self.path("watched.obj")
        self.ok("watch", job_id, "-o", out, *self.server_args())
        self.assertResultObj(out)

        proc = self.ok("cancel", job_id, *self.server_args())
        self.assertIn("JOB_STATE_SUCCEEDED", proc.stdout, "a finished job stays finished")

    def test_submit_twice_with_one_request_id_makes_one_job(self):
        first = self.ok("submit", *self.transfer_args(), "--request-id", "shop-order-7",
                        *self.server_args())
        again = self.ok("submit", *self.transfer_args(), "--request-id", "shop-order-7",
                        *self.server_args())
        self.assertEqual(again.stdout.strip(), first.stdout.strip())
        self.assertIn("already submitted", again.stderr)
        # The same key with another request is refused, naming the job it made.
        proc = tryon("submit", *self.transfer_args(), "--job-timeout-ms", "5000", "--request-id",
                     "shop-order-7", *self.server_args())
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("ALREADY_EXISTS", proc.stderr)
        self.assertIn(first.stdout.strip(), proc.stderr)

    def test_ctrl_c_cancels_the_job_it_runs(self):
        # A job of a few seconds: 40 poses of a 250 x 250 sheet. `run` sets a request_id, so the
        # server keeps a job whose stream drops; on SIGINT the CLI cancels it explicitly.
        big_v, big_f = grid(250, bent)
        ref = self.path("big_ref.obj")
        write_obj(ref, big_v, big_f)
        poses = os.path.join(self.dir, "big_poses")
        os.makedirs(poses, exist_ok=True)
        for k in range(40):
            write_obj(os.path.join(poses, "p%02d.obj" % k),
                      apply_affine(MAP_A, (0.01 * k, 0, 0), big_v), big_f)
        proc = subprocess.Popen(
            [CLI_BIN, "run", "transfer", "--source-ref", ref, "--source-deformed",
             os.path.join(poses, "p*.obj"), "--target", ref, *self.server_args()],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=CHILD_ENV, cwd=WORK)
        job_id = None
        for line in proc.stdout:
            if line.startswith("job ") and " accepted" in line:
                job_id = line.split()[1]
            if "stage prepare" in line:
                proc.send_signal(signal.SIGINT)
                break
        _, err = proc.communicate(timeout=30)
        self.assertEqual(proc.returncode, 130, err)
        self.assertIn("interrupted", err)
        self.assertIsNotNone(job_id)
        state = self.ok("get", job_id, *self.server_args()).stdout
        self.assertIn("JOB_STATE_CANCELLED", state)

    def test_unknown_job_id(self):
        for command in ("get", "watch", "cancel"):
            with self.subTest(command=command):
                proc = tryon(command, "j-no-such-job", *self.server_args())
                self.assertEqual(proc.returncode, 1, describe(proc))
                self.assertIn("tryon: NOT_FOUND", proc.stderr)

    def test_put_then_run_by_asset(self):
        proc = self.ok("put", self.target, *self.server_args())
        ref = proc.stdout.strip()
        self.assertRegex(ref, r"^asset:[0-9a-f]{64}$")
        out = self.path("by_asset.obj")
        self.ok("run", *self.transfer_args(target=ref), "-o", out, *self.server_args())
        self.assertResultObj(out)

    def test_unknown_asset(self):
        ref = "asset:" + "0" * 64
        proc = tryon("run", *self.transfer_args(target=ref), *self.server_args())
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("tryon: NOT_FOUND", proc.stderr)

    def test_adapt_body_without_template_says_how_to_import_one(self):
        proc = tryon("run", "adapt-body", "--gender", "female", "--measure", "stature=1650",
                     *self.server_args())
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("tryon: FAILED_PRECONDITION", proc.stderr)
        self.assertIn("tryon template import-makehuman", proc.stderr)

    def test_predict_without_survey_says_which_flag(self):
        proc = tryon("predict", "--gender", "female", "--measure", "stature=1650",
                     *self.server_args())
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("tryon: FAILED_PRECONDITION", proc.stderr)
        self.assertIn("--ansur-dir", proc.stderr)


class BadInputTest(CliTestCase):
    def test_mismatched_topology(self):
        v, f = grid(15, other_shape)
        bad = self.path("target_15x15.obj")
        write_obj(bad, v, f)
        proc = tryon("run", *self.transfer_args(target=bad), "-o", self.path("never.obj"),
                     *self.server_args())
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertRegex(proc.stderr, r"^tryon: INVALID_ARGUMENT: ")
        self.assertTrue("target" in proc.stderr, "the message should name the mesh: " + proc.stderr)
        self.assertFalse(os.path.exists(self.path("never.obj")))

    def test_missing_file(self):
        missing = self.path("no_such_mesh.obj")
        proc = tryon("run", *self.transfer_args(target=missing), *self.server_args())
        self.assertGreater(proc.returncode, 0, describe(proc))  # > 0: no crash by signal
        self.assertRegex(proc.stderr, r"^tryon: ")
        self.assertIn("no_such_mesh.obj", proc.stderr)
        proc = tryon("convert", missing, self.path("x.drc"))
        self.assertGreater(proc.returncode, 0, describe(proc))
        self.assertIn("no_such_mesh.obj", proc.stderr)

    def test_not_a_mesh(self):
        junk = self.path("junk.obj")
        with open(junk, "wb") as f:
            f.write(b"\x00\x01\x02 binary junk \xff\xfe\n" * 20)
        proc = tryon("run", *self.transfer_args(target=junk), *self.server_args())
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("INVALID_ARGUMENT", proc.stderr)
        self.assertIn("junk.obj", proc.stderr)

    def test_unknown_extension(self):
        proc = tryon("convert", self.target, self.path("out.stl"))
        self.assertNotEqual(proc.returncode, 0, describe(proc))
        self.assertIn("out.stl", proc.stderr)

    def test_output_checked_before_the_job_is_sent(self):
        # A result file tryon cannot write is refused at once (exit 2), before any job runs.
        # (Root may write any folder, so the unwritable place is one under a file.)
        for out, expected in ((self.path("out.stl"), ".obj, .drc or .glb"),
                              (os.path.join(self.target, "out.obj"), "not a writable folder")):
            proc = tryon("run", *self.transfer_args(), "-o", out, *self.server_args())
            self.assertEqual(proc.returncode, 2, describe(proc))
            self.assertIn(expected, proc.stderr)
            self.assertNotIn("accepted", proc.stdout)
        proc = tryon("get", "j000000-00000000", "-o", self.path("x.ply"), *self.server_args())
        self.assertEqual(proc.returncode, 2, describe(proc))

    def test_server_unreachable(self):
        proc = tryon("health", "--server", "127.0.0.1:1", "--timeout", "5", timeout=30)
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertRegex(proc.stderr, r"^tryon: (UNAVAILABLE|DEADLINE_EXCEEDED)")
        if proc.stderr.startswith("tryon: UNAVAILABLE"):
            self.assertIn("tryon-server --listen", proc.stderr)  # how to start one


class BenchTest(CliTestCase):
    def test_bench_summary(self):
        proc = self.ok("bench", "-c", "2", "-n", "10", *self.server_args(), *self.transfer_args())
        self.assertIn("Summary:", proc.stdout)
        self.assertRegex(proc.stdout, r"Count:\s+10\b")
        self.assertIn("Latency distribution:", proc.stdout)
        self.assertRegex(proc.stdout, r"\d+ % in [\d.]+ ms")
        self.assertIn("Status code distribution:", proc.stdout)
        self.assertRegex(proc.stdout, r"\[OK\]\s+10 responses")

    def test_bench_json(self):
        proc = self.ok("bench", "-c", "2", "-n", "10", "--format", "json", *self.server_args(),
                       *self.transfer_args())
        report = json.loads(proc.stdout)
        self.assertEqual(report["count"], 10)
        self.assertEqual(report["status_codes"], {"OK": 10})
        self.assertEqual(report["concurrency"], 2)

    def test_bench_connect_first(self):
        proc = self.ok("bench", "-n", "2", "--connect-first", "--format", "json",
                       *self.server_args(), *self.transfer_args())
        report = json.loads(proc.stdout)
        self.assertEqual(report["status_codes"], {"OK": 2})
        self.assertEqual(report["request_ms"]["count"], 2)
        self.assertEqual(report["response_ms"]["count"], 2)


class PatternViewTest(CliTestCase):
    """`--pattern-view`: the pattern correspondence drawn as an OBJ, on the two Korosteleva tees
    (other meshes, same template). The source "pose" is its reference, which is enough to run the
    whole pattern-mode job; the view is computed on the client."""

    TEES = os.path.join(DATA_DIR, "garments", "korosteleva2021_tees")

    def tee(self, tee_id):
        base = os.path.join(self.TEES, tee_id, tee_id)
        return base + "_sim.obj", base + "_sim_segmentation.txt"

    def setUp(self):
        if not os.path.isdir(self.TEES):
            self.skipTest("shared data missing: " + self.TEES)

    # The source's second pose: its reference turned 25 degrees about a mostly vertical axis (the
    # tees stand along +y, in cm; 1.6 m bounding-box diagonal) and moved by 8 cm.
    TURN = rotation((0.3, 1.0, 0.2), math.radians(25))
    MOVE = (4.0, -3.0, 6.0)

    def test_pattern_view_of_two_tees(self):
        source, source_labels = self.tee("tee_0ADQ2LDQJA")
        target, target_labels = self.tee("tee_0AZKWACRSY")
        turned = self.path("tee_0ADQ2LDQJA_turned.obj")
        write_moved_obj(source, turned, self.TURN, self.MOVE)
        view, out = self.path("tees_view.obj"), self.path("tees_result.obj")
        proc = self.ok("run", "transfer", *self.server_args(), "--source-ref", source,
                       "--source-deformed", source, "--source-deformed", turned,
                       "--target", target, "--source-labels", source_labels,
                       "--target-labels", target_labels, "--pattern-view", view, "-o", out)
        self.assertIn("mode_pattern=1", proc.stdout)
        src_v, tgt_v = read_obj(source), read_obj(target)
        still, moved = (read_obj(self.path("tees_result_%d.obj" % k)) for k in (0, 1))
        for verts in (still, moved):
            self.assertEqual(len(verts), len(tgt_v))
        self.assertTrue(os.path.isfile(view), describe(proc))
        with open(view) as f:
            lines = f.read().splitlines()
        vertices = sum(1 for line in lines if line.startswith("v "))
        segments = sum(1 for line in lines if line.startswith("l "))
        groups = {line[2:] for line in lines if line.startswith("g ")}
        # Both patterns are drawn (the tees have 11.4k and 20k vertices; their patterns at least
        # as many, seams split), with one line per matched pair and corner.
        self.assertGreater(vertices, 11442 + 19988, "%d vertices in the view" % vertices)
        self.assertGreater(segments, 100, "%d lines in the view" % segments)
        for group in ("pairs", "corner_pairs", "corners"):
            self.assertIn(group, groups)
        self.assertTrue(any(g.startswith("source_") for g in groups), groups)
        self.assertTrue(any(g.startswith("target_") for g in groups), groups)

        # The identity pose gives the target back, up to what the pattern mode's smoothing
        # leaves (the result is the HC-smoothed target carrying the source's wrinkles, not its
        # own). p99 of the vertex deviation as a fraction of the target's bounding-box diagonal:
        # measured 0.0073 (1.2 cm; max 0.0101, mean 0.0039). Broken: the rigid pose's result in
        # its place 0.21, the target turned 5 degrees about its centroid 0.034. The bound (1.6x
        # the measured) does not catch the target shrunk by 2% (0.0088), which is the smoothing's
        # own scale; the two checks of the rigid pose below would.
        diag = bbox_diagonal(tgt_v)
        dev = percentile([math.dist(p, q) for p, q in zip(still, tgt_v)], 99) / diag
        self.assertLess(dev, 0.012, "identity pose: p99 deviation %.4f of the diagonal" % dev)

        # A rigid motion of the source moves the target by the same rotation. Gradients do not see
        # translation: the job places the result by the motion of the corresponding source
        # triangles, which here is close to the motion of the source's centroid (the convention
        # of the same-topology path). Expected: the target turned about its centroid, which then
        # moves as the source's centroid did. Mean and p95 error as fractions of the mean motion
        # of the target's vertices (11.7 cm): measured 0.112 and 0.158 (half of it is the
        # identity residual above, turned; the rest is the placement, 1.2 cm from the source
        # centroid's motion). Do-nothing (the target): 1.00 and 2.27; the rotation the wrong way
        # 1.61 and 3.29; no rotation 0.82 and 1.68; half of it 0.41 and 0.85; 20 degrees instead
        # of 25: 0.17 and 0.34 (the p95 bound catches it). Not asserted: the target moved by the
        # map itself about the world origin is 4.2 cm off the result (0.46): where a rigid
        # motion's translation lands is the placement convention, not the rotation.
        c_t, c_s = centroid(tgt_v), centroid(src_v)
        c_moved = apply_affine(self.TURN, self.MOVE, [c_s])[0]
        shift = tuple(c_t[k] + c_moved[k] - c_s[k] for k in range(3))
        expected = apply_affine(self.TURN, shift,
                                [tuple(p[k] - c_t[k] for k in range(3)) for p in tgt_v])
        mean, p95 = motion_errors(moved, expected, tgt_v)
        self.assertLess(mean, 0.20, "rigid pose: mean error %.3f of the mean motion" % mean)
        self.assertLess(p95, 0.25, "rigid pose: p95 error %.3f of the mean motion" % p95)
        # Every source triangle's gradient is that rotation, so the second result is exactly the
        # first one turned (and moved; compared with the centroids made equal): max deviation as
        # a fraction of the diagonal, measured 0.0002 (0.03 cm). Broken: the first result turned
        # by 20 degrees instead of 25: 0.038; the do-nothing 0.19; the target moved by the map
        # (instead of the first result) 0.010.
        dev = max_deviation(moved, centred(apply_affine(self.TURN, (0, 0, 0), still), moved))
        self.assertLess(dev / diag, 0.001,
                        "rigid pose: %.4f of the diagonal off the identity result turned"
                        % (dev / diag))

    def test_pattern_view_needs_local_files(self):
        source, source_labels = self.tee("tee_0ADQ2LDQJA")
        proc = tryon("run", "transfer", *self.server_args(), "--source-ref",
                     "asset:" + "0" * 64, "--source-deformed", source, "--target", source,
                     "--pattern-view", self.path("never.obj"), "-o", self.path("never_out.obj"))
        self.assertNotEqual(proc.returncode, 0, describe(proc))
        self.assertIn("--pattern-view", proc.stderr)
        self.assertFalse(os.path.exists(self.path("never.obj")))


class DemoTest(CliTestCase):
    """`tryon demo`: its own server and sample meshes, two real transfers. The demo prints its own
    error figures; this test does not read them but measures each result from the OBJ files the
    demo writes, against the truth redone here (elbow_bend)."""

    def assertBent(self, got, start, name, mean_bound, centred_bounds):
        """got against start bent by elbow_bend: the mean error (placement included) and, with the
        placement removed, the mean and p95 error, each as a fraction of the mean motion."""
        truth = elbow_bend(start)
        mean, _ = motion_errors(got, truth, start)
        self.assertLess(mean, mean_bound, "%s: mean error %.4f of the mean motion" % (name, mean))
        shape = motion_errors(centred(got, truth), truth, start)
        for figure, value, bound in zip(("mean", "p95"), shape, centred_bounds):
            self.assertLess(value, bound, "%s, placement removed: %s error %.4f of the mean "
                            "motion" % (name, figure, value))

    def test_demo(self):
        out = self.path("demo")
        proc = self.ok("demo", "--out", out)
        self.assertIn("pattern mode", proc.stdout)
        self.assertIn("stopped tryon-server (exit code 0)", proc.stdout)
        meshes = {}
        for name in ("source_reference", "source_deformed", "target", "result", "other_target",
                     "result_other_topology"):
            path = os.path.join(out, name + ".obj")
            self.assertTrue(os.path.isfile(path), "%s was not written\n%s" % (path, describe(proc)))
            meshes[name] = read_obj(path)
        ref, deformed = meshes["source_reference"], meshes["source_deformed"]
        target, result = meshes["target"], meshes["result"]
        other, other_result = meshes["other_target"], meshes["result_other_topology"]
        self.assertEqual(len(deformed), len(ref))
        self.assertEqual(len(result), len(target))
        self.assertEqual(len(other_result), len(other))
        self.assertNotEqual(len(other), len(target))

        # The truth below is elbow_bend; first check that it is the demo's pose: the source's
        # deformed mesh is its reference bent so, plus the folds (8% of the 55 mm radius).
        # Measured: max 4.36 mm, 6.8% of the source's mean motion (63.7 mm); mean 0.29%. If the
        # demo's pose changes, this fails first and says so.
        mean, _ = motion_errors(deformed, elbow_bend(ref), ref)
        worst = max_deviation(deformed, elbow_bend(ref))
        motion = sum(math.dist(p, q) for p, q in zip(elbow_bend(ref), ref)) / len(ref)
        self.assertLess(mean, 0.01, "the demo's source pose is not elbow_bend: mean %.4f" % mean)
        self.assertLess(worst, 0.1 * motion, "the demo's source pose is not elbow_bend: max %g mm"
                        % worst)

        # Same topology (the target is a graded size: 20% wider, 10% longer; vertex i matches the
        # source's vertex i). Truth: the target bent at its own elbow, no folds. Errors as
        # fractions of the mean motion (70 mm). Measured: mean 0.089, nearly all of it placement
        # (6.2 mm: the centroid moves as the source's did, less than the larger target's does);
        # placement removed: mean 0.0053, p95 0.019 (the folds). Do-nothing: 1.00 (1.32 and 3.90
        # placement removed); bent 60 degrees instead of 70: 0.149 (0.20, 0.60); the source's
        # hinge (bent at 300 mm, not at the target's 330): 0.19 (0.21, 0.34); the source's own
        # deformed mesh: 0.44 (0.27, 0.40); the source's displacements added to the target: 0.097
        # (0.13, 0.37). The bounds sit at 1.35x (placement) and 2.5-4x (shape) the measured.
        self.assertBent(result, target, "result.obj", 0.12, (0.02, 0.05))
        # The folds arrive: what is left after the bend and the placement, on the vertices the
        # source's folds move by over 0.5 mm, points the way the source's folds do and is about
        # as large (the target's triangles are 10-20% larger). Measured: cosine 0.985 (510
        # vertices), 1.12 times the source's folds. The bend without folds (placed like the
        # result): cosine ~0, 0.00 times; the folds inverted: cosine -0.985; do-nothing: 0.001.
        # Not checked on the other topology: its 9 mm rows sample the 26 mm folds too coarsely
        # (cosine 0.42 there against the first result's folds).
        truth = elbow_bend(target)
        left = [tuple(p[k] - q[k] for k in range(3)) for p, q in zip(centred(result, truth), truth)]
        folds = [tuple(p[k] - q[k] for k in range(3)) for p, q in zip(deformed, elbow_bend(ref))]
        band = [i for i, f in enumerate(folds) if math.hypot(*f) > 0.5]
        dot = sum(sum(left[i][k] * folds[i][k] for k in range(3)) for i in band)
        norm_left = math.sqrt(sum(sum(x * x for x in left[i]) for i in band))
        norm_folds = math.sqrt(sum(sum(x * x for x in folds[i]) for i in band))
        cosine = dot / max(norm_left * norm_folds, 1e-30)
        self.assertGreater(cosine, 0.9, "result.obj: folds do not arrive (cosine %.3f)" % cosine)
        self.assertTrue(0.8 < norm_left / norm_folds < 1.5,
                        "result.obj: folds %.2f times the source's" % (norm_left / norm_folds))

        # Other topology (the same size meshed at 3/4 of the resolution, pattern mode): the same
        # truth on its own vertices. Measured: mean 0.092 (6.5 mm, the same placement as above);
        # placement removed: mean 0.034, p95 0.063. Do-nothing: 1.00 (1.32, 3.90); bent 60
        # degrees: 0.149 (0.20, 0.60); the source's hinge: 0.19 (0.21, 0.34); bent the wrong
        # way: 1.74 (2.27, 6.33).
        self.assertBent(other_result, other, "result_other_topology.obj", 0.12, (0.06, 0.10))


def main():
    global SERVER, WORK
    for path in (SERVER_BIN, CLI_BIN):
        if not os.access(path, os.X_OK):
            sys.exit("not executable: %s" % path)
    signal.signal(signal.SIGTERM, e2e_support.interrupt)
    signal.signal(signal.SIGALRM, e2e_support.interrupt)
    signal.alarm(110)  # below the ctest TIMEOUT of 120 s
    WORK = tempfile.mkdtemp(prefix="tryon-e2e-cli-")
    ok = False
    code = None
    try:
        SERVER = e2e_support.ServerProcess(SERVER_BIN)
        print("tryon-server pid %d on %s" % (SERVER.proc.pid, SERVER.address), flush=True)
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
