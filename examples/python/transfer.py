#!/usr/bin/python3
"""A shop backend's first tryon call, from Python.

Makes three meshes (a sleeve-like tube at rest, the same tube bent and twisted, and a wider tube
of the same mesh: the next size), runs one `transfer` job over gRPC and prints its events as they
arrive, then writes the result, the wider tube in the pose, as an OBJ.

Only Debian's python3-grpcio and python3-protobuf are needed (run it with /usr/bin/python3).
The server reads meshes as Draco bytes, and Debian packages no Draco for Python, so the inputs
are written as OBJ and encoded with the tryon CLI (`tryon convert in.obj out.drc`: lossless and
sequential, vertex i stays vertex i). The result is asked for as raw float32 positions
(output.raw_positions) in the target's vertex order, so nothing has to decode it: the OBJ is
those positions plus the target's own faces, and per-vertex data of the shop's lines up.

Usage: /usr/bin/python3 transfer.py [--server HOST:PORT] [--out result.obj] [--check]
                                    [--tryon-cli PATH] [--stubs DIR]
  --stubs: the directory with tryon_pb2.py and tryon_pb2_grpc.py, generated from
           proto/tryon/v1/tryon.proto (`cmake --build build --target tryon_e2e_python_stubs`
           makes them in build/tests/e2e/pystubs, the default).
  --check: exit 1 unless the result is the wider tube posed the same way (what CI runs).
"""

import argparse
import math
import os
import struct
import subprocess
import sys
import tempfile

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
LENGTH = 400.0  # mm, the tube's length along y


def parse_args():
    p = argparse.ArgumentParser(description="One tryon transfer job from Python.")
    p.add_argument("--server", default="127.0.0.1:50051", help="tryon-server HOST:PORT")
    p.add_argument("--out", default="result.obj", help="the result, as an OBJ")
    p.add_argument("--check", action="store_true",
                   help="exit 1 unless the result is the wider tube posed the same way")
    p.add_argument("--tryon-cli", default="tryon", help="the tryon CLI, to encode Draco")
    p.add_argument("--stubs", default=os.path.join(ROOT, "build", "tests", "e2e", "pystubs"),
                   help="directory with tryon_pb2.py and tryon_pb2_grpc.py")
    return p.parse_args()


def load_grpc(stubs):
    """Imports grpcio and the generated stubs, or exits saying what is missing."""
    for name in ("tryon_pb2.py", "tryon_pb2_grpc.py"):
        if not os.path.isfile(os.path.join(stubs, name)):
            sys.exit("no %s in %s: build the stubs with 'cmake --build build --target "
                     "tryon_e2e_python_stubs' and pass their directory with --stubs"
                     % (name, stubs))
    sys.path.insert(0, stubs)
    try:
        import grpc
        import tryon_pb2
        import tryon_pb2_grpc
    except ImportError as e:
        sys.exit("%s: this example needs Debian's python3-grpcio and python3-protobuf "
                 "(apt-get install python3-grpcio python3-protobuf) and runs with /usr/bin/python3"
                 % e)
    return grpc, tryon_pb2, tryon_pb2_grpc


# --- Meshes -------------------------------------------------------------------------------------

def tube(radius, around=24, along=20):
    """A tube along y, `around` vertices per ring and `along` rings; ring i, vertex k is vertex
    i * around + k. Every radius gives the same faces: the sizes share one mesh."""
    positions = [(radius * math.sin(2 * math.pi * k / around), LENGTH * i / (along - 1),
                  radius * math.cos(2 * math.pi * k / around))
                 for i in range(along) for k in range(around)]
    faces = []
    for i in range(along - 1):
        for k in range(around):
            a, b = i * around + k, i * around + (k + 1) % around  # this ring
            c, d = a + around, b + around                         # the next one
            faces += [(a, b, d), (a, d, c)]
    return positions, faces


def pose(p):
    """The pose: twisted about y, then bent about z, both growing along the tube."""
    s = p[1] / LENGTH
    twist, bend = 0.5 * s, 0.8 * s * s
    x = p[0] * math.cos(twist) + p[2] * math.sin(twist)
    z = p[2] * math.cos(twist) - p[0] * math.sin(twist)
    return (x * math.cos(bend) - p[1] * math.sin(bend),
            x * math.sin(bend) + p[1] * math.cos(bend), z)


def write_obj(path, positions, faces):
    with open(path, "w") as f:
        f.writelines("v %.9g %.9g %.9g\n" % p for p in positions)  # 9 digits: float32 exact
        f.writelines("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in faces)


def to_draco(cli, workdir, name, positions, faces):
    """The mesh as Draco bytes, by way of an OBJ and `tryon convert`."""
    obj, drc = os.path.join(workdir, name + ".obj"), os.path.join(workdir, name + ".drc")
    write_obj(obj, positions, faces)
    try:
        proc = subprocess.run([cli, "convert", obj, drc], capture_output=True, text=True)
    except OSError as e:
        sys.exit("cannot run the tryon CLI '%s' (%s): build it ('cmake --build build --target "
                 "tryon') and pass its path with --tryon-cli" % (cli, e.strerror))
    if proc.returncode != 0:
        sys.exit("'%s convert %s %s' failed:\n%s" % (cli, obj, drc, proc.stderr.strip()))
    with open(drc, "rb") as f:
        return f.read()


# --- The job ------------------------------------------------------------------------------------

def run(grpc, stub, request, server):
    """Runs the job, printing its events as they arrive; returns the JobResult."""
    result = None
    try:
        for event in stub.Run(request, timeout=60):
            kind = event.WhichOneof("event")
            if kind == "accepted":
                print("job %s accepted (%d ahead in the queue)"
                      % (event.job_id, event.accepted.queue_position))
            elif kind == "stage_finished":
                print("  stage %-12s %8.2f ms" % (event.stage_finished.name,
                                                  event.stage_finished.wall_ms))
            elif kind == "result":
                result = event.result
            # (stage_started and progress events arrive too; the error event, if any, is
            # repeated by the call's status, caught below.)
    except grpc.RpcError as e:
        message = "tryon: %s: %s" % (e.code().name, e.details())
        if e.code() == grpc.StatusCode.UNAVAILABLE:
            message += ("\nno tryon-server answers at %s; start one with\n"
                        "  build/tryon-server --listen %s\nor pass its address with --server"
                        % (server, server))
        sys.exit(message)
    if result is None:
        sys.exit("tryon: the stream ended without a result")
    return result


def mean_distance(positions, truth):
    """Mean distance from positions to truth, vertex for vertex, once the mean offset between
    them is taken away (the transfer fixes the shape, not where it stands in space)."""
    n = len(truth)
    offset = [sum(p[k] - q[k] for p, q in zip(positions, truth)) / n for k in range(3)]
    return sum(math.dist([p[k] - offset[k] for k in range(3)], q)
               for p, q in zip(positions, truth)) / n


def main():
    args = parse_args()
    grpc, pb, pb_grpc = load_grpc(args.stubs)

    source, faces = tube(50)
    posed = [pose(p) for p in source]
    target, _ = tube(65)  # the next size: the same mesh, wider
    with tempfile.TemporaryDirectory(prefix="tryon-example-") as workdir:
        draco = {name: to_draco(args.tryon_cli, workdir, name, positions, faces)
                 for name, positions in (("source", source), ("posed", posed),
                                         ("target", target))}

    request = pb.JobRequest(
        transfer=pb.TransferJob(source_reference=pb.MeshInput(draco=draco["source"]),
                                source_deformed=[pb.MeshInput(draco=draco["posed"])],
                                target=pb.MeshInput(draco=draco["target"])),
        output=pb.OutputOptions(raw_positions=True),  # float32 x y z a vertex, no Draco
        client_tag="python-example")
    # gRPC's default 4 MiB receive limit holds raw positions of ~350k vertices; raise it with
    # ("grpc.max_receive_message_length", N) in options for larger garments.
    with grpc.insecure_channel(args.server) as channel:
        result = run(grpc, pb_grpc.TryonStub(channel), request, args.server)

    for name in sorted(result.quality):
        print("  quality %s: %g" % (name, result.quality[name]))
    for warning in result.warnings:
        print("  warning: %s" % warning)
    mesh = result.meshes[0]
    values = struct.unpack("<%df" % (len(mesh.positions_f32) // 4), mesh.positions_f32)
    got = [values[i:i + 3] for i in range(0, len(values), 3)]
    write_obj(args.out, got, faces)  # the target's faces: the result keeps its topology
    print("wrote %s: %d vertices (the target's %d), queued %.1f ms, run %.1f ms"
          % (args.out, len(got), len(target), result.queue_ms, result.run_ms))

    if args.check:
        # The truth is the same pose applied to the wider tube. Deformation transfer copies each
        # triangle's deformation rather than the vertices, so on a wider tube it is close to,
        # not exactly, the truth. The bound: a tenth of the error of doing nothing (the target
        # left unposed), i.e. the transfer must remove at least 90% of the pose's displacement.
        truth = [pose(p) for p in target]
        if len(got) != len(truth):
            sys.exit("check failed: %d vertices, the target has %d" % (len(got), len(truth)))
        error, unposed = mean_distance(got, truth), mean_distance(target, truth)
        print("mean distance to the truth (offset removed): %.2f mm (the target unposed: "
              "%.2f mm)" % (error, unposed))
        if not error < 0.1 * unposed:
            sys.exit("check failed: %.2f mm is not below a tenth of %.2f mm" % (error, unposed))


if __name__ == "__main__":
    main()
