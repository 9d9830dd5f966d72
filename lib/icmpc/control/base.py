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
#: DAQP solves StepLP's LP regularized, min c'z + (LP_REG / 2) |z|^2 (exact for a small
#: enough weight: an optimum of the LP, certified as such by the polish). Against DAQP's own
#: LP mode (proximal iterations), measured along closed loops: the Minkowski variant's DAQP
#: answers needed HiGHS 2 times in 305 steps instead of 0, its p99 fell from 190 to 95 us
LP_REG = 1e-6
#: StepLP reuses the last vertex only if every active multiplier is this far from 0 ...
REUSE_DUAL = 1e-7
#: ... and every inactive constraint has at least this slack (relative to the data's scale)
REUSE_SLACK = 1e-9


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


@dataclass(slots=True)
class _ActiveSet:
    """What :meth:`StepLP._polish` keeps of one active set (it does not depend on the
    right-hand side): the rows, which are at a lower bound, the factorization, the
    multipliers' verdict and, for a parametric LP, the vertex and the constraints' residuals
    as affine functions of the parameter x."""

    act: NDArray[np.intp]
    low_pos: NDArray[np.intp] | None
    low_idx: NDArray[np.intp] | None
    face: bool  # fewer active constraints than variables: an optimal face
    ok: bool  # the multipliers certify optimality
    unique: bool = False  # strictly complementary: the unique minimizer
    margin: bool = False  # multipliers at least REUSE_DUAL from 0: may be reused
    lu: Array | None = None  # LU of G_act and its pivots (a vertex)
    piv: NDArray[np.int32] | None = None
    #: a parametric LP's (R1, R0, Z1, Z0): the check rows' residuals R0 + R1 x (the active
    #: rows set to -BIG) and the vertex Z0 + Z1 x on the critical region
    affine: tuple[Array, Array, Array, Array] | None = None


class StepLP(InPlaceViews):
    r"""An LP with fixed matrix and cost, solved per step for a new right-hand side:

    .. math::

        \min_z c^T z \quad \text{s.t.} \quad G z \le h, \quad lb \le z \le ub,

    and, for the controllers, a *parametric* LP: :math:`h = h_0 + H_x x` for the state x
    (``h0``, ``Hx`` given; call ``solve(h, x)``).

    DAQP (default) gets the bounds as simple bounds and keeps one workspace
    (``daqp.Model``): set up on the first call, then only the right-hand side is updated, which
    also warm-starts from the last active set. HiGHS is the reference back end.

    DAQP's answer is polished (:meth:`_polish`): the vertex of its active set is solved anew
    and certified by its own multipliers (the KKT conditions); an optimal face that is not a
    vertex (fewer active constraints than variables) is certified by a least-squares dual,
    with DAQP's point projected onto it. A warm start that ends uncertified is repeated cold
    once; only what DAQP does not certify even then goes to HiGHS, cold.

    For a parametric LP the polish is affine in x: on the critical region of an active set
    the vertex is :math:`z = Z_0 + Z_1 x` and the constraints' residuals are
    :math:`R_0 + R_1 x`, both computed once per active set and kept (one small product per
    step instead of a solve and a product with G).

    ``reuse_regions`` (parametric LPs; 0, off, by default): the critical regions of the last
    ``reuse_regions`` distinct optimal vertices are kept and tried before DAQP (partial
    enumeration, Pannocchia, Rawlings and Wright, 2007). A region is kept when its vertex was
    the unique optimum with a clear dual margin (every active multiplier, weighed by its
    row's norm against :math:`|c|_\infty`, at least ``REUSE_DUAL`` from 0; they do not
    depend on x); it is used when every inactive
    constraint keeps a slack of at least ``REUSE_SLACK`` (relative) at the new x. Then x is
    strictly inside that region and its vertex is the LP's unique optimum: the point DAQP
    followed by the polish would return, to the bit (the polish evaluates the same affine
    map of the same active set), and at most one region can hold x so. Near a region's
    boundary DAQP decides as before, so the input depends on the state alone, not on what
    was solved before (``tests/test_steplp_fast.py`` checks it bit for bit). One product
    tests all kept regions. It pays where a loop stays in a few regions for several steps
    (the median step is then a hit): measured along closed loops
    (``benchmarks/bench_control.py``), the lifted improved IC went from about 20 to 13 us
    per step with one region, the Minkowski variant from 21 to 14 us with four; Algorithm 1
    and the tracking IC got slower (their loops change region nearly every step), so they
    keep it off.

    DAQP is warm-started from its last solve: after steps answered from the table, that is
    an older state, and its LP mode then needed more HiGHS fallbacks (the Minkowski variant:
    11 in 305 steps); the regularized form (``LP_REG``) needed none.
    """

    _unpicklable = ("_model",)  # DAQP's model: set up again on the first solve of a copy

    def __init__(
        self,
        c: Array,
        G: Array,
        lb: Array,
        ub: Array,
        solver: str = DEFAULT_LP_SOLVER,
        reuse_regions: int = 0,
        h0: Array | None = None,
        Hx: Array | None = None,
    ) -> None:
        self.solver = check_solver(solver, LP_SOLVERS, "LP")
        if not isinstance(reuse_regions, int) or reuse_regions < 0:
            raise DimensionError(
                f"reuse_regions must be a whole number >= 0 (0: off), got {reuse_regions!r}"
            )
        #: how many critical regions are tried before DAQP (see the class docstring)
        self.reuse_regions = reuse_regions
        self.c = np.ascontiguousarray(c, dtype=float)
        self.G = np.ascontiguousarray(G, dtype=float)
        self.lb = np.asarray(lb, dtype=float)
        self.ub = np.asarray(ub, dtype=float)
        nb = self.c.shape[0]
        nr = self.G.shape[0]
        self._nb = nb
        self._lower = np.concatenate(
            [np.where(np.isfinite(self.lb), self.lb, -_BIG), np.full(nr, -_BIG)]
        )
        self._bu = np.concatenate([np.where(np.isfinite(self.ub), self.ub, _BIG), np.zeros(nr)])
        self._model: daqp.Model | None = None
        self._Gfull = np.vstack([np.eye(nb), self.G])  # simple bounds, then the rows
        self._negc = -self.c
        # the multipliers' tests are relative to the data's scale: a multiplier mu_i of row
        # G_i weighs mu_i |G_i|_inf against |c|_inf in the stationarity c + G_act^T mu = 0,
        # so a row scaled by 1e-4 or a cost scaled by 1e5 leaves every verdict as it was
        self._gnorm = np.abs(self._Gfull).max(axis=1)
        self._gnorm[self._gnorm == 0] = 1.0
        cn = float(np.abs(self.c).max(initial=0.0))
        self._cn = cn if cn > 0 else 1.0
        #: how many solves were not certified by DAQP and went to HiGHS (a diagnostic)
        self.fallbacks = 0
        #: how many solves reused the last vertex without calling DAQP (a diagnostic)
        self.reused = 0
        #: how many solves DAQP repeated cold after its warm start was not certified
        self.cold_retries = 0
        #: whether the last solve's optimum is certified unique (a strictly complementary
        #: vertex); False when unknown (HiGHS)
        self.last_unique = False
        self._polish_cache: dict[bytes, _ActiveSet | None] = {}
        self._h_rows = self._bu[nb:]  # a view: the rows' right-hand side, set per solve
        self._views = {"_h_rows": ("_bu", slice(nb, None))}
        # the finite simple bounds (index, lower, upper; +-_BIG where one side is infinite)
        bounded = np.flatnonzero(np.isfinite(self.lb) | np.isfinite(self.ub))
        self._bounds_f = [
            (int(i), float(self._lower[i]), float(self._bu[i])) for i in bounded.tolist()
        ]
        #: the critical regions tried before DAQP (newest first), and their residual maps
        #: stacked (R1 over every region's check rows, R0 beside it): one product tests all
        self._table: list[_ActiveSet] = []
        self._R1s = np.zeros((0, 0))
        self._R0s = np.zeros(0)
        self._param: tuple[Array, Array] | None = None
        if (h0 is None) != (Hx is None):
            raise DimensionError("a parametric StepLP needs both h0 and Hx")
        if h0 is not None and Hx is not None:
            h0_ = np.asarray(h0, dtype=float).reshape(nr)
            Hx_ = np.asarray(Hx, dtype=float).reshape(nr, -1)
            self._param = (h0_, Hx_)
            # the check rows: G z <= h, then z_i <= ub_i and -z_i <= -lb_i for the finite
            # bounds; their right-hand side's constant part and its x part
            eye = np.eye(nb)
            fin_u = np.flatnonzero(np.isfinite(self.ub))
            fin_l = np.flatnonzero(np.isfinite(self.lb))
            self._Gc = np.vstack([self.G, eye[fin_u], -eye[fin_l]])
            self._hc0 = np.concatenate([h0_, self.ub[fin_u], -self.lb[fin_l]])
            self._Hc = np.vstack([Hx_, np.zeros((fin_u.size + fin_l.size, Hx_.shape[1]))])
            # the check rows of each variable's (upper, lower) bound, for the active mask
            self._check_of = {nb + j: j for j in range(nr)}
            self._check_of.update({int(i): nr + k for k, i in enumerate(fin_u.tolist())})
            self._check_low = {int(i): nr + fin_u.size + k for k, i in enumerate(fin_l.tolist())}
            # the scale of the data: |h| <= a0 + a1 max|x| (tolerances are relative to it)
            self._a0 = float(np.abs(self._hc0).max(initial=0.0))
            self._a1 = float(np.abs(Hx_).sum(axis=1).max(initial=0.0))
            # the right-hand side of the active rows: constant and x parts (bounds included)
            self._bfull0 = np.concatenate([np.where(np.isfinite(self.ub), self.ub, _BIG), h0_])
            self._lfull0 = self._lower.copy()
            self._Bx = np.vstack([np.zeros((nb, Hx_.shape[1])), Hx_])

    def solve(self, h: Array, x: Array | None = None) -> tuple[Array, float, int]:
        """Returns (z, solve time [s], exit flag: 1 optimal, -1 infeasible, else failure).
        For a parametric LP give x too (h must be h0 + Hx x): the polish is then affine in
        x and the last vertex is reused where x is strictly inside its region."""
        t0 = time.perf_counter()
        if self.solver == "daqp":
            scale = 0.0
            if x is not None and self._param is not None:
                scale = 1.0 + self._a0 + self._a1 * max(map(abs, x.tolist()), default=0.0)
                if self._table:
                    # a kept vertex whose critical region holds x strictly: the unique
                    # optimum, the point DAQP and the polish would return (at most one
                    # region can hold x strictly, so the order of the table does not matter)
                    r = self._R1s @ x
                    r += self._R0s
                    k = len(self._table)
                    thr = -REUSE_SLACK * scale
                    hit = -1
                    if k == 1:
                        hit = 0 if _max_reduce(r) <= thr else -1
                    else:
                        for i, v in enumerate(_max_reduce(r.reshape(k, -1), axis=1).tolist()):
                            if v <= thr:
                                hit = i
                                break
                    if hit >= 0:
                        aff = self._table[hit].affine
                        if aff is not None:
                            self.last_unique = True
                            self.reused += 1
                            z = aff[2] @ x
                            z += aff[3]
                            return z, time.perf_counter() - t0, 1
            else:
                x = None
            self._bu[self._nb :] = h  # DAQP's upper bounds (not needed for a kept vertex)
            self.last_unique = False
            warm = self._model is not None
            z, flag, certified = self._daqp(h, x, scale, cold=not warm)
            if not certified and warm:
                # a warm start that stalled, cycled or stopped short of a certified optimum:
                # DAQP once more from scratch (some 30 us, against some 300 us for HiGHS)
                self.cold_retries += 1
                z, flag, certified = self._daqp(h, x, scale, cold=True)
            if not certified:
                # DAQP's "infeasible" near a boundary, a failure, or an optimum its
                # multipliers do not certify, even cold: decided cold by HiGHS
                self.fallbacks += 1
                z, flag, lams = self._highs(h)
                # HiGHS' answer polished like DAQP's, by the active set of its duals, else by
                # the vertex of its basis (on a nearly degenerate LP the duals can leave out a
                # constraint whose multiplier is below HiGHS' tolerance, and the face they
                # give does not certify): a certified vertex is then the same point, to the
                # bit, as a DAQP solve that ends on that active set
                for lam in lams if flag == 1 else ():
                    zp, certified = self._polish(z, lam, x, scale)
                    if certified:
                        z = zp
                        break
        else:
            self.last_unique = False
            z, flag = self.solve_cold(h)
        return z, time.perf_counter() - t0, flag

    def _daqp(self, h: Array, x: Array | None, scale: float, cold: bool) -> tuple[Array, int, bool]:
        """DAQP on the kept workspace (``cold``: a new one, no warm start), its answer
        polished: (z, exit flag, certified). A workspace that failed is dropped."""
        if cold or self._model is None:
            self._model = daqp.Model()
            self._model.settings = {"primal_tol": PRIMAL_TOL}
            ok, _ = self._model.setup(
                LP_REG * np.eye(self._nb), self.c, self.G, self._bu, self._lower
            )
            if ok < 0:
                raise SolverError(f"DAQP could not set up the per-step LP (exit flag {ok})")
        else:
            self._model.update(bupper=self._bu)
        z, _, flag, info = self._model.solve()
        flag = int(flag)
        if flag == 2:  # DAQP's "soft optimal" is optimal for hard constraints here
            flag = 1
        if flag == 1:
            z, certified = self._polish(z, info["lam"], x, scale)
            return z, flag, certified
        if flag != -1:
            self._model = None  # cycling or another failure: no warm start from it
        return z, flag, False

    def _polish(
        self, z: Array, lam: Array, x: Array | None = None, scale: float = 0.0
    ) -> tuple[Array, bool]:
        r"""Re-solve the optimum from DAQP's active set (the constraints with nonzero
        multipliers) and certify it: the warm-started iterates are feasible only to about
        1e-9 and DAQP's LP mode (proximal iterations) can stop at a point that is optimal
        only to about 1e-9.

        A vertex (as many independent active constraints as variables) is solved as a
        square linear system (for a parametric LP, evaluated as the affine map of x kept
        for the active set). An optimal face (fewer) gets DAQP's point projected onto its
        affine hull, :math:`z + G_{act}^T (G_{act} G_{act}^T)^{-1} (b_{act} - G_{act} z)`.
        The point is certified when it is feasible to 1e-12 (relative to the data's scale)
        and the active constraints' multipliers, :math:`G_{act}^T \mu = -c` (exact for a
        vertex, least squares with a residual below :math:`10^{-12} |c|_\infty` for a
        face), have the signs of optimality (:math:`\ge 0` on upper bounds, :math:`\le 0`
        on lower bounds, to 1e-10, each weighed by its row's norm against
        :math:`|c|_\infty`). Returns (z, certified); ``last_unique`` is set for a strictly
        complementary vertex only."""
        # everything but the point itself depends only on the active set: computed once per
        # active set and kept (the same numbers as computing them anew: a pure cache)
        key = np.sign(lam).tobytes()
        entry = self._polish_cache.get(key, _MISSING)
        if entry is _MISSING:
            entry = self._active_set(lam)
            if len(self._polish_cache) >= _POLISH_CACHE:
                self._polish_cache.clear()
            self._polish_cache[key] = entry
        if entry is None:  # a singular active set, or multipliers that certify nothing
            return z, False
        if entry.face:
            zp = self._face_point(entry, z)
            return (z, False) if zp is None else (zp, True)
        aff = entry.affine
        if x is not None and aff is not None:
            r = aff[0] @ x
            r += aff[1]
            rmax = _max_reduce(r)
            if rmax > 1e-12 * scale:
                return z, False
            zp = aff[2] @ x
            zp += aff[3]
            if entry.margin and self.reuse_regions and all(e is not entry for e in self._table):
                self._remember(entry)
        else:
            zv = self._vertex(entry)
            if zv is None:
                return z, False
            zp = zv
        self.last_unique = entry.unique
        return zp, entry.ok

    def _remember(self, entry: _ActiveSet) -> None:
        """Put a certified, clearly unique vertex's region first in the table (the oldest
        leaves beyond ``reuse_regions``), and stack the table's residual maps."""
        self._table = [entry, *self._table][: self.reuse_regions]
        affs = [e.affine for e in self._table if e.affine is not None]
        self._R1s = np.ascontiguousarray(np.vstack([a[0] for a in affs]))
        self._R0s = np.ascontiguousarray(np.concatenate([a[1] for a in affs]))

    def _rhs(self, entry: _ActiveSet) -> Array:
        """The active constraints' right-hand side for the current h (a new array)."""
        b = self._bu[entry.act]
        if entry.low_pos is not None:
            b[entry.low_pos] = self._lower[entry.low_idx]
        return b

    def _feasible(self, zp: Array, b: Array) -> bool:
        """Whether zp is feasible to 1e-12 relative to the scale 1 + max|b| of the active
        right-hand side b."""
        w = self.G @ zp
        np.subtract(w, self._h_rows, out=w)
        tol = 1e-12 * (1.0 + max(map(abs, b.tolist())))
        if _max_reduce(w) > tol:
            return False
        if self._bounds_f:  # few finite bounds: plain floats (the same IEEE operations)
            zl = zp.tolist()
            for i, lo, hi in self._bounds_f:
                if zl[i] - hi > tol or lo - zl[i] > tol:
                    return False
        return True

    def _vertex(self, entry: _ActiveSet) -> Array | None:
        """The vertex of an active set for the current right-hand side, or None if it is
        not feasible to 1e-12 (relative)."""
        b = self._rhs(entry)
        zp, _info = _dgetrs(entry.lu, entry.piv, b)
        return np.asarray(zp, dtype=float) if self._feasible(zp, b) else None

    def _face_point(self, entry: _ActiveSet, z: Array) -> Array | None:
        """DAQP's point projected onto the affine hull of an optimal face, or None if the
        projection is not feasible to 1e-12 (relative)."""
        b = self._rhs(entry)
        Ga = self._Gfull[entry.act]
        d = np.linalg.lstsq(Ga, b - Ga @ z, rcond=None)[0]  # the least-norm correction
        zp = np.asarray(z + d, dtype=float)
        return zp if self._feasible(zp, b) else None

    def _active_set(self, lam: Array) -> _ActiveSet | None:
        """The part of :meth:`_polish` fixed by the active set of DAQP's multipliers
        ``lam``, or None when the set is singular or its multipliers do not certify an
        optimum."""
        act = lam.nonzero()[0]
        nb = self._nb
        if act.size > nb or act.size == 0:
            return None
        Ga = self._Gfull[act]
        low = lam[act] < 0  # active at a lower bound (lam < 0 in DAQP's convention)
        sgn = np.where(low, -1.0, 1.0)
        low_pos = np.flatnonzero(low) if low.any() else None
        low_idx = act[low] if low.any() else None
        w = sgn * self._gnorm[act] / self._cn  # the multipliers' signs and weights
        if act.size < nb:
            # a face: the multipliers by least squares (QR/SVD: no squared condition
            # number), G_act^T mu = -c, certified only if the residual vanishes to 1e-12
            # relative (a constraint left out of the active set leaves a residual of its
            # weighted multiplier: one of 1e-10 |c| would move the optimum along a wide
            # face) and the signs are right
            mu, _, rank, _ = np.linalg.lstsq(Ga.T, self._negc, rcond=None)
            if rank < act.size:
                return None
            res = float(np.abs(Ga.T @ mu - self._negc).max())
            if res > 1e-12 * self._cn or float((mu * w).min()) < -1e-10:
                return None
            return _ActiveSet(act=act, low_pos=low_pos, low_idx=low_idx, face=True, ok=True)
        lu, piv, info = _dgetrf(Ga)  # LAPACK directly, one LU for both systems
        if info != 0:
            return None
        mu, info = _dgetrs(lu, piv, self._negc, trans=1)  # G_act^T mu = -c
        # signs of optimality: mu >= 0 on upper bounds, <= 0 on lower bounds; strictly
        # complementary (every active multiplier away from 0): the unique minimizer; each
        # weighed by its row's norm against |c| (relative to the data's scale)
        ms = float((mu * w).min())
        e = _ActiveSet(
            act=act,
            low_pos=low_pos,
            low_idx=low_idx,
            lu=lu,
            piv=piv,
            face=False,
            ok=ms >= -1e-10,
            unique=ms > 1e-9,
            margin=ms >= REUSE_DUAL,
        )
        if self._param is not None:
            # the vertex on its critical region: z = Z0 + Z1 x, from b_act = b0 + Bx x
            b0 = self._bfull0[act]
            if low_pos is not None:
                b0[low_pos] = self._lfull0[low_idx]
                Bxa = self._Bx[act].copy()
                Bxa[low_pos] = 0.0  # a lower bound of a variable does not depend on x
            else:
                Bxa = self._Bx[act]
            Z0, _ = _dgetrs(lu, piv, b0)
            Z1, _ = _dgetrs(lu, piv, np.ascontiguousarray(Bxa))
            # the residuals of the check rows, Gc z - hc: R0 + R1 x, with the active rows
            # (zero, but for rounding) set far below any tolerance
            R0 = self._Gc @ Z0 - self._hc0
            R1 = self._Gc @ Z1 - self._Hc
            done = [
                self._check_low[i] if is_low else self._check_of[i]
                for i, is_low in zip(act.tolist(), low.tolist(), strict=True)
                if (self._check_low if is_low else self._check_of).get(i) is not None
            ]
            R0[done] = -_BIG
            R1[done] = 0.0
            c_ = np.ascontiguousarray
            e.affine = (c_(R1), c_(R0), c_(Z1), c_(Z0))
        return e

    def solve_cold(self, h: Array) -> tuple[Array, int]:
        """The same LP solved from scratch by HiGHS: the confirmation of a fast solver's
        "infeasible" (or failure) before it becomes a verdict. Returns (z, exit flag)."""
        z, flag, _ = self._highs(h)
        return z, flag

    def _highs(self, h: Array) -> tuple[Array, int, list[Array]]:
        """:meth:`solve_cold` with active sets for the polish, as multiplier patterns in
        DAQP's convention (bounds, then rows; positive at an upper bound, negative at a
        lower one): from HiGHS' duals (zero below 1e-12 relative), then from its basis (the
        nonbasic rows and bounds: a vertex), when it is one."""
        hs = _lp._solver()
        for opt in _TIGHT:  # HiGHS' 1e-7 defaults would let c be off by ~1e-8 on a boundary
            hs.setOptionValue(opt, 1e-10)
        try:
            try:
                res = solve_lp(self.c, self.G, h, lb=self.lb, ub=self.ub, certificates=True)
            except SolverError:
                # HiGHS' status "Unknown": on a nearly degenerate LP the tight tolerances
                # can stall it; its defaults then decide (the polish below sharpens them)
                for opt in _TIGHT:
                    hs.setOptionValue(opt, 1e-7)
                res = solve_lp(self.c, self.G, h, lb=self.lb, ub=self.ub, certificates=True)
        except SolverError:
            return np.zeros(self._nb), -3, []
        finally:
            for opt in _TIGHT:
                hs.setOptionValue(opt, 1e-7)
        flag = 1 if res.status == "optimal" else (-1 if res.status == "infeasible" else -3)
        lams: list[Array] = []
        if res.row_dual is not None and res.col_dual is not None:
            lam = -np.concatenate([res.col_dual, res.row_dual])
            lam[np.abs(lam) * self._gnorm <= 1e-12 * self._cn] = 0.0
            lams.append(lam)
        if res.row_status is not None and res.col_status is not None:
            st = np.concatenate([res.col_status, res.row_status])
            # 0 at a lower bound, 2 at an upper one; a free variable nonbasic at zero (3)
            # is no constraint of ours: then the basis gives no vertex
            pattern = np.where(st == 2, 1.0, np.where(st == 0, -1.0, 0.0))
            if not np.any(st == 3) and np.count_nonzero(pattern) == self._nb:
                lams.append(pattern)
        return (res.x if res.x is not None else np.zeros(self._nb)), flag, lams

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
    widened) is unique. DAQP keeps one workspace (warm start from the last active set); a
    failure is retried cold once. DAQP's point is then polished: the KKT system of its
    active set,

    .. math::

        \begin{bmatrix} H & G_A^T \\ G_A & 0 \end{bmatrix}
        \begin{bmatrix} z \\ \mu \end{bmatrix} = \begin{bmatrix} -f \\ h_A \end{bmatrix},

    is solved (its factorization kept per active set) and the solution replaces DAQP's when
    it is feasible to 1e-12 (relative) with :math:`\mu \ge -10^{-10}`: so the minimizer
    does not carry the warm start's path in its last digits (DAQP's own point differs by up
    to its tolerance, ~1e-10, with the start), and the same state gives the same input
    whatever was solved before."""

    _unpicklable = ("_model",)

    def __init__(self, H: Array, G: Array) -> None:
        self.H = np.ascontiguousarray(H, dtype=float)
        self.G = np.ascontiguousarray(G, dtype=float)
        self._lower = np.full(self.G.shape[0], -_BIG)
        self._model: daqp.Model | None = None
        self._views = {}  # none; the DAQP model is rebuilt in a copy
        self._kkt: dict[bytes, tuple[NDArray[np.intp], Array, NDArray[np.int32]] | None] = {}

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
            z, _, flag, info = self._model.solve()
            if int(flag) in (1, 2):
                return self._polish(np.asarray(z, dtype=float), info["lam"], f, h), 1
            self._model = None
        return np.zeros(self.H.shape[0]), int(flag)

    def _polish(self, z: Array, lam: Array, f: Array, h: Array) -> Array:
        """The KKT solution of DAQP's active set (see the class docstring), or DAQP's z if
        it does not certify."""
        key = (lam != 0).tobytes()
        entry = self._kkt.get(key, _MISSING)
        if entry is _MISSING:
            act = lam.nonzero()[0]
            nz, na = self.H.shape[0], act.size
            K = np.zeros((nz + na, nz + na))
            K[:nz, :nz] = self.H
            Ga = self.G[act]
            K[:nz, nz:] = Ga.T
            K[nz:, :nz] = Ga
            lu, piv, info = _dgetrf(K)
            entry = None if info != 0 else (act, lu, piv)
            if len(self._kkt) >= _POLISH_CACHE:
                self._kkt.clear()
            self._kkt[key] = entry
        if entry is None:
            return z
        act, lu, piv = entry
        hA = h[act]
        sol, _ = _dgetrs(lu, piv, np.concatenate([-f, hA]))
        nz = self.H.shape[0]
        zp, mu = sol[:nz], sol[nz:]
        if mu.size and float(mu.min()) < -1e-10:
            return z
        tol = 1e-12 * (1.0 + max(map(abs, hA.tolist()), default=0.0))
        if self.G.shape[0] and float(_max_reduce(self.G @ zp - h)) > tol:
            return z
        return np.asarray(zp, dtype=float)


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
