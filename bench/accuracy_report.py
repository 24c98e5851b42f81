#!/usr/bin/env python3
"""Table and plot of an `ertvr accuracy` run: what each knob costs in error and buys in time.

    python3 bench/accuracy_report.py OUT      (OUT = the folder `ertvr accuracy --out OUT` wrote)

Reads OUT/accuracy.csv (one row per setting) and OUT/accuracy.json (machine, date, commit, the reference and
the scene's settings, the difference images). Writes:
  OUT/accuracy.md   one table per knob, the reference stated, the difference images with their scale, the
                    Pareto front
  OUT/pareto.png    RMSE against median frame time for every setting, the Pareto front drawn and labelled
The table needs only the standard library; the plot needs matplotlib (Debian: python3-matplotlib) and is
skipped with a message when it is missing.
"""
import csv
import json
import math
import os
import sys

KNOB_ORDER = ["reference", "step", "ert", "interpolation", "precision", "macrocell", "blocks", "tiles", "encoding"]
KNOB_TITLE = {
    "reference": "Reference, rendered again (must be exact)",
    "step": "Sample step (voxels; opacity corrected for the step)",
    "ert": "ERT threshold (opacity at which a ray stops; off = 1.0)",
    "interpolation": "Interpolation",
    "precision": "Accumulation precision",
    "macrocell": "Empty-space skipping (macrocell size in voxels; off = no skipping)",
    "blocks": "Block count v (block-cyclic, global ERT)",
    "tiles": "Tile count s (block-cyclic, global ERT)",
    "encoding": "Subimage transport precision (block-cyclic, global ERT)",
}
ZERO_LABEL = "0 (exact)"


def warn(msg):
    print(f"accuracy_report.py: {msg}", file=sys.stderr)


def num(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(v) else v


def read_rows(out):
    with open(os.path.join(out, "accuracy.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for key in ("rmse_alone", "max_abs_alone", "psnr_alone_db", "rmse", "max_abs", "psnr_db", "rmse_to_scene",
                    "max_abs_to_scene", "median_ms", "median_cpu_ms"):
            r[key] = num(r[key])
        for key in ("samples", "subimage_bytes", "transparency_requests"):
            v = num(r.get(key))
            r[key] = None if v is None else int(v)
        r["baseline"] = r["baseline"] == "1"
    return rows


def by_knob(rows):
    knobs = {}
    for r in rows:
        knobs.setdefault(r["knob"], []).append(r)
    order = [k for k in KNOB_ORDER if k in knobs] + [k for k in knobs if k not in KNOB_ORDER]
    return [(k, knobs[k]) for k in order]


def sci(x):
    if x is None:
        return "-"
    return "0" if x == 0 else f"{x:.2e}"


def psnr(x):
    return "-" if x is None else ("inf" if math.isinf(x) else f"{x:.1f}")


def ratio(x, base):
    return "-" if x is None or not base else f"{x / base:.2f}"


def spec_text(s):
    skipping = f"macrocell {s['macrocell']}" if s["empty_space_skipping"] else "no empty-space skipping"
    ert = "ERT off" if s["ert_threshold"] >= 1 else f"ERT {s['ert_threshold']:g}"
    shading = "shading on" if s["shading"] else "shading off"
    return f"step {s['step']:g} voxel, {ert}, {s['interpolation']}, {s['precision']}, {skipping}, {shading}"


def label(r):
    return f"{r['knob']} {r['setting']}"


def pareto_front(rows):
    """Settings no other setting beats in both time and error, fastest first."""
    points = [r for r in rows if r["median_cpu_ms"] is not None and r["rmse"] is not None]
    front = [r for r in points
             if not any(q["median_cpu_ms"] <= r["median_cpu_ms"] and q["rmse"] <= r["rmse"]
                        and (q["median_cpu_ms"] < r["median_cpu_ms"] or q["rmse"] < r["rmse"]) for q in points)]
    return sorted(front, key=lambda r: r["median_cpu_ms"])


def write_md(out, meta, rows):
    m = meta.get("machine", {})
    dist = meta.get("distributed")
    lines = [f"# Accuracy against time: {os.path.basename(meta.get('scene_file', '?'))}", ""]
    w, h = meta.get("image", ["?", "?"])
    dims = "x".join(str(d) for d in meta.get("volume_dims", []))
    lines += [
        f"Scene `{meta.get('scene_file')}` (volume {dims}, image {w}x{h}, view {meta.get('view', 0)}); "
        f"{m.get('cpu', '?')}, {m.get('hardware_threads', '?')} hardware threads; date {meta.get('date')}; "
        f"commit {meta.get('commit')}; run took {meta.get('duration_s', 0):.0f} s.",
        "",
        f"**Reference**: {spec_text(meta['reference'])}; sequential renderer. "
        "Errors are against it, over every channel of every pixel of the premultiplied linear RGBA frame "
        "(alpha included): RMSE, max abs, PSNR = -20 log10(RMSE) (peak 1). N = samples interpolated and "
        "accumulated.",
        "",
        f"**Scene's settings**: {spec_text(meta['scene_settings'])}. Each knob is swept on its own; the row marked "
        "*scene* is the scene's own setting. Per setting two frames:",
        "",
        "- **knob alone**: the reference with only this setting changed, so its error is the knob's own "
        "(rendered once, not timed);",
        "- **at the scene's settings**: the scene's settings with this one changed, the frame that is timed. Its "
        "error is what a user gets, but it carries the other settings' error too (at ERT 0.99 mostly ERT's, which "
        "hides the step's).",
        "",
        f"**Time**: median of {meta.get('frames')} frame(s) after one warm-up, at the scene's settings; "
        f"{meta.get('timed_together', 'all settings')} built at once and rendered in turn, frame after frame, so "
        "that machine noise hits them alike. 'ms' is wall time, 'CPU ms' the CPU time of every process that "
        "worked on the frame (less disturbed when other work shares the machine; the ratios and the plot use it). "
        f"Sequential rows: the kernel's frame on {meta.get('threads')} thread(s).",
    ]
    if dist:
        lines[-1] += (f" Distributed rows: the launcher's frame time of the {dist['method']} method with "
                      f"{dist['ert']} ERT, {dist['renderers']} renderers and {dist['compositors']} compositor(s) "
                      f"({dist['service_threads']} thread each) on this same machine, at the scene's settings, CPU "
                      "summed over the launcher, renderers and compositors; the "
                      f"row marked *default* is `ertvr render`'s v = {dist['default_blocks']}, "
                      f"s = {dist['default_tiles']}, subimages in {dist.get('default_subimage_encoding', 'float')}. A distributed "
                      "knob's own error ('own') is that of the same setting with ERT none (its frame does not depend on "
                      "when the transparency arrives) against the sequential frame with ERT off; with global ERT the "
                      "frame also varies with the freshness of the transparency ('to sequential': against the "
                      "sequential frame at the scene's settings), and so does N.")
    lines.append("")

    for knob, krows in by_knob(rows):
        base = next((r for r in krows if r["baseline"]), None)
        distributed = any(r["path"] == "distributed" for r in krows)
        lines += [f"## {KNOB_TITLE.get(knob, knob)}", ""]
        if distributed:
            head = ["setting", "RMSE, own", "max abs, own", "RMSE", "PSNR dB", "RMSE to sequential",
                    "max abs to sequential", "N", "N / default", "ms", "CPU ms", "CPU / default",
                    "subimage MB / frame", "transparency requests"]
        else:
            head = ["setting", "RMSE, knob alone", "max abs, knob alone", "PSNR dB, knob alone",
                    "RMSE at scene's settings", "PSNR dB at scene's settings", "N", "N / scene's", "ms", "CPU ms",
                    "CPU / scene's"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in krows:
            mark = (" (*default*)" if distributed else " (*scene*)") if r["baseline"] else ""
            cells = [f"{r['setting']}{mark}"]
            if distributed:
                cells += [sci(r["rmse_alone"]), sci(r["max_abs_alone"]), sci(r["rmse"]), psnr(r["psnr_db"]),
                          sci(r["rmse_to_scene"]), sci(r["max_abs_to_scene"])]
            else:
                cells += [sci(r["rmse_alone"]), sci(r["max_abs_alone"]), psnr(r["psnr_alone_db"]), sci(r["rmse"]),
                          psnr(r["psnr_db"])]
            cells += [str(r["samples"]), ratio(r["samples"], base and base["samples"]), f"{r['median_ms']:.1f}",
                      f"{r['median_cpu_ms']:.1f}", ratio(r["median_cpu_ms"], base and base["median_cpu_ms"])]
            if distributed:
                cells += ["-" if r["subimage_bytes"] is None else f"{r['subimage_bytes'] / 1e6:.2f}",
                          "-" if r["transparency_requests"] is None else str(r["transparency_requests"])]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")

    diffs = meta.get("diff_images", [])
    if diffs:
        lines += ["## Difference images", "",
                  "For the worst setting of each knob (largest RMSE of its own effect): per pixel the largest "
                  "channel difference, false colour from black (0) through purple, red and orange to pale yellow "
                  "(the scale's top: that frame's max abs difference, in the table).", "",
                  "| knob | setting | frame | against | scale: pale yellow = | image |", "|---|---|---|---|---|---|"]
        for d in diffs:
            lines.append(f"| {d['knob']} | {d['setting']} | {d['frame']} | {d['against']} | "
                         f"{d['scale_max_abs']:.3g} | ![]({d['file']}) |")
        lines.append("")

    front = pareto_front(rows)
    lines += ["## Pareto front (error against time, every setting)", "",
              "Frames at the scene's settings with one knob changed (the timed frames): the settings that no other "
              "beats in both CPU time and RMSE, fastest first (plot: pareto.png).", "",
              "| setting | CPU ms | ms | RMSE | PSNR dB |", "|---|---|---|---|---|"]
    for r in front:
        lines.append(f"| {label(r)} | {r['median_cpu_ms']:.1f} | {r['median_ms']:.1f} | {sci(r['rmse'])} | "
                     f"{psnr(r['psnr_db'])} |")
    lines.append("")
    path = os.path.join(out, "accuracy.md")
    with open(path, "w") as f:
        f.write("\n".join(lines))
    return path


def plot_pareto(out, meta, rows, matplotlib, plt):
    points = [r for r in rows if r["median_cpu_ms"] is not None and r["rmse"] is not None]
    positive = [r["rmse"] for r in points if r["rmse"] > 0]
    floor = min(positive) / 10 if positive else 1e-8  # where exact settings (RMSE 0) are drawn
    y = lambda r: r["rmse"] if r["rmse"] > 0 else floor
    fig, ax = plt.subplots(figsize=(9, 6))
    cmap = plt.get_cmap("tab10")
    for i, (knob, krows) in enumerate(by_knob(points)):
        marker = "s" if krows[0]["path"] == "distributed" else "o"
        ax.scatter([r["median_cpu_ms"] for r in krows], [y(r) for r in krows], color=cmap(i % 10), marker=marker,
                   s=36, label=KNOB_TITLE.get(knob, knob).split(" (")[0], zorder=3)
    front = pareto_front(points)
    ax.plot([r["median_cpu_ms"] for r in front], [y(r) for r in front], color="black", lw=1.2, zorder=2,
            drawstyle="steps-post", label="Pareto front")
    ax.scatter([r["median_cpu_ms"] for r in front], [y(r) for r in front], facecolors="none", edgecolors="black",
               s=110, lw=1.2, zorder=4)
    for i, r in enumerate(front):  # labels alternate above and below, so neighbours do not overlap
        ax.annotate(label(r), (r["median_cpu_ms"], y(r)), textcoords="offset points",
                    xytext=(6, 5 if i % 2 == 0 else -12), fontsize=8)
    ax.axhline(floor, color="grey", lw=0.6, ls=":")
    ax.text(0.01, floor, ZERO_LABEL, transform=ax.get_yaxis_transform(), va="bottom", fontsize=8, color="grey")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1, 2, 5)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("median CPU time per frame, all processes (ms)")
    ax.set_ylabel("RMSE against the reference (linear RGBA)")
    fig.text(0.01, 0.005, "each point: the scene's settings with one knob changed; circles: sequential, "
             "squares: distributed", fontsize=8, color="grey")
    ax.set_title(f"{os.path.basename(meta.get('scene_file', '?'))}: error against time "
                 f"(reference: step 1/8, ERT off, float64)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path = os.path.join(out, "pareto.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) == 2 else 2
    out = argv[1]
    try:
        rows = read_rows(out)
        with open(os.path.join(out, "accuracy.json")) as f:
            meta = json.load(f)
    except (OSError, ValueError, KeyError) as e:
        warn(f"cannot read {out}/accuracy.csv and accuracy.json: {e}")
        return 2
    print(write_md(out, meta, rows))
    try:
        import matplotlib
    except ImportError:
        warn("matplotlib is missing (Debian: apt-get install python3-matplotlib): pareto.png is not written")
        return 0
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    print(plot_pareto(out, meta, rows, matplotlib, plt))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
