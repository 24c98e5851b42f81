#!/usr/bin/env bash
# bench/peers.sh [bench/peers.py options]: ertvr against VTK's fixed-point CPU ray caster (issue 14, part 3).
#
# Installs what bench/peers.py needs, then runs it with the arguments given:
#   - apt (Debian 12, as root): python3-venv, and the Mesa EGL stack VTK's PyPI wheel renders offscreen with
#     on a machine without GPU or display (libegl1, libegl-mesa0, libgl1-mesa-dri: llvmpipe); if EGL does not
#     work, libosmesa6 (VTK's OSMesa window); if neither does, xvfb, and the run goes under xvfb-run;
#   - a venv in ~/.cache/ertvr-peers/venv (override with ERTVR_PEERS_VENV) with vtk, numpy, pyzmq, pillow and
#     matplotlib from PyPI.
# ertvr itself must be built (deploy/launch.sh builds it into build/); pass another one with --ertvr PATH.
# Example: bench/peers.sh --ertvr build/bin/ertvr --rounds 1 --views 4
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${ERTVR_PEERS_VENV:-$HOME/.cache/ertvr-peers/venv}"
say() { printf 'peers.sh: %s\n' "$*"; }
die() { printf 'peers.sh: %s\n' "$*" >&2; exit 1; }

SUDO=""
if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null && SUDO="sudo"
fi
APT_UPDATED=0
apt_install() {  # installs the packages of "$@" that are not installed yet
    local missing=()
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    [[ ${#missing[@]} -eq 0 ]] && return 0
    command -v apt-get >/dev/null || die "needs apt-get to install ${missing[*]}"
    say "apt-get install ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    if ! $SUDO apt-get install -y --no-install-recommends "${missing[@]}"; then
        [[ $APT_UPDATED -eq 1 ]] && return 1
        $SUDO apt-get update
        APT_UPDATED=1
        $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
    fi
}

apt_install python3 python3-venv ca-certificates libegl1 libegl-mesa0 libgl1-mesa-dri libgl1

if [[ ! -x "$VENV/bin/python" ]]; then
    say "creating the venv $VENV"
    mkdir -p "$(dirname "$VENV")"
    /usr/bin/python3 -m venv "$VENV" || python3 -m venv "$VENV"
fi
if ! "$VENV/bin/python" -c "import vtk, numpy, zmq, PIL" 2>/dev/null; then
    say "pip install vtk numpy pyzmq pillow matplotlib"
    "$VENV/bin/pip" install --quiet --upgrade pip
    "$VENV/bin/pip" install --quiet vtk numpy pyzmq pillow
    "$VENV/bin/pip" install --quiet matplotlib || say "matplotlib did not install: no plot"
fi
"$VENV/bin/python" -c "import matplotlib" 2>/dev/null || "$VENV/bin/pip" install --quiet matplotlib || true

# Which offscreen window works here: EGL, then OSMesa, then an X window under Xvfb.
probe() {
    "$VENV/bin/python" - <<'EOF' >/dev/null 2>&1
import vtk
w = vtk.vtkRenderWindow()
w.SetOffScreenRendering(1)
w.SetSize(8, 8)
r = vtk.vtkRenderer()
w.AddRenderer(r)
w.Render()
assert w.SupportsOpenGL() and "renderer string" in w.ReportCapabilities()
EOF
}
RUNNER=()
if VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow probe; then
    export VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow
    say "VTK renders offscreen through EGL (Mesa llvmpipe)"
else
    apt_install libosmesa6 || true
    if VTK_DEFAULT_OPENGL_WINDOW=vtkOSOpenGLRenderWindow probe; then
        export VTK_DEFAULT_OPENGL_WINDOW=vtkOSOpenGLRenderWindow
        say "EGL failed; VTK renders offscreen through OSMesa"
    else
        apt_install xvfb xauth libglx-mesa0 libx11-6 libxrender1 libxt6 || die "cannot install xvfb"
        unset VTK_DEFAULT_OPENGL_WINDOW || true
        RUNNER=(xvfb-run -a -s "-screen 0 1024x1024x24")
        say "EGL and OSMesa failed; VTK runs under Xvfb"
    fi
fi

cd "$ROOT"
ERTVR_PEERS_COMMAND="bench/peers.sh$(printf ' %q' "$@")"
export ERTVR_PEERS_COMMAND
exec "${RUNNER[@]}" "$VENV/bin/python" "$ROOT/bench/peers.py" "$@"
