#!/usr/bin/env python3
"""A runner of its own, in Python: the core's model and filter, the emulated
UR5 and IR camera, and a policy of our own — look where the information
gain per second is highest, but never at the same view twice in a row.

    python3 examples/python/own_loop.py [--config configs/small.yaml] [--until 60] [-o own_loop.png]

Needs the package on the path (PYTHONPATH=build/release/python, or a pip
install). The first run of a scenario simulates its ground truth (cached).
Plots the paper's figure: the mean absolute error of the exterior and
interior points in the state, and the belief's mean standard deviation.
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import fieldsense  # noqa: E402
from fieldsense import model, planning, sensing  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--config", default="configs/small.yaml")
parser.add_argument("--set", action="append", default=[], help="a config override key=value (repeatable)")
parser.add_argument("--until", type=float, default=60.0, help="simulated seconds")
parser.add_argument("-o", "--output", default="own_loop.png")
args = parser.parse_args()

scenario = fieldsense.Scenario(args.config, args.set)
truth = scenario.ground_truth(quiet=False)
heat = scenario.make_model()
belief = scenario.make_filter()
robot = scenario.robot()
camera = scenario.camera(truth)
points = scenario.points.p_WP
settle = 0.5  # s before a capture (robot.settle_time)
dt = scenario.dt

t, busy_until, last_view = 0.0, 0.0, None
pending = None  # (view index, capture time)
rows = []  # t, exterior error, interior error, mean std, captured
while t < min(args.until, scenario.end_time):
    step = heat.step(t, t + dt, belief.mean)
    model.apply_step(belief, step)
    t += dt
    ids = np.asarray(heat.active)
    if len(ids) == 0:
        continue
    present = np.array([scenario.present(i, t) for i in ids])
    exterior = np.array([scenario.exterior(i, t) for i in ids])
    p = points[ids]
    normals = np.array([scenario.normal(i, t) if e else np.zeros(3) for i, e in zip(ids, exterior)])
    captured = False
    if pending is not None and t >= pending[1]:
        frame = camera.capture(pending[0].X_WC, t)
        seen = sensing.raycast_visibility(scenario.scene(t), p, normals, pending[0].X_WC, camera.intrinsics)
        idx, z, var, _ = camera.measurement(frame, p, seen)
        if len(idx):
            belief.update(sensing.observation_matrix(idx, belief.size), var, z)
            captured = True
        pending = None
    if pending is None and exterior.any():
        # Candidate views around the part's present points; score each by gain per second of the move.
        center = p[present].mean(axis=0)
        views = planning.sphere_views(center, 0.3, 24, True)
        views += [planning.paper_view(p[k], center, 0.3) for k in np.flatnonzero(exterior)[::max(1, exterior.sum() // 8)]]
        plans = [robot.plan_camera(v.X_WC) for v in views]
        ok = [k for k, pl in enumerate(plans) if pl["ok"]]
        obs = [sensing.raycast_visibility(scenario.scene(t), p, normals, views[k].X_WC, camera.intrinsics) for k in ok]
        gains = planning.information_gains(belief, obs)
        rate = [g / (plans[k]["duration"] + settle) for g, k in zip(gains, ok)]
        order = np.argsort(rate)[::-1]
        best = next((ok[j] for j in order if ok[j] != last_view and rate[j] > 0), None)
        if best is not None:
            move = robot.move_camera(views[best].X_WC)
            pending, last_view = (views[best], t + move["duration"] + settle), best
    x_true = truth.temperatures(p, t)
    err = np.abs(belief.mean - x_true)
    ext, inner = present & exterior, present & ~exterior
    rows.append((t, err[ext].mean() if ext.any() else np.nan, err[inner].mean() if inner.any() else np.nan,
                 np.sqrt(belief.marginal_variances()[present]).mean() if present.any() else np.nan, captured))

r = np.array(rows, dtype=float)
fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
a.plot(r[:, 0], r[:, 1], label="exterior")
a.plot(r[:, 0], r[:, 2], label="interior")
cap = r[:, 4] > 0
a.plot(r[cap, 0], r[cap, 1], "v", ms=4, label="captures")
a.set_ylabel("mean |error|, K")
a.legend()
b.plot(r[:, 0], r[:, 3])
b.set_ylabel("mean σ, K")
b.set_xlabel("t, s")
fig.suptitle(f"{scenario.name}: gain per second, never the same view twice ({int(cap.sum())} captures)")
fig.savefig(args.output, dpi=120)
after = r[:, 0] >= scenario.init_end
print(f"{args.output}: {r[-1, 0]:.1f} s simulated, {int(cap.sum())} captures; mean exterior error "
      f"{np.nanmean(r[after, 1]) if after.any() else float('nan'):.2f} K after initialization")
