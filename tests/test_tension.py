"""Tests of the tension distribution (eq. 9): polygon edge walk, brute force and QP."""

import math
import sys
import warnings
from itertools import combinations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cdpr_drake.tension import _polygon, distribution, qp as tension_qp
from cdpr_drake import tension
from cdpr_drake.dynamics import gravity_wrench, platform_parameters
from cdpr_drake.kinematics import rotation, wrench_matrix

G = 9.81
T_MAX = 5000.0
HIGH = np.array([4.0, 3.0, 3.5, 0.2, 0.2, 0.2])   # the test workspace: |x| <= 4, |y| <= 3,
#                                                  0.5 <= z <= 3.5 m, angles <= 0.2 rad
STATIC_CENTROID = [368.25, 354.94, 379.59, 363.26, 344.70, 380.03, 360.08, 375.68]

LOOP_TD = tension.PolygonDistribution(0.0, T_MAX)      # one instance, reused across tests

PROPERTY = settings(max_examples=200, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def static_wrench(model, pose, payload=0.0):
    """-f_g: the wrench the cables apply to hold the platform (91.058 kg, COM as given) plus a
    payload [kg] at P, still."""
    theta = platform_parameters(model.platform_mass, model.platform_com, model.platform_inertia,
                                rotation(pose[3:6]))
    f_g = gravity_wrench(theta, G)
    f_g[2] -= payload * G
    return -f_g


poses = st.tuples(st.floats(-4, 4), st.floats(-3, 3), st.floats(0.5, 3.5),
                  st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)).map(np.array)
wrench_parts = st.tuples(st.floats(0, 300),
                         st.tuples(*[st.floats(-300, 300)] * 3, *[st.floats(-30, 30)] * 3).map(np.array))


def cogiro_case(model, pose, payload, dynamic):
    return wrench_matrix(model, pose), static_wrench(model, pose, payload) + dynamic


def random_cases(model, rng, count, dynamic=(300.0, 30.0)):
    low = -HIGH + np.array([0, 0, 4.0, 0, 0, 0])
    out = []
    for _ in range(count):
        pose = rng.uniform(low, HIGH)
        dyn = np.r_[rng.uniform(-dynamic[0], dynamic[0], 3), rng.uniform(-dynamic[1], dynamic[1], 3)]
        out.append(cogiro_case(model, pose, rng.uniform(0, 300), dyn))
    return out


def assert_admissible(W, f, r, t_min=0.0, t_max=T_MAX):
    assert r.feasible and r.status == "ok"
    assert np.all(np.isfinite(r.tensions))
    assert np.all(r.tensions >= np.asarray(t_min) - 1e-6)
    assert np.all(r.tensions <= np.asarray(t_max) + 1e-6)
    assert np.linalg.norm(W @ r.tensions - f) <= 1e-8 * np.linalg.norm(f)


# --- the static CoGiRo check (pose (0, 0, 2), platform alone, t in [0, 5000] N) -----------------

@pytest.mark.parametrize("method", ["polygon", "brute_force"])
def test_static_cogiro_centroid(model, method):
    pose = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    W = wrench_matrix(model, pose)
    f = static_wrench(model, pose)
    r = tension.distribute(W, f, 0.0, T_MAX, method)
    assert_admissible(W, f, r)
    np.testing.assert_allclose(r.tensions, STATIC_CENTROID, atol=0.05)
    assert r.method == method and r.vertices.shape[1] == 2 and len(r.vertices) >= 3


def test_static_centroid_closes_the_polygon(model):
    """The shoelace sum includes the closing edge. Without it (a public implementation's bug)
    the answer depends on the lambda origin: here, with the origin moved off the polygon, it is
    off by newtons, while `distribute` still gives the reference."""
    pose = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    W = wrench_matrix(model, pose)
    f = static_wrench(model, pose)
    tp, N = tension.particular_and_null_space(W, f)
    shifted = tp + N @ np.array([900.0, -700.0])    # the same t, lambda' = lambda - shift
    r = tension.distribute(W, f, 0.0, T_MAX, basis=(shifted, N))
    np.testing.assert_allclose(r.tensions, STATIC_CENTROID, atol=0.05)
    x, y = r.vertices[:, 0], r.vertices[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    assert cross.sum() > 0                                # counter-clockwise walk
    open_cross = cross[:-1]                               # the closing edge forgotten
    c_open = np.array([((x[:-1] + x[1:]) * open_cross).sum(),
                       ((y[:-1] + y[1:]) * open_cross).sum()]) / (3 * open_cross.sum())
    assert np.abs(shifted + N @ c_open - STATIC_CENTROID).max() > 1.0


# --- properties over the CoGiRo workspace ------------------------------------------------------

@PROPERTY
@given(pose=poses, parts=wrench_parts)
def test_polygon_properties(model, pose, parts):
    payload, dynamic = parts
    W, f = cogiro_case(model, pose, payload, dynamic)
    r = tension.distribute(W, f, model.tension_min, model.tension_max)
    b = tension.distribute(W, f, 0.0, T_MAX, "brute_force")
    assert r.feasible == b.feasible
    assert not r.used_fallback
    out = np.empty(8)                  # the control loop's entry point: bitwise the same
    assert LOOP_TD.into(W, f, out) is r.feasible
    assert out.tobytes() == r.tensions.tobytes()
    if not r.feasible:                 # (no such case in this workspace; kept for safety)
        return
    assert_admissible(W, f, r)
    assert_admissible(W, f, b)
    np.testing.assert_allclose(r.tensions, b.tensions, rtol=0, atol=1e-6)
    assert r.iterations <= 4 * 8  # a handful of passes over the cables, not an iteration
    # independent of the null-space basis: another free pair, an SVD basis, permuted cables
    other = tension.distribute(W, f, 0.0, T_MAX, free_cables=(1, 4))
    np.testing.assert_allclose(other.tensions, r.tensions, rtol=0, atol=1e-6)
    Wp = np.linalg.pinv(W)
    N = np.linalg.svd(W)[2][6:].T
    svd = tension.distribute(W, f, 0.0, T_MAX, basis=(Wp @ f, N))
    np.testing.assert_allclose(svd.tensions, r.tensions, rtol=0, atol=1e-6)
    perm = np.array([5, 2, 7, 0, 3, 6, 1, 4])
    permuted = tension.distribute(W[:, perm], f, 0.0, T_MAX)
    np.testing.assert_allclose(permuted.tensions[np.argsort(perm)], r.tensions, rtol=0, atol=1e-6)


def test_polygon_matches_brute_force_on_many_cases(model):
    rng = np.random.default_rng(7)
    worst = 0.0
    feasible = 0
    for W, f in random_cases(model, rng, 1000):
        r = tension.distribute(W, f, 0.0, T_MAX)
        b = tension.distribute(W, f, 0.0, T_MAX, "brute_force")
        assert r.feasible == b.feasible and not r.used_fallback
        if r.feasible:
            feasible += 1
            worst = max(worst, np.abs(r.tensions - b.tensions).max())
        else:
            assert r.max_violation == pytest.approx(b.max_violation, rel=1e-9)
    assert worst < 1e-6 and feasible > 990


def test_particular_and_null_space(model):
    W = wrench_matrix(model, np.array([1.0, -1.0, 1.5, 0.1, -0.1, 0.05]))
    f = static_wrench(model, np.zeros(6), 100.0)
    for free in (None, (0, 3)):
        tp, N = tension.particular_and_null_space(W, f, free)
        np.testing.assert_allclose(W @ tp, f, atol=1e-9)
        np.testing.assert_allclose(W @ N, 0.0, atol=1e-12)
        assert np.linalg.matrix_rank(N) == 2


# --- infeasible wrenches -------------------------------------------------------------------------

@pytest.mark.parametrize("which", ["heavy", "push"])
def test_infeasible_wrench_is_flagged_with_a_finite_best_effort(model, which):
    pose = np.array([0.5, -0.5, 1.5, 0.05, 0.0, -0.05])
    W = wrench_matrix(model, pose)
    f = static_wrench(model, pose, 3000.0) if which == "heavy" else np.array([0, 0, -5000.0, 0, 0, 0])
    results = {m: tension.distribute(W, f, 0.0, T_MAX, m) for m in tension.METHODS}
    for method, r in results.items():
        assert r.feasible is False and r.status == "empty", method
        assert np.all(np.isfinite(r.tensions))
        assert r.max_violation > 1.0
        # the best effort keeps W t = f and minimises the largest bound violation: the LP's
        # optimum value is unique, so all three methods report the same one
        np.testing.assert_allclose(W @ r.tensions, f, atol=1e-6 * np.abs(f).max())
        viol = max(np.max(-r.tensions), np.max(r.tensions - T_MAX))
        assert viol == pytest.approx(r.max_violation, rel=1e-9, abs=1e-9)
    s = results["polygon"].max_violation
    assert results["brute_force"].max_violation == pytest.approx(s, rel=1e-9)
    assert results["qp"].max_violation == pytest.approx(s, rel=1e-4)


def test_best_effort_beats_other_exact_solutions(model):
    W = wrench_matrix(model, np.array([2.0, 1.0, 1.0, 0.0, 0.1, 0.0]))
    f = static_wrench(model, np.zeros(6), 3000.0)
    r = tension.distribute(W, f, 0.0, T_MAX)
    tp, N = tension.particular_and_null_space(W, f)
    rng = np.random.default_rng(3)
    lam = np.linalg.lstsq(N, r.tensions - tp, rcond=None)[0]
    for _ in range(200):
        t = tp + N @ (lam + rng.normal(scale=20.0, size=2))
        assert max(np.max(-t), np.max(t - T_MAX)) >= r.max_violation - 1e-9


def todays_lp(W, f, t_min, t_max):
    """The numpy enumeration of the min-max violation LP (all triples of bound constraints),
    on the partition basis' strips: (s, lambda_x, lambda_y)."""
    tp, N = tension.particular_and_null_space(W, f)
    work = np.column_stack((N, t_min - tp, t_max - tp, tp))
    lx, ly, s = distribution._min_max_violation(work)
    return s, lx, ly


def infeasible_cases(model, rng, count):
    """Random CoGiRo poses with wrenches beyond the cables (heavy payloads, large dynamic
    parts), and synthetic ones with integer data (many ties: degenerate LP vertices)."""
    cases = []
    while len(cases) < count:
        W, f = random_cases(model, rng, 1, dynamic=(4000.0, 1500.0))[0]
        f = f + np.r_[0.0, 0.0, rng.uniform(0.0, 20000.0), 0.0, 0.0, 0.0] * (len(cases) % 2)
        if not tension.distribute(W, f, 0.0, T_MAX, "brute_force").feasible:
            cases.append((W, f, np.zeros(8), np.full(8, T_MAX)))
    N = np.array([[1, 0], [0, 1], [1, 1], [1, -1], [2, 1], [-1, 2], [-1, 0], [0, -1]], float)
    W = synthetic_w(N, np.random.default_rng(4))
    for _ in range(count // 4):            # strips with integer widths and offsets
        lo = rng.integers(-3, 3, 8).astype(float)
        hi = lo + rng.integers(0, 3, 8)
        tp = rng.integers(-4, 4, 8).astype(float)
        f = W @ tp
        if not tension.distribute(W, f, lo, hi, "brute_force").feasible:
            cases.append((W, f, lo, hi))
    return cases


def test_infeasible_best_effort_compiled_matches_todays_lp(model):
    """Item 1 of the best effort's move to compiled code: on random infeasible cases the
    compiled LP (one call of the kernel, no fallback) reaches the optimum of the numpy
    enumeration to 1e-9, keeps W t = f, and PolygonDistribution.into returns it without
    leaving the kernel."""
    rng = np.random.default_rng(19)
    cases = infeasible_cases(model, rng, 400)
    assert len(cases) > 450
    for W, f, lo, hi in cases:
        r = tension.distribute(W, f, lo, hi)
        s, _, _ = todays_lp(W, f, lo, hi)
        assert not r.feasible and r.status == "empty" and not r.used_fallback
        assert r.max_violation == pytest.approx(s, rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(W @ r.tensions, f, atol=1e-8 * np.abs(f).max())
        viol = max(np.max(lo - r.tensions), np.max(r.tensions - hi))
        assert viol == pytest.approx(r.max_violation, rel=1e-12, abs=1e-12)
        out = np.empty(8)
        assert tension.PolygonDistribution(lo, hi).into(W, f, out) is False
        assert out.tobytes() == r.tensions.tobytes()


def test_lp3_certifies_its_optimum():
    """The 3-variable LP kernel against brute force over every vertex of random polytopes
    (max c.x s.t. A x <= r, bounded by a box), and its infeasibility verdict."""
    rng = np.random.default_rng(2)
    verdicts = {_polygon.LP_OPTIMAL: 0, _polygon.LP_INFEASIBLE: 0}
    for trial in range(300):
        K = 12
        A = np.vstack((np.eye(3), -np.eye(3), rng.normal(size=(K - 6, 3))))
        r = np.r_[np.ones(6) * 5.0, rng.uniform(-1.0, 3.0, K - 6)]
        c = rng.normal(size=3)
        if trial % 3 == 0:
            A[6:, 2] = 0.0                  # degenerate: half the rows in one plane
        # a dual-feasible start: c is a nonnegative combination of the box rows
        basis = np.array([i if c[i] > 0 else i + 3 for i in range(3)])
        x = np.empty(3)
        status, _ = _polygon.lp3_into(A, r, c, basis, 1e-12, x)
        best = -np.inf
        for tri in combinations(range(K), 3):
            M = A[list(tri)]
            if abs(np.linalg.det(M)) < 1e-12:
                continue
            v = np.linalg.solve(M, r[list(tri)])
            if np.all(A @ v <= r + 1e-9):
                best = max(best, c @ v)
        verdicts[status] += 1
        if best == -np.inf:
            assert status == _polygon.LP_INFEASIBLE
        else:
            assert status == _polygon.LP_OPTIMAL
            assert np.all(A @ x <= r + 1e-9)
            assert c @ x == pytest.approx(best, rel=1e-9, abs=1e-9)
    assert min(verdicts.values()) > 20


def test_distribute_many_is_distribute_case_by_case(model):
    """The batched call: bitwise distribute's tensions and verdicts over feasible, infeasible
    and rare cases (a rank-deficient W, a NaN wrench), broadcast W or wrench, other methods."""
    rng = np.random.default_rng(23)
    cases = random_cases(model, rng, 300, dynamic=(3000.0, 600.0))
    W = np.array([c[0] for c in cases])
    F = np.array([c[1] for c in cases])
    W[7, 5] = W[7, 4]                                  # rank 5
    F[11, 2] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        batch = tension.distribute_many(W, F, 0.0, T_MAX)
        single = [tension.distribute(Wi, fi, 0.0, T_MAX) for Wi, fi in zip(W, F)]
    assert 50 < batch.feasible.sum() < 250
    for i, r in enumerate(single):
        assert batch.tensions[i].tobytes() == r.tensions.tobytes()
        assert batch.feasible[i] == r.feasible
        assert batch.max_violation[i] == r.max_violation
    assert not batch.feasible[7] and not batch.feasible[11]
    one_w = tension.distribute_many(W[3], F[:20], 0.0, T_MAX)
    one_f = tension.distribute_many(W[:20], F[3], 0.0, T_MAX)
    for i in range(20):
        assert one_w.tensions[i].tobytes() == tension.distribute(W[3], F[i], 0.0, T_MAX).tensions.tobytes()
        assert one_f.tensions[i].tobytes() == tension.distribute(W[i], F[3], 0.0, T_MAX).tensions.tobytes()
    brute = tension.distribute_many(W[:30], F[:30], 0.0, T_MAX, "brute_force")
    assert (brute.feasible == batch.feasible[:30]).all()
    # other m: the QP, case by case
    W9 = rng.normal(size=(5, 6, 9))
    F9 = np.einsum("kij,kj->ki", W9, rng.uniform(100.0, 900.0, (5, 9)))
    qp = tension.distribute_many(W9, F9, 0.0, 1000.0, "qp")
    assert qp.feasible.all()
    for i in range(5):
        np.testing.assert_allclose(qp.tensions[i], tension.distribute(W9[i], F9[i], 0.0, 1000.0,
                                                                      "qp").tensions)
    with pytest.raises(ValueError, match="wrenches"):
        tension.distribute_many(W[:5], F[:4], 0.0, T_MAX)
    with pytest.raises(ValueError, match=r"W: shape \(8,\)"):
        tension.distribute_many(np.ones(8), F[0], 0.0, T_MAX)
    with pytest.raises(ValueError, match="t_min <= t_max"):
        tension.distribute_many(W[:5], F[:5], 6000.0, T_MAX)


# --- degenerate polygons -------------------------------------------------------------------------

@pytest.fixture
def feasible_case(model):
    pose = np.array([1.0, 0.5, 1.2, 0.1, -0.05, 0.1])
    W = wrench_matrix(model, pose)
    f = static_wrench(model, pose, 150.0)
    r = tension.distribute(W, f, 0.0, T_MAX)
    tp, N = tension.particular_and_null_space(W, f)
    vertex_t = tp + r.vertices @ N.T                # (k, m) tensions at the polygon's vertices
    return W, f, r, vertex_t


def test_polygon_reduced_to_a_segment(feasible_case):
    W, f, r, vertex_t = feasible_case
    k = 2
    tau = r.tensions[k]                              # the line t_k = tau crosses the polygon
    t_min = np.zeros(8)
    t_max = np.full(8, T_MAX)
    t_min[k] = t_max[k] = tau
    # the expected midpoint, independently: the chord of the other strips along t_k = tau
    tp, N = tension.particular_and_null_space(W, f)
    n_k = N[k]
    lam0 = n_k * (tau - tp[k]) / (n_k @ n_k)
    d = np.array([-n_k[1], n_k[0]])
    a = N @ d
    base = tp + N @ lam0
    lo_s, hi_s = -np.inf, np.inf
    for i in range(8):
        if abs(a[i]) > 1e-12:
            s1, s2 = sorted(((0.0 - base[i]) / a[i], (T_MAX - base[i]) / a[i]))
            lo_s, hi_s = max(lo_s, s1), min(hi_s, s2)
    expected = base + a * (lo_s + hi_s) / 2
    for method in ("polygon", "brute_force"):
        s = tension.distribute(W, f, t_min, t_max, method)
        assert s.feasible, method
        np.testing.assert_allclose(s.tensions, expected, atol=1e-6)
    # a strip of tiny positive width gives the same answer
    t_max[k] = tau + 1e-9
    thin = tension.distribute(W, f, t_min, t_max)
    assert thin.feasible
    np.testing.assert_allclose(thin.tensions, expected, atol=1e-5)
    assert tension.distribute(W, f, t_min, t_max, "qp").feasible


def test_polygon_reduced_to_a_point(feasible_case):
    W, f, r, vertex_t = feasible_case
    tested = 0
    for k in range(8):
        low2 = np.sort(vertex_t[:, k])[:2]
        if not (low2[0] > 1.0 and low2[1] - low2[0] > 1.0):
            continue                                # t_k's minimum is not at a single vertex
        tested += 1
        i = int(np.argmin(vertex_t[:, k]))
        t_max = np.full(8, T_MAX)
        t_max[k] = vertex_t[i, k]                   # only that vertex stays admissible
        for method in ("polygon", "brute_force"):
            p = tension.distribute(W, f, 0.0, t_max, method)
            assert p.feasible, method
            np.testing.assert_allclose(p.tensions, vertex_t[i], atol=1e-4)
        t_max[k] -= 1e-3                            # just below: empty
        for method in tension.METHODS:
            e = tension.distribute(W, f, 0.0, t_max, method)
            assert not e.feasible and e.status == "empty", method
            assert 0.0 < e.max_violation < 1e-3
        t_max[k] += 2e-3                            # just above: a tiny triangle
        for method in tension.METHODS:
            p = tension.distribute(W, f, 0.0, t_max, method)
            assert p.feasible, method
            np.testing.assert_allclose(p.tensions, vertex_t[i], atol=0.05)
    assert tested >= 2


def test_vertex_exactly_on_a_bound(feasible_case):
    """A bound line through a vertex: touching (the polygon unchanged) or cutting."""
    W, f, r, vertex_t = feasible_case
    for k in range(8):
        i = int(np.argmax(vertex_t[:, k]))
        t_max = np.full(8, T_MAX)
        t_max[k] = vertex_t[i, k]                   # touches the polygon at vertex i only
        p = tension.distribute(W, f, 0.0, t_max)
        assert p.feasible and not p.used_fallback
        np.testing.assert_allclose(p.tensions, r.tensions, atol=1e-6)
        for j in range(len(vertex_t)):              # lines through each vertex, cutting or not
            t_max[k] = vertex_t[j, k]
            p = tension.distribute(W, f, 0.0, t_max)
            b = tension.distribute(W, f, 0.0, t_max, "brute_force")
            assert p.feasible and b.feasible and not p.used_fallback
            np.testing.assert_allclose(p.tensions, b.tensions, atol=1e-6)
            t_min = np.zeros(8)
            t_min[k] = vertex_t[j, k]
            p = tension.distribute(W, f, t_min, T_MAX)
            b = tension.distribute(W, f, t_min, T_MAX, "brute_force")
            assert p.feasible and b.feasible
            np.testing.assert_allclose(p.tensions, b.tensions, atol=1e-6)


def synthetic_w(N, rng):
    """A 6 x 8 wrench matrix of rank 6 whose kernel is spanned by the columns of N."""
    P = np.eye(8) - N @ np.linalg.pinv(N)
    return rng.normal(size=(6, 8)) @ P


@pytest.mark.parametrize("kind", ["parallel", "antiparallel", "coincident", "zero_row"])
def test_parallel_constraint_lines(kind):
    rng = np.random.default_rng(11)
    N = rng.normal(size=(8, 2))
    if kind == "parallel":
        N[5] = 2.5 * N[2]
    elif kind == "antiparallel":
        N[5] = -0.7 * N[2]
        N[6] = 3.0 * N[1]
    elif kind == "coincident":
        N[5] = N[2]
        N[4] = N[2]
    else:
        N[3] = 0.0                                   # t_3 is fixed by the wrench alone
    W = synthetic_w(N, rng)
    agree = {True: 0, False: 0}
    for trial in range(60):
        t0 = rng.uniform(200.0, 1500.0, 8)
        f = W @ t0
        t_min = np.zeros(8)
        t_max = np.full(8, 2000.0)
        if trial % 3 == 1:                           # tight bounds around t0: some infeasible
            t_min = t0 - rng.uniform(-50.0, 300.0, 8)
            t_max = t0 + rng.uniform(-50.0, 300.0, 8)
            t_max = np.maximum(t_max, t_min)
        if trial % 3 == 2 and kind == "coincident":  # equal bounds too: identical strips
            t_min[[2, 4, 5]] = t_min[2]
            t_max[[2, 4, 5]] = t_max[2]
        p = tension.distribute(W, f, t_min, t_max)
        b = tension.distribute(W, f, t_min, t_max, "brute_force")
        q = tension.distribute(W, f, t_min, t_max, "qp")
        assert p.feasible == b.feasible == q.feasible
        assert not p.used_fallback
        agree[p.feasible] += 1
        if p.feasible:
            assert_admissible(W, f, p, t_min, t_max)
            np.testing.assert_allclose(p.tensions, b.tensions, atol=1e-6)
        else:
            assert np.all(np.isfinite(p.tensions))
            assert p.max_violation == pytest.approx(b.max_violation, rel=1e-9, abs=1e-9)
    assert agree[True] > 10 and agree[False] > 5


def test_rank_deficient_w_gives_a_flagged_answer(model):
    W = wrench_matrix(model, np.array([0.0, 0.0, 2.0, 0, 0, 0]))
    W[5] = W[4]                                      # rank 5
    f = static_wrench(model, np.zeros(6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for method in ("polygon", "brute_force"):
            r = tension.distribute(W, f, 0.0, T_MAX, method)
            assert not r.feasible and r.status == "rank_deficient"
            assert np.all(np.isfinite(r.tensions))


# --- the QP baseline ---------------------------------------------------------------------------

def feasibility_margin_verdict(W, f, delta):
    """The polygon's verdict with the bounds shrunk and widened by delta: (inner, outer)."""
    inner = tension.distribute(W, f, delta, T_MAX - delta).feasible
    outer = tension.distribute(W, f, -delta, T_MAX + delta).feasible
    return inner, outer


def test_qp_agrees_with_polygon_on_feasibility(model):
    rng = np.random.default_rng(5)
    counts = {True: 0, False: 0}
    # large dynamic parts make a mix of feasible and infeasible wrenches
    for W, f in random_cases(model, rng, 150, dynamic=(2500.0, 600.0)):
        inner, outer = feasibility_margin_verdict(W, f, 0.01)
        if inner != outer:
            continue                                 # within 0.01 N of the boundary
        verdicts = {m: tension.distribute(W, f, 0.0, T_MAX, m).feasible for m in tension.METHODS}
        assert verdicts["qp"] == verdicts["polygon"] == verdicts["brute_force"] == inner
        counts[inner] += 1
    assert counts[True] > 20 and counts[False] > 20


def test_qp_agrees_near_the_boundary_of_feasibility(model):
    """Payload masses 0.1 % either side of the heaviest admissible one."""
    rng = np.random.default_rng(9)
    for _ in range(8):
        pose = rng.uniform(-HIGH + np.array([0, 0, 4.0, 0, 0, 0]), HIGH)
        W = wrench_matrix(model, pose)
        lo, hi = 0.0, 20000.0                         # bisection on the polygon's verdict
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if tension.distribute(W, static_wrench(model, pose, mid), 0.0, T_MAX).feasible:
                lo = mid
            else:
                hi = mid
        for mass, expected in ((lo * 0.999, True), (lo * 1.001, False)):
            f = static_wrench(model, pose, mass)
            for method in tension.METHODS:
                r = tension.distribute(W, f, 0.0, T_MAX, method)
                assert r.feasible is expected, (method, mass)


def test_qp_solution_is_admissible_and_optimal(model):
    rng = np.random.default_rng(4)
    qp = tension_qp.QpTensionDistribution(8)
    for W, f in random_cases(model, rng, 20):
        r = qp.solve(W, f, 0.0, T_MAX)
        assert r.feasible and r.method == "qp" and r.iterations > 0
        assert np.all(r.tensions >= -1e-6) and np.all(r.tensions <= T_MAX + 1e-6)
        np.testing.assert_allclose(W @ r.tensions, f, atol=1e-6 * np.abs(f).max())
        # no admissible point of the polygon is closer to t_mid = 2500
        p = tension.distribute(W, f, 0.0, T_MAX)
        cost = np.sum((r.tensions - 2500.0) ** 2)
        assert cost <= np.sum((p.tensions - 2500.0) ** 2) + 1e-3


def test_qp_osqp_solver_and_general_m(model):
    W8 = wrench_matrix(model, np.array([0.3, 0.2, 1.8, 0.0, 0.05, 0.0]))
    f = static_wrench(model, np.zeros(6), 50.0)
    a = tension_qp.QpTensionDistribution(8, solver="osqp").solve(W8, f, 0.0, T_MAX)
    b = tension_qp.QpTensionDistribution(8).solve(W8, f, 0.0, T_MAX)
    assert a.feasible and b.feasible
    np.testing.assert_allclose(a.tensions, b.tensions, atol=0.05)
    W10 = np.c_[W8, W8[:, :2]]                       # 10 cables: two doubled
    r = tension.distribute(W10, f, 0.0, T_MAX, "qp")
    assert r.feasible and r.tensions.shape == (10,)
    np.testing.assert_allclose(W10 @ r.tensions, f, atol=1e-6 * np.abs(f).max())
    with pytest.raises(ValueError, match="n \\+ 2"):
        tension.distribute(W10, f, 0.0, T_MAX, "polygon")


# --- input checks --------------------------------------------------------------------------------

def test_bad_inputs_raise(model):
    W = wrench_matrix(model, np.array([0.0, 0.0, 2.0, 0, 0, 0]))
    f = static_wrench(model, np.zeros(6))
    with pytest.raises(ValueError, match="method"):
        tension.distribute(W, f, 0.0, T_MAX, "simplex")
    with pytest.raises(ValueError, match="t_max"):
        tension.distribute(W, f, 0.0, np.full(7, T_MAX))
    with pytest.raises(ValueError, match="finite"):
        tension.distribute(W, f, 0.0, np.inf)
    with pytest.raises(ValueError, match="t_min <= t_max"):
        tension.distribute(W, f, 6000.0, T_MAX)
    with pytest.raises(ValueError, match="wrench"):
        tension.distribute(W, f[:5], 0.0, T_MAX)
    with pytest.raises(ValueError, match="free_cables"):
        tension.distribute(W, f, 0.0, T_MAX, free_cables=(3, 3))


# --- PolygonDistribution: the control loop's entry point --------------------------------------

def assert_into_is_distribute(td, W, f, t_min, t_max, **kw):
    """td.into gives bitwise the tensions and the verdict of distribute; returns the verdict."""
    r = tension.distribute(W, f, t_min, t_max, "polygon", **kw)
    out = np.full(W.shape[1], -123.0)               # garbage: every entry must be written
    feasible = td.into(W, f, out)
    assert feasible is r.feasible
    assert out.tobytes() == r.tensions.tobytes()
    whole = td.result(W, f)
    assert (whole.status, whole.iterations, whole.used_fallback) == \
        (r.status, r.iterations, r.used_fallback)
    assert whole.tensions.tobytes() == r.tensions.tobytes()
    return feasible


def degenerate_bounds(W, f, rng):
    """Bounds that make the polygon of (W, f) a segment, a thin strip, a point, or put a
    bound line through a vertex (or just past it)."""
    r = tension.distribute(W, f, 0.0, T_MAX)
    if not r.feasible:
        return []
    tp, N = tension.particular_and_null_space(W, f)
    vt = tp + r.vertices @ N.T
    k = int(rng.integers(8))
    out = []
    tau = rng.uniform(vt[:, k].min(), vt[:, k].max())
    t_min, t_max = np.zeros(8), np.full(8, T_MAX)
    t_min[k] = t_max[k] = tau                       # a segment
    out.append((t_min.copy(), t_max.copy()))
    t_max[k] = tau + 10.0 ** rng.uniform(-12, -6)   # a thin strip
    out.append((t_min.copy(), t_max.copy()))
    i = int(np.argmin(vt[:, k]))
    for shift in (0.0, 1e-9, 1e-3, -1e-3):          # a point, a tiny triangle, empty
        t_max = np.full(8, T_MAX)
        t_max[k] = vt[i, k] + shift
        out.append((0.0, t_max))
    j = int(rng.integers(len(vt)))
    t_max = np.full(8, T_MAX)
    t_max[k] = vt[j, k]                             # a line through a vertex
    out.append((0.0, t_max))
    # (a vertex at t_k = 0 may lie 1e-14 below it: PolygonDistribution requires t_min <= t_max)
    return [(lo, hi) for lo, hi in out if np.all(lo <= hi)]


def test_polygon_distribution_into_is_distribute_bitwise(model):
    rng = np.random.default_rng(17)
    verdicts = {True: 0, False: 0}
    td = tension.PolygonDistribution(model.tension_min, model.tension_max)
    free = tension.PolygonDistribution(0.0, T_MAX, free_cables=(1, 4))
    for W, f in random_cases(model, rng, 300) + random_cases(model, rng, 300, (2500.0, 600.0)):
        verdicts[assert_into_is_distribute(td, W, f, model.tension_min, model.tension_max)] += 1
        assert_into_is_distribute(free, W, f, 0.0, T_MAX, free_cables=(1, 4))
        for t_min, t_max in degenerate_bounds(W, f, rng):
            feasible = assert_into_is_distribute(tension.PolygonDistribution(t_min, t_max),
                                                 W, f, t_min, t_max)
            verdicts[feasible] += 1
    tol = tension.PolygonDistribution(0.0, T_MAX, tolerance=1e-3)
    for W, f in random_cases(model, rng, 50):
        assert_into_is_distribute(tol, W, f, 0.0, T_MAX, tolerance=1e-3)
    assert verdicts[True] > 1500 and verdicts[False] > 300


@pytest.mark.parametrize("kind", ["parallel", "coincident", "zero_row"])
def test_polygon_distribution_on_parallel_lines_and_zero_rows(kind):
    rng = np.random.default_rng(23)
    N = rng.normal(size=(8, 2))
    if kind == "parallel":
        N[5] = -0.7 * N[2]
    elif kind == "coincident":
        N[5] = N[4] = N[2]
    else:
        N[3] = 0.0
    W = synthetic_w(N, rng)
    verdicts = {True: 0, False: 0}
    for _ in range(100):
        t0 = rng.uniform(200.0, 1500.0, 8)
        f = W @ t0
        t_min = t0 - rng.uniform(-50.0, 300.0, 8)
        t_max = np.maximum(t0 + rng.uniform(-50.0, 300.0, 8), t_min)
        a, b = (int(c) for c in rng.choice(8, 2, replace=False))
        td = tension.PolygonDistribution(t_min, t_max, free_cables=(a, b))
        verdicts[assert_into_is_distribute(td, W, f, t_min, t_max, free_cables=(a, b))] += 1
    assert verdicts[True] > 10 and verdicts[False] > 10


def test_polygon_distribution_rare_outcomes(model):
    """Non-finite input gives NaN tensions and False; a rank-deficient W and a singular W1
    (the SVD basis) are distribute's answers; the instance stays usable after each."""
    pose = np.array([0.5, -0.3, 1.8, 0.05, -0.02, 0.1])
    W = wrench_matrix(model, pose)
    f = static_wrench(model, pose)
    td = tension.PolygonDistribution(0.0, T_MAX)
    out = np.empty(8)
    for bad in (np.nan, np.inf, -np.inf):
        Wn = W.copy()
        Wn[2, 5] = bad
        assert td.into(Wn, f, out) is False and np.isnan(out).all()
        fn = f.copy()
        fn[4] = bad
        assert td.into(W, fn, out) is False and np.isnan(out).all()
        assert td.into(W, f, out) is True and np.isfinite(out).all()
    assert td.into(W * 1e299, f, out) is \
        tension.distribute(W * 1e299, f, 0.0, T_MAX).feasible       # finite, if absurd
    rank5 = W.copy()
    rank5[5] = rank5[4]
    singular_w1 = W.copy()
    singular_w1[:, 0] = 0.0                         # W1 singular: the SVD basis answers
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert not assert_into_is_distribute(td, rank5, f, 0.0, T_MAX)
        assert tension.distribute(rank5, f, 0.0, T_MAX).status == "rank_deficient"
    assert_into_is_distribute(td, singular_w1, f, 0.0, T_MAX)
    push = np.array([0.0, 0.0, -5000.0, 0.0, 0.0, 0.0])
    assert not assert_into_is_distribute(td, W, push, 0.0, T_MAX)
    assert np.isfinite(out).all()


def test_polygon_distribution_sizes_scalar_bounds_at_first_call(model):
    W = wrench_matrix(model, np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0]))
    f = static_wrench(model, np.zeros(6))
    out = np.empty(8)
    assert tension.PolygonDistribution(0, 5000).into(W, f, out)
    np.testing.assert_allclose(out, STATIC_CENTROID, atol=0.05)
    with pytest.raises(ValueError, match="m = n \\+ 2"):
        tension.PolygonDistribution(0.0, T_MAX).into(W[:, :7], f, out[:7])
    with pytest.raises(ValueError, match="8 cables given; 7"):
        tension.PolygonDistribution(0.0, np.full(7, T_MAX)).into(W, f, out)
    with pytest.raises(ValueError, match="out"):
        tension.PolygonDistribution(0.0, T_MAX).into(W, f, np.empty(7))
    with pytest.raises(ValueError, match="free_cables"):
        tension.PolygonDistribution(0.0, T_MAX, free_cables=(2, 8)).into(W, f, out)


@pytest.mark.parametrize("kwargs, match", [
    (dict(t_min=np.zeros(8), t_max=np.full(7, T_MAX)), "t_min/t_max: 8 and 7 cables"),
    (dict(t_min=np.zeros(8), t_max=np.full((2, 8), T_MAX)), "t_max: shape \\(2, 8\\)"),
    (dict(t_min=0.0, t_max=np.inf), "t_max: .*finite"),
    (dict(t_min=np.r_[0.0, np.nan, np.zeros(6)], t_max=T_MAX), "t_min: .*finite"),
    (dict(t_min="low", t_max=T_MAX), "t_min: 'low' given"),
    (dict(t_min=[0.0, 0.0], t_max=T_MAX), "t_min: 2 cables"),
    (dict(t_min=6000.0, t_max=T_MAX), "6000.0 and 5000.0 given \\(cable 0\\); t_min <= t_max"),
    (dict(t_min=0.0, t_max=T_MAX, free_cables=(3, 3)), "free_cables: \\(3, 3\\) given"),
    (dict(t_min=np.zeros(8), t_max=T_MAX, free_cables=(0, 8)), "free_cables: .*\\[0, 8\\)"),
    (dict(t_min=0.0, t_max=T_MAX, free_cables=(1.5, 2)), "free_cables: \\(1.5, 2\\) given"),
    (dict(t_min=0.0, t_max=T_MAX, free_cables=3), "free_cables: 3 given"),
    (dict(t_min=0.0, t_max=T_MAX, tolerance=-1e-6), "tolerance: -1e-06 given"),
    (dict(t_min=0.0, t_max=T_MAX, tolerance=float("nan")), "tolerance: nan given"),
    (dict(t_min=0.0, t_max=T_MAX, tolerance="1e-6"), "tolerance: '1e-6' given"),
])
def test_polygon_distribution_rejects_bad_arguments(kwargs, match):
    t_min, t_max = kwargs.pop("t_min"), kwargs.pop("t_max")
    with pytest.raises(ValueError, match=match):
        tension.PolygonDistribution(t_min, t_max, **kwargs)


# --- the compiled polygon ----------------------------------------------------------------------

@pytest.mark.skipif(sys.version_info[:2] != (3, 11), reason="ports CPython 3.11's math.hypot")
def test_segment_midpoint_hypot_is_python_s():
    """The segment centroid's edge lengths: the port of math.hypot gives its very bits."""
    rng = np.random.default_rng(29)
    x = rng.normal(size=4000) * 10.0 ** rng.uniform(-300, 300, 4000)
    y = np.r_[x[:1000] * (1 + 1e-9 * rng.normal(size=1000)), rng.normal(size=3000) * 1e-310]
    for a, b in zip(x.tolist(), y.tolist()):
        assert _polygon._hypot(a, b) == math.hypot(a, b)
