#!/usr/bin/python3
"""End-to-end: glTF results. A real tryon-server on a free loopback port runs the demo's transfer
three times through the CLI, to result.obj, result.glb (Draco) and plain.glb (--plain-glb); the
Khronos glTF validator and draco3d (tests/e2e/gltf/validate_glb.js) check every .glb (draco3d also
maps result.glb's points to result.obj's vertices by _VERTEX_ID), and this script reads the plain
one itself: each glTF vertex is at its _VERTEX_ID's vertex of result.obj, in metres, and its
extras carry the job's figures. With the shared data, MakeHuman's base body (139 groups)
goes through `tryon convert` to a .glb with a primitive per group, and back, and a second server
with the MakeHuman template and ANSUR II adapts two bodies and fits a shell round the first onto
the second, both to .glb, validated too.

Usage: gltf_test.py TRYON_SERVER TRYON_CLI WORK_DIR [DATA_DIR]
Exit: 0 passed, 1 failed, 77 skipped (node or the npm packages of tests/e2e/gltf missing).
"""

import json
import os
import shutil
import struct
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import e2e_support  # noqa: E402

SKIP = 77
HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "gltf")


def glb_chunks(path):
    """The JSON and BIN chunks of a glTF binary, read by this script (glTF 2.0, section 4.4)."""
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67 and version == 2 and length == len(data), path
    json_length, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == 0x4E4F534A, path
    doc = json.loads(data[20:20 + json_length])
    bin_start = 20 + json_length
    bin_length = struct.unpack_from("<I", data, bin_start)[0] if bin_start < len(data) else 0
    return doc, data[bin_start + 8:bin_start + 8 + bin_length]


def obj_vertices(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                out.append(tuple(float(x) for x in line.split()[1:4]))
    return out


def offset_shell(src, dst, distance):
    """A tight 'garment': the OBJ's surface moved `distance` mm out along its vertex normals."""
    v, faces = [], []
    with open(src) as f:
        for line in f:
            parts = line.split()
            if parts and parts[0] == "v":
                v.append([float(x) for x in parts[1:4]])
            elif parts and parts[0] == "f":
                faces.append([int(p.split("/")[0]) - 1 for p in parts[1:4]])
    normal = [[0.0, 0.0, 0.0] for _ in v]
    for a, b, c in faces:
        e1 = [v[b][k] - v[a][k] for k in range(3)]
        e2 = [v[c][k] - v[a][k] for k in range(3)]
        n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
             e1[0] * e2[1] - e1[1] * e2[0]]
        for i in (a, b, c):
            for k in range(3):
                normal[i][k] += n[k]
    with open(dst, "w") as f:
        for p, n in zip(v, normal):
            length = max(sum(x * x for x in n) ** 0.5, 1e-12)
            f.write("v %.4f %.4f %.4f\n" % tuple(p[k] + distance * n[k] / length for k in range(3)))
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))


def body_and_fit_glbs(server_binary, run, check, data, work):
    """adapt_body and fit results as .glb, from a second server with the MakeHuman template and
    the ANSUR II survey: two bodies, and a shell round the first fitted onto the second."""
    templates = os.path.join(work, "templates")
    os.makedirs(templates, exist_ok=True)
    proc = run("template", "import-makehuman", os.path.join(data, "makehuman"), "-o",
               os.path.join(templates, "makehuman.drc"))
    check(proc.returncode == 0, "template import (%s)" % proc.stderr.strip()[-200:])
    server = e2e_support.ServerProcess(server_binary, ("--templates", templates, "--ansur-dir",
                                                       os.path.join(data, "ansur2")))
    out = []
    try:
        bodies = {}
        for name, measures in (("body_a", ["stature=1650"]),
                               ("body_b", ["stature=1720", "waistcircumference=860"])):
            args = ["--server", server.address, "run", "adapt-body", "--gender", "female"]
            for m in measures:
                args += ["--measure", m]
            bodies[name] = os.path.join(work, name + ".obj")
            proc = run(*args, "-o", bodies[name])
            check(proc.returncode == 0, "adapt-body -o %s.obj (%s)" % (name,
                                                                       proc.stderr.strip()[-200:]))
            if name == "body_a":
                glb = os.path.join(work, "body_a.glb")
                proc = run(*args, "-o", glb)
                check(proc.returncode == 0, "adapt-body -o body_a.glb")
                doc, _ = glb_chunks(glb)
                result = doc.get("extras", {}).get("tryon", {}).get("result", {})
                check(any(m.get("name") == "stature" for m in result.get("measurements", [])),
                      "body_a.glb's extras carry the measurement table")
                skins = doc.get("skins", [])
                mesh_node = [n for n in doc["nodes"] if "mesh" in n]
                check(len(skins) == 1 and len(skins[0]["joints"]) == 163
                      and mesh_node and mesh_node[0].get("skin") == 0
                      and "JOINTS_0" in doc["meshes"][0]["primitives"][0]["attributes"],
                      "body_a.glb is skinned: 163 joints, JOINTS_0/WEIGHTS_0 on its mesh")
                out.append(glb)
                # Plain, so the validator reads the joints and weights themselves.
                plain = os.path.join(work, "body_a_plain.glb")
                proc = run(*args, "--plain-glb", "-o", plain)
                check(proc.returncode == 0, "adapt-body --plain-glb -o body_a_plain.glb")
                out.append(plain)
        garment = os.path.join(work, "shell.obj")
        offset_shell(bodies["body_a"], garment, 8.0)
        fit = os.path.join(work, "fit.glb")
        proc = run("--server", server.address, "--timeout", "120", "run", "fit", "--ref-body",
                   bodies["body_a"], "--garment", garment, "--target-body", bodies["body_b"],
                   "-o", fit)
        check(proc.returncode == 0, "fit -o fit.glb (%s)" % proc.stderr.strip()[-300:])
        doc, _ = glb_chunks(fit)
        check(doc.get("extras", {}).get("tryon", {}).get("job_type") == "fit",
              "fit.glb's extras name the job")
        out.append(fit)
        with_body = os.path.join(work, "fit_with_body.glb")
        proc = run("--server", server.address, "--timeout", "120", "run", "fit", "--ref-body",
                   bodies["body_a"], "--garment", garment, "--target-body", bodies["body_b"],
                   "--glb-with-body", "-o", with_body)
        check(proc.returncode == 0, "fit --glb-with-body -o fit_with_body.glb (%s)"
              % proc.stderr.strip()[-300:])
        doc, _ = glb_chunks(with_body)
        mesh_nodes = [n for n in doc.get("nodes", []) if "mesh" in n]
        check(len(doc.get("meshes", [])) == 2 and len(mesh_nodes) == 2,
              "fit_with_body.glb has the garment and the body as two nodes (%d meshes)"
              % len(doc.get("meshes", [])))
        out.append(with_body)
    finally:
        code = server.stop()
        check(code == 0, "the body server stopped cleanly (exit %d)" % code)
    return out


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    server_binary, cli, work = sys.argv[1:4]
    data = sys.argv[4] if len(sys.argv) == 5 else ""
    node = shutil.which("node")
    if node is None:
        print("SKIPPED: node not found; scripts/install-deps.sh installs nodejs and npm")
        return SKIP
    if not os.path.isdir(os.path.join(HERE, "node_modules", "gltf-validator")):
        print("SKIPPED: gltf-validator is not installed; run 'npm ci --prefix %s' "
              "(scripts/install-deps.sh does)" % HERE)
        return SKIP
    os.makedirs(work, exist_ok=True)
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    def run(*args):
        return subprocess.run([cli, *args], capture_output=True, text=True, timeout=90,
                              env=e2e_support.CHILD_ENV)

    server = e2e_support.ServerProcess(server_binary)
    try:
        demo = os.path.join(work, "demo")
        proc = run("demo", "--out", demo, "--server", server.address)
        check(proc.returncode == 0, "tryon demo ran (%s)" % proc.stderr.strip()[-200:])
        job = ["--server", server.address, "run", "transfer",
               "--source-ref", os.path.join(demo, "source_reference.obj"),
               "--source-deformed", os.path.join(demo, "source_deformed.obj"),
               "--target", os.path.join(demo, "target.obj")]
        outputs = {}
        for name, extra in (("result.obj", []), ("result.glb", []), ("plain.glb", ["--plain-glb"])):
            outputs[name] = os.path.join(work, name)
            proc = run(*job, *extra, "-o", outputs[name])
            check(proc.returncode == 0 and os.path.exists(outputs[name]),
                  "transfer -o %s %s (%s)" % (name, " ".join(extra), proc.stderr.strip()[-200:]))
        proc = run(*job, "--plain-glb", "-o", os.path.join(work, "x.obj"))
        check(proc.returncode == 2 and "--plain-glb" in proc.stderr,
              "--plain-glb without a .glb result is a usage error")

        # The plain .glb read here: each glTF vertex's _VERTEX_ID names result.obj's vertex at its
        # position, in metres, and every vertex is named.
        doc, binary = glb_chunks(outputs["plain.glb"])
        primitive = doc["meshes"][0]["primitives"][0]

        def floats(name, components):
            accessor = doc["accessors"][primitive["attributes"][name]]
            view = doc["bufferViews"][accessor["bufferView"]]
            start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
            return [struct.unpack_from("<%df" % components, binary, start + 4 * components * i)
                    for i in range(accessor["count"])]

        reference = obj_vertices(outputs["result.obj"])
        positions = floats("POSITION", 3)
        ids = [int(round(i[0])) for i in floats("_VERTEX_ID", 1)]
        check(set(ids) == set(range(len(reference))),
              "the plain .glb names every vertex of result.obj once or more (%d glTF vertices, "
              "%d vertices)" % (len(ids), len(reference)))
        worst = max(max(abs(p[k] * 1000 - reference[v][k]) for k in range(3))
                    for p, v in zip(positions, ids) if 0 <= v < len(reference))
        # float32 metres of a half-metre tube: 3e-8 m steps; 0.001 mm is far above that and far
        # below a wrong vertex (neighbours are millimetres apart).
        check(worst < 1e-3, "each glTF vertex is at its _VERTEX_ID's vertex of result.obj, in "
              "metres (worst %.6f mm)" % worst)
        extras = doc.get("extras", {}).get("tryon", {})
        result = extras.get("result", {})
        stages = [s.get("name") for s in result.get("stages", [])]
        check(extras.get("job_type") == "transfer" and "mean_vertex_motion" in
              result.get("quality", {}) and "encode" in stages,
              "its extras carry the job's type, quality and stage timings (%s)" % stages)
        draco_doc, _ = glb_chunks(outputs["result.glb"])
        check("KHR_draco_mesh_compression" in draco_doc.get("extensionsRequired", []),
              "result.glb is Draco-compressed")
        check(os.path.getsize(outputs["result.glb"]) * 4 < os.path.getsize(outputs["plain.glb"]),
              "and at least 4x smaller than plain.glb (%d vs %d bytes)"
              % (os.path.getsize(outputs["result.glb"]), os.path.getsize(outputs["plain.glb"])))

        glbs = ["%s=%s" % (outputs["result.glb"], outputs["result.obj"]), outputs["plain.glb"]]
        base = os.path.join(data, "makehuman", "base.obj") if data else ""
        if base and os.path.exists(base):
            body = os.path.join(work, "base.glb")
            proc = run("convert", base, body)
            check(proc.returncode == 0, "tryon convert base.obj base.glb")
            back = os.path.join(work, "base_back.obj")
            proc = run("convert", body, back)
            check(proc.returncode == 0 and len(obj_vertices(back)) <= len(obj_vertices(base)),
                  "and back to OBJ (%s)" % proc.stdout.strip())
            body_doc, _ = glb_chunks(body)
            check(len(body_doc["meshes"][0]["primitives"]) == 139,
                  "base.glb has a primitive per OBJ group (%d)"
                  % len(body_doc["meshes"][0]["primitives"]))
            glbs.append(body)
            glbs += body_and_fit_glbs(server_binary, run, check, data, work)
        else:
            print("note: no shared data; the base body's conversion, adapt_body and fit are "
                  "not checked")

        proc = subprocess.run([node, os.path.join(HERE, "validate_glb.js"), *glbs],
                              capture_output=True, text=True, timeout=120,
                              env=e2e_support.CHILD_ENV)
        print(proc.stdout, end="")
        print(proc.stderr, end="", file=sys.stderr)
        check(proc.returncode == 0, "the Khronos validator finds no errors and draco3d decodes "
              "every Draco primitive")
    finally:
        code = server.stop()
        check(code == 0, "tryon-server stopped cleanly (exit %d)" % code)
    if failures:
        print("%d check(s) failed; server log:\n%s" % (len(failures), server.output()))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
