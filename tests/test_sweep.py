"""Sweeps of closed loops on dask.distributed (icmpc.sweep): the results do not depend on the
number of workers, on the order of the starts, or on the cluster (a LocalCluster of the sweep's
own, or an existing one by its scheduler address)."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from icmpc import DimensionError
from icmpc.control import ICDesign, InterpolationControl, design_ic
from icmpc.errors import InfeasibleError, SolverError
from icmpc.models import seed_constraints, straight_line_error_model
from icmpc.simulate import simulate_linear
from icmpc.sweep import run_sweep

from ._sweep_tasks import SlowSquare
from .checkout import PLAIN_ENV, ROOT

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


SMALL = [
    "--grid",
    "2",
    "--starts",
    "10",
    "--set",
    "batch_starts=2000",
    "--set",
    "N=3",
    "--set",
    "directions=30",
    "--set",
    "steps=12",
    "--set",
    "timing_states=4",
    "--set",
    "tube_volume_lps=8",
]


def _icmpc(args, tmp):
    from .checkout import PLAIN_ENV, ROOT

    return subprocess.run(
        [str(ROOT / ".venv/bin/icmpc"), *args],
        cwd=ROOT,
        env=PLAIN_ENV,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_icmpc_sweep_on_an_existing_cluster_and_locally(tmp_path):
    """`icmpc sweep comparison --scheduler ADDRESS` uses a running cluster (here two worker
    processes started by the test), `--workers 1` a local one: the same files, byte for
    byte (timing.json apart)."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as cl:
        a = _icmpc(
            [
                "sweep",
                "comparison",
                "--scheduler",
                cl.scheduler_address,
                "--out",
                str(tmp_path / "a"),
                *SMALL,
            ],
            tmp_path,
        )
    assert a.returncode == 0, a.stderr[-3000:]
    assert "on 2 workers" in a.stderr and "closed loops" in a.stderr
    b = _icmpc(
        ["sweep", "comparison", "--workers", "1", "--out", str(tmp_path / "b"), *SMALL], tmp_path
    )
    assert b.returncode == 0, b.stderr[-3000:]
    assert "on 1 workers" in b.stderr
    ra, rb = tmp_path / "a/results/comparison", tmp_path / "b/results/comparison"
    names = sorted(p.name for p in ra.iterdir() if p.name != "timing.json")
    assert "roa_figure_eight.csv" in names and "metrics.json" in names
    for n in names:
        assert (ra / n).read_bytes() == (rb / n).read_bytes(), n


def test_icmpc_sweep_unreachable_scheduler_is_one_line(tmp_path):
    r = _icmpc(
        ["sweep", "comparison", "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path), *SMALL],
        tmp_path,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert lines[-1].startswith("icmpc: SolverError: run_sweep: could not reach tcp://127.0.0.1:9")
    assert "Traceback" not in r.stderr


def _sweep_in_thread(task, starts, address):
    """run_sweep on ``address`` in a thread: (the thread, a dict that gets "result" or
    "error")."""
    box: dict[str, object] = {}

    def go():
        try:
            box["result"] = run_sweep(task, starts, scheduler=address, chunk=2, label="comparison")
        except Exception as e:  # handed to the test
            box["error"] = e

    th = threading.Thread(target=go, daemon=True)
    th.start()
    return th, box


def test_a_lost_worker_is_retried_and_said(capsys):
    """A worker process killed mid-sweep: Dask reruns its tasks, the results are the same as
    without the kill, and a progress line names the lost worker."""
    from distributed import Client, LocalCluster

    task = SlowSquare(0.1)
    starts = np.arange(120.0).reshape(60, 2)
    expected = [{"sum": float(x.sum()), "sq": float((x**2).sum())} for x in starts]
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cl,
        Client(cl) as c,
    ):
        pids = c.run(os.getpid)
        victim = sorted(pids)[0]
        th, box = _sweep_in_thread(task, starts, cl.scheduler_address)
        time.sleep(1.5)
        assert th.is_alive()  # mid-sweep
        os.kill(pids[victim], signal.SIGKILL)
        th.join(60)
    assert "error" not in box, box.get("error")
    assert json.dumps(box["result"], sort_keys=True) == json.dumps(expected, sort_keys=True)
    err = capsys.readouterr().err
    assert f"comparison: worker {victim} lost; its tasks are retried (results unchanged)" in err
    assert re.fullmatch(
        r"comparison: 60/60 closed loops, [0-9.e+]+/s, done in \d+ s", err.strip().splitlines()[-1]
    ), err


def test_a_sweep_in_the_background_stops_when_its_caller_says_so():
    """run_sweep in a thread (as the comparison runs it, beside its own work) with a stop
    event: set mid-sweep, the sweep ends within a chunk or two with one SolverError that
    says how far it got, and the thread is free again (no wait for the remaining starts)."""
    task = SlowSquare(0.1)
    starts = np.arange(800.0).reshape(400, 2)  # 40 s of work on one worker
    stop = threading.Event()
    box: dict[str, object] = {}

    def go():
        try:
            box["result"] = run_sweep(task, starts, n_workers=1, chunk=4, stop=stop)
        except Exception as e:  # handed to the test
            box["error"] = e

    th = threading.Thread(target=go, daemon=True)
    th.start()
    time.sleep(8.0)  # the local cluster is up and the first chunks are done
    t0 = time.monotonic()
    stop.set()
    th.join(60)
    assert not th.is_alive() and "result" not in box
    err = box["error"]
    assert isinstance(err, SolverError), err
    m = re.fullmatch(r"run_sweep: stopped by its caller \((\d+) of 400 closed loops done; "
                     r"nothing was written\)", str(err))  # fmt: skip
    assert m is not None, err
    assert 0 <= int(m.group(1)) < 400  # 0 if the cluster was slow to start (a loaded machine)
    assert time.monotonic() - t0 < 15.0  # not the 30 s or more of starts left


@contextlib.contextmanager
def _dask_processes(tmp_path):
    """A `dask scheduler` and `dask worker` (2 processes) on 127.0.0.1, started as processes
    of their own (which import this checkout): yields (address, the scheduler's Popen)."""
    from distributed import Client

    dask = str(Path(sys.executable).with_name("dask"))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "lib")])}
    sfile = tmp_path / "scheduler.json"
    sched = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(sfile)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    workers: subprocess.Popen[bytes] | None = None
    try:
        # the workers only once the scheduler is up (on a loaded machine its start takes
        # seconds, and a worker that cannot reach it within its death timeout exits)
        for _ in range(600):
            if sfile.is_file():
                break
            time.sleep(0.1)
        workers = subprocess.Popen(
            [dask, "worker", "--scheduler-file", str(sfile), "--nworkers", "2", "--nthreads",
             "1", "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "30"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        with Client(scheduler_file=str(sfile), timeout=30) as c:
            c.wait_for_workers(2, timeout=120)
            address = c.scheduler.address
        yield address, sched
    finally:
        for p in (sched, workers):
            if p is None:
                continue
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)  # the process group each was started in
            p.wait(10)


def test_a_lost_scheduler_is_one_solver_error(tmp_path):
    """The scheduler process killed mid-sweep: one SolverError that says so (how many closed
    loops were done), not distributed's traceback."""
    with _dask_processes(tmp_path) as (address, sched):
        th, box = _sweep_in_thread(SlowSquare(0.1), np.zeros((60, 2)), address)
        time.sleep(1.5)
        assert th.is_alive()  # mid-sweep
        os.killpg(sched.pid, signal.SIGKILL)
        th.join(60)
        assert not th.is_alive()
    err = box.get("error")
    assert isinstance(err, SolverError), err
    msg = str(err)
    assert "\n" not in msg
    assert msg.startswith(f"run_sweep: lost the scheduler at {address}: ")
    assert re.search(r"\((\d+) of 60 closed loops done; nothing was written\)$", msg), msg


def test_icmpc_sweep_lost_scheduler_is_one_line(tmp_path):
    """`icmpc sweep comparison --scheduler ADDRESS` whose scheduler is killed mid-sweep: rc 2,
    one `icmpc: SolverError` line last, no traceback, no results written."""
    out = tmp_path / "out"
    env = {**PLAIN_ENV, "PYTHONPATH": str(ROOT / "lib")}
    with _dask_processes(tmp_path) as (address, sched):
        p = subprocess.Popen(
            [sys.executable, "-m", "icmpc", "sweep", "comparison", "--scheduler", address,
             "--out", str(out), *SMALL],
            cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert p.stderr is not None
        lines = []
        for line in p.stderr:
            lines.append(line)
            if "closed loops in" in line:  # the sweep has started
                time.sleep(1.0)
                os.killpg(sched.pid, signal.SIGKILL)
        rc = p.wait(60)
    err = "".join(lines)
    assert rc == 2, err[-3000:]
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith(f"icmpc: SolverError: run_sweep: lost the scheduler at {address}: ")
    ), err[-3000:]
    assert "nothing was written" in err and "Traceback" not in err
    assert not (out / "results").exists() or not any((out / "results").rglob("*.*"))


@pytest.mark.parametrize(
    ("done", "total", "elapsed", "line"),
    [
        (10, 100, 5.0, "2/s, about 45 s left"),
        (1, 1000, 0.5, "2/s, about 8 min 20 s left"),
        (3, 100_000, 1.0, "3/s, about 9 h 15 min left"),
        (60, 60, 125.0, "0.48/s, done in 2 min 05 s"),
    ],
)
def test_progress_tells_rate_and_time_left(done, total, elapsed, line):
    from icmpc.sweep import _rate_eta

    assert _rate_eta(done, total, elapsed) == line
