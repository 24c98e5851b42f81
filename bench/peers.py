#!/usr/bin/env python3
"""peers.py: the same scene rendered by VTK's fixed-point CPU ray caster and by ertvr, interleaved.

    bench/peers.sh [SCENES...] [--ertvr build/bin/ertvr] [--views 24] [--threads 2] [--rounds 3]
                   [--out-dir bench/results/<UTC date>/peers] [--work-dir out/peers]

For every scene (default: bench/scenes/peers-hydrogen-uint8.json, and bench/scenes/peers-ct-head.json when
data/ct-head is there) each round renders the first --views views with VTK (vtkFixedPointVolumeRayCastMapper,
offscreen, --threads threads), then the same views with `ertvr render --sequential --threads N
--png-encoding linear`. It writes peers.json, peers.csv (per scene, round and view: both times, PSNR),
peers.md (median s/frame, ratio ertvr / VTK, PSNR min / median), peers.png (time per view) and, per
scene, view 0 of both renderers and their difference.

What is timed. ertvr: the `wall_ms` of each frame in its stats file, the rendering of that frame only
(no process start-up, no volume load, no PNG writing). VTK: each vtkRenderWindow.Render() of a view, up
to the end of its OpenGL work (WaitForCompletion), after one warm-up Render() per round (which builds
the mapper's 15-bit tables and min/max volume); the read-back of the image is not timed.

The translator (scene file -> VTK pipeline) follows common/camera.cpp and deploy/scenes/README.md:
- Voxels: exported from ertvr itself, so VTK renders exactly the voxels ertvr renders (files of any
  format it reads, and built-in generators). ertvr has no export command for a scene's volume, but its
  launcher ships the voxels to renderers (`--ship-blocks`, proto/README.md message block_data): a stand-in
  renderer here (pyzmq) receives them with one block (1x1x1) and one renderer. They are floats on the wire;
  a file's native type (`ertvr info`) is restored for VTK (exact: the floats came from those integers).
- vtkImageData: origin 0, the scene's spacing, so voxel (i, j, k) sits at (i sx, j sy, k sz) as in ertvr.
  VTK's volume ends at the outer voxel centres, ertvr's half a voxel further: only the outer half voxel
  differs (empty on the scenes here).
- Transfer function: `range` [lo, hi] maps back to raw values lo + v (hi - lo); ertvr clamps the mapped
  value to [0, 1], so the functions are evaluated at 0 and 1 and cut there. Colour and opacity points go to
  vtkColorTransferFunction (RGB) and vtkPiecewiseFunction, clamped outside. ScalarOpacityUnitDistance =
  smallest spacing (ertvr's opacity unit), sample distance = render.step * smallest spacing, linear
  interpolation, no shading unless the scene shades (then VTK's own shading, not comparable in PSNR).
- Camera: orbit azimuth a, elevation e around the box centre: eye = centre + d (cos e cos a, cos e sin a,
  sin e), d = the scene's distance or one box diagonal (orthographic) or halfDiag / sin(fov / 2)
  (perspective); view up = the scene's up (default +z) unless parallel to the view, then the world axis
  least aligned with it; orthographic half height (ParallelScale) = camera.half_height or half the box
  diagonal. Rows are flipped so that row 0 is the top, as in ertvr's PNG.
- Images: 8-bit RGB over the scene's background (linear on both sides).
"""
import argparse
import csv
import datetime
import json
import math
import os
import platform
import shlex
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
HYDROGEN_UINT8 = os.path.join(REPO, "bench", "scenes", "peers-hydrogen-uint8.json")
CT_HEAD = os.path.join(REPO, "bench", "scenes", "peers-ct-head.json")

# Volume files the benchmark makes at run time (never committed): file name -> (source scene whose voxels
# ertvr exports, how they are stored). uint8-range01: v in [0, 1] stored as round(255 v); the scene maps
# it back with "range": [0, 255], so its transfer function stays that of the source scene.
DERIVED_VOLUMES = {
    "hydrogen-256-uint8.nrrd": (os.path.join(REPO, "deploy", "scenes", "hydrogen.json"), "uint8-range01"),
}

WIRE_MAGIC = 0x56545245  # "ERTV"
MSG_SETUP, MSG_BLOCK_DATA = 1, 13
NUMPY_TYPES = {"uint8": np.uint8, "int16": np.int16, "uint16": np.uint16, "float32": np.float32}


def log(text):
    print(f"[peers {time.strftime('%H:%M:%S')}] {text}", flush=True)


# ---------------------------------------------------------------------------------------------- scenes

def load_scene(path):
    with open(path) as f:
        scene = json.load(f)
    scene["_path"] = os.path.abspath(path)
    scene["_dir"] = os.path.dirname(os.path.abspath(path))
    return scene


def scene_views(scene):
    """The views as common/scene.cpp lists them: dicts with kind orbit (azimuth, elevation, distance)
    or look_at (eye, center)."""
    cam = scene["camera"]

    def orbit(o):
        return {"kind": "orbit", "azimuth": float(o.get("azimuth", 0)), "elevation": float(o.get("elevation", 0)),
                "distance": o.get("distance")}

    def look_at(o):
        return {"kind": "look_at", "eye": [float(v) for v in o["eye"]], "center": [float(v) for v in o["center"]]}

    if "orbit" in cam:
        return [orbit(cam["orbit"])]
    if "look_at" in cam:
        return [look_at(cam["look_at"])]
    if "views" in cam:
        return [orbit(v["orbit"]) if "orbit" in v else look_at(v["look_at"]) for v in cam["views"]]
    ring = cam["ring"]
    count = int(ring.get("count", 24))
    return [{"kind": "orbit", "azimuth": float(ring.get("azimuth_start", 0)) + i * 360.0 / count,
             "elevation": float(ring.get("elevation", 0)), "distance": ring.get("distance")} for i in range(count)]


def scene_volume_file(scene):
    vol = scene["volume"]
    return os.path.normpath(os.path.join(scene["_dir"], vol["file"])) if "file" in vol else None


# ------------------------------------------------------------------------------------ voxels from ertvr

class _StandIn:
    """A ROUTER socket standing in for an ertvr service; the launcher connects its DEALER to it."""

    def __init__(self, context):
        import zmq
        self.socket = context.socket(zmq.ROUTER)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.RCVHWM, 0)
        port = self.socket.bind_to_random_port("tcp://127.0.0.1")
        self.endpoint = f"tcp://127.0.0.1:{port}"


class _Reader:
    def __init__(self, data, offset=8):
        self.data, self.pos = data, offset

    def take(self, fmt):
        values = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += struct.calcsize("<" + fmt)
        return values

    def string(self):
        (n,) = self.take("I")
        s = self.data[self.pos:self.pos + n]
        self.pos += n
        return s


# block_data's voxel types (VoxelType: uint8, int16, uint16, float32), little-endian.
VOXEL_DTYPES = {0: "u1", 1: "<i2", 2: "<u2", 3: "<f4"}


def export_voxels(ertvr, scene_path, work_dir, timeout=300):
    """The voxels ertvr renders for the scene, as ertvr's launcher ships them to a renderer: returns
    (values as float32 array [z][y][x], spacing). One stand-in renderer and one stand-in compositor
    receive the setup and the block_data messages; the launcher is then stopped (it waits for a ready
    that never comes)."""
    import zmq
    context = zmq.Context()
    renderer, compositor = _StandIn(context), _StandIn(context)
    os.makedirs(work_dir, exist_ok=True)
    cluster = os.path.join(work_dir, "export-cluster.json")
    with open(cluster, "w") as f:
        json.dump({"renderers": [renderer.endpoint], "compositors": [compositor.endpoint]}, f)
    cmd = [ertvr, "render", scene_path, "--cluster", cluster, "--ship-blocks", "--blocks", "1x1x1", "--tiles", "1x1",
           "--views", "1", "--timeout", str(timeout), "--out", os.path.join(work_dir, "export-unused.png"),
           "--log-level", "error"]
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    dims = spacing = volume = None
    filled = 0
    poller = zmq.Poller()
    poller.register(renderer.socket, zmq.POLLIN)
    poller.register(compositor.socket, zmq.POLLIN)
    deadline = time.time() + timeout
    try:
        while volume is None or filled < volume.size:
            if launcher.poll() is not None:
                out, err = launcher.communicate()
                raise RuntimeError(f"ertvr exited ({launcher.returncode}) before shipping the voxels: "
                                   f"{err.decode(errors='replace').strip() or out.decode(errors='replace').strip()}")
            if time.time() > deadline:
                raise RuntimeError("no voxels from ertvr within the timeout")
            for sock, _ in poller.poll(500):
                frames = sock.recv_multipart()
                if sock is not renderer.socket:
                    continue  # the compositor's setup and heartbeats
                payload = frames[-1]
                magic, version, kind = struct.unpack_from("<IHH", payload, 0)
                if magic != WIRE_MAGIC:
                    raise RuntimeError("not an ertvr message on the renderer socket")
                if kind == MSG_SETUP:
                    r = _Reader(payload)
                    r.take("BI")
                    r.string()
                    r.string()
                    dims = r.take("3i")
                    spacing = r.take("3d")
                    volume = np.zeros((dims[2], dims[1], dims[0]), dtype=np.float32)
                elif kind == MSG_BLOCK_DATA:
                    if volume is None:
                        raise RuntimeError("block_data before setup")
                    r = _Reader(payload)
                    r.take("I")
                    lo, hi = r.take("3i"), r.take("3i")
                    _source_type, stored_type = r.take("BB")  # the values in the file's type (VoxelType)
                    (count,) = r.take("I")
                    shape = (hi[2] - lo[2], hi[1] - lo[1], hi[0] - lo[0])
                    if count != shape[0] * shape[1] * shape[2] or stored_type not in VOXEL_DTYPES:
                        raise RuntimeError(f"block_data: {count} values of type {stored_type} for box {lo}..{hi}"
                                           f" (protocol version {version})")
                    values = np.frombuffer(payload, dtype=VOXEL_DTYPES[stored_type], count=count,
                                           offset=r.pos).reshape(shape).astype(np.float32)
                    volume[lo[2]:hi[2], lo[1]:hi[1], lo[0]:hi[0]] = values
                    filled += count
    finally:
        if launcher.poll() is None:
            launcher.terminate()
            try:
                launcher.wait(10)
            except subprocess.TimeoutExpired:
                launcher.kill()
                launcher.wait()
        for s in (renderer.socket, compositor.socket):
            s.close(0)
        context.term()
    if filled != volume.size:
        raise RuntimeError(f"ertvr shipped {filled} voxels of {volume.size} (overlapping boxes?)")
    return volume, tuple(spacing)


def raw_values_scene(scene, work_dir):
    """A copy of the scene without its `range` (which ertvr applies before it ships voxels), its file path
    absolute: what ertvr exports for it are then the file's own values."""
    copy = {k: v for k, v in scene.items() if not k.startswith("_")}
    copy["volume"] = dict(scene["volume"])
    copy["volume"].pop("range", None)
    if "file" in copy["volume"]:
        copy["volume"]["file"] = scene_volume_file(scene)
    os.makedirs(work_dir, exist_ok=True)
    path = os.path.join(work_dir, "export-scene.json")
    with open(path, "w") as f:
        json.dump(copy, f, indent=1)
    return path


def native_type(ertvr, scene):
    """The voxel type ertvr reads from the scene's volume (generators are float)."""
    vol = scene["volume"]
    if "generator" in vol:
        return "float32"
    if "raw" in vol:
        return vol["raw"]["type"]
    out = subprocess.run([ertvr, "info", scene_volume_file(scene)], check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.startswith("type:"):
            return line.split()[1]
    raise RuntimeError("ertvr info printed no type")


def write_nrrd(path, values, spacing):
    """Attached-header raw NRRD, x fastest (values is [z][y][x])."""
    names = {np.dtype(np.uint8): "uint8", np.dtype(np.int16): "int16", np.dtype(np.uint16): "uint16",
             np.dtype(np.float32): "float"}
    header = ("NRRD0004\n# Written by bench/peers.py\n"
              f"type: {names[values.dtype]}\ndimension: 3\n"
              f"sizes: {values.shape[2]} {values.shape[1]} {values.shape[0]}\n"
              f"spacings: {spacing[0]!r} {spacing[1]!r} {spacing[2]!r}\n"
              "endian: little\nencoding: raw\n\n")
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(header.encode())
        f.write(np.ascontiguousarray(values).astype(values.dtype.newbyteorder("<")).tobytes())
    os.replace(tmp, path)


def prepare_derived(ertvr, scene, work_dir):
    """Makes the scene's volume file if it is one the benchmark derives (DERIVED_VOLUMES) and missing."""
    path = scene_volume_file(scene)
    if path is None or os.path.exists(path):
        return
    name = os.path.basename(path)
    if name not in DERIVED_VOLUMES:
        raise FileNotFoundError(f"{scene['_path']}: volume {path} is missing (deploy/fetch-datasets.sh fetches the CT data)")
    source, how = DERIVED_VOLUMES[name]
    log(f"making {path} from the voxels ertvr renders for {os.path.relpath(source, REPO)} ({how})")
    values, spacing = export_voxels(ertvr, source, work_dir)
    assert how == "uint8-range01"
    lo, hi = float(values.min()), float(values.max())
    if lo < 0 or hi > 1:
        raise RuntimeError(f"expected values in [0, 1], got [{lo}, {hi}]")
    quantised = np.clip(np.rint(values * 255.0), 0, 255).astype(np.uint8)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    write_nrrd(path, quantised, spacing)
    log(f"  {values.shape[2]}x{values.shape[1]}x{values.shape[0]} uint8, {int((quantised > 0).sum())} non-zero voxels")


# ----------------------------------------------------------------------------------------- translator

def tf_eval(points, x):
    """ertvr's transfer function at x: piecewise linear, clamped outside the first and last point."""
    if x <= points[0]["value"]:
        p = points[0]
        return list(p["color"]) + [p["opacity"]]
    for a, b in zip(points, points[1:]):
        if x <= b["value"]:
            f = (x - a["value"]) / (b["value"] - a["value"])
            return [ca + f * (cb - ca) for ca, cb in zip(list(a["color"]) + [a["opacity"]], list(b["color"]) + [b["opacity"]])]
    p = points[-1]
    return list(p["color"]) + [p["opacity"]]


def tf_points_raw(scene):
    """Control points (raw value, r, g, b, opacity) in the volume's own units."""
    points = scene["transfer_function"]["points"]
    rng = scene["volume"].get("range")
    if rng is None:
        return [(p["value"], *p["color"], p["opacity"]) for p in points]
    lo, hi = float(rng[0]), float(rng[1])
    xs = sorted({0.0, 1.0} | {float(p["value"]) for p in points if 0.0 < p["value"] < 1.0})
    return [(lo + x * (hi - lo), *tf_eval(points, x)) for x in xs]


def boundary_visible(values, points):
    """Whether any voxel on the volume's faces gets a non-zero opacity."""
    xs = np.array([p[0] for p in points], dtype=np.float64)
    alphas = np.array([p[4] for p in points], dtype=np.float64)
    faces = [values[0], values[-1], values[:, 0], values[:, -1], values[:, :, 0], values[:, :, -1]]
    return any(np.interp(np.unique(f).astype(np.float64), xs, alphas).max() > 0 for f in faces)


def volume_box(dims, spacing):
    lo = [-0.5 * s for s in spacing]
    hi = [(n - 0.5) * s for n, s in zip(dims, spacing)]
    return lo, hi


def camera_for(scene, view, dims, spacing):
    """ertvr's Camera::fromView (common/camera.cpp): eye, focal point, view up, projection, half height or fov."""
    cam = scene["camera"]
    lo, hi = volume_box(dims, spacing)
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    half_diag = 0.5 * math.dist(lo, hi)
    perspective = cam.get("projection", "orthographic") == "perspective"
    fov = float(cam.get("fov", 30))
    if view["kind"] == "orbit":
        fit = half_diag / math.sin(math.radians(fov) / 2) if perspective else 2.0 * half_diag
        d = float(view["distance"]) if view.get("distance") is not None else fit
        az, el = math.radians(view["azimuth"]), math.radians(view["elevation"])
        eye = [centre[0] + d * math.cos(el) * math.cos(az), centre[1] + d * math.cos(el) * math.sin(az),
               centre[2] + d * math.sin(el)]
        target = centre
    else:
        eye, target = view["eye"], view["center"]
    fwd = np.subtract(target, eye)
    fwd /= np.linalg.norm(fwd)
    up = np.array(cam.get("up", [0, 0, 1]), dtype=float)
    up /= np.linalg.norm(up)
    if np.linalg.norm(np.cross(fwd, up)) <= 1e-6:
        ax, ay, az_ = abs(fwd[0]), abs(fwd[1]), abs(fwd[2])
        up = np.array([1.0, 0, 0]) if ax <= ay and ax <= az_ else (np.array([0, 1.0, 0]) if ay <= az_ else np.array([0, 0, 1.0]))
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    return {"eye": list(map(float, eye)), "target": list(map(float, target)), "up": list(map(float, true_up)),
            "perspective": perspective, "fov": fov,
            "half_height": float(cam.get("half_height", half_diag)), "half_diag": half_diag, "centre": centre}


class VtkScene:
    """One scene's VTK pipeline: image data, properties, mapper, an offscreen window of the scene's size."""

    def __init__(self, vtk, scene, values, spacing, threads, value_scale=1):
        from vtkmodules.util import numpy_support
        self.vtk, self.scene = vtk, scene
        self.dims = (values.shape[2], values.shape[1], values.shape[0])
        self.spacing = spacing
        points = [(x * value_scale, *rest) for x, *rest in tf_points_raw(scene)]
        # ertvr's box reaches half a voxel beyond the outer voxel centres, VTK's ends at them. Where the
        # outer voxels are visible, VTK gets one more layer of voxels on every side, copies of the outer
        # ones (ertvr clamps its interpolation at the edges: the same values), cropped to ertvr's box.
        self.padded = boundary_visible(values, points)
        lo, hi = volume_box(self.dims, spacing)
        if self.padded:
            values = np.pad(values, 1, mode="edge")
        image = vtk.vtkImageData()
        image.SetDimensions(values.shape[2], values.shape[1], values.shape[0])
        image.SetSpacing(*spacing)
        image.SetOrigin(*([-s for s in spacing] if self.padded else [0, 0, 0]))
        self._flat = np.ascontiguousarray(values).ravel()  # x fastest, as VTK's point order
        array = numpy_support.numpy_to_vtk(self._flat, deep=1)
        array.SetName("scalars")
        image.GetPointData().SetScalars(array)
        self.image = image

        render = scene.get("render", {})
        smallest = min(spacing)
        opacity, colour = vtk.vtkPiecewiseFunction(), vtk.vtkColorTransferFunction()
        colour.SetColorSpaceToRGB()
        for x, r, g, b, a in points:
            opacity.AddPoint(x, a)
            colour.AddRGBPoint(x, r, g, b)
        opacity.ClampingOn()
        colour.ClampingOn()
        prop = vtk.vtkVolumeProperty()
        prop.SetColor(colour)
        prop.SetScalarOpacity(opacity)
        prop.SetScalarOpacityUnitDistance(smallest)
        prop.SetInterpolationType(vtk.VTK_NEAREST_INTERPOLATION if render.get("interpolation") == "nearest"
                                  else vtk.VTK_LINEAR_INTERPOLATION)
        shading = render.get("effects", {}).get("shading", False)
        if shading:
            params = shading if isinstance(shading, dict) else {}
            prop.ShadeOn()
            prop.SetAmbient(params.get("ambient", 0.3))
            prop.SetDiffuse(params.get("diffuse", 0.7))
            prop.SetSpecular(params.get("specular", 0.2))
            prop.SetSpecularPower(params.get("shininess", 32))
        else:
            prop.ShadeOff()

        mapper = vtk.vtkFixedPointVolumeRayCastMapper()
        mapper.SetInputData(image)
        mapper.SetBlendModeToComposite()
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetLockSampleDistanceToInputSpacing(0)
        mapper.SetSampleDistance(float(render.get("step", 1.0)) * smallest)
        mapper.SetInteractiveSampleDistance(float(render.get("step", 1.0)) * smallest)
        mapper.SetImageSampleDistance(1.0)
        mapper.SetNumberOfThreads(threads)
        if self.padded:
            mapper.CroppingOn()
            mapper.SetCroppingRegionFlagsToSubVolume()
            mapper.SetCroppingRegionPlanes(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])
        self.mapper = mapper

        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(prop)
        renderer = vtk.vtkRenderer()
        renderer.AddVolume(volume)
        bg = scene.get("image", {}).get("background", [0, 0, 0])
        renderer.SetBackground(*bg[:3])
        if shading:  # ertvr's headlight
            renderer.SetLightFollowCamera(1)
        window = vtk.vtkRenderWindow()
        window.SetOffScreenRendering(1)
        window.SetMultiSamples(0)
        window.AddRenderer(renderer)
        self.width = int(scene.get("image", {}).get("width", 512))
        self.height = int(scene.get("image", {}).get("height", 512))
        window.SetSize(self.width, self.height)
        self.renderer, self.window = renderer, window
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        self.grab = grab
        self.views = scene_views(scene)

    def set_view(self, index):
        c = camera_for(self.scene, self.views[index], self.dims, self.spacing)
        camera = self.renderer.GetActiveCamera()
        camera.SetFocalPoint(*c["target"])
        camera.SetPosition(*c["eye"])
        camera.SetViewUp(*c["up"])
        if c["perspective"]:
            camera.ParallelProjectionOff()
            camera.SetViewAngle(c["fov"])
        else:
            camera.ParallelProjectionOn()
            camera.SetParallelScale(c["half_height"])
        # The whole box, from just in front of it (ertvr's rays start at the eye plane) to behind it.
        dist = math.dist(c["eye"], c["target"])
        near = max(dist - 1.01 * c["half_diag"], 1e-3 * c["half_diag"])
        camera.SetClippingRange(near, dist + 1.01 * c["half_diag"])

    def render(self):
        """Renders the current view; returns the seconds until its OpenGL work is done."""
        start = time.perf_counter()
        self.window.Render()
        if hasattr(self.window, "WaitForCompletion"):
            self.window.WaitForCompletion()
        return time.perf_counter() - start

    def pixels(self):
        from vtkmodules.util import numpy_support
        self.grab.Modified()
        self.grab.Update()
        out = self.grab.GetOutput()
        w, h, _ = out.GetDimensions()
        rgb = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]
        return np.ascontiguousarray(rgb[::-1])  # VTK's row 0 is the bottom; ertvr's the top


# --------------------------------------------------------------------------------------------- images

def read_png_rgb(path):
    from PIL import Image
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def write_png(path, rgb):
    from PIL import Image
    Image.fromarray(rgb).save(path)


def psnr(a, b):
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return math.inf if mse == 0 else 10.0 * math.log10(255.0 ** 2 / mse)


def diff_image(a, b, gain=8):
    d = np.abs(a.astype(np.int32) - b.astype(np.int32)).max(axis=2)
    return np.clip(d * gain, 0, 255).astype(np.uint8)


# ------------------------------------------------------------------------------------------- the run

def machine_info():
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"cpu": cpu, "cores": os.cpu_count(), "host": socket.gethostname(), "kernel": platform.release(),
            "load_average_at_start": load}


def binary_info(path):
    import hashlib
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    mtime = datetime.datetime.fromtimestamp(os.path.getmtime(path), datetime.timezone.utc)
    return {"sha256": digest, "modified_utc": mtime.strftime("%Y-%m-%d %H:%M:%S UTC")}


def git_commit():
    try:
        commit = subprocess.run(["git", "-C", REPO, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", REPO, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return commit + (" (work tree modified)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_ertvr(ertvr, scene_path, views, threads, work):
    """One `ertvr render --sequential` of the first `views` views: (per-view seconds, per-view PNG paths)."""
    os.makedirs(work, exist_ok=True)
    out, stats = os.path.join(work, "ertvr.png"), os.path.join(work, "ertvr.stats.json")
    cmd = [ertvr, "render", scene_path, "--sequential", "--threads", str(threads), "--png-encoding", "linear",
           "--views", str(views), "--stats", stats, "--out", out]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")
    with open(stats) as f:
        frames = json.load(f)["frames"]
    times = [fr["wall_ms"] / 1000.0 for fr in frames]
    pngs = [fr["output"] for fr in frames]
    return times, pngs, cmd


def fmt(x, digits=3):
    return "inf" if x == math.inf else f"{x:.{digits}f}"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenes", nargs="*", help="scene files (default: the hydrogen uint8 scene, and the CT head "
                                                  "when data/ct-head is there)")
    parser.add_argument("--ertvr", default=os.path.join(REPO, "build", "bin", "ertvr"))
    parser.add_argument("--views", type=int, default=24, help="the first N views of each scene (default 24: the "
                                                              "ring of 15 degrees in azimuth)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3, help="rounds, each: VTK all views, then ertvr all views")
    parser.add_argument("--out-dir", default=None, help="default bench/results/<UTC date>/peers")
    parser.add_argument("--work-dir", default=os.path.join(REPO, "out", "peers"),
                        help="every view's images and ertvr's stats (default out/peers, not committed)")
    args = parser.parse_args(argv)
    if args.views < 1 or args.threads < 1 or args.rounds < 1:
        parser.error("--views, --threads and --rounds must be at least 1")

    started = datetime.datetime.now(datetime.timezone.utc)
    load_at_start = os.getloadavg()
    out_dir = args.out_dir or os.path.join(REPO, "bench", "results", started.strftime("%Y-%m-%d"), "peers")
    os.makedirs(out_dir, exist_ok=True)
    ertvr = os.path.abspath(args.ertvr)
    if not os.access(ertvr, os.X_OK):
        sys.exit(f"--ertvr: {ertvr} is not an executable (build ertvr first, deploy/launch.sh)")
    scenes = args.scenes or [HYDROGEN_UINT8] + ([CT_HEAD] if os.path.exists(os.path.join(REPO, "data", "ct-head", "ct-head.nhdr")) else [])
    command_line = os.environ.get("ERTVR_PEERS_COMMAND") or shlex.join([sys.argv[0]] + (argv if argv is not None else sys.argv[1:]))

    # VTK: offscreen; its threads and llvmpipe's (which only draws the finished image) to --threads.
    os.environ.setdefault("LP_NUM_THREADS", str(args.threads))
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import vtk
    vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
    vtk.vtkMultiThreader.SetGlobalDefaultNumberOfThreads(args.threads)

    prepared = []
    for path in scenes:
        scene = load_scene(path)
        name = os.path.splitext(os.path.basename(path))[0]
        prepare_derived(ertvr, scene, args.work_dir)
        typ = native_type(ertvr, scene)
        log(f"{name}: exporting the voxels ertvr renders")
        values, spacing = export_voxels(ertvr, raw_values_scene(scene, os.path.join(args.work_dir, name)),
                                        os.path.join(args.work_dir, name))
        if typ != "float32":
            native = values.astype(NUMPY_TYPES[typ])
            if not np.array_equal(native.astype(np.float32), values):
                raise RuntimeError(f"{name}: values are not all {typ}")
            values = native
        views = min(args.views, len(scene_views(scene)))
        vs = VtkScene(vtk, scene, values, spacing, args.threads)
        # A diagnostic, untimed: VTK on the same voxels stored as uint16 (x 128), so that its rounding of the
        # interpolated value to an integer before the transfer-function lookup (256 steps on uint8) is 128x
        # finer; the PSNR against it shows how ertvr and VTK differ apart from that.
        fine = VtkScene(vtk, scene, values.astype(np.uint16) * 128, spacing, args.threads, 128) if typ == "uint8" else None
        log(f"{name}: {vs.dims[0]}x{vs.dims[1]}x{vs.dims[2]} {typ}, spacing {spacing}, {views} views, "
            f"VTK window {vs.window.GetClassName()}")
        prepared.append({"name": name, "path": scene["_path"], "scene": scene, "vtk": vs, "views": views, "type": typ, "fine": fine,
                         "dims": vs.dims, "spacing": spacing})

    rows = []
    ertvr_commands = {}
    gl_info = None
    for rnd in range(args.rounds):
        for p in prepared:
            vs, name = p["vtk"], p["name"]
            work = os.path.join(args.work_dir, name, f"round{rnd}")
            os.makedirs(work, exist_ok=True)
            vs.set_view(0)
            vs.render()  # warm-up: the mapper's tables, its min/max volume, the OpenGL context
            if gl_info is None:
                caps = vs.window.ReportCapabilities()
                gl_info = " | ".join(l.strip() for l in caps.splitlines() if "renderer string" in l or "version string" in l)
            vtk_times, vtk_pngs = [], []
            for v in range(p["views"]):
                vs.set_view(v)
                vtk_times.append(vs.render())
                png = os.path.join(work, f"vtk_{v:02d}.png")
                write_png(png, vs.pixels())
                vtk_pngs.append(png)
            log(f"round {rnd} {name}: VTK median {statistics.median(vtk_times):.3f} s/frame")
            e_times, e_pngs, cmd = run_ertvr(ertvr, p["path"], p["views"], args.threads, work)
            ertvr_commands[name] = shlex.join(cmd)
            log(f"round {rnd} {name}: ertvr median {statistics.median(e_times):.3f} s/frame")
            for v in range(p["views"]):
                a, b = read_png_rgb(e_pngs[v]), read_png_rgb(vtk_pngs[v])
                view = vs.views[v]
                fine_psnr = None
                if p["fine"] is not None and rnd == 0:
                    p["fine"].set_view(v)
                    p["fine"].render()
                    fine_psnr = psnr(a, p["fine"].pixels())
                rows.append({"scene": name, "round": rnd, "view": v,
                             "azimuth": view.get("azimuth"), "elevation": view.get("elevation"),
                             "vtk_s": vtk_times[v], "ertvr_s": e_times[v], "ratio": e_times[v] / vtk_times[v],
                             "psnr_db": psnr(a, b), "max_abs_diff": int(np.abs(a.astype(int) - b.astype(int)).max()), "psnr_vtk_uint16_db": fine_psnr,
                             "ertvr_png": e_pngs[v], "vtk_png": vtk_pngs[v]})

    # View 0 of each scene, both renderers and their difference (x8), beside the tables.
    for p in prepared:
        r0 = [r for r in rows if r["scene"] == p["name"] and r["round"] == 0 and r["view"] == 0][0]
        a, b = read_png_rgb(r0["ertvr_png"]), read_png_rgb(r0["vtk_png"])
        write_png(os.path.join(out_dir, f"{p['name']}_ertvr_00.png"), a)
        write_png(os.path.join(out_dir, f"{p['name']}_vtk_00.png"), b)
        write_png(os.path.join(out_dir, f"{p['name']}_diff8_00.png"), diff_image(a, b))

    summary = []
    for p in prepared:
        rs = [r for r in rows if r["scene"] == p["name"]]
        ps = [r["psnr_db"] for r in rs if r["round"] == 0]
        mv, me = statistics.median(r["vtk_s"] for r in rs), statistics.median(r["ertvr_s"] for r in rs)
        summary.append({"scene": p["name"], "scene_file": os.path.relpath(p["path"], REPO), "dims": list(p["dims"]),
                        "type": p["type"], "spacing": list(p["spacing"]), "views": p["views"],
                        "image": [p["vtk"].width, p["vtk"].height], "step": p["scene"].get("render", {}).get("step", 1.0),
                        "frames_per_renderer": len(rs), "vtk_median_s": mv, "ertvr_median_s": me, "ratio_ertvr_vtk": me / mv,
                        "vtk_min_s": min(r["vtk_s"] for r in rs), "ertvr_min_s": min(r["ertvr_s"] for r in rs),
                        "psnr_min_db": min(ps), "psnr_median_db": statistics.median(ps),
                        "max_abs_diff": max(r["max_abs_diff"] for r in rs if r["round"] == 0),
                        "psnr_vtk_uint16_median_db": statistics.median(fs) if (fs := [r["psnr_vtk_uint16_db"] for r in rs
                                                                                      if r["psnr_vtk_uint16_db"] is not None]) else None})

    finished = datetime.datetime.now(datetime.timezone.utc)
    machine = machine_info()
    machine["load_average_at_end"] = os.getloadavg()
    machine["load_average_at_start"] = load_at_start
    meta = {"date_utc": started.strftime("%Y-%m-%d %H:%M:%S UTC"), "duration_s": round((finished - started).total_seconds(), 1),
            "machine": machine, "git_commit": git_commit(), "command": command_line,
            "ertvr": ertvr, "ertvr_binary": binary_info(ertvr), "ertvr_commands": ertvr_commands, "vtk_version": vtk.vtkVersion.GetVTKVersion(),
            "vtk_window": prepared[0]["vtk"].window.GetClassName() if prepared else None, "opengl": gl_info,
            "threads": args.threads, "rounds": args.rounds, "python": platform.python_version(),
            "timing": {"ertvr": "wall_ms of each frame from ertvr's stats file: the frame's rendering only, "
                                "no process start-up, volume load or PNG writing",
                       "vtk": "vtkRenderWindow.Render() of each view until its OpenGL work completes, after one "
                              "warm-up Render() per round; the image read-back is not timed"},
            "psnr": "8-bit RGB over the scene's background, linear encoding on both sides (ertvr "
                    "--png-encoding linear), ertvr's PNG against VTK's window, over round 0"}
    with open(os.path.join(out_dir, "peers.json"), "w") as f:
        json.dump({"meta": meta, "summary": summary,
                   "frames": [{k: v for k, v in r.items() if not k.endswith("_png")} for r in rows]}, f, indent=1)

    with open(os.path.join(out_dir, "peers.csv"), "w", newline="") as f:
        f.write(f"# {meta['date_utc']}; {meta['machine']['cpu']}, {meta['machine']['cores']} cores; "
                f"commit {meta['git_commit']}; VTK {meta['vtk_version']}\n# {command_line}\n")
        w = csv.writer(f)
        w.writerow(["scene", "round", "view", "azimuth", "elevation", "vtk_s", "ertvr_s", "ratio_ertvr_vtk", "psnr_db",
                    "max_abs_diff", "psnr_vs_vtk_uint16_db"])
        for r in rows:
            w.writerow([r["scene"], r["round"], r["view"], r["azimuth"], r["elevation"], f"{r['vtk_s']:.5f}",
                        f"{r['ertvr_s']:.5f}", f"{r['ratio']:.4f}", fmt(r["psnr_db"], 2), r["max_abs_diff"],
                        "" if r["psnr_vtk_uint16_db"] is None else fmt(r["psnr_vtk_uint16_db"], 2)])

    plot = write_plot(out_dir, prepared, rows)
    md = [f"# ertvr against VTK's fixed-point ray caster", "",
          f"- Date: {meta['date_utc']} ({meta['duration_s']} s)",
          f"- Machine: {meta['machine']['cpu']}, {meta['machine']['cores']} cores ({meta['machine']['host']}, "
          f"load average {', '.join(f'{x:.2f}' for x in meta['machine']['load_average_at_start'])} at the start, "
          f"{', '.join(f'{x:.2f}' for x in meta['machine']['load_average_at_end'])} at the end: the machine is shared, "
          "so the interleaving matters more than the absolute times)",
          f"- Commit: {meta['git_commit']}",
          f"- Command: `{command_line}`",
          f"- VTK {meta['vtk_version']} (PyPI wheel), `vtkFixedPointVolumeRayCastMapper`, {meta['vtk_window']}, "
          f"{args.threads} threads; OpenGL: {gl_info}",
          f"- ertvr: `{next(iter(ertvr_commands.values()), '')}` (per scene); binary built "
          f"{meta['ertvr_binary']['modified_utc']}, sha256 {meta['ertvr_binary']['sha256'][:16]}",
          f"- {args.rounds} rounds, interleaved: each round renders every view with VTK, then with ertvr.",
          "", "Time per frame: ertvr's is the `wall_ms` of each frame in its stats file (the frame's rendering only: "
          "no process start-up, volume load or PNG writing); VTK's is each `Render()` of a view until its OpenGL work "
          "is done, after one warm-up render per round. PSNR: ertvr's 8-bit RGB PNG (`--png-encoding linear`) against "
          "VTK's window, both over the scene's black background, per view of round 0.", "",
          "| scene | volume | image, step | views x rounds | ertvr median s/frame | VTK median s/frame | ertvr / VTK | PSNR min / median (dB) | max abs diff |",
          "|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        md.append(f"| {s['scene']} | {'x'.join(map(str, s['dims']))} {s['type']} | {s['image'][0]}x{s['image'][1]}, "
                  f"{s['step']} | {s['views']} x {args.rounds} | {s['ertvr_median_s']:.4f} | {s['vtk_median_s']:.4f} | "
                  f"{s['ratio_ertvr_vtk']:.3f} | {fmt(s['psnr_min_db'], 1)} / {fmt(s['psnr_median_db'], 1)} | {s['max_abs_diff']} |")
    if any(s["psnr_vtk_uint16_median_db"] is not None for s in summary):
        md += ["", "Untimed diagnostic: VTK's fixed-point caster rounds the interpolated value to an integer before it "
               "looks the transfer function up (VTKKWRCHelper_InterpolateScalar), so on uint8 data its transfer function "
               "is a staircase of 256 steps; ertvr interpolates the value in float (a 4096-node table). PSNR of ertvr's "
               "image against VTK rendering the same voxels stored as uint16 (x 128, points scaled alike), median over "
               "the views of round 0: " + ", ".join(f"{s['scene']} {fmt(s['psnr_vtk_uint16_median_db'], 1)} dB"
                                                    for s in summary if s["psnr_vtk_uint16_median_db"] is not None) + "."]
    md += ["", "Median s/frame per round (ertvr / VTK):", ""]
    for p in prepared:
        per_round = []
        for rnd in range(args.rounds):
            rs = [r for r in rows if r["scene"] == p["name"] and r["round"] == rnd]
            per_round.append(f"{statistics.median(r['ertvr_s'] for r in rs):.4f} / {statistics.median(r['vtk_s'] for r in rs):.4f}")
        md.append(f"- {p['name']}: " + "; ".join(f"round {i}: {t}" for i, t in enumerate(per_round)))
    md += ["", "Per view (medians over the rounds; PSNR of round 0):", ""]
    for p in prepared:
        md += [f"**{p['name']}** (`{os.path.relpath(p['path'], REPO)}`)", "",
               "| view | azimuth | elevation | ertvr s | VTK s | ertvr / VTK | PSNR dB |", "|---|---|---|---|---|---|---|"]
        for v in range(p["views"]):
            rv = [r for r in rows if r["scene"] == p["name"] and r["view"] == v]
            e, t = statistics.median(r["ertvr_s"] for r in rv), statistics.median(r["vtk_s"] for r in rv)
            md.append(f"| {v} | {rv[0]['azimuth']:g} | {rv[0]['elevation']:g} | {e:.4f} | {t:.4f} | {e / t:.3f} | "
                      f"{fmt(rv[0]['psnr_db'], 1)} |")
        md += ["", f"View 0: ertvr `{p['name']}_ertvr_00.png`, VTK `{p['name']}_vtk_00.png`, largest channel "
               f"difference x8 `{p['name']}_diff8_00.png`.", ""]
    if plot:
        md += [f"![time per view]({os.path.basename(plot)})", ""]
    with open(os.path.join(out_dir, "peers.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print("\n".join(md[:len(md)]), flush=True)
    log(f"wrote {out_dir}/peers.md, peers.csv, peers.json" + (", peers.png" if plot else ""))


def write_plot(out_dir, prepared, rows):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, axes = plt.subplots(1, len(prepared), figsize=(6 * len(prepared), 4), squeeze=False)
    for ax, p in zip(axes[0], prepared):
        for key, label, colour in (("ertvr_s", "ertvr --sequential", "tab:blue"), ("vtk_s", "VTK fixed-point", "tab:orange")):
            for rnd in sorted({r["round"] for r in rows}):
                rs = sorted((r for r in rows if r["scene"] == p["name"] and r["round"] == rnd), key=lambda r: r["view"])
                ax.plot([r["azimuth"] for r in rs], [r[key] * 1000 for r in rs], "o-", color=colour, alpha=0.8,
                        ms=3, lw=1, label=label if rnd == 0 else None)
        ax.set_title(f"{p['name']}: {'x'.join(map(str, p['dims']))} {p['type']}, {p['vtk'].width}x{p['vtk'].height}")
        ax.set_xlabel("azimuth (degrees)")
        ax.set_ylabel("ms per frame")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    path = os.path.join(out_dir, "peers.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
