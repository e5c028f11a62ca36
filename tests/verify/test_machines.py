"""The stateful protocol test: turns, deliveries, clock, kills, revivals and fault switches."""

from __future__ import annotations

from hypothesis import settings

from verify.machines import MarketMachine

TestMarketProtocol = MarketMachine.TestCase
TestMarketProtocol.settings = settings(settings.default, stateful_step_count=40)
TestMarketProtocol.__doc__ = "Ownership, ledger and clearing invariants hold after every step; the final plan is valid."
