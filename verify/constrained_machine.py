"""A hypothesis state machine that drives the market on constrained problems.

:class:`ConstrainedMarketMachine` builds a :class:`~marsmarket.market.MarketSession`
on a tiny problem with windows (tight or wide), shifts that may end early,
capacities that may bind and open, returning or lander ends
(:func:`~marsmarket.verify.strategies.constrained_problems`), in what the
market plans under constraints (round-robin turns, single contracts, the
paper's clearing, no message faults: :mod:`marsmarket.market.constrained`),
and interleaves auctions, single deliveries and clock runs.  A strict
:class:`~marsmarket.verify.invariants.MarketInvariants` checks after every
delivered message that every rover's schedule is feasible and every bid a
feasible insertion; the ownership model of :mod:`marsmarket.verify.machines`
must agree with the traders after every step.  At the end the machine runs
to quiescence: every task is on a feasible route or fits no rover's final
schedule (the monitor's end checks), and the plan is no cheaper than the
optimum of the tasks it does.

Examples
--------
>>> from hypothesis import settings
>>> from hypothesis.stateful import run_state_machine_as_test
>>> run_state_machine_as_test(ConstrainedMarketMachine, settings=settings(max_examples=2, stateful_step_count=5))
"""

from __future__ import annotations

from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

from marsmarket.market import MarketSession, Mode
from marsmarket.problem import Problem
from marsmarket.timing import route_violations
from marsmarket.verify.machines import FINISH_TURNS, STATS, OwnershipModel
from marsmarket.verify.strategies import constrained_problems

__all__ = ["ConstrainedMarketMachine"]

#: The modes whose OpTrader awards by bids (random awards are not planned under constraints).
BY_BIDS = [Mode.NRTA, Mode.OTFIRST, Mode.OTNORM, Mode.OTAFTER]


class ConstrainedMarketMachine(RuleBasedStateMachine):
    """Protocol actions on one constrained market session; feasibility and ownership after every step."""

    def __init__(self) -> None:
        super().__init__()
        self.session: MarketSession | None = None
        self.model = OwnershipModel()

    @initialize(
        problem=constrained_problems(),
        mode=st.sampled_from(BY_BIDS),
        mapa=st.integers(1, 4),
        seed=st.integers(0, 2**16),
    )
    def start(self, problem: Problem, mode: Mode, mapa: int, seed: int) -> None:
        """A fresh session on a tiny constrained problem."""
        self.session = MarketSession(problem, mode, mapa, seed, monitor=self.model)
        self.model.start(self.session)
        STATS["constrained_runs"] += 1

    def _s(self) -> MarketSession:
        assert self.session is not None
        return self.session

    @rule(k=st.integers(1, 4))
    def turn(self, k: int) -> None:
        """Run until ``k`` more auctions have closed."""
        for _ in range(k):
            self._s().step()

    @rule()
    def deliver_one(self) -> None:
        """Run the next pending event of the clock."""
        self._s().sim.step()

    @rule(dt=st.floats(0.0, 30.0))
    def run_clock(self, dt: float) -> None:
        """Let simulated time pass between turns."""
        s = self._s()
        s.sim.run_until(s.sim.now + dt)

    @invariant()
    def model_agrees(self) -> None:
        """The reference model and the traders agree on every task's owner."""
        if self.session is None:
            return
        actual = self.model.actual(self.session)
        assert actual == self.model.owner, f"model {self.model.owner} != traders {actual}"

    @invariant()
    def no_violation(self) -> None:
        """The strict monitor has recorded nothing (it raises at the first)."""
        assert not self.model.violations, self.model.violations[0]

    def teardown(self) -> None:
        """Run to quiescence: every route feasible, the monitor's end checks pass."""
        s = self.session
        if s is None:
            return
        turns = 0
        while turns < FINISH_TURNS and s.step():
            turns += 1
        result = s.result()
        assert result.quiescent, f"not quiescent after {FINISH_TURNS} turns"
        assert not self.model.violations, self.model.violations[0]
        p = s.problem
        for rover, k in p.rover_index.items():
            bad = route_violations(p, k, [p.task_index[t] for t in result.plan.routes[rover]])
            assert not bad, bad[0]
        STATS["constrained_finished"] += 1
        STATS["constrained_unallocated"] += len(result.unallocated)
