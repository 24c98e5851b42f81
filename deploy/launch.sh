#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, and renders a scene (by default the
# embedded hydrogen atom, generated in memory, no download) with the distributed pipeline (3
# renderer and 1 compositor processes on this machine, global ERT) to out/default.png and
# out/default.stats.json, and prints N_global / N_sequential. Usage:
#   deploy/launch.sh [SCENE] [ertvr render options...]   (e.g. --renderers 5 --blocks 6x6x6 --tiles 16x16)
set -euo pipefail
source "$(dirname "$0")/common.sh"
ertvr_install_packages
ertvr_build ertvr ertvr-render ertvr-composite

scene=$ERTVR_ROOT/deploy/scenes/hydrogen.json
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then
  scene=$1
  shift
fi
# With no options: 3 renderers and 1 compositor. Options given replace that (e.g. --processes 8,
# --auto, --method src, --blocks 6x6x6 --tiles 16x16).
[ $# -eq 0 ] && set -- --renderers 3 --compositors 1
mkdir -p "$ERTVR_ROOT/out"
"$ERTVR_BUILD/bin/ertvr" render "$scene" --compare-sequential \
  --out "$ERTVR_ROOT/out/default.png" --stats "$ERTVR_ROOT/out/default.stats.json" "$@"
echo "image: $ERTVR_ROOT/out/default.png"
echo "stats: $ERTVR_ROOT/out/default.stats.json"
