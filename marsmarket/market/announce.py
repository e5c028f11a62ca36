"""Announcing quiescence: the detector tells everyone, every trader parks, a blocked market retries.

The holder of the token that detects quiescence announces
:class:`~marsmarket.market.messages.Quiescent` to everyone (resent until each
:class:`~marsmarket.market.messages.QuiescentAck`); a trader that has heard it
is *parked*.  An announcement marked *blocked* (somebody did not answer, maybe
only through loss) makes every trader try the market again later, staggered by
rank.  Waking a parked market is the token ring's
(:meth:`~marsmarket.market.ring.TokenRing.wake`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

from marsmarket.market.messages import Key, Quiescent, QuiescentAck, token_key

if TYPE_CHECKING:
    from marsmarket.market.modes import MarketConfig
    from marsmarket.market.protocol import Trader, TraderObserver
    from marsmarket.market.ring import Token
    from marsmarket.market.turns import Team

__all__ = ["QuiescenceAnnouncer"]


class QuiescenceAnnouncer:
    """Mixin of :class:`~marsmarket.market.protocol.Trader`: quiescence announcements and parking.

    Examples
    --------
    >>> from marsmarket.market.protocol import Trader
    >>> issubclass(Trader, QuiescenceAnnouncer)
    True
    """

    if TYPE_CHECKING:  # the trader's fields and methods these methods use
        name: str
        config: MarketConfig
        team: Team
        observer: TraderObserver
        seen: Key | None
        holding: Token | None
        outgoing: Token | None
        parked: Quiescent | None
        dead: set[str]
        dirty: bool
        _announce: dict[str, int]

        def send(self, recipient: str, message: Any) -> None: ...
        def after(self, delay: float, action: Callable[[], None]) -> None: ...
        def patience(self) -> float: ...
        def new_epoch(self) -> Key: ...
        def start_token(self, key: Key) -> None: ...
        def wake(self) -> None: ...

    def declare(self, tok: Token, *, blocked: bool = False) -> None:
        """Announce quiescence (or a blocked market) to everyone."""
        turns, rounds = tok.turns, tok.rounds
        q = Quiescent(tok.epoch, tok.origin, tok.seq, self.name, blocked, turns, rounds)
        self.holding = None
        self._announce = dict.fromkeys(self.team.peers(self.name), 0)
        self._park(q)
        self._announce_round(q)

    def retry_after(self) -> float:
        """Seconds after a blocked announcement before this trader tries the market again
        (staggered by rank, so the first to try wakes the others)."""
        members = self.team.members
        slot = self.config.auction_seconds + self.patience()
        return 2 * len(members) * slot + members.index(self.name) * slot

    def _retry(self, q: Quiescent) -> None:
        if self.parked is q:
            self.parked = None
            self.start_token(self.new_epoch())

    def _announce_key(self) -> Key | None:
        q = self.parked
        return None if q is None or q.detector != self.name else token_key(q)

    def _announce_round(self, q: Quiescent) -> None:
        if self.parked is not q:
            return
        for peer in sorted(self._announce):  # until each answers (a trader that is down hears it when back)
            if peer in self.dead:
                del self._announce[peer]
                continue
            self._announce[peer] += 1
            self.send(peer, q)
        if self._announce:
            self.after(self.config.ack_timeout, lambda: self._announce_round(q))

    def _on_quiescent(self, q: Quiescent) -> None:
        self.send(q.detector, QuiescentAck(q.epoch, q.origin, q.seq, self.name))
        key = token_key(q)
        if self.seen is not None and key < self.seen:
            return  # the market moved on since
        if self.parked is not None and token_key(self.parked) == key:
            return
        self.seen = key
        self.holding = None
        self._park(q)

    def _park(self, q: Quiescent) -> None:
        self.parked = q
        self.outgoing = None
        self.observer.on_parked(cast("Trader", self), q)
        self.on_quiescent(q)
        if q.blocked:  # somebody did not answer: try the market again later (it may have been loss)
            self.after(self.retry_after(), lambda: self._retry(q))
        if self.dirty and q.detector != self.name and self.changed_while_parked():
            self.wake()

    def on_quiescent(self, announcement: Quiescent) -> None:
        """The market is parked (subclasses: a rover starts executing at the first quiescence)."""

    def changed_while_parked(self) -> bool:
        """Whether this trader has business that a parked market must hear of (subclasses)."""
        return False
