"""Set benchmark: medians and ratios measured side by side in one run.

Run with ``make bench`` (or ``.venv/bin/python benchmarks/bench_sets.py``). Prints a table and
writes the rows to ``benchmarks/results/sets.json`` (objects with ``case``, ``method``,
``median_ms``, ``p90_ms`` and, where there is a peer, ``ratio`` = peer median / icmpc median).

Cases
-----
- C_max of the seed's nominal system at dt = 0.1 (Section 1.2.2).
- robust C_10 of the seed's polytopic system (v in [0.8, 1]), icmpc against the ``polytope``
  package (tulip-control) doing the same recursion with its ``projection`` and ``reduce``; the
  two results are checked to be the same set.
- growth of C_N with N (seed system) and with the state dimension (random stabilizable
  systems, 2 to 5 states).
- coupled 4-D recursion (issue 20), a block of its own written to
  ``benchmarks/results/sets_coupled4d.json``: C_1..C_10 of two coupled double integrators,
  certified step by step (median, p99 and max of whole runs; where it stops and why), beside
  the ``polytope`` package's C_1..C_k (``--coupled-peer-k``, 3 by default: its k = 4 takes a
  minute), same set checked, and the round trip of the stepwise C_7 (rebuilt from (F, g)
  against ``Polytope.to_dict``/``from_dict``). ``--coupled-only`` runs just this block.
- Fourier–Motzkin in high dimension (issue 20, item 4): the box [-1, 1]^n with
  |x_1 + ... + x_n| <= 1 projected onto (x_1, x_2) with ``method="fm"`` and ``"auto"``,
  n = 2..10 (rows ``fm_box_sum_n{n}`` of the table; ``--fm-only`` runs and prints just these
  and writes them to ``benchmarks/results/sets_fm.json``).
- stress case (issue 7), a block of its own printed after the table and written to
  ``benchmarks/results/sets_stress.json``: the exact robust C_1..C_8 of the unicycle's
  robot-frame tracking error (3 states, 2 inputs, 4 vertex systems), the time of each Pre step,
  facet and vertex counts, the smallest distance between vertices, and an LP certificate per k
  (scipy's linprog: every vertex robustly steered into C_{k-1}, C_{k-1} inside C_k). The
  certification dominates (minutes at k = 8); ``--stress-certify K`` limits it, ``--skip-stress``
  skips the block.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from icmpc import Polytope
from icmpc.control import dlqr
from icmpc.models import polytopic_error_model, seed_constraints, straight_line_error_model
from icmpc.sets import controllable_set, lqr_invariant_set, max_controlled_invariant_set

RESULTS = Path(__file__).parent / "results" / "sets.json"
STRESS_RESULTS = Path(__file__).parent / "results" / "sets_stress.json"


def timed(fn: Callable[[], object], repeats: int) -> tuple[list[float], object]:
    fn()  # warm-up (imports, caches of the solvers)
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return times, out


def row(case: str, method: str, times: list[float], **extra: object) -> dict[str, object]:
    q = statistics.quantiles(times, n=10) if len(times) >= 2 else [times[0]] * 9
    return {
        "case": case,
        "method": method,
        "median_ms": round(statistics.median(times), 3),
        "p90_ms": round(q[8], 3),
        "repeats": len(times),
        **extra,
    }


def peer_controllable_set(As, Bs, X: Polytope, U: Polytope, target: Polytope, N: int):
    """The same inside-out recursion (Algorithm 6) with the `polytope` package: the expanded
    set P in (x, u), its ``projection`` onto x and ``reduce``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import polytope as pc
    n, m = Bs[0].shape
    Fx, gx = np.asarray(X.F), np.asarray(X.g)
    Fu, gu = np.asarray(U.F), np.asarray(U.g)
    C = pc.Polytope(np.asarray(target.F), np.asarray(target.g))
    for _ in range(N):
        rows = [np.hstack([C.A @ A, C.A @ B]) for A, B in zip(As, Bs, strict=True)]
        rows += [np.hstack([np.zeros((len(gu), n)), Fu]), np.hstack([Fx, np.zeros((len(gx), m))])]
        b = np.concatenate([C.b] * len(As) + [gu, gx])
        C = pc.reduce(pc.projection(pc.Polytope(np.vstack(rows), b), list(range(1, n + 1))))
    return Polytope(C.A, C.b)


def random_system(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random controllable (A, B), spectral radius 1.05 (mildly unstable), one input."""
    rng = np.random.default_rng(seed)
    while True:
        A = rng.normal(size=(n, n))
        A *= 1.05 / max(abs(np.linalg.eigvals(A)))
        B = rng.normal(size=(n, 1))
        ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
        if np.linalg.matrix_rank(ctrb) == n and np.linalg.cond(ctrb) < 1e4:
            return A, B


def stress_problem() -> tuple[list[np.ndarray], list[np.ndarray], Polytope, Polytope, np.ndarray]:
    """Issue 7's stress case for the set core: the robot-frame tracking error of a unicycle
    along a line at v_r = 1 (3 states, 2 inputs, dt = 0.1), four vertex systems
    A_i = I + dt [[0, w, 0], [-w, 0, s], [0, 0, 0]], w in {-0.5, 0.5}, s in {sin(1), 1},
    B = dt [[1, 0], [0, 0], [0, 1]], |e_i| <= 1, u1 in [-1, 0.54], |u2| <= 0.5; the LQR gain of
    the w = 0, s = 1 system with Q = diag(1, 1, 0.5), R = 0.1 I (u = K x). The same problem
    as tests/problems.py::unicycle_tracking_stress."""
    dt = 0.1
    As = [
        np.eye(3) + dt * np.array([[0, w, 0], [-w, 0, s], [0, 0, 0]], dtype=float)
        for w in (-0.5, 0.5)
        for s in (float(np.sin(1.0)), 1.0)
    ]
    B = dt * np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    X = Polytope.from_box(-np.ones(3), np.ones(3))
    U = Polytope.from_box([-1.0, -0.5], [0.54, 0.5])
    A0 = np.eye(3) + dt * np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 0]])
    K = dlqr(A0, B, np.diag([1.0, 1.0, 0.5]), 0.1 * np.eye(2))
    return As, [B] * 4, X, U, K


def certify_step(
    C: Polytope, C_prev: Polytope, As: list[np.ndarray], Bs: list[np.ndarray], U: Polytope
) -> tuple[float, float]:
    """By scipy's linprog, independently of icmpc's LPs: the worst, over the vertices v of C, of
    min over one common u in U of max_i,j (F_j (A_i v + B_i u) - g_j) (rows of C_prev
    normalized; <= 0: every vertex is robustly steered into C_prev), and the worst
    max over C_prev of a facet of C minus its offset (<= 0: C_prev inside C)."""
    from scipy.optimize import linprog

    def unit(P: Polytope) -> tuple[np.ndarray, np.ndarray]:
        F, g = np.asarray(P.F, dtype=float), np.asarray(P.g, dtype=float)
        nr = np.linalg.norm(F, axis=1)
        return F / nr[:, None], g / nr

    Fp, gp = unit(C_prev)
    Fu, gu = unit(U)
    m = Bs[0].shape[1]
    G = np.vstack(
        [np.hstack([Fp @ Bi, -np.ones((len(gp), 1))]) for Bi in Bs]
        + [np.hstack([Fu, np.zeros((len(gu), 1))])]
    )
    cost = np.r_[np.zeros(m), 1.0]
    steer = -np.inf
    for v in C.vertices:
        h = np.concatenate([gp - Fp @ Ai @ v for Ai in As] + [gu])
        res = linprog(cost, A_ub=G, b_ub=h, bounds=(None, None), method="highs")
        if res.status != 0:
            return float("inf"), float("inf")
        steer = max(steer, float(res.fun))
    Fk, gk = unit(C)
    nest = -np.inf
    for f, gj in zip(Fk, gk, strict=True):
        res = linprog(-f, A_ub=Fp, b_ub=gp, bounds=(None, None), method="highs")
        nest = max(nest, float(-res.fun) - gj) if res.status == 0 else float("inf")
    return steer, nest


def stress_block(k_max: int, k_certify: int, out: Path, say: Callable[[str], None]) -> None:
    """Issue 7's stress case: the exact robust C_k, k = 1..k_max, one Pre step each (timed),
    with facet and vertex counts, the smallest vertex distance, and the LP certificate."""
    from scipy.spatial.distance import pdist

    from icmpc.sets import controllable_sets

    say("stress case (issue 7): exact robust C_k of the unicycle tracking error ...")
    As, Bs, X, U, K = stress_problem()
    t0 = time.perf_counter()
    Omega = lqr_invariant_set(As, Bs, K, X, U)
    t_omega = time.perf_counter() - t0
    C = Omega
    rows = [{"k": 0, "facets": Omega.n_constraints, "seconds": round(t_omega, 3)}]
    for k in range(1, k_max + 1):
        t0 = time.perf_counter()
        try:
            C_next = controllable_sets(As, Bs, X, U, C, N=1)[-1]
        except Exception as e:  # reported, not hidden: the block says where it stopped
            rows.append({"k": k, "error": f"{type(e).__name__}: {e}"})
            break
        dt_k = time.perf_counter() - t0
        V = C_next.vertices
        row: dict[str, object] = {
            "k": k,
            "facets": C_next.n_constraints,
            "vertices": int(V.shape[0]),
            "min_vertex_distance": float(pdist(V).min()),
            "seconds": round(dt_k, 3),
        }
        if k <= k_certify:
            say(f"  certifying C_{k} by LPs ({V.shape[0]} vertices) ...")
            t1 = time.perf_counter()
            steer, nest = certify_step(C_next, C, As, Bs, U)
            row.update(
                steer_violation=steer,
                nest_violation=nest,
                certify_seconds=round(time.perf_counter() - t1, 1),
            )
        rows.append(row)
        C = C_next
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print()
    print("stress case (issue 7): robust C_k = Pre(C_{k-1}) ∩ X, exact, one step each")
    print(
        f"{'k':>2} {'facets':>7} {'vertices':>9} {'min vertex dist':>16} {'step s':>8}  certificate"
    )
    print(f"{0:>2} {Omega.n_constraints:>7} {'':>9} {'':>16} {t_omega:>8.2f}  (Omega, the LQR set)")
    for r in rows[1:]:
        if "error" in r:
            print(f"{r['k']:>2} failed: {r['error']}")
            continue
        cert = ""
        if "steer_violation" in r:
            ok = float(r["steer_violation"]) <= 1e-9 and float(r["nest_violation"]) <= 1e-9
            cert = (
                f"{'holds' if ok else 'FAILS'}: steer {float(r['steer_violation']):.1e}, "
                f"nest {float(r['nest_violation']):.1e} ({r['certify_seconds']} s of LPs)"
            )
        print(
            f"{r['k']:>2} {r['facets']!s:>7} {r['vertices']!s:>9} "
            f"{float(r['min_vertex_distance']):>16.2e} {float(r['seconds']):>8.2f}  {cert}"
        )
    print(f"wrote {out}")


TRACKING_RESULTS = Path(__file__).parent / "results" / "sets_tracking.json"


def tracking_block(out: Path, say: Callable[[str], None], N: int = 20, k_exact: int = 5) -> None:
    """Issue 7's benchmark: the inner-approximated robust C_N of the tracking IC
    (:func:`icmpc.control.design_tracking_ic`, the settings of params.yaml's ``ic_tracking``)
    for the line, the circle and the figure eight: time, facets, vertices, volume, and the
    volume kept relative to the exact robust C_k where the exact set can be computed (k =
    ``k_exact``, the same Omega)."""
    from icmpc.control import design_tracking_ic
    from icmpc.models import reference_range, tracking_model
    from icmpc.references import Circle, FigureEight, StraightLine
    from icmpc.sets import inner_controllable_sets

    cases = {
        "line": (StraightLine(speed=1.0), (1.0, 1.0, 1.0), 0.5),
        "circle": (Circle(radius=2.0, speed=0.5), (1.0, 1.0, 1.0), 0.5),
        "figure_eight": (FigureEight(size=2.0, period=40.0), (0.5, 0.5, 0.5), 0.2),
    }
    rows = []
    for name, (ref, e_max, delta) in cases.items():
        say(f"tracking IC: inner robust C_{N}, {name} ...")
        rr = reference_range(ref)
        m = tracking_model(
            rr, dt=0.1, e_max=e_max, omega_bounds=(rr.omega_min - delta, rr.omega_max + delta)
        )
        t0 = time.perf_counter()
        d = design_tracking_ic(m, N=N)
        t_design = time.perf_counter() - t0
        inner_k = inner_controllable_sets(m.A, m.B, m.X, m.U, d.Omega, k_exact, m.W, m.D)[-1]
        t0 = time.perf_counter()
        exact_k = controllable_set(m.A, m.B, m.X, m.U, d.Omega, N=k_exact, W=m.W, D=m.D)
        t_exact = time.perf_counter() - t0
        rows.append(
            {
                "case": f"tracking_inner_CN_{name}",
                "N": N,
                "seconds": round(t_design, 2),
                "target_seconds": 30,
                "facets": int(d.C_N.n_constraints),
                "vertices": len(d.C_N.vertices),
                "volume": round(float(d.C_N.volume), 4),
                "volume_box": round(float(m.X.volume), 4),
                f"volume_ratio_inner_exact_k{k_exact}": round(
                    float(inner_k.volume / exact_k.volume), 4
                ),
                f"facets_exact_k{k_exact}": int(exact_k.n_constraints),
                f"seconds_exact_k{k_exact}": round(t_exact, 2),
            }
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"tracking IC (issue 7): inner robust C_{N}, 150 directions, dt = 0.1")
    print(
        f"{'case':<30} {'s':>6} {'facets':>7} {'verts':>6} {'volume':>8} {'box':>5} "
        f"{'inner/exact C_' + str(k_exact):>16}  target"
    )
    for r in rows:
        ok = "meets" if r["seconds"] <= r["target_seconds"] else "MISSES"
        print(
            f"{r['case']:<30} {r['seconds']:>6.1f} {r['facets']:>7} {r['vertices']:>6} "
            f"{r['volume']:>8.3f} {r['volume_box']:>5.1f} "
            f"{r[f'volume_ratio_inner_exact_k{k_exact}']:>16.3f}  <= 30 s: {ok}"
        )
    print(f"wrote {out}")


COUPLED_RESULTS = Path(__file__).parent / "results" / "sets_coupled4d.json"


def coupled_problem() -> tuple[np.ndarray, np.ndarray, Polytope, Polytope, np.ndarray]:
    """Issue 20's coupled 4-D example: two double integrators coupled through A and B, the
    LQR gain with Q = I, R = I (u = K x)."""
    Ad = np.array([[1.0, 1.0], [0.0, 1.0]])
    Bd = np.array([[0.5], [1.0]])
    A = np.kron(np.eye(2), Ad)
    A[0, 2] = A[2, 0] = 0.2
    A[1, 3] = -0.1
    A[3, 1] = 0.1
    B = np.kron(np.eye(2), Bd) @ np.array([[1.0, 0.4], [-0.3, 1.0]])
    X = Polytope.from_box([-10, -5, -10, -5], [10, 5, 10, 5])
    U = Polytope.from_box([-1, -1], [1, 1])
    return A, B, X, U, dlqr(A, B, np.eye(4), np.eye(2))


def _stats(times_s: list[float]) -> tuple[float, float, float]:
    """(median, p99, max) in seconds."""
    srt = sorted(times_s)
    p99 = srt[min(len(srt) - 1, int(np.ceil(0.99 * len(srt))) - 1)]
    return statistics.median(srt), p99, srt[-1]


def coupled_block(repeats: int, peer_k: int, out: Path, say: Callable[[str], None]) -> None:
    """Issue 20: the coupled 4-D recursion C_1..C_10 with icmpc (certified step by step: it
    stops with a SolverError at the first step it cannot certify) beside the ``polytope``
    package's same recursion for C_1..C_peer_k (its projection in 6-D takes about a minute at
    k = 4), in one run; then the round trip of the stepwise C_7 (rebuilt from its (F, g)
    alone, and through ``to_dict``/``from_dict``)."""
    import json as _json

    from icmpc.sets import controllable_sets

    A, B, X, U, K = coupled_problem()
    Omega = lqr_invariant_set(A, B, K, X, U)
    say("coupled 4-D: icmpc C_1..C_10, certified ...")
    from icmpc.polytope import joggle_count
    from icmpc.sets import _certify_step, _pre_within

    runs: list[float] = []
    stop = ""
    for _ in range(repeats):  # the whole recursion, as a user calls it
        t0 = time.perf_counter()
        try:
            controllable_sets(A, B, X, U, Omega, N=10)
            stop = ""
        except Exception as e:  # the clear stop: reported, not hidden
            stop = f"{type(e).__name__}: {e}"
        runs.append(time.perf_counter() - t0)
    # the same steps one by one (controllable_sets' own loop), timed per step
    steps: list[dict[str, object]] = []
    C = Omega.intersect(X).minimal()
    for k in range(1, 11):
        t1 = time.perf_counter()
        jog = joggle_count()
        C_next = _pre_within(C, X, [A], [B], U, None, None)
        t_pre = time.perf_counter() - t1
        try:
            _certify_step(k, C_next, C, X, [A], [B], U, None, None, joggle_count() > jog)
            ok = "certified"
        except Exception as e:
            ok = f"{type(e).__name__}"
        steps.append(
            {
                "k": k,
                "facets": C_next.n_constraints,
                "seconds": time.perf_counter() - t1,
                "pre_seconds": t_pre,
                "certificate": ok,
                "C": C_next,
            }
        )
        if ok != "certified":
            break
        C = C_next
    say(f"coupled 4-D: the polytope package, C_1..C_{peer_k} ...")
    C_p = Omega.intersect(X).minimal()
    peer: list[dict[str, object]] = []
    t0 = time.perf_counter()
    for k in range(1, peer_k + 1):
        t1 = time.perf_counter()
        C_p = peer_controllable_set([A], [B], X, U, C_p, 1)
        dt = time.perf_counter() - t1
        same = None
        if k <= len(steps):
            Ci = steps[k - 1]["C"]
            assert isinstance(Ci, Polytope)
            same = bool(Ci.equals(C_p, tol=1e-6))
        peer.append({"k": k, "facets": C_p.minimal().n_constraints, "seconds": dt, "same": same})
    t_peer = time.perf_counter() - t0
    t_icmpc_k = sum(float(s["pre_seconds"]) for s in steps[:peer_k])  # type: ignore[arg-type]
    # round trip of the stepwise C_7 (not certified: the set a user saves)
    say("coupled 4-D: round trip of the stepwise C_7 ...")
    import icmpc.polytope as pm

    C7 = Omega
    check = pm._check_facets_are_rows
    pm._check_facets_are_rows = lambda *a: None  # type: ignore[assignment]  # the old core's C_7
    try:
        for _ in range(7):
            C7 = controllable_sets(A, B, X, U, C7, N=1, certify=False)[-1]
        t1 = time.perf_counter()
        old = Polytope(np.array(C7.F), np.array(C7.g)).minimal()
        old_counts = (old.n_constraints, int(old.vertices.shape[0]))
    finally:
        pm._check_facets_are_rows = check  # type: ignore[assignment]
    t1 = time.perf_counter()
    try:
        Polytope(np.array(C7.F), np.array(C7.g)).minimal()
        naive_outcome = "returned"
    except Exception as e:
        naive_outcome = f"{type(e).__name__}: {e}"
    t_naive = time.perf_counter() - t1
    t1 = time.perf_counter()
    back = Polytope.from_dict(_json.loads(_json.dumps(C7.to_dict())))
    t_back = time.perf_counter() - t1
    med, p99, mx = _stats(runs)
    rows = {
        "icmpc": {
            "runs": len(runs),
            "median_s": round(med, 3),
            "p99_s": round(p99, 3),
            "max_s": round(mx, 3),
            "steps": [
                {
                    "k": s["k"],
                    "facets": s["facets"],
                    "seconds": round(float(s["seconds"]), 3),  # type: ignore[arg-type]
                    "pre_seconds": round(float(s["pre_seconds"]), 3),  # type: ignore[arg-type]
                    "certificate": s["certificate"],
                }
                for s in steps
            ],
            "stop": stop,
        },
        "polytope-0.2.5": {
            "steps": [dict(p, seconds=round(float(p["seconds"]), 3)) for p in peer],  # type: ignore[arg-type]
            "seconds": round(t_peer, 3),
        },
        "ratio_first_steps": round(t_peer / max(t_icmpc_k, 1e-9), 1),
        "round_trip_C7": {
            "facets": C7.n_constraints,
            "vertices": int(C7.vertices.shape[0]),
            "rebuilt_from_F_g": {
                "before_issue_20": {"facets": old_counts[0], "vertices": old_counts[1]},
                "now": naive_outcome,
                "seconds": round(t_naive, 3),
            },
            "from_dict": {
                "facets": back.n_constraints,
                "vertices": int(back.vertices.shape[0]),
                "seconds": round(t_back, 3),
                "bit_for_bit": bool(
                    np.array_equal(back.F, C7.F) and np.array_equal(back.vertices, C7.vertices)
                ),
            },
        },
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print()
    print("coupled 4-D (issue 20): C_k = Pre(C_{k-1}) ∩ X, one step each")
    print(
        f"{'k':>2} {'icmpc facets':>13} {'icmpc s':>8} {'peer facets':>12} {'peer s':>8}  same set"
    )
    for k in range(1, 11):
        si = steps[k - 1] if k <= len(steps) else None
        sp = peer[k - 1] if k <= len(peer) else None
        if si is None and sp is None:
            break
        print(
            f"{k:>2} {si['facets'] if si else '-':>13} "
            f"{float(si['seconds']) if si else float('nan'):>8.2f} "  # type: ignore[arg-type]
            f"{si['certificate'] if si else '-':>12} "
            f"{sp['facets'] if sp else '-':>12} "
            f"{float(sp['seconds']) if sp else float('nan'):>8.2f}  "  # type: ignore[arg-type]
            f"{'' if sp is None else sp['same']}"
        )
    print(f"icmpc stops at {stop or 'none (C_1..C_10 certified)'}")
    print(
        f"icmpc, the whole recursion ({len(runs)} runs): median {med:.2f} s, p99 {p99:.2f} s, "
        f"max {mx:.2f} s (target <= 60 s)"
    )
    print(
        f"C_1..C_{peer_k}: polytope package {t_peer:.2f} s, icmpc {t_icmpc_k:.2f} s (the "
        "steps without the certificate, which the peer does not compute): "
        f"ratio {rows['ratio_first_steps']}x"
    )
    rt = rows["round_trip_C7"]
    rb = rt["rebuilt_from_F_g"]  # type: ignore[index]
    print(
        f"stepwise C_7 ({rt['facets']} facets, {rt['vertices']} vertices): rebuilt from (F, g) "  # type: ignore[index]
        f"{rb['before_issue_20']['facets']} facets / {rb['before_issue_20']['vertices']} "
        f"vertices before issue 20, now: {str(rb['now'])[:90]}...; from_dict "
        f"{rt['from_dict']['facets']} / {rt['from_dict']['vertices']} "  # type: ignore[index]
        f"(bit for bit: {rt['from_dict']['bit_for_bit']}, {rt['from_dict']['seconds']} s)"  # type: ignore[index]
    )
    print(f"wrote {out}")


FM_RESULTS = Path(__file__).parent / "results" / "sets_fm.json"


def fm_rows(repeats: int, say: Callable[[str], None]) -> list[dict[str, object]]:
    """The issue-20 Fourier–Motzkin example, n = 2..10, by ``fm`` and by ``auto``."""
    out: list[dict[str, object]] = []
    for n in range(2, 11):
        say(f"Fourier–Motzkin projection, box and |sum x| <= 1 in R^{n} ...")
        F = np.vstack([np.eye(n), -np.eye(n), np.ones((1, n)), -np.ones((1, n))])
        P = Polytope(F, np.concatenate([np.ones(2 * n), [1.0, 1.0]]))
        for method in ("fm", "auto"):
            # a new Polytope per run, so that no cached fact of P is reused
            t, Q = timed(lambda P=P, m=method: Polytope(P.F, P.g).project([0, 1], m), repeats)
            assert isinstance(Q, Polytope)
            out.append(row(f"fm_box_sum_n{n}", f"icmpc-{method}", t, facets=Q.n_constraints))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="timed runs per icmpc case")
    ap.add_argument("--peer-repeats", type=int, default=3, help="timed runs of the peer")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--stress-k", type=int, default=8, help="last k of the stress block")
    ap.add_argument(
        "--stress-certify",
        type=int,
        default=8,
        help="certify C_k by LPs up to this k in the stress block (minutes beyond k = 5)",
    )
    ap.add_argument("--stress-out", type=Path, default=STRESS_RESULTS)
    ap.add_argument("--skip-stress", action="store_true", help="skip the stress block")
    ap.add_argument("--skip-tracking", action="store_true", help="skip the tracking-IC block")
    ap.add_argument("--tracking-out", type=Path, default=TRACKING_RESULTS)
    ap.add_argument("--skip-coupled", action="store_true", help="skip the coupled 4-D block")
    ap.add_argument("--coupled-only", action="store_true", help="run only the coupled 4-D block")
    ap.add_argument("--coupled-repeats", type=int, default=3, help="runs of icmpc's recursion")
    ap.add_argument(
        "--coupled-peer-k", type=int, default=3, help="last C_k of the peer (k = 4: a minute)"
    )
    ap.add_argument("--coupled-out", type=Path, default=COUPLED_RESULTS)
    ap.add_argument("--fm-only", action="store_true", help="run only the Fourier–Motzkin rows")
    args = ap.parse_args(argv)
    rows: list[dict[str, object]] = []
    X, U = seed_constraints()

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    if args.fm_only:
        fm = fm_rows(args.repeats, say)
        FM_RESULTS.parent.mkdir(parents=True, exist_ok=True)
        FM_RESULTS.write_text(json.dumps(fm, indent=2) + "\n")
        print(f"{'case':<18} {'method':<16} {'median ms':>10} {'p90 ms':>9} {'facets':>7}")
        for r in fm:
            print(
                f"{r['case']:<18} {r['method']:<16} {r['median_ms']:>10.2f} "
                f"{r['p90_ms']:>9.2f} {r['facets']!s:>7}"
            )
        return 0

    if args.coupled_only:
        coupled_block(args.coupled_repeats, args.coupled_peer_k, args.coupled_out, say)
        return 0

    # 1. C_max, seed nominal, dt = 0.1
    say("C_max of the seed's nominal system at dt = 0.1 ...")
    A, B = straight_line_error_model(1.0, 0.1)
    t, C = timed(lambda: max_controlled_invariant_set(A, B, X, U), args.repeats)
    assert isinstance(C, Polytope)
    rows.append(row("cmax_seed_dt0.1", "icmpc", t, facets=C.n_constraints, target_ms=100))

    # 2. robust C_10 against the polytope package
    say("robust C_10 (v in [0.8, 1]), icmpc and the polytope package ...")
    As, Bs = polytopic_error_model(0.8, 1.0, 0.1)
    K = dlqr(As[0], Bs[0], np.eye(2), np.eye(1))
    Omega = lqr_invariant_set(As, Bs, K, X, U)
    t_i, C_i = timed(lambda: controllable_set(As, Bs, X, U, Omega, N=10), args.repeats)
    t_p, C_p = timed(lambda: peer_controllable_set(As, Bs, X, U, Omega, 10), args.peer_repeats)
    assert isinstance(C_i, Polytope) and isinstance(C_p, Polytope)
    same = C_i.equals(C_p, tol=1e-6)
    rows.append(row("robust_CN_N10", "icmpc", t_i, facets=C_i.n_constraints))
    rows.append(
        row(
            "robust_CN_N10",
            "polytope-0.2.5",
            t_p,
            facets=C_p.minimal().n_constraints,
            same_set=same,
        )
    )
    rows[-2]["ratio"] = round(statistics.median(t_p) / statistics.median(t_i), 1)
    rows[-2]["target_ratio"] = 20

    # 3a. growth with N (seed nominal, target Omega_max of the LQR)
    K1 = dlqr(A, B, np.eye(2), np.eye(1))
    Om1 = lqr_invariant_set(A, B, K1, X, U)
    for N in (5, 10, 20, 40, 80):
        say(f"C_N growth with N = {N} ...")
        t, C = timed(lambda N=N: controllable_set(A, B, X, U, Om1, N=N), max(3, args.repeats // 3))
        assert isinstance(C, Polytope)
        rows.append(row(f"CN_seed_N{N}", "icmpc", t, facets=C.n_constraints))

    # 3b. growth with the state dimension (random systems, C_3 of a box target)
    for n in (2, 3, 4, 5):
        say(f"C_3 growth with the state dimension n = {n} ...")
        An, Bn = random_system(n, seed=n)
        Xn = Polytope.from_box(-5 * np.ones(n), 5 * np.ones(n))
        Un = Polytope.from_box([-1], [1])
        Tn = Polytope.from_box(-0.5 * np.ones(n), 0.5 * np.ones(n))
        t, C = timed(
            lambda An=An, Bn=Bn, Xn=Xn, Un=Un, Tn=Tn: controllable_set(An, Bn, Xn, Un, Tn, N=3), 3
        )
        assert isinstance(C, Polytope)
        rows.append(row(f"C3_random_n{n}", "icmpc", t, facets=C.n_constraints))

    # 3c. Fourier–Motzkin in high dimension (issue 20, item 4)
    rows.extend(fm_rows(max(3, args.repeats // 3), say))

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    print(
        f"{'case':<18} {'method':<16} {'median ms':>10} {'p90 ms':>9} {'facets':>7}  ratio / note"
    )
    for r in rows:
        note = ""
        if "ratio" in r:
            note = (
                f"{r['ratio']}x faster than the polytope package (target >= {r['target_ratio']}x)"
            )
        if "target_ms" in r:
            note = f"target <= {r['target_ms']} ms"
        if "same_set" in r:
            note = f"same set as icmpc: {r['same_set']}"
        print(
            f"{r['case']:<18} {r['method']:<16} {r['median_ms']:>10.2f} {r['p90_ms']:>9.2f} {r['facets']!s:>7}  {note}"
        )
    print(f"wrote {args.out}")
    if not args.skip_tracking:
        tracking_block(args.tracking_out, say)
    if not args.skip_stress:
        stress_block(args.stress_k, args.stress_certify, args.stress_out, say)
    if not args.skip_coupled:
        coupled_block(args.coupled_repeats, args.coupled_peer_k, args.coupled_out, say)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
