"""StepLP's per-active-set cache and the opt-in reuse of the last vertex (issue 9): the cache
changes no number (a controller whose cache is emptied before every step gives the same
bits), it stays bounded, and reuse_vertex=True keeps the LP's optimum (c to 1e-9, inputs
inside U) while it skips DAQP where the active set repeats along a closed loop."""

from __future__ import annotations

import numpy as np

from icmpc.control import InterpolationControl, design_ic
from icmpc.control import base as control_base
from icmpc.models import seed_constraints, straight_line_error_model
from icmpc.simulate import simulate_linear

X, U = seed_constraints()
A, B = straight_line_error_model(1.0, 0.1)
D = design_ic(A, B, X, U, N=60)
STATES = [
    x
    for x in simulate_linear(InterpolationControl.from_design(D), A, B, [-5.0, 4.2], 120).state
    if not D.Omega.contains(x)
]


def test_the_active_set_cache_changes_no_number():
    cached, fresh = InterpolationControl.from_design(D), InterpolationControl.from_design(D)
    for x in STATES:
        fresh._lp._polish_cache.clear()  # every active set factorized anew
        a, b = cached.control(x), fresh.control(x)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.r_v, b.r_v)
        assert a.c == b.c
    assert 0 < len(cached._lp._polish_cache) < len(STATES)  # active sets repeat


def test_the_cache_is_bounded(monkeypatch):
    monkeypatch.setattr(control_base, "_POLISH_CACHE", 3)
    ic = InterpolationControl.from_design(D)
    for x in STATES:
        ic.control(x)
        assert len(ic._lp._polish_cache) <= 3


def test_reuse_vertex_keeps_the_optimum():
    ref, fast = InterpolationControl.from_design(D), InterpolationControl.from_design(D)
    fast._lp.reuse_vertex = True
    polished = 0
    polish = fast._lp._polish

    def counting(*args):
        nonlocal polished
        polished += 1  # once per DAQP solve
        return polish(*args)

    fast._lp._polish = counting
    for x in STATES:
        a, b = fast.control(x), ref.control(x)
        assert abs(a.c - b.c) <= 1e-9
        np.testing.assert_allclose(a.u, b.u, atol=1e-9, rtol=0)
        assert np.all(np.abs(a.u) <= 1.0)
    assert polished <= len(STATES) - 10  # DAQP skipped where the active set repeats
