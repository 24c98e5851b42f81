#!/usr/bin/env python3
"""The compositor's CPU and memory per frame as the blocks and tiles grow, this build beside an earlier one.

A tile's list M holds every block whose footprint overlaps it, so its length grows with the block count
v and shrinks with the tile count s; what the compositor pays per block of M (ordering, readiness, the
block-id map) is what this measures. For each (v, s) of --grid, runs
`ertvr render SCENE --renderers 2 --compositors 1 --blocks v --tiles s --schedule paper` with each build
in turn, ROUNDS times, and reads from the stats file the compositor's CPU per frame (cpu_ms, ZeroMQ
threads included), its peak RSS, the pieces it composited and the frame's wall time. The paper schedule
fixes the messages by the geometry (one request and one subimage per block and compositor), so both
builds do the same work. SCENE defaults to the scale test's noise volume (48^3, 256x256, macrocell 2:
next to no empty space, every block projects).

Writes compositor-blocks.{json,csv,md} into --out-dir (default bench/results/<UTC date>/compositor-blocks)
with the machine, date and commit.

  bench/compositor-blocks.py --ertvr build/bin/ertvr --baseline OLD/ertvr [--grid 8x8x8:8x8,24x24x24:8x8]
                             [--rounds 2] [--scene S.json] [--out-dir DIR]
"""
import argparse, json, os, statistics, subprocess, sys, tempfile
from report_common import machine_meta, write_csv, write_markdown

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

NOISE_SCENE = {
    "volume": {"generator": "noise", "size": 48, "feature": 6},
    "transfer_function": {"points": [
        {"value": 0.0, "color": [0, 0, 0], "opacity": 0.0},
        {"value": 0.15, "color": [0.2, 0.4, 1.0], "opacity": 0.0},
        {"value": 0.4, "color": [0.2, 0.9, 0.6], "opacity": 0.25},
        {"value": 1.0, "color": [1.0, 0.9, 0.8], "opacity": 0.9}]},
    "camera": {"projection": "orthographic", "orbit": {"azimuth": 30, "elevation": 20}},
    "image": {"width": 256, "height": 256},
    "render": {"ert_threshold": 0.99, "macrocell": 2, "effects": {"shading": False}},
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ertvr", default=os.path.join(root, "build/bin/ertvr"))
    ap.add_argument("--baseline", help="an earlier build's ertvr, run beside this one")
    ap.add_argument("--grid", default="8x8x8:8x8,16x16x16:8x8,24x24x24:8x8,24x24x24:32x32,24x24x24:128x128",
                    help="comma-separated BLOCKS:TILES pairs")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--scene")
    ap.add_argument("--out-dir")
    o = ap.parse_args()
    meta = machine_meta(root)
    out = o.out_dir or os.path.join(root, "bench/results", meta["date"], "compositor-blocks")
    os.makedirs(out, exist_ok=True)
    grid = [tuple(pair.split(":")) for pair in o.grid.split(",")]
    builds = [("current", o.ertvr)] + ([("baseline", o.baseline)] if o.baseline else [])
    rows = []
    with tempfile.TemporaryDirectory() as work:
        scene = o.scene or os.path.join(work, "noise.json")
        if not o.scene:
            json.dump(NOISE_SCENE, open(scene, "w"))
        for rnd in range(o.rounds):
            for blocks, tiles in grid:
                for build, binary in builds:
                    stats = os.path.join(work, "stats.json")
                    subprocess.run([binary, "render", scene, "--renderers", "2", "--compositors", "1", "--blocks", blocks,
                                    "--tiles", tiles, "--schedule", "paper", "--timeout", "600",
                                    "--out", os.path.join(work, "frame.exr"), "--stats", stats],
                                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=root)
                    f = json.load(open(stats))["frames"][0]
                    c = f["compositors"][0]
                    rows.append({"build": build, "blocks": blocks, "tiles": tiles, "round": rnd,
                                 "compositor_cpu_ms": c["cpu_ms"], "compositor_peak_rss_bytes": c["peak_rss_bytes"],
                                 "pieces": c["subimages_composited"], "wall_ms": f["wall_ms"],
                                 "renderer_cpu_ms": sum(r["cpu_ms"] for r in f["renderers"])})
                    print(f"{build} v={blocks} s={tiles}: compositor {c['cpu_ms']:.0f} ms, "
                          f"{c['peak_rss_bytes'] / 2**20:.0f} MiB, {c['subimages_composited']} pieces, "
                          f"wall {f['wall_ms']:.0f} ms", flush=True)
    meta.update({"command": " ".join(sys.argv), "rounds": o.rounds, "baseline": o.baseline, "scene": o.scene or NOISE_SCENE})
    json.dump({"meta": meta, "rows": rows}, open(os.path.join(out, "compositor-blocks.json"), "w"), indent=1)
    write_csv(os.path.join(out, "compositor-blocks.csv"), rows)
    m = meta["machine"]
    md = ["# The compositor's CPU and memory as blocks and tiles grow\n",
          f"Machine: {m['cpu']}, {m['cores']} cores; date {meta['date']}; commit `{meta['commit']}`; `{meta['command']}`.",
          f"r = 2, c = 1, paper schedule, global ERT; medians over {o.rounds} rounds, the builds alternating in each."
          + (f" Baseline: `{o.baseline}`." if o.baseline else "") + "\n",
          "| v | s | build | pieces | compositor CPU ms | compositor peak RSS MiB | renderers CPU ms | wall ms |",
          "|---|---|---|---|---|---|---|---|"]
    for blocks, tiles in grid:
        for build, _ in builds:
            sel = [x for x in rows if x["blocks"] == blocks and x["tiles"] == tiles and x["build"] == build]
            med = lambda k: statistics.median(x[k] for x in sel)
            md.append(f"| {blocks} | {tiles} | {build} | {sel[0]['pieces']} | **{med('compositor_cpu_ms'):.0f}** |"
                      f" {max(x['compositor_peak_rss_bytes'] for x in sel) / 2**20:.0f} | {med('renderer_cpu_ms'):.0f} |"
                      f" {med('wall_ms'):.0f} |")
    write_markdown(os.path.join(out, "compositor-blocks.md"), md)


if __name__ == "__main__":
    main()
