"""The OpTrader: the scientists' trader, which sells the rock tasks and never buys.

When it auctions is :class:`~marsmarket.market.traders.MarketTrader`'s; what it decides is here.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from marsmarket.market.clearing import clear_optrader, clear_random
from marsmarket.market.context import MarketContext
from marsmarket.market.ledger import Account
from marsmarket.market.messages import Award, YourTurn
from marsmarket.market.modes import Mode
from marsmarket.market.protocol import AuctionRecord, TraderReport
from marsmarket.market.roster import Roster
from marsmarket.market.traders import MarketTrader
from marsmarket.market.turns import Sync
from marsmarket.market.winner import clear_combinatorial
from marsmarket.problem import Task

__all__ = ["OpTrader"]

log = logging.getLogger("marsmarket")


class OpTrader(MarketTrader):
    """The scientists' trader: sells the rock tasks, never buys (but takes back refusals).

    Its reserve is unbounded (its tasks must be done).  It awards at most
    ``mapa`` tasks per auction and never more than one to one bidder, by
    the lowest bids or, in OTrand, at random.

    Under constraints (``ctx.constrained``) a rover bids on no task it cannot
    fit into its schedule.  An auction of the OpTrader's that draws no bid
    at all therefore means that no rover can fit any task it holds now: it
    keeps them, offers them again at each of its turns (a schedule that
    changed may fit one), and lets the market end while nothing changes
    (``op_left`` is false until it holds a task again or a bid comes); the
    tasks are reported as unallocated.

    It is built from the scientists' ``tasks`` (their request, in its order)
    and the team's ``roster`` (each rover's declared capabilities), never
    from a whole problem: it knows no rover's position.
    """

    def __init__(
        self, ctx: MarketContext, account: Account, rng: np.random.Generator, tasks: Sequence[Task], roster: Roster
    ) -> None:
        super().__init__(ctx, ctx.team.op, account)
        if roster.ids != ctx.team.robots:
            raise ValueError(f"the roster {roster.ids} is not the team {ctx.team.robots}")
        self.mapa = ctx.mapa
        self.random_awards = ctx.mode.random_awards
        self.rng = rng
        self.roster = roster
        self.tasks: dict[str, Task] = {t.id: t for t in tasks}
        self.order = {t: i for i, t in enumerate(self.tasks)}  # the request's order: ties and holdings
        unassignable = set(roster.unassignable(self.tasks.values()))
        self._held: list[str] = list(self.tasks)
        self.unassignable: tuple[str, ...] = tuple(t for t in self._held if t in unassignable)
        self._constrained = ctx.constrained
        self._no_takers = False  # its last auction drew no bid (under constraints: nobody can fit its tasks)

    def holdings(self) -> tuple[str, ...]:
        return tuple(self._held)

    def task_data(self, ids: tuple[str, ...]) -> tuple[Task, ...]:
        tasks = self.tasks
        return tuple(tasks[t] for t in ids)

    def capable(self, rover: str, task: str) -> bool:
        """Whether ``rover`` (as its roster entry declares it) can do ``task``."""
        return self.roster.capable(rover, self.tasks[task])

    def take_back(self, award: Award) -> None:
        for t in award.tasks:
            self.hold(t)

    def hold(self, task: str) -> None:
        """Hold ``task`` (again), keeping the request's order."""
        self._held = sorted({*self._held, task}, key=self.order.__getitem__)
        self._no_takers = False

    def release(self, tasks: set[str]) -> None:
        """Forget tasks the rovers already hold at the start."""
        self._held = [t for t in self._held if t not in tasks]

    def offerable(self) -> tuple[str, ...]:
        """Held tasks that some rover can do."""
        bad = set(self.unassignable)
        return tuple(t for t in self._held if t not in bad)

    def sell_now(self) -> tuple[str, ...]:
        return self.offerable()

    def final_report(self) -> TraderReport:
        return replace(super().final_report(), unassignable=self.unassignable, unallocated=self.offerable())

    def announce(self) -> bool:
        return not self.random_awards

    def bid_limit(self) -> int:
        return self.mapa

    def bundle_size(self) -> int:
        combinatorial = self.config.clearing == "combinatorial" and not self.random_awards
        return min(3, self.mapa) if combinatorial and self.mapa > 1 else 0

    def op_left(self, tok: YourTurn) -> bool:
        return bool(self.offerable()) and not self._no_takers

    def may_end(self, tok: YourTurn) -> bool:
        return not self.op_left(tok)

    def changed_while_parked(self) -> bool:
        return bool(self.offerable()) and not self._no_takers

    def clear(self, rec: AuctionRecord) -> None:
        """Award up to MAPA tasks: the lowest bids (or at random), one per bidder."""
        rec.random = self.random_awards
        rec.reserves = {t: float("inf") for t in rec.offered}
        self._no_takers = self._constrained and not self.random_awards and not rec.bids
        if self.random_awards:
            live = [r for r in self.team.robots if r not in self.down]
            choices = clear_random(self.capable, rec.offered, live, self.mapa, self.rng)
        elif self.bundle_size():
            for buyer, tasks, price in clear_combinatorial(rec.bids, rec.offered, self.mapa, self.order):
                for t in tasks:
                    self._held.remove(t)
                self.send_award(rec, buyer, tasks[0], price, tasks[1:])
            return
        else:
            choices = clear_optrader(rec.bids, rec.offered, self.mapa, self.order)
        for buyer, task, price in choices:
            self._held.remove(task)
            self.send_award(rec, buyer, task, price, mandatory=self.random_awards)

    def after_auction(self, rec: AuctionRecord) -> None:
        if self.sync is Sync.ROUND_ROBIN and self.mode is Mode.OTFIRST and rec.awards and self.offerable():
            tok = self.holding
            if isinstance(tok, YourTurn):  # OTfirst: everything is sold before the robots' turns
                self.when_settled(lambda: self.take_turn(tok))
                return
        super().after_auction(rec)
