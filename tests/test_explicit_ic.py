"""Explicit interpolation control (issue 9): the partition of C_N and its affine laws against
the LP of Algorithm 1, on 10,000 states per problem, boundaries of C_N and Omega included.

- c equals the LP's c (InterpolationControl, and scipy's linprog on a subset) to 1e-9;
- u equals the LP's u where the LP's optimal split is unique (simplicial facets of the IC
  graph; here every facet is one), to 1e-9;
- everywhere u is a valid IC input: inside U, and the successor's c does not exceed c (1e-9;
  for the robust and tracking designs, for every vertex system and corners of W)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from icmpc import InfeasibleError
from icmpc.control import (
    ExplicitInterpolationControl,
    InterpolationControl,
    design_ic,
    design_tracking_ic,
)
from icmpc.models import (
    polytopic_error_model,
    reference_range,
    seed_constraints,
    straight_line_error_model,
    tracking_model,
)
from icmpc.references import StraightLine

from .lpcheck import normalized
from .test_boundary import ic_c_linprog

X, U = seed_constraints()
A, B = straight_line_error_model(1.0, 0.1)


def states(d, k: int, seed: int) -> np.ndarray:
    """k states of C_N: boundary of C_N (vertices, random directions at gauge 1), boundary
    of Omega (gauge 1 in Omega), and uniform samples inside."""
    rng = np.random.default_rng(seed)
    n = d.C_N.dim
    FN, gN = normalized(np.asarray(d.C_N.F), np.asarray(d.C_N.g))
    Fo, go = normalized(np.asarray(d.Omega.F), np.asarray(d.Omega.g))
    dirs = rng.normal(size=(k // 4, n))
    on_cn = dirs / np.max(dirs @ (FN / gN[:, None]).T, axis=1)[:, None]
    on_om = dirs / np.max(dirs @ (Fo / go[:, None]).T, axis=1)[:, None]
    V = d.C_N.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    inside = []
    while len(inside) < k - 2 * (k // 4) - len(V):
        cand = rng.uniform(lo, hi, size=(4 * k, n))
        inside.extend(cand[np.all(cand @ FN.T <= gN, axis=1)])
    return np.vstack([V, on_cn, on_om, np.array(inside[: k - 2 * (k // 4) - len(V)])])


@pytest.fixture(scope="module", params=["nominal", "robust"])
def seed_design(request):
    if request.param == "nominal":
        return request.param, design_ic(A, B, X, U, N=60)
    As, Bs = polytopic_error_model(0.8, 1.0, 0.1)
    return request.param, design_ic(As, Bs, X, U, N=60)


def test_explicit_equals_the_lp_on_the_seed_problems(seed_design):
    _, d = seed_design
    ex = ExplicitInterpolationControl.from_design(d)
    lp = InterpolationControl.from_design(d)
    assert bool(np.all(ex._part.simplicial))  # every facet a simplex: the split is unique
    pts = states(d, 10_000, seed=1)
    assert len(pts) == 10_000
    worst_dc = worst_du = worst_dr = worst_up = 0.0
    for x in pts:
        r_ex, r_lp = ex.control(x), lp.control(x)
        worst_dc = max(worst_dc, abs(r_ex.c - r_lp.c))
        worst_du = max(worst_du, float(np.max(np.abs(r_ex.u - r_lp.u))))
        worst_dr = max(worst_dr, float(np.max(np.abs(r_ex.r_v - r_lp.r_v))))
        np.testing.assert_allclose(r_ex.r_v + r_ex.r_o, x, atol=1e-12)
        assert np.max(np.abs(r_ex.u)) <= 1.0 + 1e-12
        for Ai, Bi in zip(d.A, d.B, strict=True):  # every vertex system (robust)
            c_next = ex.control(Ai @ x + Bi @ r_ex.u).c
            worst_up = max(worst_up, c_next - r_ex.c)
    assert worst_dc <= 1e-9, worst_dc
    assert worst_du <= 1e-9, worst_du
    assert worst_dr <= 1e-9, worst_dr  # the same (unique) split
    assert worst_up <= 1e-9, worst_up
    # an independent LP (scipy's linprog) on a subset
    FN, gN = normalized(np.asarray(d.C_N.F), np.asarray(d.C_N.g))
    for x in pts[::200]:
        c_ref = ic_c_linprog(x, FN, gN, np.asarray(d.Omega.F), np.asarray(d.Omega.g))
        assert ex.control(x).c == pytest.approx(c_ref, abs=1e-8)


def test_explicit_tracking_ic_in_3d():
    m = tracking_model(reference_range(StraightLine(speed=1.0)), omega_bounds=(-0.5, 0.5))
    d = design_tracking_ic(m, N=8, directions=80)
    ex = ExplicitInterpolationControl.from_design(d)
    lp = InterpolationControl.from_design(d)
    rng = np.random.default_rng(2)
    corners = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * m.w_max
    lo, hi = m.U.vertices.min(axis=0), m.U.vertices.max(axis=0)
    worst_dc = worst_up = 0.0
    for x in states(d, 1500, seed=3):
        r_ex = ex.control(x)
        worst_dc = max(worst_dc, abs(r_ex.c - lp.control(x).c))
        assert np.all(r_ex.u >= lo - 1e-12) and np.all(r_ex.u <= hi + 1e-12)
        for Ai, Bi in zip(d.A, d.B, strict=True):
            w = corners[rng.integers(len(corners))]
            worst_up = max(worst_up, ex.control(Ai @ x + Bi @ r_ex.u + w).c - r_ex.c)
    assert worst_dc <= 1e-9, worst_dc
    assert worst_up <= 1e-9, worst_up


def test_export_and_outside(tmp_path, seed_design):
    _, d = seed_design
    ex = ExplicitInterpolationControl.from_design(d)
    nbytes = ex.to_json(tmp_path / "eic.json")
    data = json.loads((tmp_path / "eic.json").read_text())
    assert nbytes == (tmp_path / "eic.json").stat().st_size
    assert len(data["regions"]) == ex.n_regions > 50
    # the exported laws reproduce the controller at a region's centroid
    reg = data["regions"][7]
    xc = np.mean(reg["vertices"], axis=0)[:2]
    u = np.array(reg["L"]) @ xc + np.array(reg["l"])
    np.testing.assert_allclose(ex.control(xc).u, u, atol=1e-12)
    hbytes = ex.to_c_header(tmp_path / "eic.h")
    text = (tmp_path / "eic.h").read_text()
    assert hbytes == len(text.encode()) and f"REGIONS {ex.n_regions}" in text
    with pytest.raises(InfeasibleError, match=r"gauge is \d"):
        ex.control([5.0, 5.0])
