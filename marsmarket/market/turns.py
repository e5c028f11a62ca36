"""Who may auction when: the round-robin turn rules of each mode, and the team.

Goldberg et al. (2003, Sec. 5) run "a round robin series of auctions, where
each trader has the exclusive right to hold an auction during its turn"; the
OpTrader's place in the series is the auction mode.  Here the turn is a
token (:class:`~marsmarket.market.messages.YourTurn`) passed from trader to
trader; :class:`TurnRules` says, from the token alone, to whom its holder
passes it and whether the holder may announce quiescence.  Nothing here
looks at another trader's state.

* NRTA (and the baseline): the ring is the OpTrader alone, which passes the
  token to itself; RoboTraders never auction.
* OTnorm, OTrand: the ring is OpTrader, r1, ..., rm.
* OTfirst: the same ring, but the OpTrader keeps the token, auction after
  auction, while it has tasks a rover can do (it "auctions off all of its
  tasks before the RoboTraders auction any"); later it sells only what comes
  back to it.
* OTafter: the ring is r1, ..., rm and the OpTrader's place is between rm
  and r1, where it auctions "only if the previous round had no tasks
  awarded": after rm's turn, if the round r1..rm had no ownership change,
  the token goes to the OpTrader, which auctions (or, with nothing left to
  sell, announces quiescence) and hands the token to r1; otherwise rm
  passes it to r1 (the OpTrader's turn passes without an auction).  Quiet
  turns in a row that span two rounds do not call the OpTrader: its turn
  is at the round's end, as in OTnorm's ring.

Quiescence (Sec. 5: "no auctions after a one or two rounds") is a full round
of turns with no ownership change while the OpTrader has nothing left:
token-ring termination detection in the style of Dijkstra, Feijen and van
Gasteren (1983), where a turn's holder "blackens" the token (resets
``quiet``) if ownership changed at it since it last passed the token or an
award of its is still unanswered.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from marsmarket.errors import InputError
from marsmarket.market.messages import YourTurn
from marsmarket.market.modes import Mode

__all__ = ["OPTRADER", "Sync", "Team", "TurnRules"]

#: Name of the OpTrader on the bus.
OPTRADER = "<optrader>"


class Sync(StrEnum):
    """How auctions are synchronised.

    * ``ROUND_ROBIN``: the paper's experiment, one auction at a time, in turns.
    * ``ASYNC``: any trader auctions when it has something to sell; a
      RoboTrader bids in at most one external auction at a time and sets its
      own deadlines after those it bids in (Sec. 4).
    """

    ROUND_ROBIN = "round-robin"
    ASYNC = "async"

    @classmethod
    def parse(cls, value: str | Sync) -> Sync:
        """The synchronisation named ``value``.

        Examples
        --------
        >>> Sync.parse("async")
        <Sync.ASYNC: 'async'>
        """
        if isinstance(value, Sync):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            names = ", ".join(s.value for s in cls)
            raise InputError(f"unknown synchronisation {value!r} (one of {names})", field="sync") from None


@dataclass(frozen=True)
class Team:
    """The traders of one market: the OpTrader and the rovers, in a fixed order.

    Every trader knows the team (it is the scenario's rover list), as a
    robot team knows its members; nothing else is shared.

    Examples
    --------
    >>> Team(("r1", "r2")).members
    ('<optrader>', 'r1', 'r2')
    """

    robots: tuple[str, ...]
    op: str = OPTRADER

    @property
    def members(self) -> tuple[str, ...]:
        """Every trader, the OpTrader first."""
        return (self.op, *self.robots)

    def peers(self, name: str) -> tuple[str, ...]:
        """Everyone but ``name``."""
        return tuple(n for n in self.members if n != name)

    def bidders(self, name: str) -> tuple[str, ...]:
        """The rovers but ``name``: whom ``name``'s calls for bids wait for (the OpTrader never buys).

        Examples
        --------
        >>> Team(("r1", "r2")).bidders("r1"), Team(("r1", "r2")).bidders(OPTRADER)
        (('r2',), ('r1', 'r2'))
        """
        return tuple(n for n in self.robots if n != name)


@dataclass(frozen=True)
class TurnRules:
    """The round-robin rules of one mode for one team.

    Examples
    --------
    >>> rules = TurnRules(Mode.OTNORM, Team(("r1", "r2")))
    >>> rules.ring, rules.round_length
    (('<optrader>', 'r1', 'r2'), 3)
    >>> rules.next_holder(YourTurn(0, "<optrader>", 1, "<optrader>", "r2", quiet=0), "r2")
    '<optrader>'
    """

    mode: Mode
    team: Team

    @property
    def ring(self) -> tuple[str, ...]:
        """The traders the token visits in turn."""
        if not self.mode.robots_auction:
            return (self.team.op,)
        if self.mode is Mode.OTAFTER:
            return self.team.robots
        return self.team.members

    @property
    def round_length(self) -> int:
        """Quiet turns that make a round with no award (the quiescence window)."""
        return len(self.ring)

    def first(self) -> str:
        """Who holds the token first: the OpTrader (its tasks are the market's start)."""
        return self.team.op

    def may_declare(self, holder: str) -> bool:
        """Whether ``holder`` may announce quiescence (in OTafter only the OpTrader does).

        Examples
        --------
        >>> TurnRules(Mode.OTAFTER, Team(("r1",))).may_declare("r1")
        False
        """
        return not (self.mode is Mode.OTAFTER and holder != self.team.op)

    def next_holder(self, token: YourTurn, holder: str) -> str:
        """To whom ``holder`` passes a token whose new ``quiet`` count is ``token.quiet``."""
        ring = self.ring
        if self.mode is Mode.OTAFTER:
            if holder == self.team.op:
                return ring[0]
            i = ring.index(holder)
            if i == len(ring) - 1 and token.quiet >= len(ring):  # the round r1..rm had no award: the OpTrader's
                return self.team.op
            return ring[(i + 1) % len(ring)]
        if holder not in ring:  # e.g. a trader that woke the market but is not in the ring
            return ring[0]
        i = ring.index(holder)
        return ring[(i + 1) % len(ring)]

    def starts_round(self, recipient: str) -> bool:
        """Whether handing the token to ``recipient`` starts a new round."""
        return recipient == self.ring[0]
