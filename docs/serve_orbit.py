#!/usr/bin/env python3
"""serve_orbit.py URL [--token TOKEN] [--frames 24] [--elevation 20] [--out DIR]: drives a running
`ertvr serve` session with the standard library alone and saves an orbit of PNGs.

    build/bin/ertvr serve deploy/scenes/hydrogen.json --renderers 2 --compositors 1 &
    python3 docs/serve_orbit.py http://127.0.0.1:8080 --frames 24 --out out/orbit

Each frame is one POST /api/render whose JSON body overrides the scene's camera; the frame's stats
come back in the X-Ertvr-Stats header. The volume stays loaded in the renderers between frames."""
import argparse
import json
import os
import sys
import urllib.error
import urllib.request


def render(url, overrides, token):
    request = urllib.request.Request(url.rstrip("/") + "/api/render", data=json.dumps(overrides).encode(),
                                     headers={"Content-Type": "application/json"}, method="POST")
    if token:
        request.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            return response.read(), json.loads(response.headers["X-Ertvr-Stats"])
    except urllib.error.HTTPError as e:  # 400: a bad override, named; 401: the token; 503: the services
        sys.exit(f"{url}: HTTP {e.code}: {json.loads(e.read()).get('error')}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("url")
    parser.add_argument("--token", default=os.environ.get("ERTVR_TOKEN"))
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--elevation", type=float, default=20)
    parser.add_argument("--out", default="out/orbit")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for i in range(args.frames):
        azimuth = 360.0 * i / args.frames
        png, stats = render(args.url, {"camera": {"orbit": {"azimuth": azimuth, "elevation": args.elevation}}}, args.token)
        path = os.path.join(args.out, f"orbit_{i:03d}.png")
        with open(path, "wb") as f:
            f.write(png)
        print(f"{path}: azimuth {azimuth:5.1f}, {stats['frame_ms']:.1f} ms, N = {stats['samples']}")


if __name__ == "__main__":
    main()
