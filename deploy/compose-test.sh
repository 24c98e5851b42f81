#!/usr/bin/env bash
# compose-test.sh BIN_DIR: deploy/docker-compose.yml for real, on this host's Docker (ctest label compose).
#
#   1. Installs and starts what is missing: docker.io (apt), dockerd (started here, stopped at the end),
#      the compose v2 plugin (Debian 13's docker-compose package, fetched with `apt-get download` against
#      a sources list and state folder of its own: the system's apt sources are not touched), and the
#      base images debian:12 / debian:12-slim: pulled if a registry answers, else made with
#      `debootstrap --variant=minbase bookworm` from the host's own Debian mirror and `docker import`ed.
#      Docker keeps them by tag, so a second run finds them.
#   2. Builds the images from the working tree (`docker compose build`: ertvr-service, ertvr), prints
#      their sizes against the base image's and fails if the service image adds more than 30 MB, or if
#      its executables lack a library or need OpenImageIO (ldd inside the image).
#   3. Runs the compose file as it is with 3 renderers and 2 compositors (`up`), then checks that every
#      container exited 0, that the frame's stats name 3 renderers and 2 compositors, and that the frame
#      equals BIN_DIR/ertvr's sequential render of the same scene (see the bound below).
#   4. The CURVE variant (the file's "#curve " lines enabled, keys from BIN_DIR/ertvr keygen): a launcher
#      container without a key and one with a key the services do not admit both get no frame (they time
#      out, exit non-zero, write nothing; the refused key is logged by the services), then the keyed
#      launcher renders the frame, which must equal the sequential one too.
# Every container, network and volume of its compose project goes on exit, on failure and on INT/TERM;
# the images stay, so the next build reuses their layers. Files go to a temporary folder, never into
# deploy/ (the compose file's ./out and ./keys are mapped there by an override file).
# Exits 77 (ctest: skipped) with the reason when Docker cannot run here (not root and no access to a
# daemon, no way to install it, or dockerd does not start); with ERTVR_COMPOSE_REQUIRED=1 (.ci/run) that
# fails instead. ERTVR_COMPOSE_KEEP=1 keeps the temp folder.
set -euo pipefail

bin=${1:?usage: compose-test.sh BIN_DIR}
bin=$(cd "$bin" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
deploy=$root/deploy
start_time=$SECONDS

# The frame and the sequential render are both 8-bit sRGB PNGs of hydrogen.json, whose ERT threshold is
# 0.99: the distributed frame is within epsilon = 0.01 of the sequential one in linear colour
# (docs/design.md, "ERT modes"; the bound tests/services/test_distributed.cpp uses). So both are compared
# back in linear colour (oiiotool --colorconvert sRGB linear), where one 8-bit sRGB step is at most
# 2.275 / 255 = 0.0089 (the slope of sRGB's inverse at 1): bound 0.01 + 0.0089. In sRGB the same
# bound would not hold: its slope magnifies a dark pixel's difference up to 12.92 times, and a loaded
# machine, where the ready schedule forces stale transparency after its 20 ms wait, gave 3/255 there.
# Measured with exact transparency (blocks_stale 0): 0.0078 in linear (one sRGB step).
max_error_bound=0.0189

project=ertvr-compose-test-$$
work=$(mktemp -d /tmp/ertvr-compose-test-XXXXXX)
chmod 0755 "$work"  # apt's _apt user reads the compose plugin's download folder inside it
started_dockerd=""
compose_files=()

log() { echo "compose-test: $*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }
skip() {
    if [ "${ERTVR_COMPOSE_REQUIRED:-0}" = 1 ]; then
        echo "FAIL: $* (ERTVR_COMPOSE_REQUIRED=1: Docker must run here)" >&2
        exit 1
    fi
    echo "SKIP: $* (the compose test needs a Docker engine)"
    exit 77
}

as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo -n "$@"; fi; }
can_root() { [ "$(id -u)" = 0 ] || sudo -n true 2>/dev/null; }
compose() { docker compose --project-name "$project" --project-directory "$deploy" "${compose_files[@]}" "$@"; }

cleanup() {
    local rc=$?
    trap - EXIT INT TERM
    if [ "${#compose_files[@]}" -gt 0 ] && docker info >/dev/null 2>&1; then
        # Everything labelled with the project: `up`'s and `run`'s containers, the network, volumes.
        timeout 120 docker compose --project-name "$project" --project-directory "$deploy" "${compose_files[@]}" \
            down --volumes --remove-orphans --timeout 5 >"$work/down.log" 2>&1 ||
            { echo "compose-test: down failed:" >&2; cat "$work/down.log" >&2; rc=1; }
        local left
        left=$(docker ps -aq --filter "label=com.docker.compose.project=$project")
        if [ -n "$left" ]; then
            echo "compose-test: removing containers left behind: $left" >&2
            docker rm -f $left >/dev/null 2>&1 || true
        fi
    fi
    if [ -n "$started_dockerd" ]; then
        log "stopping the dockerd this test started (pid $started_dockerd)"
        as_root kill -TERM "$started_dockerd" 2>/dev/null || true
        for _ in $(seq 100); do [ -d "/proc/$started_dockerd" ] || break; sleep 0.2; done
        if [ -d "/proc/$started_dockerd" ]; then
            echo "compose-test: dockerd (pid $started_dockerd) still running 20 s after SIGTERM: SIGKILL" >&2
            as_root kill -KILL "$started_dockerd" 2>/dev/null || true
        fi
    fi
    if [ "${ERTVR_COMPOSE_KEEP:-0}" = 1 ]; then
        log "kept $work"
    else
        rm -rf "$work"
    fi
    log "duration $((SECONDS - start_time)) s"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

for b in ertvr ertvr-render ertvr-composite; do
    [ -x "$bin/$b" ] || fail "$bin/$b not found or not executable (build first: deploy/common.sh's ertvr_build)"
done
command -v oiiotool >/dev/null || fail "oiiotool not found (openimageio-tools, in deploy/common.sh's packages)"


# ---- 1. Docker: client, engine, compose plugin, base image ------------------------------------------------
step=$SECONDS
if ! command -v dockerd >/dev/null && ! docker info >/dev/null 2>&1; then
    can_root || skip "no Docker daemon reachable and not root (nor passwordless sudo) to install docker.io"
    log "installing docker.io (apt)"
    as_root apt-get update -qq >"$work/apt.log" 2>&1 && \
        DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends docker.io >>"$work/apt.log" 2>&1 ||
        skip "apt-get install docker.io failed: $(tail -n 3 "$work/apt.log")"
fi
if ! docker info >/dev/null 2>&1; then
    can_root || skip "no Docker daemon reachable ($(docker info 2>&1 | grep -m1 -iE "cannot|error|denied" || true)) and not root to start one"
    log "starting dockerd (stopped again at the end)"
    # Its own pid file: the pid to stop is dockerd's, whatever runs it (sudo, a subshell).
    if [ "$(id -u)" = 0 ]; then
        dockerd --pidfile "$work/dockerd.pid" >"$work/dockerd.log" 2>&1 &
    else
        sudo -n dockerd --pidfile "$work/dockerd.pid" >"$work/dockerd.log" 2>&1 &
    fi
    launched=$!
    for _ in $(seq 60); do
        [ -s "$work/dockerd.pid" ] && started_dockerd=$(cat "$work/dockerd.pid")
        docker info >/dev/null 2>&1 && break
        [ -d "/proc/$launched" ] || break
        sleep 0.5
    done
    if ! docker info >/dev/null 2>&1; then
        tail -n 5 "$work/dockerd.log"
        skip "dockerd did not come up within 30 s (log above)"
    fi
fi
log "engine $(docker version --format '{{.Server.Version}}'), storage $(docker info --format '{{.Driver}}')"

if ! docker compose version >/dev/null 2>&1; then
    # Debian 12 has only the old Python docker-compose 1.29; Debian 13's package holds the v2 plugin.
    log "fetching the compose v2 plugin from Debian 13's docker-compose package"
    apt_dir=$work/apt-trixie
    mkdir -p "$apt_dir/lists/partial" "$apt_dir/cache/archives/partial" "$apt_dir/deb"
    echo "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian trixie main" \
        >"$apt_dir/sources.list"
    apt_opts=(-o Dir::Etc::sourcelist="$apt_dir/sources.list" -o Dir::Etc::sourceparts=- -o Dir::State::Lists="$apt_dir/lists"
              -o Dir::Cache="$apt_dir/cache" -o APT::Get::List-Cleanup=0 -qq)
    apt-get "${apt_opts[@]}" update >"$work/apt-trixie.log" 2>&1 ||
        fail "apt-get update against Debian 13 (own sources list) failed: $(tail -n 3 "$work/apt-trixie.log")"
    (cd "$apt_dir/deb" && chmod 0777 . && apt-get "${apt_opts[@]}" download docker-compose) >>"$work/apt-trixie.log" 2>&1 ||
        fail "apt-get download docker-compose failed: $(tail -n 3 "$work/apt-trixie.log")"
    dpkg-deb -x "$apt_dir"/deb/docker-compose_*.deb "$apt_dir/x"
    plugins=${DOCKER_CONFIG:-$HOME/.docker}/cli-plugins
    mkdir -p "$plugins"
    install -m 0755 "$apt_dir/x/usr/libexec/docker/cli-plugins/docker-compose" "$plugins/docker-compose"
    docker compose version >/dev/null 2>&1 || fail "the compose plugin in $plugins does not run: $(docker compose version 2>&1)"
fi
log "$(docker compose version)"

# The Debian mirrors the host's apt uses for bookworm and bookworm-security (deb822 .sources or one-line
# lists), so the image's apt-get reaches what the host reaches.
host_mirrors() {
    python3 - <<'EOF'
import glob, re
entries = []
for f in ["/etc/apt/sources.list"] + sorted(glob.glob("/etc/apt/sources.list.d/*.list")) + sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
    try:
        text = open(f).read()
    except OSError:
        continue
    if f.endswith(".sources"):
        for stanza in re.split(r"\n\s*\n", text):
            fields = dict(re.findall(r"^([A-Za-z-]+):[ \t]*(.*)$", stanza, re.M))
            if fields.get("Enabled", "yes").lower() == "no" or "deb" not in fields.get("Types", "").split():
                continue
            entries += [(u, s) for u in fields.get("URIs", "").split() for s in fields.get("Suites", "").split()]
    else:
        entries += re.findall(r"^\s*deb\s+(?:\[[^\]]*\]\s+)?(\S+)\s+(\S+)", text, re.M)
main = next((u for u, s in entries if s == "bookworm"), "http://deb.debian.org/debian")
security = next((u for u, s in entries if s == "bookworm-security"), "http://deb.debian.org/debian-security")
print(main.rstrip("/"), security.rstrip("/"))
EOF
}

base_image() {
    if docker image inspect debian:12 >/dev/null 2>&1 && docker image inspect debian:12-slim >/dev/null 2>&1; then
        log "base images debian:12 and debian:12-slim present (cached by tag)"
        return
    fi
    for tag in debian:12 debian:12-slim; do
        docker image inspect "$tag" >/dev/null 2>&1 && continue
        if timeout 30 docker pull -q "$tag" >"$work/pull.log" 2>&1; then log "pulled $tag"; continue; fi
        log "cannot pull $tag ($(tail -n 1 "$work/pull.log")): making it with debootstrap"
        local t=$SECONDS mirrors mirror security rootfs=$work/rootfs
        read -r mirror security < <(host_mirrors)
        command -v debootstrap >/dev/null || {
            can_root || fail "debootstrap is missing and this is not root to install it"
            DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends debootstrap >"$work/apt.log" 2>&1 ||
                fail "apt-get install debootstrap failed: $(tail -n 3 "$work/apt.log")"
        }
        can_root || fail "debootstrap needs root"
        as_root debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$work/debootstrap.log" 2>&1 ||
            fail "debootstrap --variant=minbase bookworm $mirror failed: $(tail -n 3 "$work/debootstrap.log")"
        printf 'deb %s bookworm main\ndeb %s bookworm-updates main\ndeb %s bookworm-security main\n' \
            "$mirror" "$mirror" "$security" | as_root tee "$rootfs/etc/apt/sources.list" >/dev/null
        # What a registry's debian image leaves out too: downloaded packages, package lists, logs; and its
        # apt setting that keeps no package caches (/var/cache/apt/*.bin) in any later layer.
        as_root rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/cache/apt/*.bin "$rootfs"/var/lib/apt/lists/* \
            "$rootfs"/var/log/*.log
        printf '%s\n' 'DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };' \
            'APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };' \
            'Dir::Cache::pkgcache ""; Dir::Cache::srcpkgcache "";' | as_root tee "$rootfs/etc/apt/apt.conf.d/docker-clean" >/dev/null
        as_root tar -C "$rootfs" --numeric-owner -c . |
            docker import --change 'CMD ["bash"]' --message "debootstrap --variant=minbase bookworm $mirror" - debian:12 >/dev/null
        as_root rm -rf "$rootfs"
        docker tag debian:12 debian:12-slim
        log "base image debian:12 = debian:12-slim made with debootstrap from $mirror in $((SECONDS - t)) s"
        return
    done
}
base_image
log "setup: $((SECONDS - step)) s"

# ---- 2. The images -------------------------------------------------------------------------------------------
mkdir -p "$work/out" "$work/keys"
# The launcher runs as the image's uid 1000 and writes the frame here.
chown 1000:1000 "$work/out" 2>/dev/null || chmod 0777 "$work/out"
# Maps the compose file's ./out and ./keys to this run's folder (compose merges volumes by their target
# and secrets by their name).
cat >"$work/override.yml" <<EOF
services:
  launcher:
    volumes:
      - $work/out:/out
secrets:
  ertvr_service_key:
    file: $work/keys/service.key
  ertvr_allowed_clients:
    file: $work/keys/allowed-clients.txt
  ertvr_launcher_key:
    file: $work/keys/launcher.key
  ertvr_service_pub:
    file: $work/keys/service.pub
EOF
compose_files=(-f "$deploy/docker-compose.yml" -f "$work/override.yml")

step=$SECONDS
log "building the images (docker compose build)"
compose build >"$work/build.log" 2>&1 || {
    grep -m 20 -E "error|ERROR" "$work/build.log" || tail -n 30 "$work/build.log"
    fail "docker compose build failed (its errors above)"
}
log "build: $((SECONDS - step)) s"

mb() { awk -v b="$1" 'BEGIN { printf "%.1f MB", b / 1e6 }'; }
size_of() { docker image inspect --format '{{.Size}}' "$1"; }
base_size=$(size_of debian:12-slim)
service_size=$(size_of ertvr-service)
launcher_size=$(size_of ertvr)
log "image sizes: debian:12-slim $(mb "$base_size"); ertvr-service $(mb "$service_size") (+$(mb $((service_size - base_size))));" \
    "ertvr (launcher) $(mb "$launcher_size") (+$(mb $((launcher_size - base_size))))"
[ $((service_size - base_size)) -le 30000000 ] ||
    fail "ertvr-service adds $(mb $((service_size - base_size))) to debian:12-slim, more than 30 MB"
for exe in ertvr-render ertvr-composite; do
    libs=$(docker run --rm --network none --entrypoint ldd ertvr-service "/usr/local/bin/$exe") ||
        fail "ldd $exe in ertvr-service failed: $libs"
    ! grep -q "not found" <<<"$libs" || fail "$exe lacks libraries in ertvr-service: $(grep 'not found' <<<"$libs")"
    ! grep -qi "openimageio" <<<"$libs" || fail "$exe links OpenImageIO: $(grep -i openimageio <<<"$libs")"
    log "$exe in ertvr-service loads $(wc -l <<<"$libs") libraries, no OpenImageIO"
done

# ---- 3. The compose file as it is: 3 renderers, 2 compositors ----------------------------------------------
scene=hydrogen.json
"$bin/ertvr" render "$deploy/scenes/$scene" --sequential --out "$work/sequential.png" >"$work/sequential.log" 2>&1 ||
    fail "the sequential render failed: $(tail -n 3 "$work/sequential.log")"

# same_as_sequential FRAME WHAT: same size as the sequential render, max |difference| <= the bound.
same_as_sequential() {
    local frame=$1 what=$2 stats max_error
    [ -s "$frame" ] || fail "$what: no frame at $frame"
    stats=$(oiiotool "$work/sequential.png" --colorconvert sRGB linear "$frame" --colorconvert sRGB linear --absdiff --printstats 2>&1) ||
        fail "$what: oiiotool --absdiff failed: $stats"
    [ "$(oiiotool --info "$frame" | sed 's/^[^:]*: *//; s/,.*//')" = "$(oiiotool --info "$work/sequential.png" | sed 's/^[^:]*: *//; s/,.*//')" ] ||
        fail "$what: the frame's size differs from the sequential render's"
    max_error=$(awk '/Stats Max:/ {m = 0; for (i = 3; i <= NF; i++) if ($i + 0 > m) m = $i + 0; print m}' <<<"$stats")
    [ -n "$max_error" ] || fail "$what: could not read the max error from oiiotool: $stats"
    awk -v m="$max_error" -v b="$max_error_bound" 'BEGIN { exit !(m <= b) }' ||
        fail "$what: max error $max_error > $max_error_bound against the sequential render"
    log "$what: frame equals the sequential render: max error $max_error <= $max_error_bound"
}

# exit_codes SERVICE...: "name=code" for every container of those services.
exit_codes() {
    local s id
    for s in "$@"; do
        for id in $(docker ps -aq --filter "label=com.docker.compose.project=$project" --filter "label=com.docker.compose.service=$s"); do
            docker inspect --format '{{.Name}}={{.State.ExitCode}}' "$id" | sed 's#^/##'
        done
    done
}

# services_exited_0 WHAT: every renderer and compositor container has exited, with status 0, within 20 s.
services_exited_0() {
    local running
    for _ in $(seq 40); do
        running=$(docker ps -q --filter "label=com.docker.compose.project=$project" --filter "label=com.docker.compose.service=renderer" \
            --filter "label=com.docker.compose.service=compositor")
        [ -z "$running" ] && break
        sleep 0.5
    done
    [ -z "$running" ] || fail "$1: services still running 20 s after the launcher's Shutdown"
    local codes
    codes=$(exit_codes renderer compositor)
    [ "$(grep -c . <<<"$codes")" = 5 ] || fail "$1: expected 5 service containers, got: $codes"
    ! grep -qv '=0$' <<<"$codes" || fail "$1: a service exited non-zero: $(tr '\n' ' ' <<<"$codes")"
}

step=$SECONDS
log "up --scale renderer=3 --scale compositor=2 ($scene)"
timeout 300 env SCENE=$scene docker compose --project-name "$project" --project-directory "$deploy" "${compose_files[@]}" \
    up --scale renderer=3 --scale compositor=2 >"$work/up.log" 2>&1 ||
    { tail -n 30 "$work/up.log"; fail "docker compose up failed or took over 300 s (log above)"; }
up_seconds=$((SECONDS - step))
launcher_code=$(exit_codes launcher)
[ "$launcher_code" != "${launcher_code%=0}" ] || { tail -n 30 "$work/up.log"; fail "the launcher exited non-zero: $launcher_code"; }
services_exited_0 "plain run"
python3 - "$work/out/frame.stats.json" <<'EOF' || fail "frame.stats.json does not show 3 renderers and 2 compositors"
import json, sys
c = json.load(open(sys.argv[1]))["cluster"]
print(f"compose-test: stats: {c['renderers']} renderers, {c['compositors']} compositors, {len(c['ready'])} ready")
sys.exit(0 if (c["renderers"], c["compositors"], len(c["ready"])) == (3, 2, 5) else 1)
EOF
same_as_sequential "$work/out/frame.png" "plain run (up: $up_seconds s)"
compose down --volumes --remove-orphans --timeout 5 >"$work/down.log" 2>&1 || fail "down failed: $(tail -n 3 "$work/down.log")"

# ---- 4. The CURVE variant ----------------------------------------------------------------------------------------
"$bin/ertvr" keygen "$work/keys" --name service >/dev/null
"$bin/ertvr" keygen "$work/keys" --name launcher >/dev/null
"$bin/ertvr" keygen "$work/keys" --name stranger >/dev/null
cat "$work/keys/launcher.pub" "$work/keys/service.pub" >"$work/keys/allowed-clients.txt"
chown 1000:1000 "$work/keys"/* 2>/dev/null || chmod 0644 "$work/keys"/*
rm -f "$work/out/frame.png" "$work/out/frame.stats.json"  # so the CURVE run must write its own
sed 's/^#curve //' "$deploy/docker-compose.yml" >"$work/docker-compose.curve.yml"
compose_files=(-f "$work/docker-compose.curve.yml" -f "$work/override.yml")

step=$SECONDS
log "CURVE: up -d renderer=3 compositor=2"
timeout 120 env SCENE=$scene docker compose --project-name "$project" --project-directory "$deploy" "${compose_files[@]}" \
    up -d --wait --scale renderer=3 --scale compositor=2 renderer compositor >"$work/curve-up.log" 2>&1 ||
    { tail -n 20 "$work/curve-up.log"; fail "CURVE: the services did not become healthy within 120 s"; }

# no_frame NAME [ARGS...]: a launcher container (NAME.png; ARGS added to its render command) that must
# get no frame: it exits non-zero within its --timeout, saying it had no answer, and writes no file.
no_frame() {
    local name=$1 out
    shift
    out=$(timeout 60 docker compose --project-name "$project" --project-directory "$deploy" "${compose_files[@]}" \
        run --rm --no-deps -T -v "$work/keys/stranger.key:/run/secrets/stranger.key:ro" launcher \
        ertvr render "/scenes/$scene" --cluster /opt/ertvr/compose-cluster.json --ship-blocks --out "/out/$name.png" \
        --timeout 10 "$@" 2>&1) && fail "CURVE: the launcher $name got a frame: $out"
    grep -q "no answer within 10 s" <<<"$out" || fail "CURVE: the launcher $name failed, but not by getting no answer: $out"
    [ ! -e "$work/out/$name.png" ] || fail "CURVE: the launcher $name wrote $name.png"
    log "CURVE: launcher $name gets no frame: $(grep -m1 "no answer" <<<"$out")"
}
# No key at all: its plain connections never complete a handshake with CURVE servers.
no_frame without-key
# A key pair of its own, not in the services' allowed list: the services refuse it and say so.
no_frame stranger-key --curve-key /run/secrets/stranger.key --curve-server /run/secrets/ertvr_service_pub
compose logs --no-color renderer compositor >"$work/curve-services.log" 2>&1
grep -q "refused a client .*not in the allowed list" "$work/curve-services.log" ||
    fail "CURVE: no service logged refusing the stranger's key: $(tail -n 5 "$work/curve-services.log")"
log "CURVE: the services logged refusing the stranger's key ($(grep -c "refused a client" "$work/curve-services.log") times)"

# The keyed launcher, with the CURVE file's own command: the frame, then every service exits 0.
timeout 120 env SCENE=$scene docker compose --project-name "$project" --project-directory "$deploy" "${compose_files[@]}" \
    run --no-deps -T launcher >"$work/curve-launcher.log" 2>&1 ||
    { tail -n 20 "$work/curve-launcher.log"; fail "CURVE: the launcher with the key failed"; }
services_exited_0 "CURVE run"
same_as_sequential "$work/out/frame.png" "CURVE run ($((SECONDS - step)) s with the two refused launchers)"
log "PASS: images built, plain and CURVE frames equal the sequential render, launchers without the key get none"
