#!/usr/bin/env python3
"""Tables and plots of an `ertvr bench --simulate` run, laid out beside the paper's Table 1.

    python3 bench/simulate_report.py OUT        (OUT = the folder `ertvr bench --simulate` wrote)

Reads OUT/simulate.csv (one row per simulated frame), OUT/calibration.csv (real ZeroMQ runs on this machine
against the simulation of the same configuration), OUT/meta.json and the paper's numbers in
bench/paper_table1.json (beside this script). Writes:
  OUT/simulate.md                 header, per data set and network a Table 1 layout with the paper's R_T and R_N
                                  beside, the calibration table, and a "shape" paragraph computed from the numbers
  OUT/sim_nn_vs_p.png             N / N_s and R_N against p (the paper's as markers)
  OUT/sim_time_vs_p.png           predicted frame time and R_T against p (the paper's, on 2004 hardware, in grey)
  OUT/sim_compositor_share.png    compositor share of busy time and renderer load imbalance against p
Anything absent (a method, a data set, a network, a p, calibration.csv) leaves "-" in the tables and a gap in
the plots. Standard library plus matplotlib, which it installs with pip when it is missing.
"""
import csv
import math
import os
import statistics
import sys

from report_common import DASH, as_int, duration, f_M, f_diff, f_r, import_pyplot, mean, num, p_axis, ratio, read_json, sig, table, text, warn

METHODS = ["src", "cyclic-paper", "cyclic-ready"]
CYCLIC = ["cyclic-paper", "cyclic-ready"]
LABEL = {"src": "SRC", "cyclic-paper": "cyclic, global ERT, paper schedule (proposed)",
         "cyclic-ready": "cyclic, global ERT, ready schedule"}
SHORT = {"src": "SRC", "cyclic-paper": "paper schedule", "cyclic-ready": "ready schedule"}
COLOUR = {"src": "tab:blue", "cyclic-paper": "tab:red", "cyclic-ready": "tab:purple"}
MARKER = {"src": "s", "cyclic-paper": "D", "cyclic-ready": "P"}
NETWORKS = ["myrinet", "modern"]
LINESTYLE = {"myrinet": "-", "modern": "--"}   # any other network: dotted
STYLE_NAME = {"-": "solid", "--": "dashed", ":": "dotted"}
# the paper's data set each of ours stands for, when a row does not say
PAPER_OF = {"ct-head": "D1", "chest-ct": "D2", "hydrogen-256": "D3", "hydrogen-512": "D3", "hydrogen": "D3",
            "big-head": "D4"}
SIM_COLUMNS = ("dataset,paper,network,latency_us,bandwidth_gbps,p,method,renderers,compositors,blocks,tiles,view,"
               "predicted_ms,samples,samples_sequential,n_over_ns,max_abs_diff,renderer_busy_ms_mean,"
               "renderer_busy_ms_max,load_imbalance,compositor_busy_ms_max,compositor_share,compositor_queue_max,"
               "messages,bytes,blocks_stale,sim_seconds").split(",")
CAL_COLUMNS = ("dataset,p,renderers,compositors,view,real_ms,real_renderer_cpu_ms,sim_ms,sim_renderer_busy_ms,"
               "real_samples,sim_samples").split(",")
PAPER_JSON = os.path.join(os.path.dirname(os.path.abspath(__file__)), "paper_table1.json")


# ---------------------------------------------------------------------------------------------- input

def read_csv(path, columns):
    """Rows as dicts; a missing file or missing columns are reported and leave their cells '-'."""
    if not os.path.exists(path):
        warn(f"{path} is missing: its cells stay '{DASH}'")
        return []
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = [{(k or "").strip(): v for k, v in row.items()} for row in reader]
            header = [(h or "").strip() for h in (reader.fieldnames or [])]
    except (OSError, csv.Error, UnicodeDecodeError) as e:
        warn(f"cannot read {path}: {e}")
        return []
    missing = [c for c in columns if c not in header]
    if missing:
        warn(f"{path}: header lacks {', '.join(missing)} (expected {','.join(columns)}): those cells stay '{DASH}'")
    return rows


def present(values):
    return [x for x in values if x is not None]


def median(values):
    v = present(values)
    return statistics.median(v) if v else None


def error_pct(sim, real):
    return None if sim is None or real in (None, 0) else 100.0 * (sim - real) / real


class Simulation:
    """simulate.csv and calibration.csv grouped, with the per-configuration means over views."""

    def __init__(self, out):
        self.out = out
        self.meta = read_json(os.path.join(out, "meta.json"), "machine, date, cost models and networks stay '-'")
        self.paper = read_json(PAPER_JSON, "the paper's columns stay '-'")
        rows = read_csv(os.path.join(out, "simulate.csv"), SIM_COLUMNS)

        self.frames = {}          # (ds, net, p, method) -> [row]
        self.datasets, nets = [], []
        self.paper_names = {}     # ds -> D1..D4
        self.net_params = {}      # net -> (latency_us, bandwidth_gbps) as the rows give them
        skipped = 0
        for row in rows:
            ds, net = text(row.get("dataset")), text(row.get("network"))
            p, m = as_int(row.get("p")), text(row.get("method"))
            if None in (ds, net, p, m):
                skipped += 1
                continue
            self.frames.setdefault((ds, net, p, m), []).append(row)
            if ds not in self.datasets:
                self.datasets.append(ds)
            if net not in nets:
                nets.append(net)
            if text(row.get("paper")):
                self.paper_names.setdefault(ds, text(row.get("paper")))
            self.net_params.setdefault(net, (num(row.get("latency_us")), num(row.get("bandwidth_gbps"))))
        if skipped:
            warn(f"simulate.csv: {skipped} rows without a dataset, network, p or method are left out")
        self.networks = [n for n in NETWORKS if n in nets] + [n for n in nets if n not in NETWORKS]
        self.methods = METHODS + sorted({k[3] for k in self.frames} - set(METHODS))
        self.ps = {ds: sorted({k[2] for k in self.frames if k[0] == ds}) for ds in self.datasets}
        self._agg = {}

        self.calibration = {}     # (ds, p, r, c) -> [row]
        cal_path = os.path.join(out, "calibration.csv")
        self.calibration_present = os.path.exists(cal_path)
        for row in read_csv(cal_path, CAL_COLUMNS) if self.calibration_present else []:
            key = (text(row.get("dataset")) or DASH, as_int(row.get("p")), as_int(row.get("renderers")),
                   as_int(row.get("compositors")))
            if key[1] is not None:
                self.calibration.setdefault(key, []).append(row)
            else:
                warn(f"{cal_path}: a row without a number in p is left out")
        if not self.calibration_present:
            warn(f"{cal_path} is missing: the calibration table says so")

    def get(self, ds, net, p, m, field):
        """A mean over the views of one configuration (None when not run); 'nn' is N / N_s."""
        key = (ds, net, p, m)
        if key not in self._agg:
            self._agg[key] = self._aggregate(self.frames.get(key, []))
        return self._agg[key].get(field)

    @staticmethod
    def _aggregate(rows):
        if not rows:
            return {}
        a = {f: mean(num(r.get(f)) for r in rows)
             for f in ("predicted_ms", "samples", "samples_sequential", "load_imbalance", "compositor_share",
                       "renderer_busy_ms_mean", "renderer_busy_ms_max", "compositor_busy_ms_max", "sim_seconds")}
        # N / N_s as the paper forms it (mean N over mean N_s), over the views that have both; the CSV's per-frame
        # n_over_ns when samples_sequential is absent
        both = [(num(r.get("samples")), num(r.get("samples_sequential"))) for r in rows]
        both = [(n, s) for n, s in both if n is not None and s]
        a["nn"] = (sum(n for n, _ in both) / sum(s for _, s in both)) if both else mean(num(r.get("n_over_ns")) for r in rows)
        a["max_abs_diff"] = max(present(num(r.get("max_abs_diff")) for r in rows), default=None)
        a["views"] = len({text(r.get("view")) for r in rows})
        for f in ("renderers", "compositors", "blocks", "tiles"):
            a[f] = " / ".join(sorted({text(r.get(f)) or DASH for r in rows}))
        return a

    def paper_name(self, ds):
        return self.paper_names.get(ds) or PAPER_OF.get(ds)

    def paper_ds(self, ds):
        return (self.paper.get("datasets") or {}).get(self.paper_name(ds) or "", {}) or {}

    def paper_row(self, ds, p):
        for row in self.paper_ds(ds).get("rows") or []:
            if as_int(row.get("p")) == p:
                return row
        return {}

    def paper_series(self, ds, key):
        pts = [(as_int(r.get("p")), num(r.get(key))) for r in self.paper_ds(ds).get("rows") or []]
        return sorted((p, v) for p, v in pts if p is not None and v is not None)

    def series(self, ds, net, m, field):
        pts = [(p, self.get(ds, net, p, m, field)) for p in self.ps.get(ds, [])]
        return [(p, v) for p, v in pts if v is not None]

    def r_series(self, ds, net, num_m, den_m, field):
        """T_SRC / T_cyclic or N_SRC / N_cyclic against p (R_T, R_N)."""
        pts = [(p, ratio(self.get(ds, net, p, num_m, field), self.get(ds, net, p, den_m, field)))
               for p in self.ps.get(ds, [])]
        return [(p, v) for p, v in pts if v is not None]


# ---------------------------------------------------------------------------------------------- formatting

def f_pct(x, d=1):
    return DASH if x is None else f"{x:+.{d}f}"


def f_share(x):
    return DASH if x is None else f"{sig(100 * x)}%"


def f_paper(row, key):
    """A paper ratio as printed; '~' marks the numbers bench/paper_table1.json lists as derived."""
    if not row or row.get(key) is None:
        return DASH
    return ("~" if key in (row.get("derived") or {}) else "") + f"{row[key]:.2f}"


def describe(obj):
    """A JSON value on one line: objects as 'key value, ...', nested objects in parentheses."""
    if isinstance(obj, dict):
        return ", ".join(f"{k} ({describe(v)})" if isinstance(v, dict) else f"{k} {describe(v)}"
                         for k, v in obj.items()) or DASH
    if isinstance(obj, list):
        return "; ".join(describe(v) for v in obj) or DASH
    return DASH if obj is None else str(obj)


def net_title(s, net):
    lat, bw = s.net_params.get(net, (None, None))
    return f"{net} ({sig(lat)} us, {sig(bw)} GB/s)" if lat is not None or bw is not None else net


def ds_title(s, ds):
    pd, name = s.paper_ds(ds), s.paper_name(ds)
    if pd:
        ns = pd.get("N_s")
        return (f"{ds} (paper counterpart {name}: {pd.get('name', '')}, "
                + "x".join(str(x) for x in pd.get("dims", [])) + ", N_s = "
                + (f"{ns} M" if ns is not None else "not measured") + ")")
    return f"{ds} (paper counterpart {name}, not in bench/paper_table1.json)" if name else f"{ds} (no paper counterpart)"


# ---------------------------------------------------------------------------------------------- shape

def trend(pts, what):
    """One factual phrase on how a series over p moves: flat, monotone, single peak, or neither. Steps are judged
    on the values as printed (2 decimals), so a change too small to show is no rise or fall."""
    if not pts:
        return f"{what}: not run"
    if len(pts) == 1:
        return f"{what} is {pts[0][1]:.2f} at the only p = {pts[0][0]}"
    shown = [round(v, 2) for _, v in pts]
    (p0, _), (p1, _) = pts[0], pts[-1]
    steps = [b - a for a, b in zip(shown, shown[1:])]
    span = f"from {shown[0]:.2f} (p = {p0}) to {shown[-1]:.2f} (p = {p1})"
    if all(d == 0 for d in steps):
        return f"{what} is {shown[0]:.2f} at every p from {p0} to {p1}"
    if all(d > 0 for d in steps):
        return f"{what} rises at every step, {span}"
    if all(d < 0 for d in steps):
        return f"{what} falls at every step, {span}"
    if all(d >= 0 for d in steps):
        return f"{what} never falls, {span}"
    if all(d <= 0 for d in steps):
        return f"{what} never rises, {span}"
    i = shown.index(max(shown))
    if 0 < i < len(shown) - 1 and all(d >= 0 for d in steps[:i]) and all(d <= 0 for d in steps[i:]):
        return f"{what} rises from {shown[0]:.2f} (p = {p0}) to a peak of {shown[i]:.2f} at p = {pts[i][0]}, " \
               f"then falls to {shown[-1]:.2f} (p = {p1})"
    j = shown.index(min(shown))
    return f"{what} goes {span}, not monotonically: highest {shown[i]:.2f} at p = {pts[i][0]}, " \
           f"lowest {shown[j]:.2f} at p = {pts[j][0]}"


def above_one(pts, who):
    """Where a ratio T_SRC / T_cyclic exceeds 1: 'from p = x on', at the listed p, or nowhere."""
    above = [p for p, v in pts if v > 1]
    if not above:
        return f"{who} never above 1"
    if above == [p for p, _ in pts if p >= above[0]]:
        return f"{who} above 1 from p = {above[0]} on"
    return f"{who} above 1 at p = " + ", ".join(map(str, above))


def shape_paragraph(s, ds, net):
    """Sentences computed from one data set and network, beside the paper's numbers for the same data set."""
    out = []
    rt = s.r_series(ds, net, "src", "cyclic-paper", "predicted_ms")
    rt_ready = s.r_series(ds, net, "src", "cyclic-ready", "predicted_ms")
    prt = s.paper_series(ds, "R_T")
    name = s.paper_name(ds) or "paper"
    out.append(trend(rt, "R_T = T_SRC / T_paper-schedule") + ".")
    if prt:
        out.append(trend(prt, f"The paper's {name} R_T") + ".")
    if rt:
        out.append(above_one(rt, "This R_T is") + (f"; the paper's {above_one(prt, 'is')}" if prt else "") + ".")
    common = [(p, v, dict(prt)[p]) for p, v in rt if p in dict(prt)]
    if common:
        above = sum(1 for _, v, w in common if v > w)
        out.append(f"At the {len(common)} p both have, this R_T is above the paper's at {above}." if len(common) > 1 else
                   f"At p = {common[0][0]}, the only p both have, this R_T is "
                   + ("above" if above else "not above") + " the paper's.")
    if rt_ready:
        out.append(trend(rt_ready, "With the ready schedule, T_SRC / T_ready") + ".")
    rn = s.r_series(ds, net, "src", "cyclic-paper", "samples")
    prn = s.paper_series(ds, "R_N")
    if rn:
        lo, hi = min(v for _, v in rn), max(v for _, v in rn)
        out.append("R_N = N_SRC / N_paper-schedule " + (f"lies in {lo:.2f} to {hi:.2f}" if len(rn) > 1 else f"is {lo:.2f}")
                   + (f" (the paper's {name}: {min(v for _, v in prn):.2f} to {max(v for _, v in prn):.2f})" if prn else "")
                   + ".")
    for m in CYCLIC:
        nn = s.series(ds, net, m, "nn")
        if nn:
            out.append(trend(nn, f"N / N_s of the {SHORT[m]}") + ".")
    faster = [p for p in s.ps.get(ds, []) if None not in (s.get(ds, net, p, "cyclic-ready", "predicted_ms"),
                                                           s.get(ds, net, p, "cyclic-paper", "predicted_ms"))]
    if faster:
        ready_first = [p for p in faster
                       if s.get(ds, net, p, "cyclic-ready", "predicted_ms") < s.get(ds, net, p, "cyclic-paper", "predicted_ms")]
        out.append("The ready schedule's predicted time is below the paper schedule's at "
                   + (("p = " + ", ".join(map(str, ready_first))) if ready_first else "no p")
                   + f" (of {len(faster)} p).")
    tr = s.series(ds, net, "cyclic-ready", "predicted_ms")
    if len(tr) >= 2:
        (p0, t0), (p1, t1) = tr[0], tr[-1]
        out.append(f"The ready schedule's predicted frame time goes from {sig(t0)} ms (p = {p0}) to {sig(t1)} ms "
                   f"(p = {p1}): {sig(t0 / t1)}x faster for {p1 / p0:g}x the processes." if t1 else "")
    share = s.series(ds, net, "cyclic-ready", "compositor_share")
    if share:
        out.append(f"Compositors take {f_share(min(v for _, v in share))} to {f_share(max(v for _, v in share))} "
                   "of the ready schedule's busy time.")
    return " ".join(x for x in out if x)


def network_comparison(s, ds):
    """Modern against Myrinet at the largest p both have, per method: the predicted time ratio."""
    if not all(n in s.networks for n in NETWORKS):
        return ""
    bits = []
    for m in s.methods:
        ps = [p for p in s.ps.get(ds, []) if all(s.get(ds, n, p, m, "predicted_ms") for n in NETWORKS)]
        if ps:
            p = ps[-1]
            r = s.get(ds, "myrinet", p, m, "predicted_ms") / s.get(ds, "modern", p, m, "predicted_ms")
            bits.append(f"{SHORT.get(m, m)} {r:.2f}x (p = {p})")
    return ("Predicted time on myrinet / on modern at the largest p each method has: " + ", ".join(bits) + ".") if bits else ""


# ---------------------------------------------------------------------------------------------- report

def write_header(s, lines):
    meta = s.meta
    lines.append("# Simulated Table 1 (`ertvr bench --simulate`)\n")
    lines.append(f"- Machine: {describe(meta.get('machine'))}")
    lines.append(f"- Date: {meta.get('date') or DASH}; duration: {duration(meta.get('duration_s'))}; "
                 f"quick: {('yes' if meta.get('quick') else 'no') if 'quick' in meta else DASH}"
                 + (f"; commit: `{meta['commit']}`" if meta.get("commit") else ""))
    nets = meta.get("networks")
    if nets:
        lines.append(f"- Networks (meta.json): {describe(nets)}")
    elif s.networks:
        lines.append("- Networks (from simulate.csv): " + ", ".join(net_title(s, n) for n in s.networks))
    else:
        lines.append(f"- Networks: {DASH}")
    lines.append("- Every figure is a **prediction**: the real renderer and compositor code runs as p logical processes "
                 "on a discrete-event clock, each process with its own core, work charged by the cost model below "
                 "(fitted on this machine), messages by latency + size / bandwidth. N (samples) and the image are real. "
                 "The paper's numbers are from 2004 hardware (" + str(s.paper.get("hardware") or DASH) + "): compare "
                 "the ratios (R_T, R_N, N / N_s), not the times.")
    lines.append("- Columns: r+c = renderers + compositors of the cyclic methods (SRC uses p renderers), v = volume "
                 "blocks, s = screen tiles (two values: the paper schedule's, then the ready schedule's, raised by "
                 "readyScheduleTiles in common/guideline.hpp); T = predicted ms per frame, N = samples in millions, means over the views; "
                 "N / N_s = mean N over mean N of the sequential renderer with ERT; R_T = T_SRC / T_paper-schedule, "
                 "R_N = N_SRC / N_paper-schedule; paper R_T, R_N = the paper's Table 1 row for the same p "
                 "(`~` = reconstructed there); share = compositors' part of all busy time and imbalance = max / mean "
                 "renderer busy time, both of the ready schedule; '-' = not run or not in the paper.")
    shown = {"machine", "date", "duration_s", "quick", "commit", "networks", "cost_models"}
    rest = {k: v for k, v in meta.items() if k not in shown}
    if rest:
        lines.append(f"- Other meta.json fields: {describe(rest)}")
    lines.append("")
    costs = meta.get("cost_models")
    if isinstance(costs, dict) and costs:
        models = {ds: c for ds, c in costs.items() if isinstance(c, dict)}
        keys = ["sample_ns", "ray_ns", "pixel_ns"]
        keys += sorted({k for c in models.values() for k in c} - set(keys))
        cell = lambda v: str(v) if isinstance(v, int) and not isinstance(v, bool) else (
            sig(num(v)) if num(v) is not None else describe(v))
        rows = [[ds] + [cell(c.get(k)) for k in keys]
                for ds, c in models.items()]
        lines.append("Cost models (ns per unit of work; the rest as meta.json gives them):\n")
        lines.append(table(["data set"] + keys, rows))
    else:
        lines.append(f"Cost models: {DASH}\n")


def write_tables(s, lines):
    if not s.datasets:
        lines.append("No simulated frames (simulate.csv missing or empty).\n")
        return
    for ds in s.datasets:
        lines.append(f"## {ds_title(s, ds)}\n")
        for net in s.networks:
            ps = [p for p in s.ps[ds] if any((ds, net, p, m) in s.frames for m in s.methods)]
            if not ps:
                continue
            views = sorted({s.get(ds, net, p, m, "views") for p in ps for m in s.methods
                            if s.get(ds, net, p, m, "views")})
            lines.append(f"### {net_title(s, net)}" + (f", views per configuration: {', '.join(map(str, views))}" if views else "")
                         + "\n")
            rows = []
            for p in ps:
                g = lambda m, f: s.get(ds, net, p, m, f)
                cyc = [m for m in CYCLIC if (ds, net, p, m) in s.frames]
                distinct = lambda f: " / ".join(dict.fromkeys(g(m, f) for m in cyc)) if cyc else DASH
                rc = " / ".join(dict.fromkeys(f"{g(m, 'renderers')}+{g(m, 'compositors')}" for m in cyc)) if cyc else DASH
                prow = s.paper_row(ds, p)
                rows.append([p, rc, distinct("blocks"), distinct("tiles"),
                             sig(g("src", "predicted_ms")), f_M(g("src", "samples")),
                             sig(g("cyclic-paper", "predicted_ms")), f_M(g("cyclic-paper", "samples")),
                             sig(g("cyclic-ready", "predicted_ms")), f_M(g("cyclic-ready", "samples")),
                             f_r(g("cyclic-paper", "nn")), f_r(g("cyclic-ready", "nn")),
                             f_r(ratio(g("src", "predicted_ms"), g("cyclic-paper", "predicted_ms"))),
                             f_r(ratio(g("src", "samples"), g("cyclic-paper", "samples"))),
                             f_paper(prow, "R_T"), f_paper(prow, "R_N"),
                             f_share(g("cyclic-ready", "compositor_share")), f_r(g("cyclic-ready", "load_imbalance"))])
            name = s.paper_name(ds) or "paper"
            lines.append(table(["p", "r+c", "v", "s", "T SRC ms", "N SRC M", "T paper-sched ms", "N M",
                                "T ready ms", "N M", "N/N_s paper-sched", "N/N_s ready", "R_T", "R_N",
                                f"{name} R_T", f"{name} R_N", "share (ready)", "imbalance (ready)"], rows))
            diffs = [f"{SHORT.get(m, m)} {f_diff(max(present(g2 for g2 in (s.get(ds, net, p, m, 'max_abs_diff') for p in ps)), default=None))}"
                     for m in s.methods if any((ds, net, p, m) in s.frames for p in ps)]
            lines.append("Largest |image - sequential image| over the frames: " + ", ".join(diffs) + ".\n")
            lines.append(f"Shape: {shape_paragraph(s, ds, net)}\n")
        cmp = network_comparison(s, ds)
        if cmp:
            lines.append(cmp + "\n")


def write_calibration(s, lines):
    lines.append("## Calibration: real runs on this machine against their simulation\n")
    if not s.calibration_present:
        lines.append("calibration.csv is missing: no calibration.\n")
        return
    if not s.calibration:
        lines.append("calibration.csv holds no rows.\n")
        return
    lines.append("The same configurations run for real (ZeroMQ, every process on this machine's cores) and simulated "
                 "with the processes sharing those cores. Medians over the views; error = (simulated - real) / real. "
                 "Renderer CPU and busy times are as calibration.csv gives them."
                 + (f" Simulated network: {describe(s.meta['loopback_network'])} (meta.json's loopback_network)."
                    if isinstance(s.meta.get("loopback_network"), dict) else "") + "\n")
    rows = []
    for (ds, p, r, c), rs in sorted(s.calibration.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2] or 0, kv[0][3] or 0)):
        col = lambda f: median(num(x.get(f)) for x in rs)
        real, sim = col("real_ms"), col("sim_ms")
        rcpu, rbusy = col("real_renderer_cpu_ms"), col("sim_renderer_busy_ms")
        rn, sn = col("real_samples"), col("sim_samples")
        rows.append([ds, p, f"{r if r is not None else DASH}+{c if c is not None else DASH}", len(rs),
                     sig(real), sig(sim), f_pct(error_pct(sim, real)),
                     sig(rcpu), sig(rbusy), f_pct(error_pct(rbusy, rcpu)),
                     f_M(rn), f_M(sn), f_pct(error_pct(sn, rn), 2)])
    lines.append(table(["data set", "p", "r+c", "views", "real ms", "simulated ms", "error %",
                        "real renderer CPU ms", "simulated renderer busy ms", "error %",
                        "N real M", "N simulated M", "error %"], rows))
    errs = [abs(e) for e in (error_pct(median(num(x.get("sim_ms")) for x in rs), median(num(x.get("real_ms")) for x in rs))
                             for rs in s.calibration.values()) if e is not None]
    if errs:
        lines.append(f"Frame time error: |error| {min(errs):.1f}% to {max(errs):.1f}% over {len(errs)} configurations "
                     f"(median {statistics.median(errs):.1f}%).\n")


def write_markdown(s):
    lines = []
    write_header(s, lines)
    write_tables(s, lines)
    write_calibration(s, lines)
    path = os.path.join(s.out, "simulate.md")
    with open(path, "w") as f:
        f.write("\n".join(lines).rstrip() + "\n")
    return path


# ------------------------------------------------------------------------------------------------ plots

def panel_grid(plt, nrow, ncol, w=5.6, h=3.8):
    fig, axes = plt.subplots(nrow, ncol, figsize=(w * ncol, h * nrow + 0.8), squeeze=False)
    return fig, axes


def finish(fig, plt, path, handles, labels, title):
    """Figure title on top, one shared legend below the panels (space kept for it), saved as PNG."""
    height = fig.get_size_inches()[1]
    fig.suptitle(title, fontsize=12)
    bottom = 0
    if labels:
        ncol = min(len(labels), 2)
        fig.legend(handles, labels, loc="lower center", ncol=ncol, frameon=False, fontsize=9)
        bottom = (0.15 + 0.24 * math.ceil(len(labels) / ncol)) / height
    fig.tight_layout(rect=(0, bottom, 1, 1 - 0.35 / height))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def panel_title(s, ds):
    return ds + (f"  (paper {s.paper_name(ds)})" if s.paper_name(ds) else "")


def method_legend(s, used_methods, used_nets):
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color=COLOUR.get(m, "black"), marker=MARKER.get(m, "o")) for m in used_methods]
    labels = [LABEL.get(m, m) for m in used_methods]
    for n in used_nets:
        style = LINESTYLE.get(n, ":")
        handles.append(Line2D([], [], color="grey", linestyle=style))
        labels.append(f"{STYLE_NAME[style]}: {net_title(s, n)}")
    return handles, labels


def plot_lines(s, ax, ds, methods, field, used, ratio_of=None, scale=1.0):
    """One line per method and network; with `ratio_of` (a method) the line is ratio_of's field / method's."""
    for m in methods:
        for net in s.networks:
            pts = s.r_series(ds, net, ratio_of, m, field) if ratio_of else s.series(ds, net, m, field)
            if pts:
                ax.plot([p for p, _ in pts], [v * scale for _, v in pts], marker=MARKER.get(m, "o"), color=COLOUR.get(m, "black"),
                        linestyle=LINESTYLE.get(net, ":"), markerfacecolor="none" if net != "myrinet" else None)
                used[0].setdefault(m, True)
                used[1].setdefault(net, True)


def labelled_artists(axes):
    """The labelled lines of all panels (the paper's markers, reference lines), each label once."""
    seen = {}
    for a in axes:
        for h, l in zip(*a.get_legend_handles_labels()):
            seen.setdefault(l, h)
    return list(seen.values()), list(seen.keys())


def paper_markers(ax, pts, marker, label, colour="grey", size=9):
    if pts:
        ax.plot(*zip(*pts), linestyle="none", marker=marker, markersize=size, color=colour, alpha=0.75, label=label)


def x_ticks(s, ds, extra=()):
    return sorted(set(s.ps.get(ds, [])) | {p for p, _ in extra})


def ratio_panel(s, ax, ds, field, used, paper_key, paper_label, ylabel):
    """SRC's `field` over each cyclic method's against p, with the paper's ratio `paper_key` as markers."""
    ax.axhline(1.0, color="black", linewidth=1)
    plot_lines(s, ax, ds, CYCLIC, field, used, ratio_of="src")
    points = s.paper_series(ds, paper_key)
    paper_markers(ax, points, "X", paper_label, "black", 10)
    p_axis(ax, x_ticks(s, ds, points))
    ax.set_ylim(bottom=0)
    ax.set_ylabel(ylabel)
    ax.set_title(panel_title(s, ds))


def plot_nn(s, plt):
    if not s.datasets:
        return None
    n = len(s.datasets)
    fig, axes = panel_grid(plt, n, 2)
    used = ({}, {})
    for j, ds in enumerate(s.datasets):
        ax, axr = axes[j][0], axes[j][1]
        ax.axhline(1.0, color="black", linewidth=1, label="sequential (N_s)")
        plot_lines(s, ax, ds, s.methods, "nn", used)
        pd = s.paper_ds(ds)
        pn1 = pn3 = []
        if pd.get("N_s"):
            pn1 = [(p, v / pd["N_s"]) for p, v in s.paper_series(ds, "N1")]
            pn3 = [(p, v / pd["N_s"]) for p, v in s.paper_series(ds, "N3")]
            paper_markers(ax, pn1, "s", "paper SRC N1 / N_s (markers)", COLOUR["src"])
            paper_markers(ax, pn3, "*", "paper proposed N3 / N_s (markers)", COLOUR["cyclic-paper"], 13)
        elif pd:
            ax.text(0.02, 0.97, f"paper {s.paper_name(ds)}: N_s not measured", transform=ax.transAxes, va="top",
                    fontsize=8)
        p_axis(ax, x_ticks(s, ds, pn1 + pn3))
        ax.set_ylim(bottom=0)
        ax.set_ylabel("N / N_s")
        ax.set_title(panel_title(s, ds))

        ratio_panel(s, axr, ds, "samples", used, "R_N", "paper R_N = N1 / N3 (markers)", "R_N = N_SRC / N_cyclic")
    h, l = method_legend(s, list(used[0]), list(used[1]))
    ph, pl = labelled_artists(axes.flat)
    return finish(fig, plt, os.path.join(s.out, "sim_nn_vs_p.png"), h + ph, l + pl,
                  "Simulated samples: N / N_s (left) and R_N (right); markers: the paper")


def plot_time(s, plt):
    if not s.datasets:
        return None
    n = len(s.datasets)
    fig, axes = panel_grid(plt, n, 2)
    used = ({}, {})
    for j, ds in enumerate(s.datasets):
        ax, axr = axes[j][0], axes[j][1]
        plot_lines(s, ax, ds, s.methods, "predicted_ms", used)
        t1, t3 = s.paper_series(ds, "T1"), s.paper_series(ds, "T3")
        paper_markers(ax, t1, "s", "paper SRC T1 (2004 hardware)")
        paper_markers(ax, t3, "*", "paper proposed T3 (2004 hardware)", size=12)
        p_axis(ax, x_ticks(s, ds, t1 + t3))
        if any(l.get_xydata().size for l in ax.get_lines()):
            ax.set_yscale("log")
        ax.set_ylabel("ms per frame (predicted; paper: measured)")
        ax.set_title(panel_title(s, ds))

        ratio_panel(s, axr, ds, "predicted_ms", used, "R_T", "paper R_T = T1 / T3 (2004 hardware)",
                    "R_T = T_SRC / T_cyclic")
    h, l = method_legend(s, list(used[0]), list(used[1]))
    ph, pl = labelled_artists(axes.flat)
    return finish(fig, plt, os.path.join(s.out, "sim_time_vs_p.png"), h + ph, l + pl,
                  "Predicted frame time (left, log-log) and R_T (right); grey/black: the paper on 2004 hardware")


def plot_share(s, plt):
    if not s.datasets:
        return None
    n = len(s.datasets)
    fig, axes = panel_grid(plt, n, 2)
    used = ({}, {})
    for j, ds in enumerate(s.datasets):
        ax, axi = axes[j][0], axes[j][1]
        plot_lines(s, ax, ds, CYCLIC, "compositor_share", used, scale=100.0)
        p_axis(ax, s.ps.get(ds, []))
        ax.set_ylim(bottom=0)
        ax.set_ylabel("compositor share of busy time (%)")
        ax.set_title(panel_title(s, ds))
        axi.axhline(1.0, color="black", linewidth=1)
        plot_lines(s, axi, ds, CYCLIC + ["src"], "load_imbalance", used)
        p_axis(axi, s.ps.get(ds, []))
        axi.set_ylim(bottom=0.9 if axi.get_lines() else 0)
        axi.set_ylabel("renderer load imbalance (max / mean busy)")
        axi.set_title(panel_title(s, ds))
    h, l = method_legend(s, [m for m in CYCLIC + ["src"] if m in used[0]], list(used[1]))
    return finish(fig, plt, os.path.join(s.out, "sim_compositor_share.png"), h, l,
                  "Simulated: compositors' share of busy time (left), renderer load imbalance (right)")


# ------------------------------------------------------------------------------------------------- main

def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) == 2 else 2
    out = argv[1]
    if not os.path.isdir(out):
        warn(f"{out} is not a folder (expected the output folder of `ertvr bench --simulate`)")
        return 2
    s = Simulation(out)
    written = [write_markdown(s)]
    plt = import_pyplot()
    if plt is not None:
        for fn in (plot_nn, plot_time, plot_share):
            try:
                p = fn(s, plt)
                if p:
                    written.append(p)
            except Exception as e:  # a plot must not cost the tables
                warn(f"{fn.__name__} failed: {type(e).__name__}: {e}")
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
