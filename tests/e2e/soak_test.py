#!/usr/bin/python3
"""End-to-end: the soak and fault test in its short CI form (scripts/soak.py --seconds 40).

Usage: soak_test.py TRYON_SERVER TRYON_CLI STUBS_DIR DATA_DIR WORK_DIR
Exit: 0 when the soak's verdict is PASS, 1 otherwise.

scripts/soak.py starts its own tryon-server on a free loopback port (tenants, small limits and
caches), drives a mixed load with faults from Python threads for 85% of the 40 s, checks that
every accepted job ends, that the idle server's descriptors and threads come back, that RSS is
flat after the first 20%, then SIGKILLs the server with jobs in flight and checks a restarted
one. With DATA_DIR holding makehuman/ and ansur2/ it also runs adapt_body and Predict (else it
says they are skipped). RSS is sampled every 2 s here (10 s in the full run) so the short run has
enough samples for its windows. The report is WORK_DIR/soak_report.json, the server logs are in
WORK_DIR/soak/.
"""

import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOAK = os.path.join(HERE, "..", "..", "scripts", "soak.py")
SECONDS = 40
# Below the ctest TIMEOUT to register with it (300 s): the run takes ~50-70 s (meshes and the
# template made first, then 40 s, the idle check and the kill); the rest is headroom for a
# loaded machine.
ALARM_S = 280


def main():
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    server, cli, stubs, data, work = sys.argv[1:6]
    os.makedirs(work, exist_ok=True)
    soak_work = os.path.join(work, "soak")
    shutil.rmtree(soak_work, ignore_errors=True)
    report_path = os.path.join(work, "soak_report.json")
    if os.path.exists(report_path):
        os.remove(report_path)
    args = [sys.executable, SOAK, "--server-binary", server, "--cli", cli, "--stubs", stubs,
            "--seconds", str(SECONDS), "--sample-seconds", "2", "--out", report_path,
            "--work", soak_work]
    if os.path.isdir(data):
        args += ["--data", data]
    else:
        print("shared data not found at %s: adapt_body and Predict are skipped" % data)
    print(" ".join(args), flush=True)
    start = time.monotonic()
    proc = subprocess.Popen(args)

    def stop(signum, _frame):
        # ctest's TIMEOUT (SIGTERM) or our alarm: the soak stops its own server on SIGTERM.
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
        print("FAIL: soak interrupted by signal %d after %.0f s" % (signum, time.monotonic() - start))
        sys.exit(1)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGALRM, stop)
    signal.alarm(ALARM_S)
    code = proc.wait()
    signal.alarm(0)
    elapsed = time.monotonic() - start
    verdict = None
    try:
        with open(report_path) as f:
            verdict = json.load(f).get("verdict")
    except (OSError, ValueError) as e:
        print("no report from the soak: %s" % e)
    print("soak exited %d after %.0f s, verdict %s" % (code, elapsed, verdict))
    if code == 0 and verdict == "PASS":
        # Keep the report and the server logs, drop the meshes.
        for path in glob.glob(os.path.join(soak_work, "*.drc")):
            os.remove(path)
        shutil.rmtree(os.path.join(soak_work, "templates"), ignore_errors=True)
        return 0
    print("FAIL: see %s and the logs in %s" % (report_path, soak_work))
    return 1


if __name__ == "__main__":
    sys.exit(main())
