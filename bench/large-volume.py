#!/usr/bin/env python3
"""A volume no single process here could hold: N^3 uint8 (default 2048^3, 8 G voxels) rendered with r renderers.

Makes the input once (bench/make_large_volume.cpp, compiled here against the HDF5 library: an HDF5 file
with one chunked, gzip-compressed uint8 dataset, written slab by slab; never committed), then runs
  ertvr render SCENE --renderers R --compositors 1 --blocks BxBxB --views 1 --stats ...
while it polls /proc for the peak RSS (VmHWM) of the launcher and of every renderer and compositor it
started, and reads the stats file (the renderers' peak RSS as each reports it, setup and frame times,
N). Then runs the sequential renderer (`--sequential`) under the renderers' memory bound as an address
space limit (prlimit --as), to show it cannot hold the volume. With --setup-renderers it also measures
the setup time against r (on the same file), and with --setup-ship-blocks also with the launcher
shipping the blocks (--ship-blocks).

This machine is shared: whatever else runs takes cores from the renderers. So every run also records
the CPU time the rest of the machine used meanwhile (/proc/stat's busy time less this run's processes'),
and the setup rows give the cores left to the run beside the setup time.

Writes large-volume.{json,csv,md} and the frame (large-volume.png) into --out-dir (default bench/results/<UTC date>) with the machine,
date, commit and this command. The bound, per process: 1.2 x its share (volume bytes / r for a
renderer, 0 for the launcher and the compositor) + 64 MiB.

  bench/large-volume.py [--ertvr build/bin/ertvr] [--size 2048] [--renderers 8] [--blocks 8]
                        [--chunk 32] [--gzip 1] [--data /tmp/ertvr-large] [--setup-renderers 2,4,8]
                        [--setup-ship-blocks] [--out-dir DIR]
"""
import argparse, datetime, json, os, platform, shutil, subprocess, sys, tempfile, threading, time
from report_common import write_markdown

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MiB = 2 ** 20


def make_volume(path, size, chunk, gzip):
    if os.path.exists(path):
        return None
    exe = os.path.join(os.path.dirname(path), "make_large_volume")
    flags = subprocess.run(["pkg-config", "--cflags", "--libs", "hdf5"], check=True, capture_output=True, text=True).stdout.split()
    subprocess.run(["g++", "-O2", "-std=c++20", "-o", exe, os.path.join(root, "bench/make_large_volume.cpp")] + flags, check=True)
    start = time.monotonic()
    tmp = path + ".partial"  # renamed when complete, so an interrupted run is not taken for the input
    subprocess.run([exe, tmp, str(size), str(chunk), str(gzip)], check=True)
    os.rename(tmp, path)
    return time.monotonic() - start


def scene(path, data):
    # The blobs' values run up to 255; the transfer function shows their outer shells faintly and
    # their cores bright, leaving the space between them empty (skipped).
    json.dump({"volume": {"file": data, "dataset": "/volume"},
               "transfer_function": {"points": [
                   {"value": 0, "color": [0, 0, 0], "opacity": 0},
                   {"value": 40, "color": [0.2, 0.4, 1.0], "opacity": 0},
                   {"value": 90, "color": [0.2, 0.9, 0.6], "opacity": 0.05},
                   {"value": 255, "color": [1.0, 0.9, 0.8], "opacity": 0.6}]},
               "camera": {"orbit": {"azimuth": 30, "elevation": 20}},
               "image": {"width": 512, "height": 512},
               "render": {"macrocell": 16}}, open(path, "w"))


def memory(pid):
    """(VmHWM, RssAnon, RssFile) in bytes: the peak, and what the resident pages are now, anonymous
    (heap, stacks: the data) or file-backed (the executable and the libraries it maps)."""
    fields = {}
    try:
        for line in open(f"/proc/{pid}/status"):
            key, _, value = line.partition(":")
            if key in ("VmHWM", "RssAnon", "RssFile"):
                fields[key] = int(value.split()[0]) * 1024
    except OSError:
        return None
    return (fields["VmHWM"], fields.get("RssAnon", 0), fields.get("RssFile", 0)) if "VmHWM" in fields else None


def machine_busy_seconds():
    """CPU time the machine's processes have used since boot (user, nice, system) plus what a hypervisor
    took (steal); interrupts are left out, since this run's own network traffic makes most of them."""
    fields = [int(x) for x in open("/proc/stat").readline().split()[1:]]
    return (sum(fields[:3]) + fields[7]) / os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid):
    """User + system CPU time of the process so far."""
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def descendants(pid):
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            children = open(f"/proc/{p}/task/{p}/children").read().split()
        except OSError:
            continue
        for c in map(int, children):
            out.append(c)
            todo.append(c)
    return out


def cmdline(pid):
    try:
        return open(f"/proc/{pid}/cmdline").read().split("\0")
    except OSError:
        return []


def run_polled(cmd):
    """Runs cmd; returns (exit code, stdout, stderr, {pid: (name, peak RSS bytes, CPU seconds)}, {pid: (largest
    RssAnon, largest RssFile)}, CPU seconds the rest of the machine used meanwhile) for it and its descendants
    (the CPU time as last seen, up to 0.2 s before the process ended)."""
    peaks, rss = {}, {}
    busy_before = machine_busy_seconds()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=root)
    done = threading.Event()

    def poll():
        while not done.is_set():
            for pid in [proc.pid] + descendants(proc.pid):
                mem, cpu = memory(pid), cpu_seconds(pid)
                if mem is not None and cpu is not None:
                    name = os.path.basename((cmdline(pid) or ["?"])[0])
                    peaks[pid] = (name, max(mem[0], peaks.get(pid, (name, 0, 0))[1]), cpu)
                    anon, file = rss.get(pid, (0, 0))
                    rss[pid] = (max(anon, mem[1]), max(file, mem[2]))
            done.wait(0.2)

    poller = threading.Thread(target=poll)
    poller.start()
    out, err = proc.communicate()
    done.set()
    poller.join()
    others = machine_busy_seconds() - busy_before - sum(cpu for _, _, cpu in peaks.values())
    return proc.returncode, out, err, peaks, rss, max(0.0, others)


def baseline_rss(exe):
    """Peak RSS of `exe --help`: what the process costs before it holds any data (its libraries)."""
    code = ("import resource, subprocess, sys; subprocess.run([sys.argv[1], '--help'], stdout=subprocess.DEVNULL, check=True);"
            " print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)")
    return int(subprocess.run([sys.executable, "-c", code, exe], capture_output=True, text=True, check=True).stdout)


def render(o, scene_path, r, work, tag, extra=()):
    stats_path = os.path.join(work, f"{tag}.json")
    cmd = [o.ertvr, "render", scene_path, "--renderers", str(r), "--compositors", "1",
           "--blocks", f"{o.blocks}x{o.blocks}x{o.blocks}", "--tiles", "8x8", "--views", "1", "--timeout", "3600",
           "--out", os.path.join(work, f"{tag}.png"), "--stats", stats_path, *extra]
    start = time.monotonic()
    rc, out, err, peaks, rss, others = run_polled(cmd)
    wall = time.monotonic() - start
    if rc != 0:
        sys.exit(f"{' '.join(cmd)} failed ({rc}):\n{err}")
    return cmd, json.load(open(stats_path)), peaks, wall, out, rss, others


def setup_row(r, ship, st, peaks, wall, others):
    renderers = [(v, c) for n, v, c in peaks.values() if n == "ertvr-render"]
    launcher = [(v, c) for n, v, c in peaks.values() if n == "ertvr"]
    progress = st["cluster"].get("progress", [])
    return {"renderers": r, "ship_blocks": ship, "setup_ms": st["setup_ms"], "frame_ms": st["frames"][0]["wall_ms"],
            "renderer_peak_rss_max_bytes": max(v for v, c in renderers), "launcher_peak_rss_bytes": max(v for v, c in launcher),
            "launcher_cpu_s": max(c for v, c in launcher),
            "share_bytes": st["cluster"]["volume_bytes"] / r, "renderer_cpu_s_max": max(c for v, c in renderers),
            "renderer_cpu_s_sum": sum(c for v, c in renderers), "wall_s": wall, "others_cpu_s": others,
            # Cores the rest of the machine left this run, on average over it.
            "cores_left": os.cpu_count() - others / wall, "progress": progress}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ertvr", default=os.path.join(root, "build/bin/ertvr"))
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--renderers", type=int, default=8)
    ap.add_argument("--blocks", type=int, default=8, help="blocks per axis")
    ap.add_argument("--chunk", type=int, default=32)
    ap.add_argument("--gzip", type=int, default=1)
    ap.add_argument("--data", default="/tmp/ertvr-large")
    ap.add_argument("--setup-renderers", default="", help="also measure setup for these r (comma-separated)")
    ap.add_argument("--setup-ship-blocks", action="store_true", help="and for each also with --ship-blocks")
    ap.add_argument("--out-dir")
    o = ap.parse_args()
    day = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
    out_dir = o.out_dir or os.path.join(root, "bench/results", day)
    os.makedirs(out_dir, exist_ok=True)
    os.makedirs(o.data, exist_ok=True)
    data = os.path.join(o.data, f"volume-{o.size}-c{o.chunk}-gz{o.gzip}.h5")
    made_s = make_volume(data, o.size, o.chunk, o.gzip)
    voxels = o.size ** 3
    bins = os.path.dirname(o.ertvr)
    baselines = {name: baseline_rss(os.path.join(bins, name)) for name in ("ertvr", "ertvr-render", "ertvr-composite")}

    with tempfile.TemporaryDirectory() as work:
        scene_path = os.path.join(work, "large.json")
        scene(scene_path, data)
        cmd, stats, peaks, wall, _, rss_max, main_others = render(o, scene_path, o.renderers, work, "main")
        shutil.copy(os.path.join(work, "main.png"), os.path.join(out_dir, "large-volume.png"))
        frame = stats["frames"][0]
        share = stats["cluster"]["volume_bytes"] / o.renderers
        bound = lambda s: 1.2 * s + 64 * MiB
        processes = []
        for pid, (name, rss, cpu) in sorted(peaks.items()):
            s = share if name == "ertvr-render" else 0
            processes.append({"process": name, "pid": pid, "peak_rss_bytes": rss, "cpu_s": cpu, "share_bytes": s,
                              "bound_bytes": bound(s), "within_bound": rss <= bound(s),
                              "baseline_bytes": baselines.get(name), "rss_anon_max_bytes": rss_max[pid][0],
                              "rss_file_max_bytes": rss_max[pid][1]})
        # What a renderer reports (getrusage in the process itself) next to the poll's VmHWM.
        frame_renderers = [{"rank": r["rank"], "peak_rss_bytes": r["peak_rss_bytes"], "cpu_ms": r.get("cpu_ms"),
                            "render_ms": r.get("render_ms")} for r in frame["renderers"]]

        # The sequential renderer under the same per-process limit: the address space a renderer may use.
        limit = int(bound(share))
        seq_cmd = ["prlimit", f"--as={limit}", o.ertvr, "render", scene_path, "--sequential", "--views", "1",
                   "--out", os.path.join(work, "seq.png"), "--stats", os.path.join(work, "seq.json")]
        start = time.monotonic()
        seq_rc, _, seq_err, seq_peaks, _, _ = run_polled(seq_cmd)
        seq = {"command": " ".join(seq_cmd), "limit_bytes": limit, "exit_code": seq_rc, "seconds": time.monotonic() - start,
               "stderr": seq_err.strip().splitlines()[-1] if seq_err.strip() else "",
               "peak_rss_bytes": max((rss for n, rss, cpu in seq_peaks.values()), default=0),
               "needs_bytes": voxels * 4 + voxels * 1}  # the float Volume, then its uint8 brick

        setup_rows = []
        runs = [(r, ship) for r in [int(x) for x in o.setup_renderers.split(",") if x]
                for ship in ([False, True] if o.setup_ship_blocks else [False])]
        for r, ship in runs:
            tag = f"setup-{r}" + ("-ship" if ship else "")
            _, st, pk, w, _, _, others = render(o, scene_path, r, work, tag, ["--ship-blocks"] if ship else [])
            setup_rows.append(setup_row(r, ship, st, pk, w, others))
            print(f"setup r={r}{' shipped' if ship else ''}: {st['setup_ms'] / 1000:.1f} s, frame"
                  f" {st['frames'][0]['wall_ms'] / 1000:.1f} s, the machine's other CPU {others:.1f} s", flush=True)

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
    mem = next(int(l.split()[1]) * 1024 for l in open("/proc/meminfo") if l.startswith("MemTotal"))
    meta = {"machine": {"cpu": cpu, "cores": os.cpu_count(), "memory_bytes": mem, "host": platform.node()}, "date": day,
            "commit": commit, "command": " ".join(sys.argv), "render_command": " ".join(cmd),
            "baseline_rss_bytes": baselines,
            "input": {"file": data, "bytes": os.path.getsize(data), "dims": [o.size] * 3, "type": "uint8",
                      "chunk": [o.chunk] * 3, "gzip": o.gzip, "made_seconds": made_s}}
    sequential_samples = None  # the sequential renderer cannot run here, so N_s is not known
    result = {"meta": meta, "voxels": voxels, "renderers": o.renderers, "share_bytes": share,
              "setup_ms": stats["setup_ms"], "frame_ms": frame["wall_ms"], "samples": frame["samples"],
              "sequential_samples": sequential_samples, "launcher_wall_s": wall, "processes": processes,
              "renderers_reported": frame_renderers, "sequential_under_limit": seq, "setup_against_r": setup_rows,
              "others_cpu_s": main_others}
    json.dump(result, open(os.path.join(out_dir, "large-volume.json"), "w"), indent=1)
    with open(os.path.join(out_dir, "large-volume.csv"), "w") as csv:
        csv.write("process,pid,peak_rss_bytes,cpu_s,share_bytes,bound_bytes,within_bound,baseline_rss_bytes\n")
        for p in processes:
            csv.write(f"{p['process']},{p['pid']},{p['peak_rss_bytes']},{p['cpu_s']},{p['share_bytes']:.0f},{p['bound_bytes']:.0f},"
                      f"{p['within_bound']},{p['baseline_bytes']}\n")

    services = [p for p in processes if p["process"] != "ertvr"]
    worst = max(p["peak_rss_bytes"] / p["bound_bytes"] for p in services)
    launcher = next(p for p in processes if p["process"] == "ertvr")
    md = [f"# A volume larger than any one process: {o.size}^3 uint8 ({voxels / 2**30:.0f} Gi voxels), r = {o.renderers}\n",
          f"Machine: {cpu}, {os.cpu_count()} cores, {mem / 2**30:.1f} GiB RAM; date {day}; commit `{commit}`.",
          f"Command: `{meta['command']}`; the render: `{meta['render_command']}`.\n",
          f"Input: `{data}` ({os.path.getsize(data) / 2**30:.2f} GiB), one HDF5 dataset {o.size}^3 uint8, chunks {o.chunk}^3,"
          f" gzip level {o.gzip}" + (f", made in {made_s:.0f} s" if made_s else " (made by an earlier run)") +
          " by bench/make_large_volume.cpp. Each renderer reads its blocks (with their ghost layer) as hyperslabs.\n",
          f"- setup (launch, every renderer reading its share, macrocells): **{stats['setup_ms'] / 1000:.1f} s**",
          f"- frame (512 x 512, global ERT): **{frame['wall_ms'] / 1000:.1f} s**, N = {frame['samples']:,} samples",
          f"- N / N_s: not computable here: the sequential renderer cannot hold the volume (below)",
          f"- renderers and compositor: largest peak RSS / bound **{worst:.3f}** ({'within' if worst <= 1 else 'OVER'} the bound)",
          f"- launcher (`ertvr`, share 0): peak RSS {launcher['peak_rss_bytes'] / MiB:.1f} MiB against the bound of 64 MiB"
          f" ({'within' if launcher['peak_rss_bytes'] <= launcher['bound_bytes'] else 'OVER'} it): its baseline (`ertvr --help`:"
          f" the executable and the libraries it links) is {launcher['baseline_bytes'] / MiB:.1f} MiB; the run adds"
          f" {(launcher['peak_rss_bytes'] - launcher['baseline_bytes']) / MiB:.1f} MiB\n",
          "Peak RSS per process (VmHWM polled from /proc every 0.2 s; the renderers' own getrusage figures are in the JSON),",
          "against its share of the volume in the file's type (volume bytes / r; 0 for the launcher and the compositor)",
          "and the bound 1.2 x share + 64 MiB; baseline: the same executable's peak RSS for `--help` (its libraries and",
          "their initialisers, before it holds any data); RssAnon and RssFile: the largest each was over the polls,",
          "anonymous pages (the data, heap, stacks) and pages of mapped files (the executable and its libraries):\n",
          "| process | pid | peak RSS MiB | share MiB | bound MiB | peak / bound | baseline MiB | RssAnon max MiB | RssFile max MiB | CPU s |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for p in processes:
        md.append(f"| {p['process']} | {p['pid']} | {p['peak_rss_bytes'] / MiB:.1f} | {p['share_bytes'] / MiB:.1f} |"
                  f" {p['bound_bytes'] / MiB:.1f} | {p['peak_rss_bytes'] / p['bound_bytes']:.3f} | {p['baseline_bytes'] / MiB:.1f} |"
                  f" {p['rss_anon_max_bytes'] / MiB:.1f} | {p['rss_file_max_bytes'] / MiB:.1f} | {p['cpu_s']:.1f} |")
    md += ["", f"The sequential renderer under the same limit (`prlimit --as={limit}`, {limit / MiB:.0f} MiB of address space):"
               f" exit code {seq['exit_code']} after {seq['seconds']:.1f} s, peak RSS {seq['peak_rss_bytes'] / MiB:.0f} MiB;"
               f" it says: `{seq['stderr']}`. It needs the volume as floats and then its brick:"
               f" {seq['needs_bytes'] / 2**30:.1f} GiB ({'more' if seq['needs_bytes'] > mem else 'less'} than this machine's"
               f" {mem / 2**30:.1f} GiB)."]
    if setup_rows:
        rows = setup_rows + [setup_row(o.renderers, False, stats, peaks, wall, main_others)]
        md += ["", f"Setup against r (same file, same scene, {os.cpu_count()} cores). CPU: each process's user + system"
                   " time over the run, nearly all of it setup (the launcher's: reading and shipping, with --ship-blocks)."
                   " Others' CPU: what the rest of the machine (other sessions' builds and runs) used during the run;"
                   " cores left: the cores it left this run on average. Bound: the setup the work allows on the cores"
                   " left, max(slowest process's CPU, all their CPU / min(processes working, cores left)); setup / bound"
                   " near 1 means nothing serialises them:\n",
               "| r | blocks shipped | setup s | frame s | renderer peak RSS max MiB | share MiB | launcher peak RSS MiB |"
               " launcher CPU s | renderer CPU s, max | renderers' CPU s, sum | others' CPU s | cores left | bound s | setup / bound |",
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for s in sorted(rows, key=lambda x: (x["renderers"], x["ship_blocks"])):
            working = s["renderers"] + (1 if s["ship_blocks"] else 0)
            busiest = max(s["renderer_cpu_s_max"], s["launcher_cpu_s"] if s["ship_blocks"] else 0)
            total = s["renderer_cpu_s_sum"] + (s["launcher_cpu_s"] if s["ship_blocks"] else 0)
            bound_s = max(busiest, total / max(1e-9, min(working, s["cores_left"])))
            md.append(f"| {s['renderers']} | {'yes' if s['ship_blocks'] else 'no'} | {s['setup_ms'] / 1000:.1f} |"
                      f" {s['frame_ms'] / 1000:.1f} | {s['renderer_peak_rss_max_bytes'] / MiB:.0f} | {s['share_bytes'] / MiB:.0f} |"
                      f" {s['launcher_peak_rss_bytes'] / MiB:.0f} | {s['launcher_cpu_s']:.1f} | {s['renderer_cpu_s_max']:.1f} |"
                      f" {s['renderer_cpu_s_sum']:.1f} | {s['others_cpu_s']:.1f} | {s['cores_left']:.2f} | {bound_s:.1f} |"
                      f" {s['setup_ms'] / 1000 / bound_s:.2f} |")
    write_markdown(os.path.join(out_dir, "large-volume.md"), md)


if __name__ == "__main__":
    main()
