"""The result of a networked run, from the agents' final states: ``marsmarket run``'s JSON and the transport's.

The coordinator has its own agent's state and every rover process's
:class:`~marsmarket.fleet.control.Report`; a rover that was killed sends
none, so what only it knew (its auctions, its account, its own trace) is
missing from the totals, and the result says which rovers did not report.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from marsmarket.bus.session import DROP_REASONS
from marsmarket.fleet.control import FleetMission
from marsmarket.market.ledger import Ledger
from marsmarket.market.modes import MarketConfig
from marsmarket.market.result import MarketResult
from marsmarket.market.turns import OPTRADER
from marsmarket.plan import Plan
from marsmarket.problem import Problem
from marsmarket.stack.optrader import OpTraderAgent

__all__ = ["FleetRun", "cpu_summary", "declared_deaths", "fleet_result", "latency_summary", "merge_counts"]

_COUNTS = ("agent_sent", "agent_delivered", "sent", "delivered", "misaddressed", "undecodable", *DROP_REASONS, "hellos",
           "bytes_sent", "bytes_received")  # fmt: skip


@dataclass(frozen=True)
class FleetRun:
    """What the coordinator holds when a networked run ends: everything :func:`fleet_result` reads.

    A plain record, so that the result is built from data and this module
    needs nothing of :mod:`~marsmarket.fleet.op_node` (which builds it).

    Attributes
    ----------
    problem
        The problem the plan is judged on: the OpTrader's tasks and field, the roster's capabilities and the
        starts the rovers declared when they joined (:meth:`~marsmarket.fleet.op_node.OpNode.judged`).
    robots
        The rover ids, in the problem's order.
    op
        The OpTrader agent in its final state (its tasks done, lost, dead rovers, awards).
    config, mission, seed, scale
        The run's market configuration, mission options, seed and time scale.
    reports
        Each rover process's final state (decoded :class:`~marsmarket.fleet.control.Report`); a rover
        that never reported is missing.
    planned
        Each rover's holdings as it first reported them parked at quiescence.
    holdings
        Each rover's holdings at its last :class:`~marsmarket.fleet.control.Status`.
    stopped
        Why the run ended (``"done"``, ``"time-cap"``, ``"stalled"``, ``"no-rovers"``, ``"timeout"``).
    now
        Mission time (s) when the record was taken.
    gone
        ``(agent, mission time)`` of every liveliness token that vanished.
    """

    problem: Problem
    robots: tuple[str, ...]
    op: OpTraderAgent
    config: MarketConfig
    mission: FleetMission
    seed: int
    scale: float
    reports: Mapping[str, dict[str, Any]]
    planned: Mapping[str, tuple[str, ...]]
    holdings: Mapping[str, tuple[str, ...]]
    stopped: str
    now: float
    gone: tuple[tuple[str, float], ...]


def merge_counts(states: list[dict[str, Any]]) -> dict[str, int]:
    """Message counts summed over processes.

    Examples
    --------
    >>> merge_counts([{"messages": {"sent": 2, "replay": 1}}, {"messages": {"sent": 3}}])["sent"]
    5
    """
    out = dict.fromkeys(_COUNTS, 0)
    for s in states:
        for k, v in s.get("messages", {}).items():
            out[k] = out.get(k, 0) + int(v)
    return out


def latency_summary(states: list[dict[str, Any]]) -> dict[str, float | None]:
    """p50 / p99 / max one-way latency (ms) over every process's sample (weighted by its deliveries); None (JSON
    null) with no sample at all (a run stopped before any message was delivered).

    Examples
    --------
    >>> latency_summary([{"latency": [0.001, 0.002, 0.003], "latency_count": 3}])["p50_ms"]
    2.0
    >>> latency_summary([{"latency": []}])
    {'p50_ms': None, 'p99_ms': None, 'max_ms': None, 'count': 0}
    """
    values, weights = [], []
    for s in states:
        sample = s.get("latency", [])
        if sample:
            w = s.get("latency_count", len(sample)) / len(sample)
            values += sample
            weights += [w] * len(sample)
    if not values:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None, "count": 0}
    order = np.argsort(values)
    v = np.asarray(values)[order] * 1e3
    cw = np.cumsum(np.asarray(weights)[order])
    cw /= cw[-1]
    p50 = float(v[int(np.searchsorted(cw, 0.5))])
    p99 = float(v[min(int(np.searchsorted(cw, 0.99)), len(v) - 1)])
    count = int(sum(s.get("latency_count", 0) for s in states))
    return {"p50_ms": p50, "p99_ms": p99, "max_ms": float(v[-1]), "count": count}


def _executed(run: FleetRun, planned: Plan, events: list[dict[str, Any]], quiet_at: float) -> dict[str, Any]:
    """The ``executed`` part of a mission's result: what was done, by whom, when, and what was lost."""
    op, problem, reports = run.op, run.problem, run.reports
    learned = {e["task"]: e["t"] for e in events if e["event"] == "done"}
    completed: dict[str, list[str]] = {r: [] for r in run.robots}
    for task in sorted(op.done, key=lambda t: (learned.get(t, 0.0), problem.task_index[t])):
        completed[op.done[task]].append(task)
    stats = {r: rep["executed"] for r, rep in reports.items()}
    ends = [rep["last_completion"] for rep in reports.values() if rep.get("last_completion") is not None]
    end = max([*ends, *learned.values()], default=quiet_at)
    known = set(op.known)
    lost = set(op.lost())
    dead = set(op.dead)
    holders = {t: r for r, held in run.holdings.items() for t in held}
    lost |= {t for t in known - set(op.done) if holders.get(t) in dead}
    unfinished = sorted(known - set(op.done) - lost, key=problem.task_index.__getitem__)
    c = planned.evaluate(problem)
    terminated = [e for e in events if e["event"] == "terminate"]
    return {
        "completed": completed,
        "executed_cost": float(sum(st["busy"] for st in stats.values())),
        "idle_time": {r: float(st["idle"]) for r, st in stats.items()},
        "executed_makespan": float(max((e - quiet_at for e in ends), default=0.0)),
        "mission_time": end,
        "reauctioned": [dict(e) for e in op.reauctioned],
        "terminated": [{k: e[k] for k in ("task", "rover", "reason", "t")} for e in terminated],
        "lost_tasks": sorted(lost, key=problem.task_index.__getitem__),
        "unfinished": unfinished,
        "discovered": list(op.discovered),
        "auction_time": quiet_at,
        "execution_time": end - quiet_at,
        "planned_cost": c.total,
        "planned_makespan": c.makespan,
        "deaths": sorted(set(op.deaths) & set(op.dead)),  # a rover declared dead that rejoined never died
        "declared_dead": list(op.deaths),
        "obstacles": run.mission.obstacles,
        "stopped": run.stopped,
        "completions": dict(Counter(e["task"] for e in events if e["event"] == "complete")),
    }


def _planned(run: FleetRun) -> Plan:
    """The market's plan: each rover's holdings at quiescence (a mission), or at the end (a market)."""
    routes: dict[str, tuple[str, ...]] = {}
    for r in run.robots:
        rep = run.reports.get(r)
        if run.mission.execute:
            fq = rep.get("first_quiet") if rep is not None else None
            routes[r] = tuple(fq["holdings"]) if fq else tuple(run.planned.get(r, ()))
        else:
            # a rover still declared dead holds nothing: the OpTrader sold its tasks again
            routes[r] = tuple(rep["holdings"]) if rep is not None and r not in run.op.dead else ()
    return Plan(routes)


def _ledger(run: FleetRun, states: list[dict[str, Any]]) -> Ledger:
    """Every reporting agent's account entries, in one ledger."""
    ledger = Ledger([OPTRADER, *run.robots])
    for s in states:
        for award, task, party, amount in s["entries"]:
            acc = ledger[s["agent"]]
            (acc.credit if amount > 0 else acc.debit)(award, task, party, abs(amount))
    return ledger


def _market(run: FleetRun, states: list[dict[str, Any]], plan: Plan, quiet_at: float | None,
            market_wall: float) -> MarketResult:  # fmt: skip
    """The market's result, as the in-process session builds it, from the agents' final states."""
    op, config, execute = run.op, run.config, run.mission.execute
    awards = sum(s["awards_made"] for s in states)
    return MarketResult(
        problem=run.problem, plan=plan, mode=op.mode.value, mapa=op.mapa, seed=run.seed, epsilon=config.epsilon,
        scheduler=config.scheduler.kind, sync=op.sync.value, clearing=config.clearing,
        contracts=config.contracts, pricing=config.pricing, auctions=sum(s["auctions"] for s in states),
        awards=awards, op_awards=op.awards_made, trades=awards - op.awards_made,
        rejected=sum(s["rejected"] for s in states), rounds=max(s["rounds"] for s in states),
        turns=max(s["turns"] for s in states), quiescent=quiet_at is not None and (execute or run.stopped == "done"),
        auction_time=float(quiet_at if quiet_at is not None else max(0.0, run.now)), unassigned=op.unassignable,
        unallocated=() if execute else op.offerable(), pending=tuple(t for s in states for _, _, t in s["outbox"]),
        messages=merge_counts(states), ledger_balanced=_ledger(run, states).balanced(),
        wall_time=market_wall if quiet_at is None else float(quiet_at) / run.scale,  # mission time is wall x scale
    )  # fmt: skip


def _processes(states: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per reporting process: its role, pid, resources and message counts."""
    return [
        {"agent": s["agent"], "role": "optrader" if s["agent"] == OPTRADER else "rover", "pid": s.get("pid"),
         "cpu_user": s["cpu_user"], "cpu_system": s["cpu_system"], "max_rss_kb": s["max_rss_kb"],
         "startup_cpu": s["startup_cpu"], "wakeups": s["wakeups"],
         "messages": s["messages"], "restored": s.get("restored", False),
         "journal_writes": s.get("journal_writes", 0)}
        for s in states
    ]  # fmt: skip


def fleet_result(run: FleetRun, mine: dict[str, Any], wall_time: float, market_wall: float) -> dict[str, Any]:
    """``marsmarket run``'s JSON for a networked run, plus ``transport``, ``processes``, ``latency``.

    ``mine`` is the coordinator's own final state, ``run.reports`` the rovers'. ``wall_time`` is this
    process's whole run (``team_wall_time``; ``fleet`` replaces it with its own, from starting the first
    process); ``market_wall`` runs from the market's opening to the end (the rate of messages);
    ``market_wall_time`` is the wall time to quiescence (mission time over ``--speed``).
    """
    states = [mine, *run.reports.values()]
    plan = _planned(run)
    quiets = [s["first_quiet"]["t"] for s in states if s.get("first_quiet")]
    quiet_at = min(quiets) if quiets else None
    out = _market(run, states, plan, quiet_at, market_wall).to_json()
    events = sorted((e for s in states for e in s["events"]), key=lambda e: (e["t"], e.get("event", "")))
    if run.mission.execute:
        out["executed"] = _executed(run, plan, events, float(quiet_at or 0.0))
    counts = merge_counts(states)
    out.update(
        transport="zenoh",
        scale=run.scale,
        team_wall_time=wall_time,
        messages_per_second=counts["agent_delivered"] / market_wall if market_wall > 0 else 0.0,
        latency=latency_summary(states),
        rejected_messages=sum(counts[k] for k in (*DROP_REASONS, "misaddressed", "undecodable")),
        processes=_processes(states),
        not_reported=sorted(set(run.robots) - set(run.reports)),
        gone=[{"agent": a, "t": t} for a, t in run.gone],
        stopped=run.stopped,
        trace=events,
    )
    return out


def declared_deaths(result: dict[str, Any]) -> None:
    """Put in ``result``'s trace a ``death`` for every rover its report says died and the trace does not.

    A standalone OpTrader learns of a death only by declaring the rover dead
    (its heartbeat was lost, and it never rejoined): the death is recorded at
    that declaration, with ``reason`` ``"heartbeat-lost"``, so that report and
    trace agree, as they do when the fleet driver records the kills it made.

    Examples
    --------
    >>> r = {"executed": {"deaths": ["r2"]}, "trace": [{"t": 7.5, "seq": 3, "event": "heartbeat-lost", "rover": "r2"}]}
    >>> declared_deaths(r); [e for e in r["trace"] if e["event"] == "death"][0]
    {'t': 7.5, 'seq': -1, 'event': 'death', 'rover': 'r2', 'reason': 'heartbeat-lost'}
    """
    executed = result.get("executed")
    if executed is None:
        return
    trace = result.setdefault("trace", [])
    recorded = {e.get("rover") for e in trace if e.get("event") == "death"}
    lost = {e.get("rover"): e["t"] for e in trace if e.get("event") == "heartbeat-lost"}  # the last declaration
    for rover in executed.get("deaths", []):
        if rover not in recorded and rover in lost:
            trace.append({"t": lost[rover], "seq": -1, "event": "death", "rover": rover, "reason": "heartbeat-lost"})
    trace.sort(key=lambda e: (e["t"], e.get("event", "")))


def cpu_summary(processes: list[dict[str, Any]], sent: int) -> dict[str, float | int | None]:
    """CPU seconds summed over the processes (from ``wait4``), their start-up (interpreter and imports, as each
    reported it; none for a process that did not report), and the CPU per message sent (µs) with and without it.

    Examples
    --------
    >>> procs = [{"cpu_user": 1.5, "cpu_system": 0.5, "startup_cpu": 0.6}, {"cpu_user": 1.0, "cpu_system": 0.0}]
    >>> s = cpu_summary(procs, sent=1000)
    >>> s["total"], s["startup"], s["per_message_us"], s["per_message_gross_us"]
    (3.0, 0.6, 2400.0, 3000.0)
    """
    total = sum(p["cpu_user"] + p["cpu_system"] for p in processes if "cpu_user" in p)
    startup = sum(p.get("startup_cpu", 0.0) for p in processes if "cpu_user" in p)
    per = (lambda cpu: round(cpu / sent * 1e6, 1)) if sent else (lambda cpu: None)
    return {"total": round(total, 3), "startup": round(startup, 3), "messages": sent,
            "per_message_us": per(total - startup), "per_message_gross_us": per(total)}  # fmt: skip
