#!/usr/bin/env python3
"""Tables and plots of an `ertvr bench` run, laid out like the paper's Table 1 and Table 2.

    python3 bench/report.py OUT        (OUT = bench/results/<date>/, written by `ertvr bench`)

Reads OUT/frames.csv, OUT/processes.csv, OUT/meta.json, OUT/images/<dataset>_<method>.png and the paper's
numbers in bench/paper_table1.json (beside this script). Writes:
  OUT/table1.md       headline (N / N_s, R_N, the paper's beside) and Table 1 per data set
  OUT/table2.md       the parameters r, c, v, s (cyclic) and the SRC/SRCLB margin per data set and p
  OUT/summary.csv     one row per (dataset, p, method): means, max difference, peak RSS against volume / r
  OUT/time_vs_p.png, OUT/samples_vs_p.png, OUT/memory.png, OUT/images_<dataset>.png
Anything absent (a method, a data set, a p, an image, a file) leaves "-" in the tables and a gap in the
plots. Standard library plus matplotlib, which it installs with pip when it is missing.
"""
import csv
import math
import os
import statistics
import sys

from report_common import DASH, as_int, duration, f_M, f_diff, f_r, import_pyplot, mean, num, p_axis, ratio, read_json, sig, table, text, warn

METHODS = ["sequential", "src", "srclb", "cyclic-local", "cyclic-global", "cyclic-ready"]
LABEL = {"sequential": "sequential", "src": "SRC", "srclb": "SRCLB",
         "cyclic-local": "cyclic, local ERT", "cyclic-global": "cyclic, global ERT (proposed)",
         "cyclic-ready": "cyclic, global ERT, ready schedule"}
COLOUR = {"sequential": "black", "src": "tab:blue", "srclb": "tab:orange",
          "cyclic-local": "tab:green", "cyclic-global": "tab:red", "cyclic-ready": "tab:purple"}
MARKER = {"sequential": "o", "src": "s", "srclb": "^", "cyclic-local": "v", "cyclic-global": "D", "cyclic-ready": "P"}
PAPER_JSON = os.path.join(os.path.dirname(os.path.abspath(__file__)), "paper_table1.json")


# ---------------------------------------------------------------------------------------------- input

def read_csv(path):
    if not os.path.exists(path):
        warn(f"{path} is missing: its cells stay '{DASH}'")
        return []
    try:
        with open(path, newline="") as f:
            return [{(k or "").strip(): v for k, v in row.items()} for row in csv.DictReader(f)]
    except (OSError, csv.Error, UnicodeDecodeError) as e:
        warn(f"cannot read {path}: {e}")
        return []


def vmax(values):
    v = [x for x in values if x is not None]
    return max(v) if v else None


class Bench:
    """Everything read from OUT and the paper, with the aggregates the tables and plots need."""

    def __init__(self, out):
        self.out = out
        self.meta = read_json(os.path.join(out, "meta.json"), "machine, date and parameters stay '-'")
        self.paper = read_json(PAPER_JSON, "the paper's columns stay '-'")
        frames = read_csv(os.path.join(out, "frames.csv"))
        procs = read_csv(os.path.join(out, "processes.csv"))

        # data sets: meta.json's order first, then whatever else frames.csv holds
        self.ds_meta = {}
        order = []
        for d in self.meta.get("datasets") or []:
            if isinstance(d, dict) and d.get("name"):
                self.ds_meta[d["name"]] = d
                order.append(d["name"])
        self.frames = {}       # (ds, p, method) -> [row]
        for row in frames:
            ds, p, m = text(row.get("dataset")), as_int(row.get("p")), text(row.get("method"))
            if ds is None or p is None or m is None:
                continue
            self.frames.setdefault((ds, p, m), []).append(row)
            if ds not in order:
                order.append(ds)
        self.datasets = order
        self.methods = METHODS + sorted({k[2] for k in self.frames} - set(METHODS))
        self.ps = {ds: sorted({k[1] for k in self.frames if k[0] == ds}) for ds in order}

        self.procs = {}        # (ds, p, method) -> [row]
        for row in procs:
            key = (text(row.get("dataset")), as_int(row.get("p")), text(row.get("method")))
            if None not in key:
                self.procs.setdefault(key, []).append(row)

        # sequential samples per view: at each p, and over all p as the fallback
        self.seq_view = {}     # (ds, p) -> {view: samples}
        seq_all = {}           # ds -> {view: [samples]}
        for (ds, p, m), rows in self.frames.items():
            if m != "sequential":
                continue
            for row in rows:
                v, n = as_int(row.get("view")), num(row.get("samples"))
                if v is not None and n is not None:
                    self.seq_view.setdefault((ds, p), {})[v] = n
                    seq_all.setdefault(ds, {}).setdefault(v, []).append(n)
        self.seq_any = {ds: {v: statistics.mean(ns) for v, ns in views.items()} for ds, views in seq_all.items()}

        self.params = self._parameters()
        self.stats = {key: self._aggregate(key) for key in self.frames}
        # keys with processes but no frames still get a summary row
        for key in self.procs:
            if key not in self.stats and key[0] in self.ps:
                self.stats[key] = self._aggregate(key)

    # --- aggregation

    def seq_samples(self, ds, p):
        """Sequential samples per view for (ds, p): those measured beside p, else those of any p."""
        return self.seq_view.get((ds, p)) or self.seq_any.get(ds) or {}

    def _aggregate(self, key):
        ds, p, m = key
        rows = self.frames.get(key, [])
        col = lambda name: [num(r.get(name)) for r in rows]
        first = lambda name: next((text(r.get(name)) for r in rows if text(r.get(name))), None)
        s = {"views": len({as_int(r.get("view")) for r in rows} - {None}) or len(rows),
             "wall_ms": mean(col("wall_ms")),
             "wall_ms_median": statistics.median([x for x in col("wall_ms") if x is not None])
             if any(x is not None for x in col("wall_ms")) else None,
             "samples": mean(col("samples")),
             "critical_path_ms": mean(col("critical_path_ms")),
             "cpu_ms": mean(col("cpu_ms")),
             "max_abs_diff_mean": mean(col("max_abs_diff")),
             "idle_ms_max": mean(col("idle_ms_max")), "idle_ms_mean": mean(col("idle_ms_mean")),
             "staleness_mean": mean(col("staleness_mean")),
             "blocks_exact": mean(col("blocks_exact")), "blocks_stale": mean(col("blocks_stale")),
             "max_abs_diff_max": vmax(col("max_abs_diff")),
             "renderers": as_int(first("renderers")), "compositors": as_int(first("compositors")),
             "blocks": first("blocks"), "tiles": first("tiles")}
        if m == "sequential" and s["critical_path_ms"] is None:
            s["critical_path_ms"] = s["wall_ms"]
        # N / N_s over the views both have, so a missing frame does not bias it
        seq = self.seq_samples(ds, p)
        pairs = [(num(r.get("samples")), seq.get(as_int(r.get("view")))) for r in rows]
        pairs = [(n, q) for n, q in pairs if n is not None and q]
        s["ratio"] = sum(n for n, _ in pairs) / sum(q for _, q in pairs) if pairs else None
        s["ratio_view_mean"] = statistics.mean(n / q for n, q in pairs) if pairs else None
        s["ratio_view_max"] = max(n / q for n, q in pairs) if pairs else None
        # memory: renderer-like processes (everything but compositors and the launcher)
        prs = self.procs.get(key, [])
        role = lambda r: (text(r.get("role")) or "").lower()
        rend = [r for r in prs if "comp" not in role(r) and "launch" not in role(r) and "client" not in role(r)]
        comp = [r for r in prs if "comp" in role(r)]
        s["peak_rss_max"] = vmax(num(r.get("peak_rss_bytes")) for r in rend)
        s["peak_rss_mean"] = mean(num(r.get("peak_rss_bytes")) for r in rend)
        if s["peak_rss_max"] is None:      # no processes.csv rows: the frames' own maximum
            s["peak_rss_max"] = vmax(col("peak_rss_max_bytes"))
        s["compositor_rss_max"] = vmax(num(r.get("peak_rss_bytes")) for r in comp)
        vol = vmax(num(r.get("volume_bytes")) for r in prs)
        if vol is None:
            vol = vmax(num(r.get("volume_bytes")) for k, rs in self.procs.items() if k[0] == ds for r in rs)
        if vol is None:
            dims = self.ds_meta.get(ds, {}).get("dims")
            if isinstance(dims, list) and dims and all(num(d) for d in dims):
                vol = 4.0 * math.prod(num(d) for d in dims)
        s["volume_bytes"] = vol
        r = s["renderers"]
        if r is None and rend:
            r = len({as_int(x.get("rank")) for x in rend})
            s["renderers"] = r
        if m == "sequential" and r is None:
            s["renderers"] = r = 1
        s["rss_ratio"] = ratio(s["peak_rss_max"], vol / r) if vol and r else None
        return s

    def get(self, ds, p, m, field):
        s = self.stats.get((ds, p, m))
        return None if s is None else s.get(field)

    def n_s(self, ds, p):
        seq = self.seq_samples(ds, p)
        return statistics.mean(seq.values()) if seq else None

    # --- parameters (meta.json, with frames.csv as the fallback)

    def _parameters(self):
        par = {}               # (ds, p, kind) -> dict, kind in cyclic, src, srclb
        for e in self.meta.get("parameters") or []:
            if not isinstance(e, dict):
                continue
            ds, p, m = text(e.get("dataset")), as_int(e.get("p")), (text(e.get("method")) or "").lower()
            if ds is None or p is None:
                continue
            kind = "cyclic" if m.startswith("cyclic") else m
            if kind == "cyclic" and (ds, p, "cyclic") in par and m != "cyclic-global":
                continue       # prefer the proposed method's when both cyclic runs are listed
            par[(ds, p, kind)] = e
        return par

    def param(self, ds, p, kind, field):
        e = self.params.get((ds, p, kind), {})
        v = e.get(field)
        if v is None and field == "margin_voxels":
            v = e.get("margin")
        if v is None:          # fall back on what the frames carry
            method = {"cyclic": "cyclic-global", "src": "src", "srclb": "srclb"}.get(kind, kind)
            s = self.stats.get((ds, p, method)) or (self.stats.get((ds, p, "cyclic-local")) if kind == "cyclic" else None)
            if s and field in s:
                v = s[field]
        if isinstance(v, list):
            v = "x".join(str(x) for x in v)
        return v

    # --- the paper

    def paper_name(self, ds):
        return text(self.ds_meta.get(ds, {}).get("paper"))

    def paper_ds(self, ds):
        name = self.paper_name(ds)
        return (self.paper.get("datasets") or {}).get(name) if name else None

    def paper_row(self, ds, p):
        pd = self.paper_ds(ds)
        if not pd:
            return None
        return next((r for r in pd.get("rows", []) if r.get("p") == p), None)


# ------------------------------------------------------------------------------------------- formatting

def f_ms(x):
    return sig(x)


def f_paper(row, key, kind="plain"):
    """A paper cell as printed; '~' marks the numbers that bench/paper_table1.json lists as derived."""
    if not row or row.get(key) is None:
        return DASH
    v = row[key]
    if kind == "ratio":
        s = f"{v:.2f}"
    elif kind == "M" and isinstance(v, float):
        s = f"{v:.1f}"
    else:
        s = f"{v:g}" if isinstance(v, float) else str(v)
    return ("~" if key in (row.get("derived") or {}) else "") + s


def machine(meta):
    m = meta.get("machine")
    if isinstance(m, dict) and m:
        return ", ".join(f"{k} {v}" for k, v in m.items())
    return str(m) if m else DASH


def ds_title(b, ds):
    d = b.ds_meta.get(ds, {})
    bits = []
    if d.get("dims"):
        bits.append("x".join(str(x) for x in d["dims"]) + " voxels")
    if d.get("image"):
        bits.append("image " + "x".join(str(x) for x in d["image"]))
    pd, name = b.paper_ds(ds), b.paper_name(ds)
    if pd:
        bits.append(f"paper counterpart {name}: {pd.get('name', '')}, "
                    + "x".join(str(x) for x in pd.get("dims", [])) + f", N_s = {pd.get('N_s') if pd.get('N_s') is not None else 'not measured'}"
                    + (" M" if pd.get("N_s") is not None else ""))
    elif name:
        bits.append(f"paper counterpart {name} (not in bench/paper_table1.json)")
    else:
        bits.append("no paper counterpart")
    return f"{ds} ({'; '.join(bits)})"


# ---------------------------------------------------------------------------------------------- table 1

def write_table1(b):
    meta = b.meta
    o = ["# Table 1: execution time and rendered samples (`ertvr bench`)\n\n"]
    o.append(f"- Machine: {machine(meta)}\n- Date: {meta.get('date', DASH)}; commit: `{meta.get('commit', DASH)}`; "
             f"duration: {duration(meta.get('duration_s'))}; views per run: {meta.get('views', DASH)}"
             + (f"; options: `{meta['options']}`" if meta.get("options") else "") + "\n")
    cores = (meta.get("machine") or {}).get("cores") if isinstance(meta.get("machine"), dict) else None
    o.append(f"- **Caveat**: every run is on this one machine, whose {cores or 'few'} cores all p processes share, so the wall "
             "time T is not what p cluster nodes would take: it grows with p as the processes queue for the cores. "
             "The figures that carry over to a cluster are the sample counts N, the **critical path** (the longest "
             "chain of dependent work through the frame, as if each process had its own core) and the **total CPU "
             "time** (the work all processes do, which a cluster spreads over p nodes).\n")
    o.append("- Columns, per p (number of processes), all means over the views: T1, N1 = SRC (segmented ray casting: "
             "block-block decomposition, local ERT, binary-swap compositing) wall ms per frame and samples in millions; "
             "T2, N2 = SRCLB (SRC with load balancing through marginal regions); T3, N3 = the proposed method "
             "(block-cyclic decomposition, compositors holding transparency: global ERT, `cyclic-global`); "
             "R_T = T1 / T3, R_N = N1 / N3; N_s = samples of the sequential renderer with ERT; N / N_s for each method "
             "(`cyclic-local` = the same block-cyclic pipeline with local ERT only). N / N_s is taken over the views "
             "both runs have. Paper columns (prefixed with the paper's data set, D1 to D4) are the paper's Table 1 row "
             "for the same p (bench/paper_table1.json; `~` = not legible in the paper, reconstructed there), '-' = not run "
             "or not in the paper.\n")

    # headline
    o.append("\n## Headline: samples against the sequential renderer\n\n")
    rows = []
    for ds in b.datasets:
        pname = b.paper_name(ds) or DASH
        pd = b.paper_ds(ds)
        for p in b.ps[ds]:
            g, l, s = (b.get(ds, p, m, "ratio") for m in ("cyclic-global", "cyclic-local", "src"))
            rn = ratio(b.get(ds, p, "src", "samples"), b.get(ds, p, "cyclic-global", "samples"))
            pr = b.paper_row(ds, p)
            pn3 = ratio(pr.get("N3"), pd.get("N_s")) if pr and pd else None
            rows.append([ds, pname, p, f_r(g), f_r(l), f_r(s), f_r(rn), f_r(pn3), f_paper(pr, "R_N", "ratio")])
    o.append(table(["data set", "paper", "p", "N_global / N_s", "N_local / N_s", "N_SRC / N_s",
                    "R_N = N_SRC / N_global", "paper N3 / N_s", "paper R_N"], rows) if rows else "No frames.\n")

    for ds in b.datasets:
        o.append(f"\n## {ds_title(b, ds)}\n\n")
        if not b.ps[ds]:
            o.append("Not run: frames.csv has no rows for this data set.\n")
            continue
        pn = b.paper_name(ds) if b.paper_ds(ds) else None
        pd = b.paper_ds(ds)
        ns_vals = [b.n_s(ds, p) for p in b.ps[ds]]
        o.append("N_s (sequential, mean over views): " + ", ".join(f"p = {p}: {f_M(n)} M" for p, n in zip(b.ps[ds], ns_vals))
                 + (f"; paper {pn}: {pd['N_s']} M" if pd and pd.get("N_s") is not None else "") + ".\n\n")

        # (a) the paper's layout
        head = ["p", "T1 ms", "N1 M", "T2 ms", "N2 M", "T3 ms", "N3 M", "R_T", "R_N"]
        if pn:
            head += [f"{pn} {h}" for h in ("T1", "N1", "T2", "N2", "T3", "N3", "R_T", "R_N", "N3 / N_s")]
        rows = []
        for p in b.ps[ds]:
            g = lambda m, f: b.get(ds, p, m, f)
            r = [p, f_ms(g("src", "wall_ms")), f_M(g("src", "samples")), f_ms(g("srclb", "wall_ms")), f_M(g("srclb", "samples")),
                 f_ms(g("cyclic-global", "wall_ms")), f_M(g("cyclic-global", "samples")),
                 f_r(ratio(g("src", "wall_ms"), g("cyclic-global", "wall_ms"))),
                 f_r(ratio(g("src", "samples"), g("cyclic-global", "samples")))]
            if pn:
                pr = b.paper_row(ds, p)
                r += [f_paper(pr, "T1"), f_paper(pr, "N1", "M"), f_paper(pr, "T2"), f_paper(pr, "N2", "M"), f_paper(pr, "T3"),
                      f_paper(pr, "N3", "M"), f_paper(pr, "R_T", "ratio"), f_paper(pr, "R_N", "ratio"),
                      f_r(ratio(pr.get("N3"), pd.get("N_s")) if pr else None)]
            rows.append(r)
        o.append("### Table 1 layout\n\n" + table(head, rows))

        # (b) samples against sequential
        head = ["p", "N_s M", "N_SRC / N_s", "N_SRCLB / N_s", "N_local / N_s", "N_global / N_s", "max over views: N_global / N_s"]
        if pn:
            head += [f"{pn} N1 / N_s", f"{pn} N2 / N_s", f"{pn} N3 / N_s"]
        rows = []
        for p in b.ps[ds]:
            r = [p, f_M(b.n_s(ds, p))] + [f_r(b.get(ds, p, m, "ratio")) for m in ("src", "srclb", "cyclic-local", "cyclic-global")]
            r.append(f_r(b.get(ds, p, "cyclic-global", "ratio_view_max")))
            if pn:
                pr = b.paper_row(ds, p)
                r += [f_r(ratio(pr.get(k), pd.get("N_s")) if pr else None) for k in ("N1", "N2", "N3")]
            rows.append(r)
        o.append("\n### Rendered samples against the sequential renderer\n\n" + table(head, rows))

        # (c) the times that carry over
        head = ["p", "T_s ms (sequential)", "critical path SRC", "critical path SRCLB", "critical path global",
                "R_T on critical path (SRC / global)", "CPU ms SRC", "CPU ms SRCLB", "CPU ms global", "CPU ms sequential"]
        rows = []
        for p in b.ps[ds]:
            cp = {m: b.get(ds, p, m, "critical_path_ms") for m in ("src", "srclb", "cyclic-global")}
            cpu = {m: b.get(ds, p, m, "cpu_ms") for m in ("src", "srclb", "cyclic-global", "sequential")}
            rows.append([p, f_ms(b.get(ds, p, "sequential", "wall_ms")), f_ms(cp["src"]), f_ms(cp["srclb"]), f_ms(cp["cyclic-global"]),
                         f_r(ratio(cp["src"], cp["cyclic-global"])), f_ms(cpu["src"]), f_ms(cpu["srclb"]), f_ms(cpu["cyclic-global"]),
                         f_ms(cpu["sequential"])])
        o.append("\n### Critical path and total CPU time (ms per frame, the figures that carry over to a cluster)\n\n" + table(head, rows))

        # (d) image check
        diffs = []
        for m in b.methods:
            if m == "sequential":
                continue
            d = vmax(b.get(ds, p, m, "max_abs_diff_max") for p in b.ps[ds])
            if d is not None:
                diffs.append(f"{LABEL.get(m, m)} {f_diff(d)}")
        if diffs:
            o.append("\nLargest per-channel difference to the sequential image, over all views and p: " + ", ".join(diffs) + ".\n")
    path = os.path.join(b.out, "table1.md")
    with open(path, "w") as f:
        f.write("".join(o))
    return path


# ---------------------------------------------------------------------------------------------- table 2

def write_table2(b):
    t2 = b.paper.get("table2") or {}
    o = ["# Table 2: parameters used\n\n"]
    o.append("Cyclic (the proposed method; cyclic-local uses the same): r renderers, c compositors (p = r + c), "
             "v volume blocks dealt block-cyclically, s screen tiles. SRC and SRCLB: p processes, one subvolume each "
             "(block grid v when the bench reports it) and the SRCLB marginal region in voxels. Paper columns: the "
             "paper's Table 2 for the counterpart data set at the same p (c = p - r; its SRCLB margin was "
             f"{t2.get('srclb_margin_voxels', DASH)} voxels). Date {b.meta.get('date', DASH)}, commit `{b.meta.get('commit', DASH)}`.\n\n")
    allp = sorted({p for ds in b.datasets for p in b.ps[ds]} | {p for (ds, p, _) in b.params if ds in b.ps})
    if not b.datasets:
        o.append("No data sets.\n")
    head, rows = ["p"], []
    for ds in b.datasets:
        head.append(f"{ds} r, c, v, s")
        if b.paper_name(ds) in t2:
            head.append(f"{b.paper_name(ds)} (paper) r, c, v, s")
        head += [f"{ds} SRC v, margin", f"{ds} SRCLB v, margin"]
    for p in allp:
        r = [p]
        for ds in b.datasets:
            run = p in b.ps[ds] or any(k[:2] == (ds, p) for k in b.params)
            rr, cc, vv, ss = (b.param(ds, p, "cyclic", k) for k in ("renderers", "compositors", "blocks", "tiles"))
            r.append(", ".join(str(x) if x is not None else DASH for x in (rr, cc, vv, ss))
                     if run and any(x is not None for x in (rr, cc, vv, ss)) else DASH)
            pn = b.paper_name(ds)
            if pn in t2:
                e = (t2.get(pn) or {}).get(str(p))
                r.append(f"{e[0]}, {p - e[0]}, {e[1]}, {e[2]}" if e else DASH)
            for kind in ("src", "srclb"):
                v, mg = b.param(ds, p, kind, "blocks"), b.param(ds, p, kind, "margin_voxels")
                if not run or (v is None and mg is None and (ds, p, kind) not in b.stats and (ds, p, kind) not in b.params):
                    r.append(DASH)
                else:
                    r.append(f"{v if v is not None else DASH}, {mg if mg is not None else (0 if kind == 'src' else DASH)}")
        rows.append(r)
    if rows:
        o.append(table(head, rows))
    # the paper's whole Table 2, for reference
    pds = [d for d in ("D1", "D2", "D3", "D4") if d in t2]
    if pds:
        ps = sorted({int(p) for d in pds for p in t2[d]})
        o.append("\n## The paper's Table 2 (r, c = p - r, v, s)\n\n")
        prow = []
        for p in ps:
            cells = [p]
            for d in pds:
                e = t2[d].get(str(p))
                cells.append(f"{e[0]}, {p - e[0]}, {e[1]}, {e[2]}" if e else DASH)
            prow.append(cells)
        o.append(table(["p"] + [f"{d} r, c, v, s" for d in pds], prow))
    path = os.path.join(b.out, "table2.md")
    with open(path, "w") as f:
        f.write("".join(o))
    return path


# ------------------------------------------------------------------------------------------- summary.csv

def write_summary(b):
    cols = ["dataset", "paper", "p", "method", "views", "renderers", "compositors", "blocks", "tiles",
            "wall_ms_mean", "wall_ms_median", "critical_path_ms_mean", "cpu_ms_mean", "samples_mean",
            "samples_ratio_to_sequential", "samples_ratio_view_mean", "samples_ratio_view_max",
            "max_abs_diff_mean", "max_abs_diff_max", "peak_rss_max_bytes", "peak_rss_mean_bytes",
            "compositor_peak_rss_max_bytes", "volume_bytes", "peak_rss_over_volume_per_renderer"]
    fields = ["views", "renderers", "compositors", "blocks", "tiles", "wall_ms", "wall_ms_median", "critical_path_ms",
              "cpu_ms", "samples", "ratio", "ratio_view_mean", "ratio_view_max", "max_abs_diff_mean", "max_abs_diff_max",
              "peak_rss_max", "peak_rss_mean", "compositor_rss_max", "volume_bytes", "rss_ratio"]

    def cell(v):
        if v is None:
            return ""
        if isinstance(v, float):
            return str(int(round(v))) if v.is_integer() or abs(v) >= 1e5 else f"{v:.6g}"
        return str(v)
    order = {m: i for i, m in enumerate(b.methods)}
    keys = sorted(b.stats, key=lambda k: (b.datasets.index(k[0]) if k[0] in b.datasets else 1e9, k[1], order.get(k[2], 1e9)))
    path = os.path.join(b.out, "summary.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for k in keys:
            s = b.stats[k]
            w.writerow([k[0], b.paper_name(k[0]) or "", k[1], k[2]] + [cell(s.get(x)) for x in fields])
    return path


# ------------------------------------------------------------------------------------------------ plots

def grid_axes(plt, n, w=5.0, h=3.9):
    ncol = min(n, 3)
    nrow = (n + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(w * ncol, h * nrow + 0.6), squeeze=False)
    flat = [a for row in axes for a in row]
    for a in flat[n:]:
        a.set_visible(False)
    return fig, flat[:n]


def finish(fig, plt, path, handles_labels=None, title=None):
    """Figure title on top, one shared legend below the subplots (space kept for it), saved as PNG."""
    height = fig.get_size_inches()[1]
    top = 1 - 0.32 / height if title else 1
    if title:
        fig.suptitle(title, fontsize=12)
    bottom = 0
    if handles_labels and handles_labels[1]:
        h, l = handles_labels
        ncol = min(len(l), 4)
        fig.legend(h, l, loc="lower center", ncol=ncol, frameon=False, fontsize=9)
        bottom = (0.15 + 0.24 * math.ceil(len(l) / ncol)) / height
    fig.tight_layout(rect=(0, bottom, 1, top))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def collect_legend(axes):
    seen = {}
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(l, h)
    return list(seen.values()), list(seen.keys())


def plot_time(b, plt):
    if not b.datasets:
        return None
    from matplotlib.lines import Line2D
    fig, axes = grid_axes(plt, len(b.datasets))
    used = []
    for ax, ds in zip(axes, b.datasets):
        ps = b.ps[ds]
        for m in b.methods:
            pts = [(p, b.get(ds, p, m, "wall_ms")) for p in ps if b.get(ds, p, m, "wall_ms") is not None]
            if pts:
                ax.plot(*zip(*pts), marker=MARKER.get(m, "o"), color=COLOUR.get(m))
            cpts = [(p, b.get(ds, p, m, "critical_path_ms")) for p in ps if b.get(ds, p, m, "critical_path_ms") is not None]
            if cpts and m != "sequential":
                ax.plot(*zip(*cpts), linestyle="--", marker=MARKER.get(m, "o"), markerfacecolor="none", color=COLOUR.get(m))
            if (pts or cpts) and m not in used:
                used.append(m)
        p_axis(ax, ps)
        ax.set_ylim(bottom=0)
        ax.set_ylabel("ms per frame (mean over views)")
        ax.set_title(ds + (f"  (paper {b.paper_name(ds)})" if b.paper_name(ds) else ""))
    handles = [Line2D([], [], color=COLOUR.get(m), marker=MARKER.get(m, "o")) for m in used]
    labels = [LABEL.get(m, m) for m in used]
    handles += [Line2D([], [], color="grey"), Line2D([], [], color="grey", linestyle="--", marker="o", markerfacecolor="none")]
    labels += ["solid: wall time on this machine", "dashed: critical path"]
    return finish(fig, plt, os.path.join(b.out, "time_vs_p.png"), (handles, labels),
                  "Time per frame against p")


def plot_samples(b, plt):
    if not b.datasets:
        return None
    fig, axes = grid_axes(plt, len(b.datasets))
    pmark = {"N1": ("src", "s", "paper SRC N1 / N_s"), "N2": ("srclb", "^", "paper SRCLB N2 / N_s"),
             "N3": ("cyclic-global", "*", "paper proposed N3 / N_s")}
    for ax, ds in zip(axes, b.datasets):
        ps = b.ps[ds]
        ax.axhline(1.0, color="black", linewidth=1, label="sequential (N_s)")
        for m in b.methods:
            if m == "sequential":
                continue
            pts = [(p, b.get(ds, p, m, "ratio")) for p in ps if b.get(ds, p, m, "ratio") is not None]
            if pts:
                ax.plot(*zip(*pts), marker=MARKER.get(m, "o"), color=COLOUR.get(m), label=LABEL.get(m, m))
        pd = b.paper_ds(ds)
        if pd and pd.get("N_s"):
            for key, (m, mk, lab) in pmark.items():
                pts = [(p, ratio(b.paper_row(ds, p).get(key), pd["N_s"])) for p in ps if b.paper_row(ds, p)]
                pts = [x for x in pts if x[1] is not None]
                if pts:
                    ax.plot(*zip(*pts), linestyle="none", marker=mk, markersize=13 if mk == "*" else 9,
                            markerfacecolor="none" if mk != "*" else COLOUR[m], markeredgecolor=COLOUR[m],
                            alpha=0.7, label=lab)
            if ps and not any(b.paper_row(ds, p) for p in ps):
                ax.text(0.02, 0.97, f"paper {b.paper_name(ds)}: no p in common", transform=ax.transAxes, va="top", fontsize=8)
        p_axis(ax, ps)
        ax.set_ylim(bottom=0)
        ax.set_ylabel("N / N_s (samples against sequential)")
        ax.set_title(ds + (f"  (paper {b.paper_name(ds)})" if b.paper_name(ds) else ""))
    return finish(fig, plt, os.path.join(b.out, "samples_vs_p.png"), collect_legend(axes),
                  "Rendered samples against the sequential renderer with ERT (markers: the paper at the same p)")


def write_schedule(b):
    """schedule.md and schedule.csv: the paper schedule against the ready schedule (only when run)."""
    if not any(k[2] == "cyclic-ready" for k in b.frames):
        return None
    g = lambda ds, p, m, f: b.get(ds, p, m, f)
    rows_csv = []
    o = ["# Schedules of the block-cyclic method with global ERT: paper against ready (`ertvr bench --schedules paper,ready`)\n",
         f"- {machine(b.meta)}",
         f"- Date: {b.meta.get('date', DASH)}; commit: `{b.meta.get('commit', DASH)}`; duration: {duration(b.meta.get('duration_s'))}; "
         f"views per run: {b.meta.get('views', DASH)}; ready wait: {b.meta.get('ready_wait_ms', DASH)} ms",
         "- paper = the paper's order (list L, each block's transparency fetched at its turn and answered at once); "
         "ready = every (block, tile) requested at the frame's start and held by the compositor until exact, pieces "
         "rendered as their exact transparency arrives, the front-most block forced after the bounded wait.",
         "- Columns, means over the views: N / N_s for SRC, paper and ready; wall ms per frame (this 2-core machine, all "
         "processes sharing it); critical path = the longest renderer's frame time (includes its idle time); idle = time "
         "a renderer waited for transparency replies (mean over renderers; max in brackets); staleness = mean over "
         "the replies of (T served - T exact) over the reply's rectangle; stale = blocks rendered with "
         "transparency that was not exact, per frame.\n"]
    header = ["data set", "p", "r", "c", "N_s (M)", "N_SRC / N_s", "N_paper / N_s", "N_ready / N_s",
              "wall paper", "wall ready", "crit. paper", "crit. ready", "idle paper", "idle ready",
              "staleness paper", "staleness ready", "stale blocks paper", "stale blocks ready"]
    rows = []
    for ds in b.datasets:
        for p in b.ps[ds]:
            if (ds, p, "cyclic-ready") not in b.frames:
                continue
            pa, re_ = "cyclic-global", "cyclic-ready"
            idle = lambda m: (f"{f_ms(g(ds, p, m, 'idle_ms_mean'))} ({f_ms(g(ds, p, m, 'idle_ms_max'))})")
            st = lambda m: DASH if g(ds, p, m, "staleness_mean") is None else f"{g(ds, p, m, 'staleness_mean'):.4f}"
            rows.append([ds, p, g(ds, p, pa, "renderers"), g(ds, p, pa, "compositors"), f_M(b.n_s(ds, p)),
                         f_r(g(ds, p, "src", "ratio")), f_r(g(ds, p, pa, "ratio"), 3), f_r(g(ds, p, re_, "ratio"), 3),
                         f_ms(g(ds, p, pa, "wall_ms")), f_ms(g(ds, p, re_, "wall_ms")),
                         f_ms(g(ds, p, pa, "critical_path_ms")), f_ms(g(ds, p, re_, "critical_path_ms")),
                         idle(pa), idle(re_), st(pa), st(re_),
                         f_r(g(ds, p, pa, "blocks_stale"), 1), f_r(g(ds, p, re_, "blocks_stale"), 1)])
            rows_csv.append({"dataset": ds, "p": p, "n_s": b.n_s(ds, p),
                             **{f"{k}_{m}": g(ds, p, full, k2) for m, full in (("src", "src"), ("paper", pa), ("ready", re_))
                                for k, k2 in (("ratio", "ratio"), ("wall_ms", "wall_ms"), ("critical_path_ms", "critical_path_ms"),
                                              ("idle_ms_mean", "idle_ms_mean"), ("idle_ms_max", "idle_ms_max"),
                                              ("staleness", "staleness_mean"), ("blocks_stale", "blocks_stale"))}})
    o.append(table(header, rows))
    # Against the goal N / N_s <= 1.10 on the CT data sets.
    o.append("\n## Against the goal N / N_s <= 1.10\n")
    for m, name in (("cyclic-global", "paper"), ("cyclic-ready", "ready")):
        worst = [(g(ds, p, m, "ratio"), ds, p) for ds in b.datasets for p in b.ps[ds]
                 if g(ds, p, m, "ratio") is not None and ds in ("ct-head", "chest-ct")]
        if not worst:
            continue
        r, ds, p = max(worst)
        met = "meets it" if r <= 1.10 else f"misses it by {r - 1.10:.2f}"
        o.append(f"- {name}: worst N / N_s on the CT head and the chest CT is {r:.3f} ({ds}, p = {p}): {met}.")
    path = os.path.join(b.out, "schedule.md")
    with open(path, "w") as f:
        f.write("\n".join(o) + "\n")
    if rows_csv:
        with open(os.path.join(b.out, "schedule.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows_csv[0].keys()))
            w.writeheader()
            w.writerows(rows_csv)
    return path


def plot_schedule(b, plt):
    dss = [ds for ds in b.datasets if any((ds, p, "cyclic-ready") in b.frames for p in b.ps[ds])]
    if not dss:
        return None
    fig, axes = grid_axes(plt, len(dss))
    for ax, ds in zip(axes, dss):
        ps = b.ps[ds]
        ax.axhline(1.0, color="black", linewidth=1, label="sequential (N_s)")
        ax.axhline(1.10, color="grey", linewidth=1, linestyle=":", label="goal: 1.10 N_s")
        for m, lab in (("src", "SRC"), ("cyclic-global", "cyclic, paper schedule"), ("cyclic-ready", "cyclic, ready schedule")):
            pts = [(p, b.get(ds, p, m, "ratio")) for p in ps if b.get(ds, p, m, "ratio") is not None]
            if pts:
                ax.plot(*zip(*pts), marker=MARKER.get(m, "o"), color=COLOUR.get(m), label=lab)
        p_axis(ax, ps)
        ax.set_ylim(bottom=0.9)
        ax.set_ylabel("N / N_s")
        ax.set_title(ds)
    return finish(fig, plt, os.path.join(b.out, "schedule.png"), collect_legend(axes),
                  "Rendered samples against the sequential renderer: paper and ready schedules")


def plot_memory(b, plt):
    if not b.datasets:
        return None
    fig, axes = grid_axes(plt, len(b.datasets))
    for ax, ds in zip(axes, b.datasets):
        ps = b.ps[ds]
        ax.axhline(1.0, color="grey", linewidth=1, linestyle=":", label="= volume / r")
        for m in b.methods:
            pts = [(p, b.get(ds, p, m, "rss_ratio")) for p in ps if b.get(ds, p, m, "rss_ratio") is not None]
            if pts:
                ax.plot(*zip(*pts), marker=MARKER.get(m, "o"), color=COLOUR.get(m), label=LABEL.get(m, m))
        p_axis(ax, ps)
        ax.set_ylim(bottom=0)
        ax.set_ylabel("peak RSS per renderer / (volume / r)")
        ax.set_title(ds)
    return finish(fig, plt, os.path.join(b.out, "memory.png"), collect_legend(axes),
                  "Largest renderer peak RSS against its share of the float32 volume (sequential: r = 1)")


def plot_images(b, plt):
    paths = []
    img_dir = os.path.join(b.out, "images")
    for ds in b.datasets:
        methods = [m for m in b.methods if m in METHODS or os.path.exists(os.path.join(img_dir, f"{ds}_{m}.png"))]
        pmax = max(b.ps[ds]) if b.ps[ds] else None
        fig, axes = plt.subplots(1, len(methods), figsize=(3.2 * len(methods), 3.9), squeeze=False)
        found = 0
        for ax, m in zip(axes[0], methods):
            path = os.path.join(img_dir, f"{ds}_{m}.png")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.grid(False)
            sub = ""
            if pmax is not None and m != "sequential":
                row = next((r for r in b.frames.get((ds, pmax, m), []) if as_int(r.get("view")) == 0), None)
                d = num(row.get("max_abs_diff")) if row else None
                sub = f"\nmax diff {f_diff(d)}" if d is not None else ""
            try:
                img = plt.imread(path)
                ax.imshow(img, interpolation="nearest")
                found += 1
            except Exception as e:  # absent or unreadable image: an empty panel that says so
                if os.path.exists(path):
                    warn(f"cannot read {path}: {e}")
                ax.text(0.5, 0.5, "no image", ha="center", va="center", transform=ax.transAxes, color="grey")
                ax.set_facecolor("#f0f0f0")
                wh = b.ds_meta.get(ds, {}).get("image")
                ax.set_box_aspect(num(wh[1]) / num(wh[0]) if isinstance(wh, list) and len(wh) == 2
                                  and num(wh[0]) and num(wh[1]) else 1)
            ax.set_title(LABEL.get(m, m) + sub, fontsize=10)
        if not found:
            plt.close(fig)
            warn(f"no images for {ds} in {img_dir}: images_{ds}.png not written")
            continue
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in ds)
        paths.append(finish(fig, plt, os.path.join(b.out, f"images_{safe}.png"),
                            title=f"{ds}: view 0" + (f" at p = {pmax}" if pmax is not None else "")))
    return paths


# ------------------------------------------------------------------------------------------------- main

def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) == 2 else 2
    out = argv[1]
    if not os.path.isdir(out):
        warn(f"{out} is not a folder")
        return 2
    b = Bench(out)
    written = [write_table1(b), write_table2(b), write_summary(b)]
    sched = write_schedule(b)
    if sched:
        written.append(sched)
    plt = import_pyplot()
    if plt is not None:
        for fn in (plot_time, plot_samples, plot_memory, plot_schedule):
            try:
                p = fn(b, plt)
                if p:
                    written.append(p)
            except Exception as e:  # a plot must not cost the tables
                warn(f"{fn.__name__} failed: {type(e).__name__}: {e}")
        try:
            written += plot_images(b, plt)
        except Exception as e:
            warn(f"plot_images failed: {type(e).__name__}: {e}")
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
