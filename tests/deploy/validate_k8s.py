#!/usr/bin/env python3
"""validate_k8s.py K8S_DIR BIN_DIR: checks deploy/k8s/ against the binaries and deploy/Dockerfile.

Usage: python3 tests/deploy/validate_k8s.py deploy/k8s build/bin

The manifests are read with validate_compose.py's small YAML reader (and PyYAML too when importable;
they must agree), so they keep to the same plain subset as the compose file. Checks, exiting 1 with a
message at the first problem:
  - kustomization.yaml lists every manifest of the folder (and nothing else) and makes every Secret a
    pod mounts, from files under keys/ (what `ertvr keygen` writes);
  - every container's image is ertvr-service or ertvr (any registry prefix and tag), the Dockerfile
    target (service, launcher) that holds the executable it runs; command and args are accepted by that
    executable's --help as in the compose file (options, values, positionals, subcommands);
  - every env name is an (Env:NAME) of that executable's --help and its value fits the option's type;
  - every absolute path in the command or an env value is in a volume mount of the container (a
    Secret's mount: the file is one of the Secret's keys) or a file the image holds (Dockerfile COPY);
    every mount names a volume of the pod, and every Secret or claim a volume names exists here;
  - every renderer and compositor runs in a StatefulSet whose serviceName is a headless Service
    (clusterIP: None) selecting its pods, on the port it binds on all interfaces (ERTVR_BIND), which is
    also its containerPort and its readinessProbe's tcpSocket port; pods run as a non-root user;
  - the launcher is a Job that never restarts (restartPolicy Never), with a deadline
    (activeDeadlineSeconds) and --timeout, and its cluster file's dns://NAME:PORT entries name the
    headless Services of the right StatefulSets and ports.
"""

import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validate_compose import (  # noqa: E402
    SERVICE_EXES, Binaries, Dockerfile, Problem, bind_port, check_value, inside, load_yaml, ok, parse_command)

# The image names of deploy/docker-compose.yml and the Dockerfile targets they are built from.
IMAGE_TARGETS = {"ertvr-service": "service", "ertvr": "launcher"}


def documents(path):
    """The YAML documents of a file, split at '---' lines, each parsed."""
    text = open(path).read()
    parts = re.split(r"^---[ \t]*$", text, flags=re.M)
    out = []
    for n, part in enumerate(parts):
        if not part.strip() or all(not line.strip() or line.lstrip().startswith("#") for line in part.splitlines()):
            continue
        doc = load_yaml(part, f"{os.path.basename(path)} (document {n + 1})")
        if not isinstance(doc, dict) or "kind" not in doc or "apiVersion" not in doc:
            raise Problem(f"{path}: document {n + 1} has no kind or apiVersion")
        out.append(doc)
    return out


def image_target(image, where):
    name = re.sub(r":[\w.-]+$", "", str(image)).rsplit("/", 1)[-1]
    if name not in IMAGE_TARGETS:
        raise Problem(f"{where}: image '{image}' is not one of {', '.join(IMAGE_TARGETS)} (deploy/Dockerfile's targets)")
    return IMAGE_TARGETS[name]


def env_values(container, where):
    out = {}
    for item in container.get("env") or []:
        if "value" not in item:
            raise Problem(f"{where}: env '{item.get('name')}' needs a literal value (the check reads it)")
        out[str(item["name"])] = str(item["value"])
    return out


def check_container(container, pod, where, binaries, dockerfile, secrets, claims):
    target = image_target(container.get("image"), where)
    command = [str(c) for c in (container.get("command") or []) + (container.get("args") or [])]
    exe, cli, options, positionals, paths = parse_command(binaries, command, f"{where}: command")
    if exe not in dockerfile.programs(target):
        raise Problem(f"{where}: runs {exe}, which image target '{target}' does not hold")
    env = env_values(container, where)
    for key, value in env.items():
        if key not in cli.env:
            raise Problem(f"{where}: env '{key}' is not a variable {exe} reads (its --help names: "
                          f"{', '.join(sorted(cli.env)) or 'none'})")
        if cli.env[key]:
            check_value(cli.env[key], value, f"{where}: {key}")
        if value.startswith("/"):
            paths.append((key, value))
    if env:
        ok(f"{where}: env {', '.join(sorted(env))}: all read by {exe}")

    volumes = {v.get("name"): v for v in pod.get("volumes") or []}
    mounts = []
    for m in container.get("volumeMounts") or []:
        volume = volumes.get(m.get("name"))
        if volume is None:
            raise Problem(f"{where}: volumeMount '{m.get('name')}' names no volume of the pod")
        mounts.append((str(m["mountPath"]).rstrip("/"), volume, bool(m.get("readOnly"))))
    used = set()
    for entry in paths:
        what, path = entry if isinstance(entry, tuple) else ("argument", entry)
        mount = max((m for m in mounts if inside(path, m[0])), key=lambda m: len(m[0]), default=None)
        if mount:
            target_dir, volume, read_only = mount
            used.add(target_dir)
            if "secret" in volume:
                name = volume["secret"].get("secretName")
                key = os.path.relpath(path, target_dir)
                if key not in secrets.get(name, ()):
                    raise Problem(f"{where}: {path} ({what}) would be key '{key}' of Secret '{name}', which has "
                                  f"{sorted(secrets.get(name, ())) or 'no keys here'}")
            if what in ("--out", "--stats") and read_only:
                raise Problem(f"{where}: {what} {path} is on the read-only mount {target_dir}")
            continue
        image_file = dockerfile.source_of(path, target)
        if image_file and os.path.exists(image_file):
            continue
        raise Problem(f"{where}: {path} ({what}) is in no volume mount and no file the image '{target}' holds")
    for target_dir, volume, _ in mounts:
        if target_dir not in used:
            raise Problem(f"{where}: the mount at {target_dir} is used by no path of the command or env")
        claim = (volume.get("persistentVolumeClaim") or {}).get("claimName")
        if claim is not None and claim not in claims:
            raise Problem(f"{where}: volume '{volume['name']}' claims '{claim}', which no manifest here declares")
    if paths:
        ok(f"{where}: paths {', '.join(p[1] if isinstance(p, tuple) else p for p in paths)}: each in a mount or the image")

    security = pod.get("securityContext") or {}
    if not security.get("runAsNonRoot") or security.get("runAsUser") in (None, 0):
        raise Problem(f"{where}: the pod must set runAsNonRoot and a non-zero runAsUser")
    return exe, options, env


def validate(k8s_dir, bin_dir):
    kustomization = load_yaml(open(os.path.join(k8s_dir, "kustomization.yaml")).read(), "kustomization.yaml")
    manifests = sorted(f for f in os.listdir(k8s_dir) if f.endswith((".yaml", ".yml")) and f != "kustomization.yaml")
    resources = kustomization.get("resources") or []
    if sorted(resources) != manifests:
        raise Problem(f"kustomization.yaml: resources {sorted(resources)} are not the folder's manifests {manifests}")
    secrets = {}
    for gen in kustomization.get("secretGenerator") or []:
        files = [str(f) for f in gen.get("files") or []]
        if not files or any(not f.startswith("keys/") or "=" in f for f in files):
            raise Problem(f"kustomization.yaml: Secret '{gen.get('name')}' must be made from files under keys/")
        secrets[gen["name"]] = {os.path.basename(f) for f in files}
    ok(f"kustomization.yaml: resources {', '.join(resources)}; Secrets "
       + ", ".join(f"{n} ({', '.join(sorted(k))})" for n, k in sorted(secrets.items())))

    docs = []
    for f in manifests:
        docs += [(f, d) for d in documents(os.path.join(k8s_dir, f))]
    kinds = {}
    for f, d in docs:
        kinds.setdefault(d["kind"], []).append(d)
    claims = {d["metadata"]["name"] for d in kinds.get("PersistentVolumeClaim", [])}
    services = {d["metadata"]["name"]: d for d in kinds.get("Service", [])}
    for _, d in docs:
        if d["kind"] not in ("Service", "StatefulSet", "Job", "PersistentVolumeClaim"):
            raise Problem(f"{d['metadata']['name']}: kind {d['kind']} is not one this check knows")

    dockerfile = Dockerfile(os.path.join(os.path.dirname(os.path.abspath(k8s_dir)), "Dockerfile"),
                            os.path.dirname(os.path.dirname(os.path.abspath(k8s_dir))))
    for target in sorted(set(IMAGE_TARGETS.values())):
        dockerfile.check(os.path.dirname(dockerfile.path), target)
    binaries = Binaries(bin_dir)

    def pod_volumes_exist(pod, where):
        for v in pod.get("volumes") or []:
            name = (v.get("secret") or {}).get("secretName")
            if name is not None and name not in secrets:
                raise Problem(f"{where}: volume '{v['name']}' mounts Secret '{name}', which kustomization.yaml does not make")

    served = {}  # headless Service name -> (exe, port)
    for sts in kinds.get("StatefulSet", []):
        name = sts["metadata"]["name"]
        where = f"StatefulSet '{name}'"
        spec = sts["spec"]
        pod = spec["template"]["spec"]
        labels = spec["template"]["metadata"].get("labels") or {}
        if (spec.get("selector") or {}).get("matchLabels") != labels:
            raise Problem(f"{where}: selector.matchLabels {spec.get('selector')} differ from the pod labels {labels}")
        if not isinstance(spec.get("replicas"), int) or spec["replicas"] < 1:
            raise Problem(f"{where}: replicas must be a positive integer")
        pod_volumes_exist(pod, where)
        if len(pod.get("containers") or []) != 1:
            raise Problem(f"{where}: expected one container per pod")
        container = pod["containers"][0]
        cwhere = f"{where}: container '{container.get('name')}'"
        exe, options, env = check_container(container, pod, cwhere, binaries, dockerfile, secrets, claims)
        if exe not in SERVICE_EXES:
            raise Problem(f"{cwhere}: a StatefulSet runs a service ({' or '.join(SERVICE_EXES)}), not {exe}")
        bind = options.get("--bind", env.get("ERTVR_BIND"))
        if not bind:
            raise Problem(f"{cwhere}: {exe} needs ERTVR_BIND (or --bind) with a fixed port")
        port = bind_port(bind, cwhere)
        container_ports = [p.get("containerPort") for p in container.get("ports") or []]
        if container_ports != [port]:
            raise Problem(f"{cwhere}: containerPort {container_ports}, but binds port {port}")
        probe = ((container.get("readinessProbe") or {}).get("tcpSocket") or {}).get("port")
        if probe != port:
            raise Problem(f"{cwhere}: needs a readinessProbe tcpSocket on port {port} (only ready pods are in DNS), has {probe}")
        svc = services.get(spec.get("serviceName"))
        if svc is None:
            raise Problem(f"{where}: serviceName '{spec.get('serviceName')}' is no Service here")
        sspec = svc["spec"]
        if sspec.get("clusterIP") != "None":
            raise Problem(f"Service '{svc['metadata']['name']}': must be headless (clusterIP: None): a virtual IP "
                          "would hide the pods behind one address")
        if sspec.get("selector") != labels:
            raise Problem(f"Service '{svc['metadata']['name']}': selector {sspec.get('selector')} is not {where}'s pod labels {labels}")
        sports = [p.get("port") for p in sspec.get("ports") or []]
        if sports != [port] or any(p.get("targetPort", port) != port for p in sspec["ports"]):
            raise Problem(f"Service '{svc['metadata']['name']}': ports {sspec.get('ports')}, but {exe} binds {port}")
        served[svc["metadata"]["name"]] = (exe, port)
        ok(f"{where}: {spec['replicas']} x {exe} on port {port}, ready on it, behind headless Service "
           f"'{svc['metadata']['name']}'")

    jobs = kinds.get("Job", [])
    if not jobs:
        raise Problem("no Job runs the launcher")
    for job in jobs:
        where = f"Job '{job['metadata']['name']}'"
        spec = job["spec"]
        pod = spec["template"]["spec"]
        if pod.get("restartPolicy") != "Never":
            raise Problem(f"{where}: restartPolicy must be Never (a render is one shot)")
        if not isinstance(spec.get("activeDeadlineSeconds"), int):
            raise Problem(f"{where}: needs activeDeadlineSeconds (every wait bounded)")
        pod_volumes_exist(pod, where)
        for container in pod.get("containers") or []:
            cwhere = f"{where}: container '{container.get('name')}'"
            exe, options, env = check_container(container, pod, cwhere, binaries, dockerfile, secrets, claims)
            if exe != "ertvr" or "--timeout" not in options:
                raise Problem(f"{cwhere}: the Job runs the launcher (ertvr render) with --timeout")
            cluster = options.get("--cluster")
            local = dockerfile.source_of(cluster, image_target(container["image"], cwhere)) if cluster else None
            if not local:
                raise Problem(f"{cwhere}: --cluster must name a cluster file of the image, to be checked")
            entries = json.load(open(local))
            for key, kind in (("renderers", "ertvr-render"), ("compositors", "ertvr-composite")):
                for endpoint in entries.get(key) or []:
                    m = re.fullmatch(r"dns://([^:/.]+)(?:\.[^:/]*)?:([0-9]+)", str(endpoint))
                    if not m:
                        raise Problem(f"{local}: {endpoint}: expected dns://SERVICE:PORT (a headless Service)")
                    if served.get(m.group(1)) != (kind, int(m.group(2))):
                        raise Problem(f"{local}: {endpoint}: no headless Service '{m.group(1)}' of {kind} pods on "
                                      f"port {m.group(2)} (have {served})")
            ok(f"{cwhere}: cluster file {os.path.relpath(local)}: {entries['renderers']}, {entries['compositors']} "
               "match the headless Services")
    for exe in SERVICE_EXES:
        if exe not in (e for e, _ in served.values()):
            raise Problem(f"no StatefulSet runs {exe}")


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    try:
        validate(argv[1], argv[2])
    except (Problem, OSError, KeyError, TypeError, ValueError) as e:
        print(f"FAIL: {type(e).__name__ + ': ' if not isinstance(e, Problem) else ''}{e}")
        return 1
    print(f"PASS: {argv[1]} is consistent with the binaries in {argv[2]} and deploy/Dockerfile")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
