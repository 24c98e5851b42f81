#!/usr/bin/env python3
"""hold_port.py COMMAND [ARGS...]: binds a TCP port on 127.0.0.1, replaces every @PORT@ in the
arguments with it and runs COMMAND while the port stays bound, so that a service told to bind the
same port meets a port already in use. Exits with COMMAND's exit code."""
import socket
import subprocess
import sys

with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
    held.bind(("127.0.0.1", 0))
    held.listen(1)
    port = str(held.getsockname()[1])
    command = [arg.replace("@PORT@", port) for arg in sys.argv[1:]]
    sys.exit(subprocess.call(command))
