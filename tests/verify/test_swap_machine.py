"""The stateful protocol test on fields placed so that swaps pay (verify.swap_machine)."""

from __future__ import annotations

from hypothesis import settings

from verify.swap_machine import SwapMachine

TestSwapProtocol = SwapMachine.TestCase
TestSwapProtocol.settings = settings(settings.default, stateful_step_count=40)
TestSwapProtocol.__doc__ = "Swaps stay whole and every invariant holds under faults, kills and revivals."
