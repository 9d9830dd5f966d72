r"""Convex polytopes in H-representation, :math:`P = \{x \in \mathbb{R}^n : F x \le g\}`.

:class:`Polytope` is a small immutable value. Operations return new polytopes; the expensive
facts (emptiness, boundedness, vertices, the minimal form) are computed once and cached.

Numerical route. In the low dimensions of this project (1 to 6) the exact vertex route through
qhull is both the fastest and the most robust: vertices come from a halfspace intersection
around an interior point, the minimal H-representation from the convex hull of those vertices.
Linear programs (HiGHS, :mod:`icmpc._lp`) decide emptiness, boundedness, the Chebyshev centre,
and redundancy of unbounded sets. Lower-dimensional (flat) polytopes are reduced to their affine
hull, handled there, and mapped back, so degenerate input gives exact answers too.

Scale invariance. Rows are normalized without overflow (a row scaled by 1e-300 or 1e300 is
the same halfspace; only an exactly zero row is dropped). Every decision is relative to the
data: LPs (Chebyshev centre, extents, support, redundancy) are solved in a frame centred in the
set and scaled to it, because HiGHS' tolerances are absolute; qhull sees the set centred and
scaled to unit size, so a unit box at 1e10 has its 4 vertices and a box of half-width 1e-12
its volume; flatness, vertex merging and facet merging are relative to the set's extent (with a
floor at the rounding level of its position). What cannot be resolved is what float64 cannot
represent: a set whose size is below about 1e-12 of its distance from the origin.

Tolerances are distances: ``tol`` in :meth:`Polytope.contains` accepts points at most ``tol``
outside a facet hyperplane, measured along its normal. By default (``tol=None``) it is
``GEOM_TOL`` times the set's extent plus the rounding level of its offsets; likewise
:meth:`Polytope.equals` and :meth:`Polytope.contains_set` default to 1e-7 of the extent.

Operations: intersection, pre-images and affine images (any M, also non-square or singular),
projection, sections (:meth:`Polytope.slice`), Minkowski sums, Pontryagin differences, the
bounding box, the nearest point (a QP), the gauge and the Chebyshev ball; ``Polytope.empty(n)``
and ``Polytope.whole(n)`` go through all of them. Equality constraints:
``Polytope.from_equalities`` (a flat set, handled in its affine hull) and
:meth:`Polytope.affine_coordinates` (the parametrisation :math:`x = x_0 + N z`). ``to_dict``/``from_dict`` save and load a set
with its vertices, certified on loading rather than recomputed.

Memory. ``support``, ``contains_set``, ``equals`` and ``minkowski_sum`` form their products
in blocks of at most :data:`MEMORY_LIMIT` bytes (1 GiB; :func:`memory_limit` changes it),
whatever the number of vertices and facets.

Robustness. qhull is never the last word: a failed halfspace intersection or hull is retried
joggled (``QJ``), then done by support LPs (the convex-hull method); projections fall back from
the vertex route to the support-LP route, Fourier–Motzkin from the hull to LP redundancy
removal. A qhull error never reaches the caller; what still cannot be computed raises
:class:`~icmpc.errors.SolverError` with one line.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from ._check import as_float_array, positive_float, positive_int, real_float, show
from ._lp import SupportLP, solve_lp
from .errors import DimensionError, EmptySetError, IcmpcError, SolverError, UnboundedSetError

__all__ = [
    "MEMORY_LIMIT",
    "Polytope",
    "ProjectionBounds",
    "distinct_rows",
    "joggle_count",
    "memory_limit",
]

Array = NDArray[np.float64]

#: relative distance (to the set's extent) below which two facets, or a point and a facet,
#: count as the same
GEOM_TOL = 1e-9
#: a Chebyshev radius below this fraction of the set's extent makes it lower-dimensional (flat)
FLAT_TOL = 1e-9
#: a row of a section whose remaining entries are at most this fraction of the row's largest
#: entry is rounding noise (see :meth:`Polytope.slice`)
NOISE_TOL = 1e-12
#: the most bytes that :meth:`Polytope.support`, :meth:`Polytope.contains_set` and
#: :meth:`Polytope.equals` take for one block of their directions x vertices products
#: (1 GiB; :func:`memory_limit` changes it for a block of code)
MEMORY_LIMIT = 1 << 30
#: how often qhull had to be joggled (``QJ``: facets, or vertices, exact only to about 1e-11
#: of the extent), for callers that certify what they build (read by ``joggle_count``)
_JOGGLES = [0]
#: a few units of rounding of a float64
_EPS = 64 * float(np.finfo(float).eps)


def _as_matrix(F: ArrayLike, name: str = "F", who: str = "Polytope") -> Array:
    arr = as_float_array(who, name, F, "a nonempty 2-D array of numbers (rows x dims)")
    if arr.ndim == 1 and arr.size:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise DimensionError(
            f"{who}: {name} must be a nonempty 2-D array (rows x dims), got shape {np.shape(F)}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError(
            f"{who}: {name} holds NaN or inf (shape {arr.shape}); all entries must be finite"
        )
    return arr


def _as_vector(g: ArrayLike, name: str = "g", who: str = "Polytope") -> Array:
    arr = as_float_array(who, name, g, "a nonempty vector of numbers").reshape(-1)
    if arr.size == 0:
        raise DimensionError(f"{who}: {name} must be a nonempty vector, got shape {np.shape(g)}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{who}: {name} holds NaN or inf; all entries must be finite")
    return arr


def _dims(who: str, name: str, dims: object, n: int) -> list[int]:
    """Distinct coordinate indices in 0..n-1 (a sequence of integers), checked."""
    if isinstance(dims, (str, bytes)) or not isinstance(dims, Sequence | np.ndarray):
        raise DimensionError(
            f"{who}: {name} must be a sequence of coordinate indices, got {show(dims)}"
        )
    if any(isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) for i in dims):
        raise DimensionError(f"{who}: {name} must be integers, got {show(list(dims))}")
    out = [int(i) for i in dims]
    if not out or len(set(out)) != len(out) or min(out) < 0 or max(out) >= n:
        raise DimensionError(
            f"{who}: {name} must be distinct indices in 0..{n - 1}, got {list(out)}"
        )
    return out


def _normalize(F: Array, g: Array) -> tuple[Array, Array, bool]:
    """Unit-norm rows; zero rows dropped. Returns (F, g, infeasible) where ``infeasible``
    flags a zero row with g < 0 (``0 <= g`` false).

    Scale-invariant: a row scaled by any positive factor (1e-300 or 1e300) gives the same
    normalized row. Norms are taken after dividing by the row's largest entry, so they neither
    overflow nor underflow; only an exactly zero row counts as zero (rows that are zero up to
    rounding are cleaned where they are computed, relative to the data they come from). A row
    whose normalized offset overflows is a halfspace beyond the float range: dropped when its
    offset is positive (it holds everywhere), infeasible when negative."""
    Fn, gn, infeasible, _ = _normalize_mask(F, g)
    return Fn, gn, infeasible


def _normalize_mask(F: Array, g: Array) -> tuple[Array, Array, bool, NDArray[np.bool_]]:
    """:func:`_normalize`, and the mask of the rows of (F, g) that it keeps."""
    mx = np.max(np.abs(F), axis=1) if F.shape[0] else np.zeros(0)
    zero = mx == 0.0
    gscale = float(np.max(np.abs(g))) if g.size else 0.0
    infeasible = bool(np.any(g[zero] < -_EPS * gscale))
    keep = ~zero
    Fs = F[keep] / mx[keep, None]
    nrm = np.linalg.norm(Fs, axis=1)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        gn = (g[keep] / mx[keep]) / nrm
    Fn = Fs / nrm[:, None]
    if not np.all(np.isfinite(gn)):
        infeasible = infeasible or bool(np.any(gn == -np.inf))
        fin = np.isfinite(gn)
        Fn, gn = Fn[fin], gn[fin]
        keep[np.flatnonzero(keep)[~fin]] = False
    # "+ 0.0" turns -0.0 into 0.0, so that results print (and serialize) identically
    return Fn + 0.0, gn + 0.0, infeasible, keep


def _dedupe(
    F: Array, g: Array, tol: float = 1e-9, centre: Array | None = None, length: float | None = None
) -> tuple[Array, Array]:
    """Drop rows of a normalized (F, g) that repeat an earlier row within ``tol``.

    Rows are compared where the set is: as (F_i, (g_i - F_i c) / L) for a centre c and a length
    L of the set (default: the origin and the largest |g|), so near-parallel facets of a set far
    from the origin are compared at the set, and offsets relative to its size."""
    if F.shape[0] <= 1:
        return F, g
    c = np.zeros(F.shape[1]) if centre is None else centre
    h = g - F @ c
    L = length if length is not None else float(np.max(np.abs(h)))
    L = L if L > 0 and np.isfinite(L) else 1.0
    keep = _first_of_clusters(np.hstack([F, h[:, None] / L]), tol)
    return F[keep], g[keep]


def _first_of_clusters(H: Array, eps: float) -> NDArray[np.bool_]:
    """Mask keeping, of each group of rows of H closer than ``eps`` (max-norm) to an earlier
    row, the first.

    Exact duplicates and most near-duplicates go first, by rounding to the eps grid; then a
    sweep along a generic direction finds the remaining candidate pairs (rows whose
    projections are within ``eps * |dir|_1``): linear in the rows times the largest window,
    not quadratic (a coordinate axis would put whole facets of points in one window)."""
    _, first = np.unique(np.round(H / max(eps, 1e-300)), axis=0, return_index=True)
    first = np.sort(first)
    keep = np.zeros(len(H), dtype=bool)
    Hf = H[first]
    direction = np.cos(1.0 + np.arange(H.shape[1]))
    key = Hf @ direction
    order = np.argsort(key, kind="stable")
    Hs, ks = Hf[order], key[order]
    ends = np.searchsorted(ks, ks + eps * float(np.sum(np.abs(direction))), side="right")
    width = int(np.max(ends - np.arange(len(Hs))))
    drop_sorted = np.zeros(len(Hs), dtype=bool)
    for off in range(1, width):
        i = np.arange(len(Hs) - off)
        close = np.max(np.abs(Hs[i + off] - Hs[i]), axis=1) <= eps
        # of a close pair, drop the one that came later in the original order
        later = np.where(order[i] > order[i + off], i, i + off)
        drop_sorted[later[close]] = True
    keep_f = np.ones(len(Hf), dtype=bool)
    keep_f[order] = ~drop_sorted
    keep[first[keep_f]] = True
    return keep


def _chebyshev(F: Array, g: Array) -> tuple[Array, float] | None:
    """Chebyshev ball of {F x <= g} (rows normalized): ``(centre, radius)``; ``None`` if empty.

    The radius is ``inf`` when arbitrarily large balls fit (then the centre is any point).

    The LP is solved in a frame x = x0 + s y scaled to the data (HiGHS' tolerances are
    absolute): first s = max |g|; when the ball is small against that (a small set far from
    the origin, or beside far redundant rows), once more centred at the first answer and
    scaled to its radius, so the centre and radius are accurate relative to the set's own size."""
    n = F.shape[1]
    x0 = np.zeros(n)
    s = float(np.max(np.abs(g))) if g.size else 1.0
    s = s if s > 0 else 1.0
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A = np.hstack([F, np.ones((F.shape[0], 1))])
    lb = np.full(n + 1, -np.inf)
    lb[-1] = 0.0
    best: tuple[Array, float] | None = None
    for _ in range(3):
        h = (g - F @ x0) / s
        res = solve_lp(c, A, h, lb=lb)
        if res.status == "infeasible":
            if best is None:
                return None
            break
        if res.status == "unbounded":
            feas = solve_lp(np.zeros(n), F, h)
            if feas.x is None:  # "unbounded" ball LP on a feasible set: cannot happen
                raise SolverError(
                    "chebyshev_center: HiGHS found the ball LP unbounded but no point"
                )
            return x0 + s * feas.x, float("inf")
        if res.x is None:
            raise SolverError("chebyshev_center: HiGHS returned no solution")
        x = x0 + s * res.x[:n]
        r = max(0.0, s * float(res.x[-1]))
        best = (x, r)  # each pass is in a better-scaled frame than the one before
        if r >= 1e-4 * s or r <= 0.0:
            break
        x0, s = x, r
    assert best is not None
    if best[1] <= 1e-9 * float(np.max(np.abs(g))):
        near = _chebyshev_without_far_rows(F, g)
        if near is not None:
            return near
    return best


#: offsets (of unit rows) more than this factor beyond the next smaller ones are "far" rows
_FAR_GAP = 1e6


def _chebyshev_without_far_rows(F: Array, g: Array) -> tuple[Array, float] | None:
    r"""The Chebyshev ball of {F x <= g} when far rows hid it: ``None`` if there are none, or
    if leaving them out does not give a ball that they admit.

    A row whose offset :math:`|g_i|` is more than ``_FAR_GAP`` (1e6) times the next smaller
    offset sets the LP frame's scale (:math:`s = \max |g|`), and a set of size 1 in a frame of
    size 1e14 is below HiGHS' absolute tolerances: its ball comes out with radius 0 (a row
    [1.7e-15, 0] <= 1, i.e. :math:`x_1 \le 5.9 \cdot 10^{14}`, made a unit box flat). For each
    such gap from the largest offsets down, the ball LP is solved on the rows below the gap;
    a ball :math:`B(c, r)`, :math:`r > 0`, of those rows that every far row admits
    (:math:`F_i c + r \le g_i`) is the ball of the whole set (fewer rows can only give a larger
    ball, and this one is feasible for all), so the answer is exact, not a heuristic."""
    mag = np.abs(g)
    order = np.argsort(mag, kind="stable")
    srt = mag[order]
    gaps = np.flatnonzero(srt[1:] > _FAR_GAP * np.maximum(srt[:-1], 1e-300))
    for gi in gaps[::-1]:
        near = order[: gi + 1]
        if near.size <= F.shape[1]:
            break  # too few rows left to bound a ball
        far = order[gi + 1 :]
        cb = _chebyshev(F[near], g[near])
        if cb is None or not np.isfinite(cb[1]) or cb[1] <= 0.0:
            continue
        c, r = cb
        if np.all(F[far] @ c + r <= g[far]):
            return c, r
    return None


def _hull2d(points: Array, tol: float = GEOM_TOL) -> Array:
    """Counter-clockwise vertices of conv(points) in the plane (Andrew's monotone chain).

    A point within ``tol`` (a distance, relative to the points' scale) of the segment joining
    its neighbours is dropped, so near-duplicates and near-collinear points from qhull's
    degenerate vertices never become slivers of facets. ``tol`` is relative to the extent of
    the points (a tiny set far from the origin keeps its shape), with a floor at the rounding
    level of their coordinates."""
    extent = float(np.max(np.ptp(points, axis=0)))
    eps = max(tol * extent, _EPS * float(np.max(np.abs(points))))
    if len(points) > 8:  # qhull's hull vertices first: the chain below then sees few points
        with contextlib.suppress(QhullError):  # (nearly) collinear: the chain handles them
            points = points[ConvexHull(points).vertices]
    # merge points closer than eps (the first of each cluster stays)
    pts = points[_first_of_clusters(points, eps)]
    P = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    # points whose x agree to eps (a run of consecutive gaps <= eps) are one column, ordered
    # by y: sorted by x alone, three points of a near-vertical edge whose x differ in the
    # last bits came out of order, and the chain dropped the edge's end vertex as collinear
    # with two points beside it (the support-LP projection lost a vertex of a 9-D set's
    # shadow); with distinct x, or equal x, the order is the lexicographic one as before
    column = np.diff(P[:, 0]) <= eps
    if column.any():
        run = np.concatenate([[0], np.cumsum(~column)])
        P = P[np.lexsort((P[:, 1], run))]

    def chain(pts: Array) -> list[Array]:
        out: list[Array] = []
        for p in pts:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                ca = p - a
                la = float(np.hypot(ca[0], ca[1]))  # > eps: near-duplicates were merged
                cross = (b[0] - a[0]) * ca[1] - (b[1] - a[1]) * ca[0]
                # keep b only if it lies more than eps to the left of the line a -> p (a strict turn)
                if cross <= eps * la:
                    out.pop()
                else:
                    break
            out.append(p)
        return out

    lower = chain(P)
    upper = chain(P[::-1])
    hull = lower[:-1] + upper[:-1]
    return np.array(hull, dtype=float).reshape(-1, 2)


def _facets2d(V: Array) -> tuple[Array, Array]:
    """Outward unit normals and offsets of the edges of a counter-clockwise polygon."""
    E = np.roll(V, -1, axis=0) - V
    Nrm = np.column_stack([E[:, 1], -E[:, 0]])
    Nrm /= np.linalg.norm(Nrm, axis=1)[:, None]
    return Nrm + 0.0, np.einsum("ij,ij->i", Nrm, V) + 0.0


def _hull(points: Array) -> tuple[Array, Array, Array]:
    """Minimal H-representation ``(F, g)`` and the vertices ``V`` of conv(points), from one
    hull computation (so that the two always agree); points full-dimensional, dim >= 2.

    qhull sees the points centred at the middle of their bounding box and scaled to unit
    extent, so a set of any size anywhere gets the same relative treatment; the facets are
    mapped back exactly (F x <= s h + F m). If qhull fails (nearly degenerate input, its
    "wide merge"), the points are joggled (``QJ``): the facets are then simplicial and exact to
    about 1e-11 of the extent, and near-identical ones are merged."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    m = 0.5 * (lo + hi)
    ext = float(np.max(hi - lo))
    ext = ext if ext > 0 else 1.0
    Z = (points - m) / ext
    if points.shape[1] == 2:
        Vz = _hull2d(Z)
        Fz, hz = _facets2d(Vz)
        V = m + Vz * ext
        return Fz, hz * ext + Fz @ m, V
    keep = _first_of_clusters(Z, 1e-10)
    pts, Zk = points[keep], Z[keep]
    try:
        hull = ConvexHull(Zk)
    except (QhullError, ValueError):
        try:
            hull = ConvexHull(Zk, qhull_options="QJ")
            _JOGGLES[0] += 1
        except (QhullError, ValueError) as e:
            raise SolverError(
                f"qhull failed on the hull of {len(Zk)} points in R^{Zk.shape[1]} even when "
                f"joggled ({_qhull_code(e)}); the points are (nearly) degenerate"
            ) from e
    Fz = hull.equations[:, :-1]
    hz = -hull.equations[:, -1]
    Fz, hz, _ = _normalize(Fz, hz)
    Fz, hz = _dedupe(Fz, hz, 1e-9, length=1.0)
    return Fz, hz * ext + Fz @ m, np.asarray(pts[np.sort(hull.vertices)], dtype=float)


def _qhull_code(e: Exception) -> str:
    """The QHxxxx code of a qhull error (for a one-line message), or its first line."""
    text = str(e)
    for tok in text.replace("(", " ").replace(")", " ").split():
        if tok.startswith("QH") and tok[2:6].isdigit():
            return f"qhull {tok[:6]}"
    return text.strip().splitlines()[0][:120] if text.strip() else type(e).__name__


def _ccw(V: Array) -> Array:
    """2-D vertices sorted counter-clockwise around their centroid, starting at angle -pi."""
    c = V.mean(axis=0)
    ang = np.arctan2(V[:, 1] - c[1], V[:, 0] - c[0])
    return V[np.argsort(ang, kind="stable")]


def _affine_basis(V: Array, tol: float = 1e-9) -> tuple[Array, Array, int]:
    """Centre ``c``, orthonormal basis ``U`` (columns) of the affine hull of points ``V``,
    and its dimension ``r``. A direction counts when its singular value exceeds ``tol`` times
    the largest one (relative to the points' spread), and the rounding level of their
    coordinates (relative to their distance from the origin)."""
    c = V.mean(axis=0)
    _, s, Vt = np.linalg.svd(V - c, full_matrices=V.shape[0] < V.shape[1])
    floor = _EPS * float(np.max(np.abs(V))) * np.sqrt(V.shape[0])
    top = float(s[0]) if s.size else 0.0
    r = int(np.sum(s > max(tol * top, floor)))
    return c, Vt.T, r


@dataclass(frozen=True, eq=False)
class Polytope:
    r"""The convex polyhedron :math:`\{x \in \mathbb{R}^n : F x \le g\}`.

    Parameters
    ----------
    F : array_like, shape (m, n)
        Constraint normals, one row per halfspace.
    g : array_like, shape (m,)
        Offsets.

    Notes
    -----
    Instances are immutable: ``F`` and ``g`` are read-only copies. Equality of sets is
    :meth:`equals` (it solves LPs); ``==`` is identity.

    Examples
    --------
    >>> P = Polytope.from_box([-1, -1], [1, 1])
    >>> P.volume
    4.0
    """

    F: Array
    g: Array

    def __post_init__(self) -> None:
        F = _as_matrix(self.F, "F")
        g = _as_vector(self.g, "g")
        if g.shape[0] != F.shape[0]:
            raise DimensionError(
                f"F has {F.shape[0]} rows (shape {F.shape}) but g has {g.shape[0]} entries; "
                "they must match, one offset per halfspace"
            )
        F.setflags(write=False)
        g.setflags(write=False)
        object.__setattr__(self, "F", F)
        object.__setattr__(self, "g", g)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_box(cls, lo: ArrayLike, hi: ArrayLike) -> Polytope:
        r"""The box :math:`\{x : lo \le x \le hi\}`."""
        lo_ = _as_vector(lo, "lo", "from_box")
        hi_ = _as_vector(hi, "hi", "from_box")
        if lo_.shape != hi_.shape:
            raise DimensionError(
                f"from_box: lo has shape {lo_.shape} but hi has shape {hi_.shape}; give one "
                "bound per coordinate"
            )
        if np.any(lo_ > hi_):
            i = int(np.argmax(lo_ > hi_))
            raise DimensionError(f"from_box needs lo <= hi; at index {i} lo={lo_[i]} > hi={hi_[i]}")
        n = lo_.shape[0]
        return cls(np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([hi_, -lo_]))

    @classmethod
    def empty(cls, n: int) -> Polytope:
        r"""The empty set of :math:`\mathbb{R}^n`, in the canonical form of :meth:`minimal`:
        :math:`x_1 \le -1,\ -x_1 \le -1`."""
        n_ = positive_int("Polytope.empty", "n", n)
        e = np.zeros((2, n_))
        e[0, 0], e[1, 0] = 1.0, -1.0
        return cls(e, np.array([-1.0, -1.0]))

    @classmethod
    def whole(cls, n: int) -> Polytope:
        r"""The whole space :math:`\mathbb{R}^n`, written as the single zero row
        :math:`0^T x \le 1` (an H-representation needs a row; it is dropped when normalized,
        so the set has no constraints: unbounded, full-dimensional, containing every point)."""
        n_ = positive_int("Polytope.whole", "n", n)
        return cls(np.zeros((1, n_)), np.array([1.0]))

    @property
    def is_whole(self) -> bool:
        """True when the set is the whole space: no row is left once zero rows are dropped
        (a set with any nonzero row is not, even when that row is far away)."""
        F, _, infeasible = self._normalized
        return not infeasible and F.shape[0] == 0

    @classmethod
    def from_equalities(
        cls,
        A_eq: ArrayLike,
        b_eq: ArrayLike,
        F: ArrayLike | None = None,
        g: ArrayLike | None = None,
    ) -> Polytope:
        r"""The set :math:`\{x : A_{eq} x = b_{eq},\ F x \le g\}` (without ``F``, ``g``: the
        affine subspace :math:`A_{eq} x = b_{eq}`), each equality written as a pair of
        opposite rows :math:`A_{eq} x \le b_{eq}`, :math:`-A_{eq} x \le -b_{eq}`.

        The set core treats such a set as flat: it finds the equalities (also implicit ones)
        by LPs relative to the set's extent and works in its affine hull, so ``vertices``,
        ``project``, ``minimal``, ``contains`` and ``volume`` (0 when an equality cuts the
        dimension) are exact; :meth:`affine_coordinates` gives the parametrisation
        :math:`x = x_0 + N z`. Inconsistent equalities give an empty set.

        Parameters
        ----------
        A_eq : array_like, shape (q, n)
        b_eq : array_like, shape (q,)
        F : array_like, shape (m, n), optional
        g : array_like, shape (m,), optional
            Given together or not at all.

        Examples
        --------
        >>> cube = Polytope.from_box([0, 0, 0], [1, 1, 1])
        >>> P = Polytope.from_equalities([[1, 1, 1]], [1.5], cube.F, cube.g)  # a hexagon
        >>> len(P.vertices)
        6
        """
        who = "from_equalities"
        A = _as_matrix(A_eq, "A_eq", who)
        b = _as_vector(b_eq, "b_eq", who)
        if b.shape[0] != A.shape[0]:
            raise DimensionError(
                f"{who}: A_eq has {A.shape[0]} rows but b_eq has {b.shape[0]} entries; give "
                "one offset per equality"
            )
        if (F is None) != (g is None):
            raise DimensionError(f"{who}: give F and g together (the inequalities F x <= g)")
        rows, offs = [A, -A], [b, -b]
        if F is not None and g is not None:
            Fi = _as_matrix(F, "F", who)
            gi = _as_vector(g, "g", who)
            if Fi.shape[1] != A.shape[1]:
                raise DimensionError(
                    f"{who}: F has {Fi.shape[1]} columns but A_eq has {A.shape[1]}; both act on "
                    "the same x"
                )
            if gi.shape[0] != Fi.shape[0]:
                raise DimensionError(
                    f"{who}: F has {Fi.shape[0]} rows but g has {gi.shape[0]} entries"
                )
            rows, offs = [Fi, *rows], [gi, *offs]
        return cls(np.vstack(rows), np.concatenate(offs))

    def affine_coordinates(self) -> tuple[Array, Array, Polytope]:
        r"""The set in coordinates of its affine hull: ``(x0, N, Q)`` with
        :math:`P = \{x_0 + N z : z \in Q\}`, ``N`` of orthonormal columns (shape (n, k), k
        the dimension of the set) and ``Q`` full-dimensional in :math:`\mathbb{R}^k` (the
        whole space when the set is an affine subspace). For a full-dimensional set,
        ``N = I`` and ``Q`` is the set moved by :math:`-x_0`. The equalities, explicit or
        implicit, are found by LPs relative to the set's extent.

        Returns
        -------
        x0 : ndarray, shape (n,)
            A point of the set.
        N : ndarray, shape (n, k)
            Orthonormal directions of its affine hull.
        Q : Polytope
            The set in the coordinates z, full-dimensional in R^k; for a single point
            (k = 0, ``N`` without columns) the set itself, since a polytope needs a
            coordinate.

        Raises
        ------
        EmptySetError
            If the set is empty.
        """
        self._require("affine_coordinates", bounded=False)
        if self.is_whole:
            return np.zeros(self.dim), np.eye(self.dim), self
        x0, N, Q = self._reduce_to_affine_hull(allow_unbounded=True)
        return x0.copy(), N.copy(), Q

    @classmethod
    def from_vertices(cls, V: ArrayLike) -> Polytope:
        """The convex hull of the rows of ``V`` (points, shape (k, n)), in minimal form.

        Points need not be in general position: duplicates, interior points and points on a
        lower-dimensional affine subspace (a segment in the plane, say) are handled."""
        pts = _as_matrix(V, "V", "from_vertices")
        n = pts.shape[1]
        c, U, r = _affine_basis(pts)
        rows: list[Array] = []
        offs: list[Array] = []
        if r == 0:  # a single point: x = c exactly (the rows of an SVD basis would round)
            rows, offs = [np.eye(n), -np.eye(n)], [c, -c]
        elif r < n:  # equalities U_perp^T (x - c) = 0, as two inequalities each
            N = U[:, r:].T
            rows += [N, -N]
            offs += [N @ c, -(N @ c)]
        if r == 1:
            z = (pts - c) @ U[:, 0]
            u = U[:, 0]
            rows += [u[None, :], -u[None, :]]
            offs += [np.array([z.max() + u @ c]), np.array([-(z.min()) - u @ c])]
        elif r >= 2:
            Z = (pts - c) @ U[:, :r]
            Fz, gz, Vz = _hull(Z)
            Fx = Fz @ U[:, :r].T
            rows.append(Fx)
            offs.append(gz + Fx @ c)
        P = cls(np.vstack(rows), np.concatenate(offs))
        if r == n and n >= 2:  # the hull gave both: cache them
            _seal(P, c + Vz @ U[:, :r].T)
        return P

    # ------------------------------------------------------------------ basic facts
    @property
    def dim(self) -> int:
        """Dimension n of the ambient space."""
        return int(self.F.shape[1])

    @property
    def n_constraints(self) -> int:
        """Number of rows of ``F`` (not necessarily minimal)."""
        return int(self.F.shape[0])

    def __repr__(self) -> str:
        return f"Polytope(dim={self.dim}, n_constraints={self.n_constraints})"

    @cached_property
    def _normalized(self) -> tuple[Array, Array, bool]:
        return _normalize(self.F, self.g)

    @cached_property
    def _cheb(self) -> tuple[Array, float] | None:
        F, g, infeasible = self._normalized
        if infeasible:
            return None
        if F.shape[0] == 0:
            return np.zeros(self.dim), float("inf")
        return _chebyshev(F, g)

    @cached_property
    def _interior(self) -> tuple[Array, float] | None:
        """A point of the set and its distance to the boundary; ``None`` if empty. The
        origin when it is well inside (no LP: its distance to every facet is at least 1e-6 of
        the largest), else the Chebyshev centre."""
        F, g, infeasible = self._normalized
        if infeasible:
            return None
        if F.shape[0] and float(np.min(g)) > 1e-6 * float(np.max(g)):
            return np.zeros(self.dim), float(np.min(g))
        return self._cheb

    @cached_property
    def _extent(self) -> float:
        """The largest width of the set along a coordinate axis (support LPs in a frame centred
        at the interior point and scaled to the data); ``inf`` if unbounded, 0 if empty."""
        ip = self._interior
        if ip is None:
            return 0.0
        F, g, _ = self._normalized
        x0, r = ip
        h = g - F @ x0
        s = float(np.max(np.abs(h))) if h.size else 1.0
        if np.isfinite(r) and r > 0:  # scaled to the ball, not to far redundant rows
            s = min(s, max(r, 1e-12 * s))
        s = s if s > 0 else 1.0
        widths = []
        for j in range(self.dim):
            e = np.zeros(self.dim)
            e[j] = 1.0
            hi = solve_lp(-e, F, h / s)
            lo = solve_lp(e, F, h / s)
            if hi.status != "optimal" or lo.status != "optimal":
                return float("inf")
            widths.append(s * (-hi.fun - lo.fun))
        return max(0.0, float(max(widths)))

    @cached_property
    def is_empty(self) -> bool:
        """True when no point satisfies F x <= g (decided by an LP unless the origin is
        strictly inside)."""
        return self._interior is None

    @cached_property
    def is_bounded(self) -> bool:
        r"""True when the set is bounded (an empty set is bounded).

        Decided by the recession cone: a nonempty polyhedron is bounded iff
        :math:`\{d : F d \le 0\} = \{0\}`, i.e. iff F has full column rank and its rows
        positively span :math:`\mathbb{R}^n`: one LP for some :math:`y \ge 1` with
        :math:`F^T y = 0`."""
        if self.is_empty:
            return True
        F, _, _ = self._normalized
        n = self.dim
        if F.shape[0] <= n or np.linalg.matrix_rank(F) < n:
            return False
        # exists y >= 1 with F^T y = 0  <=>  rows positively span R^n (F full rank)
        m = F.shape[0]
        res = solve_lp(np.zeros(m), A_eq=F.T, b_eq=np.zeros(n), lb=np.ones(m))
        return res.status == "optimal"

    @cached_property
    def is_full_dimensional(self) -> bool:
        """True when the set has a nonempty interior: its Chebyshev radius exceeds ``FLAT_TOL``
        times its extent (and the rounding level of its position). Relative, so a box of
        half-width 1e-12 is full-dimensional and a segment far from the origin is flat."""
        ip = self._interior
        if ip is None:
            return False
        x0, r = ip
        if not np.isfinite(r):
            return True
        if r <= 0.0:
            return False
        F, g, _ = self._normalized
        floor = _EPS * float(np.max(np.abs(x0)))
        if r <= floor:
            return False
        if r >= 1e-6 * float(np.max(g - F @ x0)):  # that bounds the extent: clearly solid
            return True
        E = self._extent
        return not np.isfinite(E) or r > FLAT_TOL * E

    @cached_property
    def _scales(self) -> tuple[float, float]:
        """``(length, position)`` of the set, for relative tolerances: its largest width (from
        the vertices of a bounded set in up to 6 dimensions, by 2n LPs above, else the Chebyshev
        diameter, else 1) and its largest coordinate (the rounding level of its points)."""
        if self.is_empty:
            return 1.0, 0.0
        ip = self._interior
        assert ip is not None
        pos = float(np.max(np.abs(ip[0])))
        if self.is_bounded and "vertices" not in self.__dict__ and self.dim > 6:
            E = self._extent  # 2n LPs, not a vertex enumeration in high dimension
            E = E if np.isfinite(E) and E > 0 else 1.0
            return E, pos + E
        if self.is_bounded:
            V = self.vertices
            pos = float(np.max(np.abs(V)))
            L = float(np.max(np.ptp(V, axis=0))) if V.shape[0] > 1 else 0.0
            return (L if L > 0 else max(pos, 1e-300)), pos
        if np.isfinite(ip[1]) and ip[1] > 0:
            return 2.0 * ip[1], pos
        return 1.0, pos

    def _tol(self, tol: float | None, who: str, rel: float = GEOM_TOL) -> float:
        """An explicit absolute tolerance (checked), or ``rel`` times the set's length plus the
        rounding level of its coordinates."""
        if tol is not None:
            return real_float(who, "tol", tol)
        L, pos = self._scales
        return rel * L + 16 * float(np.finfo(float).eps) * pos  # a few ulps of the coordinates

    def _require(self, what: str, bounded: bool = True) -> None:
        if self.is_empty:
            raise EmptySetError(f"{what} needs a nonempty polytope; {self!r} is empty")
        if bounded and not self.is_bounded:
            raise UnboundedSetError(
                f"{what} needs a bounded polytope; {self!r} is unbounded "
                "(intersect it with a box, e.g. the state constraints X, first)"
            )

    def chebyshev_center(self) -> tuple[Array, float]:
        r"""Centre and radius of the largest ball inside the set,
        :math:`\max_{x,r} r` s.t. :math:`F_i x + r\|F_i\| \le g_i`.

        Raises
        ------
        EmptySetError
            If the set is empty.
        """
        self._require("chebyshev_center", bounded=False)
        cb = self._cheb
        if cb is None:
            raise EmptySetError(f"chebyshev_center needs a nonempty polytope; {self!r} is empty")
        return cb[0].copy(), cb[1]

    # ------------------------------------------------------------------ membership
    def contains(self, x: ArrayLike, tol: float | None = None) -> bool | NDArray[np.bool_]:
        """Whether the point ``x`` (shape (n,)) or each row of ``x`` (shape (k, n)) lies in the
        set, allowing ``tol`` of distance outside each facet (default: ``GEOM_TOL`` times the
        set's extent, plus the rounding level of its offsets)."""
        X2, single = self._points(x, "contains", "x")
        F, g, infeasible = self._normalized
        if infeasible:
            out = np.zeros(X2.shape[0], dtype=bool)
        else:
            t = self._tol(tol, "contains")
            out = np.all(g + t >= X2 @ F.T, axis=1)
        return bool(out[0]) if single else out

    def _points(self, x: ArrayLike, who: str, name: str) -> tuple[Array, bool]:
        """One point (n,) or rows of points (k, n), finite, as a 2-D array and a flag."""
        X = as_float_array(who, name, x, f"a point of length {self.dim} or rows of such points")
        single = X.ndim <= 1
        X2 = X.reshape(1, -1) if single else X
        if X2.ndim != 2 or X2.shape[1] != self.dim or X2.shape[0] == 0:
            raise DimensionError(
                f"{who}: {name} must be a finite vector of length {self.dim} or points of shape "
                f"(k, {self.dim}), got shape {X.shape}"
            )
        if not np.all(np.isfinite(X2)):
            kind = "vector" if single else "array of points"
            raise DimensionError(
                f"{who}: {name} must be a finite {kind} of length {self.dim}, got "
                f"{show(X.tolist())}"
            )
        return X2, single

    # ------------------------------------------------------------------ minimal form
    def _reduce_to_affine_hull(
        self, allow_unbounded: bool = False
    ) -> tuple[Array, Array, Polytope]:
        """For a nonempty set: a point ``x0``, a basis ``N`` (columns) of its affine hull's
        directions and the full-dimensional polytope in the
        coordinates z of x = x0 + N z. Implicit equalities are found by one LP per row that is
        tight at the Chebyshev centre (tolerances relative to the set's extent)."""
        F, g, _ = self._normalized
        cb = self._cheb
        assert cb is not None
        x0 = cb[0]
        h = g - F @ x0
        E = self._extent
        if E == 0.0:  # a single point: no direction is left (and the LPs below, scaled by
            return x0, np.zeros((self.dim, 0)), self  # the rounding of h, are ill-posed)
        L = E if np.isfinite(E) and E > 0 else max(float(np.max(np.abs(h))), 1e-300)
        tolE = 1e-7 * L + _EPS * float(np.max(np.abs(x0)))
        tight = np.flatnonzero(h <= tolE)
        eq_rows = []
        for i in tight:
            res = solve_lp(F[i], F, h / L)  # min F_i y over P - x0: < h_i - tol unless equality
            if res.status == "optimal" and L * res.fun >= h[i] - tolE:
                eq_rows.append(i)
        E_full = F[eq_rows] if eq_rows else np.zeros((0, self.dim))
        if E_full.shape[0]:
            _, s, Vt = np.linalg.svd(E_full, full_matrices=True)
            k = int(np.sum(s > 1e-9))
            N = Vt[k:].T
        else:
            N = np.eye(self.dim)
        if N.shape[1] == 0:
            return x0, N, self
        FN = F @ N
        FN[np.abs(FN) <= 1e-12] = 0.0  # rows along the equalities: zero up to rounding
        hz = g - F @ x0
        hz[np.all(FN == 0.0, axis=1)] = np.maximum(hz[np.all(FN == 0.0, axis=1)], 0.0)
        Fz, gz, _ = _normalize(FN, hz)
        if Fz.shape[0] == 0 and allow_unbounded:  # an affine subspace
            return x0, N, Polytope.whole(N.shape[1])
        if Fz.shape[0] == 0:  # cannot happen for a bounded set
            raise UnboundedSetError(f"{self!r} is unbounded along its affine hull")
        return x0, N, Polytope(Fz, gz)

    @cached_property
    def _minimal(self) -> Polytope:
        F, g, infeasible = self._normalized
        n = self.dim
        if self.is_empty or infeasible:
            return Polytope.empty(n)
        if F.shape[0] == 0:
            return Polytope.whole(n)
        ip = self._interior
        assert ip is not None
        L = ip[1] if np.isfinite(ip[1]) and ip[1] > 0 else None
        F, g = _dedupe(F, g, 1e-9, centre=ip[0], length=L)
        if not self.is_bounded:
            return Polytope(*_lp_nonredundant(F, g))
        if n == 1:
            lo, hi = _interval(F, g)
            return Polytope(np.array([[1.0], [-1.0]]), np.array([hi, -lo]))
        if self.is_full_dimensional:
            Fm, gm, Vm = _hull(self.vertices)
            if n >= 4:
                _check_facets_are_rows(self, Fm, gm, Vm, F, g, ip[0])
            return _seal(Polytope(Fm, gm), Vm)
        return Polytope.from_vertices(self.vertices)

    def minimal(self) -> Polytope:
        """The same set with redundant halfspaces removed and rows scaled to unit norm.

        A bounded set is rebuilt from the convex hull of its vertices; an unbounded one keeps
        each row that one LP finds non-redundant. A flat set is written as its affine hull
        (pairs of opposite rows) and the facets inside it. The empty set becomes the canonical
        ``x_1 <= -1, -x_1 <= -1``.

        In 4 or more dimensions the hull is checked: every facet of {F x <= g} is one of its
        rows, so a hull facet that matches no row (within 1e-7, on unit normals and offsets
        relative to the set's size) shows that qhull's vertices are wrong (nearly degenerate
        vertices, a few 1e-9 apart, where more than n facets meet). Then a
        :class:`~icmpc.errors.SolverError` says so instead of returning a wrong set; a set
        saved with :meth:`to_dict` (with its vertices) is loaded by :meth:`from_dict` without
        recomputing them."""
        return self._minimal

    # ------------------------------------------------------------------ vertices, volume
    @cached_property
    def vertices(self) -> Array:
        """Vertices of a bounded nonempty polytope, shape (k, n); in 2-D counter-clockwise.

        Computed by qhull's halfspace intersection in a frame centred at the Chebyshev centre
        and scaled to its radius (so the answer is the same, relative to the set, for a set of
        any size anywhere); near-identical intersections (a vertex where more than n facets
        meet) are merged relative to the set's extent. If qhull fails, it is retried with its
        input joggled (``QJ``), then by exact support-LP enumeration of the hull.

        Raises
        ------
        EmptySetError, UnboundedSetError
        """
        self._require("vertices")
        F, g, _ = self._normalized
        n = self.dim
        if n == 1:
            lo, hi = _interval(F, g)
            V = (
                np.array([[lo]])
                if hi - lo <= _EPS * max(abs(lo), abs(hi))
                else np.array([[lo], [hi]])
            )
        elif self.is_full_dimensional:
            V = _vertices_full(F, g, self._cheb_or_interior(), repr(self), lp_fallback=True)
        else:
            x0, N, Pz = self._reduce_to_affine_hull()
            if N.shape[1] == 0:
                V = x0[None, :]
            else:
                V = x0 + Pz.vertices @ N.T
        if n == 2 and V.shape[0] >= 3:
            V = _ccw(V)
        V.setflags(write=False)
        return V

    def _cheb_or_interior(self) -> tuple[Array, float]:
        """An interior point well inside (the origin if it is, else the Chebyshev centre)."""
        ip = self._interior
        assert ip is not None
        F, g, _ = self._normalized
        if ip[1] > 1e-3 * float(np.max(g - F @ ip[0])):
            return ip
        cb = self._cheb
        assert cb is not None
        return cb

    @cached_property
    def volume(self) -> float:
        """n-dimensional volume (exact, from the convex hull of the vertices); 0 if flat."""
        self._require("volume")
        if not self.is_full_dimensional:
            return 0.0
        V = self.vertices
        if self.dim == 1:
            return float(V.max() - V.min())
        lo, hi = V.min(axis=0), V.max(axis=0)
        m, s = 0.5 * (lo + hi), float(np.max(hi - lo))
        try:
            vol = ConvexHull((V - m) / s).volume
        except (QhullError, ValueError):
            try:
                vol = ConvexHull((V - m) / s, qhull_options="QJ").volume
            except (QhullError, ValueError) as e:
                raise SolverError(
                    f"volume: qhull failed on the {V.shape[0]} vertices of {self!r} ({_qhull_code(e)})"
                ) from e
        return float(vol) * s**self.dim

    # ------------------------------------------------------------------ functionals
    def support(self, d: ArrayLike) -> float | Array:
        r"""Support function :math:`h_P(d) = \max_{x \in P} d^T x` for one direction (n,)
        or several (k, n). ``inf`` where the set is unbounded in that direction.

        A bounded set takes the largest :math:`d^T v` over its vertices v, in blocks of
        directions and vertices whose products take at most :data:`MEMORY_LIMIT` bytes
        (default 1 GiB; :func:`memory_limit` changes it), never one dense k x vertices array.

        Raises
        ------
        DimensionError
            If ``d`` has the wrong shape or holds NaN or inf.
        EmptySetError
            On an empty set (the support function is :math:`-\infty` there).
        """
        D2, single = self._points(d, "support", "d")
        self._require("support", bounded=False)
        if self.is_bounded:
            out = _max_products(D2, self.vertices)
        else:
            F, g, _ = self._normalized
            ip = self._interior
            assert ip is not None
            x0 = ip[0]
            h = g - F @ x0
            sc = float(np.max(np.abs(h))) if h.size else 1.0
            sc = sc if sc > 0 else 1.0
            out = np.empty(D2.shape[0])
            for k, dk in enumerate(D2):
                res = solve_lp(-dk, F, h / sc)
                out[k] = np.inf if res.status == "unbounded" else float(dk @ x0) - sc * res.fun
        return float(out[0]) if single else out

    def gauge(self, x: ArrayLike) -> float | Array:
        r"""Minkowski function :math:`\Psi_P(x) = \min\{\lambda \ge 0 : x \in \lambda P\}`.

        For a set with the origin in its interior (all :math:`g_i > 0`) this is
        :math:`\max\{0, \max_i F_i x / g_i\}` (cf. (B.6)). Accepts one point or rows of points.

        Raises
        ------
        DimensionError
            If ``x`` has the wrong shape or holds NaN or inf.
        IcmpcError
            If the origin is not in the interior of the set.
        """
        X2, single = self._points(x, "gauge", "x")
        with np.errstate(over="ignore", invalid="ignore"):
            out = np.maximum(0.0, np.max(X2 @ self._gauge_matrix.T, axis=1))
        if not np.all(np.isfinite(out)):
            raise DimensionError(
                f"gauge: x = {show(X2.tolist())} is too large for float arithmetic against {self!r}"
            )
        return float(out[0]) if single else out

    @cached_property
    def _gauge_matrix(self) -> Array:
        """Rows F_i / g_i of the minimal form, for the gauge (B.6)."""
        if self.is_empty:
            raise EmptySetError(f"gauge needs a nonempty set; {self!r} is empty")
        F, g, _ = self.minimal()._normalized
        if np.min(g) <= 1e-12 * float(np.max(np.abs(g))):
            raise IcmpcError(
                "gauge needs the origin in the interior of the set; its closest facet is at "
                f"distance {float(np.min(g)):.3g} (<= 0, relative to the set's size) from the "
                "origin; translate the set so that it contains the origin"
            )
        M = F / g[:, None]
        M.setflags(write=False)
        return M

    # ------------------------------------------------------------------ set operations
    def intersect(self, other: Polytope) -> Polytope:
        """P ∩ Q, the stacked rows (call :meth:`minimal` to drop redundant ones)."""
        self._check_same_dim(other, "intersect")
        Fa, ga = self._rows()
        Fb, gb = other._rows()
        return Polytope(np.vstack([Fa, Fb]), np.concatenate([ga, gb]))

    def preimage(self, A: ArrayLike, b: ArrayLike | None = None) -> Polytope:
        r"""Pre-image under the affine map :math:`x \mapsto A x + b`:
        :math:`\{x : F (A x + b) \le g\}`. ``A`` has shape (n, k); the result lives in R^k."""
        A_ = _as_matrix(A, "A", "preimage")
        if A_.shape[0] != self.dim:
            raise DimensionError(
                f"preimage: A must have {self.dim} rows (one per coordinate of the set), got "
                f"shape {A_.shape}"
            )
        off = np.zeros(self.dim) if b is None else _as_vector(b, "b", "preimage")
        if off.shape != (self.dim,):
            raise DimensionError(f"preimage: b must have length {self.dim}, got {off.shape[0]}")
        F, g = self._rows()
        return Polytope(_finite_product("preimage", F, A_), g - F @ off)

    def _rows(self) -> tuple[Array, Array]:
        """Normalized rows (F, g) for building new sets (the canonical empty set if empty by
        a zero row)."""
        F, g, infeasible = self._normalized
        if infeasible or F.shape[0] == 0:
            return np.asarray(self.F, dtype=float), np.asarray(self.g, dtype=float)
        return F, g

    def affine_map(self, M: ArrayLike, t: ArrayLike | None = None) -> Polytope:
        r"""Image :math:`\{M x + t : x \in P\}` under an invertible M:
        :math:`\{y : F M^{-1} y \le g + F M^{-1} t\}`."""
        M_ = _as_matrix(M, "M", "affine_map")
        if M_.shape != (self.dim, self.dim):
            raise DimensionError(
                f"affine_map: M must be square of shape ({self.dim}, {self.dim}), got {M_.shape}"
            )
        cond = float(np.linalg.cond(M_))
        if not np.isfinite(cond) or cond > 1e12:
            raise IcmpcError(
                f"affine_map needs an invertible M (condition number {cond:.3g}); "
                "for a singular map use project() of a lifted set"
            )
        Minv = np.asarray(np.linalg.inv(M_), dtype=float)
        t_ = np.zeros(self.dim) if t is None else _as_vector(t, "t", "affine_map")
        if t_.shape != (self.dim,):
            raise DimensionError(f"affine_map: t must have length {self.dim}, got {t_.shape[0]}")
        F, g = self._rows()
        FM = _finite_product("affine_map", F, Minv)
        return Polytope(FM, g + FM @ t_)

    def scale(self, lam: float) -> Polytope:
        r""":math:`\lambda P = \{x : F x \le \lambda g\}` for :math:`\lambda > 0`."""
        lam_ = positive_float("scale", "lam", lam)
        F, g = self._rows()
        with np.errstate(over="ignore"):
            gl = lam_ * g
        if not np.all(np.isfinite(gl)):
            raise DimensionError(f"scale: lam = {lam_:g} makes the offsets overflow")
        return Polytope(F, gl)

    def pontryagin_difference(self, W: Polytope, D: ArrayLike | None = None) -> Polytope:
        r"""Erosion :math:`P \ominus DW = \{x : x + D w \in P\ \forall w \in W\}`
        = :math:`\{x : F_i x \le g_i - h_W(D^T F_i^T)\}` (the tightening of Algorithm 5).

        Raises
        ------
        EmptySetError
            If W is empty; an empty result is returned as a (possibly empty) polytope.
        """
        if not isinstance(W, Polytope):
            raise DimensionError(
                f"pontryagin_difference: W must be a Polytope, got {type(W).__name__}"
            )
        D_ = np.eye(self.dim) if D is None else _as_matrix(D, "D", "pontryagin_difference")
        if D_.shape != (self.dim, W.dim):
            raise DimensionError(
                f"pontryagin_difference: D must have shape ({self.dim}, {W.dim}), got {D_.shape}"
            )
        F, g = self._rows()
        h = np.asarray(W.support(F @ D_), dtype=float)
        if not np.all(np.isfinite(h)):
            raise UnboundedSetError("pontryagin_difference needs a bounded disturbance set W")
        return Polytope(F, g - h)

    # ------------------------------------------------------------------ more operations
    def minkowski_sum(self, other: Polytope) -> Polytope:
        r"""The Minkowski sum :math:`P \oplus Q = \{p + q : p \in P,\ q \in Q\}`, minimal.

        For bounded sets :math:`P \oplus Q = \mathrm{conv}\{v + w\}` over the vertices v of P
        and w of Q; its support function is :math:`h_{P \oplus Q} = h_P + h_Q`. The pairwise
        sums are formed in blocks of at most :data:`MEMORY_LIMIT` bytes; the hull of the union
        of the blocks' hull vertices is the hull of all sums. Flat summands (a segment, a
        point) are handled by :meth:`from_vertices`. The sum with an empty set is empty; with
        the whole space it is the whole space (for a nonempty P).

        Raises
        ------
        UnboundedSetError
            If one set is unbounded (and not the whole space).
        """
        self._check_same_dim(other, "minkowski_sum")
        if self.is_empty or other.is_empty:
            return Polytope.empty(self.dim)
        if self.is_whole or other.is_whole:
            return Polytope.whole(self.dim)
        self._require("minkowski_sum")
        other._require("minkowski_sum")
        V, W = self.vertices, other.vertices
        if V.shape[0] < W.shape[0]:
            V, W = W, V
        n = self.dim
        per = max(1, int(MEMORY_LIMIT) // (8 * n * 4 * max(1, W.shape[0])))
        if V.shape[0] <= per:
            return Polytope.from_vertices((V[:, None, :] + W[None, :, :]).reshape(-1, n))
        keep: Array = np.zeros((0, n))
        for i in range(0, V.shape[0], per):
            S = (V[i : i + per, None, :] + W[None, :, :]).reshape(-1, n)
            keep = Polytope.from_vertices(np.vstack([keep, S])).vertices
        return Polytope.from_vertices(keep)

    def bounding_box(self) -> Polytope:
        r"""The smallest box :math:`\{lo \le x \le hi\}` containing the set,
        :math:`hi_j = h_P(e_j)`, :math:`lo_j = -h_P(-e_j)`; as a polytope whose rows are
        :math:`e_1..e_n` then :math:`-e_1..-e_n` (so ``hi = B.g[:n]``, ``lo = -B.g[n:]``).
        From the vertices in up to 6 dimensions (or when they are known), else by 2n LPs.

        Raises
        ------
        EmptySetError, UnboundedSetError
        """
        self._require("bounding_box")
        n = self.dim
        if "vertices" in self.__dict__ or n <= 6:
            V = self.vertices
            lo, hi = V.min(axis=0), V.max(axis=0)
        else:
            E = np.vstack([np.eye(n), -np.eye(n)])
            h = np.asarray(self._support_lps(E), dtype=float)
            lo, hi = -h[n:], h[:n]
        return Polytope.from_box(np.minimum(lo, hi), np.maximum(lo, hi))

    def _support_lps(self, D: Array) -> Array:
        """Support values by one LP per direction, in a frame centred in the set and scaled to
        it (``inf`` where unbounded)."""
        F, g, _ = self._normalized
        ip = self._interior
        assert ip is not None
        x0, r = ip
        h = g - F @ x0
        sc = float(np.max(np.abs(h))) if h.size else 1.0
        if np.isfinite(r) and r > 0:
            sc = min(sc, max(r, 1e-12 * sc))
        sc = sc if sc > 0 else 1.0
        out = np.empty(D.shape[0])
        for k, dk in enumerate(D):
            res = solve_lp(-dk, F, h / sc)
            if res.status == "unbounded":
                out[k] = np.inf
            elif res.status != "optimal":
                raise SolverError(f"support: an LP over {self!r} returned {res.status}")
            else:
                out[k] = float(dk @ x0) - sc * res.fun
        return out

    def project_point(self, x: ArrayLike, solver: str = "daqp") -> Array:
        r"""The point of the set nearest to ``x`` (Euclidean),
        :math:`\arg\min_{y} \tfrac12 \|y - x\|^2` s.t. :math:`F y \le g`: ``x`` itself when it
        lies in the set, else the QP's solution through qpsolvers (``solver=``, DAQP by
        default), solved in a frame centred at the Chebyshev centre and scaled to the set.

        Raises
        ------
        DimensionError
            If ``x`` is not a finite vector of length n, or ``solver`` is not installed.
        EmptySetError
            If the set is empty.
        SolverError
            If the QP solver fails.
        """
        X2, single = self._points(x, "project_point", "x")
        if not single:
            raise DimensionError(
                f"project_point: x must be one point of length {self.dim}, got shape {X2.shape}"
            )
        import qpsolvers

        if not isinstance(solver, str) or solver not in qpsolvers.available_solvers:
            raise DimensionError(
                f"project_point: solver={show(solver)} is not an installed QP solver; choose "
                f"one of {sorted(qpsolvers.available_solvers)}"
            )
        self._require("project_point", bounded=False)
        xp = X2[0]
        F, g, _ = self._normalized
        if F.shape[0] == 0 or bool(np.all(F @ xp <= g)):
            return np.array(xp, dtype=float)
        x0, sc = _frame(F, g)
        sc = max(sc, 1e-300)
        h = (g - F @ x0) / sc
        try:
            z = qpsolvers.solve_qp(np.eye(self.dim), -(xp - x0) / sc, F, h, solver=solver)
        except Exception as e:  # a back end's own exception type
            raise SolverError(f"project_point: the QP solver {solver} failed: {e}") from e
        if z is None or not np.all(np.isfinite(z)):
            raise SolverError(f"project_point: the QP solver {solver} returned no solution")
        return np.asarray(x0 + sc * np.asarray(z, dtype=float), dtype=float)

    def affine_image(self, M: ArrayLike, c: ArrayLike | None = None) -> Polytope:
        r"""The image :math:`\{M x + c : x \in P\}` under any affine map, M of shape (m, n):
        non-square or singular (a projection, a lift into a higher space, a rank-deficient
        gain); minimal.

        A bounded set in up to 6 dimensions: the hull of the mapped vertices (exact; a flat
        image, e.g. from a singular M, is written as its affine hull and facets). Otherwise the
        projection onto y of the lifted set
        :math:`\{(x, y) : F x \le g,\ y = M x + c\}` (Fourier–Motzkin for unbounded sets).
        For an invertible square M, :meth:`affine_map` is the same set with rows
        :math:`F M^{-1}` (no hull).

        Raises
        ------
        DimensionError
            If M has not n columns or c not m entries.
        EmptySetError
            If the set is empty.
        """
        M_ = _as_matrix(M, "M", "affine_image")
        if M_.shape[1] != self.dim:
            raise DimensionError(
                f"affine_image: M must have {self.dim} columns (one per coordinate of the set), "
                f"got shape {M_.shape}"
            )
        m = M_.shape[0]
        c_ = np.zeros(m) if c is None else _as_vector(c, "c", "affine_image")
        if c_.shape != (m,):
            raise DimensionError(f"affine_image: c must have length {m}, got {c_.shape[0]}")
        if self.is_empty:
            return Polytope.empty(m)
        if self.is_bounded and (self.dim <= 6 or "vertices" in self.__dict__):
            with np.errstate(over="ignore", invalid="ignore"):
                Y = self.vertices @ M_.T + c_
            if not np.all(np.isfinite(Y)):
                raise DimensionError("affine_image: the map's entries are too large (overflow)")
            return Polytope.from_vertices(Y)
        if self.is_whole:
            raise UnboundedSetError(
                "affine_image: the image of the whole space is a subspace; give a bounded set"
            )
        F, g = self._rows()
        n = self.dim
        rows = np.vstack(
            [
                np.hstack([F, np.zeros((F.shape[0], m))]),
                np.hstack([M_, -np.eye(m)]),
                np.hstack([-M_, np.eye(m)]),
            ]
        )
        lifted = Polytope(rows, np.concatenate([g, -c_, c_]))
        return lifted.project(list(range(n, n + m)))

    # ------------------------------------------------------------------ saving and loading
    def to_dict(self) -> dict[str, object]:
        """The set as plain lists for JSON: ``{"dim", "F", "g"}`` of the minimal form, and
        ``"vertices"`` when the set is bounded and nonempty (the empty set is the canonical
        ``x_1 <= -1, -x_1 <= -1``; the whole space the zero row). Floats are kept whole
        (``json.dumps`` writes the shortest string that reads back to the same float), so
        :meth:`from_dict` gets the same rows and vertices bit for bit."""
        M = self.minimal()
        out: dict[str, object] = {
            "dim": self.dim,
            "F": np.asarray(M.F, dtype=float).tolist(),
            "g": np.asarray(M.g, dtype=float).tolist(),
        }
        if not M.is_empty and M.is_bounded:
            out["vertices"] = np.asarray(M.vertices, dtype=float).tolist()
        return out

    @classmethod
    def from_dict(cls, d: object, tol: float | None = None) -> Polytope:
        r"""The set saved by :meth:`to_dict` (or a ``{"F", "g", "vertices"}`` record of a
        results ``sets.json``, rounded or not), in minimal form with its vertices, certified.

        Rebuilding a set from its (F, g) alone recomputes its vertices, and near-degenerate
        vertices (a few 1e-9 apart, where more than n facets meet) do not come back: qhull's
        halfspace intersection of the 573 facets of the coupled 4-D example's stepwise C_7
        gives 2,895 points, some of its 1,305 vertices missing. With the vertices V saved,
        the set is certified instead of recomputed:

        1. :math:`F v \le g + \tau` for every saved vertex (so conv V ⊆ P up to τ);
        2. every facet :math:`a^T x \le b` of the hull of V that is not one of the saved rows
           has :math:`h_P(a) \le b + \tau` by an LP over P (so P ⊆ conv V up to τ);
        3. a saved row touched by fewer than n vertices (within τ) is not a facet: dropped.

        ``tol`` (τ, a distance) defaults to 1e-7 of the extent of V plus 1e-8 of its largest
        coordinate, above the rounding of a file that keeps 9 significant digits.

        Raises
        ------
        DimensionError
            If the record is malformed or its parts disagree in shape.
        IcmpcError
            If the saved vertices are not the vertices of the saved rows (with the step that
            failed and by how much).
        """
        who = "Polytope.from_dict"
        if not isinstance(d, dict) or "F" not in d or "g" not in d:
            raise DimensionError(
                f"{who}: expects a dict with 'F' and 'g' (and 'vertices'), got {show(d)}"
            )
        F = _as_matrix(d["F"], "F", who)
        g = _as_vector(d["g"], "g", who)
        if "dim" in d and d["dim"] != F.shape[1]:
            raise DimensionError(f"{who}: 'dim' is {show(d['dim'])} but F has {F.shape[1]} columns")
        P = cls(F, g)
        if d.get("vertices") is None:
            return P
        V = _as_matrix(d["vertices"], "vertices", who)
        if V.shape[1] != P.dim:
            raise DimensionError(
                f"{who}: vertices have {V.shape[1]} coordinates but F has {P.dim} columns"
            )
        return _certified(P, V, tol, who)

    def slice(self, fixed: int | Sequence[int], value: float | ArrayLike = 0.0) -> Polytope:
        r"""The section :math:`\{z : x \in P,\ x_{fixed} = v,\ x_{rest} = z\}` in the
        remaining coordinates (in their order), minimal; empty when the plane misses the set.

        Rows: :math:`F_{:, rest} z \le g - F_{:, fixed} v`. A facet normal along the fixed
        axes leaves a row of rounding noise in the rest (entries ~1e-15 of the row): taken as
        the zero row it is, relative to the row it came from (its largest remaining entry at
        most ``NOISE_TOL`` = 1e-12 of the row's largest entry), it is :math:`0 \le g_i - F_i v`:
        dropped when that holds up to rounding, an empty section when it does not. Normalized
        instead, it would be a halfspace of random direction through (or near) the slice.
        """
        n = self.dim
        idx = [fixed] if isinstance(fixed, (int, np.integer)) else fixed
        fx = _dims("slice", "fixed", idx, n)
        if len(fx) >= n:
            raise DimensionError(
                f"slice: fixing all {n} coordinates leaves no space; fix at most {n - 1}"
            )
        v = _as_vector(value, "value", "slice")
        if v.size == 1 and len(fx) > 1:
            v = np.full(len(fx), float(v[0]))
        if v.shape != (len(fx),):
            raise DimensionError(
                f"slice: value must have one entry per fixed coordinate ({len(fx)}), got {v.size}"
            )
        rest = [k for k in range(n) if k not in fx]
        F, g = self._rows()
        if self.is_empty:
            return Polytope.empty(len(rest))
        Fr, Ff = F[:, rest], F[:, fx]
        gs = g - Ff @ v
        noise = np.max(np.abs(Fr), axis=1) <= NOISE_TOL * np.max(np.abs(F), axis=1)
        rounding = _EPS * (np.abs(g) + np.abs(Ff) @ np.abs(v)) + NOISE_TOL * float(
            np.max(np.abs(g))
        )
        if np.any(gs[noise] < -rounding[noise]):
            return Polytope.empty(len(rest))
        if np.all(noise):
            return Polytope.whole(len(rest))
        S = Polytope(Fr[~noise], gs[~noise])
        return S.minimal() if S.is_bounded else S

    def project(
        self, dims: Sequence[int], method: Literal["auto", "vertex", "fm", "lp"] = "auto"
    ) -> Polytope:
        r"""Orthogonal projection onto the coordinates ``dims`` (in that order), minimal form.

        ``method="vertex"``: the hull of the projected vertices (bounded sets; cheap in low
        dimension, exponential in high dimension). ``method="lp"``: the convex-hull method of
        support LPs (Lassez & Lassez, 1992): grow an inner hull by maximising each of its
        facet normals over the set until no facet moves; cost grows with the facets of the
        *projection*, not of the set, so it suits lifted sets such as (1.17).
        ``method="fm"``: Fourier–Motzkin elimination (also for unbounded sets): while more
        than 4 coordinates remain, the rows are pruned by the exact combination-history rules
        (Kohler's and Chernikov's) and reduced by LPs, below by the hull after each step;
        the issue-20 example (a box in R^10 with :math:`|\sum x| \le 1`, onto 2
        coordinates) takes about 0.01 s. Its growth stays exponential in general: a step that
        would form more than 20,000 rows stops with a :class:`~icmpc.errors.SolverError`.
        ``"auto"``: ``"vertex"`` up to 6 dimensions, ``"lp"`` above, so a bounded set never
        goes to Fourier–Motzkin; an unbounded set always does (the other two need vertices or
        a bounded support).

        Robustness: when qhull fails on the vertex route (nearly degenerate sets, its "wide
        merge"), it is retried joggled, and then the projection is computed by support LPs;
        inside Fourier–Motzkin, redundancy falls back to one LP per row. No qhull error reaches
        the caller: what cannot be computed raises :class:`~icmpc.errors.SolverError`."""
        keep = self._dims_of("project", dims)
        if method not in ("auto", "vertex", "fm", "lp"):
            raise DimensionError(
                f"project: method must be 'auto', 'vertex', 'lp' or 'fm', got {show(method)}"
            )
        self._require("project", bounded=False)
        if method == "fm" or not self.is_bounded:
            return _fourier_motzkin(self, keep)
        if method == "vertex" or (method == "auto" and self.dim <= 6):
            try:
                return Polytope.from_vertices(self._vertices_qhull()[:, keep])
            except SolverError:
                pass  # qhull gave up even joggled: the support-LP route needs no vertices
        return _project_by_lps(self, keep)

    def _dims_of(self, who: str, dims: object) -> list[int]:
        if isinstance(dims, (str, bytes)) or not isinstance(dims, Sequence | np.ndarray):
            raise DimensionError(
                f"{who}: dims must be a sequence of coordinate indices, got {show(dims)}"
            )
        if any(
            isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) for i in dims
        ):
            raise DimensionError(f"{who}: dims must be integers, got {show(list(dims))}")
        keep = [int(i) for i in dims]
        if not keep or len(set(keep)) != len(keep) or min(keep) < 0 or max(keep) >= self.dim:
            raise DimensionError(
                f"{who}: dims must be distinct indices in 0..{self.dim - 1}, got {list(dims)}"
            )
        return keep

    def project_bounds(
        self, dims: Sequence[int], max_lps: int = 300, tol: float = 1e-7
    ) -> ProjectionBounds:
        r"""An inner and an outer polytope of the projection onto ``dims``, from at most
        ``max_lps`` support LPs: the convex-hull method of :meth:`project` (Lassez & Lassez,
        1992) stopped at a budget, for projections whose exact form has more vertices than
        one can afford LPs (the tube MPC's feasible set, a projection from 67 dimensions).

        Each LP maximises a direction :math:`d` over the set and gives a point :math:`y_d`
        of the projection and its support :math:`h(d)`. Then

        .. math::

            \operatorname{conv}\{y_d\} \;\subseteq\; \pi(P) \;\subseteq\;
            \{y : d^T y \le h(d) + \mu \ \forall d\},

        with a margin :math:`\mu` of 10 ``tol`` times the set's scale for the LPs'
        tolerances. The directions: plus and minus each axis and the diagonals, then the
        facet normals of the inner hull, round after round (a facet whose LP does not move
        it is a facet of the projection). When every facet is settled within the budget,
        ``exact`` is true and the inner polytope is the projection. The LPs are
        warm-started (:class:`~icmpc._lp.SupportLP`).

        Returns
        -------
        ProjectionBounds
            ``inner``, ``outer``, ``exact`` and the number of LPs solved.
        """
        keep = self._dims_of("project_bounds", dims)
        max_lps = positive_int("project_bounds", "max_lps", max_lps)
        tol = positive_float("project_bounds", "tol", tol)
        self._require("project_bounds")
        k = len(keep)
        if max_lps < 2 * k:
            raise DimensionError(
                f"project_bounds: max_lps must be at least {2 * k} (plus and minus each of "
                f"the {k} axes, so that the outer polytope is bounded), got {max_lps}"
            )
        if k == 1:
            P = self.project(keep, method="lp")
            return ProjectionBounds(P, P, True, 2)
        F, g, _ = self._normalized
        x0, sc = _frame(F, g)
        lp = SupportLP(F, (g - F @ x0) / sc, keep)
        xk = x0[keep]
        pts: list[Array] = []
        rows: list[tuple[Array, float]] = []

        def probe(d: Array) -> tuple[Array, float]:
            y, v = lp(d)
            pts.append(y)
            rows.append((d, v))
            return y, v

        starts = [s * e for e in np.eye(k) for s in (1.0, -1.0)]
        if k <= 4:  # and the 2^k diagonals
            signs = np.array(np.meshgrid(*[[1.0, -1.0]] * k)).reshape(k, -1).T
            starts += list(signs / np.sqrt(k))
        for d in starts[:max_lps]:
            probe(d)
        scale = max(1.0, float(np.max(np.abs(np.array(pts)))))
        # make the inner set full-dimensional: query the normals of its affine hull
        for _ in range(k):
            _, U, r = _affine_basis(np.array(pts))
            if r == k or lp.calls >= max_lps:
                break
            before = len(pts)
            for d in U[:, r:].T:
                for s_ in (1.0, -1.0):
                    if lp.calls < max_lps:
                        probe(s_ * d)
            if len(pts) == before:
                break
        done: set[tuple[float, ...]] = set()
        exact = False
        if _affine_basis(np.array(pts))[2] < k:  # flat (or the budget ran out): not refined
            exact = lp.calls < max_lps
        else:
            while lp.calls < max_lps:
                Fi, gi, _ = _hull(np.array(pts))
                grew = False
                for f, hh in zip(Fi, gi, strict=True):
                    key = tuple(np.round(np.concatenate([f, [hh]]), 10))
                    if key in done:
                        continue
                    if lp.calls >= max_lps:
                        break
                    _, val = probe(f)
                    if val > hh + tol * scale:
                        grew = True
                    else:
                        pts.pop()  # the facet stands: its optimum adds no point
                        done.add(key)
                if not grew and lp.calls < max_lps:
                    exact = True
                    break
        V = xk + sc * np.array(pts)
        inner = Polytope.from_vertices(V)
        D = np.array([d for d, _ in rows])
        h = np.array([v for _, v in rows])
        outer = Polytope(D, D @ xk + sc * (h + 10 * tol * scale))
        if exact:
            outer = inner
        return ProjectionBounds(inner, outer, exact, lp.calls)

    def _vertices_qhull(self) -> Array:
        """The vertices by qhull only (default, then joggled): :class:`SolverError` if both
        fail, without the (slow in 4-D and above) support-LP enumeration of :attr:`vertices`,
        because a projection has a faster fallback of its own."""
        if "vertices" in self.__dict__ or self.dim == 1 or not self.is_full_dimensional:
            return self.vertices
        F, g, _ = self._normalized
        V = _vertices_full(F, g, self._cheb_or_interior(), repr(self), lp_fallback=False)
        V.setflags(write=False)
        self.__dict__["vertices"] = V
        return V

    def contains_set(self, other: Polytope, tol: float | None = None) -> bool:
        r"""Whether ``other`` ⊆ self: :math:`h_{Q}(F_i) \le g_i + tol` for every row
        (support values by LP or by the vertices of ``other``). An empty ``other`` is contained.
        ``tol`` is a distance; by default 1e-7 of the larger set's extent (plus rounding).

        Memory: the rows x vertices products are formed in blocks of at most
        :data:`MEMORY_LIMIT` bytes (see :func:`memory_limit`)."""
        self._check_same_dim(other, "contains_set")
        if other.is_empty or self.is_whole:
            return True
        if self.is_empty or other.is_whole:
            return False
        t = self._pair_tol(other, tol, "contains_set")
        F, g, _ = self._normalized
        if other.is_bounded:  # block by block, stopping at the first row that fails
            return _all_within(F, g + t, other.vertices)
        h = np.asarray(other.support(F), dtype=float)
        return bool(np.all(h <= g + t))

    def _pair_tol(self, other: Polytope, tol: float | None, who: str) -> float:
        if tol is not None:
            return real_float(who, "tol", tol)
        return max(self._tol(None, who, 1e-7), other._tol(None, who, 1e-7))

    def equals(self, other: Polytope, tol: float | None = None) -> bool:
        """Set equality up to ``tol`` (mutual containment by support functions; ``tol`` a
        distance, by default 1e-7 of the sets' extent). Memory bounded as in
        :meth:`contains_set`."""
        self._check_same_dim(other, "equals")
        if self.is_empty or other.is_empty:
            return self.is_empty and other.is_empty
        t = self._pair_tol(other, tol, "equals")
        return self.contains_set(other, t) and other.contains_set(self, t)

    def _check_same_dim(self, other: Polytope, op: str) -> None:
        if not isinstance(other, Polytope):
            raise DimensionError(f"{op}: expects a Polytope, got {type(other).__name__}")
        if other.dim != self.dim:
            raise DimensionError(
                f"{op}: dimensions differ ({self.dim} vs {other.dim}); both sets must live in "
                "the same space"
            )


@dataclass(frozen=True)
class ProjectionBounds:
    """What :meth:`Polytope.project_bounds` returns: polytopes inside and around a projection,
    whether they coincide (the projection is exact) and the number of LPs solved."""

    inner: Polytope
    outer: Polytope
    exact: bool
    lps: int

    @property
    def volume(self) -> tuple[float, float]:
        """The projection's volume lies in this interval (lower, upper)."""
        return float(self.inner.volume), float(self.outer.volume)


def _certified(P: Polytope, V: Array, tol: float | None, who: str) -> Polytope:
    """P sealed with the vertices V after the checks of :meth:`Polytope.from_dict`."""
    Fn, gn, infeasible = P._normalized
    n = P.dim
    if infeasible or Fn.shape[0] == 0:
        raise IcmpcError(
            f"{who}: the rows are {'empty' if infeasible else 'the whole space'} but vertices are given"
        )
    L = float(np.max(np.ptp(V, axis=0))) if V.shape[0] > 1 else 0.0
    pos = float(np.max(np.abs(V)))
    t = real_float(who, "tol", tol) if tol is not None else 1e-7 * L + 1e-8 * pos + _EPS * pos
    slack = gn[:, None] - Fn @ V.T  # rows x vertices (the saved set's own size)
    worst = float(-np.min(slack))
    if worst > t:
        raise IcmpcError(
            f"{who}: a saved vertex lies {worst:.3g} outside the saved rows (tolerance {t:.3g}); "
            "the vertices are not those of the rows"
        )
    if n == 1 or L == 0.0:
        return P.minimal()
    H = Polytope.from_vertices(V)
    Fh, gh, _ = H._normalized
    # hull rows that are saved rows need no LP: h_P(F_j) <= g_j by definition
    scale = max(L, 1e-300)
    Hh = np.hstack([Fh, (gh / scale)[:, None]])
    Hs = np.hstack([Fn, (gn / scale)[:, None]])
    near = np.array([float(np.min(np.max(np.abs(Hs - r), axis=1))) for r in Hh])
    unmatched = np.flatnonzero(near > t / scale)
    for i in unmatched:
        hp = float(np.asarray(P._support_lps(Fh[i : i + 1]))[0])
        if hp > gh[i] + t:
            raise IcmpcError(
                f"{who}: the saved rows reach {hp - gh[i]:.3g} beyond the hull of the saved "
                f"vertices (tolerance {t:.3g}); a vertex is missing"
            )
    if not H.is_full_dimensional:  # flat: its minimal form is the hull of its vertices
        return H
    keep = np.sum(slack <= t, axis=1) >= n  # a facet holds at least n vertices
    idx = np.flatnonzero(keep)
    idx = idx[_first_of_clusters(Hs[idx], 1e-9)]  # no row twice
    # the saved rows themselves (already unit rows in a saved minimal form: bit for bit)
    Q = Polytope(np.asarray(P.F, dtype=float)[idx], np.asarray(P.g, dtype=float)[idx])
    return _seal(Q, np.array(V, dtype=float))


def joggle_count() -> int:
    """How many qhull computations so far had to be joggled (``QJ``) because the default one
    failed on nearly degenerate input: compare before and after a computation to know
    whether its hulls are exact to rounding or only to about 1e-11 of the extent."""
    return _JOGGLES[0]


def distinct_rows(P: Polytope, rel: float = 1e-7) -> int:
    r"""The number of rows of P that remain when rows closer than ``rel`` (max-norm, on unit
    normals and on offsets relative to the set's length, measured from its interior point)
    are merged: equal to the row count of a minimal form that is minimal at ``rel``."""
    F, g, infeasible = P._normalized
    if infeasible or F.shape[0] <= 1:
        return int(F.shape[0])
    ip = P._interior
    c = ip[0] if ip is not None else np.zeros(P.dim)
    L, _ = P._scales
    h = (g - F @ c) / (L if L > 0 else 1.0)
    return int(np.sum(_first_of_clusters(np.hstack([F, h[:, None]]), rel)))


def _max_products(D: Array, V: Array, limit: int | None = None) -> Array:
    r""":math:`\max_j D_i^T V_j` for every row i, in blocks: a block of b directions and c
    vertices forms a b x c product (8 b c bytes, twice with the temporary of the max), chosen
    so that 16 b c stays within ``limit`` bytes (default :data:`MEMORY_LIMIT`)."""
    lim = int(MEMORY_LIMIT if limit is None else limit)
    k, nv = D.shape[0], V.shape[0]
    if k * nv * 16 <= lim:  # one block: exactly the unblocked product
        return np.asarray(np.max(D @ V.T, axis=1), dtype=float)
    cv = int(min(nv, max(1, lim // 16)))
    rows = int(min(k, max(1, lim // (16 * cv))))
    out = np.full(k, -np.inf)
    for j in range(0, nv, cv):
        Vt = V[j : j + cv].T
        for i in range(0, k, rows):
            blk = np.max(D[i : i + rows] @ Vt, axis=1)
            np.maximum(out[i : i + rows], blk, out=out[i : i + rows])
    return out


def _all_within(F: Array, b: Array, V: Array, limit: int | None = None) -> bool:
    r"""Whether :math:`\max_j F_i^T V_j \le b_i` for every row i: the products of
    :func:`_max_products`, block by block within ``limit`` bytes, stopping at the first block
    with a row that fails."""
    lim = int(MEMORY_LIMIT if limit is None else limit)
    k, nv = F.shape[0], V.shape[0]
    if k * nv * 16 <= lim:
        return bool(np.all(np.max(F @ V.T, axis=1) <= b))
    cv = int(min(nv, max(1, lim // 16)))
    rows = int(min(k, max(1, lim // (16 * cv))))
    for j in range(0, nv, cv):
        Vt = V[j : j + cv].T
        for i in range(0, k, rows):
            if not np.all(np.max(F[i : i + rows] @ Vt, axis=1) <= b[i : i + rows]):
                return False
    return True


@contextlib.contextmanager
def memory_limit(nbytes: int) -> Iterator[None]:
    """Within the ``with`` block, :meth:`Polytope.support`, :meth:`Polytope.contains_set`
    and :meth:`Polytope.equals` form their products in blocks of at most ``nbytes`` bytes
    (the module's :data:`MEMORY_LIMIT`, restored on exit; at least 1024).

    Examples
    --------
    >>> with memory_limit(64 * 2**20):  # 64 MiB
    ...     ok = Polytope.from_box([-1, -1], [1, 1]).equals(Polytope.from_box([-1, -1], [1, 1]))
    """
    global MEMORY_LIMIT
    lim = positive_int("memory_limit", "nbytes", nbytes)
    if lim < 1024:
        raise DimensionError(f"memory_limit: nbytes = {lim} is below 1024; give a bound in bytes")
    old = MEMORY_LIMIT
    MEMORY_LIMIT = lim
    try:
        yield
    finally:
        MEMORY_LIMIT = old


def _finite_product(who: str, F: Array, A: Array) -> Array:
    """F @ A, or a DimensionError when it overflows (entries of A beyond the float range)."""
    with np.errstate(over="ignore", invalid="ignore"):
        FA = F @ A
    if not np.all(np.isfinite(FA)):
        raise DimensionError(f"{who}: the map's entries are too large (F @ A overflows)")
    return FA


def _interval(F: Array, g: Array) -> tuple[float, float]:
    """``(lo, hi)`` of a bounded nonempty 1-D set {F x <= g} (rows normalized: F = +-1)."""
    pos, neg = F[:, 0] > 0, F[:, 0] < 0
    return float(np.max(g[neg] / F[neg, 0])), float(np.min(g[pos] / F[pos, 0]))


def _vertices_full(
    F: Array, g: Array, ip: tuple[Array, float], name: str, lp_fallback: bool
) -> Array:
    """Vertices of the full-dimensional bounded {F x <= g} (rows normalized) around the interior
    point ``ip = (x0, r)``: qhull's halfspace intersection in z = (x - x0) / r, retried joggled,
    then (``lp_fallback``) the support-LP enumeration; intersections closer than 1e-10 of the
    extent merged."""
    x0, r = ip
    n = F.shape[1]
    s = r if np.isfinite(r) and r > 0 else 1.0
    h = (g - F @ x0) / s
    halfspaces = np.hstack([F, -h[:, None]])
    pts: Array | None = None
    err: Exception | None = None
    for opts in (None, "QJ"):
        try:
            hs = HalfspaceIntersection(halfspaces, np.zeros(n), qhull_options=opts)
            _JOGGLES[0] += opts is not None
        except (QhullError, ValueError) as e:
            err = e
            continue
        pts = hs.intersections
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if pts.shape[0] > n:
            break
        pts = None
    if pts is None:
        if not lp_fallback:
            raise SolverError(
                f"vertices: qhull could not intersect the {F.shape[0]} halfspaces of {name} "
                f"({_qhull_code(err) if err else 'too few intersections'}), even joggled"
            ) from err
        try:
            pts = _support_points(F, h)
        except SolverError as e:
            raise SolverError(
                f"vertices: qhull could not intersect the {F.shape[0]} halfspaces of {name} "
                f"({_qhull_code(err) if err else 'too few intersections'}), and the support-LP "
                f"fallback failed too: {e}"
            ) from (err or e)
    ext = float(np.max(np.ptp(pts, axis=0)))
    floor = _EPS * float(np.max(np.abs(pts)))
    pts = pts[_first_of_clusters(pts, max(1e-10 * ext, floor))]
    return np.asarray(x0 + s * pts, dtype=float)


def _support_points(F: Array, g: Array, tol: float = 1e-9) -> Array:
    """The vertices of the bounded full-dimensional {F x <= g} (scaled to about unit size) by
    the convex-hull method of support LPs (Lassez & Lassez, 1992), without qhull's halfspace
    intersection: grow an inner hull from LP optima until no facet moves."""
    n = F.shape[1]
    P = Polytope(F, g)
    return _project_by_lps(P, list(range(n)), tol=tol).vertices


def _check_facets_are_rows(
    P: Polytope, Fm: Array, gm: Array, Vm: Array, F: Array, g: Array, c: Array
) -> None:
    """A :class:`SolverError` when a facet of the hull (Fm, gm) of P's computed vertices Vm is
    none of P's own rows (F, g): the vertices are wrong (see :meth:`Polytope.minimal`)."""
    from scipy.spatial import cKDTree

    L = float(np.max(np.ptp(Vm, axis=0)))
    L = L if L > 0 else 1.0
    tree = cKDTree(np.hstack([F, ((g - F @ c) / L)[:, None]]))
    d, _ = tree.query(np.hstack([Fm, ((gm - Fm @ c) / L)[:, None]]), p=np.inf)
    bad = int(np.sum(d > 1e-7))
    if bad:
        closest = float(cKDTree(Vm).query(Vm, k=2)[0][:, 1].min()) if len(Vm) > 1 else L
        raise SolverError(
            f"minimal: {bad} of the {len(gm)} facets of the hull of the {len(P.vertices)} "
            f"vertices qhull found for {P!r} are none of its rows (off by up to {float(np.max(d)):.2g} of its "
            f"size): the vertices are unreliable (nearly degenerate: {closest:.2g} apart) and "
            "the set core has no exact hull to fall back to; a set saved with to_dict() loads "
            "with from_dict() without recomputing its vertices"
        )


def _seal(P: Polytope, V: Array) -> Polytope:
    """Cache the vertices ``V`` (from a hull) on the minimal polytope ``P``; returns ``P``."""
    V = _ccw(V) if P.dim == 2 else V
    V.setflags(write=False)
    P.__dict__["vertices"] = V
    P.__dict__["_minimal"] = P
    return P


def _frame(F: Array, g: Array) -> tuple[Array, float]:
    """A centre (the Chebyshev centre, or the origin when there is none) and a length scale
    (the largest offset from it) in which LPs over {F x <= g} are well scaled."""
    cb = _chebyshev(F, g) if F.shape[0] else None
    x0 = cb[0] if cb is not None else np.zeros(F.shape[1])
    h = g - F @ x0
    sc = float(np.max(np.abs(h))) if h.size else 1.0
    if cb is not None and np.isfinite(cb[1]) and cb[1] > 0:
        sc = min(sc, max(cb[1], 1e-12 * sc))
    return x0, sc if sc > 0 and np.isfinite(sc) else 1.0


def _lp_nonredundant(F: Array, g: Array) -> tuple[Array, Array]:
    r"""Keep the rows of normalized (F, g) that are not implied by the others:
    row i is redundant iff :math:`\max F_i y` s.t. the other rows and :math:`F_i y \le h_i + 1`
    stays :math:`\le h_i` (in a frame centred in the set and scaled to it, so the test is
    relative)."""
    x0, sc = _frame(F, g)
    h = (g - F @ x0) / sc
    keep = np.ones(F.shape[0], dtype=bool)
    for i in range(F.shape[0]):
        others = keep.copy()
        others[i] = False
        A = np.vstack([F[others], F[i : i + 1]])
        b = np.concatenate([h[others], [h[i] + 1.0]])
        res = solve_lp(-F[i], A, b)
        if res.status == "optimal" and -res.fun <= h[i] + GEOM_TOL:
            keep[i] = False
    return F[keep], g[keep]


def _project_by_lps(P: Polytope, keep: list[int], tol: float = 1e-7) -> Polytope:
    """Convex-hull method: exact projection of a bounded polytope by support LPs.

    The LPs are solved in a frame centred at the Chebyshev centre and scaled to the set, and
    ``tol`` is relative to that scale (above HiGHS' feasibility tolerance, so an LP optimum
    that only repeats a known vertex to solver accuracy does not count as growth)."""
    F, g, _ = P._normalized
    x0, sc = _frame(F, g)
    h = (g - F @ x0) / sc
    k = len(keep)

    def support_point(d: Array) -> tuple[Array, float]:
        c = np.zeros(P.dim)
        c[keep] = -d
        res = solve_lp(c, F, h)
        if res.status != "optimal" or res.x is None:  # bounded and nonempty: cannot happen
            raise SolverError(f"project: a support LP returned {res.status}")
        return res.x[keep], -res.fun

    def back(Fy: Array, gy: Array, Vy: Array) -> Polytope:
        xk = x0[keep]
        return _seal(Polytope(Fy, gy * sc + Fy @ xk), xk + sc * Vy)

    pts = [support_point(s * e)[0] for e in np.eye(k) for s in (1.0, -1.0)]
    scale = max(1.0, float(np.max(np.abs(np.array(pts)))))  # the extent in the LP frame
    if k == 1:
        Y = np.array(pts)
        return Polytope.from_vertices(x0[keep] + sc * Y)
    # make the inner set full-dimensional: query normals of its affine hull
    for _ in range(k):
        Pm = np.array(pts)
        c, U, r = _affine_basis(Pm)
        if r == k:
            break
        grew = False
        for d in U[:, r:].T:
            for s in (1.0, -1.0):
                y, _ = support_point(s * d)
                if abs((y - c) @ d) > tol * scale:
                    pts.append(y)
                    grew = True
        if not grew:  # the projection is flat: the hull of the points found is it
            return Polytope.from_vertices(x0[keep] + sc * np.array(pts))
    done: set[tuple[float, ...]] = set()
    while True:
        Fi, gi, Vi = _hull(np.array(pts))
        new = False
        for f, hh in zip(Fi, gi, strict=True):
            key = tuple(np.round(np.concatenate([f, [hh]]), 12))
            if key in done:
                continue
            y, val = support_point(f)
            known = np.min(np.linalg.norm(np.array(pts) - y, axis=1)) <= tol * scale
            if val > hh + tol * scale and not known:
                pts.append(y)
                new = True
            else:
                done.add(key)
        if not new:
            return back(Fi, gi, Vi)


#: Fourier–Motzkin removes the redundant rows of a step's result with the hull (qhull) while
#: at most this many coordinates remain; above, it keeps the rows that the combination-history
#: rules (Kohler's and Chernikov's) keep, and removes the rest by LPs at the end
_FM_HULL_DIM = 4
#: above :data:`_FM_HULL_DIM`, the rows that the history rules keep are reduced by LPs (and
#: the histories restarted) when there are more than this many
_FM_LP_ROWS = 1000
#: an elimination step above :data:`_FM_HULL_DIM` that would form more rows than this stops
#: with a :class:`~icmpc.errors.SolverError` (Fourier–Motzkin's growth is exponential)
_FM_MAX_ROWS = 20_000


def _fourier_motzkin(P: Polytope, keep: list[int]) -> Polytope:
    r"""Fourier–Motzkin elimination of the coordinates not in ``keep``; minimal form.

    A combined row whose entries cancel to rounding (relative to the two rows it comes from)
    is cleaned to exact zeros, so that it cannot become a spurious facet.

    Redundancy. While more than :data:`_FM_HULL_DIM` coordinates remain after a step, each
    row carries its history, the set of input rows it is a positive combination of, and two
    exact rules drop rows without an LP (Chernikov 1965; Kohler 1967; Imbert 1990): after
    :math:`k` eliminations a row combining more than :math:`k + 1` input rows is redundant,
    and so is a row whose history strictly contains another row's (one of two rows with the
    same history is dropped: they are the same inequality). The rows these rules keep are
    the extreme rays of the projection cone, a superset of the facets; they are reduced by
    one LP per row (:func:`_lp_nonredundant`, after dropping duplicate and dominated parallel
    rows) at the end, or as soon as there are more than :data:`_FM_LP_ROWS` of them (then the
    histories restart from the reduced rows: the rules hold only for histories over a fixed
    input system, none of whose extreme rays was dropped). From :data:`_FM_HULL_DIM`
    coordinates down, each step's result is made minimal by the hull (bounded sets) or by
    one LP per row, as before; a set of at most ``_FM_HULL_DIM + 1`` dimensions never takes
    the history route."""
    F, g, infeasible = P._normalized
    if infeasible:
        raise EmptySetError(f"project needs a nonempty polytope; {P!r} is empty")
    cols = list(range(P.dim))
    H: NDArray[np.bool_] | None = None  # the histories, while the rules are in use
    done = 0  # eliminations since the histories (re)started
    reduced = True  # whether the rows are free of redundancy (no rule step since the last LPs)
    for j in [c for c in range(P.dim) if c not in keep]:
        k = cols.index(j)
        if len(cols) - 1 > _FM_HULL_DIM:
            if H is None:
                F, g = _fm_dedupe(F, g)
                H, done = np.eye(F.shape[0], dtype=bool), 0
            done += 1
            F, g, H = _fm_rule_step(P, keep, F, g, H, k, done)
            reduced = False
            if F.shape[0] > _FM_LP_ROWS:
                F, g = _lp_reduce(F, g)
                H, reduced = None, True
        else:
            F, g = _fm_hull_step(P, keep, F, g, k)
            H, reduced = None, True
        cols.pop(k)
    order = [cols.index(c) for c in keep]
    if not reduced:  # more than _FM_HULL_DIM coordinates kept: minimal by LPs, not by a hull
        F, g = _lp_reduce(F, g)
        return Polytope(F[:, order], g)
    R = Polytope(F[:, order], g)
    try:
        return R.minimal()
    except SolverError:
        if R.is_bounded:
            return _project_by_lps(R, list(range(len(keep))))
        raise


def _fm_hull_step(P: Polytope, keep: list[int], F: Array, g: Array, k: int) -> tuple[Array, Array]:
    """One elimination step with its result made minimal by the hull (bounded) or LPs."""
    a = F[:, k]
    pos, neg, zer = a > 1e-12, a < -1e-12, np.abs(a) <= 1e-12
    rows = [F[zer]]
    offs = [g[zer]]
    if pos.any() and neg.any():
        Fp, gp = F[pos] / a[pos, None], g[pos] / a[pos]
        Fn, gn = F[neg] / -a[neg, None], g[neg] / -a[neg]
        comb = (Fp[:, None, :] + Fn[None, :, :]).reshape(-1, F.shape[1])
        size = (np.abs(Fp)[:, None, :] + np.abs(Fn)[None, :, :]).reshape(-1, F.shape[1])
        comb[np.abs(comb) <= 1e-13 * np.max(size, axis=1, keepdims=True)] = 0.0
        rows.append(comb)
        offs.append((gp[:, None] + gn[None, :]).reshape(-1))
    F = np.delete(np.vstack(rows), k, axis=1)
    g = np.concatenate(offs)
    F, g, infeasible = _normalize(F, g)
    _fm_check(P, keep, F, infeasible)
    F, g = _fm_dedupe(F, g)
    Q = Polytope(F, g)
    if Q.is_bounded:
        try:
            Q = Q.minimal()
        except SolverError:  # qhull gave up: exact redundancy removal by LPs instead
            Q = Polytope(*_lp_nonredundant(F, g))
    else:
        Q = Polytope(*_lp_nonredundant(F, g))
    return Q._normalized[0], Q._normalized[1]


def _fm_dedupe(F: Array, g: Array) -> tuple[Array, Array]:
    """:func:`_dedupe` with offsets relative to their median size, not their largest: a
    combination whose normal nearly cancels has a huge normalized offset (a far, harmless
    row), and offsets relative to it would merge parallel rows of the set that are far apart
    (a smaller length only makes the test stricter)."""
    a = np.abs(g)
    med = float(np.median(a)) if a.size else 0.0
    L = med if med > 0 else float(np.max(a)) if a.size else 1.0
    return _dedupe(F, g, length=L if L > 0 else 1.0)


def _fm_check(P: Polytope, keep: list[int], F: Array, infeasible: bool) -> None:
    """The errors of an elimination step: an infeasible row, or no row left."""
    if infeasible:
        raise EmptySetError("Fourier–Motzkin found the polytope empty")
    if F.shape[0] == 0:
        raise UnboundedSetError(
            f"the projection of {P!r} onto dims {keep} is the whole space; it has no H-representation"
        )


def _fm_rule_step(
    P: Polytope,
    keep: list[int],
    F: Array,
    g: Array,
    H: NDArray[np.bool_],
    k: int,
    done: int,
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """One elimination step of column ``k`` keeping only the rows that the history rules
    allow after ``done`` eliminations (see :func:`_fourier_motzkin`); ``H`` the histories."""
    a = F[:, k]
    pos, neg, zer = a > 1e-12, a < -1e-12, np.abs(a) <= 1e-12
    rows, offs, hists = [F[zer]], [g[zer]], [H[zer]]
    if pos.any() and neg.any():
        Fp, gp = F[pos] / a[pos, None], g[pos] / a[pos]
        Fn, gn = F[neg] / -a[neg, None], g[neg] / -a[neg]
        Hp, Hn = H[pos], H[neg]
        ip, jn = _kohler_pairs(Hp, Hn, done + 1)
        formed = len(ip) + int(np.sum(zer))
        if formed > _FM_MAX_ROWS:
            raise SolverError(
                f"project(method='fm'): eliminating a coordinate of {P!r} ({F.shape[1]} left) "
                f"would form {formed} rows, more than {_FM_MAX_ROWS} (Fourier–Motzkin grows "
                "exponentially); for a bounded set use method='lp' or 'auto'"
            )
        comb = Fp[ip] + Fn[jn]
        size = np.abs(Fp[ip]) + np.abs(Fn[jn])
        comb[np.abs(comb) <= 1e-13 * np.max(size, axis=1, keepdims=True)] = 0.0
        rows.append(comb)
        offs.append(gp[ip] + gn[jn])
        hists.append(Hp[ip] | Hn[jn])
    F = np.delete(np.vstack(rows), k, axis=1)
    g = np.concatenate(offs)
    H = np.vstack(hists)
    F, g, infeasible, kept = _normalize_mask(F, g)
    _fm_check(P, keep, F, infeasible)
    H = H[kept]
    mask = _chernikov(H)
    return F[mask], g[mask], H[mask]


def _block_rows(cols: int) -> int:
    """Rows of a block of a (rows x cols) float64 product and its temporaries (4 arrays)
    within :data:`MEMORY_LIMIT`."""
    return int(max(1, MEMORY_LIMIT // (32 * max(cols, 1))))


def _kohler_pairs(
    Hp: NDArray[np.bool_], Hn: NDArray[np.bool_], limit: int
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    r"""The pairs (i, j), in row-major order, whose joined history has at most ``limit`` input
    rows (Kohler's rule): :math:`|H_i| + |H_j| - |H_i \cap H_j| \le` ``limit``."""
    A, B = Hp.astype(float), Hn.astype(float)
    sa, sb = A.sum(axis=1), B.sum(axis=1)
    out_i: list[NDArray[np.intp]] = []
    out_j: list[NDArray[np.intp]] = []
    step = _block_rows(len(B))
    for i0 in range(0, len(A), step):
        union = sa[i0 : i0 + step, None] + sb[None, :] - A[i0 : i0 + step] @ B.T
        ii, jj = np.nonzero(union <= limit + 0.5)
        out_i.append(ii + i0)
        out_j.append(jj)
    return np.concatenate(out_i), np.concatenate(out_j)


def _chernikov(H: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Mask of the rows to keep by Chernikov's rule: a row whose history strictly contains
    another row's is dropped, and of rows with the same history the first is kept."""
    A = H.astype(float)
    s = A.sum(axis=1)
    m = len(A)
    idx = np.arange(m)
    drop = np.zeros(m, dtype=bool)
    step = _block_rows(m)
    for i0 in range(0, m, step):
        inter = A[i0 : i0 + step] @ A.T  # |H_i and H_j|
        si = s[i0 : i0 + step, None]
        sub = np.abs(inter - s[None, :]) < 0.5  # H_j inside H_i
        earlier = idx[None, :] < idx[i0 : i0 + step, None]
        drop[i0 : i0 + step] = np.any(
            sub & ((s[None, :] < si - 0.5) | ((np.abs(s[None, :] - si) < 0.5) & earlier)), axis=1
        )
    return ~drop


def _drop_dominated(F: Array, g: Array) -> tuple[Array, Array]:
    """Of rows of normalized (F, g) with the same normal (to 1e-12), keep the one with the
    smallest offset (the first of equal ones); the rows keep their order."""
    if F.shape[0] <= 1:
        return F, g
    _, inv = np.unique(np.round(F * 1e12), axis=0, return_inverse=True)
    inv = np.asarray(inv).reshape(-1)
    order = np.lexsort((np.arange(len(g)), g, inv))
    ginv = inv[order]
    first = order[np.concatenate([[True], ginv[1:] != ginv[:-1]])]
    mask = np.zeros(len(g), dtype=bool)
    mask[first] = True
    return F[mask], g[mask]


def _lp_reduce(F: Array, g: Array) -> tuple[Array, Array]:
    """The nonredundant rows of normalized (F, g): duplicates and dominated parallel rows
    dropped first, then one LP per remaining row (:func:`_lp_nonredundant`)."""
    F, g = _fm_dedupe(*_drop_dominated(F, g))
    return _lp_nonredundant(F, g)
