"""Benchmark of the market: auction counts, the paper's trends, quality, speed, faults.

A script that measures and prints (never a test).  Usage::

    python benchmarks/bench_market.py                 # everything, exact optimum as reference
    python benchmarks/bench_market.py --quality-seeds 10 --reference routing
    python benchmarks/bench_market.py --skip-quality

Quality reference: the exact solver's proven optimum (``marsmarket.solvers.solve_exact``)
when it proves the instance, else OR-Tools routing (guided local search,
``--routing-seconds``), and the script says which one it used per seed.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

from marsmarket.bus.sim import Faults
from marsmarket.experiments.table1 import format_table1, run_table1
from marsmarket.gap import relative_gap
from marsmarket.market import MODES, MarketConfig, Mode, run_market
from marsmarket.problem import Problem
from marsmarket.scenarios import constrain, mars


def _auction_counts(seeds: int) -> None:
    print("== NRTA auction counts on the 50-rock field (paper: 50, 17, 9)")
    for mapa in (1, 3, 6):
        counts = sorted({run_market(mars(s), "nrta", mapa, seed=s).auctions for s in range(seeds)})
        print(f"  MAPA {mapa}: {counts} (ceil(50/{mapa}) = {math.ceil(50 / mapa)})")


def _trends(trials: int, workers: int, config: MarketConfig) -> None:
    # tests/experiments/test_trends.py asserts these trends (4 fields by default, 20 x 2 seeds when slow); here
    # they are printed for one table over as many fields as trials (one field would test one field's luck)
    print(f"== Table 1, a new field per trial ({trials} trials, {workers} workers, {config.pricing} pricing)")
    t0 = time.perf_counter()
    rows = [
        r
        for r in run_table1(trials=trials, workers=workers, config=config, new_field_per_trial=True)
        if r.variant == config.contract_label
    ]
    wall = time.perf_counter() - t0
    print(format_table1(rows))
    print(f"  full table1 wall time: {wall:.1f} s")
    cost = {(r.mode, r.mapa): r.mean_cost for r in rows}
    checks = {
        "NRTA cost rises with MAPA": cost["nrta", 1] < cost["nrta", 3] < cost["nrta", 6],
        "OTfirst cost rises with MAPA": cost["otfirst", 1] < cost["otfirst", 3] < cost["otfirst", 6],
        "MAPA 6: OTnorm and OTafter beat NRTA and OTfirst": max(cost["otnorm", 6], cost["otafter", 6])
        < min(cost["nrta", 6], cost["otfirst", 6]),
        "OTrand worse than OTnorm, its bid-based twin (every MAPA)": all(
            cost["otrand", k] > cost["otnorm", k] for k in (1, 3, 6)
        ),
        # The paper's Table 1 also has OTrand worst of the trading modes at MAPA 6 (960 vs OTfirst 922); that is
        # an outcome of its market, not a rule of the mechanism: ours re-trades more (OTfirst MAPA 6: 21 trades
        # against NRTA's 1065 -> 857 over 40 fields) and ties OTrand there; _otrand_vs_trading measures it paired.
        "OTrand worse than every bid-based mode with trading (MAPA 1 and 3)": all(
            cost["otrand", k] > max(cost["otnorm", k], cost["otafter", k], cost["otfirst", k]) for k in (1, 3)
        ),
        "NRTA+OTrand >= 1.4 x OTnorm (MAPA 1)": cost["nrta-otrand", 1] >= 1.4 * cost["otnorm", 1],
        # the paper's OTafter is the best mode at MAPA 3 and 6 (797, 820); ours ties OTnorm at MAPA 3 and leads it
        # at MAPA 6 by less than the noise over 40 runs (docs/architecture.md, Table 1's modes against the paper's
        # text; test_trends.py)
        "OTafter best at MAPA 3 and 6": all(
            cost["otafter", k] < min(cost[m, k] for m in ("nrta", "otrand", "otfirst", "otnorm")) for k in (3, 6)
        ),
    }
    for name, ok in checks.items():
        print(f"  {'holds' if ok else 'FAILS'}: {name}")
    print(f"  baseline / OTnorm MAPA 1 = {cost['nrta-otrand', 1] / cost['otnorm', 1]:.2f}")


def _otrand_vs_trading(trials: int) -> None:
    print(f"== OTrand minus each trading mode, paired on the same {trials} fields (mean +- standard error, s)")
    for k in (1, 3, 6):
        cells = []
        for other in ("otfirst", "otnorm", "otafter"):
            d = [
                run_market(mars(s), "otrand", k, seed=s).cost() - run_market(mars(s), other, k, seed=s).cost()
                for s in range(trials)
            ]
            mean, se = statistics.fmean(d), statistics.stdev(d) / math.sqrt(len(d))
            verdict = "OTrand worse" if mean > 2 * se else ("OTrand better" if mean < -2 * se else "no difference")
            cells.append(f"{other} {mean:+.1f} +- {se:.1f} ({verdict})")
        print(f"  MAPA {k}: " + "; ".join(cells))


def _reference(seed: int, how: str, routing_seconds: float) -> tuple[float, str]:
    problem = mars(seed)
    if how in ("auto", "exact"):
        try:
            from marsmarket.solvers import solve_exact

            res = solve_exact(problem, objective="minsum", time_limit=120.0)
            if res.status == "optimal" and res.objective is not None:
                return float(res.objective), f"exact ({res.backend}, {res.runtime:.1f} s)"
        except ImportError:
            if how == "exact":
                raise
    from marsmarket.solvers import solve_routing

    r = solve_routing(problem, time_limit=routing_seconds)
    return float(r.objective or math.inf), f"routing GLS {routing_seconds:g} s"


def _quality(seeds: int, how: str, routing_seconds: float, config: MarketConfig) -> None:
    print(f"== Quality at MAPA 1 over {seeds} seeds (gap to the reference, total cost, {config.pricing} pricing)")
    from marsmarket.solvers import solve_ssi

    gaps: dict[str, list[float]] = {m.value: [] for m in MODES}
    gaps["ssi"] = []  # the sequential single-item auction baseline, on the same fields
    for s in range(seeds):
        ref, label = _reference(s, how, routing_seconds)
        line = []
        for m in [*MODES, "ssi"]:
            name = str(m.value if isinstance(m, Mode) else m)
            c = solve_ssi(mars(s)).objective if name == "ssi" else run_market(mars(s), name, 1, s, config).cost()
            g = relative_gap(c, ref) or 0.0
            gaps[name].append(g)
            line.append(f"{name} {100 * g:.2f}%")
        print(f"  seed {s}: reference {ref:.2f} [{label}]; " + ", ".join(line))
    for m, g in gaps.items():
        print(f"  {m:<8} mean gap {100 * statistics.fmean(g):.2f}%  max {100 * max(g):.2f}%")
    best = min((m.value for m in MODES), key=lambda m: statistics.fmean(gaps[m]))
    print(f"  best bid-based mode: {best}, mean gap {100 * statistics.fmean(gaps[best]):.2f}% (target 2%, aim 1%)")


def _speed(reps: int) -> None:
    print(f"== Speed: OTnorm MAPA 1 on the 50-rock field, {reps} runs (target < 0.5 s)")
    times = []
    for s in range(reps):
        t0 = time.perf_counter()
        run_market(mars(s), "otnorm", 1, seed=s)
        times.append(time.perf_counter() - t0)
    print(f"  wall time median {statistics.median(times) * 1000:.0f} ms, max {max(times) * 1000:.0f} ms")


def _determinism_and_faults(seeds: int) -> None:
    print("== Determinism and faults")
    a = run_market(mars(0), "otnorm", 3, seed=0, faults=Faults(loss=0.3, duplicate=0.3, reorder=True, seed=0))
    b = run_market(mars(0), "otnorm", 3, seed=0, faults=Faults(loss=0.3, duplicate=0.3, reorder=True, seed=0))
    ja, jb = a.to_json(), b.to_json()
    ja.pop("market_wall_time"), jb.pop("market_wall_time")
    print(f"  same seed, same result bit for bit: {json.dumps(ja, sort_keys=True) == json.dumps(jb, sort_keys=True)}")
    ok = 0
    for s in range(seeds):
        p = mars(s)
        r = run_market(p, "otnorm", 1, seed=s, faults=Faults(loss=0.3, duplicate=0.3, seed=s))
        done = sorted(t for seq in r.plan.routes.values() for t in seq)
        ok += int(r.quiescent and done == sorted(t.id for t in p.tasks))
    print(f"  30% loss + 30% duplication: every task allocated exactly once at quiescence in {ok}/{seeds} runs")


def _sync(trials: int, fault_runs: int) -> None:
    print(f"== Round robin vs overlapping auctions (--sync async), {trials} fields, mean cost / auctions / time")
    print("  mode     MAPA   rr cost  async cost    diff   rr auct  async auct   rr time  async time")
    for mode in MODES:
        for mapa in (1, 3, 6):
            rr, aa = [], []
            for s in range(trials):
                a = run_market(mars(s), mode, mapa, seed=s)
                b = run_market(mars(s), mode, mapa, seed=s, config=MarketConfig(sync="async"))
                rr.append((a.cost(), a.auctions, a.auction_time))
                aa.append((b.cost(), b.auctions, b.auction_time))
            m = [statistics.fmean(x[i] for x in rr) for i in range(3)]
            n = [statistics.fmean(x[i] for x in aa) for i in range(3)]
            print(
                f"  {mode.value:8} {mapa:4d}  {m[0]:8.1f}  {n[0]:10.1f}  {100 * (n[0] / m[0] - 1):+5.1f}%"
                f"  {m[1]:8.1f}  {n[1]:10.1f}  {m[2]:8.1f}  {n[2]:10.1f}"
            )
    modes = [m.value for m in MODES]
    ok = 0
    for s in range(fault_runs):
        p = mars(s, rocks=20, rovers=4)
        f = Faults(loss=0.3, duplicate=0.3, reorder=True, seed=s)
        r = run_market(p, modes[s % 5], 1 + s % 4, seed=s, config=MarketConfig(sync="async"), faults=f)
        done = sorted(t for seq in r.plan.routes.values() for t in seq)
        ok += int(r.quiescent and r.ledger_balanced and done == sorted(t.id for t in p.tasks))
    print(f"  async, 30% loss + 30% duplication + reordering: every task once at quiescence in {ok}/{fault_runs} runs")


def _day(seed: int, rocks: int, rovers: int, windows: float, shift: float) -> Problem:
    return constrain(mars(seed, rocks=rocks, rovers=rovers), seed, windows=windows, shift=shift, returns=True)


def _constrained(seeds: int, limit: float, windows: float, shift: float) -> None:
    """The constrained market (minsum) against the exact solver on rover days, and its speed at 200 x 10."""
    from marsmarket.solvers import solve_exact
    from marsmarket.timing import route_violations

    print(f"== Constrained Mars days (windows {windows:g} s, shift {shift:g} s, return): market vs exact")
    print(f"   exact: HiGHS, {limit:g} s limit; gap = (market - bound) / bound, and to the exact plan's cost")
    for rocks, rovers in ((30, 4), (50, 6)):
        print(f"  {rocks} x {rovers}")
        print("  | seed | MAPA | allocated | market | exact plan | bound | status | gap to bound | to plan | CPU s |")
        print("  |---|---|---|---|---|---|---|---|---|---|")
        for s in range(seeds):
            p = _day(s, rocks, rovers, windows, shift)
            ex = solve_exact(p, time_limit=limit)
            for mapa in (1, 3):
                t0 = time.process_time()
                r = run_market(p, "otnorm", mapa, seed=s)
                cpu = time.process_time() - t0
                routes = r.plan.to_indices(p)
                assert all(not route_violations(p, k, q) for k, q in enumerate(routes)), "infeasible route"
                full = r.allocated == p.n_tasks
                to_bound = relative_gap(r.cost(), ex.bound) if full and ex.bound else None
                to_plan = relative_gap(r.cost(), ex.objective) if full and ex.objective else None
                print(
                    f"  | {s} | {mapa} | {r.allocated}/{p.n_tasks} | {r.cost():.1f} | "
                    f"{'-' if ex.objective is None else f'{ex.objective:.1f}'} | "
                    f"{'-' if ex.bound is None else f'{ex.bound:.1f}'} | {ex.status} | "
                    f"{'-' if to_bound is None else f'{100 * to_bound:.2f}%'} | "
                    f"{'-' if to_plan is None else f'{100 * to_plan:.2f}%'} | {cpu:.2f} |",
                    flush=True,
                )
    print("== Speed at 200 x 10 (OTnorm MAPA 1, CPU s, 3 runs each)")
    for label, p in (("unconstrained", mars(0, rocks=200, rovers=10)), ("constrained", _day(0, 200, 10, 300, 600))):
        cpu = []
        for _ in range(3):
            t0 = time.process_time()
            r = run_market(p, "otnorm", 1, seed=0)
            cpu.append(time.process_time() - t0)
        print(f"  {label}: median {statistics.median(cpu):.2f} s, {r.auctions} auctions, {r.allocated} allocated")


def main() -> None:
    """Parse options and run the selected measurements."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=5, help="Table 1 trials (default 5)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quality-seeds", type=int, default=10)
    ap.add_argument("--paired-seeds", type=int, default=40, help="fields for the paired OTrand comparison")
    ap.add_argument("--reference", choices=["auto", "exact", "routing"], default="auto")
    ap.add_argument("--routing-seconds", type=float, default=30.0)
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--pricing", choices=["insertion", "whistling"], default="insertion", help="Table 1 and quality")
    ap.add_argument("--constrained", action="store_true", help="the constrained section only (issue 28)")
    ap.add_argument("--exact-limit", type=float, default=30.0, help="seconds of each exact solve (--constrained)")
    ap.add_argument("--windows", type=float, default=150.0, help="window length, s (--constrained)")
    ap.add_argument("--shift", type=float, default=450.0, help="shift end, s (--constrained)")
    args = ap.parse_args()
    if args.constrained:
        _constrained(args.quality_seeds, args.exact_limit, args.windows, args.shift)
        return
    config = MarketConfig(pricing=args.pricing)
    _auction_counts(5)
    _speed(10)
    _determinism_and_faults(10)
    _trends(args.trials, args.workers, config)
    _otrand_vs_trading(args.paired_seeds)
    _sync(args.trials, 100)
    if not args.skip_quality:
        _quality(args.quality_seeds, args.reference, args.routing_seconds, config)


if __name__ == "__main__":
    main()
