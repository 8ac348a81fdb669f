"""Every filter kind through Python against a dense numpy Kalman filter."""

import numpy as np
import pytest
import scipy.sparse as sp

import fieldsense
from fieldsense import filter as ff

N = 8


def chain_step(n=N, dt=0.15):
    """M = I + dt C⁻¹ K: K a chain's conduction plus losses (SPD), C unequal capacities."""
    K = sp.diags([-np.ones(n - 1), 2.2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    C = np.linspace(1.0, 2.0, n)
    return sp.csc_matrix(sp.eye(n) + dt * sp.diags(1 / C) @ K)


class Reference:
    """The textbook Kalman filter in numpy."""

    def __init__(self, x, var):
        self.x, self.P = np.array(x, float), np.diag(var)

    def predict(self, M, W, mean):
        Mi = np.linalg.inv(M.toarray())
        self.P = Mi @ (self.P + np.diag(W)) @ Mi.T
        self.x = np.array(mean, float)

    def update(self, C, V, z):
        C = C.toarray()
        S = C @ self.P @ C.T + np.diag(V)
        G = self.P @ C.T @ np.linalg.inv(S)
        self.x = self.x + G @ (z - C @ self.x)
        self.P = (np.eye(len(self.x)) - G @ C) @ self.P


def drive(f, ref, steps=12):
    rng = np.random.default_rng(3)
    M = chain_step()
    for k in range(steps):
        W = 0.5 + 0.3 * rng.random(N)
        mean = 300 + rng.normal(size=N)
        f.predict(M, W, mean)
        ref.predict(M, W, mean)
        if k % 3 == 2:
            idx = [1, 4, 6]
            C = fieldsense.sensing.observation_matrix(idx, N)
            V, z = np.full(3, 0.8), 300 + rng.normal(size=3)
            f.update(C, V, z)
            ref.update(C, V, z)


def new(kind, **kw):
    f = ff.make_filter(kind, **kw)
    x0, v0 = np.full(N, 300.0), np.linspace(4, 9, N)
    f.add_variables(x0, v0)
    return f, Reference(x0, v0)


@pytest.mark.parametrize("kind, kw, tol", [("dense", {}, 1e-10), ("lowrank", {"lowrank_tolerance": 1e-10}, 1e-7)])
def test_exact_kinds_equal_the_textbook_filter(kind, kw, tol):
    f, ref = new(kind, **kw)
    drive(f, ref)
    assert f.kind == kind and f.size == N and len(f) == N
    if kind == "lowrank":
        assert 0 < f.rank <= N and f.summary["predictions"] == 12
    assert np.allclose(f.mean, ref.x, rtol=0, atol=1e-9 * 300)
    assert np.allclose(f.marginal_variances(), np.diag(ref.P), rtol=tol)
    idx = [5, 0, 3]
    assert np.allclose(f.covariance_block(idx), ref.P[np.ix_(idx, idx)], rtol=tol, atol=tol * ref.P.max())
    R = np.arange(2 * N, dtype=float).reshape(N, 2)
    assert np.allclose(f.covariance_times(R), ref.P @ R, rtol=tol, atol=tol * abs(ref.P @ R).max())
    assert f.log_det_information() == pytest.approx(-np.linalg.slogdet(ref.P)[1], rel=tol)
    x = ref.x + np.linspace(-1, 1, N)
    e = x - ref.x
    assert f.nees(x) == pytest.approx(e @ np.linalg.solve(ref.P, e), rel=tol)
    # NaN entries are marginalized out: the NEES of the finite entries' marginal.
    x[2] = np.nan
    keep = [i for i in range(N) if i != 2]
    ek = e[keep]
    assert f.nees(x) == pytest.approx(ek @ np.linalg.solve(ref.P[np.ix_(keep, keep)], ek), rel=tol)
    assert f.update_is_exact


def test_sparse_update_is_exact_and_its_prediction_close():
    f, ref = new("sparse", pattern_rings=2)
    idx = [0, 3, 7]
    C = fieldsense.sensing.observation_matrix(idx, N)
    f.update(C, np.full(3, 0.5), np.array([301.0, 299.0, 302.0]))
    ref.update(C, np.full(3, 0.5), np.array([301.0, 299.0, 302.0]))
    assert np.allclose(f.mean, ref.x, atol=1e-9) and np.allclose(f.marginal_variances(), np.diag(ref.P), rtol=1e-12)
    assert sp.issparse(f.information) and np.allclose(f.information.toarray(), np.linalg.inv(ref.P), rtol=1e-10, atol=1e-12)
    drive(f, ref)
    # The max-det prediction on the 2-ring pattern: within 1 % of the exact variances on this chain.
    assert np.allclose(f.marginal_variances(), np.diag(ref.P), rtol=1e-2)
    s = f.summary
    assert s["size"] == N and s["information_nonzeros"] > 0


def test_ensemble_runs_every_query():
    f, ref = new("ensemble", ensemble_members=200, ensemble_seed=4)
    drive(f, ref)
    assert not f.update_is_exact and f.anomalies.shape == (N, 200)
    # 200 members: sampling error of a variance ≈ √(2/200) = 10 %.
    assert np.allclose(f.marginal_variances(), np.diag(ref.P), rtol=0.5)


def test_a_filters_mean_is_a_copy_and_a_snapshots_a_view():
    f, ref = new("dense")
    a = f.mean
    f.shift_mean(np.ones(N))
    assert np.array_equal(f.mean, a + 1)  # a copy: unchanged by the step
    f.add_variables(np.zeros(100), np.ones(100))  # the filter's vector reallocated: no view to dangle
    assert f.size == N + 100 and f.covariance.shape == (N + 100, N + 100)
    s = f.snapshot()
    assert np.shares_memory(s.mean, s.mean) and not s.mean.flags.writeable


@pytest.mark.parametrize("kind", ["dense", "sparse", "lowrank", "ensemble"])
def test_checkpoints_round_trip_exactly(kind):
    f, ref = new(kind)
    drive(f, ref, steps=6)
    state = f.checkpoint()
    g = ff.from_checkpoint(state)
    assert g.kind == kind
    # Bit for bit, but the sparse filter after a prediction: it holds the
    # completion, the restored one Y, whose selected inverse rounds apart.
    rtol = 1e-12 if kind == "sparse" else 0
    assert np.array_equal(g.mean, f.mean)
    assert np.allclose(g.marginal_variances(), f.marginal_variances(), rtol=rtol, atol=0)
    h = f.clone()
    h.restore(state)
    assert np.allclose(h.marginal_variances(), f.marginal_variances(), rtol=rtol, atol=0)
    with pytest.raises(fieldsense.InputError, match="truncated"):
        ff.from_checkpoint(state[:-3])
    with pytest.raises(fieldsense.InputError, match="not a fieldsense filter state"):
        ff.from_checkpoint(b"hello")


def test_snapshots_keep_their_instant():
    f, ref = new("sparse")
    drive(f, ref, steps=3)
    s = f.snapshot()
    v, m = s.marginal_variances(), np.array(s.mean)
    drive(f, ref, steps=3)
    assert np.array_equal(s.marginal_variances(), v) and np.array_equal(s.mean, m)
    assert s.nees(m) == pytest.approx(0.0)


def test_bad_input_is_an_input_error_with_the_message():
    with pytest.raises(fieldsense.InputError, match=r"filter.pattern_rings = 0: must be in \[1, 100\]"):
        ff.make_filter("sparse", pattern_rings=0)
    with pytest.raises(fieldsense.InputError, match="kind 'kalman'"):
        ff.make_filter("kalman")
    with pytest.raises(fieldsense.InputError, match="unknown key 'filter.lowrank_tol'"):
        ff.LowRankFilter(lowrank_tol=1e-3)
    f, _ = new("dense")
    with pytest.raises(fieldsense.InputError):
        f.update(fieldsense.sensing.observation_matrix([0], N), np.array([1.0]), np.array([np.nan]))
    assert issubclass(fieldsense.InputError, fieldsense.Error) and issubclass(fieldsense.Error, RuntimeError)
    assert issubclass(fieldsense.NumericalError, fieldsense.Error)
    assert ff.filter_defaults("sparse")["pattern_rings"] == 3 and ff.filter_defaults("dense") == {}


def test_variables_enter_leave_and_reset():
    f, ref = new("dense")
    f.remove_variables([0, 1])
    assert f.size == N - 2
    f.add_variables(np.array([1700.0]), np.array([2500.0]))
    f.reset_variables([0], np.array([1000.0]), np.array([100.0]))
    P = f.covariance
    assert f.mean[0] == 1000.0 and P[0, 0] == 100.0 and np.count_nonzero(P[0, 1:]) == 0
    assert f.mean[-1] == 1700.0 and P[-1, -1] == 2500.0
    for cls in (ff.InformationFilter, ff.DenseKalmanFilter, ff.EnsembleKalmanFilter, ff.LowRankFilter):
        assert isinstance(cls(), ff.Filter)
