#!/usr/bin/env python3
"""Offline validation of deploy/: every Kubernetes document parses and carries the fields the
setup relies on; every flag the manifests, the systemd unit and the container pass exists in
the binaries' --help; the Dockerfile is multi-stage and runs as a non-root user, and its runtime
stage installs every shared library the three binaries load (no container runtime here: each
library `ldd` resolves is traced to its Debian package, which must be among the runtime
packages or what they depend on).

usage: deploy_manifests_test.py DEPLOY_DIR VICX_SERVER VICX_VIDEOGEN VICX
"""
import glob
import os
import re
import subprocess
import sys

import yaml

deploy, server_bin, videogen_bin, vicx_bin = sys.argv[1:5]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def flags_of(binary, *verb):
    out = subprocess.run([binary, *verb, "--help"], capture_output=True, text=True).stdout
    return set(re.findall(r"^\s+--([a-z0-9-]+)", out, re.M))


server_flags = flags_of(server_bin)
videogen_flags = flags_of(videogen_bin)
eval_flags = flags_of(vicx_bin, "eval")
merge_flags = flags_of(vicx_bin, "eval", "merge")
check("store" in server_flags and "listen" in videogen_flags and "shard" in eval_flags,
      "--help of the binaries lists their flags")


def env_flag(name):  # VICX_MAX_BATCH_WINDOWS -> max-batch-windows
    return name[len("VICX_"):].lower().replace("_", "-")


def cli_flags(args):
    return [a[2:] for a in args if a.startswith("--")]


k8s = os.path.join(deploy, "k8s")
docs = {}
for path in sorted(glob.glob(os.path.join(k8s, "*.yaml"))):
    with open(path) as f:
        for doc in yaml.safe_load_all(f):
            check(isinstance(doc, dict) and "kind" in doc, f"{path}: a document without kind")
            if os.path.basename(path) == "kustomization.yaml":
                kust = doc
                continue
            check("apiVersion" in doc and doc.get("metadata", {}).get("name"),
                  f"{path}: apiVersion and metadata.name")
            docs[(doc["kind"], doc["metadata"]["name"])] = (doc, os.path.basename(path))

# Kustomization lists every manifest file, and only existing ones.
files = {os.path.basename(p) for p in glob.glob(os.path.join(k8s, "*.yaml"))} - {"kustomization.yaml"}
check(set(kust["resources"]) == files, f"kustomization resources {kust['resources']} != {files}")


def get(kind, name):
    d = docs.get((kind, name))
    check(d is not None, f"{kind}/{name} is defined")
    return d[0] if d else {}


cm = get("ConfigMap", "vicx-server-flags")
for key in cm.get("data", {}):
    check(key.startswith("VICX_") and env_flag(key) in server_flags,
          f"ConfigMap key {key} is a vicx-server flag")

dep = get("Deployment", "vicx-server")
pod = dep["spec"]["template"]
c = pod["spec"]["containers"][0]
check(dep["spec"]["selector"]["matchLabels"].items() <= pod["metadata"]["labels"].items(),
      "server selector matches the pod labels")
ports = {p["name"]: p["containerPort"] for p in c["ports"]}
check(ports.get("grpc") == 50051 and ports.get("metrics") == 9464, "server ports")
check(cm["data"]["VICX_LISTEN"].endswith(":%d" % ports["grpc"]), "VICX_LISTEN matches the port")
check(cm["data"]["VICX_METRICS_LISTEN"].endswith(":%d" % ports["metrics"]),
      "VICX_METRICS_LISTEN matches the metrics port")
for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
    g = c.get(probe, {}).get("grpc", {})
    check(g.get("port") == ports["grpc"], f"server {probe} is a gRPC health probe on the gRPC port")
check(c["readinessProbe"]["grpc"].get("service") == "vicx.v1.Translator",
      "readiness follows the Translator's health")
check(c["resources"]["requests"].get("cpu") and c["resources"]["requests"].get("memory"),
      "server resource requests")
ann = pod["metadata"].get("annotations", {})
check(ann.get("prometheus.io/scrape") == "true" and ann.get("prometheus.io/port") == "9464",
      "Prometheus scrape annotations")
check(pod["spec"]["securityContext"].get("runAsNonRoot") is True, "server runs as non-root")
grace = int(cm["data"]["VICX_DRAIN_MS"]) + int(cm["data"]["VICX_GRACE_MS"])
check(pod["spec"]["terminationGracePeriodSeconds"] * 1000 > grace,
      "terminationGracePeriodSeconds covers --drain-ms + --grace-ms")
claims = {v["persistentVolumeClaim"]["claimName"] for v in pod["spec"]["volumes"]
          if "persistentVolumeClaim" in v}
for claim in claims:
    get("PersistentVolumeClaim", claim)
mounts = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}
check(mounts.get("store") == cm["data"]["VICX_STORE"], "the store volume is mounted at VICX_STORE")

svc = get("Service", "vicx-server")
check(svc["spec"].get("clusterIP") == "None", "server Service is headless (client-side balancing)")
check(svc["spec"]["selector"] == dep["spec"]["selector"]["matchLabels"], "Service selects the pods")
hpa = get("HorizontalPodAutoscaler", "vicx-server")
check(hpa["spec"]["scaleTargetRef"]["name"] == "vicx-server" and
      hpa["spec"]["minReplicas"] <= hpa["spec"]["maxReplicas"], "HPA targets the server")

vg = get("Deployment", "vicx-videogen")["spec"]["template"]["spec"]["containers"][0]
for f in cli_flags(vg["args"]):
    check(f in videogen_flags, f"vicx-videogen flag --{f} exists")
check(vg["readinessProbe"]["grpc"]["service"] == "vicx.v1.VideoPlanner", "videogen readiness")

job = get("Job", "vicx-eval")
n = job["spec"]["completions"]
check(job["spec"].get("completionMode") == "Indexed", "the evaluation is an Indexed Job")
script = job["spec"]["template"]["spec"]["containers"][0]["args"][0]
check('--shard "${JOB_COMPLETION_INDEX}/%d"' % n in script, "each index runs its shard of N = completions")
for f in re.findall(r"--([a-z0-9-]+)", script):
    check(f in eval_flags, f"vicx eval flag --{f} exists")
merge = get("Job", "vicx-eval-merge")["spec"]["template"]["spec"]["containers"][0]["args"]
check(merge[:2] == ["eval", "merge"], "the merge Job runs vicx eval merge")
for f in cli_flags(merge):
    check(f in merge_flags, f"vicx eval merge flag --{f} exists")
inputs = merge[merge.index("--inputs") + 1].split(",")
check(inputs == ["/results/shard-%d/runs.jsonl" % i for i in range(n)],
      "merge reads every shard's run log")

# systemd unit: every VICX_ variable is a flag; reload is SIGHUP.
with open(os.path.join(deploy, "systemd", "vicx-server.service")) as f:
    unit = f.read()
for name in re.findall(r"Environment=(VICX_[A-Z_]+)=", unit):
    check(env_flag(name) in server_flags, f"systemd {name} is a vicx-server flag")
check("ExecReload=/bin/kill -HUP $MAINPID" in unit, "systemd reload sends SIGHUP")

# Container: multi-stage, non-root, the default command's flags exist.
with open(os.path.join(deploy, "container", "Dockerfile")) as f:
    dockerfile = f.read()
check(len(re.findall(r"^FROM ", dockerfile, re.M)) >= 2, "the Dockerfile is multi-stage")
check(re.search(r"^USER (?!0|root)", dockerfile, re.M) is not None, "the image runs as non-root")
cmd = re.search(r"^CMD \[(.*?)\]", dockerfile, re.M | re.S).group(1)
for f in re.findall(r'"--([a-z0-9-]+)"', cmd):
    check(f in server_flags, f"Dockerfile CMD flag --{f} exists")

# The runtime stage's packages and everything they pull in (Depends and PreDepends, recursively).
runtime = re.search(r"^FROM debian:bookworm-slim AS runtime$(.*?)^COPY", dockerfile, re.M | re.S)
check(runtime is not None, "the Dockerfile has a bookworm-slim runtime stage")
install = re.search(r"apt-get install -y --no-install-recommends(.*?)(&&|$)",
                    runtime.group(1) if runtime else "", re.S)
packages = re.findall(r"[a-z0-9][a-z0-9.+-]+", install.group(1).replace("\\", " ")) if install else []
closure = set()
if packages:
    out = subprocess.run(["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests",
                          "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances",
                          *packages], capture_output=True, text=True)
    check(out.returncode == 0, "apt-cache knows every runtime package: " + out.stderr.strip()[:300])
    for line in out.stdout.splitlines():
        if line and not line.startswith(" "):
            closure.add(line.split(":")[0])
        m = re.match(r"\s+(?:Pre)?Depends: (?:<)?([^\s>:]+)", line)
        if m:
            closure.add(m.group(1))
# What the base image already holds (Essential packages and apt's own dependencies).
closure |= {"libc6", "libgcc-s1", "libstdc++6", "zlib1g", "libzstd1", "liblzma5", "libbz2-1.0",
            "libcrypt1", "libselinux1", "libpcre2-8-0", "libgmp10", "libudev1", "libsystemd0"}
# Each distinct library once, and one dpkg -S call for all of them (it is slow per call). Debian
# bookworm merges /lib into /usr/lib, so a path may be registered under either name.
libs = {}  # library path -> the binaries that load it
for binary in (server_bin, videogen_bin, vicx_bin):
    ldd = subprocess.run(["ldd", binary], capture_output=True, text=True).stdout
    for lib in re.findall(r"=> (/\S+)", ldd):
        if not re.search(r"/lib(a|ub|l|t)san\.so", lib):  # a sanitizer build: not in the image
            libs.setdefault(lib, []).append(os.path.basename(binary))
candidates = {lib: [lib, os.path.realpath(lib), lib.replace("/lib/", "/usr/lib/", 1)] for lib in libs}
owners = {}
out = subprocess.run(["dpkg", "-S", *sorted({c for cs in candidates.values() for c in cs})],
                     capture_output=True, text=True).stdout
for line in out.splitlines():
    if ": " in line and not line.startswith("diversion"):
        pkgs, path = line.split(": ", 1)
        owners[path.strip()] = pkgs.split(",")[0].split(":")[0].strip()
traced = 0
for lib, users in sorted(libs.items()):
    owner = next((owners[c] for c in candidates[lib] if c in owners), None)
    where = f"{lib} ({', '.join(users)})"
    check(owner is not None, f"{where} belongs to a Debian package")
    if owner is not None:
        traced += 1
        check(owner in closure,
              f"{where} comes from {owner}, which the container's runtime stage does not install")

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("deploy manifests: %d Kubernetes documents, systemd unit and Dockerfile checked; %d libraries "
      "traced to %d runtime packages (with dependencies)" % (len(docs), traced, len(closure)))
