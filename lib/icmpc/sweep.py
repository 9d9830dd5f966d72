"""Grids of closed loops (region-of-attraction maps) on ``dask.distributed``.

A sweep runs one *task* per start: a picklable callable ``task(start) -> dict`` that builds
its own controller (or resets it) and returns plain numbers, so that a start's outcome never
depends on the starts before it, nor on the worker it ran on. Starts are sent in chunks; the
results come back in the order of the starts, whatever the number of workers and the order in
which the chunks finish (byte-identical results files with 1 worker or several).

By default a :class:`distributed.LocalCluster` on all cores is started (one single-threaded
worker process per core, bound to 127.0.0.1, the dashboard on a free local port) and closed
afterwards; ``scheduler="tcp://host:8786"`` uses an existing cluster instead. Progress (closed
loops done, and the dashboard's address) is printed to stderr on long sweeps.

Faults: a worker lost during the sweep (its process killed) is replaced or its tasks rerun on
the others by Dask, with the same results; a progress line names it. A scheduler lost during
the sweep ends it with one :class:`~icmpc.errors.SolverError` (how many closed loops were done;
no partial results are returned, so nothing is written), like an unreachable one.
"""

from __future__ import annotations

import itertools
import logging
import os
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DimensionError, SolverError

__all__ = ["check_scheduler", "run_sweep"]

Array = NDArray[np.float64]
Task = Callable[[Array], dict[str, Any]]


def check_scheduler(address: str, timeout: float = 3.0) -> None:
    """Fail fast (before any long computation) when the scheduler at ``address``
    (``tcp://host:port``) does not accept connections: a SolverError of one line."""
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "tls") or parts.hostname is None or parts.port is None:
        return  # another transport (ws, ucx, inproc): left to Dask's own client
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout):
            pass
    except OSError as e:
        raise SolverError(
            f"run_sweep: could not reach {address}: {e} (start the scheduler with `dask "
            "scheduler`, or leave the address empty for a local cluster)"
        ) from e


def _run_chunk(task: Task, starts: Array) -> list[dict[str, Any]]:
    return [task(np.array(s, dtype=float)) for s in starts]


def run_sweep(
    task: Task,
    starts: ArrayLike,
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    chunk: int = 32,
    progress: bool = True,
    label: str = "sweep",
    stop: threading.Event | None = None,
) -> list[dict[str, Any]]:
    """Run ``task`` on every row of ``starts`` on a Dask cluster; results in start order.

    Parameters
    ----------
    task
        A picklable callable, one start (a float array) -> a dict of plain values. It must
        not keep state between calls (build a fresh controller per start).
    starts
        Shape (K, n): one start per row.
    scheduler
        Address of an existing Dask scheduler (``tcp://host:8786``); None starts a
        LocalCluster for this sweep.
    n_workers
        Workers of the LocalCluster (default: all cores).
    chunk
        Starts per Dask task.
    progress
        Print progress to stderr: the dashboard's address, then every 2 s the closed loops
        done, their rate and the time left at that rate (and a line per worker lost).
    stop
        An event another thread may set (a sweep run in the background while its caller
        works): the sweep's tasks are cancelled within about one chunk and a SolverError
        says so.
    """
    S = np.asarray(starts, dtype=float)
    if S.ndim != 2 or S.shape[0] == 0 or not np.all(np.isfinite(S)):
        raise DimensionError(
            f"run_sweep: starts must be a non-empty (K, n) array of finite numbers, got shape "
            f"{S.shape}"
        )
    if isinstance(chunk, bool) or int(chunk) != chunk or chunk < 1:
        raise DimensionError(f"run_sweep: chunk must be a positive integer, got {chunk!r}")
    if n_workers is not None and (isinstance(n_workers, bool) or int(n_workers) < 1):
        raise DimensionError(f"run_sweep: n_workers must be a positive integer, got {n_workers!r}")
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(
                n_workers=int(n_workers or os.cpu_count() or 1),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                # the workers' own log: at shutdown under load a heartbeat may race the
                # scheduler's close and log a traceback that means nothing (task errors
                # come back through the futures, a lost worker through the progress)
                silence_logs=logging.CRITICAL,
            )
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=10)
    except OSError as e:
        where = scheduler or "a LocalCluster"
        raise SolverError(f"run_sweep: could not reach {where}: {e}") from e
    where = scheduler or "the LocalCluster"
    lost = _lost_exceptions()
    n_all, done, gone = S.shape[0], 0, False
    try:
        bounds = [*range(0, n_all, int(chunk)), n_all]
        pieces = [S[a:b] for a, b in itertools.pairwise(bounds)]
        workers = set(client.scheduler_info()["workers"])
        if progress:
            print(
                f"{label}: {n_all} closed loops in {len(pieces)} tasks on "
                f"{len(workers)} workers (dashboard: {client.dashboard_link})",
                file=sys.stderr,
                flush=True,
            )
        # the task (for the study: every design, C_N with hundreds of facets) goes to each
        # worker once, not with every chunk
        task_f = client.scatter(task, broadcast=True, hash=False)
        futures = client.map(_run_chunk, [task_f] * len(pieces), pieces, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[Sequence[dict[str, Any]] | None] = [None] * len(pieces)
        t_start = t_last = time.monotonic()
        for fut in as_completed(futures):
            if stop is not None and stop.is_set():
                client.cancel(futures)
                raise SolverError(
                    f"run_sweep: stopped by its caller ({done} of {n_all} closed loops done; "
                    "nothing was written)"
                )
            i = index[fut.key]
            out[i] = fut.result()
            done += len(pieces[i])
            if progress:
                workers = _report_lost_workers(client, workers, label)
            if progress and (time.monotonic() - t_last > 2.0 or done == n_all):
                t_last = time.monotonic()
                print(
                    f"{label}: {done}/{n_all} closed loops, "
                    + _rate_eta(done, n_all, t_last - t_start),
                    file=sys.stderr,
                    flush=True,
                )
        return [r for piece in out if piece is not None for r in piece]
    except lost as e:
        gone = True
        detail = " ".join(str(e).split()) or "no detail"
        raise SolverError(
            f"run_sweep: lost the scheduler at {where}: {type(e).__name__}: {detail} "
            f"({done} of {n_all} closed loops done; nothing was written)"
        ) from e
    finally:
        # without its scheduler, the client's reconnection attempts end in logged tracebacks
        # when it is closed: quiet them (the SolverError says what happened)
        names = [n for n in logging.root.manager.loggerDict if n.startswith("distributed")]
        logs = [logging.getLogger(n) for n in ["distributed", *names]] if gone else []
        levels = [log.level for log in logs]
        for log in logs:
            log.setLevel(logging.CRITICAL + 1)
        try:
            client.close(timeout=5)
        except Exception:  # the scheduler is gone: nothing left to close
            pass
        finally:
            for log, level in zip(logs, levels, strict=True):
                log.setLevel(level)
        if cluster is not None:
            cluster.close()


def _duration(seconds: float) -> str:
    """``12 s``, ``3 min 05 s``, ``2 h 07 min``."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


def _rate_eta(done: int, total: int, elapsed: float) -> str:
    """The progress line's tail: loops per second so far and the time left at that rate
    (or the time taken, at the end)."""
    rate = done / elapsed if elapsed > 0 else float("inf")
    if done >= total:
        return f"{rate:.3g}/s, done in {_duration(elapsed)}"
    return f"{rate:.3g}/s, about {_duration((total - done) / rate)} left"


def _lost_exceptions() -> tuple[type[BaseException], ...]:
    """The exceptions by which ``distributed`` says that the scheduler was lost while
    the results were gathered (a cancelled future, a closed connection, a timeout)."""
    from asyncio import CancelledError as AsyncCancelled
    from concurrent.futures import CancelledError

    from distributed.comm.core import CommClosedError

    return (CancelledError, AsyncCancelled, CommClosedError, OSError, TimeoutError)


def _report_lost_workers(client: Any, before: set[str], label: str) -> set[str]:
    """The workers of the cluster now; one progress line per worker gone since ``before``
    (Dask reruns its tasks on the others, and the results do not depend on the worker)."""
    now = set(client.scheduler_info()["workers"])
    for w in sorted(before - now):
        print(
            f"{label}: worker {w} lost; its tasks are retried (results unchanged)",
            file=sys.stderr,
            flush=True,
        )
    return now
