#!/usr/bin/env bash
# expect_failure.sh REGEX COMMAND [ARGS...]
# Bad input must be refused cleanly: COMMAND exits non-zero (not killed by a signal), its stderr
# matches REGEX (the message names the file or field), and it leaves no file behind in its output
# folder. Every @OUT@ in the arguments becomes a fresh empty folder.
set -u
regex=$1
shift
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
args=()
for a in "$@"; do args+=("${a//@OUT@/$out}"); done

stderr=$(timeout 60 "${args[@]}" 2>&1 >/dev/null)
rc=$?
fail=0
if [ "$rc" -eq 0 ]; then echo "FAIL: exited 0"; fail=1; fi
if [ "$rc" -ge 124 ]; then echo "FAIL: exit code $rc (timeout or signal)"; fail=1; fi
if ! grep -qE -- "$regex" <<<"$stderr"; then echo "FAIL: stderr does not match /$regex/"; fail=1; fi
left=$(find "$out" -mindepth 1 -print)
if [ -n "$left" ]; then echo "FAIL: left files behind:"; echo "$left"; fail=1; fi
echo "exit $rc; stderr: $stderr"
exit $fail
