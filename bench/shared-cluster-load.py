#!/usr/bin/env python3
"""Load on one shared cluster: several launchers, in turn and at once, on the same services.

Starts 3 ertvr-render and 2 ertvr-composite by hand (as an operator or compose would), then runs
CLIENTS launchers (`ertvr render --cluster`) of FRAMES frames each, first one after the other, then all
at once (each with --wait, so they take the cluster in turn). Samples every service's RSS (VmRSS) every
0.2 s. Checks that every launcher exits 0 with all its frames and no error in its output, and that the
services are still up at the end; reports each service's RSS from the moment the first launcher has
rendered frame 20 to the end, as max / value at that moment (flat within 5 % is the goal).
Writes shared-cluster-load.{json,csv,md} into --out-dir (default
bench/results/<UTC date>/shared-cluster-load) with the machine, date and commit.

  bench/shared-cluster-load.py [--ertvr build/bin/ertvr] [--clients 4] [--frames 200] [--out-dir DIR]
"""
import argparse, datetime, json, os, subprocess, sys, tempfile, threading, time

from report_common import machine_meta, write_markdown

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# A small scene, so that 2 x CLIENTS x FRAMES frames take minutes, not hours, on 2 cores.
SCENE = {"volume": {"generator": "hydrogen", "size": 64, "extent": 20},
         "transfer_function": {"points": [{"value": 0.0, "color": [0, 0, 0], "opacity": 0.0},
                                          {"value": 0.15, "color": [0.2, 0.4, 1.0], "opacity": 0.0},
                                          {"value": 0.4, "color": [0.2, 0.9, 0.6], "opacity": 0.25},
                                          {"value": 1.0, "color": [1.0, 0.9, 0.8], "opacity": 0.9}]},
         "image": {"width": 128, "height": 128},
         "render": {"ert_threshold": 0.99, "macrocell": 4}}


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ertvr", default=os.path.join(root, "build/bin/ertvr"))
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--out-dir")
    o = ap.parse_args()
    meta = machine_meta(root)
    out = o.out_dir or os.path.join(root, "bench/results", meta["date"], "shared-cluster-load")
    os.makedirs(out, exist_ok=True)
    bin_dir = os.path.dirname(os.path.abspath(o.ertvr))
    work = tempfile.mkdtemp(prefix="ertvr-load-")
    services = []
    for name in ["ertvr-composite"] * 2 + ["ertvr-render"] * 3:
        p = subprocess.Popen([os.path.join(bin_dir, name), "--bind", "tcp://127.0.0.1:*", "--idle-timeout", "600",
                              "--log-level", "warn"], stdout=subprocess.PIPE, stderr=open(os.path.join(work, f"{name}-{len(services)}.log"), "w"),
                             text=True)
        line = p.stdout.readline()
        if not line.startswith("ENDPOINT "):
            sys.exit(f"{name} did not announce its endpoint: {line!r}")
        services.append((name, p, line.split()[1]))
    cluster = os.path.join(work, "cluster.json")
    json.dump({"compositors": [e for n, _, e in services if n == "ertvr-composite"],
               "renderers": [e for n, _, e in services if n == "ertvr-render"]}, open(cluster, "w"))
    scene = dict(SCENE, camera={"ring": {"count": o.frames}})
    scene_path = os.path.join(work, "scene.json")
    json.dump(scene, open(scene_path, "w"))

    samples, stop = [], threading.Event()
    def sample():
        while not stop.is_set():
            samples.append((time.time(), [rss_kib(p.pid) for _, p, _ in services]))
            time.sleep(0.2)
    sampler = threading.Thread(target=sample)
    sampler.start()
    frame20_at = [None]

    def launch(tag, extra):
        log = open(os.path.join(work, f"{tag}.log"), "w")
        p = subprocess.Popen([o.ertvr, "render", scene_path, "--cluster", cluster, "--blocks", "4x4x4", "--tiles", "8x8",
                              "--timeout", "60", "--out", os.path.join(work, f"{tag}.png"),
                              "--stats", os.path.join(work, f"{tag}.stats.json")] + extra,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        lines = []
        for line in p.stdout:
            lines.append(line)
            log.write(line)
            if frame20_at[0] is None and line.startswith("view 19:"):
                frame20_at[0] = time.time()
        p.wait()
        return p.returncode, lines

    results = []
    def client(phase, i, extra):
        start = time.time()
        rc, lines = launch(f"{phase}-{i}", extra)
        stats_file = os.path.join(work, f"{phase}-{i}.stats.json")
        frames = len(json.load(open(stats_file))["frames"]) if rc == 0 and os.path.exists(stats_file) else 0
        errors = [l.strip() for l in lines if "error" in l.lower()]
        results.append({"phase": phase, "client": i, "exit": rc, "frames": frames, "errors": len(errors),
                        "first_error": errors[0] if errors else "", "seconds": round(time.time() - start, 2)})
        print(f"{phase} client {i}: exit {rc}, {frames} frames, {len(errors)} errors, {time.time() - start:.1f} s", flush=True)

    for i in range(o.clients):
        client("in-turn", i, [])
    threads = [threading.Thread(target=client, args=("at-once", i, ["--wait", "600"])) for i in range(o.clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stop.set()
    sampler.join()
    alive = [p.poll() is None for _, p, _ in services]
    # A last launcher ends the services.
    rc, _ = launch("shutdown", ["--shutdown-services", "--views", "1"])
    exits = [p.wait(timeout=30) for _, p, _ in services]

    rss = []
    for k, (name, p, endpoint) in enumerate(services):
        after = [s[1][k] for s in samples if frame20_at[0] and s[0] >= frame20_at[0] and s[1][k]]
        rss.append({"service": f"{name} {k}", "rss_at_frame20_kib": after[0] if after else None,
                    "rss_max_after_kib": max(after) if after else None, "rss_min_after_kib": min(after) if after else None,
                    "max_over_frame20": round(max(after) / after[0], 4) if after else None,
                    "alive_after_clients": alive[k], "exit_after_shutdown": exits[k]})
    ok = all(r["exit"] == 0 and r["frames"] == o.frames and r["errors"] == 0 for r in results) and all(alive) and rc == 0
    meta.update({"command": " ".join(sys.argv), "clients": o.clients, "frames": o.frames, "scene": scene,
                 "cluster": "3 renderers, 2 compositors, blocks 4x4x4, tiles 8x8", "all_ok": ok})
    json.dump({"meta": meta, "clients": results, "rss": rss}, open(os.path.join(out, "shared-cluster-load.json"), "w"), indent=1)
    with open(os.path.join(out, "shared-cluster-load.csv"), "w") as csv:
        csv.write("service,rss_at_frame20_kib,rss_max_after_kib,rss_min_after_kib,max_over_frame20\n")
        for r in rss:
            csv.write(f"{r['service']},{r['rss_at_frame20_kib']},{r['rss_max_after_kib']},{r['rss_min_after_kib']},{r['max_over_frame20']}\n")
    md = [f"# {o.clients} launchers x {o.frames} frames on one shared cluster, in turn and at once\n",
          f"Machine: {meta['machine']['cpu']}, {meta['machine']['cores']} cores; date {meta['date']}; commit `{meta['commit']}`;",
          f"`{meta['command']}`. Cluster: {meta['cluster']}; scene: hydrogen 64^3 to 128x128, ring of {o.frames} views.",
          f"All launchers exited 0 with every frame and no error, services up afterwards: **{'yes' if ok else 'NO'}**.\n",
          "| phase | client | exit | frames | errors | seconds |", "|---|---|---|---|---|---|"]
    md += [f"| {r['phase']} | {r['client']} | {r['exit']} | {r['frames']} | {r['errors']} | {r['seconds']} |" for r in results]
    md += ["", "RSS of each service from the moment the first launcher rendered frame 20 to the end of the last client:", "",
           "| service | RSS at frame 20 (KiB) | max after (KiB) | min after (KiB) | max / at frame 20 |", "|---|---|---|---|---|"]
    md += [f"| {r['service']} | {r['rss_at_frame20_kib']} | {r['rss_max_after_kib']} | {r['rss_min_after_kib']} | {r['max_over_frame20']} |" for r in rss]
    write_markdown(os.path.join(out, "shared-cluster-load.md"), md)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
