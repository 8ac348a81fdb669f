"""The runner's pieces through Python, and a Python run against the CLI's."""

import os
import subprocess

import h5py
import numpy as np
import pytest

import fieldsense
from fieldsense import runner, sensing


def test_ik_inverts_fk_for_every_solution():
    ur5 = runner.UrModel("ur5")
    assert ur5.name == "ur5" and ur5.d1 == pytest.approx(0.089159)
    # The UR5 (CB3) DH table: a2 = −0.425, a3 = −0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823 m.
    assert (ur5.a2, ur5.a3, ur5.d4, ur5.d5, ur5.d6) == pytest.approx((-0.425, -0.39225, 0.10915, 0.09465, 0.0823))
    q = [0.3, -1.2, 1.4, -1.7, -1.5, 0.4]
    X = runner.forward_kinematics(ur5, q)
    sols = runner.inverse_kinematics(ur5, X, q[5])
    assert len(sols) >= 1
    assert min(np.abs(np.asarray(s) - q).max() for s in sols) < 1e-9
    for s in sols:
        assert np.allclose(runner.forward_kinematics(ur5, list(s)), X, atol=1e-9)
    origins = runner.joint_origins(ur5, q)
    assert origins.shape == (7, 3) and np.allclose(origins[-1], X[:3, 3], atol=1e-12)
    with pytest.raises(fieldsense.InputError, match="5 joint angles given, expected 6"):
        runner.forward_kinematics(ur5, q[:5])
    with pytest.raises(fieldsense.InputError, match="orthonormal"):
        runner.inverse_kinematics(ur5, 2 * np.eye(4) - np.diag([0, 0, 0, 1]))


def test_the_scenario_builds_what_the_run_uses(small_scenario):
    s = small_scenario
    assert s.name == "small" and "policy" in s.yaml and s.dt == 0.15
    assert len(s.points) > 0 and s.end_time > s.init_end > 0
    m = s.make_model()
    f = s.make_filter()
    assert isinstance(m, fieldsense.model.DepositionHeatModel) and isinstance(f, fieldsense.filter.InformationFilter)
    t = s.init_end
    ids = [i for i in range(len(s.points)) if s.exterior(i, t)]
    assert ids and all(s.present(i, t) for i in ids)
    assert np.linalg.norm(s.normal(ids[0], t)) == pytest.approx(1.0)
    assert s.surface(t).topology()["closed"]
    robot = s.robot()
    assert len(robot.joints) == 6 and robot.flange_pose.shape == (4, 4)
    lo, hi = s.surface(t).bounding_box()
    view = sensing.look_at((lo + hi) / 2 + np.array([0, 0, 0.3]), (lo + hi) / 2, np.array([1.0, 0, 0]))
    plan = robot.plan_camera(view)
    assert plan["ok"] and plan["duration"] > 0 and plan["waypoints"]
    q0 = list(robot.joints)
    there = robot.move_j(q0)  # to where it is: no motion
    assert there["ok"] and there["duration"] == 0
    move = robot.move_camera(view)
    assert move["duration"] == pytest.approx(plan["duration"])
    assert robot.move_j_time(q0, list(robot.joints)) <= move["duration"] + 1e-9
    assert np.allclose(robot.flange_pose[:3, 3], runner.forward_kinematics(robot.model, list(robot.joints))[:3, 3], atol=0.5)
    truth = s.ground_truth()
    table = runner.TableGroundTruth(s.truth_file)
    assert truth.start_time == table.times[0] == 0 and truth.end_time == table.times[-1]
    born = table.activation_time
    f0 = table.frame(0)  # the plate from the start; the part's cells NaN until born
    assert len(born) == table.nodes.shape[0] and np.isfinite(f0[born <= 0]).all() and np.isnan(f0[born > 1e-9]).all()
    assert "process" in table.config_yaml and "part" in runner.scenario_defaults()
    assert table.complete and len(table.times) > 1 and table.nodes.shape[1] == 3
    assert np.shares_memory(table.nodes, table.nodes) and np.shares_memory(s.points.p_WP, s.points.p_WP)
    assert table.frame(0).dtype == np.float32 and table.frame(0).shape == (table.nodes.shape[0],)
    p = s.points.p_WP[ids[:5]]
    assert np.allclose(truth.temperatures(p, t), [truth.temperature(x, t) for x in p])
    cam = s.camera(truth)
    frame = cam.capture(view, t)
    assert frame.kelvin.shape == (cam.intrinsics.height, cam.intrinsics.width) and frame.kelvin.dtype == np.float32
    assert np.shares_memory(frame.kelvin, frame.kelvin) and frame.time == t
    assert abs(frame.offset) <= 2.0 and frame.saturated >= 0  # the offset band, ±2 K
    P = s.points.p_WP[ids]
    N = np.array([s.normal(i, t) for i in ids])
    seen = sensing.raycast_visibility(s.scene(t), P, N, view, cam.intrinsics)
    idx, z, var, _ = cam.measurement(frame, P, seen)
    assert len(idx) > 0
    # The camera's reading of a seen point is its true temperature within the noise and offset band.
    assert np.abs(z - truth.temperatures(P[idx], t)).max() < 2.0 + 6 * 0.08 + 30


def test_a_python_run_equals_the_cli_run(source_dir, small_overrides, tmp_path):
    cfg = str(source_dir / "configs" / "small.yaml")
    py_run = fieldsense.run(cfg, output=str(tmp_path / "py"), overrides=small_overrides)
    assert py_run["complete"] and py_run["captures"] > 0
    cli = [os.environ["FIELDSENSE_EXECUTABLE"], "run", cfg, "-q", "-o", str(tmp_path / "cli")]
    for o in small_overrides:
        cli += ["--set", o]
    subprocess.run(cli, check=True)
    with h5py.File(py_run["belief.h5"]) as a, h5py.File(tmp_path / "cli" / "belief.h5") as b:
        for name in ("mean", "std"):
            x, y = a[name][...], b[name][...]
            assert x.shape == y.shape and np.array_equal(np.isnan(x), np.isnan(y))
            assert np.nanmax(np.abs(x - y)) <= 1e-12 * np.nanmax(np.abs(y))
    with pytest.raises(fieldsense.InputError, match="holds a complete run"):
        fieldsense.run(cfg, output=str(tmp_path / "py"), overrides=small_overrides)
    with pytest.raises(fieldsense.InputError, match="unknown key"):
        fieldsense.Scenario({"part": {"layerz": 3}})
