"""The typed messages traders exchange over a bus (and nothing else).

Three families:

* **Contracts** (Goldberg et al. 2003, Sec. 4): an auctioneer's
  :class:`CallForBids`, the bidders' :class:`Bid` (or :class:`Decline`), the seller's
  :class:`Award` and the buyer's :class:`AwardAck` or :class:`AwardReject`.
* **Coordination**: the round-robin token :class:`YourTurn` (Sec. 5: "each
  trader has the exclusive right to hold an auction during its turn"), the
  asynchronous mode's termination :class:`Probe`, their :class:`TokenAck`,
  and the :class:`Quiescent` announcement with its :class:`QuiescentAck`.
* **Task data**: a bidder named a task it does not know asks with a
  :class:`TaskQuery`; the auctioneer answers with :class:`TaskData`
  (:mod:`marsmarket.market.told`).

Every message is a frozen dataclass of plain values, so a networked bus can
encode it (:mod:`marsmarket.bus.codec`).
"""

from __future__ import annotations

from dataclasses import dataclass

from marsmarket.market.roster import Member
from marsmarket.problem import Rover, Task

__all__ = [
    "WIRE_TYPES",
    "Award",
    "AwardAck",
    "AwardReject",
    "Bid",
    "CallForBids",
    "Decline",
    "Disclosure",
    "Message",
    "Probe",
    "Quiescent",
    "QuiescentAck",
    "TaskData",
    "TaskQuery",
    "TokenAck",
    "YourTurn",
    "token_key",
]


@dataclass(frozen=True, slots=True)
class CallForBids:
    """An auctioneer offers ``tasks``; bids are taken until ``closes_at`` (its own clock).

    ``best`` > 0 asks each bidder for only its ``best`` lowest prices (ties
    by task order): the OpTrader's clearing (the lowest bids first, one task
    per bidder, at most MAPA per auction) can never award a bidder a task
    beyond its MAPA cheapest, so the rest of a bid would only be read and
    dropped.  0 asks for every price (a RoboTrader's clearing weighs each
    price against its own reserve for that task).

    Bundle contracts (:mod:`marsmarket.market.bundles`): ``bundles`` are
    bundles of the offered tasks the auctioneer also sells whole (a
    RoboTrader's adjacent pairs); ``bundle_size`` > 1 invites bidders to bid
    on bundles of up to that many offered tasks of their own choosing (the
    OpTrader's combinatorial clearing).  Each is priced as one insertion.

    Swap contracts (:mod:`marsmarket.market.swaps`): ``swaps`` invites each
    bidder to offer exchanges of one of its tasks for one of ``tasks``,
    which a RoboTrader lists in its route's order.  Pair contracts
    (:mod:`marsmarket.market.pairs`): ``pairs`` invites each bidder to
    propose a new split of both routes (``tasks`` is then the whole route).
    With either, ``seller`` is what the auctioneer discloses of itself
    (where it is now, its speed, its instruments): a bidder prices the
    seller's side from that and the announced route alone.

    ``reserves`` are the auctioneer's reserves of ``tasks`` (in their
    order; ``-inf``: not for sale) and ``bundle_reserves`` those of
    ``bundles``: a price not strictly below its reserve can never win the
    seller's clearing, so a bidder sends only the prices below them and
    declines (:class:`Decline`) when none is left.  Empty: unbounded (the
    OpTrader's).

    ``info`` is the data of the offered tasks this bidder has not yet shown
    it knows (in ``tasks``' order; :mod:`marsmarket.market.told`): a
    bidder knows a task only from the messages that name it
    (docs/architecture.md, "What each agent knows").
    """

    auction: int
    auctioneer: str
    tasks: tuple[str, ...]
    closes_at: float
    best: int = 0
    bundles: tuple[tuple[str, ...], ...] = ()
    bundle_size: int = 0
    swaps: bool = False
    pairs: bool = False
    seller: Disclosure | None = None
    reserves: tuple[float, ...] = ()
    bundle_reserves: tuple[float, ...] = ()
    info: tuple[Task, ...] = ()

    def __post_init__(self) -> None:
        for name, values, of in (("reserves", self.reserves, self.tasks), ("bundle_reserves", self.bundle_reserves,
                                                                           self.bundles)):  # fmt: skip
            if values and (len(values) != len(of) or not set(map(type, values)) <= _NUMBERS):
                raise ValueError(f"{name} must be one number for each of the {len(of)} offered, got {values!r}")


@dataclass(frozen=True, slots=True)
class Decline:
    """``bidder`` answers the call of ``auction`` with no bid: nothing it could offer beats the call's reserves,
    it can do none of the tasks, or it may not bid now (busy in another auction, locked on a swap).

    An auctioneer clears as soon as every live peer it called has bid or declined; the call's deadline is
    only the timeout for the silent ones.  ``read`` says whether the bidder read the call (learned the task
    data it carried, :mod:`marsmarket.market.told`): a rover that may not bid declines unread.

    Examples
    --------
    >>> Decline(4, "r2").read
    True
    """

    auction: int
    bidder: str
    read: bool = True


@dataclass(frozen=True, slots=True)
class Disclosure:
    """What a RoboTrader tells bidders of itself with a swap or pair call: where it is now, how fast it goes,
    what it carries (``None``: any instrument); its route is the call's ``tasks``.

    Examples
    --------
    >>> Disclosure(10.0, 5.0, 1.5, ("drill",)).instruments
    ('drill',)
    """

    x: float
    y: float
    speed: float
    instruments: tuple[str, ...] | None = None


@dataclass(frozen=True, slots=True)
class Bid:
    """A bidder's binding prices (cost + epsilon) for tasks of one auction.

    ``bundles`` are its prices for bundles (the cost of inserting all of a
    bundle's tasks at once, + epsilon), each to be won whole or not at all.
    ``swaps`` are its exchange offers ``(task, give, price)``: it takes the
    auctioneer's ``task`` and gives its own ``give`` for ``price`` (the
    change of its own cost + epsilon; negative: the bidder pays).
    ``pairs`` are its pair proposals ``(route for the auctioneer, route for
    itself, price)``: both routes re-planned together, the price being the
    change of its own cost + epsilon.  ``info`` is the data of the bidder's
    own tasks that its swaps and pairs would give the auctioneer.
    """

    auction: int
    bidder: str
    prices: tuple[tuple[str, float], ...]
    bundles: tuple[tuple[tuple[str, ...], float], ...] = ()
    swaps: tuple[tuple[str, str, float], ...] = ()
    pairs: tuple[tuple[tuple[str, ...], tuple[str, ...], float], ...] = ()
    info: tuple[Task, ...] = ()


@dataclass(frozen=True, slots=True)
class Award:
    """The seller hands ``task`` to ``buyer`` for ``price``.

    Ownership moves when the buyer takes it; the seller keeps it in its
    outbox and resends it until the buyer's :class:`AwardAck` (or
    :class:`AwardReject`) arrives.  A ``mandatory`` award (OTrand's random
    assignment, a forced re-sale) cannot be refused for its price; a
    ``give_back`` award returns a task a rover cannot do to the OpTrader
    (price 0), which re-auctions it.  A bundle award also carries the other
    tasks of the bundle in ``bundle``: it is one contract, taken or refused
    whole (:attr:`tasks` is all of them).

    A swap (:mod:`marsmarket.market.swaps`) is two awards: the seller's
    names in ``exchange`` the buyer's task it wants back; the buyer, taking
    it, gives that task back at once in a mandatory *return* award whose
    ``answers`` is the first award's id.  A pair contract
    (:mod:`marsmarket.market.pairs`) moves any number of tasks each way:
    ``exchange`` are all the tasks the seller wants back (maybe none) and
    ``route`` is the buyer's schedule after the contract, in the order it
    was priced.  ``info`` is the data of the tasks it moves (:attr:`tasks`).
    """

    award: str
    auction: int
    seller: str
    buyer: str
    task: str
    price: float
    mandatory: bool = False
    give_back: bool = False
    bundle: tuple[str, ...] = ()
    exchange: tuple[str, ...] = ()
    answers: str = ""
    route: tuple[str, ...] = ()
    info: tuple[Task, ...] = ()

    @property
    def tasks(self) -> tuple[str, ...]:
        """Every task this award moves (``task`` first).

        Examples
        --------
        >>> Award("op#1", 1, "op", "r1", "a", 3.0, bundle=("b",)).tasks
        ('a', 'b')
        """
        return (self.task, *self.bundle)

    @property
    def label(self) -> str:
        """The tasks as one ledger label (``a+b`` for a bundle)."""
        return "+".join(self.tasks)


@dataclass(frozen=True, slots=True)
class AwardAck:
    """The buyer has taken ``task`` under award ``award`` (idempotent)."""

    award: str
    buyer: str
    seller: str
    task: str


@dataclass(frozen=True, slots=True)
class AwardReject:
    """The buyer refuses award ``award``: its route changed since it bid (a late
    award reached it first) and the task would now cost it more than the
    price.  The task goes back to the seller, who refunds itself."""

    award: str
    buyer: str
    seller: str
    task: str


@dataclass(frozen=True, slots=True)
class YourTurn:
    """The round-robin token: its holder may hold one auction, then passes it on.

    A token is identified by ``(epoch, origin, seq)``: ``epoch`` counts the
    market's phases (a new one starts when a parked market wakes, or when a
    lost token is regenerated), ``origin`` is the trader that started the
    epoch and ``seq`` counts passes.  A trader accepts only a token whose key
    is greater than every key it has seen, so duplicates and stale copies die.

    ``quiet`` counts consecutive turns that ended with no ownership change at
    their holder; ``op_left`` is whether the OpTrader held tasks a rover can
    do at its last pass; ``stalled`` whether, in the current quiet window, a
    trader still had an award out to a buyer that does not answer.
    """

    epoch: int
    origin: str
    seq: int
    sender: str
    recipient: str
    quiet: int = 0
    op_left: bool = True
    stalled: bool = False
    turns: int = 0
    rounds: int = 0


@dataclass(frozen=True, slots=True)
class Probe:
    """The asynchronous mode's termination probe (a coloured token).

    It travels the ring of all traders; its holder passes it on once it is
    passive.  ``quiet`` counts consecutive holders that were passive and did
    nothing (no auction, no ownership change) since the probe last left
    them; ``changes`` is the number of ownership changes the ring has seen,
    which tells a rover that the market moved since its last auction;
    ``stalled`` whether, in the quiet window, a holder still had an award out
    to a buyer that does not answer.
    """

    epoch: int
    origin: str
    seq: int
    sender: str
    recipient: str
    quiet: int = 0
    changes: int = 0
    stalled: bool = False
    turns: int = 0
    rounds: int = 0


@dataclass(frozen=True, slots=True)
class TokenAck:
    """Receipt of the token (or probe) with key ``(epoch, origin, seq)``."""

    epoch: int
    origin: str
    seq: int
    sender: str


@dataclass(frozen=True, slots=True)
class Quiescent:
    """``detector`` saw a full quiet round: the market is quiescent (execution may start).

    ``blocked`` means the round was quiet only because an award is still out
    to a buyer that does not answer (a trader that is down): nothing more can
    move until it is back, and the market is not quiescent.
    """

    epoch: int
    origin: str
    seq: int
    detector: str
    blocked: bool = False
    turns: int = 0
    rounds: int = 0


@dataclass(frozen=True, slots=True)
class QuiescentAck:
    """``sender`` has heard the announcement with key ``(epoch, origin, seq)``."""

    epoch: int
    origin: str
    seq: int
    sender: str


@dataclass(frozen=True, slots=True)
class TaskQuery:
    """``sender`` was named ``tasks`` in a call of the recipient but does not know them (it asks for their data)."""

    sender: str
    tasks: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class TaskData:
    """``sender`` answers a :class:`TaskQuery`: ``info`` is the data of the asked tasks it named in a call."""

    sender: str
    info: tuple[Task, ...]


Message = (
    CallForBids | Bid | Decline | Award | AwardAck | AwardReject | YourTurn | Probe | TokenAck | Quiescent
    | QuiescentAck | TaskQuery | TaskData
)  # fmt: skip

Key = tuple[int, str, int]


#: The types a reserve may have (a bool is no reserve).
_NUMBERS = frozenset({int, float})


#: The market's message types, for a wire format (:class:`~marsmarket.bus.codec.JsonCodec`).
#: ``Rover`` and ``Member`` are not messages: a session with a codec builds every agent from the bytes of its own
#: configuration (its rover, or the OpTrader's tasks and roster), so no agent shares an object with another.
WIRE_TYPES: tuple[type, ...] = (
    Task, Rover, Member, CallForBids, Disclosure, Bid, Decline, Award, AwardAck, AwardReject, YourTurn, Probe,
    TokenAck, Quiescent, QuiescentAck, TaskQuery, TaskData,
)  # fmt: skip


def token_key(msg: YourTurn | Probe | TokenAck | Quiescent | QuiescentAck) -> Key:
    """The ordering key ``(epoch, origin, seq)`` of a token or of its acknowledgement.

    Examples
    --------
    >>> token_key(YourTurn(2, "r1", 7, "r1", "r2")) > token_key(YourTurn(1, "r9", 90, "r9", "r1"))
    True
    """
    return (msg.epoch, msg.origin, msg.seq)
