#!/usr/bin/env bash
# service_needs.sh BIN_DIR: ertvr-render and ertvr-composite NEED (readelf -d) only libzmq, HDF5 (the
# volume readers), zlib and the C/C++ runtime (release builds; tests/services/CMakeLists.txt), so
# that the service image can be debian:12-slim plus libzmq5 and libhdf5-103-1; OpenImageIO is the
# launcher's alone (common/image_file/CMakeLists.txt).
set -euo pipefail
bin=${1:?usage: service_needs.sh BIN_DIR}
allowed='^(libzmq\.so\.5|libhdf5_serial\.so\.103|libz\.so\.1|libstdc\+\+\.so\.6|libm\.so\.6|libgcc_s\.so\.1|libc\.so\.6)$'
for exe in ertvr-render ertvr-composite; do
    needed=$(readelf -d "$bin/$exe" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')
    [ -n "$needed" ] || { echo "FAIL: readelf -d $bin/$exe lists no NEEDED libraries"; exit 1; }
    extra=$(grep -Ev "$allowed" <<<"$needed" || true)
    [ -z "$extra" ] || { echo "FAIL: $exe NEEDS $(tr '\n' ' ' <<<"$extra")beyond libzmq, HDF5, zlib and the C/C++ runtime"; exit 1; }
    echo "ok: $exe NEEDS $(tr '\n' ' ' <<<"$needed")"
done
