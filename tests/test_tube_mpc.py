"""TubeMPC (homothetic tube MPC on the robot-frame error model), mismatch_bound and
rigid_tube_extent, checked independently of the code that built them.

Everything the checks compare against is rebuilt here from the module docstring and the
model's data (the corner systems, W, the boxes X and U, the shape S's inequalities, K, beta,
alpha_bar, P): the supports of S by scipy's linprog (not the module's vertex maxima), the
tube's constraint rows as a lifted matrix of our own, the QP in cvxpy (Clarabel).

- mismatch_bound: sound (dense samples of X x U, every corner) and attained at a vertex of
  X x U.
- rigid_tube_extent: against the supports of A_K^t W summed from the box's vertices, a
  single LP over the T-step Minkowski sum, the scalar closed form w / (1 - |a|); raises on
  an unstable A_K.
- The one-step guarantee on the exact unicycle from feasible states (boundary points of the
  feasible set found by LPs over our own formulation, closed loops from them, random points
  of the set) at random reference times: the plan meets our rows, (v, omega) in bounds, e+
  in X, e+ in the planned cross-section z_1 + alpha_1 S, the shifted tube (plus the terminal
  step) meets our rows at e+, and the controller solves again at e+.
  About 2,400 tube-mode one-step checks (circle and line).
- Closed loops (simulate_tracking, on_infeasible="raise") from 60 feasible starts outside
  Omega.
- The QP against cvxpy; the terminal set's claim at the vertices of beta S; the same input
  whatever was solved before; the ancillary mode; the error paths.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import os
import pickle
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from icmpc import DimensionError, InfeasibleError
from icmpc.control import design_tracking_ic
from icmpc.control.interpolation import ICDesign
from icmpc.control.tube_mpc import TubeMPC, TubeResult, mismatch_bound, rigid_tube_extent
from icmpc.errors import SolverError
from icmpc.models import (
    TrackingModel,
    pose_from_error,
    reference_range,
    robot_frame_error,
    tracking_model,
    unicycle_step,
)
from icmpc.references import Circle, Reference, StraightLine
from icmpc.simulate import simulate_tracking

from .lpcheck import brute_vertices, lp_max, normalized

N = 10
DT = 0.1
QW = np.diag([1.0, 1.0, 0.5])
RW = np.diag([0.1, 0.1])
REL = 1e-9  # membership tolerance, relative to the set's scale
#: ICMPC_LONG_CHECKS=1: the issue's counts (10^4 random one-step checks per task, 200
#: closed loops on the circle) instead of the suite's quick ones (about 10 minutes here)
LONG = os.environ.get("ICMPC_LONG_CHECKS", "") not in ("", "0")
IN_BOUNDS = 1e-12  # (v, omega) and X: at most this
REFS: dict[str, tuple[Reference, tuple[float, float]]] = {
    "circle": (Circle(radius=2.0, speed=0.5), (0.25 - 0.5, 0.25 + 0.5)),
    "line": (StraightLine(speed=1.0), (-0.5, 0.5)),
}


def ref_inputs(ref: Reference) -> tuple[float, float]:
    """(v_r, omega_r) of the line and the circle, from their parameters."""
    if isinstance(ref, Circle):
        return ref.speed, ref.speed / ref.radius
    assert isinstance(ref, StraightLine)
    return ref.speed, 0.0


class Indep:
    """The homothetic tube of the module docstring, built here: the corner systems and W of
    the model, S's inequalities (normalized here), K, beta, alpha_bar; supports of S by
    scipy's linprog, X and U as boxes from the model's parameters."""

    def __init__(self, ref: Reference, m: TrackingModel, K, S, beta: float, abar: float):
        self.As = [np.array(A, dtype=float) for A in m.A]
        self.Bs = [np.array(B, dtype=float) for B in m.B]
        self.A0 = (self.As[0] + self.As[1] + self.As[2] + self.As[3]) / 4
        self.B0 = (self.Bs[0] + self.Bs[1] + self.Bs[2] + self.Bs[3]) / 4
        self.K = np.array(K, dtype=float)
        self.beta, self.abar = float(beta), float(abar)
        Fs, gs = normalized(np.asarray(S.F, dtype=float), np.asarray(S.g, dtype=float))
        self.Fs, self.gs = Fs, gs
        self.sscale = float(np.max(gs))

        def hS(d):
            return lp_max(np.asarray(d, dtype=float), Fs, gs)

        self.hS = hS
        self.w = np.array(m.w_max, dtype=float)
        self.hw = np.abs(Fs) @ self.w  # support of the box W along each row
        self.c = np.array(
            [
                [hS((A + B @ self.K).T @ f) for f in Fs]
                for A, B in zip(self.As, self.Bs, strict=True)
            ]
        )
        em = np.array(m.e_max, dtype=float)
        self.e_max = em
        self.Fx = np.vstack([np.eye(3), -np.eye(3)])
        self.gx = np.r_[em, em]
        v_r, w_r = ref_inputs(ref)
        (v_lo, v_hi), (w_lo, w_hi) = m.v_bounds, m.omega_bounds
        u_lo = np.array([v_r - v_hi, w_r - w_hi])
        u_hi = np.array([v_r * np.cos(em[2]) - v_lo, w_r - w_lo])
        self.u_lo, self.u_hi = u_lo, u_hi
        self.Fu = np.vstack([np.eye(2), -np.eye(2)])
        self.gu = np.r_[u_hi, -u_lo]
        self.hx = np.array([hS(f) for f in self.Fx])
        self.hu = np.array([hS(self.K.T @ f) for f in self.Fu])
        self._lifted()

    # the lifted variables x = [e (3), z_0..z_N (3 each), v_0..v_{N-1} (2 each), a_0..a_N]
    @staticmethod
    def iz(k: int) -> slice:
        return slice(3 + 3 * k, 6 + 3 * k)

    @staticmethod
    def iv(k: int) -> slice:
        o = 3 + 3 * (N + 1)
        return slice(o + 2 * k, o + 2 * k + 2)

    @staticmethod
    def ia(k: int) -> int:
        return 3 + 3 * (N + 1) + 2 * N + k

    def _lifted(self) -> None:
        dim = 3 + 3 * (N + 1) + 2 * N + N + 1
        nS = len(self.gs)
        G, h, sc = [], [], []

        def block(r):
            M = np.zeros((r, dim))
            G.append(M)
            return M

        M = block(nS)  # e - z0 in a0 S
        M[:, :3] = self.Fs
        M[:, self.iz(0)] = -self.Fs
        M[:, self.ia(0)] = -self.gs
        h.append(np.zeros(nS))
        sc.append(np.full(nS, self.sscale))
        for k in range(N):
            for i in range(4):
                M = block(nS)
                M[:, self.iz(k)] = self.Fs @ (self.As[i] - self.A0)
                M[:, self.iv(k)] = self.Fs @ (self.Bs[i] - self.B0)
                M[:, self.ia(k)] = self.c[i]
                M[:, self.ia(k + 1)] = -self.gs
                h.append(-self.hw)
                sc.append(np.full(nS, self.sscale))
        for k in range(N + 1):
            M = block(6)
            M[:, self.iz(k)] = self.Fx
            M[:, self.ia(k)] = self.hx
            h.append(self.gx)
            sc.append(self.gx)
        for k in range(N):
            M = block(4)
            M[:, self.iv(k)] = self.Fu
            M[:, self.ia(k)] = self.hu
            h.append(self.gu)
            sc.append(np.abs(self.gu))
        M = block(nS)
        M[:, self.iz(N)] = self.Fs
        h.append(self.beta * self.gs)
        sc.append(np.full(nS, self.sscale))
        M = block(1)
        M[0, self.ia(N)] = 1.0
        h.append(np.array([self.abar]))
        sc.append(np.ones(1))
        M = block(N + 1)
        for k in range(N + 1):
            M[k, self.ia(k)] = -1.0
        h.append(np.zeros(N + 1))
        sc.append(np.ones(N + 1))
        self.G, self.h, self.scale = np.vstack(G), np.concatenate(h), np.concatenate(sc)
        E = np.zeros((3 * N, dim))
        for k in range(N):
            E[3 * k : 3 * k + 3, self.iz(k + 1)] = np.eye(3)
            E[3 * k : 3 * k + 3, self.iz(k)] = -self.A0
            E[3 * k : 3 * k + 3, self.iv(k)] = -self.B0
        self.E = E
        self.dim = dim

    def pack(self, e, z0, V, a):
        """The lifted vector of a plan (z rolled out with the centre system)."""
        x = np.zeros(self.dim)
        x[:3] = e
        z = np.array(z0, dtype=float)
        V = np.asarray(V, dtype=float).reshape(N, 2)
        for k in range(N + 1):
            x[self.iz(k)] = z
            if k < N:
                x[self.iv(k)] = V[k]
                z = self.A0 @ z + self.B0 @ V[k]
        x[self.ia(0) :] = a
        return x

    def violation(self, e, z0, V, a) -> float:
        """The plan's largest violation of the tube's rows, relative to each set's scale."""
        x = self.pack(e, z0, V, a)
        return float(np.max((self.G @ x - self.h) / self.scale))

    def extreme(self, d) -> np.ndarray:
        """The feasible state furthest along d (an LP over (e, plan))."""
        cost = np.zeros(self.dim)
        cost[:3] = -np.asarray(d, dtype=float)
        res = linprog(
            cost,
            A_ub=self.G,
            b_ub=self.h,
            A_eq=self.E,
            b_eq=np.zeros(self.E.shape[0]),
            bounds=(None, None),
            method="highs",
        )
        assert res.status == 0, res.message
        return np.asarray(res.x[:3])


@dataclass(frozen=True)
class Built:
    name: str
    ref: Reference
    m: TrackingModel
    d: ICDesign
    tube: TubeMPC  # the default, dual mode
    flat: TubeMPC  # dual_mode=False: the QP at every state
    ind: Indep
    boundary: np.ndarray  # extreme points of the feasible set (rows)


@functools.cache
def built(name: str) -> Built:
    ref, wb = REFS[name]
    m = tracking_model(
        reference_range(ref), dt=DT, e_max=(1, 1, 1), v_bounds=(0, 2), omega_bounds=wb
    )
    d = design_tracking_ic(m, N=N, Q=(1, 1, 0.5), R=(0.1, 0.1), directions=60)
    tube = TubeMPC(m, d, Q=QW, R=RW, N=N)
    flat = TubeMPC(m, d, Q=QW, R=RW, N=N, dual_mode=False)
    ind = Indep(ref, m, d.K, tube.S, tube.beta, tube.alpha_bar)
    rng = np.random.default_rng(7 if name == "circle" else 8)
    nd = 36 if name == "circle" else 18
    dirs = np.vstack(
        [
            d.Omega.vertices[:: max(1, len(d.Omega.vertices) // (nd // 2))][: nd // 2],
            rng.normal(size=(nd - nd // 2, 3)),
        ]
    )
    boundary = np.array([ind.extreme(v / np.linalg.norm(v)) for v in dirs])
    return Built(name, ref, m, d, tube, flat, ind, boundary)


@pytest.fixture(scope="module")
def circle() -> Built:
    return built("circle")


@pytest.fixture(scope="module", params=list(REFS))
def setup(request) -> Built:
    return built(request.param)


def exact_step(b: Built, e, t: float, u) -> tuple[np.ndarray, np.ndarray]:
    """The robot at error e against the reference at t, (v, omega) from the transformed u,
    one exact unicycle step: (e+ against the reference at t + dt, (v, omega))."""
    s = b.ref.sample(np.array([t, t + DT]))
    pose = pose_from_error(s.pose[0], e)
    vw = b.m.plant_inputs(e, float(s.v[0]), float(s.omega[0]), u)
    return robot_frame_error(unicycle_step(pose, vw, DT), s.pose[1]), vw


STATS: dict[str, float] = {}


@pytest.fixture(scope="module", autouse=True)
def report():
    """What the checks achieved, printed at the end (pytest -s)."""
    yield
    print("\n[tube MPC checks] " + ", ".join(f"{k}: {v:.4g}" for k, v in STATS.items()))


def bump(key: str, value: float = 1.0, how: str = "sum") -> None:
    if how == "sum":
        STATS[key] = STATS.get(key, 0.0) + value
    else:
        STATS[key] = max(STATS.get(key, -np.inf), value)


def check_tube_step(b: Built, ctrl: TubeMPC, e, t: float, r: TubeResult) -> np.ndarray:
    """One step in the tube mode, every claim checked; returns e+."""
    ind, m = b.ind, b.m
    assert not r.ancillary and r.status == "optimal", r.status
    V = np.asarray(r.u_plan).reshape(N, 2)
    a = np.asarray(r.alpha_plan)
    plan = ind.violation(e, r.z0, V, a)
    assert plan <= REL, f"the plan violates the tube's rows by {plan:.3g} at e = {e}"
    bump("plan violation (max)", plan, "max")
    # the applied input: v0 + K (e - z0), inside U
    np.testing.assert_allclose(r.u, V[0] + ind.K @ (e - r.z0), rtol=0, atol=1e-9)
    assert np.all(r.u >= ind.u_lo - IN_BOUNDS) and np.all(r.u <= ind.u_hi + IN_BOUNDS)
    e1, vw = exact_step(b, e, t, r.u)
    # (a) the plant's inputs inside their bounds
    (v_lo, v_hi), (w_lo, w_hi) = m.v_bounds, m.omega_bounds
    assert v_lo - IN_BOUNDS <= vw[0] <= v_hi + IN_BOUNDS, (vw, e)
    assert w_lo - IN_BOUNDS <= vw[1] <= w_hi + IN_BOUNDS, (vw, e)
    bump(
        "(v, omega) beyond bounds (max)",
        max(v_lo - vw[0], vw[0] - v_hi, w_lo - vw[1], vw[1] - w_hi),
        "max",
    )
    # (b) e+ in X
    assert np.all(np.abs(e1) <= ind.e_max + IN_BOUNDS), (e1, e)
    bump("e+ beyond X (max)", float(np.max(np.abs(e1) - ind.e_max)), "max")
    # (c) e+ in z_1 + alpha_1 S, z_1 = A_0 z_0 + B_0 v_0
    z1 = ind.A0 @ r.z0 + ind.B0 @ V[0]
    gap = float(np.max(ind.Fs @ (e1 - z1) - a[1] * ind.gs)) / ind.sscale
    assert gap <= REL, f"e+ outside z_1 + alpha_1 S by {gap:.3g} (e = {e}, t = {t})"
    bump("cross-section gap (max)", gap, "max")
    # (d) the shifted tube with the terminal step appended meets the rows at e+
    zN = ind.pack(e, r.z0, V, a)[ind.iz(N)]
    V1 = np.vstack([V[1:], ind.K @ zN])
    a1 = np.r_[a[1:], ind.abar]
    shifted = ind.violation(e1, z1, V1, a1)
    assert shifted <= REL, f"the shifted tube violates the rows by {shifted:.3g} at e+ = {e1}"
    bump("shifted-tube violation (max)", shifted, "max")
    bump(f"one-step checks ({b.name})")
    return e1


# --------------------------------------------------------------------------- 1. mismatch
def test_mismatch_bound_sound_and_tight(setup):
    """|(A_i - A_0) e + (B_i - B_0) u| per axis over X x U and the four corners: never above
    mismatch_bound, and equal to it (1e-9) at some vertex of X x U."""
    b = setup
    ind, m = b.ind, b.m
    bound = mismatch_bound(m)
    assert bound.shape == (3,)
    rng = np.random.default_rng(1)
    E = rng.uniform(-ind.e_max, ind.e_max, size=(20_000, 3))
    U = rng.uniform(ind.u_lo, ind.u_hi, size=(20_000, 2))
    # the vertices of X x U: 8 x 4
    VX = np.array(list(itertools.product(*[(-x, x) for x in ind.e_max])))
    VU = np.array(list(itertools.product(*zip(ind.u_lo, ind.u_hi, strict=True))))
    EV = np.repeat(VX, len(VU), axis=0)
    UV = np.tile(VU, (len(VX), 1))
    vertex_max = np.zeros(3)
    for A, B in zip(ind.As, ind.Bs, strict=True):
        dA, dB = A - ind.A0, B - ind.B0
        sampled = np.abs(E @ dA.T + U @ dB.T).max(axis=0)
        assert np.all(sampled <= bound + 1e-15), (sampled, bound)
        vertex_max = np.maximum(vertex_max, np.abs(EV @ dA.T + UV @ dB.T).max(axis=0))
    np.testing.assert_allclose(bound, vertex_max, rtol=0, atol=1e-9)
    # what the tube reports
    np.testing.assert_array_equal(b.tube.mismatch, bound)
    assert bound[0] > 10 * m.w_max[0]  # the docstring's point: far above W


# --------------------------------------------------------------------------- 2. rigid tube
def vertex_sum_extent(A, w, tol=1e-17, terms=100_000):
    """sum_t h_{A^t W}(+-e_k) (t < terms, or until A^t w falls below tol), each support the
    max over the box's vertices."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    VW = np.array(list(itertools.product(*[(-x, x) for x in w])))
    total_p, total_m = np.zeros(n), np.zeros(n)
    M = np.eye(n)
    for _ in range(terms):
        img = VW @ M.T  # rows: A^t w for each vertex w
        total_p += img.max(axis=0)
        total_m += (-img).max(axis=0)
        if np.max(np.abs(M)) * np.max(w) < tol:
            break
        M = A @ M
    return total_p, total_m


def test_rigid_tube_extent_against_minkowski_sums(setup):
    """The tube's A_K and w + mismatch: the extent equals the sum over t of the supports of
    A_K^t W from the box's vertices (1e-9), and the T-step partial sum equals one LP over
    the whole T-step Minkowski sum."""
    b = setup
    tube, ind = b.tube, b.ind
    A_K = ind.A0 + ind.B0 @ ind.K
    np.testing.assert_allclose(tube.A_K, A_K, rtol=0, atol=1e-14)
    w = ind.w + mismatch_bound(b.m)
    got = rigid_tube_extent(A_K, w)
    plus, minus = vertex_sum_extent(A_K, w)
    np.testing.assert_allclose(plus, minus, rtol=1e-12)  # the box is symmetric
    np.testing.assert_allclose(got, plus, rtol=1e-9)
    np.testing.assert_allclose(tube.rigid_extent, got, rtol=0, atol=0)
    assert tube.rigid_empty == bool(np.any(got >= ind.e_max))
    # the T-step Minkowski sum's support as one LP over (w_0..w_{T-1}) against the vertex sums
    T = 25
    Ms = [np.linalg.matrix_power(A_K, t) for t in range(T)]
    pT, _ = vertex_sum_extent(A_K, w, terms=T)
    for k in range(3):
        c = np.concatenate([-(Mt[k]) for Mt in Ms])
        res = linprog(c, bounds=[(-x, x) for _ in range(T) for x in w], method="highs")
        assert res.status == 0
        assert -res.fun == pytest.approx(pT[k], rel=1e-10)
        assert -res.fun <= got[k] * (1 + 1e-12)  # partial sums below the limit


@pytest.mark.parametrize("a", [0.0, 0.5, -0.5, 0.9, -0.95, 0.99])
def test_rigid_tube_extent_scalar_closed_form(a):
    """s+ = a s + w, |w| <= 0.3: the mRPI set is [-0.3/(1-|a|), 0.3/(1-|a|)]."""
    got = rigid_tube_extent([[a]], [0.3])
    assert got.shape == (1,)
    assert got[0] == pytest.approx(0.3 / (1 - abs(a)), rel=1e-10)
    assert got[0] <= 0.3 / (1 - abs(a)) * (1 + 1e-15)  # a partial sum: a lower bound


def test_rigid_tube_extent_non_normal():
    """A non-normal 2 x 2 system (|A^t| entrywise, not the eigenvalues, decides the sum)."""
    A = np.array([[0.9, 0.5], [0.0, 0.8]])
    w = np.array([0.1, 0.02])
    plus, _ = vertex_sum_extent(A, w)
    np.testing.assert_allclose(rigid_tube_extent(A, w), plus, rtol=1e-9)


@pytest.mark.parametrize(
    "A",
    [
        [[1.0]],
        [[-1.5]],
        [[1.01, 0.0], [0.0, 0.5]],
        [[0.0, -1.0], [1.0, 0.0]],  # |lambda| = 1, exactly in floating point
        [[0.5, 2.0], [0.0, 1.0]],
    ],
)
def test_rigid_tube_extent_unstable_raises(A):
    """Spectral radius >= 1 in floating point: a DimensionError naming stability."""
    with pytest.raises(DimensionError, match="stable"):
        rigid_tube_extent(A, np.full(len(A), 0.1))


def test_rigid_tube_extent_marginally_stable_raises():
    """A rotation has |lambda| = 1: the mRPI set is unbounded, the function should refuse."""
    A = [[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]]
    with pytest.raises(DimensionError, match="stable"):
        rigid_tube_extent(A, [0.1, 0.1])


def test_rigid_tube_extent_tail_is_within_its_documented_bound():
    """The docstring: a lower bound whose tail is about tol / (1 - rho) relative (here, for a
    scalar a, the exact extent is w / (1 - a))."""
    for a in (0.5, 0.99, 0.999):
        got = rigid_tube_extent([[a]], [0.3])[0]
        exact = 0.3 / (1 - a)
        assert got <= exact * (1 + 1e-15)
        assert (exact - got) / exact <= 10 * 1e-12 / (1 - a)
    # a slower contraction needs more terms than the default cap: a clear error, not a
    # silently short sum
    with pytest.raises(SolverError, match="did not settle"):
        rigid_tube_extent([[0.9999]], [0.3])


# --------------------------------------------------------------------------- the feasible set
def test_feasible_set_matches_independent_formulation(setup):
    """Our LP's extreme points: 0.999 of them is feasible for the tube, 1.001 not (the
    feasible sets agree), and the tube's sizes are the ones computed here."""
    b = setup
    tube, ind = b.tube, b.ind
    for e in b.boundary[:: 2 if b.name == "circle" else 1]:
        assert tube.is_feasible(0.999 * e), e
        assert not tube.is_feasible(1.001 * e), e
    assert tube.contraction == pytest.approx(float(np.max(ind.c / ind.gs)), rel=1e-9)
    assert tube.contraction < 1
    # the terminal cost: P of the DARE of the centre system
    P, A, B = tube.P, ind.A0, ind.B0
    res = A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(RW + B.T @ P @ B, B.T @ P @ A) + QW - P
    assert np.max(np.abs(res)) <= 1e-9 * np.max(np.abs(P))
    np.testing.assert_allclose(P, P.T, atol=1e-12)
    assert np.min(np.linalg.eigvalsh(P)) > 0


def test_feasible_set_bounds_enclose_the_independent_feasible_set(setup):
    """The inner polytope's vertices are feasible states of our own formulation (an LP with
    e fixed), the outer polytope's rows bound our formulation's support in their direction
    (its LP), and the volumes are ordered: inner <= outer, both inside X."""
    b = setup
    ind = b.ind
    bounds = b.tube.feasible_set_bounds(40)
    assert bounds.lps == 40 and not bounds.exact
    for v in bounds.inner.vertices:
        lo = np.full(ind.dim, -np.inf)
        hi = np.full(ind.dim, np.inf)
        lo[:3] = hi[:3] = v
        res = linprog(
            np.zeros(ind.dim),
            A_ub=ind.G,
            b_ub=ind.h + 1e-7 * ind.scale,
            A_eq=ind.E,
            b_eq=np.zeros(ind.E.shape[0]),
            bounds=list(zip(lo, hi, strict=True)),
            method="highs",
        )
        assert res.status == 0, (v, res.message)
    F, g = bounds.outer.F, bounds.outer.g
    for f, gi in zip(F, g, strict=True):
        assert float(ind.extreme(f) @ f) <= gi + 1e-9 * float(np.max(ind.e_max)), f
    v_in, v_out = bounds.volume
    assert 0 < v_in <= v_out <= float(np.prod(2 * ind.e_max))
    with pytest.raises(DimensionError, match="at least 6"):
        b.tube.feasible_set_bounds(5)


# --------------------------------------------------------------------------- 3. one step
def random_feasible(b: Built, count: int, rng) -> np.ndarray:
    """Random points of the feasible set: convex combinations of its extreme points, scaled
    by 0.96..1 towards the origin (the set is convex and holds 0)."""
    B = b.boundary
    out = []
    for _ in range(count):
        k = rng.integers(2, 4)
        idx = rng.choice(len(B), size=k, replace=False)
        lam = rng.dirichlet(np.ones(k))
        out.append(rng.uniform(0.96, 1.0) * lam @ B[idx])
    return np.array(out)


def test_one_step_guarantee_on_the_exact_unicycle(setup):
    """From feasible states at random reference times, every claim of the tube step holds
    for the exact unicycle, and the problem is feasible again at e+ (the controller solves,
    and for every 25th the phase-1 LP says so)."""
    b = setup
    ctrl = b.flat
    rng = np.random.default_rng(3 if b.name == "circle" else 4)
    before = STATS.get(f"one-step checks ({b.name})", 0.0)
    n = 0
    # closed loops (the QP at every step) from just inside the extreme points
    for e0 in b.boundary:
        e, t = 0.999 * e0, float(rng.uniform(0, 30))
        r = ctrl.control(e)
        for _ in range(30):
            e1 = check_tube_step(b, ctrl, e, t, r)
            n += 1
            r = ctrl.control(e1)  # raises InfeasibleError if not recursively feasible
            if n % 25 == 0:
                assert ctrl.is_feasible(e1)
            e, t = e1, t + DT
    # random points of the feasible set, one step each
    count = 10_000 if LONG else (500 if b.name == "circle" else 250)
    for e in random_feasible(b, count, rng):
        t = float(rng.uniform(0, 30))
        r = ctrl.control(e)
        e1 = check_tube_step(b, ctrl, e, t, r)
        n += 1
        r1 = ctrl.control(e1)
        assert r1.status == "optimal"
        if n % 25 == 0:
            assert ctrl.is_feasible(e1)
    assert STATS[f"one-step checks ({b.name})"] - before == n


# --------------------------------------------------------------------------- 4. closed loops
def test_closed_loops_from_feasible_states(circle):
    """60 starts (200 with ICMPC_LONG_CHECKS) in the feasible set outside Omega (just inside
    its extreme points, and random points), 150 steps with the default (dual-mode) tube: no infeasibility, e in X,
    (v, omega) in bounds; clearly inside Omega the input is K e; and how many reach Omega."""
    b = circle
    ind, m, d, tube = b.ind, b.m, b.d, b.tube
    assert isinstance(b.ref, Circle)
    rng = np.random.default_rng(11)
    Fo, go = normalized(np.asarray(d.Omega.F), np.asarray(d.Omega.g))

    def outside(E):
        return E[np.max(E @ Fo.T - go, axis=1) > 1e-9]

    loops = 200 if LONG else 60
    starts = outside(0.999 * b.boundary)
    starts = np.vstack(
        [starts, outside(random_feasible(b, 4 * loops + 600, rng))[: loops - len(starts)]]
    )
    assert len(starts) == loops
    reached = stayed = tube_steps = anc_steps = 0
    first_in: list[int] = []
    (v_lo, v_hi), (w_lo, w_hi) = m.v_bounds, m.omega_bounds
    v_r, w_r = ref_inputs(b.ref)
    for e0 in starts:
        # simulate_tracking starts at the reference's t = 0: a random phase stands for a
        # random reference time (the model, built on the ranges, is the same)
        ref = dataclasses.replace(b.ref, phase=float(rng.uniform(-np.pi, np.pi)))
        pose0 = pose_from_error(ref.sample(0.0).pose[0], e0)
        tr = simulate_tracking(tube, ref, pose0, steps=150, dt=DT, model=m, on_infeasible="raise")
        assert tr.infeasible_at is None and tr.steps == 150
        assert set(tr.status) == {"optimal"}
        assert np.all(np.abs(tr.error) <= ind.e_max + IN_BOUNDS)
        assert np.all((tr.u[:, 0] >= v_lo - IN_BOUNDS) & (tr.u[:, 0] <= v_hi + IN_BOUNDS))
        assert np.all((tr.u[:, 1] >= w_lo - IN_BOUNDS) & (tr.u[:, 1] <= w_hi + IN_BOUNDS))
        gap = np.max(tr.error @ Fo.T - go, axis=1)
        for k in range(150):
            if gap[k] < -1e-9:  # clearly inside Omega: the ancillary law
                anc_steps += 1
                e = tr.error[k]
                u = m.plant_inputs(e, v_r, w_r, ind.K @ e)
                np.testing.assert_allclose(tr.u[k], u, rtol=0, atol=1e-14)
            elif gap[k] > 1e-9:
                tube_steps += 1
        contains = np.asarray(d.Omega.contains(tr.error))
        if contains.any():
            reached += 1
            first = int(np.argmax(contains))
            first_in.append(first)
            stayed += bool(contains[first:].all())
    bump("closed loops (circle, starts outside Omega)", len(starts))
    bump("closed loops that reached Omega", reached)
    print(
        f"\n[closed loops] {len(starts)} starts outside Omega x 150 steps: reached Omega "
        f"{reached} (first at step {min(first_in, default=-1)}..{max(first_in, default=-1)}), "
        f"stayed {stayed}; tube-mode steps {tube_steps}, ancillary steps {anc_steps}"
    )
    assert reached == stayed  # Omega is invariant under K e on the exact unicycle


def test_closed_loop_tube_steps_meet_every_claim(circle):
    """The tube-mode steps of dual-mode loops from the boundary (before Omega), each checked
    like the one-step test, and the step after an ancillary one stays in Omega."""
    b = circle
    tube = b.tube
    rng = np.random.default_rng(12)
    Fo, go = normalized(np.asarray(b.d.Omega.F), np.asarray(b.d.Omega.g))
    for e0 in b.boundary:
        e, t = 0.999 * e0, float(rng.uniform(0, 30))
        for _ in range(20):
            r = tube.control(e)
            if r.ancillary:
                e1, _ = exact_step(b, e, t, r.u)
                assert np.all(e1 @ Fo.T - go <= REL), "left Omega under K e"
            else:
                e1 = check_tube_step(b, tube, e, t, r)
            e, t = e1, t + DT


# --------------------------------------------------------------------------- 5. cvxpy
@functools.cache
def cvx_problem(name: str):
    b = built(name)
    ind, tube = b.ind, b.tube
    ep = cp.Parameter(3)
    z = cp.Variable((N + 1, 3))
    v = cp.Variable((N, 2))
    a = cp.Variable(N + 1)
    cons = [z[k + 1] == ind.A0 @ z[k] + ind.B0 @ v[k] for k in range(N)]
    cons.append(ind.Fs @ (ep - z[0]) <= ind.gs * a[0])
    for k in range(N):
        for i in range(4):
            dA, dB = ind.As[i] - ind.A0, ind.Bs[i] - ind.B0
            cons.append(
                ind.Fs @ dA @ z[k] + ind.Fs @ dB @ v[k] + ind.c[i] * a[k] + ind.hw
                <= ind.gs * a[k + 1]
            )
    for k in range(N + 1):
        cons.append(ind.Fx @ z[k] + ind.hx * a[k] <= ind.gx)
    for k in range(N):
        cons.append(ind.Fu @ v[k] + ind.hu * a[k] <= ind.gu)
    cons += [ind.Fs @ z[N] <= tube.beta * ind.gs, a[N] <= tube.alpha_bar, a >= 0]
    Pm = 0.5 * (tube.P + tube.P.T)
    cost = sum(cp.quad_form(z[k], QW) + cp.quad_form(v[k], RW) for k in range(N))
    cost = cost + cp.quad_form(z[N], Pm) + tube.alpha_weight * cp.sum_squares(a)
    return cp.Problem(cp.Minimize(cost), cons), ep, z, v, a


def test_qp_against_cvxpy(setup):
    b = setup
    prob, ep, z, v, a = cvx_problem(b.name)
    rng = np.random.default_rng(5)
    states = np.vstack([0.999 * b.boundary[:5], random_feasible(b, 5, rng)])
    for e in states:
        r = b.flat.control(e)
        ep.value = e
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
        assert prob.status == "optimal", prob.status
        u_ref = v.value[0] + b.ind.K @ (e - z.value[0])
        assert r.cost == pytest.approx(prob.value, rel=1e-5)
        np.testing.assert_allclose(r.u, u_ref, rtol=0, atol=1e-4)
        bump("cvxpy: cost rel. difference (max)", abs(r.cost / prob.value - 1), "max")
        bump("cvxpy: u difference (max)", float(np.max(np.abs(r.u - u_ref))), "max")
        bump("cvxpy comparisons")
        np.testing.assert_allclose(r.z0, z.value[0], rtol=0, atol=1e-4)
        np.testing.assert_allclose(r.alpha_plan, a.value, rtol=0, atol=1e-4)
        # outside Omega the default controller solves the same QP
        if not b.d.Omega.contains(e):
            r2 = b.tube.control(e)
            assert not r2.ancillary
            np.testing.assert_array_equal(r2.u, r.u)


# --------------------------------------------------------------------------- 6. terminal set
def test_terminal_set_claim(setup):
    """At every vertex z of beta S (vertices by brute-force enumeration), alpha = alpha_bar,
    v = K z: every tube row holds with alpha+ = alpha_bar, A_K z stays in beta S,
    z + alpha_bar S in X and K z + alpha_bar K S in U. Plus sampled end-to-end steps."""
    b = setup
    ind, tube = b.ind, b.tube
    beta, abar = tube.beta, tube.alpha_bar
    assert beta > 0 and abar > 0
    Vs = brute_vertices(ind.Fs, ind.gs)
    assert len(Vs) >= 4
    Z = beta * Vs
    tol = REL * ind.sscale
    worst = -np.inf
    for A, B, c in zip(ind.As, ind.Bs, ind.c, strict=True):
        lhs = Z @ (ind.Fs @ (A - ind.A0 + (B - ind.B0) @ ind.K)).T + c * abar + ind.hw
        worst = max(worst, float(np.max(lhs - ind.gs * abar)))
    bump(f"terminal tube-row slack max ({b.name})", worst, "max")
    assert worst <= tol, f"a tube row fails at the terminal set by {worst:.3g}"
    A_K = ind.A0 + ind.B0 @ ind.K
    assert np.max(Z @ (ind.Fs @ A_K).T - beta * ind.gs) <= tol
    assert np.max(Z @ ind.Fx.T + abar * ind.hx - ind.gx) <= REL
    assert np.max(Z @ (ind.Fu @ ind.K).T + abar * ind.hu - ind.gu) <= REL
    # end to end: z in beta S, s in alpha_bar S, corner weights, w in W -> s+ in alpha_bar S
    rng = np.random.default_rng(9)
    for _ in range(400):
        zz = rng.dirichlet(np.ones(4)) @ Z[rng.choice(len(Z), 4, replace=False)]
        s = abar * (rng.dirichlet(np.ones(4)) @ Vs[rng.choice(len(Vs), 4, replace=False)])
        lam = rng.dirichlet(np.ones(4))
        w = rng.uniform(-ind.w, ind.w)
        sp = w + sum(
            li * ((A - ind.A0) @ zz + (B - ind.B0) @ ind.K @ zz + (A + B @ ind.K) @ s)
            for li, A, B in zip(lam, ind.As, ind.Bs, strict=True)
        )
        assert np.max(ind.Fs @ sp - abar * ind.gs) <= tol
    print(f"\n[{b.name}] beta = {beta:.6g}, alpha_bar = {abar:.9g}, worst row {worst:.3g}")


# --------------------------------------------------------------------------- 7. determinism
@functools.cache
def pool(name: str):
    """States (feasible outside Omega, inside Omega, infeasible) and the answers of a
    controller that solved nothing before each of them."""
    b = built(name)
    rng = np.random.default_rng(21)
    feas = [e for e in 0.999 * b.boundary if not b.d.Omega.contains(e)][:6]
    omega = list(0.5 * b.d.Omega.vertices[:4])
    infeas = list(1.05 * b.boundary[:4])
    E = np.array(feas + omega + infeas + list(random_feasible(b, 4, rng)))
    answers = []
    for e in E:
        fresh = TubeMPC(b.m, b.d, Q=QW, R=RW, N=N)
        try:
            r = fresh.control(e)
            answers.append((r.u.copy(), r.cost, r.ancillary))
        except InfeasibleError:
            answers.append(None)
    return E, answers


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(0, 17), min_size=1, max_size=8))
def test_same_input_whatever_was_solved_before(order):
    """Any sequence of states (feasible, in Omega, infeasible): each gives the input and cost,
    to the bit, of a fresh controller that solved nothing; infeasible ones raise."""
    b = built("circle")
    E, answers = pool("circle")
    assert sum(a is None for a in answers) >= 2 and sum(a is not None for a in answers) >= 8
    for i in order:
        i = i % len(E)
        want = answers[i]
        if want is None:
            with pytest.raises(InfeasibleError):
                b.tube.control(E[i])
            continue
        r = b.tube.control(E[i])
        np.testing.assert_array_equal(r.u, want[0])
        assert r.cost == want[1] and r.ancillary == want[2]


def test_ancillary_mode_gives_K_e(circle):
    """Strictly inside Omega: the ancillary result with u = K e, no plan; outside Omega the
    QP; with dual_mode=False the QP inside Omega too."""
    b = circle
    rng = np.random.default_rng(13)
    Fo, go = normalized(np.asarray(b.d.Omega.F), np.asarray(b.d.Omega.g))
    V = b.d.Omega.vertices
    for _ in range(200):
        e = rng.uniform(0.0, 0.999) * (rng.dirichlet(np.ones(3)) @ V[rng.choice(len(V), 3)])
        assert np.all(e @ Fo.T < go)
        r = b.tube.control(e)
        assert isinstance(r, TubeResult) and r.ancillary and r.status == "optimal"
        np.testing.assert_allclose(r.u, b.ind.K @ e, rtol=0, atol=1e-15)
        assert r.alpha_plan.size == 0
    # outside Omega (and feasible) the QP acts
    e = next(e for e in 0.999 * b.boundary if not b.d.Omega.contains(e))
    assert not b.tube.control(e).ancillary
    # without the dual mode the QP acts inside Omega too, where the tube is feasible
    e = 0.3 * V[0]
    r = b.flat.control(e)
    assert not r.ancillary and r.alpha_plan.size == N + 1


# --------------------------------------------------------------------------- 8. errors
def test_error_paths(circle):
    """Wrong model, wrong design, bad N, Q, alpha_weight; e outside X; e in X far outside
    the feasible set (a one-line InfeasibleError); malformed states."""
    b = circle
    m, d = b.m, b.d
    with pytest.raises(DimensionError, match="TrackingModel"):
        TubeMPC("model", d, QW, RW, N)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="TrackingModel"):
        TubeMPC(d, d, QW, RW, N)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="design"):
        TubeMPC(m, object(), QW, RW, N)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="design"):
        TubeMPC(m, dataclasses.replace(d, K=np.zeros((1, 2))), QW, RW, N)
    for bad in (0, -3, 2.5, True, "10", None):
        with pytest.raises(DimensionError, match="horizon"):
            TubeMPC(m, d, QW, RW, bad)  # type: ignore[arg-type]
    with pytest.raises(DimensionError):
        TubeMPC(m, d, np.eye(2), RW, N)
    with pytest.raises(DimensionError, match="alpha_weight"):
        TubeMPC(m, d, QW, RW, N, alpha_weight=0.0)
    for e in ([1.5, 0.0, 0.0], [0.0, -1.0 - 1e-6, 0.0], [0.0, 0.0, 3.0]):
        with pytest.raises(InfeasibleError, match="outside X"):
            b.tube.control(np.array(e))
        assert not b.tube.is_feasible(e)
    e = np.array([0.95, 0.95, -0.95])  # inside X, far outside the feasible set
    assert not b.tube.is_feasible(e)
    with pytest.raises(InfeasibleError) as info:
        b.tube.control(e)
    msg = str(info.value)
    assert "\n" not in msg and "no tube" in msg, msg
    for bad in ([0.1, 0.2], [np.nan, 0, 0], "abc"):
        with pytest.raises(DimensionError):
            b.tube.control(bad)  # type: ignore[arg-type]
    pose0 = pose_from_error(b.ref.sample(0.0).pose[0], e)
    with pytest.raises(InfeasibleError, match="step 0"):
        simulate_tracking(b.tube, b.ref, pose0, steps=5, dt=DT, model=m, on_infeasible="raise")


# --------------------------------------------------------------------------- discrepancies
def test_every_state_of_omega_is_handled_in_dual_mode(circle):
    """The dual mode acts 'inside the IC's Omega': Omega's own vertices are in Omega."""
    b = circle
    for v in b.d.Omega.vertices:
        assert b.d.Omega.contains(v)
        b.tube.control(v)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_copies_behave_as_the_original(circle, how):
    """InPlaceViews promises pickling (a Dask worker) and copy.deepcopy."""
    b = circle
    e = 0.999 * b.boundary[0]
    c = pickle.loads(pickle.dumps(b.tube)) if how == "pickle" else copy.deepcopy(b.tube)
    np.testing.assert_array_equal(c.control(e).u, b.tube.control(e).u)


def test_outer_bound_refuses_only_infeasible_states(circle):
    """``outer_directions``: a state outside the outer polytope is infeasible for the
    independent formulation (its own extreme points, 0.999 of them inside, are never refused),
    and the controller with the bound gives the same inputs as the one without it."""
    b = circle
    tube = TubeMPC(b.m, b.d, Q=QW, R=RW, N=N, outer_directions=40)
    inside = 0.999 * b.boundary
    for e in inside:
        assert not tube._outside_outer(e), e
        np.testing.assert_array_equal(tube.control(e).u, b.tube.control(e).u)
    rng = np.random.default_rng(11)
    refused = 0
    for e in rng.uniform(-1, 1, size=(60, 3)):
        if tube._outside_outer(e):
            refused += 1
            assert not b.flat.is_feasible(e), e  # the phase-1 LP agrees
            with pytest.raises(InfeasibleError, match="outer polytope"):
                tube.control(e)
    assert refused >= 20  # it does cut the LPs: most uniform starts are far out


def test_daqp_cycling_at_the_boundary_falls_back_to_the_phase1_point():
    """Two states of the study's line task (params.yaml's comparison section, N = 20) met in
    10^4 uniform starts (benchmarks/bench_sweep.py), where DAQP fails twice (it cycles, flag
    -2) although the phase-1 LP finds a tube: the controller returns the phase-1 point
    (status "feasible") instead of raising SolverError. The point is checked here on the
    tube's own rows, and the input is inside U."""
    import daqp

    from icmpc.params import merged, read_params_file
    from icmpc.sections.comparison import validate
    from icmpc.sections.ic_tracking import design_reference

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    q = validate(merged("comparison", read_params_file(os.path.join(root, "params.yaml"))))
    _, model, design = design_reference("line", q)
    tube = TubeMPC(model, design, np.diag(q["Q"]), np.diag(q["R"]), q["N"], outer_directions=60)
    lo, hi = model.U.vertices.min(axis=0), model.U.vertices.max(axis=0)
    for e in ([-0.25526444, 0.36084441, -0.2471745], [-0.2553228, -0.33888417, 0.40516338]):
        x = np.array(e)
        b = tube._rhs(x)
        flag = daqp.solve(
            tube._H, np.zeros(tube._dim), tube._G, b, np.full(b.shape, -1e30), primal_tol=1e-10
        )[2]
        t = tube._phase1_point(b)[0]
        assert t <= 1e-9  # feasible: a tube exists from x
        r = tube.control(x)
        if int(flag) not in (1, 2):  # the case of the fix (DAQP as installed here cycles)
            assert r.status == "feasible"
        assert np.all(r.u >= lo) and np.all(r.u <= hi)
        plan = np.r_[r.z0, r.u_plan, r.alpha_plan]
        nr = np.linalg.norm(tube._G, axis=1)
        assert np.max((tube._G @ plan - b) / nr) <= 1e-8
