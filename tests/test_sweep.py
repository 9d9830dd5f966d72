"""Sweeps of closed loops on dask.distributed (icmpc.sweep): the results do not depend on the
number of workers, on the order of the starts, or on the cluster (a LocalCluster of the sweep's
own, or an existing one by its scheduler address)."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass

import numpy as np
import pytest

from icmpc import DimensionError
from icmpc.control import ICDesign, InterpolationControl, design_ic
from icmpc.errors import InfeasibleError
from icmpc.models import seed_constraints, straight_line_error_model
from icmpc.simulate import simulate_linear
from icmpc.sweep import run_sweep

A, B = straight_line_error_model(1.0, 0.1)
X, U = seed_constraints()


@dataclass(frozen=True)
class ICLoop:
    """One closed loop of the nominal IC from a start, with a fresh controller per start."""

    design: ICDesign
    steps: int = 60

    def __call__(self, x0: np.ndarray) -> dict[str, object]:
        ic = InterpolationControl.from_design(self.design)
        try:
            tr = simulate_linear(ic, A, B, x0, self.steps)
        except InfeasibleError:
            return {"outcome": "infeasible"}
        assert tr.c is not None
        return {
            "outcome": "converged",
            "final": float(np.abs(tr.state[-1]).max()),
            "c0": float(tr.c[0]),
        }


@pytest.fixture(scope="module")
def grid():
    g = np.linspace(-5, 5, 7)
    return np.array([[a, b] for a in g for b in g])


def test_results_do_not_depend_on_workers_order_or_cluster(grid):
    from distributed import LocalCluster

    task = ICLoop(design_ic(A, B, X, U, N=10))
    one = run_sweep(task, grid, n_workers=1, chunk=8, progress=False)
    assert len(one) == len(grid)
    assert {r["outcome"] for r in one} == {"converged", "infeasible"}  # both kinds on this grid
    # an existing cluster with two workers, by its scheduler address; shuffled starts
    perm = np.random.default_rng(0).permutation(len(grid))
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cl:
        two = run_sweep(task, grid[perm], scheduler=cl.scheduler_address, chunk=5, progress=False)
    back = [None] * len(grid)
    for k, i in enumerate(perm):
        back[i] = two[k]
    assert json.dumps(back, sort_keys=True) == json.dumps(one, sort_keys=True)  # byte-identical
    # and the same as a plain loop in this process
    assert json.dumps([task(x) for x in grid], sort_keys=True) == json.dumps(one, sort_keys=True)


def test_bad_arguments():
    task = ICLoop(design_ic(A, B, X, U, N=5))
    with pytest.raises(DimensionError, match="starts must be"):
        run_sweep(task, [[np.nan, 0.0]], progress=False)
    with pytest.raises(DimensionError, match="chunk"):
        run_sweep(task, [[0.0, 0.0]], chunk=0, progress=False)
