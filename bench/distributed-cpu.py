#!/usr/bin/env python3
"""The CPU a distributed frame costs against the sequential renderer's, on one host.

For each scene (its camera made a ring of VIEWS orbit views) and each r, runs `ertvr render SCENE --renderers r --compositors 1` (global ERT, the
default ready schedule, the default blocks and tiles) and `ertvr render SCENE --sequential --threads 1`,
interleaved, ROUNDS times, over the scene's first VIEWS views, and reads from their stats files:
  - distributed: every renderer's and compositor's CPU time per frame (cpu_ms, which includes their
    ZeroMQ threads) and the launcher's wall time per frame;
  - sequential: the CPU time per frame of its single rendering thread (cpu_ms; wall_ms for a build
    that does not record it).
With --baseline ERTVR (an earlier build) the same distributed runs of that build go beside each of
this build's, in the same round against the same sequential frames, and the table gives both.
Writes distributed-cpu.{json,csv,md} into --out-dir (default bench/results/<UTC date>/distributed-cpu)
with the machine, date and commit: per scene and r the median over rounds and views of
CPU(all processes) / CPU(sequential), and of wall(distributed) / wall(sequential).

  bench/distributed-cpu.py [--ertvr build/bin/ertvr] [--scenes A.json B.json] [--renderers 2,4,8]
                           [--views 4] [--rounds 2] [--out-dir DIR] [--baseline OLD_ERTVR]
"""
import argparse, datetime, json, os, platform, statistics, subprocess, sys, tempfile
from report_common import write_csv, write_markdown

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(cmd):
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=root)


def ring_scene(path, views, work):
    """The scene with its camera turned into a ring of `views` orbit views at its first view's
    elevation (a scene of one view would give one sample per run), its volume file made absolute."""
    scene = json.load(open(path))
    volume = scene["volume"]
    if "file" in volume:
        volume["file"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), volume["file"]))
    camera = scene["camera"]
    elevation = camera.get("orbit", {}).get("elevation", 0)
    for key in ("orbit", "views", "look_at"):
        camera.pop(key, None)
    camera["ring"] = {"count": views, "elevation": elevation, "azimuth_start": 15}
    out = os.path.join(work, os.path.basename(path))
    json.dump(scene, open(out, "w"))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ertvr", default=os.path.join(root, "build/bin/ertvr"))
    ap.add_argument("--scenes", nargs="+")
    ap.add_argument("--renderers", default="2,4,8")
    ap.add_argument("--views", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out-dir")
    ap.add_argument("--baseline", help="an earlier build's ertvr, run beside this one")
    o = ap.parse_args()
    scenes = o.scenes or [os.path.join(root, "deploy/scenes/hydrogen.json")] + [
        os.path.join(root, "deploy/scenes", s) for s, data in (("ct-head.json", "data/ct-head/ct-head.nhdr"), ("chest-ct.json", "data/chest-ct/cxr.nii.gz"))
        if os.path.exists(os.path.join(root, data))]
    rs = [int(r) for r in o.renderers.split(",")]
    day = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
    out = o.out_dir or os.path.join(root, "bench/results", day, "distributed-cpu")
    os.makedirs(out, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as work:
        rings = {scene: ring_scene(scene, o.views, work) for scene in scenes}
        for rnd in range(o.rounds):
            for original in scenes:
                name = os.path.splitext(os.path.basename(original))[0]
                scene = rings[original]
                seq = os.path.join(work, "seq.json")
                run([o.ertvr, "render", scene, "--sequential", "--threads", "1", "--views", str(o.views),
                     "--out", os.path.join(work, "seq.png"), "--stats", seq])
                seq_frames = json.load(open(seq))["frames"]
                builds = [("current", o.ertvr)] + ([("baseline", o.baseline)] if o.baseline else [])
                for r in rs:
                    for build, binary in builds:
                        dist = os.path.join(work, "dist.json")
                        run([binary, "render", scene, "--renderers", str(r), "--compositors", "1", "--views", str(o.views),
                             "--out", os.path.join(work, "dist.png"), "--stats", dist])
                        stats = json.load(open(dist))
                        share = stats["cluster"]["volume_bytes"] / r
                        for f, s in zip(stats["frames"], seq_frames):
                            cpu_r = sum(x["cpu_ms"] for x in f["renderers"])
                            cpu_c = sum(x["cpu_ms"] for x in f["compositors"])
                            seq_ms = s.get("cpu_ms", s["wall_ms"])
                            rows.append({"build": build, "scene": name, "renderers": r, "round": rnd, "view": f["view"],
                                         "renderer_cpu_ms": cpu_r, "compositor_cpu_ms": cpu_c, "wall_ms": f["wall_ms"],
                                         "samples": f["samples"], "sequential_ms": seq_ms,
                                         "sequential_samples": s["samples"],
                                         "renderer_peak_rss_max_bytes": max(x["peak_rss_bytes"] for x in f["renderers"]),
                                         "renderer_share_bytes": share})
                            print(f"{build} {name} r={r} view {f['view']}: CPU {cpu_r:.0f} + {cpu_c:.0f} ms vs {seq_ms:.0f} ms"
                                  f" sequential ({(cpu_r + cpu_c) / seq_ms:.2f}x), wall {f['wall_ms']:.0f} ms", flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
    meta = {"machine": {"cpu": cpu, "cores": os.cpu_count(), "host": platform.node()}, "date": day, "commit": commit,
            "command": " ".join(sys.argv), "views": o.views, "rounds": o.rounds, "baseline": o.baseline}
    json.dump({"meta": meta, "rows": rows}, open(os.path.join(out, "distributed-cpu.json"), "w"), indent=1)
    write_csv(os.path.join(out, "distributed-cpu.csv"), rows)
    builds = ["current"] + (["baseline"] if o.baseline else [])
    md = [f"# Distributed CPU per frame against the sequential renderer\n",
          f"Machine: {cpu}, {os.cpu_count()} cores; date {day}; commit `{commit}`; `{meta['command']}`.",
          f"Medians over {o.rounds} rounds x {o.views} views. CPU = all renderers + the compositor (their ZeroMQ threads included);",
          "sequential = one rendering thread's CPU time per frame. c = 1, global ERT, ready schedule, default blocks and tiles.",
          "Memory: the largest renderer peak RSS against its share of the volume in the file's type (volume / r, ghost not",
          "included) and the issue's bound 1.1 share + 32 MiB."
          + (f" Baseline: `{o.baseline}`, run beside this build in every round." if o.baseline else "") + "\n",
          "| build | scene | r | renderers CPU ms | compositor CPU ms | sequential ms | CPU / sequential | wall ms | wall / sequential | N / N_s | RSS max MiB | share MiB | bound MiB |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        for r in rs:
            for build in builds:
                sel = [x for x in rows if x["scene"] == scene and x["renderers"] == r and x["build"] == build]
                med = lambda k: statistics.median(x[k] for x in sel)
                ratio = statistics.median((x["renderer_cpu_ms"] + x["compositor_cpu_ms"]) / x["sequential_ms"] for x in sel)
                wall = statistics.median(x["wall_ms"] / x["sequential_ms"] for x in sel)
                nn = statistics.median(x["samples"] / x["sequential_samples"] for x in sel)
                md.append(f"| {build} | {scene} | {r} | {med('renderer_cpu_ms'):.0f} | {med('compositor_cpu_ms'):.0f} | {med('sequential_ms'):.0f} |"
                          f" **{ratio:.2f}x** | {med('wall_ms'):.0f} | {wall:.2f}x | {nn:.4f} |"
                          f" {max(x['renderer_peak_rss_max_bytes'] for x in sel) / 2**20:.1f} | {sel[0]['renderer_share_bytes'] / 2**20:.1f} |"
                          f" {(1.1 * sel[0]['renderer_share_bytes'] + 32 * 2**20) / 2**20:.1f} |")
    write_markdown(os.path.join(out, "distributed-cpu.md"), md)


if __name__ == "__main__":
    main()
