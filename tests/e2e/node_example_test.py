#!/usr/bin/python3
"""End-to-end: examples/node/transfer.js, the Node client a shop can start from, against a real
tryon-server on a free loopback port, with --check (the result must be the target posed the same
way, to a tenth of what the target left unposed scores).

Usage: node_example_test.py TRYON_SERVER WORK_DIR
Exit: 0 passed, 1 failed, 77 skipped (node or the example's npm packages missing).
"""

import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402

SKIP = 77
EXAMPLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples", "node")


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    server_binary, work = sys.argv[1:3]
    node = shutil.which("node")
    if node is None:
        print("SKIPPED: node not found; scripts/install-deps.sh installs nodejs and npm")
        return SKIP
    if not os.path.isdir(os.path.join(EXAMPLE, "node_modules", "@grpc", "grpc-js")):
        print("SKIPPED: the example's npm packages are not installed; run 'npm ci --prefix %s' "
              "(scripts/install-deps.sh does)" % os.path.abspath(EXAMPLE))
        return SKIP
    os.makedirs(work, exist_ok=True)
    server = e2e_support.ServerProcess(server_binary)
    try:
        proc = subprocess.run(
            [node, os.path.join(EXAMPLE, "transfer.js"), "--server", server.address, "--out",
             os.path.join(work, "node_result.obj"), "--check"],
            capture_output=True, text=True, timeout=90, env=e2e_support.CHILD_ENV)
        print(proc.stdout, end="")
        print(proc.stderr, end="", file=sys.stderr)
        if proc.returncode != 0:
            print("node example failed (exit %d); server log:\n%s" % (proc.returncode,
                                                                      server.output()))
            return 1
        return 0
    finally:
        code = server.stop()
        if code != 0:
            print("tryon-server exited with code %d" % code)


if __name__ == "__main__":
    sys.exit(main())
