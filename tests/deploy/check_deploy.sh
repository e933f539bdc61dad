#!/usr/bin/env bash
# Static checks of the deployment files (Dockerfile, .dockerignore, deploy/), run by ctest -L deploy.
# There is no container engine or cluster on the build machines, so each check validates what can
# be validated offline, and cross-checks the files against each other and against the repo.
#
# Usage: tests/deploy/check_deploy.sh CHECK [SOURCE_DIR [BUILD_DIR]]
#   CHECK is one of:
#     yamllint         yamllint --strict with deploy/.yamllint on every YAML file under deploy/
#     promtool_config  promtool check config deploy/prometheus/prometheus.yml (incl. its rule files)
#     promtool_rules   promtool check rules + promtool test rules (alerts_test.yml) on the alerts
#     dockerfile       structure of Dockerfile and .dockerignore (stages, COPY sources, targets,
#                      USER, EXPOSE, HEALTHCHECK, ENTRYPOINT)
#     k8s              deploy/k8s manifests: probes, grace period, resources, env, annotations,
#                      Service selectors and ports (+ `kubectl kustomize` when kubectl exists)
#     compose          deploy/docker-compose.yml against prometheus.yml, the Dockerfile and the repo
#     runtime_pkgs     every package in install-deps.sh's runtime_pkgs exists in the apt sources
#     runtime_libs     every shared library the built binaries load comes from a package that
#                      `install-deps.sh --runtime` installs (needs the binaries in BUILD_DIR)
#     all              all of the above
# Exit status: 0 pass, 1 fail, 77 skipped (a tool or input is missing; ctest reports "Skipped").
set -uo pipefail

check="${1:-all}"
src="$(cd "${2:-$(dirname "$0")/../..}" && pwd)"
build="${3:-$src/build}"
readonly SKIP=77

log() { printf '%s\n' "$*" >&2; }

# A Python 3 with PyYAML (yamllint depends on it, so Debian's python3 has it when yamllint is there).
find_python() {
  local py
  for py in python3 /usr/bin/python3; do
    if command -v "$py" >/dev/null 2>&1 && "$py" -c 'import yaml' 2>/dev/null; then
      echo "$py"
      return 0
    fi
  done
  return 1
}

need_tool() {
  if ! command -v "$1" >/dev/null 2>&1; then
    log "SKIP: $1 is not installed (scripts/install-deps.sh installs it)"
    exit $SKIP
  fi
}

run_python_check() {
  local py
  if ! py="$(find_python)"; then
    log "SKIP: no python3 with PyYAML"
    exit $SKIP
  fi
  "$py" - "$1" "$src" "$build" <<'PY'
import glob, json, os, re, shlex, subprocess, sys

import yaml

CHECK, SRC, BUILD = sys.argv[1], sys.argv[2], sys.argv[3]
errors = []

def err(msg):
    errors.append(msg)

def finish(name):
    if errors:
        for e in errors:
            print(f"FAIL [{name}]: {e}", file=sys.stderr)
        sys.exit(1)
    print(f"OK [{name}]")
    sys.exit(0)

def read(rel):
    with open(os.path.join(SRC, rel), encoding="utf-8") as f:
        return f.read()

# Constants of the service contract (ARCHITECTURE.md sections 2, 3 and 5).
GRPC_PORT, METRICS_PORT = 50051, 9464
DRAIN_GRACE_S = 30
BINARIES = ["tryon-server", "tryon", "health_probe"]

# ---------------------------------------------------------------------------------------------
# Repo facts shared by the checks.

def cmake_files():
    out = []
    for root, dirs, files in os.walk(SRC):
        dirs[:] = [d for d in dirs if not d.startswith(".") and not d.startswith("build")]
        for f in files:
            if f == "CMakeLists.txt" or f.endswith(".cmake"):
                out.append(os.path.join(root, f))
    return out

def cmake_executables():
    names = set()
    for path in cmake_files():
        with open(path, encoding="utf-8", errors="replace") as f:
            text = re.sub(r"#[^\n]*", "", f.read())
        names.update(re.findall(r"add_executable\s*\(\s*([A-Za-z0-9_.+-]+)", text))
    return names

def server_env_vars():
    """TRYON_* variables the server reads (server/server_config.cc), or None if unknown."""
    try:
        text = read("server/server_config.cc")
    except OSError:
        return None
    names = set(re.findall(r'"(TRYON_[A-Z0-9_]+)"', text))
    return names or None

def drain_grace(env, where):
    """The server's SIGTERM grace: TRYON_SHUTDOWN_GRACE_SECONDS if set, else its default."""
    v = env.get("TRYON_SHUTDOWN_GRACE_SECONDS")
    if v is None:
        return DRAIN_GRACE_S
    if not str(v).isdigit():
        err(f"{where}: TRYON_SHUTDOWN_GRACE_SECONDS must be a whole number of seconds, is {v!r}")
        return DRAIN_GRACE_S
    return int(v)

def check_env_names(env, where):
    known = server_env_vars()
    if known is None:
        return
    for name in env:
        if name.startswith("TRYON_") and name not in known:
            err(f"{where}: the server reads no variable {name} (see server/server_config.cc)")

def health_probe_flags():
    """Flag names that client/health_probe.cc compares against (string literals)."""
    try:
        text = read("client/health_probe.cc")
    except OSError:
        return None
    return set(re.findall(r'"([a-z][a-z-]*)"', text))

def dockerignore_patterns():
    path = os.path.join(SRC, ".dockerignore")
    if not os.path.exists(path):
        return None
    pats = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            neg = line.startswith("!")
            if neg:
                line = line[1:].strip()
            line = os.path.normpath(line.lstrip("/"))
            pats.append((neg, glob_to_regex(line)))
    return pats

def glob_to_regex(pat):
    """Docker's .dockerignore matching: Go filepath.Match per segment, plus '**' for any depth."""
    out, i = "", 0
    while i < len(pat):
        c = pat[i]
        if pat.startswith("**", i):
            out += ".*"
            i += 2
            if i < len(pat) and pat[i] == "/":
                out = out[:-2] + "(?:.*/)?"
                i += 1
            continue
        if c == "*":
            out += "[^/]*"
        elif c == "?":
            out += "[^/]"
        elif c == "[":
            j = pat.find("]", i)
            if j < 0:
                out += re.escape(c)
            else:
                out += "[" + pat[i + 1:j].replace("!", "^", 1) + "]"
                i = j
        else:
            out += re.escape(c)
        i += 1
    return re.compile(out + r"\Z")

def ignored(rel, pats):
    """True if the context path `rel` (or a parent directory of it) is excluded."""
    rel = os.path.normpath(rel)
    if rel == ".":
        return False
    parts = rel.split("/")
    candidates = ["/".join(parts[:k]) for k in range(1, len(parts) + 1)]
    excluded = False
    for neg, rx in pats:
        if any(rx.match(c) for c in candidates):
            excluded = not neg
    return excluded

def parse_duration_s(text):
    m = re.fullmatch(r"\s*((?:\d+(?:\.\d+)?(?:ms|s|m|h))+)\s*", str(text))
    if not m:
        return None
    total = 0.0
    for num, unit in re.findall(r"(\d+(?:\.\d+)?)(ms|s|m|h)", m.group(1)):
        total += float(num) * {"ms": 0.001, "s": 1, "m": 60, "h": 3600}[unit]
    return total

# ---------------------------------------------------------------------------------------------
# Dockerfile

def parse_dockerfile(text):
    instrs, buf, start, escape = [], "", None, "\\"
    for lineno, raw in enumerate(text.splitlines(), 1):
        s = raw.strip()
        if not buf and (not s or s.startswith("#")):
            continue
        if buf and (not s or s.startswith("#")):  # comment or blank lines inside a continuation
            continue
        if start is None:
            start = lineno
        if s.endswith(escape):
            buf += s[:-1].rstrip() + " "
            continue
        buf += s
        word, _, rest = buf.partition(" ")
        instrs.append((start, word.upper(), rest.strip()))
        buf, start = "", None
    if buf:
        err(f"Dockerfile:{start}: line continuation runs past the end of the file")
    return instrs

def split_flags(args):
    """'--from=build --chown=a a b' -> ({'from': 'build', 'chown': 'a'}, 'a b')."""
    flags = {}
    while True:
        m = re.match(r"--([a-z-]+)(?:=(\S*))?\s+", args)
        if not m:
            return flags, args
        flags[m.group(1)] = m.group(2) if m.group(2) is not None else ""
        args = args[m.end():]

def exec_form(args, where):
    """Parses a JSON exec form; returns the list or None (and reports shell form)."""
    a = args.strip()
    if not a.startswith("["):
        err(f"{where}: use the exec (JSON array) form so signals reach the process: {a}")
        return None
    try:
        v = json.loads(a)
    except json.JSONDecodeError as e:
        err(f"{where}: not a valid JSON array ({e}): {a}")
        return None
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        err(f"{where}: must be a JSON array of strings: {a}")
        return None
    return v

def flag_value(argv, name):
    for i, a in enumerate(argv):
        if a == name and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(name + "="):
            return a[len(name) + 1:]
    return None

def check_dockerfile():
    path = os.path.join(SRC, "Dockerfile")
    if not os.path.exists(path):
        err("Dockerfile is missing at the repo root")
        return
    instrs = parse_dockerfile(read("Dockerfile"))
    known = {"FROM", "RUN", "CMD", "LABEL", "EXPOSE", "ENV", "ADD", "COPY", "ENTRYPOINT", "VOLUME",
             "USER", "WORKDIR", "ARG", "ONBUILD", "STOPSIGNAL", "HEALTHCHECK", "SHELL",
             "MAINTAINER"}
    global_args, stages = {}, []
    for lineno, ins, args in instrs:
        where = f"Dockerfile:{lineno}"
        if ins not in known:
            err(f"{where}: unknown instruction {ins}")
            continue
        if ins == "ARG" and not stages:
            name, _, default = args.partition("=")
            global_args[name.strip()] = default.strip().strip('"')
            continue
        if ins == "FROM":
            flags, rest = split_flags(args + " ")
            parts = rest.split()
            if not parts:
                err(f"{where}: FROM without an image")
                continue
            image = re.sub(r"\$\{?(\w+)\}?", lambda m: global_args.get(m.group(1), m.group(0)),
                           parts[0])
            name = None
            if len(parts) >= 3 and parts[1].upper() == "AS":
                name = parts[2].lower()
            stages.append({"line": lineno, "image": image, "name": name, "instrs": []})
            continue
        if not stages:
            err(f"{where}: {ins} before the first FROM")
            continue
        stages[-1]["instrs"].append((lineno, ins, args))

    if len(stages) < 2:
        err(f"expected a multi-stage build (build + runtime), found {len(stages)} stage(s)")
        return
    names = [s["name"] for s in stages]
    for i, st in enumerate(stages):
        if st["name"] and names.index(st["name"]) != i:
            err(f"Dockerfile:{st['line']}: stage name '{st['name']}' is used twice")
        img = st["image"]
        if img.lower() in names[:i]:
            continue
        if not re.fullmatch(r"(docker\.io/(library/)?)?debian:bookworm(-slim)?(@sha256:[0-9a-f]{64})?",
                            img):
            err(f"Dockerfile:{st['line']}: base image '{img}' is not debian:bookworm(-slim)")

    pats = dockerignore_patterns()
    if pats is None:
        err(".dockerignore is missing: the build context would include .git and host build trees")
        pats = []
    else:
        for must in (".git", "build", "build-release"):
            if not ignored(must, pats):
                err(f".dockerignore does not exclude '{must}'")
        needed = ["CMakeLists.txt", "scripts/install-deps.sh"]
        top = read("CMakeLists.txt")
        needed += re.findall(r"add_subdirectory\s*\(\s*([A-Za-z0-9_./-]+)", top)
        for rel in needed:
            if ignored(rel, pats):
                err(f".dockerignore excludes '{rel}', which the image build needs")

    targets = cmake_executables()
    runtime_dir_is_binary_dir = re.search(
        r"set\s*\(\s*CMAKE_RUNTIME_OUTPUT_DIRECTORY\s+\$\{CMAKE_BINARY_DIR\}\s*\)", read("CMakeLists.txt"))

    build_dirs = {}   # stage name/index -> cmake -B directory (absolute)
    for idx, st in enumerate(stages):
        workdir = "/"
        for lineno, ins, args in st["instrs"]:
            where = f"Dockerfile:{lineno}"
            if ins == "WORKDIR":
                workdir = os.path.normpath(os.path.join(workdir, args.strip()))
            elif ins in ("COPY", "ADD"):
                flags, rest = split_flags(args + " ")
                rest = rest.strip()
                if rest.startswith("["):
                    items = exec_form(rest, where) or []
                else:
                    items = shlex.split(rest)
                if len(items) < 2:
                    err(f"{where}: {ins} needs at least one source and a destination")
                    continue
                srcs = items[:-1]
                if "from" in flags:
                    frm = flags["from"].lower()
                    if frm.isdigit():
                        frm_idx = int(frm)
                    elif frm in names[:idx]:
                        frm_idx = names.index(frm)
                    else:
                        err(f"{where}: --from={flags['from']} is not an earlier stage")
                        continue
                    st.setdefault("copied_from", []).append((lineno, frm_idx, srcs, items[-1]))
                    continue
                if ins == "ADD" and any(re.match(r"[a-z]+://", s) for s in srcs):
                    err(f"{where}: ADD of a URL; download in a RUN step with checksum instead")
                for s in srcs:
                    rel = os.path.normpath(s.lstrip("/"))
                    if rel.startswith(".."):
                        err(f"{where}: source '{s}' is outside the build context")
                        continue
                    matches = glob.glob(os.path.join(SRC, rel))
                    if not matches:
                        err(f"{where}: COPY source '{s}' does not exist in the repo")
                    elif rel != "." and ignored(rel, pats):
                        err(f"{where}: COPY source '{s}' is excluded by .dockerignore")
            elif ins == "RUN":
                if "install-deps.sh" in args:
                    st["install_deps"] = "runtime" if "--runtime" in args else "build"
                m = re.search(r"cmake\s+(?:[^&;|]*\s)?-B\s*(\S+)", args)
                if m:
                    bdir = os.path.normpath(os.path.join(workdir, m.group(1)))
                    build_dirs[idx] = bdir
                    for opt in ("-DCMAKE_BUILD_TYPE=Release", "-DTRYON_BUILD_TESTS=OFF",
                                "-DTRYON_BUILD_BENCH=OFF"):
                        if opt not in args:
                            err(f"{where}: the configure step lacks {opt}")
                for tm in re.finditer(r"--target((?:\s+[A-Za-z0-9_.+-]+)+)", args):
                    for t in tm.group(1).split():
                        if t not in targets and t not in BINARIES:  # BINARIES are reported below
                            err(f"{where}: --target {t} is not an add_executable() target")

    build_idx = [i for i in build_dirs]
    if not build_idx:
        err("no stage runs `cmake -S . -B DIR`")
    for i in build_idx:
        if stages[i].get("install_deps") != "build":
            err(f"build stage (line {stages[i]['line']}) does not run scripts/install-deps.sh")

    final = stages[-1]
    where_final = f"final stage (Dockerfile:{final['line']})"
    if final.get("install_deps") != "runtime":
        err(f"{where_final} does not run `scripts/install-deps.sh --runtime`")
    if final["image"] != "debian:bookworm-slim" and not final["image"].startswith("debian:bookworm-slim@"):
        err(f"{where_final}: runtime base should be debian:bookworm-slim, is {final['image']}")

    copied = {}   # binary basename -> destination dir in the image
    for lineno, frm_idx, srcs, dest in final.get("copied_from", []):
        bdir = build_dirs.get(frm_idx)
        for s in srcs:
            base = os.path.basename(s.rstrip("/"))
            if base not in targets and base not in BINARIES:  # BINARIES are reported below
                err(f"Dockerfile:{lineno}: copies '{s}', but '{base}' is not an add_executable() target")
            if bdir and runtime_dir_is_binary_dir and os.path.dirname(os.path.normpath(s)) != bdir:
                err(f"Dockerfile:{lineno}: '{s}' is not in the build stage's binary dir {bdir}")
            dest_dir = dest if dest.endswith("/") or len(srcs) > 1 else os.path.dirname(dest)
            copied[base] = os.path.normpath(dest_dir)
    for b in BINARIES:
        if b not in copied:
            err(f"{where_final} does not copy the binary '{b}' from the build stage")
        if b not in targets:
            err(f"'{b}' is not (yet) an add_executable() target in the repo's CMake files")

    def resolve_exe(exe, where):
        base = os.path.basename(exe)
        if base not in copied:
            err(f"{where}: '{exe}' is not one of the binaries copied into the image")
        elif "/" in exe and os.path.dirname(exe) != copied[base]:
            err(f"{where}: '{exe}' is not where the binary is copied ({copied[base]})")
        elif "/" not in exe and copied[base] not in ("/usr/local/bin", "/usr/bin", "/bin"):
            err(f"{where}: '{exe}' is not on PATH (copied to {copied[base]})")
        return base

    by_ins = {}
    for lineno, ins, args in final["instrs"]:
        by_ins.setdefault(ins, []).append((lineno, args))

    users = by_ins.get("USER", [])
    if not users:
        err(f"{where_final} has no USER: the server would run as root")
    else:
        lineno, user = users[-1]
        uname = user.split(":")[0].strip()
        if uname in ("root", "0", ""):
            err(f"Dockerfile:{lineno}: USER {user} is root")
        runs = " ".join(a for _, a in by_ins.get("RUN", []))
        if uname.isdigit():
            if not re.search(r"(useradd|adduser)\b[^&;]*--uid[ =]%s\b" % uname, runs):
                err(f"Dockerfile:{lineno}: no useradd/adduser in the final stage creates uid {uname}")
        elif not re.search(r"(useradd|adduser)\b[^&;]*\s%s(\s|$)" % re.escape(uname), runs + " "):
            err(f"Dockerfile:{lineno}: user '{uname}' is not created in the final stage")

    exposed = set()
    for _, args in by_ins.get("EXPOSE", []):
        for p in args.split():
            exposed.add(int(p.split("/")[0]))
    for p in (GRPC_PORT, METRICS_PORT):
        if p not in exposed:
            err(f"{where_final} does not EXPOSE {p}")

    for lineno, args in by_ins.get("STOPSIGNAL", []):
        if args.strip() not in ("SIGTERM", "15"):
            err(f"Dockerfile:{lineno}: STOPSIGNAL {args}: the server drains on SIGTERM")

    hcs = by_ins.get("HEALTHCHECK", [])
    if len(hcs) != 1:
        err(f"{where_final} needs exactly one HEALTHCHECK, has {len(hcs)}")
    else:
        lineno, args = hcs[0]
        where = f"Dockerfile:{lineno}"
        opts, rest = split_flags(args + " ")
        rest = rest.strip()
        if rest.upper() == "NONE" or not rest.upper().startswith("CMD"):
            err(f"{where}: HEALTHCHECK must run a CMD")
        else:
            argv = exec_form(rest[3:].strip(), where)
            if argv:
                resolve_exe(argv[0], where)
                if os.path.basename(argv[0]) != "health_probe":
                    err(f"{where}: HEALTHCHECK should run health_probe, runs {argv[0]}")
                known_flags = health_probe_flags()
                if known_flags is None:
                    err("client/health_probe.cc is missing")
                else:
                    for a in argv[1:]:
                        if a.startswith("-"):
                            name = a.lstrip("-").split("=")[0]
                            if name not in known_flags:
                                err(f"{where}: health_probe has no flag '{a}'")
                addr = flag_value(argv, "--addr")
                if addr and not addr.endswith(f":{GRPC_PORT}"):
                    err(f"{where}: health_probe --addr {addr} is not the gRPC port {GRPC_PORT}")
                def probe_s(flag):
                    v = flag_value(argv, flag) or "1000"
                    d = parse_duration_s(v) if not v.isdigit() else int(v) / 1000
                    if d is None:
                        err(f"{where}: cannot parse health_probe {flag} {v}")
                        return 1.0
                    return d
                budget = probe_s("--connect-timeout") + probe_s("--rpc-timeout")
                timeout = parse_duration_s(opts.get("timeout", "30s"))
                if timeout is None:
                    err(f"{where}: cannot parse --timeout={opts.get('timeout')}")
                elif timeout < budget:
                    err(f"{where}: --timeout={opts['timeout']} is shorter than health_probe's own "
                        f"connect + RPC timeouts ({budget:g} s), so its exit codes are lost")
                for o in ("interval", "start-period"):
                    if o in opts and parse_duration_s(opts[o]) is None:
                        err(f"{where}: cannot parse --{o}={opts[o]}")

    eps = by_ins.get("ENTRYPOINT", [])
    if not eps:
        err(f"{where_final} has no ENTRYPOINT")
    else:
        lineno, args = eps[-1]
        where = f"Dockerfile:{lineno}"
        argv = exec_form(args, where)
        if argv:
            if resolve_exe(argv[0], where) != "tryon-server":
                err(f"{where}: ENTRYPOINT should start tryon-server, starts {argv[0]}")
            for flag, want in (("--listen", f"0.0.0.0:{GRPC_PORT}"),
                               ("--metrics-listen", f"0.0.0.0:{METRICS_PORT}")):
                got = flag_value(argv, flag)
                if got != want:
                    err(f"{where}: ENTRYPOINT should pass {flag} {want}, passes {got}")
    for lineno, args in by_ins.get("CMD", []):
        exec_form(args, f"Dockerfile:{lineno}")

# ---------------------------------------------------------------------------------------------
# Kubernetes

def quantity(q):
    q = str(q)
    m = re.fullmatch(r"(\d+(?:\.\d+)?)(m|k|M|G|T|Ki|Mi|Gi|Ti)?", q)
    if not m:
        return None
    mult = {None: 1, "m": 1e-3, "k": 1e3, "M": 1e6, "G": 1e9, "T": 1e12,
            "Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40}[m.group(2)]
    return float(m.group(1)) * mult

def load_yaml_docs(path, where):
    try:
        with open(path, encoding="utf-8") as f:
            return [d for d in yaml.safe_load_all(f) if d is not None]
    except yaml.YAMLError as e:
        err(f"{where}: not valid YAML: {e}")
        return []

def labels_match(selector, labels):
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())

def dockerfile_uid():
    try:
        text = read("Dockerfile")
    except OSError:
        return None
    users = re.findall(r"^\s*USER\s+(\S+)", text, re.M)
    if users and users[-1].split(":")[0].isdigit():
        return int(users[-1].split(":")[0])
    return None

def check_k8s():
    kdir = os.path.join(SRC, "deploy", "k8s")
    files = sorted(glob.glob(os.path.join(kdir, "*.yaml")) + glob.glob(os.path.join(kdir, "*.yml")))
    if not files:
        err("deploy/k8s has no manifests")
        return
    objs = []
    for path in files:
        rel = os.path.relpath(path, SRC)
        for d in load_yaml_docs(path, rel):
            if not isinstance(d, dict):
                err(f"{rel}: a document is not a mapping")
                continue
            if d.get("kind") == "Kustomization":
                for r in d.get("resources", []):
                    if not os.path.exists(os.path.join(kdir, r)):
                        err(f"{rel}: resource '{r}' does not exist")
                listed = {os.path.normpath(r) for r in d.get("resources", [])}
                for other in files:
                    b = os.path.basename(other)
                    if other != path and b not in listed:
                        err(f"{rel}: does not list {b}")
                continue
            for key in ("apiVersion", "kind"):
                if not d.get(key):
                    err(f"{rel}: a document has no {key}")
            if not (d.get("metadata") or {}).get("name"):
                err(f"{rel}: {d.get('kind')} has no metadata.name")
            objs.append((rel, d))

    deps = [(r, d) for r, d in objs if d.get("kind") == "Deployment"]
    svcs = [(r, d) for r, d in objs if d.get("kind") == "Service"]
    if len(deps) != 1:
        err(f"expected one Deployment in deploy/k8s, found {len(deps)}")
        return
    rel, dep = deps[0]
    if dep.get("apiVersion") != "apps/v1":
        err(f"{rel}: Deployment apiVersion should be apps/v1")
    spec = dep.get("spec") or {}
    tmpl = spec.get("template") or {}
    pod_labels = (tmpl.get("metadata") or {}).get("labels") or {}
    if not labels_match((spec.get("selector") or {}).get("matchLabels"), pod_labels):
        err(f"{rel}: spec.selector.matchLabels does not match the pod template labels")
    pod = tmpl.get("spec") or {}
    ctrs = pod.get("containers") or []
    if len(ctrs) != 1:
        err(f"{rel}: expected one container, found {len(ctrs)}")
        return
    c = ctrs[0]
    cname = c.get("name", "?")

    port_names = {}
    for p in c.get("ports") or []:
        port_names[p.get("name")] = p.get("containerPort")
    for want in (GRPC_PORT, METRICS_PORT):
        if want not in port_names.values():
            err(f"{rel}: container {cname} does not declare containerPort {want}")

    prestop = 0
    exec_cmd = (((c.get("lifecycle") or {}).get("preStop") or {}).get("exec") or {}).get("command")
    if exec_cmd and os.path.basename(exec_cmd[0]) == "sleep" and len(exec_cmd) > 1:
        prestop = float(exec_cmd[1])
    sleep_s = (((c.get("lifecycle") or {}).get("preStop") or {}).get("sleep") or {}).get("seconds")
    if sleep_s:
        prestop = float(sleep_s)
    env = {e.get("name"): e for e in c.get("env") or []}
    env_values = {k: e.get("value") for k, e in env.items() if "value" in e}
    drain = drain_grace(env_values, rel)
    check_env_names(env, rel)
    grace = pod.get("terminationGracePeriodSeconds")
    if not isinstance(grace, int) or grace <= drain + prestop:
        err(f"{rel}: terminationGracePeriodSeconds={grace} must exceed the server's {drain} s "
            f"drain grace plus the {prestop:g} s preStop pause")

    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        pr = c.get(probe)
        if not pr:
            if probe != "startupProbe":
                err(f"{rel}: container {cname} has no {probe}")
            continue
        g = pr.get("grpc")
        if not isinstance(g, dict):
            err(f"{rel}: {probe} should be a native gRPC probe (grpc: {{port: {GRPC_PORT}}})")
            continue
        if g.get("port") != GRPC_PORT:
            err(f"{rel}: {probe}.grpc.port is {g.get('port')}, the gRPC port is {GRPC_PORT}")
        svc = g.get("service", "")
        if svc not in ("", "tryon.v1.Tryon"):
            err(f"{rel}: {probe}.grpc.service '{svc}' is not registered with the health service")
        for k in ("periodSeconds", "timeoutSeconds", "failureThreshold", "initialDelaySeconds"):
            if k in pr and (not isinstance(pr[k], int) or pr[k] < 0):
                err(f"{rel}: {probe}.{k} must be a non-negative integer")
    live = c.get("livenessProbe") or {}
    if not c.get("startupProbe") and live.get("initialDelaySeconds", 0) == 0:
        err(f"{rel}: no startupProbe and no liveness initialDelaySeconds: a slow start gets killed")

    res = c.get("resources") or {}
    for kind in ("requests", "limits"):
        for r in ("cpu", "memory"):
            v = (res.get(kind) or {}).get(r)
            if v is None:
                err(f"{rel}: resources.{kind}.{r} is not set")
            elif quantity(v) is None:
                err(f"{rel}: resources.{kind}.{r}={v} is not a Kubernetes quantity")
    for r in ("cpu", "memory"):
        rq, lm = (res.get("requests") or {}).get(r), (res.get("limits") or {}).get(r)
        if quantity(rq) and quantity(lm) and quantity(rq) > quantity(lm):
            err(f"{rel}: resources.requests.{r} ({rq}) exceeds the limit ({lm})")

    mem_limit = quantity((res.get("limits") or {}).get("memory", 0)) or 0
    cache_mb = [env_values.get(n) for n in ("TRYON_ASSET_CACHE_MB", "TRYON_SOLVER_CACHE_MB")]
    if mem_limit and all(v is not None and str(v).isdigit() for v in cache_mb):
        cache_bytes = sum(int(v) for v in cache_mb) * 2**20
        if cache_bytes > 0.6 * mem_limit:
            err(f"{rel}: the caches ({cache_bytes / 2**30:g} GiB) leave too little of the "
                f"{mem_limit / 2**30:g} GiB memory limit for running jobs")
    for name in ("TRYON_WORKERS", "TRYON_QUEUE_SIZE"):
        e = env.get(name)
        if e is None:
            err(f"{rel}: container {cname} does not set {name}")
        elif "value" in e and not (isinstance(e["value"], str) and e["value"].isdigit()
                                   and int(e["value"]) > 0):
            err(f"{rel}: {name} must be a quoted positive integer, is {e['value']!r}")
    for name in ("TRYON_LISTEN", "TRYON_METRICS_LISTEN"):
        if name in env:
            err(f"{rel}: {name} has no effect: the image's ENTRYPOINT passes the flag explicitly")
    workers = (env.get("TRYON_WORKERS") or {}).get("value")
    cpu = quantity((res.get("requests") or {}).get("cpu", 0))
    if workers and workers.isdigit() and cpu and int(workers) > 2 * cpu:
        err(f"{rel}: TRYON_WORKERS={workers} is far above the CPU request ({cpu:g} cores)")

    ann = (tmpl.get("metadata") or {}).get("annotations") or {}
    if ann.get("prometheus.io/scrape") != "true":
        err(f"{rel}: pod template lacks annotation prometheus.io/scrape: \"true\"")
    if ann.get("prometheus.io/port") != str(METRICS_PORT):
        err(f"{rel}: annotation prometheus.io/port should be \"{METRICS_PORT}\", is "
            f"{ann.get('prometheus.io/port')!r}")
    if ann.get("prometheus.io/path", "/metrics") != "/metrics":
        err(f"{rel}: annotation prometheus.io/path should be /metrics")

    sc = pod.get("securityContext") or {}
    if not sc.get("runAsNonRoot"):
        err(f"{rel}: pod securityContext.runAsNonRoot should be true")
    uid = dockerfile_uid()
    if uid is not None and sc.get("runAsUser") not in (None, uid):
        err(f"{rel}: runAsUser {sc.get('runAsUser')} differs from the image's USER {uid}")

    if not svcs:
        err("deploy/k8s has no Service")
    main_ports = set()
    for srel, svc in svcs:
        sspec = svc.get("spec") or {}
        if not labels_match(sspec.get("selector"), pod_labels):
            err(f"{srel}: Service {svc['metadata'].get('name')} selector does not match the pods")
        for p in sspec.get("ports") or []:
            tp = p.get("targetPort", p.get("port"))
            if isinstance(tp, str) and tp not in port_names:
                err(f"{srel}: targetPort '{tp}' is not a named container port")
            elif isinstance(tp, int) and tp not in port_names.values():
                err(f"{srel}: targetPort {tp} is not a container port")
            if len(sspec.get("ports")) > 1 and not p.get("name"):
                err(f"{srel}: Service ports must be named when there are several")
            if sspec.get("clusterIP") != "None":
                main_ports.add((p.get("name"), p.get("port")))
    for want in (("grpc", GRPC_PORT), ("metrics", METRICS_PORT)):
        if want not in main_ports:
            err(f"no ClusterIP Service exposes port {want[1]} named {want[0]}")

    if subprocess.run(["sh", "-c", "command -v kubectl"], capture_output=True).returncode == 0 \
            and os.path.exists(os.path.join(kdir, "kustomization.yaml")):
        r = subprocess.run(["kubectl", "kustomize", kdir], capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            err(f"kubectl kustomize deploy/k8s failed: {r.stderr.strip()}")
        else:
            print("kubectl kustomize deploy/k8s: OK")

# ---------------------------------------------------------------------------------------------
# docker compose + prometheus.yml

def check_compose():
    rel = "deploy/docker-compose.yml"
    path = os.path.join(SRC, rel)
    if not os.path.exists(path):
        err(f"{rel} is missing")
        return
    docs = load_yaml_docs(path, rel)
    if len(docs) != 1 or not isinstance(docs[0], dict):
        err(f"{rel}: expected one mapping")
        return
    comp = docs[0]
    base = os.path.dirname(path)
    services = comp.get("services") or {}
    for name in ("tryon", "prometheus"):
        if name not in services:
            err(f"{rel}: no service '{name}'")
    if errors:
        return
    t = services["tryon"]
    b = t.get("build")
    if b:
        ctx = b if isinstance(b, str) else b.get("context", ".")
        ctx_abs = os.path.normpath(os.path.join(base, ctx))
        df = "Dockerfile" if isinstance(b, str) else b.get("dockerfile", "Dockerfile")
        if not os.path.exists(os.path.join(ctx_abs, df)):
            err(f"{rel}: tryon build context {ctx} has no {df}")
        if ctx_abs != SRC:
            err(f"{rel}: tryon build context {ctx} is not the repo root")
    elif not t.get("image"):
        err(f"{rel}: tryon has neither build nor image")
    published = set()
    for p in t.get("ports") or []:
        s = str(p.get("target")) if isinstance(p, dict) else str(p)
        published.add(int(s.split(":")[-1].split("/")[0]))
    for want in (GRPC_PORT,):
        if want not in published:
            err(f"{rel}: tryon does not publish container port {want}")
    env = t.get("environment") or {}
    if isinstance(env, list):
        env = dict(e.split("=", 1) if "=" in e else (e, None) for e in env)
    for name in ("TRYON_WORKERS", "TRYON_QUEUE_SIZE"):
        if name not in env:
            err(f"{rel}: tryon does not set {name}")
    check_env_names(env, rel)
    for name in ("TRYON_WORKERS", "TRYON_QUEUE_SIZE"):
        v = env.get(name)
        if v is not None and not (str(v).isdigit() and int(v) > 0):
            err(f"{rel}: {name} must be a positive integer, is {v!r}")
    drain = drain_grace(env, rel)
    grace = parse_duration_s(t.get("stop_grace_period", "10s"))
    if grace is None or grace <= drain:
        err(f"{rel}: tryon stop_grace_period {t.get('stop_grace_period', '10s (default)')} must "
            f"exceed the server's {drain} s drain grace")
    if t.get("stop_signal", "SIGTERM") not in ("SIGTERM", 15):
        err(f"{rel}: tryon stop_signal must be SIGTERM")
    hc = t.get("healthcheck")
    if hc and not hc.get("disable"):
        test = hc.get("test")
        words = test if isinstance(test, list) else shlex.split(str(test))
        if "health_probe" not in [os.path.basename(w) for w in words]:
            err(f"{rel}: tryon healthcheck should use health_probe")

    p = services["prometheus"]
    mounts = {}
    for v in p.get("volumes") or []:
        if isinstance(v, dict):
            s, tgt = v.get("source", ""), v.get("target", "")
        else:
            parts = str(v).split(":")
            if len(parts) < 2:
                continue
            s, tgt = parts[0], parts[1]
        if s.startswith(".") or s.startswith("/"):
            mounts[os.path.normpath(tgt)] = os.path.normpath(os.path.join(base, s))
    cmd = p.get("command") or []
    cmd = cmd if isinstance(cmd, list) else shlex.split(cmd)
    cfg = next((a.split("=", 1)[1] for a in cmd if a.startswith("--config.file=")),
               "/etc/prometheus/prometheus.yml")

    def host_path(container_path):
        container_path = os.path.normpath(container_path)
        for tgt, srcdir in mounts.items():
            if container_path == tgt or container_path.startswith(tgt + "/"):
                return os.path.join(srcdir, os.path.relpath(container_path, tgt))
        return None

    cfg_host = host_path(cfg)
    if cfg_host is None or not os.path.isfile(cfg_host):
        err(f"{rel}: prometheus --config.file {cfg} is not a mounted repo file")
        return
    cfg_rel = os.path.relpath(cfg_host, SRC)
    try:
        with open(cfg_host, encoding="utf-8") as f:
            prom = yaml.safe_load(f) or {}
    except yaml.YAMLError as e:
        err(f"{cfg_rel}: not valid YAML: {e}")
        return
    for rf in prom.get("rule_files") or []:
        hp = host_path(os.path.join(os.path.dirname(cfg), rf))
        if hp is None or not glob.glob(hp):
            err(f"{cfg_rel}: rule file {rf} is not inside the directory mounted into the container")
    want_target = f"tryon:{METRICS_PORT}"
    targets = [tg for job in prom.get("scrape_configs") or []
               for sc in job.get("static_configs") or [] for tg in sc.get("targets") or []]
    if want_target not in targets:
        err(f"{cfg_rel}: no scrape target {want_target} (the compose service and metrics port)")
    for tg in targets:
        host = tg.split(":")[0]
        if host not in services and host not in ("localhost", "127.0.0.1"):
            err(f"{cfg_rel}: scrape target {tg} is not a compose service")

CHECKS = {"dockerfile": check_dockerfile, "k8s": check_k8s, "compose": check_compose}
CHECKS[CHECK]()
finish(CHECK)
PY
}

check_yamllint() {
  need_tool yamllint
  local files
  mapfile -t files < <(find "$src/deploy" -type f \( -name '*.yml' -o -name '*.yaml' -o -name .yamllint \) | sort)
  if ((${#files[@]} == 0)); then
    log "FAIL: no YAML files under deploy/"
    return 1
  fi
  local cfg=(-d relaxed)
  [[ -f "$src/deploy/.yamllint" ]] && cfg=(-c "$src/deploy/.yamllint")
  (cd "$src" && yamllint --strict -f parsable "${cfg[@]}" "${files[@]#"$src/"}") || {
    log "FAIL: yamllint found problems (above)"
    return 1
  }
  echo "OK [yamllint]: ${#files[@]} files"
}

check_promtool_config() {
  need_tool promtool
  (cd "$src" && promtool check config deploy/prometheus/prometheus.yml) || {
    log "FAIL: promtool check config deploy/prometheus/prometheus.yml"
    return 1
  }
}

check_promtool_rules() {
  need_tool promtool
  local rules=("$src"/deploy/prometheus/alerts*.yml)
  local tests=()
  local f
  for f in "${rules[@]}"; do
    [[ "$f" == *_test.yml ]] && tests+=("$f")
  done
  if [[ ! -f "$src/deploy/prometheus/alerts.yml" ]]; then
    log "FAIL: deploy/prometheus/alerts.yml is missing"
    return 1
  fi
  (cd "$src" && promtool check rules deploy/prometheus/alerts.yml) || {
    log "FAIL: promtool check rules deploy/prometheus/alerts.yml"
    return 1
  }
  if ((${#tests[@]} == 0)); then
    log "FAIL: no unit tests for the alerts (deploy/prometheus/alerts_test.yml)"
    return 1
  fi
  (cd "$src" && promtool test rules "${tests[@]#"$src/"}") || {
    log "FAIL: promtool test rules"
    return 1
  }
}

# The runtime_pkgs=( ... ) array of scripts/install-deps.sh, one name per line.
runtime_pkgs() {
  sed -n '/^runtime_pkgs=(/,/)/p' "$src/scripts/install-deps.sh" |
    sed -e 's/#.*//' -e 's/^runtime_pkgs=(//' -e 's/)//' | tr -s ' \t' '\n' | sed '/^$/d'
}

check_runtime_pkgs() {
  need_tool apt-cache
  local pkgs
  mapfile -t pkgs < <(runtime_pkgs)
  if ((${#pkgs[@]} == 0)); then
    log "FAIL: no runtime_pkgs in scripts/install-deps.sh"
    return 1
  fi
  if ! apt-cache policy 2>/dev/null | grep -c bookworm >/dev/null; then
    log "SKIP: the apt lists are empty (run apt-get update)"
    exit $SKIP
  fi
  # One apt-cache call for all: "NAME:" starts a package's block, "Candidate:" follows.
  local -A cand=()
  local name value
  while read -r name value; do
    cand["$name"]="$value"
  done < <(apt-cache policy "${pkgs[@]}" 2>/dev/null |
    awk '/^[^ ].*:$/ {sub(/:$/, ""); pkg = $0} /^ +Candidate:/ {print pkg, $2}')
  local p bad=0
  for p in "${pkgs[@]}"; do
    if [[ -z "${cand[$p]:-}" || "${cand[$p]}" == "(none)" ]]; then
      log "FAIL: runtime package '$p' is not available from the apt sources"
      bad=1
    fi
  done
  ((bad)) && return 1
  echo "OK [runtime_pkgs]: ${pkgs[*]}"
}

check_runtime_libs() {
  need_tool ldd
  need_tool dpkg
  need_tool apt-cache
  local bins=() b
  for b in tryon-server tryon health_probe; do
    [[ -x "$build/$b" ]] && bins+=("$build/$b")
  done
  if ((${#bins[@]} == 0)); then
    log "SKIP: no built binaries in $build (build tryon-server, tryon, health_probe first)"
    exit $SKIP
  fi
  local pkgs closure
  mapfile -t pkgs < <(runtime_pkgs)
  # Everything `apt-get install --no-install-recommends RUNTIME_PKGS` pulls in, plus the packages of
  # priority "required" that every Debian base image (also -slim) holds.
  closure="$(
    {
      apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks \
        --no-replaces --no-enhances "${pkgs[@]}" 2>/dev/null | grep -v '^ ' | grep -v '^<'
      dpkg-query -W -f='${Package} ${Priority}\n' 2>/dev/null | awk '$2 == "required" {print $1}'
    } | sed 's/:.*//' | sort -u
  )"

  # "binary soname path" for every library the dynamic loader resolves, "... not" if unresolved.
  local deps
  deps="$(for b in "${bins[@]}"; do
    ldd "$b" | awk -v bin="${b##*/}" '$2 == "=>" && $3 ~ /^\// {print bin, $1, $3}
                                      $2 == "=>" && $3 == "not" {print bin, $1, "not"}'
  done)"
  # Which package ships each path. One dpkg call for all of them (it is slow per call); a path
  # may be registered with or without the /usr prefix (merged /usr) or only under its real name.
  local -A owner=()
  local line path p
  local candidates=()
  while read -r _ _ path; do
    [[ "$path" == "not" ]] && continue
    candidates+=("$path" "$(readlink -f "$path")")
  done <<<"$deps"
  for p in "${candidates[@]}"; do
    candidates+=("${p#/usr}" "/usr${p#/usr}")
  done
  while IFS= read -r line; do
    # "libfoo1:amd64: /usr/lib/x86_64-linux-gnu/libfoo.so.1"
    owner["${line#*: }"]="${line%%:*}"
  done < <(printf '%s\n' "${candidates[@]}" | sort -u | xargs -r dpkg -S 2>/dev/null | grep -v ', ')

  local bad=0 bin lib pkg c
  while read -r bin lib path; do
    [[ -z "$bin" ]] && continue
    if [[ "$path" == "not" ]]; then
      log "FAIL: $bin: $lib is not found on this machine either"
      bad=1
      continue
    fi
    pkg=""
    for c in "$path" "$(readlink -f "$path")"; do
      for p in "$c" "${c#/usr}" "/usr${c#/usr}"; do
        [[ -n "${owner[$p]:-}" ]] && pkg="${owner[$p]}" && break 2
      done
    done
    if [[ -z "$pkg" ]]; then
      log "FAIL: $bin loads $path, which no Debian package ships"
      bad=1
    elif ! grep -qx "$pkg" <<<"$closure"; then
      log "FAIL: $bin needs $lib from package '$pkg', which install-deps.sh --runtime does not install"
      bad=1
    fi
  done <<<"$deps"
  if ((bad)); then
    log "Add the missing packages to runtime_pkgs in scripts/install-deps.sh"
    return 1
  fi
  echo "OK [runtime_libs]: ${bins[*]##*/} load only libraries from the runtime packages"
}

run_one() {
  case "$1" in
    yamllint) check_yamllint ;;
    promtool_config) check_promtool_config ;;
    promtool_rules) check_promtool_rules ;;
    dockerfile | k8s | compose) run_python_check "$1" ;;
    runtime_pkgs) check_runtime_pkgs ;;
    runtime_libs) check_runtime_libs ;;
    *)
      log "unknown check '$1'"
      return 1
      ;;
  esac
}

if [[ "$check" == "all" ]]; then
  rc=0
  for c in yamllint promtool_config promtool_rules dockerfile k8s compose runtime_pkgs runtime_libs; do
    (run_one "$c")
    r=$?
    ((r != 0 && r != SKIP)) && rc=1
  done
  exit $rc
fi
run_one "$check"
