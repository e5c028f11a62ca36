"""Tests of marsmarket.market.turns: who holds the token next in each mode's ring."""

from __future__ import annotations

import pytest

from marsmarket.market.messages import YourTurn
from marsmarket.market.modes import Mode
from marsmarket.market.turns import OPTRADER, Team, TurnRules

TEAM = Team(("r1", "r2", "r3", "r4"))


def _token(quiet: int = 0, resume: int = 0) -> YourTurn:
    return YourTurn(0, OPTRADER, 1, OPTRADER, "r1", quiet=quiet, resume=resume)


@pytest.mark.parametrize("mode", [Mode.OTRAND, Mode.OTFIRST, Mode.OTNORM])
def test_the_token_goes_round_the_whole_team_in_order(mode: Mode) -> None:
    """OpTrader, r1, ..., r4, then the OpTrader again: every member once per round."""
    rules = TurnRules(mode, TEAM)
    ring = (OPTRADER, *TEAM.robots)
    assert rules.ring == ring and rules.round_length == 5
    assert [rules.next_holder(_token(), h) for h in ring] == [(r, 0) for r in (*ring[1:], ring[0])]


def test_in_otafter_the_robots_take_turns_in_order_and_a_quiet_round_calls_the_optrader() -> None:
    """r1 -> r2 -> r3 -> r4 -> r1 while trades happen; after a full quiet round of robots the OpTrader has the
    token, and it hands it back where the robots' ring left off."""
    rules = TurnRules(Mode.OTAFTER, TEAM)
    robots = TEAM.robots
    assert rules.ring == robots
    for i, holder in enumerate(robots):
        nxt = (i + 1) % len(robots)
        assert rules.next_holder(_token(quiet=0), holder) == (robots[nxt], nxt)
        assert rules.next_holder(_token(quiet=len(robots)), holder) == (OPTRADER, nxt)
    assert rules.next_holder(_token(resume=2), OPTRADER) == ("r3", 2)


def test_without_robot_auctions_every_turn_is_the_optraders() -> None:
    """NRTA's ring is the OpTrader alone: a robot that took the token (it woke the market) hands it to it."""
    rules = TurnRules(Mode.NRTA, TEAM)
    assert rules.ring == (OPTRADER,)
    assert rules.next_holder(_token(), "r2") == (OPTRADER, 0)
    assert rules.next_holder(_token(), OPTRADER) == (OPTRADER, 0)
