"""The constrained market under the hypothesis state machine (windows, shifts, ends, capacities)."""

from __future__ import annotations

from hypothesis import given, settings

from marsmarket.problem import Problem
from marsmarket.verify.constrained_machine import ConstrainedMarketMachine
from marsmarket.verify.strategies import constrained_problems

TestConstrainedMarket = ConstrainedMarketMachine.TestCase


@given(constrained_problems())
@settings(max_examples=30)
def test_drawn_problems_are_constrained_without_joint_tasks(problem: Problem) -> None:
    """Every drawn problem is constrained and has no joint tasks (what the market plans under constraints)."""
    assert problem.constrained
    assert all(t.together is None for t in problem.tasks)
