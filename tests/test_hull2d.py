"""The plane hull under the projections and the 2-D sets (``icmpc.polytope._hull2d``):
every point it is given lies inside the polygon it returns, checked edge by edge (not by the
chain that built it), also when points of a near-vertical edge have x that differ only in
their last bits (the case that lost a vertex: three points of the edge x = -1.84 whose
order by x was not their order along the edge)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from icmpc.polytope import GEOM_TOL, _hull2d


def _outside_by(points: np.ndarray, V: np.ndarray) -> float:
    """The largest distance of a point outside the counter-clockwise polygon V (edge by
    edge: the outward normal of V[i] -> V[i+1])."""
    E = np.roll(V, -1, axis=0) - V
    N = np.column_stack([E[:, 1], -E[:, 0]])
    N /= np.linalg.norm(N, axis=1)[:, None]
    d = points @ N.T - np.einsum("ij,ij->i", N, V)[None, :]
    return float(d.max())


def _tol(points: np.ndarray) -> float:
    return 10 * max(GEOM_TOL * float(np.ptp(points, axis=0).max()), 1e-15)


def test_near_vertical_edge_keeps_its_end_vertices() -> None:
    # the four support points the LP projection of the 9-D set gave (tests/test_fm_projection)
    P = np.array(
        [
            [4.159518697143014, 1.1861059929796403],
            [-1.8404813028569873, -0.49735545054862856],
            [-1.840481302856986, 1.4830532749771512],
            [-1.840481302856987, -4.516946725022849],
        ]
    )
    V = _hull2d(P)
    assert len(V) == 3  # the middle point of the vertical edge is on it: dropped
    assert _outside_by(P, V) <= _tol(P)
    assert np.any(np.all(P[3] == V, axis=1))  # the edge's lower end is a vertex


@settings(max_examples=150, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(3, 12),
    st.sampled_from(["x", "y"]),
)
def test_every_point_is_inside_the_hull(seed: int, n_edge: int, axis: str) -> None:
    """Random points and a near-axis-parallel edge (its points' coordinate across the edge
    off by a few units in the last place, in a random order): each point is inside the hull
    to the hull's tolerance, and the edge's two ends are vertices."""
    rng = np.random.default_rng(seed)
    cloud = rng.uniform(-1, 1, size=(int(rng.integers(3, 20)), 2))
    k = 0 if axis == "x" else 1
    edge = np.empty((n_edge, 2))
    edge[:, k] = -1.5 + rng.integers(-4, 5, n_edge) * np.spacing(1.5)
    edge[:, 1 - k] = np.sort(rng.uniform(-1.2, 1.2, n_edge))
    rng.shuffle(edge)
    pts = np.vstack([cloud, edge])
    V = _hull2d(pts)
    assert _outside_by(pts, V) <= _tol(pts)
    lo = edge[np.argmin(edge[:, 1 - k])]
    hi = edge[np.argmax(edge[:, 1 - k])]
    for end in (lo, hi):
        assert np.min(np.linalg.norm(V - end, axis=1)) <= _tol(pts)
