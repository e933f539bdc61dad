#!/usr/bin/python3
"""End-to-end: TLS and mutual TLS between the real tryon-server, the tryon CLI and health_probe.

Usage: tls_test.py TRYON_SERVER TRYON_CLI HEALTH_PROBE [unittest args]

Makes its certificates with Debian's openssl command line (a CA, a server certificate for
127.0.0.1/localhost, a client certificate, a CA the server does not trust); exits 77 (skipped)
when openssl is missing. Starts a TLS server, a mutual-TLS server and a plaintext one on free
loopback ports; every server is stopped with SIGTERM in a finally and must exit 0.
"""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402

if len(sys.argv) < 4:
    sys.exit(__doc__)
SERVER_BIN, CLI_BIN, PROBE_BIN = (os.path.abspath(p) for p in sys.argv[1:4])
CHILD_ENV = e2e_support.CHILD_ENV
SKIPPED = 77

CERTS = None
TLS = MTLS = PLAIN = None


def openssl(*args):
    subprocess.run(["openssl", *args], check=True, capture_output=True, timeout=60)


def make_ca(name):
    openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
            "-days", "2", "-subj", "/CN=tryon e2e " + name,
            "-addext", "basicConstraints=critical,CA:TRUE",
            "-addext", "keyUsage=critical,keyCertSign,cRLSign",
            "-keyout", cert_path(name + ".key"), "-out", cert_path(name + ".crt"))


def issue(name, ca, serial, server):
    ext = cert_path(name + ".ext")
    with open(ext, "w") as f:
        f.write("subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth\n"
                if server else "extendedKeyUsage=clientAuth\n")
    openssl("req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
            "-subj", "/CN=" + name, "-keyout", cert_path(name + ".key"),
            "-out", cert_path(name + ".csr"))
    openssl("x509", "-req", "-days", "2", "-in", cert_path(name + ".csr"),
            "-CA", cert_path(ca + ".crt"), "-CAkey", cert_path(ca + ".key"),
            "-set_serial", str(serial), "-extfile", ext, "-out", cert_path(name + ".crt"))


def cert_path(name):
    return os.path.join(CERTS, name)


def run(binary, *args, env=None, timeout=60):
    return subprocess.run([binary, *args], capture_output=True, text=True, timeout=timeout,
                          env=CHILD_ENV if env is None else env, cwd=CERTS)


def tryon(*args, **kw):
    return run(CLI_BIN, *args, **kw)


def probe(*args, **kw):
    return run(PROBE_BIN, *args, **kw)


def describe(proc):
    return "exit %d\nstdout:\n%s\nstderr:\n%s" % (proc.returncode, proc.stdout, proc.stderr)


def write_grid(path, n, z_scale):
    """An n x n grid, bent by z_scale: the same topology for every z_scale."""
    with open(path, "w") as f:
        for j in range(n):
            for i in range(n):
                u, v = i / (n - 1), j / (n - 1)
                f.write("v %.6f %.6f %.6f\n" % (u, v, z_scale * (u - 0.5) ** 2 + 0.1 * v * v))
        for j in range(n - 1):
            for i in range(n - 1):
                a, b, c, d = j * n + i + 1, j * n + i + 2, (j + 1) * n + i + 1, (j + 1) * n + i + 2
                f.write("f %d %d %d\nf %d %d %d\n" % (a, b, d, a, d, c))


class TlsCliTest(unittest.TestCase):
    def ok(self, proc):
        self.assertEqual(proc.returncode, 0, describe(proc))
        return proc

    def test_health_over_tls(self):
        proc = self.ok(tryon("health", "--server", TLS.address, "--tls", "--ca",
                             cert_path("ca.crt")))
        self.assertEqual(proc.stdout.strip(), "SERVING")

    def test_connection_flags_before_the_command_and_from_the_environment(self):
        proc = self.ok(tryon("--server", TLS.address, "--tls", "--ca", cert_path("ca.crt"),
                             "--timeout", "30", "health"))
        self.assertEqual(proc.stdout.strip(), "SERVING")
        self.ok(tryon("--server=" + TLS.address, "--ca=" + cert_path("ca.crt"),
                      "--server-name=localhost", "health"))
        env = dict(CHILD_ENV, TRYON_SERVER=TLS.address, TRYON_TLS="1",
                   TRYON_CA=cert_path("ca.crt"))
        self.assertIn("SERVING", self.ok(tryon("health", env=env)).stdout)

    def test_small_job_over_tls(self):
        ref, deformed, out = (cert_path(n) for n in ("ref.obj", "deformed.obj", "out.obj"))
        write_grid(ref, 8, 0.3)
        write_grid(deformed, 8, 0.6)
        proc = self.ok(tryon("--tls", "--ca", cert_path("ca.crt"), "--server", TLS.address,
                             "run", "transfer", "--source-ref", ref, "--source-deformed", deformed,
                             "--target", ref, "-o", out))
        self.assertIn("wrote " + out, proc.stdout)
        with open(out) as f:
            self.assertEqual(sum(1 for line in f if line.startswith("v ")), 64)

    def test_plaintext_cli_to_a_tls_server_fails_fast_with_a_hint(self):
        start = time.monotonic()
        proc = tryon("health", "--server", TLS.address, "--timeout", "30")
        self.assertLess(time.monotonic() - start, 15, "waited for the deadline")
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("tryon: UNAVAILABLE", proc.stderr)
        self.assertIn("is the server using TLS? try --tls / --ca", proc.stderr)

    def test_tls_cli_to_a_plaintext_server_fails_fast_with_a_hint(self):
        start = time.monotonic()
        proc = tryon("health", "--server", PLAIN.address, "--tls", "--ca", cert_path("ca.crt"),
                     "--timeout", "30")
        self.assertLess(time.monotonic() - start, 15, "waited for the deadline")
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("tryon: UNAVAILABLE", proc.stderr)
        self.assertIn("is the server using TLS?", proc.stderr)

    def test_mutual_tls(self):
        ca = cert_path("ca.crt")
        proc = tryon("health", "--server", MTLS.address, "--ca", ca, "--timeout", "10")
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("UNAVAILABLE", proc.stderr)
        proc = tryon("health", "--server", MTLS.address, "--ca", ca, "--cert",
                     cert_path("stranger.crt"), "--key", cert_path("stranger.key"),
                     "--timeout", "10")
        self.assertEqual(proc.returncode, 1, describe(proc))
        proc = self.ok(tryon("--cert", cert_path("client.crt"), "--key", cert_path("client.key"),
                             "health", "--server", MTLS.address, "--ca", ca))
        self.assertEqual(proc.stdout.strip(), "SERVING")

    def test_unusable_client_files(self):
        proc = tryon("health", "--server", TLS.address, "--ca", cert_path("missing.crt"))
        self.assertEqual(proc.returncode, 1, describe(proc))
        self.assertIn("--ca %s: no such file" % cert_path("missing.crt"), proc.stderr)
        proc = tryon("health", "--server", TLS.address, "--cert", cert_path("client.crt"))
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("--cert needs --key", proc.stderr)
        proc = tryon("--server", TLS.address, "--ca")
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("--ca needs a value", proc.stderr)


class TlsHealthProbeTest(unittest.TestCase):
    def test_probe_over_tls(self):
        r = probe("--addr", TLS.address, "--tls", "--ca", cert_path("ca.crt"))
        self.assertEqual(r.returncode, 0, describe(r))
        self.assertIn("SERVING", r.stdout)
        # grpc_health_probe's spelling of the same flags.
        r = probe("-addr", TLS.address, "-tls", "-tls-ca-cert", cert_path("ca.crt"),
                  "-tls-server-name", "localhost", "-service", "tryon.v1.Tryon")
        self.assertEqual(r.returncode, 0, describe(r))
        env = dict(CHILD_ENV, TRYON_TLS="1", TRYON_CA=cert_path("ca.crt"))
        self.assertEqual(probe("--addr", TLS.address, env=env).returncode, 0)

    def test_probe_with_a_client_certificate(self):
        r = probe("--addr", MTLS.address, "--ca", cert_path("ca.crt"),
                  "--cert", cert_path("client.crt"), "--key", cert_path("client.key"))
        self.assertEqual(r.returncode, 0, describe(r))
        r = probe("--addr", MTLS.address, "--ca", cert_path("ca.crt"), "--connect-timeout", "500")
        self.assertEqual(r.returncode, 2, describe(r))

    def test_plaintext_probe_to_a_tls_server_says_why(self):
        r = probe("--addr", TLS.address, "--connect-timeout", "500")
        self.assertEqual(r.returncode, 2, describe(r))
        self.assertIn("is the server using TLS? try --tls / --ca", r.stderr)

    def test_unusable_probe_files_are_bad_arguments(self):
        r = probe("--addr", TLS.address, "--ca", cert_path("missing.crt"))
        self.assertEqual(r.returncode, 1, describe(r))
        self.assertIn("no such file", r.stderr)


class TlsServerStartTest(unittest.TestCase):
    def start(self, *args, env=None):
        return run(SERVER_BIN, "--listen", "127.0.0.1:0", "--metrics-listen", "off",
                   "--warm-heap-mb", "0", *args, env=env, timeout=30)

    def test_unusable_files_stop_the_server_with_a_message(self):
        crt, key = cert_path("server.crt"), cert_path("server.key")
        junk = cert_path("junk.pem")
        with open(junk, "w") as f:
            f.write("not a certificate\n")
        cases = [
            (("--tls-cert", cert_path("missing.crt"), "--tls-key", key),
             "missing.crt: no such file"),
            (("--tls-key", key), "without --tls-cert"),
            (("--tls-cert", crt), "without --tls-key"),
            (("--tls-cert", junk, "--tls-key", key), "not a PEM certificate"),
            (("--tls-cert", crt, "--tls-key", cert_path("client.key")), "does not belong"),
            (("--tls-cert", crt, "--tls-key", key, "--tls-client-ca", junk), "--tls-client-ca"),
        ]
        for args, message in cases:
            proc = self.start(*args)
            self.assertEqual(proc.returncode, 2, "%s\n%s" % (args, describe(proc)))
            self.assertIn(message, proc.stderr, args)
        env = dict(CHILD_ENV, TRYON_TLS_CERT=junk, TRYON_TLS_KEY=key)
        proc = self.start(env=env)
        self.assertEqual(proc.returncode, 2, describe(proc))
        self.assertIn("not a PEM certificate", proc.stderr)

    def test_sighup_rechecks_the_files(self):
        os.kill(TLS.proc.pid, signal.SIGHUP)
        deadline = time.monotonic() + 10
        while "SIGHUP: the TLS files are valid" not in TLS.output():
            self.assertLess(time.monotonic(), deadline, TLS.output())
            time.sleep(0.1)
        self.assertIn("serial 1,", TLS.output())


def main():
    global CERTS, TLS, MTLS, PLAIN
    if shutil.which("openssl") is None:
        print("SKIPPED: the openssl command is not installed (scripts/install-deps.sh installs it)")
        return SKIPPED
    signal.signal(signal.SIGTERM, e2e_support.interrupt)
    signal.signal(signal.SIGALRM, e2e_support.interrupt)
    signal.alarm(110)  # below the ctest TIMEOUT of 120 s
    CERTS = tempfile.mkdtemp(prefix="tryon-e2e-tls-")
    servers = []
    ok = False
    try:
        make_ca("ca")
        make_ca("other_ca")
        issue("server", "ca", 1, server=True)
        issue("client", "ca", 2, server=False)
        issue("stranger", "other_ca", 3, server=False)
        tls_args = ["--tls-cert", cert_path("server.crt"), "--tls-key", cert_path("server.key"),
                    "--warm-heap-mb", "0"]
        TLS = e2e_support.ServerProcess(SERVER_BIN, tls_args)
        servers.append(TLS)
        MTLS = e2e_support.ServerProcess(SERVER_BIN,
                                         tls_args + ["--tls-client-ca", cert_path("ca.crt")])
        servers.append(MTLS)
        PLAIN = e2e_support.ServerProcess(SERVER_BIN, ["--warm-heap-mb", "0"])
        servers.append(PLAIN)
        program = unittest.main(argv=[sys.argv[0], *sys.argv[4:]], exit=False, verbosity=2)
        ok = program.result.wasSuccessful()
    finally:
        for server in servers:
            code = server.stop()
            if code != 0:
                ok = False
                print("FAIL: tryon-server exited %s on SIGTERM\n%s" % (code, server.output()))
        shutil.rmtree(CERTS, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
