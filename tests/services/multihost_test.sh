#!/usr/bin/env bash
# multihost_test.sh BIN_DIR SOURCE_DIR
# The distributed pipeline across hosts: 3 renderers and 2 compositors, each in its own network
# namespace with its own address (10.213.0.0/24 on a bridge in a hub namespace), and the launcher in
# a sixth, run with `ertvr render --cluster`. Its image must equal the sequential renderer's (ERT off
# in the scene: max error <= 1e-4, through `oiiotool`), its stats must name 3 renderers and 2
# compositors, and every service must exit 0 after the launcher's Shutdown.
# Needs root and `ip netns`: otherwise it prints SKIP and exits 77 (ctest: skipped).
# Everything it starts or creates (processes, namespaces, veth pairs, the temp folder) is removed on
# exit, on failure and on INT/TERM. ERTVR_MULTIHOST_BREAK=cluster-port writes a wrong port into the
# cluster file (to check that a failure is clean); ERTVR_MULTIHOST_KEEP=1 keeps the temp folder.
set -u

bin=${1:?usage: multihost_test.sh BIN_DIR SOURCE_DIR}
src=${2:?usage: multihost_test.sh BIN_DIR SOURCE_DIR}
bin=$(cd "$bin" 2>/dev/null && pwd) || { echo "FAIL: no binary folder '$1'"; exit 1; }
start_time=$(date +%s)

prefix="ertvr-$$-"
subnet=10.213.0
hosts=(l c0 c1 r0 r1 r2)                         # host namespaces, besides the hub
declare -A addr=([l]=$subnet.10 [c0]=$subnet.20 [c1]=$subnet.21 [r0]=$subnet.30 [r1]=$subnet.31 [r2]=$subnet.32)
created_ns=()                                    # namespaces this run created
created_links=()                                 # hub-side veth names (the pair goes with them)
pids=()                                          # processes this run started, still to reap
declare -A pid_name=()
work=""
cleaned=0

ns() { echo "${prefix}$1"; }

# Alive and not a zombie (a child that exited stays a zombie until `wait`, and kill -0 still succeeds).
running() {
    local state
    state=$(sed -n 's/^.*) \(.\).*$/\1/p' "/proc/$1/stat" 2>/dev/null) || return 1
    [ -n "$state" ] && [ "$state" != Z ] && [ "$state" != X ]
}

forget_pid() {
    local p keep=()
    for p in "${pids[@]}"; do [ "$p" != "$1" ] && keep+=("$p"); done
    pids=("${keep[@]}")
}

# wait_exit PID SECONDS: waits (bounded) for a child to exit and reaps it; status in $exit_status,
# returns 1 if it is still running after SECONDS.
wait_exit() {
    local pid=$1 i
    for ((i = 0; i < $2 * 10; i++)); do running "$pid" || break; sleep 0.1; done
    running "$pid" && return 1
    wait "$pid" 2>/dev/null
    exit_status=$?
    forget_pid "$pid"
    return 0
}

cleanup() {
    local rc=${1:-$?}
    [ "$cleaned" = 1 ] && return
    cleaned=1
    trap - EXIT INT TERM
    local p i n left=""
    # The processes this run started: TERM, a moment to exit, then KILL; reap them all.
    for p in "${pids[@]}"; do running "$p" && kill -TERM "$p" 2>/dev/null; done
    for ((i = 0; i < 30; i++)); do
        n=0
        for p in "${pids[@]}"; do running "$p" && n=1; done
        [ $n = 0 ] && break
        sleep 0.1
    done
    for p in "${pids[@]}"; do running "$p" && kill -KILL "$p" 2>/dev/null; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
    # Anything still inside one of our namespaces (a process those started) goes too.
    for n in "${created_ns[@]}"; do
        for p in $(ip netns pids "$n" 2>/dev/null); do kill -KILL "$p" 2>/dev/null; done
    done
    for l in "${created_links[@]}"; do ip -n "$(ns hub)" link del "$l" 2>/dev/null; done
    for n in "${created_ns[@]}"; do
        for ((i = 0; i < 20; i++)); do
            [ -z "$(ip netns pids "$n" 2>/dev/null)" ] && break
            sleep 0.1
        done
        ip netns del "$n" 2>/dev/null
    done
    # Check that nothing is left behind.
    left=$(ip netns list 2>/dev/null | awk '{print $1}' | grep -F -- "$prefix")
    if [ -n "$left" ]; then
        echo "FAIL: namespaces left behind: $(echo $left)"
        rc=1
    fi
    for p in "${pids[@]}"; do
        if running "$p"; then
            echo "FAIL: process $p (${pid_name[$p]:-?}) still running"
            rc=1
        fi
    done
    if [ -n "$work" ]; then
        if [ "${ERTVR_MULTIHOST_KEEP:-0}" = 1 ]; then echo "kept $work"; else rm -rf "$work"; fi
    fi
    exit "$rc"
}
trap 'cleanup' EXIT
trap 'echo "FAIL: interrupted (SIGINT)"; cleanup 130' INT
trap 'echo "FAIL: terminated (SIGTERM)"; cleanup 143' TERM

skip() {
    echo "SKIP: multihost test needs root and network namespaces (ip netns): $*"
    cleanup 77
}

# Prints the logs of every service and the launcher that wrote anything, then fails.
fail() {
    echo "FAIL: $*"
    local f
    if [ -n "$work" ]; then
        for f in "$work"/*.log; do
            [ -s "$f" ] || continue
            echo "--- $(basename "$f") (last 20 lines):"
            tail -n 20 "$f"
        done
    fi
    cleanup 1
}

# ---- 1. Root and network namespaces, or skip.
[ "$(id -u)" -eq 0 ] || skip "not root (uid $(id -u))"
command -v ip >/dev/null 2>&1 || skip "the ip command (iproute2) is not installed"
stale=$(ip netns list 2>/dev/null | awk '{print $1}' | grep -F -- "$prefix")
[ -z "$stale" ] && [ -n "${prefix}" ] || fail "namespaces named like this run's already exist (an earlier run with pid $$?): $(echo $stale)"
if ! err=$(ip netns add "$(ns hub)" 2>&1); then skip "ip netns add failed: $err"; fi
created_ns+=("$(ns hub)")
if ! err=$(ip netns exec "$(ns hub)" true 2>&1); then skip "ip netns exec failed: $err"; fi
if ! err=$(ip -n "$(ns hub)" link add br0 type bridge 2>&1); then skip "cannot create a bridge: $err"; fi

for tool in oiiotool timeout; do
    command -v "$tool" >/dev/null 2>&1 || fail "$tool not found (oiiotool: package openimageio-tools, installed by deploy/test.sh)"
done
if command -v python3 >/dev/null 2>&1; then json_tool=python3
elif command -v jq >/dev/null 2>&1; then json_tool=jq
else fail "neither python3 nor jq found: needed to read the stats file"; fi
for b in ertvr ertvr-render ertvr-composite; do [ -x "$bin/$b" ] || fail "$bin/$b not found or not executable"; done
work=$(mktemp -d /tmp/ertvr-multihost-XXXXXX) || fail "mktemp failed"

# ---- 2. The network: one bridge in the hub, a veth pair from each host namespace to it.
ip -n "$(ns hub)" link set lo up || fail "hub: cannot bring lo up"
ip -n "$(ns hub)" link set br0 up || fail "hub: cannot bring br0 up"
for h in "${hosts[@]}"; do
    n=$(ns "$h")
    err=$(ip netns add "$n" 2>&1) || fail "ip netns add $n: $err"
    created_ns+=("$n")
    err=$(ip link add eth0 netns "$n" type veth peer name "v-$h" netns "$(ns hub)" 2>&1) ||
        fail "cannot create the veth pair $n/eth0 - hub/v-$h: $err"
    created_links+=("v-$h")
    ip -n "$(ns hub)" link set "v-$h" master br0 up || fail "hub: cannot attach v-$h to the bridge"
    ip -n "$n" link set lo up || fail "$n: cannot bring lo up"
    ip -n "$n" addr add "${addr[$h]}/24" dev eth0 || fail "$n: cannot add address ${addr[$h]}"
    ip -n "$n" link set eth0 up || fail "$n: cannot bring eth0 up"
done
if command -v ping >/dev/null 2>&1; then
    for h in "${hosts[@]}"; do
        [ "$h" = l ] && continue
        ip netns exec "$(ns l)" ping -c1 -W1 "${addr[$h]}" >/dev/null 2>&1 ||
            fail "no ping from the launcher (${addr[l]}) to $h (${addr[$h]})"
    done
    echo "network: ping from the launcher reaches all 5 hosts"
else
    echo "network: ping not installed, skipping the ping check (TCP is checked below)"
fi

# ---- 3. The services, each in its namespace, each waited for (bounded) until it prints ENDPOINT.
declare -A endpoint=()
start_service() {  # start_service HOST BINARY PORT
    local h=$1 exe=$2 port=$3
    ip netns exec "$(ns "$h")" "$bin/$exe" --bind "tcp://${addr[$h]}:$port" --idle-timeout 60 --log-level warn \
        >"$work/$h.out" 2>"$work/$h.log" </dev/null &
    pids+=("$!")
    pid_name[$!]="$exe on $h"
    eval "pid_$h=$!"
}
for h in c0 c1; do start_service "$h" ertvr-composite 7200; done
for h in r0 r1 r2; do start_service "$h" ertvr-render 7100; done
for h in c0 c1 r0 r1 r2; do
    p_var="pid_$h"
    for ((i = 0; i < 100; i++)); do
        grep -q '^ENDPOINT ' "$work/$h.out" 2>/dev/null && break
        running "${!p_var}" || break
        sleep 0.1
    done
    line=$(grep -m1 '^ENDPOINT ' "$work/$h.out" 2>/dev/null)
    if [ -z "$line" ]; then
        if running "${!p_var}"; then fail "${pid_name[${!p_var}]} did not print its ENDPOINT line within 10 s"
        else fail "${pid_name[${!p_var}]} exited before printing its ENDPOINT line"; fi
    fi
    endpoint[$h]=${line#ENDPOINT }
done
echo "services: compositors ${endpoint[c0]} ${endpoint[c1]}, renderers ${endpoint[r0]} ${endpoint[r1]} ${endpoint[r2]}"

# TCP reachability across namespaces (bash's /dev/tcp): the launcher to every service, every
# renderer to every compositor.
tcp_check() {  # tcp_check FROM_HOST TO_HOST
    local hp=${endpoint[$2]#tcp://}
    ip netns exec "$(ns "$1")" timeout 3 bash -c "exec 3<>/dev/tcp/${hp%:*}/${hp##*:}" 2>/dev/null ||
        fail "no TCP connection from $1 (${addr[$1]}) to $2 at ${endpoint[$2]}"
}
for h in c0 c1 r0 r1 r2; do tcp_check l "$h"; done
for r in r0 r1 r2; do for c in c0 c1; do tcp_check "$r" "$c"; done; done

# ---- 4. The cluster file and the scene (a generated volume: no data needed; every renderer
# generates its own blocks).
r_eps=("${endpoint[r0]}" "${endpoint[r1]}" "${endpoint[r2]}")
if [ "${ERTVR_MULTIHOST_BREAK:-}" = cluster-port ]; then
    r_eps[1]=${r_eps[1]%:*}:7199
    echo "ERTVR_MULTIHOST_BREAK=cluster-port: renderer 1 listed as ${r_eps[1]} (nothing listens there)"
fi
cat >"$work/cluster.json" <<EOF
{"renderers": ["${r_eps[0]}", "${r_eps[1]}", "${r_eps[2]}"],
 "compositors": ["${endpoint[c0]}", "${endpoint[c1]}"]}
EOF
cat >"$work/scene.json" <<'EOF'
{"volume": {"generator": "noise", "size": 40, "feature": 6},
 "transfer_function": {"points": [{"value": 0.3, "color": [0, 0, 0], "opacity": 0},
                                  {"value": 1, "color": [1, 0.8, 0.6], "opacity": 0.4}]},
 "camera": {"orbit": {"azimuth": 30, "elevation": 20}},
 "image": {"width": 96, "height": 80},
 "render": {"macrocell": 4, "ert_threshold": 1.0}}
EOF

# ---- 5. The launcher in its namespace (in the background, so a signal reaches the trap at once),
# then the sequential reference here.
timeout -k 5 120 ip netns exec "$(ns l)" "$bin/ertvr" render "$work/scene.json" --cluster "$work/cluster.json" \
    --blocks 4x4x4 --tiles 8x8 --timeout 30 --shutdown-services --out "$work/dist.exr" >"$work/launcher.log" 2>&1 </dev/null &
launcher=$!
pids+=("$launcher")
pid_name[$launcher]="ertvr render (launcher)"
wait "$launcher"
launcher_rc=$?
forget_pid "$launcher"
[ "$launcher_rc" -eq 0 ] || fail "the launcher exited with status $launcher_rc$([ "$launcher_rc" -eq 124 ] && echo ' (killed after 120 s)'): $(tail -n 3 "$work/launcher.log")"
[ -s "$work/dist.exr" ] || fail "the launcher exited 0 but wrote no $work/dist.exr"

# Every service exits 0 after the launcher's Shutdown.
for h in c0 c1 r0 r1 r2; do
    p_var="pid_$h"
    p=${!p_var}
    wait_exit "$p" 10 || fail "${pid_name[$p]} (pid $p) still running 10 s after the launcher's Shutdown"
    [ "$exit_status" -eq 0 ] || fail "${pid_name[$p]} exited with status $exit_status after the launcher's Shutdown"
done
echo "services: all 5 exited with status 0 after the launcher's Shutdown"

"$bin/ertvr" render "$work/scene.json" --sequential --out "$work/ref.exr" >"$work/reference.log" 2>&1 </dev/null ||
    fail "the sequential reference render failed: $(tail -n 3 "$work/reference.log")"

# The launcher's stats: 3 renderers and 2 compositors from the cluster file, all 5 ready, one frame
# with 3 renderer and 2 compositor entries, and (ERT off) as many samples as the sequential renderer.
stats_check() {
    if [ "$json_tool" = python3 ]; then
        python3 - "$work/dist.stats.json" "$work/ref.stats.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2]))
c = d["cluster"]; f = d["frames"][0]
print(c["renderers"], c["compositors"], c["mode"], len(c["ready"]), len(f["renderers"]), len(f["compositors"]),
      f["samples"], s["frames"][0]["samples"])
EOF
    else
        jq -rn --slurpfile d "$work/dist.stats.json" --slurpfile s "$work/ref.stats.json" \
            '[$d[0].cluster.renderers, $d[0].cluster.compositors, $d[0].cluster.mode, ($d[0].cluster.ready | length),
              ($d[0].frames[0].renderers | length), ($d[0].frames[0].compositors | length), $d[0].frames[0].samples,
              $s[0].frames[0].samples] | map(tostring) | join(" ")'
    fi
}
[ -s "$work/dist.stats.json" ] || fail "the launcher wrote no $work/dist.stats.json"
read -r st_r st_c st_mode st_ready st_fr st_fc st_n st_ns < <(stats_check 2>"$work/stats-check.log")
[ "${st_r:-}" = 3 ] && [ "${st_c:-}" = 2 ] ||
    fail "dist.stats.json: expected 3 renderers and 2 compositors, got renderers=${st_r:-?} compositors=${st_c:-?}"
[ "$st_mode" = cluster ] || fail "dist.stats.json: cluster.mode is '$st_mode', expected 'cluster'"
[ "$st_ready" = 5 ] && [ "$st_fr" = 3 ] && [ "$st_fc" = 2 ] ||
    fail "dist.stats.json: $st_ready services ready, frame 0 has $st_fr renderer and $st_fc compositor entries (expected 5, 3, 2)"
[ "$st_n" = "$st_ns" ] || fail "samples: distributed N = $st_n, sequential N = $st_ns (ERT off: expected equal)"

# ---- The images: same size, no NaN, max |difference| over all channels <= 1e-4 (oiiotool).
size_of() { oiiotool --info "$1" 2>/dev/null | sed -n 's/^[^:]*: *\([0-9]* x *[0-9]*\),.*/\1/p' | tr -d ' '; }
ref_size=$(size_of "$work/ref.exr")
dist_size=$(size_of "$work/dist.exr")
[ -n "$ref_size" ] && [ "$ref_size" = "$dist_size" ] ||
    fail "image sizes differ or cannot be read: reference '$ref_size', distributed '$dist_size'"
oiiotool "$work/ref.exr" "$work/dist.exr" --diff >"$work/diff.txt" 2>&1  # report only: prints "Max error" when they differ
stats=$(oiiotool "$work/ref.exr" "$work/dist.exr" --absdiff --printstats 2>&1) || fail "oiiotool --absdiff failed: $stats"
max_error=$(awk '/Stats Max:/ {m = 0; for (i = 3; i <= 6; i++) if ($i + 0 > m) m = $i + 0; print m}' <<<"$stats")
nans=$(awk '/Stats NanCount:/ {n = 0; for (i = 3; i <= NF; i++) n += $i; print n}' <<<"$stats")
[ -n "$max_error" ] || fail "could not read the max error from oiiotool: $stats"
[ "${nans:-0}" = 0 ] || fail "the difference has $nans NaN values"
awk -v m="$max_error" 'BEGIN { exit !(m <= 1e-4) }' ||
    fail "max error $max_error > 1e-4 between the distributed and the sequential image: $(grep 'Max error' "$work/diff.txt")"

hosts_used=$(printf '%s\n' "${endpoint[@]}" | sed 's#^tcp://##; s#:[0-9]*$##' | sort -u | wc -l)
echo "duration: $(($(date +%s) - start_time)) s"
echo "multihost: 3 renderers, 2 compositors on $hosts_used addresses, max error $max_error: PASS"
cleanup 0
