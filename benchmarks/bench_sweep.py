"""Closed loops per second of the comparison's sweep (issue 8): the same grid of starts run in
this process (no Dask), and on a dask.distributed LocalCluster with 1 and 2 workers, side by
side in one run; the results must be identical in all three. Then the explicit IC (issue 18):
its step per state and batched, in numpy and compiled (numba), and its batch closed loops
(:func:`icmpc.simulate_batch`) beside the per-start loop, on the study's line and circle
designs, and the time of 10^6 uniform starts of one task on one core.

    .venv/bin/python benchmarks/bench_sweep.py [--grid 5] [--repeat 3] [--starts 1000000]
                                               [--explicit-only]

Prints loops/s (median over the repeats, and the slowest repeat) and the ratios, the explicit
IC's rows (evaluations per second; median, p99 and max per call; ratios against the
per-state ``control``), and writes ``benchmarks/results/sweep.json`` (``--explicit-only``
keeps the file's sweep rows from their earlier run and says so under ``"explicit_ic"``).
Everything runs in this process on one core (numba's kernels are serial; the batch loop uses
no BLAS call).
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

import numpy as np

from icmpc.params import merged, read_params_file
from icmpc.sections import comparison
from icmpc.study import LoopTask
from icmpc.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]


def _strip(results: list[dict]) -> str:
    return json.dumps([{k: v for k, v in r.items() if k != "times"} for r in results])


def _us(ts_ns: np.ndarray) -> dict[str, float]:
    """Median, p99 and max of per-call times (ns) in us."""
    return {
        "median_us": float(np.median(ts_ns)) / 1e3,
        "p99_us": float(np.quantile(ts_ns, 0.99, method="inverted_cdf")) / 1e3,
        "max_us": float(np.max(ts_ns)) / 1e3,
    }


def _interleaved(fns: tuple, items, repeat: int) -> list[np.ndarray]:
    """Each fn(item) timed call by call (ns), the functions taking turns on every item,
    ``repeat`` passes: one array of times per function."""
    ts = [np.empty(repeat * len(items), dtype=np.int64) for _ in fns]
    clock = time.perf_counter_ns
    i = 0
    for _ in range(repeat):
        for x in items:
            for f, t_ in zip(fns, ts, strict=True):
                t = clock()
                f(x)
                t_[i] = clock() - t
            i += 1
    return ts


def _timer_floor(n: int = 20000) -> float:
    """The median cost of timing an empty call (ns): included in every per-call row."""
    clock = time.perf_counter_ns
    f = lambda: None  # noqa: E731
    ts = np.empty(n, dtype=np.int64)
    for i in range(n):
        t = clock()
        f()
        ts[i] = clock() - t
    return float(np.median(ts))


def explicit_rows(q: dict, n_starts: int, repeat: int) -> dict:
    """The explicit IC's rows (module docstring), measured side by side in this run."""
    from icmpc.batch import simulate_batch
    from icmpc.control import ExplicitInterpolationControl, ExplicitKernel
    from icmpc.models import pose_from_error
    from icmpc.sections.ic_tracking import design_reference
    from icmpc.simulate import simulate_tracking
    from icmpc.stats import uniform_starts

    out: dict = {"timer_floor_ns": _timer_floor(), "load_average_at_start": os.getloadavg()}
    steps, dt = q["steps"], q["dt"]
    for name in ("line", "circle"):
        t = time.perf_counter()
        ref, model, design = design_reference(name, q)
        t_design = time.perf_counter() - t
        t = time.perf_counter()
        ex = ExplicitInterpolationControl.from_design(design)
        t_explicit = time.perf_counter() - t
        t = time.perf_counter()
        kn = ExplicitKernel(ex, backend="numba")
        t_kernel = time.perf_counter() - t
        kp = ExplicitKernel(ex, backend="numpy")
        lo, hi = model.X.vertices.min(axis=0), model.X.vertices.max(axis=0)
        pool = uniform_starts(lo, hi, 400_000, seed=1)
        _, _, ok = kn.control_batch(pool)
        feas = pool[ok]  # states of C_N: every controller returns an input
        one = feas[:5000]
        many = feas[:100_000]
        B = 10_000
        chunks = [many[i : i + B] for i in range(0, len(many), B)]
        rows: dict = {}
        # the four evaluations, side by side: interleaved state by state (per-state rows)
        # and chunk by chunk (batch rows), so a change of the machine's load hits all alike
        t_ctrl, t_one = _interleaved((ex.control, kn.locate_one), one, repeat)
        rows["per-state control"] = {**_us(t_ctrl), "evals_per_s": 1e9 / float(np.median(t_ctrl))}
        rows["numba per-state"] = {**_us(t_one), "evals_per_s": 1e9 / float(np.median(t_one))}
        for k in (kn, kp):  # warm: numba's first call loads (or compiles) its kernel
            k.locate(chunks[0][:10])
        t_np, t_nb = _interleaved((kp.locate, kn.locate), chunks, repeat)
        for label, tb in (("numpy batch", t_np), ("numba batch", t_nb)):
            rows[label] = {**_us(tb), "batch": B, "evals_per_s": B * 1e9 / float(np.median(tb))}
        # the per-state rows once more, each function back to back (its code and data stay
        # in the caches: the best case; the interleaved rows above are a closed loop's case)
        for label, fn in (
            ("control, back to back", ex.control),
            ("numba, back to back", kn.locate_one),
        ):
            tb = _interleaved((fn,), one, repeat)[0]
            rows[f"per-state {label}"] = {**_us(tb), "evals_per_s": 1e9 / float(np.median(tb))}
        base = rows["per-state control"]["evals_per_s"]
        for r in rows.values():
            r["ratio_vs_control"] = r["evals_per_s"] / base
        # the kernels agree on these states, bit for bit
        Un, Cn, Sn = kn.locate(many)
        Up, Cp, Sp = kp.locate(many)
        if not (Un.tobytes() == Up.tobytes() and Cn.tobytes() == Cp.tobytes() and (Sn == Sp).all()):
            raise SystemExit(f"{name}: the numba and the numpy kernel differ")
        # closed loops: the per-start loop (simulate_tracking per start) beside the batch
        loops: dict = {}
        r0 = ref.sample(0.0).pose[0]
        for kind, E0 in (
            ("uniform in X", uniform_starts(lo, hi, 300, seed=2)),
            ("inside C_N", feas[100_000:100_100]),
        ):
            t = time.perf_counter()
            per = [
                simulate_tracking(
                    ex, ref, pose_from_error(r0, e), steps, dt, on_infeasible="stop", model=model
                )
                for e in E0
            ]
            t_per = time.perf_counter() - t
            t = time.perf_counter()
            br = simulate_batch(ex, model, ref, E0, steps, dt)
            t_b = time.perf_counter() - t
            same = all(
                int(br.steps_run[i]) == p.steps
                and abs(float(br.final_error[i]) - float(np.linalg.norm(p.error[-1]))) < 1e-12
                for i, p in enumerate(per)
            )
            # the batch on a larger set of the same kind (its rate grows with M)
            big = (
                uniform_starts(lo, hi, 20_000, seed=3)
                if kind == "uniform in X"
                else feas[100_100:120_100]
            )
            t = time.perf_counter()
            simulate_batch(ex, model, ref, big, steps, dt)
            t_big = time.perf_counter() - t
            loops[kind] = {
                "per_start_loops": len(E0),
                "per_start_loops_per_s": len(E0) / t_per,
                "batch_same_starts_loops_per_s": len(E0) / t_b,
                "batch_loops": len(big),
                "batch_loops_per_s": len(big) / t_big,
                "ratio_batch_over_per_start": (len(big) / t_big) / (len(E0) / t_per),
                "same_steps_and_final_error": same,
            }
        out[name] = {
            "regions": ex.n_regions,
            "design_s": t_design,
            "explicit_build_s": t_explicit,
            "kernel_build_s": t_kernel,
            "evaluations": rows,
            "closed_loops": loops,
        }
        if name == "line":  # the region-of-attraction volume of one task
            E0 = uniform_starts(lo, hi, n_starts, seed=0)
            simulate_batch(ex, model, ref, E0[:10], steps, dt)  # warm
            t = time.perf_counter()
            br = simulate_batch(ex, model, ref, E0, steps, dt)
            el = time.perf_counter() - t
            out["volume_run"] = {
                "task": name,
                "starts": n_starts,
                "steps": steps,
                "seconds": el,
                "seconds_per_1e6_starts": el * 1e6 / n_starts,
                "extrapolated": n_starts < 1_000_000,
                "converged_share": br.shares()["converged"],
                "target_s_per_1e6": 600.0,
            }
    out["load_average_at_end"] = os.getloadavg()
    return out


def mpc_rows(q: dict, n_batch: int, n_slow: int, n_per_start: int) -> dict:
    """The study's MPC rows (issue 18, item 4): per task and MPC, its closed loops from
    ``n_batch`` iid uniform starts in X (MPC1 and MPC2: the compiled batch QP; the robust
    MPCs, called per state inside the batch loop, from ``n_slow``), beside the study's
    per-start loop (``icmpc.study.evaluate``) on the first ``n_per_start`` of the same
    starts, measured in this run: loops per second, the time per state and step, the
    region-of-attraction share with its 95 % interval, and the starts whose outcome differs
    between the two paths."""
    import daqp

    import icmpc.batch as batch
    from icmpc.batch import OUTCOMES, simulate_case
    from icmpc.simulate import _window
    from icmpc.stats import volume_estimate
    from icmpc.study import evaluate, volume_starts

    calls: list[tuple[int, int]] = []  # (ns, states) of every step of the batch loop
    plain = batch.batch_controller

    def timed(*a, **k):  # the batch controller, each step's call timed
        f = plain(*a, **k)

        def g(E, step, who):
            t = time.perf_counter_ns()
            r = f(E, step, who)
            calls.append((time.perf_counter_ns() - t, E.shape[0]))
            return r

        return g

    def daqp_floor(c, key, mpc, starts) -> dict:
        """DAQP's own solve (the call alone) on the QPs of the per-start loops from these
        starts, its workspace warm along each loop as the per-state MPC keeps it (new H and
        A where the step's QP changes)."""
        tab = c.reference.sample(c.dt * np.arange(c.steps + mpc.N + 1))
        ts = []
        for e0 in starts:
            traj = c.run(key, e0)
            m, cur = None, None
            for k in range(traj.steps):
                qp = mpc._qp_of(_window(tab, k, mpc.N + 1))
                v = qp.Mx @ traj.error[k] + qp.c
                nc = qp.n_con
                up, lo = v[:nc].copy(), v[nc : 2 * nc].copy()
                if m is None:
                    m = daqp.Model()
                    m.settings = {"primal_tol": 1e-10}
                    m.setup(qp.H, None, qp.A, up, lo)
                elif qp is cur:
                    m.update(bupper=up, blower=lo)
                else:
                    m.update(H=qp.H, A=qp.A, bupper=up, blower=lo)
                cur = qp
                t = time.perf_counter_ns()
                m.solve()
                ts.append(time.perf_counter_ns() - t)
        return _us(np.array(ts))

    out: dict = {"load_average_at_start": os.getloadavg(), "timer_floor_ns": _timer_floor()}
    cases = [c for c in comparison.cases(q) if c.model is not None]
    conv = OUTCOMES.index("converged")
    for ci, c in enumerate(cases):
        lo, hi = c.X.vertices.min(axis=0), c.X.vertices.max(axis=0)
        box = float(np.prod(hi - lo))
        rows: dict = {}
        for key in c.controllers:
            if key == "ic":
                continue
            n = n_batch if key in ("mpc1", "mpc2") else n_slow
            E = volume_starts(c, n, q["volume_seed"] + ci)
            ctrl = c.shared(key)
            simulate_case(c, ctrl, E[:5])  # warm: numba's kernel loaded, QPs condensed
            t = time.perf_counter()
            per = [evaluate(c, key, e) for e in E[:n_per_start]]
            t_per = time.perf_counter() - t
            calls.clear()
            batch.batch_controller = timed
            try:
                t = time.perf_counter()
                br = simulate_case(c, ctrl, E)
                t_b = time.perf_counter() - t
            finally:
                batch.batch_controller = plain
            # per step of the loop: its controller call over the running starts, per state
            per_state = np.array([ns / m for ns, m in calls if m > 0])
            differ = sum(
                OUTCOMES[int(o)] != r["outcome"]
                for o, r in zip(br.outcome[:n_per_start], per, strict=True)
            )
            est = volume_estimate(br.outcome == conv, box)
            state_steps = int(br.steps_run.sum()) + int(np.sum(br.infeasible_at >= 0))
            rows[key] = {
                "starts": n,
                "batch_s": t_b,
                "batch_loops_per_s": n / t_b,
                "batch_us_per_state_step": t_b / max(1, state_steps) * 1e6,
                "per_start_loops": n_per_start,
                "per_start_loops_per_s": n_per_start / t_per,
                "ratio_batch_over_per_start": (n / t_b) / (n_per_start / t_per),
                "outcomes_differ": differ,
                "share": est["share"],
                "share_lo": est["share_lo"],
                "share_hi": est["share_hi"],
                "violated": int(np.sum(br.outcome == OUTCOMES.index("violated"))),
                "compiled": key in ("mpc1", "mpc2"),
                "controller_us_per_state_by_step": _us(per_state),
            }
            if key in ("mpc1", "mpc2"):  # the solver floor: DAQP's own solve, same QPs
                ran = E[br.infeasible_at != 0][: max(1, n_per_start // 10)]
                fl = daqp_floor(c, key, ctrl, ran)
                rows[key]["daqp_solve_us"] = fl
                rows[key]["ratio_controller_over_daqp_solve"] = (
                    rows[key]["controller_us_per_state_by_step"]["median_us"] / fl["median_us"]
                )
            cu = rows[key]["controller_us_per_state_by_step"]
            floor = rows[key].get("daqp_solve_us")
            print(
                f"  {c.name:<13}{key:<7}{n:>8}{n / t_b:>10.0f}{t_b:>9.1f}"
                f"{rows[key]['batch_us_per_state_step']:>9.2f}{n_per_start / t_per:>12.1f}"
                f"{rows[key]['ratio_batch_over_per_start']:>7.1f}"
                f"  {est['share']:.4f} [{est['share_lo']:.4f}, {est['share_hi']:.4f}]  {differ}"
                f"\n  {'':<20}controller per state and step: median {cu['median_us']:.2f} us, "
                f"p99 {cu['p99_us']:.2f}, max {cu['max_us']:.1f}"
                + (
                    f"; DAQP's own solve along per-start loops: median {floor['median_us']:.2f} "
                    f"us, p99 {floor['p99_us']:.2f}, max {floor['max_us']:.1f}; ratio "
                    f"{rows[key]['ratio_controller_over_daqp_solve']:.2f}"
                    if floor
                    else ""
                ),
                flush=True,
            )
        out[c.name] = rows
    line, eight = out["line"]["mpc1"], out["figure_eight"]["mpc2"]
    out["ratio_eight_mpc2_over_line_mpc1_per_state_step"] = (
        eight["batch_us_per_state_step"] / line["batch_us_per_state_step"]
    )
    out["load_average_at_end"] = os.getloadavg()
    return out


def print_mpc_header(n_per_start: int) -> None:
    print(
        f"\nthe study's MPC rows, batch closed loops beside the per-start loop (its first "
        f"{n_per_start} starts)\n  {'task':<13}{'MPC':<7}{'starts':>8}{'loops/s':>10}"
        f"{'time s':>9}{'us/step':>9}{'per-start/s':>12}{'ratio':>7}  converged share "
        "[95 % CI]  outcomes differ"
    )


def print_mpc_tail(res: dict) -> None:
    print(
        "  (us/step: the batch's time per state and step, the loop's arithmetic included; "
        "MPC1 and MPC2 by the compiled QP, the robust MPCs called per state)\n"
        "  figure eight MPC2 over line MPC1, per state and step: "
        f"{res['ratio_eight_mpc2_over_line_mpc1_per_state_step']:.2f}x (target 2x)\n"
        f"  load average at the start {res['load_average_at_start']}, at the end "
        f"{res['load_average_at_end']}"
    )


def print_explicit(res: dict) -> None:
    floor = res["timer_floor_ns"] / 1e3
    for name in ("line", "circle"):
        r = res[name]
        print(
            f"\nexplicit IC, {name} ({r['regions']} regions; design {r['design_s']:.1f} s, "
            f"explicit {r['explicit_build_s']:.1f} s, kernel incl. numba load/compile "
            f"{r['kernel_build_s']:.2f} s)"
        )
        print(
            f"{'evaluation':<34}{'evals/s':>12}{'median us':>11}{'p99 us':>9}{'max us':>9}"
            f"{'x control':>11}"
        )
        for k, v in r["evaluations"].items():
            per = f" (per call of {v['batch']})" if "batch" in v else ""
            print(
                f"{k:<34}{v['evals_per_s']:>12.3g}{v['median_us']:>11.2f}{v['p99_us']:>9.2f}"
                f"{v['max_us']:>9.1f}{v['ratio_vs_control']:>11.1f}{per}"
            )
        print(
            f"(per-state rows include the timer's own {floor:.2f} us per call; ratios against "
            "the interleaved per-state control)"
        )
        print(f"{'closed loops':<16}{'per-start/s':>12}{'batch/s':>10}{'ratio':>8}  same")
        for k, v in r["closed_loops"].items():
            print(
                f"{k:<16}{v['per_start_loops_per_s']:>12.1f}{v['batch_loops_per_s']:>10.0f}"
                f"{v['ratio_batch_over_per_start']:>8.1f}  {v['same_steps_and_final_error']}"
            )
    print(
        f"load average (1, 5, 15 min) at the start {res['load_average_at_start']}, at the end "
        f"{res['load_average_at_end']} on {os.cpu_count()} cores: rates are of a shared machine"
    )
    v = res["volume_run"]
    extra = " (extrapolated linearly from this run)" if v["extrapolated"] else ""
    print(
        f"\nregion-of-attraction volume, {v['task']}: {v['starts']} uniform starts x "
        f"{v['steps']} steps in {v['seconds']:.1f} s on one core; 10^6 starts: "
        f"{v['seconds_per_1e6_starts']:.0f} s{extra} (target 600 s); converged share "
        f"{v['converged_share']:.4f}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=5, help="grid points per axis of each slice")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--starts", type=int, default=1_000_000, help="uniform starts of the volume run"
    )
    ap.add_argument(
        "--explicit-only", action="store_true", help="only the explicit IC's rows (issue 18)"
    )
    ap.add_argument("--mpc-only", action="store_true", help="only the MPC rows (issue 18)")
    ap.add_argument(
        "--mpc-starts", type=int, default=100_000, help="uniform starts of MPC1 and MPC2"
    )
    ap.add_argument(
        "--robust-starts", type=int, default=10_000, help="uniform starts of the robust MPCs"
    )
    ap.add_argument("--per-start", type=int, default=200, help="starts of the per-start loop")
    args = ap.parse_args()
    q = comparison.validate(merged("comparison", read_params_file(ROOT / "params.yaml")))
    out_file = ROOT / "benchmarks" / "results" / "sweep.json"
    if args.mpc_only:
        print_mpc_header(args.per_start)
        res = mpc_rows(q, args.mpc_starts, args.robust_starts, args.per_start)
        print_mpc_tail(res)
        old = json.loads(out_file.read_text()) if out_file.exists() else {}
        res["measured"] = "with --mpc-only: the other rows are from an earlier run"
        old["mpc"] = res
        out_file.write_text(json.dumps(old, indent=2) + "\n")
        print(f"wrote {out_file.relative_to(ROOT)}")
        return 0
    if args.explicit_only:
        res = explicit_rows(q, args.starts, args.repeat)
        print_explicit(res)
        old = json.loads(out_file.read_text()) if out_file.exists() else {}
        res["measured"] = "with --explicit-only: the sweep rows above are from an earlier run"
        old["explicit_ic"] = res
        out_file.write_text(json.dumps(old, indent=2) + "\n")
        print(f"wrote {out_file.relative_to(ROOT)}")
        return 0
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
    res = explicit_rows(q, args.starts, args.repeat)
    print_explicit(res)
    res["measured"] = "in the same run as the sweep rows"
    print_mpc_header(args.per_start)
    mres = mpc_rows(q, args.mpc_starts, args.robust_starts, args.per_start)
    print_mpc_tail(mres)
    mres["measured"] = "in the same run as the sweep rows"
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
                "explicit_ic": res,
                "mpc": mres,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {out_file.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
