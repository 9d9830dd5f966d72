"""Closed loops per second of the comparison's sweep (issue 8): the same grid of starts run in
this process (no Dask), and on a dask.distributed LocalCluster with 1 and 2 workers, side by
side in one run; the results must be identical in all three.

    .venv/bin/python benchmarks/bench_sweep.py [--grid 5] [--repeat 3]

Prints loops/s (median over the repeats, and the slowest repeat) and the ratios, and writes
``benchmarks/results/sweep.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

from icmpc.params import merged, read_params_file
from icmpc.sections import comparison
from icmpc.study import LoopTask
from icmpc.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]


def _strip(results: list[dict]) -> str:
    return json.dumps([{k: v for k, v in r.items() if k != "times"} for r in results])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=5, help="grid points per axis of each slice")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    q = comparison.validate(merged("comparison", read_params_file(ROOT / "params.yaml")))
    t0 = time.perf_counter()
    cases = comparison.cases(q)
    print(f"designs of the {len(cases)} tasks: {time.perf_counter() - t0:.1f} s", flush=True)
    rows, _ = comparison.sweep_rows(cases, args.grid)
    task = LoopTask(tuple(cases))
    print(f"{len(rows)} closed loops of {q['steps']} steps per run, {args.repeat} runs each")
    runs: dict[str, list[float]] = {"in-process": [], "dask 1 worker": [], "dask 2 workers": []}
    ref = None
    for _ in range(args.repeat):
        for name in runs:
            t = time.perf_counter()
            if name == "in-process":
                out = [task(r) for r in rows]
            else:
                n = 1 if name == "dask 1 worker" else 2
                out = run_sweep(task, rows, n_workers=n, progress=False)
            runs[name].append(len(rows) / (time.perf_counter() - t))
            s = _strip(out)
            if ref is None:
                ref = s
            elif s != ref:
                print(f"{name}: results differ from the first run", file=sys.stderr)
                return 1
    print(f"\n{'engine':<16}{'loops/s median':>16}{'slowest run':>14}")
    table = {}
    for name, v in runs.items():
        table[name] = {"median_loops_per_s": statistics.median(v), "min_loops_per_s": min(v)}
        print(f"{name:<16}{statistics.median(v):>16.1f}{min(v):>14.1f}")
    base = table["dask 1 worker"]["median_loops_per_s"]
    r2 = table["dask 2 workers"]["median_loops_per_s"] / base
    r0 = table["in-process"]["median_loops_per_s"] / base
    print(f"\n2 workers / 1 worker: {r2:.2f}x   in-process / 1 worker: {r0:.2f}x")
    print("identical results in every run: yes")
    print(
        "(a Dask run includes starting its LocalCluster and, in each worker, building each "
        "task's vertex control once: fixed costs that larger grids amortize)"
    )
    out_file = ROOT / "benchmarks" / "results" / "sweep.json"
    out_file.write_text(
        json.dumps(
            {
                "loops": len(rows),
                "steps": q["steps"],
                "grid": args.grid,
                "repeat": args.repeat,
                "engines": table,
                "ratio_2_workers_over_1": r2,
                "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {out_file.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
