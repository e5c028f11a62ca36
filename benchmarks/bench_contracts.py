"""Benchmark of the bundle and swap contracts (issue 10): quality, time, faults, how often the optimum is reached.

A script that measures and prints (never a test).  Usage::

    python benchmarks/bench_contracts.py                    # every part, 50 x 6 seeds 0-9
    python benchmarks/bench_contracts.py --skip-faults --skip-tiny
    python benchmarks/bench_contracts.py --large            # also 200 x 10, 3 seeds
    python benchmarks/bench_contracts.py --variants paper,swap,all --skip-faults --skip-tiny
    python benchmarks/bench_contracts.py --skip-quality --skip-faults --skip-tiny --neighbourhoods 10
    python benchmarks/bench_contracts.py --variants paper,pair --mapas 1 --modes otnorm --per-field \
        --optima optima.json --skip-faults --skip-tiny   # each field's gap; proven optima cached in the file

Variants: ``paper`` (the paper's clearing and single-task contracts),
``combinatorial`` (OpTrader winner determination over bundle bids),
``bundle`` (RoboTraders also sell adjacent pairs), ``combinatorial+bundle``,
``swap`` (RoboTraders also exchange one task each with a bidder), ``pair`` (two
RoboTraders re-split both their routes: :mod:`marsmarket.market.pairs`), ``all``
(bundles, swaps and pairs) and ``combinatorial+all`` (every contract on), ``whistling`` and
``combinatorial+bundle+whistling`` (``--pricing whistling``: bids and reserves priced by the
schedulers' WHISTLING search).  Quality is the gap of OTnorm and OTafter to the
exact solver's proven optimum (``marsmarket.solvers.solve_exact``; a seed it does not
prove is reported and left out).  Time is the time to quiescence: every
variant of a seed runs back to back, ``--repeat`` times, and the least CPU
time of each is kept (the machine may be shared); the ratio is the median
over seeds of variant / paper on the same seed (the median wall time is
printed too).
Faults: seeded runs under 30 % loss + 30 % duplication + reordering with
the invariant monitor (every task held once, bundles, swaps and pairs all or
nothing, every contract lowering the real cost by more than epsilon).  Tiny:
the share of runs that reach the brute-force optimum.  Neighbourhoods: at
the paper's OTnorm MAPA 1 outcome, the best gain of any single move, swap,
3-chain and 3-cycle of single moves (insertion priced, splice removal): what
swaps and K-swaps could still find there.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from collections import Counter

import numpy as np

from marsmarket.bus.sim import Faults
from marsmarket.gap import relative_gap
from marsmarket.market import MarketConfig, MarketSession, run_market
from marsmarket.scenarios import mars
from marsmarket.verify.brute import brute_force
from marsmarket.verify.invariants import MarketInvariants

VARIANTS = {
    "paper": MarketConfig(),
    "combinatorial": MarketConfig(clearing="combinatorial"),
    "bundle": MarketConfig(contracts="bundle"),
    "combinatorial+bundle": MarketConfig(clearing="combinatorial", contracts="bundle"),
    "swap": MarketConfig(contracts="swap"),
    "pair": MarketConfig(contracts="pair"),
    "all": MarketConfig(contracts="all"),
    "combinatorial+all": MarketConfig(clearing="combinatorial", contracts="all"),
    "whistling": MarketConfig(pricing="whistling"),
    "combinatorial+bundle+whistling": MarketConfig(clearing="combinatorial", contracts="bundle", pricing="whistling"),
}
MODES = ("otnorm", "otafter")


#: ``--optima FILE``: proven optima cached as ``{"ROCKSxROVERS/SEED": cost}`` (a field not proven is not written).
OPTIMA: dict[str, float] = {}
OPTIMA_FILE: str | None = None


def _optimum(rocks: int, rovers: int, seed: int, limit: float) -> float | None:
    from marsmarket.solvers import solve_exact

    key = f"{rocks}x{rovers}/{seed}"
    if key in OPTIMA:
        return OPTIMA[key]
    res = solve_exact(mars(seed, rocks=rocks, rovers=rovers), objective="minsum", time_limit=limit)
    if res.status != "optimal" or res.objective is None:
        return None
    OPTIMA[key] = float(res.objective)
    if OPTIMA_FILE is not None:
        with open(OPTIMA_FILE, "w", encoding="utf-8") as f:
            json.dump(OPTIMA, f, indent=1, sort_keys=True)
    return OPTIMA[key]


def _quality(
    rocks: int,
    rovers: int,
    seeds: int,
    limit: float,
    modes: tuple[str, ...] = MODES,
    repeat: int = 3,
    mapas: tuple[int, ...] = (1, 3, 6),
    per_field: bool = False,
) -> None:
    print(f"== Quality and time, {rocks} x {rovers}, seeds 0-{seeds - 1} (gap to the proven optimum)")
    optima = {}
    for s in range(seeds):
        t0 = time.perf_counter()
        opt = _optimum(rocks, rovers, s, limit)
        print(f"  seed {s}: optimum {opt} ({time.perf_counter() - t0:.1f} s)", flush=True)
        if opt is not None:
            optima[s] = opt
    for mapa in mapas:
        for mode in modes:
            gaps: dict[str, list[float]] = {name: [] for name in VARIANTS}
            cpu: dict[str, list[float]] = {name: [] for name in VARIANTS}
            wall: dict[str, list[float]] = {name: [] for name in VARIANTS}
            for s, opt in optima.items():
                p = mars(s, rocks=rocks, rovers=rovers)
                best = {name: (math.inf, math.inf) for name in VARIANTS}
                costs: dict[str, float] = {}
                for _ in range(repeat):  # back to back, so a busy moment hits every variant alike
                    for name, cfg in VARIANTS.items():
                        c0 = time.process_time()
                        res = run_market(p, mode, mapa, seed=s, config=cfg)
                        best[name] = min(best[name], (time.process_time() - c0, res.wall_time))
                        costs[name] = res.cost()  # the same in every repeat (same seed, same plan)
                for name in VARIANTS:
                    gaps[name].append(relative_gap(costs[name], opt) or 0.0)
                    cpu[name].append(best[name][0])
                    wall[name].append(best[name][1])
            print(f"  MAPA {mapa} {mode}", flush=True)
            for name in VARIANTS:
                ratio = statistics.median(c / b for c, b in zip(cpu[name], cpu["paper"], strict=True))
                print(
                    f"    {name:<31} gap {100 * statistics.fmean(gaps[name]):5.2f}% "
                    f"(max {100 * max(gaps[name]):5.2f}%) "
                    f"CPU {1000 * statistics.median(cpu[name]):6.0f} ms ({ratio:4.1f}x paper), wall "
                    f"{1000 * statistics.median(wall[name]):6.0f} ms",
                    flush=True,
                )
                if per_field:
                    cells = " ".join(f"{s}:{100 * g:.3f}%" for s, g in zip(optima, gaps[name], strict=True))
                    near = sum(g <= 1e-4 for g in gaps[name])
                    print(f"      per field {cells}; within 0.01% of the optimum on {near}/{len(optima)}", flush=True)


def _timing(seeds: int, repeats: int) -> None:
    print(f"== Wall time to quiescence, 50 x 6 OTnorm, seeds 0-{seeds - 1} x {repeats}, the variants interleaved "
          "(so a load change hits all alike): median, and its ratio to the paper's rules'")  # fmt: skip
    for mapa in (1, 3, 6):
        times: dict[str, list[float]] = {name: [] for name in VARIANTS}
        for _ in range(repeats):
            for s in range(seeds):
                p = mars(s)
                for name, cfg in VARIANTS.items():
                    t0 = time.perf_counter()
                    run_market(p, "otnorm", mapa, seed=s, config=cfg)
                    times[name].append(time.perf_counter() - t0)
        base = statistics.median(times["paper"])
        cells = [
            f"{n} {1000 * statistics.median(t):.0f} ms ({statistics.median(t) / base:.2f}x)" for n, t in times.items()
        ]
        print(f"  MAPA {mapa}: " + ", ".join(cells), flush=True)


def _faults(runs: int, rocks: int, rovers: int) -> None:
    print(f"== Faults: {runs} seeded runs per variant, {rocks} x {rovers}, OTnorm MAPA 1/3/6 in turn, "
          "30% loss + 30% duplication + reordering, invariant monitor on every message")  # fmt: skip
    for name, cfg in VARIANTS.items():
        bad, stuck, stats = 0, 0, Counter[str]()
        t0 = time.perf_counter()
        for s in range(runs):
            mon = MarketInvariants()
            faults = Faults(loss=0.3, duplicate=0.3, reorder=True, seed=s)
            p = mars(s, rocks=rocks, rovers=rovers)
            res = MarketSession(p, "otnorm", (1, 3, 6)[s % 3], s, config=cfg, faults=faults, monitor=mon).run()
            bad += bool(mon.violations)
            stuck += not res.quiescent
            stats.update(mon.stats)
            stats["rejected"] += res.rejected
        print(
            f"  {name:<31} runs with a violation {bad}/{runs}, not quiescent {stuck}; trades {stats['trades']} "
            f"(bundles {stats['bundle_trades']}, swaps {stats['swap_trades']}, pairs {stats['pair_trades']}), "
            f"bundle awards taken {stats['bundle_takes']}, swaps taken {stats['swap_takes']}, pairs taken "
            f"{stats['pair_takes']}, return awards taken {stats['swap_returns']}, "
            f"refused {stats['rejected']}, trades not lowering the real cost {stats['trades_not_lowering_travel']} "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )


def _tiny(runs: int) -> None:
    print(f"== Optimum reached on tiny fields ({runs} seeds each, 6 rocks, 2-3 rovers, OTnorm; brute force)")
    optima = {}
    for s in range(runs):
        p = mars(s, rocks=6, rovers=2 + s % 2)
        optima[s] = (p, brute_force(p)[0])
    for mapa in (1, 3):
        line = []
        for name, cfg in VARIANTS.items():
            hit = sum(
                run_market(p, "otnorm", mapa, seed=s, config=cfg).cost() <= best + 1e-6 * max(1.0, best)
                for s, (p, best) in optima.items()
            )
            line.append(f"{name} {100 * hit / runs:.0f}%")
        print(f"  MAPA {mapa}: " + ", ".join(line), flush=True)


def _segment_moves(seeds: int, longest: int) -> None:
    print(
        f"== Why bundles do not move MAPA 1: the best gain (s) of moving any segment of 2-{longest} tasks of a route, "
        "either way round, into any gap of another rover's route, at the paper's OTnorm MAPA 1 outcome"
    )
    for s in range(seeds):
        p = mars(s)
        res = run_market(p, "otnorm", 1, seed=s)
        routes = {p.rover_index[k]: [p.task_index[t] for t in seq] for k, seq in res.plan.routes.items()}
        best: dict[int, float] = {}
        for ka, ra in routes.items():
            ca = p.route_cost(ka, ra)
            for n in range(2, longest + 1):
                for i in range(len(ra) - n + 1):
                    seg, saving = ra[i : i + n], ca - p.route_cost(ka, ra[:i] + ra[i + n :])
                    for kb, rb in routes.items():
                        if kb == ka:
                            continue
                        cb = p.route_cost(kb, rb)
                        for g in range(len(rb) + 1):
                            for sg in (seg, seg[::-1]):
                                gain = saving - (p.route_cost(kb, rb[:g] + sg + rb[g:]) - cb)
                                best[n] = max(best.get(n, -math.inf), gain)
        print(f"  seed {s}: " + ", ".join(f"{n}: {g:+.2f}" for n, g in sorted(best.items())), flush=True)


def _neighbourhoods(seeds: int, variant: str = "paper", mapa: int = 1) -> None:
    from marsmarket.insertion import insertion_costs

    print(
        f"== What swaps and K-swaps could still find at the {variant} OTnorm MAPA {mapa} outcome, 50 x 6: the best "
        "gain (s) of a single move, a swap, a 3-chain (a->b->c) and a 3-cycle of single moves (insertion priced)"
    )
    for s in range(seeds):
        p = mars(s)
        res = run_market(p, "otnorm", mapa, seed=s, config=VARIANTS[variant])
        routes = {p.rover_index[k]: [p.task_index[t] for t in seq] for k, seq in res.plan.routes.items()}
        everything = np.arange(p.n_tasks)
        ins, rem, ex = {}, {}, {}
        for k, r in routes.items():
            cost, _ = insertion_costs(p, k, r, everything)
            ins[k] = np.where(p.capable[k] & ~np.isin(everything, r), cost, np.inf)
            for i, t in enumerate(r):
                rest = r[:i] + r[i + 1 :]
                rem[k, t] = p.route_cost(k, r) - p.route_cost(k, rest)
                cost, _ = insertion_costs(p, k, rest, everything)
                ex[k, t] = np.where(p.capable[k] & ~np.isin(everything, r), cost, np.inf) - rem[k, t]
        owner = {t: k for k, r in routes.items() for t in r}
        move = max((rem[a, t] - ins[b][t] for t, a in owner.items() for b in routes if b != a), default=-math.inf)
        swap = chain = cycle = -math.inf
        for t, a in owner.items():
            for u, b in owner.items():
                if b == a:
                    continue
                swap = max(swap, -(ex[a, t][u] + ex[b, u][t]))
                for c in routes:
                    if c not in (a, b):
                        chain = max(chain, rem[a, t] - ex[b, u][t] - ins[c][u])
                        cycle = max([cycle, *(-(ex[a, t][w] + ex[b, u][t] + ex[c, w][u]) for w in routes[c])])
        print(f"  seed {s}: move {move:+.2f}, swap {swap:+.2f}, 3-chain {chain:+.2f}, 3-cycle {cycle:+.2f}", flush=True)


def _gap_split(seeds: int, limit: float) -> None:
    from marsmarket.problem import Problem
    from marsmarket.solvers import solve_exact

    print("== The paper's OTnorm MAPA 1 gap, 50 x 6, split: sequencing (each market route against its own proven "
          "optimal order) and assignment (the rest, to the proven optimum)")  # fmt: skip
    for s in range(seeds):
        p = mars(s)
        res = run_market(p, "otnorm", 1, seed=s)
        opt = _optimum(50, 6, s, limit)
        if opt is None:
            print(f"  seed {s}: optimum not proven", flush=True)
            continue
        ordered = 0.0
        for rover, route in res.plan.routes.items():
            if route:
                one = Problem((p.rovers[p.rover_index[rover]],), tuple(p.tasks[p.task_index[t]] for t in route))
                ordered += float(solve_exact(one, objective="minsum", time_limit=limit).objective or math.nan)
        gap, seq = (res.cost() - opt) / opt, (res.cost() - ordered) / opt
        print(f"  seed {s}: gap {100 * gap:.2f}% = sequencing {100 * seq:.2f}% + assignment {100 * (gap - seq):.2f}%",
              flush=True)  # fmt: skip


def main() -> None:
    """Parse the options and run the parts."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each variant per seed (least CPU kept)")
    ap.add_argument("--exact-seconds", type=float, default=300.0)
    ap.add_argument("--optima", default=None, help="JSON file caching the proven optima (read, then extended)")
    ap.add_argument("--fault-runs", type=int, default=100)
    ap.add_argument("--tiny-runs", type=int, default=100)
    ap.add_argument("--mapas", default="1,3,6", help="quality: the MAPAs, comma separated (default 1,3,6)")
    ap.add_argument("--modes", default=",".join(MODES), help=f"quality: the modes (default {','.join(MODES)})")
    ap.add_argument("--per-field", action="store_true", help="quality: also each field's gap and the fields at 0.01%%")
    ap.add_argument("--large", action="store_true", help="also 200 x 10 on 3 seeds (OTnorm only)")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--skip-faults", action="store_true")
    ap.add_argument("--skip-tiny", action="store_true")
    ap.add_argument("--segments", type=int, default=0, help="also the segment-move diagnosis on this many seeds")
    ap.add_argument("--neighbourhoods", type=int, default=0, help="also the swap / K-swap diagnosis on this many seeds")
    ap.add_argument(
        "--timing", type=int, default=0, help="also the interleaved wall-time comparison, this many repeats"
    )
    ap.add_argument("--split", type=int, default=0, help="also the MAPA 1 gap split (sequencing, assignment)")
    ap.add_argument("--at", default="paper:1", help="the variant and MAPA the diagnosis looks at (paper:1)")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated variants (paper first)")
    a = ap.parse_args()
    if a.optima:
        global OPTIMA_FILE
        OPTIMA_FILE = a.optima
        try:
            with open(a.optima, encoding="utf-8") as f:
                OPTIMA.update(json.load(f))
        except FileNotFoundError:
            pass
    chosen = a.variants.split(",")
    if chosen[0] != "paper" or not set(chosen) <= set(VARIANTS):
        ap.error(f"--variants: paper first, then any of {', '.join(VARIANTS)}")
    for name in [v for v in VARIANTS if v not in chosen]:
        del VARIANTS[name]
    mapas = tuple(int(x) for x in a.mapas.split(","))
    if not a.skip_quality:
        modes = tuple(a.modes.split(","))
        _quality(50, 6, a.seeds, a.exact_seconds, modes, a.repeat, mapas, a.per_field)
    if a.large:
        _quality(200, 10, 3, a.exact_seconds, ("otnorm",), a.repeat, mapas, a.per_field)
    if not a.skip_faults:
        _faults(a.fault_runs, 20, 4)
    if not a.skip_tiny:
        _tiny(a.tiny_runs)
    if a.segments:
        _segment_moves(a.segments, 8)
    if a.split:
        _gap_split(a.split, a.exact_seconds)
    if a.timing:
        _timing(a.seeds, a.timing)
    if a.neighbourhoods:
        variant, mapa = a.at.split(":")
        _neighbourhoods(a.neighbourhoods, variant, int(mapa))


if __name__ == "__main__":
    main()
