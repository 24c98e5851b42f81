#!/usr/bin/env bash
# no_orphans.sh BIN_DIR: runs after every test that starts services (ctest fixture cleanup) and fails
# if any ertvr-render or ertvr-composite from this build is still running.
set -u
bin=$1
for _ in $(seq 50); do  # a service that was just told to shut down may take a moment
  left=$(pgrep -a -f "^$bin/ertvr-(render|composite)( |$)" || true)
  [ -z "$left" ] && { echo "no ertvr service left running"; exit 0; }
  sleep 0.1
done
echo "FAIL: services left running:"
echo "$left"
exit 1
