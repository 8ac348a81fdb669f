#!/usr/bin/env python3
"""What calling the filter from Python costs over C++, in the same run.

The sparse filter (the default kind) on the benchmarks' steel lattice
(bench/support/lattice_step.h, built here with scipy: side × side × 4
points 2 × 2 × 1.5 mm, conduction and 15 W/(m²·K) convection, dt 0.15 s),
at its cadence: predictions, and a 144-point capture every third step.
Each call is timed from Python around it, and the filter's own summary
gives the time the C++ call took inside (InformationFilter.summary
predict_seconds / update_seconds, measured from the call's first to its
last statement); the difference is what the binding adds (argument
conversion: scipy.sparse M and C are copied, vectors read in place).

    OMP_NUM_THREADS=1 PYTHONPATH=build/release/python python3 bench/python_overhead.py [--n 4096] [--steps 60]

Then the GIL: two Python threads scoring information gains at once
against the same two scorings one after the other (a dense belief of
--gain-n points, 400 views of 300 points each), medians of --repeats. Run
it with OMP_NUM_THREADS=1 so that each scoring keeps to one core and the
two threads can use the two.

Prints medians and the ratios; --json FILE writes them.
"""

import argparse
import json
import os
import threading
import time

import numpy as np
import scipy.sparse as sp

import fieldsense


def lattice_step(n, layers=4, dt=0.15):
    side = int(round(np.sqrt(n / layers)))
    h = np.array([0.002, 0.002, 0.0015])
    idx = np.arange(side * side * layers).reshape(layers, side, side)  # [k, j, i]
    rows, cols, g = [], [], []
    for axis, (a, b) in enumerate([(idx[:, :, :-1], idx[:, :, 1:]), (idx[:, :-1, :], idx[:, 1:, :]), (idx[:-1], idx[1:])]):
        area = np.prod(np.delete(h, axis))
        rows.append(a.ravel()), cols.append(b.ravel()), g.append(np.full(a.size, 20 * area / h[axis]))
    r, c, g = np.concatenate(rows), np.concatenate(cols), np.concatenate(g)
    m = side * side * layers
    G = sp.csc_matrix((g, (r, c)), shape=(m, m))
    G = G + G.T
    K = sp.diags(np.asarray(G.sum(axis=1)).ravel() + 15 * h[0] * h[1]) - G
    cap = 7900 * 500 * h.prod()
    return sp.csc_matrix(sp.eye(m) + dt / cap * K), side


def gil_ratio(n, repeats):
    rng = np.random.default_rng(2)
    A = rng.normal(size=(n, n))
    L = np.linalg.cholesky(A @ A.T / n + np.eye(n))
    f = fieldsense.filter.DenseKalmanFilter()
    f.add_variables(np.zeros(n), np.full(n, 1e-300))
    f.predict(sp.csc_matrix(np.linalg.inv(L)), np.ones(n), np.zeros(n))
    views = [fieldsense.sensing.Observation(sorted(rng.choice(n, 300, replace=False).tolist()), [1.0] * 300) for _ in range(400)]

    def score():
        fieldsense.planning.information_gains(f, views)

    seq, par = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        score()
        score()
        seq.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        th = [threading.Thread(target=score) for _ in range(2)]
        for t in th:
            t.start()
        for t in th:
            t.join()
        par.append(time.perf_counter() - t0)
    return {"gains_sequential_median_s": float(np.median(seq)), "gains_threads_median_s": float(np.median(par)),
            "gains_speedup": float(np.median(seq) / np.median(par))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--gain-n", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    M, side = lattice_step(a.n)
    n = M.shape[0]
    x, W = np.full(n, 1000.0), np.full(n, 10.0)
    f = fieldsense.filter.InformationFilter()
    f.add_variables(x, np.full(n, 2500.0))
    f.predict(M, W, x)  # builds the pattern and the analyses
    top = (n // side // side - 1) * side * side
    py_p, cpp_p, py_u, cpp_u = [], [], [], []
    rng = np.random.default_rng(1)
    for k in range(a.steps):
        t0 = time.perf_counter()
        f.predict(M, W, x)
        py_p.append(time.perf_counter() - t0)
        cpp_p.append(f.summary["predict_seconds"])
        if k % 3 == 2:
            i0, j0 = rng.integers(0, side - 12, 2)
            seen = [top + (i0 + i) + side * (j0 + j) for j in range(12) for i in range(12)]
            C = fieldsense.sensing.observation_matrix(sorted(seen), n)
            t0 = time.perf_counter()
            f.update(C, np.full(144, 9.0), np.full(144, 990.0))
            py_u.append(time.perf_counter() - t0)
            cpp_u.append(f.summary["update_seconds"])
    py_total, cpp_total = sum(py_p) + sum(py_u), sum(cpp_p) + sum(cpp_u)
    out = {
        "n": n, "steps": a.steps,
        "predict_python_median_s": float(np.median(py_p)), "predict_cpp_median_s": float(np.median(cpp_p)),
        "update_python_median_s": float(np.median(py_u)), "update_cpp_median_s": float(np.median(cpp_u)),
        "overhead_per_call_median_s": float(np.median(np.subtract(py_p, cpp_p))),
        "overhead_fraction": (py_total - cpp_total) / cpp_total,
    }
    print(f"n = {n}, {a.steps} predictions, {len(py_u)} updates, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    print(f"predict: Python {out['predict_python_median_s'] * 1e3:.2f} ms, C++ {out['predict_cpp_median_s'] * 1e3:.2f} ms (medians)")
    print(f"update:  Python {out['update_python_median_s'] * 1e3:.2f} ms, C++ {out['update_cpp_median_s'] * 1e3:.2f} ms (medians)")
    print(f"overhead: {out['overhead_per_call_median_s'] * 1e6:.0f} µs per prediction (median), "
          f"{100 * out['overhead_fraction']:.2f} % of the C++ time over the run")
    out.update(gil_ratio(a.gain_n, a.repeats))
    print(f"information gains, two scorings: one after the other {out['gains_sequential_median_s']:.3f} s, "
          f"two threads at once {out['gains_threads_median_s']:.3f} s: {out['gains_speedup']:.2f}x")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
