"""What the tests of `ertvr serve` share: a generated raw volume and scenes over it, starting and
stopping a session (bounded waits, the process always ended), HTTP calls, a PNG decoder (8-bit RGB
or RGBA, the standard library only) and a minimal WebSocket client."""
import base64
import http.client
import json
import math
import os
import select
import signal
import socket
import struct
import subprocess
import time
import zlib

DIMS = (40, 36, 32)
SPACING = [1.0, 1.25, 1.5]


def write_volume(path):
    """A smooth uint8 field: two Gaussian blobs over a ramp, so that views and transfer functions differ."""
    nx, ny, nz = DIMS
    data = bytearray(nx * ny * nz)
    i = 0
    for z in range(nz):
        for y in range(ny):
            for x in range(nx):
                a = math.exp(-((x - 14) ** 2 + (y - 18) ** 2 + (z - 12) ** 2) / 40.0)
                b = math.exp(-((x - 27) ** 2 + (y - 16) ** 2 + (z - 20) ** 2) / 25.0)
                data[i] = min(255, int(200 * a + 250 * b + 30 * z / nz))
                i += 1
    with open(path, "wb") as f:
        f.write(bytes(data))
    return bytes(data)


TRANSFER = {"points": [
    {"value": 0, "color": [0, 0, 0], "opacity": 0.0},
    {"value": 40, "color": [0.1, 0.3, 1.0], "opacity": 0.02},
    {"value": 120, "color": [0.0, 0.9, 0.6], "opacity": 0.08},
    {"value": 255, "color": [1.0, 0.6, 0.2], "opacity": 0.4}]}


def scene(volume_file, camera=None, transfer=None, image=(64, 48), shading=False):
    return {
        "volume": {"file": os.path.basename(volume_file), "spacing": SPACING,
                   "raw": {"dims": list(DIMS), "type": "uint8"}},
        "transfer_function": transfer or TRANSFER,
        "camera": {"projection": "orthographic", **(camera or {"orbit": {"azimuth": 30, "elevation": 20}})},
        "image": {"width": image[0], "height": image[1], "background": [0, 0, 0]},
        "render": {"effects": {"shading": shading}},
    }


def write_json(path, value):
    with open(path, "w") as f:
        json.dump(value, f)
    return path


class Serve:
    """`ertvr serve SCENE ARGS... --http HTTP` (default any free port), up until its "serving" line (at most 30 s)."""

    def __init__(self, bin_dir, scene_file, *args, http="127.0.0.1:0"):
        self.proc = subprocess.Popen([os.path.join(bin_dir, "ertvr"), "serve", scene_file, "--http", http, *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.output = b""
        deadline = time.monotonic() + 30
        while b"serving http://" not in self.output:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self.proc.stdout], [], [], max(0, left))
            chunk = os.read(self.proc.stdout.fileno(), 4096) if ready else b""
            if not chunk:
                self.stop()
                raise RuntimeError("ertvr serve did not start: " + self.output.decode() + self.proc.stderr.read().decode())
            self.output += chunk
        line = [l for l in self.output.decode().splitlines() if "serving http://" in l][0]
        self.port = int(line.split("http://127.0.0.1:")[1].split("/")[0])

    def stop(self):
        """SIGTERM, then at most 15 s for the session to end (SIGKILL after). Returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        return self.proc.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def request(self, method, path, body=None, headers=None):
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=60)
        try:
            data = json.dumps(body).encode() if isinstance(body, (dict, list)) else body
            connection.request(method, path, body=data, headers=headers or {})
            response = connection.getresponse()
            return response.status, dict(response.getheaders()), response.read()
        finally:
            connection.close()

    def render(self, overrides, headers=None):
        """POST /api/render: (pixels, stats) of a 200, else raises with the status and body."""
        status, head, body = self.request("POST", "/api/render", overrides, headers)
        if status != 200:
            raise AssertionError(f"POST /api/render {json.dumps(overrides)}: HTTP {status}: {body[:300]}")
        assert head["Content-Type"] == "image/png", head
        return decode_png(body), json.loads(head["X-Ertvr-Stats"])


def decode_png(data):
    """(width, height, channels, bytes of rows without filter bytes) of an 8-bit, non-interlaced PNG."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    assert depth == 8 and interlace == 0 and colour in (2, 6), header
    channels = 3 if colour == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * channels
    out = bytearray()
    previous = bytearray(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        row = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            left = row[i - channels] if i >= channels else 0
            up = previous[i]
            up_left = previous[i - channels] if i >= channels else 0
            if kind == 1:
                row[i] = (row[i] + left) & 255
            elif kind == 2:
                row[i] = (row[i] + up) & 255
            elif kind == 3:
                row[i] = (row[i] + (left + up) // 2) & 255
            elif kind == 4:
                p = left + up - up_left
                pa, pb, pc = abs(p - left), abs(p - up), abs(p - up_left)
                row[i] = (row[i] + (left if pa <= pb and pa <= pc else up if pb <= pc else up_left)) & 255
        out += row
        previous = row
    return width, height, channels, bytes(out)


def max_difference(a, b):
    assert a[:3] == b[:3], f"images of {a[:3]} and {b[:3]}"
    return max(abs(x - y) for x, y in zip(a[3], b[3]))


def lit_pixels(image):
    width, height, channels, data = image
    return sum(1 for p in range(width * height) if any(data[p * channels + c] > 8 for c in range(3)))


class WebSocket:
    """A client of /api/stream: text frames out (masked, as RFC 6455 requires), binary frames in."""

    def __init__(self, port, path="/api/stream"):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=30)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the handshake: " + head.decode(errors="replace"))
            head += chunk
        self.status = int(head.split(b" ")[1])
        self.buffer = head.split(b"\r\n\r\n", 1)[1]

    def send(self, message):
        payload = json.dumps(message).encode()
        mask = os.urandom(4)
        n = len(payload)
        size = bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n) if n < 65536 else bytes([0x80 | 127]) + struct.pack(">Q", n)
        self.sock.sendall(bytes([0x81]) + size + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def _read(self, n):
        while len(self.buffer) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("WebSocket closed")
            self.buffer += chunk
        out, self.buffer = self.buffer[:n], self.buffer[n:]
        return out

    def receive(self):
        """The next frame: (stats, png bytes or None). Pings are answered with no payload kept."""
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7f
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(n)
            opcode = b0 & 0x0f
            if opcode == 0x9:  # ping: answer with a masked pong
                mask = os.urandom(4)
                self.sock.sendall(bytes([0x8a, 0x80 | len(payload)]) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
                continue
            if opcode == 0x8:
                raise ConnectionError("WebSocket closed by the server")
            if opcode != 0x2:
                continue
            length = struct.unpack("<I", payload[:4])[0]
            stats = json.loads(payload[4:4 + length])
            return stats, payload[4 + length:] or None

    def close(self):
        self.sock.close()
