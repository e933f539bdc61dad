#!/usr/bin/python3
"""health_probe's exit codes against a real tryon-server (the Docker HEALTHCHECK relies on them).

Usage: health_probe_test.py TRYON_SERVER HEALTH_PROBE
0 serving, 1 bad arguments, 2 connect failure, 3 RPC failure (unknown service), 4 not serving.
"""

import os
import socket
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402

SERVER_BIN, PROBE_BIN = sys.argv[1:3]
SERVER = None


def probe(*args):
    return subprocess.run([PROBE_BIN, *args], capture_output=True, text=True, timeout=30,
                          env=e2e_support.CHILD_ENV)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class HealthProbeTest(unittest.TestCase):
    def test_serving_is_0(self):
        for service in ("", "tryon.v1.Tryon"):
            r = probe("--addr", SERVER.address, "--service", service)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_unknown_service_is_3(self):
        r = probe("--addr", SERVER.address, "--service", "no.such.Service")
        self.assertEqual(r.returncode, 3, r.stdout + r.stderr)

    def test_nothing_listening_is_2(self):
        r = probe("--addr", "127.0.0.1:%d" % free_port(), "--connect-timeout", "300")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)

    def test_bad_arguments_are_1(self):
        self.assertEqual(probe("--no-such-flag").returncode, 1)
        self.assertEqual(probe("--connect-timeout", "soon").returncode, 1)

    def test_help_is_0(self):
        r = probe("--help")
        self.assertEqual(r.returncode, 0)
        self.assertIn("--addr", r.stdout + r.stderr)


def main():
    global SERVER
    SERVER = e2e_support.ServerProcess(SERVER_BIN)
    try:
        result = unittest.main(argv=[sys.argv[0]] + sys.argv[3:], exit=False).result
    finally:
        code = SERVER.stop()
    if code != 0:
        print("tryon-server exited %s" % code)
        return 1
    return 0 if result.wasSuccessful() else 1


if __name__ == "__main__":
    sys.exit(main())
