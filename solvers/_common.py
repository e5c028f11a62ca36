"""Small pieces shared by the back ends: the raw answer, deadlines, route values."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from marsmarket.problem import Problem

__all__ = ["OBJECTIVES", "Deadline", "RawSolution", "routes_value"]

#: The two objectives every solver understands.
OBJECTIVES = ("minsum", "minmax")


@dataclass(frozen=True)
class RawSolution:
    """What a back end returns before the result is built and costs recomputed.

    ``proven`` means the back end proved ``routes`` optimal; ``bound`` is a
    valid lower bound on the optimum (``-inf`` when unknown).
    """

    routes: list[list[int]] | None
    bound: float
    proven: bool
    backend: str


class Deadline:
    """Wall-clock budget; ``None`` means no limit."""

    def __init__(self, seconds: float | None) -> None:
        self.start = time.perf_counter()
        self.seconds = seconds

    def elapsed(self) -> float:
        """Seconds since creation."""
        return time.perf_counter() - self.start

    def remaining(self) -> float | None:
        """Seconds left (never negative), or ``None`` without a limit."""
        if self.seconds is None:
            return None
        return max(0.0, self.seconds - self.elapsed())

    def expired(self) -> bool:
        """Whether the budget is used up."""
        r = self.remaining()
        return r is not None and r <= 0.0


def routes_value(problem: Problem, routes: Sequence[Sequence[int]], objective: str) -> float:
    """Min-sum or min-max value of per-rover index routes, from the Problem."""
    costs = [problem.route_cost(k, r) for k, r in enumerate(routes)]
    if objective == "minmax":
        return max(costs, default=0.0)
    return float(sum(costs))
