"""Shared by the end-to-end tests: a tryon-server child on a free loopback port.

The server is started with PR_SET_PDEATHSIG (it dies with the test), its first log line gives
the ports, its output is drained into memory, and stop() sends SIGTERM by PID and waits.
"""

import os
import queue
import re
import signal
import subprocess
import threading
import time

# Child processes (and grpcio) must not route loopback traffic through a proxy, nor pick up a
# connection or TLS setting of the shell that runs the tests.
CHILD_ENV = {k: v for k, v in os.environ.items()
             if k.lower() not in ("http_proxy", "https_proxy", "all_proxy", "grpc_proxy",
                                  "tryon_server", "tryon_tls", "tryon_ca", "tryon_cert",
                                  "tryon_key", "tryon_server_name", "tryon_tls_cert",
                                  "tryon_tls_key", "tryon_tls_client_ca",
                                  "tryon_tls_reload_seconds", "tryon_token")}


def die_with_parent():
    """In the child: SIGTERM when this test process dies, so no server outlives a killed test."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def interrupt(signum, _frame):
    # ctest's TIMEOUT sends SIGTERM; our own alarm fires a little earlier. Either way, unwind
    # through the finally that stops the server (unittest lets KeyboardInterrupt through).
    raise KeyboardInterrupt("signal %d" % signum)


class ServerProcess:
    """tryon-server on 127.0.0.1:0; reads its first lines for the ports, keeps draining its log."""

    def __init__(self, binary, extra_args=()):
        self.log = []
        self.port = None
        self.metrics_port = None
        args = [binary, "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0",
                "--workers", "2", "--queue-size", "16", *extra_args]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=CHILD_ENV, text=True,
                                     preexec_fn=die_with_parent)
        lines = queue.Queue()

        def drain():
            for line in self.proc.stdout:
                self.log.append(line)
                lines.put(line)
            lines.put(None)

        self.reader = threading.Thread(target=drain, daemon=True)
        self.reader.start()
        deadline = time.monotonic() + 20
        pattern = re.compile(r"listening on 127\.0\.0\.1:(\d+) \(metrics port (\d+)\)")
        while self.port is None:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                line = lines.get(timeout=left)
            except queue.Empty:
                break
            if line is None:
                break
            m = pattern.search(line)
            if m:
                self.port, self.metrics_port = int(m.group(1)), int(m.group(2))
        if self.port is None:
            self.stop()
            raise RuntimeError("tryon-server did not report its port; output:\n" + self.output())

    @property
    def address(self):
        return "127.0.0.1:%d" % self.port

    def output(self):
        return "".join(self.log)

    def stop(self, timeout=30):
        """SIGTERM by PID, wait; returns the exit code (killed after `timeout`: -9)."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.reader.join(timeout=5)
        return self.proc.returncode
