#!/usr/bin/env python3
"""bad_peer.py BIN_DIR SCENE MODE: a peer that speaks wrongly to a running renderer and compositor,
then checks that both live on: `ertvr render --cluster` through them must still succeed.

MODE
  version  a ZeroMQ peer sending ertvr Shutdown messages of protocol versions 0 and 65535, which no
           build speaks; each service must log that it dropped both, naming the version, and live on
  garbage  a ZeroMQ peer sending random bytes, some behind a valid ertvr header; each service must
           log that it dropped them
  raw      random bytes straight on the TCP port, without the ZeroMQ handshake; ZeroMQ takes them
           for a ZMTP 1.0 peer and either drops the connection or passes on frames, which the service
           drops and logs (which one happens is ZeroMQ's business, so no log line is required); the
           connection stays open while the render runs

Only the standard library: the ZeroMQ handshake (ZMTP 3.0, NULL mechanism, RFC 23) is a few bytes.
Exits 0 when every check holds; prints what each service logged."""
import os
import random
import re
import select
import socket
import struct
import subprocess
import sys
import tempfile
import time

KMAGIC = struct.pack("<I", 0x56545245)  # "ERTV"
SHUTDOWN = 11


def protocol_version():
    """The version this source tree speaks (kVersion in proto/messages.hpp)."""
    header = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "proto", "messages.hpp")
    with open(header) as f:
        return int(re.search(r"kVersion = (\d+);", f.read()).group(1))


def start(binary):
    log = tempfile.TemporaryFile()
    process = subprocess.Popen([binary, "--bind", "tcp://127.0.0.1:*", "--log-level", "warn", "--idle-timeout", "60"],
                               stdout=subprocess.PIPE, stderr=log)
    line = process.stdout.readline().decode()
    if not line.startswith("ENDPOINT "):
        sys.exit(f"FAIL: {binary} printed {line!r} instead of its endpoint")
    return process, log, line.split()[1]


def host_port(endpoint):
    host, port = endpoint[len("tcp://"):].rsplit(":", 1)
    return host, int(port)


def receive_exactly(connection, n):
    data = b""
    while len(data) < n:
        chunk = connection.recv(n - len(data))
        if not chunk:
            raise ConnectionError(f"peer closed after {len(data)} of {n} bytes")
        data += chunk
    return data


def frame(body, command=False):
    flags = 0x04 if command else 0x00
    if len(body) > 255:
        return bytes([flags | 0x02]) + struct.pack(">Q", len(body)) + body
    return bytes([flags, len(body)]) + body


def zmtp_dealer(endpoint):
    """Connects as a ZeroMQ DEALER: greeting, then the READY command each way."""
    connection = socket.create_connection(host_port(endpoint), timeout=5)
    greeting = b"\xff" + bytes(8) + b"\x7f" + bytes([3, 0]) + b"NULL".ljust(20, b"\0") + b"\0" + bytes(31)
    connection.sendall(greeting)
    receive_exactly(connection, 64)
    ready = bytes([5]) + b"READY" + bytes([11]) + b"Socket-Type" + struct.pack(">I", 6) + b"DEALER"
    connection.sendall(frame(ready, command=True))
    flags = receive_exactly(connection, 1)[0]
    size = struct.unpack(">Q", receive_exactly(connection, 8))[0] if flags & 0x02 else receive_exactly(connection, 1)[0]
    receive_exactly(connection, size)  # the service's READY
    return connection


def messages(mode, rng, version):
    if mode == "version":
        # Shutdowns from versions no build speaks, older and newer (the current one is in
        # proto/messages.hpp): neither may shut the service down.
        return [KMAGIC + struct.pack("<HH", version, SHUTDOWN) for version in (0, 65535)]
    junk = []
    for i in range(50):
        body = bytes(rng.randrange(256) for _ in range(rng.randrange(9, 300)))
        if i % 2 == 0:  # a valid header (this version, a real message type) before garbage fields
            body = KMAGIC + struct.pack("<HH", version, rng.randrange(1, 12)) + body
        junk.append(body)
    return junk


def speak(endpoint, mode, rng, version):
    """Returns the connection when it is to stay open during the render, and what the service did."""
    if mode == "raw":
        connection = socket.create_connection(host_port(endpoint), timeout=5)
        try:
            connection.sendall(bytes(rng.randrange(256) for _ in range(4096)))
        except OSError:
            return None, "the service dropped the connection while the bytes were sent"
        # ZeroMQ reads bytes without its signature as a ZMTP 1.0 peer: it drops the connection when a
        # frame is impossible, or waits for the rest of a frame the bytes announced. Either way the
        # service must go on serving others, so the connection stays open during the render.
        if select.select([connection], [], [], 1.0)[0]:
            try:
                if not connection.recv(4096):
                    return None, "the service closed the connection"
            except ConnectionResetError:
                return None, "the service reset the connection"
        return connection, "ZeroMQ kept the connection open"
    connection = zmtp_dealer(endpoint)
    for body in messages(mode, rng, version):
        connection.sendall(frame(body))
    time.sleep(0.2)  # let the service read them before the connection goes
    connection.close()
    return None, None


def main():
    bin_dir, scene, mode = sys.argv[1], sys.argv[2], sys.argv[3]
    rng = random.Random(23)
    version = protocol_version()
    services = [start(os.path.join(bin_dir, name)) for name in ("ertvr-render", "ertvr-composite")]
    failed = False
    try:
        held = []
        for _, _, endpoint in services:
            connection, said = speak(endpoint, mode, rng, version)
            if connection:
                held.append(connection)
            if said:
                print(f"connection: {endpoint}: {said}")
        with tempfile.TemporaryDirectory() as out:
            cluster = os.path.join(out, "cluster.json")
            with open(cluster, "w") as f:
                f.write('{"renderers": ["%s"], "compositors": ["%s"]}' % (services[0][2], services[1][2]))
            image = os.path.join(out, "after.png")
            render = subprocess.run([os.path.join(bin_dir, "ertvr"), "render", scene, "--cluster", cluster,
                                     "--timeout", "20", "--shutdown-services", "--out", image], capture_output=True, text=True, timeout=60)
            if render.returncode != 0 or not os.path.exists(image):
                print(f"FAIL: rendering through the services afterwards failed: {render.stderr}")
                failed = True
        for connection in held:
            connection.close()
        for process, _, endpoint in services:
            try:
                if process.wait(timeout=10) != 0:
                    print(f"FAIL: {endpoint} exited {process.returncode} after the launcher's shutdown")
                    failed = True
            except subprocess.TimeoutExpired:
                print(f"FAIL: {endpoint} did not exit after the launcher's shutdown")
                failed = True
    finally:
        for process, _, _ in services:
            if process.poll() is None:
                process.kill()
                process.wait()
    expected = {"version": r"dropped a malformed message .*protocol version 0,(.|\n)*protocol version 65535,",
                "garbage": r"dropped a malformed message .*"}.get(mode)
    for process, log, endpoint in services:
        log.seek(0)
        text = log.read().decode(errors="replace")
        lines = [l for l in text.splitlines() if "dropped" in l]
        print(f"{endpoint} logged {len(lines)} rejections")
        for line in lines[:1] + (lines[1:][-1:] if mode == "version" else []):
            print(f"logged: {line}")
        if expected and not re.search(expected, text):
            print(f"FAIL: {endpoint} did not log /{expected}/; its log:\n{text}")
            failed = True
    if not failed:
        print("result: both services lived on and rendered the next frame")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
