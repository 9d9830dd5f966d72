"""Shared pieces of the controllers: results, solver choice, the per-step LP.

Controllers are configured once in their constructor and called per step with
``ctrl.control(x)``, which returns a small frozen result. Solvers are picked by a string;
the defaults live here, in one place.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, TypeVar

import daqp
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dgetrf as _dgetrf
from scipy.linalg.lapack import dgetrs as _dgetrs

from .. import _lp
from .._lp import solve_lp
from ..errors import DimensionError, InfeasibleError, SolverError

__all__ = [
    "DEFAULT_LP_SOLVER",
    "DEFAULT_QP_SOLVER",
    "LP_SOLVERS",
    "ControlResult",
    "ICResult",
    "InPlaceViews",
    "InputSet",
    "MPCResult",
    "MinkowskiResult",
    "StepLP",
    "StepQP",
    "VertexResult",
]

Array = NDArray[np.float64]

#: per-step LPs (interpolation, Minkowski and vertex control): DAQP, measured ~5 us here
DEFAULT_LP_SOLVER = "daqp"
#: MPC QPs through qpsolvers: DAQP was the fastest correct solver here (see bench_control)
DEFAULT_QP_SOLVER = "daqp"
LP_SOLVERS = ("daqp", "highs")
#: DAQP's primal feasibility tolerance for the per-step LPs (its default is 1e-6; the closed
#: loops are checked against their constraints to 1e-9)
PRIMAL_TOL = 1e-10

_BIG = 1e30
#: active sets whose factorization StepLP keeps (then it starts again: a bound on memory)
_POLISH_CACHE = 4096
_MISSING: Any = object()
_max_reduce = np.maximum.reduce  # ndarray.max without its Python-level wrapper
_TIGHT = ("primal_feasibility_tolerance", "dual_feasibility_tolerance")


class InPlaceViews:
    """Pickling (a Dask worker) and ``copy.deepcopy`` keep the views into arrays that a step
    fills in place: numpy copies a view as an array of its own, which would no longer see
    (or reach) its base, and the copy would compute with stale data. ``_views`` maps each
    view's attribute to (its base's attribute, the slice); ``_unpicklable`` names attributes
    rebuilt on demand (set to None in the copy, e.g. a solver's C object)."""

    _views: dict[str, tuple[str, slice]]
    _unpicklable: tuple[str, ...] = ()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for name in self._views:
            state.pop(name, None)
        for name in self._unpicklable:
            state[name] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        for name, (base, where) in self._views.items():
            setattr(self, name, getattr(self, base)[where])


@dataclass(frozen=True)
class ControlResult:
    """What every controller returns: the input, a status and the solve time [s]."""

    u: Array
    status: str = "optimal"
    solve_time: float = 0.0


@dataclass(frozen=True)
class VertexResult(ControlResult):
    """Vertex control (App. B): the gauge of x in C_N and the simplex used."""

    gauge: float = 0.0
    region: int = -1


@dataclass(frozen=True)
class MinkowskiResult(ControlResult):
    """Minkowski-norm control (App. C): the successor's gauge lambda."""

    gauge: float = 0.0


@dataclass(frozen=True)
class ICResult(ControlResult):
    """Interpolation control: coefficient c and the split x = r_v + r_o."""

    c: float = 0.0
    r_v: Array = field(default_factory=lambda: np.zeros(0))
    r_o: Array = field(default_factory=lambda: np.zeros(0))


_new_object = object.__new__


def ic_result(u: Array, solve_time: float, c: float, r_v: Array, r_o: Array) -> ICResult:
    """``ICResult(u=u, solve_time=solve_time, c=c, r_v=r_v, r_o=r_o)`` (status "optimal")
    without the frozen dataclass's per-field ``object.__setattr__`` calls: the same value
    (equal, same repr), built in about a sixth of the time (a per-step hot path)."""
    r = _new_object(ICResult)
    d = r.__dict__
    d["u"] = u
    d["status"] = "optimal"
    d["solve_time"] = solve_time
    d["c"] = c
    d["r_v"] = r_v
    d["r_o"] = r_o
    return r


_R = TypeVar("_R", bound=ControlResult)


def fast_result(cls: type[_R], **fields: object) -> _R:
    """``cls(**fields)`` for a result dataclass without ``__post_init__`` (all of them),
    every field given: the same value, without the frozen dataclass's per-field
    ``object.__setattr__`` (a per-step hot path)."""
    r = _new_object(cls)
    r.__dict__.update(fields)
    return r


@dataclass(frozen=True)
class MPCResult(ControlResult):
    """MPC: optimal cost V(x) (with the constant term) and the planned input errors."""

    cost: float = 0.0
    u_plan: Array = field(default_factory=lambda: np.zeros(0))


def check_state(x: ArrayLike, n: int, who: str) -> Array:
    """A finite state vector of length n (a copy), or a DimensionError naming the controller."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,):  # the hot path
        if not math.isfinite(sum(x.tolist()) if n <= 8 else float(np.add.reduce(x))):
            raise DimensionError(f"{who}.control got a state with NaN or inf: {x}")
        return x.copy()
    if isinstance(x, str | bytes):
        raise DimensionError(f"{who}.control expects a state of {n} numbers, got {x!r}")
    try:
        x_ = np.asarray(x, dtype=float).reshape(-1)
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{who}.control expects a state of {n} numbers, got {x!r}") from e
    if x_.shape != (n,):
        raise DimensionError(f"{who}.control expects a state of shape ({n},), got {np.shape(x)}")
    if not np.all(np.isfinite(x_)):
        raise DimensionError(f"{who}.control got a state with NaN or inf: {x_}")
    return x_


def check_solver(solver: str, choices: tuple[str, ...], kind: str) -> str:
    if solver not in choices:
        raise SolverError(
            f"unknown {kind} solver {solver!r}; installed and supported: {list(choices)}"
        )
    return solver


class StepLP(InPlaceViews):
    r"""An LP with fixed matrix and cost, solved per step for a new right-hand side:

    .. math::

        \min_z c^T z \quad \text{s.t.} \quad G z \le h, \quad lb \le z \le ub.

    DAQP (default) gets the bounds as simple bounds and keeps one workspace
    (``daqp.Model``): set up on the first call, then only the right-hand side is updated, which
    also warm-starts from the last active set (measured here: about 3 us per solve against 11
    us through ``daqp.solve``). HiGHS is the reference back end.

    ``reuse_vertex`` (off by default): first try the last step's optimal vertex for the new
    right-hand side, when it was certified unique (strictly complementary multipliers, which
    do not depend on the right-hand side): if it is still feasible to 1e-12 it is accepted
    and DAQP is not called (about 4 us less per step). Off by default because it changes
    results at the certificate's tolerance: where two vertices are both certified (a nearly
    degenerate optimum), the reused one can differ from DAQP's by ~1e-9 (measured: the
    tracking IC along the figure eight, 3e-9 in u from step 8), and skipping DAQP changes
    its warm start, hence which later steps fall back to HiGHS."""

    _unpicklable = ("_model",)  # DAQP's model: set up again on the first solve of a copy

    def __init__(
        self,
        c: Array,
        G: Array,
        lb: Array,
        ub: Array,
        solver: str = DEFAULT_LP_SOLVER,
        reuse_vertex: bool = False,
    ) -> None:
        self.solver = check_solver(solver, LP_SOLVERS, "LP")
        #: try the last step's unique optimal vertex before DAQP (see :meth:`solve`)
        self.reuse_vertex = reuse_vertex
        self.c = np.ascontiguousarray(c, dtype=float)
        self.G = np.ascontiguousarray(G, dtype=float)
        self.lb = np.asarray(lb, dtype=float)
        self.ub = np.asarray(ub, dtype=float)
        nb = self.c.shape[0]
        self._nb = nb
        self._lower = np.concatenate(
            [np.where(np.isfinite(self.lb), self.lb, -_BIG), np.full(G.shape[0], -_BIG)]
        )
        self._bu = np.concatenate(
            [np.where(np.isfinite(self.ub), self.ub, _BIG), np.zeros(G.shape[0])]
        )
        self._model: daqp.Model | None = None
        self._Gfull = np.vstack([np.eye(nb), self.G])  # simple bounds, then the rows
        self._lower_nb = self._lower[:nb]
        self._negc = -self.c
        #: how many solves were not certified by DAQP and went to HiGHS (a diagnostic)
        self.fallbacks = 0
        #: whether the last solve's optimum is certified unique (a strictly complementary
        #: vertex); False when unknown (HiGHS)
        self.last_unique = False
        self._polish_cache: dict[bytes, tuple[Any, ...] | None] = {}
        self._h_rows = self._bu[nb:]  # a view: the rows' right-hand side, set per solve
        self._views = {"_lower_nb": ("_lower", slice(0, nb)), "_h_rows": ("_bu", slice(nb, None))}
        # the finite simple bounds (index, lower, upper; +-_BIG where one side is infinite)
        bounded = np.flatnonzero(np.isfinite(self.lb) | np.isfinite(self.ub))
        self._bounds_f = [
            (int(i), float(self._lower[i]), float(self._bu[i])) for i in bounded.tolist()
        ]
        #: the active set of the last certified unique optimum (tried first next step)
        self._guess: tuple[Any, ...] | None = None

    def solve(self, h: Array) -> tuple[Array, float, int]:
        """Returns (z, solve time [s], exit flag: 1 optimal, -1 infeasible, else failure)."""
        t0 = time.perf_counter()
        if self.solver == "daqp":
            self._bu[self._nb :] = h
            if self._guess is not None:
                # the last step's optimal vertex, if it is still primal feasible, is still
                # optimal (its multipliers do not depend on h) and, strictly complementary,
                # the unique optimum: the point DAQP and the polish would return
                zg = self._vertex(self._guess)
                if zg is not None:
                    self.last_unique = True
                    return zg, time.perf_counter() - t0, 1
            if self._model is None:
                self._model = daqp.Model()
                self._model.settings = {"primal_tol": PRIMAL_TOL}
                ok, _ = self._model.setup(
                    np.zeros((self._nb, self._nb)), self.c, self.G, self._bu, self._lower
                )
                if ok < 0:
                    raise SolverError(f"DAQP could not set up the per-step LP (exit flag {ok})")
            else:
                self._model.update(bupper=self._bu)
            z, _, flag, info = self._model.solve()
            flag = int(flag)
            if flag == 2:  # DAQP's "soft optimal" is optimal for hard constraints here
                flag = 1
            certified = False
            self.last_unique = False
            if flag == 1:
                z, certified = self._polish(z, info["lam"], h)
            if not certified:
                # DAQP's "infeasible" near a boundary, a failure (cycling, a stalled warm
                # start), or an optimum its multipliers do not certify: decided cold by HiGHS
                if flag < 0 and flag != -1:
                    self._model = None
                self.fallbacks += 1
                z, flag = self.solve_cold(h)
        else:
            self.last_unique = False
            z, flag = self.solve_cold(h)
        return z, time.perf_counter() - t0, flag

    def _polish(self, z: Array, lam: Array, h: Array) -> tuple[Array, bool]:
        r"""Re-solve the optimal vertex from DAQP's active set (the constraints with nonzero
        multipliers) as a square linear system, and certify it: the warm-started iterates
        are feasible only to about 1e-9 and DAQP's LP mode (proximal iterations) can stop
        at a vertex that is optimal only to about 1e-9. The vertex is certified when it is
        feasible to 1e-12 (relative) and its own multipliers,
        :math:`\mu = -G_{act}^{-T} c`, have the signs of optimality (:math:`\ge 0` on
        upper bounds, :math:`\le 0` on lower bounds, to 1e-10). Returns (z, certified)."""
        # everything but the vertex itself depends only on the active set (which rows, which
        # at a lower bound): its LU, the multipliers and their verdict are computed once per
        # active set and kept (the same numbers as computing them anew: a pure cache)
        key = np.sign(lam).tobytes()
        entry = self._polish_cache.get(key, _MISSING)
        if entry is _MISSING:
            entry = self._active_set(lam)
            if len(self._polish_cache) >= _POLISH_CACHE:
                self._polish_cache.clear()
            self._polish_cache[key] = entry
        if entry is None:  # not a vertex, or a singular active set (degenerate vertex)
            return z, False
        zp = self._vertex(entry)
        if zp is None:
            return z, False
        ok, unique = entry[5], entry[6]
        self.last_unique = unique
        self._guess = entry if ok and unique and self.reuse_vertex else None
        return zp, ok

    def _vertex(self, entry: tuple[Any, ...]) -> Array | None:
        """The vertex of an active set (:meth:`_active_set`) for the current right-hand
        side, or None if it is not feasible to 1e-12 (relative)."""
        act, low_pos, low_idx, lu, piv = entry[:5]
        b = self._bu[act]
        if low_pos is not None:
            b[low_pos] = self._lower[low_idx]
        zp, _info = _dgetrs(lu, piv, b)
        tol = 1e-12 * (1.0 + max(map(abs, b.tolist())))  # = abs(b).max(), in floats
        # rows G z <= h, then the finite simple bounds (the infinite ones cannot be violated)
        w = self.G @ zp
        np.subtract(w, self._h_rows, out=w)
        if _max_reduce(w) > tol:
            return None
        if self._bounds_f:  # few finite bounds: plain floats (the same IEEE operations)
            zl = zp.tolist()
            for i, lo, hi in self._bounds_f:
                if zl[i] - hi > tol or lo - zl[i] > tol:
                    return None
        return np.asarray(zp, dtype=float)

    def _active_set(self, lam: Array) -> tuple[Any, ...] | None:
        """The part of :meth:`_polish` fixed by the active set of DAQP's multipliers ``lam``:
        (rows, positions and rows at a lower bound, LU and pivots of G_act, certified,
        unique), or None when the set is not a vertex or is singular."""
        act = lam.nonzero()[0]
        if act.size != self._nb:
            return None
        Ga = self._Gfull[act]
        low = lam[act] < 0  # active at a lower bound (lam < 0 in DAQP's convention)
        lu, piv, info = _dgetrf(Ga)  # LAPACK directly, one LU for both systems
        if info != 0:
            return None
        mu, info = _dgetrs(lu, piv, self._negc, trans=1)  # G_act^T mu = -c
        # signs of optimality: mu >= 0 on upper bounds, <= 0 on lower bounds; strictly
        # complementary (every active multiplier away from 0): the unique minimizer
        ms = float((mu * np.where(low, -1.0, 1.0)).min())
        low_pos = np.flatnonzero(low) if low.any() else None
        low_idx = act[low] if low.any() else None
        return act, low_pos, low_idx, lu, piv, ms >= -1e-10, ms > 1e-9

    def solve_cold(self, h: Array) -> tuple[Array, int]:
        """The same LP solved from scratch by HiGHS: the confirmation of a fast solver's
        "infeasible" (or failure) before it becomes a verdict. Returns (z, exit flag)."""
        hs = _lp._solver()
        for opt in _TIGHT:  # HiGHS' 1e-7 defaults would let c be off by ~1e-8 on a boundary
            hs.setOptionValue(opt, 1e-10)
        try:
            res = solve_lp(self.c, self.G, h, lb=self.lb, ub=self.ub)
        except SolverError:  # e.g. HiGHS' status "Unknown" on a degenerate boundary LP
            return np.zeros(self._nb), -3
        finally:
            for opt in _TIGHT:
                hs.setOptionValue(opt, 1e-7)
        flag = 1 if res.status == "optimal" else (-1 if res.status == "infeasible" else -3)
        return (res.x if res.x is not None else np.zeros(self._nb)), flag

    def require(self, flag: int, what: str) -> None:
        if flag == -1:
            raise InfeasibleError(what)
        if flag != 1:
            raise SolverError(f"{self.solver} failed (exit flag {flag}) on: {what}")


class StepQP(InPlaceViews):
    r"""A strictly convex QP with fixed Hessian and constraint matrix, solved per step for a
    new linear term and right-hand side:

    .. math::

        \min_z \tfrac12 z^T H z + f^T z \quad \text{s.t.} \quad G z \le h.

    Used to break ties between the many optimal points of a per-step LP (the interpolation
    LPs): the minimizer of a strictly convex cost over the LP's optimal face (slightly
    widened) is unique, so the same state gives the same input whatever was solved before,
    to the solver's tolerance. DAQP keeps one workspace (warm start from the last active set,
    which cannot change a unique minimizer); a failure is retried cold once."""

    _unpicklable = ("_model",)

    def __init__(self, H: Array, G: Array) -> None:
        self.H = np.ascontiguousarray(H, dtype=float)
        self.G = np.ascontiguousarray(G, dtype=float)
        self._lower = np.full(self.G.shape[0], -_BIG)
        self._model: daqp.Model | None = None
        self._views = {}  # none; the DAQP model is rebuilt in a copy

    def _setup(self, f: Array, h: Array) -> daqp.Model:
        model = daqp.Model()
        model.settings = {"primal_tol": PRIMAL_TOL}
        ok, _ = model.setup(self.H, f, self.G, h, self._lower)
        if ok < 0:
            raise SolverError(f"DAQP could not set up the tie-break QP (exit flag {ok})")
        return model

    def solve(self, f: Array, h: Array) -> tuple[Array, int]:
        """Returns (z, exit flag: 1 optimal, else failure)."""
        f = np.ascontiguousarray(f, dtype=float)
        h = np.ascontiguousarray(h, dtype=float)
        for attempt in range(2):
            if self._model is None or attempt == 1:
                self._model = self._setup(f, h)
            else:
                self._model.update(f=f, bupper=h)
            z, _, flag, _ = self._model.solve()
            if int(flag) in (1, 2):
                return np.asarray(z, dtype=float), 1
            self._model = None
        return np.zeros(self.H.shape[0]), int(flag)


class InputSet:
    r"""The input set :math:`U = \{u : F_u u \le g_u\}` (origin inside) and the last line
    of defence of every controller: :meth:`admissible` returns an input that satisfies
    :math:`F_u u \le g_u` exactly (to rounding, far below 1e-12), whatever the solver's
    tolerance left. A box is clipped (the Euclidean projection); another polytope is scaled
    towards the origin, :math:`u / \max(1, \max_j F_{u,j} u / g_{u,j})`. The change is of the
    order of the solver tolerance (about 1e-10)."""

    def __init__(self, F: Array, g: Array) -> None:
        F = np.asarray(F, dtype=float)
        g = np.asarray(g, dtype=float)
        if g.size == 0 or np.min(g) <= 0:
            raise DimensionError("the input set U must contain the origin in its interior")
        self._Fg = F / g[:, None]
        nz = np.abs(F) > 0
        self.m = F.shape[1]
        self._box: tuple[Array, Array] | None = None
        if np.all(nz.sum(axis=1) == 1):  # an axis-aligned box (or a half-box)
            lo = np.full(self.m, -np.inf)
            hi = np.full(self.m, np.inf)
            for row, gj in zip(F, g, strict=True):
                k = int(np.flatnonzero(row)[0])
                bound = gj / row[k]
                if row[k] > 0:
                    hi[k] = min(hi[k], bound)
                else:
                    lo[k] = max(lo[k], bound)
            self._box = (lo, hi)
            self._bounds = list(zip(lo.tolist(), hi.tolist(), strict=True))

    def admissible(self, u: Array) -> Array:
        """u itself when it is in U, else its projection (box) or scaling (polytope)."""
        if self._box is not None:
            vals = u.tolist()  # plain floats: far cheaper than numpy for a few inputs
            for v, (a, b) in zip(vals, self._bounds, strict=True):
                if not a <= v <= b:
                    break
            else:
                return u
            return np.array(
                [min(max(v, a), b) for v, (a, b) in zip(vals, self._bounds, strict=True)]
            )
        gam = float(np.max(self._Fg @ u))
        if gam <= 1.0:
            return u
        v = u / gam
        while float(np.max(self._Fg @ v)) > 1.0:  # rounding: step inside by one ulp
            v = v * (1.0 - 2.0**-52)
        return v
