#!/usr/bin/python3
"""End-to-end: tenants. A real tryon-server with --auth-tokens (two tenants) on a free loopback
port; the CLI with no token, a wrong one, --token-file and TRYON_TOKEN; one tenant's job is
unknown to the other; grpcio sends the same bearer metadata a shop's backend would.

Usage: tenant_test.py TRYON_SERVER TRYON_CLI STUBS_DIR WORK_DIR
Exit: 0 passed, 1 failed.
"""

import hashlib
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    server_binary, cli, stubs, work = sys.argv[1:5]
    os.makedirs(work, exist_ok=True)
    tokens = os.path.join(work, "tokens")
    with open(tokens, "w") as f:
        f.write("# tenant sha256(token)\n")
        for tenant, token in (("shop-a", "alpha-secret"), ("shop-b", "beta-secret")):
            f.write("%s %s\n" % (tenant, hashlib.sha256(token.encode()).hexdigest()))
    token_file = os.path.join(work, "alpha.token")
    with open(token_file, "w") as f:
        f.write("alpha-secret\n")
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    def run(*args, token=None):
        env = dict(e2e_support.CHILD_ENV)
        env.pop("TRYON_TOKEN", None)
        if token is not None:
            env["TRYON_TOKEN"] = token
        return subprocess.run([cli, *args], capture_output=True, text=True, timeout=90, env=env)

    server = e2e_support.ServerProcess(server_binary, ("--auth-tokens", tokens))
    try:
        demo = os.path.join(work, "demo")
        # The demo's meshes, from a server of the demo's own (it needs no token).
        proc = run("demo", "--out", demo)
        check(proc.returncode == 0, "tryon demo made the meshes")
        job = ["--server", server.address, "submit", "transfer",
               "--source-ref", os.path.join(demo, "source_reference.obj"),
               "--source-deformed", os.path.join(demo, "source_deformed.obj"),
               "--target", os.path.join(demo, "target.obj")]
        proc = run(*job)
        check(proc.returncode == 1 and "UNAUTHENTICATED" in proc.stderr
              and "--token-file" in proc.stderr, "no token: exit 1, UNAUTHENTICATED, and how")
        proc = run(*job, token="wrong")
        check(proc.returncode == 1 and "UNAUTHENTICATED" in proc.stderr, "a wrong token")
        proc = run(*job, "--token-file", token_file)
        match = re.search(r"tryon watch (\S+)", proc.stdout + proc.stderr)
        check(proc.returncode == 0 and match is not None,
              "--token-file: submitted (%s)" % proc.stderr.strip()[-200:])
        job_id = match.group(1) if match else "none"
        proc = run("--server", server.address, "get", job_id, token="alpha-secret")
        check(proc.returncode == 0, "TRYON_TOKEN: the same tenant gets its job")
        proc = run("--server", server.address, "get", job_id, token="beta-secret")
        check(proc.returncode == 1 and "NOT_FOUND" in proc.stderr,
              "another tenant's get is NOT_FOUND")
        proc = run("--server", server.address, "--token-file", os.path.join(work, "missing"),
                   "health")
        check(proc.returncode == 1 and "cannot read" in proc.stderr,
              "an unreadable --token-file is a clear error")
        proc = run("--server", server.address, "health")
        check(proc.returncode == 0, "health needs no token")
        check("alpha-secret" not in server.output() and "beta-secret" not in server.output(),
              "no token in the server's log")

        # grpcio, as a shop's Python backend sends it.
        sys.path.insert(0, stubs)
        import grpc
        import tryon_pb2
        import tryon_pb2_grpc
        with grpc.insecure_channel(server.address) as channel:
            stub = tryon_pb2_grpc.TryonStub(channel)
            status = stub.Get(tryon_pb2.GetRequest(job_id=job_id, omit_meshes=True),
                              metadata=(("authorization", "Bearer alpha-secret"),), timeout=30)
            check(status.job_id == job_id, "grpcio with bearer metadata gets the job")
            try:
                stub.Get(tryon_pb2.GetRequest(job_id=job_id), timeout=30)
                check(False, "grpcio without metadata is refused")
            except grpc.RpcError as e:
                check(e.code() == grpc.StatusCode.UNAUTHENTICATED,
                      "grpcio without metadata is UNAUTHENTICATED")
    finally:
        code = server.stop()
        check(code == 0, "tryon-server stopped cleanly (exit %d)" % code)
    if failures:
        print("%d check(s) failed; server log:\n%s" % (len(failures), server.output()))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
