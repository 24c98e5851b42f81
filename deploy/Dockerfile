# ertvr's container images, from the repository root:
#   docker build -f deploy/Dockerfile --target service -t ertvr-service .   # ertvr-render, ertvr-composite
#   docker build -f deploy/Dockerfile --target launcher -t ertvr .          # ertvr, ertvr-lab (and the two services)
# The service image holds only the two services and libzmq; the launcher's image adds libpng and OpenEXR
# (it writes the PNG/EXR frame; the services never touch an image file). deploy/README.md is the operator's
# guide; deploy/docker-compose.yml runs a cluster of these.

# --- build: the Debian 12 packages of deploy/common.sh, portable binaries ---------------------------------
FROM debian:12 AS build
ARG DEBIAN_FRONTEND=noninteractive
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
# The package list is deploy/common.sh's ERTVR_PACKAGES, read from there, so the image always builds with
# what deploy/test.sh builds with (it includes a few test tools, which stay in this stage). Only
# common.sh is copied before this layer, so a change to the sources reuses it (no apt-get again).
COPY deploy/common.sh /tmp/ertvr-common.sh
RUN source /tmp/ertvr-common.sh \
 && echo "ERTVR_PACKAGES: ${ERTVR_PACKAGES[*]}" \
 && apt-get update \
 && apt-get install -y --no-install-recommends "${ERTVR_PACKAGES[@]}" \
 && rm -rf /var/lib/apt/lists/*

# Only what the build reads (the tests are off), so build folders, data and images lying in the work
# tree never reach the image.
WORKDIR /src
COPY CMakeLists.txt ./
COPY common common
COPY proto proto
COPY services services
# ERTVR_NATIVE=OFF: no -march=native, the image runs on any x86-64-v2 CPU (SSE4.2, every x86-64 since
# 2009; CMakeLists.txt) or, on ARM, any CPU of the base image's architecture.
# The four executables only (ertvr depends on the other three: ertvr-lab holds the harnesses that
# `ertvr bench`, `ertvr tune` and the others run), not the tests.
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DERTVR_NATIVE=OFF -DBUILD_TESTING=OFF \
 && cmake --build build --parallel "$(nproc)" --target ertvr ertvr-lab ertvr-render ertvr-composite \
 && install -d /install/bin \
 && install -m 0755 -s build/bin/ertvr build/bin/ertvr-lab build/bin/ertvr-render build/bin/ertvr-composite /install/bin/

# --- service: ertvr-render and ertvr-composite ---------------------------------------------------------
# NEEDED by both (readelf -d): libzmq.so.5 (libzmq5), libstdc++.so.6 (libstdc++6), libgcc_s.so.1
# (libgcc-s1), libm/libc (libc6); libz.so.1 (zlib1g, volume files); libhdf5_serial.so.103 (libhdf5-103-1:
# renderers read HDF5 volumes, and the compositor links the same volume readers). All but libzmq5 and libhdf5 are in
# debian:12-slim already; they are named anyway so the list says what the binaries use. bash (in the
# base image) runs the compose file's health checks. The package lists and apt's caches (/var/cache/apt/*.bin,
# 80 MB, which a registry's debian image is configured not to keep) are removed in the same layer.
FROM debian:12-slim AS service
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends libzmq5 libhdf5-103-1 zlib1g libstdc++6 libgcc-s1 \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin

# A fixed uid/gid, so bind-mounted folders (out/, keys) can be given to it on the host.
ARG ERTVR_UID=1000
ARG ERTVR_GID=1000
RUN groupadd --gid "$ERTVR_GID" ertvr \
 && useradd --uid "$ERTVR_UID" --gid ertvr --no-create-home --home-dir /work --shell /usr/sbin/nologin ertvr \
 && mkdir -p /work /scenes /data /out \
 && chown ertvr:ertvr /work /out
COPY --from=build /install/bin/ertvr-render /install/bin/ertvr-composite /usr/local/bin/
# /scenes and /data are mount points: the scenes of deploy/scenes name their data as ../../data/...,
# which from /scenes is /data, on the launcher and on renderers that read the data themselves.
USER ertvr
WORKDIR /work
# The compositor listens on 7200 and the renderer on 7100 in deploy/docker-compose.yml (ERTVR_BIND).
EXPOSE 7100 7200
CMD ["ertvr-render", "--help"]

# --- launcher: ertvr and ertvr-lab, on top of the service image -----------------------------------------
# The launcher finds ertvr-render and ertvr-composite (--local) and ertvr-lab beside itself, so it sits with them.
# It alone NEEDS libpng16.so.16 (libpng16-16) and libOpenEXR-3_1.so.30 (libopenexr-3-1-30), for the
# frame's PNG or EXR file, and libcivetweb.so.1 (libcivetweb1), for `ertvr serve`'s HTTP.
FROM service AS launcher
USER root
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends libpng16-16 libopenexr-3-1-30 libcivetweb1 \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin
COPY --from=build /install/bin/ertvr /install/bin/ertvr-lab /usr/local/bin/
COPY deploy/scenes /opt/ertvr/scenes
COPY deploy/compose-cluster.json /opt/ertvr/compose-cluster.json
USER ertvr
CMD ["ertvr", "--help"]
