"""Benchmark at scale: the market's wall time and memory, peers at the same budget, the exact bound.

A script that measures and prints (never a test).  Usage::

    python benchmarks/bench_scale.py                          # everything, default sizes
    python benchmarks/bench_scale.py --sizes 50x6,200x10 --seeds 3
    python benchmarks/bench_scale.py --sections market        # wall time, CPU, peak RSS, growth exponent
    python benchmarks/bench_scale.py --sections market --contracts pair,single   # the pair market, then the default
    python benchmarks/bench_scale.py --sections table --sizes 500x20
    python benchmarks/bench_scale.py --sections trace --trace-size 500x20 --trace-seconds 300

Sections:

* ``market``: OTnorm, MAPA 1, WHISTLING, run to quiescence in a fresh
  subprocess per (size, seed), so the peak RSS (``ru_maxrss`` of that child)
  is the market's own; wall time is the child's ``run_market`` time.  The
  growth exponent is the least-squares slope of log(wall) on log(rocks).
* ``table``: per instance (seed 0 of each size) the same wall budget for
  every method -- by default the market's own wall time on it (``--budget``
  overrides): the market, PyVRP, OR-Tools routing (both with model building
  inside the budget), SSI (deterministic, its own time), and the exact solver
  (``--exact-seconds``, default 60 s) for the optimum or its best bound
  (never below the spanning-forest bound).  Gaps are to the optimum when
  proven, else to the best bound.
* ``trace``: the exact solver (warm start included) at one size with a long
  budget, printing the bound and the best plan after every LP round and MIP
  run, with the gap.

The machine's load changes wall times; read ratios and repeat.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import statistics
import subprocess
import sys
import time

from marsmarket.scenarios import mars

_SIZES = "50x6,200x10,500x20,1000x50"


def _sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for item in text.split(","):
        rocks, _, rovers = item.strip().partition("x")
        out.append((int(rocks), int(rovers)))
    return out


# ----------------------------------------------------------------- child side
def _child(rocks: int, rovers: int, seed: int, contracts: str) -> None:
    from marsmarket.market import MarketConfig, run_market

    problem = mars(seed, rocks=rocks, rovers=rovers)
    t0 = time.perf_counter()
    res = run_market(problem, "otnorm", 1, seed=seed, config=MarketConfig(contracts=contracts))
    wall = time.perf_counter() - t0
    print(json.dumps({"wall": wall, "cost": res.cost(), "auctions": res.auctions, "quiescent": res.quiescent}))


def _run_child(
    rocks: int, rovers: int, seed: int, timeout: float, contracts: str = "single"
) -> dict[str, float] | None:
    """Run one market in a subprocess; its result plus its peak RSS (MB) and CPU time (s, user + sys, the whole
    child: start-up included), or None on timeout."""
    cmd = [sys.executable, __file__, "--child", f"{rocks}x{rovers}", str(seed), contracts]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            proc.kill()
            os.wait4(proc.pid, 0)
            return None
        time.sleep(0.05)
    out = proc.stdout.read() if proc.stdout else ""
    if status != 0 or not out.strip():
        raise RuntimeError(f"market child {rocks}x{rovers} seed {seed} failed (status {status})")
    row = json.loads(out.strip().splitlines()[-1])
    row["rss_mb"] = usage.ru_maxrss / 1024.0  # kilobytes on Linux
    row["cpu"] = usage.ru_utime + usage.ru_stime
    return row


# ------------------------------------------------------------------- sections
def _market(
    sizes: list[tuple[int, int]], seeds: int, timeout: float, contracts: str = "single"
) -> dict[tuple[int, int], list[dict]]:
    print(f"== Market to quiescence (OTnorm, MAPA 1, WHISTLING, --contracts {contracts}; {seeds} seed(s), "
          "one subprocess each)")  # fmt: skip
    print(f"  {'size':>9} {'wall s (median)':>16} {'CPU s':>8} {'peak RSS MB':>12} {'auctions':>9} {'cost':>10}")
    results: dict[tuple[int, int], list[dict]] = {}
    for rocks, rovers in sizes:
        rows = []
        for seed in range(seeds):
            row = _run_child(rocks, rovers, seed, timeout, contracts)
            if row is None:
                print(f"  {rocks}x{rovers} seed {seed}: no quiescence within {timeout:g} s (killed)")
                continue
            rows.append(row)
        results[(rocks, rovers)] = rows
        if rows:
            walls = [r["wall"] for r in rows]
            print(
                f"  {f'{rocks}x{rovers}':>9} {statistics.median(walls):>10.2f} "
                f"({min(walls):.2f}-{max(walls):.2f}) {statistics.median(r['cpu'] for r in rows):>8.2f} "
                f"{max(r['rss_mb'] for r in rows):>12.0f} "
                f"{statistics.median(r['auctions'] for r in rows):>9.0f} "
                f"{statistics.median(r['cost'] for r in rows):>10.1f}"
            )
    points = [
        (math.log(n), math.log(statistics.median(r["wall"] for r in rows))) for (n, _), rows in results.items() if rows
    ]
    if len(points) >= 2:
        mx = statistics.fmean(p[0] for p in points)
        my = statistics.fmean(p[1] for p in points)
        slope = sum((x - mx) * (y - my) for x, y in points) / sum((x - mx) ** 2 for x, _ in points)
        print(f"  growth exponent of wall time in rocks (least squares, log-log): {slope:.2f}")
    return results


def _table(
    sizes: list[tuple[int, int]],
    market: dict[tuple[int, int], list[dict]],
    budget: float | None,
    exact_seconds: float,
    timeout: float,
) -> None:
    from marsmarket.solvers import forest_bound, pyvrp_available, solve_exact, solve_pyvrp, solve_routing, solve_ssi

    print("== Same wall budget per instance (seed 0): cost, gap to the optimum or best bound, time")
    for rocks, rovers in sizes:
        problem = mars(0, rocks=rocks, rovers=rovers)
        done = market.get((rocks, rovers))
        mk = done[0] if done else _run_child(rocks, rovers, 0, timeout)
        b = budget if budget is not None else max(0.1, mk["wall"] if mk else 10.0)
        entries: list[tuple[str, float, float]] = []
        if mk:
            entries.append(("market-otnorm", mk["cost"], mk["wall"]))
        if pyvrp_available():
            r = solve_pyvrp(problem, time_limit=b, seed=0)
            entries.append(("pyvrp", r.cost, r.runtime))
        r = solve_routing(problem, time_limit=b)
        entries.append(("routing", r.cost, r.runtime))
        r = solve_ssi(problem)
        entries.append(("ssi", r.cost, r.runtime))
        ex = solve_exact(problem, time_limit=exact_seconds)
        bound = max(
            float(ex.bound) if ex.bound is not None and math.isfinite(ex.bound) else -math.inf, forest_bound(problem)
        )
        ref = float(ex.objective) if ex.status == "optimal" and ex.objective is not None else bound
        label = "optimum" if ex.status == "optimal" else "best bound"
        if ex.objective is not None:
            entries.append((f"exact ({ex.status})", float(ex.objective), ex.runtime))
        print(f"  {rocks}x{rovers}: budget {b:.1f} s; {label} {ref:.2f} (exact {exact_seconds:g} s)")
        for name, cost, t in entries:
            print(f"    {name:<18} {cost:>10.2f} {100 * (cost / ref - 1):>7.2f}% {t:>8.1f} s")


class _Progress(logging.Handler):
    def __init__(self, t0: float) -> None:
        super().__init__(logging.DEBUG)
        self.t0 = t0

    def emit(self, record: logging.LogRecord) -> None:
        bound = getattr(record, "highs_bound", None)
        best = getattr(record, "highs_best", None)
        if bound is None or best is None:
            return
        gap = (best - bound) / best if math.isfinite(best) and math.isfinite(bound) and best else math.nan
        kind = "MIP" if "MIP" in record.msg else "LP"
        print(
            f"    {time.perf_counter() - self.t0:7.1f} s  {kind:<3} bound {bound:10.2f}  best {best:10.2f}  "
            f"gap {100 * gap:6.3f}%",
            flush=True,
        )


def _trace(size: tuple[int, int], seconds: float) -> None:
    from marsmarket.solvers import solve_exact

    rocks, rovers = size
    print(f"== Exact solver at {rocks}x{rovers}, seed 0, {seconds:g} s (warm start included)")
    log = logging.getLogger("marsmarket")
    t0 = time.perf_counter()
    handler = _Progress(t0)
    log.addHandler(handler)
    old = log.level
    log.setLevel(logging.DEBUG)
    try:
        res = solve_exact(mars(0, rocks=rocks, rovers=rovers), time_limit=seconds)
    finally:
        log.removeHandler(handler)
        log.setLevel(old)
    print(
        f"  result: {res.status}, {res.objective:.2f}, bound {res.bound:.2f}, "
        f"gap {100 * (res.gap or 0):.3f}% in {res.runtime:.1f} s"
    )


def main() -> None:
    """Parse options and run the selected sections."""
    if len(sys.argv) == 5 and sys.argv[1] == "--child":
        rocks, rovers = _sizes(sys.argv[2])[0]
        _child(rocks, rovers, int(sys.argv[3]), sys.argv[4])
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default=_SIZES, help=f"rocks x rovers, comma separated (default {_SIZES})")
    ap.add_argument("--sections", default="market,table,trace", help="market, table, trace (default all)")
    ap.add_argument("--contracts", default="single", help="market: the contracts, comma separated runs (single,pair)")
    ap.add_argument("--seeds", type=int, default=1, help="market seeds per size (default 1)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds before a market run is killed")
    ap.add_argument("--budget", type=float, default=None, help="table: seconds per method (default: market's)")
    ap.add_argument("--exact-seconds", type=float, default=60.0, help="table: exact solver's limit (default 60)")
    ap.add_argument("--trace-size", default="500x20")
    ap.add_argument("--trace-seconds", type=float, default=300.0)
    args = ap.parse_args()
    sizes = _sizes(args.sizes)
    sections = {s.strip() for s in args.sections.split(",")}
    market: dict[tuple[int, int], list[dict]] = {}
    if "market" in sections:
        for contracts in args.contracts.split(","):  # the first kind is the one the table compares
            done = _market(sizes, args.seeds, args.timeout, contracts)
            market = market or done
    if "table" in sections:
        _table(sizes, market, args.budget, args.exact_seconds, args.timeout)
    if "trace" in sections:
        _trace(_sizes(args.trace_size)[0], args.trace_seconds)


if __name__ == "__main__":
    main()
