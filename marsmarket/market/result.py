"""The result of a market run, and the monitor hook that observes one."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from marsmarket.bus.sim import Envelope
from marsmarket.market.constrained import unallocated_reasons
from marsmarket.plan import Plan, PlanCost
from marsmarket.problem import Problem

if TYPE_CHECKING:
    from marsmarket.market.protocol import AuctionRecord
    from marsmarket.market.session import MarketSession

__all__ = ["MarketMonitor", "MarketResult"]


class MarketMonitor:
    """Callbacks of a market session; every method is a no-op to override.

    ``verify`` subclasses this to check invariants after every delivered
    message and at the end of a run.
    """

    def on_message(self, session: MarketSession, env: Envelope) -> None:
        """A message was delivered and handled."""

    def on_drop(self, session: MarketSession, env: Envelope, reason: str) -> None:
        """A message was lost or its recipient was down."""

    def on_auction_open(self, session: MarketSession, record: AuctionRecord) -> None:
        """An auction opened."""

    def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
        """An auction was cleared (its awards are sent)."""

    def on_end(self, session: MarketSession, result: MarketResult) -> None:
        """The run ended (quiescent or stopped by the round cap)."""


@dataclass(frozen=True)
class MarketResult:
    """What a market run produced, with every cost recomputed from the Problem.

    Attributes
    ----------
    plan
        Routes at quiescence.
    sync
        ``round-robin`` or ``async``.
    clearing, contracts, pricing
        The OpTrader's clearing, the RoboTraders' contracts and how the
        schedulers price (:class:`~marsmarket.market.modes.MarketConfig`).
    auctions
        Auctions held (turns of a trader that had something to sell).
    awards
        Awards made: ``op_awards`` by the OpTrader, ``trades`` between rovers;
        ``rejected`` of them were refused by a buyer whose route had changed
        since it bid (only under message faults).
    rounds, turns
        Times the token went round the ring, and turns taken (token passes).
    quiescent
        Whether the traders announced quiescence (False if the round cap
        hit, or an award is still out to a trader that is down).
    auction_time
        Simulated seconds from the first auction to quiescence.
    unassigned
        Tasks no rover can do (they stay with the OpTrader).
    unallocated
        Tasks a rover could do that the OpTrader still holds: when the run is
        not quiescent, or, under windows, shifts, end points or capacities,
        tasks that no rover could fit (:attr:`unallocated_reasons`).
    pending
        Tasks whose award is still unacknowledged (only when the run is
        blocked by a trader that is down).
    """

    problem: Problem = field(repr=False)
    plan: Plan
    mode: str
    mapa: int
    seed: int
    epsilon: float
    scheduler: str
    sync: str
    auctions: int
    awards: int
    op_awards: int
    trades: int
    rejected: int
    rounds: int
    turns: int
    quiescent: bool
    auction_time: float
    unassigned: tuple[str, ...]
    unallocated: tuple[str, ...]
    pending: tuple[str, ...]
    messages: Mapping[str, int]
    ledger_balanced: bool
    wall_time: float
    faults: Mapping[str, Any] = field(default_factory=dict)
    clearing: str = "paper"
    contracts: str = "single"
    pricing: str = "insertion"

    @property
    def allocated(self) -> int:
        """Tasks in the rovers' routes."""
        return sum(len(seq) for seq in self.plan.routes.values())

    @property
    def unallocated_reasons(self) -> dict[str, str]:
        """Why each unallocated task found no rover (:func:`marsmarket.market.constrained.unallocated_reasons`)."""
        return unallocated_reasons(self.problem, self.unallocated) if self.quiescent else {}

    @property
    def costs(self) -> PlanCost:
        """All costs of the plan."""
        return self.plan.evaluate(self.problem)

    def cost(self) -> float:
        """Total (min-sum) cost of the plan, s."""
        return self.costs.total

    def summary(self) -> str:
        """A short human summary."""
        c = self.costs
        used = sum(1 for seq in self.plan.routes.values() if seq)
        lines = [
            f"{self.problem.describe()}",
            f"market {self.mode} MAPA {self.mapa} seed {self.seed} "
            f"(scheduler {self.scheduler}, epsilon {self.epsilon:g}, {self.sync}"
            + (
                ""
                if (self.clearing, self.contracts) == ("paper", "single")
                else f", clearing {self.clearing}, contracts {self.contracts}"
            )
            + ("" if self.pricing == "insertion" else f", pricing {self.pricing}")
            + ")",
            f"  {'quiescent' if self.quiescent else 'NOT quiescent'} after {self.auctions} auctions "
            f"({self.op_awards} OpTrader awards, {self.trades} trades), auction time {self.auction_time:.1f} s",
            f"  total cost {c.total:.2f} s (travel {c.travel:.2f} s), makespan {c.makespan:.2f} s, "
            f"{used}/{self.problem.n_rovers} rovers used",
            f"  messages {self.messages.get('sent', 0)} sent, {self.messages.get('lost', 0)} lost, "
            f"{self.messages.get('duplicated', 0)} duplicated; wall time {self.wall_time * 1000:.0f} ms",
        ]
        if self.unassigned:
            lines.append(f"  unassigned (no rover can do): {', '.join(self.unassigned)}")
        if self.unallocated:
            lines.append(f"  still with the OpTrader: {', '.join(self.unallocated)}")
            lines.extend(f"    {t}: {why}" for t, why in self.unallocated_reasons.items())
        if self.problem.constrained:
            lines.append(f"  allocated {self.allocated} of {self.problem.n_tasks} tasks")
        if self.pending:
            lines.append(f"  awards in flight (a trader is down): {', '.join(self.pending)}")
        for rover, seq in self.plan.routes.items():
            lines.append(f"  {rover}: {len(seq)} tasks, {c.routes[rover]:.1f} s")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def to_json(self) -> dict[str, Any]:
        """The ``marsmarket run --json`` object."""
        c = self.costs
        return {
            "scenario": self.problem.name,
            "mode": self.mode,
            "mapa": self.mapa,
            "seed": self.seed,
            "epsilon": self.epsilon,
            "scheduler": self.scheduler,
            "sync": self.sync,
            "clearing": self.clearing,
            "contracts": self.contracts,
            "pricing": self.pricing,
            "cost": c.total,
            "travel_cost": c.travel,
            "makespan": c.makespan,
            "route_costs": dict(c.routes),
            "auctions": self.auctions,
            "awards": self.awards,
            "op_awards": self.op_awards,
            "trades": self.trades,
            "rejected": self.rejected,
            "rounds": self.rounds,
            "turns": self.turns,
            "quiescent": self.quiescent,
            "auction_time": self.auction_time,
            "unassigned": list(self.unassigned),
            "allocated": self.allocated,
            "allocation_rate": self.allocated / self.problem.n_tasks if self.problem.n_tasks else 1.0,
            "unallocated": list(self.unallocated),
            "unallocated_reasons": self.unallocated_reasons,
            "pending": list(self.pending),
            "routes": {r: list(seq) for r, seq in self.plan.routes.items()},
            "messages": dict(self.messages),
            "ledger_balanced": self.ledger_balanced,
            "faults": dict(self.faults),
            "market_wall_time": self.wall_time,
        }
