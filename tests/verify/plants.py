"""Planted defects shared by the verification tests."""

from __future__ import annotations

from typing import Any

import pytest

from marsmarket.market.robotrader import RoboTrader


def announce_no_reserves(monkeypatch: pytest.MonkeyPatch) -> None:
    """Plant: rovers announce no reserves with their calls, so bidders price every task they can do (as the
    calls of a seller whose clearing ignores its reserves would have to)."""
    honest = RoboTrader.invitations

    def unbounded(self: RoboTrader, offer: tuple[str, ...]) -> dict[str, Any]:
        fields = honest(self, offer)
        fields.pop("reserves", None)
        fields.pop("bundle_reserves", None)
        return fields

    monkeypatch.setattr(RoboTrader, "invitations", unbounded)
