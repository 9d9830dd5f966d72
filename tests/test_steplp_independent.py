"""An independent review of StepLP (parametric polish, region table, regularized DAQP, face
certificate, HiGHS fallback) and StepQP (KKT polish), against references that do not use
StepLP:

- LP optima and infeasibility: ``scipy.optimize.linprog(method="highs")`` with its
  feasibility tolerances tightened to 1e-10 (``_ref``); uniqueness of an optimum: the width
  of the optimal face, from 2 n further linprog calls (``_face_width``).
- QP minimizers: cvxpy with CLARABEL, and a KKT certificate of our own (NNLS for the
  multipliers of the active rows, ``scipy.optimize.nnls``).
- Exact vertices: ``numpy.linalg.solve`` of the active constraints chosen by hand.

Random problems are seeded numpy draws (deterministic). Feasibility is checked to 1e-9
relative to 1 + max|h|, optimality to 1e-9 relative to 1 + |f*|.

The review found a history dependence of the region table and two certificates whose
tolerances were not relative to the data's scale; they are fixed, and their tests say what
they were. The one xfail(strict) is a limit of accuracy on a nearly degenerate LP.
"""

from __future__ import annotations

import copy
import pickle

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import linprog, nnls

from icmpc.control.base import StepLP, StepQP

TIGHT = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _bounds(lb: np.ndarray, ub: np.ndarray) -> list[tuple[float | None, float | None]]:
    return [
        (None if not np.isfinite(lo) else lo, None if not np.isfinite(hi) else hi)
        for lo, hi in zip(lb, ub, strict=True)
    ]


def _ref(c, G, h, lb, ub):
    return linprog(c, A_ub=G, b_ub=h, bounds=_bounds(lb, ub), method="highs", options=TIGHT)


def _face_width(c, G, h, lb, ub, fstar: float) -> float:
    """max_i (max z_i - min z_i) over {feasible, c'z <= f* + 1e-9 (1 + |f*|)}."""
    nz = len(c)
    Ge = np.vstack([G, c])
    he = np.concatenate([h, [fstar + 1e-9 * (1 + abs(fstar))]])
    w = 0.0
    for i in range(nz):
        e = np.zeros(nz)
        e[i] = 1.0
        lo, hi = _ref(e, Ge, he, lb, ub), _ref(-e, Ge, he, lb, ub)
        w = max(w, -hi.fun - lo.fun)
    return w


def _random_lp(rng: np.random.Generator, kind: str):
    """A bounded parametric LP, feasible at x = 0. kinds: plain; dup (duplicated and
    scaled rows); face (c = -G_0: the optimum is the facet of row 0); degen (rows that are
    combinations of others, with h and Hx to match: degenerate vertices for every x).
    Variable bounds: free, lower only, upper only, both, or fixed (lb = ub)."""
    nz = int(rng.integers(2, 6))
    nx = int(rng.integers(1, 4))
    nr = int(rng.integers(nz, 3 * nz + 2))
    lb, ub = np.full(nz, -np.inf), np.full(nz, np.inf)
    for i in range(nz):
        t = int(rng.integers(0, 5))
        if t == 1:
            lb[i] = -rng.uniform(0.5, 3)
        elif t == 2:
            ub[i] = rng.uniform(0.5, 3)
        elif t == 3:
            lb[i], ub[i] = -rng.uniform(0.5, 3), rng.uniform(0.5, 3)
        elif t == 4 and kind == "plain" and i == 0:
            lb[i] = ub[i] = rng.uniform(-0.2, 0.2)
    G = np.vstack([rng.standard_normal((nr, nz)), np.eye(nz), -np.eye(nz)])  # a box
    z0 = np.clip(rng.uniform(-0.3, 0.3, nz), np.where(np.isfinite(lb), lb, -9), ub)
    h0 = G @ z0 + rng.uniform(0.1, 2.0, G.shape[0])
    Hx = rng.standard_normal((G.shape[0], nx)) * (rng.random((G.shape[0], 1)) < 0.6)
    c = rng.standard_normal(nz)
    if kind == "dup":
        G = np.vstack([G, G[:2], 3.0 * G[2:3]])
        h0 = np.concatenate([h0, h0[:2], 3.0 * h0[2:3]])
        Hx = np.vstack([Hx, Hx[:2], 3.0 * Hx[2:3]])
    elif kind == "face":
        c = -G[0].copy()
    elif kind == "degen":
        G = np.vstack([G, G[0] + G[1], 0.5 * (G[1] + G[2])])
        h0 = np.concatenate([h0, [h0[0] + h0[1], 0.5 * (h0[1] + h0[2])]])
        Hx = np.vstack([Hx, Hx[0] + Hx[1], 0.5 * (Hx[1] + Hx[2])])
    return c, G, lb, ub, h0, Hx, nx


KINDS = ("plain", "dup", "face", "degen")


def _check(z, flag, r, c, G, h, lb, ub, what: str) -> None:
    if r.status == 2:
        assert flag == -1, f"{what}: linprog says infeasible, StepLP flag {flag}"
        return
    assert r.status == 0, f"{what}: reference status {r.status}"
    assert flag == 1, f"{what}: linprog optimal {r.fun}, StepLP flag {flag}"
    sc = 1.0 + np.abs(h).max()
    viol = max((G @ z - h).max(), (lb - z).max(), (z - ub).max())
    assert viol <= 1e-9 * sc, f"{what}: infeasible by {viol}"
    gap = abs(c @ z - r.fun)
    assert gap <= 1e-9 * (1.0 + abs(r.fun)), f"{what}: c'z - f* = {c @ z - r.fun}"


@pytest.mark.parametrize("kind", KINDS)
def test_random_parametric_lps_match_linprog(kind):
    """For 12 random LPs of each kind and 16 states each (some infeasible: |x| up to 3),
    StepLP with reuse_regions 0, 1 and 4 returns flag 1 with a feasible z of linprog's
    optimal value, or flag -1 where linprog says infeasible. The same states are solved
    twice (forwards, then backwards), so the region table is hit."""
    hits = 0
    for seed in range(12):
        rng = np.random.default_rng(1000 * KINDS.index(kind) + seed)
        c, G, lb, ub, h0, Hx, nx = _random_lp(rng, kind)
        lps = {K: StepLP(c, G, lb, ub, reuse_regions=K, h0=h0, Hx=Hx) for K in (0, 1, 4)}
        xs = [rng.uniform(-1, 1, nx) * rng.choice([0.1, 0.5, 3.0]) for _ in range(8)]
        for x in xs + xs[::-1]:
            h = h0 + Hx @ x
            r = _ref(c, G, h, lb, ub)
            for K, lp in lps.items():
                z, _, flag = lp.solve(h, x)
                _check(z, flag, r, c, G, h, lb, ub, f"{kind} seed {seed} K {K} x {x}")
        hits += lps[4].reused
    assert hits > 0  # the table was exercised


def test_random_plain_lps_match_linprog():
    """The non-parametric path (``solve(h)``: the LU vertex, ``_feasible``): 30 random
    LPs, 10 right-hand sides each, against linprog."""
    for seed in range(30):
        rng = np.random.default_rng(5000 + seed)
        c, G, lb, ub, h0, Hx, nx = _random_lp(rng, KINDS[seed % 4])
        lp = StepLP(c, G, lb, ub)
        for _ in range(10):
            h = h0 + Hx @ (rng.uniform(-1, 1, nx) * 0.7)
            z, _, flag = lp.solve(h)
            _check(z, flag, _ref(c, G, h, lb, ub), c, G, h, lb, ub, f"seed {5000 + seed}")


def test_history_independence_on_random_lps():
    """A StepLP that solved a random sequence of states vs a fresh one at the same state
    (40 LPs x 15 states): the same flag, the optimal value equal to 1e-12 (relative), z
    bit-identical whenever the historied one answered from its region table, and z equal
    to 1e-12 wherever the optimum is unique (face width below 1e-7 by linprog); vertices
    that are degenerate give answers that differ in the last bits only, which is allowed."""
    n_hit = 0
    for seed in range(40):
        rng = np.random.default_rng(7000 + seed)
        kind = KINDS[seed % 4]
        c, G, lb, ub, h0, Hx, nx = _random_lp(rng, kind)
        K = int(rng.choice([1, 4]))
        hist = StepLP(c, G, lb, ub, reuse_regions=K, h0=h0, Hx=Hx)
        for _ in range(15):
            x = rng.uniform(-1, 1, nx) * 0.5
            h = h0 + Hx @ x
            before = hist.reused
            za, _, fa = hist.solve(h, x)
            zb, _, fb = StepLP(c, G, lb, ub, reuse_regions=K, h0=h0, Hx=Hx).solve(h, x)
            assert fa == fb
            if fa != 1:
                continue
            assert abs(c @ za - c @ zb) <= 1e-12 * (1 + abs(c @ zb)), (seed, x)
            if hist.reused > before:
                n_hit += 1
                np.testing.assert_array_equal(za, zb, err_msg=f"reused vertex, seed {seed}")
            elif not np.array_equal(za, zb) and np.abs(za - zb).max() > 1e-12:
                r = _ref(c, G, h, lb, ub)
                w = _face_width(c, G, h, lb, ub, r.fun)
                assert w > 1e-7, f"seed {seed}, x {x}: unique optimum, z differs {za} {zb}"
    assert n_hit > 50


def _row_scaled_lp():
    """min z1 + 1e-10 z2 s.t. z1 >= -5, 1e-4 z2 >= 1e-4 (-5 + 10 x), z <= 10: the unique
    optimum is the vertex (-5, -5 + 10 x); the multiplier of the scaled row is 1e-6."""
    s = 1e-4
    c = np.array([1.0, 1e-10])
    G = np.array([[-1.0, 0.0], [0.0, -s], [1.0, 0.0], [0.0, 1.0]])
    h0 = np.array([5.0, 5 * s, 10.0, 10.0])
    Hx = np.array([[0.0], [-10 * s], [0.0], [0.0]])
    return c, G, np.full(2, -np.inf), np.full(2, np.inf), h0, Hx


def _large_cost_lp():
    """The same vertex with c = (1e5, 1e-6): a multiplier 1e-6 (>= REUSE_DUAL) next to
    a least-squares face tolerance 1e-10 (1 + |c|) = 1e-5."""
    c = np.array([1e5, 1e-6])
    G = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    h0 = np.array([5.0, 5.0, 10.0, 10.0])
    Hx = np.array([[0.0], [-10.0], [0.0], [0.0]])
    return c, G, np.full(2, -np.inf), np.full(2, np.inf), h0, Hx


@pytest.mark.parametrize("make", [_row_scaled_lp, _large_cost_lp])
def test_reused_vertex_is_what_daqp_and_the_polish_return(make):
    """The answer at x = 0 after solving x = 1 is, to the bit, a fresh StepLP's, and
    linprog's optimum. This was a defect (found in review): the vertex entered the table at
    x = 1, and at x = 0 the table answered (-5, -5) while a fresh StepLP answered
    (-5, -1e-4) (resp. (-5, -1)): DAQP's regularized optimum dropped the row with the small
    multiplier, and the face certificate accepted that face, its residual tolerance being
    1e-10 (1 + max|c|) while REUSE_DUAL bounded the bare multipliers. Now every multiplier
    is weighed by its row's norm against |c| (REUSE_DUAL, the signs), and a face needs a
    residual below 1e-12 |c|: the vertex stays out of the table and both answer it."""
    c, G, lb, ub, h0, Hx = make()
    x1, x0 = np.array([1.0]), np.array([0.0])
    ref = _ref(c, G, h0 + Hx @ x0, lb, ub)
    hist = StepLP(c, G, lb, ub, reuse_regions=1, h0=h0, Hx=Hx)
    hist.solve(h0 + Hx @ x1, x1)
    za, _, fa = hist.solve(h0 + Hx @ x0, x0)
    assert fa == 1
    np.testing.assert_allclose(za, ref.x, rtol=0, atol=1e-9)
    fresh = StepLP(c, G, lb, ub, reuse_regions=1, h0=h0, Hx=Hx)
    zb, _, fb = fresh.solve(h0 + Hx @ x0, x0)
    assert fb == 1
    np.testing.assert_array_equal(zb, za)


def _exact_vertex_lp():
    """z1 at its upper bound 2 (c1 < 0), z2 at its lower bound -1 (c2 > 0; its upper bound
    is infinite), z3 at a lower bound -3 whose upper bound is finite, z4 on row 0 (c4 > 0
    pushes it down onto -z4 + 0.5 z1 <= h_0), z5 on row 1 (c5 < 0 pushes it up onto
    z5 - 0.25 z2 <= h_1). Rows 2, 3 inactive. The vertex, by numpy.linalg.solve."""
    c = np.array([-1.0, 2.0, 0.5, 1.0, -1.5])
    G = np.array(
        [
            [0.5, 0.0, 0.0, -1.0, 0.0],
            [0.0, -0.25, 0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0, 1.0, 1.0],
            [-1.0, -1.0, -1.0, -1.0, -1.0],
        ]
    )
    lb = np.array([-np.inf, -1.0, -3.0, -np.inf, -np.inf])
    ub = np.array([2.0, np.inf, 4.0, np.inf, np.inf])
    h0 = np.array([0.3, 0.2, 20.0, 20.0])
    Hx = np.array([[1.0, 0.0], [0.0, -1.0], [0.5, 0.5], [0.0, 0.0]])
    return c, G, lb, ub, h0, Hx


def _vertex_of(G, h, x_row_idx=None):
    A = np.array(
        [
            [1.0, 0, 0, 0, 0],  # z1 = ub
            [0, 1.0, 0, 0, 0],  # z2 = lb
            [0, 0, 1.0, 0, 0],  # z3 = lb
            G[0],
            G[1],
        ]
    )
    return np.linalg.solve(A, np.array([2.0, -1.0, -3.0, h[0], h[1]]))


def _no_daqp(self, h, x, scale, cold):
    return np.zeros(self._nb), -3, False  # an uncertified DAQP answer: HiGHS must decide


@pytest.mark.parametrize("parametric", [False, True])
def test_highs_duals_are_converted_to_daqps_convention(monkeypatch, parametric):
    """With DAQP disabled (monkeypatched to an uncertified answer), every solve goes to
    HiGHS (fallbacks counts them) and HiGHS' duals, converted by ``_highs``, must let the
    polish certify the vertex: variables at upper and at lower bounds (one of them with
    the other side infinite, one with both finite) and active rows. Certified means
    last_unique, the table filled (parametric, reuse_regions=1), and z equal to the vertex solved by numpy (1e-14); the
    result is then the bits of a normal DAQP solve. A wrong sign (col or row) would make
    the active set singular or its multipliers of the wrong sign: no certificate."""
    monkeypatch.setattr(StepLP, "_daqp", _no_daqp)
    c, G, lb, ub, h0, Hx = _exact_vertex_lp()
    kw = {"h0": h0, "Hx": Hx} if parametric else {}
    lp = StepLP(c, G, lb, ub, **kw)
    tab = StepLP(c, G, lb, ub, reuse_regions=1, **kw)  # the first solve fills its table
    tab.solve(h0, np.zeros(2)) if parametric else tab.solve(h0)
    assert tab.fallbacks == 1 and len(tab._table) == (1 if parametric else 0)
    for k, x in enumerate([np.array([0.1, -0.2]), np.array([-0.3, 0.4])]):
        h = h0 + Hx @ x
        z, _, flag = lp.solve(h, x) if parametric else lp.solve(h)
        assert flag == 1 and lp.fallbacks == k + 1
        assert lp.last_unique
        np.testing.assert_allclose(z, _vertex_of(G, h), rtol=0, atol=1e-14)
        r = _ref(c, G, h, lb, ub)
        np.testing.assert_allclose(z, r.x, rtol=0, atol=1e-9)
        monkeypatch.undo()
        ref = StepLP(c, G, lb, ub, **kw)
        zd = ref.solve(h, x)[0] if parametric else ref.solve(h)[0]
        assert ref.fallbacks == 0
        np.testing.assert_array_equal(z, zd)
        monkeypatch.setattr(StepLP, "_daqp", _no_daqp)


def _n_active(z, G, h, lb, ub) -> int:
    """How many constraints (rows and finite bounds) hold with equality to 1e-9."""
    return int(np.sum(G @ z - h >= -1e-9) + np.sum(z - ub >= -1e-9) + np.sum(lb - z >= -1e-9))


def test_highs_fallback_on_random_lps_gives_daqps_bits():
    """The HiGHS path with polish on 30 random LPs x 10 states (DAQP disabled): optimal by
    linprog, and where DAQP's polished answer is a certified unique vertex, the HiGHS path
    is certified too and gives the same bits (the claim in ``solve``'s comment) when the
    vertex is nondegenerate (our own count of active constraints); at a degenerate vertex
    HiGHS may pick another basis (e.g. a duplicated row): equal to 1e-13 then."""
    n_same = 0
    for seed in range(30):
        rng = np.random.default_rng(9000 + seed)
        c, G, lb, ub, h0, Hx, nx = _random_lp(rng, KINDS[seed % 3])
        forced = StepLP(c, G, lb, ub, h0=h0, Hx=Hx)
        forced._daqp = _no_daqp.__get__(forced)
        plain = StepLP(c, G, lb, ub, h0=h0, Hx=Hx)
        for _ in range(10):
            x = rng.uniform(-1, 1, nx) * 0.5
            h = h0 + Hx @ x
            zf, _, ff = forced.solve(h, x)
            _check(zf, ff, _ref(c, G, h, lb, ub), c, G, h, lb, ub, f"seed {9000 + seed}")
            zd, _, fd = plain.solve(h, x)
            if fd == 1 and plain.last_unique:
                assert forced.last_unique
                if _n_active(zd, G, h, lb, ub) == len(c):  # a nondegenerate vertex
                    np.testing.assert_array_equal(zf, zd)
                    n_same += 1
                else:  # another basis of the same degenerate vertex: rounding differs
                    np.testing.assert_allclose(zf, zd, rtol=0, atol=1e-13)
    assert n_same > 100


def test_an_optimal_face_through_highs_is_certified(monkeypatch):
    """c = -G_0 (the optimum is the facet of row 0, a face of dimension 2) through the
    HiGHS path: feasible, optimal by linprog, on the facet (row 0 active to 1e-12)."""
    monkeypatch.setattr(StepLP, "_daqp", _no_daqp)
    G = np.array([[1.0, 1.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    c = -G[0]
    lb, ub = np.full(3, -np.inf), np.array([np.inf, np.inf, 5.0])
    lp = StepLP(c, G, lb, ub)
    h = np.array([1.0, 0.5, 0.5, 0.5])
    z, _, flag = lp.solve(h)
    _check(z, flag, _ref(c, G, h, lb, ub), c, G, h, lb, ub, "face")
    assert abs(G[0] @ z - h[0]) <= 1e-12 and lp.fallbacks == 1


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_with_a_filled_table_gives_the_same_bits(how):
    """A StepLP whose table holds 4 regions, pickled or deep-copied: the copy answers 60
    further states with the same bits and flags as the original (both continue from the
    same history), its table is used (reused grows) and its ``_h_rows`` view still sees
    the right-hand side written into ``_bu``."""
    rng = np.random.default_rng(17)  # its table fills (4 regions) and is hit
    c, G, lb, ub, h0, Hx, nx = _random_lp(rng, "plain")
    lp = StepLP(c, G, lb, ub, reuse_regions=4, h0=h0, Hx=Hx)
    xs = [rng.uniform(-1, 1, nx) * 0.4 for _ in range(30)]
    for x in xs:
        lp.solve(h0 + Hx @ x, x)
    assert len(lp._table) == 4
    cp_ = pickle.loads(pickle.dumps(lp)) if how == "pickle" else copy.deepcopy(lp)
    assert cp_._h_rows.base is cp_._bu or np.shares_memory(cp_._h_rows, cp_._bu)
    r0 = cp_.reused
    for x in xs[::-1] + [rng.uniform(-1, 1, nx) * 0.4 for _ in range(30)]:
        h = h0 + Hx @ x
        za, _, fa = lp.solve(h, x)
        zb, _, fb = cp_.solve(h, x)
        assert fa == fb
        np.testing.assert_array_equal(za, zb)
        _check(zb, fb, _ref(c, G, h, lb, ub), c, G, h, lb, ub, how)
    assert cp_.reused > r0


def test_stepqp_returns_the_qp_minimizer():
    """StepQP on 40 random strictly convex QPs (H diagonal in [0.01, 10], some rows
    duplicated, some with zero slack at a common point: degenerate), 8 (f, h) each, warm
    started: feasible to 1e-12 (relative), stationary with nonnegative multipliers on the
    active rows to 1e-9 (NNLS, our own KKT certificate: the minimizer, as the QP is strictly
    convex), within 1e-7 of CLARABEL's where CLARABEL reports optimal, and equal to a cold
    StepQP's answer to 1e-14."""
    for seed in range(40):
        rng = np.random.default_rng(13000 + seed)
        n = int(rng.integers(2, 6))
        m = int(rng.integers(n, 3 * n + 3))
        H = np.diag(rng.uniform(0.01, 10, n))
        G = rng.standard_normal((m, n))
        if seed % 3 == 1:
            G = np.vstack([G, G[:2]])
        z0 = rng.uniform(-1, 1, n)
        qp = StepQP(H, G)
        for _ in range(8):
            h = G @ z0 + rng.uniform(0, 1, G.shape[0]) * (rng.random(G.shape[0]) < 0.7)
            f = 5 * rng.standard_normal(n)
            z, flag = qp.solve(f, h)
            assert flag == 1
            assert (G @ z - h).max() <= 1e-12 * (1 + np.abs(h).max())
            act = np.flatnonzero(G @ z - h >= -1e-9)
            g = H @ z + f
            res = nnls(G[act].T, -g)[1] if act.size else float(np.abs(g).max())
            assert res <= 1e-9, f"seed {seed}: KKT residual {res}"
            zc, _ = StepQP(H, G).solve(f, h)
            np.testing.assert_allclose(z, zc, rtol=0, atol=1e-14)
            v = cp.Variable(n)
            prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(v, H) + f @ v), [G @ v <= h])
            try:
                prob.solve(solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
            except cp.error.SolverError:
                continue
            if prob.status == "optimal":
                np.testing.assert_allclose(z, v.value, rtol=0, atol=1e-7)


# the LP of seed 22 of the reviewer's ill-conditioned family: row 12 (last) is row 0
# perturbed by ~1e-8 and c ~ -G_0, five variables, z5 >= lb5, a box of +-I rows
_ILL_G = np.vstack(
    [
        [
            [-1.3022690060563118, -0.6226853670438884, 1.4472801153936388, -1.6013138916154472, 0.9439694642669115],
            [1.262471915715962, -0.3554606257110515, -0.7009360866758073, 0.47211462069079746, 1.214557665204409],
            [2.1555312784012925, 0.8918114927656495, 1.5938426657452487, -0.4502915670052033, -0.8742169837210243],
            [-1.7197732539160488, -1.1537025867459945, -0.36343371651604817, 0.1929947220841547, -1.3131005761225452],
            [0.8160858639308112, -0.10304893956575983, -0.6422010751301721, -0.7652887415836972, 2.020688272883008],
            [0.16922834928772218, -0.8979265392629115, -0.9539822990406178, 1.8378244304667402, -0.5783508965433001],
            [1.1887040918656822, 1.42327388117323, -2.324401356345807, 1.3509748934963017, -0.20843213237772143],
            [-1.0841285882683698, -0.5438424479925973, 0.5608957690673765, 0.3739765553621166, 0.42551413722873815],
            [-0.7248960165356201, 1.2790838213635174, 1.502130478896611, 1.8340638101929774, 1.000462644464517],
            [1.894314546207076, 2.0939269544234835, 0.7042559943816945, 0.8811621128331931, 0.5822091166931507],
            [0.5514244021092147, 0.8632445387294106, -1.7089819015275898, -0.323798368729351, 0.4878567515797354],
            [-2.107331044865737, -1.4418405493566442, 1.5844982856875247, -1.0591626265092142, -0.46434730825724047],
        ],
        np.eye(5),
        -np.eye(5),
        [[-1.3022690216240964, -0.6226853790239469, 1.4472801203633332, -1.6013138800340547, 0.9439694534117954]],
    ]
)  # fmt: skip
_ILL_C = np.array(
    [1.3022690051100019, 0.6226853695941884, -1.447280120400073, 1.6013138809502379, -0.943969456173765]
)  # fmt: skip
_ILL_H = np.array(
    [
        0.38295688653870336, 1.91813687755675, 0.9110857614248331, 1.1118058699267126,
        1.4903616645384625, 1.3136475899560416, 2.385724330807923, 1.4024488494832021,
        0.7668306713294073, 1.8479836481277752, 1.121841050268661, 0.498721068202445,
        1.7019886729509526, 1.7156887094567999, 1.50208602817596, 0.2216639345703001,
        1.909711997435927, 1.5213765129937424, 0.7916757449202657, 1.9622744590906303,
        0.23718718240706205, 0.38957714289468326, 0.3829568851596908,
    ]
)  # fmt: skip
_ILL_LB = np.array([-np.inf, -np.inf, -np.inf, -np.inf, -1.9801345400261128])


@pytest.mark.xfail(
    strict=True,
    reason="accuracy: DAQP does not certify, HiGHS at 1e-10 ends with status Unknown, and "
    "at its default tolerances (the retry) it answers 3.3e-9 off f* (2.4e-9 relative, the "
    "check asks 1e-9); it returned flag -3 before the retry",
)
def test_a_nearly_degenerate_feasible_lp_is_solved():
    """A feasible, bounded LP with two rows parallel to 1e-8 and c nearly normal to them:
    linprog (presolve on) and CLARABEL give f* = -0.38295689 (to 1e-9)."""
    lp = StepLP(_ILL_C, _ILL_G, _ILL_LB, np.full(5, np.inf))
    r = _ref(_ILL_C, _ILL_G, _ILL_H, _ILL_LB, np.full(5, np.inf))
    assert r.status == 0
    z, _, flag = lp.solve(_ILL_H)
    _check(z, flag, r, _ILL_C, _ILL_G, _ILL_H, _ILL_LB, np.full(5, np.inf), "ill")


def test_the_face_certificate_bounds_the_objective_error():
    """min z1 + 1e-10 z2 s.t. 0 <= z1 <= 1, |z2| <= 1e6: the unique optimum is (0, -1e6),
    f* = -1e-4 (linprog). DAQP's regularized optimum is (0, -1e-4). Found in review: the
    face {z1 = 0} passed the least-squares certificate (residual 1e-10 <= 2e-10), so
    StepLP returned it as certified: c'z - f* = 1e-4. A face now needs a residual below
    1e-12 |c| (a left-out constraint's weighted multiplier): this one goes to HiGHS."""
    c = np.array([1.0, 1e-10])
    G = np.array([[-1.0, 0.0], [1.0, 0.0]])
    h = np.array([0.0, 1.0])
    lb, ub = np.array([-np.inf, -1e6]), np.array([np.inf, 1e6])
    lp = StepLP(c, G, lb, ub)
    z, _, flag = lp.solve(h)
    _check(z, flag, _ref(c, G, h, lb, ub), c, G, h, lb, ub, "near face")


def test_the_vertex_certificate_rejects_a_non_optimal_vertex():
    """max z2 s.t. 1e7 z1 <= 0, z2 + 1e-4 z1 <= 0, z1 >= -10: the origin is a vertex but not
    optimal (linprog: z = (-10, 1e-3), f* = -1e-3): its multiplier on the scaled row is
    -1e-11. ``_polish`` handed that active set must not certify it. Found in review (the
    sign test was absolute, in the rows' units); the multipliers are now weighed by their
    rows' norms against |c|."""
    c = np.array([0.0, -1.0])
    G = np.array([[1e7, 0.0], [1e-4, 1.0]])
    lp = StepLP(c, G, np.array([-10.0, -np.inf]), np.full(2, np.inf))
    r = _ref(c, G, np.zeros(2), np.array([-10.0, -np.inf]), np.full(2, np.inf))
    assert r.fun < -9e-4
    lp._bu[2:] = 0.0  # the right-hand side, as solve() sets it
    zp, certified = lp._polish(np.zeros(2), np.array([0.0, 0.0, 1.0, 1.0]))
    assert not certified, f"certified {zp}, objective {c @ zp} against f* = {r.fun}"


def test_a_region_at_variable_bounds_still_checks_every_row():
    """min z1 - z2 s.t. z1 >= 0 (lb), z2 <= 1 (ub), row 0: -z1 + z2 <= 2 - 3 x,
    box rows. At x = 0 the optimum is the vertex of the two bounds, (0, 1) (it enters the
    table); at x = 1 row 0 cuts it off (slack -2): linprog's optimum is (0, -1). The table
    must not answer there: the bounds' check rows are masked, row 0 is not."""
    c = np.array([1.0, -1.0])
    G = np.array([[-1.0, 1.0], [1.0, 0.0], [0.0, -1.0]])
    h0 = np.array([2.0, 5.0, 5.0])
    Hx = np.array([[-3.0], [0.0], [0.0]])
    lb, ub = np.array([0.0, -np.inf]), np.array([np.inf, 1.0])
    lp = StepLP(c, G, lb, ub, reuse_regions=1, h0=h0, Hx=Hx)
    for x in (np.array([0.0]), np.array([0.1]), np.array([1.0]), np.array([0.0])):
        h = h0 + Hx @ x
        z, _, flag = lp.solve(h, x)
        _check(z, flag, _ref(c, G, h, lb, ub), c, G, h, lb, ub, f"x {x}")
    assert lp.reused == 2  # x = 0.1 and the last x = 0 are table hits


def test_the_polish_certifies_only_feasible_optimal_vertices():
    """``_polish`` handed an active set by hand (DAQP's convention: bounds, then rows;
    positive at an upper side, negative at a lower one), for min -z1 - z2 s.t.
    z1 + 2 z2 <= 4, 2 z1 + z2 <= 4, z >= 0 (lb), parametric and not. Certified: the
    optimal vertex of both rows, equal to numpy's (4/3, 4/3). Not certified: (0, 2), row 0
    with z1 >= 0, and (2, 0), row 1 with z2 >= 0 (feasible, a multiplier of the wrong
    sign); (4, 0), row 0 with z2 >= 0 (infeasible for row 1)."""
    c = np.array([-1.0, -1.0])
    G = np.array([[1.0, 2.0], [2.0, 1.0]])
    h0 = np.array([4.0, 4.0])
    lb, ub = np.zeros(2), np.full(2, np.inf)
    for kw in ({}, {"h0": h0, "Hx": np.zeros((2, 1))}):
        lp = StepLP(c, G, lb, ub, **kw)
        x = np.zeros(1) if kw else None
        scale = 1.0 + 4.0 if kw else 0.0
        lp._bu[2:] = h0
        z, ok = lp._polish(np.zeros(2), np.array([0.0, 0.0, 1.0, 1.0]), x, scale)
        assert ok
        np.testing.assert_allclose(z, np.linalg.solve(G, h0), rtol=0, atol=1e-15)
        for lam in ([-1.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 1.0], [0.0, -1.0, 1.0, 0.0]):
            _, ok = lp._polish(np.zeros(2), np.array(lam), x, scale)
            assert not ok, f"{kw and 'parametric'} active set {lam} certified"


def test_the_qp_polish_keeps_daqps_point_when_its_active_set_is_wrong():
    """``StepQP._polish`` (rows z2 <= h_0, z1 <= h_1) handed an active set by hand keeps
    DAQP's point when the set's KKT solution has a negative multiplier (min |z - (2, 2)|^2
    with z2 <= 3 declared active: mu = -1) or is infeasible (min |z - (2, 0)|^2 with only
    z1 <= 1 declared active: (1, 0) violates z2 <= -1), and returns the KKT point (1, 0)
    for the right active set."""
    H = np.eye(2)
    f = np.array([-2.0, 0.0])
    qp = StepQP(H, np.array([[0.0, 1.0], [1.0, 0.0]]))
    z0 = np.array([7.0, 7.0])
    # z2 <= -1 declared active on min |z - (2, 2)|^2 s.t. z2 <= 3: mu < 0
    zp = qp._polish(z0, np.array([1.0, 0.0]), np.array([-2.0, -2.0]), np.array([3.0, 9.0]))
    np.testing.assert_array_equal(zp, z0)
    # only z1 <= 1 active, but z2 <= -1 is violated by the KKT point (1, 0)
    zp = qp._polish(z0, np.array([0.0, 1.0]), f, np.array([-1.0, 1.0]))
    np.testing.assert_array_equal(zp, z0)
    # the right active set: the KKT point (1, 0)
    zp = qp._polish(z0, np.array([0.0, 1.0]), f, np.array([5.0, 1.0]))
    np.testing.assert_allclose(zp, [1.0, 0.0], rtol=0, atol=1e-15)
