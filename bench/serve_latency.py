#!/usr/bin/env python3
"""serve_latency.py [--scene deploy/scenes/ct-head.json] [--renderers 2] [--compositors 1] [--out DIR]:
what a live session (`ertvr serve`) costs against batch runs of `ertvr render`, on this machine.

Measures: the session's setup; a full-size frame over HTTP (POST /api/render, client round trip and
the frame itself) against the batch frame time of the same view (`ertvr render`, median of 3 runs);
frames per second reaching a WebSocket client that sends a new camera every 16 ms at half size (a
drag), and the full-size frame after the drag stops; a transfer-function change (a restyle: no block
read) against a camera-only frame and against a fresh setup. Writes serve.md and serve.json."""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.realpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "services", "serve"))
from serve_helpers import Serve, WebSocket  # noqa: E402


def batch(bin_dir, scene, cluster, work):
    """Median frame and setup ms of 3 runs of ertvr render."""
    frames, setups = [], []
    for i in range(3):
        out = os.path.join(work, f"batch{i}.png")
        subprocess.run([os.path.join(bin_dir, "ertvr"), "render", scene, *cluster, "--out", out], check=True,
                       capture_output=True, timeout=300)
        with open(os.path.join(work, f"batch{i}.stats.json")) as f:
            stats = json.load(f)
        frames.append(stats["frames"][0]["wall_ms"])
        setups.append(stats["setup_ms"])
    return statistics.median(frames), statistics.median(setups)


def timed_post(serve, overrides):
    """Client round trip in ms (the PNG received, not decoded) and the frame's stats."""
    begin = time.monotonic()
    status, head, png = serve.request("POST", "/api/render", overrides)
    elapsed = (time.monotonic() - begin) * 1000
    assert status == 200 and png[:4] == b"\x89PNG", (status, png[:200])
    return elapsed, json.loads(head["X-Ertvr-Stats"])


def drag(serve, width, height, seconds):
    """A client that sends a camera every 16 ms at half size for `seconds`; frames per second received,
    then the ms from the drag's end to the full-size frame."""
    ws = WebSocket(serve.port)
    received, stop = [], threading.Event()

    def read():
        while not stop.is_set() or not received or received[-1][0]["id"] != last_id[0]:
            stats, _ = ws.receive()
            received.append((stats, time.monotonic()))
    last_id = [0]
    reader = threading.Thread(target=read)
    reader.start()
    begin, i = time.monotonic(), 0
    while time.monotonic() - begin < seconds:
        i += 1
        ws.send({"id": i, "overrides": {"camera": {"orbit": {"azimuth": 90 + i * 0.5, "elevation": 10}},
                                        "image": {"width": width // 2, "height": height // 2}}})
        time.sleep(0.016)
    drag_end = time.monotonic()
    half_frames = sum(1 for s, t in received if t <= drag_end)
    i += 1
    last_id[0] = i
    ws.send({"id": i, "overrides": {"camera": {"orbit": {"azimuth": 90 + i * 0.5, "elevation": 10}}}})
    stop.set()
    reader.join(60)
    ws.close()
    rest_ms = (received[-1][1] - drag_end) * 1000
    return half_frames / (drag_end - begin), rest_ms, i - 1


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", default=os.path.join(ROOT, "deploy/scenes/ct-head.json"))
    parser.add_argument("--renderers", default="2")
    parser.add_argument("--compositors", default="1")
    parser.add_argument("--bin", default=os.path.join(ROOT, "build/bin"))
    parser.add_argument("--out", default=os.path.join(ROOT, "bench/results", time.strftime("%Y-%m-%d"), "serve"))
    args = parser.parse_args()
    cluster = ["--renderers", args.renderers, "--compositors", args.compositors]
    os.makedirs(args.out, exist_ok=True)
    with open(args.scene) as f:
        scene = json.load(f)
    width, height = scene["image"]["width"], scene["image"]["height"]
    work = tempfile.mkdtemp(prefix="serve-bench-")
    batch_frame, batch_setup = batch(args.bin, args.scene, cluster, work)

    started = time.monotonic()
    with Serve(args.bin, args.scene, *cluster) as serve:
        session_start_ms = (time.monotonic() - started) * 1000
        timed_post(serve, {})  # warm
        posts = [timed_post(serve, {"camera": {"orbit": {"azimuth": 90 + 15 * k, "elevation": 0}}}) for k in range(10)]
        post_round_trip = statistics.median(p[0] for p in posts)
        post_frame = statistics.median(p[1]["frame_ms"] for p in posts)
        post_encode = statistics.median(p[1]["encode_ms"] for p in posts)
        fps, rest_ms, sent = drag(serve, width, height, 4.0)
        points = scene["transfer_function"]["points"]
        changed = [dict(p, opacity=min(1.0, p["opacity"] * 0.5)) for p in points]
        tf_round_trip, tf_stats = timed_post(serve, {"transfer_function": {"points": changed}})
        camera_only = statistics.median(timed_post(serve, {"transfer_function": {"points": changed},
                                                           "camera": {"orbit": {"azimuth": 90 + k, "elevation": 0}}})[0]
                                        for k in range(3))
    result = {
        "scene": os.path.relpath(args.scene, ROOT), "renderers": int(args.renderers), "compositors": int(args.compositors),
        "image": [width, height], "machine_cores": os.cpu_count(),
        "batch_frame_ms": batch_frame, "batch_setup_ms": batch_setup, "session_start_ms": session_start_ms,
        "post_round_trip_ms": post_round_trip, "post_frame_ms": post_frame, "post_encode_ms": post_encode,
        "drag_fps_half_size": fps, "drag_requests_sent": sent, "rest_full_frame_ms": rest_ms,
        "tf_change_round_trip_ms": tf_round_trip, "tf_change_restyle_ms": tf_stats["restyle_ms"],
        "tf_change_blocks_loaded": tf_stats["blocks_loaded"], "camera_only_round_trip_ms": camera_only,
    }
    with open(os.path.join(args.out, "serve.json"), "w") as f:
        json.dump(result, f, indent=2)
    md = f"""# ertvr serve against batch runs

`bench/serve_latency.py --scene {result['scene']} --renderers {args.renderers} --compositors {args.compositors}`,
{width}x{height}, {os.cpu_count()} cores (shared). Times in ms; medians where repeated.

| what | ms |
|---|---|
| batch `ertvr render`: setup (services, volume, bricks) | {batch_setup:.0f} |
| batch `ertvr render`: the frame | {batch_frame:.1f} |
| session start (histogram read, services, setup) to serving | {session_start_ms:.0f} |
| POST /api/render, full size: the frame | {post_frame:.1f} |
| POST /api/render, full size: PNG encoding | {post_encode:.1f} |
| POST /api/render, full size: client round trip (frame, PNG, HTTP) | {post_round_trip:.1f} ({post_round_trip / batch_frame:.2f}x the batch frame) |
| drag over the WebSocket, half size, a camera every 16 ms | {fps:.1f} frames/s ({sent} requests sent in 4 s, coalesced) |
| full-size frame after the drag stops, from the last move | {rest_ms:.1f} ({rest_ms / batch_frame:.2f}x the batch frame) |
| transfer-function change (restyle, {tf_stats['blocks_loaded']} blocks read): round trip | {tf_round_trip:.1f} (restyle itself {tf_stats['restyle_ms']:.1f}) |
| camera-only frame after it: round trip | {camera_only:.1f} |
| a fresh setup instead (batch setup + frame) | {batch_setup + batch_frame:.0f} |
"""
    with open(os.path.join(args.out, "serve.md"), "w") as f:
        f.write(md)
    print(md)


if __name__ == "__main__":
    main()
