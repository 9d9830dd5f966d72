r"""Invariant and controllable sets of (uncertain) linear systems: Appendix A of the report.

The systems are

.. math::

    x_{k+1} = A_k x_k + B_k u_k + D w_k, \qquad
    (A_k, B_k) \in \operatorname{conv}\{(A_1, B_1), \dots, (A_q, B_q)\}, \quad w_k \in W,

eq. (1.11)–(1.12) and (A.1)–(A.2). ``A`` (and ``B``) are a matrix each, or sequences of the
vertex matrices :math:`A_i` (and :math:`B_i`) of equal length; a single ``B`` may go with
several ``A_i``. Every set returned here is a :class:`~icmpc.polytope.Polytope` in minimal form.

Convergence of the recursions is judged by a distance: two successive iterates
:math:`S_k \supseteq S_{k+1}` (or :math:`\subseteq`) are taken as equal when no vertex of one is
farther than ``tol`` outside any facet of the other (rows normalized). Nominal recursions
for asymptotically stable systems terminate exactly (finite determination); outside-in robust
recursions, and inside-out ones run to convergence, may approach their limit only
asymptotically, so ``tol`` is an explicit, documented parameter. A set returned after stopping
on ``tol`` may violate invariance by about ``tol``: :func:`certify_invariance` measures it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import as_float_array, nonneg_int, positive_float, positive_int, show
from ._lp import SupportLP, solve_lp
from .errors import (
    ConvergenceError,
    DimensionError,
    EmptySetError,
    IcmpcError,
    InfeasibleError,
    SolverError,
)
from .polytope import Polytope, distinct_rows, joggle_count

__all__ = [
    "Certificate",
    "LiftedSet",
    "certify_invariance",
    "controllable_set",
    "controllable_sets",
    "inner_controllable_sets",
    "lifted_controllable_set",
    "lqr_invariant_set",
    "max_controlled_invariant_set",
    "max_invariant_set",
    "pre_set",
    "sphere_directions",
]

Array = NDArray[np.float64]
MatrixOrVertices = ArrayLike | Sequence[ArrayLike]

#: default stopping distance of the set recursions (see the module docstring)
DEFAULT_TOL = 1e-8
#: default iteration limit of the set recursions
DEFAULT_MAX_ITER = 500


# ---------------------------------------------------------------------- input handling
def _matrices(M: MatrixOrVertices, name: str) -> list[Array]:
    """A matrix, or a sequence of equally shaped matrices, as a list of float arrays."""
    what = "a matrix or a sequence of matrices of numbers"
    if M is None or isinstance(M, (str, bytes)):
        raise DimensionError(f"{name} must be {what}, got {show(M)}")
    try:
        arr = np.asarray(M, dtype=float) if not isinstance(M, (list, tuple)) else None
        if arr is not None and arr.ndim == 2:
            mats = [arr]
        else:
            mats = [as_float_array("", name, Mi, what) for Mi in M]  # type: ignore[union-attr]
            if mats and mats[0].ndim == 1:  # a single matrix given as nested lists
                mats = [as_float_array("", name, M, what)]
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name} must be {what}, got {show(M)}") from e
    if not mats:
        raise DimensionError(f"{name} is empty; give a matrix or a nonempty sequence of matrices")
    for i, Mi in enumerate(mats):
        if Mi.ndim != 2 or Mi.size == 0:
            raise DimensionError(f"{name}[{i}] must be a nonempty 2-D matrix, got shape {Mi.shape}")
        if not np.all(np.isfinite(Mi)):
            raise DimensionError(f"{name}[{i}] holds NaN or inf")
        if Mi.shape != mats[0].shape:
            raise DimensionError(
                f"the vertex matrices of {name} differ in shape: {name}[0] is {mats[0].shape}, "
                f"{name}[{i}] is {Mi.shape}"
            )
    return mats


def _system(
    A: MatrixOrVertices, B: MatrixOrVertices | None = None
) -> tuple[list[Array], list[Array] | None]:
    As = _matrices(A, "A")
    n = As[0].shape[0]
    if As[0].shape != (n, n):
        raise DimensionError(f"A must be square, got shape {As[0].shape}")
    if B is None:
        return As, None
    Bs = _matrices(B, "B")
    if Bs[0].shape[0] != n:
        raise DimensionError(
            f"B must have {n} rows like A (shape {As[0].shape}), got shape {Bs[0].shape}"
        )
    if len(Bs) == 1 and len(As) > 1:
        Bs = Bs * len(As)
    elif len(As) == 1 and len(Bs) > 1:
        As = As * len(Bs)
    if len(Bs) != len(As):
        raise DimensionError(
            f"A has {len(As)} vertex matrices but B has {len(Bs)}; give pairs (A_i, B_i) of equal "
            "number, or a single B"
        )
    return As, Bs


def _check_params(who: str, tol: float, max_iter: int) -> tuple[float, int]:
    return positive_float(who, "tol", tol), positive_int(who, "max_iter", max_iter)


def _check_set(S: Polytope, n: int, name: str) -> None:
    if not isinstance(S, Polytope):
        raise DimensionError(f"{name} must be a Polytope, got {type(S).__name__}")
    if S.dim != n:
        raise DimensionError(f"{name} lives in R^{S.dim} but the system state is in R^{n}")


def _disturbance(
    W: Polytope | None, D: ArrayLike | None, n: int
) -> tuple[Polytope | None, Array | None]:
    if W is None:
        if D is not None:
            raise DimensionError("D was given without a disturbance set W")
        return None, None
    if not isinstance(W, Polytope):
        raise DimensionError(f"W must be a Polytope, got {type(W).__name__}")
    D_ = np.eye(n) if D is None else as_float_array("", "D", D, "a finite matrix")
    if not np.all(np.isfinite(D_)):
        raise DimensionError(f"D holds NaN or inf: {show(D_)}")
    if D_.ndim == 1 and D_.size == n and W.dim == 1:
        D_ = D_.reshape(n, 1)
    if D_.shape != (n, W.dim):
        raise DimensionError(f"D must have shape ({n}, {W.dim}) for W in R^{W.dim}, got {D_.shape}")
    if W.is_empty:
        raise EmptySetError("the disturbance set W is empty")
    return W, D_


def _tightened(S: Polytope, W: Polytope | None, D: Array | None) -> tuple[Array, Array]:
    r"""Normalized rows of S and offsets :math:`g - \max_{w \in W} F D w` (Algorithm 5)."""
    F, g, _ = S.minimal()._normalized
    if W is None or D is None:
        return F, g
    h = np.asarray(W.support(F @ D), dtype=float)
    return F, g - h


# ---------------------------------------------------------------------- Pre-sets
def _pre_rows(
    target: Polytope,
    As: list[Array],
    Bs: list[Array] | None,
    U: Polytope | None,
    W: Polytope | None,
    D: Array | None,
) -> tuple[Array, Array]:
    r"""Rows of the set P of Algorithm 6 in (x, u) (or of Pre in x when B is None):

    .. math::

        \begin{bmatrix} F_0 A_i & F_0 B_i \\ 0 & F_u \end{bmatrix}
        \begin{bmatrix} x \\ u \end{bmatrix} \le
        \begin{bmatrix} g_0 - \max_{w \in W} F_0 D w \\ g_u \end{bmatrix}, \quad i = 1..q.
    """
    F, g = _tightened(target, W, D)
    if Bs is None:
        return np.vstack([_product(F, Ai) for Ai in As]), np.tile(g, len(As))
    assert U is not None
    m = Bs[0].shape[1]
    Fu, gu, _ = U.minimal()._normalized
    top = np.vstack(
        [np.hstack([_product(F, Ai), _product(F, Bi)]) for Ai, Bi in zip(As, Bs, strict=True)]
    )
    bottom = np.hstack([np.zeros((Fu.shape[0], As[0].shape[0])), Fu])
    if Fu.shape[1] != m:
        raise DimensionError(f"U lives in R^{U.dim} but B has {m} columns")
    return np.vstack([top, bottom]), np.concatenate([np.tile(g, len(As)), gu])


def _product(F: Array, M: Array) -> Array:
    """F @ M with entries that cancel to rounding (relative to |F| |M|) set to exact zero, so
    that a row which is zero in exact arithmetic (a singular A_i) cannot become a spurious
    facet once normalized."""
    FM = F @ M
    FM[np.abs(FM) <= 1e-13 * (np.abs(F) @ np.abs(M))] = 0.0
    return FM


def _pre_within_rows(
    target: Polytope,
    within: Polytope | None,
    As: list[Array],
    Bs: list[Array] | None,
    U: Polytope | None,
    W: Polytope | None,
    D: Array | None,
) -> tuple[Array, Array]:
    """The stacked rows of Pre(target) (in (x, u) when controlled) and of ``within``."""
    F, g = _pre_rows(target, As, Bs, U, W, D)
    if within is not None:
        Fw, gw, _ = within.minimal()._normalized
        if Bs is not None:
            Fw = np.hstack([Fw, np.zeros((Fw.shape[0], Bs[0].shape[1]))])
        F, g = np.vstack([F, Fw]), np.concatenate([g, gw])
    return F, g


def _pre_within(
    target: Polytope,
    within: Polytope | None,
    As: list[Array],
    Bs: list[Array] | None,
    U: Polytope | None,
    W: Polytope | None,
    D: Array | None,
) -> Polytope:
    """Pre(target) ∩ within, minimal. ``within`` rows are added before the projection so that
    the lifted set is bounded and the exact vertex route applies."""
    n = As[0].shape[0]
    F, g = _pre_within_rows(target, within, As, Bs, U, W, D)
    P = Polytope(F, g)
    if P.is_empty:
        return P.minimal()
    if Bs is None:
        return P.minimal()
    return P.project(list(range(n)))


def pre_set(
    target: Polytope,
    A: MatrixOrVertices,
    B: MatrixOrVertices | None = None,
    U: Polytope | None = None,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
) -> Polytope:
    r"""The one-step (robust) pre-set of ``target`` (Appendix A).

    Autonomous (``B is None``): :math:`\mathrm{Pre}(\Omega) = \{x : A_i x + D w \in \Omega\
    \forall i, \forall w \in W\}`. Controlled: :math:`\mathrm{Pre}(\Omega) = \{x : \exists u \in U,
    A_i x + B_i u + D w \in \Omega\ \forall i, \forall w\} = \mathrm{Proj}_x(P)` with P the
    expanded set of Algorithm 6 (all vertex systems intersected before the projection, one
    common u).

    Returns
    -------
    Polytope
        Minimal form; may be unbounded when an A_i is singular.
    """
    As, Bs = _system(A, B)
    n = As[0].shape[0]
    _check_set(target, n, "target")
    if Bs is not None:
        if U is None:
            raise DimensionError("a controlled pre-set needs the input set U")
        _check_set(U, Bs[0].shape[1], "U")
    Wp, Dp = _disturbance(W, D, n)
    return _pre_within(target, None, As, Bs, U, Wp, Dp)


# ---------------------------------------------------------------------- recursions
def _vertex_blocks(V: Array, F: Array) -> int:
    """Vertices per block of ``V @ F.T`` so that a block (and its temporary) stays within the
    set core's memory bound (:data:`icmpc.polytope.MEMORY_LIMIT`)."""
    from . import polytope as _pm

    return int(max(1, int(_pm.MEMORY_LIMIT) // (16 * max(1, int(F.shape[0])))))


def _gap(S: Polytope, T: Polytope) -> float:
    """How far (distance) the vertices of S stick out of the facets of T (<= 0: S ⊆ T); the
    vertices x facets products in blocks within the core's memory bound."""
    F, g, _ = T.minimal()._normalized
    V = S.vertices
    b = _vertex_blocks(V, F)
    return max(float(np.max(V[i : i + b] @ F.T - g)) for i in range(0, V.shape[0], b))


def _width(S: Polytope) -> float:
    """The narrowest width of the bounded S across its facet normals (from its vertices, which
    come with its hull: no LP); 0 for a flat set. In blocks within the core's memory bound."""
    if not S.is_full_dimensional:
        return 0.0
    F = S.minimal()._normalized[0]
    V = S.vertices
    b = _vertex_blocks(V, F)
    hi = np.full(F.shape[0], -np.inf)
    lo = np.full(F.shape[0], np.inf)
    for i in range(0, V.shape[0], b):
        P = V[i : i + b] @ F.T
        hi = np.maximum(hi, P.max(axis=0))
        lo = np.minimum(lo, P.min(axis=0))
    return float(np.min(hi - lo))


_STATE = "the state constraints X (F_x x <= g_x)"
_INPUT_KX = "the input bound rows F_u K x <= g_u"
_INPUT_U = "the input set U (F_u u <= g_u)"


def _check_nonempty(S: Polytope, what: str, k: int, cause: str | None = None) -> None:
    if S.is_empty:
        raise EmptySetError(f"{what} became empty at iteration {k}: " + (cause or _INCOMPATIBLE))


_INCOMPATIBLE = (
    "the constraints are incompatible (no state can satisfy them for all admissible dynamics "
    "and disturbances)"
)


def _match_labels(F: Array, g: Array, Fs: Array, gs: Array, labels: Array) -> Array:
    """The label of the source row (Fs, gs) nearest to each row of (F, g) (all rows of unit
    norm): the constraint each facet of a minimal set came from. Cheap (no LP); used only to
    name the cause of an empty set."""
    if F.shape[0] == 0 or Fs.shape[0] == 0:
        return np.zeros(F.shape[0], dtype=int)
    nrm = np.linalg.norm(Fs, axis=1)
    keep = nrm > 0
    Fs, gs, labels = Fs[keep] / nrm[keep, None], gs[keep] / nrm[keep], labels[keep]
    scale = 1.0 + np.abs(g)[:, None]
    d = (2.0 - 2.0 * (F @ Fs.T)) + ((g[:, None] - gs[None, :]) / scale) ** 2
    return np.asarray(labels[np.argmin(d, axis=1)], dtype=int)


def _empty_cause(
    F: Array,
    g: Array,
    g_nominal: Array | None,
    labels: Array,
    names: tuple[str, ...],
    new: NDArray[np.bool_] | None = None,
) -> str:
    """Which group of rows of the empty set {F x <= g} makes it empty: the new rows (``new``,
    those of the failing iteration; all rows if None) of each label (the constraint they came
    from) and the tightening by W (``g_nominal``: the offsets without it) are dropped in turn,
    one LP each; the groups whose removal makes the set nonempty again are named, in one
    line."""
    new_: NDArray[np.bool_] = np.ones(F.shape[0], dtype=bool) if new is None else new
    restore = []
    for L in sorted(set(labels[new_].tolist())):
        keep = ~((labels == L) & new_)
        if np.any(keep) and not Polytope(F[keep], g[keep]).is_empty:
            restore.append(names[L])
    by_w = g_nominal is not None and not Polytope(F, g_nominal).is_empty
    if restore and by_w:
        cause = " and ".join(restore) + " tightened by W"
        drop = "without those rows, or without the tightening by W, the set is nonempty"
    elif restore:
        cause = " and ".join(restore)
        drop = "without those rows the set is nonempty"
    elif by_w:
        cause = "the tightening by W of all the constraints together"
        drop = "without the disturbance the set is nonempty; no one group of rows alone empties it"
    else:
        return _INCOMPATIBLE
    return f"the cause is {cause} ({drop}): relax them" + (" or shrink W" if by_w else "")


def _outside_in(
    X: Polytope,
    As: list[Array],
    Bs: list[Array] | None,
    U: Polytope | None,
    W: Polytope | None,
    D: Array | None,
    tol: float,
    max_iter: int,
    what: str,
    names: tuple[str, ...] = (_STATE,),
    labels: Array | None = None,
) -> Polytope:
    r"""S_0 = X, S_{k+1} = Pre(S_k) ∩ S_k until S_k ⊆ S_{k+1} within ``tol``.

    ``labels`` (aligned with the rows of ``X.minimal()``) say which constraint, of ``names``,
    each row of X came from; they are carried along the recursion (each facet takes the label
    of the row it came from) so that an empty iterate names the group of rows that empties it
    (:func:`_empty_cause`). They change nothing else."""
    S = X.minimal()
    lab = (
        np.zeros(S.minimal()._normalized[0].shape[0], dtype=int)
        if labels is None
        else np.asarray(labels, dtype=int)
    )
    _check_nonempty(S, what, 0)
    S._require(what)
    w_X = _width(S)
    change = float("inf")
    for k in range(1, max_iter + 1):
        F, g = _pre_within_rows(S, S, As, Bs, U, W, D)
        if Bs is None:
            # the pre rows F A_i (one block per vertex system) and S's own rows
            lab_rows = np.concatenate([np.tile(lab, len(As)), lab])
        else:  # (x, u): the pre rows, the input rows F_u u <= g_u, S's rows
            n_u = U.minimal()._normalized[0].shape[0] if U is not None else 0
            lab_rows = np.concatenate(
                [np.zeros(F.shape[0] - n_u - lab.size, dtype=int), np.ones(n_u, dtype=int), lab]
            )
        P = Polytope(F, g)
        if P.is_empty or Bs is None:
            S_next = P.minimal()
        else:
            S_next = P.project(list(range(As[0].shape[0])))
        if S_next.is_empty:
            g_nom = None
            if W is not None:
                Fs, gs, _ = S.minimal()._normalized
                g_nom = g.copy()
                g_nom[: Fs.shape[0] * len(As)] = np.tile(gs, len(As))
            nm = names if Bs is None else (_STATE, _INPUT_U)
            is_new = np.arange(F.shape[0]) < F.shape[0] - lab.size  # not S's own rows
            cause = _empty_cause(F, g, g_nom, lab_rows, nm, is_new)
            _check_nonempty(S_next, what, k, cause)
        w = _width(S_next)
        if not S_next.is_full_dimensional or w < 1e-6 * w_X:
            raise EmptySetError(
                f"{what}: the iterates shrink to a lower-dimensional set (at iteration {k} the "
                f"narrowest width is {w:.3g}, against {w_X:.3g} for X): no full-dimensional "
                "invariant set exists in X, only the origin or a lower-dimensional one (the "
                "dynamics are unstable in some direction); stabilize them first (e.g. with a "
                "feedback u = K x)"
            )
        change = _gap(S, S_next)
        S = S_next
        if Bs is None and len(names) > 1:
            Fn, gn, _ = S.minimal()._normalized
            lab = _match_labels(Fn, gn, F, g, lab_rows)
        else:
            lab = np.zeros(S.minimal()._normalized[0].shape[0], dtype=int)
        if change <= tol:
            return S
    raise ConvergenceError(
        f"{what} did not converge in max_iter={max_iter} iterations: the last iteration still "
        f"removed up to {change:.3g} (distance) from the set, which has {S.n_constraints} facets; "
        f"raise max_iter, or raise tol (now {tol:g}) if the recursion converges only asymptotically"
    )


def max_invariant_set(
    A: MatrixOrVertices,
    X: Polytope,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
) -> Polytope:
    r"""Maximal (robust) positively invariant set :math:`\Omega_{max}` of
    :math:`x^+ = A_i x + D w` inside X (Algorithms 3 and 5).

    .. math::

        \Omega_0 = X, \qquad \Omega_{k+1} = \mathrm{Pre}(\Omega_k) \cap \Omega_k,

    stopping when :math:`\Omega_k \subseteq \Omega_{k+1}` (within ``tol``).

    Raises
    ------
    EmptySetError
        If an iterate is empty (no invariant set inside X), or if the iterates shrink to a
        lower-dimensional set (narrowest width below 1e-6 of X's): for an unstable A, e.g.
        x+ = 2x, the maximal invariant set is {0} (or a set inside the stable subspace), which
        the recursion would only approach; this is reported instead of returning a tiny,
        non-invariant set.
    ConvergenceError
        If ``max_iter`` iterations do not converge.
    """
    tol, max_iter = _check_params("max_invariant_set", tol, max_iter)
    As, _ = _system(A)
    n = As[0].shape[0]
    _check_set(X, n, "X")
    Wp, Dp = _disturbance(W, D, n)
    return _outside_in(X, As, None, None, Wp, Dp, tol, max_iter, "max_invariant_set")


def lqr_invariant_set(
    A: MatrixOrVertices,
    B: MatrixOrVertices,
    K: ArrayLike,
    X: Polytope,
    U: Polytope,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
) -> Polytope:
    r"""Maximal (robust) invariant set of the closed loop :math:`u = K x`
    (report sign, DESIGN.md), :math:`A_{ci} = A_i + B_i K` (App. A.2, corrected), inside

    .. math::

        X_c = \{x : F_x x \le g_x,\ F_u K x \le g_u\} \quad \text{(A.4)}.
    """
    tol, max_iter = _check_params("lqr_invariant_set", tol, max_iter)
    As, Bs = _system(A, B)
    assert Bs is not None
    n, m = Bs[0].shape
    K0 = as_float_array("lqr_invariant_set", "K", K, f"a finite ({m}, {n}) gain for u = K x")
    if K0.size != m * n or not np.all(np.isfinite(K0)):
        raise DimensionError(
            f"lqr_invariant_set: K must be finite with shape ({m}, {n}) for u = K x, got "
            f"{show(K0)} of shape {K0.shape}"
        )
    K_ = K0.reshape(m, n)
    _check_set(X, n, "X")
    _check_set(U, m, "U")
    Xc = X.intersect(U.preimage(K_))
    Acl = [Ai + Bi @ K_ for Ai, Bi in zip(As, Bs, strict=True)]
    # which rows of X_c are the state constraints (0) and which the input bound F_u K x (1):
    # carried along the recursion only to name the cause of an empty set
    Fx, gx = X._rows()
    Fk, gk = U.preimage(K_)._rows()
    Fs, gs = np.vstack([Fx, Fk]), np.concatenate([gx, gk])
    src = np.concatenate([np.zeros(Fx.shape[0], dtype=int), np.ones(Fk.shape[0], dtype=int)])
    names = (_STATE, _INPUT_KX)
    what = "max_invariant_set"
    if Xc.is_empty:
        _check_nonempty(Xc, what, 0, _empty_cause(Fs, gs, None, src, names))
    Wp, Dp = _disturbance(W, D, n)
    Fm, gm, _ = Xc.minimal()._normalized
    labels = _match_labels(Fm, gm, Fs, gs, src)
    return _outside_in(Xc, Acl, None, None, Wp, Dp, tol, max_iter, what, names, labels)


def controllable_sets(
    A: MatrixOrVertices,
    B: MatrixOrVertices,
    X: Polytope,
    U: Polytope,
    target: Polytope,
    N: int | None = None,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    certify: bool | None = None,
) -> list[Polytope]:
    r"""The sequence :math:`C_0 = \Omega, C_1, \dots, C_N` of :func:`controllable_set`
    (Algorithms 4 and 6); shorter than N + 1 when the recursion converged earlier.

    ``certify`` (default: in 4 or more dimensions, where qhull meets nearly degenerate sets;
    ``True``/``False`` force it) checks each :math:`C_k` as it is built, by checks independent
    of the projection and hull that built it, and stops with a :class:`SolverError` naming the
    step and the reason instead of returning a wrong set:

    - minimal: no two rows the same at 1e-7 of the set's size (:func:`~icmpc.polytope.distinct_rows`);
    - steering: every vertex v of :math:`C_k` has an admissible u with
      :math:`F_{k-1}(A_i v + B_i u + D w) \le g_{k-1} + \tau` for every vertex system
      (one LP per vertex, the rows normalized so the violation is a distance), and
      :math:`F_x v \le g_x + \tau`; :math:`\tau` is 1e-7 of the set's extent.

    The set core has no exact (rational) hull to fall back to; the message says so and
    points to :func:`inner_controllable_sets`, whose sets are certified inner approximations."""
    tol, max_iter = _check_params("controllable_set", tol, max_iter)
    if N is not None:
        N = nonneg_int("controllable_set", "N", N)
    As, Bs = _system(A, B)
    assert Bs is not None
    n, m = Bs[0].shape
    _check_set(X, n, "X")
    _check_set(U, m, "U")
    _check_set(target, n, "target")
    Wp, Dp = _disturbance(W, D, n)
    C = target.intersect(X).minimal()
    _check_nonempty(C, "controllable_set (target ∩ X)", 0)
    C._require("controllable_set")
    seq = [C]
    limit = max_iter if N is None else int(N)
    check = n >= 4 if certify is None else bool(certify)
    for k in range(1, limit + 1):
        joggles = joggle_count()
        C_next = _pre_within(C, X, As, Bs, U, Wp, Dp)
        _check_nonempty(C_next, "controllable_set", k)
        if check:
            _certify_step(k, C_next, C, X, As, Bs, U, Wp, Dp, joggle_count() > joggles)
        seq.append(C_next)
        if max(_gap(C, C_next), _gap(C_next, C)) <= tol:
            return seq
        C = C_next
    if N is None:
        raise ConvergenceError(
            f"controllable_set with N=None did not converge in max_iter={max_iter} iterations "
            f"(last set has {C.n_constraints} facets); give a finite N, raise max_iter or tol"
        )
    return seq


def _certify_step(
    k: int,
    S: Polytope,
    T: Polytope,
    X: Polytope,
    As: list[Array],
    Bs: list[Array],
    U: Polytope,
    W: Polytope | None,
    D: Array | None,
    joggled: bool,
) -> None:
    """The checks of ``controllable_sets(certify=True)`` on :math:`C_k` = S, from
    :math:`C_{k-1}` = T: a :class:`SolverError` naming the step and the reason if one fails."""
    from scipy.spatial import cKDTree

    V = S.vertices
    L, _ = S._scales
    tau = 1e-7 * L
    closest = float(cKDTree(V).query(V, k=2)[0][:, 1].min()) if V.shape[0] > 1 else L
    why = (
        f"its vertices are {closest:.2g} apart ({closest / L:.2g} of its size: nearly "
        "degenerate)" + (", and qhull had to be joggled" if joggled else "") + "; the set core "
        "has no exact (rational) hull to fall back to: use inner_controllable_sets (certified "
        "inner approximations) or a smaller N"
    )
    d = distinct_rows(S, 1e-7)
    if d < S.n_constraints:
        raise SolverError(
            f"controllable_set: C_{k} is not minimal: of its {S.n_constraints} rows only {d} "
            f"are distinct at 1e-7 of its size; {why}"
        )
    Fx, gx, _ = X.minimal()._normalized
    out = float(np.max(V @ Fx.T - gx))
    if out > tau:
        raise SolverError(
            f"controllable_set: C_{k} leaves X by {out:.3g} (tolerance {tau:.3g}); {why}"
        )
    F, g = _tightened(T, W, D)
    Fu, gu, _ = U.minimal()._normalized
    m = Bs[0].shape[1]
    FB = np.vstack([F @ Bi for Bi in Bs])
    A_ub = np.vstack(
        [np.hstack([FB, -np.ones((FB.shape[0], 1))]), np.hstack([Fu, np.zeros((Fu.shape[0], 1))])]
    )
    c = np.zeros(m + 1)
    c[-1] = 1.0
    gt = np.tile(g, len(As))
    worst, at = -np.inf, V[0]
    for v in V:
        FAv = np.concatenate([F @ (Ai @ v) for Ai in As])
        res = solve_lp(c, A_ub, np.concatenate([gt - FAv, gu]))
        if res.status != "optimal":
            raise SolverError(f"controllable_set: the steering LP of C_{k} returned {res.status}")
        if res.fun > worst:
            worst, at = res.fun, v
    if worst > tau:
        raise SolverError(
            f"controllable_set: C_{k} is not certified: its vertex {show(at.tolist())} reaches "
            f"C_{k - 1} only within {worst:.3g} (tolerance {tau:.3g}, 1e-7 of its size); {why}"
        )


def controllable_set(
    A: MatrixOrVertices,
    B: MatrixOrVertices,
    X: Polytope,
    U: Polytope,
    target: Polytope,
    N: int | None = None,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    certify: bool | None = None,
) -> Polytope:
    r"""N-step (robust) controllable set :math:`C_N(\Omega)`, inside-out (Algorithms 4 and 6):

    .. math::

        C_0 = \Omega \cap X, \qquad C_{k+1} = \mathrm{Pre}(C_k) \cap X,

    the states that admissible inputs steer into ``target`` in N steps for every vertex
    system and disturbance, staying in X. ``N=None`` iterates until two iterates agree within
    ``tol`` (when ``target`` is controlled invariant this is :math:`C_{max}` grown from it).
    ``certify``: see :func:`controllable_sets` (on by default in 4 or more dimensions).
    """
    return controllable_sets(A, B, X, U, target, N, W, D, tol, max_iter, certify)[-1]


def max_controlled_invariant_set(
    A: MatrixOrVertices,
    B: MatrixOrVertices,
    X: Polytope,
    U: Polytope,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
) -> Polytope:
    r"""Maximal (robust) controlled invariant set :math:`C_\infty` by the outside-in recursion

    .. math::

        K_0 = X, \qquad K_{k+1} = \mathrm{Pre}(K_k) \cap K_k,

    stopping when :math:`K_k \subseteq K_{k+1}` within ``tol`` (Appendix A.1, last remark of
    Algorithm 4)."""
    tol, max_iter = _check_params("max_controlled_invariant_set", tol, max_iter)
    As, Bs = _system(A, B)
    assert Bs is not None
    n, m = Bs[0].shape
    _check_set(X, n, "X")
    _check_set(U, m, "U")
    Wp, Dp = _disturbance(W, D, n)
    return _outside_in(X, As, Bs, U, Wp, Dp, tol, max_iter, "max_controlled_invariant_set")


# ---------------------------------------------------------------------- lifted C_N
@dataclass(frozen=True, eq=False)
class LiftedSet:
    r"""The implicit representation (1.17) of :math:`C_N`: a polytope in :math:`(x, U_N)`,

    .. math::

        C_N = \{x : \exists U_N \in \mathbb{R}^{Nm},\ F_N [x; U_N] \le g_N\},

    with :math:`U_N = [u_0; \dots; u_{N-1}]` (1.16). ``lifted`` holds :math:`(F_N, g_N)`.
    """

    lifted: Polytope
    n: int
    m: int
    N: int

    @property
    def F_N(self) -> Array:
        """The matrix F_N of (1.18) (corrected)."""
        return self.lifted.F

    @property
    def g_N(self) -> Array:
        """The vector g_N of (1.17)."""
        return self.lifted.g

    def contains(self, x: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether some input sequence U_N makes (x, U_N) feasible (one LP)."""
        x_ = as_float_array("LiftedSet.contains", "x", x, f"a vector of length {self.n}")
        x_ = x_.reshape(-1)
        if x_.shape != (self.n,) or not np.all(np.isfinite(x_)):
            raise DimensionError(
                f"LiftedSet.contains: x must be a finite vector of length {self.n}, got "
                f"{show(x_.tolist())}"
            )
        Fx, Fu = self.F_N[:, : self.n], self.F_N[:, self.n :]
        norms = np.linalg.norm(self.F_N, axis=1)
        res = solve_lp(np.zeros(self.N * self.m), Fu, self.g_N - Fx @ x_ + tol * norms)
        return res.status == "optimal"

    @cached_property
    def explicit(self) -> Polytope:
        """The explicit C_N = Proj_x of the lifted polytope, minimal (support-LP projection,
        whose cost grows with the facets of C_N, not with N)."""
        return self.lifted.project(list(range(self.n)), method="lp")


def lifted_controllable_set(
    A: ArrayLike,
    B: ArrayLike,
    X: Polytope,
    U: Polytope,
    target: Polytope,
    N: int,
) -> LiftedSet:
    r"""Implicit :math:`C_N` in :math:`(x, U_N)` space, eqs. (1.15)–(1.18), misprints of
    (1.18) corrected (DESIGN.md errata): for :math:`k = 0..N-1` the state rows

    .. math::

        F_x \Big(A^k x + \sum_{j<k} A^{k-1-j} B u_j\Big) \le g_x,

    the terminal rows :math:`F_o (A^N x + \sum_{j<N} A^{N-1-j} B u_j) \le g_o` and the input
    rows :math:`F_u u_j \le g_u`. Nominal systems only (one A, one B).
    """
    As, Bs = _system(A, B)
    assert Bs is not None
    if len(As) != 1:
        raise DimensionError(
            "lifted_controllable_set is defined for a nominal system (one A, one B), "
            f"got {len(As)} vertex systems"
        )
    A_, B_ = As[0], Bs[0]
    n, m = B_.shape
    _check_set(X, n, "X")
    _check_set(U, m, "U")
    _check_set(target, n, "target")
    N = positive_int("lifted_controllable_set", "N", N)
    Fx, gx, _ = X.minimal()._normalized
    Fo, go, _ = target.minimal()._normalized
    Fu, gu, _ = U.minimal()._normalized
    # prediction x_k = Phi_k x + Gam_k U_N
    Phi = [np.linalg.matrix_power(A_, k) for k in range(N + 1)]
    Gam = [np.zeros((n, N * m)) for _ in range(N + 1)]
    for k in range(1, N + 1):
        Gam[k] = A_ @ Gam[k - 1]
        Gam[k][:, (k - 1) * m : k * m] = B_
    rows: list[Array] = [np.hstack([Fo @ Phi[N], Fo @ Gam[N]])]
    offs: list[Array] = [go]
    for k in range(N - 1, -1, -1):
        rows.append(np.hstack([Fx @ Phi[k], Fx @ Gam[k]]))
        offs.append(gx)
    for j in range(N):
        blk = np.zeros((Fu.shape[0], n + N * m))
        blk[:, n + j * m : n + (j + 1) * m] = Fu
        rows.append(blk)
        offs.append(gu)
    F = np.vstack(rows)
    g = np.concatenate(offs)
    nz = np.linalg.norm(F, axis=1) > 1e-14  # rows F_x A^0 x for k = 0 carry no inputs: kept
    return LiftedSet(Polytope(F[nz], g[nz]), n, m, N)


# ---------------------------------------------------------------------- certification
@dataclass(frozen=True)
class Certificate:
    """Result of :func:`certify_invariance`.

    ``violation`` is the worst, over the vertices of S, of the smallest achievable distance by
    which a successor leaves S: ``<= 0`` means (controlled, robustly) invariant, a negative value
    is a margin. ``vertex`` is the vertex where it occurs."""

    violation: float
    vertex: Array
    n_vertices: int

    def holds(self, tol: float = 1e-7) -> bool:
        """Invariant within ``tol``."""
        return self.violation <= tol


def certify_invariance(
    S: Polytope,
    A: MatrixOrVertices,
    B: MatrixOrVertices | None = None,
    U: Polytope | None = None,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
) -> Certificate:
    r"""Check that S is (controlled, robustly) invariant, by one LP per vertex v of S:

    .. math::

        t(v) = \min_{u \in U,\, t} t \quad \text{s.t.}\quad
        F_j (A_i v + B_i u) + \max_{w \in W} F_j D w - g_j \le t \quad \forall i, j,

    (rows of S normalized, so t is a distance; without B no LP is needed). By convexity, every
    vertex having t(v) <= 0 proves invariance of the whole set."""
    As, Bs = _system(A, B)
    n = As[0].shape[0]
    _check_set(S, n, "S")
    S._require("certify_invariance")
    Wp, Dp = _disturbance(W, D, n)
    F, g = _tightened(S, Wp, Dp)
    V = S.vertices
    if Bs is None:
        viol = np.max(np.stack([V @ (F @ Ai).T - g for Ai in As], axis=0), axis=(0, 2))
    else:
        if U is None:
            raise DimensionError("certify_invariance with B needs the input set U")
        m = Bs[0].shape[1]
        _check_set(U, m, "U")
        Fu, gu, _ = U.minimal()._normalized
        FB = np.vstack([F @ Bi for Bi in Bs])
        A_ub = np.vstack(
            [
                np.hstack([FB, -np.ones((FB.shape[0], 1))]),
                np.hstack([Fu, np.zeros((Fu.shape[0], 1))]),
            ]
        )
        c = np.zeros(m + 1)
        c[-1] = 1.0
        viol = np.empty(V.shape[0])
        for k, v in enumerate(V):
            FAv = np.concatenate([F @ Ai @ v for Ai in As])
            res = solve_lp(c, A_ub, np.concatenate([np.tile(g, len(As)) - FAv, gu]))
            if res.status != "optimal":
                raise IcmpcError(f"certify_invariance: the LP at vertex {v} returned {res.status}")
            viol[k] = res.fun
    k = int(np.argmax(viol))
    return Certificate(float(viol[k]), V[k].copy(), int(V.shape[0]))


# ---------------------------------------------------------------------- complexity control
#: relative margin of the support-point LPs of :func:`inner_controllable_sets`
INNER_MARGIN = 1e-6


def sphere_directions(n: int, k: int) -> Array:
    """k unit directions spread over the sphere in R^n, deterministic: the 2n signed axes,
    then (n = 3) a Fibonacci lattice, or (other n) seeded Gaussian directions."""
    if int(n) != n or n < 1 or isinstance(n, bool):
        raise DimensionError(f"n must be a positive integer, got {n!r}")
    if int(k) != k or k < 2 * n or isinstance(k, bool):
        raise DimensionError(f"directions must be an integer >= 2n = {2 * n}, got {k!r}")
    axes = np.vstack([np.eye(n), -np.eye(n)])
    rest = int(k) - 2 * n
    if rest == 0:
        return axes
    if n == 3:
        i = np.arange(rest) + 0.5
        z = 1 - 2 * i / rest
        phi = np.pi * (1 + 5**0.5) * i
        r = np.sqrt(1 - z * z)
        extra = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    elif n == 1:
        extra = np.zeros((0, 1))
    else:
        extra = np.random.default_rng(0).normal(size=(rest, n))
        extra /= np.linalg.norm(extra, axis=1)[:, None]
    return np.vstack([axes, extra])


def inner_controllable_sets(
    A: MatrixOrVertices,
    B: MatrixOrVertices,
    X: Polytope,
    U: Polytope,
    target: Polytope,
    N: int,
    W: Polytope | None = None,
    D: ArrayLike | None = None,
    directions: int = 150,
) -> list[Polytope]:
    r"""Inner approximations :math:`\hat C_0 = \Omega \subseteq \hat C_1 \subseteq \dots
    \subseteq \hat C_N` of the (robust) N-step controllable sets, with bounded complexity
    (Algorithm 6 with a hull step).

    :math:`\hat C_k` is the convex hull of the support points of the exact one-step set
    :math:`\mathrm{Pre}(\hat C_{k-1}) \cap X` in ``directions`` fixed directions (one LP in
    (x, u) each, no projection) and of the vertices of :math:`\hat C_{k-1}`. Every point used
    lies in the convex set :math:`\mathrm{Pre}(\hat C_{k-1}) \cap X` (the vertices of
    :math:`\hat C_{k-1}` too: by induction, from :math:`\Omega \subseteq \mathrm{Pre}(\Omega)`
    for a (robustly) invariant target), so the guarantee of the exact sets holds: every
    state of :math:`\hat C_k` is robustly steered into :math:`\hat C_{k-1}` by one admissible
    input, hence into the target in k steps, and :math:`\hat C_{k-1} \subseteq \hat C_k`
    (nested, as interpolation control needs). The cost per step is ``directions`` small LPs
    and one hull, whatever k: the exact sets' facet count grows with k (issue 7 measured
    112 ... 1060 facets for k = 1 ... 5 on the tracking model).

    Raises
    ------
    InfeasibleError
        If some step's set is empty (the target cannot be reached at all).
    """
    As, Bs = _system(A, B)
    if Bs is None:
        raise DimensionError("inner_controllable_sets needs the input matrices B")
    n, m = Bs[0].shape
    _check_set(X, n, "X")
    _check_set(U, m, "U")
    _check_set(target, n, "target")
    if int(N) != N or N < 1 or isinstance(N, bool):
        raise DimensionError(f"N must be a positive integer, got {N!r}")
    Wp, Dp = _disturbance(W, D, n)
    dirs = sphere_directions(n, directions)
    Fx, gx, _ = X.minimal()._normalized
    sets = [target.minimal()]
    for k in range(1, int(N) + 1):
        F, g = _pre_rows(sets[-1], As, Bs, U, Wp, Dp)
        F = np.vstack([F, np.hstack([Fx, np.zeros((Fx.shape[0], m))])])
        g = np.concatenate([g, gx])
        # the LPs see the rows tightened by INNER_MARGIN (relative), far above HiGHS'
        # feasibility tolerance (1e-7 absolute on these unit-scale rows): the support points
        # then satisfy the exact rows, and the hull is inside the exact one-step set
        g_in = g - INNER_MARGIN * (1.0 + np.abs(g))
        # one LP per direction, each solved from scratch as solve_lp solves it (the same
        # points, bit for bit, whatever the order), the matrix converted once per step
        support = SupportLP(F, g_in, np.arange(n), warm=False)
        pts = [sets[-1].vertices]
        for d in dirs:
            try:
                x, _ = support(d)
            except SolverError as e:
                raise InfeasibleError(
                    f"the one-step set of C_{k - 1} is empty or unbounded (no optimal support "
                    f"point in direction {np.array2string(d, precision=4)}): the target cannot "
                    "be reached robustly"
                ) from e
            pts.append(x[None, :])
        sets.append(Polytope.from_vertices(np.vstack(pts)).minimal())
    return sets
