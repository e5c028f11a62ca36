"""``marsmarket solve``: the exact optimum (or a peer) of a scenario or a TSPLIB tour."""

from __future__ import annotations

import argparse
from typing import Any

from marsmarket.cli.common import add_field_options, check_files, emit, load_problem, pos_seconds, progress
from marsmarket.errors import InputError

__all__ = ["cmd_solve", "register"]


def register(sub: Any) -> None:
    """Add ``solve`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "solve",
        description="The proven optimum with its bound and gap, or a peer heuristic's plan.",
    )
    p.add_argument(
        "scenario", nargs="?", default=None, help="scenario file, VRPLIB .vrp or TSPLIB .tsp; default the Mars field"
    )
    add_field_options(p)
    p.add_argument(
        "--objective",
        choices=["minsum", "minmax", "makespan", "weighted"],
        default=None,
        help="default the scenario's own; minsum: total cost; minmax: largest route cost (untimed scenarios); "
        "makespan: latest finish; weighted: makespan + alpha * minsum",
    )
    p.add_argument(
        "--method",
        choices=["exact", "routing", "ssi", "tessi", "tessiduo", "pyvrp"],
        default="exact",
        help="exact (proven optimum), routing (OR-Tools), ssi (sequential auction), tessi / tessiduo (auctions with "
        "makespan / makespan + alpha * minsum bids, Nunes and Gini 2015; tasks they cannot fit are reported "
        "unallocated), pyvrp",
    )
    p.add_argument(
        "--time-limit",
        type=pos_seconds,
        default=None,
        help="seconds (default: none for exact, 5 for routing and pyvrp; ignored by the auctions ssi, tessi, tessiduo)",
    )
    p.add_argument("--plot", metavar="FILE.png", help="draw the routes (PNG)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_solve)


def _tour_routes(tour: tuple[int, ...] | None) -> dict[str, list[str]]:
    """A closed tour (0-based cities) as ``scenario tsplib``'s one rover ``r1`` at city 1 visiting ``city-<n>``.

    Examples
    --------
    >>> _tour_routes((2, 0, 3, 1))
    {'r1': ['city-4', 'city-2', 'city-3']}
    >>> _tour_routes(None)
    {}
    """
    if tour is None:
        return {}
    start = tour.index(0)
    return {"r1": [f"city-{c + 1}" for c in tour[start + 1 :] + tour[:start]]}


def _solve_tsplib(args: argparse.Namespace, source: str) -> int:
    """``solve FILE.tsp``: one closed tour, proven optimal or with its bound and gap."""
    if args.method != "exact":
        raise InputError("TSPLIB files are solved exactly; use --method exact", field="--method")
    if args.objective not in (None, "minsum"):
        raise InputError(
            "a TSPLIB file is one closed tour, where min-max is min-sum; for several rovers use "
            "'marsmarket scenario tsplib FILE --rovers M -o S.toml' and solve S.toml",
            field="--objective",
        )
    from marsmarket.solvers import load_tsplib, solve_tsplib

    inst = load_tsplib(source)
    with progress(args, f"solve {inst.name}", args.time_limit):
        res = solve_tsplib(inst, time_limit=args.time_limit)
    written: list[str] = []
    if args.plot and res.tour is not None:
        from marsmarket.plotting import save_tour_figure

        title = f"{inst.name}: {res.status} tour {res.objective:.0f}"
        save_tour_figure(inst.xy.tolist(), list(res.tour), title, args.plot)
        written.append(args.plot)
    obj: dict[str, Any] = {"instance": inst.name, **res.to_json(), "routes": _tour_routes(res.tour),
                           "metric": "TSPLIB EUC_2D (nint)"}  # fmt: skip
    del obj["plan"]
    obj["written"] = written
    text = f"{inst.name} ({inst.n} cities): {res.summary()}" + "".join(f"\n  wrote {f}" for f in written)
    emit(args, obj, text)
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    """``marsmarket solve``: exact optimum (or a peer) of a scenario or a TSPLIB tour."""
    check_files(args, [("--plot", args.plot)])
    source = args.scenario
    if source is not None and str(source).lower().endswith(".tsp"):
        return _solve_tsplib(args, source)
    from marsmarket.solvers import solve

    problem = load_problem(args, "solve" if args.method in ("exact", "ssi", "tessi", "tessiduo") else "routing")
    try:
        with progress(args if args.time_limit else argparse.Namespace(no_progress=True), "solve", args.time_limit):
            res = solve(problem, args.method, args.objective, args.time_limit, seed=args.seed)
    except ValueError as exc:  # an option the method cannot take (e.g. pyvrp and minmax)
        raise InputError(str(exc), field="arguments") from None
    except RuntimeError as exc:  # a heuristic found no plan within its budget
        obj0 = {
            "scenario": problem.name,
            "status": "unknown",
            "cost": None,
            "bound": None,
            "gap": None,
            "routes": {},
            "runtime": None,
            "method": args.method,
            "message": " ".join(str(exc).split()),
        }
        emit(args, obj0, f"{problem.describe()}\n{args.method}: no plan ({obj0['message']})")
        return 1
    written: list[str] = []
    if args.plot and res.plan is not None and res.objective is not None:
        from marsmarket.plotting import save_plan_figure

        save_plan_figure(problem, [(f"{res.method} ({res.status}): {res.objective:.1f} s", res.plan)], args.plot)
        written.append(args.plot)
    obj = {"scenario": problem.name, **res.to_json()}
    obj["routes"] = {} if res.plan is None else {r: list(seq) for r, seq in res.plan.routes.items()}
    del obj["plan"]
    obj["written"] = written
    left = "".join(f"\n  unallocated {tid!r}: {why}" for tid, why in res.unallocated)
    emit(args, obj, f"{problem.describe()}\n{res.summary()}{left}" + "".join(f"\n  wrote {f}" for f in written))
    return 0 if res.status in ("optimal", "feasible") else 1
