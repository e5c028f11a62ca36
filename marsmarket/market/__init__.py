"""The market: messages, traders, clearing, ledger, round-robin session, modes."""

from marsmarket.market.clearing import clear_optrader, clear_random, clear_robotrader
from marsmarket.market.ledger import Account, Ledger
from marsmarket.market.messages import Award, AwardAck, AwardReject, Bid, CallForBids, Message
from marsmarket.market.modes import MODES, MarketConfig, Mode
from marsmarket.market.result import MarketMonitor, MarketResult
from marsmarket.market.session import MarketSession, run_market
from marsmarket.market.traders import OPTRADER, AuctionRecord, OpTrader, RoboTrader, Trader

__all__ = [
    "MODES",
    "OPTRADER",
    "Account",
    "AuctionRecord",
    "Award",
    "AwardAck",
    "AwardReject",
    "Bid",
    "CallForBids",
    "Ledger",
    "MarketConfig",
    "MarketMonitor",
    "MarketResult",
    "MarketSession",
    "Message",
    "Mode",
    "OpTrader",
    "RoboTrader",
    "Trader",
    "clear_optrader",
    "clear_random",
    "clear_robotrader",
    "run_market",
]
