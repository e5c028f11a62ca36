"""``marsmarket fleet [SCENARIO] --transport zenoh``: the OpTrader and one process per rover, on loopback."""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from marsmarket.cli.common import (
    add_field_options,
    check_applies,
    check_files,
    emit,
    int_type,
    load_problem,
    pos_seconds,
    say,
    wants_note,
)
from marsmarket.cli.network import add_network_options, finish, fleet_mission, network_config, timing_defaults

__all__ = ["cmd_fleet", "register"]


def register(sub: Any) -> None:
    """Add ``fleet`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "fleet",
        description="Start the OpTrader and one process per rover on 127.0.0.1, run to quiescence (and "
        "execution), collect every agent's final state and print run's JSON plus the transport's.",
    )
    p.add_argument("scenario", nargs="?", default=None, help="scenario file; default the Mars field of --seed")
    p.add_argument("--transport", choices=["zenoh", "sim"], default="zenoh",
                   help="zenoh: processes over Zenoh; sim: the same agents in this process (as run)")  # fmt: skip
    add_field_options(p)
    add_network_options(p)
    g = p.add_argument_group("faults (times are mission seconds after the market opens)")
    g.add_argument("--kill", action="append", metavar="ROVER@T", help="SIGKILL the rover's process at T (repeatable)")
    g.add_argument("--pause", action="append", metavar="ROVER@T+D", help="SIGSTOP it at T, SIGCONT at T+D")
    g.add_argument("--restart", action="append", metavar="ROVER@T", help="start a killed rover again at T (journal)")
    g.add_argument("--attack", type=int_type(low=0, high=10**6), default=0, metavar="N",
                   help="security check: a hostile process sends N messages of each kind (unknown sender, "
                   "wrong key, replay, malformed) while the team trades; 'attack' in the result")  # fmt: skip
    p.add_argument("--team", metavar="TEAM_DIR", help="use these keys (marsmarket keys) instead of throwaway ones")
    p.add_argument("--timeout", type=pos_seconds, default=3600.0, help="the whole run may take this long, s")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=cmd_fleet)


def _sim(args: argparse.Namespace, problem: Any, config: Any) -> dict[str, Any]:
    """The same agents in this process, on the simulated bus (``run``'s own code)."""
    from marsmarket.market.session import MarketSession

    wall = time.perf_counter()
    if args.execute:
        from marsmarket.stack import MissionOptions, plan_and_execute

        opts = MissionOptions(obstacles=args.obstacles, heartbeat_period=args.heartbeat_period,
                              heartbeat_timeout=args.heartbeat_timeout, max_time=args.max_time)  # fmt: skip
        result, report = plan_and_execute(problem, args.mode, args.mapa, args.seed, config, opts)
        out = result.to_json()
        out["executed"] = report.to_json()
        events = [e for e in report.trace.sorted_events()]
    else:
        out = MarketSession(problem, args.mode, args.mapa, seed=args.seed, config=config).run().to_json()
        events = []
    out.update(transport="sim", processes=[{"agent": "all", "role": "all", "pid": os.getpid()}],
               team_wall_time=time.perf_counter() - wall, trace=events)  # fmt: skip
    return out


#: Measured on the 2-core machine under load (``fleet --execute``, 50 x 6): wall seconds to start the processes,
#: join and shut down, and per auction on top of its simulated length (messages, pricing).
_START_UP, _PER_AUCTION = 6.0, 0.04

#: Tasks x rovers up to which the expected duration comes from the in-process market's plan (50 x 6: 0.1 s).
_ESTIMATE_LIMIT = 2000


def _expected(args: argparse.Namespace, problem: Any, config: Any) -> str:
    """How long the run should take in wall seconds, from the in-process market on the same problem (in round
    robin the team ends with its plan): its market time (an auction ends when every bid is in, or at its
    deadline) and auctions, then its makespan at ``--speed``."""
    speed = f"--speed {args.speed:g} ({'real time' if args.speed == 1 else f'{args.speed:g}x real time'})"
    if problem.n_tasks * problem.n_rovers > _ESTIMATE_LIMIT:
        return (f"{speed}: each auction lasts until every bid is in, at most {args.auction_seconds / args.speed:g} "
                f"wall seconds; execution "
                f"takes the plan's makespan / {args.speed:g}")  # fmt: skip
    from marsmarket.market.session import MarketSession

    plan = MarketSession(problem, args.mode, args.mapa, seed=args.seed, config=config).run()
    market = plan.auction_time / args.speed + plan.auctions * _PER_AUCTION
    execution = plan.costs.makespan / args.speed if args.execute else 0.0
    total = _START_UP + market + execution
    what = f"start-up {_START_UP:.0f} s, market {market:.0f} s for {plan.auctions} auctions"
    if args.execute:
        what += f", execution {execution:.0f} s for {plan.costs.makespan:.0f} mission seconds"
    return f"{speed}: expect about {total:.0f} wall seconds: {what}"


def _check_faults(faults: list[Any], names: set[str]) -> None:
    """Refuse faults that name no rover or cannot happen in order (a second kill, a restart of a live rover,
    overlapping pauses) before any process starts."""
    from marsmarket.errors import InputError

    for f in faults:
        if f.rover not in names:
            raise InputError(f"unknown rover id {f.rover!r}", field=f"--{f.kind}")
    for rover in sorted({f.rover for f in faults}):
        dead, paused_until, last_kill = False, -1.0, -1.0
        order = {"kill": 0, "restart": 1, "pause": 2}  # same time: the kill first, so a restart at it is refused
        for f in sorted((f for f in faults if f.rover == rover), key=lambda f: (f.at, order[f.kind])):
            if f.kind == "kill" and dead:
                raise InputError(f"{rover} is killed again at {f.at:g} with no --restart before it", field="--kill")
            if f.kind == "restart" and (not dead or f.at <= last_kill):
                why = "is not killed before it" if not dead else "is killed at that same time"
                raise InputError(f"{rover}@{f.at:g}: the rover {why} (--kill {rover}@T, T < {f.at:g})",
                                 field="--restart")  # fmt: skip
            if f.kind == "pause" and f.at < paused_until:
                raise InputError(f"{rover}@{f.at:g}: overlaps its pause until {paused_until:g}", field="--pause")
            if f.kind == "kill":
                dead, last_kill = True, f.at
            elif f.kind == "restart":
                dead = False
            else:
                paused_until = f.at + f.duration


def _check_team(team_dir: str | None, tls: str | None, rovers: list[str]) -> None:
    """Refuse a ``--team`` directory without the team file or an agent's key, or a ``--tls`` directory missing a
    file, before any process starts (each would fail on its own, and the fleet wait for it)."""
    from marsmarket.bus.files import refuse_unsafe_dir
    from marsmarket.bus.keys import TEAM_FILE, key_filename, load_private_key, load_team, public_bytes
    from marsmarket.errors import InputError
    from marsmarket.market.turns import OPTRADER

    if tls is not None:
        from marsmarket.bus.zenoh import TLS_FILES

        for name in TLS_FILES:
            if not os.path.isfile(os.path.join(tls, name)):
                raise InputError(f"missing {name} (a --tls directory holds {', '.join(TLS_FILES)})", file=tls)
    if team_dir is None:
        return
    if not os.path.isdir(team_dir):
        raise InputError("not a directory (marsmarket keys writes one)", field="--team", file=team_dir)
    refuse_unsafe_dir(team_dir, field="--team")
    team = load_team(os.path.join(team_dir, TEAM_FILE))
    for agent in [OPTRADER, *rovers]:
        if agent not in team:
            raise InputError(f"has no member {agent!r} (a team of another scenario?)", field="members",
                             file=os.path.join(team_dir, TEAM_FILE))  # fmt: skip
        key_file = os.path.join(team_dir, key_filename(agent))
        if public_bytes(load_private_key(key_file).public_key()) != public_bytes(team[agent]):
            raise InputError(f"not the key {os.path.join(team_dir, TEAM_FILE)} lists for {agent!r}", file=key_file)


def _whistling_args(args: argparse.Namespace) -> list[str]:
    """The WHISTLING options for the agents' command lines: none with another scheduler, and
    ``--stop`` instead of ``--iterations`` when given (the agents refuse the options that change nothing).

    Examples
    --------
    >>> _whistling_args(argparse.Namespace(scheduler="insertion"))
    []
    >>> _whistling_args(argparse.Namespace(scheduler="whistling", iterations=16, heuristic="savings",
    ...                                    bias="poly:6", stop="samples:4"))
    ['--heuristic', 'savings', '--bias', 'poly:6', '--stop', 'samples:4']
    """
    if args.scheduler != "whistling":
        return []
    count = ["--iterations", str(args.iterations)] if args.stop is None else ["--stop", args.stop]
    return ["--heuristic", args.heuristic, "--bias", args.bias, *count]


def cmd_fleet(args: argparse.Namespace) -> int:
    """``marsmarket fleet``: the team as processes on loopback (or, ``--transport sim``, in this process)."""
    from marsmarket.fleet.child import FleetError
    from marsmarket.fleet.driver import FleetSpec, parse_fault, run_fleet

    check_files(args, [("--trace", args.trace)])
    timing_defaults(args)
    config = network_config(args)
    check_applies(args, config)
    mission = fleet_mission(args)
    faults = [parse_fault(kind, text) for kind in ("kill", "pause", "restart") for text in getattr(args, kind) or ()]
    problem = load_problem(args, "execute" if args.execute else "run")
    _check_faults(faults, {r.id for r in problem.rovers})
    from marsmarket.fleet.control import refuse_bus_prefix

    for k, r in enumerate(problem.rovers):  # before any process starts, naming the scenario file
        refuse_bus_prefix(r.id, field=f"rovers[{k}].id", file=args.scenario)
    if args.transport == "sim":
        if faults or args.attack:
            from marsmarket.errors import InputError

            raise InputError("faults of processes need --transport zenoh (run --execute simulates faults)",
                             field="--transport")  # fmt: skip
        return finish(args, _sim(args, problem, config), problem)
    op_args = ["--mode", args.mode, "--mapa", str(args.mapa), "--seed", str(args.seed),
               "--epsilon", repr(args.epsilon), "--auction-seconds", repr(args.auction_seconds),
               "--scheduler", args.scheduler, *_whistling_args(args), "--sync", args.sync,
               "--clearing", args.clearing, "--contracts", args.contracts, "--pricing", args.pricing,
               "--ack-timeout", repr(config.ack_timeout), "--token-tries", str(config.token_tries),
               "--speed", repr(args.speed), "--heartbeat-period", repr(mission.heartbeat_period),
               "--heartbeat-timeout", repr(mission.heartbeat_timeout), "--max-time", repr(mission.max_time),
               "--obstacles", str(mission.obstacles), "--timeout", repr(args.timeout)]  # fmt: skip
    if args.execute:
        op_args.append("--execute")
    _check_team(args.team, args.tls, [r.id for r in problem.rovers])
    if wants_note(args):
        say("note", _expected(args, problem, config))
    from marsmarket.fleet.probe import Flood

    attacker = Flood(args.attack, member=problem.rovers[0].id, seed=problem.n_rovers) if args.attack else None
    spec = FleetSpec(problem, op_args, faults, team_dir=args.team, tls=args.tls, timeout=args.timeout + 60.0,
                     verbose=getattr(args, "verbose", 0) or 0, attacker=attacker, execute=args.execute)  # fmt: skip
    try:
        result = run_fleet(spec)  # each process from its own agent file, written from ``problem``
    except FleetError as exc:  # a process died by itself, or the run overran: one line, nothing written
        say("error", str(exc))
        if args.json:
            emit(args, {"error": str(exc), "status": exc.status}, "")
        return exc.status
    return finish(args, result, problem)
