#!/usr/bin/env python3
"""test_viewer_browser.py BIN_DIR [--screenshot FILE]: the viewer page in Debian's headless Chromium,
driven through the DevTools protocol over --remote-debugging-pipe (the standard library only).

Opens the page of an `ertvr serve` session (with a token, as a remote user would), waits for a frame,
then drags the image, drags a transfer-function point and toggles shading, and after each checks that
a new frame arrived and differs from the one before (the canvas's own pixels); a drag gives reduced
frames first and the full size once the pointer rests. Then the server goes away (the page must say
so) and comes back on the same port (the page must reconnect and draw again). Exit 77 (skipped) when
Chromium is not installed or cannot start here."""
import base64
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from serve_helpers import Serve, scene, write_json, write_volume  # noqa: E402

BIN = sys.argv[1]
SCREENSHOT = sys.argv[sys.argv.index("--screenshot") + 1] if "--screenshot" in sys.argv else None
TOKEN = "viewer-test-token"
CLUSTER = ["--renderers", "2", "--compositors", "1", "--blocks", "2x2x2", "--tiles", "4x4", "--token", TOKEN]
failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what, flush=True)
    if not condition:
        failures.append(what)


class Browser:
    """Chromium with the DevTools protocol on fds 3 (commands in) and 4 (answers out), NUL-separated."""

    def __init__(self, profile):
        chromium = shutil.which("chromium") or shutil.which("chromium-browser")
        if not chromium:
            print("SKIP: chromium is not installed (apt-get install chromium)")
            sys.exit(77)
        commands_read, self.commands = os.pipe()
        self.answers, answers_write = os.pipe()

        def fds():
            os.dup2(commands_read, 3)
            os.dup2(answers_write, 4)
        self.proc = subprocess.Popen(
            [chromium, "--headless=new", "--remote-debugging-pipe", "--no-sandbox", "--disable-gpu",
             "--no-first-run", "--no-default-browser-check", f"--user-data-dir={profile}", "--window-size=1000,640",
             "about:blank"],
            preexec_fn=fds, close_fds=False, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        os.close(commands_read)
        os.close(answers_write)
        self.next_id, self.buffer, self.session = 1, b"", None
        try:
            target = self.call("Target.createTarget", {"url": "about:blank"}, timeout=20)["targetId"]
        except (RuntimeError, TimeoutError, OSError) as e:
            print(f"SKIP: chromium cannot start here: {e}: {self.proc.stderr.read1(2000).decode(errors='replace') if self.proc.poll() is not None else ''}")
            self.close()
            sys.exit(77)
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        self.call("Page.enable")
        self.call("Runtime.enable")

    def call(self, method, params=None, timeout=20):
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if self.session:
            message["sessionId"] = self.session
        self.next_id += 1
        os.write(self.commands, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            while b"\0" in self.buffer:
                raw, self.buffer = self.buffer.split(b"\0", 1)
                answer = json.loads(raw)
                if answer.get("id") == message["id"]:
                    if "error" in answer:
                        raise RuntimeError(f"{method}: {answer['error']}")
                    return answer["result"]
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.answers], [], [], left)[0]:
                raise TimeoutError(f"{method}: no answer within {timeout} s")
            chunk = os.read(self.answers, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self.buffer += chunk

    def evaluate(self, expression):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression, what, timeout=20):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(0.1)
        raise TimeoutError(f"waited {timeout} s for {what}")

    def mouse(self, kind, x, y, buttons=1):
        self.call("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left",
                                               "buttons": buttons, "clickCount": 1})

    def drag(self, x0, y0, dx, dy, steps=12):
        self.mouse("mousePressed", x0, y0)
        for i in range(1, steps + 1):
            self.mouse("mouseMoved", x0 + dx * i / steps, y0 + dy * i / steps)
            time.sleep(0.03)
        self.mouse("mouseReleased", x0 + dx, y0 + dy, buttons=0)

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)


# The canvas's own pixels: how many are lit, and a fingerprint to tell frames apart.
CANVAS = """(() => { const c = document.getElementById('frame');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let lit = 0, print = 0;
  for (let i = 0; i < d.length; i += 4) { const v = d[i] + d[i + 1] + d[i + 2]; if (v > 24) lit++; print = (print * 31 + v) % 1000000007; }
  return {lit, print, frames: window.ertvr.frames}; })()"""


def centre(browser, element_id):
    r = browser.evaluate(f"(() => {{ const r = document.getElementById('{element_id}').getBoundingClientRect(); "
                         "return [r.left + r.width / 2, r.top + r.height / 2]; })()")
    return r[0], r[1]


def next_frame(browser, before, what, settle=0.6):
    """Waits for frames after `before` and for the page to settle (no new frame for `settle` s)."""
    browser.wait_for(f"window.ertvr.frames > {before['frames']}", what)
    last, still = browser.evaluate(CANVAS), time.monotonic()
    while time.monotonic() - still < settle:
        time.sleep(0.1)
        now = browser.evaluate(CANVAS)
        if now["frames"] != last["frames"]:
            last, still = now, time.monotonic()
    return last


def main():
    work = tempfile.mkdtemp(prefix="viewer-browser-")
    browser = serve = None
    try:
        write_volume(os.path.join(work, "v.raw"))
        scene_file = write_json(os.path.join(work, "v.json"), scene(os.path.join(work, "v.raw"), image=(128, 128)))
        serve = Serve(BIN, scene_file, *CLUSTER)
        port = serve.port
        browser = Browser(os.path.join(work, "profile"))
        browser.call("Page.navigate", {"url": f"http://127.0.0.1:{port}/?token={TOKEN}"})
        browser.wait_for("window.ertvr && window.ertvr.frames >= 1", "the first frame")
        first = next_frame(browser, {"frames": 0}, "the first frame")
        check(first["lit"] > 1000, f"the page shows a frame ({first['lit']} lit pixels of 512x512)")
        status = browser.evaluate("document.getElementById('status').textContent")
        check("N = " in status and "N/N_s" in status and "frames/s" in status, f"the status line: {status!r}")

        sizes_before = browser.evaluate("window.ertvr.sizes.length")
        x, y = centre(browser, "frame")
        browser.drag(x, y, 80, 30)
        dragged = next_frame(browser, first, "a frame after the drag")
        sizes = browser.evaluate("window.ertvr.sizes")[sizes_before:]
        check(dragged["print"] != first["print"], "drag to orbit: a new frame, different from the one before")
        check("64x64" in sizes and sizes[-1] == "128x128", f"reduced frames while dragging, the full size at rest ({sizes})")

        before_opacity = browser.evaluate("state.points[2].opacity")
        px, py = browser.evaluate("(() => { const r = tfCanvas.getBoundingClientRect(); const p = state.points[2]; "
                                  "return [r.left + tfX(p.value), r.top + tfY(p.opacity)]; })()")
        browser.drag(px, py, 0, -50, steps=6)
        edited = next_frame(browser, dragged, "a frame after the transfer-function edit")
        after_opacity = browser.evaluate("state.points[2].opacity")
        check(after_opacity > before_opacity and edited["print"] != dragged["print"],
              f"dragging a transfer-function point up: opacity {before_opacity:.3f} -> {after_opacity:.3f}, a new frame")
        stats = browser.evaluate("window.ertvr.lastStats")
        check(stats["restyled"] and stats["blocks_loaded"] == 0, "the edit was a restyle: no block read again")

        sx, sy = centre(browser, "shading")
        browser.mouse("mousePressed", sx, sy)
        browser.mouse("mouseReleased", sx, sy, buttons=0)
        shaded = next_frame(browser, edited, "a frame after turning shading on")
        check(browser.evaluate("state.shading") and shaded["print"] != edited["print"],
              "the shading toggle: a new frame, different from the unshaded one")
        if SCREENSHOT:
            shot = browser.call("Page.captureScreenshot", {"format": "png"})["data"]
            with open(SCREENSHOT, "wb") as f:
                f.write(base64.b64decode(shot))
            print(f"screenshot -> {SCREENSHOT}")

        serve.stop()
        notice = browser.wait_for("!window.ertvr.connected && !document.getElementById('connection').hidden && "
                                  "document.getElementById('connection').textContent", "the page to notice the server left")
        check("reconnecting" in notice, f"server gone: the page says so ({notice!r})")
        frames = browser.evaluate("window.ertvr.frames")
        serve = Serve(BIN, scene_file, *CLUSTER, http=f"127.0.0.1:{port}")
        browser.wait_for(f"window.ertvr.connected && window.ertvr.frames > {frames}", "a frame after reconnecting", timeout=30)
        check(browser.evaluate("document.getElementById('connection').hidden"), "server back: the page reconnects, draws and clears the notice")
    finally:
        if browser:
            browser.close()
        if serve:
            serve.stop()
        shutil.rmtree(work, ignore_errors=True)
    print(f"{len(failures)} failed" if failures else "all passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
