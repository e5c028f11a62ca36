"""Benchmark the constrained solvers on Solomon's VRPTW instances (issues 27, 28): proofs, bounds, peer gaps, auctions.

A script, not a test: it measures and prints.  Run from the repository root:

    python benchmarks/bench_vrptw.py              # everything (about 40 min on 2 shared cores), auctions last
    python benchmarks/bench_vrptw.py --quick      # 25-customer proofs only, 60 s limit
    python benchmarks/bench_vrptw.py --quick --objective makespan   # the same instances, makespan
    python benchmarks/bench_vrptw.py --auctions   # SSI, TeSSI, TeSSIduo on every instance (seconds)
    python benchmarks/bench_vrptw.py --auctions --fleet 5   # the same with the first 5 vehicles only

The auctions table (:func:`auctions`) gives, per instance and method, the
allocation rate, the travel (DIMACS) and makespan of the plan (of the
allocated tasks when some are left), the gap of the travel to the published
optimum when every task is allocated by the whole fleet, and wall and CPU
seconds.  Methods: ``ssi`` (min-sum bids, the instance's objective),
``ssi-makespan`` (SSI bidding the rover's end time after the insertion, the
MiniMax rule: what TeSSI would be if it bid the new makespan rather than its
increase), ``tessi`` and ``tessiduo`` (:mod:`marsmarket.solvers.tessi`,
``alpha`` 1: the paper's ``a = 0.5``).

Instances (tests/data/vrptw/, sources in its README): Solomon's C101 and
RC208 (100 customers), and sixteen 25-customer instances of the six families
(``solomon25/``: C101 C102 C105 R101 R102 R105 RC101 RC102 RC105 with tight
windows, C201 C202 R201 R202 RC201 RC202 RC208 with wide ones), the depot and
the first 25 customers of the 100-customer files, as the literature defines
them (SINTEF's 25-customer page).  Read with the DIMACS distance convention
(``metric="dimacs"``: distances truncated to one decimal, the convention of
the published optima); every vehicle of the file is a rover (25), returning
to the depot by its due date.  The plans' minsum counts service times; the
literature's cost is travel only, so travel = minsum - sum of service times
is what is printed beside it.

Published optima (:data:`PUBLISHED`, travel, DIMACS convention): RC208 (100
customers) 776.1, the optimum in PyVRP's ``tests/data/RC208.sol``; C101 (100
customers) 827.3, the optimum in the ``vrplib`` package's ``tests/data/C101.sol``
(both copied in ``tests/data/vrptw/``, sources in its README); the
25-customer optima as tabulated in ``instances/solomon/bkv.csv`` of
https://github.com/mrpritt/attention-learn-to-route at commit
1a395dcf19d063b9acfb38d4676658ba3ecb0cc6 (rows ``<NAME>.25``, source kind
``optimal``), transcribed there from Solomon's own pages (``c1c2solu.htm``,
``r1r2solu.htm``, ``rc12solu.htm``); the C1, R1 and RC1 values agree with
``src/vrptwfl/metaheuristic/data/OptimalSolutions.java`` of
https://github.com/christianmaxmike/ALNS-VRPTW-FL (commit
05be6db73ea17514b77b278a7b335c3628f2b666).  Under ``makespan`` there is no
published value; the table gives the bound and gap only.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from marsmarket.formats.solomon import load_solomon
from marsmarket.formats.vrplib import load_vrplib
from marsmarket.gap import relative_gap
from marsmarket.problem import Problem
from marsmarket.solvers import pyvrp_available, solve, solve_exact, solve_pyvrp, solve_routing
from marsmarket.timing import routes_objective

__all__ = ["main"]

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "vrptw"

#: Published travel optima (DIMACS convention) this script compares with; sources in the module docstring.
PUBLISHED = {
    "C101": 827.3, "RC208": 776.1,
    "C101.25": 191.3, "C102.25": 190.3, "C105.25": 191.3, "R101.25": 617.1, "R102.25": 547.1,
    "R105.25": 530.5, "RC101.25": 461.1, "RC102.25": 351.8, "RC105.25": 411.3,
    "C201.25": 214.7, "C202.25": 214.7, "R201.25": 463.3, "R202.25": 410.5, "RC201.25": 360.2,
    "RC202.25": 338.0, "RC208.25": 269.1,
}  # fmt: skip

#: The 25-customer instances, tight windows (C1, R1, RC1) first, then wide (C2, R2, RC2).
SMALL = ("C101", "C102", "C105", "R101", "R102", "R105", "RC101", "RC102", "RC105",
         "C201", "C202", "R201", "R202", "RC201", "RC202", "RC208")  # fmt: skip


def instances() -> dict[str, Problem]:
    """C101 and RC208 (100 customers) under the DIMACS convention."""
    return {
        "C101": load_solomon(DATA / "C101.txt", metric="dimacs"),
        "RC208": load_vrplib(DATA / "RC208.vrp", metric="dimacs"),
    }


def small(names: tuple[str, ...] = SMALL) -> dict[str, Problem]:
    """The 25-customer instances (``solomon25/<NAME>.25.txt``) under the DIMACS convention."""
    out = {}
    for name in names:
        p = load_solomon(DATA / "solomon25" / f"{name}.25.txt", metric="dimacs")
        out[f"{name}.25"] = dataclasses.replace(p, name=f"{name}.25")
    return out


def _travel(problem: Problem, minsum: float | None) -> float | None:
    return None if minsum is None else minsum - float(problem.durations.sum())


def _fmt(x: float | None, spec: str = ".1f") -> str:
    return "-" if x is None else format(x, spec)


def proofs(problems: dict[str, Problem], time_limit: float, objective: str = "minsum") -> None:
    """Time to proof (or the gap at the limit) of each 25-customer instance, against the published optimum."""
    print(f"\n25 customers, exact (HiGHS), {objective}, limit {time_limit:g} s")
    if objective == "minsum":
        print("| instance | status | travel | bound (travel) | gap (minsum) | time s | published | equal |")
    else:
        print(f"| instance | status | {objective} | bound | gap | time s | published | equal |")
    print("|---|---|---|---|---|---|---|---|")
    for p in problems.values():
        res = solve_exact(p, time_limit=time_limit, objective=objective)
        if objective == "minsum":
            value, bound = _travel(p, res.objective), _travel(p, res.bound)
            published = PUBLISHED.get(p.name)
        else:
            value, bound, published = res.objective, res.bound, None
        gap = "-" if res.gap is None else f"{100 * res.gap:.2f}%"
        equal = "-" if published is None or value is None else ("yes" if abs(value - published) < 0.05 else "no")
        print(
            f"| {p.name} | {res.status} | {_fmt(value)} | {_fmt(bound)} | {gap} | {res.runtime:.1f} "
            f"| {'-' if published is None else published} | {equal} |",
            flush=True,
        )


def rc208(mip_limit: float, peer_limits: tuple[float, ...]) -> None:
    """RC208 (100 customers): PyVRP and OR-Tools at each limit, the MIP's best bound; gaps to 776.1."""
    p = instances()["RC208"]
    opt = PUBLISHED["RC208"]
    print("\nRC208 (100 customers, 25 rovers), travel under DIMACS; gap to the optimum 776.1")
    print("| method | limit s | travel | gap to 776.1 | time s |")
    print("|---|---|---|---|---|")
    for limit in peer_limits:
        runs = [("OR-Tools", lambda lim=limit: solve_routing(p, time_limit=lim))]
        if pyvrp_available():
            runs.insert(0, ("PyVRP", lambda lim=limit: solve_pyvrp(p, time_limit=lim, seed=0)))
        for label, run in runs:
            t0 = time.perf_counter()
            try:
                res = run()
                travel = _travel(p, res.objective)
            except RuntimeError as exc:  # no feasible plan within the limit
                print(f"| {label} | {limit:g} | no plan ({exc}) | - | {time.perf_counter() - t0:.1f} |", flush=True)
                continue
            gap = relative_gap(travel, opt)
            print(f"| {label} | {limit:g} | {_fmt(travel)} | {100 * (gap or 0):.2f}% | {res.runtime:.1f} |", flush=True)
    res = solve_exact(p, time_limit=mip_limit)
    bound = _travel(p, res.bound)
    gap = None if bound is None else (opt - bound) / opt
    print(
        f"| MIP (HiGHS) bound | {mip_limit:g} | plan {_fmt(_travel(p, res.objective))}, bound {_fmt(bound)} "
        f"| bound {_fmt(None if gap is None else 100 * gap, '.2f')}% below | {res.runtime:.1f} |",
        flush=True,
    )


#: The auctions of :func:`auctions`: label -> (``solve`` method, objective the bids follow; ``None``: the instance's).
AUCTIONS = {
    "ssi": ("ssi", None),
    "ssi-makespan": ("ssi", "makespan"),
    "tessi": ("tessi", None),
    "tessiduo": ("tessiduo", None),
}


def auctions(problems: dict[str, Problem], fleet: int | None = None) -> None:
    """Allocation rate, travel, makespan, wall and CPU of each auction on each instance (``fleet``: first rovers)."""
    print(f"\nAuctions, {'every vehicle of the file' if fleet is None else f'the first {fleet} vehicles'}")
    print("| instance | method | allocated | travel | gap to published | makespan | wall ms | CPU ms |")
    print("|---|---|---|---|---|---|---|---|")
    for p in problems.values():
        if fleet is not None:
            p = dataclasses.replace(p, rovers=p.rovers[:fleet])
        timed = dataclasses.replace(p, objective="makespan")
        for label, (method, objective) in AUCTIONS.items():
            w0, c0 = time.perf_counter(), time.process_time()
            res = solve(p, method, objective)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            routes = [] if res.plan is None else res.plan.to_indices(p)
            done = sum(len(r) for r in routes)
            travel = sum(p.route_travel(k, r) for k, r in enumerate(routes))
            makespan = routes_objective(timed, routes) if routes else None
            published = PUBLISHED.get(p.name) if fleet is None and done == p.n_tasks else None
            gap = "-" if published is None else f"{100 * (relative_gap(travel, published) or 0.0):.1f}%"
            print(
                f"| {p.name} | {label} | {done}/{p.n_tasks} ({100 * done / max(1, p.n_tasks):.0f}%) | {travel:.1f} "
                f"| {gap} | {_fmt(makespan)} | {1000 * wall:.1f} | {1000 * cpu:.1f} |",
                flush=True,
            )


def market_rc208() -> None:
    """RC208: the market's travel (DIMACS) and allocation; it plans on unrounded distances (a plan feasible there
    is feasible under DIMACS, whose legs are never longer), judged under DIMACS."""
    from marsmarket.market import run_market
    from marsmarket.timing import route_violations

    judge = instances()["RC208"]
    plan_on = load_vrplib(DATA / "RC208.vrp", metric="euclidean")
    print("\nRC208, the market (OTnorm, planned on unrounded distances, travel under DIMACS; optimum 776.1)")
    print("| MAPA | allocated | travel | gap to 776.1 | feasible (DIMACS) | CPU s |")
    print("|---|---|---|---|---|---|")
    for mapa in (1, 3):
        t0 = time.process_time()
        res = run_market(plan_on, "otnorm", mapa, seed=0)
        cpu = time.process_time() - t0
        routes = res.plan.to_indices(judge)
        travel = sum(judge.route_distance(k, r) for k, r in enumerate(routes))
        ok = all(not route_violations(judge, k, r) for k, r in enumerate(routes))
        gap = relative_gap(travel, PUBLISHED["RC208"])
        print(
            f"| {mapa} | {res.allocated}/{judge.n_tasks} | {travel:.1f} | {100 * (gap or 0):.2f}% | {ok} | {cpu:.1f} |"
        )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print Markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="25-customer proofs only, 60 s limit")
    ap.add_argument("--proof-limit", type=float, default=300.0, help="seconds per 25-customer proof")
    ap.add_argument("--mip-limit", type=float, default=300.0, help="seconds of the MIP on RC208")
    ap.add_argument("--objective", choices=("minsum", "makespan"), default="minsum", help="of the 25-customer proofs")
    ap.add_argument("--only", nargs="+", choices=SMALL, help="these 25-customer instances only")
    ap.add_argument(
        "--auctions", action="store_true", help="the auctions table only (C101, RC208, the 25-customer set)"
    )
    ap.add_argument("--fleet", type=int, default=None, help="with --auctions: the first FLEET vehicles only")
    ap.add_argument("--market", action="store_true", help="the market on RC208 only")
    args = ap.parse_args(argv)
    if args.fleet is not None and (not args.auctions or args.fleet < 1):
        ap.error("--fleet: a positive number of vehicles, with --auctions")
    if args.market:
        market_rc208()
        return 0
    if args.auctions:
        auctions({**instances(), **small(tuple(args.only or SMALL))}, args.fleet)
        return 0
    proofs(small(tuple(args.only or SMALL)), 60.0 if args.quick else args.proof_limit, args.objective)
    if not args.quick:
        rc208(args.mip_limit, (10.0, 60.0))
        auctions({**instances(), **small()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
