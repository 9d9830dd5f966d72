"""Projection by Fourier–Motzkin in high dimension (issue 20, item 4).

Every result is checked against computations that share no code with the elimination: the
support of the original set in many directions by scipy's ``linprog`` (a projection's support
in direction d is the set's support in (d, 0)), and for small n the projected vertices found by
brute force (every choice of n rows solved as equations, the feasible solutions kept).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

import icmpc.polytope as core
from icmpc import Polytope
from icmpc.errors import SolverError

from .lpcheck import brute_vertices


def issue_example(n: int) -> Polytope:
    """The issue's example: the box [-1, 1]^n and |x_1 + ... + x_n| <= 1."""
    F = np.vstack([np.eye(n), -np.eye(n), np.ones((1, n)), -np.ones((1, n))])
    return Polytope(F, np.concatenate([np.ones(2 * n), [1.0, 1.0]]))


def cut_box(n: int, cuts: int = 8, seed: int = 0) -> Polytope:
    """The issue's example cut by ``cuts`` halfspaces that act mostly on x_1, x_2 (so that the
    projection onto them has many facets) and a little on every other coordinate."""
    rng = np.random.default_rng(seed + 100 * n)
    th = rng.uniform(0.0, 2 * np.pi, cuts)
    C = np.zeros((cuts, n))
    C[:, 0], C[:, 1] = np.cos(th), np.sin(th)
    C[:, 2:] = (0.3 / np.sqrt(n)) * rng.normal(size=(cuts, n - 2))
    P = issue_example(n)
    return Polytope(np.vstack([P.F, C]), np.concatenate([P.g, 0.6 + 0.3 * rng.random(cuts)]))


def support_lp(P: Polytope, dims: list[int], d: np.ndarray) -> float:
    """max d^T x[dims] over P by scipy's linprog (inf when unbounded)."""
    c = np.zeros(P.dim)
    c[dims] = -d
    res = linprog(c, A_ub=P.F, b_ub=P.g, bounds=[(None, None)] * P.dim, method="highs")
    if res.status == 3:
        return float("inf")
    assert res.status == 0, res.message
    return float(-res.fun)


def assert_minimal_2d(Q: Polytope, P: Polytope, dims: list[int]) -> None:
    """Q (in the plane) has one row per edge: each row is a facet of the projection (the
    support LP along its normal reaches its offset) and touches exactly two vertices."""
    V = Q.vertices
    assert Q.n_constraints == len(V)
    scale = float(np.max(np.abs(V)))
    for f, h in zip(Q.F, Q.g, strict=True):
        assert support_lp(P, dims, f) == pytest.approx(h, abs=1e-8 * scale)
        assert int(np.sum(np.abs(V @ f - h) <= 1e-8 * scale)) == 2


DIRECTIONS = np.column_stack(
    [np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False) + 0.1),
     np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False) + 0.1)]
)  # fmt: skip


@pytest.mark.parametrize("n", range(2, 11))
def test_fm_projection_matches_support_lps(n: int) -> None:
    """FM onto (x_1, x_2) and onto (x_n, x_1) (reordered): the same support as linprog's in
    24 directions, and a minimal form."""
    P = cut_box(n)
    for dims in ([0, 1], [n - 1, 0]):
        Q = P.project(dims, method="fm")
        scale = float(np.max(np.abs(Q.vertices)))
        for d in DIRECTIONS:
            want = support_lp(P, dims, d)
            assert float(np.max(Q.vertices @ d)) == pytest.approx(want, abs=1e-9 * scale)
        assert_minimal_2d(Q, P, dims)


@pytest.mark.parametrize("n", range(2, 7))
def test_fm_projection_matches_brute_force_vertices(n: int) -> None:
    """For n <= 6: the vertices of the FM projection are the hull vertices of the projected
    brute-force vertices."""
    P = cut_box(n, cuts=6, seed=1)
    Vb = brute_vertices(np.asarray(P.F), np.asarray(P.g))[:, [0, 1]]
    hull = Vb[ConvexHull(Vb).vertices]
    Q = P.project([0, 1], method="fm")
    V = Q.vertices
    assert len(V) == len(hull)
    for v in hull:
        assert float(np.min(np.max(np.abs(V - v), axis=1))) <= 1e-9


@pytest.mark.parametrize("n", [2, 3, 6, 10])
def test_issue_example_exact_and_fast(n: int) -> None:
    """The issue's example: its projection is the hexagon |x_1|, |x_2|, |x_1 + x_2| <= 1 for
    n = 2 and the square [-1, 1]^2 from n = 3 on (the other coordinates absorb the sum);
    at n = 10 it took more than 14 minutes before the history rules, the issue's bound is 10 s."""
    P = issue_example(n)
    t0 = time.perf_counter()
    Q = P.project([0, 1], method="fm")
    assert time.perf_counter() - t0 < 10.0
    if n == 2:
        want = Polytope.from_vertices([[1, 0], [0, 1], [-1, 1], [-1, 0], [0, -1], [1, -1]])
    else:
        want = Polytope.from_box([-1, -1], [1, 1])
    assert Q.n_constraints == want.n_constraints
    assert Q.equals(want, tol=1e-12)


def _count_calls(monkeypatch: pytest.MonkeyPatch, name: str) -> list[int]:
    """Wrap ``icmpc.polytope.<name>`` so that each call appends 1 to the returned list."""
    calls: list[int] = []
    inner = getattr(core, name)

    def spy(*args: object) -> object:
        calls.append(1)
        return inner(*args)

    monkeypatch.setattr(core, name, spy)
    return calls


def test_history_rules_used_and_same_as_hull_route(monkeypatch: pytest.MonkeyPatch) -> None:
    """In 6-D the history route runs for the steps that leave more than ``_FM_HULL_DIM``
    coordinates (one by default, three with it lowered to 2), and each result is the set that
    the all-hull route of before gives (qhull after every step; in 8-D that route takes 10 s
    on this set, the history route 0.03 s)."""
    P = cut_box(6, cuts=6, seed=2)
    calls = _count_calls(monkeypatch, "_fm_rule_step")
    Q = P.project([0, 1], method="fm")
    assert len(calls) == 1  # 6 coordinates down to 5 left; then the hull steps
    monkeypatch.setattr(core, "_FM_HULL_DIM", 2)
    Q2 = P.project([0, 1], method="fm")
    assert len(calls) == 4  # and down to 4 and 3 left
    monkeypatch.setattr(core, "_FM_HULL_DIM", 100)
    R = P.project([0, 1], method="fm")
    assert len(calls) == 4
    assert Q.n_constraints == Q2.n_constraints == R.n_constraints == 9
    assert Q.equals(R, tol=1e-9)
    assert Q2.equals(R, tol=1e-9)


def test_fm_keeping_many_coordinates_is_minimal() -> None:
    """Projecting 8-D onto 6 coordinates ends on the history route: the rows are reduced by
    LPs, each a facet (linprog's support along it reaches it) and the set is linprog's."""
    P = cut_box(8, cuts=5, seed=3)
    dims = [0, 1, 2, 3, 4, 5]
    Q = P.project(dims, method="fm")
    for f, h in zip(Q.F, Q.g, strict=True):
        assert support_lp(P, dims, f) == pytest.approx(h, abs=1e-8)
    rng = np.random.default_rng(0)
    for d in rng.normal(size=(20, 6)):
        res = linprog(-d, A_ub=Q.F, b_ub=Q.g, bounds=[(None, None)] * 6, method="highs")
        assert -res.fun == pytest.approx(support_lp(P, dims, d), abs=1e-8)
    # no row is redundant: dropping any one of them enlarges the set
    for i in range(Q.n_constraints):
        others = np.delete(np.arange(Q.n_constraints), i)
        res = linprog(-Q.F[i], A_ub=Q.F[others], b_ub=Q.g[others] + 0.0, method="highs",
                      bounds=[(None, None)] * 6)  # fmt: skip
        assert res.status == 3 or -res.fun > Q.g[i] + 1e-7


def test_unbounded_high_dimension_goes_to_fm(monkeypatch: pytest.MonkeyPatch) -> None:
    """An unbounded 8-D set (no upper bound on x_1): ``auto`` projects it by FM (the only
    method for unbounded sets), and the result has linprog's support, infinite where the
    set is unbounded."""
    n = 8
    rng = np.random.default_rng(4)
    F = [-np.eye(n)[0]] + [s * np.eye(n)[i] for i in range(1, n) for s in (1.0, -1.0)]
    g = [1.0] * (2 * n - 1)
    for a, b, h in ((1.0, -0.5, 0.5), (-1.0, -0.3, 0.2), (0.7, -0.2, 0.9), (-0.4, -0.1, 0.6)):
        row = np.concatenate([[b, a], 0.1 * rng.normal(size=n - 2)])
        F.append(row)
        g.append(h)
    P = Polytope(np.array(F), np.array(g))
    assert not P.is_bounded
    calls = _count_calls(monkeypatch, "_fourier_motzkin")
    Q = P.project([0, 1])
    assert calls == [1]
    assert not Q.is_bounded
    for d in DIRECTIONS:
        want = support_lp(P, [0, 1], d)
        got = support_lp(Q, [0, 1], d)
        if np.isinf(want):
            assert np.isinf(got)
        else:
            assert got == pytest.approx(want, abs=1e-8)


def test_auto_never_picks_fm_for_a_bounded_set(monkeypatch: pytest.MonkeyPatch) -> None:
    """``auto`` on bounded sets (up to 6-D by vertices, above by support LPs) never calls
    Fourier–Motzkin, where it can be exponential."""

    def no_fm(*args: object) -> object:
        raise AssertionError("auto called Fourier–Motzkin on a bounded set")

    monkeypatch.setattr(core, "_fourier_motzkin", no_fm)
    for n in (3, 6, 10):
        Q = issue_example(n).project([0, 1])
        assert Q.equals(Polytope.from_box([-1, -1], [1, 1]), tol=1e-9)


def test_fm_stops_clearly_when_the_rows_explode(monkeypatch: pytest.MonkeyPatch) -> None:
    """A random 8-D polytope with 30 facets: the history rules keep 216 rows after one step,
    1060 after two, tens of thousands after three; FM stops with a SolverError that says so
    and names the way out (here at a bound lowered to 1000 rows, to keep the test fast; at
    the default 20,000 it stops in about 4 s), and ``auto`` projects the set by LPs."""
    rng = np.random.default_rng(0)
    P = Polytope(rng.normal(size=(30, 8)), np.ones(30))
    monkeypatch.setattr(core, "_FM_MAX_ROWS", 1000)
    with pytest.raises(SolverError, match=r"would form 1060 rows, more than 1000.*method='lp'"):
        P.project([0, 1], method="fm")
    Q = P.project([0, 1])
    for d in DIRECTIONS:
        assert float(np.max(Q.vertices @ d)) == pytest.approx(support_lp(P, [0, 1], d), abs=1e-8)


def test_history_rules_on_small_histories() -> None:
    """Kohler: after 2 eliminations a pair is formed only when its joined history has at most
    3 input rows; Chernikov: a row whose history strictly contains another's is dropped, and
    the second of two equal histories."""
    Hp = np.array([[1, 1, 0, 0, 0], [1, 0, 0, 0, 0]], dtype=bool)
    Hn = np.array([[0, 1, 1, 0, 0], [0, 0, 1, 1, 0], [0, 0, 0, 1, 1]], dtype=bool)
    i, j = core._kohler_pairs(Hp, Hn, 3)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 0), (1, 0), (1, 1), (1, 2)]
    H = np.array([[1, 1, 0, 0], [1, 0, 0, 0], [0, 1, 1, 0], [0, 1, 1, 0], [0, 0, 1, 1]], dtype=bool)
    assert core._chernikov(H).tolist() == [False, True, True, False, True]


def test_lp_projection_keeps_an_end_vertex_of_a_vertical_edge() -> None:
    """Found by the FM tests: the LP (convex-hull) projection of this 9-D set onto (x_1, x_2)
    missed the vertex (-1, -1) that FM, the vertex route and linprog all find (the plane
    hull ordered three points of a near-vertical edge by x alone; tests/test_hull2d.py)."""
    rng = np.random.default_rng(9)
    F = np.vstack(
        [np.eye(9), -np.eye(9), np.ones((1, 9)), -np.ones((1, 9)), rng.normal(size=(6, 9))]
    )
    g = np.concatenate([np.ones(18), [1.0, 1.0], 0.5 + rng.random(6)])
    P = Polytope(F, g)
    assert support_lp(P, [0, 1], np.array([-1.0, -1.0]) / np.sqrt(2)) == pytest.approx(np.sqrt(2))
    assert P.project([0, 1], method="fm").equals(P.project([0, 1], method="vertex"))
    Q = P.project([0, 1], method="lp")
    assert Q.contains([-1.0, -1.0])
