"""Models, sensing and planning through Python: against numpy references and analytic answers."""

import threading
import time

import numpy as np
import pytest
import scipy.sparse as sp

import fieldsense
from fieldsense import filter as ff
from fieldsense import geometry, model, planning, sensing


@pytest.fixture(scope="module")
def part():
    return geometry.make_am_part(layers=3, beads_per_layer=1, outer_length=0.03, outer_width=0.02,
                                 substrate_length=0.05, substrate_width=0.04, substrate_thickness=0.006)


def test_deposition_model_steps_and_apply_step_predicts_as_numpy(part):
    m = model.DepositionHeatModel(part, active_layers=2, radiation=False)
    assert m.num_points == len(part.points) and m.options["active_layers"] == 2
    assert model.heat_model_defaults()["dt"] == 0.15
    names = [p["name"] for p in m.parameters]  # the model's estimable parameters
    assert names == ["model.material.deposition_temperature", "model.heat_input_efficiency"]
    m.set_parameters(np.array([1650.0, 0.75]))
    assert m.deposition_temperature == 1650.0 and m.heat_input_efficiency == 0.75
    f = ff.DenseKalmanFilter()
    t, P = 0.0, np.zeros((0, 0))
    grew = False
    for _ in range(80):
        st = m.step(t, t + 0.15, f.mean)
        # The step by hand: survivors, then entering points, then resets, then M⁻¹(P + W)M⁻ᵀ.
        keep = [i for i in range(P.shape[0]) if i not in set(st.leaving)]
        P = P[np.ix_(keep, keep)]
        k = len(st.entering)
        P = np.block([[P, np.zeros((P.shape[0], k))], [np.zeros((k, P.shape[0])), np.diag(st.entering_var)]])
        for a, i in enumerate(st.reset):
            P[i, :] = 0
            P[:, i] = 0
            P[i, i] = st.reset_var[a]
        Mi = np.linalg.inv(st.M.toarray()) if st.M.shape[0] else np.zeros((0, 0))
        P = Mi @ (P + np.diag(st.W)) @ Mi.T
        model.apply_step(f, st)
        grew |= k > 0
        assert st.t0 == pytest.approx(t) and len(st.entering_mean) == k and len(st.reset_mean) == len(st.reset)
        assert sp.issparse(st.M) and st.M.shape == (f.size, f.size) and st.t1 == pytest.approx(t + 0.15)
        assert len(m.active) == f.size and np.array_equal(f.mean, st.mean)
        if f.size:
            assert np.allclose(f.covariance, P, rtol=1e-9, atol=1e-9 * P.max())
            assert np.shares_memory(st.mean, st.mean) and not st.W.flags.writeable  # views of the step
        assert st.cvode["steps"] >= 0
        t += 0.15
    assert grew and f.size > 0 and m.top_layer >= 0


def test_mesh_model_holds_the_region_around_the_spot(source_dir):
    s = fieldsense.Scenario(str(source_dir / "configs" / "bunny.yaml"),
                            ["part.control_point_spacing=0.012", "part.mesh_subdivisions=0"])
    m = s.make_model()
    assert isinstance(m, model.MeshHeatModel) and m.absorbed_fraction == pytest.approx(0.8)
    region = m.region(5.0)
    assert 0 < len(region) < m.num_points
    spot = np.array(region)
    assert (np.diff(spot) > 0).all()  # ascending global ids


def test_camera_projects_its_axis_to_the_principal_point():
    cam = sensing.PinholeCamera()
    assert (cam.width, cam.height) == (382, 288) and (cam.near, cam.far) == (0.1, 2.0)
    # 53° × 38° fields of view: f = (w/2) / tan(hfov/2).
    assert cam.fx == pytest.approx(191 / np.tan(np.radians(26.5))) and cam.fy == pytest.approx(144 / np.tan(np.radians(19.0)))
    u, v = cam.project(np.array([0.0, 0.0, 1.0]))
    assert (u, v) == pytest.approx((cam.cx, cam.cy))
    assert cam.project(np.array([0.0, 0.0, -1.0])) is None
    assert np.allclose(cam.ray(cam.cx, cam.cy), [0, 0, 1])
    X = sensing.look_at(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.array([1.0, 0.0, 0.0]))
    assert np.allclose(X[:3, 2], [0, 0, -1]) and np.allclose(X[:3, 3], [0, 0, 1])


def test_raycast_sees_the_top_of_a_box_from_above(part):
    mesh = part.deposited_mesh(part.path.end_time, include_substrate=False)
    scene = sensing.RaycastScene(mesh)
    lo, hi = mesh.bounding_box()
    c = np.array([lo[0] + 0.002, (lo[1] + hi[1]) / 2, hi[2]])  # on the ring's bead (its middle is the pocket)
    assert scene.first_hit(np.array([c[0], c[1], 1.0]), np.array([0.0, 0.0, -1.0]), 0.0, 10.0) == pytest.approx(1.0 - hi[2], abs=1e-6)
    p = np.array([[c[0], c[1], hi[2] - 1e-4], [c[0], c[1], lo[2] + 1e-4]])
    nrm = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    X = sensing.look_at(np.array([c[0], c[1], hi[2] + 0.3]), c, np.array([1.0, 0.0, 0.0]))
    seen = sensing.raycast_visibility(scene, p, nrm, X, sigma=2.0)
    assert seen.indices == [0] and seen.variance[0] > 0
    X_WS = sensing.paper_from_optical(X)
    assert np.allclose(sensing.optical_from_paper(X_WS), X)
    assert 0 in sensing.paper_visibility(p, X_WS, 0.1)
    C = sensing.observation_matrix([1], 2)
    assert C.toarray().tolist() == [[0.0, 1.0]]


def dense_belief(n=40, seed=1):
    """A dense filter holding a random covariance P: one prediction from (almost) zero
    through M = L⁻¹ with unit noise gives M⁻¹ I M⁻ᵀ = L Lᵀ = P."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    P = A @ A.T / n + np.eye(n)
    L = np.linalg.cholesky(P)
    f = ff.DenseKalmanFilter()
    f.add_variables(np.full(n, 300.0), np.full(n, 1e-300))
    f.predict(sp.csc_matrix(np.linalg.inv(L)), np.ones(n), np.full(n, 300.0))
    assert np.allclose(f.covariance, P, rtol=1e-9)
    return f, P


def test_information_gains_equal_the_log_det_formula():
    f, P = dense_belief()
    views = [sensing.Observation([0, 3, 7], [1.0, 2.0, 0.5]), sensing.Observation([10, 11], [4.0, 4.0]), sensing.Observation([5], [1.0])]
    gains = planning.information_gains(f, views)
    for g, v in zip(gains, views):
        idx = v.indices
        s = 1 / np.sqrt(np.asarray(v.variance))
        S = np.eye(len(idx)) + s[:, None] * P[np.ix_(idx, idx)] * s[None, :]
        assert g == pytest.approx(0.5 * np.linalg.slogdet(S)[1], rel=1e-12)
    # The expected error reduction: the dense Kalman update's marginal standard deviations over the union.
    u = sorted({i for v in views for i in v.indices})
    for r, v in zip(planning.error_reductions(f, views), views):
        C = np.zeros((len(v.indices), P.shape[0]))
        C[np.arange(len(v.indices)), v.indices] = 1
        Pp = P - P @ C.T @ np.linalg.solve(C @ P @ C.T + np.diag(v.variance), C @ P)
        assert r == pytest.approx(sum(np.sqrt(P[i, i]) - np.sqrt(Pp[i, i]) for i in u), rel=1e-10)
    cands = [planning.CandidateView(np.eye(4), travel_time=t) for t in (3.0, 0.5, 0.2)]
    for rule, score in (("max_information", np.asarray(gains)), ("information_rate", np.asarray(gains) / (np.array([3.0, 0.5, 0.2]) + 0.5))):
        best = planning.best_view_bounded(f, views, cands, rule)
        assert best["view"] == int(np.argmax(score)) and best["gain"] == pytest.approx(gains[best["view"]], rel=1e-12)
        assert 1 <= best["completed"] <= best["scored"] <= 3
        within = planning.best_view_bounded(f, views, cands, rule, relative_gap=0.5)
        assert score[within["view"]] * 1.5 >= score.max() * (1 - 1e-12) and within["columns"] <= best["columns"]
    assert np.allclose(f.cross_covariance([3, 0, 11], [7, 3]), P[np.ix_([3, 0, 11], [7, 3])], rtol=1e-12)
    chosen, batch_gains = planning.greedy_batch(f, views, 2)
    assert chosen[0] == int(np.argmax(gains)) and batch_gains[0] == pytest.approx(max(gains))
    assert planning.paper_target(f, "max_uncertainty") == int(np.argmax(np.diag(P)))
    with pytest.raises(fieldsense.InputError, match="max_whatever"):
        planning.paper_target(f, "max_whatever")


def test_views_and_a_policy_choose_through_python_callbacks():
    center = np.zeros(3)
    views = planning.sphere_views(center, 0.4, 12, True)
    assert len(views) == 12 and all(np.linalg.norm(v.X_WC[:3, 3]) == pytest.approx(0.4) for v in views)
    assert all(v.target == -1 and v.travel_time == 0 for v in views)
    c = planning.CandidateView(views[0].X_WC, target=3, travel_time=1.5)
    assert (c.target, c.travel_time) == (3, 1.5) and np.allclose(c.X_WC, views[0].X_WC)
    v = planning.paper_view(np.array([0.01, 0.0, 0.0]), center, 0.3)
    assert np.linalg.norm(v.X_WC[:3, 3] - [0.01, 0, 0]) == pytest.approx(0.3)
    assert "max_information" in planning.policy_names() and "error_rate" in planning.policy_names()
    f, P = dense_belief()
    positions = np.array([[0.001 * i, 0.0, 0.0] for i in range(f.size)])

    def observe(X):  # a view sees the points within 5 mm of where its axis meets z = 0
        o, d = X[:3, 3], X[:3, 2]
        hit = o - d * (o[2] / d[2]) if abs(d[2]) > 1e-9 else o
        near = [i for i in range(f.size) if np.linalg.norm(positions[i] - hit) < 0.005]
        return sensing.Observation(near, [1.0] * len(near))

    calls = []
    policy = planning.Policy("max_information", targets=4, sphere_views=4)
    assert policy.name == "max_information"
    choice = policy.choose(f, positions, list(range(f.size)), center, None,
                           lambda X: calls.append(1) or 1.0, observe)
    assert choice is not None and calls
    view, gain = choice
    assert gain == pytest.approx(planning.information_gains(f, [observe(view.X_WC)])[0], rel=1e-12)


def test_scoring_releases_the_gil():
    f, _ = dense_belief(n=1200, seed=2)
    rng = np.random.default_rng(0)
    views = [sensing.Observation(sorted(rng.choice(1200, 300, replace=False).tolist()), [1.0] * 300) for _ in range(400)]
    ticks, span = [], []

    def score():
        t0 = time.perf_counter()
        planning.information_gains(f, views)
        span.extend([t0, time.perf_counter()])
        assert span[1] - span[0] > 0.05  # long enough to tell

    th = threading.Thread(target=score)
    th.start()
    while th.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    th.join()
    t0, t1 = span
    inside = [t for t in ticks if t0 + 0.01 < t < t1 - 0.01]
    # With the GIL held this thread could not run at all during the call.
    assert len(inside) >= 5
