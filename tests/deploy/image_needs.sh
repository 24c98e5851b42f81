#!/usr/bin/env bash
# image_needs.sh BIN_DIR: each executable NEEDS (readelf -d) only the libraries its image installs
# (deploy/Dockerfile), release builds (tests/services/CMakeLists.txt):
# - ertvr-render and ertvr-composite: libzmq, HDF5 (the volume readers), zlib and the C/C++ runtime, so
#   that the service image is debian:12-slim plus libzmq5 and libhdf5-103-1;
# - ertvr and ertvr-lab, besides: libpng and OpenEXR (the frame's files) and civetweb (`ertvr serve`).
#   Never OpenImageIO, which pulls in 260 libraries and 110 MiB of resident memory at start
#   (common/image_file/image_file.hpp): the launcher holds no volume and must stay small.
set -euo pipefail
bin=${1:?usage: image_needs.sh BIN_DIR}
service='libzmq\.so\.5|libhdf5_serial\.so\.103|libz\.so\.1|libstdc\+\+\.so\.6|libm\.so\.6|libgcc_s\.so\.1|libc\.so\.6'
launcher="$service|libpng16\.so\.16|libOpenEXR-3_1\.so\.30|libcivetweb\.so\.1"
check() {
    local exe=$1 allowed=$2 what=$3 needed extra
    needed=$(readelf -d "$bin/$exe" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')
    [ -n "$needed" ] || { echo "FAIL: readelf -d $bin/$exe lists no NEEDED libraries"; exit 1; }
    extra=$(grep -Ev "^($allowed)$" <<<"$needed" || true)
    [ -z "$extra" ] || { echo "FAIL: $exe NEEDS $(tr '\n' ' ' <<<"$extra")beyond $what"; exit 1; }
    echo "ok: $exe NEEDS $(tr '\n' ' ' <<<"$needed")"
}
for exe in ertvr-render ertvr-composite; do check "$exe" "$service" "libzmq, HDF5, zlib and the C/C++ runtime"; done
for exe in ertvr ertvr-lab; do check "$exe" "$launcher" "the services' libraries, libpng, OpenEXR and civetweb"; done
