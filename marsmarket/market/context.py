"""What every trader of one market shares: its clock, its bus and the market's rules.

Each trader is built from one :class:`MarketContext` plus what is its own
(its name, its side of the ledger and, for a rover, its scheduler and its
random streams), the way PyVRP builds its solver from one parameters object
and a few collaborators.  A session, a mission and a fleet process each make
one context and hand it to every trader they start, so adding a market rule
is one field here, not one more positional argument threaded through every
trader, agent and factory.
"""

from __future__ import annotations

from dataclasses import dataclass

from marsmarket.bus.base import Bus, Clock
from marsmarket.errors import InputError
from marsmarket.market.modes import MarketConfig, Mode
from marsmarket.market.turns import Team

__all__ = ["MarketContext"]


@dataclass(frozen=True)
class MarketContext:
    """The clock, the bus and the rules that every trader of one market shares.

    Parameters
    ----------
    clock, bus
        The traders' time source and transport (protocols: the simulated
        bus or the Zenoh bus, the simulation's or the wall clock).
    config
        The market's parameters (epsilon, auction time, timeouts,
        synchronisation, clearing, contracts, pricing).
    team
        The traders of the market (the OpTrader and the rovers, in order).
    mode
        The auction mode (NRTA, OTrand, OTfirst, OTnorm, OTafter).
    mapa
        The most awards per OpTrader auction (Goldberg et al. 2003, Sec. 5).
    constrained
        Whether the rovers plan with windows, shifts, end points or
        capacities (:mod:`marsmarket.feasible`): then a task that no rover can
        fit draws no bid, and the market may end with it still held by the
        OpTrader (:class:`~marsmarket.market.optrader.OpTrader`).

    Examples
    --------
    >>> from marsmarket.bus.sim import Simulation, SimBus
    >>> sim = Simulation()
    >>> ctx = MarketContext(sim, SimBus(sim), MarketConfig(), Team(("r1", "r2")), Mode.OTNORM, mapa=3)
    >>> ctx.mapa, ctx.team.members
    (3, ('<optrader>', 'r1', 'r2'))
    """

    clock: Clock
    bus: Bus
    config: MarketConfig
    team: Team
    mode: Mode
    mapa: int = 1
    constrained: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.mapa, bool) or not isinstance(self.mapa, int) or not 1 <= self.mapa <= 10_000:
            raise InputError(f"must be an integer in [1, 10000], got {self.mapa!r}", field="mapa")
