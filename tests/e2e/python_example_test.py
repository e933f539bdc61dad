#!/usr/bin/python3
"""End-to-end: examples/python/transfer.py, the Python client a shop can start from, against a
real tryon-server on a free loopback port, with --check (the result must be the target posed the
same way, to a tenth of what the target left unposed scores).

Usage: python_example_test.py TRYON_SERVER TRYON_CLI STUBS_DIR WORK_DIR
Exit: 0 passed, 1 failed.
"""

import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402

EXAMPLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples",
                       "python", "transfer.py")


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    server_binary, cli, stubs, work = sys.argv[1:5]
    os.makedirs(work, exist_ok=True)
    server = e2e_support.ServerProcess(server_binary)
    try:
        # Debian's interpreter, as the example says: it has python3-grpcio and python3-protobuf.
        proc = subprocess.run(
            ["/usr/bin/python3", EXAMPLE, "--server", server.address, "--out",
             os.path.join(work, "result.obj"), "--check", "--tryon-cli", cli, "--stubs", stubs],
            capture_output=True, text=True, timeout=90, env=e2e_support.CHILD_ENV)
        print(proc.stdout, end="")
        print(proc.stderr, end="", file=sys.stderr)
        if proc.returncode != 0:
            print("python example failed (exit %d); server log:\n%s" % (proc.returncode,
                                                                        server.output()))
            return 1
        return 0
    finally:
        code = server.stop()
        if code != 0:
            print("tryon-server exited with code %d" % code)


if __name__ == "__main__":
    sys.exit(main())
