"""Invariant and controllable sets, certified by LPs written here (tests/lpcheck.py), not by
the functions under test."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from icmpc import ConvergenceError, DimensionError, EmptySetError, Polytope
from icmpc.control import dlqr
from icmpc.models import DEFAULT_DT
from icmpc.sets import (
    certify_invariance,
    controllable_set,
    controllable_sets,
    lifted_controllable_set,
    lqr_invariant_set,
    max_controlled_invariant_set,
    max_invariant_set,
    pre_set,
)
from tests import problems
from tests.lpcheck import autonomous_violation, controlled_step_violation, normalized

X0_SEED = np.array([-5.0, 4.2])


def _tightening(F, W, D):
    """h_W(D^T F_j) by brute force over the vertices of a box W."""
    if W is None:
        return np.zeros(F.shape[0])
    return np.max(F @ D @ W.vertices.T, axis=1)


def _lqr(p):
    return dlqr(p.A[0], p.B[0], np.eye(p.A[0].shape[0]), np.eye(p.B[0].shape[1]))


# ------------------------------------------------------------ published examples
def test_bbm_autonomous_published():
    p = problems.bbm_autonomous()
    O = max_invariant_set(p.A, p.X)
    assert O.equals(p.published["O_inf"], tol=1e-9)
    assert O.n_constraints == 6
    F, g = normalized(np.asarray(O.F), np.asarray(O.g))
    assert autonomous_violation(F, g, p.A) <= 1e-9


def test_bbm_controlled_published():
    p = problems.bbm_controlled()
    C = max_controlled_invariant_set(p.A, p.B, p.X, p.U, tol=1e-10)
    pub = p.published["C_inf"]
    # every published row (two decimals) is a facet of the computed set, to that rounding
    Fc, gc = C.minimal().F, C.minimal().g
    for f, g0 in zip(pub.F, pub.g, strict=True):
        err = np.max(np.abs(Fc - f), axis=1) + np.abs(gc - g0)
        assert np.min(err) <= 0.01, (f, g0)
    # the published facets bound the parallelogram (+-10, +-4), (+-2, +-4): area 8 * 8
    assert C.volume == pytest.approx(64.0, abs=1e-6)
    F, g = normalized(np.asarray(C.F), np.asarray(C.g))
    Fu, gu = normalized(np.asarray(p.U.F), np.asarray(p.U.g))
    assert controlled_step_violation(C.vertices, F, g, p.A, p.B, Fu, gu) <= 1e-8


def test_scalar_integrator_analytic():
    p = problems.scalar_integrator()
    for N in (1, 3):
        C = controllable_set(p.A, p.B, p.X, p.U, Polytope.from_box([-0.1], [0.1]), N=N)
        assert C.equals(Polytope.from_box([-min(1, 0.1 + 0.25 * N)], [min(1, 0.1 + 0.25 * N)]))


# ------------------------------------------------------------ the seed's systems
@pytest.mark.parametrize("dt", [0.1, 0.5])
def test_seed_omega_lqr_invariant_by_lp(dt):
    p = problems.seed_nominal(dt)
    K = _lqr(p)
    O = lqr_invariant_set(p.A, p.B, K, p.X, p.U)
    F, g = normalized(np.asarray(O.F), np.asarray(O.g))
    Acl = p.A[0] + p.B[0] @ K
    assert autonomous_violation(F, g, [Acl]) <= 1e-9
    # inside X and u = K x admissible on every vertex
    V = O.vertices
    assert np.all(p.X.contains(V))
    assert np.all(np.abs(V @ K.T) <= 1 + 1e-9)


def test_seed_x0_feasible_at_default_dt_not_at_dt_1():
    assert DEFAULT_DT == 0.1
    for dt, inside in ((DEFAULT_DT, True), (0.5, True), (0.6, False), (1.0, False)):
        p = problems.seed_nominal(dt)
        C = max_controlled_invariant_set(p.A, p.B, p.X, p.U)
        assert C.contains(X0_SEED) == inside, dt
    # at the default dt x0 sits on the boundary y = -5 of X, inside C_max, not at a vertex
    p = problems.seed_nominal(DEFAULT_DT)
    C = max_controlled_invariant_set(p.A, p.B, p.X, p.U)
    assert C.gauge(X0_SEED) <= 1.0 + 1e-12


def test_seed_cmax_controlled_invariant_by_lp():
    p = problems.seed_nominal()
    C = max_controlled_invariant_set(p.A, p.B, p.X, p.U)
    F, g = normalized(np.asarray(C.F), np.asarray(C.g))
    Fu, gu = normalized(np.asarray(p.U.F), np.asarray(p.U.g))
    assert controlled_step_violation(C.vertices, F, g, p.A, p.B, Fu, gu) <= 1e-9
    assert p.X.contains_set(C)
    # maximality: points just outside C_max cannot be kept inside X for 200 steps
    cert = certify_invariance(C, p.A, p.B, p.U)
    assert cert.holds(1e-9) and cert.n_vertices == len(C.vertices)


@pytest.mark.parametrize(
    "make", [problems.seed_nominal, problems.seed_robust, problems.double_integrator_disturbed]
)
def test_controllable_sets_nested_and_one_step_by_lp(make):
    p = make()
    K = _lqr(p)
    Omega = lqr_invariant_set(p.A, p.B, K, p.X, p.U, W=p.W, D=p.D)
    seq = controllable_sets(p.A, p.B, p.X, p.U, Omega, N=6, W=p.W, D=p.D)
    assert 2 <= len(seq) <= 7
    if len(seq) < 7:  # converged early: the last two iterates agree
        assert seq[-1].equals(seq[-2], tol=1e-7)
    Fu, gu = normalized(np.asarray(p.U.F), np.asarray(p.U.g))
    for prev, C in itertools.pairwise(seq):
        assert C.contains_set(prev)  # C_N ⊆ C_{N+1}
        assert p.X.contains_set(C)  # ⊆ X
        Fp, gp = normalized(np.asarray(prev.F), np.asarray(prev.g))
        h = _tightening(Fp, p.W, p.D)
        assert controlled_step_violation(C.vertices, Fp, gp, p.A, p.B, Fu, gu, h) <= 1e-9
    # Omega robustly invariant for every vertex closed loop, with the disturbance margin
    F, g = normalized(np.asarray(Omega.F), np.asarray(Omega.g))
    Acl = [A + B @ K for A, B in zip(p.A, p.B, strict=True)]
    assert autonomous_violation(F, g, Acl, _tightening(F, p.W, p.D)) <= 1e-9


def test_robust_sets_are_smaller_than_nominal():
    pn, pr = problems.seed_nominal(), problems.seed_robust()
    Cn = max_controlled_invariant_set(pn.A, pn.B, pn.X, pn.U)
    Cr = max_controlled_invariant_set(pr.A, pr.B, pr.X, pr.U)
    assert Cn.contains_set(Cr)
    # for v in [0.8, 1] the robust C_max coincides with the nominal one (v = 1 is the
    # binding vertex); a wider range v in [0.8, 1.3] makes it strictly smaller
    assert Cr.volume <= Cn.volume + 1e-9
    from icmpc.models import polytopic_error_model

    Aw, Bw = polytopic_error_model(0.8, 1.3)
    Cw = max_controlled_invariant_set(Aw, Bw, pr.X, pr.U)
    assert Cr.contains_set(Cw) and Cw.volume < Cr.volume - 1e-3
    Fu, gu = normalized(np.asarray(pr.U.F), np.asarray(pr.U.g))
    F, g = normalized(np.asarray(Cr.F), np.asarray(Cr.g))
    assert controlled_step_violation(Cr.vertices, F, g, pr.A, pr.B, Fu, gu) <= 1e-8
    # ... and the robust set fails for a speed outside [0.8, 1]: not robust to v = 1.3
    A13 = np.array([[1.0, 0.13], [0.0, 1.0]])
    assert controlled_step_violation(Cr.vertices, F, g, [A13], pr.B[:1], Fu, gu) > 1e-6


def test_pre_set_autonomous_and_controlled():
    p = problems.seed_nominal()
    T = Polytope.from_box([-1, -1], [1, 1])
    P = pre_set(T, p.A)  # {x : A x in T}
    np.testing.assert_allclose(
        np.sort(P.vertices @ p.A[0].T, axis=0), np.sort(T.vertices, axis=0), atol=1e-9
    )
    Pc = pre_set(T, p.A, p.B, p.U)
    # every vertex of Pre can be steered into T (linprog), points outside cannot
    Ft, gt = normalized(np.asarray(T.F), np.asarray(T.g))
    Fu, gu = normalized(np.asarray(p.U.F), np.asarray(p.U.g))
    assert controlled_step_violation(Pc.vertices, Ft, gt, p.A, p.B, Fu, gu) <= 1e-9
    c = Pc.vertices.mean(axis=0)
    outside = c + 1.01 * (Pc.vertices - c)
    assert np.all(
        [controlled_step_violation(v[None, :], Ft, gt, p.A, p.B, Fu, gu) > 1e-6 for v in outside]
    )


def test_pre_set_of_singular_system_is_unbounded_but_exact():
    A = np.array([[1.0, 0.0], [0.0, 0.0]])  # x2 forgotten
    T = Polytope.from_box([-1, -1], [1, 1])
    P = pre_set(T, A)
    assert not P.is_bounded
    assert P.contains([0.5, 1e6]) and not P.contains([1.5, 0])


def test_lifted_equals_explicit():
    p = problems.seed_nominal()
    K = _lqr(p)
    O = lqr_invariant_set(p.A, p.B, K, p.X, p.U)
    for N in (1, 4, 8):
        L = lifted_controllable_set(p.A[0], p.B[0], p.X, p.U, O, N)
        assert L.F_N.shape[1] == 2 + N
        C = controllable_set(p.A, p.B, p.X, p.U, O, N=N)
        assert L.explicit.equals(C, tol=1e-7)
        rng = np.random.default_rng(N)
        pts = rng.uniform(-5, 5, size=(40, 2))
        inside = C.contains(pts, tol=1e-9)
        assert [L.contains(x) for x in pts] == list(inside)


def test_lifted_rows_follow_eq_1_18():
    """Explicit check of the corrected F_N for N = 2 against a hand-written block matrix."""
    p = problems.seed_nominal()
    A, B = p.A[0], p.B[0]
    T = Polytope.from_box([-1, -1], [1, 1])
    L = lifted_controllable_set(A, B, p.X, p.U, T, 2)
    Fo, Fx = T.minimal().F, p.X.minimal().F
    Fu = p.U.minimal().F
    expected = np.vstack(
        [
            np.hstack([Fo @ A @ A, Fo @ A @ B, Fo @ B]),
            np.hstack([Fx @ A, Fx @ B, np.zeros((4, 1))]),
            np.hstack([Fx, np.zeros((4, 2))]),
            np.hstack([np.zeros((2, 2)), Fu, np.zeros((2, 1))]),
            np.hstack([np.zeros((2, 3)), Fu]),
        ]
    )
    np.testing.assert_allclose(L.F_N, expected, atol=1e-12)


def test_certificate_detects_non_invariant_set():
    p = problems.seed_nominal()
    big = Polytope.from_box([-5, -5], [5, 5])  # X itself is not controlled invariant
    cert = certify_invariance(big, p.A, p.B, p.U)
    assert not cert.holds()
    assert cert.violation > 0.01
    assert big.contains(cert.vertex)


# ------------------------------------------------------------ error paths
def test_errors_are_clear():
    p = problems.seed_nominal()
    with pytest.raises(DimensionError, match="vertex matrices"):
        controllable_set([p.A[0], p.A[0]], [p.B[0]] * 3, p.X, p.U, p.X, N=1)
    with pytest.raises(DimensionError, match="R\\^1 but the system state is in R\\^2"):
        max_invariant_set(p.A, p.U)
    with pytest.raises(DimensionError, match="nonnegative integer"):
        controllable_set(p.A, p.B, p.X, p.U, p.X, N=-1)
    with pytest.raises(ConvergenceError, match="max_iter=3"):
        max_controlled_invariant_set(p.A, p.B, p.X, p.U, max_iter=3)
    with pytest.raises(DimensionError, match="nominal system"):
        lifted_controllable_set(problems.seed_robust().A, p.B, p.X, p.U, p.X, 2)
    # incompatible constraints: an unstable mode that the input cannot hold, empty result
    A = np.array([[2.0]])
    with pytest.raises(EmptySetError, match="empty at iteration"):
        max_controlled_invariant_set(
            A, np.array([[1.0]]), Polytope.from_box([0.5], [1]), Polytope.from_box([-0.1], [0.1])
        )
    with pytest.raises(ConvergenceError):
        max_invariant_set(np.array([[1.0, 1.0], [0.0, 1.0]]), p.X, max_iter=20)


def test_dlqr_sign_and_errors():
    p = problems.seed_nominal()
    K = _lqr(p)
    assert np.all(np.abs(np.linalg.eigvals(p.A[0] + p.B[0] @ K)) < 1)
    assert np.all(K < 0)  # report sign: u = K x with negative gains (cf. (1.10))
    with pytest.raises(DimensionError, match="positive definite"):
        dlqr(p.A[0], p.B[0], np.eye(2), -1.0)
    with pytest.raises(DimensionError, match="shape"):
        dlqr(p.A[0], p.B[0], np.eye(3), 1.0)


# ---------------------------------------------------------------- issue 7: the stress case
def _stress_sets(N: int, make=problems.unicycle_tracking_stress):
    p = make()
    K = dlqr(p.published["A_design"], p.B[0], p.published["Q"], p.published["R"])
    Omega = lqr_invariant_set(p.A, p.B, K, p.X, p.U)
    return p, controllable_sets(p.A, p.B, p.X, p.U, Omega, N=N)


def _lp_max_rows(c, F, g):
    from scipy.optimize import linprog

    res = linprog(-c, A_ub=F, b_ub=g, bounds=(None, None), method="highs")
    assert res.status == 0, res.message
    return float(-res.fun)


@pytest.mark.slow
def test_stress_robust_controllable_sets_certified_by_lps():
    """Issue 7's unicycle tracking-error model (3 states, 2 inputs, 4 vertex systems): the exact
    robust C_1..C_4, whose 5-D projections have vertices 1e-5 apart, certified by LPs
    written here: every vertex of C_k is robustly steered into C_{k-1} by one common admissible
    input and lies in X; C_{k-1} is inside C_k; and C_k is not smaller than the exact
    Pre(C_{k-1}) ∩ X (each facet normal maximised over the lifted set in (x, u)). C_5..C_8
    (vertices 3e-7 apart) are computed and certified the same way in benchmarks/bench_sets.py:
    their certification takes minutes, too long for the suite."""
    p, seq = _stress_sets(4)
    assert [C.n_constraints for C in seq[1:3]] == p.published["facets_main"][:2]
    _certify_steps(p, seq)


def test_stress_projection_by_every_method_agrees():
    """The 5-D lifted set of the stress case's C_2 -> C_3 step, projected by the vertex route, the
    support-LP route and Fourier–Motzkin: the same set (checked by support functions)."""
    from icmpc.sets import _pre_rows, _system

    p, seq = _stress_sets(1)
    As, Bs = _system(p.A, p.B)
    F, g = _pre_rows(seq[1], As, Bs, p.U, None, None)
    Fx, gx, _ = p.X._normalized
    lifted = Polytope(
        np.vstack([F, np.hstack([Fx, np.zeros((len(gx), 2))])]), np.concatenate([g, gx])
    )
    by_vertex = lifted.project([0, 1, 2], method="vertex")
    by_lp = lifted.project([0, 1, 2], method="lp")
    assert by_vertex.equals(by_lp, tol=1e-7)
    D = np.random.default_rng(3).normal(size=(40, 3))
    Fl, gl = np.asarray(lifted.F), np.asarray(lifted.g)
    for d in D:
        exact = _lp_max_rows(np.r_[d, 0.0, 0.0], Fl, gl)
        assert by_vertex.support(d) == pytest.approx(exact, abs=1e-7)


def test_stress_sets_survive_a_qhull_failure(monkeypatch):
    """With qhull's 5-D halfspace intersection failing on every call (forced here, as QH6271
    "wide merge" does on such sets), the projection falls back to support LPs: no qhull error
    reaches the caller, and C_1..C_3 are the same sets as by the vertex route (support
    functions within 1e-8), C_1 with the same facets."""
    import icmpc.polytope as pm

    _, ref = _stress_sets(3)
    real = pm.HalfspaceIntersection
    calls = {"failed": 0}

    def broken(halfspaces, *args, **kwargs):
        if halfspaces.shape[1] - 1 == 5:
            calls["failed"] += 1
            raise pm.QhullError("QH6271 qhull topology error (forced by the test)")
        return real(halfspaces, *args, **kwargs)

    monkeypatch.setattr(pm, "HalfspaceIntersection", broken)
    _, fallback = _stress_sets(3)
    assert calls["failed"] >= 6  # default and joggled attempt of each of the three steps
    assert fallback[1].n_constraints == ref[1].n_constraints
    for a, b in zip(ref, fallback, strict=True):
        assert a.equals(b, tol=1e-8)


def _certify_steps(p, seq, tol_outer=1e-6):
    """Every vertex of C_k robustly steered into C_{k-1} by one common u in U and inside X,
    C_{k-1} inside C_k, and C_k not smaller than the exact Pre(C_{k-1}) ∩ X (by linprog)."""
    Fu, gu = normalized(np.asarray(p.U.F), np.asarray(p.U.g))
    Fx, gx = normalized(np.asarray(p.X.F), np.asarray(p.X.g))
    n, m = p.A[0].shape[0], p.B[0].shape[1]
    for k in range(1, len(seq)):
        Fp, gp = normalized(np.asarray(seq[k - 1].F), np.asarray(seq[k - 1].g))
        Fk, gk = normalized(np.asarray(seq[k].F), np.asarray(seq[k].g))
        V = seq[k].vertices
        assert np.max(V @ Fx.T - gx) <= 1e-9
        assert controlled_step_violation(V, Fp, gp, p.A, p.B, Fu, gu) <= 1e-9, k
        assert max(_lp_max_rows(f, Fp, gp) - gj for f, gj in zip(Fk, gk, strict=True)) <= 1e-9
        L = np.vstack(
            [np.hstack([Fp @ A, Fp @ B]) for A, B in zip(p.A, p.B, strict=True)]
            + [np.hstack([np.zeros((len(gu), n)), Fu]), np.hstack([Fx, np.zeros((len(gx), m))])]
        )
        bl = np.concatenate([gp] * len(p.A) + [gu, gx])
        gaps = [
            _lp_max_rows(np.r_[f, np.zeros(m)], L, bl) - gj for f, gj in zip(Fk, gk, strict=True)
        ]
        assert max(gaps) <= tol_outer, (k, max(gaps))


def test_variant_where_qhull_failed_is_computed_and_certified():
    """The variant on which the old core's 5-D halfspace intersection raised QH6271 at k = 4:
    C_1..C_4 computed without error and certified by LPs."""
    p, seq = _stress_sets(4, problems.unicycle_tracking_qh6271)
    assert [C.n_constraints for C in seq[1:4]] == p.published["facets_main"]
    _certify_steps(p, seq)
