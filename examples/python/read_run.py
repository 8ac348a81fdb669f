#!/usr/bin/env python3
"""A run directory into numpy arrays, and a plot: belief.h5 (the belief at
every capture) and metrics.csv (one row per filter step), without pandas.

    python3 examples/python/read_run.py runs/<dir> [-o run.png]
"""

import argparse
import csv
from pathlib import Path

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("run", type=Path)
parser.add_argument("-o", "--output", default="run.png")
args = parser.parse_args()

with h5py.File(args.run / "belief.h5") as f:
    times = f["times"][...]  # s, one per capture
    mean, std, truth = f["mean"][...], f["std"][...], f["truth"][...]  # K, captures × control points (NaN: not in the state)
    points = f["control_points"][...]  # m
with open(args.run / "metrics.csv", newline="") as f:
    reader = csv.reader(f)
    header = next(reader)
    table = np.array([[float(v) if v not in ("", "nan") else np.nan for v in row] for row in reader])
metrics = {name: table[:, k] for k, name in enumerate(header)}

err = np.abs(mean - truth)
z = (mean - truth) / std  # normalized errors: ≈ N(0, 1) for a consistent belief
print(f"{args.run}: {len(times)} captures over {points.shape[0]} control points; "
      f"mean |error| {np.nanmean(err):.2f} K, mean σ {np.nanmean(std):.2f} K, "
      f"normalized errors' std {np.nanstd(z):.2f} (1: consistent)")

fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
a.plot(times, np.nanmean(err, axis=1), "o-", ms=3, label="mean |error| at the captures (belief.h5)")
a.plot(metrics["time_s"], metrics["mean_abs_err_ext_K"], lw=0.8, label="exterior, every step (metrics.csv)")
nees = metrics["nees"] / metrics["nees_dof"]
print(f"NEES/dof over the steps: median {np.nanmedian(nees):.2f}")
a.set_ylabel("K")
a.legend()
b.plot(times, np.nanmean(std, axis=1), "o-", ms=3)
b.set_ylabel("mean σ, K")
b.set_xlabel("t, s")
fig.savefig(args.output, dpi=120)
print(args.output)
