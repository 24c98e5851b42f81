#!/usr/bin/env python3
"""validate_compose.py COMPOSE_FILE BIN_DIR: checks deploy/docker-compose.yml against the binaries.

Usage: python3 tests/deploy/validate_compose.py deploy/docker-compose.yml build/bin

Checks, printing each one and exiting 1 with a message at the first problem:
  - `docker compose config -q` (or `docker-compose config -q`) accepts the file, when either client
    runs here (`config` needs no engine); otherwise that check is reported as skipped;
  - the file parses: with the small parser below (always: the file must stay in its YAML subset, so
    the test never needs a package it cannot get) and, when PyYAML is importable, with PyYAML too,
    which must agree;
  - every ${VAR} has a default; the checks use the defaults (the caller's environment is ignored);
  - every service has an image or a build whose context and Dockerfile exist; the Dockerfile's build
    stage installs every package of deploy/common.sh (by name, or its ERTVR_PACKAGES list sourced from
    there) before it copies the sources and builds portable binaries without the tests; the image of
    the service's build target comes from debian:12-slim, not the build stage, holds the executable
    the service runs, and runs as a non-root user;
  - every command runs ertvr, ertvr-render or ertvr-composite, with only the options and subcommands
    that executable's --help lists (CLI11 help), values for the options that take one (checked against
    a listed set {a,b} and INT/POSITIVE/NONNEGATIVE types), no value after a flag, and the positionals
    it declares;
  - every environment variable is one the executable's --help names as (Env:NAME), and its value fits
    the option's type;
  - every service of ertvr-render / ertvr-composite binds a fixed port on all interfaces, exposes that
    port only, publishes no host port and has no container_name (so `--scale` works), and has a health
    check that runs under bash (if it uses /dev/tcp) and names that port, with interval, retries and
    start_period;
  - every absolute path in a command or an environment value is inside one of the service's volume
    mounts, one of its secrets (/run/secrets/NAME) or a file the Dockerfile copies into the image (and
    that file exists here); read-only mounts' sources exist, the output's mount is writable, and every
    mount is used;
  - the cluster file the launcher names (--cluster) lists, for dns://NAME:PORT entries, services of
    the right kind that bind PORT;
  - depends_on names existing services, and service_healthy only services with a health check;
  - secrets used by services are declared at the top level with a file.
Then the same checks run on the "CURVE variant": the file with its "#curve " line prefixes removed.
"""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys

SERVICE_EXES = ("ertvr-render", "ertvr-composite")
EXECUTABLES = ("ertvr",) + SERVICE_EXES
CURVE_PREFIX = "#curve "


class Problem(Exception):
    pass


def ok(text):
    print("ok: " + text)


# --- a small YAML reader for the subset our compose file uses ------------------------------------------
# Block mappings and sequences (indented with spaces), "- key: value" items, one-line flow sequences of
# scalars ([a, "b"]), empty {} and [], plain, 'single' and "double" quoted scalars, full-line and
# trailing comments. Anything else (anchors, aliases, tags, block scalars, flow mappings, multi-line
# flow) is rejected with the line number, never misread.

_BOOL = {"true": True, "false": False, "yes": True, "no": False, "on": True, "off": False}


def _resolve_plain(text, where):
    if text in ("", "~", "null", "Null", "NULL"):
        return None
    if text.lower() in _BOOL and text in (text.lower(), text.capitalize(), text.upper()):
        return _BOOL[text.lower()]
    if re.fullmatch(r"[-+]?(0|[1-9][0-9]*)", text):
        return int(text)
    if re.fullmatch(r"[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+", text) or re.fullmatch(r"[-+]?0[0-9_]+|0x[0-9a-fA-F_]+|[-+]?[0-9_]+", text):
        raise Problem(f"{where}: '{text}' reads as a YAML 1.1 number of an unusual kind: quote it")
    if re.fullmatch(r"[-+]?(\.[0-9]+|[0-9][0-9_]*)(\.[0-9_]*)?([eE][-+][0-9]+)?", text) and "." in text:
        return float(text)
    if text[0] in "&*!|>%@`{" or text.startswith("? "):
        raise Problem(f"{where}: '{text}': anchors, aliases, tags, block scalars and flow mappings are "
                      "outside the YAML subset this file keeps to")
    return text


def _quoted(text, where):
    """Parses one quoted scalar at the start of text; returns (value, rest)."""
    q = text[0]
    i, out = 1, []
    while i < len(text):
        c = text[i]
        if q == "'" and c == "'":
            if text[i + 1:i + 2] == "'":
                out.append("'")
                i += 2
                continue
            return "".join(out), text[i + 1:]
        if q == '"' and c == "\\":
            nxt = text[i + 1:i + 2]
            table = {'"': '"', "\\": "\\", "n": "\n", "t": "\t", "/": "/", "0": "\0"}
            if nxt not in table:
                raise Problem(f"{where}: escape \\{nxt} is outside the YAML subset this file keeps to")
            out.append(table[nxt])
            i += 2
            continue
        if q == '"' and c == '"':
            return "".join(out), text[i + 1:]
        out.append(c)
        i += 1
    raise Problem(f"{where}: unterminated quoted string (multi-line strings are outside the subset)")


def _scalar(text, where):
    text = text.strip()
    if text[:1] in ("'", '"'):
        value, rest = _quoted(text, where)
        if rest.strip():
            raise Problem(f"{where}: unexpected text after a quoted string: '{rest.strip()}'")
        return value
    return _resolve_plain(text, where)


def _value(text, where):
    text = text.strip()
    if text == "{}":
        return {}
    if text.startswith("["):
        if not text.endswith("]"):
            raise Problem(f"{where}: a [flow list] must close on its line")
        inner, items = text[1:-1].strip(), []
        while inner:
            if inner[0] in ("'", '"'):
                item, inner = _quoted(inner, where)
                items.append(item)
            else:
                m = re.match(r"[^,\[\]{}]*", inner)
                part = m.group(0).strip()
                if not part:
                    raise Problem(f"{where}: nested or empty items in a [flow list] are outside the subset")
                items.append(_resolve_plain(part, where))
                inner = inner[m.end():]
            inner = inner.strip()
            if inner.startswith(","):
                inner = inner[1:].strip()
            elif inner:
                raise Problem(f"{where}: expected ',' in a [flow list], got '{inner}'")
        return items
    return _scalar(text, where)


def _strip_comment(line):
    quote = None
    for i, c in enumerate(line):
        if quote:
            if c == quote:
                quote = None
        elif c in ("'", '"') and (i == 0 or line[i - 1] in " \t[,:-"):
            quote = c
        elif c == "#" and (i == 0 or line[i - 1] in " \t"):
            return line[:i].rstrip()
    return line.rstrip()


def _split_key(content, where):
    """'key: value' -> (key, value or ''); None if content is not a mapping entry."""
    if content[:1] in ("'", '"'):
        key, rest = _quoted(content, where)
        if rest.startswith(":") and (len(rest) == 1 or rest[1] == " "):
            return key, rest[1:].strip()
        return None
    m = re.match(r"([^\s#:'\"\[\]{},][^:#]*?):(\s|$)", content)
    if not m or content.startswith("["):
        return None
    return m.group(1).strip(), content[m.end():].strip()


def mini_yaml(text, name):
    lines = []
    for number, raw in enumerate(text.splitlines(), 1):
        if raw.strip() in ("---",) and not lines:
            continue
        line = _strip_comment(raw)
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip(" "))
        if line[indent:indent + 1] == "\t":
            raise Problem(f"{name}:{number}: a tab in the indentation")
        lines.append([indent, line.strip(), f"{name}:{number}"])

    def is_item(content):
        return content == "-" or content.startswith("- ")

    def block(i, indent):
        if is_item(lines[i][1]):
            return seq(i, indent)
        return mapping(i, indent)

    def child(i, indent, allow_seq_same_indent):
        """The node after a 'key:' or '-' at line i-1: a more-indented block, or a sequence at indent."""
        if i < len(lines) and lines[i][0] > indent:
            return block(i, lines[i][0])
        if allow_seq_same_indent and i < len(lines) and lines[i][0] == indent and is_item(lines[i][1]):
            return seq(i, indent)
        return None, i

    def mapping(i, indent):
        out = {}
        while i < len(lines) and lines[i][0] == indent and not is_item(lines[i][1]):
            _, content, where = lines[i]
            entry = _split_key(content, where)
            if entry is None:
                raise Problem(f"{where}: expected 'key: value', got '{content}'")
            key, rest = entry
            key = _resolve_plain(key, where) if not content.startswith(("'", '"')) else key
            if key in out:
                raise Problem(f"{where}: duplicate key '{key}'")
            if rest:
                out[key] = _value(rest, where)
                i += 1
            else:
                out[key], i = child(i + 1, indent, True)
        if i < len(lines) and lines[i][0] > indent:
            raise Problem(f"{lines[i][2]}: unexpected indentation")
        return out, i

    def seq(i, indent):
        out = []
        while i < len(lines) and lines[i][0] == indent and is_item(lines[i][1]):
            _, content, where = lines[i]
            rest = content[1:].lstrip(" ")
            if not rest:
                value, i = child(i + 1, indent, False)
                out.append(value)
                continue
            entry = None if rest[:1] in ("[", "{") else _split_key(rest, where)
            if entry is not None:
                # "- key: value" opens a mapping whose keys line up with "key".
                lines[i] = [indent + (len(content) - len(rest)), rest, where]
                value, i = mapping(i, lines[i][0])
                out.append(value)
            else:
                out.append(_value(rest, where))
                i += 1
        if i < len(lines) and lines[i][0] > indent:
            raise Problem(f"{lines[i][2]}: unexpected indentation")
        return out, i

    if not lines:
        return None
    value, i = block(0, lines[0][0])
    if i != len(lines):
        raise Problem(f"{lines[i][2]}: unexpected indentation")
    return value


def load_yaml(text, name):
    try:
        parsed = mini_yaml(text, name)
    except Problem as e:
        raise Problem(f"the small YAML parser cannot read {name}: {e} (keep the file in its subset: "
                      "see the comment at its top)")
    try:
        import yaml  # noqa: PLC0415
    except ImportError:
        ok(f"{name}: parsed (small parser; PyYAML is not importable, so no second opinion)")
        return parsed
    try:
        reference = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise Problem(f"{name}: PyYAML: {e}")
    if reference != parsed:
        raise Problem(f"{name}: the small parser and PyYAML disagree:\n  small:  {parsed!r}\n  PyYAML: {reference!r}")
    ok(f"{name}: parsed (small parser and PyYAML {yaml.__version__} agree)")
    return parsed


# --- compose interpolation --------------------------------------------------------------------------------

_VAR = re.compile(r"\$\$|\$\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?[-?+])((?:[^{}]|\{[^{}]*\})*))?\}|\$([A-Za-z_][A-Za-z0-9_]*)")


def interpolate(value, label, seen, where=""):
    if isinstance(value, dict):
        return {k: interpolate(v, label, seen, f"{where}.{k}" if where else str(k)) for k, v in value.items()}
    if isinstance(value, list):
        return [interpolate(v, label, seen, f"{where}[{n}]") for n, v in enumerate(value)]
    if not isinstance(value, str):
        return value

    def substitute(m):
        if m.group(0) == "$$":
            return "$"
        name = m.group(1) or m.group(4)
        op, default = m.group(2), m.group(3)
        if op not in (":-", "-"):
            raise Problem(f"{label}: {where}: ${{{name}}} has no default (write ${{{name}:-value}}), so the file "
                          "depends on the caller's environment")
        seen.setdefault(name, default)
        return interpolate(default, label, seen, where)

    return _VAR.sub(substitute, value)


# --- the executables' command lines, from their --help ----------------------------------------------------

class Cli:
    """What one CLI11 (sub)command accepts, read from its --help text."""

    def __init__(self, argv, text):
        self.argv, self.text = argv, text
        self.options = {}      # name -> type ('' for a flag)
        self.env = {}          # ERTVR_X -> type of its option
        self.positionals = []  # (name, type, required)
        self.subcommands = []
        section = None
        for line in text.splitlines():
            if re.match(r"^\S.*:$", line):
                section = line[:-1].strip()
                continue
            if section == "Options":
                m = re.match(r"^\s+(-{1,2}[\w-]+(?:,\s*-{1,2}[\w-]+)*)(.*)$", line)
                if not m:
                    continue
                names = [n.strip() for n in m.group(1).split(",")]
                # "--name TYPE (Env:NAME)  description": one space before the type, two or more
                # before the description (which may also start on the next line).
                typed = re.match(r"^ (\S.*?)(?:\s{2,}|$)", m.group(2))
                rest = typed.group(1) if typed else ""
                env = re.search(r"\(Env:([A-Za-z0-9_]+)\)", rest)
                kind = re.sub(r"\s*\(Env:[^)]*\)", "", rest).strip()
                for n in names:
                    self.options[n] = kind
                if env:
                    self.env[env.group(1)] = kind
            elif section == "Positionals":
                m = re.match(r"^\s+(\w[\w-]*)\s+([A-Z]\S*)?(\s+REQUIRED)?", line)
                if m:
                    self.positionals.append((m.group(1), m.group(2) or "TEXT", bool(m.group(3))))
            elif section == "Subcommands":
                m = re.match(r"^\s+([\w-]+)\s", line + " ")
                if m:
                    self.subcommands.append(m.group(1))


def check_value(kind, value, what):
    """kind: a CLI11 type such as TEXT, INT:POSITIVE, TEXT:{a,b}."""
    value = str(value)
    if kind.startswith(("INT", "UINT")):
        if not re.fullmatch(r"[-+]?[0-9]+", value):
            raise Problem(f"{what}: '{value}' is not an integer ({kind})")
        if "POSITIVE" in kind and int(value) <= 0 or "NONNEGATIVE" in kind and int(value) < 0:
            raise Problem(f"{what}: '{value}' is out of range ({kind})")
    if kind.startswith("FLOAT") and not re.fullmatch(r"[-+]?[0-9.eE+-]+", value):
        raise Problem(f"{what}: '{value}' is not a number ({kind})")
    choices = re.search(r"\{([^}]*)\}", kind)
    if choices and value not in choices.group(1).split(","):
        raise Problem(f"{what}: '{value}' is not one of {{{choices.group(1)}}}")


class Binaries:
    def __init__(self, bin_dir):
        self.bin_dir = bin_dir
        self.cache = {}

    def cli(self, *argv):
        if argv not in self.cache:
            exe = os.path.join(self.bin_dir, argv[0])
            if not os.access(exe, os.X_OK):
                raise Problem(f"{exe}: not found or not executable (build it first: the second argument is "
                              "the build's bin folder)")
            run = subprocess.run([exe, *argv[1:], "--help"], capture_output=True, text=True, timeout=60)
            if run.returncode != 0 or "Options:" not in run.stdout:
                raise Problem(f"{' '.join([exe, *argv[1:]])} --help failed ({run.returncode}): {run.stderr.strip()}")
            self.cache[argv] = Cli(argv, run.stdout)
        return self.cache[argv]


def parse_command(binaries, command, where):
    """Checks a command line against the help of its executable; returns (exe, cli, {option: value},
    positionals, path-like arguments)."""
    if not command:
        raise Problem(f"{where}: no command (the image's default is `ertvr --help`)")
    exe = command[0]
    if exe not in EXECUTABLES:
        raise Problem(f"{where}: runs '{exe}', not one of {', '.join(EXECUTABLES)}")
    args = list(command[1:])
    cli = binaries.cli(exe)
    prefix = [exe]
    if cli.subcommands:
        if not args or args[0] not in cli.subcommands:
            raise Problem(f"{where}: '{exe}' needs a subcommand, one of {', '.join(cli.subcommands)}; got "
                          f"{args[:1] or 'none'}")
        prefix.append(args.pop(0))
        cli = binaries.cli(*prefix)
    options, positionals = {}, []
    i = 0
    while i < len(args):
        a = str(args[i])
        i += 1
        if a.startswith("-") and a != "-":
            name, _, inline = a.partition("=")
            if name not in cli.options:
                raise Problem(f"{where}: '{name}' is not an option of `{' '.join(prefix)}` (see its --help)")
            kind = cli.options[name]
            if kind:
                if inline:
                    value = inline
                elif i < len(args):
                    value = str(args[i])
                    i += 1
                else:
                    raise Problem(f"{where}: '{name}' needs a value ({kind})")
                check_value(kind, value, f"{where}: {name}")
            else:
                if inline:
                    raise Problem(f"{where}: '{name}' is a flag and takes no value")
                value = True
            options[name] = value
        else:
            positionals.append(a)
    if len(positionals) > len(cli.positionals):
        raise Problem(f"{where}: `{' '.join(prefix)}` takes {len(cli.positionals)} positional argument(s), "
                      f"got {positionals} (a flag given a value?)")
    for n, (pname, kind, required) in enumerate(cli.positionals):
        if n < len(positionals):
            check_value(kind, positionals[n], f"{where}: {pname}")
        elif required:
            raise Problem(f"{where}: `{' '.join(prefix)}` needs its '{pname}' argument")
    paths = [p for p in positionals if p.startswith("/")]
    paths += [(name, v) for name, v in options.items() if isinstance(v, str) and v.startswith("/")]
    ok(f"{where}: `{' '.join(prefix)}` with {', '.join(sorted(options)) or 'no options'}"
       + (f" and {len(positionals)} positional" if positionals else "") + ": all accepted by its --help")
    return exe, cli, options, positionals, paths


# --- the Dockerfile --------------------------------------------------------------------------------------

def common_packages(deploy_dir):
    path = os.path.join(deploy_dir, "common.sh")
    if not os.path.exists(path):
        return None
    m = re.search(r"ERTVR_PACKAGES=\((.*?)\)", open(path).read(), re.S)
    if not m:
        raise Problem(f"{path}: no ERTVR_PACKAGES=( ... ) list")
    body = "\n".join(line.split("#")[0] for line in m.group(1).splitlines())
    return body.split()


class Dockerfile:
    """A multi-stage Dockerfile: its stages, what each copies in from the build context (paths) and
    from other stages (executables), so that an image built with --target is checked for what it holds."""

    def __init__(self, path, context):
        self.path, self.context = path, context
        text = open(path).read()
        self.text = re.sub(r"\\\n", " ", text)
        self.stages = []  # {"name", "base", "text", "copies": [(image path, context path)], "programs": set}
        for line in self.text.splitlines():
            m = re.match(r"^\s*FROM\s+(\S+)(?:\s+AS\s+(\S+))?", line, re.I)
            if m:
                self.stages.append({"name": m.group(2), "base": m.group(1), "text": "", "copies": [], "programs": set()})
                continue
            if not self.stages:
                continue
            stage = self.stages[-1]
            stage["text"] += line + "\n"
            m = re.match(r"^\s*COPY\s+(.*)$", line, re.I)
            if not m:
                continue
            parts = [p for p in m.group(1).split() if not p.startswith("--")]
            if "--from" in m.group(1):
                # Built files from another stage: the executables the image gets.
                dest = parts[-1]
                for src in parts[:-1]:
                    stage["programs"].add(os.path.basename(dest.rstrip("/")) if not dest.endswith("/") and len(parts) == 2
                                          else os.path.basename(src.rstrip("/")))
                continue
            for src in parts[:-1]:
                stage["copies"].append((parts[-1], os.path.join(context, src)))
        if not self.stages:
            raise Problem(f"{path}: no FROM")

    def chain(self, target):
        """The stages an image built with --target target is made of, target first; the last stage
        when target is None."""
        if target is None:
            stage = self.stages[-1]
        else:
            stage = next((s for s in self.stages if s["name"] == target), None)
            if stage is None:
                raise Problem(f"{self.path}: no stage named '{target}' (stages: "
                              f"{', '.join(str(s['name']) for s in self.stages)})")
        out = [stage]
        while True:
            base = next((s for s in self.stages if s["name"] == out[-1]["base"]), None)
            if base is None:
                return out
            out.append(base)

    def check(self, deploy_dir, target):
        build = self.stages[0]
        if build["base"] != "debian:12":
            raise Problem(f"{self.path}: expected the first stage (the build) FROM debian:12, got {build['base']}")
        chain = self.chain(target)
        if chain[-1]["base"] != "debian:12-slim" or build in chain:
            raise Problem(f"{self.path}: the image of target '{target}' must come from debian:12-slim, not the "
                          f"build stage (got {' <- '.join(str(s['name'] or s['base']) for s in chain)} <- {chain[-1]['base']})")
        for flag in ("-DERTVR_NATIVE=OFF", "-DBUILD_TESTING=OFF", "-DCMAKE_BUILD_TYPE=Release", "--no-install-recommends"):
            if flag not in self.text:
                raise Problem(f"{self.path}: '{flag}' is missing")
        packages = common_packages(deploy_dir)
        if packages is not None:
            first_stage = build["text"]
            installs = " ".join(line for line in first_stage.splitlines() if "apt-get install" in line)
            if '"${ERTVR_PACKAGES[@]}"' in installs:
                # The list read from deploy/common.sh itself, which the stage must copy in and source.
                if not re.search(r"^\s*COPY\s+deploy/common\.sh\s+(\S+)", first_stage, re.M) or "source " not in first_stage:
                    raise Problem(f"{self.path}: installs ${{ERTVR_PACKAGES[@]}} without copying and sourcing deploy/common.sh")
                # The package layer must come before the sources are copied, so a source change reuses it.
                if first_stage.index("apt-get install") > first_stage.find("COPY common") >= 0:
                    raise Problem(f"{self.path}: the build stage copies the sources before installing packages")
            else:
                words = set(re.findall(r"[\w.+-]+", installs))
                missing = [p for p in packages if p not in words]
                if missing:
                    raise Problem(f"{self.path}: the build stage lacks packages of deploy/common.sh: {missing}")
        users = re.findall(r"^\s*USER\s+(\S+)", "".join(s["text"] for s in reversed(chain)), re.M | re.I)
        if not users or users[-1].split(":")[0] in ("root", "0"):
            raise Problem(f"{self.path}: the image of target '{target}' must run as a non-root USER")
        ok(f"{os.path.relpath(self.path)} target {target}: debian:12 build / debian:12-slim runtime "
           f"({' <- '.join(str(s['name']) for s in chain)}), {len(packages or [])} packages of deploy/common.sh, "
           f"portable Release build, non-root user, holds {', '.join(sorted(self.programs(target)))}")

    def programs(self, target):
        return set().union(*(s["programs"] for s in self.chain(target)))

    def source_of(self, image_path, target):
        """The file of the build context that the image of target has at image_path, or None."""
        for stage in self.chain(target):
            for dest, src in stage["copies"]:
                dest = dest.rstrip("/")
                if image_path == dest:
                    return src
                if image_path.startswith(dest + "/") and os.path.isdir(src):
                    return os.path.join(src, image_path[len(dest) + 1:])
        return None


# --- the compose file --------------------------------------------------------------------------------------

def bind_port(endpoint, where):
    m = re.fullmatch(r"tcp://([^:/]+|\[[^\]]+\]):([0-9]+)", str(endpoint))
    if not m:
        raise Problem(f"{where}: bind '{endpoint}' is not tcp://ADDRESS:PORT with a fixed port (the cluster "
                      "file and the health check need to know it)")
    if m.group(1) not in ("0.0.0.0", "*", "[::]"):
        raise Problem(f"{where}: bind '{endpoint}' listens on {m.group(1)} only; in a container bind "
                      "0.0.0.0 (or *) so other containers can connect")
    return int(m.group(2))


def as_mapping_env(env, where):
    if env is None:
        return {}
    if isinstance(env, dict):
        return {str(k): ("" if v is None else str(v)) for k, v in env.items()}
    if isinstance(env, list):
        out = {}
        for item in env:
            k, _, v = str(item).partition("=")
            out[k] = v
        return out
    raise Problem(f"{where}.environment: expected a mapping or a list")


def parse_volumes(volumes, compose_dir, where):
    """-> [(target, source or None, read_only)]"""
    out = []
    for v in volumes or []:
        if isinstance(v, dict):
            target, source = v.get("target"), v.get("source")
            read_only = bool(v.get("read_only"))
            kind = v.get("type", "volume")
        else:
            parts = str(v).split(":")
            if len(parts) == 1:
                target, source, mode, kind = parts[0], None, "", "volume"
            else:
                source, target = parts[0], parts[1]
                mode = parts[2] if len(parts) > 2 else ""
                kind = "bind" if source.startswith((".", "/", "~")) else "volume"
            read_only = "ro" in mode.split(",")
        if not target or not str(target).startswith("/"):
            raise Problem(f"{where}.volumes: '{v}': the container path must be absolute")
        if kind == "bind" and source:
            source = os.path.normpath(os.path.join(compose_dir, os.path.expanduser(source)))
            if read_only and not os.path.exists(source):
                raise Problem(f"{where}.volumes: '{v}': the read-only source {source} does not exist")
        else:
            source = None
        out.append((str(target).rstrip("/") or "/", source, read_only))
    return out


def inside(path, folder):
    return path == folder or path.startswith(folder.rstrip("/") + "/")


def validate(doc, compose_path, binaries, label):
    compose_dir = os.path.dirname(os.path.abspath(compose_path))
    if not isinstance(doc, dict) or not isinstance(doc.get("services"), dict) or not doc["services"]:
        raise Problem(f"{label}: no services")
    allowed_top = {"services", "secrets", "volumes", "networks", "configs", "name"}
    for key in doc:
        if key not in allowed_top and not str(key).startswith("x-"):
            raise Problem(f"{label}: unknown top-level key '{key}'")
    seen_vars = {}
    doc = interpolate(doc, label, seen_vars)
    ok(f"{label}: every variable has a default ({', '.join(f'{k}={v}' for k, v in sorted(seen_vars.items()))})")
    services = doc["services"]
    top_secrets = doc.get("secrets") or {}
    for name, s in top_secrets.items():
        if not isinstance(s, dict) or not (s.get("file") or s.get("environment") or s.get("external")):
            raise Problem(f"{label}: secret '{name}' needs a file (or environment / external)")

    dockerfiles = {}
    checked_targets = set()
    info = {}  # service -> (exe, port or None, options)
    for name, svc in services.items():
        where = f"{label}: service '{name}'"
        if not isinstance(svc, dict):
            raise Problem(f"{where}: expected a mapping")
        if not svc.get("image") and not svc.get("build"):
            raise Problem(f"{where}: neither image nor build")
        dockerfile = None
        if svc.get("build"):
            build = svc["build"] if isinstance(svc["build"], dict) else {"context": svc["build"]}
            context = os.path.normpath(os.path.join(compose_dir, str(build.get("context", "."))))
            path = os.path.join(context, str(build.get("dockerfile", "Dockerfile")))
            if not os.path.isdir(context) or not os.path.isfile(path):
                raise Problem(f"{where}: build context {context} or Dockerfile {path} does not exist")
            if path not in dockerfiles:
                dockerfiles[path] = Dockerfile(path, context)
            target = build.get("target")
            dockerfile = (dockerfiles[path], target)
            if (path, target) not in checked_targets:
                dockerfiles[path].check(compose_dir, target)
                checked_targets.add((path, target))

        command = svc.get("command")
        if isinstance(command, str):
            command = shlex.split(command)
        if not isinstance(command, list):
            raise Problem(f"{where}: needs a command (the image has no entrypoint; its default is `ertvr --help`)")
        if svc.get("entrypoint"):
            raise Problem(f"{where}: an entrypoint would change how the command runs")
        exe, cli, options, positionals, paths = parse_command(binaries, [str(c) for c in command], f"{where}: command")
        if dockerfile and exe not in dockerfile[0].programs(dockerfile[1]):
            raise Problem(f"{where}: runs {exe}, which the image of target '{dockerfile[1]}' does not hold")

        env = as_mapping_env(svc.get("environment"), where)
        for key, value in env.items():
            if key not in cli.env:
                accepted = ", ".join(sorted(cli.env)) or "none"
                raise Problem(f"{where}: environment variable '{key}' is not one {exe} reads "
                              f"(its --help names: {accepted})")
            if cli.env[key] and value != "":
                check_value(cli.env[key], value, f"{where}: {key}")
            if value.startswith("/"):
                paths.append((key, value))
        if env:
            ok(f"{where}: environment {', '.join(sorted(env))}: all read by {exe}")

        secrets = []
        for item in svc.get("secrets") or []:
            secret = item.get("source") if isinstance(item, dict) else str(item)
            target = item.get("target", secret) if isinstance(item, dict) else secret
            if secret not in top_secrets:
                raise Problem(f"{where}: secret '{secret}' is not declared under the top-level secrets")
            secrets.append(target if str(target).startswith("/") else "/run/secrets/" + str(target))

        volumes = parse_volumes(svc.get("volumes"), compose_dir, where)
        used = set()
        for entry in paths:
            what, path = (entry if isinstance(entry, tuple) else ("argument", entry))
            mount = max((v for v in volumes if inside(path, v[0])), key=lambda v: len(v[0]), default=None)
            if mount:
                used.add(mount[0])
                target, source, read_only = mount
                if what == "--out" or what == "--stats":
                    if read_only:
                        raise Problem(f"{where}: {what} {path} is on the read-only mount {target}")
                elif source and read_only:
                    local = os.path.join(source, os.path.relpath(path, target))
                    if not os.path.exists(local):
                        raise Problem(f"{where}: {path} ({what}) would be {local}, which does not exist")
                continue
            if path in secrets:
                continue
            image_file = dockerfile[0].source_of(path, dockerfile[1]) if dockerfile else None
            if image_file:
                if not os.path.exists(image_file):
                    raise Problem(f"{where}: {path} ({what}) comes from {image_file}, which does not exist")
                continue
            raise Problem(f"{where}: {path} ({what}) is in no volume mount, secret or file copied into the image")
        for target, _, _ in volumes:
            if target not in used:
                raise Problem(f"{where}: volume mounted at {target} is used by no path of the command")
        if paths:
            ok(f"{where}: paths {', '.join(p[1] if isinstance(p, tuple) else p for p in paths)}: "
               "each in a mount, a secret or the image")

        port = None
        if exe in SERVICE_EXES:
            bind = options.get("--bind", env.get("ERTVR_BIND"))
            if not bind:
                raise Problem(f"{where}: {exe} needs ERTVR_BIND (or --bind) with a fixed port")
            port = bind_port(bind, where)
            exposed = {int(str(p).split("/")[0]) for p in svc.get("expose") or []}
            if exposed != {port}:
                raise Problem(f"{where}: exposes {sorted(exposed)}, but binds port {port}")
            for p in svc.get("ports") or []:
                text = str(p.get("target") if isinstance(p, dict) else p)
                if ":" in text or (isinstance(p, dict) and p.get("published")):
                    raise Problem(f"{where}: publishes host port '{p}': `--scale` needs none (use expose)")
                if int(text.split("/")[0]) != port:
                    raise Problem(f"{where}: port '{p}' is not the bound port {port}")
            if "container_name" in svc:
                raise Problem(f"{where}: container_name stops `--scale`")
            hc = svc.get("healthcheck")
            if not isinstance(hc, dict) or not hc.get("test") or hc.get("disable"):
                raise Problem(f"{where}: no health check (the launcher waits for service_healthy)")
            test = hc["test"]
            words = test if isinstance(test, list) else ["CMD-SHELL", test]
            joined = " ".join(str(w) for w in words)
            if not re.search(rf"(?<![0-9]){port}(?![0-9])", joined):
                raise Problem(f"{where}: the health check '{joined}' does not name the bound port {port}")
            if "/dev/tcp" in joined and not (len(words) > 1 and words[0] == "CMD" and str(words[1]).endswith("bash")):
                raise Problem(f"{where}: the health check uses /dev/tcp, which only bash has: "
                              "write [\"CMD\", \"bash\", \"-c\", ...]")
            for key in ("interval", "retries", "start_period"):
                if key not in hc:
                    raise Problem(f"{where}: the health check has no {key}")
            ok(f"{where}: binds port {port} on all interfaces, exposes it, scalable, health check on {port}")
        info[name] = (exe, port, options, dockerfile, svc)

    for name, (exe, port, options, dockerfile, svc) in info.items():
        where = f"{label}: service '{name}'"
        deps = svc.get("depends_on") or {}
        deps = {d: {} for d in deps} if isinstance(deps, list) else deps
        for dep, how in deps.items():
            if dep not in services or dep == name:
                raise Problem(f"{where}: depends_on '{dep}', which is not another service of this file")
            condition = (how or {}).get("condition", "service_started")
            if condition not in ("service_started", "service_healthy", "service_completed_successfully"):
                raise Problem(f"{where}: depends_on '{dep}': unknown condition '{condition}'")
            if condition == "service_healthy" and not services[dep].get("healthcheck"):
                raise Problem(f"{where}: waits for '{dep}' to be healthy, but it has no health check")
        if deps:
            described = [f"{d} ({(h or {}).get('condition', 'service_started')})" for d, h in deps.items()]
            ok(f"{where}: depends_on {', '.join(described)}")

        cluster = options.get("--cluster")
        if exe == "ertvr" and isinstance(cluster, str):
            local = dockerfile[0].source_of(cluster, dockerfile[1]) if dockerfile and cluster.startswith("/") else None
            if not local:
                ok(f"{where}: cluster file {cluster} is not in this repository; its entries are not checked")
                continue
            try:
                entries = json.load(open(local))
            except (OSError, ValueError) as e:
                raise Problem(f"{where}: cluster file {local}: {e}")
            for key, kind in (("renderers", "ertvr-render"), ("compositors", "ertvr-composite")):
                if not isinstance(entries.get(key), list) or not entries[key]:
                    raise Problem(f"{local}: '{key}' must be a non-empty list")
                for endpoint in entries[key]:
                    m = re.fullmatch(r"dns://([^:/]+):([0-9]+)", str(endpoint))
                    if not m:
                        continue
                    target = info.get(m.group(1))
                    if not target or target[0] != kind:
                        raise Problem(f"{local}: {endpoint}: no service '{m.group(1)}' running {kind} in the compose file")
                    if target[1] != int(m.group(2)):
                        raise Problem(f"{local}: {endpoint}: service '{m.group(1)}' binds port {target[1]}")
                    if m.group(1) not in deps:
                        raise Problem(f"{where}: uses '{m.group(1)}' (cluster file) but does not depend on it")
            ok(f"{where}: cluster file {os.path.relpath(local)}: renderers {entries['renderers']}, "
               f"compositors {entries['compositors']} match the services")
    for exe in SERVICE_EXES:
        if not any(v[0] == exe for v in info.values()):
            raise Problem(f"{label}: no service runs {exe}")


def compose_config(path):
    """Runs `docker compose config -q` (or docker-compose) when a client is here."""
    for client in (["docker", "compose"], ["docker-compose"]):
        if not shutil.which(client[0]):
            continue
        try:
            if subprocess.run(client + ["version"], capture_output=True, timeout=30).returncode != 0:
                continue
            run = subprocess.run(client + ["-f", path, "config", "-q"], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired) as e:
            raise Problem(f"{' '.join(client)} config: {e}")
        if run.returncode != 0:
            raise Problem(f"{' '.join(client)} -f {path} config rejects the file:\n{run.stderr.strip()}")
        ok(f"{' '.join(client)} config accepts {path}")
        return
    print("skipped: `docker compose config` (neither `docker compose` nor `docker-compose` runs here); "
          "the checks below do not depend on it")


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    path, bin_dir = argv[1], argv[2]
    try:
        text = open(path).read()
        compose_config(path)
        binaries = Binaries(bin_dir)
        validate(load_yaml(text, path), path, binaries, path)
        curve_lines = [line for line in text.splitlines() if line.startswith(CURVE_PREFIX)]
        if curve_lines:
            variant = "\n".join(line[len(CURVE_PREFIX):] if line.startswith(CURVE_PREFIX) else line
                                for line in text.splitlines())
            label = f"{path} (CURVE variant, {len(curve_lines)} '{CURVE_PREFIX.strip()}' lines enabled)"
            validate(load_yaml(variant, label), path, binaries, label)
        else:
            print("skipped: the CURVE variant (no '#curve ' lines)")
    except Problem as e:
        print(f"FAIL: {e}")
        return 1
    except OSError as e:
        print(f"FAIL: {e}")
        return 1
    print(f"PASS: {path} is consistent with the binaries in {bin_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
