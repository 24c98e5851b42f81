#!/usr/bin/env bash
# The kernel now beside the kernel of an earlier commit, in one run, interleaved: builds that
# commit's `ertvr` once into build-base/<commit>/ (sources from git archive, nothing checked out),
# with today's bench-kernel harness (services/ertvr/lab/bench_kernel_command.cpp and the
# bench_statistics.hpp it includes; an earlier tree has them in services/ertvr/) in place of its own,
# so that both sides measure the same way (CPU time per frame) and only the kernel differs; then runs `ertvr bench-kernel` of the earlier and of the current build alternately, ROUNDS times,
# and writes bench/results/<date>/kernel-vs-base/ (each run's kernel.{json,csv,md}, and
# kernel-vs-base.{csv,md}: per scene and shading the median over rounds of each build's median
# frame time, the throughput ratio, and whether both counted the same samples).
#   bench/kernel-vs-base.sh [--base REV] [--rounds R] [--threads T] [--out-dir DIR] [SCENES...]
# Default: --base aca06cf (the kernel at the start of issue 14), 3 rounds, 1 thread, the hydrogen
# scene and, when fetched (deploy/fetch-datasets.sh), the CT head and the chest CT.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
base=aca06cf rounds=3 threads=1 out=""
scenes=()
while [ $# -gt 0 ]; do
  case $1 in
    --base) base=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --out-dir) out=$2; shift 2 ;;
    -*) echo "kernel-vs-base: unknown option $1" >&2; exit 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
if [ ${#scenes[@]} -eq 0 ]; then
  scenes=("$root/deploy/scenes/hydrogen.json")
  [ -f "$root/data/ct-head/ct-head.nhdr" ] && scenes+=("$root/deploy/scenes/ct-head.json")
  [ -f "$root/data/chest-ct/cxr.nii.gz" ] && scenes+=("$root/deploy/scenes/chest-ct.json")
fi
commit=$(git -C "$root" rev-parse --short "$base")
out=${out:-$root/bench/results/$(date -u +%Y-%m-%d)/kernel-vs-base}
mkdir -p "$out"

source "$root/deploy/common.sh"
ertvr_install_packages
ertvr_build ertvr
src=$root/build-base/$commit/src
if [ ! -f "$src/CMakeLists.txt" ]; then
  rm -rf "$src" && mkdir -p "$src"
  git -C "$root" archive "$commit" | tar -x -C "$src"
fi
# Where the earlier tree keeps the harness: services/ertvr/lab/ since ertvr-lab, services/ertvr/ before.
old_lab=services/ertvr/lab
[ -d "$src/$old_lab" ] || old_lab=services/ertvr
for file in bench_kernel_command.cpp bench_statistics.hpp; do
  cmp -s "$root/services/ertvr/lab/$file" "$src/$old_lab/$file" || cp "$root/services/ertvr/lab/$file" "$src/$old_lab/$file"
done
# Before ertvr-lab, the harnesses' declarations were in commands.hpp.
[ -f "$src/$old_lab/lab_commands.hpp" ] || echo '#include "commands.hpp"' > "$src/$old_lab/lab_commands.hpp"
cmake -S "$src" -B "$root/build-base/$commit/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF >/dev/null
cmake --build "$root/build-base/$commit/build" --parallel "$(nproc)" --target ertvr
old=$root/build-base/$commit/build/bin/ertvr new=$ERTVR_BUILD/bin/ertvr

for ((i = 1; i <= rounds; i++)); do
  for side in old new; do
    echo "round $i/$rounds: $side"
    # The earlier build writes its own commit into its JSON; the side is in the folder name.
    (cd "$root" && "${!side}" bench-kernel "${scenes[@]}" --threads "$threads" --out-dir "$out/$side-$i")
  done
done

python3 - "$out" "$rounds" "$commit" "$(git -C "$root" rev-parse --short HEAD)" "$*" <<'PY'
import json, os, statistics, sys
out, rounds, base, head, args = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
runs = {side: [json.load(open(os.path.join(out, f"{side}-{i}", "kernel.json"))) for i in range(1, rounds + 1)]
        for side in ("old", "new")}
rows = {}
for side, docs in runs.items():
    for doc in docs:
        for r in doc["results"]:
            key = (r["scene"], "on" if r["shading"] else "off")
            rows.setdefault(key, {"old": [], "new": []})[side].append(r)
machine = runs["new"][0]["machine"]
lines = ["scene,shading,old_median_ms,new_median_ms,speedup,old_samples,new_samples,new_msamples_per_s"]
md = [f"# Kernel: commit {base} beside {head}, interleaved\n",
      f"Machine: {machine.get('cpu', '?')}, {machine.get('hardware_threads', '?')} hardware threads; date {machine.get('date', '?')}; "
      f"{runs['new'][0]['threads']} rendering thread(s); {rounds} rounds, each the earlier build then the current one; "
      f"per round the median CPU time of {runs['new'][0]['frames']} frames after a warm-up (view 0). Command: `bench/kernel-vs-base.sh {args}`.\n",
      "| scene | shading | earlier CPU ms | now CPU ms | speedup | N earlier | N now | M samples/s/thread now |",
      "|---|---|---|---|---|---|---|---|"]
for (scene, shading), sides in rows.items():
    old = statistics.median(r["median_cpu_ms"] for r in sides["old"])
    new = statistics.median(r["median_cpu_ms"] for r in sides["new"])
    n_old, n_new = sides["old"][0]["samples"], sides["new"][0]["samples"]
    rate = n_new / (new / 1000) / 1e6 / runs["new"][0]["threads"]
    lines.append(f"{scene},{shading},{old:.2f},{new:.2f},{old / new:.3f},{n_old},{n_new},{rate:.2f}")
    md.append(f"| {scene} | {shading} | {old:.1f} | {new:.1f} | **{old / new:.2f}x** | {n_old} | {n_new} | {rate:.1f} |")
open(os.path.join(out, "kernel-vs-base.csv"), "w").write("\n".join(lines) + "\n")
open(os.path.join(out, "kernel-vs-base.md"), "w").write("\n".join(md) + "\n")
print("\n".join(md))
PY
