"""Traders: when the RoboTrader of each rover and the OpTrader of the scientists auction.

What they decide (Goldberg et al. 2003, Sec. 4): a bidder that can do a task
for cost c bids c + epsilon; the OpTrader awards the lowest bids, at most
MAPA per auction and one per bidder (its reserve is unbounded); a
RoboTrader offers its tasks and sells at most one, the most profitable bid
below its reserve (what removing the task saves it).  The shared machinery
(contracts, the token, crashes) is in :mod:`marsmarket.market.protocol`;
what each decides is in :mod:`marsmarket.market.robotrader` and
:mod:`marsmarket.market.optrader`.

When they auction:

* **Round robin** (the paper's experiment): on :class:`YourTurn` the holder
  auctions what it has to sell (nothing: it passes at once), clears at its
  own deadline, waits until its awards are answered, and passes the token
  as :class:`~marsmarket.market.turns.TurnRules` say.  A holder that
  receives a token after a full quiet round, with the OpTrader empty,
  announces :class:`Quiescent`.
* **Asynchronous**: the OpTrader auctions whenever it holds something a rover
  can do; a RoboTrader auctions its tasks when the market moved since its
  last auction (an ownership change at it, or a :class:`Probe` that counts
  changes elsewhere) and it is not bidding in an external auction.  A
  RoboTrader bids in at most one external auction at a time, and its own
  auctions close after the external auction it bids in (Sec. 4: "these
  constraints ensure that tasks can be costed independently and
  accurately").  The probe detects quiescence: a full round of holders that
  were passive and did nothing since it last left them.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any

from marsmarket.market.context import MarketContext
from marsmarket.market.ledger import Account
from marsmarket.market.messages import Award, Key, Probe, YourTurn
from marsmarket.market.modes import Mode
from marsmarket.market.protocol import AuctionRecord, Trader
from marsmarket.market.ring import Token
from marsmarket.market.turns import Sync, TurnRules

__all__ = ["MarketTrader"]

log = logging.getLogger("marsmarket")


class MarketTrader(Trader):
    """When to auction and when to pass the token, in either synchronisation."""

    def __init__(self, ctx: MarketContext, name: str, account: Account) -> None:
        super().__init__(ctx, name, account)
        self.mode: Mode = ctx.mode
        self.rules = TurnRules(ctx.mode, ctx.team)
        self.sync = Sync.parse(ctx.config.sync)
        # asynchronous mode: the probe's colour and the market's version as last seen
        self.clean = True
        self.local_changes = 0
        self.market_version = 0

    # ------------------------------------------------------------ hooks
    def sell_now(self) -> tuple[str, ...]:
        """What this trader would auction if it auctioned now."""
        raise NotImplementedError

    def op_left(self, tok: YourTurn) -> bool:
        """The token's OpTrader flag as this holder passes it (only the OpTrader knows)."""
        return tok.op_left

    def deadline(self) -> float:
        """When an auction opened now closes (its own clock)."""
        return self.clock.now + self.config.auction_seconds

    def announce(self) -> bool:
        """Whether this trader's auctions are announced (OTrand's OpTrader awards without bids)."""
        return True

    def may_close_early(self, rec: AuctionRecord) -> bool:
        """Round robin: yes, once every live callee answered.  Asynchronous: no, the deadline stands; a bidder
        stays bound to the auction it bids in until that deadline (Sec. 4: it bids in one external auction at
        a time, and its own auctions close after it), and it cannot know of an earlier clearing."""
        return self.sync is Sync.ROUND_ROBIN

    def invitations(self, offer: tuple[str, ...]) -> dict[str, Any]:
        """What this trader's call for bids on ``offer`` adds to the tasks (a RoboTrader's contracts:
        bundles, swaps, pairs; none for the OpTrader)."""
        return {}

    def change(self, kind: str, award: Award) -> None:
        self.clean = False
        self.local_changes += 1
        super().change(kind, award)
        if self.sync is Sync.ASYNC:
            self.after(0.0, self.async_step)

    # ------------------------------------------------------------ start
    def start(self) -> None:
        """The market opens: the first holder starts the token; ring members arm their watchdogs.

        The watchdog measures silence from now: time that passed before the
        market opened is no sign of a lost token.
        """
        self.last_sign = self.clock.now
        if self.name == self.rules.first():
            self.start_token(self.new_epoch())
        if self.sync is Sync.ROUND_ROBIN and self.name not in self.rules.ring:
            return
        self.watch()

    def start_token(self, key: Key) -> None:
        epoch, origin, seq = key
        last = self.last_token
        turns = last.turns if last is not None else 0
        rounds = last.rounds if last is not None else 0
        tok: Token
        if self.sync is Sync.ASYNC:
            tok = Probe(epoch, origin, seq, self.name, self.name, turns=turns, rounds=rounds)
        else:
            tok = YourTurn(epoch, origin, seq, self.name, self.name, turns=turns, rounds=rounds)
        self.seen = key
        self.last_sign = self.clock.now
        self.parked = None
        self.holding = self.last_token = tok
        self.observer.on_token(self, tok)
        self.on_token(tok)

    def on_restart(self) -> None:
        if self.holding is not None:
            tok = self.holding
            self.after(0.0, lambda: self.on_token(tok))
        if self.sync is Sync.ASYNC:
            self.after(0.0, self.async_step)
        if self.sync is Sync.ASYNC or self.name in self.rules.ring:
            self.watch()

    # ------------------------------------------------------------ round robin
    def on_token(self, tok: Token) -> None:
        if self.auction is not None or self._settled is not None:
            return  # a turn is in progress: the newest token is passed when it ends
        if isinstance(tok, Probe):
            self._on_probe(tok)
            return
        if tok.quiet >= self.rules.round_length and self.rules.may_declare(self.name) and self.may_end(tok):
            self.declare(tok, blocked=tok.stalled)
            return
        self.take_turn(tok)

    def may_end(self, tok: YourTurn) -> bool:
        """Whether the market may end at this holder (the OpTrader also checks itself)."""
        return not tok.op_left

    def take_turn(self, tok: YourTurn) -> None:
        """Auction what there is to sell, or pass at once."""
        offer = self.sell_now()
        if offer:
            self.open_auction(offer, self.deadline(), announce=self.announce(), **self.invitations(offer))
        else:  # nothing to sell; pass once earlier awards are answered (or the wait times out)
            self.when_settled(self.end_turn)

    def after_auction(self, rec: AuctionRecord) -> None:
        if self.sync is Sync.ASYNC:
            self.when_settled(self.async_step)
            return
        self.when_settled(self.end_turn)

    def end_turn(self) -> None:
        """The turn's auction is cleared and settled: pass the token."""
        tok = self.holding
        if isinstance(tok, YourTurn):
            self.pass_turn(tok)

    def pass_turn(self, tok: YourTurn) -> None:
        """Pass the token: its quiet count goes on only if ownership did not change here."""
        stuck = self.stalled()
        busy = self.dirty or (bool(self.outbox) and not stuck)
        quiet = 0 if busy else tok.quiet + 1
        stalled = stuck if busy else (tok.stalled or stuck)
        self.dirty = False
        probe = replace(tok, quiet=quiet)
        recipient = self.rules.next_holder(probe, self.name)
        rounds = tok.rounds + (1 if self.rules.starts_round(recipient) else 0)
        op_left = self.op_left(tok)
        self.pass_token(
            self.advance(tok, recipient=recipient, quiet=quiet, stalled=stalled, op_left=op_left, rounds=rounds)
        )

    def skip(self, tok: Token) -> Token:
        """The recipient is skipped: its turn passes without an auction.

        A trader declared dead holds nothing (its tasks were taken back), so
        its turn is quiet.  A trader that merely did not answer may be alive
        with business of its own: its turn counts as quiet only with the
        ``stalled`` flag raised, so that a round completed this way ends in a
        *blocked* announcement, not a quiescent one.
        """
        gone = tok.recipient in self.dead
        stalled = tok.stalled or not gone
        if isinstance(tok, Probe):
            nxt = self._ring_next(tok.recipient)
            return replace(tok, seq=tok.seq + 1, recipient=nxt, quiet=tok.quiet + 1, stalled=stalled)
        quiet = tok.quiet + 1
        recipient = self.rules.next_holder(replace(tok, quiet=quiet), tok.recipient)
        rounds = tok.rounds + (1 if self.rules.starts_round(recipient) else 0)
        return replace(
            tok, seq=tok.seq + 1, turns=tok.turns + 1, recipient=recipient, quiet=quiet, rounds=rounds,
            stalled=stalled,
        )  # fmt: skip

    # ------------------------------------------------------------ asynchronous
    def _ring_next(self, name: str) -> str:
        members = self.team.members
        return members[(members.index(name) + 1) % len(members)]

    def settled(self) -> bool:
        """Every award answered, or only awards to buyers that do not answer are left."""
        return not self.outbox or self.stalled()

    def passive(self) -> bool:
        """No auction open, every award answered (or stalled), nothing to sell now."""
        return self.auction is None and self._settled is None and self.settled() and not self.sell_now()

    def _on_probe(self, tok: Probe) -> None:
        if tok.changes > self.market_version:
            self.market_version = tok.changes
            self.market_moved()
        if tok.quiet >= len(self.team.members) and self.clean and self.passive():
            self.declare(tok, blocked=tok.stalled or self.stalled())
            return
        self.async_step()

    def market_moved(self) -> None:
        """The probe says ownership changed elsewhere since this trader last saw it."""

    def async_step(self) -> None:
        """Asynchronous mode: pass the probe on (once no auction of ours is open), then auction
        if there is something to sell."""
        if self.sync is not Sync.ASYNC or not self.alive:
            return
        tok = self.holding
        if isinstance(tok, Probe) and self.auction is None and self._settled is None:
            quiet = tok.quiet + 1 if self.clean and self.passive() else 0
            stalled = (tok.stalled if quiet else False) or self.stalled()
            changes = tok.changes + self.local_changes
            self.local_changes = 0
            self.clean = True
            self.market_version = max(self.market_version, changes)
            nxt = self._ring_next(self.name)
            rounds = tok.rounds + (1 if nxt == self.team.members[0] else 0)
            self.pass_token(
                self.advance(tok, recipient=nxt, quiet=quiet, changes=changes, rounds=rounds, stalled=stalled)
            )
        if self.auction is None and self._settled is None and self.settled():
            offer = self.sell_now()
            if offer and self.parked is not None:
                self.wake()  # new business while parked: a new epoch, its probe first
            elif offer and self.may_open() and self.ready_to_open():
                self.clean = False
                self.auction_started()
                self.open_auction(offer, self.deadline(), announce=self.announce(), **self.invitations(offer))

    def may_open(self) -> bool:
        """Whether the asynchronous rules let this trader open an auction now."""
        return True

    def ready_to_open(self) -> bool:
        """Whether to open now, or after a short random wait (subclasses)."""
        return True

    def auction_started(self) -> None:
        """An asynchronous auction is about to open (subclasses reset their wish)."""

    def changed_while_parked(self) -> bool:
        return bool(self.sell_now()) if self.sync is Sync.ASYNC else False
