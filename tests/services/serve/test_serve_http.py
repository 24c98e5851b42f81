#!/usr/bin/env python3
"""test_serve_http.py BIN_DIR: `ertvr serve` with real local services over real HTTP.

One session (ERT none, so the distributed image is deterministic and comparable exactly) over a raw
file that is deleted once the session is up: every frame after that proves the renderers read no
voxel again. Frames must equal `ertvr render` of scene files saying the same (camera, transfer
function, image size); bad overrides get 400 with the scene parser's message; concurrent clients get
their own frames; the viewer's WebSocket coalesces a burst; a second session with a token refuses
requests without it (401, no pixel)."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from serve_helpers import (DIMS, SPACING, TRANSFER, Serve, WebSocket, decode_png, lit_pixels, max_difference,  # noqa: E402
                           scene, write_json, write_volume)

BIN = sys.argv[1]
SOURCE = os.path.realpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", ".."))
CLUSTER = ["--renderers", "2", "--compositors", "1", "--blocks", "2x2x2", "--tiles", "4x4"]
failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what, flush=True)
    if not condition:
        failures.append(what)


def reference(work, name, scene_json, *extra):
    """`ertvr render` of a scene file, the same cluster and ERT none: the decoded PNG."""
    path = write_json(os.path.join(work, name + ".json"), scene_json)
    out = os.path.join(work, name + ".png")
    subprocess.run([os.path.join(BIN, "ertvr"), "render", path, "--ert", "none", *CLUSTER, *extra, "--out", out],
                   check=True, capture_output=True, timeout=60)
    with open(out, "rb") as f:
        return decode_png(f.read())


def scene_error(work, scene_json):
    """The message `ertvr render` gives for a bad scene file, without the file's name."""
    path = write_json(os.path.join(work, "bad.json"), scene_json)
    run = subprocess.run([os.path.join(BIN, "ertvr"), "render", path, "--out", os.path.join(work, "bad.png")],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode != 0
    return run.stderr.strip().split(path + ": ", 1)[1]


def expected_overview(voxels):
    lo, hi = min(voxels), max(voxels)
    bins = [0] * 128
    width = (hi - lo) / 128
    for v in voxels:
        bins[min(int((v - lo) / width), 127)] += 1
    return lo, hi, bins


def main():
    work = tempfile.mkdtemp(prefix="serve-http-")
    try:
        live_file = os.path.join(work, "live.raw")
        voxels = write_volume(live_file)
        shutil.copy(live_file, os.path.join(work, "reference.raw"))
        ref = lambda **kw: scene(os.path.join(work, "reference.raw"), **kw)  # noqa: E731
        base = write_json(os.path.join(work, "live.json"), scene(live_file))
        with Serve(BIN, base, "--ert", "none", "--compare-sequential", *CLUSTER) as s:
            os.remove(live_file)  # from here on, a renderer that read a voxel again would fail

            status, _, body = s.request("GET", "/api/volume")
            volume = json.loads(body)
            lo, hi, bins = expected_overview(voxels)
            check(status == 200 and volume["dims"] == list(DIMS) and volume["spacing"] == SPACING and volume["type"] == "uint8",
                  f"/api/volume: dims, spacing and type ({volume['dims']}, {volume['spacing']}, {volume['type']})")
            check(volume["range"] == [lo, hi] and volume["histogram"]["bins"] == bins,
                  f"/api/volume: range [{lo}, {hi}] and the 128-bin histogram counted here")

            first, stats = s.render({})
            check(first[:2] == (64, 48) and lit_pixels(first) > 300, f"the scene's own frame decodes, 64x48, {lit_pixels(first)} lit pixels")
            check(stats["samples"] > 0 and not stats["restyled"] and stats["ert"] == "none", "its stats: N > 0, ERT none, no restyle")

            camera = {"orbit": {"azimuth": 110, "elevation": -25}}
            turned, stats = s.render({"camera": camera})
            expected = reference(work, "camera", ref(camera=camera))
            check(max_difference(turned, expected) <= 1, f"a camera override equals ertvr render of that camera (max diff {max_difference(turned, expected)})")
            check(max_difference(turned, first) > 20, "and differs from the scene's own view")
            check(not stats["restyled"] and stats["blocks_loaded"] == 0, "a new camera is only a new frame")
            check(stats["samples_ratio_to_sequential"] == 1.0 and stats["sequential"]["max_abs_difference"] < 1e-4,
                  f"--compare-sequential: N / N_s = {stats['samples_ratio_to_sequential']} with ERT none, "
                  f"max difference {stats['sequential']['max_abs_difference']:.2g}")

            transfer = {"points": [{"value": 0, "color": [0, 0, 0], "opacity": 0.0},
                                   {"value": 90, "color": [1.0, 0.2, 0.1], "opacity": 0.0},
                                   {"value": 160, "color": [1.0, 1.0, 0.3], "opacity": 0.3}]}
            restyled, stats = s.render({"transfer_function": transfer})
            expected = reference(work, "transfer", ref(transfer=transfer))
            check(stats["restyled"] and stats["blocks_loaded"] == 0, "a transfer function change is a restyle, 0 blocks read")
            check(stats["samples_ratio_to_sequential"] == 1.0 and stats["sequential"]["max_abs_difference"] < 1e-4,
                  "after the restyle: N equals a sequential renderer's built for that transfer function, the image too")
            check(max_difference(restyled, expected) <= 1,
                  f"after the restyle the frame equals a fresh render with that transfer function (max diff {max_difference(restyled, expected)})")
            check(max_difference(restyled, first) > 20, "and differs from the old transfer function's")
            back, stats = s.render({})
            check(stats["restyled"] and max_difference(back, first) <= 1, "back to the scene's transfer function: the first frame again")

            small, stats = s.render({"image": {"width": 32, "height": 24}})
            expected = reference(work, "small", ref(image=(32, 24)))
            check(small[:2] == (32, 24) and max_difference(small, expected) <= 1, "an image size override equals a render of that size")

            # Opaque enough for rays to terminate early: then the mode shows in N.
            opaque = {"points": [{"value": 0, "color": [1, 1, 1], "opacity": 0.0}, {"value": 60, "color": [1, 1, 1], "opacity": 0.6}]}
            global_ert, stats = s.render({"ert": "global", "transfer_function": opaque})
            check(stats["new_setup"] and stats["blocks_loaded"] == 0 and stats["ert"] == "global",
                  "ERT global: a setup of the same blocks, none read")
            none_samples = s.render({"transfer_function": opaque})[1]["samples"]
            check(stats["samples"] < none_samples, f"ERT global renders fewer samples than none ({stats['samples']} < {none_samples})")

            # Bad overrides: 400 and the scene parser's message.
            for overrides, field, file_scene in [
                    ({"render": {"step": -1}}, "render.step", dict(ref(), render={"step": -1})),
                    ({"transfer_function": {"points": [{"value": 1, "color": [1, 0, 0], "opacity": 2}]}},
                     "transfer_function.points[0].opacity",
                     dict(ref(), transfer_function={"points": [{"value": 1, "color": [1, 0, 0], "opacity": 2}]})),
                    ({"render": {"stepp": 1}}, "render: unknown key 'stepp'", dict(ref(), render={"stepp": 1}))]:
                status, head, body = s.request("POST", "/api/render", overrides)
                message = json.loads(body).get("error", "")
                want = "request: " + scene_error(work, file_scene)
                check(status == 400 and message == want and field in message, f"{json.dumps(overrides)}: 400 '{message}'")
            for body, field in [(b"{not json", "request: invalid JSON"), (b'{"volume": {}}', "request: volume: cannot change"),
                                (b'{"image": {"width": 2}}', "request: image.width: 2 pixels for 4 tiles"),
                                (b'{"render": {"macrocell": 4}}', "request: render.macrocell: cannot change"),
                                (b'{"ert": "sometimes"}', "request: ert: expected"), (b'{"view": 3}', "request: view: expected an index below"),
                                (b'{"colour": 1}', "request: unknown key 'colour'")]:
                status, head, reply = s.request("POST", "/api/render", body)
                check(status == 400 and json.loads(reply)["error"].startswith(field) and "image/png" not in head.get("Content-Type", ""),
                      f"{body.decode()}: 400 naming it ({json.loads(reply)['error'][:80]})")

            # Two clients at once, each its own camera, several requests each.
            results = {}

            def client(name, overrides):
                results[name] = [s.render(overrides)[0] for _ in range(3)]
            threads = [threading.Thread(target=client, args=("first", {})),
                       threading.Thread(target=client, args=("turned", {"camera": camera}))]
            for t in threads:
                t.start()
            for t in threads:
                t.join(60)
            check(all(max_difference(f, first) <= 1 for f in results.get("first", [None])) and
                  all(max_difference(f, turned) <= 1 for f in results.get("turned", [None])),
                  "two clients at once: each gets the frames of its own camera")

            # The viewer's channel: a burst of 12 requests is coalesced, the last one is rendered.
            ws = WebSocket(s.port)
            check(ws.status == 101, "WebSocket /api/stream upgrades")
            for i in range(1, 13):
                ws.send({"id": i, "overrides": {"camera": {"orbit": {"azimuth": 10 * i, "elevation": 5}}}})
            frames, deadline = [], time.monotonic() + 30
            while time.monotonic() < deadline and (not frames or frames[-1][0]["id"] != 12):
                frames.append(ws.receive())
            last = decode_png(frames[-1][1])
            expected = s.render({"camera": {"orbit": {"azimuth": 120, "elevation": 5}}})[0]
            check(frames[-1][0]["id"] == 12 and len(frames) < 12 and max_difference(last, expected) <= 1,
                  f"a burst of 12 viewer requests: {len(frames)} frames, the last for request 12 and its camera")
            ws.send({"id": 13, "overrides": {"render": {"step": 0}}})
            stats, png = ws.receive()
            check(stats["id"] == 13 and png is None and stats["error"].startswith("request: render.step"),
                  "a bad viewer request gets its error, no frame")
            ws.close()

            # The Python example of the README, against this session.
            orbit = os.path.join(work, "orbit")
            subprocess.run([sys.executable, os.path.join(SOURCE, "docs", "serve_orbit.py"), f"http://127.0.0.1:{s.port}",
                            "--frames", "3", "--out", orbit], check=True, capture_output=True, timeout=60)
            views = []
            for i in range(3):
                with open(os.path.join(orbit, f"orbit_{i:03d}.png"), "rb") as f:
                    views.append(decode_png(f.read()))
            check(all(lit_pixels(v) > 300 for v in views) and max_difference(views[0], views[1]) > 20,
                  "docs/serve_orbit.py saves an orbit of 3 different frames")

            # Shading on over bricks without the ghost layer it needs: a new setup that reads them again.
            shutil.copy(os.path.join(work, "reference.raw"), live_file)
            shaded, stats = s.render({"render": {"effects": {"shading": True}}})
            expected = reference(work, "shaded", ref(shading=True))
            check(stats["blocks_loaded"] == 8 and max_difference(shaded, expected) <= 1,
                  f"shading on: the 8 blocks read again ({stats['blocks_loaded']}), the frame equals a shaded render")
            # A renderer killed between frames: the next request is rendered by the survivor, the same image.
            children = subprocess.run(["pgrep", "-P", str(s.proc.pid), "-f", "ertvr-render"], capture_output=True, text=True).stdout.split()
            os.kill(int(children[-1]), signal.SIGKILL)
            survived, stats = s.render({"render": {"effects": {"shading": True}}})
            check(len(children) == 2 and stats.get("recoveries") == 1 and max_difference(survived, shaded) <= 1,
                  f"a renderer killed: the session recovers ({stats.get('recoveries')} recovery) and renders the same frame")
            rc = s.stop()
            check(rc == 0, f"SIGTERM ends the session cleanly (exit {rc})")

        with Serve(BIN, write_json(os.path.join(work, "token.json"), ref()), "--token", "s3cret",
                   "--renderers", "1", "--blocks", "1x1x1", "--tiles", "1x1") as s:
            for headers, path in [({}, "/api/render"), ({"Authorization": "Bearer wrong"}, "/api/render"),
                                  ({}, "/api/render?token=wrong"), ({}, "/api/volume"), ({}, "/")]:
                method = "POST" if path.startswith("/api/render") else "GET"
                status, head, body = s.request(method, path, {} if method == "POST" else None, headers)
                check(status == 401 and head["Content-Type"] == "application/json" and b"token" in body,
                      f"{method} {path} {headers or ''}: 401, no pixel")
            image, _ = s.render({}, {"Authorization": "Bearer s3cret"})
            check(lit_pixels(image) > 300, "with the token (Bearer): the frame")
            status, _, body = s.request("GET", "/?token=s3cret")
            check(status == 200 and b"ertvr viewer" in body, "with the token (?token=): the page")
            check(WebSocket(s.port).status != 101 and WebSocket(s.port, "/api/stream?token=s3cret").status == 101,
                  "the WebSocket: refused without the token, upgraded with it")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"{len(failures)} failed" if failures else "all passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
