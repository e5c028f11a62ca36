"""The token ring every trader shares: passing the turn by message, skipping the silent, regenerating a lost token.

Token protocol: the holder of a token (the round-robin :class:`~marsmarket.market.messages.YourTurn`,
or the asynchronous mode's :class:`~marsmarket.market.messages.Probe`) passes it by message and resends
it until the recipient's :class:`~marsmarket.market.messages.TokenAck`; a recipient that does not answer
``token_tries`` sends is skipped.  A trader accepts only tokens whose key is
above every key it has seen, so copies die.  A trader that sees no sign of
the token for a long while (its watchdog) regenerates it in a new epoch.
A parked trader with new business (a task came back to it) wakes the market
by starting a new epoch (:meth:`TokenRing.wake`).

What a trader does on its turn is its subclass's
(:mod:`marsmarket.market.traders`); announcing quiescence is
:mod:`marsmarket.market.announce`'s.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

from marsmarket.market.messages import Key, Probe, TokenAck, YourTurn, token_key

if TYPE_CHECKING:
    from marsmarket.bus.base import Clock
    from marsmarket.market.messages import Quiescent
    from marsmarket.market.modes import MarketConfig
    from marsmarket.market.protocol import Trader, TraderObserver
    from marsmarket.market.rto import RetransmitTimer
    from marsmarket.market.turns import Team

__all__ = ["Token", "TokenRing"]

log = logging.getLogger("marsmarket")

Token = YourTurn | Probe


class TokenRing:
    """Mixin of :class:`~marsmarket.market.protocol.Trader`: the token's passing, acknowledgement and watchdog.

    Examples
    --------
    >>> from marsmarket.market.protocol import Trader
    >>> issubclass(Trader, TokenRing)
    True
    """

    if TYPE_CHECKING:  # the trader's fields and methods these methods use
        name: str
        clock: Clock
        config: MarketConfig
        team: Team
        observer: TraderObserver
        seen: Key | None
        holding: Token | None
        last_token: Token | None
        outgoing: Token | None
        parked: Quiescent | None
        last_sign: float
        down: set[str]
        dead: set[str]
        _out_tries: int
        _out_sent_at: float

        def send(self, recipient: str, message: Any) -> None: ...
        def after(self, delay: float, action: Callable[[], None]) -> None: ...
        def timer(self, peer: str) -> RetransmitTimer: ...
        def patience(self) -> float: ...
        def _answered(self, peer: str, resends: int, sent_at: float) -> None: ...

    def _ack_token(self, tok: Token) -> None:
        self.send(tok.sender, TokenAck(tok.epoch, tok.origin, tok.seq, self.name))

    def _fresh(self, key: Key) -> bool:
        return self.seen is None or key > self.seen

    def _on_token(self, tok: Token) -> None:
        if tok.sender != self.name:
            self._ack_token(tok)
        key = token_key(tok)
        if tok.recipient != self.name or not self._fresh(key):
            return  # a copy, a stale token, or a misaddressed one
        self.seen = key
        self.last_sign = self.clock.now
        self.parked = None
        self.holding = self.last_token = tok
        self.observer.on_token(cast("Trader", self), tok)
        self.on_token(tok)

    def on_token(self, tok: Token) -> None:
        """This trader now holds ``tok`` (subclasses take their turn)."""
        raise NotImplementedError

    def pass_token(self, tok: Token) -> None:
        """Hand ``tok`` (already addressed) on; resent until acknowledged."""
        self.holding = None
        for _ in self.team.members:  # hand over the turns of traders declared dead at once
            if tok.recipient not in self.dead:
                break
            tok = self.skip(tok)
        if tok.recipient == self.name:  # a ring of one: the next turn is ours again
            self.after(0.0, lambda: self._on_token(tok))
            return
        self.outgoing = tok
        self._out_tries = 0
        self._out_sent_at = self.clock.now
        self.send(tok.recipient, tok)
        self.after(self.timer(tok.recipient).wait(0), lambda: self._resend_token(tok))

    def _resend_token(self, tok: Token) -> None:
        if self.outgoing is not tok:
            return  # acknowledged (or superseded)
        self._out_tries += 1
        tries = 1 if tok.recipient in self.down else self.config.token_tries
        if self._out_tries >= tries or tok.recipient in self.dead:
            self.outgoing = None
            self.down.add(tok.recipient)
            log.debug("%s: %s does not take the token; skipping it", self.name, tok.recipient)
            self.pass_token(self.skip(tok))
            return
        self.send(tok.recipient, tok)
        self.after(self.timer(tok.recipient).wait(self._out_tries), lambda: self._resend_token(tok))

    def skip(self, tok: Token) -> Token:
        """The token to send instead of ``tok`` when its recipient does not answer."""
        raise NotImplementedError

    def _on_token_ack(self, ack: TokenAck) -> None:
        out = self.outgoing
        if out is not None and token_key(out) == token_key(ack) and ack.sender == out.recipient:
            self._answered(ack.sender, self._out_tries, self._out_sent_at)
            self.outgoing = None
            self.last_sign = self.clock.now
            self.down.discard(ack.sender)

    def new_epoch(self) -> Key:
        """The key of a token this trader starts now (a wake-up or a regeneration)."""
        epoch = 0 if self.seen is None else self.seen[0] + 1
        return (epoch, self.name, 0)

    def wake(self) -> None:
        """New business while parked: start a new epoch with this trader's own turn."""
        if self.parked is None or self.holding is not None:
            return
        self.parked = None
        self.start_token(self.new_epoch())

    def start_token(self, key: Key) -> None:
        """Create the first token of epoch ``key`` and take the turn (subclasses)."""
        raise NotImplementedError

    def regenerate_after(self) -> float:
        """Silence (s) after which this trader regenerates a lost token (staggered by rank)."""
        members = self.team.members
        slot = self.config.auction_seconds + 2 * self.patience()
        return 2 * len(members) * slot + members.index(self.name) * slot

    def watch(self) -> None:
        """Watchdog: regenerate the token after :meth:`regenerate_after` s with no sign of it.

        It looks again when the silence could first be long enough (signs of
        the token keep coming while the market is alive), or, when that moment
        has passed (it is parked or holds the token), one auction's time later.
        """
        idle = self.parked is None and self.holding is None and self.outgoing is None
        timeout = self.regenerate_after()
        now = self.clock.now
        if idle and now - self.last_sign > timeout:
            log.debug("%s: no sign of the token for %.1f s; regenerating it", self.name, timeout)
            self.last_sign = now
            self.start_token(self.new_epoch())
        left = self.last_sign + timeout - now
        due = left + 1e-6 if left > 0 else self.config.auction_seconds
        self.after(due, self.watch)

    def advance(self, tok: Token, **changes: Any) -> Token:
        """``tok`` one pass later, with ``changes`` applied."""
        return replace(tok, seq=tok.seq + 1, sender=self.name, turns=tok.turns + 1, **changes)
