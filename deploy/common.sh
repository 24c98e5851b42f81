# Shared by deploy/launch.sh and deploy/test.sh: install what is missing, then build.
# Sourced, not run.

ERTVR_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
ERTVR_BUILD=${ERTVR_BUILD:-$ERTVR_ROOT/build}

# Debian 12 package names. libpng-dev, libopenexr-dev: the launcher writes PNG and EXR frames through them.
# libopenimageio-dev: the tests read those files back through OpenImageIO (oiiotool, in openimageio-tools,
# for the compose test); libopencv-core-dev: OpenImageIO's CMake config names OpenCV's include folder.
# libhdf5-dev: the HDF5 C library (serial), which reads volumes kept as HDF5 datasets.
# libcivetweb-dev: HTTP and WebSocket for `ertvr serve` (docs/serve.md, "Why civetweb", says why).
ERTVR_PACKAGES=(
  build-essential cmake ninja-build pkg-config lld
  libzmq3-dev cppzmq-dev
  libpng-dev libopenexr-dev libopenimageio-dev libopencv-core-dev openimageio-tools
  nlohmann-json3-dev catch2 libcli11-dev zlib1g-dev libhwy-dev
  libhdf5-dev libcivetweb-dev
  python3 iproute2
)

# What deploy/test.sh installs besides, for tests alone (kept out of the images): Chromium, the real
# browser of the viewer's test (services/viewer-browser, skipped where it cannot be installed).
ERTVR_TEST_PACKAGES=(chromium)

# What tests/fuzz/run.sh needs besides: clang and its libFuzzer runtime (kept out of ERTVR_PACKAGES,
# which the Docker image installs too).
ERTVR_FUZZ_PACKAGES=(clang libclang-rt-14-dev)

# ertvr_install_packages [more packages...]: installs what is missing of ERTVR_PACKAGES and the others.
ertvr_install_packages() {
  local missing=()
  for p in "${ERTVR_PACKAGES[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "installing: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# Further cmake options for ertvr_build, for example (-DERTVR_SANITIZE=address).
[[ -v ERTVR_CMAKE_ARGS ]] || ERTVR_CMAKE_ARGS=()

# ertvr_build [targets...]: configure (Release, plus ERTVR_CMAKE_ARGS) and build into $ERTVR_BUILD.
ertvr_build() {
  cmake -S "$ERTVR_ROOT" -B "$ERTVR_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release "${ERTVR_CMAKE_ARGS[@]}" >/dev/null
  if [ $# -gt 0 ]; then
    cmake --build "$ERTVR_BUILD" --parallel "$(nproc)" --target "$@"
  else
    cmake --build "$ERTVR_BUILD" --parallel "$(nproc)"
  fi
}
