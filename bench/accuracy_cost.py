#!/usr/bin/env python3
"""bench/accuracy_cost.png: each filter's error against the exact one vs its cost, log-log.

Reads the outputs of bench/filter_acceptance (default part) in DIR:
sparse.txt (--candidate sparse) and ensemble20.txt, ensemble50.txt,
ensemble100.txt (--candidate ensemble --members N); prints the table and
draws the plot (gnuplot):

    for N in 20 50 100; do build/release/bench/filter_acceptance --candidate ensemble --members $N > DIR/ensemble$N.txt; done
    build/release/bench/filter_acceptance --candidate sparse > DIR/sparse.txt
    bench/accuracy_cost.py DIR bench/accuracy_cost.png
"""
import os, re, subprocess, sys
src = sys.argv[1]
runs = [("sparse", os.path.join(src, "sparse.txt"))] + [(f"ensemble N={n}", os.path.join(src, f"ensemble{n}.txt")) for n in (20, 50, 100)]
rows, dense_cost = [], []
for label, path in runs:
    t = open(path).read()
    cost = float(re.search(r"^\w+: [\d.]+ s wall \(predict [\d.]+, update [\d.]+\) = ([\d.]+) s per simulated second", t, re.M).group(1))
    ref = float(re.search(r"^reference: [\d.]+ s wall = ([\d.]+) s per simulated second", t, re.M).group(1))
    m = re.search(r"mean over captures: mean \|σs/σe − 1\| = ([\d.]+), mean \|Δx̂\|/σe = ([\d.]+)", t)
    w = re.search(r"worst over captures .*?: mean \|σs/σe − 1\| = ([\d.]+) \(≤ 0.01\), max = ([\d.]+)", t)
    rows.append((label, cost, float(m.group(1)), float(m.group(2)), float(w.group(2))))
    dense_cost.append(ref)
dc = sorted(dense_cost)[len(dense_cost) // 2]
print("| filter | s per simulated s | mean \\|σ/σ_exact − 1\\| | max \\|σ/σ_exact − 1\\| | mean \\|Δx̂\\|/σ_exact |")
print("|---|---|---|---|---|")
print(f"| exact dense (the reference) | {dc:.3f} | 0 | 0 | 0 |")
for label, cost, sig, dx, mx in rows:
    print(f"| {label} | {cost:.3f} | {sig:.4f} | {mx:.3f} | {dx:.4f} |")
data = os.path.splitext(sys.argv[2])[0] + ".dat"
with open(data, "w") as f:
    for label, cost, sig, dx, mx in rows:
        f.write(f'"{label}" {cost} {sig} {dx}\n')
out = sys.argv[2]
gp = f"""set terminal pngcairo size 900,600
set output '{out}'
set logscale xy
set grid
set xlabel 'filter wall time per simulated second, s (default AM part, 1 thread)'
set ylabel 'error against the exact filter (mean over 50 captures)'
set title 'Accuracy against cost: sparse information filter and localized EnKF (the exact dense filter at {dc:.2f} s, the median of its runs)' noenhanced
set key bottom left noenhanced
set xrange [0.01:3]
set arrow from {dc},graph 0 to {dc},graph 1 nohead dt 2 lc rgb 'black'
set label 'exact dense filter (error 0)' at {dc},graph 0.75 left offset 0.5,0
plot '{data}' using 2:3 with points pt 7 ps 1.5 title 'mean |σ/σ_exact − 1|', \\
     '' using 2:4 with points pt 5 ps 1.5 title 'mean |Δx̂|/σ_exact', \\
     '' using 2:3:1 with labels offset 0,1.2 notitle noenhanced
"""
subprocess.run(["gnuplot"], input=gp.encode(), check=True)
