#!/usr/bin/env bash
# The README's test command: installs what is missing, builds from scratch if needed, runs every
# test through ctest. Extra arguments go to ctest (for example -R stability or -L multihost).
set -euo pipefail
source "$(dirname "$0")/common.sh"
ertvr_install_packages
ertvr_build
ctest --test-dir "$ERTVR_BUILD" --output-on-failure --parallel "$(nproc)" "$@"
