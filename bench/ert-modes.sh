#!/usr/bin/env bash
# Global ERT (with and without --prefetch) vs local vs no ERT with the distributed pipeline, side
# by side in one run:
#   bench/ert-modes.sh SCENE [ertvr render options...]   (e.g. --renderers 3 --blocks 4x4x4 --tiles 16x16)
# Writes bench/results/<date>/ert-modes-<scene>.{json,md}: per mode the mean over the scene's views of
# N / N_sequential, the launcher's wall time per frame, and each renderer's peak RSS against volume / r.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
scene=$1
shift
name=$(basename "$scene" .json)
day=$(date -u +%Y-%m-%d)
out=$root/bench/results/$day
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$out"
for mode in global global-prefetch local none; do
  extra=()
  [ "$mode" = global ] && extra=(--compare-sequential)  # N_sequential per view, once
  [ "$mode" = global-prefetch ] && extra=(--prefetch)
  "$root/build/bin/ertvr" render "$scene" --ert "${mode%-prefetch}" "${extra[@]}" "$@" \
    --out "$work/$mode.png" --stats "$work/$mode.json" > "$work/$mode.log"
done
python3 - "$work" "$out/ert-modes-$name" "$scene" "$*" <<'PY'
import json, os, platform, statistics, sys, datetime
work, stem, scene, args = sys.argv[1:5]
runs = {m: json.load(open(os.path.join(work, m + ".json"))) for m in ("global", "global-prefetch", "local", "none")}
seq = [f["sequential"]["samples"] for f in runs["global"]["frames"]]
cluster = runs["global"]["cluster"]
volume_bytes = cluster["volume_bytes"]
r = cluster["renderers"]
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "unknown")
result = {"scene": scene, "options": args, "date": datetime.date.today().isoformat(),
          "machine": {"cpu": cpu, "cores": os.cpu_count(), "kernel": platform.release()},
          "views": len(seq), "renderers": r, "compositors": cluster["compositors"],
          "blocks": cluster["blocks"], "tiles": cluster["tiles"], "volume_bytes": volume_bytes,
          "sequential_samples_mean": statistics.mean(seq), "modes": {}}
for mode, run in runs.items():
    frames = run["frames"]
    ratios = [f["samples"] / s for f, s in zip(frames, seq)]
    rss = {}
    for f in frames:
        for e in f["renderers"]:
            rss[e["rank"]] = max(rss.get(e["rank"], 0), e["peak_rss_bytes"])
    result["modes"][mode] = {
        "samples_mean": statistics.mean(f["samples"] for f in frames),
        "ratio_to_sequential_mean": statistics.mean(ratios), "ratio_to_sequential_max": max(ratios),
        "wall_ms_mean": statistics.mean(f["wall_ms"] for f in frames),
        "wall_ms_median": statistics.median(f["wall_ms"] for f in frames),
        "blocks_culled_mean": statistics.mean(f["blocks_culled"] for f in frames),
        "renderer_peak_rss_bytes": [rss[k] for k in sorted(rss)]}
json.dump(result, open(stem + ".json", "w"), indent=2)
with open(stem + ".md", "w") as md:
    md.write(f"# ERT modes on {os.path.basename(scene)}\n\n")
    md.write(f"{result['date']}, {cpu}, {os.cpu_count()} cores. r = {r}, c = {result['compositors']}, "
             f"v = {'x'.join(map(str, result['blocks']))}, s = {'x'.join(map(str, result['tiles']))}, "
             f"{len(seq)} views; options: `{args}`. Sequential N (mean over views): {result['sequential_samples_mean']/1e6:.2f} M.\n\n")
    md.write("| ERT | N mean (M) | N / N_s mean | N / N_s max | wall ms/frame (mean) | blocks culled/frame |\n|---|---|---|---|---|---|\n")
    for mode, m in result["modes"].items():
        md.write(f"| {mode} | {m['samples_mean']/1e6:.2f} | {m['ratio_to_sequential_mean']:.3f} | {m['ratio_to_sequential_max']:.3f} | "
                 f"{m['wall_ms_mean']:.1f} | {m['blocks_culled_mean']:.1f} |\n")
    per = volume_bytes / r
    md.write(f"\nPeak RSS per renderer (global run): " + ", ".join(f"{b/2**20:.1f} MiB" for b in result["modes"]["global"]["renderer_peak_rss_bytes"]) +
             f"; volume / r = {per/2**20:.1f} MiB (float32 voxels); bar 1.1 x volume / r + 32 MiB = {(1.1*per+32*2**20)/2**20:.1f} MiB.\n")
print(open(stem + ".md").read())
PY
