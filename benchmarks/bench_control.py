"""Controller benchmark: per-step time of every controller along a closed-loop run, side by
side in one run with two cvxpy baselines of the same problem:

- ``cvxpy-rebuild``: the problem built and solved by cvxpy from scratch at each step (what a
  typical implementation does);
- ``cvxpy-param``: cvxpy with Parameters, compiled once, re-solved per step.

The states come from a closed loop of the controller itself; every method computes the input
from the same states (the baselines include the same post-processing, e.g. u = u_v(r_v) +
K (x - r_v) for IC). Prints a table and writes ``benchmarks/results/control.json`` (objects
with ``case``, ``method``, ``median_us``, ``p90_us`` and, for icmpc rows, ``ratio`` against
each baseline).

Run with ``make bench`` or ``.venv/bin/python benchmarks/bench_control.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cvxpy as cp
import numpy as np

from icmpc.control import (
    MPC,
    ExplicitInterpolationControl,
    ImprovedInterpolationControl,
    InterpolationControl,
    MinkowskiControl,
    VertexControl,
    design_ic,
    design_tracking_ic,
)
from icmpc.models import (
    polytopic_error_model,
    pose_from_error,
    reference_range,
    seed_constraints,
    straight_line_error_model,
    tracking_error_model,
    tracking_model,
    wrap_angle,
)
from icmpc.references import Circle, FigureEight
from icmpc.simulate import simulate_linear, simulate_tracking

RESULTS = Path(__file__).parent / "results" / "control.json"
DT = 0.1


def per_call(fn: Callable[[Any], object], inputs: Sequence[Any], repeats: int = 1) -> list[float]:
    """Wall time [us] of fn(x) for each input (best of ``repeats`` per input)."""
    fn(inputs[0])  # warm-up
    out = []
    for x in inputs:
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn(x)
            best = min(best, time.perf_counter() - t0)
        out.append(best * 1e6)
    return out


def stats(case: str, method: str, times: list[float]) -> dict[str, Any]:
    q = statistics.quantiles(times, n=10, method="inclusive")
    q100 = statistics.quantiles(times, n=100, method="inclusive")  # within [min, max]
    return {
        "case": case,
        "method": method,
        "median_us": round(statistics.median(times), 2),
        "p90_us": round(q[8], 2),
        "p99_us": round(q100[98], 2),
        "max_us": round(max(times), 2),
        "n": len(times),
    }


# ------------------------------------------------------------------ cvxpy formulations
def ic_lp_cvxpy(FN, gN, Fo, go):
    """Algorithm 1's LP in cvxpy: rebuild per call, and a Parameter version compiled once."""

    def rebuild(x):
        r = cp.Variable(FN.shape[1])
        c = cp.Variable()
        prob = cp.Problem(
            cp.Minimize(c), [FN @ r <= c * gN, Fo @ (x - r) <= (1 - c) * go, c >= 0, c <= 1]
        )
        prob.solve()
        return r.value, c.value

    xp = cp.Parameter(FN.shape[1])
    r = cp.Variable(FN.shape[1])
    c = cp.Variable()
    prob = cp.Problem(
        cp.Minimize(c), [FN @ r <= c * gN, Fo @ (xp - r) <= (1 - c) * go, c >= 0, c <= 1]
    )

    def param(x):
        xp.value = x
        prob.solve()
        return r.value, c.value

    return rebuild, param


def lifted_lp_cvxpy(FN, gN, Fo, go, n):
    def build(x_expr):
        z = cp.Variable(FN.shape[1])
        c = cp.Variable()
        cons = [FN @ z <= c * gN, Fo @ (x_expr - z[:n]) <= (1 - c) * go, c >= 0, c <= 1]
        return cp.Problem(cp.Minimize(c), cons), z, c

    def rebuild(x):
        prob, z, c = build(x)
        prob.solve()
        return z.value, c.value

    xp = cp.Parameter(n)
    prob, z, c = build(xp)

    def param(x):
        xp.value = x
        prob.solve()
        return z.value, c.value

    return rebuild, param


def minkowski_lp_cvxpy(As, Bs, F, g, Fu, gu):
    m = Bs[0].shape[1]

    def build(x_expr):
        u = cp.Variable(m)
        lam = cp.Variable()
        cons = [F @ (A @ x_expr + B @ u) <= lam * g for A, B in zip(As, Bs, strict=True)]
        cons += [Fu @ u <= gu, lam >= 0]
        return cp.Problem(cp.Minimize(lam), cons), u

    def rebuild(x):
        prob, u = build(x)
        prob.solve()
        return u.value

    xp = cp.Parameter(As[0].shape[0])
    prob, u = build(xp)

    def param(x):
        xp.value = x
        prob.solve()
        return u.value

    return rebuild, param


def mpc_cvxpy(N, Q, R, u_min, u_max, prediction):
    """The MPC problem with the states as variables (not condensed)."""

    def data(pose, win):
        idx = np.zeros(N, dtype=int) if prediction == "frozen" else np.arange(N)
        A, B = tracking_error_model(win.theta[idx], win.v[idx], DT)
        ur = np.column_stack([win.v[idx], win.omega[idx]])
        e0 = np.array(
            [pose[0] - win.x[0], pose[1] - win.y[0], float(wrap_angle(pose[2] - win.theta[0]))]
        )
        return A, B, ur, e0

    def problem(A, B, ur, e0):
        e = cp.Variable((N + 1, 3))
        du = cp.Variable((N, 2))
        cost = sum(cp.quad_form(e[t + 1], Q) + cp.quad_form(du[t], R) for t in range(N))
        cons = [e[0] == e0]
        for t in range(N):
            cons += [
                e[t + 1] == A[t] @ e[t] + B[t] @ du[t],
                ur[t] + du[t] >= u_min,
                ur[t] + du[t] <= u_max,
            ]
        return cp.Problem(cp.Minimize(cost), cons), du

    def rebuild(arg):
        pose, win = arg
        prob, du = problem(*data(pose, win))
        prob.solve()
        return du.value[0] + data(pose, win)[2][0]

    Ap = [cp.Parameter((3, 3)) for _ in range(N)]
    Bp = [cp.Parameter((3, 2)) for _ in range(N)]
    urp = cp.Parameter((N, 2))
    e0p = cp.Parameter(3)
    prob, du = problem(Ap, Bp, urp, e0p)

    def param(arg):
        pose, win = arg
        A, B, ur, e0 = data(pose, win)
        for t in range(N):
            Ap[t].value, Bp[t].value = A[t], B[t]
        urp.value, e0p.value = ur, e0
        prob.solve()
        return du.value[0] + ur[0]

    return rebuild, param


def machine_info() -> dict[str, Any]:
    """Facts about the machine (platform, CPU model and count, Python and numpy versions)."""
    import os
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="controller benchmark")
    ap.add_argument("--steps", type=int, default=200, help="closed-loop steps for icmpc timings")
    ap.add_argument(
        "--baseline-steps", type=int, default=25, help="states timed for each cvxpy baseline"
    )
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    rows: list[dict[str, Any]] = []

    def compare(
        case: str,
        ours: Callable[[Any], object],
        inputs: Sequence[Any],
        baselines: dict[str, Callable[[Any], object]],
        target_us: float,
        target_ratio: dict[str, float],
    ):
        say(f"{case}: icmpc ...")
        t_ours = per_call(ours, inputs, repeats=3)
        row = stats(case, "icmpc", t_ours)
        row["target_us"] = target_us
        sub = inputs[:: max(1, len(inputs) // args.baseline_steps)][: args.baseline_steps]
        ratios = {}
        base_rows = []
        for name, fn in baselines.items():
            say(f"{case}: {name} ...")
            tb = per_call(fn, sub)
            br = stats(case, name, tb)
            base_rows.append(br)
            ratios[name] = round(br["median_us"] / row["median_us"], 1)
        row["ratio"] = ratios
        row["target_ratio"] = target_ratio
        rows.append(row)
        rows.extend(base_rows)

    X, U = seed_constraints()
    A, B = straight_line_error_model(1.0, DT)
    x0 = np.array([-5.0, 4.2])
    ic_targets = {"cvxpy-rebuild": 300.0}

    # nominal IC (Algorithm 1), N = 60 so that the report's x0 is inside C_N
    d60 = design_ic(A, B, X, U, N=60)
    ic = InterpolationControl.from_design(d60)
    states = list(simulate_linear(ic, A, B, x0, args.steps).state[:-1])
    FN, gN = np.asarray(d60.C_N.F), np.asarray(d60.C_N.g)
    Fo, go = np.asarray(d60.Omega.F), np.asarray(d60.Omega.g)
    rb, pm = ic_lp_cvxpy(FN, gN, Fo, go)
    vc = ic.vc
    K = d60.K

    def post(fn):
        def run(x):
            if np.all(Fo @ x <= go + 1e-9):
                return K @ x
            r, _ = fn(x)
            return vc.feedback(r) + K @ (x - r)

        return run

    # time only the states outside Omega (inside, every method is u = K x)
    outside = [x for x in states if not d60.Omega.contains(x)]
    compare(
        "ic_nominal",
        ic.control,
        outside,
        {"cvxpy-rebuild": post(rb), "cvxpy-param": post(pm)},
        10,
        ic_targets,
    )

    # explicit IC (Algorithm 1's partition and affine laws) on the same states, side by side
    # with the cvxpy baselines and the LP-based IC
    eic = ExplicitInterpolationControl.from_design(d60)
    compare(
        "explicit_ic_nominal",
        eic.control,
        outside,
        {"cvxpy-rebuild": post(rb), "cvxpy-param": post(pm), "icmpc-lp": ic.control},
        3,
        {"cvxpy-rebuild": 1500.0, "icmpc-lp": 7.0},
    )

    # the tracking IC (3-D robot-frame error, 2 inputs) along the circle: LP and explicit
    circle = Circle(radius=2.0, speed=0.5)
    tm = tracking_model(reference_range(circle), dt=DT, omega_bounds=(-0.25, 0.75))
    dt3 = design_tracking_ic(tm, N=20)
    ic3 = InterpolationControl.from_design(dt3)
    eic3 = ExplicitInterpolationControl.from_design(dt3)
    st3 = []
    for v in dt3.C_N.vertices[:: max(1, len(dt3.C_N.vertices) // 10)]:
        pose0 = pose_from_error(circle.sample(0.0).pose[0], 0.95 * v)
        tr3 = simulate_tracking(ic3, circle, pose0, 40, DT, model=tm)
        st3 += [e for e in tr3.error[:-1] if not dt3.Omega.contains(e)]
    compare("tracking_ic_lp_3d", ic3.control, st3, {}, 15, {})
    compare("explicit_ic_tracking_3d", eic3.control, st3, {"icmpc-lp": ic3.control}, 10, {})

    # robust IC (Section 1.3), v in [0.8, 1]
    As, Bs = polytopic_error_model(0.8, 1.0, DT)
    dr = design_ic(As, Bs, X, U, N=60)
    icr = InterpolationControl.from_design(dr)
    states_r = [
        x
        for x in simulate_linear(icr, As, Bs, [-5.0, 4.0], args.steps, alpha="random").state[:-1]
        if not dr.Omega.contains(x)
    ]
    rb, pm = ic_lp_cvxpy(
        np.asarray(dr.C_N.F), np.asarray(dr.C_N.g), np.asarray(dr.Omega.F), np.asarray(dr.Omega.g)
    )
    compare(
        "ic_robust", icr.control, states_r, {"cvxpy-rebuild": rb, "cvxpy-param": pm}, 10, ic_targets
    )

    # vertex and Minkowski control on C_60
    compare("vertex_control", VertexControl(A, B, d60.C_N, U).control, states, {}, 10, {})
    mk = MinkowskiControl(A, B, d60.C_N, U, K=K)
    F_, g_ = d60.C_N.minimal().F, d60.C_N.minimal().g
    rb, pm = minkowski_lp_cvxpy(
        [A], [B], np.asarray(F_), np.asarray(g_), np.asarray(U.F), np.asarray(U.g)
    )
    compare(
        "minkowski_control",
        mk.control,
        states,
        {"cvxpy-rebuild": rb, "cvxpy-param": pm},
        10,
        ic_targets,
    )

    # improved IC (Algorithm 2) with the lifted C_10, and its Minkowski variant
    d10 = design_ic(A, B, X, U, N=10)
    start = np.array([-4.5, 2.5])
    for variant in ("lifted", "minkowski"):
        imp = ImprovedInterpolationControl.from_design(d10, variant=variant)
        # closed loops from the report-like start and from just inside each vertex of C_10
        st = []
        for s0 in [start, *(0.98 * d10.C_N.vertices)]:
            run = simulate_linear(imp, A, B, s0, 60).state[:-1]
            st += [x for x in run if not d10.Omega.contains(x)]
        L = imp.lifted
        if variant == "lifted":
            rb, pm = lifted_lp_cvxpy(
                L.F_N, L.g_N, np.asarray(d10.Omega.F), np.asarray(d10.Omega.g), 2
            )
            base = {"cvxpy-rebuild": rb, "cvxpy-param": pm}
        else:
            base = {}
        compare(f"improved_ic_{variant}_N10", imp.control, st, base, 10, ic_targets if base else {})

    # MPC1 and MPC2 at N = 20 (figure eight, nonlinear plant), and the growth with N
    Q, R = np.diag([1.0, 1.0, 0.5]), np.diag([0.1, 0.1])
    u_min, u_max = np.array([0.0, -1.5]), np.array([2.0, 1.5])
    ref = FigureEight(2.0, 40.0)
    for N in (10, 20, 50):
        for prediction, name in (("frozen", "mpc1"), ("time-varying", "mpc2")):
            if N != 20 and prediction == "frozen":
                continue
            mpc = MPC(DT, Q, R, N=N, prediction=prediction, u_min=u_min, u_max=u_max)
            pose0 = ref.sample(0.0).pose[0] + np.array([0.3, -0.2, 0.1])
            tr = simulate_tracking(mpc, ref, pose0, args.steps, DT)
            inputs = [
                (tr.state[k], ref.sample(k * DT + DT * np.arange(N + 1))) for k in range(args.steps)
            ]
            base = {}
            if N == 20:
                rb, pm = mpc_cvxpy(N, Q, R, u_min, u_max, prediction)
                base = {"cvxpy-rebuild": rb, "cvxpy-param": pm}
            targets = {"cvxpy-rebuild": 400.0, "cvxpy-param": 15.0} if base else {}
            compare(
                f"{name}_N{N}",
                lambda a, mpc=mpc: mpc.control(a[0], a[1]),
                inputs,
                base,
                100,
                targets,
            )

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    # the machine the timings were measured on, beside them (the report names it)
    args.out.with_name(args.out.stem + "_machine.json").write_text(
        json.dumps(machine_info(), indent=2) + "\n"
    )
    print(
        f"{'case':<28} {'method':<14} {'median us':>10} {'p90 us':>8} {'p99 us':>8} "
        f"{'max us':>8}  ratio (target)"
    )
    for r in rows:
        note = ""
        if r["method"] == "icmpc":
            ok = "meets" if r["median_us"] <= r["target_us"] else "MISSES"
            note = f"target <= {r['target_us']} us: {ok}"
            for k, v in r["ratio"].items():
                tgt = r["target_ratio"].get(k)
                note += f"; {v}x vs {k}" + (f" (target >= {tgt}x)" if tgt else "")
        print(
            f"{r['case']:<28} {r['method']:<14} {r['median_us']:>10.1f} {r['p90_us']:>8.1f} "
            f"{r['p99_us']:>8.1f} {r['max_us']:>8.1f}  {note}"
        )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
