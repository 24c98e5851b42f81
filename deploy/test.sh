#!/usr/bin/env bash
# The README's test command: installs what is missing, builds from scratch if needed, runs every
# test through ctest. Extra arguments go to ctest (for example -R stability or -L multihost).
#
# deploy/test.sh --sanitize [address|thread] [ctest arguments...] builds into build-asan/ (ASan +
# UBSan, the default) or build-tsan/ (TSan) and runs the same tests there; the services the tests
# start come from that tree, so they run sanitized too. Every sanitizer report of every process goes
# to a log file, and any report fails the run (after ctest, whatever the tests made of it).
set -euo pipefail
source "$(dirname "$0")/common.sh"

sanitize=""
if [ "${1:-}" = "--sanitize" ]; then
  shift
  sanitize=address
  case "${1:-}" in
    address | thread) sanitize=$1; shift ;;
  esac
fi

ertvr_install_packages
# The browser test skips itself (exit 77) where Chromium cannot be had, so its install may fail.
ertvr_install_packages "${ERTVR_TEST_PACKAGES[@]}" || echo "deploy/test.sh: could not install ${ERTVR_TEST_PACKAGES[*]}; the browser test will be skipped"
if [ -z "$sanitize" ]; then
  ertvr_build
  exec ctest --test-dir "$ERTVR_BUILD" --output-on-failure --parallel "$(nproc)" "$@"
fi

if [ "$sanitize" = address ]; then
  ERTVR_BUILD=$ERTVR_ROOT/build-asan
else
  ERTVR_BUILD=$ERTVR_ROOT/build-tsan
fi
ERTVR_CMAKE_ARGS=(-DERTVR_SANITIZE="$sanitize")
ertvr_build

reports=$ERTVR_BUILD/sanitizer-reports
rm -rf "$reports"
mkdir -p "$reports"
# log_path: one file per reporting process (children included), checked below, so a report counts
# even when the test that started the process only looked at its exit status or not at all.
common="halt_on_error=1:print_stacktrace=1:log_path=$reports/report"
export ASAN_OPTIONS="$common:detect_leaks=1"
export UBSAN_OPTIONS="$common"
export TSAN_OPTIONS="$common:second_deadlock_stack=1:suppressions=$ERTVR_ROOT/deploy/tsan-suppressions.txt"

# The tests that measure memory (their Catch tag [memory]) are left out: a sanitizer's allocator
# (redzones, quarantine) changes what they measure (under ASan the 8^3 box read grew RSS by 4152 KiB
# against its 4096 KiB bound). A -E given on the command line replaces this one.
status=0
ctest --test-dir "$ERTVR_BUILD" --output-on-failure --parallel "$(nproc)" \
  -E "does not hold the volume|takes its own size in memory|peak RSS stays within" "$@" || status=$?
# LeakSanitizer's exit-time tracer writes "Unable to get registers from thread N." when ptrace cannot
# read a thread (seen on CI's VM for every thread of a process that had exited cleanly); it then
# scans that thread's whole stack instead, so the line reports nothing wrong. A file holding only such
# lines is shown as a note; any other line in any file fails the run.
tracer_notice='^==[0-9]+==Unable to get registers from thread [0-9]+\.$'
failed=0
for f in "$reports"/report*; do
  [ -e "$f" ] || continue
  if grep -qvE "$tracer_notice" "$f"; then
    [ "$failed" = 1 ] || echo "sanitizer reports ($sanitize), one file per process, in $reports:" >&2
    failed=1
    echo "=== $f" >&2
    cat "$f" >&2
  else
    echo "note: $f holds only LeakSanitizer tracer notices ($(wc -l <"$f") lines), not a report" >&2
  fi
done
[ "$failed" = 0 ] || exit 1
exit "$status"
