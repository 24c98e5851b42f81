#!/usr/bin/env bash
# A bounded fuzzing run, the one CI does: builds the libFuzzer harnesses with clang and ASan + UBSan
# into build-fuzz/, then runs every harness (or the ones named) for its share of SECONDS of wall time,
# as many at once as there are cores. Each starts from the committed corpus (tests/fuzz/corpus/<harness>)
# plus seeds fuzz_make_corpus generates from the current protocol; what a run discovers goes to
# build-fuzz/fuzz-work/, never into the source tree.
#
# Usage: tests/fuzz/run.sh [SECONDS] [harness...]   (default 60 s; harness names as in corpus/, e.g. scene)
# With ERTVR_FUZZ_MERGE=1 the inputs that reached new code are merged into tests/fuzz/corpus/ (libFuzzer
# -merge=1 keeps only those that add coverage), to be committed: how the corpus grows.
# Any crash, leak, timeout, out-of-memory or sanitizer report fails the run; the input that caused it
# is kept in build-fuzz/fuzz-findings/<harness>/ and its report in build-fuzz/fuzz-work/<harness>.log.
# Replay one: build-fuzz/bin/fuzz_<harness> FILE
set -euo pipefail
source "$(dirname "$0")/../../deploy/common.sh"

total=${1:-60}
shift || true
ertvr_install_packages "${ERTVR_FUZZ_PACKAGES[@]}"
ERTVR_BUILD=${ERTVR_FUZZ_BUILD:-$ERTVR_ROOT/build-fuzz}
ERTVR_CMAKE_ARGS=(-DCMAKE_CXX_COMPILER=clang++ -DERTVR_FUZZ=ON -DERTVR_SANITIZE=address -DBUILD_TESTING=OFF)
mkdir -p "$ERTVR_BUILD"
ertvr_build fuzzers >"$ERTVR_BUILD/fuzz-build.log" 2>&1 || { cat "$ERTVR_BUILD/fuzz-build.log"; exit 1; }

bin=$ERTVR_BUILD/bin
corpus=$ERTVR_ROOT/tests/fuzz/corpus
work=$ERTVR_BUILD/fuzz-work
findings=$ERTVR_BUILD/fuzz-findings
rm -rf "$work" "$findings"
mkdir -p "$work" "$findings"
"$bin/fuzz_make_corpus" "$work/generated"

if [ $# -gt 0 ]; then
  harnesses=("$@")
else
  harnesses=()
  for exe in "$bin"/fuzz_*; do
    name=${exe##*/fuzz_}
    case $name in make_corpus | proto_message) ;; *) harnesses+=("$name") ;; esac
  done
fi
# Every message type the generator knows must have its harness (CMakeLists.txt lists them by hand).
for dir in "$work/generated"/proto_*; do
  [ -x "$bin/fuzz_${dir##*/}" ] || { echo "no harness fuzz_${dir##*/} for ${dir##*/}: add it to tests/fuzz/CMakeLists.txt" >&2; exit 1; }
done

jobs=$(nproc)
per=$(( total * jobs / ${#harnesses[@]} ))
[ "$per" -ge 1 ] || per=1
echo "fuzzing ${#harnesses[@]} harnesses, ${per} s each, ${jobs} at a time"

# halt_on_error and the default exit codes make any report a failure of that harness.
export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:print_stacktrace=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1

run_one() {
  local name=$1 seeds=() dict=()
  mkdir -p "$work/$name/new" "$findings/$name"
  [ -d "$corpus/$name" ] && seeds+=("$corpus/$name")
  [ -d "$work/generated/$name" ] && seeds+=("$work/generated/$name")
  # The format's keywords, so mutations spell field names as often as they flip bits.
  [ -f "$ERTVR_ROOT/tests/fuzz/$name.dict" ] && dict=(-dict="$ERTVR_ROOT/tests/fuzz/$name.dict")
  # -timeout: one input taking 10 s is a hang; -rss_limit_mb bounds what a forged size can allocate.
  if "$bin/fuzz_$name" -max_total_time="$per" -timeout=10 -rss_limit_mb=2048 -max_len=4096 \
      -print_final_stats=1 -artifact_prefix="$findings/$name/" "${dict[@]}" "$work/$name/new" "${seeds[@]}" \
      </dev/null >"$work/$name.log" 2>&1; then
    echo "$name: ok, $(grep -m1 -o 'number_of_executed_units: *[0-9]*' "$work/$name.log" | grep -o '[0-9]*$') executions"
    if [ "${ERTVR_FUZZ_MERGE:-0}" = 1 ]; then
      mkdir -p "$corpus/$name"
      "$bin/fuzz_$name" -merge=1 "$corpus/$name" "$work/$name/new" </dev/null >>"$work/$name.log" 2>&1
    fi
  else
    echo "$name: FAILED (report: $work/$name.log, input: $findings/$name/)"
    tail -n 40 "$work/$name.log"
    touch "$work/$name.failed"
  fi
}

for name in "${harnesses[@]}"; do
  if [ ! -x "$bin/fuzz_$name" ]; then
    echo "$name: no such harness ($bin/fuzz_$name)" >&2
    touch "$work/$name.failed"
    continue
  fi
  run_one "$name" &
  # At most $jobs harnesses at once.
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
done
wait
if compgen -G "$work/*.failed" >/dev/null; then
  echo "fuzzing: FINDINGS in $(cd "$work" && ls *.failed | sed 's/\.failed$//' | tr '\n' ' ')" >&2
  exit 1
fi
echo "fuzzing: no findings"
