"""What the bench reports share (bench/report.py, bench/simulate_report.py): reading CSV and JSON cells
that may be missing or malformed, formatting figures for markdown tables, and matplotlib set up for
files (installed with pip when it is missing). Standard library plus matplotlib."""
import importlib
import json
import math
import os
import statistics
import subprocess
import sys

DASH = "-"


def warn(msg):
    print(f"{os.path.basename(sys.argv[0])}: {msg}", file=sys.stderr)


def mean(values):
    v = [x for x in values if x is not None]
    return statistics.mean(v) if v else None


def num(x):
    """A float from a CSV/JSON cell, or None for empty, '-', 'nan', 'null' and the like."""
    if x is None or isinstance(x, bool):
        return None
    if isinstance(x, (int, float)):
        return None if isinstance(x, float) and not math.isfinite(x) else float(x)
    s = str(x).strip()
    if s in ("", "-", "nan", "NaN", "null", "None", "n/a", "NA"):
        return None
    try:
        v = float(s)
    except ValueError:
        return None
    return v if math.isfinite(v) else None

def as_int(x):
    v = num(x)
    return None if v is None else int(round(v))

def text(x):
    """A string cell, None when empty or '-'."""
    if x is None:
        return None
    s = str(x).strip()
    return None if s in ("", "-", "null", "None") else s

def read_json(path, what):
    if not os.path.exists(path):
        warn(f"{path} is missing ({what})")
        return {}
    try:
        with open(path) as f:
            v = json.load(f)
        if not isinstance(v, dict):
            warn(f"{path}: expected a JSON object, found {type(v).__name__} ({what})")
            return {}
        return v
    except (OSError, ValueError) as e:
        warn(f"cannot read {path}: {e}")
        return {}

def ratio(a, b):
    return a / b if a is not None and b not in (None, 0) else None

def sig(x, digits=3):
    """About `digits` significant figures, never scientific notation; '-' for None."""
    if x is None:
        return DASH
    if x == 0:
        return "0"
    dec = max(0, min(4, digits - 1 - int(math.floor(math.log10(abs(x))))))
    return f"{x:.{dec}f}"

def f_M(samples):
    return sig(None if samples is None else samples / 1e6)

def f_r(x, d=2):
    return DASH if x is None else f"{x:.{d}f}"

def f_diff(x):
    if x is None:
        return DASH
    return "0" if x == 0 else (f"{x:.1e}" if abs(x) < 1e-3 else f"{x:.4f}")

def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"

def duration(s):
    s = num(s)
    if s is None:
        return DASH
    h, rest = divmod(int(round(s)), 3600)
    m, sec = divmod(rest, 60)
    return (f"{h} h {m} min {sec} s ({s:.0f} s)" if h else f"{m} min {sec} s ({s:.0f} s)" if m else f"{s:.1f} s")

def import_pyplot():
    try:
        import matplotlib
    except ImportError:
        warn("matplotlib is missing: installing it with `python3 -m pip install --quiet matplotlib` ...")
        rc = subprocess.call([sys.executable, "-m", "pip", "install", "--quiet", "matplotlib"])
        if rc != 0:
            warn("pip could not install matplotlib (on a Debian system Python: apt-get install python3-matplotlib); "
                 "the tables are written, the plots are not")
            return None
        importlib.invalidate_caches()
        try:
            import site
            user = site.getusersitepackages()
            if os.path.isdir(user) and user not in sys.path:
                site.addsitedir(user)
            import matplotlib
        except ImportError as e:
            warn(f"matplotlib still does not import after installing it ({e}); the plots are not written")
            return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.grid": True, "grid.alpha": 0.3})
    return plt

def p_axis(ax, ps):
    if not ps:
        ax.text(0.5, 0.5, "not run", ha="center", va="center", transform=ax.transAxes, color="grey")
        ax.set_xticks([])
        return
    ax.set_xscale("log", base=2)
    ax.set_xticks(ps)
    ax.set_xticklabels([str(p) for p in ps])
    ax.minorticks_off()
    lo, hi = min(ps), max(ps)
    ax.set_xlim(lo / 1.25, hi * 1.25)
    ax.set_xlabel("p (processes)")


def machine_meta(repo):
    """The machine (CPU model, cores, host), the UTC date and the commit (marked when the work tree is
    modified), for a benchmark's results."""
    import datetime
    import platform
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((l.split(":", 1)[1].strip() for l in f if l.startswith("model name")), cpu)
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "-C", repo, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        if subprocess.run(["git", "-C", repo, "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                          text=True).stdout.strip():
            commit += " (work tree modified)"
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {"machine": {"cpu": cpu, "cores": os.cpu_count(), "host": platform.node()},
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"), "commit": commit}


def write_csv(path, rows):
    """Writes rows (dicts with the same keys, in the same order) as CSV with a header line."""
    with open(path, "w") as f:
        f.write(",".join(rows[0].keys()) + "\n")
        for row in rows:
            f.write(",".join(str(v) for v in row.values()) + "\n")


def write_markdown(path, lines):
    """Writes a benchmark's readable table (lines of markdown) to `path` and prints it."""
    text_ = "\n".join(lines) + "\n"
    with open(path, "w") as f:
        f.write(text_)
    print(text_, end="")
