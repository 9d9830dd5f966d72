"""A controller sent to a Dask worker (pickled) or copied (copy.deepcopy) behaves exactly as
the original: the same inputs, the same c, call for call. Internal arrays that are views of
one another (a right-hand side filled in place through a view of its tail) do not survive a
copy as views; a controller that relied on them would compute with stale data after the
copy."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from icmpc.control import (
    ExplicitInterpolationControl,
    ImprovedInterpolationControl,
    InterpolationControl,
    LinearMPC,
    MinkowskiControl,
    VertexControl,
    design_ic,
)

from .problems import seed_nominal, seed_robust


@pytest.fixture(scope="module")
def designs():
    out = {}
    for p in (seed_nominal(), seed_robust()):
        out[p.name] = design_ic(p.A, p.B, p.X, p.U, N=12, Q=np.eye(2), R=np.eye(1))
    return out


def _controllers(d):
    yield "interpolation", InterpolationControl.from_design(d)
    yield "vertex", VertexControl(d.A, d.B, d.C_N, d.U, d.W, d.D)
    yield "minkowski", MinkowskiControl(d.A, d.B, d.C_N, d.U, K=d.K)
    yield "explicit", ExplicitInterpolationControl.from_design(d)
    if len(d.A) == 1:  # the improved IC and the MPC are for a nominal system
        yield "lifted", ImprovedInterpolationControl.from_design(d, variant="lifted")
        yield "minkowski-ic", ImprovedInterpolationControl.from_design(d, variant="minkowski")
        yield "linear-mpc", LinearMPC(d.A[0], d.B[0], np.eye(2), np.eye(1), 12, d.X, d.U, d.Omega)


@pytest.mark.parametrize("problem", ["seed nominal (dt=0.1)", "seed robust (dt=0.1)"])
def test_copies_compute_what_the_original_computes(designs, problem):
    d = designs[problem]
    rng = np.random.default_rng(0)
    V = d.C_N.vertices
    states = [V[i] * rng.uniform(0.05, 1.0) for i in rng.integers(len(V), size=40)]
    for name, ctrl in _controllers(d):
        copies = [pickle.loads(pickle.dumps(ctrl)), copy.deepcopy(ctrl)]
        for x in states:  # the same calls, in the same order, to the original and each copy
            r = ctrl.control(x)
            for cp_ in copies:
                rc = cp_.control(x)
                np.testing.assert_allclose(rc.u, r.u, rtol=0, atol=1e-12, err_msg=name)
                if hasattr(r, "c"):
                    assert rc.c == pytest.approx(r.c, abs=1e-12), name


def test_a_used_controller_can_be_sent_too(designs):
    """A controller that has solved steps (its DAQP workspace set up) pickles as well: the
    solver's workspace is set up again in the copy, which then gives the same inputs to the
    solvers' tolerance (a cold start may end on another optimal vertex only where the
    optimum is not unique, which the tie-break QP resolves)."""
    d = designs["seed nominal (dt=0.1)"]
    ic = InterpolationControl.from_design(d)
    V = d.C_N.vertices
    for v in V[:5]:
        ic.control(0.7 * v)
    cp_ = pickle.loads(pickle.dumps(ic))
    for v in V[5:25]:
        np.testing.assert_allclose(cp_.control(0.8 * v).u, ic.control(0.8 * v).u, atol=1e-9)
