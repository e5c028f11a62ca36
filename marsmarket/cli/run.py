"""``marsmarket run``: the market to quiescence on one scenario (and, with ``--execute``, the mission)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from marsmarket.cli import execute
from marsmarket.cli.common import (
    add_field_options,
    add_market_options,
    check_applies,
    check_files,
    emit,
    load_problem,
    market_config,
    number_type,
    progress,
    say,
    whistling_json,
)
from marsmarket.errors import InputError

if TYPE_CHECKING:
    from marsmarket.bus.sim import Faults
    from marsmarket.market.modes import MarketConfig
    from marsmarket.market.result import MarketResult
    from marsmarket.problem import Problem

__all__ = ["cmd_run", "describe_faults", "register"]

#: A run with at least this many tasks x rovers shows a spinner on a terminal.
_LARGE = 2000


def register(sub: Any) -> None:
    """Add ``run`` to the subparsers ``sub``."""
    p = sub.add_parser("run", description="Run the market to quiescence.")
    p.add_argument(
        "scenario", nargs="?", default=None, help="scenario file (TOML/JSON, or VRPLIB .vrp); default the Mars field"
    )
    add_field_options(p)
    add_market_options(p)
    p.add_argument("--loss", type=number_type(low=0.0, high=0.95), default=0.0, help="message loss probability")
    p.add_argument("--duplicate", type=number_type(low=0.0, high=1.0), default=0.0, help="duplication probability")
    p.add_argument("--delay", type=number_type(low=0.0, high=1e6), default=0.0, help="largest extra message delay, s")
    p.add_argument("--reorder", action="store_true", help="let messages overtake each other")
    p.add_argument("--plot", metavar="FILE.png", help="draw the field and the routes (PNG)")
    p.add_argument("-o", "--out", metavar="PLAN.json", help="write the plan file (.sol: a VRPLIB solution)")
    p.add_argument("--verify", action="store_true", help="check the market invariants after every message")
    execute.add_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_run)


def _check_delay(args: argparse.Namespace, latency: float) -> None:
    """Bids must be able to arrive before the auction closes: a round trip under ``--auction-seconds``."""
    hops = 11 if args.reorder else 1  # reordering adds up to 10 latencies
    slowest = args.delay + latency * hops
    if 2 * slowest >= args.auction_seconds:
        why = f"--delay {args.delay:g} s + {'11 x ' if args.reorder else ''}{latency:g} s latency"
        why += " (--reorder lets a message wait up to 10 extra latencies)" if args.reorder else ""
        most = args.auction_seconds / 2 - latency * hops
        raise InputError(
            f"a message may take {slowest:g} s each way ({why}), so a bid could not return within the "
            f"{args.auction_seconds:g} s auction; use a --delay below {max(most, 0):g} s or a longer --auction-seconds",
            field="--delay",
        )


def describe_faults(args: argparse.Namespace) -> list[str]:
    """The injected message faults, in words (empty when none)."""
    out = []
    if args.loss:
        out.append(f"message loss {args.loss:g}")
    if args.duplicate:
        out.append(f"duplication {args.duplicate:g}")
    if args.delay:
        out.append(f"extra delay up to {args.delay:g} s")
    if args.reorder:
        out.append("reordering")
    return out


def _refuse_constrained(args: argparse.Namespace, problem: Problem, config: MarketConfig, faults: Faults) -> None:
    """What the market cannot keep feasible on a constrained scenario: one line, exit 2."""
    from marsmarket.market.constrained import constrained_refusal

    refusal = constrained_refusal(problem, args.mode, config, faults, file=args.scenario or "mars")
    if refusal is not None:
        raise refusal


def _plan_keys(result: MarketResult) -> dict[str, Any]:
    """The plan file's extra keys; ``unallocated`` (task -> reason) when the OpTrader kept tasks (checks
    ignore it: ``verify`` names each as a missing task)."""
    meta: dict[str, Any] = {"scenario": result.problem.name, "mode": result.mode, "mapa": result.mapa}
    if result.unallocated_reasons:
        meta["unallocated"] = result.unallocated_reasons
    return meta


def cmd_run(args: argparse.Namespace) -> int:
    """``marsmarket run``: the market to quiescence on one scenario (and, with --execute, the mission)."""
    from marsmarket.bus.sim import Faults
    from marsmarket.market.session import MarketSession

    outputs = [("--out", args.out), ("--plot", args.plot), ("--trace", args.trace), ("--replay", args.replay)]
    check_files(args, outputs)
    execute.check_flags(args)
    if args.verify and args.execute:
        raise InputError(
            "--verify checks the market's invariants up to quiescence and cannot follow a mission; "
            "run it without --execute",
            field="--verify",
        )
    config = market_config(args)
    check_applies(args, config)
    _check_delay(args, config.latency)
    problem, mission = execute.mission_setup(
        args, load_problem(args, "execute" if args.execute else "run", constraints=not args.execute)
    )
    if mission is not None:
        from marsmarket.cli.common import check_size

        check_size("execute", problem.n_tasks, problem.n_rovers, where="--region" if args.region else "scenario")
    if args.out and args.out.lower().endswith(".sol"):  # before the market runs: a plan VRPLIB cannot say
        from marsmarket.formats.vrplib_writer import check_writable

        try:
            check_writable(problem, name=False)
        except InputError as exc:
            raise InputError(f"a VRPLIB solution cannot be written: {exc}", field="--out", file=args.out) from None
    faults = Faults(loss=args.loss, duplicate=args.duplicate, delay=args.delay, reorder=args.reorder, seed=args.seed)
    if mission is None:
        _refuse_constrained(args, problem, config, faults)
    monitor = None
    caught: tuple[type[Exception], ...] = ()  # run imports verify only for --verify
    if args.verify:
        from marsmarket.cli.verify import invariant_monitor
        from marsmarket.verify.violations import InvariantViolation

        monitor = invariant_monitor()
        caught = (InvariantViolation,)
    mission_out: tuple[Any, ...] | None = None
    large = problem.n_tasks * problem.n_rovers >= _LARGE or mission is not None
    try:
        if mission is not None:  # the same agents plan and execute, on one clock
            with progress(args, "mission"):
                mission_out = execute.execute(args, problem, config, faults, mission)
            result = mission_out[0]
        else:
            session = MarketSession(
                problem, args.mode, args.mapa, seed=args.seed, config=config, faults=faults, monitor=monitor
            )
            with progress(args if large else argparse.Namespace(no_progress=True), "market"):
                result = session.run()
    except caught as exc:  # the first violated invariant (only with --verify)
        message = " ".join(str(exc).split())
        say("invariant violated", message)
        emit(args, {"verified": False, "violation": message}, f"invariant violated: {message}")
        return 1
    written: list[str] = []
    if args.out and args.out.lower().endswith(".sol"):
        from marsmarket.formats.vrplib_solution import save_vrplib_solution

        save_vrplib_solution(problem, result.plan, args.out)
        written.append(args.out)
    elif args.out:
        from marsmarket.plan_files import save_plan

        save_plan(result.plan, args.out, _plan_keys(result))
        written.append(args.out)
    out = result.to_json()
    out["whistling"] = whistling_json(args)
    text = result.summary()
    if result.unassigned:
        text += f"\n  UNASSIGNABLE (no rover can do them): {', '.join(result.unassigned)}"
    faults_text = describe_faults(args)
    if faults_text:
        text += f"\n  message faults injected: {', '.join(faults_text)}"
    if monitor is not None:
        out.update(verified=True, invariant_checks=monitor.checks)
        text += f"\n  verified: every market invariant held ({monitor.checks} checks)"
    status = 0 if result.quiescent and not result.unallocated and not result.unassigned else 1
    if mission_out is not None:
        _, executed, mission_text, ok, files = mission_out
        out["executed"] = executed
        text += "\n" + mission_text
        written += files
        status = status or (0 if ok else 1)
    elif args.plot:
        from marsmarket.plotting import save_plan_figure

        title = f"market {result.mode} MAPA {result.mapa}: {result.cost():.1f} s"
        save_plan_figure(problem, [(title, result.plan)], args.plot)
        written.append(args.plot)
    out["written"] = written
    text += "".join(f"\n  wrote {f}" for f in written)
    emit(args, out, text)
    return status
