#!/usr/bin/env python3
"""Renders the benchmark report from bench/run's raw JSON.

bench/report.py --results DIR --report REPORT.md --plot scaling.png

Every number in the report is computed here from the Google Benchmark JSON
files under DIR/<suite>/ (one per benchmark instance): medians over the
repetitions, ratios to the baselines measured in the same run (the dense
filter, the single-thread run of each parallel benchmark), log-log
least-squares growth exponents of time vs n, the filter's cost per simulated
second at the paper's cadence, and the targets of the issues, met or not.
Standard library only; the plot is drawn by gnuplot.
"""
import argparse
import glob
import json
import math
import os
import statistics
import subprocess
import sys

DT = 0.15             # s, filter step
CAPTURE_EVERY = 6.0   # s, the paper's cadence: one capture about every 6 s
META = {"real_time", "iterations", "repeats", "process_time", "min_time", "min_warmup_time"}


def parse_name(name):
    """'BM_SparsePredict/n:1024/layers:4/real_time' -> ('SparsePredict', {'n': 1024, 'layers': 4})."""
    parts = name.split("/")
    family = parts[0][3:] if parts[0].startswith("BM_") else parts[0]
    params = {}
    for p in parts[1:]:
        if ":" in p:
            k, v = p.split(":", 1)
            if k in META:
                continue
            try:
                params[k] = int(v)
            except ValueError:
                params[k] = v
    return family, params


class Row:
    def __init__(self, suite, family, params):
        self.suite, self.family, self.params = suite, family, params
        self.times = []      # ms, one per repetition
        self.counters = {}   # name -> list of values
        self.error = None

    @property
    def median(self):
        return statistics.median(self.times) if self.times else float("nan")

    def counter(self, name):
        v = self.counters.get(name)
        return statistics.median(v) if v else None

    def key(self, drop=()):
        return (self.family, tuple(sorted((k, v) for k, v in self.params.items() if k not in drop)))


def to_ms(value, unit):
    return value * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


def load(results):
    rows = {}
    for path in sorted(glob.glob(os.path.join(results, "*", "*.json"))):
        suite = os.path.basename(os.path.dirname(path))
        with open(path) as f:
            data = json.load(f)
        for b in data.get("benchmarks", []):
            if b.get("run_type") == "aggregate":
                continue
            family, params = parse_name(b.get("run_name", b["name"]))
            key = (suite, family, tuple(sorted(params.items())))
            row = rows.setdefault(key, Row(suite, family, params))
            if b.get("error_occurred"):
                row.error = b.get("error_message", "error")
                continue
            row.times.append(to_ms(b["real_time"], b.get("time_unit", "ns")))
            for k, v in b.items():
                if k in ("name", "run_name", "run_type", "family_index", "per_family_instance_index", "repetitions",
                         "repetition_index", "threads", "iterations", "real_time", "cpu_time", "time_unit",
                         "aggregate_name", "aggregate_unit", "error_occurred", "error_message", "label"):
                    continue
                if isinstance(v, (int, float)):
                    row.counters.setdefault(k, []).append(float(v))
    return expand_all_ops(list(rows.values()))


def expand_all_ops(rows):
    """filter_bench's SparseAllOps instances (the largest sizes: one setup,
    every operation timed in turn) as the SparsePredict and
    SparseUpdateAndQueries rows of their size, so that the tables, the
    cadence and the exponents read them like the others."""
    out = list(rows)
    for r in rows:
        if r.family != "SparseAllOps" or not r.times:
            continue
        base = {"n": r.params["n"], "layers": r.params["layers"]}
        p = Row(r.suite, "SparsePredict", {**base, "threads": 1})
        p.times = list(r.times)
        for c in ("factor_nnz", "peak_rss_MB"):
            if c in r.counters:
                p.counters[c] = list(r.counters[c])
        if "predict_gflop" in r.counters:
            p.counters["GFLOPs"] = [g / (t / 1e3) for g, t in zip(r.counters["predict_gflop"], r.times)]
        out.append(p)
        for op, c in ((0, "update_ms"), (1, "variances_ms"), (2, "block_ms")):
            if c in r.counters:
                q = Row(r.suite, "SparseUpdateAndQueries", {**base, "op": op, "threads": 1})
                q.times = list(r.counters[c])
                out.append(q)
    return out


def fmt_time(ms):
    if ms is None or not math.isfinite(ms):
        return "–"
    if ms >= 1e4:
        return f"{ms / 1e3:,.0f} s"
    if ms >= 1e3:
        return f"{ms / 1e3:.2f} s"
    if ms >= 10:
        return f"{ms:.0f} ms"
    if ms >= 1:
        return f"{ms:.1f} ms"
    return f"{ms * 1e3:.0f} µs"


def fmt_num(v):
    if v is None:
        return "–"
    a = abs(v)
    if a >= 1e6:
        return f"{v:.3g}"
    if a >= 100:
        return f"{v:,.0f}"
    if a >= 1:
        return f"{v:.2f}"
    return f"{v:.3g}"


def fit_exponent(points):
    """Least-squares slope of log t vs log n over (n, t) points."""
    pts = [(math.log(n), math.log(t)) for n, t in points if n > 0 and t > 0 and math.isfinite(t)]
    if len(pts) < 2:
        return None, None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    if sxx == 0:
        return None, None
    slope = sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx
    return slope, my - slope * mx


def find(rows, family, **params):
    for r in rows:
        if r.family == family and all(r.params.get(k) == v for k, v in params.items()) and r.times:
            return r
    return None


# Counters worth a column, in this order, with their headers.
COUNTERS = [
    ("GFLOPs", "GFLOP/s"), ("GB_per_s", "GB/s"), ("factor_nnz", "factor nnz"), ("queries_per_s", "queries/s"), ("frames_per_s", "frames/s"),
    ("real_time_factor", "real-time factor"), ("sim_s_per_wall_s", "sim s / wall s"), ("voxels", "voxels"),
    ("cvode_steps", "CVODE steps"), ("points", "points"), ("visible", "visible"), ("pixels_on_part", "pixels on part"),
    ("steps", "steps"), ("captures", "captures"), ("cvode_steps_per_step", "CVODE steps/step"), ("peak_rss_MB", "peak RSS MB"),
    ("setup_ms", "setup ms"), ("first_update_ms", "first update ms"), ("update_ms", "update ms"), ("variances_ms", "variances ms"),
    ("block_ms", "block ms"),
]
BASELINES = {  # family -> (baseline family, params to match, name)
    "SparsePredict": ("DensePredict", ("n", "threads"), "dense predict"),
    "SparseUpdateAndQueries": ("DenseUpdate", ("n", "threads"), "dense update"),
}
OPS = {0: "update", 1: "marginal variances", 2: "500-point covariance block"}


def family_table(rows, family):
    fam = [r for r in rows if r.family == family]
    fam.sort(key=lambda r: tuple(r.params.get(k, 0) if isinstance(r.params.get(k, 0), int) else 0 for k in sorted(r.params)))
    pkeys = []
    for r in fam:
        for k in r.params:
            if k not in pkeys:
                pkeys.append(k)
    ckeys = [(c, h) for c, h in COUNTERS if any(r.counter(c) is not None for r in fam)]
    has_threads = "threads" in pkeys and len({r.params.get("threads") for r in fam}) > 1
    base = BASELINES.get(family)
    head = pkeys + ["median", "min–max", "reps"] + [h for _, h in ckeys]
    if has_threads:
        head.append("speed-up 1→2 threads")
    if base:
        head.append(f"× faster than {base[2]}")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in fam:
        cells = []
        for k in pkeys:
            v = r.params.get(k, "")
            cells.append(OPS.get(v, v) if k == "op" else (f"{v:,}" if isinstance(v, int) else str(v)))
        if r.error:
            cells += [f"skipped: {r.error}", "", ""] + [""] * len(ckeys)
        else:
            cells += [fmt_time(r.median), f"{fmt_time(min(r.times))}–{fmt_time(max(r.times))}" if len(r.times) > 1 else "",
                      str(len(r.times))]
            cells += [fmt_num(r.counter(c)) for c, _ in ckeys]
        if has_threads:
            sp = ""
            if r.params.get("threads") == 2 and r.times:
                one = find(rows, family, **{**r.params, "threads": 1})
                if one:
                    sp = f"{one.median / r.median:.2f}×"
            cells.append(sp)
        if base:
            cell = ""
            if r.params.get("op", 0) == 0 and r.params.get("layers", 4) == 4 and r.times:
                b = find(rows, base[0], **{k: r.params[k] for k in base[1] if k in r.params})
                if b:
                    cell = f"{b.median / r.median:.1f}×"
            cells.append(cell)
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def exponent_table(rows):
    lines = ["| benchmark | other parameters | sizes n | exponent (time ∝ n^e) |", "|---|---|---|---|"]
    groups = {}
    for r in rows:
        if "n" in r.params and r.times:
            groups.setdefault(r.key(drop=("n",)), []).append(r)
    out = {}
    for (family, other), rs in sorted(groups.items()):
        pts = sorted((r.params["n"], r.median) for r in rs)
        e, _ = fit_exponent(pts)
        if e is None:
            continue
        other_s = ", ".join(f"{k}={OPS.get(v, v) if k == 'op' else v}" for k, v in other) or "–"
        lines.append(f"| {family} | {other_s} | {', '.join(f'{n:,}' for n, _ in pts)} | {e:.2f} |")
        out[(family, other)] = e
    return lines, out


def cadence(rows, threads=1):
    """Filter wall time per simulated second: (1/dt) predictions + (1/6 s) updates."""
    out = {}
    kinds = [("sparse", "SparsePredict", "SparseUpdateAndQueries", {"layers": 4, "op": 0}, {}),
             ("dense", "DensePredict", "DenseUpdate", {}, {})]
    kinds += [(f"ensemble N={m}", "EnsemblePredict", "EnsembleUpdate", {"members": m}, {"members": m}) for m in (20, 50, 100)]
    for kind, pf, uf, uparams, pparams in kinds:
        for r in rows:
            if r.family != pf or r.params.get("threads") != threads or r.params.get("layers", 4) != 4 or not r.times:
                continue
            if any(r.params.get(k) != v for k, v in pparams.items()):
                continue
            n = r.params["n"]
            u = find(rows, uf, n=n, threads=threads, **uparams)
            if u:
                out.setdefault(kind, {})[n] = (r.median / DT + u.median / CAPTURE_EVERY) / 1e3  # s per simulated s
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", required=True)
    ap.add_argument("--report", required=True)
    ap.add_argument("--plot", required=True)
    ap.add_argument("--fail-on-error", action="store_true", help="exit 1 if a benchmark reported an error (after writing)")
    a = ap.parse_args()
    rows = load(a.results)
    if not rows:
        sys.exit(f"bench/report.py: no benchmark JSON under {a.results}")
    errors = [r for r in rows if r.error]
    for r in errors:
        print(f"bench/report.py: {r.suite}_bench {r.family} {r.params}: {r.error}", file=sys.stderr)
    machine = {}
    mpath = os.path.join(a.results, "machine.txt")
    if os.path.exists(mpath):
        for line in open(mpath):
            if ":" in line:
                k, v = line.split(":", 1)
                machine[k.strip()] = v.strip()

    md = ["# fieldsense benchmark report", ""]
    md.append(f"Written by `bench/run{' --quick' if machine.get('mode') == 'quick' else ''}` ({machine.get('mode', '?')} mode) "
              f"on {machine.get('date', '?')}, commit {machine.get('commit', '?')}, {machine.get('build', '?')} build; "
              f"{machine.get('cpu', '?')}, {machine.get('cores', '?')} cores, {machine.get('memory', '?')}; "
              f"BLAS {machine.get('blas', '?')}. Benchmark time: {machine.get('total', '?')}; load average at start "
              f"{machine.get('load at start', '?')}.")
    refreshed = [line.strip() for line in open(mpath)] if os.path.exists(mpath) else []
    refreshed = [line for line in refreshed if line.startswith("refreshed ")]
    if refreshed:
        md.append("")
        md.append("Suites measured again later, in a second run (their rows are from it): " + "; ".join(r[len("refreshed "):] for r in refreshed) + ".")
    md.append("")
    md.append("Times are medians over the repetitions (wall clock; each benchmark in its own process, so *peak RSS* is that "
              "benchmark's, setup included). Ratios and speed-ups compare rows of this same run. The machine is shared: "
              "absolute times drift between runs, ratios hold better.")
    md.append("")

    # --- Targets -------------------------------------------------------------
    cad = cadence(rows)
    exps_lines, exps = exponent_table(rows)
    targets = []

    def target(what, goal, measured, met, how):
        targets.append((what, goal, measured, "**met**" if met is True else ("not met" if met is False else ("–" if goal.startswith("wall") else "not measured")), how))

    sp = cad.get("sparse", {})
    dn = cad.get("dense", {})
    if len(sp) >= 2:
        ns = sorted(sp)
        for goal_n, goal_s in ((10_000, 0.1), (100_000, 1.0)):
            if goal_n in sp:
                v, how = sp[goal_n], "measured"
            else:
                # The two sizes around the goal (interpolation), else the two largest.
                below = [n for n in ns if n < goal_n]
                above = [n for n in ns if n > goal_n]
                pair = [below[-1], above[0]] if below and above else ns[-2:]
                e, c = fit_exponent([(n, sp[n]) for n in pair])
                v = math.exp(c) * goal_n ** e
                inside = pair[0] <= goal_n <= pair[1]
                how = f"{'interpolated' if inside else 'extrapolated'} from n = {pair[0]:,}–{pair[1]:,} (n^{e:.2f})"
            target(f"filter at n = {goal_n:,}, per simulated second (dt = {DT} s, a capture every {CAPTURE_EVERY:.0f} s)",
                   f"≤ {goal_s} s (≤ {goal_s * DT * 1e3:.0f} ms per step)", f"{v:.2f} s ({v * DT * 1e3:,.0f} ms per step)",
                   v <= goal_s, how)
        ef, _ = fit_exponent([(n, sp[n]) for n in ns])
        target("filter cost growth exponent", "≤ 1.3", f"{ef:.2f}", ef <= 1.3, f"log-log fit over n = {', '.join(f'{n:,}' for n in ns)}")
    else:
        target("filter at n = 10,000 / 100,000 per simulated second", "≤ 0.1 s / ≤ 1 s", "–", None, "needs SparsePredict and update rows")
    if 4096 in sp and 4096 in dn:
        r = dn[4096] / sp[4096]
        target("sparse vs the exact dense filter at n = 4,096, same cadence, 1 thread", "≥ 100×", f"{r:.2f}×", r >= 100,
               f"dense {dn[4096]:.2f} s vs sparse {sp[4096]:.2f} s per simulated second")
    else:
        target("sparse vs dense filter at n = 4,096", "≥ 100×", "–", None, "full mode only")
    v1, v2 = find(rows, "ScoreViews", threads=1, views=1000), find(rows, "ScoreViews", threads=2, views=1000)
    if v2:
        target("score 1,000 views × 484 points on a 10k-point belief, 2 threads", "≤ 0.5 s",
               fmt_time(v2.median), v2.median <= 500, "planning_bench ScoreViews, covariance block included")
    else:
        target("score 1,000 views at n = 10k", "≤ 0.5 s", "–", None, "full mode only")
    if v1 and v2:
        s = v1.median / v2.median
        target("planning speed-up 1 → 2 threads", "≥ 1.8×", f"{s:.2f}×", s >= 1.8, "ScoreViews views=1000")
    for after, what in ((0, "the same views and belief"), (1, "the belief after a frame of half the lattice")):
        b1, b2 = find(rows, "BestViewBounded", threads=1, views=1000, after=after), find(rows, "BestViewBounded", threads=2, views=1000, after=after)
        peer = find(rows, "ScoreViews" if after == 0 else "ScoreViewsAfterCapture", threads=2, views=1000)
        if b2:
            how = (f"planning_bench BestViewBounded after={after}: the exhaustive choice, {b2.counter('scored'):.0f} views scored, "
                   f"{b2.counter('completed'):.0f} to the end, {b2.counter('columns'):,.0f} covariance columns")
            if peer:
                how += f"; {peer.median / b2.median:.1f}× faster than scoring every view ({fmt_time(peer.median)})"
            if b1:
                how += f"; 1 → 2 threads {b1.median / b2.median:.2f}×"
            target(f"best of 1,000 views × 484 points on a 10k-point belief, {what}, 2 threads", "≤ 0.5 s",
                   fmt_time(b2.median), b2.median <= 500, how)
    for after, what in ((0, "the same views and belief"), (1, "the belief after a frame of half the lattice")):
        exact = find(rows, "BestViewBounded", threads=2, views=1000, after=after)
        for gap in (10, 30):
            g2 = find(rows, "BestViewWithinGap", threads=2, views=1000, after=after, gap_permille=gap)
            if not g2:
                continue
            how = (f"planning_bench BestViewWithinGap after={after} gap_permille={gap}: a view within {gap / 10:g} % of the best "
                   f"(planning.relative_gap {gap / 1000:g}), {g2.counter('scored'):.0f} views scored, {g2.counter('columns'):,.0f} covariance columns")
            if exact and exact.counter("gain"):
                how += f"; its gain {g2.counter('gain') / exact.counter('gain'):.4f} × the exact best's, {exact.median / g2.median:.1f}× faster than the exact search"
            target(f"best of 1,000 views × 484 points on a 10k-point belief within a {gap / 10:g} % gap, {what}, 2 threads", "≤ 0.5 s",
                   fmt_time(g2.median), g2.median <= 500, how)
    for order, what in ((1, "in raster order (a camera's)"), (0, "at random points (worst case)")):
        q2 = find(rows, "TableQueries", threads=2, order=order) or find(rows, "TableQueries", threads=1, order=order)
        if q2:
            q = q2.counter("queries_per_s")
            th = q2.params["threads"]
            target(f"ground-truth point queries {what}, {th} thread{'s' if th > 1 else ''}", "≥ 10⁷ /s on 2 cores",
                   f"{q:.3g} /s", q >= 1e7 if th == 2 else None,
                   "process_bench TableQueries, 10⁶ points, trilinear + linear in time")
    sims = [r for r in rows if r.family == "SimulateDefaultPart" and r.times]
    whole = [r for r in sims if r.params["sim_s"] == 0]
    for r in sorted(whole, key=lambda r: -r.params.get("threads", 1)):
        th = r.params.get("threads", 1)
        target(f"ground truth of the default part, {th} thread{'s' if th > 1 else ''}", "≤ 10 min on 2 cores",
               f"{r.median / 60000:.1f} min", r.median <= 600000 if th == 2 else None,
               f"process_bench SimulateDefaultPart sim_s=0: the whole part ({r.counter('scenario_s'):.0f} s), "
               f"{r.counter('cvode_steps'):,.0f} CVODE steps")
    sim = max((r for r in sims if r.params["sim_s"] > 0), key=lambda r: (r.params["sim_s"], r.params.get("threads", 1)), default=None)
    if sim and not whole:
        rate = sim.counter("sim_s_per_wall_s")
        full = sim.counter("scenario_s") / rate
        target("ground truth of the default part", "≤ 10 min", f"≈ {full / 60:.0f} min (projected)", full <= 600,
               f"first {sim.params['sim_s']} s simulated at {rate:.3f} sim s / wall s, projected to the scenario's "
               f"{sim.counter('scenario_s'):.0f} s (a lower bound: later layers hold more voxels)")
    for r in sorted((r for r in rows if r.family == "SimulateBunny" and r.times), key=lambda r: -r.params["cell_um"]):
        target(f"bunny ground truth ({r.counter('voxels'):,.0f} voxels of {r.params['cell_um'] / 1000:g} mm), 5 s simulated",
               "wall time (no goal)", fmt_time(r.median), None, "process_bench SimulateBunny (a 7.5 cm bunny)")
    for r in sorted((r for r in rows if r.family == "SparsePredictBunny" and r.times and r.params.get("threads") == 1),
                    key=lambda r: r.counter("n")):
        n = r.counter("n")
        per_s = r.median / 1000 / 0.15
        target(f"filter on the bunny's 3-D graph (configs/bunny.yaml's part), n = {n:,.0f}, per simulated second",
               "≤ 0.1 s at 10k" if n >= 9000 else "wall time (no goal at this size)", f"≥ {per_s:,.0f} s (predictions alone)",
               False if n >= 9000 else None,
               "filter_bench SparsePredictBunny: one prediction × 1/dt; the updates come on top")
    # The whole run (sim_s 0) is the target's figure; the first 120 s (≤ 2.4
    # layers in the state) are faster than the rest.
    rd = find(rows, "RunDefault", sim_s=0) or find(rows, "RunDefault")
    rd_any = next((r for r in rows if r.family == "RunDefault"), None)
    if rd:
        f = rd.counter("real_time_factor")
        span = "the whole run" if rd.params["sim_s"] == 0 else f"first {rd.params['sim_s']} s"
        target("default `fieldsense run`, real-time factor", "≥ 20×", f"{f:.2f}×", f >= 20,
               f"loop_bench RunDefault: {span}, {rd.params['threads']} threads")
    else:
        target("default `fieldsense run`, real-time factor", "≥ 20×", "–", None,
               rd_any.error if rd_any and rd_any.error else "full mode only")
    ceil = []
    for fam, what in (("ComputeBound", "compute-bound"), ("MemoryBound", "memory-bound (STREAM triad)")):
        one, two = find(rows, fam, threads=1), find(rows, fam, threads=2)
        if one and two:
            ceil.append(f"{what} {one.median / two.median:.2f}×")
    if ceil:
        md += [f"This machine's own 1 → 2 thread ceilings in this run (machine_bench): {', '.join(ceil)}; read every "
               "parallel speed-up below against them.", ""]
    md += ["## Targets", "", "| what | goal | measured | | how |", "|---|---|---|---|---|"]
    md += [f"| {w} | {g} | {m} | {ok} | {h} |" for w, g, m, ok, h in targets]
    md.append("")

    if sp or dn:
        kinds = ["sparse", "dense", "ensemble N=20", "ensemble N=50", "ensemble N=100"]
        md += ["## Filter cost per simulated second (the paper's cadence)", "",
               f"(1/dt) × predict + (1/{CAPTURE_EVERY:.0f} s) × update, 4-layer lattice, from the medians below: the sparse "
               "filter, the exact dense filter (blocked prediction, SYRK update) and the localized ensemble filter "
               "(N members; single-threaded).", "",
               "| n | threads | " + " | ".join(kinds) + " | dense / sparse |", "|---|---|" + "---|" * len(kinds) + "---|"]
        for threads in (1, 2):
            cad_t = cad if threads == 1 else cadence(rows, 2)
            for n in sorted(set(cad_t.get("sparse", {})) | set(cad_t.get("dense", {}))):
                cells = [cad_t.get(k, {}).get(n) for k in kinds]
                s_, d_ = cells[0], cells[1]
                md.append(f"| {n:,} | {threads} | " + " | ".join(f"{c:.3g} s" if c else "–" for c in cells) + " | "
                          + (f"{d_ / s_:.2f}×" if s_ and d_ else "–") + " |")
        md.append("")

    md += ["## Growth exponents", ""] + exps_lines + [""]

    suites = []
    for r in rows:
        if r.suite not in suites:
            suites.append(r.suite)
    for s in suites:
        md += [f"## {s}_bench", ""]
        fams = []
        for r in rows:
            if r.suite == s and r.family not in fams:
                fams.append(r.family)
        for fam in fams:
            md += [f"### {fam}", ""] + family_table(rows, fam) + [""]

    # --- Plot ------------------------------------------------------------------
    series = []
    for title, family, params in (("sparse predict", "SparsePredict", {"layers": 4, "threads": 1}),
                                  ("sparse update", "SparseUpdateAndQueries", {"layers": 4, "op": 0, "threads": 1}),
                                  ("sparse marginal variances", "SparseUpdateAndQueries", {"layers": 4, "op": 1, "threads": 1}),
                                  ("dense predict", "DensePredict", {"threads": 1}),
                                  ("dense update", "DenseUpdate", {"threads": 1}),
                                  ("model step (CVODE)", "ModelStep", {})):
        pts = sorted((r.params["n"], r.median / 1e3) for r in rows if r.family == family and r.times and "n" in r.params
                     and all(r.params.get(k) == v for k, v in params.items()))
        if pts:
            series.append((title, pts))
    for title, d in (("sparse filter per simulated s", sp), ("dense filter per simulated s", dn)):
        if d:
            series.append((title, sorted(d.items())))
    if series:
        data = os.path.splitext(a.plot)[0] + ".dat"
        with open(data, "w") as f:
            for title, pts in series:
                f.write(f"# {title}\n")
                for n, t in pts:
                    f.write(f"{n} {t}\n")
                f.write("\n\n")
        plots = ", ".join(f"'{data}' index {i} with linespoints lw 2 pt 7 title '{t}'" for i, (t, _) in enumerate(series))
        script = (f"set terminal pngcairo size 900,600\nset output '{a.plot}'\nset logscale xy\nset grid\n"
                  "set xlabel 'control points n'\nset ylabel 'wall time, s'\nset key left top\n"
                  f"set title 'fieldsense: time vs n (log-log), {machine.get('date', '')}'\nplot {plots}\n")
        subprocess.run(["gnuplot"], input=script.encode(), check=True)
        os.remove(data)
        md += ["## Plot", "", f"![time vs n]({os.path.relpath(a.plot, os.path.dirname(os.path.abspath(a.report)) or '.')})", ""]

    with open(a.report, "w") as f:
        f.write("\n".join(md))
    if errors and a.fail_on_error:
        sys.exit(f"bench/report.py: {len(errors)} benchmark(s) reported an error")


if __name__ == "__main__":
    main()
