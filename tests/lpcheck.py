"""Independent checks for the tests: scipy's linprog (not icmpc's HiGHS wrapper) and brute-force
vertex enumeration (not qhull). Nothing here calls the code under test's set algorithms."""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

Array = NDArray[np.float64]


def lp_max(c: Array, F: Array, g: Array) -> float:
    """max c^T x over {F x <= g}; free variables (bounds=(None, None), not linprog's x >= 0)."""
    res = linprog(-c, A_ub=F, b_ub=g, bounds=(None, None), method="highs")
    if res.status == 2:  # HiGHS' presolve may say "infeasible" for "unbounded or infeasible"
        feas = linprog(np.zeros_like(c), A_ub=F, b_ub=g, bounds=(None, None), method="highs")
        assert feas.status == 0, "lp_max: the polytope itself is empty"
        return float("inf")
    if res.status == 3:
        return float("inf")
    assert res.status == 0, res.message
    return float(-res.fun)


def min_slack(F: Array, g: Array) -> float:
    """min t over {F x <= g + t}: at most 0 where {F x <= g} is not empty (scipy's linprog).

    Always feasible, so a set of a single point (a degenerate intersection, where HiGHS'
    presolve may call the plain feasibility LP infeasible) is decided by the value of t, not by
    a status."""
    n = F.shape[1]
    A = np.hstack([F, -np.ones((F.shape[0], 1))])
    c = np.zeros(n + 1)
    c[-1] = 1.0
    res = linprog(c, A_ub=A, b_ub=g, bounds=(None, None), method="highs")
    assert res.status == 0, res.message
    return float(res.fun)


def brute_vertices(F: Array, g: Array, tol: float = 1e-7) -> Array:
    """Vertices of a bounded {F x <= g} by solving every n-subset of rows as equalities."""
    m, n = F.shape
    pts = []
    for rows in itertools.combinations(range(m), n):
        M = F[list(rows)]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        x = np.linalg.solve(M, g[list(rows)])
        if np.all(F @ x <= g + tol * np.maximum(1, np.abs(g))):
            pts.append(x)
    V = np.array(pts)
    # drop duplicates
    out: list[Array] = []
    for v in V:
        if not any(np.linalg.norm(v - w) < 1e-7 for w in out):
            out.append(v)
    return np.array(out)


def autonomous_violation(F: Array, g: Array, As: list[Array], h: Array | None = None) -> float:
    """max over rows j, systems i of  max_{x in S} F_j A_i x + h_j - g_j  (S = {F x <= g}),
    one LP each: <= 0 iff S is (robustly) positively invariant."""
    h = np.zeros(len(g)) if h is None else h
    worst = -np.inf
    for A in As:
        for j in range(len(g)):
            worst = max(worst, lp_max(F[j] @ A, F, g) + h[j] - g[j])
    return worst


def controlled_step_violation(
    V: Array,
    F_to: Array,
    g_to: Array,
    As: list[Array],
    Bs: list[Array],
    Fu: Array,
    gu: Array,
    h: Array | None = None,
) -> float:
    """For each point v (rows of V): min over u in U and t of t with
    F_to (A_i v + B_i u) + h - g_to <= t for all i (one common u). Returns the max over v:
    <= 0 iff every v can be steered into {F_to x <= g_to} robustly."""
    h = np.zeros(len(g_to)) if h is None else h
    m = Bs[0].shape[1]
    worst = -np.inf
    for v in V:
        A_ub = [np.hstack([F_to @ B, -np.ones((len(g_to), 1))]) for B in Bs]
        b_ub = [g_to - h - F_to @ A @ v for A in As]
        A_ub.append(np.hstack([Fu, np.zeros((len(gu), 1))]))
        b_ub.append(gu)
        c = np.zeros(m + 1)
        c[-1] = 1
        res = linprog(
            c, A_ub=np.vstack(A_ub), b_ub=np.concatenate(b_ub), bounds=(None, None), method="highs"
        )
        assert res.status == 0, res.message
        worst = max(worst, float(res.fun))
    return worst


def normalized(F: Array, g: Array) -> tuple[Array, Array]:
    nr = np.linalg.norm(F, axis=1)
    return F / nr[:, None], g / nr
