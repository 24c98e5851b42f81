# ertvr's container image: one image for the renderer (ertvr-render), the compositor (ertvr-composite)
# and the launcher (ertvr). Build from the repository root:
#   docker build -f deploy/Dockerfile -t ertvr .
# deploy/README.md is the operator's guide; deploy/docker-compose.yml runs a cluster of these.

# --- build: the Debian 12 packages of deploy/common.sh, portable binaries ---------------------------------
FROM debian:12 AS build
ARG DEBIAN_FRONTEND=noninteractive
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
# The package list is deploy/common.sh's ERTVR_PACKAGES, read from there, so the image always builds with
# what deploy/test.sh builds with (it includes a few test tools, which stay in this stage).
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
# ERTVR_NATIVE=OFF: no -march=native, the image runs on any x86-64 (or whatever the base image's arch is).
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DERTVR_NATIVE=OFF -DBUILD_TESTING=OFF \
 && cmake --build build --parallel "$(nproc)" --target ertvr ertvr-render ertvr-composite \
 && install -d /install/bin \
 && install -m 0755 -s build/bin/ertvr build/bin/ertvr-render build/bin/ertvr-composite /install/bin/

# --- runtime: the shared libraries the three binaries need, nothing else --------------------------------
# NEEDED by the binaries: libzmq.so.5 (libzmq5), libOpenImageIO(_Util).so.2.4 (libopenimageio2.4, only
# the launcher ertvr), libhdf5_serial.so.103 (libhdf5-103-1: the renderers read HDF5 volumes, the launcher
# describes and ships them, and the compositor links the same static library of the volume readers),
# libz.so.1 (zlib1g), libstdc++.so.6 (libstdc++6), libgcc_s.so.1 (libgcc-s1),
# libm/libc (libc6). zlib1g, libstdc++6, libgcc-s1 and libc6 are already in debian:12-slim; they are
# named anyway so the list says what the binaries use. bash (in the base image) runs the health checks.
FROM debian:12-slim
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libzmq5 libopenimageio2.4 libhdf5-103-1 zlib1g libstdc++6 libgcc-s1 \
 && rm -rf /var/lib/apt/lists/*

# A fixed uid/gid, so bind-mounted folders (out/, keys) can be given to it on the host.
ARG ERTVR_UID=1000
ARG ERTVR_GID=1000
RUN groupadd --gid "$ERTVR_GID" ertvr \
 && useradd --uid "$ERTVR_UID" --gid ertvr --no-create-home --home-dir /work --shell /usr/sbin/nologin ertvr \
 && mkdir -p /work /scenes /data /out \
 && chown ertvr:ertvr /work /out

# The launcher finds ertvr-render and ertvr-composite beside itself (--local), so all three sit together.
COPY --from=build /install/bin/ /usr/local/bin/
COPY deploy/scenes /opt/ertvr/scenes
COPY deploy/compose-cluster.json /opt/ertvr/compose-cluster.json

# /scenes and /data are mount points: the scenes of deploy/scenes name their data as ../../data/...,
# which from /scenes is /data, on the launcher and on renderers that read the data themselves.
USER ertvr
WORKDIR /work
# The compositor listens on 7200 and the renderer on 7100 in deploy/docker-compose.yml (ERTVR_BIND).
EXPOSE 7100 7200
CMD ["ertvr", "--help"]
